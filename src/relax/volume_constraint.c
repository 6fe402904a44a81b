/* Fixed-volume constraints of the relaxation: the exact projection X(u) and its derivatives for
   k independent body volumes (volume_constraint.h). One constraint is the single enclosed volume;
   several are Surface Evolver's bodies, of which ErmMeshGetVolumeConstraints has already dropped
   those the others imply (bodies filling the cell), so A = D^T W is nonsingular. */
#include "volume_constraint.h"
#include <ermorph/private/kernels/dense.h>

PetscErrorCode ErmVolumeConstraintSetUp(ErmVolumeConstraint *c, Vec X)
{
  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < c->k; i++) {
    PetscCall(VecDuplicate(X, &c->w[i]));
    PetscCall(VecDuplicate(X, &c->dV[i]));
  }
  PetscCall(VecDuplicate(X, &c->t3a));
  PetscCall(VecDuplicate(X, &c->t3b));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmVolumeConstraintReset(ErmVolumeConstraint *c)
{
  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < ERM_MAX_VOLUME_CONSTRAINTS; i++) {
    PetscCall(VecDestroy(&c->w[i]));
    PetscCall(VecDestroy(&c->dV[i]));
    PetscCall(VecDestroy(&c->cw[i]));
  }
  PetscCall(VecDestroy(&c->t3a));
  PetscCall(VecDestroy(&c->t3b));
  PetscCall(VecDestroy(&c->wl));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* V_i and dV_i at X (moves the mesh there), and A_ij = dV_i . w_j. */
