/* A program built against an installed ermorph (tests/install/install.sh): the energy of a sphere
   under bending alone is 8 pi kappa for any radius; the discrete one at level 3 is within 2%. */
#include <ermorph.h>
#include <slepcsys.h>

int main(int argc, char **argv)
{
  ErmMesh          mesh;
  ErmEnergy        energy;
  ErmSurfaceParams p;
  Vec              X, G;
  PetscReal        E, want = 8 * PETSC_PI;

  PetscCall(SlepcInitialize(&argc, &argv, NULL, NULL));
  PetscCall(PetscOptionsSetValue(NULL, "-kappa", "1"));
  PetscCall(PetscOptionsSetValue(NULL, "-mu", "0"));
  PetscCall(PetscOptionsSetValue(NULL, "-kappa_G", "0"));
  PetscCall(ErmInitialize());
  PetscCall(ErmSurfaceParamsDefault(&p));
  p.refine = 3;
  PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "sphere", &p, &mesh));
  PetscCall(ErmEnergyCreate(mesh, &energy));
  PetscCall(ErmEnergySetFromOptions(energy));
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(VecDuplicate(X, &G));
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &E, G));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s: sphere bending energy %.6f, 8 pi = %.6f\n", ErmGetVersion(), (double)E, (double)want));
  PetscCheck(PetscAbsReal(E - want) < 0.02 * want, PETSC_COMM_WORLD, PETSC_ERR_PLIB, "bending energy %g is not within 2%% of 8 pi", (double)E);
  PetscCall(VecDestroy(&G));
  PetscCall(ErmEnergyDestroy(&energy));
  PetscCall(ErmMeshDestroy(&mesh));
  PetscCall(SlepcFinalize());
  return 0;
}
