/* Relaxed numeric phases (docs/phase-diagram.md, "Relaxed phases"). ErmPhaseMeshRun: one -phase
   mesh through an ErmScene (mesh, energy, relaxation), then the Hessian certificate of the result.
   ErmLatticePhaseMinimize: an outer TAO bounded solve (BLMVM, prefix -diagram_) over t = ln(l) of
   f(l) = E*(l) / V(l), E*(l) the energy of the mesh relaxed at lattice parameter l; df/dl by the
   envelope theorem: at a relaxed shape d E*(l) / dl is the derivative of the energy under the affine
   scaling of the relaxed mesh with its cell (a virial), a central finite difference of the energy
   of the scaled mesh (no re-relaxation inside the difference). The last relaxed shape is certified by
   the -stability module (inertia and lowest eigenvalue). */
#include <ermorph.h>
#include "physicsimpl.h"

/* How each phase's lattice parameter scales its cell: z only (the flat's spacing d), x and y (the
   nematic's tubule spacing), or all three (the cubic and orthorhombic cells: l = Lx). */
typedef enum { ERM_SCALE_Z, ERM_SCALE_ISO, ERM_SCALE_XY } ErmLatticeScaling;
static const struct {
  const char       *phase, *lattice_name;
  ErmLatticeScaling scaling;
} ErmLatticeKinds[] = {
  {"flat",      "d",      ERM_SCALE_Z  },
  {"helicoid",  "Lx",     ERM_SCALE_ISO},
  {"sponge",    "lambda", ERM_SCALE_ISO},
  {"droplet",   "lambda", ERM_SCALE_ISO},
  {"nematic",   "s",      ERM_SCALE_XY },
  {"yjunction", "lambda", ERM_SCALE_ISO},
  {"saddle",    "Lx",     ERM_SCALE_ISO},
};

static PetscErrorCode ErmLatticeKind(MPI_Comm comm, const char phase[], ErmLatticeScaling *sc, const char **name)
{
  PetscFunctionBeginUser;
  for (size_t i = 0; i < sizeof(ErmLatticeKinds) / sizeof(ErmLatticeKinds[0]); i++)
    if (!strcmp(phase, ErmLatticeKinds[i].phase)) {
      if (sc) *sc = ErmLatticeKinds[i].scaling;
      if (name) *name = ErmLatticeKinds[i].lattice_name;
      PetscFunctionReturn(PETSC_SUCCESS);
    }
  SETERRQ(comm, PETSC_ERR_ARG_UNKNOWN_TYPE, "phase %s has no lattice parameter (flat, helicoid, sponge, droplet, nematic, yjunction, saddle)", phase);
}

