/* nematic: the tubule nematic. Straight tubules along z on a hexagonal lattice of spacing a, in
   the orthorhombic cell a x sqrt(3) a x l (two tubules per cell, at (a/4, sqrt(3) a/4) and
   (3a/4, 3 sqrt(3) a/4)), each closed on itself through the periodic cell in z. No faces: chi = 0,
   no free edges, no junctions; 4 segments per tubule at level 0, 4 2^N at level N. The energy per
   cell is Gamma * 2 l exactly. */
#include "phaseimpl.h"

PetscErrorCode ErmPhaseCreate_Nematic(MPI_Comm comm, PetscInt refine, ErmMesh *mesh, ErmPhaseTopology *want)
{
  PetscReal       a = 1, len = -1, L[3];
  const PetscBool per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_TRUE};
  const PetscInt  nseg   = 4;
  PetscReal      *x      = NULL;
  PetscInt       *sv     = NULL, nv = 0, ns = 0;
  ErmOffset      *so     = NULL;
  PetscMPIInt     rank;

  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, NULL, "Phase nematic: hexagonally packed straight tubules", "ErmPhaseCreate");
  PetscCall(PetscOptionsReal("-nematic_spacing", "nematic: distance a between neighbouring tubules (hexagonal lattice)", "ErmPhaseCreate", a, &a, NULL));
  PetscCall(PetscOptionsReal("-nematic_length", "nematic: period l of the cell along the tubules (default: the spacing)", "ErmPhaseCreate", len, &len, NULL));
  PetscOptionsEnd();
  PetscCall(ErmPhaseCheckPositive(comm, "-nematic_spacing", a));
  if (len < 0) len = a;
  PetscCall(ErmPhaseCheckPositive(comm, "-nematic_length", len));
  L[0] = a;
  L[1] = PetscSqrtReal(3.0) * a;
  L[2] = len;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    const PetscReal cx[2] = {0.25 * L[0], 0.75 * L[0]}, cy[2] = {0.25 * L[1], 0.75 * L[1]};
    nv = ns = 2 * nseg;
    PetscCall(PetscCalloc3(3 * nv, &x, 2 * ns, &sv, 6 * ns, &so));
    for (PetscInt t = 0; t < 2; t++)
      for (PetscInt k = 0; k < nseg; k++) {
        const PetscInt v = t * nseg + k;
        x[3 * v]         = cx[t];
        x[3 * v + 1]     = cy[t];
        x[3 * v + 2]     = (k + 0.5) * len / nseg;
        sv[2 * v]        = v;
        sv[2 * v + 1]    = t * nseg + (k + 1) % nseg;
        so[6 * v + 5]    = (ErmOffset)(k == nseg - 1); /* the last segment closes through z */
      }
  }
  PetscCall(ErmMeshCreateFromArrays(comm, L, per, nv, x, NULL, 0, NULL, NULL, ns, sv, so, mesh));
  PetscCall(PetscFree3(x, sv, so));
  PetscCall(ErmPhaseRefine(mesh, refine, NULL, NULL));
  want->chi = want->free_edges = want->loops = want->junctions = 0;
  want->segments                                              = 2 * nseg * ((PetscInt)1 << refine);
  PetscFunctionReturn(PETSC_SUCCESS);
}
