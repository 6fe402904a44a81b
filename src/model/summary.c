/* The model layer's keys in the run summary: "renormalization" (always) and, with
   -analytic_phases, "analytic_phases" (the flat and sponge minima of docs/phase-diagram.md). */
#include <ermorph/private/modelimpl.h>
#include <cjson/cJSON.h>
#include <math.h>

static cJSON *ErmNum(double v) { return isfinite(v) ? cJSON_CreateNumber(v) : cJSON_CreateNull(); }

static void ErmAddCouplings(cJSON *o, const char *name, const ErmCouplings *c)
{
  cJSON *k = cJSON_AddObjectToObject(o, name);
  cJSON_AddItemToObject(k, "kappa", ErmNum(c->kappa));
  cJSON_AddItemToObject(k, "kappa_G", ErmNum(c->kappa_G));
  cJSON_AddItemToObject(k, "mu", ErmNum(c->mu));
  cJSON_AddItemToObject(k, "Delta", ErmNum(c->Delta));
  cJSON_AddItemToObject(k, "B", ErmNum(c->B));
}

static void ErmAddMinimum(cJSON *o, const char *name, const char *xname, const ErmPhaseMinimum *m)
{
  cJSON *k = cJSON_AddObjectToObject(o, name);
  cJSON_AddItemToObject(k, xname, ErmNum(m->x));
  cJSON_AddItemToObject(k, "f", ErmNum(m->f));
  cJSON_AddBoolToObject(k, "at_lower_bound", m->at_lower);
  cJSON_AddBoolToObject(k, "at_upper_bound", m->at_upper);
  cJSON_AddStringToObject(k, "message", m->message);
}

PetscErrorCode ErmPhysicsSummaryAdd(MPI_Comm comm, const ErmRenormalization *renorm, cJSON *root)
{
  ErmRenormalization r;
  cJSON             *o;
  PetscBool          analytic = PETSC_FALSE;

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(&r, sizeof(r)));
  r.mode = ERM_RENORMALIZE_NONE;
  if (renorm) r = *renorm;
  o = cJSON_AddObjectToObject(root, "renormalization");
  cJSON_AddStringToObject(o, "mode", ErmRenormalizeModes[r.mode]);
  cJSON_AddBoolToObject(o, "active", r.active);
  cJSON_AddStringToObject(o, "note", r.note);
  cJSON_AddItemToObject(o, "cutoff", ErmNum(r.cutoff));
  if (r.scale_cell) cJSON_AddStringToObject(o, "scale_option", "cell");
  cJSON_AddItemToObject(o, "scale", ErmNum(r.scale));
  cJSON_AddItemToObject(o, "log_ratio", ErmNum(r.log_ratio));
  cJSON_AddItemToObject(o, "xi_kappa", ErmNum(r.xi_kappa));
  cJSON_AddBoolToObject(o, "B_dimensionally_inconsistent", r.B_dimensionally_inconsistent);
  ErmAddCouplings(o, "bare", &r.bare);
  ErmAddCouplings(o, "renormalized", &r.renormalized);

  PetscCall(PetscOptionsGetBool(NULL, NULL, "-analytic_phases", &analytic, NULL));
  if (analytic && renorm) {
    PetscReal       range[2] = {0, 0};
    PetscInt        n        = 2;
    PetscBool       set;
    ErmSpongeModel  s;
    ErmPhaseMinimum fl, sp;
    cJSON          *a;

    s.mode   = r.active ? r.mode : ERM_RENORMALIZE_NONE;
    s.cutoff = r.cutoff;
    s.scale  = r.scale_cell ? 0 : r.scale;
    s.c      = 0;
    s.bare   = r.active ? r.bare : r.renormalized;
    PetscCall(PetscOptionsGetReal(NULL, NULL, "-sponge_c", &s.c, NULL));
    range[0] = r.active ? r.cutoff : 0.5 * r.renormalized.Delta;
    range[1] = 1000 * range[0];
    PetscCall(PetscOptionsGetRealArray(NULL, NULL, "-analytic_range", range, &n, &set));
    PetscCheck(!set || n == 2, comm, PETSC_ERR_ARG_WRONG, "-analytic_range takes lo,hi");
    PetscCall(ErmFlatMinimize(comm, &r.renormalized, range[0], range[1], &fl));
    PetscCall(ErmSpongeMinimize(comm, &s, range[0], range[1], &sp));
    if (fl.message[0]) PetscCall(PetscPrintf(comm, "ermorph: %s\n", fl.message));
    if (sp.message[0]) PetscCall(PetscPrintf(comm, "ermorph: %s\n", sp.message));
    a = cJSON_AddObjectToObject(root, "analytic_phases");
    cJSON_AddItemToObject(a, "range_lo", ErmNum(range[0]));
    cJSON_AddItemToObject(a, "range_hi", ErmNum(range[1]));
    cJSON_AddItemToObject(a, "sponge_c", ErmNum(s.c));
    ErmAddMinimum(a, "flat", "d", &fl);
    ErmAddMinimum(a, "sponge", "lambda", &sp);
    cJSON_AddBoolToObject(a, "sponge_uv_runaway", sp.at_lower);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}
