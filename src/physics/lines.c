/* Transition lines of the phase diagram (docs/phase-diagram.md): between mu-neighbours of the same
   x whose winners differ, the crossing f_A(mu) = f_B(mu) of the two winners' f, bisected in mu to
   -diagram_line_tol. Read from the finished CSV (so a resumed sweep gives the same lines), the
   pairs dealt to the PetscSubcomm colours, the lines written by rank 0 sorted by x and mu. */
#include <ermorph.h>
#include "physicsimpl.h"

typedef struct {
  PetscReal x, mu;
  PetscInt  winner; /* index into the phases, -1: none eligible */
  PetscReal fwin;
} ErmPoint;

static int ErmPointCompare(const void *a, const void *b)
{
  const ErmPoint *p = (const ErmPoint *)a, *q = (const ErmPoint *)b;
  if (p->x != q->x) return p->x < q->x ? -1 : 1;
  return p->mu < q->mu ? -1 : p->mu > q->mu;
}

/* the points of the CSV with their winners: the lowest f among the eligible rows */
static PetscErrorCode ErmDiagramWinners(ErmDiagram *d, PetscInt *np, ErmPoint **pts)
{
  char   **rows;
  PetscInt nrows, n = 0;

  PetscFunctionBeginUser;
  PetscCall(ErmCSVReadRows(d->csv, &nrows, &rows));
  PetscCall(PetscMalloc1(nrows + 1, pts));
  for (PetscInt i = 0; i < nrows; i++) {
    PetscReal x, mu, f, el;
    char      ph[32];
    PetscInt  p = -1, j;
    if (!ErmCSVField(rows[i], 0, &x) || !ErmCSVField(rows[i], 1, &mu) || !ErmCSVFieldText(rows[i], 2, ph, sizeof(ph))) continue;
    for (PetscInt q = 0; q < d->nphase; q++)
      if (!strcmp(ph, d->phases[q])) p = q;
    if (p < 0) continue;
    for (j = 0; j < n; j++)
      if ((*pts)[j].x == x && (*pts)[j].mu == mu) break;
    if (j == n) (*pts)[n].x = x, (*pts)[n].mu = mu, (*pts)[n].winner = -1, (*pts)[n].fwin = PETSC_MAX_REAL, n++;
    if (!ErmCSVField(rows[i], 4, &f) || !ErmCSVField(rows[i], 14, &el) || el != 1) continue;
    /* ties go to the phase listed first, whatever the row order */
    if (f < (*pts)[j].fwin || (f == (*pts)[j].fwin && p < (*pts)[j].winner)) (*pts)[j].fwin = f, (*pts)[j].winner = p;
  }
  PetscCall(ErmCSVFreeRows(nrows, &rows));
  qsort(*pts, n, sizeof(ErmPoint), ErmPointCompare);
  *np = n;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* f_a - f_b at mu (an undefined f counts as +infinity) */
static PetscErrorCode ErmLineGap(ErmDiagram *d, PetscInt a, PetscInt b, PetscReal x, PetscReal mu, PetscReal *gap)
{
  ErmDiagramRow ra, rb;

  PetscFunctionBeginUser;
  PetscCall(ErmDiagramEvaluate(d, d->phases[a], x, mu, PETSC_FALSE, 0, &ra));
  PetscCall(ErmDiagramEvaluate(d, d->phases[b], x, mu, PETSC_FALSE, 0, &rb));
  if (ra.f == PETSC_MAX_REAL && rb.f == PETSC_MAX_REAL) *gap = NAN;
  else if (ra.f == PETSC_MAX_REAL) *gap = PETSC_INFINITY;
  else if (rb.f == PETSC_MAX_REAL) *gap = -PETSC_INFINITY;
  else *gap = ra.f - rb.f;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmDiagramLines(ErmDiagram *d)
{
  ErmPoint   *pts;
  PetscInt    np = 0, npair = 0, *pair;
  PetscReal  *line, *all;
  PetscInt   *its, *itsall;
  PetscMPIInt crank, rank;

  PetscFunctionBeginUser;
  PetscCall(ErmDiagramWinners(d, &np, &pts));
  PetscCall(PetscMalloc1(np + 1, &pair));
  for (PetscInt i = 0; i + 1 < np; i++)
    if (pts[i].x == pts[i + 1].x && pts[i].winner >= 0 && pts[i + 1].winner >= 0 && pts[i].winner != pts[i + 1].winner) pair[npair++] = i;
  PetscCall(PetscCalloc4(npair + 1, &line, npair + 1, &all, npair + 1, &its, npair + 1, &itsall));
  PetscCallMPI(MPI_Comm_rank(d->child, &crank));
  PetscCallMPI(MPI_Comm_rank(d->comm, &rank));
  for (PetscInt k = 0; k < npair; k++) {
    const ErmPoint *p = &pts[pair[k]], *q = &pts[pair[k] + 1];
    PetscReal       lo = p->mu, hi = q->mu;
    if (k % d->ncolors != d->color) continue;
    /* gap < 0 at lo (p's winner lower), > 0 at hi: keep the sign change bracketed */
    while (hi - lo > d->line_tol && its[k] < 60) {
      PetscReal mid = 0.5 * (lo + hi), gap = NAN;
      PetscCall(ErmLineGap(d, p->winner, q->winner, p->x, mid, &gap));
      its[k]++;
      if (PetscIsNanReal(gap)) break; /* neither exists: no crossing to follow */
      if (gap < 0) lo = mid;
      else hi = mid;
    }
    if (crank == 0) line[k] = 0.5 * (lo + hi);
  }
  if (crank != 0)
    for (PetscInt k = 0; k < npair; k++) its[k] = 0;
  PetscCallMPI(MPI_Allreduce(line, all, (PetscMPIInt)npair, MPIU_REAL, MPIU_SUM, d->comm));
  PetscCallMPI(MPI_Allreduce(its, itsall, (PetscMPIInt)npair, MPIU_INT, MPI_SUM, d->comm));
  {
    FILE *fp;
    char  tmp[PETSC_MAX_PATH_LEN + 32];
    PetscCall(ErmAtomicFileOpen(d->comm, d->lines, &fp, tmp, sizeof(tmp)));
    if (rank == 0) {
      fprintf(fp, "x,mu_lo,mu_hi,mu_line,phase_lo,phase_hi,bisections\n");
      for (PetscInt k = 0; k < npair; k++) {
        const ErmPoint *p = &pts[pair[k]], *q = &pts[pair[k] + 1];
        fprintf(fp, "%.17g,%.17g,%.17g,%.17g,%s,%s,%" PetscInt_FMT "\n", (double)p->x, (double)p->mu, (double)q->mu, (double)all[k], d->phases[p->winner], d->phases[q->winner], itsall[k]);
      }
    }
    PetscCall(ErmAtomicFileCommit(d->comm, fp, tmp, d->lines));
  }
  PetscCall(PetscPrintf(d->comm, "ermorph: phase diagram: %" PetscInt_FMT " transition points (bisection to %g in mu) written to %s\n", npair, (double)d->line_tol, d->lines));
  PetscCall(PetscFree4(line, all, its, itsall));
  PetscCall(PetscFree(pair));
  PetscCall(PetscFree(pts));
  PetscFunctionReturn(PETSC_SUCCESS);
}
