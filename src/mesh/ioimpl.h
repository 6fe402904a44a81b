/* Internals shared by the mesh readers and writers (src/mesh/io*.c). Library code only. */
#ifndef ERMORPH_IOIMPL_H
#define ERMORPH_IOIMPL_H

#include <ermorph/private/meshimpl.h>
#include <stdarg.h>

/* Room for a path and a sentence about it (file:line messages). */
#define ERM_IO_MSG_LEN (PETSC_MAX_PATH_LEN * 2)

/* Read a whole regular text file into a NUL-terminated buffer (free with PetscFree); on failure
 *ok is false and msg says why (missing, a directory or device, NUL bytes, a short read). */
PETSC_INTERN PetscErrorCode ErmReadTextFile(const char path[], char **text, PetscBool *ok, char msg[], size_t len);

/* Is path a regular file? Otherwise msg names what it is ("... is a directory"). Any rank. */
PETSC_INTERN PetscBool ErmFileIsRegular(const char path[], const char what[], char msg[], size_t len);

/* Collective: rank 0's verdict (failed, msg) is raised on every rank, so mpiexec never hangs. */
PETSC_INTERN PetscErrorCode ErmRaiseFromRoot(MPI_Comm, PetscBool failed, const char msg[]);

/* Hand arrays (meaningful on rank 0) to a new mesh and set it up; on error the mesh is freed and
   the set-up's message is raised naming the file ("path: face 3 is degenerate ..."). */
PETSC_INTERN PetscErrorCode ErmMeshBuildFromRoot(MPI_Comm, const char path[], PetscInt nv, const PetscReal x[], const PetscBool fixed[], PetscInt nf, const PetscInt fv[], const ErmOffset foff[], PetscReal L[3], PetscBool periodic[3], ErmMesh *);

/* Writers: the whole mesh must be on rank 0 (ErmMeshCheckOnRoot); ErmMeshSaveWhole gathers a
   distributed mesh first and calls save on the whole. Collective. */
PETSC_INTERN PetscErrorCode ErmMeshCheckOnRoot(ErmMesh, const char what[]);
PETSC_INTERN PetscErrorCode ErmMeshSaveWhole(ErmMesh, const char path[], PetscErrorCode (*save)(ErmMesh, const char[]));

/* "path:line: " and the formatted text into msg (C's %g: PETSc's prints 0 as "0."). */
PETSC_INTERN void ErmFileLineMessage(char msg[], size_t len, const char path[], int line, const char fmt[], va_list ap);

/* Integers in text files: an optional sign and decimal digits, range-checked to |v| <= PETSC_MAX_INT.
   *end is past the digits (also when out of range, so the caller can quote the number as
   written); ERM_INT_NONE if s does not start with a number. */
typedef enum {
  ERM_INT_OK,
  ERM_INT_NONE,
  ERM_INT_RANGE
} ErmIntStatus;
PETSC_INTERN ErmIntStatus ErmParseInt(const char s[], const char **end, PetscInt *v);

#endif
