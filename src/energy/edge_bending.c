/* edge_bending: a bending rigidity of the free edges, kappa_e/2 Oint (k_g - k0)^2 ds, with k_g the
   geodesic curvature of the edge in its sheet and k0 a preferred one (the edge term of the
   Terasaki/Guven ramp model; docs/model.md, "Tubule and edge bending"). Off by default
   (-edge_bending_kappa 0).

   At a free-edge vertex v the integrated geodesic curvature is the turning angle in the surface,
   kappa_v = pi - (sum of v's corner angles) (the same discrete Gauss-Bonnet as the gauss term: sum
   kappa_v = Oint k_g ds exactly), and the dual length is s_v = (l_prev + l_next)/2 over v's two free
   edges. With k_g ~ kappa_v / s_v,
     e_v = kappa_e/2 (kappa_v - k0 s_v)^2 / s_v = kappa_e/2 kappa_v^2/s_v - kappa_e k0 kappa_v + kappa_e/2 k0^2 s_v.
   kappa_v > 0 where the edge turns towards its sheet (a disc's rim: k_g = 1/R), < 0 around a hole.
   Exact derivatives from the corner-angle and segment-length kernels by the chain rule in
   (kappa_v, s_v): F_k = k kappa/s - k k0, F_s = -k kappa^2/(2 s^2) + k k0^2/2, F_kk = k/s,
   F_ks = -k kappa/s^2, F_ss = k kappa^2/s^3. e_v couples v's whole fan (static cliques). */
#include <ermorph/private/energyimpl.h>
#include <ermorph/private/kernels/angle.h>
#include <ermorph/private/kernels/segment.h>

#define ERM_EDGE_MAX_FAN 32

typedef struct {
  PetscReal kappa, k0;
  PetscInt  nv, *vert; /* owned free-edge vertices */
} ErmEdgeBending;

/* The fan of free-edge vertex v: fh[j] the half-edge out of v in its j-th face, from the free
   edge v -> next (fh[0]) to the face whose edge prev -> v is free (fh[nf-1]); slot_v[] the distinct
   vertices (slot 0 = v). False if the fan is larger than ERM_EDGE_MAX_FAN. */
static PetscBool ErmEdgeFan(ErmMesh m, PetscInt v, PetscInt *nf, PetscInt fh[], PetscInt *nslot, PetscInt slot_v[])
{
  PetscInt h = m->v_he[v];

  *nf       = 0;
  *nslot    = 1;
  slot_v[0] = v;
  while (h >= 0) {
    if (*nf >= ERM_EDGE_MAX_FAN || *nslot + 2 > ERM_EDGE_MAX_FAN) return PETSC_FALSE;
    fh[(*nf)++] = h;
    for (int k = 1; k < 3; k++) {
      const PetscInt u    = m->fv[h - h % 3 + (h % 3 + k) % 3];
      PetscBool      seen = PETSC_FALSE;
      for (PetscInt i = 0; i < *nslot && !seen; i++) seen = slot_v[i] == u ? PETSC_TRUE : PETSC_FALSE;
      if (!seen) slot_v[(*nslot)++] = u;
    }
    h = m->he_twin[ErmHalfedgePrev(h)];
  }
  return PETSC_TRUE;
}

static PetscInt ErmEdgeSlot(PetscInt nslot, const PetscInt slot_v[], PetscInt u)
{
  for (PetscInt i = 0; i < nslot; i++)
    if (slot_v[i] == u) return i;
  return -1;
}

