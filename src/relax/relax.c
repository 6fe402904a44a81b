/* ErmRelax: TAO on gauge-reduced coordinates, in cycles.

   Each cycle builds the gauge B at X0 and minimises f(u) = E(X0 + B u) with gradient B^T g and
   Hessian B^T H B (MatPtAP), so -tao_test_gradient / -tao_test_hessian see exact derivatives.
   A cycle ends when TAO converges or after -relax_cycle_its iterations; then X0 <- X. When the
   largest vertex displacement of a cycle is below -relax_refine_tol times the cell size, the
   shape has settled at this resolution. Bad geometry (a degenerate face) makes the energy
   PETSC_INFINITY, which a backtracking line search rejects; an energy that keeps falling past
   any physical scale is reported as unbounded below, with the term that drives it. */
#include <ermorph/private/energyimpl.h>
#include <petsctao.h>
#include <signal.h>

static volatile sig_atomic_t ErmRelaxInterrupted = 0;
static void                  ErmRelaxOnSignal(int sig) { ErmRelaxInterrupted = sig; }

/* Initial Hessian of lmvm/blmvm: PETSc's own (a diagonal Broyden update from the identity), or the
   diagonal of the reduced Hessian at the cycle start (docs/relax.md, "TAO types") */
typedef enum { ERM_LMVM_H0_PETSC, ERM_LMVM_H0_DIAGONAL } ErmLMVMH0;
static const char *const ErmLMVMH0Types[] = {"petsc", "diagonal", "ErmLMVMH0", "ERM_LMVM_H0_", NULL};

struct _p_ErmRelax {
  ErmMesh   mesh;
  ErmEnergy energy;
  ErmGauge  gauge;
  Mat       B, H, Hr, H0; /* H0: the lmvm/blmvm initial Hessian */
  PetscObjectState Hr_nzstate; /* nonzero state of H when Hr's symbolic product was formed */
  Vec       X0, X, G;
  Tao       tao;

  /* options */
  PetscInt        cycle_its, max_cycles, refine_levels, edge_rings;
  ErmRefineRule   refine_rule;
  PetscReal       refine_tol, energy_tol, unbounded_factor;
  PetscBool       quiet, remesh;
  ErmLMVMH0       lmvm_h0; /* the initial Hessian of lmvm/blmvm */
  ErmRemeshParams remesh_params;

  /* fixed-volume constraint: X(u) = X0 + B u + s(u) w with V(X(u)) = V0 exactly */
  PetscBool ls_fallback; /* the More-Thuente line search failed once: Armijo from then on */
  PetscBool vconstrained;
  PetscReal V0, lambda;    /* target, Lagrange multiplier (the pressure) */
  Vec       w, gradV;      /* correction direction B B^T dV(X0); dV at the last point */
  Mat       HV;            /* volume Hessian, same pattern as H */
  Mat       Kshell;        /* exact constrained reduced Hessian (PB)^T (H - lambda HV) (PB) */
  Vec       t3a, t3b;      /* 3n work vectors for the shell */

  /* state */
  PetscReal    E0, scale; /* energy at the start and its scale, for the unbounded test */
  char         unbounded[256];
  ErmRelaxInfo info;
  PetscReal    E_level;    /* the energy the last refinement started from */
  PetscBool    has_resume; /* continue a checkpointed run from resume (ErmRelaxSetResumeState) */
  ErmRelaxState resume;
  PetscLogStage stage;
};

