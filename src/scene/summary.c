/* The run summary: one JSON file that tests, benchmarks and users read (DESIGN.md, "Outputs").
   Every key is always present; terms and stages that did not run report 0. */
#include <ermorph/private/sceneimpl.h>
#include <cjson/cJSON.h>
#include <ermorph/private/modelimpl.h>
#include <math.h>

#include <slepcsys.h>

#ifndef ERM_VERSION
  #define ERM_VERSION "unknown"
#endif
/* docs/summary.md: raised when a key is renamed or removed, or changes type or meaning */
#define ERM_SUMMARY_SCHEMA_VERSION 1

/* JSON has no NaN/Inf, and a non-finite result must never be printed as a number: write null. */
/* PETSC_INFINITY (4.5e307) is how a term says "bad geometry": not a number to report */
static cJSON *ErmJSONNumber(double v) { return isfinite(v) && PetscAbsReal(v) < PETSC_INFINITY ? cJSON_CreateNumber(v) : cJSON_CreateNull(); }

static PetscErrorCode ErmSummaryAddOptions(cJSON *root)
{
  char  *all, *save = NULL, *tok, *name = NULL;
  cJSON *opts = cJSON_AddObjectToObject(root, "options");

  PetscFunctionBeginUser;
  PetscCall(PetscOptionsGetAll(NULL, &all));
  for (tok = strtok_r(all, " ", &save); tok; tok = strtok_r(NULL, " ", &save)) {
    PetscBool is_name = tok[0] == '-' && !(tok[1] >= '0' && tok[1] <= '9') && tok[1] != '.';
    if (is_name) {
      if (name) cJSON_AddStringToObject(opts, name + 1, "");
      name = tok;
    } else if (name) {
      cJSON_AddStringToObject(opts, name + 1, tok);
      name = NULL;
    }
  }
  if (name) cJSON_AddStringToObject(opts, name + 1, "");
  PetscCall(PetscFree(all));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSceneWriteSummary(ErmScene s, const char path[])
{
  ErmMesh        m = s->mesh;
  cJSON         *root, *cell, *energy, *relax, *stab, *timing;
  PetscInt       nv, nf, nbe, ns, chi;
  PetscReal      area, volume, L[3];
  PetscLogDouble t;
  PetscMPIInt    rank;
  char          *text = NULL, tmp[PETSC_MAX_PATH_LEN + 32];
  FILE          *fp;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(s->comm, &rank));
  PetscCall(ErmMeshGetSizes(m, &nv, &nf, &nbe, &ns));
  PetscCall(ErmMeshGetEulerCharacteristic(m, &chi));
  PetscCall(ErmMeshGetArea(m, &area));
  PetscCall(ErmMeshGetVolume(m, &volume));
  PetscCall(ErmMeshGetCell(m, L, NULL));
  PetscCall(PetscTime(&t));

  root = cJSON_CreateObject();
  cJSON_AddNumberToObject(root, "schema_version", ERM_SUMMARY_SCHEMA_VERSION);
  cJSON_AddStringToObject(root, "version", ERM_VERSION);
  {
    PetscInt v[4];
    char     buf[32];
    PetscCall(PetscGetVersionNumber(&v[0], &v[1], &v[2], &v[3]));
    PetscCall(PetscSNPrintf(buf, sizeof(buf), "%d.%d.%d", (int)v[0], (int)v[1], (int)v[2]));
    cJSON_AddStringToObject(root, "petsc_version", buf);
    PetscCall(SlepcGetVersionNumber(&v[0], &v[1], &v[2], &v[3]));
    PetscCall(PetscSNPrintf(buf, sizeof(buf), "%d.%d.%d", (int)v[0], (int)v[1], (int)v[2]));
    cJSON_AddStringToObject(root, "slepc_version", buf);
  }
  {
    ErmExitCode code; /* what the program exits with (README, "Exit codes") */
    PetscCall(ErmSceneGetExitCode(s, &code));
    cJSON_AddNumberToObject(root, "exit_code", code);
  }
  cJSON_AddStringToObject(root, "phase", s->phase[0] ? s->phase : "none");
  PetscCall(ErmSummaryAddOptions(root));
  cell = cJSON_AddArrayToObject(root, "cell");
  for (int d = 0; d < 3; d++) cJSON_AddItemToArray(cell, ErmJSONNumber(L[d]));
  cJSON_AddNumberToObject(root, "vertices", nv);
  cJSON_AddNumberToObject(root, "faces", nf);
  cJSON_AddNumberToObject(root, "edges_boundary", nbe);
  cJSON_AddNumberToObject(root, "tubule_segments", ns);
  cJSON_AddNumberToObject(root, "euler_characteristic", chi);
  {
    ErmPhaseTopology top; /* remeshing changes the counts above, never these */
    PetscCall(ErmPhaseGetTopology(m, &top));
    cJSON_AddNumberToObject(root, "boundary_loops", top.loops);
    cJSON_AddNumberToObject(root, "junctions", top.junctions);
  }
  cJSON_AddItemToObject(root, "area", ErmJSONNumber(area));
  cJSON_AddItemToObject(root, "volume", ErmJSONNumber(volume));
  energy = cJSON_AddObjectToObject(root, "energy");
  if (s->energy) { /* "total", then every registered term in registration order */
    PetscInt           n;
    const char *const *names;
    PetscReal          E;
    PetscCall(ErmEnergyGetTermNames(s->energy, &n, &names));
    PetscCall(ErmEnergyGetTermEnergy(s->energy, "total", NULL, &E));
    cJSON_AddItemToObject(energy, "total", ErmJSONNumber(E));
    for (PetscInt i = 0; i < n; i++) {
      PetscCall(ErmEnergyGetTermEnergy(s->energy, names[i], NULL, &E));
      cJSON_AddItemToObject(energy, names[i], ErmJSONNumber(E));
    }
  }
  {
    /* per cell volume (0 when the cell has no volume, a free vesicle): the energy with the couplings
       in use (bare or renormalised), plus with -fluctuations hessian the harmonic free energy of
       the stability Hessian (defined only for a stable shape: null otherwise) */
    PetscReal   E = 0, V = L[0] * L[1] * L[2], Ff = 0;
    cJSON      *parts;
    const char *how = "none";
    if (s->energy) PetscCall(ErmEnergyGetTermEnergy(s->energy, "total", NULL, &E));
    if (s->energy && s->renorm.active) how = "renormalized couplings";
    if (s->fluct_hessian) {
      ErmStabilityInfo info;
      how = "hessian";
      Ff  = (PetscReal)NAN;
      if (s->stability) {
        PetscCall(ErmStabilityGetInfo(s->stability, &info));
        Ff = info.fluctuation_free_energy;
      }
    }
    cJSON_AddItemToObject(root, "free_energy_density", ErmJSONNumber(V > 0 ? (E + Ff) / V : 0.0));
    parts = cJSON_AddObjectToObject(root, "free_energy_parts");
    cJSON_AddStringToObject(parts, "fluctuations", how);
    cJSON_AddItemToObject(parts, "energy_density", ErmJSONNumber(V > 0 ? E / V : 0.0));
    cJSON_AddItemToObject(parts, "fluctuation_density", ErmJSONNumber(V > 0 ? Ff / V : 0.0));
  }
  PetscCall(ErmPhysicsSummaryAdd(s->comm, s->energy ? &s->renorm : NULL, root)); /* "renormalization" (bare, renormalised couplings) */
  relax = cJSON_AddObjectToObject(root, "relax");
  {
    ErmRelaxInfo info;
    PetscCall(PetscMemzero(&info, sizeof(info)));
    PetscCall(PetscStrncpy(info.tao_type, "none", sizeof(info.tao_type)));
    PetscCall(PetscStrncpy(info.reason, "not run", sizeof(info.reason)));
    if (s->relax) PetscCall(ErmRelaxGetInfo(s->relax, &info));
    cJSON_AddStringToObject(relax, "tao_type", info.tao_type);
    cJSON_AddNumberToObject(relax, "cycles", info.cycles);
    cJSON_AddNumberToObject(relax, "refine_level", info.level);
    cJSON_AddNumberToObject(relax, "stalled_levels", info.stalled);
    cJSON_AddItemToObject(relax, "pressure", ErmJSONNumber(info.pressure));
    cJSON_AddNumberToObject(relax, "iterations", info.iterations);
    cJSON_AddStringToObject(relax, "reason", info.reason);
    cJSON_AddItemToObject(relax, "gnorm", ErmJSONNumber(info.gnorm));
    cJSON_AddItemToObject(relax, "displacement", ErmJSONNumber(info.displacement));
    cJSON_AddNumberToObject(relax, "function_evaluations", info.nfunc);
    cJSON_AddNumberToObject(relax, "gradient_evaluations", info.ngrad);
    cJSON_AddNumberToObject(relax, "hessian_linear_iterations", info.nhess);
    cJSON_AddItemToObject(relax, "seconds", ErmJSONNumber(info.seconds));
    if (s->relax) {
      const char *cause;
      PetscCall(ErmRelaxGetUnboundedCause(s->relax, &cause));
      if (cause[0]) cJSON_AddStringToObject(relax, "unbounded_cause", cause);
    }
    {
      ErmRelaxVerdict verdict = ERM_RELAX_NOT_RUN;
      const char     *detail  = "";
      if (s->relax) PetscCall(ErmRelaxGetVerdict(s->relax, &verdict, &detail));
      cJSON_AddStringToObject(relax, "verdict", ErmRelaxVerdicts[verdict]);
      cJSON_AddStringToObject(relax, "verdict_detail", detail);
    }
    {
      /* one object per cycle, as it ended: what a time series (-vtu_series) shows at each step */
      PetscInt                   n = 0;
      const ErmRelaxCycleRecord *h = NULL;
      cJSON                     *hist = cJSON_AddArrayToObject(relax, "history");
      if (s->relax) PetscCall(ErmRelaxGetHistory(s->relax, &n, &h));
      for (PetscInt i = 0; i < n; i++) {
        cJSON *c = cJSON_CreateObject();
        cJSON_AddNumberToObject(c, "cycle", h[i].cycle);
        cJSON_AddNumberToObject(c, "level", h[i].level);
        cJSON_AddNumberToObject(c, "vertices", h[i].vertices);
        cJSON_AddNumberToObject(c, "faces", h[i].faces);
        cJSON_AddNumberToObject(c, "iterations", h[i].iterations);
        cJSON_AddItemToObject(c, "energy", ErmJSONNumber(h[i].energy));
        cJSON_AddItemToObject(c, "gnorm", ErmJSONNumber(h[i].gnorm));
        cJSON_AddItemToObject(c, "gnorm_goal", ErmJSONNumber(h[i].goal));
        cJSON_AddItemToObject(c, "displacement", ErmJSONNumber(h[i].displacement));
        cJSON_AddItemToObject(c, "seconds", ErmJSONNumber(h[i].seconds));
        cJSON_AddItemToArray(hist, c);
      }
    }
  }
  stab = cJSON_AddObjectToObject(root, "stability");
  {
    /* zeros (and "not run") when -stability was not given; null where a value does not exist */
    ErmStabilityInfo info;
    PetscInt         n = 0;
    const PetscReal *lam = NULL, *res = NULL;
    cJSON           *ev, *rv;
    PetscBool        ran = s->stability && s->stability_run ? PETSC_TRUE : PETSC_FALSE;
    PetscCall(PetscMemzero(&info, sizeof(info)));
    PetscCall(PetscStrncpy(info.verdict, "not run", sizeof(info.verdict)));
    PetscCall(PetscStrncpy(info.eps_type, "none", sizeof(info.eps_type)));
    if (ran) {
      PetscCall(ErmStabilityGetInfo(s->stability, &info));
      PetscCall(ErmStabilityGetEigenvalues(s->stability, &n, &lam, &res));
    }
    cJSON_AddNumberToObject(stab, "nev", info.nev);
    cJSON_AddNumberToObject(stab, "nconv", info.nconv);
    ev = cJSON_AddArrayToObject(stab, "eigenvalues");
    rv = cJSON_AddArrayToObject(stab, "residuals");
    for (PetscInt i = 0; i < n; i++) {
      cJSON_AddItemToArray(ev, ErmJSONNumber(lam[i]));
      cJSON_AddItemToArray(rv, ErmJSONNumber(res[i]));
    }
    cJSON_AddNumberToObject(stab, "negative_modes", info.negative_modes);
    cJSON_AddNumberToObject(stab, "marginal_modes", info.marginal_modes);
    cJSON_AddNumberToObject(stab, "deflated_modes", info.deflated_modes);
    cJSON_AddNumberToObject(stab, "deflated_rotations", info.deflated_rotations);
    cJSON_AddNumberToObject(stab, "deflated_conformal", info.deflated_conformal);
    cJSON_AddNumberToObject(stab, "constraints", info.constraints);
    cJSON_AddNumberToObject(stab, "dof", info.dof);
    cJSON_AddBoolToObject(stab, "stable", info.stable);
    cJSON_AddBoolToObject(stab, "certified", info.certified);
    cJSON_AddStringToObject(stab, "verdict", info.verdict);
    cJSON_AddStringToObject(stab, "eps_type", info.eps_type);
    cJSON_AddItemToObject(stab, "tolerance", ErmJSONNumber(info.tolerance));
    cJSON_AddItemToObject(stab, "sigma", ErmJSONNumber(info.sigma));
    cJSON_AddItemToObject(stab, "log_det", ran ? ErmJSONNumber(info.log_det) : cJSON_CreateNumber(0));
    cJSON_AddItemToObject(stab, "fluctuation_free_energy", ran ? ErmJSONNumber(info.fluctuation_free_energy) : cJSON_CreateNumber(0));
    cJSON_AddItemToObject(stab, "fluctuation_free_energy_density", ran ? ErmJSONNumber(info.fluctuation_free_energy_density) : cJSON_CreateNumber(0));
    cJSON_AddItemToObject(stab, "seconds", ErmJSONNumber(info.seconds));
  }
  timing = cJSON_AddObjectToObject(root, "timing");
  cJSON_AddNumberToObject(timing, "energy_gradient_s", s->t_energy_gradient);
  cJSON_AddNumberToObject(timing, "hessian_s", s->t_hessian);
  cJSON_AddNumberToObject(timing, "energy_gradient_cpu_s", s->c_energy_gradient);
  cJSON_AddNumberToObject(timing, "hessian_cpu_s", s->c_hessian);
  cJSON_AddItemToObject(root, "gradient_norm", ErmJSONNumber(s->gnorm));
  cJSON_AddNumberToObject(root, "seconds", t - s->t_start);

  if (rank == 0) text = cJSON_Print(root);
  cJSON_Delete(root);
  PetscCall(ErmAtomicFileOpen(s->comm, path, &fp, tmp, sizeof(tmp)));
  if (rank == 0) {
    fputs(text, fp);
    fputc('\n', fp);
    cJSON_free(text);
  }
  PetscCall(ErmAtomicFileCommit(s->comm, fp, tmp, path));
  PetscFunctionReturn(PETSC_SUCCESS);
}
