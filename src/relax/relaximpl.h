/* The layout of ErmRelax and the functions its files share (src/relax only). */
#ifndef ERMORPH_SRC_RELAXIMPL_H
#define ERMORPH_SRC_RELAXIMPL_H

#include <ermorph/private/energyimpl.h>
#include "volume_constraint.h"
#include <petsctao.h>
#include <signal.h>

#define ERM_RELAX_STALL_MAX 16 /* the longest -relax_newton_stall window, plus one */
#define ERM_RELAX_MAX_PINS  9  /* translations, rotations and special conformal maps (pin.c) */
#define ERM_RELAX_MOEBIUS_PIN_MIN 250 /* vertices from which a Moebius-invariant E is pinned from the first cycle (pin.c) */

/* Initial Hessian of lmvm/blmvm: PETSc's own (a diagonal Broyden update from the identity), or the
   diagonal of the reduced Hessian at the cycle start (docs/relax.md, "TAO types") */
typedef enum { ERM_LMVM_H0_PETSC,
               ERM_LMVM_H0_DIAGONAL } ErmLMVMH0;

/* What a user watching a long run sees (src/relax/watch.c, docs/relax.md "Watching a run"): a line
   per cycle with the chain's remaining time, rate-limited lines inside a TAO solve
   (-relax_progress_interval), the cycle history for the summary, and -vtu_series DIR. */
typedef struct {
  PetscBool            quiet;    /* -relax_quiet: no lines */
  PetscReal            interval; /* -relax_progress_interval: seconds between lines inside a solve */
  char                 series_dir[PETSC_MAX_PATH_LEN];
  ErmVTUSeries         series;
  PetscBool            series_stale; /* the mesh changed since the last dataset of the series */
  ErmProgress          progress;
  PetscLogDouble       t_cycle, t_level;             /* starts of the current cycle and level */
  PetscInt             level, refine_levels;         /* the current level and the chain's last */
  PetscInt             nv, ne, nf, ns;               /* the current level's counts at its start */
  PetscReal            cost;                         /* seconds per vertex of the last finished level (< 0: none yet) */
  PetscReal            gnorm0, goal;                 /* the cycle's first |g| and TAO's |g| goal */
  PetscInt             n, alloc;
  ErmRelaxCycleRecord *history;
} ErmRelaxWatch;
/* Newton's preconditioner at fixed volume (newton_pc.c): the inner factorisation restricted to the
   constraints' tangent space */
typedef struct {
  PC        shell, inner;
  Vec       C[ERM_MAX_VOLUME_CONSTRAINTS], Y[ERM_MAX_VOLUME_CONSTRAINTS]; /* B^T dV_i and Kpre^-1 of it */
  PetscReal S[ERM_MAX_VOLUME_CONSTRAINTS * ERM_MAX_VOLUME_CONSTRAINTS];  /* C^T Kpre^-1 C */
  Vec       T[3], YT[3];                                               /* deflated translations B^T e_d and Kpre^-1 of them */
  PetscInt  m;                                                           /* how many (0: none deflated) */
  PetscReal Sa[(ERM_MAX_VOLUME_CONSTRAINTS + 3) * (ERM_MAX_VOLUME_CONSTRAINTS + 3)]; /* D [T C]^T Kpre^-1 [T C] D */
  PetscReal Ds[ERM_MAX_VOLUME_CONSTRAINTS + 3];                          /* D: 1 / sqrt|diagonal| */
  PetscBool ok;                                                          /* the restriction is applied */
  PetscBool psd;                                                         /* and the inertia says it is semidefinite */
  PetscBool indefinite;                                                  /* a solve met negative curvature with it */
  PetscBool S_valid;                                                     /* S is that of the current factorisation */
  PetscBool along_T; /* the solve's first r^T z was 0 with the translations deflated: the gradient lies along them */
  PetscReal rz, rz0;                                                     /* r^T z of the last apply (0 where z was zeroed), of the solve's first */
  PetscReal trace; /* of Kpre as ErmRelaxFormHessian made it: NLS shifts it after an indefinite solve (MatShift), which the trace then shows */
} ErmNewtonPC;

/* -relax_multilevel (multilevel.c) */
typedef enum { ERM_RELAX_MULTILEVEL_AUTO, ERM_RELAX_MULTILEVEL_ON, ERM_RELAX_MULTILEVEL_OFF } ErmRelaxMultilevel;
PETSC_INTERN const char *const ErmRelaxMultilevelModes[];

