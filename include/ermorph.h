/* ermorph: shapes, phases and stability of fluid membranes (public API). */
#ifndef ERMORPH_H
#define ERMORPH_H

#include <petsc.h>
#include <stdint.h>

/* PETSc 3.18 predates PETSC_SUCCESS (3.19); the project is written against the newer spelling. */
#if PETSC_VERSION_LT(3, 19, 0)
  #define PETSC_SUCCESS 0
#endif

/* ---------------------------------------------------------------- mesh */

/* A periodic triangulated membrane: sheets (oriented triangles), their free edges (derived),
   and 1-d tubule segments, in an orthorhombic cell periodic in any subset of x, y, z.
   Every face corner and segment end carries an integer lattice offset (Surface Evolver's torus
   model): the unwrapped position of a corner is x[v] + L .* offset. */
typedef struct _p_ErmMesh *ErmMesh;

/* Lattice offsets are small integers; one byte per component keeps the topology compact. */
typedef int8_t ErmOffset;

/* Per-vertex attributes. FIXED comes from input; the rest are derived from the topology. */
typedef enum {
  ERM_VERTEX_FIXED    = 1 << 0, /* does not move */
  ERM_VERTEX_SHEET    = 1 << 1, /* belongs to at least one face */
  ERM_VERTEX_EDGE     = 1 << 2, /* on a free (boundary) edge of a sheet */
  ERM_VERTEX_TUBULE   = 1 << 3, /* end of at least one tubule segment */
  ERM_VERTEX_JUNCTION = 1 << 4  /* a sheet-edge vertex that tubule segments meet */
} ErmVertexFlag;

/* Geometric quantities a consumer may require from the cache. Names follow geometry-central:
   "Dual" and "Integrated" quantities are integrated over the barycentric dual cell,
   everything else is pointwise. */
typedef enum {
  ERM_GEOM_FACE_AREAS                           = 1 << 0,
  ERM_GEOM_FACE_NORMALS                         = 1 << 1, /* unit */
  ERM_GEOM_VERTEX_DUAL_AREAS                    = 1 << 2, /* barycentric: sum of A_f/3 */
  ERM_GEOM_VERTEX_NORMALS                       = 1 << 3, /* unit, area-weighted face normals */
  ERM_GEOM_HALFEDGE_COTANS                      = 1 << 4, /* cot of the angle opposite each half-edge */
  ERM_GEOM_VERTEX_INTEGRATED_MEAN_CURVATURE_NORMALS = 1 << 5, /* grad_x A = sum of the incident faces' area gradients = (1/2) sum cot (x_i - x_j) */
  ERM_GEOM_VERTEX_ANGLE_SUMS                    = 1 << 6,
  ERM_GEOM_EDGE_LENGTHS                         = 1 << 7, /* undirected sheet edges */
  ERM_GEOM_SEGMENT_LENGTHS                      = 1 << 8,
  ERM_GEOM_FACE_AREA_GRADIENTS                  = 1 << 9, /* dA_f/dx of the 3 corners, 9 per face */
  ERM_GEOM_NQUANTITIES                          = 10
} ErmGeometryQuantity;

/* Read-only view of the cache. Arrays are NULL unless required. Indices are local. */
typedef struct {
  const PetscReal *faceAreas, *faceNormals, *faceAreaGradients;
  const PetscReal *vertexDualAreas, *vertexNormals;
  const PetscReal *halfedgeCotans;
  const PetscReal *vertexIntegratedMeanCurvatureNormals;
  const PetscReal *vertexAngleSums;
  const PetscReal *edgeLengths, *segmentLengths;
} ErmGeometry;

PETSC_EXTERN PetscErrorCode ErmInitialize(void);
PETSC_EXTERN PetscErrorCode ErmMeshCreate(MPI_Comm, ErmMesh *);
PETSC_EXTERN PetscErrorCode ErmMeshDestroy(ErmMesh *);

/* Building a mesh: set the pieces (copied), then ErmMeshSetUp validates and derives topology. */
PETSC_EXTERN PetscErrorCode ErmMeshSetCell(ErmMesh, const PetscReal L[3], const PetscBool periodic[3]);
PETSC_EXTERN PetscErrorCode ErmMeshSetVertices(ErmMesh, PetscInt nv, const PetscReal xyz[], const PetscBool fixed[]);
PETSC_EXTERN PetscErrorCode ErmMeshSetFaces(ErmMesh, PetscInt nf, const PetscInt fv[], const ErmOffset foff[]);
PETSC_EXTERN PetscErrorCode ErmMeshSetSegments(ErmMesh, PetscInt ns, const PetscInt sv[], const ErmOffset soff[]);
PETSC_EXTERN PetscErrorCode ErmMeshSetUp(ErmMesh);
/* All of the above in one call (fixed, foff, soff may be NULL). Each rank passes its portion: the
   generators and readers pass the whole mesh on rank 0 and empty portions elsewhere. On an
   invalid mesh the validator's collective error is returned and nothing is left allocated. */
PETSC_EXTERN PetscErrorCode ErmMeshCreateFromArrays(MPI_Comm, const PetscReal L[3], const PetscBool periodic[3], PetscInt nv, const PetscReal xyz[], const PetscBool fixed[], PetscInt nf, const PetscInt fv[], const ErmOffset foff[], PetscInt ns, const PetscInt sv[], const ErmOffset soff[], ErmMesh *);
PETSC_EXTERN PetscErrorCode ErmMeshView(ErmMesh, PetscViewer);
PETSC_EXTERN PetscErrorCode ErmMeshViewFromOptions(ErmMesh, const char[]);

/* Queries */
PETSC_EXTERN PetscErrorCode ErmMeshGetSizes(ErmMesh, PetscInt *nv, PetscInt *nf, PetscInt *nboundary_edges, PetscInt *nsegments);
PETSC_EXTERN PetscErrorCode ErmMeshGetEdgeCount(ErmMesh, PetscInt *nedges);
PETSC_EXTERN PetscErrorCode ErmMeshGetCell(ErmMesh, PetscReal L[3], PetscBool periodic[3]);
PETSC_EXTERN PetscErrorCode ErmMeshGetEulerCharacteristic(ErmMesh, PetscInt *chi);
PETSC_EXTERN PetscErrorCode ErmMeshGetBoundaryLoopCount(ErmMesh, PetscInt *nloops);
PETSC_EXTERN PetscErrorCode ErmMeshGetCoordinates(ErmMesh, Vec *); /* borrowed; block size 3 */
PETSC_EXTERN PetscErrorCode ErmMeshSetCoordinates(ErmMesh, Vec);   /* copies values */
PETSC_EXTERN PetscErrorCode ErmMeshGetVertexFlags(ErmMesh, const uint8_t **);
PETSC_EXTERN PetscErrorCode ErmMeshGetFaces(ErmMesh, const PetscInt **fv, const ErmOffset **foff);
PETSC_EXTERN PetscErrorCode ErmMeshGetSegments(ErmMesh, const PetscInt **sv, const ErmOffset **soff);
PETSC_EXTERN PetscErrorCode ErmMeshGetArea(ErmMesh, PetscReal *);
PETSC_EXTERN PetscErrorCode ErmMeshGetVolume(ErmMesh, PetscReal *);
/* Error unless the surface divides the cell into two sides (what: the option that needs it). */
PETSC_EXTERN PetscErrorCode ErmMeshCheckEnclosesVolume(ErmMesh, const char what[]);

