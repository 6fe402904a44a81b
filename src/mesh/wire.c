/* Boundary wires x(p): curves that boundary vertices are fixed on or slide along (Surface
   Evolver `boundary N parameters 1`; docs/mesh.md, "Bodies and wires"). A wire is a function
   given by its creator (the .fe reader evaluates the file's formulas); derivatives are central
   differences, accurate to ~1e-10 relative, which is what tangent directions and Newton's
   projection need. */
#include <ermorph/private/meshimpl.h>

struct _p_ErmWires {
  PetscInt        refct, n;
  ErmWireFunction f;
  void           *ctx;
  PetscErrorCode (*destroy)(void *);
  char          **text; /* 3 n formulas x1, x2, x3 in p1 (checkpoints, .fe export), or NULL */
};

PetscErrorCode ErmWiresCreate(PetscInt n, ErmWireFunction f, void *ctx, PetscErrorCode (*destroy)(void *), ErmWires *wires)
{
  ErmWires w;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&w));
  w->refct   = 1;
  w->n       = n;
  w->f       = f;
  w->ctx     = ctx;
  w->destroy = destroy;
  *wires     = w;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmWiresDestroy(ErmWires *wires)
{
  PetscFunctionBeginUser;
  if (!wires || !*wires) PetscFunctionReturn(PETSC_SUCCESS);
  if (--(*wires)->refct == 0) {
    if ((*wires)->destroy) PetscCall((*wires)->destroy((*wires)->ctx));
    for (PetscInt i = 0; (*wires)->text && i < 3 * (*wires)->n; i++) PetscCall(PetscFree((*wires)->text[i]));
    PetscCall(PetscFree((*wires)->text));
    PetscCall(PetscFree(*wires));
  }
  *wires = NULL;
  PetscFunctionReturn(PETSC_SUCCESS);
}

ERM_DEFINE_GETTER(ErmWiresGetSize, ErmWires, PetscInt, n)

