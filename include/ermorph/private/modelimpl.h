/* The model layer's part of the run summary (src/model/summary.c), used by the scene's summary.
   Library only. */
#ifndef ERMORPH_MODELIMPL_H
#define ERMORPH_MODELIMPL_H
#include <ermorph.h>

struct cJSON;
/* Adds "renormalization" (always) and, with -analytic_phases, "analytic_phases" to root.
   r: the renormalisation applied to the run's energy (NULL: no energy). */
PETSC_INTERN PetscErrorCode ErmPhysicsSummaryAdd(MPI_Comm, const ErmRenormalization *r, struct cJSON *root);
#endif