/* Geometry cache: consumers require quantities once; Get recomputes only what the coordinates'
   state has invalidated and only what was required. */
PETSC_EXTERN PetscErrorCode ErmMeshRequireGeometry(ErmMesh, PetscInt quantities);
/* A consumer that no longer needs quantities releases them (requirements are counted). */
PETSC_EXTERN PetscErrorCode ErmMeshReleaseGeometry(ErmMesh, PetscInt quantities);
PETSC_EXTERN PetscErrorCode ErmMeshGetGeometry(ErmMesh, const ErmGeometry **);
PETSC_EXTERN PetscErrorCode ErmMeshGetGeometryCounts(ErmMesh, PetscInt counts[ERM_GEOM_NQUANTITIES]);

/* Parallel layout (src/mesh/distribute.c). Distribute partitions a mesh held on rank 0 with METIS
   and replaces it by the distributed one (no-op if already distributed, and on one rank unless
   -ordering metis renumbers it); Gather builds the whole mesh on rank 0 again (a new mesh).
   -partition_view prints the edge cut and the balance. */
typedef enum { ERM_ORDERING_NATURAL, ERM_ORDERING_METIS } ErmOrdering;
PETSC_EXTERN const char *const ErmOrderings[];
PETSC_EXTERN PetscErrorCode    ErmMeshDistribute(ErmMesh *);
PETSC_EXTERN PetscErrorCode ErmMeshGather(ErmMesh, ErmMesh *);
/* Error (naming the caller) when a mesh on several ranks is held undistributed: solvers need the
   distributed layout (ghosts, owned rows). */
PETSC_EXTERN PetscErrorCode ErmMeshCheckDistributed(ErmMesh, const char caller[]);
/* For each owned vertex, its global number before distribution (the identity if not distributed). */
PETSC_EXTERN PetscErrorCode ErmMeshGetOriginalNumbers(ErmMesh, PetscInt orig[]);
PETSC_EXTERN PetscErrorCode ErmMeshPartitionView(ErmMesh, PetscViewer);
PETSC_EXTERN PetscErrorCode ErmMeshPartitionViewFromOptions(ErmMesh, const char[]);

/* Lattice moves, for invariance tests and wrapping into the cell */
PETSC_EXTERN PetscErrorCode ErmMeshShiftVertex(ErmMesh, PetscInt v, const PetscInt k[3]);
PETSC_EXTERN PetscErrorCode ErmMeshWrapVertices(ErmMesh);

/* --------------------------------------------------------------- mesh I/O */
PETSC_EXTERN PetscErrorCode ErmMeshLoad(MPI_Comm, const char filename[], ErmMesh *); /* .fe .off .h5 */
PETSC_EXTERN PetscErrorCode ErmMeshSave(ErmMesh, const char filename[]);            /* .fe .off .vtu .h5 */
PETSC_EXTERN PetscErrorCode ErmMeshLoadFE(MPI_Comm, const char[], ErmMesh *);
PETSC_EXTERN PetscErrorCode ErmMeshSaveFE(ErmMesh, const char[]);
PETSC_EXTERN PetscErrorCode ErmMeshLoadOFF(MPI_Comm, const char[], ErmMesh *);
PETSC_EXTERN PetscErrorCode ErmMeshSaveOFF(ErmMesh, const char[]);
/* HDF5 checkpoint (PETSc HDF5 viewer): topology, coordinates, cell and a parameter string of
   newline-separated "-name value" lines. Written to a temporary file and renamed. */
PETSC_EXTERN PetscErrorCode ErmMeshSaveHDF5(ErmMesh, const char[], const char params[]);
PETSC_EXTERN PetscErrorCode ErmMeshLoadHDF5(MPI_Comm, const char[], ErmMesh *, char **params);
/* Where a relaxation was when its checkpoint was written, so a restart continues the run rather
   than repeating it: levels refined so far and the chain's length, cycles run, the energy the
   last refinement started from (for -relax_energy_tol), and the volume target. */
typedef struct {
  PetscInt  level, refine_levels, cycles;
  PetscReal energy_level;
  PetscBool has_target_volume;
  PetscReal target_volume;
} ErmRelaxState;
/* ErmMeshSaveHDF5 with the relaxation's state in the group /run; Load gives has = false for a
   checkpoint without one (written by eval-only runs, or an older ermorph). */
PETSC_EXTERN PetscErrorCode ErmMeshSaveHDF5WithState(ErmMesh, const char[], const char params[], const ErmRelaxState *);
PETSC_EXTERN PetscErrorCode ErmMeshLoadHDF5State(MPI_Comm, const char[], PetscBool *has, ErmRelaxState *);

/* Extra per-vertex point fields for VTU output (e.g. eigenmodes). */
typedef struct {
  const char      *name;
  PetscInt         ncomp; /* 1 or 3 */
  const PetscReal *values; /* ncomp * nv, global vertex order */
} ErmPointField;
PETSC_EXTERN PetscErrorCode ErmMeshSaveVTU(ErmMesh, const char[], PetscInt nfields, const ErmPointField fields[]);
/* The same with ntags integers as VTU field data (one tuple each, next to cell_lengths). */
PETSC_EXTERN PetscErrorCode ErmMeshSaveVTUTagged(ErmMesh, const char[], PetscInt nfields, const ErmPointField fields[], PetscInt ntags, const char *const tagnames[], const PetscInt tags[]);
/* A ParaView time series (src/mesh/io_vtu_series.c): the folder (made if missing; an error if it
   cannot be) holds one VTU per step and NAME.pvd, rewritten atomically after every step. */
typedef struct _p_ErmVTUSeries *ErmVTUSeries;
PETSC_EXTERN PetscErrorCode ErmVTUSeriesCreate(MPI_Comm, const char dir[], const char name[], ErmVTUSeries *);
/* Collective: the mesh as dir/file (a plain file name), listed at this time in the collection,
   with ntags integers as its field data (ErmMeshSaveVTUTagged). */
PETSC_EXTERN PetscErrorCode ErmVTUSeriesAppend(ErmVTUSeries, ErmMesh, PetscReal time, const char file[], PetscInt ntags, const char *const tagnames[], const PetscInt tags[]);
PETSC_EXTERN PetscErrorCode ErmVTUSeriesGetCollection(ErmVTUSeries, const char **pvd);
PETSC_EXTERN PetscErrorCode ErmVTUSeriesDestroy(ErmVTUSeries *);

/* One volume constraint on the whole surface (the side its normals point away from): -volume,
   or a file with one body. */
PETSC_EXTERN PetscErrorCode ErmMeshSetTargetVolume(ErmMesh, PetscBool has, PetscReal volume);
PETSC_EXTERN PetscErrorCode ErmMeshGetTargetVolume(ErmMesh, PetscBool *has, PetscReal *volume);

