/* Remeshing between relaxation cycles: 1-to-4 refinement, and local moves (Delaunay edge flips,
   long-edge splits, short-edge collapses and tiny-face weeding, tangential smoothing) that never
   change the topology. See docs/remesh.md.

   All moves act on plain arrays (coordinates, fixed flags, faces + per-corner lattice offsets,
   segments + per-end offsets) in a working copy; the result is built again through ErmMeshCreate /
   SetCell / SetVertices / SetFaces / SetSegments / SetUp, so the mesh validator checks every
   remeshed mesh. Moves are applied in batches of non-interfering moves; after each batch the
   working copy's adjacency is rebuilt and its invariants (manifoldness, Euler characteristic,
   boundary loops, tubule components and cycles) compared with the input's. A batch that changes
   them is undone and replayed one move at a time, and the moves that change them are refused.

   Parallel: the moves run on the whole mesh on rank 0 (the other ranks take part in the collective
   rebuild with zero sizes). ErmMeshRefine and ErmMeshRemesh gather a distributed mesh there in its
   original numbering, act, and distribute the result again, so a parallel run takes exactly the
   moves a serial run takes. */
#include <ermorph/private/meshimpl.h>

/* PETSc 3.18 has no PetscRoundReal */
static inline PetscReal ErmRound(PetscReal a) { return PetscFloorReal(a + 0.5); }

