/* Internals shared by the relaxation's files (src/relax). Library only. */
#ifndef ERMORPH_RELAXIMPL_H
#define ERMORPH_RELAXIMPL_H

#include <ermorph/private/meshimpl.h>
#include <petsctao.h>

/* Smallest corner angle (radians) over all faces, the face that has it, the largest edge-length
   ratio of a face and the mean face-edge length (aspect, hmean may be NULL). Collective. */
PETSC_INTERN PetscErrorCode ErmRelaxWorstFace(ErmMesh, const PetscReal *x, PetscReal *angle, PetscInt *face, PetscReal *aspect, PetscReal *hmean);

/* What a user watching a long run sees (src/relax/watch.c, docs/relax.md "Watching a run"): a line
   per cycle with the chain's remaining time, rate-limited lines inside a TAO solve
   (-relax_progress_interval), the cycle history for the summary, and -vtu_series DIR. */
typedef struct {
  PetscBool            quiet;    /* -relax_quiet: no lines */
  PetscReal            interval; /* -relax_progress_interval: seconds between lines inside a solve */
  char                 series_dir[PETSC_MAX_PATH_LEN];
  ErmVTUSeries         series;
  PetscBool            series_stale; /* the mesh changed since the last dataset of the series */
  ErmProgress          progress;
  PetscLogDouble       t_cycle, t_level;             /* starts of the current cycle and level */
  PetscInt             level, refine_levels;         /* the current level and the chain's last */
  PetscInt             nv, ne, nf, ns;               /* the current level's counts at its start */
  PetscReal            cost;                         /* seconds per vertex of the last finished level (< 0: none yet) */
  PetscReal            gnorm0, goal;                 /* the cycle's first |g| and TAO's |g| goal */
  PetscInt             n, alloc;
  ErmRelaxCycleRecord *history;
} ErmRelaxWatch;
PETSC_INTERN PetscErrorCode ErmRelaxWatchSetFromOptions(MPI_Comm, PetscBool quiet, ErmRelaxWatch *);
PETSC_INTERN PetscErrorCode ErmRelaxWatchBegin(ErmRelaxWatch *, ErmMesh, PetscInt level, PetscInt refine_levels);
PETSC_INTERN PetscErrorCode ErmRelaxWatchCycleBegin(ErmRelaxWatch *);
/* From the TAO monitor: the goal, and a progress line when one is due. */
PETSC_INTERN PetscErrorCode ErmRelaxWatchTao(ErmRelaxWatch *, Tao, PetscInt cycle);
/* After a cycle, the mesh at its end: the cycle line, the history, the series' dataset. */
PETSC_INTERN PetscErrorCode ErmRelaxWatchCycleEnd(ErmRelaxWatch *, ErmMesh, ErmRelaxCycleRecord *, const char reason[]);
PETSC_INTERN PetscErrorCode ErmRelaxWatchMeshChanged(ErmRelaxWatch *);
/* A refinement made newmesh, the start of the next level. */
PETSC_INTERN PetscErrorCode ErmRelaxWatchLevel(ErmRelaxWatch *, ErmMesh oldmesh, ErmMesh newmesh);
/* The final mesh joins the series when it differs from the last cycle's. */
PETSC_INTERN PetscErrorCode ErmRelaxWatchEnd(ErmRelaxWatch *, ErmMesh, PetscInt cycles);
PETSC_INTERN PetscErrorCode ErmRelaxWatchDestroy(ErmRelaxWatch *);

#endif
