/* Geometry cache: each consumer requires the quantities it needs; only those are computed, and
   only again after the coordinates change (tracked through the PetscObjectState of X). */
#include <ermorph/private/meshimpl.h>
#include <ermorph/private/kernels/triangle.h>

/* What each quantity is computed from. */
static PetscInt ErmGeometryClosure(PetscInt q)
{
  if (q & ERM_GEOM_VERTEX_DUAL_AREAS) q |= ERM_GEOM_FACE_AREAS;
  if (q & ERM_GEOM_VERTEX_INTEGRATED_MEAN_CURVATURE_NORMALS) q |= ERM_GEOM_FACE_AREAS;
  if (q & ERM_GEOM_FACE_AREA_GRADIENTS) q |= ERM_GEOM_FACE_AREAS;
  return q;
}

PetscErrorCode ErmMeshRequireGeometry(ErmMesh m, PetscInt q)
{
  PetscFunctionBeginUser;
  q = ErmGeometryClosure(q);
  for (int i = 0; i < ERM_GEOM_NQUANTITIES; i++)
    if (q & (1 << i)) m->geom_refs[i]++;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshReleaseGeometry(ErmMesh m, PetscInt q)
{
  PetscFunctionBeginUser;
  q = ErmGeometryClosure(q);
  for (int i = 0; i < ERM_GEOM_NQUANTITIES; i++)
    if (q & (1 << i)) {
      PetscCheck(m->geom_refs[i] > 0, m->comm, PETSC_ERR_ARG_WRONGSTATE, "Geometry quantity %d released more often than required", i);
      m->geom_refs[i]--;
    }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscInt ErmGeometryRequired(ErmMesh m)
{
  PetscInt q = 0;
  for (int i = 0; i < ERM_GEOM_NQUANTITIES; i++)
    if (m->geom_refs[i] > 0) q |= 1 << i;
  return q;
}

PetscErrorCode ErmMeshGetGeometryCounts(ErmMesh m, PetscInt counts[ERM_GEOM_NQUANTITIES])
{
  PetscFunctionBeginUser;
  for (int i = 0; i < ERM_GEOM_NQUANTITIES; i++) counts[i] = m->geom_counts[i];
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmGeometryAlloc(PetscReal **a, PetscInt n)
{
  PetscFunctionBeginUser;
  if (!*a) PetscCall(PetscMalloc1(PetscMax(n, 1), a));
  PetscFunctionReturn(PETSC_SUCCESS);
}

#define ERM_GEOM_BATCH 64

/* Areas and area gradients of n <= ERM_GEOM_BATCH consecutive faces (fv: theirs) from the stored
   corners, without the lattice offsets (the caller redoes the faces that wrap), g[3k+d][i] for
   corner k of face i: ErmTriangleAreaGradient operation for operation, in a loop over the faces
   that the compiler vectorises (the AVX2 clone gathers 4 faces' corners; offsets of int8 stop it). */
ERM_KERN_CLONES static void ErmGeometryAreaGradientBatch(PetscInt n, const PetscInt *restrict fv, const PetscReal *restrict x, PetscReal *restrict A, PetscReal (*restrict g)[ERM_GEOM_BATCH])
{
  for (PetscInt i = 0; i < n; i++) {
    const PetscInt  a = 3 * fv[3 * i], b = 3 * fv[3 * i + 1], c = 3 * fv[3 * i + 2];
    const PetscReal ux = x[b] - x[a], uy = x[b + 1] - x[a + 1], uz = x[b + 2] - x[a + 2];
    const PetscReal vx = x[c] - x[a], vy = x[c + 1] - x[a + 1], vz = x[c + 2] - x[a + 2];
    const PetscReal Nx = uy * vz - uz * vy, Ny = uz * vx - ux * vz, Nz = ux * vy - uy * vx;
    const PetscReal D = Nx * Nx + Ny * Ny + Nz * Nz, r = 1.0 / PetscSqrtReal(D), h = 0.5 * r;
    const PetscReal nx = Nx * h, ny = Ny * h, nz = Nz * h;
    const PetscReal gux = vy * nz - vz * ny, guy = vz * nx - vx * nz, guz = vx * ny - vy * nx;
    const PetscReal gvx = ny * uz - nz * uy, gvy = nz * ux - nx * uz, gvz = nx * uy - ny * ux;
    A[i]    = 0.5 * D * r;
    g[0][i] = -(gux + gvx);
    g[1][i] = -(guy + gvy);
    g[2][i] = -(guz + gvz);
    g[3][i] = gux;
    g[4][i] = guy;
    g[5][i] = guz;
    g[6][i] = gvx;
    g[7][i] = gvy;
    g[8][i] = gvz;
  }
}

/* The face areas and what sums them per vertex (dual areas, grad_x A = sum of the face area
   gradients), in one pass over the faces: what bending and tension read, computed once per
   configuration. The face gradients are kept only when asked for (9 per face: storing them costs
   more memory traffic than recomputing them from the corners). Returns what it has done. */
static PetscErrorCode ErmGeometryComputeAreaGradients(ErmMesh m, const PetscReal *x, PetscInt todo, PetscInt *done)
{
  const PetscBool dual = (todo & ERM_GEOM_VERTEX_DUAL_AREAS) ? PETSC_TRUE : PETSC_FALSE;
  const PetscBool mcn  = (todo & ERM_GEOM_VERTEX_INTEGRATED_MEAN_CURVATURE_NORMALS) ? PETSC_TRUE : PETSC_FALSE;
  const PetscBool keep = (todo & ERM_GEOM_FACE_AREA_GRADIENTS) ? PETSC_TRUE : PETSC_FALSE;
  PetscReal      *A, *G = NULL, *Av = NULL, *K = NULL;

  PetscFunctionBeginUser;
  PetscCall(ErmGeometryAlloc(&m->faceAreas, m->nf));
  A = m->faceAreas;
  if (keep) {
    PetscCall(ErmGeometryAlloc(&m->faceAreaGradients, 9 * m->nf));
    G = m->faceAreaGradients;
  }
  if (dual) {
    PetscCall(ErmGeometryAlloc(&m->vertexDualAreas, m->nv));
    Av = m->vertexDualAreas;
    PetscCall(PetscArrayzero(Av, m->nv));
  }
  if (mcn) {
    PetscCall(ErmGeometryAlloc(&m->vertexIntegratedMeanCurvatureNormals, 3 * m->nv));
    K = m->vertexIntegratedMeanCurvatureNormals;
    PetscCall(PetscArrayzero(K, 3 * m->nv));
  }
  for (PetscInt f0 = 0; f0 < m->nf; f0 += ERM_GEOM_BATCH) {
    const PetscInt nb = PetscMin(ERM_GEOM_BATCH, m->nf - f0);
    PetscReal      gb[9][ERM_GEOM_BATCH];
    ErmGeometryAreaGradientBatch(nb, &m->fv[3 * f0], x, &A[f0], gb);
    for (PetscInt i = 0; i < nb; i++) {
      const PetscInt  f = f0 + i, *fv = &m->fv[3 * f];
      if (ErmMeshFaceWraps(m, f)) {
        PetscReal p[3][3], gl[9];
        ErmFaceCorners(m, x, f, p);
        ErmTriangleAreaGradient(p, &A[f], gl);
        for (int j = 0; j < 9; j++) gb[j][i] = gl[j];
      }
      if (keep)
        for (int j = 0; j < 9; j++) G[9 * f + j] = gb[j][i];
      if (dual)
        for (int k = 0; k < 3; k++) Av[fv[k]] += A[f] / 3;
      if (mcn)
        for (int k = 0; k < 3; k++)
          for (int d = 0; d < 3; d++) K[3 * fv[k] + d] += gb[3 * k + d][i];
    }
  }
  *done = ERM_GEOM_FACE_AREAS | (keep ? ERM_GEOM_FACE_AREA_GRADIENTS : 0) | (dual ? ERM_GEOM_VERTEX_DUAL_AREAS : 0) | (mcn ? ERM_GEOM_VERTEX_INTEGRATED_MEAN_CURVATURE_NORMALS : 0);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmGeometryComputeFaces(ErmMesh m, const PetscReal *x, PetscInt todo)
{
  PetscFunctionBeginUser;
  if (!(todo & (ERM_GEOM_FACE_AREAS | ERM_GEOM_FACE_NORMALS | ERM_GEOM_HALFEDGE_COTANS | ERM_GEOM_VERTEX_ANGLE_SUMS))) PetscFunctionReturn(PETSC_SUCCESS);
  if (todo & ERM_GEOM_FACE_AREAS) PetscCall(ErmGeometryAlloc(&m->faceAreas, m->nf));
  if (todo & ERM_GEOM_FACE_NORMALS) PetscCall(ErmGeometryAlloc(&m->faceNormals, 3 * m->nf));
  if (todo & ERM_GEOM_HALFEDGE_COTANS) PetscCall(ErmGeometryAlloc(&m->halfedgeCotans, 3 * m->nf));
  if (todo & ERM_GEOM_VERTEX_ANGLE_SUMS) {
    PetscCall(ErmGeometryAlloc(&m->vertexAngleSums, m->nv));
    PetscCall(PetscArrayzero(m->vertexAngleSums, m->nv));
  }
  for (PetscInt f = 0; f < m->nf; f++) {
    PetscReal p[3][3], n[3], nn;
    ErmFaceCorners(m, x, f, p);
    erm_kern_normal(p, n);
    nn = PetscSqrtReal(erm_kern_dot(n, n));
    if (todo & ERM_GEOM_FACE_AREAS) m->faceAreas[f] = 0.5 * nn;
    if (todo & ERM_GEOM_FACE_NORMALS)
      for (int d = 0; d < 3; d++) m->faceNormals[3 * f + d] = nn > 0 ? n[d] / nn : 0;
    if (todo & (ERM_GEOM_HALFEDGE_COTANS | ERM_GEOM_VERTEX_ANGLE_SUMS))
      for (int k = 0; k < 3; k++) {
        /* corner c = k+2 is opposite the half-edge k -> k+1 */
        const int c = (k + 2) % 3, a = k, b = (k + 1) % 3;
        PetscReal u[3], w[3];
        for (int d = 0; d < 3; d++) {
          u[d] = p[a][d] - p[c][d];
          w[d] = p[b][d] - p[c][d];
        }
        if (todo & ERM_GEOM_HALFEDGE_COTANS) m->halfedgeCotans[3 * f + k] = erm_kern_dot(u, w) / nn;
        if (todo & ERM_GEOM_VERTEX_ANGLE_SUMS) m->vertexAngleSums[m->fv[3 * f + c]] += PetscAtan2Real(nn, erm_kern_dot(u, w));
      }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmGeometryComputeVertices(ErmMesh m, const PetscReal *x, PetscInt todo)
{
  PetscFunctionBeginUser;
  if (todo & ERM_GEOM_VERTEX_DUAL_AREAS) {
    PetscCall(ErmGeometryAlloc(&m->vertexDualAreas, m->nv));
    PetscCall(PetscArrayzero(m->vertexDualAreas, m->nv));
    for (PetscInt h = 0; h < 3 * m->nf; h++) m->vertexDualAreas[m->fv[h]] += m->faceAreas[h / 3] / 3;
  }
  if (todo & ERM_GEOM_VERTEX_NORMALS) {
    PetscReal *vn;
    PetscCall(ErmGeometryAlloc(&m->vertexNormals, 3 * m->nv));
    vn = m->vertexNormals;
    PetscCall(PetscArrayzero(vn, 3 * m->nv));
    for (PetscInt f = 0; f < m->nf; f++) {
      PetscReal p[3][3], n[3];
      ErmFaceCorners(m, x, f, p);
      erm_kern_normal(p, n);
      for (int k = 0; k < 3; k++)
        for (int d = 0; d < 3; d++) vn[3 * m->fv[3 * f + k] + d] += n[d];
    }
    for (PetscInt v = 0; v < m->nv; v++) {
      PetscReal nn = PetscSqrtReal(erm_kern_dot(&vn[3 * v], &vn[3 * v]));
      for (int d = 0; d < 3; d++) vn[3 * v + d] = nn > 0 ? vn[3 * v + d] / nn : 0;
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmGeometryComputeLengths(ErmMesh m, const PetscReal *x, PetscInt todo)
{
  PetscFunctionBeginUser;
  if (todo & ERM_GEOM_EDGE_LENGTHS) {
    PetscCall(ErmGeometryAlloc(&m->edgeLengths, m->ne));
    for (PetscInt e = 0; e < m->ne; e++) {
      PetscInt  h = m->edge_he[e], f = h / 3, k = h % 3;
      PetscReal p[3][3], d2 = 0;
      ErmFaceCorners(m, x, f, p);
      for (int d = 0; d < 3; d++) d2 += PetscSqr(p[(k + 1) % 3][d] - p[k][d]);
      m->edgeLengths[e] = PetscSqrtReal(d2);
    }
  }
  if (todo & ERM_GEOM_SEGMENT_LENGTHS) {
    PetscCall(ErmGeometryAlloc(&m->segmentLengths, m->ns));
    for (PetscInt s = 0; s < m->ns; s++) {
      PetscReal p[2][3], d2 = 0;
      ErmSegmentEnds(m, x, s, p);
      for (int d = 0; d < 3; d++) d2 += PetscSqr(p[1][d] - p[0][d]);
      m->segmentLengths[s] = PetscSqrtReal(d2);
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshGetGeometry(ErmMesh m, const ErmGeometry **geom)
{
  PetscObjectState state;
  const PetscReal *x;
  PetscInt         todo;

  PetscFunctionBeginUser;
  PetscCheck(m->setup, m->comm, PETSC_ERR_ARG_WRONGSTATE, "Call ErmMeshSetUp first");
  PetscCall(PetscObjectStateGet((PetscObject)m->X, &state));
  if (state != m->geom_state) m->geom_valid = 0;
  todo = ErmGeometryRequired(m) & ~m->geom_valid;
  if (todo) {
    PetscInt done = 0;
    PetscCall(ErmMeshGetLocalCoordinates(m, &x));
    if (todo & (ERM_GEOM_FACE_AREA_GRADIENTS | ERM_GEOM_VERTEX_INTEGRATED_MEAN_CURVATURE_NORMALS)) PetscCall(ErmGeometryComputeAreaGradients(m, x, todo, &done));
    PetscCall(ErmGeometryComputeFaces(m, x, todo & ~done));
    PetscCall(ErmGeometryComputeVertices(m, x, todo & ~done));
    PetscCall(ErmGeometryComputeLengths(m, x, todo));
    PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
    for (int i = 0; i < ERM_GEOM_NQUANTITIES; i++)
      if (todo & (1 << i)) m->geom_counts[i]++;
    m->geom_valid |= todo;
    m->geom_state = state;
  }
  m->geom.faceAreas                            = (m->geom_valid & ERM_GEOM_FACE_AREAS) ? m->faceAreas : NULL;
  m->geom.faceNormals                          = (m->geom_valid & ERM_GEOM_FACE_NORMALS) ? m->faceNormals : NULL;
  m->geom.faceAreaGradients                    = (m->geom_valid & ERM_GEOM_FACE_AREA_GRADIENTS) ? m->faceAreaGradients : NULL;
  m->geom.vertexDualAreas                      = (m->geom_valid & ERM_GEOM_VERTEX_DUAL_AREAS) ? m->vertexDualAreas : NULL;
  m->geom.vertexNormals                        = (m->geom_valid & ERM_GEOM_VERTEX_NORMALS) ? m->vertexNormals : NULL;
  m->geom.halfedgeCotans                       = (m->geom_valid & ERM_GEOM_HALFEDGE_COTANS) ? m->halfedgeCotans : NULL;
  m->geom.vertexIntegratedMeanCurvatureNormals = (m->geom_valid & ERM_GEOM_VERTEX_INTEGRATED_MEAN_CURVATURE_NORMALS) ? m->vertexIntegratedMeanCurvatureNormals : NULL;
  m->geom.vertexAngleSums                      = (m->geom_valid & ERM_GEOM_VERTEX_ANGLE_SUMS) ? m->vertexAngleSums : NULL;
  m->geom.edgeLengths                          = (m->geom_valid & ERM_GEOM_EDGE_LENGTHS) ? m->edgeLengths : NULL;
  m->geom.segmentLengths                       = (m->geom_valid & ERM_GEOM_SEGMENT_LENGTHS) ? m->segmentLengths : NULL;
  *geom                                        = &m->geom;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshGetArea(ErmMesh m, PetscReal *area)
{
  const ErmGeometry *g;
  PetscReal          a = 0;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshRequireGeometry(m, ERM_GEOM_FACE_AREAS));
  PetscCall(ErmMeshGetGeometry(m, &g));
  for (PetscInt f = 0; f < m->nf_owned; f++) a += g->faceAreas[f];
  PetscCall(ErmMeshReleaseGeometry(m, ERM_GEOM_FACE_AREAS));
  PetscCall(MPIU_Allreduce(&a, area, 1, MPIU_REAL, MPIU_SUM, m->comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Enclosed volume: the side the normals point away from. For a surface that wraps through the
   periodic cell this is Surface Evolver's torus volume (kernels/volume.h), defined up to a
   multiple of the cell volume; it is folded into [0, cell volume) when the cell is periodic in
   all three directions. */
PetscErrorCode ErmMeshGetVolume(ErmMesh m, PetscReal *volume)
{
  const PetscReal *x;
  PetscReal        v = 0, Vcell = m->L[0] * m->L[1] * m->L[2];

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  PetscCall(ErmMeshAddVolume(m, x, 1, &v, NULL, NULL));
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  PetscCall(MPIU_Allreduce(&v, volume, 1, MPIU_REAL, MPIU_SUM, m->comm));
  if (m->periodic[0] && m->periodic[1] && m->periodic[2] && Vcell > 0) *volume -= Vcell * PetscFloorReal(*volume / Vcell);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A closed surface divides the periodic cell into two sides only if its total vector area
   vanishes (it is the derivative of the volume under a rigid translation). A single flat sheet
   in a 3-periodic cell does not: it has one side, and no volume to hold or press. */
PetscErrorCode ErmMeshCheckEnclosesVolume(ErmMesh m, const char what[])
{
  const PetscReal *x;
  PetscReal        l[4] = {0, 0, 0, 0}, g[4];

  PetscFunctionBeginUser;
  if (m->content_volume) PetscFunctionReturn(PETSC_SUCCESS); /* an open body with a fixed boundary has Surface Evolver's volume (volume.c) */
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  for (PetscInt f = 0; f < m->nf_owned; f++) {
    PetscReal p[3][3], n[3];
    ErmFaceCorners(m, x, f, p);
    erm_kern_normal(p, n);
    for (int d = 0; d < 3; d++) l[d] += 0.5 * n[d];
    l[3] += 0.5 * PetscSqrtReal(erm_kern_dot(n, n));
  }
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  PetscCall(MPIU_Allreduce(l, g, 4, MPIU_REAL, MPIU_SUM, m->comm));
  PetscCheck(PetscSqrtReal(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]) <= 1e-10 * g[3], m->comm, PETSC_ERR_SUP, "%s needs a surface that divides the cell into two sides; this one has total vector area (%g, %g, %g), so it encloses no volume (e.g. a single periodic sheet)", what, (double)g[0], (double)g[1], (double)g[2]);
  PetscFunctionReturn(PETSC_SUCCESS);
}
