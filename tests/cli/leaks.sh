#!/bin/bash
# No leaks (PETSc's -malloc_debug -malloc_dump lists every PETSc allocation left at exit): a
# relaxation through a refinement at fixed volume with -stability, and a one-point phase-diagram
# sweep with a relaxed, lattice-optimised phase.
set -u
exe=${1:?usage: leaks.sh ERMORPH}
case $exe in /*) ;; *) exe=$(pwd)/$exe ;; esac
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fail=0
check() { # name, options...
  local name=$1; shift
  "$exe" "$@" -malloc_debug -malloc_dump >log 2>&1; rc=$?
  n=$(grep -cE "^\[ *[0-9]+\] *[0-9]+ bytes" log)
  if [ $rc -eq 0 ] && [ "$n" -eq 0 ]; then echo "ok   $name: exit 0, nothing left allocated"
  else echo "FAIL $name: exit $rc, $n allocations left"; grep -E "bytes" log | sort | uniq -c | sort -rn | head -8; fail=1; fi
}
check relax_stability -surface sphere -surface_refine 1 -volume_keep -relax_refine 1 -stability -relax_quiet -summary s.json
check sweep -phase_diagram -options_file "$here/../../options/diagram_test.opts" \
  -diagram_x 1:1:1 -diagram_mu 0.1:0.1:1 -diagram_phases flat,sponge -diagram_refine 0 -diagram_csv d.csv
exit $fail
