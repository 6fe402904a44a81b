/* The multilevel start of a fine input (-relax_multilevel; docs/relax.md "Fine and imported
   starts"). A fine mesh far from its minimum moves by many edge lengths, and the normal gauge goes
   stale after about one (-relax_stale_move), so the cycles grow with the level. Here the input is
   coarsened about 4x per level by half-edge collapses (src/mesh/coarsen.c) down to
   -relax_multilevel_min_vertices, the coarsest is relaxed, its displacement prolongated
   (harmonically) to the next finer mesh, that one relaxed from there, and so on up to the input
   itself, which the ordinary cycles then relax to the requested tolerance with its own vertices.
   The coarse levels keep their vertices (flips and smoothing only, so the prolongation knows them)
   and are solved only to -relax_level_tol of their first |g|, like the coarse-to-fine path's
   intermediate levels. On several processes the coarse levels are solved on rank 0 alone, as on
   one process, and the input goes on from there in parallel (ErmRelaxMultilevelChainOnRoot). */
#include "relaximpl.h"
#include <unistd.h> /* usleep */

const char *const ErmRelaxMultilevelModes[] = {"auto", "on", "off", "ErmRelaxMultilevel", "ERM_RELAX_MULTILEVEL_", NULL};

#define ERM_ML_MAX_LEVELS 8

