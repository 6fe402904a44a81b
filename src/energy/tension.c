/* tension: mu * area, summed over faces with the exact triangle-area derivatives. */
#include <ermorph/private/energyimpl.h>
#include <ermorph/private/kernels/triangle.h>

static PetscErrorCode ErmTensionSetFromOptions(ErmTerm t)
{
  PetscFunctionBeginUser;
  PetscCall(ErmTermOptionsReal(t, "Energy term tension (MODEL.md)", "-mu", "Surface tension: mu * area", (PetscReal *)t->data));
  PetscFunctionReturn(PETSC_SUCCESS);
}

typedef struct {
  PetscReal mu;           /* first: ErmTermNeededCoupling and the options read the data as the coupling */
  char      runaway[192]; /* what a descent driven by mu < 0 is, with bending's kappa */
} ErmTension;

/* Built when mu != 0 and there are faces. With mu < 0 a height mode of wavenumber q costs
   kappa q^4 + mu q^2 per area (MODEL.md, flat sheet): without bending every wavelength lowers E
   (the finest, the mesh scale, fastest); with kappa > 0 only those longer than 2 pi sqrt(kappa/|mu|),
   and large folds still make E unbounded below. */
static PetscErrorCode ErmTensionNeeded(ErmTerm t, ErmMesh m, PetscBool *needed)
{
  ErmTension *d     = (ErmTension *)t->data;
  PetscReal   kappa = 0;
  char        msg[256];

  PetscFunctionBeginUser;
  PetscCall(ErmTermNeededCoupling(t, m->nf_global, NULL, needed));
  if (!(*needed && d->mu < 0)) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmEnergyGetCoefficient(t->energy, "kappa", &kappa));
  if (kappa > 0) {
    const PetscReal lc = 2 * PETSC_PI * PetscSqrtReal(kappa / -d->mu);
    PetscCall(PetscSNPrintf(d->runaway, sizeof(d->runaway), "negative surface tension: the area grows without bound by folds longer than 2 pi sqrt(kappa/|mu|) = %g", (double)lc));
    PetscCall(PetscSNPrintf(msg, sizeof(msg), "-mu %g < 0 with -kappa %g: height modes of wavelength above 2 pi sqrt(kappa/|mu|) = %g lower the energy (a flat sheet is stable only in a cell narrower than that), and large folds make it unbounded below", (double)d->mu, (double)kappa, (double)lc));
  } else {
    PetscCall(PetscStrncpy(d->runaway, "negative surface tension: the area grows without bound, wrinkling at the mesh scale (no bending resists it)", sizeof(d->runaway)));
    PetscCall(PetscSNPrintf(msg, sizeof(msg), "-mu %g < 0 without bending: the area can grow without bound (wrinkling at the mesh scale)", (double)d->mu));
  }
  t->runaway = d->runaway;
  PetscCall(ErmTermWarn(t, PETSC_TRUE, msg, 0)); /* msg has no conversions */
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Face areas from the geometry cache; the gradient from the corners, or in bending's face pass. */
static PetscErrorCode ErmTensionEnergyGradient(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal *E, PetscReal grad[])
{
  const PetscReal    mu = *(PetscReal *)t->data;
  PetscReal          e  = 0;
  const ErmGeometry *geo;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetGeometry(m, &geo));
  for (PetscInt f = 0; f < m->nf_owned; f++) e += geo->faceAreas[f];
  *E += mu * e;
  if (!grad || ErmEnergyFusedTension(t->energy) != 0) PetscFunctionReturn(PETSC_SUCCESS); /* in bending's face pass */
  for (PetscInt f = 0; f < m->nf_owned; f++) {
    const PetscInt *fv = &m->fv[3 * f];
    PetscReal       p[3][3], A, g[9];
    ErmFaceCorners(m, x, f, p);
    ErmTriangleAreaGradient(p, &A, g);
    for (int k = 0; k < 3; k++)
      for (int d = 0; d < 3; d++) grad[3 * fv[k] + d] += mu * g[3 * k + d];
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmTensionHessian(ErmTerm t, ErmMesh m, const PetscReal x[], Mat H)
{
  const PetscReal mu = *(PetscReal *)t->data;

  PetscFunctionBeginUser;
  if (ErmEnergyFusedTension(t->energy) != 0) PetscFunctionReturn(PETSC_SUCCESS); /* in bending's face pass */
  for (PetscInt f = 0; f < m->nf_owned; f++) {
    PetscReal p[3][3], Hf[81];
    ErmFaceCorners(m, x, f, p);
    ErmTriangleAreaHessian(p, Hf);
    for (int i = 0; i < 81; i++) Hf[i] *= mu;
    PetscCall(ErmMatAddFaceBlock(H, m, f, 1, Hf));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermCreate_Tension(ErmTerm t)
{
  ErmTension *d;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&d)); /* mu defaults to 0; the runaway message is set when the term is needed */
  t->data = d;
  PetscCall(ErmTermAddCoefficient(t, "mu", &d->mu));
  t->coupling = ERM_COUPLING_FACE;
  t->hessian_blocks = PETSC_TRUE;
  t->geometry = ERM_GEOM_FACE_AREAS;
  t->ops      = (ErmTermOps){.setfromoptions = ErmTensionSetFromOptions, .needed = ErmTensionNeeded, .energy_gradient = ErmTensionEnergyGradient, .hessian = ErmTensionHessian};
  PetscFunctionReturn(PETSC_SUCCESS);
}
