/* The check every unit test uses: count failures, print what failed on the rank where it failed
   (with the rank and the line), keep going. A test ends with ERM_TEST_END("name"), which prints the
   count and makes the process exit 1 on any failure. */
#ifndef ERM_TEST_CHECK_H
#define ERM_TEST_CHECK_H

#include <petscsys.h>

static int nfail = 0;

#define CHECK(cond, ...) \
  do { \
    if (!(cond)) { \
      PetscMPIInt rank_; \
      PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank_)); \
      PetscCall(PetscPrintf(PETSC_COMM_SELF, "[%d] FAIL %s:%d: ", (int)rank_, __FILE__, __LINE__)); \
      PetscCall(PetscPrintf(PETSC_COMM_SELF, __VA_ARGS__)); \
      PetscCall(PetscPrintf(PETSC_COMM_SELF, "\n")); \
      nfail++; \
    } \
  } while (0)

/* the failures of every rank, summed; call before PetscFinalize and return its value from main */
#define ERM_TEST_END(name) \
  do { \
    int all_ = 0; \
    PetscCallMPI(MPI_Allreduce(&nfail, &all_, 1, MPI_INT, MPI_SUM, PETSC_COMM_WORLD)); \
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s: %s (%d failures on all ranks)\n", name, all_ ? "FAILED" : "PASSED", all_)); \
    nfail = all_; \
  } while (0)

#endif
