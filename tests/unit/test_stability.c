/* Stability (issue "Stability and fluctuation spectra with SLEPc"):
   (a) flat periodic structured sheet: the lowest 20 eigenvalues of K v = lambda M v equal the
       discrete symbol kappa Lam^2 + mu Lam, Lam = (4/h^2)[sin^2(qx h/2) + sin^2(qy h/2)], and
       converge to kappa q^4 + mu q^2 with the measured order;
   (b) mu < 0: negative modes = lattice wavevectors with kappa Lam + mu < 0 (inertia and eigensolver);
   (c) sphere (icosphere level 3, kappa 1, mu 1, p = 2 mu / R): one negative (breathing) mode
       unconstrained, stable at fixed volume; the multiplier of the constraint recovers p;
   (d) ln prod lambda (bordered LDL^T determinant) = sum over q != 0 of ln(symbol);
   (e) -stability_vtu: a VTU file with the mode fields;
   (f) marginal count with -stability_tol between symbol clusters: the count at +tol equals the
       number of symbol values <= tol, from the eigensolver's spectrum when that reaches above tol
       and from an LDL^T at +tol otherwise (-stability_index, or nev smaller than the count). */
#include <ermorph.h>
#include "test_check.h"
#include <slepcsys.h>


static int CompareReal(const void *a, const void *b)
{
  PetscReal x = *(const PetscReal *)a, y = *(const PetscReal *)b;
  return (x > y) - (x < y);
}

