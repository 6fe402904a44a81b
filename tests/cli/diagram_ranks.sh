#!/usr/bin/env bash
# A 3 x 3 phase diagram of all seven phases (options/diagram_test.opts, paper protocol) on 1 rank
# and on 2 ranks (one point colour per rank, whole x rows per colour): the same CSV in every column
# but the timing `seconds`, compared exactly (the %.17g text: each point is computed on a one-rank
# colour). The sponge at the cut-off wins every point, so there are no lines among the seven; the
# transition lines among the other six (the same CSVs, -diagram_resume with six phases: nothing is
# recomputed, only the lines are bisected) must be the same file on 1 and 2 ranks. Then one point on
# one colour of 2 ranks (distributed relaxations and spectra) against the serial rows.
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
[ "$n" -eq 63 ] || { echo "FAIL: $n rows on 1 rank, want 3 x 3 x 7 = 63"; fail=1; }
for ph in flat helicoid sponge droplet nematic yjunction saddle; do
  k=$(awk -F, -v p=$ph '$3 == p' "$tmp/np1.cmp" | wc -l)
  [ "$k" -eq 9 ] || { echo "FAIL: $k rows of $ph, want 9"; fail=1; }
done
if cmp -s "$tmp/np1.cmp" "$tmp/np2.cmp"; then echo "np 1 = np 2: $n rows identical (all columns but seconds)"
else echo "FAIL: np 1 and np 2 CSVs differ:"; diff "$tmp/np1.cmp" "$tmp/np2.cmp" | head -20; fail=1; fi
[ "$(wc -l <"$tmp/np1_lines.csv")" -eq 1 ] || { echo "FAIL: transition lines among the seven (the sponge wins everywhere)"; fail=1; }
six=(-diagram_resume -diagram_phases flat,helicoid,droplet,nematic,yjunction,saddle -diagram_line_tol 1e-2)
"$exe" "${opts[@]}" "${six[@]}" -diagram_csv "$tmp/np1.csv" -diagram_lines "$tmp/l1.csv" >"$tmp/l1.log" 2>&1 || { cat "$tmp/l1.log"; exit 1; }
mpiexec -n 2 --oversubscribe "$exe" "${opts[@]}" "${six[@]}" -diagram_csv "$tmp/np2.csv" -diagram_lines "$tmp/l2.csv" >"$tmp/l2.log" 2>&1 || { cat "$tmp/l2.log"; exit 1; }
nl=$(($(wc -l <"$tmp/l1.csv") - 1))
[ "$nl" -ge 1 ] || { echo "FAIL: no transition lines among the six"; fail=1; }
if cmp -s "$tmp/l1.csv" "$tmp/l2.csv"; then echo "np 1 = np 2: $nl transition points among six phases identical"
else echo "FAIL: the transition lines differ:"; diff "$tmp/l1.csv" "$tmp/l2.csv" | head; fail=1; fi
# every row has a status, and the stability columns where a mesh was certified
awk -F, 'NR > 1 && ($9 == "" || $15 == "" || $16 == "" || ($16 != "no_mesh" && $16 != "error" && $11 == "")) { print "FAIL: row without status/verdict: " $0; bad++ } END { exit bad > 0 }' "$tmp/np1.csv" || fail=1
grep -q ",nan\|,inf" "$tmp/np1.csv" && { echo "FAIL: nan/inf in the CSV"; fail=1; }
# one point on one colour of 2 ranks: the same f to round-off; the same verdict where the mesh
# relaxation converged (a runaway mesh's spectrum depends on the layout), lowest eigenvalue to 1e-6
# of max(|lambda|, 1) (zero modes come out at +-1e-12)
mpiexec -n 2 --oversubscribe "$exe" "${opts[@]}" -diagram_x 20:20:1 -diagram_mu -2:-2:1 -diagram_subcomms 1 -diagram_csv "$tmp/c2.csv" >"$tmp/c2.log" 2>&1 || { cat "$tmp/c2.log"; exit 1; }
python3 - "$tmp/np1.csv" "$tmp/c2.csv" <<'PY' || fail=1
import csv, sys
load = lambda f: {(r["x"], r["mu"], r["phase"]): r for r in csv.DictReader(open(f))}
b = load(sys.argv[2])
a = {k: r for k, r in load(sys.argv[1]).items() if k in b}
tol = {"f": 1e-10, "lattice_parameter": 1e-9, "lowest_eigenvalue": 1e-6}
worst, bad = {}, 0
if len(b) != 7 or a.keys() != b.keys(): print("FAIL: different points/phases"); sys.exit(1)
for k in a:
    conv = a[k]["mesh_relaxation"] == "converged"
    for c in a[k]:
        if c in ("seconds", "lattice_iterations"): continue
        if not conv and c in ("negative_modes", "lowest_eigenvalue", "stable"): continue
        u, v = a[k][c], b[k][c]
        if c in tol and u and v:
            d = abs(float(u) - float(v)) / max(abs(float(u)), 1.0 if c == "lowest_eigenvalue" else 1e-300)
            worst[c] = max(worst.get(c, 0), d)
            if d > tol[c]: print("FAIL", k, c, u, v); bad += 1
        elif u != v: print("FAIL", k, c, u, v); bad += 1
print("np 2, one colour: %d rows; worst relative differences %s" % (len(a), {c: "%.1e" % d for c, d in worst.items()}))
sys.exit(1 if bad else 0)
PY
exit $fail
