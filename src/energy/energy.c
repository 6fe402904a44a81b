/* ErmEnergy: the registry of energy terms, the parameters, and the sum over the built terms. */
#include <ermorph/private/energyimpl.h>
#include <ermorph/private/hessasm.h>

/* Fixed order: the summary lists every term in this order, built or not. */
static const char *const ErmTermNames[] = {"bending", "gauss", "tension", "line", "tubule", "selfavoid", "pressure"};
#define ERM_NTERMS ((PetscInt)(sizeof(ErmTermNames) / sizeof(ErmTermNames[0])))

static PetscFunctionList ErmTermList = NULL;

struct _p_ErmEnergy {
  ErmMesh       mesh;
  ErmParams     params;
  ErmTerm       terms[ERM_NTERMS]; /* NULL where not built */
  PetscInt      only;              /* -1: all; otherwise the index of the one term evaluated */
  PetscReal     total;
  Vec           Gl;                /* local gradient (owned + ghosts) on distributed meshes */
  ErmRenormalization renorm;       /* bare and renormalised couplings (src/physics/renormalize.c) */
  ErmHessAsm    hasm;              /* preassembled Hessian rows (hessasm.c), made at the first Hessian */
};

/* The assembly that ErmMatAddBlocks adds into while ErmEnergyComputeHessian runs the terms
   (the terms' hessian ops receive only the Mat). */
static ErmHessAsm ErmHessAsmActive  = NULL;
static Mat        ErmHessAsmActiveH = NULL;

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
  PetscCall(ErmTermRegister("bending", ErmTermCreate_Bending));
  PetscCall(ErmTermRegister("gauss", ErmTermCreate_Gauss));
  PetscCall(ErmTermRegister("tension", ErmTermCreate_Tension));
  PetscCall(ErmTermRegister("line", ErmTermCreate_Line));
  PetscCall(ErmTermRegister("tubule", ErmTermCreate_Tubule));
  PetscCall(ErmTermRegister("pressure", ErmTermCreate_Pressure));
  PetscCall(ErmTermRegister("selfavoid", ErmTermCreate_Selfavoid));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyCreate(ErmMesh mesh, ErmEnergy *energy)
{
  ErmEnergy e;

  PetscFunctionBeginUser;
  PetscCall(ErmTermRegisterAll());
  PetscCall(PetscNew(&e));
  e->mesh = mesh;
  e->only = -1;
  *energy = e;
  PetscFunctionReturn(PETSC_SUCCESS);
}

ErmMesh ErmEnergyGetMesh(ErmEnergy e) { return e->mesh; }

