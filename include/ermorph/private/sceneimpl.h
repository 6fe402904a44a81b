/* Internal layout of ErmScene. Library code only. */
#ifndef ERMORPH_SCENEIMPL_H
#define ERMORPH_SCENEIMPL_H

#include <ermorph/private/meshimpl.h>

struct _p_ErmScene {
  MPI_Comm  comm;
  ErmMesh   mesh;
  ErmEnergy energy;
  ErmRelax  relax;
  ErmRenormalization renorm; /* what ErmEnergyRenormalize did to the energy's couplings */
  ErmStability stability;                  /* -stability (src/stability); NULL when not asked for */
  PetscBool    stability_run, stability_only; /* -stability, -stability_only (= -eval_only -stability) */
  int          late_signal;                   /* SIGINT/SIGTERM noted after the relaxation (evaluation, -stability) */
  PetscBool    quiet;                         /* ErmSceneSetQuiet: no energy / wrote lines */
  PetscBool    fluct_hessian;                 /* -fluctuations hessian: f adds the Hessian's harmonic free energy */

  /* evaluation mode: energy and gradient (and Hessian) on the mesh as loaded */
  PetscBool eval_only, eval_hessian, hessian_fd, eval_fresh;
  PetscInt  eval_repeat;
  PetscReal t_energy_gradient, t_hessian; /* medians over the repeats */
  PetscReal c_energy_gradient, c_hessian; /* the same in process CPU seconds (a loaded machine) */
  PetscReal gnorm;

  /* where the mesh comes from */
  char mesh_file[PETSC_MAX_PATH_LEN];
  char restart[PETSC_MAX_PATH_LEN];
  PetscBool     has_resume; /* the -restart checkpoint holds a relaxation's state */
  ErmRelaxState resume;
  char surface[64];
  char phase[64]; /* -phase NAME (empty: none) */

  /* outputs (empty: not written) */
  char summary[PETSC_MAX_PATH_LEN];
  char vtu[PETSC_MAX_PATH_LEN];
  char checkpoint[PETSC_MAX_PATH_LEN];
  char mesh_out[PETSC_MAX_PATH_LEN];

  PetscLogDouble t_start;
  PetscLogStage  stage_setup, stage_eval, stage_output;
};

/* Summary JSON (DESIGN.md, "Outputs"); written by rank 0, atomically. */
PETSC_INTERN PetscErrorCode ErmSceneWriteSummary(ErmScene, const char path[]);
/* The options database as newline-separated "-name value" lines (for checkpoints). */
PETSC_INTERN PetscErrorCode ErmSceneGetParameterString(ErmScene, char **);

#endif