static PetscErrorCode SetParams(const char *kappa, const char *mu, const char *p)
{
  PetscFunctionBeginUser;
  PetscCall(PetscOptionsSetValue(NULL, "-kappa", kappa));
  PetscCall(PetscOptionsSetValue(NULL, "-kappa_G", "0"));
  PetscCall(PetscOptionsSetValue(NULL, "-mu", mu));
  PetscCall(PetscOptionsSetValue(NULL, "-pressure", p));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Build the surface and energy, run the stability analysis. */
static PetscErrorCode Run(const char *surface, PetscInt level, PetscInt nev, PetscBool index_only, PetscBool constrain, const char *vtu, ErmMesh *mesh, ErmEnergy *energy, ErmStability *stab)
{
  ErmSurfaceParams p;

  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceParamsDefault(&p));
  p.refine = level;
  if (!strcmp(surface, "sphere")) p.radius = 1;
  else p.length = 1;
  PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, surface, &p, mesh));
  PetscCall(ErmEnergyCreate(*mesh, energy));
  PetscCall(ErmEnergySetFromOptions(*energy));
  PetscCall(ErmStabilityCreate(*energy, stab));
  PetscCall(ErmStabilitySetFromOptions(*stab));
  PetscCall(ErmStabilitySetNev(*stab, nev));
  PetscCall(ErmStabilitySetIndexOnly(*stab, index_only));
  if (constrain) PetscCall(ErmStabilitySetConstraint(*stab, NULL));
  PetscCall(ErmStabilitySolve(*stab));
  if (vtu) PetscCall(ErmStabilityWriteVTU(*stab, vtu));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode Done(ErmMesh *mesh, ErmEnergy *energy, ErmStability *stab)
{
  PetscFunctionBeginUser;
  PetscCall(ErmStabilityDestroy(stab));
  PetscCall(ErmEnergyDestroy(energy));
  PetscCall(ErmMeshDestroy(mesh));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The discrete symbol over the N x N lattice, q != 0, ascending. */
static PetscErrorCode Symbol(PetscInt N, PetscReal kappa, PetscReal mu, PetscReal **sym)
{
  const PetscReal h = 1.0 / N;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(N * N - 1, sym));
  for (PetscInt a = 0, k = 0; a < N; a++)
    for (PetscInt b = 0; b < N; b++) {
      PetscReal Lam;
      if (!a && !b) continue;
      Lam       = 4 / (h * h) * (PetscSqr(PetscSinReal(PETSC_PI * a * h)) + PetscSqr(PetscSinReal(PETSC_PI * b * h)));
      (*sym)[k++] = kappa * Lam * Lam + mu * Lam;
    }
  qsort(*sym, N * N - 1, sizeof(PetscReal), CompareReal);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FlatSymbol(void)
{
  const PetscReal  kappa = 1, mu = 0.5;
  ErmMesh          mesh;
  ErmEnergy        energy;
  ErmStability     stab;
  ErmStabilityInfo info;
  PetscInt         n, N = 16;
  const PetscReal *lam, *res;
  PetscReal       *sym, maxerr = 0, logsum = 0, vtu_ok = 0;
  const char      *vtu = "test_stability_modes.vtu";

  PetscFunctionBeginUser;
  PetscCall(SetParams("1", "0.5", "0"));
  PetscCall(Run("flat", 4, 20, PETSC_FALSE, PETSC_FALSE, vtu, &mesh, &energy, &stab));
  PetscCall(ErmStabilityGetInfo(stab, &info));
  PetscCall(ErmStabilityGetEigenvalues(stab, &n, &lam, &res));
  PetscCall(Symbol(N, kappa, mu, &sym));
  CHECK(n == 20, "flat: %" PetscInt_FMT " eigenvalues computed, 20 asked", n);
  for (PetscInt i = 0; i < PetscMin(n, 20); i++) maxerr = PetscMax(maxerr, PetscAbsReal(lam[i] - sym[i]) / sym[i]);
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "(a) flat level 4, kappa 1, mu 0.5: lowest 20 eigenvalues vs kappa Lam^2 + mu Lam: max relative error %.3e (lambda_1 %.15g, symbol %.15g, residual %.2e)\n", (double)maxerr, (double)lam[0], (double)sym[0], (double)res[0]));
  CHECK(maxerr < 1e-8, "flat: eigenvalues differ from the discrete symbol by %g (relative)", (double)maxerr);
  CHECK(info.stable && info.negative_modes == 0 && info.marginal_modes == 0, "flat: verdict %s", info.verdict);
  CHECK(info.deflated_modes == 1, "flat: %" PetscInt_FMT " translations deflated, expected 1 (z)", info.deflated_modes);
  /* (d) */
  for (PetscInt i = 0; i < N * N - 1; i++) logsum += PetscLogReal(sym[i]);
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "(d) ln prod lambda from the LDL^T determinant %.15g, sum of ln(symbol) %.15g, relative difference %.3e; F_fluct %.12g kT\n", (double)info.log_det, (double)logsum, (double)(PetscAbsReal(info.log_det - logsum) / PetscAbsReal(logsum)), (double)info.fluctuation_free_energy));
  CHECK(PetscAbsReal(info.log_det - logsum) <= 1e-8 * PetscAbsReal(logsum), "flat: ln det %g vs %g", (double)info.log_det, (double)logsum);
  CHECK(PetscAbsReal(info.fluctuation_free_energy - (0.5 * logsum - 0.5 * (N * N - 1) * PetscLogReal(2 * PETSC_PI))) <= 1e-8 * PetscAbsReal(logsum), "flat: fluctuation free energy %g", (double)info.fluctuation_free_energy);
  PetscCall(PetscFree(sym));
  PetscCall(Done(&mesh, &energy, &stab));
  /* (e) */
  {
    PetscMPIInt rank;
    PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
    if (rank == 0) {
      FILE *fp = fopen(vtu, "r");
      char  line[4096];
      int   found = 0;
      if (fp) {
        while (fgets(line, sizeof(line), fp))
          if (strstr(line, "Name=\"mode_0\"") || strstr(line, "Name=\"mode_19\"")) found++;
        fclose(fp);
      }
      vtu_ok = found == 2;
      remove(vtu);
    }
    PetscCallMPI(MPI_Bcast(&vtu_ok, 1, MPIU_REAL, 0, PETSC_COMM_WORLD));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "(e) %s has the point fields mode_0 .. mode_19: %s\n", vtu, vtu_ok ? "yes" : "no"));
    CHECK(vtu_ok, "flat: the VTU file lacks the mode fields");
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FlatConvergence(void)
{
  const PetscReal kappa = 1, mu = 0.5, q = 2 * PETSC_PI, exact = kappa * q * q * q * q + mu * q * q;
  PetscReal       err[8];

  PetscFunctionBeginUser;
  PetscCall(SetParams("1", "0.5", "0"));
  for (PetscInt N = 3; N <= 7; N++) {
    ErmMesh          mesh;
    ErmEnergy        energy;
    ErmStability     stab;
    PetscInt         n;
    const PetscReal *lam;
    PetscCall(Run("flat", N, 4, PETSC_FALSE, PETSC_FALSE, NULL, &mesh, &energy, &stab));
    PetscCall(ErmStabilityGetEigenvalues(stab, &n, &lam, NULL));
    err[N] = PetscAbsReal(lam[0] - exact) / exact;
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "(a) level %" PetscInt_FMT " (h = 1/%d): lambda_1 %.12g, kappa q^4 + mu q^2 = %.12g, relative error %.3e", N, 1 << N, (double)lam[0], (double)exact, (double)err[N]));
    if (N > 3) PetscCall(PetscPrintf(PETSC_COMM_WORLD, ", order %.3f", (double)PetscLog2Real(err[N - 1] / err[N])));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "\n"));
    PetscCall(Done(&mesh, &energy, &stab));
  }
  CHECK(PetscAbsReal(PetscLog2Real(err[6] / err[7]) - 2) < 0.05, "flat: order of convergence %g, expected 2", (double)PetscLog2Real(err[6] / err[7]));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FlatNegative(void)
{
  const PetscReal  kappa = 1, mu = -100, h = 1.0 / 16;
  PetscInt         expect = 0, neg_eig = 0, n;
  PetscReal        lowest;
  const PetscReal *lam;
  ErmMesh          mesh;
  ErmEnergy        energy;
  ErmStability     stab;
  ErmStabilityInfo info, info2;

  PetscFunctionBeginUser;
  for (PetscInt a = 0; a < 16; a++)
    for (PetscInt b = 0; b < 16; b++) {
      PetscReal Lam = 4 / (h * h) * (PetscSqr(PetscSinReal(PETSC_PI * a * h)) + PetscSqr(PetscSinReal(PETSC_PI * b * h)));
      if ((a || b) && kappa * Lam + mu < 0) expect++;
    }
  PetscCall(SetParams("1", "-100", "0"));
  PetscCall(Run("flat", 4, expect + 4, PETSC_FALSE, PETSC_FALSE, NULL, &mesh, &energy, &stab));
  PetscCall(ErmStabilityGetInfo(stab, &info));
  PetscCall(ErmStabilityGetEigenvalues(stab, &n, &lam, NULL));
  for (PetscInt i = 0; i < n; i++)
    if (lam[i] < -info.tolerance) neg_eig++;
  lowest = n ? lam[0] : 0;
  PetscCall(Done(&mesh, &energy, &stab));
  PetscCall(Run("flat", 4, 1, PETSC_TRUE, PETSC_FALSE, NULL, &mesh, &energy, &stab));
  PetscCall(ErmStabilityGetInfo(stab, &info2));
  PetscCall(Done(&mesh, &energy, &stab));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "(b) flat level 4, kappa 1, mu -100: wavevectors with kappa Lam + mu < 0: %" PetscInt_FMT "; eigensolver %" PetscInt_FMT " negative (lowest %.10g, shift %.6g), inertia %" PetscInt_FMT " (with eigensolver) and %" PetscInt_FMT " (-stability_index); verdict \"%s\"\n", expect, neg_eig, (double)lowest, (double)info.sigma, info.negative_modes, info2.negative_modes, info2.verdict));
  CHECK(expect == 8, "flat: expected 8 unstable wavevectors, counted %" PetscInt_FMT, expect);
  CHECK(neg_eig == expect && info.negative_modes == expect && info2.negative_modes == expect, "flat mu < 0: negative modes %" PetscInt_FMT " / %" PetscInt_FMT " / %" PetscInt_FMT ", expected %" PetscInt_FMT, neg_eig, info.negative_modes, info2.negative_modes, expect);
  CHECK(!info2.stable, "flat mu < 0 reported stable");
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FlatMarginal(void)
{
  const PetscInt  N = 16;
  const PetscReal tol = 5000; /* between the symbol clusters at level 4 */
  PetscReal      *sym;
  PetscInt        expect = 0;
  char            tols[32];

  PetscFunctionBeginUser;
  PetscCall(SetParams("1", "0.5", "0"));
  PetscCall(Symbol(N, 1, 0.5, &sym));
  for (PetscInt i = 0; i < N * N - 1; i++)
    if (sym[i] <= tol) expect++;
  PetscCheck(expect > 0 && sym[expect] > 1.01 * tol, PETSC_COMM_WORLD, PETSC_ERR_PLIB, "test setup: tol %g is not between symbol clusters", (double)tol);
  PetscCall(PetscSNPrintf(tols, sizeof(tols), "%g", (double)tol));
  PetscCall(PetscOptionsSetValue(NULL, "-stability_tol", tols));
  for (int c = 0; c < 3; c++) {
    const PetscInt   nev = c == 1 ? expect - 2 : expect + 4; /* c = 1: the spectrum stops below tol */
    ErmMesh          mesh;
    ErmEnergy        energy;
    ErmStability     stab;
    ErmStabilityInfo info;
    PetscCall(Run("flat", 4, nev, c == 2 ? PETSC_TRUE : PETSC_FALSE, PETSC_FALSE, NULL, &mesh, &energy, &stab));
    PetscCall(ErmStabilityGetInfo(stab, &info));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "(f) flat level 4, tol %g, %s: marginal %" PetscInt_FMT ", symbol values <= tol %" PetscInt_FMT "; verdict \"%s\"\n", (double)tol, c == 2 ? "index only" : (c == 1 ? "nev below the count" : "nev above the count"), info.marginal_modes, expect, info.verdict));
    CHECK(info.marginal_modes == expect && info.negative_modes == 0 && !info.stable, "flat marginal (case %d): %" PetscInt_FMT " marginal, expected %" PetscInt_FMT, c, info.marginal_modes, expect);
    CHECK(PetscIsNanReal(info.log_det), "flat marginal: no determinant is reported for a marginal state (got %g)", (double)info.log_det);
    PetscCall(Done(&mesh, &energy, &stab));
  }
  PetscCall(PetscOptionsClearValue(NULL, "-stability_tol"));
  PetscCall(PetscFree(sym));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode Sphere(void)
{
  ErmMesh          mesh;
  ErmEnergy        energy;
  ErmStability     stab;
  ErmStabilityInfo info;
  PetscInt         n, n2;
  const PetscReal *lam, *lam2;
  PetscReal        l1[12];

  PetscFunctionBeginUser;
  /* bending only, as loaded */
  PetscCall(SetParams("1", "0", "0"));
  PetscCall(Run("sphere", 3, 12, PETSC_FALSE, PETSC_FALSE, NULL, &mesh, &energy, &stab));
  PetscCall(ErmStabilityGetInfo(stab, &info));
  PetscCall(ErmStabilityGetEigenvalues(stab, &n, &lam, NULL));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "(c) icosphere level 3, bending only, as loaded: %s, %" PetscInt_FMT " symmetry directions removed (the translations: its rotations are tangential, its conformal maps dependent); lowest eigenvalues", info.verdict, info.deflated_modes));
  for (PetscInt i = 0; i < n; i++) PetscCall(PetscPrintf(PETSC_COMM_WORLD, " %.6g", (double)lam[i]));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "\n"));
  CHECK(info.deflated_modes == 3 && info.deflated_rotations == 0 && info.deflated_conformal == 0, "sphere: %" PetscInt_FMT " symmetry directions removed, expected the 3 translations", info.deflated_modes);
  PetscCall(Done(&mesh, &energy, &stab));

  /* bending + tension + Laplace pressure p = 2 mu / R: unconstrained, one breathing mode < 0 */
  PetscCall(SetParams("1", "1", "2"));
  PetscCall(Run("sphere", 3, 12, PETSC_FALSE, PETSC_FALSE, NULL, &mesh, &energy, &stab));
  PetscCall(ErmStabilityGetInfo(stab, &info));
  PetscCall(ErmStabilityGetEigenvalues(stab, &n, &lam, NULL));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "(c) kappa 1, mu 1, pressure 2, unconstrained: %s; lowest %.6g %.6g %.6g\n", info.verdict, (double)lam[0], (double)lam[1], (double)lam[2]));
  CHECK(info.negative_modes == 1 && lam[0] < 0 && lam[1] > 0, "sphere with tension and pressure: expected exactly one negative (breathing) mode, inertia says %" PetscInt_FMT, info.negative_modes);
  PetscCall(Done(&mesh, &energy, &stab));

  /* the same at fixed volume: stable */
  PetscCall(Run("sphere", 3, 12, PETSC_FALSE, PETSC_TRUE, NULL, &mesh, &energy, &stab));
  PetscCall(ErmStabilityGetInfo(stab, &info));
  PetscCall(ErmStabilityGetEigenvalues(stab, &n, &lam, NULL));
  for (PetscInt i = 0; i < n && i < 12; i++) l1[i] = lam[i];
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "(c) kappa 1, mu 1, pressure 2, fixed volume: %s; lowest", info.verdict));
  for (PetscInt i = 0; i < n; i++) PetscCall(PetscPrintf(PETSC_COMM_WORLD, " %.6g", (double)lam[i]));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "\n"));
  CHECK(info.stable && n == 12 && lam[0] > 0, "sphere at fixed volume: %s", info.verdict);
  PetscCall(Done(&mesh, &energy, &stab));

  /* no pressure term: the constraint's multiplier supplies it */
  PetscCall(SetParams("1", "1", "0"));
  PetscCall(Run("sphere", 3, 12, PETSC_FALSE, PETSC_TRUE, NULL, &mesh, &energy, &stab));
  PetscCall(ErmStabilityGetInfo(stab, &info));
  PetscCall(ErmStabilityGetEigenvalues(stab, &n2, &lam2, NULL));
  {
    PetscReal d = 0;
    for (PetscInt i = 0; i < PetscMin(n2, 12); i++) d = PetscMax(d, PetscAbsReal(lam2[i] - l1[i]) / PetscAbsReal(l1[i]));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "(c) kappa 1, mu 1, no pressure, fixed volume (multiplier from the gradient): %s; largest relative difference to the pressure-2 spectrum %.3e\n", info.verdict, (double)d));
    CHECK(info.stable && d < 5e-2, "sphere: the multiplier's spectrum differs by %g", (double)d);
  }
  PetscCall(Done(&mesh, &energy, &stab));
  PetscCall(SetParams("1", "0", "0"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  PetscCall(SlepcInitialize(&argc, &argv, NULL, NULL));
  PetscCall(ErmInitialize());
  PetscCall(FlatSymbol());
  PetscCall(FlatConvergence());
  PetscCall(FlatNegative());
  PetscCall(FlatMarginal());
  PetscCall(Sphere());
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s\n", nfail ? "test_stability: FAILED" : "test_stability: all checks passed"));
  PetscCall(SlepcFinalize());
  return nfail ? 1 : 0;
}
