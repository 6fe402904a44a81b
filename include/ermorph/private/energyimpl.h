/* Energy terms as ops tables (like PETSc's TaoCreate_XXX), registered by name. Library only. */
#ifndef ERMORPH_ENERGYIMPL_H
#define ERMORPH_ENERGYIMPL_H

#include <ermorph/private/meshimpl.h>

/* The physical parameters of MODEL.md, read once in one options block (ErmEnergySetFromOptions). */
typedef struct {
  PetscReal kappa, kappa_G, mu, gamma, Gamma, pressure;
  PetscReal B, Delta, cutoff; /* self-avoidance */
  PetscInt  exclude;          /* self-avoidance: neighbourhood rings excluded */
} ErmParams;

/* Which vertices a term's Hessian couples, so the matrix is preallocated from topology. */
typedef enum {
  ERM_COUPLING_NONE    = 0,
  ERM_COUPLING_FACE    = 1 << 0, /* vertices sharing a face */
  ERM_COUPLING_STAR    = 1 << 1, /* vertices sharing the star of an interior vertex (2-ring) */
  ERM_COUPLING_SEGMENT = 1 << 2  /* the two ends of a tubule segment */
} ErmCoupling;

typedef struct _p_ErmTerm *ErmTerm;

typedef struct {
  /* Is the term needed by this scene? (non-zero coefficient and something to act on) */
  PetscErrorCode (*needed)(ErmTerm, ErmMesh, PetscBool *);
  PetscErrorCode (*setup)(ErmTerm, ErmMesh);
  /* Add the term's energy to *E and its gradient to g (local arrays, 3 per vertex; g may be NULL). */
  PetscErrorCode (*energy_gradient)(ErmTerm, ErmMesh, const PetscReal x[], PetscReal *E, PetscReal g[]);
  /* Optional: add the gradient entries of the last energy_gradient that belong to vertices outside
     the local portion (VecSetValues(G, ..., ADD_VALUES); the caller assembles G). */
  PetscErrorCode (*gradient_remote)(ErmTerm, Vec G);
  /* Add the exact Hessian into H with MatSetValuesBlocked[Local](..., ADD_VALUES). */
  PetscErrorCode (*hessian)(ErmTerm, ErmMesh, const PetscReal x[], Mat H);
  /* Optional: Hessian couplings the topology does not give (self-avoidance contacts) at x, as
     cliques (vertices of a clique are mutually coupled): clique c is verts[off[c] .. off[c+1]),
     global vertex numbers (a clique may reach vertices outside the local portion), borrowed until
     the next call. *state identifies the set: equal states
     mean equal cliques. ErmEnergyCreateHessianMatrix preallocates them; ErmEnergyComputeHessian
     compares the state with the one the matrix was made for (see energy.c). */
  PetscErrorCode (*pattern)(ErmTerm, ErmMesh, const PetscReal x[], PetscInt *nclique, const PetscInt **off, const PetscInt **verts, PetscObjectState *state);
  PetscErrorCode (*view)(ErmTerm, PetscViewer);
  PetscErrorCode (*destroy)(ErmTerm);
} ErmTermOps;

struct _p_ErmTerm {
  char             name[32];
  ErmTermOps       ops;
  const ErmParams *params;
  void            *data;
  PetscInt         geometry; /* ErmGeometryQuantity bits the term reads from the cache */
  PetscInt         coupling; /* ErmCoupling bits */
  PetscReal        energy;   /* from the last evaluation */
  PetscLogEvent    event_energy, event_hessian;
  /* A term that meets bad geometry (a degenerate face, a vertex on top of a layer) returns an
     infinite energy and says where and why here, so callers can report or back off. */
  char bad[256];
};

typedef PetscErrorCode (*ErmTermCreateFn)(ErmTerm);
PETSC_INTERN PetscErrorCode ErmTermRegister(const char[], ErmTermCreateFn);

/* The term constructors, one file each under src/energy/. */
PETSC_INTERN PetscErrorCode ErmTermCreate_Bending(ErmTerm);
PETSC_INTERN PetscErrorCode ErmTermCreate_Gauss(ErmTerm);
PETSC_INTERN PetscErrorCode ErmTermCreate_Tension(ErmTerm);
PETSC_INTERN PetscErrorCode ErmTermCreate_Line(ErmTerm);
PETSC_INTERN PetscErrorCode ErmTermCreate_Tubule(ErmTerm);
PETSC_INTERN PetscErrorCode ErmTermCreate_Pressure(ErmTerm);
PETSC_INTERN PetscErrorCode ErmTermCreate_Selfavoid(ErmTerm);

/* Add a dense block Hessian over n local vertices (3n x 3n row-major) to H. */
PETSC_INTERN PetscErrorCode ErmMatAddBlocks(Mat H, PetscInt n, const PetscInt verts[], const PetscReal vals[]);

/* coef * segment length, for the line and tubule terms (src/energy/length.c). ErmLengthAdd
   returns false for a zero-length segment, whose gradient does not exist. */
PETSC_INTERN PetscBool      ErmLengthAdd(PetscReal coef, const PetscReal q[2][3], const PetscInt v[2], PetscReal *E, PetscReal grad[]);
PETSC_INTERN PetscErrorCode ErmLengthAddHessian(PetscReal coef, const PetscReal q[2][3], const PetscInt v[2], Mat H);

#endif
