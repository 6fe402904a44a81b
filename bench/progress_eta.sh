#!/usr/bin/env bash
# How good is the refinement chain's ETA (docs/relax.md, "Watching a run")? Runs a chain, stamps
# every progress line with the wall time it arrived, and prints for each cycle line the ETA it
# gave against the time the run actually still took (to the verdict line).
# usage: bench/progress_eta.sh [ERMORPH] -- OPTIONS...   (default: Schwarz P from level 1, 5 refinements)
set -uo pipefail
ermorph=${1:-build/ermorph}
shift $(( $# > 0 ? 1 : 0 ))
[ "${1:-}" = "--" ] && shift
opts=("$@")
[ ${#opts[@]} -gt 0 ] || opts=(-surface schwarzp -surface_refine 1 -kappa 0 -kappa_G 0 -mu 1 -volume_fraction 0.5 -relax_refine 5)
echo "command: $ermorph ${opts[*]}"
"$ermorph" "${opts[@]}" 2>&1 | python3 -c '
import re, sys, time
t0, rows = time.time(), []
for line in sys.stdin:
    t = time.time() - t0
    m = re.match(r"relax cycle +(\d+) level (\d+)/\d+: (\d+) vertices.*; (ETA .*)$", line.rstrip())
    if m: rows.append((t, m.group(1), m.group(2), m.group(3), m.group(4)))
    if line.startswith("ermorph: relaxation"): end = t
def sec(e):
    m = re.match(r"ETA (?:> )?(?:(\d+) h (\d+) min|(\d+) min (\d+) s|([\d.e+-]+) s)", e)
    if not m: return None
    h, hm, mi, ms, s = m.groups()
    return int(h) * 3600 + int(hm) * 60 if h else int(mi) * 60 + int(ms) if mi else float(s)
print("cycle level vertices  at_s  eta_s  actual_s  eta/actual")
for t, c, l, n, e in rows:
    p, a = sec(e), end - t
    print(f"{c:>5} {l:>5} {n:>8} {t:6.1f} " + (f"{p:6.1f}" if p is not None else "     ?") + f" {a:8.1f}  " + (f"{p / a:.2f}" if p is not None and a > 0 else e))
'
