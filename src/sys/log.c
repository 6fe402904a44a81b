/* Utilities every layer may use: log stages and events by name, -xxx_view for any object, option
   defaults. */
#include <ermorph/private/sysimpl.h>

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

/* -xxx_view for any ermorph object: open the viewer the option names, push its format, view. */
PetscErrorCode ErmViewFromOptions(MPI_Comm comm, const char name[], PetscErrorCode (*view)(void *, PetscViewer), void *obj)
{
  PetscViewer       viewer;
  PetscViewerFormat format;
  PetscBool         flg;

  PetscFunctionBeginUser;
  PetscCall(PetscOptionsGetViewer(comm, NULL, NULL, name, &viewer, &format, &flg));
  if (!flg) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscViewerPushFormat(viewer, format));
  PetscCall(view(obj, viewer));
  PetscCall(PetscViewerPopFormat(viewer));
  PetscCall(PetscViewerDestroy(&viewer));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmOptionsSetDefault(const char prefix[], const char name[], const char value[])
{
  char      opt[256];
  PetscBool set;

  PetscFunctionBeginUser;
  PetscCall(PetscSNPrintf(opt, sizeof(opt), "-%s%s", prefix ? prefix : "", name + 1));
  PetscCall(PetscOptionsHasName(NULL, NULL, opt, &set));
  if (set) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscOptionsSetValue(NULL, opt, value));
  PetscCall(PetscOptionsHasName(NULL, NULL, opt, &set)); /* looked up once: marked used */
  PetscFunctionReturn(PETSC_SUCCESS);
}
