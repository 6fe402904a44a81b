#!/usr/bin/env bash
# The multilevel start of a fine input on 1 and 2 ranks (docs/relax.md "On several processes",
# docs/benchmarks.md): Schwarz P (tension only, volume fraction 1/2) and the jittered sphere
# (bending, V = 3.5, jitter 0.01) from the generator at each level of LEVELS with -relax_refine 0
# and the defaults. Reports the verdict, cycles, iterations, vertices, energy and the median CPU
# time (user + sys of mpiexec and its ranks, /usr/bin/time) of REPEAT runs, for each binary given
# (e.g. main's beside a branch's, run alternately in one loop so the load is shared).
# usage: [LEVELS="4 5"] [REPEAT=3] [NPS="1 2"] bench/multilevel_ranks.sh OUT.csv ERMORPH [ERMORPH2 ...]
set -uo pipefail
out=${1:?usage: multilevel_ranks.sh OUT.csv ERMORPH [ERMORPH2 ...]}; shift
levels=${LEVELS:-"4 5"} repeat=${REPEAT:-3} nps=${NPS:-"1 2"}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
echo "binary,case,level,np,verdict,cycles,iterations,vertices,energy,coarse_levels,cpu_s" >"$out"
for L in $levels; do
  for case in schwarzp sphere_jitter; do
    case $case in
      schwarzp) opts=(-surface schwarzp -kappa 0 -kappa_G 0 -mu 1 -volume_fraction 0.5) ;;
      sphere_jitter) opts=(-surface sphere -surface_jitter 0.01 -kappa 1 -kappa_G 0 -volume 3.5) ;;
    esac
    for np in $nps; do
      for b in "$@"; do : >"$tmp/t.$(echo "$b" | md5sum | cut -c1-8)"; done
      for _ in $(seq "$repeat"); do
        for b in "$@"; do
          k=$(echo "$b" | md5sum | cut -c1-8)
          /usr/bin/time -a -f "%U %S" -o "$tmp/t.$k" mpiexec -n "$np" "$b" "${opts[@]}" -surface_refine "$L" -relax_refine 0 \
            -relax_progress_interval -1 -summary "$tmp/s.$k.json" >"$tmp/log.$k" 2>&1
        done
      done
      for b in "$@"; do
        k=$(echo "$b" | md5sum | cut -c1-8)
        python3 - "$tmp/s.$k.json" "$tmp/t.$k" "$tmp/log.$k" "$b" "$case" "$L" "$np" >>"$out" <<'PY'
import json, re, sys
js, times, log, b, case, L, np = sys.argv[1:]
cpu = sorted(float(u) + float(s) for u, s in (l.split() for l in open(times) if len(l.split()) == 2))
m = re.search(r'relax: multilevel start(?: \(abandoned\))?: (\d+) coarse levels', open(log).read())
try:
    d = json.load(open(js))
except (OSError, ValueError):
    print(f"{b},{case},{L},{np},no summary,,,,,,{cpu[len(cpu) // 2]:.2f}"); sys.exit(0)
r = d['relax']
print(f"{b},{case},{L},{np},{r['verdict']},{r['cycles']},{r['iterations']},{d['vertices']},{d['energy']['total']!r},"
      f"{m.group(1) if m else 0},{cpu[len(cpu) // 2]:.2f}")
PY
      done
    done
  done
done
cat "$out"
