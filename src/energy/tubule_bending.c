/* tubule_bending: a bending rigidity of the tubules, kappa_t/2 Int k^2 ds (docs/model.md,
   "Tubule and edge bending"). Off by default (-tubule_bending_kappa 0).

   At a tubule vertex v with exactly two segments, a = x_v - x_u and b = x_w - x_v along the curve:
   the discrete curvature binormal of Bergou et al. (discrete elastic rods), |kb| = 2 tan(phi/2),
   phi the turning angle, squared:
     q = |kb|^2 = 4 (|a||b| - a.b) / (|a||b| + a.b),
   over the dual length s = (|a| + |b|)/2:  e_v = kappa_t/2 q / s. q is smooth at phi = 0 (a
   straight tubule), unlike phi^2 through atan2, and tends to phi^2; on a circle of radius R with
   N segments sum e_v -> kappa_t/2 2 pi / R with error O(1/N^2). Ends (one segment) and branch
   points (three or more) carry no curvature.

   Exact derivatives by the chain rule on p = |a||b|, c = a.b, D = p + c, q = 4 - 8 c / D:
     q_p = 8c/D^2, q_c = -8p/D^2, q_pp = -16c/D^3, q_pc = 8/D^2 - 16c/D^3, q_cc = 16p/D^3,
   and e = F(q, s): F_q = k/(2s), F_s = -k q/(2 s^2), F_qs = -k/(2 s^2), F_ss = k q/s^3, F_qq = 0. */
#include <ermorph/private/energyimpl.h>

typedef struct {
  PetscReal kappa;
  PetscInt  nv;         /* interior curve vertices, owned */
  PetscInt *vert, *seg; /* per interior vertex: the vertex and its two segments */
} ErmTubuleBending;

/* e and, if g, its gradient (6) and, if H, Hessian (6x6, row-major) in (a, b). False if the curve
   folds back (a.b <= -|a||b|) or a segment has zero length. */
static PetscBool ErmTubuleBendingKernel(PetscReal k, const PetscReal a[3], const PetscReal b[3], PetscReal *e, PetscReal g[6], PetscReal H[36])
{
  const PetscReal la = PetscSqrtReal(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]), lb = PetscSqrtReal(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
  const PetscReal c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2], p = la * lb, D = p + c, s = 0.5 * (la + lb);
  PetscReal       q, ah[3], bh[3], gp[6], gc[6], gs[6], gq[6], Hp[36] = {0}, Hs[36] = {0}, Hq[36];
  PetscReal       qp, qc, qpp, qpc, qcc, Fq, Fs, Fqs, Fss;

  if (!(la > 0) || !(lb > 0) || !(D > 1e-14 * p)) return PETSC_FALSE;
  q  = 4 - 8 * c / D;
  *e = 0.5 * k * q / s;
  if (!g) return PETSC_TRUE;
  for (int d = 0; d < 3; d++) {
    ah[d]     = a[d] / la;
    bh[d]     = b[d] / lb;
    gp[d]     = lb * ah[d];
    gp[3 + d] = la * bh[d];
    gc[d]     = b[d];
    gc[3 + d] = a[d];
    gs[d]     = 0.5 * ah[d];
    gs[3 + d] = 0.5 * bh[d];
  }
  qp = 8 * c / (D * D);
  qc = -8 * p / (D * D);
  Fq = 0.5 * k / s;
  Fs = -0.5 * k * q / (s * s);
  for (int i = 0; i < 6; i++) {
    gq[i] = qp * gp[i] + qc * gc[i];
    g[i]  = Fq * gq[i] + Fs * gs[i];
  }
  if (!H) return PETSC_TRUE;
  qpp = -16 * c / (D * D * D);
  qpc = 8 / (D * D) - 16 * c / (D * D * D);
  qcc = 16 * p / (D * D * D);
  Fqs = -0.5 * k / (s * s);
  Fss = k * q / (s * s * s);
  /* Hessians of |a| and |b| (I - u u^T)/|u| on their blocks; p adds the cross blocks a^ b^T */
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      const PetscReal Ia = ((i == j) - ah[i] * ah[j]) / la, Ib = ((i == j) - bh[i] * bh[j]) / lb;
      Hp[i * 6 + j]           = lb * Ia;
      Hp[(3 + i) * 6 + 3 + j] = la * Ib;
      Hp[i * 6 + 3 + j]       = ah[i] * bh[j];
      Hp[(3 + i) * 6 + j]     = bh[i] * ah[j];
      Hs[i * 6 + j]           = 0.5 * Ia;
      Hs[(3 + i) * 6 + 3 + j] = 0.5 * Ib;
    }
  for (int i = 0; i < 6; i++)
    for (int j = 0; j < 6; j++) {
      const PetscReal Hc = (i < 3) != (j < 3) && i % 3 == j % 3 ? 1 : 0; /* d2(a.b) */
      Hq[i * 6 + j]      = qpp * gp[i] * gp[j] + qpc * (gp[i] * gc[j] + gc[i] * gp[j]) + qcc * gc[i] * gc[j] + qp * Hp[i * 6 + j] + qc * Hc;
    }
  for (int i = 0; i < 6; i++)
    for (int j = 0; j < 6; j++) H[i * 6 + j] = Fqs * (gq[i] * gs[j] + gs[i] * gq[j]) + Fss * gs[i] * gs[j] + Fq * Hq[i * 6 + j] + Fs * Hs[i * 6 + j];
  return PETSC_TRUE;
}

