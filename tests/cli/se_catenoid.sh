#!/bin/bash
# Surface Evolver's catenoid files (boundary wires): two rings of radius R = 1.5088795, the ring
# vertices given by their parameter. At z = +-0.6 (cat06.fe, fixed ring vertices, written as SE's
# cat.fe) `-kappa 0 -kappa_G 0 -mu 1 -relax_refine 3` keeps every ring vertex on its ring (1e-8)
# and reaches the catenoid's area within 1% (measured -1.5e-4 at 816 vertices; the error falls
# ~4x per level). The exact area: r(z) = c cosh(z/c), c cosh(0.6/c) = R, the larger-c branch,
# A = pi c (2 h + c sinh(2 h / c)). cat06_sliding.fe: the ring vertices slide along their rings
# (gauge: the tangent only), same checks. SE's own cat.fe has the rings at z = +-1, the critical
# height for this R, where the continuum catenoid is marginal: it must load and relax with its
# rings exact. Its verdict is not asserted: the discrete catenoid there is on either side of
# marginal depending on the vertex distribution (with the refined meshes smoothed it is unstable at
# level 1 and its neck collapses towards the two discs, area 2 pi R^2 = 14.30, which a mesh cannot
# reach without a change of topology: exit 5, degenerate_mesh); either way the rings stay exact.
# The sliding case also runs on 2 ranks: the same area (measured to 6e-13). The wires survive an
# HDF5 checkpoint (restarted on 1 and 2 ranks) and a .fe export: same checks.
set -u
exe=${1:?usage: se_catenoid.sh ERMORPH}
data=${ERM_TEST_DATA:?ERM_TEST_DATA must point to tests/data}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fail=0
run() { # name file [mpiexec -n 2]
  timeout 120 ${3:+mpiexec --oversubscribe -n 2} "$exe" -mesh_file "$2" -kappa 0 -kappa_G 0 -mu 1 -relax_refine 3 -relax_quiet -mesh_out "$1.off" -summary "$1.json" >"$1.log" 2>&1 \
    || { echo "FAIL $1: exit $?"; tail -5 "$1.log"; fail=1; }
}
run fixed "$data/cat06.fe"
run sliding "$data/cat06_sliding.fe"
run sliding2 "$data/cat06_sliding.fe" np2
timeout 120 "$exe" -mesh_file "$data/se/cat.fe" -kappa 0 -kappa_G 0 -mu 1 -relax_refine 3 -relax_quiet -mesh_out critical.off -summary critical.json >critical.log 2>&1
echo $? >critical.rc
# the wires survive a checkpoint and a .fe export: stopped after 2 cycles (level 2), then
# restarted (1 and 2 ranks), and the export relaxed one level further: the same checks
cat=(-kappa 0 -kappa_G 0 -mu 1 -relax_quiet)
timeout 120 "$exe" -mesh_file "$data/cat06_sliding.fe" "${cat[@]}" -relax_refine 3 -relax_cycles 2 -checkpoint ck.h5 -mesh_out part.fe >part.log 2>&1
[ $? -eq 3 ] && grep -q "^boundary 2 parameters 1" part.fe || { echo "FAIL the 2-cycle run: no checkpoint or no wires in its .fe export"; tail -3 part.log; fail=1; }
timeout 120 "$exe" -restart ck.h5 -relax_cycles 50 -mesh_out restart.off -summary restart.json >restart.log 2>&1 || { echo "FAIL restart: exit $?"; tail -3 restart.log; fail=1; }
timeout 120 mpiexec --oversubscribe -n 2 "$exe" -restart ck.h5 -relax_cycles 50 -mesh_out restart2.off -summary restart2.json >restart2.log 2>&1 || { echo "FAIL restart on 2 ranks: exit $?"; tail -3 restart2.log; fail=1; }
timeout 120 "$exe" -mesh_file part.fe "${cat[@]}" -relax_refine 1 -mesh_out export.off -summary export.json >export.log 2>&1 || { echo "FAIL the .fe export: exit $?"; tail -3 export.log; fail=1; }
python3 - <<'PY' || fail=1
import json, math
R, ok = 1.5088795, True
def check(cond, what):
    global ok
    print(('ok  ' if cond else 'FAIL'), what); ok &= cond
def catenoid_area(h):
    f = lambda c: c * math.cosh(h / c) - R
    lo, hi = h / 1.1996786402577, R  # the fold is at h/c = t*, t* tanh t* = 1; larger c above it
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if f(lo) * f(mid) <= 0 else (mid, hi)
    c = 0.5 * (lo + hi)
    return math.pi * c * (2 * h + c * math.sinh(2 * h / c))
def rings(name, h):
    lines = [l for l in open(name + '.off') if l.strip() and not l.startswith('#')]
    nv = int(lines[1].split()[0])
    xs = [list(map(float, lines[2 + i].split()[:3])) for i in range(nv)]
    ring = [p for p in xs if abs(abs(p[2]) - h) < 1e-3]
    return len(ring), max(max(abs(math.hypot(p[0], p[1]) - R), abs(abs(p[2]) - h)) for p in ring)
A = catenoid_area(0.6)
for name in ('fixed', 'sliding', 'restart', 'restart2', 'export'):
    d = json.load(open(name + '.json'))
    n, dist = rings(name, 0.6)
    err = (d['area'] - A) / A
    check(n == 96 and dist < 1e-8, f"{name}: {n} ring vertices, at most {dist:.2e} off their rings")
    check(abs(err) < 1e-2 and d['euler_characteristic'] == 0 and d['edges_boundary'] == 96, f"{name}: area {d['area']:.9f} vs the catenoid's {A:.9f} ({err:+.2e}), chi {d['euler_characteristic']}, {d['edges_boundary']} ring edges")
d, d2 = json.load(open('sliding.json')), json.load(open('sliding2.json'))
check(abs(d2['area'] - d['area']) < 1e-9 * d['area'] and d2['vertices'] == d['vertices'], f"sliding on 2 ranks: area {d2['area']:.12f} (serial {d['area']:.12f})")
d = json.load(open('critical.json'))
cs = R / math.cosh(1.1996786402577)  # c at the fold, h = 1
Ac, rc = math.pi * cs * (2 + cs * math.sinh(2 / cs)), int(open('critical.rc').read())
n, dist = rings('critical', 1.0)
collapsed = rc == 5 and d['relax']['verdict'] == 'degenerate_mesh' and 2 * math.pi * R * R < d['area'] < Ac
check((rc == 0 and n == 96 or collapsed) and dist < 1e-8, f"cat.fe (critical height): exit {rc} ({d['relax']['verdict']}), {n} ring vertices, at most {dist:.2e} off; area {d['area']:.6f} (the critical catenoid's {Ac:.6f}, the discs' {2 * math.pi * R * R:.6f})")
raise SystemExit(0 if ok else 1)
PY
exit $fail
