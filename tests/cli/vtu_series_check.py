#!/usr/bin/env python3
"""Reads a -vtu_series folder back with VTK (python3-vtk9) and checks it against the run's summary
and its -mesh_out .fe file (tests/cli/vtu_series.sh):
  - the collection (.pvd, read with VTK's XML parser) lists one dataset per cycle, at timestep =
    the cycle's number, with the cycle's level in the file name and cycle and level as field data;
  - each VTU (vtkXMLUnstructuredGridReader) has the cycle's vertex count (distinct vertex_id: a
    periodic face corner is its own point, x + L o) and face count (cells);
  - the last dataset's vertices (points re-wrapped by their offsets) are the .fe file's to 1e-12.
usage: vtu_series_check.py DIR/relax.pvd SUMMARY.json MESH.fe LABEL"""
import json, os, re, sys
from vtkmodules.vtkIOXMLParser import vtkXMLDataParser
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader
from vtkmodules.util.numpy_support import vtk_to_numpy

pvd, summary, fe, label = sys.argv[1:5]
fail = 0
def check(ok, what):
    global fail
    print(('ok  ' if ok else 'FAIL'), label + ':', what)
    fail |= not ok

parser = vtkXMLDataParser()
parser.SetFileName(pvd)
check(parser.Parse() == 1, f'VTK parses {os.path.basename(pvd)}')
root = parser.GetRootElement()
if root is None: sys.exit(1)
coll = root.FindNestedElementWithName('Collection')
sets = [coll.GetNestedElement(i) for i in range(coll.GetNumberOfNestedElements())]
hist = json.load(open(summary))['relax']['history']
cycles = json.load(open(summary))['relax']['cycles']
check(len(sets) == len(hist) == cycles, f'{len(sets)} datasets, {len(hist)} cycles in the history, relax.cycles {cycles}')

last = None
for ds, h in zip(sets, hist):
    f = ds.GetAttribute('file')
    t = float(ds.GetAttribute('timestep'))
    m = re.match(r'cycle_(\d+)_level_(\d+)\.vtu$', f)
    r = vtkXMLUnstructuredGridReader()
    r.SetFileName(os.path.join(os.path.dirname(pvd), f))
    r.Update()
    g = r.GetOutput()
    ids = vtk_to_numpy(g.GetPointData().GetArray('vertex_id'))
    nv, nc = len(set(ids.tolist())), g.GetNumberOfCells()
    fd = [int(vtk_to_numpy(g.GetFieldData().GetArray(k))[0]) for k in ('cycle', 'level')]
    ok = (m and int(m.group(1)) == h['cycle'] and int(m.group(2)) == h['level'] and t == h['cycle'] and fd == [h['cycle'], h['level']]
          and nv == h['vertices'] and nc == h['faces'] and g.GetNumberOfPoints() >= nv)
    check(ok, f'{f} at timestep {t:g}, field data cycle {fd[0]} level {fd[1]}: {nv} vertices ({g.GetNumberOfPoints()} points), {nc} cells; '
              f'cycle {h["cycle"]} level {h["level"]}: {h["vertices"]} vertices, {h["faces"]} faces')
    last = g

# the final mesh: the .fe file's vertices ("vertices" section: id x y z) against the last dataset
x, in_v = {}, False
for line in open(fe):
    w = line.split()
    if not w: continue
    if w[0] == 'vertices': in_v = True; continue
    if in_v and w[0] in ('edges', 'faces', 'bodies'): break
    if in_v and w[0].isdigit(): x[int(w[0]) - 1] = [float(v) for v in w[1:4]]
L = vtk_to_numpy(last.GetFieldData().GetArray('cell_lengths'))
P = vtk_to_numpy(last.GetPoints().GetData())
O = vtk_to_numpy(last.GetPointData().GetArray('offset'))
ids = vtk_to_numpy(last.GetPointData().GetArray('vertex_id'))
err = max(abs(P[p][d] - L[d] * O[p][d] - x[int(ids[p])][d]) for p in range(len(P)) for d in range(3))
check(len(x) == len(set(ids.tolist())) and err <= 1e-12, f'last dataset against {os.path.basename(fe)} ({len(x)} vertices): largest difference {err:.2g} (want <= 1e-12)')
sys.exit(fail)