static PetscErrorCode ErmVolumeConstraintEvaluate(ErmVolumeConstraint *c, ErmMesh m, Vec X, PetscReal V[])
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshSetCoordinates(m, X));
  for (PetscInt i = 0; i < c->k; i++) PetscCall(ErmMeshComputeBodyVolume(m, c->body[i], &V[i], c->dV[i]));
  for (PetscInt i = 0; i < c->k; i++) PetscCall(VecMDot(c->dV[i], c->k, c->w, &c->A[i * c->k]));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmVolumeConstraintBeginCycle(ErmVolumeConstraint *c, ErmMesh m, Mat B, Vec X0)
{
  PetscReal       V[ERM_MAX_VOLUME_CONSTRAINTS];
  const PetscReal Vcell = m->L[0] * m->L[1] * m->L[2];

  PetscFunctionBeginUser;
  PetscCall(ErmMeshSetCoordinates(m, X0));
  for (PetscInt i = 0; i < c->k; i++) {
    PetscCall(VecDestroy(&c->cw[i])); /* the gauge's size may change between cycles */
    PetscCall(MatCreateVecs(B, &c->cw[i], NULL));
    PetscCall(ErmMeshComputeBodyVolume(m, c->body[i], &V[i], c->dV[i]));
    PetscCall(MatMultTranspose(B, c->dV[i], c->cw[i]));
    PetscCall(MatMult(B, c->cw[i], c->w[i]));
    /* the torus volume is defined up to a multiple of the cell volume: aim at the nearest copy */
    c->raw[i] = c->target[i];
    if (m->periodic[0] && m->periodic[1] && m->periodic[2] && Vcell > 0) c->raw[i] -= Vcell * PetscFloorReal((c->target[i] - V[i]) / Vcell + 0.5);
    c->V0[i] = V[i];
  }
  if (c->k == 1) {
    if (!c->wl) PetscCall(VecDuplicate(m->g2l ? m->Xl : m->X, &c->wl));
    if (m->g2l) {
      PetscCall(VecScatterBegin(m->g2l, c->w[0], c->wl, INSERT_VALUES, SCATTER_FORWARD));
      PetscCall(VecScatterEnd(m->g2l, c->w[0], c->wl, INSERT_VALUES, SCATTER_FORWARD));
    } else PetscCall(VecCopy(c->w[0], c->wl));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* One constraint: V(X + s w) is a cubic in s, whose coefficients one pass over the faces gives.
   Newton on it from s = 0 takes the steps the loop below would take on the mesh (V' = dV . w), so
   it reaches the same root, and the loop's first evaluation then finds the volume met: one
   volume-and-gradient pass per projection instead of two or three (Schwarz P: 12% of a relaxation's
   instructions). X is left unchanged when the cubic gives no root to the tolerance. */
static PetscErrorCode ErmVolumeConstraintProjectCubic(ErmVolumeConstraint *c, ErmMesh m, Vec X, PetscReal tol)
{
  const PetscReal   *x;
  const PetscScalar *w;
  PetscReal          q[4] = {0, 0, 0, 0}, s = 0, F = 0, Fprev = PETSC_INFINITY;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshSetCoordinates(m, X));
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  PetscCall(VecGetArrayRead(c->wl, &w));
  PetscCall(ErmMeshAddBodyVolumeCubic(m, x, w, c->body[0], q));
  PetscCall(VecRestoreArrayRead(c->wl, &w));
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, q, 4, MPIU_REAL, MPIU_SUM, m->comm));
  for (PetscInt it = 0; it < 50; it++) {
    const PetscReal dF = q[1] + s * (2 * q[2] + 3 * s * q[3]);
    F                  = q[0] + s * (q[1] + s * (q[2] + s * q[3])) - c->raw[0];
    if (PetscIsInfOrNanReal(F) || PetscAbsReal(F) <= 0.01 * tol || PetscAbsReal(F) >= PetscAbsReal(Fprev)) break; /* met, or at round-off */
    if (!(PetscAbsReal(dF) > 0)) break;
    Fprev = F;
    s -= F / dF;
  }
  if (!PetscIsInfOrNanReal(s) && s != 0 && PetscAbsReal(F) <= tol) PetscCall(VecAXPY(X, s, c->w[0]));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Newton from s = 0 (the volumes are cubic in s). Starting from 0, not from the last trial point's
   s, keeps X(u) a function of u alone: after a wild trial Newton may reach another root. */
PetscErrorCode ErmVolumeConstraintProject(ErmVolumeConstraint *c, ErmMesh m, Vec X, PetscBool *ok)
{
  PetscFunctionBeginUser;
  *ok = PETSC_FALSE;
  if (c->k == 1 && c->wl) PetscCall(ErmVolumeConstraintProjectCubic(c, m, X, 1e-13 * PetscMax(PetscAbsReal(c->target[0]), PETSC_SMALL)));
  for (PetscInt it = 0; it < 30; it++) {
    PetscReal V[ERM_MAX_VOLUME_CONSTRAINTS], s[ERM_MAX_VOLUME_CONSTRAINTS], J[ERM_MAX_VOLUME_CONSTRAINTS * ERM_MAX_VOLUME_CONSTRAINTS];
    PetscBool done = PETSC_TRUE, finite = PETSC_TRUE;
    PetscCall(ErmVolumeConstraintEvaluate(c, m, X, V));
    for (PetscInt i = 0; i < c->k; i++) {
      if (PetscIsInfOrNanReal(V[i])) finite = PETSC_FALSE;
      if (PetscAbsReal(V[i] - c->raw[i]) > 1e-13 * PetscMax(PetscAbsReal(c->target[i]), PETSC_SMALL)) done = PETSC_FALSE;
      s[i] = -(V[i] - c->raw[i]);
    }
    if (!finite) break;
    if (done) {
      *ok = PETSC_TRUE;
      break;
    }
    for (PetscInt i = 0; i < c->k * c->k; i++) J[i] = c->A[i];
    if (ErmDenseSolve((int)c->k, J, s, 1e-14)) break;
    PetscCall(VecMAXPY(X, c->k, s, c->w));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmVolumeConstraintReduceGradient(ErmVolumeConstraint *c, Vec G)
{
  PetscReal At[ERM_MAX_VOLUME_CONSTRAINTS * ERM_MAX_VOLUME_CONSTRAINTS];

  PetscFunctionBeginUser;
  PetscCall(VecMDot(G, c->k, c->w, c->lambda));
  for (PetscInt i = 0; i < c->k; i++)
    for (PetscInt j = 0; j < c->k; j++) At[i * c->k + j] = c->A[j * c->k + i];
  PetscCheck(!ErmDenseSolve((int)c->k, At, c->lambda, 1e-14), PETSC_COMM_SELF, PETSC_ERR_NOT_CONVERGED, "The volume constraints are singular at this point (dV . w)");
  for (PetscInt i = 0; i < c->k; i++) c->lambda[i] = -c->lambda[i];
  PetscCall(VecMAXPY(G, c->k, c->lambda, c->dV));
  for (PetscInt i = 0; i < c->k; i++) c->lambda[i] = -c->lambda[i];
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmVolumeConstraintAddHessian(ErmVolumeConstraint *c, ErmMesh m, Mat H)
{
  const PetscReal *x;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  for (PetscInt i = 0; i < c->k; i++) PetscCall(ErmMeshAddBodyVolume(m, x, c->body[i], -c->lambda[i], NULL, NULL, H));
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  PetscCall(MatAssemblyBegin(H, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(H, MAT_FINAL_ASSEMBLY));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* P x = x - W A^-1 (D^T x), P^T y = y - D A^-T (W^T y) */
PetscErrorCode ErmVolumeConstraintHessianMult(ErmVolumeConstraint *c, Mat B, Mat H, Vec v, Vec y)
{
  PetscReal a[ERM_MAX_VOLUME_CONSTRAINTS], M[ERM_MAX_VOLUME_CONSTRAINTS * ERM_MAX_VOLUME_CONSTRAINTS];

  PetscFunctionBeginUser;
  PetscCall(MatMult(B, v, c->t3a));
  for (PetscInt i = 0; i < c->k; i++) PetscCall(VecDot(c->dV[i], c->t3a, &a[i]));
  for (PetscInt i = 0; i < c->k * c->k; i++) M[i] = c->A[i];
  PetscCheck(!ErmDenseSolve((int)c->k, M, a, 1e-14), PETSC_COMM_SELF, PETSC_ERR_NOT_CONVERGED, "The volume constraints are singular at this point (dV . w)");
  for (PetscInt i = 0; i < c->k; i++) a[i] = -a[i];
  PetscCall(VecMAXPY(c->t3a, c->k, a, c->w));
  PetscCall(MatMult(H, c->t3a, c->t3b));
  PetscCall(VecMDot(c->t3b, c->k, c->w, a));
  for (PetscInt i = 0; i < c->k; i++)
    for (PetscInt j = 0; j < c->k; j++) M[i * c->k + j] = c->A[j * c->k + i];
  PetscCheck(!ErmDenseSolve((int)c->k, M, a, 1e-14), PETSC_COMM_SELF, PETSC_ERR_NOT_CONVERGED, "The volume constraints are singular at this point (dV . w)");
  for (PetscInt i = 0; i < c->k; i++) a[i] = -a[i];
  PetscCall(VecMAXPY(c->t3b, c->k, a, c->dV));
  PetscCall(MatMultTranspose(B, c->t3b, y));
  PetscFunctionReturn(PETSC_SUCCESS);
}
