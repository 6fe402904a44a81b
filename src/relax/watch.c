/* Watching a relaxation (docs/relax.md, "Watching a run").

   A line per cycle: level, vertices, E, |g| against TAO's goal, the largest move, how the cycle
   ended, and the remaining time of the refinement chain. That estimate is the measured cost per
   vertex of the last finished level times the vertex counts of the levels left (1-to-4
   refinement: V' = V + E + S, E' = 2E + 3F, F' = 4F, S' = 2S), less the time the current level
   has run; before a level has finished nothing supports an estimate and the line says "ETA
   unknown". Inside a TAO solve a line at most every -relax_progress_interval seconds. All lines go
   through PetscPrintf on the mesh's communicator (rank 0). */
#include "relaximpl.h"

PetscErrorCode ErmRelaxWatchSetFromOptions(MPI_Comm comm, PetscBool quiet, ErmRelaxWatch *w)
{
  PetscBool set;

  PetscFunctionBeginUser;
  w->quiet    = quiet;
  w->interval = 10; /* a 10-minute level-6 run: about 60 lines, one per TAO iteration at most */
  PetscOptionsBegin(comm, NULL, "Relaxation: progress and time series", "ErmRelax");
  PetscCall(PetscOptionsReal("-relax_progress_interval", "Seconds between progress lines inside a TAO solve (0: every iteration; negative: none); -relax_quiet hides them", "ErmRelaxSolve", w->interval, &w->interval, NULL));
  PetscCall(PetscOptionsString("-vtu_series", "Write one VTU per relaxation cycle (and the final mesh) into this folder, with a ParaView collection relax.pvd", "ErmVTUSeriesAppend", w->series_dir, w->series_dir, sizeof(w->series_dir), &set));
  PetscOptionsEnd();
  PetscCall(ErmVTUSeriesDestroy(&w->series));
  if (set) PetscCheck(w->series_dir[0], comm, PETSC_ERR_ARG_WRONG, "-vtu_series needs a folder name");
  /* made (or refused) now, not after a long run */
  if (w->series_dir[0]) PetscCall(ErmVTUSeriesCreate(comm, w->series_dir, "relax", &w->series));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static void ErmRelaxWatchCounts(ErmRelaxWatch *w, ErmMesh m)
{
  w->nv = m->nv_global;
  w->ne = m->ne_global;
  w->nf = m->nf_global;
  w->ns = m->ns_global;
}

PetscErrorCode ErmRelaxWatchBegin(ErmRelaxWatch *w, ErmMesh m, PetscInt level, PetscInt refine_levels)
{
  PetscFunctionBeginUser;
  w->level         = level;
  w->refine_levels = refine_levels;
  w->cost          = -1;
  w->n             = 0;
  w->series_stale  = PETSC_TRUE;
  ErmRelaxWatchCounts(w, m);
  PetscCall(PetscTime(&w->t_level));
  w->t_cycle = w->t_level;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxWatchCycleBegin(ErmRelaxWatch *w)
{
  PetscFunctionBeginUser;
  PetscCall(ErmProgressStart(&w->progress, w->interval));
  w->t_cycle = w->progress.start;
  w->gnorm0  = 0;
  w->goal    = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The remaining time of the chain at time t (see the top of the file). */
static void ErmRelaxWatchETA(const ErmRelaxWatch *w, PetscLogDouble t, char buf[], size_t len)
{
  PetscReal nv = w->nv, ne = w->ne, nf = w->nf, ns = w->ns, later = 0, here;
  char      d[64];

  if (w->cost < 0) {
    (void)snprintf(buf, len, "ETA unknown");
    return;
  }
  for (PetscInt l = w->level + 1; l <= w->refine_levels; l++) {
    nv += ne + ns;
    ne = 2 * ne + 3 * nf;
    nf *= 4;
    ns *= 2;
    later += w->cost * nv;
  }
  here = w->cost * w->nv - (t - w->t_level);
  if (here >= 0) {
    ErmProgressFormatETA(here + later, buf, len);
    return;
  }
  /* this level has already taken longer than the last one predicts: only a lower bound is known */
  ErmProgressFormatDuration(later, d, sizeof(d));
  if (w->level < w->refine_levels) (void)snprintf(buf, len, "ETA > %s (level %d past its estimate)", d, (int)w->level);
  else (void)snprintf(buf, len, "ETA unknown (past the estimate)");
}

PetscErrorCode ErmRelaxWatchTao(ErmRelaxWatch *w, Tao tao, PetscInt cycle)
{
  PetscInt       it;
  PetscReal      f, gnorm, gatol, grtol, gttol;
  PetscBool      due;
  PetscLogDouble t;
  char           eta[128], took[64];

  PetscFunctionBeginUser;
  PetscCall(TaoGetSolutionStatus(tao, &it, &f, &gnorm, NULL, NULL, NULL));
  PetscCall(TaoGetTolerances(tao, &gatol, &grtol, &gttol));
  if (it == 0) w->gnorm0 = gnorm;
  w->goal = PetscMax(gatol, PetscMax(grtol * PetscAbsReal(f), gttol * w->gnorm0));
  if (w->quiet || it == 0) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmProgressDue(&w->progress, PETSC_FALSE, &due));
  if (!due) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscTime(&t));
  ErmRelaxWatchETA(w, t, eta, sizeof(eta));
  ErmProgressFormatDuration(t - w->t_cycle, took, sizeof(took));
  PetscCall(PetscPrintf(PetscObjectComm((PetscObject)tao), "relax cycle %2" PetscInt_FMT " level %" PetscInt_FMT "/%" PetscInt_FMT ": iteration %" PetscInt_FMT ", E %.12g, |g| %.3e (%.3g x goal), %s into the cycle; %s\n", cycle, w->level, w->refine_levels, it, (double)f, (double)gnorm, (double)(w->goal > 0 ? gnorm / w->goal : 0), took, eta));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A dataset of the series with its cycle (for the final mesh: the last one run) and level as field data. */
static PetscErrorCode ErmRelaxWatchAppend(ErmRelaxWatch *w, ErmMesh m, PetscReal time, PetscInt cycle, const char file[])
{
  static const char *const names[] = {"cycle", "level"};
  const PetscInt           tags[]  = {cycle, w->level};
  PetscErrorCode           ierr;

  PetscFunctionBeginUser;
  /* a degenerate mesh (NaN normals) is no reason to end the run with an error: the verdict says it */
  PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
  ierr = ErmVTUSeriesAppend(w->series, m, time, file, 2, names, tags);
  PetscCall(PetscPopErrorHandler());
  if (ierr == PETSC_ERR_FP) PetscCall(PetscPrintf(m->comm, "relax: %s not written to the VTU series: the mesh has non-finite values\n", file));
  else PetscCall(ierr);
  w->series_stale = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxWatchCycleEnd(ErmRelaxWatch *w, ErmMesh m, ErmRelaxCycleRecord *c, const char reason[])
{
  PetscLogDouble t;

  PetscFunctionBeginUser;
  PetscCall(PetscTime(&t));
  c->level    = w->level;
  c->vertices = m->nv_global;
  c->faces    = m->nf_global;
  c->goal     = w->goal;
  c->seconds  = t - w->t_cycle;
  if (w->n == w->alloc) {
    w->alloc = PetscMax(16, 2 * w->alloc);
    PetscCall(PetscRealloc(w->alloc * sizeof(*w->history), &w->history));
  }
  w->history[w->n++] = *c;
  if (!w->quiet) {
    char eta[128], took[64];
    ErmRelaxWatchETA(w, t, eta, sizeof(eta));
    ErmProgressFormatDuration(c->seconds, took, sizeof(took));
    PetscCall(PetscPrintf(m->comm, "relax cycle %2" PetscInt_FMT " level %" PetscInt_FMT "/%" PetscInt_FMT ": %" PetscInt_FMT " vertices, E %.12g, |g| %.3e (%.3g x goal), displacement %.3e, %s, %s; %s\n", c->cycle, c->level, w->refine_levels, c->vertices, (double)c->energy, (double)c->gnorm, (double)(c->goal > 0 ? c->gnorm / c->goal : 0), (double)c->displacement, reason, took, eta));
  }
  if (w->series) {
    char file[64];
    PetscCall(PetscSNPrintf(file, sizeof(file), "cycle_%04d_level_%d.vtu", (int)c->cycle, (int)c->level));
    PetscCall(ErmRelaxWatchAppend(w, m, (PetscReal)c->cycle, c->cycle, file));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxWatchMeshChanged(ErmRelaxWatch *w)
{
  PetscFunctionBeginUser;
  w->series_stale = PETSC_TRUE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxWatchLevel(ErmRelaxWatch *w, ErmMesh oldmesh, ErmMesh newmesh)
{
  PetscLogDouble t;

  PetscFunctionBeginUser;
  PetscCall(PetscTime(&t));
  w->cost = (t - w->t_level) / PetscMax(oldmesh->nv_global, 1);
  w->t_level = t;
  w->level++;
  ErmRelaxWatchCounts(w, newmesh);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxWatchEnd(ErmRelaxWatch *w, ErmMesh m, PetscInt cycles)
{
  char file[64];

  PetscFunctionBeginUser;
  if (!w->series || !w->series_stale) PetscFunctionReturn(PETSC_SUCCESS);
  /* refined (or regularised) after the last cycle: between that cycle and the next that never ran */
  PetscCall(PetscSNPrintf(file, sizeof(file), "final_level_%d.vtu", (int)w->level));
  PetscCall(ErmRelaxWatchAppend(w, m, (PetscReal)cycles + 0.5, cycles, file));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxWatchDestroy(ErmRelaxWatch *w)
{
  PetscFunctionBeginUser;
  PetscCall(ErmVTUSeriesDestroy(&w->series));
  PetscCall(PetscFree(w->history));
  w->n = w->alloc = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}