struct _p_ErmRelax {
  PETSCHEADER(ErmObjectOps);
  ErmMesh          mesh;   /* the energy's current mesh (the energy holds the reference) */
  ErmEnergy        energy; /* referenced */
  ErmGauge         gauge;
  Mat              B, H, Hr, H0; /* H0: the lmvm/blmvm initial Hessian */
  PetscObjectState Hr_nzstate;   /* nonzero state of H when Hr's symbolic product was formed */
  Vec              X0, X, G;
  Tao              tao;

  /* options */
  PetscInt        cycle_its, max_cycles, refine_levels, edge_rings;
  ErmRefineRule   refine_rule;
  PetscReal       refine_tol, energy_tol, unbounded_factor;
  PetscBool       quiet, remesh;
  ErmLMVMH0       lmvm_h0; /* the initial Hessian of lmvm/blmvm */
  ErmRemeshParams remesh_params;

  /* fixed-volume constraints: X(u) = X0 + B u + W s(u) with V_i(X(u)) = target_i exactly */
  PetscBool           ls_fallback; /* the More-Thuente line search failed once: Armijo from then on */
  PetscBool           vconstrained;
  PetscBool           voption; /* the constraint is -volume/-volume_fraction/-volume_keep (V0), not the mesh's */
  PetscReal           V0;      /* target of the option */
  ErmVolumeConstraint vc;      /* the constraints, their directions and multipliers (the pressures) */
  Mat                 Kshell;  /* exact constrained reduced Hessian (PB)^T (H - sum lambda_i HV_i) (PB) */
  ErmNewtonPC         npc;
  Vec                 u_eval;     /* the u of the last evaluation of f, whose X, dV and lambda FormHessian reuses */
  PetscBool           eval_valid; /* X, G and the constraints' state are those of u_eval */
  PetscBool           tangent_pc; /* -relax_newton_tangent_pc */
  PetscBool           deflate_translations; /* -relax_newton_deflate_translations */

