/* Remeshing between relaxation cycles: 1-to-4 refinement, and local moves (Delaunay edge flips,
   long-edge splits, short-edge collapses and tiny-face weeding, tangential smoothing) that never
   change the topology. See docs/remesh.md.

   All moves act on plain arrays (coordinates, fixed flags, faces + per-corner lattice offsets,
   segments + per-end offsets) in a working copy; the result is built again through ErmMeshCreate /
   SetCell / SetVertices / SetFaces / SetSegments / SetUp, so the mesh validator checks every
   remeshed mesh. Moves are applied in batches of non-interfering moves; after each batch the
   working copy's adjacency is rebuilt and its invariants (manifoldness, Euler characteristic,
   boundary loops, tubule components and cycles) compared with the input's. A batch that changes
   them is undone and replayed one move at a time, and the moves that change them are refused.

   Parallel: the moves run on the whole mesh on rank 0 (the other ranks take part in the collective
   rebuild with zero sizes). ErmMeshRefine and ErmMeshRemesh gather a distributed mesh there in its
   original numbering, act, and distribute the result again, so a parallel run takes exactly the
   moves a serial run takes. */
#include "remeshimpl.h"

/* ------------------------------------------------------------------ statistics */

static PetscReal RMMinAngle(const RM *r)
{
  PetscReal amin = PETSC_MAX_REAL;
  for (PetscInt f = 0; f < r->nf; f++) {
    PetscReal p[3][3];
    if (r->fv[3 * f] < 0) continue;
    for (int c = 0; c < 3; c++) RMCorner(r, 3 * f + c, NULL, p[c]);
    {
      /* the smallest corner is the one opposite the shortest edge: one atan2 a face, not three */
      PetscReal l[3];
      int       c;
      for (c = 0; c < 3; c++) l[c] = Dist(p[(c + 1) % 3], p[(c + 2) % 3]);
      c    = l[0] <= l[1] ? (l[0] <= l[2] ? 0 : 2) : (l[1] <= l[2] ? 1 : 2);
      amin = PetscMin(amin, Angle(p[c], p[(c + 1) % 3], p[(c + 2) % 3]));
    }
  }
  return amin == PETSC_MAX_REAL ? 0 : amin * 180 / PETSC_PI;
}

/* Mean undirected sheet edge length (mean segment length if there are no faces) and mean face area. */
void RMMeans(const RM *r, PetscReal *hmean, PetscReal *amean)
{
  PetscReal sl = 0, sa = 0;
  PetscInt  nl = 0, na = 0;
  for (PetscInt h = 0; h < 3 * r->nf; h++) {
    PetscReal p[3], q[3];
    if (r->fv[h - h % 3] < 0 || (r->twin[h] >= 0 && r->twin[h] < h)) continue;
    RMCorner(r, h, NULL, p);
    RMCorner(r, ErmHalfedgeNext(h), NULL, q);
    sl += Dist(p, q);
    nl++;
  }
  for (PetscInt f = 0; f < r->nf; f++) {
    PetscReal p[3][3], n[3];
    if (r->fv[3 * f] < 0) continue;
    for (int c = 0; c < 3; c++) RMCorner(r, 3 * f + c, NULL, p[c]);
    TriNormal(p[0], p[1], p[2], n);
    sa += 0.5 * Norm(n);
    na++;
  }
  if (!nl)
    for (PetscInt s = 0; s < r->ns; s++) {
      PetscReal p[2][3];
      if (r->sv[2 * s] < 0) continue;
      for (int e = 0; e < 2; e++)
        for (int d = 0; d < 3; d++) p[e][d] = r->x[3 * r->sv[2 * s + e] + d] + r->L[d] * r->so[6 * s + 3 * e + d];
      sl += Dist(p[0], p[1]);
      nl++;
    }
  *hmean = nl ? sl / nl : 0;
  *amean = na ? sa / na : 0;
}

/* ------------------------------------------------------------------ parameters */

