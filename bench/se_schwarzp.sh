#!/usr/bin/env bash
# Time to a given error, ermorph against Surface Evolver 2.70a, side by side in one run: Schwarz P
# at volume fraction 1/2 (mu 1, kappa 0), area/L^2 against 2.345102884, from the same coarse start
# (ermorph's -surface schwarzp -surface_refine 1, 92 vertices, exported to .fe with a body of
# volume 1/2) refined level by level. Time = CPU seconds (user + sys) of the whole process, which
# a shared machine inflates less than wall time; SE's own `clock` (CPU), median of REPEAT runs.
# Surface Evolver is bench-only: `apt-get install evolver-nox` (not a CI dependency).
# usage: [LEVELS="2 3 4 5"] [SE_LEVELS=5] [REPEAT=3] [OPTS="..."] bench/se_schwarzp.sh [ERMORPH] [OUT.csv]
set -euo pipefail
ermorph=$(realpath "${1:-build/ermorph}") out=${2:-bench/se_schwarzp.csv}
levels=${LEVELS:-"2 3 4 5 6"} se_levels=${SE_LEVELS:-5} repeat=${REPEAT:-3}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
start="-surface schwarzp -surface_refine 1 -mu 1 -kappa 0 -kappa_G 0 -volume_fraction 0.5"
err() { python3 -c "import sys; print('%.4e' % (abs(float(sys.argv[1]) - 2.345102884) / 2.345102884))" "$1"; }
median() { sort -g | awk '{a[NR]=$1} END{print a[int((NR+1)/2)]}'; }
echo "program,level,vertices,error,cpu_s,wall_s,peak_MiB,load" >"$out"
echo "# load before: $(uptime)" >&2

# Surface Evolver: one run through every level (r: refine, u: equiangulate, V: vertex averaging,
# g: gradient steps, hessian: Newton); cumulative CPU from SE's clock
if command -v evolver >/dev/null; then
  (cd "$tmp" && "$ermorph" $start -eval_only -mesh_out p1.fe >/dev/null)
  python3 - "$tmp/p1.fe" <<'PY'
import re, sys
p = sys.argv[1]; s = open(p).read()
nf = int(re.search(r"(\d+) triangles", s).group(1))
s = s.replace("\nread\n", "\nbodies\n1 " + " ".join(map(str, range(1, nf + 1))) + " volume 0.5\n\nread\n")
open(p, "w").write(s)
PY
  cat >"$tmp/se.cmd" <<EOF
lev := 1;
doit := { r; u; V; V; g 10; hessian; hessian; hessian; hessian; lev += 1; printf "SE %d %d %.12g %.3f\n", lev, vertex_count, total_area, clock }
doit; $(for ((l = 3; l <= se_levels; l++)); do printf "doit; "; done)
q
q
EOF
  # REPEAT runs; per level the median of SE's CPU clock (the area is the same in every run)
  for ((i = 0; i < repeat; i++)); do
    evolver -x -f "$tmp/se.cmd" "$tmp/p1.fe" >"$tmp/se.log" 2>&1 || true
    grep "^SE " "$tmp/se.log" >>"$tmp/se.all" || true
  done
  for lv in $(awk '{print $2}' "$tmp/se.all" | sort -n | uniq); do
    read -r nv area <<<"$(awk -v l="$lv" '$2 == l {print $3, $4; exit}' "$tmp/se.all")"
    cpu=$(awk -v l="$lv" '$2 == l {print $5}' "$tmp/se.all" | median)
    echo "se_measured,$lv,$nv,$(err "$area"),$cpu,,,$(cut -d' ' -f1 /proc/loadavg)" | tee -a "$out"
  done
else
  echo "evolver not found: apt-get install evolver-nox (bench only)" >&2
fi
# Surface Evolver's numbers quoted in issue 15 (its own table, quiet machine: error, CPU s)
printf "se_published,4,6140,4.3e-4,4.2,,,\nse_published,5,24572,1.1e-4,20.9,,,\nse_published,6,98300,2.7e-5,136,,,\n" | tee -a "$out"

# ermorph: one process per level, median of REPEAT runs
for lv in $levels; do
  cpus=() walls=() mems=() line=""
  for ((i = 0; i < repeat; i++)); do
    /usr/bin/time -f "%U %S %e %M" -o "$tmp/t" "$ermorph" $start -relax_refine $((lv - 1)) ${OPTS:-} -relax_quiet -summary "$tmp/s.json" >/dev/null 2>&1 || { echo "ermorph level $lv failed" >&2; continue 2; }
    read -r u s w k <"$tmp/t"
    cpus+=("$(python3 -c "print(round($u + $s, 3))")"); walls+=("$w"); mems+=("$((k / 1024))")
    line=$(python3 -c "import json; d = json.load(open('$tmp/s.json')); print(d['vertices'], d['area'])")
  done
  set -- $line
  echo "ermorph,$lv,$1,$(err "$2"),$(printf "%s\n" "${cpus[@]}" | median),$(printf "%s\n" "${walls[@]}" | median),$(printf "%s\n" "${mems[@]}" | median),$(cut -d' ' -f1 /proc/loadavg)" | tee -a "$out"
done
echo "# load after: $(uptime)" >&2

# the plot: error against CPU time
if command -v gnuplot >/dev/null; then
  gnuplot -e "csv='$out'; out='${PNG:-docs/se_error_time.png}'" "$(dirname "$0")/../examples/plot_se.gp"
fi
