/* HDF5 checkpoints through PETSc's HDF5 viewer: global arrays in global vertex order, so a file
   written on N ranks loads on M ranks. Layout (format version 1), see docs/mesh.md:

     /                attributes ermorph_format = "ermorph checkpoint", ermorph_format_version,
                      ermorph_version, params
     /mesh            attributes vertices, faces, segments (global counts), cell_length_{x,y,z},
                      periodic_{x,y,z}, has_target_volume, target_volume, content_volume
                      (1: Surface Evolver's z dx dy volume of an open body; absent: 0)
     /mesh/coordinates      float64 [nv][3]
     /mesh/vertex_fixed     int     [nv]      1 if the vertex is fixed
     /mesh/faces            int     [nf][3]   global vertex numbers from 0, counter-clockwise
     /mesh/face_offsets     int     [nf][9]   lattice offset of each corner
     /mesh/segments         int     [ns][2]
     /mesh/segment_offsets  int     [ns][6]
     /mesh/vertex_bodies    int     [nv][2]   bodies behind / in front of the vertex's surface, -1;
                                              with attributes bodies (count), body_<b>_volume and
                                              body_<b>_has_volume (b from 1); absent: no bodies
     /mesh/vertex_wires     int     [nv]      the boundary wire of each vertex (from 0), -1: none
     /mesh/vertex_wire_params float64 [nv]   its parameter on that wire; with attributes wires
                                              (count) and wire_<w>_x<d> (w, d from 1), the wire's
                                              formulas in p1 (ErmWiresGetFormula); absent: no wires

   Empty arrays are not written (HDF5 cannot chunk a zero-length dataset); the counts say so. */
#include "ioimpl.h"
#include <errno.h>
#include <fcntl.h>
#include <unistd.h>

#include <petscviewerhdf5.h>
#include <petsclayouthdf5.h> /* PetscViewerHDF5ReadSizes */

#define ERM_CHECKPOINT_FORMAT  "ermorph checkpoint"
#define ERM_CHECKPOINT_VERSION 1
/* HDF5 keeps attributes in the object header, limited to 64 KiB in the default file format. */
#define ERM_CHECKPOINT_PARAMS_MAX 60000

static const char *const ErmAxisName[3] = {"x", "y", "z"};

/* ------------------------------------------------------------------ writing */

