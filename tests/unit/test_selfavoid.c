/* The selfavoid term: exact gradient and Hessian against central differences and MatFDColoring
   (two jittered bumpy periodic sheets; a coarse 2 x 2 periodic sheet whose rings wrap around the
   cell and which sees its own image), analytic energies of a flat sheet against its image and of
   two parallel sheets, invariance under translations across cell-list bins and lattice shifts,
   a Hessian matrix reused after the contacts change, "only what the scene needs" (no search
   structure without B; with B, a lone sphere is searched once per configuration and gives 0) and contact reported as bad geometry. */
#include <ermorph/private/selfavoidimpl.h>
#include "test_check.h"
#include "test_fd.h"


static PetscReal LJ(PetscReal Delta, PetscReal d) { return PetscPowReal(Delta / d, 12) - PetscPowReal(Delta / d, 6); }

static PetscErrorCode SetOpt(const char *name, PetscReal v)
{
  char buf[64];

  PetscFunctionBeginUser;
  PetscCall(PetscSNPrintf(buf, sizeof(buf), "%.17g", (double)v));
  PetscCall(PetscOptionsSetValue(NULL, name, buf));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ncopies of the flat level-`level` sheet of side L (cubic periodic cell), copy c lifted by z[c],
   optionally jittered and bumped (amplitude bump, phase per copy) */
static PetscErrorCode BuildSheets(PetscInt level, PetscReal L, PetscInt ncopies, const PetscReal z[], PetscReal jitter, PetscReal bump, ErmMesh *mesh)
{
  ErmSurfaceParams   sp;
  ErmMesh            flat;
  PetscInt           nv, nf;
  const PetscInt    *fv;
  const ErmOffset   *fo;
  const PetscScalar *x;
  Vec                X;
  PetscReal         *xyz, Lc[3] = {L, L, L};
  PetscInt          *fv2;
  ErmOffset         *fo2;
  PetscBool          per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_TRUE};
  PetscRandom        rnd;

  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceParamsDefault(&sp));
  sp.refine = level;
  sp.length = L;
  PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "flat", &sp, &flat));
  PetscCall(ErmMeshGetSizes(flat, &nv, &nf, NULL, NULL));
  PetscCall(ErmMeshGetFaces(flat, &fv, &fo));
  PetscCall(ErmMeshGetCoordinates(flat, &X));
  PetscCall(VecGetArrayRead(X, &x));
  PetscCall(PetscMalloc3(3 * nv * ncopies, &xyz, 3 * nf * ncopies, &fv2, 9 * nf * ncopies, &fo2));
  PetscCall(PetscRandomCreate(PETSC_COMM_SELF, &rnd));
  PetscCall(PetscRandomSetInterval(rnd, -1, 1));
  PetscCall(PetscRandomSetSeed(rnd, 11));
  PetscCall(PetscRandomSeed(rnd));
  for (PetscInt c = 0; c < ncopies; c++) {
    for (PetscInt v = 0; v < nv; v++) {
      PetscReal *p = &xyz[3 * (c * nv + v)], r[3];
      for (int d = 0; d < 3; d++) PetscCall(PetscRandomGetValueReal(rnd, &r[d]));
      p[0] = x[3 * v] + jitter * L * r[0];
      p[1] = x[3 * v + 1] + jitter * L * r[1];
      p[2] = x[3 * v + 2] + z[c] + bump * PetscSinReal(2 * PETSC_PI * x[3 * v] / L + c) * PetscCosReal(2 * PETSC_PI * x[3 * v + 1] / L - 0.5 * c) + jitter * L * r[2];
    }
    for (PetscInt f = 0; f < nf; f++) {
      for (int k = 0; k < 3; k++) fv2[3 * (c * nf + f) + k] = fv[3 * f + k] + c * nv;
      for (int k = 0; k < 9; k++) fo2[9 * (c * nf + f) + k] = fo[9 * f + k];
    }
  }
  PetscCall(PetscRandomDestroy(&rnd));
  PetscCall(VecRestoreArrayRead(X, &x));
  PetscCall(ErmMeshCreate(PETSC_COMM_WORLD, mesh));
  PetscCall(ErmMeshSetCell(*mesh, Lc, per));
  PetscCall(ErmMeshSetVertices(*mesh, nv * ncopies, xyz, NULL));
  PetscCall(ErmMeshSetFaces(*mesh, nf * ncopies, fv2, fo2));
  PetscCall(ErmMeshSetUp(*mesh));
  PetscCall(PetscFree3(xyz, fv2, fo2));
  PetscCall(ErmMeshDestroy(&flat));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode MakeEnergy(ErmMesh mesh, PetscReal B, PetscReal Delta, PetscReal cutoff, ErmEnergy *energy)
{
  PetscFunctionBeginUser;
  PetscCall(SetOpt("-kappa", 0));
  PetscCall(SetOpt("-B", B));
  PetscCall(SetOpt("-Delta", Delta));
  PetscCall(SetOpt("-selfavoid_cutoff", cutoff));
  PetscCall(ErmEnergyCreate(mesh, energy));
  PetscCall(ErmEnergySetFromOptions(*energy));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Gradient and Hessian against central differences (as tests/unit/test_energy_fd.c), and MatFDColoring. */
static PetscErrorCode CheckDerivatives(ErmEnergy energy, ErmMesh mesh, const char *label)
{
  ErmFDErrors r;
  PetscInt    nhits, nv;
  PetscReal   dmin, dmax;

  PetscFunctionBeginUser;
  PetscCall(ErmFDCheck(energy, mesh, 1e-6, &r));
  PetscCall(ErmSelfavoidGetLastSearch(NULL, NULL, &nhits, &dmin, &dmax));
  PetscCall(ErmMeshGetSizes(mesh, &nv, NULL, NULL, NULL));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%-34s %3" PetscInt_FMT "/%3" PetscInt_FMT " vertices hit, delta in [%.4f, %.4f]; E = %-12.6g |g|inf %-9.3g grad rel err %.2e  Hessian rel err %.2e (|H|_F %.4g), MatFDColoring %.2e\n", label, nhits, nv, (double)dmin, (double)dmax, (double)r.E, (double)r.gmax, (double)r.gerr, (double)r.herr, (double)r.hnorm, (double)r.fdnorm));
  CHECK(nhits > 0 && r.E != 0, "%s: nothing interacts", label);
  CHECK(r.gerr < 1e-6, "%s: gradient relative error %g >= 1e-6", label, (double)r.gerr);
  CHECK(r.herr < 1e-5, "%s: Hessian relative error %g >= 1e-5", label, (double)r.herr);
  CHECK(r.fdnorm < 1e-5, "%s: MatFDColoring Hessian relative error %g", label, (double)r.fdnorm);
  CHECK(r.rerr <= 1e-14, "%s: the Hessian assembled again into the same matrix (contacts set directly, the rest by copy) differs by %g (relative)", label, (double)r.rerr);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* (1) and (4): two bumpy jittered sheets; derivatives; translations across bins and lattice shifts;
   a Hessian matrix reused after the contact set changed */
static PetscErrorCode TestTwoSheets(void)
{
  const PetscReal z[2] = {0.4, 0.62};
  ErmMesh         mesh;
  ErmEnergy       energy;
  Vec             X, X0, Xt;
  PetscReal       E0, E1, w[3];
  PetscInt        nb[3], h0, h1;

  PetscFunctionBeginUser;
  PetscCall(BuildSheets(3, 1.0, 2, z, 0.01, 0.03, &mesh));
  PetscCall(MakeEnergy(mesh, 1.3, 0.15, 0.4, &energy));
  PetscCall(ErmEnergySetOnly(energy, "selfavoid"));
  PetscCall(CheckDerivatives(energy, mesh, "two bumpy sheets (level 3)"));

  /* (4) translations that move every vertex across bin boundaries, and lattice shifts */
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(VecDuplicate(X, &X0));
  PetscCall(VecCopy(X, X0));
  PetscCall(VecDuplicate(X, &Xt));
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, X0, &E0, NULL));
  PetscCall(ErmSelfavoidGetLastSearch(w, nb, &h0, NULL, NULL));
  for (int trial = 0; trial < 3; trial++) {
    const PetscReal sh[3][3] = {
      {0.37 * w[0], 0.61 * w[1], 0.29 * w[2]},
      {1.5 * w[0],  -2.5 * w[1], 3.5 * w[2] },
      {0.123,       0.456,       -0.789     }
    };
    PetscScalar *xa;
    PetscInt     nloc;
    PetscCall(VecCopy(X0, Xt));
    PetscCall(VecGetArray(Xt, &xa));
    PetscCall(VecGetLocalSize(Xt, &nloc));
    for (PetscInt i = 0; i < nloc; i++) xa[i] += sh[trial][i % 3];
    PetscCall(VecRestoreArray(Xt, &xa));
    PetscCall(ErmEnergyComputeObjectiveGradient(energy, Xt, &E1, NULL));
    PetscCall(ErmSelfavoidGetLastSearch(NULL, NULL, &h1, NULL, NULL));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "translation (%.4f, %.4f, %.4f), bins of %.4f x %.4f x %.4f (%" PetscInt_FMT "^3): E %.15g -> %.15g (rel %.1e), hits %" PetscInt_FMT " -> %" PetscInt_FMT "\n", (double)sh[trial][0], (double)sh[trial][1], (double)sh[trial][2], (double)w[0], (double)w[1], (double)w[2], nb[0], (double)E0, (double)E1, (double)(PetscAbsReal(E1 - E0) / PetscAbsReal(E0)), h0, h1));
    CHECK(PetscAbsReal(E1 - E0) <= 1e-12 * PetscAbsReal(E0) && h0 == h1, "translation changes the energy %.15g -> %.15g", (double)E0, (double)E1);
  }
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, X0, &E0, NULL));
  {
    PetscInt nv, k[3] = {1, -1, 2};
    PetscCall(ErmMeshGetSizes(mesh, &nv, NULL, NULL, NULL));
    for (PetscInt v = 0; v < nv; v += 7) PetscCall(ErmMeshShiftVertex(mesh, v, k));
    PetscCall(ErmMeshGetCoordinates(mesh, &X));
    PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &E1, NULL));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "lattice shift (1, -1, 2) of every 7th vertex: E %.15g -> %.15g (rel %.1e)\n", (double)E0, (double)E1, (double)(PetscAbsReal(E1 - E0) / PetscAbsReal(E0))));
    CHECK(PetscAbsReal(E1 - E0) <= 1e-12 * PetscAbsReal(E0), "lattice shift changes the energy %.15g -> %.15g", (double)E0, (double)E1);
    k[0] = -1, k[1] = 1, k[2] = -2;
    for (PetscInt v = 0; v < nv; v += 7) PetscCall(ErmMeshShiftVertex(mesh, v, k));
  }

  /* A Hessian matrix made for other contacts stays correct (new nonzeros are allowed) */
  {
    Mat       Hold, Hnew;
    PetscReal diff, nrm;
    PetscInt  nv;
    PetscScalar *xa;
    PetscCall(ErmEnergyCreateHessianMatrix(energy, &Hold));
    PetscCall(VecCopy(X0, Xt));
    PetscCall(ErmMeshGetSizes(mesh, &nv, NULL, NULL, NULL));
    PetscCall(VecGetArray(Xt, &xa));
    for (PetscInt v = nv / 2; v < nv; v++) xa[3 * v] += 0.31, xa[3 * v + 1] += 0.17; /* slide the upper sheet */
    PetscCall(VecRestoreArray(Xt, &xa));
    PetscCall(ErmEnergyComputeHessian(energy, Xt, Hold));
    PetscCall(ErmEnergyCreateHessianMatrix(energy, &Hnew));
    PetscCall(ErmEnergyComputeHessian(energy, Xt, Hnew));
    PetscCall(MatNorm(Hnew, NORM_FROBENIUS, &nrm));
    PetscCall(MatAXPY(Hold, -1, Hnew, DIFFERENT_NONZERO_PATTERN));
    PetscCall(MatNorm(Hold, NORM_FROBENIUS, &diff));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "Hessian on a matrix preallocated for other contacts vs a fresh one: rel diff %.1e\n", (double)(diff / nrm)));
    CHECK(diff <= 1e-14 * nrm, "reused Hessian matrix differs: %g", (double)(diff / nrm));
    PetscCall(MatDestroy(&Hold));
    PetscCall(MatDestroy(&Hnew));
  }
  PetscCall(VecDestroy(&X0));
  PetscCall(VecDestroy(&Xt));
  PetscCall(ErmEnergyDestroy(&energy));
  PetscCall(ErmMeshDestroy(&mesh));

  /* a coarse 2 x 2 periodic sheet: 2-rings wrap around the cell; each vertex sees its own image */
  {
    const PetscReal zc[1] = {0.3};
    PetscCall(BuildSheets(1, 1.0, 1, zc, 0.03, 0.05, &mesh));
    PetscCall(MakeEnergy(mesh, 0.7, 0.8, 1.4, &energy));
    PetscCall(ErmEnergySetOnly(energy, "selfavoid"));
    PetscCall(CheckDerivatives(energy, mesh, "coarse 2x2 sheet vs own image"));
    PetscCall(ErmEnergyDestroy(&energy));
    PetscCall(ErmMeshDestroy(&mesh));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* (2) a flat sheet and its periodic image at Lz; (3) two parallel sheets at s */
static PetscErrorCode TestFlat(void)
{
  const PetscReal B = 1.7, Delta0 = 0.5;

  PetscFunctionBeginUser;
  /* levels 1-3, then cutoffs 3 Delta of 150 and 1.5e8 periods: the walk stops at the image; at
     Delta = 1e8 the image is 2e-8 Delta away, i.e. in contact (bad geometry, reported at once) */
  for (PetscInt c = 0; c < 5; c++) {
    const PetscInt  level = c < 3 ? c + 1 : 2;
    const PetscReal Lz = 2, z[1] = {0}, Delta = c < 3 ? Delta0 : (c == 3 ? 100 : 1e8), cut = c < 3 ? 1.25 * Lz : 3 * Delta;
    char            bad[256];
    ErmMesh         mesh;
    ErmEnergy       energy;
    Vec             X;
    PetscReal       E, Eex, dmin, dmax;
    PetscInt        nhits, nv;
    PetscCall(BuildSheets(level, Lz, 1, z, 0, 0, &mesh));
    PetscCall(MakeEnergy(mesh, B, Delta, cut, &energy));
    PetscCall(ErmMeshGetCoordinates(mesh, &X));
    PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &E, NULL));
    PetscCall(ErmSelfavoidGetLastSearch(NULL, NULL, &nhits, &dmin, &dmax));
    PetscCall(ErmMeshGetSizes(mesh, &nv, NULL, NULL, NULL));
    Eex = 4 * B * Lz * Lz * LJ(Delta, Lz);
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "flat sheet level %" PetscInt_FMT ", Delta %g, in a cube of side %g: %" PetscInt_FMT "/%" PetscInt_FMT " hits, delta in [%.17g, %.17g]; E = %.16g, 4 B A phi(Lz) = %.16g (rel %.1e)\n", level, (double)Delta, (double)Lz, nhits, nv, (double)dmin, (double)dmax, (double)E, (double)Eex, (double)(PetscAbsReal(E - Eex) / PetscAbsReal(Eex))));
    PetscCall(ErmEnergyGetBadGeometry(energy, bad, sizeof(bad)));
    CHECK(nhits == nv && dmin == Lz && dmax == Lz, "flat level %" PetscInt_FMT ": not every delta is Lz", level);
    if (c < 4) CHECK(PetscAbsReal(E - Eex) <= 1e-12 * PetscAbsReal(Eex), "flat level %" PetscInt_FMT ": energy %.16g != %.16g", level, (double)E, (double)Eex);
    else CHECK(E >= PETSC_INFINITY && strstr(bad, "in contact"), "Delta 1e8: the image at 2e-8 Delta not reported as contact (E %g, \"%s\")", (double)E, bad);
    PetscCall(ErmEnergyDestroy(&energy));
    PetscCall(ErmMeshDestroy(&mesh));
  }
  {
    const PetscReal Lz = 1, s = 0.3, z[2] = {0, s};
    ErmMesh         mesh;
    ErmEnergy       energy;
    Vec             X, G;
    PetscReal       E, Eex, dmin, dmax, gn;
    PetscInt        nhits, nv;
    PetscCall(BuildSheets(3, Lz, 2, z, 0, 0, &mesh));
    PetscCall(MakeEnergy(mesh, B, 0.25, 1.5 * s, &energy));
    PetscCall(ErmMeshGetCoordinates(mesh, &X));
    PetscCall(VecDuplicate(X, &G));
    PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &E, G));
    PetscCall(VecNorm(G, NORM_INFINITY, &gn));
    PetscCall(ErmSelfavoidGetLastSearch(NULL, NULL, &nhits, &dmin, &dmax));
    PetscCall(ErmMeshGetSizes(mesh, &nv, NULL, NULL, NULL));
    /* every vertex of each sheet sees the other sheet at s; each sheet's dual areas sum to Lz^2 */
    Eex = 2 * 4 * B * Lz * Lz * LJ(0.25, s);
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "two parallel sheets at s = %g in Lz = %g: %" PetscInt_FMT "/%" PetscInt_FMT " hits, delta in [%.17g, %.17g]; E = %.16g, 2 x 4 B A phi(s) = %.16g (rel %.1e); |g|inf %.3g\n", (double)s, (double)Lz, nhits, nv, (double)dmin, (double)dmax, (double)E, (double)Eex, (double)(PetscAbsReal(E - Eex) / PetscAbsReal(Eex)), (double)gn));
    CHECK(nhits == nv && PetscAbsReal(dmin - s) <= 1e-15 && PetscAbsReal(dmax - s) <= 1e-15, "parallel sheets: not every delta is s");
    CHECK(PetscAbsReal(E - Eex) <= 1e-12 * PetscAbsReal(Eex), "parallel sheets: energy %.16g != %.16g", (double)E, (double)Eex);
    PetscCall(VecDestroy(&G));
    PetscCall(ErmEnergyDestroy(&energy));
    PetscCall(ErmMeshDestroy(&mesh));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* (5) only what the scene needs */
