#!/bin/bash
# Junction force balance of -phase yjunction where it relaxes (docs/phases.md, "yjunction"):
# mu = 0.3, gamma = 0.5, Gamma = 0.9 (> 0: the patches' edges and the tubules pull), kappa = 5,
# kappa_G = -1, patch side 0.2, Newton, levels 1-3. At each of the 6 junctions (a patch-edge
# vertex where a tubule ends) the forces are split from the relaxed VTU: the tubule tension
# Gamma t (t along the arm), the patch line tension gamma (u_1 + u_2) (u along the two free edges)
# and the patch surface tension -mu dA/dx of the faces at the corner; the patch stays flat, so
# bending and gauss add nothing. Continuum: the area force is not concentrated at a corner, so
# 2 gamma cos(theta/2) = Gamma at the corner angle theta = 51.68 deg (the edges bow to arcs of
# radius gamma/mu). Measured: |F_tubule + F_line + F_area| <= 2e-9 at every junction; the area
# force 0.0167, 0.0096, 0.0061 (levels 1-3) and the corner angle 55.92, 54.15, 53.27 deg
# (offsets 4.24, 2.47, 1.59 deg) tend to the continuum at about first order.
# Checked: residual < 1e-6 Gamma at the 6 junctions, tubule force = Gamma, line force along the
# arm within 1e-6 of -(Gamma - |F_area|), area force and angle offset within 1.25x of the measured
# ones at each level and decreasing with the level.
set -u
exe=${1:?usage: yjunction_balance.sh ERMORPH}
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
for L in 1 2 3; do
  timeout 120 "$exe" -phase yjunction -cell_size 1 -patch_size 0.2 -phase_refine $L -kappa 5 -kappa_G -1 -mu 0.3 -gamma 0.5 \
    -tubule_gamma 0.9 -tao_type nls -relax_cycles 6 -relax_quiet -summary y$L.json -vtu y$L.vtu >log$L 2>&1 || { echo "FAIL run level $L"; tail -5 log$L; exit 1; }
done
PYTHONPATH="$here" python3 - <<'PY'
import json, math
from junction_forces import load, junctions as jf, add, dot, nrm, unit
mu, g, G = 0.3, 0.5, 0.9
junctions = lambda fn: jf(load(fn), mu, g, G)
theta_c = math.degrees(2*math.acos(G/(2*g)))
meas = {1: (0.0167, 4.24), 2: (0.0096, 2.47), 3: (0.0061, 1.59)}
ok = True; prev = None
for L in (1, 2, 3):
    J = junctions(f'y{L}.vtu'); s = json.load(open(f'y{L}.json'))
    res = max(nrm(add(add(a, b), c)) for a, b, c, _ in J)
    fa = max(nrm(c) for _, _, c, _ in J); dth = max(t for *_, t in J) - theta_c
    along = max(abs(dot(b, unit(a)) + G - nrm(c)) for a, b, c, _ in J)
    good = (len(J) == 6 and s['relax']['reason'].startswith('CONVERGED') and res < 1e-6*G and along < 1e-6
            and all(abs(nrm(a) - G) < 1e-12 for a, *_ in J) and fa < 1.25*meas[L][0] and 0 < dth < 1.25*meas[L][1]
            and (prev is None or (fa < prev[0] and dth < prev[1])))
    ok &= good; prev = (fa, dth)
    print('ok  ' if good else 'FAIL', f"level {L} ({s['vertices']} vertices, {s['relax']['reason']}): {len(J)} junctions, residual {res:.2e}, |F_area| {fa:.5f}, corner angle {theta_c+dth:.3f} deg (continuum {theta_c:.3f})")
raise SystemExit(0 if ok else 1)
PY
