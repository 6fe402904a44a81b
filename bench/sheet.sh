#!/usr/bin/env bash
# Energy+gradient and Hessian of bending + tension on the jittered flat sheet (issue 15's figure:
# level 10 = 1,048,576 vertices), one process. Medians of -eval_repeat runs (each at a new
# configuration, so the geometry cache is recomputed), wall and process CPU seconds; the whole
# process's CPU seconds, peak memory and the load. With CALLGRIND=1 also the instruction counts
# per vertex of one steady-state call of ErmEnergyComputeObjectiveGradient and
# ErmEnergyComputeHessian at level 7 (valgrind; the runs with 3 and 1 repeats differenced, so the
# one-time pattern set-up is left out).
# usage: [LEVELS="8 10"] [CALLGRIND=1] bench/sheet.sh [ERMORPH] [REPEAT] [MATTYPE]
set -euo pipefail
ermorph=${1:-build/ermorph} repeat=${2:-5} mattype=${3:-aij}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
opts="-surface flat -surface_jitter 0.2 -kappa 1 -mu 1 -kappa_G 0 -eval_only -eval_hessian -eval_new_configuration -hessian_mat_type $mattype"
echo "| level | vertices | e+g wall s | e+g CPU s | Hessian wall s | Hessian CPU s | Hessian / e+g (CPU) | process CPU s | peak MiB | load |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for n in ${LEVELS:-8 10}; do
  /usr/bin/time -f "%U %S %M" -o "$tmp/t" "$ermorph" $opts -surface_refine "$n" -eval_repeat "$repeat" -summary "$tmp/s.json" >/dev/null 2>&1
  python3 - "$tmp/s.json" "$tmp/t" "$n" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); u, s, k = open(sys.argv[2]).read().split()[:3]
t = d['timing']
eg, h, ceg, ch = t['energy_gradient_s'], t['hessian_s'], t['energy_gradient_cpu_s'], t['hessian_cpu_s']
print(f"| {sys.argv[3]} | {d['vertices']:,} | {eg:.3g} | {ceg:.3g} | {h:.3g} | {ch:.3g} | {ch / max(ceg, 1e-9):.1f} | {float(u) + float(s):.3g} | {int(k) // 1024} | {open('/proc/loadavg').read().split()[0]} |")
PY
done
if [ "${CALLGRIND:-0}" = 1 ]; then
  for r in 1 3; do
    valgrind --tool=callgrind --callgrind-out-file="$tmp/cg$r" "$ermorph" $opts -surface_refine 7 -eval_repeat $r >/dev/null 2>&1
    callgrind_annotate --inclusive=yes "$tmp/cg$r" 2>/dev/null >"$tmp/cg$r.txt"
  done
  python3 - "$tmp/cg1.txt" "$tmp/cg3.txt" <<'PY'
import re, sys
def counts(f):
    c = {}
    for line in open(f):
        m = re.match(r'\s*([\d,]+)\s.*[\s:](ErmEnergyComputeObjectiveGradient|ErmEnergyComputeHessian)\s', line)
        if m: c[m.group(2)] = int(m.group(1).replace(',', ''))
    return c
a, b = counts(sys.argv[1]), counts(sys.argv[2])
for k in b:
    print(f"{k}: {(b[k] - a[k]) / 2 / 16384:.0f} instructions per vertex per call (level 7, steady state); first call {a[k] / 16384:.0f}")
PY
fi
