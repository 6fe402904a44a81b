#!/bin/bash
# Surface Evolver files with several bodies (one volume constraint per independent body):
# - schwarzp_bodies.fe, the Schwarz P as SE users write it (TORUS_FILLED, quad faces, the two
#   labyrinths as bodies of volume 1/2 each: one constraint is implied and dropped), relaxed under
#   tension with 3 refinements (3068 vertices): area/L^2 -> 2.345102884 (measured +0.77%; the
#   discrete area is above the continuum's, second order: +2.3% at 764 vertices), chi = -4, both
#   bodies at 1/2, and the stability analysis bordered by the one independent constraint: stable;
# - twocubes.fe, two bodies with independent volumes 1 and 2: two spheres, area within 0.5%
#   (measured +0.11% at 1540 vertices), body 1's pressure 2/r1 within 1% (measured +0.1%);
# - bodies whose volumes cannot both hold (0.5 + 0.6 in a unit cell) are refused.
set -u
exe=${1:?usage: se_bodies.sh ERMORPH}
data=${ERM_TEST_DATA:?ERM_TEST_DATA must point to tests/data}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fail=0
timeout 120 "$exe" -mesh_file "$data/schwarzp_bodies.fe" -mu 1 -kappa 0 -kappa_G 0 -relax_refine 3 -relax_quiet \
  -stability -stability_nev 4 -summary p.json >p.log 2>&1 || { echo "FAIL schwarzp_bodies: exit $?"; tail -5 p.log; fail=1; }
timeout 120 "$exe" -mesh_file "$data/twocubes.fe" -mu 1 -kappa 0 -kappa_G 0 -relax_refine 3 -relax_quiet \
  -summary c.json >c.log 2>&1 || { echo "FAIL twocubes: exit $?"; tail -5 c.log; fail=1; }
sed 's/volume 0.5$/volume 0.6/' "$data/schwarzp_bodies.fe" >bad.fe
if timeout 60 "$exe" -mesh_file bad.fe -mu 1 -kappa 0 -kappa_G 0 -relax_quiet >bad.log 2>&1; then
  echo "FAIL inconsistent volumes accepted"; fail=1
elif grep -q "fixed by the other bodies" bad.log; then echo "ok   inconsistent volumes refused: $(grep -m1 'fixed by' bad.log)"
else echo "FAIL inconsistent volumes: wrong message"; cat bad.log; fail=1; fi
python3 - <<'PY' || fail=1
import json, math
ok = True
def check(cond, what):
    global ok
    print(('ok  ' if cond else 'FAIL'), what); ok &= cond
p = json.load(open('p.json'))
err = (p['area'] - 2.345102884) / 2.345102884
check(0 < err < 0.01, f"Schwarz P from two bodies: area {p['area']:.9f}, error {err:+.3e} (< 1%), {p['vertices']} vertices")
check(p['euler_characteristic'] == -4 and abs(p['volume'] - 0.5) < 1e-10, f"chi {p['euler_characteristic']}, volume {p['volume']:.15f}")
s = p['stability']
check(s['constraints'] == 1 and s['negative_modes'] == 0 and s['stable'], f"stability: {s['constraints']} independent constraint (of 2 bodies), {s['negative_modes']} negative modes, {s['verdict']}, lowest {s['eigenvalues'][0]:.6g}")
c = json.load(open('c.json'))
r = [(3 * V / 4 / math.pi) ** (1 / 3) for V in (1, 2)]
A = sum(4 * math.pi * x * x for x in r)
err = (c['area'] - A) / A
check(abs(err) < 5e-3 and abs(c['volume'] - 3) < 1e-10, f"two spheres from two cubes: area {c['area']:.9f} vs {A:.9f} ({err:+.2e}), total volume {c['volume']:.12f}")
perr = (c['relax']['pressure'] - 2 / r[0]) / (2 / r[0])
check(abs(perr) < 1e-2, f"body 1's pressure {c['relax']['pressure']:.6f} vs 2/r1 = {2 / r[0]:.6f} ({perr:+.2e})")
raise SystemExit(0 if ok else 1)
PY
exit $fail
