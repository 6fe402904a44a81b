/* Phase generators: topology (chi, free edges, boundary loops, tubule segments, junctions) and
   counts at levels 0..2, that every mesh validates, face orientation (helicoid: a graph over the
   plane, normals up; its helical edges climb one pitch per turn), and exact energies: the
   nematic (Gamma * tubule length), the flat lamella ((mu + U(d)) * area, stationary); the
   yjunction start energy is printed (its tubules balance, the patches' own edge and area tension
   do not). Runs on 1 or more ranks. */
#include <ermorph.h>

#include "test_check.h"

typedef struct {
  const char *name;
  PetscInt    nv0, nf0, chi, fe0, loops, seg0, junctions; /* level-0 counts; edges and segments double per level */
  const char *option;                                     /* a layout option (name value) or NULL */
} Case;

/* level-0 counts of the generators with their default parameters (src/phase/) */
static const Case cases[] = {
  {"flat",      16,  32,  0,  0,  0, 0, 0, NULL},
  {"helicoid",  76,  128, -4, 32, 4, 0, 0, NULL},
  {"sponge",    20,  48,  -4, 0,  0, 0, 0, NULL},
  {"droplet",   12,  20,  2,  0,  0, 0, 0, NULL},
  {"nematic",   8,   0,   0,  0,  0, 8, 0, NULL},
  {"yjunction", 9,   2,   2,  6,  2, 6, 6, NULL},
  {"saddle",    44,  32,  4,  32, 4, 16, 16, NULL},                     /* -saddle_net burgers: 2 x 2 patches */
  {"saddle",    11,  8,   1,  8,  1, 4,  4, "-saddle_net flat"},
};

static PetscErrorCode Energy(ErmMesh m, PetscReal *E, PetscReal *gnorm)
{
  ErmEnergy e;
  Vec       X, G;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyCreate(m, &e));
  PetscCall(ErmEnergySetFromOptions(e));
  PetscCall(ErmMeshGetCoordinates(m, &X));
  PetscCall(VecDuplicate(X, &G));
  PetscCall(ErmEnergyComputeObjectiveGradient(e, X, E, G));
  PetscCall(VecNorm(G, NORM_INFINITY, gnorm));
  PetscCall(VecDestroy(&G));
  PetscCall(ErmEnergyDestroy(&e));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Helicoid: every face normal has a positive z component, and the boundary half-edges climb a
   total |dz| of 4 P (each of the 4 helical edges one pitch per turn, monotonically). */
