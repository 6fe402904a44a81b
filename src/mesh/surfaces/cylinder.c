/* cylinder: radius R about the z axis, periodic in z with period L, closed around the axis.
   Structured and staggered: n_theta = 8 2^N vertices per ring, n_z = n_z0 2^N rings, ring j turned
   by half a step against ring j-1, so the triangles are nearly equilateral; n_z0 is the even
   number of rings closest to that shape at level 0 (at least 2). chi = 0, no free edges. */
#include "surfaceimpl.h"

/* Level-0 ring count: even, so that after n_z half-step turns ring n_z is ring 0 turned by a whole
   number of steps and the wrap across z = L closes. */
static PetscReal CylinderRings0(const ErmSurfaceParams *p)
{
  const PetscReal chord = 2 * p->radius * PetscSinReal(PETSC_PI / 8), row = 0.5 * PetscSqrtReal(3.0) * chord;
  return PetscMax(2, 2 * ErmRound(0.5 * p->length / row));
}

PetscErrorCode ErmSurfaceResolve_Cylinder(MPI_Comm comm, ErmSurfaceParams *p)
{
  PetscFunctionBeginUser;
  if (p->radius < 0) p->radius = 1;
  if (p->length < 0) p->length = 2 * PETSC_PI * p->radius;
  p->minor_radius = p->pitch = -1;
  p->fix_outer               = PETSC_FALSE;
  PetscCall(ErmSurfaceCheckFaceCount(comm, "cylinder", p->refine, 2 * 8 * CylinderRings0(p)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSurfaceCreate_Cylinder(MPI_Comm comm, const ErmSurfaceParams *given, ErmMesh *mesh)
{
  ErmSurfaceParams p = *given;
  PetscReal        L[3];
  const PetscBool  per[3] = {PETSC_FALSE, PETSC_FALSE, PETSC_TRUE};
  PetscReal       *x  = NULL;
  PetscInt        *fv = NULL, nv = 0, nf = 0, nt, nz;
  ErmOffset       *fo = NULL;
  PetscMPIInt      rank;

  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceResolve_Cylinder(comm, &p));
  nt   = 8 * ((PetscInt)1 << p.refine);
  nz   = (PetscInt)CylinderRings0(&p) * ((PetscInt)1 << p.refine);
  /* x and y are not periodic; the box (centred on the axis) only has to contain the tube */
  L[0] = L[1] = 4 * p.radius;
  L[2]        = p.length;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    const PetscReal dt = 2 * PETSC_PI / nt, dz = p.length / nz;
    nv = nt * nz;
    nf = 2 * nt * nz;
    PetscCall(PetscCalloc3(3 * nv, &x, 3 * nf, &fv, 9 * nf, &fo));
    for (PetscInt j = 0; j < nz; j++)
      for (PetscInt i = 0; i < nt; i++) {
        const PetscReal t = (i + 0.5 * j) * dt;
        x[3 * (j * nt + i)]     = p.radius * PetscCosReal(t);
        x[3 * (j * nt + i) + 1] = p.radius * PetscSinReal(t);
        x[3 * (j * nt + i) + 2] = j * dz;
      }
    for (PetscInt j = 0, f = 0; j < nz; j++)
      for (PetscInt i = 0; i < nt; i++) {
        /* grid corners (I, J); J = nz is ring 0, turned by nz/2 steps, one period up */
        const PetscInt GI[4] = {i, i + 1, i, i + 1}, GJ[4] = {j, j, j + 1, j + 1};
        PetscInt       v[4], oz[4];
        /* (theta, z) counter-clockwise is outward: d/dtheta x d/dz points away from the axis */
        const int tri[2][3] = {
          {0, 1, 2},
          {1, 3, 2}
        };
        for (int c = 0; c < 4; c++) {
          PetscInt ii = GI[c], jj = GJ[c];
          oz[c] = 0;
          if (jj == nz) {
            jj    = 0;
            ii   += nz / 2;
            oz[c] = 1;
          }
          v[c] = jj * nt + ii % nt;
        }
        for (int t = 0; t < 2; t++, f++)
          for (int k = 0; k < 3; k++) {
            fv[3 * f + k]             = v[tri[t][k]];
            fo[9 * f + 3 * k + 2]     = (ErmOffset)oz[tri[t][k]];
          }
      }
  }
  PetscCall(ErmMeshCreateFromArrays(comm, L, per, nv, x, NULL, nf, fv, fo, 0, NULL, NULL, mesh));
  PetscCall(PetscFree3(x, fv, fo));
  PetscFunctionReturn(PETSC_SUCCESS);
}
