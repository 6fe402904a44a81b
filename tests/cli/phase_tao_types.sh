#!/bin/bash
# Every -phase relaxes through one refinement (-relax_refine 1, small levels) with -tao_type nls,
# lmvm and blmvm, in the region where it is bounded (docs/phases.md, "TAO types"): each run
# reaches refine level 1, keeps the phase's topology (Euler characteristic, boundary loops,
# junctions; segment and edge counts may change by remeshing) and ends at a finite energy that
# agrees with nls's; a run whose last TAO cycle did not converge reports stalled_levels > 0, the verdict not_converged and exit status 3; every other run converged and exits 0. Tolerances (relative to |E_nls|), from the measured spread:
#  - flat, sponge, droplet, nematic, yjunction: lmvm/blmvm settle in the same cycles as nls, so they
#    reach the same gauge-restricted minimum; measured |dE| <= 2e-13 relative: 1e-8 (TAO's grtol).
#  - saddle: lmvm/blmvm take more cycles (each cycle's gauge, with the edge-following rows, lets
#    the vertices redistribute to another gauge-restricted minimum): measured 1.6e-6 (lmvm) and
#    4.7e-6 (blmvm) relative against an nls run that remeshed after a rigid drift; nls now settles
#    without that remesh (the drift is not counted as a move), 1.0e-5 relative: 2e-5, far below the
#    discretisation error (E moves by 5e-4 per level).
#  - helicoid: the same, 16 cycles (200 iterations each, the last ones stopped by no progress or a
#    line-search failure): measured -8.9e-5 relative (lmvm lower): 2e-4; E moves by 1e-2 per level.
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
python3 - $phases <<'PY' || fail=1
import json, math, sys
# topology per phase: chi, boundary loops, junctions (docs/phases.md, "Topology")
top = {'flat': (0, 0, 0), 'sponge': (-4, 0, 0), 'droplet': (2, 0, 0), 'nematic': (0, 0, 0),
       'helicoid': (-4, 4, 0), 'yjunction': (2, 2, 6), 'saddle': (1, 1, 4)}
rtol = {'saddle': 2e-5, 'helicoid': 2e-4}
ok = True
for ph in sys.argv[1:]:
    ref = None
    for t in ('nls', 'lmvm', 'blmvm'):
        try: s = json.load(open(f'{ph}.{t}.json'))
        except (OSError, ValueError): print(f'FAIL {ph} {t}: no summary'); ok = False; continue
        r, E = s['relax'], s['energy']['total']
        rc = int(open(f'{ph}.{t}.rc').read())
        got = (s['euler_characteristic'], s['boundary_loops'], s['junctions'])
        if t == 'nls': ref = E
        tol = rtol.get(ph, 1e-8) * abs(ref) if ref is not None else 0
        good = (r['tao_type'] == t and r['refine_level'] == 1 and got == top[ph] and E is not None and math.isfinite(E)
                and ref is not None and abs(E - ref) <= tol and (ph != 'nematic' or s['tubule_segments'] > 0)
                and (r['stalled_levels'] > 0 or r['reason'].startswith('CONVERGED'))  # a stall is reported (an intermediate level's too)
                and (r['verdict'] == 'converged') == r['reason'].startswith('CONVERGED') and rc == (0 if r['verdict'] == 'converged' else 3))
        ok &= good
        print('ok  ' if good else 'FAIL', f"{ph:9s} {t:5s}: level {r['refine_level']}, {s['vertices']} vertices, E {E:.10f} "
              f"(nls {ref:.10f}, |dE| {abs(E - ref):.1e} <= {tol:.1e}), chi/loops/junctions {got} (want {top[ph]}), "
              f"{r['reason']}, {r['verdict']} (exit {rc}), {r['cycles']} cycles, {r['iterations']} its, {r['stalled_levels']} stalled, {r['seconds']:.2f} s")
raise SystemExit(0 if ok else 1)
PY
exit $fail
