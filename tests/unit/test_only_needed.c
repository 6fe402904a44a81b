/* "Model only what a scene needs", checked through counters and log events, not by trust:
   a term with a non-zero coefficient but nothing to act on is not built and never evaluated; a
   scene without self-avoidance never builds its spatial search; the geometry cache computes what
   the built terms require, once per configuration however many terms read it, and nothing else. */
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

#define ERM_GEOM_BENDING (ERM_GEOM_FACE_AREAS | ERM_GEOM_VERTEX_DUAL_AREAS | ERM_GEOM_VERTEX_INTEGRATED_MEAN_CURVATURE_NORMALS)
#define ERM_GEOM_OTHER   (~ERM_GEOM_BENDING & ((1 << ERM_GEOM_NQUANTITIES) - 1))

/* Every quantity in q was computed exactly n times between the two counts. */
static PetscBool CountsOf(const PetscInt after[], const PetscInt before[], PetscInt q, PetscInt n)
{
  for (int i = 0; i < ERM_GEOM_NQUANTITIES; i++)
    if (((1 << i) & q) && after[i] - before[i] != n) return PETSC_FALSE;
  return PETSC_TRUE;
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
    PetscInt before[ERM_GEOM_NQUANTITIES], other = 0;
    for (int i = 0; i < ERM_GEOM_NQUANTITIES; i++) before[i] = counts[i];
    for (int r = 0; r < 3; r++) PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &E, G));
    PetscCall(ErmMeshGetGeometryCounts(mesh, counts));
    for (int i = 0; i < ERM_GEOM_NQUANTITIES; i++)
      if (!((1 << i) & ERM_GEOM_BENDING)) other += counts[i] - before[i];
    CHECK(CountsOf(counts, before, ERM_GEOM_BENDING, 1) && other == 0, "bending alone, 3 evaluations at one configuration: face areas, dual areas and curvature normals computed once each (the face gradients are not stored), other quantities %" PetscInt_FMT " times", other);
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
  PetscCall(ErmEnergyDestroy(&energy));
  {
    /* bending + tension read the same face pass: each quantity once per configuration */
    PetscInt before[ERM_GEOM_NQUANTITIES];
    PetscCall(PetscOptionsSetValue(NULL, "-mu", "1"));
    PetscCall(ErmEnergyCreate(mesh, &energy));
    PetscCall(ErmEnergySetFromOptions(energy));
    PetscCall(ErmMeshGetGeometryCounts(mesh, before));
    for (int r = 0; r < 3; r++) {
      PetscCall(VecShift(X, 1e-3)); /* a new configuration */
      PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &E, G));
    }
    PetscCall(ErmMeshGetGeometryCounts(mesh, counts));
    CHECK(CountsOf(counts, before, ERM_GEOM_BENDING, 3) && CountsOf(counts, before, ERM_GEOM_OTHER, 0), "bending + tension, 3 configurations: the face pass ran %" PetscInt_FMT " times (areas), dual areas %" PetscInt_FMT ", curvature normals %" PetscInt_FMT "; expected 3 each", counts[0] - before[0], counts[2] - before[2], counts[5] - before[5]);
    PetscCall(ErmEnergyDestroy(&energy));
    /* tension alone needs no vertex quantity */
    PetscCall(PetscOptionsSetValue(NULL, "-kappa", "0"));
    PetscCall(ErmEnergyCreate(mesh, &energy));
    PetscCall(ErmEnergySetFromOptions(energy));
    PetscCall(ErmMeshGetGeometryCounts(mesh, before));
    PetscCall(VecShift(X, 1e-3));
    PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &E, G));
    PetscCall(ErmMeshGetGeometryCounts(mesh, counts));
    CHECK(CountsOf(counts, before, ERM_GEOM_FACE_AREAS, 1) && CountsOf(counts, before, ~ERM_GEOM_FACE_AREAS & ((1 << ERM_GEOM_NQUANTITIES) - 1), 0), "tension alone: face areas once, no vertex quantity (dual areas %" PetscInt_FMT ", curvature normals %" PetscInt_FMT ")", counts[2] - before[2], counts[5] - before[5]);
    PetscCall(ErmEnergyDestroy(&energy));
  }
  PetscCall(VecDestroy(&G));
  PetscCall(ErmMeshDestroy(&mesh));
  ERM_TEST_END("test_only_needed");
  PetscCall(PetscFinalize());
  return nfail ? 1 : 0;
}
