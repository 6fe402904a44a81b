#!/bin/bash
# Junction force balance of -phase saddle where it relaxes (docs/phases.md, "saddle"):
# mu = 1, gamma = 0.5, Gamma = 0.9 (> 0), kappa = 5, kappa_G = -1, cell 1 x 1 x 0.5, patch
# half-diagonal 0.25, Newton, levels 1-3 (level 3 = level 2 relaxed, refined once and relaxed:
# -relax_refine 1). At each of the 4 junctions (the patch corners, where a tubule ends) the forces
# are split from the relaxed VTU as in yjunction_balance.sh: tubule tension Gamma t, patch line
# tension gamma (u_1 + u_2), patch surface tension -mu dA/dx of the corner's faces. The tubules are
# horizontal (E/W corners are joined at one height, N/S at another), so nothing holds the saddle's
# height: the patch relaxes flat (levels 2-3: bending < 1e-25, |Int K| = |gauss/kappa_G| < 3e-13,
# z spread < 2e-15 with -relax_edge_rings 0; level 1 stops at z spread 1.4e-5), H -> 0 holds but K < 0 does not. Continuum:
# edges are arcs of radius gamma/mu = 0.5, corner angle theta with 2 gamma cos(theta/2) = Gamma
# (51.684 deg), half-diagonal 0.2321, E = 1.716672. Measured with the default edge-following gauge
# (-relax_edge_rings 8, docs/relax.md): junction residual 4.4e-5 (level 1), 4.1e-5 (level 2: one
# Newton cycle, no remesh, 95 vertices, stops like level 1 on the soft saddle mode at z spread
# 1.2e-5, |g| 8e-10), 1.2e-9 (level 3, flat to 4e-10); |F_area| 0.0333, 0.0076, 0.0038 and corner
# angle offsets 8.16, 1.97, 0.99 deg (levels 1-3, first order); E - E_continuum 8.4e-4, 2.5e-4,
# 6.4e-5 (second order). Without it (-relax_edge_rings 0) level 2's first cycle ended
# DIVERGED_MAXITS (|g| 6.5), remeshing to 82 vertices went flat, and the offsets were 0.0196 / 4.94
# deg and 0.0097 / 2.49 deg at levels 2, 3.
# The area force and angle offset depend on where the edge vertices settle (a gauge-restricted
# minimum, chosen by the path: the fused kernels' round-off takes level 2 flat to z spread 8e-8 at
# a 5e-5 lower E, with |F_area| 0.0180, 0.0089 and offsets 4.55, 2.29 deg at levels 2, 3); what
# the discretisation fixes is their first order: at most level 1's (the same on both paths) / 2^(L-1).
# Checked: converged, 4 junctions, chi 1, residual < 1e-4 (levels 1, 2) / 1e-6 Gamma, |F_tubule| = Gamma,
# patch flat (z spread < 1e-4 (levels 1, 2) / 1e-8, |Int K| < 1e-6, bending < 1e-10), area force and angle offset within 1.25x of
# level 1's measured / 2^(L-1) and decreasing with the level, energy within 1.25x of its measured
# distance to the continuum.
set -u
exe=${1:?usage: saddle_balance.sh ERMORPH}
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
lv=("" "-phase_refine 1" "-phase_refine 2" "-phase_refine 2 -relax_refine 1")
for L in 1 2 3; do
  timeout 120 "$exe" -phase saddle -saddle_net flat -cell_size 1,1,0.5 -patch_size 0.25 ${lv[$L]} -kappa 5 -kappa_G -1 -mu 1 -gamma 0.5 \
    -tubule_gamma 0.9 -tao_type nls -relax_cycles 20 -relax_quiet -summary s$L.json -vtu s$L.vtu >log$L 2>&1 || { echo "FAIL run level $L"; tail -5 log$L; exit 1; }
done
PYTHONPATH="$here" python3 - <<'PY'
import json, math
from junction_forces import load, junctions, add, nrm
mu, g, G, kG = 1.0, 0.5, 0.9, -1.0
def analyse(fn):
    m = load(fn); P, vid, tris, H = m['P'], m['vid'], m['tris'], m['pd']['mean_curvature']
    bv = {vid[x] for e in m['bnd'] for x in e}
    Hmax = max(abs(H[x]) for t in tris for x in t if vid[x] not in bv)
    zs = [P[x][2] for t in tris for x in t]
    return junctions(m, mu, g, G), Hmax, max(zs) - min(zs)
th = 2*math.acos(G/(2*g)); R = g/mu; phi = math.pi/2 - th; c = 2*R*math.sin(phi/2); a = c/math.sqrt(2)
E_c = G*2*(1 - 2*a) + g*4*R*phi + mu*(2*a*a - 4*R*R/2*(phi - math.sin(phi)))
theta_c = math.degrees(th)
meas = {1: (0.0333, 8.16, 8.4e-4), 2: (0.0076, 1.97, 2.5e-4), 3: (0.0038, 0.99, 6.4e-5)}
flat = {1: 1e-4, 2: 1e-4, 3: 1e-8}   # levels 1, 2 stop with the saddle mode at 1e-5 (their junction residual 4e-5)
ok = True; prev = None
for L in (1, 2, 3):
    (J, Hmax, zsp), s = analyse(f's{L}.vtu'), json.load(open(f's{L}.json'))
    e = s['energy']; IK = e['gauss']/kG
    res = max(nrm(add(add(a, b), c)) for a, b, c, _ in J)
    fa = max(nrm(c) for _, _, c, _ in J); dth = max(t for *_, t in J) - theta_c
    dE = e['total'] - E_c
    good = (len(J) == 4 and s['euler_characteristic'] == 1 and s['relax']['reason'].startswith('CONVERGED') and res < (1e-4 if L < 3 else 1e-6*G)
            and all(abs(nrm(a) - G) < 1e-12 for a, *_ in J) and zsp < flat[L] and abs(IK) < 1e-6 and e['bending'] < 1e-10
            and fa < 1.25*meas[1][0]/2**(L-1) and 0 < dth < 1.25*meas[1][1]/2**(L-1) and 0 < dE < 1.25*meas[L][2]
            and (prev is None or (fa < prev[0] and dth < prev[1])))
    ok &= good; prev = (fa, dth)
    print('ok  ' if good else 'FAIL', f"level {L} ({s['vertices']} vertices, {s['relax']['reason']}): E {e['total']:.6f} (continuum {E_c:.6f}), "
          f"bending {e['bending']:.1e}, Int K {IK:.1e}, max|H| inner {Hmax:.1e}, z spread {zsp:.1e}; {len(J)} junctions, residual {res:.2e}, "
          f"|F_line| {max(nrm(b) for _, b, _, _ in J):.5f}, |F_area| {fa:.5f}, corner angle {theta_c+dth:.3f} deg (continuum {theta_c:.3f})")
raise SystemExit(0 if ok else 1)
PY
