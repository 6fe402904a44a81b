/* ErmEnergy: the registry of energy terms and the sum over the terms a scene needs.

   Every registered term is created with the energy and reads its own options; ErmEnergySetUp
   builds the ones the mesh needs (each term decides for itself). The energy keeps its terms, with
   their settings, when it is moved to another mesh (ErmEnergySetMesh), and is rebuilt lazily when
   a coefficient changes (ErmEnergySetCoefficient: the renormalisation of src/physics). */
#include <ermorph/private/energyimpl.h>
#include <ermorph/private/hessasm.h>

static PetscFunctionList ErmTermList      = NULL;
static PetscClassId      ErmEnergyClassId = 0;

PetscErrorCode ErmTermRegister(const char name[], ErmTermCreateFn create)
{
  PetscFunctionBeginUser;
  PetscCall(PetscFunctionListAdd(&ErmTermList, name, create));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmTermRegisterAll(void)
{
  PetscFunctionBeginUser;
  if (ErmTermList) PetscFunctionReturn(PETSC_SUCCESS);
#define ERM_TERM(name, Name) PetscCall(ErmTermRegister(#name, ErmTermCreate_##Name));
#include <ermorph/private/energyterms.h>
#undef ERM_TERM
  PetscCall(PetscRegisterFinalize(ErmTermRegisterDestroy));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermRegisterDestroy(void)
{
  PetscFunctionBeginUser;
  PetscCall(PetscFunctionListDestroy(&ErmTermList));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermAddCoefficient(ErmTerm t, const char name[], PetscReal *value)
{
  PetscFunctionBeginUser;
  PetscCheck(t->ncoef < ERM_TERM_MAX_COEFFICIENTS, PETSC_COMM_SELF, PETSC_ERR_PLIB, "term %s: more than %d coefficients", t->name, ERM_TERM_MAX_COEFFICIENTS);
  t->coef[t->ncoef].name  = name;
  t->coef[t->ncoef].value = value;
  t->ncoef++;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermWarn(ErmTerm t, PetscBool cond, const char fmt[], PetscReal value)
{
  char msg[256];

  PetscFunctionBeginUser;
  if (!cond || t->warned) PetscFunctionReturn(PETSC_SUCCESS);
  t->warned = PETSC_TRUE;
  PetscCall(PetscSNPrintf(msg, sizeof(msg), fmt, (double)value));
  PetscCall(PetscPrintf(t->comm, "ermorph: warning: %s\n", msg));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermCreateCoupling(ErmTerm t, const char name[], const char runaway[])
{
  PetscReal *c;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&c));
  t->data    = c;
  t->runaway = runaway;
  PetscCall(ErmTermAddCoefficient(t, name, c));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermNeededCoupling(ErmTerm t, PetscInt count, const char negative[], PetscBool *needed)
{
  const PetscReal c = *(PetscReal *)t->data;

  PetscFunctionBeginUser;
  *needed = (c != 0 && count > 0) ? PETSC_TRUE : PETSC_FALSE;
  if (negative) PetscCall(ErmTermWarn(t, *needed && c < 0 ? PETSC_TRUE : PETSC_FALSE, negative, c));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermCheckFinite(ErmTerm t, const char opt[], PetscReal v)
{
  PetscFunctionBeginUser;
  PetscCheck(!PetscIsInfOrNanReal(v), t->comm, PETSC_ERR_ARG_OUTOFRANGE, "Option %s must be a finite number, got %g", opt, (double)v);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermOptionsReal(ErmTerm t, const char title[], const char opt[], const char help[], PetscReal *value)
{
  PetscFunctionBeginUser;
  PetscOptionsBegin(t->comm, t->prefix, title, "ErmEnergy");
  PetscCall(PetscOptionsReal(opt, help, "ErmEnergy", *value, value, NULL));
  PetscOptionsEnd();
  PetscCall(ErmTermCheckFinite(t, opt, *value));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmTermPatternCliques(ErmTerm t, ErmMesh m, const PetscReal x[], PetscInt *n, const PetscInt **off, const PetscInt **verts, PetscObjectState *state)
{
  PetscFunctionBeginUser;
  (void)m;
  (void)x;
  *n     = t->nclq;
  *off   = t->clq_off;
  *verts = t->clq_v;
  *state = t->clq_state;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermSetCliques(ErmTerm t, ErmMesh m, PetscInt n, const PetscInt off[], const PetscInt local[])
{
  const PetscInt *l2g;

  PetscFunctionBeginUser;
  PetscCall(PetscFree2(t->clq_off, t->clq_v));
  PetscCall(PetscMalloc2(n + 1, &t->clq_off, off[n] + 1, &t->clq_v));
  PetscCall(ISLocalToGlobalMappingGetBlockIndices(m->ltog, &l2g));
  for (PetscInt i = 0; i < off[n]; i++) t->clq_v[i] = l2g[local[i]];
  PetscCall(ISLocalToGlobalMappingRestoreBlockIndices(m->ltog, &l2g));
  PetscCall(PetscArraycpy(t->clq_off, off, n + 1));
  t->nclq = n;
  t->clq_state++;
  t->ops.pattern = ErmTermPatternCliques;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Undo setup: the term no longer acts on the energy's mesh. reset also runs for a term that is
   not built, whose needed() may have sized data to the mesh to decide. */
static PetscErrorCode ErmTermUnbuild(ErmEnergy e, ErmTerm t)
{
  PetscFunctionBeginUser;
  if (t->ops.reset) PetscCall(t->ops.reset(t));
  PetscCall(PetscFree2(t->clq_off, t->clq_v));
  t->nclq = 0;
  if (!t->built) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmMeshReleaseGeometry(e->mesh, t->geometry));
  t->built        = PETSC_FALSE;
  t->energy_value = 0;
  t->bad[0]       = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyCreate(ErmMesh mesh, ErmEnergy *energy)
{
  ErmEnergy    e;
  const char **names;
  int          n;

  PetscFunctionBeginUser;
  PetscCall(ErmTermRegisterAll());
  if (!ErmEnergyClassId) PetscCall(PetscClassIdRegister("ErmEnergy", &ErmEnergyClassId));
  PetscCall(PetscHeaderCreate(e, ErmEnergyClassId, "ErmEnergy", "Sum of energy terms", "ErmEnergy", mesh->comm, ErmEnergyDestroy, ErmEnergyView));
  PetscCall(PetscObjectReference((PetscObject)mesh));
  e->mesh = mesh;
  e->only = -1;
  PetscCall(PetscFunctionListGet(ErmTermList, &names, &n));
  while (n > 0 && !names[n - 1]) n--; /* the list of names may end with NULL */
  e->nterms = n;
  PetscCall(PetscCalloc2(n, &e->terms, n, &e->names));
  for (PetscInt i = 0; i < e->nterms; i++) {
    ErmTermCreateFn create;
    ErmTerm         t;
    PetscCall(PetscFunctionListFind(ErmTermList, names[i], &create));
    PetscCall(PetscNew(&t));
    PetscCall(PetscStrncpy(t->name, names[i], sizeof(t->name)));
    t->comm   = mesh->comm;
    t->energy = e;
    PetscCall(create(t));
    e->terms[i] = t;
    e->names[i] = t->name;
  }
  PetscCall(PetscFree(names));
  *energy = e;
  PetscFunctionReturn(PETSC_SUCCESS);
}

ErmMesh ErmEnergyGetMesh(ErmEnergy e)
{
  return e->mesh;
}

PetscErrorCode ErmEnergySetOptionsPrefix(ErmEnergy e, const char prefix[])
{
  PetscFunctionBeginUser;
  PetscCall(PetscObjectSetOptionsPrefix((PetscObject)e, prefix));
  for (PetscInt i = 0; i < e->nterms; i++) e->terms[i]->prefix = ((PetscObject)e)->prefix;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyDestroy(ErmEnergy *energy)
{
  ErmEnergy e;

  PetscFunctionBeginUser;
  if (!ErmObjectRelease(energy)) PetscFunctionReturn(PETSC_SUCCESS);
  e = *energy;
  for (PetscInt i = 0; i < e->nterms; i++) {
    ErmTerm t = e->terms[i];
    PetscCall(ErmTermUnbuild(e, t));
    if (t->ops.destroy) PetscCall(t->ops.destroy(t));
    PetscCall(PetscFree(t->data));
    PetscCall(PetscFree(t));
  }
  PetscCall(PetscFree2(e->terms, e->names));
  PetscCall(VecDestroy(&e->Gl));
  PetscCall(ErmHessAsmDestroy(&e->hasm));
  PetscCall(ErmMeshDestroy(&e->mesh));
  PetscCall(PetscHeaderDestroy(energy));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergySetFromOptions(ErmEnergy e)
{
  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < e->nterms; i++) {
    ErmTerm t = e->terms[i];
    if (t->ops.setfromoptions) PetscCall(t->ops.setfromoptions(t));
  }
  e->setupcalled = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergySetUp(ErmEnergy e)
{
  PetscFunctionBeginUser;
  if (e->setupcalled) PetscFunctionReturn(PETSC_SUCCESS);
  for (PetscInt i = 0; i < e->nterms; i++) {
    ErmTerm   t      = e->terms[i];
    PetscBool needed = PETSC_FALSE;
    char      ev[64];

    PetscCall(ErmTermUnbuild(e, t));
    PetscCall(t->ops.needed(t, e->mesh, &needed));
    if (!needed) continue;
    PetscCall(PetscSNPrintf(ev, sizeof(ev), "ErmE_%s", t->name));
    PetscCall(ErmLogEventGet(ev, &t->event_energy));
    PetscCall(PetscSNPrintf(ev, sizeof(ev), "ErmH_%s", t->name));
    PetscCall(ErmLogEventGet(ev, &t->event_hessian));
    if (t->ops.setup) PetscCall(t->ops.setup(t, e->mesh));
    PetscCall(ErmMeshRequireGeometry(e->mesh, t->geometry));
    t->built = PETSC_TRUE;
  }
  PetscCall(VecDestroy(&e->Gl));
  PetscCall(ErmHessAsmDestroy(&e->hasm)); /* the terms' couplings or the mesh may have changed */
  e->setupcalled = PETSC_TRUE;
  PetscCall(ErmViewFromOptions(e->mesh->comm, "-energy_view", (PetscErrorCode(*)(void *, PetscViewer))ErmEnergyView, e));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergySetMesh(ErmEnergy e, ErmMesh mesh)
{
  PetscFunctionBeginUser;
  PetscCall(PetscObjectReference((PetscObject)mesh));
  for (PetscInt i = 0; i < e->nterms; i++) PetscCall(ErmTermUnbuild(e, e->terms[i]));
  PetscCall(ErmMeshDestroy(&e->mesh));
  e->mesh        = mesh;
  e->setupcalled = PETSC_FALSE;
  for (PetscInt i = 0; i < e->nterms; i++) e->terms[i]->comm = mesh->comm;
  PetscCall(VecDestroy(&e->Gl));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmEnergyFindCoefficient(ErmEnergy e, const char name[], PetscReal **value)
{
  PetscFunctionBeginUser;
  *value = NULL;
  for (PetscInt i = 0; i < e->nterms && !*value; i++)
    for (PetscInt c = 0; c < e->terms[i]->ncoef; c++)
      if (!strcmp(e->terms[i]->coef[c].name, name)) {
        *value = e->terms[i]->coef[c].value;
        break;
      }
  PetscCheck(*value, e->mesh->comm, PETSC_ERR_ARG_UNKNOWN_TYPE, "No energy term has a coefficient named %s", name);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyGetCoefficient(ErmEnergy e, const char name[], PetscReal *value)
{
  PetscReal *v;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyFindCoefficient(e, name, &v));
  *value = *v;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergySetCoefficient(ErmEnergy e, const char name[], PetscReal value)
{
  PetscReal *v;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyFindCoefficient(e, name, &v));
  if (*v == value) PetscFunctionReturn(PETSC_SUCCESS);
  *v             = value;
  e->setupcalled = PETSC_FALSE; /* the terms decide again whether they are needed */
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyView(ErmEnergy e, PetscViewer viewer)
{
  PetscFunctionBeginUser;
  PetscCall(PetscViewerASCIIPrintf(viewer, "ErmEnergy: %" PetscInt_FMT " registered terms%s%s\n", e->nterms, ((PetscObject)e)->prefix ? ", options prefix " : "", ((PetscObject)e)->prefix ? ((PetscObject)e)->prefix : ""));
  PetscCall(PetscViewerASCIIPushTab(viewer));
  for (PetscInt i = 0; i < e->nterms; i++) {
    ErmTerm t = e->terms[i];
    char    line[256];
    size_t  len;
    PetscCall(PetscSNPrintf(line, sizeof(line), "%-14s %-9s", t->name, t->built ? "built" : "not built"));
    for (PetscInt c = 0; c < t->ncoef; c++) {
      PetscCall(PetscStrlen(line, &len));
      PetscCall(PetscSNPrintf(line + len, sizeof(line) - len, "%s %s %g", c ? "," : "", t->coef[c].name, (double)*t->coef[c].value));
    }
    PetscCall(PetscViewerASCIIPrintf(viewer, "%s\n", line));
    if (t->built && t->ops.view) {
      PetscCall(PetscViewerASCIIPushTab(viewer));
      PetscCall(t->ops.view(t, viewer));
      PetscCall(PetscViewerASCIIPopTab(viewer));
    }
  }
  PetscCall(PetscViewerASCIIPopTab(viewer));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergySetOnly(ErmEnergy e, const char name[])
{
  PetscFunctionBeginUser;
  e->only = -1;
  if (!name) PetscFunctionReturn(PETSC_SUCCESS);
  for (PetscInt i = 0; i < e->nterms; i++)
    if (!strcmp(name, e->terms[i]->name)) e->only = i;
  PetscCheck(e->only >= 0, e->mesh->comm, PETSC_ERR_ARG_UNKNOWN_TYPE, "No energy term named %s", name);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscBool ErmEnergyActive(ErmEnergy e, PetscInt i)
{
  return e->terms[i]->built && (e->only < 0 || e->only == i) ? PETSC_TRUE : PETSC_FALSE;
}

PetscReal ErmEnergyFusedTension(ErmEnergy e)
{
  PetscInt ib = -1, it = -1;

  for (PetscInt i = 0; i < e->nterms; i++) {
    if (!strcmp(e->terms[i]->name, "bending")) ib = i;
    if (!strcmp(e->terms[i]->name, "tension")) it = i;
  }
  if (ib < 0 || it < 0 || !ErmEnergyActive(e, ib) || !ErmEnergyActive(e, it)) return 0;
  return *(PetscReal *)e->terms[it]->data;
}

PetscErrorCode ErmEnergyComputeObjectiveGradient(ErmEnergy e, Vec X, PetscReal *E, Vec G)
{
  ErmMesh          m;
  const PetscReal *x;
  PetscScalar     *g = NULL;
  PetscReal       *local, *global;
  char             bad[256] = "";
  const PetscInt   n        = e->nterms;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergySetUp(e));
  m = e->mesh;
  PetscCall(PetscMalloc2(n + 1, &local, n + 1, &global));
  PetscCall(ErmMeshSetCoordinates(m, X));
  if (G) {
    PetscCall(VecZeroEntries(G));
    if (m->g2l && !e->Gl) PetscCall(VecDuplicate(m->Xl, &e->Gl));
    if (m->g2l) PetscCall(VecZeroEntries(e->Gl));
    PetscCall(VecGetArray(m->g2l ? e->Gl : G, &g));
  }
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  for (PetscInt i = 0; i < n; i++) {
    ErmTerm t = e->terms[i];
    local[i]  = 0;
    if (!ErmEnergyActive(e, i)) continue;
    t->bad[0] = 0;
    PetscCall(PetscLogEventBegin(t->event_energy, 0, 0, 0, 0));
    PetscCall(t->ops.energy_gradient(t, m, x, &local[i], g));
    PetscCall(PetscLogEventEnd(t->event_energy, 0, 0, 0, 0));
    if (t->bad[0] && !bad[0]) PetscCall(PetscSNPrintf(bad, sizeof(bad), "%s: %s", t->name, t->bad));
  }
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  if (G) {
    PetscCall(VecRestoreArray(m->g2l ? e->Gl : G, &g));
    if (m->g2l) { /* contributions to ghosts go to their owners */
      PetscBool remote = PETSC_FALSE;
      PetscCall(VecScatterBegin(m->g2l, e->Gl, G, ADD_VALUES, SCATTER_REVERSE));
      PetscCall(VecScatterEnd(m->g2l, e->Gl, G, ADD_VALUES, SCATTER_REVERSE));
      /* and to vertices outside the local portion (the same terms on every rank) */
      for (PetscInt i = 0; i < n; i++)
        if (ErmEnergyActive(e, i) && e->terms[i]->ops.gradient_remote) {
          PetscCall(e->terms[i]->ops.gradient_remote(e->terms[i], G));
          remote = PETSC_TRUE;
        }
      if (remote) {
        PetscCall(VecAssemblyBegin(G));
        PetscCall(VecAssemblyEnd(G));
      }
    }
  }
  local[n] = bad[0] ? 1 : 0;
  PetscCall(MPIU_Allreduce(local, global, n + 1, MPIU_REAL, MPIU_SUM, m->comm));
  e->total = 0;
  for (PetscInt i = 0; i < n; i++) {
    e->terms[i]->energy_value = global[i];
    e->total += global[i];
  }
  if (global[n] > 0) {
    /* Bad geometry: report it (once per distinct cause) and return an energy a line search rejects. */
    PetscCall(PetscInfo(NULL, "energy is infinite: %s\n", bad));
    e->total = PETSC_INFINITY;
  }
  *E = e->total;
  PetscCall(PetscFree2(local, global));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmEnergyFindTerm(ErmEnergy e, const char name[], ErmTerm *t)
{
  PetscFunctionBeginUser;
  *t = NULL;
  for (PetscInt i = 0; i < e->nterms; i++)
    if (!strcmp(name, e->terms[i]->name)) *t = e->terms[i];
  PetscCheck(*t, e->mesh->comm, PETSC_ERR_ARG_UNKNOWN_TYPE, "No energy term named %s", name);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyGetTermEnergy(ErmEnergy e, const char name[], PetscBool *built, PetscReal *E)
{
  ErmTerm t;

  PetscFunctionBeginUser;
  if (!strcmp(name, "total")) {
    if (built) *built = PETSC_TRUE;
    *E = e->total;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(ErmEnergySetUp(e)); /* "built" is a property of the set-up energy */
  PetscCall(ErmEnergyFindTerm(e, name, &t));
  if (built) *built = t->built;
  *E = t->built ? t->energy_value : 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyGetTermRunaway(ErmEnergy e, const char name[], const char **what)
{
  ErmTerm t;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyFindTerm(e, name, &t));
  *what = t->runaway;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyGetTermNames(ErmEnergy e, PetscInt *n, const char *const **names)
{
  PetscFunctionBeginUser;
  *n     = e->nterms;
  *names = e->names;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyIsMoebiusInvariant(ErmEnergy e, PetscBool *is)
{
  const ErmMesh m = e->mesh;

  PetscFunctionBeginUser;
  *is = (PetscBool)(!m->periodic[0] && !m->periodic[1] && !m->periodic[2] && m->nbe_global == 0 && m->ns_global == 0);
  if (!*is) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmEnergySetUp(e)); /* the terms a scene needs are built in the setup */
  for (PetscInt i = 0; i < e->nterms; i++)
    if (e->terms[i]->built && strcmp(e->terms[i]->name, "bending") && strcmp(e->terms[i]->name, "gauss")) *is = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyGetBadGeometry(ErmEnergy e, char msg[], size_t len)
{
  PetscFunctionBeginUser;
  msg[0] = 0;
  for (PetscInt i = 0; i < e->nterms; i++)
    if (e->terms[i]->built && e->terms[i]->bad[0]) {
      PetscCall(PetscSNPrintf(msg, len, "%s: %s", e->terms[i]->name, e->terms[i]->bad));
      break;
    }
  PetscFunctionReturn(PETSC_SUCCESS);
}