PetscErrorCode ErmWiresSetFormulas(ErmWires w, const char *const text[])
{
  PetscFunctionBeginUser;
  if (!w->text) PetscCall(PetscCalloc1(3 * w->n, &w->text));
  for (PetscInt i = 0; i < 3 * w->n; i++) {
    PetscCall(PetscFree(w->text[i]));
    PetscCall(PetscStrallocpy(text[i], &w->text[i]));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmWiresGetFormula(ErmWires w, PetscInt wire, PetscInt d, const char **text)
{
  PetscFunctionBeginUser;
  PetscCheck(wire >= 0 && wire < w->n && d >= 0 && d < 3, PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE, "Wire %" PetscInt_FMT " of %" PetscInt_FMT ", coordinate %" PetscInt_FMT, wire + 1, w->n, d + 1);
  *text = w->text ? w->text[3 * wire + d] : NULL;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscReal ErmWireStep(PetscReal p, PetscReal rel) { return rel * (1 + PetscAbsReal(p)); }

PetscErrorCode ErmWiresEvaluate(ErmWires w, PetscInt wire, PetscReal p, PetscReal x[3], PetscReal dxdp[3])
{
  PetscFunctionBeginUser;
  PetscCheck(wire >= 0 && wire < w->n, PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE, "Wire %" PetscInt_FMT " of %" PetscInt_FMT, wire + 1, w->n);
  PetscCall(w->f(w->ctx, wire, p, x));
  if (dxdp) {
    PetscReal h = ErmWireStep(p, 1e-5), a[3], b[3];
    PetscCall(w->f(w->ctx, wire, p + h, a));
    PetscCall(w->f(w->ctx, wire, p - h, b));
    for (int d = 0; d < 3; d++) dxdp[d] = (a[d] - b[d]) / (2 * h);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Newton on phi(p) = |x(p) - y|^2 / 2: phi' = (x - y) . x', phi'' = x' . x' + (x - y) . x''
   (x'' by central difference); Gauss-Newton (phi'' = x' . x') where phi'' is not positive. */
PetscErrorCode ErmWiresProject(ErmWires w, PetscInt wire, const PetscReal y[3], PetscReal p0, PetscReal *p)
{
  PetscReal q = p0;

  PetscFunctionBeginUser;
  for (PetscInt it = 0; it < 100; it++) {
    PetscReal x[3], t[3], a[3], b[3], h = ErmWireStep(q, 1e-4), num = 0, den = 0, curv = 0, dq;
    PetscCall(ErmWiresEvaluate(w, wire, q, x, t));
    PetscCall(w->f(w->ctx, wire, q + h, a));
    PetscCall(w->f(w->ctx, wire, q - h, b));
    for (int d = 0; d < 3; d++) {
      num += (x[d] - y[d]) * t[d];
      den += t[d] * t[d];
      curv += (x[d] - y[d]) * (a[d] - 2 * x[d] + b[d]) / (h * h);
    }
    PetscCheck(den > 0, PETSC_COMM_SELF, PETSC_ERR_ARG_WRONG, "Wire %" PetscInt_FMT " has a zero tangent at parameter %g", wire + 1, (double)q);
    dq = den + curv > 0.1 * den ? -num / (den + curv) : -num / den;
    q += dq;
    if (PetscAbsReal(dq) <= 1e-15 * (1 + PetscAbsReal(q))) break;
  }
  *p = q;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSetWires(ErmMesh m, ErmWires w)
{
  PetscFunctionBeginUser;
  if (w) w->refct++;
  PetscCall(ErmWiresDestroy(&m->wires));
  m->wires = w;
  PetscFunctionReturn(PETSC_SUCCESS);
}

ERM_DEFINE_GETTER(ErmMeshGetWires, ErmMesh, ErmWires, wires)

/* Ghosts are projected too, from the same coordinates as their owners, so their parameters agree. */
PetscErrorCode ErmMeshProjectToWires(ErmMesh m)
{
  const PetscReal *xl;
  PetscScalar     *x;

  PetscFunctionBeginUser;
  if (!m->wires || !m->vtag) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmMeshGetLocalCoordinates(m, &xl));
  PetscCall(VecGetArray(m->X, &x));
  for (PetscInt v = 0; v < m->nv; v++) {
    ErmVertexTag *t = &m->vtag[v];
    PetscReal     y[3];
    if (t->wire < 0 || (m->vflags[v] & ERM_VERTEX_FIXED)) continue;
    PetscCall(ErmWiresProject(m->wires, t->wire, &xl[3 * v], t->param, &t->param));
    PetscCall(ErmWiresEvaluate(m->wires, t->wire, t->param, y, NULL));
    if (v < m->nv_owned)
      for (int d = 0; d < 3; d++) x[3 * v + d] = y[d];
  }
  PetscCall(VecRestoreArray(m->X, &x));
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &xl));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Setup check: wire vertices on their wires (a vertex given by coordinates or moved off its wire
   would otherwise relax somewhere else than the file says). */
PetscErrorCode ErmMeshCheckOnWires(ErmMesh m, const PetscReal x[], char *msg, size_t len, PetscBool *bad)
{
  PetscFunctionBeginUser;
  *bad = PETSC_FALSE;
  if (!m->vtag) PetscFunctionReturn(PETSC_SUCCESS);
  for (PetscInt v = 0; v < m->nv && !*bad; v++) {
    const ErmVertexTag *t = &m->vtag[v];
    PetscReal           y[3], dist = 0, size = 1;
    if (t->wire < 0) continue;
    PetscCheck(m->wires, PETSC_COMM_SELF, PETSC_ERR_ARG_WRONGSTATE, "Vertex %" PetscInt_FMT " lies on wire %" PetscInt_FMT ", but the mesh has no wires (ErmMeshSetWires)", v + 1, t->wire + 1);
    PetscCall(ErmWiresEvaluate(m->wires, t->wire, t->param, y, NULL));
    for (int d = 0; d < 3; d++) {
      dist += PetscSqr(x[3 * v + d] - y[d]);
      size = PetscMax(size, PetscAbsReal(y[d]));
    }
    if (PetscSqrtReal(dist) > 1e-8 * size) {
      PetscCall(PetscSNPrintf(msg, len, "vertex %" PetscInt_FMT " is %g away from wire %" PetscInt_FMT " at its parameter %g", v + 1, (double)PetscSqrtReal(dist), t->wire + 1, (double)t->param));
      *bad = PETSC_TRUE;
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The tag of a new vertex at the middle of the edge a-b (refinement, splits): the bodies of a; on a
   free edge whose ends lie on the same wire, the wire at the parameter midpoint. The parameter of
   b is taken as seen from a (projected from a's parameter), so a closed wire whose parameter jumps
   by a period between a and b (SE's rings: 5 pi/3 to 0) gives the midpoint on the short arc. On
   the wire, *onwire is true and x gets the midpoint's position. */
PetscErrorCode ErmVertexTagMidpoint(ErmWires w, const ErmVertexTag *a, const ErmVertexTag *b, PetscBool free_edge, const PetscReal xb[3], ErmVertexTag *mid, PetscReal x[3], PetscBool *onwire)
{
  PetscFunctionBeginUser;
  *mid       = *a;
  mid->wire  = -1;
  mid->param = 0;
  *onwire    = PETSC_FALSE;
  if (!w || !free_edge || a->wire < 0 || a->wire != b->wire) PetscFunctionReturn(PETSC_SUCCESS);
  {
    PetscReal pb, y[3], d = 0, s = 0;
    /* b's parameter near a's: Newton from a's parameter towards b's position */
    PetscCall(ErmWiresProject(w, a->wire, xb, a->param, &pb));
    PetscCall(ErmWiresEvaluate(w, a->wire, pb, y, NULL));
    for (int k = 0; k < 3; k++) d += PetscSqr(y[k] - xb[k]), s = PetscMax(s, PetscAbsReal(xb[k]));
    if (PetscSqrtReal(d) > 1e-8 * (1 + s)) pb = b->param; /* a local search that missed: the file's parameters */
    mid->wire  = a->wire;
    mid->param = 0.5 * (a->param + pb);
    PetscCall(ErmWiresEvaluate(w, a->wire, mid->param, x, NULL));
    *onwire = PETSC_TRUE;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}
