/* saddle: saddle-shaped patches joined by tubules at their corners (paper, "Tubules with saddle
   junctions", Figs. "Fenestration" (b) and "Saddle_SE").

   Each patch is the square of half-diagonal a (-patch_size) centred at C with corners
   E, W = C +- (a, 0, s h) and N, S = C +- (0, a, -s h), on the saddle
   z - C_z = s h (X^2 - Y^2) / a^2, h = a / 4 (X, Y relative to C; H = 0 and K = -4 h^2/a^4 at the
   centre); s = +1 puts E, W up, s = -1 (the saddle rotated by 90 degrees) puts N, S up. A straight
   tubule joins E to the W corner of the +x neighbour, another N to the S corner of the +y
   neighbour: a square net of 4-way saddle junctions. Two layouts (-saddle_net):

   flat     one patch per cell Lx x Ly x Lz (s = +1), all tubules horizontal: layers stacked by
            periodicity in z. Nothing in the tubules holds the saddle (docs/phases.md: it relaxes
            flat).
   burgers  2 x 2 patches per cell on a checkerboard of pitch Lx/2, Ly/2: A at height 0, B (+x of
            A) at +Lz/4, C (+y of A) at -Lz/4, D (diagonal) at Lz/2; A, D have s = +1, B, C s = -1.
            Each tubule climbs +-Lz/4 (the nearest image), and going round a plaquette
            A -> B -> D -> C -> A climbs Lz: a Burgers loop of one period (Fig. "Fenestration"
            (b)), the neighbouring plaquettes -Lz, as the garage's R and L ramps. Every patch sits
            between neighbours higher along one axis and lower along the other, and that axis's
            corners point to them, so each tubule (climbing Lz/4 - 2h) pulls its corners out of
            the plane: Gamma > 0 holds a finite saddle against mu and gamma.

   Level 0: each patch is a 2 x 2 grid in (u, v) (X = a (u + v)/2, Y = a (u - v)/2), 8 faces, and
   each tubule has 2 segments. Level N: N ErmMeshRefine splits, new patch vertices put back on
   their patch's saddle. Topology per cell with P patches (1 or 4): P discs, chi = P, P boundary
   loops of 8 2^N free edges each, 2 P tubules of 2^(N+1) segments, 4 P junctions. */
#include "phaseimpl.h"

typedef enum {
  SADDLE_NET_BURGERS,
  SADDLE_NET_FLAT
} SaddleNet;
static const char *const SaddleNets[] = {"burgers", "flat", "SaddleNet", "SADDLE_NET_", NULL};

#define SADDLE_MAX_PATCHES 4

typedef struct {
  PetscInt  n[2]; /* n[0] x n[1] patches per cell */
  PetscReal L[3], a, h;
  PetscReal C[SADDLE_MAX_PATCHES][3], s[SADDLE_MAX_PATCHES];
} SaddleCtx;

static PetscReal SaddleMinImage(PetscReal d, PetscReal L) { return d - L * ErmPhaseRound(d / L); }

/* height of patch p's saddle at (X, Y) from its centre */
static PetscReal SaddleHeight(const SaddleCtx *c, int p, PetscReal X, PetscReal Y) { return c->C[p][2] + c->s[p] * c->h * (X * X - Y * Y) / (c->a * c->a); }

/* A new sheet vertex belongs to the patch whose centre is nearest in the plane (patches are
   disjoint discs of radius a < pitch / 2); its z keeps the lattice image it was built in. */
static void SaddleProject(void *ctx, uint8_t flags, PetscScalar x[3])
{
  const SaddleCtx *c    = (const SaddleCtx *)ctx;
  int              best = 0;
  PetscReal        X = 0, Y = 0, r2 = PETSC_MAX_REAL, z;

  if (!(flags & ERM_VERTEX_SHEET)) return;
  for (int p = 0; p < c->n[0] * c->n[1]; p++) {
    const PetscReal dx = SaddleMinImage(x[0] - c->C[p][0], c->L[0]), dy = SaddleMinImage(x[1] - c->C[p][1], c->L[1]);
    if (dx * dx + dy * dy < r2) {
      r2   = dx * dx + dy * dy;
      best = p;
      X    = dx;
      Y    = dy;
    }
  }
  z    = SaddleHeight(c, best, X, Y);
  x[2] = z + c->L[2] * ErmPhaseRound((x[2] - z) / c->L[2]);
}

