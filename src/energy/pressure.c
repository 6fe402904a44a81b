/* pressure: -p * enclosed volume, V = sum over faces p0 . (p1 x p2) / 6, for closed surfaces.
   In a periodic cell this form depends on how faces are lifted across the cell, so a sheet that
   wraps is refused here; its volume on one side arrives with the volume constraint. */
#include <ermorph/private/energyimpl.h>
#include <ermorph/private/kernels/volume.h>

static PetscErrorCode ErmPressureNeeded(ErmTerm t, ErmMesh m, PetscBool *needed)
{
  PetscInt wraps = 0, g;

  PetscFunctionBeginUser;
  *needed = (t->params->pressure != 0 && m->nf_global > 0) ? PETSC_TRUE : PETSC_FALSE;
  if (!*needed) PetscFunctionReturn(PETSC_SUCCESS);
  for (PetscInt i = 0; i < 9 * m->nf && !wraps; i++) wraps = m->foff[i] != 0;
  PetscCall(MPIU_Allreduce(&wraps, &g, 1, MPIU_INT, MPI_MAX, m->comm));
  PetscCheck(!g && m->nbe == 0, m->comm, PETSC_ERR_SUP, "-pressure needs a closed surface that does not wrap through the periodic cell");
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmPressureEnergyGradient(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal *E, PetscReal grad[])
{
  const PetscReal p = t->params->pressure;
  PetscReal       V = 0;

  PetscFunctionBeginUser;
  for (PetscInt f = 0; f < m->nf; f++) {
    PetscReal c[3][3], Vf, g[9];
    ErmFaceCorners(m, x, f, c);
    if (!grad) {
      V += ErmTriangleVolume(c);
      continue;
    }
    ErmTriangleVolumeDerivatives(c, &Vf, g, NULL);
    V += Vf;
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
    PetscReal c[3][3], Vf, Hf[81];
    ErmFaceCorners(m, x, f, c);
    ErmTriangleVolumeDerivatives(c, &Vf, NULL, Hf);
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
