#!/usr/bin/env bash
# Phases: wall time against error, relaxation and stability, per refinement level (docs/benchmarks.md).
#   sponge:  area/lambda^2 vs 2.345102884 (options/sponge.opts physics, -relax_refine k from level 1)
#   droplet: bending vs 8 pi kappa (R = 0.3, fixed volume, -relax_refine k from level 1)
#   saddle:  E vs the continuum 1.716672 (flat layout, mu 1, gamma 0.5, Gamma 0.9: docs/phases.md)
# Times: relax.seconds and stability.seconds from the summary, medians of REPEAT runs; nls.
# usage: bench/phases.sh [ERMORPH] [REPEAT] [OUT.csv]
set -uo pipefail
ermorph=${1:-build/ermorph} repeat=${2:-3} out=${3:-bench/phases.csv}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
echo "case,level,vertices,error,relax_seconds,stability_seconds,negative_modes,reason" >"$out"
median() { sort -g | awk '{a[NR]=$1} END{print a[int((NR+1)/2)]}'; }
run() { # case level options...
  local c=$1 lv=$2; shift 2
  local opts=("$@") tr=() ts=() line="" f

  for ((i = 0; i < repeat; i++)); do
    timeout "${TIMEOUT:-300}" "$ermorph" "${opts[@]}" -tao_type nls -relax_quiet -stability -summary "$tmp/s.json" >/dev/null 2>&1 || { echo "$c $lv: failed" >&2; return; }
    line=$(python3 - "$tmp/s.json" "$c" <<'PY'
import json, math, sys
d = json.load(open(sys.argv[1])); c = sys.argv[2]
if c == 'sponge': err = abs(d['area'] - 2.345102884) / 2.345102884
elif c == 'droplet': err = abs(d['energy']['bending'] - 8 * math.pi * 5) / (8 * math.pi * 5)
else: err = abs(d['energy']['total'] - 1.716672) / 1.716672
s = d['stability']
print(d['vertices'], '%.4e' % err, '%.4f' % d['relax']['seconds'], '%.4f' % s['seconds'], s['negative_modes'], d['relax']['reason'].replace(' ', '_'))
PY
)
    read -ra f <<<"$line"
    tr+=("${f[2]}"); ts+=("${f[3]}")
  done
  echo "$c,$lv,${f[0]},${f[1]},$(printf "%s\n" "${tr[@]}" | median),$(printf "%s\n" "${ts[@]}" | median),${f[4]},${f[5]}" | tee -a "$out"
}
for k in 1 2 3 4; do
  run sponge $((k + 1)) -phase sponge -cell_size 1 -phase_refine 1 -kappa 5 -kappa_G 5 -mu 0.1 -gamma 5 -volume_fraction 0.5 -relax_refine $k -relax_cycles 20
done
for k in 1 2 3 4; do
  run droplet $((k + 1)) -phase droplet -droplet_radius 0.3 -cell_size 1 -phase_refine 1 -kappa 5 -kappa_G 5 -mu 1 -gamma 2 -volume_keep -relax_refine $k -relax_cycles 20
done
for k in 0 1 2; do
  run saddle $((k + 2)) -phase saddle -saddle_net flat -cell_size 1,1,0.5 -patch_size 0.25 -phase_refine 2 -kappa 5 -kappa_G -1 -mu 1 -gamma 0.5 -tubule_gamma 0.9 -relax_refine $k -relax_cycles 20
done
