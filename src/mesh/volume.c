/* The enclosed volume with its exact derivatives, shared by the pressure term, the volume
   constraints and ErmMeshGetVolume: Surface Evolver's torus volume (kernels/volume.h), which for a
   surface that does not wrap is sum p0 . (p1 x p2) / 6. A body's volume counts its boundary faces
   with sign: + where the body is behind the face (the normal points out of it), - in front.

   Content volume (m->content_volume, an open Surface Evolver body such as catbody.fe): SE's volume
   of an open surface is Int z dx dy = sum over faces of mean(z) x (signed area projected on xy),
   plus volconst. Per face it is the divergence form plus the flux of the divergence-free field
   (x/3, y/3, -2z/3) through the three vertical walls below the face's edges; the walls of an edge
   shared by two faces cancel, so the two volumes differ by a function of the boundary vertices
   alone. With every boundary vertex fixed (the loader's condition) that difference is constant
   in a relaxation: the value is SE's, the derivatives the divergence form's, exact on every free
   vertex. Nothing changes for other meshes. */
#include <ermorph/private/meshimpl.h>
#include <ermorph/private/kernels/volume.h>

/* The sign with which face f counts in body b's volume (b < 0: every face, +1). */
static PetscReal ErmFaceBodySign(ErmMesh m, PetscInt f, PetscInt b)
{
  const ErmVertexTag *t;

  if (b < 0) return 1;
  if (!m->vtag) return 0;
  t = &m->vtag[m->fv[3 * f]];
  return (PetscReal)((t->body[0] == b) - (t->body[1] == b));
}

/* Int z dx dy over the triangle (not periodic): mean z times the signed area projected on xy. */
static inline PetscReal ErmTriangleContentVolume(const PetscReal p[3][3])
{
  const PetscReal axy = 0.5 * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]));
  return (p[0][2] + p[1][2] + p[2][2]) / 3 * axy;
}

static inline PetscBool ErmFaceWraps(const PetscReal a[3][3])
{
  for (int k = 0; k < 3; k++)
    for (int d = 0; d < 3; d++)
      if (a[k][d] != 0) return PETSC_TRUE;
  return PETSC_FALSE;
}

/* Face f's off-diagonal 3 x 3 blocks (the diagonal ones of a volume Hessian vanish) straight into a
   SeqAIJ matrix's values (rows ia, columns ja, values a; l2g the block local-to-global map):
   MatSetValuesBlockedLocal cost 4,800 instructions a face (Schwarz P at fixed volume, 17% of a
   relaxation, docs/benchmarks-speed.md). A block row's three scalar rows share their columns. False
   when a block is not in the pattern; then nothing was added. */
static PetscBool ErmFaceAddBlocksAIJ(const PetscInt v[3], const PetscInt l2g[], const PetscInt ia[], const PetscInt ja[], PetscScalar a[], const PetscReal Hf[81])
{
  PetscInt off[27];

  for (int i = 0; i < 3; i++) {
    const PetscInt row = 3 * l2g[v[i]];
    for (int j = 0; j < 3; j++) {
      const PetscInt col = 3 * l2g[v[j]];
      PetscInt       lo = ia[row], hi = ia[row + 1] - 1;
      if (i == j) continue;
      while (lo < hi) { /* the first column >= col */
        const PetscInt mid = (lo + hi) / 2;
        if (ja[mid] < col) lo = mid + 1;
        else hi = mid;
      }
      for (int r = 0; r < 3; r++) {
        const PetscInt p = ia[row + r] + lo - ia[row];
        if (p + 2 >= ia[row + r + 1] || ja[p] != col || ja[p + 2] != col + 2) return PETSC_FALSE;
        off[9 * i + 3 * r + j] = p;
      }
    }
  }
  for (int i = 0; i < 3; i++)
    for (int r = 0; r < 3; r++)
      for (int j = 0; j < 3; j++)
        if (i != j)
          for (int c = 0; c < 3; c++) a[off[9 * i + 3 * r + j] + c] += Hf[9 * (3 * i + r) + 3 * j + c];
  return PETSC_TRUE;
}

