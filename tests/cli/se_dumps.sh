#!/bin/bash
# Files Surface Evolver writes (its `dump` of cube.fe and catbody.fe, tests/data/se/README.md) load:
# SE's state lines (*_predicted, SCALE, TOTAL_TIME, VIEW_MATRIX, slice_coeff, a body's
# lagrange_multiplier and centerofmass) are noted and skipped, and the geometry is SE's: the area
# (-mu 1 alone) equals the "Total energy" SE wrote in the header to 1e-9 relative and the body
# volume its "actual" (for catbody less its volconst) to 1e-12. (SE's header holds the energy of
# its last evaluation, before that step's projection onto the volume: measured 1.6e-11 off for
# catbody, whose last g step still changed the area by 3e-8, and 1.7e-15 for the cube.) Each then
# relaxes: converged (exit 0), the body's target volume held to 1e-12.
set -u
exe=${1:?usage: se_dumps.sh ERMORPH}
data=${ERM_TEST_DATA:?ERM_TEST_DATA must point to tests/data}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
fail=0
for f in cube_dump catbody_dump; do
  timeout 60 "$exe" -mesh_file "$data/se/$f.fe" -mu 1 -kappa 0 -kappa_G 0 -eval_only -summary e.json >e.log 2>&1 || { echo "FAIL $f: eval exit $?"; tail -3 e.log; fail=1; continue; }
  grep -q "ignored display and run controls.*vertices_predicted.*slice_coeff.*lagrange_multiplier" e.log || { echo "FAIL $f: no note of the skipped state"; fail=1; }
  rc=0; timeout 120 "$exe" -mesh_file "$data/se/$f.fe" -mu 1 -kappa 0 -kappa_G 0 -relax_refine 1 -relax_quiet -summary r.json >r.log 2>&1 || rc=$?
  python3 - "$data/se/$f.fe" "$rc" "$f" <<'PY' || fail=1
import json, re, sys
text = open(sys.argv[1]).read()
rc, name = int(sys.argv[2]), sys.argv[3]
E = float(re.search(r"// Total energy: *(\S+)", text).group(1))
m = re.search(r"volume +(\S+) +/\*actual: *(\S+?)\*/.*?(volconst +(\S+))?\s*$", text, re.M)
C = float(m.group(4)) if m.group(4) else 0
T, V = float(m.group(1)) - C, float(m.group(2)) - C
e, r = json.load(open("e.json")), json.load(open("r.json"))
ok = abs(e["area"] / E - 1) <= 1e-9 and abs(e["volume"] / V - 1) <= 1e-12
print(("ok   " if ok else "FAIL ") + f"{name}: area {e['area']!r} (SE {E!r}), volume {e['volume']!r} (SE {V!r})")
ok2 = rc == 0 and r["relax"]["verdict"] == "converged" and abs(r["volume"] / T - 1) <= 1e-12
print(("ok   " if ok2 else "FAIL ") + f"{name}: relaxed, exit {rc}, {r['relax']['verdict']}, area {r['area']:.8g}, volume {r['volume']!r} (target {T!r})")
raise SystemExit(0 if ok and ok2 else 1)
PY
done
exit $fail