static PetscErrorCode TestNeeded(void)
{
  ErmSurfaceParams sp;
  ErmMesh          mesh, sphere;
  ErmEnergy        energy;
  PetscBool        built;
  PetscReal        E;
  PetscInt         builds0, builds1;
  Vec              X;

  PetscFunctionBeginUser;
  PetscCall(ErmSelfavoidGetBuildCount(&builds0));
  PetscCall(ErmSurfaceParamsDefault(&sp));
  sp.refine = 3;
  PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "sphere", &sp, &sphere));
  PetscCall(SetOpt("-kappa", 5));
  PetscCall(SetOpt("-B", 0));
  PetscCall(ErmEnergyCreate(sphere, &energy));
  PetscCall(ErmEnergySetFromOptions(energy));
  PetscCall(ErmMeshGetCoordinates(sphere, &X));
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &E, NULL));
  PetscCall(ErmEnergyGetTermEnergy(energy, "selfavoid", &built, &E));
  PetscCall(ErmSelfavoidGetBuildCount(&builds1));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "bending-only sphere (B = 0): selfavoid %s, search structure built %" PetscInt_FMT " times\n", built ? "built" : "not built", builds1));
  CHECK(!built && builds0 == 0 && builds1 == 0, "a bending-only scene built the selfavoid search (%" PetscInt_FMT " builds)", builds1);
  PetscCall(ErmEnergyDestroy(&energy));
  {
    /* the same unit sphere alone in a periodic cell of side 10, B > 0, default cutoff 3 Delta */
    PetscInt           nv, nf;
    const PetscInt    *fv;
    const ErmOffset   *fo;
    const PetscScalar *x;
    PetscReal          L[3] = {10, 10, 10};
    PetscBool          per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_TRUE};
    PetscCall(ErmMeshGetSizes(sphere, &nv, &nf, NULL, NULL));
    PetscCall(ErmMeshGetFaces(sphere, &fv, &fo));
    PetscCall(VecGetArrayRead(X, &x));
    PetscCall(ErmMeshCreate(PETSC_COMM_WORLD, &mesh));
    PetscCall(ErmMeshSetCell(mesh, L, per));
    PetscCall(ErmMeshSetVertices(mesh, nv, x, NULL));
    PetscCall(ErmMeshSetFaces(mesh, nf, fv, NULL));
    PetscCall(ErmMeshSetUp(mesh));
    PetscCall(VecRestoreArrayRead(X, &x));
    PetscCall(SetOpt("-B", 1));
    PetscCall(PetscOptionsClearValue(NULL, "-selfavoid_cutoff"));
    PetscCall(SetOpt("-Delta", 0.1));
    PetscCall(ErmEnergyCreate(mesh, &energy));
    PetscCall(ErmEnergySetFromOptions(energy));
    PetscCall(ErmMeshGetCoordinates(mesh, &X));
    PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &E, NULL));
    PetscCall(ErmEnergyGetTermEnergy(energy, "selfavoid", &built, &E));
    PetscCall(ErmSelfavoidGetBuildCount(&builds0));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "unit sphere alone in a cell of side 10, B = 1, cutoff 0.3: selfavoid %s (energy %g), search built %" PetscInt_FMT " time(s) (one evaluation)\n", built ? "built" : "not built", (double)E, builds0 - builds1));
    /* built with B > 0 whatever the coordinates (the energy must not depend on the start shape) */
    CHECK(built && E == 0 && builds0 - builds1 == 1, "lone sphere: selfavoid not built, not zero, or searched more than once per configuration");
    PetscCall(ErmEnergyDestroy(&energy));
    PetscCall(ErmMeshDestroy(&mesh));
  }
  PetscCall(ErmMeshDestroy(&sphere));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* (6) layers in contact: bad geometry with a message, an infinite (not NaN) energy */
