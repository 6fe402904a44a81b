/* Registration of everything ermorph selects by name. */
#include <ermorph.h>

static PetscBool ErmInitialized = PETSC_FALSE;

PetscErrorCode ErmInitialize(void)
{
  PetscFunctionBeginUser;
  if (ErmInitialized) PetscFunctionReturn(PETSC_SUCCESS);
  ErmInitialized = PETSC_TRUE;
  PetscCall(ErmSurfaceRegisterAll());
  PetscCall(ErmPhaseRegisterAll());
  PetscFunctionReturn(PETSC_SUCCESS);
}
