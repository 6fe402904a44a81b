#!/usr/bin/env bash
# Stability benchmark: lowest 10 eigenpairs of the flat periodic sheet (kappa 1, mu 0.5) vs mesh
# size, for Krylov-Schur + shift-and-invert (default), LOBPCG and Jacobi-Davidson, and the
# inertia-only certificate; residual norms and the error against the discrete symbol.
# usage: [METHODS="krylovschur index"] [REPEAT=3] bench/stability.sh ERMORPH [levels...]   (default
#        levels 5 6 7 8; level N = 4^N vertices). Medians of REPEAT runs; the seconds columns are
#        wall time, CPU s (user + sys) is the whole process; load is the 1-minute load average.
set -euo pipefail
ermorph=${1:-build/ermorph}; shift || true
levels=${*:-5 6 7 8}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
common="-surface flat -kappa 1 -mu 0.5 -kappa_G 0 -stability_only -stability_nev 10"
declare -A method=(
  [krylovschur]=""
  [lobpcg]="-eps_type lobpcg -eps_smallest_real -st_type precond -st_ksp_type preonly -st_pc_type cholesky -st_pc_factor_mat_solver_type mumps -st_shift -1"
  [jd]="-eps_type jd -eps_target -1 -st_ksp_type gmres -st_ksp_rtol 1e-3 -st_pc_type cholesky -st_pc_factor_mat_solver_type mumps"
  [index]="-stability_index"
)
printf "| level | vertices | method | seconds (stability) | factorisations | eigensolver s | process CPU s | max residual | max rel. error vs symbol | load |\n|---|---|---|---|---|---|---|---|---|---|\n"
for N in $levels; do
  for m in ${METHODS:-krylovschur lobpcg jd index}; do
    : > "$work/t"; : > "$work/w"; fail=0
    for r in $(seq "${REPEAT:-3}"); do
      /usr/bin/time -f "%U %S" -a -o "$work/t" $ermorph $common -surface_refine "$N" ${method[$m]} -summary "$work/s.json" > "$work/log" 2>&1 || { fail=1; break; }
      python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["stability"]["seconds"])' "$work/s.json" >> "$work/w"
    done
    [ $fail = 0 ] || { echo "| $N | | $m | failed | | | | | | |"; continue; }
    python3 - "$work/s.json" "$N" "$m" "$work/log" "$work/t" "$work/w" <<'PY'
import json, math, sys, re, statistics
s = json.load(open(sys.argv[1])); N = int(sys.argv[2]); m = sys.argv[3]
st = s["stability"]; n = 2**N; h = 1.0/n
sym = sorted(4/h**2*(math.sin(math.pi*a*h)**2+math.sin(math.pi*b*h)**2) for a in range(n) for b in range(n) if a or b)
sym = [L*L + 0.5*L for L in sym]
ev = st["eigenvalues"]; res = st["residuals"]
err = max([abs(e - x)/x for e, x in zip(ev, sym)] or [0])
log = open(sys.argv[4]).read()
f = re.search(r"(\d+) factorisations ([0-9.e+-]+) s", log); e = re.search(r"\(([a-z]+)/([a-z]+) ([0-9.e+-]+) s\)", log)
cpu = statistics.median(sum(map(float, l.split()[:2])) for l in open(sys.argv[5]) if l.strip() and l.split()[0][0].isdigit())
wall = statistics.median(float(v) for v in open(sys.argv[6]).read().split()); load = open('/proc/loadavg').read().split()[0]
print(f"| {N} | {s['vertices']} | {m} | {wall:.3g} | {f.group(1) + ' in ' + f.group(2) + ' s' if f else ''} | {e.group(3) if e else ''} | {cpu:.3g} | {max(res or [0]):.2e} | {err:.2e} | {load} |")
PY
  done
done
