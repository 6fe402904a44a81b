/* One relaxation cycle: the gauge B at X0, TAO from u = 0 with a monitor that stops on a signal,
   an unbounded descent or a sliver, then X0 <- X(u*). */
#include "relaximpl.h"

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

/* Normal (unnormalised) of owned face f at the local coordinates x */
static void ErmRelaxFaceNormal(ErmMesh m, const PetscReal *x, PetscInt f, PetscReal n[3])
{
  PetscReal p[3][3], u[3], v[3];

  ErmFaceCorners(m, x, f, p);
  for (int d = 0; d < 3; d++) {
    u[d] = p[1][d] - p[0][d];
    v[d] = p[2][d] - p[0][d];
  }
  n[0] = u[1] * v[2] - u[2] * v[1];
  n[1] = u[2] * v[0] - u[0] * v[2];
  n[2] = u[0] * v[1] - u[1] * v[0];
}

/* The owned faces' normals at X (allocated; the caller frees them) */
static PetscErrorCode ErmRelaxFaceNormalsAt(ErmRelax r, Vec X, PetscReal **n)
{
  const PetscReal *x;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(3 * r->mesh->nf_owned + 1, n));
  PetscCall(ErmMeshSetCoordinates(r->mesh, X));
  PetscCall(ErmMeshGetLocalCoordinates(r->mesh, &x));
  for (PetscInt f = 0; f < r->mesh->nf_owned; f++) ErmRelaxFaceNormal(r->mesh, x, f, &(*n)[3 * f]);
  PetscCall(ErmMeshRestoreLocalCoordinates(r->mesh, &x));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A triangle can fold over between two trial points without any corner of either falling below the
   barrier's angle (Schwarz P from the level-5 generator: a fold that flips and smoothing then made
   worse, 0.52 -> 0.1 degrees), so the barrier also rejects a face turned by more than 90 degrees
   from its normal at X0. */