PetscErrorCode ErmMeshAddBodyVolume(ErmMesh m, const PetscReal x[], PetscInt b, PetscReal coef, PetscReal *V, PetscReal grad[], Mat H)
{
  PetscReal              v   = 0;
  PetscBool              aij = PETSC_FALSE, done = PETSC_FALSE, assembled = PETSC_FALSE;
  PetscInt               nrow;
  const PetscInt        *ia = NULL, *ja = NULL, *l2g = NULL;
  PetscScalar           *a  = NULL;
  ISLocalToGlobalMapping map = NULL;

  PetscFunctionBeginUser;
  if (H) PetscCall(PetscObjectTypeCompare((PetscObject)H, MATSEQAIJ, &aij));
  if (aij) PetscCall(MatAssembled(H, &assembled));
  if (aij && assembled) PetscCall(MatGetLocalToGlobalMapping(H, &map, NULL));
  if (map) {
    PetscCall(MatGetRowIJ(H, 0, PETSC_FALSE, PETSC_FALSE, &nrow, &ia, &ja, &done));
    if (done) {
      PetscCall(ISLocalToGlobalMappingGetBlockIndices(map, &l2g));
      PetscCall(MatSeqAIJGetArray(H, &a));
    }
  }
  for (PetscInt f = 0; f < m->nf_owned; f++) {
    PetscReal c[3][3], av[3][3], Vf, g[9], Hf[81], s = ErmFaceBodySign(m, f, b), cs = coef * s;
    if (s == 0) continue;
    ErmFaceWrappedCorners(m, x, f, c, av);
    if (ErmFaceWraps(av)) ErmTriangleTorusVolumeDerivatives(c, av, &Vf, grad ? g : NULL, H ? Hf : NULL);
    else ErmTriangleVolumeDerivatives(c, &Vf, grad ? g : NULL, H ? Hf : NULL); /* the same without wraps, at a third of the cost */
    if (b < 0 && m->content_volume) Vf = ErmTriangleContentVolume(c);
    v += s * Vf;
    if (grad)
      for (int k = 0; k < 3; k++)
        for (int d = 0; d < 3; d++) grad[3 * m->fv[3 * f + k] + d] += cs * g[3 * k + d];
    if (H) {
      for (int i = 0; i < 81; i++) Hf[i] *= cs;
      if (a && ErmFaceAddBlocksAIJ(&m->fv[3 * f], l2g, ia, ja, a, Hf)) continue;
      if (a) { /* outside the pattern: a new nonzero may move the values, so the rest goes through MatSetValues */
        PetscCall(MatSeqAIJRestoreArray(H, &a));
        PetscCall(MatRestoreRowIJ(H, 0, PETSC_FALSE, PETSC_FALSE, &nrow, &ia, &ja, &done));
        ia = NULL;
      }
      PetscCall(MatSetValuesBlockedLocal(H, 3, &m->fv[3 * f], 3, &m->fv[3 * f], Hf, ADD_VALUES));
    }
  }
  if (a) PetscCall(MatSeqAIJRestoreArray(H, &a));
  if (l2g) PetscCall(ISLocalToGlobalMappingRestoreBlockIndices(map, &l2g));
  if (ia) PetscCall(MatRestoreRowIJ(H, 0, PETSC_FALSE, PETSC_FALSE, &nrow, &ia, &ja, &done));
  if (V) *V += coef * v;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static inline PetscReal ErmTriple(const PetscReal a[3], const PetscReal b[3], const PetscReal c[3])
{
  return a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2]) + a[2] * (b[0] * c[1] - b[1] * c[0]);
}

PetscErrorCode ErmMeshAddBodyVolumeCubic(ErmMesh m, const PetscReal x[], const PetscReal w[], PetscInt b, PetscReal c[4])
{
  PetscFunctionBeginUser;
  for (PetscInt f = 0; f < m->nf_owned; f++) {
    PetscReal p[3][3], q[3][3], a[3][3], t[4], s = ErmFaceBodySign(m, f, b);
    PetscBool wraps;
    if (s == 0) continue;
    ErmFaceWrappedCorners(m, x, f, p, a);
    wraps = ErmFaceWraps(a);
    for (int k = 0; k < 3; k++)
      for (int d = 0; d < 3; d++) q[k][d] = w[3 * m->fv[3 * f + k] + d];
    /* 6 V = [x0,x1,x2] + sum_i (1/2)[c_i, x_i, x_i+1] + [x_i, a_i+2, a_i], c_i = a_i+1 - a_i+2 (kernels/volume.h), at x + s w */
    t[0] = ErmTriple(p[0], p[1], p[2]);
    t[1] = ErmTriple(q[0], p[1], p[2]) + ErmTriple(p[0], q[1], p[2]) + ErmTriple(p[0], p[1], q[2]);
    t[2] = ErmTriple(p[0], q[1], q[2]) + ErmTriple(q[0], p[1], q[2]) + ErmTriple(q[0], q[1], p[2]);
    t[3] = ErmTriple(q[0], q[1], q[2]);
    for (int i = 0; i < 3 && wraps; i++) {
      const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
      PetscReal cc[3];
      for (int d = 0; d < 3; d++) cc[d] = a[i1][d] - a[i2][d];
      t[0] += 0.5 * ErmTriple(cc, p[i], p[i1]) + ErmTriple(p[i], a[i2], a[i]);
      t[1] += 0.5 * (ErmTriple(cc, q[i], p[i1]) + ErmTriple(cc, p[i], q[i1])) + ErmTriple(q[i], a[i2], a[i]);
      t[2] += 0.5 * ErmTriple(cc, q[i], q[i1]);
    }
    if (b < 0 && m->content_volume) t[0] = 6 * ErmTriangleContentVolume(p); /* w = 0 on the fixed boundary: only the value differs */
    for (int k = 0; k < 4; k++) c[k] += s * t[k] / 6;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshAddVolume(ErmMesh m, const PetscReal x[], PetscReal coef, PetscReal *V, PetscReal grad[], Mat H)
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshAddBodyVolume(m, x, -1, coef, V, grad, H));
  PetscFunctionReturn(PETSC_SUCCESS);
}
