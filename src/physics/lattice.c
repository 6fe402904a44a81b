/* Relaxed numeric phases with their lattice parameter optimised (docs/phase-diagram.md, section
   "Relaxed phases"): an outer TAO bounded solve (BLMVM, prefix -diagram_) over t = ln(l) of
   f(l) = E*(l) / V(l), with E*(l) the energy of the -phase mesh relaxed (ErmRelaxSolve) at lattice
   parameter l, around the inner shape relaxation. df/dl by the envelope theorem: at a relaxed shape,
   d E*(l) / dl is the derivative of the energy under the affine scaling of the relaxed mesh with the
   cell (a virial), taken by a central finite difference of the energy of the scaled mesh (no
   re-relaxation inside the difference). The last relaxed shape is certified by the -stability
   module (inertia and lowest eigenvalue). */
#include <ermorph.h>

typedef struct {
  MPI_Comm     comm;
  PetscOptions opt;       /* the point's options; the lattice option is set per evaluation */
  const char  *lattice_option;
  PetscInt     kind;      /* 0: flat (d = Lz; scale z only, V = Lx Ly d); 1: cubic (scale x, y, z; V = l^3) */
  PetscReal    h;         /* relative step of the virial's central difference */
  PetscBool    warm;      /* start each relaxation from the last relaxed mesh, scaled */
  ErmMesh      mesh;      /* the last relaxed mesh and its energy, at lattice parameter l */
  ErmEnergy    energy;
  PetscReal    l, E, f, dfdl, gnorm;
  PetscInt     evaluations, relax_iterations;
  char         relax_reason[64];
} ErmLatticeCtx;

/* The mesh scaled by s[d] along each axis with its cell (and its target volume), whole on rank 0
   of the mesh's communicator (other ranks empty), set up. */