PetscErrorCode ErmPhaseCreate_Saddle(MPI_Comm comm, PetscInt refine, ErmMesh *mesh, ErmPhaseTopology *want)
{
  const PetscBool per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_TRUE};
  SaddleNet       net    = SADDLE_NET_BURGERS;
  SaddleCtx       c;
  PetscReal       x[3 * 11 * SADDLE_MAX_PATCHES], pitch[2];
  PetscInt        fv[24 * SADDLE_MAX_PATCHES], sv[8 * SADDLE_MAX_PATCHES], nv = 0, nf = 0, ns = 0, np;
  ErmOffset       fo[72 * SADDLE_MAX_PATCHES], so[24 * SADDLE_MAX_PATCHES];
  PetscMPIInt     rank;

  PetscFunctionBeginUser;
  c.a = -1;
  PetscOptionsBegin(comm, NULL, "Phase saddle: saddle patches joined by tubules", "ErmPhaseCreate");
  PetscCall(PetscOptionsEnum("-saddle_net", "saddle: burgers (2 x 2 patches per cell, tubules climbing Lz/4 so each plaquette is a Burgers loop of one period: their tension holds the saddles) or flat (one patch per cell, horizontal tubules; the patch relaxes flat)", "ErmPhaseCreate", SaddleNets, (PetscEnum)net, (PetscEnum *)&net, NULL));
  c.n[0] = c.n[1] = net == SADDLE_NET_BURGERS ? 2 : 1;
  c.L[0]          = c.n[0];
  c.L[1]          = c.n[1];
  c.L[2]          = net == SADDLE_NET_BURGERS ? 2 : 0.5; /* burgers: the climb Lz/4 = 0.5 holds the net against its scissor mode (docs/phases.md) */
  PetscCall(ErmPhaseOptionsCellSize(PetscOptionsObject, comm, "saddle", PETSC_TRUE, c.L));
  PetscCall(PetscOptionsReal("-patch_size", "yjunction: side of the triangular patches (default 0.2 lambda); saddle: half-diagonal a of the square saddle patches (default 0.3 of the patch pitch: min(Lx, Ly), or min(Lx, Ly)/2 for -saddle_net burgers)", "ErmPhaseCreate", c.a, &c.a, NULL));
  PetscOptionsEnd();
  np       = c.n[0] * c.n[1];
  pitch[0] = c.L[0] / c.n[0];
  pitch[1] = c.L[1] / c.n[1];
  if (c.a < 0) c.a = 0.3 * PetscMin(pitch[0], pitch[1]);
  PetscCall(ErmPhaseCheckPositive(comm, "-patch_size", c.a));
  PetscCheck(2 * c.a < 0.9 * PetscMin(pitch[0], pitch[1]), comm, PETSC_ERR_ARG_OUTOFRANGE, "-patch_size %g is too large: the patch diagonal 2a must be below 0.9 of the patch pitch %g so that the tubules have length", (double)c.a, (double)PetscMin(pitch[0], pitch[1]));
  c.h = 0.25 * c.a;
  if (net == SADDLE_NET_BURGERS) {
    /* quarter periods of height: A 0, B +1, C -1, D +2 (patch index i + 2 j); the base 3/8 keeps all four inside the cell */
    const int q[4] = {0, 1, -1, 2};
    PetscCheck(2 * c.h < 0.25 * c.L[2], comm, PETSC_ERR_ARG_OUTOFRANGE, "-cell_size Lz %g is too small for -saddle_net burgers: each tubule climbs Lz/4, which must exceed the saddle's corner height difference 2h = a/2 = %g", (double)c.L[2], (double)(2 * c.h));
    for (int p = 0; p < 4; p++) {
      c.C[p][2] = (0.375 + 0.25 * q[p]) * c.L[2];
      c.s[p]    = (p == 0 || p == 3) ? 1 : -1;
    }
  } else {
    PetscCheck(2 * c.h < c.L[2], comm, PETSC_ERR_ARG_OUTOFRANGE, "-cell_size Lz %g must exceed the saddle's height 2h = %g", (double)c.L[2], (double)(2 * c.h));
    c.C[0][2] = 0.5 * c.L[2];
    c.s[0]    = 1;
  }
  for (int j = 0; j < c.n[1]; j++)
    for (int i = 0; i < c.n[0]; i++) {
      c.C[i + c.n[0] * j][0] = (i + 0.5) * pitch[0];
      c.C[i + c.n[0] * j][1] = (j + 0.5) * pitch[1];
    }
  PetscCall(PetscMemzero(fo, sizeof(fo)));
  PetscCall(PetscMemzero(so, sizeof(so)));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    /* patch p: vertices 9 p + (v + 1) * 3 + (u + 1) for the grid (u, v) in {-1, 0, 1}^2; then one
       midpoint per tubule. E = (u, v) = (1, 1): 9 p + 8; W = (-1, -1): 9 p; N = (X, Y) = (0, a) =
       (1, -1): 9 p + 2; S = (-1, 1): 9 p + 6. */
    for (int p = 0; p < np; p++) {
      for (int vv = 0; vv < 3; vv++)
        for (int uu = 0; uu < 3; uu++) {
          const PetscReal X = 0.5 * c.a * ((uu - 1) + (vv - 1)), Y = 0.5 * c.a * ((uu - 1) - (vv - 1));
          const int       v = 9 * p + vv * 3 + uu;
          x[3 * v]          = c.C[p][0] + X;
          x[3 * v + 1]      = c.C[p][1] + Y;
          x[3 * v + 2]      = SaddleHeight(&c, p, X, Y);
        }
      for (int vv = 0; vv < 2; vv++)
        for (int uu = 0; uu < 2; uu++) {
          const int v00 = 9 * p + vv * 3 + uu, v10 = v00 + 1, v01 = v00 + 3, v11 = v00 + 4;
          /* (u, v) -> (X, Y) reverses orientation: clockwise in (u, v) is counter-clockwise in (X, Y) */
          const int t[2][3] = {
            {v00, v11, v10},
            {v00, v01, v11}
          };
          for (int k = 0; k < 2; k++, nf++)
            for (int m = 0; m < 3; m++) fv[3 * nf + m] = t[k][m];
        }
    }
    nv = 9 * np;
    for (int p = 0; p < np; p++)
      for (int dir = 0; dir < 2; dir++) {
        /* tubule from patch p's E (N) corner to the W (S) corner of its +x (+y) neighbour q */
        const int i = p % c.n[0], j = p / c.n[0];
        const int q = dir == 0 ? (i + 1) % c.n[0] + c.n[0] * j : i + c.n[0] * ((j + 1) % c.n[1]);
        const int from = 9 * p + (dir == 0 ? 8 : 2), to = 9 * q + (dir == 0 ? 0 : 6), m = nv++, t = 2 * p + dir;
        /* the lattice image of `to`: across the cell face in dir, and in z the one the tubule climbs
           to by the shortest height step between the patch centres (0 or Lz/4) */
        const PetscReal climb = SaddleMinImage(c.C[q][2] - c.C[p][2], c.L[2]);
        int             o[3]  = {0, 0, 0};
        o[dir]                = (dir == 0 ? i + 1 == c.n[0] : j + 1 == c.n[1]);
        o[2]                  = (int)ErmPhaseRound((c.C[p][2] + climb - c.C[q][2]) / c.L[2]);
        for (int d = 0; d < 3; d++) {
          x[3 * m + d]           = 0.5 * (x[3 * from + d] + x[3 * to + d] + o[d] * c.L[d]);
          so[12 * t + 9 + d]     = (ErmOffset)o[d];
        }
        sv[4 * t]     = from;
        sv[4 * t + 1] = m;
        sv[4 * t + 2] = m;
        sv[4 * t + 3] = to;
      }
    ns = 4 * np;
  }
  PetscCall(ErmMeshCreateFromArrays(comm, c.L, per, nv, x, NULL, nf, fv, fo, ns, sv, so, mesh));
  PetscCall(ErmPhaseRefine(mesh, refine, SaddleProject, &c));
  want->chi        = np;
  want->loops      = np;
  want->free_edges = 8 * np * ((PetscInt)1 << refine);
  want->segments   = 4 * np * ((PetscInt)1 << refine);
  want->junctions  = 4 * np;
  PetscFunctionReturn(PETSC_SUCCESS);
}
