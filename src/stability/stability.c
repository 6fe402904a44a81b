/* ErmStability: spectra of the gauge-reduced Hessian (SLEPc), the inertia certificate and the
   fluctuation free energy (docs/stability.md).

   K = B^T H B (MatPtAP) and M = B^T M_l B, M_l = the lumped vertex masses (barycentric dual area;
   half the incident segment lengths for tubule-only vertices) repeated for the 3 components. B has
   orthonormal columns per vertex, so M is diagonal. The rigid translations t_d are represented in
   reduced coordinates by their M-orthogonal projection c_d = M^-1 B^T M_l t_d onto range(B); those
   with a representable fraction |B c_d|^2_M / |t_d|^2_M above 1e-8 are removed; so are the
   rotations (one non-periodic body) and, where E is Moebius invariant, the special conformal maps,
   above a fraction of 0.1 (docs/stability.md, "Rotations and special conformal maps"). All removals and
   constraints are border columns C of the constrained pencil (inertia.c); the eigensolver sees them
   as SLEPc deflation vectors (exact when they are exact zero modes) or, when a removed vector is
   not an exact eigenvector (a closed vesicle's translations, a volume constraint), through a
   shift-and-invert of the bordered matrix (STSHELL), which is the exact constrained problem. */
#include "stabilityimpl.h"
#include <ermorph/private/kernels/volume.h>
#include <ermorph/private/kernels/dense.h>
#include <ermorph/private/kernels/conformal.h>
#include <math.h>
#include <fenv.h>

#define ERM_STAB_REPRESENTABLE 1e-8  /* smallest represented fraction of a symmetry field that is removed */
#define ERM_STAB_EXACT         1e-10 /* unrepresented fraction below which a translation is an exact zero mode */
#define ERM_STAB_INDEPENDENT   1e-12 /* smallest M-norm^2 fraction left by the Gram-Schmidt of a removed vector */
/* A rotation's or conformal map's normal part is removed only above this fraction (represented, and
   left by the Gram-Schmidt): below it, it may be the discrete geometry's error on a field that is
   tangential or dependent (a relaxed sphere's conformal maps on its translations: up to 0.03 on SE's
   cube at 14 vertices, 0.018 at 194, where removing them took out a pair of l = 3 modes), not a mode
   of the shape (the Willmore torus: 0.22 and 0.32; docs/stability.md). */
#define ERM_STAB_RESOLVED      1e-1

static PetscClassId ErmStabilityClassId = 0;

