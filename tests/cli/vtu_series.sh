#!/bin/bash
# Watching a run (docs/relax.md, "Watching a run"):
#  1. -vtu_series DIR on 1 and 2 ranks: VTK reads the .pvd and every VTU back; one dataset per
#     cycle with the summary's vertex and face counts, the last one equal to -mesh_out to 1e-12
#     (tests/cli/vtu_series_check.py); and the 2-rank series equals the 1-rank one (the same
#     files, every vertex at the same place to 1e-6, the relaxation's tolerance; a face may be drawn a
#     period over, as its offsets are fixed up to a lattice vector).
#     Out of cycles right after a refinement, the final mesh is one more dataset (cycles + 0.5).
#  2. A folder that cannot be made: exit 1 and one "ermorph: error:" line, on 1 and 2 ranks.
#  3. The progress lines (-relax_progress_interval 0: one per TAO iteration, with the chain's
#     ETA) are the same on 1 and 2 ranks apart from times (numbers to 1e-6, and round-off
#     gradients below TAO's goal); -relax_quiet prints none of them.
set -u
exe=${1:?usage: vtu_series.sh ERMORPH}
case $exe in /*) ;; *) exe=$(pwd)/$exe ;; esac
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fail=0
# VTK's Python modules are Debian's (python3-vtk9, examples/setup.sh): the system interpreter has them
py=
for p in python3 /usr/bin/python3; do
  if "$p" -c "import vtkmodules.vtkIOXML" 2>/dev/null; then py=$p; break; fi
done
[ -n "$py" ] || { echo "FAIL no Python with VTK (python3-vtk9; examples/setup.sh installs it)"; exit 1; }

sp=(-surface schwarzp -surface_refine 1 -kappa 0 -kappa_G 0 -mu 1 -volume_fraction 0.5 -relax_refine 2)
for np in 1 2; do
  timeout 300 mpiexec -n $np "$exe" "${sp[@]}" -relax_quiet -vtu_series new/np$np -summary s$np.json -mesh_out f$np.fe >log$np 2>&1 || { echo "FAIL np $np: exit $?"; tail -5 log$np; fail=1; continue; }
  "$py" "$here/vtu_series_check.py" new/np$np/relax.pvd s$np.json f$np.fe "np $np" || fail=1
done
"$py" - <<'PY' || fail=1
import os
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader
from vtkmodules.util.numpy_support import vtk_to_numpy
a, b = sorted(os.listdir('new/np1')), sorted(os.listdir('new/np2'))
worst = 0
for f in [f for f in a if f.endswith('.vtu')]:
    X = []
    for d in ('new/np1', 'new/np2'):
        r = vtkXMLUnstructuredGridReader(); r.SetFileName(os.path.join(d, f)); r.Update()
        g = r.GetOutput()
        P, O = vtk_to_numpy(g.GetPoints().GetData()), vtk_to_numpy(g.GetPointData().GetArray('offset'))
        L, ids = vtk_to_numpy(g.GetFieldData().GetArray('cell_lengths')), vtk_to_numpy(g.GetPointData().GetArray('vertex_id'))
        # each vertex where its copies put it, re-wrapped (a face may be drawn one period over)
        X.append({int(i): P[k] - L * O[k] for k, i in enumerate(ids)})
    worst = max(worst, max(abs(X[0][v] - X[1][v]).max() for v in X[0]) if X[0].keys() == X[1].keys() else float('inf'))
# TAO stops each cycle at |g| ~ 2e-8 (its goal) along paths that differ at round-off on 2 ranks;
# over the soft tangential-normal modes of a coarse mesh that is ~1e-7 in position (measured 1.2e-7)
ok = a == b and worst < 1e-6
print('ok  ' if ok else 'FAIL', f'2 ranks write the files of 1 ({len(a)}), every vertex where 1 rank puts it to {worst:.2g} (want < 1e-6)')
raise SystemExit(0 if ok else 1)
PY

# out of cycles right after a refinement: the final (refined, unrelaxed) mesh is the extra dataset
timeout 120 "$exe" "${sp[@]}" -relax_cycles 2 -relax_quiet -vtu_series fin -summary fin.json >log 2>&1
"$py" - <<'PY' || fail=1
import json
from vtkmodules.vtkIOXMLParser import vtkXMLDataParser
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader
from vtkmodules.util.numpy_support import vtk_to_numpy
p = vtkXMLDataParser(); p.SetFileName('fin/relax.pvd'); p.Parse()
c = p.GetRootElement().FindNestedElementWithName('Collection')
sets = [(c.GetNestedElement(i).GetAttribute('file'), float(c.GetNestedElement(i).GetAttribute('timestep'))) for i in range(c.GetNumberOfNestedElements())]
s = json.load(open('fin.json'))
r = vtkXMLUnstructuredGridReader(); r.SetFileName('fin/' + sets[-1][0]); r.Update()
nv = len(set(vtk_to_numpy(r.GetOutput().GetPointData().GetArray('vertex_id')).tolist()))
ok = len(sets) == s['relax']['cycles'] + 1 and sets[-1] == (f"final_level_{s['relax']['refine_level']}.vtu", s['relax']['cycles'] + 0.5) and nv == s['vertices']
print('ok  ' if ok else 'FAIL', f'refined after the last cycle: {len(sets)} datasets for {s["relax"]["cycles"]} cycles, the last {sets[-1]} with {nv} vertices (summary {s["vertices"]})')
raise SystemExit(0 if ok else 1)
PY

touch plainfile
for np in 1 2; do
  timeout 60 mpiexec -n $np "$exe" -surface sphere -surface_refine 1 -volume_free -vtu_series plainfile/series >bad 2>&1; rc=$?
  if [ $rc -eq 1 ] && [ "$(grep -c 'ermorph: error: Cannot write the VTU series into plainfile/series' bad)" -eq 1 ] && ! grep -q "PETSC ERROR\|MPI_ABORT" bad; then echo "ok   np $np: an impossible -vtu_series folder exits 1 with one line"
  else echo "FAIL np $np: -vtu_series into a file: exit $rc (want 1)"; cat bad; fail=1; fi
done

cyl=(-surface cylinder -surface_refine 1 -surface_radius 0.5 -kappa 1 -mu 1 -kappa_G 0 -relax_refine 2 -relax_progress_interval 0)
timeout 120 "$exe" "${cyl[@]}" >p1 2>&1 && timeout 120 mpiexec -n 2 "$exe" "${cyl[@]}" >p2 2>&1 || { echo "FAIL progress runs"; tail -3 p1 p2; fail=1; }
timeout 120 "$exe" "${cyl[@]}" -relax_quiet >q 2>&1
"$py" - <<'PY' || fail=1
import re
NUM = re.compile(r'[-+]?\d+\.?\d*(?:e[-+]?\d+)?')
def lines(name):
    out = []
    for l in open(name):
        if not l.startswith('relax '): continue
        l = re.sub(r'; ETA .*$', '; ETA', l.rstrip())               # times: not compared
        l = re.sub(r'(\d+ (h|min) )?[\d.e+-]+ (s|min)\b', 'T', l)
        l = re.sub(r'\(([\d.e+-]+) x goal\)', lambda m: '(below goal)' if float(m.group(1)) < 1 else m.group(0), l)
        out.append(l)
    return out
a, b = lines('p1'), lines('p2')
bad = len(a) != len(b) or not a
for x, y in zip(a, b):
    if NUM.sub('#', x) != NUM.sub('#', y): bad = True; print('  1 rank: ', x, '\n  2 ranks:', y); continue
    for u, v in zip(map(float, NUM.findall(x)), map(float, NUM.findall(y))):
        if abs(u - v) > 1e-6 * max(abs(u), abs(v)) and max(abs(u), abs(v)) > 1e-8:
            bad = True; print('  1 rank: ', x, '\n  2 ranks:', y)
eta = [l for l in open('p1') if 'level 1/2' in l and 'ETA' in l and 'ETA unknown' not in l]
unknown = [l for l in open('p1') if 'level 0/2' in l and 'ETA unknown' in l]
per_iteration = [l for l in a if 'iteration' in l]
ok = not bad and eta and unknown and per_iteration
print('ok  ' if ok else 'FAIL', f'{len(a)} progress lines ({len(per_iteration)} inside TAO solves) alike on 1 and 2 ranks; ETA unknown at level 0, an estimate from level 1 on')
quiet = [l for l in open('q') if l.startswith('relax ')]
print('ok  ' if not quiet else 'FAIL', f'-relax_quiet: {len(quiet)} progress lines')
raise SystemExit(0 if ok and not quiet else 1)
PY
exit $fail
