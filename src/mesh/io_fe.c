/* Surface Evolver datafile (.fe) import and export, for the membrane subset (docs/mesh.md). */
#include <ermorph/private/meshimpl.h>
#include <ctype.h>
#include <errno.h>

#ifndef ERM_VERSION
  #define ERM_VERSION "unknown"
#endif

#define FE_MSG_LEN  (PETSC_MAX_PATH_LEN * 2)
#define FE_NAME_LEN 64

typedef enum { FE_NONE, FE_VERTICES, FE_EDGES, FE_FACES, FE_BODIES } FeSection;

typedef struct {
  const char *path;
  char       *text; /* whole file, NUL-terminated */
  size_t      pos;
  int         pline;   /* physical line at pos */
  char       *buf;     /* current logical line: comments removed, continuations joined */
  size_t      bufcap;
  int         line;    /* first physical line of buf */
  const char *s;       /* cursor in buf */
  int         depth;   /* expression nesting, guards the recursion */
  PetscBool   failed;
  char        msg[FE_MSG_LEN];

  PetscInt   npar, maxpar;
  char     (*pname)[FE_NAME_LEN];
  PetscReal *pval;

  /* "// ermorph: cell Lx Ly Lz periodic px py pz", written by ErmMeshSaveFE */
  PetscBool has_pragma;
  int       pragma_line;
  PetscReal pragma_L[3];
  PetscBool pragma_periodic[3];

  PetscBool torus, have_periods;
  int       torus_line, periods_line;
  PetscReal period[9];

  FeSection section;

  PetscInt   nv, maxv;
  PetscInt  *vid, *vsort_id, *vsort_idx;
  PetscReal *vx;
  PetscBool *vfix;
  int       *vline;

  PetscInt   ne, maxe;
  PetscInt  *eid, *ev, *esort_id, *esort_idx;
  int       *ew, *eline;
  PetscBool *efix, *eused;

  PetscInt  nfc, maxfc; /* faces as given in the file */
  PetscInt *fid, *fsort_id;
  int      *fline;

  PetscInt   nt, maxt; /* triangles after splitting */
  PetscInt  *tv;
  ErmOffset *toff;

  PetscInt  nbody;
  int       body_line2;
  PetscBool has_volume;
  PetscReal volume;
} FeParser;

/* ------------------------------------------------------------------ errors */

