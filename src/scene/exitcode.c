/* The exit codes of the ermorph program (README, "Exit codes"): errors and verdicts are mapped to
   them here and nowhere else. */
#include <ermorph/private/sceneimpl.h>
#include <signal.h>

ErmExitCode ErmExitCodeFromError(PetscErrorCode ierr)
{
  switch (ierr) {
  case PETSC_SUCCESS:
    return ERM_EXIT_SUCCESS;
  case PETSC_ERR_ARG_SIZ:
  case PETSC_ERR_ARG_IDN:
  case PETSC_ERR_ARG_WRONG:
  case PETSC_ERR_ARG_CORRUPT: /* ErmMeshRaise: an invalid input mesh */
  case PETSC_ERR_ARG_OUTOFRANGE:
  case PETSC_ERR_ARG_WRONGSTATE:
  case PETSC_ERR_ARG_INCOMP:
  case PETSC_ERR_ARG_NULL:
  case PETSC_ERR_ARG_UNKNOWN_TYPE:
  case PETSC_ERR_FILE_OPEN:
  case PETSC_ERR_FILE_READ:
  case PETSC_ERR_FILE_WRITE:
  case PETSC_ERR_FILE_UNEXPECTED:
  case PETSC_ERR_SUP: /* an unsupported input or combination of options */
  case PETSC_ERR_USER_INPUT:
  case PETSC_ERR_WRONG_MPI_SIZE:
  case PETSC_ERR_OPT_OVERWRITE:
    return ERM_EXIT_USER;
  case PETSC_ERR_NOT_CONVERGED:
    return ERM_EXIT_NOT_CONVERGED;
  case PETSC_ERR_FP: /* a non-finite energy on a valid input */
    return ERM_EXIT_DEGENERATE;
  default:
    return ERM_EXIT_INTERNAL;
  }
}

PetscBool ErmErrorIsUserError(PetscErrorCode ierr)
{
  ErmExitCode c = ErmExitCodeFromError(ierr);
  return c != ERM_EXIT_INTERNAL ? PETSC_TRUE : PETSC_FALSE;
}

PetscErrorCode ErmSceneGetExitCode(ErmScene s, ErmExitCode *code)
{
  PetscFunctionBeginUser;
  *code = ERM_EXIT_SUCCESS;
  if (s->relax) {
    ErmRelaxVerdict v;
    int             sig;
    PetscCall(ErmRelaxGetVerdict(s->relax, &v, NULL));
    PetscCall(ErmRelaxGetInterruptSignal(s->relax, &sig));
    switch (v) {
    case ERM_RELAX_NOT_RUN:
    case ERM_RELAX_CONVERGED:
      break;
    case ERM_RELAX_NOT_CONVERGED:
      *code = ERM_EXIT_NOT_CONVERGED;
      break;
    case ERM_RELAX_UNBOUNDED_BELOW:
      *code = ERM_EXIT_UNBOUNDED;
      break;
    case ERM_RELAX_DEGENERATE_MESH:
      *code = ERM_EXIT_DEGENERATE;
      break;
    case ERM_RELAX_INTERRUPTED:
      *code = sig == SIGTERM ? ERM_EXIT_SIGTERM : ERM_EXIT_SIGINT;
      break;
    }
  }
  if (*code == ERM_EXIT_SUCCESS && s->stability && s->stability_run) {
    ErmStabilityInfo info;
    /* a certificate that could not be made: the run did not reach its goal */
    PetscCall(ErmStabilityGetInfo(s->stability, &info));
    if (!info.certified) *code = ERM_EXIT_NOT_CONVERGED;
  }
  if (s->late_signal) *code = s->late_signal == SIGTERM ? ERM_EXIT_SIGTERM : ERM_EXIT_SIGINT;
  PetscFunctionReturn(PETSC_SUCCESS);
}
