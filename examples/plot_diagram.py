#!/usr/bin/env python3
"""Summarise a phase-diagram CSV (ErmPhaseDiagramRun, docs/phase-diagram.md).

usage: examples/plot_diagram.py phase_diagram.csv [out.png]

Prints, per (x, mu) point, the phase of lowest f among the rows whose status is a genuine minimum
(interior / mesh_stationary), and lists the rows that are not (runaways at the lower bound,
unbinding at the upper bound, errors) instead of letting them win. With matplotlib installed and
an output name, also draws the map (x = exp(-gamma) against mu, one colour per phase)."""
import csv
import math
import sys


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    rows = list(csv.DictReader(open(sys.argv[1])))
    points = {}
    for r in rows:
        points.setdefault((float(r["x"]), float(r["mu"])), []).append(r)
    winners = {}
    print("x,mu,winner,f,excluded")
    for (x, mu), rs in sorted(points.items()):
        ok = [r for r in rs if r["status"] in ("interior", "mesh_stationary") and not math.isnan(float(r["f"]))]
        bad = [f"{r['phase']}:{r['status']}" for r in rs if r not in ok]
        best = min(ok, key=lambda r: float(r["f"])) if ok else None
        winners[(x, mu)] = best["phase"] if best else "none"
        print(f"{x:g},{mu:g},{winners[(x, mu)]},{best['f'] if best else 'nan'},{' '.join(bad)}")
    if len(sys.argv) > 2:
        try:
            import matplotlib
            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError:
            sys.exit("matplotlib is not installed: printed the table only")
        names = sorted(set(winners.values()))
        fig, ax = plt.subplots()
        for i, name in enumerate(names):
            pts = [k for k, v in winners.items() if v == name]
            ax.scatter([p[0] for p in pts], [p[1] for p in pts], label=name, s=30)
        ax.set_xlabel("x = exp(-gamma)")
        ax.set_ylabel("mu")
        ax.legend()
        fig.savefig(sys.argv[2], dpi=120)


if __name__ == "__main__":
    main()
