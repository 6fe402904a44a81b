#!/usr/bin/env bash
# A checkpoint written on 2 ranks restarts on 1 and on 3 ranks with the same mesh and energy.
set -euo pipefail
ermorph=$1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
common=(-surface helicoid -surface_refine 2 -mu 0.5 -gamma 0.3 -kappa_G -1 -eval_only)
mpiexec -n 2 --oversubscribe "$ermorph" "${common[@]}" -checkpoint "$work/c.h5" -summary "$work/s2.json" >/dev/null
for np in 1 3; do
  mpiexec -n $np --oversubscribe "$ermorph" -restart "$work/c.h5" -eval_only -summary "$work/r$np.json" >/dev/null
done
python3 - "$work" <<'PY'
import json, sys
w = sys.argv[1]
ref = json.load(open(f"{w}/s2.json"))
bad = 0
for np in (1, 3):
    d = json.load(open(f"{w}/r{np}.json"))
    for k in ("vertices", "faces", "edges_boundary", "euler_characteristic"):
        if d[k] != ref[k]:
            print(f"FAIL np {np}: {k} {d[k]} != {ref[k]}"); bad += 1
    for k in ("area",):
        if abs(d[k] - ref[k]) > 1e-12 * abs(ref[k]):
            print(f"FAIL np {np}: {k} {d[k]!r} != {ref[k]!r}"); bad += 1
    e, r = d["energy"]["total"], ref["energy"]["total"]
    if abs(e - r) > 1e-12 * abs(r):
        print(f"FAIL np {np}: energy {e!r} != {r!r}"); bad += 1
    print(f"restart on {np} rank(s) of a 2-rank checkpoint: energy {e!r} (written {r!r})")
sys.exit(1 if bad else 0)
PY