/* The vertices (u, v, w) of interior vertex i: u across its first segment, w across its second. */
static void ErmTubuleBendingVertices(ErmMesh m, const ErmTubuleBending *tb, PetscInt i, PetscInt vw[3])
{
  const PetscInt v = tb->vert[i], s0 = tb->seg[2 * i], s1 = tb->seg[2 * i + 1];

  vw[0] = m->sv[2 * s0] == v ? m->sv[2 * s0 + 1] : m->sv[2 * s0];
  vw[1] = v;
  vw[2] = m->sv[2 * s1] == v ? m->sv[2 * s1 + 1] : m->sv[2 * s1];
}

/* ... and the edge vectors a = x_v - x_u, b = x_w - x_v, unwrapped along the segments. */
static void ErmTubuleBendingVectors(ErmMesh m, const ErmTubuleBending *tb, const PetscReal x[], PetscInt i, PetscInt vw[3], PetscReal a[3], PetscReal b[3])
{
  PetscReal q[2][3];

  ErmTubuleBendingVertices(m, tb, i, vw);
  for (int k = 0; k < 2; k++) {
    const PetscInt s = tb->seg[2 * i + k], end = m->sv[2 * s] == vw[1] ? 0 : 1;
    ErmSegmentEnds(m, x, s, q);
    for (int d = 0; d < 3; d++) {
      const PetscReal dv = q[1 - end][d] - q[end][d]; /* from v to the other end */
      if (k == 0)
        a[d] = -dv;
      else
        b[d] = dv;
    }
  }
}

