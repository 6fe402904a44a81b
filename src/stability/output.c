/* What ErmStability reports: the modes as VTU point fields, the spectrum as CSV, the view. */
#include "stabilityimpl.h"

PetscErrorCode ErmStabilityWriteVTU(ErmStability S, const char path[])
{
  ErmPointField *fields;
  Vec           *X;
  char(*names)[32];
  Vec X0;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetCoordinates(S->mesh, &X0));
  PetscCall(PetscMalloc2(S->nconv, &fields, S->nconv, &names));
  if (S->nconv) PetscCall(VecDuplicateVecs(X0, S->nconv, &X));
  for (PetscInt i = 0; i < S->nconv; i++) {
    const PetscScalar *x;
    PetscCall(ErmStabilityGetMode(S, i, X[i]));
    PetscCall(VecGetArrayRead(X[i], &x));
    PetscCall(PetscSNPrintf(names[i], sizeof(names[i]), "mode_%" PetscInt_FMT, i));
    fields[i].name   = names[i];
    fields[i].ncomp  = 3;
    fields[i].values = (const PetscReal *)x;
  }
  PetscCall(ErmMeshSaveVTU(S->mesh, path, S->nconv, fields));
  for (PetscInt i = 0; i < S->nconv; i++) {
    const PetscScalar *x = (const PetscScalar *)fields[i].values;
    PetscCall(VecRestoreArrayRead(X[i], &x));
  }
  if (S->nconv) PetscCall(VecDestroyVecs(S->nconv, &X));
  PetscCall(PetscFree2(fields, names));
  PetscCall(PetscPrintf(S->comm, "stability: wrote %" PetscInt_FMT " modes to %s\n", S->nconv, path));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Flat periodic sheet (every vertex normal along z, periodic in x and y): the dominant plane
   wave (n, m) of mode i's normal displacement and the fraction of its power there (the +-q pair). */