PetscErrorCode ErmRelaxMultilevelSetFromOptions(ErmRelax r)
{
  PetscFunctionBeginUser;
  PetscOptionsBegin(r->mesh->comm, NULL, "Relaxation: multilevel start of a fine input", "ErmRelax");
  PetscCall(PetscOptionsEnum("-relax_multilevel", "Start a fine input (-relax_refine 0) from relaxed coarsenings of itself: auto (on without moving free edges, and under bending only for a closed body at a held volume), on (wherever it applies), off", "ErmRelaxSolve", ErmRelaxMultilevelModes, (PetscEnum)r->multilevel, (PetscEnum *)&r->multilevel, NULL));
  PetscCall(PetscOptionsInt("-relax_multilevel_min_vertices", "The coarsest level of the multilevel start has at least this many vertices (each level about 4x fewer than the next; default 1000, 250 under bending)", "ErmRelaxSolve", r->ml_min_vertices, &r->ml_min_vertices, NULL));
  PetscOptionsEnd();
  PetscCheck(r->ml_min_vertices == PETSC_DETERMINE || r->ml_min_vertices >= 10, r->mesh->comm, PETSC_ERR_ARG_OUTOFRANGE, "-relax_multilevel_min_vertices must be >= 10, not %" PetscInt_FMT, r->ml_min_vertices);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A closed body (no free edge, tubule or periodic direction) under bending at a held volume: where
   a fine start's Newton cycles stall on the input's vertex distribution (cycle.c,
   ErmRelaxWatchNewtonStall) and the multilevel start is on in auto */
PetscErrorCode ErmRelaxIsHeldBody(ErmRelax r, PetscBool *is)
{
  PetscBool bending;
  PetscReal E;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyGetTermEnergy(r->energy, "bending", &bending, &E));
  *is = (PetscBool)(bending && r->vconstrained && r->mesh->nbe_global == 0 && r->mesh->ns_global == 0);
  for (int d = 0; d < 3; d++)
    if (r->mesh->periodic[d]) *is = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The largest relative change of a volume the constraints ask of the input (0: none). */
static PetscErrorCode ErmRelaxVolumeChange(ErmRelax r, PetscReal *rel)
{
  ErmMesh   m = r->mesh;
  PetscReal V, target[ERM_MAX_VOLUME_CONSTRAINTS], *Vb;
  PetscInt  k, body[ERM_MAX_VOLUME_CONSTRAINTS];

  PetscFunctionBeginUser;
  *rel = 0;
  if (!r->vconstrained) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmMeshGetVolume(m, &V));
  PetscCall(ErmRelaxVolumeTargets(r, &k, body, target));
  PetscCall(PetscMalloc1(m->nbodies + 1, &Vb));
  PetscCall(ErmMeshGetBodyVolumes(m, Vb));
  for (PetscInt i = 0; i < k; i++) {
    const PetscReal Vi = body[i] < 0 ? V : Vb[body[i]];
    *rel               = PetscMax(*rel, PetscAbsReal(target[i] - Vi) / PetscAbsReal(Vi));
  }
  PetscCall(PetscFree(Vb));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Whether the start applies to this run, and if not why (for -info). */
static PetscErrorCode ErmRelaxMultilevelApplies(ErmRelax r, PetscBool *applies, char why[], size_t len)
{
  ErmMesh     m = r->mesh;
  PetscBool   selfavoid, bending, moving_edges = PETSC_FALSE, body;
  PetscReal   E;
  ErmWires    wires;

  PetscFunctionBeginUser;
  *applies = PETSC_FALSE;
  PetscCall(ErmEnergySetUp(r->energy));
  PetscCall(ErmEnergyGetTermEnergy(r->energy, "selfavoid", &selfavoid, &E));
  PetscCall(ErmEnergyGetTermEnergy(r->energy, "bending", &bending, &E));
  PetscCall(ErmMeshGetWires(m, &wires));
  PetscCall(ErmRelaxIsHeldBody(r, &body));
  /* Schwarz P level 4 starts from 1,535 vertices, level 5 from 6,143 and 1,536; the jittered level-5
     sphere with 1,000 from 2,560 alone, which stopped at E 59.6 (its jitter is 0.3 of an edge too)
     and the input did not converge; with 250 from 640 and 2,560, 1.2 s */
  r->ml_min = r->ml_min_vertices >= 0 ? r->ml_min_vertices : (bending ? 250 : 1000);
  PetscCall(ErmRelaxMovingEdges(m, &moving_edges));
  if (r->multilevel == ERM_RELAX_MULTILEVEL_OFF) PetscCall(PetscSNPrintf(why, len, "-relax_multilevel off"));
  else if (r->refine_levels > 0) PetscCall(PetscSNPrintf(why, len, "the run refines (-relax_refine %" PetscInt_FMT "): the coarse-to-fine path", r->refine_levels));
  else if (r->has_resume) PetscCall(PetscSNPrintf(why, len, "a resumed run"));
  else if (m->nv_global < 4 * r->ml_min) PetscCall(PetscSNPrintf(why, len, "%" PetscInt_FMT " vertices, fewer than 4 x -relax_multilevel_min_vertices %" PetscInt_FMT, m->nv_global, r->ml_min));
  else if (m->ns_global > 0) PetscCall(PetscSNPrintf(why, len, "tubules (no coarsening of segments)"));
  else if (selfavoid) PetscCall(PetscSNPrintf(why, len, "self-avoidance (a coarse level's contacts are not the fine one's)"));
  else if (wires) PetscCall(PetscSNPrintf(why, len, "wires (sliding vertices are not prolongated onto them)"));
  else if (r->multilevel == ERM_RELAX_MULTILEVEL_AUTO && ((bending && !body) || moving_edges)) PetscCall(PetscSNPrintf(why, len, "auto: %s (-relax_multilevel on to use it: the tube under bending, near its minimum from the start, took 2.8x as long with it)", moving_edges ? "moving free edges" : "bending on a surface that is not a closed body at a held volume"));
  else {
    PetscReal change = 0;
    if (r->multilevel == ERM_RELAX_MULTILEVEL_AUTO && body) PetscCall(ErmRelaxVolumeChange(r, &change));
    /* a closed body under bending whose volume is already the target needs no large move, which is
       what the coarse levels make cheap, and their prolongation roughens it: the fine torus (level
       5, volume held) 50 s through them against 4.2 s from the input; the jittered sphere at V 3.5
       (16% from the input's) 1.0 s against 9.7 s */
    if (r->multilevel == ERM_RELAX_MULTILEVEL_AUTO && body && change < 0.01) PetscCall(PetscSNPrintf(why, len, "auto: a closed body under bending whose volume is within %.2g%% of its target already (-relax_multilevel on to use it: the fine torus took 12x as long with it)", (double)(100 * change)));
    else *applies = PETSC_TRUE;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A relaxation of the same energy on a coarse level: this run's settings, no refinement, no
   splits or collapses, no saddle check or probe, no lines but the one the caller prints. */
static PetscErrorCode ErmRelaxCreateLevel(ErmRelax r, ErmRelax *level)
{
  ErmRelax s;

  PetscFunctionBeginUser;
  PetscCall(ErmRelaxCreate(r->energy, &s));
  s->cycle_its            = r->cycle_its;
  s->max_cycles           = r->max_cycles;
  s->refine_levels        = 0;
  s->edge_rings           = r->edge_rings;
  s->refine_tol           = r->refine_tol;
  s->unbounded_factor     = r->unbounded_factor;
  s->quiet                = PETSC_TRUE;
  s->remesh               = r->remesh;
  s->lmvm_h0              = r->lmvm_h0;
  s->remesh_params        = r->regularise; /* the vertices stay: the prolongation is by vertex */
  s->remesh_params.flip   = PETSC_FALSE;   /* and the faces: it maps through them (ErmMeshProlongMap) */
  s->regularise           = s->remesh_params;
  s->vconstrained         = r->vconstrained;
  s->voption              = r->voption;
  s->V0                   = r->V0;
  s->volume_step          = r->volume_step;
  s->tangent_pc           = r->tangent_pc;
  s->deflate_translations = r->deflate_translations;
  s->rise_tol             = r->rise_tol;
  s->quality_angle        = r->quality_angle;
  s->sliver_angle         = r->sliver_angle;
  s->remesh_growth        = r->remesh_growth;
  s->refine_smooth        = r->refine_smooth;
  s->stale_move           = r->stale_move;
  s->unbounded_probe      = PETSC_FALSE;
  s->saddle_escape        = PETSC_FALSE;
  s->pin_translations     = r->pin_translations;
  s->pin_moebius          = r->pin_moebius;
  s->newton_lag           = r->newton_lag;
  s->newton_stall         = r->newton_stall;
  s->level_tol            = r->level_tol;
  s->level_g0             = r->level_tol > 0 ? -1 : 0; /* to -relax_level_tol of its first |g| */
  s->multilevel           = ERM_RELAX_MULTILEVEL_OFF;
  s->nested               = PETSC_TRUE;
  s->watch.quiet          = PETSC_TRUE;
  s->watch.interval       = -1;
  PetscCall(PetscStrncpy(s->info.tao_type, r->info.tao_type, sizeof(s->info.tao_type)));
  *level = s;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* d <- b - a per vertex, the minimum image along periodic directions (a move below half a cell) */
static void ErmDisplacement(ErmMesh m, PetscInt n, const PetscReal a[], const PetscReal b[], PetscReal d[])
{
  for (PetscInt i = 0; i < n; i++)
    for (int k = 0; k < 3; k++) {
      PetscReal t = b[3 * i + k] - a[3 * i + k];
      if (m->periodic[k] && m->L[k] > 0) t -= m->L[k] * PetscFloorReal(t / m->L[k] + 0.5);
      d[3 * i + k] = t;
    }
}

/* What the chain of coarse levels did, as one broadcast from the rank that ran it */
typedef struct {
  PetscInt ierr;   /* a PETSc error on that rank */
  PetscInt ok;     /* every level converged: the input holds the prolongation */
  PetscInt nl;     /* coarse levels */
  PetscInt cycles, its;
  PetscInt sig;    /* a signal a level stopped on */
} ErmMLResult;

/* The coarse levels of a serial input (one rank's mesh): coarsened, relaxed coarsest first on the
   energy moved onto each, and each level's displacement prolongated to the next finer one, the
   input last (its coordinates change only when every level converged). The energy ends on the
   finest coarse level. */
static PetscErrorCode ErmRelaxMultilevelChain(ErmRelax r, ErmMesh input, ErmMLResult *res)
{
  ErmMesh         lev[ERM_ML_MAX_LEVELS + 1] = {NULL};
  PetscInt       *par[ERM_ML_MAX_LEVELS + 1] = {NULL}, nl = 0, cycles = 0, its = 0;
  PetscReal      *xin[ERM_ML_MAX_LEVELS + 1] = {NULL}; /* each level as coarsened, near the input's shape: the map goes through it */
  PetscBool       ok = PETSC_TRUE;
  PetscLogDouble  t0, tc;
  MPI_Comm        comm = input->comm;

  PetscFunctionBeginUser;
  PetscCall(PetscTime(&t0));
  lev[0] = input;
  PetscCall(PetscObjectReference((PetscObject)lev[0]));
  while (nl < ERM_ML_MAX_LEVELS && lev[nl]->nv_global / 4 >= r->ml_min) {
    PetscCall(ErmMeshCoarsen(lev[nl], lev[nl]->nv_global / 4, &lev[nl + 1], &par[nl + 1]));
    if (lev[nl + 1]->nv_global > lev[nl]->nv_global / 2) { /* the collapses got stuck: stop here */
      PetscCall(PetscInfo(NULL, "multilevel: coarsening %" PetscInt_FMT " vertices stopped at %" PetscInt_FMT "\n", lev[nl]->nv_global, lev[nl + 1]->nv_global));
      PetscCall(ErmMeshDestroy(&lev[nl + 1]));
      PetscCall(PetscFree(par[nl + 1]));
      break;
    }
    nl++;
  }
  PetscCall(PetscTime(&tc));
  PetscCall(PetscInfo(NULL, "multilevel: coarsening took %g s\n", (double)(tc - t0)));
  for (PetscInt j = 1; j <= nl; j++) {
    const PetscReal *x;
    PetscCall(PetscMalloc1(3 * lev[j]->nv_global, &xin[j]));
    PetscCall(ErmMeshGetLocalCoordinates(lev[j], &x));
    PetscCall(PetscArraycpy(xin[j], x, 3 * lev[j]->nv_global));
    PetscCall(ErmMeshRestoreLocalCoordinates(lev[j], &x));
  }
  for (PetscInt j = nl; j >= 1 && ok; j--) {
    ErmRelax         s;
    ErmMesh          cm;
    Vec              Xc;
    const PetscReal *xs;
    PetscReal       *dc, *df, *xf;
    PetscInt         nc = lev[j]->nv_global, nf = lev[j - 1]->nv_global;
    ErmRelaxVerdict  verdict;
    const char      *detail;

    if (ErmRelaxInterrupted) {
      /* a signal before this level (ErmRelaxSolve starts by clearing the flag): the input's
         first cycle acts on it */
      ok = PETSC_FALSE;
      if (!r->quiet) PetscCall(PetscPrintf(comm, "relax: multilevel start abandoned at %" PetscInt_FMT " vertices (interrupted by %s)\n", nc, ErmRelaxSignalName((int)ErmRelaxInterrupted)));
      break;
    }
    PetscCall(PetscMalloc3(3 * nc, &dc, 3 * nf, &df, 3 * nf, &xf));
    PetscCall(ErmEnergySetMesh(r->energy, lev[j]));
    PetscCall(ErmEnergySetUp(r->energy));
    PetscCall(ErmRelaxCreateLevel(r, &s));
    PetscCall(ErmRelaxSolve(s));
    PetscCall(ErmRelaxGetVerdict(s, &verdict, &detail));
    cm = ErmEnergyGetMesh(r->energy); /* a regularisation may have replaced lev[j], with the same vertices */
    cycles += s->info.cycles;
    its += s->info.iterations;
    if (!r->quiet) PetscCall(PetscPrintf(comm, "relax: multilevel level %" PetscInt_FMT " of %" PetscInt_FMT " (%" PetscInt_FMT " vertices): %s in %" PetscInt_FMT " cycles, %" PetscInt_FMT " iterations, E %.12g, |g| %.3e\n", nl - j + 1, nl, nc, ErmRelaxVerdicts[verdict], s->info.cycles, s->info.iterations, (double)s->info.energy, (double)s->info.gnorm));
    if (verdict == ERM_RELAX_INTERRUPTED) {
      int sig;
      PetscCall(ErmRelaxGetInterruptSignal(s, &sig));
      ErmRelaxInterrupted = sig; /* the input's first cycle acts on it */
    }
    if (verdict != ERM_RELAX_CONVERGED || cm->nv_global != nc) {
      ok = PETSC_FALSE;
      if (!r->quiet) PetscCall(PetscPrintf(comm, "relax: multilevel start abandoned at %" PetscInt_FMT " vertices (%s): the input is relaxed from where it was\n", nc, cm->nv_global != nc ? "the vertex count changed" : detail));
    } else {
      PetscCall(ErmMeshGetLocalCoordinates(cm, &xs));
      ErmDisplacement(cm, nc, xin[j], xs, dc); /* from the level as coarsened: the finer level's start is that too */
      PetscCall(ErmMeshRestoreLocalCoordinates(cm, &xs));
      PetscCall(ErmMeshProlongDisplacement(lev[j - 1], nc, par[j], dc, df));
      PetscCall(ErmMeshGetLocalCoordinates(lev[j - 1], &xs));
      for (PetscInt i = 0; i < 3 * nf; i++) xf[i] = xs[i] + df[i];
      PetscCall(ErmMeshRestoreLocalCoordinates(lev[j - 1], &xs));
      {
        /* the coarse mesh's own deformation, piecewise linear, for the vertices it reaches: vertex
           by vertex, the displacements (many edge lengths, in turning directions) sheared the fine
           mesh (Schwarz P level 4: 0.8-degree corners, and 9 cycles after) */
        PetscReal angle, hc;
        PetscInt  face, nmapped;
        PetscCall(ErmRelaxWorstFace(lev[j], xin[j], &angle, &face, NULL, &hc));
        PetscCall(ErmMeshProlongMap(lev[j - 1], nc, par[j], lev[j], xin[j], dc, 2 * hc, 16, xf, &nmapped));
        PetscCall(ErmRelaxWorstFace(lev[j - 1], xf, &angle, &face, NULL, NULL));
        PetscCall(PetscInfo(NULL, "multilevel: prolongated to %" PetscInt_FMT " vertices (%" PetscInt_FMT " mapped): smallest corner %g degrees\n", nf, nmapped, (double)(angle * 180 / PETSC_PI)));
      }
      {
        /* a finer coarse level starts from the prolongation; the input only once every level converged */
        Vec        X;
        PetscReal *xa;
        PetscCall(ErmMeshGetCoordinates(lev[j - 1], &Xc));
        PetscCall(VecDuplicate(Xc, &X));
        PetscCall(VecGetArray(X, &xa));
        PetscCall(PetscArraycpy(xa, xf, 3 * nf));
        PetscCall(VecRestoreArray(X, &xa));
        PetscCall(ErmMeshSetCoordinates(lev[j - 1], X));
        PetscCall(VecDestroy(&X));
      }
    }
    PetscCall(ErmRelaxDestroy(&s));
    PetscCall(PetscFree3(dc, df, xf));
  }
  for (PetscInt j = 0; j <= nl; j++) {
    PetscCall(ErmMeshDestroy(&lev[j]));
    PetscCall(PetscFree(par[j]));
    PetscCall(PetscFree(xin[j]));
  }
  res->ok     = ok;
  res->nl     = nl;
  res->cycles = cycles;
  res->its    = its;
  res->sig    = (PetscInt)ErmRelaxInterrupted;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* On several ranks the chain runs on rank 0 alone, on the input gathered there onto
   PETSC_COMM_SELF in its serial order (ErmMeshGatherSerial), so it takes exactly the serial run's
   steps; the others wait for its result without spinning (the coarse levels are small). */
static PetscErrorCode ErmRelaxMultilevelChainOnRoot(ErmRelax r, ErmMesh *whole, ErmMLResult *res)
{
  MPI_Comm    comm = r->mesh->comm;
  PetscMPIInt rank;
  ErmMesh     self;
  MPI_Request req;
  int         done = 0;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCall(ErmMeshGatherSerial(r->mesh, PETSC_FALSE, whole));
  PetscCall(ErmMeshGatherSerial(r->mesh, PETSC_TRUE, &self));
  if (rank == 0) res->ierr = (PetscInt)ErmRelaxMultilevelChain(r, self, res);
  PetscCallMPI(MPI_Ibcast(res, (PetscMPIInt)(sizeof(*res) / sizeof(PetscInt)), MPIU_INT, 0, comm, &req));
  while (!done) {
    PetscCallMPI(MPI_Test(&req, &done, MPI_STATUS_IGNORE));
    if (!done) (void)usleep(1000);
  }
  if (res->ierr) {
    /* raised on every rank, with rank 0's message and code (the exit code follows the code) */
    char msg[PETSC_MAX_PATH_LEN] = "";
    if (rank == 0) {
      const char *text;
      char       *specific = NULL;
      PetscCall(PetscErrorMessage((PetscErrorCode)res->ierr, &text, &specific));
      PetscCall(PetscStrncpy(msg, specific && specific[0] ? specific : text, sizeof(msg)));
    }
    PetscCallMPI(MPI_Bcast(msg, sizeof(msg), MPI_CHAR, 0, comm));
    SETERRQ(comm, (PetscErrorCode)res->ierr, "%s (the multilevel start's coarse levels, on rank 0)", msg);
  }
  if (res->ok && res->nl) {
    /* the prolongation into the gathered input, which rank 0 holds whole */
    Vec          Xw, X;
    PetscScalar *xw;
    PetscCall(ErmMeshGetCoordinates(*whole, &Xw));
    PetscCall(VecDuplicate(Xw, &X));
    PetscCall(VecGetArray(X, &xw));
    if (rank == 0) {
      const PetscReal *xs;
      PetscCall(ErmMeshGetLocalCoordinates(self, &xs));
      PetscCall(PetscArraycpy(xw, xs, 3 * self->nv));
      PetscCall(ErmMeshRestoreLocalCoordinates(self, &xs));
    }
    PetscCall(VecRestoreArray(X, &xw));
    PetscCall(ErmMeshSetCoordinates(*whole, X));
    PetscCall(VecDestroy(&X));
  }
  PetscCall(ErmMeshDestroy(&self));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxMultilevelStart(ErmRelax r)
{
  ErmMLResult    res = {0, 0, 0, 0, 0, 0};
  ErmMesh        input, out, orig;
  PetscBool      applies;
  char           why[256];
  PetscLogDouble t0, t1;
  MPI_Comm       comm = r->mesh->comm;
  PetscMPIInt    size, rank;

  PetscFunctionBeginUser;
  if (r->nested) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCall(ErmRelaxMultilevelApplies(r, &applies, why, sizeof(why)));
  if (!applies) {
    if (rank == 0) PetscCall(PetscInfo(NULL, "multilevel start off: %s\n", why));
    if (r->multilevel == ERM_RELAX_MULTILEVEL_ON && !r->quiet) PetscCall(PetscPrintf(comm, "relax: the multilevel start does not apply: %s\n", why));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(PetscTime(&t0));
  orig = r->mesh; /* rank 0's energy lets go of it while it holds the coarse levels */
  PetscCall(PetscObjectReference((PetscObject)orig));
  if (size == 1) {
    input = r->mesh;
    PetscCall(PetscObjectReference((PetscObject)input));
    PetscCall(ErmRelaxMultilevelChain(r, input, &res));
  } else PetscCall(ErmRelaxMultilevelChainOnRoot(r, &input, &res));
  if (res.sig) ErmRelaxInterrupted = (sig_atomic_t)PetscMax((PetscInt)ErmRelaxInterrupted, res.sig); /* the input's first cycle acts on it */
  if (res.ok && res.nl && r->regularise.smooth > 0) {
    /* the normal gauge never moves a vertex along the surface, so the input keeps the distribution
       the map gave it: smoothed, as the coarse path smooths each refined mesh (Schwarz P level 4:
       area error 1.09e-3 without, against the coarse path's 4.32e-4) */
    ErmRemeshStats st;
    PetscCall(ErmMeshRemesh(input, &r->regularise, &out, &st));
    if (rank == 0) PetscCall(PetscInfo(NULL, "multilevel: the input regularised: smallest corner %g -> %g degrees, %" PetscInt_FMT " flips\n", (double)st.min_angle_before, (double)st.min_angle_after, st.flips));
  } else {
    out = input;
    PetscCall(PetscObjectReference((PetscObject)out));
  }
  PetscCall(ErmMeshDestroy(&input));
  if (size > 1) {
    if (res.ok && res.nl) PetscCall(ErmMeshDistribute(&out)); /* the partition a parallel remesh gives */
    else {
      PetscCall(ErmMeshDestroy(&out)); /* the input as it was */
      out = orig;
      PetscCall(PetscObjectReference((PetscObject)out));
    }
  }
  PetscCall(ErmEnergySetMesh(r->energy, out));
  r->mesh = out;
  PetscCall(ErmMeshDestroy(&out));
  PetscCall(ErmMeshDestroy(&orig));
  PetscCall(ErmEnergySetUp(r->energy));
  PetscCall(PetscTime(&t1));
  r->ml_levels = res.ok ? res.nl : 0;
  /* the input keeps its vertices (flips and smoothing between its cycles, no splits or collapses):
     its resolution is the one asked for (Schwarz P level 4: the remesh after a failed line search
     split 31 edges) */
  if (r->ml_levels) r->remesh_params = r->regularise;
  if (!r->quiet && res.nl) PetscCall(PetscPrintf(comm, "relax: multilevel start%s: %" PetscInt_FMT " coarse levels, %" PetscInt_FMT " cycles, %" PetscInt_FMT " iterations, %.3g s\n", res.ok ? "" : " (abandoned)", res.nl, res.cycles, res.its, (double)(t1 - t0)));
  PetscFunctionReturn(PETSC_SUCCESS);
}