/* Per-vertex data of Surface Evolver files (src/mesh/bodies.c, docs/mesh.md): the bodies on the
   two sides of the vertex's connected surface and the boundary wire it lies on. */
typedef struct {
  PetscInt  body[2]; /* body[0]: behind its faces (their normals point out of it); body[1]: in front; -1: none */
  PetscInt  wire;    /* boundary wire (ErmMeshSetWires), -1: none */
  PetscReal param;   /* the vertex's parameter on its wire: x = wire(param) */
} ErmVertexTag;
/* Local vertices, after ErmMeshSetVertices and before ErmMeshSetUp (copied; NULL: none). */
PETSC_EXTERN PetscErrorCode ErmMeshSetVertexTags(ErmMesh, const ErmVertexTag[]);
PETSC_EXTERN PetscErrorCode ErmMeshGetVertexTags(ErmMesh, const ErmVertexTag **); /* NULL if none */
/* Bodies (Surface Evolver `bodies`): body b's volume is the torus volume of the faces whose
   vertices name it, + behind, - in front; has_volume[b]: held at volume[b] (a constraint). */
PETSC_EXTERN PetscErrorCode ErmMeshSetBodies(ErmMesh, PetscInt n, const PetscBool has_volume[], const PetscReal volume[]);
PETSC_EXTERN PetscErrorCode ErmMeshGetBodies(ErmMesh, PetscInt *n, const PetscBool **has_volume, const PetscReal **volume);
/* Collective: every body's volume (in a 3-periodic cell, the representative nearest its target). */
PETSC_EXTERN PetscErrorCode ErmMeshGetBodyVolumes(ErmMesh, PetscReal V[]);
/* The independent volume constraints (collective): the bodies with a volume, less those whose
   volume the others imply (bodies that fill the cell: their volumes sum to the cell's); body -1 is
   the whole-surface target. Error when an implied volume disagrees with its target. */
#define ERM_MAX_VOLUME_CONSTRAINTS 8
PETSC_EXTERN PetscErrorCode ErmMeshGetVolumeConstraints(ErmMesh, PetscInt *n, PetscInt body[], PetscReal target[]);

/* Boundary wires x(p) (Surface Evolver `boundary N parameters 1`), shared by the meshes derived
   from one another (reference counted). A wire vertex is fixed or slides along its wire. */
typedef struct _p_ErmWires *ErmWires;
typedef PetscErrorCode (*ErmWireFunction)(void *ctx, PetscInt wire, PetscReal p, PetscReal x[3]);
PETSC_EXTERN PetscErrorCode ErmWiresCreate(PetscInt n, ErmWireFunction, void *ctx, PetscErrorCode (*destroy)(void *), ErmWires *);
PETSC_EXTERN PetscErrorCode ErmWiresDestroy(ErmWires *);
PETSC_EXTERN PetscErrorCode ErmWiresGetSize(ErmWires, PetscInt *);
/* The wires as text: 3 n formulas (x1, x2, x3 of each wire, in the parameter p1, as a Surface
   Evolver boundary writes them), which checkpoints and .fe export store; NULL when a wire was made
   from a function alone (it cannot then be saved). */
PETSC_EXTERN PetscErrorCode ErmWiresSetFormulas(ErmWires, const char *const text[]);
PETSC_EXTERN PetscErrorCode ErmWiresGetFormula(ErmWires, PetscInt wire, PetscInt d, const char **text);
/* Wires compiled from such formulas (collective: the same text on every rank). */
PETSC_EXTERN PetscErrorCode ErmWiresCreateFromFormulas(MPI_Comm, PetscInt n, const char *const text[], ErmWires *);
/* x(p) and, if dxdp is not NULL, dx/dp (central difference, relative error ~1e-10). */
PETSC_EXTERN PetscErrorCode ErmWiresEvaluate(ErmWires, PetscInt wire, PetscReal p, PetscReal x[3], PetscReal dxdp[3]);
/* The parameter of the point of the wire nearest y, by Newton from p0 (a local search). */
PETSC_EXTERN PetscErrorCode ErmWiresProject(ErmWires, PetscInt wire, const PetscReal y[3], PetscReal p0, PetscReal *p);
PETSC_EXTERN PetscErrorCode ErmMeshSetWires(ErmMesh, ErmWires); /* takes a reference */
PETSC_EXTERN PetscErrorCode ErmMeshGetWires(ErmMesh, ErmWires *);  /* borrowed; NULL if none */
/* Put every sliding wire vertex back on its wire (nearest point, parameter updated); collective. */
PETSC_EXTERN PetscErrorCode ErmMeshProjectToWires(ErmMesh);

/* ----------------------------------------------------- validation surfaces */
/* One option scheme for all surfaces (-surface_refine, -surface_radius, ...). A real value < 0
   means "not given": each generator then uses its own default, which -surface_view reports. */
typedef struct {
  PetscInt  refine, seed;
  PetscReal radius, minor_radius, length, pitch, jitter;
  PetscBool fix_outer;
} ErmSurfaceParams;
typedef PetscErrorCode (*ErmSurfaceGenerator)(MPI_Comm, const ErmSurfaceParams *, ErmMesh *);
PETSC_EXTERN PetscErrorCode ErmSurfaceRegister(const char[], ErmSurfaceGenerator);
PETSC_EXTERN PetscErrorCode ErmSurfaceRegisterAll(void);
/* Reads -surface NAME and the -surface_* options, builds, jitters, and sets the mesh up. */
PETSC_EXTERN PetscErrorCode ErmSurfaceCreateFromOptions(MPI_Comm, ErmMesh *);
PETSC_EXTERN PetscErrorCode ErmSurfaceCreate(MPI_Comm, const char name[], const ErmSurfaceParams *, ErmMesh *);
PETSC_EXTERN PetscErrorCode ErmSurfaceParamsDefault(ErmSurfaceParams *);
PETSC_EXTERN PetscFunctionList ErmSurfaceList;

/* --------------------------------------------------------------- energy */
/* The discrete Hamiltonian of MODEL.md as a sum of registered terms. Only the terms a scene
   needs are built; the others cost nothing and report energy 0. */
typedef struct _p_ErmEnergy *ErmEnergy;
/* Create makes one of every registered term; SetFromOptions reads each term's options; SetUp
   (called by the first evaluation if not before) builds the terms the mesh needs. */
PETSC_EXTERN PetscErrorCode ErmEnergyCreate(ErmMesh, ErmEnergy *);
PETSC_EXTERN PetscErrorCode ErmEnergySetOptionsPrefix(ErmEnergy, const char[]);
PETSC_EXTERN PetscErrorCode ErmEnergySetFromOptions(ErmEnergy);
PETSC_EXTERN PetscErrorCode ErmEnergySetUp(ErmEnergy);
PETSC_EXTERN PetscErrorCode ErmEnergyDestroy(ErmEnergy *);
PETSC_EXTERN ErmMesh        ErmEnergyGetMesh(ErmEnergy);
/* Move the energy to another mesh (remeshed, refined), keeping every term's settings; the terms
   are rebuilt for it at the next SetUp. The energy holds a reference to its mesh. */
