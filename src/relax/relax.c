/* ErmRelax: TAO on gauge-reduced coordinates, in cycles.

   Each cycle builds the gauge B at X0 and minimises f(u) = E(X0 + B u) with gradient B^T g and
   Hessian B^T H B (MatPtAP), so -tao_test_gradient / -tao_test_hessian see exact derivatives.
   A cycle ends when TAO converges or after -relax_cycle_its iterations; then X0 <- X. When the
   largest vertex displacement of a cycle is below -relax_refine_tol times the cell size, the
   shape has settled at this resolution. Bad geometry (a degenerate face) makes the energy
   PETSC_INFINITY, which a backtracking line search rejects; an energy that keeps falling past
   any physical scale is reported as unbounded below, with the term that drives it. */
#include <ermorph/private/energyimpl.h>
#include <ermorph/private/relaximpl.h>
#include "volume_constraint.h"
#include <petsctao.h>
#include <signal.h>

static volatile sig_atomic_t ErmRelaxInterrupted = 0;
static void                  ErmRelaxOnSignal(int sig) { ErmRelaxInterrupted = sig; }

/* Initial Hessian of lmvm/blmvm: PETSc's own (a diagonal Broyden update from the identity), or the
   diagonal of the reduced Hessian at the cycle start (docs/relax.md, "TAO types") */
typedef enum { ERM_LMVM_H0_PETSC, ERM_LMVM_H0_DIAGONAL } ErmLMVMH0;
static const char *const ErmLMVMH0Types[] = {"petsc", "diagonal", "ErmLMVMH0", "ERM_LMVM_H0_", NULL};

struct _p_ErmRelax {
  PETSCHEADER(ErmObjectOps);
  ErmMesh   mesh;   /* the energy's current mesh (the energy holds the reference) */
  ErmEnergy energy; /* referenced */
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

  /* fixed-volume constraints: X(u) = X0 + B u + W s(u) with V_i(X(u)) = target_i exactly */
  PetscBool ls_fallback; /* the More-Thuente line search failed once: Armijo from then on */
  PetscBool vconstrained;
  PetscBool voption;       /* the constraint is -volume/-volume_fraction/-volume_keep (V0), not the mesh's */
  PetscReal V0;            /* target of the option */
  ErmVolumeConstraint vc;  /* the constraints, their directions and multipliers (the pressures) */
  Mat       Kshell;        /* exact constrained reduced Hessian (PB)^T (H - sum lambda_i HV_i) (PB) */

  /* state */
  PetscReal    E0, scale; /* energy at the start and its scale, for the unbounded test */
  char         unbounded[256];
  PetscReal    rise_tol;  /* a remesh or cycle may raise E by at most this x the energy scale */
  PetscReal    quality_angle; /* degrees: a smaller corner angle makes the mesh be regularised */
  PetscReal    sliver_angle;  /* degrees: a cycle that makes a corner this small stops */
  PetscReal    remesh_growth; /* a remesh may raise the vertex count to at most this x the level's */
  PetscInt     nv_level;      /* vertices when the current refinement level began */
  ErmRemeshParams regularise;  /* flips and smoothing only: the vertex count stays */
  Vec          Xw;             /* work: the current iterate X0 + B u, for the quality watch */
  PetscReal    angle0;         /* radians: the smallest corner angle at the cycle start */
  PetscBool    poor;           /* the cycle was stopped because the mesh quality fell */
  PetscBool    stale;          /* the cycle was stopped because it moved too far on one gauge */
  PetscBool    unwatched;      /* a regularisation was discarded: no sliver stop until the mesh changes */
  PetscReal    stale_move;     /* that distance, in mean edge lengths (0: no limit) */
  PetscReal    hmean;          /* mean edge length at the cycle start */
  ErmRelaxVerdict verdict;
  char            detail[512];
  ErmRelaxInfo info;
  PetscReal    E_level;    /* the energy the last refinement started from */
  PetscBool    has_resume; /* continue a checkpointed run from resume (ErmRelaxSetResumeState) */
  ErmRelaxState resume;
  PetscLogStage stage;
  ErmRelaxWatch watch; /* progress lines, cycle history, -vtu_series (watch.c) */
};

static PetscClassId ErmRelaxClassId = 0;

