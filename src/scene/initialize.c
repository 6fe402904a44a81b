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

/* A log stage by name, registered once per process (scenes and relaxations may be created many
   times, e.g. by a phase-diagram sweep). */
PetscErrorCode ErmLogStageGet(const char name[], PetscLogStage *stage)
{
  PetscFunctionBeginUser;
  PetscCall(PetscLogStageGetId(name, stage));
  if (*stage < 0) PetscCall(PetscLogStageRegister(name, stage));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A log event by name, registered on first use, so -log_view shows one line per term however
   often its energy is rebuilt. */
PetscErrorCode ErmLogEventGet(const char name[], PetscLogEvent *event)
{
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventGetId(name, event));
  if (*event < 0) PetscCall(PetscLogEventRegister(name, PETSC_OBJECT_CLASSID, event));
  PetscFunctionReturn(PETSC_SUCCESS);
}
