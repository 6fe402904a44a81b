/* Internal helpers shared by the phase generators (src/phase/). */
#ifndef ERMORPH_PHASEIMPL_H
#define ERMORPH_PHASEIMPL_H

#include <ermorph/private/sysimpl.h>

/* PETSc 3.18 has no PetscRoundReal */
static inline PetscReal ErmPhaseRound(PetscReal a) { return PetscFloorReal(a + 0.5); }

#define ERM_PHASE_DECLARE(N) PETSC_INTERN PetscErrorCode ErmPhaseCreate_##N(MPI_Comm, PetscInt, ErmMesh *, ErmPhaseTopology *)
ERM_PHASE_DECLARE(Flat);
ERM_PHASE_DECLARE(Helicoid);
ERM_PHASE_DECLARE(Sponge);
ERM_PHASE_DECLARE(Droplet);
ERM_PHASE_DECLARE(Nematic);
ERM_PHASE_DECLARE(Yjunction);
ERM_PHASE_DECLARE(Saddle);

/* Called on every vertex a refinement added (flags: ErmVertexFlag, x: its 3 coordinates). */
typedef void (*ErmPhaseProjectFn)(void *ctx, uint8_t flags, PetscScalar x[3]);

/* refine 1-to-4 splits (ErmMeshRefine), each followed by project (may be NULL) on the new vertices. */
PETSC_INTERN PetscErrorCode ErmPhaseRefine(ErmMesh *, PetscInt refine, ErmPhaseProjectFn project, void *ctx);
PETSC_INTERN PetscErrorCode ErmPhaseCheckPositive(MPI_Comm, const char opt[], PetscReal);
/* Inside PetscOptionsBegin/End: -cell_size (one value, or three where allow3). */
PETSC_INTERN PetscErrorCode ErmPhaseOptionsCellSize(PetscOptionItems *, MPI_Comm, const char phase[], PetscBool allow3, PetscReal L[3]);

#endif
