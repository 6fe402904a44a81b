/* Hessian assembly through preassembled block rows (src/energy/hessasm.c). Library only. */
#ifndef ERMORPH_HESSASM_H
#define ERMORPH_HESSASM_H

#include <ermorph/private/energyimpl.h>

#define ERM_HESSASM_MAX_STAR 32 /* larger vertex stars are added outside the pattern */

/* The local block pattern of the couplings in `which` (ErmCoupling bits) on m's topology. */
PETSC_INTERN PetscErrorCode ErmHessAsmCreate(ErmMesh m, PetscInt which, ErmHessAsm *);
PETSC_INTERN PetscErrorCode ErmHessAsmDestroy(ErmHessAsm *);
/* Start an assembly into H (zeroed here, or in a direct assembly with `lazy`, every term adding
   through ErmHessAsmAdd*, row by row at their first values): terms add straight into a serial AIJ matrix
   whose pattern is this one (given it here when H holds none yet and topological is true: no
   term has dynamic couplings), else into a buffer. */
PETSC_INTERN PetscErrorCode ErmHessAsmBegin(ErmHessAsm, Mat H, PetscBool topological, PetscBool lazy);
/* Add a dense block Hessian over n local vertices (3n x 3n row-major); blocks outside the pattern
   go to H directly (MatSetValuesBlockedLocal, ADD_VALUES). */
PETSC_INTERN PetscErrorCode ErmHessAsmAdd(ErmHessAsm, Mat H, PetscInt n, const PetscInt verts[], const PetscReal vals[]);
/* The same for the symmetric 9 x 9 block of local face f (entry e at vals[e stride], the upper
   block triangle read), and for the star of an owned vertex in
   ErmMeshVertexRing's order (star[0] the vertex), at positions found once per topology; of the
   star (row stride ld) only the upper block triangle (blocks (i, j), j >= i) is read, the rest
   may be overwritten (the block is symmetric). */
/* Fill the lower block triangle of a 3n x 3n block matrix (row stride ld) from its upper one and
   store it with row stride 3n. */
PETSC_INTERN void           ErmHessAsmMirror(PetscInt n, PetscInt ld, PetscReal vals[]);
PETSC_INTERN PetscErrorCode ErmHessAsmAddFace(ErmHessAsm, Mat H, ErmMesh, PetscInt f, PetscInt stride, const PetscReal vals[]);
PETSC_INTERN PetscErrorCode ErmHessAsmAddStar(ErmHessAsm, Mat H, PetscInt n, const PetscInt star[], PetscInt ld, PetscReal vals[]);
/* Finish: with the buffer, one MatSetValuesBlocked(ADD_VALUES) per owned row, and per ghost row
   that received values. */
PETSC_INTERN PetscErrorCode ErmHessAsmEnd(ErmHessAsm, Mat H);

#endif
