/* ermorph: relax periodic membrane morphologies and certify their stability. */
#define _XOPEN_SOURCE 700 /* nftw */
#define _DEFAULT_SOURCE
#include <ermorph.h>
#include <slepcsys.h>
#include <signal.h>
#include <unistd.h>
#include <dirent.h>
#include <fcntl.h>
#include <ftw.h>
#include <sys/file.h>
#include <sys/stat.h>

static const char help[] = "ermorph: shapes, phases and stability of fluid membranes (ER model).\n"
                           "Example: ermorph -surface sphere -surface_refine 3 -summary s.json -vtu s.vtu\n"
                           "Exit codes: 0 success, 1 user error (bad option, unknown name, bad input file, unwritable\n"
                           "output), 2 internal error, 3 not converged, 4 unbounded below, 5 degenerate mesh or\n"
                           "non-finite energy, 130 interrupted by SIGINT (or SIGUSR1, which mpiexec forwards to every rank),\n"
                           "143 interrupted by SIGTERM.\n"
                           "Give -version for the versions, -debug_errors for PETSc's full trace of an error.\n";

/* Errors: a user's mistake is one line, "ermorph: error: <what>", and an exit code (README, "Exit
   codes"). The handler keeps the message of the error being raised; PETSc's trace is printed only
   for internal failures or with -debug_errors. */
static struct {
  PetscBool      debug, initializing; /* a failing SlepcInitialize: the command line or an options file */
  PetscErrorCode code;
  char           message[4096];
} ErmError;

static PetscErrorCode ErmErrorHandler(MPI_Comm comm, int line, const char *fun, const char *file, PetscErrorCode n, PetscErrorType p, const char *mess, void *ctx)
{
  if (p == PETSC_ERROR_INITIAL) {
    /* the latest error raised is the one reaching main: an earlier one was caught and handled */
    ErmError.code = n;
    const char *text = mess;
    if (!text || !text[0] || !strcmp(text, " ")) (void)PetscErrorMessage(n, &text, NULL);
    (void)PetscStrncpy(ErmError.message, text ? text : "unknown error", sizeof(ErmError.message));
  }
  if (ErmError.debug || !(ErmError.initializing || ErmErrorIsUserError(ErmError.code))) return PetscTraceBackErrorHandler(comm, line, fun, file, n, p, mess, ctx);
  return n;
}

/* Did every rank fail? A collective check fails on all ranks at once; a rank-local failure leaves
   the others waiting in a collective call, so it must abort them rather than wait for ever. */
static PetscBool ErmErrorOnAllRanks(MPI_Comm errcomm)
{
  MPI_Request req;
  int         done = 0;

  if (MPI_Ibarrier(errcomm, &req)) return PETSC_FALSE;
  for (int i = 0; i < 500 && !done; i++) {
    if (MPI_Test(&req, &done, MPI_STATUS_IGNORE)) return PETSC_FALSE;
    if (!done) (void)usleep(10000);
  }
  return done ? PETSC_TRUE : PETSC_FALSE;
}

/* A message of several lines (a file's unsupported constructs, one a line) prints as at most
   three: "ermorph: error: " and its first line, the second indented, and the rest joined by "; "
   into the third, so nothing is lost and the error stays short. */
static void ErmErrorFormat(char *c, size_t len)
{
  char   out[sizeof(ErmError.message)];
  char  *line = c;
  size_t n    = 0;
  int    k    = 0;

  out[0] = 0;
  while (line && *line) {
    char *end = strchr(line, '\n'), *a = line, *b;
    if (end) *end = 0;
    b = a + strlen(a);
    while (*a == ' ') a++;
    while (b > a && b[-1] == ' ') b--;
    if (b > a && n < sizeof(out)) {
      int w = snprintf(out + n, sizeof(out) - n, "%s%.*s", k == 0 ? "" : k < 3 ? "\n  " : "; ", (int)(b - a), a);
      n     = w > 0 ? PetscMin(n + (size_t)w, sizeof(out)) : n;
      k++;
    }
    line = end ? end + 1 : NULL;
  }
  (void)PetscStrncpy(c, out, len);
}

static void ErmErrorPrint(int rank, int size, PetscBool all)
{
  char *c = ErmError.message;
  ErmErrorFormat(c, sizeof(ErmError.message));
  if (size > 1 && !all) fprintf(stderr, "ermorph: error: [rank %d] %s\n", rank, c);
  else if (rank == 0) fprintf(stderr, "ermorph: error: %s\n", c);
  fflush(stderr);
}

