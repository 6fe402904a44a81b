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

PetscErrorCode ErmMeshAddBodyVolume(ErmMesh m, const PetscReal x[], PetscInt b, PetscReal coef, PetscReal *V, PetscReal grad[], Mat H)
{
  PetscReal v = 0;

  PetscFunctionBeginUser;
  for (PetscInt f = 0; f < m->nf_owned; f++) {
    PetscReal c[3][3], a[3][3], Vf, g[9], Hf[81], s = ErmFaceBodySign(m, f, b), cs = coef * s;
    if (s == 0) continue;
    ErmFaceWrappedCorners(m, x, f, c, a);
    ErmTriangleTorusVolumeDerivatives(c, a, &Vf, grad ? g : NULL, H ? Hf : NULL);
    v += s * Vf;
    if (grad)
      for (int k = 0; k < 3; k++)
        for (int d = 0; d < 3; d++) grad[3 * m->fv[3 * f + k] + d] += cs * g[3 * k + d];
    if (H) {
      for (int i = 0; i < 81; i++) Hf[i] *= cs;
      PetscCall(MatSetValuesBlockedLocal(H, 3, &m->fv[3 * f], 3, &m->fv[3 * f], Hf, ADD_VALUES));
    }
  }
  if (V) *V += coef * v;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshAddVolume(ErmMesh m, const PetscReal x[], PetscReal coef, PetscReal *V, PetscReal grad[], Mat H)
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshAddBodyVolume(m, x, -1, coef, V, grad, H));
  PetscFunctionReturn(PETSC_SUCCESS);
}
