#!/usr/bin/env bash
# Run one regression case: ermorph with an options file, then compare its summary.
# usage: run.sh ERMORPH JSONCOMPARE CASE.opts NPROCS
set -euo pipefail
ermorph=$1 compare=$2 opts=$3 np=$4
name=$(basename "$opts" .opts)
expected=${opts%.opts}.json
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
cd "$(dirname "$opts")"
launch=()
[ "$np" -gt 1 ] && launch=(mpiexec -n "$np" --oversubscribe)
echo "regress $name on $np rank(s): ${launch[*]} $ermorph -options_file $opts -summary $work/summary.json -options_left"
"${launch[@]}" "$ermorph" -options_file "$opts" -summary "$work/summary.json" -options_left 2>&1 | tee "$work/log"
# a typo in an options file is an error, not silence
if grep -qE "unused database option|were not used" "$work/log"; then
  echo "FAIL: options were left unused"; exit 1
fi
"$compare" "$expected" "$work/summary.json"
