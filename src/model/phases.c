/* Analytic free energy densities of the flat (FL) and sponge (SP) phases (MODEL.md "Phases";
   docs/phase-diagram.md), with their minimisers over the lattice parameter. kT = 1. */
#include <ermorph.h>
#include <math.h>

/* Schwarz P in a cubic cell of edge lambda: area / lambda^2 (MODEL.md reference value). */
#define ERM_SCHWARZ_P_AREA 2.345102884

PetscReal ErmFlatFreeEnergyDensity(const ErmCouplings *c, PetscReal d)
{
  PetscReal x = PetscPowReal(c->Delta / d, 6);
  return (c->mu + 4 * c->B * (x * x - x)) / d;
}

/* d^2 f'(d) = d U'(d) - (mu + U(d)) = -52 B x^2 + 28 B x - mu, x = (Delta/d)^6 */
static PetscReal ErmFlatSlope(const ErmCouplings *c, PetscReal d)
{
  PetscReal x = PetscPowReal(c->Delta / d, 6);
  return -52 * c->B * x * x + 28 * c->B * x - c->mu;
}

PetscErrorCode ErmFlatStationary(const ErmCouplings *c, PetscBool *exists, PetscReal *d, PetscReal *f)
{
  PetscReal disc, x;

  PetscFunctionBeginUser;
  *exists = PETSC_FALSE;
  *d = *f = NAN;
  if (c->B <= 0) PetscFunctionReturn(PETSC_SUCCESS); /* f = mu/d: monotone */
  disc = 196 - 52 * c->mu / c->B;
  if (disc < 0) PetscFunctionReturn(PETSC_SUCCESS); /* mu > 49 B / 13: no stationary point */
  x = (14 + PetscSqrtReal(disc)) / 52; /* the local minimum (the other root is a maximum) */
  *exists = PETSC_TRUE;
  *d      = c->Delta * PetscPowReal(x, -1.0 / 6.0);
  *f      = 24 * c->B * x * (1 - 2 * x) / *d;
  PetscFunctionReturn(PETSC_SUCCESS);
}

#define ERM_NGRID 400

