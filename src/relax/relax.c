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

struct _p_ErmRelax {
  ErmMesh   mesh;
  ErmEnergy energy;
  ErmGauge  gauge;
  Mat       B, H, Hr;
  Vec       X0, X, G;
  Tao       tao;

  /* options */
  PetscInt  cycle_its, max_cycles;
  PetscReal refine_tol, unbounded_factor;
  PetscBool quiet;

  /* state */
  PetscReal    E0, scale; /* energy at the start and its scale, for the unbounded test */
  char         unbounded[256];
  ErmRelaxInfo info;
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
  r->max_cycles       = 20;
  r->refine_tol       = 0.05;
  r->unbounded_factor = 1e3;
  PetscCall(PetscStrncpy(r->info.tao_type, TAONLS, sizeof(r->info.tao_type))); /* fastest on the cylinder: docs/benchmarks.md */
  PetscCall(PetscStrncpy(r->info.reason, "not run", sizeof(r->info.reason)));
  PetscCall(PetscLogStageRegister("ErmRelax", &r->stage));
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
  PetscOptionsEnd();
  PetscCheck(r->cycle_its >= 1 && r->max_cycles >= 1, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_cycle_its and -relax_cycles must be >= 1");
  PetscCheck(r->refine_tol > 0 && r->unbounded_factor > 1, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_refine_tol must be > 0 and -relax_unbounded_factor > 1");
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxDestroy(ErmRelax *relax)
{
  ErmRelax r;

  PetscFunctionBeginUser;
  if (!relax || !*relax) PetscFunctionReturn(PETSC_SUCCESS);
  r = *relax;
  PetscCall(ErmGaugeDestroy(&r->gauge));
  PetscCall(MatDestroy(&r->H));
  PetscCall(MatDestroy(&r->Hr));
  PetscCall(VecDestroy(&r->X0));
  PetscCall(VecDestroy(&r->X));
  PetscCall(VecDestroy(&r->G));
  PetscCall(TaoDestroy(&r->tao));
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

static PetscErrorCode ErmRelaxFormFunctionGradient(Tao tao, Vec u, PetscReal *f, Vec gu, void *ctx)
{
  ErmRelax r = (ErmRelax)ctx;

  PetscFunctionBeginUser;
  (void)tao;
  PetscCall(MatMultAdd(r->B, u, r->X0, r->X));
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, r->X, f, r->G));
  if (*f >= PETSC_INFINITY) PetscCall(VecZeroEntries(gu)); /* a rejected trial point */
  else PetscCall(MatMultTranspose(r->B, r->G, gu));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmRelaxFormHessian(Tao tao, Vec u, Mat Hr, Mat Hpre, void *ctx)
{
  ErmRelax r = (ErmRelax)ctx;

  PetscFunctionBeginUser;
  (void)tao;
  (void)Hpre;
  PetscCall(MatMultAdd(r->B, u, r->X0, r->X));
  PetscCall(ErmEnergyComputeHessian(r->energy, r->X, r->H));
  PetscCall(MatPtAP(r->H, r->B, MAT_REUSE_MATRIX, PETSC_DEFAULT, &Hr));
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
  else if (!strcmp(names[worst], "line")) PetscCall(PetscSNPrintf(msg, len, "negative line tension: the free edges grow without bound (line energy fell by %g)", (double)-drop));
  else if (!strcmp(names[worst], "tubule")) PetscCall(PetscSNPrintf(msg, len, "negative tubule tension: the tubules grow without bound (tubule energy fell by %g)", (double)-drop));
  else if (!strcmp(names[worst], "tension")) PetscCall(PetscSNPrintf(msg, len, "negative surface tension: the area grows without bound, wrinkling at the mesh scale (tension energy fell by %g)", (double)-drop));
  else if (!strcmp(names[worst], "gauss")) PetscCall(PetscSNPrintf(msg, len, "kappa_G > 0 with free edges: the edges' geodesic curvature grows without bound (gauss energy fell by %g)", (double)-drop));
  else PetscCall(PetscSNPrintf(msg, len, "the %s energy fell by %g without bound", names[worst], (double)-drop));
  PetscFunctionReturn(PETSC_SUCCESS);
}

typedef struct {
  ErmRelax  r;
  PetscReal Eterm0[16];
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

static const char *ErmTaoReasonName(TaoConvergedReason reason) { return TaoConvergedReasons[reason]; }

PetscErrorCode ErmRelaxSolve(ErmRelax r)
{
  MPI_Comm           comm = r->mesh->comm;
  ErmRelaxMonitorCtx mc;
  PetscLogDouble     t0, tc, t1;
  PetscReal          size = 0, E;
  PetscInt           nterms;
  const char *const *names;
  void (*old_int)(int), (*old_term)(int);

  PetscFunctionBeginUser;
  PetscCall(PetscLogStagePush(r->stage));
  PetscCall(PetscTime(&t0));
  ErmRelaxInterrupted = 0;
  old_int             = signal(SIGINT, ErmRelaxOnSignal);
  old_term            = signal(SIGTERM, ErmRelaxOnSignal);
  mc.r                = r;
  {
    Vec X;
    PetscCall(ErmMeshGetCoordinates(r->mesh, &X));
    PetscCall(VecDuplicate(X, &r->X0));
    PetscCall(VecDuplicate(X, &r->X));
    PetscCall(VecDuplicate(X, &r->G));
    PetscCall(VecCopy(X, r->X0));
  }
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, r->X0, &r->E0, r->G));
  {
    char bad[256];
    PetscCall(ErmEnergyGetBadGeometry(r->energy, bad, sizeof(bad)));
    PetscCheck(!bad[0], comm, PETSC_ERR_ARG_CORRUPT, "Cannot relax: the energy of the initial mesh is not finite (%s)", bad);
  }
  PetscCall(ErmEnergyGetTermNames(r->energy, &nterms, &names));
  r->scale = 0;
  for (PetscInt i = 0; i < nterms && i < 16; i++) {
    PetscCall(ErmEnergyGetTermEnergy(r->energy, names[i], NULL, &mc.Eterm0[i]));
    r->scale += PetscAbsReal(mc.Eterm0[i]);
  }
  if (r->scale == 0) r->scale = 1;
  PetscCall(ErmRelaxCellSize(r, &size));
  PetscCall(ErmEnergyCreateHessianMatrix(r->energy, &r->H));
  r->info.iterations = r->info.nfunc = r->info.ngrad = r->info.nhess = 0;

  for (r->info.cycles = 0; r->info.cycles < r->max_cycles;) {
    Vec                u;
    TaoConvergedReason reason;
    PetscInt           its, nf, ng, nh;
    PetscReal          gnorm, disp;
    TaoType            type;

    PetscCall(PetscTime(&tc));
    PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
    PetscCall(ErmGaugeDestroy(&r->gauge));
    PetscCall(ErmGaugeCreate(r->mesh, &r->gauge));
    PetscCall(ErmGaugeGetMatrix(r->gauge, &r->B));
    PetscCall(ErmGaugeCreateReducedVector(r->gauge, &u));
    PetscCall(VecZeroEntries(u));

    PetscCall(TaoDestroy(&r->tao));
    PetscCall(TaoCreate(comm, &r->tao));
    PetscCall(TaoSetType(r->tao, r->info.tao_type));
    PetscCall(TaoSetSolution(r->tao, u));
    PetscCall(TaoSetObjectiveAndGradient(r->tao, NULL, ErmRelaxFormFunctionGradient, r));
    PetscCall(TaoSetMaximumIterations(r->tao, r->cycle_its));
    PetscCall(TaoSetMonitor(r->tao, ErmRelaxMonitor, &mc, NULL));
    PetscCall(TaoSetFromOptions(r->tao));
    PetscCall(ErmRelaxSetNewtonDefaults(r->tao));
    PetscCall(TaoGetType(r->tao, &type));
    PetscCall(PetscStrncpy(r->info.tao_type, type, sizeof(r->info.tao_type)));
    if (ErmTaoTypeUsesHessian(type)) {
      PetscCall(MatDestroy(&r->Hr));
      PetscCall(ErmEnergyComputeHessian(r->energy, r->X0, r->H));
      PetscCall(MatPtAP(r->H, r->B, MAT_INITIAL_MATRIX, PETSC_DEFAULT, &r->Hr));
      PetscCall(MatSetOption(r->Hr, MAT_SYMMETRIC, PETSC_TRUE));
      PetscCall(TaoSetHessian(r->tao, r->Hr, r->Hr, ErmRelaxFormHessian, r));
    }
    if (r->info.cycles == 0) PetscCall(ErmGaugeViewFromOptions(r->gauge, "-gauge_view"));
    PetscCall(TaoSolve(r->tao));
    PetscCall(TaoGetSolutionStatus(r->tao, &its, &E, &gnorm, NULL, NULL, &reason));
    PetscCall(TaoGetSolution(r->tao, &u));
    PetscCall(MatMultAdd(r->B, u, r->X0, r->X));
    PetscCall(ErmRelaxDisplacement(r, &disp));
    PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, r->X, &E, r->G));
    PetscCall(VecCopy(r->X, r->X0));
    PetscCall(VecDestroy(&u));
    PetscCall(TaoGetCurrentFunctionEvaluations(r->tao, &nf));
    ng = nf; /* TAO counts objective-and-gradient calls together */
    nh = 0;
    if (ErmTaoTypeUsesHessian(type)) PetscCall(TaoGetLinearSolveIterations(r->tao, &nh));
    r->info.cycles++;
    r->info.iterations += its;
    r->info.nfunc += nf;
    r->info.ngrad += ng;
    r->info.nhess += nh;
    r->info.energy       = E;
    r->info.gnorm        = gnorm;
    r->info.displacement = disp;
    PetscCall(PetscStrncpy(r->info.reason, ErmTaoReasonName(reason), sizeof(r->info.reason)));
    PetscCall(PetscTime(&t1));
    if (!r->quiet) PetscCall(PetscPrintf(comm, "relax cycle %2" PetscInt_FMT ": %" PetscInt_FMT " vertices, E %.12g, |g| %.3e, displacement %.3e, %" PetscInt_FMT " its, %s, %.3g s\n", r->info.cycles, r->mesh->nv_global, (double)E, (double)gnorm, (double)disp, its, r->info.reason, (double)(t1 - tc)));
    if (ErmRelaxInterrupted) {
      PetscCall(PetscStrncpy(r->info.reason, "interrupted", sizeof(r->info.reason)));
      break;
    }
    if (r->unbounded[0]) {
      PetscCall(PetscStrncpy(r->info.reason, "unbounded below", sizeof(r->info.reason)));
      PetscCall(PetscPrintf(comm, "ermorph: the energy is unbounded below: %s\n", r->unbounded));
      break;
    }
    /* settled at this resolution: TAO converged with small displacement, or no progress at all */
    if ((reason > 0 && disp < r->refine_tol * size) || disp < 1e-8 * size) break;
  }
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
