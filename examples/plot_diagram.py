#!/usr/bin/env python3
"""Phase-diagram CSV (ErmPhaseDiagramRun, docs/phase-diagram.md) to a winner table and a PNG map.

usage: examples/plot_diagram.py phase_diagram.csv [out.png]

Per (x, mu) point the winner is the morphology (flat_mesh counts as flat) of the phase of lowest f among the rows that are genuine, stable
minima: `stable` = 1 (analytic: an interior minimum; relaxed: a lattice minimum inside the range
with a shape stable by the Hessian inertia). Rows at a bound of the lattice range (UV runaway,
collapse, unbinding), unstable or unconverged rows and errors are listed as excluded, never
winners. With an output name the map is drawn (x = exp(-gamma) against mu, one colour per winner,
black lines where the winner changes between neighbouring points); matplotlib comes from
/usr/bin/python3 (apt-get install python3-matplotlib if it is missing)."""
import csv
import sys


def num(s):
    try:
        return float(s)
    except ValueError:
        return None


def winners_of(path):
    points = {}
    for r in csv.DictReader(open(path)):
        points.setdefault((float(r["x"]), float(r["mu"])), []).append(r)
    win, table = {}, []
    for (x, mu), rs in sorted(points.items()):
        ok = [r for r in rs if r["stable"] == "1" and num(r["f"]) is not None]
        bad = [f"{r['phase']}:{r['status']}" for r in rs if r not in ok]
        best = min(ok, key=lambda r: float(r["f"])) if ok else None
        # the analytic and the relaxed row of one morphology (flat, flat_mesh) differ by round-off:
        # the map shows the morphology
        win[(x, mu)] = best["phase"].replace("_mesh", "") if best else "none"
        table.append(f"{x:g},{mu:g},{win[(x, mu)]},{best['f'] if best else ''},{' '.join(bad)}")
    return win, table


def draw(win, out):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.colors import ListedColormap
    except ImportError:
        sys.exit("matplotlib is not installed (apt-get install python3-matplotlib): printed the table only")
    xs = sorted({k[0] for k in win})
    ms = sorted({k[1] for k in win})
    names = sorted(set(win.values()))
    code = {n: i for i, n in enumerate(names)}
    grid = [[code[win.get((x, m), "none")] for x in xs] for m in ms]

    def edges(v):
        if len(v) == 1:
            return [v[0] - 0.5, v[0] + 0.5]
        mid = [(a + b) / 2 for a, b in zip(v, v[1:])]
        return [v[0] - (mid[0] - v[0])] + mid + [v[-1] + (v[-1] - mid[-1])]

    ex, em = edges(xs), edges(ms)
    colours = ["#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860", "#bbbbbb"]
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    ax.pcolormesh(ex, em, grid, cmap=ListedColormap(colours[: len(names)]), vmin=-0.5, vmax=len(names) - 0.5, shading="flat")
    # phase boundaries: cell faces between points with different winners
    for j, m in enumerate(ms):
        for i, x in enumerate(xs):
            if i + 1 < len(xs) and grid[j][i] != grid[j][i + 1]:
                ax.plot([ex[i + 1]] * 2, [em[j], em[j + 1]], "k-", lw=2)
            if j + 1 < len(ms) and grid[j][i] != grid[j + 1][i]:
                ax.plot([ex[i], ex[i + 1]], [em[j + 1]] * 2, "k-", lw=2)
    for n in names:
        ax.plot([], [], "s", color=colours[code[n]], ms=10, label=n)
    ax.set_xlabel("x = exp(-gamma)")
    ax.set_ylabel("mu")
    ax.set_title("lowest f among stable minima")
    ax.legend(loc="best", framealpha=0.9)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    win, table = winners_of(sys.argv[1])
    print("x,mu,winner,f,excluded")
    print("\n".join(table))
    if len(sys.argv) > 2:
        draw(win, sys.argv[2])


if __name__ == "__main__":
    main()
