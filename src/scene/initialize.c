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
