/* Surface Evolver datafile (.fe) import, for the membrane subset (docs/mesh.md): the file's
   structure (sections, elements, top-level keywords) and the mesh it describes. */
#include "io_fe.h"

/* ------------------------------------------------------------------ storage */

static PetscErrorCode FeGrowVertices(FeParser *p)
{
  PetscFunctionBeginUser;
  if (p->nv < p->maxv) PetscFunctionReturn(PETSC_SUCCESS);
  p->maxv = PetscMax(2 * p->maxv, 64);
  PetscCall(PetscRealloc(p->maxv * sizeof(PetscInt), &p->vid));
  PetscCall(PetscRealloc(3 * p->maxv * sizeof(PetscReal), &p->vx));
  PetscCall(PetscRealloc(p->maxv * sizeof(PetscBool), &p->vfix));
  PetscCall(PetscRealloc(p->maxv * sizeof(int), &p->vline));
  PetscCall(PetscRealloc(p->maxv * sizeof(PetscInt), &p->vwire));
  PetscCall(PetscRealloc(p->maxv * sizeof(PetscReal), &p->vpar));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeGrowEdges(FeParser *p)
{
  PetscFunctionBeginUser;
  if (p->ne < p->maxe) PetscFunctionReturn(PETSC_SUCCESS);
  p->maxe = PetscMax(2 * p->maxe, 64);
  PetscCall(PetscRealloc(p->maxe * sizeof(PetscInt), &p->eid));
  PetscCall(PetscRealloc(2 * p->maxe * sizeof(PetscInt), &p->ev));
  PetscCall(PetscRealloc(3 * p->maxe * sizeof(int), &p->ew));
  PetscCall(PetscRealloc(p->maxe * sizeof(int), &p->eline));
  PetscCall(PetscRealloc(p->maxe * sizeof(PetscBool), &p->efix));
  PetscCall(PetscRealloc(p->maxe * sizeof(PetscInt), &p->euse));
  PetscCall(PetscRealloc(3 * p->maxe * sizeof(PetscInt), &p->efaces));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeGrowTriangles(FeParser *p)
{
  PetscFunctionBeginUser;
  if (p->nt < p->maxt) PetscFunctionReturn(PETSC_SUCCESS);
  p->maxt = PetscMax(2 * p->maxt, 64);
  PetscCall(PetscRealloc(3 * p->maxt * sizeof(PetscInt), &p->tv));
  PetscCall(PetscRealloc(9 * p->maxt * sizeof(ErmOffset), &p->toff));
  PetscCall(PetscRealloc(p->maxt * sizeof(PetscInt), &p->tface));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Sorted copies of the ids, for lookup; duplicate ids are refused with both lines. */
static PetscErrorCode FeIndex(FeParser *p, const char what[], PetscInt n, const PetscInt id[], const int line[], PetscInt **sid, PetscInt **sidx)
{
  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(n, sid));
  PetscCall(PetscMalloc1(n, sidx));
  for (PetscInt i = 0; i < n; i++) {
    (*sid)[i]  = id[i];
    (*sidx)[i] = i;
  }
  PetscCall(PetscSortIntWithArray(n, *sid, *sidx));
  for (PetscInt i = 1; i < n; i++)
    if ((*sid)[i] == (*sid)[i - 1]) {
      PetscInt a = PetscMin((*sidx)[i], (*sidx)[i - 1]), b = PetscMax((*sidx)[i], (*sidx)[i - 1]);
      p->line = line[b];
      FE_FAIL(p, "%s %" PetscInt_FMT " is defined twice (first on line %d)", what, id[b], line[a]);
    }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscInt FeLookup(PetscInt n, const PetscInt sid[], const PetscInt sidx[], PetscInt id)
{
  PetscInt loc;

  if (!n || PetscFindInt(id, n, sid, &loc) || loc < 0) return -1;
  return sidx[loc];
}

/* ------------------------------------------------------------------ constructs */

/* Attributes after an element's data: 'fixed', a body's 'volume' and 'volconst', a vertex's or
   edge's 'boundary N' (boundary not NULL; -1 if absent), and display attributes (ignored). Any
   other attribute is reported as unsupported and ends the element's line; *unsupported tells the
   caller to skip its checks (the file is refused anyway). */
static PetscErrorCode FeAttributes(FeParser *p, PetscBool *fixed, PetscBool *has_volume, PetscReal *volume, PetscReal *volconst, PetscInt *boundary, PetscBool *unsupported)
{
  char        name[FE_NAME_LEN];
  const char *end;

  PetscFunctionBeginUser;
  *fixed       = PETSC_FALSE;
  *unsupported = PETSC_FALSE;
  if (boundary) *boundary = -1;
  while (!FeAtEnd(p)) {
    FePeekWord(p, name, &end);
    if (!name[0]) FE_FAIL(p, "unexpected '%.20s' after the element's numbers", p->s);
    p->s = end;
    if (FeIs(name, "fixed")) *fixed = PETSC_TRUE;
    else if (boundary && FeIs(name, "boundary")) {
      PetscCall(FeReadInt(p, "a boundary number", boundary));
      FE_CHECK(p);
    }
    else if (has_volume && (FeIs(name, "volume") || FeIs(name, "volconst"))) {
      PetscBool vc = FeIs(name, "volconst");
      PetscReal v;
      if (!FeExprStarts(p)) FE_FAIL(p, "'%s' needs a value", name);
      PetscCall(FeExpr(p, PETSC_TRUE, &v));
      FE_CHECK(p);
      if (PetscIsInfOrNanReal(v)) FE_FAIL(p, "the body's %s is %g; give a finite value", name, (double)v);
      if (vc) *volconst = v;
      else {
        *volume     = v;
        *has_volume = PETSC_TRUE;
      }
    } else if (FeIs(name, "original") || FeIs(name, "color") || FeIs(name, "frontcolor") || FeIs(name, "backcolor") || (has_volume && FeIs(name, "lagrange_multiplier"))) {
      /* display and bookkeeping only (a body's lagrange_multiplier, its pressure, is a result SE's
         dump writes): skip the value */
      const char *c = p->s;
      while (*c && isspace((unsigned char)*c)) c++;
      if (!*c) FE_FAIL(p, "'%s' needs a value", name);
      while (*c && !isspace((unsigned char)*c)) c++;
      p->s = c;
      PetscCall(FeIgnored(p, name));
    } else if (has_volume && FeIs(name, "centerofmass")) PetscCall(FeIgnored(p, name)); /* SE's dump: a display flag */
    else {
      PetscCall(FeUnsupported(p, name));
      *unsupported = PETSC_TRUE;
      p->s += strlen(p->s);
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeVertex(FeParser *p)
{
  PetscInt  id, nc = 0, boundary, w = -1;
  PetscReal x[3] = {0, 0, 0};
  PetscBool fixed, unsupported;

  PetscFunctionBeginUser;
  PetscCall(FeReadInt(p, "a vertex number", &id));
  FE_CHECK(p);
  if (id <= 0) FE_FAIL(p, "vertex number %" PetscInt_FMT " must be positive", id);
  while (FeExprStarts(p)) {
    PetscReal c;
    PetscCall(FeExpr(p, PETSC_TRUE, &c));
    FE_CHECK(p);
    if (nc < 3) x[nc] = c;
    nc++;
  }
  PetscCall(FeAttributes(p, &fixed, NULL, NULL, NULL, &boundary, &unsupported));
  FE_CHECK(p);
  if (unsupported) nc = boundary >= 0 ? 1 : 3; /* refused below */
  if (boundary >= 0) {
    PetscCall(FeLookupWire(p, boundary, &w));
    FE_CHECK(p);
    if (nc != 1) FE_FAIL(p, "vertex %" PetscInt_FMT " is on boundary %" PetscInt_FMT " and has %" PetscInt_FMT " numbers; give its parameter on the boundary (one number)", id, boundary, nc);
  } else if (nc != 3) FE_FAIL(p, "vertex %" PetscInt_FMT " has %" PetscInt_FMT " coordinates; ermorph needs x y z", id, nc);
  for (int d = 0; d < 3; d++)
    if (PetscIsInfOrNanReal(x[d])) FE_FAIL(p, "vertex %" PetscInt_FMT " has a NaN or Inf coordinate (%g, %g, %g)", id, (double)x[0], (double)x[1], (double)x[2]);
  PetscCall(FeGrowVertices(p));
  p->vid[p->nv] = id;
  for (int d = 0; d < 3; d++) p->vx[3 * p->nv + d] = x[d];
  p->vfix[p->nv]  = fixed;
  p->vline[p->nv] = p->line;
  p->vwire[p->nv] = -1;
  if (w >= 0) PetscCall(FeVertexOnWire(p, p->nv, w, x[0]));
  p->nv++;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeEdge(FeParser *p)
{
  PetscInt  id, t, h, a, b, boundary;
  int       w[3] = {0, 0, 0}, nw = 0;
  PetscBool fixed, unsupported;

  PetscFunctionBeginUser;
  PetscCall(FeReadInt(p, "an edge number", &id));
  FE_CHECK(p);
  if (id <= 0) FE_FAIL(p, "edge number %" PetscInt_FMT " must be positive", id);
  PetscCall(FeReadInt(p, "the edge's first vertex", &t));
  FE_CHECK(p);
  PetscCall(FeReadInt(p, "the edge's second vertex", &h));
  FE_CHECK(p);
  /* torus wrap symbols: '*' none, '+' / '-' the head is displaced by +/- one period */
  for (;;) {
    FeSkip(p);
    if (*p->s != '*' && *p->s != '+' && *p->s != '-') break;
    if (nw == 3) FE_FAIL(p, "edge %" PetscInt_FMT " has more than 3 wrap symbols", id);
    w[nw++] = *p->s == '+' ? 1 : (*p->s == '-' ? -1 : 0);
    p->s++;
  }
  if (nw && !p->torus) FE_FAIL(p, "edge %" PetscInt_FMT " has wrap symbols, but the file does not declare TORUS or TORUS_FILLED before it", id);
  if (nw && nw != 3) FE_FAIL(p, "edge %" PetscInt_FMT " has %d wrap symbols; give one of * + - for each of x y z", id, nw);
  /* an edge's boundary is implied by its ends (a free edge with both ends on one wire) */
  PetscCall(FeAttributes(p, &fixed, NULL, NULL, NULL, &boundary, &unsupported));
  FE_CHECK(p);
  a = FeLookup(p->nv, p->vsort_id, p->vsort_idx, t);
  b = FeLookup(p->nv, p->vsort_id, p->vsort_idx, h);
  if (a < 0 || b < 0) FE_FAIL(p, "edge %" PetscInt_FMT " refers to vertex %" PetscInt_FMT ", which is not defined in 'vertices'", id, a < 0 ? t : h);
  if (a == b && !w[0] && !w[1] && !w[2]) FE_FAIL(p, "edge %" PetscInt_FMT " starts and ends at vertex %" PetscInt_FMT, id, t);
  PetscCall(FeGrowEdges(p));
  p->eid[p->ne]        = id;
  p->ev[2 * p->ne]     = a;
  p->ev[2 * p->ne + 1] = b;
  for (int d = 0; d < 3; d++) p->ew[3 * p->ne + d] = w[d];
  p->efix[p->ne]  = fixed;
  p->euse[p->ne]  = 0;
  p->eline[p->ne] = p->line;
  p->ne++;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeFace(FeParser *p)
{
  PetscInt   id, n = 0, cap = 0, *loop = NULL;
  PetscBool  fixed = PETSC_FALSE, unsupported = PETSC_FALSE;
  PetscInt  *cv  = NULL;
  int       *off = NULL;

  PetscFunctionBeginUser;
  PetscCall(FeReadInt(p, "a face number", &id));
  FE_CHECK(p);
  if (id <= 0) FE_FAIL(p, "face number %" PetscInt_FMT " must be positive", id);
  for (;;) {
    PetscInt e;
    if (!FeIntStarts(p)) break;
    PetscCall(FeReadInt(p, "an edge number", &e));
    if (p->failed) break;
    if (n == cap) {
      cap = PetscMax(2 * cap, 8);
      PetscCall(PetscRealloc(cap * sizeof(PetscInt), &loop));
    }
    loop[n++] = e;
  }
  if (!p->failed) PetscCall(FeAttributes(p, &fixed, NULL, NULL, NULL, NULL, &unsupported));
  if (!p->failed && !unsupported && n < 3) PetscCall(FeFail(p, "face %" PetscInt_FMT " has %" PetscInt_FMT " edges; a face needs at least 3", id, n));
  if (!p->failed && !unsupported) {
    PetscCall(PetscMalloc1(n + 1, &cv));
    PetscCall(PetscMalloc1(3 * (n + 1), &off));
  }
  /* walk the loop: corner k is the tail of oriented edge k, its offset the wraps so far */
  for (PetscInt k = 0; k < n && !p->failed && !unsupported; k++) {
    PetscInt e = FeLookup(p->ne, p->esort_id, p->esort_idx, PetscAbsInt(loop[k])), tail, head;
    if (loop[k] == 0 || e < 0) {
      PetscCall(FeFail(p, "face %" PetscInt_FMT " refers to edge %" PetscInt_FMT ", which is not defined in 'edges'", id, PetscAbsInt(loop[k])));
      break;
    }
    tail = p->ev[2 * e + (loop[k] > 0 ? 0 : 1)];
    head = p->ev[2 * e + (loop[k] > 0 ? 1 : 0)];
    if (k == 0) {
      cv[0] = tail;
      for (int d = 0; d < 3; d++) off[d] = 0;
    } else if (cv[k] != tail) {
      PetscCall(FeFail(p, "face %" PetscInt_FMT ": edge %" PetscInt_FMT " does not start where edge %" PetscInt_FMT " ends (vertex %" PetscInt_FMT " vs %" PetscInt_FMT ")", id, loop[k], loop[k - 1], p->vid[tail], p->vid[cv[k]]));
      break;
    }
    cv[k + 1] = head;
    for (int d = 0; d < 3; d++) {
      int o = off[3 * k + d] + (loop[k] > 0 ? 1 : -1) * p->ew[3 * e + d];
      if (o > 100 || o < -100) {
        PetscCall(FeFail(p, "face %" PetscInt_FMT " wraps around the cell too many times", id));
        break;
      }
      off[3 * (k + 1) + d] = o;
    }
    if (p->euse[e] < 3) p->efaces[3 * e + p->euse[e]] = id;
    p->euse[e]++;
    if (fixed) p->efix[e] = PETSC_TRUE; /* marks its vertices fixed below */
  }
  if (unsupported) n = 0; /* topology not checked: the file is refused for the attribute */
  if (!p->failed && n && cv[n] != cv[0]) PetscCall(FeFail(p, "face %" PetscInt_FMT ": its edge loop does not close (ends at vertex %" PetscInt_FMT ", started at %" PetscInt_FMT ")", id, p->vid[cv[n]], p->vid[cv[0]]));
  if (!p->failed && n && (off[3 * n] || off[3 * n + 1] || off[3 * n + 2])) PetscCall(FeFail(p, "face %" PetscInt_FMT ": edge wraps do not close up (sum %d %d %d)", id, off[3 * n], off[3 * n + 1], off[3 * n + 2]));
  if (!p->failed && n == 3) {
    PetscCall(FeGrowTriangles(p));
    for (int k = 0; k < 3; k++) {
      p->tv[3 * p->nt + k] = cv[k];
      for (int d = 0; d < 3; d++) p->toff[9 * p->nt + 3 * k + d] = (ErmOffset)off[3 * k + d];
    }
    p->tface[p->nt] = p->nfc;
    p->nt++;
  } else if (!p->failed && n) {
    /* a polygon: fan around a new centre vertex at the unwrapped centroid, as Surface Evolver does */
    PetscInt  c;
    PetscReal L[3];
    for (int d = 0; d < 3; d++) L[d] = p->torus ? p->period[4 * d] : 0;
    PetscCall(FeGrowVertices(p));
    c = p->nv++;
    p->vid[c]   = -1;
    p->vfix[c]  = fixed;
    p->vline[c] = p->line;
    p->vwire[c] = -1;
    for (int d = 0; d < 3; d++) {
      PetscReal s = 0;
      for (PetscInt k = 0; k < n; k++) s += p->vx[3 * cv[k] + d] + L[d] * off[3 * k + d];
      p->vx[3 * c + d] = s / n;
    }
    for (PetscInt k = 0; k < n; k++) {
      PetscCall(FeGrowTriangles(p));
      p->tv[3 * p->nt]     = cv[k];
      p->tv[3 * p->nt + 1] = cv[k + 1];
      p->tv[3 * p->nt + 2] = c;
      for (int d = 0; d < 3; d++) {
        p->toff[9 * p->nt + d]     = (ErmOffset)off[3 * k + d];
        p->toff[9 * p->nt + 3 + d] = (ErmOffset)off[3 * (k + 1) + d];
        p->toff[9 * p->nt + 6 + d] = 0;
      }
      p->tface[p->nt] = p->nfc;
      p->nt++;
    }
  }
  if (!p->failed) {
    if (p->nfc == p->maxfc) {
      p->maxfc = PetscMax(2 * p->maxfc, 64);
      PetscCall(PetscRealloc(p->maxfc * sizeof(PetscInt), &p->fid));
      PetscCall(PetscRealloc(p->maxfc * sizeof(int), &p->fline));
    }
    p->fid[p->nfc]   = id;
    p->fline[p->nfc] = p->line;
    p->nfc++;
  }
  PetscCall(ErmFreeArrays(&loop, &cv, &off, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeBody(FeParser *p)
{
  PetscInt  id, f, loc, n = 0, cap = 0, *faces = NULL;
  PetscBool fixed, has = PETSC_FALSE, unsupported;
  PetscReal vol = 0, volconst = 0;

  PetscFunctionBeginUser;
  PetscCall(FeReadInt(p, "a body number", &id));
  FE_CHECK(p);
  for (;;) {
    if (!FeIntStarts(p)) break;
    PetscCall(FeReadInt(p, "a face number", &f));
    if (p->failed) break;
    if (f == 0 || PetscFindInt(PetscAbsInt(f), p->nfc, p->fsort_id, &loc) || loc < 0) {
      PetscCall(FeFail(p, "body %" PetscInt_FMT " refers to a face that is not defined in 'faces'", id));
      break;
    }
    if (n == cap) {
      cap = PetscMax(2 * cap, 16);
      PetscCall(PetscRealloc(cap * sizeof(PetscInt), &faces));
    }
    faces[n++] = f;
  }
  if (!p->failed) PetscCall(FeAttributes(p, &fixed, &has, &vol, &volconst, NULL, &unsupported));
  if (!p->failed && fixed) PetscCall(FeFail(p, "'fixed' on a body is not supported by ermorph (use 'volume V')"));
  if (!p->failed) {
    if (p->nbody == p->maxbody) {
      p->maxbody = PetscMax(2 * p->maxbody, 4);
      PetscCall(PetscRealloc(p->maxbody * sizeof(PetscInt), &p->bid));
      PetscCall(PetscRealloc(p->maxbody * sizeof(PetscBool), &p->bhas));
      PetscCall(PetscRealloc(p->maxbody * sizeof(PetscReal), &p->bvol));
    }
    p->bid[p->nbody]  = id;
    p->bhas[p->nbody] = has;
    p->bvol[p->nbody] = vol - volconst; /* SE adds volconst to the computed volume */
    PetscCall(FeBodyFaces(p, p->nbody, n, faces));
  }
  PetscCall(PetscFree(faces));
  FE_CHECK(p);
  p->nbody++;
  if (p->nbody == 1) {
    p->has_volume = has;
    p->volume     = vol;
    p->volconst   = volconst;
    p->body_line  = p->line;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Sections must come in Surface Evolver's order; index the previous one on leaving it. */
static PetscErrorCode FeEnterSection(FeParser *p, FeSection s, const char name[])
{
  PetscFunctionBeginUser;
  if (s <= p->section) FE_FAIL(p, "'%s' comes after a later section or is repeated; the order is vertices, edges, faces, bodies", name);
  if (s >= FE_EDGES && !p->vsort_id) {
    PetscCall(FeIndex(p, "vertex", p->nv, p->vid, p->vline, &p->vsort_id, &p->vsort_idx));
    FE_CHECK(p);
  }
  if (s >= FE_FACES && !p->esort_id) {
    PetscCall(FeIndex(p, "edge", p->ne, p->eid, p->eline, &p->esort_id, &p->esort_idx));
    FE_CHECK(p);
  }
  if (s >= FE_BODIES && !p->fsort_id) {
    PetscCall(FeIndex(p, "face", p->nfc, p->fid, p->fline, &p->fsort_id, &p->fsort_idx));
    FE_CHECK(p);
  }
  p->section = s;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Display and run controls: no geometry and no ermorph counterpart; skipped with one note. */
static const char *const FeControlsWithValue[] = {"scale_factor", "gravity_constant", "temperature", "autochop", "zoom_radius", "zoom_vertex", "constraint_tolerance", "integral_order", "integral_order_1d", "integral_order_2d", "total_time", "clip_coeff",
                                                  /* what SE's 'dump' writes of its state: allocation hints and the gradient step's scale */
                                                  "vertices_predicted", "edges_predicted", "facets_predicted", "facetedges_predicted", "bodies_predicted", "quantities_predicted", "method_instances_predicted", "scale", NULL};
static const char *const FeControls[]          = {"autopop", "runge_kutta", "keep_macros", "keep_originals", "effective_area", NULL};

static PetscBool FeInList(const char kw[], const char *const list[])
{
  for (PetscInt i = 0; list[i]; i++)
    if (FeIs(kw, list[i])) return PETSC_TRUE;
  return PETSC_FALSE;
}

/* Move to the next token, on this line or the following ones. */
static PetscErrorCode FeNextToken(FeParser *p, const char what[])
{
  PetscFunctionBeginUser;
  while (FeAtEnd(p)) {
    PetscBool eof;
    PetscCall(FeNextLine(p, &eof));
    FE_CHECK(p);
    if (eof) FE_FAIL(p, "the file ends inside %s", what);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* view_transforms / view_transform_generators: a count, then that many 4x4 matrices, each
   optionally after 'swap_colors'. Display only. */
static PetscErrorCode FeSkipMatrices(FeParser *p, const char kw[])
{
  PetscInt n;

  PetscFunctionBeginUser;
  PetscCall(FeReadInt(p, "the number of matrices", &n));
  FE_CHECK(p);
  if (n < 0 || n > 10000) FE_FAIL(p, "'%s %" PetscInt_FMT "': the number of matrices must be between 0 and 10000", kw, n);
  for (PetscInt i = 0; i < n; i++)
    for (int k = 0; k < 16; k++) {
      char        word[FE_NAME_LEN];
      const char *end;
      PetscReal   v;
      PetscCall(FeNextToken(p, kw));
      FE_CHECK(p);
      FePeekWord(p, word, &end);
      if (k == 0 && FeIs(word, "swap_colors")) {
        p->s = end;
        PetscCall(FeNextToken(p, kw));
        FE_CHECK(p);
      }
      if (!FeExprStarts(p)) FE_FAIL(p, "%s: expected a number at '%.20s'", kw, p->s);
      PetscCall(FeExpr(p, PETSC_TRUE, &v));
      FE_CHECK(p);
    }
  if (!FeAtEnd(p)) FE_FAIL(p, "unexpected '%.20s' after the matrices of '%s'", p->s, kw);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* After an unsupported top-level keyword: skip its line and, for a '{ ... }' block, up to the
   closing brace; lines such as "x1: ..." or "formula: ..." that follow are skipped as well. */
static PetscErrorCode FeSkipConstruct(FeParser *p)
{
  PetscInt open = 0;

  PetscFunctionBeginUser;
  p->skip_block = PETSC_TRUE;
  for (;;) {
    PetscBool eof;
    for (const char *c = p->s; *c; c++) open += *c == '{' ? 1 : (*c == '}' ? -1 : 0);
    p->s += strlen(p->s);
    if (open <= 0) break;
    PetscCall(FeNextLine(p, &eof));
    FE_CHECK(p);
    if (eof) break;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FePeriods(FeParser *p)
{
  int row;

  PetscFunctionBeginUser;
  if (p->section != FE_NONE) FE_FAIL(p, "'periods' must come before the vertices");
  p->periods_line = p->line;
  PetscCall(FeReadNumbers(p, 9, "'periods' (3 rows of 3)", p->period));
  FE_CHECK(p);
  p->have_periods = PETSC_TRUE;
  row             = p->line;
  p->line         = p->periods_line;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      if (i != j && p->period[3 * i + j] != 0) FE_FAIL(p, "period %d is (%g, %g, %g): ermorph's cell is orthorhombic, so period i must lie along axis i (non-orthorhombic periods are not supported)", i + 1, (double)p->period[3 * i], (double)p->period[3 * i + 1], (double)p->period[3 * i + 2]);
  for (int i = 0; i < 3; i++)
    if (!(p->period[4 * i] > 0) || PetscIsInfOrNanReal(p->period[4 * i])) FE_FAIL(p, "period %d is (%g, %g, %g): periods must be finite and positive along their axis", i + 1, (double)p->period[3 * i], (double)p->period[3 * i + 1], (double)p->period[3 * i + 2]);
  p->line = row;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeElement(FeParser *p)
{
  PetscFunctionBeginUser;
  switch (p->section) {
  case FE_VERTICES:
    PetscCall(FeVertex(p));
    break;
  case FE_EDGES:
    PetscCall(FeEdge(p));
    break;
  case FE_FACES:
    PetscCall(FeFace(p));
    break;
  case FE_BODIES:
    PetscCall(FeBody(p));
    break;
  default:
    FE_FAIL(p, "a numbered element outside 'vertices', 'edges', 'faces' or 'bodies'");
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A top-level keyword line (the cursor is after the keyword). */
static PetscErrorCode FeKeyword(FeParser *p, const char kw[])
{
  const int line = p->line; /* a control's values may run over several lines */

  PetscFunctionBeginUser;
  if (FeIs(kw, "vertices")) PetscCall(FeEnterSection(p, FE_VERTICES, kw));
  else if (FeIs(kw, "edges")) PetscCall(FeEnterSection(p, FE_EDGES, kw));
  else if (FeIs(kw, "faces") || FeIs(kw, "facets")) PetscCall(FeEnterSection(p, FE_FACES, kw));
  else if (FeIs(kw, "bodies")) PetscCall(FeEnterSection(p, FE_BODIES, kw));
  else if (FeIs(kw, "parameter")) PetscCall(FeParameter(p));
  else if (FeIs(kw, "boundary")) PetscCall(FeBoundary(p));
  else if (FeIs(kw, "torus") || FeIs(kw, "torus_filled")) {
    if (p->section != FE_NONE) FE_FAIL(p, "'%s' must come before the vertices", kw);
    p->torus      = PETSC_TRUE;
    p->torus_line = p->line;
  } else if (FeIs(kw, "periods")) PetscCall(FePeriods(p));
  else if (FeIs(kw, "soapfilm") || FeIs(kw, "linear")) {
    if (!FeAtEnd(p)) FE_FAIL(p, "unexpected '%.20s' after '%s'", p->s, kw);
    PetscCall(PetscInfo(NULL, "%s:%d: '%s' is ermorph's model already; ignored\n", p->path, p->line, kw));
  } else if (FeInList(kw, FeControlsWithValue)) {
    PetscReal v;
    FeSkip(p);
    if (*p->s == '=') p->s++;
    else if (p->s[0] == ':' && p->s[1] == '=') p->s += 2;
    PetscCall(FeReadNumbers(p, 1, kw, &v));
    p->line = line;
    PetscCall(FeIgnored(p, kw));
  } else if (FeInList(kw, FeControls)) {
    if (!FeAtEnd(p)) FE_FAIL(p, "unexpected '%.20s' after '%s'", p->s, kw);
    p->line = line;
    PetscCall(FeIgnored(p, kw));
  } else if (FeIs(kw, "slice_coeff")) {
    /* SE's dump: the display slice plane, slice_coeff = { a, b, c, d } */
    PetscReal v[4];
    FeSkip(p);
    if (*p->s == '=') p->s++;
    FeSkip(p);
    if (*p->s != '{') FE_FAIL(p, "'slice_coeff': expected '{' at '%.20s'", p->s);
    p->s++;
    for (int k = 0; k < 4; k++) {
      FeSkip(p);
      if (!FeExprStarts(p)) FE_FAIL(p, "'slice_coeff': expected 4 numbers in braces at '%.20s'", p->s);
      PetscCall(FeExpr(p, PETSC_TRUE, &v[k]));
      FE_CHECK(p);
    }
    FeSkip(p);
    if (*p->s != '}') FE_FAIL(p, "'slice_coeff': expected '}' at '%.20s'", p->s);
    p->s++;
    p->line = line;
    PetscCall(FeIgnored(p, kw));
  } else if (FeIs(kw, "view_matrix")) {
    PetscReal v[16];
    PetscCall(FeReadNumbers(p, 16, "'view_matrix' (4 rows of 4)", v));
    p->line = line;
    PetscCall(FeIgnored(p, kw));
  } else if (FeIs(kw, "view_transforms") || FeIs(kw, "view_transform_generators")) {
    PetscCall(FeSkipMatrices(p, kw));
    p->line = line;
    PetscCall(FeIgnored(p, kw));
  } else {
    PetscCall(FeUnsupported(p, kw));
    PetscCall(FeSkipConstruct(p));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeParse(FeParser *p)
{
  PetscBool eof;

  PetscFunctionBeginUser;
  for (;;) {
    char        kw[FE_NAME_LEN];
    const char *end;

    PetscCall(FeNextLine(p, &eof));
    FE_CHECK(p);
    if (eof) break;
    FeSkip(p);
    /* lines that belong to an unsupported construct above */
    if (p->skip_block && (FeIsContinuation(p) || (p->section == FE_NONE && FeIntStarts(p)))) continue;
    p->skip_block = PETSC_FALSE;
    if (p->open_wire >= 0 && FeWireFormulaLine(p)) {
      PetscCall(FeWireFormula(p));
      FE_CHECK(p);
      continue;
    }
    p->open_wire = -1;
    if (FeIntStarts(p)) {
      PetscCall(FeElement(p));
      FE_CHECK(p);
      continue;
    }
    FePeekWord(p, kw, &end);
    if (!kw[0]) FE_FAIL(p, "unexpected '%.20s'", p->s);
    p->s = end;
    if (FeIs(kw, "read")) break; /* commands follow; not data */
    PetscCall(FeKeyword(p, kw));
    FE_CHECK(p);
  }
  if (p->section < FE_BODIES) {
    PetscCall(FeEnterSection(p, FE_BODIES, "end of data"));
    FE_CHECK(p);
  }
  if (p->torus && !p->have_periods) {
    p->line = p->torus_line;
    FE_FAIL(p, "TORUS needs 'periods' (3 rows of 3 numbers)");
  }
  if (!p->torus && p->have_periods) {
    p->line = p->periods_line;
    FE_FAIL(p, "'periods' is given but the file does not declare TORUS or TORUS_FILLED");
  }
  if (!p->nfc && !p->unsupported.n) FE_FAIL(p, "no faces: ermorph reads triangulated surfaces (the 'faces' section)");
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Edges of three or more faces are junctions (foams, films on frames): name the file's own ids. */
static PetscErrorCode FeCheckJunctions(FeParser *p)
{
  PetscInt first = -1, n = 0;
  char     more[64] = "";

  PetscFunctionBeginUser;
  for (PetscInt e = 0; e < p->ne; e++)
    if (p->euse[e] >= 3) {
      if (first < 0) first = e;
      n++;
    }
  if (first < 0) PetscFunctionReturn(PETSC_SUCCESS);
  p->line = p->eline[first];
  if (n > 1) PetscCall(PetscSNPrintf(more, sizeof(more), ", and so are %" PetscInt_FMT " more edges", n - 1));
  FE_FAIL(p, "edge %" PetscInt_FMT " is shared by %" PetscInt_FMT " faces (%" PetscInt_FMT ", %" PetscInt_FMT ", %" PetscInt_FMT "%s)%s: edges shared by three or more faces are junctions (foams, films on frames), which ermorph does not support", p->eid[first], p->euse[first], p->efaces[3 * first], p->efaces[3 * first + 1], p->efaces[3 * first + 2], p->euse[first] > 3 ? ", ..." : "", more);
}

/* Fixed edges fix their ends; vertices used by no face are dropped (they carry no surface). */
static PetscErrorCode FeFinish(FeParser *p, PetscInt *nv, PetscReal **x, PetscBool **fixed, PetscInt **vmap)
{
  PetscInt *map, n = 0, nunused_e = 0;

  PetscFunctionBeginUser;
  for (PetscInt e = 0; e < p->ne; e++) {
    if (!p->euse[e]) nunused_e++;
    else if (p->efix[e]) p->vfix[p->ev[2 * e]] = p->vfix[p->ev[2 * e + 1]] = PETSC_TRUE;
  }
  if (nunused_e) PetscCall(PetscInfo(NULL, "%s: %" PetscInt_FMT " edges belong to no face; ignored\n", p->path, nunused_e));
  PetscCall(PetscMalloc1(p->nv, &map));
  for (PetscInt v = 0; v < p->nv; v++) map[v] = -1;
  for (PetscInt i = 0; i < 3 * p->nt; i++) map[p->tv[i]] = 0;
  for (PetscInt v = 0; v < p->nv; v++)
    if (!map[v]) map[v] = n++;
  if (n < p->nv) PetscCall(PetscInfo(NULL, "%s: %" PetscInt_FMT " vertices belong to no face; dropped\n", p->path, p->nv - n));
  PetscCall(PetscMalloc1(3 * n, x));
  PetscCall(PetscMalloc1(n, fixed));
  for (PetscInt v = 0; v < p->nv; v++)
    if (map[v] >= 0) {
      for (int d = 0; d < 3; d++) (*x)[3 * map[v] + d] = p->vx[3 * v + d];
      (*fixed)[map[v]] = p->vfix[v];
    }
  for (PetscInt i = 0; i < 3 * p->nt; i++) p->tv[i] = map[p->tv[i]];
  *nv   = n;
  *vmap = map;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeParserDestroy(FeParser *p)
{
  PetscFunctionBeginUser;
  PetscCall(PetscFree(p->text));
  PetscCall(FeLexDestroy(p));
  PetscCall(FeBodiesDestroy(p));
  PetscCall(ErmFreeArrays(&p->vid, &p->vsort_id, &p->vsort_idx, &p->vx, &p->vfix, &p->vline, &p->eid, &p->ev, &p->esort_id, &p->esort_idx, &p->ew, &p->eline, &p->efix, &p->euse, &p->efaces, &p->fid, &p->fsort_id, &p->fline, &p->tv, &p->toff, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshLoadFE(MPI_Comm comm, const char path[], ErmMesh *mesh)
{
  FeParser       p;
  PetscMPIInt    rank;
  PetscInt       nv = 0, nbody = 0, *vmap = NULL;
  PetscReal     *x  = NULL, L[3] = {0, 0, 0}, vol[2] = {0, 0};
  PetscBool     *fixed = NULL, periodic[3] = {PETSC_FALSE, PETSC_FALSE, PETSC_FALSE}, ok, failed;
  PetscInt       body_line  = 0;
  char           msg[ERM_IO_MSG_LEN];
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  *mesh = NULL;
  PetscCall(PetscMemzero(&p, sizeof(p)));
  p.path      = path;
  p.open_wire = -1;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    PetscCall(ErmReadTextFile(path, &p.text, &ok, p.msg, sizeof(p.msg)));
    if (!ok) p.failed = PETSC_TRUE;
    else {
      p.pline = 1;
      PetscCall(FeParse(&p));
    }
    if (!p.failed && !p.unsupported.n) PetscCall(FeCheckJunctions(&p));
    if (!p.failed && !p.unsupported.n) {
      for (int d = 0; d < 3; d++) {
        periodic[d] = p.torus;
        L[d]        = p.torus ? p.period[4 * d] : 0;
      }
      if (p.has_pragma) {
        /* our own export: restores non-periodic directions and the cell of a non-torus mesh */
        p.line = p.pragma_line;
        for (int d = 0; d < 3 && !p.failed; d++) {
          if (p.pragma_periodic[d] && (!p.torus || p.pragma_L[d] != L[d]))
            PetscCall(FeFail(&p, "the '// ermorph: cell' line disagrees with %s; delete that line if you edited the cell", p.torus ? "'periods'" : "the file (no TORUS)"));
          periodic[d] = p.pragma_periodic[d];
          L[d]        = p.pragma_L[d];
        }
      }
    }
    if (!p.failed && !p.unsupported.n) PetscCall(FeFinish(&p, &nv, &x, &fixed, &vmap));
    nbody = p.nbody;
    /* SE's volconst is added to the computed volume: the surface itself encloses volume - volconst */
    vol[0]     = p.has_volume ? 1 : 0;
    vol[1]     = p.volume - p.volconst;
    body_line  = p.body_line;
  }
  failed = (PetscBool)(p.failed || p.unsupported.n);
  if (failed) PetscCall(FeMessage(&p, msg, sizeof(msg)));
  else if (rank == 0) PetscCall(FeNoteIgnored(&p));
  if (failed) PetscCall(FeParserDestroy(&p));
  PetscCall(ErmRaiseFromRoot(comm, failed, msg));
  ierr = ErmMeshBuildFromRoot(comm, path, nv, x, fixed, p.nt, p.tv, p.toff, L, periodic, mesh);
  PetscCall(PetscFree(x));
  PetscCall(PetscFree(fixed));
  /* the surface is valid; now its bodies and wires (several bodies: io_fe_bodies.c) */
  if (!ierr) ierr = FeBodiesAndWiresToMesh(&p, comm, nv, vmap, *mesh);
  if (ierr) PetscCall(ErmMeshDestroy(mesh));
  PetscCall(PetscFree(vmap));
  PetscCall(FeParserDestroy(&p));
  PetscCall(ierr);
  PetscCallMPI(MPI_Bcast(&nbody, 1, MPIU_INT, 0, comm));
  PetscCallMPI(MPI_Bcast(vol, 2, MPIU_REAL, 0, comm));
  if (nbody == 1 && vol[0] != 0) {
    PetscInt nbe;
    PetscCall(ErmMeshGetSizes(*mesh, NULL, NULL, &nbe, NULL));
    PetscCallMPI(MPI_Bcast(&body_line, 1, MPIU_INT, 0, comm));
    if (nbe) {
      /* an open body: SE's volume is Int z dx dy + volconst (src/mesh/volume.c, "Content volume"),
         held exactly when the boundary does not move; a torus has SE's other volume formula */
      const uint8_t *flags;
      PetscInt       loose = PETSC_MAX_INT, nl; /* the whole mesh is on rank 0: its numbers are ermorph's */
      PetscBool      torus = (PetscBool)((*mesh)->periodic[0] || (*mesh)->periodic[1] || (*mesh)->periodic[2]);
      PetscCall(ErmMeshGetVertexFlags(*mesh, &flags));
      for (PetscInt v = 0; v < (*mesh)->nv_owned && loose == PETSC_MAX_INT; v++)
        if ((flags[v] & ERM_VERTEX_EDGE) && !(flags[v] & ERM_VERTEX_FIXED)) loose = v;
      PetscCall(MPIU_Allreduce(&loose, &nl, 1, MPIU_INT, MPI_MIN, comm));
      if (torus || nl != PETSC_MAX_INT) {
        PetscCall(ErmMeshDestroy(mesh));
        PetscCheck(!torus, comm, PETSC_ERR_SUP, "%s:%" PetscInt_FMT ": the body is bounded by an open surface (%" PetscInt_FMT " boundary edges) in a periodic cell; ermorph holds Surface Evolver's z dx dy volume of an open body only outside a TORUS", path, body_line, nbe);
        SETERRQ(comm, PETSC_ERR_SUP, "%s:%" PetscInt_FMT ": the body is bounded by an open surface whose boundary moves (vertex %" PetscInt_FMT " is on a boundary edge and not fixed); ermorph holds Surface Evolver's z dx dy volume of an open body only with a fixed boundary", path, body_line, nl + 1);
      }
      PetscCall(ErmMeshSetContentVolume(*mesh, PETSC_TRUE));
    }
    PetscCall(ErmMeshSetTargetVolume(*mesh, PETSC_TRUE, vol[1]));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

