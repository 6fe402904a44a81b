#!/usr/bin/env bash
# Per-level tolerances (-relax_level_tol, docs/relax.md "Per-level tolerances"; docs/benchmarks.md):
# Schwarz P (tension only, volume fraction 1/2) from the coarse start, -relax_refine 4 and 5, each
# intermediate level solved to TOLS[i] times the |g| its refinement made (0: every level to TAO's
# tolerance). The settings alternate within each repetition, so they share the machine's load.
# Reports the median process CPU time (user + sys, /usr/bin/time), the Newton iterations and the
# final area error against 2.345102884.
# usage: [TOLS="0 0.01"] bench/level_tol.sh [ERMORPH] [REPEAT] [OUT.csv]
set -uo pipefail
ermorph=${1:-build/ermorph} repeat=${2:-5} out=${3:-bench/level_tol.csv}
tols=${TOLS:-"0 0.01"}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
echo "refine,level_tol,rep,vertices,iterations,area_error,cpu_s" >"$out"
for k in 4 5; do
  for ((i = 0; i < repeat; i++)); do
    for t in $tols; do
      /usr/bin/time -f "%U %S" -o "$tmp/t" "$ermorph" -surface schwarzp -surface_refine 1 -kappa 0 -kappa_G 0 -mu 1 \
        -volume_fraction 0.5 -relax_refine "$k" -relax_level_tol "$t" -relax_quiet -summary "$tmp/s.json" >/dev/null 2>&1 ||
        { echo "refine $k level_tol $t: failed" >&2; continue; }
      python3 - "$tmp/s.json" "$tmp/t" "$k" "$t" "$i" >>"$out" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); u, s = open(sys.argv[2]).read().split()[-2:]
print(f"{sys.argv[3]},{sys.argv[4]},{sys.argv[5]},{d['vertices']},{d['relax']['iterations']},"
      f"{abs(d['area'] - 2.345102884) / 2.345102884:.6e},{float(u) + float(s):.3f}")
PY
    done
  done
done
python3 - "$out" <<'PY'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))
for k in sorted({r['refine'] for r in rows}):
    base = None
    for t in dict.fromkeys(r['level_tol'] for r in rows):
        g = [r for r in rows if r['refine'] == k and r['level_tol'] == t]
        if not g: continue
        cpu = statistics.median(float(r['cpu_s']) for r in g)
        err = float(g[0]['area_error'])
        base = base or (cpu, err)
        print(f"refine {k} level_tol {t}: {g[0]['vertices']} vertices, {g[0]['iterations']} iterations, "
              f"median CPU {cpu:.2f} s ({cpu / base[0]:.2f}x), area error {err:.6e} ({err / base[1]:.4f}x), {len(g)} runs")
PY
