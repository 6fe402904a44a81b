/* VTK XML UnstructuredGrid (.vtu, ASCII) for ParaView.

   Periodic faces are drawn unwrapped: a point is written for every distinct (vertex, lattice
   offset) pair that a face corner or segment end uses, at x[v] + L .* offset, and the point field
   "vertex_id" says which mesh vertex it copies. Rank 0 writes; the data it needs is gathered with
   collective calls, so every rank calls this function whatever portion it holds. Vertices are
   numbered as before distribution (as ErmMeshGather and the other writers number them), so a
   parallel run writes the points and vertex_id of a serial one. */
#include <ermorph/private/meshimpl.h>

/* Per-record layouts of the gathered arrays (all PetscReal: integers < 2^53 are exact). */
enum { VREC_X = 0, VREC_H = 3, VREC_N = 4, VREC_FLAGS = 7, VREC_ID = 8, VREC_FIELDS = 9 };
enum { FREC_V = 0, FREC_OFF = 3, FREC_N = 12, FREC_AREA = 15, FREC_SIZE = 16 };
enum { SREC_V = 0, SREC_OFF = 2, SREC_LEN = 8, SREC_SIZE = 9 };

typedef struct {
  PetscInt v;
  int      o[3];
  PetscInt corner; /* index into the corner list: 3 f + k for faces, 3 nf + 2 s + k for segments */
} ErmPointKey;

static int ErmPointKeyCompare(const void *pa, const void *pb)
{
  const ErmPointKey *a = (const ErmPointKey *)pa, *b = (const ErmPointKey *)pb;

  if (a->v != b->v) return a->v < b->v ? -1 : 1;
  for (int d = 0; d < 3; d++)
    if (a->o[d] != b->o[d]) return a->o[d] < b->o[d] ? -1 : 1;
  return a->corner < b->corner ? -1 : (a->corner > b->corner);
}

/* Gather nloc records of rec reals from every rank to rank 0 (in rank order). */
static PetscErrorCode ErmGatherRecords(MPI_Comm comm, PetscInt nloc, PetscInt rec, const PetscReal *local, PetscInt *nglobal, PetscReal **global)
{
  PetscMPIInt rank, size, mycount, *counts = NULL, *displs = NULL;
  PetscInt    total = 0;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCall(PetscMPIIntCast(nloc * rec, &mycount));
  if (rank == 0) PetscCall(PetscMalloc2(size, &counts, size, &displs));
  PetscCallMPI(MPI_Gather(&mycount, 1, MPI_INT, counts, 1, MPI_INT, 0, comm));
  if (rank == 0) {
    for (PetscMPIInt r = 0; r < size; r++) {
      PetscCall(PetscMPIIntCast(total, &displs[r]));
      total += counts[r];
    }
  }
  PetscCall(PetscMalloc1(PetscMax(total, 1), global));
  PetscCallMPI(MPI_Gatherv(local, mycount, MPIU_REAL, *global, counts, displs, MPIU_REAL, 0, comm));
  if (rank == 0) PetscCall(PetscFree2(counts, displs));
  *nglobal = rec ? total / rec : 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Raise on every rank an error that rank 0 found (only rank 0 inspects the gathered data). */
static PetscErrorCode ErmVTURaise(MPI_Comm comm, const char path[], PetscBool failed, const char msg[])
{
  int  flag = failed ? 1 : 0;
  char buf[PETSC_MAX_PATH_LEN];

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Bcast(&flag, 1, MPI_INT, 0, comm));
  if (!flag) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscStrncpy(buf, msg ? msg : "", sizeof(buf)));
  PetscCallMPI(MPI_Bcast(buf, sizeof(buf), MPI_CHAR, 0, comm));
  SETERRQ(comm, PETSC_ERR_FP, "Cannot write %s: %s", path, buf);
}

static PetscBool ErmVTUNameIsValid(const char *name)
{
  if (!name || !name[0]) return PETSC_FALSE;
  for (const char *c = name; *c; c++)
    if (*c == '"' || *c == '<' || *c == '>' || *c == '&' || (unsigned char)*c < 32) return PETSC_FALSE;
  return PETSC_TRUE;
}

