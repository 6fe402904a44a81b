/* Energy terms as ops tables (like PETSc's TaoCreate_XXX), registered by name. Library only. */
#ifndef ERMORPH_ENERGYIMPL_H
#define ERMORPH_ENERGYIMPL_H

#include <ermorph/private/meshimpl.h>

/* Which vertices a term's Hessian couples, so the matrix is preallocated from topology. */
typedef enum {
  ERM_COUPLING_NONE    = 0,
  ERM_COUPLING_FACE    = 1 << 0, /* vertices sharing a face */
  ERM_COUPLING_STAR    = 1 << 1, /* vertices sharing the star of an interior vertex (2-ring) */
  ERM_COUPLING_SEGMENT = 1 << 2  /* the two ends of a tubule segment */
} ErmCoupling;

typedef struct _p_ErmTerm *ErmTerm;

/* A term is an ops table over its own data (like PETSc's TaoCreate_XXX): its create function fills
   the ops, setfromoptions reads its own options (its couplings keep MODEL.md's names, -kappa, -mu,
   ...; any other option of the term starts with the term's name), needed decides from those options
   and the mesh whether this scene has anything for it to act on, and setup sizes it to the mesh.
   An energy creates one of every registered term; only the needed ones are built (setup, events,
   evaluation). Re-targeting the energy to a new mesh (ErmEnergySetMesh) keeps every term's options
   and calls reset, needed and setup again. The evaluation interface (energy_gradient, hessian, and
   the optional gradient_remote and pattern) takes the mesh and its local coordinates only. */
typedef struct {
  PetscErrorCode (*setfromoptions)(ErmTerm);
  /* Is the term needed by this scene? (from its own options and the mesh) */
  PetscErrorCode (*needed)(ErmTerm, ErmMesh, PetscBool *);
  PetscErrorCode (*setup)(ErmTerm, ErmMesh);
  /* Optional: free what setup sized to the mesh (the energy is being moved to another mesh). */
  PetscErrorCode (*reset)(ErmTerm);
  /* Add the term's energy to *E and its gradient to g (local arrays, 3 per vertex; g may be NULL). */
  PetscErrorCode (*energy_gradient)(ErmTerm, ErmMesh, const PetscReal x[], PetscReal *E, PetscReal g[]);
  /* Optional: add the gradient entries of the last energy_gradient that belong to vertices outside
     the local portion (VecSetValues(G, ..., ADD_VALUES); the caller assembles G). */
  PetscErrorCode (*gradient_remote)(ErmTerm, Vec G);
  /* Add the exact Hessian into H with MatSetValuesBlocked[Local](..., ADD_VALUES). */
  PetscErrorCode (*hessian)(ErmTerm, ErmMesh, const PetscReal x[], Mat H);
  /* Optional: Hessian couplings the topology kinds (ErmCoupling) do not give, at x, as cliques
     (vertices of a clique are mutually coupled): clique c is verts[off[c] .. off[c+1]), global
     vertex numbers (a clique may reach vertices outside the local portion), borrowed until the
     next call. *state identifies the set: equal states mean equal cliques.
     ErmEnergyCreateHessianMatrix preallocates them; ErmEnergyComputeHessian compares the state
     with the one the matrix was made for (see energy.c). */
  PetscErrorCode (*pattern)(ErmTerm, ErmMesh, const PetscReal x[], PetscInt *nclique, const PetscInt **off, const PetscInt **verts, PetscObjectState *state);
  PetscErrorCode (*view)(ErmTerm, PetscViewer);
  PetscErrorCode (*destroy)(ErmTerm);
} ErmTermOps;

/* A named coupling of a term (kappa, mu, ...): what the renormalisation and other terms' defaults
   read and set through ErmEnergyGet/SetCoefficient. */
#define ERM_TERM_MAX_COEFFICIENTS 4
typedef struct {
  const char *name;
  PetscReal  *value; /* in the term's data */
} ErmTermCoefficient;

struct _p_ErmTerm {
  char               name[32];
  MPI_Comm           comm;
  ErmEnergy          energy; /* the energy holding the term (borrowed) */
  const char        *prefix; /* the energy's options prefix (borrowed; may be NULL) */
  ErmTermOps         ops;
  void              *data;
  ErmTermCoefficient coef[ERM_TERM_MAX_COEFFICIENTS];
  PetscInt           ncoef;
  /* What an unbounded descent of this term means, for the relaxation's message (may be NULL). */
  const char   *runaway;
  PetscBool     built;    /* needed by the current mesh and set up */
  PetscBool     warned;   /* parameter warnings are printed once per term */
  PetscInt      geometry; /* ErmGeometryQuantity bits the term reads from the cache */
  PetscInt      coupling; /* ErmCoupling bits */
  PetscBool     hessian_blocks; /* the Hessian goes only through ErmMatAdd*Block(s), so a direct assembly may zero rows at their first values */
  PetscReal     energy_value; /* from the last evaluation */
  PetscLogEvent event_energy, event_hessian;
  /* static Hessian cliques (ErmTermSetCliques), global vertex numbers */
  PetscInt        *clq_off, *clq_v, nclq;
  PetscObjectState clq_state;
  /* A term that meets bad geometry (a degenerate face, a vertex on top of a layer) returns an
     infinite energy and says where and why here, so callers can report or back off. */
  char bad[256];
};

