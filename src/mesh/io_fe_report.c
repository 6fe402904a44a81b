/* Surface Evolver datafiles: constructs gathered while reading and reported together, one line
   per keyword with the lines it occurs on (unsupported ones refuse the file, ignored display and
   run controls make one note). */
#include "io_fe.h"

static PetscErrorCode FeReportAdd(FeReports *R, const char kw[], int line)
{
  FeReport *r = NULL;

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < R->n && !r; i++)
    if (FeIs(R->r[i].kw, kw)) r = &R->r[i];
  if (!r) {
    if (R->n == R->max) {
      R->max = PetscMax(2 * R->max, 8);
      PetscCall(PetscRealloc(R->max * sizeof(FeReport), &R->r));
    }
    r = &R->r[R->n++];
    PetscCall(PetscMemzero(r, sizeof(*r)));
    PetscCall(PetscStrncpy(r->kw, kw, sizeof(r->kw)));
  }
  if (r->n && r->lines[r->n - 1] == line) PetscFunctionReturn(PETSC_SUCCESS);
  if (r->n == r->max) {
    r->max = PetscMax(2 * r->max, 8);
    PetscCall(PetscRealloc(r->max * sizeof(int), &r->lines));
  }
  r->lines[r->n++] = line;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode FeReportsDestroy(FeReports *R)
{
  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < R->n; i++) PetscCall(PetscFree(R->r[i].lines));
  PetscCall(PetscFree(R->r));
  R->n = R->max = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode FeUnsupported(FeParser *p, const char kw[])
{
  PetscFunctionBeginUser;
  PetscCall(FeReportAdd(&p->unsupported, kw, p->line));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode FeIgnored(FeParser *p, const char kw[])
{
  PetscFunctionBeginUser;
  PetscCall(FeReportAdd(&p->ignored, kw, p->line));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Is the current line part of the unsupported construct above it ("x1: ...", "formula: ...",
   "e1: ...", "content:", "energy:")? Such lines start with a name and a colon. */
PetscBool FeIsContinuation(FeParser *p)
{
  char        name[FE_NAME_LEN];
  const char *end;

  if (!p->skip_block) return PETSC_FALSE;
  FePeekWord(p, name, &end);
  if (!name[0]) return PETSC_FALSE;
  while (*end == ' ') end++;
  if (*end == ':' && end[1] != '=') return PETSC_TRUE;
  return FeIs(name, "convex") || FeIs(name, "nonnegative") || FeIs(name, "nonpositive") || FeIs(name, "global") || FeIs(name, "nonwall") || FeIs(name, "formula") || FeIs(name, "function") || FeIs(name, "energy") || FeIs(name, "content") ? PETSC_TRUE : PETSC_FALSE;
}

/* "19-30, 34, 40" from ascending line numbers (at most about len characters, then "..."). */
static void FeFormatLines(const FeReport *r, PetscInt from, char out[], size_t len)
{
  size_t n = 0;

  out[0] = 0;
  for (PetscInt i = from; i < r->n;) {
    PetscInt j = i;
    int      k;
    while (j + 1 < r->n && r->lines[j + 1] == r->lines[j] + 1) j++;
    if (j > i)
      k = snprintf(out + n, len - n, "%s%d-%d", n ? ", " : "", r->lines[i], r->lines[j]);
    else
      k = snprintf(out + n, len - n, "%s%d", n ? ", " : "", r->lines[i]);
    if (k < 0 || n + (size_t)k + 6 >= len) {
      (void)snprintf(out + n, len - n, ", ...");
      return;
    }
    n += (size_t)k;
    i = j + 1;
  }
}

/* Every unsupported construct, one line each, then the error that stopped the reading (if any).
   PETSc keeps about 1000 characters of an error message, so the list is cut before that. */
PetscErrorCode FeMessage(FeParser *p, char msg[], size_t len)
{
  size_t n = 0, cap = PetscMin(len, 900);

  PetscFunctionBeginUser;
  msg[0] = 0;
  for (PetscInt i = 0; i < p->unsupported.n; i++) {
    const FeReport *r = &p->unsupported.r[i];
    char            lines[80];
    int             k;
    FeFormatLines(r, 1, lines, sizeof(lines));
    k = snprintf(msg + n, len - n, "%s%s:%d: '%s' not supported%s%s%s", n ? "\n" : "", p->path, r->lines[0], r->kw, r->n > 1 ? " (also line" : "", r->n > 2 ? "s " : (r->n > 1 ? " " : ""), lines);
    if (k > 0 && r->n > 1) k += snprintf(msg + n + k, len - n - k, ")");
    if (k < 0 || n + (size_t)k >= cap) {
      msg[n] = 0;
      (void)snprintf(msg + n, len - n, "\n%s: and %" PetscInt_FMT " more unsupported constructs", p->path, p->unsupported.n - i);
      break;
    }
    n += (size_t)k;
  }
  if (p->failed) {
    PetscCall(PetscStrlen(msg, &n));
    (void)snprintf(msg + n, len - n, "%s%s", n ? "\n" : "", p->msg);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* One line for all display and run controls that were skipped. */
PetscErrorCode FeNoteIgnored(FeParser *p)
{
  char   note[512];
  size_t n = 0;

  PetscFunctionBeginUser;
  if (!p->ignored.n) PetscFunctionReturn(PETSC_SUCCESS);
  for (PetscInt i = 0; i < p->ignored.n && n + 8 < sizeof(note); i++) {
    const FeReport *r = &p->ignored.r[i];
    char            lines[48];
    int             k;
    FeFormatLines(r, 0, lines, sizeof(lines));
    k = snprintf(note + n, sizeof(note) - n, "%s%s (line%s %s)", i ? ", " : "", r->kw, r->n > 1 ? "s" : "", lines);
    if (k < 0) break;
    n = PetscMin(n + (size_t)k, sizeof(note) - 1);
  }
  PetscCall(PetscPrintf(PETSC_COMM_SELF, "ermorph: note: %s: ignored display and run controls, which carry no geometry: %s\n", p->path, note));
  PetscFunctionReturn(PETSC_SUCCESS);
}
