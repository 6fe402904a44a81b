/* Object File Format (.off) import and export: plain, non-periodic triangle meshes. */
#include "ioimpl.h"
#include <ctype.h>

#ifndef ERM_VERSION
  #define ERM_VERSION "unknown"
#endif


typedef struct {
  const char *path;
  char       *text, *next; /* next: start of the following physical line */
  char       *s;           /* cursor in the current line */
  int         line, nextline;
  PetscBool   failed;
  char        msg[ERM_IO_MSG_LEN];
} OffReader;

static PetscErrorCode OffFail(OffReader *r, const char fmt[], ...)
{
  va_list ap;

  PetscFunctionBeginUser;
  if (r->failed) PetscFunctionReturn(PETSC_SUCCESS);
  r->failed = PETSC_TRUE;
  va_start(ap, fmt);
  ErmFileLineMessage(r->msg, sizeof(r->msg), r->path, r->line, fmt, ap);
  va_end(ap);
  PetscFunctionReturn(PETSC_SUCCESS);
}

#define OFF_FAIL(r, ...) \
  do { \
    PetscCall(OffFail((r), __VA_ARGS__)); \
    PetscFunctionReturn(PETSC_SUCCESS); \
  } while (0)

/* Next line with content, '#' comments cut off; *eof at the end. */
static void OffNextLine(OffReader *r, PetscBool *eof)
{
  *eof = PETSC_FALSE;
  for (;;) {
    char *c = r->next, *e;
    if (!*c) {
      *eof = PETSC_TRUE;
      r->s = c;
      return;
    }
    r->line = r->nextline++;
    e       = c;
    while (*e && *e != '\n') e++;
    r->next = *e ? e + 1 : e;
    *e      = 0;
    for (char *h = c; *h; h++)
      if (*h == '#') {
        *h = 0;
        break;
      }
    r->s = c;
    while (*c && isspace((unsigned char)*c)) c++;
    if (*c) return;
  }
}

static PetscBool OffAtEnd(OffReader *r)
{
  while (*r->s && isspace((unsigned char)*r->s)) r->s++;
  return *r->s ? PETSC_FALSE : PETSC_TRUE;
}

