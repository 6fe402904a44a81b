/* The phase-diagram sweep's internals (src/physics/): mesh runs, the paper protocol, the CSV. Library only. */
#ifndef ERMORPH_PHYSICSIMPL_H
#define ERMORPH_PHYSICSIMPL_H
#include <ermorph.h>

/* One -phase mesh through an ErmScene (src/physics/lattice.c): the generator's mesh from the current
   options (start NULL) or start (taken over), relaxed (relax) and certified by the Hessian
   (certify: of the relaxed shape; of the start when the relaxation ran away). */
typedef struct {
  PetscReal E0, E, V, L[3];             /* energy of the start and of the end; the cell */
  PetscBool finite;                     /* the end energy is finite */
  PetscBool converged, unbounded;       /* the relaxation's verdict (ErmRelaxGetVerdict) is converged; unbounded below */
  ErmRelaxVerdict relax_verdict;        /* ERM_RELAX_NOT_RUN without a relaxation or when it raised an error */
  int             exit_code;            /* what the program would return for this run (ErmSceneGetExitCode; ErmExitCodeFromError) */
  PetscBool failed;                     /* the relaxation raised an error (cause says which); E0 stays valid */
  PetscBool certified, certified_start; /* a certificate was computed; of the start shape */
  PetscBool stable;
  PetscInt  negative_modes, iterations, nv;
  PetscReal lowest_eigenvalue; /* PETSC_MAX_REAL when none */
  char      reason[64], cause[256], verdict[64];
} ErmMeshRun;
PETSC_INTERN PetscErrorCode ErmPhaseMeshRun(MPI_Comm, PetscOptions opt, ErmMesh start, PetscBool relax, PetscBool certify, ErmMeshRun *, ErmMesh *relaxed);
/* The CSV name of a phase's lattice parameter (d, lambda, s, Lx). */
PETSC_INTERN PetscErrorCode ErmLatticeName(const char phase[], const char **name);

/* ---- the paper's protocol (src/physics/paper.c) */
typedef struct {
  ErmCouplings bare;
  PetscReal    Gamma;     /* -tubule_gamma when set, else 2 gamma */
  PetscBool    Gamma_set;
  PetscReal    a, scale;  /* cut-off and renormalisation scale, units of xi_kappa */
  PetscReal    alpha, droplet_spacing, nematic_spacing, cell;
  PetscReal    sponge_c, droplet_entropy, junction_entropy, y_patch, saddle_patch;
  PetscInt     relax_cycles;
  PetscBool    certify;
} ErmPaperModel;
typedef struct {
  ErmCouplings c;       /* the point's couplings (renormalised) */
  PetscBool    defined; /* the phase exists here (f below is its f; yjunction and saddle: f from the mesh) */
  PetscReal    f, lattice, mesh[2];
  char         status[48];
} ErmPaperValue;
PETSC_INTERN PetscErrorCode ErmPaperModelSetFromOptions(MPI_Comm, ErmPaperModel *);
PETSC_INTERN PetscErrorCode ErmPaperCouplings(MPI_Comm, const ErmPaperModel *, PetscReal mu, ErmCouplings *, PetscBool *has_xi_l);
PETSC_INTERN PetscErrorCode ErmPaperAnalytic(MPI_Comm, const ErmPaperModel *, const char phase[], PetscReal mu, PetscReal gamma, ErmPaperValue *);
PETSC_INTERN PetscErrorCode ErmPaperMeshOptions(const ErmPaperModel *, const char phase[], PetscReal gamma, const ErmPaperValue *, PetscOptions, PetscBool *has);
PETSC_INTERN PetscReal      ErmPaperJunctionEntropy(const ErmPaperModel *, const char phase[]);

/* ---- the sweep (src/physics/diagram.c, lines.c, csv.c) */
typedef enum { ERM_PROTOCOL_PAPER, ERM_PROTOCOL_RELAXED, ERM_PROTOCOL_ANALYTIC } ErmDiagramProtocol;
PETSC_INTERN const char *const ErmDiagramProtocols[];
typedef struct {
  PetscReal f, lattice, lowest;
  PetscInt  negative_modes, iterations;
  PetscBool stable, eligible; /* eligible: may win the point (paper: any finite f; else a certified minimum) */
  char      lattice_name[16], status[48], mesh[32];
  char      relax_verdict[24]; /* ErmRelaxVerdicts[] of the row's mesh relaxation, "none" without one */
  PetscInt  exit_code;         /* ermorph's exit code for that relaxation (README), -1 without one */
} ErmDiagramRow;
typedef struct {
  MPI_Comm           comm, child; /* all ranks; this rank's PetscSubcomm colour */
  PetscInt           color, ncolors;
  ErmDiagramProtocol protocol;
  PetscInt           nphase, refine;
  char              *phases[8];
  char               csv[PETSC_MAX_PATH_LEN], lines[PETSC_MAX_PATH_LEN];
  PetscReal          line_tol;
  PetscReal          range[2], lrange[2];
  ErmCouplings       bare;
  ErmRenormalization r;
  ErmSpongeModel     sm;
  ErmPaperModel      paper;
} ErmDiagram;
/* One phase at one point. start: the previous mu's lattice optimum (relaxed protocol warm start), 0: none. */
PETSC_INTERN PetscErrorCode ErmDiagramEvaluate(ErmDiagram *, const char phase[], PetscReal x, PetscReal mu, PetscBool certify, PetscReal start, ErmDiagramRow *);
PETSC_INTERN PetscErrorCode ErmDiagramLines(ErmDiagram *);
/* CSV text helpers: a real in %.17g or empty when not finite; field i of a row */
PETSC_INTERN const char    *ErmCSVReal(char buf[], size_t len, PetscReal x);
PETSC_INTERN PetscBool      ErmCSVField(const char row[], int i, PetscReal *v);
PETSC_INTERN PetscBool      ErmCSVFieldText(const char row[], int i, char out[], size_t len);
PETSC_INTERN PetscErrorCode ErmCSVReadRows(const char path[], PetscInt *nrows, char ***rows);
PETSC_INTERN PetscErrorCode ErmCSVAppend(MPI_Comm, const char path[], const char row[]);
PETSC_INTERN PetscErrorCode ErmCSVFreeRows(PetscInt nrows, char ***rows);
#endif
