/* The inertia certificate of ErmStability: counts of eigenvalues below a shift from the bordered
   LDL^T factor (inertia.c), the verdict and the fluctuation free energy (docs/stability.md). */
#include "stabilityimpl.h"
#include <math.h>

/* rho >= max |lambda|: scaled Gershgorin, max_i sum_j |A_ij| / sqrt(M_i M_min). */
PetscErrorCode ErmStabilitySpectralBound(ErmStability S, Mat A, PetscReal *rho)
{
  PetscInt           rstart, rend;
  PetscReal          mmin, r = 0;
  const PetscScalar *md;

  PetscFunctionBeginUser;
  PetscCall(VecMin(S->Mdiag, NULL, &mmin));
  PetscCall(MatGetOwnershipRange(A, &rstart, &rend));
  PetscCall(VecGetArrayRead(S->Mdiag, &md));
  for (PetscInt i = rstart; i < rend; i++) {
    PetscInt           ncols;
    const PetscScalar *vals;
    PetscReal          s = 0;
    PetscCall(MatGetRow(A, i, &ncols, NULL, &vals));
    for (PetscInt c = 0; c < ncols; c++) s += PetscAbsScalar(vals[c]);
    PetscCall(MatRestoreRow(A, i, &ncols, NULL, &vals));
    r = PetscMax(r, s / PetscSqrtReal(PetscRealPart(md[i - rstart]) * mmin));
  }
  PetscCall(VecRestoreArrayRead(S->Mdiag, &md));
  PetscCallMPI(MPI_Allreduce(&r, rho, 1, MPIU_REAL, MPIU_MAX, S->comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Number of constrained eigenvalues below tau (null pivots counted as below); -1 when the factor
   has failed (S->bord->failed). */
PetscErrorCode ErmStabilityCount(ErmStability S, PetscReal tau, PetscBool det, PetscInt *n)
{
  PetscInt nb = 0, nz = 0;

  PetscFunctionBeginUser;
  PetscCall(ErmBorderedFactor(S->bord, tau, det));
  if (!S->bord->failed[0]) PetscCall(ErmBorderedInertia(S->bord, &nb, &nz));
  *n = S->bord->failed[0] ? -1 : nb + nz;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilityCountBelow(ErmStability S, PetscReal tau, PetscInt *n)
{
  PetscInt nb = 0;

  PetscFunctionBeginUser;
  PetscCall(ErmBorderedFactor(S->bord, tau, PETSC_FALSE));
  if (!S->bord->failed[0]) PetscCall(ErmBorderedInertia(S->bord, &nb, NULL));
  *n = S->bord->failed[0] ? -1 : nb;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilitySetUncertified(ErmStability S)
{
  ErmStabilityInfo *I_ = &S->info;

  PetscFunctionBeginUser;
  I_->certified      = PETSC_FALSE;
  I_->stable         = PETSC_FALSE;
  I_->negative_modes = I_->marginal_modes = -1;
  I_->log_det = I_->fluctuation_free_energy = I_->fluctuation_free_energy_density = (PetscReal)NAN;
  PetscCall(PetscSNPrintf(I_->verdict, sizeof(I_->verdict), "uncertified: %s", S->bord->failed));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The verdict from the counts below -tol and below tol (uncertified when the factor has failed). */
PetscErrorCode ErmStabilitySetVerdict(ErmStability S, PetscInt nneg, PetscInt nbelow)
{
  ErmStabilityInfo *I_ = &S->info;

  PetscFunctionBeginUser;
  if (S->bord->failed[0]) {
    PetscCall(ErmStabilitySetUncertified(S));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  I_->certified      = PETSC_TRUE;
  I_->negative_modes = nneg;
  I_->marginal_modes = nbelow - nneg;
  I_->stable         = (nneg == 0 && nbelow == 0) ? PETSC_TRUE : PETSC_FALSE;
  if (nneg)
    PetscCall(PetscSNPrintf(I_->verdict, sizeof(I_->verdict), "unstable (%" PetscInt_FMT " negative modes)", nneg));
  else if (nbelow)
    PetscCall(PetscSNPrintf(I_->verdict, sizeof(I_->verdict), "marginal (%" PetscInt_FMT " modes within tol)", nbelow));
  else
    PetscCall(PetscStrncpy(I_->verdict, "stable", sizeof(I_->verdict)));
  if (!I_->stable) I_->log_det = I_->fluctuation_free_energy = I_->fluctuation_free_energy_density = (PetscReal)NAN;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Nothing is <= 0: the marginal modes are those in (0, tol], counted by A(tol). */
PetscErrorCode ErmStabilityCountTol(ErmStability S)
{
  PetscInt nbelow = 0;

  PetscFunctionBeginUser;
  PetscCall(ErmStabilityCount(S, S->info.tolerance, PETSC_FALSE, &nbelow));
  PetscCall(ErmStabilitySetVerdict(S, 0, nbelow));
  S->count_tol_pending = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The certificate, with as few LDL^T factorisations as the answer allows (all share one symbolic
   analysis, and the eigensolver's shift-and-invert reuses the last one):
   - A(0) with its determinant. No eigenvalue <= 0 (the usual case): nothing is negative, the
     determinant is the fluctuation free energy's, and sigma = 0. The marginal count (eigenvalues
     in (0, tol]) then follows from the eigensolver's inertia-checked spectrum when that reaches
     above tol (ErmStabilityMarginalFromSpectrum), else from A(tol) (S->count_tol_pending).
   - Otherwise counts at -tol and +tol, and the shift below the lowest eigenvalue by bisection. */
PetscErrorCode ErmStabilityCertify(ErmStability S)
{
  ErmStabilityInfo *I_   = &S->info;
  PetscInt          nneg = 0, nbelow = 0, n0 = 0, sign = 0;
  PetscReal         tol, ld;

  PetscFunctionBeginUser;
  PetscCall(ErmStabilitySpectralBound(S, S->K, &I_->rho));
  I_->rounding = 0;
  tol = I_->tolerance = S->tol_user > 0 ? S->tol_user : S->tol_factor * PETSC_MACHINE_EPSILON * I_->rho;
  PetscCall(ErmBorderedCreate(S->K, S->Mdiag, S->nc, S->C, &S->bord));
  I_->log_det = I_->fluctuation_free_energy = I_->fluctuation_free_energy_density = (PetscReal)NAN;
  PetscCall(ErmStabilityCount(S, 0, PETSC_TRUE, &n0));
  if (S->bord->failed[0]) {
    PetscCall(ErmStabilitySetUncertified(S));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (!n0) {
    PetscCall(ErmBorderedLogDet(S->bord, &ld, &sign));
    PetscCall(ErmStabilitySetVerdict(S, 0, 0));
    I_->sigma            = 0;
    S->count_tol_pending = PETSC_TRUE;
    if (sign > 0) {
      const PetscInt  modes               = I_->dof - S->nc;
      const PetscReal V                   = S->mesh->L[0] * S->mesh->L[1] * S->mesh->L[2];
      I_->log_det                         = ld;
      I_->fluctuation_free_energy         = 0.5 * ld - 0.5 * modes * PetscLogReal(2 * PETSC_PI);
      I_->fluctuation_free_energy_density = V > 0 ? I_->fluctuation_free_energy / V : 0;
    }
    if (S->index_only) PetscCall(ErmStabilityCountTol(S));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  /* something is <= 0: before calling it negative, widen tol to the assembly's rounding errors
     (they can exceed eps rho many times over where the Hessian's terms cancel) */
  if (S->tol_user <= 0) {
    PetscReal rr;
    PetscCall(ErmStabilityRoundingBound(S, &rr));
    I_->rounding = rr;
    tol = I_->tolerance = PetscMax(tol, S->rounding_factor * rr);
  }
  PetscCall(ErmStabilityCountBelow(S, -tol, &nneg));
  PetscCall(ErmStabilityCount(S, tol, PETSC_FALSE, &nbelow));
  PetscCall(ErmStabilitySetVerdict(S, nneg, nbelow));
  if (!I_->certified) PetscFunctionReturn(PETSC_SUCCESS);
  /* shift: just below 0 when nothing is negative; else below the lowest eigenvalue, found by
     bisection of log|tau| between -tol (count > 0) and -rho (count 0) to a factor 2 */
  if (!nneg)
    I_->sigma = tol > 0 ? -100 * tol : -1; /* tol = 0: K = 0 exactly (rho = 0), any shift below 0 */
  else if (!S->index_only) {
    PetscReal lo = 1.01 * I_->rho, hi = tol; /* magnitudes */
    while (lo > 2 * hi) {
      PetscReal mid = PetscSqrtReal(lo * hi);
      PetscInt  c;
      PetscCall(ErmStabilityCount(S, -mid, PETSC_FALSE, &c));
      if (c == 0)
        lo = mid;
      else
        hi = mid;
    }
    I_->sigma = -1.05 * lo;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}
