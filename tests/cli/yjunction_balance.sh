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
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
for L in 1 2 3; do
  timeout 120 "$exe" -phase yjunction -cell_size 1 -patch_size 0.2 -phase_refine $L -kappa 5 -kappa_G -1 -mu 0.3 -gamma 0.5 \
    -tubule_gamma 0.9 -tao_type nls -relax_cycles 6 -relax_quiet -summary y$L.json -vtu y$L.vtu >log$L 2>&1 || { echo "FAIL run level $L"; tail -5 log$L; exit 1; }
done
python3 - <<'PY'
import json, math
import xml.etree.ElementTree as ET
mu, g, G = 0.3, 0.5, 0.9
sub = lambda a, b: tuple(x - y for x, y in zip(a, b)); add = lambda a, b: tuple(x + y for x, y in zip(a, b))
dot = lambda a, b: sum(x*y for x, y in zip(a, b)); nrm = lambda a: math.sqrt(dot(a, a)); sc = lambda s, a: tuple(s*x for x in a)
unit = lambda a: sc(1/nrm(a), a)
def junctions(fn):
    piece = ET.parse(fn).getroot().find('.//Piece')
    p = [float(a) for a in piece.find('Points/DataArray').text.split()]
    P = [tuple(p[3*i:3*i+3]) for i in range(len(p)//3)]
    d = {a.get('Name'): a for a in piece.find('Cells').findall('DataArray')}
    conn = [int(x) for x in d['connectivity'].text.split()]; off = [int(x) for x in d['offsets'].text.split()]
    pd = {a.get('Name'): a for a in piece.find('PointData').findall('DataArray')}
    vid = [int(x) for x in pd['vertex_id'].text.split()]      # points are unwrapped copies of vertices
    cells = [conn[s:o] for s, o in zip([0] + off[:-1], off)]
    tris = [c for c in cells if len(c) == 3]; segs = [c for c in cells if len(c) == 2]
    edges = {}
    for t in tris:
        for i in range(3):
            a, b = t[i], t[(i+1) % 3]; edges.setdefault(frozenset((vid[a], vid[b])), []).append((a, b))
    bnd = [v[0] for v in edges.values() if len(v) == 1]
    ends = {}
    for s in segs:
        for i in (0, 1): ends.setdefault(vid[s[i]], []).append((s[i], s[1-i]))
    out = []
    for J in sorted({vid[x] for e in bnd for x in e} & set(ends)):
        Ft = Fl = Fa = (0, 0, 0); u = []
        for a, b in bnd:
            if J in (vid[a], vid[b]):
                p, q = (a, b) if vid[a] == J else (b, a); u.append(unit(sub(P[q], P[p]))); Fl = add(Fl, sc(g, u[-1]))
        for p, q in ends[J]: Ft = add(Ft, sc(G, unit(sub(P[q], P[p]))))
        for t in tris:
            ids = [vid[x] for x in t]
            if J not in ids: continue
            i = ids.index(J); xi, xj, xk = P[t[i]], P[t[(i+1) % 3]], P[t[(i+2) % 3]]
            e = sub(xk, xj); dd = sub(xi, xj); perp = sub(dd, sc(dot(dd, e)/dot(e, e), e))
            Fa = add(Fa, sc(-mu*nrm(e)/2, unit(perp)))
        out.append((Ft, Fl, Fa, math.degrees(math.acos(dot(u[0], u[1])))))
    return out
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