/* kappa_v, s_v and their gradients (3 nslot) and, if Hk, Hs, Hessians (3 nslot square). */
static void ErmEdgeCurvature(ErmMesh m, const PetscReal x[], PetscInt nf, const PetscInt fh[], PetscInt nslot, const PetscInt slot_v[], PetscReal *kap, PetscReal *s, PetscReal gk[], PetscReal gs[], PetscReal Hk[], PetscReal Hs[])
{
  const PetscInt N = 3 * nslot;

  *kap = PETSC_PI;
  *s   = 0;
  for (PetscInt i = 0; i < N; i++) gk[i] = gs[i] = 0;
  if (Hk)
    for (PetscInt i = 0; i < N * N; i++) Hk[i] = Hs[i] = 0;
  for (PetscInt j = 0; j < nf; j++) {
    const PetscInt f = fh[j] / 3, c0 = fh[j] % 3;
    PetscReal      p[3][3], th, g[9], H[81];
    PetscInt       sl[3];
    ErmFaceCorners(m, x, f, p);
    for (int k = 0; k < 3; k++) sl[k] = ErmEdgeSlot(nslot, slot_v, m->fv[3 * f + k]);
    ErmTriangleCornerAngleGradient(p, c0, &th, g);
    *kap -= th;
    for (int k = 0; k < 3; k++)
      for (int d = 0; d < 3; d++) gk[3 * sl[k] + d] -= g[3 * k + d];
    if (Hk) {
      ErmTriangleCornerAngleHessian(p, c0, H);
      for (int k = 0; k < 3; k++)
        for (int l = 0; l < 3; l++)
          for (int d = 0; d < 3; d++)
            for (int e = 0; e < 3; e++) Hk[(3 * sl[k] + d) * N + 3 * sl[l] + e] -= H[(3 * k + d) * 9 + 3 * l + e];
    }
    /* the free edges: v -> next in the first face, prev -> v in the last */
    for (int side = 0; side < 2; side++) {
      PetscReal q[2][3], l, gl[6], Hl[36];
      int       ka, kb;
      if ((side == 0 && j != 0) || (side == 1 && j != nf - 1)) continue;
      ka = side == 0 ? c0 : (c0 + 2) % 3;
      kb = side == 0 ? (c0 + 1) % 3 : c0;
      for (int d = 0; d < 3; d++) q[0][d] = p[ka][d], q[1][d] = p[kb][d];
      ErmSegmentLengthDerivatives(q, &l, gl, Hl);
      *s += 0.5 * l;
      for (int d = 0; d < 3; d++) {
        gs[3 * sl[ka] + d] += 0.5 * gl[d];
        gs[3 * sl[kb] + d] += 0.5 * gl[3 + d];
      }
      if (Hs)
        for (int a = 0; a < 2; a++)
          for (int b = 0; b < 2; b++)
            for (int d = 0; d < 3; d++)
              for (int e = 0; e < 3; e++) Hs[(3 * sl[a ? kb : ka] + d) * N + 3 * sl[b ? kb : ka] + e] += 0.5 * Hl[(3 * a + d) * 6 + 3 * b + e];
    }
  }
}

