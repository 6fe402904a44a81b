/* "Model only what a scene needs", checked through counters and log events, not by trust:
   a term with a non-zero coefficient but nothing to act on is not built and never evaluated; a
   scene without self-avoidance never builds its spatial search; a bending-only scene makes the
   geometry cache compute nothing. */
#include <ermorph/private/energyimpl.h>
#include <ermorph/private/selfavoidimpl.h>


#include "test_check.h"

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
    /* the cache computes a quantity once per configuration, and only what a consumer requires:
       face areas required here (as a term would), whatever the terms require on top */
    const ErmGeometry *g;
    PetscInt           before[ERM_GEOM_NQUANTITIES], most = 0;
    PetscCall(ErmMeshRequireGeometry(mesh, ERM_GEOM_FACE_AREAS));
    PetscCall(ErmMeshGetGeometryCounts(mesh, before));
    for (int r = 0; r < 3; r++) {
      PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &E, G));
      PetscCall(ErmMeshGetGeometry(mesh, &g));
    }
    PetscCall(ErmMeshGetGeometryCounts(mesh, counts));
    for (int i = 0; i < ERM_GEOM_NQUANTITIES; i++) most = PetscMax(most, counts[i] - before[i]);
    CHECK(counts[0] - before[0] == 1, "the required face areas are computed once in 3 evaluations at one configuration (%" PetscInt_FMT " times)", counts[0] - before[0]);
    CHECK(most <= 1, "no quantity is computed more than once at one configuration (most: %" PetscInt_FMT " times)", most);
    CHECK(counts[8] == before[8], "segment lengths, which nothing requires on a sphere, are not computed (%" PetscInt_FMT " times)", counts[8] - before[8]);
    PetscCall(VecScale(X, 1.01)); /* a new configuration */
    PetscCall(ErmMeshGetGeometry(mesh, &g));
    PetscCall(ErmMeshGetGeometryCounts(mesh, before));
    CHECK(before[0] == counts[0] + 1, "moving the vertices makes the face areas computed again (%" PetscInt_FMT " times)", before[0] - counts[0]);
    PetscCall(VecScale(X, 1 / 1.01));
    PetscCall(ErmMeshReleaseGeometry(mesh, ERM_GEOM_FACE_AREAS));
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
  ERM_TEST_END("test_only_needed");
  PetscCall(PetscFinalize());
  return nfail ? 1 : 0;
}
