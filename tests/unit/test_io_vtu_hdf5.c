/* VTU output and HDF5 checkpoints: exact restarts, clean failures, a VTU that parses back. */
#include <ermorph.h>
#include <ctype.h>
#include <math.h>
#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#if defined(__has_include)
  #if __has_include(<hdf5.h>)
    #include <petscviewerhdf5.h>
    #define ERM_HAVE_HDF5_HEADER 1
  #endif
#endif
#if !defined(ERM_HAVE_HDF5_HEADER)
/* petscviewerhdf5.h needs hdf5.h, which is not on the include path; these take no HDF5 types. */
PETSC_EXTERN PetscErrorCode PetscViewerHDF5Open(MPI_Comm, const char[], PetscFileMode, PetscViewer *);
PETSC_EXTERN PetscErrorCode PetscViewerHDF5WriteAttribute(PetscViewer, const char[], const char[], PetscDataType, const void *);
#endif

#define OUTDIR "test_io_vtu_hdf5.d"

static int nchecks = 0;

#define CHECK(cond, ...) \
  do { \
    nchecks++; \
    PetscCheck(cond, PETSC_COMM_SELF, PETSC_ERR_PLIB, __VA_ARGS__); \
  } while (0)

/* ------------------------------------------------------------------ mesh builders */

typedef struct {
  PetscReal  L[3];
  PetscBool  periodic[3];
  PetscInt   nv, nf, ns;
  PetscReal *xyz;
  PetscBool *fixed;
  PetscInt  *fv, *sv;
  ErmOffset *foff, *soff;
  PetscBool  has_tv;
  PetscReal  tv;
} MeshData;

