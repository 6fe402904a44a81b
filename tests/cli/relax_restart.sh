#!/bin/bash
# A restart continues the run it was taken from (README, "Checkpoints"): the checkpoint records the
# level, the cycles, what is left of the refinement chain and the volume target, so
# interrupted-then-restarted equals uninterrupted: the same vertex count and the energy within 1e-8
# relative. A periodic cylinder refined twice (320 -> 1280 -> 5120 vertices), stopped
#  1. by -relax_cycles 3 (at level 1) with -checkpoint, then restarted with -relax_cycles 50;
#  2. by SIGINT once it has reached level 1: exit 130, then restarted;
#  3. by SIGTERM, then a second SIGTERM while the checkpoint is written: exit 143, and the checkpoint
#     restarts to the same result.
set -u
exe=${1:?usage: relax_restart.sh ERMORPH}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fail=0
cyl=(-surface cylinder -surface_refine 1 -surface_radius 0.5 -kappa 1 -mu 1 -kappa_G 0 -relax_cycle_its 2 -relax_refine 2)
same() { # name, summary of the restarted run
  python3 - "$1" "$2" <<'PY' || fail=1
import json, sys
name, path = sys.argv[1], sys.argv[2]
f, r = json.load(open('full.json')), json.load(open(path))
ef, er = f['energy']['total'], r['energy']['total']
rel = abs(er - ef) / abs(ef)
ok = r['vertices'] == f['vertices'] and rel < 1e-8 and r['relax']['refine_level'] == f['relax']['refine_level']
print('ok  ' if ok else 'FAIL', f"{name}: uninterrupted {f['vertices']} vertices, E {ef:.12g}; restarted {r['vertices']} vertices, E {er:.12g} (rel diff {rel:.2g}, want < 1e-8), level {r['relax']['refine_level']}")
raise SystemExit(0 if ok else 1)
PY
}
timeout 120 "$exe" "${cyl[@]}" -relax_quiet -summary full.json >log 2>&1 || { echo "FAIL uninterrupted run: exit $?"; tail -5 log; exit 1; }

timeout 120 "$exe" "${cyl[@]}" -relax_quiet -relax_cycles 3 -checkpoint ck.h5 >log 2>&1
timeout 120 "$exe" -restart ck.h5 -relax_cycles 50 -relax_quiet -summary rest.json >log 2>&1 || { echo "FAIL restart after -relax_cycles 3: exit $?"; tail -5 log; fail=1; }
[ -f rest.json ] && same "stopped after 3 cycles, restarted" rest.json

# SIGINT once level 1 is reached (the log says so), not after a fixed time: the machine may be slow
interrupt() { # signal, second signal delay or "", checkpoint, log
  local sig=$1 second=$2 ck=$3 lg=$4
  "$exe" "${cyl[@]}" -checkpoint "$ck" >"$lg" 2>&1 &
  local pid=$!
  for _ in $(seq 600); do grep -q "relax cycle .* level 1/" "$lg" && break; sleep 0.1; done
  kill -"$sig" $pid
  if [ -n "$second" ]; then
    for _ in $(seq 600); do grep -q "interrupted; writing" "$lg" && break; sleep 0.01; done
    kill -"$sig" $pid 2>/dev/null
  fi
  wait $pid
}
interrupt INT "" int.h5 int.log; rc=$?
if [ $rc -eq 130 ] && [ -f int.h5 ]; then echo "ok   SIGINT: exit 130, checkpoint written"
else echo "FAIL SIGINT: exit $rc (want 130)"; tail -3 int.log; fail=1; fi
timeout 120 "$exe" -restart int.h5 -relax_quiet -summary int.json >log 2>&1 || { echo "FAIL restart after SIGINT: exit $?"; tail -5 log; fail=1; }
[ -f int.json ] && same "SIGINT at level 1, restarted" int.json

interrupt TERM second term.h5 term.log; rc=$?
if [ $rc -eq 143 ] && [ -f term.h5 ] && ! compgen -G "term.h5.tmp.*" >/dev/null; then echo "ok   SIGTERM twice: exit 143, checkpoint complete, no temporary left"
else echo "FAIL SIGTERM twice: exit $rc (want 143)"; tail -3 term.log; fail=1; fi
timeout 120 "$exe" -restart term.h5 -relax_quiet -summary term.json >log 2>&1 || { echo "FAIL restart after SIGTERM: exit $?"; tail -5 log; fail=1; }
[ -f term.json ] && same "SIGTERM twice, restarted" term.json
exit $fail
