#!/bin/bash
# Interrupting a run on 2 ranks (README, "Exit codes"). Open MPI's mpiexec does not forward SIGINT
# (it refuses it in ess_base_forward_signals): on Ctrl-C it sends the ranks SIGCONT, then SIGTERM
# after odls_base_sigkill_timeout (1 s), SIGKILL 1 s later, and exits 1 whatever they return. It
# forwards SIGUSR1, and ermorph takes that as its interrupt: every rank stops at the next TAO
# iteration, the checkpoint is written, and mpiexec exits with the ranks' 130.
#  - SIGUSR1 to mpiexec during the relaxation: exit 130, verdict interrupted "by SIGUSR1", a
#    checkpoint that restarts (on 2 ranks) to the uninterrupted run's energy within 1e-7 relative
#    (the restart solves the interrupted level again from where it stopped, and an intermediate
#    level's end state moves the next level's vertices within its -relax_level_tol: 6.6e-9 measured;
#    the level-4 area error is 1.07e-4);
#  - SIGINT to mpiexec: a nonzero exit (Open MPI's 1), never 0.
set -u
exe=${1:?usage: parallel_interrupt.sh ERMORPH}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
fail=0
scene=(-surface schwarzp -surface_refine 1 -mu 1 -kappa 0 -kappa_G 0 -volume_fraction 0.5 -relax_refine 4)
timeout 300 mpiexec -n 2 "$exe" "${scene[@]}" -summary ref.json -relax_quiet >ref.log 2>&1 || { echo "FAIL reference run"; tail -5 ref.log; exit 1; }
start_and_signal() { # signal, log
  mpiexec -n 2 "$exe" "${scene[@]}" -checkpoint c.h5 -summary s.json >"$2" 2>&1 &
  pid=$!
  for _ in $(seq 1 600); do grep -q "^relax cycle  1" "$2" && break; sleep 0.1; done
  kill -"$1" $pid; wait $pid; rc=$?
}
start_and_signal USR1 usr1.log
if [ $rc = 130 ] && [ -f c.h5 ] && grep -q "relaxation interrupted by SIGUSR1" usr1.log; then echo "ok   SIGUSR1 to mpiexec: exit 130, checkpoint written"
else echo "FAIL SIGUSR1 to mpiexec: exit $rc (want 130)"; tail -8 usr1.log; fail=1; fi
v=$(python3 -c "import json;print(json.load(open('s.json'))['relax']['verdict'])" 2>/dev/null)
[ "$v" = interrupted ] && echo "ok   summary verdict interrupted" || { echo "FAIL summary verdict '$v'"; fail=1; }
if timeout 300 mpiexec -n 2 "$exe" -restart c.h5 -summary r.json -relax_quiet >r.log 2>&1; then
  python3 - <<'PY' || fail=1
import json
e, r = json.load(open("r.json"))["energy"]["total"], json.load(open("ref.json"))["energy"]["total"]
ok = abs(e - r) <= 1e-7 * abs(r)
print(("ok   " if ok else "FAIL ") + f"restart on 2 ranks: E {e!r}, uninterrupted {r!r}")
raise SystemExit(0 if ok else 1)
PY
else echo "FAIL restart"; tail -5 r.log; fail=1; fi
rm -f c.h5 s.json
start_and_signal INT int.log
if [ $rc != 0 ]; then echo "ok   SIGINT to mpiexec: exit $rc (nonzero)"; else echo "FAIL SIGINT to mpiexec: exit 0"; fail=1; fi
exit $fail