#define ERM_VTU_GEOMETRY (ERM_GEOM_FACE_AREAS | ERM_GEOM_FACE_NORMALS | ERM_GEOM_VERTEX_DUAL_AREAS | ERM_GEOM_VERTEX_NORMALS | ERM_GEOM_VERTEX_INTEGRATED_MEAN_CURVATURE_NORMALS | ERM_GEOM_SEGMENT_LENGTHS)

/* The numbers before distribution of n local vertices. */
static PetscErrorCode ErmVTUVertexNumbers(ErmMesh m, PetscInt n, const PetscInt local[], PetscInt out[])
{
  PetscFunctionBeginUser;
  if (m->vorig)
    for (PetscInt i = 0; i < n; i++) out[i] = m->vorig[local[i]];
  else PetscCall(ISLocalToGlobalMappingApplyBlock(m->ltog, n, local, out));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The gathered vertex records (rank order) put in the order of their numbers. */
static PetscErrorCode ErmVTUSortVertices(PetscInt nv, PetscInt nvrec, PetscReal **vrec)
{
  PetscReal *sorted;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(PetscMax(nv * nvrec, 1), &sorted));
  for (PetscInt v = 0; v < nv; v++) {
    const PetscReal *r  = &(*vrec)[v * nvrec];
    const PetscInt   id = (PetscInt)r[VREC_ID];
    PetscCheck(id >= 0 && id < nv, PETSC_COMM_SELF, PETSC_ERR_PLIB, "VTU: vertex number %" PetscInt_FMT " out of range", id);
    PetscCall(PetscArraycpy(&sorted[id * nvrec], r, nvrec));
  }
  PetscCall(PetscFree(*vrec));
  *vrec = sorted;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Pack what each owned vertex, face and segment contributes. */
static PetscErrorCode ErmVTUPackLocal(ErmMesh m, PetscInt nfields, const ErmPointField fields[], PetscInt nvrec, PetscReal **vloc, PetscReal **floc, PetscReal **sloc)
{
  const ErmGeometry *g;
  const PetscReal   *x;
  PetscInt          *gv;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshRequireGeometry(m, ERM_VTU_GEOMETRY));
  PetscCall(ErmMeshGetGeometry(m, &g));
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  PetscCall(PetscMalloc1(PetscMax(m->nv_owned * nvrec, 1), vloc));
  PetscCall(PetscMalloc1(PetscMax(m->nf_owned * FREC_SIZE, 1), floc));
  PetscCall(PetscMalloc1(PetscMax(m->ns_owned * SREC_SIZE, 1), sloc));
  for (PetscInt v = 0; v < m->nv_owned; v++) {
    PetscReal       *r = &(*vloc)[v * nvrec];
    const PetscReal *K = &g->vertexIntegratedMeanCurvatureNormals[3 * v], *n = &g->vertexNormals[3 * v];
    const PetscReal  A = g->vertexDualAreas[v], kn = K[0] * n[0] + K[1] * n[1] + K[2] * n[2];
    PetscInt         col = VREC_FIELDS;

    for (int d = 0; d < 3; d++) r[VREC_X + d] = x[3 * v + d];
    /* pointwise H = |K_i| / (2 A_i), positive where the area gradient points along the normal */
    r[VREC_H] = A > 0 ? (kn < 0 ? -1 : 1) * PetscSqrtReal(K[0] * K[0] + K[1] * K[1] + K[2] * K[2]) / (2 * A) : 0;
    for (int d = 0; d < 3; d++) r[VREC_N + d] = n[d];
    r[VREC_FLAGS] = m->vflags[v];
    r[VREC_ID]    = m->vorig ? m->vorig[v] : m->vstart + v;
    for (PetscInt i = 0; i < nfields; i++) {
      for (PetscInt c = 0; c < fields[i].ncomp; c++) r[col + c] = fields[i].values[fields[i].ncomp * v + c];
      col += fields[i].ncomp;
    }
  }
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));

  /* elements refer to vertices by their number before distribution */
  PetscCall(PetscMalloc1(PetscMax(3 * m->nf, 2 * m->ns) + 1, &gv));
  PetscCall(ErmVTUVertexNumbers(m, 3 * m->nf_owned, m->fv, gv));
  for (PetscInt f = 0; f < m->nf_owned; f++) {
    PetscReal *r = &(*floc)[f * FREC_SIZE];
    for (int k = 0; k < 3; k++) r[FREC_V + k] = gv[3 * f + k];
    for (int k = 0; k < 9; k++) r[FREC_OFF + k] = m->foff[9 * f + k];
    for (int d = 0; d < 3; d++) r[FREC_N + d] = g->faceNormals[3 * f + d];
    r[FREC_AREA] = g->faceAreas[f];
  }
  PetscCall(ErmVTUVertexNumbers(m, 2 * m->ns_owned, m->sv, gv));
  for (PetscInt s = 0; s < m->ns_owned; s++) {
    PetscReal *r = &(*sloc)[s * SREC_SIZE];
    for (int k = 0; k < 2; k++) r[SREC_V + k] = gv[2 * s + k];
    for (int k = 0; k < 6; k++) r[SREC_OFF + k] = m->soff[6 * s + k];
    r[SREC_LEN] = g->segmentLengths[s];
  }
  PetscCall(PetscFree(gv));
  PetscCall(ErmMeshReleaseGeometry(m, ERM_VTU_GEOMETRY));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The gathered mesh on rank 0, with its unwrapped points. */