static PetscErrorCode ErmTubuleBendingSetFromOptions(ErmTerm t)
{
  PetscFunctionBeginUser;
  PetscCall(ErmTermOptionsReal(t, "Energy term tubule_bending (docs/model.md)", "-tubule_bending_kappa", "Tubule bending rigidity kappa_t: kappa_t/2 Int k^2 ds over the tubules (0: off)", &((ErmTubuleBending *)t->data)->kappa));
  PetscCheck(((ErmTubuleBending *)t->data)->kappa >= 0, t->comm, PETSC_ERR_ARG_OUTOFRANGE, "-tubule_bending_kappa %g: a bending rigidity must be >= 0", (double)((ErmTubuleBending *)t->data)->kappa);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Built when kappa_t != 0 and there are tubule segments. */
static PetscErrorCode ErmTubuleBendingNeeded(ErmTerm t, ErmMesh m, PetscBool *needed)
{
  PetscFunctionBeginUser;
  *needed = ((ErmTubuleBending *)t->data)->kappa != 0 && m->ns_global > 0 ? PETSC_TRUE : PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The owned vertices with exactly two segments, and their cliques (u, v, w). */
static PetscErrorCode ErmTubuleBendingSetUp(ErmTerm t, ErmMesh m)
{
  ErmTubuleBending *tb = (ErmTubuleBending *)t->data;
  PetscInt         *deg, *at, *fill, *off, *cl;

  PetscFunctionBeginUser;
  PetscCall(PetscCalloc3(m->nv, &deg, m->nv, &at, m->nv, &fill));
  for (PetscInt s = 0; s < m->ns; s++) deg[m->sv[2 * s]]++, deg[m->sv[2 * s + 1]]++;
  tb->nv = 0;
  for (PetscInt v = 0; v < m->nv_owned; v++) tb->nv += deg[v] == 2;
  PetscCall(PetscMalloc2(tb->nv, &tb->vert, 2 * tb->nv, &tb->seg));
  tb->nv = 0;
  for (PetscInt v = 0; v < m->nv; v++) at[v] = -1;
  for (PetscInt v = 0; v < m->nv_owned; v++)
    if (deg[v] == 2) at[v] = tb->nv, tb->vert[tb->nv++] = v;
  for (PetscInt s = 0; s < m->ns; s++)
    for (int k = 0; k < 2; k++) {
      const PetscInt i = at[m->sv[2 * s + k]];
      if (i >= 0) tb->seg[2 * i + fill[i]++] = s;
    }
  PetscCall(PetscFree3(deg, at, fill));
  PetscCall(PetscMalloc2(tb->nv + 1, &off, 3 * tb->nv + 1, &cl));
  for (PetscInt i = 0; i <= tb->nv; i++) off[i] = 3 * i;
  for (PetscInt i = 0; i < tb->nv; i++) ErmTubuleBendingVertices(m, tb, i, &cl[3 * i]);
  PetscCall(ErmTermSetCliques(t, m, tb->nv, off, cl));
  PetscCall(PetscFree2(off, cl));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmTubuleBendingReset(ErmTerm t)
{
  ErmTubuleBending *tb = (ErmTubuleBending *)t->data;

  PetscFunctionBeginUser;
  PetscCall(PetscFree2(tb->vert, tb->seg));
  tb->nv = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmTubuleBendingEnergyGradient(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal *E, PetscReal grad[])
{
  ErmTubuleBending *tb = (ErmTubuleBending *)t->data;

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < tb->nv; i++) {
    PetscInt  vw[3];
    PetscReal a[3], b[3], e, g[6];
    ErmTubuleBendingVectors(m, tb, x, i, vw, a, b);
    if (!ErmTubuleBendingKernel(tb->kappa, a, b, &e, grad ? g : NULL, NULL)) {
      PetscCall(PetscSNPrintf(t->bad, sizeof(t->bad), "the tubule folds back on itself at vertex %" PetscInt_FMT, vw[1] + 1));
      PetscFunctionReturn(PETSC_SUCCESS);
    }
    *E += e;
    if (!grad) continue;
    for (int d = 0; d < 3; d++) { /* a = x_v - x_u, b = x_w - x_v */
      grad[3 * vw[0] + d] -= g[d];
      grad[3 * vw[1] + d] += g[d] - g[3 + d];
      grad[3 * vw[2] + d] += g[3 + d];
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmTubuleBendingHessian(ErmTerm t, ErmMesh m, const PetscReal x[], Mat H)
{
  ErmTubuleBending *tb = (ErmTubuleBending *)t->data;
  /* d(a, b)/d(x_u, x_v, x_w): a = -u + v, b = -v + w */
  const PetscReal T[2][3] = {{-1, 1, 0}, {0, -1, 1}};

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < tb->nv; i++) {
    PetscInt  vw[3];
    PetscReal a[3], b[3], e, g[6], H6[36], H9[81];
    ErmTubuleBendingVectors(m, tb, x, i, vw, a, b);
    if (!ErmTubuleBendingKernel(tb->kappa, a, b, &e, g, H6)) continue;
    for (int ri = 0; ri < 3; ri++)
      for (int ci = 0; ci < 3; ci++)
        for (int d1 = 0; d1 < 3; d1++)
          for (int d2 = 0; d2 < 3; d2++) {
            PetscReal h = 0;
            for (int al = 0; al < 2; al++)
              for (int be = 0; be < 2; be++) h += T[al][ri] * T[be][ci] * H6[(3 * al + d1) * 6 + 3 * be + d2];
            H9[(3 * ri + d1) * 9 + 3 * ci + d2] = h;
          }
    PetscCall(ErmMatAddBlocks(H, 3, vw, H9));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmTubuleBendingView(ErmTerm t, PetscViewer viewer)
{
  PetscFunctionBeginUser;
  PetscCall(PetscViewerASCIIPrintf(viewer, "%" PetscInt_FMT " owned curve vertices with two segments; |kb|^2 = 4 tan^2(phi/2) over the dual length\n", ((ErmTubuleBending *)t->data)->nv));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermCreate_TubuleBending(ErmTerm t)
{
  ErmTubuleBending *tb;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&tb));
  t->data = tb;
  PetscCall(ErmTermAddCoefficient(t, "tubule_bending_kappa", &tb->kappa));
  t->coupling = ERM_COUPLING_SEGMENT;
  t->hessian_blocks = PETSC_TRUE;
  t->ops      = (ErmTermOps){.setfromoptions = ErmTubuleBendingSetFromOptions, .needed = ErmTubuleBendingNeeded, .setup = ErmTubuleBendingSetUp, .reset = ErmTubuleBendingReset, .energy_gradient = ErmTubuleBendingEnergyGradient, .hessian = ErmTubuleBendingHessian, .view = ErmTubuleBendingView, .destroy = ErmTubuleBendingReset};
  PetscFunctionReturn(PETSC_SUCCESS);
}
