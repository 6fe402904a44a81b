#!/bin/bash
# The Moebius gauge's pins (docs/relax.md, "Moebius invariance"): the torus under bending alone
# (-surface torus, kappa 1, its volume held) is pinned from the first cycle, and
#  - the fields held are the rotations x, y and the conformal maps x, y: the rotation about the
#    axis is tangential and the conformal map along it has no normal part of its own (below 0.1
#    of its norm^2), so those two are not pinned;
#  - the coarse path converges to a minimum below 4 pi^2 by the level's discretisation error, and
#    on 2 processes to the serial energy within 1e-10 relative (ties between pin candidates go to
#    the smallest position, not to the vertex order, which the partition changes);
#  - the fine start (level 4 with jitter 0.005) on 2 processes equals the serial one too;
# and a round sphere (SE's cube relaxed to level 3, jittered by 0.15 of an edge off the surface)
# keeps only the translation pins: none of its rotations or conformal maps has a normal part of its
# own above 0.1 (the per-vertex normals are noisy there: one vertex's row reached 0.51).
set -u
exe=${1:?usage: relax_moebius_gauge.sh ERMORPH}
data=${ERM_TEST_DATA:-$(cd "$(dirname "$0")/../data" && pwd)}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
coarse=(-surface torus -surface_refine 2 -relax_refine 2 -kappa 1 -kappa_G 0 -relax_progress_interval -1)
fine=(-surface torus -surface_refine 4 -surface_jitter 0.005 -kappa 1 -kappa_G 0 -relax_quiet)
fail=0
run() { # name np args...
  local name=$1 np=$2; shift 2
  timeout 120 mpiexec -n "$np" "$exe" "$@" -summary "$name.json" >"$name.log" 2>&1 || { echo "FAIL $name: exit $?"; tail -3 "$name.log"; fail=1; }
}
run c1 1 "${coarse[@]}" -info :sys
run c2 2 "${coarse[@]}"
run f1 1 "${fine[@]}"
run f2 2 "${fine[@]}"
"$exe" -mesh_file "$data/se/cube.fe" -kappa 1 -kappa_G 0 -relax_refine 3 -relax_remesh 0 -relax_quiet -mesh_out sphere3.fe >/dev/null 2>&1 || { echo "FAIL making the level-3 sphere"; fail=1; }
awk 'BEGIN { srand(7) } /^vertices/ { s = 1; print; next } /^edges/ { s = 0 }
  { if (s && NF >= 4) for (k = 2; k <= 4; k++) $k += 0.3 * 0.09 * (rand() - 0.5); print }' sphere3.fe >jitter.fe
run s1 1 -mesh_file jitter.fe -kappa 1 -kappa_G 0 -relax_refine 0 -info :sys
[ $fail = 0 ] || exit 1
python3 - <<'PY'
import json, math, re, sys
fail = 0
def check(ok, what):
    global fail
    print(("ok   " if ok else "FAIL ") + what)
    fail |= not ok
S = {k: json.load(open(k + ".json")) for k in ("c1", "c2", "f1", "f2", "s1")}
E = {k: S[k]["energy"]["total"] for k in S}
def fields(log):
    # the first cycle's fields: index -> pinned
    out = {}
    for m in re.finditer(r"gauge field (\d+): normal part of its own (\S+) of its norm\^2(: not pinned)?", open(log).read()):
        out.setdefault(int(m[1]), (float(m[2]), m[3] is None))
    return out
ct, sp = fields("c1.log"), fields("s1.log")
c1log = open("c1.log").read()
check("Moebius invariant" in c1log, "torus: pinned from the first cycle")
check({j: p for j, (f, p) in ct.items()} == {3: True, 4: True, 5: False, 6: True, 7: True, 8: False},
      "torus: rotations x, y and conformal maps x, y held (%s)" % ", ".join("%d %.3g" % (j, f) for j, (f, p) in sorted(ct.items())))
check(S["c1"]["relax"]["verdict"] == "converged" and 0 < 4 * math.pi**2 - E["c1"] <= 2e-3 * 4 * math.pi**2,
      "torus coarse path: %s, E %.10f" % (S["c1"]["relax"]["verdict"], E["c1"]))
for a, b in (("c1", "c2"), ("f1", "f2")):
    check(S[b]["relax"]["verdict"] == "converged" and abs(E[a] - E[b]) <= 1e-10 * abs(E[a]),
          "%s on 2 processes = serial: E %.12f against %.12f" % (a[0] == "c" and "coarse path" or "fine start", E[b], E[a]))
check(len(sp) == 6 and not any(p for f, p in sp.values()) and max(f for f, p in sp.values()) < 0.05,
      "jittered sphere: no rotation or conformal map held (largest fraction %.3g)" % max(f for f, p in sp.values()))
check(S["s1"]["relax"]["verdict"] == "converged", "jittered sphere: %s" % S["s1"]["relax"]["verdict"])
sys.exit(1 if fail else 0)
PY
