/* What the surface generators and their registry share (src/mesh/surfaces only). */
#ifndef ERMORPH_SURFACEIMPL_H
#define ERMORPH_SURFACEIMPL_H

#include <ermorph/private/meshimpl.h>

/* PETSc 3.18 has no PetscRoundReal */
static inline PetscReal ErmRound(PetscReal a)
{
  return PetscFloorReal(a + 0.5);
}

#define ERM_SURFACE_DECLARE(N)                                                                     \
  PETSC_INTERN PetscErrorCode ErmSurfaceCreate_##N(MPI_Comm, const ErmSurfaceParams *, ErmMesh *); \
  PETSC_INTERN PetscErrorCode ErmSurfaceResolve_##N(MPI_Comm, ErmSurfaceParams *)
ERM_SURFACE_DECLARE(Sphere);
ERM_SURFACE_DECLARE(Cylinder);
ERM_SURFACE_DECLARE(Torus);
ERM_SURFACE_DECLARE(Flat);
ERM_SURFACE_DECLARE(SchwarzP);
ERM_SURFACE_DECLARE(Helicoid);

/* Error unless the mesh of nf0 faces at level 0, times 4 per refinement level, is within the limit. */
PETSC_INTERN PetscErrorCode ErmSurfaceCheckFaceCount(MPI_Comm, const char name[], PetscInt refine, PetscReal nf0);
/* The defaults of a surface given by its cubic cell alone (edge length, default 1). */
PETSC_INTERN PetscErrorCode ErmSurfaceResolveCell(MPI_Comm, const char name[], PetscReal nf0, ErmSurfaceParams *);

#endif
