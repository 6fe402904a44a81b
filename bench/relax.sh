#!/usr/bin/env bash
# Relaxation: wall time against error, per TAO type and refinement level (docs/benchmarks.md).
#   schwarzp: area/L^2 vs 2.345102884 (tension only, volume fraction 0.5, from level 1)
#   sphere:   bending vs 8 pi kappa (SE cube.fe, volume 1, bending only, remeshing off)
#   tube:     R = A/(2 pi L) vs sqrt(kappa/(2 mu)) (cylinder level N, R0 = 0.5)
# Time = relax.seconds from the summary (the relaxation alone), median of REPEAT runs.
# usage: [TYPES="nls ntr"] [TIMEOUT=s] bench/relax.sh [ERMORPH] [REPEAT] [OUT.csv]
set -uo pipefail
ermorph=${1:-build/ermorph} repeat=${2:-3} out=${3:-bench/relax.csv}
se=$(cd "$(dirname "$0")/.." && pwd)/tests/data/se
types=${TYPES:-"nls ntr lmvm blmvm bncg"}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
echo "case,tao_type,level,vertices,error,seconds,reason" >"$out"
run() { # case level type options...
  local c=$1 lv=$2 t=$3; shift 3
  local ts=() line=""
  for ((i = 0; i < repeat; i++)); do
    timeout "${TIMEOUT:-600}" "$ermorph" "$@" -tao_type "$t" -relax_quiet -summary "$tmp/s.json" >/dev/null 2>&1 || { echo "$c $t $lv: failed" >&2; return; }
    line=$(python3 - "$tmp/s.json" "$c" <<'PY'
import json, math, sys
d = json.load(open(sys.argv[1])); c = sys.argv[2]
if c == 'schwarzp': err = abs(d['area'] - 2.345102884) / 2.345102884
elif c == 'sphere': err = abs(d['energy']['bending'] - 8 * math.pi) / (8 * math.pi)
else: err = abs(d['area'] / (2 * math.pi * d['cell'][2]) / math.sqrt(0.5) - 1)
print(d['vertices'], '%.4e' % err, '%.4f' % d['relax']['seconds'], d['relax']['reason'].replace(' ', '_'))
PY
)
    ts+=("$(echo "$line" | cut -d' ' -f3)")
  done
  med=$(printf "%s\n" "${ts[@]}" | sort -g | awk '{a[NR]=$1} END{print a[int((NR+1)/2)]}')
  set -- $line
  echo "$c,$t,$lv,$1,$2,$med,$4" | tee -a "$out"
}
for t in $types; do
  for k in 1 2 3 4; do run schwarzp $((k + 1)) "$t" -surface schwarzp -surface_refine 1 -mu 1 -kappa 0 -kappa_G 0 -volume_fraction 0.5 -relax_refine $k; done
  for k in 2 3 4 5; do run sphere $k "$t" -mesh_file "$se/cube.fe" -kappa 1 -kappa_G 0 -relax_refine $k -relax_remesh 0; done
  for k in 1 2 3 4; do run tube $k "$t" -surface cylinder -surface_refine $k -surface_radius 0.5 -kappa 1 -mu 1 -kappa_G 0; done
done
# the plot (docs/relax_pareto.png); gnuplot-nox is installed here if missing, never by the tests
if [ -n "${PLOT:-1}" ] && [ "${PLOT:-1}" != 0 ]; then
  if ! command -v gnuplot >/dev/null && [ "$(id -u)" = 0 ]; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends gnuplot-nox >/dev/null 2>&1 || true
  fi
  command -v gnuplot >/dev/null && gnuplot -e "csv='$out'; out='${PNG:-docs/relax_pareto.png}'" "$(dirname "$0")/../examples/plot_pareto.gp"
fi
