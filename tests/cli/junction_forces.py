# Junction forces of a relaxed patch + tubule mesh from its VTU (used by yjunction_balance.sh and
# saddle_balance.sh). At each junction (an edge vertex where a tubule ends) the forces are the
# tubule tension Gamma t (t along each arm), the line tension gamma (u_1 + u_2) (u along the two
# free edges at the corner) and the surface tension -mu dA/dx of the faces at the vertex.
import math
import xml.etree.ElementTree as ET
sub = lambda a, b: tuple(x - y for x, y in zip(a, b)); add = lambda a, b: tuple(x + y for x, y in zip(a, b))
dot = lambda a, b: sum(x*y for x, y in zip(a, b)); nrm = lambda a: math.sqrt(dot(a, a)); sc = lambda s, a: tuple(s*x for x in a)
unit = lambda a: sc(1/nrm(a), a)

def load(fn):
    """points, vertex ids, point data, triangles, segments, boundary edges (point indices)"""
    piece = ET.parse(fn).getroot().find('.//Piece')
    p = [float(a) for a in piece.find('Points/DataArray').text.split()]
    P = [tuple(p[3*i:3*i+3]) for i in range(len(p)//3)]
    d = {a.get('Name'): a for a in piece.find('Cells').findall('DataArray')}
    conn = [int(x) for x in d['connectivity'].text.split()]; off = [int(x) for x in d['offsets'].text.split()]
    pd = {a.get('Name'): [float(x) for x in a.text.split()] for a in piece.find('PointData').findall('DataArray')}
    vid = [int(x) for x in pd['vertex_id']]      # points are unwrapped copies of vertices
    cells = [conn[s:o] for s, o in zip([0] + off[:-1], off)]
    tris = [c for c in cells if len(c) == 3]; segs = [c for c in cells if len(c) == 2]
    edges = {}
    for t in tris:
        for i in range(3):
            a, b = t[i], t[(i+1) % 3]; edges.setdefault(frozenset((vid[a], vid[b])), []).append((a, b))
    bnd = [v[0] for v in edges.values() if len(v) == 1]
    return dict(P=P, vid=vid, pd=pd, tris=tris, segs=segs, bnd=bnd)

def junctions(m, mu, g, G):
    """[(F_tubule, F_line, F_area, corner angle in degrees)] per junction, by vertex id"""
    P, vid, tris, segs, bnd = m['P'], m['vid'], m['tris'], m['segs'], m['bnd']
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
