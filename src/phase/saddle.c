/* saddle: saddle-shaped patches joined by tubules at their corners.

   Orthorhombic cell Lx x Ly x Lz (-cell_size, three values), one patch per cell centred at the
   cell centre C: the square of half-diagonal a (-patch_size) with corners E, W = C +- (a, 0, h)
   and N, S = C +- (0, a, -h), on the saddle z - C_z = h (X^2 - Y^2) / a^2 with h = a / 4 (X, Y
   relative to C; H = 0 and K = -4 h^2/a^4 at the centre). A straight tubule joins E to the W
   corner of the +x neighbour (length Lx - 2a), another N to the S corner of the +y neighbour
   (length Ly - 2a): the saddles form a square net in the plane, stacked by periodicity in z.
   Each corner is a junction (a free-edge vertex of the patch where a tubule ends): the 4-way
   saddle junction of the paper's Fig. "Fenestration" (b).

   Level 0: the patch is a 2 x 2 grid in (s, t) (X = a (s + t)/2, Y = a (s - t)/2), 8 faces, and
   each tubule has 2 segments. Level N: N ErmMeshRefine splits, new patch vertices put back on the
   saddle. Topology per cell: one disc, chi = 1, one boundary loop of 8 2^N free edges, 2 tubules of
   2^(N+1) segments, 4 junctions. */
#include "phaseimpl.h"

typedef struct {
  PetscReal C[3], a, h;
} SaddleCtx;

static void SaddleProject(void *ctx, uint8_t flags, PetscScalar x[3])
{
  const SaddleCtx *c = (const SaddleCtx *)ctx;
  if (flags & ERM_VERTEX_SHEET) {
    const PetscReal X = x[0] - c->C[0], Y = x[1] - c->C[1];
    x[2] = c->C[2] + c->h * (X * X - Y * Y) / (c->a * c->a);
  }
}

PetscErrorCode ErmPhaseCreate_Saddle(MPI_Comm comm, PetscInt refine, ErmMesh *mesh, ErmPhaseTopology *want)
{
  PetscReal       L[3] = {1, 1, 0.5};
  const PetscBool per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_TRUE};
  SaddleCtx       c;
  PetscReal       x[3 * 11];
  PetscInt        fv[24], sv[8], nv = 0, nf = 0, ns = 0;
  ErmOffset       fo[72], so[24];
  PetscMPIInt     rank;

  PetscFunctionBeginUser;
  c.a = -1;
  PetscOptionsBegin(comm, NULL, "Phase saddle: saddle patches joined by tubules", "ErmPhaseCreate");
  PetscCall(ErmPhaseOptionsCellSize(PetscOptionsObject, comm, "saddle", PETSC_TRUE, L));
  PetscCall(PetscOptionsReal("-patch_size", "yjunction: side of the triangular patches (default 0.2 lambda); saddle: half-diagonal a of the square saddle patches (default 0.3 min(Lx, Ly))", "ErmPhaseCreate", c.a, &c.a, NULL));
  PetscOptionsEnd();
  if (c.a < 0) c.a = 0.3 * PetscMin(L[0], L[1]);
  PetscCall(ErmPhaseCheckPositive(comm, "-patch_size", c.a));
  PetscCheck(2 * c.a < 0.9 * PetscMin(L[0], L[1]), comm, PETSC_ERR_ARG_OUTOFRANGE, "-patch_size %g is too large: the patch diagonal 2a must be below 0.9 min(Lx, Ly) = %g so that the tubules have length", (double)c.a, (double)(0.9 * PetscMin(L[0], L[1])));
  c.h = 0.25 * c.a;
  PetscCheck(2 * c.h < L[2], comm, PETSC_ERR_ARG_OUTOFRANGE, "-cell_size Lz %g must exceed the saddle's height 2h = %g", (double)L[2], (double)(2 * c.h));
  for (int d = 0; d < 3; d++) c.C[d] = 0.5 * L[d];
  PetscCall(PetscMemzero(fo, sizeof(fo)));
  PetscCall(PetscMemzero(so, sizeof(so)));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    /* vertices 0-8: grid (s, t) in {-1, 0, 1}^2, index (t + 1) * 3 + (s + 1); 9, 10: tubule midpoints */
    nv = 11;
    for (int tt = 0; tt < 3; tt++)
      for (int ss = 0; ss < 3; ss++) {
        const PetscReal X = 0.5 * c.a * ((ss - 1) + (tt - 1)), Y = 0.5 * c.a * ((ss - 1) - (tt - 1));
        const int       v = tt * 3 + ss;
        x[3 * v]          = c.C[0] + X;
        x[3 * v + 1]      = c.C[1] + Y;
        x[3 * v + 2]      = c.C[2] + c.h * (X * X - Y * Y) / (c.a * c.a);
      }
    nf = 0;
    for (int tt = 0; tt < 2; tt++)
      for (int ss = 0; ss < 2; ss++) {
        const int v00 = tt * 3 + ss, v10 = v00 + 1, v01 = v00 + 3, v11 = v00 + 4;
        /* (s, t) -> (X, Y) reverses orientation: clockwise in (s, t) is counter-clockwise in (X, Y) */
        const int t1[3] = {v00, v11, v10}, t2[3] = {v00, v01, v11};
        for (int k = 0; k < 3; k++) fv[3 * nf + k] = t1[k];
        nf++;
        for (int k = 0; k < 3; k++) fv[3 * nf + k] = t2[k];
        nf++;
      }
    /* E = (s,t) = (1,1): vertex 8; W = (-1,-1): 0; N = (X,Y) = (0,a) = (s,t) = (1,-1): 2; S = (-1,1): 6 */
    {
      const int       from[2] = {8, 2}, to[2] = {0, 6}, dir[2] = {0, 1};
      for (int j = 0; j < 2; j++) {
        const int m = 9 + j;
        for (int d = 0; d < 3; d++) x[3 * m + d] = x[3 * from[j] + d];
        /* midpoint of the straight tubule from `from` to `to` + L e_dir; it lies on the cell face */
        x[3 * m + dir[j]] = 0.5 * (x[3 * from[j] + dir[j]] + x[3 * to[j] + dir[j]] + L[dir[j]]);
        sv[4 * j]         = from[j];
        sv[4 * j + 1]     = m;
        sv[4 * j + 2]     = m;
        sv[4 * j + 3]     = to[j];
        so[12 * j + 9 + dir[j]] = 1;
      }
    }
    ns = 4;
  }
  PetscCall(ErmPhaseBuildMesh(comm, L, per, nv, x, nf, fv, fo, ns, sv, so, mesh));
  PetscCall(ErmPhaseRefine(mesh, refine, SaddleProject, &c));
  want->chi        = 1;
  want->loops      = 1;
  want->free_edges = 8 * ((PetscInt)1 << refine);
  want->segments   = 4 * ((PetscInt)1 << refine);
  want->junctions  = 4;
  PetscFunctionReturn(PETSC_SUCCESS);
}
