/* Verdicts of a relaxation: names, exit statuses, and the mesh-quality scan that tells a
   degenerate mesh from a solver that merely stopped (docs/relax.md, "Verdicts"). */
#include <ermorph/private/relaximpl.h>

const char *const ErmRelaxVerdicts[] = {"not_run", "converged", "not_converged", "unbounded_below", "degenerate_mesh", "interrupted", "ErmRelaxVerdict", "ERM_RELAX_", NULL};

/* Smallest corner angle (radians) of the local faces and the face that has it, reduced over the
   ranks (the face is the global position on the rank that holds it; -1 if there are no faces);
   the largest edge ratio of a face and the mean face-edge length (each may be NULL). */
PetscErrorCode ErmRelaxWorstFace(ErmMesh m, const PetscReal *x, PetscReal *angle, PetscInt *face, PetscReal *aspect, PetscReal *hmean)
{
  struct {
    PetscReal a;
    PetscInt  f;
  } loc = {PETSC_MAX_REAL, -1};
  PetscReal asp = 0, gasp, lsum[2] = {0, 0}, gsum[2];
  PetscInt  base = 0;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Exscan(&m->nf_owned, &base, 1, MPIU_INT, MPI_SUM, m->comm));
  {
    PetscMPIInt rank;
    PetscCallMPI(MPI_Comm_rank(m->comm, &rank));
    if (!rank) base = 0;
  }
  for (PetscInt f = 0; f < m->nf_owned; f++) {
    PetscReal p[3][3], l[3], lmax = 0, lmin = PETSC_MAX_REAL;
    ErmFaceCorners(m, x, f, p);
    for (int k = 0; k < 3; k++) {
      PetscReal s = 0;
      for (int d = 0; d < 3; d++) s += PetscSqr(p[(k + 1) % 3][d] - p[k][d]);
      l[k] = PetscSqrtReal(s);
      lmax = PetscMax(lmax, l[k]);
      lmin = PetscMin(lmin, l[k]);
      lsum[0] += l[k];
    }
    lsum[1] += 3;
    for (int k = 0; k < 3; k++) {
      /* angle at corner k, between the edges to k+1 and k+2 */
      PetscReal u[3], v[3], c[3], dot = 0, cr;
      for (int d = 0; d < 3; d++) {
        u[d] = p[(k + 1) % 3][d] - p[k][d];
        v[d] = p[(k + 2) % 3][d] - p[k][d];
        dot += u[d] * v[d];
      }
      c[0] = u[1] * v[2] - u[2] * v[1];
      c[1] = u[2] * v[0] - u[0] * v[2];
      c[2] = u[0] * v[1] - u[1] * v[0];
      cr   = PetscSqrtReal(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
      {
        PetscReal a = PetscAtan2Real(cr, dot);
        if (!(a >= loc.a)) { /* NaN corners count as the worst */
          loc.a = PetscIsInfOrNanReal(a) ? 0 : a;
          loc.f = base + f;
        }
      }
    }
    if (lmin > 0) asp = PetscMax(asp, lmax / lmin);
    else asp = PETSC_MAX_REAL;
  }
  {
    PetscReal   la[2] = {loc.a, (PetscReal)loc.f}, *all = NULL;
    PetscMPIInt size, r;
    PetscCallMPI(MPI_Comm_size(m->comm, &size));
    PetscCall(PetscMalloc1(2 * size, &all));
    PetscCallMPI(MPI_Allgather(la, 2, MPIU_REAL, all, 2, MPIU_REAL, m->comm));
    *angle = PETSC_MAX_REAL;
    *face  = -1;
    for (r = 0; r < size; r++)
      if (all[2 * r] < *angle) {
        *angle = all[2 * r];
        *face  = (PetscInt)all[2 * r + 1];
      }
    PetscCall(PetscFree(all));
  }
  PetscCall(MPIU_Allreduce(&asp, &gasp, 1, MPIU_REAL, MPIU_MAX, m->comm));
  if (aspect) *aspect = gasp;
  PetscCall(MPIU_Allreduce(lsum, gsum, 2, MPIU_REAL, MPIU_SUM, m->comm));
  if (hmean) *hmean = gsum[1] > 0 ? gsum[0] / gsum[1] : 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}
