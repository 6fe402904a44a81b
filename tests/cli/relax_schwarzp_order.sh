#!/bin/bash
# Schwarz P (tension only, volume fraction 0.5) at refinement levels 1..4 (92 -> 6140 vertices):
# area/L^2 -> 2.345102884, chi = -4 at every level, and the error falls at second order
# (measured ratios 3.9-4.0 per level: docs/relax.md). Prints the per-level errors and orders.
set -u
exe=${1:?usage: relax_schwarzp_order.sh ERMORPH}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
for k in 0 1 2 3; do
  timeout 60 "$exe" -surface schwarzp -surface_refine 1 -mu 1 -kappa 0 -kappa_G 0 -volume_fraction 0.5 -relax_refine $k \
    -relax_quiet -summary p$k.json >log 2>&1 || { echo "FAIL level $((k + 1))"; tail -5 log; exit 1; }
done
python3 - <<'PY'
import json, math
exact, prev, ok = 2.345102884, None, True
for k in range(4):
    d = json.load(open(f'p{k}.json')); err = (d['area'] - exact) / exact
    order = '' if prev is None else f', order {math.log2(abs(prev / err)):.2f}'
    chi_ok = d['euler_characteristic'] == -4 and abs(d['volume'] - 0.5) < 1e-10
    ok &= chi_ok and err > 0
    if prev is not None and k >= 2: ok &= 1.8 < math.log2(abs(prev / err)) < 2.3
    print(f"level {k+1}: {d['vertices']:6d} vertices, area {d['area']:.9f}, error {err:.3e}{order}, chi {d['euler_characteristic']}, {d['relax']['seconds']:.3g} s")
    prev = err
print('ok  ' if ok else 'FAIL', 'Schwarz P: second-order convergence of the area, chi = -4')
raise SystemExit(0 if ok else 1)
PY
