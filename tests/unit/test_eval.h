/* One evaluation of a fresh energy (from the options database) on a mesh: the total and one term's
   share (built: whether the term is instantiated). Any output may be NULL. */
#ifndef ERM_TEST_EVAL_H
#define ERM_TEST_EVAL_H

#include <ermorph.h>

static inline PetscErrorCode ErmTestTermEnergy(ErmMesh mesh, const char *term, PetscReal *total, PetscBool *built, PetscReal *E)
{
  ErmEnergy energy;
  Vec       X;
  PetscReal tot;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyCreate(mesh, &energy));
  PetscCall(ErmEnergySetFromOptions(energy));
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &tot, NULL));
  if (total) *total = tot;
  PetscCall(ErmEnergyGetTermEnergy(energy, term, built, E));
  PetscCall(ErmEnergyDestroy(&energy));
  PetscFunctionReturn(PETSC_SUCCESS);
}

#endif
