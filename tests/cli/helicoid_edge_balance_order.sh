#!/bin/bash
# Edge balance of a helical free edge, term by term, on exact helicoid meshes (docs/phases.md,
# "helicoid": edge balance). Helicoids with core radius r (-surface helicoid, outer edge R = 0.5,
# c = P/2pi with P = 0.5) at the garage's parameters mu = 8, gamma = 3, kappa_G = -1, evaluated as
# built (-eval_only) at r and r +- 0.002. The central differences in r of the area, the edge length
# and the gauss energy are compared with the continuum per turn: dA/dr = -2 pi sqrt(r^2+c^2),
# dL/dr = 2 pi r/sqrt(r^2+c^2), d(kappa_G Int K)/dr = 2 pi kappa_G c^2/(r^2+c^2)^(3/2).
# Measured (r = 0.15): area and length derivatives converge at second order (rel. errors 8.8e-4,
# 5.1e-4 at level 2; 2.2e-4, 1.4e-4 at level 3); the gauss derivative at first order (both edges'
# turning sums: -12.4% level 2, -6.4% level 3); so dE/dr at the balance radius is 0.999
# (level 2), 0.506 (level 3), and the root of dE/dr over the helicoid family (secant between
# r = 0.14 and 0.15) is 0.14243 (level 2), 0.14604 (level 3) against 0.15010 from the balance:
# first order, the offset 0.0077 -> 0.0041.
# Checked: length/area derivatives within 2.5x their level's measured error, gauss-derivative
# error ratio level 2 / level 3 in [1.7, 2.3] (first order), root offsets within 1.25x of the
# measured ones, and halving (ratio in [1.7, 2.3]).
set -u
exe=${1:?usage: helicoid_edge_balance_order.sh ERMORPH}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
c=0.0795774715459477   # P / 2 pi, P = 0.5
for L in 2 3; do for r in 0.138 0.140 0.142 0.148 0.150 0.152; do
  timeout 60 "$exe" -surface helicoid -surface_refine $L -surface_radius 0.5 -surface_minor_radius $r -surface_pitch $c \
    -mu 8 -gamma 3 -kappa_G -1 -kappa 5 -eval_only -summary h${L}_$r.json >log 2>&1 || { echo "FAIL run L$L r$r"; tail -5 log; exit 1; }
done; done
python3 - "$c" <<'PY'
import json, math, sys
c = float(sys.argv[1]); mu, g, kG = 8.0, 3.0, -1.0
sr = lambda r: math.sqrt(r*r + c*c)
def q(L, r):
    d = json.load(open(f'h{L}_{r:.3f}.json')); e = d['energy']
    return dict(A=d['area'], L=e['line']/g, G=e['gauss'], E=e['total'])
def deriv(L, r, h=0.002):
    p, m = q(L, r+h), q(L, r-h)
    return {k: (p[k]-m[k])/(2*h) for k in p}
f = lambda x: g*x/(x*x+c*c) + kG*c*c/(x*x+c*c)**2 - mu
a, b = 0.12, 0.2
for _ in range(60):
    m = (a+b)/2; a, b = (a, m) if f(a)*f(m) <= 0 else (m, b)
rb = (a+b)/2
ok = True; err = {}; off = {}
meas = {2: (8.8e-4, 5.1e-4, 0.0077), 3: (2.2e-4, 1.4e-4, 0.0041)}   # |dA|, |dL| rel. errors, root offset
for L in (2, 3):
    d = deriv(L, 0.150)
    eA = d['A']/(-2*math.pi*sr(.15)) - 1; eL = d['L']/(2*math.pi*.15/sr(.15)) - 1
    eG = d['G']/(2*math.pi*kG*c*c/sr(.15)**3) - 1
    d0 = deriv(L, 0.140)
    root = 0.140 - d0['E']*(0.150-0.140)/(d['E']-d0['E'])
    err[L] = eG; off[L] = rb - root
    good = abs(eA) < 2.5*meas[L][0] and abs(eL) < 2.5*meas[L][1] and 0 < off[L] < 1.25*meas[L][2]
    ok &= good
    print('ok  ' if good else 'FAIL', f"level {L}: dA/dr rel {eA:+.2e}, dL/dr rel {eL:+.2e}, d(gauss)/dr rel {eG:+.3e}, dE/dr(0.15) {d['E']:.4f}, family root {root:.5f} vs balance {rb:.5f}")
rG, rR = err[2]/err[3], off[2]/off[3]
good = 1.7 < rG < 2.3 and 1.7 < rR < 2.3
ok &= good
print('ok  ' if good else 'FAIL', f"first order: gauss-derivative error ratio L2/L3 {rG:.3f}, root offset ratio {rR:.3f}")
raise SystemExit(0 if ok else 1)
PY
