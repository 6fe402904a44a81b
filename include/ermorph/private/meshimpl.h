/* Internal layout of ErmMesh. Library code only. */
#ifndef ERMORPH_MESHIMPL_H
#define ERMORPH_MESHIMPL_H

#include <ermorph.h>
#include <ermorph/private/sysimpl.h>
#include <petsc/private/petscimpl.h> /* PetscObjectStateGet */
#include <ermorph/private/kernels/triangle.h>

/* Distribution (src/mesh/distribute.c). Each rank holds a local portion:
   - vertices: owned first (contiguous in the global numbering, which METIS orders by rank), then
     ghosts: first those adjacent to an owned vertex, then the rest of the faces' corners;
   - faces: owned first (a face is owned by the owner of its lowest-numbered vertex), then ghost
     faces: every face touching a vertex within one edge of an owned vertex, so owned vertices and
     their neighbours have complete stars (what bending, its Hessian pattern and the gauge read);
   - segments likewise.
   Coordinates live in a global Vec X (owned vertices, block size 3); ErmMeshGetLocalCoordinates
   scatters owned + ghost values into Xl. Energies sum over owned elements; gradients accumulate
   in local arrays and are added back to their owners (SCATTER_REVERSE, ADD_VALUES). A mesh built
   through the setters lives on the ranks that gave the data (readers and generators give it all
   on rank 0) until ErmMeshDistribute partitions it. */
/* ErmMesh, ErmEnergy and ErmRelax are PETSc objects (reference counts, options prefixes, views)
   with no ops of their own. */
typedef struct {
  PetscErrorCode (*unused)(void);
} ErmObjectOps;

struct _p_ErmMesh {
  PETSCHEADER(ErmObjectOps);
  MPI_Comm  comm; /* the communicator given at creation */
  PetscBool setup;

  /* cell */
  PetscReal L[3];
  PetscBool periodic[3];

  /* vertices */
  PetscInt  nv;       /* local: owned + ghost */
  PetscInt  nv_owned; /* owned, first in local order */
  PetscInt  nv_global;
  PetscInt  nv_complete; /* local vertices with their whole star local: owned + their neighbours */
  PetscInt  vstart;      /* global number of the first owned vertex */
  PetscBool distributed; /* partitioned by ErmMeshDistribute, with ghosts */
  PetscInt  edgecut, maxpart; /* of the METIS partition, for -partition_view */
  PetscInt *vorig;            /* local vertex -> its number before distribution (NULL if not distributed) */
  PetscInt *forig, *sorig;    /* local face, segment -> its number before distribution (likewise) */
  PetscReal *xyz_in;  /* coordinates given before SetUp (freed at SetUp) */
  uint8_t   *vflags;  /* ErmVertexFlag */
  Vec        X;       /* global coordinates, bs 3 */
  Vec        Xl;      /* local coordinates (owned + ghost) */
  VecScatter g2l;
  PetscObjectState xl_state; /* state of X when Xl was filled */
  ISLocalToGlobalMapping ltog;

  /* faces */
  PetscInt   nf, nf_owned, nf_global;
  PetscInt  *fv;   /* 3 nf local vertex numbers, counter-clockwise = outward normal */
  ErmOffset *foff; /* 9 nf lattice offsets, per corner */

  /* tubule segments */
  PetscInt   ns, ns_owned, ns_global;
  PetscInt  *sv;   /* 2 ns */
  ErmOffset *soff; /* 6 ns */

  /* derived topology (half-edge h = 3 f + k runs from corner k to corner (k+1) % 3) */
  PetscInt *he_twin;      /* 3 nf; -1 on a free edge */
  PetscInt *he_edge;      /* 3 nf; undirected edge number */
  PetscInt  ne;           /* undirected sheet edges (local) */
  PetscInt *edge_he;      /* ne; a half-edge of each edge (the boundary one on free edges) */
  PetscInt  nbe;          /* free (boundary) edges */
  PetscInt  nloops;       /* boundary loops */
  PetscInt *v_he;         /* nv; an outgoing half-edge (the boundary one on edge vertices), -1 if none */
  PetscInt  chi;          /* V - E + F of the sheets (local data) */
  /* global topology, computed before distribution (local portions cannot recount it) */
  PetscInt  ne_global, nbe_global, nloops_global, chi_global;

