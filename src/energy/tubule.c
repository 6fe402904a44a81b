/* tubule: Gamma * length of the tubule segments (Gamma defaults to 2 gamma: two merged edges). */
#include <ermorph/private/energyimpl.h>

static PetscErrorCode ErmTubuleSetFromOptions(ErmTerm t)
{
  PetscReal *Gamma = (PetscReal *)t->data;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyGetCoefficient(t->energy, "gamma", Gamma));
  *Gamma *= 2; /* two merged edges */
  /* MODEL.md's Gamma: PETSc option names are case-insensitive, so "-Gamma" would be "-gamma" */
  PetscCall(ErmTermOptionsReal(t, "Energy term tubule (MODEL.md)", "-tubule_gamma", "Line tension of tubules, Gamma: Gamma * tubule length (default: 2 gamma)", Gamma));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Built when Gamma != 0 and there are tubule segments. */
static PetscErrorCode ErmTubuleNeeded(ErmTerm t, ErmMesh m, PetscBool *needed)
{
  PetscFunctionBeginUser;
  PetscCall(ErmTermNeededCoupling(t, m->ns_global, "-tubule_gamma %g < 0: tubules can grow without bound", needed));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmTubuleEnergyGradient(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal *E, PetscReal grad[])
{
  PetscFunctionBeginUser;
  for (PetscInt s = 0; s < m->ns_owned; s++) {
    PetscReal q[2][3];
    ErmSegmentEnds(m, x, s, q);
    if (!ErmLengthAdd(*(PetscReal *)t->data, q, &m->sv[2 * s], E, grad)) {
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
    PetscCall(ErmLengthAddHessian(*(PetscReal *)t->data, q, &m->sv[2 * s], H));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermCreate_Tubule(ErmTerm t)
{
  PetscFunctionBeginUser;
  PetscCall(ErmTermCreateCoupling(t, "Gamma", "negative tubule tension: the tubules grow without bound"));
  t->coupling = ERM_COUPLING_SEGMENT;
  t->hessian_blocks = PETSC_TRUE;
  t->ops      = (ErmTermOps){.setfromoptions = ErmTubuleSetFromOptions, .needed = ErmTubuleNeeded, .energy_gradient = ErmTubuleEnergyGradient, .hessian = ErmTubuleHessian};
  PetscFunctionReturn(PETSC_SUCCESS);
}
