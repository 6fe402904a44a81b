/* Hessian assembly through preassembled block rows (src/energy/hessasm.c). Library only. */
#ifndef ERMORPH_HESSASM_H
#define ERMORPH_HESSASM_H

#include <ermorph/private/energyimpl.h>

#define ERM_HESSASM_MAX_STAR 32 /* larger vertex stars are added outside the pattern */

/* The local block pattern of the couplings in `which` (ErmCoupling bits) on m's topology. */
PETSC_INTERN PetscErrorCode ErmHessAsmCreate(ErmMesh m, PetscInt which, ErmHessAsm *);
PETSC_INTERN PetscErrorCode ErmHessAsmDestroy(ErmHessAsm *);
PETSC_INTERN PetscErrorCode ErmHessAsmZero(ErmHessAsm);
/* Add a dense block Hessian over n local vertices (3n x 3n row-major); blocks outside the pattern
   go to H directly (MatSetValuesBlockedLocal, ADD_VALUES). */
PETSC_INTERN PetscErrorCode ErmHessAsmAdd(ErmHessAsm, Mat H, PetscInt n, const PetscInt verts[], const PetscReal vals[]);
/* One MatSetValuesBlocked(ADD_VALUES) per owned row, and per ghost row that received values. */
PETSC_INTERN PetscErrorCode ErmHessAsmFlush(ErmHessAsm, Mat H);

#endif