  /* whole-surface volume constraint (-volume, a file with one body) */
  PetscBool has_target_volume;
  PetscReal target_volume;
  PetscBool content_volume; /* the volume is Surface Evolver's Int z dx dy of an open surface with a fixed boundary (volume.c) */

  /* Surface Evolver bodies and wires (src/mesh/bodies.c, wire.c) */
  ErmVertexTag *vtag;            /* nv local; NULL when the mesh has neither */
  PetscInt      nbodies;
  PetscBool    *body_has_volume; /* nbodies */
  PetscReal    *body_volume;     /* nbodies */
  ErmWires      wires;

  /* geometry cache */
  PetscInt         geom_refs[ERM_GEOM_NQUANTITIES]; /* consumers holding each quantity */
  PetscInt         geom_valid;
  PetscObjectState geom_state;
  PetscInt         geom_counts[ERM_GEOM_NQUANTITIES];
  PetscReal       *faceAreas, *faceNormals, *faceAreaGradients, *vertexDualAreas, *vertexNormals, *halfedgeCotans;
  PetscReal       *vertexIntegratedMeanCurvatureNormals, *vertexAngleSums, *edgeLengths, *segmentLengths;
  ErmGeometry      geom;
};

/* Local coordinates (owned + ghost), updated from X when X has changed. */
PETSC_INTERN PetscErrorCode ErmMeshGetLocalCoordinates(ErmMesh, const PetscReal **);
PETSC_INTERN PetscErrorCode ErmMeshRestoreLocalCoordinates(ErmMesh, const PetscReal **);
/* Every face of the mesh on every rank, in global vertex numbers (collective; the caller frees
   both arrays). On an undistributed mesh these are its faces. */
PETSC_INTERN PetscErrorCode ErmMeshGetAllFaces(ErmMesh, PetscInt *nf, PetscInt **fv, ErmOffset **foff);
/* ErmMeshGather with the faces and segments in their order before distribution, so serial work
   on the result sees what a one-process run sees (the order is the round-off of every sum over
   faces and the tie-break of the remesher's and the coarsening's plans); with self on
   PETSC_COMM_SELF of rank 0 (the other ranks get NULL). Collective. ErmMeshGather keeps them rank
   by rank: restoring the order there changed the partitions of parallel refinements
   (cli.relax_newton_amg's 2-rank AMG path). */
PETSC_INTERN PetscErrorCode ErmMeshGatherSerial(ErmMesh, PetscBool self, ErmMesh *);

/* Unwrapped corner positions of face f: p[k] = x[fv[3f+k]] + L .* foff[9f+3k..]. */
static inline void ErmFaceCorners(const struct _p_ErmMesh *m, const PetscReal *x, PetscInt f, PetscReal p[3][3])
{
  for (int k = 0; k < 3; k++) {
    const PetscInt   v = m->fv[3 * f + k];
    const ErmOffset *o = &m->foff[9 * f + 3 * k];
    for (int d = 0; d < 3; d++) p[k][d] = x[3 * v + d] + m->L[d] * o[d];
  }
}

/* Face f has a nonzero lattice offset at some corner (the batched face kernels skip the offsets). */
static inline PetscBool ErmMeshFaceWraps(const struct _p_ErmMesh *m, PetscInt f)
{
  const ErmOffset *o = &m->foff[9 * f];
  uint64_t         w;
  memcpy(&w, o, sizeof(w));
  return (w || o[8]) ? PETSC_TRUE : PETSC_FALSE;
}

/* Stored (not unwrapped) corner positions of face f and the lattice wraps of its half-edges,
   a[k] = L .* (o[k+1] - o[k]): the inputs of the periodic volume (kernels/volume.h). */
static inline void ErmFaceWrappedCorners(const struct _p_ErmMesh *m, const PetscReal *x, PetscInt f, PetscReal p[3][3], PetscReal a[3][3])
{
  for (int k = 0; k < 3; k++) {
    const PetscInt   v  = m->fv[3 * f + k];
    const ErmOffset *o0 = &m->foff[9 * f + 3 * k], *o1 = &m->foff[9 * f + 3 * ((k + 1) % 3)];
    for (int d = 0; d < 3; d++) {
      p[k][d] = x[3 * v + d];
      a[k][d] = m->L[d] * (o1[d] - o0[d]);
    }
  }
}

/* The structured periodic n x n grid of squares, each cut by the diagonal (i,j)-(i+1,j+1), both
   triangles counter-clockwise seen from +z: 2 n^2 faces over vertices j n + i, with the lattice
   offsets in x and y of the squares that wrap. fo must be zeroed by the caller. */
