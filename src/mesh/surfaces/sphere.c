/* sphere: icosphere of radius R. Level N: 10 4^N + 2 vertices, 20 4^N faces (each level is
   ErmMeshRefine, 1 -> 4 with shared edge midpoints, then the new vertices are projected onto the
   sphere). chi = 2. */
#include "surfaceimpl.h"

PetscErrorCode ErmSurfaceResolve_Sphere(MPI_Comm comm, ErmSurfaceParams *p)
{
  PetscFunctionBeginUser;
  if (p->radius < 0) p->radius = 1;
  p->minor_radius = p->length = p->pitch = -1;
  p->fix_outer                           = PETSC_FALSE;
  PetscCall(ErmSurfaceCheckFaceCount(comm, "sphere", p->refine, 20));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The 20 faces are found as the vertex triples at mutual distance 2 (the edge length of this
   icosahedron) and oriented so their normal points away from the centre. */
static PetscErrorCode IcosahedronCreate(PetscReal **xyz, PetscInt **fv)
{
  const PetscReal phi = 0.5 * (1 + PetscSqrtReal(5.0));
  PetscReal      *x;
  PetscInt       *f, nf = 0;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(36, &x));
  PetscCall(PetscMalloc1(60, &f));
  for (int i = 0; i < 4; i++) {
    const PetscReal s = (i & 1) ? -1 : 1, t = (i & 2) ? -phi : phi;
    const PetscReal v[3][3] = {
      {0, s, t},
      {s, t, 0},
      {t, 0, s}
    };
    for (int k = 0; k < 3; k++)
      for (int d = 0; d < 3; d++) x[3 * (4 * k + i) + d] = v[k][d];
  }
  for (int a = 0; a < 12; a++)
    for (int b = a + 1; b < 12; b++)
      for (int c = b + 1; c < 12; c++) {
        const int  t[3] = {a, b, c};
        PetscBool  ok   = PETSC_TRUE;
        PetscReal  e1[3], e2[3], n[3], dot = 0;
        for (int k = 0; k < 3 && ok; k++) {
          PetscReal d2 = 0;
          for (int d = 0; d < 3; d++) d2 += PetscSqr(x[3 * t[k] + d] - x[3 * t[(k + 1) % 3] + d]);
          ok = (PetscBool)(PetscAbsReal(d2 - 4) < 1e-10);
        }
        if (!ok) continue;
        for (int d = 0; d < 3; d++) {
          e1[d] = x[3 * b + d] - x[3 * a + d];
          e2[d] = x[3 * c + d] - x[3 * a + d];
        }
        n[0] = e1[1] * e2[2] - e1[2] * e2[1];
        n[1] = e1[2] * e2[0] - e1[0] * e2[2];
        n[2] = e1[0] * e2[1] - e1[1] * e2[0];
        for (int d = 0; d < 3; d++) dot += n[d] * x[3 * a + d];
        f[3 * nf]     = a;
        f[3 * nf + 1] = dot > 0 ? b : c;
        f[3 * nf + 2] = dot > 0 ? c : b;
        nf++;
      }
  PetscCheck(nf == 20, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Icosahedron construction found %" PetscInt_FMT " faces, not 20", nf);
  *xyz = x;
  *fv  = f;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSurfaceCreate_Sphere(MPI_Comm comm, const ErmSurfaceParams *given, ErmMesh *mesh)
{
  ErmSurfaceParams p   = *given;
  const PetscReal  L[3] = {0, 0, 0};
  const PetscBool  per[3] = {PETSC_FALSE, PETSC_FALSE, PETSC_FALSE};
  PetscReal       *x = NULL;
  PetscInt        *fv = NULL, nv = 0, nf = 0;
  ErmOffset       *fo = NULL;
  PetscMPIInt      rank;

  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceResolve_Sphere(comm, &p));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    PetscCall(IcosahedronCreate(&x, &fv));
    nv = 12;
    nf = 20;
    PetscCall(PetscCalloc1(9 * nf, &fo));
    for (PetscInt v = 0; v < nv; v++) {
      PetscReal r = PetscSqrtReal(x[3 * v] * x[3 * v] + x[3 * v + 1] * x[3 * v + 1] + x[3 * v + 2] * x[3 * v + 2]);
      for (int d = 0; d < 3; d++) x[3 * v + d] *= p.radius / r;
    }
  }
  PetscCall(ErmMeshCreateFromArrays(comm, L, per, nv, x, NULL, nf, fv, fo, 0, NULL, NULL, mesh));
  PetscCall(ErmFreeArrays(&x, &fv, &fo, NULL));
  for (PetscInt l = 0; l < p.refine; l++) {
    ErmMesh      fine;
    PetscScalar *xf;
    PetscInt     nv_old = (*mesh)->nv;
    PetscCall(ErmMeshRefine(*mesh, ERM_REFINE_MIDPOINT, &fine));
    PetscCall(ErmMeshDestroy(mesh));
    *mesh = fine;
    PetscCall(VecGetArray(fine->X, &xf));
    for (PetscInt v = nv_old; v < fine->nv; v++) {
      PetscReal r = PetscSqrtReal(xf[3 * v] * xf[3 * v] + xf[3 * v + 1] * xf[3 * v + 1] + xf[3 * v + 2] * xf[3 * v + 2]);
      for (int d = 0; d < 3; d++) xf[3 * v + d] *= p.radius / r;
    }
    PetscCall(VecRestoreArray(fine->X, &xf));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}
