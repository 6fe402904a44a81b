#!/bin/bash
# TAO's own derivative checks on the gauge-reduced problem (-tao_test_gradient, -tao_test_hessian):
# a jittered sphere at fixed volume (the constrained Hessian is a shell; its FD check must pass,
# the "for preconditioner" line compares the sparse part, which differs by rank two by design),
# two Surface Evolver files with two bodies each (bordered by both constraints, or by the one
# independent constraint when the bodies fill the cell), and a helicoid and the parking garage with free edges (tension, line tension, kappa_G, bending),
# whose edge conormal columns carry the nearby rows (the default edge-following gauge).
# Accepted: ||H - Hfd||_F/||H||_F < 1e-6 (TAO's colored FD Hessian agrees to ~1e-8 when right;
# an error in a term gives O(1e-2)), and ||G - Gfd||/||G|| < 1e-5 with -tao_fd_delta 1e-6
# (forward differences: truncation ~ h |H|/|G|, round-off ~ eps |E| / h).
set -u
exe=${1:?usage: relax_derivatives.sh ERMORPH}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fail=0
check() { # name, options...
  local name=$1; shift
  timeout 60 "$exe" "$@" -relax_cycles 1 -relax_cycle_its 1 -relax_quiet -tao_test_gradient -tao_test_hessian -tao_fd_delta 1e-6 >log 2>&1
  local g h
  g=$(grep -m1 "2-norm ||G - Gfd||/||G||" log | sed 's/.*||G|| = \([^,]*\),.*/\1/')
  h=$(grep -m1 "||H - Hfd||_F/||H||_F" log | sed 's/.*||H||_F = \([^,]*\),.*/\1/')
  if [ -z "$g" ] || [ -z "$h" ]; then echo "FAIL $name: no test output"; cat log; fail=1; return; fi
  if awk -v g="$g" -v h="$h" 'BEGIN{exit !(g < 1e-5 && h < 1e-6)}'; then echo "ok   $name: gradient $g, Hessian $h"
  else echo "FAIL $name: gradient $g (want < 1e-5), Hessian $h (want < 1e-6)"; fail=1; fi
}
check sphere_volume -surface sphere -surface_refine 1 -surface_jitter 0.1 -volume_keep -kappa 1 -kappa_G 0 -mu 0.5
check helicoid_edges -surface helicoid -surface_refine 0 -mu 0.5 -gamma 0.3 -kappa 1 -kappa_G -1
check garage_edges -phase helicoid -phase_refine 0 -mu 8 -gamma 3 -kappa 5 -kappa_G -1
check schwarzp_volume -surface schwarzp -surface_refine 1 -mu 1 -kappa 0.1 -kappa_G 0 -volume_fraction 0.5
# several bodies: two independent volumes (two cubes), and two bodies filling the cell (one implied)
data=${ERM_TEST_DATA:?ERM_TEST_DATA must point to tests/data}
check two_bodies -mesh_file "$data/twocubes.fe" -mu 1 -kappa 0.1 -kappa_G 0
check labyrinths -mesh_file "$data/schwarzp_bodies.fe" -mu 1 -kappa 0.1 -kappa_G 0
exit $fail