static inline void ErmPeriodicGridFaces(PetscInt n, PetscInt fv[], ErmOffset fo[])
{
  const int tri[2][3] = {
    {0, 1, 2},
    {0, 2, 3}
  };
  for (PetscInt j = 0, f = 0; j < n; j++)
    for (PetscInt i = 0; i < n; i++) {
      const PetscInt ci[4] = {i, i + 1, i + 1, i}, cj[4] = {j, j, j + 1, j + 1};
      for (int t = 0; t < 2; t++, f++)
        for (int k = 0; k < 3; k++) {
          const int c           = tri[t][k];
          fv[3 * f + k]         = (cj[c] % n) * n + ci[c] % n;
          fo[9 * f + 3 * k]     = (ErmOffset)(ci[c] / n);
          fo[9 * f + 3 * k + 1] = (ErmOffset)(cj[c] / n);
        }
    }
}

/* Unwrapped end positions of segment s. */
static inline void ErmSegmentEnds(const struct _p_ErmMesh *m, const PetscReal *x, PetscInt s, PetscReal p[2][3])
{
  for (int k = 0; k < 2; k++) {
    const PetscInt   v = m->sv[2 * s + k];
    const ErmOffset *o = &m->soff[6 * s + 3 * k];
    for (int d = 0; d < 3; d++) p[k][d] = x[3 * v + d] + m->L[d] * o[d];
  }
}

static inline PetscInt ErmHalfedgeNext(PetscInt h) { return h - h % 3 + (h % 3 + 1) % 3; }
static inline PetscInt ErmHalfedgePrev(PetscInt h) { return h - h % 3 + (h % 3 + 2) % 3; }
static inline PetscInt ErmHalfedgeFace(PetscInt h) { return h / 3; }
static inline PetscInt ErmHalfedgeTail(const struct _p_ErmMesh *m, PetscInt h) { return m->fv[h]; }
static inline PetscInt ErmHalfedgeHead(const struct _p_ErmMesh *m, PetscInt h) { return m->fv[ErmHalfedgeNext(h)]; }
/* The lattice wrap of half-edge h, w = o[head] - o[tail], from per-corner offsets fo (9 per face) */
static inline void ErmHalfedgeWrap(const ErmOffset fo[], PetscInt h, int w[3])
{
  for (int d = 0; d < 3; d++) w[d] = fo[3 * ErmHalfedgeNext(h) + d] - fo[3 * h + d];
}

/* The neighbours of local vertex v across sheet edges, in fan order (at most max); returns the count. */
PETSC_INTERN PetscInt ErmMeshVertexRing(ErmMesh, PetscInt v, PetscInt ring[], PetscInt max);

/* Add coef * V, its gradient (local array) and Hessian (ADD_VALUES into H) on the local faces;
   V, grad and H may each be NULL. The caller sums V over ranks. */
PETSC_INTERN PetscErrorCode ErmMeshAddVolume(ErmMesh, const PetscReal x[], PetscReal coef, PetscReal *V, PetscReal grad[], Mat H);
/* The same for body b's volume (b = -1: the whole surface, ErmMeshAddVolume). */
PETSC_INTERN PetscErrorCode ErmMeshAddBodyVolume(ErmMesh, const PetscReal x[], PetscInt b, PetscReal coef, PetscReal *V, PetscReal grad[], Mat H);
/* Body b's volume along x + s w (local arrays, owned faces) as a cubic: c[k] += the coefficient of s^k. */
PETSC_INTERN PetscErrorCode ErmMeshAddBodyVolumeCubic(ErmMesh, const PetscReal x[], const PetscReal w[], PetscInt b, PetscReal c[4]);
/* Body b's raw volume at the mesh's coordinates (summed over ranks) and its gradient (global Vec, may be NULL). */
PETSC_INTERN PetscErrorCode ErmMeshComputeBodyVolume(ErmMesh, PetscInt b, PetscReal *V, Vec grad);
PETSC_INTERN PetscErrorCode ErmMeshSetContentVolume(ErmMesh, PetscBool);
/* Bodies and wires of src carried over to dst (tags are set separately); before dst's SetUp. */
PETSC_INTERN PetscErrorCode ErmMeshCopyBodiesAndWires(ErmMesh src, ErmMesh dst);
/* SetUp check: the three corners of a face name the same bodies; wire vertices sit on their wires. */
PETSC_INTERN PetscErrorCode ErmMeshCheckTags(ErmMesh, char *msg, size_t len, PetscBool *bad);
PETSC_INTERN PetscErrorCode ErmVertexTagMidpoint(ErmWires, const ErmVertexTag *a, const ErmVertexTag *b, PetscBool free_edge, const PetscReal xb[3], ErmVertexTag *mid, PetscReal x[3], PetscBool *onwire);
PETSC_INTERN PetscErrorCode ErmMeshCheckOnWires(ErmMesh, const PetscReal x[], char *msg, size_t len, PetscBool *bad);