PETSC_EXTERN PetscErrorCode ErmEnergySetMesh(ErmEnergy, ErmMesh);
/* A term's coupling by its MODEL.md name (kappa, kappa_G, mu, gamma, Gamma, pressure, B, Delta,
   ...). Setting one makes the terms decide again at the next SetUp whether they are needed. */
PETSC_EXTERN PetscErrorCode ErmEnergyGetCoefficient(ErmEnergy, const char name[], PetscReal *);
PETSC_EXTERN PetscErrorCode ErmEnergySetCoefficient(ErmEnergy, const char name[], PetscReal);
PETSC_EXTERN PetscErrorCode ErmEnergyView(ErmEnergy, PetscViewer);
/* Energy and gradient at X (global coordinate Vecs, block size 3); G may be NULL. */
PETSC_EXTERN PetscErrorCode ErmEnergyComputeObjectiveGradient(ErmEnergy, Vec X, PetscReal *E, Vec G);
PETSC_EXTERN PetscErrorCode ErmEnergyCreateHessianMatrix(ErmEnergy, Mat *);
PETSC_EXTERN PetscErrorCode ErmEnergyComputeHessian(ErmEnergy, Vec X, Mat H);
/* Colored finite-difference Hessian of the analytic gradient (MatFDColoring), for checking. */
PETSC_EXTERN PetscErrorCode ErmEnergyComputeHessianFD(ErmEnergy, Vec X, Mat H);
/* Per-term energies of the last evaluation, by name ("total", or a name ErmEnergyGetTermNames
   lists: every registered term, in registration order; a term not built reports 0). Collective:
   sets the energy up if it is not. */
PETSC_EXTERN PetscErrorCode ErmEnergyGetTermEnergy(ErmEnergy, const char name[], PetscBool *built, PetscReal *E);
PETSC_EXTERN PetscErrorCode ErmEnergyGetTermNames(ErmEnergy, PetscInt *n, const char *const **names);
/* What an unbounded descent of the term means physically (NULL if the term does not say). */
PETSC_EXTERN PetscErrorCode ErmEnergyGetTermRunaway(ErmEnergy, const char name[], const char **what);
/* Why the last evaluation was infinite (a degenerate face, ...), or "" when it was not. */
PETSC_EXTERN PetscErrorCode ErmEnergyGetBadGeometry(ErmEnergy, char msg[], size_t len);
/* Whether E is invariant under the Moebius maps (bending and gauss alone on a closed surface: no free
   edge, tubule or periodic direction), the discretisation aside: exact under translations, rotations
   and dilation, and up to the discretisation error under the special conformal maps
   (kernels/conformal.h). Collective: sets the energy up. */
PETSC_EXTERN PetscErrorCode ErmEnergyIsMoebiusInvariant(ErmEnergy, PetscBool *);
/* Restrict evaluation to one term (NULL: all built terms); for tests. */
PETSC_EXTERN PetscErrorCode ErmEnergySetOnly(ErmEnergy, const char name[]);

/* ---------------------------------------------------------------- gauge */
/* Allowed directions of each vertex at the current coordinates: X = X0 + B u (DESIGN.md). */
typedef struct _p_ErmGauge *ErmGauge;
PETSC_EXTERN PetscErrorCode ErmGaugeCreate(ErmMesh, ErmGauge *);
/* The same, with each free-edge vertex's conormal column carrying the interior vertices within
   `rings` hops of the edge tangentially (rings 0: ErmGaugeCreate). */
PETSC_EXTERN PetscErrorCode ErmGaugeCreateEdgeFollowing(ErmMesh, PetscInt rings, ErmGauge *);
PETSC_EXTERN PetscErrorCode ErmGaugeDestroy(ErmGauge *);
PETSC_EXTERN PetscErrorCode ErmGaugeGetMatrix(ErmGauge, Mat *);
PETSC_EXTERN PetscErrorCode ErmGaugeCreateReducedVector(ErmGauge, Vec *);
PETSC_EXTERN PetscErrorCode ErmGaugeView(ErmGauge, PetscViewer);
PETSC_EXTERN PetscErrorCode ErmGaugeViewFromOptions(ErmGauge, const char[]);

/* ---------------------------------------------------------------- relaxation */
/* TAO on gauge-reduced coordinates, in cycles (rebase X0 <- X, rebuild B, remesh, refine). */
typedef struct _p_ErmRelax *ErmRelax;
PETSC_EXTERN PetscErrorCode ErmRelaxCreate(ErmEnergy, ErmRelax *);
PETSC_EXTERN PetscErrorCode ErmRelaxSetFromOptions(ErmRelax);
/* Ownership: the relaxation holds a reference to its energy, the energy to its mesh. Remeshing
   and refinement make new meshes and move the energy onto them (ErmEnergySetMesh: the terms keep
   their settings); the caller's mesh is never destroyed, only released by the energy. After
   Solve, ErmRelaxGetMesh gives the relaxed mesh (borrowed: PetscObjectReference it to keep it
   beyond the relaxation and the energy); the energy is the one given to ErmRelaxCreate. */
PETSC_EXTERN PetscErrorCode ErmRelaxSolve(ErmRelax);
PETSC_EXTERN PetscErrorCode ErmRelaxGetMesh(ErmRelax, ErmMesh *);
PETSC_EXTERN PetscErrorCode ErmRelaxGetEnergy(ErmRelax, ErmEnergy *);
/* The fixed-volume constraint the relaxation holds (decided once, in ErmRelaxSetFromOptions, from
   the mesh's target volume and -volume, -volume_fraction, -volume_keep, -volume_free). */
PETSC_EXTERN PetscErrorCode ErmRelaxGetVolumeConstraint(ErmRelax, PetscBool *held, PetscReal *V0);
PETSC_EXTERN PetscErrorCode ErmRelaxDestroy(ErmRelax *);
typedef struct {
  char      tao_type[32], reason[64];
  PetscInt  cycles, level, iterations, nfunc, ngrad, nhess;
  PetscInt  stalled; /* levels left (refined, or ended) by the no-progress rule while TAO had not converged */
  PetscReal energy, gnorm, displacement, pressure, seconds; /* pressure: the volume constraint's multiplier */
} ErmRelaxInfo;
PETSC_EXTERN PetscErrorCode ErmRelaxGetInfo(ErmRelax, ErmRelaxInfo *);
/* One relaxation cycle as it ended (before the remesh or refinement that follows it). goal: the
   |g| at which TAO would have stopped, max(gatol, grtol |E|, gttol |g0|). */
typedef struct {
  PetscInt  cycle, level, vertices, faces, iterations;
  PetscReal energy, gnorm, goal, displacement, seconds;
} ErmRelaxCycleRecord;
/* The cycles of the last ErmRelaxSolve, in order (a restarted run: its own cycles only). */
PETSC_EXTERN PetscErrorCode ErmRelaxGetHistory(ErmRelax, PetscInt *n, const ErmRelaxCycleRecord **);
/* Non-empty when the run stopped because the energy is unbounded below; says which term. */
PETSC_EXTERN PetscErrorCode ErmRelaxGetUnboundedCause(ErmRelax, const char **);
PETSC_EXTERN PetscErrorCode ErmRelaxWasInterrupted(ErmRelax, PetscBool *);
/* How a relaxation ended (docs/relax.md, "Verdicts"). Only CONVERGED is a success: a stationary
   point with a finite energy, reached by a cycle whose solver converged on a settled shape.
   ErmSceneGetExitCode maps each to the program's exit status (README, "Exit codes"). */
