#!/usr/bin/env python3
"""Phase-diagram CSVs (ErmPhaseDiagramRun, docs/phase-diagram.md) to winner tables and a PNG map.

usage: examples/plot_diagram.py [--out map.png] [--exclude PHASE,...] [--title T ...] A.csv [B.csv ...]

Per (x, mu) point the winner is the phase of lowest f among the rows with `eligible` = 1 (paper
protocol: every phase whose f is defined there; relaxed and analytic protocols: certified minima,
an interior lattice optimum with a shape stable by the Hessian). A winner whose mesh is not a
stable shape (`stable` = 0: negative modes, a relaxation that ran away or did not converge, or no
mesh) gets a black dot. --exclude drops phases before the winner is chosen (a diagnostic map: what
wins among the others), and the panel title says so. The transition lines are read from the CSV's
_lines.csv (bisected in mu by ermorph) and drawn as white lines through the bisected points. One
panel per CSV, side by side. matplotlib comes from /usr/bin/python3 (apt-get install
python3-matplotlib)."""
import argparse
import csv
import math
import os
import sys

COLOURS = {"flat": "#4c72b0", "helicoid": "#dd8452", "sponge": "#55a868", "droplet": "#c44e52",
           "nematic": "#8172b3", "yjunction": "#937860", "saddle": "#da8bc3", "none": "#bbbbbb"}


def num(s):
    try:
        v = float(s)
        return v if math.isfinite(v) else None
    except (TypeError, ValueError):
        return None


def winners_of(path, exclude):
    points = {}
    for r in csv.DictReader(open(path)):
        if r["phase"] in exclude:
            continue
        points.setdefault((float(r["x"]), float(r["mu"])), []).append(r)
    win, table = {}, []
    for (x, mu), rs in sorted(points.items()):
        ok = [r for r in rs if r.get("eligible", r["stable"]) == "1" and num(r["f"]) is not None]
        best = min(ok, key=lambda r: float(r["f"])) if ok else None
        win[(x, mu)] = (best["phase"], best["stable"] == "1") if best else ("none", True)
        table.append("%g,%g,%s,%s,%s,%s" % (x, mu, win[(x, mu)][0], best["f"] if best else "", best["status"] if best else "",
                                           best["negative_modes"] if best else ""))
    return win, table


def lines_of(path, exclude):
    stem = path[:-4] if path.endswith(".csv") else path
    p = stem + "_lines.csv"
    if not os.path.exists(p):
        return []
    return [(float(r["x"]), float(r["mu_line"]), r["phase_lo"], r["phase_hi"]) for r in csv.DictReader(open(p))]


def draw(ax, win, lines, title):
    xs = sorted({k[0] for k in win})
    ms = sorted({k[1] for k in win})
    names = [n for n in COLOURS if n in {w[0] for w in win.values()} | {"none"}]
    code = {n: i for i, n in enumerate(names)}
    grid = [[code.get(win.get((x, m), ("none", True))[0], 0) for x in xs] for m in ms]

    def edges(v, log):
        t = [math.log(a) for a in v] if log else list(v)
        if len(t) == 1:
            e = [t[0] - 0.5, t[0] + 0.5]
        else:
            mid = [(a + b) / 2 for a, b in zip(t, t[1:])]
            e = [t[0] - (mid[0] - t[0])] + mid + [t[-1] + (t[-1] - mid[-1])]
        return [math.exp(a) for a in e] if log else e

    from matplotlib.colors import ListedColormap
    ax.pcolormesh(edges(xs, True), edges(ms, False), grid, cmap=ListedColormap([COLOURS[n] for n in names]), vmin=-0.5,
                  vmax=len(names) - 0.5, shading="flat")
    ux = [x for (x, m), w in win.items() if not w[1] and w[0] != "none"]
    um = [m for (x, m), w in win.items() if not w[1] and w[0] != "none"]
    ax.plot(ux, um, "k.", ms=4, label="winner not a stable shape")
    # a line through the bisected points of each pair of phases, x by x
    pairs = {}
    for x, m, a, b in lines:
        pairs.setdefault(tuple(sorted((a, b))), []).append((x, m))
    for pts in pairs.values():
        pts.sort()
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "w-", lw=1.5)
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "wo", ms=2.5)
    for n in names:
        ax.plot([], [], "s", color=COLOURS[n], ms=9, label=n)
    ax.set_xscale("log")
    ax.set_xlabel("x = exp(-gamma)")
    ax.set_ylabel("mu")
    ax.set_title(title, fontsize=9)
    ax.legend(loc="lower left", fontsize=7, framealpha=0.85)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("csv", nargs="+")
    ap.add_argument("--out")
    ap.add_argument("--exclude", action="append", default=[], help="PHASE[,PHASE] left out of the winner (per CSV, in order; '' none)")
    ap.add_argument("--title", action="append", default=[])
    a = ap.parse_args()
    panels = []
    for i, path in enumerate(a.csv):
        ex = set(filter(None, (a.exclude[i] if i < len(a.exclude) else "").split(",")))
        win, table = winners_of(path, ex)
        print("# %s%s\nx,mu,winner,f,status,negative_modes" % (path, " without " + ",".join(sorted(ex)) if ex else ""))
        print("\n".join(table))
        title = a.title[i] if i < len(a.title) else os.path.basename(path)
        panels.append((win, lines_of(path, ex), title + (" (without %s)" % ",".join(sorted(ex)) if ex else "")))
    if not a.out:
        return
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        sys.exit("matplotlib is not installed (apt-get install python3-matplotlib): printed the tables only")
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.6), squeeze=False)
    for ax, (win, lines, title) in zip(axes[0], panels):
        draw(ax, win, lines, title)
    fig.tight_layout()
    fig.savefig(a.out, dpi=120)
    print("wrote %s" % a.out)


if __name__ == "__main__":
    main()
