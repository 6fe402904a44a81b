/* The selfavoid term's data and its spatial search (src/energy/selfavoid.c, selfavoid_search.c;
   the method is in selfavoid.c's header comment). Library only. */
#ifndef ERMORPH_SELFAVOID_INTERNAL_H
#define ERMORPH_SELFAVOID_INTERNAL_H

#include <ermorph/private/selfavoidimpl.h>
#include <ermorph/private/kernels/selfavoid.h>

#define ERM_SA_MAX_STAR 32
#define ERM_SA_CONTACT 1e-3   /* delta < 1e-3 Delta is contact: bad geometry */
#define ERM_SA_MAX_NEAR 1024  /* vertex copies within exclude-1 rings */
#define ERM_SA_TIE 1e-10      /* relative difference of two crossings' |t| taken as a tie */
#define ERM_SA_MAX_PERIODS 64 /* a walk through more cells than this without a crossing is refused */

typedef struct {
  PetscReal B, Delta;
  PetscReal cutoff_given; /* -selfavoid_cutoff, if cutoff_set; otherwise 3 Delta at setup */
  PetscBool cutoff_set;
  PetscInt  exclude;
} ErmSelfavoidOptions;

typedef struct {
  ErmSelfavoidOptions o;
  PetscReal           cutoff; /* the search distance in use */
  /* The faces the search sees, in the numbering of its coordinates sx: the local mesh on an
     undistributed mesh (sx = local coordinates); every face in global numbers on a distributed one
     (sx = Xall). Hit faces and the exclusion rings use this numbering ("search numbers"). */
  PetscInt               snf, snv;
  PetscInt              *sfv_own;
  ErmOffset             *sfoff_own;
  const PetscInt        *sfv;
  const ErmOffset       *sfoff;
  const PetscReal       *sx;
  VecScatter             toall;
  Vec                    Xall;
  PetscInt              *s2l; /* search number -> local vertex, -1 if not in the local portion */
  ISLocalToGlobalMapping ltog;
  const PetscInt        *l2g; /* local vertex -> global number (ltog's block indices) */
  /* gradient entries for vertices outside the local portion: global block, 3 values */
  PetscInt   nrem, remcap, *rem_i;
  PetscReal *rem_v;
  /* search vertex -> incident half-edges 3 f + k, CSR */
  PetscInt *vf_off, *vf;
  /* cell list */
  PetscReal origin[3], w[3];
  PetscInt  nb[3], nbins;
  PetscInt *bin_off, *ent_f;
  int      *ent_s; /* 3 per entry: lattice shift of the registered face copy */
  PetscInt  ent_cap;
  /* hits of the last search, per local vertex: face (-1: none), lattice shift, t */
  PetscInt        *hit_f, *hit_f_prev;
  int             *hit_s;
  PetscReal       *hit_t;
  PetscInt         nhits;
  PetscBool        valid;
  PetscObjectState xstate;
  PetscReal        range;
  PetscObjectState pattern_state;
  char             bad[256];
  /* cliques for the Hessian pattern */
  PetscInt        *clq_off, *clq_v, nclq;
  PetscObjectState clq_state;
} ErmSelfavoid;

/* The star of vertex i (selfavoid_search.c) and the sum of its faces' cross products */
PETSC_INTERN PetscInt ErmSelfavoidStar(ErmMesh, const PetscReal x[], PetscInt i, PetscReal p[][3][3], int slot[][3], PetscInt slot_v[], PetscInt *nslot);
PETSC_INTERN void     ErmSelfavoidStarCross(PetscInt nf, PetscReal p[][3][3], PetscReal mv[3]);
/* The nearest crossing with |t| <= c of every owned sheet vertex's normal, at coordinates x (kept
   until they change); sa->bad names rejected geometry */
PETSC_INTERN PetscErrorCode ErmSelfavoidSearch(ErmTerm, ErmMesh, const PetscReal x[], PetscReal c);

/* Corners of the search face copy (f, s): unwrapped corners + L s */
static inline void ErmSelfavoidFaceCopy(const ErmSelfavoid *sa, ErmMesh m, PetscInt f, const int s[3], PetscReal p[3][3])
{
  for (int k = 0; k < 3; k++) {
    const PetscInt   v = sa->sfv[3 * f + k];
    const ErmOffset *o = &sa->sfoff[9 * f + 3 * k];
    for (int d = 0; d < 3; d++) p[k][d] = sa->sx[3 * v + d] + m->L[d] * (o[d] + s[d]);
  }
}

#endif
