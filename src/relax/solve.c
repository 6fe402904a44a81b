/* ErmRelax: TAO on gauge-reduced coordinates, in cycles.

   Each cycle builds the gauge B at X0 and minimises f(u) = E(X0 + B u) with gradient B^T g and
   Hessian B^T H B (MatPtAP), so -tao_test_gradient / -tao_test_hessian see exact derivatives.
   A cycle ends when TAO converges or after -relax_cycle_its iterations; then X0 <- X. When the
   largest vertex displacement of a cycle is below -relax_refine_tol times the cell size, the
   shape has settled at this resolution. Bad geometry (a degenerate face) makes the energy
   PETSC_INFINITY, which a backtracking line search rejects; an energy that keeps falling past
   any physical scale is reported as unbounded below, with the term that drives it. */
#include "relaximpl.h"

volatile sig_atomic_t ErmRelaxInterrupted = 0;
static void           ErmRelaxOnSignal(int sig)
{
  ErmRelaxInterrupted = sig;
}

/* Whether a free-edge vertex may move (a rim of fixed vertices is no free edge). Collective. */
PetscErrorCode ErmRelaxMovingEdges(ErmMesh m, PetscBool *moving)
{
  const uint8_t *flags;
  PetscInt       any = 0;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetVertexFlags(m, &flags));
  for (PetscInt i = 0; i < m->nv_owned && !any; i++)
    if ((flags[i] & ERM_VERTEX_EDGE) && !(flags[i] & ERM_VERTEX_FIXED)) any = 1;
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &any, 1, MPIU_INT, MPI_MAX, m->comm));
  *moving = (PetscBool)any;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A signal that arrived in the saddle check or the probe: the verdict is interrupted (collective:
   every rank stops where the first one saw it). One during a remesh or refinement is acted on in
   the next cycle's first TAO iteration, which holds the volume again: stopping on the remeshed
   mesh left a checkpoint off the volume target (tests/cli/relax_checkpoint.sh). */
static PetscErrorCode ErmRelaxCheckSignal(ErmRelax r, const char where[], PetscBool *stop)
{
  PetscMPIInt sig = (PetscMPIInt)ErmRelaxInterrupted, gsig;

  PetscFunctionBeginUser;
  PetscCall(MPIU_Allreduce(&sig, &gsig, 1, MPI_INT, MPI_MAX, r->mesh->comm));
  *stop = gsig ? PETSC_TRUE : PETSC_FALSE;
  if (!gsig) PetscFunctionReturn(PETSC_SUCCESS);
  ErmRelaxInterrupted = (sig_atomic_t)gsig;
  PetscCall(PetscStrncpy(r->info.reason, "interrupted", sizeof(r->info.reason)));
  PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_INTERRUPTED, "by %s %s after cycle %" PetscInt_FMT " (|g| %.3e)", ErmRelaxSignalName(gsig), where, r->info.cycles, (double)r->info.gnorm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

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

/* Where a resumed run stands in its refinement chain: levels done and the energy they started from. */
static PetscErrorCode ErmRelaxResumePosition(ErmRelax r, PetscInt *level, PetscReal *E_level)
{
  PetscFunctionBeginUser;
  *level   = r->resume.level;
  *E_level = r->resume.energy_level;
  if (!r->quiet) PetscCall(PetscPrintf(r->mesh->comm, "relax: resuming at level %" PetscInt_FMT " of %" PetscInt_FMT " after %" PetscInt_FMT " cycles\n", *level, r->refine_levels, r->resume.cycles));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The relaxation's energy, with its settings, on a candidate mesh (the energy holds the current
   mesh: keep a reference while it visits the candidate, then move it back). */
static PetscErrorCode ErmRelaxEnergyOn(ErmRelax r, ErmMesh cand, PetscReal *E, char bad[], size_t len)
{
  Vec X, G;

  PetscFunctionBeginUser;
  PetscCall(PetscObjectReference((PetscObject)r->mesh));
  PetscCall(ErmEnergySetMesh(r->energy, cand));
  PetscCall(ErmEnergySetUp(r->energy));
  PetscCall(ErmMeshGetCoordinates(cand, &X));
  PetscCall(VecDuplicate(X, &G));
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, X, E, G));
  PetscCall(ErmEnergyGetBadGeometry(r->energy, bad, len));
  PetscCall(VecDestroy(&G));
  PetscCall(ErmEnergySetMesh(r->energy, r->mesh));
  PetscCall(PetscObjectDereference((PetscObject)r->mesh));
  PetscCall(ErmEnergySetUp(r->energy));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A remesh may not make the energy non-finite, nor raise it past -relax_rise_tol: then it is
   discarded, the mesh before it is kept, and the run stops with a verdict (fatal) or goes on
   (a regularisation). A remesh between cycles (tentative != NULL) that raises E past the tolerance
   is judged after the cycle that follows it (ErmRelaxJudgeRemesh): on a coarse mesh under bending
   it moves the shape itself (SE's cube sphere at 50 vertices: 23.63 -> 28.16, and the next cycle
   relaxes it to 23.34). */
