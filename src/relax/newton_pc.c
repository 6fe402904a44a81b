/* Newton's preconditioner at fixed volume: the factorisation of Kpre = B^T (H - sum lambda_i HV_i) B
   restricted to the constraints' tangent space.

   The exact constrained reduced Hessian is K = Pi^T Kpre Pi, Pi = I - Cw (Cd^T Cw)^-1 Cd^T, with
   Cw = B^T [dV_i(X0)] (the correction directions W = B Cw) and Cd = B^T [dV_i(X)]. Kpre itself is
   indefinite: it keeps the volume directions, along which a minimal surface's area falls (Schwarz P:
   one negative pivot), so STCG preconditioned by Kpre^-1 stopped on DIVERGED_INDEFINITE_PC in
   almost every Newton step and NLS fell back to perturbed and gradient steps (docs/benchmarks.md,
   "Where the time goes"). For r in the range of K,
     z = Kpre^-1 r - Y S^-1 Cd^T Kpre^-1 r,  Y = Kpre^-1 Cd,  S = Cd^T Y,
   solves Kpre z + Cd mu = r, Cd^T z = 0, hence K z = r: the exact Newton step in one preconditioned
   iteration, symmetric, and positive definite on the tangent space at a constrained minimum (so a
   negative curvature the Krylov method finds is genuine). Cost: k solves per factorisation. */
#include "relaximpl.h"
#include <ermorph/private/kernels/dense.h>

static PetscErrorCode ErmNewtonPCSetUp(PC pc)
{
  ErmRelax       r;
  ErmNewtonPC   *n;
  Mat            A, P;
  PCFailedReason failed;
  PetscInt       k;
  PetscReal      smax = 0;

  PetscFunctionBeginUser;
  PetscCall(PCShellGetContext(pc, &r));
  n = &r->npc;
  k = r->vc.k;
  PetscCall(PCGetOperators(pc, &A, &P));
  PetscCall(PCSetOperators(n->inner, P, P));
  PetscCall(PCSetUp(n->inner));
  PetscCall(PCGetFailedReason(n->inner, &failed));
  n->ok = PETSC_FALSE;
  if (failed != PC_NOERROR) {
    PetscCall(PCSetFailedReason(pc, failed));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  for (PetscInt i = 0; i < k; i++) {
    if (!n->C[i]) PetscCall(MatCreateVecs(P, &n->C[i], &n->Y[i]));
    PetscCall(MatMultTranspose(r->B, r->vc.dV[i], n->C[i])); /* 0 at pinned coordinates: B's columns are */
    PetscCall(PCApply(n->inner, n->C[i], n->Y[i]));
  }
  for (PetscInt i = 0; i < k; i++) PetscCall(VecMDot(n->Y[i], k, n->C, &n->S[i * k]));
  for (PetscInt i = 0; i < k * k; i++) smax = PetscMax(smax, PetscAbsReal(n->S[i]));
  {
    /* S must be invertible (it is at a point where the constraints are independent); else plain Kpre^-1 */
    PetscReal M[ERM_MAX_VOLUME_CONSTRAINTS * ERM_MAX_VOLUME_CONSTRAINTS], b[ERM_MAX_VOLUME_CONSTRAINTS];
    for (PetscInt i = 0; i < k * k; i++) M[i] = n->S[i];
    for (PetscInt i = 0; i < k; i++) b[i] = 1;
    n->ok = (PetscBool)(smax > 0 && !PetscIsInfOrNanReal(smax) && !ErmDenseSolve((int)k, M, b, 1e-12));
  }
  if (!n->ok) PetscCall(PetscInfo(pc, "Newton preconditioner: C^T Kpre^-1 C is singular; the tangent-space restriction is skipped\n"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmNewtonPCApply(PC pc, Vec x, Vec y)
{
  ErmRelax     r;
  ErmNewtonPC *n;
  PetscInt     k;
  PetscReal    a[ERM_MAX_VOLUME_CONSTRAINTS], M[ERM_MAX_VOLUME_CONSTRAINTS * ERM_MAX_VOLUME_CONSTRAINTS];

  PetscFunctionBeginUser;
  PetscCall(PCShellGetContext(pc, &r));
  n = &r->npc;
  k = r->vc.k;
  PetscCall(PCApply(n->inner, x, y));
  if (!n->ok) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(VecMDot(y, k, n->C, a));
  for (PetscInt i = 0; i < k * k; i++) M[i] = n->S[i];
  PetscCheck(!ErmDenseSolve((int)k, M, a, 1e-12), PETSC_COMM_SELF, PETSC_ERR_PLIB, "Newton preconditioner: C^T Kpre^-1 C became singular");
  for (PetscInt i = 0; i < k; i++) a[i] = -a[i];
  PetscCall(VecMAXPY(y, k, a, n->Y));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The factorisation PC Newton's KSP applies: the inner one when it is wrapped. */
PetscErrorCode ErmRelaxGetNewtonFactorPC(ErmRelax r, KSP ksp, PC *pc)
{
  PetscFunctionBeginUser;
  PetscCall(KSPGetPC(ksp, pc));
  if (r->npc.inner && r->npc.shell == *pc) *pc = r->npc.inner;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* After ErmRelaxSetNewtonDefaults: at fixed volume, wrap a Cholesky factorisation (MUMPS by default)
   in the tangent-space restriction. -relax_newton_tangent_pc 0 keeps the plain factorisation. */
PetscErrorCode ErmRelaxSetNewtonPC(ErmRelax r)
{
  KSP       ksp;
  PC        pc;
  PetscBool chol;

  PetscFunctionBeginUser;
  PetscCall(ErmRelaxResetNewtonPC(r));
  if (!r->vconstrained || !ErmTaoTypeUsesHessian(r->info.tao_type)) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(TaoGetKSP(r->tao, &ksp));
  if (!ksp) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(KSPGetPC(ksp, &pc));
  PetscCall(PetscObjectTypeCompare((PetscObject)pc, PCCHOLESKY, &chol));
  if (!r->tangent_pc || !chol) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscObjectReference((PetscObject)pc));
  r->npc.inner = pc;
  PetscCall(PCCreate(PetscObjectComm((PetscObject)pc), &r->npc.shell));
  PetscCall(PCSetType(r->npc.shell, PCSHELL));
  PetscCall(PCShellSetName(r->npc.shell, "factorisation restricted to the volume constraints' tangent space"));
  PetscCall(PCShellSetContext(r->npc.shell, r));
  PetscCall(PCShellSetSetUp(r->npc.shell, ErmNewtonPCSetUp));
  PetscCall(PCShellSetApply(r->npc.shell, ErmNewtonPCApply));
  PetscCall(KSPSetPC(ksp, r->npc.shell)); /* the KSP holds the shell, the shell's context the inner PC */
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxResetNewtonPC(ErmRelax r)
{
  PetscFunctionBeginUser;
  PetscCall(PCDestroy(&r->npc.inner));
  PetscCall(PCDestroy(&r->npc.shell));
  for (PetscInt i = 0; i < ERM_MAX_VOLUME_CONSTRAINTS; i++) {
    PetscCall(VecDestroy(&r->npc.C[i]));
    PetscCall(VecDestroy(&r->npc.Y[i]));
  }
  r->npc.ok = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}
