/* Pins of the gauge (docs/relax.md, "Translations" and "Moebius invariance").

   A rigid translation t is an exact symmetry of E, but the normal gauge represents it only as
   u_t = B^T t, whose image B u_t misses the tangential part of t. So u_t is a soft direction of the
   reduced Hessian that is coupled, through that tangential part, to how the discrete energy
   depends on the vertex distribution: on the jittered fine sphere (docs/relax.md, "Hard cases")
   B^T H B is indefinite at a state the stability analysis (translations removed) finds stable
   (lowest eigenvalue 153), and Newton slides from it along translation-like moves to a collapsed
   face. Fixing the normal coordinate of up to three vertices whose normals span the translations
   removes those directions. The pinned forces are not 0 at the pinned problem's stationary points:
   the forces sum to 0, so they balance the net tangential force (ErmRelaxPinnedForce).

   The rotations of one body in open space are soft the same way wherever they have a normal part,
   and where E is Moebius invariant (ErmEnergyIsMoebiusInvariant) the three special conformal maps
   are symmetries of the continuum that the discretisation breaks only at its own error: the fine
   torus under bending crept along both for minutes. Up to six more pins hold them. */
#include "relaximpl.h"
#include <ermorph/private/kernels/conformal.h>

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

/* The pinned fields' normal parts at a vertex of normal n at x: a[0..2] = n (the translations);
   with nfield 6 a[3..5] = n . (e_b x (x - c)) / sqrt(s) (the rotations), with 9 a[6..8] =
   n . v_b(x - c) / s (the special conformal maps, kernels/conformal.h), about the centroid c and
   scaled by the mean |x - c|^2 s to the translations' size. */
static void ErmPinRow(const PetscReal n[3], const PetscReal x[3], const PetscReal c[3], PetscReal s, PetscInt nfield, PetscReal a[])
{
  const double y[3] = {x[0] - c[0], x[1] - c[1], x[2] - c[2]};

  for (int d = 0; d < 3; d++) a[d] = n[d];
  for (int b = 0; b < 3 && nfield > 3; b++) a[3 + b] = (n[(b + 2) % 3] * y[(b + 1) % 3] - n[(b + 1) % 3] * y[(b + 2) % 3]) / PetscSqrtReal(s); /* n . (e_b x y) */
  for (int b = 0; b < 3 && nfield > 6; b++) {
    double v[3];
    ErmConformalField(y, b, v);
    a[6 + b] = (n[0] * v[0] + n[1] * v[1] + n[2] * v[2]) / s;
  }
}

/* An orthonormal basis Q of the first dim entries of the np chosen rows A; its size. */
static PetscInt ErmPinBasis(PetscInt np, PetscReal A[][ERM_RELAX_MAX_PINS], PetscInt dim, PetscReal Q[][ERM_RELAX_MAX_PINS])
{
  PetscInt nq = 0;

  for (PetscInt p = 0; p < np; p++) {
    PetscReal len = 0, len0 = 0;
    for (PetscInt k = 0; k < dim; k++) Q[nq][k] = A[p][k];
    for (PetscInt k = 0; k < dim; k++) len0 += Q[nq][k] * Q[nq][k];
    for (PetscInt q = 0; q < nq; q++) {
      PetscReal dot = 0;
      for (PetscInt k = 0; k < dim; k++) dot += Q[nq][k] * Q[q][k];
      for (PetscInt k = 0; k < dim; k++) Q[nq][k] -= dot * Q[q][k];
    }
    for (PetscInt k = 0; k < dim; k++) len += Q[nq][k] * Q[nq][k];
    if (!(len > 1e-20 * len0)) continue;
    for (PetscInt k = 0; k < dim; k++) Q[nq][k] /= PetscSqrtReal(len);
    nq++;
  }
  return nq;
}