/* Derived topology from the local faces (mesh.c), also used to set up distributed portions. */
PETSC_INTERN PetscErrorCode ErmMeshBuildTopology(ErmMesh, char *msg, size_t len, PetscBool *bad);
PETSC_INTERN PetscErrorCode ErmMeshBuildEdges(ErmMesh, char *msg, size_t len, PetscBool *bad);
PETSC_INTERN PetscErrorCode ErmMeshBuildVertexFans(ErmMesh, char *msg, size_t len, PetscBool *bad);
PETSC_INTERN PetscErrorCode ErmMeshCountLoops(ErmMesh);
/* The global counts {nv, nf, ns, ne, nbe, nloops, chi} and this rank's first owned vertex. Collective. */
PETSC_INTERN PetscErrorCode ErmMeshSetGlobalCounts(ErmMesh, const PetscInt g[7]);
/* m->X, the coordinates of the owned vertices, from x (3 per owned vertex). Collective. */
PETSC_INTERN PetscErrorCode ErmMeshCreateCoordinates(ErmMesh, const PetscReal x[]);

/* Broadcast a validation failure found on one rank, so all ranks raise the same error. */
PETSC_INTERN PetscErrorCode ErmMeshRaise(ErmMesh, PetscBool failed, const char msg[]);
/* Run fn(ctx), this rank's part of a collective operation on the mesh's communicator; its error is
   raised on every rank (through ErmMeshRaise), so the other ranks do not wait for one that left. */
PETSC_INTERN PetscErrorCode ErmMeshRunLocal(ErmMesh, PetscErrorCode (*fn)(void *), void *ctx);

/* An undirected edge key: endpoints in canonical order and the lattice wrap from a to b. */
typedef struct {
  PetscInt a, b;
  int      w[3];
  int      dir; /* +1 if the half-edge runs a -> b, -1 if b -> a */
  PetscInt id;  /* half-edge or segment number */
} ErmEdgeKey;

/* A face key that does not depend on which corner is listed first, nor on orientation. */
typedef struct {
  PetscInt v[3];
  int      o[9];
  PetscInt f;
} ErmFaceKey;

PETSC_INTERN void ErmEdgeKeyMake(PetscInt a, PetscInt b, const int w[3], PetscInt id, ErmEdgeKey *);
PETSC_INTERN int  ErmEdgeKeyCompare(const void *, const void *);       /* by edge */
PETSC_INTERN int  ErmEdgeKeyCompareWithId(const void *, const void *); /* by edge, then id */
/* Sort n keys with endpoints in [0, nv) as qsort with ErmEdgeKeyCompareWithId does, in linear time. */
PETSC_INTERN PetscErrorCode ErmEdgeKeySort(ErmEdgeKey *, PetscInt n, PetscInt nv);
PETSC_INTERN void ErmFaceKeyMake(const PetscInt *fv, const ErmOffset *fo, PetscInt f, ErmFaceKey *); /* the corners of one face */
PETSC_INTERN int  ErmFaceKeyCompare(const void *, const void *);

/* The validator's degenerate-face test: |n| tiny against the squared edge lengths (scale-free). */
static inline PetscBool ErmTriangleDegenerate(const PetscReal p[3], const PetscReal q[3], const PetscReal r[3])
{
  PetscReal u[3], w[3], n[3], s = 0;
  for (int d = 0; d < 3; d++) {
    u[d] = q[d] - p[d];
    w[d] = r[d] - p[d];
    s += u[d] * u[d] + w[d] * w[d] + (r[d] - q[d]) * (r[d] - q[d]);
  }
  erm_kern_cross(u, w, n);
  return (PetscBool) !(PetscSqrtReal(erm_kern_dot(n, n)) > 1e-12 * s);
}

#endif