PetscErrorCode ErmRelaxCreate(ErmEnergy energy, ErmRelax *relax)
{
  ErmRelax r;

  PetscFunctionBeginUser;
  if (!ErmRelaxClassId) PetscCall(PetscClassIdRegister("ErmRelax", &ErmRelaxClassId));
  PetscCall(PetscHeaderCreate(r, ErmRelaxClassId, "ErmRelax", "Relaxation on gauge-reduced coordinates", "ErmRelax", ErmEnergyGetMesh(energy)->comm, ErmRelaxDestroy, NULL));
  PetscCall(PetscObjectReference((PetscObject)energy));
  r->energy           = energy;
  r->mesh             = ErmEnergyGetMesh(energy);
  r->cycle_its        = 200;
  r->max_cycles       = 50;
  r->refine_tol       = 0.05;
  r->refine_rule      = ERM_REFINE_HERMITE;
  r->energy_tol       = 0;
  r->unbounded_factor = 1e3;
  r->rise_tol         = 0.1; /* a coarse sponge's remesh legitimately raises E by 2.6% of its scale; the helicoid's that blew up, by 76% */
  r->quality_angle    = 10;
  r->sliver_angle     = 1;
  r->remesh_growth    = 2;
  r->stale_move       = 0; /* off: on the jittered sphere it only sped up the slide to a degenerate mesh (docs/relax.md) */
  r->verdict          = ERM_RELAX_NOT_RUN;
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

/* The regularising remesh: the user's flip settings, no splits, collapses or weeding (the vertex
   count stays), and more smoothing (-relax_regularise_smooth). */
static PetscErrorCode ErmRelaxRegulariseSetFromOptions(ErmRelax r)
{
  PetscFunctionBeginUser;
  r->regularise                 = r->remesh_params;
  r->regularise.split_length    = 0;
  r->regularise.collapse_length = 0;
  r->regularise.weed_area       = 0;
  r->regularise.smooth          = 10; /* Schwarz P from the generator: 2 iterations leave 0.005-degree slivers (docs/relax.md, "Fine starts") */
  PetscOptionsBegin(r->mesh->comm, NULL, "Relaxation: mesh regularisation", "ErmRelax");
  PetscCall(PetscOptionsInt("-relax_regularise_smooth", "Tangential smoothing iterations of the regularising remesh (flips and smoothing only; -relax_quality_angle)", "ErmRelaxSolve", r->regularise.smooth, &r->regularise.smooth, NULL));
  PetscOptionsEnd();
  PetscCheck(r->regularise.smooth >= 0, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_regularise_smooth must be >= 0, not %" PetscInt_FMT, r->regularise.smooth);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* An energy of bending (and gauss) terms alone on a closed surface in open space is invariant
   under dilation, an exact zero mode along the normals that the gauge does not remove: Newton's
   steps drift in scale without bound (a sphere: displacements 0.9, 2.8, 5.8, 28 cell sizes in four
   cycles, then a collapsed face). Holding the enclosed volume removes it and changes nothing else:
   at a stationary point of a dilation-invariant E at fixed V the multiplier is
   (dE . x) / (dV . x) = 0 / 3V = 0, so the constrained stationary points are the free ones.
   -volume_free keeps the problem free. */
static PetscErrorCode ErmRelaxHoldScale(ErmRelax r)
{
  ErmMesh            m = r->mesh;
  PetscInt           n;
  const char *const *names;
  PetscBool          closed = (PetscBool)(!m->periodic[0] && !m->periodic[1] && !m->periodic[2] && m->nbe_global == 0 && m->ns_global == 0), scalefree = PETSC_TRUE;

  PetscFunctionBeginUser;
  if (!closed) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmEnergySetUp(r->energy)); /* the terms a scene needs are built in the setup */
  PetscCall(ErmEnergyGetTermNames(r->energy, &n, &names));
  for (PetscInt i = 0; i < n; i++) {
    PetscBool built;
    PetscReal E;
    PetscCall(ErmEnergyGetTermEnergy(r->energy, names[i], &built, &E));
    if (built && strcmp(names[i], "bending") && strcmp(names[i], "gauss")) scalefree = PETSC_FALSE;
  }
  if (!scalefree) PetscFunctionReturn(PETSC_SUCCESS);
  r->vconstrained = PETSC_TRUE;
  r->voption      = PETSC_TRUE; /* held like -volume_keep */
  PetscCall(ErmMeshGetVolume(m, &r->V0));
  PetscCall(PetscPrintf(m->comm, "ermorph: bending alone on a closed surface is invariant under dilation: holding the enclosed volume at %g removes that mode and leaves the stationary points unchanged (-volume_free to keep it free)\n", (double)r->V0));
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
  PetscCall(PetscOptionsReal("-relax_rise_tol", "Stop with a verdict when a cycle or a remesh raises the energy by more than this fraction of its scale (the sum of |term energies|)", "ErmRelaxSolve", r->rise_tol, &r->rise_tol, NULL));
  PetscCall(PetscOptionsReal("-relax_quality_angle", "Regularise the mesh (flips and tangential smoothing, -relax_regularise_smooth iterations) before the first cycle and after any unsettled one when its smallest corner angle is below this (degrees; 0: never)", "ErmRelaxSolve", r->quality_angle, &r->quality_angle, NULL));
  PetscCall(PetscOptionsReal("-relax_sliver_angle", "Stop a cycle (and regularise) when it makes a corner angle below this (degrees; 0: never), if its mesh started above -relax_quality_angle", "ErmRelaxSolve", r->sliver_angle, &r->sliver_angle, NULL));
  PetscCall(PetscOptionsReal("-relax_remesh_growth", "A remesh may raise the vertex count to at most this times the count at the start of the refinement level; beyond, it only flips and smooths", "ErmRelaxSolve", r->remesh_growth, &r->remesh_growth, NULL));
  PetscCall(PetscOptionsReal("-relax_stale_move", "Stop a cycle (and regularise) when a vertex has moved more than this many mean edge lengths on its gauge (0: no limit)", "ErmRelaxSolve", r->stale_move, &r->stale_move, NULL));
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
    PetscCall(PetscOptionsReal("-volume", "Hold the enclosed volume at this value", "ErmRelaxSolve", V, &V, &setV));
    PetscCall(PetscOptionsReal("-volume_fraction", "Hold the volume on the inner side at this fraction of the cell volume", "ErmRelaxSolve", f, &f, &setf));
    PetscCall(PetscOptionsBool("-volume_keep", "Hold the enclosed volume at its initial value", "ErmRelaxSolve", keep, &keep, &setkeep));
    PetscCall(PetscOptionsBool("-volume_free", "Drop any volume constraint a file or checkpoint carries", "ErmRelaxSolve", vfree, &vfree, NULL));
    PetscCheck((setV ? 1 : 0) + (setf ? 1 : 0) + (keep ? 1 : 0) <= 1, r->mesh->comm, PETSC_ERR_ARG_INCOMP, "Give only one of -volume, -volume_fraction and -volume_keep");
    PetscCheck(!vfree || !(setV || setf || keep), r->mesh->comm, PETSC_ERR_ARG_INCOMP, "-volume_free contradicts -volume, -volume_fraction or -volume_keep");
    r->voption = (PetscBool)(setV || setf || keep);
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
    {
      /* without an option: the mesh's own (a file's bodies, a checkpoint's target) */
      PetscInt  k = 1, body[ERM_MAX_VOLUME_CONSTRAINTS] = {-1};
      PetscReal target[ERM_MAX_VOLUME_CONSTRAINTS];
      if (!r->voption && !vfree) {
        PetscCall(ErmMeshGetVolumeConstraints(r->mesh, &k, body, target));
        r->vconstrained = (PetscBool)(k > 0);
      }
      if (vfree) r->vconstrained = PETSC_FALSE;
      if (!r->vconstrained && !vfree) PetscCall(ErmRelaxHoldScale(r));
      if (r->vconstrained && body[0] < 0) PetscCall(ErmMeshCheckEnclosesVolume(r->mesh, "a volume constraint"));
    }
  }
  PetscOptionsEnd();
  PetscCall(ErmRemeshSetFromOptions(r->mesh->comm, &r->remesh_params));
  PetscCall(ErmRelaxRegulariseSetFromOptions(r));
  PetscCall(ErmRelaxWatchSetFromOptions(r->mesh->comm, r->quiet, &r->watch));
  PetscCheck(r->cycle_its >= 1 && r->max_cycles >= 1, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_cycle_its and -relax_cycles must be >= 1");
  PetscCheck(r->remesh_growth >= 1, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_remesh_growth must be >= 1, not %g", (double)r->remesh_growth);
  PetscCheck(r->rise_tol >= 0, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_rise_tol must be >= 0, not %g", (double)r->rise_tol);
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
  PetscCall(MatDestroy(&r->Hr));
  PetscCall(MatDestroy(&r->H0));
  PetscCall(MatDestroy(&r->Kshell));
  PetscCall(VecDestroy(&r->X0));
  PetscCall(VecDestroy(&r->X));
  PetscCall(VecDestroy(&r->G));
  PetscCall(VecDestroy(&r->Xw));
  PetscCall(ErmVolumeConstraintReset(&r->vc));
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
  PetscCall(VecDuplicate(X, &r->Xw));
  PetscCall(VecCopy(X, r->X0));
  PetscCall(ErmEnergyCreateHessianMatrix(r->energy, &r->H));
  if (r->vconstrained) {
    /* the option's one whole-surface volume, or the mesh's independent body volumes (carried
       through remeshing and refinement) */
    if (r->voption) {
      r->vc.k         = 1;
      r->vc.body[0]   = -1;
      r->vc.target[0] = r->V0;
    } else PetscCall(ErmMeshGetVolumeConstraints(r->mesh, &r->vc.k, r->vc.body, r->vc.target));
    PetscCall(ErmVolumeConstraintSetUp(&r->vc, X));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxDestroy(ErmRelax *relax)
{
  ErmRelax r;

  PetscFunctionBeginUser;
  if (!relax || !*relax) PetscFunctionReturn(PETSC_SUCCESS);
  if (--((PetscObject)(*relax))->refct > 0) {
    *relax = NULL;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  r = *relax;
  PetscCall(ErmRelaxResetMesh(r));
  PetscCall(ErmRelaxWatchDestroy(&r->watch));
  PetscCall(ErmEnergyDestroy(&r->energy));
  PetscCall(PetscHeaderDestroy(relax));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxGetMesh(ErmRelax r, ErmMesh *mesh)
{
  PetscFunctionBeginUser;
  *mesh = r->mesh;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxGetEnergy(ErmRelax r, ErmEnergy *energy)
{
  PetscFunctionBeginUser;
  *energy = r->energy;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxGetVolumeConstraint(ErmRelax r, PetscBool *held, PetscReal *V0)
{
  PetscFunctionBeginUser;
  if (held) *held = r->vconstrained;
  if (V0) *V0 = r->V0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxGetInfo(ErmRelax r, ErmRelaxInfo *info)
{
  PetscFunctionBeginUser;
  *info = r->info;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* X(u) = X0 + B u (+ W s(u) on the constraints); f = E(X(u)), gu = (dX/du)^T g. With the
   constraints, (dX/du)^T g = B^T (g - D lambda), lambda the Lagrange multipliers, i.e. the
   pressures that hold the volumes (volume_constraint.h). */
static PetscErrorCode ErmRelaxFormFunctionGradient(Tao tao, Vec u, PetscReal *f, Vec gu, void *ctx)
{
  ErmRelax  r = (ErmRelax)ctx;
  PetscBool ok = PETSC_TRUE;

  PetscFunctionBeginUser;
  (void)tao;
  PetscCall(MatMultAdd(r->B, u, r->X0, r->X));
  if (r->vconstrained) PetscCall(ErmVolumeConstraintProject(&r->vc, r->mesh, r->X, &ok));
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
  if (r->vconstrained) PetscCall(ErmVolumeConstraintReduceGradient(&r->vc, r->G));
  if (gu) PetscCall(MatMultTranspose(r->B, r->G, gu));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The exact constrained reduced Hessian (P B)^T (H - sum lambda_i HV_i) (P B), applied without
   forming the dense P B. */
static PetscErrorCode ErmRelaxConstrainedHessianMult(Mat K, Vec v, Vec y)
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
static PetscErrorCode ErmRelaxFormHessian(Tao tao, Vec u, Mat K, Mat Kpre, void *ctx)
{
  ErmRelax r = (ErmRelax)ctx;
  PetscReal f;

  PetscFunctionBeginUser;
  /* lambda, gradV and the mesh coordinates at X(u) */
  PetscCall(ErmRelaxFormFunctionGradient(tao, u, &f, NULL, r));
  PetscCall(ErmEnergyComputeHessian(r->energy, r->X, r->H));
  if (r->vconstrained) PetscCall(ErmVolumeConstraintAddHessian(&r->vc, r->mesh, r->H));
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
static PetscErrorCode ErmRelaxBlame(ErmRelax r, const PetscReal Eterm0[], char msg[], size_t len, PetscReal *Eworst)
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
      if (Eworst) *Eworst = E;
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

static PetscBool ErmTaoTypeUsesHessian(const char *type)
{
  const char *newton[] = {TAONLS, TAONTR, TAONTL, TAOBNLS, TAOBNTR, TAOBNTL, TAOTRON, TAOGPCG, TAOBQPIP};
  for (size_t i = 0; i < sizeof(newton) / sizeof(newton[0]); i++)
    if (!strcmp(type, newton[i])) return PETSC_TRUE;
  return PETSC_FALSE;
}

/* max over vertices of |v| for a 3n vector */
static PetscErrorCode ErmRelaxMaxVertexNorm(Vec v, MPI_Comm comm, PetscReal *vmax)
{
  const PetscScalar *a;
  PetscInt           n;
  PetscReal          d = 0;

  PetscFunctionBeginUser;
  PetscCall(VecGetLocalSize(v, &n));
  PetscCall(VecGetArrayRead(v, &a));
  for (PetscInt i = 0; i < n; i += 3) d = PetscMax(d, PetscSqr(PetscRealPart(a[i])) + PetscSqr(PetscRealPart(a[i + 1])) + PetscSqr(PetscRealPart(a[i + 2])));
  PetscCall(VecRestoreArrayRead(v, &a));
  d = PetscSqrtReal(d);
  PetscCall(MPIU_Allreduce(&d, vmax, 1, MPIU_REAL, MPIU_MAX, comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Normal moves on a fixed gauge can shear triangles into slivers, which a later remesh cannot
   undo once they have folded (Schwarz P from the generator: a 200-iteration cycle ends with a
   0.0007-degree corner that flips and smoothing leave as it is, and Newton then converges on that
   mesh 6% above the minimum). So a cycle whose mesh was good at its start stops when a corner
   falls below -relax_sliver_angle, and the loop regularises it. */
static PetscErrorCode ErmRelaxWatchQuality(Tao tao, ErmRelax r)
{
  Vec              u;
  PetscReal        angle;
  PetscInt         face;
  const PetscReal *x;

  PetscFunctionBeginUser;
  if (!r->remesh) PetscFunctionReturn(PETSC_SUCCESS);
  {
    /* a scan costs about an energy evaluation: every iteration for Newton, every 10th otherwise */
    TaoType  type;
    PetscInt it;
    PetscCall(TaoGetType(tao, &type));
    PetscCall(TaoGetIterationNumber(tao, &it));
    if (!ErmTaoTypeUsesHessian(type) && it % 10) PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(TaoGetSolution(tao, &u));
  if (r->stale_move > 0) {
    /* the normals of the gauge are those of X0: a move of several edge lengths on them drags the
       vertices tangentially, by the change of the normal times the move */
    PetscReal bu;
    PetscCall(MatMult(r->B, u, r->Xw));
    PetscCall(ErmRelaxMaxVertexNorm(r->Xw, r->mesh->comm, &bu));
    if (bu > r->stale_move * r->hmean) {
      r->stale = PETSC_TRUE;
      PetscCall(TaoSetConvergedReason(tao, TAO_DIVERGED_USER));
      PetscFunctionReturn(PETSC_SUCCESS);
    }
  }
  if (!(r->sliver_angle > 0) || r->unwatched || r->angle0 * 180 / PETSC_PI < r->quality_angle) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(MatMultAdd(r->B, u, r->X0, r->Xw));
  PetscCall(ErmMeshSetCoordinates(r->mesh, r->Xw));
  PetscCall(ErmMeshGetLocalCoordinates(r->mesh, &x));
  PetscCall(ErmRelaxWorstFace(r->mesh, x, &angle, &face, NULL, NULL));
  PetscCall(ErmMeshRestoreLocalCoordinates(r->mesh, &x));
  if (angle * 180 / PETSC_PI < r->sliver_angle) {
    r->poor = PETSC_TRUE;
    PetscCall(TaoSetConvergedReason(tao, TAO_DIVERGED_USER));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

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
    PetscCall(ErmRelaxBlame(r, mc->Eterm0, r->unbounded, sizeof(r->unbounded), NULL));
    PetscCall(TaoSetConvergedReason(tao, TAO_DIVERGED_USER));
  }
  PetscCall(ErmRelaxWatchQuality(tao, r));
  PetscCall(ErmRelaxWatchTao(&r->watch, tao, r->info.cycles + 1));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Largest vertex displacement |X - X0| of the cycle, less the mean translation when no vertex is
   fixed: a rigid translation is an exact zero mode that Newton's factorisation may move along
   (a flat sheet after regularisation: 1.08 cells in z with the shape unchanged), not a change of
   shape. */
static PetscErrorCode ErmRelaxDisplacement(ErmRelax r, PetscReal *dmax)
{
  const PetscScalar *x, *x0;
  PetscInt           n, nfixed = 0;
  PetscReal          d = 0, mean[4] = {0, 0, 0, 0}, gmean[4];
  const uint8_t     *flags;

  PetscFunctionBeginUser;
  PetscCall(VecGetLocalSize(r->X, &n));
  PetscCall(VecGetArrayRead(r->X, &x));
  PetscCall(VecGetArrayRead(r->X0, &x0));
  PetscCall(ErmMeshGetVertexFlags(r->mesh, &flags));
  for (PetscInt i = 0; i < n; i += 3) {
    if (flags[i / 3] & ERM_VERTEX_FIXED) nfixed++;
    for (int k = 0; k < 3; k++) mean[k] += PetscRealPart(x[i + k] - x0[i + k]);
  }
  mean[3] = (PetscReal)(n / 3);
  PetscCall(MPIU_Allreduce(mean, gmean, 4, MPIU_REAL, MPIU_SUM, r->mesh->comm));
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &nfixed, 1, MPIU_INT, MPI_SUM, r->mesh->comm));
  for (int k = 0; k < 3; k++) gmean[k] = nfixed || !(gmean[3] > 0) ? 0 : gmean[k] / gmean[3];
  for (PetscInt i = 0; i < n; i += 3) d = PetscMax(d, PetscSqr(x[i] - x0[i] - gmean[0]) + PetscSqr(x[i + 1] - x0[i + 1] - gmean[1]) + PetscSqr(x[i + 2] - x0[i + 2] - gmean[2]));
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

/* Newton types: factor the reduced Hessian (MUMPS LDL^T, also indefinite) instead of the
   default incomplete factorisation, which stalls the trust-region CG on membrane Hessians
   (cylinder, level 2: 4000 iterations and 51 s with the default, 5 and 0.13 s with this).
   Large second-order problems (no bending) use Krylov with algebraic multigrid instead: Schwarz P
   tension-only, process CPU (docs/benchmarks.md): 98,300 vertices MUMPS 9.8 s, CG + BoomerAMG
   10.3 s, CG + GAMG > 65 s (stalls); 393,212 vertices MUMPS 40.5 s, BoomerAMG 26.7 s. Bending
   is fourth order, where AMG on B^T H B is not robust, so it keeps MUMPS at every size.
   Called after TaoSetFromOptions; a -tao_<type>_pc_type given by the user wins. */
static PetscErrorCode ErmRelaxSetNewtonDefaults(Tao tao)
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
  }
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

/* Move the energy, with its terms' settings, onto the remeshed or refined mesh (which it then
   holds; the old mesh lives on only if someone else holds it, e.g. the caller's original). */
static PetscErrorCode ErmRelaxReplaceMesh(ErmRelax r, ErmMesh *newmesh)
{
  PetscFunctionBeginUser;
  PetscCall(ErmRelaxResetMesh(r));
  PetscCall(ErmEnergySetMesh(r->energy, *newmesh));
  r->mesh = *newmesh;
  PetscCall(ErmMeshDestroy(newmesh));
  PetscCall(ErmRelaxWatchMeshChanged(&r->watch));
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
  {
    const PetscReal *x;
    PetscInt         face;
    PetscCall(ErmMeshGetLocalCoordinates(r->mesh, &x));
    PetscCall(ErmRelaxWorstFace(r->mesh, x, &r->angle0, &face, NULL, &r->hmean));
    PetscCall(ErmMeshRestoreLocalCoordinates(r->mesh, &x));
    r->poor  = PETSC_FALSE;
    r->stale = PETSC_FALSE;
  }
  PetscCall(ErmGaugeDestroy(&r->gauge));
  PetscCall(ErmGaugeCreateEdgeFollowing(r->mesh, r->edge_rings, &r->gauge));
  PetscCall(ErmGaugeGetMatrix(r->gauge, &r->B));
  PetscCall(ErmGaugeCreateReducedVector(r->gauge, &u));
  PetscCall(VecZeroEntries(u));
  if (r->vconstrained) PetscCall(ErmVolumeConstraintBeginCycle(&r->vc, r->mesh, r->B, r->X0)); /* the correction directions: the volume gradients at X0 within the allowed directions */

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
  /* sliding wire vertices moved along their tangents: back onto the wires (exact within a cycle, X0 + B u) */
  PetscCall(ErmMeshSetCoordinates(r->mesh, r->X));
  PetscCall(ErmMeshProjectToWires(r->mesh));
  PetscCall(VecCopy(r->mesh->X, r->X));
  if (r->vconstrained) PetscCall(ErmVolumeConstraintProject(&r->vc, r->mesh, r->X, &ok));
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
  r->info.pressure     = r->vconstrained ? r->vc.lambda[0] : 0;
  PetscCall(PetscStrncpy(r->info.reason, r->poor ? "STOPPED_POOR_MESH" : r->stale ? "STOPPED_STALE_GAUGE" : ErmTaoReasonName(*reason), sizeof(r->info.reason)));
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


/* ---- verdicts (docs/relax.md, "Verdicts") */

static PetscErrorCode ErmRelaxSetVerdict(ErmRelax r, ErmRelaxVerdict v, const char fmt[], ...)
{
  va_list ap;
  size_t  n;

  PetscFunctionBeginUser;
  r->verdict = v;
  va_start(ap, fmt);
  PetscCall(PetscVSNPrintf(r->detail, sizeof(r->detail), fmt, &n, ap));
  va_end(ap);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The sum of |term energies| of the last evaluation: the scale a rise is measured against. */
static PetscErrorCode ErmRelaxEnergyScale(ErmEnergy e, PetscReal *scale)
{
  PetscInt           n;
  const char *const *names;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyGetTermNames(e, &n, &names));
  *scale = 0;
  for (PetscInt i = 0; i < n; i++) {
    PetscReal E;
    PetscCall(ErmEnergyGetTermEnergy(e, names[i], NULL, &E));
    *scale += PetscAbsReal(E);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A face with a corner below this (radians, 0.006 degrees; edge ratio ~1e4) counts as collapsed. */
#define ERM_RELAX_COLLAPSED_ANGLE 1e-4

/* If the mesh at X0 has a collapsed face, the verdict is degenerate_mesh naming it. */
static PetscErrorCode ErmRelaxCheckCollapsed(ErmRelax r, const char when[], PetscBool *collapsed)
{
  PetscReal        angle;
  PetscInt         face;
  const PetscReal *x;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
  PetscCall(ErmMeshGetLocalCoordinates(r->mesh, &x));
  PetscCall(ErmRelaxWorstFace(r->mesh, x, &angle, &face, NULL, NULL));
  PetscCall(ErmMeshRestoreLocalCoordinates(r->mesh, &x));
  *collapsed = angle < ERM_RELAX_COLLAPSED_ANGLE ? PETSC_TRUE : PETSC_FALSE;
  if (*collapsed) PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_DEGENERATE_MESH, "face %" PetscInt_FMT " collapsed (a corner of %.3g degrees) %s", face + 1, (double)(angle * 180 / PETSC_PI), when));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Before a cycle: the energy at X0, which must be finite (a remesh or refinement may have made it
   not: then the mesh is degenerate and the bad element is named). */
static PetscErrorCode ErmRelaxCycleStart(ErmRelax r, PetscReal *E, PetscBool *stop)
{
  char bad[256];

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, r->X0, E, r->G));
  PetscCall(ErmEnergyGetBadGeometry(r->energy, bad, sizeof(bad)));
  *stop = PETSC_FALSE;
  if (bad[0] || PetscIsInfOrNanReal(*E) || *E >= PETSC_INFINITY) {
    PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_DEGENERATE_MESH, "the energy is not finite before cycle %" PetscInt_FMT " (%s)", r->info.cycles + 1, bad[0] ? bad : "non-finite energy"));
    *stop = PETSC_TRUE;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* After a cycle: interrupted, unbounded below, a non-finite end, an energy that rose, or a line
   search that failed on a collapsed face end the run with their verdict. */
static PetscErrorCode ErmRelaxCycleEnd(ErmRelax r, TaoConvergedReason reason, PetscReal Estart, PetscReal *Escale, PetscBool *stop)
{
  MPI_Comm  comm = r->mesh->comm;
  char      bad[256];
  PetscReal E    = r->info.energy;

  PetscFunctionBeginUser;
  *stop = PETSC_TRUE;
  if (ErmRelaxInterrupted) {
    PetscCall(PetscStrncpy(r->info.reason, "interrupted", sizeof(r->info.reason)));
    PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_INTERRUPTED, "by %s in cycle %" PetscInt_FMT " at |g| %.3e", ErmRelaxInterrupted == SIGTERM ? "SIGTERM" : "SIGINT", r->info.cycles, (double)r->info.gnorm));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (r->unbounded[0]) {
    PetscCall(PetscStrncpy(r->info.reason, "unbounded below", sizeof(r->info.reason)));
    PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_UNBOUNDED_BELOW, "%s", r->unbounded));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(ErmEnergyGetBadGeometry(r->energy, bad, sizeof(bad)));
  if (bad[0] || PetscIsInfOrNanReal(E) || E >= PETSC_INFINITY) {
    PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_DEGENERATE_MESH, "the energy is not finite at the end of cycle %" PetscInt_FMT " (%s)", r->info.cycles, bad[0] ? bad : "non-finite energy"));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(ErmRelaxEnergyScale(r->energy, Escale));
  if (E > Estart + r->rise_tol * *Escale) {
    PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_NOT_CONVERGED, "the energy rose in cycle %" PetscInt_FMT " from %.12g to %.12g (%s, |g| %.3e)", r->info.cycles, (double)Estart, (double)E, r->info.reason, (double)r->info.gnorm));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (E > Estart && !r->quiet) PetscCall(PetscPrintf(comm, "relax: cycle %" PetscInt_FMT " raised the energy by %.3g (%.3g of its scale; -relax_rise_tol %g)\n", r->info.cycles, (double)(E - Estart), (double)((E - Estart) / *Escale), (double)r->rise_tol));
  if (reason == TAO_DIVERGED_LS_FAILURE) {
    PetscBool collapsed;
    char      when[128];
    PetscCall(PetscSNPrintf(when, sizeof(when), "where the line search of cycle %" PetscInt_FMT " failed", r->info.cycles));
    PetscCall(ErmRelaxCheckCollapsed(r, when, &collapsed));
    if (collapsed) PetscFunctionReturn(PETSC_SUCCESS);
  }
  *stop = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The last level has settled: converged only if TAO converged on a finite energy. */
static PetscErrorCode ErmRelaxSettledVerdict(ErmRelax r, TaoConvergedReason reason, PetscInt level)
{
  PetscFunctionBeginUser;
  if (reason > 0) PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_CONVERGED, "a stationary point at level %" PetscInt_FMT ": E %.12g, |g| %.3e (%s), %" PetscInt_FMT " cycles, %" PetscInt_FMT " iterations", level, (double)r->info.energy, (double)r->info.gnorm, r->info.reason, r->info.cycles, r->info.iterations));
  else {
    PetscBool collapsed;
    PetscCall(ErmRelaxCheckCollapsed(r, "where the relaxation stalled", &collapsed));
    if (!collapsed) PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_NOT_CONVERGED, "stalled at level %" PetscInt_FMT ": cycle %" PetscInt_FMT " ended %s at |g| %.3e without moving", level, r->info.cycles, r->info.reason, (double)r->info.gnorm));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A remesh may not raise the energy past -relax_rise_tol (nor make it non-finite): then it is
   discarded, the mesh before it is kept, and the run stops with a verdict. */
static PetscErrorCode ErmRelaxCheckRemesh(ErmRelax r, ErmMesh *newmesh, PetscReal Escale, PetscBool fatal, PetscBool *stop)
{
  Vec       X, G;
  PetscReal E, Eold = r->info.energy;
  char      bad[256];

  PetscFunctionBeginUser;
  *stop = PETSC_FALSE;
  if (!*newmesh) PetscFunctionReturn(PETSC_SUCCESS);
  /* the relaxation's energy, with its settings, evaluated on the candidate and moved back (the
     energy holds the current mesh: keep a reference while it visits the candidate) */
  PetscCall(PetscObjectReference((PetscObject)r->mesh));
  PetscCall(ErmEnergySetMesh(r->energy, *newmesh));
  PetscCall(ErmEnergySetUp(r->energy));
  PetscCall(ErmMeshGetCoordinates(*newmesh, &X));
  PetscCall(VecDuplicate(X, &G));
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, X, &E, G));
  PetscCall(ErmEnergyGetBadGeometry(r->energy, bad, sizeof(bad)));
  PetscCall(VecDestroy(&G));
  PetscCall(ErmEnergySetMesh(r->energy, r->mesh));
  PetscCall(PetscObjectDereference((PetscObject)r->mesh));
  PetscCall(ErmEnergySetUp(r->energy));
  if (bad[0] || PetscIsInfOrNanReal(E) || E >= PETSC_INFINITY) {
    PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_NOT_CONVERGED, "the remesh after cycle %" PetscInt_FMT " (which ended %s at |g| %.3e) made the energy non-finite (%s); the mesh before it is kept", r->info.cycles, r->info.reason, (double)r->info.gnorm, bad[0] ? bad : "non-finite energy"));
    *stop = PETSC_TRUE;
  } else if (E > Eold + r->rise_tol * Escale) {
    PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_NOT_CONVERGED, "the remesh after cycle %" PetscInt_FMT " (which ended %s at |g| %.3e) raised the energy from %.12g to %.12g, more than -relax_rise_tol %g of its scale %g; the mesh before it is kept", r->info.cycles, r->info.reason, (double)r->info.gnorm, (double)Eold, (double)E, (double)r->rise_tol, (double)Escale));
    *stop = PETSC_TRUE;
  } else if (E > Eold && !r->quiet) PetscCall(PetscPrintf(r->mesh->comm, "relax: the remesh after cycle %" PetscInt_FMT " raised the energy by %.3g (%.3g of its scale; -relax_rise_tol %g)\n", r->info.cycles, (double)(E - Eold), (double)((E - Eold) / Escale), (double)r->rise_tol));
  if (*stop) PetscCall(ErmMeshDestroy(newmesh));
  if (*stop && !fatal) {
    PetscCall(PetscPrintf(r->mesh->comm, "ermorph: regularisation discarded: %s\n", r->detail));
    r->verdict   = ERM_RELAX_NOT_RUN;
    r->detail[0] = 0;
    *stop        = PETSC_FALSE;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* When the mesh at X0 has a corner below -relax_quality_angle: the regularised mesh (flips and
   smoothing), else NULL. */
static PetscErrorCode ErmRelaxRegularise(ErmRelax r, ErmMesh *newmesh)
{
  PetscReal        angle;
  PetscInt         face;
  const PetscReal *x;
  ErmRemeshStats   stats;

  PetscFunctionBeginUser;
  *newmesh = NULL;
  if (!(r->quality_angle > 0)) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
  PetscCall(ErmMeshGetLocalCoordinates(r->mesh, &x));
  PetscCall(ErmRelaxWorstFace(r->mesh, x, &angle, &face, NULL, NULL));
  PetscCall(ErmMeshRestoreLocalCoordinates(r->mesh, &x));
  if (angle * 180 / PETSC_PI >= r->quality_angle) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmMeshRemesh(r->mesh, &r->regularise, newmesh, &stats));
  if (!r->quiet) PetscCall(PetscPrintf(r->mesh->comm, "relax: regularised the mesh (smallest angle %.3g -> %.3g degrees, %" PetscInt_FMT " flips, %" PetscInt_FMT " vertices smoothed)\n", (double)(angle * 180 / PETSC_PI), (double)stats.min_angle_after, stats.flips, stats.smoothed));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A run that stopped unconverged after its energy fell by more than ten times its initial scale,
   driven by a term that has gone negative (edges or area growing against a negative tension, or
   the gauss term with kappa_G > 0 on free edges), is on its way down an unbounded descent: the
   remesh of such a stretched mesh is what stopped it (kappa_G = 1 on the level-2 helicoid: E from
   3.3 to -201 in two cycles, then a remesh raised it to -115). */
static PetscErrorCode ErmRelaxDiagnoseUnbounded(ErmRelax r, const PetscReal Eterm0[])
{
  PetscReal Eworst = 0;
  char      why[256], stopped[512];

  PetscFunctionBeginUser;
  if (r->verdict != ERM_RELAX_NOT_CONVERGED || !(r->E0 - r->info.energy > 10 * r->scale)) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, r->X0, &r->info.energy, r->G));
  PetscCall(ErmRelaxBlame(r, Eterm0, why, sizeof(why), &Eworst));
  if (!(Eworst < 0)) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscStrncpy(stopped, r->detail, sizeof(stopped)));
  PetscCall(PetscStrncpy(r->unbounded, why, sizeof(r->unbounded)));
  PetscCall(PetscStrncpy(r->info.reason, "unbounded below", sizeof(r->info.reason)));
  PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_UNBOUNDED_BELOW, "%s; E fell from %.6g to %.6g (%.3g times its initial scale) before the run stopped: %s", why, (double)r->E0, (double)r->info.energy, (double)((r->E0 - r->info.energy) / r->scale), stopped));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* One plain-language line for every run. */
static PetscErrorCode ErmRelaxPrintVerdict(ErmRelax r)
{
  MPI_Comm comm = r->mesh->comm;

  PetscFunctionBeginUser;
  switch (r->verdict) {
  case ERM_RELAX_CONVERGED:
    PetscCall(PetscPrintf(comm, "ermorph: relaxation converged: %s\n", r->detail));
    break;
  case ERM_RELAX_NOT_CONVERGED:
    PetscCall(PetscPrintf(comm, "ermorph: relaxation NOT converged: %s\n", r->detail));
    break;
  case ERM_RELAX_UNBOUNDED_BELOW:
    PetscCall(PetscPrintf(comm, "ermorph: the energy is unbounded below: %s\n", r->detail));
    break;
  case ERM_RELAX_DEGENERATE_MESH:
    PetscCall(PetscPrintf(comm, "ermorph: the mesh degenerated: %s\n", r->detail));
    break;
  case ERM_RELAX_INTERRUPTED:
    PetscCall(PetscPrintf(comm, "ermorph: relaxation interrupted %s\n", r->detail));
    break;
  case ERM_RELAX_NOT_RUN:
    break;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxSolve(ErmRelax r)
{
  MPI_Comm           comm;
  ErmRelaxMonitorCtx mc;
  PetscLogDouble     t0, t1;
  PetscReal          size = 0, E_level = 0;
  PetscInt           nterms, level = 0;
  const char *const *names;
  void (*old_int)(int), (*old_term)(int);

  PetscFunctionBeginUser;
  r->mesh = ErmEnergyGetMesh(r->energy);
  comm    = r->mesh->comm;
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

  r->verdict = ERM_RELAX_NOT_RUN;
  r->detail[0] = 0;
  r->nv_level  = r->mesh->nv_global;
  if (r->remesh) {
    /* a poor initial mesh (a generator's or an imported one) is regularised before relaxing */
    ErmMesh   newmesh = NULL;
    PetscBool stop;
    r->info.energy = r->E0;
    PetscCall(ErmRelaxRegularise(r, &newmesh));
    PetscCall(ErmRelaxCheckRemesh(r, &newmesh, r->scale, PETSC_FALSE, &stop));
    if (newmesh) PetscCall(ErmRelaxReplaceMesh(r, &newmesh));
  }
  if (r->has_resume) PetscCall(ErmRelaxResumePosition(r, &level, &E_level));
  PetscCall(ErmRelaxWatchBegin(&r->watch, r->mesh, level, r->refine_levels));
  for (r->info.cycles = r->has_resume ? r->resume.cycles : 0; r->info.cycles < r->max_cycles;) {
    TaoConvergedReason  reason;
    PetscReal           disp, Estart = 0, Escale = 0;
    PetscBool           settled, stop = PETSC_FALSE;
    ErmMesh             newmesh = NULL;
    ErmRelaxCycleRecord rec;
    PetscInt            its0 = r->info.iterations;

    PetscCall(ErmRelaxCycleStart(r, &Estart, &stop));
    if (stop) break;
    PetscCall(ErmRelaxWatchCycleBegin(&r->watch));
    PetscCall(ErmRelaxCycle(r, &mc, &reason, &disp));
    rec.cycle        = r->info.cycles;
    rec.iterations   = r->info.iterations - its0;
    rec.energy       = r->info.energy;
    rec.gnorm        = r->info.gnorm;
    rec.displacement = disp;
    if (r->watch.series) PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
    PetscCall(ErmRelaxWatchCycleEnd(&r->watch, r->mesh, &rec, r->info.reason));
    PetscCall(ErmRelaxCycleEnd(r, reason, Estart, &Escale, &stop));
    if (stop) break;
    /* settled at this resolution: TAO converged with a small displacement, or no progress at all */
    settled = (reason > 0 && disp < r->refine_tol * size) || disp < 1e-8 * size ? PETSC_TRUE : PETSC_FALSE;
    if (settled && reason <= 0) { /* no progress, but not converged: say so rather than pass it off as settled */
      r->info.stalled++;
      PetscCall(PetscPrintf(comm, "ermorph: relaxation stalled at level %" PetscInt_FMT " (%s, |g| %.3e, the last cycle moved %.3g of the cell): this level's shape is not converged\n", level, r->info.reason, (double)r->info.gnorm, (double)(disp / size)));
    }
    if (settled) {
      if (level >= r->refine_levels) {
        PetscCall(ErmRelaxSettledVerdict(r, reason, level));
        break;
      }
      if (level > 0 && PetscAbsReal(r->info.energy - E_level) <= r->energy_tol * PetscAbsReal(r->info.energy)) {
        PetscCall(PetscStrncpy(r->info.reason, "energy converged under refinement", sizeof(r->info.reason)));
        PetscCall(ErmRelaxSettledVerdict(r, reason, level));
        break;
      }
      E_level = r->info.energy;
      PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
      PetscCall(ErmMeshRefine(r->mesh, r->refine_rule, &newmesh));
      PetscCall(ErmRelaxWatchLevel(&r->watch, r->mesh, newmesh));
      r->nv_level = newmesh->nv_global;
      level++;
    } else if (r->remesh && r->info.cycles < r->max_cycles && !r->poor && !r->stale && !(reason == TAO_DIVERGED_MAXITS && disp < r->refine_tol * size)) {
      /* never end on an unrelaxed, remeshed mesh. A cycle that ran out of iterations with a small
         move continues on the same mesh: a remesh moves the vertices by about what such a cycle
         gains (lmvm on the helicoid crept by 8e-5 a cycle for ever) */
      ErmRemeshStats stats;
      PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
      PetscCall(ErmMeshRemesh(r->mesh, &r->remesh_params, &newmesh, &stats));
      if (newmesh->nv_global > r->remesh_growth * r->nv_level) {
        /* nothing asked for refinement: a remesh that keeps splitting follows a drift (a soft
           mode of the energy), not the shape */
        PetscCall(PetscPrintf(comm, "ermorph: the remesh after cycle %" PetscInt_FMT " would raise the vertex count to %" PetscInt_FMT ", more than -relax_remesh_growth %g times the level's %" PetscInt_FMT ": flips and smoothing only\n", r->info.cycles, newmesh->nv_global, (double)r->remesh_growth, r->nv_level));
        PetscCall(ErmMeshDestroy(&newmesh));
        PetscCall(ErmMeshRemesh(r->mesh, &r->regularise, &newmesh, &stats));
      }
      PetscCall(ErmRelaxCheckRemesh(r, &newmesh, Escale, PETSC_TRUE, &stop));
      if (stop) break;
    } else if (r->remesh && r->info.cycles < r->max_cycles) {
      /* a small move on a poor mesh: flips and smoothing only (slivers stall Newton: Schwarz P
         from the generator, docs/relax.md "Fine starts") */
      PetscCall(ErmRelaxRegularise(r, &newmesh));
      if (newmesh) {
        /* a regularisation that raises E past the tolerance (a coarse mesh, where smoothing moves
           the shape: the saddle's 31-vertex level 0, +15%) is discarded, and the cycles go on
           without the sliver stop on this mesh */
        PetscCall(ErmRelaxCheckRemesh(r, &newmesh, Escale, PETSC_FALSE, &stop));
        if (!newmesh) r->unwatched = PETSC_TRUE;
      }
    }
    if (newmesh) {
      PetscCall(ErmRelaxReplaceMesh(r, &newmesh));
      r->unwatched = PETSC_FALSE;
    }
  }
  if (r->verdict == ERM_RELAX_NOT_RUN) PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_NOT_CONVERGED, "out of cycles (-relax_cycles %" PetscInt_FMT ") at level %" PetscInt_FMT ", the last one %s with |g| %.3e and a displacement of %.3g of the cell", r->max_cycles, level, r->info.reason, (double)r->info.gnorm, (double)(r->info.displacement / size)));
  r->info.level = level;
  r->E_level    = E_level;
  PetscCall(ErmRelaxDiagnoseUnbounded(r, mc.Eterm0));
  PetscCall(PetscFree(mc.Eterm0));
  PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
  PetscCall(ErmRelaxWatchEnd(&r->watch, r->mesh, r->info.cycles));
  (void)signal(SIGINT, old_int);
  (void)signal(SIGTERM, old_term);
  PetscCall(PetscTime(&t1));
  r->info.seconds = t1 - t0;
  PetscCall(ErmRelaxPrintVerdict(r));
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

PetscErrorCode ErmRelaxGetVerdict(ErmRelax r, ErmRelaxVerdict *verdict, const char **detail)
{
  PetscFunctionBeginUser;
  if (verdict) *verdict = r->verdict;
  if (detail) *detail = r->detail;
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

PetscErrorCode ErmRelaxGetHistory(ErmRelax r, PetscInt *n, const ErmRelaxCycleRecord **history)
{
  PetscFunctionBeginUser;
  *n       = r->watch.n;
  *history = r->watch.history;
  PetscFunctionReturn(PETSC_SUCCESS);
}
