/* pressure: -p * enclosed volume. The volume is Surface Evolver's torus volume
   (kernels/volume.h): for closed surfaces sum p0 . (p1 x p2) / 6, and for surfaces that wrap
   through the periodic cell the same with edge-wrap corrections, so it is the volume on one side
   of the sheet up to a constant, with exact derivatives. */
#include <ermorph/private/energyimpl.h>

static PetscErrorCode ErmPressureSetFromOptions(ErmTerm t)
{
  PetscFunctionBeginUser;
  PetscCall(ErmTermOptionsReal(t, "Energy term pressure (MODEL.md)", "-pressure", "Pressure: -p * enclosed volume", (PetscReal *)t->data));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Built when p != 0 and there are faces; then the surface must enclose a volume. */
static PetscErrorCode ErmPressureNeeded(ErmTerm t, ErmMesh m, PetscBool *needed)
{
  PetscInt nbe;

  PetscFunctionBeginUser;
  PetscCall(ErmTermNeededCoupling(t, m->nf_global, NULL, needed));
  if (!*needed) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmMeshGetSizes(m, NULL, NULL, &nbe, NULL));
  PetscCheck(nbe == 0, m->comm, PETSC_ERR_SUP, "-pressure needs a closed surface (in the periodic cell): this one has %" PetscInt_FMT " free edges and encloses no volume", nbe);
  PetscCall(ErmMeshCheckEnclosesVolume(m, "-pressure"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmPressureEnergyGradient(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal *E, PetscReal grad[])
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshAddVolume(m, x, -*(PetscReal *)t->data, E, grad, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmPressureHessian(ErmTerm t, ErmMesh m, const PetscReal x[], Mat H)
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshAddVolume(m, x, -*(PetscReal *)t->data, NULL, NULL, H));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermCreate_Pressure(ErmTerm t)
{
  PetscFunctionBeginUser;
  PetscCall(ErmTermCreateCoupling(t, "pressure", NULL));
  t->coupling = ERM_COUPLING_FACE;
  t->ops      = (ErmTermOps){.setfromoptions = ErmPressureSetFromOptions, .needed = ErmPressureNeeded, .energy_gradient = ErmPressureEnergyGradient, .hessian = ErmPressureHessian};
  PetscFunctionReturn(PETSC_SUCCESS);
}