static PetscErrorCode TestContact(void)
{
  const PetscReal z[2] = {0, 1e-6};
  ErmMesh         mesh;
  ErmEnergy       energy;
  Vec             X;
  PetscReal       E;
  char            bad[256];

  PetscFunctionBeginUser;
  PetscCall(BuildSheets(2, 1.0, 2, z, 0, 0, &mesh));
  PetscCall(MakeEnergy(mesh, 1, 0.1, 0.3, &energy));
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &E, NULL));
  PetscCall(ErmEnergyGetBadGeometry(energy, bad, sizeof(bad)));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "sheets 1e-6 apart: E = %g, bad geometry \"%s\"\n", (double)E, bad));
  CHECK(!PetscIsNanReal(E) && E >= PETSC_INFINITY && strstr(bad, "in contact"), "contact not reported as bad geometry (E %g, \"%s\")", (double)E, bad);
  PetscCall(ErmEnergyDestroy(&energy));
  PetscCall(ErmMeshDestroy(&mesh));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* (7) a cutoff of many periods (Delta >> cell): the walk is bounded; a normal that meets nothing
   within 64 periods is refused with a message naming -Delta, never a walk of ~1e9 bins. A regular
   octahedron of radius 0.01, turned so its vertex normals are not lattice directions, in a periodic
   cube of side 1: a normal passes within 0.01 of an image only every ~3000 periods. */