PetscErrorCode ErmFlatMinimize(MPI_Comm comm, const ErmCouplings *c, PetscReal dmin, PetscReal dmax, ErmPhaseMinimum *r)
{
  PetscInt  imin = 0;
  PetscReal fmin = PETSC_INFINITY, lo, hi;

  PetscFunctionBeginUser;
  PetscCheck(dmin > 0 && dmax > dmin, comm, PETSC_ERR_ARG_OUTOFRANGE, "flat: the spacing range [%g, %g] must have 0 < d_min < d_max", (double)dmin, (double)dmax);
  PetscCall(PetscMemzero(r, sizeof(*r)));
  /* global search on a logarithmic grid, then bisection on the sign of the analytic f'(d) */
  for (PetscInt i = 0; i < ERM_NGRID; i++) {
    PetscReal d = dmin * PetscPowReal(dmax / dmin, (PetscReal)i / (ERM_NGRID - 1)), fd = ErmFlatFreeEnergyDensity(c, d);
    if (fd < fmin) fmin = fd, imin = i;
  }
  lo = dmin * PetscPowReal(dmax / dmin, (PetscReal)PetscMax(imin - 1, 0) / (ERM_NGRID - 1));
  hi = dmin * PetscPowReal(dmax / dmin, (PetscReal)PetscMin(imin + 1, ERM_NGRID - 1) / (ERM_NGRID - 1));
  if (imin == 0 && ErmFlatSlope(c, dmin) >= 0) {
    r->x = dmin, r->at_lower = PETSC_TRUE;
  } else if (imin == ERM_NGRID - 1 && ErmFlatSlope(c, dmax) <= 0) {
    r->x = dmax, r->at_upper = PETSC_TRUE;
  } else {
    for (int it = 0; it < 200 && hi - lo > 4 * PETSC_MACHINE_EPSILON * hi; it++) {
      PetscReal mid = 0.5 * (lo + hi);
      if (ErmFlatSlope(c, mid) < 0) lo = mid;
      else hi = mid;
    }
    r->x = 0.5 * (lo + hi);
  }
  r->f = ErmFlatFreeEnergyDensity(c, r->x);
  if (r->at_lower) PetscCall(PetscSNPrintf(r->message, sizeof(r->message), "flat: f decreases towards d = %g (the lower bound): the layers collapse onto the cut-off", (double)dmin));
  else if (r->at_upper) PetscCall(PetscSNPrintf(r->message, sizeof(r->message), "flat: f decreases up to d = %g (the upper bound): the layers unbind", (double)dmax));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSpongeFreeEnergyDensity(MPI_Comm comm, const ErmSpongeModel *s, PetscReal lambda, PetscReal *f)
{
  ErmCouplings c = s->bare;

  PetscFunctionBeginUser;
  PetscCheck(lambda > 0, comm, PETSC_ERR_ARG_OUTOFRANGE, "sponge: lambda %g must be > 0", (double)lambda);
  if (s->mode != ERM_RENORMALIZE_NONE) PetscCall(ErmRenormalize(comm, s->mode, s->cutoff, s->scale > 0 ? s->scale : lambda, &s->bare, &c));
  /* chi = -4 per cell: Gauss-Bonnet gives kappa_G~ Int K = 2 pi (-4) kappa_G~ */
  *f = (ERM_SCHWARZ_P_AREA * c.mu * lambda * lambda + 2 * PETSC_PI * (-4) * c.kappa_G + s->c) / (lambda * lambda * lambda);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSpongeMinimize(MPI_Comm comm, const ErmSpongeModel *s, PetscReal lmin, PetscReal lmax, ErmPhaseMinimum *r)
{
  PetscInt  imin = 0;
  PetscReal fmin = PETSC_INFINITY, f[ERM_NGRID], lam[ERM_NGRID], lo, hi;

  PetscFunctionBeginUser;
  PetscCheck(lmin > 0 && lmax > lmin, comm, PETSC_ERR_ARG_OUTOFRANGE, "sponge: the lambda range [%g, %g] must have 0 < lambda_min < lambda_max", (double)lmin, (double)lmax);
  PetscCheck(s->mode == ERM_RENORMALIZE_NONE || lmin >= s->cutoff, comm, PETSC_ERR_ARG_OUTOFRANGE, "sponge: lambda_min %g is below the cut-off a = %g", (double)lmin, (double)s->cutoff);
  PetscCall(PetscMemzero(r, sizeof(*r)));
  for (PetscInt i = 0; i < ERM_NGRID; i++) {
    lam[i] = lmin * PetscPowReal(lmax / lmin, (PetscReal)i / (ERM_NGRID - 1));
    PetscCall(ErmSpongeFreeEnergyDensity(comm, s, lam[i], &f[i]));
    if (f[i] < fmin) fmin = f[i], imin = i;
  }
  if (imin == 0) {
    /* the UV runaway: f still decreasing at the smallest allowed cell */
    r->x = lmin, r->f = f[0], r->at_lower = PETSC_TRUE;
    PetscCall(PetscSNPrintf(r->message, sizeof(r->message), "sponge: UV runaway: f decreases as lambda -> %g (the lower bound): the topological -8 pi kappa_G~ (+ c) < 0 wins at small lambda (kappa_G > 0), so the minimum is the bound, not a lattice parameter", (double)lmin));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (imin == ERM_NGRID - 1) {
    r->x = lmax, r->f = f[imin], r->at_upper = PETSC_TRUE;
    PetscCall(PetscSNPrintf(r->message, sizeof(r->message), "sponge: f decreases up to lambda = %g (the upper bound): no finite sponge", (double)lmax));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  /* golden section on the bracketing grid interval (f is smooth; |dlambda| ~ sqrt(eps) lambda) */
  lo = lam[imin - 1], hi = lam[imin + 1];
  {
    const PetscReal g = 0.5 * (PetscSqrtReal(5.0) - 1);
    PetscReal       x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo), f1, f2;
    PetscCall(ErmSpongeFreeEnergyDensity(comm, s, x1, &f1));
    PetscCall(ErmSpongeFreeEnergyDensity(comm, s, x2, &f2));
    for (int it = 0; it < 200 && hi - lo > 1e-12 * hi; it++) {
      if (f1 < f2) {
        hi = x2, x2 = x1, f2 = f1, x1 = hi - g * (hi - lo);
        PetscCall(ErmSpongeFreeEnergyDensity(comm, s, x1, &f1));
      } else {
        lo = x1, x1 = x2, f1 = f2, x2 = lo + g * (hi - lo);
        PetscCall(ErmSpongeFreeEnergyDensity(comm, s, x2, &f2));
      }
    }
  }
  r->x = 0.5 * (lo + hi);
  PetscCall(ErmSpongeFreeEnergyDensity(comm, s, r->x, &r->f));
  PetscFunctionReturn(PETSC_SUCCESS);
}
