/* Surface Evolver datafiles: the lexical layer (logical lines, #define macros, words, integers)
   and the expression compiler. */
#include "io_fe.h"
#include <errno.h>

/* ------------------------------------------------------------------ errors */

PetscErrorCode FeFail(FeParser *p, const char fmt[], ...)
{
  va_list ap;

  PetscFunctionBeginUser;
  if (p->failed) PetscFunctionReturn(PETSC_SUCCESS);
  p->failed = PETSC_TRUE;
  va_start(ap, fmt);
  ErmFileLineMessage(p->msg, sizeof(p->msg), p->path, p->line, fmt, ap);
  va_end(ap);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ logical lines */

/* SE's datafile whitespace: blanks, commas, semicolons and colons (but not the ':' of ':='). */
static PetscBool FeBlank(const char *c)
{
  return isspace((unsigned char)*c) || *c == ',' || *c == ';' || (*c == ':' && c[1] != '=') ? PETSC_TRUE : PETSC_FALSE;
}

static PetscBool FeIsIdentStart(char c)
{
  return isalpha((unsigned char)c) || c == '_' ? PETSC_TRUE : PETSC_FALSE;
}
static PetscBool FeIsIdentChar(char c)
{
  return isalnum((unsigned char)c) || c == '_' ? PETSC_TRUE : PETSC_FALSE;
}

static PetscErrorCode FeBufReserve(FeParser *p, size_t need)
{
  PetscFunctionBeginUser;
  if (need <= p->bufcap) PetscFunctionReturn(PETSC_SUCCESS);
  p->bufcap = PetscMax(2 * p->bufcap, PetscMax(need, 256));
  PetscCall(PetscRealloc(p->bufcap, &p->buf));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeBufPut(FeParser *p, size_t *n, char c)
{
  PetscFunctionBeginUser;
  PetscCall(FeBufReserve(p, *n + 2));
  p->buf[(*n)++] = c;
  p->buf[*n]     = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static void FePragma(FeParser *p, const char *c, int line)
{
  double L[3], per[3];

  /* only our own exact directive; any other comment is a comment */
  if (sscanf(c, "// ermorph: cell %lf %lf %lf periodic %lf %lf %lf", &L[0], &L[1], &L[2], &per[0], &per[1], &per[2]) != 6) return;
  p->has_pragma  = PETSC_TRUE;
  p->pragma_line = line;
  for (int d = 0; d < 3; d++) {
    p->pragma_L[d]        = (PetscReal)L[d];
    p->pragma_periodic[d] = per[d] != 0 ? PETSC_TRUE : PETSC_FALSE;
  }
}

static PetscBool FeFindMacro(FeParser *p, const char *name, size_t len, PetscInt *m)
{
  for (PetscInt i = p->nmac - 1; i >= 0; i--)
    if (strlen(p->mname[i]) == len && !strncmp(p->mname[i], name, len)) {
      *m = i;
      return PETSC_TRUE;
    }
  return PETSC_FALSE;
}

/* "#define NAME text": the rest of the logical line replaces NAME wherever it later stands as
   a token (SE: case-sensitive, re-scanned). */
static PetscErrorCode FeDefine(FeParser *p)
{
  const char *c = p->s, *name;
  size_t      len;
  PetscInt    m;

  PetscFunctionBeginUser;
  while (FeBlank(c)) c++;
  name = c;
  if (!FeIsIdentStart(*c)) FE_FAIL(p, "#define needs a name (letters, digits and '_')");
  while (FeIsIdentChar(*c)) c++;
  len = (size_t)(c - name);
  if (len >= FE_NAME_LEN) FE_FAIL(p, "#define name '%.20s...' is longer than %d characters", name, FE_NAME_LEN - 1);
  if (!FeFindMacro(p, name, len, &m)) {
    if (p->nmac == p->maxmac) {
      p->maxmac = PetscMax(2 * p->maxmac, 16);
      PetscCall(PetscRealloc(p->maxmac * sizeof(*p->mname), &p->mname));
      PetscCall(PetscRealloc(p->maxmac * sizeof(char *), &p->mtext));
    }
    m = p->nmac++;
    PetscCall(PetscStrncpy(p->mname[m], name, len + 1));
  } else
    PetscCall(PetscFree(p->mtext[m]));
  while (FeBlank(c)) c++;
  PetscCall(PetscStrallocpy(c, &p->mtext[m]));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Replace macro names in p->buf by their text, re-scanning each replacement. */
static PetscErrorCode FeExpandMacros(FeParser *p)
{
  size_t   i          = 0, n;
  PetscInt expansions = 0;

  PetscFunctionBeginUser;
  if (!p->nmac) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscStrlen(p->buf, &n));
  while (i < n) {
    char     c = p->buf[i];
    size_t   j = i;
    PetscInt m;
    if (c == '"') { /* strings are not scanned */
      for (j++; j < n && p->buf[j] != '"'; j++) {
      }
      i = j + 1;
      continue;
    }
    if (isdigit((unsigned char)c) || c == '.') { /* 1e5 holds no name */
      while (j < n && (FeIsIdentChar(p->buf[j]) || p->buf[j] == '.')) j++;
      i = j;
      continue;
    }
    if (!FeIsIdentStart(c)) {
      i++;
      continue;
    }
    while (j < n && FeIsIdentChar(p->buf[j])) j++;
    if (FeFindMacro(p, &p->buf[i], j - i, &m)) {
      size_t t = strlen(p->mtext[m]);
      if (++expansions > 10000 || n - (j - i) + t > ((size_t)1 << 24)) FE_FAIL(p, "the #define macros on this line expand without end; does a macro refer to itself?");
      PetscCall(FeBufReserve(p, n - (j - i) + t + 1));
      memmove(&p->buf[i + t], &p->buf[j], n - j + 1);
      memcpy(&p->buf[i], p->mtext[m], t);
      n = n - (j - i) + t;
      continue; /* re-scan the replacement */
    }
    i = j;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Join physical lines into one logical line in p->buf (comments removed, '\' continuations). */
static PetscErrorCode FeReadLogicalLine(FeParser *p, PetscBool *blank)
{
  const char *t = p->text;
  size_t      n = 0;

  PetscFunctionBeginUser;
  *blank  = PETSC_TRUE;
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
    if (c == '\r' || c == '\t' || (unsigned char)c < 32) c = ' ';
    if (!isspace((unsigned char)c)) *blank = PETSC_FALSE;
    PetscCall(FeBufPut(p, &n, c));
    p->pos++;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode FeNextLine(FeParser *p, PetscBool *eof)
{
  PetscFunctionBeginUser;
  *eof = PETSC_FALSE;
  for (;;) {
    PetscBool   blank;
    char        word[FE_NAME_LEN];
    const char *end;
    if (!p->text[p->pos]) {
      *eof = PETSC_TRUE;
      PetscFunctionReturn(PETSC_SUCCESS);
    }
    PetscCall(FeReadLogicalLine(p, &blank));
    FE_CHECK(p);
    if (blank) continue;
    p->s = p->buf;
    FePeekWord(p, word, &end);
    if (FeIs(word, "#define")) {
      p->s = end;
      PetscCall(FeDefine(p));
      FE_CHECK(p);
      continue;
    }
    PetscCall(FeExpandMacros(p));
    FE_CHECK(p);
    p->s = p->buf;
    if (!FeAtEnd(p)) break; /* a macro may expand to nothing */
  }
  p->s = p->buf;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ words and integers */

void FeSkip(FeParser *p)
{
  while (*p->s && FeBlank(p->s)) p->s++;
}

PetscBool FeAtEnd(FeParser *p)
{
  FeSkip(p);
  return *p->s ? PETSC_FALSE : PETSC_TRUE;
}

/* Read an identifier at the cursor (after blanks) into name; empty if there is none. */
void FePeekWord(FeParser *p, char name[FE_NAME_LEN], const char **end)
{
  const char *c = p->s;
  size_t      n = 0;

  while (*c && FeBlank(c)) c++;
  name[0] = 0;
  if (FeIsIdentStart(*c) || (*c == '#' && FeIsIdentStart(c[1]))) {
    name[n++] = *c++;
    while (FeIsIdentChar(*c)) {
      if (n < FE_NAME_LEN - 1) name[n++] = *c;
      c++;
    }
    name[n] = 0;
  }
  *end = c;
}

PetscBool FeIs(const char a[], const char b[])
{
  PetscBool flg;

  if (PetscStrcasecmp(a, b, &flg)) return PETSC_FALSE;
  return flg;
}

/* Does an integer (optionally signed) start at the cursor? */
PetscBool FeIntStarts(FeParser *p)
{
  const char *c;

  FeSkip(p);
  c = p->s;
  if (*c == '-' || *c == '+') c++;
  return isdigit((unsigned char)*c) ? PETSC_TRUE : PETSC_FALSE;
}

PetscErrorCode FeReadInt(FeParser *p, const char what[], PetscInt *v)
{
  const char  *end;
  ErmIntStatus st;

  PetscFunctionBeginUser;
  FeSkip(p);
  st = ErmParseInt(p->s, &end, v);
  if (st == ERM_INT_RANGE) FE_FAIL(p, "'%.*s' is out of range for %s (integers here go from %d to %d)", (int)PetscMin(end - p->s, 40), p->s, what, -PETSC_MAX_INT, PETSC_MAX_INT);
  if (st == ERM_INT_NONE || (*end && !FeBlank(end))) FE_FAIL(p, "expected %s (an integer) at '%.20s'", what, p->s);
  p->s = end;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ expressions */

typedef PetscReal (*FeFunc1)(PetscReal);
typedef PetscReal (*FeFunc2)(PetscReal, PetscReal);
static PetscReal FeAbs(PetscReal x)
{
  return PetscAbsReal(x);
}
static PetscReal FeSqr(PetscReal x)
{
  return x * x;
}
static PetscReal FeMax(PetscReal a, PetscReal b)
{
  return PetscMax(a, b);
}
static PetscReal FeMin(PetscReal a, PetscReal b)
{
  return PetscMin(a, b);
}
static const struct {
  const char *name;
  FeFunc1     f;
} FeFunctions1[] = {
    {"sqrt", sqrt},
    {"sin", sin},
    {"cos", cos},
    {"tan", tan},
    {"atan", atan},
    {"asin", asin},
    {"acos", acos},
    {"sinh", sinh},
    {"cosh", cosh},
    {"tanh", tanh},
    {"exp", exp},
    {"log", log},
    {"abs", FeAbs},
    {"sqr", FeSqr},
    {"ceil", ceil},
    {"floor", floor},
};
static const struct {
  const char *name;
  FeFunc2     f;
} FeFunctions2[] = {
    {"atan2", atan2},
    {"pow", pow},
    {"maximum", FeMax},
    {"minimum", FeMin},
};

const char *FeFunctionName(PetscInt nargs, PetscInt i)
{
  return nargs == 1 ? FeFunctions1[i].name : FeFunctions2[i].name;
}

static PetscInt FeFindFunction(const char name[], int *nargs)
{
  for (size_t i = 0; i < sizeof(FeFunctions1) / sizeof(FeFunctions1[0]); i++)
    if (FeIs(FeFunctions1[i].name, name)) {
      *nargs = 1;
      return (PetscInt)i;
    }
  for (size_t i = 0; i < sizeof(FeFunctions2) / sizeof(FeFunctions2[0]); i++)
    if (FeIs(FeFunctions2[i].name, name)) {
      *nargs = 2;
      return (PetscInt)i;
    }
  return -1;
}

static PetscBool FeFindParameter(FeParser *p, const char name[], PetscReal *v)
{
  for (PetscInt i = p->npar - 1; i >= 0; i--)
    if (FeIs(p->pname[i], name)) {
      if (v) *v = p->pval[i];
      return PETSC_TRUE;
    }
  return PETSC_FALSE;
}

static PetscInt FeFindVariable(FeParser *p, const char name[])
{
  for (PetscInt i = 0; i < p->nvar; i++)
    if (FeIs(p->var[i], name)) return i;
  return -1;
}

/* Can the next token begin an expression (as opposed to an attribute keyword)? */
PetscBool FeExprStarts(FeParser *p)
{
  char        name[FE_NAME_LEN];
  const char *end;
  char        c;
  int         nargs;

  FeSkip(p);
  c = *p->s;
  if (isdigit((unsigned char)c) || c == '.' || c == '(' || c == '-' || c == '+') return PETSC_TRUE;
  FePeekWord(p, name, &end);
  if (!name[0]) return PETSC_FALSE;
  return FeIs(name, "pi") || FeFindFunction(name, &nargs) >= 0 || FeFindParameter(p, name, NULL) || FeFindVariable(p, name) >= 0 ? PETSC_TRUE : PETSC_FALSE;
}

static PetscErrorCode FeEmit(FeParser *p, FeOpCode op, PetscInt arg, PetscReal c)
{
  ErmExpr e = p->expr;

  PetscFunctionBeginUser;
  if (e->n == e->cap) {
    e->cap = PetscMax(2 * e->cap, 16);
    PetscCall(PetscRealloc(e->cap * sizeof(FeOp), &e->code));
  }
  e->code[e->n].op  = op;
  e->code[e->n].arg = arg;
  e->code[e->n].c   = c;
  e->n++;
  if (op == FE_OP_CONST || op == FE_OP_VAR)
    e->depth++;
  else if (op != FE_OP_NEG && op != FE_OP_FUNC1)
    e->depth--;
  e->maxdepth = PetscMax(e->maxdepth, e->depth);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeCompileSum(FeParser *, PetscBool);
static PetscErrorCode FeCompileUnary(FeParser *);

/* The next operator after blanks; a comma ends an item (also inside a function's arguments), so
   the scan stops at it and it is never taken for an operator. */
static const char *FePeekOperator(FeParser *p)
{
  const char *c = p->s;

  while (*c && *c != ',' && FeBlank(c)) c++;
  return c;
}

static PetscErrorCode FeCompileNumber(FeParser *p)
{
  char     *e;
  PetscReal v;

  PetscFunctionBeginUser;
  if (p->s[0] == '0' && (p->s[1] == 'x' || p->s[1] == 'X')) FE_FAIL(p, "bad number at '%.20s' (hexadecimal numbers are not read)", p->s);
  errno = 0;
  v     = (PetscReal)strtod(p->s, &e);
  if (e == p->s) FE_FAIL(p, "bad number at '%.20s'", p->s);
  if (errno == ERANGE && PetscAbsReal(v) > 1) FE_FAIL(p, "the number '%.*s' is out of range for double precision", (int)PetscMin(e - p->s, 40), p->s);
  p->s = e;
  PetscCall(FeEmit(p, FE_OP_CONST, 0, v));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* name(a) or name(a, b) */
static PetscErrorCode FeCompileCall(FeParser *p, const char name[], PetscInt f, int nargs)
{
  PetscFunctionBeginUser;
  FeSkip(p);
  if (*p->s != '(') FE_FAIL(p, "function '%s' needs %s in parentheses", name, nargs == 1 ? "an argument" : "two arguments");
  p->s++;
  for (int a = 0; a < nargs; a++) {
    PetscCall(FeCompileSum(p, PETSC_FALSE));
    FE_CHECK(p);
  }
  FeSkip(p);
  if (*p->s != ')') FE_FAIL(p, "missing ')' after the argument%s of '%s'", nargs == 1 ? "" : "s", name);
  p->s++;
  PetscCall(FeEmit(p, nargs == 1 ? FE_OP_FUNC1 : FE_OP_FUNC2, f, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeCompilePrimary(FeParser *p)
{
  char        name[FE_NAME_LEN];
  const char *end;
  PetscReal   v;
  PetscInt    i;
  int         nargs;

  PetscFunctionBeginUser;
  FeSkip(p);
  if (*p->s == '(') {
    p->s++;
    PetscCall(FeCompileSum(p, PETSC_FALSE));
    FE_CHECK(p);
    FeSkip(p);
    if (*p->s != ')') FE_FAIL(p, "missing ')' in expression");
    p->s++;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (isdigit((unsigned char)*p->s) || *p->s == '.') {
    PetscCall(FeCompileNumber(p));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  FePeekWord(p, name, &end);
  if (!name[0]) FE_FAIL(p, "expected a number, a name or '(' at '%.20s'", *p->s ? p->s : "end of line");
  p->s = end;
  if ((i = FeFindFunction(name, &nargs)) >= 0)
    PetscCall(FeCompileCall(p, name, i, nargs));
  else if (FeIs(name, "pi"))
    PetscCall(FeEmit(p, FE_OP_CONST, 0, PETSC_PI));
  else if ((i = FeFindVariable(p, name)) >= 0)
    PetscCall(FeEmit(p, FE_OP_VAR, i, 0));
  else if (FeFindParameter(p, name, &v))
    PetscCall(FeEmit(p, FE_OP_CONST, 0, v));
  else
    FE_FAIL(p, "'%s' is not a number, a known function or a PARAMETER defined above", name);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeCompilePower(FeParser *p)
{
  const char *c;

  PetscFunctionBeginUser;
  PetscCall(FeCompilePrimary(p));
  FE_CHECK(p);
  c = FePeekOperator(p);
  if (*c == '^' || (c[0] == '*' && c[1] == '*')) {
    p->s = c + (*c == '^' ? 1 : 2);
    PetscCall(FeCompileUnary(p)); /* right associative: 2^3^2 = 2^9 */
    FE_CHECK(p);
    PetscCall(FeEmit(p, FE_OP_POW, 0, 0));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeCompileUnary(FeParser *p)
{
  PetscFunctionBeginUser;
  if (++p->depth > 200) FE_FAIL(p, "expression nested too deeply");
  FeSkip(p);
  if (*p->s == '-' || *p->s == '+') {
    PetscBool neg = *p->s == '-' ? PETSC_TRUE : PETSC_FALSE;
    p->s++;
    PetscCall(FeCompileUnary(p));
    FE_CHECK(p);
    if (neg) PetscCall(FeEmit(p, FE_OP_NEG, 0, 0));
  } else
    PetscCall(FeCompilePower(p));
  p->depth--;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeCompileProduct(FeParser *p)
{
  PetscFunctionBeginUser;
  PetscCall(FeCompileUnary(p));
  for (;;) {
    const char *c;
    char        op;
    FE_CHECK(p);
    c  = FePeekOperator(p);
    op = *c;
    if ((op != '*' && op != '/') || c[1] == '*') break;
    p->s = c + 1;
    PetscCall(FeCompileUnary(p));
    FE_CHECK(p);
    PetscCall(FeEmit(p, op == '*' ? FE_OP_MUL : FE_OP_DIV, 0, 0));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* In a list of expressions (coordinates, periods) "1 -2" is two numbers and "1 - 2" one, as in
   Surface Evolver: a sign after a blank and directly before its operand starts a new item. A
   comma always ends an item, also inside a function's arguments. */
static PetscErrorCode FeCompileSum(FeParser *p, PetscBool list)
{
  PetscFunctionBeginUser;
  if (++p->depth > 200) FE_FAIL(p, "expression nested too deeply");
  PetscCall(FeCompileProduct(p));
  for (;;) {
    const char *c;
    char        op;
    FE_CHECK(p);
    c  = FePeekOperator(p);
    op = *c;
    if (op != '+' && op != '-') break;
    if (list && c > p->buf && FeBlank(c - 1) && c[1] && !FeBlank(c + 1)) break;
    p->s = c + 1;
    PetscCall(FeCompileProduct(p));
    FE_CHECK(p);
    PetscCall(FeEmit(p, op == '+' ? FE_OP_ADD : FE_OP_SUB, 0, 0));
  }
  p->depth--;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode FeCompileInto(FeParser *p, PetscBool list, ErmExpr e)
{
  PetscFunctionBeginUser;
  e->n = e->depth = e->maxdepth = 0;
  p->expr                       = e;
  p->depth                      = 0;
  PetscCall(FeCompileSum(p, list));
  p->expr = NULL;
  FE_CHECK(p);
  PetscCall(PetscRealloc(PetscMax(e->maxdepth, 1) * sizeof(PetscReal), &e->stack));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode FeExprCompile(FeParser *p, PetscBool list, PetscInt nvar, const char *const var[], ErmExpr *expr)
{
  PetscFunctionBeginUser;
  PetscCall(PetscNew(expr));
  p->nvar = nvar;
  p->var  = var;
  PetscCall(FeCompileInto(p, list, *expr));
  p->nvar = 0;
  p->var  = NULL;
  if (p->failed) PetscCall(ErmExprDestroy(expr));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscReal ErmExprEvaluate(ErmExpr e, const PetscReal var[])
{
  PetscReal *s   = e->stack;
  PetscInt   top = 0;

  for (PetscInt i = 0; i < e->n; i++) {
    const FeOp *o = &e->code[i];
    switch (o->op) {
    case FE_OP_CONST:
      s[top++] = o->c;
      break;
    case FE_OP_VAR:
      s[top++] = var[o->arg];
      break;
    case FE_OP_NEG:
      s[top - 1] = -s[top - 1];
      break;
    case FE_OP_FUNC1:
      s[top - 1] = FeFunctions1[o->arg].f(s[top - 1]);
      break;
    default: {
      PetscReal a = s[top - 2], b = s[top - 1];
      top--;
      switch (o->op) {
      case FE_OP_ADD:
        s[top - 1] = a + b;
        break;
      case FE_OP_SUB:
        s[top - 1] = a - b;
        break;
      case FE_OP_MUL:
        s[top - 1] = a * b;
        break;
      case FE_OP_DIV:
        s[top - 1] = a / b;
        break;
      case FE_OP_POW:
        s[top - 1] = PetscPowReal(a, b);
        break;
      default:
        s[top - 1] = FeFunctions2[o->arg].f(a, b);
      }
    }
    }
  }
  return top ? s[0] : 0;
}

PetscErrorCode ErmExprDestroy(ErmExpr *e)
{
  PetscFunctionBeginUser;
  if (!*e) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmFreeArrays(&(*e)->code, &(*e)->stack, e, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Evaluate a constant expression at the cursor. */
PetscErrorCode FeExpr(FeParser *p, PetscBool list, PetscReal *v)
{
  PetscFunctionBeginUser;
  if (!p->scratch) PetscCall(PetscNew(&p->scratch));
  PetscCall(FeCompileInto(p, list, p->scratch));
  FE_CHECK(p);
  *v = ErmExprEvaluate(p->scratch, NULL);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Read n expressions, continuing on following lines if needed (periods, view_matrix). */
PetscErrorCode FeReadNumbers(FeParser *p, PetscInt n, const char what[], PetscReal v[])
{
  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < n; i++) {
    if (FeAtEnd(p)) {
      PetscBool eof;
      PetscCall(FeNextLine(p, &eof));
      FE_CHECK(p);
      if (eof) FE_FAIL(p, "the file ends inside %s (%" PetscInt_FMT " numbers needed)", what, n);
    }
    if (!FeExprStarts(p)) FE_FAIL(p, "%s needs %" PetscInt_FMT " number%s; found '%.20s'", what, n, n > 1 ? "s" : "", p->s);
    PetscCall(FeExpr(p, PETSC_TRUE, &v[i]));
    FE_CHECK(p);
  }
  if (!FeAtEnd(p)) FE_FAIL(p, "unexpected '%.20s' after %s", p->s, what);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* PARAMETER name = expr (also ':='); the value is fixed when the file is read. */
PetscErrorCode FeParameter(FeParser *p)
{
  char        name[FE_NAME_LEN];
  const char *end;
  PetscReal   v;
  int         nargs;

  PetscFunctionBeginUser;
  FePeekWord(p, name, &end);
  if (!name[0]) FE_FAIL(p, "PARAMETER needs a name");
  p->s = end;
  if (FeIs(name, "pi") || FeFindFunction(name, &nargs) >= 0) FE_FAIL(p, "PARAMETER '%s' would hide a built-in name; rename it", name);
  FeSkip(p);
  if (p->s[0] == ':' && p->s[1] == '=')
    p->s += 2;
  else if (p->s[0] == '=')
    p->s++;
  else
    FE_FAIL(p, "PARAMETER %s: expected '=' and a value", name);
  PetscCall(FeExpr(p, PETSC_FALSE, &v));
  FE_CHECK(p);
  if (!FeAtEnd(p)) FE_FAIL(p, "unexpected '%.20s' after the value of PARAMETER %s (only 'PARAMETER name = value' is read)", p->s, name);
  if (PetscIsInfOrNanReal(v)) FE_FAIL(p, "PARAMETER %s evaluates to %g; give it a finite value", name, (double)v);
  if (p->npar == p->maxpar) {
    p->maxpar = PetscMax(2 * p->maxpar, 16);
    PetscCall(PetscRealloc(p->maxpar * sizeof(*p->pname), &p->pname));
    PetscCall(PetscRealloc(p->maxpar * sizeof(PetscReal), &p->pval));
  }
  PetscCall(PetscStrncpy(p->pname[p->npar], name, FE_NAME_LEN));
  p->pval[p->npar++] = v;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode FeLexDestroy(FeParser *p)
{
  PetscFunctionBeginUser;
  PetscCall(ErmFreeArrays(&p->buf, &p->pname, &p->pval, NULL));
  for (PetscInt i = 0; i < p->nmac; i++) PetscCall(PetscFree(p->mtext[i]));
  PetscCall(PetscFree(p->mname));
  PetscCall(PetscFree(p->mtext));
  PetscCall(ErmExprDestroy(&p->scratch));
  PetscCall(FeReportsDestroy(&p->unsupported));
  PetscCall(FeReportsDestroy(&p->ignored));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Rank 0's compiled program on every rank (the others pass *e = NULL and get a new one). */
PetscErrorCode ErmExprBcast(MPI_Comm comm, ErmExpr *e)
{
  PetscMPIInt rank;
  PetscInt    nd[2] = {0, 0};

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) nd[0] = (*e)->n, nd[1] = (*e)->maxdepth;
  PetscCallMPI(MPI_Bcast(nd, 2, MPIU_INT, 0, comm));
  if (rank) {
    PetscCall(PetscNew(e));
    (*e)->n = (*e)->cap = nd[0];
    (*e)->maxdepth      = nd[1];
    PetscCall(PetscMalloc1(nd[0] + 1, &(*e)->code));
    PetscCall(PetscMalloc1(PetscMax(nd[1], 1), &(*e)->stack));
  }
  PetscCallMPI(MPI_Bcast((*e)->code, (PetscMPIInt)(nd[0] * sizeof(FeOp)), MPI_BYTE, 0, comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}