typedef enum {
  ERM_RELAX_NOT_RUN,
  ERM_RELAX_CONVERGED,
  ERM_RELAX_NOT_CONVERGED,   /* out of iterations or cycles, a line search that failed, an energy that rose */
  ERM_RELAX_UNBOUNDED_BELOW, /* the energy falls without limit; the detail names the term and direction */
  ERM_RELAX_DEGENERATE_MESH, /* a face collapsed, layers in contact, a non-finite energy; the detail names the element */
  ERM_RELAX_INTERRUPTED      /* SIGINT or SIGTERM */
} ErmRelaxVerdict;
PETSC_EXTERN const char *const ErmRelaxVerdicts[]; /* "not_run", "converged", "not_converged", ... */
/* The verdict and a one-line detail (the last |g|, the direction and term, or the element). */
PETSC_EXTERN PetscErrorCode ErmRelaxGetVerdict(ErmRelax, ErmRelaxVerdict *, const char **detail);
/* The saddle check of a converged end (docs/relax.md, "Saddles"): at the energy's mesh coordinates,
   the number of modes of the reduced Hessian below -threshold, threshold = max(tol, the check's own
   round-off bound), and when there are any the lowest eigenvalue and its mode (3n). The scene sets
   ErmStabilityModeCheck; without a check the relaxation says it did not look. */
typedef PetscErrorCode (*ErmRelaxModeCheck)(ErmEnergy, PetscBool constrained, PetscReal tol, PetscInt *index, PetscReal *threshold, PetscReal *lambda, Vec mode, void *ctx);
PETSC_EXTERN PetscErrorCode ErmRelaxSetModeCheck(ErmRelax, ErmRelaxModeCheck, void *ctx);
/* Whether a saddle at the end is left along its lowest mode (-relax_saddle_escape). */
PETSC_EXTERN PetscErrorCode ErmRelaxSetSaddleEscape(ErmRelax, PetscBool);
/* The signal (SIGINT, SIGTERM) that stopped the last solve, or 0. */
PETSC_EXTERN PetscErrorCode ErmRelaxGetInterruptSignal(ErmRelax, int *);
/* The run state to checkpoint, and the state to resume from (before ErmRelaxSolve). */
PETSC_EXTERN PetscErrorCode ErmRelaxGetState(ErmRelax, ErmRelaxState *);
PETSC_EXTERN PetscErrorCode ErmRelaxSetResumeState(ErmRelax, const ErmRelaxState *);

/* ---- remeshing */
/* Refinement and remeshing between relaxation cycles (docs/remesh.md). Both are collective and
   return a new mesh built through ErmMeshSetUp (so the validator checks it); the input is not
   changed. For now they need the whole mesh on rank 0 (the current layout), and the result is
   again on rank 0 (other ranks hold empty portions). */

/* 1-to-4 refinement: every face split at its edge midpoints (one shared midpoint per edge, keyed
   by its vertices and lattice wrap), free edges and tubule segments split too; a midpoint is fixed
   iff both ends are. V' = V + E + S, F' = 4 F, S' = 2 S. Where the new vertices go:
   ERM_REFINE_MIDPOINT: the chord midpoints (the generators, which project them themselves);
   ERM_REFINE_HERMITE: the midpoint of the cubic Hermite curve through the ends, with tangents in
   the vertex tangent planes (surface edges) or along the curve (free edges, tubules), which puts it
   much closer to the smooth surface or curve (fourth order on curves; on surfaces second order
   with a 7-14x smaller constant) and keeps the refined mesh's discrete curvature close to the
   coarse one's (docs/remesh.md). */
typedef enum { ERM_REFINE_MIDPOINT, ERM_REFINE_HERMITE } ErmRefineRule;
PETSC_EXTERN const char *const ErmRefineRules[];
PETSC_EXTERN PetscErrorCode    ErmMeshRefine(ErmMesh, ErmRefineRule, ErmMesh *refined);

typedef struct {
  PetscBool flip;            /* Delaunay edge flips (-remesh_flip) */
  PetscReal flip_dihedral;   /* no flip across a dihedral angle above this, degrees (-remesh_flip_dihedral) */
  PetscReal split_length;    /* split edges/segments longer than this x mean edge length; 0: off */
  PetscReal collapse_length; /* collapse edges/segments shorter than this x mean edge length; 0: off */
  PetscReal weed_area;       /* collapse the shortest edge of faces below this x mean face area; 0: off */
  PetscInt  smooth;          /* tangential smoothing iterations; 0: off */
  PetscReal smooth_step;     /* fraction of the way to the smoothing target per iteration */
  PetscInt  max_passes;      /* most batches per kind of move */
  PetscBool view;            /* print the statistics (-remesh_view) */
} ErmRemeshParams;

typedef struct {
  PetscInt  flips, flips_blocked; /* applied; non-Delaunay edges left (crease, fixed, existing edge, no gain) */
  PetscInt  splits, collapses;
  PetscInt  refused_topology;     /* moves refused: link condition, pinch, loop/tube too short, invariants */
  PetscInt  refused_geometry;     /* moves refused: a face would fold, a fixed end, a resulting edge too long */
  PetscInt  smoothed;             /* vertices the smoothing moved */
  PetscReal smooth_max_displacement, smooth_rms_displacement;
  PetscReal min_angle_before, min_angle_after; /* degrees */
  PetscReal mean_edge_length;     /* of the input: the unit of the split and collapse lengths */
  PetscInt  nv_before, nv_after, nf_before, nf_after, ns_before, ns_after;
  PetscReal seconds;
} ErmRemeshStats;

PETSC_EXTERN PetscErrorCode ErmRemeshParamsDefault(ErmRemeshParams *);
PETSC_EXTERN PetscErrorCode ErmRemeshSetFromOptions(MPI_Comm, ErmRemeshParams *); /* -remesh_* */
PETSC_EXTERN PetscErrorCode ErmRemeshStatsView(const ErmRemeshStats *, PetscViewer);
/* Flips, then splits, then collapses and weeding, then flips again, then smoothing; the topology
   (Euler characteristic, boundary loops, tubule components and cycles) never changes. params may
   be NULL (defaults); stats may be NULL. */
PETSC_EXTERN PetscErrorCode ErmMeshRemesh(ErmMesh, const ErmRemeshParams *, ErmMesh *out, ErmRemeshStats *);
/* Coarsening to at most target vertices by half-edge collapses (each keeps one end where it was;
   fixed vertices stay, free edges collapse along themselves, the topology never changes), and
   parent[i] (PetscFree it) the input vertex that coarse vertex i is. The prolongation: the fine
   displacement df (3 per vertex) that holds dc at the parents and is harmonic (the mean of its
   neighbours) elsewhere, so a rigid translation prolongates exactly. Whole mesh on rank 0. */
