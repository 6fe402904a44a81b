/* helicoid: lamellae with helical edges (LH), the "parking garage" of Terasaki ramps.

   The sheet is the multivalued height z = c phi(x, y), c = P / (2 pi), over the square lattice
   of screw axes of spacing alpha, with
       phi = arg[ sin(k (x - alpha/2)) + i sin(k (y - alpha/2)) ],  k = pi / alpha.
   The zeros of the complex function are the axes (alpha/2 + m alpha, alpha/2 + n alpha); near each
   one it is linear, so phi winds by +-2 pi around it and the sheet is a helicoid z ~ +-c theta
   there; the winding alternates in a checkerboard (+ where m + n is even): right-handed ramps at
   (alpha/2, alpha/2) and (3 alpha/2, 3 alpha/2), left-handed at the other two. Because the function
   has period 2 alpha in x and y, the sheet is periodic in the orthorhombic cell
   2 alpha x 2 alpha x P (lambda_par = 2 alpha), and away from the axes it is flat terraces at
   spacing P joined by the ramps. The core r of each axis is removed, leaving a helical free edge
   that climbs one pitch P per turn.

   Topology per cell: for each (x, y) of the cell outside the cores there is exactly one z mod P,
   so the sheet is a torus minus 4 discs: chi = -4, 4 free edges (boundary loops), each wrapping
   once in z.

   Mesh: each alpha x alpha quadrant around an axis is an annulus from the core circle (n_t = 8 2^N
   points) to the quadrant's square boundary (the same number of points, uniform along the
   perimeter, corners included), n_r = 2 2^N rings, linear in between; quadrants share their
   square-boundary vertices (also across the periodic cell). Stored vertices have z = c (phi mod
   2 pi) in [0, P); a face's corners get the z lattice offsets that make phi continuous across the
   face. Level N: N ErmMeshRefine splits of level 0; new core-edge vertices are put back on the
   core circle, and every new vertex back on the sheet (z from phi, in the face's branch). */
#include "phaseimpl.h"

typedef struct {
  PetscReal alpha, P, r;
} HelicoidCtx;

static PetscReal HelicoidPhase(const HelicoidCtx *h, PetscReal x, PetscReal y)
{
  const PetscReal k = PETSC_PI / h->alpha;
  return PetscAtan2Real(PetscSinReal(k * (y - 0.5 * h->alpha)), PetscSinReal(k * (x - 0.5 * h->alpha)));
}

/* a in (-pi, pi] */
static PetscReal WrapAngle(PetscReal a)
{
  return a - 2 * PETSC_PI * PetscFloorReal((a + PETSC_PI) / (2 * PETSC_PI));
}

static void HelicoidProject(void *ctx, uint8_t flags, PetscScalar x[3])
{
  const HelicoidCtx *h = (const HelicoidCtx *)ctx;
  const PetscReal    c = h->P / (2 * PETSC_PI);

  if (flags & ERM_VERTEX_EDGE) {
    /* onto the circle of the nearest axis (axes at alpha/2 + m alpha) */
    const PetscReal cx = h->alpha * (PetscFloorReal(x[0] / h->alpha) + 0.5), cy = h->alpha * (PetscFloorReal(x[1] / h->alpha) + 0.5);
    const PetscReal dx = x[0] - cx, dy = x[1] - cy, d = PetscSqrtReal(dx * dx + dy * dy);
    if (d > 0) {
      x[0] = cx + h->r * dx / d;
      x[1] = cy + h->r * dy / d;
    }
  }
  x[2] += c * WrapAngle(HelicoidPhase(h, x[0], x[1]) - x[2] / c);
}

typedef struct {
  long     kx, ky;
  PetscInt raw;
} HelicoidKey;

static int HelicoidKeyCompare(const void *a, const void *b)
{
  const HelicoidKey *p = (const HelicoidKey *)a, *q = (const HelicoidKey *)b;
  if (p->kx != q->kx) return p->kx < q->kx ? -1 : 1;
  if (p->ky != q->ky) return p->ky < q->ky ? -1 : 1;
  return 0;
}

