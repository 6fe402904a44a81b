/* Saddle escape: a converged cycle only knows |g| = 0. A flat sheet at mu < 0 in a cell wider than
   2 pi sqrt(kappa/|mu|) is such a stationary point with negative modes (kappa q^4 + mu q^2 < 0 for
   q = 2 pi / L), and Newton started exactly there never moves. So the converged end state is
   certified by the inertia of its reduced Hessian (one LDL^T factorisation when it is a minimum),
   and a saddle is left along its lowest mode (docs/relax.md, "Saddles"). */
#include "saddle.h"

PetscErrorCode ErmSaddleLowestMode(ErmEnergy e, PetscBool constrained, PetscReal tol, PetscReal lambda_ref, Vec mode, ErmSaddleInfo *info)
{
  ErmStability     S;
  ErmStabilityInfo si;
  PetscLogDouble   t0, t1;

  PetscFunctionBeginUser;
  PetscCall(PetscTime(&t0));
  info->index = 0;
  info->lambda = 0;
  PetscCall(ErmStabilityCreate(e, &S));
  PetscCall(ErmStabilitySetQuiet(S, PETSC_TRUE));
  if (constrained) PetscCall(ErmStabilitySetConstraint(S, NULL));
  /* the certificate alone first: a minimum costs one factorisation */
  PetscCall(ErmStabilitySetIndexOnly(S, PETSC_TRUE));
  PetscCall(ErmStabilitySolve(S));
  PetscCall(ErmStabilityGetInfo(S, &si));
  info->threshold = PetscMax(si.tolerance, tol * lambda_ref);
  if (si.negative_modes > 0) {
    const PetscReal *lambda;
    PetscInt         n;
    PetscCall(ErmStabilitySetIndexOnly(S, PETSC_FALSE));
    PetscCall(ErmStabilitySetNev(S, 1));
    PetscCall(ErmStabilitySolve(S));
    PetscCall(ErmStabilityGetEigenvalues(S, &n, &lambda, NULL));
    PetscCheck(n >= 1, PetscObjectComm((PetscObject)mode), PETSC_ERR_NOT_CONVERGED, "The saddle check found %" PetscInt_FMT " negative modes but the eigensolver computed none", si.negative_modes);
    if (lambda[0] < -info->threshold) {
      PetscReal vmax;
      info->index  = si.negative_modes;
      info->lambda = lambda[0];
      PetscCall(ErmStabilityGetMode(S, 0, mode));
      PetscCall(VecNorm(mode, NORM_INFINITY, &vmax));
      PetscCall(VecScale(mode, 1 / vmax));
    } else info->lambda = lambda[0];
  }
  PetscCall(ErmStabilityDestroy(&S));
  PetscCall(PetscTime(&t1));
  info->seconds = t1 - t0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSaddleLineSearch(ErmSaddleObjective f, void *ctx, Vec X0, PetscReal E0, Vec mode, PetscReal tmin, PetscReal tmax, Vec X, PetscReal *E, PetscReal *t)
{
  Vec Y;

  PetscFunctionBeginUser;
  PetscCall(VecDuplicate(X0, &Y));
  PetscCall(VecCopy(X0, X));
  *E = E0;
  *t = 0;
  for (int sign = 1; sign >= -1; sign -= 2) {
    PetscReal Eprev = E0;
    for (PetscReal s = tmin; s <= tmax; s *= 2) {
      PetscReal Es;
      PetscCall(VecWAXPY(Y, sign * s, mode, X0));
      PetscCall(f(ctx, Y, &Es));
      if (!(Es <= Eprev)) break; /* rising again (or a rejected point): the last one was this sign's best */
      Eprev = Es;
      if (Es < *E) {
        *E = Es;
        *t = sign * s;
        PetscCall(VecCopy(Y, X));
      }
    }
  }
  PetscCall(VecDestroy(&Y));
  PetscFunctionReturn(PETSC_SUCCESS);
}
