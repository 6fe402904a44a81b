/* The problem TAO sees in a cycle: f(u) = E(X0 + B u) on the gauge-reduced coordinates u, its
   gradient B^T g and Hessian B^T H B, and the linear-solver defaults of the TAO types. */
#include "relaximpl.h"

/* X(u) = X0 + B u (+ W s(u) on the constraints); f = E(X(u)), gu = (dX/du)^T g. With the
   constraints, (dX/du)^T g = B^T (g - D lambda), lambda the Lagrange multipliers, i.e. the
   pressures that hold the volumes (volume_constraint.h). */
PetscErrorCode ErmRelaxFormFunctionGradient(Tao tao, Vec u, PetscReal *f, Vec gu, void *ctx)
{
  ErmRelax  r  = (ErmRelax)ctx;
  PetscBool ok = PETSC_TRUE;

  PetscFunctionBeginUser;
  (void)tao;
  r->eval_valid = PETSC_FALSE;
  PetscCall(MatMultAdd(r->B, u, r->X0, r->X));
  if (r->vconstrained) PetscCall(ErmVolumeConstraintProject(&r->vc, r->mesh, r->X, &ok));
  if (!ok) {
    *f = PETSC_INFINITY;
    if (gu) PetscCall(VecZeroEntries(gu));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, r->X, f, r->G));
  if (*f < PETSC_INFINITY && r->sliver_barrier) {
    /* a trial point that folds a triangle of a good mesh is rejected like bad geometry, so the line
       search shortens the step (ErmRelaxWatchQuality) */
    PetscBool        reject;
    const PetscReal *x;
    PetscCall(ErmMeshSetCoordinates(r->mesh, r->X));
    PetscCall(ErmMeshGetLocalCoordinates(r->mesh, &x));
    PetscCall(ErmRelaxBarrierRejects(r, x, &reject));
    PetscCall(ErmMeshRestoreLocalCoordinates(r->mesh, &x));
    if (reject) *f = PETSC_INFINITY;
  }
  if (*f >= PETSC_INFINITY) { /* a rejected trial point */
    if (gu) PetscCall(VecZeroEntries(gu));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (r->vconstrained) PetscCall(ErmVolumeConstraintReduceGradient(&r->vc, r->G));
  if (gu) PetscCall(MatMultTranspose(r->B, r->G, gu));
  {
    PetscInt n = -1, nu;
    PetscCall(VecGetSize(u, &nu));
    if (r->u_eval) PetscCall(VecGetSize(r->u_eval, &n));
    if (n != nu) {
      PetscCall(VecDestroy(&r->u_eval));
      PetscCall(VecDuplicate(u, &r->u_eval));
    }
    PetscCall(VecCopy(u, r->u_eval));
    r->eval_valid = PETSC_TRUE;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The exact constrained reduced Hessian (P B)^T (H - sum lambda_i HV_i) (P B), applied without
   forming the dense P B. */
PetscErrorCode ErmRelaxConstrainedHessianMult(Mat K, Vec v, Vec y)
{
  ErmRelax r;

  PetscFunctionBeginUser;
  PetscCall(MatShellGetContext(K, &r));
  PetscCall(ErmVolumeConstraintHessianMult(&r->vc, r->B, r->H, v, y));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Hessian of f(u). Without the constraint B^T H B. With it, the exact operator is a shell (above)
   and B^T (H - sum lambda_i HV_i) B, which differs from it by rank 2k, is the matrix factored as the
   preconditioner, so the Newton Krylov solve converges in a few iterations. */
PetscErrorCode ErmRelaxFormHessian(Tao tao, Vec u, Mat K, Mat Kpre, void *ctx)
{
  ErmRelax  r = (ErmRelax)ctx;
  PetscReal f, g;
  PetscBool same = PETSC_FALSE, lag;

  PetscFunctionBeginUser;
  /* Newton's quadratic phase: when the last step cut |g| below -relax_newton_lag of its value at the
     last Hessian, the Hessian moved by about that fraction too: keep it, with its factorisation (a
     chord step, which cuts |g| by about as much again). The last level of the Schwarz P chain
     (-relax_refine 4) goes from |g| 3.3e-3 to 4.4e-7 in its first step, then to 6e-11 on the same
     factorisation instead of a second one. */
  PetscCall(TaoGetSolutionStatus(tao, NULL, NULL, &g, NULL, NULL, NULL));
  lag       = (PetscBool)(r->Hr_nzstate >= 0 && r->g_hess > 0 && g < r->newton_lag * r->g_hess);
  r->g_hess = g;
  /* lambda, gradV and the mesh coordinates at X(u): those of the last evaluation, which TAO makes
     at the point it then asks the Hessian of (one projection and energy in four saved) */
  if (r->eval_valid) PetscCall(VecEqual(u, r->u_eval, &same));
  if (same) PetscCall(ErmMeshSetCoordinates(r->mesh, r->X));
  else PetscCall(ErmRelaxFormFunctionGradient(tao, u, &f, NULL, r));
  if (lag) {
    PetscCall(PetscInfo(Kpre, "|g| %g: the Hessian and its factorisation are kept (-relax_newton_lag)\n", (double)g));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(ErmEnergyComputeHessian(r->energy, r->X, r->H));
  if (r->vconstrained) PetscCall(ErmVolumeConstraintAddHessian(&r->vc, r->mesh, r->H));
  {
    /* MatPtAP's reuse needs the pattern of its symbolic product: when new self-avoidance contacts
       have added nonzeros to H, form the product anew inside the same Mat object */
    PetscObjectState nz;
    KSP              ksp;
    PC               pc     = NULL;
    PCFailedReason   failed = PC_NOERROR;
    PetscCall(TaoGetKSP(tao, &ksp));
    if (ksp) PetscCall(ErmRelaxNewtonPCCheck(r, ksp));
    if (ksp) PetscCall(ErmRelaxGetNewtonFactorPC(r, ksp, &pc));
    if (pc) PetscCall(PCGetFailedReason(pc, &failed));
    PetscCall(MatGetNonzeroState(r->H, &nz));
    if (nz == r->Hr_nzstate) PetscCall(MatPtAP(r->H, r->B, MAT_REUSE_MATRIX, PETSC_DEFAULT, &Kpre));
    else {
      Mat T;
      if (r->Hr_nzstate >= 0) PetscCall(PetscInfo(Kpre, "the Hessian's nonzero pattern changed: new symbolic product\n"));
      PetscCall(MatPtAP(r->H, r->B, MAT_INITIAL_MATRIX, PETSC_DEFAULT, &T));
      PetscCall(MatSetOption(T, MAT_SYMMETRIC, PETSC_TRUE));
      PetscCall(MatHeaderReplace(Kpre, &T));
    }
    /* and the factorisation from its symbolic phase: for a new pattern (the preconditioner would
       reuse the old one), and after a failed factorisation, which PETSc 3.18 takes for a failed
       analysis: it skips the next numeric phase and MUMPS's solve then fails (INFOG(1) = -3 after
       -10 on the singular Hessian of the pinned yjunction) */
    if (pc && (nz != r->Hr_nzstate || failed != PC_NOERROR)) {
      if (failed != PC_NOERROR) PetscCall(PetscInfo(Kpre, "the last factorisation failed (%s): a new one\n", PCFailedReasons[failed]));
      PetscCall(PCReset(pc));
      PetscCall(KSPSetOperators(ksp, K, Kpre));
    }
    r->Hr_nzstate = nz;
  }
  PetscCall(ErmRelaxPinHessian(r, Kpre));
  PetscCall(MatGetTrace(Kpre, &r->npc.trace));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The reduced Hessian's Mat for TAO, empty: the cycle's first Hessian evaluation forms B^T H B in
   it (the new-pattern path above). Forming it at X0 when the cycle began cost an energy Hessian and
   a product per cycle that the first evaluation, at X(0), then made again (Schwarz P -relax_refine
   4: 6 of 18 Hessians). */
PetscErrorCode ErmRelaxCreateReducedHessian(ErmRelax r, Vec u)
{
  PetscInt m, M;

  PetscFunctionBeginUser;
  PetscCall(MatDestroy(&r->Hr));
  PetscCall(MatDestroy(&r->Kshell));
  PetscCall(VecGetLocalSize(u, &m));
  PetscCall(VecGetSize(u, &M));
  PetscCall(MatCreateAIJ(r->mesh->comm, m, m, M, M, 0, NULL, 0, NULL, &r->Hr));
  PetscCall(MatAssemblyBegin(r->Hr, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(r->Hr, MAT_FINAL_ASSEMBLY));
  r->Hr_nzstate = -1; /* no product yet */
  r->g_hess     = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscBool ErmTaoTypeUsesHessian(const char *type)
{
  const char *newton[] = {TAONLS, TAONTR, TAONTL, TAOBNLS, TAOBNTR, TAOBNTL, TAOTRON, TAOGPCG, TAOBQPIP};
  for (size_t i = 0; i < sizeof(newton) / sizeof(newton[0]); i++)
    if (!strcmp(type, newton[i])) return PETSC_TRUE;
  return PETSC_FALSE;
}

/* Newton types: factor the reduced Hessian (MUMPS LDL^T, also indefinite) instead of the
   default incomplete factorisation, which stalls the trust-region CG on membrane Hessians
   (cylinder, level 2: 4000 iterations and 51 s with the default, 5 and 0.13 s with this).
   Large second-order problems (no bending) use Krylov with algebraic multigrid instead: Schwarz P
   tension-only, process CPU (docs/benchmarks-speed.md): 98,300 vertices MUMPS 9.8 s, CG + BoomerAMG
   10.3 s, CG + GAMG > 65 s (stalls); 393,212 vertices MUMPS 40.5 s, BoomerAMG 26.7 s. Bending
   is fourth order, where AMG on B^T H B is not robust, so it keeps MUMPS at every size.
   Called after TaoSetFromOptions; a -tao_<type>_pc_type given by the user wins. */
PetscErrorCode ErmRelaxSetNewtonDefaults(Tao tao)
{
  KSP         ksp;
  PC          pc;
  TaoType     type;
  const char *prefix;
  char        opt[256];
  PetscBool   set, bending = PETSC_FALSE;
  PetscInt    amg_min = 100000, n;
  Vec         u;
  void       *ctx;

  PetscFunctionBeginUser;
  PetscCall(TaoGetType(tao, &type));
  if (!ErmTaoTypeUsesHessian(type)) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(TaoGetKSP(tao, &ksp));
  if (!ksp) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(KSPGetOptionsPrefix(ksp, &prefix));
  PetscCall(PetscSNPrintf(opt, sizeof(opt), "-%spc_type", prefix ? prefix : ""));
  PetscCall(PetscOptionsHasName(NULL, NULL, opt, &set));
  if (set) PetscFunctionReturn(PETSC_SUCCESS);
  PetscOptionsBegin(PetscObjectComm((PetscObject)tao), NULL, "Newton linear solver", "ErmRelax");
  PetscCall(PetscOptionsInt("-relax_newton_amg_min", "Newton steps without bending on at least this many reduced unknowns: CG + hypre BoomerAMG instead of MUMPS Cholesky", "ErmRelaxSolve", amg_min, &amg_min, NULL));
  PetscOptionsEnd();
  PetscCall(TaoGetSolution(tao, &u));
  PetscCall(VecGetSize(u, &n));
  PetscCall(TaoGetObjectiveAndGradient(tao, NULL, NULL, &ctx));
  if (ctx) {
    PetscReal E;
    PetscCall(ErmEnergyGetTermEnergy(((ErmRelax)ctx)->energy, "bending", &bending, &E));
  }
  PetscCall(KSPGetPC(ksp, &pc));
  if (n >= amg_min && !bending) {
    PetscCall(PetscSNPrintf(opt, sizeof(opt), "-%sksp_type", prefix ? prefix : ""));
    PetscCall(PetscOptionsHasName(NULL, NULL, opt, &set));
    if (!set && (!strcmp(type, TAONLS) || !strcmp(type, TAOBNLS))) PetscCall(KSPSetType(ksp, KSPCG)); /* line-search Newton: plain CG; trust-region types keep theirs */
    PetscCall(PCSetType(pc, PCHYPRE));
    PetscCall(PCHYPRESetType(pc, "boomeramg"));
    PetscCall(PetscInfo(tao, "Newton: %" PetscInt_FMT " unknowns, no bending: CG + BoomerAMG\n", n));
  } else {
    PetscCall(PCSetType(pc, PCCHOLESKY));
    PetscCall(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS));
    /* MUMPS's automatic choice is PORD on the larger levels, whose analysis calls clock() (a system
       call here) 87,000 times per Schwarz P chain and cost 8% of its instructions; AMF analyses in a
       tenth of the time with about the same fill, and each level factors its pattern only 2-3 times
       (Schwarz P -relax_refine 4: 1.06 -> 0.89 s CPU, docs/benchmarks-speed.md). A given
       -<prefix>mat_mumps_icntl_7 wins. */
    PetscCall(ErmOptionsSetDefault(prefix, "-mat_mumps_icntl_7", "2"));
    /* no ScaLAPACK root, so INFOG(12) counts every negative pivot on several processes too: the
       inertia decides the tangent-space restriction (newton_pc.c), and without it 2 ranks took
       other Newton steps than 1 (catbody.fe, docs/mesh.md); a no-op on one process */
    PetscCall(ErmOptionsSetDefault(prefix, "-mat_mumps_icntl_13", "1"));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscBool ErmTaoTypeIsLMVM(const char *type)
{
  return !strcmp(type, TAOLMVM) || !strcmp(type, TAOBLMVM) ? PETSC_TRUE : PETSC_FALSE;
}

/* lmvm/blmvm: H0 = the diagonal of Hr at X0 (r->Hr formed), its non-positive entries replaced by
   the largest: the Newton scale of each coordinate, and a short step where the curvature is
   negative. PETSc's own H0 starts from the identity, so the first step is -g, which moved the
   sponge's vertices by 2.7 cell sizes, and its diagonal Broyden scaling stalls at |g| ~ 5e-5 on
   the helicoid; |diagonal| instead of the largest overshoots on the cube sphere's negative
   diagonal (docs/relax.md, "TAO types"). */
PetscErrorCode ErmRelaxSetLMVMH0(ErmRelax r, Vec u)
{
  Vec          d;
  PetscScalar *a;
  PetscReal    amax;
  PetscInt     n, m, M;
  KSP          ksp;
  PC           pc;

  PetscFunctionBeginUser;
  PetscCall(ErmRelaxFormHessian(r->tao, u, r->Hr, r->Hr, r)); /* with the volume multiplier at X0 */
  PetscCall(MatCreateVecs(r->Hr, &d, NULL));
  PetscCall(MatGetDiagonal(r->Hr, d));
  PetscCall(VecNorm(d, NORM_INFINITY, &amax));
  if (amax > 0) {
    PetscCall(VecGetLocalSize(d, &n));
    PetscCall(VecGetArray(d, &a));
    for (PetscInt i = 0; i < n; i++)
      if (!(PetscRealPart(a[i]) > 0)) a[i] = amax;
    PetscCall(VecRestoreArray(d, &a));
    PetscCall(MatGetLocalSize(r->Hr, &m, NULL));
    PetscCall(MatGetSize(r->Hr, &M, NULL));
    PetscCall(MatDestroy(&r->H0));
    PetscCall(MatCreateAIJ(r->mesh->comm, m, m, M, M, 1, NULL, 0, NULL, &r->H0));
    PetscCall(MatDiagonalSet(r->H0, d, INSERT_VALUES));
    PetscCall(TaoLMVMSetH0(r->tao, r->H0));
    PetscCall(TaoLMVMGetH0KSP(r->tao, &ksp));
    PetscCall(KSPSetType(ksp, KSPPREONLY));
    PetscCall(KSPGetPC(ksp, &pc));
    PetscCall(PCSetType(pc, PCJACOBI)); /* exact for a diagonal */
  }
  PetscCall(VecDestroy(&d));
  PetscFunctionReturn(PETSC_SUCCESS);
}