static PetscErrorCode ErmRelaxCheckRemesh(ErmRelax r, ErmMesh *newmesh, PetscReal Escale, PetscBool fatal, PetscBool *tentative, PetscBool *stop)
{
  PetscReal E, Eold = r->info.energy;
  char      bad[256];

  PetscFunctionBeginUser;
  *stop = PETSC_FALSE;
  if (!*newmesh) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmRelaxEnergyOn(r, *newmesh, &E, bad, sizeof(bad)));
  if (bad[0] || PetscIsInfOrNanReal(E) || E >= PETSC_INFINITY) {
    PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_NOT_CONVERGED, "the remesh after cycle %" PetscInt_FMT " (which ended %s at |g| %.3e) made the energy non-finite (%s); the mesh before it is kept", r->info.cycles, r->info.reason, (double)r->info.gnorm, bad[0] ? bad : "non-finite energy"));
    *stop = PETSC_TRUE;
  } else if (E > Eold + r->rise_tol * Escale && E <= Eold + Escale && tentative && !(r->E0 - Eold > 10 * r->scale)) {
    /* a rise of up to the scale itself, not on a descent past ten times the initial scale
       (ErmRelaxDiagnoseUnbounded): the remesh of a runaway (kappa_G > 0 on free edges) is judged at
       once, or it would follow the runaway */
    *tentative = PETSC_TRUE;
    if (!r->quiet) PetscCall(PetscPrintf(r->mesh->comm, "relax: the remesh after cycle %" PetscInt_FMT " raised the energy from %.12g to %.12g (%.3g of its scale, past -relax_rise_tol %g): the next cycle decides\n", r->info.cycles, (double)Eold, (double)E, (double)((E - Eold) / Escale), (double)r->rise_tol));
    r->pending_E[0] = Eold;
    r->pending_E[1] = E;
    r->pending_E[2] = Eold + r->rise_tol * Escale;
  } else if (E > Eold + r->rise_tol * Escale) {
    PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_NOT_CONVERGED, "the remesh after cycle %" PetscInt_FMT " (which ended %s at |g| %.3e) raised the energy from %.12g to %.12g, more than -relax_rise_tol %g of its scale %g; the mesh before it is kept", r->info.cycles, r->info.reason, (double)r->info.gnorm, (double)Eold, (double)E, (double)r->rise_tol, (double)Escale));
    *stop = PETSC_TRUE;
  } else if (E > Eold && !r->quiet)
    PetscCall(PetscPrintf(r->mesh->comm, "relax: the remesh after cycle %" PetscInt_FMT " raised the energy by %.3g (%.3g of its scale; -relax_rise_tol %g)\n", r->info.cycles, (double)(E - Eold), (double)((E - Eold) / Escale), (double)r->rise_tol));
  if (*stop) PetscCall(ErmMeshDestroy(newmesh));
  if (*stop && !fatal) {
    if (!r->quiet) PetscCall(PetscPrintf(r->mesh->comm, "ermorph: regularisation discarded: %s\n", r->detail));
    r->verdict   = ERM_RELAX_NOT_RUN;
    r->detail[0] = 0;
    *stop        = PETSC_FALSE;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* After the cycle that followed a tentative remesh: it is kept if the cycle brought E back below
   the pre-remesh energy plus the tolerance; else (also when the cycle ended degenerate or past the
   rise tolerance) the mesh before the remesh is restored and the run stops, not converged. */
static PetscErrorCode ErmRelaxJudgeRemesh(ErmRelax r, PetscBool stopped, PetscBool *back)
{
  const PetscBool bad = (PetscBool)(r->verdict == ERM_RELAX_DEGENERATE_MESH || r->verdict == ERM_RELAX_NOT_CONVERGED);
  char            why[sizeof(r->detail)];

  PetscFunctionBeginUser;
  *back = PETSC_FALSE;
  if (stopped && !bad) { /* interrupted or unbounded below: that verdict stands */
    PetscCall(ErmMeshDestroy(&r->pending));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (!stopped && r->info.energy <= r->pending_E[2]) {
    if (!r->quiet) PetscCall(PetscPrintf(r->mesh->comm, "relax: cycle %" PetscInt_FMT " relaxed the remeshed mesh to E %.12g (before the remesh %.12g): the remesh is kept\n", r->info.cycles, (double)r->info.energy, (double)r->pending_E[0]));
    PetscCall(ErmMeshDestroy(&r->pending));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(PetscStrncpy(why, r->detail, sizeof(why)));
  PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_NOT_CONVERGED, "the remesh after cycle %" PetscInt_FMT " raised the energy from %.12g to %.12g and cycle %" PetscInt_FMT " after it ended at %.12g (%s%s%s), above %.12g (-relax_rise_tol %g); the mesh before the remesh is kept", r->pending_cycle, (double)r->pending_E[0], (double)r->pending_E[1], r->info.cycles, (double)r->info.energy, r->info.reason, stopped ? ": " : "", stopped ? why : "", (double)r->pending_E[2], (double)r->rise_tol));
  PetscCall(ErmRelaxReplaceMesh(r, &r->pending));
  r->info.energy = r->pending_E[0];
  *back          = PETSC_TRUE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* -relax_refine_smooth: Delaunay flips and tangential smoothing of each refined mesh before it is
   relaxed. The normal-only gauge never moves vertices along the surface, so the refined vertex
   distribution is the one the level keeps; an area-equalising one halves the discretisation error
   of tension-dominated shapes (Schwarz P level 5: 2.04e-4 -> 1.07e-4, docs/benchmarks.md). Kept
   only when it does not raise the refined mesh's energy by more than -relax_rise_tol of its scale:
   on a coarse mesh smoothing moves the shape itself. The default is off with a bending term:
   SE's cube sphere (bending alone) smoothed at 50 vertices stalls Newton for 200 iterations on a
   saddle, and ends 5x less accurate at 194 vertices. */
static PetscErrorCode ErmRelaxSmoothRefined(ErmRelax r, PetscReal Escale, ErmMesh *refined)
{
  ErmRemeshParams p = r->regularise;
  ErmRemeshStats  stats;
  ErmMesh         smooth;
  PetscReal       E0, E1;
  PetscBool       bending;
  char            bad[256];

  PetscFunctionBeginUser;
  p.smooth = r->refine_smooth;
  if (p.smooth == PETSC_DETERMINE) {
    PetscCall(ErmEnergyGetTermEnergy(r->energy, "bending", &bending, &E0));
    p.smooth = bending ? 0 : 2; /* Schwarz P level 5: 1.07e-4 against 2.04e-4; 10 iterations gain 3% more at 1.5x the time */
  }
  if (p.smooth <= 0) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmMeshRemesh(*refined, &p, &smooth, &stats));
  PetscCall(ErmRelaxEnergyOn(r, *refined, &E0, bad, sizeof(bad)));
  PetscCall(ErmRelaxEnergyOn(r, smooth, &E1, bad, sizeof(bad)));
  PetscCall(PetscInfo(NULL, "refined mesh smoothing: E %g -> %g (scale %g)\n", (double)E0, (double)E1, (double)Escale));
  if (bad[0] || !(E1 <= E0 + r->rise_tol * Escale)) {
    if (!r->quiet) PetscCall(PetscPrintf(r->mesh->comm, "relax: smoothing the refined mesh discarded: %s (-relax_refine_smooth)\n", bad[0] ? bad : "it raised the energy past -relax_rise_tol"));
    PetscCall(ErmMeshDestroy(&smooth));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(ErmMeshDestroy(refined));
  *refined = smooth;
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
  if (stats.min_angle_after < r->quality_angle && r->regularise.flip && r->regularise.smooth > 0) {
    /* flips before the smoothing can leave it worse (Schwarz P from the level-5 generator after
       one cycle: 0.91 -> 0.0133 degrees with flips, 29.2 without): keep the better of the two */
    ErmRemeshParams p = r->regularise;
    ErmRemeshStats  st2;
    ErmMesh         alt;
    p.flip = PETSC_FALSE;
    PetscCall(ErmMeshRemesh(r->mesh, &p, &alt, &st2));
    if (st2.min_angle_after > stats.min_angle_after) {
      PetscCall(ErmMeshDestroy(newmesh));
      *newmesh = alt;
      stats    = st2;
    } else PetscCall(ErmMeshDestroy(&alt));
  }
  if (!r->quiet) PetscCall(PetscPrintf(r->mesh->comm, "relax: regularised the mesh (smallest angle %.3g -> %.3g degrees, %" PetscInt_FMT " flips, %" PetscInt_FMT " vertices smoothed)\n", (double)(angle * 180 / PETSC_PI), (double)stats.min_angle_after, stats.flips, stats.smoothed));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmRelaxSolveCycles(ErmRelax r)
{
  MPI_Comm           comm;
  ErmRelaxMonitorCtx mc;
  PetscLogDouble     t0, t1;
  PetscReal          size = 0, E_level = 0;
  PetscInt           nterms, level     = 0;
  const char *const *names;
  PetscBool          startbad;

  PetscFunctionBeginUser;
  r->mesh = ErmEnergyGetMesh(r->energy);
  comm    = r->mesh->comm;
  PetscCall(ErmMeshCheckDistributed(r->mesh, "ErmRelaxSolve"));
  PetscCall(PetscTime(&t0));
  PetscCall(ErmRelaxMultilevelStart(r)); /* a fine input: from relaxed coarsenings of itself */
  mc.r = r;
  PetscCall(ErmRelaxSetUpMesh(r));
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, r->X0, &r->E0, r->G));
  {
    /* a start with layers in contact or a face with no normal: degenerate_mesh (the first cycle's
       start names the element) */
    char bad[256];
    PetscCall(ErmEnergyGetBadGeometry(r->energy, bad, sizeof(bad)));
    startbad = (PetscBool)(bad[0] || PetscIsInfOrNanReal(r->E0));
  }
  PetscCall(ErmEnergyGetTermNames(r->energy, &nterms, &names));
  PetscCall(PetscFree(r->Eterm0));
  PetscCall(PetscMalloc1(nterms, &r->Eterm0));
  mc.Eterm0 = r->Eterm0;
  r->scale = 0;
  for (PetscInt i = 0; i < nterms; i++) {
    PetscCall(ErmEnergyGetTermEnergy(r->energy, names[i], NULL, &mc.Eterm0[i]));
    r->scale += PetscAbsReal(mc.Eterm0[i]);
  }
  if (r->scale == 0) r->scale = 1;
  PetscCall(ErmRelaxCellSize(r, &size));
  PetscCall(ErmMeshGetArea(r->mesh, &r->area0));
  r->info.iterations = r->info.nfunc = r->info.ngrad = r->info.nhess = r->info.stalled = 0;

  r->verdict      = ERM_RELAX_NOT_RUN;
  r->detail[0]    = 0;
  r->nv_level     = r->mesh->nv_global;
  /* the sliver barrier (cycle.c) is armed from the start for Newton without bending on a surface
     without free edges or tubules (an area-dominated energy has soft mesh-scale modes: Schwarz P
     from the level-4 generator folds in its first cycle and never recovers); elsewhere only once
     the sliver stop has fired: rejected trials changed the line searches of the saddle phase (a
     line-search failure and a remesh instead of converging), of lmvm on the helicoid, of bncg and
     cg on the cylinder, and of Newton on a jittered sphere under bending (not converged) */
  {
    PetscBool bending, moving_edges = PETSC_FALSE;
    PetscReal Eb;
    PetscCall(ErmEnergyGetTermEnergy(r->energy, "bending", &bending, &Eb));
    r->sliver_armed  = PETSC_FALSE;
    r->sliver_closed = (PetscBool)(!bending && r->mesh->nbe_global == 0 && r->mesh->ns_global == 0);
    /* and there a cycle stops after a move of one mean edge length on its gauge: the stale normals
       shear the mesh (Schwarz P from the level-4 generator: 140 -> 13 Newton iterations, docs/relax.md
       "Fine and imported starts"); with free edges the edge-following gauge carries large moves
       (the garage from r = 0.10 travels more than a row per cycle); a fixed rim is no free edge
       (SE's catbody.fe wandered on stale normals at its 60-vertex level into a collapsed face) */
    PetscCall(ErmRelaxMovingEdges(r->mesh, &moving_edges));
    r->stale_limit = r->stale_move >= 0 ? r->stale_move : (!bending && !moving_edges && r->mesh->ns_global == 0 ? 1 : 0);
    /* a closed body under bending at a held volume started at its final resolution (a fine or
       imported mesh, a multilevel start's levels) ends a Newton cycle that stalls (cycle.c,
       ErmRelaxWatchNewtonStall), and pins the translations from the next one: the jittered
       level-4 sphere 6.0 -> 0.4 s. Not elsewhere: the stop changed converged paths (the saddle
       phase with free edges and tubules: area 3% apart), and pins from the start of such bodies
       held SE's 14-vertex cube off its sphere */
    {
      PetscBool body;
      PetscCall(ErmRelaxIsHeldBody(r, &body));
      r->stall_window = r->newton_stall >= 0 ? r->newton_stall : (body && r->refine_levels == 0 ? 4 : 0);
    }
  }
  if (r->volume_step == PETSC_DETERMINE) r->volume_step = r->vconstrained && r->mesh->content_volume ? 0.5 : 0; /* cycle.c, ErmRelaxLimitVolumeStep */
  if (r->remesh && !startbad) {
    /* a poor initial mesh (a generator's or an imported one) is regularised before relaxing */
    ErmMesh   newmesh = NULL;
    PetscBool stop;
    r->info.energy = r->E0;
    PetscCall(ErmRelaxRegularise(r, &newmesh));
    PetscCall(ErmRelaxCheckRemesh(r, &newmesh, r->scale, PETSC_FALSE, NULL, &stop));
    if (newmesh) PetscCall(ErmRelaxReplaceMesh(r, &newmesh));
  }
  if (r->has_resume) PetscCall(ErmRelaxResumePosition(r, &level, &E_level));
  PetscCall(ErmRelaxWatchBegin(&r->watch, r->mesh, level, r->refine_levels));
  for (r->info.cycles = r->has_resume ? r->resume.cycles : 0; r->info.cycles < r->max_cycles;) {
    TaoConvergedReason  reason;
    PetscReal           disp, Estart = 0, Escale = 0;
    PetscBool           settled, stop = PETSC_FALSE, tentative = PETSC_FALSE;
    ErmMesh             newmesh = NULL;
    ErmRelaxCycleRecord rec;
    PetscInt            its0 = r->info.iterations;

    PetscCall(ErmRelaxCycleStart(r, &Estart, &stop));
    if (stop && r->pending) {
      PetscBool back;
      PetscCall(ErmRelaxJudgeRemesh(r, stop, &back));
    }
    if (stop) break;
    PetscCall(ErmRelaxWatchCycleBegin(&r->watch));
    r->f_first = (PetscReal)NAN;
    r->vrefine = (PetscBool)(level < r->refine_levels);
    PetscCall(ErmRelaxCycle(r, &mc, &reason, &disp));
    /* a start off its volume target (catbody.fe's film, projected from area 6.6 to 15.0): the cycle
       is judged from its projected start */
    if (r->vconstrained && !PetscIsNanReal(r->f_first)) Estart = PetscMax(Estart, r->f_first);
    rec.cycle        = r->info.cycles;
    rec.iterations   = r->info.iterations - its0;
    rec.energy       = r->info.energy;
    rec.gnorm        = r->info.gnorm;
    rec.displacement = disp;
    if (r->watch.series) PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
    PetscCall(ErmRelaxWatchCycleEnd(&r->watch, r->mesh, &rec, r->info.reason));
    PetscCall(ErmRelaxCycleEnd(r, reason, Estart, &Escale, &stop));
    if (r->pending) {
      PetscBool back;
      PetscCall(ErmRelaxJudgeRemesh(r, stop, &back));
      if (back) break;
    }
    if (stop) break;
    {
      /* the remesher and refinement refuse a mesh with a zero-area face: that is the verdict */
      char when[64];
      PetscCall(PetscSNPrintf(when, sizeof(when), "at the end of cycle %" PetscInt_FMT, r->info.cycles));
      PetscCall(ErmRelaxCheckZeroArea(r, when, &stop));
      if (!stop) PetscCall(ErmRelaxCheckShrunk(r, &stop));
      if (stop) break;
    }
    if ((reason > 0 || disp < 1e-8 * size) && !r->vunholdable) { /* converged, or stalled without moving (a line search that finds nothing along the gauge) */
      PetscCall(ErmRelaxProbeShrink(r, &stop));
      if (stop) break;
    }
    if (((reason == TAO_DIVERGED_MAXITS && r->info.iterations - its0 >= 50) || r->newton_stalled) && ErmTaoTypeUsesHessian(r->info.tao_type) && r->pin_translations && !r->pins_active) {
      /* Newton, which converges in a few iterations near a minimum, creeping along translation-like
         moves (pin.c); first-order types and short -relax_cycle_its run out of iterations routinely */
      PetscInt nfield;
      PetscCall(ErmRelaxGaugeFields(r, &nfield));
      if (!r->quiet) PetscCall(PetscPrintf(comm, "relax: Newton cycle %" PetscInt_FMT " %s: pinning the gauge's translations%s from the next cycle on\n", r->info.cycles, r->newton_stalled ? "stalled (-relax_newton_stall)" : "ran out of iterations", nfield == 9 ? ", rotations and special conformal maps (E is Moebius invariant)" : nfield == 6 ? " and rotations" : ""));
      r->pins_active = PETSC_TRUE;
    }
    /* settled at this resolution: TAO converged with a small displacement, or no progress at all */
    settled = (reason > 0 && disp < r->refine_tol * size) || disp < 1e-8 * size ? PETSC_TRUE : PETSC_FALSE;
    if (r->vconstrained && r->vpartial) settled = r->vunholdable; /* a step towards the volume target settles nothing; a level that cannot hold it is refined */
    if (settled && reason <= 0 && !r->vunholdable) { /* no progress, but not converged: say so rather than pass it off as settled */
      r->info.stalled++;
      PetscCall(PetscPrintf(comm, "ermorph: relaxation stalled at level %" PetscInt_FMT " (%s, |g| %.3e, the last cycle moved %.3g of the cell): this level's shape is not converged\n", level, r->info.reason, (double)r->info.gnorm, (double)(disp / size)));
    }
    if (settled) {
      const PetscBool last    = (PetscBool)(!r->vunholdable && (level >= r->refine_levels || (level > 0 && PetscAbsReal(r->info.energy - E_level) <= r->energy_tol * PetscAbsReal(r->info.energy))));
      PetscBool       escaped = PETSC_FALSE;
      if (last && reason > 0) PetscCall(ErmRelaxCheckSaddle(r, size, &escaped));
      if (escaped) continue;
      if (last) {
        if (level < r->refine_levels) PetscCall(PetscStrncpy(r->info.reason, "energy converged under refinement", sizeof(r->info.reason)));
        PetscCall(ErmRelaxSettledVerdict(r, reason, level));
        PetscCall(ErmRelaxProbeUnbounded(r));
        PetscCall(ErmRelaxCheckSignal(r, "in the saddle check or the unbounded probe", &stop));
        break;
      }
      E_level = r->info.energy;
      PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
      PetscCall(ErmMeshRefine(r->mesh, r->refine_rule, &newmesh));
      PetscCall(ErmRelaxSmoothRefined(r, Escale, &newmesh));
      PetscCall(ErmRelaxWatchLevel(&r->watch, r->mesh, newmesh));
      r->nv_level = newmesh->nv_global;
      level++;
      /* an intermediate level is solved only to -relax_level_tol of the gradient its refinement made:
         its remaining error is what the next refinement changes anyway; the last level goes to TAO's
         tolerance (docs/relax.md, "Per-level tolerances") */
      r->level_g0    = level < r->refine_levels && r->level_tol > 0 ? -1 : 0;
      r->level_gatol = 0;
    } else if (r->remesh && r->info.cycles < r->max_cycles && !r->poor && !r->stale && !(reason == TAO_DIVERGED_MAXITS && disp < r->refine_tol * size)) {
      /* never end on an unrelaxed, remeshed mesh. A cycle that ran out of iterations with a small
         move continues on the same mesh: a remesh moves the vertices by about what such a cycle
         gains (lmvm on the helicoid crept by 8e-5 a cycle for ever) */
      ErmRemeshStats stats;
      ErmMesh        reg = NULL;
      /* on a poor mesh, flips and smoothing first: the collapses then see the mesh's short edges, not
         the shear of the cycle, and the next cycle starts watched (Schwarz P from the level-5
         generator: 24,572 -> 24,044 vertices, then an unwatched cycle down to 6e-6 degrees) */
      PetscCall(ErmRelaxRegularise(r, &reg));
      if (reg) PetscCall(ErmRelaxCheckRemesh(r, &reg, Escale, PETSC_FALSE, NULL, &stop));
      PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
      PetscCall(ErmMeshRemesh(reg ? reg : r->mesh, &r->remesh_params, &newmesh, &stats));
      if (newmesh->nv_global > r->remesh_growth * r->nv_level) {
        /* nothing asked for refinement: a remesh that keeps splitting follows a drift (a soft
           mode of the energy), not the shape */
        PetscCall(PetscPrintf(comm, "ermorph: the remesh after cycle %" PetscInt_FMT " would raise the vertex count to %" PetscInt_FMT ", more than -relax_remesh_growth %g times the level's %" PetscInt_FMT ": flips and smoothing only\n", r->info.cycles, newmesh->nv_global, (double)r->remesh_growth, r->nv_level));
        PetscCall(ErmMeshDestroy(&newmesh));
        PetscCall(ErmMeshRemesh(r->mesh, &r->regularise, &newmesh, &stats));
      } else if (!r->remesh_shrink && newmesh->nv_global < r->nv_level) {
        /* the level's resolution is the one asked for (an input mesh, or a refinement): collapses
           between cycles may not coarsen it (Schwarz P from the level-4 generator: 6,140 -> 6,092) */
        if (!r->quiet) PetscCall(PetscPrintf(comm, "relax: the remesh after cycle %" PetscInt_FMT " would lower the vertex count to %" PetscInt_FMT ", below the level's %" PetscInt_FMT ": flips and smoothing only (-relax_remesh_shrink)\n", r->info.cycles, newmesh->nv_global, r->nv_level));
        PetscCall(ErmMeshDestroy(&newmesh));
        if (reg) {
          newmesh = reg;
          reg     = NULL;
        } else PetscCall(ErmMeshRemesh(r->mesh, &r->regularise, &newmesh, &stats));
      }
      PetscCall(ErmMeshDestroy(&reg));
      PetscCall(ErmRelaxCheckRemesh(r, &newmesh, Escale, PETSC_TRUE, &tentative, &stop));
      if (stop) break;
      if (tentative) {
        /* keep the mesh before it until the next cycle has judged it */
        PetscCall(PetscObjectReference((PetscObject)r->mesh));
        r->pending      = r->mesh;
        r->pending_cycle = r->info.cycles;
      }
    } else if (r->remesh && r->info.cycles < r->max_cycles) {
      /* a small move on a poor mesh: flips and smoothing only (slivers stall Newton: Schwarz P
         from the generator, docs/relax.md "Fine starts") */
      PetscCall(ErmRelaxRegularise(r, &newmesh));
      if (newmesh) {
        /* a regularisation that raises E past the tolerance (a coarse mesh, where smoothing moves
           the shape: the saddle's 31-vertex level 0, +15%) is discarded, and the cycles go on
           without the sliver stop on this mesh */
        PetscCall(ErmRelaxCheckRemesh(r, &newmesh, Escale, PETSC_FALSE, NULL, &stop));
        if (!newmesh) r->unwatched = PETSC_TRUE;
      }
    }
    if (newmesh) {
      PetscCall(ErmRelaxReplaceMesh(r, &newmesh));
      r->unwatched = PETSC_FALSE;
    }
  }
  if (r->verdict == ERM_RELAX_NOT_RUN) PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_NOT_CONVERGED, "out of cycles (-relax_cycles %" PetscInt_FMT ") at level %" PetscInt_FMT ", the last one %s with |g| %.3e and a displacement of %.3g of the cell", r->max_cycles, level, r->info.reason, (double)r->info.gnorm, (double)(r->info.displacement / size)));
  PetscCall(ErmMeshDestroy(&r->pending));
  r->info.level = level;
  r->E_level    = E_level;
  PetscCall(ErmRelaxDiagnoseUnbounded(r, mc.Eterm0));
  PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
  PetscCall(ErmRelaxWatchEnd(&r->watch, r->mesh, r->info.cycles));
  PetscCall(PetscTime(&t1));
  r->info.seconds = t1 - t0;
  PetscCall(ErmRelaxPrintVerdict(r));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The log stage, the signal handlers and the start energies are undone on every path, also when
   a cycle ends in an error. */
PetscErrorCode ErmRelaxSolve(ErmRelax r)
{
  PetscErrorCode ierr;
  void (*old_int)(int), (*old_term)(int), (*old_usr1)(int);

  PetscFunctionBeginUser;
  PetscCall(PetscLogStagePush(r->stage));
  ErmRelaxInterrupted = 0;
  old_int             = signal(SIGINT, ErmRelaxOnSignal);
  old_term            = signal(SIGTERM, ErmRelaxOnSignal);
  old_usr1            = signal(SIGUSR1, ErmRelaxOnSignal); /* what mpiexec forwards to every rank */
  ierr                = ErmRelaxSolveCycles(r);
  (void)signal(SIGINT, old_int);
  (void)signal(SIGTERM, old_term);
  (void)signal(SIGUSR1, old_usr1);
  PetscCall(PetscFree(r->Eterm0));
  PetscCall(PetscLogStagePop());
  PetscCall(ierr);
  PetscFunctionReturn(PETSC_SUCCESS);
}