PETSC_EXTERN PetscErrorCode ErmMeshCoarsen(ErmMesh, PetscInt target, ErmMesh *coarse, PetscInt **parent);
PETSC_EXTERN PetscErrorCode ErmMeshProlongDisplacement(ErmMesh fine, PetscInt nc, const PetscInt parent[], const PetscReal dc[], PetscReal df[]);
/* The piecewise-linear prolongation: each fine vertex (not fixed or on a free edge) is carried
   along its normal (averaged over smooth rings of neighbours) onto the coarse mesh at xc (its own faces, searched near the coarse vertex of the
   nearest parent, within reach), and from there with that face's corners' displacements dc to its
   new place in xf (others keep what xf holds). The fine triangles deform like the coarse ones, and
   the fine detail off the coarse surface goes. nmapped: how many vertices it placed. */
PETSC_EXTERN PetscErrorCode ErmMeshProlongMap(ErmMesh fine, PetscInt nc, const PetscInt parent[], ErmMesh coarse, const PetscReal xc[], const PetscReal dc[], PetscReal reach, PetscInt smooth, PetscReal xf[], PetscInt *nmapped);

/* ---------------------------------------------------------------- stability */
/* Lowest eigenpairs of the gauge-reduced Hessian K = B^T H B against the lumped mass
   M = B^T M_l B (K v = lambda M v, lambda in energy per area per squared displacement), with
   the rigid translations (and rotations, conformal maps where they are symmetries) deflated; the inertia certificate (negative-mode count from an LDL^T
   factorisation of K - tau M) and the fluctuation free energy from its determinant.
   docs/stability.md. Options: -stability_nev, -stability_index, -stability_tol, -stability_vtu,
   -stability_csv, -stability_view, and every -eps_* / -st_* (EPSSetFromOptions comes last). */
typedef struct _p_ErmStability *ErmStability;
typedef struct {
  PetscInt  nev, nconv;        /* asked for, computed (eigensolver; 0 with -stability_index) */
  PetscInt  eps_rounds;        /* eigensolver rounds (inertia-checked completeness, docs/stability.md) */
  PetscInt  negative_modes;    /* inertia: eigenvalues below -tolerance */
  PetscInt  marginal_modes;    /* inertia: eigenvalues in [-tolerance, tolerance) */
  PetscInt  deflated_modes;    /* symmetry fields removed (exactly or by constraint): translations, rotations, conformal maps */
  PetscInt  deflated_rotations, deflated_conformal; /* of those, rotations and special conformal maps (Moebius-invariant E) */
  PetscInt  constraints;       /* e.g. fixed volume */
  PetscInt  dof;               /* reduced coordinates m */
  PetscBool stable;            /* no negative and no marginal modes */
  PetscBool certified;         /* the inertia certificate was made (false: verdict says why not) */
  char      verdict[128];      /* "stable", "unstable (n negative modes)", "marginal (n modes within tol)", "uncertified: ..." */
  char      eps_type[32], st_type[32];
  PetscReal tolerance, sigma, rho; /* marginal tolerance, shift used, bound on |lambda| */
  PetscReal rounding;          /* rho of the assembly's rounding errors (0: not sampled; docs/stability.md) */
  PetscReal log_det;           /* ln prod lambda_i over the non-deflated modes (NaN if not all > 0) */
  PetscReal fluctuation_free_energy, fluctuation_free_energy_density; /* kT = 1; NaN if unstable */
  PetscReal seconds, seconds_factor, seconds_eps;
} ErmStabilityInfo;
PETSC_EXTERN PetscErrorCode ErmStabilityCreate(ErmEnergy, ErmStability *);
PETSC_EXTERN PetscErrorCode ErmStabilitySetFromOptions(ErmStability);
/* Restrict to the tangent space of a constraint c(X) = const with gradient dCdX (3n, block size
   3): the spectrum of K + lambda_c B^T (-d2V) B on {(B^T dCdX)^T u = 0}, the Lagrange multiplier
   lambda_c from the least-squares stationarity of the gradient. The constraint is the enclosed
   volume (its Hessian is the mesh volume's); dCdX NULL: computed from the mesh. */
PETSC_EXTERN PetscErrorCode ErmStabilitySetConstraint(ErmStability, Vec dVdX);
PETSC_EXTERN PetscErrorCode ErmStabilitySetIndexOnly(ErmStability, PetscBool);
PETSC_EXTERN PetscErrorCode ErmStabilitySetNev(ErmStability, PetscInt);
/* No "stability:" line from ErmStabilitySolve (for a caller's own check, e.g. the relaxation's saddle check). */
PETSC_EXTERN PetscErrorCode ErmStabilitySetQuiet(ErmStability, PetscBool);
/* At the mesh's current coordinates. */
PETSC_EXTERN PetscErrorCode ErmStabilitySolve(ErmStability);
/* At the mesh's current coordinates, from one LDL^T factorisation: n eigenvalues below -threshold,
   threshold = max(tol, the certificate's marginal tolerance; when n > 0, also its rounding sample
   and a second count). No eigenpairs, no determinant. */
PETSC_EXTERN PetscErrorCode ErmStabilityCountNegative(ErmStability, PetscReal tol, PetscInt *n, PetscReal *threshold);
/* An ErmRelaxModeCheck (ErmRelaxSetModeCheck) from ErmStabilityCountNegative and, when the count is
   positive, the lowest eigenpair. */
PETSC_EXTERN PetscErrorCode ErmStabilityModeCheck(ErmEnergy, PetscBool constrained, PetscReal tol, PetscInt *index, PetscReal *threshold, PetscReal *lambda, Vec mode, void *ctx);
PETSC_EXTERN PetscErrorCode ErmStabilityGetInfo(ErmStability, ErmStabilityInfo *);
/* Computed eigenvalues, ascending, and residual norms |K v - lambda M v|_{M^-1} (|v|_M = 1). */
PETSC_EXTERN PetscErrorCode ErmStabilityGetEigenvalues(ErmStability, PetscInt *n, const PetscReal **lambda, const PetscReal **residual);
/* Mode i as a 3-d displacement per owned vertex (B v, 3 per vertex), M-normalised; X from ErmMeshGetCoordinates layout. */
PETSC_EXTERN PetscErrorCode ErmStabilityGetMode(ErmStability, PetscInt i, Vec X);
PETSC_EXTERN PetscErrorCode ErmStabilityWriteVTU(ErmStability, const char[]);
PETSC_EXTERN PetscErrorCode ErmStabilityWriteCSV(ErmStability, const char[]);
PETSC_EXTERN PetscErrorCode ErmStabilityView(ErmStability, PetscViewer);
PETSC_EXTERN PetscErrorCode ErmStabilityDestroy(ErmStability *);

/* ---------------------------------------------------------------- phases */
/* Initial periodic meshes of the paper's morphologies (docs/phases.md), selected by -phase NAME.
   A generator reads its own lattice options, builds level 0, refines -phase_refine times with
   ErmMeshRefine (projecting new vertices back onto its surface where it has one), and returns the
   topology the morphology must have; ErmPhaseCreate checks the built mesh against it and refuses
   to continue when they differ. Counts are global. */
