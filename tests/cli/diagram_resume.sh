#!/usr/bin/env bash
# Kill and resume (docs/phase-diagram.md): the 3 x 3 seven-phase diagram of
# options/diagram_test.opts is SIGKILLed once its CSV holds some but not all rows (the file is
# polled), then continued with -diagram_resume; the result must equal an uninterrupted run in
# every column but `seconds`, and the transition lines (bisected from the finished CSV) must be
# the same file. The test fails if the kill came too late to interrupt anything.
set -euo pipefail
exe=${1:?usage: diagram_resume.sh ERMORPH}
src=${ERM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
tmp=$(mktemp -d)
pid=
cleanup() { [ -n "$pid" ] && kill -9 "$pid" 2>/dev/null; rm -rf "$tmp"; }
trap cleanup EXIT
opts=(-phase_diagram -options_file "$src/options/diagram_test.opts")
want=64 # header + 3 x 3 points x 7 phases
"$exe" "${opts[@]}" -diagram_csv "$tmp/full.csv" >"$tmp/full.log" 2>&1 || { cat "$tmp/full.log"; exit 1; }
[ "$(wc -l <"$tmp/full.csv")" -eq $want ] || { echo "FAIL: uninterrupted run wrote $(wc -l <"$tmp/full.csv") lines, want $want"; exit 1; }
"$exe" "${opts[@]}" -diagram_csv "$tmp/cut.csv" >"$tmp/cut.log" 2>&1 &
pid=$!
# kill once at least 12 rows (header + 11) are there: past the first point, before the end
for _ in $(seq 1 6000); do
  n=$( [ -f "$tmp/cut.csv" ] && wc -l <"$tmp/cut.csv" || echo 0)
  [ "$n" -ge 12 ] && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.01
done
kill -9 "$pid" 2>/dev/null || true
wait "$pid" 2>/dev/null || true
pid=
n=$(wc -l <"$tmp/cut.csv")
echo "killed (SIGKILL) with $n of $want lines written"
if [ "$n" -ge $want ] || [ "$n" -lt 2 ]; then echo "FAIL: the kill did not interrupt the sweep ($n lines)"; exit 1; fi
"$exe" "${opts[@]}" -diagram_resume -diagram_csv "$tmp/cut.csv" >"$tmp/resume.log" 2>&1 || { cat "$tmp/resume.log"; exit 1; }
for f in full cut; do sed 1d "$tmp/$f.csv" | awk -F, -v OFS=, '{NF--; print}' | sort >"$tmp/$f.cmp"; done
[ "$(head -1 "$tmp/cut.csv")" = "$(head -1 "$tmp/full.csv")" ] || { echo "FAIL: header"; exit 1; }
if cmp -s "$tmp/full.cmp" "$tmp/cut.cmp"; then
  echo "resumed = uninterrupted: $(wc -l <"$tmp/cut.cmp") rows identical (all columns but seconds), no duplicates"
else
  echo "FAIL: resumed CSV differs from the uninterrupted one:"; diff "$tmp/full.cmp" "$tmp/cut.cmp" | head -20; exit 1
fi
# the sponge wins every point, so the lines are those among the other six (nothing recomputed)
six=(-diagram_resume -diagram_phases flat,helicoid,droplet,nematic,yjunction,saddle -diagram_line_tol 1e-2)
for f in full cut; do
  "$exe" "${opts[@]}" "${six[@]}" -diagram_csv "$tmp/$f.csv" >"$tmp/$f.six.log" 2>&1 || { cat "$tmp/$f.six.log"; exit 1; }
done
[ "$(wc -l <"$tmp/full_lines.csv")" -ge 2 ] || { echo "FAIL: no transition lines among the six"; exit 1; }
if cmp -s "$tmp/full_lines.csv" "$tmp/cut_lines.csv"; then
  echo "resumed = uninterrupted: the same $(($(wc -l <"$tmp/cut_lines.csv") - 1)) transition points"
else
  echo "FAIL: the transition lines differ:"; diff "$tmp/full_lines.csv" "$tmp/cut_lines.csv" | head; exit 1
fi
