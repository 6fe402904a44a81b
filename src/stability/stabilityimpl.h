/* Internal layout of ErmStability (src/stability only). */
#ifndef ERMORPH_STABILITYIMPL_H
#define ERMORPH_STABILITYIMPL_H

#include <ermorph/private/energyimpl.h>
#include <slepceps.h>

#define ERM_STAB_MAXSYM 9                                      /* symmetry fields: translations, rotations, special conformal maps */
#define ERM_STAB_MAXC   (ERM_STAB_MAXSYM + ERM_MAX_VOLUME_CONSTRAINTS) /* border columns: symmetries + constraints */

/* The bordered matrix A(tau) = [K - tau M, C; C^T, 0] and its MUMPS LDL^T factor. The k border
   unknowns are appended to the last rank's rows, so the first n rows keep K's numbering. Its
   inertia is In(W^T (K - tau M) W) + (k, k, 0), W a basis of ker C^T, and
   det A = (-1)^k det(W^T (K - tau M) W) det(C^T M^-1 C) / det(W^T M W) * det M ... (inertia.c). */
typedef struct {
  MPI_Comm  comm;
  Mat       K;     /* borrowed */
  Vec       Mdiag; /* borrowed: the (diagonal) reduced mass */
  PetscInt  n, k, nloc, kloc;
  Vec       C[ERM_STAB_MAXC]; /* borrowed */
  Mat       A, F;
  Vec       D0, Mb;            /* A(0)'s diagonal; M's diagonal in the bordered layout (0 on the border) */
  PetscBool symbolic, assembled, factored, det; /* det: the factor has MUMPS's determinant */
  PetscReal tau;               /* of the assembled matrix and of the current numeric factor */
  Vec       rhs, sol;          /* bordered layout */
  PetscReal logdetG;           /* ln det(C^T M^-1 C) */
  PetscInt  nfactor;           /* numeric factorisations done */
  char      failed[128];       /* why no certificate can be made from this matrix (empty: it can) */
  PetscLogDouble seconds;
} ErmBordered;

PETSC_INTERN PetscErrorCode ErmBorderedCreate(Mat K, Vec Mdiag, PetscInt k, const Vec C[], ErmBordered **);
PETSC_INTERN PetscErrorCode ErmBorderedDestroy(ErmBordered **);
/* Factor A(tau): one symbolic analysis for every tau (A(tau) - A(0) is diagonal); a no-op when
   the current factor is at tau (and has the determinant, if asked). A failed factorisation (and
   dependent border columns, in Create and Inertia) sets b->failed instead of raising: a
   certificate that cannot be made is a verdict (ErmStabilityInfo.certified). */
PETSC_INTERN PetscErrorCode ErmBorderedFactor(ErmBordered *, PetscReal tau, PetscBool det);
/* Of the constrained pencil at the current tau: eigenvalues below tau, numerically zero pivots. */
PETSC_INTERN PetscErrorCode ErmBorderedInertia(ErmBordered *, PetscInt *nbelow, PetscInt *nzero);
/* ln |prod (lambda_i - tau)| of the constrained pencil and its sign; needs det = true. */
PETSC_INTERN PetscErrorCode ErmBorderedLogDet(ErmBordered *, PetscReal *logdet, PetscInt *sign);
/* x = W (W^T (K - tau M) W)^-1 W^T b: solve A [x; y] = [b; 0]. */
PETSC_INTERN PetscErrorCode ErmBorderedSolve(ErmBordered *, Vec b, Vec x);

struct _p_ErmStability {
  PETSCHEADER(ErmObjectOps);
  MPI_Comm  comm;
  ErmMesh   mesh;
  ErmEnergy energy;

  /* options */
  PetscInt  nev, wave_max;
  PetscBool index_only, quiet, moebius; /* moebius: remove rotations and conformal maps too */
  PetscViewer       viewer; /* -stability_view */
  PetscViewerFormat vformat;
  PetscReal tol_factor, tol_user, rounding_factor;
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

  /* removed directions: symmetries (the representable fields, each removed unless dependent on
     those before it) then constraints */
  PetscInt  nsym, sym[ERM_STAB_MAXSYM];                  /* field k (ErmStabilitySymmetryField) */
  PetscReal represented[ERM_STAB_MAXSYM], rayleigh[ERM_STAB_MAXSYM];
  PetscReal independent[ERM_STAB_MAXSYM];                /* M-norm^2 fraction left by the Gram-Schmidt */
  PetscBool removed[ERM_STAB_MAXSYM];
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

/* stability.c */
/* <a, b>_W = sum w a b (W a diagonal weight) */
PETSC_INTERN PetscErrorCode ErmStabilityWDot(Vec w, Vec a, Vec b, PetscReal *d);
/* certify.c: the inertia certificate (counts of the bordered factor) and its verdict */
PETSC_INTERN PetscErrorCode ErmStabilityCertify(ErmStability);
/* rho >= max |lambda| of the pencil (A, M) */
PETSC_INTERN PetscErrorCode ErmStabilitySpectralBound(ErmStability, Mat A, PetscReal *rho);
PETSC_INTERN PetscErrorCode ErmStabilityRoundingBound(ErmStability, PetscReal *rho);
/* eigenvalues <= tau (null pivots included) */
PETSC_INTERN PetscErrorCode ErmStabilityCount(ErmStability, PetscReal tau, PetscBool det, PetscInt *n);
/* eigenvalues < tau (null pivots excluded: an eigenvalue at -tol is within the tolerance) */
PETSC_INTERN PetscErrorCode ErmStabilityCountBelow(ErmStability, PetscReal tau, PetscInt *n);
PETSC_INTERN PetscErrorCode ErmStabilitySetVerdict(ErmStability, PetscInt nneg, PetscInt nbelow);
PETSC_INTERN PetscErrorCode ErmStabilityCountTol(ErmStability);
/* The verdict when the bordered factor has failed (S->bord->failed): an outcome, not an error. */
PETSC_INTERN PetscErrorCode ErmStabilitySetUncertified(ErmStability);
/* spectrum.c: the lowest eigenpairs (SLEPc; shift-and-invert of the bordered matrix when needed) */
PETSC_INTERN PetscErrorCode ErmStabilityEigen(ErmStability);

#endif
