/* helicoid: one turn of the ramp x = v cos u, y = v sin u, z = c u, r <= v <= R, periodic in z
   with period 2 pi c. Structured and staggered: n_u = 16 2^N vertices per turn, n_v = n_v0 2^N
   strips across, row j turned by half a u-step against row j-1. The rows are uniform in the
   conformal coordinate w = asinh(v/c) (ds^2 = (v^2 + c^2)(du^2 + dw^2)), so the triangles are nearly
   equilateral at every radius; n_v0 is chosen for that at level 0. Faces that pass u = 2 pi wrap to u = 0 with z
   offset +1. Normals have a positive z component (counter-clockwise in (v, u)). chi = 0, two free
   helical edges. Vertex u values are reduced into [0, 2 pi), so vertices lie in 0 <= z < 2 pi c. */
#include "surfaceimpl.h"

#define HELICOID_NU0 16

static PetscReal HelicoidStrips0(const ErmSurfaceParams *p)
{
  const PetscReal W = PetscAsinhReal(p->radius / p->pitch) - PetscAsinhReal(p->minor_radius / p->pitch);
  return PetscMax(1, ErmRound(W / (0.5 * PetscSqrtReal(3.0) * 2 * PETSC_PI / HELICOID_NU0)));
}

PetscErrorCode ErmSurfaceResolve_Helicoid(MPI_Comm comm, ErmSurfaceParams *p)
{
  PetscFunctionBeginUser;
  if (p->radius < 0) p->radius = 1;
  if (p->minor_radius < 0) p->minor_radius = 0.2 * p->radius;
  if (p->pitch < 0) p->pitch = 0.25 * p->radius;
  PetscCheck(p->minor_radius < p->radius, comm, PETSC_ERR_ARG_OUTOFRANGE, "-surface_minor_radius %g (inner edge) must be smaller than -surface_radius %g (outer edge) for a helicoid", (double)p->minor_radius, (double)p->radius);
  p->length = -1;
  PetscCheck(HelicoidStrips0(p) <= 1e6, comm, PETSC_ERR_ARG_OUTOFRANGE, "-surface_pitch %g is too small against -surface_radius %g: the helicoid would need %g strips", (double)p->pitch, (double)p->radius, (double)HelicoidStrips0(p));
  PetscCall(ErmSurfaceCheckFaceCount(comm, "helicoid", p->refine, 2 * HELICOID_NU0 * HelicoidStrips0(p)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSurfaceCreate_Helicoid(MPI_Comm comm, const ErmSurfaceParams *given, ErmMesh *mesh)
{
  ErmSurfaceParams p = *given;
  PetscReal        L[3];
  const PetscBool  per[3] = {PETSC_FALSE, PETSC_FALSE, PETSC_TRUE};
  PetscReal       *x  = NULL;
  PetscBool       *fixed = NULL;
  PetscInt        *fv = NULL, nv = 0, nf = 0, nu, nw;
  ErmOffset       *fo = NULL;
  PetscMPIInt      rank;

  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceResolve_Helicoid(comm, &p));
  nu   = HELICOID_NU0 * ((PetscInt)1 << p.refine);
  nw   = (PetscInt)HelicoidStrips0(&p) * ((PetscInt)1 << p.refine);
  L[0] = L[1] = 2.5 * p.radius;
  L[2]        = 2 * PETSC_PI * p.pitch;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    const PetscReal du = 2 * PETSC_PI / nu, w0 = PetscAsinhReal(p.minor_radius / p.pitch), dw = (PetscAsinhReal(p.radius / p.pitch) - w0) / nw;
    nv = nu * (nw + 1);
    nf = 2 * nu * nw;
    PetscCall(PetscCalloc4(3 * nv, &x, nv, &fixed, 3 * nf, &fv, 9 * nf, &fo));
    for (PetscInt j = 0; j <= nw; j++)
      for (PetscInt i = 0; i < nu; i++) {
        /* half-steps: grid point (i, j) sits at u = (2i + j) du / 2, reduced into one turn */
        const PetscInt  s = (2 * i + j) % (2 * nu);
        const PetscReal u = 0.5 * s * du, v = j == 0 ? p.minor_radius : (j == nw ? p.radius : p.pitch * PetscSinhReal(w0 + j * dw));
        x[3 * (j * nu + i)]     = v * PetscCosReal(u);
        x[3 * (j * nu + i) + 1] = v * PetscSinReal(u);
        x[3 * (j * nu + i) + 2] = p.pitch * u;
        fixed[j * nu + i]       = (PetscBool)(p.fix_outer && j == nw);
      }
    for (PetscInt j = 0, f = 0; j < nw; j++)
      for (PetscInt i = 0; i < nu; i++) {
        const PetscInt GI[4] = {i, i + 1, i, i + 1}, GJ[4] = {j, j, j + 1, j + 1};
        /* counter-clockwise in (v, u): the normal's z component is +v / |normal| > 0 */
        const int tri[2][3] = {
          {0, 2, 1},
          {1, 2, 3}
        };
        PetscInt v[4], oz[4];
        for (int c = 0; c < 4; c++) {
          const PetscInt ii = GI[c] % nu;
          /* the stored vertex has u reduced mod 2 pi: the corner is this many turns above it */
          oz[c] = (2 * GI[c] + GJ[c]) / (2 * nu);
          v[c]  = GJ[c] * nu + ii;
        }
        for (int t = 0; t < 2; t++, f++)
          for (int k = 0; k < 3; k++) {
            fv[3 * f + k]         = v[tri[t][k]];
            fo[9 * f + 3 * k + 2] = (ErmOffset)oz[tri[t][k]];
          }
      }
  }
  PetscCall(ErmMeshCreateFromArrays(comm, L, per, nv, x, fixed, nf, fv, fo, 0, NULL, NULL, mesh));
  PetscCall(PetscFree4(x, fixed, fv, fo));
  PetscFunctionReturn(PETSC_SUCCESS);
}
