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
    if (r->tagged) {
      ErmVertexTag *t;
      PetscCall(PetscMalloc1(c, &t));
      if (r->nv) PetscCall(PetscArraycpy(t, r->tag, r->nv));
      PetscCall(PetscFree(r->tag));
      r->tag = t;
    }
    if (r->tracked) {
      PetscInt *id;
      PetscCall(PetscMalloc1(c, &id));
      if (r->nv) PetscCall(PetscArraycpy(id, r->id, r->nv));
      PetscCall(PetscFree(r->id));
      r->id = id;
    }
    PetscCall(PetscMalloc1(3 * c, &x));
    PetscCall(PetscCalloc1(c, &fx));
    PetscCall(PetscCalloc1(c, &dd));
    if (r->nv) {
      PetscCall(PetscArraycpy(x, r->x, 3 * r->nv));
      PetscCall(PetscArraycpy(fx, r->fixed, r->nv));
      PetscCall(PetscArraycpy(dd, r->dead, r->nv));
    }
    PetscCall(ErmFreeArrays(&r->x, &r->fixed, &r->dead, NULL));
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
  PetscCall(ErmFreeArrays(&r->twin, &r->vhe, &r->hloop, &r->looplen, &r->flags, &r->sdeg, &r->troot, &r->tsegs, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode RMDestroy(RM *r)
{
  PetscFunctionBeginUser;
  PetscCall(RMFreeDerived(r));
  PetscCall(ErmFreeArrays(&r->x, &r->fixed, &r->dead, &r->tag, &r->id, &r->fv, &r->fo, &r->sv, &r->so, NULL));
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
  dst->wires = src->wires;
  if (src->tagged && !dst->tagged) {
    dst->tagged = PETSC_TRUE;
    PetscCall(PetscMalloc1(dst->cv + 1, &dst->tag));
  }
  if (src->tracked && !dst->tracked) {
    dst->tracked = PETSC_TRUE;
    PetscCall(PetscMalloc1(dst->cv + 1, &dst->id));
  }
  PetscCall(RMEnsure(dst, src->nv, src->nf, src->ns));
  dst->nv = src->nv;
  dst->nf = src->nf;
  dst->ns = src->ns;
  if (src->nv) {
    PetscCall(PetscArraycpy(dst->x, src->x, 3 * src->nv));
    PetscCall(PetscArraycpy(dst->fixed, src->fixed, src->nv));
    PetscCall(PetscArraycpy(dst->dead, src->dead, src->nv));
    if (src->tagged) PetscCall(PetscArraycpy(dst->tag, src->tag, src->nv));
    if (src->tracked) PetscCall(PetscArraycpy(dst->id, src->id, src->nv));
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
  r->tagged = (PetscBool)(m->vtag != NULL);
  r->wires  = m->wires;
  PetscCall(RMEnsure(r, m->nv, m->nf, m->ns));
  if (r->tagged && m->nv) PetscCall(PetscArraycpy(r->tag, m->vtag, m->nv));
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
    if (r->tagged) r->tag[nv] = r->tag[v];
    if (r->tracked) r->id[nv] = r->id[v];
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

static PetscInt UFind(PetscInt *p, PetscInt v)
{
  while (p[v] != v) {
    p[v] = p[p[v]];
    v    = p[v];
  }
  return v;
}

/* Validate the working copy as ErmMeshSetUp does, through a mesh that borrows its arrays, and
   derive twins, fans, flags, boundary loops, tubule components and the invariants; *ok is false
   (with the validator's message) when ErmMeshSetUp would refuse it. The copy must be compacted. */
PetscErrorCode RMBuild(RM *r, PetscBool *ok, char why[], size_t len)
{
  const PetscInt    nh = 3 * r->nf;
  struct _p_ErmMesh m;
  PetscBool         bad;
  PetscInt          ntv = 0;

  PetscFunctionBeginUser;
  *ok = PETSC_FALSE;
  PetscCall(RMFreeDerived(r));
  PetscCall(PetscMemzero(&m, sizeof(m)));
  m.comm = PETSC_COMM_SELF;
  for (int d = 0; d < 3; d++) {
    m.L[d]        = r->L[d];
    m.periodic[d] = r->per[d];
  }
  m.nv = m.nv_owned = m.nv_complete = r->nv;
  m.nf = m.nf_owned = r->nf;
  m.ns = m.ns_owned = r->ns;
  m.xyz_in          = r->x;
  m.fv              = r->fv;
  m.foff            = r->fo;
  m.sv              = r->sv;
  m.soff            = r->so;
  PetscCall(PetscMalloc1(r->nv + 1, &r->flags));
  for (PetscInt v = 0; v < r->nv; v++) r->flags[v] = r->fixed[v] ? ERM_VERTEX_FIXED : 0;
  m.vflags = r->flags;
  PetscCall(ErmMeshBuildTopology(&m, why, len, &bad));
  r->twin = m.he_twin;
  r->vhe  = m.v_he;
  PetscCall(PetscFree(m.he_edge));
  PetscCall(PetscFree(m.edge_he));
  if (bad) PetscFunctionReturn(PETSC_SUCCESS);
  /* tubule components: segment degrees and a union-find over the segments */
  PetscCall(PetscCalloc1(r->nv + 1, &r->sdeg));
  PetscCall(PetscMalloc1(r->nv + 1, &r->troot));
  PetscCall(PetscCalloc1(r->nv + 1, &r->tsegs));
  for (PetscInt v = 0; v < r->nv; v++) r->troot[v] = v;
  for (PetscInt s = 0; s < r->ns; s++) {
    const PetscInt a = r->sv[2 * s], b = r->sv[2 * s + 1], ra = UFind(r->troot, a), rb = UFind(r->troot, b);
    r->sdeg[a]++;
    r->sdeg[b]++;
    if (ra != rb) r->troot[ra] = rb;
  }
  for (PetscInt v = 0; v < r->nv; v++) r->troot[v] = UFind(r->troot, v);
  for (PetscInt s = 0; s < r->ns; s++) r->tsegs[r->troot[r->sv[2 * s]]]++;
  r->inv.ntubes = 0;
  for (PetscInt v = 0; v < r->nv; v++)
    if (r->sdeg[v]) {
      ntv++;
      if (r->troot[v] == v) r->inv.ntubes++;
    }
  /* boundary loops, labelled on their half-edges */
  PetscCall(PetscMalloc1(nh + 1, &r->hloop));
  for (PetscInt h = 0; h < nh; h++) r->hloop[h] = -1;
  r->inv.nloops = 0;
  for (PetscInt h = 0; h < nh; h++) {
    if (r->twin[h] >= 0 || r->hloop[h] >= 0) continue;
    for (PetscInt g = h; r->hloop[g] < 0; g = r->vhe[r->fv[ErmHalfedgeNext(g)]]) r->hloop[g] = r->inv.nloops;
    r->inv.nloops++;
  }
  PetscCall(PetscCalloc1(r->inv.nloops + 1, &r->looplen));
  for (PetscInt h = 0; h < nh; h++)
    if (r->twin[h] < 0) r->looplen[r->hloop[h]]++;
  r->inv.chi         = m.chi;
  r->inv.tube_cycles = r->ns - ntv + r->inv.ntubes;
  *ok                = PETSC_TRUE;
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
    PetscInt t = r->twin[ErmHalfedgePrev(h)];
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
    const PetscInt h = fan[i], c[2] = {ErmHalfedgeNext(h), ErmHalfedgePrev(h)};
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


/* Does the sheet edge a-b with lattice wrap w (from a to b) exist? (An overfull ring says yes.) */
PetscBool RMEdgeExists(const RM *r, PetscInt a, PetscInt b, const int w[3])
{
  PetscInt       nb[RM_MAXRING];
  int            no[RM_MAXRING][3];
  const PetscInt n = RMRing(r, a, nb, no);
  if (n < 0) return PETSC_TRUE;
  for (PetscInt i = 0; i < n; i++)
    if (nb[i] == b && no[i][0] == w[0] && no[i][1] == w[1] && no[i][2] == w[2]) return PETSC_TRUE;
  return PETSC_FALSE;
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
  PetscCall(ErmMeshCopyBodiesAndWires(src, m));
  if (r->tagged) {
    /* sliding wire vertices that a move took off their wire go back onto it */
    ErmVertexTag *tag;
    PetscCall(PetscMalloc1(r->nv + 1, &tag));
    if (r->nv) PetscCall(PetscArraycpy(tag, r->tag, r->nv));
    for (PetscInt v = 0; v < r->nv; v++)
      if (tag[v].wire >= 0 && !r->fixed[v]) {
        PetscCall(ErmWiresProject(r->wires, tag[v].wire, &r->x[3 * v], tag[v].param, &tag[v].param));
        PetscCall(ErmWiresEvaluate(r->wires, tag[v].wire, tag[v].param, &m->xyz_in[3 * v], NULL));
      }
    PetscCall(ErmMeshSetVertexTags(m, tag));
    PetscCall(PetscFree(tag));
  }
  PetscCall(ErmMeshSetUp(m));
  *out = m;
  PetscFunctionReturn(PETSC_SUCCESS);
}
