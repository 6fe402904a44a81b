#!/bin/bash
# Surface Evolver's catbody.fe: a catenoid film between rings of radius 1 at z = +-0.55 (fixed
# vertices on two wires) closed into a body by volconst 2 pi R^2 z_max, volume 1.1: SE's volume of
# an open body is Int z dx dy + volconst (src/mesh/volume.c, "Content volume"). Relaxed under
# tension alone (-mu 1 -kappa 0 -kappa_G 0 -relax_refine L, remeshing on), checked against SE
# 2.70a on the same file (its gogo script, then u; V; g 100 twice and hessian to convergence:
# L 3, 816 vertices: area 6.99164716668665, pressure -0.153763, eigencounts 0 negative; after one
# more r and the same: L 4, area 6.99745560006075, pressure -0.165591):
#  - L 3: converged (exit 0), the content volume held at 1.1 - volconst to 1e-12, the area within
#    1e-3 of SE's (measured 3.42e-4; the meshes differ: ermorph's remeshed 1,008 vertices against
#    SE's equiangulated and averaged 816; SE's own area changes by 8.3e-4 from L 3 to L 4, and its
#    L 3 and L 4 extrapolate to 6.99939, which ermorph's L 3 is 5.1e-4 below and SE's L 3 1.1e-3);
#  - L 4: the area within 2e-4 of SE's (measured 7.5e-5, 3,936 vertices; 2.0e-4 below the
#    extrapolation, SE's 2.8e-4), the pressure within 3% (measured 2.0%; SE's extrapolates to
#    -0.1695, 0.3% from ermorph's);
#  - the relaxed L 3 mesh written as .fe (volume written, no volconst) and as a checkpoint, read
#    back: the same volume and area (1e-12), so the open body survives both; the .fe relaxed again
#    without remeshing moves within TAO's tolerance (measured 2.8e-9 of the area; 1e-7), the same
#    on 1 and 2 ranks (1e-10).
# And tests/data/cap_plane.fe, a drop of volume 1 on the plane z = 0 (one fixed ring of radius 1:
# an open body whose vector area is not zero): L 3 relaxes to the spherical cap (h from
# pi h (3 + h^2) / 6 = 1; area pi (1 + h^2), pressure 4 h / (1 + h^2)): area within 5e-4 (measured
# -6.9e-4, -2.2e-4, -5.8e-5 at L 2, 3, 4: second order, the ring's polygon), pressure within 1.5%
# (2.7%, 0.66%, 0.17%). The whole L 3 chain on 2 ranks: serial's vertex count, and its area to
# 1e-9 (a millionth of the level's error: the area is 5.1e-4 below SE's extrapolated continuum
# 6.99939; measured 1.2e-15, 10 of 10 runs). That needs the volume approached in steps
# (-relax_volume_step) and a level that cannot hold it refined first: level 0 folds at the first
# step (its hexagonal double cone holds no less than 0.953 against the target 0.50), level 1 at its
# third; before, level 0 was relaxed through the axis and refining it left folds that a
# 200-iteration cycle amplified MUMPS's round-off from (main 354dde1: 5 of 10 runs converged, with
# 864-936 vertices and areas 6.99173-7.01001, 5 degenerate_mesh; docs/mesh.md).
set -u
exe=${1:?usage: se_catbody.sh ERMORPH}
data=${ERM_TEST_DATA:?ERM_TEST_DATA must point to tests/data}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
fail=0
common=(-kappa 0 -kappa_G 0 -mu 1 -relax_quiet)
timeout 300 "$exe" -mesh_file "$data/se/catbody.fe" "${common[@]}" -relax_refine 3 -summary l3.json -mesh_out l3.fe -checkpoint l3.h5 >l3.log 2>&1 || { echo "FAIL L 3: exit $?"; tail -5 l3.log; fail=1; }
timeout 300 "$exe" -mesh_file "$data/se/catbody.fe" "${common[@]}" -relax_refine 4 -summary l4.json >l4.log 2>&1 || { echo "FAIL L 4: exit $?"; tail -5 l4.log; fail=1; }
timeout 120 "$exe" -mesh_file "$data/cap_plane.fe" "${common[@]}" -relax_refine 3 -summary cap.json >cap.log 2>&1 || { echo "FAIL cap: exit $?"; tail -5 cap.log; fail=1; }
timeout 60 "$exe" -mesh_file l3.fe "${common[@]}" -eval_only -summary fe.json >fe.log 2>&1 || { echo "FAIL .fe reload"; tail -3 fe.log; fail=1; }
timeout 60 "$exe" -restart l3.h5 -eval_only -summary h5.json >h5.log 2>&1 || { echo "FAIL checkpoint reload"; tail -3 h5.log; fail=1; }
timeout 120 "$exe" -mesh_file l3.fe "${common[@]}" -relax_remesh 0 -summary s3.json >s3.log 2>&1 || { echo "FAIL L 3 mesh relaxed again: exit $?"; tail -5 s3.log; fail=1; }
timeout 120 mpiexec -n 2 "$exe" -mesh_file l3.fe "${common[@]}" -relax_remesh 0 -summary p3.json >p3.log 2>&1 || { echo "FAIL L 3 mesh on 2 ranks: exit $?"; tail -5 p3.log; fail=1; }
timeout 300 mpiexec -n 2 "$exe" -mesh_file "$data/se/catbody.fe" "${common[@]}" -relax_refine 3 -summary c2.json >c2.log 2>&1 || { echo "FAIL L 3 on 2 ranks: exit $?"; tail -5 c2.log; fail=1; }
[ $fail = 0 ] || exit 1
python3 - <<'PY'
import json, math
bad = 0
def check(ok, msg):
    global bad
    print(("ok   " if ok else "FAIL ") + msg)
    bad += not ok
