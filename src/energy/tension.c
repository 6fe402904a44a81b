/* tension: mu * area, summed over faces with the exact triangle-area derivatives. */
#include <ermorph/private/energyimpl.h>
#include <ermorph/private/kernels/triangle.h>

static PetscErrorCode ErmTensionSetFromOptions(ErmTerm t)
{
  PetscFunctionBeginUser;
  PetscCall(ErmTermOptionsReal(t, "Energy term tension (MODEL.md)", "-mu", "Surface tension: mu * area", (PetscReal *)t->data));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Built when mu != 0 and there are faces. */
static PetscErrorCode ErmTensionNeeded(ErmTerm t, ErmMesh m, PetscBool *needed)
{
  PetscFunctionBeginUser;
  PetscCall(ErmTermNeededCoupling(t, m->nf_global, "-mu %g < 0: the area can grow without bound (wrinkling at the mesh scale)", needed));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Face areas and their gradients from the geometry cache (the fused face pass bending shares). */
static PetscErrorCode ErmTensionEnergyGradient(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal *E, PetscReal grad[])
{
  const PetscReal    mu = *(PetscReal *)t->data;
  PetscReal          e  = 0;
  const ErmGeometry *geo;

  PetscFunctionBeginUser;
  (void)x;
  PetscCall(ErmMeshGetGeometry(m, &geo));
  for (PetscInt f = 0; f < m->nf_owned; f++) e += geo->faceAreas[f];
  *E += mu * e;
  if (!grad) PetscFunctionReturn(PETSC_SUCCESS);
  for (PetscInt f = 0; f < m->nf_owned; f++) {
    const PetscInt  *fv = &m->fv[3 * f];
    const PetscReal *g  = &geo->faceAreaGradients[9 * f];
    for (int k = 0; k < 3; k++)
      for (int d = 0; d < 3; d++) grad[3 * fv[k] + d] += mu * g[3 * k + d];
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmTensionHessian(ErmTerm t, ErmMesh m, const PetscReal x[], Mat H)
{
  const PetscReal mu = *(PetscReal *)t->data;

  PetscFunctionBeginUser;
  for (PetscInt f = 0; f < m->nf_owned; f++) {
    PetscReal p[3][3], Hf[81];
    ErmFaceCorners(m, x, f, p);
    ErmTriangleAreaHessian(p, Hf);
    for (int i = 0; i < 81; i++) Hf[i] *= mu;
    PetscCall(ErmMatAddBlocks(H, 3, &m->fv[3 * f], Hf));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermCreate_Tension(ErmTerm t)
{
  PetscFunctionBeginUser;
  PetscCall(ErmTermCreateCoupling(t, "mu", "negative surface tension: the area grows without bound, wrinkling at the mesh scale"));
  t->coupling = ERM_COUPLING_FACE;
  t->geometry = ERM_GEOM_FACE_AREA_GRADIENTS;
  t->ops      = (ErmTermOps){.setfromoptions = ErmTensionSetFromOptions, .needed = ErmTensionNeeded, .energy_gradient = ErmTensionEnergyGradient, .hessian = ErmTensionHessian};
  PetscFunctionReturn(PETSC_SUCCESS);
}
