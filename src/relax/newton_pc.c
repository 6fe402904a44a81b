/* Newton's preconditioner at fixed volume: the factorisation of Kpre = B^T (H - sum lambda_i HV_i) B
   restricted to the constraints' tangent space.

   The exact constrained reduced Hessian is K = Pi^T Kpre Pi, Pi = I - Cw (Cd^T Cw)^-1 Cd^T, with
   Cw = B^T [dV_i(X0)] (the correction directions W = B Cw) and Cd = B^T [dV_i(X)]. Kpre itself is
   indefinite: it keeps the volume directions, along which a minimal surface's area falls (Schwarz P:
   one negative pivot), so STCG preconditioned by Kpre^-1 stopped on DIVERGED_INDEFINITE_PC in
   almost every Newton step and NLS fell back to perturbed and gradient steps (docs/benchmarks-speed.md,
   "Where the time goes"). For r in the range of K,
     z = Kpre^-1 r - Y S^-1 Cd^T Kpre^-1 r,  Y = Kpre^-1 Cd,  S = Cd^T Y,
   solves Kpre z + Cd mu = r, Cd^T z = 0, hence K z = r: the exact Newton step in one preconditioned
   iteration, symmetric, and positive definite on the tangent space at a constrained minimum (so a
   negative curvature the Krylov method finds is genuine). Cost: k solves per factorisation. */
#include "relaximpl.h"
#include <ermorph/private/kernels/dense.h>

PetscErrorCode ErmRelaxFactorNegativePivots(PC pc, PetscInt *nneg, PetscBool *known)
{
  PetscBool     chol;
  MatSolverType st;
  Mat           F;
  PetscMPIInt   size;

  PetscFunctionBeginUser;
  *known = PETSC_FALSE;
  *nneg  = -1;
  PetscCall(PetscObjectTypeCompare((PetscObject)pc, PCCHOLESKY, &chol));
  if (!chol) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PCFactorGetMatSolverType(pc, &st));
  if (!st || strcmp(st, MATSOLVERMUMPS)) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PCFactorGetMatrix(pc, &F));
  PetscCallMPI(MPI_Comm_size(PetscObjectComm((PetscObject)pc), &size));
  if (size > 1) {
    PetscInt icntl13;
    PetscCall(MatMumpsGetIcntl(F, 13, &icntl13));
    if (icntl13 <= 0) PetscFunctionReturn(PETSC_SUCCESS); /* a ScaLAPACK root's pivots are not counted */
  }
  PetscCall(MatMumpsGetInfog(F, 12, nneg)); /* INFOG(12): negative pivots of LDL^T (MatGetInertia would need ICNTL(24), which changes the solves) */
  *known = PETSC_TRUE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscBool ErmSchurPositiveCount(PetscInt k, PetscReal S[], PetscInt *npos)
{
  PetscReal smax = 0;

  *npos = 0;
  for (PetscInt i = 0; i < k * k; i++) smax = PetscMax(smax, PetscAbsReal(S[i]));
  for (PetscInt j = 0; j < k; j++) {
    const PetscReal d = S[j * k + j];
    if (!(PetscAbsReal(d) > 1e-10 * smax)) return PETSC_FALSE;
    if (d > 0) (*npos)++;
    for (PetscInt i = j + 1; i < k; i++)
      for (PetscInt l = j + 1; l < k; l++) S[i * k + l] -= S[i * k + j] * S[j * k + l] / d;
  }
  return PETSC_TRUE;
}

/* The rigid translations nothing fixes (ErmRelaxPinGauge: no fixed vertex, wire or pin) are
   soft modes of Kpre of either sign, since the normal gauge holds only their normal parts
   u_d = B^T e_d; near a minimum they are its only negative pivots on the tangent space (Schwarz P
   fine start: 3). They join the constraints, ahead of them: the step is taken orthogonal to them.
   Sa = [T C]^T Kpre^-1 [T C] with T the u_d that are not 0 (a flat sheet has only u_z). */
