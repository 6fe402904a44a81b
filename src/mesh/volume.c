/* The enclosed volume with its exact derivatives, shared by the pressure term, the volume
   constraint and ErmMeshGetVolume: Surface Evolver's torus volume (kernels/volume.h), which for a
   surface that does not wrap is sum p0 . (p1 x p2) / 6. */
#include <ermorph/private/meshimpl.h>
#include <ermorph/private/kernels/volume.h>

PetscErrorCode ErmMeshAddVolume(ErmMesh m, const PetscReal x[], PetscReal coef, PetscReal *V, PetscReal grad[], Mat H)
{
  PetscReal v = 0;

  PetscFunctionBeginUser;
  for (PetscInt f = 0; f < m->nf_owned; f++) {
    PetscReal c[3][3], a[3][3], Vf, g[9], Hf[81];
    ErmFaceWrappedCorners(m, x, f, c, a);
    ErmTriangleTorusVolumeDerivatives(c, a, &Vf, grad ? g : NULL, H ? Hf : NULL);
    v += Vf;
    if (grad)
      for (int k = 0; k < 3; k++)
        for (int d = 0; d < 3; d++) grad[3 * m->fv[3 * f + k] + d] += coef * g[3 * k + d];
    if (H) {
      for (int i = 0; i < 81; i++) Hf[i] *= coef;
      PetscCall(MatSetValuesBlockedLocal(H, 3, &m->fv[3 * f], 3, &m->fv[3 * f], Hf, ADD_VALUES));
    }
  }
  if (V) *V += coef * v;
  PetscFunctionReturn(PETSC_SUCCESS);
}
