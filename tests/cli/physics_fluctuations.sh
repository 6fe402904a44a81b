#!/bin/bash
# -fluctuations hessian: free_energy_density = (E + F_harm) / V with F_harm the stability module's
# harmonic free energy (1/2 ln det - (N/2) ln 2 pi), exactly; refused together with an active
# renormalisation (the two are alternatives). Physics: F_harm of the flat phase is dominated by its
# cutoff (mesh) part: one refinement quarters h and multiplies each mode's eigenvalue by ~16, so
# F_harm per vertex grows by (1/2) ln 16 = 1.386 (levels 2 -> 3: within 1%).
set -u
exe=$(realpath "${1:?usage: physics_fluctuations.sh ERMORPH}")
src=${ERM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
fail=0
for lv in 2 3; do
  timeout 120 "$exe" -options_file "$src/options/flat.opts" -phase_refine $lv -relax_refine 0 -fluctuations hessian \
    -summary s$lv.json -vtu x.vtu -relax_quiet >log$lv 2>&1 || { echo "FAIL level $lv: exit $?"; tail -5 log$lv; fail=1; }
done
python3 - <<'PY' || fail=1
import json, math
ok = True
per = []
for lv in (2, 3):
    d = json.load(open("s%d.json" % lv)); p = d["free_energy_parts"]; st = d["stability"]
    V = d["cell"][0] * d["cell"][1] * d["cell"][2]
    e1 = abs(p["fluctuation_density"] - st["fluctuation_free_energy"] / V) / abs(p["fluctuation_density"])
    e2 = abs(d["free_energy_density"] - (p["energy_density"] + p["fluctuation_density"])) / abs(d["free_energy_density"])
    good = p["fluctuations"] == "hessian" and st["stable"] and e1 < 1e-14 and e2 < 1e-14
    print("ok  " if good else "FAIL", "level %d: f %.10g = E/V %.10g + F/V %.10g (parts %.1e, sum %.1e)" % (lv, d["free_energy_density"], p["energy_density"], p["fluctuation_density"], e1, e2))
    ok &= good
    per.append(st["fluctuation_free_energy"] / d["vertices"])
g = per[1] - per[0]; want = 0.5 * math.log(16)
good = abs(g - want) < 0.01 * want
print("ok  " if good else "FAIL", "F_harm per vertex grows by %.4f per level (want (1/2) ln 16 = %.4f within 1%%)" % (g, want))
raise SystemExit(0 if ok and good else 1)
PY
if timeout 60 "$exe" -options_file "$src/options/flat.opts" -fluctuations hessian -scale cell -cutoff 0.05 -summary r.json >log 2>&1; then
  echo "FAIL: -fluctuations hessian with an active renormalisation was accepted"; fail=1
elif grep -q "in place of the renormalised couplings" log; then echo "ok   refused with an active renormalisation"
else echo "FAIL: refused without the reason"; grep ERROR log | head -3; fail=1; fi
exit $fail
