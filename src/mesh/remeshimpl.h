/* The remesher's working copy (src/mesh/remesh*.c, refine.c): plain arrays that the moves edit
   and RMBuild derives adjacency and invariants from. Internal to src/mesh. */
#ifndef ERMORPH_REMESHIMPL_H
#define ERMORPH_REMESHIMPL_H

#include <ermorph/private/meshimpl.h>

/* PETSc 3.18 has no PetscRoundReal */
static inline PetscReal ErmRound(PetscReal a) { return PetscFloorReal(a + 0.5); }

static inline PetscReal Norm(const PetscReal a[3]) { return PetscSqrtReal(erm_kern_dot(a, a)); }
static inline PetscReal Dist(const PetscReal a[3], const PetscReal b[3])
{
  PetscReal d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
  return Norm(d);
}
/* angle at p between q - p and r - p */
static inline PetscReal Angle(const PetscReal p[3], const PetscReal q[3], const PetscReal r[3])
{
  PetscReal u[3], w[3], c[3];
  for (int d = 0; d < 3; d++) {
    u[d] = q[d] - p[d];
    w[d] = r[d] - p[d];
  }
  erm_kern_cross(u, w, c);
  return PetscAtan2Real(Norm(c), erm_kern_dot(u, w));
}
/* (q - p) x (r - p) */
static inline void TriNormal(const PetscReal p[3], const PetscReal q[3], const PetscReal r[3], PetscReal n[3])
{
  PetscReal u[3], w[3];
  for (int d = 0; d < 3; d++) {
    u[d] = q[d] - p[d];
    w[d] = r[d] - p[d];
  }
  erm_kern_cross(u, w, n);
}

/* ------------------------------------------------------------------ working copy */

typedef struct {
  PetscInt chi, nloops, ntubes, tube_cycles;
} Invariants;

typedef struct {
  PetscReal  L[3];
  PetscBool  per[3];
  PetscInt   nv, nf, ns, cv, cf, cs; /* sizes and capacities */
  PetscReal *x;                      /* 3 nv */
  uint8_t   *fixed, *dead;           /* nv */
  PetscInt  *fv;                     /* 3 nf; fv[3f] < 0: deleted face */
  ErmOffset *fo;                     /* 9 nf */
  PetscInt  *sv;                     /* 2 ns; sv[2s] < 0: deleted segment */
  ErmOffset *so;                     /* 6 ns */
  ErmVertexTag *tag;                 /* nv, when tagged: bodies and wires (bodies.c, wire.c) */
  PetscBool     tagged;
  PetscInt     *id;                  /* nv, when tracked: the source mesh's vertex (-1: a new one; coarsen.c) */
  PetscBool     tracked;
  ErmWires      wires;               /* borrowed from the source mesh */
  /* derived by RMBuild */
  PetscInt  *twin, *vhe, *hloop;     /* 3 nf, nv, 3 nf (boundary loop of a free half-edge) */
  PetscInt  *looplen;                /* nloops */
  uint8_t   *flags;                  /* nv, ErmVertexFlag */
  PetscInt  *sdeg, *troot, *tsegs;   /* nv: segment degree, tubule component root, segments per root */
  Invariants inv;
} RM;

/* Ends fixed on wires (as Surface Evolver's boundary vertices are) fix the edge only along a wire:
   is the new vertex m of the edge a-b off the wires while both ends are on one? Then it is free. */
static inline PetscBool RMLeavesWires(const RM *s, const ErmVertexTag *tag, PetscInt a, PetscInt b, PetscInt m)
{
  return (PetscBool)(s->tagged && tag[a].wire >= 0 && tag[b].wire >= 0 && s->tag[m].wire < 0);
}

/* Corner k of face f unwrapped, shifted by the lattice vector s (in cells). */
static inline void RMCorner(const RM *r, PetscInt h, const int s[3], PetscReal p[3])
{
  const PetscInt v = r->fv[h];
  for (int d = 0; d < 3; d++) p[d] = r->x[3 * v + d] + r->L[d] * (r->fo[3 * h + d] + (s ? s[d] : 0));
}

static inline PetscBool InvEqual(const Invariants *a, const Invariants *b) { return (PetscBool)(a->chi == b->chi && a->nloops == b->nloops && a->ntubes == b->ntubes && a->tube_cycles == b->tube_cycles); }