static PetscErrorCode ErmStabilityWavevector(ErmStability S, PetscInt i, PetscBool *flat, PetscInt nm[2], PetscReal *frac)
{
  ErmMesh            m = S->mesh;
  const ErmGeometry *g;
  const PetscReal   *x;
  const PetscScalar *u;
  Vec                X, X0;
  PetscInt           lflat = 1, gflat, K = S->wave_max, nk = (2 * K + 1) * (K + 1);
  PetscReal         *loc, *glob, best = -1;

  PetscFunctionBeginUser;
  *flat = PETSC_FALSE;
  if (!m->periodic[0] || !m->periodic[1]) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmMeshRequireGeometry(m, ERM_GEOM_VERTEX_NORMALS));
  PetscCall(ErmMeshGetGeometry(m, &g));
  for (PetscInt v = 0; v < m->nv_owned; v++)
    if (PetscAbsReal(g->vertexNormals[3 * v + 2]) < 1 - 1e-10) lflat = 0;
  PetscCall(ErmMeshReleaseGeometry(m, ERM_GEOM_VERTEX_NORMALS));
  PetscCallMPI(MPI_Allreduce(&lflat, &gflat, 1, MPIU_INT, MPI_MIN, S->comm));
  if (!gflat) PetscFunctionReturn(PETSC_SUCCESS);
  *flat = PETSC_TRUE;
  PetscCall(ErmMeshGetCoordinates(m, &X0));
  PetscCall(VecDuplicate(X0, &X));
  PetscCall(ErmStabilityGetMode(S, i, X));
  PetscCall(PetscCalloc2(2 * nk + 1, &loc, 2 * nk + 1, &glob));
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  PetscCall(VecGetArrayRead(X, &u));
  for (PetscInt v = 0; v < m->nv_owned; v++) {
    const PetscReal w = PetscRealPart(u[3 * v + 2]), px = 2 * PETSC_PI * x[3 * v] / m->L[0], py = 2 * PETSC_PI * x[3 * v + 1] / m->L[1];
    loc[2 * nk] += w * w;
    for (PetscInt b = 0, k = 0; b <= K; b++)
      for (PetscInt a = -K; a <= K; a++, k++) {
        loc[2 * k] += w * PetscCosReal(a * px + b * py);
        loc[2 * k + 1] += w * PetscSinReal(a * px + b * py);
      }
  }
  PetscCall(VecRestoreArrayRead(X, &u));
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  PetscCallMPI(MPI_Allreduce(loc, glob, 2 * nk + 1, MPIU_REAL, MPIU_SUM, S->comm));
  for (PetscInt b = 0, k = 0; b <= K; b++)
    for (PetscInt a = -K; a <= K; a++, k++) {
      PetscReal p;
      if (b == 0 && a < 0) continue;
      p = (glob[2 * k] * glob[2 * k] + glob[2 * k + 1] * glob[2 * k + 1]) * ((a || b) ? 2 : 1) / (m->nv_global * glob[2 * nk]);
      if (p > best) {
        best  = p;
        nm[0] = a;
        nm[1] = b;
      }
    }
  *frac = best;
  PetscCall(PetscFree2(loc, glob));
  PetscCall(VecDestroy(&X));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilityWriteCSV(ErmStability S, const char path[])
{
  FILE       *fp;
  char        tmp[PETSC_MAX_PATH_LEN + 32];
  PetscMPIInt rank;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(S->comm, &rank));
  PetscCall(ErmAtomicFileOpen(S->comm, path, &fp, tmp, sizeof(tmp)));
  if (rank == 0) fprintf(fp, "index,eigenvalue,residual,n,m,wave_power_fraction\n");
  for (PetscInt i = 0; i < S->nconv; i++) {
    PetscBool flat;
    PetscInt  nm[2] = {0, 0};
    PetscReal frac  = 0;
    PetscCall(ErmStabilityWavevector(S, i, &flat, nm, &frac));
    if (rank == 0) {
      if (flat)
        fprintf(fp, "%" PetscInt_FMT ",%.17g,%.6e,%" PetscInt_FMT ",%" PetscInt_FMT ",%.6f\n", i, (double)S->lambda[i], (double)S->resid[i], nm[0], nm[1], (double)frac);
      else
        fprintf(fp, "%" PetscInt_FMT ",%.17g,%.6e,,,\n", i, (double)S->lambda[i], (double)S->resid[i]);
    }
  }
  PetscCall(ErmAtomicFileCommit(S->comm, fp, tmp, path));
  PetscCall(PetscPrintf(S->comm, "stability: wrote the spectrum to %s\n", path));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilityView(ErmStability S, PetscViewer viewer)
{
  const ErmStabilityInfo *I_   = &S->info;
  static const char       ax[] = "xyz";
  PetscBool               ascii;

  PetscFunctionBeginUser;
  PetscCall(PetscObjectTypeCompare((PetscObject)viewer, PETSCVIEWERASCII, &ascii));
  if (!ascii) PetscFunctionReturn(PETSC_SUCCESS); /* a text report only */
  PetscCall(PetscViewerASCIIPrintf(viewer, "ErmStability: %s\n", I_->verdict));
  PetscCall(PetscViewerASCIIPushTab(viewer));
  PetscCall(PetscViewerASCIIPrintf(viewer, "%" PetscInt_FMT " reduced coordinates; %" PetscInt_FMT " symmetry directions removed (%" PetscInt_FMT " rotations, %" PetscInt_FMT " special conformal maps), %" PetscInt_FMT " constraints%s\n", I_->dof, I_->deflated_modes, I_->deflated_rotations, I_->deflated_conformal, I_->constraints, S->exact ? " (exact zero modes)" : " (constrained)"));
  for (PetscInt j = 0; j < S->nsym; j++) {
    static const char *kind[] = {"translation", "rotation", "conformal map"};
    const char *name = kind[S->sym[j] / 3];
    const char  a    = ax[S->sym[j] % 3];
    if (S->removed[j]) PetscCall(PetscViewerASCIIPrintf(viewer, "%s %c: represented fraction %.12g, Rayleigh quotient %.6g (%.3g of its norm^2 independent)\n", name, a, (double)S->represented[j], (double)S->rayleigh[j], (double)S->independent[j]));
    else if (S->independent[j] < 0) PetscCall(PetscViewerASCIIPrintf(viewer, "%s %c: represented fraction %.3g, not removed: (nearly) tangential\n", name, a, (double)S->represented[j]));
    else PetscCall(PetscViewerASCIIPrintf(viewer, "%s %c: represented fraction %.12g, not removed: dependent on those above (%.3g of its norm^2 left)\n", name, a, (double)S->represented[j], (double)S->independent[j]));
  }
  for (PetscInt i = 0; S->has_constraint && i < S->ncons; i++) {
    if (S->cbody[i] < 0)
      PetscCall(PetscViewerASCIIPrintf(viewer, "volume constraint: Lagrange multiplier %.10g\n", (double)S->multiplier[i]));
    else
      PetscCall(PetscViewerASCIIPrintf(viewer, "volume constraint on body %" PetscInt_FMT ": Lagrange multiplier %.10g\n", S->cbody[i] + 1, (double)S->multiplier[i]));
  }
  if (I_->rounding > 0) PetscCall(PetscViewerASCIIPrintf(viewer, "rounding errors of the assembly (upward-rounded sample): rho %.6g\n", (double)I_->rounding));
  PetscCall(PetscViewerASCIIPrintf(viewer, "|lambda| <= rho = %.6g; tolerance %.6g; negative %" PetscInt_FMT ", marginal %" PetscInt_FMT "; shift %.6g\n", (double)I_->rho, (double)I_->tolerance, I_->negative_modes, I_->marginal_modes, (double)I_->sigma));
  PetscCall(PetscViewerASCIIPrintf(viewer, "ln prod lambda %.12g, fluctuation free energy %.12g kT (per volume %.12g)\n", (double)I_->log_det, (double)I_->fluctuation_free_energy, (double)I_->fluctuation_free_energy_density));
  if (S->bord) PetscCall(PetscViewerASCIIPrintf(viewer, "%" PetscInt_FMT " LDL^T factorisations of the bordered matrix (MUMPS, one symbolic analysis), %.3g s, shared by the certificate and the shift-and-invert\n", S->bord->nfactor, (double)S->bord->seconds));
  if (S->eps) {
    PetscCall(EPSView(S->eps, viewer));
    PetscCall(EPSConvergedReasonView(S->eps, viewer));
    PetscCall(PetscViewerASCIIPrintf(viewer, "   i  eigenvalue              residual |Kv - lambda Mv|_{M^-1}\n"));
    for (PetscInt i = 0; i < S->nconv; i++) PetscCall(PetscViewerASCIIPrintf(viewer, "%4" PetscInt_FMT "  %-22.15g  %.3e\n", i, (double)S->lambda[i], (double)S->resid[i]));
  }
  PetscCall(PetscViewerASCIIPopTab(viewer));
  PetscFunctionReturn(PETSC_SUCCESS);
}
