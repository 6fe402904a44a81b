#!/usr/bin/env bash
# Fine and imported starts against the coarse-to-fine path (issue 13; docs/relax.md "Fine and
# imported starts", docs/benchmarks.md): Schwarz P (tension only, volume fraction 1/2) relaxed at
# level L straight from the generator, from the generator's mesh imported as a .fe file, from the
# generator through the multilevel start (-relax_multilevel) and from level 1 with -relax_refine L-1. Reports the verdict, cycles, Newton iterations, the area error
# against 2.345102884 and the median process CPU time (user + sys, /usr/bin/time) of REPEAT runs.
# SCENE=sphere instead: the sphere under bending at V = 3.5 from the generator jittered by 0.01
# (-surface_jitter; the issue's case at level 5), the "error" being |E - 8 pi| / 8 pi, the coarse
# path from level 2. SCENE=torus: the torus under bending (a Willmore torus, 4 pi^2) from the generator
# jittered by 0.005, the coarse path from level 2.
# usage: [SCENE=schwarzp|sphere|torus] [LEVELS="3 4"] [REPEAT=3] bench/fine_starts.sh [ERMORPH] [OUT.csv]
set -uo pipefail
ermorph=${1:-build/ermorph} out=${2:-bench/fine_starts.csv}
levels=${LEVELS:-"3 4"} repeat=${REPEAT:-3} scene=${SCENE:-schwarzp}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
if [ "$scene" = torus ]; then
  base=(-kappa 1 -kappa_G 0 -relax_quiet) fine=(-surface torus -surface_jitter 0.005) coarse0=2 exact=39.47841760435743 key=energy
elif [ "$scene" = sphere ]; then
  base=(-kappa 1 -kappa_G 0 -volume 3.5 -relax_quiet) fine=(-surface sphere -surface_jitter 0.01) coarse0=2 exact=25.132741228718345 key=energy
else
  base=(-kappa 0 -kappa_G 0 -mu 1 -volume_fraction 0.5 -relax_quiet) fine=(-surface schwarzp) coarse0=1 exact=2.345102884 key=area
fi
echo "scene,level,start,verdict,cycles,iterations,vertices,error,cpu_s" >"$out"
for L in $levels; do
  "$ermorph" "${fine[@]}" -surface_refine "$L" -eval_only -mesh_out "$tmp/g.fe" >/dev/null 2>&1
  for start in generator imported multilevel coarse; do
    case $start in
      generator) opts=("${fine[@]}" -surface_refine "$L" -relax_refine 0 -relax_multilevel off) ;;
      imported) opts=(-mesh_file "$tmp/g.fe") ;;
      multilevel) opts=("${fine[@]}" -surface_refine "$L" -relax_refine 0 -relax_multilevel on) ;;
      coarse) opts=(-surface "${fine[1]}" -surface_refine "$coarse0" -relax_refine $((L - coarse0))) ;;
    esac
    : >"$tmp/t"
    for _ in $(seq "$repeat"); do
      /usr/bin/time -a -f "%U %S" -o "$tmp/t" "$ermorph" "${opts[@]}" "${base[@]}" -summary "$tmp/s.json" >/dev/null 2>&1
    done
    python3 - "$tmp/s.json" "$tmp/t" "$L" "$start" "$scene" "$key" "$exact" >>"$out" <<'PY'
import json, sys
L, start, scene, key, exact = sys.argv[3], sys.argv[4], sys.argv[5], sys.argv[6], float(sys.argv[7])
try:
    d = json.load(open(sys.argv[1]))
except (OSError, ValueError):
    print(f"{scene},{L},{start},no summary,,,,,"); sys.exit(0)
cpu = sorted(float(u) + float(s) for u, s in (l.split() for l in open(sys.argv[2]) if len(l.split()) == 2))
r = d['relax']
value = d['energy']['total'] if key == 'energy' else d['area']
print(f"{scene},{L},{start},{r['verdict']},{r['cycles']},{r['iterations']},{d['vertices']},"
      f"{abs(value - exact) / exact:.3e},{cpu[len(cpu) // 2]:.2f}")
PY
  done
done
cat "$out"
