/* flat: a periodic sheet z = 0 in a cubic cell of side L, periodic in x, y AND z (so the sheet
   meets its own image at distance L along its normal). Level N: a 2^N x 2^N grid of squares of
   side h = L/2^N, each cut by the same diagonal (a structured right-isosceles mesh), 4^N vertices,
   2 4^N faces, chi = 0, no free edges. Faces across x = L or y = L use lattice offsets. */
#include "surfaceimpl.h"

PetscErrorCode ErmSurfaceResolve_Flat(MPI_Comm comm, ErmSurfaceParams *p)
{
  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceResolveCell(comm, "flat", 2, p));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSurfaceCreate_Flat(MPI_Comm comm, const ErmSurfaceParams *given, ErmMesh *mesh)
{
  ErmSurfaceParams p = *given;
  PetscReal        L[3];
  const PetscBool  per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_TRUE};
  PetscReal       *x  = NULL;
  PetscInt        *fv = NULL, nv = 0, nf = 0, n;
  ErmOffset       *fo = NULL;
  PetscMPIInt      rank;

  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceResolve_Flat(comm, &p));
  n    = (PetscInt)1 << p.refine;
  L[0] = L[1] = L[2] = p.length;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    const PetscReal h = p.length / n;
    nv = n * n;
    nf = 2 * n * n;
    PetscCall(PetscCalloc3(3 * nv, &x, 3 * nf, &fv, 9 * nf, &fo));
    for (PetscInt j = 0; j < n; j++)
      for (PetscInt i = 0; i < n; i++) {
        x[3 * (j * n + i)]     = i * h;
        x[3 * (j * n + i) + 1] = j * h;
        x[3 * (j * n + i) + 2] = 0;
      }
    ErmPeriodicGridFaces(n, fv, fo);
  }
  PetscCall(ErmMeshCreateFromArrays(comm, L, per, nv, x, NULL, nf, fv, fo, 0, NULL, NULL, mesh));
  PetscCall(PetscFree3(x, fv, fo));
  PetscFunctionReturn(PETSC_SUCCESS);
}
