/* Mesh file formats, chosen by extension, and what their readers and writers share. */
#include "ioimpl.h"
#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <sys/stat.h>
#include <unistd.h>

typedef enum { ERM_FORMAT_UNKNOWN, ERM_FORMAT_FE, ERM_FORMAT_OFF, ERM_FORMAT_VTU, ERM_FORMAT_HDF5 } ErmFileFormat;

static ErmFileFormat ErmFileFormatFromName(const char name[])
{
  const char *dot = strrchr(name, '.');

  if (!dot) return ERM_FORMAT_UNKNOWN;
  if (!strcmp(dot, ".fe")) return ERM_FORMAT_FE;
  if (!strcmp(dot, ".off")) return ERM_FORMAT_OFF;
  if (!strcmp(dot, ".vtu")) return ERM_FORMAT_VTU;
  if (!strcmp(dot, ".h5")) return ERM_FORMAT_HDF5;
  return ERM_FORMAT_UNKNOWN;
}

static const char *ErmFileKind(mode_t mode)
{
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a pipe";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

PetscBool ErmFileIsRegular(const char path[], const char what[], char msg[], size_t len)
{
  struct stat st;

  if (stat(path, &st)) {
    (void)snprintf(msg, len, "Cannot open %s %s: %s", what, path, strerror(errno));
    return PETSC_FALSE;
  }
  if (S_ISREG(st.st_mode)) return PETSC_TRUE;
  (void)snprintf(msg, len, "Cannot read %s %s: it is %s; give the path of a file", what, path, ErmFileKind(st.st_mode));
  return PETSC_FALSE;
}

PetscErrorCode ErmReadTextFile(const char path[], char **text, PetscBool *ok, char msg[], size_t len)
{
  struct stat st;
  FILE       *fp;
  size_t      size, got;
  /* O_NONBLOCK: opening a pipe must not wait for a writer; the check below refuses it anyway */
  int fd = open(path, O_RDONLY | O_NONBLOCK);

  PetscFunctionBeginUser;
  *ok   = PETSC_FALSE;
  *text = NULL;
  if (fd < 0) {
    PetscCall(PetscSNPrintf(msg, len, "Cannot open mesh file %s: %s", path, strerror(errno)));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (fstat(fd, &st)) {
    PetscCall(PetscSNPrintf(msg, len, "Cannot read mesh file %s: %s", path, strerror(errno)));
    (void)close(fd);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (!S_ISREG(st.st_mode)) {
    /* ftell on a directory reports LONG_MAX: never size a buffer from a non-regular file */
    PetscCall(PetscSNPrintf(msg, len, "Cannot read mesh file %s: it is %s; give the path of a mesh file", path, ErmFileKind(st.st_mode)));
    (void)close(fd);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (fcntl(fd, F_SETFL, 0) || !(fp = fdopen(fd, "rb"))) {
    PetscCall(PetscSNPrintf(msg, len, "Cannot read mesh file %s: %s", path, strerror(errno)));
    (void)close(fd);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  size = (size_t)st.st_size;
  PetscCall(PetscMalloc1(size + 1, text));
  got          = fread(*text, 1, size, fp);
  (*text)[got] = 0;
  (void)fclose(fp);
  if (got != size) {
    PetscCall(PetscSNPrintf(msg, len, "Cannot read mesh file %s: short read (%zu of %zu bytes)", path, got, size));
    PetscCall(PetscFree(*text));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (strlen(*text) != got) {
    PetscCall(PetscSNPrintf(msg, len, "Mesh file %s contains NUL bytes: it is not a text file", path));
    PetscCall(PetscFree(*text));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  *ok = PETSC_TRUE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

ErmIntStatus ErmParseInt(const char s[], const char **end, PetscInt *v)
{
  const char *c = s;
  char       *e;
  long long   l;

  if (*c == '+' || *c == '-') c++;
  if (!isdigit((unsigned char)*c)) {
    *end = s;
    return ERM_INT_NONE;
  }
  errno = 0;
  l     = strtoll(s, &e, 10);
  *end  = e;
  if (errno == ERANGE || l > PETSC_MAX_INT || l < -PETSC_MAX_INT) return ERM_INT_RANGE; /* symmetric: |v| is safe */
  *v = (PetscInt)l;
  return ERM_INT_OK;
}

PetscErrorCode ErmRaiseFromRoot(MPI_Comm comm, PetscBool failed, const char msg[])
{
  int  flag = failed ? 1 : 0;
  char buf[ERM_IO_MSG_LEN];

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Bcast(&flag, 1, MPI_INT, 0, comm));
  if (!flag) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscStrncpy(buf, msg ? msg : "", sizeof(buf)));
  PetscCallMPI(MPI_Bcast(buf, sizeof(buf), MPI_CHAR, 0, comm));
  SETERRQ(comm, PETSC_ERR_FILE_UNEXPECTED, "%s", buf);
}

PetscErrorCode ErmMeshBuildFromRoot(MPI_Comm comm, const char path[], PetscInt nv, const PetscReal x[], const PetscBool fixed[], PetscInt nf, const PetscInt fv[], const ErmOffset foff[], PetscReal L[3], PetscBool periodic[3], ErmMesh *mesh)
{
  PetscMPIInt    rank;
  PetscErrorCode ierr;
  int            per[3];
  const char    *text;
  char          *specific = NULL, msg[ERM_IO_MSG_LEN];

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  for (int d = 0; d < 3; d++) per[d] = periodic[d] ? 1 : 0;
  PetscCallMPI(MPI_Bcast(L, 3, MPIU_REAL, 0, comm));
  PetscCallMPI(MPI_Bcast(per, 3, MPI_INT, 0, comm));
  for (int d = 0; d < 3; d++) periodic[d] = per[d] ? PETSC_TRUE : PETSC_FALSE;
  if (rank) nv = nf = 0;
  /* the set-up's verdict (collective) is raised again naming the file, as one message */
  PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
  ierr = ErmMeshCreateFromArrays(comm, L, periodic, nv, x, fixed, nf, fv, foff, 0, NULL, NULL, mesh);
  PetscCall(PetscPopErrorHandler());
  if (!ierr) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscErrorMessage(ierr, &text, &specific));
  PetscCall(PetscSNPrintf(msg, sizeof(msg), "%s: %s", path, specific && specific[0] ? specific : text));
  /* a surface the file describes badly is a bad file (PETSc's "corrupt argument" means memory) */
  SETERRQ(comm, ierr == PETSC_ERR_MEM ? ierr : PETSC_ERR_FILE_UNEXPECTED, "%s", msg);
}

PetscErrorCode ErmMeshSaveWhole(ErmMesh m, const char path[], PetscErrorCode (*save)(ErmMesh, const char[]))
{
  PetscFunctionBeginUser;
  if (m->distributed) {
    ErmMesh whole;
    PetscCall(ErmMeshGather(m, &whole));
    PetscCall(save(whole, path));
    PetscCall(ErmMeshDestroy(&whole));
  } else PetscCall(save(m, path));
  PetscFunctionReturn(PETSC_SUCCESS);
}

void ErmFileLineMessage(char msg[], size_t len, const char path[], int line, const char fmt[], va_list ap)
{
  int n = snprintf(msg, len, "%s:%d: ", path, line);

  if (n >= 0 && (size_t)n < len) (void)vsnprintf(msg + n, len - (size_t)n, fmt, ap);
}

PetscErrorCode ErmMeshCheckOnRoot(ErmMesh m, const char what[])
{
  PetscMPIInt rank;
  int         ok;

  PetscFunctionBeginUser;
  PetscCheck(m->setup, m->comm, PETSC_ERR_ARG_WRONGSTATE, "Call ErmMeshSetUp before writing a %s file", what);
  PetscCallMPI(MPI_Comm_rank(m->comm, &rank));
  ok = rank ? 1 : (m->nv == m->nv_global && m->nf == m->nf_global && m->ns == m->ns_global);
  PetscCallMPI(MPI_Bcast(&ok, 1, MPI_INT, 0, m->comm));
  PetscCheck(ok, m->comm, PETSC_ERR_SUP, "Writing a %s file needs the whole mesh on rank 0; this mesh is distributed", what);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshLoad(MPI_Comm comm, const char name[], ErmMesh *mesh)
{
  PetscFunctionBeginUser;
  switch (ErmFileFormatFromName(name)) {
  case ERM_FORMAT_FE:
    PetscCall(ErmMeshLoadFE(comm, name, mesh));
    break;
  case ERM_FORMAT_OFF:
    PetscCall(ErmMeshLoadOFF(comm, name, mesh));
    break;
  case ERM_FORMAT_HDF5:
    PetscCall(ErmMeshLoadHDF5(comm, name, mesh, NULL));
    break;
  default:
    SETERRQ(comm, PETSC_ERR_ARG_WRONG, "Cannot read mesh file %s: the extension must be .fe, .off or .h5", name);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSave(ErmMesh mesh, const char name[])
{
  PetscFunctionBeginUser;
  switch (ErmFileFormatFromName(name)) {
  case ERM_FORMAT_FE:
    PetscCall(ErmMeshSaveFE(mesh, name));
    break;
  case ERM_FORMAT_OFF:
    PetscCall(ErmMeshSaveOFF(mesh, name));
    break;
  case ERM_FORMAT_VTU:
    PetscCall(ErmMeshSaveVTU(mesh, name, 0, NULL));
    break;
  case ERM_FORMAT_HDF5:
    PetscCall(ErmMeshSaveHDF5(mesh, name, NULL));
    break;
  default:
    SETERRQ(mesh->comm, PETSC_ERR_ARG_WRONG, "Cannot write mesh file %s: the extension must be .fe, .off, .vtu or .h5", name);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}
