/* 1-to-4 refinement of a mesh (ErmMeshRefine): midpoint or Hermite midpoints. */
#include "remeshimpl.h"

/* ------------------------------------------------------------------ refinement */

/* 1 -> 4 midpoint subdivision of the arrays of r into s. Edge midpoints are shared through a map
   keyed by (vertices, lattice wrap), so an edge across the periodic boundary has one midpoint; new
   vertices are numbered after the old ones in key order, then the segment midpoints. Midpoints are
   wrapped into the cell along periodic directions, and each corner's offset is recomputed from
   the unwrapped midpoint of its own face. A midpoint is fixed iff both ends are. */
const char *const ErmRefineRules[] = {"midpoint", "hermite", "ErmRefineRule", "ERM_REFINE_", NULL};

/* Tangent data for Hermite midpoints (ErmMeshRefine): area-weighted vertex normals, and for
   vertices on a curve (a free edge, or a tubule of degree 2) the curve's tangent, from the unit
   directions to its two curve neighbours; a vertex where the curve turns by more than 60 degrees
   (a patch corner) or meets more than two curve edges (a junction) has none (ncurve != 2). */
typedef struct {
  PetscReal *nrm, *tan, *u1;
  PetscInt  *ncurve;
} HermiteFrames;

static void HermiteAddCurveEdge(HermiteFrames *H, PetscInt a, PetscInt b, const PetscReal pa[3], const PetscReal pb[3])
{
  const PetscInt v[2] = {a, b};
  PetscReal      u[3], l = Dist(pa, pb);
  for (int d = 0; d < 3; d++) u[d] = (pb[d] - pa[d]) / l;
  for (int k = 0; k < 2; k++) {
    const PetscReal sg = k ? -1 : 1; /* the unit vector from v[k] towards the other end */
    if (H->ncurve[v[k]]++ == 0)
      for (int d = 0; d < 3; d++) H->u1[3 * v[k] + d] = sg * u[d];
    else
      for (int d = 0; d < 3; d++) H->tan[3 * v[k] + d] = H->u1[3 * v[k] + d] - sg * u[d];
  }
}

/* The Hermite offset of the midpoint of chord e = pb - pa: (T_a - T_b) / 8, with T the end tangents
   scaled to |e|. A curve end uses its curve tangent, a surface end the projection of e on its
   tangent plane. With a tangent at one end only, the quadratic through both ends with that
   tangent: (T_a - e) / 4 or (e - T_b) / 4; with none, no offset. */
static void HermiteOffset(const HermiteFrames *H, PetscInt a, PetscInt b, PetscBool curve, const PetscReal e[3], PetscReal off[3])
{
  const PetscInt  v[2] = {a, b};
  const PetscReal le   = Norm(e);
  PetscReal       T[2][3];
  PetscBool       has[2];
  for (int k = 0; k < 2; k++) {
    const PetscReal *t = &H->tan[3 * v[k]], *n = &H->nrm[3 * v[k]];
    const PetscReal  lt = Norm(t);
    has[k]              = curve ? (PetscBool)(H->ncurve[v[k]] == 2 && lt > 0) : (PetscBool)(erm_kern_dot(n, n) > 0);
    if (!has[k]) continue;
    if (curve) {
      const PetscReal sg = erm_kern_dot(t, e) < 0 ? -1 : 1;
      for (int d = 0; d < 3; d++) T[k][d] = sg * le * t[d] / lt;
    } else {
      const PetscReal en = erm_kern_dot(e, n);
      for (int d = 0; d < 3; d++) T[k][d] = e[d] - en * n[d];
    }
  }
  for (int d = 0; d < 3; d++) {
    if (has[0] && has[1]) off[d] = (T[0][d] - T[1][d]) / 8;
    else if (has[0]) off[d] = (T[0][d] - e[d]) / 4;
    else if (has[1]) off[d] = (e[d] - T[1][d]) / 4;
    else off[d] = 0;
  }
}

/* In the sorted half-edge keys: whether keys[i] is the first of its edge, and whether it is the
   only one (a free edge) */
static PetscBool KeyFirst(const ErmEdgeKey *keys, PetscInt i) { return (PetscBool)(i == 0 || ErmEdgeKeyCompare(&keys[i - 1], &keys[i])); }
static PetscBool KeyAlone(const ErmEdgeKey *keys, PetscInt nh, PetscInt i) { return (PetscBool)(KeyFirst(keys, i) && (i + 1 == nh || ErmEdgeKeyCompare(&keys[i], &keys[i + 1]))); }

