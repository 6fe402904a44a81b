#!/bin/bash
# Newton with CG + BoomerAMG (the default beyond -relax_newton_amg_min reduced unknowns when the
# scene has no bending) reaches the same discrete minimum as MUMPS Cholesky: Schwarz P (tension,
# volume fraction 0.5) at level 4, forced onto the AMG path with -relax_newton_amg_min 0, also on
# 2 ranks. The areas agree to the relaxation tolerance (|g| ~ 1e-8 on an O(1) area: 1e-9
# relative allowed), the volume is held, and the run says which solver it used (-info).
# -relax_remesh 0: a remesh between cycles makes the discrete problem depend on how many cycles a
# solver took (a level that one solver ends in one cycle and the other in two is remeshed in
# between); without it both solve the same problem at each level. -relax_level_tol 0 for the same
# reason: an intermediate level that stops at 0.01 of its first |g| ends where the solver's path
# took it, and the next level refines that state (1.3e-9 relative apart at the end).
set -u
exe=${1:?usage: relax_newton_amg.sh ERMORPH}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
p="-surface schwarzp -surface_refine 1 -mu 1 -kappa 0 -kappa_G 0 -volume_fraction 0.5 -relax_refine 3 -relax_remesh 0 -relax_level_tol 0 -relax_quiet"
"$exe" $p -summary direct.json >log.direct 2>&1 || { echo "FAIL MUMPS run"; tail -5 log.direct; exit 1; }
"$exe" $p -relax_newton_amg_min 0 -info :tao -summary amg.json >log.amg 2>&1 || { echo "FAIL AMG run"; tail -5 log.amg; exit 1; }
mpiexec -n 2 "$exe" $p -relax_newton_amg_min 0 -summary amg2.json >log.amg2 2>&1 || { echo "FAIL AMG run on 2 ranks"; tail -5 log.amg2; exit 1; }
grep -q "CG + BoomerAMG" log.amg || { echo "FAIL: the AMG run did not report CG + BoomerAMG"; exit 1; }
python3 - <<'PY'
import json
d, a, a2 = (json.load(open(f)) for f in ('direct.json', 'amg.json', 'amg2.json'))
ok = True
for name, x in (('1 rank', a), ('2 ranks', a2)):
    rel = abs(x['area'] - d['area']) / d['area']
    good = rel < 1e-9 and abs(x['volume'] - 0.5) < 1e-10 and x['relax']['reason'].startswith('CONVERGED')
    ok &= good
    print(f"{'ok  ' if good else 'FAIL'} AMG ({name}): area {x['area']:.12f} vs MUMPS {d['area']:.12f} (rel. {rel:.1e}), volume {x['volume']:.12f}, {x['relax']['reason']}, {x['relax']['hessian_linear_iterations']} CG iterations")
raise SystemExit(0 if ok else 1)
PY
