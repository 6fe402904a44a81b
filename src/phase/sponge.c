/* sponge: the plumber's nightmare. The schwarzp validation surface (docs/surfaces.md: the
   Petrie-Coxeter polyhedron {4,6|4}, 48 faces at level 0, area 3 lambda^2, volume fraction 1/2
   exactly) in a cubic cell of edge lambda, refined flat; relaxing it at volume fraction 1/2
   gives Schwarz P (area 2.345103 lambda^2). Genus 3 per cell: chi = -4, no free edges. */
#include "phaseimpl.h"

PetscErrorCode ErmPhaseCreate_Sponge(MPI_Comm comm, PetscInt refine, ErmMesh *mesh, ErmPhaseTopology *want)
{
  PetscReal        L[3] = {1, 1, 1};
  ErmSurfaceParams p;

  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, NULL, "Phase sponge: plumber's nightmare (Schwarz P)", "ErmPhaseCreate");
  PetscCall(ErmPhaseOptionsCellSize(PetscOptionsObject, comm, "sponge", PETSC_FALSE, L));
  PetscOptionsEnd();
  PetscCall(ErmSurfaceParamsDefault(&p));
  p.refine = refine;
  p.length = L[0];
  PetscCall(ErmSurfaceCreate(comm, "schwarzp", &p, mesh));
  want->chi        = -4;
  want->free_edges = want->loops = want->segments = want->junctions = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}
