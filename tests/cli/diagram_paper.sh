#!/usr/bin/env bash
# The paper protocol's f against an independent computation (docs/phase-diagram.md, "Tests"): the
# 3 x 3 seven-phase sweep of options/diagram_test.opts; at every point the analytic phases (flat,
# helicoid, sponge, droplet, nematic) against tests/paper_protocol.py (MODEL.md's formulas written
# again in Python: a dense scan + golden section for the flat, a root scan of dF/dr for the edge
# balance); yjunction and saddle at two points against a plain `ermorph -eval_only` of the same
# pinned mesh (its summary's energy) plus the junction entropy by hand, -2 ln(1/0.2) and
# -4 ln(1/0.15) per cell.
set -euo pipefail
exe=${1:?usage: diagram_paper.sh ERMORPH}
src=${ERM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$exe" -phase_diagram -options_file "$src/options/diagram_test.opts" -diagram_csv "$tmp/p.csv" >"$tmp/p.log" 2>&1 || { cat "$tmp/p.log"; exit 1; }
python3 - "$tmp/p.csv" "$src/tests" "$exe" "$tmp" <<'PY'
import csv, json, math, subprocess, sys
sys.path.insert(0, sys.argv[2])
import paper_protocol as pp
rows = list(csv.DictReader(open(sys.argv[1])))
kappa = kappa_G = 5.0
a = math.exp(-4 * math.pi * kappa / 3)
bad, worst, n = 0, {}, {}
# tolerances: closed forms to round-off; the Python flat minimum (golden section) and edge-balance
# root (bisection on a central-difference dF/dr) are stationary, so f to 1e-10
tol = {"flat": 1e-10, "helicoid": 1e-10, "sponge": 1e-12, "droplet": 1e-12, "nematic": 1e-12}
for r in rows:
    ph, x, mu = r["phase"], float(r["x"]), float(r["mu"])
    if ph not in tol: continue
    gamma = -math.log(x)
    f, st = {"flat": lambda: pp.flat(mu, kappa, a, 0), "helicoid": lambda: pp.helicoid(mu, gamma, kappa, kappa_G, a, 0),
             "sponge": lambda: pp.sponge(mu, kappa_G, a, 0), "droplet": lambda: pp.droplet(mu, kappa, kappa_G),
             "nematic": lambda: pp.nematic(gamma)}[ph]()
    if f is None:
        if r["f"] != "" or r["eligible"] != "0": print("FAIL %s x %g mu %g: Python says undefined (%s), ermorph f %s" % (ph, x, mu, st, r["f"])); bad += 1
        continue
    e = abs(float(r["f"]) - f) / max(abs(f), 1e-300) if r["f"] else math.inf
    worst[ph] = max(worst.get(ph, 0), e); n[ph] = n.get(ph, 0) + 1
    if e > tol[ph]: print("FAIL %s x %g mu %g: f %s, Python %.17g (%s)" % (ph, x, mu, r["f"], f, st)); bad += 1
for ph in tol:
    if n.get(ph, 0) < 2: print("FAIL %s: only %d points compared, want >= 2" % (ph, n.get(ph, 0))); bad += 1
print("analytic phases against tests/paper_protocol.py: " + ", ".join("%s %d points, worst %.1e" % (p, n.get(p, 0), worst.get(p, 0)) for p in tol))
# the junction phases: the same pinned mesh through a plain evaluation
exe, tmp = sys.argv[3], sys.argv[4]
ent = {"yjunction": -2 * math.log(1 / 0.2), "saddle": -4 * math.log(1 / 0.15)}
mesh = {"yjunction": ["-cell_size", "1", "-patch_size", "0.2"], "saddle": ["-cell_size", "1,1,1", "-patch_size", "0.15"]}
done = {}
for r in rows:
    ph = r["phase"]
    if ph not in ent or done.get(ph, 0) >= 2 or r["status"] != "start_shape_pinned_cell": continue
    x, mu = float(r["x"]), float(r["mu"])
    D, B = pp.couplings(mu, kappa, kappa_G, a, 0) if mu != 0 else (0.1, 0)
    args = [exe, "-phase", ph, "-phase_refine", "0", "-kappa", "5", "-kappa_G", "5", "-mu", repr(mu), "-gamma", repr(-math.log(x)),
            "-B", repr(B), "-Delta", repr(D), "-eval_only", "-summary", tmp + "/s.json"] + mesh[ph]
    subprocess.run(args, check=True, capture_output=True)
    s = json.load(open(tmp + "/s.json"))
    V = s["cell"][0] * s["cell"][1] * s["cell"][2]
    f = (s["energy"]["total"] + ent[ph]) / V
    e = abs(float(r["f"]) - f) / abs(f)
    print("%s x %g mu %g: f %s, plain evaluation + entropy %.17g (rel. %.1e)" % (ph, x, mu, r["f"], f, e))
    if e > 1e-12: print("FAIL %s" % ph); bad += 1
    done[ph] = done.get(ph, 0) + 1
for ph in ent:
    if done.get(ph, 0) < 2: print("FAIL %s: %d points compared, want 2" % (ph, done.get(ph, 0))); bad += 1
sys.exit(1 if bad else 0)
PY