PetscErrorCode ErmRelaxCreate(ErmEnergy energy, ErmRelax *relax)
{
  ErmRelax r;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&r));
  r->energy           = energy;
  r->mesh             = ErmEnergyGetMesh(energy);
  r->cycle_its        = 200;
  r->max_cycles       = 50;
  r->refine_tol       = 0.05;
  r->refine_rule      = ERM_REFINE_HERMITE;
  r->energy_tol       = 0;
  r->unbounded_factor = 1e3;
  r->remesh           = PETSC_TRUE;
  r->lmvm_h0          = ERM_LMVM_H0_DIAGONAL;
  r->edge_rings       = 8; /* the edge balance needs >= 1, the travel of an edge spreads over more: docs/relax.md, "Edge following" */
  PetscCall(ErmRemeshParamsDefault(&r->remesh_params));
  PetscCall(PetscStrncpy(r->info.tao_type, TAONLS, sizeof(r->info.tao_type))); /* fastest on the cylinder: docs/benchmarks.md */
  PetscCall(PetscStrncpy(r->info.reason, "not run", sizeof(r->info.reason)));
  PetscCall(ErmLogStageGet("ErmRelax", &r->stage));
  *relax = r;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxSetFromOptions(ErmRelax r)
{
  PetscFunctionBeginUser;
  PetscOptionsBegin(r->mesh->comm, NULL, "Relaxation: TAO on gauge-reduced coordinates", "ErmRelax");
  PetscCall(PetscOptionsInt("-relax_cycle_its", "TAO iterations per cycle before rebasing X0 and the gauge", "ErmRelaxSolve", r->cycle_its, &r->cycle_its, NULL));
  PetscCall(PetscOptionsInt("-relax_cycles", "Maximum number of relaxation cycles", "ErmRelaxSolve", r->max_cycles, &r->max_cycles, NULL));
  PetscCall(PetscOptionsReal("-relax_refine_tol", "A cycle whose largest vertex displacement is below this fraction of the cell size has settled", "ErmRelaxSolve", r->refine_tol, &r->refine_tol, NULL));
  PetscCall(PetscOptionsReal("-relax_unbounded_factor", "Report the energy unbounded below when it falls below -factor times its initial scale", "ErmRelaxSolve", r->unbounded_factor, &r->unbounded_factor, NULL));
  PetscCall(PetscOptionsBool("-relax_quiet", "Do not print a line per cycle", "ErmRelaxSolve", r->quiet, &r->quiet, NULL));
  PetscCall(PetscOptionsInt("-relax_refine", "Refinement levels (1-to-4) after the shape has settled at each level", "ErmRelaxSolve", r->refine_levels, &r->refine_levels, NULL));
  PetscCall(PetscOptionsEnum("-relax_refine_rule", "Where refinement puts the new vertices: midpoint (of the chords) or hermite (on the smooth curve through the ends)", "ErmMeshRefine", ErmRefineRules, (PetscEnum)r->refine_rule, (PetscEnum *)&r->refine_rule, NULL));
  PetscCall(PetscOptionsReal("-relax_energy_tol", "Stop refining when a refinement changes the energy by less than this fraction", "ErmRelaxSolve", r->energy_tol, &r->energy_tol, NULL));
  PetscCall(PetscOptionsEnum("-relax_lmvm_initial_hessian", "Initial Hessian H0 of -tao_type lmvm/blmvm: petsc (its own, from the identity) or diagonal (of the reduced Hessian at each cycle start; the largest where it is not positive)", "ErmRelaxSolve", ErmLMVMH0Types, (PetscEnum)r->lmvm_h0, (PetscEnum *)&r->lmvm_h0, NULL));
  PetscCall(PetscOptionsInt("-relax_edge_rings", "Rows of interior vertices that a free edge's conormal move carries tangentially (0: none)", "ErmGaugeCreateEdgeFollowing", r->edge_rings, &r->edge_rings, NULL));
  PetscCall(PetscOptionsBool("-relax_remesh", "Remesh (flips, splits, collapses, smoothing: -remesh_*) between cycles", "ErmRelaxSolve", r->remesh, &r->remesh, NULL));
  {
    PetscReal V = -1, f = -1;
    PetscBool keep = PETSC_FALSE, vfree = PETSC_FALSE, setV, setf, setkeep;
    PetscCall(ErmMeshGetTargetVolume(r->mesh, &r->vconstrained, &r->V0));
    PetscCall(PetscOptionsReal("-volume", "Hold the enclosed volume at this value", "ErmRelaxSolve", V, &V, &setV));
    PetscCall(PetscOptionsReal("-volume_fraction", "Hold the volume on the inner side at this fraction of the cell volume", "ErmRelaxSolve", f, &f, &setf));
    PetscCall(PetscOptionsBool("-volume_keep", "Hold the enclosed volume at its initial value", "ErmRelaxSolve", keep, &keep, &setkeep));
    PetscCall(PetscOptionsBool("-volume_free", "Drop any volume constraint a file or checkpoint carries", "ErmRelaxSolve", vfree, &vfree, NULL));
    PetscCheck((setV ? 1 : 0) + (setf ? 1 : 0) + (keep ? 1 : 0) <= 1, r->mesh->comm, PETSC_ERR_ARG_INCOMP, "Give only one of -volume, -volume_fraction and -volume_keep");
    PetscCheck(!vfree || !(setV || setf || keep), r->mesh->comm, PETSC_ERR_ARG_INCOMP, "-volume_free contradicts -volume, -volume_fraction or -volume_keep");
    if (setV) {
      PetscCheck(V > 0 && !PetscIsInfOrNanReal(V), r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-volume %g must be positive", (double)V);
      r->vconstrained = PETSC_TRUE;
      r->V0           = V;
    }
    if (setf) {
      const PetscReal Vcell = r->mesh->L[0] * r->mesh->L[1] * r->mesh->L[2];
      PetscCheck(f > 0 && f < 1, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-volume_fraction %g must be in (0, 1)", (double)f);
      PetscCheck(r->mesh->periodic[0] && r->mesh->periodic[1] && r->mesh->periodic[2] && Vcell > 0, r->mesh->comm, PETSC_ERR_ARG_WRONG, "-volume_fraction needs a cell periodic in x, y and z; use -volume");
      r->vconstrained = PETSC_TRUE;
      r->V0           = f * Vcell;
    }
    if (keep) {
      r->vconstrained = PETSC_TRUE;
      PetscCall(ErmMeshGetVolume(r->mesh, &r->V0));
    }
    if (vfree) r->vconstrained = PETSC_FALSE;
    if (r->vconstrained) PetscCall(ErmMeshCheckEnclosesVolume(r->mesh, "a volume constraint"));
  }
  PetscOptionsEnd();
  PetscCall(ErmRemeshSetFromOptions(r->mesh->comm, &r->remesh_params));
  PetscCheck(r->cycle_its >= 1 && r->max_cycles >= 1, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_cycle_its and -relax_cycles must be >= 1");
  PetscCheck(r->refine_tol > 0 && r->unbounded_factor > 1, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_refine_tol must be > 0 and -relax_unbounded_factor > 1");
  PetscCheck(r->refine_levels >= 0 && r->energy_tol >= 0, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_refine and -relax_energy_tol must be >= 0");
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Everything sized to the current mesh; rebuilt when remeshing or refining changes it. */
static PetscErrorCode ErmRelaxResetMesh(ErmRelax r)
{
  PetscFunctionBeginUser;
  PetscCall(TaoDestroy(&r->tao));
  PetscCall(ErmGaugeDestroy(&r->gauge));
  r->B = NULL;
  PetscCall(MatDestroy(&r->H));
  PetscCall(MatDestroy(&r->HV));
  PetscCall(MatDestroy(&r->Hr));
  PetscCall(MatDestroy(&r->H0));
  PetscCall(MatDestroy(&r->Kshell));
  PetscCall(VecDestroy(&r->X0));
  PetscCall(VecDestroy(&r->X));
  PetscCall(VecDestroy(&r->G));
  PetscCall(VecDestroy(&r->w));
  PetscCall(VecDestroy(&r->gradV));
  PetscCall(VecDestroy(&r->t3a));
  PetscCall(VecDestroy(&r->t3b));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmRelaxSetUpMesh(ErmRelax r)
{
  Vec X;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetCoordinates(r->mesh, &X));
  PetscCall(VecDuplicate(X, &r->X0));
  PetscCall(VecDuplicate(X, &r->X));
  PetscCall(VecDuplicate(X, &r->G));
  PetscCall(VecCopy(X, r->X0));
  PetscCall(ErmEnergyCreateHessianMatrix(r->energy, &r->H));
  if (r->vconstrained) {
    PetscCall(VecDuplicate(X, &r->w));
    PetscCall(VecDuplicate(X, &r->gradV));
    PetscCall(VecDuplicate(X, &r->t3a));
    PetscCall(VecDuplicate(X, &r->t3b));
    PetscCall(MatDuplicate(r->H, MAT_DO_NOT_COPY_VALUES, &r->HV));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxDestroy(ErmRelax *relax)
{
  ErmRelax r;

  PetscFunctionBeginUser;
  if (!relax || !*relax) PetscFunctionReturn(PETSC_SUCCESS);
  r = *relax;
  PetscCall(ErmRelaxResetMesh(r));
  PetscCall(PetscFree(r));
  *relax = NULL;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxGetInfo(ErmRelax r, ErmRelaxInfo *info)
{
  PetscFunctionBeginUser;
  *info = r->info;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Volume at X and, if gradV, its gradient (global Vec). Moves the mesh coordinates to X. */
static PetscErrorCode ErmRelaxVolume(ErmRelax r, Vec X, PetscReal *V, Vec gradV)
{
  ErmMesh          m = r->mesh;
  const PetscReal *x;
  PetscScalar     *g = NULL;
  PetscReal        v = 0;
  Vec              Gl = NULL; /* local gradient (owned + ghosts) on distributed meshes */

  PetscFunctionBeginUser;
  PetscCall(ErmMeshSetCoordinates(m, X));
  if (gradV) {
    PetscCall(VecZeroEntries(gradV));
    if (m->g2l) {
      PetscCall(VecDuplicate(m->Xl, &Gl));
      PetscCall(VecZeroEntries(Gl));
    }
    PetscCall(VecGetArray(Gl ? Gl : gradV, &g));
  }
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  PetscCall(ErmMeshAddVolume(m, x, 1, &v, g, NULL));
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  if (gradV) {
    PetscCall(VecRestoreArray(Gl ? Gl : gradV, &g));
    if (Gl) {
      PetscCall(VecScatterBegin(m->g2l, Gl, gradV, ADD_VALUES, SCATTER_REVERSE));
      PetscCall(VecScatterEnd(m->g2l, Gl, gradV, ADD_VALUES, SCATTER_REVERSE));
      PetscCall(VecDestroy(&Gl));
    }
  }
  PetscCall(MPIU_Allreduce(&v, V, 1, MPIU_REAL, MPIU_SUM, m->comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* X <- X + s w with s solving V(X + s w) = V0 (Newton from s = 0; V is cubic in s). On return
   gradV holds dV at the projected point. ok is false if the projection cannot be made (then the
   trial point is rejected). Newton starts from 0, not from the last trial point's s: after a wild
   trial it reached another root, so X(u) depended on the evaluation history (lmvm on the cube
   sphere: u = 0 evaluated to E 157 instead of 49, the cycle's displacement 0.96 at u = 0). */
static PetscErrorCode ErmRelaxProject(ErmRelax r, Vec X, PetscBool *ok)
{
  PetscReal V, d, tol = 1e-13 * PetscAbsReal(r->V0);

  PetscFunctionBeginUser;
  *ok = PETSC_FALSE;
  for (PetscInt it = 0; it < 30; it++) {
    PetscCall(ErmRelaxVolume(r, X, &V, r->gradV));
    if (PetscAbsReal(V - r->V0) <= tol) {
      *ok = PETSC_TRUE;
      break;
    }
    PetscCall(VecDot(r->gradV, r->w, &d));
    if (!(PetscAbsReal(d) > 0) || PetscIsInfOrNanReal(V)) break;
    PetscCall(VecAXPY(X, -(V - r->V0) / d, r->w));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* X(u) = X0 + B u (+ s(u) w on the constraint); f = E(X(u)), gu = (dX/du)^T g. With the
   constraint, (dX/du)^T g = B^T (g - lambda dV), lambda = (w . g) / (w . dV): the Lagrange
   multiplier, i.e. the pressure that holds the volume. */
static PetscErrorCode ErmRelaxFormFunctionGradient(Tao tao, Vec u, PetscReal *f, Vec gu, void *ctx)
{
  ErmRelax  r = (ErmRelax)ctx;
  PetscBool ok = PETSC_TRUE;

  PetscFunctionBeginUser;
  (void)tao;
  PetscCall(MatMultAdd(r->B, u, r->X0, r->X));
  if (r->vconstrained) PetscCall(ErmRelaxProject(r, r->X, &ok));
  if (!ok) {
    *f = PETSC_INFINITY;
    if (gu) PetscCall(VecZeroEntries(gu));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, r->X, f, r->G));
  if (*f >= PETSC_INFINITY) { /* a rejected trial point */
    if (gu) PetscCall(VecZeroEntries(gu));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (r->vconstrained) {
    PetscReal wg, wv;
    PetscCall(VecDot(r->w, r->G, &wg));
    PetscCall(VecDot(r->w, r->gradV, &wv));
    r->lambda = wg / wv;
    PetscCall(VecAXPY(r->G, -r->lambda, r->gradV));
  }
  if (gu) PetscCall(MatMultTranspose(r->B, r->G, gu));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The exact constrained reduced Hessian (P B)^T (H - lambda HV) (P B), P = I - w dV^T / (dV . w),
   applied without forming the dense P B: y = B^T P^T H' P B v. */
static PetscErrorCode ErmRelaxConstrainedHessianMult(Mat K, Vec v, Vec y)
{
  ErmRelax  r;
  PetscReal alpha, c;

  PetscFunctionBeginUser;
  PetscCall(MatShellGetContext(K, &r));
  PetscCall(VecDot(r->gradV, r->w, &alpha));
  PetscCall(MatMult(r->B, v, r->t3a));
  PetscCall(VecDot(r->gradV, r->t3a, &c));
  PetscCall(VecAXPY(r->t3a, -c / alpha, r->w));
  PetscCall(MatMult(r->H, r->t3a, r->t3b));
  PetscCall(VecDot(r->w, r->t3b, &c));
  PetscCall(VecAXPY(r->t3b, -c / alpha, r->gradV));
  PetscCall(MatMultTranspose(r->B, r->t3b, y));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Hessian of f(u). Without the constraint B^T H B. With it, the exact operator is a shell (above)
   and B^T (H - lambda HV) B, which differs from it by rank two, is the matrix factored as the
   preconditioner, so the Newton Krylov solve converges in a few iterations. */
static PetscErrorCode ErmRelaxFormHessian(Tao tao, Vec u, Mat K, Mat Kpre, void *ctx)
{
  ErmRelax r = (ErmRelax)ctx;
  PetscReal f;

  PetscFunctionBeginUser;
  /* lambda, gradV and the mesh coordinates at X(u) */
  PetscCall(ErmRelaxFormFunctionGradient(tao, u, &f, NULL, r));
  PetscCall(ErmEnergyComputeHessian(r->energy, r->X, r->H));
  if (r->vconstrained) {
    const PetscReal *x;
    PetscCall(MatZeroEntries(r->HV));
    PetscCall(ErmMeshGetLocalCoordinates(r->mesh, &x));
    PetscCall(ErmMeshAddVolume(r->mesh, x, 1, NULL, NULL, r->HV));
    PetscCall(ErmMeshRestoreLocalCoordinates(r->mesh, &x));
    PetscCall(MatAssemblyBegin(r->HV, MAT_FINAL_ASSEMBLY));
    PetscCall(MatAssemblyEnd(r->HV, MAT_FINAL_ASSEMBLY));
    PetscCall(MatAXPY(r->H, -r->lambda, r->HV, SUBSET_NONZERO_PATTERN));
  }
  {
    /* MatPtAP's reuse needs the pattern of its symbolic product: when new self-avoidance contacts
       have added nonzeros to H, form the product anew inside the same Mat object */
    PetscObjectState nz;
    PetscCall(MatGetNonzeroState(r->H, &nz));
    if (nz == r->Hr_nzstate) PetscCall(MatPtAP(r->H, r->B, MAT_REUSE_MATRIX, PETSC_DEFAULT, &Kpre));
    else {
      Mat T;
      PetscCall(PetscInfo(Kpre, "the Hessian's nonzero pattern changed: new symbolic product\n"));
      PetscCall(MatPtAP(r->H, r->B, MAT_INITIAL_MATRIX, PETSC_DEFAULT, &T));
      PetscCall(MatSetOption(T, MAT_SYMMETRIC, PETSC_TRUE));
      PetscCall(MatHeaderReplace(Kpre, &T));
      r->Hr_nzstate = nz;
      {
        /* and the factorisation's symbolic phase (the preconditioner would reuse the old one) */
        KSP ksp;
        PetscCall(TaoGetKSP(tao, &ksp));
        if (ksp) {
          PC pc;
          PetscCall(KSPGetPC(ksp, &pc));
          PetscCall(PCReset(pc));
          PetscCall(KSPSetOperators(ksp, K, Kpre));
        }
      }
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Which energy term fell the most since the start: the cause of an unbounded descent. */
static PetscErrorCode ErmRelaxBlame(ErmRelax r, const PetscReal Eterm0[], char msg[], size_t len)
{
  PetscInt           n, worst = -1;
  const char *const *names;
  PetscReal          drop = 0;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyGetTermNames(r->energy, &n, &names));
  for (PetscInt i = 0; i < n; i++) {
    PetscReal E;
    PetscCall(ErmEnergyGetTermEnergy(r->energy, names[i], NULL, &E));
    if (E - Eterm0[i] < drop) {
      drop  = E - Eterm0[i];
      worst = i;
    }
  }
  if (worst < 0) PetscCall(PetscSNPrintf(msg, len, "the energy keeps falling"));
  else {
    const char *what;
    PetscCall(ErmEnergyGetTermRunaway(r->energy, names[worst], &what));
    if (what) PetscCall(PetscSNPrintf(msg, len, "%s (%s energy fell by %g)", what, names[worst], (double)-drop));
    else PetscCall(PetscSNPrintf(msg, len, "the %s energy fell by %g without bound", names[worst], (double)-drop));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

typedef struct {
  ErmRelax  r;
  PetscReal *Eterm0; /* per term (ErmEnergyGetTermNames order), at the start */
} ErmRelaxMonitorCtx;

/* After each iteration: stop on Ctrl-C / SIGTERM, and on a descent past any physical scale. */
static PetscErrorCode ErmRelaxMonitor(Tao tao, void *ctx)
{
  ErmRelaxMonitorCtx *mc = (ErmRelaxMonitorCtx *)ctx;
  ErmRelax            r  = mc->r;
  PetscReal           f;
  PetscMPIInt         sig = (PetscMPIInt)ErmRelaxInterrupted, gsig;

  PetscFunctionBeginUser;
  PetscCall(MPIU_Allreduce(&sig, &gsig, 1, MPI_INT, MPI_MAX, r->mesh->comm));
  if (gsig) {
    PetscCall(TaoSetConvergedReason(tao, TAO_DIVERGED_USER));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(TaoGetSolutionStatus(tao, NULL, &f, NULL, NULL, NULL, NULL));
  if (f < r->E0 - r->unbounded_factor * r->scale) {
    PetscCall(ErmRelaxBlame(r, mc->Eterm0, r->unbounded, sizeof(r->unbounded)));
    PetscCall(TaoSetConvergedReason(tao, TAO_DIVERGED_USER));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Largest vertex displacement |X - X0| of the cycle. */
static PetscErrorCode ErmRelaxDisplacement(ErmRelax r, PetscReal *dmax)
{
  const PetscScalar *x, *x0;
  PetscInt           n;
  PetscReal          d = 0;

  PetscFunctionBeginUser;
  PetscCall(VecGetLocalSize(r->X, &n));
  PetscCall(VecGetArrayRead(r->X, &x));
  PetscCall(VecGetArrayRead(r->X0, &x0));
  for (PetscInt i = 0; i < n; i += 3) d = PetscMax(d, PetscSqr(x[i] - x0[i]) + PetscSqr(x[i + 1] - x0[i + 1]) + PetscSqr(x[i + 2] - x0[i + 2]));
  PetscCall(VecRestoreArrayRead(r->X, &x));
  PetscCall(VecRestoreArrayRead(r->X0, &x0));
  d = PetscSqrtReal(d);
  PetscCall(MPIU_Allreduce(&d, dmax, 1, MPIU_REAL, MPIU_MAX, r->mesh->comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The length that displacements are measured against: the cell diagonal, or the mesh's extent. */
static PetscErrorCode ErmRelaxCellSize(ErmRelax r, PetscReal *size)
{
  PetscReal lo[3], hi[3];

  PetscFunctionBeginUser;
  PetscCall(VecStrideMinAll(r->X0, NULL, lo));
  PetscCall(VecStrideMaxAll(r->X0, NULL, hi));
  *size = 0;
  for (int d = 0; d < 3; d++) *size += PetscSqr(r->mesh->periodic[d] ? r->mesh->L[d] : hi[d] - lo[d]);
  *size = PetscSqrtReal(*size);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscBool ErmTaoTypeUsesHessian(const char *type)
{
  const char *newton[] = {TAONLS, TAONTR, TAONTL, TAOBNLS, TAOBNTR, TAOBNTL, TAOTRON, TAOGPCG, TAOBQPIP};
  for (size_t i = 0; i < sizeof(newton) / sizeof(newton[0]); i++)
    if (!strcmp(type, newton[i])) return PETSC_TRUE;
  return PETSC_FALSE;
}

/* Newton types: factor the reduced Hessian (MUMPS LDL^T, also indefinite) instead of the
   default incomplete factorisation, which stalls the trust-region CG on membrane Hessians
   (cylinder, level 2: 4000 iterations and 51 s with the default, 5 and 0.13 s with this).
   Called after TaoSetFromOptions; a -tao_<type>_pc_type given by the user wins. */
static PetscErrorCode ErmRelaxSetNewtonDefaults(Tao tao)
{
  KSP         ksp;
  PC          pc;
  TaoType     type;
  const char *prefix;
  char        opt[256];
  PetscBool   set;

  PetscFunctionBeginUser;
  PetscCall(TaoGetType(tao, &type));
  if (!ErmTaoTypeUsesHessian(type)) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(TaoGetKSP(tao, &ksp));
  if (!ksp) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(KSPGetOptionsPrefix(ksp, &prefix));
  PetscCall(PetscSNPrintf(opt, sizeof(opt), "-%spc_type", prefix ? prefix : ""));
  PetscCall(PetscOptionsHasName(NULL, NULL, opt, &set));
  if (set) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(KSPGetPC(ksp, &pc));
  PetscCall(PCSetType(pc, PCCHOLESKY));
  PetscCall(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscBool ErmTaoTypeIsLMVM(const char *type) { return !strcmp(type, TAOLMVM) || !strcmp(type, TAOBLMVM) ? PETSC_TRUE : PETSC_FALSE; }

/* lmvm/blmvm: H0 = the diagonal of Hr at X0 (r->Hr formed), its non-positive entries replaced by
   the largest: the Newton scale of each coordinate, and a short step where the curvature is
   negative. PETSc's own H0 starts from the identity, so the first step is -g, which moved the
   sponge's vertices by 2.7 cell sizes, and its diagonal Broyden scaling stalls at |g| ~ 5e-5 on
   the helicoid; |diagonal| instead of the largest overshoots on the cube sphere's negative
   diagonal (docs/relax.md, "TAO types"). */
static PetscErrorCode ErmRelaxSetLMVMH0(ErmRelax r, Vec u)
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

static const char *ErmTaoReasonName(TaoConvergedReason reason) { return TaoConvergedReasons[reason]; }

/* Replace the mesh (remeshed or refined) and move the energy, with its terms' settings, onto it. */
static PetscErrorCode ErmRelaxReplaceMesh(ErmRelax r, ErmMesh newmesh, ErmMesh *mesh)
{
  PetscFunctionBeginUser;
  PetscCall(ErmRelaxResetMesh(r));
  PetscCall(ErmEnergySetMesh(r->energy, newmesh)); /* while the old mesh exists */
  PetscCall(ErmMeshDestroy(mesh));
  *mesh = r->mesh = newmesh;
  PetscCall(ErmEnergySetUp(r->energy));
  PetscCall(ErmRelaxSetUpMesh(r));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* One cycle: gauge at X0, TAO from u = 0, X0 <- X(u*). */
static PetscErrorCode ErmRelaxCycle(ErmRelax r, ErmRelaxMonitorCtx *mc, TaoConvergedReason *reason, PetscReal *disp)
{
  MPI_Comm  comm = r->mesh->comm;
  Vec       u;
  PetscInt  its, nf;
  PetscReal gnorm, E;
  TaoType   type;
  PetscBool ok = PETSC_TRUE, newton, lmvm_h0;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
  PetscCall(ErmGaugeDestroy(&r->gauge));
  PetscCall(ErmGaugeCreateEdgeFollowing(r->mesh, r->edge_rings, &r->gauge));
  PetscCall(ErmGaugeGetMatrix(r->gauge, &r->B));
  PetscCall(ErmGaugeCreateReducedVector(r->gauge, &u));
  PetscCall(VecZeroEntries(u));
  if (r->vconstrained) {
    /* the correction direction: the volume gradient at X0 within the allowed directions */
    Vec c;
    PetscReal V;
    PetscCall(ErmRelaxVolume(r, r->X0, &V, r->gradV));
    PetscCall(MatCreateVecs(r->B, &c, NULL));
    PetscCall(MatMultTranspose(r->B, r->gradV, c));
    PetscCall(MatMult(r->B, c, r->w));
    PetscCall(VecDestroy(&c));
  }

  PetscCall(TaoDestroy(&r->tao));
  PetscCall(TaoCreate(comm, &r->tao));
  PetscCall(TaoSetType(r->tao, r->info.tao_type));
  PetscCall(TaoSetSolution(r->tao, u));
  PetscCall(PetscObjectDereference((PetscObject)u)); /* TAO holds u now; it stays valid, borrowed */
  PetscCall(TaoSetObjectiveAndGradient(r->tao, NULL, ErmRelaxFormFunctionGradient, r));
  PetscCall(TaoSetMaximumIterations(r->tao, r->cycle_its));
  PetscCall(TaoSetMonitor(r->tao, ErmRelaxMonitor, mc, NULL));
  PetscCall(TaoSetFromOptions(r->tao));
  PetscCall(ErmRelaxSetNewtonDefaults(r->tao));
  if (r->ls_fallback) {
    TaoLineSearch ls;
    PetscCall(TaoGetLineSearch(r->tao, &ls));
    if (ls) PetscCall(TaoLineSearchSetType(ls, TAOLINESEARCHARMIJO));
  }
  PetscCall(TaoGetType(r->tao, &type));
  PetscCall(PetscStrncpy(r->info.tao_type, type, sizeof(r->info.tao_type)));
  newton  = ErmTaoTypeUsesHessian(type);
  lmvm_h0 = ErmTaoTypeIsLMVM(type) && r->lmvm_h0 == ERM_LMVM_H0_DIAGONAL ? PETSC_TRUE : PETSC_FALSE;
  if (newton || lmvm_h0) {
    PetscCall(MatDestroy(&r->Hr));
    PetscCall(MatDestroy(&r->Kshell));
    PetscCall(ErmEnergyComputeHessian(r->energy, r->X0, r->H));
    PetscCall(MatPtAP(r->H, r->B, MAT_INITIAL_MATRIX, PETSC_DEFAULT, &r->Hr));
    PetscCall(MatGetNonzeroState(r->H, &r->Hr_nzstate));
    PetscCall(MatSetOption(r->Hr, MAT_SYMMETRIC, PETSC_TRUE));
  }
  if (newton) {
    PetscInt m, M;
    if (r->vconstrained) {
      PetscCall(VecGetLocalSize(u, &m));
      PetscCall(VecGetSize(u, &M));
      PetscCall(MatCreateShell(comm, m, m, M, M, r, &r->Kshell));
      PetscCall(MatShellSetOperation(r->Kshell, MATOP_MULT, (void (*)(void))ErmRelaxConstrainedHessianMult));
      PetscCall(MatSetOption(r->Kshell, MAT_SYMMETRIC, PETSC_TRUE));
      PetscCall(TaoSetHessian(r->tao, r->Kshell, r->Hr, ErmRelaxFormHessian, r));
    } else PetscCall(TaoSetHessian(r->tao, r->Hr, r->Hr, ErmRelaxFormHessian, r));
  }
  if (lmvm_h0) PetscCall(ErmRelaxSetLMVMH0(r, u));
  if (r->info.cycles == 0) PetscCall(ErmGaugeViewFromOptions(r->gauge, "-gauge_view"));
  {
    /* More-Thuente raises "dx * (stp-stx) >= 0.0" (PETSC_ERR_ARG_OUTOFRANGE) when the energy falls
       without bound along a search direction (mu < 0, gamma < 0): redo the cycle with Armijo, which
       backs off and lets the unbounded-below test see the descent. */
    PetscErrorCode ierr;
    PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
    ierr = TaoSolve(r->tao);
    PetscCall(PetscPopErrorHandler());
    if (ierr) {
      TaoLineSearch ls;
      PetscCheck(ierr == PETSC_ERR_ARG_OUTOFRANGE && !r->ls_fallback, comm, ierr, "TAO (%s) failed in relaxation cycle %" PetscInt_FMT, type, r->info.cycles + 1);
      PetscCall(PetscPrintf(comm, "ermorph: the More-Thuente line search failed in cycle %" PetscInt_FMT " (the energy may be unbounded below); redoing it with -tao_ls_type armijo\n", r->info.cycles + 1));
      r->ls_fallback = PETSC_TRUE;
      PetscCall(TaoGetLineSearch(r->tao, &ls));
      PetscCall(TaoLineSearchSetType(ls, TAOLINESEARCHARMIJO));
      PetscCall(TaoGetSolution(r->tao, &u));
      PetscCall(VecZeroEntries(u));
      PetscCall(TaoSolve(r->tao));
    }
  }
  PetscCall(TaoGetSolutionStatus(r->tao, &its, &E, &gnorm, NULL, NULL, reason));
  PetscCall(TaoGetSolution(r->tao, &u));
  PetscCall(MatMultAdd(r->B, u, r->X0, r->X));
  if (r->vconstrained) PetscCall(ErmRelaxProject(r, r->X, &ok));
  PetscCheck(ok, comm, PETSC_ERR_NOT_CONVERGED, "The volume constraint cannot be met at the end of cycle %" PetscInt_FMT, r->info.cycles + 1);
  PetscCall(ErmRelaxDisplacement(r, disp));
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, r->X, &E, r->G));
  PetscCall(VecCopy(r->X, r->X0));
  PetscCall(TaoGetCurrentFunctionEvaluations(r->tao, &nf));
  r->info.cycles++;
  r->info.iterations += its;
  r->info.nfunc += nf;
  r->info.ngrad += nf; /* TAO counts objective-and-gradient calls together */
  if (ErmTaoTypeUsesHessian(type)) {
    PetscInt nh;
    PetscCall(TaoGetLinearSolveIterations(r->tao, &nh));
    r->info.nhess += nh;
  }
  r->info.energy       = E;
  r->info.gnorm        = gnorm;
  r->info.displacement = *disp;
  r->info.pressure     = r->vconstrained ? r->lambda : 0;
  PetscCall(PetscStrncpy(r->info.reason, ErmTaoReasonName(*reason), sizeof(r->info.reason)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Where a resumed run stands in its refinement chain: levels done and the energy they started from. */
static PetscErrorCode ErmRelaxResumePosition(ErmRelax r, PetscInt *level, PetscReal *E_level)
{
  PetscFunctionBeginUser;
  *level   = r->resume.level;
  *E_level = r->resume.energy_level;
  if (!r->quiet) PetscCall(PetscPrintf(r->mesh->comm, "relax: resuming at level %" PetscInt_FMT " of %" PetscInt_FMT " after %" PetscInt_FMT " cycles\n", *level, r->refine_levels, r->resume.cycles));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxSolve(ErmRelax r, ErmMesh *mesh, ErmEnergy *energy)
{
  MPI_Comm           comm;
  ErmRelaxMonitorCtx mc;
  PetscLogDouble     t0, tc, t1;
  PetscReal          size = 0, E_level = 0;
  PetscInt           nterms, level = 0;
  const char *const *names;
  void (*old_int)(int), (*old_term)(int);

  PetscFunctionBeginUser;
  r->mesh   = *mesh;
  r->energy = *energy;
  comm      = r->mesh->comm;
  PetscCall(ErmMeshCheckDistributed(r->mesh, "ErmRelaxSolve"));
  PetscCall(PetscLogStagePush(r->stage));
  PetscCall(PetscTime(&t0));
  ErmRelaxInterrupted = 0;
  old_int             = signal(SIGINT, ErmRelaxOnSignal);
  old_term            = signal(SIGTERM, ErmRelaxOnSignal);
  mc.r                = r;
  PetscCall(ErmRelaxSetUpMesh(r));
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, r->X0, &r->E0, r->G));
  {
    char bad[256];
    PetscCall(ErmEnergyGetBadGeometry(r->energy, bad, sizeof(bad)));
    PetscCheck(!bad[0], comm, PETSC_ERR_ARG_CORRUPT, "Cannot relax: the energy of the initial mesh is not finite (%s)", bad);
  }
  PetscCall(ErmEnergyGetTermNames(r->energy, &nterms, &names));
  PetscCall(PetscMalloc1(nterms, &mc.Eterm0));
  r->scale = 0;
  for (PetscInt i = 0; i < nterms; i++) {
    PetscCall(ErmEnergyGetTermEnergy(r->energy, names[i], NULL, &mc.Eterm0[i]));
    r->scale += PetscAbsReal(mc.Eterm0[i]);
  }
  if (r->scale == 0) r->scale = 1;
  PetscCall(ErmRelaxCellSize(r, &size));
  r->info.iterations = r->info.nfunc = r->info.ngrad = r->info.nhess = r->info.stalled = 0;

  if (r->has_resume) PetscCall(ErmRelaxResumePosition(r, &level, &E_level));
  for (r->info.cycles = r->has_resume ? r->resume.cycles : 0; r->info.cycles < r->max_cycles;) {
    TaoConvergedReason reason;
    PetscReal          disp;
    PetscBool          settled;
    ErmMesh            newmesh = NULL;

    PetscCall(PetscTime(&tc));
    PetscCall(ErmRelaxCycle(r, &mc, &reason, &disp));
    PetscCall(PetscTime(&t1));
    if (!r->quiet) PetscCall(PetscPrintf(comm, "relax cycle %2" PetscInt_FMT " level %" PetscInt_FMT ": %" PetscInt_FMT " vertices, E %.12g, |g| %.3e, displacement %.3e, %s%s, %.3g s\n", r->info.cycles, level, r->mesh->nv_global, (double)r->info.energy, (double)r->info.gnorm, (double)disp, r->info.reason, r->vconstrained ? "" : "", (double)(t1 - tc)));
    if (ErmRelaxInterrupted) {
      PetscCall(PetscStrncpy(r->info.reason, "interrupted", sizeof(r->info.reason)));
      break;
    }
    if (r->unbounded[0]) {
      PetscCall(PetscStrncpy(r->info.reason, "unbounded below", sizeof(r->info.reason)));
      PetscCall(PetscPrintf(comm, "ermorph: the energy is unbounded below: %s\n", r->unbounded));
      break;
    }
    /* settled at this resolution: TAO converged with a small displacement, or no progress at all */
    settled = (reason > 0 && disp < r->refine_tol * size) || disp < 1e-8 * size ? PETSC_TRUE : PETSC_FALSE;
    if (settled && reason <= 0) { /* no progress, but not converged: say so rather than pass it off as settled */
      r->info.stalled++;
      PetscCall(PetscPrintf(comm, "ermorph: relaxation stalled at level %" PetscInt_FMT " (%s, |g| %.3e, the last cycle moved %.3g of the cell): this level's shape is not converged\n", level, r->info.reason, (double)r->info.gnorm, (double)(disp / size)));
    }
    if (settled) {
      if (level >= r->refine_levels) break;
      if (level > 0 && PetscAbsReal(r->info.energy - E_level) <= r->energy_tol * PetscAbsReal(r->info.energy)) {
        PetscCall(PetscStrncpy(r->info.reason, "energy converged under refinement", sizeof(r->info.reason)));
        break;
      }
      E_level = r->info.energy;
      PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
      PetscCall(ErmMeshRefine(r->mesh, r->refine_rule, &newmesh));
      level++;
    } else if (r->remesh && r->info.cycles < r->max_cycles && !(reason == TAO_DIVERGED_MAXITS && disp < r->refine_tol * size)) {
      /* never end on an unrelaxed, remeshed mesh. A cycle that ran out of iterations with a small
         move continues on the same mesh: a remesh moves the vertices by about what such a cycle
         gains (lmvm on the helicoid crept by 8e-5 a cycle for ever) */
      ErmRemeshStats stats;
      PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
      PetscCall(ErmMeshRemesh(r->mesh, &r->remesh_params, &newmesh, &stats));
    }
    if (newmesh) PetscCall(ErmRelaxReplaceMesh(r, newmesh, mesh));
  }
  r->info.level = level;
  r->E_level    = E_level;
  PetscCall(PetscFree(mc.Eterm0));
  PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
  (void)signal(SIGINT, old_int);
  (void)signal(SIGTERM, old_term);
  PetscCall(PetscTime(&t1));
  r->info.seconds = t1 - t0;
  PetscCall(PetscLogStagePop());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxGetUnboundedCause(ErmRelax r, const char **cause)
{
  PetscFunctionBeginUser;
  *cause = r->unbounded;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxWasInterrupted(ErmRelax r, PetscBool *flg)
{
  PetscFunctionBeginUser;
  (void)r;
  *flg = ErmRelaxInterrupted ? PETSC_TRUE : PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxGetInterruptSignal(ErmRelax r, int *sig)
{
  PetscFunctionBeginUser;
  (void)r;
  *sig = (int)ErmRelaxInterrupted;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxGetState(ErmRelax r, ErmRelaxState *st)
{
  PetscFunctionBeginUser;
  st->level             = r->info.level;
  st->refine_levels     = r->refine_levels;
  st->cycles            = r->info.cycles;
  st->energy_level      = r->E_level;
  st->has_target_volume = r->vconstrained;
  st->target_volume     = r->vconstrained ? r->V0 : 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* After ErmRelaxSetFromOptions. -volume_keep holds the target the run started with, not the
   volume measured again at the restart point. */
PetscErrorCode ErmRelaxSetResumeState(ErmRelax r, const ErmRelaxState *st)
{
  PetscBool keep = PETSC_FALSE;

  PetscFunctionBeginUser;
  PetscCheck(st->level >= 0 && st->cycles >= 0, r->mesh->comm, PETSC_ERR_FILE_UNEXPECTED, "The checkpoint's run state is corrupt: level %" PetscInt_FMT ", cycles %" PetscInt_FMT, st->level, st->cycles);
  r->has_resume = PETSC_TRUE;
  r->resume     = *st;
  PetscCall(PetscOptionsGetBool(NULL, NULL, "-volume_keep", &keep, NULL));
  if (keep && r->vconstrained && st->has_target_volume) r->V0 = st->target_volume;
  PetscFunctionReturn(PETSC_SUCCESS);
}
