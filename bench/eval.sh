#!/usr/bin/env bash
# Energy+gradient and Hessian assembly against mesh size (icospheres, bending + tension), one
# process; medians of -eval_repeat runs, peak memory from /usr/bin/time if present.
# usage: bench/eval.sh [ERMORPH] [REPEAT] [MATTYPE]
set -euo pipefail
ermorph=${1:-build/ermorph} repeat=${2:-5} mattype=${3:-aij}
printf "%-8s %-10s %-14s %-12s %-10s\n" level vertices eg_seconds hessian_s peak_MiB
for n in 4 5 6 7 8; do
  out=$(mktemp)
  /usr/bin/time -f "%M" -o "$out.mem" "$ermorph" -surface sphere -surface_refine $n -mu 1 -eval_only -eval_hessian \
    -eval_repeat "$repeat" -hessian_mat_type "$mattype" -summary "$out" >/dev/null 2>&1 || true
  python3 - "$out" "$out.mem" $n <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); mem = int(open(sys.argv[2]).read().split()[-1]) / 1024
print(f"{sys.argv[3]:<8} {d['vertices']:<10} {d['timing']['energy_gradient_s']:<14.4g} {d['timing']['hessian_s']:<12.4g} {mem:<10.0f}")
PY
  rm -f "$out" "$out.mem"
done