static PetscErrorCode ErmMeshScaledCopy(ErmMesh m, const PetscReal s[3], ErmMesh *out)
{
  ErmMesh            whole;
  MPI_Comm           comm;
  PetscMPIInt        rank;
  PetscInt           nv = 0, nf = 0, ns = 0;
  PetscReal          L[3], *xyz = NULL, Vt;
  PetscBool          per[3], hasV, *fixed = NULL;
  const PetscInt    *fv, *sv;
  const ErmOffset   *fo, *so;
  const uint8_t     *flags;
  const PetscScalar *x;
  Vec                X;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGather(m, &whole));
  PetscCall(ErmMeshGetCoordinates(whole, &X));
  PetscCall(PetscObjectGetComm((PetscObject)X, &comm));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) PetscCall(ErmMeshGetSizes(whole, &nv, &nf, NULL, &ns));
  PetscCall(ErmMeshGetCell(whole, L, per));
  PetscCall(ErmMeshGetFaces(whole, &fv, &fo));
  PetscCall(ErmMeshGetSegments(whole, &sv, &so));
  PetscCall(ErmMeshGetVertexFlags(whole, &flags));
  PetscCall(ErmMeshGetTargetVolume(whole, &hasV, &Vt));
  PetscCall(PetscMalloc2(3 * nv + 1, &xyz, nv + 1, &fixed));
  PetscCall(VecGetArrayRead(X, &x));
  for (PetscInt v = 0; v < nv; v++) {
    for (int d = 0; d < 3; d++) xyz[3 * v + d] = s[d] * x[3 * v + d];
    fixed[v] = (flags[v] & ERM_VERTEX_FIXED) ? PETSC_TRUE : PETSC_FALSE;
  }
  PetscCall(VecRestoreArrayRead(X, &x));
  for (int d = 0; d < 3; d++) L[d] *= s[d];
  PetscCall(ErmMeshCreate(comm, out));
  PetscCall(ErmMeshSetCell(*out, L, per));
  PetscCall(ErmMeshSetVertices(*out, nv, xyz, fixed));
  PetscCall(ErmMeshSetFaces(*out, nf, fv, fo));
  PetscCall(ErmMeshSetSegments(*out, ns, sv, so));
  PetscCall(ErmMeshSetTargetVolume(*out, hasV, Vt * s[0] * s[1] * s[2]));
  PetscCall(ErmMeshSetUp(*out));
  PetscCall(PetscFree2(xyz, fixed));
  PetscCall(ErmMeshDestroy(&whole));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmLatticeSetOption(ErmLatticeCtx *c, PetscReal l)
{
  char v[64];

  PetscFunctionBeginUser;
  PetscCall(PetscSNPrintf(v, sizeof(v), "%.17g", (double)l));
  PetscCall(PetscOptionsSetValue(c->opt, c->lattice_option, v));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static void ErmLatticeScale(const ErmLatticeCtx *c, PetscReal s, PetscReal v[3])
{
  v[0] = v[1] = c->kind ? s : 1.0;
  v[2]        = s;
}

/* The energy of a scene on mesh m: options, then the renormalisation (which follows the cell). */
static PetscErrorCode ErmLatticeCreateEnergy(ErmMesh m, ErmEnergy *e)
{
  ErmRenormalization r;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyCreate(m, e));
  PetscCall(ErmEnergySetFromOptions(*e));
  PetscCall(ErmEnergyRenormalize(*e, &r));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Energy of the mesh scaled by s (a fresh energy from the pushed options: with -scale cell the
   couplings follow the scaled cell, so the virial includes their dependence on l). */
static PetscErrorCode ErmLatticeScaledEnergy(ErmLatticeCtx *c, PetscReal s, PetscReal *E)
{
  ErmMesh   m;
  ErmEnergy e;
  Vec       X;
  PetscReal v[3];
  char      bad[256];

  PetscFunctionBeginUser;
  ErmLatticeScale(c, s, v);
  PetscCall(ErmLatticeSetOption(c, s * c->l));
  PetscCall(ErmMeshScaledCopy(c->mesh, v, &m));
  PetscCall(ErmMeshDistribute(&m));
  PetscCall(ErmLatticeCreateEnergy(m, &e));
  PetscCall(ErmMeshGetCoordinates(m, &X));
  PetscCall(ErmEnergyComputeObjectiveGradient(e, X, E, NULL));
  PetscCall(ErmEnergyGetBadGeometry(e, bad, sizeof(bad)));
  PetscCheck(!bad[0] && !PetscIsInfOrNanReal(*E), c->comm, PETSC_ERR_FP, "lattice virial: the energy of the mesh scaled by %g is not finite: %s", (double)s, bad);
  PetscCall(ErmEnergyDestroy(&e));
  PetscCall(ErmMeshDestroy(&m));
  PetscCall(ErmLatticeSetOption(c, c->l));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Relax at lattice parameter l (options pushed by the caller); f, df/dl into c. */
static PetscErrorCode ErmLatticeEvaluate(ErmLatticeCtx *c, PetscReal l)
{
  ErmMesh      mesh;
  ErmEnergy    energy;
  ErmRelax     relax;
  ErmRelaxInfo info;
  const char  *cause;
  Vec          X, G;
  PetscReal    L[3], V, Ep, Em, Ec;

  PetscFunctionBeginUser;
  PetscCall(ErmLatticeSetOption(c, l));
  if (c->warm && c->mesh) {
    PetscReal v[3];
    ErmLatticeScale(c, l / c->l, v);
    PetscCall(ErmMeshScaledCopy(c->mesh, v, &mesh));
  } else PetscCall(ErmPhaseCreateFromOptions(c->comm, &mesh));
  PetscCall(ErmMeshDistribute(&mesh)); /* as a scene does: METIS on a colour of several ranks */
  PetscCall(ErmEnergyDestroy(&c->energy));
  PetscCall(ErmMeshDestroy(&c->mesh));
  PetscCall(ErmLatticeCreateEnergy(mesh, &energy));
  PetscCall(ErmRelaxCreate(energy, &relax));
  PetscCall(ErmRelaxSetFromOptions(relax));
  PetscCall(ErmRelaxSolve(relax, &mesh, &energy));
  PetscCall(ErmRelaxGetInfo(relax, &info));
  PetscCall(ErmRelaxGetUnboundedCause(relax, &cause));
  PetscCheck(!cause || !cause[0], c->comm, PETSC_ERR_NOT_CONVERGED, "relaxation at lattice parameter %g: %s", (double)l, cause);
  PetscCall(PetscStrncpy(c->relax_reason, info.reason, sizeof(c->relax_reason)));
  c->relax_iterations += info.iterations;
  PetscCall(ErmRelaxDestroy(&relax));
  c->mesh   = mesh;
  c->energy = energy;
  c->l      = l;
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(VecDuplicate(X, &G));
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &c->E, G));
  PetscCall(VecNorm(G, NORM_2, &c->gnorm));
  PetscCall(VecDestroy(&G));
  {
    char bad[256];
    PetscCall(ErmEnergyGetBadGeometry(energy, bad, sizeof(bad)));
    PetscCheck(!bad[0] && !PetscIsInfOrNanReal(c->E), c->comm, PETSC_ERR_FP, "the relaxed energy at lattice parameter %g is not finite: %s", (double)l, bad[0] ? bad : "inf or nan");
  }
  /* the copy must reproduce the energy it is a copy of (s = 1), else the virial is meaningless */
  PetscCall(ErmLatticeScaledEnergy(c, 1.0, &Ec));
  PetscCheck(PetscAbsReal(Ec - c->E) <= 1e-10 * PetscMax(1.0, PetscAbsReal(c->E)), c->comm, PETSC_ERR_PLIB, "lattice virial: the rebuilt mesh has energy %.17g, the relaxed one %.17g", (double)Ec, (double)c->E);
  PetscCall(ErmLatticeScaledEnergy(c, 1.0 + c->h, &Ep));
  PetscCall(ErmLatticeScaledEnergy(c, 1.0 - c->h, &Em));
  PetscCall(ErmMeshGetCell(mesh, L, NULL));
  V       = L[0] * L[1] * L[2];
  c->f    = c->E / V;
  /* d(E/V)/dl = E'/V - (dV/dl) E / V^2, dV/dl = (kind ? 3 : 1) V / l */
  c->dfdl = (Ep - Em) / (2 * c->h * l) / V - (c->kind ? 3.0 : 1.0) * c->f / l;
  c->evaluations++;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* TAO objective over t = ln l */
static PetscErrorCode ErmLatticeFormFunctionGradient(Tao tao, Vec T, PetscReal *f, Vec G, void *ctx)
{
  ErmLatticeCtx *c = (ErmLatticeCtx *)ctx;
  PetscReal      t, l;

  PetscFunctionBeginUser;
  (void)tao;
  PetscCall(VecSum(T, &t)); /* one entry, on rank 0 */
  l = PetscExpReal(t);
  PetscCall(ErmLatticeEvaluate(c, l));
  *f = c->f;
  PetscCall(VecSet(G, l * c->dfdl));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmLatticePhaseEvaluate(MPI_Comm comm, const char phase[], PetscReal l, PetscReal *f, PetscReal *dfdl)
{
  ErmLatticeCtx c;
  PetscBool     flat = (PetscBool)!strcmp(phase, "flat");
  char          *all;
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(&c, sizeof(c)));
  c.comm           = comm;
  c.kind           = flat ? 0 : 1;
  c.lattice_option = flat ? "-cell_perp" : "-cell_size";
  c.h              = 1e-5;
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-diagram_fd_step", &c.h, NULL));
  PetscCall(PetscOptionsGetAll(NULL, &all));
  PetscCall(PetscOptionsCreate(&c.opt));
  PetscCall(PetscOptionsInsertString(c.opt, all));
  PetscCall(PetscFree(all));
  PetscCall(PetscOptionsSetValue(c.opt, "-phase", phase));
  PetscCall(PetscOptionsPush(c.opt));
  ierr = ErmLatticeEvaluate(&c, l);
  PetscCall(PetscOptionsPop());
  PetscCall(ierr);
  *f    = c.f;
  *dfdl = c.dfdl;
  PetscCall(ErmEnergyDestroy(&c.energy));
  PetscCall(ErmMeshDestroy(&c.mesh));
  PetscCall(PetscOptionsDestroy(&c.opt));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmLatticePhaseMinimizeInner(MPI_Comm comm, PetscOptions opt, const char phase[], PetscReal lo, PetscReal hi, PetscReal start, ErmLatticeResult *res)
{
  ErmLatticeCtx      c;
  Tao                tao;
  Vec                T, TL, TU;
  PetscMPIInt        rank;
  PetscReal          t, l, tl = PetscLogReal(lo), tu = PetscLogReal(hi);
  PetscInt           its;
  TaoConvergedReason reason;
  PetscBool          flat = (PetscBool)!strcmp(phase, "flat"), has;

  PetscFunctionBeginUser;
  PetscCheck(lo > 0 && hi > lo, comm, PETSC_ERR_ARG_OUTOFRANGE, "lattice range [%g, %g]: need 0 < lo < hi", (double)lo, (double)hi);
  PetscCall(PetscMemzero(&c, sizeof(c)));
  PetscCall(PetscMemzero(res, sizeof(*res)));
  res->lowest_eigenvalue = PETSC_MAX_REAL; /* none computed */
  c.comm           = comm;
  c.opt            = opt;
  c.kind           = flat ? 0 : 1;
  c.lattice_option = flat ? "-cell_perp" : "-cell_size";
  c.h              = 1e-5;
  c.warm           = PETSC_TRUE;
  PetscOptionsBegin(comm, NULL, "Relaxed phases in the phase diagram (docs/phase-diagram.md)", "ErmLatticePhaseMinimize");
  PetscCall(PetscOptionsReal("-diagram_fd_step", "Phase diagram: relative step of the central difference of the energy of the scaled relaxed mesh (the virial dE/dl)", "ErmLatticePhaseMinimize", c.h, &c.h, NULL));
  PetscCall(PetscOptionsBool("-diagram_warm_lattice", "Phase diagram: start each relaxation of a lattice optimisation from the last relaxed mesh, scaled", "ErmLatticePhaseMinimize", c.warm, &c.warm, NULL));
  PetscOptionsEnd();
  {
    /* a refining relaxation would refine the warm mesh again at every evaluation */
    PetscInt nref = 0;
    PetscCall(PetscOptionsGetInt(NULL, NULL, "-relax_refine", &nref, &has));
    if (nref > 0) c.warm = PETSC_FALSE;
  }
  PetscCheck(c.h > 0 && c.h < 0.1, comm, PETSC_ERR_ARG_OUTOFRANGE, "-diagram_fd_step %g must be in (0, 0.1)", (double)c.h);
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCall(VecCreateMPI(comm, rank == 0 ? 1 : 0, 1, &T));
  PetscCall(VecDuplicate(T, &TL));
  PetscCall(VecDuplicate(T, &TU));
  PetscCall(VecSet(TL, tl));
  PetscCall(VecSet(TU, tu));
  PetscCall(VecSet(T, PetscMin(PetscMax(PetscLogReal(start), tl), tu)));
  PetscCall(TaoCreate(comm, &tao));
  PetscCall(TaoSetType(tao, TAOBLMVM));
  PetscCall(TaoSetOptionsPrefix(tao, "diagram_"));
  PetscCall(TaoSetSolution(tao, T));
  PetscCall(TaoSetVariableBounds(tao, TL, TU));
  PetscCall(TaoSetObjectiveAndGradient(tao, NULL, ErmLatticeFormFunctionGradient, &c));
  PetscCall(TaoSetTolerances(tao, 1e-10, 1e-9, 0));
  PetscCall(TaoSetMaximumIterations(tao, 60));
  PetscCall(TaoSetFromOptions(tao));
  PetscCall(TaoSolve(tao));
  PetscCall(TaoGetConvergedReason(tao, &reason));
  PetscCall(TaoGetIterationNumber(tao, &its));
  PetscCall(VecSum(T, &t));
  l = PetscExpReal(t);
  /* the line search may have evaluated elsewhere last: the certificate is for the solution */
  if (!c.mesh || c.l != l) PetscCall(ErmLatticeEvaluate(&c, l));
  res->lattice          = l;
  res->f                = c.f;
  res->dfdl             = c.dfdl;
  res->outer_iterations = its;
  res->evaluations      = c.evaluations;
  res->relax_iterations = c.relax_iterations;
  res->converged        = (PetscBool)(reason > 0);
  res->at_lower         = (PetscBool)(t <= tl + 1e-12 * PetscMax(1.0, PetscAbsReal(tl)) && c.dfdl > 0);
  res->at_upper         = (PetscBool)(t >= tu - 1e-12 * PetscMax(1.0, PetscAbsReal(tu)) && c.dfdl < 0);
  PetscCall(PetscStrncpy(res->tao_reason, TaoConvergedReasons[reason], sizeof(res->tao_reason)));
  PetscCall(PetscStrncpy(res->relax_reason, c.relax_reason, sizeof(res->relax_reason)));
  PetscCall(ErmMeshGetSizes(c.mesh, &res->nv, NULL, NULL, NULL));
  {
    /* stability certificate of the relaxed shape at the solution (at fixed volume when held) */
    ErmStability     S;
    ErmStabilityInfo info;
    PetscInt         n;
    const PetscReal *ev;
    PetscBool        V, fr, keep = PETSC_FALSE, vfree = PETSC_FALSE;
    PetscCall(ErmStabilityCreate(c.energy, &S));
    PetscCall(ErmStabilitySetFromOptions(S));
    PetscCall(PetscOptionsHasName(NULL, NULL, "-volume", &V));
    PetscCall(PetscOptionsHasName(NULL, NULL, "-volume_fraction", &fr));
    PetscCall(PetscOptionsGetBool(NULL, NULL, "-volume_keep", &keep, NULL));
    PetscCall(PetscOptionsGetBool(NULL, NULL, "-volume_free", &vfree, NULL));
    if ((V || fr || keep) && !vfree) PetscCall(ErmStabilitySetConstraint(S, NULL));
    PetscCall(ErmStabilitySolve(S));
    PetscCall(ErmStabilityGetInfo(S, &info));
    PetscCall(ErmStabilityGetEigenvalues(S, &n, &ev, NULL));
    res->stable         = info.stable;
    res->negative_modes = info.negative_modes;
    if (n > 0) res->lowest_eigenvalue = ev[0];
    PetscCall(PetscStrncpy(res->verdict, info.verdict, sizeof(res->verdict)));
    PetscCall(ErmStabilityDestroy(&S));
  }
  PetscCall(TaoDestroy(&tao));
  PetscCall(VecDestroy(&T));
  PetscCall(VecDestroy(&TL));
  PetscCall(VecDestroy(&TU));
  PetscCall(ErmEnergyDestroy(&c.energy));
  PetscCall(ErmMeshDestroy(&c.mesh));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmLatticePhaseMinimize(MPI_Comm comm, PetscOptions opt, const char phase[], PetscReal lo, PetscReal hi, PetscReal start, ErmLatticeResult *res)
{
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  PetscCall(PetscOptionsPush(opt));
  ierr = ErmLatticePhaseMinimizeInner(comm, opt, phase, lo, hi, start, res);
  PetscCall(PetscOptionsPop()); /* also after an error, so the caller's database is the default again */
  PetscCall(ierr);
  PetscFunctionReturn(PETSC_SUCCESS);
}