typedef struct {
  PetscInt   nv, nf, ns, nvrec, npts;
  PetscReal *vrec, *frec, *srec;
  PetscInt  *pt_v;      /* npts: vertex of each point */
  int       *pt_o;      /* 3 npts: lattice offset of each point */
  PetscInt  *corner_pt; /* 3 nf + 2 ns: point of each face corner, then each segment end */
} ErmVTUData;

static PetscErrorCode ErmVTUDataFree(ErmVTUData *D)
{
  PetscFunctionBeginUser;
  PetscCall(ErmFreeArrays(&D->vrec, &D->frec, &D->srec, &D->pt_v, &D->pt_o, &D->corner_pt, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmVTUBuildPoints(ErmVTUData *D)
{
  PetscInt     ncorner = 3 * D->nf + 2 * D->ns;
  ErmPointKey *keys;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(PetscMax(ncorner, 1), &keys));
  PetscCall(PetscMalloc1(PetscMax(ncorner, 1), &D->corner_pt));
  for (PetscInt f = 0; f < D->nf; f++)
    for (int k = 0; k < 3; k++) {
      ErmPointKey *key = &keys[3 * f + k];
      key->v           = (PetscInt)D->frec[f * FREC_SIZE + FREC_V + k];
      for (int d = 0; d < 3; d++) key->o[d] = (int)D->frec[f * FREC_SIZE + FREC_OFF + 3 * k + d];
      key->corner = 3 * f + k;
    }
  for (PetscInt s = 0; s < D->ns; s++)
    for (int k = 0; k < 2; k++) {
      ErmPointKey *key = &keys[3 * D->nf + 2 * s + k];
      key->v           = (PetscInt)D->srec[s * SREC_SIZE + SREC_V + k];
      for (int d = 0; d < 3; d++) key->o[d] = (int)D->srec[s * SREC_SIZE + SREC_OFF + 3 * k + d];
      key->corner = 3 * D->nf + 2 * s + k;
    }
  if (ncorner) qsort(keys, ncorner, sizeof(*keys), ErmPointKeyCompare);
  D->npts = 0;
  for (PetscInt i = 0; i < ncorner; i++)
    if (i == 0 || keys[i].v != keys[i - 1].v || memcmp(keys[i].o, keys[i - 1].o, sizeof(keys[i].o))) D->npts++;
  PetscCall(PetscMalloc1(PetscMax(D->npts, 1), &D->pt_v));
  PetscCall(PetscMalloc1(3 * PetscMax(D->npts, 1), &D->pt_o));
  for (PetscInt i = 0, p = -1; i < ncorner; i++) {
    if (i == 0 || keys[i].v != keys[i - 1].v || memcmp(keys[i].o, keys[i - 1].o, sizeof(keys[i].o))) {
      p++;
      D->pt_v[p] = keys[i].v;
      for (int d = 0; d < 3; d++) D->pt_o[3 * p + d] = keys[i].o[d];
    }
    D->corner_pt[keys[i].corner] = p;
  }
  PetscCall(PetscFree(keys));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* First non-finite value among what will be written, as a message naming the field. */
static PetscErrorCode ErmVTUCheckFinite(ErmMesh m, const ErmVTUData *D, PetscInt nfields, const ErmPointField fields[], PetscBool *bad, char msg[], size_t len)
{
  static const struct {
    const char *name;
    int         col, ncomp;
  } vfields[] = {
    {"coordinates",    VREC_X, 3},
    {"mean_curvature", VREC_H, 1},
    {"vertex_normal",  VREC_N, 3}
  };

  PetscFunctionBeginUser;
  *bad = PETSC_FALSE;
  for (PetscInt v = 0; v < D->nv; v++) {
    const PetscReal *r   = &D->vrec[v * D->nvrec];
    PetscInt         col = VREC_FIELDS;
    for (size_t i = 0; i < sizeof(vfields) / sizeof(vfields[0]); i++)
      for (int c = 0; c < vfields[i].ncomp; c++)
        if (PetscIsInfOrNanReal(r[vfields[i].col + c])) {
          PetscCall(PetscSNPrintf(msg, len, "point field \"%s\" is NaN or Inf at vertex %" PetscInt_FMT, vfields[i].name, v + 1));
          *bad = PETSC_TRUE;
          PetscFunctionReturn(PETSC_SUCCESS);
        }
    for (PetscInt i = 0; i < nfields; i++) {
      for (PetscInt c = 0; c < fields[i].ncomp; c++)
        if (PetscIsInfOrNanReal(r[col + c])) {
          PetscCall(PetscSNPrintf(msg, len, "point field \"%s\" is NaN or Inf at vertex %" PetscInt_FMT, fields[i].name, v + 1));
          *bad = PETSC_TRUE;
          PetscFunctionReturn(PETSC_SUCCESS);
        }
      col += fields[i].ncomp;
    }
  }
  for (PetscInt f = 0; f < D->nf; f++) {
    const PetscReal *r = &D->frec[f * FREC_SIZE];
    for (int c = 0; c < 4; c++)
      if (PetscIsInfOrNanReal(r[FREC_N + c])) {
        PetscCall(PetscSNPrintf(msg, len, "cell field \"%s\" is NaN or Inf at face %" PetscInt_FMT, c < 3 ? "normal" : "area", f + 1));
        *bad = PETSC_TRUE;
        PetscFunctionReturn(PETSC_SUCCESS);
      }
  }
  for (PetscInt s = 0; s < D->ns; s++)
    if (PetscIsInfOrNanReal(D->srec[s * SREC_SIZE + SREC_LEN])) {
      PetscCall(PetscSNPrintf(msg, len, "cell field \"length\" is NaN or Inf at tubule segment %" PetscInt_FMT, s + 1));
      *bad = PETSC_TRUE;
      PetscFunctionReturn(PETSC_SUCCESS);
    }
  for (int d = 0; d < 3; d++)
    if (PetscIsInfOrNanReal(m->L[d])) {
      PetscCall(PetscSNPrintf(msg, len, "field \"cell_lengths\" is NaN or Inf"));
      *bad = PETSC_TRUE;
      PetscFunctionReturn(PETSC_SUCCESS);
    }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* %.17g round-trips doubles exactly; ASCII keeps the file readable and portable. */
static void ErmVTUBegin(FILE *fp, const char *type, const char *name, int ncomp)
{
  fprintf(fp, "        <DataArray type=\"%s\" Name=\"%s\" NumberOfComponents=\"%d\" format=\"ascii\">\n", type, name, ncomp);
}
static void ErmVTUEnd(FILE *fp) { fprintf(fp, "        </DataArray>\n"); }

/* A real point field taken from the vertex records. */
static void ErmVTUPointReal(FILE *fp, const ErmVTUData *D, const char *name, PetscInt col, PetscInt ncomp)
{
  ErmVTUBegin(fp, "Float64", name, (int)ncomp);
  for (PetscInt p = 0; p < D->npts; p++) {
    const PetscReal *r = &D->vrec[D->pt_v[p] * D->nvrec + col];
    for (PetscInt c = 0; c < ncomp; c++) fprintf(fp, c ? " %.17g" : "          %.17g", (double)r[c]);
    fprintf(fp, "\n");
  }
  ErmVTUEnd(fp);
}

static void ErmVTUWrite(FILE *fp, const PetscReal L[3], const PetscBool periodic[3], const ErmVTUData *D, PetscInt nfields, const ErmPointField fields[], PetscInt ntags, const char *const tagnames[], const PetscInt tags[])
{
  PetscInt ncells = D->nf + D->ns;

  fprintf(fp, "<?xml version=\"1.0\"?>\n");
  fprintf(fp, "<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n");
  fprintf(fp, "  <UnstructuredGrid>\n");
  /* the periodic cell, for scripts that re-wrap or tile the surface */
  fprintf(fp, "    <FieldData>\n");
  fprintf(fp, "      <DataArray type=\"Float64\" Name=\"cell_lengths\" NumberOfTuples=\"3\" format=\"ascii\">\n");
  fprintf(fp, "        %.17g %.17g %.17g\n", (double)L[0], (double)L[1], (double)L[2]);
  fprintf(fp, "      </DataArray>\n");
  fprintf(fp, "      <DataArray type=\"Int32\" Name=\"cell_periodic\" NumberOfTuples=\"3\" format=\"ascii\">\n");
  fprintf(fp, "        %d %d %d\n", periodic[0] ? 1 : 0, periodic[1] ? 1 : 0, periodic[2] ? 1 : 0);
  fprintf(fp, "      </DataArray>\n");
  for (PetscInt i = 0; i < ntags; i++) fprintf(fp, "      <DataArray type=\"Int64\" Name=\"%s\" NumberOfTuples=\"1\" format=\"ascii\">\n        %" PetscInt_FMT "\n      </DataArray>\n", tagnames[i], tags[i]);
  fprintf(fp, "    </FieldData>\n");
  fprintf(fp, "    <Piece NumberOfPoints=\"%" PetscInt_FMT "\" NumberOfCells=\"%" PetscInt_FMT "\">\n", D->npts, ncells);

  fprintf(fp, "      <Points>\n");
  fprintf(fp, "        <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n");
  for (PetscInt p = 0; p < D->npts; p++) {
    const PetscReal *x = &D->vrec[D->pt_v[p] * D->nvrec + VREC_X];
    const int       *o = &D->pt_o[3 * p];
    fprintf(fp, "          %.17g %.17g %.17g\n", (double)(x[0] + L[0] * o[0]), (double)(x[1] + L[1] * o[1]), (double)(x[2] + L[2] * o[2]));
  }
  ErmVTUEnd(fp);
  fprintf(fp, "      </Points>\n");

  fprintf(fp, "      <Cells>\n");
  fprintf(fp, "        <DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\n");
  for (PetscInt f = 0; f < D->nf; f++) fprintf(fp, "          %" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT "\n", D->corner_pt[3 * f], D->corner_pt[3 * f + 1], D->corner_pt[3 * f + 2]);
  for (PetscInt s = 0; s < D->ns; s++) fprintf(fp, "          %" PetscInt_FMT " %" PetscInt_FMT "\n", D->corner_pt[3 * D->nf + 2 * s], D->corner_pt[3 * D->nf + 2 * s + 1]);
  ErmVTUEnd(fp);
  fprintf(fp, "        <DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">\n");
  for (PetscInt c = 0, off = 0; c < ncells; c++) {
    off += c < D->nf ? 3 : 2;
    fprintf(fp, "          %" PetscInt_FMT "\n", off);
  }
  ErmVTUEnd(fp);
  fprintf(fp, "        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
  for (PetscInt c = 0; c < ncells; c++) fprintf(fp, "          %d\n", c < D->nf ? 5 : 3); /* VTK_TRIANGLE, VTK_LINE */
  ErmVTUEnd(fp);
  fprintf(fp, "      </Cells>\n");

  fprintf(fp, "      <PointData Scalars=\"mean_curvature\" Normals=\"vertex_normal\">\n");
  ErmVTUBegin(fp, "Int64", "vertex_id", 1);
  for (PetscInt p = 0; p < D->npts; p++) fprintf(fp, "          %" PetscInt_FMT "\n", D->pt_v[p]);
  ErmVTUEnd(fp);
  ErmVTUBegin(fp, "Int32", "offset", 3);
  for (PetscInt p = 0; p < D->npts; p++) fprintf(fp, "          %d %d %d\n", D->pt_o[3 * p], D->pt_o[3 * p + 1], D->pt_o[3 * p + 2]);
  ErmVTUEnd(fp);
  ErmVTUPointReal(fp, D, "mean_curvature", VREC_H, 1);
  ErmVTUPointReal(fp, D, "vertex_normal", VREC_N, 3);
  ErmVTUBegin(fp, "Int32", "flags", 1);
  for (PetscInt p = 0; p < D->npts; p++) fprintf(fp, "          %d\n", (int)D->vrec[D->pt_v[p] * D->nvrec + VREC_FLAGS]);
  ErmVTUEnd(fp);
  ErmVTUBegin(fp, "Int32", "fixed", 1);
  for (PetscInt p = 0; p < D->npts; p++) fprintf(fp, "          %d\n", ((int)D->vrec[D->pt_v[p] * D->nvrec + VREC_FLAGS] & ERM_VERTEX_FIXED) ? 1 : 0);
  ErmVTUEnd(fp);
  for (PetscInt i = 0, col = VREC_FIELDS; i < nfields; col += fields[i].ncomp, i++) ErmVTUPointReal(fp, D, fields[i].name, col, fields[i].ncomp);
  fprintf(fp, "      </PointData>\n");

  fprintf(fp, "      <CellData Normals=\"normal\">\n");
  ErmVTUBegin(fp, "Float64", "normal", 3);
  for (PetscInt f = 0; f < D->nf; f++) {
    const PetscReal *n = &D->frec[f * FREC_SIZE + FREC_N];
    fprintf(fp, "          %.17g %.17g %.17g\n", (double)n[0], (double)n[1], (double)n[2]);
  }
  for (PetscInt s = 0; s < D->ns; s++) fprintf(fp, "          0 0 0\n");
  ErmVTUEnd(fp);
  ErmVTUBegin(fp, "Float64", "area", 1);
  for (PetscInt f = 0; f < D->nf; f++) fprintf(fp, "          %.17g\n", (double)D->frec[f * FREC_SIZE + FREC_AREA]);
  for (PetscInt s = 0; s < D->ns; s++) fprintf(fp, "          0\n");
  ErmVTUEnd(fp);
  ErmVTUBegin(fp, "Float64", "length", 1);
  for (PetscInt f = 0; f < D->nf; f++) fprintf(fp, "          0\n");
  for (PetscInt s = 0; s < D->ns; s++) fprintf(fp, "          %.17g\n", (double)D->srec[s * SREC_SIZE + SREC_LEN]);
  ErmVTUEnd(fp);
  ErmVTUBegin(fp, "Int32", "cell_kind", 1);
  for (PetscInt c = 0; c < ncells; c++) fprintf(fp, "          %d\n", c < D->nf ? 0 : 1);
  ErmVTUEnd(fp);
  ErmVTUBegin(fp, "Int32", "element_id", 1); /* face or segment number */
  for (PetscInt c = 0; c < ncells; c++) fprintf(fp, "          %" PetscInt_FMT "\n", c < D->nf ? c : c - D->nf);
  ErmVTUEnd(fp);
  fprintf(fp, "      </CellData>\n");
  fprintf(fp, "    </Piece>\n");
  fprintf(fp, "  </UnstructuredGrid>\n");
  fprintf(fp, "</VTKFile>\n");
}

PetscErrorCode ErmMeshSaveVTU(ErmMesh m, const char path[], PetscInt nfields, const ErmPointField fields[])
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshSaveVTUTagged(m, path, nfields, fields, 0, NULL, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* With integer field data (a time series' cycle and level) next to cell_lengths. */
PetscErrorCode ErmMeshSaveVTUTagged(ErmMesh m, const char path[], PetscInt nfields, const ErmPointField fields[], PetscInt ntags, const char *const tagnames[], const PetscInt tags[])
{
  PetscMPIInt rank;
  PetscInt    nvrec = VREC_FIELDS;
  PetscReal  *vloc, *floc, *sloc;
  ErmVTUData  D;
  PetscBool   bad = PETSC_FALSE;
  char        msg[PETSC_MAX_PATH_LEN] = "", tmp[PETSC_MAX_PATH_LEN + 32];
  FILE       *fp;

  PetscFunctionBeginUser;
  PetscCheck(m->setup, m->comm, PETSC_ERR_ARG_WRONGSTATE, "Call ErmMeshSetUp before writing a VTU file");
  PetscCheck(nfields >= 0 && (!nfields || fields), m->comm, PETSC_ERR_ARG_OUTOFRANGE, "ErmMeshSaveVTU: %" PetscInt_FMT " point fields but no field array", nfields);
  for (PetscInt i = 0; i < ntags; i++) PetscCheck(ErmVTUNameIsValid(tagnames[i]), m->comm, PETSC_ERR_ARG_WRONG, "VTU field data %" PetscInt_FMT " needs a non-empty name without quotes, <, > or &", i + 1);
  for (PetscInt i = 0; i < nfields; i++) {
    PetscCheck(ErmVTUNameIsValid(fields[i].name), m->comm, PETSC_ERR_ARG_WRONG, "VTU point field %" PetscInt_FMT " needs a non-empty name without quotes, <, > or &", i + 1);
    PetscCheck(fields[i].ncomp == 1 || fields[i].ncomp == 3, m->comm, PETSC_ERR_ARG_OUTOFRANGE, "VTU point field \"%s\" has %" PetscInt_FMT " components; it must have 1 or 3", fields[i].name, fields[i].ncomp);
    PetscCheck(fields[i].values || !m->nv_owned, PETSC_COMM_SELF, PETSC_ERR_ARG_NULL, "VTU point field \"%s\" has no values", fields[i].name);
    nvrec += fields[i].ncomp;
  }
  PetscCallMPI(MPI_Comm_rank(m->comm, &rank));
  PetscCall(PetscMemzero(&D, sizeof(D)));
  D.nvrec = nvrec;
  PetscCall(ErmVTUPackLocal(m, nfields, fields, nvrec, &vloc, &floc, &sloc));
  PetscCall(ErmGatherRecords(m->comm, m->nv_owned, nvrec, vloc, &D.nv, &D.vrec));
  PetscCall(ErmGatherRecords(m->comm, m->nf_owned, FREC_SIZE, floc, &D.nf, &D.frec));
  PetscCall(ErmGatherRecords(m->comm, m->ns_owned, SREC_SIZE, sloc, &D.ns, &D.srec));
  PetscCall(ErmFreeArrays(&vloc, &floc, &sloc, NULL));
  if (rank == 0) {
    PetscCall(ErmVTUSortVertices(D.nv, nvrec, &D.vrec));
    PetscCall(ErmVTUBuildPoints(&D));
    PetscCall(ErmVTUCheckFinite(m, &D, nfields, fields, &bad, msg, sizeof(msg)));
    if (!bad && (double)D.npts + 3.0 * D.nf + 2.0 * D.ns >= (double)INT32_MAX) {
      PetscCall(PetscSNPrintf(msg, sizeof(msg), "the mesh is too large for the 32-bit connectivity of a VTU file"));
      bad = PETSC_TRUE;
    }
  }
  {
    /* rank 0 found it, all ranks raise it; free first so the error path does not leak */
    PetscErrorCode ierr = ErmVTURaise(m->comm, path, bad, msg);
    if (ierr) PetscCall(ErmVTUDataFree(&D));
    PetscCall(ierr);
  }
  {
    PetscErrorCode ierr = ErmAtomicFileOpen(m->comm, path, &fp, tmp, sizeof(tmp));
    if (ierr) PetscCall(ErmVTUDataFree(&D));
    PetscCall(ierr);
  }
  if (rank == 0) ErmVTUWrite(fp, m->L, m->periodic, &D, nfields, fields, ntags, tagnames, tags);
  PetscCall(ErmAtomicFileCommit(m->comm, fp, tmp, path));
  PetscCall(ErmVTUDataFree(&D));
  PetscFunctionReturn(PETSC_SUCCESS);
}