typedef struct {
  PetscInt chi;        /* Euler characteristic of the sheets (V - E + F over sheet vertices) */
  PetscInt free_edges; /* boundary edges of the sheets */
  PetscInt loops;      /* boundary loops */
  PetscInt segments;   /* tubule segments */
  PetscInt junctions;  /* sheet-edge vertices that tubule segments meet */
} ErmPhaseTopology;
typedef PetscErrorCode (*ErmPhaseGenerator)(MPI_Comm, PetscInt refine, ErmMesh *, ErmPhaseTopology *expected);
PETSC_EXTERN PetscFunctionList ErmPhaseList;
PETSC_EXTERN PetscErrorCode    ErmPhaseRegister(const char[], ErmPhaseGenerator);
PETSC_EXTERN PetscErrorCode    ErmPhaseRegisterAll(void);
/* Builds phase name at the given refinement (its lattice options from the database), checks the
   topology; viewer (may be NULL) gets the parameters and the topology built. */
PETSC_EXTERN PetscErrorCode ErmPhaseCreate(MPI_Comm, const char name[], PetscInt refine, PetscViewer, ErmMesh *);
/* Reads -phase NAME, -phase_refine N, -phase_view. */
PETSC_EXTERN PetscErrorCode ErmPhaseCreateFromOptions(MPI_Comm, ErmMesh *);
PETSC_EXTERN PetscErrorCode ErmPhaseGetTopology(ErmMesh, ErmPhaseTopology *);

/* ---------------------------------------------------------------- physics */
/* Fluctuation renormalisation of the couplings and the analytic flat / sponge free energy
   densities (src/physics/, docs/phase-diagram.md). kT = 1. */
typedef enum { ERM_RENORMALIZE_NONE, ERM_RENORMALIZE_PAPER, ERM_RENORMALIZE_CONSISTENT } ErmRenormalizeMode;
PETSC_EXTERN const char *const ErmRenormalizeModes[];
typedef struct {
  PetscReal kappa, kappa_G, mu, Delta, B;
} ErmCouplings;
typedef struct {
  ErmRenormalizeMode mode;
  PetscBool          active;     /* mode != none and -scale, -cutoff given */
  PetscBool          scale_cell; /* -scale cell: L = the longest periodic cell edge */
  PetscBool          B_dimensionally_inconsistent; /* -renormalize paper */
  PetscReal          cutoff, scale, log_ratio, xi_kappa; /* a, L, ln(L/a), a exp(4 pi kappa0/3) */
  ErmCouplings       bare, renormalized;
  char               note[128];
} ErmRenormalization;
/* kappa~, kappa_G~, mu~, Delta~, B~ at scale L over cut-off a; error when kappa~ <= 0 or L < a. */
PETSC_EXTERN PetscErrorCode ErmRenormalize(MPI_Comm, ErmRenormalizeMode, PetscReal a, PetscReal L, const ErmCouplings *bare, ErmCouplings *out);
/* Reads -renormalize, -cutoff, -scale; the layer is active only when -scale and -cutoff are given. */
PETSC_EXTERN PetscErrorCode ErmRenormalizationSetFromOptions(MPI_Comm, const PetscReal cell[3], const PetscBool periodic[3], const ErmCouplings *bare, ErmRenormalization *);
/* Reads -renormalize, -cutoff, -scale and replaces the energy's couplings kappa, kappa_G, mu,
   Delta, B by their renormalised values (r says which, bare and renormalised). Call it after
   ErmEnergySetFromOptions, once: the energy then holds renormalised couplings. */
PETSC_EXTERN PetscErrorCode ErmEnergyRenormalize(ErmEnergy, ErmRenormalization *r);
typedef struct {
  PetscReal x, f;               /* minimiser (d or lambda) and f there */
  PetscBool at_lower, at_upper; /* the minimum is a bound of the range (runaway / unbinding) */
  char      message[256];       /* why, when at a bound */
} ErmPhaseMinimum;
/* flat: f_FL(d) = [mu + U(d)] / d, U(d) = 4 B [(Delta/d)^12 - (Delta/d)^6] (couplings as given) */
PETSC_EXTERN PetscReal      ErmFlatFreeEnergyDensity(const ErmCouplings *, PetscReal d);
/* closed-form local minimum of f_FL: (Delta/d)^6 = [14 + sqrt(196 - 52 mu/B)] / 52 */
PETSC_EXTERN PetscErrorCode ErmFlatStationary(const ErmCouplings *, PetscBool *exists, PetscReal *d, PetscReal *f);
PETSC_EXTERN PetscErrorCode ErmFlatMinimize(MPI_Comm, const ErmCouplings *, PetscReal dmin, PetscReal dmax, ErmPhaseMinimum *);
/* sponge: f_SP(lambda) = [2.345102884 mu~ lambda^2 - 8 pi kappa_G~ + c] / lambda^3, couplings
   renormalised at scale `scale` (<= 0: at lambda itself) unless mode is none. */
typedef struct {
  ErmRenormalizeMode mode;
  PetscReal          cutoff, scale, c;
  ErmCouplings       bare;
} ErmSpongeModel;
PETSC_EXTERN PetscErrorCode ErmSpongeFreeEnergyDensity(MPI_Comm, const ErmSpongeModel *, PetscReal lambda, PetscReal *f);
PETSC_EXTERN PetscErrorCode ErmSpongeMinimize(MPI_Comm, const ErmSpongeModel *, PetscReal lmin, PetscReal lmax, ErmPhaseMinimum *);
/* Relaxed numeric phases (src/physics/lattice.c): any -phase; the lattice parameter scales the
   generator's cell (flat: d = Lz; nematic: the spacing, x and y; the others all three, l = Lx), relaxed by ErmRelaxSolve at each lattice parameter, the
   lattice parameter optimised by TAO BLMVM (prefix -diagram_) over ln l in [lo, hi] with df/dl from
   the virial (central difference of the energy of the affinely scaled relaxed mesh), and the final
   shape certified by ErmStability. opt: the options database to push (the point's values). */
