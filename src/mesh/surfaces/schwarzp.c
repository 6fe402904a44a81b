/* schwarzp: a coarse genus-3 approximation of the Schwarz P surface in a cubic periodic cell of
   edge L, for relaxation towards P (area/L^2 = 2.3451 at volume fraction 1/2).

   Level 0 is the Petrie-Coxeter polyhedron {4,6|4} ("mucube"): the boundary of the union of three
   orthogonal square beams of side L/2 through the cell centre, which is 12 squares of side L/2 per
   cell, six at each of the 8 vertices (L/2 +- L/4)^3. Each beam wall lies around a cell face, e.g.
   the wall x = 3L/4 of the y beam covers L/4 <= z <= 3L/4 and -L/4 <= y <= L/4. Each square is cut
   into 4 right isosceles triangles from a vertex at its centre (min angle 45 degrees, the full cubic
   symmetry is kept): 20 vertices, 48 faces, 72 edges, chi = -4, angle defect -pi at each of the 8
   corners, so Int K = -8 pi. The beams fill exactly half the cell (3 t^2 - 2 t^3 = 1/2 at t = 1/2),
   and the two sides are congruent (the complement is the same beams through the cell corner).
   Area = 3 L^2 at every level. Normals point out of the beams through the cell centre.
   Level N: N 1->4 midpoint subdivisions by ErmMeshRefine (flat, no projection). */
#include "surfaceimpl.h"

PetscErrorCode ErmSurfaceResolve_SchwarzP(MPI_Comm comm, ErmSurfaceParams *p)
{
  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceResolveCell(comm, "schwarzp", 48, p));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Vertex and lattice offset of an unwrapped point that must be one of the level-0 vertices. */
static PetscErrorCode MucubeLookup(PetscReal L, PetscInt nv, const PetscReal x[], const PetscReal p[3], PetscInt *v, ErmOffset o[3])
{
  PetscReal w[3];

  PetscFunctionBeginUser;
  for (int d = 0; d < 3; d++) {
    o[d] = (ErmOffset)PetscFloorReal(p[d] / L);
    w[d] = p[d] - L * o[d];
  }
  *v = -1;
  for (PetscInt i = 0; i < nv && *v < 0; i++)
    if (PetscAbsReal(x[3 * i] - w[0]) + PetscAbsReal(x[3 * i + 1] - w[1]) + PetscAbsReal(x[3 * i + 2] - w[2]) < 1e-9 * L) *v = i;
  PetscCheck(*v >= 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "schwarzp: corner (%g, %g, %g) is not a level-0 vertex", (double)p[0], (double)p[1], (double)p[2]);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode MucubeCreate(PetscReal L, PetscReal **xyz, PetscInt **fv_out, ErmOffset **fo_out)
{
  PetscReal *x;
  PetscInt  *fv, nv = 0, nf = 0;
  ErmOffset *fo;
  const PetscReal q = 0.25 * L, hl = 0.5 * L;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(3 * 20, &x));
  PetscCall(PetscMalloc1(3 * 48, &fv));
  PetscCall(PetscMalloc1(9 * 48, &fo));
  for (int b = 0; b < 8; b++, nv++)
    for (int d = 0; d < 3; d++) x[3 * nv + d] = q + ((b >> d) & 1) * hl;
  for (int d = 0; d < 3; d++)
    for (int kk = 1; kk <= 2; kk++)
      for (int s = -1; s <= 1; s += 2, nv++) {
        const int k = (d + kk) % 3, m = (d + 3 - kk) % 3;
        x[3 * nv + k] = hl + s * q;
        x[3 * nv + d] = 0;
        x[3 * nv + m] = hl;
      }
  for (int d = 0; d < 3; d++)
    for (int kk = 1; kk <= 2; kk++)
      for (int s = -1; s <= 1; s += 2) {
        /* wall x_k = L/2 + s L/4 of the beam along d, around the cell face x_d = 0 */
        const int       k = (d + kk) % 3, m = (d + 3 - kk) % 3;
        const PetscReal dm[4][2] = {
          {-q, q      },
          {q,  q      },
          {q,  q + hl },
          {-q, q + hl }
        };
        PetscReal c[3], Q[4][3];
        c[k] = hl + s * q;
        c[d] = 0;
        c[m] = hl;
        for (int i = 0; i < 4; i++) {
          Q[i][k] = c[k];
          Q[i][d] = dm[i][0];
          Q[i][m] = dm[i][1];
        }
        for (int i = 0; i < 4; i++, nf++) {
          const PetscReal *P[3] = {c, Q[i], Q[(i + 1) % 4]};
          PetscReal        e1[3], e2[3], nk;
          for (int t = 0; t < 3; t++) {
            e1[t] = P[1][t] - P[0][t];
            e2[t] = P[2][t] - P[0][t];
          }
          /* k component of the normal; make it point out of the beam (sign s) */
          nk = e1[(k + 1) % 3] * e2[(k + 2) % 3] - e1[(k + 2) % 3] * e2[(k + 1) % 3];
          if (nk * s < 0) {
            P[1] = Q[(i + 1) % 4];
            P[2] = Q[i];
          }
          for (int t = 0; t < 3; t++) PetscCall(MucubeLookup(L, 20, x, P[t], &fv[3 * nf + t], &fo[9 * nf + 3 * t]));
        }
      }
  *xyz    = x;
  *fv_out = fv;
  *fo_out = fo;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSurfaceCreate_SchwarzP(MPI_Comm comm, const ErmSurfaceParams *given, ErmMesh *mesh)
{
  ErmSurfaceParams p = *given;
  PetscReal        L[3];
  const PetscBool  per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_TRUE};
  PetscReal       *x  = NULL;
  PetscInt        *fv = NULL, nv = 0, nf = 0;
  ErmOffset       *fo = NULL;
  PetscMPIInt      rank;

  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceResolve_SchwarzP(comm, &p));
  L[0] = L[1] = L[2] = p.length;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    PetscCall(MucubeCreate(p.length, &x, &fv, &fo));
    nv = 20;
    nf = 48;
  }
  PetscCall(ErmMeshCreateFromArrays(comm, L, per, nv, x, NULL, nf, fv, fo, 0, NULL, NULL, mesh));
  PetscCall(ErmFreeArrays(&x, &fv, &fo, NULL));
  for (PetscInt l = 0; l < p.refine; l++) {
    ErmMesh fine;
    PetscCall(ErmMeshRefine(*mesh, ERM_REFINE_MIDPOINT, &fine));
    PetscCall(ErmMeshDestroy(mesh));
    *mesh = fine;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}
