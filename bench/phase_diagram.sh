#!/usr/bin/env bash
# Phase-diagram benchmark (docs/benchmarks.md, "Phase diagram"): the docs diagram
# (docs/phase-diagram.md: 4 x 9 points, flat, sponge, flat_mesh, sponge_mesh, kappa = kappa_G = 5,
# B = 1, Delta = 0.1) on 1 and 2 ranks: wall time, time per point, median time per phase; then the
# accuracy of each f from a refinement study (-diagram_refine 0, 1, 2 at mu = 0.1).
# usage: bench/phase_diagram.sh [ERMORPH] [OUTDIR]   (run on a quiet machine; -j2 at most)
set -euo pipefail
exe=${1:-build/ermorph}
out=${2:-bench/out/phase_diagram}
mkdir -p "$out"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
common=(-phase_diagram -diagram_x 0.05:3:4 -diagram_mu -1:1:9 -diagram_phases flat,sponge,flat_mesh,sponge_mesh
  -diagram_lambda_range 0.8,8 -kappa 5 -kappa_G 5 -B 1 -Delta 0.1)
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
for np in 1 2; do
  rm -f "$out/np$np.csv"
  t0=$(date +%s.%N)
  mpiexec -n $np --oversubscribe "$exe" "${common[@]}" -diagram_refine 1 -diagram_csv "$out/np$np.csv" >"$out/np$np.log" 2>&1
  t1=$(date +%s.%N)
  wall=$(echo "$t1 - $t0" | bc -l)
  npts=$(sed 1d "$out/np$np.csv" | cut -d, -f1,2 | sort -u | wc -l)
  printf "np %d: %d points, wall %.2f s, %.3f s per point\n" $np "$npts" "$wall" "$(echo "$wall / $npts" | bc -l)"
  for ph in flat sponge flat_mesh sponge_mesh; do
    printf "  %-12s median %.3g s per point\n" $ph "$(awk -F, -v p=$ph '$3 == p {print $14}' "$out/np$np.csv" | median)"
  done
done
echo "refinement study at x = 1, mu = 0.1 (f per level; the difference to the finest level is the error estimate)"
for lev in 0 1 2; do
  rm -f "$out/ref$lev.csv"
  "$exe" "${common[@]}" -diagram_x 1:1:1 -diagram_mu 0.1:0.1:1 -diagram_refine $lev -diagram_csv "$out/ref$lev.csv" >"$out/ref$lev.log" 2>&1
  awk -F, -v l=$lev 'NR > 1 {printf "  level %d %-12s f %.10g  %s %s  %s  %s s\n", l, $3, $5, $7, $8, $9, $14}' "$out/ref$lev.csv"
done
