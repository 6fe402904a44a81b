/* Atomic file output: write to a temporary name beside the target, then rename(2). */
#include <ermorph.h>
#include <errno.h>
#include <sys/stat.h>
#include <unistd.h>

/* mkdir -p of the folder holding path, so "-summary out/run1/s.json" just works. */
int ErmMakeParentDirs(const char path[])
{
  char buf[PETSC_MAX_PATH_LEN];

  if (strlen(path) >= sizeof(buf)) return -1;
  strcpy(buf, path);
  for (char *p = buf + 1; *p; p++) {
    if (*p != '/') continue;
    *p = 0;
    if (mkdir(buf, 0777) && errno != EEXIST) return -1;
    *p = '/';
  }
  return 0;
}

PetscErrorCode ErmAtomicFileOpen(MPI_Comm comm, const char path[], FILE **fp, char tmp[], size_t tmplen)
{
  PetscMPIInt rank;
  int         ok = 1;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  *fp = NULL;
  PetscCall(PetscSNPrintf(tmp, tmplen, "%s.tmp.%d", path, (int)getpid()));
  if (rank == 0) {
    (void)ErmMakeParentDirs(path);
    *fp = fopen(tmp, "w");
    ok  = *fp != NULL;
  }
  PetscCallMPI(MPI_Bcast(&ok, 1, MPI_INT, 0, comm));
  PetscCheck(ok, comm, PETSC_ERR_FILE_OPEN, "Cannot write %s (temporary %s): check that its folder exists and is writable", path, tmp);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmAtomicFileCommit(MPI_Comm comm, FILE *fp, const char tmp[], const char path[])
{
  PetscMPIInt rank;
  int         ok = 1;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    ok = !ferror(fp);
    ok = (fflush(fp) == 0) && ok;
    ok = (fsync(fileno(fp)) == 0) && ok;
    ok = (fclose(fp) == 0) && ok;
    if (ok) ok = rename(tmp, path) == 0;
    if (!ok) (void)unlink(tmp);
  }
  PetscCallMPI(MPI_Bcast(&ok, 1, MPI_INT, 0, comm));
  PetscCheck(ok, comm, PETSC_ERR_FILE_WRITE, "Writing %s failed (disk full?); no partial file was left", path);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmAtomicFileAbort(MPI_Comm comm, FILE *fp, const char tmp[])
{
  PetscMPIInt rank;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0 && fp) {
    (void)fclose(fp);
    (void)unlink(tmp);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}
