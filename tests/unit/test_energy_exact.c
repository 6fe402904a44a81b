/* Exact cases of the energy terms (issue: energy terms, tests 2-4): the sphere's 8 pi kappa, the
   cylinder's pi kappa L / R, a flat sheet with free edges (exactly 0), the helicoid (H -> 0, area
   and Int K against their closed forms), each with its measured order of convergence. */
#include <ermorph/private/energyimpl.h>
#include "test_check.h"
#include "test_eval.h"


static PetscErrorCode Surface(const char *name, PetscInt level, PetscReal R, PetscReal r, PetscReal L, PetscReal c, ErmMesh *mesh)
{
  ErmSurfaceParams p;

  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceParamsDefault(&p));
  p.refine       = level;
  p.radius       = R;
  p.minor_radius = r;
  p.length       = L;
  p.pitch        = c;
  PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, name, &p, mesh));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode Sphere(void)
{
  const PetscReal kappa = 5, exact = 8 * PETSC_PI * kappa;
  PetscReal       err[5];
  PetscInt        lv[5];

  PetscFunctionBeginUser;
  for (PetscInt N = 2; N <= 6; N++) {
    ErmMesh   mesh;
    PetscReal E;
    PetscCall(Surface("sphere", N, 1.7, -1, -1, -1, &mesh));
    PetscCall(ErmTestTermEnergy(mesh, "bending", NULL, NULL, &E));
    lv[N - 2]  = N;
    err[N - 2] = PetscAbsReal(E - exact) / exact;
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "sphere level %" PetscInt_FMT ": bending %.10g, 8 pi kappa %.10g, relative error %.3e%s\n", N, (double)E, (double)exact, (double)err[N - 2], N > 2 ? "" : ""));
    if (N > 2) PetscCall(PetscPrintf(PETSC_COMM_WORLD, "    observed order %.2f\n", (double)(PetscLog2Real(err[N - 3] / err[N - 2]))));
    PetscCall(ErmMeshDestroy(&mesh));
  }
  for (PetscInt k = 1; k < 5; k++) CHECK(err[k] < err[k - 1], "sphere: the bending error does not decrease from level %" PetscInt_FMT " to %" PetscInt_FMT, lv[k - 1], lv[k]);
  CHECK(err[4] < 2e-3, "sphere: level 6 bending error %g >= 2e-3", (double)err[4]);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode Cylinder(void)
{
  const PetscReal kappa = 5, R = 0.8, L = 3.0, exact = PETSC_PI * kappa * L / R;
  PetscReal       err[4];

  PetscFunctionBeginUser;
  for (PetscInt N = 1; N <= 4; N++) {
    ErmMesh   mesh;
    PetscReal E;
    PetscCall(Surface("cylinder", N, R, -1, L, -1, &mesh));
    PetscCall(ErmTestTermEnergy(mesh, "bending", NULL, NULL, &E));
    err[N - 1] = PetscAbsReal(E - exact) / exact;
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "cylinder level %" PetscInt_FMT ": bending %.10g, pi kappa L/R %.10g, relative error %.3e", N, (double)E, (double)exact, (double)err[N - 1]));
    if (N > 1) PetscCall(PetscPrintf(PETSC_COMM_WORLD, ", order %.2f", (double)PetscLog2Real(err[N - 2] / err[N - 1])));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "\n"));
    PetscCall(ErmMeshDestroy(&mesh));
  }
  for (PetscInt k = 1; k < 4; k++) CHECK(err[k] < err[k - 1], "cylinder: error does not decrease at level %" PetscInt_FMT, k + 1);
  CHECK(err[3] < 5e-3, "cylinder: level 4 error %g >= 5e-3", (double)err[3]);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A jittered planar n x n patch with free edges: every interior K_i vanishes, so bending is 0. */
