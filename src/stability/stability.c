/* ErmStability: spectra of the gauge-reduced Hessian (SLEPc), the inertia certificate and the
   fluctuation free energy (docs/stability.md).

   K = B^T H B (MatPtAP) and M = B^T M_l B, M_l = the lumped vertex masses (barycentric dual area;
   half the incident segment lengths for tubule-only vertices) repeated for the 3 components. B has
   orthonormal columns per vertex, so M is diagonal. The rigid translations t_d are represented in
   reduced coordinates by their M-orthogonal projection c_d = M^-1 B^T M_l t_d onto range(B); those
   with a representable fraction |B c_d|^2_M / |t_d|^2_M above 1e-8 are removed. All removals and
   constraints are border columns C of the constrained pencil (inertia.c); the eigensolver sees them
   as SLEPc deflation vectors (exact when they are exact zero modes) or, when a removed vector is
   not an exact eigenvector (a closed vesicle's translations, a volume constraint), through a
   shift-and-invert of the bordered matrix (STSHELL), which is the exact constrained problem. */
#include "stabilityimpl.h"
#include <ermorph/private/kernels/volume.h>
#include <ermorph/private/kernels/dense.h>
#include <math.h>

#define ERM_STAB_REPRESENTABLE 1e-8  /* smallest representable fraction of a translation that is removed */
#define ERM_STAB_EXACT         1e-10 /* unrepresented fraction below which a translation is an exact zero mode */

struct _p_ErmStability {
  MPI_Comm  comm;
  ErmMesh   mesh;
  ErmEnergy energy;

  /* options */
  PetscInt  nev, wave_max;
  PetscBool index_only, view, quiet;
  PetscReal tol_factor, tol_user;
  char      vtu[PETSC_MAX_PATH_LEN], csv[PETSC_MAX_PATH_LEN];

  /* constraints: the given gradient, or the mesh's independent body volumes (the whole enclosed
     volume when it has none) */
  PetscBool has_constraint;
  Vec       dVdX; /* NULL: computed from the mesh */
  PetscInt  ncons, cbody[ERM_MAX_VOLUME_CONSTRAINTS];
  PetscReal multiplier[ERM_MAX_VOLUME_CONSTRAINTS];

  /* operators */
  ErmGauge gauge;
  Mat      B, H, K, M;
  Vec      Mdiag, Mhalf; /* M's diagonal and its square root */
  Mat      Ahat;         /* M^-1/2 K M^-1/2 (shell), for the constrained path */

  /* removed directions: translations then constraints */
  PetscInt  ntrans, ndir[3];
  PetscReal represented[3], rayleigh[3];
  PetscInt  nc;
  Vec       C[ERM_STAB_MAXC], Z[ERM_STAB_MAXC]; /* border columns; M-orthonormal M^-1 C */
  PetscBool exact;                              /* every removed vector is an exact zero mode */

  ErmBordered *bord;              /* certificate, determinant and the constrained shift-and-invert */
  PetscBool    count_tol_pending; /* nothing <= 0; the count at +tol not yet known */
  EPS          eps;

  /* results */
  PetscInt      nconv;
  PetscReal    *lambda, *resid;
  Vec          *modes;
  ErmStabilityInfo info;
};

