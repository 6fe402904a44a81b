#!/bin/bash
# Checkpoint and restart.
#  1. A cylinder (tension + bending) relaxed in short cycles (-relax_cycle_its 1) uninterrupted,
#     and the same run stopped after 1 cycle with -checkpoint, then continued with -restart: the
#     final energies agree to 1e-9 relative (both are converged minima of the same discrete energy).
#  2. SIGTERM during a long run (a jittered level-5 sphere under bending at fixed volume, lmvm,
#     seconds) writes the checkpoint and exits 143; -restart from it runs and keeps the volume.
#  3. SIGINT after a converged relaxation, during -stability (a 65,536-vertex sheet: seconds of
#     factorisations) still writes the relaxed mesh to ermorph-interrupted.h5 and exits 130, with
#     exit_code 130 in the summary; the checkpoint restarts to the same energy.
set -u
exe=${1:?usage: relax_checkpoint.sh ERMORPH}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fail=0
field() { python3 -c "import json,sys;d=json.load(open('$1'));print(eval(sys.argv[1]))" "$2"; }
cyl=(-surface cylinder -surface_refine 2 -surface_radius 0.5 -kappa 1 -mu 1 -kappa_G 0 -relax_cycle_its 1 -relax_quiet)
timeout 60 "$exe" "${cyl[@]}" -summary full.json >log 2>&1 || { echo "FAIL uninterrupted run"; tail log; exit 1; }
# one cycle is not a converged relaxation: exit 3 (not_converged), checkpoint written all the same
timeout 60 "$exe" "${cyl[@]}" -relax_cycles 1 -checkpoint ck.h5 -summary part.json >log 2>&1; rc=$?
[ $rc -eq 3 ] && [ -f ck.h5 ] || { echo "FAIL first part (exit $rc, want 3)"; tail log; exit 1; }
[ -f ck.h5 ] || { echo "FAIL no checkpoint written"; exit 1; }
timeout 60 "$exe" -restart ck.h5 -relax_cycles 50 -summary rest.json >log 2>&1 || { echo "FAIL restart"; tail log; exit 1; }
python3 - <<'PY' || fail=1
import json
f, p, r = (json.load(open(n)) for n in ("full.json", "part.json", "rest.json"))
ef, ep, er = f['energy']['total'], p['energy']['total'], r['energy']['total']
rel = abs(er - ef) / abs(ef)
ok = rel < 1e-9 and p['relax']['cycles'] == 1 and abs(ep - ef) > 1e-8 * abs(ef)
print('ok  ' if ok else 'FAIL', f"checkpoint/restart: uninterrupted {ef:.12g} ({f['relax']['cycles']} cycles), after 1 cycle {ep:.12g}, restarted {er:.12g} ({r['relax']['cycles']} cycles): rel diff {rel:.2g} (want < 1e-9)")
raise SystemExit(0 if ok else 1)
PY
# SIGTERM: the jittered level-5 sphere under lmvm runs 2,000 iterations (4 s on a quiet machine; nls
# now converges in 3 Newton iterations, 0.35 s, before a signal can land); signalled once TAO has
# reported its first iteration (-relax_progress_interval 0: a line per iteration), not after a fixed
# time, which under load could land in start-up before the relaxation (and its handler) runs
sph=(-surface sphere -surface_refine 5 -surface_jitter 0.2 -volume_keep -kappa 1 -kappa_G 0 -tao_type lmvm -relax_progress_interval 0)
t0=$(date +%s)
"$exe" "${sph[@]}" -checkpoint term.h5 -summary term.json >log 2>&1 &
pid=$!
waited=1
for _ in $(seq 1 3000); do grep -q "iteration 1," log && break; kill -0 $pid 2>/dev/null || { waited=0; break; }; sleep 0.1; done
grep -q "iteration 1," log || waited=0
kill -TERM $pid; wait $pid; rc=$?
t1=$(date +%s)
if [ $waited = 0 ]; then echo "FAIL SIGTERM: no first TAO iteration reported in 300 s (or the run ended first)"; tail -5 log; fail=1
elif [ $rc -ne 143 ] || [ ! -f term.h5 ] || ! grep -q "interrupted; writing term.h5" log; then echo "FAIL SIGTERM: exit $rc"; tail -5 log; fail=1
else
  echo "ok   SIGTERM after the first TAO iteration: exit 143 after $((t1 - t0)) s, reason '$(field term.json "d['relax']['reason']")', wrote term.h5"
  V0=$(field term.json "d['volume']")
  # -relax_cycles counts the whole run (a restart continues it): one cycle more than were run
  k=$(field term.json "d['relax']['cycles']")
  timeout 60 "$exe" -restart term.h5 -relax_cycles $((k + 1)) -relax_cycle_its 5 -summary again.json >log 2>&1; rc=$?
  if [ $rc -ne 0 ] && [ $rc -ne 3 ]; then echo "FAIL restart from the SIGTERM checkpoint: exit $rc"; tail -5 log; fail=1
  else
    python3 -c "
import json; a=json.load(open('again.json')); V0=$V0
ok = abs(a['volume']-V0) < 1e-9*V0 and a['relax']['cycles'] == $k + 1
print('ok  ' if ok else 'FAIL', 'restart from the SIGTERM checkpoint: volume', a['volume'], 'vs', V0, 'energy', a['energy']['total'])
raise SystemExit(0 if ok else 1)" || fail=1
  fi
fi
# SIGINT during -stability, sent as soon as the relaxation has reported
sheet=(-surface flat -surface_refine 8 -kappa 1 -mu 1 -kappa_G 0 -surface_jitter 0.01 -stability)
rm -f ermorph-interrupted.h5
"$exe" "${sheet[@]}" -summary late.json >log 2>&1 &
pid=$!
for _ in $(seq 1 3000); do grep -q "relaxation converged" log && break; kill -0 $pid 2>/dev/null || break; sleep 0.1; done
grep -q "relaxation converged" log || { echo "FAIL SIGINT during -stability: the relaxation did not report converged in 300 s"; tail -5 log; fail=1; }
kill -INT $pid; wait $pid; rc=$?
if [ $rc -ne 130 ] || [ ! -f ermorph-interrupted.h5 ] || ! grep -q "interrupted after the relaxation; writing the relaxed mesh to ermorph-interrupted.h5" log \
  || [ "$(field late.json "d['exit_code']")" != 130 ]; then echo "FAIL SIGINT during -stability: exit $rc"; tail -5 log; fail=1
else
  "$exe" -restart ermorph-interrupted.h5 -relax_quiet -options_left no -summary back.json >log 2>&1; rc=$?
  e0=$(field late.json "d['energy']['total']"); e1=$(field back.json "d['energy']['total']")
  if [ $rc -ne 0 ] || ! python3 -c "import sys; sys.exit(abs($e1 - $e0) > 1e-12 * abs($e0))"; then echo "FAIL restart after SIGINT during -stability: exit $rc, E $e1 vs $e0"; fail=1
  else echo "ok   SIGINT during -stability: exit 130, ermorph-interrupted.h5 restarts to E $e1 (was $e0)"; fi
fi
exit $fail