/* An integer array as an IS dataset; each rank contributes n entries, in rank order. */
static PetscErrorCode ErmH5WriteInts(PetscViewer viewer, MPI_Comm comm, const char name[], PetscInt n, PetscInt bs, const PetscInt vals[])
{
  IS is;

  PetscFunctionBeginUser;
  PetscCall(ISCreateGeneral(comm, n, vals, PETSC_COPY_VALUES, &is));
  PetscCall(ISSetBlockSize(is, bs));
  PetscCall(PetscObjectSetName((PetscObject)is, name));
  PetscCall(ISView(is, viewer));
  PetscCall(ISDestroy(&is));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmH5WriteOffsets(PetscViewer viewer, MPI_Comm comm, const char name[], PetscInt n, PetscInt bs, const ErmOffset off[])
{
  PetscInt *tmp;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(n, &tmp));
  for (PetscInt i = 0; i < n; i++) tmp[i] = off[i];
  PetscCall(ErmH5WriteInts(viewer, comm, name, n, bs, tmp));
  PetscCall(PetscFree(tmp));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Each vertex's wire and parameter, and the wires' formulas (a wire given as a function alone
   cannot be stored: refused). */
static PetscErrorCode ErmH5WriteVertexWires(PetscViewer viewer, ErmMesh m)
{
  PetscInt    *vw, n;
  Vec          P;
  PetscScalar *p;

  PetscFunctionBeginUser;
  PetscCall(ErmWiresGetSize(m->wires, &n));
  for (PetscInt i = 0; i < 3 * n; i++) {
    const char *f;
    char        name[64];
    PetscCall(ErmWiresGetFormula(m->wires, i / 3, i % 3, &f));
    PetscCheck(f, m->comm, PETSC_ERR_SUP, "Cannot checkpoint this mesh: its boundary wires were given as functions, not formulas");
    PetscCall(PetscSNPrintf(name, sizeof(name), "wire_%" PetscInt_FMT "_x%d", i / 3 + 1, (int)(i % 3) + 1));
    PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/mesh", name, PETSC_STRING, f));
  }
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/mesh", "wires", PETSC_INT, &n));
  PetscCall(PetscMalloc1(m->nv_owned + 1, &vw));
  PetscCall(VecCreateMPI(m->comm, m->nv_owned, PETSC_DETERMINE, &P));
  PetscCall(VecGetArray(P, &p));
  for (PetscInt v = 0; v < m->nv_owned; v++) {
    vw[v] = m->vtag ? m->vtag[v].wire : -1;
    p[v]  = m->vtag ? m->vtag[v].param : 0;
  }
  PetscCall(VecRestoreArray(P, &p));
  PetscCall(ErmH5WriteInts(viewer, m->comm, "vertex_wires", m->nv_owned, 1, vw));
  PetscCall(PetscObjectSetName((PetscObject)P, "vertex_wire_params"));
  PetscCall(VecView(P, viewer));
  PetscCall(VecDestroy(&P));
  PetscCall(PetscFree(vw));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmMeshWriteHDF5Contents(ErmMesh m, PetscViewer viewer, const char params[])
{
  PetscInt  version = ERM_CHECKPOINT_VERSION, has_tv = m->has_target_volume ? 1 : 0;
  PetscReal tv = m->target_volume;
  size_t    plen;

  PetscFunctionBeginUser;
  PetscCall(PetscViewerHDF5PushGroup(viewer, "/mesh"));
  if (m->nv_global) {
    PetscInt *fixed;
    /* SetUp names X "coordinates"; the loader looks for that name */
    PetscCall(PetscObjectSetName((PetscObject)m->X, "coordinates"));
    PetscCall(VecView(m->X, viewer));
    PetscCall(PetscMalloc1(m->nv_owned, &fixed));
    for (PetscInt v = 0; v < m->nv_owned; v++) fixed[v] = (m->vflags[v] & ERM_VERTEX_FIXED) ? 1 : 0;
    PetscCall(ErmH5WriteInts(viewer, m->comm, "vertex_fixed", m->nv_owned, 1, fixed));
    PetscCall(PetscFree(fixed));
    if (m->nbodies) {
      PetscInt *vb;
      PetscCall(PetscMalloc1(2 * m->nv_owned + 1, &vb));
      for (PetscInt v = 0; v < m->nv_owned; v++)
        for (int k = 0; k < 2; k++) vb[2 * v + k] = m->vtag ? m->vtag[v].body[k] : -1;
      PetscCall(ErmH5WriteInts(viewer, m->comm, "vertex_bodies", 2 * m->nv_owned, 2, vb));
      PetscCall(PetscFree(vb));
    }
    if (m->wires) PetscCall(ErmH5WriteVertexWires(viewer, m));
  }
  if (m->nf_global) {
    PetscInt *gfv;
    /* local -> global vertex numbers, so the file does not depend on the partition */
    PetscCall(PetscMalloc1(3 * m->nf_owned, &gfv));
    PetscCall(ISLocalToGlobalMappingApplyBlock(m->ltog, 3 * m->nf_owned, m->fv, gfv));
    PetscCall(ErmH5WriteInts(viewer, m->comm, "faces", 3 * m->nf_owned, 3, gfv));
    PetscCall(PetscFree(gfv));
    PetscCall(ErmH5WriteOffsets(viewer, m->comm, "face_offsets", 9 * m->nf_owned, 9, m->foff));
  }
  if (m->ns_global) {
    PetscInt *gsv;
    PetscCall(PetscMalloc1(2 * m->ns_owned, &gsv));
    PetscCall(ISLocalToGlobalMappingApplyBlock(m->ltog, 2 * m->ns_owned, m->sv, gsv));
    PetscCall(ErmH5WriteInts(viewer, m->comm, "segments", 2 * m->ns_owned, 2, gsv));
    PetscCall(PetscFree(gsv));
    PetscCall(ErmH5WriteOffsets(viewer, m->comm, "segment_offsets", 6 * m->ns_owned, 6, m->soff));
  }
  PetscCall(PetscViewerHDF5PopGroup(viewer));

  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/mesh", "vertices", PETSC_INT, &m->nv_global));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/mesh", "faces", PETSC_INT, &m->nf_global));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/mesh", "segments", PETSC_INT, &m->ns_global));
  for (int d = 0; d < 3; d++) {
    char     name[32];
    PetscInt p = m->periodic[d] ? 1 : 0;
    PetscCall(PetscSNPrintf(name, sizeof(name), "cell_length_%s", ErmAxisName[d]));
    PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/mesh", name, PETSC_REAL, &m->L[d]));
    PetscCall(PetscSNPrintf(name, sizeof(name), "periodic_%s", ErmAxisName[d]));
    PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/mesh", name, PETSC_INT, &p));
  }
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/mesh", "has_target_volume", PETSC_INT, &has_tv));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/mesh", "target_volume", PETSC_REAL, &tv));
  if (m->content_volume) {
    PetscInt one = 1; /* absent: the divergence volume (older checkpoints) */
    PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/mesh", "content_volume", PETSC_INT, &one));
  }
  if (m->nbodies && m->nv_global) {
    PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/mesh", "bodies", PETSC_INT, &m->nbodies));
    for (PetscInt b = 0; b < m->nbodies; b++) {
      char     name[64];
      PetscInt h = m->body_has_volume[b] ? 1 : 0;
      PetscCall(PetscSNPrintf(name, sizeof(name), "body_%" PetscInt_FMT "_volume", b + 1));
      PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/mesh", name, PETSC_REAL, &m->body_volume[b]));
      PetscCall(PetscSNPrintf(name, sizeof(name), "body_%" PetscInt_FMT "_has_volume", b + 1));
      PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/mesh", name, PETSC_INT, &h));
    }
  }

  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/", "ermorph_format", PETSC_STRING, ERM_CHECKPOINT_FORMAT));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/", "ermorph_format_version", PETSC_INT, &version));
#if defined(ERM_VERSION)
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/", "ermorph_version", PETSC_STRING, ERM_VERSION));
#endif
  /* the parameter string goes last: it is the one write that can be refused for its size */
  PetscCall(PetscStrlen(params, &plen));
  PetscCheck(plen <= ERM_CHECKPOINT_PARAMS_MAX, m->comm, PETSC_ERR_ARG_SIZ, "The parameter string to store in the checkpoint has %zu characters; at most %d fit in an HDF5 attribute", plen, ERM_CHECKPOINT_PARAMS_MAX);
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/", "params", PETSC_STRING, params));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* /run: the relaxation's state (ErmRelaxState), as attributes */
static PetscErrorCode ErmH5WriteRelaxState(PetscViewer viewer, const ErmRelaxState *st)
{
  PetscInt has = st->has_target_volume ? 1 : 0;

  PetscFunctionBeginUser;
  PetscCall(PetscViewerHDF5WriteGroup(viewer, "/run"));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/run", "level", PETSC_INT, &st->level));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/run", "refine_levels", PETSC_INT, &st->refine_levels));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/run", "cycles", PETSC_INT, &st->cycles));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/run", "energy_level", PETSC_REAL, &st->energy_level));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/run", "has_target_volume", PETSC_INT, &has));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/run", "target_volume", PETSC_REAL, &st->target_volume));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Open, write and close; the viewer is closed on failure too, so the caller can remove the file. */
