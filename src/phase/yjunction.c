/* yjunction: tubules meeting at 3-way junctions on small flat triangular patches.

   Cubic cell of edge lambda with two patches, A at lambda (1/4, 1/4, 1/4) and B = A + (lambda/3)
   (1, 1, 1), both flat equilateral triangles of side s (-patch_size) normal to (1, 1, 1). Three
   straight tubules leave A, one from each corner, to the facing corner of B's images:
       w_1 = (lambda/3)(1, 1, -2),  w_2 = (lambda/3)(1, -2, 1),  w_3 = (lambda/3)(-2, 1, 1)
   (B - A minus lambda e_z, e_y, e_x). The w_j lie in the patch plane at 120 degrees, so by symmetry
   every junction is in force balance at the start: this is the honeycomb net of the (111) planes,
   stacked by the cubic periodicity (the layers are not joined to each other). Each patch corner is
   a junction: a free-edge vertex of the patch where one tubule ends.

   Level 0: one face per patch, two segments per tubule. Level N: N ErmMeshRefine splits (flat
   and straight, no projection). Topology per cell: two discs, chi = 2, 2 boundary loops of
   3 2^N free edges each, 3 tubules of 2^(N+1) segments, 6 junctions. */
#include "phaseimpl.h"

PetscErrorCode ErmPhaseCreate_Yjunction(MPI_Comm comm, PetscInt refine, ErmMesh *mesh, ErmPhaseTopology *want)
{
  PetscReal       L[3] = {1, 1, 1}, s = -1;
  const PetscBool per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_TRUE};
  PetscReal       x[3 * 9];
  PetscInt        fv[6], sv[12], nv = 0, nf = 0, ns = 0;
  ErmOffset       fo[18], so[36];
  PetscMPIInt     rank;

  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, NULL, "Phase yjunction: tubules with 3-way junctions on flat triangular patches", "ErmPhaseCreate");
  PetscCall(ErmPhaseOptionsCellSize(PetscOptionsObject, comm, "yjunction", PETSC_FALSE, L));
  PetscCall(PetscOptionsReal("-patch_size", "yjunction: side of the triangular patches (default 0.2 lambda); saddle: half-diagonal a of the square saddle patches (default 0.3 of the patch pitch: min(Lx, Ly), or min(Lx, Ly)/2 for -saddle_net burgers)", "ErmPhaseCreate", s, &s, NULL));
  PetscOptionsEnd();
  if (s < 0) s = 0.2 * L[0];
  PetscCall(ErmPhaseCheckPositive(comm, "-patch_size", s));
  PetscCheck(s < 0.6 * L[0], comm, PETSC_ERR_ARG_OUTOFRANGE, "-patch_size %g is too large for the cell %g: the tubules (length 0.816 lambda - 1.15 s) would vanish; use at most 0.6 lambda", (double)s, (double)L[0]);
  PetscCall(PetscMemzero(fo, sizeof(fo)));
  PetscCall(PetscMemzero(so, sizeof(so)));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    const PetscReal lam = L[0], rho = s / PetscSqrtReal(3.0), wl = lam * PetscSqrtReal(6.0) / 3;
    const PetscReal w[3][3] = {
      {1, 1, -2},
      {1, -2, 1},
      {-2, 1, 1}
    };
    const int       nshift[3][3] = {
      {0,  0,  -1},
      {0,  -1, 0 },
      {-1, 0,  0 }
    };
    PetscReal A[3], B[3];
    for (int d = 0; d < 3; d++) {
      A[d] = 0.25 * lam;
      B[d] = A[d] + lam / 3;
    }
    nv = 9;
    nf = 2;
    ns = 6;
    /* vertices 0-2: corners of A, 3-5: corners of B, 6-8: tubule midpoints */
    for (int j = 0; j < 3; j++) {
      PetscReal p[3];
      for (int d = 0; d < 3; d++) {
        const PetscReal u = w[j][d] / PetscSqrtReal(6.0); /* unit w_j */
        x[3 * j + d]       = A[d] + rho * u;
        x[3 * (3 + j) + d] = B[d] - rho * u;
        p[d]               = A[d] + rho * u + 0.5 * (wl - 2 * rho) * u; /* midpoint, unwrapped */
      }
      for (int d = 0; d < 3; d++) {
        const PetscReal o = PetscFloorReal(p[d] / lam);
        x[3 * (6 + j) + d] = p[d] - o * lam;
        /* segment A_j -> M_j, then M_j -> B_j in the image B + lambda n_j */
        sv[4 * j]                = j;
        sv[4 * j + 1]            = 6 + j;
        sv[4 * j + 2]            = 6 + j;
        sv[4 * j + 3]            = 3 + j;
        so[12 * j + 3 + d]       = (ErmOffset)o;
        so[12 * j + 6 + d]       = (ErmOffset)o;
        so[12 * j + 9 + d]       = (ErmOffset)nshift[j][d];
      }
    }
    /* counter-clockwise about (1, 1, 1): corners 1, 3, 2 */
    fv[0] = 0;
    fv[1] = 2;
    fv[2] = 1;
    fv[3] = 3;
    fv[4] = 5;
    fv[5] = 4;
  }
  PetscCall(ErmMeshCreateFromArrays(comm, L, per, nv, x, NULL, nf, fv, fo, ns, sv, so, mesh));
  PetscCall(ErmPhaseRefine(mesh, refine, NULL, NULL));
  want->chi        = 2;
  want->loops      = 2;
  want->free_edges = 6 * ((PetscInt)1 << refine);
  want->segments   = 6 * ((PetscInt)1 << refine);
  want->junctions  = 6;
  PetscFunctionReturn(PETSC_SUCCESS);
}
