/* tubule: Gamma * length of the tubule segments (Gamma defaults to 2 gamma: two merged edges). */
#include <ermorph/private/energyimpl.h>

static PetscErrorCode ErmTubuleNeeded(ErmTerm t, ErmMesh m, PetscBool *needed)
{
  PetscFunctionBeginUser;
  *needed = (t->params->Gamma != 0 && m->ns_global > 0) ? PETSC_TRUE : PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmTubuleEnergyGradient(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal *E, PetscReal grad[])
{
  PetscFunctionBeginUser;
  for (PetscInt s = 0; s < m->ns_owned; s++) {
    PetscReal q[2][3];
    ErmSegmentEnds(m, x, s, q);
    if (!ErmLengthAdd(t->params->Gamma, q, &m->sv[2 * s], E, grad)) {
      PetscCall(PetscSNPrintf(t->bad, sizeof(t->bad), "tubule segment %" PetscInt_FMT " has zero length", s + 1));
      PetscFunctionReturn(PETSC_SUCCESS);
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmTubuleHessian(ErmTerm t, ErmMesh m, const PetscReal x[], Mat H)
{
  PetscFunctionBeginUser;
  for (PetscInt s = 0; s < m->ns_owned; s++) {
    PetscReal q[2][3];
    ErmSegmentEnds(m, x, s, q);
    PetscCall(ErmLengthAddHessian(t->params->Gamma, q, &m->sv[2 * s], H));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermCreate_Tubule(ErmTerm t)
{
  PetscFunctionBeginUser;
  t->coupling            = ERM_COUPLING_SEGMENT;
  t->ops.needed          = ErmTubuleNeeded;
  t->ops.energy_gradient = ErmTubuleEnergyGradient;
  t->ops.hessian         = ErmTubuleHessian;
  PetscFunctionReturn(PETSC_SUCCESS);
}
