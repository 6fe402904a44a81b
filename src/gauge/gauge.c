/* ErmGauge: the allowed directions of each vertex (DESIGN.md, "Gauge"). Within a relaxation
   cycle X = X0 + B u with B (3n x m) holding, per vertex,
     interior sheet vertex       the unit normal                          (1 column)
     free-edge vertex            normal and in-surface conormal           (2)
     tubule vertex (2 segments)  the two directions normal to the curve   (2)
     tubule end, branch point,
     or junction                 all three axes                           (3)
     wire vertex (sliding)       the wire's unit tangent                  (1)
     fixed vertex                none                                     (0)
   Tangential sliding of a fluid membrane costs nothing, so removing it takes the exact zero
   modes out of the Hessian; B^T g and B^T H B are exact in u. With edge following
   (ErmGaugeCreateEdgeFollowing, the relaxation's default) a free-edge vertex's conormal column
   also slides the interior vertices near the edge tangentially (see below). */
#include <ermorph/private/meshimpl.h>

struct _p_ErmGauge {
  PETSCHEADER(ErmObjectOps);
  ErmMesh  mesh; /* borrowed: the gauge is rebuilt whenever its mesh changes */
  Mat      B;
  PetscInt counts[4]; /* vertices with 0, 1, 2, 3 directions (global) */
};