/* The centroid c of the vertices at X0 and their mean squared distance s from it. Collective. */
static PetscErrorCode ErmRelaxPinCentre(ErmRelax r, PetscReal c[3], PetscReal *s)
{
  const PetscScalar *x;
  PetscInt           n;
  PetscReal          sum[4] = {0, 0, 0, 0}, ss = 0;
  MPI_Comm           comm = r->mesh->comm;

  PetscFunctionBeginUser;
  PetscCall(VecGetLocalSize(r->X0, &n));
  PetscCall(VecGetArrayRead(r->X0, &x));
  for (PetscInt i = 0; i < n; i += 3) {
    for (int d = 0; d < 3; d++) sum[d] += PetscRealPart(x[i + d]);
    sum[3] += 1;
  }
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, sum, 4, MPIU_REAL, MPI_SUM, comm));
  for (int d = 0; d < 3; d++) c[d] = sum[d] / sum[3];
  for (PetscInt i = 0; i < n; i += 3)
    for (int d = 0; d < 3; d++) ss += PetscSqr(PetscRealPart(x[i + d]) - c[d]);
  PetscCall(VecRestoreArrayRead(r->X0, &x));
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &ss, 1, MPIU_REAL, MPI_SUM, comm));
  *s = ss / sum[3];
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A vertex that may be pinned (one column of B): its first row of X, the column, its position and its
   row a of the fields' normal parts (ErmPinRow; a[0..2] is its normal). */
typedef struct {
  PetscInt  row, col;
  PetscReal x[3], a[ERM_RELAX_MAX_PINS];
} ErmPinCandidate;

/* Which rotations and conformal maps (fields 3..nfield-1) have a normal part of their own on the
   whole surface: the fraction of a field's norm^2 that its normal part keeps, less its part along
   the fields before it (Gram-Schmidt on the sums over the vertices), above 0.1 (the fraction the
   stability analysis uses, docs/stability.md). Per vertex the normals are noisy: on SE's cube
   relaxed to a sphere and jittered by 0.15 of an edge, a vertex's row reached 0.51 of the rotations
   and conformal maps that a sphere has not (a pin there broke the run), while the Willmore torus
   keeps 0.35 (rotations x, y) and 0.43, 0.41 (conformal maps x, y). Collective. */
static PetscErrorCode ErmRelaxPinFieldMask(ErmRelax r, PetscInt ncand, const ErmPinCandidate cand[], const PetscReal c[3], PetscReal s, PetscInt nfield, PetscBool keep[])
{
  PetscReal G[ERM_RELAX_MAX_PINS * ERM_RELAX_MAX_PINS + ERM_RELAX_MAX_PINS] = {0}, *D = G + ERM_RELAX_MAX_PINS * ERM_RELAX_MAX_PINS;
  PetscReal L[ERM_RELAX_MAX_PINS][ERM_RELAX_MAX_PINS];
  PetscInt  acc[ERM_RELAX_MAX_PINS], nacc = 0;

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < ncand; i++) {
    const PetscReal *a = cand[i].a;
    PetscReal        F[ERM_RELAX_MAX_PINS];
    for (int d = 0; d < 3; d++) { /* the fields' full norms^2, from their normal parts along three orthonormal directions */
      PetscReal e[3] = {0, 0, 0}, b[ERM_RELAX_MAX_PINS];
      e[d]           = 1;
      ErmPinRow(e, cand[i].x, c, s, nfield, b);
      for (PetscInt j = 0; j < nfield; j++) F[j] = (d ? F[j] : 0) + b[j] * b[j];
    }
    for (PetscInt j = 0; j < nfield; j++) {
      D[j] += F[j];
      for (PetscInt k = 0; k < nfield; k++) G[j * ERM_RELAX_MAX_PINS + k] += a[j] * a[k];
    }
  }
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, G, ERM_RELAX_MAX_PINS * ERM_RELAX_MAX_PINS + ERM_RELAX_MAX_PINS, MPIU_REAL, MPI_SUM, r->mesh->comm));
  for (PetscInt j = 0; j < nfield; j++) {
    PetscReal y[ERM_RELAX_MAX_PINS], piv = G[j * ERM_RELAX_MAX_PINS + j];
    for (PetscInt q = 0; q < nacc; q++) { /* L y = G[acc][j] */
      y[q] = G[acc[q] * ERM_RELAX_MAX_PINS + j];
      for (PetscInt p = 0; p < q; p++) y[q] -= L[q][p] * y[p];
      y[q] /= L[q][q];
      piv -= y[q] * y[q];
    }
    keep[j] = (PetscBool)(j < 3 ? piv > 1e-8 * G[j * ERM_RELAX_MAX_PINS + j] : piv > 0.1 * D[j]);
    if (j >= 3) PetscCall(PetscInfo(NULL, "gauge field %" PetscInt_FMT ": normal part of its own %g of its norm^2%s\n", j, (double)(D[j] > 0 ? piv / D[j] : 0), keep[j] ? "" : ": not pinned"));
    if (!keep[j]) continue;
    for (PetscInt p = 0; p < nacc; p++) L[nacc][p] = y[p];
    L[nacc][nacc] = PetscSqrtReal(piv);
    acc[nacc++]   = j;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Candidate a = (score, position) beats b: a larger score, or, within 1e-9 of it, the
   lexicographically smaller position. The generator's symmetric meshes tie exactly (normals along
   an axis), and the vertex order, which differs between partitions, broke the ties differently:
   the coarse-path torus ended 2e-6 apart on 2 processes. */
