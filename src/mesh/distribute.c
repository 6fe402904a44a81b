/* Partitioning with METIS, distribution with ghosts, and gathering back to rank 0.

   ErmMeshDistribute takes a mesh held on rank 0 (as readers, generators and remeshing build it),
   partitions the vertex adjacency graph with METIS_PartGraphKway, renumbers the vertices so each
   rank's are contiguous, and sends each rank its portion (meshimpl.h, "Distribution"). Global
   topology (chi, edges, loops) and vertex attributes are computed once on the whole mesh and
   shipped, since a portion cannot recount them. ErmMeshGather is the inverse, for writers and
   remeshing. */
#include <ermorph/private/meshimpl.h>
#include <metis.h>

const char *const ErmOrderings[] = {"natural", "metis", "ErmOrdering", "ERM_ORDERING_", NULL};

/* Vertex adjacency (faces and segments) of the whole mesh on rank 0, CSR without self loops. */
static PetscErrorCode ErmMeshAdjacency(ErmMesh m, idx_t **xadj, idx_t **adjncy)
{
  PetscInt *deg, *mark, n = m->nv;
  idx_t    *xa, *adj;

  PetscFunctionBeginUser;
  PetscCall(PetscCalloc2(n, &deg, n, &mark));
  PetscCall(PetscMalloc1(n + 1, &xa));
  /* upper bound per vertex: two per corner and one per segment end, deduplicated below */
  for (PetscInt h = 0; h < 3 * m->nf; h++) deg[m->fv[h]] += 2;
  for (PetscInt i = 0; i < 2 * m->ns; i++) deg[m->sv[i]] += 1;
  xa[0] = 0;
  for (PetscInt v = 0; v < n; v++) xa[v + 1] = xa[v] + (idx_t)deg[v];
  PetscCall(PetscMalloc1(xa[n] + 1, &adj));
  for (PetscInt v = 0; v < n; v++) deg[v] = 0;
#define ERM_ADD(a, b) \
  do { \
    if ((a) != (b)) adj[xa[a] + deg[a]++] = (idx_t)(b); \
  } while (0)
  for (PetscInt f = 0; f < m->nf; f++)
    for (int k = 0; k < 3; k++) {
      PetscInt a = m->fv[3 * f + k];
      ERM_ADD(a, m->fv[3 * f + (k + 1) % 3]);
      ERM_ADD(a, m->fv[3 * f + (k + 2) % 3]);
    }
  for (PetscInt s = 0; s < m->ns; s++) {
    ERM_ADD(m->sv[2 * s], m->sv[2 * s + 1]);
    ERM_ADD(m->sv[2 * s + 1], m->sv[2 * s]);
  }
#undef ERM_ADD
  /* deduplicate in place, compacting the rows */
  for (PetscInt v = 0; v < n; v++) mark[v] = -1;
  {
    idx_t w = 0;
    for (PetscInt v = 0; v < n; v++) {
      idx_t start = xa[v], end = xa[v] + (idx_t)deg[v];
      xa[v] = w;
      for (idx_t i = start; i < end; i++)
        if (mark[adj[i]] != v) {
          mark[adj[i]] = v;
          adj[w++]     = adj[i];
        }
    }
    xa[n] = w;
  }
  PetscCall(PetscFree2(deg, mark));
  *xadj   = xa;
  *adjncy = adj;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Renumber each part's vertices by METIS_NodeND of the part's own adjacency graph (nested
   dissection: separators last, so a Cholesky factorisation in this order fills little):
   newid[v] = start[part] + position of v in its part. */
static PetscErrorCode ErmMeshOrderParts(PetscInt n, const idx_t *xadj, const idx_t *adjncy, const PetscInt *ipart, PetscMPIInt nparts, const PetscInt *start, PetscInt *newid)
{
  PetscInt *loc, *cnt;
  idx_t    *sx, *sa, *perm, *iperm, options[METIS_NOPTIONS];

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc2(n + 1, &loc, nparts, &cnt));
  PetscCall(PetscMalloc4(n + 1, &sx, xadj[n] + 1, &sa, n + 1, &perm, n + 1, &iperm));
  for (PetscMPIInt r = 0; r < nparts; r++) cnt[r] = 0;
  for (PetscInt v = 0; v < n; v++) loc[v] = cnt[ipart[v]]++;
  METIS_SetDefaultOptions(options);
  options[METIS_OPTION_SEED]      = 7;
  options[METIS_OPTION_NUMBERING] = 0;
  for (PetscMPIInt r = 0; r < nparts; r++) {
    idx_t nv = (idx_t)cnt[r], k = 0, i = 0;
    int   status;
    if (!nv) continue;
    sx[0] = 0;
    for (PetscInt v = 0; v < n; v++) {
      if (ipart[v] != r) continue;
      for (idx_t a = xadj[v]; a < xadj[v + 1]; a++)
        if (ipart[adjncy[a]] == r) sa[k++] = (idx_t)loc[adjncy[a]];
      sx[++i] = k;
    }
    status = METIS_NodeND(&nv, sx, sa, NULL, options, perm, iperm);
    PetscCheck(status == METIS_OK, PETSC_COMM_SELF, PETSC_ERR_LIB, "METIS_NodeND failed (%d)", status);
    for (PetscInt v = 0; v < n; v++)
      if (ipart[v] == r) newid[v] = start[r] + (PetscInt)iperm[loc[v]];
  }
  PetscCall(PetscFree4(sx, sa, perm, iperm));
  PetscCall(PetscFree2(loc, cnt));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* What one rank receives. Vertex and element lists are in the new global numbering. */
typedef struct {
  PetscInt   nv, nv_owned, nv_complete, nf, nf_owned, ns, ns_owned;
  PetscInt  *gid;  /* nv global vertex numbers: owned, then neighbours, then the rest */
  PetscInt  *orig; /* nv numbers in the undistributed mesh */
  PetscInt  *forig, *sorig; /* nf faces', ns segments' numbers there (ErmMeshGather restores the order) */
  PetscReal *xyz;  /* 3 nv */
  uint8_t   *flags;
  PetscInt  *fv;   /* 3 nf, local numbers */
  ErmOffset *foff; /* 9 nf */
  PetscInt  *sv;   /* 2 ns, local numbers */
  ErmOffset *soff; /* 6 ns */
} ErmPortion;

static PetscErrorCode ErmPortionFree(ErmPortion *p)
{
  PetscFunctionBeginUser;
  PetscCall(ErmFreeArrays(&p->gid, &p->orig, &p->xyz, &p->flags, &p->fv, &p->foff, &p->sv, &p->soff, &p->forig, &p->sorig, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Build rank r's portion from the whole mesh m (old numbering) and the new numbering. */
static PetscErrorCode ErmPortionBuild(ErmMesh m, const PetscReal *x, const PetscInt *part, const PetscInt *newid, PetscInt r, PetscInt *level, PetscInt *local, ErmPortion *p)
{
  PetscInt n = m->nv;

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(p, sizeof(*p)));
  /* level: 0 owned, 1 adjacent to owned, 2 other corners of local elements, -1 not local */
  for (PetscInt v = 0; v < n; v++) level[v] = part[v] == r ? 0 : -1;
  for (PetscInt f = 0; f < m->nf; f++) {
    PetscBool own = PETSC_FALSE;
    for (int k = 0; k < 3; k++) own = own || level[m->fv[3 * f + k]] == 0;
    if (own)
      for (int k = 0; k < 3; k++)
        if (level[m->fv[3 * f + k]] < 0) level[m->fv[3 * f + k]] = 1;
  }
  for (PetscInt s = 0; s < m->ns; s++) {
    PetscInt a = m->sv[2 * s], b = m->sv[2 * s + 1];
    if (level[a] == 0 && level[b] < 0) level[b] = 1;
    if (level[b] == 0 && level[a] < 0) level[a] = 1;
  }
  /* local elements: those touching a vertex of level 0 or 1; their other corners are level 2 */
  for (PetscInt f = 0; f < m->nf; f++) {
    PetscBool near = PETSC_FALSE;
    for (int k = 0; k < 3; k++) near = near || (level[m->fv[3 * f + k]] == 0 || level[m->fv[3 * f + k]] == 1);
    if (!near) continue;
    for (int k = 0; k < 3; k++)
      if (level[m->fv[3 * f + k]] < 0) level[m->fv[3 * f + k]] = 2;
  }
  for (PetscInt s = 0; s < m->ns; s++) {
    PetscInt a = m->sv[2 * s], b = m->sv[2 * s + 1];
    PetscBool near = (level[a] == 0 || level[a] == 1 || level[b] == 0 || level[b] == 1) ? PETSC_TRUE : PETSC_FALSE;
    if (!near) continue;
    if (level[a] < 0) level[a] = 2;
    if (level[b] < 0) level[b] = 2;
  }
  /* local vertex order: by level, then by new global number */
  for (PetscInt v = 0; v < n; v++)
    if (level[v] >= 0) {
      p->nv++;
      if (level[v] == 0) p->nv_owned++;
      if (level[v] <= 1) p->nv_complete++;
    }
  PetscCall(PetscMalloc1(p->nv + 1, &p->gid));
  PetscCall(PetscMalloc1(p->nv + 1, &p->orig));
  {
    PetscInt c = 0;
    for (PetscInt lv = 0; lv <= 2; lv++) {
      PetscInt start = c;
      for (PetscInt v = 0; v < n; v++)
        if (level[v] == lv) p->gid[c++] = newid[v];
      PetscCall(PetscSortInt(c - start, p->gid + start));
    }
  }
  /* old vertex -> local number */
  {
    PetscInt *old_of_new;
    PetscCall(PetscMalloc1(n, &old_of_new));
    for (PetscInt v = 0; v < n; v++) old_of_new[newid[v]] = v;
    for (PetscInt v = 0; v < n; v++) local[v] = -1;
    for (PetscInt i = 0; i < p->nv; i++) local[old_of_new[p->gid[i]]] = i;
    PetscCall(PetscMalloc1(3 * p->nv + 1, &p->xyz));
    PetscCall(PetscMalloc1(p->nv + 1, &p->flags));
    for (PetscInt i = 0; i < p->nv; i++) {
      PetscInt v = old_of_new[p->gid[i]];
      p->orig[i] = v;
      for (int d = 0; d < 3; d++) p->xyz[3 * i + d] = x[3 * v + d];
      p->flags[i] = m->vflags[v];
    }
    PetscCall(PetscFree(old_of_new));
  }
  /* faces and segments: owned first (owner of the lowest new vertex number), then ghosts */
  for (int pass = 0; pass < 2; pass++) {
    PetscInt nf = 0, nfo = 0, ns = 0, nso = 0;
    for (int owned = 1; owned >= 0; owned--) {
      for (PetscInt f = 0; f < m->nf; f++) {
        PetscInt  lo = PETSC_MAX_INT, vlo = -1;
        PetscBool near = PETSC_FALSE;
        for (int k = 0; k < 3; k++) {
          PetscInt v = m->fv[3 * f + k];
          near       = near || level[v] == 0 || level[v] == 1;
          if (newid[v] < lo) lo = newid[v], vlo = v;
        }
        if (!near || (part[vlo] == r) != (PetscBool)owned) continue;
        if (pass) {
          for (int k = 0; k < 3; k++) p->fv[3 * nf + k] = local[m->fv[3 * f + k]];
          for (int k = 0; k < 9; k++) p->foff[9 * nf + k] = m->foff[9 * f + k];
          p->forig[nf] = f;
        }
        nf++;
        if (owned) nfo++;
      }
      for (PetscInt s = 0; s < m->ns; s++) {
        PetscInt  a = m->sv[2 * s], b = m->sv[2 * s + 1], vlo = newid[a] < newid[b] ? a : b;
        PetscBool near = (level[a] == 0 || level[a] == 1 || level[b] == 0 || level[b] == 1) ? PETSC_TRUE : PETSC_FALSE;
        if (!near || (part[vlo] == r) != (PetscBool)owned) continue;
        if (pass) {
          p->sv[2 * ns]     = local[a];
          p->sv[2 * ns + 1] = local[b];
          for (int k = 0; k < 6; k++) p->soff[6 * ns + k] = m->soff[6 * s + k];
          p->sorig[ns] = s;
        }
        ns++;
        if (owned) nso++;
      }
    }
    if (!pass) {
      p->nf       = nf;
      p->nf_owned = nfo;
      p->ns       = ns;
      p->ns_owned = nso;
      PetscCall(PetscMalloc1(3 * nf + 1, &p->fv));
      PetscCall(PetscMalloc1(9 * nf + 1, &p->foff));
      PetscCall(PetscMalloc1(2 * ns + 1, &p->sv));
      PetscCall(PetscMalloc1(6 * ns + 1, &p->soff));
      PetscCall(PetscMalloc1(nf + 1, &p->forig));
      PetscCall(PetscMalloc1(ns + 1, &p->sorig));
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

#define ERM_TAG 7411

static PetscErrorCode ErmPortionSend(MPI_Comm comm, PetscMPIInt to, const ErmPortion *p)
{
  PetscInt c[7] = {p->nv, p->nv_owned, p->nv_complete, p->nf, p->nf_owned, p->ns, p->ns_owned};

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Send(c, 7, MPIU_INT, to, ERM_TAG, comm));
  PetscCallMPI(MPI_Send(p->gid, p->nv, MPIU_INT, to, ERM_TAG, comm));
  PetscCallMPI(MPI_Send(p->orig, p->nv, MPIU_INT, to, ERM_TAG, comm));
  PetscCallMPI(MPI_Send(p->xyz, 3 * p->nv, MPIU_REAL, to, ERM_TAG, comm));
  PetscCallMPI(MPI_Send(p->flags, p->nv, MPI_UINT8_T, to, ERM_TAG, comm));
  PetscCallMPI(MPI_Send(p->fv, 3 * p->nf, MPIU_INT, to, ERM_TAG, comm));
  PetscCallMPI(MPI_Send(p->foff, 9 * p->nf, MPI_INT8_T, to, ERM_TAG, comm));
  PetscCallMPI(MPI_Send(p->sv, 2 * p->ns, MPIU_INT, to, ERM_TAG, comm));
  PetscCallMPI(MPI_Send(p->soff, 6 * p->ns, MPI_INT8_T, to, ERM_TAG, comm));
  PetscCallMPI(MPI_Send(p->forig, p->nf, MPIU_INT, to, ERM_TAG, comm));
  PetscCallMPI(MPI_Send(p->sorig, p->ns, MPIU_INT, to, ERM_TAG, comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmPortionRecv(MPI_Comm comm, ErmPortion *p)
{
  PetscInt c[7];

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(p, sizeof(*p)));
  PetscCallMPI(MPI_Recv(c, 7, MPIU_INT, 0, ERM_TAG, comm, MPI_STATUS_IGNORE));
  p->nv = c[0], p->nv_owned = c[1], p->nv_complete = c[2], p->nf = c[3], p->nf_owned = c[4], p->ns = c[5], p->ns_owned = c[6];
  PetscCall(PetscMalloc1(p->nv + 1, &p->gid));
  PetscCall(PetscMalloc1(p->nv + 1, &p->orig));
  PetscCall(PetscMalloc1(3 * p->nv + 1, &p->xyz));
    PetscCall(PetscMalloc1(p->nv + 1, &p->flags));
  PetscCall(PetscMalloc1(3 * p->nf + 1, &p->fv));
  PetscCall(PetscMalloc1(9 * p->nf + 1, &p->foff));
  PetscCall(PetscMalloc1(2 * p->ns + 1, &p->sv));
  PetscCall(PetscMalloc1(6 * p->ns + 1, &p->soff));
  PetscCall(PetscMalloc1(p->nf + 1, &p->forig));
  PetscCall(PetscMalloc1(p->ns + 1, &p->sorig));
  PetscCallMPI(MPI_Recv(p->gid, p->nv, MPIU_INT, 0, ERM_TAG, comm, MPI_STATUS_IGNORE));
  PetscCallMPI(MPI_Recv(p->orig, p->nv, MPIU_INT, 0, ERM_TAG, comm, MPI_STATUS_IGNORE));
  PetscCallMPI(MPI_Recv(p->xyz, 3 * p->nv, MPIU_REAL, 0, ERM_TAG, comm, MPI_STATUS_IGNORE));
  PetscCallMPI(MPI_Recv(p->flags, p->nv, MPI_UINT8_T, 0, ERM_TAG, comm, MPI_STATUS_IGNORE));
  PetscCallMPI(MPI_Recv(p->fv, 3 * p->nf, MPIU_INT, 0, ERM_TAG, comm, MPI_STATUS_IGNORE));
  PetscCallMPI(MPI_Recv(p->foff, 9 * p->nf, MPI_INT8_T, 0, ERM_TAG, comm, MPI_STATUS_IGNORE));
  PetscCallMPI(MPI_Recv(p->sv, 2 * p->ns, MPIU_INT, 0, ERM_TAG, comm, MPI_STATUS_IGNORE));
  PetscCallMPI(MPI_Recv(p->soff, 6 * p->ns, MPI_INT8_T, 0, ERM_TAG, comm, MPI_STATUS_IGNORE));
  PetscCallMPI(MPI_Recv(p->forig, p->nf, MPIU_INT, 0, ERM_TAG, comm, MPI_STATUS_IGNORE));
  PetscCallMPI(MPI_Recv(p->sorig, p->ns, MPIU_INT, 0, ERM_TAG, comm, MPI_STATUS_IGNORE));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The local mesh of one rank from its portion and the global topology of the whole mesh. */
static PetscErrorCode ErmMeshFromPortion(MPI_Comm comm, ErmPortion *p, const ErmMesh whole, const PetscInt glob[7], const PetscReal cellvol[8], ErmMesh *mesh)
{
  ErmMesh   m;
  char      msg[256];
  PetscBool bad;
  IS        is;

  PetscFunctionBeginUser;
  (void)whole;
  PetscCall(ErmMeshCreate(comm, &m));
  for (int d = 0; d < 3; d++) {
    m->L[d]        = cellvol[d];
    m->periodic[d] = cellvol[3 + d] != 0 ? PETSC_TRUE : PETSC_FALSE;
  }
  m->has_target_volume = cellvol[6] != 0 ? PETSC_TRUE : PETSC_FALSE;
  m->target_volume     = cellvol[7];
  m->nv                = p->nv;
  m->nv_owned          = p->nv_owned;
  m->nv_complete       = p->nv_complete;
  m->nf                = p->nf;
  m->nf_owned          = p->nf_owned;
  m->ns                = p->ns;
  m->ns_owned          = p->ns_owned;
  m->fv                = p->fv;
  m->foff              = p->foff;
  m->sv                = p->sv;
  m->soff              = p->soff;
  m->forig             = p->forig;
  m->sorig             = p->sorig;
  p->fv = NULL, p->foff = NULL, p->sv = NULL, p->soff = NULL, p->forig = NULL, p->sorig = NULL;
  PetscCall(PetscMalloc1(m->nv + 1, &m->vflags));
  PetscCall(PetscArraycpy(m->vflags, p->flags, m->nv));
  PetscCall(PetscMalloc1(m->nv + 1, &m->vorig));
  PetscCall(PetscArraycpy(m->vorig, p->orig, m->nv));
  /* the local half-edges; stars are complete for owned vertices and their neighbours */
  PetscCall(ErmMeshBuildEdges(m, msg, sizeof(msg), &bad));
  PetscCheck(!bad, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Distributed portion: %s", msg);
  PetscCall(ErmMeshBuildVertexFans(m, msg, sizeof(msg), &bad));
  PetscCheck(!bad, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Distributed portion: %s", msg);
  m->distributed = PETSC_TRUE;
  PetscCall(ErmMeshSetGlobalCounts(m, glob));
  PetscCheck(m->nv_owned == 0 || p->gid[0] == m->vstart, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Owned vertices are not contiguous in the new numbering");

  PetscCall(ErmMeshCreateCoordinates(m, p->xyz));
  PetscCall(VecCreateSeq(PETSC_COMM_SELF, 3 * m->nv, &m->Xl));
  PetscCall(VecSetBlockSize(m->Xl, 3));
  PetscCall(ISCreateBlock(PETSC_COMM_SELF, 3, m->nv, p->gid, PETSC_COPY_VALUES, &is));
  PetscCall(VecScatterCreate(m->X, is, m->Xl, NULL, &m->g2l));
  PetscCall(ISDestroy(&is));
  m->xl_state = -1;
  PetscCall(ISLocalToGlobalMappingCreate(comm, 3, m->nv, p->gid, PETSC_COPY_VALUES, &m->ltog));
  m->setup = PETSC_TRUE;
  *mesh    = m;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Bodies, wires and the vertex tags (looked up by each local vertex's number in the whole mesh). */
static PetscErrorCode ErmMeshDistributeTags(ErmMesh whole, ErmMesh dist)
{
  PetscMPIInt   rank;
  PetscInt      has, nv = whole->nv_global;
  ErmVertexTag *all;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(whole->comm, &rank));
  PetscCall(ErmMeshCopyBodiesAndWires(whole, dist));
  has = whole->vtag ? 1 : 0;
  PetscCallMPI(MPI_Bcast(&has, 1, MPIU_INT, 0, whole->comm));
  if (!has) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscMalloc1(nv + 1, &all));
  if (rank == 0) PetscCall(PetscArraycpy(all, whole->vtag, nv));
  PetscCallMPI(MPI_Bcast(all, (PetscMPIInt)(nv * sizeof(ErmVertexTag)), MPI_BYTE, 0, whole->comm));
  PetscCall(PetscMalloc1(dist->nv + 1, &dist->vtag));
  for (PetscInt v = 0; v < dist->nv; v++) dist->vtag[v] = all[dist->vorig[v]];
  PetscCall(PetscFree(all));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshDistribute(ErmMesh *mesh)
{
  ErmMesh     m = *mesh, dist = NULL;
  MPI_Comm    comm = m->comm;
  PetscMPIInt size, rank;
  PetscInt    glob[7] = {m->nv_global, m->nf_global, m->ns_global, m->ne_global, m->nbe_global, m->nloops_global, m->chi_global};
  PetscReal   cellvol[8];
  ErmPortion  mine;
  PetscInt    edgecut = 0, maxpart = 0;
  ErmOrdering ordering = ERM_ORDERING_NATURAL;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscOptionsBegin(comm, NULL, "Mesh distribution", "ErmMeshDistribute");
  PetscCall(PetscOptionsEnum("-ordering", "Vertex order within each rank: natural (as built, parts in METIS partition order) or metis (METIS_NodeND nested dissection of each part: less fill in factorisations that keep the matrix order, docs/benchmarks.md)", "ErmMeshDistribute", ErmOrderings, (PetscEnum)ordering, (PetscEnum *)&ordering, NULL));
  PetscOptionsEnd();
  /* one rank keeps the mesh as built unless it is to be reordered */
  if ((size == 1 && ordering == ERM_ORDERING_NATURAL) || m->distributed) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCheck(m->setup, comm, PETSC_ERR_ARG_WRONGSTATE, "Call ErmMeshSetUp first");
  PetscCheck(rank == 0 ? m->nv_owned == m->nv_global : m->nv_owned == 0, PETSC_COMM_SELF, PETSC_ERR_ARG_WRONG, "ErmMeshDistribute needs the whole mesh on rank 0");
  for (int d = 0; d < 3; d++) {
    cellvol[d]     = m->L[d];
    cellvol[3 + d] = m->periodic[d] ? 1 : 0;
  }
  cellvol[6] = m->has_target_volume ? 1 : 0;
  cellvol[7] = m->target_volume;
  PetscCallMPI(MPI_Bcast(cellvol, 8, MPIU_REAL, 0, comm));
  if (rank == 0) {
    idx_t           *xadj = NULL, *adjncy = NULL, nvtxs = (idx_t)m->nv, ncon = 1, nparts = (idx_t)size, objval = 0, *part, options[METIS_NOPTIONS];
    PetscInt        *ipart, *newid, *count, *start, *level, *local;
    const PetscReal *x;
    int              status;

    PetscCall(ErmMeshAdjacency(m, &xadj, &adjncy));
    PetscCall(PetscMalloc1(m->nv + 1, &part));
    METIS_SetDefaultOptions(options);
    options[METIS_OPTION_SEED]    = 7; /* the same partition on every run */
    options[METIS_OPTION_NUMBERING] = 0;
    /* one part needs no partitioner (and METIS_PartGraphKway divides by zero with nparts = 1) */
    status = m->nv >= size && size > 1 ? METIS_PartGraphKway(&nvtxs, &ncon, xadj, adjncy, NULL, NULL, NULL, &nparts, NULL, NULL, options, &objval, part) : METIS_OK;
    PetscCheck(status == METIS_OK, PETSC_COMM_SELF, PETSC_ERR_LIB, "METIS_PartGraphKway failed (%d)", status);
    if (m->nv < size || size == 1)
      for (PetscInt v = 0; v < m->nv; v++) part[v] = size == 1 ? 0 : (idx_t)v;
    PetscCall(PetscMalloc6(m->nv + 1, &ipart, m->nv + 1, &newid, size, &count, size + 1, &start, m->nv + 1, &level, m->nv + 1, &local));
    for (PetscMPIInt r = 0; r < size; r++) count[r] = 0;
    for (PetscInt v = 0; v < m->nv; v++) count[ipart[v] = part[v]]++;
    start[0] = 0;
    for (PetscMPIInt r = 0; r < size; r++) {
      start[r + 1] = start[r] + count[r];
      maxpart      = PetscMax(maxpart, count[r]);
      count[r]     = 0;
    }
    if (ordering == ERM_ORDERING_METIS) PetscCall(ErmMeshOrderParts(m->nv, xadj, adjncy, ipart, size, start, newid));
    else
      for (PetscInt v = 0; v < m->nv; v++) newid[v] = start[ipart[v]] + count[ipart[v]]++;
    edgecut = (PetscInt)objval;
    PetscCall(ErmMeshGetLocalCoordinates(m, &x));
    for (PetscMPIInt r = size - 1; r >= 0; r--) {
      ErmPortion p;
      PetscCall(ErmPortionBuild(m, x, ipart, newid, r, level, local, &p));
      if (r) {
        PetscCall(ErmPortionSend(comm, r, &p));
        PetscCall(ErmPortionFree(&p));
      } else mine = p;
    }
    PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
    PetscCall(PetscFree6(ipart, newid, count, start, level, local));
    PetscCall(ErmFreeArrays(&part, &xadj, &adjncy, NULL));
  } else PetscCall(ErmPortionRecv(comm, &mine));
  PetscCallMPI(MPI_Bcast(glob, 7, MPIU_INT, 0, comm));
  PetscCall(ErmMeshFromPortion(comm, &mine, m, glob, cellvol, &dist));
  PetscCall(ErmPortionFree(&mine));
  PetscCall(ErmMeshDistributeTags(m, dist));
  PetscCallMPI(MPI_Bcast(&edgecut, 1, MPIU_INT, 0, comm));
  PetscCallMPI(MPI_Bcast(&maxpart, 1, MPIU_INT, 0, comm));
  dist->edgecut = edgecut;
  dist->maxpart = maxpart;
  PetscCall(ErmMeshDestroy(mesh));
  *mesh = dist;
  PetscCall(ErmMeshPartitionViewFromOptions(dist, "-partition_view"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Gather n elements of k vertices (global numbers) and their 3k offsets per rank to rank 0. */
/* Gather the k-vertex elements (v, o) of every rank: to rank 0 (others get nothing), or to every
   rank when all is true. */
static PetscErrorCode ErmGatherElements(MPI_Comm comm, PetscBool all, int k, PetscInt n, const PetscInt *v, const ErmOffset *o, PetscInt *ntot, PetscInt **allv, ErmOffset **allo)
{
  PetscMPIInt size, rank, nn = (PetscMPIInt)n, *cnt = NULL, *disp = NULL, *cnt3 = NULL, *disp3 = NULL;
  PetscBool   root;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  root  = all || rank == 0 ? PETSC_TRUE : PETSC_FALSE;
  *ntot = 0;
  *allv = NULL;
  *allo = NULL;
  if (root) PetscCall(PetscMalloc4(size, &cnt, size + 1, &disp, size, &cnt3, size + 1, &disp3));
  if (all) PetscCallMPI(MPI_Allgather(&nn, 1, MPI_INT, cnt, 1, MPI_INT, comm));
  else PetscCallMPI(MPI_Gather(&nn, 1, MPI_INT, cnt, 1, MPI_INT, 0, comm));
  if (root) {
    disp[0] = disp3[0] = 0;
    for (PetscMPIInt r = 0; r < size; r++) {
      cnt3[r]      = 3 * k * cnt[r];
      cnt[r]       = k * cnt[r];
      disp[r + 1]  = disp[r] + cnt[r];
      disp3[r + 1] = disp3[r] + cnt3[r];
    }
    *ntot = disp[size] / k;
    PetscCall(PetscMalloc1(disp[size] + 1, allv));
    PetscCall(PetscMalloc1(disp3[size] + 1, allo));
  }
  if (all) {
    PetscCallMPI(MPI_Allgatherv(v, k * nn, MPIU_INT, *allv, cnt, disp, MPIU_INT, comm));
    PetscCallMPI(MPI_Allgatherv(o, 3 * k * nn, MPI_INT8_T, *allo, cnt3, disp3, MPI_INT8_T, comm));
  } else {
    PetscCallMPI(MPI_Gatherv(v, k * nn, MPIU_INT, *allv, cnt, disp, MPIU_INT, 0, comm));
    PetscCallMPI(MPI_Gatherv(o, 3 * k * nn, MPI_INT8_T, *allo, cnt3, disp3, MPI_INT8_T, 0, comm));
  }
  if (root) PetscCall(PetscFree4(cnt, disp, cnt3, disp3));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Rank 0's gathered elements (k vertices, 3k offsets each) back in their order before
   distribution, from each rank's numbers orig[] of its n owned ones: the order is round-off in
   every sum over faces and the tie-break of the remesher's and the coarsening's plans. */
static PetscErrorCode ErmGatherReorder(MPI_Comm comm, PetscInt n, const PetscInt orig[], int k, PetscInt ntot, PetscInt v[], ErmOffset o[])
{
  PetscMPIInt size, rank, nn = (PetscMPIInt)n, *cnt = NULL, *disp = NULL;
  PetscInt   *all = NULL, *tv = NULL;
  ErmOffset  *to  = NULL;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) PetscCall(PetscMalloc2(size, &cnt, size + 1, &disp));
  PetscCallMPI(MPI_Gather(&nn, 1, MPI_INT, cnt, 1, MPI_INT, 0, comm));
  if (rank == 0) {
    disp[0] = 0;
    for (PetscMPIInt r = 0; r < size; r++) disp[r + 1] = disp[r] + cnt[r];
    PetscCall(PetscMalloc3(ntot + 1, &all, k * ntot + 1, &tv, 3 * k * ntot + 1, &to));
  }
  PetscCallMPI(MPI_Gatherv(orig, nn, MPIU_INT, all, cnt, disp, MPIU_INT, 0, comm));
  if (rank == 0) {
    for (PetscInt i = 0; i < ntot; i++) {
      PetscCheck(all[i] >= 0 && all[i] < ntot, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Gather: element %" PetscInt_FMT " has number %" PetscInt_FMT " before distribution, outside [0, %" PetscInt_FMT ")", i, all[i], ntot);
      PetscCall(PetscArraycpy(tv + k * all[i], v + k * i, k));
      PetscCall(PetscArraycpy(to + 3 * k * all[i], o + 3 * k * i, 3 * k));
    }
    PetscCall(PetscArraycpy(v, tv, k * ntot));
    PetscCall(PetscArraycpy(o, to, 3 * k * ntot));
    PetscCall(PetscFree3(all, tv, to));
    PetscCall(PetscFree2(cnt, disp));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshGetAllFaces(ErmMesh m, PetscInt *nf, PetscInt **fv, ErmOffset **foff)
{
  PetscInt *gfv;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(3 * m->nf_owned + 1, &gfv));
  PetscCall(ISLocalToGlobalMappingApplyBlock(m->ltog, 3 * m->nf_owned, m->fv, gfv));
  PetscCall(ErmGatherElements(m->comm, PETSC_TRUE, 3, m->nf_owned, gfv, m->foff, nf, fv, foff));
  PetscCall(PetscFree(gfv));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshCheckDistributed(ErmMesh m, const char caller[])
{
  PetscMPIInt size;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_size(m->comm, &size));
  PetscCheck(size == 1 || m->distributed, m->comm, PETSC_ERR_ARG_WRONGSTATE, "%s: the mesh is held undistributed on %d ranks; call ErmMeshDistribute first (as ErmScene does)", caller, size);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The whole mesh on rank 0, in the vertex numbering it had before distribution, set up and
   validated; other ranks hold empty portions. A new mesh: the input is not changed.
   serial: the faces and segments in their order before distribution too, so serial work on it
   sees exactly what a serial run sees (else rank by rank; see ErmMeshGatherSerial).
   self: the whole mesh on PETSC_COMM_SELF of rank 0 (NULL elsewhere), for serial work that the
   other ranks wait for; else on m's communicator, empty portions on the other ranks */
static PetscErrorCode ErmMeshGatherOn(ErmMesh m, PetscBool serial, PetscBool self, ErmMesh *whole)
{
  MPI_Comm     comm = m->comm;
  PetscMPIInt  size, rank, n = (PetscMPIInt)m->nv_owned, *cnt = NULL, *disp = NULL;
  PetscInt    *gfv, *gsv, *orig, *allorig = NULL, nv = 0, nf = 0, ns = 0;
  PetscReal   *xyz = NULL;
  PetscBool   *fixed = NULL;
  uint8_t     *allflags = NULL;
  ErmVertexTag *alltag = NULL, *tag = NULL;
  PetscInt    *allfv = NULL, *allsv = NULL;
  ErmOffset   *allfo = NULL, *allso = NULL;
  Vec          Xall;
  VecScatter   toall;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCall(PetscMalloc3(3 * m->nf_owned + 1, &gfv, 2 * m->ns_owned + 1, &gsv, m->nv_owned + 1, &orig));
  PetscCall(ISLocalToGlobalMappingApplyBlock(m->ltog, 3 * m->nf_owned, m->fv, gfv));
  PetscCall(ISLocalToGlobalMappingApplyBlock(m->ltog, 2 * m->ns_owned, m->sv, gsv));
  PetscCall(ErmMeshGetOriginalNumbers(m, orig));
  PetscCall(VecScatterCreateToZero(m->X, &toall, &Xall));
  PetscCall(VecScatterBegin(toall, m->X, Xall, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecScatterEnd(toall, m->X, Xall, INSERT_VALUES, SCATTER_FORWARD));
  if (rank == 0) PetscCall(PetscMalloc2(size, &cnt, size + 1, &disp));
  PetscCallMPI(MPI_Gather(&n, 1, MPI_INT, cnt, 1, MPI_INT, 0, comm));
  if (rank == 0) {
    disp[0] = 0;
    for (PetscMPIInt r = 0; r < size; r++) disp[r + 1] = disp[r] + cnt[r];
    nv = disp[size];
    PetscCall(PetscMalloc4(nv + 1, &allflags, nv + 1, &allorig, 3 * nv + 1, &xyz, nv + 1, &fixed));
  }
  PetscCallMPI(MPI_Gatherv(m->vflags, n, MPI_UINT8_T, allflags, cnt, disp, MPI_UINT8_T, 0, comm));
  PetscCallMPI(MPI_Gatherv(orig, n, MPIU_INT, allorig, cnt, disp, MPIU_INT, 0, comm));
  {
    PetscInt has = m->vtag ? 1 : 0, ghas;
    PetscCall(MPIU_Allreduce(&has, &ghas, 1, MPIU_INT, MPI_MAX, comm));
    if (ghas) {
      const PetscMPIInt sz = (PetscMPIInt)sizeof(ErmVertexTag);
      PetscMPIInt      *bcnt = NULL, *bdisp = NULL;
      if (rank == 0) {
        PetscCall(PetscMalloc3(nv + 1, &alltag, size, &bcnt, size, &bdisp));
        for (PetscMPIInt r = 0; r < size; r++) bcnt[r] = sz * cnt[r], bdisp[r] = sz * disp[r];
      }
      PetscCallMPI(MPI_Gatherv(m->vtag, sz * n, MPI_BYTE, alltag, bcnt, bdisp, MPI_BYTE, 0, comm));
      if (rank == 0) {
        PetscCall(PetscMalloc1(nv + 1, &tag));
        for (PetscInt i = 0; i < nv; i++) tag[allorig[i]] = alltag[i];
        PetscCall(PetscFree3(alltag, bcnt, bdisp));
      } else PetscCall(PetscMalloc1(1, &tag));
    }
  }
  PetscCall(ErmGatherElements(comm, PETSC_FALSE, 3, m->nf_owned, gfv, m->foff, &nf, &allfv, &allfo));
  PetscCall(ErmGatherElements(comm, PETSC_FALSE, 2, m->ns_owned, gsv, m->soff, &ns, &allsv, &allso));
  if (serial && m->distributed) {
    PetscCall(ErmGatherReorder(comm, m->nf_owned, m->forig, 3, nf, allfv, allfo));
    PetscCall(ErmGatherReorder(comm, m->ns_owned, m->sorig, 2, ns, allsv, allso));
  }
  if (rank == 0) {
    /* position i of the gathered arrays is global vertex i; it goes back to allorig[i] */
    const PetscScalar *xa;
    PetscCall(VecGetArrayRead(Xall, &xa));
    for (PetscInt i = 0; i < nv; i++) {
      for (int d = 0; d < 3; d++) xyz[3 * allorig[i] + d] = xa[3 * i + d];
      fixed[allorig[i]] = (allflags[i] & ERM_VERTEX_FIXED) ? PETSC_TRUE : PETSC_FALSE;
    }
    PetscCall(VecRestoreArrayRead(Xall, &xa));
    for (PetscInt i = 0; i < 3 * nf; i++) allfv[i] = allorig[allfv[i]];
    for (PetscInt i = 0; i < 2 * ns; i++) allsv[i] = allorig[allsv[i]];
  }
  *whole = NULL;
  if (!self || rank == 0) {
    PetscCall(ErmMeshCreate(self ? PETSC_COMM_SELF : comm, whole));
    PetscCall(ErmMeshSetCell(*whole, m->L, m->periodic));
    PetscCall(ErmMeshSetVertices(*whole, nv, xyz, fixed));
    PetscCall(ErmMeshSetFaces(*whole, nf, allfv, allfo));
    PetscCall(ErmMeshSetSegments(*whole, ns, allsv, allso));
    PetscCall(ErmMeshSetTargetVolume(*whole, m->has_target_volume, m->target_volume));
    PetscCall(ErmMeshSetVertexTags(*whole, tag));
    PetscCall(ErmMeshCopyBodiesAndWires(m, *whole));
    PetscCall(ErmMeshSetUp(*whole));
  }
  PetscCall(PetscFree(tag));
  if (rank == 0) {
    PetscCall(PetscFree4(allflags, allorig, xyz, fixed));
    PetscCall(PetscFree2(cnt, disp));
  }
  PetscCall(ErmFreeArrays(&allfv, &allsv, &allfo, &allso, NULL));
  PetscCall(VecScatterDestroy(&toall));
  PetscCall(VecDestroy(&Xall));
  PetscCall(PetscFree3(gfv, gsv, orig));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshGather(ErmMesh m, ErmMesh *whole)
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshGatherOn(m, PETSC_FALSE, PETSC_FALSE, whole));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshGatherSerial(ErmMesh m, PetscBool self, ErmMesh *whole)
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshGatherOn(m, PETSC_TRUE, self, whole));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshPartitionView(ErmMesh m, PetscViewer viewer)
{
  PetscMPIInt size;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_size(m->comm, &size));
  if (!m->distributed) {
    PetscCall(PetscViewerASCIIPrintf(viewer, "ErmMesh partition: not distributed (%d rank%s)\n", size, size > 1 ? "s" : ""));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(PetscViewerASCIIPrintf(viewer, "ErmMesh partition (METIS k-way) over %d ranks: edge cut %" PetscInt_FMT " of %" PetscInt_FMT " edges, balance %.3f (largest part / mean)\n", size, m->edgecut, m->ne_global + m->ns_global, (double)(m->maxpart * size) / (double)m->nv_global));
  PetscCall(PetscViewerASCIIPushSynchronized(viewer));
  PetscCall(PetscViewerASCIISynchronizedPrintf(viewer, "  owned %" PetscInt_FMT " vertices, %" PetscInt_FMT " faces, %" PetscInt_FMT " segments; ghosts %" PetscInt_FMT " vertices, %" PetscInt_FMT " faces\n", m->nv_owned, m->nf_owned, m->ns_owned, m->nv - m->nv_owned, m->nf - m->nf_owned));
  PetscCall(PetscViewerFlush(viewer));
  PetscCall(PetscViewerASCIIPopSynchronized(viewer));
  PetscFunctionReturn(PETSC_SUCCESS);
}


PetscErrorCode ErmMeshGetOriginalNumbers(ErmMesh m, PetscInt orig[])
{
  PetscFunctionBeginUser;
  for (PetscInt v = 0; v < m->nv_owned; v++) orig[v] = m->vorig ? m->vorig[v] : m->vstart + v;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshPartitionViewFromOptions(ErmMesh m, const char name[])
{
  PetscFunctionBeginUser;
  PetscCall(ErmViewFromOptions(m->comm, name, (PetscErrorCode(*)(void *, PetscViewer))(void (*)(void))ErmMeshPartitionView, m));
  PetscFunctionReturn(PETSC_SUCCESS);
}
