/* "Model only what a scene needs", checked through counters and log events, not by trust:
   a term with a non-zero coefficient but nothing to act on is not built and never evaluated; a
   scene without self-avoidance never builds its spatial search; a bending-only scene makes the
   geometry cache compute nothing. */
#include <ermorph/private/energyimpl.h>
#include <ermorph/private/selfavoidimpl.h>

static int nfail = 0;

#define CHECK(cond, ...) \
  do { \
    if (!(cond)) { \
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "FAIL: " __VA_ARGS__)); \
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "\n")); \
      nfail++; \
    } else { \
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "ok: " __VA_ARGS__)); \
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "\n")); \
    } \
  } while (0)

/* How often the log event of a term ran (0 if the term registered none: it was never built). */
static PetscErrorCode EventCount(const char name[], PetscInt *count)
{
  PetscLogEvent      event;
  PetscEventPerfInfo info;

  PetscFunctionBeginUser;
  *count = 0;
  PetscCall(PetscLogEventGetId(name, &event));
  if (event < 0) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscLogEventGetPerfInfo(0, event, &info)); /* the main stage */
  *count = info.count;
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  ErmMesh          mesh;
  ErmEnergy        energy;
  ErmSurfaceParams sp;
  Vec              X, G;
  PetscReal        E;
  PetscBool        built;
  PetscInt         counts[ERM_GEOM_NQUANTITIES], nbuild, nline, nbend;

  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  PetscCall(PetscLogDefaultBegin());
  PetscCall(ErmInitialize());
  /* a closed sphere: line tension and tubule tension are given but have nothing to act on */
  PetscCall(PetscOptionsSetValue(NULL, "-kappa", "2"));
  PetscCall(PetscOptionsSetValue(NULL, "-kappa_G", "0"));
  PetscCall(PetscOptionsSetValue(NULL, "-gamma", "1"));
  PetscCall(PetscOptionsSetValue(NULL, "-tubule_gamma", "3"));
  PetscCall(ErmSurfaceParamsDefault(&sp));
  sp.refine = 3;
  PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "sphere", &sp, &mesh));
  PetscCall(ErmMeshGetGeometryCounts(mesh, counts));
  PetscCall(ErmEnergyCreate(mesh, &energy));
  PetscCall(ErmEnergySetFromOptions(energy));
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(VecDuplicate(X, &G));
  {
    PetscInt before[ERM_GEOM_NQUANTITIES], changed = 0;
    for (int i = 0; i < ERM_GEOM_NQUANTITIES; i++) before[i] = counts[i];
    for (int r = 0; r < 3; r++) PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &E, G));
    PetscCall(ErmMeshGetGeometryCounts(mesh, counts));
    for (int i = 0; i < ERM_GEOM_NQUANTITIES; i++) changed += counts[i] - before[i];
    CHECK(changed == 0, "a bending-only scene makes the geometry cache compute nothing (%" PetscInt_FMT " quantity computations in 3 evaluations)", changed);
  }
  PetscCall(ErmEnergyGetTermEnergy(energy, "line", &built, &E));
  CHECK(!built && E == 0, "no free edges: the line term is not built although -gamma 1 (energy %g)", (double)E);
  PetscCall(ErmEnergyGetTermEnergy(energy, "tubule", &built, &E));
  CHECK(!built && E == 0, "no tubules: the tubule term is not built although -tubule_gamma 3 (energy %g)", (double)E);
  PetscCall(ErmEnergyGetTermEnergy(energy, "tension", &built, &E));
  CHECK(!built, "-mu 0: the tension term is not built");
  PetscCall(ErmEnergyGetTermEnergy(energy, "bending", &built, &E));
  CHECK(built && E > 0, "the bending term is built and evaluated (energy %g)", (double)E);
  PetscCall(ErmSelfavoidGetBuildCount(&nbuild));
  CHECK(nbuild == 0, "-B 0: the self-avoidance spatial search was built %" PetscInt_FMT " times", nbuild);
  PetscCall(EventCount("ErmE_line", &nline));
  PetscCall(EventCount("ErmE_bending", &nbend));
  CHECK(nline == 0 && nbend == 3, "log events: ErmE_line ran %" PetscInt_FMT " times, ErmE_bending %" PetscInt_FMT " times", nline, nbend);
  PetscCall(VecDestroy(&G));
  PetscCall(ErmEnergyDestroy(&energy));
  PetscCall(ErmMeshDestroy(&mesh));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s: %d failures\n", nfail ? "FAILED" : "PASSED", nfail));
  PetscCall(PetscFinalize());
  return nfail ? 1 : 0;
}
