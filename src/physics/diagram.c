/* The phase diagram over (x = exp(-gamma), mu) for the analytic phases (docs/phase-diagram.md):
   one CSV row per point and phase, appended and fsync'ed row by row, resumable, with the points
   spread over PetscSubcomm colours. */
#include <ermorph.h>
#include <fcntl.h>
#include <unistd.h>

static PetscErrorCode ErmParseRange(MPI_Comm comm, const char opt[], const char *s, PetscReal *a, PetscReal *b, PetscInt *n)
{
  double x, y;
  int    k, used = 0;

  PetscFunctionBeginUser;
  PetscCheck(sscanf(s, "%lf:%lf:%d%n", &x, &y, &k, &used) == 3 && s[used] == 0, comm, PETSC_ERR_ARG_WRONG, "%s '%s': expected a:b:n (n points from a to b)", opt, s);
  PetscCheck(k >= 1, comm, PETSC_ERR_ARG_OUTOFRANGE, "%s '%s': n must be >= 1", opt, s);
  *a = x, *b = y, *n = k;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscReal ErmRangeValue(PetscReal a, PetscReal b, PetscInt n, PetscInt i) { return n == 1 ? a : a + (b - a) * (PetscReal)i / (PetscReal)(n - 1); }

/* The finished row of the CSV whose key is "x,mu,phase," (keys written with the same format), or NULL. */
static const char *ErmCSVFindRow(char **rows, PetscInt nrows, const char key[])
{
  size_t n = strlen(key);
  for (PetscInt i = 0; i < nrows; i++)
    if (!strncmp(rows[i], key, n)) return rows[i];
  return NULL;
}

/* Field i (0-based) of a CSV row as a real; PETSC_FALSE if empty or not a number. */
static PetscBool ErmCSVField(const char row[], int i, PetscReal *v)
{
  const char *p = row;
  char       *end;
  double      x;
  for (int k = 0; k < i && p; k++) p = (p = strchr(p, ',')) ? p + 1 : NULL;
  if (!p || *p == ',' || *p == '\n' || !*p) return PETSC_FALSE;
  x = strtod(p, &end);
  if (end == p || (*end != ',' && *end != '\n' && *end)) return PETSC_FALSE;
  *v = (PetscReal)x;
  return PETSC_TRUE;
}

/* %.17g, or an empty field when not finite (the CSV never holds nan or inf) */
static const char *ErmCSVReal(char buf[], size_t len, PetscReal x)
{
  if (PetscIsInfOrNanReal(x)) buf[0] = 0;
  else PetscCallAbort(PETSC_COMM_SELF, PetscSNPrintf(buf, len, "%.17g", (double)x));
  return buf;
}

static PetscErrorCode ErmCSVReadKeys(const char path[], PetscInt *nkeys, char ***keys)
{
  FILE    *fp = fopen(path, "r");
  char     line[1024];
  PetscInt cap = 0;

  PetscFunctionBeginUser;
  *nkeys = 0, *keys = NULL;
  if (!fp) PetscFunctionReturn(PETSC_SUCCESS);
  while (fgets(line, sizeof(line), fp)) {
    char *c1, *c2;
    if (!strchr(line, '\n')) continue; /* a torn last line (crash mid-write) is not a finished point */
    if (!(c1 = strchr(line, ',')) || !(c2 = strchr(c1 + 1, ',')) || !strchr(c2 + 1, ',')) continue;
    if (!strncmp(line, "x,mu,phase,", 11)) continue;
    if (*nkeys == cap) {
      char **more;
      cap = cap ? 2 * cap : 64;
      PetscCall(PetscMalloc1(cap, &more));
      if (*keys) PetscCall(PetscArraycpy(more, *keys, *nkeys));
      PetscCall(PetscFree(*keys));
      *keys = more;
    }
    PetscCall(PetscStrallocpy(line, &(*keys)[(*nkeys)++]));
  }
  fclose(fp);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmCSVAppend(MPI_Comm comm, const char path[], const char row[])
{
  int    fd = open(path, O_WRONLY | O_APPEND | O_CREAT, 0644);
  size_t len;

  PetscFunctionBeginUser;
  PetscCheck(fd >= 0, comm, PETSC_ERR_FILE_OPEN, "-diagram_csv %s: cannot open for appending", path);
  PetscCall(PetscStrlen(row, &len));
  /* one write() per row: O_APPEND keeps rows from different ranks whole */
  PetscCheck(write(fd, row, len) == (ssize_t)len, comm, PETSC_ERR_FILE_WRITE, "-diagram_csv %s: short write", path);
  PetscCheck(fsync(fd) == 0, comm, PETSC_ERR_FILE_WRITE, "-diagram_csv %s: fsync failed", path);
  close(fd);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A relaxed, lattice-optimised phase at one point (ErmLatticePhaseMinimize) from a copy of the
   options database with the point's values pushed: -phase, -mu, -gamma, -phase_refine and, with
   -scale cell, the flat's L (-cell_parallel) for flat (the mesh's longest edge may be d); the sponge
   keeps -scale cell, so L = lambda as in the analytic f_SP. */
static PetscErrorCode ErmDiagramRelaxed(MPI_Comm comm, const char phase[], PetscReal mu, PetscReal gamma, PetscReal lo, PetscReal hi, PetscReal start, PetscInt refine, const ErmRenormalization *r, ErmLatticeResult *res, PetscErrorCode *ierr)
{
  PetscOptions opt;
  char        *all, v[64];
  const char  *drop[] = {"-summary", "-vtu", "-checkpoint", "-mesh_out", "-stability", "-stability_only", "-eval_only", "-surface", "-mesh_file", "-restart", "-phase_diagram", "-stability_vtu", "-stability_csv"};
  PetscBool    flat = (PetscBool)!strcmp(phase, "flat"), has;

  PetscFunctionBeginUser;
  PetscCall(PetscOptionsGetAll(NULL, &all));
  PetscCall(PetscOptionsCreate(&opt));
  PetscCall(PetscOptionsInsertString(opt, all));
  PetscCall(PetscFree(all));
  for (size_t i = 0; i < sizeof(drop) / sizeof(drop[0]); i++) PetscCall(PetscOptionsClearValue(opt, drop[i]));
  PetscCall(PetscOptionsSetValue(opt, "-phase", phase));
  PetscCall(PetscSNPrintf(v, sizeof(v), "%.17g", (double)mu));
  PetscCall(PetscOptionsSetValue(opt, "-mu", v));
  PetscCall(PetscSNPrintf(v, sizeof(v), "%.17g", (double)gamma));
  PetscCall(PetscOptionsSetValue(opt, "-gamma", v));
  PetscCall(PetscSNPrintf(v, sizeof(v), "%" PetscInt_FMT, refine));
  PetscCall(PetscOptionsSetValue(opt, "-phase_refine", v));
  PetscCall(PetscOptionsSetValue(opt, "-relax_quiet", NULL));
  if (flat && r->active && r->scale_cell) {
    PetscCall(PetscSNPrintf(v, sizeof(v), "%.17g", (double)r->scale));
    PetscCall(PetscOptionsSetValue(opt, "-scale", v));
  }
  /* remeshing between cycles wrecked the relaxed sponge at small lambda (lambda 0.2, mu 0.125: E
     from -79 to +1688 after the first remesh, then a vertex of degree 32): off unless asked for */
  PetscCall(PetscOptionsHasName(opt, NULL, "-relax_remesh", &has));
  if (!has) PetscCall(PetscOptionsSetValue(opt, "-relax_remesh", "0"));
  PetscCall(PetscOptionsHasName(opt, NULL, "-volume_fraction", &has));
  if (!flat && !has) PetscCall(PetscOptionsSetValue(opt, "-volume_fraction", "0.5"));
  PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
  *ierr = ErmLatticePhaseMinimize(comm, opt, phase, lo, hi, start, res); /* on error objects leak; the row says error */
  PetscCall(PetscPopErrorHandler());
  PetscCall(PetscOptionsDestroy(&opt));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmPhaseDiagramRun(MPI_Comm comm)
{
  char               sx[128] = "1:1:1", smu[128] = "0:0:1", csv[PETSC_MAX_PATH_LEN] = "phase_diagram.csv", *phases[8];
  PetscInt           nphase = 8, nx, nmu, nkeys = 0, nrange = 2, nsub = 0, npoints, mine = 0, idone = 0;
  PetscReal          x0, x1, m0, m1, range[2] = {0, 0}, lpar = 1, cell[3], prev[8];
  PetscBool          resume = PETSC_FALSE, phases_set, range_set, per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_FALSE};
  ErmCouplings       bare;
  ErmRenormalization r;
  ErmSpongeModel     sm;
  PetscSubcomm       sub;
  MPI_Comm           child;
  PetscMPIInt        size, crank;
  char             **keys = NULL;
  PetscLogDouble     t0, tlast;
  PetscInt           refine = 1;
  PetscBool          warm = PETSC_TRUE, lrange_set;
  PetscReal          lrange[2] = {0, 0};
  PetscInt           nlrange = 2;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  bare.kappa = 5, bare.mu = 0, bare.Delta = 0.1, bare.B = 0;
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-kappa", &bare.kappa, NULL));
  bare.kappa_G = bare.kappa;
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-kappa_G", &bare.kappa_G, NULL));
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-Delta", &bare.Delta, NULL));
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-B", &bare.B, NULL));
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-cell_parallel", &lpar, NULL));
  PetscOptionsBegin(comm, NULL, "Phase diagram of the analytic and relaxed phases (docs/phase-diagram.md)", "ErmPhaseDiagramRun");
  PetscCall(PetscOptionsString("-diagram_x", "Phase diagram: x = exp(-gamma) points a:b:n", "ErmPhaseDiagramRun", sx, sx, sizeof(sx), NULL));
  PetscCall(PetscOptionsString("-diagram_mu", "Phase diagram: mu points a:b:n", "ErmPhaseDiagramRun", smu, smu, sizeof(smu), NULL));
  PetscCall(PetscOptionsStringArray("-diagram_phases", "Phase diagram: comma-separated phases: flat, sponge (analytic), flat_mesh, sponge_mesh (relaxed, lattice optimised)", "ErmPhaseDiagramRun", phases, &nphase, &phases_set));
  PetscCall(PetscOptionsString("-diagram_csv", "Phase diagram: CSV file, one row per point and phase, appended and fsync'ed", "ErmPhaseDiagramRun", csv, csv, sizeof(csv), NULL));
  PetscCall(PetscOptionsBool("-diagram_resume", "Phase diagram: skip the points and phases already in the CSV", "ErmPhaseDiagramRun", resume, &resume, NULL));
  PetscCall(PetscOptionsRealArray("-diagram_range", "Phase diagram: lo,hi of the lattice parameter d or lambda (default: a, or Delta/2 without renormalisation; hi = 1000 lo)", "ErmPhaseDiagramRun", range, &nrange, &range_set));
  PetscCall(PetscOptionsRealArray("-diagram_lambda_range", "Phase diagram: lo,hi of the sponge's lambda, when it differs from -diagram_range (the relaxed sponge needs lambda clear of self-avoidance contact and of the small-lambda relaxation failure, docs/phase-diagram.md)", "ErmPhaseDiagramRun", lrange, &nlrange, &lrange_set));
  PetscCall(PetscOptionsInt("-diagram_refine", "Phase diagram: -phase_refine of the relaxed phases (flat_mesh, sponge_mesh)", "ErmPhaseDiagramRun", refine, &refine, NULL));
  PetscCall(PetscOptionsBool("-diagram_warm", "Phase diagram: start a relaxed phase's lattice optimisation at the previous mu's optimum on the same x row (else at the analytic optimum)", "ErmPhaseDiagramRun", warm, &warm, NULL));
  PetscCall(PetscOptionsInt("-diagram_subcomms", "Phase diagram: PetscSubcomm colours the points are spread over (default: one per rank)", "ErmPhaseDiagramRun", nsub, &nsub, NULL));
  PetscOptionsEnd();
  if (!phases_set) {
    PetscCall(PetscStrallocpy("flat", &phases[0]));
    PetscCall(PetscStrallocpy("sponge", &phases[1]));
    nphase = 2;
  }
  for (PetscInt p = 0; p < nphase; p++) {
    PetscBool ok = (PetscBool)(!strcmp(phases[p], "flat") || !strcmp(phases[p], "sponge") || !strcmp(phases[p], "flat_mesh") || !strcmp(phases[p], "sponge_mesh"));
    PetscCheck(ok, comm, PETSC_ERR_SUP, "-diagram_phases %s: the phase diagram knows flat, sponge (analytic), flat_mesh and sponge_mesh (relaxed -phase meshes with the lattice parameter optimised); the other -phase morphologies have no bounded lattice optimum with these energies (docs/phases.md)", phases[p]);
  }
  PetscCheck(!range_set || nrange == 2, comm, PETSC_ERR_ARG_WRONG, "-diagram_range takes lo,hi");
  PetscCheck(!lrange_set || nlrange == 2, comm, PETSC_ERR_ARG_WRONG, "-diagram_lambda_range takes lo,hi");
  PetscCall(ErmParseRange(comm, "-diagram_x", sx, &x0, &x1, &nx));
  PetscCall(ErmParseRange(comm, "-diagram_mu", smu, &m0, &m1, &nmu));
  PetscCheck(x0 > 0 && x1 > 0, comm, PETSC_ERR_ARG_OUTOFRANGE, "-diagram_x: x = exp(-gamma) must be > 0");
  /* renormalisation as for a run: -renormalize, -cutoff, -scale (cell: flat at L = -cell_parallel, sponge at L = lambda) */
  cell[0] = cell[1] = lpar, cell[2] = 0;
  PetscCall(ErmRenormalizationSetFromOptions(comm, cell, per, &bare, &r));
  if (!range_set) {
    range[0] = r.active ? r.cutoff : 0.5 * bare.Delta;
    range[1] = 1000 * range[0];
  }
  if (!lrange_set) lrange[0] = range[0], lrange[1] = range[1];
  PetscCheck(range[0] > 0 && range[1] > range[0] && lrange[0] > 0 && lrange[1] > lrange[0], comm, PETSC_ERR_ARG_OUTOFRANGE, "-diagram_range %g,%g / -diagram_lambda_range %g,%g: need 0 < lo < hi", (double)range[0], (double)range[1], (double)lrange[0], (double)lrange[1]);
  PetscCheck(!r.active || (range[0] >= r.cutoff && lrange[0] >= r.cutoff), comm, PETSC_ERR_ARG_OUTOFRANGE, "-diagram_range / -diagram_lambda_range: the lattice parameters must stay >= the cut-off a = %g (d >= delta0 = a, lambda >= a)", (double)r.cutoff);
  if (nsub <= 0 || nsub > size) nsub = size;
  PetscCall(PetscSubcommCreate(comm, &sub));
  PetscCall(PetscSubcommSetNumber(sub, nsub));
  PetscCall(PetscSubcommSetType(sub, PETSC_SUBCOMM_CONTIGUOUS));
  child = PetscSubcommChild(sub);
  PetscCallMPI(MPI_Comm_rank(child, &crank));
  if (resume) {
    /* a torn last row (a crash mid-write) is cut off (rank 0) and that point done again */
    PetscMPIInt rank;
    PetscCallMPI(MPI_Comm_rank(comm, &rank));
    if (rank == 0) {
      FILE *fp = fopen(csv, "r");
      long  len = 0, keep = 0, pos = 0;
      int   ch;
      if (fp) {
        while ((ch = fgetc(fp)) != EOF) {
          pos++;
          if (ch == '\n') keep = pos;
        }
        len = pos;
        fclose(fp);
        if (keep < len) {
          PetscCheck(truncate(csv, keep) == 0, PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "-diagram_resume: cannot cut the torn last row of %s", csv);
          PetscCall(PetscInfo(NULL, "%s: cut a torn last row of %ld bytes\n", csv, len - keep));
        }
      }
    }
    PetscCallMPI(MPI_Barrier(comm));
    PetscCall(ErmCSVReadKeys(csv, &nkeys, &keys));
  }
  else {
    /* a fresh diagram: start the file (rank 0) before anyone appends */
    PetscMPIInt rank;
    PetscCallMPI(MPI_Comm_rank(comm, &rank));
    if (rank == 0) {
      FILE *fp;
      PetscCheck(!ErmMakeParentDirs(csv), PETSC_COMM_SELF, PETSC_ERR_FILE_OPEN, "-diagram_csv %s: cannot create its folder", csv);
      fp = fopen(csv, "w");
      PetscCheck(fp, PETSC_COMM_SELF, PETSC_ERR_FILE_OPEN, "-diagram_csv %s: cannot open for writing", csv);
      fclose(fp);
    }
  }
  {
    PetscMPIInt rank;
    PetscCallMPI(MPI_Comm_rank(comm, &rank));
    if (rank == 0 && (!resume || nkeys == 0)) {
      FILE *fp = fopen(csv, "r");
      int   empty = !fp || fgetc(fp) == EOF;
      if (fp) fclose(fp);
      if (empty) PetscCall(ErmCSVAppend(PETSC_COMM_SELF, csv, "x,mu,phase,gamma,f,stable,lattice_name,lattice_parameter,status,renormalize,negative_modes,lowest_eigenvalue,lattice_iterations,seconds\n"));
    }
    PetscCallMPI(MPI_Barrier(comm));
  }
  /* whole x rows per colour, so the warm start along mu is the same whatever the distribution */
  npoints = nx * nmu;
  for (PetscInt k = 0; k < npoints; k++)
    if ((k / nmu) % nsub == (PetscInt)sub->color) mine++;
  sm.mode   = r.active ? r.mode : ERM_RENORMALIZE_NONE;
  sm.cutoff = r.cutoff;
  sm.scale  = r.scale_cell ? 0 : r.scale;
  sm.c      = 0;
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-sponge_c", &sm.c, NULL));
  PetscCall(PetscTime(&t0));
  tlast = t0;
  for (PetscInt k = 0; k < npoints; k++) {
    PetscInt  ix = k / nmu, im = k % nmu;
    PetscReal x = ErmRangeValue(x0, x1, nx, ix), mu = ErmRangeValue(m0, m1, nmu, im), gamma = 0.0 - PetscLogReal(x) + 0.0;
    if (ix % nsub != (PetscInt)sub->color) continue;
    if (im == 0)
      for (PetscInt p = 0; p < nphase; p++) prev[p] = 0;
    for (PetscInt p = 0; p < nphase; p++) {
      char             key[128], row[1024], sf[32], sl[32], se[32];
      const char      *done, *status;
      ErmPhaseMinimum  m;
      ErmLatticeResult lr;
      ErmCouplings     b = bare, c;
      PetscErrorCode   ierr;
      PetscLogDouble   ts, te;
      PetscBool        flatlike = (PetscBool)!strncmp(phases[p], "flat", 4), mesh = (PetscBool)(strstr(phases[p], "_mesh") != NULL), stable;
      PetscInt         nneg = -1, its = -1;
      PetscReal        f, lat, low = PETSC_MAX_REAL;
      PetscCall(PetscSNPrintf(key, sizeof(key), "%.17g,%.17g,%s,", (double)x, (double)mu, phases[p]));
      if ((done = ErmCSVFindRow(keys, nkeys, key))) {
        /* done before: its optimum is the next mu's warm start, as in an uninterrupted run */
        if (!ErmCSVField(done, 7, &prev[p])) prev[p] = 0;
        continue;
      }
      PetscCall(PetscTime(&ts));
      b.mu = mu;
      PetscCall(PetscMemzero(&m, sizeof(m)));
      PetscCall(PetscMemzero(&lr, sizeof(lr)));
      /* a failing point (kappa~ <= 0 at some lambda, a diverging relaxation, ...) becomes a row with status error */
      PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
      if (flatlike) {
        ierr = ErmRenormalize(PETSC_COMM_SELF, r.active ? r.mode : ERM_RENORMALIZE_NONE, r.cutoff, r.scale, &b, &c);
        if (!ierr) ierr = ErmFlatMinimize(PETSC_COMM_SELF, &c, range[0], range[1], &m);
      } else {
        sm.bare = b;
        ierr    = ErmSpongeMinimize(PETSC_COMM_SELF, &sm, lrange[0], lrange[1], &m);
      }
      PetscCall(PetscPopErrorHandler());
      if (!ierr && mesh) {
        /* relaxed, lattice optimised; starts at the previous mu's optimum (warm), else at the analytic
           one, else (the analytic phase runs away to the lower bound) at max(2 lo, 4 Delta), clear of the
           self-avoidance contact the mesh would meet at the bound */
        const PetscReal *rg = flatlike ? range : lrange;
        PetscReal        start = warm && prev[p] > 0 ? prev[p] : m.at_lower ? PetscMin(rg[1], PetscMax(2 * rg[0], 4 * bare.Delta)) : m.x;
        PetscCall(ErmDiagramRelaxed(child, flatlike ? "flat" : "sponge", mu, gamma, rg[0], rg[1], start, refine, &r, &lr, &ierr));
      }
      PetscCall(PetscTime(&te));
      if (ierr && crank == 0) {
        const char *text;
        char       *specific = NULL;
        PetscCall(PetscErrorMessage(ierr, &text, &specific));
        PetscCall(PetscPrintf(PETSC_COMM_SELF, "ermorph: phase diagram: x %g, mu %g, %s: error: %s\n", (double)x, (double)mu, phases[p], specific && specific[0] ? specific : (text ? text : "?")));
      }
      if (ierr) {
        f = lat = PETSC_MAX_REAL, stable = PETSC_FALSE, status = "error";
        prev[p] = 0;
      } else if (mesh) {
        f = lr.f, lat = lr.lattice, nneg = lr.negative_modes, its = lr.outer_iterations, low = lr.lowest_eigenvalue;
        /* stable: a lattice minimum (TAO converged, not at a bound) and a stable shape (Hessian inertia) */
        stable = (PetscBool)(lr.stable && lr.converged && !lr.at_lower && !lr.at_upper);
        status = lr.at_lower ? (flatlike ? "collapse_lower_bound" : "uv_runaway_lower_bound") : lr.at_upper ? "unbound_upper_bound" : !lr.converged ? "lattice_not_converged" : lr.stable ? "relaxed_minimum" : "relaxed_unstable";
        prev[p] = lr.lattice;
      } else {
        f = m.f, lat = m.x, stable = (PetscBool)(!m.at_lower && !m.at_upper);
        status = m.at_lower ? (flatlike ? "collapse_lower_bound" : "uv_runaway_lower_bound") : (m.at_upper ? "unbound_upper_bound" : "interior");
      }
      PetscCall(PetscSNPrintf(row, sizeof(row), "%s%.17g,%s,%d,%s,%s,%s,%s,%" PetscInt_FMT ",%s,%" PetscInt_FMT ",%.3g\n", key, (double)gamma, ErmCSVReal(sf, sizeof(sf), f == PETSC_MAX_REAL ? NAN : f), (int)stable, flatlike ? "d" : "lambda", ErmCSVReal(sl, sizeof(sl), lat == PETSC_MAX_REAL ? NAN : lat), status, ErmRenormalizeModes[r.active ? r.mode : ERM_RENORMALIZE_NONE], nneg,
                              ErmCSVReal(se, sizeof(se), low == PETSC_MAX_REAL ? NAN : low), its, te - ts));
      if (crank == 0) PetscCall(ErmCSVAppend(PETSC_COMM_SELF, csv, row));
    }
    idone++;
    if (crank == 0) {
      PetscLogDouble t;
      PetscCall(PetscTime(&t));
      if (idone < mine && t - tlast < 2) continue; /* progress every 2 s and at the end */
      tlast = t;
      PetscCall(PetscPrintf(PETSC_COMM_SELF, "ermorph: phase diagram [%d/%" PetscInt_FMT "]: %" PetscInt_FMT "/%" PetscInt_FMT " points, %.3g s, ETA %.3g s\n", (int)sub->color, nsub, idone, mine, t - t0, (t - t0) / idone * (mine - idone)));
    }
  }
  PetscCallMPI(MPI_Barrier(comm));
  PetscCall(PetscPrintf(comm, "ermorph: phase diagram: %" PetscInt_FMT " x %" PetscInt_FMT " points, %" PetscInt_FMT " phases, written to %s\n", nx, nmu, nphase, csv));
  for (PetscInt i = 0; i < nkeys; i++) PetscCall(PetscFree(keys[i]));
  PetscCall(PetscFree(keys));
  for (PetscInt p = 0; p < nphase; p++) PetscCall(PetscFree(phases[p]));
  PetscCall(PetscSubcommDestroy(&sub));
  PetscFunctionReturn(PETSC_SUCCESS);
}
