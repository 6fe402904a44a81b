#!/bin/bash
# -phase saddle -saddle_net burgers (docs/phases.md, "saddle"): 2 x 2 saddles per cell 2 x 2 x 1 whose
# tubules climb Lz/4, patch half-diagonal 0.25, mu = 1, gamma = 0.5, Gamma = 0.9, kappa = 5,
# kappa_G = 0, trust-region Newton (ntr), levels 1 and 2, then -stability. Measured (docs/phases.md):
#   level 1 (124 vertices): E 7.139041, Int K -0.4919, max|H| off the edges 3.88e-2, h 0.03597
#   level 2 (380 vertices, regularised after cycle 1): E 7.135040, Int K -0.6202, max|H| 1.55e-2, h 0.03726
# Why ntr: the net is a saddle, and a line-search Newton (nls) reaches it at level 2 only while
# round-off keeps the step out of the scissor mode: of 4 MUMPS orderings x 2 kernels (main's and
# the fused ones) 2 converged on the generator's mesh (E 7.139717) or after a remesh (7.134978),
# the rest ended DIVERGED_LS_FAILURE with 13-44 negative modes. ntr ends cycle 1 (200 its) at E 7.139717
# (|g| < 1e-3, a 2.6-degree corner), the regularised mesh converges to E 7.135040 in all 8 (equal to
# 1.4e-9), so that is the level-2 value measured here (what nls reached by luck before: 7.139717,
# Int K -0.5843, max|H| 1.02e-1, h 0.03913, a two-face corner residual 0.0029).
# (with the edge-following gauge, -relax_edge_rings 8; with the plain gauge level 1 was E 7.139624,
# Int K -0.5137, max|H| 3.11e-2: the net is a saddle point, so where it stops depends on the path)
# (Int K: the angle deficits of the vertices off the edges, what the gauss term counts; h: the
# saddle height (z_E + z_W - z_N - z_S)/4 of each patch's junctions, + for A, D, - for B, C).
# Junctions: tubule + line + area forces cancel to < 1e-9 where the corner has one face; where it
# has two (E, W corners at level 1; the regularised level-2 mesh has none) the bending force through
# the corner's inner edge is the rest, 0.0275. -stability: unstable, one negative mode (-5.51, -4.73), the scissor mode of the square
# net: every junction moves in the plane, across its tubule (tubules translate rigidly, the
# patches' diagonals rotate against each other, which lowers their area and edge length).
# The taller cell 2 x 2 x 2 (climb 0.5, the default) holds the net at level 1: E 7.876531, Int K
# -1.4628, h 0.05016, -stability: stable, lowest 0.425.
# Checked: converged, chi 4, 4 patches with 16 junctions, the layout's signs of h, |h| and Int K
# within 10% of the measured, Int K < 0, max|H| within 25% of the measured and below a tenth of the
# principal curvature sqrt(|Int K| / area) (near-minimal patches; max|H| does not fall with the
# level, docs/phases.md), E to 1e-5, the
# junction residuals as above (within 1.25x), one negative mode within 25% of the measured, and
# the scissor shape of its junction displacements; for the taller cell: converged, Int K and h within
# 10%, stable with the lowest eigenvalue within 25% of the measured.
# The net is a saddle (its scissor mode, lam below): -relax_saddle_escape 0 keeps the relaxation at
# the stationary net this test measures instead of leaving it along that mode.
set -u
exe=${1:?usage: saddle_burgers.sh ERMORPH}
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
for L in 1 2; do
  timeout 120 "$exe" -phase saddle -saddle_net burgers -cell_size 2,2,1 -patch_size 0.25 -phase_refine $L -kappa 5 -kappa_G 0 -mu 1 \
    -gamma 0.5 -tubule_gamma 0.9 -tao_type ntr -relax_cycles 20 -relax_saddle_escape 0 -relax_quiet -stability -stability_nev 2 -stability_vtu m$L.vtu \
    -summary s$L.json -vtu s$L.vtu >log$L 2>&1 || { echo "FAIL run level $L"; tail -5 log$L; exit 1; }
done
timeout 120 "$exe" -phase saddle -saddle_net burgers -cell_size 2,2,2 -patch_size 0.25 -phase_refine 1 -kappa 5 -kappa_G 0 -mu 1 \
  -gamma 0.5 -tubule_gamma 0.9 -tao_type ntr -relax_cycles 20 -relax_saddle_escape 0 -relax_quiet -stability -stability_nev 2 \
  -summary t.json -vtu t.vtu >logt 2>&1 || { echo "FAIL run cell 2 x 2 x 2"; tail -5 logt; exit 1; }
