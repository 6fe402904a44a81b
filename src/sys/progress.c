/* Progress of long work (phase-diagram sweeps, relaxations and their refinement chains): lines
   rate-limited on the wall clock, and remaining-time estimates in one wording everywhere. */
#include <ermorph.h>

PetscErrorCode ErmProgressStart(ErmProgress *p, PetscLogDouble interval)
{
  PetscFunctionBeginUser;
  p->interval = interval;
  PetscCall(PetscTime(&p->start));
  p->last = p->start;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Local to each rank (no communication): a line is due when forced, or when interval seconds have
   passed since the last one (interval 0: always; negative: only when forced). */
PetscErrorCode ErmProgressDue(ErmProgress *p, PetscBool force, PetscBool *due)
{
  PetscLogDouble t;

  PetscFunctionBeginUser;
  PetscCall(PetscTime(&t));
  *due = force || (p->interval >= 0 && t - p->last >= p->interval) ? PETSC_TRUE : PETSC_FALSE;
  if (*due) p->last = t;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Remaining time if the items left cost what the done ones did on average; < 0 when nothing is done. */
PetscLogDouble ErmProgressLinearETA(PetscLogDouble elapsed, PetscInt done, PetscInt total)
{
  return done > 0 ? elapsed / (PetscLogDouble)done * (PetscLogDouble)(total - done) : -1;
}

/* "12.3 s", "4 min 05 s", "2 h 03 min": a duration as a person reads it. */
void ErmProgressFormatDuration(PetscLogDouble t, char buf[], size_t len)
{
  if (t < 0) t = 0;
  if (t < 60) (void)snprintf(buf, len, "%.3g s", (double)t);
  else if (t < 3600) (void)snprintf(buf, len, "%d min %02d s", (int)(t / 60), (int)t % 60);
  else (void)snprintf(buf, len, "%d h %02d min", (int)(t / 3600), ((int)t % 3600) / 60);
}

/* "ETA 4 min 05 s"; "ETA unknown" for a negative estimate (nothing measured yet to base it on). */
void ErmProgressFormatETA(PetscLogDouble remaining, char buf[], size_t len)
{
  char d[64];

  if (remaining < 0) {
    (void)snprintf(buf, len, "ETA unknown");
    return;
  }
  ErmProgressFormatDuration(remaining, d, sizeof(d));
  (void)snprintf(buf, len, "ETA %s", d);
}
