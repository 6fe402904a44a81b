/* Verdicts of a relaxation: names, exit statuses, and the mesh-quality scan that tells a
   degenerate mesh from a solver that merely stopped (docs/relax.md, "Verdicts"). */
#include "relaximpl.h"

const char *const ErmRelaxVerdicts[] = {"not_run", "converged", "not_converged", "unbounded_below", "degenerate_mesh", "interrupted", "ErmRelaxVerdict", "ERM_RELAX_", NULL};

/* Smallest corner angle (radians) of the local faces and the face that has it, reduced over the
   ranks (the face is the global position on the rank that holds it; -1 if there are no faces);
   the largest edge ratio of a face and the mean face-edge length (each may be NULL). */
PetscErrorCode ErmRelaxWorstFace(ErmMesh m, const PetscReal *x, PetscReal *angle, PetscInt *face, PetscReal *aspect, PetscReal *hmean)
{
  struct {
    PetscReal a;
    PetscInt  f;
  } loc = {PETSC_MAX_REAL, -1};
  PetscReal asp = 0, gasp, lsum[2] = {0, 0}, gsum[2], tbest = PETSC_MAX_REAL;
  PetscInt  base = 0;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Exscan(&m->nf_owned, &base, 1, MPIU_INT, MPI_SUM, m->comm));
  {
    PetscMPIInt rank;
    PetscCallMPI(MPI_Comm_rank(m->comm, &rank));
    if (!rank) base = 0;
  }
  for (PetscInt f = 0; f < m->nf_owned; f++) {
    PetscReal p[3][3], l[3], lmax = 0, lmin = PETSC_MAX_REAL;
    ErmFaceCorners(m, x, f, p);
    for (int k = 0; k < 3; k++) {
      PetscReal s = 0;
      for (int d = 0; d < 3; d++) s += PetscSqr(p[(k + 1) % 3][d] - p[k][d]);
      l[k] = PetscSqrtReal(s);
      lmax = PetscMax(lmax, l[k]);
      lmin = PetscMin(lmin, l[k]);
      lsum[0] += l[k];
    }
    lsum[1] += 3;
    {
      /* the smallest corner is opposite the shortest edge (edge k joins corners k, k+1); below
         90 degrees its angle grows with cr / dot, so atan2 is taken only for a new worst face (this
         scan runs at every trial point of the sliver barrier: 3 atan2 a face were 10% of a Schwarz P
         chain's instructions) */
      const int k  = l[0] <= l[1] ? (l[0] <= l[2] ? 2 : 1) : (l[1] <= l[2] ? 0 : 1);
      PetscReal u[3], v[3], c[3], dot = 0, cr;
      for (int d = 0; d < 3; d++) {
        u[d] = p[(k + 1) % 3][d] - p[k][d];
        v[d] = p[(k + 2) % 3][d] - p[k][d];
        dot += u[d] * v[d];
      }
      c[0] = u[1] * v[2] - u[2] * v[1];
      c[1] = u[2] * v[0] - u[0] * v[2];
      c[2] = u[0] * v[1] - u[1] * v[0];
      cr   = PetscSqrtReal(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
      if (!(dot > 0 && cr >= tbest * dot)) {
        PetscReal a = PetscAtan2Real(cr, dot);
        if (!(a >= loc.a)) { /* NaN corners count as the worst */
          loc.a = PetscIsInfOrNanReal(a) ? 0 : a;
          loc.f = base + f;
          tbest = loc.a < PETSC_PI / 2 ? PetscTanReal(loc.a) : PETSC_MAX_REAL;
        }
      }
    }
    if (lmin > 0) asp = PetscMax(asp, lmax / lmin);
    else asp = PETSC_MAX_REAL;
  }
  {
    PetscReal   la[2] = {loc.a, (PetscReal)loc.f}, *all = NULL;
    PetscMPIInt size, r;
    PetscCallMPI(MPI_Comm_size(m->comm, &size));
    PetscCall(PetscMalloc1(2 * size, &all));
    PetscCallMPI(MPI_Allgather(la, 2, MPIU_REAL, all, 2, MPIU_REAL, m->comm));
    *angle = PETSC_MAX_REAL;
    *face  = -1;
    for (r = 0; r < size; r++)
      if (all[2 * r] < *angle) {
        *angle = all[2 * r];
        *face  = (PetscInt)all[2 * r + 1];
      }
    PetscCall(PetscFree(all));
  }
  PetscCall(MPIU_Allreduce(&asp, &gasp, 1, MPIU_REAL, MPIU_MAX, m->comm));
  if (aspect) *aspect = gasp;
  PetscCall(MPIU_Allreduce(lsum, gsum, 2, MPIU_REAL, MPIU_SUM, m->comm));
  if (hmean) *hmean = gsum[1] > 0 ? gsum[0] / gsum[1] : 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Which energy term fell the most since the start: the cause of an unbounded descent. */
PetscErrorCode ErmRelaxBlame(ErmRelax r, const PetscReal Eterm0[], char msg[], size_t len, PetscReal *Eworst)
{
  PetscInt           n, worst = -1;
  const char *const *names;
  PetscReal          drop = 0;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyGetTermNames(r->energy, &n, &names));
  for (PetscInt i = 0; i < n; i++) {
    PetscReal E;
    PetscCall(ErmEnergyGetTermEnergy(r->energy, names[i], NULL, &E));
    if (E - Eterm0[i] < drop) {
      drop  = E - Eterm0[i];
      worst = i;
      if (Eworst) *Eworst = E;
    }
  }
  if (worst < 0) PetscCall(PetscSNPrintf(msg, len, "the energy keeps falling"));
  else {
    const char *what;
    PetscCall(ErmEnergyGetTermRunaway(r->energy, names[worst], &what));
    if (what) PetscCall(PetscSNPrintf(msg, len, "%s (%s energy fell by %g)", what, names[worst], (double)-drop));
    else PetscCall(PetscSNPrintf(msg, len, "the %s energy fell by %g without bound", names[worst], (double)-drop));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRelaxSetVerdict(ErmRelax r, ErmRelaxVerdict v, const char fmt[], ...)
{
  va_list ap;
  size_t  n;

  PetscFunctionBeginUser;
  r->verdict = v;
  va_start(ap, fmt);
  PetscCall(PetscVSNPrintf(r->detail, sizeof(r->detail), fmt, &n, ap));
  va_end(ap);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The sum of |term energies| of the last evaluation: the scale a rise is measured against. */
PetscErrorCode ErmRelaxEnergyScale(ErmEnergy e, PetscReal *scale)
{
  PetscInt           n;
  const char *const *names;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyGetTermNames(e, &n, &names));
  *scale = 0;
  for (PetscInt i = 0; i < n; i++) {
    PetscReal E;
    PetscCall(ErmEnergyGetTermEnergy(e, names[i], NULL, &E));
    *scale += PetscAbsReal(E);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A face with a corner below this (radians, 0.006 degrees; edge ratio ~1e4) counts as collapsed. */
#define ERM_RELAX_COLLAPSED_ANGLE 1e-4

/* If the mesh at X0 has a collapsed face, the verdict is degenerate_mesh naming it. */
static PetscErrorCode ErmRelaxCheckCollapsed(ErmRelax r, const char when[], PetscBool *collapsed)
{
  PetscReal        angle;
  PetscInt         face;
  const PetscReal *x;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
  PetscCall(ErmMeshGetLocalCoordinates(r->mesh, &x));
  PetscCall(ErmRelaxWorstFace(r->mesh, x, &angle, &face, NULL, NULL));
  PetscCall(ErmMeshRestoreLocalCoordinates(r->mesh, &x));
  *collapsed = angle < ERM_RELAX_COLLAPSED_ANGLE ? PETSC_TRUE : PETSC_FALSE;
  if (*collapsed) PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_DEGENERATE_MESH, "face %" PetscInt_FMT " collapsed (a corner of %.3g degrees) %s", face + 1, (double)(angle * 180 / PETSC_PI), when));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A face of zero area at X0 (which the remesher refuses as an invalid mesh): degenerate_mesh naming
   it (the global face number on the rank that holds it, as ErmRelaxWorstFace numbers faces). */
PetscErrorCode ErmRelaxCheckZeroArea(ErmRelax r, const char when[], PetscBool *zero)
{
  ErmMesh          m = r->mesh;
  const PetscReal *x;
  PetscInt         base = 0, face = PETSC_MAX_INT, gface;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Exscan(&m->nf_owned, &base, 1, MPIU_INT, MPI_SUM, m->comm));
  {
    PetscMPIInt rank;
    PetscCallMPI(MPI_Comm_rank(m->comm, &rank));
    if (!rank) base = 0;
  }
  PetscCall(ErmMeshSetCoordinates(m, r->X0));
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  for (PetscInt f = 0; f < m->nf_owned && face == PETSC_MAX_INT; f++) {
    PetscReal p[3][3];
    ErmFaceCorners(m, x, f, p);
    if (ErmTriangleDegenerate(p[0], p[1], p[2])) face = base + f;
  }
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  PetscCall(MPIU_Allreduce(&face, &gface, 1, MPIU_INT, MPI_MIN, m->comm));
  *zero = (PetscBool)(gface != PETSC_MAX_INT);
  if (*zero) PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_DEGENERATE_MESH, "face %" PetscInt_FMT " has zero area %s", gface + 1, when));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The whole surface shrank towards a point (area below 1e-6 of the start's): a closed surface whose
   size nothing holds (bending and gauss are scale-invariant, so mu > 0 without a volume constraint
   contracts it; the energy falls towards its bending and gauss parts and no finite size is a
   minimum). degenerate_mesh, saying so, before the tiny mesh stalls the solver. */
PetscErrorCode ErmRelaxCheckShrunk(ErmRelax r, PetscBool *shrunk)
{
  PetscReal A, Et = 0;
  PetscBool tension;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshSetCoordinates(r->mesh, r->X0));
  PetscCall(ErmMeshGetArea(r->mesh, &A));
  *shrunk = (PetscBool)(r->area0 > 0 && A < 1e-6 * r->area0);
  if (!*shrunk) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmEnergyGetTermEnergy(r->energy, "tension", &tension, &Et));
  PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_DEGENERATE_MESH, "the surface shrank to a point in cycle %" PetscInt_FMT " (area %.3g, %.2g of its start %.6g)%s", r->info.cycles, (double)A, (double)(A / r->area0), (double)r->area0,
                               tension && Et > 0 && !r->vconstrained ? ": the tension mu > 0 contracts it and nothing holds its size (bending is scale-invariant), so no finite size is a minimum; hold a volume (-volume_keep, -volume V)" : ": nothing holds its size"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Before a cycle: the energy at X0, which must be finite (a remesh or refinement may have made it
   not: then the mesh is degenerate and the bad element is named). */
PetscErrorCode ErmRelaxCycleStart(ErmRelax r, PetscReal *E, PetscBool *stop)
{
  char bad[256];

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, r->X0, E, r->G));
  PetscCall(ErmEnergyGetBadGeometry(r->energy, bad, sizeof(bad)));
  *stop = PETSC_FALSE;
  if (bad[0] || PetscIsInfOrNanReal(*E) || *E >= PETSC_INFINITY) {
    PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_DEGENERATE_MESH, "the energy is not finite before cycle %" PetscInt_FMT " (%s)", r->info.cycles + 1, bad[0] ? bad : "non-finite energy"));
    *stop = PETSC_TRUE;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* After a cycle: interrupted, unbounded below, a non-finite end, an energy that rose, or a line
   search that failed on a collapsed face end the run with their verdict. */
