/* CSV text of the phase diagram (docs/phase-diagram.md): rows appended with one write() each and
   fsync'ed, read back for resuming and for the transition lines; reals in %.17g, never nan. */
#include <ermorph.h>
#include <fcntl.h>
#include <unistd.h>
#include "physicsimpl.h"

PetscBool ErmCSVFieldText(const char row[], int i, char out[], size_t len)
{
  const char *p = row, *e;
  size_t      n;
  for (int k = 0; k < i && p; k++) p = (p = strchr(p, ',')) ? p + 1 : NULL;
  if (!p) return PETSC_FALSE;
  for (e = p; *e && *e != ',' && *e != '\n'; e++) { }
  n = (size_t)(e - p) < len - 1 ? (size_t)(e - p) : len - 1;
  memcpy(out, p, n);
  out[n] = 0;
  return PETSC_TRUE;
}

PetscBool ErmCSVField(const char row[], int i, PetscReal *v)
{
  char   t[64], *end;
  double x;
  if (!ErmCSVFieldText(row, i, t, sizeof(t)) || !t[0]) return PETSC_FALSE;
  x = strtod(t, &end);
  if (end == t || *end) return PETSC_FALSE;
  *v = (PetscReal)x;
  return PETSC_TRUE;
}

const char *ErmCSVReal(char buf[], size_t len, PetscReal x)
{
  if (PetscIsInfOrNanReal(x) || x == PETSC_MAX_REAL) buf[0] = 0;
  else PetscCallAbort(PETSC_COMM_SELF, PetscSNPrintf(buf, len, "%.17g", (double)x));
  return buf;
}

/* The finished data rows (not the header, not a torn last line) of a CSV; none if it does not exist. */
PetscErrorCode ErmCSVReadRows(const char path[], PetscInt *nrows, char ***rows)
{
  FILE    *fp = fopen(path, "r");
  char     line[2048];
  PetscInt cap = 0;

  PetscFunctionBeginUser;
  *nrows = 0, *rows = NULL;
  if (!fp) PetscFunctionReturn(PETSC_SUCCESS);
  while (fgets(line, sizeof(line), fp)) {
    if (!strchr(line, '\n')) continue; /* a torn last line (crash mid-write) is not a finished point */
    if (!strncmp(line, "x,", 2)) continue;
    if (*nrows == cap) {
      char **more;
      cap = cap ? 2 * cap : 64;
      PetscCall(PetscMalloc1(cap, &more));
      if (*rows) PetscCall(PetscArraycpy(more, *rows, *nrows));
      PetscCall(PetscFree(*rows));
      *rows = more;
    }
    PetscCall(PetscStrallocpy(line, &(*rows)[(*nrows)++]));
  }
  fclose(fp);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmCSVFreeRows(PetscInt nrows, char ***rows)
{
  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < nrows; i++) PetscCall(PetscFree((*rows)[i]));
  PetscCall(PetscFree(*rows));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmCSVAppend(MPI_Comm comm, const char path[], const char row[])
{
  int    fd = open(path, O_WRONLY | O_APPEND | O_CREAT, 0644);
  size_t len;

  PetscFunctionBeginUser;
  PetscCheck(fd >= 0, comm, PETSC_ERR_FILE_OPEN, "%s: cannot open for appending", path);
  PetscCall(PetscStrlen(row, &len));
  /* one write() per row: O_APPEND keeps rows from different ranks whole */
  PetscCheck(write(fd, row, len) == (ssize_t)len, comm, PETSC_ERR_FILE_WRITE, "%s: short write", path);
  PetscCheck(fsync(fd) == 0, comm, PETSC_ERR_FILE_WRITE, "%s: fsync failed", path);
  close(fd);
  PetscFunctionReturn(PETSC_SUCCESS);
}
