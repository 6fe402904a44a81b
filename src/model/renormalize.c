/* Fluctuation renormalisation of the couplings (MODEL.md "Fluctuation renormalisation";
   docs/phase-diagram.md): a separate, switchable layer between the bare options and the energy
   terms. Energies in units of kT (beta = 1). */
#include <ermorph.h>
#include <math.h>

const char *const ErmRenormalizeModes[] = {"none", "paper", "consistent", "ErmRenormalizeMode", "ERM_RENORMALIZE_", NULL};

PetscErrorCode ErmRenormalize(MPI_Comm comm, ErmRenormalizeMode mode, PetscReal a, PetscReal L, const ErmCouplings *bare, ErmCouplings *out)
{
  PetscReal ln, kt, kGt, mut, Dt, Bt;

  PetscFunctionBeginUser;
  *out = *bare;
  if (mode == ERM_RENORMALIZE_NONE) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCheck(a > 0 && PetscIsNormalReal(a), comm, PETSC_ERR_ARG_OUTOFRANGE, "-cutoff %g: the molecular cut-off a must be a positive number", (double)a);
  PetscCheck(L > 0 && PetscIsNormalReal(L), comm, PETSC_ERR_ARG_OUTOFRANGE, "-scale %g: the length scale L must be a positive number", (double)L);
  PetscCheck(L >= a, comm, PETSC_ERR_ARG_OUTOFRANGE, "-scale %g is below -cutoff %g: renormalisation integrates out the modes between a and L, so L >= a", (double)L, (double)a);
  ln  = PetscLogReal(L / a);
  kt  = bare->kappa - 3.0 / (4.0 * PETSC_PI) * ln;
  /* xi_kappa = a exp(4 pi kappa0 / 3) is where kappa~ vanishes; at or beyond it the membrane is
     crumpled on the scale L and every formula below divides by kappa~ */
  PetscCheck(kt > 0, comm, PETSC_ERR_ARG_OUTOFRANGE,
             "Renormalised bending modulus kappa~ = kappa0 - 3/(4 pi) ln(L/a) = %g <= 0 (kappa0 %g, L %g, a %g): L is at or beyond the persistence length xi_kappa = a exp(4 pi kappa0/3) = %g, where the membrane is crumpled; choose -scale L < xi_kappa (or -renormalize none)",
             (double)kt, (double)bare->kappa, (double)L, (double)a, (double)(a * PetscExpReal(4.0 * PETSC_PI * bare->kappa / 3.0)));
  kGt = bare->kappa_G + 5.0 / (6.0 * PETSC_PI) * ln;
  mut = ln > 0 ? bare->mu + bare->mu / (4.0 * PETSC_PI * bare->kappa) * ln : bare->mu;
  Dt  = mut != 0 ? a + 1.0 / PetscSqrtReal(kt * PetscAbsReal(mut)) : bare->Delta;
  if (mode == ERM_RENORMALIZE_PAPER) {
    /* the paper's formula as written, delta0 = a; kappa as written (bare). Dimensionally
       inconsistent: the added term is an energy per volume, B0 an energy per area. */
    PetscCheck(Dt > a, comm, PETSC_ERR_ARG_OUTOFRANGE, "-renormalize paper: Delta~ %g must exceed delta0 = a = %g (the formula divides by (Delta~ - delta0)^4)", (double)Dt, (double)a);
    Bt = bare->B + PETSC_PI * PETSC_PI * Dt / (PetscPowReal(2.0, 2.0 / 3.0) * bare->kappa * PetscPowReal(Dt - a, 4));
  } else {
    /* consistent: U''(d*) of 4 B [(D/d)^12 - (D/d)^6] at d* = 2^(1/6) D is 72 B / (2^(1/3) D^2);
       matched to Helfrich's steric V_H'' = (9 pi^2/64) kT^2 / (kappa~ d_f^4), d_f = d* - a the
       free (water) spacing: B~ = B0 + 2^(1/3) pi^2 D~^2 / (512 kappa~ d_f^4). */
    PetscReal df = PetscPowReal(2.0, 1.0 / 6.0) * Dt - a;
    PetscCheck(df > 0, comm, PETSC_ERR_ARG_OUTOFRANGE, "-renormalize consistent: the free spacing 2^(1/6) Delta~ - a = %g must be > 0 (Delta~ %g, a %g)", (double)df, (double)Dt, (double)a);
    Bt = bare->B + PetscPowReal(2.0, 1.0 / 3.0) * PETSC_PI * PETSC_PI * Dt * Dt / (512.0 * kt * PetscPowReal(df, 4));
  }
  out->kappa   = kt;
  out->kappa_G = kGt;
  out->mu      = mut;
  out->Delta   = Dt;
  out->B       = Bt;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRenormalizationSetFromOptions(MPI_Comm comm, const PetscReal cell[3], const PetscBool periodic[3], const ErmCouplings *bare, ErmRenormalization *r)
{
  char      scale[64] = "";
  PetscBool scale_set, cutoff_set;
  PetscInt  mode = ERM_RENORMALIZE_CONSISTENT;

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(r, sizeof(*r)));
  r->bare = r->renormalized = *bare;
  r->cutoff = 0;
  PetscOptionsBegin(comm, NULL, "Fluctuation renormalisation (docs/phase-diagram.md)", "ErmRenormalize");
  PetscCall(PetscOptionsEList("-renormalize", "Renormalise kappa, kappa_G, mu, Delta, B at scale -scale over cut-off -cutoff: none, paper (its B~, dimensionally inconsistent), consistent (B~ from U''(d*) = Helfrich's compression); acts only with -scale and -cutoff", "ErmRenormalize", ErmRenormalizeModes, 3, ErmRenormalizeModes[mode], &mode, NULL));
  PetscCall(PetscOptionsReal("-cutoff", "Renormalisation: molecular cut-off length a (also delta0, the double-layer width)", "ErmRenormalize", r->cutoff, &r->cutoff, &cutoff_set));
  PetscCall(PetscOptionsString("-scale", "Renormalisation: length scale L (a number, or 'cell': the longest periodic cell edge)", "ErmRenormalize", scale, scale, sizeof(scale), &scale_set));
  PetscOptionsEnd();
  r->mode = (ErmRenormalizeMode)mode;
  if (r->mode == ERM_RENORMALIZE_NONE) {
    PetscCall(PetscStrncpy(r->note, "-renormalize none: bare parameters", sizeof(r->note)));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (!scale_set && !cutoff_set) {
    PetscCall(PetscStrncpy(r->note, "inactive: no -scale and -cutoff given, bare parameters used", sizeof(r->note)));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCheck(scale_set && cutoff_set, comm, PETSC_ERR_ARG_WRONG, "-renormalize %s needs both -scale L and -cutoff a (got only %s)", ErmRenormalizeModes[mode], scale_set ? "-scale" : "-cutoff");
  {
    PetscBool is_cell;
    PetscCall(PetscStrcasecmp(scale, "cell", &is_cell));
    if (is_cell) {
      r->scale_cell = PETSC_TRUE;
      r->scale      = 0;
      for (int d = 0; d < 3; d++)
        if (periodic[d]) r->scale = PetscMax(r->scale, cell[d]);
      PetscCheck(r->scale > 0, comm, PETSC_ERR_ARG_WRONG, "-scale cell needs a periodic cell; this mesh has none (give -scale L)");
    } else {
      char *end;
      r->scale = strtod(scale, &end);
      PetscCheck(end != scale && *end == 0, comm, PETSC_ERR_ARG_WRONG, "-scale '%s' must be a number or 'cell'", scale);
    }
  }
  r->active    = PETSC_TRUE;
  r->log_ratio = r->scale > 0 && r->cutoff > 0 ? PetscLogReal(r->scale / r->cutoff) : 0;
  r->xi_kappa  = r->cutoff * PetscExpReal(4.0 * PETSC_PI * bare->kappa / 3.0);
  PetscCall(ErmRenormalize(comm, r->mode, r->cutoff, r->scale, bare, &r->renormalized));
  r->B_dimensionally_inconsistent = r->mode == ERM_RENORMALIZE_PAPER ? PETSC_TRUE : PETSC_FALSE;
  PetscCall(PetscStrncpy(r->note, r->mode == ERM_RENORMALIZE_PAPER ? "paper: B~ adds an energy per volume to an energy per area (dimensionally inconsistent)" : "consistent: B~ matches U''(2^(1/6) Delta~) to Helfrich's 9 pi^2/64 kT^2/(kappa~ d_f^4)", sizeof(r->note)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyRenormalize(ErmEnergy e, ErmRenormalization *r)
{
  ErmMesh      m = ErmEnergyGetMesh(e);
  ErmCouplings bare;
  PetscReal    L[3];
  PetscBool    per[3];
  MPI_Comm     comm;
  Vec          X;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetCoordinates(m, &X));
  PetscCall(PetscObjectGetComm((PetscObject)X, &comm));
  PetscCall(ErmEnergyGetCoefficient(e, "kappa", &bare.kappa));
  PetscCall(ErmEnergyGetCoefficient(e, "kappa_G", &bare.kappa_G));
  PetscCall(ErmEnergyGetCoefficient(e, "mu", &bare.mu));
  PetscCall(ErmEnergyGetCoefficient(e, "Delta", &bare.Delta));
  PetscCall(ErmEnergyGetCoefficient(e, "B", &bare.B));
  PetscCall(ErmMeshGetCell(m, L, per));
  PetscCall(ErmRenormalizationSetFromOptions(comm, L, per, &bare, r));
  PetscCall(ErmEnergySetCoefficient(e, "kappa", r->renormalized.kappa));
  PetscCall(ErmEnergySetCoefficient(e, "kappa_G", r->renormalized.kappa_G));
  PetscCall(ErmEnergySetCoefficient(e, "mu", r->renormalized.mu));
  PetscCall(ErmEnergySetCoefficient(e, "Delta", r->renormalized.Delta));
  PetscCall(ErmEnergySetCoefficient(e, "B", r->renormalized.B));
  PetscFunctionReturn(PETSC_SUCCESS);
}
