/* The selfavoid term's spatial search: the star of a vertex, the cell list over the periodic cell,
   and the two bounded DDA walks of each vertex's normal (selfavoid.c's header comment, "Search"). */
#include "selfavoid_internal.h"

static inline PetscBool ErmLexLess(const PetscReal a[3], const PetscReal b[3])
{
  for (int d = 0; d < 3; d++)
    if (a[d] != b[d]) return a[d] < b[d] ? PETSC_TRUE : PETSC_FALSE;
  return PETSC_FALSE;
}

static PetscInt      ErmSelfavoidBuilds      = 0;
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

/* ---------------------------------------------------------------- star of a vertex */

/* The faces around vertex i with corners unwrapped relative to i's copy at x_i, and the slot of
   each corner: slot 0 is i, slots 1..d the ring in fan order (ErmMeshVertexRing), slot_v[] the
   vertex of each slot. Returns the number of faces (d, or d - 1 for an open fan), -1 if the
   star is too large. */
PetscInt ErmSelfavoidStar(ErmMesh m, const PetscReal x[], PetscInt i, PetscReal p[][3][3], int slot[][3], PetscInt slot_v[], PetscInt *nslot)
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
void ErmSelfavoidStarCross(PetscInt nf, PetscReal p[][3][3], PetscReal mv[3])
{
  mv[0] = mv[1] = mv[2] = 0;
  for (PetscInt f = 0; f < nf; f++) {
    PetscReal mf[3];
    ErmFaceCrossDerivatives((const double(*)[3])p[f], mf, NULL);
    for (int d = 0; d < 3; d++) mv[d] += mf[d];
  }
}

/* ---------------------------------------------------------------- cell list */

static PetscErrorCode ErmSelfavoidBuild(ErmTerm t, ErmMesh m, PetscReal c)
{
  ErmSelfavoid *sa    = (ErmSelfavoid *)t->data;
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
        sa->nb[d]           = PetscMax(1, (PetscInt)PetscCeilReal(ext / w));
        sa->w[d]            = PetscMax(w, ext / sa->nb[d]);
        sa->origin[d]       = nf ? lo[d] : 0;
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
            if (pass == 0)
              sa->bin_off[b + 1]++;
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
PetscErrorCode ErmSelfavoidSearch(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal c)
{
  ErmSelfavoid    *sa    = (ErmSelfavoid *)t->data;
  const PetscReal  Delta = sa->o.Delta;
  const PetscInt   K     = sa->o.exclude;
  PetscObjectState st;
  PetscBool        changed = PETSC_FALSE;
  PetscReal        p[ERM_SA_MAX_STAR][3][3];
  int              slot[ERM_SA_MAX_STAR][3];
  PetscInt         slot_v[ERM_SA_MAX_STAR + 1], nslot, *near_v, maxsteps, far = -1;
  int(*near_o)[3];

  PetscFunctionBeginUser;
  if (ErmSelfavoidSearchEvent < 0) PetscCall(PetscLogEventRegister("ErmSelfavoidSearch", PETSC_OBJECT_CLASSID, &ErmSelfavoidSearchEvent));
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
  sa->nhits            = 0;
  maxsteps             = ERM_SA_MAX_PERIODS * (sa->nb[0] + sa->nb[1] + sa->nb[2]);
  ErmSelfavoidLastDmin = PETSC_MAX_REAL;
  ErmSelfavoidLastDmax = 0;
  for (PetscInt i = 0; i < m->nv_owned; i++) {
    PetscReal mv[3], n[3], best = PETSC_MAX_REAL, bcen[3] = {0, 0, 0}, s0[3], dir[3], tmax[3], tdel[3];
    PetscInt  nf, k[3], step[3], nnear = -2, bf = -1, si = sa->l2g ? sa->l2g[i] : i;
    int       bs[3]   = {0, 0, 0};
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
      PetscReal u0    = 0;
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
  sa->valid            = PETSC_TRUE;
  sa->xstate           = st;
  sa->range            = c;
  ErmSelfavoidLastHits = sa->nhits;
  PetscCall(PetscLogEventEnd(ErmSelfavoidSearchEvent, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}
