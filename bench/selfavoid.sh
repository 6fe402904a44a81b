#!/usr/bin/env bash
# Energy+gradient and Hessian assembly with self-avoidance only, against mesh size: flat periodic
# sheets (level N: 4^N vertices) in the unit cube, each vertex seeing its image at delta = 1
# (cutoff 1.2 > Lz, so every vertex has a hit and walks 2.4 cell heights of bins). One process;
# medians of -eval_repeat runs; the search (PETSc event ErmSelfavoidSearch: coordinate exchange on
# a distributed mesh, cell list, ray walks) once per new configuration, its largest time over
# ranks; peak memory of rank 0's process tree. NP > 1 runs under mpiexec.
# usage: [NP=1] [LEVELS="5 6 7 8 9 10"] bench/selfavoid.sh [ERMORPH] [REPEAT] [MATTYPE]
set -euo pipefail
ermorph=${1:-build/ermorph} repeat=${2:-3} mattype=${3:-sbaij} np=${NP:-1}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
printf "%-6s %-10s %-4s %-12s %-14s %-12s %-10s\n" level vertices np search_s eg_seconds hessian_s peak_MiB
for n in ${LEVELS:-5 6 7 8 9 10}; do
  out=$(mktemp)
  /usr/bin/time -f "%M" -o "$out.mem" mpiexec -n "$np" "$ermorph" -surface flat -surface_refine $n -kappa 0 -B 1 -Delta 0.05 -selfavoid_cutoff 1.2 \
    -eval_only -eval_hessian -eval_repeat "$repeat" -hessian_mat_type "$mattype" -summary "$out" -log_view >"$out.log" 2>&1 || true
  python3 - "$out" "$out.mem" $n "$np" "$out.log" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); mem = int(open(sys.argv[2]).read().split()[-1]) / 1024
ev = [l.split() for l in open(sys.argv[5]) if l.startswith("ErmSelfavoidSearch")]
search = float(ev[0][3]) / int(ev[0][1]) if ev else float("nan")  # max time over ranks / count
print(f"{sys.argv[3]:<6} {d['vertices']:<10} {sys.argv[4]:<4} {search:<12.4g} {d['timing']['energy_gradient_s']:<14.4g} {d['timing']['hessian_s']:<12.4g} {mem:<10.0f}")
PY
  rm -f "$out" "$out.mem" "$out.log"
done
