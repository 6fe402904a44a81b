/* Output files: a regular file (or a new one) is written to a temporary name beside it and renamed
   over it, so a crash never leaves a half file. Symlinks are followed to the real file, so the link
   stays; a character device, FIFO or socket (/dev/stdout, /dev/null, a pipe) is written through,
   never replaced; a directory is refused. */
#include <ermorph.h>
#include <errno.h>
#include <libgen.h>
#include <limits.h>
#include <stdlib.h>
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

/* The file a dangling symlink names (it will be created there); path itself if it is no link. */
static int ErmFollowDanglingLinks(const char path[], char real[], size_t len)
{
  char cur[PETSC_MAX_PATH_LEN], link[PETSC_MAX_PATH_LEN], dir[PETSC_MAX_PATH_LEN];

  if (strlen(path) >= sizeof(cur)) return -1;
  strcpy(cur, path);
  for (int hops = 0; hops < 40; hops++) {
    struct stat st;
    ssize_t     n;
    if (lstat(cur, &st) || !S_ISLNK(st.st_mode)) {
      if (strlen(cur) >= len) return -1;
      strcpy(real, cur);
      return 0;
    }
    n = readlink(cur, link, sizeof(link) - 1);
    if (n < 0) return -1;
    link[n] = 0;
    strcpy(dir, cur);
    if (link[0] == '/') strcpy(cur, link);
    else if (snprintf(cur, sizeof(cur), "%s/%s", dirname(dir), link) >= (int)sizeof(cur)) return -1;
  }
  return -1; /* a loop of links */
}

PetscErrorCode ErmOutputResolve(MPI_Comm comm, const char path[], char real[], size_t len, ErmOutputKind *kind)
{
  PetscMPIInt rank;
  int         k = ERM_OUTPUT_REGULAR;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    struct stat st;
    char        buf[PATH_MAX];
    if (stat(path, &st) == 0) { /* exists, links followed */
      if (S_ISDIR(st.st_mode)) k = -2;
      else if (!S_ISREG(st.st_mode)) k = ERM_OUTPUT_STREAM; /* written through path itself (/dev/stdout is a link to a pipe) */
      else if (!realpath(path, buf) || strlen(buf) >= len) k = -1;
      else strcpy(real, buf);
      if (k == ERM_OUTPUT_STREAM && strlen(path) < len) strcpy(real, path);
      else if (k == ERM_OUTPUT_STREAM) k = -1;
    } else if (ErmFollowDanglingLinks(path, real, len)) k = -1;
  }
  PetscCallMPI(MPI_Bcast(&k, 1, MPI_INT, 0, comm));
  PetscCheck(k != -1, comm, PETSC_ERR_FILE_OPEN, "Cannot write %s: its name is too long or its symbolic links loop", path);
  PetscCheck(k != -2, comm, PETSC_ERR_FILE_OPEN, "Cannot write %s: it is a directory; give a file name", path);
  PetscCallMPI(MPI_Bcast(real, (PetscMPIInt)len, MPI_CHAR, 0, comm));
  *kind = (ErmOutputKind)k;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* tmp is "<real>.tmp.<pid>" for a regular file, "" when writing through to a device or pipe. */
PetscErrorCode ErmAtomicFileOpen(MPI_Comm comm, const char path[], FILE **fp, char tmp[], size_t tmplen)
{
  PetscMPIInt   rank;
  int           ok = 1;
  char          real[PETSC_MAX_PATH_LEN];
  ErmOutputKind kind;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  *fp = NULL;
  PetscCall(ErmOutputResolve(comm, path, real, sizeof(real), &kind));
  if (kind == ERM_OUTPUT_STREAM) tmp[0] = 0;
  else PetscCall(PetscSNPrintf(tmp, tmplen, "%s.tmp.%d", real, (int)getpid()));
  if (rank == 0) {
    if (kind == ERM_OUTPUT_REGULAR) (void)ErmMakeParentDirs(real);
    *fp = fopen(kind == ERM_OUTPUT_STREAM ? real : tmp, "w");
    ok  = *fp != NULL;
  }
  PetscCallMPI(MPI_Bcast(&ok, 1, MPI_INT, 0, comm));
  PetscCheck(ok, comm, PETSC_ERR_FILE_OPEN, "Cannot write %s%s%s: check that its folder exists and is writable", path, tmp[0] ? " (temporary " : "", tmp[0] ? tmp : "");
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
    if (tmp[0]) ok = (fsync(fileno(fp)) == 0) && ok; /* a device or pipe cannot be synced */
    ok = (fclose(fp) == 0) && ok;
    if (tmp[0]) {
      /* the real file is the temporary's name without ".tmp.<pid>" (path may be a symlink to it) */
      char        real[PETSC_MAX_PATH_LEN + 32];
      const char *dot = strrchr(tmp, '.');
      size_t      n   = dot ? (size_t)(dot - tmp) - 4 : 0;
      ok              = ok && dot && n > 0 && n < sizeof(real) && !strncmp(tmp + n, ".tmp.", 5);
      if (ok) {
        memcpy(real, tmp, n);
        real[n] = 0;
        ok      = rename(tmp, real) == 0;
      }
      if (!ok) (void)unlink(tmp);
    }
  }
  PetscCallMPI(MPI_Bcast(&ok, 1, MPI_INT, 0, comm));
  PetscCheck(ok, comm, PETSC_ERR_FILE_WRITE, "Writing %s failed (disk full?)%s", path, tmp[0] ? "; no partial file was left" : "");
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmAtomicFileAbort(MPI_Comm comm, FILE *fp, const char tmp[])
{
  PetscMPIInt rank;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0 && fp) {
    (void)fclose(fp);
    if (tmp[0]) (void)unlink(tmp);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}
