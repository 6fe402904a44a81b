#!/bin/bash
# Self-avoidance contacts that appear during a Newton cycle add Hessian nonzeros; the reduced
# Hessian (MatPtAP) and its factorisation must then be formed anew, not reused with the old
# pattern (that corrupted memory and crashed). A sponge with the walls inside the cutoff, one NLS
# cycle with the volume held: it must finish, take the new-pattern path (-info says so), and give
# finite energies and a stability verdict, on 1 and 2 ranks; and 2 ranks give serial's state. The
# cycle does not converge: Newton stalls at |g| about 8e-5 (2e3 x TAO's goal) because the energy
# jumps by 4 B A_i phi(cutoff) (about 1e-4 here) when a normal's crossing leaves the cutoff
# (src/energy/selfavoid.c), so it ends on a failed line search (1 rank, 188 iterations) or at the
# iteration limit (2 ranks, 200): which, round-off decides. The state is the same: measured on main
# 354dde1, 5 runs serial and 13 on 2 ranks, bit-identical within each rank count; 1 against 2 ranks E 3.4e-14,
# selfavoid 5.3e-11, log det of the stability Hessian 2.2e-9 apart (relative); the checks use
# 1e-10, 1e-7 and 1e-6 (E is stationary there, selfavoid only to first order in the stall's moves).
set -u
exe=$(realpath "${1:?usage: relax_selfavoid_contacts.sh ERMORPH}")
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fail=0
opts="-phase sponge -phase_refine 1 -kappa 1 -kappa_G 0 -mu 1 -volume_fraction 0.5 -B 0.5 -Delta 0.3 -selfavoid_cutoff 0.9 -tao_type nls -relax_refine 0 -relax_cycles 1 -relax_quiet -stability -info :mat"
for np in 1 2; do
  rm -f s$np.json
  mpiexec --oversubscribe -n $np "$exe" $opts -summary s$np.json >log$np 2>&1; rc=$?
  n=$(grep -c "new symbolic product" log$np)
  # one cycle: converged (0) or not (3), never a crash
  if { [ $rc -ne 0 ] && [ $rc -ne 3 ]; } || [ ! -f s$np.json ]; then echo "FAIL np $np: exit $rc"; grep -v "^\[.\] <" log$np | tail -5; fail=1; continue; fi
  if [ "$n" -lt 1 ]; then echo "FAIL np $np: the contacts never changed the Hessian pattern: the case tests nothing"; fail=1; fi
  python3 - s$np.json $np $n <<'PY' || fail=1
import json, math, sys
d = json.load(open(sys.argv[1])); e = d["energy"]
sa, tot = e["selfavoid"], e["total"]
ok = sa is not None and sa != 0 and math.isfinite(sa) and math.isfinite(tot) and d["stability"]["verdict"] in ("stable", "unstable")
print("ok  " if ok else "FAIL", "np %s: %s pattern changes; selfavoid %s, total %s, stability %s" % (sys.argv[2], sys.argv[3], sa, tot, d["stability"]["verdict"]))
sys.exit(0 if ok else 1)
PY
done
[ $fail = 0 ] || exit 1
python3 - s1.json s2.json <<'PY'
import json, sys
a, b = (json.load(open(f)) for f in sys.argv[1:3])
rel = lambda x, y: abs(x - y) / max(abs(x), abs(y))
ea, eb, sa, sb = a["energy"]["total"], b["energy"]["total"], a["stability"], b["stability"]
ok = (a["vertices"] == b["vertices"] and rel(ea, eb) <= 1e-10 and rel(a["energy"]["selfavoid"], b["energy"]["selfavoid"]) <= 1e-7
      and sa["verdict"] == sb["verdict"] and sa["negative_modes"] == sb["negative_modes"] and rel(sa["log_det"], sb["log_det"]) <= 1e-6)
print("ok  " if ok else "FAIL", "1 and 2 ranks: E %r, %r (%.1e); selfavoid %.1e apart; stability %s, %s; log det %.1e apart"
      % (ea, eb, rel(ea, eb), rel(a["energy"]["selfavoid"], b["energy"]["selfavoid"]), sa["verdict"], sb["verdict"], rel(sa["log_det"], sb["log_det"])))
sys.exit(0 if ok else 1)
PY
