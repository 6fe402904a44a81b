#!/bin/bash
# A crumpling relaxation must end cleanly, not with "Vertex N has 32 neighbours; the bending Hessian
# supports fewer than 32": on the saddle net at kappa_G = 5 > 0 (free edges crumple, docs/phases.md)
# remeshing would pile neighbours onto one vertex; it makes no vertex with more than 20 neighbours
# (RM_MAX_VALENCE). Checked: a verdict exit status (0, 3, 4 or 5), a summary with a finite
# energy and a TAO reason, at most 20 neighbours per vertex in the final mesh (from the VTU), and
# the kappa_G > 0 parameter warning printed once although the energy is rebuilt after every remesh.
set -u
exe=${1:?usage: remesh_valence_cap.sh ERMORPH}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
"$exe" -phase saddle -cell_size 2,2,1 -patch_size 0.25 -phase_refine 1 -kappa 5 -kappa_G 5 -mu 1 -gamma 0.5 \
  -tubule_gamma 0.9 -tao_type nls -relax_cycles 8 -relax_quiet -summary s.json -vtu s.vtu >log 2>&1
rc=$?
# eight cycles of a crumpling net: a verdict (not_converged 3, unbounded_below 4 or degenerate_mesh 5), never a crash
[ $rc -eq 0 ] || [ $rc -eq 3 ] || [ $rc -eq 4 ] || [ $rc -eq 5 ] || { echo "FAIL exit $rc"; grep -m3 "ERROR" log; exit 1; }
# the kappa_G > 0 warning once, not again after each of the remeshes
nwarn=$(grep -c "warning: -kappa_G" log)
[ "$nwarn" -eq 1 ] || { echo "FAIL the kappa_G warning printed $nwarn times (want 1)"; exit 1; }
python3 - <<'PY'
import json, math, xml.etree.ElementTree as ET
d = json.load(open('s.json')); E = d['energy']['total']; r = d['relax']
piece = ET.parse('s.vtu').getroot().find('.//Piece')
arr = {a.get('Name'): a for a in piece.find('Cells').findall('DataArray')}
conn = [int(x) for x in arr['connectivity'].text.split()]; off = [int(x) for x in arr['offsets'].text.split()]
vid = [int(float(x)) for x in [a for a in piece.find('PointData').findall('DataArray') if a.get('Name') == 'vertex_id'][0].text.split()]
nb = {}
for s, o in zip([0] + off[:-1], off):
    c = [vid[i] for i in conn[s:o]]
    if len(c) != 3: continue
    for i in range(3):
        for j in range(3):
            if i != j: nb.setdefault(c[i], set()).add(c[j])
vmax = max(len(v) for v in nb.values())
ok = E is not None and math.isfinite(E) and r['reason'] != '' and vmax <= 20
print('ok  ' if ok else 'FAIL', f"{r['cycles']} cycles, {r['reason']}, E {E}, {d['vertices']} vertices, most neighbours {vmax} (cap 20)")
raise SystemExit(0 if ok else 1)
PY