static PetscErrorCode ErmEdgeBendingSetFromOptions(ErmTerm t)
{
  ErmEdgeBending *eb = (ErmEdgeBending *)t->data;

  PetscFunctionBeginUser;
  PetscOptionsBegin(t->comm, t->prefix, "Energy term edge_bending (docs/model.md)", "ErmEnergy");
  PetscCall(PetscOptionsReal("-edge_bending_kappa", "Edge bending rigidity kappa_e: kappa_e/2 Oint (k_g - k0)^2 ds over the free edges (0: off)", "ErmEnergy", eb->kappa, &eb->kappa, NULL));
  PetscCall(PetscOptionsReal("-edge_bending_curvature", "Preferred geodesic curvature k0 of the free edges (> 0: turning towards the sheet)", "ErmEnergy", eb->k0, &eb->k0, NULL));
  PetscOptionsEnd();
  PetscCall(ErmTermCheckFinite(t, "-edge_bending_kappa", eb->kappa));
  PetscCall(ErmTermCheckFinite(t, "-edge_bending_curvature", eb->k0));
  PetscCheck(eb->kappa >= 0, t->comm, PETSC_ERR_ARG_OUTOFRANGE, "-edge_bending_kappa %g: a bending rigidity must be >= 0", (double)eb->kappa);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Built when kappa_e != 0 and the sheets have free edges. */
static PetscErrorCode ErmEdgeBendingNeeded(ErmTerm t, ErmMesh m, PetscBool *needed)
{
  PetscInt nbe;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetSizes(m, NULL, NULL, &nbe, NULL));
  *needed = ((ErmEdgeBending *)t->data)->kappa != 0 && nbe > 0 ? PETSC_TRUE : PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmEdgeBendingSetUp(ErmTerm t, ErmMesh m)
{
  ErmEdgeBending *eb = (ErmEdgeBending *)t->data;
  PetscInt       *off, *cl, fh[ERM_EDGE_MAX_FAN], nf, nslot;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(m->nv_owned + 1, &eb->vert));
  eb->nv = 0;
  for (PetscInt v = 0; v < m->nv_owned; v++)
    if ((m->vflags[v] & ERM_VERTEX_EDGE) && (m->vflags[v] & ERM_VERTEX_SHEET)) eb->vert[eb->nv++] = v;
  PetscCall(PetscMalloc2(eb->nv + 1, &off, ERM_EDGE_MAX_FAN * eb->nv + 1, &cl));
  off[0] = 0;
  for (PetscInt i = 0; i < eb->nv; i++) {
    PetscCheck(ErmEdgeFan(m, eb->vert[i], &nf, fh, &nslot, &cl[off[i]]), PETSC_COMM_SELF, PETSC_ERR_SUP, "edge_bending: free-edge vertex %" PetscInt_FMT " has more than %d faces or neighbours", eb->vert[i] + 1, ERM_EDGE_MAX_FAN);
    off[i + 1] = off[i] + nslot;
  }
  PetscCall(ErmTermSetCliques(t, m, eb->nv, off, cl));
  PetscCall(PetscFree2(off, cl));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmEdgeBendingReset(ErmTerm t)
{
  ErmEdgeBending *eb = (ErmEdgeBending *)t->data;

  PetscFunctionBeginUser;
  PetscCall(PetscFree(eb->vert));
  eb->nv = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmEdgeBendingEnergyGradient(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal *E, PetscReal grad[])
{
  ErmEdgeBending *eb = (ErmEdgeBending *)t->data;
  const PetscReal k = eb->kappa, k0 = eb->k0;

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < eb->nv; i++) {
    PetscInt  fh[ERM_EDGE_MAX_FAN], slot_v[ERM_EDGE_MAX_FAN], nf, nslot;
    PetscReal kap, s, gk[3 * ERM_EDGE_MAX_FAN], gs[3 * ERM_EDGE_MAX_FAN], Fk, Fs;
    (void)ErmEdgeFan(m, eb->vert[i], &nf, fh, &nslot, slot_v);
    ErmEdgeCurvature(m, x, nf, fh, nslot, slot_v, &kap, &s, gk, gs, NULL, NULL);
    if (!(s > 0) || PetscIsInfOrNanReal(kap)) {
      PetscCall(PetscSNPrintf(t->bad, sizeof(t->bad), "free-edge vertex %" PetscInt_FMT " has a degenerate face or edge", eb->vert[i] + 1));
      PetscFunctionReturn(PETSC_SUCCESS);
    }
    *E += 0.5 * k * kap * kap / s - k * k0 * kap + 0.5 * k * k0 * k0 * s;
    if (!grad) continue;
    Fk = k * kap / s - k * k0;
    Fs = -0.5 * k * kap * kap / (s * s) + 0.5 * k * k0 * k0;
    for (PetscInt a = 0; a < nslot; a++)
      for (int d = 0; d < 3; d++) grad[3 * slot_v[a] + d] += Fk * gk[3 * a + d] + Fs * gs[3 * a + d];
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmEdgeBendingHessian(ErmTerm t, ErmMesh m, const PetscReal x[], Mat H)
{
  ErmEdgeBending *eb = (ErmEdgeBending *)t->data;
  const PetscReal k = eb->kappa, k0 = eb->k0;
  PetscReal      *Hk, *Hs, *Hv;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc3(PetscSqr(3 * ERM_EDGE_MAX_FAN), &Hk, PetscSqr(3 * ERM_EDGE_MAX_FAN), &Hs, PetscSqr(3 * ERM_EDGE_MAX_FAN), &Hv));
  for (PetscInt i = 0; i < eb->nv; i++) {
    PetscInt  fh[ERM_EDGE_MAX_FAN], slot_v[ERM_EDGE_MAX_FAN], nf, nslot, N;
    PetscReal kap, s, gk[3 * ERM_EDGE_MAX_FAN], gs[3 * ERM_EDGE_MAX_FAN], Fk, Fs, Fkk, Fks, Fss;
    (void)ErmEdgeFan(m, eb->vert[i], &nf, fh, &nslot, slot_v);
    ErmEdgeCurvature(m, x, nf, fh, nslot, slot_v, &kap, &s, gk, gs, Hk, Hs);
    if (!(s > 0) || PetscIsInfOrNanReal(kap)) continue;
    N   = 3 * nslot;
    Fk  = k * kap / s - k * k0;
    Fs  = -0.5 * k * kap * kap / (s * s) + 0.5 * k * k0 * k0;
    Fkk = k / s;
    Fks = -k * kap / (s * s);
    Fss = k * kap * kap / (s * s * s);
    for (PetscInt r = 0; r < N; r++)
      for (PetscInt c = 0; c < N; c++) Hv[r * N + c] = Fkk * gk[r] * gk[c] + Fks * (gk[r] * gs[c] + gs[r] * gk[c]) + Fss * gs[r] * gs[c] + Fk * Hk[r * N + c] + Fs * Hs[r * N + c];
    PetscCall(ErmMatAddBlocks(H, nslot, slot_v, Hv));
  }
  PetscCall(PetscFree3(Hk, Hs, Hv));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmEdgeBendingView(ErmTerm t, PetscViewer viewer)
{
  PetscFunctionBeginUser;
  PetscCall(PetscViewerASCIIPrintf(viewer, "%" PetscInt_FMT " owned free-edge vertices; turning angle pi - sum of corner angles over the dual edge length\n", ((ErmEdgeBending *)t->data)->nv));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermCreate_EdgeBending(ErmTerm t)
{
  ErmEdgeBending *eb;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&eb));
  t->data = eb;
  PetscCall(ErmTermAddCoefficient(t, "edge_bending_kappa", &eb->kappa));
  PetscCall(ErmTermAddCoefficient(t, "edge_bending_curvature", &eb->k0));
  t->coupling = ERM_COUPLING_FACE;
  t->hessian_blocks = PETSC_TRUE;
  t->ops      = (ErmTermOps){.setfromoptions = ErmEdgeBendingSetFromOptions, .needed = ErmEdgeBendingNeeded, .setup = ErmEdgeBendingSetUp, .reset = ErmEdgeBendingReset, .energy_gradient = ErmEdgeBendingEnergyGradient, .hessian = ErmEdgeBendingHessian, .view = ErmEdgeBendingView, .destroy = ErmEdgeBendingReset};
  PetscFunctionReturn(PETSC_SUCCESS);
}
