/* selfavoid: 4 B sum over sheet vertices of A_i [(Delta/delta_i)^12 - (Delta/delta_i)^6]
   (MODEL.md; docs/model.md "Self-avoidance").

   delta_i = |t_i|, where x_i + t_i n_i is the nearest (smallest |t|, both directions) crossing of
   vertex i's normal line with a face of another layer: a face copy (face, lattice shift) that is
   not within -selfavoid_exclude face rings of i in the unwrapped mesh (so a periodic image of
   i's own neighbourhood does count), with |t| <= -selfavoid_cutoff. A vertex without such a
   crossing contributes 0: the energy jumps by 4 B A_i phi(cutoff) when a crossing leaves the
   cutoff (choose the cutoff where phi is small; 3 Delta gives phi = -1.4e-3), and |t| changes
   its smooth piece when the crossing moves to another face (continuous, kinked).

   t = ((a - x_i) . N) / (n_i . N) on the plane of the hit face (a, b, c), N = (b-a) x (c-a);
   n_i = m/|m|, m = sum of the cross products of i's faces; A_i = sum A_f/3. Within a piece (fixed
   hit face) the energy e_i = 4 B A_i phi(t) is smooth in x_i, the ring and (a, b, c), and its
   derivatives are exact (kernels/selfavoid.h):
     grad e  = 4B [phi grad A + A phi' grad t]
     grad2 e = 4B [phi grad2 A + phi' (grad A grad t^T + grad t grad A^T) + A phi'' grad t grad t^T
                   + A phi' grad2 t]
   with grad t through n_i by the chain rule: dt = t_y dy + t_n Jn dz and
     grad2 t = t_yy + Jn^T t_ny + t_yn Jn + Jn^T t_nn Jn + d2(t_n . n),  y = (x_i, a, b, c).

   Search: a uniform cell list over the periodic cell (or the bounding box along non-periodic
   directions). Every face copy is registered in each bin its (slightly inflated) bounding box
   overlaps, with the lattice shift that brings it there; a vertex walks the bins its normal
   segment [x - c n, x + c n] crosses (3-d DDA, Amanatides-Woo), across periodic images. The bin
   width balances the walk (2c/w bins) against the faces tested per sheet-crossing bin
   (~2 (w/h)^2): w = max(h, (c h^2/8)^(1/3)), h the mean face size, at most 4 nf + 64 bins. Bins
   are not >= cutoff: with 27 neighbour bins of width >= c, a 1e6-vertex sheet with c = 0.15 L
   would test 1e5 faces per vertex.

   Distributed meshes: another layer may be any face of the mesh, so the search sees every face
   (gathered once, in global vertex numbers) with all coordinates (VecScatterCreateToAll when X
   changes) and searches for its owned vertices only. Contributions to vertices outside the local
   portion (hit faces owned elsewhere) go to their owners through VecSetValues / MatSetValues.
   Cost per rank: 24 N bytes received per coordinate change and a cell list over all N faces:
   fine for a few ranks, not for many (docs/benchmarks.md).

   Built whenever B > 0 and there are faces (ErmSelfavoidNeeded): the energy is a function of the
   current mesh only; the cell list and the hits are rebuilt at every new configuration. */
#include <ermorph/private/selfavoidimpl.h>
#include <ermorph/private/kernels/selfavoid.h>

#define ERM_SA_MAX_STAR  32
#define ERM_SA_CONTACT   1e-3 /* delta < 1e-3 Delta is contact: bad geometry */
#define ERM_SA_MAX_NEAR  1024 /* vertex copies within exclude-1 rings */
#define ERM_SA_TIE       1e-10 /* relative difference of two crossings' |t| taken as a tie */
#define ERM_SA_MAX_PERIODS 64 /* a walk through more cells than this without a crossing is refused */

static inline PetscBool ErmLexLess(const PetscReal a[3], const PetscReal b[3])
{
  for (int d = 0; d < 3; d++)
    if (a[d] != b[d]) return a[d] < b[d] ? PETSC_TRUE : PETSC_FALSE;
  return PETSC_FALSE;
}

static PetscInt      ErmSelfavoidBuilds = 0;
static PetscLogEvent ErmSelfavoidSearchEvent = -1;
static PetscReal     ErmSelfavoidLastW[3];
static PetscInt      ErmSelfavoidLastNb[3], ErmSelfavoidLastHits;
static PetscReal     ErmSelfavoidLastDmin, ErmSelfavoidLastDmax;

