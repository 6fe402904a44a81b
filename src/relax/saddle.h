/* Saddle escape of the relaxation (src/relax/saddle.c; docs/relax.md, "Saddles"). Library only. */
#ifndef ERMORPH_RELAX_SADDLE_H
#define ERMORPH_RELAX_SADDLE_H

#include <ermorph/private/energyimpl.h>

/* E at X, X moved onto the constraints first (in place); PETSC_INFINITY for a rejected point. */
typedef PetscErrorCode (*ErmSaddleObjective)(void *ctx, Vec X, PetscReal *E);

typedef struct {
  PetscInt  index;     /* negative modes (the inertia certificate's count); 0 for a minimum */
  PetscReal lambda;    /* lowest eigenvalue of K v = lambda M v (only when index > 0) */
  PetscReal threshold; /* an eigenvalue below -threshold counts as negative */
  PetscReal seconds;
} ErmSaddleInfo;

/* At the energy's mesh coordinates: the inertia of the reduced Hessian (ErmStability, translations
   and, if constrained, the volume removed), then, if it has a mode below -threshold, that mode (3n,
   scaled to a largest component of 1) in mode. threshold = max(the certificate's tolerance,
   tol * lambda_ref). */
PETSC_INTERN PetscErrorCode ErmSaddleLowestMode(ErmEnergy, PetscBool constrained, PetscReal tol, PetscReal lambda_ref, Vec mode, ErmSaddleInfo *);
/* The lowest f(X0 + t mode) over t = +-tmin 2^k up to tmax (each sign expanded while f falls):
   X and E the best point (X projected by f), E = E0 and X = X0 when no step lowers f. */
PETSC_INTERN PetscErrorCode ErmSaddleLineSearch(ErmSaddleObjective, void *ctx, Vec X0, PetscReal E0, Vec mode, PetscReal tmin, PetscReal tmax, Vec X, PetscReal *E, PetscReal *t);

#endif
