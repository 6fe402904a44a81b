/* pressure: -p * enclosed volume. The volume is Surface Evolver's torus volume
   (kernels/volume.h): for closed surfaces sum p0 . (p1 x p2) / 6, and for surfaces that wrap
   through the periodic cell the same with edge-wrap corrections, so it is the volume on one side
   of the sheet up to a constant, with exact derivatives. */
#include <ermorph/private/energyimpl.h>
#include <ermorph/private/kernels/volume.h>

static PetscErrorCode ErmPressureNeeded(ErmTerm t, ErmMesh m, PetscBool *needed)
{
  PetscInt nbe;

  PetscFunctionBeginUser;
  *needed = (t->params->pressure != 0 && m->nf_global > 0) ? PETSC_TRUE : PETSC_FALSE;
  if (!*needed) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmMeshGetSizes(m, NULL, NULL, &nbe, NULL));
  PetscCheck(nbe == 0, m->comm, PETSC_ERR_SUP, "-pressure needs a closed surface (in the periodic cell): this one has %" PetscInt_FMT " free edges and encloses no volume", nbe);
  PetscCall(ErmMeshCheckEnclosesVolume(m, "-pressure"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmPressureEnergyGradient(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal *E, PetscReal grad[])
{
  const PetscReal p = t->params->pressure;
  PetscReal       V = 0;

  PetscFunctionBeginUser;
  for (PetscInt f = 0; f < m->nf; f++) {
    PetscReal c[3][3], a[3][3], Vf, g[9];
    ErmFaceWrappedCorners(m, x, f, c, a);
    ErmTriangleTorusVolumeDerivatives(c, a, &Vf, grad ? g : NULL, NULL);
    V += Vf;
    if (!grad) continue;
    for (int k = 0; k < 3; k++)
      for (int d = 0; d < 3; d++) grad[3 * m->fv[3 * f + k] + d] -= p * g[3 * k + d];
  }
  *E -= p * V;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmPressureHessian(ErmTerm t, ErmMesh m, const PetscReal x[], Mat H)
{
  const PetscReal p = t->params->pressure;

  PetscFunctionBeginUser;
  for (PetscInt f = 0; f < m->nf; f++) {
    PetscReal c[3][3], a[3][3], Hf[81];
    ErmFaceWrappedCorners(m, x, f, c, a);
    ErmTriangleTorusVolumeDerivatives(c, a, NULL, NULL, Hf);
    for (int i = 0; i < 81; i++) Hf[i] *= -p;
    PetscCall(ErmMatAddBlocks(H, 3, &m->fv[3 * f], Hf));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermCreate_Pressure(ErmTerm t)
{
  PetscFunctionBeginUser;
  t->coupling            = ERM_COUPLING_FACE;
  t->ops.needed          = ErmPressureNeeded;
  t->ops.energy_gradient = ErmPressureEnergyGradient;
  t->ops.hessian         = ErmPressureHessian;
  PetscFunctionReturn(PETSC_SUCCESS);
}
