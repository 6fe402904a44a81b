/* ErmRelax: the object, its options and what it reports (the cycles: solve.c, cycle.c). */
#include "relaximpl.h"

static const char *const ErmLMVMH0Types[] = {"petsc", "diagonal", "ErmLMVMH0", "ERM_LMVM_H0_", NULL};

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
  r->refine_smooth    = PETSC_DETERMINE;
  r->energy_tol       = 0;
  r->unbounded_factor = 1e3;
  r->rise_tol         = 0.1; /* a coarse sponge's remesh legitimately raises E by 2.6% of its scale; the helicoid's that blew up, by 76% */
  r->quality_angle    = 10;
  r->sliver_angle     = 1;
  r->remesh_growth    = 2;
  r->remesh_shrink    = PETSC_FALSE;
  r->volume_step      = PETSC_DETERMINE; /* 0.5 on open bodies (solve.c), else off */
  r->stale_move       = PETSC_DETERMINE; /* 1 where the sliver barrier is armed from the start (solve.c), else off */
  r->verdict          = ERM_RELAX_NOT_RUN;
  r->remesh           = PETSC_TRUE;
  r->saddle_escape    = PETSC_TRUE;
  r->level_tol        = 0.01; /* Schwarz P -relax_refine 4: 14 -> 11 Newton iterations, area 9e-12 relative apart (docs/relax.md, "Per-level tolerances") */
  r->unbounded_probe  = PETSC_TRUE;
  r->pin_translations = PETSC_TRUE;
  r->pin_moebius      = PETSC_TRUE;
  r->tangent_pc       = PETSC_TRUE;
  r->deflate_translations = PETSC_TRUE;
  r->newton_lag       = 0.01; /* reduced.c, ErmRelaxFormHessian */
  r->newton_stall     = PETSC_DETERMINE; /* solve.c: 4 for a closed body under bending at a held volume started at its final resolution, else 0 */
  r->saddle_tol       = 1e-3;
  r->saddle_max       = 10;
  r->saddle_max_size  = 100000; /* one more factorisation: above, Newton without bending uses AMG and factors nothing */
  r->lmvm_h0          = ERM_LMVM_H0_DIAGONAL;
  r->multilevel       = ERM_RELAX_MULTILEVEL_AUTO; /* docs/relax.md, "Multilevel start" */
  r->ml_min_vertices  = PETSC_DETERMINE; /* multilevel.c: 1000 without bending, 250 with */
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
  PetscCall(PetscOptionsInt("-relax_refine_smooth", "Flips and tangential smoothing iterations applied to each refined mesh before it is relaxed, kept unless they raise its energy past -relax_rise_tol (0: off; default 2 without a bending term, else 0)", "ErmRelaxSolve", r->refine_smooth, &r->refine_smooth, NULL));
  PetscOptionsEnd();
  PetscCheck(r->refine_smooth >= 0 || r->refine_smooth == PETSC_DETERMINE, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_refine_smooth must be >= 0, not %" PetscInt_FMT, r->refine_smooth);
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
  ErmMesh   m = r->mesh;
  PetscBool scalefree;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyIsMoebiusInvariant(r->energy, &scalefree));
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
  PetscCall(PetscOptionsBool("-relax_remesh_shrink", "Let a remesh between cycles lower the vertex count below the count at the start of the refinement level (0: flips and smoothing only instead)", "ErmRelaxSolve", r->remesh_shrink, &r->remesh_shrink, NULL));
  PetscCall(PetscOptionsReal("-relax_volume_step", "Move a cycle's volume target from the current volume towards the target by at most what moves a vertex this many mean edge lengths along the correction (0: the whole target at once; default 0.5 on an open body (SE's content volume), else 0)", "ErmRelaxSolve", r->volume_step, &r->volume_step, NULL));
  PetscCall(PetscOptionsReal("-relax_stale_move", "Stop a cycle (and regularise) when a vertex has moved more than this many mean edge lengths on its gauge (0: no limit; default 1 without bending on a surface without free edges (a fixed rim is none) or tubules, else 0)", "ErmRelaxSolve", r->stale_move, &r->stale_move, NULL));
  PetscCall(PetscOptionsBool("-relax_quiet", "Do not print a line per cycle", "ErmRelaxSolve", r->quiet, &r->quiet, NULL));
  PetscCall(PetscOptionsInt("-relax_refine", "Refinement levels (1-to-4) after the shape has settled at each level", "ErmRelaxSolve", r->refine_levels, &r->refine_levels, NULL));
  PetscCall(PetscOptionsEnum("-relax_refine_rule", "Where refinement puts the new vertices: midpoint (of the chords) or hermite (on the smooth curve through the ends)", "ErmMeshRefine", ErmRefineRules, (PetscEnum)r->refine_rule, (PetscEnum *)&r->refine_rule, NULL));
  PetscCall(PetscOptionsReal("-relax_energy_tol", "Stop refining when a refinement changes the energy by less than this fraction", "ErmRelaxSolve", r->energy_tol, &r->energy_tol, NULL));
  PetscCall(PetscOptionsEnum("-relax_lmvm_initial_hessian", "Initial Hessian H0 of -tao_type lmvm/blmvm: petsc (its own, from the identity) or diagonal (of the reduced Hessian at each cycle start; the largest where it is not positive)", "ErmRelaxSolve", ErmLMVMH0Types, (PetscEnum)r->lmvm_h0, (PetscEnum *)&r->lmvm_h0, NULL));
  PetscCall(PetscOptionsInt("-relax_edge_rings", "Rows of interior vertices that a free edge's conormal move carries tangentially (0: none)", "ErmGaugeCreateEdgeFollowing", r->edge_rings, &r->edge_rings, NULL));
  PetscCall(PetscOptionsBool("-relax_remesh", "Remesh (flips, splits, collapses, smoothing: -remesh_*) between cycles", "ErmRelaxSolve", r->remesh, &r->remesh, NULL));
  PetscCall(PetscOptionsBool("-relax_newton_tangent_pc", "At fixed volume, restrict Newton's factorisation preconditioner to the constraints' tangent space (exact Newton steps; 0: the plain, indefinite factorisation)", "ErmRelaxSolve", r->tangent_pc, &r->tangent_pc, NULL));
  PetscCall(PetscOptionsBool("-relax_newton_deflate_translations", "With that restriction, also keep Newton's step orthogonal to the rigid translations nothing fixes (their normal parts are soft modes of either sign)", "ErmRelaxSolve", r->deflate_translations, &r->deflate_translations, NULL));
  PetscCall(PetscOptionsBool("-relax_pin_translations", "Fix the normal coordinate of up to three vertices whose normals span the rigid translations (none with fixed vertices or wires)", "ErmRelaxSolve", r->pin_translations, &r->pin_translations, NULL));
  PetscCall(PetscOptionsBool("-relax_pin_moebius", "With the translation pins, fix up to six more normal coordinates against the rotations (one body in open space) and, where E is Moebius invariant (bending and gauss alone on a closed surface), the special conformal maps", "ErmRelaxSolve", r->pin_moebius, &r->pin_moebius, NULL));
  PetscCall(PetscOptionsInt("-relax_newton_stall", "End a Newton cycle (regularise the mesh, new gauge) after this many full steps in a row that together neither halved |g| nor lowered E by 1% (0: never; default 4 for a closed body under bending at a held volume started at its final resolution, else 0)", "ErmRelaxSolve", r->newton_stall, &r->newton_stall, NULL));
  PetscCall(PetscOptionsReal("-relax_newton_lag", "Keep Newton's Hessian and factorisation for the next step when a step cut |g| below this fraction of its value at the last Hessian (0: a new Hessian every step)", "ErmRelaxSolve", r->newton_lag, &r->newton_lag, NULL));
  PetscCall(PetscOptionsReal("-relax_level_tol", "Stop each intermediate refinement level when |g| falls below this fraction of the |g| its refinement made (0: every level to TAO's tolerance)", "ErmRelaxSolve", r->level_tol, &r->level_tol, NULL));
  PetscCall(PetscOptionsBool("-relax_saddle_escape", "At a converged end, check the reduced Hessian's inertia; from a saddle, step along the lowest mode and go on relaxing", "ErmRelaxSolve", r->saddle_escape, &r->saddle_escape, NULL));
  PetscCall(PetscOptionsBool("-relax_unbounded_probe", "After a converged end with mu < 0 and no self-avoidance, measure E along a growing fold; if it falls without limit the verdict is unbounded_below (0: keep the local minimum)", "ErmRelaxSolve", r->unbounded_probe, &r->unbounded_probe, NULL));
  PetscCall(PetscOptionsReal("-relax_saddle_tol", "A mode is negative below -max(the inertia certificate's tolerance, this x E_scale / (area x cell size^2))", "ErmRelaxSolve", r->saddle_tol, &r->saddle_tol, NULL));
  PetscCall(PetscOptionsInt("-relax_saddle_max", "Saddle escapes per run; a saddle after that many is not converged", "ErmRelaxSolve", r->saddle_max, &r->saddle_max, NULL));
  PetscCall(PetscOptionsInt("-relax_saddle_max_size", "No saddle check above this many reduced unknowns (it costs an LDL^T factorisation)", "ErmRelaxSolve", r->saddle_max_size, &r->saddle_max_size, NULL));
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
  PetscCall(ErmRelaxMultilevelSetFromOptions(r));
  PetscCall(ErmRelaxWatchSetFromOptions(r->mesh->comm, r->quiet, &r->watch));
  PetscCheck(r->cycle_its >= 1 && r->max_cycles >= 1, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_cycle_its and -relax_cycles must be >= 1");
  PetscCheck(r->remesh_growth >= 1, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_remesh_growth must be >= 1, not %g", (double)r->remesh_growth);
  PetscCheck(r->newton_stall == PETSC_DETERMINE || (r->newton_stall >= 0 && r->newton_stall < ERM_RELAX_STALL_MAX), r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_newton_stall must be in [0, %d], not %" PetscInt_FMT, ERM_RELAX_STALL_MAX - 1, r->newton_stall);
  PetscCheck(r->newton_lag >= 0 && r->newton_lag < 1, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_newton_lag must be in [0, 1), not %g", (double)r->newton_lag);
  PetscCheck(r->level_tol >= 0 && r->level_tol < 1, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_level_tol must be in [0, 1), not %g", (double)r->level_tol);
  PetscCheck(r->saddle_tol >= 0 && r->saddle_max >= 0, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_saddle_tol and -relax_saddle_max must be >= 0");
  PetscCheck(r->rise_tol >= 0, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_rise_tol must be >= 0, not %g", (double)r->rise_tol);
  PetscCheck(r->refine_tol > 0 && r->unbounded_factor > 1, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_refine_tol must be > 0 and -relax_unbounded_factor > 1");
  PetscCheck(r->refine_levels >= 0 && r->energy_tol >= 0, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_refine and -relax_energy_tol must be >= 0");
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Everything sized to the current mesh; rebuilt when remeshing or refining changes it. */
PetscErrorCode ErmRelaxResetMesh(ErmRelax r)
{
  PetscFunctionBeginUser;
  PetscCall(TaoDestroy(&r->tao));
  PetscCall(ErmRelaxResetNewtonPC(r));
  PetscCall(VecDestroy(&r->u_eval));
  r->eval_valid = PETSC_FALSE;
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

PetscErrorCode ErmRelaxVolumeTargets(ErmRelax r, PetscInt *k, PetscInt body[], PetscReal target[])
{
  PetscFunctionBeginUser;
  if (r->voption) {
    *k        = 1;
    body[0]   = -1;
    target[0] = r->V0;
  } else PetscCall(ErmMeshGetVolumeConstraints(r->mesh, k, body, target));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxSetUpMesh(ErmRelax r)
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
  PetscCall(ErmHessianRequireAIJ(r->H, "the relaxation"));
  if (r->vconstrained) {
    /* the option's one whole-surface volume, or the mesh's independent body volumes (carried
       through remeshing and refinement) */
    PetscCall(ErmRelaxVolumeTargets(r, &r->vc.k, r->vc.body, r->vc.target));
    PetscCall(ErmVolumeConstraintSetUp(&r->vc, X));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxDestroy(ErmRelax *relax)
{
  ErmRelax r;

  PetscFunctionBeginUser;
  if (!ErmObjectRelease(relax)) PetscFunctionReturn(PETSC_SUCCESS);
  r = *relax;
  PetscCall(ErmRelaxResetMesh(r));
  PetscCall(ErmMeshDestroy(&r->pending));
  PetscCall(ErmRelaxWatchDestroy(&r->watch));
  PetscCall(ErmEnergyDestroy(&r->energy));
  PetscCall(PetscHeaderDestroy(relax));
  PetscFunctionReturn(PETSC_SUCCESS);
}

ERM_DEFINE_GETTER(ErmRelaxGetMesh, ErmRelax, ErmMesh, mesh)

ERM_DEFINE_GETTER(ErmRelaxGetEnergy, ErmRelax, ErmEnergy, energy)

PetscErrorCode ErmRelaxGetVolumeConstraint(ErmRelax r, PetscBool *held, PetscReal *V0)
{
  PetscFunctionBeginUser;
  if (held) *held = r->vconstrained;
  if (V0) *V0 = r->V0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

ERM_DEFINE_GETTER(ErmRelaxGetInfo, ErmRelax, ErmRelaxInfo, info)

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

PetscErrorCode ErmRelaxSetModeCheck(ErmRelax r, ErmRelaxModeCheck check, void *ctx)
{
  PetscFunctionBeginUser;
  r->modecheck     = check;
  r->modecheck_ctx = ctx;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxSetSaddleEscape(ErmRelax r, PetscBool flg)
{
  PetscFunctionBeginUser;
  r->saddle_escape = flg;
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
