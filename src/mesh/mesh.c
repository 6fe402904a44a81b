/* ErmMesh: construction, validation and derived topology of periodic triangulated membranes. */
#include <ermorph/private/meshimpl.h>

static PetscClassId ErmMeshClassId = 0;

PetscErrorCode ErmMeshCreate(MPI_Comm comm, ErmMesh *mesh)
{
  ErmMesh m;

  PetscFunctionBeginUser;
  if (!ErmMeshClassId) PetscCall(PetscClassIdRegister("ErmMesh", &ErmMeshClassId));
  PetscCall(PetscHeaderCreate(m, ErmMeshClassId, "ErmMesh", "Periodic triangulated membrane", "ErmMesh", comm, ErmMeshDestroy, ErmMeshView));
  m->comm = comm;
  *mesh   = m;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmMeshFreeDerived(ErmMesh m)
{
  PetscFunctionBeginUser;
  PetscCall(ErmFreeArrays(&m->he_twin, &m->he_edge, &m->edge_he, &m->v_he, &m->faceAreas, &m->faceAreaGradients, &m->faceNormals, &m->vertexDualAreas, &m->vertexNormals, &m->halfedgeCotans, &m->vertexIntegratedMeanCurvatureNormals, &m->vertexAngleSums, &m->edgeLengths, &m->segmentLengths, NULL));
  PetscCall(PetscMemzero(&m->geom, sizeof(m->geom)));
  m->geom_valid = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshDestroy(ErmMesh *mesh)
{
  ErmMesh m;

  PetscFunctionBeginUser;
  if (!ErmObjectRelease(mesh)) PetscFunctionReturn(PETSC_SUCCESS);
  m = *mesh;
  PetscCall(ErmMeshFreeDerived(m));
  PetscCall(ErmFreeArrays(&m->xyz_in, &m->vflags, &m->vorig, &m->forig, &m->sorig, &m->vtag, NULL));
  PetscCall(PetscFree2(m->body_has_volume, m->body_volume));
  PetscCall(ErmWiresDestroy(&m->wires));
  PetscCall(ErmFreeArrays(&m->fv, &m->foff, &m->sv, &m->soff, NULL));
  PetscCall(VecDestroy(&m->X));
  PetscCall(VecDestroy(&m->Xl));
  PetscCall(VecScatterDestroy(&m->g2l));
  PetscCall(ISLocalToGlobalMappingDestroy(&m->ltog));
  PetscCall(PetscHeaderDestroy(mesh));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSetCell(ErmMesh m, const PetscReal L[3], const PetscBool periodic[3])
{
  PetscFunctionBeginUser;
  for (int d = 0; d < 3; d++) {
    m->L[d]        = L[d];
    m->periodic[d] = periodic[d];
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSetVertices(ErmMesh m, PetscInt nv, const PetscReal xyz[], const PetscBool fixed[])
{
  PetscFunctionBeginUser;
  PetscCheck(!m->setup, m->comm, PETSC_ERR_ARG_WRONGSTATE, "Vertices are set before ErmMeshSetUp");
  PetscCheck(nv >= 0, PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE, "Negative vertex count %" PetscInt_FMT, nv);
  PetscCall(PetscFree(m->xyz_in));
  PetscCall(PetscFree(m->vflags));
  PetscCall(PetscFree(m->vtag)); /* tags belong to the vertices they were set for */
  m->nv = m->nv_owned = nv;
  PetscCall(PetscMalloc1(3 * nv, &m->xyz_in));
  PetscCall(PetscCalloc1(nv, &m->vflags));
  if (nv) PetscCall(PetscArraycpy(m->xyz_in, xyz, 3 * nv));
  for (PetscInt v = 0; fixed && v < nv; v++)
    if (fixed[v]) m->vflags[v] |= ERM_VERTEX_FIXED;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Replace the k-vertex cells (faces k = 3, segments k = 2) and their 3k lattice offsets (NULL: 0). */
static PetscErrorCode ErmMeshSetCells(ErmMesh m, const char what[], PetscInt k, PetscInt n, const PetscInt v[], const ErmOffset off[], PetscInt *nm, PetscInt *nm_owned, PetscInt **mv, ErmOffset **moff)
{
  PetscFunctionBeginUser;
  PetscCheck(!m->setup, m->comm, PETSC_ERR_ARG_WRONGSTATE, "Set the %ss before ErmMeshSetUp", what);
  PetscCheck(n >= 0, PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE, "Negative %s count %" PetscInt_FMT, what, n);
  PetscCall(ErmFreeArrays(mv, moff, NULL));
  *nm = *nm_owned = n;
  PetscCall(PetscMalloc1(k * n, mv));
  PetscCall(PetscCalloc1(3 * k * n, moff));
  if (n) PetscCall(PetscArraycpy(*mv, v, k * n));
  if (n && off) PetscCall(PetscArraycpy(*moff, off, 3 * k * n));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSetFaces(ErmMesh m, PetscInt nf, const PetscInt fv[], const ErmOffset foff[])
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshSetCells(m, "face", 3, nf, fv, foff, &m->nf, &m->nf_owned, &m->fv, &m->foff));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSetSegments(ErmMesh m, PetscInt ns, const PetscInt sv[], const ErmOffset soff[])
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshSetCells(m, "segment", 2, ns, sv, soff, &m->ns, &m->ns_owned, &m->sv, &m->soff));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshRaise(ErmMesh m, PetscBool failed, const char msg[])
{
  PetscMPIInt rank, size, who, mine;
  char        buf[PETSC_MAX_PATH_LEN * 2] = "";

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(m->comm, &rank));
  PetscCallMPI(MPI_Comm_size(m->comm, &size));
  mine = failed ? rank : size;
  PetscCall(MPIU_Allreduce(&mine, &who, 1, MPI_INT, MPI_MIN, m->comm));
  if (who == size) PetscFunctionReturn(PETSC_SUCCESS);
  if (rank == who) PetscCall(PetscStrncpy(buf, msg, sizeof(buf)));
  PetscCallMPI(MPI_Bcast(buf, sizeof(buf), MPI_CHAR, who, m->comm));
  SETERRQ(m->comm, PETSC_ERR_ARG_CORRUPT, "Invalid mesh: %s", buf);
}

PetscErrorCode ErmMeshRunLocal(ErmMesh m, PetscErrorCode (*fn)(void *), void *ctx)
{
  PetscErrorCode ierr;
  char           msg[PETSC_MAX_PATH_LEN] = "";

  PetscFunctionBeginUser;
  PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
  ierr = fn(ctx);
  PetscCall(PetscPopErrorHandler());
  if (ierr) {
    const char *text;
    char       *specific = NULL;
    PetscCall(PetscErrorMessage(ierr, &text, &specific));
    PetscCall(PetscStrncpy(msg, specific && specific[0] ? specific : text, sizeof(msg)));
  }
  PetscCall(ErmMeshRaise(m, ierr ? PETSC_TRUE : PETSC_FALSE, msg));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ validation */

static int ErmWrapSign(const int w[3])
{
  for (int d = 0; d < 3; d++)
    if (w[d]) return w[d] > 0 ? 1 : -1;
  return 0;
}

void ErmEdgeKeyMake(PetscInt a, PetscInt b, const int w[3], PetscInt id, ErmEdgeKey *k)
{
  int flip = a > b || (a == b && ErmWrapSign(w) < 0);

  k->a   = flip ? b : a;
  k->b   = flip ? a : b;
  k->dir = flip ? -1 : 1;
  k->id  = id;
  for (int d = 0; d < 3; d++) k->w[d] = flip ? -w[d] : w[d];
}

int ErmEdgeKeyCompare(const void *pa, const void *pb)
{
  const ErmEdgeKey *x = (const ErmEdgeKey *)pa, *y = (const ErmEdgeKey *)pb;

  if (x->a != y->a) return x->a < y->a ? -1 : 1;
  if (x->b != y->b) return x->b < y->b ? -1 : 1;
  for (int d = 0; d < 3; d++)
    if (x->w[d] != y->w[d]) return x->w[d] < y->w[d] ? -1 : 1;
  return 0;
}

int ErmEdgeKeyCompareWithId(const void *pa, const void *pb)
{
  const ErmEdgeKey *x = (const ErmEdgeKey *)pa, *y = (const ErmEdgeKey *)pb;
  int               c = ErmEdgeKeyCompare(pa, pb);

  if (c) return c;
  return x->id < y->id ? -1 : (x->id > y->id);
}

/* Counting sort by the first endpoint, then insertion sort of each bucket (a vertex's few edges):
   glibc's qsort was 7% of a Schwarz P relaxation's instructions (docs/benchmarks-speed.md). */
PetscErrorCode ErmEdgeKeySort(ErmEdgeKey *keys, PetscInt n, PetscInt nv)
{
  ErmEdgeKey *tmp;
  PetscInt   *start;

  PetscFunctionBeginUser;
  if (n < 2) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscMalloc1(n, &tmp));
  PetscCall(PetscCalloc1(nv + 2, &start));
  for (PetscInt i = 0; i < n; i++) {
    PetscCheck(keys[i].a >= 0 && keys[i].a < nv, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Edge key endpoint %" PetscInt_FMT " outside 0..%" PetscInt_FMT, keys[i].a, nv - 1);
    start[keys[i].a + 2]++;
  }
  for (PetscInt v = 2; v <= nv + 1; v++) start[v] += start[v - 1];
  for (PetscInt i = 0; i < n; i++) tmp[start[keys[i].a + 1]++] = keys[i]; /* start[a + 1]: bucket a's cursor */
  for (PetscInt v = 0; v < nv; v++)
    for (PetscInt i = start[v] + 1; i < start[v + 1]; i++) {
      const ErmEdgeKey k = tmp[i];
      PetscInt         j = i;
      for (; j > start[v] && ErmEdgeKeyCompareWithId(&tmp[j - 1], &k) > 0; j--) tmp[j] = tmp[j - 1];
      tmp[j] = k;
    }
  PetscCall(PetscArraycpy(keys, tmp, n));
  PetscCall(PetscFree(tmp));
  PetscCall(PetscFree(start));
  PetscFunctionReturn(PETSC_SUCCESS);
}

int ErmFaceKeyCompare(const void *pa, const void *pb)
{
  const ErmFaceKey *x = (const ErmFaceKey *)pa, *y = (const ErmFaceKey *)pb;

  for (int k = 0; k < 3; k++)
    if (x->v[k] != y->v[k]) return x->v[k] < y->v[k] ? -1 : 1;
  for (int k = 0; k < 9; k++)
    if (x->o[k] != y->o[k]) return x->o[k] < y->o[k] ? -1 : 1;
  return 0;
}

void ErmFaceKeyMake(const PetscInt *fv, const ErmOffset *fo, PetscInt f, ErmFaceKey *key)
{
  int idx[3] = {0, 1, 2};

  /* sort corners by (vertex, offset) */
  for (int i = 0; i < 3; i++)
    for (int j = i + 1; j < 3; j++) {
      int a = idx[i], b = idx[j], swap = 0;
      if (fv[a] != fv[b]) swap = fv[a] > fv[b];
      else
        for (int d = 0; d < 3; d++)
          if (fo[3 * a + d] != fo[3 * b + d]) {
            swap = fo[3 * a + d] > fo[3 * b + d];
            break;
          }
      if (swap) {
        idx[i] = b;
        idx[j] = a;
      }
    }
  for (int k = 0; k < 3; k++) {
    key->v[k] = fv[idx[k]];
    for (int d = 0; d < 3; d++) key->o[3 * k + d] = fo[3 * idx[k] + d] - fo[3 * idx[0] + d];
  }
  key->f = f;
}

static PetscErrorCode ErmMeshCheckCellAndVertices(ErmMesh m, char *msg, size_t len, PetscBool *bad)
{
  const char *axis = "xyz";

  PetscFunctionBeginUser;
  *bad = PETSC_TRUE;
  for (int d = 0; d < 3; d++) {
    if (PetscIsInfOrNanReal(m->L[d]) || m->L[d] < 0 || (m->periodic[d] && m->L[d] <= 0)) {
      PetscCall(PetscSNPrintf(msg, len, "cell length L%c = %g must be finite and positive%s", axis[d], (double)m->L[d], m->periodic[d] ? " in a periodic direction" : ""));
      PetscFunctionReturn(PETSC_SUCCESS);
    }
  }
  for (PetscInt v = 0; v < m->nv; v++)
    for (int d = 0; d < 3; d++)
      if (PetscIsInfOrNanReal(m->xyz_in[3 * v + d])) {
        PetscCall(PetscSNPrintf(msg, len, "vertex %" PetscInt_FMT " has a NaN or Inf coordinate (%g, %g, %g)", v + 1, (double)m->xyz_in[3 * v], (double)m->xyz_in[3 * v + 1], (double)m->xyz_in[3 * v + 2]));
        PetscFunctionReturn(PETSC_SUCCESS);
      }
  *bad = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The n k-vertex cells refer to vertices 0..nv-1 and wrap only across periodic directions; else
   *found and msg names the first bad one (what: "face", end: "corner"). */
static PetscErrorCode ErmMeshCheckCells(ErmMesh m, const char what[], const char end[], PetscInt k, PetscInt n, const PetscInt cv[], const ErmOffset off[], char *msg, size_t len, PetscBool *found)
{
  const char *axis = "xyz";

  PetscFunctionBeginUser;
  *found = PETSC_TRUE;
  for (PetscInt c = 0; c < n; c++)
    for (int j = 0; j < k; j++) {
      PetscInt v = cv[k * c + j];
      if (v < 0 || v >= m->nv) {
        PetscCall(PetscSNPrintf(msg, len, "%s %" PetscInt_FMT " %s %d refers to vertex %" PetscInt_FMT ", out of range 1..%" PetscInt_FMT, what, c + 1, end, j + 1, v + 1, m->nv));
        PetscFunctionReturn(PETSC_SUCCESS);
      }
      for (int d = 0; d < 3; d++)
        if (!m->periodic[d] && off[3 * (k * c + j) + d]) {
          PetscCall(PetscSNPrintf(msg, len, "%s %" PetscInt_FMT " has a lattice offset in %c, which is not periodic", what, c + 1, axis[d]));
          PetscFunctionReturn(PETSC_SUCCESS);
        }
    }
  *found = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmMeshCheckElements(ErmMesh m, char *msg, size_t len, PetscBool *bad)
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshCheckCells(m, "face", "corner", 3, m->nf, m->fv, m->foff, msg, len, bad));
  if (!*bad) PetscCall(ErmMeshCheckCells(m, "tubule segment", "end", 2, m->ns, m->sv, m->soff, msg, len, bad));
  if (*bad) PetscFunctionReturn(PETSC_SUCCESS);
  *bad = PETSC_TRUE;
  /* degenerate faces */
  for (PetscInt f = 0; f < m->nf; f++) {
    PetscReal p[3][3];
    ErmFaceCorners(m, m->xyz_in, f, p);
    if (ErmTriangleDegenerate(p[0], p[1], p[2])) {
      PetscCall(PetscSNPrintf(msg, len, "face %" PetscInt_FMT " (vertices %" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT ") is degenerate: its area is zero", f + 1, m->fv[3 * f] + 1, m->fv[3 * f + 1] + 1, m->fv[3 * f + 2] + 1));
      PetscFunctionReturn(PETSC_SUCCESS);
    }
  }
  /* duplicate faces */
  if (m->nf) {
    ErmFaceKey *keys;
    PetscCall(PetscMalloc1(m->nf, &keys));
    for (PetscInt f = 0; f < m->nf; f++) ErmFaceKeyMake(&m->fv[3 * f], &m->foff[9 * f], f, &keys[f]);
    qsort(keys, m->nf, sizeof(*keys), ErmFaceKeyCompare);
    for (PetscInt i = 1; i < m->nf; i++)
      if (!ErmFaceKeyCompare(&keys[i - 1], &keys[i])) {
        PetscInt f1 = PetscMin(keys[i - 1].f, keys[i].f), f2 = PetscMax(keys[i - 1].f, keys[i].f);
        PetscCall(PetscSNPrintf(msg, len, "face %" PetscInt_FMT " duplicates face %" PetscInt_FMT " (same vertices %" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT ")", f2 + 1, f1 + 1, keys[i].v[0] + 1, keys[i].v[1] + 1, keys[i].v[2] + 1));
        PetscCall(PetscFree(keys));
        PetscFunctionReturn(PETSC_SUCCESS);
      }
    PetscCall(PetscFree(keys));
  }
  *bad = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshCreateCoordinates(ErmMesh m, const PetscReal xo[])
{
  PetscScalar *x;

  PetscFunctionBeginUser;
  PetscCall(VecCreateMPI(m->comm, 3 * m->nv_owned, PETSC_DETERMINE, &m->X));
  PetscCall(VecSetBlockSize(m->X, 3));
  PetscCall(PetscObjectSetName((PetscObject)m->X, "coordinates"));
  PetscCall(VecGetArrayWrite(m->X, &x));
  for (PetscInt i = 0; i < 3 * m->nv_owned; i++) x[i] = xo[i];
  PetscCall(VecRestoreArrayWrite(m->X, &x));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSetGlobalCounts(ErmMesh m, const PetscInt g[7])
{
  PetscFunctionBeginUser;
  m->nv_global     = g[0];
  m->nf_global     = g[1];
  m->ns_global     = g[2];
  m->ne_global     = g[3];
  m->nbe_global    = g[4];
  m->nloops_global = g[5];
  m->chi_global    = g[6];
  PetscCallMPI(MPI_Scan(&m->nv_owned, &m->vstart, 1, MPIU_INT, MPI_SUM, m->comm));
  m->vstart -= m->nv_owned;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Pair half-edges into twins and undirected edges; reject non-manifold and misoriented edges. */
PetscErrorCode ErmMeshBuildEdges(ErmMesh m, char *msg, size_t len, PetscBool *bad)
{
  PetscInt    nh = 3 * m->nf;
  ErmEdgeKey *keys;

  PetscFunctionBeginUser;
  *bad = PETSC_FALSE;
  PetscCall(PetscMalloc1(nh, &keys));
  PetscCall(PetscMalloc1(nh, &m->he_twin));
  PetscCall(PetscMalloc1(nh, &m->he_edge));
  PetscCall(PetscMalloc1(nh, &m->edge_he));
  for (PetscInt h = 0; h < nh; h++) {
    int w[3];
    ErmHalfedgeWrap(m->foff, h, w);
    ErmEdgeKeyMake(ErmHalfedgeTail(m, h), ErmHalfedgeHead(m, h), w, h, &keys[h]);
    m->he_twin[h] = -1;
  }
  PetscCall(ErmEdgeKeySort(keys, nh, m->nv));
  m->ne = m->nbe = 0;
  for (PetscInt i = 0; i < nh;) {
    PetscInt j = i + 1;
    while (j < nh && !ErmEdgeKeyCompare(&keys[i], &keys[j])) j++;
    if (j - i > 2) {
      PetscCall(PetscSNPrintf(msg, len, "edge %" PetscInt_FMT "-%" PetscInt_FMT " is non-manifold: it is shared by %" PetscInt_FMT " faces (%" PetscInt_FMT ", %" PetscInt_FMT ", %" PetscInt_FMT "%s)", keys[i].a + 1, keys[i].b + 1, j - i, keys[i].id / 3 + 1, keys[i + 1].id / 3 + 1, keys[i + 2].id / 3 + 1, j - i > 3 ? ", ..." : ""));
      *bad = PETSC_TRUE;
      break;
    }
    if (j - i == 2) {
      if (keys[i].dir == keys[i + 1].dir) {
        PetscCall(PetscSNPrintf(msg, len, "faces %" PetscInt_FMT " and %" PetscInt_FMT " have inconsistent orientation: both traverse edge %" PetscInt_FMT "-%" PetscInt_FMT " in the same direction", keys[i].id / 3 + 1, keys[i + 1].id / 3 + 1, keys[i].a + 1, keys[i].b + 1));
        *bad = PETSC_TRUE;
        break;
      }
      m->he_twin[keys[i].id]     = keys[i + 1].id;
      m->he_twin[keys[i + 1].id] = keys[i].id;
      m->he_edge[keys[i].id] = m->he_edge[keys[i + 1].id] = m->ne;
      m->edge_he[m->ne++]                                 = keys[i].id;
    } else {
      m->he_edge[keys[i].id] = m->ne;
      m->edge_he[m->ne++]    = keys[i].id;
      m->nbe++;
    }
    i = j;
  }
  PetscCall(PetscFree(keys));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Each vertex must have a single fan of faces; record an outgoing half-edge (the boundary one
   on edge vertices, so a walk around the vertex starts at one end of its fan). */
PetscErrorCode ErmMeshBuildVertexFans(ErmMesh m, char *msg, size_t len, PetscBool *bad)
{
  PetscInt *ncorner, *visited, nh = 3 * m->nf;

  PetscFunctionBeginUser;
  *bad = PETSC_FALSE;
  PetscCall(PetscMalloc1(m->nv, &m->v_he));
  PetscCall(PetscCalloc1(m->nv, &ncorner));
  PetscCall(PetscCalloc1(nh, &visited));
  for (PetscInt v = 0; v < m->nv; v++) m->v_he[v] = -1;
  for (PetscInt h = 0; h < nh; h++) {
    ncorner[m->fv[h]]++;
    m->v_he[m->fv[h]] = h;
  }
  for (PetscInt v = 0; v < m->nv && !*bad; v++) {
    PetscInt h0 = m->v_he[v], h, count = 0;
    if (h0 < 0) continue;
    if (v >= m->nv_complete) { /* a ghost at the rim of the local portion: its fan may be cut */
      m->v_he[v] = -1;
      continue;
    }
    /* rewind clockwise to the boundary, if any */
    h = h0;
    while (m->he_twin[h] >= 0) {
      h = ErmHalfedgeNext(m->he_twin[h]);
      if (h == h0) break;
    }
    m->v_he[v] = h;
    h0         = h;
    /* walk counter-clockwise over the fan */
    do {
      visited[h] = 1;
      count++;
      PetscInt t = m->he_twin[ErmHalfedgePrev(h)];
      if (t < 0) break;
      h = t;
    } while (h != h0 && count <= ncorner[v]);
    if (count != ncorner[v]) {
      PetscCall(PetscSNPrintf(msg, len, "vertex %" PetscInt_FMT " is non-manifold: its %" PetscInt_FMT " faces form more than one fan (a single fan reaches %" PetscInt_FMT ")", v + 1, ncorner[v], count));
      *bad = PETSC_TRUE;
    }
  }
  PetscCall(PetscFree(ncorner));
  PetscCall(PetscFree(visited));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmMeshCheckSegments(ErmMesh m, char *msg, size_t len, PetscBool *bad)
{
  ErmEdgeKey *keys;

  PetscFunctionBeginUser;
  *bad = PETSC_FALSE;
  if (!m->ns) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscMalloc1(m->ns, &keys));
  for (PetscInt s = 0; s < m->ns; s++) {
    int       w[3];
    PetscReal p[2][3], l2 = 0;
    ErmSegmentEnds(m, m->xyz_in, s, p);
    for (int d = 0; d < 3; d++) {
      w[d] = m->soff[6 * s + 3 + d] - m->soff[6 * s + d];
      l2 += (p[1][d] - p[0][d]) * (p[1][d] - p[0][d]);
    }
    if (!(l2 > 0)) {
      PetscCall(PetscSNPrintf(msg, len, "tubule segment %" PetscInt_FMT " (vertices %" PetscInt_FMT " %" PetscInt_FMT ") has zero length", s + 1, m->sv[2 * s] + 1, m->sv[2 * s + 1] + 1));
      *bad = PETSC_TRUE;
      break;
    }
    ErmEdgeKeyMake(m->sv[2 * s], m->sv[2 * s + 1], w, s, &keys[s]);
  }
  if (!*bad) {
    if (m->ns) qsort(keys, m->ns, sizeof(*keys), ErmEdgeKeyCompareWithId);
    for (PetscInt i = 1; i < m->ns; i++)
      if (!ErmEdgeKeyCompare(&keys[i - 1], &keys[i])) {
        PetscCall(PetscSNPrintf(msg, len, "tubule segment %" PetscInt_FMT " duplicates segment %" PetscInt_FMT " (vertices %" PetscInt_FMT " %" PetscInt_FMT ")", keys[i].id + 1, keys[i - 1].id + 1, keys[i].a + 1, keys[i].b + 1));
        *bad = PETSC_TRUE;
        break;
      }
  }
  PetscCall(PetscFree(keys));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmMeshDeriveFlags(ErmMesh m, char *msg, size_t len, PetscBool *bad)
{
  PetscFunctionBeginUser;
  *bad = PETSC_FALSE;
  for (PetscInt v = 0; v < m->nv; v++) m->vflags[v] &= ERM_VERTEX_FIXED;
  for (PetscInt h = 0; h < 3 * m->nf; h++) {
    m->vflags[m->fv[h]] |= ERM_VERTEX_SHEET;
    if (m->he_twin[h] < 0) {
      m->vflags[ErmHalfedgeTail(m, h)] |= ERM_VERTEX_EDGE;
      m->vflags[ErmHalfedgeHead(m, h)] |= ERM_VERTEX_EDGE;
    }
  }
  for (PetscInt i = 0; i < 2 * m->ns; i++) m->vflags[m->sv[i]] |= ERM_VERTEX_TUBULE;
  for (PetscInt v = 0; v < m->nv; v++) {
    uint8_t f = m->vflags[v];
    if ((f & ERM_VERTEX_TUBULE) && (f & ERM_VERTEX_EDGE)) m->vflags[v] |= ERM_VERTEX_JUNCTION;
    if ((f & ERM_VERTEX_TUBULE) && (f & ERM_VERTEX_SHEET) && !(f & ERM_VERTEX_EDGE)) {
      PetscCall(PetscSNPrintf(msg, len, "vertex %" PetscInt_FMT " joins a tubule to the interior of a sheet; tubules may only meet sheets at free edges", v + 1));
      *bad = PETSC_TRUE;
      break;
    }
    if (!(f & (ERM_VERTEX_SHEET | ERM_VERTEX_TUBULE))) {
      PetscCall(PetscSNPrintf(msg, len, "vertex %" PetscInt_FMT " belongs to no face and no tubule segment", v + 1));
      *bad = PETSC_TRUE;
      break;
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshCountLoops(ErmMesh m)
{
  PetscInt   nh = 3 * m->nf;
  PetscBool *seen;

  PetscFunctionBeginUser;
  m->nloops = 0;
  PetscCall(PetscCalloc1(nh, &seen));
  for (PetscInt h = 0; h < nh; h++) {
    if (m->he_twin[h] >= 0 || seen[h]) continue;
    m->nloops++;
    for (PetscInt g = h; !seen[g]; g = m->v_he[ErmHalfedgeHead(m, g)]) seen[g] = PETSC_TRUE;
  }
  PetscCall(PetscFree(seen));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The local checks and derived topology of ErmMeshSetUp, stopping at the first failure (*bad, with
   a message); not collective. The remesher validates its working copy through this too. */
PetscErrorCode ErmMeshBuildTopology(ErmMesh m, char *msg, size_t len, PetscBool *bad)
{
  PetscInt nsheet = 0;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshCheckCellAndVertices(m, msg, len, bad));
  if (!*bad) PetscCall(ErmMeshCheckElements(m, msg, len, bad));
  if (!*bad) PetscCall(ErmMeshBuildEdges(m, msg, len, bad));
  if (!*bad) PetscCall(ErmMeshBuildVertexFans(m, msg, len, bad));
  if (!*bad) PetscCall(ErmMeshCheckSegments(m, msg, len, bad));
  if (!*bad) PetscCall(ErmMeshDeriveFlags(m, msg, len, bad));
  if (*bad) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmMeshCountLoops(m));
  for (PetscInt v = 0; v < m->nv; v++)
    if (m->vflags[v] & ERM_VERTEX_SHEET) nsheet++;
  m->chi = nsheet - m->ne + m->nf;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSetUp(ErmMesh m)
{
  char      msg[PETSC_MAX_PATH_LEN * 2] = "";
  PetscBool bad;

  PetscFunctionBeginUser;
  if (m->setup) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmMeshFreeDerived(m)); /* a failed SetUp may have left some behind */
  m->nv_complete = m->nv;
  PetscCall(ErmMeshBuildTopology(m, msg, sizeof(msg), &bad));
  PetscCall(ErmMeshRaise(m, bad, msg));
  PetscCall(ErmMeshCheckTags(m, msg, sizeof(msg), &bad));
  PetscCall(ErmMeshRaise(m, bad, msg));
  PetscCall(ErmMeshCheckOnWires(m, m->xyz_in, msg, sizeof(msg), &bad));
  PetscCall(ErmMeshRaise(m, bad, msg));
  {
    PetscInt l[7] = {m->nv_owned, m->nf, m->ns, m->ne, m->nbe, m->nloops, m->chi}, g[7];
    PetscCall(MPIU_Allreduce(l, g, 7, MPIU_INT, MPI_SUM, m->comm));
    PetscCall(ErmMeshSetGlobalCounts(m, g));
  }

  PetscCall(ErmMeshCreateCoordinates(m, m->xyz_in));
  PetscCall(PetscFree(m->xyz_in));
  {
    PetscInt *idx;
    PetscCall(PetscMalloc1(m->nv, &idx));
    for (PetscInt v = 0; v < m->nv; v++) idx[v] = m->vstart + v;
    PetscCall(ISLocalToGlobalMappingCreate(m->comm, 3, m->nv, idx, PETSC_OWN_POINTER, &m->ltog));
  }
  m->setup = PETSC_TRUE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshCreateFromArrays(MPI_Comm comm, const PetscReal L[3], const PetscBool periodic[3], PetscInt nv, const PetscReal xyz[], const PetscBool fixed[], PetscInt nf, const PetscInt fv[], const ErmOffset foff[], PetscInt ns, const PetscInt sv[], const ErmOffset soff[], ErmMesh *mesh)
{
  ErmMesh        m = NULL;
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  *mesh = NULL;
  PetscCall(ErmMeshCreate(comm, &m));
  PetscCall(ErmMeshSetCell(m, L, periodic));
  PetscCall(ErmMeshSetVertices(m, nv, xyz, fixed));
  PetscCall(ErmMeshSetFaces(m, nf, fv, foff));
  PetscCall(ErmMeshSetSegments(m, ns, sv, soff));
  ierr = ErmMeshSetUp(m);
  if (ierr) PetscCall(ErmMeshDestroy(&m));
  PetscCall(ierr);
  *mesh = m;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ access */

PetscInt ErmMeshVertexRing(ErmMesh m, PetscInt v, PetscInt ring[], PetscInt max)
{
  PetscInt h0 = m->v_he[v], h = h0, n = 0;

  if (h0 < 0) return 0;
  do {
    if (n < max) ring[n++] = ErmHalfedgeHead(m, h);
    PetscInt t = m->he_twin[ErmHalfedgePrev(h)];
    if (t < 0) {
      /* open fan: the last neighbour is the tail of the incoming boundary half-edge */
      if (n < max) ring[n++] = ErmHalfedgeTail(m, ErmHalfedgePrev(h));
      break;
    }
    h = t;
  } while (h != h0);
  return n;
}

PetscErrorCode ErmMeshGetLocalCoordinates(ErmMesh m, const PetscReal **x)
{
  PetscFunctionBeginUser;
  PetscCheck(m->setup, m->comm, PETSC_ERR_ARG_WRONGSTATE, "Call ErmMeshSetUp first");
  if (!m->g2l) { /* no ghosts: the owned part of X is the whole local portion */
    PetscCall(VecGetArrayRead(m->X, x));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  {
    PetscObjectState state;
    PetscCall(PetscObjectStateGet((PetscObject)m->X, &state));
    if (state != m->xl_state) {
      PetscCall(VecScatterBegin(m->g2l, m->X, m->Xl, INSERT_VALUES, SCATTER_FORWARD));
      PetscCall(VecScatterEnd(m->g2l, m->X, m->Xl, INSERT_VALUES, SCATTER_FORWARD));
      m->xl_state = state;
    }
  }
  PetscCall(VecGetArrayRead(m->Xl, x));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshRestoreLocalCoordinates(ErmMesh m, const PetscReal **x)
{
  PetscFunctionBeginUser;
  PetscCall(VecRestoreArrayRead(m->g2l ? m->Xl : m->X, x));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshGetSizes(ErmMesh m, PetscInt *nv, PetscInt *nf, PetscInt *nbe, PetscInt *ns)
{
  PetscFunctionBeginUser;
  if (nv) *nv = m->nv_global;
  if (nf) *nf = m->nf_global;
  if (nbe) *nbe = m->nbe_global;
  if (ns) *ns = m->ns_global;
  PetscFunctionReturn(PETSC_SUCCESS);
}

ERM_DEFINE_GETTER(ErmMeshGetEdgeCount, ErmMesh, PetscInt, ne_global)

PetscErrorCode ErmMeshGetCell(ErmMesh m, PetscReal L[3], PetscBool periodic[3])
{
  PetscFunctionBeginUser;
  for (int d = 0; d < 3; d++) {
    if (L) L[d] = m->L[d];
    if (periodic) periodic[d] = m->periodic[d];
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

ERM_DEFINE_GETTER(ErmMeshGetEulerCharacteristic, ErmMesh, PetscInt, chi_global)

ERM_DEFINE_GETTER(ErmMeshGetBoundaryLoopCount, ErmMesh, PetscInt, nloops_global)

PetscErrorCode ErmMeshGetCoordinates(ErmMesh m, Vec *X)
{
  PetscFunctionBeginUser;
  PetscCheck(m->setup, m->comm, PETSC_ERR_ARG_WRONGSTATE, "Call ErmMeshSetUp first");
  *X = m->X;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSetCoordinates(ErmMesh m, Vec X)
{
  PetscFunctionBeginUser;
  PetscCheck(m->setup, m->comm, PETSC_ERR_ARG_WRONGSTATE, "Call ErmMeshSetUp first");
  if (X != m->X) PetscCall(VecCopy(X, m->X));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshGetVertexFlags(ErmMesh m, const uint8_t **flags)
{
  PetscFunctionBeginUser;
  *flags = m->vflags;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshGetFaces(ErmMesh m, const PetscInt **fv, const ErmOffset **foff)
{
  PetscFunctionBeginUser;
  if (fv) *fv = m->fv;
  if (foff) *foff = m->foff;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshGetSegments(ErmMesh m, const PetscInt **sv, const ErmOffset **soff)
{
  PetscFunctionBeginUser;
  if (sv) *sv = m->sv;
  if (soff) *soff = m->soff;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSetContentVolume(ErmMesh m, PetscBool content)
{
  PetscFunctionBeginUser;
  m->content_volume = content;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSetTargetVolume(ErmMesh m, PetscBool has, PetscReal volume)
{
  PetscFunctionBeginUser;
  m->has_target_volume = has;
  m->target_volume     = volume;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshGetTargetVolume(ErmMesh m, PetscBool *has, PetscReal *volume)
{
  PetscFunctionBeginUser;
  if (has) *has = m->has_target_volume;
  if (volume) *volume = m->target_volume;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ lattice moves */

/* Shift vertices by lattice vectors, x_v += L k_v, with every corner or segment end at v getting
   offset -= k_v, so the embedded surface is unchanged. k holds 3 integers per owned vertex. */
static PetscErrorCode ErmMeshShiftVertices(ErmMesh m, const PetscInt k[])
{
  PetscScalar *x;

  PetscFunctionBeginUser;
  for (PetscInt h = 0; h < 3 * m->nf; h++)
    for (int d = 0; d < 3; d++) {
      PetscInt o = m->foff[3 * h + d] - k[3 * m->fv[h] + d];
      PetscCheck(o >= INT8_MIN && o <= INT8_MAX, PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE, "Face %" PetscInt_FMT " would need a lattice offset of %" PetscInt_FMT " cells, beyond the supported +-127", h / 3 + 1, o);
    }
  for (PetscInt i = 0; i < 2 * m->ns; i++)
    for (int d = 0; d < 3; d++) {
      PetscInt o = m->soff[3 * i + d] - k[3 * m->sv[i] + d];
      PetscCheck(o >= INT8_MIN && o <= INT8_MAX, PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE, "Tubule segment %" PetscInt_FMT " would need a lattice offset of %" PetscInt_FMT " cells, beyond the supported +-127", i / 2 + 1, o);
    }
  PetscCall(VecGetArray(m->X, &x));
  for (PetscInt v = 0; v < m->nv_owned; v++)
    for (int d = 0; d < 3; d++) x[3 * v + d] += m->L[d] * k[3 * v + d];
  PetscCall(VecRestoreArray(m->X, &x));
  for (PetscInt h = 0; h < 3 * m->nf; h++)
    for (int d = 0; d < 3; d++) m->foff[3 * h + d] -= (ErmOffset)k[3 * m->fv[h] + d];
  for (PetscInt i = 0; i < 2 * m->ns; i++)
    for (int d = 0; d < 3; d++) m->soff[3 * i + d] -= (ErmOffset)k[3 * m->sv[i] + d];
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshShiftVertex(ErmMesh m, PetscInt v, const PetscInt kv[3])
{
  PetscInt *k;

  PetscFunctionBeginUser;
  PetscCheck(v >= 0 && v < m->nv_owned, PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE, "Vertex %" PetscInt_FMT " is not owned here", v);
  for (int d = 0; d < 3; d++) PetscCheck(!kv[d] || m->periodic[d], m->comm, PETSC_ERR_ARG_WRONG, "Cannot shift along a non-periodic direction");
  PetscCall(PetscCalloc1(3 * m->nv, &k));
  for (int d = 0; d < 3; d++) k[3 * v + d] = kv[d];
  PetscCall(ErmMeshShiftVertices(m, k));
  PetscCall(PetscFree(k));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Bring every vertex into [0, L) along its periodic directions, in one pass. */
PetscErrorCode ErmMeshWrapVertices(ErmMesh m)
{
  const PetscScalar *x;
  PetscInt          *k;

  PetscFunctionBeginUser;
  PetscCall(PetscCalloc1(3 * m->nv, &k));
  PetscCall(VecGetArrayRead(m->X, &x));
  for (PetscInt v = 0; v < m->nv_owned; v++)
    for (int d = 0; d < 3; d++)
      if (m->periodic[d]) k[3 * v + d] = -(PetscInt)PetscFloorReal(x[3 * v + d] / m->L[d]);
  PetscCall(VecRestoreArrayRead(m->X, &x));
  PetscCall(ErmMeshShiftVertices(m, k));
  PetscCall(PetscFree(k));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ viewing */

PetscErrorCode ErmMeshView(ErmMesh m, PetscViewer viewer)
{
  PetscInt  nv, nf, nbe, ns, ne, chi, nloops, nfixed = 0, njunction = 0, g[2], l[2];
  PetscReal area, vol;
  PetscBool iascii;

  PetscFunctionBeginUser;
  if (!viewer) PetscCall(PetscViewerASCIIGetStdout(m->comm, &viewer));
  PetscCall(PetscObjectTypeCompare((PetscObject)viewer, PETSCVIEWERASCII, &iascii));
  if (!iascii) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmMeshGetSizes(m, &nv, &nf, &nbe, &ns));
  PetscCall(ErmMeshGetEdgeCount(m, &ne));
  PetscCall(ErmMeshGetEulerCharacteristic(m, &chi));
  PetscCall(ErmMeshGetBoundaryLoopCount(m, &nloops));
  PetscCall(ErmMeshGetArea(m, &area));
  PetscCall(ErmMeshGetVolume(m, &vol));
  for (PetscInt v = 0; v < m->nv_owned; v++) {
    if (m->vflags[v] & ERM_VERTEX_FIXED) nfixed++;
    if (m->vflags[v] & ERM_VERTEX_JUNCTION) njunction++;
  }
  l[0] = nfixed;
  l[1] = njunction;
  PetscCall(MPIU_Allreduce(l, g, 2, MPIU_INT, MPI_SUM, m->comm));
  PetscCall(PetscViewerASCIIPrintf(viewer, "ErmMesh: %" PetscInt_FMT " vertices (%" PetscInt_FMT " fixed, %" PetscInt_FMT " junctions), %" PetscInt_FMT " faces, %" PetscInt_FMT " edges (%" PetscInt_FMT " free, in %" PetscInt_FMT " loops), %" PetscInt_FMT " tubule segments\n", nv, g[0], g[1], nf, ne, nbe, nloops, ns));
  PetscCall(PetscViewerASCIIPushTab(viewer));
  PetscCall(PetscViewerASCIIPrintf(viewer, "cell %g x %g x %g, periodic in %s%s%s%s\n", (double)m->L[0], (double)m->L[1], (double)m->L[2], m->periodic[0] ? "x" : "", m->periodic[1] ? "y" : "", m->periodic[2] ? "z" : "", (m->periodic[0] || m->periodic[1] || m->periodic[2]) ? "" : "none"));
  PetscCall(PetscViewerASCIIPrintf(viewer, "Euler characteristic %" PetscInt_FMT ", area %.10g, volume %.10g\n", chi, (double)area, (double)vol));
  if (m->has_target_volume) PetscCall(PetscViewerASCIIPrintf(viewer, "body target volume %.10g\n", (double)m->target_volume));
  PetscCall(PetscViewerASCIIPopTab(viewer));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshViewFromOptions(ErmMesh m, const char name[])
{
  PetscFunctionBeginUser;
  PetscCall(ErmViewFromOptions(m->comm, name, (PetscErrorCode(*)(void *, PetscViewer))(void (*)(void))ErmMeshView, m));
  PetscFunctionReturn(PETSC_SUCCESS);
}