  /* state */
  PetscReal       E0, scale; /* energy at the start and its scale, for the unbounded test */
  PetscReal       area0;     /* area at the start: a surface that shrinks to a point is degenerate */
  PetscReal       f_first;   /* f(u = 0) of the current cycle (NaN before its first iterate) */
  char            unbounded[512];
  PetscReal       rise_tol;      /* a remesh or cycle may raise E by at most this x the energy scale */
  PetscReal       quality_angle; /* degrees: a smaller corner angle makes the mesh be regularised */
  PetscReal       sliver_angle;  /* degrees: a cycle that makes a corner this small stops */
  PetscReal       remesh_growth; /* a remesh may raise the vertex count to at most this x the level's */
  PetscBool       remesh_shrink; /* a remesh may lower the vertex count below nv_level */
  PetscInt        nv_level;      /* vertices when the current refinement level began */
  ErmRemeshParams regularise;    /* flips and smoothing only: the vertex count stays */
  PetscInt        refine_smooth; /* smoothing iterations of each refined mesh */
  Vec             Xw;            /* work: the current iterate X0 + B u, for the quality watch */
  PetscReal       angle0;        /* radians: the smallest corner angle at the cycle start */
  PetscReal       sliver_barrier; /* radians: trial points with a smaller corner are rejected (0: none) */
  PetscReal      *fn0;            /* the owned faces' normals at X0 while the barrier is on: a trial point that turns one by more than 90 degrees (a fold) is rejected too */
  PetscBool       sliver_armed;   /* the sliver watch has stopped a cycle of this run: the barrier is on */
  PetscBool       sliver_closed;  /* no bending, free edges or tubules: the barrier is on from the start for Newton */
  PetscBool       poor;          /* the cycle was stopped because the mesh quality fell */
  PetscBool       vlost;         /* the volume constraint could not be met at the end of the cycle */
  PetscReal       volume_step;   /* mean edge lengths: the most a cycle's volume target moves a vertex (0: no limit; PETSC_DETERMINE: 0.5 on open bodies) */
  PetscBool       vpartial;      /* this cycle's volume target is a step towards the target */
  PetscBool       vrefine;       /* the level is not the last: one that cannot hold its volume is refined (cycle.c) */
  PetscInt        vfold0;        /* folds at X0 when a fold on the way to the volume target refines the level, else -1 */
  PetscBool       vunholdable;   /* the cycle folded faces onto each other on the way to the volume target: refine */
  PetscBool       stale;         /* the cycle was stopped because it moved too far on one gauge */
  PetscBool       newton_stalled; /* it was stopped because Newton's full steps stalled (-relax_newton_stall) */
  ErmMesh         pending;       /* the mesh before a remesh that raised E past the tolerance, until the next cycle judges it */
  PetscInt        pending_cycle; /* the cycle that remesh followed */
  PetscReal       pending_E[3];  /* E before and after that remesh, and the limit the next cycle must meet */
  PetscBool       unwatched;     /* a regularisation was discarded: no sliver stop until the mesh changes */
  PetscReal       stale_move;    /* that distance, in mean edge lengths (0: no limit; PETSC_DETERMINE: stale_limit decides) */
  PetscReal       stale_limit;   /* the distance this solve uses */
  PetscInt        newton_stall;  /* -relax_newton_stall: end a Newton cycle after this many stalled full steps (PETSC_DETERMINE: solve.c decides) */
  PetscInt        stall_window;  /* the steps this solve uses */
  PetscInt        stall_steps;   /* full steps in a row so far */
  PetscReal       stall_g[ERM_RELAX_STALL_MAX]; /* |g| of the last iterates, by iteration modulo the size */
  PetscReal       stall_f[ERM_RELAX_STALL_MAX]; /* and their energies */
  PetscReal       hmean;         /* mean edge length at the cycle start */
  PetscBool       unbounded_probe; /* after a converged end with mu < 0 and no self-avoidance: measure E along a fold (probe.c) */
  PetscBool       saddle_escape; /* certify a converged end by its inertia and leave a saddle along its lowest mode */
  PetscReal       saddle_tol;    /* negative: below -max(certificate tolerance, this x Escale / (area size^2)) */
  PetscInt        saddle_max, saddle_max_size, escapes;
  PetscInt        saddle_index; /* negative modes of the converged end that were not escaped */
  ErmRelaxModeCheck modecheck;  /* the count and lowest mode (ErmRelaxSetModeCheck) */
  void             *modecheck_ctx;
  char            saddle[160];  /* what the check found, for the verdict */
  PetscBool       pin_translations; /* pin the gauge's translation-like directions (pin.c) */
  PetscBool       pin_moebius;      /* and the rotations of one body in open space, and where E is Moebius invariant its special conformal maps */
  PetscInt        npin, pin[ERM_RELAX_MAX_PINS]; /* the pinned reduced coordinates of this cycle's gauge */
  PetscInt        npin_moebius;                  /* of which the last hold rotations and special conformal maps */
  PetscInt        pin_row[ERM_RELAX_MAX_PINS];   /* their vertices' first rows of X */
  PetscReal       pin_normal[ERM_RELAX_MAX_PINS][3]; /* and normals */
  PetscInt        ntrans;           /* rigid translations nothing fixes (no fixed vertex or wire) and no pin holds, else 0 */
  PetscBool       pins_active;      /* a cycle ran out of iterations: pin from the next one on */
  PetscReal       level_tol;    /* an intermediate level stops at this x the |g| its refinement made */
  PetscReal       level_g0;     /* that |g| (< 0: the level's first TAO iteration measures it; 0: full tolerance) */
  PetscReal       level_gatol;  /* the level's gradient tolerance from it (0: TAO's own) */
  PetscReal       newton_lag;    /* -relax_newton_lag: keep the Hessian when |g| fell below this x its value at the last Hessian */
  PetscReal       g_hess;        /* |g| at the last Hessian request of the cycle (0: none yet) */
  ErmRelaxVerdict verdict;
  char            detail[512];
  ErmRelaxInfo    info;
  PetscReal       E_level;    /* the energy the last refinement started from */
  PetscBool       has_resume; /* continue a checkpointed run from resume (ErmRelaxSetResumeState) */
  ErmRelaxState   resume;
  PetscLogStage   stage;
  PetscReal      *Eterm0; /* per term, at the start of ErmRelaxSolve (freed when it returns) */
  ErmRelaxWatch   watch;   /* progress lines, cycle history, -vtu_series (watch.c) */
  ErmRelaxMultilevel multilevel;      /* -relax_multilevel */
  PetscInt           ml_min_vertices; /* -relax_multilevel_min_vertices (PETSC_DETERMINE: by the energy) */
  PetscInt           ml_min;          /* the coarsest level's vertices this solve uses */
  PetscInt           ml_levels;       /* coarse levels the start relaxed (0: none) */
  PetscBool          nested;          /* a coarse level of that start: no verdict line */
};

typedef struct {
  ErmRelax   r;
  PetscReal *Eterm0; /* per term (ErmEnergyGetTermNames order), at the start */
} ErmRelaxMonitorCtx;

