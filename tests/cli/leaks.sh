#!/bin/bash
# No leaks (PETSc's -malloc_debug -malloc_dump lists every PETSc allocation left at exit, one line
# "[rank] N bytes ..." each): a relaxed, refined and certified sponge (serial and on 2 ranks, where
# the mesh is distributed), and a 2 x 2 phase-diagram sweep under both mesh protocols: paper (all
# seven phases, the junctions' pinned meshes relaxed and certified, some of them uncertified) and
# relaxed (lattice optimisation; the yjunction and saddle meet collapsed faces and failed line
# searches); and the multilevel start of a fine Schwarz P on 2 ranks (its coarse level solved on
# rank 0 alone). Any leak line, or a run that does not exit 0, fails.
set -u
exe=${1:?usage: leaks.sh ERMORPH}
case $exe in /*) ;; *) exe=$(pwd)/$exe ;; esac
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fail=0
check() { # name, command...
  local name=$1; shift
  "$@" -malloc_debug -malloc_dump >log 2>&1; rc=$?
  n=$(grep -cE "^\[ *[0-9]+\] ?[0-9]+ bytes " log)
  if [ $rc -eq 0 ] && [ "$n" -eq 0 ]; then echo "ok   $name: exit 0, nothing left allocated"
  else echo "FAIL $name: exit $rc, $n allocations left"; grep -E " bytes " log | sed 's/^\[ *[0-9]*\] *[0-9]* bytes //' | sort | uniq -c | sort -rn | head -8; tail -3 log; fail=1; fi
}
sponge=(-phase sponge -relax_refine 1 -stability -relax_quiet -summary s.json)
sweep=(-phase_diagram -options_file "$here/../../options/diagram_test.opts" -diagram_x 1:2:2 -diagram_mu 0.1:0.2:2 -diagram_refine 0)
check sponge "$exe" "${sponge[@]}"
check sponge.np2 mpiexec -n 2 --oversubscribe "$exe" "${sponge[@]}"
check multilevel.np2 mpiexec -n 2 --oversubscribe "$exe" -surface schwarzp -surface_refine 4 -relax_refine 0 -kappa 0 -kappa_G 0 -mu 1 -volume_fraction 0.5 -relax_quiet
check sweep_paper "$exe" "${sweep[@]}" -diagram_csv paper.csv
check sweep_relaxed "$exe" "${sweep[@]}" -diagram_protocol relaxed -diagram_phases flat,sponge,yjunction,saddle -diagram_csv relaxed.csv
exit $fail
