/* ermorph: relax periodic membrane morphologies and certify their stability. */
#include <ermorph.h>
#include <slepcsys.h>

static const char help[] = "ermorph: shapes, phases and stability of fluid membranes (ER model).\n"
                           "Example: ermorph -surface sphere -surface_refine 3 -summary s.json -vtu s.vtu\n";

int main(int argc, char **argv)
{
  ErmScene  scene;
  PetscBool diagram = PETSC_FALSE;
  int       status  = 0;

  PetscCall(SlepcInitialize(&argc, &argv, NULL, help));
  /* PETSc option names are case-insensitive: "-Gamma" would silently set -gamma. */
  for (int i = 1; i < argc; i++)
    PetscCheck(strcmp(argv[i], "-Gamma"), PETSC_COMM_WORLD, PETSC_ERR_ARG_WRONG, "-Gamma cannot be told apart from -gamma (PETSc options ignore case): give the tubule line tension as -tubule_gamma");
  PetscOptionsBegin(PETSC_COMM_WORLD, NULL, "ermorph: what to run", "ermorph");
  PetscCall(PetscOptionsBool("-phase_diagram", "Sweep the phase diagram instead of one scene (-phase_diagram -help lists the -diagram_* options)", "ErmPhaseDiagramRun", diagram, &diagram, NULL));
  PetscOptionsEnd();
  if (diagram) PetscCall(ErmPhaseDiagramRun(PETSC_COMM_WORLD));
  else {
    PetscCall(ErmSceneCreate(PETSC_COMM_WORLD, &scene));
    PetscCall(ErmSceneSetFromOptions(scene));
    PetscCall(ErmSceneRun(scene));
    {
      /* the exit status of the shared contract (README, "Exit codes"): only a converged run is 0 */
      ErmRelaxVerdict verdict;
      int             sig;
      PetscCall(ErmSceneGetRelaxVerdict(scene, &verdict, &sig));
      status = ErmRelaxVerdictExitCode(verdict, sig);
    }
    PetscCall(ErmSceneDestroy(&scene));
  }
  PetscCall(SlepcFinalize());
  return status;
}
