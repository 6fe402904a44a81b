/* Translation pins of the gauge (docs/relax.md, "Translations").

   A rigid translation t is an exact symmetry of E, but the normal gauge represents it only as
   u_t = B^T t, whose image B u_t misses the tangential part of t. So u_t is a soft direction of the
   reduced Hessian that is coupled, through that tangential part, to how the discrete energy
   depends on the vertex distribution: on the jittered fine sphere (docs/relax.md, "Hard cases")
   B^T H B is indefinite at a state the stability analysis (translations removed) finds stable
   (lowest eigenvalue 153), and Newton slides from it along translation-like moves to a collapsed
   face. Fixing the normal coordinate of up to three vertices whose normals span the translations
   removes those directions. The pinned forces are not 0 at the pinned problem's stationary points:
   the forces sum to 0, so they balance the net tangential force (ErmRelaxPinnedForce). */
#include "relaximpl.h"

/* The normal of vertex i when its rows of B hold exactly one column (an interior sheet vertex that
   follows no edge): col and n, else col = -1. */
static PetscErrorCode ErmRelaxVertexColumn(Mat B, PetscInt row0, PetscInt *col, PetscReal n[3])
{
  PetscFunctionBeginUser;
  *col = -1;
  for (PetscInt d = 0; d < 3; d++) {
    PetscInt           nc;
    const PetscInt    *cols;
    const PetscScalar *vals;
    PetscBool          one;
    PetscCall(MatGetRow(B, row0 + d, &nc, &cols, &vals));
    one  = (PetscBool)(nc == 1 && (d == 0 || cols[0] == *col));
    n[d] = nc == 1 ? PetscRealPart(vals[0]) : 0;
    if (one) *col = cols[0];
    PetscCall(MatRestoreRow(B, row0 + d, &nc, &cols, &vals));
    if (!one) {
      *col = -1;
      break;
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxPinTranslations(ErmRelax r)
{
  const uint8_t *flags;
  PetscInt       nfixed = 0, rstart, rend;
  PetscReal      basis[3][3];
  PetscMPIInt    rank;
  Vec            mask;
  MPI_Comm       comm = r->mesh->comm;

  PetscFunctionBeginUser;
  r->npin   = 0;
  r->ntrans = 0;
  if (r->mesh->wires) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmMeshGetVertexFlags(r->mesh, &flags));
  for (PetscInt i = 0; i < r->mesh->nv_owned; i++)
    if (flags[i] & ERM_VERTEX_FIXED) nfixed++;
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &nfixed, 1, MPIU_INT, MPI_SUM, comm));
  if (nfixed) PetscFunctionReturn(PETSC_SUCCESS); /* fixed vertices already hold the translations */
  r->ntrans = 3;
  if (!r->pin_translations || !r->pins_active) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCall(MatGetOwnershipRange(r->B, &rstart, &rend));
  for (PetscInt d = 0; d < 3; d++) {
    /* the vertex whose normal, less its part in the span of the pins so far, has the largest
       component along axis d */
    struct {
      double      score;
      PetscMPIInt rank;
    } best        = {0, rank}, gbest;
    PetscInt  col = -1, jbest = -1, rowbest = -1;
    PetscReal nbest[3] = {0, 0, 0}, n[3], n0[3] = {0, 0, 0}, msg[8];
    for (PetscInt row = rstart; row < rend; row += 3) {
      PetscReal s;
      PetscCall(ErmRelaxVertexColumn(r->B, row, &col, n));
      if (col < 0) continue;
      for (int k = 0; k < 3; k++) n0[k] = n[k];
      for (PetscInt p = 0; p < r->npin; p++) {
        const PetscReal a = n[0] * basis[p][0] + n[1] * basis[p][1] + n[2] * basis[p][2];
        for (int k = 0; k < 3; k++) n[k] -= a * basis[p][k];
      }
      s = PetscAbsReal(n[d]);
      if (s > best.score) {
        best.score = s;
        jbest      = col;
        rowbest    = row;
        for (int k = 0; k < 3; k++) nbest[k] = n[k];
        for (int k = 0; k < 3; k++) msg[k + 5] = n0[k];
      }
    }
    PetscCallMPI(MPI_Allreduce(&best, &gbest, 1, MPI_DOUBLE_INT, MPI_MAXLOC, comm));
    if (gbest.score < 0.5) continue; /* no normal points that way (a flat sheet: only z) */
    msg[0] = (PetscReal)jbest;
    msg[4] = (PetscReal)rowbest;
    for (int k = 0; k < 3; k++) msg[k + 1] = nbest[k];
    PetscCallMPI(MPI_Bcast(msg, 8, MPIU_REAL, gbest.rank, comm));
    {
      const PetscReal len = PetscSqrtReal(msg[1] * msg[1] + msg[2] * msg[2] + msg[3] * msg[3]);
      for (int k = 0; k < 3; k++) basis[r->npin][k] = msg[k + 1] / len;
    }
    r->pin_row[r->npin] = (PetscInt)msg[4];
    for (int k = 0; k < 3; k++) r->pin_normal[r->npin][k] = msg[k + 5];
    r->pin[r->npin++] = (PetscInt)msg[0];
  }
  r->ntrans = 3 - r->npin;
  if (!r->npin) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(MatCreateVecs(r->B, &mask, NULL));
  PetscCall(VecSet(mask, 1));
  for (PetscInt p = 0; p < r->npin; p++) PetscCall(VecSetValue(mask, r->pin[p], 0, INSERT_VALUES));
  PetscCall(VecAssemblyBegin(mask));
  PetscCall(VecAssemblyEnd(mask));
  PetscCall(MatDiagonalScale(r->B, NULL, mask));
  PetscCall(VecDestroy(&mask));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The pinned coordinates' rows and columns of the reduced Hessian are 0 (their columns of B are):
   a unit diagonal keeps it factorable and their Newton steps 0. */
PetscErrorCode ErmRelaxPinHessian(ErmRelax r, Mat Kpre)
{
  PetscMPIInt rank;

  PetscFunctionBeginUser;
  if (!r->npin) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCallMPI(MPI_Comm_rank(r->mesh->comm, &rank));
  PetscCall(MatZeroRowsColumns(Kpre, rank ? 0 : r->npin, r->pin, 1.0, NULL, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The pinned vertices' normal forces n_p . (G_p - sum_i lambda_i dV_i,p) at the cycle's end (r->G at
   X0): the reduced gradient TAO never sees. At a stationary point of the unpinned problem they vanish
   with the rest (its net force is 0); a converged verdict checks them (ErmRelaxSettledVerdict). */
PetscErrorCode ErmRelaxPinnedForce(ErmRelax r, PetscReal *fnorm)
{
  PetscInt           lo, hi;
  PetscReal          f[3] = {0, 0, 0};
  const PetscScalar *g, *dv[ERM_MAX_VOLUME_CONSTRAINTS];
  const PetscInt     k = r->vconstrained ? r->vc.k : 0;

  PetscFunctionBeginUser;
  *fnorm = 0;
  if (!r->npin) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(VecGetOwnershipRange(r->G, &lo, &hi));
  PetscCall(VecGetArrayRead(r->G, &g));
  for (PetscInt i = 0; i < k; i++) PetscCall(VecGetArrayRead(r->vc.dV[i], &dv[i]));
  for (PetscInt p = 0; p < r->npin; p++) {
    const PetscInt row = r->pin_row[p];
    if (row < lo || row >= hi) continue;
    for (int d = 0; d < 3; d++) {
      PetscReal gd = PetscRealPart(g[row - lo + d]);
      for (PetscInt i = 0; i < k; i++) gd -= r->vc.lambda[i] * PetscRealPart(dv[i][row - lo + d]);
      f[p] += r->pin_normal[p][d] * gd;
    }
  }
  for (PetscInt i = 0; i < k; i++) PetscCall(VecRestoreArrayRead(r->vc.dV[i], &dv[i]));
  PetscCall(VecRestoreArrayRead(r->G, &g));
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, f, 3, MPIU_REAL, MPI_SUM, r->mesh->comm));
  *fnorm = PetscSqrtReal(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
  PetscFunctionReturn(PETSC_SUCCESS);
}
