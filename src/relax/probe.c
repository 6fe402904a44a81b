/* Unbounded probe: a converged end certified a minimum is only a local one when a term can lower E
   without limit and nothing bounds it. With mu < 0 and no self-avoidance the area can grow by
   folds: along a triangle wave of the normal displacement, X0 + t tri(x.e / P) n, the faces between
   the ridges stay flat, the ridges' discrete bending falls as their edges lengthen, and the area
   grows like t, so E falls without limit (a flat sheet at kappa 1, mu -1, L = 1 is a strict local
   minimum: lowest eigenvalue 1480). The energy is measured along that path with growing t
   (docs/relax.md, "Unbounded probe"); only a measured, accelerating fall below the converged
   energy makes the verdict unbounded_below. */
#include "relaximpl.h"
#include <stdio.h>

#define ERM_PROBE_STEPS 10 /* amplitudes P/4 x 2^k, k < 10: slopes 1 to 512 */

/* The fold direction at X0: D = tri((x.e - lo) / P) n per vertex, e the axis the normals have least
   of (area-weighted), P the cell's period along it or the mesh's extent (one fold per period). */
static PetscErrorCode ErmRelaxFoldDirection(ErmRelax r, Vec D, PetscInt *axis, PetscReal *P)
{
  ErmMesh            m = r->mesh;
  const ErmGeometry *g;
  const PetscScalar *x;
  PetscScalar       *d;
  PetscReal          w[3] = {0, 0, 0}, lo[3], hi[3];
  PetscInt           n;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshSetCoordinates(m, r->X0));
  PetscCall(ErmMeshRequireGeometry(m, ERM_GEOM_VERTEX_NORMALS | ERM_GEOM_VERTEX_DUAL_AREAS));
  PetscCall(ErmMeshGetGeometry(m, &g));
  for (PetscInt v = 0; v < m->nv_owned; v++)
    for (int k = 0; k < 3; k++) w[k] += g->vertexDualAreas[v] * PetscAbsReal(g->vertexNormals[3 * v + k]);
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, w, 3, MPIU_REAL, MPIU_SUM, m->comm));
  *axis = 0;
  for (int k = 1; k < 3; k++)
    if (w[k] < w[*axis]) *axis = k;
  PetscCall(VecStrideMinAll(r->X0, NULL, lo));
  PetscCall(VecStrideMaxAll(r->X0, NULL, hi));
  *P = m->periodic[*axis] ? m->L[*axis] : hi[*axis] - lo[*axis];
  PetscCall(VecGetLocalSize(D, &n));
  PetscCall(VecGetArrayRead(r->X0, &x));
  PetscCall(VecGetArray(D, &d));
  for (PetscInt v = 0; v < n / 3; v++) {
    const PetscReal s   = (PetscRealPart(x[3 * v + *axis]) - lo[*axis]) / *P;
    const PetscReal tri = 1 - 4 * PetscAbsReal(s - PetscFloorReal(s) - 0.5); /* period 1, in [-1, 1] */
    for (int k = 0; k < 3; k++) d[3 * v + k] = *P > 0 ? tri * g->vertexNormals[3 * v + k] : 0;
  }
  PetscCall(VecRestoreArray(D, &d));
  PetscCall(VecRestoreArrayRead(r->X0, &x));
  PetscCall(ErmMeshReleaseGeometry(m, ERM_GEOM_VERTEX_NORMALS | ERM_GEOM_VERTEX_DUAL_AREAS));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxProbeUnbounded(ErmRelax r)
{
  PetscBool tension, selfavoid;
  PetscReal mu = 0, Et, E0 = r->info.energy, Es[ERM_PROBE_STEPS], t[ERM_PROBE_STEPS], P = 0;
  PetscInt  axis = 0, n = 0;
  Vec       D, X;
  char      dir[3] = {'x', 'y', 'z'};

  PetscFunctionBeginUser;
  if (!r->unbounded_probe || r->verdict != ERM_RELAX_CONVERGED) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmEnergyGetTermEnergy(r->energy, "tension", &tension, &Et));
  PetscCall(ErmEnergyGetTermEnergy(r->energy, "selfavoid", &selfavoid, &Et));
  if (tension) PetscCall(ErmEnergyGetCoefficient(r->energy, "mu", &mu));
  if (!tension || !(mu < 0) || selfavoid) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(VecDuplicate(r->X0, &D));
  PetscCall(VecDuplicate(r->X0, &X));
  PetscCall(ErmRelaxFoldDirection(r, D, &axis, &P));
  for (PetscInt k = 0; k < ERM_PROBE_STEPS && P > 0; k++) {
    t[n] = 0.25 * P * PetscPowReal(2, (PetscReal)k);
    PetscCall(VecWAXPY(X, t[n], D, r->X0));
    PetscCall(ErmRelaxSaddleObjective(r, X, &Es[n]));
    PetscCall(PetscInfo(NULL, "unbounded probe: fold amplitude %g, E %g (converged %g)\n", (double)t[n], (double)Es[n], (double)E0));
    if (Es[n] >= PETSC_INFINITY) break;
    n++;
  }
  PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, r->X0, &Et, r->G)); /* the terms' energies at the end again */
  PetscCall(VecDestroy(&D));
  PetscCall(VecDestroy(&X));
  {
    /* falling below E0 at the last three amplitudes, by steps that do not shrink as t doubles */
    PetscBool falls = (PetscBool)(n >= 3);
    for (PetscInt k = n - 3; falls && k < n; k++) falls = (PetscBool)(Es[k] < E0 && (k == n - 3 || Es[k] < Es[k - 1]));
    if (falls) falls = (PetscBool)(Es[n - 2] - Es[n - 1] >= 0.9 * (Es[n - 3] - Es[n - 2]));
    if (falls) {
      PetscInt k0 = n - 1;
      for (PetscInt k = n - 1; k >= 0 && Es[k] < E0; k--) k0 = k; /* the first amplitude below E0 */
      /* snprintf: PETSc's %g prints 4 as "4." */
      (void)snprintf(r->unbounded, sizeof(r->unbounded), "a fold along %c of amplitude %g lowers E from %.6g to %.6g, and %g to %.6g (tension, mu = %g < 0, no self-avoidance); the converged shape is only a local (metastable) minimum (-relax_unbounded_probe 0 keeps it)", dir[axis], (double)t[k0], (double)E0, (double)Es[k0], (double)t[n - 1], (double)Es[n - 1], (double)mu);
      PetscCall(PetscStrncpy(r->info.reason, "unbounded below", sizeof(r->info.reason)));
      PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_UNBOUNDED_BELOW, "%s", r->unbounded));
    } else {
      size_t len;
      PetscCall(PetscStrlen(r->detail, &len));
      (void)snprintf(r->detail + len, sizeof(r->detail) - len, "; mu = %g < 0 without self-avoidance, but folds along %c of amplitude up to %g do not lower E without limit (-relax_unbounded_probe)", (double)mu, dir[axis], n ? (double)t[n - 1] : 0.0);
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Shrink probe: a surface that is an island in its cell (no lattice wraps), with no fixed vertices,
   wires or volume constraint, can be scaled about its centroid. Bending and gauss are
   scale-invariant, so where the rest (mu > 0, gamma > 0) falls with the size there is no minimum
   at finite size, and a converged cycle has only met a stationary point of the normal gauge (the
   droplet at mu 0.5 without -volume_keep: 162 vertices shrank from R 0.3 to 0.046 and TAO converged
   there, bending's tangential forces balancing the tension along the gauge's normals). If E at the
   shape scaled by 1/2 is below the converged E, the verdict is degenerate_mesh: it shrinks to a
   point. */
PetscErrorCode ErmRelaxProbeShrink(ErmRelax r, PetscBool *shrinks)
{
  ErmMesh         m = r->mesh;
  const uint8_t  *flags;
  PetscInt        island = 1, n;
  PetscReal       c[3], Es[2], s[2] = {0.5, 1.0 / 1024}, E0 = r->info.energy, Et;
  Vec             X;
  PetscScalar    *x;

  PetscFunctionBeginUser;
  *shrinks = PETSC_FALSE;
  if (r->vconstrained || m->wires) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmMeshGetVertexFlags(m, &flags));
  for (PetscInt i = 0; i < m->nv_owned && island; i++)
    if (flags[i] & ERM_VERTEX_FIXED) island = 0;
  for (PetscInt i = 0; i < 9 * m->nf && island; i++)
    if (m->foff[i]) island = 0;
  for (PetscInt i = 0; i < 6 * m->ns && island; i++)
    if (m->soff[i]) island = 0;
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &island, 1, MPIU_INT, MPI_MIN, m->comm));
  if (!island || !m->nf_global) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(VecGetSize(r->X0, &n));
  for (int k = 0; k < 3; k++) {
    PetscCall(VecStrideSum(r->X0, k, &c[k]));
    c[k] /= (PetscReal)(n / 3);
  }
  PetscCall(VecDuplicate(r->X0, &X));
  for (int j = 0; j < 2; j++) {
    PetscCall(VecCopy(r->X0, X));
    PetscCall(VecGetLocalSize(X, &n));
    PetscCall(VecGetArray(X, &x));
    for (PetscInt i = 0; i < n; i++) x[i] = c[i % 3] + s[j] * (x[i] - c[i % 3]);
    PetscCall(VecRestoreArray(X, &x));
    PetscCall(ErmRelaxSaddleObjective(r, X, &Es[j]));
    PetscCall(PetscInfo(NULL, "shrink probe: scaled by %g about the centroid, E %.12g (converged %.12g)\n", (double)s[j], (double)Es[j], (double)E0));
  }
  PetscCall(VecDestroy(&X));
  PetscCall(ErmMeshSetCoordinates(m, r->X0));
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, r->X0, &Et, r->G)); /* the terms' energies at the end again */
  if (!(Es[0] < E0 - 1e-9 * r->scale && Es[1] < Es[0])) PetscFunctionReturn(PETSC_SUCCESS);
  *shrinks = PETSC_TRUE;
  PetscCall(PetscStrncpy(r->info.reason, "shrinks to a point", sizeof(r->info.reason)));
  PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_DEGENERATE_MESH, "the surface shrinks to a point: cycle %" PetscInt_FMT " ended at E %.12g, and the same shape scaled by 1/2 about its centroid has E %.12g, by 1/1024 %.12g; nothing holds its size (bending and gauss are scale-invariant, tension and line tension > 0 fall with it), so no finite size is a minimum; hold a volume (-volume_keep, -volume V)", r->info.cycles, (double)E0, (double)Es[0], (double)Es[1]));
  PetscFunctionReturn(PETSC_SUCCESS);
}
