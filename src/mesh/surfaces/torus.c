/* torus: of revolution about the z axis, major radius R (axis to tube centre), minor radius r < R,
   non-periodic. Structured and staggered like the cylinder: n_v = 8 2^N rings around the tube,
   n_u = n_u0 2^N vertices per ring, ring j turned by half a u-step against ring j-1. The rings are
   uniform in the conformal coordinate w (dw = r dv / (R + r cos v), so ds^2 = (R + r cos v)^2
   (du^2 + dw^2); w spans W = 2 pi r / sqrt(R^2 - r^2)), so the triangles are nearly equilateral on
   the inner and outer sides alike: n_u0 = round(sqrt(3) pi 8 / W), at least 3. chi = 0, no free edges. */
#include "surfaceimpl.h"

static PetscReal TorusConformalWidth(const ErmSurfaceParams *p) { return 2 * PETSC_PI * p->minor_radius / PetscSqrtReal(p->radius * p->radius - p->minor_radius * p->minor_radius); }
static PetscReal TorusRings0(const ErmSurfaceParams *p) { return PetscMax(3, ErmRound(PetscSqrtReal(3.0) * PETSC_PI * 8 / TorusConformalWidth(p))); }

PetscErrorCode ErmSurfaceResolve_Torus(MPI_Comm comm, ErmSurfaceParams *p)
{
  PetscFunctionBeginUser;
  if (p->radius < 0) p->radius = 1;
  if (p->minor_radius < 0) p->minor_radius = p->radius / PetscSqrtReal(2.0);
  PetscCheck(p->minor_radius < p->radius, comm, PETSC_ERR_ARG_OUTOFRANGE, "-surface_minor_radius %g must be smaller than -surface_radius %g for a torus (otherwise it intersects itself)", (double)p->minor_radius, (double)p->radius);
  p->length = p->pitch = -1;
  p->fix_outer         = PETSC_FALSE;
  PetscCheck(TorusRings0(p) <= 1e6, comm, PETSC_ERR_ARG_OUTOFRANGE, "-surface_minor_radius %g is too small against -surface_radius %g: the torus would need %g vertices around its axis", (double)p->minor_radius, (double)p->radius, (double)TorusRings0(p));
  PetscCall(ErmSurfaceCheckFaceCount(comm, "torus", p->refine, 2 * 8 * TorusRings0(p)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSurfaceCreate_Torus(MPI_Comm comm, const ErmSurfaceParams *given, ErmMesh *mesh)
{
  ErmSurfaceParams p = *given;
  const PetscReal  L[3]   = {0, 0, 0};
  const PetscBool  per[3] = {PETSC_FALSE, PETSC_FALSE, PETSC_FALSE};
  PetscReal       *x  = NULL;
  PetscInt        *fv = NULL, nv = 0, nf = 0, nu, nw;
  PetscMPIInt      rank;

  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceResolve_Torus(comm, &p));
  nw = 8 * ((PetscInt)1 << p.refine);
  nu = (PetscInt)TorusRings0(&p) * ((PetscInt)1 << p.refine);
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    /* v(w) inverts w(v) = 2 r / sqrt(R^2 - r^2) atan(sqrt((R - r)/(R + r)) tan(v/2)) */
    const PetscReal du = 2 * PETSC_PI / nu, dth = PETSC_PI / nw, k = PetscSqrtReal((p.radius + p.minor_radius) / (p.radius - p.minor_radius));
    nv = nu * nw;
    nf = 2 * nu * nw;
    PetscCall(PetscCalloc2(3 * nv, &x, 3 * nf, &fv));
    for (PetscInt j = 0; j < nw; j++)
      for (PetscInt i = 0; i < nu; i++) {
        const PetscReal u = (i + 0.5 * j) * du, w = 2 * PetscAtan2Real(k * PetscSinReal(j * dth), PetscCosReal(j * dth)), rho = p.radius + p.minor_radius * PetscCosReal(w);
        x[3 * (j * nu + i)]     = rho * PetscCosReal(u);
        x[3 * (j * nu + i) + 1] = rho * PetscSinReal(u);
        x[3 * (j * nu + i) + 2] = p.minor_radius * PetscSinReal(w);
      }
    for (PetscInt j = 0, f = 0; j < nw; j++)
      for (PetscInt i = 0; i < nu; i++) {
        /* ring J = nw is ring 0 turned by nw/2 steps (nw is even) */
        const PetscInt GI[4] = {i, i + 1, i, i + 1}, GJ[4] = {j, j, j + 1, j + 1};
        PetscInt       v[4];
        /* (u, w) counter-clockwise is outward: d/du x d/dw points away from the tube's centre */
        const int tri[2][3] = {
          {0, 1, 2},
          {1, 3, 2}
        };
        for (int c = 0; c < 4; c++) v[c] = GJ[c] == nw ? (GI[c] + nw / 2) % nu : GJ[c] * nu + GI[c] % nu;
        for (int t = 0; t < 2; t++, f++)
          for (int k = 0; k < 3; k++) fv[3 * f + k] = v[tri[t][k]];
      }
  }
  PetscCall(ErmMeshCreateFromArrays(comm, L, per, nv, x, NULL, nf, fv, NULL, 0, NULL, NULL, mesh));
  PetscCall(PetscFree2(x, fv));
  PetscFunctionReturn(PETSC_SUCCESS);
}
