#!/bin/bash
# STCG after an exact restricted Newton step (docs/relax.md, "The step after an exact iteration").
# The jittered level-3 sphere (bending, held volume, no multilevel start): its second Newton step
# is restricted with the translations deflated, and the residual left after the exact first Krylov
# iteration lies along the translations (2.8e-5 of |b|, above rtol 1e-5) with z = 0. STCG then
# reported DIVERGED_BREAKDOWN (beta = 0), NLS took it for an indefinite Hessian and shifted K for
# the rest of the cycle (main 6fd6419: 108 Newton iterations, 104 of them on K shifted). Now the KSP
# test in the natural norm ends that solve as converged:
#  - no Newton solve ends DIVERGED_BREAKDOWN, and at least one ends on "the step is final" after
#    a factorisation restricted with the translations deflated;
#  - the run converges (exit 0) at a minimum by the inertia, in at most 30 Newton iterations
#    (15 on this branch; the bound leaves room for the stale-gauge path's cycle count).
set -u
exe=${1:?usage: relax_newton_breakdown.sh ERMORPH}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
# -relax_pin_moebius 0: the Moebius gauge pins the translations from the first cycle, which leaves
# nothing to deflate (it converges in 1 cycle, 6 iterations); the test is of the deflated path
opts=(-surface sphere -surface_refine 3 -surface_jitter 0.01 -kappa 1 -kappa_G 0 -volume 3.5 -relax_multilevel off -relax_pin_moebius 0)
rc=0; timeout 120 "$exe" "${opts[@]}" -tao_nls_ksp_converged_reason -info :ksp,pc -summary s.json >log 2>&1 || rc=$?
python3 - "$rc" <<'PY'
import json, sys
rc = int(sys.argv[1])
log = open('log').read()
try:
    s = json.load(open('s.json'))
except (OSError, ValueError):
    s = {}
relax = s.get('relax', {})
lines = log.splitlines()
final = [i for i, l in enumerate(lines) if 'the step is final' in l]
deflated = any('translations deflated 3' in l for i in final for l in lines[max(0, i - 8):i])
checks = [
    ('exit 0', rc == 0),
    ('verdict converged', relax.get('verdict') == 'converged'),
    ('no DIVERGED_BREAKDOWN', 'DIVERGED_BREAKDOWN' not in log),
    ('a restricted solve with the translations deflated ends as final', bool(final) and deflated),
    ('a minimum by the inertia', 'a minimum (inertia' in log),
    ('<= 30 Newton iterations', 0 < relax.get('iterations', 0) <= 30),
]
fail = 0
for name, ok in checks:
    print(('ok   ' if ok else 'FAIL ') + name)
    fail |= not ok
print(f"exit {rc}, {relax.get('cycles')} cycles, {relax.get('iterations')} its, E {s.get('energy', {}).get('total')}, "
      f"{len(final)} solves ended as final, {log.count('K is shifted')} shifted factorisations")
sys.exit(1 if fail else 0)
PY
