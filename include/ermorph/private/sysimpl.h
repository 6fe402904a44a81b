/* Library-internal utilities of the sys layer (src/sys), which every layer may use. */
#ifndef ERMORPH_SYSIMPL_H
#define ERMORPH_SYSIMPL_H

#include <ermorph.h>

/* PetscFree each of a NULL-terminated list of addresses of pointers, and set them to NULL:
   ErmFreeArrays(&a->x, &a->fv, NULL). For arrays allocated one by one; PetscFreeN is only for
   the blocks of one PetscMallocN, which PETSc may coalesce into one allocation. */
PETSC_INTERN PetscErrorCode ErmFreeArrays(void *first, ...) __attribute__((sentinel));

/* In an object's destroy, for a handle to a PETSc object (ErmMesh *, ErmRelax *, ...): drop one
   reference; true when it was the last, so the caller destroys the object, else the handle is set
   to NULL (also false for a NULL handle). */
PETSC_INTERN PetscBool ErmObjectRelease(void *handle);

/* Put -<prefix><name> value in the options database unless it was given, and mark it used (a
   default the program chose is not the user's unused option): MUMPS orderings read at a
   factorisation's analysis, options replayed from a checkpoint. name has its leading dash. */
PETSC_INTERN PetscErrorCode ErmOptionsSetDefault(const char prefix[], const char name[], const char value[]);

/* Define PetscErrorCode Name(Type obj, FieldType *out) returning obj->field: the accessors of an
   object's fields, which differ only in names. */
#define ERM_DEFINE_GETTER(Name, Type, FieldType, field) \
  PetscErrorCode Name(Type obj, FieldType *out)         \
  {                                                     \
    PetscFunctionBeginUser;                             \
    *out = obj->field;                                  \
    PetscFunctionReturn(PETSC_SUCCESS);                 \
  }

#endif