static PetscBool ErmPinBetter(const PetscReal a[4], const PetscReal b[4])
{
  if (a[0] > b[0] * (1 + 1e-9)) return PETSC_TRUE;
  if (a[0] < b[0] * (1 - 1e-9)) return PETSC_FALSE;
  for (int d = 1; d < 4; d++)
    if (a[d] != b[d]) return (PetscBool)(a[d] < b[d]);
  return PETSC_FALSE;
}

PetscErrorCode ErmRelaxGaugeFields(ErmRelax r, PetscInt *nfield)
{
  PetscFunctionBeginUser;
  *nfield = 3;
  if (r->pin_moebius && r->mesh->nbodies <= 1 && !r->mesh->periodic[0] && !r->mesh->periodic[1] && !r->mesh->periodic[2]) {
    /* one body (several have a symmetry group each) in open space: the rotations are symmetries of
       every energy, the conformal maps where E is Moebius invariant */
    PetscBool moebius;
    PetscCall(ErmEnergyIsMoebiusInvariant(r->energy, &moebius));
    *nfield = moebius ? 9 : 6;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxPinGauge(ErmRelax r)
{
  const uint8_t     *flags;
  PetscInt           nfixed = 0, rstart, rend, nfield = 3;
  PetscBool          keep[ERM_RELAX_MAX_PINS] = {PETSC_TRUE, PETSC_TRUE, PETSC_TRUE};
  PetscReal          A[ERM_RELAX_MAX_PINS][ERM_RELAX_MAX_PINS], Q[ERM_RELAX_MAX_PINS][ERM_RELAX_MAX_PINS], c[3] = {0, 0, 0}, s = 1;
  const PetscScalar *x0;
  ErmPinCandidate   *cand;
  PetscInt           ncand = 0;
  PetscMPIInt        size;
  Vec                mask;
  MPI_Comm           comm = r->mesh->comm;

  PetscFunctionBeginUser;
  r->npin         = 0;
  r->npin_moebius = 0;
  r->ntrans       = 0;
  if (r->mesh->wires) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmMeshGetVertexFlags(r->mesh, &flags));
  for (PetscInt i = 0; i < r->mesh->nv_owned; i++)
    if (flags[i] & ERM_VERTEX_FIXED) nfixed++;
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &nfixed, 1, MPIU_INT, MPI_SUM, comm));
  if (nfixed) PetscFunctionReturn(PETSC_SUCCESS); /* fixed vertices already hold the translations */
  r->ntrans = 3;
  if (!r->pin_translations) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmRelaxGaugeFields(r, &nfield));
  /* the Moebius gauge from the first cycle on, before a drift along it moves the shape to where the
     discretisation error is another (fine torus through the multilevel start: E 39.4183 after a
     drifting first cycle, 39.43320 so, the coarse path 39.43351); not on small meshes, where nine
     pins are a large part of the unknowns */
  if (nfield == 9 && r->mesh->nv_global >= ERM_RELAX_MOEBIUS_PIN_MIN && !r->pins_active) {
    r->pins_active = PETSC_TRUE;
    if (!r->quiet) PetscCall(PetscPrintf(comm, "relax: E is Moebius invariant (bending alone on a closed body): pinning the gauge's translations, rotations and special conformal maps (-relax_pin_moebius)\n"));
  }
  if (!r->pins_active) PetscFunctionReturn(PETSC_SUCCESS);
  if (nfield > 3) PetscCall(ErmRelaxPinCentre(r, c, &s));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCall(MatGetOwnershipRange(r->B, &rstart, &rend));
  PetscCall(PetscMalloc1((rend - rstart) / 3, &cand));
  PetscCall(VecGetArrayRead(r->X0, &x0));
  for (PetscInt row = rstart; row < rend; row += 3) {
    ErmPinCandidate *v = &cand[ncand];
    PetscReal        n[3];
    PetscCall(ErmRelaxVertexColumn(r->B, row, &v->col, n));
    if (v->col < 0) continue;
    v->row = row;
    for (int d = 0; d < 3; d++) v->x[d] = PetscRealPart(x0[row - rstart + d]);
    ErmPinRow(n, v->x, c, s, nfield, v->a);
    ncand++;
  }
  PetscCall(VecRestoreArrayRead(r->X0, &x0));
  if (nfield > 3) PetscCall(ErmRelaxPinFieldMask(r, ncand, cand, c, s, nfield, keep));
  for (PetscInt i = 0; i < ncand; i++)
    for (PetscInt k = 3; k < nfield; k++)
      if (!keep[k]) cand[i].a[k] = 0;
  for (PetscInt j = 0; j < nfield; j++) {
    /* the vertex whose row a, less its part in the span of the pins' rows so far, has the largest
       entry j (a translation's pick, which looks at the normals alone), or the largest norm (the
       others: the pins so far hold the fields orthogonal to their rows, and the largest residual is
       the best held of the rest; picked by entry, the torus kept two conformal maps unpinned and
       its coarse path crept for 200 iterations) */
    const PetscInt dim = j < 3 ? 3 : nfield, nq = ErmPinBasis(r->npin, A, dim, Q);
    PetscReal      best[4] = {0, 0, 0, 0}, *all, msg[2 + ERM_RELAX_MAX_PINS] = {0};
    PetscMPIInt    win = 0;
    for (PetscInt i = 0; i < ncand; i++) {
      const PetscReal *a = cand[i].a;
      PetscReal        res[ERM_RELAX_MAX_PINS], score = 0;
      for (PetscInt k = 0; k < dim; k++) res[k] = a[k];
      for (PetscInt q = 0; q < nq; q++) {
        PetscReal dot = 0;
        for (PetscInt k = 0; k < dim; k++) dot += a[k] * Q[q][k];
        for (PetscInt k = 0; k < dim; k++) res[k] -= dot * Q[q][k];
      }
      if (j < 3)
        score = PetscAbsReal(res[j]);
      else {
        for (PetscInt k = 0; k < dim; k++) score += res[k] * res[k];
        score = PetscSqrtReal(score);
      }
      {
        const PetscReal sc[4] = {score, cand[i].x[0], cand[i].x[1], cand[i].x[2]};
        if (!ErmPinBetter(sc, best)) continue;
        for (int k = 0; k < 4; k++) best[k] = sc[k];
      }
      msg[0] = (PetscReal)cand[i].col;
      msg[1] = (PetscReal)cand[i].row;
      for (PetscInt k = 0; k < nfield; k++) msg[2 + k] = a[k];
    }
    PetscCall(PetscMalloc1(4 * size, &all));
    PetscCallMPI(MPI_Allgather(best, 4, MPIU_REAL, all, 4, MPIU_REAL, comm));
    for (PetscMPIInt p = 1; p < size; p++)
      if (ErmPinBetter(&all[4 * p], &all[4 * win])) win = p;
    for (int k = 0; k < 4; k++) best[k] = all[4 * win + k];
    PetscCall(PetscFree(all));
    PetscCall(PetscInfo(NULL, "gauge pin %" PetscInt_FMT " (%s): best score %g\n", j, j < 3 ? "translation" : "rotation or conformal map", (double)best[0]));
    if (best[0] < 0.5) continue; /* no normal points that way (a flat sheet: only z; a sphere: no conformal mode of its own) */
    PetscCallMPI(MPI_Bcast(msg, 2 + nfield, MPIU_REAL, win, comm));
    r->pin[r->npin]     = (PetscInt)msg[0];
    r->pin_row[r->npin] = (PetscInt)msg[1];
    for (int d = 0; d < 3; d++) r->pin_normal[r->npin][d] = msg[2 + d];
    for (PetscInt k = 0; k < nfield; k++) A[r->npin][k] = msg[2 + k];
    r->npin++;
    if (j >= 3) r->npin_moebius++;
  }
  PetscCall(PetscFree(cand));
  r->ntrans = 3 - (r->npin - r->npin_moebius);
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
  PetscReal          f[ERM_RELAX_MAX_PINS] = {0};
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
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, f, ERM_RELAX_MAX_PINS, MPIU_REAL, MPI_SUM, r->mesh->comm));
  for (PetscInt p = 0; p < r->npin; p++) *fnorm += f[p] * f[p];
  for (PetscInt p = 0; p < r->npin; p++) PetscCall(PetscInfo(NULL, "pin %" PetscInt_FMT ": normal force %g\n", p, (double)f[p]));
  *fnorm = PetscSqrtReal(*fnorm);
  PetscFunctionReturn(PETSC_SUCCESS);
}
