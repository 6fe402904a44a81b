/* The phase diagram over (x = exp(-gamma), mu) (docs/phase-diagram.md): one CSV row per point and
   phase under one of three protocols (paper: the paper's pinned lengths; relaxed: relaxed meshes
   with the lattice parameter optimised; analytic: the mean-field flat and sponge formulas minimised
   over their lattice parameter), appended and fsync'ed row by row, resumable, the points spread
   over PetscSubcomm colours; then the transition lines (lines.c). */
#include <ermorph.h>
#include <unistd.h>
#include "physicsimpl.h"

const char *const ErmDiagramProtocols[] = {"paper", "relaxed", "analytic", "ErmDiagramProtocol", "ERM_PROTOCOL_", NULL};
static const char *const ErmAllPhases[] = {"flat", "helicoid", "sponge", "droplet", "nematic", "yjunction", "saddle"};
#define ERM_NALL 7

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

/* x points are log-spaced when -diagram_x_log (x = exp(-gamma): even steps in gamma) */
static PetscReal ErmRangeValue(PetscReal a, PetscReal b, PetscInt n, PetscInt i, PetscBool logs)
{
  if (n == 1) return a;
  if (logs) return a * PetscPowReal(b / a, (PetscReal)i / (PetscReal)(n - 1));
  return a + (b - a) * (PetscReal)i / (PetscReal)(n - 1);
}

/* A copy of the options database for one phase at one point: the point's -phase, -mu, -gamma,
   -phase_refine; outputs and modes of a single run dropped. */
