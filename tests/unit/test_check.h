/* The check every unit test uses: count failures, print what failed, keep going. */
#ifndef ERM_TEST_CHECK_H
#define ERM_TEST_CHECK_H

#include <petscsys.h>

static int nfail = 0;

#define CHECK(cond, ...) \
  do { \
    if (!(cond)) { \
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "FAIL: " __VA_ARGS__)); \
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "\n")); \
      nfail++; \
    } \
  } while (0)

#endif