PetscErrorCode ErmRelaxCycleEnd(ErmRelax r, TaoConvergedReason reason, PetscReal Estart, PetscReal *Escale, PetscBool *stop)
{
  MPI_Comm    comm = r->mesh->comm;
  char        bad[256];
  PetscReal   E    = r->info.energy;
  PetscMPIInt sig  = (PetscMPIInt)ErmRelaxInterrupted, gsig;

  PetscFunctionBeginUser;
  *stop = PETSC_TRUE;
  /* collective: a signal that reached one rank after the cycle's last TAO iteration and the other
     only later stopped rank 0 here while rank 1 went on into the next cycle (cli.parallel_interrupt
     hung twice under load, the ranks in different collectives); one that arrives after this
     reduction is acted on by the next check */
  PetscCall(MPIU_Allreduce(&sig, &gsig, 1, MPI_INT, MPI_MAX, comm));
  if (gsig) {
    ErmRelaxInterrupted = (sig_atomic_t)gsig;
    PetscCall(PetscStrncpy(r->info.reason, "interrupted", sizeof(r->info.reason)));
    PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_INTERRUPTED, "by %s in cycle %" PetscInt_FMT " at |g| %.3e", ErmRelaxSignalName((int)gsig), r->info.cycles, (double)r->info.gnorm));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (r->vlost) {
    PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_NOT_CONVERGED, "the volume constraint cannot be met at the end of cycle %" PetscInt_FMT " (%s, |g| %.3e)", r->info.cycles, r->info.reason, (double)r->info.gnorm));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (r->unbounded[0]) {
    PetscCall(PetscStrncpy(r->info.reason, "unbounded below", sizeof(r->info.reason)));
    PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_UNBOUNDED_BELOW, "%s", r->unbounded));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(ErmEnergyGetBadGeometry(r->energy, bad, sizeof(bad)));
  if (bad[0] || PetscIsInfOrNanReal(E) || E >= PETSC_INFINITY) {
    PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_DEGENERATE_MESH, "the energy is not finite at the end of cycle %" PetscInt_FMT " (%s)", r->info.cycles, bad[0] ? bad : "non-finite energy"));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(ErmRelaxEnergyScale(r->energy, Escale));
  if (E > Estart + r->rise_tol * *Escale) {
    PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_NOT_CONVERGED, "the energy rose in cycle %" PetscInt_FMT " from %.12g to %.12g (%s, |g| %.3e)", r->info.cycles, (double)Estart, (double)E, r->info.reason, (double)r->info.gnorm));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  if (E > Estart && !r->quiet) PetscCall(PetscPrintf(comm, "relax: cycle %" PetscInt_FMT " raised the energy by %.3g (%.3g of its scale; -relax_rise_tol %g)\n", r->info.cycles, (double)(E - Estart), (double)((E - Estart) / *Escale), (double)r->rise_tol));
  if (reason == TAO_DIVERGED_LS_FAILURE) {
    PetscBool collapsed;
    char      when[128];
    PetscCall(PetscSNPrintf(when, sizeof(when), "where the line search of cycle %" PetscInt_FMT " failed", r->info.cycles));
    PetscCall(ErmRelaxCheckCollapsed(r, when, &collapsed));
    if (collapsed) PetscFunctionReturn(PETSC_SUCCESS);
  }
  *stop = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The last level has settled: converged only if TAO converged on a finite energy. With pins the
   pinned vertices' normal forces, which TAO's |g| leaves out, are the net tangential force of the
   rest (translation invariance), not 0 (docs/relax.md, "Translations"): -info prints them. */