static PetscErrorCode ErmMeshWriteHDF5File(ErmMesh m, const char tmp[], const char params[], const ErmRelaxState *state)
{
  PetscViewer    viewer;
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  PetscCall(PetscViewerHDF5Open(m->comm, tmp, FILE_MODE_WRITE, &viewer));
  ierr = ErmMeshWriteHDF5Contents(m, viewer, params);
  if (!ierr && state) ierr = ErmH5WriteRelaxState(viewer, state);
  PetscCall(PetscViewerDestroy(&viewer));
  PetscCall(ierr);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* HDF5 seeks in its file, so it cannot write through to a device or pipe: refuse those by name. */
static PetscErrorCode ErmMeshCheckpointTarget(MPI_Comm comm, const char path[], char real[], size_t len)
{
  ErmOutputKind kind;

  PetscFunctionBeginUser;
  PetscCall(ErmOutputResolve(comm, path, real, len, &kind));
  PetscCheck(kind == ERM_OUTPUT_REGULAR, comm, PETSC_ERR_FILE_OPEN, "Cannot write the checkpoint to %s: it is a device, pipe or socket, and an HDF5 checkpoint needs a regular file", path);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSaveHDF5(ErmMesh m, const char path[], const char params[])
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshSaveHDF5WithState(m, path, params, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSaveHDF5WithState(ErmMesh m, const char path[], const char params[], const ErmRelaxState *state)
{
  PetscMPIInt    rank;
  int            pid = (int)getpid(), ok = 1, failed, anyfailed;
  char           tmp[PETSC_MAX_PATH_LEN + 32], real[PETSC_MAX_PATH_LEN];
  char          *pbuf;
  PetscInt       plen = 0;
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  PetscCheck(m->setup, m->comm, PETSC_ERR_ARG_WRONGSTATE, "Call ErmMeshSetUp before saving a checkpoint");
  PetscCallMPI(MPI_Comm_rank(m->comm, &rank));
  PetscCall(ErmMeshCheckpointTarget(m->comm, path, real, sizeof(real)));
  path = real;
  /* every rank writes into the same temporary file: use rank 0's name */
  PetscCallMPI(MPI_Bcast(&pid, 1, MPI_INT, 0, m->comm));
  PetscCall(PetscSNPrintf(tmp, sizeof(tmp), "%s.tmp.%d", path, pid));
  /* HDF5 attributes must be written identically by all ranks: rank 0's parameters win */
  if (rank == 0 && params) {
    size_t len;
    PetscCall(PetscStrlen(params, &len));
    plen = (PetscInt)len;
  }
  PetscCallMPI(MPI_Bcast(&plen, 1, MPIU_INT, 0, m->comm));
  PetscCall(PetscCalloc1(plen + 1, &pbuf));
  if (rank == 0 && plen) PetscCall(PetscArraycpy(pbuf, params, plen));
  PetscCallMPI(MPI_Bcast(pbuf, (PetscMPIInt)plen, MPI_CHAR, 0, m->comm));

  /* Create the temporary file ourselves first: a clear message for a missing or read-only folder */
  if (rank == 0) {
    int fd;
    (void)ErmMakeParentDirs(path);
    fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0666);
    ok     = fd >= 0;
    if (ok) ok = close(fd) == 0;
  }
  PetscCallMPI(MPI_Bcast(&ok, 1, MPI_INT, 0, m->comm));
  if (!ok) PetscCall(PetscFree(pbuf));
  PetscCheck(ok, m->comm, PETSC_ERR_FILE_OPEN, "Cannot write checkpoint %s (temporary %s): check that its folder can be created and is writable", path, tmp);

  ierr   = ErmMeshWriteHDF5File(m, tmp, pbuf, state);
  failed = ierr != PETSC_SUCCESS;
  PetscCall(PetscFree(pbuf));
  PetscCall(MPIU_Allreduce(&failed, &anyfailed, 1, MPI_INT, MPI_MAX, m->comm));
  if (rank == 0) {
    ok = !anyfailed;
    if (ok) {
      /* flush to disk before the rename makes the file visible under its real name */
      int fd = open(tmp, O_RDONLY);
      ok     = fd >= 0 && fsync(fd) == 0;
      if (fd >= 0) ok = (close(fd) == 0) && ok;
    }
    if (ok) ok = rename(tmp, path) == 0;
    if (!ok) (void)unlink(tmp);
  }
  PetscCallMPI(MPI_Bcast(&ok, 1, MPI_INT, 0, m->comm));
  PetscCall(ierr);
  PetscCheck(!anyfailed, m->comm, PETSC_ERR_FILE_WRITE, "Writing checkpoint %s failed on another rank; no partial file was left", path);
  PetscCheck(ok, m->comm, PETSC_ERR_FILE_WRITE, "Writing checkpoint %s failed (disk full?); no partial file was left", path);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ reading */

/* Read an integer dataset written by ErmH5WriteInts into nlocal entries on this rank. */
static PetscErrorCode ErmH5ReadInts(PetscViewer viewer, MPI_Comm comm, const char name[], PetscInt nlocal, PetscInt nglobal, PetscInt bs, PetscInt **vals)
{
  IS              is;
  PetscLayout     map;
  const PetscInt *idx;
  PetscInt        n;
  PetscErrorCode  ierr;

  PetscFunctionBeginUser;
  PetscCall(PetscLayoutCreate(comm, &map));
  PetscCall(PetscLayoutSetLocalSize(map, nlocal));
  PetscCall(PetscLayoutSetSize(map, nglobal));
  PetscCall(PetscLayoutSetBlockSize(map, bs));
  PetscCall(ISCreate(comm, &is));
  PetscCall(PetscObjectSetName((PetscObject)is, name));
  PetscCall(ISSetLayout(is, map));
  PetscCall(PetscLayoutDestroy(&map));
  ierr = ISLoad(is, viewer);
  if (ierr) PetscCall(ISDestroy(&is));
  PetscCall(ierr);
  PetscCall(ISGetLocalSize(is, &n));
  if (n != nlocal) PetscCall(ISDestroy(&is));
  PetscCheck(n == nlocal, PETSC_COMM_SELF, PETSC_ERR_FILE_UNEXPECTED, "Checkpoint dataset %s has %" PetscInt_FMT " entries here, expected %" PetscInt_FMT, name, n, nlocal);
  PetscCall(PetscMalloc1(nlocal, vals));
  PetscCall(ISGetIndices(is, &idx));
  if (nlocal) PetscCall(PetscArraycpy(*vals, idx, nlocal));
  PetscCall(ISRestoreIndices(is, &idx));
  PetscCall(ISDestroy(&is));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmH5ReadOffsets(PetscViewer viewer, MPI_Comm comm, const char path[], const char name[], PetscInt nlocal, PetscInt nglobal, PetscInt bs, ErmOffset **off)
{
  PetscInt *tmp;
  PetscBool bad = PETSC_FALSE, anybad;

  PetscFunctionBeginUser;
  PetscCall(ErmH5ReadInts(viewer, comm, name, nlocal, nglobal, bs, &tmp));
  PetscCall(PetscMalloc1(nlocal, off));
  for (PetscInt i = 0; i < nlocal; i++) {
    if (tmp[i] < INT8_MIN || tmp[i] > INT8_MAX) bad = PETSC_TRUE;
    (*off)[i] = (ErmOffset)tmp[i];
  }
  PetscCall(PetscFree(tmp));
  PetscCall(MPIU_Allreduce(&bad, &anybad, 1, MPIU_BOOL, MPI_LOR, comm));
  if (anybad) PetscCall(PetscFree(*off));
  PetscCheck(!anybad, comm, PETSC_ERR_FILE_UNEXPECTED, "Checkpoint %s is corrupt: %s holds a lattice offset outside -128..127", path, name);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmH5ReadInt(PetscViewer viewer, const char path[], const char parent[], const char name[], PetscInt *value)
{
  PetscBool has;

  PetscFunctionBeginUser;
  PetscCall(PetscViewerHDF5HasAttribute(viewer, parent, name, &has));
  PetscCheck(has, PetscObjectComm((PetscObject)viewer), PETSC_ERR_FILE_UNEXPECTED, "Checkpoint %s is incomplete: attribute %s of %s is missing", path, name, parent);
  {
    /* read 64 bits so that a larger number is refused as it is, not clipped to 32 bits */
    long v;
    PetscCall(PetscViewerHDF5ReadAttribute(viewer, parent, name, PETSC_LONG, NULL, &v));
    PetscCheck(v >= -PETSC_MAX_INT && v <= PETSC_MAX_INT, PetscObjectComm((PetscObject)viewer), PETSC_ERR_FILE_UNEXPECTED, "Checkpoint %s is corrupt: attribute %s of %s is %ld, out of range for this build's integers (at most %d)", path, name, parent, v, PETSC_MAX_INT);
    *value = (PetscInt)v;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A dataset of the current group must hold n entries before anything of that size is allocated. */
static PetscErrorCode ErmH5CheckSize(PetscViewer viewer, const char path[], const char name[], PetscInt n)
{
  MPI_Comm  comm = PetscObjectComm((PetscObject)viewer);
  PetscBool has;
  PetscInt  bs, N;

  PetscFunctionBeginUser;
  PetscCall(PetscViewerHDF5HasDataset(viewer, name, &has));
  PetscCheck(has, comm, PETSC_ERR_FILE_UNEXPECTED, "Checkpoint %s is incomplete: dataset /mesh/%s is missing", path, name);
  PetscCall(PetscViewerHDF5ReadSizes(viewer, name, &bs, &N));
  PetscCheck(N == n, comm, PETSC_ERR_FILE_UNEXPECTED, "Checkpoint %s is corrupt: dataset /mesh/%s holds %" PetscInt_FMT " entries where the counts in /mesh need %" PetscInt_FMT, path, name, N, n);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmH5ReadReal(PetscViewer viewer, const char path[], const char parent[], const char name[], PetscReal *value)
{
  PetscBool has;

  PetscFunctionBeginUser;
  PetscCall(PetscViewerHDF5HasAttribute(viewer, parent, name, &has));
  PetscCheck(has, PetscObjectComm((PetscObject)viewer), PETSC_ERR_FILE_UNEXPECTED, "Checkpoint %s is incomplete: attribute %s of %s is missing", path, name, parent);
  PetscCall(PetscViewerHDF5ReadAttribute(viewer, parent, name, PETSC_REAL, NULL, value));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The mesh arrays of a checkpoint (meaningful on rank 0), freed together on any failure. */
typedef struct {
  PetscReal *xyz;
  PetscBool *fixed;
  PetscInt  *fv, *sv;
  ErmOffset *foff, *soff;
} ErmH5Arrays;

static PetscErrorCode ErmH5ArraysFree(ErmH5Arrays *A)
{
  PetscFunctionBeginUser;
  PetscCall(ErmFreeArrays(&A->xyz, &A->fixed, &A->fv, &A->foff, &A->sv, &A->soff, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A real dataset (a Vec) into nlocal entries on this rank. */
static PetscErrorCode ErmH5ReadReals(PetscViewer viewer, MPI_Comm comm, const char name[], PetscInt nlocal, PetscInt nglobal, PetscInt bs, PetscReal **vals)
{
  Vec                X;
  const PetscScalar *x;
  PetscErrorCode     ierr;

  PetscFunctionBeginUser;
  PetscCall(VecCreate(comm, &X));
  PetscCall(VecSetSizes(X, nlocal, nglobal));
  PetscCall(VecSetBlockSize(X, bs));
  PetscCall(VecSetType(X, VECSTANDARD));
  PetscCall(PetscObjectSetName((PetscObject)X, name));
  ierr = VecLoad(X, viewer);
  if (ierr) PetscCall(VecDestroy(&X));
  PetscCall(ierr);
  PetscCall(PetscMalloc1(nlocal + 1, vals));
  PetscCall(VecGetArrayRead(X, &x));
  for (PetscInt i = 0; i < nlocal; i++) (*vals)[i] = PetscRealPart(x[i]);
  PetscCall(VecRestoreArrayRead(X, &x));
  PetscCall(VecDestroy(&X));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The wires' formulas (attributes of /mesh), NULL when the checkpoint has none. */
static PetscErrorCode ErmH5ReadWires(PetscViewer viewer, MPI_Comm comm, const char path[], ErmWires *wires)
{
  PetscBool has;
  PetscInt  n;
  char    **text;

  PetscFunctionBeginUser;
  *wires = NULL;
  PetscCall(PetscViewerHDF5HasAttribute(viewer, "/mesh", "wires", &has));
  if (!has) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmH5ReadInt(viewer, path, "/mesh", "wires", &n));
  PetscCheck(n > 0 && n <= 1000000, comm, PETSC_ERR_FILE_UNEXPECTED, "Checkpoint %s is corrupt: %" PetscInt_FMT " wires", path, n);
  PetscCall(PetscCalloc1(3 * n, &text));
  for (PetscInt i = 0; i < 3 * n; i++) {
    char name[64];
    PetscCall(PetscSNPrintf(name, sizeof(name), "wire_%" PetscInt_FMT "_x%d", i / 3 + 1, (int)(i % 3) + 1));
    PetscCall(PetscViewerHDF5HasAttribute(viewer, "/mesh", name, &has));
    PetscCheck(has, comm, PETSC_ERR_FILE_UNEXPECTED, "Checkpoint %s is corrupt: it has %" PetscInt_FMT " wires but no attribute %s", path, n, name);
    PetscCall(PetscViewerHDF5ReadAttribute(viewer, "/mesh", name, PETSC_STRING, NULL, &text[i]));
  }
  PetscCall(ErmWiresCreateFromFormulas(comm, n, (const char *const *)text, wires));
  for (PetscInt i = 0; i < 3 * n; i++) PetscCall(PetscFree(text[i]));
  PetscCall(PetscFree(text));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmH5ReadArrays(PetscViewer viewer, MPI_Comm comm, const char path[], PetscInt nv, PetscInt nf, PetscInt ns, PetscInt nvl, PetscInt nfl, PetscInt nsl, ErmH5Arrays *A)
{
  PetscInt *ifixed = NULL;

  PetscFunctionBeginUser;
  PetscCall(PetscViewerHDF5PushGroup(viewer, "/mesh"));
  if (nv) PetscCall(ErmH5CheckSize(viewer, path, "coordinates", 3 * nv));
  if (nv) PetscCall(ErmH5CheckSize(viewer, path, "vertex_fixed", nv));
  if (nf) PetscCall(ErmH5CheckSize(viewer, path, "faces", 3 * nf));
  if (nf) PetscCall(ErmH5CheckSize(viewer, path, "face_offsets", 9 * nf));
  if (ns) PetscCall(ErmH5CheckSize(viewer, path, "segments", 2 * ns));
  if (ns) PetscCall(ErmH5CheckSize(viewer, path, "segment_offsets", 6 * ns));
  if (nv) {
    PetscCall(ErmH5ReadReals(viewer, comm, "coordinates", 3 * nvl, 3 * nv, 3, &A->xyz));
    PetscCall(ErmH5ReadInts(viewer, comm, "vertex_fixed", nvl, nv, 1, &ifixed));
    PetscCall(PetscMalloc1(nvl, &A->fixed));
    for (PetscInt v = 0; v < nvl; v++) A->fixed[v] = ifixed[v] ? PETSC_TRUE : PETSC_FALSE;
    PetscCall(PetscFree(ifixed));
  }
  if (nf) {
    PetscCall(ErmH5ReadInts(viewer, comm, "faces", 3 * nfl, 3 * nf, 3, &A->fv));
    PetscCall(ErmH5ReadOffsets(viewer, comm, path, "face_offsets", 9 * nfl, 9 * nf, 9, &A->foff));
  }
  if (ns) {
    PetscCall(ErmH5ReadInts(viewer, comm, "segments", 2 * nsl, 2 * ns, 2, &A->sv));
    PetscCall(ErmH5ReadOffsets(viewer, comm, path, "segment_offsets", 6 * nsl, 6 * ns, 6, &A->soff));
  }
  PetscCall(PetscViewerHDF5PopGroup(viewer));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmMeshReadHDF5Contents(MPI_Comm comm, PetscViewer viewer, const char path[], ErmMesh *mesh, char **params)
{
  PetscMPIInt rank;
  PetscBool   has, periodic[3];
  PetscInt    version, nv, nf, ns, nvl, nfl, nsl, has_tv, nbodies = 0, content = 0;
  PetscBool   bhas[64];
  PetscReal   bvol[64];
  ErmVertexTag *tags = NULL;
  ErmWires      wires = NULL;
  ErmH5Arrays A = {0};
  PetscReal   L[3], tv;
  char       *format = NULL, msg[ERM_IO_MSG_LEN] = "";
  PetscBool   bad = PETSC_FALSE;
  ErmMesh     m = NULL;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCall(PetscViewerHDF5HasAttribute(viewer, "/", "ermorph_format", &has));
  PetscCheck(has, comm, PETSC_ERR_FILE_UNEXPECTED, "%s is an HDF5 file but not an ermorph checkpoint (it has no ermorph_format attribute)", path);
  PetscCall(PetscViewerHDF5ReadAttribute(viewer, "/", "ermorph_format", PETSC_STRING, NULL, &format));
  PetscCall(PetscStrcmp(format, ERM_CHECKPOINT_FORMAT, &has));
  PetscCall(PetscFree(format));
  PetscCheck(has, comm, PETSC_ERR_FILE_UNEXPECTED, "%s is an HDF5 file but not an ermorph checkpoint (its ermorph_format attribute is not \"%s\")", path, ERM_CHECKPOINT_FORMAT);
  PetscCall(ErmH5ReadInt(viewer, path, "/", "ermorph_format_version", &version));
  PetscCheck(version == ERM_CHECKPOINT_VERSION, comm, PETSC_ERR_FILE_UNEXPECTED, "Checkpoint %s has format version %" PetscInt_FMT "; this ermorph reads version %d only%s", path, version, ERM_CHECKPOINT_VERSION, version > ERM_CHECKPOINT_VERSION ? " (it was written by a newer ermorph)" : "");

  PetscCall(ErmH5ReadInt(viewer, path, "/mesh", "vertices", &nv));
  PetscCall(ErmH5ReadInt(viewer, path, "/mesh", "faces", &nf));
  PetscCall(ErmH5ReadInt(viewer, path, "/mesh", "segments", &ns));
  PetscCheck(nv >= 0 && nf >= 0 && ns >= 0, comm, PETSC_ERR_FILE_UNEXPECTED, "Checkpoint %s is corrupt: negative element counts", path);
  /* 9 nf offsets must be addressable */
  PetscCheck(nv <= PETSC_MAX_INT / 9 && nf <= PETSC_MAX_INT / 9 && ns <= PETSC_MAX_INT / 9, comm, PETSC_ERR_FILE_UNEXPECTED, "Checkpoint %s holds %" PetscInt_FMT " vertices, %" PetscInt_FMT " faces and %" PetscInt_FMT " segments: more than this build of ermorph can index (at most %d each)", path, nv, nf, ns, PETSC_MAX_INT / 9);
  for (int d = 0; d < 3; d++) {
    char     name[32];
    PetscInt p;
    PetscCall(PetscSNPrintf(name, sizeof(name), "cell_length_%s", ErmAxisName[d]));
    PetscCall(ErmH5ReadReal(viewer, path, "/mesh", name, &L[d]));
    PetscCall(PetscSNPrintf(name, sizeof(name), "periodic_%s", ErmAxisName[d]));
    PetscCall(ErmH5ReadInt(viewer, path, "/mesh", name, &p));
    periodic[d] = p ? PETSC_TRUE : PETSC_FALSE;
  }
  PetscCall(ErmH5ReadInt(viewer, path, "/mesh", "has_target_volume", &has_tv));
  PetscCall(ErmH5ReadReal(viewer, path, "/mesh", "target_volume", &tv));
  PetscCall(PetscViewerHDF5HasAttribute(viewer, "/mesh", "content_volume", &has));
  if (has) PetscCall(ErmH5ReadInt(viewer, path, "/mesh", "content_volume", &content));
  PetscCall(PetscViewerHDF5HasAttribute(viewer, "/mesh", "bodies", &has));
  if (has) {
    PetscCall(ErmH5ReadInt(viewer, path, "/mesh", "bodies", &nbodies));
    PetscCheck(nbodies > 0 && nbodies <= 64 && nv > 0, comm, PETSC_ERR_FILE_UNEXPECTED, "Checkpoint %s is corrupt: %" PetscInt_FMT " bodies", path, nbodies);
    for (PetscInt b = 0; b < nbodies; b++) {
      char     name[64];
      PetscInt h;
      PetscCall(PetscSNPrintf(name, sizeof(name), "body_%" PetscInt_FMT "_volume", b + 1));
      PetscCall(ErmH5ReadReal(viewer, path, "/mesh", name, &bvol[b]));
      PetscCall(PetscSNPrintf(name, sizeof(name), "body_%" PetscInt_FMT "_has_volume", b + 1));
      PetscCall(ErmH5ReadInt(viewer, path, "/mesh", name, &h));
      bhas[b] = h ? PETSC_TRUE : PETSC_FALSE;
    }
  }

  /* Rank 0 owns everything in the current layout; the partitioner redistributes later. */
  nvl = rank ? 0 : nv;
  nfl = rank ? 0 : nf;
  nsl = rank ? 0 : ns;
  {
    PetscErrorCode ierr = ErmH5ReadArrays(viewer, comm, path, nv, nf, ns, nvl, nfl, nsl, &A);
    if (ierr) PetscCall(ErmH5ArraysFree(&A));
    PetscCall(ierr);
  }
  PetscCall(ErmH5ReadWires(viewer, comm, path, &wires));
  if (nbodies || wires) {
    /* the body sides, wire and parameter of each vertex (range-checked by the mesh's setup) */
    PetscInt  *vb = NULL, *vw = NULL;
    PetscReal *vp = NULL;
    PetscCall(PetscViewerHDF5PushGroup(viewer, "/mesh"));
    if (nbodies) PetscCall(ErmH5ReadInts(viewer, comm, "vertex_bodies", 2 * nvl, 2 * nv, 2, &vb));
    if (wires) PetscCall(ErmH5ReadInts(viewer, comm, "vertex_wires", nvl, nv, 1, &vw));
    if (wires) PetscCall(ErmH5ReadReals(viewer, comm, "vertex_wire_params", nvl, nv, 1, &vp));
    PetscCall(PetscViewerHDF5PopGroup(viewer));
    PetscCall(PetscMalloc1(nvl + 1, &tags));
    for (PetscInt v = 0; v < nvl; v++) {
      tags[v].body[0] = vb ? vb[2 * v] : -1;
      tags[v].body[1] = vb ? vb[2 * v + 1] : -1;
      tags[v].wire    = vw ? vw[v] : -1;
      tags[v].param   = vp ? vp[v] : 0;
    }
    PetscCall(PetscFree(vb));
    PetscCall(PetscFree(vw));
    PetscCall(PetscFree(vp));
  }
  /* indices were read into PetscInt: HDF5 clips a larger stored number to the limit, so the range
     check also catches those; rank 0 holds the whole mesh */
  for (PetscInt i = 0; i < 3 * nfl && !bad; i++)
    if (A.fv[i] < 0 || A.fv[i] >= nv) {
      PetscCall(PetscSNPrintf(msg, sizeof(msg), "Checkpoint %s is corrupt: face %" PetscInt_FMT " refers to vertex %" PetscInt_FMT ", out of range 0..%" PetscInt_FMT "%s", path, i / 3, A.fv[i], nv - 1, A.fv[i] == PETSC_MAX_INT || A.fv[i] == PETSC_MIN_INT ? " (or a larger number, clipped to 32 bits)" : ""));
      bad = PETSC_TRUE;
    }
  for (PetscInt i = 0; i < 2 * nsl && !bad; i++)
    if (A.sv[i] < 0 || A.sv[i] >= nv) {
      PetscCall(PetscSNPrintf(msg, sizeof(msg), "Checkpoint %s is corrupt: segment %" PetscInt_FMT " refers to vertex %" PetscInt_FMT ", out of range 0..%" PetscInt_FMT "%s", path, i / 2, A.sv[i], nv - 1, A.sv[i] == PETSC_MAX_INT || A.sv[i] == PETSC_MIN_INT ? " (or a larger number, clipped to 32 bits)" : ""));
      bad = PETSC_TRUE;
    }
  PetscCallMPI(MPI_Bcast(&bad, 1, MPIU_BOOL, 0, comm));
  if (!bad) {
    PetscCall(ErmMeshCreate(comm, &m));
    PetscCall(ErmMeshSetCell(m, L, periodic));
    PetscCall(ErmMeshSetVertices(m, nvl, A.xyz, A.fixed));
    PetscCall(ErmMeshSetFaces(m, nfl, A.fv, A.foff));
    PetscCall(ErmMeshSetSegments(m, nsl, A.sv, A.soff));
    PetscCall(ErmMeshSetTargetVolume(m, has_tv ? PETSC_TRUE : PETSC_FALSE, tv));
    PetscCall(ErmMeshSetContentVolume(m, content ? PETSC_TRUE : PETSC_FALSE));
    if (nbodies) PetscCall(ErmMeshSetBodies(m, nbodies, bhas, bvol));
    if (wires) PetscCall(ErmMeshSetWires(m, wires));
    if (tags || nbodies || wires) PetscCall(ErmMeshSetVertexTags(m, rank ? NULL : tags));
  }
  PetscCall(PetscFree(tags));
  PetscCall(ErmWiresDestroy(&wires));
  PetscCall(ErmH5ArraysFree(&A));
  PetscCall(ErmRaiseFromRoot(comm, bad, msg));
  {
    /* a file that passes the format checks can still hold an invalid mesh: say so, do not leak */
    PetscErrorCode ierr = ErmMeshSetUp(m);
    if (ierr) PetscCall(ErmMeshDestroy(&m));
    PetscCall(ierr);
  }

  if (params) {
    PetscCall(PetscViewerHDF5HasAttribute(viewer, "/", "params", &has));
    if (has) PetscCall(PetscViewerHDF5ReadAttribute(viewer, "/", "params", PETSC_STRING, NULL, params));
    else PetscCall(PetscStrallocpy("", params));
  }
  *mesh = m;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* HDF5 files start with this signature at byte 0, 512, 1024, ... (after an optional user block). */
static PetscBool ErmFileIsHDF5(const char path[])
{
  static const unsigned char sig[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
  unsigned char              buf[8];
  PetscBool                  found = PETSC_FALSE;
  FILE                      *fp    = fopen(path, "rb");

  if (!fp) return PETSC_FALSE;
  for (long off = 0; off <= (1L << 20) && !found; off = off ? 2 * off : 512) {
    if (fseek(fp, off, SEEK_SET) || fread(buf, 1, 8, fp) != 8) break;
    found = memcmp(buf, sig, 8) == 0 ? PETSC_TRUE : PETSC_FALSE;
  }
  fclose(fp);
  return found;
}

/* Does the HDF5 library open the file (superblock and root group intact)? Quietly. */
static PetscBool ErmFileOpensAsHDF5(const char path[])
{
  H5E_auto2_t func;
  void       *data;
  hid_t       f;

  if (H5Eget_auto2(H5E_DEFAULT, &func, &data) < 0 || H5Eset_auto2(H5E_DEFAULT, NULL, NULL) < 0) return PETSC_FALSE;
  f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f >= 0) (void)H5Fclose(f);
  (void)H5Eset_auto2(H5E_DEFAULT, func, data);
  return f >= 0 ? PETSC_TRUE : PETSC_FALSE;
}

PetscErrorCode ErmMeshLoadHDF5(MPI_Comm comm, const char path[], ErmMesh *mesh, char **params)
{
  PetscMPIInt    rank;
  PetscBool      bad = PETSC_FALSE;
  char           msg[ERM_IO_MSG_LEN] = "";
  PetscViewer    viewer = NULL;
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  *mesh = NULL;
  if (params) *params = NULL;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    if (!ErmFileIsRegular(path, "checkpoint", msg, sizeof(msg))) bad = PETSC_TRUE;
    else if (access(path, R_OK)) {
      PetscCall(PetscSNPrintf(msg, sizeof(msg), "Cannot open checkpoint %s: %s", path, strerror(errno)));
      bad = PETSC_TRUE;
    } else if (!ErmFileIsHDF5(path)) {
      PetscCall(PetscSNPrintf(msg, sizeof(msg), "%s is not an HDF5 file, so it is not an ermorph checkpoint", path));
      bad = PETSC_TRUE;
    } else if (!ErmFileOpensAsHDF5(path)) {
      /* found here, before PETSc's viewer, which leaks itself when its open fails */
      PetscCall(PetscSNPrintf(msg, sizeof(msg), "Checkpoint %s is damaged: the HDF5 library cannot open it", path));
      bad = PETSC_TRUE;
    }
  }
  PetscCall(ErmRaiseFromRoot(comm, bad, msg));
  {
    /* a damaged file is a file error with one message: HDF5's own error stack stays quiet, and a
       library failure (a bad superblock, a truncated object) is said to be the file's */
    H5E_auto2_t hfunc;
    void       *hdata;
    const char *text;
    char       *specific = NULL;
    PetscCheck(H5Eget_auto2(H5E_DEFAULT, &hfunc, &hdata) >= 0 && H5Eset_auto2(H5E_DEFAULT, NULL, NULL) >= 0, PETSC_COMM_SELF, PETSC_ERR_LIB, "HDF5 error reporting cannot be set");
    PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
    ierr = PetscViewerHDF5Open(comm, path, FILE_MODE_READ, &viewer);
    if (!ierr) {
      ierr = ErmMeshReadHDF5Contents(comm, viewer, path, mesh, params);
      (void)PetscViewerDestroy(&viewer);
    }
    PetscCall(PetscPopErrorHandler());
    PetscCheck(H5Eset_auto2(H5E_DEFAULT, hfunc, hdata) >= 0, PETSC_COMM_SELF, PETSC_ERR_LIB, "HDF5 error reporting cannot be restored");
    if (!ierr) PetscFunctionReturn(PETSC_SUCCESS);
    PetscCall(PetscErrorMessage(ierr, &text, &specific));
    if (!specific || !specific[0]) specific = (char *)text;
    PetscCheck(ierr == PETSC_ERR_MEM || strstr(specific, path), comm, PETSC_ERR_FILE_UNEXPECTED, "Checkpoint %s is damaged: %s (%s)", path, ierr == PETSC_ERR_LIB ? "the HDF5 library cannot read it" : "it does not hold what a checkpoint holds", specific);
    SETERRQ(comm, ierr == PETSC_ERR_MEM ? ierr : PETSC_ERR_FILE_UNEXPECTED, "%s", specific);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshLoadHDF5State(MPI_Comm comm, const char path[], PetscBool *has, ErmRelaxState *st)
{
  PetscViewer viewer;
  PetscInt    hv = 0;

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(st, sizeof(*st)));
  PetscCall(PetscViewerHDF5Open(comm, path, FILE_MODE_READ, &viewer));
  PetscCall(PetscViewerHDF5HasGroup(viewer, "/run", has));
  if (*has) {
    PetscCall(ErmH5ReadInt(viewer, path, "/run", "level", &st->level));
    PetscCall(ErmH5ReadInt(viewer, path, "/run", "refine_levels", &st->refine_levels));
    PetscCall(ErmH5ReadInt(viewer, path, "/run", "cycles", &st->cycles));
    PetscCall(ErmH5ReadReal(viewer, path, "/run", "energy_level", &st->energy_level));
    PetscCall(ErmH5ReadInt(viewer, path, "/run", "has_target_volume", &hv));
    PetscCall(ErmH5ReadReal(viewer, path, "/run", "target_volume", &st->target_volume));
    st->has_target_volume = hv ? PETSC_TRUE : PETSC_FALSE;
  }
  PetscCall(PetscViewerDestroy(&viewer));
  PetscFunctionReturn(PETSC_SUCCESS);
}
