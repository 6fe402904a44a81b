#!/bin/bash
# What a user meets when something is wrong (README, "Exit codes"):
#  - a user's mistake (non-manifold file, unknown phase, bad value, missing options file, -Gamma,
#    a Surface Evolver file with seven unsupported constructs, a Hessian type MatPtAP lacks) prints at most 3 lines, one of them "ermorph: error: ...", with no PETSc trace and no MPI
#    abort message, and exits 1; the same on 2 ranks (under mpiexec -q), printed once;
#  - a non-finite energy (couplings near 1e308) exits 5 and never prints "energy inf";
#  - an option given and never used is warned about, and -options_left no silences it;
#  - -help without a scene prints the options and exits 0 without running anything;
#  - -version prints the CMake project version and the PETSc and SLEPc versions.
set -u
exe=${1:?usage: errors.sh ERMORPH}
case $exe in /*) ;; *) exe=$(pwd)/$exe ;; esac
here=$(cd "$(dirname "$0")" && pwd)
data=${ERM_TEST_DATA:-$here/../data}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
fail=0
bad() { echo "FAIL $*"; sed 's/^/    /' log | head -12; fail=1; }

# name | expected exit code | fragment of the message | options
cases=(
  "nonmanifold|1|shared by 3 faces|-mesh_file $data/bad/nonmanifold_edge.fe"
  "phase_bogus|1|Unknown -phase bogus|-phase bogus"
  "kappa_negative|1|-kappa -3|-kappa -3 -surface sphere -eval_only"
  "options_file_missing|1|nope.opts|-options_file nope.opts"
  "Gamma|1|-tubule_gamma|-Gamma 1"
  "se_unsupported|1|unsupported.fe:27: 'density' not supported|-mesh_file $data/bad/unsupported.fe"
  "mu_1e308_eval|5|not finite|-surface sphere -eval_only -mu 1e308"
  "mu_1e308_relax|5|not finite|-surface sphere -relax_quiet -mu 1e308"
  "pressure_1e308|5|not finite|-surface sphere -relax_quiet -pressure 1e308"
  "kappa_G_1e308|5|not finite|-surface sphere -relax_quiet -kappa_G 1e308"
  "hessian_sbaij_relax|1|only for aij|-surface sphere -surface_refine 1 -kappa 1 -relax_quiet -hessian_mat_type sbaij"
  "hessian_baij_stability|1|only for aij|-surface sphere -surface_refine 1 -kappa 1 -eval_only -stability -hessian_mat_type baij"
)
for c in "${cases[@]}"; do
  IFS='|' read -r name want frag opts <<<"$c"
  for np in 1 2; do
    launch=()
    [ "$np" -gt 1 ] && launch=(mpiexec -q -n "$np")
    # shellcheck disable=SC2086
    timeout 60 "${launch[@]}" "$exe" $opts -summary s.json >log 2>&1
    rc=$?
    lines=$(grep -c . log)
    nerr=$(grep -c "^ermorph: error:" log)
    if [ $rc -ne "$want" ]; then bad "$name np$np: exit $rc, want $want"
    elif [ "$lines" -gt 3 ]; then bad "$name np$np: $lines lines, want at most 3"
    elif [ "$nerr" -ne 1 ]; then bad "$name np$np: $nerr 'ermorph: error:' lines, want 1"
    elif ! grep -qF -- "$frag" log; then bad "$name np$np: no '$frag' in the message"
    elif grep -qE "PETSC ERROR|MPI_ABORT|energy -?inf" log; then bad "$name np$np: a PETSc/MPI dump or an infinite energy"
    elif [ -e s.json ]; then bad "$name np$np: wrote a summary"
    else echo "ok   $name np$np: exit $rc: $(grep '^ermorph: error:' log)"; fi
    rm -f s.json
  done
done

# a message of several lines (seven unsupported constructs): three lines, every construct in them
timeout 60 "$exe" -mesh_file "$data/bad/unsupported.fe" >log 2>&1
n=$(grep -o "unsupported.fe:[0-9]*: '[A-Za-z_]*' not supported" log | wc -l)
if [ "$(grep -c . log)" -eq 3 ] && [ "$n" -eq 7 ] && head -1 log | grep -q "^ermorph: error: .*unsupported.fe:2:" && sed -n 2p log | grep -q "^  .*unsupported.fe:3:"; then echo "ok   a 7-line message prints as 3 lines listing all 7 constructs"
else bad "multi-line message: $(grep -c . log) lines, $n constructs listed (want 3 lines, 7)"; fi

# -debug_errors brings PETSc's trace back
timeout 60 "$exe" -phase bogus -debug_errors >log 2>&1
if grep -q "PETSC ERROR" log; then echo "ok   -debug_errors shows the PETSc trace"; else bad "-debug_errors: no PETSc trace"; fi

# unused options
timeout 60 "$exe" -surface sphere -surface_refine 1 -eval_only -relax_refin 3 >log 2>&1; rc=$?
if [ $rc -eq 0 ] && grep -q "warning: option -relax_refin 3 was given but never used" log; then echo "ok   unused option warned about"
else bad "unused option: exit $rc, no warning"; fi
timeout 60 "$exe" -surface sphere -surface_refine 1 -eval_only -relax_refin 3 -options_left no >log 2>&1; rc=$?
if [ $rc -eq 0 ] && ! grep -q "never used" log; then echo "ok   -options_left no silences it"
else bad "-options_left no: exit $rc, or still warned"; fi
timeout 60 "$exe" -surface sphere -surface_refine 1 -eval_only -log_view >log 2>&1; rc=$?
if [ $rc -ne 0 ] || grep -q "never used" log; then bad "-log_view reported as unused"; else echo "ok   -log_view is not reported as unused"; fi

# -help without a scene: options listed, nothing run, exit 0
timeout 60 "$exe" -help >log 2>&1; rc=$?
if [ $rc -eq 0 ] && grep -q -- "-relax_refine" log && grep -q "Exit codes" log && ! grep -qE "relax cycle|^ermorph: energy|wrote" log; then echo "ok   -help: exit 0, options listed, nothing run"
else bad "-help: exit $rc"; fi

# -version and the summary's version key
want=$(sed -nE 's/^project\(ermorph VERSION ([0-9.]+).*/\1/p' "$here/../../CMakeLists.txt")
timeout 60 "$exe" -version >log 2>&1; rc=$?
if [ $rc -eq 0 ] && grep -qE "^ermorph $want \(PETSc 3\.[0-9]+\.[0-9]+, SLEPc 3\.[0-9]+\.[0-9]+\)$" log && [ "$(grep -c . log)" -eq 1 ]; then echo "ok   -version: $(cat log)"
else bad "-version: exit $rc, want one line 'ermorph $want (PETSc ..., SLEPc ...)'"; fi
timeout 60 "$exe" -surface sphere -surface_refine 0 -eval_only -summary s.json >log 2>&1
got=$(python3 -c "import json; print(json.load(open('s.json'))['version'])" 2>/dev/null)
if [ "$got" = "$want" ]; then echo "ok   summary version $got"; else bad "summary version '$got', want '$want'"; fi
exit $fail