/* the signal that interrupted the run (0: none), set by the handler ErmRelaxSolve installs */
PETSC_INTERN volatile sig_atomic_t ErmRelaxInterrupted;
static inline const char *ErmRelaxSignalName(int sig)
{
  return sig == SIGTERM ? "SIGTERM" : sig == SIGUSR1 ? "SIGUSR1" : "SIGINT";
}

/* relax.c: what is sized to the current mesh */
PETSC_INTERN PetscErrorCode ErmRelaxResetMesh(ErmRelax);
PETSC_INTERN PetscErrorCode ErmRelaxSetUpMesh(ErmRelax);
/* The volume constraints' bodies (-1: the whole surface) and targets: the option's, or the mesh's */
PETSC_INTERN PetscErrorCode ErmRelaxVolumeTargets(ErmRelax, PetscInt *k, PetscInt body[], PetscReal target[]);

/* reduced.c: f(u) = E(X0 + B u), its gradient and Hessian for TAO, and the solver defaults */
PETSC_INTERN PetscErrorCode ErmRelaxFormFunctionGradient(Tao, Vec, PetscReal *, Vec, void *);
PETSC_INTERN PetscErrorCode ErmRelaxConstrainedHessianMult(Mat, Vec, Vec);
PETSC_INTERN PetscErrorCode ErmRelaxFormHessian(Tao, Vec, Mat, Mat, void *);
PETSC_INTERN PetscErrorCode ErmRelaxCreateReducedHessian(ErmRelax, Vec);
PETSC_INTERN PetscBool      ErmTaoTypeUsesHessian(const char *);
PETSC_INTERN PetscBool      ErmTaoTypeIsLMVM(const char *);
PETSC_INTERN PetscErrorCode ErmRelaxSetNewtonDefaults(Tao);
PETSC_INTERN PetscErrorCode ErmRelaxSetLMVMH0(ErmRelax, Vec);

/* newton_pc.c: the factorisation restricted to the volume constraints' tangent space */
PETSC_INTERN PetscErrorCode ErmRelaxSetNewtonPC(ErmRelax);
PETSC_INTERN PetscErrorCode ErmRelaxResetNewtonPC(ErmRelax);
PETSC_INTERN PetscErrorCode ErmRelaxGetNewtonFactorPC(ErmRelax, KSP, PC *);
PETSC_INTERN PetscErrorCode ErmRelaxNewtonPCCheck(ErmRelax, KSP);
/* Negative pivots of a one-process MUMPS Cholesky PC's last factorisation (known: it is one). */
PETSC_INTERN PetscErrorCode ErmRelaxFactorNegativePivots(PC, PetscInt *nneg, PetscBool *known);
/* Positive pivots of the k x k symmetric S by LDL^T without pivoting (S overwritten); false on a
   tiny pivot. */
PETSC_INTERN PetscBool ErmSchurPositiveCount(PetscInt k, PetscReal S[], PetscInt *npos);

/* cycle.c: one TAO cycle */
PETSC_INTERN PetscErrorCode ErmRelaxCycle(ErmRelax, ErmRelaxMonitorCtx *, TaoConvergedReason *, PetscReal *);
PETSC_INTERN PetscErrorCode ErmRelaxCellSize(ErmRelax, PetscReal *);
/* The barrier's test of a trial point's local coordinates: a corner below r->sliver_barrier or a
   face folded over against its normal at X0. Collective. */
PETSC_INTERN PetscErrorCode ErmRelaxBarrierRejects(ErmRelax, const PetscReal *x, PetscBool *reject);

/* verdict.c: the verdicts and their messages */
/* Smallest corner angle (radians) over all faces, the face that has it, the largest edge-length
   ratio of a face and the mean face-edge length (aspect, hmean may be NULL). Collective. */
PETSC_INTERN PetscErrorCode ErmRelaxWorstFace(ErmMesh, const PetscReal *x, PetscReal *angle, PetscInt *face, PetscReal *aspect, PetscReal *hmean);
PETSC_INTERN PetscErrorCode ErmRelaxSetVerdict(ErmRelax, ErmRelaxVerdict, const char[], ...);
PETSC_INTERN PetscErrorCode ErmRelaxBlame(ErmRelax, const PetscReal[], char[], size_t, PetscReal *);
PETSC_INTERN PetscErrorCode ErmRelaxCheckZeroArea(ErmRelax, const char when[], PetscBool *);
PETSC_INTERN PetscErrorCode ErmRelaxCheckShrunk(ErmRelax, PetscBool *);
PETSC_INTERN PetscErrorCode ErmRelaxCycleStart(ErmRelax, PetscReal *, PetscBool *);
PETSC_INTERN PetscErrorCode ErmRelaxCycleEnd(ErmRelax, TaoConvergedReason, PetscReal, PetscReal *, PetscBool *);
PETSC_INTERN PetscErrorCode ErmRelaxSettledVerdict(ErmRelax, TaoConvergedReason, PetscInt);
PETSC_INTERN PetscErrorCode ErmRelaxDiagnoseUnbounded(ErmRelax, const PetscReal[]);
PETSC_INTERN PetscErrorCode ErmRelaxMovingEdges(ErmMesh, PetscBool *); /* solve.c: a free-edge vertex that is not fixed, on any rank */
PETSC_INTERN PetscErrorCode ErmRelaxPrintVerdict(ErmRelax);
PETSC_INTERN PetscErrorCode ErmRelaxEnergyScale(ErmEnergy, PetscReal *);

