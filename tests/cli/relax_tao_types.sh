#!/bin/bash
# Every TAO type a user may pick works: lmvm blmvm nls ntr bncg cg bqnls, on
#  - the sphere at fixed volume (Surface Evolver's cube.fe, volume 1, bending only, 2 refinements,
#    194 vertices; remeshing off as in tests/regress/relax_sphere.opts)
#  - the periodic cylinder (tension + bending, level 2, 1280 vertices)
# Each run must end with a finite energy within 1e-7 relative of the nls answer (all types reach
# the same discrete minimum to 1e-10; first-order types may stop at -relax_cycles with MAXITS,
# which is verdict not_converged and exit 3; every other run converged and exits 0).
# -relax_level_tol 0: each level to TAO's tolerance, so every type refines the same meshes and
# solves the same discrete problem (with the default 0.01 a type's intermediate end state moves the
# next level's refined vertices: the sphere's final energies then differ by up to 4e-6 relative,
# well inside the level's discretisation error 1.6e-2, but not the same minimum).
set -u
exe=${1:?usage: relax_tao_types.sh ERMORPH}
here=$(cd "$(dirname "$0")" && pwd)
se=${ERM_TEST_DATA:-$here/../data}/se
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
cube=$se/cube.fe
[ -f "$cube" ] || { echo "FAIL test input $cube is missing"; exit 1; }
fail=0
run_case() { # name, options...
  local name=$1; shift
  local ref=""
  for t in nls lmvm blmvm ntr bncg cg bqnls; do
    rm -f s.json
    "$exe" "$@" -tao_type $t -relax_quiet -summary s.json >log 2>&1; rc=$?
    if { [ $rc -ne 0 ] && [ $rc -ne 3 ]; } || [ ! -f s.json ]; then echo "FAIL $name $t: exit $rc"; tail -3 log; fail=1; continue; fi
    v=$(python3 -c "import json; print(json.load(open('s.json'))['relax']['verdict'])")
    if [ "$v" != "$([ $rc -eq 0 ] && echo converged || echo not_converged)" ]; then echo "FAIL $name $t: verdict $v with exit $rc"; fail=1; continue; fi
    line=$(python3 -c "
import json, math; d=json.load(open('s.json')); r=d['relax']; E=d['energy']['total']
print('%.12g %s %s %d %d %.3g' % (E if E is not None else float('nan'), r['tao_type'], r['reason'].replace(' ','_'), r['cycles'], r['iterations'], r['seconds']))")
    set -- "$@"; read -r E tt reason cyc its sec <<<"$line"
    [ -z "$ref" ] && ref=$E
    if [ "$tt" = "$t" ] && awk -v e="$E" -v r="$ref" 'BEGIN{d=e-r; if(d<0)d=-d; exit !(e==e && d <= 1e-7*(r<0?-r:r))}'; then
      echo "ok   $name $t: E $E (nls $ref), $reason, $cyc cycles, $its its, $sec s"
    else echo "FAIL $name $t: E $E type $tt (nls $ref)"; fail=1; fi
  done
}
run_case sphere_volume -mesh_file "$cube" -kappa 1 -kappa_G 0 -relax_refine 2 -relax_remesh 0 -relax_level_tol 0
run_case cylinder -surface cylinder -surface_refine 2 -surface_radius 0.5 -kappa 1 -mu 1 -kappa_G 0
exit $fail
