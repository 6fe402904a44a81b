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
#include "selfavoid_internal.h"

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

PetscErrorCode ErmSelfavoidGetHits(ErmEnergy e, const PetscInt **face, const int **shift, const PetscReal **tt)
{
  PetscFunctionBeginUser;
  for (PetscInt k = 0; k < e->nterms; k++) {
    const ErmSelfavoid *sa = (const ErmSelfavoid *)e->terms[k]->data;
    if (strcmp(e->terms[k]->name, "selfavoid")) continue;
    PetscCheck(sa->valid, PETSC_COMM_SELF, PETSC_ERR_ARG_WRONGSTATE, "selfavoid has not searched");
    *face  = sa->hit_f;
    *shift = sa->hit_s;
    *tt    = sa->hit_t;
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  SETERRQ(PETSC_COMM_SELF, PETSC_ERR_ARG_WRONGSTATE, "no selfavoid term");
}

/* ---------------------------------------------------------------- setup */

static PetscErrorCode ErmSelfavoidAllocate(ErmTerm t, ErmMesh m)
{
  ErmSelfavoid *sa = (ErmSelfavoid *)t->data;
  PetscInt     *fill;

  PetscFunctionBeginUser;
  if (sa->vf_off) PetscFunctionReturn(PETSC_SUCCESS);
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
  PetscInt      builds;

  PetscFunctionBeginUser;
  PetscCall(ErmSelfavoidGetBuildCount(&builds));
  PetscCall(PetscViewerASCIIPrintf(viewer, "cutoff %g, exclude %" PetscInt_FMT " rings; cell list %" PetscInt_FMT " x %" PetscInt_FMT " x %" PetscInt_FMT " bins of %.4g x %.4g x %.4g, built %" PetscInt_FMT " times in this process\n", (double)sa->cutoff, sa->o.exclude, sa->nb[0], sa->nb[1], sa->nb[2], (double)sa->w[0], (double)sa->w[1], (double)sa->w[2], builds));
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
