/* flat: flat lamellae (FL). One periodic sheet z = lambda_perp / 2 per orthorhombic cell
   lambda_par x lambda_par x lambda_perp, periodic in x, y, z, so the stack is made by periodicity
   in z and each sheet sees its images at delta = lambda_perp. Level 0: a 4 x 4 grid of squares,
   each cut along the same diagonal (32 faces); level N: N 1-to-4 splits (exactly flat, no
   projection). A torus: chi = 0, no free edges. */
#include "phaseimpl.h"
#include <ermorph/private/meshimpl.h> /* ErmPeriodicGridFaces */

PetscErrorCode ErmPhaseCreate_Flat(MPI_Comm comm, PetscInt refine, ErmMesh *mesh, ErmPhaseTopology *want)
{
  PetscReal       lpar = 1, lperp = 0.5, L[3];
  const PetscBool per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_TRUE};
  const PetscInt  n      = 4;
  PetscReal      *x      = NULL;
  PetscInt       *fv     = NULL, nv = 0, nf = 0;
  ErmOffset      *fo     = NULL;
  PetscMPIInt     rank;

  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, NULL, "Phase flat: flat lamellae", "ErmPhaseCreate");
  PetscCall(PetscOptionsReal("-cell_parallel", "flat: lateral cell size lambda_par (Lx = Ly)", "ErmPhaseCreate", lpar, &lpar, NULL));
  PetscCall(PetscOptionsReal("-cell_perp", "flat: layer spacing lambda_perp (Lz), the distance d to the next sheet", "ErmPhaseCreate", lperp, &lperp, NULL));
  PetscOptionsEnd();
  PetscCall(ErmPhaseCheckPositive(comm, "-cell_parallel", lpar));
  PetscCall(ErmPhaseCheckPositive(comm, "-cell_perp", lperp));
  L[0] = L[1] = lpar;
  L[2]        = lperp;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    nv = n * n;
    nf = 2 * n * n;
    PetscCall(PetscCalloc3(3 * nv, &x, 3 * nf, &fv, 9 * nf, &fo));
    for (PetscInt j = 0; j < n; j++)
      for (PetscInt i = 0; i < n; i++) {
        x[3 * (j * n + i)]     = (i + 0.5) * lpar / n;
        x[3 * (j * n + i) + 1] = (j + 0.5) * lpar / n;
        x[3 * (j * n + i) + 2] = 0.5 * lperp;
      }
    ErmPeriodicGridFaces(n, fv, fo);
  }
  PetscCall(ErmMeshCreateFromArrays(comm, L, per, nv, x, NULL, nf, fv, fo, 0, NULL, NULL, mesh));
  PetscCall(PetscFree3(x, fv, fo));
  PetscCall(ErmPhaseRefine(mesh, refine, NULL, NULL));
  want->chi = want->free_edges = want->loops = want->segments = want->junctions = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}
