/* ErmScene: one run of ermorph, from options to outputs. */
#include <time.h>
#include <ermorph/private/sceneimpl.h>
#include <signal.h>

PetscErrorCode ErmSceneCreate(MPI_Comm comm, ErmScene *scene)
{
  ErmScene s;

  PetscFunctionBeginUser;
  PetscCall(ErmInitialize());
  PetscCall(PetscNew(&s));
  s->comm = comm;
  PetscCall(PetscTime(&s->t_start));
  PetscCall(ErmLogStageGet("ErmSetup", &s->stage_setup));
  PetscCall(ErmLogStageGet("ErmEvaluate", &s->stage_eval));
  PetscCall(ErmLogStageGet("ErmOutput", &s->stage_output));
  s->eval_repeat = 1;
  *scene = s;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSceneDestroy(ErmScene *scene)
{
  PetscFunctionBeginUser;
  if (!scene || !*scene) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmStabilityDestroy(&(*scene)->stability));
  PetscCall(ErmRelaxDestroy(&(*scene)->relax));
  PetscCall(ErmEnergyDestroy(&(*scene)->energy));
  PetscCall(ErmMeshDestroy(&(*scene)->mesh));
  PetscCall(PetscFree(*scene));
  PetscFunctionReturn(PETSC_SUCCESS);
}

ERM_DEFINE_GETTER(ErmSceneGetMesh, ErmScene, ErmMesh, mesh)

ERM_DEFINE_GETTER(ErmSceneGetEnergy, ErmScene, ErmEnergy, energy)

ERM_DEFINE_GETTER(ErmSceneGetRelax, ErmScene, ErmRelax, relax)

ERM_DEFINE_GETTER(ErmSceneGetStability, ErmScene, ErmStability, stability)