PetscErrorCode ErmEnergyGetRenormalization(ErmEnergy e, ErmRenormalization *r)
{
  PetscFunctionBeginUser;
  *r = e->renorm;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyDestroy(ErmEnergy *energy)
{
  ErmEnergy e;

  PetscFunctionBeginUser;
  if (!energy || !*energy) PetscFunctionReturn(PETSC_SUCCESS);
  e = *energy;
  for (PetscInt i = 0; i < ERM_NTERMS; i++) {
    ErmTerm t = e->terms[i];
    if (!t) continue;
    PetscCall(ErmMeshReleaseGeometry(e->mesh, t->geometry));
    if (t->ops.destroy) PetscCall(t->ops.destroy(t));
    PetscCall(PetscFree(t));
  }
  PetscCall(VecDestroy(&e->Gl));
  PetscCall(ErmHessAsmDestroy(&e->hasm));
  PetscCall(PetscFree(e));
  *energy = NULL;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmCheckFinite(MPI_Comm comm, const char opt[], PetscReal v)
{
  PetscFunctionBeginUser;
  PetscCheck(!PetscIsInfOrNanReal(v), comm, PETSC_ERR_ARG_OUTOFRANGE, "Option %s must be a finite number, got %g", opt, (double)v);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Refuse what makes no physical sense before any work; warn about legal but dangerous choices. */
/* A parameter warning, printed once per value: the relaxation rebuilds its energy after every
   remesh and refinement, which used to repeat the same warning every cycle. */
static PetscErrorCode ErmParamWarnOnce(MPI_Comm comm, int kind, PetscReal value, const char fmt[])
{
  static PetscReal warned[4];
  static PetscBool any[4];
  char             msg[256];

  PetscFunctionBeginUser;
  if (any[kind] && warned[kind] == value) PetscFunctionReturn(PETSC_SUCCESS);
  any[kind]    = PETSC_TRUE;
  warned[kind] = value;
  PetscCall(PetscSNPrintf(msg, sizeof(msg), fmt, (double)value));
  PetscCall(PetscPrintf(comm, "ermorph: warning: %s\n", msg));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmParamsCheck(ErmEnergy e)
{
  ErmParams *p = &e->params;
  MPI_Comm   comm = e->mesh->comm;
  PetscInt   nbe, ns;

  PetscFunctionBeginUser;
  PetscCall(ErmCheckFinite(comm, "-kappa", p->kappa));
  PetscCall(ErmCheckFinite(comm, "-kappa_G", p->kappa_G));
  PetscCall(ErmCheckFinite(comm, "-mu", p->mu));
  PetscCall(ErmCheckFinite(comm, "-gamma", p->gamma));
  PetscCall(ErmCheckFinite(comm, "-tubule_gamma", p->Gamma));
  PetscCall(ErmCheckFinite(comm, "-pressure", p->pressure));
  PetscCall(ErmCheckFinite(comm, "-B", p->B));
  PetscCall(ErmCheckFinite(comm, "-Delta", p->Delta));
  PetscCall(ErmCheckFinite(comm, "-selfavoid_cutoff", p->cutoff));
  PetscCheck(p->kappa >= 0, comm, PETSC_ERR_ARG_OUTOFRANGE, "-kappa %g: the bending modulus must be >= 0", (double)p->kappa);
  PetscCheck(p->B >= 0, comm, PETSC_ERR_ARG_OUTOFRANGE, "-B %g: the self-avoidance strength must be >= 0", (double)p->B);
  PetscCheck(p->Delta > 0, comm, PETSC_ERR_ARG_OUTOFRANGE, "-Delta %g: the self-avoidance length must be > 0", (double)p->Delta);
  PetscCheck(p->cutoff >= p->Delta, comm, PETSC_ERR_ARG_OUTOFRANGE, "-selfavoid_cutoff %g is below -Delta %g: the search would miss the repulsive core", (double)p->cutoff, (double)p->Delta);
  PetscCheck(p->exclude >= 1, comm, PETSC_ERR_ARG_OUTOFRANGE, "-selfavoid_exclude %" PetscInt_FMT ": at least the first ring must be excluded", p->exclude);
  PetscCall(ErmMeshGetSizes(e->mesh, NULL, NULL, &nbe, &ns));
  if (p->mu < 0) PetscCall(ErmParamWarnOnce(comm, 0, p->mu, "-mu %g < 0: the area can grow without bound (wrinkling at the mesh scale)"));
  if (p->gamma < 0 && nbe) PetscCall(ErmParamWarnOnce(comm, 1, p->gamma, "-gamma %g < 0: free edges can grow without bound"));
  if (p->Gamma < 0 && ns) PetscCall(ErmParamWarnOnce(comm, 2, p->Gamma, "-tubule_gamma %g < 0: tubules can grow without bound"));
  if (p->kappa_G > 0 && nbe) PetscCall(ErmParamWarnOnce(comm, 3, p->kappa_G, "-kappa_G %g > 0 with free edges: the energy may be unbounded below"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergySetFromOptions(ErmEnergy e)
{
  ErmParams *p = &e->params;
  PetscBool  set, cutoff_set;
  MPI_Comm   comm = e->mesh->comm;

  PetscFunctionBeginUser;
  p->kappa    = 5;
  p->mu       = 0;
  p->gamma    = 0;
  p->pressure = 0;
  p->B        = 0;
  p->Delta    = 0.1;
  p->exclude  = 2;
  PetscOptionsBegin(comm, NULL, "Energy parameters (MODEL.md; energies in units of kT)", "ErmEnergy");
  PetscCall(PetscOptionsReal("-kappa", "Bending modulus: kappa/2 Int (c1+c2)^2 dA", "ErmEnergy", p->kappa, &p->kappa, NULL));
  p->kappa_G = p->kappa;
  PetscCall(PetscOptionsReal("-kappa_G", "Gaussian modulus: kappa_G Int K dA (default: kappa)", "ErmEnergy", p->kappa_G, &p->kappa_G, NULL));
  PetscCall(PetscOptionsReal("-mu", "Surface tension: mu * area", "ErmEnergy", p->mu, &p->mu, NULL));
  PetscCall(PetscOptionsReal("-gamma", "Line tension of free edges: gamma * edge length", "ErmEnergy", p->gamma, &p->gamma, NULL));
  p->Gamma = 2 * p->gamma;
  /* MODEL.md's Gamma: PETSc option names are case-insensitive, so "-Gamma" would be "-gamma" */
  PetscCall(PetscOptionsReal("-tubule_gamma", "Line tension of tubules, Gamma: Gamma * tubule length (default: 2 gamma)", "ErmEnergy", p->Gamma, &p->Gamma, NULL));
  PetscCall(PetscOptionsReal("-pressure", "Pressure: -p * enclosed volume", "ErmEnergy", p->pressure, &p->pressure, NULL));
  PetscCall(PetscOptionsReal("-B", "Self-avoidance strength: 4 B Int [(Delta/delta)^12 - (Delta/delta)^6] dA", "ErmEnergy", p->B, &p->B, NULL));
  PetscCall(PetscOptionsReal("-Delta", "Self-avoidance length; the preferred spacing is 2^(1/6) Delta", "ErmEnergy", p->Delta, &p->Delta, NULL));
  p->cutoff = 3 * p->Delta;
  PetscCall(PetscOptionsReal("-selfavoid_cutoff", "Self-avoidance search distance (default: 3 Delta)", "ErmEnergy", p->cutoff, &p->cutoff, &cutoff_set));
  PetscCall(PetscOptionsInt("-selfavoid_exclude", "Self-avoidance: rings of the vertex's own neighbourhood that are not other layers", "ErmEnergy", p->exclude, &p->exclude, NULL));
  PetscOptionsEnd();
  {
    /* fluctuation renormalisation: the terms are built with the renormalised couplings */
    ErmCouplings bare = {p->kappa, p->kappa_G, p->mu, p->Delta, p->B};
    PetscReal    L[3];
    PetscBool    per[3];
    PetscCall(ErmMeshGetCell(e->mesh, L, per));
    PetscCall(ErmRenormalizationSetFromOptions(comm, L, per, &bare, &e->renorm));
    p->kappa   = e->renorm.renormalized.kappa;
    p->kappa_G = e->renorm.renormalized.kappa_G;
    p->mu      = e->renorm.renormalized.mu;
    p->Delta   = e->renorm.renormalized.Delta;
    p->B       = e->renorm.renormalized.B;
    if (!cutoff_set) p->cutoff = 3 * p->Delta;
  }
  PetscCall(ErmParamsCheck(e));

  for (PetscInt i = 0; i < ERM_NTERMS; i++) {
    ErmTermCreateFn create;
    ErmTerm         t;
    PetscBool       needed = PETSC_FALSE;

    PetscCall(PetscFunctionListFind(ErmTermList, ErmTermNames[i], &create));
    PetscCheck(create, comm, PETSC_ERR_PLIB, "No implementation is registered for the energy term %s", ErmTermNames[i]);
    PetscCall(PetscNew(&t));
    PetscCall(PetscStrncpy(t->name, ErmTermNames[i], sizeof(t->name)));
    t->params = p;
    PetscCall(create(t));
    PetscCall(t->ops.needed(t, e->mesh, &needed));
    if (!needed) {
      if (t->ops.destroy) PetscCall(t->ops.destroy(t));
      PetscCall(PetscFree(t));
      continue;
    }
    {
      char ev[64];
      PetscCall(PetscSNPrintf(ev, sizeof(ev), "ErmE_%s", t->name));
      PetscCall(ErmLogEventGet(ev, &t->event_energy));
      PetscCall(PetscSNPrintf(ev, sizeof(ev), "ErmH_%s", t->name));
      PetscCall(ErmLogEventGet(ev, &t->event_hessian));
    }
    if (t->ops.setup) PetscCall(t->ops.setup(t, e->mesh));
    PetscCall(ErmMeshRequireGeometry(e->mesh, t->geometry));
    e->terms[i] = t;
  }
  PetscCall(PetscOptionsHasName(NULL, NULL, "-energy_view", &set));
  if (set) {
    PetscViewer       viewer;
    PetscViewerFormat format;
    PetscCall(PetscOptionsGetViewer(comm, NULL, NULL, "-energy_view", &viewer, &format, &set));
    PetscCall(ErmEnergyView(e, viewer));
    PetscCall(PetscViewerDestroy(&viewer));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyView(ErmEnergy e, PetscViewer viewer)
{
  const ErmParams *p = &e->params;

  PetscFunctionBeginUser;
  PetscCall(PetscViewerASCIIPrintf(viewer, "ErmEnergy: kappa %g, kappa_G %g, mu %g, gamma %g, Gamma %g, pressure %g, B %g, Delta %g\n", (double)p->kappa, (double)p->kappa_G, (double)p->mu, (double)p->gamma, (double)p->Gamma, (double)p->pressure, (double)p->B, (double)p->Delta));
  PetscCall(PetscViewerASCIIPushTab(viewer));
  for (PetscInt i = 0; i < ERM_NTERMS; i++) {
    ErmTerm         t = e->terms[i];
    ErmTermCreateFn create;
    PetscCall(PetscFunctionListFind(ErmTermList, ErmTermNames[i], &create));
    PetscCall(PetscViewerASCIIPrintf(viewer, "%-10s %s\n", ErmTermNames[i], t ? "built" : (create ? "not built (zero coefficient or nothing to act on)" : "not implemented")));
    if (t && t->ops.view) {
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
  for (PetscInt i = 0; i < ERM_NTERMS; i++)
    if (!strcmp(name, ErmTermNames[i])) e->only = i;
  PetscCheck(e->only >= 0, e->mesh->comm, PETSC_ERR_ARG_UNKNOWN_TYPE, "No energy term named %s", name);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscBool ErmEnergyActive(ErmEnergy e, PetscInt i) { return e->terms[i] && (e->only < 0 || e->only == i) ? PETSC_TRUE : PETSC_FALSE; }

PetscErrorCode ErmEnergyComputeObjectiveGradient(ErmEnergy e, Vec X, PetscReal *E, Vec G)
{
  ErmMesh          m = e->mesh;
  const PetscReal *x;
  PetscScalar     *g = NULL;
  PetscReal        local[ERM_NTERMS + 1], global[ERM_NTERMS + 1];
  char             bad[256] = "";

  PetscFunctionBeginUser;
  PetscCall(ErmMeshSetCoordinates(m, X));
  if (G) {
    PetscCall(VecZeroEntries(G));
    if (m->g2l && !e->Gl) PetscCall(VecDuplicate(m->Xl, &e->Gl));
    if (m->g2l) PetscCall(VecZeroEntries(e->Gl));
    PetscCall(VecGetArray(m->g2l ? e->Gl : G, &g));
  }
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  for (PetscInt i = 0; i < ERM_NTERMS; i++) {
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
      for (PetscInt i = 0; i < ERM_NTERMS; i++)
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
  local[ERM_NTERMS] = bad[0] ? 1 : 0;
  PetscCall(MPIU_Allreduce(local, global, ERM_NTERMS + 1, MPIU_REAL, MPIU_SUM, m->comm));
  e->total = 0;
  for (PetscInt i = 0; i < ERM_NTERMS; i++) {
    if (e->terms[i]) e->terms[i]->energy = global[i];
    e->total += global[i];
  }
  if (global[ERM_NTERMS] > 0) {
    /* Bad geometry: report it (once per distinct cause) and return an energy a line search rejects. */
    PetscCall(PetscInfo(NULL, "energy is infinite: %s\n", bad));
    e->total = PETSC_INFINITY;
  }
  *E = e->total;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyGetTermEnergy(ErmEnergy e, const char name[], PetscBool *built, PetscReal *E)
{
  PetscFunctionBeginUser;
  if (!strcmp(name, "total")) {
    if (built) *built = PETSC_TRUE;
    *E = e->total;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  for (PetscInt i = 0; i < ERM_NTERMS; i++)
    if (!strcmp(name, ErmTermNames[i])) {
      if (built) *built = e->terms[i] ? PETSC_TRUE : PETSC_FALSE;
      *E = e->terms[i] ? e->terms[i]->energy : 0;
      PetscFunctionReturn(PETSC_SUCCESS);
    }
  SETERRQ(e->mesh->comm, PETSC_ERR_ARG_UNKNOWN_TYPE, "No energy term named %s", name);
}

PetscErrorCode ErmEnergyGetTermNames(ErmEnergy e, PetscInt *n, const char *const **names)
{
  PetscFunctionBeginUser;
  (void)e;
  *n     = ERM_NTERMS;
  *names = ErmTermNames;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyGetBadGeometry(ErmEnergy e, char msg[], size_t len)
{
  PetscFunctionBeginUser;
  msg[0] = 0;
  for (PetscInt i = 0; i < ERM_NTERMS; i++)
    if (e->terms[i] && e->terms[i]->bad[0]) {
      PetscCall(PetscSNPrintf(msg, len, "%s: %s", e->terms[i]->name, e->terms[i]->bad));
      break;
    }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ Hessian */

/* Mark the local vertices coupled to v by the coupling kinds in `which`. */
static void ErmMarkCoupled(ErmMesh m, PetscInt v, PetscInt which, const PetscInt *vs_off, const PetscInt *vs, PetscInt *mark, PetscInt stamp, PetscInt *list, PetscInt *n)
{
  PetscInt ring[256], nr, ring2[256], nr2;

#define ERM_MARK(u) \
  do { \
    if (mark[u] != stamp) { \
      mark[u]    = stamp; \
      list[(*n)++] = (u); \
    } \
  } while (0)
  ERM_MARK(v);
  if (which & (ERM_COUPLING_FACE | ERM_COUPLING_STAR)) {
    nr = ErmMeshVertexRing(m, v, ring, 256);
    for (PetscInt i = 0; i < nr; i++) ERM_MARK(ring[i]);
    if (which & ERM_COUPLING_STAR)
      for (PetscInt i = -1; i < nr; i++) {
        PetscInt k = i < 0 ? v : ring[i];
        if (m->vflags[k] & ERM_VERTEX_EDGE) continue;
        nr2 = ErmMeshVertexRing(m, k, ring2, 256);
        ERM_MARK(k);
        for (PetscInt j = 0; j < nr2; j++) ERM_MARK(ring2[j]);
      }
  }
  if (which & ERM_COUPLING_SEGMENT)
    for (PetscInt i = vs_off[v]; i < vs_off[v + 1]; i++) ERM_MARK(vs[i]);
#undef ERM_MARK
}

/* Dynamic couplings (ErmTermOps.pattern): the union of the built terms' cliques at the current
   coordinates as owned vertex -> coupled vertices in global numbers, CSR (xo, xv; duplicates
   allowed), and each term's pattern state in states[] (0 for terms without a pattern). A clique
   made on one rank may hold vertices owned by others (a self-avoidance contact across the
   partition): it is sent once to each such owner, which adds its rows. */
static PetscErrorCode ErmEnergyDynamicPattern(ErmEnergy e, PetscInt **xo, PetscInt **xv, PetscObjectState states[])
{
  ErmMesh          m  = e->mesh;
  const PetscInt   lo = m->vstart, hi = m->vstart + m->nv_owned;
  const PetscReal *x;
  PetscInt         ncl = 0, nent = 0, *coff, *cv, *cnt = NULL;

  PetscFunctionBeginUser;
  /* this rank's cliques, in one list */
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  for (int pass = 0; pass < 2; pass++) {
    if (pass == 1) {
      PetscCall(PetscMalloc2(ncl + 1, &coff, nent + 1, &cv));
      coff[0] = 0;
      ncl = nent = 0;
    }
    for (PetscInt i = 0; i < ERM_NTERMS; i++) {
      ErmTerm          t = e->terms[i];
      PetscInt         nc;
      const PetscInt  *off, *vs;
      PetscObjectState st;
      states[i] = 0;
      if (!t || !t->ops.pattern) continue;
      PetscCall(t->ops.pattern(t, m, x, &nc, &off, &vs, &st));
      states[i] = st;
      if (pass == 1) {
        PetscCall(PetscArraycpy(&cv[nent], &vs[off[0]], off[nc] - off[0]));
        for (PetscInt c = 0; c < nc; c++) coff[ncl + c + 1] = nent + off[c + 1] - off[0];
      }
      ncl += nc;
      nent += off[nc] - off[0];
    }
  }
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  if (m->distributed) {
    /* send each clique once to every other owner of one of its vertices: [size, vertices...] */
    PetscMPIInt     size, *scnt, *rcnt, *sdisp, *rdisp, *fill;
    const PetscInt *ranges;
    PetscInt       *sbuf, *rbuf, nr;
    PetscCallMPI(MPI_Comm_size(m->comm, &size));
    PetscCall(VecGetOwnershipRanges(m->X, &ranges)); /* 3 per vertex */
    PetscCall(PetscCalloc5(size, &scnt, size, &rcnt, size + 1, &sdisp, size + 1, &rdisp, size, &fill));
    for (int pass = 0; pass < 2; pass++) {
      for (PetscInt c = 0; c < ncl; c++) {
        PetscMPIInt owners[64];
        PetscInt    no = 0;
        for (PetscInt a = coff[c]; a < coff[c + 1]; a++) {
          const PetscInt u = cv[a];
          PetscMPIInt    q, l = 0, r = size;
          PetscBool      seen = PETSC_FALSE;
          if (u >= lo && u < hi) continue;
          while (r - l > 1) { /* owner: ranges[q] <= 3 u < ranges[q + 1] */
            q = (l + r) / 2;
            if (ranges[q] <= 3 * u) l = q;
            else r = q;
          }
          for (PetscInt k = 0; k < no && !seen; k++) seen = owners[k] == l ? PETSC_TRUE : PETSC_FALSE;
          if (seen) continue;
          PetscCheck(no < 64, PETSC_COMM_SELF, PETSC_ERR_PLIB, "a Hessian clique spans more than 64 ranks");
          owners[no++] = l;
          if (pass == 0) scnt[l] += (PetscMPIInt)(1 + coff[c + 1] - coff[c]);
          else {
            PetscInt *d = &sbuf[sdisp[l] + fill[l]];
            d[0]        = coff[c + 1] - coff[c];
            PetscCall(PetscArraycpy(&d[1], &cv[coff[c]], d[0]));
            fill[l] += (PetscMPIInt)(1 + d[0]);
          }
        }
      }
      if (pass == 0) {
        for (PetscMPIInt r = 0; r < size; r++) sdisp[r + 1] = sdisp[r] + scnt[r];
        PetscCall(PetscMalloc1(sdisp[size] + 1, &sbuf));
      }
    }
    PetscCallMPI(MPI_Alltoall(scnt, 1, MPI_INT, rcnt, 1, MPI_INT, m->comm));
    for (PetscMPIInt r = 0; r < size; r++) rdisp[r + 1] = rdisp[r] + rcnt[r];
    PetscCall(PetscMalloc1(rdisp[size] + 1, &rbuf));
    PetscCallMPI(MPI_Alltoallv(sbuf, scnt, sdisp, MPIU_INT, rbuf, rcnt, rdisp, MPIU_INT, m->comm));
    /* append the received cliques */
    nr = 0;
    for (PetscInt k = 0; k < rdisp[size]; k += 1 + rbuf[k]) nr++;
    {
      PetscInt *coff2, *cv2, n2 = ncl, e2 = nent;
      PetscCall(PetscMalloc2(ncl + nr + 1, &coff2, nent + rdisp[size] + 1, &cv2));
      PetscCall(PetscArraycpy(coff2, coff, ncl + 1));
      PetscCall(PetscArraycpy(cv2, cv, nent));
      for (PetscInt k = 0; k < rdisp[size]; k += 1 + rbuf[k]) {
        PetscCall(PetscArraycpy(&cv2[e2], &rbuf[k + 1], rbuf[k]));
        e2 += rbuf[k];
        coff2[++n2] = e2;
      }
      PetscCall(PetscFree2(coff, cv));
      coff = coff2;
      cv   = cv2;
      ncl  = n2;
      nent = e2;
    }
    PetscCall(PetscFree(sbuf));
    PetscCall(PetscFree(rbuf));
    PetscCall(PetscFree5(scnt, rcnt, sdisp, rdisp, fill));
  }
  /* owned rows */
  PetscCall(PetscCalloc1(m->nv_owned + 1, xo));
  for (int pass = 0; pass < 2; pass++) {
    if (pass == 1) {
      for (PetscInt v = 0; v < m->nv_owned; v++) (*xo)[v + 1] += (*xo)[v];
      PetscCall(PetscMalloc1((*xo)[m->nv_owned] + 1, xv));
      PetscCall(PetscCalloc1(m->nv_owned + 1, &cnt));
    }
    for (PetscInt c = 0; c < ncl; c++)
      for (PetscInt a = coff[c]; a < coff[c + 1]; a++) {
        const PetscInt u = cv[a];
        if (u < lo || u >= hi) continue;
        if (pass == 0) (*xo)[u - lo + 1] += coff[c + 1] - coff[c];
        else
          for (PetscInt b = coff[c]; b < coff[c + 1]; b++) (*xv)[(*xo)[u - lo] + cnt[u - lo]++] = cv[b];
      }
  }
  PetscCall(PetscFree(cnt));
  PetscCall(PetscFree2(coff, cv));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The pattern states a matrix was preallocated for, composed on it as "ErmPatternStates". */
static PetscErrorCode ErmHessianComposeStates(Mat H, const PetscObjectState states[])
{
  PetscContainer    c;
  PetscObjectState *copy;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(ERM_NTERMS, &copy));
  PetscCall(PetscArraycpy(copy, states, ERM_NTERMS));
  PetscCall(PetscContainerCreate(PETSC_COMM_SELF, &c));
  PetscCall(PetscContainerSetPointer(c, copy));
  PetscCall(PetscContainerSetUserDestroy(c, PetscContainerUserDestroyDefault));
  PetscCall(PetscObjectCompose((PetscObject)H, "ErmPatternStates", (PetscObject)c));
  PetscCall(PetscContainerDestroy(&c));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyCreateHessianMatrix(ErmEnergy e, Mat *H)
{
  ErmMesh          m = e->mesh;
  PetscInt         which = 0, *dnnz, *onnz, *unnz, *mark, *list, *vs_off, *vs, n, *xo, *xv;
  const PetscInt  *l2g;
  PetscBool        sbaij;
  PetscObjectState states[ERM_NTERMS];

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < ERM_NTERMS; i++)
    if (e->terms[i]) which |= e->terms[i]->coupling;
  PetscCall(ErmEnergyDynamicPattern(e, &xo, &xv, states));
  /* vertex -> segment neighbours, CSR */
  PetscCall(PetscCalloc1(m->nv + 1, &vs_off));
  PetscCall(PetscMalloc1(2 * m->ns + 1, &vs));
  for (PetscInt s = 0; s < m->ns; s++) {
    vs_off[m->sv[2 * s] + 1]++;
    vs_off[m->sv[2 * s + 1] + 1]++;
  }
  for (PetscInt v = 0; v < m->nv; v++) vs_off[v + 1] += vs_off[v];
  {
    PetscInt *fill;
    PetscCall(PetscCalloc1(m->nv, &fill));
    for (PetscInt s = 0; s < m->ns; s++) {
      PetscInt a = m->sv[2 * s], b = m->sv[2 * s + 1];
      vs[vs_off[a] + fill[a]++] = b;
      vs[vs_off[b] + fill[b]++] = a;
    }
    PetscCall(PetscFree(fill));
  }
  PetscCall(MatCreate(m->comm, H));
  PetscCall(MatSetSizes(*H, 3 * m->nv_owned, 3 * m->nv_owned, PETSC_DETERMINE, PETSC_DETERMINE));
  PetscCall(MatSetBlockSize(*H, 3));
  PetscCall(MatSetType(*H, MATAIJ));
  PetscCall(MatSetOptionsPrefix(*H, "hessian_"));
  PetscCall(MatSetFromOptions(*H));
  PetscCall(PetscObjectTypeCompareAny((PetscObject)*H, &sbaij, MATSBAIJ, MATSEQSBAIJ, MATMPISBAIJ, ""));
  PetscCall(ISLocalToGlobalMappingGetBlockIndices(m->ltog, &l2g));
  PetscCall(PetscMalloc5(m->nv_owned, &dnnz, m->nv_owned, &onnz, m->nv_owned, &unnz, m->nv, &mark, m->nv, &list));
  for (PetscInt v = 0; v < m->nv; v++) mark[v] = -1;
  for (PetscInt v = 0; v < m->nv_owned; v++) {
    const PetscInt gv = m->vstart + v, hi = m->vstart + m->nv_owned;
    n = 0;
    ErmMarkCoupled(m, v, which, vs_off, vs, mark, v, list, &n);
    dnnz[v] = onnz[v] = unnz[v] = 0;
    if (xo[v + 1] == xo[v]) { /* topology only: local numbers, owned first */
      for (PetscInt i = 0; i < n; i++) {
        if (list[i] < m->nv_owned) dnnz[v]++, unnz[v] += list[i] >= v;
        else onnz[v]++;
      }
    } else { /* with dynamic couplings, in global numbers */
      PetscInt *gl, ng = n + xo[v + 1] - xo[v];
      PetscCall(PetscMalloc1(ng, &gl));
      for (PetscInt i = 0; i < n; i++) gl[i] = l2g[list[i]];
      PetscCall(PetscArraycpy(&gl[n], &xv[xo[v]], xo[v + 1] - xo[v]));
      PetscCall(PetscSortRemoveDupsInt(&ng, gl));
      for (PetscInt i = 0; i < ng; i++) {
        if (gl[i] >= m->vstart && gl[i] < hi) dnnz[v]++, unnz[v] += gl[i] >= gv;
        else onnz[v]++;
      }
      PetscCall(PetscFree(gl));
    }
  }
  PetscCall(ISLocalToGlobalMappingRestoreBlockIndices(m->ltog, &l2g));
  /* sbaij stores the upper triangle: its off-diagonal count stays an upper bound */
  PetscCall(MatXAIJSetPreallocation(*H, 3, sbaij ? unnz : dnnz, onnz, sbaij ? unnz : NULL, sbaij ? onnz : NULL));
  if (sbaij) PetscCall(MatSetOption(*H, MAT_IGNORE_LOWER_TRIANGULAR, PETSC_TRUE));
  PetscCall(MatSetOption(*H, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_TRUE));
  PetscCall(MatSetLocalToGlobalMapping(*H, m->ltog, m->ltog));
  PetscCall(ErmHessianComposeStates(*H, states));
  PetscCall(PetscFree5(dnnz, onnz, unnz, mark, list));
  PetscCall(PetscFree(xo));
  PetscCall(PetscFree(xv));
  PetscCall(PetscFree(vs_off));
  PetscCall(PetscFree(vs));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMatAddBlocks(Mat H, PetscInt n, const PetscInt verts[], const PetscReal vals[])
{
  PetscFunctionBeginUser;
  if (ErmHessAsmActive && H == ErmHessAsmActiveH) PetscCall(ErmHessAsmAdd(ErmHessAsmActive, H, n, verts, vals));
  else PetscCall(MatSetValuesBlockedLocal(H, n, verts, n, verts, vals, ADD_VALUES));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyComputeHessian(ErmEnergy e, Vec X, Mat H)
{
  ErmMesh          m = e->mesh;
  const PetscReal *x;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshSetCoordinates(m, X));
  {
    /* Dynamic couplings (self-avoidance contacts) move with X. The rule: a matrix is
       preallocated for the contacts at the coordinates of ErmEnergyCreateHessianMatrix. When a
       term's pattern state differs now (or H was not made by ErmEnergyCreateHessianMatrix, e.g.
       MatDuplicate), new nonzeros are allowed (the values stay exact; insertion may malloc, which
       is slow) and -info says so; re-create the matrix, e.g. once per relax cycle, to get the
       preallocated speed back. */
    PetscContainer    c;
    PetscObjectState *made = NULL;
    const PetscReal  *x;
    PetscCall(PetscObjectQuery((PetscObject)H, "ErmPatternStates", (PetscObject *)&c));
    if (c) PetscCall(PetscContainerGetPointer(c, (void **)&made));
    PetscBool changed = PETSC_FALSE;
    PetscCall(ErmMeshGetLocalCoordinates(m, &x));
    for (PetscInt i = 0; i < ERM_NTERMS; i++) {
      ErmTerm          t = e->terms[i];
      PetscInt         nc;
      const PetscInt  *off, *vs;
      PetscObjectState st;
      if (!ErmEnergyActive(e, i) || !t->ops.pattern) continue;
      PetscCall(t->ops.pattern(t, m, x, &nc, &off, &vs, &st));
      if (!made || made[i] != st) {
        PetscCall(PetscInfo(H, "%s: couplings changed since the Hessian matrix was preallocated; allowing new nonzeros (re-create the matrix to restore preallocation)\n", t->name));
        changed = PETSC_TRUE;
      }
    }
    PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
    /* a contact on one rank may add entries to another rank's rows */
    PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &changed, 1, MPIU_BOOL, MPI_LOR, m->comm));
    if (changed) PetscCall(MatSetOption(H, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_FALSE));
  }
  PetscCall(MatZeroEntries(H));
  if (!e->hasm) {
    PetscInt which = 0;
    for (PetscInt i = 0; i < ERM_NTERMS; i++)
      if (e->terms[i]) which |= e->terms[i]->coupling;
    PetscCall(ErmHessAsmCreate(m, which, &e->hasm));
  }
  /* every owned row is flushed with its diagonal block, even for vertices no active term touches
     (factorisations and colourings need the diagonal) */
  PetscCall(ErmHessAsmZero(e->hasm));
  ErmHessAsmActive  = e->hasm;
  ErmHessAsmActiveH = H;
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  for (PetscInt i = 0; i < ERM_NTERMS; i++) {
    ErmTerm t = e->terms[i];
    if (!ErmEnergyActive(e, i)) continue;
    PetscCall(PetscLogEventBegin(t->event_hessian, 0, 0, 0, 0));
    PetscCall(t->ops.hessian(t, m, x, H));
    PetscCall(PetscLogEventEnd(t->event_hessian, 0, 0, 0, 0));
  }
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  ErmHessAsmActive  = NULL;
  ErmHessAsmActiveH = NULL;
  PetscCall(ErmHessAsmFlush(e->hasm, H));
  PetscCall(MatAssemblyBegin(H, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(H, MAT_FINAL_ASSEMBLY));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* MatFDColoring calls f(sctx, X, G, fctx); the context is the fctx given to SetFunction. */
static PetscErrorCode ErmEnergyFDGradient(void *unused, Vec X, Vec G, void *ctx)
{
  ErmEnergy e = (ErmEnergy)ctx;
  PetscReal E;

  PetscFunctionBeginUser;
  (void)unused;
  PetscCall(ErmEnergyComputeObjectiveGradient(e, X, &E, G));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyComputeHessianFD(ErmEnergy e, Vec X, Mat H)
{
  Vec           Xc;
  MatColoring   mc;
  ISColoring    iscoloring;
  MatFDColoring fd;

  PetscFunctionBeginUser;
  /* A checking tool, not a hot path: colour H's current pattern on every call. */
  PetscCall(ErmEnergyComputeHessian(e, X, H));
  PetscCall(MatColoringCreate(H, &mc));
  PetscCall(MatColoringSetDistance(mc, 2));
  PetscCall(MatColoringSetType(mc, MATCOLORINGSL));
  PetscCall(MatColoringApply(mc, &iscoloring));
  PetscCall(MatColoringDestroy(&mc));
  PetscCall(MatFDColoringCreate(H, iscoloring, &fd));
  PetscCall(MatFDColoringSetFunction(fd, (PetscErrorCode(*)(void))(void (*)(void))ErmEnergyFDGradient, e));
  PetscCall(MatFDColoringSetFromOptions(fd));
  PetscCall(MatFDColoringSetUp(H, iscoloring, fd));
  PetscCall(ISColoringDestroy(&iscoloring));
  PetscCall(VecDuplicate(X, &Xc));
  PetscCall(VecCopy(X, Xc)); /* the gradient calls move the mesh coordinates */
  PetscCall(MatFDColoringApply(H, fd, Xc, e));
  PetscCall(ErmMeshSetCoordinates(e->mesh, Xc));
  PetscCall(MatFDColoringDestroy(&fd));
  PetscCall(VecDestroy(&Xc));
  PetscFunctionReturn(PETSC_SUCCESS);
}
