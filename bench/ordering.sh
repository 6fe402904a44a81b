#!/usr/bin/env bash
# -ordering natural vs metis on one rank: factor entries and time of the Newton factorisation of
# the reduced Hessian (MUMPS Cholesky, the relax default, and PETSc's own Cholesky in matrix
# order), and the energy+gradient time (memory locality). Icospheres under tension, 3 NLS iterations.
# usage: [SOLVERS="mumps petsc"] bench/ordering.sh [ERMORPH] [LEVELS]
set -euo pipefail
ermorph=$(realpath "${1:-build/ermorph}") levels=${2:-"4 5 6"}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work"
printf "%-6s %-9s %-8s %-7s %-12s %-8s %-10s %-10s\n" level vertices ordering solver factor_nnz factors factor_s eg_s
for n in $levels; do
  for o in natural metis; do
    for solver in ${SOLVERS:-mumps petsc}; do
      if [ $solver = petsc ] && [ $o = natural ] && [ $n -gt 4 ]; then echo "$n  petsc natural: skipped (minutes per factorisation)"; continue; fi
      extra=""; [ $solver = petsc ] && extra="-tao_nls_pc_type cholesky -tao_nls_pc_factor_mat_solver_type petsc -tao_nls_pc_factor_mat_ordering_type natural"
      "$ermorph" -surface sphere -surface_refine $n -mu 1 -relax_quiet -relax_cycles 1 -tao_max_it 3 -ordering $o $extra \
        -tao_nls_ksp_view -log_view -summary s.json >log 2>&1 || { echo "level $n $o $solver: failed"; continue; }
      nnz=$(grep -m1 "INFOG(29)" log | awk '{print $NF}' || true)
      [ -z "$nnz" ] && nnz=$(grep -m1 -A10 "Factored matrix follows" log | grep -m1 -oE "total: nonzeros=[0-9]+" | grep -oE "[0-9]+$")
      # MatCholFctrNum: count, max time
      read -r cnt tim < <(awk '/^MatCholFctrNum/{print $2, $4}' log)  || { echo "level $n $o $solver: no factorisation logged"; continue; }
      eg=$("$ermorph" -surface sphere -surface_refine $n -mu 1 -eval_only -eval_repeat 5 -ordering $o -summary e.json >/dev/null 2>&1 && python3 -c "import json;print('%.4g'%json.load(open('e.json'))['timing']['energy_gradient_s'])")
      python3 -c "import json,sys;d=json.load(open('s.json'));print('%-6s %-9d %-8s %-7s %-12s %-8s %-10.4g %-10s'%('$n',d['vertices'],'$o','$solver','$nnz','$cnt',float('$tim')/max(1,int('$cnt')),'$eg'))"
    done
  done
done