static PetscErrorCode HermiteFramesCreate(const RM *r, const ErmEdgeKey *keys, PetscInt nh, HermiteFrames *H)
{
  const PetscInt nv = r->nv;

  PetscFunctionBeginUser;
  PetscCall(PetscCalloc4(3 * nv + 1, &H->nrm, 3 * nv + 1, &H->tan, 3 * nv + 1, &H->u1, nv + 1, &H->ncurve));
  for (PetscInt f = 0; f < r->nf; f++) {
    PetscReal p[3][3], n[3];
    for (int k = 0; k < 3; k++) RMCorner(r, 3 * f + k, NULL, p[k]);
    TriNormal(p[0], p[1], p[2], n); /* |n| = twice the area: area weights */
    for (int k = 0; k < 3; k++)
      for (int d = 0; d < 3; d++) H->nrm[3 * r->fv[3 * f + k] + d] += n[d];
  }
  for (PetscInt v = 0; v < nv; v++) {
    const PetscReal l = Norm(&H->nrm[3 * v]);
    for (int d = 0; d < 3; d++) H->nrm[3 * v + d] = l > 0 ? H->nrm[3 * v + d] / l : 0;
  }
  /* free edges: the keys of an edge with one half-edge */
  for (PetscInt i = 0; i < nh; i++) {
    const PetscInt h = keys[i].id;
    PetscReal      pa[3], pb[3];
    if (!KeyAlone(keys, nh, i)) continue;
    RMCorner(r, h, NULL, pa);
    RMCorner(r, ErmHalfedgeNext(h), NULL, pb);
    HermiteAddCurveEdge(H, r->fv[h], r->fv[ErmHalfedgeNext(h)], pa, pb);
  }
  for (PetscInt g = 0; g < r->ns; g++) {
    PetscReal pa[3], pb[3];
    for (int d = 0; d < 3; d++) {
      pa[d] = r->x[3 * r->sv[2 * g] + d] + r->L[d] * r->so[6 * g + d];
      pb[d] = r->x[3 * r->sv[2 * g + 1] + d] + r->L[d] * r->so[6 * g + 3 + d];
    }
    HermiteAddCurveEdge(H, r->sv[2 * g], r->sv[2 * g + 1], pa, pb);
  }
  for (PetscInt v = 0; v < nv; v++) { /* corners: the two directions are far from opposite */
    const PetscReal *t = &H->tan[3 * v], *u = &H->u1[3 * v];
    if (H->ncurve[v] == 2 && erm_kern_dot(t, u) < 1 + PetscCosReal(PETSC_PI / 3)) H->ncurve[v] = 0; /* t.u1 = 1 + cos(turn) */
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode HermiteFramesDestroy(HermiteFrames *H)
{
  PetscFunctionBeginUser;
  PetscCall(PetscFree4(H->nrm, H->tan, H->u1, H->ncurve));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode RMRefine(const RM *r, ErmRefineRule rule, RM *s)
{
  const PetscInt   nv = r->nv, nf = r->nf, nh = 3 * nf;
  const PetscReal *x = r->x, *L = r->L;
  const PetscInt  *fv = r->fv;
  const ErmOffset *fo = r->fo;
  const PetscBool *per = r->per;
  ErmEdgeKey       *keys;
  PetscInt        *mid, ne = 0, nvn;
  HermiteFrames    H = {0};

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(s, sizeof(*s)));
  for (int d = 0; d < 3; d++) {
    s->L[d]   = L[d];
    s->per[d] = per[d];
  }
  s->tagged = r->tagged;
  s->wires  = r->wires;
  PetscCall(PetscMalloc1(nh + 1, &keys));
  PetscCall(PetscMalloc1(nh + 1, &mid));
  for (PetscInt h = 0; h < nh; h++) {
    int w[3];
    ErmHalfedgeWrap(fo, h, w);
    ErmEdgeKeyMake(fv[h], fv[ErmHalfedgeNext(h)], w, h, &keys[h]);
  }
  PetscCall(ErmEdgeKeySort(keys, nh, nv));
  for (PetscInt i = 0; i < nh; i++) {
    if (i > 0 && ErmEdgeKeyCompare(&keys[i - 1], &keys[i])) ne++;
    mid[keys[i].id] = nv + ne;
  }
  if (nh) ne++;
  nvn = nv + ne;
  PetscCall(RMEnsure(s, nvn + r->ns, 4 * nf, 2 * r->ns));
  s->nv = nvn + r->ns;
  s->nf = 4 * nf;
  s->ns = 2 * r->ns;
  if (nv) {
    PetscCall(PetscArraycpy(s->x, x, 3 * nv));
    PetscCall(PetscArraycpy(s->fixed, r->fixed, nv));
    if (s->tagged) PetscCall(PetscArraycpy(s->tag, r->tag, nv));
  }
  if (rule == ERM_REFINE_HERMITE) PetscCall(HermiteFramesCreate(r, keys, nh, &H));
  /* midpoint positions, from the first half-edge of each edge, wrapped into the cell */
  for (PetscInt i = 0; i < nh; i++) {
    const PetscInt h = keys[i].id, hn = ErmHalfedgeNext(h), e = mid[h];
    PetscReal      pa[3], pb[3], off[3] = {0, 0, 0};
    if (!KeyFirst(keys, i)) continue;
    RMCorner(r, h, NULL, pa);
    RMCorner(r, hn, NULL, pb);
    if (rule == ERM_REFINE_HERMITE) {
      const PetscBool free_edge = KeyAlone(keys, nh, i);
      PetscReal       ed[3];
      for (int d = 0; d < 3; d++) ed[d] = pb[d] - pa[d];
      HermiteOffset(&H, fv[h], fv[hn], free_edge, ed, off);
    }
    if (s->tagged) {
      /* a free edge along a wire: the new vertex on the wire, at the parameter midpoint */
      PetscBool onwire;
      PetscReal xw[3];
      PetscCall(ErmVertexTagMidpoint(r->wires, &r->tag[fv[h]], &r->tag[fv[hn]], KeyAlone(keys, nh, i), pb, &s->tag[e], xw, &onwire));
      for (int d = 0; onwire && d < 3; d++) off[d] = xw[d] - 0.5 * (pa[d] + pb[d]);
    }
    for (int d = 0; d < 3; d++) {
      PetscReal pm = 0.5 * (pa[d] + pb[d]) + off[d];
      if (per[d]) pm -= L[d] * PetscFloorReal(pm / L[d]);
      s->x[3 * e + d] = pm;
    }
    s->fixed[e] = (uint8_t)(r->fixed[fv[h]] && r->fixed[fv[hn]] && !RMLeavesWires(s, r->tag, fv[h], fv[hn], e));
  }
  for (PetscInt f = 0; f < nf; f++) {
    PetscInt  cv[6];
    PetscReal p[6][3];
    int       co[6][3];
    /* slots 0..2: the corners; 3..5: midpoints of edges 0-1, 1-2, 2-0 */
    static const int sub[4][3] = {
      {0, 3, 5},
      {3, 1, 4},
      {5, 4, 2},
      {3, 4, 5}
    };
    for (int k = 0; k < 3; k++) {
      cv[k] = fv[3 * f + k];
      for (int d = 0; d < 3; d++) {
        co[k][d] = fo[9 * f + 3 * k + d];
        p[k][d]  = x[3 * cv[k] + d] + L[d] * co[k][d];
      }
    }
    for (int k = 0; k < 3; k++) {
      const int sl = 3 + k;
      cv[sl]       = mid[3 * f + k];
      for (int d = 0; d < 3; d++) {
        p[sl][d]  = 0.5 * (p[k][d] + p[(k + 1) % 3][d]);
        co[sl][d] = per[d] ? (int)ErmRound((p[sl][d] - s->x[3 * cv[sl] + d]) / L[d]) : 0;
        PetscCheck(OffsetFits(co[sl][d]), PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE, "Refine: a lattice offset of face %" PetscInt_FMT " does not fit in a byte", f + 1);
      }
    }
    for (int t = 0; t < 4; t++)
      for (int k = 0; k < 3; k++) {
        const int sl                = sub[t][k];
        s->fv[3 * (4 * f + t) + k] = cv[sl];
        for (int d = 0; d < 3; d++) s->fo[9 * (4 * f + t) + 3 * k + d] = (ErmOffset)co[sl][d];
      }
  }
  /* tubule segments: a -> m -> b */
  for (PetscInt g = 0; g < r->ns; g++) {
    const PetscInt a = r->sv[2 * g], b = r->sv[2 * g + 1], m = nvn + g;
    PetscReal      pm[3];
    PetscReal      pa[3], pb[3], ed[3], off[3] = {0, 0, 0};
    for (int d = 0; d < 3; d++) {
      pa[d] = x[3 * a + d] + L[d] * r->so[6 * g + d];
      pb[d] = x[3 * b + d] + L[d] * r->so[6 * g + 3 + d];
      ed[d] = pb[d] - pa[d];
    }
    if (rule == ERM_REFINE_HERMITE) HermiteOffset(&H, a, b, PETSC_TRUE, ed, off);
    for (int d = 0; d < 3; d++) {
      pm[d]           = 0.5 * (pa[d] + pb[d]) + off[d];
      s->x[3 * m + d] = per[d] ? pm[d] - L[d] * PetscFloorReal(pm[d] / L[d]) : pm[d];
    }
    s->fixed[m]             = (uint8_t)(r->fixed[a] && r->fixed[b]);
    if (s->tagged) {
      s->tag[m]      = r->tag[a];
      s->tag[m].wire = -1;
    }
    s->sv[2 * (2 * g)]      = a;
    s->sv[2 * (2 * g) + 1]  = m;
    s->sv[2 * (2 * g + 1)]  = m;
    s->sv[2 * (2 * g + 1) + 1] = b;
    for (int d = 0; d < 3; d++) {
      const int om = per[d] ? (int)ErmRound((pm[d] - s->x[3 * m + d]) / L[d]) : 0;
      s->so[6 * (2 * g) + d]         = r->so[6 * g + d];
      s->so[6 * (2 * g) + 3 + d]     = (ErmOffset)om;
      s->so[6 * (2 * g + 1) + d]     = (ErmOffset)om;
      s->so[6 * (2 * g + 1) + 3 + d] = r->so[6 * g + 3 + d];
    }
  }
  if (rule == ERM_REFINE_HERMITE) PetscCall(HermiteFramesDestroy(&H));
  PetscCall(PetscFree(keys));
  PetscCall(PetscFree(mid));
  PetscFunctionReturn(PETSC_SUCCESS);
}

typedef struct {
  const RM     *r;
  ErmRefineRule rule;
  RM           *s;
} RMRefineCtx;

/* on rank 0, which holds the mesh: its errors are raised on every rank */
static PetscErrorCode RMRefineRun(void *ctx)
{
  RMRefineCtx *c = (RMRefineCtx *)ctx;

  PetscFunctionBeginUser;
  PetscCall(RMRefine(c->r, c->rule, c->s));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmMeshRefineSerial(ErmMesh m, ErmRefineRule rule, ErmMesh *refined)
{
  RM r, s;

  PetscFunctionBeginUser;
  PetscCall(RMCheckLayout(m));
  PetscCall(RMFromMesh(m, &r));
  PetscCall(PetscMemzero(&s, sizeof(s)));
  {
    RMRefineCtx    c    = {&r, rule, &s};
    PetscErrorCode ierr = ErmMeshRunLocal(m, RMRefineRun, &c);
    if (ierr) {
      PetscCall(RMDestroy(&r));
      PetscCall(RMDestroy(&s));
    }
    PetscCall(ierr);
  }
  PetscCall(RMToMesh(&s, m, refined));
  PetscCall(RMDestroy(&r));
  PetscCall(RMDestroy(&s));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A distributed mesh is gathered to rank 0, changed there, and distributed again
   (docs/remesh.md: the share of the run this costs is measured in docs/benchmarks.md). */
PetscErrorCode ErmMeshRefine(ErmMesh m, ErmRefineRule rule, ErmMesh *refined)
{
  PetscFunctionBeginUser;
  if (m->distributed) {
    ErmMesh whole;
    PetscCall(ErmMeshGather(m, &whole));
    PetscCall(ErmMeshRefineSerial(whole, rule, refined));
    PetscCall(ErmMeshDestroy(&whole));
    PetscCall(ErmMeshDistribute(refined));
  } else PetscCall(ErmMeshRefineSerial(m, rule, refined));
  PetscFunctionReturn(PETSC_SUCCESS);
}
