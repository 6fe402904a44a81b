/* The remesher's moves: planning batches of non-interfering edge flips, splits and collapses on
   the working copy, and applying a batch so that the invariants hold (docs/remesh.md). */
#include "remeshimpl.h"

/* ------------------------------------------------------------------ batches */


static int MoveCompare(const void *pa, const void *pb)
{
  const Move *x = (const Move *)pa, *y = (const Move *)pb;
  if (x->key != y->key) return x->key < y->key ? -1 : 1;
  return x->h < y->h ? -1 : (x->h > y->h);
}

/* A collapse candidate of the coarsening, sorted as MoveCompare sorts its Move */
typedef struct {
  PetscReal key;
  PetscInt  h;
} EdgeKey;

static int EdgeKeyCompare(const void *pa, const void *pb)
{
  const EdgeKey *x = (const EdgeKey *)pa, *y = (const EdgeKey *)pb;
  if (x->key != y->key) return x->key < y->key ? -1 : 1;
  return x->h < y->h ? -1 : (x->h > y->h);
}

/* Apply a planned move to the working copy (no adjacency needed beyond what the plan recorded,
   except the twin of a split or collapsed edge and the fans of a collapse, which are still valid:
   moves in one batch do not touch each other's faces). */
static PetscErrorCode RMApply(RM *r, const Move *mv, PetscBool *ok)
{
  PetscFunctionBeginUser;
  *ok = PETSC_TRUE;
  switch (mv->type) {
  case MOVE_FLIP: {
    const PetscInt h = mv->h, t = r->twin[h], f1 = h / 3, f2 = t / 3;
    PetscInt       a = r->fv[h], b = r->fv[ErmHalfedgeNext(h)], c = r->fv[ErmHalfedgePrev(h)], d = r->fv[ErmHalfedgePrev(t)];
    int            oa[3], ob[3], oc[3], od[3];
    for (int e = 0; e < 3; e++) {
      const int T = r->fo[3 * h + e] - r->fo[3 * ErmHalfedgeNext(t) + e]; /* f2 frame -> f1 frame */
      oa[e]       = r->fo[3 * h + e];
      ob[e]       = r->fo[3 * ErmHalfedgeNext(h) + e];
      oc[e]       = r->fo[3 * ErmHalfedgePrev(h) + e];
      od[e]       = r->fo[3 * ErmHalfedgePrev(t) + e] + T;
      if (!OffsetFits(od[e])) *ok = PETSC_FALSE;
    }
    if (!*ok) break;
    /* (a, b, c) + (b, a, d) -> (a, d, c) + (d, b, c) */
    r->fv[3 * f1]     = a;
    r->fv[3 * f1 + 1] = d;
    r->fv[3 * f1 + 2] = c;
    r->fv[3 * f2]     = d;
    r->fv[3 * f2 + 1] = b;
    r->fv[3 * f2 + 2] = c;
    for (int e = 0; e < 3; e++) {
      r->fo[9 * f1 + e]     = (ErmOffset)oa[e];
      r->fo[9 * f1 + 3 + e] = (ErmOffset)od[e];
      r->fo[9 * f1 + 6 + e] = (ErmOffset)oc[e];
      r->fo[9 * f2 + e]     = (ErmOffset)od[e];
      r->fo[9 * f2 + 3 + e] = (ErmOffset)ob[e];
      r->fo[9 * f2 + 6 + e] = (ErmOffset)oc[e];
    }
  } break;
  case MOVE_SPLIT: {
    const PetscInt h = mv->h, t = r->twin[h], m = r->nv;
    PetscReal      pa[3], pb[3], pm[3];
    int            om[3];
    PetscInt       a = r->fv[h], b = r->fv[ErmHalfedgeNext(h)], c = r->fv[ErmHalfedgePrev(h)];
    int            ob[3], oc[3];
    PetscCall(RMEnsure(r, r->nv + 1, r->nf + 2, r->ns));
    RMCorner(r, h, NULL, pa);
    RMCorner(r, ErmHalfedgeNext(h), NULL, pb);
    for (int e = 0; e < 3; e++) {
      pm[e] = 0.5 * (pa[e] + pb[e]);
      r->x[3 * m + e] = r->per[e] ? pm[e] - r->L[e] * PetscFloorReal(pm[e] / r->L[e]) : pm[e];
      om[e] = r->per[e] ? (int)ErmRound((pm[e] - r->x[3 * m + e]) / r->L[e]) : 0;
      ob[e] = r->fo[3 * ErmHalfedgeNext(h) + e];
      oc[e] = r->fo[3 * ErmHalfedgePrev(h) + e];
    }
    r->fixed[m] = (uint8_t)(r->fixed[a] && r->fixed[b]);
    r->dead[m]  = 0;
    if (r->tracked) r->id[m] = -1;
    if (r->tagged) {
      PetscReal xw[3];
      PetscBool onwire;
      PetscCall(ErmVertexTagMidpoint(r->wires, &r->tag[a], &r->tag[b], (PetscBool)(t < 0), pb, &r->tag[m], xw, &onwire));
      /* on a wire: the wire's midpoint, in the chord midpoint's cell (wires do not wrap) */
      for (int e = 0; onwire && e < 3; e++) r->x[3 * m + e] = xw[e] - (r->per[e] ? r->L[e] * om[e] : 0);
      if (RMLeavesWires(r, r->tag, a, b, m)) r->fixed[m] = 0;
    }
    r->nv++;
    /* (a, b, c) -> (a, m, c) + (m, b, c) */
    {
      const PetscInt g = r->nf++;
      r->fv[ErmHalfedgeNext(h)]   = m; /* b's corner of f1 */
      r->fv[3 * g]      = m;
      r->fv[3 * g + 1]  = b;
      r->fv[3 * g + 2]  = c;
      for (int e = 0; e < 3; e++) {
        r->fo[3 * ErmHalfedgeNext(h) + e] = (ErmOffset)om[e];
        r->fo[9 * g + e]      = (ErmOffset)om[e];
        r->fo[9 * g + 3 + e]  = (ErmOffset)ob[e];
        r->fo[9 * g + 6 + e]  = (ErmOffset)oc[e];
      }
      (void)a;
    }
    if (t >= 0) {
      /* (b, a, d) -> (b, m, d) + (m, a, d), in f2's frame */
      const PetscInt f2 = t / 3, g = r->nf++, kb = t % 3, ka = (kb + 1) % 3, kd = (kb + 2) % 3;
      const PetscInt bb = r->fv[3 * f2 + kb], aa = r->fv[3 * f2 + ka], dd = r->fv[3 * f2 + kd];
      int            o2b[3], o2a[3], o2d[3], o2m[3];
      for (int e = 0; e < 3; e++) {
        const int T = r->fo[3 * h + e] - r->fo[9 * f2 + 3 * ka + e];
        o2b[e]      = r->fo[9 * f2 + 3 * kb + e];
        o2a[e]      = r->fo[9 * f2 + 3 * ka + e];
        o2d[e]      = r->fo[9 * f2 + 3 * kd + e];
        o2m[e]      = om[e] - T;
        if (!OffsetFits(o2m[e])) *ok = PETSC_FALSE;
      }
      r->fv[3 * f2]     = bb;
      r->fv[3 * f2 + 1] = m;
      r->fv[3 * f2 + 2] = dd;
      r->fv[3 * g]      = m;
      r->fv[3 * g + 1]  = aa;
      r->fv[3 * g + 2]  = dd;
      for (int e = 0; e < 3; e++) {
        r->fo[9 * f2 + e]     = (ErmOffset)o2b[e];
        r->fo[9 * f2 + 3 + e] = (ErmOffset)o2m[e];
        r->fo[9 * f2 + 6 + e] = (ErmOffset)o2d[e];
        r->fo[9 * g + e]      = (ErmOffset)o2m[e];
        r->fo[9 * g + 3 + e]  = (ErmOffset)o2a[e];
        r->fo[9 * g + 6 + e]  = (ErmOffset)o2d[e];
      }
    }
  } break;
  case MOVE_SPLIT_SEGMENT: {
    const PetscInt s = mv->h, m = r->nv;
    PetscReal      p[2][3], pm[3];
    int            om[3];
    PetscCall(RMEnsure(r, r->nv + 1, r->nf, r->ns + 1));
    for (int e = 0; e < 2; e++)
      for (int d = 0; d < 3; d++) p[e][d] = r->x[3 * r->sv[2 * s + e] + d] + r->L[d] * r->so[6 * s + 3 * e + d];
    for (int d = 0; d < 3; d++) {
      pm[d]           = 0.5 * (p[0][d] + p[1][d]);
      r->x[3 * m + d] = r->per[d] ? pm[d] - r->L[d] * PetscFloorReal(pm[d] / r->L[d]) : pm[d];
      om[d]           = r->per[d] ? (int)ErmRound((pm[d] - r->x[3 * m + d]) / r->L[d]) : 0;
    }
    r->fixed[m] = (uint8_t)(r->fixed[r->sv[2 * s]] && r->fixed[r->sv[2 * s + 1]]);
    r->dead[m]  = 0;
    if (r->tracked) r->id[m] = -1;
    if (r->tagged) {
      r->tag[m]      = r->tag[r->sv[2 * s]];
      r->tag[m].wire = -1;
    }
    r->nv++;
    {
      const PetscInt g = r->ns++;
      r->sv[2 * g]     = m;
      r->sv[2 * g + 1] = r->sv[2 * s + 1];
      r->sv[2 * s + 1] = m;
      for (int d = 0; d < 3; d++) {
        r->so[6 * g + d]     = (ErmOffset)om[d];
        r->so[6 * g + 3 + d] = r->so[6 * s + 3 + d];
        r->so[6 * s + 3 + d] = (ErmOffset)om[d];
      }
    }
  } break;
  case MOVE_COLLAPSE: {
    /* delete the faces on the edge, rename rem -> keep in the others (offset - w), move keep */
    const PetscInt h = mv->h, t = r->twin[h];
    PetscInt       fan[256], n = RMFan(r, mv->rem, fan, 256);
    if (n < 0) {
      *ok = PETSC_FALSE;
      break;
    }
    for (PetscInt i = 0; i < n; i++) {
      const PetscInt g = fan[i] / 3;
      if (g == h / 3 || (t >= 0 && g == t / 3)) continue;
      for (int e = 0; e < 3; e++) {
        const int o = r->fo[fan[i] * 3 + e] - mv->w[e];
        if (!OffsetFits(o)) *ok = PETSC_FALSE;
      }
    }
    if (!*ok) break;
    for (PetscInt i = 0; i < n; i++) {
      const PetscInt g = fan[i] / 3;
      if (g == h / 3 || (t >= 0 && g == t / 3)) continue;
      r->fv[fan[i]] = mv->keep;
      for (int e = 0; e < 3; e++) r->fo[fan[i] * 3 + e] = (ErmOffset)(r->fo[fan[i] * 3 + e] - mv->w[e]);
    }
    r->fv[3 * (h / 3)] = -1;
    if (t >= 0) r->fv[3 * (t / 3)] = -1;
    for (int e = 0; e < 3; e++) r->x[3 * mv->keep + e] = mv->pnew[e];
    r->dead[mv->rem] = 1;
  } break;
  case MOVE_COLLAPSE_SEGMENT: {
    const PetscInt s = mv->h;
    for (PetscInt g = 0; g < r->ns; g++) {
      if (g == s || r->sv[2 * g] < 0) continue;
      for (int e = 0; e < 2; e++)
        if (r->sv[2 * g + e] == mv->rem) {
          r->sv[2 * g + e] = mv->keep;
          for (int d = 0; d < 3; d++) r->so[6 * g + 3 * e + d] = (ErmOffset)(r->so[6 * g + 3 * e + d] - mv->w[d]);
        }
    }
    r->sv[2 * s] = -1;
    for (int d = 0; d < 3; d++) r->x[3 * mv->keep + d] = mv->pnew[d];
    r->dead[mv->rem] = 1;
  } break;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Apply a batch of independent moves; keep what preserves the invariants. Returns the number applied
   and adds the refused ones to *refused. On return the working copy is compacted and built. */
PetscErrorCode RMApplyBatch(RM *r, const Invariants *inv0, Move *moves, PetscInt n, PetscInt *napplied, PetscInt *refused)
{
  RM          snap;
  PetscBool   ok, ok2;
  char        why[PETSC_MAX_PATH_LEN];

  PetscFunctionBeginUser;
  *napplied = 0;
  if (!n) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscMemzero(&snap, sizeof(snap)));
  PetscCall(RMCopyData(r, &snap));
  ok = PETSC_TRUE;
  for (PetscInt i = 0; i < n && ok; i++) PetscCall(RMApply(r, &moves[i], &ok));
  if (ok) {
    /* the adjacency of r still describes the snapshot; build a fresh one on a compacted copy */
    RM test;
    PetscCall(PetscMemzero(&test, sizeof(test)));
    PetscCall(RMCopyData(r, &test));
    PetscCall(RMCompact(&test));
    PetscCall(RMBuild(&test, &ok2, why, sizeof(why)));
    ok = (PetscBool)(ok2 && InvEqual(&test.inv, inv0));
    if (ok) {
      /* accepted: the copy is the result, compacted and built (building r again gave the same) */
      *napplied = n;
      PetscCall(RMDestroy(&snap));
      PetscCall(RMDestroy(r));
      *r = test;
      PetscFunctionReturn(PETSC_SUCCESS);
    }
    PetscCall(RMDestroy(&test));
  }
  {
    /* replay one at a time on the snapshot, keeping the moves that preserve the invariants */
    RM       cur;
    PetscInt *keep;
    PetscCall(PetscMalloc1(n, &keep));
    for (PetscInt i = 0; i < n; i++) {
      RM test;
      keep[i] = 0;
      PetscCall(PetscMemzero(&cur, sizeof(cur)));
      PetscCall(PetscMemzero(&test, sizeof(test)));
      /* cur = snapshot + the kept moves so far + move i */
      PetscCall(RMCopyData(&snap, &cur));
      cur.twin = r->twin; /* the snapshot's adjacency (moves never change twins they read) */
      cur.vhe  = r->vhe;
      ok = PETSC_TRUE;
      for (PetscInt j = 0; j <= i && ok; j++)
        if (j == i || keep[j]) PetscCall(RMApply(&cur, &moves[j], &ok));
      cur.twin = NULL;
      cur.vhe  = NULL;
      if (ok) {
        PetscCall(RMCopyData(&cur, &test));
        PetscCall(RMCompact(&test));
        PetscCall(RMBuild(&test, &ok2, why, sizeof(why)));
        ok = (PetscBool)(ok2 && InvEqual(&test.inv, inv0));
      }
      PetscCall(RMDestroy(&test));
      PetscCall(RMDestroy(&cur));
      if (ok) {
        keep[i] = 1;
        (*napplied)++;
      } else (*refused)++;
    }
    PetscCall(RMCopyData(&snap, r));
    ok = PETSC_TRUE;
    for (PetscInt i = 0; i < n; i++)
      if (keep[i]) PetscCall(RMApply(r, &moves[i], &ok));
    PetscCheck(ok, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Remesh: replaying accepted moves failed");
    PetscCall(PetscFree(keep));
  }
  PetscCall(RMDestroy(&snap));
  PetscCall(RMCompact(r));
  PetscCall(RMBuild(r, &ok, why, sizeof(why)));
  PetscCheck(ok && InvEqual(&r->inv, inv0), PETSC_COMM_SELF, PETSC_ERR_PLIB, "Remesh: an accepted batch left %s%s", ok ? "changed invariants" : "an invalid mesh: ", ok ? "" : why);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ neighbourhoods */

/* Whether vertex v can take `more` further neighbours without passing RM_MAX_VALENCE */
static PetscBool RMValenceAllows(const RM *r, PetscInt v, PetscInt more)
{
  static PetscInt nb[RM_MAXRING];
  static int      no[RM_MAXRING][3];
  const PetscInt  n = RMRing(r, v, nb, no);
  return (PetscBool)(n >= 0 && n + more <= RM_MAX_VALENCE);
}


/* ------------------------------------------------------------------ flips */

PetscErrorCode RMPlanFlips(RM *r, const PlanParams *pp, Move **moves, PetscInt *nmoves, PetscInt *blocked)
{
  uint8_t *lock;
  Move    *mv;
  PetscInt n = 0, nm = 0;

  PetscFunctionBeginUser;
  *blocked = 0;
  PetscCall(PetscMalloc1(3 * r->nf / 2 + 1, &mv));
  PetscCall(PetscCalloc1(r->nv + 1, &lock));
  for (PetscInt h = 0; h < 3 * r->nf; h++) {
    const PetscInt t = r->twin[h];
    PetscReal      pa[3], pb[3], pc[3], pd[3], alpha, beta, n1[3], n2[3], m1[3], m2[3], s[3], cosd;
    int            T[3], wcd[3];
    PetscInt       a, b, c, d;
    if (t < 0 || t < h || r->fv[h - h % 3] < 0) continue;
    for (int e = 0; e < 3; e++) T[e] = r->fo[3 * h + e] - r->fo[3 * ErmHalfedgeNext(t) + e];
    a = r->fv[h];
    b = r->fv[ErmHalfedgeNext(h)];
    c = r->fv[ErmHalfedgePrev(h)];
    d = r->fv[ErmHalfedgePrev(t)];
    RMCorner(r, h, NULL, pa);
    RMCorner(r, ErmHalfedgeNext(h), NULL, pb);
    RMCorner(r, ErmHalfedgePrev(h), NULL, pc);
    RMCorner(r, ErmHalfedgePrev(t), T, pd);
    alpha = Angle(pc, pa, pb);
    beta  = Angle(pd, pa, pb);
    if (alpha + beta <= PETSC_PI + 1e-12) continue;
    /* from here on, a non-Delaunay edge that may stay so: count it when it is blocked */
    TriNormal(pa, pb, pc, n1);
    TriNormal(pb, pa, pd, n2);
    cosd = erm_kern_dot(n1, n2) / (Norm(n1) * Norm(n2));
    if (!(cosd >= pp->cos_dihedral) || (r->fixed[a] && r->fixed[b])) {
      (*blocked)++;
      continue;
    }
    for (int e = 0; e < 3; e++) wcd[e] = (r->fo[3 * ErmHalfedgePrev(t) + e] + T[e]) - r->fo[3 * ErmHalfedgePrev(h) + e];
    if ((c == d && !wcd[0] && !wcd[1] && !wcd[2]) || RMEdgeExists(r, c, d, wcd)) {
      (*blocked)++;
      continue;
    }
    /* with splitting or collapsing on, a flip must not make an edge they would undo */
    if ((pp->split > 0 && Dist(pc, pd) > pp->split) || (pp->collapse > 0 && Dist(pc, pd) < pp->collapse)) {
      (*blocked)++;
      continue;
    }
    if (!RMValenceAllows(r, c, 1) || !RMValenceAllows(r, d, 1)) { /* c and d gain the new edge */
      (*blocked)++;
      continue;
    }
    TriNormal(pa, pd, pc, m1);
    TriNormal(pd, pb, pc, m2);
    for (int e = 0; e < 3; e++) s[e] = n1[e] / Norm(n1) + n2[e] / Norm(n2);
    if (!(erm_kern_dot(m1, s) > 0 && erm_kern_dot(m2, s) > 0) || ErmTriangleDegenerate(pa, pd, pc) || ErmTriangleDegenerate(pd, pb, pc) || !(Angle(pa, pd, pc) + Angle(pb, pd, pc) < alpha + beta)) {
      (*blocked)++;
      continue;
    }
    mv[n].type = MOVE_FLIP;
    mv[n].h    = h;
    mv[n].key  = -(alpha + beta);
    n++;
  }
  qsort(mv, n, sizeof(Move), MoveCompare);
  for (PetscInt i = 0; i < n; i++) {
    const PetscInt h = mv[i].h, t = r->twin[h], v[4] = {r->fv[h], r->fv[ErmHalfedgeNext(h)], r->fv[ErmHalfedgePrev(h)], r->fv[ErmHalfedgePrev(t)]};
    if (lock[v[0]] || lock[v[1]] || lock[v[2]] || lock[v[3]]) continue;
    for (int k = 0; k < 4; k++) lock[v[k]] = 1;
    mv[nm++] = mv[i];
  }
  PetscCall(PetscFree(lock));
  *moves  = mv;
  *nmoves = nm;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ splits */

PetscErrorCode RMPlanSplits(RM *r, const PlanParams *pp, Move **moves, PetscInt *nmoves)
{
  uint8_t  *lock;
  Move     *mv;
  PetscInt  n = 0, nm = 0, *gain;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(3 * r->nf + r->ns + 1, &mv));
  PetscCall(PetscCalloc1(r->nf + 1, &lock));
  for (PetscInt h = 0; h < 3 * r->nf; h++) {
    const PetscInt t = r->twin[h];
    PetscReal      pa[3], pb[3], l;
    if (r->fv[h - h % 3] < 0 || (t >= 0 && t < h)) continue;
    RMCorner(r, h, NULL, pa);
    RMCorner(r, ErmHalfedgeNext(h), NULL, pb);
    l = Dist(pa, pb);
    if (l <= pp->split) continue;
    mv[n].type = MOVE_SPLIT;
    mv[n].h    = h;
    mv[n].key  = -l;
    n++;
  }
  qsort(mv, n, sizeof(Move), MoveCompare);
  PetscCall(PetscCalloc1(r->nv + 1, &gain));
  for (PetscInt i = 0; i < n; i++) {
    const PetscInt h = mv[i].h, t = r->twin[h], c = r->fv[ErmHalfedgePrev(h)], d = t >= 0 ? r->fv[ErmHalfedgePrev(t)] : -1;
    if (lock[h / 3] || (t >= 0 && lock[t / 3])) continue;
    /* the corners opposite the edge gain an edge to the new vertex, once per split of this batch */
    if (!RMValenceAllows(r, c, gain[c] + 1) || (d >= 0 && !RMValenceAllows(r, d, gain[d] + 1))) continue;
    gain[c]++;
    if (d >= 0) gain[d]++;
    lock[h / 3] = 1;
    if (t >= 0) lock[t / 3] = 1;
    mv[nm++] = mv[i];
  }
  PetscCall(PetscFree(gain));
  for (PetscInt s = 0; s < r->ns; s++) {
    PetscReal p[2][3];
    if (r->sv[2 * s] < 0) continue;
    for (int e = 0; e < 2; e++)
      for (int d = 0; d < 3; d++) p[e][d] = r->x[3 * r->sv[2 * s + e] + d] + r->L[d] * r->so[6 * s + 3 * e + d];
    if (Dist(p[0], p[1]) <= pp->split) continue;
    mv[nm].type  = MOVE_SPLIT_SEGMENT;
    mv[nm].h     = s;
    mv[nm++].key = 0;
  }
  PetscCall(PetscFree(lock));
  *moves  = mv;
  *nmoves = nm;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ collapses */

/* Can sheet edge h be collapsed? Fills the move (keep, rem, wrap, new position) or says why not. */
static PetscBool RMCollapseCheck(const RM *r, const PlanParams *pp, PetscInt h, Move *mv, PetscBool *topological)
{
  static PetscInt nbk[RM_MAXRING], nbr[RM_MAXRING], nbc[RM_MAXRING];
  static int      ok_[RM_MAXRING][3], or_[RM_MAXRING][3], oc_[RM_MAXRING][3];
  const PetscInt  t = r->twin[h], a = r->fv[h], b = r->fv[ErmHalfedgeNext(h)], nfe = t >= 0 ? 2 : 1;
  const int       pa = RMPriority(r, a), pb = RMPriority(r, b);
  PetscInt        keep, rem, nk, nr, common = 0, hk;
  int             w[3];
  PetscReal       xk[3], xr[3], tpos, amin_old, amin_new = PETSC_MAX_REAL;

  *topological = PETSC_TRUE;
  /* which end stays */
  if ((pa == 3 && pb == 3) || (pa == 2 && pb == 2)) {
    *topological = (PetscBool)(pa == 2);
    return PETSC_FALSE;
  }
  if (t >= 0 && (r->flags[a] & ERM_VERTEX_EDGE) && (r->flags[b] & ERM_VERTEX_EDGE)) return PETSC_FALSE; /* would pinch the sheet */
  if (t < 0 && r->looplen[r->hloop[h]] <= 3) return PETSC_FALSE;                                         /* the last edges of a boundary loop */
  keep = pb > pa ? b : a;
  rem  = keep == a ? b : a;
  hk   = keep == a ? h : ErmHalfedgeNext(h); /* the corner of keep in face h/3 */
  for (int d = 0; d < 3; d++) w[d] = (keep == a ? 1 : -1) * (r->fo[3 * ErmHalfedgeNext(h) + d] - r->fo[3 * h + d]);
  (void)hk;
  /* link condition, with lattice offsets: the common neighbours are exactly the opposite corners */
  nk = RMRing(r, keep, nbk, ok_);
  nr = RMRing(r, rem, nbr, or_);
  if (nk < 0 || nr < 0) return PETSC_FALSE;
  for (PetscInt i = 0; i < nk; i++) {
    if (nbk[i] == keep) return PETSC_FALSE; /* keep next to its own image */
    if (nbk[i] == rem && (ok_[i][0] != w[0] || ok_[i][1] != w[1] || ok_[i][2] != w[2])) return PETSC_FALSE;
  }
  for (PetscInt j = 0; j < nr; j++) {
    if (nbr[j] == rem) return PETSC_FALSE;
    for (int d = 0; d < 3; d++) or_[j][d] += w[d]; /* into keep's frame */
  }
  for (PetscInt i = 0; i < nk; i++) {
    if (nbk[i] == rem) continue;
    for (PetscInt j = 0; j < nr; j++)
      if (nbr[j] == nbk[i] && or_[j][0] == ok_[i][0] && or_[j][1] == ok_[i][1] && or_[j][2] == ok_[i][2]) {
        common++;
        /* the opposite corner must keep a proper fan: valence >= 4 inside, >= 2 faces on an edge */
        {
          PetscInt nc = RMRing(r, nbk[i], nbc, oc_), fan[RM_MAXRING], nfc = RMFan(r, nbk[i], fan, RM_MAXRING);
          if (nc < 0 || nfc < 0) return PETSC_FALSE;
          if (!(r->flags[nbk[i]] & ERM_VERTEX_EDGE) && nc <= 3) return PETSC_FALSE;
          if ((r->flags[nbk[i]] & ERM_VERTEX_EDGE) && nfc <= 1) return PETSC_FALSE;
        }
      }
  }
  if (common != nfe) return PETSC_FALSE;
  if (nk - 1 + nr - 1 - common > RM_MAX_VALENCE) return PETSC_FALSE; /* keep takes rem's other neighbours */
  /* geometry */
  *topological = PETSC_FALSE;
  tpos         = (pa == pb && !pp->halfedge) ? 0.5 : 0;
  for (int d = 0; d < 3; d++) {
    xk[d]       = r->x[3 * keep + d];
    xr[d]       = r->x[3 * rem + d] + r->L[d] * w[d];
    mv->pnew[d] = xk[d] + tpos * (xr[d] - xk[d]);
  }
  /* no face turns over or degenerates, and the smallest angle does not drop below both what it
     was among the affected faces and pp->min_angle */
  {
    PetscReal p[3][3];
    for (int c = 0; c < 3; c++) RMCorner(r, 3 * (h / 3) + c, NULL, p[c]);
    amin_old = PetscMin(Angle(p[0], p[1], p[2]), PetscMin(Angle(p[1], p[2], p[0]), Angle(p[2], p[0], p[1])));
  }
  for (int pass = 0; pass < 2; pass++) {
    const PetscInt v = pass ? rem : keep;
    PetscInt       fan[RM_MAXRING], nfan = RMFan(r, v, fan, RM_MAXRING);
    if (nfan < 0) return PETSC_FALSE;
    for (PetscInt i = 0; i < nfan; i++) {
      const PetscInt g = fan[i] / 3;
      PetscReal      p[3][3], q[3][3], n0[3], n1[3];
      if (g == h / 3 || (t >= 0 && g == t / 3)) continue;
      for (int c = 0; c < 3; c++) {
        const PetscInt hc = 3 * g + c, u = r->fv[hc];
        RMCorner(r, hc, NULL, p[c]);
        for (int d = 0; d < 3; d++) q[c][d] = p[c][d];
        if (u == keep)
          for (int d = 0; d < 3; d++) q[c][d] = mv->pnew[d] + r->L[d] * r->fo[3 * hc + d];
        if (u == rem)
          for (int d = 0; d < 3; d++) q[c][d] = mv->pnew[d] + r->L[d] * (r->fo[3 * hc + d] - w[d]);
      }
      TriNormal(p[0], p[1], p[2], n0);
      TriNormal(q[0], q[1], q[2], n1);
      if (ErmTriangleDegenerate(q[0], q[1], q[2]) || !(erm_kern_dot(n0, n1) > pp->cos_fold * Norm(n0) * Norm(n1))) return PETSC_FALSE;
      for (int c = 0; c < 3; c++) {
        amin_old = PetscMin(amin_old, Angle(p[c], p[(c + 1) % 3], p[(c + 2) % 3]));
        amin_new = PetscMin(amin_new, Angle(q[c], q[(c + 1) % 3], q[(c + 2) % 3]));
      }
    }
  }
  if (amin_new < PetscMin(amin_old, pp->min_angle)) return PETSC_FALSE;
  /* no edge longer than the split length */
  if (pp->split > 0) {
    for (PetscInt i = 0; i < nk; i++) {
      PetscReal p[3];
      for (int d = 0; d < 3; d++) p[d] = r->x[3 * nbk[i] + d] + r->L[d] * ok_[i][d];
      if (nbk[i] != rem && Dist(p, mv->pnew) > pp->split) return PETSC_FALSE;
    }
    for (PetscInt j = 0; j < nr; j++) {
      PetscReal p[3];
      for (int d = 0; d < 3; d++) p[d] = r->x[3 * nbr[j] + d] + r->L[d] * or_[j][d];
      if (nbr[j] != keep && Dist(p, mv->pnew) > pp->split) return PETSC_FALSE;
    }
  }
  mv->type = MOVE_COLLAPSE;
  mv->h    = h;
  mv->keep = keep;
  mv->rem  = rem;
  for (int d = 0; d < 3; d++) mv->w[d] = w[d];
  return PETSC_TRUE;
}

PetscErrorCode RMPlanCollapses(RM *r, const PlanParams *pp, Move **moves, PetscInt *nmoves, PetscInt *rtopo, PetscInt *rgeom)
{
  uint8_t  *lock, *cand;
  Move     *mv, *cm;
  PetscInt  n = 0, nm = 0, ncand = 0;
  PetscInt  nbk[RM_MAXRING];
  int       ok_[RM_MAXRING][3];

  PetscFunctionBeginUser;
  *rtopo = *rgeom = 0;
  PetscCall(PetscCalloc1(3 * r->nf + 1, &cand));
  PetscCall(PetscCalloc1(r->nv + 1, &lock));
  /* short edges, and the shortest edge of each tiny face */
  for (PetscInt h = 0; h < 3 * r->nf; h++) {
    const PetscInt t = r->twin[h];
    PetscReal      pa[3], pb[3];
    if (r->fv[h - h % 3] < 0 || (t >= 0 && t < h) || pp->collapse <= 0) continue;
    RMCorner(r, h, NULL, pa);
    RMCorner(r, ErmHalfedgeNext(h), NULL, pb);
    if (Dist(pa, pb) < pp->collapse) cand[h] = 1;
  }
  if (pp->weed_area > 0)
    for (PetscInt f = 0; f < r->nf; f++) {
      PetscReal p[3][3], nn[3], lmin = PETSC_MAX_REAL;
      PetscInt  hmin = -1;
      if (r->fv[3 * f] < 0) continue;
      for (int c = 0; c < 3; c++) RMCorner(r, 3 * f + c, NULL, p[c]);
      TriNormal(p[0], p[1], p[2], nn);
      if (!(0.5 * Norm(nn) < pp->weed_area)) continue;
      for (int c = 0; c < 3; c++) {
        PetscReal l = Dist(p[c], p[(c + 1) % 3]);
        if (l < lmin) {
          lmin = l;
          hmin = 3 * f + c;
        }
      }
      if (r->twin[hmin] >= 0 && r->twin[hmin] < hmin) hmin = r->twin[hmin];
      cand[hmin] = 1;
    }
  for (PetscInt h = 0; h < 3 * r->nf; h++) ncand += cand[h];
  PetscCall(PetscMalloc1(ncand + r->ns + 1, &mv));
  if (pp->halfedge) {
    /* coarsening: most edges are candidates; check them in the order of their length, and only
       those the locks leave (Schwarz P level 5: the checks of all took 3.5 s a hierarchy). Two
       collapses are independent when neither's ends are in the other's rings and they share no
       opposite corner: each renames the faces of its removed end only, and a corner loses one
       neighbour per collapse (disjoint rings, as the remesher needs, let one in 16 vertices go a
       batch, and the rebuilds after each batch took half the coarsening). */
    EdgeKey *ek;
    uint8_t *endp, *corner;
    PetscInt nc = 0;
    PetscCall(PetscMalloc1(ncand + 1, &ek));
    PetscCall(PetscCalloc2(r->nv + 1, &endp, r->nv + 1, &corner));
    for (PetscInt h = 0; h < 3 * r->nf; h++) {
      PetscReal pa[3], pb[3];
      if (!cand[h]) continue;
      RMCorner(r, h, NULL, pa);
      RMCorner(r, ErmHalfedgeNext(h), NULL, pb);
      ek[nc].h     = h;
      ek[nc++].key = Dist(pa, pb);
    }
    qsort(ek, nc, sizeof(EdgeKey), EdgeKeyCompare);
    for (PetscInt i = 0; i < nc; i++) {
      PetscBool      topo, free_ = PETSC_TRUE;
      PetscInt       vs[2 * RM_MAXRING + 2], nvs = 0;
      const PetscInt h = ek[i].h, t = r->twin[h], a = r->fv[h], b = r->fv[ErmHalfedgeNext(h)];
      const PetscInt c = r->fv[ErmHalfedgePrev(h)], d = t >= 0 ? r->fv[ErmHalfedgePrev(t)] : c;
      if (lock[a] || lock[b] || corner[c] || corner[d]) continue;
      for (int e = 0; e < 2 && free_; e++) {
        PetscInt k = RMRing(r, e ? b : a, nbk, ok_);
        for (PetscInt j = 0; j < k; j++) vs[nvs++] = nbk[j];
        if (k < 0) free_ = PETSC_FALSE;
      }
      for (PetscInt j = 0; j < nvs && free_; j++)
        if (endp[vs[j]]) free_ = PETSC_FALSE;
      if (!free_) continue;
      if (!RMCollapseCheck(r, pp, h, &mv[n], &topo)) {
        if (topo) (*rtopo)++;
        else (*rgeom)++;
        continue;
      }
      mv[n++].key = ek[i].key;
      for (PetscInt j = 0; j < nvs; j++) lock[vs[j]] = 1;
      endp[a] = endp[b] = lock[a] = lock[b] = 1;
      corner[c] = corner[d] = 1;
    }
    PetscCall(PetscFree2(endp, corner));
    PetscCall(ErmFreeArrays(&lock, &cand, &ek, NULL));
    *moves  = mv;
    *nmoves = n;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  for (PetscInt h = 0; h < 3 * r->nf; h++) {
    PetscBool  topo;
    PetscReal  pa[3], pb[3];
    if (!cand[h]) continue;
    if (!RMCollapseCheck(r, pp, h, &mv[n], &topo)) {
      if (topo) (*rtopo)++;
      else (*rgeom)++;
      continue;
    }
    RMCorner(r, h, NULL, pa);
    RMCorner(r, ErmHalfedgeNext(h), NULL, pb);
    mv[n++].key = Dist(pa, pb);
  }
  /* tubule segments: remove a pure-tubule vertex of degree 2 */
  for (PetscInt s = 0; s < r->ns; s++) {
    PetscReal p[2][3];
    PetscInt  a, b, keep, rem;
    PetscBool ea, eb;
    if (r->sv[2 * s] < 0 || pp->collapse <= 0) continue;
    for (int e = 0; e < 2; e++)
      for (int d = 0; d < 3; d++) p[e][d] = r->x[3 * r->sv[2 * s + e] + d] + r->L[d] * r->so[6 * s + 3 * e + d];
    if (!(Dist(p[0], p[1]) < pp->collapse)) continue;
    a  = r->sv[2 * s];
    b  = r->sv[2 * s + 1];
    ea = (PetscBool)(r->sdeg[a] == 2 && !(r->flags[a] & ERM_VERTEX_SHEET) && !r->fixed[a]);
    eb = (PetscBool)(r->sdeg[b] == 2 && !(r->flags[b] & ERM_VERTEX_SHEET) && !r->fixed[b]);
    if ((!ea && !eb) || a == b || r->tsegs[r->troot[a]] <= 3) {
      (*rtopo)++;
      continue;
    }
    keep = eb ? a : b;
    rem  = keep == a ? b : a;
    for (int d = 0; d < 3; d++) {
      const int wd = r->so[6 * s + 3 + d] - r->so[6 * s + d];
      mv[n].w[d]   = keep == a ? wd : -wd;
    }
    for (int d = 0; d < 3; d++) {
      const PetscReal xk = r->x[3 * keep + d], xr = r->x[3 * rem + d] + r->L[d] * mv[n].w[d];
      mv[n].pnew[d] = (ea && eb) ? 0.5 * (xk + xr) : xk;
    }
    mv[n].type  = MOVE_COLLAPSE_SEGMENT;
    mv[n].h     = s;
    mv[n].keep  = keep;
    mv[n].rem   = rem;
    mv[n++].key = Dist(p[0], p[1]);
  }
  qsort(mv, n, sizeof(Move), MoveCompare);
  /* independent moves: each locks keep, rem and their rings, and needs them all unlocked */
  PetscCall(PetscMalloc1(n + 1, &cm));
  for (PetscInt i = 0; i < n; i++) {
    PetscInt  vs[2 * RM_MAXRING + 2], nvs = 0;
    PetscBool free_ = PETSC_TRUE;
    vs[nvs++] = mv[i].keep;
    vs[nvs++] = mv[i].rem;
    if (mv[i].type == MOVE_COLLAPSE) {
      for (int e = 0; e < 2; e++) {
        PetscInt k = RMRing(r, e ? mv[i].rem : mv[i].keep, nbk, ok_);
        for (PetscInt j = 0; j < k; j++) vs[nvs++] = nbk[j];
      }
    } else {
      for (PetscInt g = 0; g < r->ns; g++)
        if (r->sv[2 * g] >= 0 && (r->sv[2 * g] == mv[i].rem || r->sv[2 * g + 1] == mv[i].rem)) {
          vs[nvs++] = r->sv[2 * g];
          vs[nvs++] = r->sv[2 * g + 1];
        }
    }
    for (PetscInt j = 0; j < nvs && free_; j++)
      if (lock[vs[j]]) free_ = PETSC_FALSE;
    if (!free_) continue;
    for (PetscInt j = 0; j < nvs; j++) lock[vs[j]] = 1;
    cm[nm++] = mv[i];
  }
  PetscCall(ErmFreeArrays(&mv, &lock, &cand, NULL));
  *moves  = cm;
  *nmoves = nm;
  PetscFunctionReturn(PETSC_SUCCESS);
}
