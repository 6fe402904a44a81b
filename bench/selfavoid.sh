#!/usr/bin/env bash
# Energy+gradient and Hessian assembly with self-avoidance only, against mesh size: flat periodic
# sheets (level N: 4^N vertices) in the unit cube, each vertex seeing its image at delta = 1
# (cutoff 1.2 > Lz, so every vertex has a hit and walks 2.4 cell heights of bins). One process;
# medians of -eval_repeat runs (the search is rebuilt in every evaluation); peak memory.
# usage: bench/selfavoid.sh [ERMORPH] [REPEAT] [MATTYPE]
set -euo pipefail
ermorph=${1:-build/ermorph} repeat=${2:-3} mattype=${3:-sbaij}
printf "%-6s %-10s %-14s %-12s %-10s\n" level vertices eg_seconds hessian_s peak_MiB
for n in 5 6 7 8 9 10; do
  out=$(mktemp)
  /usr/bin/time -f "%M" -o "$out.mem" "$ermorph" -surface flat -surface_refine $n -kappa 0 -B 1 -Delta 0.05 -selfavoid_cutoff 1.2 \
    -eval_only -eval_hessian -eval_repeat "$repeat" -hessian_mat_type "$mattype" -summary "$out" >/dev/null 2>&1 || true
  python3 - "$out" "$out.mem" $n <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); mem = int(open(sys.argv[2]).read().split()[-1]) / 1024
print(f"{sys.argv[3]:<6} {d['vertices']:<10} {d['timing']['energy_gradient_s']:<14.4g} {d['timing']['hessian_s']:<12.4g} {mem:<10.0f}")
PY
  rm -f "$out" "$out.mem"
done
