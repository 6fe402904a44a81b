/* Registration of everything ermorph selects by name. */
#include <ermorph.h>
#include <slepcsys.h>

#ifndef ERM_VERSION
  #define ERM_VERSION "unknown"
#endif

/* The CMake project version of this build. */
const char *ErmGetVersion(void) { return ERM_VERSION; }

/* "ermorph X (PETSc a.b.c, SLEPc d.e.f)": this build and the libraries it runs on. */
PetscErrorCode ErmGetVersionString(char buf[], size_t len)
{
  PetscInt pv[3], sv[3], rel;

  PetscFunctionBeginUser;
  PetscCall(PetscGetVersionNumber(&pv[0], &pv[1], &pv[2], &rel));
  PetscCall(SlepcGetVersionNumber(&sv[0], &sv[1], &sv[2], &rel));
  PetscCall(PetscSNPrintf(buf, len, "ermorph %s (PETSc %d.%d.%d, SLEPc %d.%d.%d)", ERM_VERSION, (int)pv[0], (int)pv[1], (int)pv[2], (int)sv[0], (int)sv[1], (int)sv[2]));
  PetscFunctionReturn(PETSC_SUCCESS);
}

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
