/* Validation surfaces: a registry of generators selected by -surface NAME, one option scheme for
   all of them, and the optional tangential jitter applied after generation. */
#include "surfaceimpl.h"

PetscFunctionList ErmSurfaceList = NULL;

/* Built-in surfaces also register a resolver that fills in their defaults and checks their own
   constraints, so that errors come before any allocation and -surface_view shows real values. */
typedef PetscErrorCode (*ErmSurfaceResolver)(MPI_Comm, ErmSurfaceParams *);
static PetscFunctionList ErmSurfaceResolverList = NULL;
static PetscBool         ErmSurfaceRegistered   = PETSC_FALSE;

static PetscErrorCode ErmSurfaceFinalize(void)
{
  PetscFunctionBeginUser;
  PetscCall(PetscFunctionListDestroy(&ErmSurfaceList));
  PetscCall(PetscFunctionListDestroy(&ErmSurfaceResolverList));
  ErmSurfaceRegistered = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmSurfaceRegisterBuiltin(const char name[], ErmSurfaceGenerator gen, ErmSurfaceResolver res)
{
  PetscFunctionBeginUser;
  PetscCall(PetscFunctionListAdd(&ErmSurfaceList, name, gen));
  PetscCall(PetscFunctionListAdd(&ErmSurfaceResolverList, name, res));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSurfaceRegisterAll(void)
{
  PetscFunctionBeginUser;
  if (ErmSurfaceRegistered) PetscFunctionReturn(PETSC_SUCCESS);
  ErmSurfaceRegistered = PETSC_TRUE;
  PetscCall(ErmSurfaceRegisterBuiltin("sphere", ErmSurfaceCreate_Sphere, ErmSurfaceResolve_Sphere));
  PetscCall(ErmSurfaceRegisterBuiltin("cylinder", ErmSurfaceCreate_Cylinder, ErmSurfaceResolve_Cylinder));
  PetscCall(ErmSurfaceRegisterBuiltin("torus", ErmSurfaceCreate_Torus, ErmSurfaceResolve_Torus));
  PetscCall(ErmSurfaceRegisterBuiltin("flat", ErmSurfaceCreate_Flat, ErmSurfaceResolve_Flat));
  PetscCall(ErmSurfaceRegisterBuiltin("schwarzp", ErmSurfaceCreate_SchwarzP, ErmSurfaceResolve_SchwarzP));
  PetscCall(ErmSurfaceRegisterBuiltin("helicoid", ErmSurfaceCreate_Helicoid, ErmSurfaceResolve_Helicoid));
  PetscCall(PetscRegisterFinalize(ErmSurfaceFinalize));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A user generator: called with the raw parameters (negative reals = not given). */
PetscErrorCode ErmSurfaceRegister(const char name[], ErmSurfaceGenerator gen)
{
  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceRegisterAll());
  PetscCall(PetscFunctionListAdd(&ErmSurfaceList, name, gen));
  PetscCall(PetscFunctionListAdd(&ErmSurfaceResolverList, name, (ErmSurfaceResolver)NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSurfaceParamsDefault(ErmSurfaceParams *p)
{
  PetscFunctionBeginUser;
  p->refine       = 3;
  p->seed         = 1;
  p->radius       = -1;
  p->minor_radius = -1;
  p->length       = -1;
  p->pitch        = -1;
  p->jitter       = 0;
  p->fix_outer    = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ helpers for generators */

#define ERM_SURFACE_MAX_FACES 5.0e7

/* nf0 faces at level 0, times 4 per refinement level. */
PetscErrorCode ErmSurfaceCheckFaceCount(MPI_Comm comm, const char name[], PetscInt refine, PetscReal nf0)
{
  PetscReal nf = nf0 * PetscPowReal(4.0, (PetscReal)refine);
  PetscInt  max = 0;

  PetscFunctionBeginUser;
  while (nf0 * PetscPowReal(4.0, (PetscReal)(max + 1)) <= ERM_SURFACE_MAX_FACES) max++;
  PetscCheck(nf <= ERM_SURFACE_MAX_FACES, comm, PETSC_ERR_ARG_OUTOFRANGE, "-surface_refine %" PetscInt_FMT " makes the %s mesh %.3g faces, more than the limit %.0e; use -surface_refine %" PetscInt_FMT " or less with these parameters", refine, name, (double)nf, (double)ERM_SURFACE_MAX_FACES, max);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSurfaceResolveCell(MPI_Comm comm, const char name[], PetscReal nf0, ErmSurfaceParams *p)
{
  PetscFunctionBeginUser;
  if (p->length < 0) p->length = 1;
  p->radius = p->minor_radius = p->pitch = -1;
  p->fix_outer                           = PETSC_FALSE;
  PetscCall(ErmSurfaceCheckFaceCount(comm, name, p->refine, nf0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ parameters */

static PetscErrorCode ErmSurfaceCheckReal(MPI_Comm comm, const char opt[], PetscReal v)
{
  PetscFunctionBeginUser;
  PetscCheck(!PetscIsInfOrNanReal(v), comm, PETSC_ERR_ARG_OUTOFRANGE, "%s must be a finite number, not %g", opt, (double)v);
  PetscCheck(v != 0, comm, PETSC_ERR_ARG_OUTOFRANGE, "%s must be positive, not 0", opt);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Generic checks, then the surface's own defaults and constraints (built-ins only). */
static PetscErrorCode ErmSurfaceResolve(MPI_Comm comm, const char name[], const ErmSurfaceParams *in, ErmSurfaceParams *out, PetscBool *known)
{
  ErmSurfaceResolver res = NULL;

  PetscFunctionBeginUser;
  *out = *in;
  PetscCheck(in->refine >= 0, comm, PETSC_ERR_ARG_OUTOFRANGE, "-surface_refine must be >= 0, not %" PetscInt_FMT, in->refine);
  PetscCheck(in->refine <= 20, comm, PETSC_ERR_ARG_OUTOFRANGE, "-surface_refine %" PetscInt_FMT " is far too large: each level multiplies the face count by 4", in->refine);
  PetscCall(ErmSurfaceCheckReal(comm, "-surface_radius", in->radius));
  PetscCall(ErmSurfaceCheckReal(comm, "-surface_minor_radius", in->minor_radius));
  PetscCall(ErmSurfaceCheckReal(comm, "-surface_length", in->length));
  PetscCall(ErmSurfaceCheckReal(comm, "-surface_pitch", in->pitch));
  PetscCheck(in->jitter >= 0 && in->jitter <= 0.3, comm, PETSC_ERR_ARG_OUTOFRANGE, "-surface_jitter must be in [0, 0.3] (a fraction of the local edge length), not %g", (double)in->jitter);
  PetscCall(PetscFunctionListFind(ErmSurfaceResolverList, name, &res));
  *known = res ? PETSC_TRUE : PETSC_FALSE;
  if (res) PetscCall((*res)(comm, out));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmSurfaceParamsView(PetscViewer viewer, const char name[], const ErmSurfaceParams *p, PetscBool known, ErmMesh mesh)
{
  PetscInt nv, nf, nbe, chi;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetSizes(mesh, &nv, &nf, &nbe, NULL));
  PetscCall(ErmMeshGetEulerCharacteristic(mesh, &chi));
  PetscCall(PetscViewerASCIIPrintf(viewer, "Surface %s: refine %" PetscInt_FMT, name, p->refine));
  /* a resolver marks parameters its surface does not use as negative */
  if (p->radius >= 0) PetscCall(PetscViewerASCIIPrintf(viewer, ", radius %g", (double)p->radius));
  if (p->minor_radius >= 0) PetscCall(PetscViewerASCIIPrintf(viewer, ", minor_radius %g", (double)p->minor_radius));
  if (p->length >= 0) PetscCall(PetscViewerASCIIPrintf(viewer, ", length %g", (double)p->length));
  if (p->pitch >= 0) PetscCall(PetscViewerASCIIPrintf(viewer, ", pitch parameter c %g (pitch %g)", (double)p->pitch, (double)(2 * PETSC_PI * p->pitch)));
  if (p->fix_outer) PetscCall(PetscViewerASCIIPrintf(viewer, ", outer edge fixed"));
  PetscCall(PetscViewerASCIIPrintf(viewer, ", jitter %g", (double)p->jitter));
  if (p->jitter > 0) PetscCall(PetscViewerASCIIPrintf(viewer, " (seed %" PetscInt_FMT ")", p->seed));
  PetscCall(PetscViewerASCIIPrintf(viewer, "%s\n", known ? "" : " (user generator: negative values mean its own defaults)"));
  PetscCall(PetscViewerASCIIPrintf(viewer, "  %" PetscInt_FMT " vertices, %" PetscInt_FMT " faces, %" PetscInt_FMT " free edges, Euler characteristic %" PetscInt_FMT "\n", nv, nf, nbe, chi));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ jitter */

static void ErmFaceNormal(const struct _p_ErmMesh *m, const PetscReal *x, PetscInt f, PetscReal n[3])
{
  PetscReal p[3][3];

  ErmFaceCorners(m, x, f, p);
  erm_kern_normal(p, n);
}

/* Move each non-fixed vertex by s * (mean incident edge length) along a random direction of its
   tangent plane. Computed here rather than through the geometry cache so the mesh is not left
   requiring normals and edge lengths it may never need again. */
static PetscErrorCode ErmSurfaceJitter(ErmMesh m, PetscReal s, PetscInt seed)
{
  PetscReal  *vn, *len, *fn;
  PetscInt   *cnt;
  PetscScalar *x;
  Vec         X;
  PetscRandom rnd;
  PetscBool   inverted = PETSC_FALSE;
  PetscInt    bad      = -1;
  char        msg[256] = "";

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetCoordinates(m, &X));
  PetscCall(PetscCalloc1(3 * m->nv, &vn));
  PetscCall(PetscCalloc1(m->nv, &len));
  PetscCall(PetscCalloc1(m->nv, &cnt));
  PetscCall(PetscMalloc1(3 * m->nf, &fn));
  PetscCall(VecGetArray(X, &x));
  for (PetscInt f = 0; f < m->nf; f++) {
    ErmFaceNormal(m, x, f, &fn[3 * f]);
    for (int k = 0; k < 3; k++)
      for (int d = 0; d < 3; d++) vn[3 * m->fv[3 * f + k] + d] += fn[3 * f + d];
  }
  for (PetscInt e = 0; e < m->ne; e++) {
    const PetscInt h = m->edge_he[e], a = ErmHalfedgeTail(m, h), b = ErmHalfedgeHead(m, h);
    PetscReal      p[3][3], l2 = 0;
    ErmFaceCorners(m, x, h / 3, p);
    for (int d = 0; d < 3; d++) l2 += PetscSqr(p[(h % 3 + 1) % 3][d] - p[h % 3][d]);
    len[a] += PetscSqrtReal(l2);
    len[b] += PetscSqrtReal(l2);
    cnt[a]++;
    cnt[b]++;
  }
  PetscCall(PetscRandomCreate(PETSC_COMM_SELF, &rnd));
  PetscCall(PetscRandomSetInterval(rnd, 0, 2 * PETSC_PI));
  PetscCall(PetscRandomSetSeed(rnd, (unsigned long)seed));
  PetscCall(PetscRandomSeed(rnd));
  for (PetscInt v = 0; v < m->nv; v++) {
    PetscReal *n = &vn[3 * v], nn = PetscSqrtReal(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), t1[3], t2[3], a[3] = {0, 0, 0}, tt, ang, amp;
    int        dmin = 0;
    /* one draw per vertex, fixed or not, so the sequence does not depend on the fixed set */
    PetscCall(PetscRandomGetValueReal(rnd, &ang));
    if ((m->vflags[v] & ERM_VERTEX_FIXED) || !cnt[v] || !(nn > 0)) continue;
    for (int d = 0; d < 3; d++) n[d] /= nn;
    /* tangent basis: project out the normal from the axis least aligned with it; for a normal
       along z this gives exactly in-plane vectors, so a flat sheet stays exactly flat */
    for (int d = 1; d < 3; d++)
      if (PetscAbsReal(n[d]) < PetscAbsReal(n[dmin])) dmin = d;
    a[dmin] = 1;
    for (int d = 0; d < 3; d++) t1[d] = a[d] - n[dmin] * n[d];
    tt = PetscSqrtReal(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
    for (int d = 0; d < 3; d++) t1[d] /= tt;
    erm_kern_cross(n, t1, t2);
    amp = s * len[v] / cnt[v];
    for (int d = 0; d < 3; d++) x[3 * v + d] += amp * (PetscCosReal(ang) * t1[d] + PetscSinReal(ang) * t2[d]);
  }
  PetscCall(PetscRandomDestroy(&rnd));
  for (PetscInt f = 0; f < m->nf && !inverted; f++) {
    PetscReal n[3];
    ErmFaceNormal(m, x, f, n);
    if (!(n[0] * fn[3 * f] + n[1] * fn[3 * f + 1] + n[2] * fn[3 * f + 2] > 0)) {
      inverted = PETSC_TRUE;
      bad      = f;
    }
  }
  PetscCall(VecRestoreArray(X, &x));
  PetscCall(ErmFreeArrays(&vn, &len, &cnt, &fn, NULL));
  if (inverted) PetscCall(PetscSNPrintf(msg, sizeof(msg), "-surface_jitter %g turned face %" PetscInt_FMT " over; use a smaller value or another -surface_seed", (double)s, bad + 1));
  PetscCall(ErmMeshRaise(m, inverted, msg));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ creation */

static PetscErrorCode ErmSurfaceCreateInternal(MPI_Comm comm, const char name[], const ErmSurfaceParams *given, ErmMesh *mesh, PetscViewer viewer)
{
  ErmSurfaceGenerator gen = NULL;
  ErmSurfaceParams    p, used;
  PetscBool           known;

  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceRegisterAll());
  if (given) p = *given;
  else PetscCall(ErmSurfaceParamsDefault(&p));
  PetscCall(PetscFunctionListFind(ErmSurfaceList, name, &gen));
  if (!gen) {
    const char **names;
    int          n;
    char         choices[512] = "";
    PetscCall(PetscFunctionListGet(ErmSurfaceList, &names, &n));
    for (int i = 0; i < n; i++) {
      PetscCall(PetscStrlcat(choices, " ", sizeof(choices)));
      PetscCall(PetscStrlcat(choices, names[i], sizeof(choices)));
    }
    PetscCall(PetscFree(names));
    SETERRQ(comm, PETSC_ERR_ARG_UNKNOWN_TYPE, "Unknown -surface %s; the choices are:%s", name, choices);
  }
  PetscCall(ErmSurfaceResolve(comm, name, &p, &used, &known));
  /* generators get what was given; built-ins resolve it again the same way themselves */
  PetscCall((*gen)(comm, &p, mesh));
  PetscCheck(*mesh && (*mesh)->setup, comm, PETSC_ERR_PLIB, "Surface generator %s must return a mesh through ErmMeshSetUp", name);
  if (p.jitter > 0) PetscCall(ErmSurfaceJitter(*mesh, p.jitter, p.seed));
  if (viewer) PetscCall(ErmSurfaceParamsView(viewer, name, known ? &used : &p, known, *mesh));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSurfaceCreate(MPI_Comm comm, const char name[], const ErmSurfaceParams *params, ErmMesh *mesh)
{
  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceCreateInternal(comm, name, params, mesh, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSurfaceCreateFromOptions(MPI_Comm comm, ErmMesh *mesh)
{
  ErmSurfaceParams  p;
  char              name[256] = "sphere";
  PetscBool         set[4], view = PETSC_FALSE;
  PetscViewer       viewer = NULL;
  PetscViewerFormat format;
  const char       *opt[4] = {"-surface_radius", "-surface_minor_radius", "-surface_length", "-surface_pitch"};
  PetscReal        *val[4];

  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceRegisterAll());
  PetscCall(ErmSurfaceParamsDefault(&p));
  val[0] = &p.radius;
  val[1] = &p.minor_radius;
  val[2] = &p.length;
  val[3] = &p.pitch;
  PetscOptionsBegin(comm, NULL, "Validation surfaces (-surface NAME); a negative real means the surface's own default", "ErmSurface");
  PetscCall(PetscOptionsFList("-surface", "Generated surface", "ErmSurfaceCreate", ErmSurfaceList, name, name, sizeof(name), NULL));
  PetscCall(PetscOptionsInt("-surface_refine", "Refinement level N: the mesh has about 4^N times the faces of level 0", "ErmSurfaceCreate", p.refine, &p.refine, NULL));
  PetscCall(PetscOptionsReal(opt[0], "Main radius (default: sphere 1, cylinder 1, torus 1 (axis to tube centre), helicoid 1 (outer edge))", "ErmSurfaceCreate", p.radius, &p.radius, &set[0]));
  PetscCall(PetscOptionsReal(opt[1], "Second radius (default: torus tube radius R/sqrt(2), the Clifford torus; helicoid inner edge radius 0.2 R)", "ErmSurfaceCreate", p.minor_radius, &p.minor_radius, &set[1]));
  PetscCall(PetscOptionsReal(opt[2], "Length or period (default: cylinder period 2 pi R, flat cubic cell side 1, schwarzp cubic cell edge 1)", "ErmSurfaceCreate", p.length, &p.length, &set[2]));
  PetscCall(PetscOptionsReal(opt[3], "Helicoid pitch parameter c: z = c u, the pitch (period in z) is 2 pi c (default 0.25 R)", "ErmSurfaceCreate", p.pitch, &p.pitch, &set[3]));
  PetscCall(PetscOptionsReal("-surface_jitter", "Random tangential vertex noise, as a fraction of the mean incident edge length, in [0, 0.3]", "ErmSurfaceCreate", p.jitter, &p.jitter, NULL));
  PetscCall(PetscOptionsInt("-surface_seed", "Seed of the jitter's random numbers (same seed, same mesh)", "ErmSurfaceCreate", p.seed, &p.seed, NULL));
  PetscCall(PetscOptionsBool("-surface_fix_outer", "Helicoid: fix the vertices of the outer helical edge (v = R)", "ErmSurfaceCreate", p.fix_outer, &p.fix_outer, NULL));
  PetscCall(PetscOptionsName("-surface_view", "Print the surface name and the parameters actually used (viewer: ascii[:file])", "ErmSurfaceCreate", &view));
  PetscOptionsEnd();
  /* on the command line a negative value is a mistake, not "use the default" */
  for (int i = 0; i < 4; i++) PetscCheck(!set[i] || *val[i] > 0, comm, PETSC_ERR_ARG_OUTOFRANGE, "%s must be positive, not %g", opt[i], (double)*val[i]);
  if (view) PetscCall(PetscOptionsGetViewer(comm, NULL, NULL, "-surface_view", &viewer, &format, &view));
  if (viewer) PetscCall(PetscViewerPushFormat(viewer, format));
  PetscCall(ErmSurfaceCreateInternal(comm, name, &p, mesh, viewer));
  if (viewer) {
    PetscCall(PetscViewerPopFormat(viewer));
    PetscCall(PetscViewerDestroy(&viewer));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}