V = 1.1 - 2 * math.pi * 1.0**2 * 0.55
se3, se4, sep4 = 6.99164716668665, 6.99745560006075, -0.165591
for name, ref, tol in (("l3", se3, 1e-3), ("l4", se4, 2e-4)):
    d = json.load(open(f"{name}.json"))
    r = d["relax"]
    check(r["verdict"] == "converged" and abs(d["volume"] - V) <= 1e-12 * abs(V) and abs(d["area"] / ref - 1) <= tol,
          f"{name}: {r['verdict']}, {d['vertices']} vertices, volume {d['volume']!r} ({V!r}), area {d['area']:.10g} ({d['area'] / ref - 1:+.2e} of SE's {ref}, tol {tol})")
d = json.load(open("l4.json"))
p = d["relax"]["pressure"]
check(abs(p / sep4 - 1) <= 0.03, f"l4: pressure {p:.6g} (SE {sep4}, {p / sep4 - 1:+.2e})")
a = json.load(open("l3.json"))
for name, tol in (("fe", 1e-12), ("h5", 1e-12), ("s3", 1e-7), ("p3", 1e-7)):
    b = json.load(open(f"{name}.json"))
    check(abs(b["volume"] - a["volume"]) <= 1e-12 * abs(V) and abs(b["area"] - a["area"]) <= tol * a["area"], f"{name}: volume {b['volume']!r}, area {b['area']!r} (L 3 {a['area']!r}, tol {tol})")
s, p = json.load(open("s3.json")), json.load(open("p3.json"))
check(abs(s["area"] - p["area"]) <= 1e-10 * s["area"], f"the L 3 mesh relaxed again on 1 and 2 ranks: area {s['area']!r}, {p['area']!r}")
a, b = json.load(open("l3.json")), json.load(open("c2.json"))
check(b["relax"]["verdict"] == "converged" and a["vertices"] == b["vertices"] and abs(b["area"] / a["area"] - 1) <= 1e-9,
      f"the L 3 chain on 1 and 2 ranks: {a['vertices']} and {b['vertices']} vertices, area {a['area']!r}, {b['area']!r} ({b['area'] / a['area'] - 1:+.1e}, tol 1e-9)")
lo, hi = 0.0, 5.0
for _ in range(200):
    h = (lo + hi) / 2
    lo, hi = (h, hi) if math.pi * h * (3 + h * h) / 6 < 1 else (lo, h)
A, P = math.pi * (1 + h * h), 4 * h / (1 + h * h)
c = json.load(open("cap.json"))
check(c["relax"]["verdict"] == "converged" and abs(c["volume"] - 1) <= 1e-12 and abs(c["area"] / A - 1) <= 5e-4 and abs(c["relax"]["pressure"] / P - 1) <= 0.015,
      f"cap: {c['relax']['verdict']}, volume {c['volume']!r}, area {c['area']:.8g} ({c['area'] / A - 1:+.2e} of the cap's {A:.8g}), pressure {c['relax']['pressure']:.6g} ({c['relax']['pressure'] / P - 1:+.2e} of {P:.6g})")
raise SystemExit(bad)
PY
