#!/usr/bin/env bash
# A 3 x 3 phase diagram with relaxed, lattice-optimised phases (options/diagram_test.opts) on 1
# rank and on 2 ranks (one point colour per rank, whole x rows per colour): the same CSV, every
# column but the timing `seconds`, compared exactly (the %.17g text: each point is relaxed on a
# one-rank colour, and the warm start along mu does not depend on the distribution). Also checks
# the physics of the rows (docs/phase-diagram.md), and a 2-rank colour (distributed relaxation and
# spectrum) against the serial rows.
set -euo pipefail
exe=${1:?usage: diagram_ranks.sh ERMORPH}
src=${ERM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
opts=(-phase_diagram -options_file "$src/options/diagram_test.opts")
"$exe" "${opts[@]}" -diagram_csv "$tmp/np1.csv" >"$tmp/np1.log" 2>&1 || { cat "$tmp/np1.log"; exit 1; }
mpiexec -n 2 --oversubscribe "$exe" "${opts[@]}" -diagram_csv "$tmp/np2.csv" >"$tmp/np2.log" 2>&1 || { cat "$tmp/np2.log"; exit 1; }
# drop the last column (seconds), sort rows by key
for f in np1 np2; do sed 1d "$tmp/$f.csv" | awk -F, -v OFS=, '{NF--; print}' | sort >"$tmp/$f.cmp"; done
fail=0
n=$(wc -l <"$tmp/np1.cmp")
[ "$n" -eq 36 ] || { echo "FAIL: $n rows on 1 rank, want 3 x 3 x 4 = 36"; fail=1; }
if cmp -s "$tmp/np1.cmp" "$tmp/np2.cmp"; then echo "np 1 = np 2: $n rows identical (all columns but seconds)"
else echo "FAIL: np 1 and np 2 CSVs differ:"; diff "$tmp/np1.cmp" "$tmp/np2.cmp" | head -20; fail=1; fi
# physics of the rows: flat_mesh = flat (f to 1e-12, d to 1e-7), relaxed minimum, stable by the Hessian;
# sponge_mesh at the bound 0.8 like the analytic sponge, f within 8% of f_SP(0.8), shape stable
awk -F, '
  { key = $1 "," $2; f[key "," $3] = $5; d[key "," $3] = $8; st[key "," $3] = $9; s[key "," $3] = $6; neg[key "," $3] = $11; keys[key] = 1 }
  END { for (k in keys) {
      ef = (f[k ",flat_mesh"] - f[k ",flat"]) / f[k ",flat"]; if (ef < 0) ef = -ef
      ed = (d[k ",flat_mesh"] - d[k ",flat"]) / d[k ",flat"]; if (ed < 0) ed = -ed
      es = (f[k ",sponge_mesh"] - f[k ",sponge"]) / f[k ",sponge"]; if (es < 0) es = -es
      if (ef > mf) mf = ef; if (ed > md) md = ed; if (es > ms) ms = es
      if (ef > 1e-12 || ed > 1e-7 || st[k ",flat_mesh"] != "relaxed_minimum" || s[k ",flat_mesh"] != 1 || neg[k ",flat_mesh"] != 0) { print "FAIL flat_mesh " k ": " f[k ",flat_mesh"] " " d[k ",flat_mesh"] " " st[k ",flat_mesh"]; bad++ }
      if (es > 0.08 || d[k ",sponge_mesh"] != 0.80000000000000004 || st[k ",sponge_mesh"] != "uv_runaway_lower_bound" || s[k ",sponge_mesh"] != 0 || neg[k ",sponge_mesh"] != 0) { print "FAIL sponge_mesh " k ": " f[k ",sponge_mesh"] " " d[k ",sponge_mesh"] " " st[k ",sponge_mesh"]; bad++ }
      n++ }
    printf "%d points: flat_mesh - flat: f %.2g, d* %.2g (rel.); sponge_mesh vs f_SP(0.8): %.3g (rel., level 1)\n", n, mf, md, ms
    exit (bad > 0 || n != 9) }' "$tmp/np1.cmp" || fail=1
# one colour of 2 ranks: every point relaxed, certified and lattice-optimised on a distributed mesh;
# the same rows to round-off (f 1e-12, lattice parameter 1e-9, lowest eigenvalue 1e-8 relative)
mpiexec -n 2 --oversubscribe "$exe" "${opts[@]}" -diagram_subcomms 1 -diagram_csv "$tmp/c2.csv" >"$tmp/c2.log" 2>&1 || { cat "$tmp/c2.log"; exit 1; }
python3 - "$tmp/np1.csv" "$tmp/c2.csv" <<'PY' || fail=1
import csv, sys
load = lambda f: {(r["x"], r["mu"], r["phase"]): r for r in csv.DictReader(open(f))}
a, b = load(sys.argv[1]), load(sys.argv[2])
tol = {"f": 1e-12, "lattice_parameter": 1e-9, "lowest_eigenvalue": 1e-8}
worst, bad = {}, 0
if a.keys() != b.keys(): print("FAIL: different points/phases"); sys.exit(1)
for k in a:
    for c in a[k]:
        if c == "seconds": continue
        u, v = a[k][c], b[k][c]
        if c in tol and u and v:
            d = abs(float(u) - float(v)) / max(abs(float(u)), 1e-300)
            worst[c] = max(worst.get(c, 0), d)
            if d > tol[c]: print("FAIL", k, c, u, v); bad += 1
        elif u != v: print("FAIL", k, c, u, v); bad += 1
print("np 2, one colour: %d rows; worst relative differences %s" % (len(a), {c: "%.1e" % d for c, d in worst.items()}))
sys.exit(1 if bad else 0)
PY
grep -q ",nan\|,inf" "$tmp/np1.csv" && { echo "FAIL: nan/inf in the CSV"; fail=1; }
exit $fail