static inline PetscBool OffsetFits(int o) { return (PetscBool)(o >= -127 && o <= 127); }

/* A move: what it is and the data fixed when it was planned (indices of the batch's snapshot). */
typedef enum { MOVE_FLIP, MOVE_SPLIT, MOVE_SPLIT_SEGMENT, MOVE_COLLAPSE, MOVE_COLLAPSE_SEGMENT } MoveType;
typedef struct {
  MoveType  type;
  PetscInt  h;        /* half-edge (or segment) */
  PetscInt  keep, rem;
  int       w[3];     /* wrap from keep to rem */
  PetscReal pnew[3];  /* new position of keep (stored frame) */
  PetscReal key;      /* ordering */
} Move;

#define RM_MAXRING 256
/* No move makes a vertex with more neighbours than this: well below the bending Hessian's star
   limit (ERM_BENDING_MAX_STAR, 32), which a crumpling run can otherwise reach, and far above what
   a usable mesh has (6 on average) */
#define RM_MAX_VALENCE 20

/* Move priority: which end of a collapsed edge stays where it is. */
static inline int RMPriority(const RM *r, PetscInt v)
{
  if (r->fixed[v]) return 3;
  if (r->flags[v] & ERM_VERTEX_TUBULE) return 2;
  if (r->flags[v] & ERM_VERTEX_EDGE) return 1;
  return 0;
}

typedef struct {
  PetscBool flip;
  PetscBool halfedge; /* a collapse leaves its kept end where it is (coarsen.c) */
  PetscReal cos_dihedral, split, collapse, weed_area, cos_fold, min_angle;
} PlanParams;

/* working copy (remesh_workcopy.c) */
PETSC_INTERN PetscErrorCode RMEnsure(RM *, PetscInt nv, PetscInt nf, PetscInt ns);
PETSC_INTERN PetscErrorCode RMDestroy(RM *);
PETSC_INTERN PetscErrorCode RMCopyData(const RM *src, RM *dst);
PETSC_INTERN PetscErrorCode RMCheckLayout(ErmMesh);
/* mean undirected sheet edge length (segments if no faces) and mean face area */
PETSC_INTERN void RMMeans(const RM *, PetscReal *hmean, PetscReal *amean);
PETSC_INTERN PetscErrorCode RMFromMesh(ErmMesh, RM *);
PETSC_INTERN PetscErrorCode RMCompact(RM *);
PETSC_INTERN PetscBool      RMEdgeExists(const RM *, PetscInt a, PetscInt b, const int w[3]);
PETSC_INTERN PetscErrorCode RMBuild(RM *, PetscBool *ok, char why[], size_t len);
PETSC_INTERN PetscInt       RMFan(const RM *, PetscInt v, PetscInt he[], PetscInt max);
PETSC_INTERN PetscInt       RMRing(const RM *, PetscInt v, PetscInt nb[], int no[][3]);
PETSC_INTERN PetscErrorCode RMToMesh(const RM *, ErmMesh src, ErmMesh *out);
/* Delaunay flips until none applies (remesh.c) */
PETSC_INTERN PetscErrorCode RMFlipAll(RM *, const PlanParams *, const Invariants *inv0, PetscInt max_passes, ErmRemeshStats *);
/* moves (remesh_moves.c) */
PETSC_INTERN PetscErrorCode RMApplyBatch(RM *, const Invariants *inv0, Move *moves, PetscInt n, PetscInt *napplied, PetscInt *refused);
PETSC_INTERN PetscErrorCode RMPlanFlips(RM *, const PlanParams *, Move **moves, PetscInt *nmoves, PetscInt *blocked);
PETSC_INTERN PetscErrorCode RMPlanSplits(RM *, const PlanParams *, Move **moves, PetscInt *nmoves);
PETSC_INTERN PetscErrorCode RMPlanCollapses(RM *, const PlanParams *, Move **moves, PetscInt *nmoves, PetscInt *rtopo, PetscInt *rgeom);
/* smoothing (remesh_smooth.c) */
PETSC_INTERN PetscErrorCode RMSmooth(RM *, PetscInt iters, PetscReal step, PetscReal cos_fold, PetscReal *dmax, PetscReal *drms, PetscInt *nmoved);

#endif
