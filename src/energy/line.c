/* line: gamma * length of the free (boundary) edges of the sheets. */
#include <ermorph/private/energyimpl.h>

static PetscErrorCode ErmLineSetFromOptions(ErmTerm t)
{
  PetscFunctionBeginUser;
  PetscCall(ErmTermOptionsReal(t, "Energy term line (MODEL.md)", "-gamma", "Line tension of free edges: gamma * edge length", (PetscReal *)t->data));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Built when gamma != 0 and the sheets have free edges. */
static PetscErrorCode ErmLineNeeded(ErmTerm t, ErmMesh m, PetscBool *needed)
{
  PetscInt nbe;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetSizes(m, NULL, NULL, &nbe, NULL));
  PetscCall(ErmTermNeededCoupling(t, nbe, "-gamma %g < 0: free edges can grow without bound", needed));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The unwrapped ends of boundary half-edge h and their vertices. */
static void ErmBoundaryHalfedge(ErmMesh m, const PetscReal x[], PetscInt h, PetscReal q[2][3], PetscInt v[2])
{
  PetscReal p[3][3];
  const int k = h % 3;

  ErmFaceCorners(m, x, h / 3, p);
  for (int d = 0; d < 3; d++) {
    q[0][d] = p[k][d];
    q[1][d] = p[(k + 1) % 3][d];
  }
  v[0] = ErmHalfedgeTail(m, h);
  v[1] = ErmHalfedgeHead(m, h);
}

static PetscErrorCode ErmLineEnergyGradient(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal *E, PetscReal grad[])
{
  PetscFunctionBeginUser;
  for (PetscInt h = 0; h < 3 * m->nf_owned; h++) {
    PetscReal q[2][3];
    PetscInt  v[2];
    if (m->he_twin[h] >= 0) continue;
    ErmBoundaryHalfedge(m, x, h, q, v);
    if (!ErmLengthAdd(*(PetscReal *)t->data, q, v, E, grad)) {
      PetscCall(PetscSNPrintf(t->bad, sizeof(t->bad), "free edge %" PetscInt_FMT "-%" PetscInt_FMT " has zero length", v[0] + 1, v[1] + 1));
      PetscFunctionReturn(PETSC_SUCCESS);
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmLineHessian(ErmTerm t, ErmMesh m, const PetscReal x[], Mat H)
{
  PetscFunctionBeginUser;
  for (PetscInt h = 0; h < 3 * m->nf_owned; h++) {
    PetscReal q[2][3];
    PetscInt  v[2];
    if (m->he_twin[h] >= 0) continue;
    ErmBoundaryHalfedge(m, x, h, q, v);
    PetscCall(ErmLengthAddHessian(*(PetscReal *)t->data, q, v, H));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermCreate_Line(ErmTerm t)
{
  PetscFunctionBeginUser;
  PetscCall(ErmTermCreateCoupling(t, "gamma", "negative line tension: the free edges grow without bound"));
  t->coupling = ERM_COUPLING_FACE;
  t->hessian_blocks = PETSC_TRUE;
  t->ops      = (ErmTermOps){.setfromoptions = ErmLineSetFromOptions, .needed = ErmLineNeeded, .energy_gradient = ErmLineEnergyGradient, .hessian = ErmLineHessian};
  PetscFunctionReturn(PETSC_SUCCESS);
}