PetscErrorCode ErmRemeshParamsDefault(ErmRemeshParams *p)
{
  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(p, sizeof(*p)));
  p->flip            = PETSC_TRUE;
  p->flip_dihedral   = 30;
  p->split_length    = 1.6;
  p->collapse_length = 0.4;
  p->weed_area       = 0.05;
  p->smooth          = 2;
  p->smooth_step     = 0.5;
  p->max_passes      = 100;
  p->view            = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmRemeshParamsCheck(MPI_Comm comm, const ErmRemeshParams *p)
{
  PetscFunctionBeginUser;
  PetscCheck(p->flip_dihedral >= 0 && p->flip_dihedral <= 180, comm, PETSC_ERR_ARG_OUTOFRANGE, "-remesh_flip_dihedral must be an angle in degrees in [0, 180], not %g", (double)p->flip_dihedral);
  PetscCheck(p->split_length == 0 || p->split_length > 1, comm, PETSC_ERR_ARG_OUTOFRANGE, "-remesh_split_length must be 0 (off) or > 1 (relative to the mean edge length), not %g", (double)p->split_length);
  PetscCheck(p->collapse_length >= 0 && p->collapse_length < 1, comm, PETSC_ERR_ARG_OUTOFRANGE, "-remesh_collapse_length must be in [0, 1) (relative to the mean edge length; 0 is off), not %g", (double)p->collapse_length);
  PetscCheck(p->split_length == 0 || p->collapse_length < 0.5 * p->split_length, comm, PETSC_ERR_ARG_OUTOFRANGE, "-remesh_collapse_length %g must be less than half of -remesh_split_length %g, or the halves of a split edge would be collapsed again", (double)p->collapse_length, (double)p->split_length);
  PetscCheck(p->weed_area >= 0 && p->weed_area < 1, comm, PETSC_ERR_ARG_OUTOFRANGE, "-remesh_weed_area must be in [0, 1) (a fraction of the mean face area; 0 is off), not %g", (double)p->weed_area);
  PetscCheck(p->smooth >= 0, comm, PETSC_ERR_ARG_OUTOFRANGE, "-remesh_smooth must be a number of iterations >= 0, not %" PetscInt_FMT, p->smooth);
  PetscCheck(p->smooth_step > 0 && p->smooth_step <= 1, comm, PETSC_ERR_ARG_OUTOFRANGE, "-remesh_smooth_step must be in (0, 1], not %g", (double)p->smooth_step);
  PetscCheck(p->max_passes >= 1, comm, PETSC_ERR_ARG_OUTOFRANGE, "-remesh_max_passes must be >= 1, not %" PetscInt_FMT, p->max_passes);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRemeshSetFromOptions(MPI_Comm comm, ErmRemeshParams *p)
{
  PetscFunctionBeginUser;
  PetscOptionsBegin(comm, NULL, "Remeshing between relaxation cycles", "ErmMeshRemesh");
  PetscCall(PetscOptionsBool("-remesh_flip", "Flip edges until the mesh is Delaunay (opposite angles sum to at most pi)", "ErmMeshRemesh", p->flip, &p->flip, NULL));
  PetscCall(PetscOptionsReal("-remesh_flip_dihedral", "Do not flip an edge whose dihedral angle exceeds this (degrees): it would change the shape", "ErmMeshRemesh", p->flip_dihedral, &p->flip_dihedral, NULL));
  PetscCall(PetscOptionsReal("-remesh_split_length", "Split edges and tubule segments longer than this times the mean edge length (0: off)", "ErmMeshRemesh", p->split_length, &p->split_length, NULL));
  PetscCall(PetscOptionsReal("-remesh_collapse_length", "Collapse edges and tubule segments shorter than this times the mean edge length (0: off)", "ErmMeshRemesh", p->collapse_length, &p->collapse_length, NULL));
  PetscCall(PetscOptionsReal("-remesh_weed_area", "Collapse the shortest edge of faces smaller than this fraction of the mean face area (0: off)", "ErmMeshRemesh", p->weed_area, &p->weed_area, NULL));
  PetscCall(PetscOptionsInt("-remesh_smooth", "Tangential smoothing iterations (0: off)", "ErmMeshRemesh", p->smooth, &p->smooth, NULL));
  PetscCall(PetscOptionsReal("-remesh_smooth_step", "Fraction of the way to the smoothing target moved per iteration, in (0, 1]", "ErmMeshRemesh", p->smooth_step, &p->smooth_step, NULL));
  PetscCall(PetscOptionsInt("-remesh_max_passes", "Most batches of flips, splits or collapses per remesh", "ErmMeshRemesh", p->max_passes, &p->max_passes, NULL));
  PetscCall(PetscOptionsBool("-remesh_view", "Print what each remesh did", "ErmMeshRemesh", p->view, &p->view, NULL));
  PetscOptionsEnd();
  PetscCall(ErmRemeshParamsCheck(comm, p));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmRemeshStatsView(const ErmRemeshStats *s, PetscViewer viewer)
{
  PetscFunctionBeginUser;
  PetscCall(PetscViewerASCIIPrintf(viewer, "Remesh: %" PetscInt_FMT " -> %" PetscInt_FMT " vertices, %" PetscInt_FMT " -> %" PetscInt_FMT " faces, %" PetscInt_FMT " -> %" PetscInt_FMT " segments in %.3g s\n", s->nv_before, s->nv_after, s->nf_before, s->nf_after, s->ns_before, s->ns_after, (double)s->seconds));
  PetscCall(PetscViewerASCIIPushTab(viewer));
  PetscCall(PetscViewerASCIIPrintf(viewer, "flips %" PetscInt_FMT " (%" PetscInt_FMT " non-Delaunay edges left: crease, fixed, existing edge or no improvement), splits %" PetscInt_FMT ", collapses %" PetscInt_FMT "\n", s->flips, s->flips_blocked, s->splits, s->collapses));
  PetscCall(PetscViewerASCIIPrintf(viewer, "refused: %" PetscInt_FMT " by topology (link condition, pinch, last edges of a loop or tube, invariants), %" PetscInt_FMT " by geometry (fold, fixed, too long)\n", s->refused_topology, s->refused_geometry));
  PetscCall(PetscViewerASCIIPrintf(viewer, "smoothing: %" PetscInt_FMT " vertices moved, max displacement %.3e, rms %.3e (mean edge length %.3e)\n", s->smoothed, (double)s->smooth_max_displacement, (double)s->smooth_rms_displacement, (double)s->mean_edge_length));
  PetscCall(PetscViewerASCIIPrintf(viewer, "minimum angle %.4g -> %.4g degrees\n", (double)s->min_angle_before, (double)s->min_angle_after));
  PetscCall(PetscViewerASCIIPopTab(viewer));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ remesh */

PetscErrorCode RMFlipAll(RM *r, const PlanParams *pp, const Invariants *inv0, PetscInt max_passes, ErmRemeshStats *st)
{
  PetscFunctionBeginUser;
  for (PetscInt pass = 0; pass < max_passes; pass++) {
    Move    *mv;
    PetscInt n = 0, applied = 0, blocked = 0;
    PetscCall(RMPlanFlips(r, pp, &mv, &n, &blocked));
    st->flips_blocked = blocked;
    PetscCall(RMApplyBatch(r, inv0, mv, n, &applied, &st->refused_topology));
    PetscCall(PetscFree(mv));
    st->flips += applied;
    if (!applied) break;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The moves, on the rank that holds the working copy (rank 0; its errors are raised on every rank
   by the caller). */
static PetscErrorCode RMRemeshLocal(RM *r, const ErmRemeshParams *p, ErmRemeshStats *st)
{
  PlanParams pp;
  Invariants inv0;
  PetscBool  ok;
  char       why[PETSC_MAX_PATH_LEN];
  PetscReal  hmean, amean;

  PetscFunctionBeginUser;
  PetscCall(RMBuild(r, &ok, why, sizeof(why)));
  PetscCheck(ok, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Remesh: the input mesh is invalid: %s", why);
  inv0         = r->inv;
  st->nv_before = r->nv;
  st->nf_before = r->nf;
  st->ns_before = r->ns;
  RMMeans(r, &hmean, &amean);
  st->mean_edge_length = hmean;
  st->min_angle_before = RMMinAngle(r);
  pp.flip             = p->flip;
  pp.halfedge         = PETSC_FALSE;
  pp.cos_dihedral     = PetscCosReal(p->flip_dihedral * PETSC_PI / 180);
  pp.split            = p->split_length * hmean;
  pp.collapse         = p->collapse_length * hmean;
  pp.weed_area        = p->weed_area * amean;
  pp.cos_fold         = 0.5;                /* a collapse or smoothing step may turn a face by at most 60 degrees */
  pp.min_angle        = 20 * PETSC_PI / 180; /* a collapse may not make angles below this, unless they were */
  if (r->nv) {
    if (p->flip) {
      PlanParams pf = pp; /* the first flips may make long or short edges: the splits and collapses follow */
      pf.split = pf.collapse = 0;
      PetscCall(RMFlipAll(r, &pf, &inv0, p->max_passes, st));
    }
    if (p->split_length > 0)
      for (PetscInt pass = 0; pass < p->max_passes; pass++) {
        Move    *mv;
        PetscInt n = 0, applied = 0;
        PetscCall(RMPlanSplits(r, &pp, &mv, &n));
        PetscCall(RMApplyBatch(r, &inv0, mv, n, &applied, &st->refused_topology));
        PetscCall(PetscFree(mv));
        st->splits += applied;
        if (!applied) break;
      }
    if (p->collapse_length > 0 || p->weed_area > 0) {
      PetscInt rt = 0, rg = 0;
      for (PetscInt pass = 0; pass < p->max_passes; pass++) {
        Move    *mv;
        PetscInt n = 0, applied = 0;
        /* refusals are those of the last planning pass: the edges left outside the bounds */
        PetscCall(RMPlanCollapses(r, &pp, &mv, &n, &rt, &rg));
        PetscCall(RMApplyBatch(r, &inv0, mv, n, &applied, &st->refused_topology));
        PetscCall(PetscFree(mv));
        st->collapses += applied;
        if (!applied) break;
      }
      st->refused_topology += rt;
      st->refused_geometry += rg;
    }
    /* splits and collapses leave non-Delaunay edges behind: flip once more */
    if (p->flip && (st->splits || st->collapses)) PetscCall(RMFlipAll(r, &pp, &inv0, p->max_passes, st));
    if (p->smooth > 0) PetscCall(RMSmooth(r, p->smooth, p->smooth_step, pp.cos_fold, &st->smooth_max_displacement, &st->smooth_rms_displacement, &st->smoothed));
  }
  st->min_angle_after = RMMinAngle(r);
  st->nv_after        = r->nv;
  st->nf_after        = r->nf;
  st->ns_after        = r->ns;
  PetscFunctionReturn(PETSC_SUCCESS);
}

typedef struct {
  RM                    *r;
  const ErmRemeshParams *p;
  ErmRemeshStats        *st;
} RMRemeshCtx;

static PetscErrorCode RMRemeshRun(void *ctx)
{
  RMRemeshCtx *c = (RMRemeshCtx *)ctx;

  PetscFunctionBeginUser;
  PetscCall(RMRemeshLocal(c->r, c->p, c->st));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmMeshRemeshSerial(ErmMesh m, const ErmRemeshParams *params, ErmMesh *out, ErmRemeshStats *stats)
{
  ErmRemeshParams p;
  ErmRemeshStats  st;
  RM              r;
  PetscLogDouble  t0, t1;

  PetscFunctionBeginUser;
  PetscCall(PetscTime(&t0));
  if (params) p = *params;
  else PetscCall(ErmRemeshParamsDefault(&p));
  PetscCall(ErmRemeshParamsCheck(m->comm, &p));
  PetscCall(RMCheckLayout(m));
  PetscCall(PetscMemzero(&st, sizeof(st)));
  PetscCall(RMFromMesh(m, &r));
  {
    RMRemeshCtx c = {&r, &p, &st};
    PetscErrorCode ierr = ErmMeshRunLocal(m, RMRemeshRun, &c);
    if (ierr) PetscCall(RMDestroy(&r));
    PetscCall(ierr);
  }
  PetscCall(RMToMesh(&r, m, out));
  PetscCall(RMDestroy(&r));
  PetscCall(PetscTime(&t1));
  st.seconds = (PetscReal)(t1 - t0);
  /* rank 0 did the work: everyone reports its numbers */
  {
    PetscInt  iv[14] = {st.flips, st.flips_blocked, st.splits, st.collapses, st.refused_topology, st.refused_geometry, st.smoothed, st.nv_before, st.nv_after, st.nf_before, st.nf_after, st.ns_before, st.ns_after, 0};
    PetscReal rv[6]  = {st.smooth_max_displacement, st.smooth_rms_displacement, st.min_angle_before, st.min_angle_after, st.mean_edge_length, st.seconds};
    PetscCallMPI(MPI_Bcast(iv, 14, MPIU_INT, 0, m->comm));
    PetscCallMPI(MPI_Bcast(rv, 6, MPIU_REAL, 0, m->comm));
    st.flips                   = iv[0];
    st.flips_blocked           = iv[1];
    st.splits                  = iv[2];
    st.collapses               = iv[3];
    st.refused_topology        = iv[4];
    st.refused_geometry        = iv[5];
    st.smoothed                = iv[6];
    st.nv_before               = iv[7];
    st.nv_after                = iv[8];
    st.nf_before               = iv[9];
    st.nf_after                = iv[10];
    st.ns_before               = iv[11];
    st.ns_after                = iv[12];
    st.smooth_max_displacement = rv[0];
    st.smooth_rms_displacement = rv[1];
    st.min_angle_before        = rv[2];
    st.min_angle_after         = rv[3];
    st.mean_edge_length        = rv[4];
    st.seconds                 = rv[5];
  }
  if (p.view) {
    PetscViewer viewer;
    PetscCall(PetscViewerASCIIGetStdout(m->comm, &viewer));
    PetscCall(ErmRemeshStatsView(&st, viewer));
  }
  if (stats) *stats = st;
  PetscFunctionReturn(PETSC_SUCCESS);
}


PetscErrorCode ErmMeshRemesh(ErmMesh m, const ErmRemeshParams *params, ErmMesh *out, ErmRemeshStats *stats)
{
  PetscLogEvent ev;

  PetscFunctionBeginUser;
  PetscCall(ErmLogEventGet("ErmMeshRemesh", &ev));
  PetscCall(PetscLogEventBegin(ev, 0, 0, 0, 0));
  if (m->distributed) {
    ErmMesh whole;
    PetscCall(ErmMeshGather(m, &whole));
    PetscCall(ErmMeshRemeshSerial(whole, params, out, stats));
    PetscCall(ErmMeshDestroy(&whole));
    PetscCall(ErmMeshDistribute(out));
  } else PetscCall(ErmMeshRemeshSerial(m, params, out, stats));
  PetscCall(PetscLogEventEnd(ev, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}
