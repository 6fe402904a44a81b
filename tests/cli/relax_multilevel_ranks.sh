#!/bin/bash
# The multilevel start of a fine input on 1 and 2 ranks (docs/relax.md, "Fine and imported
# starts", "On several processes"): on 2 ranks the coarse levels are solved on rank 0 alone on the
# input gathered in its serial order, so they take the serial run's steps bit for bit (the level
# lines, printed once, are the same text to 12 digits), and the input then relaxes in parallel from
# the serial run's start. Checked for
#  - Schwarz P from the level-4 generator (kappa 0, mu 1, V = 1/2; one coarse level of 1,535):
#    converged with the input's 6,140 vertices; its final Newton cycle converges quadratically
#    from the same start, so 2 ranks end on the serial energy and area to round-off (measured
#    4e-16 relative; the bound 1e-12);
#  - the jittered level-4 sphere (jitter 0.01, kappa 1, V = 3.5; one coarse level of 640):
#    converged with its 2,562 vertices. Its first input cycle is a stalled Newton cycle on an
#    indefinite Kpre (STCG meets negative curvature on 1 rank and not on 2, where MUMPS pivots
#    differently), so the ranks stop it at different points and the next cycle converges to
#    different members of the family of stationary points the normal gauge leaves (the vertex
#    distribution along the surface): measured 4.1e-8 relative apart, where the start without the
#    multilevel levels ends 4.5e-6 away and the level's discretisation error (against 8 pi) is
#    1.2e-3. The bound: 1e-6 relative.
set -u
exe=${1:?usage: relax_multilevel_ranks.sh ERMORPH}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fail=0
# compare NAME LEVELS VERTICES RELTOL options...: 1 and 2 ranks
compare() {
  local name=$1 levels=$2 nv=$3 tol=$4; shift 4
  for np in 1 2; do
    mpiexec -n $np "$exe" "$@" -relax_progress_interval -1 -summary "$name$np.json" >"$name$np.log" 2>&1
    echo $? >"$name$np.rc"
  done
  python3 - "$name" "$levels" "$nv" "$tol" <<'PY' || fail=1
import json, re, sys
name, levels, nv, tol = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
ok, runs = True, []
for np in (1, 2):
    rc = int(open(f'{name}{np}.rc').read())
    log = open(f'{name}{np}.log').read()
    try:
        d = json.load(open(f'{name}{np}.json'))
    except (OSError, ValueError):
        print(f'FAIL {name} np {np}: exit {rc}, no summary'); sys.exit(1)
    lines = re.findall(r'^relax: multilevel level .*$', log, re.M)
    good = (rc == 0 and d['relax']['verdict'] == 'converged' and d['vertices'] == nv
            and f'relax: multilevel start: {levels} coarse levels' in log and 'abandoned' not in log
            and len(lines) == int(levels) and log.count('relax: multilevel start:') == 1)
    print('ok  ' if good else 'FAIL', f"{name} np {np}: exit {rc}, {d['relax']['verdict']}, {d['vertices']} vertices, "
          f"E {d['energy']['total']!r}, area {d['area']!r}, {d['relax']['cycles']} cycles, {d['relax']['iterations']} its")
    ok = ok and good
    runs.append((d, lines))
(a, la), (b, lb) = runs
dE = abs(a['energy']['total'] - b['energy']['total']) / abs(a['energy']['total'])
dA = abs(a['area'] - b['area']) / abs(a['area'])
same = la == lb and dE <= tol and dA <= tol
print('ok  ' if same else 'FAIL', f'{name}: 2 ranks against 1: E {dE:.1e}, area {dA:.1e} relative (bound {tol:g}); '
      f'coarse level lines {"the same" if la == lb else "differ: " + repr(la) + " / " + repr(lb)}')
sys.exit(0 if ok and same else 1)
PY
}
compare schwarzp4 1 6140 1e-12 \
  -surface schwarzp -kappa 0 -kappa_G 0 -mu 1 -volume_fraction 0.5 -surface_refine 4 -relax_refine 0
compare sphere_jitter4 1 2562 1e-6 \
  -surface sphere -surface_refine 4 -surface_jitter 0.01 -kappa 1 -kappa_G 0 -volume 3.5
exit $fail
