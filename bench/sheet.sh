#!/usr/bin/env bash
# Energy+gradient and Hessian of bending + tension on the jittered flat sheet (issue 15's figure:
# level 10 = 1,048,576 vertices), one process; medians of -eval_repeat runs (wall), the process's
# CPU seconds, peak memory and the load; with CALLGRIND=1 also instruction counts per vertex of
# ErmEnergyComputeObjectiveGradient and ErmEnergyComputeHessian at level 7 (valgrind).
# usage: [LEVELS="8 10"] [CALLGRIND=1] bench/sheet.sh [ERMORPH] [REPEAT] [MATTYPE]
set -euo pipefail
ermorph=${1:-build/ermorph} repeat=${2:-5} mattype=${3:-aij}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
opts="-surface flat -surface_jitter 0.2 -kappa 1 -mu 1 -kappa_G 0 -eval_only -eval_hessian -hessian_mat_type $mattype"
echo "| level | vertices | energy+gradient s | Hessian s | Hessian / e+g | process CPU s | peak MiB | load |"
echo "|---|---|---|---|---|---|---|---|"
for n in ${LEVELS:-8 10}; do
  /usr/bin/time -f "%U %S %M" -o "$tmp/t" "$ermorph" $opts -surface_refine "$n" -eval_repeat "$repeat" -summary "$tmp/s.json" >/dev/null 2>&1
  python3 - "$tmp/s.json" "$tmp/t" "$n" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); u, s, k = open(sys.argv[2]).read().split()[:3]
eg, h = d['timing']['energy_gradient_s'], d['timing']['hessian_s']
print(f"| {sys.argv[3]} | {d['vertices']:,} | {eg:.3g} | {h:.3g} | {h / eg:.1f} | {float(u) + float(s):.3g} | {int(k) // 1024} | {open('/proc/loadavg').read().split()[0]} |")
PY
done
if [ "${CALLGRIND:-0}" = 1 ]; then
  valgrind --tool=callgrind --callgrind-out-file="$tmp/cg" "$ermorph" $opts -surface_refine 7 -eval_repeat 1 >/dev/null 2>&1
  callgrind_annotate --inclusive=yes "$tmp/cg" 2>/dev/null | python3 -c "
import re, sys
for line in sys.stdin:
    m = re.match(r'\s*([\d,]+)\s.*\s(ErmEnergyComputeObjectiveGradient|ErmEnergyComputeHessian)\s', line)
    if m: print(f'{m.group(2)}: {int(m.group(1).replace(\",\", \"\")) / 16384:.0f} instructions per vertex (level 7, one call each)')"
fi