PetscErrorCode ErmLatticeName(const char phase[], const char **name)
{
  PetscFunctionBeginUser;
  PetscCall(ErmLatticeKind(PETSC_COMM_SELF, phase, NULL, name));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static void ErmLatticeScaleVector(ErmLatticeScaling sc, PetscReal s, PetscReal v[3])
{
  v[0] = v[1] = sc == ERM_SCALE_Z ? 1.0 : s;
  v[2]        = sc == ERM_SCALE_XY ? 1.0 : s;
}

static PetscReal ErmLatticeOf(ErmLatticeScaling sc, const PetscReal L[3]) { return sc == ERM_SCALE_Z ? L[2] : L[0]; }

typedef struct {
  MPI_Comm          comm;
  ErmLatticeScaling scaling;
  PetscReal         h;    /* relative step of the virial's central difference */
  PetscBool         warm; /* start each relaxation from the last relaxed mesh, scaled */
  ErmMesh           mesh; /* the last relaxed mesh, at lattice parameter l */
  PetscReal         l, E, f, dfdl;
  PetscReal         fscale, ftt; /* at l: sum of |term energies| / V (what cancels in f); |d2f/dt2| estimate */
  PetscInt          evaluations, relax_iterations;
  PetscBool         unbounded, relax_converged; /* of the last relaxation */
  PetscBool         stopped;                    /* a relaxation ended unbounded below or degenerate: no f(l) */
  ErmRelaxVerdict   relax_verdict;              /* of the last relaxation */
  int               exit_code;
  PetscReal         l_unbounded;                /* where the relaxation ran away or degenerated */
  char              relax_reason[64], cause[256];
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

/* Energy of the last relaxed mesh scaled by s (a fresh energy from the options: with -scale cell the
   couplings follow the scaled cell, so the virial includes their dependence on l); if S, the sum of
   the terms' |energies|. */
static PetscErrorCode ErmLatticeScaledEnergy(ErmLatticeCtx *c, PetscReal s, PetscReal *E, PetscReal *S)
{
  ErmMesh   m;
  ErmEnergy e;
  Vec       X;
  PetscReal v[3];
  char      bad[256];

  PetscFunctionBeginUser;
  ErmLatticeScaleVector(c->scaling, s, v);
  PetscCall(ErmMeshScaledCopy(c->mesh, v, &m));
  PetscCall(ErmMeshDistribute(&m));
  PetscCall(ErmLatticeCreateEnergy(m, &e));
  PetscCall(ErmMeshGetCoordinates(m, &X));
  PetscCall(ErmEnergyComputeObjectiveGradient(e, X, E, NULL));
  PetscCall(ErmEnergyGetBadGeometry(e, bad, sizeof(bad)));
  PetscCheck(!bad[0] && !PetscIsInfOrNanReal(*E), c->comm, PETSC_ERR_FP, "lattice virial: the energy of the mesh scaled by %g is not finite: %s", (double)s, bad);
  if (S) {
    PetscInt           n;
    const char *const *names;
    PetscCall(ErmEnergyGetTermNames(e, &n, &names));
    *S = 0;
    for (PetscInt i = 0; i < n; i++) {
      PetscReal Ei;
      PetscCall(ErmEnergyGetTermEnergy(e, names[i], NULL, &Ei));
      *S += PetscAbsReal(Ei);
    }
  }
  PetscCall(ErmEnergyDestroy(&e));
  PetscCall(ErmMeshDestroy(&m));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The Hessian certificate of the energy's mesh, on the volume constraint's tangent space when the
   relaxation held the volume (ErmRelaxGetVolumeConstraint decides). */
static PetscErrorCode ErmMeshRunCertifyWith(ErmStability S, PetscBool held, ErmMeshRun *res)
{
  ErmStabilityInfo info;
  PetscInt         n;
  const PetscReal *ev;

  PetscFunctionBeginUser;
  PetscCall(ErmStabilitySetFromOptions(S));
  if (held) PetscCall(ErmStabilitySetConstraint(S, NULL));
  PetscCall(ErmStabilitySolve(S));
  PetscCall(ErmStabilityGetInfo(S, &info));
  PetscCall(ErmStabilityGetEigenvalues(S, &n, &ev, NULL));
  res->certified      = info.certified;
  res->stable         = info.stable;
  res->negative_modes = info.negative_modes;
  if (n > 0) res->lowest_eigenvalue = ev[0];
  PetscCall(PetscStrncpy(res->verdict, info.verdict, sizeof(res->verdict)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* (the stability object is destroyed on every path: it holds a reference to the energy) */
static PetscErrorCode ErmMeshRunCertify(ErmEnergy energy, PetscBool held, ErmMeshRun *res)
{
  ErmStability   S;
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  PetscCall(ErmStabilityCreate(energy, &S));
  ierr = ErmMeshRunCertifyWith(S, held, res);
  PetscCall(ErmStabilityDestroy(&S));
  PetscCall(ierr);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The certificate, a failure of which (e.g. a singular border at Gamma = 0) leaves the run's
   energies valid and says so in the verdict */
static PetscErrorCode ErmMeshRunCertifyCaught(ErmEnergy energy, PetscBool held, ErmMeshRun *res)
{
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
  ierr = ErmMeshRunCertify(energy, held, res);
  PetscCall(PetscPopErrorHandler());
  if (ierr) {
    const char *text;
    char       *specific = NULL;
    PetscCall(PetscErrorMessage(ierr, &text, &specific));
    res->certified = PETSC_FALSE, res->negative_modes = -1, res->lowest_eigenvalue = PETSC_MAX_REAL;
    PetscCall(PetscStrncpy(res->verdict, "certificate failed", sizeof(res->verdict)));
    PetscCall(PetscInfo(NULL, "certificate failed: %s\n", specific && specific[0] ? specific : (text ? text : "?")));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The certificate of the start shape (a copy kept before relaxing), when the relaxation ran away or failed */
static PetscErrorCode ErmMeshRunCertifyStart(ErmMesh *copy, PetscBool held, ErmMeshRun *res)
{
  ErmEnergy e0;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshDistribute(copy));
  PetscCall(ErmLatticeCreateEnergy(*copy, &e0));
  res->certified_start = PETSC_TRUE;
  PetscCall(ErmMeshRunCertifyCaught(e0, held, res));
  PetscCall(ErmEnergyDestroy(&e0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmPhaseMeshRunScene(MPI_Comm comm, ErmScene scene, ErmMesh start, PetscBool relax, PetscBool certify, ErmMeshRun *res, ErmMesh *copy, ErmMesh *relaxed)
{
  ErmMesh   mesh;
  ErmEnergy energy;
  ErmRelax  rx;
  Vec       X;
  PetscBool held = PETSC_FALSE;
  char      bad[256];

  PetscFunctionBeginUser;
  if (start) PetscCall(ErmSceneSetMesh(scene, start));
  PetscCall(ErmSceneSetQuiet(scene, PETSC_TRUE));
  PetscCall(ErmSceneSetFromOptions(scene));
  PetscCall(ErmSceneGetMesh(scene, &mesh));
  PetscCall(ErmSceneGetEnergy(scene, &energy));
  PetscCall(ErmSceneGetRelax(scene, &rx));
  /* each mesh is certified here (negative_modes, stable): a pinned protocol's saddle stays where the
     protocol put it rather than being escaped by the relaxation */
  if (rx) PetscCall(ErmRelaxSetSaddleEscape(rx, PETSC_FALSE));
  PetscCheck(!relax || rx, comm, PETSC_ERR_ARG_INCOMP, "a phase-diagram mesh run needs a relaxation (no -eval_only)");
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &res->E0, NULL));
  PetscCall(ErmMeshGetCell(mesh, res->L, NULL));
  res->V = res->L[0] * res->L[1] * res->L[2];
  if (rx) PetscCall(ErmRelaxGetVolumeConstraint(rx, &held, NULL));
  if (certify) PetscCall(ErmMeshScaledCopy(mesh, (PetscReal[3]){1, 1, 1}, copy));
  if (relax) {
    ErmRelaxInfo   info;
    const char    *detail;
    ErmExitCode    code;
    PetscErrorCode ierr;
    /* a relaxation that fails (TAO, a degenerate face) is an outcome here: the start stays valid */
    PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
    ierr = ErmSceneRun(scene);
    PetscCall(PetscPopErrorHandler());
    if (ierr) {
      const char *text;
      char       *specific = NULL;
      PetscCall(PetscErrorMessage(ierr, &text, &specific));
      res->failed    = PETSC_TRUE;
      res->exit_code = (int)ErmExitCodeFromError(ierr);
      PetscCall(PetscSNPrintf(res->reason, sizeof(res->reason), "error"));
      PetscCall(PetscStrncpy(res->cause, specific && specific[0] ? specific : (text ? text : "?"), sizeof(res->cause)));
      if (certify) PetscCall(ErmMeshRunCertifyStart(copy, held, res));
      PetscFunctionReturn(PETSC_SUCCESS);
    }
    PetscCall(ErmRelaxGetInfo(rx, &info));
    /* the relaxation's own verdict, and the program's exit code for it: no second reading of TAO */
    PetscCall(ErmRelaxGetVerdict(rx, &res->relax_verdict, &detail));
    PetscCall(ErmSceneGetExitCode(scene, &code));
    res->exit_code  = (int)code;
    res->unbounded  = (PetscBool)(res->relax_verdict == ERM_RELAX_UNBOUNDED_BELOW);
    res->converged  = (PetscBool)(res->relax_verdict == ERM_RELAX_CONVERGED);
    res->iterations = info.iterations;
    PetscCall(PetscStrncpy(res->reason, info.reason, sizeof(res->reason)));
    if (res->relax_verdict != ERM_RELAX_CONVERGED && detail) PetscCall(PetscStrncpy(res->cause, detail, sizeof(res->cause)));
    PetscCall(ErmSceneGetMesh(scene, &mesh));
    PetscCall(ErmSceneGetEnergy(scene, &energy));
    PetscCall(ErmMeshGetCoordinates(mesh, &X));
  }
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &res->E, NULL));
  PetscCall(ErmEnergyGetBadGeometry(energy, bad, sizeof(bad)));
  res->finite = (PetscBool)(!bad[0] && !PetscIsInfOrNanReal(res->E));
  PetscCall(ErmMeshGetSizes(mesh, &res->nv, NULL, NULL, NULL));
  /* a collapsed face is the degenerate verdict, and no mesh to copy (set-up refuses it) */
  if (relaxed && res->relax_verdict != ERM_RELAX_DEGENERATE_MESH) PetscCall(ErmMeshScaledCopy(mesh, (PetscReal[3]){1, 1, 1}, relaxed));
  /* the certificate of the relaxed shape; of the start when the relaxation ran away (its index
     says how unstable the pinned shape is) */
  if (certify && res->unbounded) PetscCall(ErmMeshRunCertifyStart(copy, held, res));
  else if (certify && res->finite) PetscCall(ErmMeshRunCertifyCaught(energy, held, res));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmPhaseMeshRun(MPI_Comm comm, PetscOptions opt, ErmMesh start, PetscBool relax, PetscBool certify, ErmMeshRun *res, ErmMesh *relaxed)
{
  ErmScene       scene = NULL;
  ErmMesh        copy  = NULL;
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(res, sizeof(*res)));
  res->lowest_eigenvalue = PETSC_MAX_REAL;
  res->negative_modes    = -1;
  if (relaxed) *relaxed = NULL;
  if (opt) PetscCall(PetscOptionsPush(opt));
  ierr = ErmSceneCreate(comm, &scene);
  if (!ierr) ierr = ErmPhaseMeshRunScene(comm, scene, start, relax, certify, res, &copy, relaxed);
  /* on every path: the scene, the start copy, the caller's options database */
  PetscCall(ErmSceneDestroy(&scene));
  PetscCall(ErmMeshDestroy(&copy));
  if (opt) PetscCall(PetscOptionsPop());
  PetscCall(ierr);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Relax at lattice parameter l; f, df/dl into c. The first mesh is the generator's (-phase from the
   options), scaled to l; later ones the last relaxed mesh, scaled (warm) or the generator's again. */
static PetscErrorCode ErmLatticeEvaluate(ErmLatticeCtx *c, PetscReal l)
{
  ErmMesh    start, relaxed;
  ErmMeshRun run;
  PetscReal  v[3], L[3], Ep, Em, Ec, S, l0;

  PetscFunctionBeginUser;
  if (c->warm && c->mesh) {
    ErmLatticeScaleVector(c->scaling, l / c->l, v);
    PetscCall(ErmMeshScaledCopy(c->mesh, v, &start));
  } else {
    ErmMesh gen;
    PetscCall(ErmPhaseCreateFromOptions(c->comm, &gen));
    PetscCall(ErmMeshGetCell(gen, L, NULL));
    l0 = ErmLatticeOf(c->scaling, L);
    ErmLatticeScaleVector(c->scaling, l / l0, v);
    PetscCall(ErmMeshScaledCopy(gen, v, &start));
    PetscCall(ErmMeshDestroy(&gen));
  }
  PetscCall(ErmMeshDestroy(&c->mesh));
  PetscCall(ErmPhaseMeshRun(c->comm, NULL, start, PETSC_TRUE, PETSC_FALSE, &run, &relaxed));
  c->relax_iterations += run.iterations;
  c->relax_converged = run.converged;
  c->relax_verdict   = run.relax_verdict;
  c->exit_code       = run.exit_code;
  PetscCall(PetscStrncpy(c->relax_reason, run.reason, sizeof(c->relax_reason)));
  if (run.unbounded || run.relax_verdict == ERM_RELAX_DEGENERATE_MESH) {
    /* the relaxation's verdict ends the lattice optimisation: no f(l) to optimise */
    c->unbounded   = run.unbounded;
    c->stopped     = PETSC_TRUE;
    c->l_unbounded = l;
    PetscCall(PetscSNPrintf(c->cause, sizeof(c->cause), "at lattice parameter %g: %s", (double)l, run.cause));
    PetscCall(ErmMeshDestroy(&relaxed));
    SETERRQ(c->comm, PETSC_ERR_NOT_CONVERGED, "relaxation %s", c->cause);
  }
  if (run.failed && (run.exit_code == ERM_EXIT_NOT_CONVERGED || run.exit_code == ERM_EXIT_UNBOUNDED || run.exit_code == ERM_EXIT_DEGENERATE)) {
    /* a relaxation that raised one of the verdicts' errors (e.g. "the volume constraint cannot be
       met") has no relaxed shape to go on with: the outcome, as the program's exit code says */
    c->relax_verdict = run.exit_code == ERM_EXIT_NOT_CONVERGED ? ERM_RELAX_NOT_CONVERGED : run.exit_code == ERM_EXIT_UNBOUNDED ? ERM_RELAX_UNBOUNDED_BELOW : ERM_RELAX_DEGENERATE_MESH;
    c->unbounded     = (PetscBool)(c->relax_verdict == ERM_RELAX_UNBOUNDED_BELOW);
    c->stopped       = PETSC_TRUE;
    c->l_unbounded   = l;
    PetscCall(PetscSNPrintf(c->cause, sizeof(c->cause), "at lattice parameter %g: %s", (double)l, run.cause));
    PetscCall(ErmMeshDestroy(&relaxed));
    SETERRQ(c->comm, PETSC_ERR_NOT_CONVERGED, "relaxation %s", c->cause);
  }
  PetscCheck(!run.failed, c->comm, PETSC_ERR_NOT_CONVERGED, "the relaxation at lattice parameter %g failed: %s", (double)l, run.cause);
  PetscCheck(run.finite, c->comm, PETSC_ERR_FP, "the relaxed energy at lattice parameter %g is not finite", (double)l);
  c->mesh = relaxed;
  c->l    = l;
  c->E    = run.E;
  /* the copy must reproduce the energy it is a copy of (s = 1), else the virial is meaningless */
  PetscCall(ErmLatticeScaledEnergy(c, 1.0, &Ec, &S));
  PetscCheck(PetscAbsReal(Ec - c->E) <= 1e-10 * PetscMax(1.0, PetscAbsReal(c->E)), c->comm, PETSC_ERR_PLIB, "lattice virial: the rebuilt mesh has energy %.17g, the relaxed one %.17g", (double)Ec, (double)c->E);
  PetscCall(ErmLatticeScaledEnergy(c, 1.0 + c->h, &Ep, NULL));
  PetscCall(ErmLatticeScaledEnergy(c, 1.0 - c->h, &Em, NULL));
  c->f      = c->E / run.V;
  c->fscale = S / run.V;
  c->ftt    = PetscAbsReal(Ep - 2 * Ec + Em) / (c->h * c->h) / run.V; /* the second difference */
  /* d(E/V)/dl = E'/V - (dV/dl) E / V^2, dV/dl = k V / l with k the number of scaled axes */
  c->dfdl = (Ep - Em) / (2 * c->h * l) / run.V - (c->scaling == ERM_SCALE_ISO ? 3.0 : c->scaling == ERM_SCALE_XY ? 2.0 : 1.0) * c->f / l;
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

/* TAO's tests, and one more: stop when the step the gradient asks for cannot lower f by more than
   its round-off, gnorm^2 / (2 |f_tt|) <= 16 eps fscale. Where the terms cancel (the flat at mu = B:
   f* = 0 exactly) grtol |f| is 0 and the virial's truncation error (h^2 E'''/6: 2.2e-7 in t there)
   sits above gatol 1e-10, so BLMVM ran all 60 iterations on line searches that could not see a
   decrease (18 s of a 5 x 5 map's 106 row-seconds per such row, docs/benchmarks.md). */
static PetscErrorCode ErmLatticeConverged(Tao tao, void *ctx)
{
  const ErmLatticeCtx *c = (const ErmLatticeCtx *)ctx;
  TaoConvergedReason   reason;
  PetscReal            gnorm;

  PetscFunctionBeginUser;
  PetscCall(TaoDefaultConvergenceTest(tao, NULL));
  PetscCall(TaoGetConvergedReason(tao, &reason));
  if (reason != TAO_CONTINUE_ITERATING) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(TaoGetSolutionStatus(tao, NULL, NULL, &gnorm, NULL, NULL, NULL));
  if (c->ftt > 0 && gnorm * gnorm <= 2 * c->ftt * 16 * PETSC_MACHINE_EPSILON * c->fscale) PetscCall(TaoSetConvergedReason(tao, TAO_CONVERGED_USER));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmLatticeCtxInit(MPI_Comm comm, const char phase[], ErmLatticeCtx *c)
{
  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(c, sizeof(*c)));
  c->comm = comm;
  c->h    = 1e-5;
  c->warm = PETSC_TRUE;
  PetscCall(ErmLatticeKind(comm, phase, &c->scaling, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmLatticePhaseEvaluate(MPI_Comm comm, const char phase[], PetscReal l, PetscReal *f, PetscReal *dfdl)
{
  ErmLatticeCtx  c;
  PetscOptions   opt;
  char          *all;
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  PetscCall(ErmLatticeCtxInit(comm, phase, &c));
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-diagram_fd_step", &c.h, NULL));
  PetscCall(PetscOptionsGetAll(NULL, &all));
  PetscCall(PetscOptionsCreate(&opt));
  PetscCall(PetscOptionsInsertString(opt, all));
  PetscCall(PetscFree(all));
  PetscCall(PetscOptionsSetValue(opt, "-phase", phase));
  PetscCall(PetscOptionsPush(opt));
  ierr = ErmLatticeEvaluate(&c, l);
  PetscCall(PetscOptionsPop());
  PetscCall(PetscOptionsDestroy(&opt));
  PetscCall(ierr);
  *f    = c.f;
  *dfdl = c.dfdl;
  PetscCall(ErmMeshDestroy(&c.mesh));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmLatticePhaseMinimizeTao(ErmLatticeCtx *c, Tao tao, PetscReal lo, PetscReal hi, PetscReal start, ErmLatticeResult *res)
{
  Vec                T, TL, TU;
  PetscMPIInt        rank;
  PetscReal          t, l, tl = PetscLogReal(lo), tu = PetscLogReal(hi);
  PetscInt           its;
  TaoConvergedReason reason;

  PetscFunctionBeginUser;
  if (start <= 0) { /* no start given: the generator's own lattice parameter */
    ErmMesh   gen;
    PetscReal L[3];
    PetscCall(ErmPhaseCreateFromOptions(c->comm, &gen));
    PetscCall(ErmMeshGetCell(gen, L, NULL));
    start = ErmLatticeOf(c->scaling, L);
    PetscCall(ErmMeshDestroy(&gen));
  }
  PetscCallMPI(MPI_Comm_rank(c->comm, &rank));
  PetscCall(VecCreateMPI(c->comm, rank == 0 ? 1 : 0, 1, &T));
  PetscCall(VecDuplicate(T, &TL));
  PetscCall(VecDuplicate(T, &TU));
  PetscCall(VecSet(TL, tl));
  PetscCall(VecSet(TU, tu));
  PetscCall(VecSet(T, PetscMin(PetscMax(PetscLogReal(start), tl), tu)));
  PetscCall(TaoSetType(tao, TAOBLMVM));
  PetscCall(TaoSetOptionsPrefix(tao, "diagram_"));
  PetscCall(TaoSetSolution(tao, T));
  PetscCall(TaoSetVariableBounds(tao, TL, TU));
  PetscCall(VecDestroy(&TL));
  PetscCall(VecDestroy(&TU));
  PetscCall(VecDestroy(&T));
  PetscCall(TaoGetSolution(tao, &T));
  PetscCall(TaoSetObjectiveAndGradient(tao, NULL, ErmLatticeFormFunctionGradient, c));
  PetscCall(TaoSetTolerances(tao, 1e-10, 1e-9, 0));
  PetscCall(TaoSetConvergenceTest(tao, ErmLatticeConverged, c));
  PetscCall(TaoSetMaximumIterations(tao, 60));
  PetscCall(TaoSetFromOptions(tao));
  PetscCall(TaoSolve(tao));
  PetscCall(TaoGetConvergedReason(tao, &reason));
  PetscCall(TaoGetIterationNumber(tao, &its));
  PetscCall(VecSum(T, &t));
  l = PetscExpReal(t);
  /* the line search may have evaluated elsewhere last: the certificate is for the solution */
  if (!c->mesh || c->l != l) PetscCall(ErmLatticeEvaluate(c, l));
  res->lattice          = l;
  res->f                = c->f;
  res->dfdl             = c->dfdl;
  res->outer_iterations = its;
  res->converged        = (PetscBool)(reason > 0);
  res->at_lower         = (PetscBool)(t <= tl + 1e-12 * PetscMax(1.0, PetscAbsReal(tl)) && c->dfdl > 0);
  res->at_upper         = (PetscBool)(t >= tu - 1e-12 * PetscMax(1.0, PetscAbsReal(tu)) && c->dfdl < 0);
  PetscCall(PetscStrncpy(res->tao_reason, TaoConvergedReasons[reason], sizeof(res->tao_reason)));
  {
    /* the certificate of the relaxed shape at the solution (scene: the volume constraint as relaxed) */
    ErmMesh    m;
    ErmMeshRun run;
    PetscCall(ErmMeshScaledCopy(c->mesh, (PetscReal[3]){1, 1, 1}, &m));
    PetscCall(ErmPhaseMeshRun(c->comm, NULL, m, PETSC_FALSE, PETSC_TRUE, &run, NULL));
    res->stable            = run.stable;
    res->negative_modes    = run.negative_modes;
    res->lowest_eigenvalue = run.lowest_eigenvalue;
    res->nv                = run.nv;
    PetscCall(PetscStrncpy(res->verdict, run.verdict, sizeof(res->verdict)));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmLatticeSetFromOptions(ErmLatticeCtx *c)
{
  PetscInt nref = 0;

  PetscFunctionBeginUser;
  PetscOptionsBegin(c->comm, NULL, "Relaxed phases in the phase diagram (docs/phase-diagram.md)", "ErmLatticePhaseMinimize");
  PetscCall(PetscOptionsReal("-diagram_fd_step", "Phase diagram: relative step of the central difference of the energy of the scaled relaxed mesh (the virial dE/dl)", "ErmLatticePhaseMinimize", c->h, &c->h, NULL));
  PetscCall(PetscOptionsBool("-diagram_warm_lattice", "Phase diagram: start each relaxation of a lattice optimisation from the last relaxed mesh, scaled", "ErmLatticePhaseMinimize", c->warm, &c->warm, NULL));
  PetscOptionsEnd();
  PetscCheck(c->h > 0 && c->h < 0.1, c->comm, PETSC_ERR_ARG_OUTOFRANGE, "-diagram_fd_step %g must be in (0, 0.1)", (double)c->h);
  /* a refining relaxation would refine the warm mesh again at every evaluation */
  PetscCall(PetscOptionsGetInt(NULL, NULL, "-relax_refine", &nref, NULL));
  if (nref > 0) c->warm = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmLatticePhaseMinimize(MPI_Comm comm, PetscOptions opt, const char phase[], PetscReal lo, PetscReal hi, PetscReal start, ErmLatticeResult *res)
{
  ErmLatticeCtx  c;
  Tao            tao = NULL;
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  PetscCheck(lo > 0 && hi > lo, comm, PETSC_ERR_ARG_OUTOFRANGE, "lattice range [%g, %g]: need 0 < lo < hi", (double)lo, (double)hi);
  PetscCall(PetscMemzero(res, sizeof(*res)));
  res->lowest_eigenvalue = PETSC_MAX_REAL; /* none computed */
  res->negative_modes    = -1;
  PetscCall(ErmLatticeCtxInit(comm, phase, &c));
  PetscCall(PetscOptionsPush(opt));
  ierr = ErmLatticeSetFromOptions(&c);
  if (!ierr) ierr = TaoCreate(comm, &tao);
  if (!ierr) ierr = ErmLatticePhaseMinimizeTao(&c, tao, lo, hi, start, res);
  /* on every path: the outer solver, the last mesh, the caller's options database */
  res->evaluations      = c.evaluations;
  res->relax_iterations = c.relax_iterations;
  res->unbounded        = c.unbounded;
  res->relax_converged  = c.relax_converged;
  res->relax_verdict    = c.relax_verdict;
  res->stopped          = c.stopped;
  res->exit_code        = c.exit_code;
  if (c.stopped) res->lattice = c.l_unbounded;
  PetscCall(PetscStrncpy(res->relax_reason, c.relax_reason, sizeof(res->relax_reason)));
  PetscCall(PetscStrncpy(res->cause, c.cause, sizeof(res->cause)));
  PetscCall(TaoDestroy(&tao));
  PetscCall(ErmMeshDestroy(&c.mesh));
  PetscCall(PetscOptionsPop());
  if (c.stopped) PetscFunctionReturn(PETSC_SUCCESS); /* an outcome, not an error: res says so */
  PetscCall(ierr);
  PetscFunctionReturn(PETSC_SUCCESS);
}
