/* gauss: kappa_G Int K dA = kappa_G [2 pi chi - sum over edge vertices (pi - angle sum)]
   (discrete Gauss-Bonnet with boundary, MODEL.md). On a closed or closed-periodic sheet this is
   the constant 2 pi chi kappa_G with zero gradient; with free edges it acts through the edge
   vertices' angle sums, i.e. the geodesic curvature of the edges. */
#include <ermorph/private/energyimpl.h>
#include <ermorph/private/kernels/angle.h>

typedef struct {
  PetscReal kappa_G;
} ErmGauss;

static PetscErrorCode ErmGaussSetFromOptions(ErmTerm t)
{
  ErmGauss *g = (ErmGauss *)t->data;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyGetCoefficient(t->energy, "kappa", &g->kappa_G)); /* MODEL.md: kappa_G = kappa */
  PetscCall(ErmTermOptionsReal(t, "Energy term gauss (MODEL.md)", "-kappa_G", "Gaussian modulus: kappa_G Int K dA (default: kappa)", &g->kappa_G));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Built when kappa_G != 0 and there are faces; it acts only where there are free edges, but a
   closed sheet's 2 pi chi kappa_G is part of the reported energy. */
static PetscErrorCode ErmGaussNeeded(ErmTerm t, ErmMesh m, PetscBool *needed)
{
  PetscFunctionBeginUser;
  *needed = (((ErmGauss *)t->data)->kappa_G != 0 && m->nf_global > 0) ? PETSC_TRUE : PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmGaussSetUp(ErmTerm t, ErmMesh m)
{
  const PetscReal kG = ((ErmGauss *)t->data)->kappa_G;
  PetscInt        nbe;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetSizes(m, NULL, NULL, &nbe, NULL));
  PetscCall(ErmTermWarn(t, kG > 0 && nbe ? PETSC_TRUE : PETSC_FALSE, "-kappa_G %g > 0 with free edges: the energy may be unbounded below", kG));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmGaussEnergyGradient(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal *E, PetscReal grad[])
{
  const PetscReal kG = ((ErmGauss *)t->data)->kappa_G;
  PetscReal       e  = 0;
  PetscMPIInt     rank;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(m->comm, &rank));
  if (rank == 0) e = 2 * PETSC_PI * m->chi_global;
  for (PetscInt v = 0; v < m->nv_owned; v++)
    if (m->vflags[v] & ERM_VERTEX_EDGE && m->vflags[v] & ERM_VERTEX_SHEET) e -= PETSC_PI;
  for (PetscInt h = 0; h < 3 * m->nf; h++) {
    PetscReal p[3][3], theta, g[9];
    if (m->fv[h] >= m->nv_owned || !(m->vflags[m->fv[h]] & ERM_VERTEX_EDGE)) continue;
    ErmFaceCorners(m, x, h / 3, p);
    if (!grad) {
      e += ErmTriangleCornerAngle(p, h % 3);
      continue;
    }
    ErmTriangleCornerAngleGradient(p, h % 3, &theta, g);
    e += theta;
    for (int k = 0; k < 3; k++)
      for (int d = 0; d < 3; d++) grad[3 * m->fv[h - h % 3 + k] + d] += kG * g[3 * k + d];
  }
  *E += kG * e;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmGaussHessian(ErmTerm t, ErmMesh m, const PetscReal x[], Mat H)
{
  const PetscReal kG = ((ErmGauss *)t->data)->kappa_G;

  PetscFunctionBeginUser;
  for (PetscInt h = 0; h < 3 * m->nf; h++) {
    PetscReal p[3][3], Hc[81];
    if (m->fv[h] >= m->nv_owned || !(m->vflags[m->fv[h]] & ERM_VERTEX_EDGE)) continue;
    ErmFaceCorners(m, x, h / 3, p);
    ErmTriangleCornerAngleHessian(p, h % 3, Hc);
    for (int i = 0; i < 81; i++) Hc[i] *= kG;
    PetscCall(ErmMatAddBlocks(H, 3, &m->fv[h - h % 3], Hc));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermCreate_Gauss(ErmTerm t)
{
  ErmGauss *g;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&g));
  t->data    = g;
  t->runaway = "kappa_G > 0 with free edges: the edges' geodesic curvature grows without bound";
  PetscCall(ErmTermAddCoefficient(t, "kappa_G", &g->kappa_G));
  t->coupling = ERM_COUPLING_FACE;
  t->hessian_blocks = PETSC_TRUE;
  t->ops      = (ErmTermOps){.setfromoptions = ErmGaussSetFromOptions, .needed = ErmGaussNeeded, .setup = ErmGaussSetUp, .energy_gradient = ErmGaussEnergyGradient, .hessian = ErmGaussHessian};
  PetscFunctionReturn(PETSC_SUCCESS);
}
