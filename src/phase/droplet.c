/* droplet: one spherical droplet per cubic cell (a simple cubic lattice of droplets). The sphere
   validation surface (icosphere, 20 faces at level 0, midpoints projected onto the sphere) of
   radius R, centred in a cubic cell of edge lambda periodic in x, y, z with no lattice wraps.
   chi = 2, no free edges. The sphere must fit: 2 R < lambda. */
#include "phaseimpl.h"

PetscErrorCode ErmPhaseCreate_Droplet(MPI_Comm comm, PetscInt refine, ErmMesh *mesh, ErmPhaseTopology *want)
{
  PetscReal        L[3] = {1, 1, 1}, R = 0.3;
  const PetscBool  per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_TRUE};
  ErmSurfaceParams p;
  ErmMesh          sphere;
  Vec              X;
  PetscInt         n, nf;
  const PetscInt  *fv;
  const ErmOffset *fo;
  PetscReal       *x;
  const PetscScalar *xs;

  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, NULL, "Phase droplet: spherical droplets on a cubic lattice", "ErmPhaseCreate");
  PetscCall(PetscOptionsReal("-droplet_radius", "droplet: sphere radius R (the paper: xi_mu = 1/sqrt(4 pi mu))", "ErmPhaseCreate", R, &R, NULL));
  PetscCall(ErmPhaseOptionsCellSize(PetscOptionsObject, comm, "droplet", PETSC_FALSE, L));
  PetscOptionsEnd();
  PetscCall(ErmPhaseCheckPositive(comm, "-droplet_radius", R));
  PetscCheck(2 * R < L[0], comm, PETSC_ERR_ARG_OUTOFRANGE, "-droplet_radius %g does not fit in the cubic cell of edge %g: the droplet would touch its images (need 2 R < -cell_size)", (double)R, (double)L[0]);
  PetscCall(ErmSurfaceParamsDefault(&p));
  p.refine = refine;
  p.radius = R;
  PetscCall(ErmSurfaceCreate(comm, "sphere", &p, &sphere));
  PetscCall(ErmMeshGetCoordinates(sphere, &X));
  PetscCall(VecGetLocalSize(X, &n));
  n /= 3;
  PetscCall(ErmMeshGetFaces(sphere, &fv, &fo));
  PetscCall(ErmMeshGetSizes(sphere, NULL, &nf, NULL, NULL));
  if (!n) nf = 0; /* the whole mesh is on rank 0 */
  PetscCall(PetscMalloc1(3 * n, &x));
  PetscCall(VecGetArrayRead(X, &xs));
  for (PetscInt i = 0; i < 3 * n; i++) x[i] = xs[i] + 0.5 * L[i % 3];
  PetscCall(VecRestoreArrayRead(X, &xs));
  PetscCall(ErmMeshCreateFromArrays(comm, L, per, n, x, NULL, nf, fv, fo, 0, NULL, NULL, mesh));
  PetscCall(PetscFree(x));
  PetscCall(ErmMeshDestroy(&sphere));
  want->chi        = 2;
  want->free_edges = want->loops = want->segments = want->junctions = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}