PetscErrorCode ErmRelaxBarrierRejects(ErmRelax r, const PetscReal *x, PetscBool *reject)
{
  PetscReal   angle;
  PetscInt    face;
  PetscMPIInt fold = 0, gfold;

  PetscFunctionBeginUser;
  PetscCall(ErmRelaxWorstFace(r->mesh, x, &angle, &face, NULL, NULL));
  if (r->fn0)
    for (PetscInt f = 0; f < r->mesh->nf_owned && !fold; f++) {
      PetscReal n[3];
      ErmRelaxFaceNormal(r->mesh, x, f, n);
      if (!(n[0] * r->fn0[3 * f] + n[1] * r->fn0[3 * f + 1] + n[2] * r->fn0[3 * f + 2] > 0)) fold = 1;
    }
  PetscCall(MPIU_Allreduce(&fold, &gfold, 1, MPI_INT, MPI_MAX, r->mesh->comm));
  *reject = (PetscBool)(angle < r->sliver_barrier || gfold);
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
  if (r->stale_limit > 0) {
    /* the normals of the gauge are those of X0: a move of several edge lengths on them drags the
       vertices tangentially, by the change of the normal times the move */
    PetscReal bu;
    PetscCall(MatMult(r->B, u, r->Xw));
    PetscCall(ErmRelaxMaxVertexNorm(r->Xw, r->mesh->comm, &bu));
    if (bu > r->stale_limit * r->hmean) {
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
    r->poor         = PETSC_TRUE;
    r->sliver_armed = PETSC_TRUE;
    PetscCall(TaoSetConvergedReason(tao, TAO_DIVERGED_USER));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmRelaxCountFolds(ErmRelax, Vec, PetscInt *);

/* Near a minimum of a gauge that suits the mesh Newton converges in a few full steps. Full steps
   that leave |g| and E where they were mean that the gauge no longer suits it: the jittered
   sphere's first cycle, once the jitter was gone (3 steps), crept on the jittered tangential
   distribution for 200 iterations (level 4: 6 s, E down by 0.3% per 4 steps), while a new cycle on
   the regularised mesh converged in 5. So the cycle stops as stale, the loop regularises the mesh
   and builds a new gauge, with the translations pinned (solve.c). Full steps that lower E by more
   than 1% are the global phase (the level-5 jittered sphere: 87 -> 40 in 10 steps at about the
   same |g|), not a stall. */
static PetscErrorCode ErmRelaxWatchNewtonStall(Tao tao, ErmRelax r)
{
  const PetscInt n = r->stall_window;
  PetscInt       its;
  PetscReal      f, g, step;
  TaoType        type;

  PetscFunctionBeginUser;
  PetscCall(TaoGetType(tao, &type));
  if (!n || !r->remesh || !ErmTaoTypeUsesHessian(type)) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(TaoGetSolutionStatus(tao, &its, &f, &g, NULL, &step, NULL));
  r->stall_steps                       = its > 0 && step >= 1 ? r->stall_steps + 1 : 0;
  r->stall_g[its % ERM_RELAX_STALL_MAX] = g;
  r->stall_f[its % ERM_RELAX_STALL_MAX] = f;
  if (r->npc.along_T && r->npc.ok) {
    /* the restricted step's first r^T z was 0 with the translations deflated: what is left of the
       gradient lies along them, which this gauge cannot follow (STCG went on through round-off
       into a 1e-15 "negative curvature" and NLS's radius 1e10): a new gauge, with pins */
    r->npc.along_T    = PETSC_FALSE;
    r->stale          = PETSC_TRUE;
    r->newton_stalled = PETSC_TRUE;
    PetscCall(TaoSetConvergedReason(tao, TAO_DIVERGED_USER));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (r->stall_steps >= n) {
    const PetscReal g0 = r->stall_g[(its - n) % ERM_RELAX_STALL_MAX], f0 = r->stall_f[(its - n) % ERM_RELAX_STALL_MAX];
    if (!(g <= 0.5 * g0) && !(f0 - f > 0.01 * PetscMax(PetscAbsReal(f0), 1e-3 * r->scale))) {
      PetscCall(PetscInfo(tao, "%" PetscInt_FMT " full Newton steps took |g| from %g to %g and E from %.10g to %.10g: the gauge is stale (-relax_newton_stall)\n", n, (double)g0, (double)g, (double)f0, (double)f));
      r->stale          = PETSC_TRUE;
      r->newton_stalled = PETSC_TRUE;
      PetscCall(TaoSetConvergedReason(tao, TAO_DIVERGED_USER));
    }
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
  {
    PetscInt its;
    PetscCall(TaoGetSolutionStatus(tao, &its, &f, NULL, NULL, NULL, NULL));
    if (its == 0) r->f_first = f; /* the cycle's start projected onto the volume constraints */
  }
  if (f < r->E0 - r->unbounded_factor * r->scale) {
    PetscCall(ErmRelaxBlame(r, mc->Eterm0, r->unbounded, sizeof(r->unbounded), NULL));
    PetscCall(TaoSetConvergedReason(tao, TAO_DIVERGED_USER));
  }
  if (r->level_g0 < 0) {
    /* an intermediate level's first iterate: the refinement's gradient sets the level's tolerance */
    PetscReal g, gatol, grtol, gttol;
    PetscCall(TaoGetSolutionStatus(tao, NULL, NULL, &g, NULL, NULL, NULL));
    r->level_g0    = g;
    r->level_gatol = r->level_tol * g;
    PetscCall(TaoGetTolerances(tao, &gatol, &grtol, &gttol));
    PetscCall(TaoSetTolerances(tao, PetscMax(gatol, r->level_gatol), grtol, gttol));
  }
  if (r->vfold0 >= 0 && r->eval_valid) {
    /* a fold on the way to the volume target: the cycle is discarded (ErmRelaxCheckVolumeFold),
       so stop it (catbody.fe's level 1: 200 Newton iterations after the fold) */
    Vec       u;
    PetscBool same;
    PetscInt  nfold;
    PetscCall(TaoGetSolution(tao, &u));
    PetscCall(VecEqual(u, r->u_eval, &same)); /* r->X is then the iterate, projected */
    if (same) PetscCall(ErmRelaxCountFolds(r, r->X, &nfold));
    if (same && nfold > r->vfold0) {
      PetscCall(TaoSetConvergedReason(tao, TAO_DIVERGED_USER));
      PetscFunctionReturn(PETSC_SUCCESS);
    }
  }
  PetscCall(ErmRelaxWatchNewtonStall(tao, r));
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
PetscErrorCode ErmRelaxCellSize(ErmRelax r, PetscReal *size)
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

/* A volume target far from the current volume is approached in steps: the first projection of a
   cycle onto it may move no vertex by more than -relax_volume_step mean edge lengths (SE's
   catbody.fe: level 0 cannot enclose its target without turning faces over, and its projection
   pushed the six centre vertices through the axis, area 6.6 -> 15.0). */
static PetscErrorCode ErmRelaxLimitVolumeStep(ErmRelax r)
{
  ErmVolumeConstraint *c = &r->vc;

  PetscFunctionBeginUser;
  r->vpartial    = PETSC_FALSE;
  r->vunholdable = PETSC_FALSE;
  if (!(r->volume_step > 0)) PetscFunctionReturn(PETSC_SUCCESS);
  for (PetscInt i = 0; i < c->k; i++) {
    PetscReal A, wmax, cap, d = c->raw[i] - c->V0[i];
    PetscCall(VecDot(c->cw[i], c->cw[i], &A)); /* dV . w: the volume per unit of s */
    PetscCall(ErmRelaxMaxVertexNorm(c->w[i], r->mesh->comm, &wmax));
    cap = wmax > 0 ? r->volume_step * r->hmean * A / wmax : PETSC_INFINITY;
    if (PetscAbsReal(d) > cap) {
      if (!r->quiet) PetscCall(PetscPrintf(r->mesh->comm, "relax: cycle %" PetscInt_FMT ": volume target %.6g -> %.6g on the way to %.6g (-relax_volume_step)\n", r->info.cycles + 1, (double)c->V0[i], (double)(c->V0[i] + PetscCopysignReal(cap, d)), (double)c->raw[i]));
      c->raw[i]   = c->V0[i] + PetscCopysignReal(cap, d);
      r->vpartial = PETSC_TRUE;
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Owned faces with a neighbour across an edge whose normal is more than 90 degrees from theirs
   (folded onto each other), at X. Collective. */
static PetscErrorCode ErmRelaxCountFolds(ErmRelax r, Vec X, PetscInt *nfold)
{
  const PetscReal *x;
  ErmMesh          m = r->mesh;

  PetscFunctionBeginUser;
  *nfold = 0;
  PetscCall(ErmMeshSetCoordinates(m, X));
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  for (PetscInt f = 0; f < m->nf_owned; f++) {
    PetscReal n[3], ng[3];
    ErmRelaxFaceNormal(m, x, f, n);
    for (PetscInt k = 0; k < 3; k++) {
      const PetscInt t = m->he_twin[3 * f + k];
      if (t < 0) continue;
      ErmRelaxFaceNormal(m, x, t / 3, ng);
      if (!(n[0] * ng[0] + n[1] * ng[1] + n[2] * ng[2] > 0)) {
        (*nfold)++;
        break;
      }
    }
  }
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, nfold, 1, MPIU_INT, MPI_SUM, m->comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* On a level that is not the last, a cycle that folds faces onto each other on the way to the
   volume target is discarded and the level refined from X0: it cannot hold its volume (catbody.fe's
   18-vertex level 0 beyond the hexagonal double cone's 0.953: the six centre vertices cross the
   axis and the side faces at the six interior edges fold back; refined, the folds became fins
   that flips and smoothing could not undo). */
static PetscErrorCode ErmRelaxCheckVolumeFold(ErmRelax r, PetscInt nfold0)
{
  PetscInt nfold;

  PetscFunctionBeginUser;
  PetscCall(ErmRelaxCountFolds(r, r->X, &nfold));
  if (nfold <= nfold0) PetscFunctionReturn(PETSC_SUCCESS);
  r->vunholdable = PETSC_TRUE;
  if (!r->quiet) PetscCall(PetscPrintf(r->mesh->comm, "relax: cycle %" PetscInt_FMT " folded %" PetscInt_FMT " faces of %" PetscInt_FMT " (%" PetscInt_FMT " at its start) on the way to the volume target: discarded, the level is refined (-relax_volume_step)\n", r->info.cycles + 1, nfold, r->mesh->nf_global, nfold0));
  PetscCall(VecCopy(r->X0, r->X));
  PetscCall(ErmMeshSetCoordinates(r->mesh, r->X));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static const char *ErmTaoReasonName(TaoConvergedReason reason)
{
  return TaoConvergedReasons[reason];
}

/* One cycle: gauge at X0, TAO from u = 0, X0 <- X(u*). */
PetscErrorCode ErmRelaxCycle(ErmRelax r, ErmRelaxMonitorCtx *mc, TaoConvergedReason *reason, PetscReal *disp)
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
    r->poor           = PETSC_FALSE;
    r->stale          = PETSC_FALSE;
    r->newton_stalled = PETSC_FALSE;
    /* on a good mesh the watch stops a cycle at -relax_sliver_angle; when armed (ErmRelaxSolveCycles),
       trial points below half of it are rejected, so the stop comes before a triangle folds (a
       folded one flips and smoothing cannot undo: Schwarz P from the level-4 generator went from
       1.1 to 0.16 degrees in one step) */
    r->sliver_barrier = r->remesh && r->sliver_angle > 0 && !r->unwatched && r->angle0 * 180 / PETSC_PI >= r->quality_angle ? 0.5 * r->sliver_angle * PETSC_PI / 180 : 0;
  }
  r->eval_valid = PETSC_FALSE; /* a new X0 and gauge */
  PetscCall(ErmGaugeDestroy(&r->gauge));
  PetscCall(ErmGaugeCreateEdgeFollowing(r->mesh, r->edge_rings, &r->gauge));
  PetscCall(ErmGaugeGetMatrix(r->gauge, &r->B));
  PetscCall(ErmRelaxPinGauge(r));
  PetscCall(ErmGaugeCreateReducedVector(r->gauge, &u));
  PetscCall(VecZeroEntries(u));
  if (r->vconstrained) {
    PetscCall(ErmVolumeConstraintBeginCycle(&r->vc, r->mesh, r->B, r->X0)); /* the correction directions: the volume gradients at X0 within the allowed directions */
    PetscCall(ErmRelaxLimitVolumeStep(r));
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
  if (r->level_gatol > 0) {
    PetscReal gatol, grtol, gttol;
    PetscCall(TaoGetTolerances(r->tao, &gatol, &grtol, &gttol));
    PetscCall(TaoSetTolerances(r->tao, PetscMax(gatol, r->level_gatol), grtol, gttol));
  }
  PetscCall(ErmRelaxSetNewtonDefaults(r->tao));
  if (r->ls_fallback) {
    TaoLineSearch ls;
    PetscCall(TaoGetLineSearch(r->tao, &ls));
    if (ls) PetscCall(TaoLineSearchSetType(ls, TAOLINESEARCHARMIJO));
  }
  PetscCall(TaoGetType(r->tao, &type));
  PetscCall(PetscStrncpy(r->info.tao_type, type, sizeof(r->info.tao_type)));
  PetscCall(ErmRelaxSetNewtonPC(r));
  newton  = ErmTaoTypeUsesHessian(type);
  if (!r->sliver_armed && !(newton && r->sliver_closed)) r->sliver_barrier = 0;
  if (r->sliver_barrier > 0) PetscCall(ErmRelaxFaceNormalsAt(r, r->X0, &r->fn0));
  r->vfold0 = -1;
  if (r->vconstrained && r->volume_step > 0 && r->vrefine) PetscCall(ErmRelaxCountFolds(r, r->X0, &r->vfold0));
  lmvm_h0 = ErmTaoTypeIsLMVM(type) && r->lmvm_h0 == ERM_LMVM_H0_DIAGONAL ? PETSC_TRUE : PETSC_FALSE;
  if (newton || lmvm_h0) PetscCall(ErmRelaxCreateReducedHessian(r, u));
  if (newton) {
    PetscInt m, M;
    if (r->vconstrained) {
      PetscCall(VecGetLocalSize(u, &m));
      PetscCall(VecGetSize(u, &M));
      PetscCall(MatCreateShell(comm, m, m, M, M, r, &r->Kshell));
      PetscCall(MatShellSetOperation(r->Kshell, MATOP_MULT, (void (*)(void))ErmRelaxConstrainedHessianMult));
      PetscCall(MatSetOption(r->Kshell, MAT_SYMMETRIC, PETSC_TRUE));
      PetscCall(TaoSetHessian(r->tao, r->Kshell, r->Hr, ErmRelaxFormHessian, r));
    } else
      PetscCall(TaoSetHessian(r->tao, r->Hr, r->Hr, ErmRelaxFormHessian, r));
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
      r->eval_valid = PETSC_FALSE;
      {
        /* the aborted solve may have left the factorisation mid-way (MUMPS then refuses to solve,
           INFOG(1) = -3, on the nematic diagram point of cli.diagram_ranks on 2 ranks): set it up anew */
        KSP ksp;
        PetscCall(TaoGetKSP(r->tao, &ksp));
        if (ksp) {
          PC pc;
          PetscCall(ErmRelaxGetNewtonFactorPC(r, ksp, &pc));
          PetscCall(PCReset(pc));
        }
      }
      PetscCall(TaoSolve(r->tao));
    }
  }
  r->sliver_barrier = 0;
  PetscCall(PetscFree(r->fn0));
  PetscCall(TaoGetSolutionStatus(r->tao, &its, &E, &gnorm, NULL, NULL, reason));
  PetscCall(TaoGetSolution(r->tao, &u));
  PetscCall(MatMultAdd(r->B, u, r->X0, r->X));
  /* sliding wire vertices moved along their tangents: back onto the wires (exact within a cycle, X0 + B u) */
  PetscCall(ErmMeshSetCoordinates(r->mesh, r->X));
  PetscCall(ErmMeshProjectToWires(r->mesh));
  PetscCall(VecCopy(r->mesh->X, r->X));
  if (r->vconstrained) PetscCall(ErmVolumeConstraintProject(&r->vc, r->mesh, r->X, &ok));
  if (r->vfold0 >= 0) PetscCall(ErmRelaxCheckVolumeFold(r, r->vfold0));
  r->vfold0 = -1;
  r->vlost = (PetscBool)(!ok && !r->vunholdable); /* a verdict (ErmRelaxCycleEnd) */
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
  PetscCall(PetscStrncpy(r->info.reason, r->poor ? "STOPPED_POOR_MESH" : r->stale ? "STOPPED_STALE_GAUGE"
                                                                                  : ErmTaoReasonName(*reason),
                         sizeof(r->info.reason)));
  PetscFunctionReturn(PETSC_SUCCESS);
}
