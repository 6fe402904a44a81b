/* Saddle escape: a converged cycle only knows |g| = 0. A flat sheet at mu < 0 in a cell wider than
   2 pi sqrt(kappa/|mu|) is such a stationary point with negative modes (kappa q^4 + mu q^2 < 0 for
   q = 2 pi / L), and Newton started exactly there never moves. So the converged end state is
   certified by the inertia of its reduced Hessian (one LDL^T factorisation when it is a minimum,
   none when Newton's last one shows it), and a saddle is left along its lowest mode (docs/relax.md,
   "Saddles"). The count and the mode come from a check set by the layer above (the scene sets
   ErmStabilityModeCheck), as the relaxation sits below the stability analysis. */
#include "relaximpl.h"

/* E at X, X moved onto the constraints first (in place); PETSC_INFINITY for a rejected point. */
typedef PetscErrorCode (*ErmSaddleObjective)(void *ctx, Vec X, PetscReal *E);

typedef struct {
  PetscInt  index;     /* negative modes (the inertia certificate's count); 0 for a minimum */
  PetscReal lambda;    /* lowest eigenvalue of K v = lambda M v (when index > 0) */
  PetscReal threshold; /* an eigenvalue below -threshold counts as negative */
  PetscReal seconds;
} ErmSaddleInfo;

/* The lowest f(X0 + t mode) over t = +-tmin 2^k up to tmax, each sign expanded while f does not
   rise: X, E the best point (X projected by f); E = E0, X = X0, t = 0 when no step lowers f. */
static PetscErrorCode ErmSaddleLineSearch(ErmSaddleObjective f, void *ctx, Vec X0, PetscReal E0, Vec mode, PetscReal tmin, PetscReal tmax, Vec X, PetscReal *E, PetscReal *t)
{
  Vec Y;

  PetscFunctionBeginUser;
  PetscCheck(tmin > 0 && tmax >= tmin, PetscObjectComm((PetscObject)X0), PETSC_ERR_ARG_OUTOFRANGE, "Saddle line search: steps %g to %g", (double)tmin, (double)tmax);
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

/* E at X, X moved onto the volume constraints (directions of the last cycle's gauge). */
PetscErrorCode ErmRelaxSaddleObjective(void *ctx, Vec X, PetscReal *E)
{
  ErmRelax  r  = (ErmRelax)ctx;
  PetscBool ok = PETSC_TRUE;
  char      bad[256];

  PetscFunctionBeginUser;
  if (r->vconstrained) PetscCall(ErmVolumeConstraintProject(&r->vc, r->mesh, X, &ok));
  *E = PETSC_INFINITY;
  if (!ok) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, X, E, r->G));
  PetscCall(ErmEnergyGetBadGeometry(r->energy, bad, sizeof(bad)));
  if (bad[0] || PetscIsInfOrNanReal(*E)) *E = PETSC_INFINITY;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Newton's last factorisation of the reduced Hessian (MUMPS LDL^T, its count exact on several
   processes too: ICNTL(13) = 1, reduced.c) has no negative pivot: the cycle ended at a minimum,
   and the full count is not needed. With the volume constraints the factored matrix is
   B^T (H - sum lambda_i HV_i) B, of which the exact operator is a restriction to a subspace, so
   positive definiteness carries over. */
static PetscErrorCode ErmRelaxNewtonFactorDefinite(ErmRelax r, PetscBool *definite)
{
  KSP       ksp = NULL;
  PC        pc;
  PetscBool known;
  PetscInt  nneg, nlin = 0;

  PetscFunctionBeginUser;
  *definite = PETSC_FALSE;
  if (!r->tao) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(TaoGetLinearSolveIterations(r->tao, &nlin));
  PetscCall(TaoGetKSP(r->tao, &ksp));
  if (!ksp || nlin == 0) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmRelaxGetNewtonFactorPC(r, ksp, &pc));
  {
    /* NLS shifts the Hessian by a perturbation after an indefinite solve, and the inertia of K + shift
       I says nothing of K's (the torus under bending and tension at V 9.5, coarse path: "a minimum"
       where -stability finds 2 negative modes of -0.36 beside the rotations) */
    Mat       P;
    PetscReal tr;
    PetscInt  N;
    PetscCall(PCGetOperators(pc, NULL, &P));
    PetscCall(MatGetTrace(P, &tr));
    PetscCall(MatGetSize(P, &N, NULL));
    if (tr != r->npc.trace) {
      PetscCall(PetscInfo(NULL, "Newton's last factorisation is of the Hessian shifted by %g: no certificate\n", (double)((tr - r->npc.trace) / N)));
      PetscFunctionReturn(PETSC_SUCCESS);
    }
  }
  PetscCall(ErmRelaxFactorNegativePivots(pc, &nneg, &known));
  if (!known) PetscFunctionReturn(PETSC_SUCCESS);
  if (r->vconstrained && nneg > 0 && nneg <= r->vc.k) {
    /* Haynsworth: In([Hr C; C^T 0]) = In(Hr) + In(-C^T Hr^-1 C) = In(Hr on ker C^T) + (k, k, 0), with
       C = B^T [dV_i]: the negative count on the constraints' tangent space is nneg + npos(S) - k,
       S = C^T Hr^-1 C (k x k; its positive count from an LDL^T without pivoting, refused on a
       tiny pivot) */
    const PetscInt k = r->vc.k;
    Vec            c[ERM_MAX_VOLUME_CONSTRAINTS], y[ERM_MAX_VOLUME_CONSTRAINTS];
    PetscReal      S[ERM_MAX_VOLUME_CONSTRAINTS * ERM_MAX_VOLUME_CONSTRAINTS];
    PetscInt       npos = 0;
    PetscBool      ok;
    if (r->npc.S_valid) /* the factorisation's own S, with C at its point (newton_pc.c): no solves */
      for (PetscInt i = 0; i < k * k; i++) S[i] = r->npc.S[i];
    else {
      for (PetscInt i = 0; i < k; i++) {
        PetscCall(MatCreateVecs(r->B, &c[i], NULL));
        PetscCall(VecDuplicate(c[i], &y[i]));
        PetscCall(MatMultTranspose(r->B, r->vc.dV[i], c[i]));
        PetscCall(PCApply(pc, c[i], y[i]));
      }
      for (PetscInt i = 0; i < k; i++) PetscCall(VecMDot(y[i], k, c, &S[i * k]));
      for (PetscInt i = 0; i < k; i++) {
        PetscCall(VecDestroy(&c[i]));
        PetscCall(VecDestroy(&y[i]));
      }
    }
    ok = ErmSchurPositiveCount(k, S, &npos);
    if (ok) nneg += npos - k;
  }
  *definite = (PetscBool)(nneg == 0);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The last level converged at X0: a minimum by the inertia of its reduced Hessian, or a saddle,
   which is left along its lowest mode (escaped: X0 moved, the cycles go on). The eigenvalue scale
   Escale / (area size^2) is that of a mode on the scale of the cell. */
