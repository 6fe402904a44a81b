#!/bin/bash
# Helicoid ramp: outer edge fixed (-surface_fix_outer), free inner edge, tension mu, line tension
# gamma, kappa_G, kappa. It stays a helicoid (bending -> 0) and its inner radius r obeys the edge
# balance mu = gamma r/(r^2+c^2) + kappa_G c^2/(r^2+c^2)^2 (MODEL.md). With c = 0.25, gamma = 0.1,
# kappa_G = -0.01, mu = 0.09 the balance gives r = 0.15003 (stable: E''(r) > 0; with kappa_G > 0 or
# r > c the balance is an energy maximum for gamma > 0). Start at r = 0.2.
# Measured (docs/relax.md, "Edge following"): with the default edge-following gauge
# (-relax_edge_rings 8) the relaxed mesh ends at r = 0.14523 (level 2) and 0.14769 (level 3):
# offsets 0.0048, 0.0023 below the balance, first order (the discrete gauss term's r-derivative is
# first order, docs/phases.md). Without it (-relax_edge_rings 0) r = 0.1438 / 0.1423 (-4.2%, -5.2%),
# not converging: the edge moved alone and the first row of triangles widened.
# Accepted (level 2): bending < 1e-2 of the tension energy, 0 < r_b - r < 1.25 x 0.0048, and the
# inner edge a circle of one radius (spread < 1e-6).
set -u
exe=${1:?usage: relax_helicoid.sh ERMORPH}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
timeout 60 "$exe" -surface helicoid -surface_refine 2 -surface_fix_outer -mu 0.09 -gamma 0.1 -kappa_G -0.01 -kappa 1 \
  -relax_quiet -summary h.json -mesh_out h.fe >log 2>&1 || { echo "FAIL run"; tail -5 log; exit 1; }
python3 - <<'PY'
import json, math
d = json.load(open('h.json')); e = d['energy']
n = d['edges_boundary'] // 2          # vertices on the inner edge (one helix per turn, as many as edges)
rs, sec = [], None
for line in open('h.fe'):
    t = line.split()
    if not t or t[0].startswith('//'): continue
    if t[0] in ('vertices', 'edges', 'faces', 'bodies', 'periods'): sec = t[0]; continue
    if sec == 'vertices' and len(t) >= 4: rs.append(math.hypot(float(t[1]), float(t[2])))
rs.sort(); inner = rs[:n]; r = sum(inner) / n
c, g, kG, mu = 0.25, 0.1, -0.01, 0.09
f = lambda x: g*x/(x*x+c*c) + kG*c*c/(x*x+c*c)**2 - mu
a, b = 0.05, 0.25
for _ in range(60):
    m = (a+b)/2
    a, b = (a, m) if f(a)*f(m) <= 0 else (m, b)
rb = (a+b)/2
ok = e['bending'] < 1e-2*e['tension'] and 0 < rb - r < 1.25*0.0048 and inner[-1]-inner[0] < 1e-6
print('ok  ' if ok else 'FAIL', f"helicoid: inner radius {r:.5f} (spread {inner[-1]-inner[0]:.2g}) vs edge balance {rb:.5f} ({100*(r/rb-1):+.2f}%), bending {e['bending']:.3g}, tension {e['tension']:.6g}, line {e['line']:.6g}, reason {d['relax']['reason']}")
raise SystemExit(0 if ok else 1)
PY