PYTHONPATH="$here" python3 - <<'PY'
import json
from junction_forces import load, junctions, shape, add, nrm, dot, unit, sub
mu, g, G = 1.0, 0.5, 0.9
meas = {1: dict(E=7.139041, IK=-0.4919, H=3.88e-2, h=0.03597, bend=0.0275, lam=-5.511),
        2: dict(E=7.135040, IK=-0.6202, H=1.55e-2, h=0.03726, bend=None, lam=-4.730)}
sign = {(0.5, 0.5): 1, (1.5, 1.5): 1, (1.5, 0.5): -1, (0.5, 1.5): -1}   # A, D: E, W up; B, C: N, S up
ok = True
for L in (1, 2):
    s = json.load(open(f's{L}.json')); m = load(f's{L}.vtu'); e, st = s['energy'], s['stability']
    IK, Hmax, hs = shape(m); vid = m['vid']
    J = junctions(m, mu, g, G)
    ends = sorted({vid[x] for b in m['bnd'] for x in b} & {vid[x] for t in m['segs'] for x in t})
    nf = [sum(1 for t in m['tris'] if v in [vid[x] for x in t]) for v in ends]
    res = [nrm(add(add(a, b), c)) for a, b, c, _ in J]
    r1 = max([r for r, n in zip(res, nf) if n == 1] or [0]); r2 = [r for r, n in zip(res, nf) if n > 1]
    hsign = all(sign[(round(x, 1), round(y, 1))] * h > 0 for x, y, h in hs)
    # the negative mode at the junctions: in the plane and across the junction's tubule
    mm = load(f'm{L}.vtu'); u = mm['pd']['mode_0']; P = mm['P']; across = 0
    for sg in mm['segs']:
        for i in (0, 1):
            if mm['vid'][sg[i]] in ends:
                x, y = sg[i], sg[1 - i]; ux = u[3*x:3*x+3]
                across = max(across, abs(dot(ux, unit(sub(P[y], P[x]))))/nrm(ux), abs(ux[2])/nrm(ux))
    M = meas[L]
    good = (s['relax']['reason'].startswith('CONVERGED') and s['euler_characteristic'] == 4 and len(hs) == 4 and len(J) == 16 and hsign
            and all(abs(abs(h) - M['h']) < 0.1*M['h'] for *_, h in hs) and IK < 0 and abs(IK - M['IK']) < 0.1*abs(M['IK'])
            and Hmax < 1.25*M['H'] and Hmax < 0.1*(abs(IK)/s['area'])**0.5 and abs(e['total'] - M['E']) < 1e-5*M['E']
            and r1 < 1e-6*G and (all(r < 1e-6*G for r in r2) if M['bend'] is None else (r2 and all(0.8*M['bend'] < r < 1.25*M['bend'] for r in r2)))
            and st['negative_modes'] == 1 and abs(st['eigenvalues'][0] - M['lam']) < 0.25*abs(M['lam']) and across < 0.05)
    ok &= good
    print('ok  ' if good else 'FAIL', f"level {L} ({s['vertices']} vertices, {s['relax']['reason']}): E {e['total']:.6f}, Int K {IK:.4f}, max|H| {Hmax:.2e}, "
          f"h {' '.join(f'{h:+.5f}' for *_, h in hs)}; {len(J)} junctions, residual {r1:.1e} (one-face corners), "
          f"{', '.join(f'{r:.4f}' for r in sorted(set(round(r, 6) for r in r2))) or '-'} (two-face); stability: {st['verdict']}, lowest {st['eigenvalues'][0]:.3f}, "
          f"mode at the junctions: along the tubule or z {across:.1e} of |u|")
s = json.load(open('t.json')); IK, Hmax, hs = shape(load('t.vtu')); st = s['stability']
good = (s['relax']['reason'].startswith('CONVERGED') and s['euler_characteristic'] == 4 and abs(IK + 1.4628) < 0.1*1.4628
        and all(abs(abs(h) - 0.05016) < 0.1*0.05016 for *_, h in hs) and st['stable'] and st['negative_modes'] == 0
        and abs(st['eigenvalues'][0] - 0.425) < 0.25*0.425)
ok &= good
print('ok  ' if good else 'FAIL', f"cell 2 x 2 x 2, level 1 ({s['vertices']} vertices, {s['relax']['reason']}): E {s['energy']['total']:.6f}, Int K {IK:.4f}, "
      f"h {' '.join(f'{h:+.5f}' for *_, h in hs)}; stability: {st['verdict']}, lowest {st['eigenvalues'][0]:.3f}")
raise SystemExit(0 if ok else 1)
PY