static PetscErrorCode ErmNewtonPCTranslations(ErmRelax r, Mat P, PetscBool deflate)
{
  ErmNewtonPC *n = &r->npc;
  const PetscInt k = r->vc.k;
  PetscInt     m = 0, rstart, rend, K;
  Vec          e;

  PetscFunctionBeginUser;
  if (deflate) {
    PetscCall(MatCreateVecs(r->B, NULL, &e));
    PetscCall(VecGetOwnershipRange(e, &rstart, &rend));
    for (PetscInt d = 0; d < 3; d++) {
      PetscScalar *ea;
      PetscReal    tn, bn;
      PetscCall(VecGetArray(e, &ea));
      for (PetscInt i = rstart; i < rend; i++) ea[i - rstart] = i % 3 == d ? 1 : 0;
      PetscCall(VecRestoreArray(e, &ea));
      if (!n->T[m]) PetscCall(MatCreateVecs(P, &n->T[m], &n->YT[m]));
      PetscCall(MatMultTranspose(r->B, e, n->T[m]));
      PetscCall(VecNorm(n->T[m], NORM_2, &tn));
      PetscCall(VecNorm(e, NORM_2, &bn));
      if (!(tn > 1e-6 * bn)) continue;
      PetscCall(PCApply(n->inner, n->T[m], n->YT[m]));
      m++;
    }
    PetscCall(VecDestroy(&e));
  }
  n->m = m;
  K    = m + k;
  for (PetscInt i = 0; i < K; i++) {
    const Vec yi = i < m ? n->YT[i] : n->Y[i - m];
    if (m) PetscCall(VecMDot(yi, m, n->T, &n->Sa[i * K]));
    PetscCall(VecMDot(yi, k, n->C, &n->Sa[i * K + m]));
  }
  /* a congruence, so the inertia stays: the translations' entries are 1/(their soft pivot), up to
     1e16 against the volume's 1, which the pivot tests (relative to the largest entry) refused */
  for (PetscInt i = 0; i < K; i++) n->Ds[i] = PetscAbsReal(n->Sa[i * K + i]) > 0 ? 1 / PetscSqrtReal(PetscAbsReal(n->Sa[i * K + i])) : 1;
  for (PetscInt i = 0; i < K; i++)
    for (PetscInt j = 0; j < K; j++) n->Sa[i * K + j] *= n->Ds[i] * n->Ds[j];
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmNewtonPCSetUp(PC pc)
{
  ErmRelax       r;
  ErmNewtonPC   *n;
  Mat            A, P;
  PCFailedReason failed;
  PetscInt       k, nneg, npos;
  PetscBool      known;
  PetscReal      M[(ERM_MAX_VOLUME_CONSTRAINTS + 3) * (ERM_MAX_VOLUME_CONSTRAINTS + 3)];

  PetscFunctionBeginUser;
  PetscCall(PCShellGetContext(pc, &r));
  n = &r->npc;
  k = r->vc.k;
  PetscCall(PCGetOperators(pc, &A, &P));
  PetscCall(PCSetOperators(n->inner, P, P));
  PetscCall(PCSetUp(n->inner));
  PetscCall(PCGetFailedReason(n->inner, &failed));
  n->ok      = PETSC_FALSE;
  n->psd     = PETSC_FALSE;
  n->S_valid = PETSC_FALSE;
  n->m       = 0;
  if (failed != PC_NOERROR) {
    PetscCall(PCSetFailedReason(pc, failed));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  {
    /* NLS shifts K and Kpre by a perturbation after an indefinite solve; then K's kernel Cw is no
       longer one (K Cw = shift Cw), the restriction, which maps Cd to 0, would stall the Krylov
       method (the jittered sphere: 767 iterations a step), and the plain factorisation is used */
    PetscReal pnorm, cn, yn;
    PetscCall(MatNorm(P, NORM_INFINITY, &pnorm));
    for (PetscInt i = 0; i < k; i++) {
      if (!n->C[i]) PetscCall(MatCreateVecs(P, &n->C[i], &n->Y[i]));
      PetscCall(MatMult(A, r->vc.cw[i], n->Y[i]));
      PetscCall(VecNorm(n->Y[i], NORM_2, &yn));
      PetscCall(VecNorm(r->vc.cw[i], NORM_2, &cn));
      if (yn > 1e-10 * pnorm * cn) {
        PetscCall(PetscInfo(pc, "Newton preconditioner: K is shifted (|K cw| %g, |cw| %g, |Kpre| %g): plain factorisation\n", (double)yn, (double)cn, (double)pnorm));
        PetscFunctionReturn(PETSC_SUCCESS);
      }
    }
  }
  for (PetscInt i = 0; i < k; i++) {
    PetscCall(MatMultTranspose(r->B, r->vc.dV[i], n->C[i])); /* 0 at pinned coordinates: B's columns are */
    PetscCall(PCApply(n->inner, n->C[i], n->Y[i]));
  }
  for (PetscInt i = 0; i < k; i++) PetscCall(VecMDot(n->Y[i], k, n->C, &n->S[i * k]));
  n->S_valid = PETSC_TRUE;
  /* the translations are deflated only where they are the extra negative pivots: deflated, the step
     leaves the residual's part along them, so positive ones cost Krylov iterations (the coarse path's
     level 4: 0.14 -> 0.85 s in its last cycle) */
  for (PetscInt i = 0; i < k * k; i++) M[i] = n->S[i];
  PetscCall(ErmRelaxFactorNegativePivots(n->inner, &nneg, &known));
  if (ErmSchurPositiveCount(k, M, &npos) && known && r->deflate_translations && r->ntrans == 3 && nneg + npos - k > 0 && nneg + npos - k <= 3) PetscCall(ErmNewtonPCTranslations(r, P, PETSC_TRUE));
  else PetscCall(ErmNewtonPCTranslations(r, P, PETSC_FALSE));
  /* the restriction only where it is positive definite (Haynsworth: the negative count on the
     tangent space is nneg(Kpre) + npos(S) - k); elsewhere (a start far from the minimum, e.g. the
     jittered sphere of tests/cli/relax_hard_cases.sh) the plain factorisation, whose steps the line
     search and the remeshes between cycles were made for. Where the inertia is not known (several
     processes), the restriction is dropped for the cycle once a solve found it indefinite. */
  for (PetscInt i = 0; i < (k + n->m) * (k + n->m); i++) M[i] = n->Sa[i];
  n->ok = ErmSchurPositiveCount(k + n->m, M, &npos);
  if (n->ok && known) n->ok = (PetscBool)(nneg + npos - k - n->m == 0);
  else if (n->ok) n->ok = (PetscBool)!n->indefinite;
  n->psd = (PetscBool)(n->ok && known);
  PetscCall(PetscInfo(pc, "Newton preconditioner: %s (negative pivots %" PetscInt_FMT ", positive Schur pivots %" PetscInt_FMT ", translations deflated %" PetscInt_FMT ")\n", n->ok ? "restricted to the tangent space" : "plain factorisation", known ? nneg : -1, npos, n->m));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmNewtonPCApply(PC pc, Vec x, Vec y)
{
  ErmRelax     r;
  ErmNewtonPC *n;
  PetscInt     k;
  PetscReal    yn, a[ERM_MAX_VOLUME_CONSTRAINTS + 3], M[(ERM_MAX_VOLUME_CONSTRAINTS + 3) * (ERM_MAX_VOLUME_CONSTRAINTS + 3)];

  PetscFunctionBeginUser;
  PetscCall(PCShellGetContext(pc, &r));
  n = &r->npc;
  k = r->vc.k + n->m;
  PetscCall(PCApply(n->inner, x, y));
  if (!n->ok) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(VecNorm(y, NORM_2, &yn));
  if (n->m) PetscCall(VecMDot(y, n->m, n->T, a));
  PetscCall(VecMDot(y, r->vc.k, n->C, a + n->m));
  for (PetscInt i = 0; i < k * k; i++) M[i] = n->Sa[i];
  for (PetscInt i = 0; i < k; i++) a[i] *= n->Ds[i];
  PetscCheck(!ErmDenseSolve((int)k, M, a, 1e-12), PETSC_COMM_SELF, PETSC_ERR_PLIB, "Newton preconditioner: C^T Kpre^-1 C became singular");
  for (PetscInt i = 0; i < k; i++) a[i] *= -n->Ds[i];
  if (n->m) PetscCall(VecMAXPY(y, n->m, a, n->YT));
  PetscCall(VecMAXPY(y, r->vc.k, a + n->m, n->Y));
  {
    /* after an exact step the residual is round-off (1e-15 of the first) and r^T z can come out
       -1e-33, which STCG takes for an indefinite preconditioner (Schwarz P fine start: NLS then
       shifts K for the rest of the cycle), or round-off of Kpre^-1 r's large soft-mode part (|y|);
       where the inertia shows M semidefinite, such a z is 0 */
    PetscReal rz, xn;
    PetscCall(VecDot(x, y, &rz));
    n->rz = rz;
    if (n->psd) {
      PetscCall(VecNorm(x, NORM_2, &xn));
      if (PetscAbsReal(rz) <= 1e-8 * xn * yn) {
        PetscCall(VecZeroEntries(y));
        n->rz = 0;
      }
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

typedef struct {
  ErmRelax r;
  void    *dflt; /* KSPConvergedDefault's context */
} ErmNewtonKSPCtx;

static PetscErrorCode ErmNewtonKSPConvergedDestroy(void *ctx)
{
  ErmNewtonKSPCtx *c = (ErmNewtonKSPCtx *)ctx;

  PetscFunctionBeginUser;
  PetscCall(KSPConvergedDefaultDestroy(c->dflt));
  PetscCall(PetscFree(c));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* STCG tests |r|, but the restricted apply is exact on the tangent space orthogonal to the deflated
   translations and leaves r's part along them (the jittered sphere: 2.8e-5 of |b| after the exact
   step, above rtol). There z = 0, beta = 0 and STCG reported DIVERGED_BREAKDOWN, which NLS took for an
   indefinite Hessian and answered by shifting K for the rest of the cycle; a tiny positive r^T z
   instead went on in round-off into a false negative curvature. The natural norm sqrt(r^T z) is what
   the step reduces: below rtol of its first value the step is final. */
static PetscErrorCode ErmNewtonKSPConverged(KSP ksp, PetscInt it, PetscReal rnorm, KSPConvergedReason *reason, void *ctx)
{
  ErmNewtonKSPCtx *c = (ErmNewtonKSPCtx *)ctx;
  ErmNewtonPC     *n = &c->r->npc;
  PetscReal        rtol;

  PetscFunctionBeginUser;
  PetscCall(KSPConvergedDefault(ksp, it, rnorm, reason, c->dflt));
  if (!n->ok) PetscFunctionReturn(PETSC_SUCCESS);
  if (it == 0) {
    n->rz0     = n->rz;
    n->along_T = (PetscBool)(n->m > 0 && n->rz0 == 0);
  }
  PetscCall(KSPGetTolerances(ksp, &rtol, NULL, NULL, NULL));
  if (*reason == KSP_CONVERGED_ITERATING && it > 0 && n->rz0 > 0 && n->rz <= rtol * rtol * n->rz0) {
    *reason = KSP_CONVERGED_RTOL;
    PetscCall(PetscInfo(ksp, "Newton preconditioner: r^T z %g of its first %g at iteration %" PetscInt_FMT " (|r| %g): the step is final\n", (double)n->rz, (double)n->rz0, it, (double)rnorm));
  }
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
  {
    ErmNewtonKSPCtx *c;
    PetscCall(PetscNew(&c));
    c->r = r;
    PetscCall(KSPConvergedDefaultCreate(&c->dflt));
    PetscCall(KSPSetConvergenceTest(ksp, ErmNewtonKSPConverged, c, ErmNewtonKSPConvergedDestroy));
  }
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
  for (PetscInt i = 0; i < 3; i++) {
    PetscCall(VecDestroy(&r->npc.T[i]));
    PetscCall(VecDestroy(&r->npc.YT[i]));
  }
  r->npc.m          = 0;
  r->npc.ok         = PETSC_FALSE;
  r->npc.indefinite = PETSC_FALSE;
  r->npc.S_valid    = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Before a new factorisation: did the restricted preconditioner meet negative curvature? */
PetscErrorCode ErmRelaxNewtonPCCheck(ErmRelax r, KSP ksp)
{
  KSPConvergedReason reason;

  PetscFunctionBeginUser;
  if (!r->npc.shell || !r->npc.ok) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(KSPGetConvergedReason(ksp, &reason));
  if (reason == KSP_DIVERGED_INDEFINITE_PC || reason == KSP_CONVERGED_CG_NEG_CURVE) r->npc.indefinite = PETSC_TRUE;
  PetscFunctionReturn(PETSC_SUCCESS);
}
