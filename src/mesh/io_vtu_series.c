/* A ParaView time series: one VTU per step in a folder, and a .pvd collection listing them.

   The collection is rewritten (atomically, src/sys/atomic.c) after every step, so a run stopped at
   any moment leaves a valid series of the steps it finished. The VTUs are ErmMeshSaveVTU's. */
#include <ermorph/private/meshimpl.h>
#include <errno.h>
#include <sys/stat.h>
#include <unistd.h>

typedef struct {
  PetscReal time;
  char      file[64]; /* relative to the folder */
} ErmVTUSeriesEntry;

struct _p_ErmVTUSeries {
  MPI_Comm           comm;
  char               dir[PETSC_MAX_PATH_LEN], pvd[PETSC_MAX_PATH_LEN + 16];
  PetscInt           n, alloc;
  ErmVTUSeriesEntry *entries;
};

/* mkdir -p dir on rank 0; 0, or the errno that stopped it (ENOTDIR: it is a file). */
static int ErmMakeDir(const char dir[])
{
  char        probe[PETSC_MAX_PATH_LEN + 4];
  struct stat st;

  if (snprintf(probe, sizeof(probe), "%s/x", dir) >= (int)sizeof(probe)) return ENAMETOOLONG;
  if (ErmMakeParentDirs(probe)) return errno ? errno : EACCES;
  if (stat(dir, &st)) return errno;
  if (!S_ISDIR(st.st_mode)) return ENOTDIR;
  if (access(dir, W_OK | X_OK)) return errno;
  return 0;
}

PetscErrorCode ErmVTUSeriesCreate(MPI_Comm comm, const char dir[], const char name[], ErmVTUSeries *series)
{
  ErmVTUSeries s;
  PetscMPIInt  rank;
  int          err = 0;

  PetscFunctionBeginUser;
  PetscCheck(dir && dir[0], comm, PETSC_ERR_ARG_WRONG, "A VTU series needs a folder name");
  PetscCheck(strlen(dir) < sizeof(s->dir), comm, PETSC_ERR_ARG_WRONG, "The VTU series folder name %s is too long", dir);
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) err = ErmMakeDir(dir);
  PetscCallMPI(MPI_Bcast(&err, 1, MPI_INT, 0, comm));
  PetscCheck(!err, comm, PETSC_ERR_FILE_OPEN, "Cannot write the VTU series into %s: %s", dir, err == ENOTDIR ? "it (or a folder on its path) is a file" : strerror(err));
  PetscCall(PetscNew(&s));
  s->comm = comm;
  PetscCall(PetscStrncpy(s->dir, dir, sizeof(s->dir)));
  PetscCall(PetscSNPrintf(s->pvd, sizeof(s->pvd), "%s/%s.pvd", dir, name));
  *series = s;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmVTUSeriesGetCollection(ErmVTUSeries s, const char **pvd)
{
  PetscFunctionBeginUser;
  *pvd = s->pvd;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmVTUSeriesWriteCollection(ErmVTUSeries s)
{
  PetscMPIInt rank;
  FILE       *fp;
  char        tmp[PETSC_MAX_PATH_LEN + 64];

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(s->comm, &rank));
  PetscCall(ErmAtomicFileOpen(s->comm, s->pvd, &fp, tmp, sizeof(tmp)));
  if (rank == 0) {
    fprintf(fp, "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n");
    for (PetscInt i = 0; i < s->n; i++) fprintf(fp, "    <DataSet timestep=\"%.17g\" group=\"\" part=\"0\" file=\"%s\"/>\n", (double)s->entries[i].time, s->entries[i].file);
    fprintf(fp, "  </Collection>\n</VTKFile>\n");
  }
  PetscCall(ErmAtomicFileCommit(s->comm, fp, tmp, s->pvd));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Collective. file: a plain name (letters, digits, "_-.") for the VTU inside the folder. */
PetscErrorCode ErmVTUSeriesAppend(ErmVTUSeries s, ErmMesh m, PetscReal time, const char file[], PetscInt ntags, const char *const tagnames[], const PetscInt tags[])
{
  char path[PETSC_MAX_PATH_LEN + 80];

  PetscFunctionBeginUser;
  PetscCheck(strlen(file) < sizeof(s->entries[0].file) && !strpbrk(file, "/\"<>&"), s->comm, PETSC_ERR_ARG_WRONG, "VTU series step name %s: a plain file name of at most 63 characters", file);
  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/%s", s->dir, file));
  PetscCall(ErmMeshSaveVTUTagged(m, path, 0, NULL, ntags, tagnames, tags));
  if (s->n == s->alloc) {
    s->alloc = PetscMax(16, 2 * s->alloc);
    PetscCall(PetscRealloc(s->alloc * sizeof(*s->entries), &s->entries));
  }
  s->entries[s->n].time = time;
  PetscCall(PetscStrncpy(s->entries[s->n].file, file, sizeof(s->entries[s->n].file)));
  s->n++;
  PetscCall(ErmVTUSeriesWriteCollection(s));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmVTUSeriesDestroy(ErmVTUSeries *s)
{
  PetscFunctionBeginUser;
  if (!*s) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscFree((*s)->entries));
  PetscCall(PetscFree(*s));
  PetscFunctionReturn(PETSC_SUCCESS);
}
