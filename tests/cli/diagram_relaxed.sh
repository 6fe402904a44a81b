#!/usr/bin/env bash
# The relaxed protocol's statuses against the relaxation's verdicts (docs/phase-diagram.md): the
# 2 x 2 seven-phase sweep of options/diagram_relaxed_test.opts (no warm starts, so every relaxation
# starts from the generator's mesh at its lattice parameter); then every row's mesh is relaxed
# again by a plain `ermorph -phase ... -stability` at the row's lattice parameter (for an
# unbounded or degenerate row: where its relaxation stopped) and must give the row's relax_verdict
# (the summary's relax.verdict), its exit_code (the program's exit status) and the status that
# verdict implies: unbounded below; degenerate mesh; not converged; or converged with the row's
# negative-mode count. No row may be an error (the lattice virial's rebuilt-energy check used to
# fail on the helicoid and the saddle, when the self-avoidance term was decided at the start shape).
set -euo pipefail
exe=${1:?usage: diagram_relaxed.sh ERMORPH}
src=${ERM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$exe" -phase_diagram -options_file "$src/options/diagram_relaxed_test.opts" -diagram_warm 0 -diagram_warm_lattice 0 -diagram_csv "$tmp/r.csv" >"$tmp/r.log" 2>&1 || { cat "$tmp/r.log"; exit 1; }
python3 - "$tmp/r.csv" "$exe" "$tmp" "$tmp/r.log" <<'PY'
import csv, json, math, subprocess, sys
rows = list(csv.DictReader(open(sys.argv[1])))
log = open(sys.argv[4]).read().splitlines()
exe, tmp = sys.argv[2], sys.argv[3]
bad, seen = 0, {}
def mesh(ph, l):  # the generator's options at lattice parameter l (docs/phases.md defaults, scaled)
    return {"flat": ["-cell_perp", l], "sponge": ["-cell_size", l, "-volume_fraction", "0.5"],
            "droplet": ["-cell_size", l, "-droplet_radius", repr(0.3 * float(l)), "-volume_keep"],
            "nematic": ["-nematic_spacing", l, "-nematic_length", "1"], "yjunction": ["-cell_size", l],
            "helicoid": ["-helicoid_spacing", repr(float(l) / 2), "-helicoid_pitch", repr(float(l) / 4), "-helicoid_core", repr(0.075 * float(l))],
            "saddle": ["-cell_size", l, "-patch_size", repr(0.15 * float(l))]}[ph]
for r in rows:
    ph, st = r["phase"], r["status"]
    seen[ph] = seen.get(ph, 0) + 1
    if st == "error":
        print("FAIL %s x %s mu %s: an error row: %s" % (ph, r["x"], r["mu"], [l for l in log if ("x %g" % float(r["x"])) in l and (", %s: error" % ph) in l])); bad += 1; continue
    if not r["lattice_parameter"]:
        print("FAIL %s x %s mu %s: status %s without a lattice parameter" % (ph, r["x"], r["mu"], st)); bad += 1; continue
    # -relax_saddle_escape 0: the diagram certifies its meshes itself and keeps the escape off
    args = [exe, "-phase", ph, "-phase_refine", "1", "-relax_remesh", "0", "-relax_saddle_escape", "0", "-relax_quiet", "-kappa", "5", "-kappa_G", "5", "-B", "1", "-Delta", "0.1",
            "-mu", r["mu"], "-gamma", r["gamma"], "-stability", "-summary", tmp + "/s.json"] + mesh(ph, r["lattice_parameter"])
    p = subprocess.run(args, capture_output=True, text=True)
    s = json.load(open(tmp + "/s.json"))
    verdict = s["relax"]["verdict"]
    neg = s["stability"]["negative_modes"] if s.get("stability") else None
    # the row's status follows the relaxation's verdict (ErmRelaxGetVerdict), its exit_code the program's
    want = {"unbounded_below": "unbounded_below", "degenerate_mesh": "degenerate_mesh", "relax_not_converged": "not_converged"}.get(st, "converged")
    ok = verdict == want == r["relax_verdict"] and p.returncode == int(r["exit_code"]) and (want != "converged" or neg == int(r["negative_modes"]))
    print("%-9s x %-6.3g mu %-3s %-20s plain run: verdict %-15s exit %d, negative modes %s (row: %s, exit %s, %s) %s" % (ph, float(r["x"]), r["mu"], st, verdict, p.returncode, neg, r["relax_verdict"], r["exit_code"], r["negative_modes"], "ok" if ok else "FAIL"))
    if not ok: bad += 1
if len(seen) != 7 or any(v != 4 for v in seen.values()): print("FAIL: rows per phase", seen); bad += 1
sys.exit(1 if bad else 0)
PY
# The issue's own 2 x 2 relaxed check (bare defaults: no self-avoidance): every phase a row at every
# point, each status one of the verdict-derived ones, consistent with its relax_verdict and exit_code.
"$exe" -phase_diagram -diagram_protocol relaxed -diagram_phases flat,helicoid,sponge,droplet,nematic,yjunction,saddle -diagram_x 0.05:20:2 -diagram_mu -2:2:2 -kappa 5 -kappa_G 5 -diagram_csv "$tmp/i.csv" >"$tmp/i.log" 2>&1 || { cat "$tmp/i.log"; exit 1; }
python3 - "$tmp/i.csv" <<'PY'
import csv, collections, sys
rows = list(csv.DictReader(open(sys.argv[1])))
verdict = {"unbounded_below": ("unbounded_below", "4"), "degenerate_mesh": ("degenerate_mesh", "5"), "relax_not_converged": ("not_converged", "3")}
bad = 0
for r in rows:
    want = verdict.get(r["status"], ("converged", "0") if r["status"] in ("at_lower_bound", "at_upper_bound", "lattice_not_converged", "interior_minimum", "unstable") else None)
    if want != (r["relax_verdict"], r["exit_code"]):
        print("FAIL %s x %s mu %s: status %s, relax_verdict %s, exit_code %s" % (r["phase"], r["x"], r["mu"], r["status"], r["relax_verdict"], r["exit_code"])); bad += 1
n = collections.Counter(r["phase"] for r in rows)
print("issue's 2 x 2 relaxed check: %d rows, statuses %s" % (len(rows), dict(collections.Counter(r["status"] for r in rows))))
if len(n) != 7 or any(v != 4 for v in n.values()): print("FAIL: rows per phase", dict(n)); bad += 1
sys.exit(1 if bad else 0)
PY
