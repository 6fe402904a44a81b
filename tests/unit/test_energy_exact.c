/* Exact cases of the energy terms (issue: energy terms, tests 2-4): the sphere's 8 pi kappa, the
   cylinder's pi kappa L / R, a flat sheet with free edges (exactly 0), the helicoid (H -> 0, area
   and Int K against their closed forms), each with its measured order of convergence; and the two
   optional terms (issue 14, item 3): tubule_bending on a circle and a helix, edge_bending on a
   disc's rim and a helicoid's two edges. */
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

/* Convergence at order p: each error below the last, and the last observed order within tol of p. */
static PetscErrorCode CheckOrder(const char *what, PetscInt n, const PetscReal err[], PetscReal p, PetscReal tol)
{
  PetscFunctionBeginUser;
  for (PetscInt k = 1; k < n; k++) CHECK(err[k] < err[k - 1], "%s: the error does not decrease at step %" PetscInt_FMT, what, k);
  if (n > 1) {
    const PetscReal order = PetscLog2Real(err[n - 2] / err[n - 1]);
    CHECK(PetscAbsReal(order - p) < tol, "%s: observed order %.3f, not %g", what, (double)order, (double)p);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A closed tubule of N segments through (R cos t, R sin t, c t), one turn per period 2 pi c in z
   (c = 0: a circle in a non-periodic cell). */
static PetscErrorCode Curve(PetscInt N, PetscReal R, PetscReal c, ErmMesh *mesh)
{
  PetscReal   *xyz, L[3] = {0, 0, 2 * PETSC_PI * c};
  PetscBool    per[3] = {PETSC_FALSE, PETSC_FALSE, c > 0 ? PETSC_TRUE : PETSC_FALSE};
  PetscInt    *sv;
  ErmOffset   *so;
  PetscMPIInt  rank;

  PetscFunctionBeginUser;
  PetscCall(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
  PetscCall(PetscMalloc2(3 * N, &xyz, 2 * N, &sv));
  PetscCall(PetscCalloc1(6 * N, &so));
  for (PetscInt i = 0; i < N; i++) {
    const PetscReal t = 2 * PETSC_PI * i / N;
    xyz[3 * i]        = R * PetscCosReal(t);
    xyz[3 * i + 1]    = R * PetscSinReal(t);
    xyz[3 * i + 2]    = c * t;
    sv[2 * i]         = i;
    sv[2 * i + 1]     = (i + 1) % N;
  }
  if (c > 0) so[6 * (N - 1) + 5] = 1; /* the last segment wraps in z */
  PetscCall(ErmMeshCreateFromArrays(PETSC_COMM_WORLD, L, per, rank ? 0 : N, xyz, NULL, 0, NULL, NULL, rank ? 0 : N, sv, so, mesh));
  PetscCall(PetscFree2(xyz, sv));
  PetscCall(PetscFree(so));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* tubule_bending kappa_t/2 Int k^2 ds: circle 2 pi / R (curvature 1/R), helix per turn
   (R/(R^2+c^2))^2 2 pi sqrt(R^2+c^2). The circle's discrete sum is known in closed form,
   N 4 tan^2(pi/N) / (2 R sin(pi/N)), and is checked to round-off as well. */
static PetscErrorCode TubuleBending(void)
{
  const PetscReal kt = 0.8, R = 1.3, c = 0.25, s2 = R * R + c * c;
  const PetscReal exact[2] = {0.5 * kt * 2 * PETSC_PI / R, 0.5 * kt * PetscSqr(R / s2) * 2 * PETSC_PI * PetscSqrtReal(s2)};
  const char     *name[2]  = {"circle", "helix"};

  PetscFunctionBeginUser;
  PetscCall(PetscOptionsSetValue(NULL, "-tubule_bending_kappa", "0.8"));
  for (int h = 0; h < 2; h++) {
    PetscReal err[5];
    PetscInt  n = 0;
    for (PetscInt N = 16; N <= 256; N *= 2, n++) {
      ErmMesh   mesh;
      PetscReal E;
      PetscBool built;
      PetscCall(Curve(N, R, h ? c : 0, &mesh));
      PetscCall(ErmTestTermEnergy(mesh, "tubule_bending", NULL, &built, &E));
      CHECK(built, "%s: tubule_bending not built", name[h]);
      err[n] = PetscAbsReal(E - exact[h]) / exact[h];
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "tubule_bending %s N %3" PetscInt_FMT ": %.12g vs %.12g, relative error %.3e", name[h], N, (double)E, (double)exact[h], (double)err[n]));
      if (n) PetscCall(PetscPrintf(PETSC_COMM_WORLD, ", order %.3f", (double)PetscLog2Real(err[n - 1] / err[n])));
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "\n"));
      if (!h) {
        const PetscReal x = PETSC_PI / N, disc = 0.5 * kt * N * 4 * PetscSqr(PetscTanReal(x)) / (2 * R * PetscSinReal(x));
        CHECK(PetscAbsReal(E - disc) < 1e-12 * disc, "circle N %" PetscInt_FMT ": %.15g against the discrete closed form %.15g", N, (double)E, (double)disc);
      }
      PetscCall(ErmMeshDestroy(&mesh));
    }
    PetscCall(CheckOrder(name[h], n, err, 2, 0.05));
  }
  PetscCall(PetscOptionsClearValue(NULL, "-tubule_bending_kappa"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A planar disc of radius R: centre, M = N/8 rings of N vertices (the inner ones jittered in the
   plane), rim on the circle. The rim's turning angles are exactly 2 pi/N whatever the interior. */
static PetscErrorCode Disc(PetscInt N, PetscReal R, ErmMesh *mesh)
{
  const PetscInt M = PetscMax(2, N / 8), nv = 1 + M * N, nf = N * (2 * M - 1);
  PetscReal     *xyz, L[3] = {0, 0, 0};
  PetscBool      per[3] = {PETSC_FALSE, PETSC_FALSE, PETSC_FALSE};
  PetscInt      *fv, f = 0;
  PetscRandom    rnd;
  PetscMPIInt    rank;

  PetscFunctionBeginUser;
  PetscCall(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
  PetscCall(PetscRandomCreate(PETSC_COMM_SELF, &rnd));
  PetscCall(PetscRandomSetInterval(rnd, -0.2, 0.2));
  PetscCall(PetscMalloc2(3 * nv, &xyz, 3 * nf, &fv));
  xyz[0] = xyz[1] = xyz[2] = 0;
  for (PetscInt j = 1; j <= M; j++)
    for (PetscInt i = 0; i < N; i++) {
      PetscReal a = 0, b = 0, *p = &xyz[3 * (1 + (j - 1) * N + i)];
      const PetscReal t = 2 * PETSC_PI * (i + 0.5 * j) / N;
      if (j < M) {
        PetscCall(PetscRandomGetValueReal(rnd, &a));
        PetscCall(PetscRandomGetValueReal(rnd, &b));
      }
      p[0] = R * (j + a) / M * PetscCosReal(t + b * 2 * PETSC_PI / N);
      p[1] = R * (j + a) / M * PetscSinReal(t + b * 2 * PETSC_PI / N);
      p[2] = 0.1;
    }
  for (PetscInt i = 0; i < N; i++) { /* centre fan, counter-clockwise from +z */
    fv[3 * f] = 0, fv[3 * f + 1] = 1 + i, fv[3 * f + 2] = 1 + (i + 1) % N;
    f++;
  }
  for (PetscInt j = 1; j < M; j++) /* ring j to j + 1: ring j + 1 is turned half a step ahead */
    for (PetscInt i = 0; i < N; i++) {
      const PetscInt a = 1 + (j - 1) * N + i, b = 1 + (j - 1) * N + (i + 1) % N, c = 1 + j * N + i, d = 1 + j * N + (i + N - 1) % N;
      fv[3 * f] = a, fv[3 * f + 1] = c, fv[3 * f + 2] = b, f++;
      fv[3 * f] = a, fv[3 * f + 1] = d, fv[3 * f + 2] = c, f++;
    }
  PetscCall(ErmMeshCreateFromArrays(PETSC_COMM_WORLD, L, per, rank ? 0 : nv, xyz, NULL, rank ? 0 : nf, fv, NULL, 0, NULL, NULL, mesh));
  PetscCall(PetscFree2(xyz, fv));
  PetscCall(PetscRandomDestroy(&rnd));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* edge_bending kappa_e/2 Oint (k_g - k0)^2 ds: a disc's rim (k_g = 1/R: (1/R - k0)^2 2 pi R; the
   discrete sum N (2 pi/N - k0 s)^2 / s, s = 2 R sin(pi/N), to round-off), and one turn of a
   helicoid between r and R, pitch 2 pi c: inner edge k_g = -r/(r^2+c^2), outer R/(R^2+c^2), each
   over its helix of length 2 pi sqrt(v^2+c^2). k0 != 0 checks the signs. */
static PetscErrorCode EdgeBending(void)
{
  const PetscReal ke = 0.7, k0 = 0.3, R = 1.3;
  PetscReal       err[5], exact = 0.5 * ke * PetscSqr(1 / R - k0) * 2 * PETSC_PI * R;
  PetscInt        n = 0;

  PetscFunctionBeginUser;
  PetscCall(PetscOptionsSetValue(NULL, "-edge_bending_kappa", "0.7"));
  PetscCall(PetscOptionsSetValue(NULL, "-edge_bending_curvature", "0.3"));
  for (PetscInt N = 16; N <= 256; N *= 2, n++) {
    ErmMesh         mesh;
    PetscReal       E;
    PetscBool       built;
    const PetscReal s = 2 * R * PetscSinReal(PETSC_PI / N), disc = 0.5 * ke * N * PetscSqr(2 * PETSC_PI / N - k0 * s) / s;
    PetscCall(Disc(N, R, &mesh));
    PetscCall(ErmTestTermEnergy(mesh, "edge_bending", NULL, &built, &E));
    CHECK(built, "disc: edge_bending not built");
    err[n] = PetscAbsReal(E - exact) / exact;
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "edge_bending disc N %3" PetscInt_FMT ": %.12g vs %.12g, relative error %.3e", N, (double)E, (double)exact, (double)err[n]));
    if (n) PetscCall(PetscPrintf(PETSC_COMM_WORLD, ", order %.3f", (double)PetscLog2Real(err[n - 1] / err[n])));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "\n"));
    CHECK(PetscAbsReal(E - disc) < 1e-12 * disc, "disc N %" PetscInt_FMT ": %.15g against the discrete closed form %.15g", N, (double)E, (double)disc);
    PetscCall(ErmMeshDestroy(&mesh));
  }
  PetscCall(CheckOrder("edge_bending disc", n, err, 2, 0.05));
  {
    const PetscReal Rh = 1, r = 0.3, c = 0.2, sr = r * r + c * c, sR = Rh * Rh + c * c;
    const PetscReal ex = 0.5 * ke * 2 * PETSC_PI * (PetscSqr(-r / sr - k0) * PetscSqrtReal(sr) + PetscSqr(Rh / sR - k0) * PetscSqrtReal(sR));
    n = 0;
    for (PetscInt N = 1; N <= 4; N++, n++) {
      ErmMesh   mesh;
      PetscReal E;
      PetscCall(Surface("helicoid", N, Rh, r, -1, c, &mesh));
      PetscCall(ErmTestTermEnergy(mesh, "edge_bending", NULL, NULL, &E));
      err[n] = PetscAbsReal(E - ex) / ex;
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "edge_bending helicoid level %" PetscInt_FMT ": %.12g vs %.12g, relative error %.3e", N, (double)E, (double)ex, (double)err[n]));
      if (n) PetscCall(PetscPrintf(PETSC_COMM_WORLD, ", order %.3f", (double)PetscLog2Real(err[n - 1] / err[n])));
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "\n"));
      PetscCall(ErmMeshDestroy(&mesh));
    }
    /* first order: kappa_v also holds the Gaussian curvature K A_v of the edge vertex's half-star
       (O(h^2) against k_g s_v = O(h)); on the flat disc K = 0 and the order is 2 */
    PetscCall(CheckOrder("edge_bending helicoid", n, err, 1, 0.1));
    CHECK(err[n - 1] < 1e-2, "edge_bending helicoid: level 4 error %g >= 1e-2", (double)err[n - 1]);
  }
  PetscCall(PetscOptionsClearValue(NULL, "-edge_bending_kappa"));
  PetscCall(PetscOptionsClearValue(NULL, "-edge_bending_curvature"));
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
  PetscCall(TubuleBending());
  PetscCall(EdgeBending());
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s: %d failures\n", nfail ? "FAILED" : "PASSED", nfail));
  PetscCall(PetscFinalize());
  return nfail ? 1 : 0;
}