PetscErrorCode ErmStabilityCreate(ErmEnergy energy, ErmStability *stab)
{
  ErmStability S;

  PetscFunctionBeginUser;
  if (!ErmStabilityClassId) PetscCall(PetscClassIdRegister("ErmStability", &ErmStabilityClassId));
  PetscCall(PetscHeaderCreate(S, ErmStabilityClassId, "ErmStability", "Hessian spectrum and inertia certificate", "ErmStability", ErmEnergyGetMesh(energy)->comm, ErmStabilityDestroy, ErmStabilityView));
  S->energy     = energy; /* referenced, with its mesh at creation */
  S->mesh       = ErmEnergyGetMesh(energy);
  PetscCall(PetscObjectReference((PetscObject)S->energy));
  PetscCall(PetscObjectReference((PetscObject)S->mesh));
  S->comm       = S->mesh->comm;
  S->nev        = 10;
  S->wave_max   = 4;
  S->tol_factor = 1e3;
  S->rounding_factor = 10;
  S->moebius    = PETSC_TRUE;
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
  PetscCall(PetscOptionsReal("-stability_rounding_factor", "When an eigenvalue is <= 0: the tolerance is at least this times the size of the Hessian's rounding errors (sampled by an upward-rounded assembly)", "ErmStabilitySolve", S->rounding_factor, &S->rounding_factor, NULL));
  PetscCall(PetscOptionsInt("-stability_wave_max", "Flat periodic sheets: largest |n|, |m| searched for a mode's dominant wavevector", "ErmStabilityWriteCSV", S->wave_max, &S->wave_max, NULL));
  PetscCall(PetscOptionsString("-stability_vtu", "Write every computed mode as a point field (B v per vertex) to this VTU file", "ErmStabilityWriteVTU", S->vtu, S->vtu, sizeof(S->vtu), NULL));
  PetscCall(PetscOptionsString("-stability_csv", "Write the spectrum (index, eigenvalue, residual, wavevector) to this CSV file", "ErmStabilityWriteCSV", S->csv, S->csv, sizeof(S->csv), NULL));
  PetscCall(PetscViewerDestroy(&S->viewer));
  PetscCall(PetscOptionsViewer("-stability_view", "View after the solve: removed directions, tolerance, counts, EPSView, convergence and residual norms", "ErmStabilityView", &S->viewer, &S->vformat, NULL));
  PetscCall(PetscOptionsBool("-stability_moebius", "With the translations remove the rotations (one non-periodic body, no fixed vertices or wires) and, where E is Moebius invariant, the special conformal maps", "ErmStabilitySolve", S->moebius, &S->moebius, NULL));
  PetscCall(PetscOptionsBool("-stability_fixed_volume", "Spectrum on the tangent space of the enclosed-volume constraint", "ErmStabilitySetConstraint", S->has_constraint, &S->has_constraint, NULL));
  PetscOptionsEnd();
  PetscCheck(S->nev >= 1, S->comm, PETSC_ERR_ARG_OUTOFRANGE, "-stability_nev %" PetscInt_FMT " must be >= 1", S->nev);
  PetscCheck(S->tol_user >= 0 && S->tol_factor > 0 && S->rounding_factor >= 0, S->comm, PETSC_ERR_ARG_OUTOFRANGE, "-stability_tol and -stability_rounding_factor must be >= 0 and -stability_tol_factor > 0");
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
  S->nc = S->nsym = 0;
  for (PetscInt j = 0; j < ERM_STAB_MAXSYM; j++) S->removed[j] = PETSC_FALSE;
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
  if (!ErmObjectRelease(stab)) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmStabilityReset(*stab));
  PetscCall(VecDestroy(&(*stab)->dVdX));
  PetscCall(PetscViewerDestroy(&(*stab)->viewer));
  PetscCall(ErmEnergyDestroy(&(*stab)->energy));
  PetscCall(ErmMeshDestroy(&(*stab)->mesh));
  PetscCall(PetscHeaderDestroy(stab));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilityWDot(Vec w, Vec a, Vec b, PetscReal *d)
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

/* H = the energy's Hessian at X (minus the constraints' multipliers times their volume Hessians)
   and K = B^T H B. */
