/* Compiled expressions as text and back: how boundary-wire formulas travel into checkpoints and
   exported .fe files (the reader's PARAMETERs and #defines are already folded into constants). */
#include "io_fe.h"

/* A new string: fmt with up to two operands. */
static PetscErrorCode FeExprJoin(char **out, const char fmt[], const char a[], const char b[], const char c[])
{
  int n = snprintf(NULL, 0, fmt, a, b, c);

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1((size_t)n + 1, out));
  (void)snprintf(*out, (size_t)n + 1, fmt, a, b, c);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmExprToString(ErmExpr e, const char *const var[], char **text)
{
  char   **st;
  PetscInt top = 0;

  PetscFunctionBeginUser;
  PetscCall(PetscCalloc1(e->maxdepth + 1, &st));
  for (PetscInt i = 0; i < e->n; i++) {
    const FeOp *o = &e->code[i];
    char       *t = NULL, num[32];
    switch (o->op) {
    case FE_OP_CONST:
      (void)snprintf(num, sizeof(num), o->c < 0 ? "(%.17g)" : "%.17g", (double)o->c);
      PetscCall(PetscStrallocpy(num, &t));
      break;
    case FE_OP_VAR:
      PetscCall(PetscStrallocpy(var[o->arg], &t));
      break;
    case FE_OP_NEG:
      PetscCall(FeExprJoin(&t, "(-%s)", st[top - 1], "", ""));
      break;
    case FE_OP_FUNC1:
      PetscCall(FeExprJoin(&t, "%s(%s)", FeFunctionName(1, o->arg), st[top - 1], ""));
      break;
    default: {
      static const char *const ops[] = {"+", "-", "*", "/", "^"};
      if (o->op == FE_OP_FUNC2) PetscCall(FeExprJoin(&t, "%s(%s, %s)", FeFunctionName(2, o->arg), st[top - 2], st[top - 1]));
      else PetscCall(FeExprJoin(&t, "(%s %s %s)", st[top - 2], ops[o->op - FE_OP_ADD], st[top - 1]));
      top--; /* PetscFree is a macro that evaluates its argument twice */
      PetscCall(PetscFree(st[top]));
    }
    }
    if (o->op == FE_OP_CONST || o->op == FE_OP_VAR) top++;
    else PetscCall(PetscFree(st[top - 1]));
    st[top - 1] = t;
  }
  if (top) *text = st[0];
  else PetscCall(PetscStrallocpy("0", text));
  PetscCall(PetscFree(st));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmExprParse(const char text[], PetscInt nvar, const char *const var[], ErmExpr *e, PetscBool *ok, char msg[], size_t len)
{
  FeParser p;

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(&p, sizeof(p)));
  p.path      = "formula";
  p.line      = 1;
  p.open_wire = -1;
  PetscCall(PetscStrallocpy(text, &p.buf));
  p.s = p.buf;
  *e  = NULL;
  PetscCall(FeExprCompile(&p, PETSC_FALSE, nvar, var, e));
  if (!p.failed && !FeAtEnd(&p)) PetscCall(FeFail(&p, "unexpected '%.20s' after the formula", p.s));
  if (p.failed) PetscCall(ErmExprDestroy(e));
  *ok = p.failed ? PETSC_FALSE : PETSC_TRUE;
  PetscCall(PetscStrncpy(msg, p.msg, len));
  PetscCall(FeLexDestroy(&p));
  PetscFunctionReturn(PETSC_SUCCESS);
}