/* pin.c: pin up to six normal coordinates against translations and special conformal maps (B's
   columns zeroed), and the matching unit diagonal of the reduced Hessian */
PETSC_INTERN PetscErrorCode ErmRelaxPinGauge(ErmRelax);
/* The fields the pins hold: 3 (translations), 6 (and rotations: one body in open space) or 9 (and
   the special conformal maps: E Moebius invariant too); pin_moebius off: 3 */
PETSC_INTERN PetscErrorCode ErmRelaxGaugeFields(ErmRelax, PetscInt *);
PETSC_INTERN PetscErrorCode ErmRelaxPinnedForce(ErmRelax, PetscReal *);
PETSC_INTERN PetscErrorCode ErmRelaxPinHessian(ErmRelax, Mat);

/* saddle.c: the converged end at X0 is a minimum by its inertia, or a saddle left along its lowest
   mode (escaped: X0 moved, the cycles go on); size: the cell size */
PETSC_INTERN PetscErrorCode ErmRelaxCheckSaddle(ErmRelax, PetscReal size, PetscBool *escaped);
/* E at X (an ErmRelax as ctx), X moved onto the volume constraints first; PETSC_INFINITY for a
   rejected point */
PETSC_INTERN PetscErrorCode ErmRelaxSaddleObjective(void *ctx, Vec X, PetscReal *E);

/* probe.c: a converged verdict becomes unbounded_below when E, measured along a growing fold,
   falls below the converged energy without limit (mu < 0, no self-avoidance) */
PETSC_INTERN PetscErrorCode ErmRelaxProbeUnbounded(ErmRelax);
PETSC_INTERN PetscErrorCode ErmRelaxProbeShrink(ErmRelax, PetscBool *);

/* multilevel.c: the multilevel start of a fine input (moves the input's vertices, or leaves them) */
PETSC_INTERN PetscErrorCode ErmRelaxMultilevelSetFromOptions(ErmRelax);
PETSC_INTERN PetscErrorCode ErmRelaxMultilevelStart(ErmRelax);
PETSC_INTERN PetscErrorCode ErmRelaxIsHeldBody(ErmRelax, PetscBool *);

/* watch.c */
PETSC_INTERN PetscErrorCode ErmRelaxWatchSetFromOptions(MPI_Comm, PetscBool quiet, ErmRelaxWatch *);
PETSC_INTERN PetscErrorCode ErmRelaxWatchBegin(ErmRelaxWatch *, ErmMesh, PetscInt level, PetscInt refine_levels);
PETSC_INTERN PetscErrorCode ErmRelaxWatchCycleBegin(ErmRelaxWatch *);
/* From the TAO monitor: the goal, and a progress line when one is due. */
PETSC_INTERN PetscErrorCode ErmRelaxWatchTao(ErmRelaxWatch *, Tao, PetscInt cycle);
/* After a cycle, the mesh at its end: the cycle line, the history, the series' dataset. */
PETSC_INTERN PetscErrorCode ErmRelaxWatchCycleEnd(ErmRelaxWatch *, ErmMesh, ErmRelaxCycleRecord *, const char reason[]);
PETSC_INTERN PetscErrorCode ErmRelaxWatchMeshChanged(ErmRelaxWatch *);
/* A refinement made newmesh, the start of the next level. */
PETSC_INTERN PetscErrorCode ErmRelaxWatchLevel(ErmRelaxWatch *, ErmMesh oldmesh, ErmMesh newmesh);
/* The final mesh joins the series when it differs from the last cycle's. */
PETSC_INTERN PetscErrorCode ErmRelaxWatchEnd(ErmRelaxWatch *, ErmMesh, PetscInt cycles);
PETSC_INTERN PetscErrorCode ErmRelaxWatchDestroy(ErmRelaxWatch *);


#endif
