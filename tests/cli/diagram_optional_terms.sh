#!/usr/bin/env bash
# What the optional terms do at gamma < 0 (issue 14 item 3; docs/phase-diagram.md, "The optional
# terms at gamma < 0"), at kappa = kappa_G = 5:
# 1. tubule_bending bounds the nematic: straight tubules of period l with Gamma = 2 gamma < 0 are
#    stable against a wiggle of wavelength l iff kappa_t > |Gamma| (l / 2 pi)^2 = 0.0507 (gamma = -1,
#    l = 1). kappa_t = 0.045: the relaxation runs away (verdict unbounded_below, exit 4);
#    kappa_t = 0.055: converged, 0 negative modes.
# 2. edge_bending does not bound the helicoid: at its pinned start shape (options/helicoid.opts,
#    gamma = -1, mu = 0.5) the lowest mode is a normal flap of the edge vertices (weight > 0.9 on
#    them, > 0.95 along the normal), and its eigenvalue grows in magnitude with kappa_e (ratio 3.8 from
#    kappa_e = 1 to 5): the turning angle pi - (angle sum) reads a flap out of the sheet as a
#    straighter edge, and edge vertices carry no bending energy.
set -euo pipefail
exe=${1:?usage: diagram_optional_terms.sh ERMORPH}
src=${ERM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
for kt in 0.045 0.055; do
  rc=0
  "$exe" -options_file "$src/options/nematic.opts" -gamma -1 -tubule_bending_kappa $kt -stability_nev 4 \
    -summary "$tmp/n$kt.json" -vtu "$tmp/n.vtu" -relax_quiet >"$tmp/n$kt.log" 2>&1 || rc=$?
  echo "$rc" >"$tmp/n$kt.rc"
done
for ke in 1 5; do
  "$exe" -options_file "$src/options/helicoid.opts" -relax_refine 0 -gamma -1 -mu 0.5 -edge_bending_kappa $ke \
    -stability_only -stability_nev 2 -stability_vtu "$tmp/m$ke.vtu" -summary "$tmp/h$ke.json" -vtu "$tmp/h.vtu" \
    >"$tmp/h$ke.log" 2>&1 || true
done
python3 - "$tmp" <<'PY' || fail=1
import json, re, sys
t, bad = sys.argv[1], 0
def check(ok, msg):
    global bad
    print(("ok   " if ok else "FAIL ") + msg)
    bad += not ok
for kt, verdict, rc in (("0.045", "unbounded_below", 4), ("0.055", "converged", 0)):
    d = json.load(open(f"{t}/n{kt}.json"))
    got_rc = int(open(f"{t}/n{kt}.rc").read())
    neg = d["stability"]["negative_modes"]
    check(d["relax"]["verdict"] == verdict and got_rc == rc and (verdict != "converged" or neg == 0),
          f"nematic gamma -1, kappa_t {kt}: verdict {d['relax']['verdict']} (want {verdict}), exit {got_rc} (want {rc}), negative modes {neg}")
low = {}
for ke in ("1", "5"):
    d = json.load(open(f"{t}/h{ke}.json"))
    s = d["stability"]
    low[ke] = s["eigenvalues"][0] if s["eigenvalues"] else float("nan")
    v = open(f"{t}/m{ke}.vtu").read()
    arr = lambda n: [float(x) for x in re.search(r'<DataArray[^>]*Name="%s"[^>]*>(.*?)</DataArray>' % n, v, re.S).group(1).split()]
    flags, vid, nrm, m = arr("flags"), arr("vertex_id"), arr("vertex_normal"), arr("mode_0")
    seen, tot, edge, normal = set(), 0.0, 0.0, 0.0
    for i in range(len(flags)):  # periodic copies share a vertex_id: count each vertex once
        if vid[i] in seen:
            continue
        seen.add(vid[i])
        w = sum(m[3 * i + k] ** 2 for k in range(3))
        tot += w
        edge += w if int(flags[i]) & 4 else 0  # ERM_VERTEX_EDGE
        normal += sum(m[3 * i + k] * nrm[3 * i + k] for k in range(3)) ** 2
    check(s["negative_modes"] > 0 and edge / tot > 0.9 and normal / tot > 0.95,
          f"helicoid kappa_e {ke}: {s['negative_modes']} negative modes, lowest {low[ke]:.4g}, mode weight on edge vertices {edge / tot:.3f}, along the normal {normal / tot:.3f}")
r = low["5"] / low["1"]
check(3 < r < 7, f"helicoid: lowest eigenvalue ratio kappa_e 5 / 1 = {r:.3f} (want 3..7: the flap's drive grows with kappa_e)")
sys.exit(1 if bad else 0)
PY
exit $fail