static PetscErrorCode ErmStabilityAssembleK(ErmStability S, Vec X, Mat *H, Mat *K)
{
  PetscFunctionBeginUser;
  PetscCall(ErmEnergyCreateHessianMatrix(S->energy, H));
  PetscCall(ErmHessianRequireAIJ(*H, "the stability analysis"));
  PetscCall(ErmEnergyComputeHessian(S->energy, X, *H));
  if (S->has_constraint) {
    PetscCall(MatSetOption(*H, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_FALSE));
    for (PetscInt i = 0; i < S->ncons; i++) PetscCall(ErmStabilityAddVolumeHessian(S, S->cbody[i], S->multiplier[i], *H));
  }
  PetscCall(MatPtAP(*H, S->B, MAT_INITIAL_MATRIX, PETSC_DEFAULT, K));
  PetscCall(MatSetOption(*K, MAT_SYMMETRIC, PETSC_TRUE));
  PetscCall(MatSetOption(*K, MAT_SYMMETRY_ETERNAL, PETSC_TRUE));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* rho of K_up - K, K_up assembled (energy Hessian and PtAP) with every operation rounded upward:
   the difference is the size of the assembly's rounding errors, which is eps times the size of the
   summands, not of K: it stays large where they cancel (a zero Hessian assembled from nonzero
   terms). A sample, not a bound (docs/stability.md, "Tolerance"). */
PetscErrorCode ErmStabilityRoundingBound(ErmStability S, PetscReal *rho)
{
  Mat            Hu = NULL, Ku = NULL;
  Vec            X;
  const int      mode = fegetround();
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetCoordinates(S->mesh, &X));
  PetscCheck(!fesetround(FE_UPWARD), S->comm, PETSC_ERR_SUP, "Cannot set the rounding mode upward");
  ierr = ErmStabilityAssembleK(S, X, &Hu, &Ku);
  fesetround(mode);
  PetscCall(ierr);
  PetscCall(MatAXPY(Ku, -1, S->K, DIFFERENT_NONZERO_PATTERN));
  PetscCall(ErmStabilitySpectralBound(S, Ku, rho));
  PetscCall(MatDestroy(&Ku));
  PetscCall(MatDestroy(&Hu));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The M_l-weighted centroid c of the vertices and their M_l-weighted mean |x - c|^2 s. */
static PetscErrorCode ErmStabilityCentre(Vec X, Vec Ml, PetscReal c[3], PetscReal *s)
{
  const PetscScalar *x, *ml;
  PetscInt           n;
  PetscReal          sum[4] = {0, 0, 0, 0}, ss = 0;
  MPI_Comm           comm = PetscObjectComm((PetscObject)X);

  PetscFunctionBeginUser;
  PetscCall(VecGetLocalSize(X, &n));
  PetscCall(VecGetArrayRead(X, &x));
  PetscCall(VecGetArrayRead(Ml, &ml));
  for (PetscInt i = 0; i < n; i += 3) {
    for (int d = 0; d < 3; d++) sum[d] += PetscRealPart(ml[i] * x[i + d]);
    sum[3] += PetscRealPart(ml[i]);
  }
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, sum, 4, MPIU_REAL, MPI_SUM, comm));
  for (int d = 0; d < 3; d++) c[d] = sum[d] / sum[3];
  for (PetscInt i = 0; i < n; i += 3)
    for (int d = 0; d < 3; d++) ss += PetscRealPart(ml[i]) * PetscSqr(PetscRealPart(x[i + d]) - c[d]);
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &ss, 1, MPIU_REAL, MPI_SUM, comm));
  *s = ss / sum[3];
  PetscCall(VecRestoreArrayRead(Ml, &ml));
  PetscCall(VecRestoreArrayRead(X, &x));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Symmetry field k at X: the translation e_k (k < 3), the rotation e_b x y / sqrt(s) (k = 3 + b)
   or the special conformal map v_b(y) / s (k = 6 + b, kernels/conformal.h), y = x - c; scaled to
   the translations' size (their represented fractions and Rayleigh quotients do not depend on it). */