static PetscErrorCode ErmDiagramPointOptions(const ErmDiagram *d, const char phase[], PetscReal mu, PetscReal gamma, PetscOptions *opt)
{
  char       *all, v[64];
  const char *drop[] = {"-summary", "-vtu", "-checkpoint", "-mesh_out", "-stability", "-stability_only", "-eval_only", "-surface", "-mesh_file", "-restart", "-phase_diagram", "-stability_vtu", "-stability_csv"};
  PetscBool   has;

  PetscFunctionBeginUser;
  PetscCall(PetscOptionsGetAll(NULL, &all));
  PetscCall(PetscOptionsCreate(opt));
  PetscCall(PetscOptionsInsertString(*opt, all));
  PetscCall(PetscFree(all));
  for (size_t i = 0; i < sizeof(drop) / sizeof(drop[0]); i++) PetscCall(PetscOptionsClearValue(*opt, drop[i]));
  PetscCall(PetscOptionsSetValue(*opt, "-phase", phase));
  PetscCall(PetscSNPrintf(v, sizeof(v), "%.17g", (double)mu));
  PetscCall(PetscOptionsSetValue(*opt, "-mu", v));
  PetscCall(PetscSNPrintf(v, sizeof(v), "%.17g", (double)gamma));
  PetscCall(PetscOptionsSetValue(*opt, "-gamma", v));
  PetscCall(PetscSNPrintf(v, sizeof(v), "%" PetscInt_FMT, d->refine));
  PetscCall(PetscOptionsSetValue(*opt, "-phase_refine", v));
  PetscCall(PetscOptionsSetValue(*opt, "-relax_quiet", NULL));
  /* remeshing between cycles wrecked the relaxed sponge at small lambda (lambda 0.2, mu 0.125: E
     from -79 to +1688 after the first remesh, then a vertex of degree 32): off unless asked for */
  PetscCall(PetscOptionsHasName(*opt, NULL, "-relax_remesh", &has));
  if (!has) PetscCall(PetscOptionsSetValue(*opt, "-relax_remesh", "0"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscBool ErmHasVolumeOption(PetscOptions opt)
{
  PetscBool a = PETSC_FALSE, b = PETSC_FALSE, c = PETSC_FALSE;
  PetscCallAbort(PETSC_COMM_SELF, PetscOptionsHasName(opt, NULL, "-volume", &a));
  PetscCallAbort(PETSC_COMM_SELF, PetscOptionsHasName(opt, NULL, "-volume_fraction", &b));
  PetscCallAbort(PETSC_COMM_SELF, PetscOptionsHasName(opt, NULL, "-volume_keep", &c));
  return (PetscBool)(a || b || c);
}

static PetscErrorCode ErmDiagramAnalytic(ErmDiagram *d, const char phase[], PetscReal mu, ErmDiagramRow *row)
{
  ErmPhaseMinimum m;
  ErmCouplings    b = d->bare, c;
  PetscBool       flat = (PetscBool)!strcmp(phase, "flat");

  PetscFunctionBeginUser;
  PetscCheck(flat || !strcmp(phase, "sponge"), PETSC_COMM_SELF, PETSC_ERR_SUP, "-diagram_protocol analytic knows flat and sponge only");
  b.mu = mu;
  if (flat) {
    PetscCall(ErmRenormalize(PETSC_COMM_SELF, d->r.active ? d->r.mode : ERM_RENORMALIZE_NONE, d->r.cutoff, d->r.scale, &b, &c));
    PetscCall(ErmFlatMinimize(PETSC_COMM_SELF, &c, d->range[0], d->range[1], &m));
  } else {
    ErmSpongeModel sm = d->sm;
    sm.bare           = b;
    PetscCall(ErmSpongeMinimize(PETSC_COMM_SELF, &sm, d->lrange[0], d->lrange[1], &m));
  }
  row->f = m.f, row->lattice = m.x;
  row->stable = row->eligible = (PetscBool)(!m.at_lower && !m.at_upper);
  PetscCall(PetscStrncpy(row->lattice_name, flat ? "d" : "lambda", sizeof(row->lattice_name)));
  PetscCall(PetscStrncpy(row->status, m.at_lower ? (flat ? "collapse_lower_bound" : "uv_runaway_lower_bound") : (m.at_upper ? "unbound_upper_bound" : "interior"), sizeof(row->status)));
  PetscCall(PetscStrncpy(row->mesh, "none", sizeof(row->mesh)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmDiagramRelaxed(ErmDiagram *d, const char phase[], PetscReal mu, PetscReal gamma, PetscReal start, ErmDiagramRow *row)
{
  PetscOptions     opt;
  ErmLatticeResult lr;
  PetscBool        flat = (PetscBool)!strcmp(phase, "flat");
  const PetscReal *rg   = flat ? d->range : d->lrange;
  const char      *ln;

  PetscFunctionBeginUser;
  PetscCall(ErmDiagramPointOptions(d, phase, mu, gamma, &opt));
  if (flat && d->r.active && d->r.scale_cell) { /* the flat's L is -cell_parallel, not its longest edge d */
    char v[64];
    PetscCall(PetscSNPrintf(v, sizeof(v), "%.17g", (double)d->r.scale));
    PetscCall(PetscOptionsSetValue(opt, "-scale", v));
  }
  /* the closed cells hold their volume (else mu > 0 shrinks a droplet to nothing) */
  if (!strcmp(phase, "sponge") && !ErmHasVolumeOption(opt)) PetscCall(PetscOptionsSetValue(opt, "-volume_fraction", "0.5"));
  if (!strcmp(phase, "droplet") && !ErmHasVolumeOption(opt)) PetscCall(PetscOptionsSetValue(opt, "-volume_keep", NULL));
  if (flat && start <= 0) { /* no warm start: the analytic flat optimum (exact for the flat mesh) */
    ErmDiagramRow a;
    PetscCall(ErmDiagramAnalytic(d, phase, mu, &a));
    start = a.lattice;
  }
  PetscCall(ErmLatticePhaseMinimize(d->child, opt, phase, rg[0], rg[1], start, &lr));
  PetscCall(PetscOptionsDestroy(&opt));
  PetscCall(ErmLatticeName(phase, &ln));
  PetscCall(PetscStrncpy(row->lattice_name, ln, sizeof(row->lattice_name)));
  row->iterations = lr.outer_iterations;
  PetscCall(PetscStrncpy(row->mesh, lr.unbounded ? "unbounded_below" : lr.relax_reason, sizeof(row->mesh)));
  PetscCall(PetscStrncpy(row->relax_verdict, ErmRelaxVerdicts[lr.relax_verdict], sizeof(row->relax_verdict)));
  row->exit_code = lr.exit_code;
  if (lr.stopped) { /* no optimum; the lattice column: where the relaxation stopped */
    row->lattice = lr.lattice;
    PetscCall(PetscStrncpy(row->status, lr.relax_verdict == ERM_RELAX_UNBOUNDED_BELOW ? "unbounded_below" : lr.relax_verdict == ERM_RELAX_DEGENERATE_MESH ? "degenerate_mesh" : "relax_not_converged", sizeof(row->status)));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  row->f = lr.f, row->lattice = lr.lattice, row->negative_modes = lr.negative_modes, row->lowest = lr.lowest_eigenvalue;
  row->stable   = (PetscBool)(lr.stable && lr.converged && lr.relax_converged && !lr.at_lower && !lr.at_upper);
  row->eligible = row->stable;
  /* the shape's relaxation verdict first (a lattice "optimum" of unrelaxed shapes is none), then
     the lattice optimum, then the Hessian's index */
  PetscCall(PetscStrncpy(row->status, lr.relax_verdict != ERM_RELAX_CONVERGED ? "relax_not_converged" : lr.at_lower ? "at_lower_bound" : lr.at_upper ? "at_upper_bound" : !lr.converged ? "lattice_not_converged" : lr.stable ? "interior_minimum" : "unstable", sizeof(row->status)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The paper's f (paper.c) and, with certify (always for yjunction and saddle, whose f it is), the
   pinned mesh relaxed and certified by the Hessian. */
/* A point's caught error, printed once by the colour's first rank. */
static PetscErrorCode ErmDiagramReportError(ErmDiagram *d, PetscErrorCode ierr, const char where[])
{
  const char *text;
  char       *specific = NULL;
  PetscMPIInt crank;

  PetscFunctionBeginUser;
  PetscCall(PetscErrorMessage(ierr, &text, &specific));
  PetscCallMPI(MPI_Comm_rank(d->child, &crank));
  if (crank == 0) PetscCall(PetscPrintf(PETSC_COMM_SELF, "ermorph: phase diagram: %s: %s\n", where, specific && specific[0] ? specific : (text ? text : "?")));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmDiagramPaper(ErmDiagram *d, const char phase[], PetscReal mu, PetscReal gamma, PetscBool certify, ErmDiagramRow *row)
{
  ErmPaperValue v;
  PetscBool     junction = (PetscBool)(!strcmp(phase, "yjunction") || !strcmp(phase, "saddle")), has;
  PetscOptions  opt;
  ErmMeshRun    run;
  static const char *names[][2] = {{"flat", "d"}, {"helicoid", "r"}, {"sponge", "lambda"}, {"droplet", "R"}, {"nematic", "s"}, {"yjunction", "L"}, {"saddle", "L"}};

  PetscFunctionBeginUser;
  PetscCall(ErmPaperAnalytic(PETSC_COMM_SELF, &d->paper, phase, mu, gamma, &v));
  for (int i = 0; i < ERM_NALL; i++)
    if (!strcmp(names[i][0], phase)) PetscCall(PetscStrncpy(row->lattice_name, names[i][1], sizeof(row->lattice_name)));
  row->lattice = v.lattice;
  if (v.defined) row->f = v.f;
  row->eligible = v.defined;
  PetscCall(PetscStrncpy(row->status, v.status, sizeof(row->status)));
  PetscCall(PetscStrncpy(row->mesh, "none", sizeof(row->mesh)));
  if (!(certify && d->paper.certify) && !junction) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmDiagramPointOptions(d, phase, mu, gamma, &opt));
  PetscCall(ErmPaperMeshOptions(&d->paper, phase, gamma, &v, opt, &has));
  {
    PetscBool given;
    char      n[32];
    PetscCall(PetscOptionsHasName(NULL, NULL, "-relax_cycles", &given));
    PetscCall(PetscSNPrintf(n, sizeof(n), "%" PetscInt_FMT, d->paper.relax_cycles));
    if (!given) PetscCall(PetscOptionsSetValue(opt, "-relax_cycles", n));
  }
  if (has) {
    PetscErrorCode ierr;
    PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
    ierr = ErmPhaseMeshRun(d->child, opt, NULL, PETSC_TRUE, (PetscBool)(certify && d->paper.certify), &run, NULL);
    PetscCall(PetscPopErrorHandler());
    if (ierr) {
      char where[128];
      PetscCall(PetscSNPrintf(where, sizeof(where), "mu %g, gamma %g, %s: the pinned mesh failed", (double)mu, (double)gamma, phase));
      PetscCall(ErmDiagramReportError(d, ierr, where));
      PetscCall(PetscStrncpy(row->mesh, "error", sizeof(row->mesh)));
    } else {
      if (run.failed) {
        PetscMPIInt crank;
        PetscCallMPI(MPI_Comm_rank(d->child, &crank));
        if (crank == 0) PetscCall(PetscPrintf(PETSC_COMM_SELF, "ermorph: phase diagram: mu %g, gamma %g, %s: the relaxation of the pinned mesh failed: %s\n", (double)mu, (double)gamma, phase, run.cause));
      }
      PetscCall(PetscStrncpy(row->mesh, run.failed ? "relax_error" : run.unbounded ? "unbounded_below" : !run.finite ? "non_finite" : run.converged ? "converged" : "not_converged", sizeof(row->mesh)));
      PetscCall(PetscStrncpy(row->relax_verdict, run.failed ? "error" : ErmRelaxVerdicts[run.relax_verdict], sizeof(row->relax_verdict)));
      row->exit_code = run.exit_code;
      if (certify && d->paper.certify && !run.certified) PetscCall(PetscStrlcat(row->mesh, "_uncertified", sizeof(row->mesh)));
      row->negative_modes = run.negative_modes, row->lowest = run.lowest_eigenvalue, row->stable = (PetscBool)(run.stable && run.converged);
      row->iterations = run.iterations;
      if (junction) {
        /* the relaxed shape where the relaxation converged, else the pinned start (status says which) */
        PetscReal E = run.converged ? run.E : run.E0;
        row->f        = (E + ErmPaperJunctionEntropy(&d->paper, phase)) / run.V;
        row->eligible = (PetscBool)!PetscIsInfOrNanReal(row->f);
        PetscCall(PetscStrncpy(row->status, run.converged ? "relaxed_pinned_cell" : "start_shape_pinned_cell", sizeof(row->status)));
      }
    }
  } else PetscCall(PetscStrncpy(row->mesh, "no_mesh", sizeof(row->mesh)));
  PetscCall(PetscOptionsDestroy(&opt));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmDiagramEvaluate(ErmDiagram *d, const char phase[], PetscReal x, PetscReal mu, PetscBool certify, PetscReal start, ErmDiagramRow *row)
{
  PetscReal      gamma = 0.0 - PetscLogReal(x) + 0.0; /* + 0.0: no -0 in the CSV at x = 1 */
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(row, sizeof(*row)));
  row->f = row->lattice = row->lowest = PETSC_MAX_REAL;
  row->negative_modes = row->iterations = row->exit_code = -1;
  PetscCall(PetscStrncpy(row->relax_verdict, "none", sizeof(row->relax_verdict)));
  /* a failing point (kappa~ <= 0, a diverging relaxation, ...) becomes a row with status error */
  PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
  if (d->protocol == ERM_PROTOCOL_PAPER) ierr = ErmDiagramPaper(d, phase, mu, gamma, certify, row);
  else if (d->protocol == ERM_PROTOCOL_RELAXED) ierr = ErmDiagramRelaxed(d, phase, mu, gamma, start, row);
  else ierr = ErmDiagramAnalytic(d, phase, mu, row);
  PetscCall(PetscPopErrorHandler());
  if (ierr) {
    char where[128];
    PetscCall(PetscSNPrintf(where, sizeof(where), "x %g, mu %g, %s: error", (double)x, (double)mu, phase));
    PetscCall(ErmDiagramReportError(d, ierr, where));
    row->f = row->lattice = PETSC_MAX_REAL, row->stable = row->eligible = PETSC_FALSE;
    PetscCall(PetscStrncpy(row->status, "error", sizeof(row->status)));
    PetscCall(PetscStrncpy(row->relax_verdict, "error", sizeof(row->relax_verdict)));
    row->exit_code = (PetscInt)ErmExitCodeFromError(ierr);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmDiagramSetFromOptions(MPI_Comm comm, ErmDiagram *d, PetscInt *nx, PetscInt *nmu, PetscReal *x0, PetscReal *x1, PetscReal *m0, PetscReal *m1, PetscBool *xlog, PetscBool *resume, PetscBool *warm, PetscInt *nsub)
{
  char      sx[128] = "0.05:20:6", smu[128] = "-2:2:6";
  PetscInt  nrange = 2, nlrange = 2, protocol = ERM_PROTOCOL_PAPER;
  PetscBool phases_set, range_set, lrange_set, lines_set, per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_FALSE};
  PetscReal lpar = 1, cell[3];

  PetscFunctionBeginUser;
  d->bare.kappa = 5, d->bare.mu = 0, d->bare.Delta = 0.1, d->bare.B = 0;
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-kappa", &d->bare.kappa, NULL));
  d->bare.kappa_G = d->bare.kappa;
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-kappa_G", &d->bare.kappa_G, NULL));
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-Delta", &d->bare.Delta, NULL));
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-B", &d->bare.B, NULL));
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-cell_parallel", &lpar, NULL));
  d->nphase = 8, d->refine = 1, d->line_tol = 1e-4;
  PetscCall(PetscStrncpy(d->csv, "phase_diagram.csv", sizeof(d->csv)));
  PetscOptionsBegin(comm, NULL, "Phase diagram (docs/phase-diagram.md)", "ErmPhaseDiagramRun");
  PetscCall(PetscOptionsEList("-diagram_protocol", "Phase diagram: paper (the paper's pinned lengths), relaxed (relaxed meshes, lattice parameter optimised, Hessian-certified) or analytic (mean-field flat and sponge formulas, lattice parameter optimised)", "ErmPhaseDiagramRun", ErmDiagramProtocols, 3, ErmDiagramProtocols[protocol], &protocol, NULL));
  PetscCall(PetscOptionsString("-diagram_x", "Phase diagram: x = exp(-gamma) points a:b:n", "ErmPhaseDiagramRun", sx, sx, sizeof(sx), NULL));
  PetscCall(PetscOptionsBool("-diagram_x_log", "Phase diagram: log-spaced x (even steps in gamma)", "ErmPhaseDiagramRun", *xlog, xlog, NULL));
  PetscCall(PetscOptionsString("-diagram_mu", "Phase diagram: mu points a:b:n", "ErmPhaseDiagramRun", smu, smu, sizeof(smu), NULL));
  PetscCall(PetscOptionsStringArray("-diagram_phases", "Phase diagram: comma-separated phases (default all seven: flat,helicoid,sponge,droplet,nematic,yjunction,saddle; analytic protocol: flat,sponge)", "ErmPhaseDiagramRun", d->phases, &d->nphase, &phases_set));
  PetscCall(PetscOptionsString("-diagram_csv", "Phase diagram: CSV file, one row per point and phase, appended and fsync'ed", "ErmPhaseDiagramRun", d->csv, d->csv, sizeof(d->csv), NULL));
  PetscCall(PetscOptionsString("-diagram_lines", "Phase diagram: CSV of the transition lines (default: the -diagram_csv name with _lines before .csv)", "ErmDiagramLines", d->lines, d->lines, sizeof(d->lines), &lines_set));
  PetscCall(PetscOptionsReal("-diagram_line_tol", "Phase diagram: tolerance in mu of the bisection of a transition between grid neighbours (0: no lines)", "ErmDiagramLines", d->line_tol, &d->line_tol, NULL));
  PetscCall(PetscOptionsBool("-diagram_resume", "Phase diagram: skip the points and phases already in the CSV", "ErmPhaseDiagramRun", *resume, resume, NULL));
  PetscCall(PetscOptionsRealArray("-diagram_range", "Phase diagram: lo,hi of the flat's spacing d (analytic, relaxed; default: a, or Delta/2 without renormalisation; hi = 1000 lo)", "ErmPhaseDiagramRun", d->range, &nrange, &range_set));
  PetscCall(PetscOptionsRealArray("-diagram_lambda_range", "Phase diagram: lo,hi of the other phases' lattice parameter (analytic, relaxed; default -diagram_range)", "ErmPhaseDiagramRun", d->lrange, &nlrange, &lrange_set));
  PetscCall(PetscOptionsInt("-diagram_refine", "Phase diagram: -phase_refine of the meshes", "ErmPhaseDiagramRun", d->refine, &d->refine, NULL));
  PetscCall(PetscOptionsBool("-diagram_warm", "Phase diagram (relaxed): start a lattice optimisation at the previous mu's optimum on the same x row", "ErmPhaseDiagramRun", *warm, warm, NULL));
  PetscCall(PetscOptionsInt("-diagram_subcomms", "Phase diagram: PetscSubcomm colours the points are spread over (default: one per rank)", "ErmPhaseDiagramRun", *nsub, nsub, NULL));
  PetscOptionsEnd();
  d->protocol = (ErmDiagramProtocol)protocol;
  if (!lines_set) {
    size_t n;
    PetscCall(PetscStrlen(d->csv, &n));
    if (n > 4 && !strcmp(d->csv + n - 4, ".csv")) n -= 4;
    PetscCall(PetscSNPrintf(d->lines, sizeof(d->lines), "%.*s_lines.csv", (int)n, d->csv));
  }
  if (!phases_set) {
    d->nphase = d->protocol == ERM_PROTOCOL_ANALYTIC ? 2 : ERM_NALL;
    for (PetscInt p = 0; p < d->nphase; p++) PetscCall(PetscStrallocpy(d->protocol == ERM_PROTOCOL_ANALYTIC ? (p ? "sponge" : "flat") : ErmAllPhases[p], &d->phases[p]));
  }
  for (PetscInt p = 0; p < d->nphase; p++) {
    PetscBool ok = PETSC_FALSE;
    for (int i = 0; i < ERM_NALL; i++) ok = (PetscBool)(ok || !strcmp(d->phases[p], ErmAllPhases[i]));
    if (d->protocol == ERM_PROTOCOL_ANALYTIC) ok = (PetscBool)(!strcmp(d->phases[p], "flat") || !strcmp(d->phases[p], "sponge"));
    PetscCheck(ok, comm, PETSC_ERR_ARG_UNKNOWN_TYPE, "-diagram_phases %s: the %s protocol knows %s", d->phases[p], ErmDiagramProtocols[protocol], d->protocol == ERM_PROTOCOL_ANALYTIC ? "flat and sponge" : "flat, helicoid, sponge, droplet, nematic, yjunction, saddle");
  }
  PetscCheck(!range_set || nrange == 2, comm, PETSC_ERR_ARG_WRONG, "-diagram_range takes lo,hi");
  PetscCheck(!lrange_set || nlrange == 2, comm, PETSC_ERR_ARG_WRONG, "-diagram_lambda_range takes lo,hi");
  PetscCheck(d->line_tol >= 0, comm, PETSC_ERR_ARG_OUTOFRANGE, "-diagram_line_tol %g must be >= 0", (double)d->line_tol);
  PetscCall(ErmParseRange(comm, "-diagram_x", sx, x0, x1, nx));
  PetscCall(ErmParseRange(comm, "-diagram_mu", smu, m0, m1, nmu));
  PetscCheck(*x0 > 0 && *x1 > 0, comm, PETSC_ERR_ARG_OUTOFRANGE, "-diagram_x: x = exp(-gamma) must be > 0");
  /* renormalisation as for a run (relaxed, analytic): -renormalize, -cutoff, -scale (cell: flat at
     L = -cell_parallel, the others at their lattice parameter) */
  cell[0] = cell[1] = lpar, cell[2] = 0;
  PetscCall(ErmRenormalizationSetFromOptions(comm, cell, per, &d->bare, &d->r));
  if (!range_set) {
    d->range[0] = d->r.active ? d->r.cutoff : 0.5 * d->bare.Delta;
    d->range[1] = 1000 * d->range[0];
  }
  if (!lrange_set) d->lrange[0] = d->range[0], d->lrange[1] = d->range[1];
  PetscCheck(d->range[0] > 0 && d->range[1] > d->range[0] && d->lrange[0] > 0 && d->lrange[1] > d->lrange[0], comm, PETSC_ERR_ARG_OUTOFRANGE, "-diagram_range %g,%g / -diagram_lambda_range %g,%g: need 0 < lo < hi", (double)d->range[0], (double)d->range[1], (double)d->lrange[0], (double)d->lrange[1]);
  PetscCheck(!d->r.active || (d->range[0] >= d->r.cutoff && d->lrange[0] >= d->r.cutoff), comm, PETSC_ERR_ARG_OUTOFRANGE, "-diagram_range / -diagram_lambda_range: the lattice parameters must stay >= the cut-off a = %g", (double)d->r.cutoff);
  d->sm.mode   = d->r.active ? d->r.mode : ERM_RENORMALIZE_NONE;
  d->sm.cutoff = d->r.cutoff;
  d->sm.scale  = d->r.scale_cell ? 0 : d->r.scale;
  d->sm.c      = 0;
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-sponge_c", &d->sm.c, NULL));
  if (d->protocol == ERM_PROTOCOL_PAPER) PetscCall(ErmPaperModelSetFromOptions(comm, &d->paper));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static const char ErmDiagramHeader[] = "x,mu,phase,gamma,f,stable,lattice_name,lattice_parameter,status,renormalize,negative_modes,lowest_eigenvalue,lattice_iterations,protocol,eligible,mesh_relaxation,relax_verdict,exit_code,seconds\n";

/* rank 0 starts a fresh CSV, or on resume cuts a torn last row (a crash mid-write) */
static PetscErrorCode ErmDiagramPrepareCSV(MPI_Comm comm, const char csv[], PetscBool resume)
{
  PetscMPIInt rank;
  int         other = 0; /* the resumed CSV's header is another version's */

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0 && resume) {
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
  } else if (rank == 0) {
    FILE *fp;
    PetscCheck(!ErmMakeParentDirs(csv), PETSC_COMM_SELF, PETSC_ERR_FILE_OPEN, "-diagram_csv %s: cannot create its folder", csv);
    fp = fopen(csv, "w");
    PetscCheck(fp, PETSC_COMM_SELF, PETSC_ERR_FILE_OPEN, "-diagram_csv %s: cannot open for writing", csv);
    fclose(fp);
  }
  if (rank == 0) {
    FILE *fp    = fopen(csv, "r");
    int   empty = !fp || fgetc(fp) == EOF;
    if (fp) fclose(fp);
    if (empty) PetscCall(ErmCSVAppend(PETSC_COMM_SELF, csv, ErmDiagramHeader));
    else {
      /* a resumed CSV must have this version's columns: rows of two layouts would not parse */
      char line[512] = "";
      fp = fopen(csv, "r");
      if (fp && !fgets(line, sizeof(line), fp)) line[0] = 0;
      if (fp) fclose(fp);
      other = strcmp(line, ErmDiagramHeader) ? 1 : 0;
    }
  }
  PetscCallMPI(MPI_Bcast(&other, 1, MPI_INT, 0, comm));
  PetscCheck(!other, comm, PETSC_ERR_FILE_UNEXPECTED, "-diagram_resume: %s has other columns than this version writes (%s); start a new -diagram_csv", csv, ErmDiagramHeader);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static const char *ErmCSVFindRow(char **rows, PetscInt nrows, const char key[])
{
  size_t n = strlen(key);
  for (PetscInt i = 0; i < nrows; i++)
    if (!strncmp(rows[i], key, n)) return rows[i];
  return NULL;
}

PetscErrorCode ErmPhaseDiagramRun(MPI_Comm comm)
{
  ErmDiagram     d;
  PetscInt       nx, nmu, nkeys = 0, nsub = 0, npoints, mine = 0, idone = 0;
  PetscReal      x0, x1, m0, m1, prev[8];
  PetscBool      resume = PETSC_FALSE, warm = PETSC_TRUE, xlog = PETSC_FALSE;
  PetscSubcomm   sub;
  PetscMPIInt    size, crank;
  char         **keys = NULL;
  ErmProgress    progress;
  PetscLogStage  stage;
  const char    *renorm;

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(&d, sizeof(d)));
  PetscCall(ErmLogStageGet("ErmPhaseDiagram", &stage));
  PetscCall(PetscLogStagePush(stage));
  d.comm = comm;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCall(ErmDiagramSetFromOptions(comm, &d, &nx, &nmu, &x0, &x1, &m0, &m1, &xlog, &resume, &warm, &nsub));
  renorm = d.protocol == ERM_PROTOCOL_PAPER ? "consistent" : ErmRenormalizeModes[d.r.active ? d.r.mode : ERM_RENORMALIZE_NONE];
  if (nsub <= 0 || nsub > size) nsub = size;
  PetscCall(PetscSubcommCreate(comm, &sub));
  PetscCall(PetscSubcommSetNumber(sub, nsub));
  PetscCall(PetscSubcommSetType(sub, PETSC_SUBCOMM_CONTIGUOUS));
  d.child   = PetscSubcommChild(sub);
  d.color   = (PetscInt)sub->color;
  d.ncolors = nsub;
  PetscCallMPI(MPI_Comm_rank(d.child, &crank));
  PetscCall(ErmDiagramPrepareCSV(comm, d.csv, resume));
  if (resume) PetscCall(ErmCSVReadRows(d.csv, &nkeys, &keys));
  /* whole x rows per colour, so the warm start along mu is the same whatever the distribution */
  npoints = nx * nmu;
  for (PetscInt k = 0; k < npoints; k++)
    if ((k / nmu) % nsub == d.color) mine++;
  PetscCall(ErmProgressStart(&progress, 2)); /* a line every 2 s and at the end */
  for (PetscInt k = 0; k < npoints; k++) {
    PetscInt  ix = k / nmu, im = k % nmu;
    PetscReal x = ErmRangeValue(x0, x1, nx, ix, xlog), mu = ErmRangeValue(m0, m1, nmu, im, PETSC_FALSE);
    if (ix % nsub != d.color) continue;
    if (im == 0)
      for (PetscInt p = 0; p < d.nphase; p++) prev[p] = 0;
    for (PetscInt p = 0; p < d.nphase; p++) {
      char           key[128], row[1024], sf[32], sl[32], se[32], ec[16];
      const char    *done;
      ErmDiagramRow  r;
      PetscReal      skip;
      PetscLogDouble ts, te;
      PetscCall(PetscSNPrintf(key, sizeof(key), "%.17g,%.17g,%s,", (double)x, (double)mu, d.phases[p]));
      if ((done = ErmCSVFindRow(keys, nkeys, key))) {
        /* done before: its optimum is the next mu's warm start, as in an uninterrupted run */
        if (!ErmCSVField(done, 7, &prev[p]) || !ErmCSVField(done, 4, &skip)) prev[p] = 0;
        continue;
      }
      PetscCall(PetscTime(&ts));
      PetscCall(ErmDiagramEvaluate(&d, d.phases[p], x, mu, PETSC_TRUE, warm ? prev[p] : 0, &r));
      PetscCall(PetscTime(&te));
      prev[p] = d.protocol == ERM_PROTOCOL_RELAXED && r.f != PETSC_MAX_REAL ? r.lattice : 0;
      if (r.exit_code >= 0) PetscCall(PetscSNPrintf(ec, sizeof(ec), "%" PetscInt_FMT, r.exit_code));
      else ec[0] = 0;
      PetscCall(PetscSNPrintf(row, sizeof(row), "%s%.17g,%s,%d,%s,%s,%s,%s,%" PetscInt_FMT ",%s,%" PetscInt_FMT ",%s,%d,%s,%s,%s,%.3g\n", key, (double)(0.0 - PetscLogReal(x) + 0.0), ErmCSVReal(sf, sizeof(sf), r.f), (int)r.stable, r.lattice_name, ErmCSVReal(sl, sizeof(sl), r.lattice), r.status, renorm, r.negative_modes, ErmCSVReal(se, sizeof(se), r.lowest), r.iterations,
                              ErmDiagramProtocols[d.protocol], (int)r.eligible, r.mesh, r.relax_verdict, ec, te - ts));
      if (crank == 0) PetscCall(ErmCSVAppend(PETSC_COMM_SELF, d.csv, row));
    }
    idone++;
    if (crank == 0) {
      PetscLogDouble t;
      PetscBool      due;
      char           took[64], eta[80];
      PetscCall(ErmProgressDue(&progress, (PetscBool)(idone == mine), &due));
      if (!due) continue;
      PetscCall(PetscTime(&t));
      ErmProgressFormatDuration(t - progress.start, took, sizeof(took));
      ErmProgressFormatETA(ErmProgressLinearETA(t - progress.start, idone, mine), eta, sizeof(eta));
      PetscCall(PetscPrintf(PETSC_COMM_SELF, "ermorph: phase diagram [%" PetscInt_FMT "/%" PetscInt_FMT "]: %" PetscInt_FMT "/%" PetscInt_FMT " points, %s, %s\n", d.color, nsub, idone, mine, took, eta));
    }
  }
  PetscCallMPI(MPI_Barrier(comm));
  PetscCall(PetscPrintf(comm, "ermorph: phase diagram (%s protocol): %" PetscInt_FMT " x %" PetscInt_FMT " points, %" PetscInt_FMT " phases, written to %s\n", ErmDiagramProtocols[d.protocol], nx, nmu, d.nphase, d.csv));
  if (d.line_tol > 0) PetscCall(ErmDiagramLines(&d));
  PetscCall(ErmCSVFreeRows(nkeys, &keys));
  for (PetscInt p = 0; p < d.nphase; p++) PetscCall(PetscFree(d.phases[p]));
  PetscCall(PetscSubcommDestroy(&sub));
  PetscCall(PetscLogStagePop());
  PetscFunctionReturn(PETSC_SUCCESS);
}