static PetscErrorCode CheckHelicoid(ErmMesh m, PetscReal P)
{
  const PetscInt    *fv;
  const ErmOffset   *fo;
  const PetscScalar *x;
  Vec                X;
  PetscInt           n, nf = 0;
  PetscReal          L[3], climb = 0, gclimb, minnz = PETSC_MAX_REAL, gmin;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetCell(m, L, NULL));
  PetscCall(ErmMeshGetFaces(m, &fv, &fo));
  PetscCall(ErmMeshGetCoordinates(m, &X));
  PetscCall(VecGetLocalSize(X, &n));
  if (n) PetscCall(ErmMeshGetSizes(m, NULL, &nf, NULL, NULL)); /* whole mesh on rank 0 */
  PetscCall(VecGetArrayRead(X, &x));
  {
    /* boundary half-edges: directed edges (a, b, wrap) whose reverse does not occur */
    PetscInt nh = 3 * nf, *key;
    PetscCall(PetscMalloc1(5 * nh, &key));
    for (PetscInt h = 0; h < nh; h++) {
      const PetscInt f = h / 3, k = h % 3, k1 = (k + 1) % 3;
      key[5 * h]     = fv[3 * f + k];
      key[5 * h + 1] = fv[3 * f + k1];
      for (int d = 0; d < 3; d++) key[5 * h + 2 + d] = fo[9 * f + 3 * k1 + d] - fo[9 * f + 3 * k + d];
    }
    for (PetscInt f = 0; f < nf; f++) {
      PetscReal p[3][3], e1[3], e2[3];
      for (int k = 0; k < 3; k++)
        for (int d = 0; d < 3; d++) p[k][d] = x[3 * fv[3 * f + k] + d] + L[d] * fo[9 * f + 3 * k + d];
      for (int d = 0; d < 3; d++) {
        e1[d] = p[1][d] - p[0][d];
        e2[d] = p[2][d] - p[0][d];
      }
      minnz = PetscMin(minnz, (e1[0] * e2[1] - e1[1] * e2[0]) / PetscSqrtReal(PetscSqr(e1[1] * e2[2] - e1[2] * e2[1]) + PetscSqr(e1[2] * e2[0] - e1[0] * e2[2]) + PetscSqr(e1[0] * e2[1] - e1[1] * e2[0])));
    }
    for (PetscInt h = 0; h < nh; h++) {
      PetscBool twin = PETSC_FALSE;
      for (PetscInt g = 0; g < nh && !twin; g++)
        twin = (PetscBool)(key[5 * g] == key[5 * h + 1] && key[5 * g + 1] == key[5 * h] && key[5 * g + 2] == -key[5 * h + 2] && key[5 * g + 3] == -key[5 * h + 3] && key[5 * g + 4] == -key[5 * h + 4]);
      if (!twin) {
        const PetscInt f = h / 3, k = h % 3, k1 = (k + 1) % 3;
        climb += PetscAbsReal(x[3 * fv[3 * f + k1] + 2] + L[2] * fo[9 * f + 3 * k1 + 2] - x[3 * fv[3 * f + k] + 2] - L[2] * fo[9 * f + 3 * k + 2]);
      }
    }
    PetscCall(PetscFree(key));
  }
  PetscCall(VecRestoreArrayRead(X, &x));
  PetscCall(MPIU_Allreduce(&climb, &gclimb, 1, MPIU_REAL, MPIU_SUM, PETSC_COMM_WORLD));
  PetscCall(MPIU_Allreduce(&minnz, &gmin, 1, MPIU_REAL, MPIU_MIN, PETSC_COMM_WORLD));
  CHECK(gmin > 0, "helicoid: a face normal points down (n_z/|n| = %g): the sheet is not a graph", (double)gmin);
  CHECK(PetscAbsReal(gclimb - 4 * P) < 1e-10 * P, "helicoid: the free edges climb %g in total, not 4 P = %g", (double)gclimb, (double)(4 * P));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "  helicoid: normals up (min n_z %.3f), the 4 helical edges climb 4 P = %g in total\n", (double)gmin, (double)gclimb));
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  PetscFunctionBeginUser;
  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  PetscCall(ErmInitialize());
  for (size_t c = 0; c < sizeof(cases) / sizeof(cases[0]); c++)
    for (PetscInt l = 0; l <= 2; l++) {
      const Case      *k = &cases[c];
      ErmMesh          m;
      ErmPhaseTopology t;
      PetscInt         nv, nf, nbe, ns, ne, s = (PetscInt)1 << l, q = s * s;
      PetscReal        area;
      if (k->option) PetscCall(PetscOptionsInsertString(NULL, k->option));
      PetscCall(ErmPhaseCreate(PETSC_COMM_WORLD, k->name, l, NULL, &m));
      if (k->option) PetscCall(PetscOptionsClearValue(NULL, "-saddle_net"));
      PetscCall(ErmPhaseGetTopology(m, &t));
      PetscCall(ErmMeshGetSizes(m, &nv, &nf, &nbe, &ns));
      PetscCall(ErmMeshGetEdgeCount(m, &ne));
      PetscCall(ErmMeshGetArea(m, &area));
      CHECK(t.chi == k->chi && t.loops == k->loops && t.junctions == k->junctions, "%s level %" PetscInt_FMT ": chi %" PetscInt_FMT " loops %" PetscInt_FMT " junctions %" PetscInt_FMT, k->name, l, t.chi, t.loops, t.junctions);
      CHECK(t.free_edges == k->fe0 * s && nbe == t.free_edges && t.segments == k->seg0 * s && ns == t.segments, "%s level %" PetscInt_FMT ": %" PetscInt_FMT " free edges, %" PetscInt_FMT " segments", k->name, l, t.free_edges, t.segments);
      CHECK(nf == k->nf0 * q, "%s level %" PetscInt_FMT ": %" PetscInt_FMT " faces, expected %" PetscInt_FMT, k->name, l, nf, k->nf0 * q);
      /* V' = V + E + S per level; for sheets chi = V_sheet - E + F fixes V once E and F are known */
      if (l == 0) CHECK(nv == k->nv0, "%s level 0: %" PetscInt_FMT " vertices, expected %" PetscInt_FMT, k->name, nv, k->nv0);
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%-9s %-16s level %" PetscInt_FMT ": %5" PetscInt_FMT " vertices %5" PetscInt_FMT " faces %5" PetscInt_FMT " edges, chi %2" PetscInt_FMT ", %4" PetscInt_FMT " free edges in %" PetscInt_FMT " loops, %4" PetscInt_FMT " segments, %" PetscInt_FMT " junctions, area %.6g\n", k->name, k->option ? k->option : "", l, nv, nf, ne, t.chi, t.free_edges, t.loops, t.segments, t.junctions, (double)area));
      if (!strcmp(k->name, "flat")) CHECK(PetscAbsReal(area - 1) < 1e-13, "flat: area %g, not lambda_par^2 = 1", (double)area);
      if (!strcmp(k->name, "sponge")) CHECK(PetscAbsReal(area - 3) < 1e-12, "sponge: area %g, not 3 lambda^2 (the mucube)", (double)area);
      if (!strcmp(k->name, "helicoid")) PetscCall(CheckHelicoid(m, 0.5));
      PetscCall(ErmMeshDestroy(&m));
    }

  /* nematic: E = Gamma * total length exactly, and a straight tubule is stationary */
  {
    ErmMesh   m;
    PetscReal E, g;
    PetscCall(PetscOptionsSetValue(NULL, "-nematic_spacing", "0.7"));
    PetscCall(PetscOptionsSetValue(NULL, "-nematic_length", "1.3"));
    PetscCall(PetscOptionsSetValue(NULL, "-tubule_gamma", "1.7"));
    PetscCall(PetscOptionsSetValue(NULL, "-mu", "5"));
    PetscCall(ErmPhaseCreate(PETSC_COMM_WORLD, "nematic", 2, NULL, &m));
    PetscCall(Energy(m, &E, &g));
    CHECK(PetscAbsReal(E - 1.7 * 2 * 1.3) < 1e-13 && g < 1e-13, "nematic: E %.16g, expected Gamma * 2 l = %.16g; |g| %g", (double)E, 1.7 * 2 * 1.3, (double)g);
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "nematic: E = %.15g = Gamma * 2 l (Gamma 1.7, l 1.3), |gradient| %g\n", (double)E, (double)g));
    PetscCall(ErmMeshDestroy(&m));
    PetscCall(PetscOptionsClearValue(NULL, "-nematic_spacing"));
    PetscCall(PetscOptionsClearValue(NULL, "-nematic_length"));
    PetscCall(PetscOptionsClearValue(NULL, "-tubule_gamma"));
    PetscCall(PetscOptionsClearValue(NULL, "-mu"));
  }
  /* flat: E = (mu + U(d)) * area, U(d) = 4 B [(Delta/d)^12 - (Delta/d)^6], d = lambda_perp */
  {
    ErmMesh         m;
    PetscReal       E, g;
    const PetscReal mu = -2, B = 1, Delta = 0.4, d = 0.5, lp = 1.5, U = 4 * B * (PetscPowReal(Delta / d, 12) - PetscPowReal(Delta / d, 6));
    PetscCall(PetscOptionsSetValue(NULL, "-cell_parallel", "1.5"));
    PetscCall(PetscOptionsSetValue(NULL, "-cell_perp", "0.5"));
    PetscCall(PetscOptionsSetValue(NULL, "-mu", "-2"));
    PetscCall(PetscOptionsSetValue(NULL, "-B", "1"));
    PetscCall(PetscOptionsSetValue(NULL, "-Delta", "0.4"));
    PetscCall(ErmPhaseCreate(PETSC_COMM_WORLD, "flat", 2, NULL, &m));
    PetscCall(Energy(m, &E, &g));
    CHECK(PetscAbsReal(E - (mu + U) * lp * lp) < 1e-12, "flat: E %.16g, expected (mu + U(d)) A = %.16g", (double)E, (double)((mu + U) * lp * lp));
    CHECK(g < 1e-12, "flat: |gradient| %g, the flat lamella must be stationary", (double)g);
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "flat: E = %.15g = (mu + U(d)) * area, U(%g) = %.12g, |gradient| %g\n", (double)E, (double)d, (double)U, (double)g));
    PetscCall(ErmMeshDestroy(&m));
    PetscCall(PetscOptionsClearValue(NULL, "-cell_parallel"));
    PetscCall(PetscOptionsClearValue(NULL, "-cell_perp"));
    PetscCall(PetscOptionsClearValue(NULL, "-mu"));
    PetscCall(PetscOptionsClearValue(NULL, "-B"));
    PetscCall(PetscOptionsClearValue(NULL, "-Delta"));
  }
  /* yjunction: the start energy (symmetric Y; the patches' edge and area tension pull their corners in) */
  {
    ErmMesh   m;
    PetscReal E, g;
    PetscCall(PetscOptionsSetValue(NULL, "-mu", "0.3"));
    PetscCall(PetscOptionsSetValue(NULL, "-gamma", "0.5"));
    PetscCall(PetscOptionsSetValue(NULL, "-kappa_G", "0"));
    PetscCall(ErmPhaseCreate(PETSC_COMM_WORLD, "yjunction", 1, NULL, &m));
    PetscCall(Energy(m, &E, &g));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "yjunction: E = %.12g, |gradient|_inf %g (the symmetric start)\n", (double)E, (double)g));
    PetscCall(ErmMeshDestroy(&m));
    PetscCall(PetscOptionsClearValue(NULL, "-mu"));
    PetscCall(PetscOptionsClearValue(NULL, "-gamma"));
    PetscCall(PetscOptionsClearValue(NULL, "-kappa_G"));
  }
  /* refusals: a droplet that does not fit, an unknown phase */
  {
    ErmMesh        m = NULL;
    PetscErrorCode ierr;
    PetscCall(PetscOptionsSetValue(NULL, "-droplet_radius", "0.6"));
    PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
    ierr = ErmPhaseCreate(PETSC_COMM_WORLD, "droplet", 0, NULL, &m);
    CHECK(ierr != 0, "a droplet of radius 0.6 in a cell of 1 was accepted");
    ierr = ErmPhaseCreate(PETSC_COMM_WORLD, "lamellar", 0, NULL, &m);
    CHECK(ierr != 0, "an unknown phase was accepted");
    PetscCall(PetscPopErrorHandler());
    PetscCall(PetscOptionsClearValue(NULL, "-droplet_radius"));
    PetscCall(ErmMeshDestroy(&m));
  }
  ERM_TEST_END("test_phases");
  PetscCall(PetscFinalize());
  return nfail ? 1 : 0;
}