static PetscErrorCode FeFail(FeParser *p, const char fmt[], ...)
{
  va_list ap;
  size_t  n;

  PetscFunctionBeginUser;
  if (p->failed) PetscFunctionReturn(PETSC_SUCCESS);
  p->failed = PETSC_TRUE;
  PetscCall(PetscSNPrintf(p->msg, sizeof(p->msg), "%s:%d: ", p->path, p->line));
  PetscCall(PetscStrlen(p->msg, &n));
  va_start(ap, fmt);
  /* C's %g: PETSc's would print 0 as "0." */
  (void)vsnprintf(p->msg + n, sizeof(p->msg) - n, fmt, ap);
  va_end(ap);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Report a file error and return from the calling parse function. */
#define FE_FAIL(p, ...) \
  do { \
    PetscCall(FeFail((p), __VA_ARGS__)); \
    PetscFunctionReturn(PETSC_SUCCESS); \
  } while (0)
#define FE_CHECK(p) \
  do { \
    if ((p)->failed) PetscFunctionReturn(PETSC_SUCCESS); \
  } while (0)

/* ------------------------------------------------------------------ logical lines */

static PetscErrorCode FeBufPut(FeParser *p, size_t *n, char c)
{
  PetscFunctionBeginUser;
  if (*n + 2 > p->bufcap) {
    p->bufcap = PetscMax(2 * p->bufcap, 256);
    PetscCall(PetscRealloc(p->bufcap, &p->buf));
  }
  p->buf[(*n)++] = c;
  p->buf[*n]     = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static void FePragma(FeParser *p, const char *c, int line)
{
  double L[3];
  int    per[3];

  /* only our own exact directive; any other comment is a comment */
  if (sscanf(c, "// ermorph: cell %lf %lf %lf periodic %d %d %d", &L[0], &L[1], &L[2], &per[0], &per[1], &per[2]) != 6) return;
  p->has_pragma  = PETSC_TRUE;
  p->pragma_line = line;
  for (int d = 0; d < 3; d++) {
    p->pragma_L[d]        = (PetscReal)L[d];
    p->pragma_periodic[d] = per[d] ? PETSC_TRUE : PETSC_FALSE;
  }
}

/* Next non-blank logical line into p->buf; *eof at the end of the file. */
static PetscErrorCode FeNextLine(FeParser *p, PetscBool *eof)
{
  const char *t = p->text;
  size_t      n;

  PetscFunctionBeginUser;
  *eof = PETSC_FALSE;
  for (;;) {
    PetscBool blank = PETSC_TRUE;
    if (!t[p->pos]) {
      *eof = PETSC_TRUE;
      PetscFunctionReturn(PETSC_SUCCESS);
    }
    n       = 0;
    p->line = p->pline;
    PetscCall(FeBufPut(p, &n, ' '));
    n = 0;
    while (t[p->pos]) {
      char c = t[p->pos];
      if (c == '\n') {
        p->pos++;
        p->pline++;
        break;
      }
      if (c == '/' && t[p->pos + 1] == '/') {
        FePragma(p, &t[p->pos], p->pline);
        while (t[p->pos] && t[p->pos] != '\n') p->pos++;
        continue;
      }
      if (c == '/' && t[p->pos + 1] == '*') {
        int start = p->pline;
        p->pos += 2;
        while (t[p->pos] && !(t[p->pos] == '*' && t[p->pos + 1] == '/')) {
          if (t[p->pos] == '\n') p->pline++;
          p->pos++;
        }
        if (!t[p->pos]) {
          p->line = start;
          FE_FAIL(p, "the comment '/*' opened here is never closed");
        }
        p->pos += 2;
        PetscCall(FeBufPut(p, &n, ' '));
        continue;
      }
      if (c == '\\') {
        /* a backslash at the end of a line joins the next one */
        size_t q = p->pos + 1;
        while (t[q] == ' ' || t[q] == '\t' || t[q] == '\r') q++;
        if (t[q] == '\n' || !t[q]) {
          p->pos = t[q] ? q + 1 : q;
          if (t[q]) p->pline++;
          PetscCall(FeBufPut(p, &n, ' '));
          continue;
        }
      }
      if (c == '\r' || c == '\t') c = ' ';
      if (!isspace((unsigned char)c)) blank = PETSC_FALSE;
      PetscCall(FeBufPut(p, &n, c));
      p->pos++;
    }
    if (!blank) break;
  }
  p->s = p->buf;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ lexing */

static void FeSkip(FeParser *p)
{
  while (*p->s && isspace((unsigned char)*p->s)) p->s++;
}

static PetscBool FeAtEnd(FeParser *p)
{
  FeSkip(p);
  return *p->s ? PETSC_FALSE : PETSC_TRUE;
}

static PetscBool FeIsIdentStart(char c) { return isalpha((unsigned char)c) || c == '_' ? PETSC_TRUE : PETSC_FALSE; }

/* Read an identifier at the cursor (after blanks) into name; empty if there is none. */
static void FePeekWord(FeParser *p, char name[FE_NAME_LEN], const char **end)
{
  const char *c = p->s;
  size_t      n = 0;

  while (*c && isspace((unsigned char)*c)) c++;
  name[0] = 0;
  if (FeIsIdentStart(*c) || (*c == '#' && FeIsIdentStart(c[1]))) {
    name[n++] = *c++;
    while (isalnum((unsigned char)*c) || *c == '_') {
      if (n < FE_NAME_LEN - 1) name[n++] = *c;
      c++;
    }
    name[n] = 0;
  }
  *end = c;
}

static PetscBool FeIs(const char a[], const char b[])
{
  PetscBool flg;

  if (PetscStrcasecmp(a, b, &flg)) return PETSC_FALSE;
  return flg;
}

static PetscErrorCode FeReadInt(FeParser *p, const char what[], PetscInt *v)
{
  char *end;
  long  l;

  PetscFunctionBeginUser;
  FeSkip(p);
  errno = 0;
  l     = strtol(p->s, &end, 10);
  if (end == p->s || errno || (*end && !isspace((unsigned char)*end))) FE_FAIL(p, "expected %s (an integer) at '%.20s'", what, p->s);
  p->s = end;
  *v   = (PetscInt)l;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ expressions */

static PetscBool FeFindParameter(FeParser *p, const char name[], PetscReal *v)
{
  for (PetscInt i = p->npar - 1; i >= 0; i--)
    if (FeIs(p->pname[i], name)) {
      if (v) *v = p->pval[i];
      return PETSC_TRUE;
    }
  return PETSC_FALSE;
}

typedef PetscReal (*FeFunc)(PetscReal);
static PetscReal FeAbs(PetscReal x) { return PetscAbsReal(x); }
static const struct {
  const char *name;
  FeFunc      f;
} FeFunctions[] = {
  {"sqrt", sqrt}, {"sin", sin}, {"cos", cos}, {"tan", tan}, {"atan", atan}, {"asin", asin}, {"acos", acos}, {"exp", exp}, {"log", log}, {"abs", FeAbs},
};

static FeFunc FeFindFunction(const char name[])
{
  for (size_t i = 0; i < sizeof(FeFunctions) / sizeof(FeFunctions[0]); i++)
    if (FeIs(FeFunctions[i].name, name)) return FeFunctions[i].f;
  return NULL;
}

/* Can the next token begin a coordinate expression (as opposed to an attribute keyword)? */
static PetscBool FeExprStarts(FeParser *p)
{
  char        name[FE_NAME_LEN];
  const char *end;
  char        c;

  FeSkip(p);
  c = *p->s;
  if (isdigit((unsigned char)c) || c == '.' || c == '(' || c == '-' || c == '+') return PETSC_TRUE;
  FePeekWord(p, name, &end);
  if (!name[0]) return PETSC_FALSE;
  return FeIs(name, "pi") || FeFindFunction(name) || FeFindParameter(p, name, NULL) ? PETSC_TRUE : PETSC_FALSE;
}

static PetscErrorCode FeExpr(FeParser *, PetscBool, PetscReal *);
static PetscErrorCode FeUnary(FeParser *, PetscReal *);

static PetscErrorCode FePrimary(FeParser *p, PetscReal *v)
{
  char        name[FE_NAME_LEN];
  const char *end;

  PetscFunctionBeginUser;
  FeSkip(p);
  if (*p->s == '(') {
    p->s++;
    PetscCall(FeExpr(p, PETSC_FALSE, v));
    FE_CHECK(p);
    FeSkip(p);
    if (*p->s != ')') FE_FAIL(p, "missing ')' in expression");
    p->s++;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (isdigit((unsigned char)*p->s) || *p->s == '.') {
    char *e;
    *v = (PetscReal)strtod(p->s, &e);
    if (e == p->s) FE_FAIL(p, "bad number at '%.20s'", p->s);
    p->s = e;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  FePeekWord(p, name, &end);
  if (!name[0]) FE_FAIL(p, "expected a number, a name or '(' at '%.20s'", *p->s ? p->s : "end of line");
  p->s = end;
  if (FeFindFunction(name)) {
    PetscReal a;
    FeSkip(p);
    if (*p->s != '(') FE_FAIL(p, "function '%s' needs an argument in parentheses", name);
    PetscCall(FePrimary(p, &a));
    FE_CHECK(p);
    *v = FeFindFunction(name)(a);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (FeIs(name, "pi")) {
    *v = PETSC_PI;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (!FeFindParameter(p, name, v)) FE_FAIL(p, "'%s' is not a number, a known function or a PARAMETER defined above", name);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FePower(FeParser *p, PetscReal *v)
{
  PetscFunctionBeginUser;
  PetscCall(FePrimary(p, v));
  FE_CHECK(p);
  FeSkip(p);
  if (*p->s == '^' || (p->s[0] == '*' && p->s[1] == '*')) {
    PetscReal e;
    p->s += *p->s == '^' ? 1 : 2;
    PetscCall(FeUnary(p, &e)); /* right associative: 2^3^2 = 2^9 */
    FE_CHECK(p);
    *v = PetscPowReal(*v, e);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeUnary(FeParser *p, PetscReal *v)
{
  PetscFunctionBeginUser;
  if (++p->depth > 200) FE_FAIL(p, "expression nested too deeply");
  FeSkip(p);
  if (*p->s == '-' || *p->s == '+') {
    PetscReal sign = *p->s == '-' ? -1 : 1;
    p->s++;
    PetscCall(FeUnary(p, v));
    *v *= sign;
  } else PetscCall(FePower(p, v));
  p->depth--;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeTerm(FeParser *p, PetscReal *v)
{
  PetscFunctionBeginUser;
  PetscCall(FeUnary(p, v));
  for (;;) {
    PetscReal r;
    char      op;
    FE_CHECK(p);
    FeSkip(p);
    op = *p->s;
    if (op != '*' && op != '/') break;
    p->s++;
    PetscCall(FeUnary(p, &r));
    FE_CHECK(p);
    *v = op == '*' ? *v * r : *v / r;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* In a list of expressions (coordinates, periods) "1 -2" is two numbers and "1 - 2" one, as in
   Surface Evolver: a sign after a blank and directly before its operand starts a new item. */
static PetscErrorCode FeExpr(FeParser *p, PetscBool list, PetscReal *v)
{
  PetscFunctionBeginUser;
  if (++p->depth > 200) FE_FAIL(p, "expression nested too deeply");
  PetscCall(FeTerm(p, v));
  for (;;) {
    PetscReal r;
    char      op;
    FE_CHECK(p);
    FeSkip(p);
    op = *p->s;
    if (op != '+' && op != '-') break;
    if (list && p->s > p->buf && isspace((unsigned char)p->s[-1]) && p->s[1] && !isspace((unsigned char)p->s[1])) break;
    p->s++;
    PetscCall(FeTerm(p, &r));
    FE_CHECK(p);
    *v = op == '+' ? *v + r : *v - r;
  }
  p->depth--;
  PetscFunctionReturn(PETSC_SUCCESS);
}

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
  PetscCall(PetscRealloc(p->maxe * sizeof(PetscBool), &p->eused));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeGrowTriangles(FeParser *p)
{
  PetscFunctionBeginUser;
  if (p->nt < p->maxt) PetscFunctionReturn(PETSC_SUCCESS);
  p->maxt = PetscMax(2 * p->maxt, 64);
  PetscCall(PetscRealloc(3 * p->maxt * sizeof(PetscInt), &p->tv));
  PetscCall(PetscRealloc(9 * p->maxt * sizeof(ErmOffset), &p->toff));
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

/* Why a construct is outside the subset, so the user knows what to change. */
static const char *FeWhy(const char kw[])
{
  if (FeIs(kw, "boundary") || FeIs(kw, "constraint") || FeIs(kw, "bare")) return "ermorph vertices are free points given by coordinates; parametrised boundaries and constraints have no equivalent";
  if (FeIs(kw, "quantity") || FeIs(kw, "method_instance") || FeIs(kw, "surface_energy") || FeIs(kw, "length_method_name") || FeIs(kw, "area_method_name") || FeIs(kw, "tension") || FeIs(kw, "density") || FeIs(kw, "pressure"))
    return "ermorph computes its own energy terms; set them with ermorph options";
  if (FeIs(kw, "string")) return "ermorph needs a 2-d surface (the SOAPFILM model)";
  if (FeIs(kw, "lagrange") || FeIs(kw, "quadratic") || FeIs(kw, "simplex_representation")) return "ermorph uses linear triangles given by vertices, edges and faces";
  if (FeIs(kw, "symmetry_group") || FeIs(kw, "symmetric_content")) return "only an orthorhombic TORUS cell is supported";
  if (FeIs(kw, "define") || FeIs(kw, "#define") || FeIs(kw, "#include")) return "attributes, macros and includes are not read; remove them or move them after 'read'";
  if (FeIs(kw, "space_dimension") || FeIs(kw, "surface_dimension") || FeIs(kw, "metric") || FeIs(kw, "conformal_metric") || FeIs(kw, "klein_metric")) return "ermorph works in flat 3-d space";
  return "not in the membrane subset ermorph reads: vertices, edges, faces, bodies, PARAMETER, TORUS, periods";
}

static PetscErrorCode FeRefuse(FeParser *p, const char kw[], const char where[])
{
  PetscFunctionBeginUser;
  FE_FAIL(p, "'%s'%s is not supported by ermorph (%s)", kw, where, FeWhy(kw));
}

/* Attributes after an element's data. Returns the fixed flag; refuses what it does not know. */
static PetscErrorCode FeAttributes(FeParser *p, const char elem[], PetscBool *fixed, PetscBool *has_volume, PetscReal *volume)
{
  char        name[FE_NAME_LEN];
  const char *end;

  PetscFunctionBeginUser;
  *fixed = PETSC_FALSE;
  while (!FeAtEnd(p)) {
    FePeekWord(p, name, &end);
    if (!name[0]) FE_FAIL(p, "unexpected '%.20s' in %s data", p->s, elem);
    p->s = end;
    if (FeIs(name, "fixed")) *fixed = PETSC_TRUE;
    else if (has_volume && FeIs(name, "volume")) {
      PetscCall(FeExpr(p, PETSC_TRUE, volume));
      FE_CHECK(p);
      *has_volume = PETSC_TRUE;
    } else if (FeIs(name, "original") || FeIs(name, "color") || FeIs(name, "frontcolor") || FeIs(name, "backcolor")) {
      /* display and bookkeeping only: skip the value */
      const char *c = p->s;
      while (*c && isspace((unsigned char)*c)) c++;
      if (!*c) FE_FAIL(p, "'%s' needs a value", name);
      while (*c && !isspace((unsigned char)*c)) c++;
      p->s = c;
      PetscCall(PetscInfo(NULL, "%s:%d: ignoring the display attribute '%s'\n", p->path, p->line, name));
    } else {
      char where[FE_NAME_LEN + 8];
      PetscCall(PetscSNPrintf(where, sizeof(where), " on %s", elem));
      PetscCall(FeRefuse(p, name, where));
      FE_CHECK(p);
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeParameter(FeParser *p)
{
  char        name[FE_NAME_LEN];
  const char *end;
  PetscReal   v;

  PetscFunctionBeginUser;
  FePeekWord(p, name, &end);
  if (!name[0]) FE_FAIL(p, "PARAMETER needs a name");
  p->s = end;
  if (FeIs(name, "pi") || FeFindFunction(name)) FE_FAIL(p, "PARAMETER '%s' would hide a built-in name", name);
  FeSkip(p);
  if (p->s[0] == ':' && p->s[1] == '=') p->s += 2;
  else if (p->s[0] == '=') p->s++;
  else FE_FAIL(p, "PARAMETER %s: expected '=' and a value", name);
  PetscCall(FeExpr(p, PETSC_FALSE, &v));
  FE_CHECK(p);
  if (!FeAtEnd(p)) {
    FePeekWord(p, name, &end);
    FE_FAIL(p, "unexpected '%.20s' after the PARAMETER value (only 'PARAMETER name = value' is supported)", p->s);
  }
  if (p->npar == p->maxpar) {
    p->maxpar = PetscMax(2 * p->maxpar, 16);
    PetscCall(PetscRealloc(p->maxpar * sizeof(*p->pname), &p->pname));
    PetscCall(PetscRealloc(p->maxpar * sizeof(PetscReal), &p->pval));
  }
  PetscCall(PetscStrncpy(p->pname[p->npar], name, FE_NAME_LEN));
  p->pval[p->npar++] = v;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Read n expressions, continuing on following lines if needed (periods, view_matrix). */
static PetscErrorCode FeReadNumbers(FeParser *p, PetscInt n, const char what[], PetscReal v[])
{
  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < n; i++) {
    if (FeAtEnd(p)) {
      PetscBool eof;
      PetscCall(FeNextLine(p, &eof));
      FE_CHECK(p);
      if (eof) FE_FAIL(p, "the file ends inside %s (%" PetscInt_FMT " numbers needed)", what, n);
    }
    if (!FeExprStarts(p)) FE_FAIL(p, "%s needs %" PetscInt_FMT " numbers; found '%.20s'", what, n, p->s);
    PetscCall(FeExpr(p, PETSC_TRUE, &v[i]));
    FE_CHECK(p);
  }
  if (!FeAtEnd(p)) FE_FAIL(p, "unexpected '%.20s' after %s", p->s, what);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeVertex(FeParser *p)
{
  PetscInt  id, nc = 0;
  PetscReal x[3] = {0, 0, 0};
  PetscBool fixed;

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
  PetscCall(FeAttributes(p, "vertices", &fixed, NULL, NULL));
  FE_CHECK(p);
  if (nc != 3) FE_FAIL(p, "vertex %" PetscInt_FMT " has %" PetscInt_FMT " coordinates; ermorph needs x y z", id, nc);
  for (int d = 0; d < 3; d++)
    if (PetscIsInfOrNanReal(x[d])) FE_FAIL(p, "vertex %" PetscInt_FMT " has a NaN or Inf coordinate (%g, %g, %g)", id, (double)x[0], (double)x[1], (double)x[2]);
  PetscCall(FeGrowVertices(p));
  p->vid[p->nv] = id;
  for (int d = 0; d < 3; d++) p->vx[3 * p->nv + d] = x[d];
  p->vfix[p->nv]  = fixed;
  p->vline[p->nv] = p->line;
  p->nv++;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeEdge(FeParser *p)
{
  PetscInt  id, t, h, a, b;
  int       w[3] = {0, 0, 0}, nw = 0;
  PetscBool fixed;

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
  PetscCall(FeAttributes(p, "edges", &fixed, NULL, NULL));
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
  p->eused[p->ne] = PETSC_FALSE;
  p->eline[p->ne] = p->line;
  p->ne++;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeFace(FeParser *p)
{
  PetscInt   id, n = 0, cap = 0, *loop = NULL;
  PetscBool  fixed = PETSC_FALSE;
  PetscInt  *cv  = NULL;
  int       *off = NULL;

  PetscFunctionBeginUser;
  PetscCall(FeReadInt(p, "a face number", &id));
  FE_CHECK(p);
  if (id <= 0) FE_FAIL(p, "face number %" PetscInt_FMT " must be positive", id);
  for (;;) {
    PetscInt e;
    FeSkip(p);
    if (!isdigit((unsigned char)*p->s) && !((*p->s == '-' || *p->s == '+') && isdigit((unsigned char)p->s[1]))) break;
    PetscCall(FeReadInt(p, "an edge number", &e));
    if (p->failed) break;
    if (n == cap) {
      cap = PetscMax(2 * cap, 8);
      PetscCall(PetscRealloc(cap * sizeof(PetscInt), &loop));
    }
    loop[n++] = e;
  }
  if (!p->failed) PetscCall(FeAttributes(p, "faces", &fixed, NULL, NULL));
  if (!p->failed && n < 3) PetscCall(FeFail(p, "face %" PetscInt_FMT " has %" PetscInt_FMT " edges; a face needs at least 3", id, n));
  if (!p->failed) {
    PetscCall(PetscMalloc1(n + 1, &cv));
    PetscCall(PetscMalloc1(3 * (n + 1), &off));
  }
  /* walk the loop: corner k is the tail of oriented edge k, its offset the wraps so far */
  for (PetscInt k = 0; k < n && !p->failed; k++) {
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
    p->eused[e] = PETSC_TRUE;
    if (fixed) p->efix[e] = PETSC_TRUE; /* marks its vertices fixed below */
  }
  if (!p->failed && cv[n] != cv[0]) PetscCall(FeFail(p, "face %" PetscInt_FMT ": its edge loop does not close (ends at vertex %" PetscInt_FMT ", started at %" PetscInt_FMT ")", id, p->vid[cv[n]], p->vid[cv[0]]));
  if (!p->failed && (off[3 * n] || off[3 * n + 1] || off[3 * n + 2])) PetscCall(FeFail(p, "face %" PetscInt_FMT ": edge wraps do not close up (sum %d %d %d)", id, off[3 * n], off[3 * n + 1], off[3 * n + 2]));
  if (!p->failed && n == 3) {
    PetscCall(FeGrowTriangles(p));
    for (int k = 0; k < 3; k++) {
      p->tv[3 * p->nt + k] = cv[k];
      for (int d = 0; d < 3; d++) p->toff[9 * p->nt + 3 * k + d] = (ErmOffset)off[3 * k + d];
    }
    p->nt++;
  } else if (!p->failed) {
    /* a polygon: fan around a new centre vertex at the unwrapped centroid, as Surface Evolver does */
    PetscInt  c;
    PetscReal L[3];
    for (int d = 0; d < 3; d++) L[d] = p->torus ? p->period[4 * d] : 0;
    PetscCall(FeGrowVertices(p));
    c = p->nv++;
    p->vid[c]   = -1;
    p->vfix[c]  = fixed;
    p->vline[c] = p->line;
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
  PetscCall(PetscFree(loop));
  PetscCall(PetscFree(cv));
  PetscCall(PetscFree(off));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeBody(FeParser *p)
{
  PetscInt  id, f;
  PetscBool fixed, has = PETSC_FALSE;
  PetscReal vol = 0;

  PetscFunctionBeginUser;
  PetscCall(FeReadInt(p, "a body number", &id));
  FE_CHECK(p);
  for (;;) {
    FeSkip(p);
    if (!isdigit((unsigned char)*p->s) && !((*p->s == '-' || *p->s == '+') && isdigit((unsigned char)p->s[1]))) break;
    PetscCall(FeReadInt(p, "a face number", &f));
    FE_CHECK(p);
    if (f == 0 || PetscFindInt(PetscAbsInt(f), p->nfc, p->fsort_id, &f) || f < 0) FE_FAIL(p, "body %" PetscInt_FMT " refers to a face that is not defined in 'faces'", id);
  }
  PetscCall(FeAttributes(p, "bodies", &fixed, &has, &vol));
  FE_CHECK(p);
  if (fixed) FE_FAIL(p, "'fixed' on a body is not supported by ermorph (use 'volume V')");
  p->nbody++;
  if (p->nbody == 1) {
    p->has_volume = has;
    p->volume     = vol;
  } else if (p->nbody == 2) p->body_line2 = p->line;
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
    PetscInt *idx;
    PetscCall(FeIndex(p, "face", p->nfc, p->fid, p->fline, &p->fsort_id, &idx));
    PetscCall(PetscFree(idx));
    FE_CHECK(p);
  }
  p->section = s;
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
    if (isdigit((unsigned char)*p->s)) {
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
      FE_CHECK(p);
      continue;
    }
    FePeekWord(p, kw, &end);
    if (!kw[0]) FE_FAIL(p, "unexpected '%.20s'", p->s);
    p->s = end;
    if (FeIs(kw, "read")) break; /* commands follow; not data */
    else if (FeIs(kw, "vertices")) PetscCall(FeEnterSection(p, FE_VERTICES, kw));
    else if (FeIs(kw, "edges")) PetscCall(FeEnterSection(p, FE_EDGES, kw));
    else if (FeIs(kw, "faces") || FeIs(kw, "facets")) PetscCall(FeEnterSection(p, FE_FACES, kw));
    else if (FeIs(kw, "bodies")) PetscCall(FeEnterSection(p, FE_BODIES, kw));
    else if (FeIs(kw, "parameter")) PetscCall(FeParameter(p));
    else if (FeIs(kw, "torus") || FeIs(kw, "torus_filled")) {
      if (p->section != FE_NONE) FE_FAIL(p, "'%s' must come before the vertices", kw);
      p->torus      = PETSC_TRUE;
      p->torus_line = p->line;
    } else if (FeIs(kw, "periods")) {
      int row;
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
    } else if (p->section == FE_NONE && (FeIs(kw, "soapfilm") || FeIs(kw, "linear") || FeIs(kw, "autopop"))) {
      if (!FeAtEnd(p)) FE_FAIL(p, "unexpected '%.20s' after '%s'", p->s, kw);
      PetscCall(PetscInfo(NULL, "%s:%d: '%s' is ermorph's model already; ignored\n", p->path, p->line, kw));
    } else if (p->section == FE_NONE && (FeIs(kw, "scale_factor") || FeIs(kw, "gravity_constant") || FeIs(kw, "temperature") || FeIs(kw, "autochop") || FeIs(kw, "zoom_radius") || FeIs(kw, "constraint_tolerance"))) {
      PetscReal v;
      /* evolver run controls: no geometry and no ermorph counterpart */
      FeSkip(p);
      if (*p->s == ':' || *p->s == '=') p->s += p->s[1] == '=' ? 2 : 1;
      PetscCall(FeReadNumbers(p, 1, kw, &v));
      FE_CHECK(p);
      PetscCall(PetscInfo(NULL, "%s:%d: ignoring '%s %g' (a Surface Evolver run control)\n", p->path, p->line, kw, (double)v));
    } else if (p->section == FE_NONE && FeIs(kw, "view_matrix")) {
      PetscReal v[16];
      PetscCall(FeReadNumbers(p, 16, "'view_matrix' (4 rows of 4)", v));
      FE_CHECK(p);
      PetscCall(PetscInfo(NULL, "%s:%d: ignoring 'view_matrix' (display only)\n", p->path, p->line));
    } else PetscCall(FeRefuse(p, kw, ""));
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
  if (!p->nfc) FE_FAIL(p, "no faces: ermorph reads triangulated surfaces (the 'faces' section)");
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Fixed edges fix their ends; vertices used by no face are dropped (they carry no surface). */
static PetscErrorCode FeFinish(FeParser *p, PetscInt *nv, PetscReal **x, PetscBool **fixed)
{
  PetscInt *map, n = 0, nunused_e = 0;

  PetscFunctionBeginUser;
  for (PetscInt e = 0; e < p->ne; e++) {
    if (!p->eused[e]) nunused_e++;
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
  *nv = n;
  PetscCall(PetscFree(map));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeParserDestroy(FeParser *p)
{
  PetscFunctionBeginUser;
  PetscCall(PetscFree(p->text));
  PetscCall(PetscFree(p->buf));
  PetscCall(PetscFree(p->pname));
  PetscCall(PetscFree(p->pval));
  PetscCall(PetscFree(p->vid));
  PetscCall(PetscFree(p->vsort_id));
  PetscCall(PetscFree(p->vsort_idx));
  PetscCall(PetscFree(p->vx));
  PetscCall(PetscFree(p->vfix));
  PetscCall(PetscFree(p->vline));
  PetscCall(PetscFree(p->eid));
  PetscCall(PetscFree(p->ev));
  PetscCall(PetscFree(p->esort_id));
  PetscCall(PetscFree(p->esort_idx));
  PetscCall(PetscFree(p->ew));
  PetscCall(PetscFree(p->eline));
  PetscCall(PetscFree(p->efix));
  PetscCall(PetscFree(p->eused));
  PetscCall(PetscFree(p->fid));
  PetscCall(PetscFree(p->fsort_id));
  PetscCall(PetscFree(p->fline));
  PetscCall(PetscFree(p->tv));
  PetscCall(PetscFree(p->toff));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Read a whole text file into a NUL-terminated buffer; *ok false with msg on failure. */
PETSC_INTERN PetscErrorCode ErmReadTextFile(const char path[], char **text, PetscBool *ok, char msg[], size_t len);
PetscErrorCode ErmReadTextFile(const char path[], char **text, PetscBool *ok, char msg[], size_t len)
{
  FILE  *fp = fopen(path, "rb");
  long   size;
  size_t got;

  PetscFunctionBeginUser;
  *ok   = PETSC_FALSE;
  *text = NULL;
  if (!fp) {
    PetscCall(PetscSNPrintf(msg, len, "Cannot open mesh file %s: %s", path, strerror(errno)));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (fseek(fp, 0, SEEK_END) || (size = ftell(fp)) < 0 || fseek(fp, 0, SEEK_SET)) {
    PetscCall(PetscSNPrintf(msg, len, "Cannot read mesh file %s: it is not a regular file", path));
    (void)fclose(fp);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(PetscMalloc1(size + 1, text));
  got           = fread(*text, 1, (size_t)size, fp);
  (*text)[got]  = 0;
  (void)fclose(fp);
  if (got != (size_t)size) {
    PetscCall(PetscSNPrintf(msg, len, "Cannot read mesh file %s: short read", path));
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

/* Collective: rank 0's verdict is raised on every rank, so mpiexec never hangs on a bad file. */
PETSC_INTERN PetscErrorCode ErmRaiseFromRoot(MPI_Comm comm, PetscBool failed, const char msg[]);
PetscErrorCode ErmRaiseFromRoot(MPI_Comm comm, PetscBool failed, const char msg[])
{
  int  flag = failed ? 1 : 0;
  char buf[FE_MSG_LEN];

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Bcast(&flag, 1, MPI_INT, 0, comm));
  if (!flag) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscStrncpy(buf, msg ? msg : "", sizeof(buf)));
  PetscCallMPI(MPI_Bcast(buf, sizeof(buf), MPI_CHAR, 0, comm));
  SETERRQ(comm, PETSC_ERR_FILE_UNEXPECTED, "%s", buf);
}

/* Hand the arrays (meaningful on rank 0) to a new mesh and set it up; frees the mesh on error. */
PETSC_INTERN PetscErrorCode ErmMeshBuildFromRoot(MPI_Comm, PetscInt, const PetscReal[], const PetscBool[], PetscInt, const PetscInt[], const ErmOffset[], PetscReal[3], PetscBool[3], ErmMesh *);
PetscErrorCode ErmMeshBuildFromRoot(MPI_Comm comm, PetscInt nv, const PetscReal x[], const PetscBool fixed[], PetscInt nf, const PetscInt fv[], const ErmOffset foff[], PetscReal L[3], PetscBool periodic[3], ErmMesh *mesh)
{
  PetscMPIInt    rank;
  PetscErrorCode ierr;
  int            per[3];

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  for (int d = 0; d < 3; d++) per[d] = periodic[d] ? 1 : 0;
  PetscCallMPI(MPI_Bcast(L, 3, MPIU_REAL, 0, comm));
  PetscCallMPI(MPI_Bcast(per, 3, MPI_INT, 0, comm));
  for (int d = 0; d < 3; d++) periodic[d] = per[d] ? PETSC_TRUE : PETSC_FALSE;
  if (rank) nv = nf = 0;
  PetscCall(ErmMeshCreate(comm, mesh));
  PetscCall(ErmMeshSetCell(*mesh, L, periodic));
  PetscCall(ErmMeshSetVertices(*mesh, nv, x, fixed));
  PetscCall(ErmMeshSetFaces(*mesh, nf, fv, foff));
  ierr = ErmMeshSetUp(*mesh);
  if (ierr) {
    PetscCall(ErmMeshDestroy(mesh));
    PetscCall(ierr);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshLoadFE(MPI_Comm comm, const char path[], ErmMesh *mesh)
{
  FeParser       p;
  PetscMPIInt    rank;
  PetscInt       nv = 0, nbody = 0;
  PetscReal     *x  = NULL, L[3] = {0, 0, 0}, vol[2] = {0, 0};
  PetscBool     *fixed = NULL, periodic[3] = {PETSC_FALSE, PETSC_FALSE, PETSC_FALSE}, ok, failed;
  int            body_line2 = 0;
  char           msg[FE_MSG_LEN];
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  *mesh = NULL;
  PetscCall(PetscMemzero(&p, sizeof(p)));
  p.path = path;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    PetscCall(ErmReadTextFile(path, &p.text, &ok, p.msg, sizeof(p.msg)));
    if (!ok) p.failed = PETSC_TRUE;
    else {
      p.pline = 1;
      PetscCall(FeParse(&p));
    }
    if (!p.failed) {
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
    if (!p.failed) PetscCall(FeFinish(&p, &nv, &x, &fixed));
    nbody      = p.nbody;
    vol[0]     = p.has_volume ? 1 : 0;
    vol[1]     = p.volume;
    body_line2 = p.body_line2;
  }
  failed = p.failed;
  PetscCall(PetscStrncpy(msg, p.msg, sizeof(msg)));
  if (failed) PetscCall(FeParserDestroy(&p));
  PetscCall(ErmRaiseFromRoot(comm, failed, msg));
  ierr = ErmMeshBuildFromRoot(comm, nv, x, fixed, p.nt, p.tv, p.toff, L, periodic, mesh);
  PetscCall(PetscFree(x));
  PetscCall(PetscFree(fixed));
  PetscCall(FeParserDestroy(&p));
  PetscCall(ierr);
  /* the surface is valid; now the one constraint ermorph can hold */
  PetscCallMPI(MPI_Bcast(&nbody, 1, MPIU_INT, 0, comm));
  PetscCallMPI(MPI_Bcast(&body_line2, 1, MPI_INT, 0, comm));
  PetscCallMPI(MPI_Bcast(vol, 2, MPIU_REAL, 0, comm));
  if (nbody > 1) {
    PetscCall(ErmMeshDestroy(mesh));
    SETERRQ(comm, PETSC_ERR_SUP, "%s:%d: %" PetscInt_FMT " bodies: ermorph holds at most one body volume (one closed membrane); split the file or remove the extra bodies", path, body_line2, nbody);
  }
  if (vol[0] != 0) PetscCall(ErmMeshSetTargetVolume(*mesh, PETSC_TRUE, vol[1]));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ export */

/* Whole mesh on rank 0 (the current layout); refuse clearly once meshes are distributed. */
PETSC_INTERN PetscErrorCode ErmMeshCheckOnRoot(ErmMesh, const char[]);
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

static char FeWrapSymbol(int w) { return w > 0 ? '+' : (w < 0 ? '-' : '*'); }

static PetscErrorCode ErmMeshSaveFESerial(ErmMesh m, const char path[])
{
  PetscMPIInt      rank;
  FILE            *fp = NULL;
  char             tmp[PETSC_MAX_PATH_LEN + 32];
  const PetscReal *x;
  PetscBool        torus = m->periodic[0] || m->periodic[1] || m->periodic[2];
  PetscReal        P[3];
  int              bad = 0;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshCheckOnRoot(m, ".fe"));
  PetscCheck(!m->ns_global, m->comm, PETSC_ERR_SUP, "Cannot write %s: Surface Evolver files have no tubule segments; this mesh has %" PetscInt_FMT " (save as .h5 instead)", path, m->ns_global);
  PetscCallMPI(MPI_Comm_rank(m->comm, &rank));
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  /* SE's torus is periodic in all three directions: a free direction gets a period far larger
     than the surface, and the ermorph cell line restores it on reading. */
  for (int d = 0; d < 3; d++) {
    PetscReal lo = PETSC_MAX_REAL, hi = -PETSC_MAX_REAL;
    P[d] = m->L[d];
    if (m->periodic[d]) continue;
    for (PetscInt v = 0; v < m->nv; v++) {
      lo = PetscMin(lo, x[3 * v + d]);
      hi = PetscMax(hi, x[3 * v + d]);
    }
    P[d] = m->nv ? 10 * (hi - lo + m->L[d]) : 1;
    if (!(P[d] > 0)) P[d] = 1;
  }
  /* SE wrap symbols encode one period per edge */
  for (PetscInt h = 0; rank == 0 && h < 3 * m->nf && !bad; h++)
    for (int d = 0; d < 3; d++) {
      int w = m->foff[3 * ErmHalfedgeNext(h) + d] - m->foff[3 * h + d];
      if (w > 1 || w < -1) bad = (int)(h / 3) + 1;
    }
  PetscCallMPI(MPI_Bcast(&bad, 1, MPI_INT, 0, m->comm));
  if (bad) {
    PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
    SETERRQ(m->comm, PETSC_ERR_SUP, "Cannot write %s: an edge of face %d spans more than one period, which Surface Evolver wrap symbols (+ - *) cannot express", path, bad);
  }
  PetscCall(ErmAtomicFileOpen(m->comm, path, &fp, tmp, sizeof(tmp)));
  if (rank == 0) {
    fprintf(fp, "// Surface Evolver datafile written by ermorph %s\n", ERM_VERSION);
    fprintf(fp, "// %" PetscInt_FMT " vertices, %" PetscInt_FMT " edges, %" PetscInt_FMT " triangles\n", m->nv, m->ne, m->nf);
    fprintf(fp, "// ermorph: cell %.17g %.17g %.17g periodic %d %d %d\n\n", (double)m->L[0], (double)m->L[1], (double)m->L[2], (int)m->periodic[0], (int)m->periodic[1], (int)m->periodic[2]);
    if (torus) {
      /* TORUS_FILLED would make SE drop one body's volume constraint, so a body needs TORUS */
      fprintf(fp, "%s\n\nperiods\n", m->has_target_volume ? "TORUS" : "TORUS_FILLED");
      fprintf(fp, "%.17g 0 0\n0 %.17g 0\n0 0 %.17g\n\n", (double)P[0], (double)P[1], (double)P[2]);
    }
    fprintf(fp, "vertices\n");
    for (PetscInt v = 0; v < m->nv; v++) fprintf(fp, "%" PetscInt_FMT " %.17g %.17g %.17g%s\n", v + 1, (double)x[3 * v], (double)x[3 * v + 1], (double)x[3 * v + 2], m->vflags[v] & ERM_VERTEX_FIXED ? " fixed" : "");
    fprintf(fp, "\nedges\n");
    for (PetscInt e = 0; e < m->ne; e++) {
      PetscInt h = m->edge_he[e], n = ErmHalfedgeNext(h);
      fprintf(fp, "%" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT, e + 1, m->fv[h] + 1, m->fv[n] + 1);
      if (torus)
        for (int d = 0; d < 3; d++) fprintf(fp, " %c", FeWrapSymbol(m->foff[3 * n + d] - m->foff[3 * h + d]));
      fprintf(fp, "\n");
    }
    /* each triangle as a loop from its corner 0: the reader puts corner 0 at offset 0, which
       moves the whole face by a lattice vector, the same surface */
    fprintf(fp, "\nfaces\n");
    for (PetscInt f = 0; f < m->nf; f++) {
      fprintf(fp, "%" PetscInt_FMT, f + 1);
      for (int k = 0; k < 3; k++) {
        PetscInt h = 3 * f + k, e = m->he_edge[h];
        fprintf(fp, " %" PetscInt_FMT, m->edge_he[e] == h ? e + 1 : -(e + 1));
      }
      fprintf(fp, "\n");
    }
    if (m->has_target_volume) {
      fprintf(fp, "\nbodies\n1");
      for (PetscInt f = 0; f < m->nf; f++) fprintf(fp, " %" PetscInt_FMT "%s", f + 1, (f + 1) % 16 ? "" : " \\\n ");
      fprintf(fp, " volume %.17g\n", (double)m->target_volume);
    }
    fprintf(fp, "\nread\n");
  }
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  PetscCall(ErmAtomicFileCommit(m->comm, fp, tmp, path));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Distributed meshes are gathered to rank 0 first. */
PetscErrorCode ErmMeshSaveFE(ErmMesh m, const char path[])
{
  PetscFunctionBeginUser;
  if (m->distributed) {
    ErmMesh whole;
    PetscCall(ErmMeshGather(m, &whole));
    PetscCall(ErmMeshSaveFESerial(whole, path));
    PetscCall(ErmMeshDestroy(&whole));
  } else PetscCall(ErmMeshSaveFESerial(m, path));
  PetscFunctionReturn(PETSC_SUCCESS);
}
