/* Freeing and releasing that every layer repeats (include/ermorph/private/sysimpl.h). */
#include <ermorph/private/sysimpl.h>
#include <petsc/private/petscimpl.h> /* the reference count */
#include <stdarg.h>

PetscErrorCode ErmFreeArrays(void *first, ...)
{
  va_list ap;

  PetscFunctionBeginUser;
  va_start(ap, first);
  for (void *p = first; p; p = va_arg(ap, void *)) {
    void **pp = (void **)p;
    PetscCall(PetscFree(*pp));
  }
  va_end(ap);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscBool ErmObjectRelease(void *handle)
{
  PetscObject *h = (PetscObject *)handle;

  if (!h || !*h) return PETSC_FALSE;
  if (--(*h)->refct > 0) {
    *h = NULL;
    return PETSC_FALSE;
  }
  return PETSC_TRUE;
}