PetscErrorCode ErmRelaxCheckSaddle(ErmRelax r, PetscReal size, PetscBool *escaped)
{
  ErmSaddleInfo si = {0, 0, 0, 0};
  PetscReal     Escale, area, ref, E0 = r->info.energy, E, t = 0;
  PetscInt      N;
  Vec           mode, X;

  PetscFunctionBeginUser;
  *escaped        = PETSC_FALSE;
  r->saddle[0]    = 0;
  r->saddle_index = 0;
  if (!r->saddle_escape) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(MatGetSize(r->B, NULL, &N));
  if (!r->modecheck) {
    PetscCall(PetscStrncpy(r->saddle, "; not checked for negative modes (no mode check: ErmRelaxSetModeCheck)", sizeof(r->saddle)));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (r->mesh->wires) {
    /* the stability analysis moves wire vertices off their wires (cat06_sliding: 46 spurious modes) */
    PetscCall(PetscStrncpy(r->saddle, "; not checked for negative modes (the mesh has wires)", sizeof(r->saddle)));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (N > r->saddle_max_size) {
    PetscCall(PetscSNPrintf(r->saddle, sizeof(r->saddle), "; not checked for negative modes (%" PetscInt_FMT " unknowns > -relax_saddle_max_size)", N));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  {
    PetscBool definite;
    PetscCall(ErmRelaxNewtonFactorDefinite(r, &definite));
    if (definite) {
      PetscCall(PetscStrncpy(r->saddle, "; a minimum (inertia of Newton's last factorisation)", sizeof(r->saddle)));
      PetscFunctionReturn(PETSC_SUCCESS);
    }
  }
  PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, r->X0, &E, r->G));
  PetscCall(ErmRelaxEnergyScale(r->energy, &Escale));
  PetscCall(ErmMeshGetArea(r->mesh, &area));
  ref = area > 0 ? Escale / (area * size * size) : 0;
  PetscCall(VecDuplicate(r->X0, &mode));
  {
    PetscLogDouble t0, t1;
    PetscCall(PetscTime(&t0));
    PetscCall(r->modecheck(r->energy, r->vconstrained, r->saddle_tol * ref, &si.index, &si.threshold, &si.lambda, mode, r->modecheck_ctx));
    PetscCall(PetscTime(&t1));
    si.seconds = t1 - t0;
  }
  if (!si.index) {
    PetscCall(PetscSNPrintf(r->saddle, sizeof(r->saddle), "; a minimum (no mode below -%.3g, %.3g s)", (double)si.threshold, (double)si.seconds));
    PetscCall(VecDestroy(&mode));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(VecDuplicate(r->X0, &X));
  PetscCall(ErmSaddleLineSearch(ErmRelaxSaddleObjective, r, r->X0, E0, mode, r->hmean > 0 ? 0.01 * r->hmean : 1e-4 * size, 0.5 * size, X, &E, &t));
  PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
  if (E < E0 && r->escapes < r->saddle_max) {
    r->escapes++;
    PetscCall(PetscPrintf(r->mesh->comm, "ermorph: cycle %" PetscInt_FMT " ended on a saddle (%" PetscInt_FMT " negative modes, the lowest %.6g < -%.3g): a step of %.3g along it lowers E from %.12g to %.12g; relaxing on (escape %" PetscInt_FMT " of -relax_saddle_max %" PetscInt_FMT ")\n", r->info.cycles, si.index, (double)si.lambda, (double)si.threshold, (double)t, (double)E0, (double)E, r->escapes, r->saddle_max));
    PetscCall(VecCopy(X, r->X0));
    PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
    r->info.energy = E;
    *escaped       = PETSC_TRUE;
  } else {
    r->saddle_index = si.index;
    PetscCall(PetscSNPrintf(r->saddle, sizeof(r->saddle), "; a saddle with %" PetscInt_FMT " negative modes (lowest %.6g)%s", si.index, (double)si.lambda, E < E0 ? ", escapes used up" : ", no step along the lowest lowers E"));
  }
  PetscCall(VecDestroy(&X));
  PetscCall(VecDestroy(&mode));
  PetscFunctionReturn(PETSC_SUCCESS);
}
