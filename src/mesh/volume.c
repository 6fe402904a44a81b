/* The enclosed volume with its exact derivatives, shared by the pressure term, the volume
   constraints and ErmMeshGetVolume: Surface Evolver's torus volume (kernels/volume.h), which for a
   surface that does not wrap is sum p0 . (p1 x p2) / 6. A body's volume counts its boundary faces
   with sign: + where the body is behind the face (the normal points out of it), - in front. */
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

/* Face f's 3 x 3 blocks straight into a SeqAIJ matrix's values (rows ia, columns ja, values a; l2g
   the block local-to-global map): MatSetValuesBlockedLocal cost 4,800 instructions a face (Schwarz P
   at fixed volume, 17% of a relaxation, docs/benchmarks.md). False when a block is not in the
   pattern; then nothing was added. */
static PetscBool ErmFaceAddBlocksAIJ(const PetscInt v[3], const PetscInt l2g[], const PetscInt ia[], const PetscInt ja[], PetscScalar a[], const PetscReal Hf[81])
{
  PetscInt off[27];

  for (int i = 0; i < 3; i++)
    for (int r = 0; r < 3; r++) {
      const PetscInt row = 3 * l2g[v[i]] + r;
      for (int j = 0; j < 3; j++) {
        const PetscInt col = 3 * l2g[v[j]];
        PetscInt       lo = ia[row], hi = ia[row + 1] - 1;
        while (lo < hi) { /* the first column >= col */
          const PetscInt mid = (lo + hi) / 2;
          if (ja[mid] < col) lo = mid + 1;
          else hi = mid;
        }
        if (lo + 2 >= ia[row + 1] || ja[lo] != col || ja[lo + 2] != col + 2) return PETSC_FALSE;
        off[9 * i + 3 * r + j] = lo;
      }
    }
  for (int i = 0; i < 3; i++)
    for (int r = 0; r < 3; r++)
      for (int j = 0; j < 3; j++)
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
    ErmTriangleTorusVolumeDerivatives(c, av, &Vf, grad ? g : NULL, H ? Hf : NULL);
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

PetscErrorCode ErmMeshAddVolume(ErmMesh m, const PetscReal x[], PetscReal coef, PetscReal *V, PetscReal grad[], Mat H)
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshAddBodyVolume(m, x, -1, coef, V, grad, H));
  PetscFunctionReturn(PETSC_SUCCESS);
}
