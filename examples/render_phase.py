#!/usr/bin/python3
"""Render a relaxed ermorph VTU (-vtu FILE) to PNG, with the periodic cell repeated.

usage: examples/render_phase.py FILE.vtu OUT.png [--repeat NX NY NZ] [--title TEXT] [--elev E --azim A]

Reads the ASCII VTU ermorph writes (points unwrapped per face, triangles and tubule segments, the
cell lengths in the FieldData "cell_lengths"), repeats it NX x NY x NZ times (default 2 2 1) and
draws the sheets shaded by their normal and the tubules as lines. Needs matplotlib: if it is
missing, installs python3-matplotlib (Debian) with apt-get. Tests never depend on this script.
"""
import argparse
import subprocess
import sys
import xml.etree.ElementTree as ET


def need_matplotlib():
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        import os
        if subprocess.run(["/usr/bin/python3", "-c", "import matplotlib"], capture_output=True).returncode:
            print("render_phase.py: installing python3-matplotlib with apt-get", file=sys.stderr)
            subprocess.run(["apt-get", "install", "-y", "-q", "python3-matplotlib"], check=True)
        if os.path.realpath(sys.executable) != os.path.realpath("/usr/bin/python3"):
            # Debian's package is for Debian's python (not a pyenv or venv one): run under it
            os.execv("/usr/bin/python3", ["/usr/bin/python3"] + sys.argv)
    import matplotlib
    matplotlib.use("Agg")


def read_vtu(path):
    root = ET.parse(path).getroot()
    arrays = {}
    for da in root.iter("DataArray"):
        name = da.get("Name") or ""
        arrays.setdefault(name, da.text.split() if da.text else [])
    piece = root.find(".//Piece")
    pts_da = piece.find("Points/DataArray")
    pts = [float(v) for v in pts_da.text.split()]
    pts = [pts[i:i + 3] for i in range(0, len(pts), 3)]
    cells = piece.find("Cells")
    get = {da.get("Name"): da.text.split() if da.text else [] for da in cells.findall("DataArray")}
    conn = [int(v) for v in get["connectivity"]]
    offs = [int(v) for v in get["offsets"]]
    types = [int(v) for v in get["types"]]
    L = [float(v) for v in arrays.get("cell_lengths", ["0", "0", "0"])]
    tris, segs, start = [], [], 0
    for o, t in zip(offs, types):
        ids = conn[start:o]
        start = o
        if t == 5 and len(ids) == 3:
            tris.append([pts[i] for i in ids])
        elif t == 3 and len(ids) == 2:
            segs.append([pts[i] for i in ids])
    return L, tris, segs


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("vtu")
    ap.add_argument("png")
    ap.add_argument("--repeat", nargs=3, type=int, default=[2, 2, 1])
    ap.add_argument("--title", default="")
    ap.add_argument("--elev", type=float, default=25)
    ap.add_argument("--azim", type=float, default=-60)
    a = ap.parse_args()
    need_matplotlib()
    import numpy as np
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection, Line3DCollection

    L, tris, segs = read_vtu(a.vtu)
    T = np.array(tris, dtype=float).reshape(-1, 3, 3)
    S = np.array(segs, dtype=float).reshape(-1, 2, 3)
    shifts = [np.array([i * L[0], j * L[1], k * L[2]]) for i in range(a.repeat[0]) for j in range(a.repeat[1]) for k in range(a.repeat[2])]
    fig = plt.figure(figsize=(7, 6), dpi=110)
    ax = fig.add_subplot(111, projection="3d")
    allp = []
    if len(T):
        n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
        n /= np.linalg.norm(n, axis=1)[:, None] + 1e-300
        light = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
        shade = 0.35 + 0.65 * np.abs(n @ light)
        colors = plt.cm.viridis(0.25 + 0.5 * (n[:, 2] + 1) / 2) * shade[:, None]
        colors[:, 3] = 1
        for s in shifts:
            ax.add_collection3d(Poly3DCollection(T + s, facecolors=colors, edgecolors=(0, 0, 0, 0.15), linewidths=0.2))
            allp.append((T + s).reshape(-1, 3))
    if len(S):
        for s in shifts:
            ax.add_collection3d(Line3DCollection(S + s, colors="crimson", linewidths=2.5))
            allp.append((S + s).reshape(-1, 3))
    P = np.vstack(allp)
    lo, hi = P.min(axis=0), P.max(axis=0)
    c, r = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=a.elev, azim=a.azim)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.set_title(a.title or a.vtu, fontsize=9)
    fig.tight_layout()
    fig.savefig(a.png)
    print("render_phase.py: wrote", a.png)


if __name__ == "__main__":
    main()
