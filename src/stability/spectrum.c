/* The lowest eigenpairs of ErmStability's constrained pencil (SLEPc): deflation when the removed
   directions are exact zero modes, else shift-and-invert of the bordered matrix (STSHELL). */
#include "stabilityimpl.h"

/* STSHELL: (K_W - sigma M_W)^-1 M through the bordered factor at tau = sigma (refactored only when
   an inertia count in between has replaced it). SLEPc's STSHELL has no bilinear form, so the
   problem is posed as a standard one in y = M^{1/2} u (M is diagonal): T y = M^{1/2} (K_W - sigma
   M_W)^-1 M^{1/2} y, A = M^-1/2 K M^-1/2. */
static PetscErrorCode ErmStabilityShellApply(ST st, Vec x, Vec y)
{
  ErmStability S;

  PetscFunctionBeginUser;
  PetscCall(STShellGetContext(st, &S));
  PetscCall(ErmBorderedFactor(S->bord, S->info.sigma, PETSC_FALSE));
  if (S->bord->failed[0]) { /* no certificate, so no spectrum: let the eigensolver finish harmlessly */
    PetscCall(VecCopy(x, y));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(VecPointwiseMult(y, x, S->Mhalf));
  PetscCall(ErmBorderedSolve(S->bord, y, y));
  PetscCall(VecPointwiseMult(y, y, S->Mhalf));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmStabilityScaledMult(Mat A, Vec x, Vec y)
{
  ErmStability S;
  Vec          w;

  PetscFunctionBeginUser;
  PetscCall(MatShellGetContext(A, &S));
  PetscCall(VecDuplicate(x, &w));
  PetscCall(VecPointwiseDivide(w, x, S->Mhalf));
  PetscCall(MatMult(S->K, w, y));
  PetscCall(VecPointwiseDivide(y, y, S->Mhalf));
  PetscCall(VecDestroy(&w));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmStabilityShellBackTransform(ST st, PetscInt n, PetscScalar *eigr, PetscScalar *eigi)
{
  ErmStability S;

  PetscFunctionBeginUser;
  (void)eigi;
  PetscCall(STShellGetContext(st, &S));
  for (PetscInt i = 0; i < n; i++) eigr[i] = S->info.sigma + 1 / eigr[i];
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* |r|_{M^-1} for r = K v - lambda M v with its part along range(C) removed; v is M-normalised first. */
static PetscErrorCode ErmStabilityResidual(ErmStability S, Vec v, PetscReal lambda, PetscReal *res)
{
  Vec       r, w;
  PetscReal nv, nr;

  PetscFunctionBeginUser;
  PetscCall(ErmStabilityWDot(S->Mdiag, v, v, &nv));
  PetscCall(VecScale(v, 1 / PetscSqrtReal(nv)));
  PetscCall(VecDuplicate(v, &r));
  PetscCall(VecDuplicate(v, &w));
  PetscCall(MatMult(S->K, v, r));
  PetscCall(VecPointwiseMult(w, v, S->Mdiag));
  PetscCall(VecAXPY(r, -lambda, w));
  for (PetscInt j = 0; j < S->nc; j++) {
    PetscScalar p;
    PetscCall(VecDot(S->Z[j], r, &p));
    PetscCall(VecAXPY(r, -p, S->C[j]));
  }
  PetscCall(VecPointwiseDivide(w, r, S->Mdiag));
  PetscCall(VecDot(w, r, &nr));
  *res = PetscSqrtReal(PetscAbsReal(nr));
  PetscCall(VecDestroy(&r));
  PetscCall(VecDestroy(&w));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Krylov methods from one start vector see one direction per eigenspace in exact arithmetic, so
   copies of a degenerate eigenvalue (a flat sheet's +-q, (n,m) <-> (m,n)) can be missed. Each
   round's result is checked by an inertia count below the largest eigenvalue kept; missing
   eigenvalues are looked for in another round with everything found so far deflated. */
PetscErrorCode ErmStabilityEigen(ErmStability S)
{
  ST             st;
  PetscInt       nev = PetscMin(S->nev, S->info.dof - S->nc), nf = 0, want = nev, round;
  PetscReal     *lam, complete = PETSC_NINFINITY; /* the counts show every eigenvalue below it found */
  PetscBool      plain;
  Vec           *found, *defl, zeps[ERM_STAB_MAXC];
  PetscLogDouble t0, t1;

  PetscFunctionBeginUser;
  PetscCall(PetscTime(&t0));
  PetscCall(PetscMalloc3(2 * nev + 64, &lam, 2 * nev + 64, &found, S->nc + 2 * nev + 64, &defl));
  PetscCall(EPSCreate(S->comm, &S->eps));
  {
    /* a user's ST on exact zero modes gets the GHEP (K, M) with SLEPc deflation */
    const char *prefix;
    char        opt[256];
    PetscCall(EPSGetOptionsPrefix(S->eps, &prefix));
    PetscCall(PetscSNPrintf(opt, sizeof(opt), "-%sst_type", prefix ? prefix : ""));
    PetscCall(PetscOptionsHasName(NULL, NULL, opt, &plain));
    plain = plain && S->exact ? PETSC_TRUE : PETSC_FALSE;
  }
  if (plain) {
    PetscCall(EPSSetOperators(S->eps, S->K, S->M));
    PetscCall(EPSSetProblemType(S->eps, EPS_GHEP));
    for (PetscInt j = 0; j < S->nc; j++) zeps[j] = S->Z[j];
  } else {
    PetscInt nl;
    PetscCall(VecDuplicate(S->Mdiag, &S->Mhalf));
    PetscCall(VecCopy(S->Mdiag, S->Mhalf));
    PetscCall(VecSqrtAbs(S->Mhalf));
    PetscCall(VecGetLocalSize(S->Mdiag, &nl));
    PetscCall(MatCreateShell(S->comm, nl, nl, S->info.dof, S->info.dof, S, &S->Ahat));
    PetscCall(MatShellSetOperation(S->Ahat, MATOP_MULT, (void (*)(void))ErmStabilityScaledMult));
    PetscCall(MatSetOption(S->Ahat, MAT_SYMMETRIC, PETSC_TRUE));
    PetscCall(EPSSetOperators(S->eps, S->Ahat, NULL));
    PetscCall(EPSSetProblemType(S->eps, EPS_HEP));
    for (PetscInt j = 0; j < S->nc; j++) {
      PetscCall(VecDuplicate(S->Z[j], &zeps[j]));
      PetscCall(VecPointwiseMult(zeps[j], S->Z[j], S->Mhalf));
    }
  }
  PetscCall(EPSSetDimensions(S->eps, nev, PETSC_DEFAULT, PETSC_DEFAULT));
  if (S->nc) PetscCall(EPSSetDeflationSpace(S->eps, S->nc, zeps));
  PetscCall(EPSGetST(S->eps, &st));
  PetscCall(EPSSetTarget(S->eps, S->info.sigma));
  if (plain) {
    KSP ksp;
    PC  pc;
    PetscCall(STSetType(st, STSINVERT));
    PetscCall(STSetShift(st, S->info.sigma));
    PetscCall(STGetKSP(st, &ksp));
    PetscCall(KSPSetType(ksp, KSPPREONLY));
    PetscCall(KSPGetPC(ksp, &pc));
    PetscCall(PCSetType(pc, PCCHOLESKY));
    PetscCall(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS));
  } else
    PetscCall(STSetType(st, STSHELL));
  PetscCall(STShellSetContext(st, S));
  PetscCall(STShellSetApply(st, ErmStabilityShellApply));
  PetscCall(STShellSetBackTransform(st, ErmStabilityShellBackTransform));
  PetscCall(EPSSetWhichEigenpairs(S->eps, EPS_TARGET_MAGNITUDE)); /* sorted after the back-transform */
  PetscCall(EPSSetFromOptions(S->eps));
  {
    PetscBool shell;
    PetscCall(PetscObjectTypeCompare((PetscObject)st, STSHELL, &shell));
    if (shell) PetscCall(EPSGetTarget(S->eps, &S->info.sigma)); /* -eps_target moves the shift */
  }
  for (round = 0; round < 8 && want > 0; round++) {
    PetscInt nconv, take;
    if (round) {
      for (PetscInt j = 0; j < S->nc; j++) defl[j] = zeps[j];
      for (PetscInt j = 0; j < nf; j++) defl[S->nc + j] = found[j];
      PetscCall(EPSSetDeflationSpace(S->eps, S->nc + nf, defl));
      PetscCall(EPSSetDimensions(S->eps, PetscMin(want, S->info.dof - S->nc - nf), PETSC_DEFAULT, PETSC_DEFAULT));
    }
    PetscCall(EPSSolve(S->eps));
    if (S->bord->failed[0]) break;
    PetscCall(EPSGetConverged(S->eps, &nconv));
    take = PetscMin(nconv, nev + 32 - nf);
    for (PetscInt i = 0; i < take; i++) {
      PetscScalar kr;
      PetscCall(VecDuplicate(S->Mdiag, &found[nf]));
      PetscCall(EPSGetEigenpair(S->eps, i, &kr, NULL, found[nf], NULL));
      lam[nf++] = PetscRealPart(kr);
    }
    /* ascending; keep nev */
    for (PetscInt i = 1; i < nf; i++)
      for (PetscInt j = i; j > 0 && lam[j] < lam[j - 1]; j--) {
        PetscReal t  = lam[j];
        Vec       tv = found[j];
        lam[j] = lam[j - 1], lam[j - 1] = t;
        found[j] = found[j - 1], found[j - 1] = tv;
      }
    for (PetscInt i = nev; i < nf; i++) PetscCall(VecDestroy(&found[i]));
    nf = PetscMin(nf, nev);
    if (nf < nev && take == 0) break; /* nothing more converges */
    want = nev - nf;
    if (!want && nf) {
      /* complete below lam[nev-1] - delta? */
      const PetscReal delta = 1e-6 * PetscAbsReal(lam[nf - 1]) + S->info.tolerance;
      PetscInt        c, below = 0;
      PetscCall(ErmStabilityCount(S, lam[nf - 1] - delta, PETSC_FALSE, &c));
      for (PetscInt i = 0; i < nf; i++)
        if (lam[i] < lam[nf - 1] - delta) below++;
      if (c > below) {
        want = c - below; /* missing: replace the top ones */
        for (PetscInt i = below; i < nf; i++) PetscCall(VecDestroy(&found[i]));
        nf = below;
      } else
        complete = lam[nf - 1] - delta;
    }
    S->info.eps_rounds = round + 1;
  }
  if (S->bord->failed[0]) {
    /* a count or the shift-and-invert met a failed factorisation: no certificate, no spectrum */
    for (PetscInt i = 0; i < nf; i++) PetscCall(VecDestroy(&found[i]));
    nf                   = 0;
    S->count_tol_pending = PETSC_FALSE;
    PetscCall(ErmStabilitySetUncertified(S));
  }
  if (S->count_tol_pending) {
    /* every eigenvalue below `complete` was found: if that is above tol, they give the count at tol */
    if (complete > S->info.tolerance) {
      PetscInt nbelow = 0;
      for (PetscInt i = 0; i < nf; i++)
        if (lam[i] <= S->info.tolerance) nbelow++;
      PetscCall(ErmStabilitySetVerdict(S, 0, nbelow));
      S->count_tol_pending = PETSC_FALSE;
    } else
      PetscCall(ErmStabilityCountTol(S));
  }
  {
    EPSType type;
    STType  stype;
    PetscCall(EPSGetType(S->eps, &type));
    PetscCall(STGetType(st, &stype));
    PetscCall(PetscStrncpy(S->info.eps_type, type, sizeof(S->info.eps_type)));
    PetscCall(PetscStrncpy(S->info.st_type, stype, sizeof(S->info.st_type)));
  }
  S->nconv = nf;
  PetscCall(PetscMalloc2(S->nconv, &S->lambda, S->nconv, &S->resid));
  PetscCall(PetscMalloc1(S->nconv, &S->modes));
  if (!plain)
    for (PetscInt j = 0; j < S->nc; j++) PetscCall(VecDestroy(&zeps[j]));
  for (PetscInt i = 0; i < S->nconv; i++) {
    S->lambda[i] = lam[i];
    S->modes[i]  = found[i];
    if (!plain) PetscCall(VecPointwiseDivide(S->modes[i], S->modes[i], S->Mhalf)); /* u = M^-1/2 y */
    PetscCall(ErmStabilityResidual(S, S->modes[i], S->lambda[i], &S->resid[i]));
  }
  PetscCall(PetscFree3(lam, found, defl));
  S->info.nconv = S->nconv;
  PetscCall(PetscTime(&t1));
  S->info.seconds_eps = t1 - t0;
  PetscFunctionReturn(PETSC_SUCCESS);
}