PetscErrorCode ErmRelaxSettledVerdict(ErmRelax r, TaoConvergedReason reason, PetscInt level)
{
  PetscFunctionBeginUser;
  if (r->npin) {
    PetscReal fpin, g2;
    PetscCall(ErmRelaxPinnedForce(r, &fpin));
    PetscCall(VecNorm(r->G, NORM_2, &g2));
    PetscCall(PetscInfo(NULL, "pinned vertices' normal force %g (TAO's |g| %g, goal %g, full gradient %g)\n", (double)fpin, (double)r->info.gnorm, (double)r->watch.goal, (double)g2));
  }
  if (reason > 0 && r->saddle_index) PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_NOT_CONVERGED, "a stationary point at level %" PetscInt_FMT " that is not a minimum: E %.12g, |g| %.3e (%s)%s", level, (double)r->info.energy, (double)r->info.gnorm, r->info.reason, r->saddle));
  else if (reason > 0) PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_CONVERGED, "a stationary point at level %" PetscInt_FMT ": E %.12g, |g| %.3e (%s), %" PetscInt_FMT " cycles, %" PetscInt_FMT " iterations%s", level, (double)r->info.energy, (double)r->info.gnorm, r->info.reason, r->info.cycles, r->info.iterations, r->saddle));
  else {
    PetscBool collapsed;
    PetscCall(ErmRelaxCheckCollapsed(r, "where the relaxation stalled", &collapsed));
    if (!collapsed) PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_NOT_CONVERGED, "stalled at level %" PetscInt_FMT ": cycle %" PetscInt_FMT " ended %s at |g| %.3e without moving", level, r->info.cycles, r->info.reason, (double)r->info.gnorm));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The terms whose model is unbounded below on this scene (MODEL.md): gauss with kappa_G > 0 and line
   tension with gamma < 0 on free edges that move, tension with mu < 0 and no self-avoidance. Each one
   that fell by more than a tenth of the initial scale is named, the one that fell most first, in why;
   *driver is that one's fall (0: none). */