static PetscErrorCode FlatWithEdges(void)
{
  const PetscInt n = 12;
  PetscReal      xyz[3 * 13 * 13], L[3] = {0, 0, 0}, E;
  PetscInt       fv[6 * 12 * 12], nf = 0;
  PetscBool      per[3] = {PETSC_FALSE, PETSC_FALSE, PETSC_FALSE};
  ErmMesh        mesh;
  PetscRandom    rnd;

  PetscFunctionBeginUser;
  PetscCall(PetscRandomCreate(PETSC_COMM_SELF, &rnd));
  PetscCall(PetscRandomSetInterval(rnd, -0.25, 0.25));
  for (PetscInt j = 0; j <= n; j++)
    for (PetscInt i = 0; i <= n; i++) {
      PetscReal a, b;
      PetscCall(PetscRandomGetValueReal(rnd, &a));
      PetscCall(PetscRandomGetValueReal(rnd, &b));
      xyz[3 * (j * (n + 1) + i)]     = i + a;
      xyz[3 * (j * (n + 1) + i) + 1] = j + b;
      xyz[3 * (j * (n + 1) + i) + 2] = 0.3;
    }
  for (PetscInt j = 0; j < n; j++)
    for (PetscInt i = 0; i < n; i++) {
      PetscInt a = j * (n + 1) + i, b = a + 1, c = a + n + 2, d = a + n + 1;
      fv[3 * nf] = a, fv[3 * nf + 1] = b, fv[3 * nf + 2] = c, nf++;
      fv[3 * nf] = a, fv[3 * nf + 1] = c, fv[3 * nf + 2] = d, nf++;
    }
  PetscCall(ErmMeshCreate(PETSC_COMM_WORLD, &mesh));
  PetscCall(ErmMeshSetCell(mesh, L, per));
  PetscCall(ErmMeshSetVertices(mesh, (n + 1) * (n + 1), xyz, NULL));
  PetscCall(ErmMeshSetFaces(mesh, nf, fv, NULL));
  PetscCall(ErmMeshSetUp(mesh));
  PetscCall(ErmTestTermEnergy(mesh, "bending", NULL, NULL, &E));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "flat jittered sheet with free edges: bending %.3e (exactly 0 up to round-off)\n", (double)E));
  CHECK(E < 1e-24, "flat sheet with free edges: bending %g is not 0", (double)E);
  PetscCall(ErmMeshDestroy(&mesh));
  PetscCall(PetscRandomDestroy(&rnd));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Helicoid between r and R, pitch 2 pi c: bending -> 0; area and Int K against MODEL.md. */
static PetscErrorCode Helicoid(void)
{
  const PetscReal R = 1, r = 0.3, c = 0.2, kG = 5;
  PetscReal       area_exact, intK_exact, eb[4], ea[4], ek[4];

  PetscFunctionBeginUser;
  {
    PetscReal Fr = r * PetscSqrtReal(r * r + c * c) + c * c * PetscAsinhReal(r / c), FR = R * PetscSqrtReal(R * R + c * c) + c * c * PetscAsinhReal(R / c);
    area_exact = PETSC_PI * (FR - Fr);
    intK_exact = -2 * PETSC_PI * (R / PetscSqrtReal(R * R + c * c) - r / PetscSqrtReal(r * r + c * c));
  }
  for (PetscInt N = 1; N <= 4; N++) {
    ErmMesh   mesh;
    PetscReal Eb, A, EG;
    PetscCall(Surface("helicoid", N, R, r, -1, c, &mesh));
    PetscCall(ErmTestTermEnergy(mesh, "bending", NULL, NULL, &Eb));
    PetscCall(ErmTestTermEnergy(mesh, "gauss", NULL, NULL, &EG));
    PetscCall(ErmMeshGetArea(mesh, &A));
    eb[N - 1] = Eb / (8 * PETSC_PI * 5);
    ea[N - 1] = PetscAbsReal(A - area_exact) / area_exact;
    ek[N - 1] = PetscAbsReal(EG / kG - intK_exact) / PetscAbsReal(intK_exact);
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "helicoid level %" PetscInt_FMT ": bending %.4e (relative to 8 pi kappa %.3e), area error %.3e, Int K %.8g vs %.8g error %.3e", N, (double)Eb, (double)eb[N - 1], (double)ea[N - 1], (double)(EG / kG), (double)intK_exact, (double)ek[N - 1]));
    if (N > 1) PetscCall(PetscPrintf(PETSC_COMM_WORLD, "; orders: bending %.2f area %.2f Int K %.2f", (double)PetscLog2Real(eb[N - 2] / eb[N - 1]), (double)PetscLog2Real(ea[N - 2] / ea[N - 1]), (double)PetscLog2Real(ek[N - 2] / ek[N - 1])));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "\n"));
    PetscCall(ErmMeshDestroy(&mesh));
  }
  for (PetscInt k = 1; k < 4; k++) {
    CHECK(eb[k] < eb[k - 1], "helicoid: bending does not decrease at level %" PetscInt_FMT, k + 1);
    CHECK(ea[k] < ea[k - 1], "helicoid: area error does not decrease at level %" PetscInt_FMT, k + 1);
    CHECK(ek[k] < ek[k - 1], "helicoid: Int K error does not decrease at level %" PetscInt_FMT, k + 1);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  PetscCall(ErmInitialize());
  PetscCall(PetscOptionsSetValue(NULL, "-kappa", "5"));
  PetscCall(Sphere());
  PetscCall(Cylinder());
  PetscCall(FlatWithEdges());
  PetscCall(Helicoid());
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s: %d failures\n", nfail ? "FAILED" : "PASSED", nfail));
  PetscCall(PetscFinalize());
  return nfail ? 1 : 0;
}