static PetscErrorCode ErmStabilitySymmetryField(Vec X, PetscInt k, const PetscReal c[3], PetscReal s, Vec f)
{
  const PetscScalar *x;
  PetscScalar       *pf;
  PetscInt           n;
  const int          b = (int)(k % 3);

  PetscFunctionBeginUser;
  PetscCall(VecGetLocalSize(X, &n));
  PetscCall(VecGetArrayRead(X, &x));
  PetscCall(VecGetArray(f, &pf));
  for (PetscInt i = 0; i < n; i += 3) {
    const double y[3] = {PetscRealPart(x[i]) - c[0], PetscRealPart(x[i + 1]) - c[1], PetscRealPart(x[i + 2]) - c[2]};
    double       v[3] = {0, 0, 0};
    if (k < 3) v[b] = 1;
    else if (k < 6) {
      v[(b + 1) % 3] = -y[(b + 2) % 3] / PetscSqrtReal(s); /* e_b x y */
      v[(b + 2) % 3] = y[(b + 1) % 3] / PetscSqrtReal(s);
    } else {
      ErmConformalField(y, b, v);
      for (int d = 0; d < 3; d++) v[d] /= s;
    }
    for (int d = 0; d < 3; d++) pf[i + d] = v[d];
  }
  PetscCall(VecRestoreArray(f, &pf));
  PetscCall(VecRestoreArrayRead(X, &x));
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
    if (bad[0]) PetscCall(VecDestroy(&G)); /* a caller that catches the error must not leak it */
    PetscCheck(!bad[0], S->comm, PETSC_ERR_ARG_CORRUPT, "Stability: the energy is not finite on this mesh (%s)", bad);
    PetscCall(ErmMeshGetCoordinates(m, &X));
    PetscCall(ErmGaugeCreate(m, &S->gauge));
    PetscCall(ErmGaugeGetMatrix(S->gauge, &S->B));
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
      PetscCall(VecDestroy(&gr));
      PetscCall(VecDestroy(&dV));
    }
    PetscCall(VecDestroy(&G));
  }
  PetscCall(ErmStabilityAssembleK(S, X, &S->H, &S->K));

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
    {
      char msg[128] = "";
      if (bad >= 0) PetscCall(PetscSNPrintf(msg, sizeof(msg), "stability: vertex %" PetscInt_FMT " has no mass (no faces, no segments)", (m->vorig ? m->vorig[bad] : m->vstart + bad) + 1));
      PetscCall(ErmMeshRaise(m, (PetscBool)(bad >= 0), msg));
    }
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

  /* symmetries: translations; rotations on one non-periodic body; conformal maps where E is also Moebius invariant */
  {
    PetscInt  lfixed = 0, gfixed, nfield = 3;
    PetscReal cen[3] = {0, 0, 0}, s = 1;
    Vec       f, t, w, c[ERM_STAB_MAXSYM];
    for (PetscInt v = 0; v < m->nv_owned; v++)
      if (m->vflags[v] & ERM_VERTEX_FIXED) lfixed++;
    PetscCallMPI(MPI_Allreduce(&lfixed, &gfixed, 1, MPIU_INT, MPI_SUM, S->comm));
    if (S->moebius && !gfixed && !m->wires && m->nbodies <= 1) {
      PetscBool moebius;
      PetscCall(ErmEnergyIsMoebiusInvariant(S->energy, &moebius));
      if (moebius) nfield = ERM_STAB_MAXSYM;
      else if (!m->periodic[0] && !m->periodic[1] && !m->periodic[2]) nfield = 6; /* rotations: a symmetry of every energy there */
    }
    if (nfield > 3) PetscCall(ErmStabilityCentre(X, Ml, cen, &s));
    PetscCall(VecDuplicate(X, &f));
    PetscCall(VecDuplicate(X, &t));
    PetscCall(MatCreateVecs(S->B, &w, NULL));
    for (PetscInt k = 0; k < nfield && !gfixed; k++) {
      PetscReal wc, KC, total;
      Vec       Kc;
      PetscCall(ErmStabilitySymmetryField(X, k, cen, s, f));
      PetscCall(VecPointwiseMult(t, Ml, f));
      PetscCall(VecDot(t, f, &total));
      PetscCall(MatMultTranspose(S->B, t, w)); /* B^T M_l f */
      PetscCall(VecDuplicate(w, &c[S->nsym]));
      PetscCall(VecPointwiseDivide(c[S->nsym], w, S->Mdiag));
      PetscCall(VecDot(w, c[S->nsym], &wc));
      S->sym[S->nsym]         = k;
      S->represented[S->nsym] = wc / total;
      S->rayleigh[S->nsym]    = 0;
      S->independent[S->nsym] = -1; /* not representable: not offered to the Gram-Schmidt */
      if (!(wc / total > (k < 3 ? ERM_STAB_REPRESENTABLE : ERM_STAB_RESOLVED))) PetscCall(VecDestroy(&c[S->nsym]));
      else {
        PetscCall(VecDuplicate(w, &Kc));
        PetscCall(MatMult(S->K, c[S->nsym], Kc));
        PetscCall(VecDot(Kc, c[S->nsym], &KC));
        PetscCall(VecDestroy(&Kc));
        S->rayleigh[S->nsym] = KC / wc;
      }
      S->nsym++;
    }
    /* removed vectors z (M^-1 C) M-orthonormal; C = M z. A field dependent on those before it (a
       sphere's conformal maps on its translations) is not removed. */
    for (PetscInt j = 0; j < S->nsym + (S->has_constraint ? S->ncons : 0); j++) {
      Vec       z;
      PetscReal nrm0, nrm;
      if (j < S->nsym && !c[j]) continue;
      if (j < S->nsym) z = c[j];
      else {
        PetscCall(VecDuplicate(cr[j - S->nsym], &z));
        PetscCall(VecPointwiseDivide(z, cr[j - S->nsym], S->Mdiag));
      }
      PetscCall(ErmStabilityWDot(S->Mdiag, z, z, &nrm0));
      for (PetscInt pass = 0; pass < 2; pass++)
        for (PetscInt i = 0; i < S->nc; i++) {
          PetscReal p;
          PetscCall(ErmStabilityWDot(S->Mdiag, S->Z[i], z, &p));
          PetscCall(VecAXPY(z, -p, S->Z[i]));
        }
      PetscCall(ErmStabilityWDot(S->Mdiag, z, z, &nrm));
      if (j < S->nsym) S->independent[j] = nrm / nrm0;
      if (!(nrm > (j < S->nsym && S->sym[j] >= 3 ? ERM_STAB_RESOLVED : ERM_STAB_INDEPENDENT) * nrm0)) {
        PetscCall(VecDestroy(&z));
        continue;
      }
      if (j < S->nsym) S->removed[j] = PETSC_TRUE;
      PetscCall(VecScale(z, 1 / PetscSqrtReal(nrm)));
      S->Z[S->nc] = z;
      PetscCall(VecDuplicate(z, &S->C[S->nc]));
      PetscCall(VecPointwiseMult(S->C[S->nc], z, S->Mdiag));
      S->nc++;
    }
    /* exact zero modes: only removed translations and rotations, wholly represented */
    S->exact = S->has_constraint ? PETSC_FALSE : PETSC_TRUE;
    for (PetscInt j = 0; j < S->nsym; j++)
      if (S->removed[j] && (S->sym[j] >= 6 || 1 - S->represented[j] > ERM_STAB_EXACT)) S->exact = PETSC_FALSE;
    PetscCall(VecDestroy(&f));
    PetscCall(VecDestroy(&t));
    PetscCall(VecDestroy(&w));
    for (PetscInt i = 0; i < ERM_MAX_VOLUME_CONSTRAINTS; i++) PetscCall(VecDestroy(&cr[i]));
  }
  PetscCall(VecDestroy(&Ml));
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
  S->info.deflated_rotations = S->info.deflated_conformal = 0;
  for (PetscInt j = 0; j < S->nsym; j++) {
    if (S->removed[j] && S->sym[j] >= 6) S->info.deflated_conformal++;
    else if (S->removed[j] && S->sym[j] >= 3) S->info.deflated_rotations++;
  }
  S->info.constraints    = S->has_constraint ? S->ncons : 0;
  PetscCheck(N > S->nc, S->comm, PETSC_ERR_ARG_WRONG, "Stability: no reduced coordinates left after removing %" PetscInt_FMT " directions", S->nc);
  PetscCall(ErmStabilityCertify(S));
  if (S->bord->failed[0]) PetscCall(ErmStabilitySetUncertified(S)); /* in the bisection for the shift */
  if (!S->index_only && S->info.certified) PetscCall(ErmStabilityEigen(S));
  S->info.seconds_factor = S->bord->seconds;
  PetscCall(PetscTime(&t1));
  S->info.seconds = t1 - t0;
  if (!S->quiet) {
    PetscCall(PetscPrintf(S->comm, "stability: %s; %" PetscInt_FMT " reduced coordinates, %" PetscInt_FMT " removed, tolerance %.3g, %" PetscInt_FMT " factorisations %.3g s", S->info.verdict, N, S->nc, (double)S->info.tolerance, S->bord->nfactor, (double)S->info.seconds_factor));
    if (S->nconv) PetscCall(PetscPrintf(S->comm, "; lowest eigenvalue %.10g (%s/%s %.3g s)", (double)S->lambda[0], S->info.eps_type, S->info.st_type, (double)S->info.seconds_eps));
    PetscCall(PetscPrintf(S->comm, "\n"));
  }
  if (S->viewer) {
    PetscCall(PetscViewerPushFormat(S->viewer, S->vformat));
    PetscCall(ErmStabilityView(S, S->viewer));
    PetscCall(PetscViewerPopFormat(S->viewer));
  }
  if (S->vtu[0]) PetscCall(ErmStabilityWriteVTU(S, S->vtu));
  if (S->csv[0]) PetscCall(ErmStabilityWriteCSV(S, S->csv));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmStabilityCountNegative(ErmStability S, PetscReal tol, PetscInt *n, PetscReal *threshold)
{
  PetscReal rho;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshCheckDistributed(ErmEnergyGetMesh(S->energy), "ErmStabilityCountNegative"));
  PetscCall(ErmStabilityReset(S));
  PetscCall(ErmStabilityBuildOperators(S));
  PetscCall(ErmStabilitySpectralBound(S, S->K, &rho));
  *threshold = PetscMax(tol, S->tol_factor * PETSC_MACHINE_EPSILON * rho);
  PetscCall(ErmBorderedCreate(S->K, S->Mdiag, S->nc, S->C, &S->bord));
  PetscCall(ErmStabilityCountBelow(S, -*threshold, n));
  if (*n > 0 && S->rounding_factor > 0) { /* as the certificate: not below the assembly's rounding errors */
    PetscReal rr;
    PetscCall(ErmStabilityRoundingBound(S, &rr));
    if (S->rounding_factor * rr > *threshold) {
      *threshold = S->rounding_factor * rr;
      PetscCall(ErmStabilityCountBelow(S, -*threshold, n));
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ErmRelaxModeCheck for the relaxation's saddle escape (docs/relax.md, "Saddles"): the count below
   -max(tol, the certificate's tolerance) from one LDL^T factorisation, and only when it is positive
   the lowest eigenpair (its mode scaled to a largest component of 1). */
PetscErrorCode ErmStabilityModeCheck(ErmEnergy e, PetscBool constrained, PetscReal tol, PetscInt *index, PetscReal *threshold, PetscReal *lambda0, Vec mode, void *ctx)
{
  ErmStability S;

  PetscFunctionBeginUser;
  (void)ctx;
  *lambda0 = 0;
  PetscCall(ErmStabilityCreate(e, &S));
  S->quiet = PETSC_TRUE;
  if (constrained) PetscCall(ErmStabilitySetConstraint(S, NULL));
  PetscCall(ErmStabilityCountNegative(S, tol, index, threshold));
  if (*index > 0) {
    PetscReal vmax;
    S->nev = 1;
    PetscCall(ErmStabilitySolve(S));
    PetscCheck(S->nconv >= 1, S->comm, PETSC_ERR_NOT_CONVERGED, "The saddle check counted %" PetscInt_FMT " negative modes but the eigensolver computed none", *index);
    *lambda0 = S->lambda[0];
    PetscCall(ErmStabilityGetMode(S, 0, mode));
    PetscCall(VecNorm(mode, NORM_INFINITY, &vmax));
    PetscCall(VecScale(mode, 1 / vmax));
  }
  PetscCall(ErmStabilityDestroy(&S));
  PetscFunctionReturn(PETSC_SUCCESS);
}

ERM_DEFINE_GETTER(ErmStabilityGetInfo, ErmStability, ErmStabilityInfo, info)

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