/* Print the error once and leave: collectively if every rank failed, else abort the others. */
static ErmExitCode ErmErrorExit(PetscErrorCode ierr, MPI_Comm errcomm)
{
  ErmExitCode code = ErmExitCodeFromError(ierr);
  int         rank = 0, size = 1;
  PetscBool   all;

  (void)MPI_Comm_rank(errcomm, &rank);
  (void)MPI_Comm_size(errcomm, &size);
  if (!ErmError.code) {
    ErmError.code = ierr;
    (void)PetscStrncpy(ErmError.message, "failed", sizeof(ErmError.message));
  }
  all = size == 1 ? PETSC_TRUE : ErmErrorOnAllRanks(errcomm);
  ErmErrorPrint(rank, size, all);
  if (!all) MPI_Abort(MPI_COMM_WORLD, (int)code);
  /* the run failed: no options-left report on top of the error */
  (void)PetscOptionsSetValue(NULL, "-options_left", "no");
  return code;
}

/* Options that PetscFinalize reads, so they are unused until then. */
static PetscBool ErmOptionReadAtFinalize(const char *name)
{
  const char *late[] = {"log_view", "log_view_memory", "log_view_gpu_time", "log_all", "log_summary", "log_exclude", "log_trace", "log_mpe", "malloc_dump", "malloc_view", "malloc_view_threshold", "memory_view", "objects_dump", "options_view", "options_left", "citations"};
  for (size_t i = 0; i < sizeof(late) / sizeof(late[0]); i++)
    if (!strcmp(name, late[i])) return PETSC_TRUE;
  return PETSC_FALSE;
}

/* Warn about every option given and never read (a typo, or an option this scene does not use).
   -options_left no silences it; -options_left gives PETSc's own report instead. */
