#!/usr/bin/env bash
# Phase-diagram benchmark (docs/benchmarks.md, "Phase diagram"): the headline maps of
# docs/phase-diagram.md at kappa = kappa_G = 5, x = 0.05..20 log-spaced, mu in [-2, 2]:
#   paper protocol, all seven phases, 15 x 15, every row's mesh relaxed and certified, lines;
#   relaxed protocol, all seven phases, N x N (default 8; 15 takes hours on a shared machine).
# Wall time, time per point, median time per phase (the `seconds` column).
# usage: bench/phase_diagram.sh [ERMORPH] [OUTDIR] [NRELAXED] [NP]   (run on a quiet machine)
set -euo pipefail
exe=${1:-build/ermorph}
out=${2:-bench/out/phase_diagram}
nr=${3:-8}
np=${4:-2}
mkdir -p "$out"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
run() { # name protocol n extra...
  local name=$1 proto=$2 n=$3
  shift 3
  rm -f "$out/$name.csv" "$out/${name}_lines.csv"
  local t0 t1
  t0=$(date +%s.%N)
  mpiexec -n "$np" --oversubscribe "$exe" -phase_diagram -diagram_protocol "$proto" -diagram_x 0.05:20:"$n" -diagram_x_log \
    -diagram_mu -2:2:"$n" -kappa 5 -kappa_G 5 -diagram_csv "$out/$name.csv" "$@" >"$out/$name.log" 2>&1
  t1=$(date +%s.%N)
  local wall
  wall=$(echo "$t1 - $t0" | bc -l)
  printf "%s (%s, %d x %d, %d ranks): wall %.1f s, %.2f s per point, %d transition points\n" "$name" "$proto" "$n" "$n" "$np" "$wall" \
    "$(echo "$wall / ($n * $n)" | bc -l)" "$(($(wc -l <"$out/${name}_lines.csv") - 1))"
  for ph in flat helicoid sponge droplet nematic yjunction saddle; do
    printf "  %-10s median %.3g s per point\n" $ph "$(awk -F, -v p=$ph 'NR == 1 {for (i = 1; i <= NF; i++) if ($i == "seconds") c = i} NR > 1 && $3 == p {print $c}' "$out/$name.csv" | median)"
  done
}
run paper15 paper 15
run relaxed$nr relaxed "$nr" -B 1 -Delta 0.1 -diagram_lambda_range 0.8,8
