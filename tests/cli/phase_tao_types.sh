#!/bin/bash
# Every -phase relaxes through one refinement (-relax_refine 1, small levels) with -tao_type nls,
# lmvm and blmvm, in the region where it is bounded (docs/phases.md, "TAO types"): each run
# reaches refine level 1, keeps the phase's topology (Euler characteristic, boundary loops,
# junctions; segment and edge counts may change by remeshing) and ends at a finite energy; a run
# whose last TAO cycle did not converge has the verdict not_converged, exit status 3 and a stated
# cause (stalled_levels > 0: the no-progress rule; or all -relax_cycles used); every other run
# converged and exits 0. Energies, relative to |E_nls| (level 1):
#  - converged runs agree with nls to the spread of the gauge-restricted minima they reach:
#    flat, sponge, droplet, nematic, yjunction settle in the same cycles as nls (measured
#    |dE| <= 2e-13 relative): 1e-8 (TAO's grtol); saddle: lmvm/blmvm take more cycles (each cycle's
#    gauge, with the edge-following rows, lets the vertices redistribute) and remesh to 103
#    vertices: measured 1.0e-5 (main) and 7.9e-6 (fused kernels) relative: 2e-5, far below the
#    discretisation error (E moves by 5e-4 per level).
#  - a run that did not converge (the helicoid's lmvm/blmvm: 16-20 cycles of 200 iterations,
#    DIVERGED_MAXITS or a line-search failure at |g| ~ 1e-4) is at no stationary point, and its
#    level-0 cycles may remesh (the fused kernels' lmvm: 284 -> 252 vertices after a line-search
#    failure, then 988 at level 1): its energy is determined only to level 1's discretisation
#    error, estimated by nls's levels 0 and 1 as |E_1 - E_0| / 3 (second order; helicoid 0.19, 4e-3
#    relative). Measured |dE| 0.004 (main, 1 rank), 0.038 (main, 2 ranks), 0.014 (fused, 1 rank),
#    0.004 (fused, 2 ranks): the old 2e-4 relative bound (9e-3) held on one path only.
set -u
exe=${1:?usage: phase_tao_types.sh ERMORPH}
src=${ERM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
declare -A opts
opts[flat]="-options_file $src/options/flat.opts -phase_refine 1 -stability 0 -vtu flat.vtu"
opts[sponge]="-options_file $src/tests/regress/phase_sponge.opts"
opts[droplet]="-phase droplet -droplet_radius 0.3 -cell_size 1 -phase_refine 1 -kappa 5 -kappa_G 5 -mu 1 -gamma 2 -volume_keep"
opts[nematic]="-phase nematic -nematic_spacing 0.8 -nematic_length 1.2 -phase_refine 1 -tubule_gamma 1.5 -mu 5"
opts[helicoid]="-options_file $src/tests/regress/phase_helicoid_stable.opts"
opts[yjunction]="-phase yjunction -cell_size 1 -patch_size 0.2 -phase_refine 1 -kappa 5 -kappa_G -1 -mu 0.3 -gamma 0.5 -tubule_gamma 0.9"
opts[saddle]="-phase saddle -saddle_net flat -cell_size 1,1,0.5 -patch_size 0.25 -phase_refine 1 -kappa 5 -kappa_G -1 -mu 1 -gamma 0.5 -tubule_gamma 0.9"
phases="flat sponge droplet nematic helicoid yjunction saddle"
fail=0
for ph in $phases; do
  for t in nls lmvm blmvm; do
    # shellcheck disable=SC2086
    "$exe" ${opts[$ph]} -relax_refine 1 -relax_cycles 20 -tao_type $t -relax_quiet -summary $ph.$t.json >$ph.$t.log 2>&1
    rc=$?; echo $rc >$ph.$t.rc
    [ $rc -eq 0 ] || [ $rc -eq 3 ] || { echo "FAIL $ph $t: exit $rc"; tail -3 $ph.$t.log; fail=1; }
  done
done
for ph in $phases; do
  # shellcheck disable=SC2086
  "$exe" ${opts[$ph]} -relax_refine 0 -relax_cycles 20 -tao_type nls -relax_quiet -summary $ph.level0.json >$ph.level0.log 2>&1 ||
    { echo "FAIL $ph nls level 0: exit $?"; tail -3 $ph.level0.log; fail=1; }
done
python3 - $phases <<'PY' || fail=1
import json, math, sys
# topology per phase: chi, boundary loops, junctions (docs/phases.md, "Topology")
top = {'flat': (0, 0, 0), 'sponge': (-4, 0, 0), 'droplet': (2, 0, 0), 'nematic': (0, 0, 0),
       'helicoid': (-4, 4, 0), 'yjunction': (2, 2, 6), 'saddle': (1, 1, 4)}
rtol = {'saddle': 2e-5}
ok = True
for ph in sys.argv[1:]:
    ref = None
    for t in ('nls', 'lmvm', 'blmvm'):
        try: s = json.load(open(f'{ph}.{t}.json'))
        except (OSError, ValueError): print(f'FAIL {ph} {t}: no summary'); ok = False; continue
        r, E = s['relax'], s['energy']['total']
        rc = int(open(f'{ph}.{t}.rc').read())
        got = (s['euler_characteristic'], s['boundary_loops'], s['junctions'])
        conv = r['reason'].startswith('CONVERGED')
        if t == 'nls': ref = E
        try: E0 = json.load(open(f'{ph}.level0.json'))['energy']['total']
        except (OSError, ValueError, KeyError): E0 = None
        if ref is None or E0 is None: tol = -1
        else: tol = rtol.get(ph, 1e-8) * abs(ref) if conv else abs(ref - E0) / 3
        good = (r['tao_type'] == t and r['refine_level'] == 1 and got == top[ph] and E is not None and math.isfinite(E)
                and abs(E - ref) <= tol and (ph != 'nematic' or s['tubule_segments'] > 0) and (t != 'nls' or conv)
                and (conv or r['stalled_levels'] > 0 or r['cycles'] == 20)  # the cause of a non-converged end is stated
                and (r['verdict'] == 'converged') == r['reason'].startswith('CONVERGED') and rc == (0 if r['verdict'] == 'converged' else 3))
        ok &= good
        print('ok  ' if good else 'FAIL', f"{ph:9s} {t:5s}: level {r['refine_level']}, {s['vertices']} vertices, E {E:.10f} "
              f"(nls {ref:.10f}, |dE| {abs(E - ref):.1e} <= {tol:.1e}), chi/loops/junctions {got} (want {top[ph]}), "
              f"{r['reason']}, {r['verdict']} (exit {rc}), {r['cycles']} cycles, {r['iterations']} its, {r['stalled_levels']} stalled, {r['seconds']:.2f} s")
raise SystemExit(0 if ok else 1)
PY
exit $fail
