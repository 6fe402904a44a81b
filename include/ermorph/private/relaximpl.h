/* Internals shared by the relaxation's files (src/relax). Library only. */
#ifndef ERMORPH_RELAXIMPL_H
#define ERMORPH_RELAXIMPL_H

#include <ermorph/private/meshimpl.h>

/* Smallest corner angle (radians) over all faces, the face that has it, the largest edge-length
   ratio of a face and the mean face-edge length (aspect, hmean may be NULL). Collective. */
PETSC_INTERN PetscErrorCode ErmRelaxWorstFace(ErmMesh, const PetscReal *x, PetscReal *angle, PetscInt *face, PetscReal *aspect, PetscReal *hmean);

#endif
