# Junction forces of a relaxed patch + tubule mesh from its VTU (used by yjunction_balance.sh,
# saddle_balance.sh and saddle_burgers.sh), and the shape of the patches. At each junction (an edge vertex where a tubule ends) the forces are the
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
    L = [float(x) for x in ET.parse(fn).getroot().find(".//DataArray[@Name='cell_lengths']").text.split()]
    return dict(P=P, vid=vid, pd=pd, tris=tris, segs=segs, bnd=bnd, L=L)

def angle(a, b, c):
    """angle at a of the triangle a b c"""
    u, v = sub(b, a), sub(c, a); return math.acos(max(-1.0, min(1.0, dot(u, v)/(nrm(u)*nrm(v)))))

def shape(m):
    """Int K (the angle deficits of the vertices off the edges, as the gauss term counts it), max |H|
    over those vertices, and per patch (connected sheet) the saddle height h = (z_E + z_W - z_N - z_S)/4
    of its junctions (E, W: the two farthest from the patch centre along x; h > 0: E, W up), as
    (centre x, centre y, h)"""
    P, vid, tris, H, L = m['P'], m['vid'], m['tris'], m['pd']['mean_curvature'], m['L']
    bv = {vid[x] for e in m['bnd'] for x in e}
    asum, par = {}, {}
    def root(a):
        while par.setdefault(a, a) != a: a = par[a]
        return a
    for t in tris:
        for i in range(3):
            asum[vid[t[i]]] = asum.get(vid[t[i]], 0) + angle(P[t[i]], P[t[(i+1) % 3]], P[t[(i+2) % 3]])
            par[root(vid[t[i]])] = root(vid[t[0]])
    inner = [v for v in asum if v not in bv]
    IK = sum(2*math.pi - asum[v] for v in inner)
    Hmax = max(abs(H[x]) for t in tris for x in t if vid[x] not in bv)
    ends = {vid[x] for s in m['segs'] for x in s}
    pos, patches = {vid[x]: P[x] for t in tris for x in t}, {}
    for v in pos: patches.setdefault(root(v), []).append(v)
    hs = []
    for vs in patches.values():
        ref = pos[vs[0]]   # corners as minimum images about one vertex of the patch
        c = [tuple(d - Ld*round(d/Ld) for d, Ld in zip(sub(pos[v], ref), L)) for v in vs if v in ends]
        ctr = sc(1/len(c), (sum(p[0] for p in c), sum(p[1] for p in c), sum(p[2] for p in c)))
        c = [sub(p, ctr) for p in c]
        h = (sum(p[2] for p in c if abs(p[0]) > abs(p[1])) - sum(p[2] for p in c if abs(p[0]) <= abs(p[1])))/4
        hs.append(((ref[0] + ctr[0]) % L[0], (ref[1] + ctr[1]) % L[1], h))
    return IK, Hmax, hs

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