typedef PetscErrorCode (*ErmTermCreateFn)(ErmTerm);
PETSC_INTERN PetscErrorCode ErmTermRegister(const char[], ErmTermCreateFn);
/* Make a coupling of the term visible by name (value points into the term's data). */
PETSC_INTERN PetscErrorCode ErmTermAddCoefficient(ErmTerm, const char name[], PetscReal *value);
/* If cond, warn (fmt with one %g for value), once per term: a relaxation moves its energy to a
   new mesh after every remesh, and the warning is about the options, not the mesh. */
PETSC_INTERN PetscErrorCode ErmTermWarn(ErmTerm, PetscBool cond, const char fmt[], PetscReal value);
/* A term whose data is one coupling (mu, gamma, ...), default 0: allocate it as t->data, make it
   visible by name, and say what its unbounded descent means (runaway may be NULL). */
PETSC_INTERN PetscErrorCode ErmTermCreateCoupling(ErmTerm, const char name[], const char runaway[]);
/* For such a term: needed when its coupling is nonzero and the mesh has count > 0 elements it acts
   on; warn (negative: fmt with one %g for the coupling) once when the coupling is negative. */
PETSC_INTERN PetscErrorCode ErmTermNeededCoupling(ErmTerm, PetscInt count, const char negative[], PetscBool *needed);
/* A term's options block with one real option (its coupling), checked finite. */
PETSC_INTERN PetscErrorCode ErmTermOptionsReal(ErmTerm, const char title[], const char opt[], const char help[], PetscReal *value);
/* Couplings from the topology that no ErmCoupling kind gives (e.g. a vertex and both its
   neighbours along a curve): n cliques of local vertices, clique c = local[off[c] .. off[c+1]).
   Call from setup; makes ops.pattern return them. Freed when the term is rebuilt. */
PETSC_INTERN PetscErrorCode ErmTermSetCliques(ErmTerm, ErmMesh, PetscInt n, const PetscInt off[], const PetscInt local[]);
/* Error unless v is finite (opt: the option's name). The energy frees t->data after ops.destroy. */
PETSC_INTERN PetscErrorCode ErmTermCheckFinite(ErmTerm, const char opt[], PetscReal v);

/* The term constructors, one file each under src/energy/, listed once in energyterms.h. */
#define ERM_TERM(name, Name) PETSC_INTERN PetscErrorCode ErmTermCreate_##Name(ErmTerm);
#include <ermorph/private/energyterms.h>
#undef ERM_TERM

/* The energy: one of every registered term, in registration order (built or not). */
typedef struct _n_ErmHessAsm *ErmHessAsm; /* preassembled Hessian rows (hessasm.h) */

struct _p_ErmEnergy {
  PETSCHEADER(ErmObjectOps);
  ErmMesh      mesh; /* referenced */
  PetscInt     nterms;
  ErmTerm     *terms;
  const char **names; /* the terms' names, for ErmEnergyGetTermNames */
  PetscInt     only;  /* -1: all; otherwise the index of the one term evaluated */
  PetscBool    setupcalled;
  PetscReal    total;
  Vec          Gl;   /* local gradient (owned + ghosts) on distributed meshes */
  ErmHessAsm   hasm; /* made at the first Hessian after each set-up */
};

/* Term i is built and not excluded by ErmEnergySetOnly. */
PETSC_INTERN PetscBool      ErmEnergyActive(ErmEnergy, PetscInt i);
/* mu when bending and tension are both evaluated, else 0: then bending's face passes carry
   tension's gradient and Hessian (mu g_f, mu H_f of the owned faces) and tension adds only its
   energy, so the faces are visited once (src/energy/bending.c). */
PETSC_INTERN PetscReal      ErmEnergyFusedTension(ErmEnergy);
PETSC_INTERN PetscErrorCode ErmTermRegisterDestroy(void);

/* Add a dense block Hessian over n local vertices (3n x 3n row-major) to H. */
/* B^T H B is formed with MatPtAP, which PETSc 3.18 has for AIJ only: a clear error for others */
PETSC_INTERN PetscErrorCode ErmHessianRequireAIJ(Mat H, const char consumer[]);
PETSC_INTERN PetscErrorCode ErmMatAddBlocks(Mat H, PetscInt n, const PetscInt verts[], const PetscReal vals[]);
/* The same for the symmetric 9 x 9 block of local face f (row-major, entry e at vals[e stride];
   only its upper block triangle is read), and for the star of an owned vertex (star[0], then
   ErmMeshVertexRing's order), at positions found once per topology; a star block is symmetric and
   given by its upper block triangle, row stride ld (the rest is overwritten). */
PETSC_INTERN PetscErrorCode ErmMatAddFaceBlock(Mat H, ErmMesh, PetscInt f, PetscInt stride, const PetscReal vals[]);
PETSC_INTERN PetscErrorCode ErmMatAddStarBlock(Mat H, PetscInt n, const PetscInt star[], PetscInt ld, PetscReal vals[]);

/* coef * segment length, for the line and tubule terms (src/energy/length.c). ErmLengthAdd
   returns false for a zero-length segment, whose gradient does not exist. */
PETSC_INTERN PetscBool      ErmLengthAdd(PetscReal coef, const PetscReal q[2][3], const PetscInt v[2], PetscReal *E, PetscReal grad[]);
PETSC_INTERN PetscErrorCode ErmLengthAddHessian(PetscReal coef, const PetscReal q[2][3], const PetscInt v[2], Mat H);

#endif
