/* The working copy of a mesh that the remesher's moves act on: building it from an ErmMesh,
   growing, copying and compacting it, deriving its adjacency and invariants (RMBuild), and
   building the result through the mesh setters so the validator checks it. */
#include "remeshimpl.h"

PetscErrorCode RMEnsure(RM *r, PetscInt nv, PetscInt nf, PetscInt ns)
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

PetscErrorCode RMDestroy(RM *r)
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
PetscErrorCode RMCopyData(const RM *src, RM *dst)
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
PetscErrorCode RMCheckLayout(ErmMesh m)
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

PetscErrorCode RMFromMesh(ErmMesh m, RM *r)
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
PetscErrorCode RMCompact(RM *r)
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
PetscBool RMEdgeExists(const RM *r, PetscInt a, PetscInt b, const int w[3])
{
  EKey k;
  EKeyMake(a, b, w, 0, &k);
  return bsearch(&k, r->ekeys, r->nkeys, sizeof(EKey), EKeyCompare) ? PETSC_TRUE : PETSC_FALSE;
}

static void RMHalfedgeWrap(const RM *r, PetscInt h, int w[3])
{
  for (int d = 0; d < 3; d++) w[d] = r->fo[3 * HNext(h) + d] - r->fo[3 * h + d];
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
PetscErrorCode RMBuild(RM *r, PetscBool *ok, const char **why)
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


/* Outgoing half-edges of v in fan order (starting at the boundary one); returns the count, or -1 if more than max. */
PetscInt RMFan(const RM *r, PetscInt v, PetscInt he[], PetscInt max)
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

/* The ring of v: distinct (neighbour, lattice offset relative to v's own corner); -1 if too large. */
PetscInt RMRing(const RM *r, PetscInt v, PetscInt nb[], int no[][3])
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


/* ------------------------------------------------------------------ building the result */

PetscErrorCode RMToMesh(const RM *r, ErmMesh src, ErmMesh *out)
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
