/* Small meshes shared by the unit tests: a jittered, bumpy periodic sheet (optionally with a hole,
   i.e. free edges, and a tubule loop that wraps in z with a junction on the hole), and a closed,
   slightly irregular octahedron. The data is given on rank 0 of comm; other ranks give none. */
#ifndef ERM_TEST_MESHES_H
#define ERM_TEST_MESHES_H

#include <ermorph/private/meshimpl.h>

/* n x n periodic grid in a cell L x L x L, bumped and jittered, without the faces of the square
   hole [h0,h1)^2 of grid cells; tubule loop of 4 vertices above the hole corner, closed in z. */
static inline PetscErrorCode BuildSheet(MPI_Comm comm, ErmMesh *mesh, PetscBool hole, PetscBool tubules)
{
  const PetscInt n = 6, h0 = 2, h1 = 3, nt = tubules ? 4 : 0;
  PetscReal      L = 1.0, h = L / n, xyz[3 * (36 + 4)], Lc[3] = {L, L, L};
  PetscBool      per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_TRUE};
  PetscInt       fv[6 * 36], nf = 0, sv[2 * 5], ns = 0;
  ErmOffset      foff[18 * 36] = {0}, soff[6 * 5] = {0};
  PetscRandom    rnd;
  PetscMPIInt    rank;

  PetscFunctionBeginUser;
  PetscCall(PetscRandomCreate(PETSC_COMM_SELF, &rnd));
  PetscCall(PetscRandomSetInterval(rnd, -1, 1));
  PetscCall(PetscRandomSetSeed(rnd, 7));
  PetscCall(PetscRandomSeed(rnd));
  for (PetscInt j = 0; j < n; j++)
    for (PetscInt i = 0; i < n; i++) {
      PetscReal r1, r2, r3, *p = &xyz[3 * (j * n + i)];
      PetscCall(PetscRandomGetValueReal(rnd, &r1));
      PetscCall(PetscRandomGetValueReal(rnd, &r2));
      PetscCall(PetscRandomGetValueReal(rnd, &r3));
      p[0] = (i + 0.2 * r1) * h;
      p[1] = (j + 0.2 * r2) * h;
      p[2] = 0.5 + 0.08 * PetscSinReal(2 * PETSC_PI * p[0]) * PetscCosReal(2 * PETSC_PI * p[1]) + 0.02 * r3;
    }
  for (PetscInt j = 0; j < n; j++)
    for (PetscInt i = 0; i < n; i++) {
      PetscInt  a = j * n + i, b = j * n + (i + 1) % n, c = ((j + 1) % n) * n + (i + 1) % n, d = ((j + 1) % n) * n + i;
      ErmOffset ob[3] = {(ErmOffset)(i + 1 == n), 0, 0}, oc[3] = {(ErmOffset)(i + 1 == n), (ErmOffset)(j + 1 == n), 0}, od[3] = {0, (ErmOffset)(j + 1 == n), 0};
      if (hole && i >= h0 && i < h1 && j >= h0 && j < h1) continue;
      /* (a, b, c) and (a, c, d), counter-clockwise seen from +z */
      fv[3 * nf] = a, fv[3 * nf + 1] = b, fv[3 * nf + 2] = c;
      for (int e = 0; e < 3; e++) foff[9 * nf + 3 + e] = ob[e], foff[9 * nf + 6 + e] = oc[e];
      nf++;
      fv[3 * nf] = a, fv[3 * nf + 1] = c, fv[3 * nf + 2] = d;
      for (int e = 0; e < 3; e++) foff[9 * nf + 3 + e] = oc[e], foff[9 * nf + 6 + e] = od[e];
      nf++;
    }
  for (PetscInt k = 0; k < nt; k++) {
    PetscReal r1;
    PetscCall(PetscRandomGetValueReal(rnd, &r1));
    xyz[3 * (n * n + k)]     = (h0 + 0.5) * h + 0.01 * r1;
    xyz[3 * (n * n + k) + 1] = (h0 + 0.5) * h - 0.01 * r1;
    xyz[3 * (n * n + k) + 2] = 0.62 + 0.25 * k;
    sv[2 * ns]               = n * n + k;
    sv[2 * ns + 1]           = n * n + (k + 1) % nt;
    if (k + 1 == nt) soff[6 * ns + 5] = 1; /* wraps in z */
    ns++;
  }
  if (nt) { /* junction: from the hole corner vertex (h0, h0) to the loop */
    sv[2 * ns]     = h0 * n + h0;
    sv[2 * ns + 1] = n * n;
    ns++;
  }
  PetscCall(MPI_Comm_rank(comm, &rank));
  PetscCall(ErmMeshCreate(comm, mesh));
  PetscCall(ErmMeshSetCell(*mesh, Lc, per));
  PetscCall(ErmMeshSetVertices(*mesh, rank ? 0 : n * n + nt, xyz, NULL));
  PetscCall(ErmMeshSetFaces(*mesh, rank ? 0 : nf, fv, foff));
  PetscCall(ErmMeshSetSegments(*mesh, rank ? 0 : ns, sv, soff));
  PetscCall(ErmMeshSetUp(*mesh));
  PetscCall(PetscRandomDestroy(&rnd));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static inline PetscErrorCode BuildOctahedron(MPI_Comm comm, ErmMesh *mesh)
{
  PetscReal xyz[] = {1.1, 0.05, 0, -0.9, 0, 0.1, 0, 1.2, -0.05, 0, -1, 0, 0.1, 0, 0.95, 0, 0.1, -1.05}, L[3] = {0, 0, 0};
  PetscInt  fv[]  = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  PetscBool   per[3] = {PETSC_FALSE, PETSC_FALSE, PETSC_FALSE};
  PetscMPIInt rank;

  PetscFunctionBeginUser;
  PetscCall(MPI_Comm_rank(comm, &rank));
  PetscCall(ErmMeshCreate(comm, mesh));
  PetscCall(ErmMeshSetCell(*mesh, L, per));
  PetscCall(ErmMeshSetVertices(*mesh, rank ? 0 : 6, xyz, NULL));
  PetscCall(ErmMeshSetFaces(*mesh, rank ? 0 : 8, fv, NULL));
  PetscCall(ErmMeshSetUp(*mesh));
  PetscFunctionReturn(PETSC_SUCCESS);
}

#endif
