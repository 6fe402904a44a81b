/* The bordered matrix of the constrained (deflated) pencil and its MUMPS LDL^T factorisation:
   inertia (negative-mode counts) and determinant (fluctuation free energy), and the constrained
   shift-and-invert solve. docs/stability.md derives the formulas.

   A(tau) = [ K - tau M   C ]     C = the k border columns (M-weighted translations, constraint
            [ C^T         0 ]         gradients), full column rank.
   With W a basis of ker C^T:
     In(A)  = In(W^T (K - tau M) W) + (k positive, k negative, 0 zero)
     prod_i (lambda_i - tau) = (-1)^k det A / (det M det(C^T M^-1 C))
   where lambda_i are the eigenvalues of the pencil (W^T K W, W^T M W), i.e. of K v = lambda M v
   restricted to C^T v = 0. */
#include "stabilityimpl.h"

PetscErrorCode ErmBorderedCreate(Mat K, Vec Mdiag, PetscInt k, const Vec C[], ErmBordered **out)
{
  ErmBordered *b;
  PetscMPIInt  rank, size;
  PetscInt     rstart, rend, cstart_last, *dnnz, *onnz, nrows;

  PetscFunctionBeginUser;
  PetscCheck(k >= 0 && k <= ERM_STAB_MAXC, PetscObjectComm((PetscObject)K), PETSC_ERR_ARG_OUTOFRANGE, "At most %d border columns", ERM_STAB_MAXC);
  PetscCall(PetscNew(&b));
  b->comm  = PetscObjectComm((PetscObject)K);
  b->K     = K;
  b->Mdiag = Mdiag;
  b->k     = k;
  for (PetscInt j = 0; j < k; j++) b->C[j] = C[j];
  PetscCallMPI(MPI_Comm_rank(b->comm, &rank));
  PetscCallMPI(MPI_Comm_size(b->comm, &size));
  PetscCall(MatGetSize(K, &b->n, NULL));
  PetscCall(MatGetOwnershipRange(K, &rstart, &rend));
  b->nloc = rend - rstart;
  b->kloc = rank == size - 1 ? k : 0;
  nrows   = b->nloc + b->kloc;
  /* the last rank's rows (columns) start at n - (its K rows): border columns n.. are local there */
  {
    PetscInt mine = rank == size - 1 ? rstart : 0;
    PetscCallMPI(MPI_Allreduce(&mine, &cstart_last, 1, MPIU_INT, MPI_MAX, b->comm));
  }
  (void)cstart_last;
  PetscCall(PetscMalloc2(PetscMax(nrows, 1), &dnnz, PetscMax(nrows, 1), &onnz));
  for (PetscInt i = rstart; i < rend; i++) {
    PetscInt           ncols;
    const PetscInt    *cols;
    PetscInt           d = 1, o = 0; /* the diagonal (tau M) */
    PetscCall(MatGetRow(K, i, &ncols, &cols, NULL));
    for (PetscInt c = 0; c < ncols; c++) {
      if (cols[c] == i) continue;
      if (cols[c] >= rstart && cols[c] < rend) d++;
      else o++;
    }
    PetscCall(MatRestoreRow(K, i, &ncols, &cols, NULL));
    if (b->kloc) d += k;
    else o += k;
    dnnz[i - rstart] = PetscMin(d, nrows);
    onnz[i - rstart] = o;
  }
  for (PetscInt j = 0; j < b->kloc; j++) {
    dnnz[b->nloc + j] = nrows;
    onnz[b->nloc + j] = b->n - b->nloc;
  }
  PetscCall(MatCreateAIJ(b->comm, nrows, nrows, PETSC_DETERMINE, PETSC_DETERMINE, 0, dnnz, 0, onnz, &b->A));
  PetscCall(MatSetOptionsPrefix(b->A, "stability_inertia_")); /* -stability_inertia_mat_view */
  PetscCall(PetscFree2(dnnz, onnz));
  PetscCall(MatSetOption(b->A, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_FALSE));
  PetscCall(MatSetOption(b->A, MAT_SYMMETRIC, PETSC_TRUE));
  PetscCall(MatSetOption(b->A, MAT_SYMMETRY_ETERNAL, PETSC_TRUE));
  PetscCall(MatCreateVecs(b->A, &b->sol, &b->rhs));
  /* ln det(C^T M^-1 C): Cholesky of the small Gram matrix */
  b->logdetG = 0;
  if (k) {
    PetscReal G[ERM_STAB_MAXC][ERM_STAB_MAXC];
    Vec       w;
    PetscCall(VecDuplicate(Mdiag, &w));
    for (PetscInt i = 0; i < k; i++) {
      PetscCall(VecPointwiseDivide(w, C[i], Mdiag));
      for (PetscInt j = 0; j <= i; j++) {
        PetscScalar g;
        PetscCall(VecDot(w, C[j], &g));
        G[i][j] = G[j][i] = PetscRealPart(g);
      }
    }
    PetscCall(VecDestroy(&w));
    for (PetscInt j = 0; j < k; j++) {
      for (PetscInt p = 0; p < j; p++) G[j][j] -= G[j][p] * G[j][p];
      if (!(G[j][j] > 0)) {
        PetscCall(PetscStrncpy(b->failed, "the removed directions are linearly dependent", sizeof(b->failed)));
        break;
      }
      G[j][j] = PetscSqrtReal(G[j][j]);
      b->logdetG += 2 * PetscLogReal(G[j][j]);
      for (PetscInt i = j + 1; i < k; i++) {
        for (PetscInt p = 0; p < j; p++) G[i][j] -= G[i][p] * G[j][p];
        G[i][j] /= G[j][j];
      }
    }
  }
  *out = b;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmBorderedDestroy(ErmBordered **b)
{
  PetscFunctionBeginUser;
  if (!b || !*b) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(MatDestroy(&(*b)->A));
  PetscCall(MatDestroy(&(*b)->F));
  PetscCall(VecDestroy(&(*b)->D0));
  PetscCall(VecDestroy(&(*b)->Mb));
  PetscCall(VecDestroy(&(*b)->rhs));
  PetscCall(VecDestroy(&(*b)->sol));
  PetscCall(PetscFree(*b));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A(0) once; then A(tau) = A(0) - tau Mb on the diagonal (same pattern, so MUMPS reuses its analysis). */
static PetscErrorCode ErmBorderedAssemble(ErmBordered *b, PetscReal tau)
{
  PetscInt           rstart, rend;
  const PetscScalar *md, *c[ERM_STAB_MAXC];
  PetscScalar       *mb;

  PetscFunctionBeginUser;
  if (b->assembled) {
    Vec d;
    PetscCall(VecDuplicate(b->D0, &d));
    PetscCall(VecWAXPY(d, -tau, b->Mb, b->D0));
    PetscCall(MatDiagonalSet(b->A, d, INSERT_VALUES));
    PetscCall(VecDestroy(&d));
    b->tau = tau;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(MatGetOwnershipRange(b->K, &rstart, &rend));
  for (PetscInt j = 0; j < b->k; j++) PetscCall(VecGetArrayRead(b->C[j], &c[j]));
  for (PetscInt i = rstart; i < rend; i++) {
    PetscInt           ncols;
    const PetscInt    *cols;
    const PetscScalar *vals;
    PetscScalar        zero = 0;
    PetscCall(MatGetRow(b->K, i, &ncols, &cols, &vals));
    PetscCall(MatSetValues(b->A, 1, &i, ncols, cols, vals, ADD_VALUES));
    PetscCall(MatRestoreRow(b->K, i, &ncols, &cols, &vals));
    PetscCall(MatSetValues(b->A, 1, &i, 1, &i, &zero, ADD_VALUES)); /* the diagonal exists for tau M */
    for (PetscInt j = 0; j < b->k; j++) {
      PetscInt    col = b->n + j;
      PetscScalar v   = c[j][i - rstart];
      PetscCall(MatSetValues(b->A, 1, &i, 1, &col, &v, ADD_VALUES));
      PetscCall(MatSetValues(b->A, 1, &col, 1, &i, &v, ADD_VALUES));
    }
  }
  for (PetscInt j = 0; j < b->kloc; j++) {
    PetscInt    row  = b->n + j;
    PetscScalar zero = 0;
    PetscCall(MatSetValues(b->A, 1, &row, 1, &row, &zero, ADD_VALUES));
  }
  for (PetscInt j = 0; j < b->k; j++) PetscCall(VecRestoreArrayRead(b->C[j], &c[j]));
  PetscCall(MatAssemblyBegin(b->A, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(b->A, MAT_FINAL_ASSEMBLY));
  PetscCall(VecDuplicate(b->rhs, &b->D0));
  PetscCall(VecDuplicate(b->rhs, &b->Mb));
  PetscCall(MatGetDiagonal(b->A, b->D0));
  PetscCall(VecGetArrayRead(b->Mdiag, &md));
  PetscCall(VecGetArray(b->Mb, &mb));
  for (PetscInt i = 0; i < b->nloc; i++) mb[i] = md[i];
  for (PetscInt j = 0; j < b->kloc; j++) mb[b->nloc + j] = 0;
  PetscCall(VecRestoreArray(b->Mb, &mb));
  PetscCall(VecRestoreArrayRead(b->Mdiag, &md));
  b->assembled = PETSC_TRUE;
  b->tau       = 0;
  if (tau != 0) PetscCall(ErmBorderedAssemble(b, tau));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmBorderedFactor(ErmBordered *b, PetscReal tau, PetscBool det)
{
  MatFactorInfo  info;
  PetscLogDouble t0, t1;

  PetscFunctionBeginUser;
  if (b->failed[0] || (b->factored && b->tau == tau && (b->det || !det))) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscTime(&t0));
  PetscCall(ErmBorderedAssemble(b, tau));
  PetscCall(MatFactorInfoInitialize(&info));
  if (!b->symbolic) {
    PetscCall(MatGetFactor(b->A, MATSOLVERMUMPS, MAT_FACTOR_CHOLESKY, &b->F));
    PetscCall(MatSetOptionsPrefix(b->F, "stability_inertia_"));
    PetscCall(MatMumpsSetIcntl(b->F, 13, 1)); /* no ScaLAPACK root: the global inertia is exact */
    PetscCall(MatMumpsSetIcntl(b->F, 24, 1)); /* null pivot detection (MatGetInertia's nzero) */
    /* no scaling: D A D has A's inertia, but MUMPS's null-pivot test runs on the scaled matrix,
       where the border's Schur pivots (the zero-diagonal border rows) came out "null" beside rows
       of tubule vertices without stiffness (Gamma = 0): the level-0 Y-junction's inertia then had
       "0 negative pivots < 3 border columns" (numpy: 7 negative, i.e. 4 negative modes) */
    PetscCall(MatMumpsSetIcntl(b->F, 8, 0));
    /* QAMD: this MUMPS has no METIS/SCOTCH (5 and 3 fall back to PORD), and PORD and AMD slow down on
       the dense border rows (flat sheet, 65,536 vertices: PORD analysis 2.2 s CPU, QAMD 0.05 s, for
       1.5x the flops; docs/benchmarks-speed.md). A default in the options database, because PETSc 3.18
       applies MatMumpsSetIcntl(F, 7, .) before the analysis only from there. */
    PetscCall(ErmOptionsSetDefault("stability_inertia_", "-mat_mumps_icntl_7", "6"));
    PetscCall(MatSetFromOptions(b->F));
    PetscCall(MatCholeskyFactorSymbolic(b->F, b->A, NULL, &info));
    b->symbolic = PETSC_TRUE;
  }
  PetscCall(MatMumpsSetIcntl(b->F, 33, det ? 1 : 0));

  PetscCall(MatCholeskyFactorNumeric(b->F, b->A, &info));
  {
    MatFactorError err;
    PetscCall(MatFactorGetError(b->F, &err));
    if (err != MAT_FACTOR_NOERROR) {
      PetscCall(PetscSNPrintf(b->failed, sizeof(b->failed), "the LDL^T factorisation of K - tau M failed at tau = %g (MatFactorError %d)", (double)tau, (int)err));
      b->factored = PETSC_FALSE;
      PetscFunctionReturn(PETSC_SUCCESS);
    }
  }
  if (!b->nfactor) {
    MatInfo ai, fi;
    PetscCall(MatGetInfo(b->A, MAT_GLOBAL_SUM, &ai));
    PetscCall(MatGetInfo(b->F, MAT_GLOBAL_SUM, &fi));
    PetscCall(PetscInfo(b->A, "bordered matrix: %g nonzeros used, %g allocated, %g mallocs; factor %g nonzeros\n", ai.nz_used, ai.nz_allocated, ai.mallocs, fi.nz_used));
  }
  b->factored = PETSC_TRUE;
  b->det      = det;
  b->nfactor++;
  PetscCall(PetscTime(&t1));
  b->seconds += t1 - t0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmBorderedInertia(ErmBordered *b, PetscInt *nbelow, PetscInt *nzero)
{
  PetscInt nneg, nz, npos;

  PetscFunctionBeginUser;
  PetscCall(MatGetInertia(b->F, &nneg, &nz, &npos));
  PetscCall(PetscInfo(b->A, "tau %g: inertia (%" PetscInt_FMT ", %" PetscInt_FMT ", %" PetscInt_FMT ")\n", (double)b->tau, nneg, nz, npos));
  if (nneg < b->k) PetscCall(PetscSNPrintf(b->failed, sizeof(b->failed), "%" PetscInt_FMT " negative pivots for %" PetscInt_FMT " removed directions, %" PetscInt_FMT " null pivots (dependent constraints)", nneg, b->k, nz));
  if (nbelow) *nbelow = nneg - b->k;
  if (nzero) *nzero = nz;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmBorderedLogDet(ErmBordered *b, PetscReal *logdet, PetscInt *sign)
{
  PetscReal          mant, logM = 0, s = 0;
  PetscInt           ex, nneg;
  const PetscScalar *md;

  PetscFunctionBeginUser;
  PetscCall(MatMumpsGetRinfog(b->F, 12, &mant));
  PetscCall(MatMumpsGetInfog(b->F, 34, &ex));
  PetscCall(VecGetArrayRead(b->Mdiag, &md));
  for (PetscInt i = 0; i < b->nloc; i++) s += PetscLogReal(PetscRealPart(md[i]));
  PetscCall(VecRestoreArrayRead(b->Mdiag, &md));
  PetscCallMPI(MPI_Allreduce(&s, &logM, 1, MPIU_REAL, MPIU_SUM, b->comm));
  PetscCall(ErmBorderedInertia(b, &nneg, NULL));
  /* det A = mant 2^ex; prod (lambda - tau) = (-1)^k det A / (det M det G) */
  *logdet = (mant != 0 ? PetscLogReal(PetscAbsReal(mant)) : PETSC_NINFINITY) + ex * PetscLogReal(2.0) - logM - b->logdetG;
  if (sign) *sign = ((mant < 0) != (b->k % 2 == 1)) ? -1 : 1;
  (void)nneg;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmBorderedSolve(ErmBordered *b, Vec rhs, Vec x)
{
  const PetscScalar *r;
  PetscScalar       *a;

  PetscFunctionBeginUser;
  PetscCall(VecGetArrayRead(rhs, &r));
  PetscCall(VecGetArray(b->rhs, &a));
  for (PetscInt i = 0; i < b->nloc; i++) a[i] = r[i];
  for (PetscInt j = 0; j < b->kloc; j++) a[b->nloc + j] = 0;
  PetscCall(VecRestoreArray(b->rhs, &a));
  PetscCall(VecRestoreArrayRead(rhs, &r));
  PetscCall(MatSolve(b->F, b->rhs, b->sol));
  PetscCall(VecGetArrayRead(b->sol, &r));
  PetscCall(VecGetArray(x, &a));
  for (PetscInt i = 0; i < b->nloc; i++) a[i] = r[i];
  PetscCall(VecRestoreArray(x, &a));
  PetscCall(VecRestoreArrayRead(b->sol, &r));
  PetscFunctionReturn(PETSC_SUCCESS);
}