static PetscErrorCode ErmRelaxModelRunaways(ErmRelax r, const PetscReal Eterm0[], char why[], size_t len, PetscReal *driver)
{
  const char *const name[3] = {"gauss", "line", "tension"}, *const coef[3] = {"kappa_G", "gamma", "mu"};
  PetscReal         drop[3] = {0, 0, 0};
  PetscInt          n, order[3] = {0, 1, 2};
  const char *const *names;
  PetscBool         moving, selfavoid;
  PetscReal         E;

  PetscFunctionBeginUser;
  why[0]  = 0;
  *driver = 0;
  PetscCall(ErmRelaxMovingEdges(r->mesh, &moving));
  PetscCall(ErmEnergyGetTermEnergy(r->energy, "selfavoid", &selfavoid, &E));
  PetscCall(ErmEnergyGetTermNames(r->energy, &n, &names));
  for (PetscInt i = 0; i < n; i++)
    for (int k = 0; k < 3; k++) {
      PetscBool built;
      PetscReal c;
      if (strcmp(names[i], name[k])) continue;
      PetscCall(ErmEnergyGetTermEnergy(r->energy, names[i], &built, &E));
      if (!built) continue;
      PetscCall(ErmEnergyGetCoefficient(r->energy, coef[k], &c));
      if (k == 0 ? c > 0 && moving : k == 1 ? c < 0 && moving : c < 0 && !selfavoid) drop[k] = Eterm0[i] - E;
    }
  for (int a = 0; a < 3; a++)
    for (int b = a + 1; b < 3; b++)
      if (drop[order[b]] > drop[order[a]]) {
        const PetscInt t = order[a];
        order[a]         = order[b];
        order[b]         = t;
      }
  for (int a = 0; a < 3; a++) {
    const int   k = (int)order[a];
    const char *what;
    size_t      l;
    if (!(drop[k] > 0.1 * r->scale)) break;
    PetscCall(ErmEnergyGetTermRunaway(r->energy, name[k], &what));
    PetscCall(PetscStrlen(why, &l));
    PetscCall(PetscSNPrintf(why + l, len - l, "%s%s (%s energy fell by %g)", a ? ", and " : "", what, name[k], (double)drop[k]));
  }
  *driver = drop[order[0]] > 0.1 * r->scale ? drop[order[0]] : 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A run that stopped unconverged after its energy fell by more than ten times its initial scale,
   driven by a term that has gone negative (edges or area growing against a negative tension, or
   the gauss term with kappa_G > 0 on free edges), is on its way down an unbounded descent: the
   remesh of such a stretched mesh is what stopped it (kappa_G = 1 on the level-2 helicoid: E from
   3.3 to -201 in two cycles, then a remesh raised it to -115). So is one that fell by more than its
   initial scale, more than half of it in a term whose model is unbounded below on this scene, and
   was still falling when its cycles ran out: the descent is slowed by the mesh, not bounded (the
   paper-region helicoid, kappa_G 5 and gamma -2 on free edges: E -21.9 to -166 in 10 cycles of
   failed line searches as the edges' triangles stretch, the gauss energy -4.8 to -170). */
PetscErrorCode ErmRelaxDiagnoseUnbounded(ErmRelax r, const PetscReal Eterm0[])
{
  PetscReal Eworst = 0, driver = 0, fall;
  char      why[512], stopped[512];

  PetscFunctionBeginUser;
  if (r->verdict != ERM_RELAX_NOT_CONVERGED || !(r->E0 - r->info.energy > r->scale)) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmEnergyComputeObjectiveGradient(r->energy, r->X0, &r->info.energy, r->G));
  fall = r->E0 - r->info.energy;
  {
    /* still falling when the cycles ran out; a stall (a cycle that could not move) says nothing of the
       descent beyond it (the saddle net at kappa_G 5 stalls after 6 to 41 cycles, chaotically) */
    const PetscInt             n = r->watch.n;
    const ErmRelaxCycleRecord *h = r->watch.history;
    if (r->info.cycles >= r->max_cycles && n >= 2 && h[n - 1].energy < h[n - 2].energy) PetscCall(ErmRelaxModelRunaways(r, Eterm0, why, sizeof(why), &driver));
  }
  if (!(driver > 0.5 * fall && fall > r->scale)) {
    if (!(fall > 10 * r->scale)) PetscFunctionReturn(PETSC_SUCCESS);
    PetscCall(ErmRelaxBlame(r, Eterm0, why, sizeof(why), &Eworst));
    if (!(Eworst < 0)) PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(PetscStrncpy(stopped, r->detail, sizeof(stopped)));
  PetscCall(PetscStrncpy(r->unbounded, why, sizeof(r->unbounded)));
  PetscCall(PetscStrncpy(r->info.reason, "unbounded below", sizeof(r->info.reason)));
  PetscCall(ErmRelaxSetVerdict(r, ERM_RELAX_UNBOUNDED_BELOW, "%s; E fell from %.6g to %.6g (%.3g times its initial scale) in %" PetscInt_FMT " cycles before the run stopped: %s", why, (double)r->E0, (double)r->info.energy, (double)(fall / r->scale), r->info.cycles, stopped));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* One plain-language line for every run that ran. */
PetscErrorCode ErmRelaxPrintVerdict(ErmRelax r)
{
  static const char *const lead[] = {[ERM_RELAX_CONVERGED] = "relaxation converged:", [ERM_RELAX_NOT_CONVERGED] = "relaxation NOT converged:", [ERM_RELAX_UNBOUNDED_BELOW] = "the energy is unbounded below:", [ERM_RELAX_DEGENERATE_MESH] = "the mesh degenerated:", [ERM_RELAX_INTERRUPTED] = "relaxation interrupted"};

  PetscFunctionBeginUser;
  if (r->verdict != ERM_RELAX_NOT_RUN && !r->nested) PetscCall(PetscPrintf(r->mesh->comm, "ermorph: %s %s\n", lead[r->verdict], r->detail));
  PetscFunctionReturn(PETSC_SUCCESS);
}