/* An integer; *written is the number as it stands in the file (for messages). */
static PetscErrorCode OffIntAs(OffReader *r, const char what[], PetscInt *v, PetscBool *range, char written[], size_t len)
{
  const char  *end;
  ErmIntStatus st;

  PetscFunctionBeginUser;
  *range = PETSC_FALSE;
  if (OffAtEnd(r)) OFF_FAIL(r, "expected %s, found the end of the line", what);
  st = ErmParseInt(r->s, &end, v);
  if (st == ERM_INT_NONE || (*end && !isspace((unsigned char)*end))) OFF_FAIL(r, "expected %s (an integer), found '%.20s'", what, r->s);
  (void)snprintf(written, len, "%.*s", (int)(end - r->s), r->s);
  *range = st == ERM_INT_RANGE ? PETSC_TRUE : PETSC_FALSE;
  r->s   = (char *)end; /* end points into r->s */
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode OffInt(OffReader *r, const char what[], PetscInt *v)
{
  char      written[48];
  PetscBool range;

  PetscFunctionBeginUser;
  PetscCall(OffIntAs(r, what, v, &range, written, sizeof(written)));
  if (!r->failed && range) OFF_FAIL(r, "%s is %s, out of range (integers here go up to %d)", what, written, PETSC_MAX_INT);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode OffReal(OffReader *r, const char what[], PetscReal *v)
{
  char *end;

  PetscFunctionBeginUser;
  if (OffAtEnd(r)) OFF_FAIL(r, "expected %s, found the end of the line", what);
  *v = (PetscReal)strtod(r->s, &end);
  if (end == r->s || (*end && !isspace((unsigned char)*end))) OFF_FAIL(r, "expected %s (a number), found '%.20s'", what, r->s);
  r->s = end;
  PetscFunctionReturn(PETSC_SUCCESS);
}

typedef struct {
  PetscInt   nv, nt, maxv, maxt;
  PetscReal *x;
  PetscInt  *tv;
} OffMesh;

static PetscErrorCode OffAddVertex(OffMesh *m, const PetscReal x[3])
{
  PetscFunctionBeginUser;
  if (m->nv == m->maxv) {
    m->maxv = PetscMax(2 * m->maxv, 64);
    PetscCall(PetscRealloc(3 * m->maxv * sizeof(PetscReal), &m->x));
  }
  for (int d = 0; d < 3; d++) m->x[3 * m->nv + d] = x[d];
  m->nv++;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode OffAddTriangle(OffMesh *m, PetscInt a, PetscInt b, PetscInt c)
{
  PetscFunctionBeginUser;
  if (m->nt == m->maxt) {
    m->maxt = PetscMax(2 * m->maxt, 64);
    PetscCall(PetscRealloc(3 * m->maxt * sizeof(PetscInt), &m->tv));
  }
  m->tv[3 * m->nt]     = a;
  m->tv[3 * m->nt + 1] = b;
  m->tv[3 * m->nt + 2] = c;
  m->nt++;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode OffParse(OffReader *r, OffMesh *m)
{
  PetscBool eof;
  PetscInt  nv, nf, ne, *poly = NULL, cap = 0;

  PetscFunctionBeginUser;
  OffNextLine(r, &eof);
  if (eof) OFF_FAIL(r, "the file is empty; an OFF file starts with the line 'OFF'");
  while (isspace((unsigned char)*r->s)) r->s++;
  if (strncmp(r->s, "OFF", 3) || (r->s[3] && !isspace((unsigned char)r->s[3]))) OFF_FAIL(r, "expected the header 'OFF', found '%.20s' (COFF, NOFF, 4OFF and binary OFF are not supported)", r->s);
  r->s += 3;
  if (OffAtEnd(r)) OffNextLine(r, &eof); /* the counts may share the header line */
  if (eof) OFF_FAIL(r, "the file ends before the counts line 'nvertices nfaces nedges'");
  PetscCall(OffInt(r, "the number of vertices", &nv));
  if (!r->failed) PetscCall(OffInt(r, "the number of faces", &nf));
  if (!r->failed) PetscCall(OffInt(r, "the number of edges", &ne));
  if (r->failed) PetscFunctionReturn(PETSC_SUCCESS);
  if (!OffAtEnd(r)) OFF_FAIL(r, "unexpected '%.20s' after the counts", r->s);
  if (nv <= 0 || nf <= 0 || ne < 0) OFF_FAIL(r, "bad counts %" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT ": need vertices > 0, faces > 0, edges >= 0", nv, nf, ne);
  for (PetscInt v = 0; v < nv; v++) {
    PetscReal x[3];
    OffNextLine(r, &eof);
    if (eof) OFF_FAIL(r, "the file ends after %" PetscInt_FMT " of %" PetscInt_FMT " vertices", v, nv);
    for (int d = 0; d < 3 && !r->failed; d++) PetscCall(OffReal(r, "a coordinate", &x[d]));
    if (r->failed) PetscFunctionReturn(PETSC_SUCCESS);
    if (!OffAtEnd(r)) OFF_FAIL(r, "vertex %" PetscInt_FMT " has more than 3 coordinates (vertex colours and normals are not supported)", v);
    for (int d = 0; d < 3; d++)
      if (PetscIsInfOrNanReal(x[d])) OFF_FAIL(r, "vertex %" PetscInt_FMT " has a NaN or Inf coordinate (%g, %g, %g)", v, (double)x[0], (double)x[1], (double)x[2]);
    PetscCall(OffAddVertex(m, x));
  }
  for (PetscInt f = 0; f < nf; f++) {
    PetscInt n;
    OffNextLine(r, &eof);
    if (eof) {
      PetscCall(OffFail(r, "the file ends after %" PetscInt_FMT " of %" PetscInt_FMT " faces", f, nf));
      break;
    }
    PetscCall(OffInt(r, "the number of face vertices", &n));
    if (r->failed) break;
    if (n < 3) {
      PetscCall(OffFail(r, "face %" PetscInt_FMT " has %" PetscInt_FMT " vertices; a face needs at least 3", f, n));
      break;
    }
    /* each index takes two characters at least: a larger n cannot be on this line (and must not size a buffer) */
    if ((size_t)n > strlen(r->s) / 2 + 1) {
      PetscCall(OffFail(r, "face %" PetscInt_FMT " announces %" PetscInt_FMT " vertices, more than its line holds", f, n));
      break;
    }
    if (n > cap) {
      cap = n;
      PetscCall(PetscRealloc(cap * sizeof(PetscInt), &poly));
    }
    for (PetscInt k = 0; k < n && !r->failed; k++) {
      char      written[48];
      PetscBool range;
      PetscCall(OffIntAs(r, "a vertex index", &poly[k], &range, written, sizeof(written)));
      if (!r->failed && (range || poly[k] < 0 || poly[k] >= nv)) PetscCall(OffFail(r, "face %" PetscInt_FMT " refers to vertex %s, out of range 0..%" PetscInt_FMT " (OFF counts from 0)", f, written, nv - 1));
    }
    if (r->failed) break;
    /* anything after the indices is a face colour, which carries no geometry */
    if (n == 3) PetscCall(OffAddTriangle(m, poly[0], poly[1], poly[2]));
    else {
      /* a centre vertex, as for Surface Evolver faces: no skinny fan triangles */
      PetscReal c[3] = {0, 0, 0};
      for (PetscInt k = 0; k < n; k++)
        for (int d = 0; d < 3; d++) c[d] += m->x[3 * poly[k] + d] / n;
      PetscCall(OffAddVertex(m, c));
      for (PetscInt k = 0; k < n; k++) PetscCall(OffAddTriangle(m, poly[k], poly[(k + 1) % n], m->nv - 1));
    }
  }
  PetscCall(PetscFree(poly));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshLoadOFF(MPI_Comm comm, const char path[], ErmMesh *mesh)
{
  OffReader      r;
  OffMesh        m;
  PetscMPIInt    rank;
  PetscReal      L[3]        = {0, 0, 0};
  PetscBool      periodic[3] = {PETSC_FALSE, PETSC_FALSE, PETSC_FALSE}, ok;
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  *mesh = NULL;
  PetscCall(PetscMemzero(&r, sizeof(r)));
  PetscCall(PetscMemzero(&m, sizeof(m)));
  r.path = path;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    PetscCall(ErmReadTextFile(path, &r.text, &ok, r.msg, sizeof(r.msg)));
    if (!ok) r.failed = PETSC_TRUE;
    else {
      r.next     = r.text;
      r.nextline = 1;
      PetscCall(OffParse(&r, &m));
    }
  }
  PetscCall(PetscFree(r.text));
  if (r.failed) {
    PetscCall(PetscFree(m.x));
    PetscCall(PetscFree(m.tv));
  }
  PetscCall(ErmRaiseFromRoot(comm, r.failed, r.msg));
  ierr = ErmMeshBuildFromRoot(comm, path, m.nv, m.x, NULL, m.nt, m.tv, NULL, L, periodic, mesh);
  PetscCall(PetscFree(m.x));
  PetscCall(PetscFree(m.tv));
  PetscCall(ierr);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmMeshSaveOFFSerial(ErmMesh m, const char path[])
{
  PetscMPIInt      rank;
  FILE            *fp = NULL;
  char             tmp[PETSC_MAX_PATH_LEN + 32];
  const PetscReal *x;
  int              wraps = 0;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshCheckOnRoot(m, ".off"));
  PetscCallMPI(MPI_Comm_rank(m->comm, &rank));
  /* OFF has no cell: a face that crosses the cell would be drawn stretched across it */
  for (PetscInt i = 0; rank == 0 && i < 9 * m->nf && !wraps; i++)
    if (m->foff[i] != m->foff[9 * (i / 9) + i % 3]) wraps = 1;
  PetscCallMPI(MPI_Bcast(&wraps, 1, MPI_INT, 0, m->comm));
  PetscCheck(!wraps, m->comm, PETSC_ERR_SUP, "Cannot write %s: OFF has no periodic cell and this mesh has faces that wrap across it; save as .fe (or .vtu to view)", path);
  if (m->ns_global) PetscCall(PetscInfo(NULL, "%s: OFF has no tubule segments; %" PetscInt_FMT " are not written\n", path, m->ns_global));
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  PetscCall(ErmAtomicFileOpen(m->comm, path, &fp, tmp, sizeof(tmp)));
  if (rank == 0) {
    fprintf(fp, "OFF\n# written by ermorph %s\n%" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT "\n", ERM_VERSION, m->nv, m->nf, m->ne);
    for (PetscInt v = 0; v < m->nv; v++) fprintf(fp, "%.17g %.17g %.17g\n", (double)x[3 * v], (double)x[3 * v + 1], (double)x[3 * v + 2]);
    for (PetscInt f = 0; f < m->nf; f++) fprintf(fp, "3 %" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT "\n", m->fv[3 * f], m->fv[3 * f + 1], m->fv[3 * f + 2]);
  }
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  PetscCall(ErmAtomicFileCommit(m->comm, fp, tmp, path));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSaveOFF(ErmMesh m, const char path[])
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshSaveWhole(m, path, ErmMeshSaveOFFSerial));
  PetscFunctionReturn(PETSC_SUCCESS);
}