static void Normalize(PetscReal v[3])
{
  PetscReal n = PetscSqrtReal(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (n > 0)
    for (int d = 0; d < 3; d++) v[d] /= n;
}

/* Two unit vectors orthogonal to the unit vector t (and to each other). */
static void OrthogonalPair(const PetscReal t[3], PetscReal a[3], PetscReal b[3])
{
  PetscReal e[3] = {0, 0, 0};
  int       k    = 0;

  for (int d = 1; d < 3; d++)
    if (PetscAbsReal(t[d]) < PetscAbsReal(t[k])) k = d;
  e[k] = 1;
  erm_kern_cross(t, e, a);
  Normalize(a);
  erm_kern_cross(t, a, b);
  Normalize(b);
}

/* The unit tangent of the free edge at edge vertex v: from the previous to the next boundary vertex. */
static void BoundaryTangent(ErmMesh m, const PetscReal x[], PetscInt v, PetscReal t[3])
{
  PetscInt  hout = m->v_he[v], hin = hout, h;
  PetscReal p[3][3], q[3][3];

  /* the incoming boundary half-edge ends the counter-clockwise fan walk */
  for (h = hout; m->he_twin[ErmHalfedgePrev(h)] >= 0; h = m->he_twin[ErmHalfedgePrev(h)]) {}
  hin = ErmHalfedgePrev(h);
  ErmFaceCorners(m, x, hout / 3, p);
  ErmFaceCorners(m, x, hin / 3, q);
  for (int d = 0; d < 3; d++) {
    /* both vectors start at v in their own face's lift */
    PetscReal out = p[(hout % 3 + 1) % 3][d] - p[hout % 3][d];
    PetscReal in  = q[(hin % 3 + 1) % 3][d] - q[hin % 3][d];
    t[d]          = out + in;
  }
  Normalize(t);
}

/* Unit vectors from v along each of its tubule segments. Returns the count (at most max). */
static PetscInt SegmentDirections(ErmMesh m, const PetscReal x[], PetscInt v, PetscReal e[][3], PetscInt max)
{
  PetscInt n = 0;

  for (PetscInt s = 0; s < m->ns; s++)
    for (int k = 0; k < 2; k++)
      if (m->sv[2 * s + k] == v && n < max) {
        PetscReal q[2][3];
        ErmSegmentEnds(m, x, s, q);
        for (int d = 0; d < 3; d++) e[n][d] = q[1 - k][d] - q[k][d];
        Normalize(e[n]);
        n++;
      }
  return n;
}

/* Edge following (rings > 0): the conormal column of each free-edge vertex also slides the
   interior vertices within `rings` hops of the edge in their tangent planes, so that a uniform
   conormal move of an edge carries its first row of vertices rigidly and the next rows
   progressively less (weights 1, 1 - 1/rings, ..., 1/rings). Why: the discrete gauss energy
   depends on the angle sums at the edge vertices, hence on where the first row is; moving an
   edge vertex alone changes them by about half of what the continuum edge balance needs, at
   every resolution (docs/relax.md, "Edge following"); the further rows spread the edge's travel.
   A follower's share of each edge vertex is the mean of the shares of its neighbours one ring
   closer to the edge, so the shares of a follower sum to one. */
static PetscBool ErmGaugeIsFollower(uint8_t f) { return (PetscBool)((f & ERM_VERTEX_SHEET) && !(f & (ERM_VERTEX_FIXED | ERM_VERTEX_EDGE | ERM_VERTEX_TUBULE))); }

/* Copy the owners' values of val[] (local vertices) to the ghosts. */
static PetscErrorCode ErmGaugeUpdateGhosts(ErmMesh m, PetscInt val[])
{
  Vec                g, l;
  PetscScalar       *a;
  const PetscScalar *b;

  PetscFunctionBeginUser;
  if (!m->g2l) PetscFunctionReturn(PETSC_SUCCESS); /* no ghosts */
  PetscCall(VecDuplicate(m->X, &g));
  PetscCall(VecDuplicate(m->Xl, &l));
  PetscCall(VecGetArrayWrite(g, &a));
  for (PetscInt v = 0; v < m->nv_owned; v++) a[3 * v] = a[3 * v + 1] = a[3 * v + 2] = (PetscScalar)val[v];
  PetscCall(VecRestoreArrayWrite(g, &a));
  PetscCall(VecScatterBegin(m->g2l, g, l, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecScatterEnd(m->g2l, g, l, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecGetArrayRead(l, &b));
  for (PetscInt v = m->nv_owned; v < m->nv; v++) val[v] = (PetscInt)PetscFloorReal(PetscRealPart(b[3 * v]) + 0.5);
  PetscCall(VecRestoreArrayRead(l, &b));
  PetscCall(VecDestroy(&g));
  PetscCall(VecDestroy(&l));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* T (vertices x vertices): T[u][v] = the weight with which follower u moves with edge vertex v. */
static PetscErrorCode ErmGaugeFollowMatrix(ErmMesh m, PetscInt rings, const PetscInt edgecol[], Mat *T)
{
  const PetscInt *l2g;
  PetscInt       *ring, *dnnz, *onnz, nb[64];
  Mat             Tprev = NULL;

  PetscFunctionBeginUser;
  PetscCall(ISLocalToGlobalMappingGetBlockIndices(m->ltog, &l2g));
  PetscCall(PetscMalloc3(m->nv, &ring, m->nv_owned, &dnnz, m->nv_owned, &onnz));
  for (PetscInt v = 0; v < m->nv_owned; v++) ring[v] = edgecol[v] >= 0 ? 0 : -1;
  PetscCall(ErmGaugeUpdateGhosts(m, ring));
  *T = NULL;
  for (PetscInt j = 1; j <= rings; j++) {
    Mat       A, Tj;
    PetscReal wj = 1 - (PetscReal)(j - 1) / rings;
    /* ring j: followers not yet reached with a neighbour in ring j - 1 */
    for (PetscInt u = 0; u < m->nv_owned; u++) {
      PetscInt n = ErmGaugeIsFollower(m->vflags[u]) && ring[u] < 0 ? ErmMeshVertexRing(m, u, nb, 64) : 0;
      dnnz[u] = onnz[u] = 0;
      for (PetscInt i = 0; i < n; i++) {
        const PetscInt g = l2g[nb[i]];
        if (ring[nb[i]] != j - 1) continue;
        if (g >= m->vstart && g < m->vstart + m->nv_owned) dnnz[u]++;
        else onnz[u]++;
      }
    }
    PetscCall(MatCreateAIJ(m->comm, m->nv_owned, m->nv_owned, m->nv_global, m->nv_global, 0, dnnz, 0, onnz, &A));
    for (PetscInt u = 0; u < m->nv_owned; u++) {
      const PetscInt count = dnnz[u] + onnz[u], n = count ? ErmMeshVertexRing(m, u, nb, 64) : 0;
      for (PetscInt i = 0; i < n; i++)
        if (ring[nb[i]] == j - 1) PetscCall(MatSetValue(A, m->vstart + u, l2g[nb[i]], 1.0 / count, ADD_VALUES));
    }
    PetscCall(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY));
    PetscCall(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY));
    for (PetscInt u = 0; u < m->nv_owned; u++)
      if (dnnz[u] + onnz[u]) ring[u] = j;
    PetscCall(ErmGaugeUpdateGhosts(m, ring));
    if (Tprev) {
      PetscCall(MatMatMult(A, Tprev, MAT_INITIAL_MATRIX, PETSC_DEFAULT, &Tj));
      PetscCall(MatDestroy(&A));
    } else Tj = A;
    if (*T) PetscCall(MatAXPY(*T, wj, Tj, DIFFERENT_NONZERO_PATTERN));
    else PetscCall(MatDuplicate(Tj, MAT_COPY_VALUES, T));
    PetscCall(MatDestroy(&Tprev));
    Tprev = Tj;
  }
  PetscCall(MatDestroy(&Tprev));
  PetscCall(PetscFree3(ring, dnnz, onnz));
  PetscCall(ISLocalToGlobalMappingRestoreBlockIndices(m->ltog, &l2g));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Q[d] (vertices x reduced coordinates) = T C[d], C[d][v][conormal column of v] = component d of
   v's conormal: Q[d][u][c] is component d of what column c moves follower u by (before the
   projection onto u's tangent plane). */
static PetscErrorCode ErmGaugeFollowerMoves(ErmMesh m, PetscInt rings, const PetscInt edgecol[], const PetscReal dirs[], PetscInt mloc, PetscInt cstart, Mat Q[3])
{
  Mat T;

  PetscFunctionBeginUser;
  PetscCall(ErmGaugeFollowMatrix(m, rings, edgecol, &T));
  for (int d = 0; d < 3; d++) {
    Mat C;
    PetscCall(MatCreateAIJ(m->comm, m->nv_owned, mloc, m->nv_global, PETSC_DETERMINE, 1, NULL, 0, NULL, &C));
    for (PetscInt v = 0; v < m->nv_owned; v++)
      if (edgecol[v] >= 0) PetscCall(MatSetValue(C, m->vstart + v, cstart + edgecol[v], dirs[9 * v + 3 + d], INSERT_VALUES));
    PetscCall(MatAssemblyBegin(C, MAT_FINAL_ASSEMBLY));
    PetscCall(MatAssemblyEnd(C, MAT_FINAL_ASSEMBLY));
    PetscCall(MatMatMult(T, C, MAT_INITIAL_MATRIX, PETSC_DEFAULT, &Q[d]));
    PetscCall(MatDestroy(&C));
  }
  PetscCall(MatDestroy(&T));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscClassId ErmGaugeClassId = 0;

static PetscErrorCode ErmGaugeBuild(ErmMesh m, PetscInt rings, ErmGauge *gauge)
{
  ErmGauge           G;
  const ErmGeometry *geom;
  const PetscReal   *x;
  PetscInt          *ndir, mloc = 0, cstart, cend, l[4] = {0, 0, 0, 0}, nedge = 0;
  PetscReal         *dirs; /* 9 per vertex: up to three unit columns */
  PetscInt          *nseg, *edgecol, *dnnz, *onnz;
  Mat                Q[3] = {NULL, NULL, NULL};

  PetscFunctionBeginUser;
  if (!ErmGaugeClassId) PetscCall(PetscClassIdRegister("ErmGauge", &ErmGaugeClassId));
  PetscCall(PetscHeaderCreate(G, ErmGaugeClassId, "ErmGauge", "Allowed directions of each vertex", "ErmGauge", m->comm, ErmGaugeDestroy, ErmGaugeView));
  G->mesh = m;
  PetscCall(ErmMeshRequireGeometry(m, ERM_GEOM_VERTEX_NORMALS));
  PetscCall(ErmMeshGetGeometry(m, &geom));
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  PetscCall(PetscCalloc3(m->nv_owned, &ndir, 9 * m->nv_owned, &dirs, m->nv, &nseg));
  PetscCall(PetscMalloc3(m->nv_owned, &edgecol, 3 * m->nv_owned, &dnnz, 3 * m->nv_owned, &onnz));
  for (PetscInt i = 0; i < 2 * m->ns; i++) nseg[m->sv[i]]++;
  for (PetscInt v = 0; v < m->nv_owned; v++) {
    const uint8_t f = m->vflags[v];
    PetscReal    *c = &dirs[9 * v];
    edgecol[v]      = -1;
    if (f & ERM_VERTEX_FIXED) ndir[v] = 0;
    else if (m->vtag && m->vtag[v].wire >= 0) {
      /* a sliding wire vertex moves along its wire only: the unit tangent */
      PetscReal y[3];
      PetscCall(ErmWiresEvaluate(m->wires, m->vtag[v].wire, m->vtag[v].param, y, c));
      Normalize(c);
      ndir[v] = 1;
    } else if ((f & ERM_VERTEX_JUNCTION) || ((f & ERM_VERTEX_TUBULE) && nseg[v] != 2)) {
      ndir[v] = 3;
      c[0] = c[4] = c[8] = 1;
    } else if (f & ERM_VERTEX_TUBULE) {
      PetscReal e[2][3], t[3];
      SegmentDirections(m, x, v, e, 2);
      for (int d = 0; d < 3; d++) t[d] = e[0][d] - e[1][d];
      Normalize(t);
      OrthogonalPair(t, &c[0], &c[3]);
      ndir[v] = 2;
    } else if (f & ERM_VERTEX_EDGE) {
      PetscReal t[3];
      const PetscReal *n = &geom->vertexNormals[3 * v];
      BoundaryTangent(m, x, v, t);
      for (int d = 0; d < 3; d++) c[d] = n[d];
      erm_kern_cross(n, t, &c[3]); /* conormal: in the tangent plane, across the edge */
      Normalize(&c[3]);
      ndir[v]    = 2;
      edgecol[v] = mloc + 1; /* the conormal's column, counted from this rank's first */
      nedge++;
    } else {
      for (int d = 0; d < 3; d++) c[d] = geom->vertexNormals[3 * v + d];
      ndir[v] = 1;
    }
    mloc += ndir[v];
    l[ndir[v]]++;
  }
  PetscCall(MPIU_Allreduce(l, G->counts, 4, MPIU_INT, MPI_SUM, m->comm));
  PetscCallMPI(MPI_Scan(&mloc, &cend, 1, MPIU_INT, MPI_SUM, m->comm));
  cstart = cend - mloc;
  /* no free edge, nothing to follow (the ring products cost 7% of a Schwarz P relaxation) */
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &nedge, 1, MPIU_INT, MPI_SUM, m->comm));
  if (rings > 0 && nedge > 0) PetscCall(ErmGaugeFollowerMoves(m, rings, edgecol, dirs, mloc, cstart, Q));
  for (PetscInt v = 0; v < m->nv_owned; v++) {
    PetscInt        nc = 0, dn = 0, ncr;
    const PetscInt *cols;
    if (Q[0]) {
      PetscCall(MatGetRow(Q[0], m->vstart + v, &ncr, &cols, NULL));
      nc = ncr;
      for (PetscInt i = 0; i < nc; i++) dn += cols[i] >= cstart && cols[i] < cend;
      PetscCall(MatRestoreRow(Q[0], m->vstart + v, &ncr, &cols, NULL));
    }
    for (int d = 0; d < 3; d++) {
      dnnz[3 * v + d] = ndir[v] + dn;
      onnz[3 * v + d] = nc - dn;
    }
  }

  PetscCall(MatCreateAIJ(m->comm, 3 * m->nv_owned, mloc, PETSC_DETERMINE, PETSC_DETERMINE, 0, dnnz, 0, onnz, &G->B));
  for (PetscInt v = 0, col = cstart; v < m->nv_owned; v++)
    for (PetscInt k = 0; k < ndir[v]; k++, col++)
      for (int d = 0; d < 3; d++) {
        PetscInt row = 3 * (m->vstart + v) + d;
        if (dirs[9 * v + 3 * k + d] != 0) PetscCall(MatSetValue(G->B, row, col, dirs[9 * v + 3 * k + d], INSERT_VALUES));
      }
  if (Q[0])
    for (PetscInt u = 0; u < m->nv_owned; u++) {
      /* the follower's part of each conormal column, projected onto u's tangent plane */
      const PetscReal   *n = &geom->vertexNormals[3 * u];
      PetscInt           nc[3];
      const PetscInt    *cols[3];
      const PetscScalar *val[3];
      for (int d = 0; d < 3; d++) PetscCall(MatGetRow(Q[d], m->vstart + u, &nc[d], &cols[d], &val[d]));
      PetscCheck(nc[1] == nc[0] && nc[2] == nc[0], PETSC_COMM_SELF, PETSC_ERR_PLIB, "Edge following: component patterns differ");
      for (PetscInt i = 0; i < nc[0]; i++) {
        PetscReal t[3] = {PetscRealPart(val[0][i]), PetscRealPart(val[1][i]), PetscRealPart(val[2][i])};
        PetscReal tn   = t[0] * n[0] + t[1] * n[1] + t[2] * n[2];
        for (int d = 0; d < 3; d++) PetscCall(MatSetValue(G->B, 3 * (m->vstart + u) + d, cols[0][i], t[d] - tn * n[d], INSERT_VALUES));
      }
      for (int d = 0; d < 3; d++) PetscCall(MatRestoreRow(Q[d], m->vstart + u, &nc[d], &cols[d], &val[d]));
    }
  PetscCall(MatAssemblyBegin(G->B, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(G->B, MAT_FINAL_ASSEMBLY));
  PetscCall(PetscObjectSetName((PetscObject)G->B, "gauge"));
  for (int d = 0; d < 3; d++) PetscCall(MatDestroy(&Q[d]));
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  PetscCall(ErmMeshReleaseGeometry(m, ERM_GEOM_VERTEX_NORMALS));
  PetscCall(PetscFree3(ndir, dirs, nseg));
  PetscCall(PetscFree3(edgecol, dnnz, onnz));
  *gauge = G;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmGaugeCreate(ErmMesh m, ErmGauge *gauge)
{
  PetscFunctionBeginUser;
  PetscCall(ErmGaugeBuild(m, 0, gauge));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmGaugeCreateEdgeFollowing(ErmMesh m, PetscInt rings, ErmGauge *gauge)
{
  PetscFunctionBeginUser;
  PetscCheck(rings >= 0, m->comm, PETSC_ERR_ARG_OUTOFRANGE, "rings %" PetscInt_FMT " must be >= 0", rings);
  PetscCall(ErmGaugeBuild(m, rings, gauge));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmGaugeDestroy(ErmGauge *gauge)
{
  PetscFunctionBeginUser;
  if (!ErmObjectRelease(gauge)) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(MatDestroy(&(*gauge)->B));
  PetscCall(PetscHeaderDestroy(gauge));
  PetscFunctionReturn(PETSC_SUCCESS);
}

ERM_DEFINE_GETTER(ErmGaugeGetMatrix, ErmGauge, Mat, B)

PetscErrorCode ErmGaugeCreateReducedVector(ErmGauge G, Vec *u)
{
  PetscFunctionBeginUser;
  PetscCall(MatCreateVecs(G->B, u, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmGaugeView(ErmGauge G, PetscViewer viewer)
{
  PetscInt M, N;

  PetscFunctionBeginUser;
  PetscCall(MatGetSize(G->B, &M, &N));
  PetscCall(PetscViewerASCIIPrintf(viewer, "ErmGauge: %" PetscInt_FMT " reduced coordinates for %" PetscInt_FMT " vertices (%" PetscInt_FMT " fixed, %" PetscInt_FMT " normal only, %" PetscInt_FMT " with two directions, %" PetscInt_FMT " free in 3-d)\n", N, M / 3, G->counts[0], G->counts[1], G->counts[2], G->counts[3]));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmGaugeViewFromOptions(ErmGauge G, const char name[])
{
  PetscFunctionBeginUser;
  PetscCall(ErmViewFromOptions(G->mesh->comm, name, (PetscErrorCode(*)(void *, PetscViewer))(void (*)(void))ErmGaugeView, G));
  PetscFunctionReturn(PETSC_SUCCESS);
}