static PetscErrorCode TestFarCutoff(void)
{
  const PetscReal  r = 0.01, L[3] = {1, 1, 1}, a = 0.3, b = 0.7;
  const PetscInt   fv[] = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  const PetscBool  per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_TRUE};
  const PetscReal  e[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  PetscReal        xyz[18], E;
  ErmMesh          mesh;
  ErmEnergy        energy;
  Vec              X;
  PetscErrorCode   ierr;
  PetscMPIInt      rank;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
  for (int v = 0; v < 6; v++) { /* rotation by a about z, then b about x; centred in the cell */
    const PetscReal p0 = PetscCosReal(a) * e[v][0] - PetscSinReal(a) * e[v][1], p1 = PetscSinReal(a) * e[v][0] + PetscCosReal(a) * e[v][1], p2 = e[v][2];
    xyz[3 * v]     = 0.5 + r * p0;
    xyz[3 * v + 1] = 0.5 + r * (PetscCosReal(b) * p1 - PetscSinReal(b) * p2);
    xyz[3 * v + 2] = 0.5 + r * (PetscSinReal(b) * p1 + PetscCosReal(b) * p2);
  }
  PetscCall(ErmMeshCreateFromArrays(PETSC_COMM_WORLD, L, per, rank ? 0 : 6, xyz, NULL, rank ? 0 : 8, fv, NULL, 0, NULL, NULL, &mesh));
  PetscCall(MakeEnergy(mesh, 1, 100, 300, &energy));
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
  ierr = ErmEnergyComputeObjectiveGradient(energy, X, &E, NULL);
  PetscCall(PetscPopErrorHandler());
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "octahedron of radius %g in a unit cube, -Delta 100, cutoff 300: error %d (expected %d, the refusal)\n", (double)r, (int)ierr, (int)PETSC_ERR_ARG_OUTOFRANGE));
  CHECK(ierr == PETSC_ERR_ARG_OUTOFRANGE, "a cutoff of 300 periods with no crossing was not refused (error %d)", (int)ierr);
  PetscCall(ErmEnergyDestroy(&energy));
  PetscCall(ErmMeshDestroy(&mesh));
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  PetscCall(ErmInitialize());
  PetscCall(TestNeeded()); /* first: the build counter starts at 0 */
  PetscCall(TestFlat());
  PetscCall(TestTwoSheets());
  PetscCall(TestContact());
  PetscCall(TestFarCutoff());
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s: %d failures\n", nfail ? "FAILED" : "PASSED", nfail));
  PetscCall(PetscFinalize());
  return nfail ? 1 : 0;
}
