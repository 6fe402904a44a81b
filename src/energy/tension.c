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
  *needed = (*(PetscReal *)t->data != 0 && m->nf_global > 0) ? PETSC_TRUE : PETSC_FALSE;
  PetscCall(ErmTermWarn(t, *needed && *(PetscReal *)t->data < 0 ? PETSC_TRUE : PETSC_FALSE, "-mu %g < 0: the area can grow without bound (wrinkling at the mesh scale)", *(PetscReal *)t->data));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmTensionEnergyGradient(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal *E, PetscReal grad[])
{
  const PetscReal mu = *(PetscReal *)t->data;
  PetscReal       e  = 0;

  PetscFunctionBeginUser;
  for (PetscInt f = 0; f < m->nf_owned; f++) {
    PetscReal p[3][3], A, g[9];
    ErmFaceCorners(m, x, f, p);
    if (!grad) {
      e += ErmTriangleArea(p);
      continue;
    }
    ErmTriangleAreaGradient(p, &A, g);
    e += A;
    for (int k = 0; k < 3; k++)
      for (int d = 0; d < 3; d++) grad[3 * m->fv[3 * f + k] + d] += mu * g[3 * k + d];
  }
  *E += mu * e;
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
  PetscReal *mu;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&mu)); /* the term's data is its coupling mu, default 0 */
  t->data    = mu;
  t->runaway = "negative surface tension: the area grows without bound, wrinkling at the mesh scale";
  PetscCall(ErmTermAddCoefficient(t, "mu", mu));
  t->ops.setfromoptions  = ErmTensionSetFromOptions;
  t->coupling            = ERM_COUPLING_FACE;
  t->ops.needed          = ErmTensionNeeded;
  t->ops.energy_gradient = ErmTensionEnergyGradient;
  t->ops.hessian         = ErmTensionHessian;
  PetscFunctionReturn(PETSC_SUCCESS);
}
