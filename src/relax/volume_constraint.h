/* Fixed-volume constraints of the relaxation (src/relax/volume_constraint.c). Library only. */
#ifndef ERMORPH_VOLUME_CONSTRAINT_H
#define ERMORPH_VOLUME_CONSTRAINT_H

#include <ermorph/private/meshimpl.h>

/* k independent constraints V_i(X) = target_i (bodies, or body -1: the whole surface). Within a
   cycle X(u) = X0 + B u + W s(u), W = [w_1 .. w_k], w_i = B B^T dV_i(X0), with s solving the k
   constraints exactly (Newton). Then dX/du = P B, P = I - W A^-1 D^T, D = [dV_i], A = D^T W, and
   (dX/du)^T g = B^T (g - D lambda) with A^T lambda = W^T g: the Lagrange multipliers (pressures). */
typedef struct {
  PetscInt  k;
  PetscInt  body[ERM_MAX_VOLUME_CONSTRAINTS];
  PetscReal target[ERM_MAX_VOLUME_CONSTRAINTS]; /* as given */
  PetscReal raw[ERM_MAX_VOLUME_CONSTRAINTS];    /* this cycle's target as a raw torus volume (shifted by a multiple of the cell; a step towards it, ErmRelaxLimitVolumeStep) */
  PetscReal V0[ERM_MAX_VOLUME_CONSTRAINTS];     /* the raw volumes at the cycle's X0 */
  PetscReal lambda[ERM_MAX_VOLUME_CONSTRAINTS];
  PetscReal A[ERM_MAX_VOLUME_CONSTRAINTS * ERM_MAX_VOLUME_CONSTRAINTS]; /* A_ij = dV_i . w_j at the last point */
  Vec       w[ERM_MAX_VOLUME_CONSTRAINTS], dV[ERM_MAX_VOLUME_CONSTRAINTS];
  Vec       cw[ERM_MAX_VOLUME_CONSTRAINTS]; /* B^T dV_i(X0), w_i = B cw_i: the kernel of the exact constrained reduced Hessian */
  Vec       t3a, t3b; /* 3n work vectors */
  Vec       wl;       /* w_1 on the local vertices (owned + ghosts), for the one-constraint projection */
} ErmVolumeConstraint;

PETSC_INTERN PetscErrorCode ErmVolumeConstraintSetUp(ErmVolumeConstraint *, Vec X);
PETSC_INTERN PetscErrorCode ErmVolumeConstraintReset(ErmVolumeConstraint *);
/* At the start of a cycle (mesh at X0): the directions w_i and the raw targets. */
PETSC_INTERN PetscErrorCode ErmVolumeConstraintBeginCycle(ErmVolumeConstraint *, ErmMesh, Mat B, Vec X0);
/* X <- X + W s with V_i(X + W s) = target_i; the mesh is left at X with dV and A there. */
PETSC_INTERN PetscErrorCode ErmVolumeConstraintProject(ErmVolumeConstraint *, ErmMesh, Vec X, PetscBool *ok);
/* The multipliers at the last projected point, and G <- G - sum lambda_i dV_i. */
PETSC_INTERN PetscErrorCode ErmVolumeConstraintReduceGradient(ErmVolumeConstraint *, Vec G);
/* H <- H - sum lambda_i d2V_i (at the mesh's coordinates; H assembled again). */
PETSC_INTERN PetscErrorCode ErmVolumeConstraintAddHessian(ErmVolumeConstraint *, ErmMesh, Mat H);
/* y = B^T P^T H P B v. */
PETSC_INTERN PetscErrorCode ErmVolumeConstraintHessianMult(ErmVolumeConstraint *, Mat B, Mat H, Vec v, Vec y);

#endif
