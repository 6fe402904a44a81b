/* Self-avoidance term internals that tests may query. Library and tests only. */
#ifndef ERMORPH_SELFAVOIDIMPL_H
#define ERMORPH_SELFAVOIDIMPL_H

#include <ermorph/private/energyimpl.h>

/* How many times any selfavoid term has built its spatial search structure (cell list) in this
   process: a scene without self-avoidance must leave it at 0. */
PETSC_INTERN PetscErrorCode ErmSelfavoidGetBuildCount(PetscInt *);

/* The last search in this process: bin widths, bins per direction, how many owned vertices
   found a layer within the search distance, and the smallest and largest delta = |t| among
   them (any argument may be NULL). */
PETSC_INTERN PetscErrorCode ErmSelfavoidGetLastSearch(PetscReal w[3], PetscInt nb[3], PetscInt *nhits, PetscReal *dmin, PetscReal *dmax);

/* The hits of energy's selfavoid term at its last search, per local vertex: face (-1: none, in
   search numbers), lattice shift (3 per vertex) and signed t. */
PETSC_INTERN PetscErrorCode ErmSelfavoidGetHits(ErmEnergy, const PetscInt **face, const int **shift, const PetscReal **t);

#endif