PetscErrorCode ErmSelfavoidGetBuildCount(PetscInt *n)
{
  PetscFunctionBeginUser;
  *n = ErmSelfavoidBuilds;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmSelfavoidGetLastSearch(PetscReal w[3], PetscInt nb[3], PetscInt *nhits, PetscReal *dmin, PetscReal *dmax)
{
  PetscFunctionBeginUser;
  for (int d = 0; d < 3; d++) {
    if (w) w[d] = ErmSelfavoidLastW[d];
    if (nb) nb[d] = ErmSelfavoidLastNb[d];
  }
  if (nhits) *nhits = ErmSelfavoidLastHits;
  if (dmin) *dmin = ErmSelfavoidLastDmin;
  if (dmax) *dmax = ErmSelfavoidLastDmax;
  PetscFunctionReturn(PETSC_SUCCESS);
}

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
  PetscInt   snf, snv;
  PetscInt  *sfv_own;
  ErmOffset *sfoff_own;
  const PetscInt  *sfv;
  const ErmOffset *sfoff;
  const PetscReal *sx;
  VecScatter       toall;
  Vec              Xall;
  PetscInt        *s2l; /* search number -> local vertex, -1 if not in the local portion */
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

/* ---------------------------------------------------------------- star of a vertex */

/* The faces around vertex i with corners unwrapped relative to i's copy at x_i, and the slot of
   each corner: slot 0 is i, slots 1..d the ring in fan order (ErmMeshVertexRing), slot_v[] the
   vertex of each slot. Returns the number of faces (d, or d - 1 for an open fan), -1 if the
   star is too large. */
static PetscInt ErmSelfavoidStar(ErmMesh m, const PetscReal x[], PetscInt i, PetscReal p[][3][3], int slot[][3], PetscInt slot_v[], PetscInt *nslot)
{
  PetscInt h = m->v_he[i], nf = 0, d = 0;
  if (h < 0) return 0;
  slot_v[0] = i;
  do {
    const PetscInt f = h / 3, c0 = h % 3;
    if (nf >= ERM_SA_MAX_STAR - 1) return -1;
    ErmFaceCorners(m, x, f, p[nf]);
    for (int k = 0; k < 3; k++)
      for (int e = 0; e < 3; e++) p[nf][k][e] -= m->L[e] * m->foff[9 * f + 3 * c0 + e];
    if (nf == 0) slot_v[++d] = ErmHalfedgeHead(m, h);
    slot[nf][c0]           = 0;
    slot[nf][(c0 + 1) % 3] = (int)d;
    {
      const PetscInt t = m->he_twin[ErmHalfedgePrev(h)];
      if (t == m->v_he[i]) {
        slot[nf][(c0 + 2) % 3] = 1; /* closed fan */
        nf++;
        break;
      }
      slot_v[++d]            = ErmHalfedgeTail(m, ErmHalfedgePrev(h));
      slot[nf][(c0 + 2) % 3] = (int)d;
      nf++;
      if (t < 0) break; /* open fan */
      h = t;
    }
  } while (1);
  *nslot = d + 1;
  return nf;
}

/* m = sum of the star's face cross products */
static void ErmSelfavoidStarCross(PetscInt nf, PetscReal p[][3][3], PetscReal mv[3])
{
  mv[0] = mv[1] = mv[2] = 0;
  for (PetscInt f = 0; f < nf; f++) {
    PetscReal mf[3];
    ErmFaceCrossDerivatives((const double(*)[3])p[f], mf, NULL);
    for (int d = 0; d < 3; d++) mv[d] += mf[d];
  }
}

/* Corners of the search face copy (f, s): unwrapped corners + L s */
static inline void ErmSelfavoidFaceCopy(const ErmSelfavoid *sa, ErmMesh m, PetscInt f, const int s[3], PetscReal p[3][3])
{
  for (int k = 0; k < 3; k++) {
    const PetscInt   v = sa->sfv[3 * f + k];
    const ErmOffset *o = &sa->sfoff[9 * f + 3 * k];
    for (int d = 0; d < 3; d++) p[k][d] = sa->sx[3 * v + d] + m->L[d] * (o[d] + s[d]);
  }
}

/* ---------------------------------------------------------------- cell list */

static PetscErrorCode ErmSelfavoidBuild(ErmTerm t, ErmMesh m, PetscReal c)
{
  ErmSelfavoid *sa = (ErmSelfavoid *)t->data;
  PetscReal     lo[3] = {PETSC_MAX_REAL, PETSC_MAX_REAL, PETSC_MAX_REAL}, hi[3] = {PETSC_MIN_REAL, PETSC_MIN_REAL, PETSC_MIN_REAL}, area = 0, h, w, eps;
  PetscInt      nent = 0, *fill, nf = sa->snf;
  const int     zero[3] = {0, 0, 0};

  PetscFunctionBeginUser;
  ErmSelfavoidBuilds++;
  for (PetscInt f = 0; f < sa->snf; f++) {
    PetscReal p[3][3], mf[3];
    ErmSelfavoidFaceCopy(sa, m, f, zero, p);
    ErmFaceCrossDerivatives((const double(*)[3])p, mf, NULL);
    area += 0.5 * PetscSqrtReal(mf[0] * mf[0] + mf[1] * mf[1] + mf[2] * mf[2]);
    for (int k = 0; k < 3; k++)
      for (int d = 0; d < 3; d++) lo[d] = PetscMin(lo[d], p[k][d]), hi[d] = PetscMax(hi[d], p[k][d]);
    /* a wild trial point: a face wider than a period (or not finite) would be registered in
       (extent / w)^3 bins, enough to overflow the entry count; such geometry is rejected */
    for (int d = 0; d < 3 && !sa->bad[0]; d++) {
      const PetscReal ext = PetscMax(p[0][d], PetscMax(p[1][d], p[2][d])) - PetscMin(p[0][d], PetscMin(p[1][d], p[2][d]));
      if (!(ext <= (m->periodic[d] ? m->L[d] : PETSC_MAX_REAL))) PetscCall(PetscSNPrintf(sa->bad, sizeof(sa->bad), "face %" PetscInt_FMT " spans %g along %c, more than the cell period", f + 1, (double)ext, "xyz"[d]));
    }
  }
  if (sa->bad[0]) PetscFunctionReturn(PETSC_SUCCESS);
  h = nf ? PetscSqrtReal(2 * area / nf) : 1;
  if (!(h > 0)) h = 1;
  w = PetscMax(h, PetscCbrtReal(c * h * h / 8));
  for (int iter = 0; iter < 64; iter++) {
    PetscReal nbins = 1;
    for (int d = 0; d < 3; d++) {
      if (m->periodic[d]) {
        sa->nb[d]     = PetscMax(1, (PetscInt)PetscFloorReal(m->L[d] / w));
        sa->w[d]      = m->L[d] / sa->nb[d];
        sa->origin[d] = 0;
      } else {
        const PetscReal ext = nf ? hi[d] - lo[d] : 0;
        sa->nb[d]     = PetscMax(1, (PetscInt)PetscCeilReal(ext / w));
        sa->w[d]      = PetscMax(w, ext / sa->nb[d]);
        sa->origin[d] = nf ? lo[d] : 0;
      }
      nbins *= sa->nb[d];
    }
    if (nbins <= 4.0 * nf + 64) break;
    w *= 1.26; /* 2^(1/3): halve the bin count */
  }
  sa->nbins = sa->nb[0] * sa->nb[1] * sa->nb[2];
  eps       = 1e-8 * PetscMin(sa->w[0], PetscMin(sa->w[1], sa->w[2]));
  PetscCall(PetscFree(sa->bin_off));
  PetscCall(PetscCalloc1(sa->nbins + 1, &sa->bin_off));
  PetscCall(PetscCalloc1(sa->nbins, &fill));
  for (int pass = 0; pass < 2; pass++) {
    if (pass == 1) {
      for (PetscInt b = 0; b < sa->nbins; b++) sa->bin_off[b + 1] += sa->bin_off[b];
      nent = sa->bin_off[sa->nbins];
      if (nent > sa->ent_cap) {
        PetscCall(PetscFree2(sa->ent_f, sa->ent_s));
        sa->ent_cap = nent + nent / 4 + 16;
        PetscCall(PetscMalloc2(sa->ent_cap, &sa->ent_f, 3 * sa->ent_cap, &sa->ent_s));
      }
    }
    for (PetscInt f = 0; f < nf; f++) {
      PetscReal p[3][3];
      PetscInt  k0[3], k1[3], k[3];
      ErmSelfavoidFaceCopy(sa, m, f, zero, p);
      for (int d = 0; d < 3; d++) {
        PetscReal a = PetscMin(p[0][d], PetscMin(p[1][d], p[2][d])) - eps, b = PetscMax(p[0][d], PetscMax(p[1][d], p[2][d])) + eps;
        k0[d] = (PetscInt)PetscFloorReal((a - sa->origin[d]) / sa->w[d]);
        k1[d] = (PetscInt)PetscFloorReal((b - sa->origin[d]) / sa->w[d]);
        if (!m->periodic[d]) k0[d] = PetscMax(k0[d], 0), k1[d] = PetscMin(k1[d], sa->nb[d] - 1);
      }
      for (k[2] = k0[2]; k[2] <= k1[2]; k[2]++)
        for (k[1] = k0[1]; k[1] <= k1[1]; k[1]++)
          for (k[0] = k0[0]; k[0] <= k1[0]; k[0]++) {
            PetscInt kw[3], b, s[3];
            for (int d = 0; d < 3; d++) {
              kw[d] = ((k[d] % sa->nb[d]) + sa->nb[d]) % sa->nb[d];
              s[d]  = (k[d] - kw[d]) / sa->nb[d];
            }
            b = (kw[2] * sa->nb[1] + kw[1]) * sa->nb[0] + kw[0];
            if (pass == 0) sa->bin_off[b + 1]++;
            else {
              const PetscInt e = sa->bin_off[b] + fill[b]++;
              sa->ent_f[e]     = f;
              for (int d = 0; d < 3; d++) sa->ent_s[3 * e + d] = (int)-s[d];
            }
          }
    }
  }
  PetscCall(PetscFree(fill));
  for (int d = 0; d < 3; d++) ErmSelfavoidLastW[d] = sa->w[d], ErmSelfavoidLastNb[d] = sa->nb[d];
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Vertex copies (v, o) within r rings of (i, 0) in the unwrapped mesh, in search numbers; returns
   the count, -1 on overflow */
static PetscInt ErmSelfavoidNear(ErmSelfavoid *sa, PetscInt i, PetscInt r, PetscInt nv[], int no[][3])
{
  PetscInt n = 1, fb = 0;
  nv[0]    = i;
  no[0][0] = no[0][1] = no[0][2] = 0;
  for (PetscInt ring = 0; ring < r; ring++) {
    const PetscInt fe = n;
    for (PetscInt q = fb; q < fe; q++)
      for (PetscInt a = sa->vf_off[nv[q]]; a < sa->vf_off[nv[q] + 1]; a++) {
        const PetscInt h = sa->vf[a], f = h / 3;
        int            s[3];
        for (int d = 0; d < 3; d++) s[d] = no[q][d] - sa->sfoff[3 * h + d];
        for (int k = 0; k < 3; k++) {
          const PetscInt u = sa->sfv[3 * f + k];
          int            o[3];
          PetscBool      found = PETSC_FALSE;
          for (int d = 0; d < 3; d++) o[d] = sa->sfoff[9 * f + 3 * k + d] + s[d];
          for (PetscInt z = 0; z < n && !found; z++)
            if (nv[z] == u && no[z][0] == o[0] && no[z][1] == o[1] && no[z][2] == o[2]) found = PETSC_TRUE;
          if (found) continue;
          if (n >= ERM_SA_MAX_NEAR) return -1;
          nv[n] = u;
          for (int d = 0; d < 3; d++) no[n][d] = o[d];
          n++;
        }
      }
    fb = fe;
  }
  return n;
}

/* Search at coordinates x for every owned sheet vertex, keeping the nearest crossing with |t| <= c. */
static PetscErrorCode ErmSelfavoidSearch(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal c)
{
  ErmSelfavoid    *sa = (ErmSelfavoid *)t->data;
  const PetscReal  Delta = sa->o.Delta;
  const PetscInt   K = sa->o.exclude;
  PetscObjectState st;
  PetscBool        changed = PETSC_FALSE;
  PetscReal        p[ERM_SA_MAX_STAR][3][3];
  int              slot[ERM_SA_MAX_STAR][3];
  PetscInt         slot_v[ERM_SA_MAX_STAR + 1], nslot, *near_v, maxsteps, far = -1;
  int (*near_o)[3];

  PetscFunctionBeginUser;
  PetscCall(PetscObjectStateGet((PetscObject)m->X, &st));
  if (!sa->toall) sa->sx = x;
  {
    PetscBool stale = sa->valid && sa->xstate == st && sa->range == c ? PETSC_FALSE : PETSC_TRUE;
    /* the coordinate exchange is collective: search again when any rank's coordinates changed */
    if (sa->toall) PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &stale, 1, MPIU_BOOL, MPI_LOR, m->comm));
    if (!stale) PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(PetscLogEventBegin(ErmSelfavoidSearchEvent, 0, 0, 0, 0));
  if (sa->toall) {
    if (sa->sx) PetscCall(VecRestoreArrayRead(sa->Xall, &sa->sx));
    PetscCall(VecScatterBegin(sa->toall, m->X, sa->Xall, INSERT_VALUES, SCATTER_FORWARD));
    PetscCall(VecScatterEnd(sa->toall, m->X, sa->Xall, INSERT_VALUES, SCATTER_FORWARD));
    PetscCall(VecGetArrayRead(sa->Xall, &sa->sx));
  }
  sa->bad[0] = 0;
  PetscCall(ErmSelfavoidBuild(t, m, c));
  if (sa->bad[0]) { /* rejected geometry: no search, the evaluation reports it */
    sa->valid = PETSC_FALSE;
    PetscCall(PetscLogEventEnd(ErmSelfavoidSearchEvent, 0, 0, 0, 0));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(PetscMalloc2(ERM_SA_MAX_NEAR, &near_v, ERM_SA_MAX_NEAR, &near_o));
  sa->nhits = 0;
  maxsteps  = ERM_SA_MAX_PERIODS * (sa->nb[0] + sa->nb[1] + sa->nb[2]);
  ErmSelfavoidLastDmin = PETSC_MAX_REAL;
  ErmSelfavoidLastDmax = 0;
  for (PetscInt i = 0; i < m->nv_owned; i++) {
    PetscReal mv[3], n[3], best = PETSC_MAX_REAL, bcen[3] = {0, 0, 0}, s0[3], dir[3], tmax[3], tdel[3];
    PetscInt  nf, k[3], step[3], nnear = -2, bf = -1, si = sa->l2g ? sa->l2g[i] : i;
    int       bs[3] = {0, 0, 0};
    sa->hit_f_prev[i] = sa->hit_f[i];
    sa->hit_f[i]      = -1;
    if (!(m->vflags[i] & ERM_VERTEX_SHEET)) continue;
    nf = ErmSelfavoidStar(m, x, i, p, slot, slot_v, &nslot);
    PetscCheck(nf >= 0, PETSC_COMM_SELF, PETSC_ERR_SUP, "Vertex %" PetscInt_FMT " has more than %d faces; selfavoid supports fewer", si + 1, ERM_SA_MAX_STAR - 1);
    ErmSelfavoidStarCross(nf, p, mv);
    if (!(ErmNormalizeDerivatives(mv, n, NULL) > 0)) {
      if (!sa->bad[0]) PetscCall(PetscSNPrintf(sa->bad, sizeof(sa->bad), "vertex %" PetscInt_FMT " has no normal (its faces' cross products sum to zero)", si + 1));
      continue;
    }
    /* Two DDA walks out of x, along +n and -n, parameter u in [0, 1] of the distance c. Each stops
       once it enters a bin farther than the best crossing (a crossing at distance t lies in the
       bin the walk is in at t, where its face is registered), or leaves the grid for good along a
       non-periodic axis; so the work is bounded by the distance to the nearest other layer, not by
       c over the bin width (c = 3 Delta >> the cell would cross ~1e9 periodic images). */
    for (int sgn = 1; sgn >= -1; sgn -= 2) {
      PetscReal u0 = 0;
      PetscInt  steps = 0;
      for (int d = 0; d < 3; d++) {
        PetscReal u;
        s0[d]  = x[3 * i + d];
        dir[d] = sgn * c * n[d];
        u      = (s0[d] - sa->origin[d]) / sa->w[d];
        k[d]   = (PetscInt)PetscFloorReal(u);
        if (dir[d] > 0) {
          step[d] = 1;
          tdel[d] = sa->w[d] / dir[d];
          tmax[d] = ((k[d] + 1) * sa->w[d] + sa->origin[d] - s0[d]) / dir[d];
        } else if (dir[d] < 0) {
          step[d] = -1;
          tdel[d] = -sa->w[d] / dir[d];
          tmax[d] = (k[d] * sa->w[d] + sa->origin[d] - s0[d]) / dir[d];
        } else {
          step[d] = 0;
          tdel[d] = tmax[d] = PETSC_MAX_REAL;
        }
      }
      while (u0 * c <= best + ERM_SA_TIE * best) {
        PetscInt  kw[3], b;
        int       sh[3];
        PetscBool inside = PETSC_TRUE, gone = PETSC_FALSE;
        for (int d = 0; d < 3; d++) {
          if (m->periodic[d]) {
            kw[d] = ((k[d] % sa->nb[d]) + sa->nb[d]) % sa->nb[d];
            sh[d] = (int)((k[d] - kw[d]) / sa->nb[d]);
          } else {
            kw[d] = k[d];
            sh[d] = 0;
            if (k[d] < 0 || k[d] >= sa->nb[d]) inside = PETSC_FALSE;
            if ((k[d] < 0 && step[d] <= 0) || (k[d] >= sa->nb[d] && step[d] >= 0)) gone = PETSC_TRUE;
          }
        }
        if (gone) break;
        if (inside) {
          b = (kw[2] * sa->nb[1] + kw[1]) * sa->nb[0] + kw[0];
          for (PetscInt e = sa->bin_off[b]; e < sa->bin_off[b + 1]; e++) {
            const PetscInt f = sa->ent_f[e];
            int            s[3];
            PetscReal      q[3][3], N[3], Q, tt;
            PetscBool      excluded = PETSC_FALSE;
            for (int d = 0; d < 3; d++) s[d] = sa->ent_s[3 * e + d] + sh[d];
            ErmSelfavoidFaceCopy(sa, m, f, s, q);
            tt = ErmRayPlaneDistance(&x[3 * i], n, (const double(*)[3])q, &Q, NULL, NULL);
            ErmFaceCrossDerivatives((const double(*)[3])q, N, NULL);
            if (!(PetscAbsReal(Q) > 1e-12 * PetscSqrtReal(N[0] * N[0] + N[1] * N[1] + N[2] * N[2]))) continue;
            if (!(PetscAbsReal(tt) <= c) || !(PetscAbsReal(tt) < best + ERM_SA_TIE * best)) continue;
            if (!ErmRayTriangleInside(&x[3 * i], n, (const double(*)[3])q, N, tt, 1e-12)) continue;
            if (nnear == -2) {
              nnear = ErmSelfavoidNear(sa, si, K - 1, near_v, near_o);
              PetscCheck(nnear >= 0, PETSC_COMM_SELF, PETSC_ERR_SUP, "-selfavoid_exclude %" PetscInt_FMT ": more than %d vertex copies near vertex %" PetscInt_FMT, K, ERM_SA_MAX_NEAR, si + 1);
            }
            for (int kc = 0; kc < 3 && !excluded; kc++) {
              const PetscInt u = sa->sfv[3 * f + kc];
              int            o[3];
              for (int d = 0; d < 3; d++) o[d] = sa->sfoff[9 * f + 3 * kc + d] + s[d];
              for (PetscInt z = 0; z < nnear && !excluded; z++)
                if (near_v[z] == u && near_o[z][0] == o[0] && near_o[z][1] == o[1] && near_o[z][2] == o[2]) excluded = PETSC_TRUE;
            }
            if (excluded) continue;
            {
              /* a tie (the ray through an edge or vertex of the other layer, as in a flat stack): keep
                 the face copy with the smallest centroid, so the choice, and with it the Hessian of
                 this kinked function, does not depend on the numbering or the partition */
              PetscReal cen[3];
              for (int d = 0; d < 3; d++) cen[d] = (q[0][d] + q[1][d] + q[2][d]) / 3;
              if (PetscAbsReal(tt) > best - ERM_SA_TIE * best && !ErmLexLess(cen, bcen)) continue;
              for (int d = 0; d < 3; d++) bcen[d] = cen[d];
            }
            best = PetscAbsReal(tt);
            bf   = f;
            for (int d = 0; d < 3; d++) bs[d] = s[d];
            sa->hit_t[i] = tt;
          }
        }
        {
          int a = tmax[0] < tmax[1] ? (tmax[0] < tmax[2] ? 0 : 2) : (tmax[1] < tmax[2] ? 1 : 2);
          if (tmax[a] > 1) break;
          u0 = tmax[a];
          k[a] += step[a];
          tmax[a] += tdel[a];
        }
        if (++steps > maxsteps) {
          far = si;
          break;
        }
      }
    }
    if (far >= 0) break;
    if (bf >= 0) {
      sa->hit_f[i] = bf;
      for (int d = 0; d < 3; d++) sa->hit_s[3 * i + d] = bs[d];
      sa->nhits++;
      ErmSelfavoidLastDmin = PetscMin(ErmSelfavoidLastDmin, best);
      ErmSelfavoidLastDmax = PetscMax(ErmSelfavoidLastDmax, best);
      if (best < ERM_SA_CONTACT * Delta && !sa->bad[0]) PetscCall(PetscSNPrintf(sa->bad, sizeof(sa->bad), "vertex %" PetscInt_FMT " is %g from face %" PetscInt_FMT " of another layer (layers in contact: delta < %g Delta)", si + 1, (double)best, bf + 1, (double)ERM_SA_CONTACT));
    }
    if (sa->hit_f[i] != sa->hit_f_prev[i]) changed = PETSC_TRUE;
  }
  PetscCall(PetscFree2(near_v, near_o));
  if (sa->toall) PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &far, 1, MPIU_INT, MPI_MAX, m->comm));
  if (far >= 0) {
    sa->valid = PETSC_FALSE;
    PetscCall(PetscLogEventEnd(ErmSelfavoidSearchEvent, 0, 0, 0, 0));
    SETERRQ(m->comm, PETSC_ERR_ARG_OUTOFRANGE, "selfavoid: the normal of vertex %" PetscInt_FMT " meets no other layer within %d periods of the %g x %g x %g cell, and -selfavoid_cutoff %g (default 3 -Delta; -Delta %g) reaches %.3g periods: give a -Delta well below the cell", far + 1, ERM_SA_MAX_PERIODS, (double)m->L[0], (double)m->L[1], (double)m->L[2], (double)c, (double)Delta, (double)(c / PetscMin(m->L[0], PetscMin(m->L[1], m->L[2]))));
  }
  if (changed || !sa->valid) sa->pattern_state++;
  sa->valid  = PETSC_TRUE;
  sa->xstate = st;
  sa->range  = c;
  ErmSelfavoidLastHits = sa->nhits;
  PetscCall(PetscLogEventEnd(ErmSelfavoidSearchEvent, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ---------------------------------------------------------------- one vertex */

/* e_i = 4 B A_i phi(t_i) with raw gradient g (3 nraw) and Hessian H (3 nraw square) if not NULL,
   over raw slots: 0 = i, 1..d ring (raw_v[]: local vertices), d+1..d+3 = nraw-3..nraw-1 the hit
   face's corners (raw_v[]: search numbers).
   Returns false (with a message) on a degenerate face. */
static PetscBool ErmSelfavoidVertex(ErmTerm t, ErmMesh m, const PetscReal x[], PetscInt i, PetscReal *e, PetscInt *nraw, PetscInt raw_v[], PetscReal g[], PetscReal H[], PetscReal *work)
{
  ErmSelfavoid   *sa = (ErmSelfavoid *)t->data;
  const PetscReal B4 = 4 * sa->o.B, Delta = sa->o.Delta;
  PetscReal       p[ERM_SA_MAX_STAR][3][3], q[3][3], A = 0, mv[3], n[3], Q, tt, phi, dphi, d2phi, gt[15], Ht[225];
  int             slot[ERM_SA_MAX_STAR][3];
  PetscInt        nf, nslot, N, ns3;
  PetscReal      *Jm, *Jn, *gA, *gT, *HA, *HT;

  nf = ErmSelfavoidStar(m, x, i, p, slot, raw_v, &nslot);
  ErmSelfavoidFaceCopy(sa, m, sa->hit_f[i], &sa->hit_s[3 * i], q);
  for (int k = 0; k < 3; k++) raw_v[nslot + k] = sa->sfv[3 * sa->hit_f[i] + k];
  *nraw = nslot + 3;
  N     = 3 * (nslot + 3);
  ns3   = 3 * nslot;
  Jm    = work;
  Jn    = Jm + 3 * ns3;
  gA    = Jn + 3 * ns3;
  gT    = gA + N;
  HA    = gT + N;
  HT    = HA + N * N;
  if (g) {
    PetscArrayzero(gA, N);
    PetscArrayzero(gT, N);
  }
  if (H) {
    PetscArrayzero(HA, N * N);
    PetscArrayzero(HT, N * N);
  }
  for (PetscInt f = 0; f < nf; f++) {
    PetscReal Af, ga[9], Hf[81];
    if (H) ErmTriangleAreaDerivatives((const double(*)[3])p[f], &Af, ga, Hf);
    else ErmTriangleAreaGradient((const double(*)[3])p[f], &Af, ga);
    if (!(Af > 0) || PetscIsInfOrNanReal(Af)) {
      PetscSNPrintf(t->bad, sizeof(t->bad), "a face at vertex %" PetscInt_FMT " is degenerate (area %g)", (sa->l2g ? sa->l2g[i] : i) + 1, (double)Af);
      return PETSC_FALSE;
    }
    A += Af / 3;
    if (g)
      for (int k = 0; k < 3; k++)
        for (int d = 0; d < 3; d++) gA[3 * slot[f][k] + d] += ga[3 * k + d] / 3;
    if (H)
      for (int k = 0; k < 3; k++)
        for (int l = 0; l < 3; l++)
          for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) HA[N * (3 * slot[f][k] + a) + 3 * slot[f][l] + b] += Hf[9 * (3 * k + a) + 3 * l + b] / 3;
  }
  ErmVertexNormalDerivatives((int)nf, (const double(*)[3][3])p, (const int(*)[3])slot, (int)nslot, mv, n, Jm, Jn);
  tt = ErmRayPlaneDistance(&x[3 * i], n, (const double(*)[3])q, &Q, g ? gt : NULL, H ? Ht : NULL);
  ErmLennardJones(Delta, tt, &phi, &dphi, &d2phi);
  *e = B4 * A * phi;
  if (!g) return PETSC_TRUE;
  /* grad t: y = (x, a, b, c) at raw slots (0, nslot, nslot+1, nslot+2); n through Jn */
  {
    const PetscInt ry[4] = {0, 3 * nslot, 3 * nslot + 3, 3 * nslot + 6}, ky[4] = {0, 6, 9, 12};
    for (int Y = 0; Y < 4; Y++)
      for (int d = 0; d < 3; d++) gT[ry[Y] + d] += gt[ky[Y] + d];
    for (PetscInt col = 0; col < ns3; col++) gT[col] += gt[3] * Jn[col] + gt[4] * Jn[ns3 + col] + gt[5] * Jn[2 * ns3 + col];
    for (PetscInt a = 0; a < N; a++) g[a] = B4 * (phi * gA[a] + A * dphi * gT[a]);
    if (!H) return PETSC_TRUE;
    /* grad2 t */
    for (int Y = 0; Y < 4; Y++)
      for (int Z = 0; Z < 4; Z++)
        for (int a = 0; a < 3; a++)
          for (int b = 0; b < 3; b++) HT[N * (ry[Y] + a) + ry[Z] + b] += Ht[15 * (ky[Y] + a) + ky[Z] + b];
    for (int Y = 0; Y < 4; Y++)
      for (int b = 0; b < 3; b++)
        for (PetscInt col = 0; col < ns3; col++) {
          const PetscReal v = Jn[col] * Ht[15 * 3 + ky[Y] + b] + Jn[ns3 + col] * Ht[15 * 4 + ky[Y] + b] + Jn[2 * ns3 + col] * Ht[15 * 5 + ky[Y] + b];
          HT[N * col + ry[Y] + b] += v;
          HT[N * (ry[Y] + b) + col] += v;
        }
    {
      PetscReal Tn[9], *JT = HA + N * N; /* scratch after HT: Jn^T t_nn (ns3 x 3) */
      (void)JT;
      for (int r = 0; r < 3; r++)
        for (int s = 0; s < 3; s++) Tn[3 * r + s] = Ht[15 * (3 + r) + 3 + s];
      for (PetscInt a = 0; a < ns3; a++) {
        PetscReal u[3];
        for (int s = 0; s < 3; s++) u[s] = Jn[a] * Tn[s] + Jn[ns3 + a] * Tn[3 + s] + Jn[2 * ns3 + a] * Tn[6 + s];
        for (PetscInt b = 0; b < ns3; b++) HT[N * a + b] += u[0] * Jn[b] + u[1] * Jn[ns3 + b] + u[2] * Jn[2 * ns3 + b];
      }
      /* d2(t_n . n) on the star block: the contraction kernel works on a ns3-square matrix */
      {
        PetscReal *Hs = HT + N * N;
        PetscArrayzero(Hs, ns3 * ns3);
        ErmVertexNormalHessianContract((int)nf, (const int(*)[3])slot, (int)nslot, mv, Jm, &gt[3], 1.0, Hs);
        for (PetscInt a = 0; a < ns3; a++)
          for (PetscInt b = 0; b < ns3; b++) HT[N * a + b] += Hs[ns3 * a + b];
      }
    }
    for (PetscInt a = 0; a < N; a++)
      for (PetscInt b = 0; b < N; b++) H[N * a + b] = B4 * (phi * HA[N * a + b] + dphi * (gA[a] * gT[b] + gT[a] * gA[b]) + A * d2phi * gT[a] * gT[b] + A * dphi * HT[N * a + b]);
  }
  return PETSC_TRUE;
}

#define ERM_SA_MAX_RAW (ERM_SA_MAX_STAR + 4)
#define ERM_SA_WORK    (2 * 9 * ERM_SA_MAX_RAW + 2 * 3 * ERM_SA_MAX_RAW + 3 * 9 * ERM_SA_MAX_RAW * ERM_SA_MAX_RAW)

static PetscErrorCode ErmSelfavoidEnergyGradient(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal *E, PetscReal grad[])
{
  ErmSelfavoid *sa = (ErmSelfavoid *)t->data;
  PetscReal     e = 0, *work, graw[3 * ERM_SA_MAX_RAW];
  PetscInt      raw_v[ERM_SA_MAX_RAW], nraw;

  PetscFunctionBeginUser;
  PetscCall(ErmSelfavoidSearch(t, m, x, sa->cutoff));
  if (sa->bad[0]) {
    PetscCall(PetscStrncpy(t->bad, sa->bad, sizeof(t->bad)));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(PetscMalloc1(ERM_SA_WORK, &work));
  sa->nrem = 0;
  for (PetscInt i = 0; i < m->nv_owned; i++) {
    PetscReal ei;
    if (sa->hit_f[i] < 0) continue;
    if (!ErmSelfavoidVertex(t, m, x, i, &ei, &nraw, raw_v, grad ? graw : NULL, NULL, work)) break;
    e += ei;
    if (!grad) continue;
    for (PetscInt a = 0; a < nraw; a++) {
      const PetscInt l = a < nraw - 3 || !sa->s2l ? raw_v[a] : sa->s2l[raw_v[a]];
      if (l >= 0)
        for (int d = 0; d < 3; d++) grad[3 * l + d] += graw[3 * a + d];
      else {
        if (sa->nrem == sa->remcap) {
          PetscInt  *ri;
          PetscReal *rv;
          sa->remcap = 2 * sa->remcap + 64;
          PetscCall(PetscMalloc2(sa->remcap, &ri, 3 * sa->remcap, &rv));
          PetscCall(PetscArraycpy(ri, sa->rem_i, sa->nrem));
          PetscCall(PetscArraycpy(rv, sa->rem_v, 3 * sa->nrem));
          PetscCall(PetscFree2(sa->rem_i, sa->rem_v));
          sa->rem_i = ri;
          sa->rem_v = rv;
        }
        sa->rem_i[sa->nrem] = raw_v[a];
        for (int d = 0; d < 3; d++) sa->rem_v[3 * sa->nrem + d] = graw[3 * a + d];
        sa->nrem++;
      }
    }
  }
  PetscCall(PetscFree(work));
  if (!t->bad[0]) *E += e;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmSelfavoidGradientRemote(ErmTerm t, Vec G)
{
  ErmSelfavoid *sa = (ErmSelfavoid *)t->data;

  PetscFunctionBeginUser;
  PetscCall(VecSetValuesBlocked(G, sa->nrem, sa->rem_i, sa->rem_v, ADD_VALUES));
  sa->nrem = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmSelfavoidHessian(ErmTerm t, ErmMesh m, const PetscReal x[], Mat Hm)
{
  ErmSelfavoid *sa = (ErmSelfavoid *)t->data;
  PetscReal    *work, *graw, *Hraw, *Hu;
  PetscInt      raw_v[ERM_SA_MAX_RAW], nraw, uv[ERM_SA_MAX_RAW], map[ERM_SA_MAX_RAW];

  PetscFunctionBeginUser;
  PetscCall(ErmSelfavoidSearch(t, m, x, sa->cutoff));
  if (sa->bad[0]) {
    PetscCall(PetscStrncpy(t->bad, sa->bad, sizeof(t->bad)));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCall(PetscMalloc4(ERM_SA_WORK, &work, 3 * ERM_SA_MAX_RAW, &graw, 9 * ERM_SA_MAX_RAW * ERM_SA_MAX_RAW, &Hraw, 9 * ERM_SA_MAX_RAW * ERM_SA_MAX_RAW, &Hu));
  for (PetscInt i = 0; i < m->nv_owned; i++) {
    PetscReal ei;
    PetscInt  nu = 0, N, Nu;
    if (sa->hit_f[i] < 0) continue;
    if (!ErmSelfavoidVertex(t, m, x, i, &ei, &nraw, raw_v, graw, Hraw, work)) break;
    /* in global numbers, merging raw slots that are the same vertex (coarse periodic meshes, a
       hit face touching the star) */
    for (PetscInt a = 0; a < nraw; a++) {
      const PetscInt gv = a < nraw - 3 && sa->l2g ? sa->l2g[raw_v[a]] : raw_v[a];
      PetscInt       u  = 0;
      while (u < nu && uv[u] != gv) u++;
      if (u == nu) uv[nu++] = gv;
      map[a] = u;
    }
    N  = 3 * nraw;
    Nu = 3 * nu;
    PetscCall(PetscArrayzero(Hu, Nu * Nu));
    for (PetscInt a = 0; a < N; a++)
      for (PetscInt b = 0; b < N; b++) Hu[Nu * (3 * map[a / 3] + a % 3) + 3 * map[b / 3] + b % 3] += Hraw[N * a + b];
    PetscCall(MatSetValuesBlocked(Hm, nu, uv, nu, uv, Hu, ADD_VALUES));
  }
  PetscCall(PetscFree4(work, graw, Hraw, Hu));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmSelfavoidPattern(ErmTerm t, ErmMesh m, const PetscReal x[], PetscInt *nclique, const PetscInt **off, const PetscInt **verts, PetscObjectState *state)
{
  ErmSelfavoid *sa = (ErmSelfavoid *)t->data;

  PetscFunctionBeginUser;
  PetscCall(ErmSelfavoidSearch(t, m, x, sa->cutoff));
  if (sa->clq_state != sa->pattern_state || !sa->clq_off) {
    PetscInt n = 0, ring[ERM_SA_MAX_STAR + 1];
    PetscCall(PetscFree(sa->clq_off));
    PetscCall(PetscFree(sa->clq_v));
    PetscCall(PetscMalloc1(sa->nhits + 1, &sa->clq_off));
    PetscCall(PetscMalloc1(sa->nhits * (ERM_SA_MAX_STAR + 4) + 1, &sa->clq_v));
    sa->clq_off[0] = 0;
    sa->nclq       = 0;
    for (PetscInt i = 0; i < m->nv_owned; i++) {
      PetscInt d;
      if (sa->hit_f[i] < 0) continue;
      d              = ErmMeshVertexRing(m, i, ring, ERM_SA_MAX_STAR);
      sa->clq_v[n++] = sa->l2g ? sa->l2g[i] : i;
      for (PetscInt j = 0; j < d; j++) sa->clq_v[n++] = sa->l2g ? sa->l2g[ring[j]] : ring[j];
      for (int k = 0; k < 3; k++) sa->clq_v[n++] = sa->sfv[3 * sa->hit_f[i] + k];
      sa->clq_off[++sa->nclq] = n;
    }
    sa->clq_state = sa->pattern_state;
  }
  *nclique = sa->nclq;
  *off     = sa->clq_off;
  *verts   = sa->clq_v;
  *state   = sa->pattern_state;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ---------------------------------------------------------------- setup */

static PetscErrorCode ErmSelfavoidAllocate(ErmTerm t, ErmMesh m)
{
  ErmSelfavoid *sa = (ErmSelfavoid *)t->data;
  PetscInt     *fill;

  PetscFunctionBeginUser;
  if (sa->vf_off) PetscFunctionReturn(PETSC_SUCCESS);
  if (ErmSelfavoidSearchEvent < 0) PetscCall(PetscLogEventRegister("ErmSelfavoidSearch", PETSC_OBJECT_CLASSID, &ErmSelfavoidSearchEvent));
  if (m->distributed) {
    PetscCall(ErmMeshGetAllFaces(m, &sa->snf, &sa->sfv_own, &sa->sfoff_own));
    sa->sfv   = sa->sfv_own;
    sa->sfoff = sa->sfoff_own;
    sa->snv   = m->nv_global;
    PetscCall(VecScatterCreateToAll(m->X, &sa->toall, &sa->Xall));
    sa->ltog = m->ltog;
    PetscCall(PetscObjectReference((PetscObject)sa->ltog));
    PetscCall(ISLocalToGlobalMappingGetBlockIndices(sa->ltog, &sa->l2g));
    PetscCall(PetscMalloc1(sa->snv, &sa->s2l));
    for (PetscInt v = 0; v < sa->snv; v++) sa->s2l[v] = -1;
    for (PetscInt v = 0; v < m->nv; v++) sa->s2l[sa->l2g[v]] = v;
  } else {
    sa->snf   = m->nf;
    sa->snv   = m->nv;
    sa->sfv   = m->fv;
    sa->sfoff = m->foff;
  }
  PetscCall(PetscCalloc1(sa->snv + 1, &sa->vf_off));
  PetscCall(PetscMalloc1(3 * sa->snf + 1, &sa->vf));
  for (PetscInt h = 0; h < 3 * sa->snf; h++) sa->vf_off[sa->sfv[h] + 1]++;
  for (PetscInt v = 0; v < sa->snv; v++) sa->vf_off[v + 1] += sa->vf_off[v];
  PetscCall(PetscCalloc1(sa->snv, &fill));
  for (PetscInt h = 0; h < 3 * sa->snf; h++) sa->vf[sa->vf_off[sa->sfv[h]] + fill[sa->sfv[h]]++] = h;
  PetscCall(PetscFree(fill));
  PetscCall(PetscMalloc4(m->nv, &sa->hit_f, m->nv, &sa->hit_f_prev, 3 * m->nv, &sa->hit_s, m->nv, &sa->hit_t));
  for (PetscInt v = 0; v < m->nv; v++) sa->hit_f[v] = -1;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmSelfavoidSetFromOptions(ErmTerm t)
{
  ErmSelfavoidOptions *o = &((ErmSelfavoid *)t->data)->o;
  PetscReal            cutoff = o->cutoff_set ? o->cutoff_given : 3 * o->Delta;
  PetscBool            set;

  PetscFunctionBeginUser;
  PetscOptionsBegin(t->comm, t->prefix, "Energy term selfavoid (MODEL.md, docs/model.md \"Self-avoidance\")", "ErmEnergy");
  PetscCall(PetscOptionsReal("-B", "Self-avoidance strength: 4 B Int [(Delta/delta)^12 - (Delta/delta)^6] dA", "ErmEnergy", o->B, &o->B, NULL));
  PetscCall(PetscOptionsReal("-Delta", "Self-avoidance length; the preferred spacing is 2^(1/6) Delta", "ErmEnergy", o->Delta, &o->Delta, NULL));
  PetscCall(PetscOptionsReal("-selfavoid_cutoff", "Self-avoidance search distance (default: 3 Delta)", "ErmEnergy", cutoff, &cutoff, &set));
  PetscCall(PetscOptionsInt("-selfavoid_exclude", "Self-avoidance: rings of the vertex's own neighbourhood that are not other layers", "ErmEnergy", o->exclude, &o->exclude, NULL));
  PetscOptionsEnd();
  if (set) {
    o->cutoff_given = cutoff;
    o->cutoff_set   = PETSC_TRUE;
  }
  PetscCall(ErmTermCheckFinite(t, "-B", o->B));
  PetscCall(ErmTermCheckFinite(t, "-Delta", o->Delta));
  PetscCall(ErmTermCheckFinite(t, "-selfavoid_cutoff", cutoff));
  PetscCheck(o->exclude >= 1, t->comm, PETSC_ERR_ARG_OUTOFRANGE, "-selfavoid_exclude %" PetscInt_FMT ": at least the first ring must be excluded", o->exclude);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The couplings may have been renormalised since the options were read: check what is used. */
static PetscErrorCode ErmSelfavoidCheck(ErmTerm t)
{
  ErmSelfavoid *sa = (ErmSelfavoid *)t->data;

  PetscFunctionBeginUser;
  sa->cutoff = sa->o.cutoff_set ? sa->o.cutoff_given : 3 * sa->o.Delta;
  PetscCheck(sa->o.B >= 0, t->comm, PETSC_ERR_ARG_OUTOFRANGE, "-B %g: the self-avoidance strength must be >= 0", (double)sa->o.B);
  PetscCheck(sa->o.Delta > 0, t->comm, PETSC_ERR_ARG_OUTOFRANGE, "-Delta %g: the self-avoidance length must be > 0", (double)sa->o.Delta);
  PetscCheck(sa->cutoff >= sa->o.Delta, t->comm, PETSC_ERR_ARG_OUTOFRANGE, "-selfavoid_cutoff %g is below -Delta %g: the search would miss the repulsive core", (double)sa->cutoff, (double)sa->o.Delta);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Built whenever B > 0 and the mesh has faces, never from the coordinates: a term decided at the
   start shape (no layer within reach) stayed out while the relaxation brought layers together,
   so the relaxed energy differed from the same mesh evaluated afresh. Far layers cost one search
   per configuration and contribute 0. */
static PetscErrorCode ErmSelfavoidNeeded(ErmTerm t, ErmMesh m, PetscBool *needed)
{
  ErmSelfavoid *sa = (ErmSelfavoid *)t->data;

  PetscFunctionBeginUser;
  PetscCall(ErmSelfavoidCheck(t));
  *needed = sa->o.B > 0 && m->nf_global > 0 ? PETSC_TRUE : PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmSelfavoidView(ErmTerm t, PetscViewer viewer)
{
  ErmSelfavoid *sa = (ErmSelfavoid *)t->data;

  PetscFunctionBeginUser;
  PetscCall(PetscViewerASCIIPrintf(viewer, "cutoff %g, exclude %" PetscInt_FMT " rings; cell list %" PetscInt_FMT " x %" PetscInt_FMT " x %" PetscInt_FMT " bins of %.4g x %.4g x %.4g, built %" PetscInt_FMT " times in this process\n", (double)sa->cutoff, sa->o.exclude, sa->nb[0], sa->nb[1], sa->nb[2], (double)sa->w[0], (double)sa->w[1], (double)sa->w[2], ErmSelfavoidBuilds));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Free everything sized to the mesh; the options stay. */
static PetscErrorCode ErmSelfavoidReset(ErmTerm t)
{
  ErmSelfavoid       *sa = (ErmSelfavoid *)t->data;
  ErmSelfavoidOptions o  = sa->o;

  PetscFunctionBeginUser;
  if (sa->toall) {
    if (sa->sx) PetscCall(VecRestoreArrayRead(sa->Xall, &sa->sx));
    PetscCall(VecScatterDestroy(&sa->toall));
    PetscCall(VecDestroy(&sa->Xall));
  }
  if (sa->l2g) PetscCall(ISLocalToGlobalMappingRestoreBlockIndices(sa->ltog, &sa->l2g));
  PetscCall(ISLocalToGlobalMappingDestroy(&sa->ltog));
  PetscCall(PetscFree(sa->sfv_own));
  PetscCall(PetscFree(sa->sfoff_own));
  PetscCall(PetscFree(sa->s2l));
  PetscCall(PetscFree2(sa->rem_i, sa->rem_v));
  PetscCall(PetscFree(sa->vf_off));
  PetscCall(PetscFree(sa->vf));
  PetscCall(PetscFree(sa->bin_off));
  PetscCall(PetscFree2(sa->ent_f, sa->ent_s));
  PetscCall(PetscFree4(sa->hit_f, sa->hit_f_prev, sa->hit_s, sa->hit_t));
  PetscCall(PetscFree(sa->clq_off));
  PetscCall(PetscFree(sa->clq_v));
  PetscCall(PetscMemzero(sa, sizeof(*sa)));
  sa->o = o;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermCreate_Selfavoid(ErmTerm t)
{
  ErmSelfavoid *sa;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&sa));
  sa->o.Delta            = 0.1;
  sa->o.exclude          = 2;
  t->data                = sa;
  PetscCall(ErmTermAddCoefficient(t, "B", &sa->o.B));
  PetscCall(ErmTermAddCoefficient(t, "Delta", &sa->o.Delta));
  t->ops.setfromoptions  = ErmSelfavoidSetFromOptions;
  t->ops.reset           = ErmSelfavoidReset;
  t->coupling            = ERM_COUPLING_STAR; /* the star of i; the hit faces come from ops.pattern */
  t->geometry            = 0;
  t->ops.needed          = ErmSelfavoidNeeded;
  t->ops.setup           = ErmSelfavoidAllocate;
  t->ops.energy_gradient = ErmSelfavoidEnergyGradient;
  t->ops.hessian         = ErmSelfavoidHessian;
  t->ops.gradient_remote = ErmSelfavoidGradientRemote;
  t->ops.pattern         = ErmSelfavoidPattern;
  t->ops.view            = ErmSelfavoidView;
  PetscFunctionReturn(PETSC_SUCCESS);
}