static PetscErrorCode ErmWarnUnusedOptions(void)
{
  PetscInt  n;
  char    **names, **values;
  PetscBool set, left;

  PetscFunctionBeginUser;
  PetscCall(PetscOptionsGetBool(NULL, NULL, "-options_left", &left, &set));
  if (set) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscOptionsLeftGet(NULL, &n, &names, &values));
  for (PetscInt i = 0; i < n; i++) {
    if (ErmOptionReadAtFinalize(names[i])) continue;
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "ermorph: warning: option -%s%s%s was given but never used (misspelt, or not read by this run; -options_left no silences this)\n", names[i], values[i] ? " " : "", values[i] ? values[i] : ""));
  }
  PetscCall(PetscOptionsLeftRestore(NULL, &n, &names, &values));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmPrintVersion(void)
{
  char v[256];

  PetscFunctionBeginUser;
  PetscCall(ErmGetVersionString(v, sizeof(v)));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s\n", v));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Was a scene named? Without one, -help prints the options and runs nothing. */
static PetscErrorCode ErmSceneGiven(PetscBool *given)
{
  const char *names[] = {"-phase", "-surface", "-mesh_file", "-restart"};
  PetscBool   has;

  PetscFunctionBeginUser;
  *given = PETSC_FALSE;
  for (size_t i = 0; i < sizeof(names) / sizeof(names[0]); i++) {
    PetscCall(PetscOptionsHasName(NULL, NULL, names[i], &has));
    if (has) *given = PETSC_TRUE;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* An input path (-mesh_file, -restart) set in an options file is relative to that file, so an
   options file works from any directory. Each -options_file of the command line is read again on
   its own to find the one that set the path last; a path given on the command line after it is
   the user's, relative to the working directory, and stays as it is. */
static PetscErrorCode ErmResolveOptionsFilePaths(int argc, char **argv)
{
  const char *names[] = {"-mesh_file", "-restart"};

  PetscFunctionBeginUser;
  for (size_t k = 0; k < sizeof(names) / sizeof(names[0]); k++) {
    char      cur[PETSC_MAX_PATH_LEN], val[PETSC_MAX_PATH_LEN] = "", path[PETSC_MAX_PATH_LEN];
    const char *from = NULL;
    PetscBool set;

    PetscCall(PetscOptionsGetString(NULL, NULL, names[k], cur, sizeof(cur), &set));
    if (!set) continue;
    for (int i = 1; i < argc; i++) {
      if (!strcmp(argv[i], names[k])) from = NULL;
      else if (!strcmp(argv[i], "-options_file") && i + 1 < argc) {
        PetscOptions o;
        char         v[PETSC_MAX_PATH_LEN];
        PetscCall(PetscOptionsCreate(&o));
        PetscCall(PetscOptionsInsertFile(PETSC_COMM_WORLD, o, argv[i + 1], PETSC_TRUE));
        PetscCall(PetscOptionsGetString(o, NULL, names[k], v, sizeof(v), &set));
        PetscCall(PetscOptionsDestroy(&o));
        if (set) {
          from = argv[i + 1];
          PetscCall(PetscStrncpy(val, v, sizeof(val)));
        }
      }
    }
    if (!from || val[0] == '/' || strcmp(val, cur)) continue;
    {
      const char *slash = strrchr(from, '/');
      if (!slash) continue; /* the options file is in the working directory */
      PetscCall(PetscSNPrintf(path, sizeof(path), "%.*s/%s", (int)(slash - from), from, val));
      PetscCall(PetscOptionsSetValue(NULL, names[k], path));
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmRun(int argc, char **argv, PetscBool version, ErmExitCode *code)
{
  ErmScene  scene;
  PetscBool diagram = PETSC_FALSE, debug = ErmError.debug, help, given;

  PetscFunctionBeginUser;
  /* PETSc option names are case-insensitive: "-Gamma" would silently set -gamma. */
  for (int i = 1; i < argc; i++)
    PetscCheck(strcmp(argv[i], "-Gamma"), PETSC_COMM_WORLD, PETSC_ERR_ARG_WRONG, "-Gamma cannot be told apart from -gamma (PETSc options ignore case): give the tubule line tension as -tubule_gamma");
  PetscOptionsBegin(PETSC_COMM_WORLD, NULL, "ermorph: what to run", "ermorph");
  PetscCall(PetscOptionsBool("-phase_diagram", "Sweep the phase diagram instead of one scene (-phase_diagram -help lists the -diagram_* options)", "ErmPhaseDiagramRun", diagram, &diagram, NULL));
  PetscCall(PetscOptionsBool("-debug_errors", "On an error, print PETSc's full trace (by default a user's mistake is one line)", "main", debug, &debug, NULL));
  PetscOptionsEnd();
  PetscCall(ErmResolveOptionsFilePaths(argc, argv));
  if (version) {
    PetscCall(ErmPrintVersion());
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(PetscOptionsHasHelp(NULL, &help));
  PetscCall(ErmSceneGiven(&given));
  if (diagram) PetscCall(ErmPhaseDiagramRun(PETSC_COMM_WORLD));
  else {
    PetscCall(ErmSceneCreate(PETSC_COMM_WORLD, &scene));
    PetscCall(ErmSceneSetFromOptions(scene));
    if (!help || given) {
      PetscCall(ErmSceneRun(scene));
      PetscCall(ErmSceneGetExitCode(scene, code));
    }
    PetscCall(ErmSceneDestroy(&scene));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* SIGINT/SIGTERM/SIGUSR1 outside a relaxation (which checkpoints and returns): leave with 128 +
   signal, 130 for SIGUSR1 (the interrupt mpiexec forwards to every rank, README "Exit codes"). */
static void ErmOnSignal(int sig)
{
  static const char msg[] = "ermorph: interrupted\n";
  ssize_t           n     = write(STDERR_FILENO, msg, sizeof(msg) - 1);
  (void)n;
  _exit(sig == SIGUSR1 ? 128 + SIGINT : 128 + sig);
}

/* Take a flag out of argv (so PETSc does not act on it too); true if it was there. */
static PetscBool ErmTakeArgument(int *argc, char **argv, const char *flag)
{
  PetscBool found = PETSC_FALSE;
  int       j     = 1;
  for (int i = 1; i < *argc; i++) {
    if (!strcmp(argv[i], flag)) found = PETSC_TRUE;
    else argv[j++] = argv[i];
  }
  *argc = j;
  argv[j] = NULL;
  return found;
}

/* Started without mpiexec, ermorph is an Open MPI singleton, which forks a supporting daemon and
   probes every transport (UCX, libfabric) in MPI_Init; its only peer is itself, for which ob1 and
   an isolated singleton (no daemon) suffice: 0.5 -> 0.2 s wall (docs/benchmarks-speed.md). Every
   isolated singleton names its session directory jf.0 under the same base, and one finishing
   removed it while another started (orte_init failed: 1 in 240 runs four at a time), so each
   process gets a base of its own, removed at exit. Values in the environment win; a launched
   process (mpiexec, srun) is left alone. */
static char ErmSessionBase[PETSC_MAX_PATH_LEN];

static int ErmRemoveEntry(const char *path, const struct stat *st, int type, struct FTW *ftw)
{
  (void)st, (void)type, (void)ftw;
  return remove(path) ? -1 : 0;
}

static void ErmRemoveSessionBase(void)
{
  if (ErmSessionBase[0]) (void)nftw(ErmSessionBase, ErmRemoveEntry, 16, FTW_DEPTH | FTW_PHYS);
}

/* A process killed by SIGKILL cannot remove its base. Its owner holds an flock on base/lock for its
   lifetime, which the kernel releases at any death, so a lock that can be taken marks a stale base. */
static void ErmSweepSessionBases(const char *tmp)
{
  DIR           *dir = opendir(tmp);
  struct dirent *e;
  char           path[PETSC_MAX_PATH_LEN], lock[PETSC_MAX_PATH_LEN + 8];
  if (!dir) return;
  while ((e = readdir(dir))) {
    struct stat st;
    if (strncmp(e->d_name, "ermorph-", 8) || (size_t)snprintf(path, sizeof(path), "%s/%s", tmp, e->d_name) >= sizeof(path)) continue;
    if (lstat(path, &st) || !S_ISDIR(st.st_mode) || st.st_uid != geteuid()) continue;
    (void)snprintf(lock, sizeof(lock), "%s/lock", path);
    int fd = open(lock, O_RDWR | O_CLOEXEC | O_NOFOLLOW);
    if (fd < 0) continue; /* being created, or not ours */
    if (!flock(fd, LOCK_EX | LOCK_NB)) (void)nftw(path, ErmRemoveEntry, 16, FTW_DEPTH | FTW_PHYS);
    (void)close(fd);
  }
  (void)closedir(dir);
}

static void ErmSingletonDefaults(void)
{
#if defined(OPEN_MPI) && OPEN_MPI
  const char *launched[] = {"OMPI_COMM_WORLD_SIZE", "OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK", "PMI_FD"};
  for (size_t i = 0; i < sizeof(launched) / sizeof(launched[0]); i++)
    if (getenv(launched[i])) return;
  (void)setenv("OMPI_MCA_pml", "ob1", 0);
  if (getenv("OMPI_MCA_ess_singleton_isolated") || getenv("OMPI_MCA_orte_tmpdir_base")) return;
  const char *tmp = getenv("TMPDIR");
  char        lock[PETSC_MAX_PATH_LEN + 8];
  int         n, fd;
  if (!tmp || !tmp[0]) tmp = "/tmp";
  ErmSweepSessionBases(tmp);
  n = snprintf(ErmSessionBase, sizeof(ErmSessionBase), "%s/ermorph-XXXXXX", tmp);
  if (n <= 0 || (size_t)n >= sizeof(ErmSessionBase) || !mkdtemp(ErmSessionBase)) {
    ErmSessionBase[0] = 0; /* the shared daemon then, as without this */
    return;
  }
  (void)atexit(ErmRemoveSessionBase);
  (void)snprintf(lock, sizeof(lock), "%s/lock", ErmSessionBase);
  /* no isolation without the lock, or if a sweep took the base between its creation and the lock */
  struct stat held, named;
  fd = open(lock, O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0 || flock(fd, LOCK_EX) || fstat(fd, &held) || stat(lock, &named) || held.st_ino != named.st_ino) return;
  (void)setenv("OMPI_MCA_orte_tmpdir_base", ErmSessionBase, 1);
  (void)setenv("OMPI_MCA_ess_singleton_isolated", "1", 1);
#endif
}

int main(int argc, char **argv)
{
  ErmExitCode    code = ERM_EXIT_SUCCESS;
  PetscErrorCode ierr;
  PetscBool      version;
  MPI_Comm       errcomm = MPI_COMM_NULL;

  version = ErmTakeArgument(&argc, argv, "-version"); /* PETSc would print its banner and go on */
  for (int i = 1; i < argc; i++)
    if (!strcmp(argv[i], "-debug_errors")) ErmError.debug = PETSC_TRUE;
  ErmSingletonDefaults();
  (void)PetscPushErrorHandler(ErmErrorHandler, NULL);
  ErmError.initializing = PETSC_TRUE;
  ierr                  = SlepcInitialize(&argc, &argv, NULL, help);
  ErmError.initializing = PETSC_FALSE;
  if (ierr) {
    ErmErrorPrint(0, 1, PETSC_TRUE);
    return ierr == PETSC_ERR_MEM ? ERM_EXIT_INTERNAL : ERM_EXIT_USER;
  }
  if (MPI_Comm_dup(PETSC_COMM_WORLD, &errcomm)) return ERM_EXIT_INTERNAL;
  (void)signal(SIGINT, ErmOnSignal);
  (void)signal(SIGTERM, ErmOnSignal);
  (void)signal(SIGUSR1, ErmOnSignal);
  ierr = ErmRun(argc, argv, version, &code);
  if (ierr) code = ErmErrorExit(ierr, errcomm);
  else if (ErmWarnUnusedOptions()) code = ErmErrorExit(ErmError.code, errcomm);
  (void)MPI_Comm_free(&errcomm);
  if (SlepcFinalize()) return ERM_EXIT_INTERNAL;
  return (int)code;
}