typedef struct {
  PetscReal lattice, f, dfdl;       /* optimum, f = E/V there, df/dl there; unbounded: where it ran away */
  PetscBool converged;              /* TAO converged */
  PetscBool at_lower, at_upper;     /* the optimum is a bound and f decreases towards it */
  PetscBool stable;                 /* ErmStability: no negative, no marginal modes */
  PetscBool unbounded;              /* a relaxation ended unbounded below (cause says where): no optimum */
  PetscBool stopped;                /* a relaxation ended unbounded, degenerate or in an error (relax_verdict, cause): no optimum */
  PetscBool relax_converged;        /* the last shape relaxation's verdict is ERM_RELAX_CONVERGED */
  ErmRelaxVerdict relax_verdict;    /* the last shape relaxation's verdict (ErmRelaxGetVerdict) */
  int       exit_code;              /* what ermorph would return for that relaxation (ErmExitCode) */
  PetscInt  negative_modes, outer_iterations, evaluations, relax_iterations, nv;
  PetscReal lowest_eigenvalue;      /* PETSC_MAX_REAL when none computed */
  char      tao_reason[64], relax_reason[64], verdict[64], cause[256];
} ErmLatticeResult;
PETSC_EXTERN PetscErrorCode ErmLatticePhaseMinimize(MPI_Comm, PetscOptions opt, const char phase[], PetscReal lo, PetscReal hi, PetscReal start, ErmLatticeResult *);
/* One relaxation at lattice parameter l from the current options: f and the virial df/dl. */
PETSC_EXTERN PetscErrorCode ErmLatticePhaseEvaluate(MPI_Comm, const char phase[], PetscReal l, PetscReal *f, PetscReal *dfdl);
/* -diagram_x a:b:n (x = exp(-gamma)), -diagram_mu a:b:n, -diagram_phases flat,sponge, -diagram_csv,
   -diagram_resume, -diagram_range lo,hi, -diagram_subcomms: one CSV row per point and phase. */
PETSC_EXTERN PetscErrorCode ErmPhaseDiagramRun(MPI_Comm);

/* ---------------------------------------------------------------- scene */
/* One run: parameters, the mesh, the energy terms it needs, and its outputs. */
typedef struct _p_ErmScene *ErmScene;
PETSC_EXTERN PetscErrorCode ErmSceneCreate(MPI_Comm, ErmScene *);
PETSC_EXTERN PetscErrorCode ErmSceneSetFromOptions(ErmScene);
PETSC_EXTERN PetscErrorCode ErmSceneRun(ErmScene);
PETSC_EXTERN PetscErrorCode ErmSceneDestroy(ErmScene *);
PETSC_EXTERN PetscErrorCode ErmSceneGetMesh(ErmScene, ErmMesh *);
/* Borrowed references to the scene's current objects (NULL when the scene has none). */
PETSC_EXTERN PetscErrorCode ErmSceneGetEnergy(ErmScene, ErmEnergy *);
PETSC_EXTERN PetscErrorCode ErmSceneGetRelax(ErmScene, ErmRelax *);
PETSC_EXTERN PetscErrorCode ErmSceneGetStability(ErmScene, ErmStability *);
/* Before ErmSceneSetFromOptions: use this mesh (the scene takes it over) instead of -phase,
   -surface, -mesh_file or -restart. */
PETSC_EXTERN PetscErrorCode ErmSceneSetMesh(ErmScene, ErmMesh);
/* No "energy ..." line and no "wrote ..." lines (sweeps that run many scenes). */
PETSC_EXTERN PetscErrorCode ErmSceneSetQuiet(ErmScene, PetscBool);
/* Exit codes of the ermorph program (README, "Exit codes"); mapped in src/scene/exitcode.c. */
typedef enum {
  ERM_EXIT_SUCCESS       = 0,   /* converged, or the requested evaluation is finite */
  ERM_EXIT_USER          = 1,   /* bad option value, unknown name, bad input file, unwritable output */
  ERM_EXIT_INTERNAL      = 2,   /* a PETSc/MPI/system failure that is not the user's mistake */
  ERM_EXIT_NOT_CONVERGED = 3,   /* out of iterations or cycles */
  ERM_EXIT_UNBOUNDED     = 4,   /* the energy is unbounded below */
  ERM_EXIT_DEGENERATE    = 5,   /* a face collapsed, layers in contact, non-finite energy */
  ERM_EXIT_SIGINT        = 130, /* interrupted by SIGINT (128 + 2) */
  ERM_EXIT_SIGTERM       = 143  /* interrupted by SIGTERM (128 + 15) */
} ErmExitCode;
PETSC_EXTERN ErmExitCode    ErmExitCodeFromError(PetscErrorCode);
PETSC_EXTERN PetscBool      ErmErrorIsUserError(PetscErrorCode);
/* The exit code of a scene that ran to the end: its relaxation's verdict. */
PETSC_EXTERN PetscErrorCode ErmSceneGetExitCode(ErmScene, ErmExitCode *);

/* --------------------------------------------------------------- utilities */
/* The version (CMake project version), and "ermorph X (PETSc a.b.c, SLEPc d.e.f)". */
PETSC_EXTERN const char    *ErmGetVersion(void);
PETSC_EXTERN PetscErrorCode ErmGetVersionString(char buf[], size_t len);
/* A log stage by name, registered on first use (so objects can be created many times). */
PETSC_EXTERN PetscErrorCode ErmLogStageGet(const char name[], PetscLogStage *);
PETSC_EXTERN PetscErrorCode ErmLogEventGet(const char name[], PetscLogEvent *);
/* -xxx_view for any ermorph object, given its view function. */
PETSC_EXTERN PetscErrorCode ErmViewFromOptions(MPI_Comm, const char name[], PetscErrorCode (*)(void *, PetscViewer), void *);
/* Progress lines of long work (src/sys/progress.c): rate-limited on the wall clock, with the same
   remaining-time wording everywhere ("ETA 4 min 05 s", or "ETA unknown" when nothing measured
   supports an estimate). */
typedef struct {
  PetscLogDouble interval, start, last; /* seconds between lines (0: every call; < 0: only forced) */
} ErmProgress;
PETSC_EXTERN PetscErrorCode ErmProgressStart(ErmProgress *, PetscLogDouble interval);
/* Whether a line is due now (always when forced); marks it printed. Local: no communication. */
PETSC_EXTERN PetscErrorCode ErmProgressDue(ErmProgress *, PetscBool force, PetscBool *due);
/* elapsed / done * (total - done); -1 (unknown) when done is 0. */
PETSC_EXTERN PetscLogDouble ErmProgressLinearETA(PetscLogDouble elapsed, PetscInt done, PetscInt total);
PETSC_EXTERN void           ErmProgressFormatDuration(PetscLogDouble seconds, char buf[], size_t len);
PETSC_EXTERN void           ErmProgressFormatETA(PetscLogDouble remaining, char buf[], size_t len);
/* mkdir -p of the folder holding path (0 on success). */
PETSC_EXTERN int ErmMakeParentDirs(const char path[]);
/* Where an output goes: symlinks followed to the real file (collective; refuses a directory). */
typedef enum { ERM_OUTPUT_REGULAR, ERM_OUTPUT_STREAM } ErmOutputKind; /* a regular or new file; a device, FIFO or socket */
PETSC_EXTERN PetscErrorCode ErmOutputResolve(MPI_Comm, const char path[], char real[], size_t len, ErmOutputKind *);
/* Write to `real.tmp.<pid>` then rename over the real file behind path, so a crash never leaves a
   half-written file; a device or pipe is written through (tmp is then ""). */
PETSC_EXTERN PetscErrorCode ErmAtomicFileOpen(MPI_Comm, const char path[], FILE **fp, char tmp[], size_t tmplen);
PETSC_EXTERN PetscErrorCode ErmAtomicFileCommit(MPI_Comm, FILE *fp, const char tmp[], const char path[]);
PETSC_EXTERN PetscErrorCode ErmAtomicFileAbort(MPI_Comm, FILE *fp, const char tmp[]);

#endif