PetscErrorCode ErmPhaseCreate_Helicoid(MPI_Comm comm, PetscInt refine, ErmMesh *mesh, ErmPhaseTopology *want)
{
  HelicoidCtx     h = {1, 0.5, 0.15};
  PetscReal       L[3];
  const PetscBool per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_TRUE};
  const PetscInt  nt = 8, nr = 2, npq = nt * (nr + 1), nraw = 4 * npq;
  PetscReal      *x  = NULL;
  PetscInt       *fv = NULL, nv = 0, nf = 0;
  ErmOffset      *fo = NULL;
  PetscMPIInt     rank;

  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, NULL, "Phase helicoid: lamellae with helical edges (parking garage)", "ErmPhaseCreate");
  PetscCall(PetscOptionsReal("-helicoid_spacing", "helicoid: spacing alpha of the screw axes (square lattice); the cell is 2 alpha x 2 alpha x P", "ErmPhaseCreate", h.alpha, &h.alpha, NULL));
  PetscCall(PetscOptionsReal("-helicoid_pitch", "helicoid: pitch P of the ramps = terrace spacing = cell height (helicoid z = c theta, c = P / (2 pi))", "ErmPhaseCreate", h.P, &h.P, NULL));
  PetscCall(PetscOptionsReal("-helicoid_core", "helicoid: radius r of the core removed around each axis (the helical edge)", "ErmPhaseCreate", h.r, &h.r, NULL));
  PetscOptionsEnd();
  PetscCall(ErmPhaseCheckPositive(comm, "-helicoid_spacing", h.alpha));
  PetscCall(ErmPhaseCheckPositive(comm, "-helicoid_pitch", h.P));
  PetscCall(ErmPhaseCheckPositive(comm, "-helicoid_core", h.r));
  PetscCheck(h.r <= 0.35 * h.alpha, comm, PETSC_ERR_ARG_OUTOFRANGE, "-helicoid_core %g must be at most 0.35 -helicoid_spacing (%g): the core must fit well inside its alpha x alpha quadrant", (double)h.r, (double)(0.35 * h.alpha));
  L[0] = L[1] = 2 * h.alpha;
  L[2]        = h.P;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    const PetscReal c = h.P / (2 * PETSC_PI), hs = 0.5 * h.alpha, tol = 1e-9 * h.alpha;
    PetscReal      *raw;
    PetscInt       *id;
    HelicoidKey    *key;
    ErmOffset      *ro; /* x, y lattice offsets of each raw point */
    PetscCall(PetscMalloc4(2 * nraw, &raw, nraw, &id, nraw, &key, 2 * nraw, &ro));
    for (PetscInt q = 0; q < 4; q++) {
      const PetscReal cx = (q % 2 + 0.5) * h.alpha, cy = (q / 2 + 0.5) * h.alpha;
      for (PetscInt j = 0; j <= nr; j++)
        for (PetscInt i = 0; i < nt; i++) {
          const PetscInt  m = nt / 4, sd = i / m, p = q * npq + j * nt + i;
          const PetscReal th = -0.25 * PETSC_PI + 2 * PETSC_PI * i / nt, t = (PetscReal)j / nr, u = (PetscReal)(i % m) / m;
          /* square boundary, counter-clockwise from the corner (+hs, -hs) */
          const PetscReal sx[4] = {hs, hs - 2 * hs * u, -hs, -hs + 2 * hs * u}, sy[4] = {-hs + 2 * hs * u, hs, hs - 2 * hs * u, -hs};
          PetscReal       px = cx + (1 - t) * h.r * PetscCosReal(th) + t * sx[sd], py = cy + (1 - t) * h.r * PetscSinReal(th) + t * sy[sd];
          for (int d = 0; d < 2; d++) {
            PetscReal *pc = d ? &py : &px, o = PetscFloorReal(*pc / L[d]);
            *pc -= o * L[d];
            if (*pc > L[d] - tol) {
              *pc -= L[d];
              o += 1;
            }
            if (*pc < tol && *pc > -tol) *pc = 0;
            ro[2 * p + d] = (ErmOffset)o;
          }
          raw[2 * p]     = px;
          raw[2 * p + 1] = py;
          key[p].kx      = (long)ErmPhaseRound(px / tol * 1e-3);
          key[p].ky      = (long)ErmPhaseRound(py / tol * 1e-3);
          key[p].raw     = p;
        }
    }
    qsort(key, nraw, sizeof(*key), HelicoidKeyCompare);
    for (PetscInt i = 0; i < nraw; i++) {
      if (i == 0 || HelicoidKeyCompare(&key[i - 1], &key[i])) nv++;
      id[key[i].raw] = nv - 1;
    }
    PetscCall(PetscMalloc1(3 * nv, &x));
    for (PetscInt p = 0; p < nraw; p++) {
      const PetscReal ph = HelicoidPhase(&h, raw[2 * p], raw[2 * p + 1]);
      x[3 * id[p]]     = raw[2 * p];
      x[3 * id[p] + 1] = raw[2 * p + 1];
      x[3 * id[p] + 2] = c * (ph < 0 ? ph + 2 * PETSC_PI : ph);
    }
    nf = 4 * 2 * nt * nr;
    PetscCall(PetscMalloc1(3 * nf, &fv));
    PetscCall(PetscCalloc1(9 * nf, &fo));
    for (PetscInt q = 0, f = 0; q < 4; q++)
      for (PetscInt j = 0; j < nr; j++)
        for (PetscInt i = 0; i < nt; i++) {
          const PetscInt ci[4] = {i, (i + 1) % nt, (i + 1) % nt, i}, cj[4] = {j, j, j + 1, j + 1};
          /* counter-clockwise seen from +z: (i,j) (i,j+1) (i+1,j+1) and (i,j) (i+1,j+1) (i+1,j) */
          const int tri[2][3] = {
            {0, 3, 2},
            {0, 2, 1}
          };
          for (int t = 0; t < 2; t++, f++) {
            PetscReal z0 = 0;
            for (int k = 0; k < 3; k++) {
              const PetscInt p = q * npq + cj[tri[t][k]] * nt + ci[tri[t][k]], v = id[p];
              fv[3 * f + k]    = v;
              fo[9 * f + 3 * k]     = ro[2 * p];
              fo[9 * f + 3 * k + 1] = ro[2 * p + 1];
              /* phi continuous across the face: z offsets relative to the first corner */
              if (k == 0) z0 = x[3 * v + 2];
              else fo[9 * f + 3 * k + 2] = (ErmOffset)ErmPhaseRound((z0 - x[3 * v + 2]) / h.P);
            }
          }
        }
    PetscCall(PetscFree4(raw, id, key, ro));
  }
  PetscCall(ErmMeshCreateFromArrays(comm, L, per, nv, x, NULL, nf, fv, fo, 0, NULL, NULL, mesh));
  PetscCall(ErmFreeArrays(&x, &fv, &fo, NULL));
  PetscCall(ErmPhaseRefine(mesh, refine, HelicoidProject, &h));
  want->chi        = -4;
  want->loops      = 4;
  want->free_edges = 4 * nt * ((PetscInt)1 << refine);
  want->segments = want->junctions = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}