PetscErrorCode ErmSceneSetMesh(ErmScene s, ErmMesh mesh)
{
  PetscFunctionBeginUser;
  PetscCheck(!s->mesh, s->comm, PETSC_ERR_ARG_WRONGSTATE, "ErmSceneSetMesh: the scene has a mesh already");
  s->mesh = mesh;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSceneSetQuiet(ErmScene s, PetscBool quiet)
{
  PetscFunctionBeginUser;
  s->quiet = quiet;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Insert the parameters stored in a checkpoint, except those given on the command line. */
/* Where the checkpointed run's mesh came from and where its results went: read before the
   checkpoint is, so not taken from it (a restart that wrote into the first run's -vtu_series
   would overwrite its collection). */
static PetscBool ErmSceneIsSourceOrOutput(const char name[])
{
  const char *const skip[] = {"-restart", "-mesh_file", "-surface", "-phase", "-checkpoint", "-summary", "-vtu", "-mesh_out", "-vtu_series"};
  for (size_t i = 0; i < sizeof(skip) / sizeof(skip[0]); i++)
    if (!strcmp(name, skip[i])) return PETSC_TRUE;
  return PETSC_FALSE;
}

static PetscErrorCode ErmSceneInsertCheckpointParameters(const char *params)
{
  char *copy, *line, *save = NULL;

  PetscFunctionBeginUser;
  if (!params) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscStrallocpy(params, &copy));
  for (line = strtok_r(copy, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
    char     *value = strchr(line, ' ');
    if (value) *value++ = 0;
    /* PetscOptionsGetAll ends with a space, which PETSc would take as part of an integer's value */
    for (size_t n = value ? strlen(value) : 0; n > 0 && value[n - 1] == ' '; n--) value[n - 1] = 0;
    /* a replayed option (the generator's -surface_refine, say) is not the user's: never "unused" */
    if (line[0] == '-' && !ErmSceneIsSourceOrOutput(line)) PetscCall(ErmOptionsSetDefault(NULL, line, value));
  }
  PetscCall(PetscFree(copy));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmSceneLoadMesh(ErmScene s)
{
  PetscBool has_file = s->mesh_file[0] != 0, has_restart = s->restart[0] != 0;

  PetscFunctionBeginUser;
  if (s->mesh) PetscFunctionReturn(PETSC_SUCCESS); /* given by ErmSceneSetMesh */
  PetscCheck((has_file ? 1 : 0) + (has_restart ? 1 : 0) + (s->surface[0] ? 1 : 0) + (s->phase[0] ? 1 : 0) <= 1, s->comm, PETSC_ERR_ARG_INCOMP, "Give only one of -mesh_file, -restart, -surface and -phase");
  if (has_restart) {
    char *params = NULL;
    PetscCall(ErmMeshLoadHDF5(s->comm, s->restart, &s->mesh, &params));
    PetscCall(ErmSceneInsertCheckpointParameters(params));
    PetscCall(PetscFree(params));
    PetscCall(ErmMeshLoadHDF5State(s->comm, s->restart, &s->has_resume, &s->resume));
  } else if (has_file) {
    PetscCall(ErmMeshLoad(s->comm, s->mesh_file, &s->mesh));
  } else if (s->phase[0]) {
    PetscCall(ErmPhaseCreateFromOptions(s->comm, &s->mesh));
  } else {
    PetscCall(ErmSurfaceCreateFromOptions(s->comm, &s->mesh));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSceneSetFromOptions(ErmScene s)
{
  PetscFunctionBeginUser;
  PetscCall(PetscLogStagePush(s->stage_setup));
  PetscOptionsBegin(s->comm, NULL, "ermorph: where the mesh comes from and where results go", "ErmScene");
  PetscCall(PetscOptionsString("-mesh_file", "Read the mesh from this file (.fe, .off, .h5)", "ErmMeshLoad", s->mesh_file, s->mesh_file, sizeof(s->mesh_file), NULL));
  PetscCall(PetscOptionsString("-restart", "Restart from this HDF5 checkpoint; options given here override the stored ones", "ErmMeshLoadHDF5", s->restart, s->restart, sizeof(s->restart), NULL));
  PetscCall(PetscOptionsString("-summary", "Write the run summary as JSON to this file", "ErmSceneWriteSummary", s->summary, s->summary, sizeof(s->summary), NULL));
  PetscCall(PetscOptionsString("-vtu", "Write the final mesh with point fields to this VTU file (ParaView)", "ErmMeshSaveVTU", s->vtu, s->vtu, sizeof(s->vtu), NULL));
  PetscCall(PetscOptionsString("-checkpoint", "Write an HDF5 checkpoint to this file", "ErmMeshSaveHDF5", s->checkpoint, s->checkpoint, sizeof(s->checkpoint), NULL));
  PetscCall(PetscOptionsString("-mesh_out", "Write the final mesh in the format its extension names (.fe, .off, .vtu, .h5)", "ErmMeshSave", s->mesh_out, s->mesh_out, sizeof(s->mesh_out), NULL));
  PetscCall(PetscOptionsBool("-eval_only", "Evaluate energy and gradient on the mesh as loaded; no relaxation", "ErmSceneRun", s->eval_only, &s->eval_only, NULL));
  PetscCall(PetscOptionsBool("-eval_hessian", "With -eval_only: assemble the Hessian as well", "ErmSceneRun", s->eval_hessian, &s->eval_hessian, NULL));
  PetscCall(PetscOptionsInt("-eval_repeat", "With -eval_only: repeat the evaluation N times; timings are medians", "ErmSceneRun", s->eval_repeat, &s->eval_repeat, NULL));
  PetscCall(PetscOptionsBool("-eval_new_configuration", "With -eval_only: each repeat is a new configuration (cached geometry and contact search are recomputed, as in a relaxation)", "ErmSceneRun", s->eval_fresh, &s->eval_fresh, NULL));
  PetscCall(PetscOptionsBool("-stability", "After relaxation (or with -eval_only on the mesh as loaded): spectrum, inertia certificate, fluctuation free energy", "ErmStabilitySolve", s->stability_run, &s->stability_run, NULL));
  PetscCall(PetscOptionsBool("-stability_only", "Same as -eval_only -stability", "ErmStabilitySolve", s->stability_only, &s->stability_only, NULL));
  PetscCall(PetscOptionsBool("-hessian_fd", "Assemble the Hessian by colored finite differences of the gradient (MatFDColoring), for checking", "ErmEnergyComputeHessianFD", s->hessian_fd, &s->hessian_fd, NULL));
  {
    const char *const fl[] = {"none", "hessian", "ErmFluctuations", "", NULL};
    PetscEnum         v    = (PetscEnum)s->fluct_hessian;
    PetscCall(PetscOptionsEnum("-fluctuations", "free_energy_density adds the thermal fluctuations: none, or hessian (the harmonic free energy (1/2) ln det of the stability Hessian, with the bare couplings, in place of the renormalisation estimate; implies -stability)", "ErmSceneWriteSummary", fl, v, &v, NULL));
    s->fluct_hessian = v ? PETSC_TRUE : PETSC_FALSE;
  }
  PetscOptionsEnd();
  if (s->stability_only) s->eval_only = s->stability_run = PETSC_TRUE;
  if (s->fluct_hessian) s->stability_run = PETSC_TRUE;
  PetscCheck(s->eval_repeat >= 1, s->comm, PETSC_ERR_ARG_OUTOFRANGE, "-eval_repeat %" PetscInt_FMT " must be >= 1", s->eval_repeat);
  {
    /* -surface is read by the surface registry; note here whether it was given */
    PetscBool set;
    PetscCall(PetscOptionsGetString(NULL, NULL, "-surface", s->surface, sizeof(s->surface), &set));
    if (!set) s->surface[0] = 0;
    /* likewise -phase, read by the phase registry */
    PetscCall(PetscOptionsGetString(NULL, NULL, "-phase", s->phase, sizeof(s->phase), &set));
    if (!set) s->phase[0] = 0;
  }
  PetscCall(ErmSceneLoadMesh(s));
  PetscCall(ErmMeshDistribute(&s->mesh)); /* METIS partition on more than one rank */
  PetscCall(ErmMeshViewFromOptions(s->mesh, "-mesh_view"));
  PetscCall(ErmEnergyCreate(s->mesh, &s->energy));
  PetscCall(ErmEnergySetFromOptions(s->energy));
  PetscCall(ErmEnergyRenormalize(s->energy, &s->renorm));
  PetscCall(ErmEnergySetUp(s->energy));
  if (s->fluct_hessian) {
    PetscCheck(!s->renorm.active, s->comm, PETSC_ERR_ARG_INCOMP, "-fluctuations hessian takes the fluctuations from the Hessian in place of the renormalised couplings: give it without -scale and -cutoff (or with -renormalize none)");
  }
  if (!s->eval_only) {
    PetscCall(ErmRelaxCreate(s->energy, &s->relax));
    PetscCall(ErmRelaxSetModeCheck(s->relax, ErmStabilityModeCheck, NULL)); /* the saddle check (docs/relax.md, "Saddles") */
    PetscCall(ErmRelaxSetFromOptions(s->relax));
    if (s->has_resume) PetscCall(ErmRelaxSetResumeState(s->relax, &s->resume));
  }
  {
    PetscBool help;
    PetscCall(PetscOptionsHasHelp(NULL, &help));
    if (s->stability_run || help) {
      PetscCall(ErmStabilityCreate(s->energy, &s->stability));
      PetscCall(ErmStabilitySetFromOptions(s->stability));
    }
  }
  PetscCall(PetscLogStagePop());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSceneGetParameterString(ErmScene s, char **params)
{
  const char *all;
  char       *out, *p;
  size_t      len;

  PetscFunctionBeginUser;
  (void)s;
  PetscCall(PetscOptionsGetAll(NULL, (char **)&all));
  PetscCall(PetscStrlen(all, &len));
  PetscCall(PetscMalloc1(len + 2, &out));
  /* "-a 1 -b -c x" -> "-a 1\n-b\n-c x\n": split before each token starting with '-' that is not a number */
  p = out;
  for (size_t i = 0; i < len; i++) {
    int starts = all[i] == '-' && (i == 0 || all[i - 1] == ' ') && !(all[i + 1] >= '0' && all[i + 1] <= '9') && all[i + 1] != '.';
    if (starts && p != out) p[-1] = '\n';
    *p++ = all[i];
  }
  while (p > out && p[-1] == ' ') p--;
  *p++ = '\n';
  *p   = 0;
  PetscCall(PetscFree(all));
  *params = out;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* SIGINT/SIGTERM/SIGUSR1 are only noted while outputs are written, so a second Ctrl-C never cuts a
   checkpoint short; released, a noted signal acts (ermorph.c exits with 128 + signal). Not
   sigprocmask: it holds only this thread, and MPI's threads would take the signal. */
typedef struct {
  void (*sigint)(int), (*sigterm)(int), (*sigusr1)(int);
} ErmHeldSignals;
static volatile sig_atomic_t ErmSceneSignal = 0;
static void                  ErmSceneNoteSignal(int sig) { ErmSceneSignal = sig; }
/* during the stability analysis after a relaxation: the first signal is noted (the relaxed mesh
   goes to a checkpoint after the analysis), a second one stops at once */
static void ErmSceneNoteFirstSignal(int sig)
{
  if (ErmSceneSignal) {
    (void)signal(sig, SIG_DFL);
    (void)raise(sig);
  }
  ErmSceneSignal = sig;
}

static void ErmSceneHoldSignals(ErmHeldSignals *held)
{
  held->sigint  = signal(SIGINT, ErmSceneNoteSignal);
  held->sigterm = signal(SIGTERM, ErmSceneNoteSignal);
  held->sigusr1 = signal(SIGUSR1, ErmSceneNoteSignal);
}

static void ErmSceneReleaseSignals(const ErmHeldSignals *held)
{
  (void)signal(SIGINT, held->sigint);
  (void)signal(SIGTERM, held->sigterm);
  (void)signal(SIGUSR1, held->sigusr1);
  if (ErmSceneSignal) (void)raise(ErmSceneSignal);
}

static PetscErrorCode ErmSceneWriteOutputs(ErmScene s)
{
  PetscMPIInt    rank;
  ErmHeldSignals held;

  PetscFunctionBeginUser;
  ErmSceneHoldSignals(&held);
  PetscCallMPI(MPI_Comm_rank(s->comm, &rank));
  PetscCall(PetscLogStagePush(s->stage_output));
  if (s->vtu[0]) PetscCall(ErmMeshSaveVTU(s->mesh, s->vtu, 0, NULL));
  if (s->mesh_out[0]) PetscCall(ErmMeshSave(s->mesh, s->mesh_out));
  if (s->checkpoint[0]) {
    char *params;
    PetscCall(ErmSceneGetParameterString(s, &params));
    if (s->relax) {
      ErmRelaxState state;
      PetscCall(ErmRelaxGetState(s->relax, &state));
      PetscCall(ErmMeshSaveHDF5WithState(s->mesh, s->checkpoint, params, &state));
    } else PetscCall(ErmMeshSaveHDF5(s->mesh, s->checkpoint, params));
    PetscCall(PetscFree(params));
  }
  if (s->summary[0]) PetscCall(ErmSceneWriteSummary(s, s->summary));
  ErmSceneReleaseSignals(&held);
  PetscCall(PetscLogStagePop());
  if (s->quiet) PetscFunctionReturn(PETSC_SUCCESS);
  if (s->vtu[0]) PetscCall(PetscPrintf(s->comm, "ermorph: wrote %s (open it in ParaView)\n", s->vtu));
  if (s->mesh_out[0]) PetscCall(PetscPrintf(s->comm, "ermorph: wrote %s\n", s->mesh_out));
  if (s->checkpoint[0]) PetscCall(PetscPrintf(s->comm, "ermorph: wrote %s\n", s->checkpoint));
  if (s->summary[0]) PetscCall(PetscPrintf(s->comm, "ermorph: wrote %s\n", s->summary));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static int ErmCompareReal(const void *a, const void *b)
{
  PetscReal x = *(const PetscReal *)a, y = *(const PetscReal *)b;
  return (x > y) - (x < y);
}

/* A non-finite energy or gradient is never a result: on a valid mesh it means couplings whose
   products overflow (e.g. -mu 1e308 times the area). Name the terms that are not finite. */
static PetscErrorCode ErmSceneCheckFinite(ErmScene s, PetscReal E, PetscReal gnorm)
{
  PetscInt           n;
  const char *const *names;
  char               terms[256] = "";

  PetscFunctionBeginUser;
  if (!PetscIsInfOrNanReal(E) && !PetscIsInfOrNanReal(gnorm)) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmEnergyGetTermNames(s->energy, &n, &names));
  for (PetscInt i = 0; i < n; i++) {
    PetscReal Ei;
    size_t    len;
    PetscCall(ErmEnergyGetTermEnergy(s->energy, names[i], NULL, &Ei));
    if (!PetscIsInfOrNanReal(Ei)) continue;
    PetscCall(PetscStrlen(terms, &len));
    (void)snprintf(terms + len, sizeof(terms) - len, "%s%s %g", len ? ", " : "", names[i], (double)Ei); /* C's "inf", not PETSc's "inf." */
  }
  SETERRQ(s->comm, PETSC_ERR_FP, "the energy is not finite on this mesh (%s): a coupling is too large for it (its product with the area, curvature or volume overflows); give a smaller value", terms[0] ? terms : (PetscIsInfOrNanReal(E) ? "total" : "gradient"));
}

/* Energy and gradient at the start of a relaxation: finite, or refused before TAO sees it. */
static PetscErrorCode ErmSceneCheckInitialEnergy(ErmScene s)
{
  Vec       X, G;
  PetscReal E, gnorm;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetCoordinates(s->mesh, &X));
  PetscCall(VecDuplicate(X, &G));
  PetscCall(ErmEnergyComputeObjectiveGradient(s->energy, X, &E, G));
  PetscCall(VecNorm(G, NORM_2, &gnorm));
  PetscCall(VecDestroy(&G));
  PetscCall(ErmSceneCheckFinite(s, E, gnorm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* CPU seconds of the process (PetscGetCPUTime counts in clock ticks, too coarse for one call). */
static PetscLogDouble ErmProcessCPUTime(void)
{
  struct timespec ts;
  if (clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts)) return 0;
  return (PetscLogDouble)ts.tv_sec + 1e-9 * (PetscLogDouble)ts.tv_nsec;
}

/* Energy, gradient (and Hessian) on the current mesh, timed: medians over -eval_repeat runs. */
static PetscErrorCode ErmSceneEvaluate(ErmScene s)
{
  Vec        X, G;
  Mat        H = NULL;
  PetscReal  E, *teg, *th, *ceg, *ch;
  char       bad[256];

  PetscFunctionBeginUser;
  PetscCall(PetscLogStagePush(s->stage_eval));
  PetscCall(ErmMeshGetCoordinates(s->mesh, &X));
  PetscCall(VecDuplicate(X, &G));
  PetscCall(PetscMalloc4(s->eval_repeat, &teg, s->eval_repeat, &th, s->eval_repeat, &ceg, s->eval_repeat, &ch));
  if (s->eval_hessian) PetscCall(ErmEnergyCreateHessianMatrix(s->energy, &H));
  for (PetscInt r = 0; r < s->eval_repeat; r++) {
    PetscLogDouble t0, t1, t2, c0, c1, c2;
    if (s->eval_fresh) PetscCall(PetscObjectStateIncrease((PetscObject)X));
    c0 = ErmProcessCPUTime();
    PetscCall(PetscTime(&t0));
    PetscCall(ErmEnergyComputeObjectiveGradient(s->energy, X, &E, G));
    PetscCall(PetscTime(&t1));
    c1 = ErmProcessCPUTime();
    if (H) {
      if (s->hessian_fd) PetscCall(ErmEnergyComputeHessianFD(s->energy, X, H));
      else PetscCall(ErmEnergyComputeHessian(s->energy, X, H));
    }
    PetscCall(PetscTime(&t2));
    c2 = ErmProcessCPUTime();
    teg[r] = t1 - t0;
    th[r]  = t2 - t1;
    ceg[r] = c1 - c0;
    ch[r]  = c2 - c1;
  }
  PetscCall(ErmEnergyGetBadGeometry(s->energy, bad, sizeof(bad)));
  PetscCheck(!bad[0], s->comm, PETSC_ERR_FP, "The energy is not finite on this mesh: %s", bad);
  PetscCall(VecNorm(G, NORM_2, &s->gnorm));
  PetscCall(ErmSceneCheckFinite(s, E, s->gnorm));
  qsort(teg, s->eval_repeat, sizeof(PetscReal), ErmCompareReal);
  qsort(th, s->eval_repeat, sizeof(PetscReal), ErmCompareReal);
  s->t_energy_gradient = teg[s->eval_repeat / 2];
  s->t_hessian         = H ? th[s->eval_repeat / 2] : 0;
  qsort(ceg, s->eval_repeat, sizeof(PetscReal), ErmCompareReal);
  qsort(ch, s->eval_repeat, sizeof(PetscReal), ErmCompareReal);
  s->c_energy_gradient = ceg[s->eval_repeat / 2];
  s->c_hessian         = H ? ch[s->eval_repeat / 2] : 0;
  if (!s->quiet) PetscCall(PetscPrintf(s->comm, "ermorph: energy %.12g, |gradient| %.6g; energy+gradient %.3g s%s", (double)E, (double)s->gnorm, (double)s->t_energy_gradient, H ? ", Hessian " : "\n"));
  if (H && !s->quiet) PetscCall(PetscPrintf(s->comm, "%.3g s (median of %" PetscInt_FMT ")\n", (double)s->t_hessian, s->eval_repeat));
  if (H) PetscCall(MatViewFromOptions(H, NULL, "-view")); /* the matrix's prefix makes it -hessian_view */
  PetscCall(PetscFree4(teg, th, ceg, ch));
  PetscCall(MatDestroy(&H));
  PetscCall(VecDestroy(&G));
  PetscCall(PetscLogStagePop());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSceneRun(ErmScene s)
{
  ErmHeldSignals after_relax;
  PetscBool      guarded = PETSC_FALSE; /* after_relax holds the handlers to restore */

  PetscFunctionBeginUser;
  PetscCheck(s->mesh, s->comm, PETSC_ERR_ARG_WRONGSTATE, "Call ErmSceneSetFromOptions first");
  if (s->relax) {
    PetscBool interrupted;
    ErmMesh relaxed;
    PetscCall(ErmSceneCheckInitialEnergy(s));
    PetscCall(ErmRelaxSolve(s->relax));
    PetscCall(ErmRelaxGetMesh(s->relax, &relaxed));
    PetscCall(PetscObjectReference((PetscObject)relaxed));
    PetscCall(ErmMeshDestroy(&s->mesh));
    s->mesh = relaxed;
    PetscCall(ErmRelaxWasInterrupted(s->relax, &interrupted));
    if (interrupted) {
      ErmHeldSignals held;
      /* a second signal must not cut the checkpoint short: noted only, until exit (code 130/143) */
      ErmSceneHoldSignals(&held);
      /* never lose the run: write a checkpoint even if none was asked for */
      if (!s->checkpoint[0]) PetscCall(PetscStrncpy(s->checkpoint, "ermorph-interrupted.h5", sizeof(s->checkpoint)));
      PetscCall(PetscPrintf(s->comm, "ermorph: interrupted; writing %s (continue with -restart %s)\n", s->checkpoint, s->checkpoint));
    } else {
      /* the evaluation and -stability must not lose the relaxed mesh to a Ctrl-C */
      after_relax.sigint  = signal(SIGINT, ErmSceneNoteFirstSignal);
      after_relax.sigterm = signal(SIGTERM, ErmSceneNoteFirstSignal);
      after_relax.sigusr1 = signal(SIGUSR1, ErmSceneNoteFirstSignal);
      guarded             = PETSC_TRUE;
    }
  }
  {
    /* a relaxation that ended on a degenerate mesh (layers in contact, a collapsed face) has said
       so with its verdict: no evaluation of that mesh (it would be an error, and no summary) */
    ErmRelaxVerdict v = ERM_RELAX_NOT_RUN;
    if (s->relax) PetscCall(ErmRelaxGetVerdict(s->relax, &v, NULL));
    if (v != ERM_RELAX_DEGENERATE_MESH) PetscCall(ErmSceneEvaluate(s));
  }
  if (s->stability_run && s->relax) {
    ErmRelaxVerdict verdict;
    const char     *detail;
    /* a runaway, collapsed or interrupted shape has no spectrum worth the factorisations */
    PetscCall(ErmRelaxGetVerdict(s->relax, &verdict, &detail));
    if (verdict == ERM_RELAX_UNBOUNDED_BELOW || verdict == ERM_RELAX_DEGENERATE_MESH || verdict == ERM_RELAX_INTERRUPTED) {
      PetscCall(PetscPrintf(s->comm, "stability: not run: the relaxation ended %s\n", ErmRelaxVerdicts[verdict]));
      PetscCall(ErmStabilityDestroy(&s->stability));
      s->stability_run = PETSC_FALSE;
    }
  }
  if (s->stability_run) {
    /* on the relaxed mesh (the energy is the scene's, now on that mesh) */
    PetscCall(ErmStabilityDestroy(&s->stability));
    PetscCall(ErmStabilityCreate(s->energy, &s->stability));
    PetscCall(ErmStabilitySetFromOptions(s->stability));
    if (s->relax) {
      PetscBool held;
      /* the relaxation held the volume: the spectrum lives on its tangent space */
      PetscCall(ErmRelaxGetVolumeConstraint(s->relax, &held, NULL));
      if (held) PetscCall(ErmStabilitySetConstraint(s->stability, NULL));
    }
    PetscCall(ErmStabilitySolve(s->stability));
  }
  if (guarded) {
    (void)signal(SIGINT, after_relax.sigint);
    (void)signal(SIGTERM, after_relax.sigterm);
    (void)signal(SIGUSR1, after_relax.sigusr1);
    s->late_signal = (int)ErmSceneSignal;
    if (s->late_signal) {
      /* the outputs hold the noted signal and raise it when written: exit 130/143 */
      if (!s->checkpoint[0]) PetscCall(PetscStrncpy(s->checkpoint, "ermorph-interrupted.h5", sizeof(s->checkpoint)));
      PetscCall(PetscPrintf(s->comm, "ermorph: interrupted after the relaxation; writing the relaxed mesh to %s (continue with -restart %s)\n", s->checkpoint, s->checkpoint));
    }
  }
  PetscCall(ErmSceneWriteOutputs(s));
  PetscFunctionReturn(PETSC_SUCCESS);
}

