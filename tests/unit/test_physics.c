/* np: 1 2
   Renormalisation formulas against hand-computed values (tests/unit/test_physics.c; numbers from
   an independent Python evaluation of MODEL.md's formulas, docs/phase-diagram.md), the kappa~ <= 0
   error, the flat minimiser against its closed form and the sponge runaway. */
#include <ermorph.h>
#include <slepcsys.h>
#include <math.h>
#include <unistd.h>

static PetscInt  nfail = 0;
static PetscReal maxerr_d = 0, maxerr_f = 0;

static void Check(const char *what, PetscReal got, PetscReal want, PetscReal rtol)
{
  PetscReal err = PetscAbsReal(got - want) / PetscMax(PetscAbsReal(want), 1e-300);
  if (!(err <= rtol)) {
    nfail++;
    PetscCallAbort(PETSC_COMM_SELF, PetscPrintf(PETSC_COMM_SELF, "FAIL %s: got %.17g want %.17g (rel err %.3g > %.3g)\n", what, (double)got, (double)want, (double)err, (double)rtol));
  }
}

static PetscErrorCode TestRenormalize(void)
{
  /* bare kappa_G0 = 5, mu0 = -2, Delta0 = 0.4, B0 = 1, a = 0.05; columns kappa~ kappa_G~ mu~ Delta~ B~(paper) B~(consistent) */
  const struct {
    PetscReal k0, ratio, v[6];
  } cases[] = {
    {5, 10, {4.4502983008404291, 5.6107796657328564, -2.0732935598879427, 0.37921153174301953, 41.144352293453849, 1.0394104085221489}},
    {5, 1e3, {3.3508949025212877, 6.8323389971985691, -2.2198806796638282, 0.41665261002571724, 29.66804387546248, 1.0413427491342113}},
    {2, 50, {1.0660733017953472, 6.0376963313385037, -2.3113088994015509, 0.68705579499585356, 13.967767351493356, 1.0397522313293486}},
  };
  const PetscReal a = 0.05;

  PetscFunctionBeginUser;
  for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
    ErmCouplings bare = {cases[i].k0, 5, -2, 0.4, 1}, p, c, n;
    PetscCall(ErmRenormalize(PETSC_COMM_SELF, ERM_RENORMALIZE_PAPER, a, a * cases[i].ratio, &bare, &p));
    PetscCall(ErmRenormalize(PETSC_COMM_SELF, ERM_RENORMALIZE_CONSISTENT, a, a * cases[i].ratio, &bare, &c));
    PetscCall(ErmRenormalize(PETSC_COMM_SELF, ERM_RENORMALIZE_NONE, a, a * cases[i].ratio, &bare, &n));
    Check("kappa~", c.kappa, cases[i].v[0], 1e-12);
    Check("kappa_G~", c.kappa_G, cases[i].v[1], 1e-12);
    Check("mu~", c.mu, cases[i].v[2], 1e-12);
    Check("Delta~", c.Delta, cases[i].v[3], 1e-12);
    Check("B~ paper", p.B, cases[i].v[4], 1e-12);
    Check("B~ consistent", c.B, cases[i].v[5], 1e-12);
    Check("paper kappa~ = consistent kappa~", p.kappa, c.kappa, 0);
    Check("none: kappa", n.kappa, bare.kappa, 0);
    Check("none: B", n.B, bare.B, 0);
  }
  {
    /* mu0 = 0: Delta stays bare */
    ErmCouplings bare = {5, 5, 0, 0.4, 1}, c;
    PetscCall(ErmRenormalize(PETSC_COMM_SELF, ERM_RENORMALIZE_CONSISTENT, a, 10 * a, &bare, &c));
    Check("mu0 = 0: Delta", c.Delta, 0.4, 0);
    Check("mu0 = 0: mu", c.mu, 0, 0);
  }
  {
    /* kappa~ <= 0 beyond xi_kappa = a exp(4 pi kappa0/3) must be an error, also L < a */
    ErmCouplings   bare = {1, 1, -2, 0.4, 1}, c;
    PetscErrorCode ierr;
    PetscReal      xi = a * PetscExpReal(4 * PETSC_PI / 3);
    PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
    ierr = ErmRenormalize(PETSC_COMM_SELF, ERM_RENORMALIZE_CONSISTENT, a, 1.01 * xi, &bare, &c);
    if (!ierr) {
      nfail++;
      PetscCall(PetscPrintf(PETSC_COMM_SELF, "FAIL: kappa~ < 0 (L = 1.01 xi_kappa) was accepted\n"));
    }
    ierr = ErmRenormalize(PETSC_COMM_SELF, ERM_RENORMALIZE_PAPER, a, 1.01 * xi, &bare, &c);
    if (!ierr) {
      nfail++;
      PetscCall(PetscPrintf(PETSC_COMM_SELF, "FAIL: kappa~ < 0 (paper) was accepted\n"));
    }
    ierr = ErmRenormalize(PETSC_COMM_SELF, ERM_RENORMALIZE_CONSISTENT, a, 0.5 * a, &bare, &c);
    if (!ierr) {
      nfail++;
      PetscCall(PetscPrintf(PETSC_COMM_SELF, "FAIL: L < a was accepted\n"));
    }
    PetscCall(PetscPopErrorHandler());
    PetscCall(ErmRenormalize(PETSC_COMM_SELF, ERM_RENORMALIZE_CONSISTENT, a, 0.99 * xi, &bare, &c));
    Check("kappa~ just below xi_kappa", c.kappa, 1 - 3 / (4 * PETSC_PI) * PetscLogReal(0.99 * xi / a), 1e-12);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode TestFlat(void)
{
  const PetscReal cases[][3] = {{-2, 1, 0.4}, {0, 1, 0.3}, {1, 2, 0.5}, {-10, 0.5, 0.2}, {0.5, 1, 0.25}};

  PetscFunctionBeginUser;
  for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
    ErmCouplings    c = {5, 5, cases[i][0], cases[i][2], cases[i][1]};
    PetscBool       exists;
    PetscReal       d, f, h;
    ErmPhaseMinimum m;
    PetscCall(ErmFlatStationary(&c, &exists, &d, &f));
    if (!exists) {
      nfail++;
      PetscCall(PetscPrintf(PETSC_COMM_SELF, "FAIL flat: no stationary point for mu %g B %g\n", (double)c.mu, (double)c.B));
    }
    Check("flat: closed-form f", f, ErmFlatFreeEnergyDensity(&c, d), 1e-13);
    h = 1e-6 * d; /* the closed form is stationary: central difference of f (truncation ~1e-9) */
    Check("flat: f'(d*) ~ 0", 1 + (ErmFlatFreeEnergyDensity(&c, d + h) - ErmFlatFreeEnergyDensity(&c, d - h)) / (2 * h) / (PetscAbsReal(f) / d), 1, 1e-7);
    PetscCall(ErmFlatMinimize(PETSC_COMM_SELF, &c, 0.5 * c.Delta, 100 * c.Delta, &m));
    maxerr_d = PetscMax(maxerr_d, PetscAbsReal(m.x - d) / d);
    maxerr_f = PetscMax(maxerr_f, PetscAbsReal(m.f - f) / PetscAbsReal(f));
    Check("flat: numeric d*", m.x, d, 1e-8);
    Check("flat: numeric f*", m.f, f, 1e-8);
    if (m.at_lower || m.at_upper) {
      nfail++;
      PetscCall(PetscPrintf(PETSC_COMM_SELF, "FAIL flat: minimum at a bound: %s\n", m.message));
    }
  }
  {
    /* mu = 0: (Delta/d)^6 = 7/13 (not the LJ minimum 1/2), f = -168 B / (169 d) */
    ErmCouplings c = {5, 5, 0, 0.3, 2};
    PetscBool    exists;
    PetscReal    d, f, dw = 0.3 * PetscPowReal(13.0 / 7.0, 1.0 / 6.0);
    PetscCall(ErmFlatStationary(&c, &exists, &d, &f));
    Check("flat mu=0: d*", d, dw, 1e-14);
    Check("flat mu=0: f*", f, -168 * 2 / (169 * dw), 1e-14);
  }
  {
    /* mu = 3.5 > 0 with B = 1: the local minimum has f > 0, so the layers unbind: upper bound */
    ErmCouplings    c = {5, 5, 3.5, 0.3, 1};
    ErmPhaseMinimum m;
    PetscCall(ErmFlatMinimize(PETSC_COMM_SELF, &c, 0.1, 30, &m));
    if (!m.at_upper) {
      nfail++;
      PetscCall(PetscPrintf(PETSC_COMM_SELF, "FAIL flat: mu = 3.5 should unbind, got d %g\n", (double)m.x));
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode TestSponge(void)
{
  const PetscReal A = 2.345102884;
  ErmSpongeModel  s;
  ErmPhaseMinimum m;
  PetscReal       f;

  PetscFunctionBeginUser;
  /* bare: kappa_G = -1, mu = -2, c = 0: f' = 0 at lambda* = sqrt(12 pi / A) = 4.0094482184391715 */
  s.mode = ERM_RENORMALIZE_NONE, s.cutoff = 0, s.scale = 0, s.c = 0;
  s.bare = (ErmCouplings){5, -1, -2, 0.4, 1};
  PetscCall(ErmSpongeFreeEnergyDensity(PETSC_COMM_SELF, &s, 2.0, &f));
  Check("sponge f(2)", f, (A * -2 * 4 + 8 * PETSC_PI) / 8, 1e-14);
  PetscCall(ErmSpongeMinimize(PETSC_COMM_SELF, &s, 0.1, 100, &m));
  PetscCall(PetscPrintf(PETSC_COMM_SELF, "sponge minimiser: lambda* rel. error %.2e, f* %.2e\n", (double)(PetscAbsReal(m.x - 4.0094482184391715) / 4.0094482184391715), (double)PetscAbsReal((m.f + 0.7798588920423966) / 0.7798588920423966)));
  Check("sponge lambda*", m.x, 4.0094482184391715, 1e-6);
  Check("sponge f*", m.f, -0.7798588920423966, 1e-10);
  /* renormalised at lambda itself (-scale cell), a = 0.05, c = 0.5, kappa0 = kappa_G0 = 5, mu0 = -2 */
  s.mode = ERM_RENORMALIZE_CONSISTENT, s.cutoff = 0.05, s.c = 0.5;
  s.bare = (ErmCouplings){5, 5, -2, 0.4, 1};
  PetscCall(ErmSpongeFreeEnergyDensity(PETSC_COMM_SELF, &s, 0.7, &f));
  Check("sponge renormalised f(0.7)", f, -423.18411459579949, 1e-12);
  /* the UV runaway: kappa_G > 0, mu < 0: the minimum is the lower bound, and it says so */
  PetscCall(ErmSpongeMinimize(PETSC_COMM_SELF, &s, 0.05, 50, &m));
  if (!m.at_lower || m.x != 0.05 || !strstr(m.message, "UV runaway")) {
      nfail++;
      PetscCall(PetscPrintf(PETSC_COMM_SELF, "FAIL sponge: runaway not reported (lambda %g, '%s')\n", (double)m.x, m.message));
    }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscInt CountLines(const char path[], PetscInt *runaway)
{
  FILE    *fp = fopen(path, "r");
  char     line[1024];
  PetscInt n = 0;
  *runaway   = 0;
  if (!fp) return -1;
  while (fgets(line, sizeof(line), fp)) {
    n++;
    if (strstr(line, "uv_runaway_lower_bound")) (*runaway)++;
  }
  fclose(fp);
  return n;
}

/* -phase_diagram's engine: 3 x 4 points x 2 phases + header; resume adds nothing; a torn last
   row (a crash mid-write) is redone. */
static PetscErrorCode TestDiagram(void)
{
  char        path[PETSC_MAX_PATH_LEN];
  int         pid = (int)getpid();
  PetscMPIInt rank;
  PetscInt    n, nr;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
  PetscCallMPI(MPI_Bcast(&pid, 1, MPI_INT, 0, PETSC_COMM_WORLD));
  PetscCall(PetscSNPrintf(path, sizeof(path), "/tmp/erm_test_physics_%d.csv", pid));
  PetscCall(PetscOptionsSetValue(NULL, "-diagram_x", "0.5:1:3"));
  PetscCall(PetscOptionsSetValue(NULL, "-diagram_mu", "-2:1:4"));
  PetscCall(PetscOptionsSetValue(NULL, "-diagram_protocol", "analytic"));
  PetscCall(PetscOptionsSetValue(NULL, "-diagram_line_tol", "0"));
  PetscCall(PetscOptionsSetValue(NULL, "-diagram_phases", "flat,sponge"));
  PetscCall(PetscOptionsSetValue(NULL, "-diagram_csv", path));
  PetscCall(PetscOptionsSetValue(NULL, "-B", "1"));
  PetscCall(PetscOptionsSetValue(NULL, "-Delta", "0.4"));
  PetscCall(PetscOptionsSetValue(NULL, "-renormalize", "consistent"));
  PetscCall(PetscOptionsSetValue(NULL, "-scale", "cell"));
  PetscCall(PetscOptionsSetValue(NULL, "-cutoff", "0.05"));
  PetscCall(ErmPhaseDiagramRun(PETSC_COMM_WORLD));
  if (rank == 0) {
    n = CountLines(path, &nr);
    if (n != 1 + 3 * 4 * 2 || nr != 3 * 4) {
      nfail++;
      PetscCall(PetscPrintf(PETSC_COMM_SELF, "FAIL diagram: %" PetscInt_FMT " lines (want 25), %" PetscInt_FMT " sponge runaways (want 12)\n", n, nr));
    }
  }
  PetscCall(PetscOptionsSetValue(NULL, "-diagram_resume", "1"));
  PetscCall(ErmPhaseDiagramRun(PETSC_COMM_WORLD));
  if (rank == 0) {
    FILE *fp;
    long  len;
    n = CountLines(path, &nr);
    if (n != 25) {
      nfail++;
      PetscCall(PetscPrintf(PETSC_COMM_SELF, "FAIL diagram resume: %" PetscInt_FMT " lines, want 25\n", n));
    }
    /* tear the last row: drop its newline and a few characters */
    fp = fopen(path, "r+");
    fseek(fp, 0, SEEK_END);
    len = ftell(fp);
    fclose(fp);
    PetscCheck(truncate(path, len - 5) == 0, PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "truncate failed");
  }
  PetscCall(ErmPhaseDiagramRun(PETSC_COMM_WORLD));
  if (rank == 0) {
    n = CountLines(path, &nr);
    if (n != 25) { /* the torn row is cut and redone */
      nfail++;
      PetscCall(PetscPrintf(PETSC_COMM_SELF, "FAIL diagram torn-row resume: %" PetscInt_FMT " lines, want 25\n", n));
    }
    {
      /* every row whole: 19 fields */
      FILE *fp = fopen(path, "r");
      char  line[1024];
      while (fp && fgets(line, sizeof(line), fp)) {
        int commas = 0;
        for (char *c = line; *c; c++) commas += *c == ',';
        if (commas != 18 || !strchr(line, '\n') || strstr(line, "nan")) {
          nfail++;
          PetscCall(PetscPrintf(PETSC_COMM_SELF, "FAIL diagram: malformed row %s\n", line));
        }
      }
      if (fp) fclose(fp);
    }
    remove(path);
  }
  PetscCall(PetscOptionsClearValue(NULL, "-diagram_resume"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* flat under the analytic protocol (closed-form minimum) against flat under the relaxed protocol
   (the -phase flat mesh relaxed, d optimised by TAO with the virial df/dd), renormalised: f to
   1e-12, d* to 1e-7, status interior_minimum, stable with 0 negative modes */
static PetscErrorCode TestDiagramMesh(void)
{
  char        path[PETSC_MAX_PATH_LEN];
  int         pid = (int)getpid();
  PetscMPIInt rank;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
  PetscCallMPI(MPI_Bcast(&pid, 1, MPI_INT, 0, PETSC_COMM_WORLD));
  PetscCall(PetscSNPrintf(path, sizeof(path), "/tmp/erm_test_physics_mesh_%d.csv", pid));
  PetscCall(PetscOptionsSetValue(NULL, "-diagram_x", "1:1:1"));
  PetscCall(PetscOptionsSetValue(NULL, "-diagram_mu", "-2:0.5:3"));
  PetscCall(PetscOptionsSetValue(NULL, "-diagram_phases", "flat"));
  PetscCall(PetscOptionsSetValue(NULL, "-diagram_protocol", "analytic"));
  PetscCall(PetscOptionsSetValue(NULL, "-diagram_csv", path));
  PetscCall(ErmPhaseDiagramRun(PETSC_COMM_WORLD));
  if (rank == 0) {
    char a[PETSC_MAX_PATH_LEN + 4];
    PetscCall(PetscSNPrintf(a, sizeof(a), "%s.a", path));
    PetscCheck(rename(path, a) == 0, PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "rename failed");
  }
  PetscCallMPI(MPI_Barrier(PETSC_COMM_WORLD));
  PetscCall(PetscOptionsSetValue(NULL, "-diagram_protocol", "relaxed"));
  PetscCall(ErmPhaseDiagramRun(PETSC_COMM_WORLD));
  PetscCall(PetscOptionsClearValue(NULL, "-diagram_protocol"));
  if (rank == 0) {
    char      line[1024], mus[8][64], a[PETSC_MAX_PATH_LEN + 4];
    PetscReal fa[8], fm[8], da[8], dm[8];
    PetscInt  npairs = 0, nmu = 0;
    FILE     *fp, *files[2];
    PetscCall(PetscSNPrintf(a, sizeof(a), "%s.a", path));
    files[0] = fopen(a, "r"), files[1] = fopen(path, "r");
    /* rows from different ranks interleave: pair them by mu; file 0 analytic, file 1 relaxed */
    for (int which = 0; which < 2; which++)
    for (fp = files[which]; fp && fgets(line, sizeof(line), fp);) {
      char *rest = line, *field[17];
      int   n = 0, k;
      /* empty fields (an error row's f) count: strsep, not strtok */
      while (rest && n < 17) field[n++] = strsep(&rest, ",");
      if (n < 9 || !strcmp(field[0], "x")) continue;
      for (k = 0; k < nmu && strcmp(mus[k], field[1]); k++) {}
      if (k == nmu && nmu < 8) {
        PetscCall(PetscStrncpy(mus[nmu], field[1], sizeof(mus[0])));
        fa[nmu] = fm[nmu] = da[nmu] = dm[nmu] = NAN;
        nmu++;
      }
      if (k >= 8) continue;
      if (!which) fa[k] = atof(field[4]), da[k] = atof(field[7]);
      else {
        npairs++;
        fm[k] = atof(field[4]);
        dm[k] = atof(field[7]);
        if (strcmp(field[8], "interior_minimum") || strcmp(field[5], "1") || strcmp(field[10], "0")) {
          nfail++;
          PetscCall(PetscPrintf(PETSC_COMM_SELF, "FAIL diagram: flat mesh status %s\n", field[8]));
        }
      }
    }
    for (int which = 0; which < 2; which++)
      if (files[which]) fclose(files[which]);
    remove(a);
    for (PetscInt k = 0; k < nmu; k++) Check("diagram: flat_mesh f = analytic flat f*", fm[k], fa[k], 1e-12);
    for (PetscInt k = 0; k < nmu; k++) Check("diagram: flat_mesh d* (TAO) = analytic flat d*", dm[k], da[k], 1e-7);
    if (npairs != 3 || nmu != 3) {
      nfail++;
      PetscCall(PetscPrintf(PETSC_COMM_SELF, "FAIL diagram: %" PetscInt_FMT " flat/flat_mesh pairs, want 3\n", npairs));
    }
    remove(path);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The envelope theorem: the virial df/dl of one relaxed mesh (central difference of the energy of
   the scaled mesh, no re-relaxation) against the central difference of f over two re-relaxations
   at l (1 +- 1e-3); flat also against the analytic f_FL'(d). Bare couplings, B = 0 for the sponge. */
static PetscErrorCode TestVirial(void)
{
  PetscReal f, g, fp, fm, gp, gm, l = 1.2, h = 1e-3;

  PetscFunctionBeginUser;
  PetscCall(PetscOptionsClearValue(NULL, "-renormalize"));
  PetscCall(PetscOptionsClearValue(NULL, "-scale"));
  PetscCall(PetscOptionsClearValue(NULL, "-cutoff"));
  PetscCall(PetscOptionsSetValue(NULL, "-relax_quiet", NULL));
  PetscCall(PetscOptionsSetValue(NULL, "-relax_remesh", "0"));
  PetscCall(PetscOptionsSetValue(NULL, "-phase_refine", "1"));
  PetscCall(PetscOptionsSetValue(NULL, "-kappa", "5"));
  PetscCall(PetscOptionsSetValue(NULL, "-kappa_G", "5"));
  PetscCall(PetscOptionsSetValue(NULL, "-mu", "0.1"));
  {
    /* flat, B = 1, Delta = 0.4, d = 0.5: f' analytic = -(mu + U)/d^2 + U'/d */
    ErmCouplings c = {5, 5, 0.1, 0.4, 1};
    PetscReal    d = 0.5, x = PetscPowReal(c.Delta / d, 6), U = 4 * c.B * (x * x - x), dU = 4 * c.B * (-12 * x * x + 6 * x) / d;
    PetscCall(PetscOptionsSetValue(NULL, "-B", "1"));
    PetscCall(ErmLatticePhaseEvaluate(PETSC_COMM_SELF, "flat", d, &f, &g));
    Check("flat mesh f(d)", f, ErmFlatFreeEnergyDensity(&c, d), 1e-12);
    Check("flat mesh virial df/dd = f_FL'(d)", g, -(c.mu + U) / (d * d) + dU / d, 1e-8);
  }
  PetscCall(PetscOptionsSetValue(NULL, "-B", "0"));
  PetscCall(PetscOptionsSetValue(NULL, "-volume_fraction", "0.5"));
  PetscCall(ErmLatticePhaseEvaluate(PETSC_COMM_SELF, "sponge", l, &f, &g));
  PetscCall(ErmLatticePhaseEvaluate(PETSC_COMM_SELF, "sponge", l * (1 + h), &fp, &gp));
  PetscCall(ErmLatticePhaseEvaluate(PETSC_COMM_SELF, "sponge", l * (1 - h), &fm, &gm));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "sponge lambda %g (level 1): f %.10g, virial df/dl %.10g, re-relaxed central difference %.10g\n", (double)l, (double)f, (double)g, (double)((fp - fm) / (2 * h * l))));
  Check("sponge virial df/dl = re-relaxed central difference", g, (fp - fm) / (2 * h * l), 1e-4);
  PetscCall(PetscOptionsClearValue(NULL, "-volume_fraction"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  PetscCall(SlepcInitialize(&argc, &argv, NULL, NULL)); /* the relaxed phases' certificate uses SLEPc */
  PetscCall(TestRenormalize());
  PetscCall(TestFlat());
  PetscCall(TestSponge());
  PetscCall(TestDiagram());
  PetscCall(TestDiagramMesh());
  PetscCall(TestVirial());
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "flat minimiser against the closed form: max rel. error d* %.2e, f* %.2e\n", (double)maxerr_d, (double)maxerr_f));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "test_physics: %s (%" PetscInt_FMT " failures)\n", nfail ? "FAIL" : "ok", nfail));
  PetscCall(SlepcFinalize());
  return nfail ? 1 : 0;
}