static PetscErrorCode MeshDataAlloc(MeshData *d, PetscInt nv, PetscInt nf, PetscInt ns)
{
  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(d, sizeof(*d)));
  d->nv = nv;
  d->nf = nf;
  d->ns = ns;
  PetscCall(PetscCalloc1(3 * nv + 1, &d->xyz));
  PetscCall(PetscCalloc1(nv + 1, &d->fixed));
  PetscCall(PetscCalloc1(3 * nf + 1, &d->fv));
  PetscCall(PetscCalloc1(9 * nf + 1, &d->foff));
  PetscCall(PetscCalloc1(2 * ns + 1, &d->sv));
  PetscCall(PetscCalloc1(6 * ns + 1, &d->soff));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode MeshDataFree(MeshData *d)
{
  PetscFunctionBeginUser;
  PetscCall(PetscFree(d->xyz));
  PetscCall(PetscFree(d->fixed));
  PetscCall(PetscFree(d->fv));
  PetscCall(PetscFree(d->foff));
  PetscCall(PetscFree(d->sv));
  PetscCall(PetscFree(d->soff));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Rank 0 holds the whole mesh, other ranks an empty portion (the current layout). */
static PetscErrorCode MeshDataBuild(MPI_Comm comm, const MeshData *d, ErmMesh *mesh)
{
  PetscMPIInt rank;
  ErmMesh     m;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCall(ErmMeshCreate(comm, &m));
  PetscCall(ErmMeshSetCell(m, d->L, d->periodic));
  PetscCall(ErmMeshSetVertices(m, rank ? 0 : d->nv, d->xyz, d->fixed));
  PetscCall(ErmMeshSetFaces(m, rank ? 0 : d->nf, d->fv, d->foff));
  PetscCall(ErmMeshSetSegments(m, rank ? 0 : d->ns, d->sv, d->soff));
  PetscCall(ErmMeshSetTargetVolume(m, d->has_tv, d->tv));
  PetscCall(ErmMeshSetUp(m));
  *mesh = m;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Orient the faces of a convex closed surface around the origin outward (or inward). */
static void OrientFaces(MeshData *d, PetscBool outward)
{
  for (PetscInt f = 0; f < d->nf; f++) {
    const PetscReal *a = &d->xyz[3 * d->fv[3 * f]], *b = &d->xyz[3 * d->fv[3 * f + 1]], *c = &d->xyz[3 * d->fv[3 * f + 2]];
    PetscReal        e1[3], e2[3], n[3], s = 0;
    for (int k = 0; k < 3; k++) {
      e1[k] = b[k] - a[k];
      e2[k] = c[k] - a[k];
    }
    n[0] = e1[1] * e2[2] - e1[2] * e2[1];
    n[1] = e1[2] * e2[0] - e1[0] * e2[2];
    n[2] = e1[0] * e2[1] - e1[1] * e2[0];
    for (int k = 0; k < 3; k++) s += n[k] * (a[k] + b[k] + c[k]);
    if ((s < 0) == (outward == PETSC_TRUE)) {
      PetscInt t       = d->fv[3 * f + 1];
      d->fv[3 * f + 1] = d->fv[3 * f + 2];
      d->fv[3 * f + 2] = t;
    }
  }
}

static PetscErrorCode MakeTetrahedron(MeshData *d)
{
  const PetscReal x[12] = {1, 1, 1, -1, -1, 1, -1, 1, -1, 1, -1, -1};
  const PetscInt  f[12] = {0, 1, 2, 0, 1, 3, 0, 2, 3, 1, 2, 3};

  PetscFunctionBeginUser;
  PetscCall(MeshDataAlloc(d, 4, 4, 0));
  PetscCall(PetscArraycpy(d->xyz, x, 12));
  PetscCall(PetscArraycpy(d->fv, f, 12));
  OrientFaces(d, PETSC_TRUE);
  d->has_tv = PETSC_TRUE;
  d->tv     = 8.0 / 3.0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode MakeOctahedron(MeshData *d)
{
  PetscFunctionBeginUser;
  PetscCall(MeshDataAlloc(d, 6, 8, 0));
  for (int k = 0; k < 3; k++) {
    d->xyz[3 * (2 * k) + k]     = 1;
    d->xyz[3 * (2 * k + 1) + k] = -1;
  }
  for (int f = 0; f < 8; f++)
    for (int k = 0; k < 3; k++) d->fv[3 * f + k] = 2 * k + ((f >> k) & 1);
  OrientFaces(d, PETSC_TRUE);
  d->fixed[5] = PETSC_TRUE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Tubules only (no faces, so no face datasets in the file): a bent chain with a fixed end. */
static PetscErrorCode MakeTubuleChain(MeshData *d)
{
  const PetscReal x[9] = {0, 0, 0, 1, 0, 0, 1, 1, 0.5};
  const PetscInt  s[4] = {0, 1, 1, 2};

  PetscFunctionBeginUser;
  PetscCall(MeshDataAlloc(d, 3, 0, 2));
  PetscCall(PetscArraycpy(d->xyz, x, 9));
  PetscCall(PetscArraycpy(d->sv, s, 4));
  d->fixed[0] = PETSC_TRUE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* An icosahedron subdivided once (42 vertices, 80 faces) on the sphere of radius R. */
static PetscErrorCode MakeIcosphere(MeshData *d, PetscReal R, PetscBool outward)
{
  const PetscReal t = (1 + PetscSqrtReal(5.0)) / 2;
  const PetscReal v0[36] = {-1, t, 0, 1, t, 0, -1, -t, 0, 1, -t, 0, 0, -1, t, 0, 1, t, 0, -1, -t, 0, 1, -t, t, 0, -1, t, 0, 1, -t, 0, -1, -t, 0, 1};
  const PetscInt  f0[60] = {0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4, 11, 10, 2, 10, 7, 6, 7, 1, 8, 3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6, 8, 3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9, 8, 1};
  PetscInt        emid[30][3], ne = 0, nv = 12;

  PetscFunctionBeginUser;
  PetscCall(MeshDataAlloc(d, 42, 80, 0));
  PetscCall(PetscArraycpy(d->xyz, v0, 36));
  for (PetscInt f = 0; f < 20; f++) {
    PetscInt c[3], mid[3];
    for (int k = 0; k < 3; k++) c[k] = f0[3 * f + k];
    for (int k = 0; k < 3; k++) {
      PetscInt a = PetscMin(c[k], c[(k + 1) % 3]), b = PetscMax(c[k], c[(k + 1) % 3]), e;
      for (e = 0; e < ne; e++)
        if (emid[e][0] == a && emid[e][1] == b) break;
      if (e == ne) {
        emid[ne][0] = a;
        emid[ne][1] = b;
        emid[ne][2] = nv;
        for (int j = 0; j < 3; j++) d->xyz[3 * nv + j] = 0.5 * (d->xyz[3 * a + j] + d->xyz[3 * b + j]);
        nv++;
        ne++;
      }
      mid[k] = emid[e][2];
    }
    const PetscInt sub[12] = {c[0], mid[0], mid[2], c[1], mid[1], mid[0], c[2], mid[2], mid[1], mid[0], mid[1], mid[2]};
    PetscCall(PetscArraycpy(&d->fv[12 * f], sub, 12));
  }
  for (PetscInt v = 0; v < nv; v++) {
    PetscReal *x = &d->xyz[3 * v], r = PetscSqrtReal(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    for (int j = 0; j < 3; j++) x[j] *= R / r;
  }
  OrientFaces(d, outward);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* An n x n periodic sheet (squares cut by diagonals) with a small wave, wrapping in x and y,
   plus a tubule loop of two segments that wraps in x; two vertices are fixed. */
static PetscErrorCode MakePeriodicSheet(MeshData *d, PetscInt n)
{
  const PetscReal h = 1.0;
  PetscInt        a, b;

  PetscFunctionBeginUser;
  PetscCall(MeshDataAlloc(d, n * n + 2, 2 * n * n, 2));
  d->L[0] = d->L[1] = n * h;
  d->L[2]           = 2;
  d->periodic[0] = d->periodic[1] = PETSC_TRUE;
  for (PetscInt j = 0; j < n; j++)
    for (PetscInt i = 0; i < n; i++) {
      PetscReal *x = &d->xyz[3 * (j * n + i)];
      x[0]         = i * h;
      x[1]         = j * h;
      x[2]         = 0.1 * PetscSinReal(2 * PETSC_PI * i / n) + 0.05 * PetscCosReal(2 * PETSC_PI * j / n);
    }
  for (PetscInt j = 0; j < n; j++)
    for (PetscInt i = 0; i < n; i++) {
      /* corners (i,j) (i+1,j) (i+1,j+1) (i,j+1); a corner past the cell edge wraps with offset +1 */
      const PetscInt ci[4] = {i, i + 1, i + 1, i}, cj[4] = {j, j, j + 1, j + 1};
      const int      tri[2][3] = {
        {0, 1, 2},
        {0, 2, 3}
      };
      for (int t = 0; t < 2; t++) {
        PetscInt f = 2 * (j * n + i) + t;
        for (int k = 0; k < 3; k++) {
          int c                       = tri[t][k];
          d->fv[3 * f + k]            = (cj[c] % n) * n + (ci[c] % n);
          d->foff[9 * f + 3 * k + 0]  = (ErmOffset)(ci[c] / n);
          d->foff[9 * f + 3 * k + 1]  = (ErmOffset)(cj[c] / n);
        }
      }
    }
  a = n * n;
  b = n * n + 1;
  d->xyz[3 * a + 0] = 0.5;
  d->xyz[3 * a + 1] = 0.5 * n;
  d->xyz[3 * a + 2] = 1.0;
  d->xyz[3 * b + 0] = 0.5 + 0.5 * n;
  d->xyz[3 * b + 1] = 0.5 * n;
  d->xyz[3 * b + 2] = 1.0;
  d->sv[0]          = a;
  d->sv[1]          = b;
  d->sv[2]          = b;
  d->sv[3]          = a;
  d->soff[6 + 3]    = 1; /* the second segment ends at a + Lx */
  d->fixed[0]       = PETSC_TRUE;
  d->fixed[a]       = PETSC_TRUE;
  d->has_tv         = PETSC_TRUE;
  d->tv             = 3.25;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ helpers */

static PetscBool FileExists(const char *path) { return access(path, F_OK) == 0 ? PETSC_TRUE : PETSC_FALSE; }

/* Temporary files left in DIR (name contains ".tmp."). */
static int CountTemporaries(void)
{
  DIR           *dir = opendir(OUTDIR);
  struct dirent *e;
  int            n = 0;

  if (!dir) return -1;
  while ((e = readdir(dir)))
    if (strstr(e->d_name, ".tmp.")) n++;
  closedir(dir);
  return n;
}

/* Run a call that must fail, quietly, and check its message contains `needle`. */
#define EXPECT_ERROR(call, needle) \
  do { \
    PetscErrorCode ierr_; \
    char          *specific_ = NULL; \
    PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL)); \
    ierr_ = (call); \
    PetscCall(PetscPopErrorHandler()); \
    CHECK(ierr_ != PETSC_SUCCESS, "%s succeeded but must fail", #call); \
    PetscCall(PetscErrorMessage(ierr_, NULL, &specific_)); \
    CHECK(specific_ && strstr(specific_, needle), "%s failed with \"%s\"; expected a message containing \"%s\"", #call, specific_ ? specific_ : "(none)", needle); \
  } while (0)

/* Everything a restart must reproduce, compared exactly. */
static PetscErrorCode CompareMeshes(ErmMesh a, ErmMesh b, const char *what)
{
  PetscInt           nva, nfa, nsa, nba, nvb, nfb, nsb, nbb, nla, nlb, n;
  PetscReal          La[3], Lb[3], tva, tvb;
  PetscBool          pa[3], pb[3], ha, hb;
  Vec                Xa, Xb;
  const PetscScalar *xa, *xb;
  const PetscInt    *fva, *fvb, *sva, *svb;
  const ErmOffset   *foa, *fob, *soa, *sob;
  const uint8_t     *flga, *flgb;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetSizes(a, &nva, &nfa, &nba, &nsa));
  PetscCall(ErmMeshGetSizes(b, &nvb, &nfb, &nbb, &nsb));
  CHECK(nva == nvb && nfa == nfb && nsa == nsb && nba == nbb, "%s: sizes differ", what);
  PetscCall(ErmMeshGetBoundaryLoopCount(a, &nla));
  PetscCall(ErmMeshGetBoundaryLoopCount(b, &nlb));
  CHECK(nla == nlb, "%s: boundary loops differ", what);
  PetscCall(ErmMeshGetCell(a, La, pa));
  PetscCall(ErmMeshGetCell(b, Lb, pb));
  CHECK(!memcmp(La, Lb, sizeof(La)) && !memcmp(pa, pb, sizeof(pa)), "%s: cells differ", what);
  PetscCall(ErmMeshGetTargetVolume(a, &ha, &tva));
  PetscCall(ErmMeshGetTargetVolume(b, &hb, &tvb));
  CHECK(ha == hb && !memcmp(&tva, &tvb, sizeof(tva)), "%s: target volumes differ", what);

  PetscCall(ErmMeshGetCoordinates(a, &Xa));
  PetscCall(ErmMeshGetCoordinates(b, &Xb));
  PetscCall(VecGetLocalSize(Xa, &n));
  PetscCall(VecGetLocalSize(Xb, &nvb));
  CHECK(n == nvb, "%s: local coordinate sizes differ", what);
  PetscCall(VecGetArrayRead(Xa, &xa));
  PetscCall(VecGetArrayRead(Xb, &xb));
  CHECK(!n || !memcmp(xa, xb, n * sizeof(*xa)), "%s: coordinates differ in the last bit", what);
  PetscCall(VecRestoreArrayRead(Xa, &xa));
  PetscCall(VecRestoreArrayRead(Xb, &xb));

  /* topology: the local arrays, which on rank 0 are the whole mesh */
  n /= 3;
  PetscCall(ErmMeshGetFaces(a, &fva, &foa));
  PetscCall(ErmMeshGetFaces(b, &fvb, &fob));
  PetscCall(ErmMeshGetSegments(a, &sva, &soa));
  PetscCall(ErmMeshGetSegments(b, &svb, &sob));
  PetscCall(ErmMeshGetVertexFlags(a, &flga));
  PetscCall(ErmMeshGetVertexFlags(b, &flgb));
  {
    PetscMPIInt rank;
    PetscCallMPI(MPI_Comm_rank(PetscObjectComm((PetscObject)Xa), &rank));
    if (rank == 0) {
      CHECK(!nfa || (!memcmp(fva, fvb, 3 * nfa * sizeof(*fva)) && !memcmp(foa, fob, 9 * nfa * sizeof(*foa))), "%s: faces or face offsets differ", what);
      CHECK(!nsa || (!memcmp(sva, svb, 2 * nsa * sizeof(*sva)) && !memcmp(soa, sob, 6 * nsa * sizeof(*soa))), "%s: segments or segment offsets differ", what);
      CHECK(!n || !memcmp(flga, flgb, n * sizeof(*flga)), "%s: vertex flags differ", what);
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Save, load on the same communicator and (from rank 0 alone) on PETSC_COMM_SELF, compare. */
static PetscErrorCode CheckRoundTrip(MPI_Comm comm, ErmMesh m, const char *name, const char *params)
{
  char        path[PETSC_MAX_PATH_LEN];
  char       *loaded_params;
  ErmMesh     r;
  PetscMPIInt rank;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCall(PetscSNPrintf(path, sizeof(path), OUTDIR "/%s.h5", name));
  PetscCall(ErmMeshSaveHDF5(m, path, params));
  CHECK(FileExists(path), "%s: no checkpoint at %s", name, path);
  CHECK(rank || CountTemporaries() == 0, "%s: temporary files left behind", name);
  PetscCall(ErmMeshLoadHDF5(comm, path, &r, &loaded_params));
  PetscCall(CompareMeshes(m, r, name));
  CHECK(loaded_params && !strcmp(loaded_params, params ? params : ""), "%s: parameter string \"%s\" came back as \"%s\"", name, params ? params : "", loaded_params ? loaded_params : "(null)");
  PetscCall(PetscFree(loaded_params));
  /* a checkpoint written on N ranks loads on M ranks */
  if (rank == 0) {
    ErmMesh  s;
    Vec      Xm, Xs;
    PetscInt nm, ns;
    PetscCall(ErmMeshLoadHDF5(PETSC_COMM_SELF, path, &s, NULL));
    PetscCall(ErmMeshGetCoordinates(m, &Xm));
    PetscCall(ErmMeshGetCoordinates(s, &Xs));
    PetscCall(VecGetLocalSize(Xm, &nm));
    PetscCall(VecGetLocalSize(Xs, &ns));
    CHECK(nm == ns, "%s: loading on one rank gives %" PetscInt_FMT " coordinates, expected %" PetscInt_FMT, name, ns, nm);
    PetscCall(ErmMeshDestroy(&s));
  }
  /* and the reloaded mesh saves to a file that loads to the same state again */
  PetscCall(ErmMeshSaveHDF5(r, path, params));
  PetscCall(ErmMeshDestroy(&r));
  PetscCall(ErmMeshLoadHDF5(comm, path, &r, NULL));
  PetscCall(CompareMeshes(m, r, name));
  PetscCall(ErmMeshDestroy(&r));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Whole file on rank 0. */
static PetscErrorCode ReadFile(const char *path, char **text)
{
  FILE  *fp = fopen(path, "rb");
  long   n;
  size_t got;

  PetscFunctionBeginUser;
  PetscCheck(fp, PETSC_COMM_SELF, PETSC_ERR_FILE_OPEN, "Cannot open %s", path);
  fseek(fp, 0, SEEK_END);
  n = ftell(fp);
  fseek(fp, 0, SEEK_SET);
  PetscCall(PetscMalloc1(n + 1, text));
  got = fread(*text, 1, n, fp);
  fclose(fp);
  PetscCheck(got == (size_t)n, PETSC_COMM_SELF, PETSC_ERR_FILE_READ, "Short read of %s", path);
  (*text)[n] = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscInt CountSubstrings(const char *s, const char *needle)
{
  PetscInt n = 0;
  for (const char *p = strstr(s, needle); p; p = strstr(p + 1, needle)) n++;
  return n;
}

static PetscInt XmlIntAttribute(const char *s, const char *name)
{
  char        key[64];
  const char *p;

  snprintf(key, sizeof(key), "%s=\"", name);
  p = strstr(s, key);
  return p ? strtol(p + strlen(key), NULL, 10) : -1;
}

/* Values of the DataArray called name; returns how many were read. */
static PetscInt XmlDataArray(const char *s, const char *name, PetscReal *vals, PetscInt max)
{
  char        key[64];
  const char *p;
  PetscInt    n = 0;

  snprintf(key, sizeof(key), "Name=\"%s\"", name);
  if (!(p = strstr(s, key)) || !(p = strchr(p, '>'))) return -1;
  p++;
  while (n < max) {
    char  *end;
    double v = strtod(p, &end);
    if (end == p) break;
    vals[n++] = v;
    p         = end;
  }
  return n;
}

/* Distinct (vertex, offset) pairs used by face corners and segment ends. */
static PetscInt CountDistinctCorners(const MeshData *d)
{
  PetscInt n = 0, nc = 3 * d->nf + 2 * d->ns;
  for (PetscInt i = 0; i < nc; i++) {
    PetscInt         vi = i < 3 * d->nf ? d->fv[i] : d->sv[i - 3 * d->nf];
    const ErmOffset *oi = i < 3 * d->nf ? &d->foff[3 * i] : &d->soff[3 * (i - 3 * d->nf)];
    PetscBool        seen = PETSC_FALSE;
    for (PetscInt j = 0; j < i && !seen; j++) {
      PetscInt         vj = j < 3 * d->nf ? d->fv[j] : d->sv[j - 3 * d->nf];
      const ErmOffset *oj = j < 3 * d->nf ? &d->foff[3 * j] : &d->soff[3 * (j - 3 * d->nf)];
      seen                = vi == vj && oi[0] == oj[0] && oi[1] == oj[1] && oi[2] == oj[2];
    }
    if (!seen) n++;
  }
  return n;
}

/* Write a VTU with two extra fields and parse it back on rank 0. */
static PetscErrorCode CheckVTU(MPI_Comm comm, ErmMesh m, const MeshData *d, const char *name)
{
  char          path[PETSC_MAX_PATH_LEN], *text;
  PetscMPIInt   rank;
  PetscReal    *s, *vec;
  PetscInt      nown;
  ErmPointField fields[2];
  Vec           X;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCall(ErmMeshGetCoordinates(m, &X));
  PetscCall(VecGetLocalSize(X, &nown));
  nown /= 3;
  PetscCall(PetscMalloc2(nown + 1, &s, 3 * nown + 1, &vec));
  for (PetscInt v = 0; v < nown; v++) {
    s[v] = v;
    for (int k = 0; k < 3; k++) vec[3 * v + k] = d->xyz[3 * v + k];
  }
  fields[0].name   = "index";
  fields[0].ncomp  = 1;
  fields[0].values = s;
  fields[1].name   = "position";
  fields[1].ncomp  = 3;
  fields[1].values = vec;
  PetscCall(PetscSNPrintf(path, sizeof(path), OUTDIR "/%s.vtu", name));
  PetscCall(ErmMeshSaveVTU(m, path, 2, fields));
  if (rank == 0) {
    PetscInt npts = CountDistinctCorners(d);
    PetscCall(ReadFile(path, &text));
    CHECK(strstr(text, "<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">") && strstr(text, "</VTKFile>"), "%s: not a VTK XML UnstructuredGrid", name);
    CHECK(XmlIntAttribute(text, "NumberOfPoints") == npts, "%s: %" PetscInt_FMT " points, expected %" PetscInt_FMT " distinct (vertex, offset) pairs", name, XmlIntAttribute(text, "NumberOfPoints"), npts);
    CHECK(XmlIntAttribute(text, "NumberOfCells") == d->nf + d->ns, "%s: wrong number of cells", name);
    /* 2 field data + points + 3 cell arrays + 6 point fields + 2 extra + 5 cell fields */
    CHECK(CountSubstrings(text, "<DataArray") == 19 && CountSubstrings(text, "</DataArray>") == 19, "%s: %" PetscInt_FMT " DataArrays, expected 19", name, CountSubstrings(text, "<DataArray"));
    {
      PetscReal *ids, *kinds;
      PetscInt   nid, nk, nsegcells = 0;
      PetscCall(PetscMalloc2(npts + 1, &ids, d->nf + d->ns + 1, &kinds));
      nid = XmlDataArray(text, "vertex_id", ids, npts);
      nk  = XmlDataArray(text, "cell_kind", kinds, d->nf + d->ns);
      CHECK(nid == npts, "%s: vertex_id has %" PetscInt_FMT " values", name, nid);
      for (PetscInt i = 0; i < nid; i++) CHECK(ids[i] >= 0 && ids[i] < d->nv, "%s: vertex_id out of range", name);
      for (PetscInt i = 0; i < nk; i++) nsegcells += kinds[i] == 1;
      CHECK(nk == d->nf + d->ns && nsegcells == d->ns, "%s: cell_kind marks %" PetscInt_FMT " segments, expected %" PetscInt_FMT, name, nsegcells, d->ns);
      PetscCall(PetscFree2(ids, kinds));
    }
    for (char *c = text; *c; c++) *c = (char)tolower((unsigned char)*c);
    CHECK(!strstr(text, "nan") && !strstr(text, "inf"), "%s: the VTU contains nan or inf", name);
    PetscCall(PetscFree(text));
  }
  PetscCall(PetscFree2(s, vec));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Mean curvature of a sphere-like mesh: positive (about 1/R) with outward normals, negative inward. */
static PetscErrorCode CheckMeanCurvature(MPI_Comm comm)
{
  const PetscReal R = 2.0;
  PetscMPIInt     rank;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  for (int outward = 1; outward >= 0; outward--) {
    MeshData d;
    ErmMesh  m;
    char     path[PETSC_MAX_PATH_LEN], *text;
    PetscCall(MakeIcosphere(&d, R, outward ? PETSC_TRUE : PETSC_FALSE));
    PetscCall(MeshDataBuild(comm, &d, &m));
    PetscCall(PetscSNPrintf(path, sizeof(path), OUTDIR "/icosphere_%s.vtu", outward ? "out" : "in"));
    PetscCall(ErmMeshSaveVTU(m, path, 0, NULL));
    if (rank == 0) {
      PetscReal H[64], N[3 * 64], X[3 * 64], hmin = PETSC_MAX_REAL, hmax = -PETSC_MAX_REAL;
      PetscInt  n;
      PetscCall(ReadFile(path, &text));
      n = XmlDataArray(text, "mean_curvature", H, 64);
      CHECK(n == d.nv, "icosphere: %" PetscInt_FMT " mean curvature values, expected %" PetscInt_FMT, n, d.nv);
      CHECK(XmlDataArray(text, "vertex_normal", N, 3 * 64) == 3 * d.nv, "icosphere: vertex normals missing");
      {
        /* the points section has no Name: find it by its tag */
        const char *p = strstr(text, "<Points>");
        p             = strchr(strstr(p, "<DataArray"), '>') + 1;
        for (PetscInt i = 0; i < 3 * d.nv; i++) {
          char *end;
          X[i] = strtod(p, &end);
          p    = end;
        }
      }
      for (PetscInt i = 0; i < n; i++) {
        PetscReal dot = N[3 * i] * X[3 * i] + N[3 * i + 1] * X[3 * i + 1] + N[3 * i + 2] * X[3 * i + 2];
        hmin          = PetscMin(hmin, H[i]);
        hmax          = PetscMax(hmax, H[i]);
        CHECK(outward ? dot > 0 : dot < 0, "icosphere: vertex normal %" PetscInt_FMT " points %s", i, outward ? "inward" : "outward");
      }
      if (outward) CHECK(hmin > 0.8 / R && hmax < 1.2 / R, "icosphere: mean curvature in [%g, %g], expected about 1/R = %g", (double)hmin, (double)hmax, (double)(1 / R));
      else CHECK(hmax < -0.8 / R && hmin > -1.2 / R, "icosphere (inward): mean curvature in [%g, %g], expected about -1/R", (double)hmin, (double)hmax);
      PetscCall(PetscPrintf(PETSC_COMM_SELF, "  icosphere R = %g, %s normals: mean curvature in [%.4f, %.4f] (1/R = %.4f)\n", (double)R, outward ? "outward" : "inward", (double)hmin, (double)hmax, (double)(1 / R)));
      PetscCall(PetscFree(text));
    }
    PetscCall(ErmMeshDestroy(&m));
    PetscCall(MeshDataFree(&d));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Failures must be clean: an error on every rank, a clear message, and no file left behind. */
static PetscErrorCode CheckFailures(MPI_Comm comm, ErmMesh m, const MeshData *d)
{
  PetscMPIInt rank;
  ErmMesh     r = NULL;
  char       *params = NULL, *big;
  const char *good   = OUTDIR "/keep.h5";

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));

  /* a folder that cannot be created (its parent is a regular file) */
  if (rank == 0) {
    FILE *fp = fopen(OUTDIR "/text.h5", "w");
    fprintf(fp, "this is not HDF5\n");
    fclose(fp);
  }
  PetscCallMPI(MPI_Barrier(comm));
  EXPECT_ERROR(ErmMeshSaveHDF5(m, OUTDIR "/text.h5/sub/ck.h5", "-x 1\n"), "is writable");
  CHECK(!FileExists(OUTDIR "/text.h5/sub/ck.h5"), "a checkpoint appeared in an impossible folder");
  EXPECT_ERROR(ErmMeshSaveVTU(m, OUTDIR "/text.h5/sub/m.vtu", 0, NULL), "is writable");
  CHECK(rank || CountTemporaries() == 0, "a failed open left a temporary file");
  /* a folder that does not exist yet is created, as for the other outputs */
  PetscCall(ErmMeshSaveHDF5(m, OUTDIR "/new/folder/ck.h5", NULL));
  CHECK(FileExists(OUTDIR "/new/folder/ck.h5"), "the checkpoint folder was not created");

  /* a write that fails half-way (after the datasets) keeps the old file and leaves no temporary */
  PetscCall(ErmMeshSaveHDF5(m, good, "-old 1\n"));
  PetscCall(PetscMalloc1(70001, &big));
  PetscCall(PetscMemzero(big, 70001));
  memset(big, 'a', 70000);
  EXPECT_ERROR(ErmMeshSaveHDF5(m, good, big), "HDF5 attribute");
  PetscCall(PetscFree(big));
  PetscCallMPI(MPI_Barrier(comm));
  CHECK(rank || CountTemporaries() == 0, "a failed checkpoint left a temporary file");
  PetscCall(ErmMeshLoadHDF5(comm, good, &r, &params));
  CHECK(!strcmp(params, "-old 1\n"), "the old checkpoint was damaged by a failed write");
  PetscCall(PetscFree(params));
  PetscCall(ErmMeshDestroy(&r));

  /* non-finite point field: refused, named, and no file */
  {
    PetscReal    *bad;
    ErmPointField f;
    Vec           X;
    PetscInt      n;
    PetscCall(ErmMeshGetCoordinates(m, &X));
    PetscCall(VecGetLocalSize(X, &n));
    n /= 3;
    PetscCall(PetscCalloc1(n + 1, &bad));
    if (n) bad[n - 1] = NAN;
    f.name   = "eigenmode_3";
    f.ncomp  = 1;
    f.values = bad;
    EXPECT_ERROR(ErmMeshSaveVTU(m, OUTDIR "/nan.vtu", 1, &f), "eigenmode_3");
    CHECK(!FileExists(OUTDIR "/nan.vtu"), "a VTU with NaN was written");
    f.ncomp = 2;
    EXPECT_ERROR(ErmMeshSaveVTU(m, OUTDIR "/nan.vtu", 1, &f), "1 or 3");
    PetscCall(PetscFree(bad));
  }

  /* loading: missing file, a file that is not HDF5, HDF5 that is not ours, wrong version */
  EXPECT_ERROR(ErmMeshLoadHDF5(comm, OUTDIR "/missing.h5", &r, NULL), "Cannot open checkpoint test_io_vtu_hdf5.d/missing.h5: No such file");
  EXPECT_ERROR(ErmMeshLoadHDF5(comm, OUTDIR "/text.h5", &r, NULL), "not an HDF5 file");
  {
    PetscViewer viewer;
    Vec         v;
    PetscCall(VecCreateMPI(comm, PETSC_DECIDE, 4, &v));
    PetscCall(VecSet(v, 1.0));
    PetscCall(PetscObjectSetName((PetscObject)v, "something"));
    PetscCall(PetscViewerHDF5Open(comm, OUTDIR "/other.h5", FILE_MODE_WRITE, &viewer));
    PetscCall(VecView(v, viewer));
    PetscCall(PetscViewerDestroy(&viewer));
    PetscCall(VecDestroy(&v));
  }
  EXPECT_ERROR(ErmMeshLoadHDF5(comm, OUTDIR "/other.h5", &r, NULL), "not an ermorph checkpoint");
  {
    PetscViewer viewer;
    PetscInt    version = 99;
    PetscCall(ErmMeshSaveHDF5(m, OUTDIR "/future.h5", NULL));
    PetscCall(PetscViewerHDF5Open(comm, OUTDIR "/future.h5", FILE_MODE_APPEND, &viewer));
    PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/", "ermorph_format_version", PETSC_INT, &version));
    PetscCall(PetscViewerDestroy(&viewer));
  }
  EXPECT_ERROR(ErmMeshLoadHDF5(comm, OUTDIR "/future.h5", &r, NULL), "format version 99");
  CHECK(r == NULL, "a failed load returned a mesh");
  {
    /* a count beyond 32 bits is refused as stored, not clipped */
    PetscViewer viewer;
    long        huge = 1L << 40;
    PetscCall(ErmMeshSaveHDF5(m, OUTDIR "/huge.h5", NULL));
    hid_t       file;
    PetscCall(PetscViewerHDF5Open(comm, OUTDIR "/huge.h5", FILE_MODE_APPEND, &viewer));
    /* recreate the attribute as 64-bit: writing into the 32-bit one would clip the value */
    PetscCall(PetscViewerHDF5GetFileId(viewer, &file));
    CHECK(H5Adelete_by_name(file, "/mesh", "vertices", H5P_DEFAULT) >= 0, "could not delete the vertices attribute");
    PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/mesh", "vertices", PETSC_LONG, &huge));
    PetscCall(PetscViewerDestroy(&viewer));
  }
  EXPECT_ERROR(ErmMeshLoadHDF5(comm, OUTDIR "/huge.h5", &r, NULL), "attribute vertices of /mesh is 1099511627776, out of range");
  EXPECT_ERROR(ErmMeshLoadHDF5(comm, OUTDIR, &r, NULL), "it is a directory");
  CHECK(r == NULL, "a failed load returned a mesh");
  (void)d;
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  MPI_Comm    comm;
  PetscMPIInt rank, size;

  PetscCall(PetscInitialize(&argc, &argv, NULL, "VTU output and HDF5 checkpoints"));
  comm = PETSC_COMM_WORLD;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  if (rank == 0) (void)mkdir(OUTDIR, 0777);
  PetscCallMPI(MPI_Barrier(comm));

  {
    struct {
      const char *name, *params;
      PetscErrorCode (*make)(MeshData *);
    } cases[] = {
      {"tetrahedron", "-phase sphere\n-kappa 1.5\n", MakeTetrahedron},
      {"octahedron",  NULL,                          MakeOctahedron },
      {"tubules",     "",                            MakeTubuleChain}
    };
    for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
      MeshData d;
      ErmMesh  m;
      PetscCall(cases[i].make(&d));
      PetscCall(MeshDataBuild(comm, &d, &m));
      PetscCall(CheckRoundTrip(comm, m, cases[i].name, cases[i].params));
      PetscCall(CheckVTU(comm, m, &d, cases[i].name));
      PetscCall(PetscPrintf(comm, "  %s: checkpoint restores coordinates bit for bit, topology, flags, cell, params; VTU parses back\n", cases[i].name));
      PetscCall(ErmMeshDestroy(&m));
      PetscCall(MeshDataFree(&d));
    }
  }
  {
    MeshData d;
    ErmMesh  m;
    PetscCall(MakePeriodicSheet(&d, 4));
    PetscCall(MeshDataBuild(comm, &d, &m));
    /* a vertex moved by a lattice vector changes coordinates and offsets, not the surface */
    if (rank == 0) {
      const PetscInt k[3] = {1, -1, 0};
      PetscCall(ErmMeshShiftVertex(m, 5, k));
    }
    PetscCall(CheckRoundTrip(comm, m, "sheet", "-surface sheet\n-sheet_n 4\n-tension 0.25\n"));
    /* the VTU check needs the shifted state in MeshData */
    if (rank == 0) {
      const PetscInt  *fv;
      const ErmOffset *foff;
      Vec              X;
      const PetscScalar *x;
      PetscCall(ErmMeshGetFaces(m, &fv, &foff));
      PetscCall(PetscArraycpy(d.foff, foff, 9 * d.nf));
      PetscCall(ErmMeshGetCoordinates(m, &X));
      PetscCall(VecGetArrayRead(X, &x));
      PetscCall(PetscArraycpy(d.xyz, x, 3 * d.nv));
      PetscCall(VecRestoreArrayRead(X, &x));
    }
    PetscCall(CheckVTU(comm, m, &d, "sheet"));
    if (rank == 0) CHECK(CountDistinctCorners(&d) > d.nv, "sheet: the wrapping faces should duplicate some vertices");
    PetscCall(PetscPrintf(comm, "  periodic sheet with tubule loop and fixed vertices: exact restart, %" PetscInt_FMT " unwrapped points for %" PetscInt_FMT " vertices\n", rank ? 0 : CountDistinctCorners(&d), d.nv));
    PetscCall(CheckFailures(comm, m, &d));
    PetscCall(PetscPrintf(comm, "  failures: impossible folder, half-way write, NaN field, missing/foreign/future files all raise clean errors and leave no files\n"));
    PetscCall(ErmMeshDestroy(&m));
    PetscCall(MeshDataFree(&d));
  }
  PetscCall(CheckMeanCurvature(comm));
  PetscCall(PetscPrintf(comm, "test_io_vtu_hdf5: %d checks passed on %d rank(s)\n", nchecks, size));
  PetscCall(PetscFinalize());
  return 0;
}
