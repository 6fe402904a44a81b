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

/* Does the CSV already hold the row key "x,mu,phase,"? (keys written with the same format) */
static PetscBool ErmCSVHasKey(char **keys, PetscInt nkeys, const char key[])
{
  for (PetscInt i = 0; i < nkeys; i++)
    if (!strcmp(keys[i], key)) return PETSC_TRUE;
  return PETSC_FALSE;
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
    char *c1, *c2, *c3;
    if (!strchr(line, '\n')) continue; /* a torn last line (crash mid-write) is not a finished point */
    if (!(c1 = strchr(line, ',')) || !(c2 = strchr(c1 + 1, ',')) || !(c3 = strchr(c2 + 1, ','))) continue;
    c3[1] = 0;
    if (!strcmp(line, "x,mu,phase,")) continue;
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

/* The energy of the -phase mesh on comm at lattice parameter `lattice` (flat: d = cell_perp), from a
   copy of the options database with the point's values, pushed as the default. f = E / V_cell. */
static PetscErrorCode ErmDiagramRelaxedInner(MPI_Comm comm, PetscReal *f, PetscBool *converged)
{
  ErmMesh   mesh;
  ErmEnergy energy;
  Vec       X, G;
  PetscReal E, L[3], gnorm;

  PetscFunctionBeginUser;
  /* The flat sheet is an exact stationary point (zero gradient), so the relaxation is the
     identity; evaluate the mesh's energy and check the gradient. (A real ErmRelaxSolve per point
     is not possible yet: ErmRelaxCreate registers a log stage and a second one in the same
     process fails with "Duplicate stage name".) */
  PetscCall(ErmPhaseCreateFromOptions(comm, &mesh));
  PetscCall(ErmEnergyCreate(mesh, &energy));
  PetscCall(ErmEnergySetFromOptions(energy));
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(VecDuplicate(X, &G));
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &E, G));
  PetscCall(VecNorm(G, NORM_2, &gnorm));
  PetscCall(ErmMeshGetCell(mesh, L, NULL));
  *f         = E / (L[0] * L[1] * L[2]);
  *converged = (PetscBool)(gnorm <= 1e-10 * PetscMax(1.0, PetscAbsReal(E)));
  PetscCall(VecDestroy(&G));
  PetscCall(ErmEnergyDestroy(&energy));
  PetscCall(ErmMeshDestroy(&mesh));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmDiagramRelaxed(MPI_Comm comm, const char phase[], PetscReal mu, PetscReal gamma, PetscReal lattice, PetscInt refine, const ErmRenormalization *r, PetscReal *f, PetscBool *converged, PetscErrorCode *ierr)
{
  PetscOptions opt;
  char        *all, v[64];
  const char  *drop[] = {"-summary", "-vtu", "-checkpoint", "-mesh_out", "-stability", "-stability_only", "-eval_only", "-surface", "-mesh_file", "-restart", "-phase_diagram"};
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
  PetscCall(PetscSNPrintf(v, sizeof(v), "%.17g", (double)lattice));
  PetscCall(PetscOptionsSetValue(opt, flat ? "-cell_perp" : "-cell_size", v));
  PetscCall(PetscSNPrintf(v, sizeof(v), "%" PetscInt_FMT, refine));
  PetscCall(PetscOptionsSetValue(opt, "-phase_refine", v));
  PetscCall(PetscOptionsSetValue(opt, "-relax_quiet", NULL));
  if (r->active && r->scale_cell) {
    /* the analytic flat's L (-cell_parallel), not the mesh's longest edge, which may be d */
    PetscCall(PetscSNPrintf(v, sizeof(v), "%.17g", (double)r->scale));
    PetscCall(PetscOptionsSetValue(opt, "-scale", v));
  }
  PetscCall(PetscOptionsHasName(opt, NULL, "-volume_fraction", &has));
  if (!flat && !has) PetscCall(PetscOptionsSetValue(opt, "-volume_fraction", "0.5"));
  PetscCall(PetscOptionsPush(opt));
  PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
  *ierr = ErmDiagramRelaxedInner(comm, f, converged); /* on error the scene leaks; the row says error */
  PetscCall(PetscPopErrorHandler());
  PetscCall(PetscOptionsPop());
  PetscCall(PetscOptionsDestroy(&opt));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmPhaseDiagramRun(MPI_Comm comm)
{
  char               sx[128] = "1:1:1", smu[128] = "0:0:1", csv[PETSC_MAX_PATH_LEN] = "phase_diagram.csv", *phases[8];
  PetscInt           nphase = 8, nx, nmu, nkeys = 0, nrange = 2, nsub = 0, npoints, mine = 0, idone = 0;
  PetscReal          x0, x1, m0, m1, range[2] = {0, 0}, lpar = 1, cell[3];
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

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  bare.kappa = 5, bare.mu = 0, bare.Delta = 0.1, bare.B = 0;
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-kappa", &bare.kappa, NULL));
  bare.kappa_G = bare.kappa;
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-kappa_G", &bare.kappa_G, NULL));
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-Delta", &bare.Delta, NULL));
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-B", &bare.B, NULL));
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-cell_parallel", &lpar, NULL));
  PetscOptionsBegin(comm, NULL, "Phase diagram of the analytic phases (docs/phase-diagram.md)", "ErmPhaseDiagramRun");
  PetscCall(PetscOptionsString("-diagram_x", "Phase diagram: x = exp(-gamma) points a:b:n", "ErmPhaseDiagramRun", sx, sx, sizeof(sx), NULL));
  PetscCall(PetscOptionsString("-diagram_mu", "Phase diagram: mu points a:b:n", "ErmPhaseDiagramRun", smu, smu, sizeof(smu), NULL));
  PetscCall(PetscOptionsStringArray("-diagram_phases", "Phase diagram: comma-separated phases: flat, sponge (analytic), flat_mesh", "ErmPhaseDiagramRun", phases, &nphase, &phases_set));
  PetscCall(PetscOptionsString("-diagram_csv", "Phase diagram: CSV file, one row per point and phase, appended and fsync'ed", "ErmPhaseDiagramRun", csv, csv, sizeof(csv), NULL));
  PetscCall(PetscOptionsBool("-diagram_resume", "Phase diagram: skip the points and phases already in the CSV", "ErmPhaseDiagramRun", resume, &resume, NULL));
  PetscCall(PetscOptionsRealArray("-diagram_range", "Phase diagram: lo,hi of the lattice parameter d or lambda (default: a, or Delta/2 without renormalisation; hi = 1000 lo)", "ErmPhaseDiagramRun", range, &nrange, &range_set));
  PetscCall(PetscOptionsInt("-diagram_refine", "Phase diagram: -phase_refine of the flat_mesh phase", "ErmPhaseDiagramRun", refine, &refine, NULL));
  PetscCall(PetscOptionsInt("-diagram_subcomms", "Phase diagram: PetscSubcomm colours the points are spread over (default: one per rank)", "ErmPhaseDiagramRun", nsub, &nsub, NULL));
  PetscOptionsEnd();
  if (!phases_set) {
    PetscCall(PetscStrallocpy("flat", &phases[0]));
    PetscCall(PetscStrallocpy("sponge", &phases[1]));
    nphase = 2;
  }
  for (PetscInt p = 0; p < nphase; p++) {
    PetscBool ok = (PetscBool)(!strcmp(phases[p], "flat") || !strcmp(phases[p], "sponge") || !strcmp(phases[p], "flat_mesh"));
    PetscCheck(ok, comm, PETSC_ERR_SUP, "-diagram_phases %s: the phase diagram knows flat, sponge (analytic) and flat_mesh (the -phase flat mesh's energy at the analytic d*) so far; relaxed phases need one ErmRelaxSolve per point, which fails in one process (ErmRelaxCreate registers its log stage every time)", phases[p]);
  }
  PetscCheck(!range_set || nrange == 2, comm, PETSC_ERR_ARG_WRONG, "-diagram_range takes lo,hi");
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
      if (empty) PetscCall(ErmCSVAppend(PETSC_COMM_SELF, csv, "x,mu,phase,gamma,f,stable,lattice_name,lattice_parameter,status,renormalize,seconds\n"));
    }
    PetscCallMPI(MPI_Barrier(comm));
  }
  npoints = nx * nmu;
  for (PetscInt k = 0; k < npoints; k++)
    if (k % nsub == (PetscInt)sub->color) mine++;
  sm.mode   = r.active ? r.mode : ERM_RENORMALIZE_NONE;
  sm.cutoff = r.cutoff;
  sm.scale  = r.scale_cell ? 0 : r.scale;
  sm.c      = 0;
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-sponge_c", &sm.c, NULL));
  PetscCall(PetscTime(&t0));
  tlast = t0;
  for (PetscInt k = 0; k < npoints; k++) {
    PetscInt  ix = k / nmu, im = k % nmu;
    PetscReal x = ErmRangeValue(x0, x1, nx, ix), mu = ErmRangeValue(m0, m1, nmu, im);
    if (k % nsub != (PetscInt)sub->color) continue;
    for (PetscInt p = 0; p < nphase; p++) {
      char            key[128], row[512];
      ErmPhaseMinimum m;
      ErmCouplings    b = bare, c;
      PetscErrorCode  ierr;
      PetscLogDouble  ts, te;
      const char     *relaxed_status;
      PetscCall(PetscSNPrintf(key, sizeof(key), "%.17g,%.17g,%s,", (double)x, (double)mu, phases[p]));
      if (ErmCSVHasKey(keys, nkeys, key)) continue;
      PetscCall(PetscTime(&ts));
      b.mu = mu;
      PetscCall(PetscMemzero(&m, sizeof(m)));
      /* a failing point (kappa~ <= 0 at some lambda, ...) becomes a row with status error */
      PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
      if (!strcmp(phases[p], "flat") || !strcmp(phases[p], "flat_mesh")) {
        ierr = ErmRenormalize(PETSC_COMM_SELF, r.active ? r.mode : ERM_RENORMALIZE_NONE, r.cutoff, r.scale, &b, &c);
        if (!ierr) ierr = ErmFlatMinimize(PETSC_COMM_SELF, &c, range[0], range[1], &m);
      } else {
        sm.bare = b;
        ierr    = ErmSpongeMinimize(PETSC_COMM_SELF, &sm, range[0], range[1], &m);
      }
      PetscCall(PetscPopErrorHandler());
      if (!ierr && !strcmp(phases[p], "flat_mesh")) {
        /* the -phase flat mesh at the analytic d* */
        PetscBool conv = PETSC_FALSE;
        PetscCall(ErmDiagramRelaxed(child, "flat", mu, 0.0 - PetscLogReal(x), m.x, refine, &r, &m.f, &conv, &ierr));
        m.at_lower = m.at_upper = PETSC_FALSE;
        relaxed_status = conv ? "mesh_stationary" : "mesh_not_stationary";
      } else relaxed_status = NULL;
      PetscCall(PetscTime(&te));
      if (ierr && crank == 0) {
        const char *text;
        char       *specific = NULL;
        PetscCall(PetscErrorMessage(ierr, &text, &specific));
        PetscCall(PetscPrintf(PETSC_COMM_SELF, "ermorph: phase diagram: x %g, mu %g, %s: error: %s\n", (double)x, (double)mu, phases[p], specific && specific[0] ? specific : (text ? text : "?")));
      }
      PetscCall(PetscSNPrintf(row, sizeof(row), "%s%.17g,%.17g,%d,%s,%.17g,%s,%s,%.3g\n", key, (double)(0.0 - PetscLogReal(x)) + 0.0, ierr ? (double)NAN : (double)m.f, !ierr && !m.at_lower && !m.at_upper && (!relaxed_status || relaxed_status[5] == 's'), strncmp(phases[p], "flat", 4) ? "lambda" : "d", ierr ? (double)NAN : (double)m.x,
                              ierr ? "error" : relaxed_status ? relaxed_status : (m.at_lower ? (strncmp(phases[p], "flat", 4) ? "uv_runaway_lower_bound" : "collapse_lower_bound") : (m.at_upper ? "unbound_upper_bound" : "interior")), ErmRenormalizeModes[r.active ? r.mode : ERM_RENORMALIZE_NONE], te - ts));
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