static void      Cross(const PetscReal a[3], const PetscReal b[3], PetscReal c[3])
{
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}
static PetscReal Dot(const PetscReal a[3], const PetscReal b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static PetscReal Norm(const PetscReal a[3]) { return PetscSqrtReal(Dot(a, a)); }
static PetscReal Dist(const PetscReal a[3], const PetscReal b[3])
{
  PetscReal d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
  return Norm(d);
}
/* angle at p between q - p and r - p */
static PetscReal Angle(const PetscReal p[3], const PetscReal q[3], const PetscReal r[3])
{
  PetscReal u[3], w[3], c[3];
  for (int d = 0; d < 3; d++) {
    u[d] = q[d] - p[d];
    w[d] = r[d] - p[d];
  }
  Cross(u, w, c);
  return PetscAtan2Real(Norm(c), Dot(u, w));
}
/* (q - p) x (r - p) */
static void TriNormal(const PetscReal p[3], const PetscReal q[3], const PetscReal r[3], PetscReal n[3])
{
  PetscReal u[3], w[3];
  for (int d = 0; d < 3; d++) {
    u[d] = q[d] - p[d];
    w[d] = r[d] - p[d];
  }
  Cross(u, w, n);
}
static PetscBool TriDegenerate(const PetscReal p[3], const PetscReal q[3], const PetscReal r[3])
{
  PetscReal n[3], s = 0;
  TriNormal(p, q, r, n);
  for (int d = 0; d < 3; d++) s += PetscSqr(q[d] - p[d]) + PetscSqr(r[d] - p[d]) + PetscSqr(r[d] - q[d]);
  return (PetscBool) !(Norm(n) > 1e-12 * s); /* the validator's test */
}

static inline PetscInt HNext(PetscInt h) { return h - h % 3 + (h % 3 + 1) % 3; }
static inline PetscInt HPrev(PetscInt h) { return h - h % 3 + (h % 3 + 2) % 3; }

/* ------------------------------------------------------------------ working copy */

typedef struct {
  PetscInt chi, nloops, ntubes, tube_cycles;
} Invariants;

typedef struct {
  PetscInt a, b;
  int      w[3];
  int      dir;
  PetscInt id;
} EKey;

typedef struct {
  PetscReal  L[3];
  PetscBool  per[3];
  PetscInt   nv, nf, ns, cv, cf, cs; /* sizes and capacities */
  PetscReal *x;                      /* 3 nv */
  uint8_t   *fixed, *dead;           /* nv */
  PetscInt  *fv;                     /* 3 nf; fv[3f] < 0: deleted face */
  ErmOffset *fo;                     /* 9 nf */
  PetscInt  *sv;                     /* 2 ns; sv[2s] < 0: deleted segment */
  ErmOffset *so;                     /* 6 ns */
  /* derived by RMBuild */
  PetscInt  *twin, *vhe, *hloop;     /* 3 nf, nv, 3 nf (boundary loop of a free half-edge) */
  PetscInt  *looplen;                /* nloops */
  uint8_t   *flags;                  /* nv, ErmVertexFlag */
  PetscInt  *sdeg, *troot, *tsegs;   /* nv: segment degree, tubule component root, segments per root */
  EKey      *ekeys;                  /* sorted half-edge keys, for edge look-up */
  PetscInt   nkeys, ne, nbe;
  Invariants inv;
} RM;

static PetscErrorCode RMEnsure(RM *r, PetscInt nv, PetscInt nf, PetscInt ns)
{
  PetscFunctionBeginUser;
  if (nv > r->cv) {
    PetscInt   c = PetscMax(nv, 2 * r->cv + 16);
    PetscReal *x;
    uint8_t   *fx, *dd;
    PetscCall(PetscMalloc1(3 * c, &x));
    PetscCall(PetscCalloc1(c, &fx));
    PetscCall(PetscCalloc1(c, &dd));
    if (r->nv) {
      PetscCall(PetscArraycpy(x, r->x, 3 * r->nv));
      PetscCall(PetscArraycpy(fx, r->fixed, r->nv));
      PetscCall(PetscArraycpy(dd, r->dead, r->nv));
    }
    PetscCall(PetscFree(r->x));
    PetscCall(PetscFree(r->fixed));
    PetscCall(PetscFree(r->dead));
    r->x     = x;
    r->fixed = fx;
    r->dead  = dd;
    r->cv    = c;
  }
  if (nf > r->cf) {
    PetscInt   c = PetscMax(nf, 2 * r->cf + 16);
    PetscInt  *fv;
    ErmOffset *fo;
    PetscCall(PetscMalloc1(3 * c, &fv));
    PetscCall(PetscCalloc1(9 * c, &fo));
    if (r->nf) {
      PetscCall(PetscArraycpy(fv, r->fv, 3 * r->nf));
      PetscCall(PetscArraycpy(fo, r->fo, 9 * r->nf));
    }
    PetscCall(PetscFree(r->fv));
    PetscCall(PetscFree(r->fo));
    r->fv = fv;
    r->fo = fo;
    r->cf = c;
  }
  if (ns > r->cs) {
    PetscInt   c = PetscMax(ns, 2 * r->cs + 16);
    PetscInt  *sv;
    ErmOffset *so;
    PetscCall(PetscMalloc1(2 * c, &sv));
    PetscCall(PetscCalloc1(6 * c, &so));
    if (r->ns) {
      PetscCall(PetscArraycpy(sv, r->sv, 2 * r->ns));
      PetscCall(PetscArraycpy(so, r->so, 6 * r->ns));
    }
    PetscCall(PetscFree(r->sv));
    PetscCall(PetscFree(r->so));
    r->sv = sv;
    r->so = so;
    r->cs = c;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode RMFreeDerived(RM *r)
{
  PetscFunctionBeginUser;
  PetscCall(PetscFree(r->twin));
  PetscCall(PetscFree(r->vhe));
  PetscCall(PetscFree(r->hloop));
  PetscCall(PetscFree(r->looplen));
  PetscCall(PetscFree(r->flags));
  PetscCall(PetscFree(r->sdeg));
  PetscCall(PetscFree(r->troot));
  PetscCall(PetscFree(r->tsegs));
  PetscCall(PetscFree(r->ekeys));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode RMDestroy(RM *r)
{
  PetscFunctionBeginUser;
  PetscCall(RMFreeDerived(r));
  PetscCall(PetscFree(r->x));
  PetscCall(PetscFree(r->fixed));
  PetscCall(PetscFree(r->dead));
  PetscCall(PetscFree(r->fv));
  PetscCall(PetscFree(r->fo));
  PetscCall(PetscFree(r->sv));
  PetscCall(PetscFree(r->so));
  PetscCall(PetscMemzero(r, sizeof(*r)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Copy the primary data (not the derived arrays) of src into dst. */
static PetscErrorCode RMCopyData(const RM *src, RM *dst)
{
  PetscFunctionBeginUser;
  for (int d = 0; d < 3; d++) {
    dst->L[d]   = src->L[d];
    dst->per[d] = src->per[d];
  }
  dst->nv = dst->nf = dst->ns = 0;
  PetscCall(RMEnsure(dst, src->nv, src->nf, src->ns));
  dst->nv = src->nv;
  dst->nf = src->nf;
  dst->ns = src->ns;
  if (src->nv) {
    PetscCall(PetscArraycpy(dst->x, src->x, 3 * src->nv));
    PetscCall(PetscArraycpy(dst->fixed, src->fixed, src->nv));
    PetscCall(PetscArraycpy(dst->dead, src->dead, src->nv));
  }
  if (src->nf) {
    PetscCall(PetscArraycpy(dst->fv, src->fv, 3 * src->nf));
    PetscCall(PetscArraycpy(dst->fo, src->fo, 9 * src->nf));
  }
  if (src->ns) {
    PetscCall(PetscArraycpy(dst->sv, src->sv, 2 * src->ns));
    PetscCall(PetscArraycpy(dst->so, src->so, 6 * src->ns));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The whole mesh must be on rank 0 (the current layout); returns the local portion. */
static PetscErrorCode RMCheckLayout(ErmMesh m)
{
  PetscMPIInt rank;
  PetscInt    bad, gbad;

  PetscFunctionBeginUser;
  PetscCheck(m->setup, m->comm, PETSC_ERR_ARG_WRONGSTATE, "Call ErmMeshSetUp before remeshing or refining a mesh");
  PetscCallMPI(MPI_Comm_rank(m->comm, &rank));
  bad = (rank != 0 && (m->nv || m->nf || m->ns)) || m->nv != m->nv_owned;
  PetscCall(MPIU_Allreduce(&bad, &gbad, 1, MPIU_INT, MPI_MAX, m->comm));
  PetscCheck(!gbad, m->comm, PETSC_ERR_SUP, "Remeshing needs the whole mesh on rank 0 (the current layout); a distributed mesh is not supported yet");
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode RMFromMesh(ErmMesh m, RM *r)
{
  const PetscReal *x;

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(r, sizeof(*r)));
  for (int d = 0; d < 3; d++) {
    r->L[d]   = m->L[d];
    r->per[d] = m->periodic[d];
  }
  PetscCall(RMEnsure(r, m->nv, m->nf, m->ns));
  r->nv = m->nv;
  r->nf = m->nf;
  r->ns = m->ns;
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  if (m->nv) PetscCall(PetscArraycpy(r->x, x, 3 * m->nv));
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  for (PetscInt v = 0; v < m->nv; v++) r->fixed[v] = (m->vflags[v] & ERM_VERTEX_FIXED) ? 1 : 0;
  if (m->nf) {
    PetscCall(PetscArraycpy(r->fv, m->fv, 3 * m->nf));
    PetscCall(PetscArraycpy(r->fo, m->foff, 9 * m->nf));
  }
  if (m->ns) {
    PetscCall(PetscArraycpy(r->sv, m->sv, 2 * m->ns));
    PetscCall(PetscArraycpy(r->so, m->soff, 6 * m->ns));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Drop deleted faces, segments and vertices, renumbering vertices. */
static PetscErrorCode RMCompact(RM *r)
{
  PetscInt *map, nv = 0, nf = 0, ns = 0;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(r->nv + 1, &map));
  for (PetscInt v = 0; v < r->nv; v++) {
    map[v] = -1;
    if (r->dead[v]) continue;
    map[v] = nv;
    for (int d = 0; d < 3; d++) r->x[3 * nv + d] = r->x[3 * v + d];
    r->fixed[nv] = r->fixed[v];
    r->dead[nv]  = 0;
    nv++;
  }
  for (PetscInt f = 0; f < r->nf; f++) {
    if (r->fv[3 * f] < 0) continue;
    for (int k = 0; k < 3; k++) r->fv[3 * nf + k] = map[r->fv[3 * f + k]];
    for (int k = 0; k < 9; k++) r->fo[9 * nf + k] = r->fo[9 * f + k];
    nf++;
  }
  for (PetscInt s = 0; s < r->ns; s++) {
    if (r->sv[2 * s] < 0) continue;
    for (int k = 0; k < 2; k++) r->sv[2 * ns + k] = map[r->sv[2 * s + k]];
    for (int k = 0; k < 6; k++) r->so[6 * ns + k] = r->so[6 * s + k];
    ns++;
  }
  r->nv = nv;
  r->nf = nf;
  r->ns = ns;
  PetscCall(PetscFree(map));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static void EKeyMake(PetscInt a, PetscInt b, const int w[3], PetscInt id, EKey *k)
{
  int sgn = 0, flip;
  for (int d = 0; d < 3 && !sgn; d++)
    if (w[d]) sgn = w[d] > 0 ? 1 : -1;
  flip   = a > b || (a == b && sgn < 0);
  k->a   = flip ? b : a;
  k->b   = flip ? a : b;
  k->dir = flip ? -1 : 1;
  k->id  = id;
  for (int d = 0; d < 3; d++) k->w[d] = flip ? -w[d] : w[d];
}

static int EKeyCompare(const void *pa, const void *pb)
{
  const EKey *x = (const EKey *)pa, *y = (const EKey *)pb;
  if (x->a != y->a) return x->a < y->a ? -1 : 1;
  if (x->b != y->b) return x->b < y->b ? -1 : 1;
  for (int d = 0; d < 3; d++)
    if (x->w[d] != y->w[d]) return x->w[d] < y->w[d] ? -1 : 1;
  return 0;
}

static int EKeyCompareId(const void *pa, const void *pb)
{
  int c = EKeyCompare(pa, pb);
  if (c) return c;
  return ((const EKey *)pa)->id < ((const EKey *)pb)->id ? -1 : (((const EKey *)pa)->id > ((const EKey *)pb)->id);
}

/* Does the sheet edge a-b with lattice wrap w (from a to b) exist? */
static PetscBool RMEdgeExists(const RM *r, PetscInt a, PetscInt b, const int w[3])
{
  EKey k;
  EKeyMake(a, b, w, 0, &k);
  return bsearch(&k, r->ekeys, r->nkeys, sizeof(EKey), EKeyCompare) ? PETSC_TRUE : PETSC_FALSE;
}

static void RMHalfedgeWrap(const RM *r, PetscInt h, int w[3])
{
  for (int d = 0; d < 3; d++) w[d] = r->fo[3 * HNext(h) + d] - r->fo[3 * h + d];
}

/* Corner k of face f unwrapped, shifted by the lattice vector s (in cells). */
static void RMCorner(const RM *r, PetscInt h, const int s[3], PetscReal p[3])
{
  const PetscInt v = r->fv[h];
  for (int d = 0; d < 3; d++) p[d] = r->x[3 * v + d] + r->L[d] * (r->fo[3 * h + d] + (s ? s[d] : 0));
}

static PetscInt UFind(PetscInt *p, PetscInt v)
{
  while (p[v] != v) {
    p[v] = p[p[v]];
    v    = p[v];
  }
  return v;
}

typedef struct {
  PetscInt v[3];
  int      o[9];
} FKey;
static int FKeyCompare(const void *pa, const void *pb)
{
  const FKey *x = (const FKey *)pa, *y = (const FKey *)pb;
  for (int k = 0; k < 3; k++)
    if (x->v[k] != y->v[k]) return x->v[k] < y->v[k] ? -1 : 1;
  for (int k = 0; k < 9; k++)
    if (x->o[k] != y->o[k]) return x->o[k] < y->o[k] ? -1 : 1;
  return 0;
}

/* Derive twins, fans, flags, loops, tubule components and the invariants; *ok is false (with a
   reason) when the working copy is not a mesh the validator would accept. */
static PetscErrorCode RMBuild(RM *r, PetscBool *ok, const char **why)
{
  const PetscInt nh = 3 * r->nf;
  PetscInt      *ncorner, nsheet = 0, nfl = 0, nsl = 0, ntv = 0;
  EKey          *k;

  PetscFunctionBeginUser;
  *ok  = PETSC_FALSE;
  *why = "";
  PetscCall(RMFreeDerived(r));
  PetscCall(PetscMalloc1(nh + 1, &r->twin));
  PetscCall(PetscMalloc1(nh + 1, &r->hloop));
  PetscCall(PetscMalloc1(r->nv + 1, &r->vhe));
  PetscCall(PetscCalloc1(r->nv + 1, &r->flags));
  PetscCall(PetscCalloc1(r->nv + 1, &r->sdeg));
  PetscCall(PetscMalloc1(r->nv + 1, &r->troot));
  PetscCall(PetscCalloc1(r->nv + 1, &r->tsegs));
  PetscCall(PetscMalloc1(nh + 1, &r->ekeys));
  PetscCall(PetscCalloc1(r->nv + 1, &ncorner));
  k = r->ekeys;
  /* degenerate faces */
  for (PetscInt f = 0; f < r->nf; f++) {
    PetscReal p[3][3];
    if (r->fv[3 * f] < 0) continue;
    nfl++;
    for (int c = 0; c < 3; c++) RMCorner(r, 3 * f + c, NULL, p[c]);
    if (TriDegenerate(p[0], p[1], p[2])) {
      *why = "a degenerate face";
      goto done;
    }
  }
  /* twins */
  r->nkeys = 0;
  for (PetscInt h = 0; h < nh; h++) {
    int w[3];
    r->twin[h] = -1;
    r->hloop[h] = -1;
    if (r->fv[h - h % 3] < 0) continue;
    RMHalfedgeWrap(r, h, w);
    EKeyMake(r->fv[h], r->fv[HNext(h)], w, h, &k[r->nkeys++]);
  }
  qsort(k, r->nkeys, sizeof(EKey), EKeyCompareId);
  r->ne = r->nbe = 0;
  for (PetscInt i = 0; i < r->nkeys;) {
    PetscInt j = i + 1;
    while (j < r->nkeys && !EKeyCompare(&k[i], &k[j])) j++;
    if (j - i > 2) {
      *why = "a non-manifold edge";
      goto done;
    }
    if (j - i == 2) {
      if (k[i].dir == k[i + 1].dir) {
        *why = "inconsistent orientation";
        goto done;
      }
      r->twin[k[i].id]     = k[i + 1].id;
      r->twin[k[i + 1].id] = k[i].id;
    } else r->nbe++;
    r->ne++;
    i = j;
  }
  /* duplicate faces, in any orientation */
  if (nfl) {
    FKey    *fk;
    PetscInt n = 0;
    PetscCall(PetscMalloc1(nfl, &fk));
    for (PetscInt f = 0; f < r->nf; f++) {
      int idx[3] = {0, 1, 2};
      if (r->fv[3 * f] < 0) continue;
      for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++) {
          int a = idx[i], b = idx[j], swap = 0;
          if (r->fv[3 * f + a] != r->fv[3 * f + b]) swap = r->fv[3 * f + a] > r->fv[3 * f + b];
          else
            for (int d = 0; d < 3; d++)
              if (r->fo[9 * f + 3 * a + d] != r->fo[9 * f + 3 * b + d]) {
                swap = r->fo[9 * f + 3 * a + d] > r->fo[9 * f + 3 * b + d];
                break;
              }
          if (swap) {
            idx[i] = b;
            idx[j] = a;
          }
        }
      for (int c = 0; c < 3; c++) {
        fk[n].v[c] = r->fv[3 * f + idx[c]];
        for (int d = 0; d < 3; d++) fk[n].o[3 * c + d] = r->fo[9 * f + 3 * idx[c] + d] - r->fo[9 * f + 3 * idx[0] + d];
      }
      n++;
    }
    qsort(fk, n, sizeof(FKey), FKeyCompare);
    for (PetscInt i = 1; i < n; i++)
      if (!FKeyCompare(&fk[i - 1], &fk[i])) {
        *why = "a duplicate face";
        break;
      }
    PetscCall(PetscFree(fk));
    if (**why) goto done;
  }
  /* single fans; v_he is the boundary half-edge on edge vertices */
  for (PetscInt v = 0; v < r->nv; v++) r->vhe[v] = -1;
  for (PetscInt h = 0; h < nh; h++) {
    if (r->fv[h - h % 3] < 0) continue;
    ncorner[r->fv[h]]++;
    r->vhe[r->fv[h]] = h;
  }
  for (PetscInt v = 0; v < r->nv; v++) {
    PetscInt h0 = r->vhe[v], h, count = 0;
    if (h0 < 0) continue;
    h = h0;
    while (r->twin[h] >= 0) {
      h = HNext(r->twin[h]);
      if (h == h0) break;
    }
    r->vhe[v] = h0 = h;
    do {
      count++;
      PetscInt t = r->twin[HPrev(h)];
      if (t < 0) break;
      h = t;
    } while (h != h0 && count <= ncorner[v]);
    if (count != ncorner[v]) {
      *why = "a non-manifold vertex";
      goto done;
    }
  }
  /* segments */
  for (PetscInt v = 0; v < r->nv; v++) r->troot[v] = v;
  if (r->ns) {
    EKey    *sk;
    PetscInt n = 0;
    PetscCall(PetscMalloc1(r->ns, &sk));
    for (PetscInt s = 0; s < r->ns; s++) {
      int       w[3];
      PetscReal p[2][3];
      if (r->sv[2 * s] < 0) continue;
      nsl++;
      for (int e = 0; e < 2; e++)
        for (int d = 0; d < 3; d++) p[e][d] = r->x[3 * r->sv[2 * s + e] + d] + r->L[d] * r->so[6 * s + 3 * e + d];
      if (!(Dist(p[0], p[1]) > 0)) *why = "a zero-length tubule segment";
      for (int d = 0; d < 3; d++) w[d] = r->so[6 * s + 3 + d] - r->so[6 * s + d];
      EKeyMake(r->sv[2 * s], r->sv[2 * s + 1], w, s, &sk[n++]);
      r->sdeg[r->sv[2 * s]]++;
      r->sdeg[r->sv[2 * s + 1]]++;
      {
        PetscInt ra = UFind(r->troot, r->sv[2 * s]), rb = UFind(r->troot, r->sv[2 * s + 1]);
        if (ra != rb) r->troot[ra] = rb;
      }
    }
    qsort(sk, n, sizeof(EKey), EKeyCompareId);
    for (PetscInt i = 1; i < n; i++)
      if (!EKeyCompare(&sk[i - 1], &sk[i])) *why = "a duplicate tubule segment";
    PetscCall(PetscFree(sk));
    if (**why) goto done;
  }
  for (PetscInt v = 0; v < r->nv; v++) r->troot[v] = UFind(r->troot, v);
  for (PetscInt s = 0; s < r->ns; s++)
    if (r->sv[2 * s] >= 0) r->tsegs[r->troot[r->sv[2 * s]]]++;
  /* flags */
  for (PetscInt h = 0; h < nh; h++) {
    if (r->fv[h - h % 3] < 0) continue;
    r->flags[r->fv[h]] |= ERM_VERTEX_SHEET;
    if (r->twin[h] < 0) r->flags[r->fv[h]] |= ERM_VERTEX_EDGE, r->flags[r->fv[HNext(h)]] |= ERM_VERTEX_EDGE;
  }
  r->inv.ntubes = 0;
  for (PetscInt v = 0; v < r->nv; v++) {
    if (r->dead[v]) continue;
    if (r->fixed[v]) r->flags[v] |= ERM_VERTEX_FIXED;
    if (r->sdeg[v]) {
      r->flags[v] |= ERM_VERTEX_TUBULE;
      ntv++;
      if (r->troot[v] == v) r->inv.ntubes++;
      if (r->flags[v] & ERM_VERTEX_EDGE) r->flags[v] |= ERM_VERTEX_JUNCTION;
      else if (r->flags[v] & ERM_VERTEX_SHEET) {
        *why = "a tubule joined to the interior of a sheet";
        goto done;
      }
    }
    if (!(r->flags[v] & (ERM_VERTEX_SHEET | ERM_VERTEX_TUBULE))) {
      *why = "a vertex in no face and no segment";
      goto done;
    }
    if (r->flags[v] & ERM_VERTEX_SHEET) nsheet++;
  }
  /* boundary loops */
  r->inv.nloops = 0;
  for (PetscInt h = 0; h < nh; h++) {
    if (r->fv[h - h % 3] < 0 || r->twin[h] >= 0 || r->hloop[h] >= 0) continue;
    for (PetscInt g = h; r->hloop[g] < 0; g = r->vhe[r->fv[HNext(g)]]) r->hloop[g] = r->inv.nloops;
    r->inv.nloops++;
  }
  PetscCall(PetscCalloc1(r->inv.nloops + 1, &r->looplen));
  for (PetscInt h = 0; h < nh; h++)
    if (r->fv[h - h % 3] >= 0 && r->twin[h] < 0) r->looplen[r->hloop[h]]++;
  r->inv.chi         = nsheet - r->ne + nfl;
  r->inv.tube_cycles = nsl - ntv + r->inv.ntubes;
  *ok                = PETSC_TRUE;
done:
  PetscCall(PetscFree(ncorner));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscBool InvEqual(const Invariants *a, const Invariants *b) { return (PetscBool)(a->chi == b->chi && a->nloops == b->nloops && a->ntubes == b->ntubes && a->tube_cycles == b->tube_cycles); }

/* Outgoing half-edges of v in fan order (starting at the boundary one); returns the count, or -1 if more than max. */
static PetscInt RMFan(const RM *r, PetscInt v, PetscInt he[], PetscInt max)
{
  PetscInt h0 = r->vhe[v], h = h0, n = 0;
  if (h0 < 0) return 0;
  do {
    if (n >= max) return -1;
    he[n++]    = h;
    PetscInt t = r->twin[HPrev(h)];
    if (t < 0) break;
    h = t;
  } while (h != h0);
  return n;
}

static PetscBool OffsetFits(int o) { return (PetscBool)(o >= -127 && o <= 127); }

/* ------------------------------------------------------------------ statistics */

static PetscReal RMMinAngle(const RM *r)
{
  PetscReal amin = PETSC_MAX_REAL;
  for (PetscInt f = 0; f < r->nf; f++) {
    PetscReal p[3][3];
    if (r->fv[3 * f] < 0) continue;
    for (int c = 0; c < 3; c++) RMCorner(r, 3 * f + c, NULL, p[c]);
    for (int c = 0; c < 3; c++) amin = PetscMin(amin, Angle(p[c], p[(c + 1) % 3], p[(c + 2) % 3]));
  }
  return amin == PETSC_MAX_REAL ? 0 : amin * 180 / PETSC_PI;
}

/* Mean undirected sheet edge length (mean segment length if there are no faces) and mean face area. */
static void RMMeans(const RM *r, PetscReal *hmean, PetscReal *amean)
{
  PetscReal sl = 0, sa = 0;
  PetscInt  nl = 0, na = 0;
  for (PetscInt h = 0; h < 3 * r->nf; h++) {
    PetscReal p[3], q[3];
    if (r->fv[h - h % 3] < 0 || (r->twin[h] >= 0 && r->twin[h] < h)) continue;
    RMCorner(r, h, NULL, p);
    RMCorner(r, HNext(h), NULL, q);
    sl += Dist(p, q);
    nl++;
  }
  for (PetscInt f = 0; f < r->nf; f++) {
    PetscReal p[3][3], n[3];
    if (r->fv[3 * f] < 0) continue;
    for (int c = 0; c < 3; c++) RMCorner(r, 3 * f + c, NULL, p[c]);
    TriNormal(p[0], p[1], p[2], n);
    sa += 0.5 * Norm(n);
    na++;
  }
  if (!nl)
    for (PetscInt s = 0; s < r->ns; s++) {
      PetscReal p[2][3];
      if (r->sv[2 * s] < 0) continue;
      for (int e = 0; e < 2; e++)
        for (int d = 0; d < 3; d++) p[e][d] = r->x[3 * r->sv[2 * s + e] + d] + r->L[d] * r->so[6 * s + 3 * e + d];
      sl += Dist(p[0], p[1]);
      nl++;
    }
  *hmean = nl ? sl / nl : 0;
  *amean = na ? sa / na : 0;
}

/* ------------------------------------------------------------------ batches */

/* A move: what it is and the data fixed when it was planned (indices of the batch's snapshot). */
typedef enum { MOVE_FLIP, MOVE_SPLIT, MOVE_SPLIT_SEGMENT, MOVE_COLLAPSE, MOVE_COLLAPSE_SEGMENT } MoveType;
typedef struct {
  MoveType  type;
  PetscInt  h;        /* half-edge (or segment) */
  PetscInt  keep, rem;
  int       w[3];     /* wrap from keep to rem */
  PetscReal pnew[3];  /* new position of keep (stored frame) */
  PetscReal key;      /* ordering */
} Move;

static int MoveCompare(const void *pa, const void *pb)
{
  const Move *x = (const Move *)pa, *y = (const Move *)pb;
  if (x->key != y->key) return x->key < y->key ? -1 : 1;
  return x->h < y->h ? -1 : (x->h > y->h);
}

/* Apply a planned move to the working copy (no adjacency needed beyond what the plan recorded,
   except the twin of a split or collapsed edge and the fans of a collapse, which are still valid:
   moves in one batch do not touch each other's faces). */
static PetscErrorCode RMApply(RM *r, const Move *mv, PetscBool *ok)
{
  PetscFunctionBeginUser;
  *ok = PETSC_TRUE;
  switch (mv->type) {
  case MOVE_FLIP: {
    const PetscInt h = mv->h, t = r->twin[h], f1 = h / 3, f2 = t / 3;
    PetscInt       a = r->fv[h], b = r->fv[HNext(h)], c = r->fv[HPrev(h)], d = r->fv[HPrev(t)];
    int            oa[3], ob[3], oc[3], od[3];
    for (int e = 0; e < 3; e++) {
      const int T = r->fo[3 * h + e] - r->fo[3 * HNext(t) + e]; /* f2 frame -> f1 frame */
      oa[e]       = r->fo[3 * h + e];
      ob[e]       = r->fo[3 * HNext(h) + e];
      oc[e]       = r->fo[3 * HPrev(h) + e];
      od[e]       = r->fo[3 * HPrev(t) + e] + T;
      if (!OffsetFits(od[e])) *ok = PETSC_FALSE;
    }
    if (!*ok) break;
    /* (a, b, c) + (b, a, d) -> (a, d, c) + (d, b, c) */
    r->fv[3 * f1]     = a;
    r->fv[3 * f1 + 1] = d;
    r->fv[3 * f1 + 2] = c;
    r->fv[3 * f2]     = d;
    r->fv[3 * f2 + 1] = b;
    r->fv[3 * f2 + 2] = c;
    for (int e = 0; e < 3; e++) {
      r->fo[9 * f1 + e]     = (ErmOffset)oa[e];
      r->fo[9 * f1 + 3 + e] = (ErmOffset)od[e];
      r->fo[9 * f1 + 6 + e] = (ErmOffset)oc[e];
      r->fo[9 * f2 + e]     = (ErmOffset)od[e];
      r->fo[9 * f2 + 3 + e] = (ErmOffset)ob[e];
      r->fo[9 * f2 + 6 + e] = (ErmOffset)oc[e];
    }
  } break;
  case MOVE_SPLIT: {
    const PetscInt h = mv->h, t = r->twin[h], m = r->nv;
    PetscReal      pa[3], pb[3], pm[3];
    int            om[3];
    PetscInt       a = r->fv[h], b = r->fv[HNext(h)], c = r->fv[HPrev(h)];
    int            ob[3], oc[3];
    PetscCall(RMEnsure(r, r->nv + 1, r->nf + 2, r->ns));
    RMCorner(r, h, NULL, pa);
    RMCorner(r, HNext(h), NULL, pb);
    for (int e = 0; e < 3; e++) {
      pm[e] = 0.5 * (pa[e] + pb[e]);
      r->x[3 * m + e] = r->per[e] ? pm[e] - r->L[e] * PetscFloorReal(pm[e] / r->L[e]) : pm[e];
      om[e] = r->per[e] ? (int)ErmRound((pm[e] - r->x[3 * m + e]) / r->L[e]) : 0;
      ob[e] = r->fo[3 * HNext(h) + e];
      oc[e] = r->fo[3 * HPrev(h) + e];
    }
    r->fixed[m] = (uint8_t)(r->fixed[a] && r->fixed[b]);
    r->dead[m]  = 0;
    r->nv++;
    /* (a, b, c) -> (a, m, c) + (m, b, c) */
    {
      const PetscInt g = r->nf++;
      r->fv[HNext(h)]   = m; /* b's corner of f1 */
      r->fv[3 * g]      = m;
      r->fv[3 * g + 1]  = b;
      r->fv[3 * g + 2]  = c;
      for (int e = 0; e < 3; e++) {
        r->fo[3 * HNext(h) + e] = (ErmOffset)om[e];
        r->fo[9 * g + e]      = (ErmOffset)om[e];
        r->fo[9 * g + 3 + e]  = (ErmOffset)ob[e];
        r->fo[9 * g + 6 + e]  = (ErmOffset)oc[e];
      }
      (void)a;
    }
    if (t >= 0) {
      /* (b, a, d) -> (b, m, d) + (m, a, d), in f2's frame */
      const PetscInt f2 = t / 3, g = r->nf++, kb = t % 3, ka = (kb + 1) % 3, kd = (kb + 2) % 3;
      const PetscInt bb = r->fv[3 * f2 + kb], aa = r->fv[3 * f2 + ka], dd = r->fv[3 * f2 + kd];
      int            o2b[3], o2a[3], o2d[3], o2m[3];
      for (int e = 0; e < 3; e++) {
        const int T = r->fo[3 * h + e] - r->fo[9 * f2 + 3 * ka + e];
        o2b[e]      = r->fo[9 * f2 + 3 * kb + e];
        o2a[e]      = r->fo[9 * f2 + 3 * ka + e];
        o2d[e]      = r->fo[9 * f2 + 3 * kd + e];
        o2m[e]      = om[e] - T;
        if (!OffsetFits(o2m[e])) *ok = PETSC_FALSE;
      }
      r->fv[3 * f2]     = bb;
      r->fv[3 * f2 + 1] = m;
      r->fv[3 * f2 + 2] = dd;
      r->fv[3 * g]      = m;
      r->fv[3 * g + 1]  = aa;
      r->fv[3 * g + 2]  = dd;
      for (int e = 0; e < 3; e++) {
        r->fo[9 * f2 + e]     = (ErmOffset)o2b[e];
        r->fo[9 * f2 + 3 + e] = (ErmOffset)o2m[e];
        r->fo[9 * f2 + 6 + e] = (ErmOffset)o2d[e];
        r->fo[9 * g + e]      = (ErmOffset)o2m[e];
        r->fo[9 * g + 3 + e]  = (ErmOffset)o2a[e];
        r->fo[9 * g + 6 + e]  = (ErmOffset)o2d[e];
      }
    }
  } break;
  case MOVE_SPLIT_SEGMENT: {
    const PetscInt s = mv->h, m = r->nv;
    PetscReal      p[2][3], pm[3];
    int            om[3];
    PetscCall(RMEnsure(r, r->nv + 1, r->nf, r->ns + 1));
    for (int e = 0; e < 2; e++)
      for (int d = 0; d < 3; d++) p[e][d] = r->x[3 * r->sv[2 * s + e] + d] + r->L[d] * r->so[6 * s + 3 * e + d];
    for (int d = 0; d < 3; d++) {
      pm[d]           = 0.5 * (p[0][d] + p[1][d]);
      r->x[3 * m + d] = r->per[d] ? pm[d] - r->L[d] * PetscFloorReal(pm[d] / r->L[d]) : pm[d];
      om[d]           = r->per[d] ? (int)ErmRound((pm[d] - r->x[3 * m + d]) / r->L[d]) : 0;
    }
    r->fixed[m] = (uint8_t)(r->fixed[r->sv[2 * s]] && r->fixed[r->sv[2 * s + 1]]);
    r->dead[m]  = 0;
    r->nv++;
    {
      const PetscInt g = r->ns++;
      r->sv[2 * g]     = m;
      r->sv[2 * g + 1] = r->sv[2 * s + 1];
      r->sv[2 * s + 1] = m;
      for (int d = 0; d < 3; d++) {
        r->so[6 * g + d]     = (ErmOffset)om[d];
        r->so[6 * g + 3 + d] = r->so[6 * s + 3 + d];
        r->so[6 * s + 3 + d] = (ErmOffset)om[d];
      }
    }
  } break;
  case MOVE_COLLAPSE: {
    /* delete the faces on the edge, rename rem -> keep in the others (offset - w), move keep */
    const PetscInt h = mv->h, t = r->twin[h];
    PetscInt       fan[256], n = RMFan(r, mv->rem, fan, 256);
    if (n < 0) {
      *ok = PETSC_FALSE;
      break;
    }
    for (PetscInt i = 0; i < n; i++) {
      const PetscInt g = fan[i] / 3;
      if (g == h / 3 || (t >= 0 && g == t / 3)) continue;
      for (int e = 0; e < 3; e++) {
        const int o = r->fo[fan[i] * 3 + e] - mv->w[e];
        if (!OffsetFits(o)) *ok = PETSC_FALSE;
      }
    }
    if (!*ok) break;
    for (PetscInt i = 0; i < n; i++) {
      const PetscInt g = fan[i] / 3;
      if (g == h / 3 || (t >= 0 && g == t / 3)) continue;
      r->fv[fan[i]] = mv->keep;
      for (int e = 0; e < 3; e++) r->fo[fan[i] * 3 + e] = (ErmOffset)(r->fo[fan[i] * 3 + e] - mv->w[e]);
    }
    r->fv[3 * (h / 3)] = -1;
    if (t >= 0) r->fv[3 * (t / 3)] = -1;
    for (int e = 0; e < 3; e++) r->x[3 * mv->keep + e] = mv->pnew[e];
    r->dead[mv->rem] = 1;
  } break;
  case MOVE_COLLAPSE_SEGMENT: {
    const PetscInt s = mv->h;
    for (PetscInt g = 0; g < r->ns; g++) {
      if (g == s || r->sv[2 * g] < 0) continue;
      for (int e = 0; e < 2; e++)
        if (r->sv[2 * g + e] == mv->rem) {
          r->sv[2 * g + e] = mv->keep;
          for (int d = 0; d < 3; d++) r->so[6 * g + 3 * e + d] = (ErmOffset)(r->so[6 * g + 3 * e + d] - mv->w[d]);
        }
    }
    r->sv[2 * s] = -1;
    for (int d = 0; d < 3; d++) r->x[3 * mv->keep + d] = mv->pnew[d];
    r->dead[mv->rem] = 1;
  } break;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Apply a batch of independent moves; keep what preserves the invariants. Returns the number applied
   and adds the refused ones to *refused. On return the working copy is compacted and built. */
static PetscErrorCode RMApplyBatch(RM *r, const Invariants *inv0, Move *moves, PetscInt n, PetscInt *napplied, PetscInt *refused)
{
  RM          snap;
  PetscBool   ok, ok2;
  const char *why;

  PetscFunctionBeginUser;
  *napplied = 0;
  if (!n) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscMemzero(&snap, sizeof(snap)));
  PetscCall(RMCopyData(r, &snap));
  ok = PETSC_TRUE;
  for (PetscInt i = 0; i < n && ok; i++) PetscCall(RMApply(r, &moves[i], &ok));
  if (ok) {
    /* the adjacency of r still describes the snapshot; build a fresh one on a compacted copy */
    RM test;
    PetscCall(PetscMemzero(&test, sizeof(test)));
    PetscCall(RMCopyData(r, &test));
    PetscCall(RMCompact(&test));
    PetscCall(RMBuild(&test, &ok2, &why));
    ok = (PetscBool)(ok2 && InvEqual(&test.inv, inv0));
    PetscCall(RMDestroy(&test));
  }
  if (ok) *napplied = n;
  else {
    /* replay one at a time on the snapshot, keeping the moves that preserve the invariants */
    RM       cur;
    PetscInt *keep;
    PetscCall(PetscMalloc1(n, &keep));
    for (PetscInt i = 0; i < n; i++) {
      RM test;
      keep[i] = 0;
      PetscCall(PetscMemzero(&cur, sizeof(cur)));
      PetscCall(PetscMemzero(&test, sizeof(test)));
      /* cur = snapshot + the kept moves so far + move i */
      PetscCall(RMCopyData(&snap, &cur));
      cur.twin = r->twin; /* the snapshot's adjacency (moves never change twins they read) */
      cur.vhe  = r->vhe;
      ok = PETSC_TRUE;
      for (PetscInt j = 0; j <= i && ok; j++)
        if (j == i || keep[j]) PetscCall(RMApply(&cur, &moves[j], &ok));
      cur.twin = NULL;
      cur.vhe  = NULL;
      if (ok) {
        PetscCall(RMCopyData(&cur, &test));
        PetscCall(RMCompact(&test));
        PetscCall(RMBuild(&test, &ok2, &why));
        ok = (PetscBool)(ok2 && InvEqual(&test.inv, inv0));
      }
      PetscCall(RMDestroy(&test));
      PetscCall(RMDestroy(&cur));
      if (ok) {
        keep[i] = 1;
        (*napplied)++;
      } else (*refused)++;
    }
    PetscCall(RMCopyData(&snap, r));
    ok = PETSC_TRUE;
    for (PetscInt i = 0; i < n; i++)
      if (keep[i]) PetscCall(RMApply(r, &moves[i], &ok));
    PetscCheck(ok, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Remesh: replaying accepted moves failed");
    PetscCall(PetscFree(keep));
  }
  PetscCall(RMDestroy(&snap));
  PetscCall(RMCompact(r));
  PetscCall(RMBuild(r, &ok, &why));
  PetscCheck(ok && InvEqual(&r->inv, inv0), PETSC_COMM_SELF, PETSC_ERR_PLIB, "Remesh: an accepted batch left %s", ok ? "changed invariants" : why);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ neighbourhoods */

#define RM_MAXRING 256
/* No move makes a vertex with more neighbours than this: well below the bending Hessian's star
   limit (ERM_BENDING_MAX_STAR, 32), which a crumpling run used to exceed ("a vertex has 32
   neighbours"), and far above what a usable mesh has (6 on average) */
#define RM_MAX_VALENCE 20

/* The ring of v: distinct (neighbour, lattice offset relative to v's own corner); -1 if too large. */
static PetscInt RMRing(const RM *r, PetscInt v, PetscInt nb[], int no[][3])
{
  PetscInt fan[RM_MAXRING], nfan = RMFan(r, v, fan, RM_MAXRING), n = 0;
  if (nfan < 0) return -1;
  for (PetscInt i = 0; i < nfan; i++) {
    const PetscInt h = fan[i], c[2] = {HNext(h), HPrev(h)};
    for (int j = 0; j < 2; j++) {
      int      o[3];
      PetscInt u = r->fv[c[j]], q;
      for (int d = 0; d < 3; d++) o[d] = r->fo[3 * c[j] + d] - r->fo[3 * h + d];
      for (q = 0; q < n; q++)
        if (nb[q] == u && no[q][0] == o[0] && no[q][1] == o[1] && no[q][2] == o[2]) break;
      if (q < n) continue;
      if (n >= RM_MAXRING) return -1;
      nb[n] = u;
      for (int d = 0; d < 3; d++) no[n][d] = o[d];
      n++;
    }
  }
  return n;
}

/* Whether vertex v can take `more` further neighbours without passing RM_MAX_VALENCE */
static PetscBool RMValenceAllows(const RM *r, PetscInt v, PetscInt more)
{
  static PetscInt nb[RM_MAXRING];
  static int      no[RM_MAXRING][3];
  const PetscInt  n = RMRing(r, v, nb, no);
  return (PetscBool)(n >= 0 && n + more <= RM_MAX_VALENCE);
}

/* Move priority: which end of a collapsed edge stays where it is. */
static int RMPriority(const RM *r, PetscInt v)
{
  if (r->fixed[v]) return 3;
  if (r->flags[v] & ERM_VERTEX_TUBULE) return 2;
  if (r->flags[v] & ERM_VERTEX_EDGE) return 1;
  return 0;
}

typedef struct {
  PetscBool flip;
  PetscReal cos_dihedral, split, collapse, weed_area, cos_fold, min_angle;
} PlanParams;

/* ------------------------------------------------------------------ flips */

static PetscErrorCode RMPlanFlips(RM *r, const PlanParams *pp, Move **moves, PetscInt *nmoves, PetscInt *blocked)
{
  uint8_t *lock;
  Move    *mv;
  PetscInt n = 0, nm = 0;

  PetscFunctionBeginUser;
  *blocked = 0;
  PetscCall(PetscMalloc1(3 * r->nf / 2 + 1, &mv));
  PetscCall(PetscCalloc1(r->nv + 1, &lock));
  for (PetscInt h = 0; h < 3 * r->nf; h++) {
    const PetscInt t = r->twin[h];
    PetscReal      pa[3], pb[3], pc[3], pd[3], alpha, beta, n1[3], n2[3], m1[3], m2[3], s[3], cosd;
    int            T[3], wcd[3];
    PetscInt       a, b, c, d;
    if (t < 0 || t < h || r->fv[h - h % 3] < 0) continue;
    for (int e = 0; e < 3; e++) T[e] = r->fo[3 * h + e] - r->fo[3 * HNext(t) + e];
    a = r->fv[h];
    b = r->fv[HNext(h)];
    c = r->fv[HPrev(h)];
    d = r->fv[HPrev(t)];
    RMCorner(r, h, NULL, pa);
    RMCorner(r, HNext(h), NULL, pb);
    RMCorner(r, HPrev(h), NULL, pc);
    RMCorner(r, HPrev(t), T, pd);
    alpha = Angle(pc, pa, pb);
    beta  = Angle(pd, pa, pb);
    if (alpha + beta <= PETSC_PI + 1e-12) continue;
    /* from here on, a non-Delaunay edge that may stay so: count it when it is blocked */
    TriNormal(pa, pb, pc, n1);
    TriNormal(pb, pa, pd, n2);
    cosd = Dot(n1, n2) / (Norm(n1) * Norm(n2));
    if (!(cosd >= pp->cos_dihedral) || (r->fixed[a] && r->fixed[b])) {
      (*blocked)++;
      continue;
    }
    for (int e = 0; e < 3; e++) wcd[e] = (r->fo[3 * HPrev(t) + e] + T[e]) - r->fo[3 * HPrev(h) + e];
    if ((c == d && !wcd[0] && !wcd[1] && !wcd[2]) || RMEdgeExists(r, c, d, wcd)) {
      (*blocked)++;
      continue;
    }
    /* with splitting or collapsing on, a flip must not make an edge they would undo */
    if ((pp->split > 0 && Dist(pc, pd) > pp->split) || (pp->collapse > 0 && Dist(pc, pd) < pp->collapse)) {
      (*blocked)++;
      continue;
    }
    if (!RMValenceAllows(r, c, 1) || !RMValenceAllows(r, d, 1)) { /* c and d gain the new edge */
      (*blocked)++;
      continue;
    }
    TriNormal(pa, pd, pc, m1);
    TriNormal(pd, pb, pc, m2);
    for (int e = 0; e < 3; e++) s[e] = n1[e] / Norm(n1) + n2[e] / Norm(n2);
    if (!(Dot(m1, s) > 0 && Dot(m2, s) > 0) || TriDegenerate(pa, pd, pc) || TriDegenerate(pd, pb, pc) || !(Angle(pa, pd, pc) + Angle(pb, pd, pc) < alpha + beta)) {
      (*blocked)++;
      continue;
    }
    mv[n].type = MOVE_FLIP;
    mv[n].h    = h;
    mv[n].key  = -(alpha + beta);
    n++;
  }
  qsort(mv, n, sizeof(Move), MoveCompare);
  for (PetscInt i = 0; i < n; i++) {
    const PetscInt h = mv[i].h, t = r->twin[h], v[4] = {r->fv[h], r->fv[HNext(h)], r->fv[HPrev(h)], r->fv[HPrev(t)]};
    if (lock[v[0]] || lock[v[1]] || lock[v[2]] || lock[v[3]]) continue;
    for (int k = 0; k < 4; k++) lock[v[k]] = 1;
    mv[nm++] = mv[i];
  }
  PetscCall(PetscFree(lock));
  *moves  = mv;
  *nmoves = nm;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ splits */

static PetscErrorCode RMPlanSplits(RM *r, const PlanParams *pp, Move **moves, PetscInt *nmoves)
{
  uint8_t  *lock;
  Move     *mv;
  PetscInt  n = 0, nm = 0, *gain;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(3 * r->nf + r->ns + 1, &mv));
  PetscCall(PetscCalloc1(r->nf + 1, &lock));
  for (PetscInt h = 0; h < 3 * r->nf; h++) {
    const PetscInt t = r->twin[h];
    PetscReal      pa[3], pb[3], l;
    if (r->fv[h - h % 3] < 0 || (t >= 0 && t < h)) continue;
    RMCorner(r, h, NULL, pa);
    RMCorner(r, HNext(h), NULL, pb);
    l = Dist(pa, pb);
    if (l <= pp->split) continue;
    mv[n].type = MOVE_SPLIT;
    mv[n].h    = h;
    mv[n].key  = -l;
    n++;
  }
  qsort(mv, n, sizeof(Move), MoveCompare);
  PetscCall(PetscCalloc1(r->nv + 1, &gain));
  for (PetscInt i = 0; i < n; i++) {
    const PetscInt h = mv[i].h, t = r->twin[h], c = r->fv[HPrev(h)], d = t >= 0 ? r->fv[HPrev(t)] : -1;
    if (lock[h / 3] || (t >= 0 && lock[t / 3])) continue;
    /* the corners opposite the edge gain an edge to the new vertex, once per split of this batch */
    if (!RMValenceAllows(r, c, gain[c] + 1) || (d >= 0 && !RMValenceAllows(r, d, gain[d] + 1))) continue;
    gain[c]++;
    if (d >= 0) gain[d]++;
    lock[h / 3] = 1;
    if (t >= 0) lock[t / 3] = 1;
    mv[nm++] = mv[i];
  }
  PetscCall(PetscFree(gain));
  for (PetscInt s = 0; s < r->ns; s++) {
    PetscReal p[2][3];
    if (r->sv[2 * s] < 0) continue;
    for (int e = 0; e < 2; e++)
      for (int d = 0; d < 3; d++) p[e][d] = r->x[3 * r->sv[2 * s + e] + d] + r->L[d] * r->so[6 * s + 3 * e + d];
    if (Dist(p[0], p[1]) <= pp->split) continue;
    mv[nm].type  = MOVE_SPLIT_SEGMENT;
    mv[nm].h     = s;
    mv[nm++].key = 0;
  }
  PetscCall(PetscFree(lock));
  *moves  = mv;
  *nmoves = nm;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ collapses */

/* Can sheet edge h be collapsed? Fills the move (keep, rem, wrap, new position) or says why not. */
static PetscBool RMCollapseCheck(const RM *r, const PlanParams *pp, PetscInt h, Move *mv, PetscBool *topological)
{
  static PetscInt nbk[RM_MAXRING], nbr[RM_MAXRING], nbc[RM_MAXRING];
  static int      ok_[RM_MAXRING][3], or_[RM_MAXRING][3], oc_[RM_MAXRING][3];
  const PetscInt  t = r->twin[h], a = r->fv[h], b = r->fv[HNext(h)], nfe = t >= 0 ? 2 : 1;
  const int       pa = RMPriority(r, a), pb = RMPriority(r, b);
  PetscInt        keep, rem, nk, nr, common = 0, hk;
  int             w[3];
  PetscReal       xk[3], xr[3], tpos, amin_old, amin_new = PETSC_MAX_REAL;

  *topological = PETSC_TRUE;
  /* which end stays */
  if ((pa == 3 && pb == 3) || (pa == 2 && pb == 2)) {
    *topological = (PetscBool)(pa == 2);
    return PETSC_FALSE;
  }
  if (t >= 0 && (r->flags[a] & ERM_VERTEX_EDGE) && (r->flags[b] & ERM_VERTEX_EDGE)) return PETSC_FALSE; /* would pinch the sheet */
  if (t < 0 && r->looplen[r->hloop[h]] <= 3) return PETSC_FALSE;                                         /* the last edges of a boundary loop */
  keep = pb > pa ? b : a;
  rem  = keep == a ? b : a;
  hk   = keep == a ? h : HNext(h); /* the corner of keep in face h/3 */
  for (int d = 0; d < 3; d++) w[d] = (keep == a ? 1 : -1) * (r->fo[3 * HNext(h) + d] - r->fo[3 * h + d]);
  (void)hk;
  /* link condition, with lattice offsets: the common neighbours are exactly the opposite corners */
  nk = RMRing(r, keep, nbk, ok_);
  nr = RMRing(r, rem, nbr, or_);
  if (nk < 0 || nr < 0) return PETSC_FALSE;
  for (PetscInt i = 0; i < nk; i++) {
    if (nbk[i] == keep) return PETSC_FALSE; /* keep next to its own image */
    if (nbk[i] == rem && (ok_[i][0] != w[0] || ok_[i][1] != w[1] || ok_[i][2] != w[2])) return PETSC_FALSE;
  }
  for (PetscInt j = 0; j < nr; j++) {
    if (nbr[j] == rem) return PETSC_FALSE;
    for (int d = 0; d < 3; d++) or_[j][d] += w[d]; /* into keep's frame */
  }
  for (PetscInt i = 0; i < nk; i++) {
    if (nbk[i] == rem) continue;
    for (PetscInt j = 0; j < nr; j++)
      if (nbr[j] == nbk[i] && or_[j][0] == ok_[i][0] && or_[j][1] == ok_[i][1] && or_[j][2] == ok_[i][2]) {
        common++;
        /* the opposite corner must keep a proper fan: valence >= 4 inside, >= 2 faces on an edge */
        {
          PetscInt nc = RMRing(r, nbk[i], nbc, oc_), fan[RM_MAXRING], nfc = RMFan(r, nbk[i], fan, RM_MAXRING);
          if (nc < 0 || nfc < 0) return PETSC_FALSE;
          if (!(r->flags[nbk[i]] & ERM_VERTEX_EDGE) && nc <= 3) return PETSC_FALSE;
          if ((r->flags[nbk[i]] & ERM_VERTEX_EDGE) && nfc <= 1) return PETSC_FALSE;
        }
      }
  }
  if (common != nfe) return PETSC_FALSE;
  if (nk - 1 + nr - 1 - common > RM_MAX_VALENCE) return PETSC_FALSE; /* keep takes rem's other neighbours */
  /* geometry */
  *topological = PETSC_FALSE;
  tpos         = (pa == pb) ? 0.5 : 0;
  for (int d = 0; d < 3; d++) {
    xk[d]       = r->x[3 * keep + d];
    xr[d]       = r->x[3 * rem + d] + r->L[d] * w[d];
    mv->pnew[d] = xk[d] + tpos * (xr[d] - xk[d]);
  }
  /* no face turns over or degenerates, and the smallest angle does not drop below both what it
     was among the affected faces and pp->min_angle */
  {
    PetscReal p[3][3];
    for (int c = 0; c < 3; c++) RMCorner(r, 3 * (h / 3) + c, NULL, p[c]);
    amin_old = PetscMin(Angle(p[0], p[1], p[2]), PetscMin(Angle(p[1], p[2], p[0]), Angle(p[2], p[0], p[1])));
  }
  for (int pass = 0; pass < 2; pass++) {
    const PetscInt v = pass ? rem : keep;
    PetscInt       fan[RM_MAXRING], nfan = RMFan(r, v, fan, RM_MAXRING);
    if (nfan < 0) return PETSC_FALSE;
    for (PetscInt i = 0; i < nfan; i++) {
      const PetscInt g = fan[i] / 3;
      PetscReal      p[3][3], q[3][3], n0[3], n1[3];
      if (g == h / 3 || (t >= 0 && g == t / 3)) continue;
      for (int c = 0; c < 3; c++) {
        const PetscInt hc = 3 * g + c, u = r->fv[hc];
        RMCorner(r, hc, NULL, p[c]);
        for (int d = 0; d < 3; d++) q[c][d] = p[c][d];
        if (u == keep)
          for (int d = 0; d < 3; d++) q[c][d] = mv->pnew[d] + r->L[d] * r->fo[3 * hc + d];
        if (u == rem)
          for (int d = 0; d < 3; d++) q[c][d] = mv->pnew[d] + r->L[d] * (r->fo[3 * hc + d] - w[d]);
      }
      TriNormal(p[0], p[1], p[2], n0);
      TriNormal(q[0], q[1], q[2], n1);
      if (TriDegenerate(q[0], q[1], q[2]) || !(Dot(n0, n1) > pp->cos_fold * Norm(n0) * Norm(n1))) return PETSC_FALSE;
      for (int c = 0; c < 3; c++) {
        amin_old = PetscMin(amin_old, Angle(p[c], p[(c + 1) % 3], p[(c + 2) % 3]));
        amin_new = PetscMin(amin_new, Angle(q[c], q[(c + 1) % 3], q[(c + 2) % 3]));
      }
    }
  }
  if (amin_new < PetscMin(amin_old, pp->min_angle)) return PETSC_FALSE;
  /* no edge longer than the split length */
  if (pp->split > 0) {
    for (PetscInt i = 0; i < nk; i++) {
      PetscReal p[3];
      for (int d = 0; d < 3; d++) p[d] = r->x[3 * nbk[i] + d] + r->L[d] * ok_[i][d];
      if (nbk[i] != rem && Dist(p, mv->pnew) > pp->split) return PETSC_FALSE;
    }
    for (PetscInt j = 0; j < nr; j++) {
      PetscReal p[3];
      for (int d = 0; d < 3; d++) p[d] = r->x[3 * nbr[j] + d] + r->L[d] * or_[j][d];
      if (nbr[j] != keep && Dist(p, mv->pnew) > pp->split) return PETSC_FALSE;
    }
  }
  mv->type = MOVE_COLLAPSE;
  mv->h    = h;
  mv->keep = keep;
  mv->rem  = rem;
  for (int d = 0; d < 3; d++) mv->w[d] = w[d];
  return PETSC_TRUE;
}

static PetscErrorCode RMPlanCollapses(RM *r, const PlanParams *pp, Move **moves, PetscInt *nmoves, PetscInt *rtopo, PetscInt *rgeom)
{
  uint8_t  *lock, *cand;
  Move     *mv, *cm;
  PetscInt  n = 0, nm = 0, ncand = 0;
  PetscInt  nbk[RM_MAXRING];
  int       ok_[RM_MAXRING][3];

  PetscFunctionBeginUser;
  *rtopo = *rgeom = 0;
  PetscCall(PetscCalloc1(3 * r->nf + 1, &cand));
  PetscCall(PetscCalloc1(r->nv + 1, &lock));
  /* short edges, and the shortest edge of each tiny face */
  for (PetscInt h = 0; h < 3 * r->nf; h++) {
    const PetscInt t = r->twin[h];
    PetscReal      pa[3], pb[3];
    if (r->fv[h - h % 3] < 0 || (t >= 0 && t < h) || pp->collapse <= 0) continue;
    RMCorner(r, h, NULL, pa);
    RMCorner(r, HNext(h), NULL, pb);
    if (Dist(pa, pb) < pp->collapse) cand[h] = 1;
  }
  if (pp->weed_area > 0)
    for (PetscInt f = 0; f < r->nf; f++) {
      PetscReal p[3][3], nn[3], lmin = PETSC_MAX_REAL;
      PetscInt  hmin = -1;
      if (r->fv[3 * f] < 0) continue;
      for (int c = 0; c < 3; c++) RMCorner(r, 3 * f + c, NULL, p[c]);
      TriNormal(p[0], p[1], p[2], nn);
      if (!(0.5 * Norm(nn) < pp->weed_area)) continue;
      for (int c = 0; c < 3; c++) {
        PetscReal l = Dist(p[c], p[(c + 1) % 3]);
        if (l < lmin) {
          lmin = l;
          hmin = 3 * f + c;
        }
      }
      if (r->twin[hmin] >= 0 && r->twin[hmin] < hmin) hmin = r->twin[hmin];
      cand[hmin] = 1;
    }
  for (PetscInt h = 0; h < 3 * r->nf; h++) ncand += cand[h];
  PetscCall(PetscMalloc1(ncand + r->ns + 1, &mv));
  for (PetscInt h = 0; h < 3 * r->nf; h++) {
    PetscBool  topo;
    PetscReal  pa[3], pb[3];
    if (!cand[h]) continue;
    if (!RMCollapseCheck(r, pp, h, &mv[n], &topo)) {
      if (topo) (*rtopo)++;
      else (*rgeom)++;
      continue;
    }
    RMCorner(r, h, NULL, pa);
    RMCorner(r, HNext(h), NULL, pb);
    mv[n++].key = Dist(pa, pb);
  }
  /* tubule segments: remove a pure-tubule vertex of degree 2 */
  for (PetscInt s = 0; s < r->ns; s++) {
    PetscReal p[2][3];
    PetscInt  a, b, keep, rem;
    PetscBool ea, eb;
    if (r->sv[2 * s] < 0 || pp->collapse <= 0) continue;
    for (int e = 0; e < 2; e++)
      for (int d = 0; d < 3; d++) p[e][d] = r->x[3 * r->sv[2 * s + e] + d] + r->L[d] * r->so[6 * s + 3 * e + d];
    if (!(Dist(p[0], p[1]) < pp->collapse)) continue;
    a  = r->sv[2 * s];
    b  = r->sv[2 * s + 1];
    ea = (PetscBool)(r->sdeg[a] == 2 && !(r->flags[a] & ERM_VERTEX_SHEET) && !r->fixed[a]);
    eb = (PetscBool)(r->sdeg[b] == 2 && !(r->flags[b] & ERM_VERTEX_SHEET) && !r->fixed[b]);
    if ((!ea && !eb) || a == b || r->tsegs[r->troot[a]] <= 3) {
      (*rtopo)++;
      continue;
    }
    keep = eb ? a : b;
    rem  = keep == a ? b : a;
    for (int d = 0; d < 3; d++) {
      const int wd = r->so[6 * s + 3 + d] - r->so[6 * s + d];
      mv[n].w[d]   = keep == a ? wd : -wd;
    }
    for (int d = 0; d < 3; d++) {
      const PetscReal xk = r->x[3 * keep + d], xr = r->x[3 * rem + d] + r->L[d] * mv[n].w[d];
      mv[n].pnew[d] = (ea && eb) ? 0.5 * (xk + xr) : xk;
    }
    mv[n].type  = MOVE_COLLAPSE_SEGMENT;
    mv[n].h     = s;
    mv[n].keep  = keep;
    mv[n].rem   = rem;
    mv[n++].key = Dist(p[0], p[1]);
  }
  qsort(mv, n, sizeof(Move), MoveCompare);
  /* independent moves: each locks keep, rem and their rings, and needs them all unlocked */
  PetscCall(PetscMalloc1(n + 1, &cm));
  for (PetscInt i = 0; i < n; i++) {
    PetscInt  vs[2 * RM_MAXRING + 2], nvs = 0;
    PetscBool free_ = PETSC_TRUE;
    vs[nvs++] = mv[i].keep;
    vs[nvs++] = mv[i].rem;
    if (mv[i].type == MOVE_COLLAPSE) {
      for (int e = 0; e < 2; e++) {
        PetscInt k = RMRing(r, e ? mv[i].rem : mv[i].keep, nbk, ok_);
        for (PetscInt j = 0; j < k; j++) vs[nvs++] = nbk[j];
      }
    } else {
      for (PetscInt g = 0; g < r->ns; g++)
        if (r->sv[2 * g] >= 0 && (r->sv[2 * g] == mv[i].rem || r->sv[2 * g + 1] == mv[i].rem)) {
          vs[nvs++] = r->sv[2 * g];
          vs[nvs++] = r->sv[2 * g + 1];
        }
    }
    for (PetscInt j = 0; j < nvs && free_; j++)
      if (lock[vs[j]]) free_ = PETSC_FALSE;
    if (!free_) continue;
    for (PetscInt j = 0; j < nvs; j++) lock[vs[j]] = 1;
    cm[nm++] = mv[i];
  }
  PetscCall(PetscFree(mv));
  PetscCall(PetscFree(lock));
  PetscCall(PetscFree(cand));
  *moves  = cm;
  *nmoves = nm;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ smoothing */

/* Gauss-Seidel sweeps: interior vertices move toward the area-weighted centroid of their faces,
   with the normal component removed; edge vertices toward the midpoint of their two boundary
   neighbours, along the boundary tangent; fixed, tubule and junction vertices stay. A move that
   would turn a face over is halved (up to 4 times) or dropped. */
static PetscErrorCode RMSmooth(RM *r, PetscInt iters, PetscReal step, PetscReal cos_fold, PetscReal *dmax, PetscReal *drms, PetscInt *nmoved)
{
  PetscReal *x0;
  PetscInt   fan[RM_MAXRING];
  uint8_t   *moved;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(3 * r->nv + 1, &x0));
  PetscCall(PetscCalloc1(r->nv + 1, &moved));
  if (r->nv) PetscCall(PetscArraycpy(x0, r->x, 3 * r->nv));
  for (PetscInt it = 0; it < iters; it++)
    for (PetscInt v = 0; v < r->nv; v++) {
      PetscInt  nfan;
      PetscReal disp[3] = {0, 0, 0}, xv[3], nrm[3] = {0, 0, 0}, nold[RM_MAXRING][3];
      int       pri = RMPriority(r, v);
      if (r->dead[v] || !(r->flags[v] & ERM_VERTEX_SHEET) || pri > 1) continue;
      nfan = RMFan(r, v, fan, RM_MAXRING);
      if (nfan <= 0) continue;
      for (int d = 0; d < 3; d++) xv[d] = r->x[3 * v + d];
      if (pri == 0) {
        PetscReal c[3] = {0, 0, 0}, A = 0;
        for (PetscInt i = 0; i < nfan; i++) {
          const PetscInt h = fan[i];
          int            s[3];
          PetscReal      p[3][3], n[3], a;
          for (int d = 0; d < 3; d++) s[d] = -r->fo[3 * h + d]; /* v's corner at offset 0 */
          RMCorner(r, h, s, p[0]);
          RMCorner(r, HNext(h), s, p[1]);
          RMCorner(r, HPrev(h), s, p[2]);
          TriNormal(p[0], p[1], p[2], n);
          a = 0.5 * Norm(n);
          for (int d = 0; d < 3; d++) {
            c[d] += a * (p[0][d] + p[1][d] + p[2][d]) / 3;
            nrm[d] += n[d];
          }
          A += a;
        }
        if (!(A > 0) || !(Norm(nrm) > 0)) continue;
        for (int d = 0; d < 3; d++) {
          disp[d] = c[d] / A - xv[d];
        }
        {
          PetscReal nn = Norm(nrm), dn;
          for (int d = 0; d < 3; d++) nrm[d] /= nn;
          dn = Dot(disp, nrm);
          for (int d = 0; d < 3; d++) disp[d] -= dn * nrm[d];
        }
      } else {
        /* the boundary neighbours: head of the outgoing boundary half-edge, tail of the incoming one */
        const PetscInt hout = fan[0], hin = HPrev(fan[nfan - 1]);
        PetscReal      pn[3], pp[3], tg[3], tt, dt;
        int            s1[3], s2[3];
        if (r->twin[hout] >= 0 || r->twin[hin] >= 0) continue;
        for (int d = 0; d < 3; d++) {
          s1[d] = -r->fo[3 * hout + d];
          s2[d] = -r->fo[3 * fan[nfan - 1] + d];
        }
        RMCorner(r, HNext(hout), s1, pn);
        RMCorner(r, hin, s2, pp);
        for (int d = 0; d < 3; d++) tg[d] = pn[d] - pp[d];
        tt = Norm(tg);
        if (!(tt > 0)) continue;
        for (int d = 0; d < 3; d++) {
          tg[d] /= tt;
          disp[d] = 0.5 * (pn[d] + pp[d]) - xv[d];
        }
        dt = Dot(disp, tg);
        for (int d = 0; d < 3; d++) disp[d] = dt * tg[d];
      }
      for (PetscInt i = 0; i < nfan; i++) {
        PetscReal p[3][3];
        for (int c = 0; c < 3; c++) RMCorner(r, 3 * (fan[i] / 3) + c, NULL, p[c]);
        TriNormal(p[0], p[1], p[2], nold[i]);
      }
      for (int tries = 0; tries < 5; tries++) {
        PetscBool good = PETSC_TRUE;
        PetscReal lam  = step * PetscPowReal(0.5, (PetscReal)tries);
        for (int d = 0; d < 3; d++) r->x[3 * v + d] = xv[d] + lam * disp[d];
        for (PetscInt i = 0; i < nfan && good; i++) {
          PetscReal p[3][3], n[3];
          for (int c = 0; c < 3; c++) RMCorner(r, 3 * (fan[i] / 3) + c, NULL, p[c]);
          TriNormal(p[0], p[1], p[2], n);
          if (TriDegenerate(p[0], p[1], p[2]) || !(Dot(n, nold[i]) > cos_fold * Norm(n) * Norm(nold[i]))) good = PETSC_FALSE;
        }
        if (good) break;
        for (int d = 0; d < 3; d++) r->x[3 * v + d] = xv[d];
      }
      if (r->x[3 * v] != xv[0] || r->x[3 * v + 1] != xv[1] || r->x[3 * v + 2] != xv[2]) moved[v] = 1;
    }
  *dmax   = 0;
  *drms   = 0;
  *nmoved = 0;
  for (PetscInt v = 0; v < r->nv; v++) {
    PetscReal dd = Dist(&r->x[3 * v], &x0[3 * v]);
    *dmax        = PetscMax(*dmax, dd);
    *drms += dd * dd;
    *nmoved += moved[v];
  }
  *drms = r->nv ? PetscSqrtReal(*drms / r->nv) : 0;
  PetscCall(PetscFree(x0));
  PetscCall(PetscFree(moved));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ building the result */

static PetscErrorCode RMToMesh(const RM *r, ErmMesh src, ErmMesh *out)
{
  ErmMesh    m;
  PetscBool *fixed;
  PetscBool  has;
  PetscReal  vol;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(r->nv + 1, &fixed));
  for (PetscInt v = 0; v < r->nv; v++) fixed[v] = r->fixed[v] ? PETSC_TRUE : PETSC_FALSE;
  PetscCall(ErmMeshCreate(src->comm, &m));
  PetscCall(ErmMeshSetCell(m, r->L, r->per));
  PetscCall(ErmMeshSetVertices(m, r->nv, r->x, fixed));
  PetscCall(ErmMeshSetFaces(m, r->nf, r->fv, r->fo));
  PetscCall(ErmMeshSetSegments(m, r->ns, r->sv, r->so));
  PetscCall(PetscFree(fixed));
  PetscCall(ErmMeshGetTargetVolume(src, &has, &vol));
  PetscCall(ErmMeshSetTargetVolume(m, has, vol));
  PetscCall(ErmMeshSetUp(m));
  *out = m;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ refinement */

typedef struct {
  PetscInt a, b;
  int      w[3];
  PetscInt h;
} SubdivKey;

static int SubdivKeyCompare(const void *pa, const void *pb)
{
  const SubdivKey *x = (const SubdivKey *)pa, *y = (const SubdivKey *)pb;
  if (x->a != y->a) return x->a < y->a ? -1 : 1;
  if (x->b != y->b) return x->b < y->b ? -1 : 1;
  for (int d = 0; d < 3; d++)
    if (x->w[d] != y->w[d]) return x->w[d] < y->w[d] ? -1 : 1;
  return 0;
}

static int SubdivKeyCompareH(const void *pa, const void *pb)
{
  int c = SubdivKeyCompare(pa, pb);
  if (c) return c;
  return ((const SubdivKey *)pa)->h < ((const SubdivKey *)pb)->h ? -1 : 1;
}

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
    has[k]              = curve ? (PetscBool)(H->ncurve[v[k]] == 2 && lt > 0) : (PetscBool)(Dot(n, n) > 0);
    if (!has[k]) continue;
    if (curve) {
      const PetscReal sg = Dot(t, e) < 0 ? -1 : 1;
      for (int d = 0; d < 3; d++) T[k][d] = sg * le * t[d] / lt;
    } else {
      const PetscReal en = Dot(e, n);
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
static PetscBool KeyFirst(const SubdivKey *keys, PetscInt i) { return (PetscBool)(i == 0 || SubdivKeyCompare(&keys[i - 1], &keys[i])); }
static PetscBool KeyAlone(const SubdivKey *keys, PetscInt nh, PetscInt i) { return (PetscBool)(KeyFirst(keys, i) && (i + 1 == nh || SubdivKeyCompare(&keys[i], &keys[i + 1]))); }

static PetscErrorCode HermiteFramesCreate(const RM *r, const SubdivKey *keys, PetscInt nh, HermiteFrames *H)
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
    const PetscInt h = keys[i].h;
    PetscReal      pa[3], pb[3];
    if (!KeyAlone(keys, nh, i)) continue;
    RMCorner(r, h, NULL, pa);
    RMCorner(r, HNext(h), NULL, pb);
    HermiteAddCurveEdge(H, r->fv[h], r->fv[HNext(h)], pa, pb);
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
    if (H->ncurve[v] == 2 && Dot(t, u) < 1 + PetscCosReal(PETSC_PI / 3)) H->ncurve[v] = 0; /* t.u1 = 1 + cos(turn) */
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
  SubdivKey       *keys;
  PetscInt        *mid, ne = 0, nvn;
  HermiteFrames    H = {0};

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(s, sizeof(*s)));
  for (int d = 0; d < 3; d++) {
    s->L[d]   = L[d];
    s->per[d] = per[d];
  }
  PetscCall(PetscMalloc1(nh + 1, &keys));
  PetscCall(PetscMalloc1(nh + 1, &mid));
  for (PetscInt h = 0; h < nh; h++) {
    const PetscInt hn = HNext(h);
    PetscInt       a = fv[h], b = fv[hn];
    int            w[3], sgn = 0, flip;
    for (int d = 0; d < 3; d++) {
      w[d] = fo[3 * hn + d] - fo[3 * h + d];
      if (!sgn && w[d]) sgn = w[d] > 0 ? 1 : -1;
    }
    flip      = a > b || (a == b && sgn < 0);
    keys[h].a = flip ? b : a;
    keys[h].b = flip ? a : b;
    for (int d = 0; d < 3; d++) keys[h].w[d] = flip ? -w[d] : w[d];
    keys[h].h = h;
  }
  qsort(keys, nh, sizeof(*keys), SubdivKeyCompareH);
  for (PetscInt i = 0; i < nh; i++) {
    if (i > 0 && SubdivKeyCompare(&keys[i - 1], &keys[i])) ne++;
    mid[keys[i].h] = nv + ne;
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
  }
  if (rule == ERM_REFINE_HERMITE) PetscCall(HermiteFramesCreate(r, keys, nh, &H));
  /* midpoint positions, from the first half-edge of each edge, wrapped into the cell */
  for (PetscInt i = 0; i < nh; i++) {
    const PetscInt h = keys[i].h, hn = HNext(h), e = mid[h];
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
    for (int d = 0; d < 3; d++) {
      PetscReal pm = 0.5 * (pa[d] + pb[d]) + off[d];
      if (per[d]) pm -= L[d] * PetscFloorReal(pm / L[d]);
      s->x[3 * e + d] = pm;
    }
    s->fixed[e] = (uint8_t)(r->fixed[fv[h]] && r->fixed[fv[hn]]);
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

static PetscErrorCode ErmMeshRefineSerial(ErmMesh m, ErmRefineRule rule, ErmMesh *refined)
{
  RM r, s;

  PetscFunctionBeginUser;
  PetscCall(RMCheckLayout(m));
  PetscCall(RMFromMesh(m, &r));
  PetscCall(RMRefine(&r, rule, &s));
  PetscCall(RMToMesh(&s, m, refined));
  PetscCall(RMDestroy(&r));
  PetscCall(RMDestroy(&s));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ parameters */

PetscErrorCode ErmRemeshParamsDefault(ErmRemeshParams *p)
{
  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(p, sizeof(*p)));
  p->flip            = PETSC_TRUE;
  p->flip_dihedral   = 30;
  p->split_length    = 1.6;
  p->collapse_length = 0.4;
  p->weed_area       = 0.05;
  p->smooth          = 2;
  p->smooth_step     = 0.5;
  p->max_passes      = 100;
  p->view            = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmRemeshParamsCheck(MPI_Comm comm, const ErmRemeshParams *p)
{
  PetscFunctionBeginUser;
  PetscCheck(p->flip_dihedral >= 0 && p->flip_dihedral <= 180, comm, PETSC_ERR_ARG_OUTOFRANGE, "-remesh_flip_dihedral must be an angle in degrees in [0, 180], not %g", (double)p->flip_dihedral);
  PetscCheck(p->split_length == 0 || p->split_length > 1, comm, PETSC_ERR_ARG_OUTOFRANGE, "-remesh_split_length must be 0 (off) or > 1 (relative to the mean edge length), not %g", (double)p->split_length);
  PetscCheck(p->collapse_length >= 0 && p->collapse_length < 1, comm, PETSC_ERR_ARG_OUTOFRANGE, "-remesh_collapse_length must be in [0, 1) (relative to the mean edge length; 0 is off), not %g", (double)p->collapse_length);
  PetscCheck(p->split_length == 0 || p->collapse_length < 0.5 * p->split_length, comm, PETSC_ERR_ARG_OUTOFRANGE, "-remesh_collapse_length %g must be less than half of -remesh_split_length %g, or the halves of a split edge would be collapsed again", (double)p->collapse_length, (double)p->split_length);
  PetscCheck(p->weed_area >= 0 && p->weed_area < 1, comm, PETSC_ERR_ARG_OUTOFRANGE, "-remesh_weed_area must be in [0, 1) (a fraction of the mean face area; 0 is off), not %g", (double)p->weed_area);
  PetscCheck(p->smooth >= 0, comm, PETSC_ERR_ARG_OUTOFRANGE, "-remesh_smooth must be a number of iterations >= 0, not %" PetscInt_FMT, p->smooth);
  PetscCheck(p->smooth_step > 0 && p->smooth_step <= 1, comm, PETSC_ERR_ARG_OUTOFRANGE, "-remesh_smooth_step must be in (0, 1], not %g", (double)p->smooth_step);
  PetscCheck(p->max_passes >= 1, comm, PETSC_ERR_ARG_OUTOFRANGE, "-remesh_max_passes must be >= 1, not %" PetscInt_FMT, p->max_passes);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRemeshSetFromOptions(MPI_Comm comm, ErmRemeshParams *p)
{
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, NULL, "Remeshing between relaxation cycles", "ErmMeshRemesh");
  PetscCall(PetscOptionsBool("-remesh_flip", "Flip edges until the mesh is Delaunay (opposite angles sum to at most pi)", "ErmMeshRemesh", p->flip, &p->flip, NULL));
  PetscCall(PetscOptionsReal("-remesh_flip_dihedral", "Do not flip an edge whose dihedral angle exceeds this (degrees): it would change the shape", "ErmMeshRemesh", p->flip_dihedral, &p->flip_dihedral, NULL));
  PetscCall(PetscOptionsReal("-remesh_split_length", "Split edges and tubule segments longer than this times the mean edge length (0: off)", "ErmMeshRemesh", p->split_length, &p->split_length, NULL));
  PetscCall(PetscOptionsReal("-remesh_collapse_length", "Collapse edges and tubule segments shorter than this times the mean edge length (0: off)", "ErmMeshRemesh", p->collapse_length, &p->collapse_length, NULL));
  PetscCall(PetscOptionsReal("-remesh_weed_area", "Collapse the shortest edge of faces smaller than this fraction of the mean face area (0: off)", "ErmMeshRemesh", p->weed_area, &p->weed_area, NULL));
  PetscCall(PetscOptionsInt("-remesh_smooth", "Tangential smoothing iterations (0: off)", "ErmMeshRemesh", p->smooth, &p->smooth, NULL));
  PetscCall(PetscOptionsReal("-remesh_smooth_step", "Fraction of the way to the smoothing target moved per iteration, in (0, 1]", "ErmMeshRemesh", p->smooth_step, &p->smooth_step, NULL));
  PetscCall(PetscOptionsInt("-remesh_max_passes", "Most batches of flips, splits or collapses per remesh", "ErmMeshRemesh", p->max_passes, &p->max_passes, NULL));
  PetscCall(PetscOptionsBool("-remesh_view", "Print what each remesh did", "ErmMeshRemesh", p->view, &p->view, NULL));
  PetscOptionsEnd();
  PetscCall(ErmRemeshParamsCheck(comm, p));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRemeshStatsView(const ErmRemeshStats *s, PetscViewer viewer)
{
  PetscFunctionBeginUser;
  PetscCall(PetscViewerASCIIPrintf(viewer, "Remesh: %" PetscInt_FMT " -> %" PetscInt_FMT " vertices, %" PetscInt_FMT " -> %" PetscInt_FMT " faces, %" PetscInt_FMT " -> %" PetscInt_FMT " segments in %.3g s\n", s->nv_before, s->nv_after, s->nf_before, s->nf_after, s->ns_before, s->ns_after, (double)s->seconds));
  PetscCall(PetscViewerASCIIPushTab(viewer));
  PetscCall(PetscViewerASCIIPrintf(viewer, "flips %" PetscInt_FMT " (%" PetscInt_FMT " non-Delaunay edges left: crease, fixed, existing edge or no improvement), splits %" PetscInt_FMT ", collapses %" PetscInt_FMT "\n", s->flips, s->flips_blocked, s->splits, s->collapses));
  PetscCall(PetscViewerASCIIPrintf(viewer, "refused: %" PetscInt_FMT " by topology (link condition, pinch, last edges of a loop or tube, invariants), %" PetscInt_FMT " by geometry (fold, fixed, too long)\n", s->refused_topology, s->refused_geometry));
  PetscCall(PetscViewerASCIIPrintf(viewer, "smoothing: %" PetscInt_FMT " vertices moved, max displacement %.3e, rms %.3e (mean edge length %.3e)\n", s->smoothed, (double)s->smooth_max_displacement, (double)s->smooth_rms_displacement, (double)s->mean_edge_length));
  PetscCall(PetscViewerASCIIPrintf(viewer, "minimum angle %.4g -> %.4g degrees\n", (double)s->min_angle_before, (double)s->min_angle_after));
  PetscCall(PetscViewerASCIIPopTab(viewer));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ remesh */

static PetscErrorCode RMFlipAll(RM *r, const PlanParams *pp, const Invariants *inv0, PetscInt max_passes, ErmRemeshStats *st)
{
  PetscFunctionBeginUser;
  for (PetscInt pass = 0; pass < max_passes; pass++) {
    Move    *mv;
    PetscInt n = 0, applied = 0, blocked = 0;
    PetscCall(RMPlanFlips(r, pp, &mv, &n, &blocked));
    st->flips_blocked = blocked;
    PetscCall(RMApplyBatch(r, inv0, mv, n, &applied, &st->refused_topology));
    PetscCall(PetscFree(mv));
    st->flips += applied;
    if (!applied) break;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmMeshRemeshSerial(ErmMesh m, const ErmRemeshParams *params, ErmMesh *out, ErmRemeshStats *stats)
{
  ErmRemeshParams p;
  ErmRemeshStats  st;
  RM              r;
  PlanParams      pp;
  Invariants      inv0;
  PetscBool       ok;
  const char     *why;
  PetscLogDouble  t0, t1;
  PetscReal       hmean, amean;
  PetscMPIInt     rank;

  PetscFunctionBeginUser;
  PetscCall(PetscTime(&t0));
  if (params) p = *params;
  else PetscCall(ErmRemeshParamsDefault(&p));
  PetscCall(ErmRemeshParamsCheck(m->comm, &p));
  PetscCall(RMCheckLayout(m));
  PetscCallMPI(MPI_Comm_rank(m->comm, &rank));
  PetscCall(PetscMemzero(&st, sizeof(st)));
  PetscCall(RMFromMesh(m, &r));
  PetscCall(RMBuild(&r, &ok, &why));
  PetscCheck(ok, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Remesh: the input mesh has %s", why);
  inv0         = r.inv;
  st.nv_before = r.nv;
  st.nf_before = r.nf;
  st.ns_before = r.ns;
  RMMeans(&r, &hmean, &amean);
  st.mean_edge_length = hmean;
  st.min_angle_before = RMMinAngle(&r);
  pp.flip             = p.flip;
  pp.cos_dihedral     = PetscCosReal(p.flip_dihedral * PETSC_PI / 180);
  pp.split            = p.split_length * hmean;
  pp.collapse         = p.collapse_length * hmean;
  pp.weed_area        = p.weed_area * amean;
  pp.cos_fold         = 0.5;                /* a collapse or smoothing step may turn a face by at most 60 degrees */
  pp.min_angle        = 20 * PETSC_PI / 180; /* a collapse may not make angles below this, unless they were */
  if (r.nv) {
    if (p.flip) {
      PlanParams pf = pp; /* the first flips may make long or short edges: the splits and collapses follow */
      pf.split = pf.collapse = 0;
      PetscCall(RMFlipAll(&r, &pf, &inv0, p.max_passes, &st));
    }
    if (p.split_length > 0)
      for (PetscInt pass = 0; pass < p.max_passes; pass++) {
        Move    *mv;
        PetscInt n = 0, applied = 0;
        PetscCall(RMPlanSplits(&r, &pp, &mv, &n));
        PetscCall(RMApplyBatch(&r, &inv0, mv, n, &applied, &st.refused_topology));
        PetscCall(PetscFree(mv));
        st.splits += applied;
        if (!applied) break;
      }
    if (p.collapse_length > 0 || p.weed_area > 0) {
      PetscInt rt = 0, rg = 0;
      for (PetscInt pass = 0; pass < p.max_passes; pass++) {
        Move    *mv;
        PetscInt n = 0, applied = 0;
        /* refusals are those of the last planning pass: the edges left outside the bounds */
        PetscCall(RMPlanCollapses(&r, &pp, &mv, &n, &rt, &rg));
        PetscCall(RMApplyBatch(&r, &inv0, mv, n, &applied, &st.refused_topology));
        PetscCall(PetscFree(mv));
        st.collapses += applied;
        if (!applied) break;
      }
      st.refused_topology += rt;
      st.refused_geometry += rg;
    }
    /* splits and collapses leave non-Delaunay edges behind: flip once more */
    if (p.flip && (st.splits || st.collapses)) PetscCall(RMFlipAll(&r, &pp, &inv0, p.max_passes, &st));
    if (p.smooth > 0) PetscCall(RMSmooth(&r, p.smooth, p.smooth_step, pp.cos_fold, &st.smooth_max_displacement, &st.smooth_rms_displacement, &st.smoothed));
  }
  st.min_angle_after = RMMinAngle(&r);
  st.nv_after        = r.nv;
  st.nf_after        = r.nf;
  st.ns_after        = r.ns;
  PetscCall(RMToMesh(&r, m, out));
  PetscCall(RMDestroy(&r));
  PetscCall(PetscTime(&t1));
  st.seconds = (PetscReal)(t1 - t0);
  /* rank 0 did the work: everyone reports its numbers */
  {
    PetscInt  iv[14] = {st.flips, st.flips_blocked, st.splits, st.collapses, st.refused_topology, st.refused_geometry, st.smoothed, st.nv_before, st.nv_after, st.nf_before, st.nf_after, st.ns_before, st.ns_after, 0};
    PetscReal rv[6]  = {st.smooth_max_displacement, st.smooth_rms_displacement, st.min_angle_before, st.min_angle_after, st.mean_edge_length, st.seconds};
    PetscCallMPI(MPI_Bcast(iv, 14, MPIU_INT, 0, m->comm));
    PetscCallMPI(MPI_Bcast(rv, 6, MPIU_REAL, 0, m->comm));
    st.flips                   = iv[0];
    st.flips_blocked           = iv[1];
    st.splits                  = iv[2];
    st.collapses               = iv[3];
    st.refused_topology        = iv[4];
    st.refused_geometry        = iv[5];
    st.smoothed                = iv[6];
    st.nv_before               = iv[7];
    st.nv_after                = iv[8];
    st.nf_before               = iv[9];
    st.nf_after                = iv[10];
    st.ns_before               = iv[11];
    st.ns_after                = iv[12];
    st.smooth_max_displacement = rv[0];
    st.smooth_rms_displacement = rv[1];
    st.min_angle_before        = rv[2];
    st.min_angle_after         = rv[3];
    st.mean_edge_length        = rv[4];
    st.seconds                 = rv[5];
  }
  if (p.view) {
    PetscViewer viewer;
    PetscCall(PetscViewerASCIIGetStdout(m->comm, &viewer));
    PetscCall(ErmRemeshStatsView(&st, viewer));
  }
  if (stats) *stats = st;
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

PetscErrorCode ErmMeshRemesh(ErmMesh m, const ErmRemeshParams *params, ErmMesh *out, ErmRemeshStats *stats)
{
  PetscFunctionBeginUser;
  if (m->distributed) {
    ErmMesh whole;
    PetscCall(ErmMeshGather(m, &whole));
    PetscCall(ErmMeshRemeshSerial(whole, params, out, stats));
    PetscCall(ErmMeshDestroy(&whole));
    PetscCall(ErmMeshDistribute(out));
  } else PetscCall(ErmMeshRemeshSerial(m, params, out, stats));
  PetscFunctionReturn(PETSC_SUCCESS);
}
