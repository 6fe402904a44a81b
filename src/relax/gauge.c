/* ErmGauge: the allowed directions of each vertex (DESIGN.md, "Gauge"). Within a relaxation
   cycle X = X0 + B u with B (3n x m) holding, per vertex,
     interior sheet vertex       the unit normal                          (1 column)
     free-edge vertex            normal and in-surface conormal           (2)
     tubule vertex (2 segments)  the two directions normal to the curve   (2)
     tubule end, branch point,
     or junction                 all three axes                           (3)
     fixed vertex                none                                     (0)
   Tangential sliding of a fluid membrane costs nothing, so removing it takes the exact zero
   modes out of the Hessian; B^T g and B^T H B are exact in u. */
#include <ermorph/private/meshimpl.h>

struct _p_ErmGauge {
  ErmMesh  mesh;
  Mat      B;
  PetscInt counts[4]; /* vertices with 0, 1, 2, 3 directions (global) */
};

static void Normalize(PetscReal v[3])
{
  PetscReal n = PetscSqrtReal(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (n > 0)
    for (int d = 0; d < 3; d++) v[d] /= n;
}

static void Cross(const PetscReal a[3], const PetscReal b[3], PetscReal c[3])
{
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

/* Two unit vectors orthogonal to the unit vector t (and to each other). */
static void OrthogonalPair(const PetscReal t[3], PetscReal a[3], PetscReal b[3])
{
  PetscReal e[3] = {0, 0, 0};
  int       k    = 0;

  for (int d = 1; d < 3; d++)
    if (PetscAbsReal(t[d]) < PetscAbsReal(t[k])) k = d;
  e[k] = 1;
  Cross(t, e, a);
  Normalize(a);
  Cross(t, a, b);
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

PetscErrorCode ErmGaugeCreate(ErmMesh m, ErmGauge *gauge)
{
  ErmGauge           G;
  const ErmGeometry *geom;
  const PetscReal   *x;
  PetscInt          *ndir, mloc = 0, cstart, rstart, l[4] = {0, 0, 0, 0};
  PetscReal         *dirs; /* 9 per vertex: up to three unit columns */
  PetscInt          *nseg;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&G));
  G->mesh = m;
  PetscCall(ErmMeshRequireGeometry(m, ERM_GEOM_VERTEX_NORMALS));
  PetscCall(ErmMeshGetGeometry(m, &geom));
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  PetscCall(PetscCalloc3(m->nv_owned, &ndir, 9 * m->nv_owned, &dirs, m->nv, &nseg));
  for (PetscInt i = 0; i < 2 * m->ns; i++) nseg[m->sv[i]]++;
  for (PetscInt v = 0; v < m->nv_owned; v++) {
    const uint8_t f = m->vflags[v];
    PetscReal    *c = &dirs[9 * v];
    if (f & ERM_VERTEX_FIXED) ndir[v] = 0;
    else if ((f & ERM_VERTEX_JUNCTION) || ((f & ERM_VERTEX_TUBULE) && nseg[v] != 2)) {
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
      Cross(n, t, &c[3]); /* conormal: in the tangent plane, across the edge */
      Normalize(&c[3]);
      ndir[v] = 2;
    } else {
      for (int d = 0; d < 3; d++) c[d] = geom->vertexNormals[3 * v + d];
      ndir[v] = 1;
    }
    mloc += ndir[v];
    l[ndir[v]]++;
  }
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  PetscCall(ErmMeshReleaseGeometry(m, ERM_GEOM_VERTEX_NORMALS));
  PetscCall(MPIU_Allreduce(l, G->counts, 4, MPIU_INT, MPI_SUM, m->comm));

  PetscCall(MatCreateAIJ(m->comm, 3 * m->nv_owned, mloc, PETSC_DETERMINE, PETSC_DETERMINE, 3, NULL, 0, NULL, &G->B));
  PetscCall(MatGetOwnershipRange(G->B, &rstart, NULL));
  PetscCall(MatGetOwnershipRangeColumn(G->B, &cstart, NULL));
  for (PetscInt v = 0, col = cstart; v < m->nv_owned; v++)
    for (PetscInt k = 0; k < ndir[v]; k++, col++)
      for (int d = 0; d < 3; d++) {
        PetscInt row = rstart + 3 * v + d;
        if (dirs[9 * v + 3 * k + d] != 0) PetscCall(MatSetValue(G->B, row, col, dirs[9 * v + 3 * k + d], INSERT_VALUES));
      }
  PetscCall(MatAssemblyBegin(G->B, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(G->B, MAT_FINAL_ASSEMBLY));
  PetscCall(PetscObjectSetName((PetscObject)G->B, "gauge"));
  PetscCall(PetscFree3(ndir, dirs, nseg));
  *gauge = G;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmGaugeDestroy(ErmGauge *gauge)
{
  PetscFunctionBeginUser;
  if (!gauge || !*gauge) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(MatDestroy(&(*gauge)->B));
  PetscCall(PetscFree(*gauge));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmGaugeGetMatrix(ErmGauge G, Mat *B)
{
  PetscFunctionBeginUser;
  *B = G->B;
  PetscFunctionReturn(PETSC_SUCCESS);
}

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
