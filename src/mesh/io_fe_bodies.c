/* Surface Evolver bodies (several, e.g. the two labyrinths of a periodic minimal surface) and
   boundary wires (`boundary N parameters 1` with x1: x2: x3: formulas in p1) for the .fe reader
   (docs/mesh.md, "Bodies and wires"). The mesh side is src/mesh/bodies.c and wire.c. */
#include "io_fe.h"

/* ------------------------------------------------------------------ wires */

PetscErrorCode FeLookupWire(FeParser *p, PetscInt id, PetscInt *w)
{
  PetscFunctionBeginUser;
  *w = -1;
  for (PetscInt i = 0; i < p->nwire; i++)
    if (p->wid[i] == id) *w = i;
  if (*w < 0) FE_FAIL(p, "boundary %" PetscInt_FMT " is not defined above", id);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* boundary N parameters 1 (the cursor is after 'boundary'); the formulas follow on their own lines. */
PetscErrorCode FeBoundary(FeParser *p)
{
  PetscInt    id, np, w;
  char        word[FE_NAME_LEN];
  const char *end;

  PetscFunctionBeginUser;
  if (p->section != FE_NONE) FE_FAIL(p, "'boundary' must come before the vertices");
  PetscCall(FeReadInt(p, "a boundary number", &id));
  FE_CHECK(p);
  FePeekWord(p, word, &end);
  if (!FeIs(word, "parameters") && !FeIs(word, "parameter")) FE_FAIL(p, "boundary %" PetscInt_FMT ": expected 'parameters 1'", id);
  p->s = end;
  PetscCall(FeReadInt(p, "the number of parameters", &np));
  FE_CHECK(p);
  if (np != 1) FE_FAIL(p, "boundary %" PetscInt_FMT " has %" PetscInt_FMT " parameters: ermorph's boundaries are wires (curves), 'parameters 1'", id, np);
  if (!FeAtEnd(p)) {
    FePeekWord(p, word, &end);
    PetscCall(FeUnsupported(p, word[0] ? word : "boundary attribute"));
    p->s += strlen(p->s);
  }
  for (PetscInt i = 0; i < p->nwire; i++)
    if (p->wid[i] == id) FE_FAIL(p, "boundary %" PetscInt_FMT " is defined twice (first on line %d)", id, p->wline[i]);
  if (p->nwire == p->maxwire) {
    p->maxwire = PetscMax(2 * p->maxwire, 4);
    PetscCall(PetscRealloc(p->maxwire * sizeof(PetscInt), &p->wid));
    PetscCall(PetscRealloc(p->maxwire * sizeof(int), &p->wline));
    PetscCall(PetscRealloc(3 * p->maxwire * sizeof(ErmExpr), &p->wx));
  }
  w           = p->nwire++;
  p->wid[w]   = id;
  p->wline[w] = p->line;
  for (int d = 0; d < 3; d++) p->wx[3 * w + d] = NULL;
  p->open_wire = w;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Is the line "x1: ...", "x2: ..." or "x3: ..."? */
PetscBool FeWireFormulaLine(FeParser *p)
{
  char        name[FE_NAME_LEN];
  const char *end;

  FePeekWord(p, name, &end);
  while (*end == ' ') end++;
  return (PetscBool)(*end == ':' && end[1] != '=' && (FeIs(name, "x1") || FeIs(name, "x2") || FeIs(name, "x3")));
}

PetscErrorCode FeWireFormula(FeParser *p)
{
  static const char *const var[] = {"p1"};
  char                     name[FE_NAME_LEN];
  const char              *end;
  const PetscInt           w = p->open_wire;
  int                      d;

  PetscFunctionBeginUser;
  FePeekWord(p, name, &end);
  d    = name[1] - '1';
  p->s = strchr(end, ':') + 1;
  if (p->wx[3 * w + d]) FE_FAIL(p, "boundary %" PetscInt_FMT " gives %s twice", p->wid[w], name);
  PetscCall(FeExprCompile(p, PETSC_FALSE, 1, var, &p->wx[3 * w + d]));
  FE_CHECK(p);
  if (!FeAtEnd(p)) FE_FAIL(p, "unexpected '%.20s' after the formula for %s", p->s, name);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A vertex given by its parameter on wire w: its position is the wire's there. */
PetscErrorCode FeVertexOnWire(FeParser *p, PetscInt v, PetscInt w, PetscReal param)
{
  PetscFunctionBeginUser;
  for (int d = 0; d < 3; d++) {
    if (!p->wx[3 * w + d]) FE_FAIL(p, "boundary %" PetscInt_FMT " (line %d) has no formula for x%d", p->wid[w], p->wline[w], d + 1);
    p->vx[3 * v + d] = ErmExprEvaluate(p->wx[3 * w + d], &param);
    if (PetscIsInfOrNanReal(p->vx[3 * v + d])) FE_FAIL(p, "vertex %" PetscInt_FMT ": boundary %" PetscInt_FMT "'s x%d is %g at parameter %g", p->vid[v], p->wid[w], d + 1, (double)p->vx[3 * v + d], (double)param);
  }
  p->vwire[v] = w;
  p->vpar[v]  = param;
  PetscFunctionReturn(PETSC_SUCCESS);
}

typedef struct {
  PetscInt n;
  ErmExpr *x; /* 3 n */
} FeWireCtx;

static PetscErrorCode FeWireEvaluate(void *ctx, PetscInt w, PetscReal p, PetscReal x[3])
{
  FeWireCtx *c = (FeWireCtx *)ctx;

  PetscFunctionBeginUser;
  for (int d = 0; d < 3; d++) x[d] = ErmExprEvaluate(c->x[3 * w + d], &p);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeWireCtxDestroy(void *ctx)
{
  FeWireCtx *c = (FeWireCtx *)ctx;

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < 3 * c->n; i++) PetscCall(ErmExprDestroy(&c->x[i]));
  PetscCall(PetscFree(c->x));
  PetscCall(PetscFree(c));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static const char *const FeWireVariable[] = {"p1"};

/* The compiled formulas as text, kept with the wires for checkpoints and .fe export. */
static PetscErrorCode FeWiresSetText(ErmWires wires, FeWireCtx *c)
{
  char **text;

  PetscFunctionBeginUser;
  PetscCall(PetscCalloc1(3 * c->n, &text));
  for (PetscInt i = 0; i < 3 * c->n; i++) PetscCall(ErmExprToString(c->x[i], FeWireVariable, &text[i]));
  PetscCall(ErmWiresSetFormulas(wires, (const char *const *)text));
  for (PetscInt i = 0; i < 3 * c->n; i++) PetscCall(PetscFree(text[i]));
  PetscCall(PetscFree(text));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmWiresCreateFromFormulas(MPI_Comm comm, PetscInt n, const char *const text[], ErmWires *wires)
{
  FeWireCtx *c;
  PetscBool  ok = PETSC_TRUE;
  char       msg[ERM_IO_MSG_LEN] = "";
  PetscInt   bad = -1;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&c));
  c->n = n;
  PetscCall(PetscCalloc1(3 * n, &c->x));
  for (PetscInt i = 0; i < 3 * n && ok; i++) {
    PetscCall(ErmExprParse(text[i], 1, FeWireVariable, &c->x[i], &ok, msg, sizeof(msg)));
    if (!ok) bad = i;
  }
  if (!ok) PetscCall(FeWireCtxDestroy(c));
  PetscCheck(ok, comm, PETSC_ERR_FILE_UNEXPECTED, "Boundary wire %" PetscInt_FMT ", x%d: '%s' is not a formula in p1 (%s)", bad / 3 + 1, (int)(bad % 3) + 1, text[bad], msg);
  PetscCall(ErmWiresCreate(n, FeWireEvaluate, c, FeWireCtxDestroy, wires));
  PetscCall(FeWiresSetText(*wires, c));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ bodies */

/* Body `body` (index) lists faces (file ids, signed): + the body is behind the face. */
PetscErrorCode FeBodyFaces(FeParser *p, PetscInt body, PetscInt nf, const PetscInt faces[])
{
  PetscFunctionBeginUser;
  if (!p->fbody) {
    PetscCall(PetscMalloc1(2 * p->nfc + 1, &p->fbody));
    for (PetscInt i = 0; i < 2 * p->nfc; i++) p->fbody[i] = -1;
  }
  for (PetscInt i = 0; i < nf; i++) {
    PetscInt loc, f, side = faces[i] > 0 ? 0 : 1;
    if (PetscFindInt(PetscAbsInt(faces[i]), p->nfc, p->fsort_id, &loc) || loc < 0) FE_FAIL(p, "body %" PetscInt_FMT " refers to face %" PetscInt_FMT ", which is not defined in 'faces'", p->bid[body], PetscAbsInt(faces[i]));
    f = p->fsort_idx[loc];
    if (p->fbody[2 * f + side] >= 0 && p->fbody[2 * f + side] != body)
      FE_FAIL(p, "face %" PetscInt_FMT " is listed %s in bodies %" PetscInt_FMT " and %" PetscInt_FMT ": a face has one body on each side", PetscAbsInt(faces[i]), side ? "negated" : "positive", p->bid[p->fbody[2 * f + side]], p->bid[body]);
    p->fbody[2 * f + side] = body;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Per output vertex (map: parser vertex -> mesh vertex, -1 dropped): the bodies of its faces and
   its wire. A vertex whose faces separate different bodies is refused with the file's ids. */
static PetscErrorCode FeBuildTags(FeParser *p, PetscInt nv, const PetscInt map[], ErmVertexTag **tags)
{
  PetscInt *from; /* the file face that set each vertex's bodies */

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(nv + 1, tags));
  PetscCall(PetscMalloc1(nv + 1, &from));
  for (PetscInt v = 0; v < nv; v++) {
    (*tags)[v].body[0] = (*tags)[v].body[1] = (*tags)[v].wire = -1;
    (*tags)[v].param                                          = 0;
    from[v]                                                   = -1;
  }
  for (PetscInt v = 0; v < p->nv; v++)
    if (map[v] >= 0 && p->vwire) {
      (*tags)[map[v]].wire  = p->vwire[v];
      (*tags)[map[v]].param = p->vpar[v];
    }
  for (PetscInt t = 0; t < p->nt && p->fbody && p->nbody > 1; t++) { /* one body: the global volume */
    const PetscInt f = p->tface[t], *b = &p->fbody[2 * f];
    for (int k = 0; k < 3; k++) {
      PetscInt      v  = p->tv[3 * t + k]; /* already mapped by FeFinish */
      ErmVertexTag *tg = &(*tags)[v];
      if (from[v] < 0) {
        from[v]    = f;
        tg->body[0] = b[0];
        tg->body[1] = b[1];
      } else if (tg->body[0] != b[0] || tg->body[1] != b[1]) {
        const PetscInt f0 = from[v];
        p->line           = p->fline[f];
        PetscCall(PetscFree(from));
        FE_FAIL(p, "faces %" PetscInt_FMT " and %" PetscInt_FMT " meet but do not separate the same bodies: each connected surface must have the same body on each side all over", p->fid[f0], p->fid[f]);
      }
    }
  }
  PetscCall(PetscFree(from));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Collective, after the mesh is built from rank 0's arrays (map, nv meaningful on rank 0): the
   file's bodies (when there are two or more) and wires go to the mesh. */
PetscErrorCode FeBodiesAndWiresToMesh(FeParser *p, MPI_Comm comm, PetscInt nv, const PetscInt map[], ErmMesh mesh)
{
  PetscMPIInt   rank;
  PetscInt      n[2] = {p->nbody > 1 ? p->nbody : 0, p->nwire};
  ErmVertexTag *tags = NULL;
  PetscBool     failed;
  char          msg[ERM_IO_MSG_LEN] = "";

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCallMPI(MPI_Bcast(n, 2, MPIU_INT, 0, comm));
  if (!n[0] && !n[1]) PetscFunctionReturn(PETSC_SUCCESS);
  if (rank == 0) {
    PetscCall(FeBuildTags(p, nv, map, &tags));
    for (PetscInt w = 0; w < p->nwire && !p->failed; w++)
      for (int d = 0; d < 3 && !p->failed; d++)
        if (!p->wx[3 * w + d]) {
          p->line = p->wline[w];
          PetscCall(FeFail(p, "boundary %" PetscInt_FMT " has no formula for x%d", p->wid[w], d + 1));
        }
    PetscCall(PetscStrncpy(msg, p->msg, sizeof(msg)));
  }
  failed = p->failed;
  PetscCall(ErmRaiseFromRoot(comm, failed, msg));
  if (n[0]) {
    PetscBool *has;
    PetscReal *vol;
    PetscCall(PetscMalloc2(n[0], &has, n[0], &vol));
    if (rank == 0) {
      PetscCall(PetscArraycpy(has, p->bhas, n[0]));
      PetscCall(PetscArraycpy(vol, p->bvol, n[0]));
    }
    PetscCallMPI(MPI_Bcast(has, (PetscMPIInt)n[0], MPIU_BOOL, 0, comm));
    PetscCallMPI(MPI_Bcast(vol, (PetscMPIInt)n[0], MPIU_REAL, 0, comm));
    PetscCall(ErmMeshSetBodies(mesh, n[0], has, vol));
    PetscCall(PetscFree2(has, vol));
  }
  if (n[1]) {
    FeWireCtx *c;
    ErmWires   wires;
    PetscCall(PetscNew(&c));
    c->n = n[1];
    PetscCall(PetscCalloc1(3 * n[1], &c->x));
    for (PetscInt i = 0; i < 3 * n[1]; i++) {
      if (rank == 0) {
        c->x[i]  = p->wx[i];
        p->wx[i] = NULL; /* the mesh's wires own it now */
      }
      PetscCall(ErmExprBcast(comm, &c->x[i]));
    }
    PetscCall(ErmWiresCreate(n[1], FeWireEvaluate, c, FeWireCtxDestroy, &wires));
    PetscCall(FeWiresSetText(wires, c));
    PetscCall(ErmMeshSetWires(mesh, wires));
    PetscCall(ErmWiresDestroy(&wires));
  }
  PetscCall(ErmMeshSetVertexTags(mesh, tags));
  PetscCall(PetscFree(tags));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode FeBodiesDestroy(FeParser *p)
{
  PetscFunctionBeginUser;
  PetscCall(ErmFreeArrays(&p->fsort_idx, &p->tface, &p->fbody, &p->bid, &p->bhas, &p->bvol, NULL));
  for (PetscInt i = 0; i < 3 * p->nwire; i++) PetscCall(ErmExprDestroy(&p->wx[i]));
  PetscCall(ErmFreeArrays(&p->wid, &p->wline, &p->wx, &p->vwire, &p->vpar, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}
