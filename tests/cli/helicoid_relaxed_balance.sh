#!/bin/bash
# The relaxed parking garage's core radius follows the edge balance under refinement
# (docs/phases.md, "helicoid": edge balance). -phase helicoid in its stable region (mu 8, gamma 3,
# kappa 5, kappa_G -1, P 0.5, alpha 1, B 0), relaxed by Newton with the default edge-following
# gauge (-relax_edge_rings 8) at levels 2 and 3 from two start radii, 0.15 and 0.10;
# r = mean distance of the edge vertices from their screw axis.
# Reference: the continuum balance mu = gamma r/(r^2+c^2) + kappa_G c^2/(r^2+c^2)^2 (r_b = 0.15010)
# and the garage's own family root r_f: the same balance with the gauss term scaled by (1 + eps),
# eps the relative error of the generator meshes' d(gauss)/dr at r = 0.15 (central difference
# +-0.002; first order: -32% level 2, -18% level 3), so r_f = 0.1240, 0.1359 (levels 2, 3).
# Measured: r = 0.12641, 0.13715 (start 0.15) and 0.12351, 0.13543 (start 0.10); offsets from
# r_b 0.0237 -> 0.0130 and 0.0266 -> 0.0147 (ratio 1.82, 1.81: first order); |r - r_f| <= 0.0025.
# Before the edge-following gauge (-relax_edge_rings 0): 0.0872, 0.0910 (start 0.15) and 0.0940,
# 0.1004 (start 0.10), not converging and start-dependent.
# Checked: converged, chi -4, 32 2^L edge vertices; |r - r_f| < 0.25 (r_b - r_f) (a quarter of
# the first-order family-root offset), the two starts within 0.25 (r_b - r_f) of each other, and
# the offset r_b - r positive and halving (level 2 / level 3 in [1.6, 2.2]) for each start; level 2
# from 0.10 on 2 ranks gives the 1-rank energy to 1e-9 (measured: equal to 1e-10).
set -u
exe=${1:?usage: helicoid_relaxed_balance.sh ERMORPH}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
model="-phase helicoid -helicoid_spacing 1 -helicoid_pitch 0.5 -kappa 5 -kappa_G -1 -mu 8 -gamma 3"
for L in 2 3; do
  for r in 0.148 0.152; do
    timeout 60 "$exe" $model -helicoid_core $r -phase_refine $L -eval_only -summary e${L}_$r.json >log 2>&1 || { echo "FAIL eval L$L r$r"; tail -5 log; exit 1; }
  done
  for r0 in 0.15 0.10; do
    timeout 60 "$exe" $model -helicoid_core $r0 -phase_refine $L -tao_type nls -relax_cycles 10 -relax_quiet \
      -summary g${L}_$r0.json -mesh_out g${L}_$r0.fe >log 2>&1 || { echo "FAIL relax L$L r0 $r0"; tail -5 log; exit 1; }
  done
done
# the follow weights on several ranks (sparse products, ghost ring numbers): the same relaxation
timeout 60 mpiexec -n 2 "$exe" $model -helicoid_core 0.10 -phase_refine 2 -tao_type nls -relax_cycles 10 -relax_quiet \
  -summary p2.json >log 2>&1 || { echo "FAIL relax on 2 ranks"; tail -5 log; exit 1; }
python3 - <<'PY'
import json, math
c = 0.5/(2*math.pi); mu, g, kG = 8.0, 3.0, -1.0
def root(eps):
    f = lambda x: g*x/(x*x+c*c) + (1+eps)*kG*c*c/(x*x+c*c)**2 - mu
    a, b = 0.05, 0.2
    for _ in range(80):
        m = (a+b)/2; a, b = (a, m) if f(a)*f(m) <= 0 else (m, b)
    return (a+b)/2
def edge_radius(fn):
    V, E, F, sec = {}, {}, [], None
    for line in open(fn):
        t = line.split('//')[0].split()
        if not t: continue
        if t[0] in ('periods', 'vertices', 'edges', 'faces', 'read'): sec = t[0]; continue
        if sec == 'vertices': V[int(t[0])] = (float(t[1]), float(t[2]))
        elif sec == 'edges': E[int(t[0])] = (int(t[1]), int(t[2]))
        elif sec == 'faces': F += [abs(int(x)) for x in t[1:4]]
    count = {}
    for e in F: count[e] = count.get(e, 0) + 1
    bv = {v for e, n in count.items() if n == 1 for v in E[e]}
    d = [math.hypot(x - (math.floor(x) + 0.5), y - (math.floor(y) + 0.5)) for x, y in (V[v] for v in bv)]
    return sum(d)/len(d), len(bv)
rb, ok, off = root(0), True, {}
for L in (2, 3):
    p, m = (json.load(open(f'e{L}_{r}.json'))['energy']['gauss'] for r in ('0.152', '0.148'))
    eps = (p - m)/0.004/4 / (2*math.pi*kG*c*c/(0.15**2 + c*c)**1.5) - 1   # per helix, 4 helices
    rf = root(eps); tol = 0.25*(rb - rf); rs = {}
    for r0 in ('0.15', '0.10'):
        s = json.load(open(f'g{L}_{r0}.json')); r, nb = edge_radius(f'g{L}_{r0}.fe'); rs[r0] = r; off[(L, r0)] = rb - r
        good = (s['relax']['reason'].startswith('CONVERGED') and s['euler_characteristic'] == -4 and nb == 32*2**L
                and abs(r - rf) < tol and r < rb)
        ok &= good
        print('ok  ' if good else 'FAIL', f"level {L} start {r0}: r {r:.5f} vs family root {rf:.5f} (gauss-derivative error {eps:+.3f}) and balance {rb:.5f}; "
              f"|r - r_f| {abs(r-rf):.4f} < {tol:.4f}; E {s['energy']['total']:.5f}, {s['relax']['reason']}")
    good = abs(rs['0.15'] - rs['0.10']) < tol
    ok &= good
    print('ok  ' if good else 'FAIL', f"level {L}: the two starts differ by {abs(rs['0.15'] - rs['0.10']):.4f} < {tol:.4f}")
for r0 in ('0.15', '0.10'):
    q = off[(2, r0)]/off[(3, r0)]
    good = 1.6 < q < 2.2
    ok &= good
    print('ok  ' if good else 'FAIL', f"start {r0}: offset from the balance {off[(2, r0)]:.4f} -> {off[(3, r0)]:.4f}, ratio {q:.3f} (first order)")
E1, E2 = (json.load(open(f))['energy']['total'] for f in ('g2_0.10.json', 'p2.json'))
good = abs(E2 - E1) < 1e-9*abs(E1)
ok &= good
print('ok  ' if good else 'FAIL', f"level 2 start 0.10 on 2 ranks: E {E2:.12f} vs {E1:.12f} on 1")
raise SystemExit(0 if ok else 1)
PY