PetscErrorCode ErmStabilityCreate(ErmEnergy energy, ErmStability *stab)
{
  ErmStability S;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&S));
  S->energy     = energy; /* referenced, with its mesh at creation */
  S->mesh       = ErmEnergyGetMesh(energy);
  PetscCall(PetscObjectReference((PetscObject)S->energy));
  PetscCall(PetscObjectReference((PetscObject)S->mesh));
  S->comm       = S->mesh->comm;
  S->nev        = 10;
  S->wave_max   = 4;
  S->tol_factor = 1e3;
  PetscCall(PetscStrncpy(S->info.verdict, "not run", sizeof(S->info.verdict)));
  PetscCall(PetscStrncpy(S->info.eps_type, "none", sizeof(S->info.eps_type)));
  PetscCall(PetscStrncpy(S->info.st_type, "none", sizeof(S->info.st_type)));
  *stab = S;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilitySetFromOptions(ErmStability S)
{
  PetscFunctionBeginUser;
  PetscOptionsBegin(S->comm, NULL, "Stability: lowest eigenpairs of K v = lambda M v, inertia, fluctuation free energy", "ErmStability");
  PetscCall(PetscOptionsInt("-stability_nev", "Number of lowest eigenpairs", "ErmStabilitySolve", S->nev, &S->nev, NULL));
  PetscCall(PetscOptionsBool("-stability_index", "Only the inertia certificate (negative-mode count) and determinant; no eigenvectors", "ErmStabilitySolve", S->index_only, &S->index_only, NULL));
  PetscCall(PetscOptionsReal("-stability_tol", "Marginal tolerance on eigenvalues (default: -stability_tol_factor * eps * rho)", "ErmStabilitySolve", S->tol_user, &S->tol_user, NULL));
  PetscCall(PetscOptionsReal("-stability_tol_factor", "Marginal tolerance in units of machine epsilon times the bound rho on |lambda|", "ErmStabilitySolve", S->tol_factor, &S->tol_factor, NULL));
  PetscCall(PetscOptionsInt("-stability_wave_max", "Flat periodic sheets: largest |n|, |m| searched for a mode's dominant wavevector", "ErmStabilityWriteCSV", S->wave_max, &S->wave_max, NULL));
  PetscCall(PetscOptionsString("-stability_vtu", "Write every computed mode as a point field (B v per vertex) to this VTU file", "ErmStabilityWriteVTU", S->vtu, S->vtu, sizeof(S->vtu), NULL));
  PetscCall(PetscOptionsString("-stability_csv", "Write the spectrum (index, eigenvalue, residual, wavevector) to this CSV file", "ErmStabilityWriteCSV", S->csv, S->csv, sizeof(S->csv), NULL));
  PetscCall(PetscOptionsBool("-stability_view", "EPSView, convergence and residual norms", "ErmStabilityView", S->view, &S->view, NULL));
  PetscCall(PetscOptionsBool("-stability_fixed_volume", "Spectrum on the tangent space of the enclosed-volume constraint", "ErmStabilitySetConstraint", S->has_constraint, &S->has_constraint, NULL));
  PetscOptionsEnd();
  PetscCheck(S->nev >= 1, S->comm, PETSC_ERR_ARG_OUTOFRANGE, "-stability_nev %" PetscInt_FMT " must be >= 1", S->nev);
  PetscCheck(S->tol_user >= 0 && S->tol_factor > 0, S->comm, PETSC_ERR_ARG_OUTOFRANGE, "-stability_tol must be >= 0 and -stability_tol_factor > 0");
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilitySetConstraint(ErmStability S, Vec dVdX)
{
  PetscFunctionBeginUser;
  S->has_constraint = PETSC_TRUE;
  PetscCall(VecDestroy(&S->dVdX));
  if (dVdX) {
    PetscCall(VecDuplicate(dVdX, &S->dVdX));
    PetscCall(VecCopy(dVdX, S->dVdX));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilitySetIndexOnly(ErmStability S, PetscBool flg)
{
  PetscFunctionBeginUser;
  S->index_only = flg;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilitySetQuiet(ErmStability S, PetscBool flg)
{
  PetscFunctionBeginUser;
  S->quiet = flg;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilitySetNev(ErmStability S, PetscInt nev)
{
  PetscFunctionBeginUser;
  PetscCheck(nev >= 1, S->comm, PETSC_ERR_ARG_OUTOFRANGE, "nev %" PetscInt_FMT " must be >= 1", nev);
  S->nev = nev;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmStabilityReset(ErmStability S)
{
  PetscFunctionBeginUser;
  PetscCall(ErmBorderedDestroy(&S->bord));
  PetscCall(EPSDestroy(&S->eps));
  for (PetscInt j = 0; j < S->nc; j++) {
    PetscCall(VecDestroy(&S->C[j]));
    PetscCall(VecDestroy(&S->Z[j]));
  }
  S->nc = S->ntrans = 0;
  for (PetscInt i = 0; i < S->nconv; i++) PetscCall(VecDestroy(&S->modes[i]));
  PetscCall(PetscFree(S->modes));
  PetscCall(PetscFree2(S->lambda, S->resid));
  S->nconv = 0;
  PetscCall(MatDestroy(&S->H));
  PetscCall(MatDestroy(&S->K));
  PetscCall(MatDestroy(&S->M));
  PetscCall(VecDestroy(&S->Mdiag));
  PetscCall(VecDestroy(&S->Mhalf));
  PetscCall(MatDestroy(&S->Ahat));
  PetscCall(ErmGaugeDestroy(&S->gauge));
  S->B = NULL;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilityDestroy(ErmStability *stab)
{
  PetscFunctionBeginUser;
  if (!stab || !*stab) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmStabilityReset(*stab));
  PetscCall(VecDestroy(&(*stab)->dVdX));
  PetscCall(ErmEnergyDestroy(&(*stab)->energy));
  PetscCall(ErmMeshDestroy(&(*stab)->mesh));
  PetscCall(PetscFree(*stab));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* <a, b>_W = sum w a b (W a diagonal weight) */
static PetscErrorCode WDot(Vec w, Vec a, Vec b, PetscReal *d)
{
  const PetscScalar *pw, *pa, *pb;
  PetscInt           n;
  PetscReal          s = 0;

  PetscFunctionBeginUser;
  PetscCall(VecGetLocalSize(w, &n));
  PetscCall(VecGetArrayRead(w, &pw));
  PetscCall(VecGetArrayRead(a, &pa));
  PetscCall(VecGetArrayRead(b, &pb));
  for (PetscInt i = 0; i < n; i++) s += PetscRealPart(pw[i] * pa[i] * pb[i]);
  PetscCall(VecRestoreArrayRead(w, &pw));
  PetscCall(VecRestoreArrayRead(a, &pa));
  PetscCall(VecRestoreArrayRead(b, &pb));
  PetscCallMPI(MPI_Allreduce(&s, d, 1, MPIU_REAL, MPIU_SUM, PetscObjectComm((PetscObject)w)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* -lambda times body b's volume Hessian added to H (b = -1: the enclosed volume; owned faces, so
   each face counts once over the ranks). */
static PetscErrorCode ErmStabilityAddVolumeHessian(ErmStability S, PetscInt b, PetscReal lambda, Mat H)
{
  const PetscReal *x;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetLocalCoordinates(S->mesh, &x));
  PetscCall(ErmMeshAddBodyVolume(S->mesh, x, b, -lambda, NULL, NULL, H));
  PetscCall(ErmMeshRestoreLocalCoordinates(S->mesh, &x));
  PetscCall(MatAssemblyBegin(H, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(H, MAT_FINAL_ASSEMBLY));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* K, M (and Mdiag) at the mesh's coordinates. */
static PetscErrorCode ErmStabilityBuildOperators(ErmStability S)
{
  ErmMesh            m = S->mesh;
  Vec                X, Ml, cr[ERM_MAX_VOLUME_CONSTRAINTS] = {NULL};
  const ErmGeometry *geom;
  PetscScalar       *ml;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetCoordinates(m, &X));
  {
    char bad[256];
    Vec  G;
    PetscReal E;
    PetscCall(VecDuplicate(X, &G));
    PetscCall(ErmEnergyComputeObjectiveGradient(S->energy, X, &E, G));
    PetscCall(ErmEnergyGetBadGeometry(S->energy, bad, sizeof(bad)));
    PetscCheck(!bad[0], S->comm, PETSC_ERR_ARG_CORRUPT, "Stability: the energy is not finite on this mesh (%s)", bad);
    PetscCall(ErmMeshGetCoordinates(m, &X));
    PetscCall(ErmGaugeCreate(m, &S->gauge));
    PetscCall(ErmGaugeGetMatrix(S->gauge, &S->B));
    PetscCall(ErmEnergyCreateHessianMatrix(S->energy, &S->H));
    PetscCall(ErmEnergyComputeHessian(S->energy, X, S->H));
    if (S->has_constraint) {
      /* multipliers from B^T g = sum_i lambda_i B^T dV_i in the least-squares sense (M_l^-1 before
         reduction is not needed: both sides are reduced the same way) */
      PetscReal G2[ERM_MAX_VOLUME_CONSTRAINTS * ERM_MAX_VOLUME_CONSTRAINTS], target[ERM_MAX_VOLUME_CONSTRAINTS];
      Vec       dV, gr;
      PetscCheck(m->nf_global > 0, S->comm, PETSC_ERR_ARG_WRONG, "A volume constraint needs a closed surface");
      S->ncons    = 1;
      S->cbody[0] = -1;
      if (!S->dVdX) {
        PetscCall(ErmMeshGetVolumeConstraints(m, &S->ncons, S->cbody, target));
        if (!S->ncons) S->ncons = 1; /* -stability_fixed_volume on a mesh without targets: the enclosed volume */
      }
      PetscCall(VecDuplicate(X, &dV));
      PetscCall(MatCreateVecs(S->B, &gr, NULL));
      PetscCall(MatMultTranspose(S->B, G, gr));
      for (PetscInt i = 0; i < S->ncons; i++) {
        PetscReal V;
        if (S->dVdX) PetscCall(VecCopy(S->dVdX, dV));
        else PetscCall(ErmMeshComputeBodyVolume(m, S->cbody[i], &V, dV));
        PetscCall(VecDuplicate(gr, &cr[i]));
        PetscCall(MatMultTranspose(S->B, dV, cr[i]));
        PetscCall(VecDot(gr, cr[i], &S->multiplier[i]));
      }
      for (PetscInt i = 0; i < S->ncons; i++) PetscCall(VecMDot(cr[i], S->ncons, cr, &G2[i * S->ncons]));
      PetscCheck(!ErmDenseSolve((int)S->ncons, G2, S->multiplier, 1e-12), S->comm, PETSC_ERR_ARG_WRONG, "The constraint gradients vanish or are dependent in the allowed directions");
      PetscCall(MatSetOption(S->H, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_FALSE));
      for (PetscInt i = 0; i < S->ncons; i++) PetscCall(ErmStabilityAddVolumeHessian(S, S->cbody[i], S->multiplier[i], S->H));
      PetscCall(VecDestroy(&gr));
      PetscCall(VecDestroy(&dV));
    }
    PetscCall(VecDestroy(&G));
  }
  PetscCall(MatPtAP(S->H, S->B, MAT_INITIAL_MATRIX, PETSC_DEFAULT, &S->K));
  PetscCall(MatSetOption(S->K, MAT_SYMMETRIC, PETSC_TRUE));
  PetscCall(MatSetOption(S->K, MAT_SYMMETRY_ETERNAL, PETSC_TRUE));

  /* lumped mass */
  PetscCall(VecDuplicate(X, &Ml));
  PetscCall(ErmMeshRequireGeometry(m, ERM_GEOM_VERTEX_DUAL_AREAS | ERM_GEOM_SEGMENT_LENGTHS));
  PetscCall(ErmMeshGetGeometry(m, &geom));
  {
    PetscReal *seg;
    PetscInt   bad = -1;
    PetscCall(PetscCalloc1(m->nv, &seg));
    for (PetscInt s = 0; s < m->ns; s++)
      for (int k = 0; k < 2; k++) seg[m->sv[2 * s + k]] += 0.5 * geom->segmentLengths[s];
    PetscCall(VecGetArray(Ml, &ml));
    for (PetscInt v = 0; v < m->nv_owned; v++) {
      PetscReal a = (m->vflags[v] & ERM_VERTEX_SHEET) ? geom->vertexDualAreas[v] : seg[v];
      if (!(a > 0) && !(m->vflags[v] & ERM_VERTEX_FIXED) && bad < 0) bad = v;
      for (int d = 0; d < 3; d++) ml[3 * v + d] = a;
    }
    PetscCall(VecRestoreArray(Ml, &ml));
    PetscCall(PetscFree(seg));
    PetscCheck(bad < 0, PETSC_COMM_SELF, PETSC_ERR_ARG_WRONG, "Stability: vertex %" PetscInt_FMT " has no mass (no faces, no segments)", bad + 1);
  }
  PetscCall(ErmMeshReleaseGeometry(m, ERM_GEOM_VERTEX_DUAL_AREAS | ERM_GEOM_SEGMENT_LENGTHS));
  {
    Mat       DB;
    PetscReal nf, nd;
    PetscCall(MatDuplicate(S->B, MAT_COPY_VALUES, &DB));
    PetscCall(MatDiagonalScale(DB, Ml, NULL));
    PetscCall(MatTransposeMatMult(S->B, DB, MAT_INITIAL_MATRIX, PETSC_DEFAULT, &S->M));
    PetscCall(MatDestroy(&DB));
    PetscCall(MatCreateVecs(S->M, &S->Mdiag, NULL));
    PetscCall(MatGetDiagonal(S->M, S->Mdiag));
    PetscCall(MatNorm(S->M, NORM_FROBENIUS, &nf));
    PetscCall(VecNorm(S->Mdiag, NORM_2, &nd));
    PetscCheck(PetscAbsReal(nf - nd) <= 1e-12 * nd, S->comm, PETSC_ERR_PLIB, "The reduced mass B^T M_l B is not diagonal (gauge columns not orthonormal per vertex)");
    PetscCall(MatSetOption(S->M, MAT_SPD, PETSC_TRUE));
  }

  /* translations */
  {
    PetscInt  lfixed = 0, gfixed;
    PetscReal total;
    Vec       t, w, c[3];
    for (PetscInt v = 0; v < m->nv_owned; v++)
      if (m->vflags[v] & ERM_VERTEX_FIXED) lfixed++;
    PetscCallMPI(MPI_Allreduce(&lfixed, &gfixed, 1, MPIU_INT, MPI_SUM, S->comm));
    PetscCall(VecDuplicate(X, &t));
    PetscCall(MatCreateVecs(S->B, &w, NULL));
    PetscCall(VecSum(Ml, &total));
    total /= 3;
    for (PetscInt d = 0; d < 3 && !gfixed; d++) {
      PetscScalar *pt;
      PetscReal    wc, KC;
      PetscInt     n;
      Vec          Kc;
      PetscCall(VecGetLocalSize(t, &n));
      PetscCall(VecGetArray(t, &pt));
      PetscCall(VecGetArrayRead(Ml, (const PetscScalar **)&ml));
      for (PetscInt i = 0; i < n; i++) pt[i] = (i % 3 == d) ? ml[i] : 0;
      PetscCall(VecRestoreArrayRead(Ml, (const PetscScalar **)&ml));
      PetscCall(VecRestoreArray(t, &pt));
      PetscCall(MatMultTranspose(S->B, t, w)); /* B^T M_l t_d */
      PetscCall(VecDuplicate(w, &c[S->ntrans]));
      PetscCall(VecPointwiseDivide(c[S->ntrans], w, S->Mdiag));
      PetscCall(VecDot(w, c[S->ntrans], &wc));
      if (!(wc / total > ERM_STAB_REPRESENTABLE)) {
        PetscCall(VecDestroy(&c[S->ntrans]));
        continue;
      }
      PetscCall(VecDuplicate(w, &Kc));
      PetscCall(MatMult(S->K, c[S->ntrans], Kc));
      PetscCall(VecDot(Kc, c[S->ntrans], &KC));
      PetscCall(VecDestroy(&Kc));
      S->ndir[S->ntrans]        = d;
      S->represented[S->ntrans] = wc / total;
      S->rayleigh[S->ntrans]    = KC / wc;
      S->ntrans++;
    }
    S->exact = S->has_constraint ? PETSC_FALSE : PETSC_TRUE;
    for (PetscInt j = 0; j < S->ntrans; j++)
      if (1 - S->represented[j] > ERM_STAB_EXACT) S->exact = PETSC_FALSE;
    /* removed vectors z (M^-1 C) M-orthonormal; C = M z */
    for (PetscInt j = 0; j < S->ntrans + (S->has_constraint ? S->ncons : 0); j++) {
      Vec       z;
      PetscReal nrm0, nrm;
      if (j < S->ntrans) z = c[j];
      else {
        PetscCall(VecDuplicate(cr[j - S->ntrans], &z));
        PetscCall(VecPointwiseDivide(z, cr[j - S->ntrans], S->Mdiag));
      }
      PetscCall(WDot(S->Mdiag, z, z, &nrm0));
      for (PetscInt pass = 0; pass < 2; pass++)
        for (PetscInt i = 0; i < S->nc; i++) {
          PetscReal p;
          PetscCall(WDot(S->Mdiag, S->Z[i], z, &p));
          PetscCall(VecAXPY(z, -p, S->Z[i]));
        }
      PetscCall(WDot(S->Mdiag, z, z, &nrm));
      if (!(nrm > 1e-12 * nrm0)) {
        PetscCall(VecDestroy(&z));
        continue;
      }
      PetscCall(VecScale(z, 1 / PetscSqrtReal(nrm)));
      S->Z[S->nc] = z;
      PetscCall(VecDuplicate(z, &S->C[S->nc]));
      PetscCall(VecPointwiseMult(S->C[S->nc], z, S->Mdiag));
      S->nc++;
    }
    PetscCall(VecDestroy(&t));
    PetscCall(VecDestroy(&w));
    for (PetscInt i = 0; i < ERM_MAX_VOLUME_CONSTRAINTS; i++) PetscCall(VecDestroy(&cr[i]));
  }
  PetscCall(VecDestroy(&Ml));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* rho >= max |lambda|: scaled Gershgorin, max_i sum_j |K_ij| / sqrt(M_i M_min). */
static PetscErrorCode ErmStabilitySpectralBound(ErmStability S, PetscReal *rho)
{
  PetscInt           rstart, rend;
  PetscReal          mmin, r = 0;
  const PetscScalar *md;

  PetscFunctionBeginUser;
  PetscCall(VecMin(S->Mdiag, NULL, &mmin));
  PetscCall(MatGetOwnershipRange(S->K, &rstart, &rend));
  PetscCall(VecGetArrayRead(S->Mdiag, &md));
  for (PetscInt i = rstart; i < rend; i++) {
    PetscInt           ncols;
    const PetscScalar *vals;
    PetscReal          s = 0;
    PetscCall(MatGetRow(S->K, i, &ncols, NULL, &vals));
    for (PetscInt c = 0; c < ncols; c++) s += PetscAbsScalar(vals[c]);
    PetscCall(MatRestoreRow(S->K, i, &ncols, NULL, &vals));
    r = PetscMax(r, s / PetscSqrtReal(PetscRealPart(md[i - rstart]) * mmin));
  }
  PetscCall(VecRestoreArrayRead(S->Mdiag, &md));
  PetscCallMPI(MPI_Allreduce(&r, rho, 1, MPIU_REAL, MPIU_MAX, S->comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Number of constrained eigenvalues below tau (null pivots counted as below). */
static PetscErrorCode ErmStabilityCount(ErmStability S, PetscReal tau, PetscBool det, PetscInt *n)
{
  PetscInt nb, nz;

  PetscFunctionBeginUser;
  PetscCall(ErmBorderedFactor(S->bord, tau, det));
  PetscCall(ErmBorderedInertia(S->bord, &nb, &nz));
  *n = nb + nz;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmStabilitySetVerdict(ErmStability S, PetscInt nneg, PetscInt nbelow)
{
  ErmStabilityInfo *I_ = &S->info;

  PetscFunctionBeginUser;
  I_->negative_modes = nneg;
  I_->marginal_modes = nbelow - nneg;
  I_->stable         = (nneg == 0 && nbelow == 0) ? PETSC_TRUE : PETSC_FALSE;
  if (nneg) PetscCall(PetscSNPrintf(I_->verdict, sizeof(I_->verdict), "unstable (%" PetscInt_FMT " negative modes)", nneg));
  else if (nbelow) PetscCall(PetscSNPrintf(I_->verdict, sizeof(I_->verdict), "marginal (%" PetscInt_FMT " modes within tol)", nbelow));
  else PetscCall(PetscStrncpy(I_->verdict, "stable", sizeof(I_->verdict)));
  if (!I_->stable) I_->log_det = I_->fluctuation_free_energy = I_->fluctuation_free_energy_density = (PetscReal)NAN;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Nothing is <= 0: the marginal modes are those in (0, tol], counted by A(tol). */
static PetscErrorCode ErmStabilityCountTol(ErmStability S)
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
static PetscErrorCode ErmStabilityCertify(ErmStability S)
{
  ErmStabilityInfo *I_ = &S->info;
  PetscInt          nneg = 0, nbelow = 0, n0 = 0, sign = 0;
  PetscReal         tol, ld;

  PetscFunctionBeginUser;
  PetscCall(ErmStabilitySpectralBound(S, &I_->rho));
  tol = I_->tolerance = S->tol_user > 0 ? S->tol_user : S->tol_factor * PETSC_MACHINE_EPSILON * I_->rho;
  PetscCall(ErmBorderedCreate(S->K, S->Mdiag, S->nc, S->C, &S->bord));
  I_->log_det = I_->fluctuation_free_energy = I_->fluctuation_free_energy_density = (PetscReal)NAN;
  PetscCall(ErmStabilityCount(S, 0, PETSC_TRUE, &n0));
  if (!n0) {
    PetscCall(ErmBorderedLogDet(S->bord, &ld, &sign));
    PetscCall(ErmStabilitySetVerdict(S, 0, 0));
    I_->sigma            = 0;
    S->count_tol_pending = PETSC_TRUE;
    if (sign > 0) {
      const PetscInt  modes = I_->dof - S->nc;
      const PetscReal V     = S->mesh->L[0] * S->mesh->L[1] * S->mesh->L[2];
      I_->log_det                         = ld;
      I_->fluctuation_free_energy         = 0.5 * ld - 0.5 * modes * PetscLogReal(2 * PETSC_PI);
      I_->fluctuation_free_energy_density = V > 0 ? I_->fluctuation_free_energy / V : 0;
    }
    if (S->index_only) PetscCall(ErmStabilityCountTol(S));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(ErmStabilityCount(S, -tol, PETSC_FALSE, &nneg));
  PetscCall(ErmStabilityCount(S, tol, PETSC_FALSE, &nbelow));
  PetscCall(ErmStabilitySetVerdict(S, nneg, nbelow));
  /* shift: just below 0 when nothing is negative; else below the lowest eigenvalue, found by
     bisection of log|tau| between -tol (count > 0) and -rho (count 0) to a factor 2 */
  if (!nneg) I_->sigma = -100 * tol;
  else if (!S->index_only) {
    PetscReal lo = 1.01 * I_->rho, hi = tol; /* magnitudes */
    while (lo > 2 * hi) {
      PetscReal mid = PetscSqrtReal(lo * hi);
      PetscInt  c;
      PetscCall(ErmStabilityCount(S, -mid, PETSC_FALSE, &c));
      if (c == 0) lo = mid;
      else hi = mid;
    }
    I_->sigma = -1.05 * lo;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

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
  PetscCall(WDot(S->Mdiag, v, v, &nv));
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
static PetscErrorCode ErmStabilityEigen(ErmStability S)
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
  } else PetscCall(STSetType(st, STSHELL));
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
      } else complete = lam[nf - 1] - delta;
    }
    S->info.eps_rounds = round + 1;
  }
  if (S->count_tol_pending) {
    /* every eigenvalue below `complete` was found: if that is above tol, they give the count at tol */
    if (complete > S->info.tolerance) {
      PetscInt nbelow = 0;
      for (PetscInt i = 0; i < nf; i++)
        if (lam[i] <= S->info.tolerance) nbelow++;
      PetscCall(ErmStabilitySetVerdict(S, 0, nbelow));
      S->count_tol_pending = PETSC_FALSE;
    } else PetscCall(ErmStabilityCountTol(S));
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

PetscErrorCode ErmStabilitySolve(ErmStability S)
{
  PetscLogDouble t0, t1;
  PetscInt       N;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshCheckDistributed(ErmEnergyGetMesh(S->energy), "ErmStabilitySolve"));
  PetscCall(PetscTime(&t0));
  PetscCall(ErmStabilityReset(S));
  PetscCall(ErmStabilityBuildOperators(S));
  PetscCall(MatGetSize(S->K, &N, NULL));
  S->info.dof            = N;
  S->info.nev            = S->index_only ? 0 : S->nev;
  S->info.deflated_modes = S->nc - (S->has_constraint ? S->ncons : 0);
  S->info.constraints    = S->has_constraint ? S->ncons : 0;
  PetscCheck(N > S->nc, S->comm, PETSC_ERR_ARG_WRONG, "Stability: no reduced coordinates left after removing %" PetscInt_FMT " directions", S->nc);
  PetscCall(ErmStabilityCertify(S));
  if (!S->index_only) PetscCall(ErmStabilityEigen(S));
  S->info.seconds_factor = S->bord->seconds;
  PetscCall(PetscTime(&t1));
  S->info.seconds = t1 - t0;
  if (!S->quiet) {
    PetscCall(PetscPrintf(S->comm, "stability: %s; %" PetscInt_FMT " reduced coordinates, %" PetscInt_FMT " removed, tolerance %.3g, %" PetscInt_FMT " factorisations %.3g s", S->info.verdict, N, S->nc, (double)S->info.tolerance, S->bord->nfactor, (double)S->info.seconds_factor));
    if (S->nconv) PetscCall(PetscPrintf(S->comm, "; lowest eigenvalue %.10g (%s/%s %.3g s)", (double)S->lambda[0], S->info.eps_type, S->info.st_type, (double)S->info.seconds_eps));
    PetscCall(PetscPrintf(S->comm, "\n"));
  }
  if (S->view) PetscCall(ErmStabilityView(S, PETSC_VIEWER_STDOUT_(S->comm)));
  if (S->vtu[0]) PetscCall(ErmStabilityWriteVTU(S, S->vtu));
  if (S->csv[0]) PetscCall(ErmStabilityWriteCSV(S, S->csv));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilityGetInfo(ErmStability S, ErmStabilityInfo *info)
{
  PetscFunctionBeginUser;
  *info = S->info;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilityGetEigenvalues(ErmStability S, PetscInt *n, const PetscReal **lambda, const PetscReal **residual)
{
  PetscFunctionBeginUser;
  if (n) *n = S->nconv;
  if (lambda) *lambda = S->lambda;
  if (residual) *residual = S->resid;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilityGetMode(ErmStability S, PetscInt i, Vec X)
{
  PetscFunctionBeginUser;
  PetscCheck(i >= 0 && i < S->nconv, S->comm, PETSC_ERR_ARG_OUTOFRANGE, "Mode %" PetscInt_FMT " not computed (%" PetscInt_FMT " are)", i, S->nconv);
  PetscCall(MatMult(S->B, S->modes[i], X));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilityWriteVTU(ErmStability S, const char path[])
{
  ErmPointField *fields;
  Vec           *X;
  char         (*names)[32];
  Vec            X0;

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
      if (flat) fprintf(fp, "%" PetscInt_FMT ",%.17g,%.6e,%" PetscInt_FMT ",%" PetscInt_FMT ",%.6f\n", i, (double)S->lambda[i], (double)S->resid[i], nm[0], nm[1], (double)frac);
      else fprintf(fp, "%" PetscInt_FMT ",%.17g,%.6e,,,\n", i, (double)S->lambda[i], (double)S->resid[i]);
    }
  }
  PetscCall(ErmAtomicFileCommit(S->comm, fp, tmp, path));
  PetscCall(PetscPrintf(S->comm, "stability: wrote the spectrum to %s\n", path));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilityView(ErmStability S, PetscViewer viewer)
{
  const ErmStabilityInfo *I_ = &S->info;
  static const char       ax[] = "xyz";

  PetscFunctionBeginUser;
  PetscCall(PetscViewerASCIIPrintf(viewer, "ErmStability: %s\n", I_->verdict));
  PetscCall(PetscViewerASCIIPushTab(viewer));
  PetscCall(PetscViewerASCIIPrintf(viewer, "%" PetscInt_FMT " reduced coordinates; %" PetscInt_FMT " translations removed, %" PetscInt_FMT " constraints%s\n", I_->dof, I_->deflated_modes, I_->constraints, S->exact ? " (exact zero modes)" : " (constrained)"));
  for (PetscInt j = 0; j < S->ntrans; j++) PetscCall(PetscViewerASCIIPrintf(viewer, "translation %c: represented fraction %.12g, Rayleigh quotient %.6g\n", ax[S->ndir[j]], (double)S->represented[j], (double)S->rayleigh[j]));
  for (PetscInt i = 0; S->has_constraint && i < S->ncons; i++) {
    if (S->cbody[i] < 0) PetscCall(PetscViewerASCIIPrintf(viewer, "volume constraint: Lagrange multiplier %.10g\n", (double)S->multiplier[i]));
    else PetscCall(PetscViewerASCIIPrintf(viewer, "volume constraint on body %" PetscInt_FMT ": Lagrange multiplier %.10g\n", S->cbody[i] + 1, (double)S->multiplier[i]));
  }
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
