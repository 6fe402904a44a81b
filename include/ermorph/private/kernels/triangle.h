/* Triangle area and its exact derivatives up to third order. Plain C11, no PETSc, double precision.

   Conventions (shared by all kernels in this directory):
   - a triangle is p[3][3] = corners 0,1,2 (already unwrapped across periodic boundaries);
   - a derivative vector is ordered by corner then component: index 3*k + d;
   - a Hessian is a dense row-major 9x9 array of 81 doubles, exactly symmetric (upper triangle
     computed, lower mirrored).

   Formulation. With u = p1 - p0, v = p2 - p0 and s = (alpha, beta, gamma) = (u.u, v.v, u.v),
   D = alpha*beta - gamma^2 = |u x v|^2 and A = f(s) = sqrt(D)/2. Derivatives follow from the chain
   rule: f_i, f_ij, f_ijk are closed-form in s, s is quadratic in (u,v) (ds linear, d2s constant,
   d3s = 0), and (u,v) -> corners by d/dp0 = -(d/du + d/dv), d/dp1 = d/du, d/dp2 = d/dv.
   In (u,v) space (6-vectors, u block first):
     ds_alpha = (2u, 0), ds_beta = (0, 2v), ds_gamma = (v, u),
     d2s_alpha = [[2I,0],[0,0]], d2s_beta = [[0,0],[0,2I]], d2s_gamma = [[0,I],[I,0]].
   D itself is evaluated as |u x v|^2 (identical in exact arithmetic, but without the cancellation
   of alpha*beta - gamma^2, whose relative error grows like eps/sin^2(theta0) for a small or
   nearly flat angle at corner 0; the cross product gives eps/sin(theta0)).

   Degenerate triangles (D = 0) have no derivative: the kernels then return inf/NaN, which
   propagates visibly. Callers must reject degenerate faces before calling.

   The helpers named erm_kern_* are shared with angle.h; they are not part of the API. */
#ifndef ERMORPH_KERNELS_TRIANGLE_H
#define ERMORPH_KERNELS_TRIANGLE_H

#include <math.h>
#include <stddef.h>

/* A loop kernel compiled twice, for AVX2 and the portable baseline, chosen at load time (GCC's
   target_clones on x86-64 Linux; elsewhere the portable one only). AVX2 without FMA rounds each
   operation as the baseline does, so both give the same bits. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
  #define ERM_KERN_CLONES __attribute__((target_clones("avx2", "default")))
#else
  #define ERM_KERN_CLONES
#endif

/* c = a x b */
static inline void erm_kern_cross(const double a[3], const double b[3], double c[3])
{
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

/* a . b */
static inline double erm_kern_dot(const double a[3], const double b[3])
{
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* u = p[k+1] - p[k], v = p[k+2] - p[k] (indices mod 3) */
static inline void erm_kern_edges(const double p[3][3], int k, double u[3], double v[3])
{
  const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
  for (int d = 0; d < 3; d++) {
    u[d] = p[k1][d] - p[k][d];
    v[d] = p[k2][d] - p[k][d];
  }
}

/* n = (p1 - p0) x (p2 - p0): twice the area times the unit normal */
static inline void erm_kern_normal(const double p[3][3], double n[3])
{
  double u[3], v[3];
  erm_kern_edges(p, 0, u, v);
  erm_kern_cross(u, v, n);
}

/* g(corner k) = -(gu + gv), g(corner k+1) = gu, g(corner k+2) = gv */
static inline void erm_kern_uv_to_grad(int k, const double gu[3], const double gv[3], double g[9])
{
  const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
  for (int d = 0; d < 3; d++) {
    g[3 * k + d]  = -(gu[d] + gv[d]);
    g[3 * k1 + d] = gu[d];
    g[3 * k2 + d] = gv[d];
  }
}

/* H = M Huv M^T with M mapping (u,v) to corners (k, k+1, k+2) as above; Huv is symmetric 6x6
   (only its upper triangle is read) and H comes out exactly symmetric */
static inline void erm_kern_uv_to_hess(int k, const double Huv[6][6], double H[81])
{
  const int c[3] = {k, (k + 1) % 3, (k + 2) % 3};
  double    S[6][6];
  for (int a = 0; a < 6; a++)
    for (int b = 0; b < 6; b++) S[a][b] = a <= b ? Huv[a][b] : Huv[b][a];
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++) {
      const double uu = S[a][b], uv = S[a][3 + b], vu = S[3 + a][b], vv = S[3 + a][3 + b];
      const int    i0 = 3 * c[0] + a, i1 = 3 * c[1] + a, i2 = 3 * c[2] + a;
      const int    j0 = 3 * c[0] + b, j1 = 3 * c[1] + b, j2 = 3 * c[2] + b;
      H[9 * i0 + j0] = (uu + uv) + (vu + vv);
      H[9 * i0 + j1] = -(uu + vu);
      H[9 * i0 + j2] = -(uv + vv);
      H[9 * i1 + j1] = uu;
      H[9 * i1 + j2] = uv;
      H[9 * i2 + j2] = vv;
      /* lower blocks (mirrored below for exact symmetry) */
      H[9 * i1 + j0] = -(uu + uv);
      H[9 * i2 + j0] = -(vu + vv);
      H[9 * i2 + j1] = vu;
    }
  for (int i = 0; i < 9; i++)
    for (int j = 0; j < i; j++) H[9 * i + j] = H[9 * j + i];
}

/* G = grad_(u,v) D = sum_i D_i ds_i = (2 beta u - 2 gamma v, 2 alpha v - 2 gamma u), evaluated
   without cancellation as 2 (v x n, n x u) with n = u x v */
static inline void erm_kern_G(const double u[3], const double v[3], const double n[3], double G[6])
{
  erm_kern_cross(v, n, G);
  erm_kern_cross(n, u, G + 3);
  for (int i = 0; i < 6; i++) G[i] *= 2;
}

/* Z = grad^2_(u,v) D = sum_ij D_ij ds_i ds_j^T + sum_i D_i d2s_i:
   Z_uu = 2 beta I - 2 v v^T, Z_vv = 2 alpha I - 2 u u^T, Z_uv = 4 u v^T - 2 v u^T - 2 gamma I (full 6x6) */
static inline void erm_kern_Z(const double u[3], const double v[3], double al, double be, double ga, double Z[6][6])
{
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++) {
      const double id = a == b ? 1.0 : 0.0;
      Z[a][b]         = 2 * (be * id - v[a] * v[b]);
      Z[3 + a][3 + b] = 2 * (al * id - u[a] * u[b]);
      Z[a][3 + b]     = 4 * u[a] * v[b] - 2 * v[a] * u[b] - 2 * ga * id;
      Z[3 + b][a]     = Z[a][3 + b];
    }
}

/* Zw = Z (wu, wv): Zw_u = 2 d_beta u - 2 d_gamma v + 2 beta wu - 2 gamma wv,
   Zw_v = 2 d_alpha v - 2 d_gamma u + 2 alpha wv - 2 gamma wu, d = (2 u.wu, 2 v.wv, v.wu + u.wv) */
static inline void erm_kern_Zw(const double u[3], const double v[3], double al, double be, double ga, const double d[3], const double wu[3], const double wv[3], double Zw[6])
{
  for (int k = 0; k < 3; k++) {
    Zw[k]     = 2 * (d[1] * u[k] - d[2] * v[k] + be * wu[k] - ga * wv[k]);
    Zw[3 + k] = 2 * (d[0] * v[k] - d[2] * u[k] + al * wv[k] - ga * wu[k]);
  }
}

/* area scalars: s = (alpha,beta,gamma), n = u x v, D = |n|^2, r = D^-1/2, G = grad D */
typedef struct {
  double u[3], v[3], n[3];
  double al, be, ga; /* alpha = u.u, beta = v.v, gamma = u.v */
  double D, r;       /* D = |u x v|^2, r = D^-1/2 */
  double G[6];       /* sum_i D_i ds_i */
} ErmKernAreaScalars;

static inline void erm_kern_area_scalars(const double p[3][3], ErmKernAreaScalars *s)
{
  erm_kern_edges(p, 0, s->u, s->v);
  erm_kern_cross(s->u, s->v, s->n);
  s->al = erm_kern_dot(s->u, s->u);
  s->be = erm_kern_dot(s->v, s->v);
  s->ga = erm_kern_dot(s->u, s->v);
  s->D  = erm_kern_dot(s->n, s->n);
  s->r  = 1.0 / sqrt(s->D);
  erm_kern_G(s->u, s->v, s->n, s->G);
}

/* Note on evaluation. With f = sqrt(D)/2 the scalar chain rule gives
     f_i = D_i r/4, f_ij = (1/4)[D_ij r - (1/2) D_i D_j r^3], f_ijk as in the brief (r = D^-1/2),
   and the sums over i,j,k are grouped through D:
     grad A = (r/4) G,  grad^2 A = (r/4) Z - (r^3/8) G G^T,
     d/dp (grad^2 A w) = (3 r^5/16)(G.w) G G^T - (r^3/8)[(Zw) G^T + G (Zw)^T + (G.w) Z] + (r/4) Z'[w],
   with G = sum_i D_i ds_i, Z = sum_ij D_ij ds_i ds_j^T + sum_i D_i d2s_i and
   Z'[w] = sum_ij D_ij (ds_i b_j^T + b_j ds_i^T) + sum_i (sum_j D_ij d_j) d2s_i, b_j = d2s_j w,
   d_j = ds_j.w. Term by term this is the same sum, but G = 2 (v x n, n x u) is evaluated
   without the cancellation of beta u - gamma v: summing f_ij ds_i ds_j^T entry by entry loses
   a factor ~ 1/sin^2(theta0) (1e-10 relative error for an aspect ratio 1e3); this grouping keeps
   every term of the size of the result. */

/* A = |(p1-p0) x (p2-p0)|/2 */
static inline double ErmTriangleArea(const double p[3][3])
{
  double u[3], v[3], n[3];
  erm_kern_edges(p, 0, u, v);
  erm_kern_cross(u, v, n);
  return 0.5 * sqrt(erm_kern_dot(n, n));
}

/* g = dA/dp: dA/du = (beta u - gamma v)/(2 sqrt D) = (v x n)/(2|n|), dA/dv = (alpha v - gamma u)/(2 sqrt D) = (n x u)/(2|n|);
   per corner i this is (1/2) sum_j cot(angle opposite edge ij) (p_i - p_j) */
static inline void ErmTriangleAreaGradient(const double p[3][3], double *A, double g[9])
{
  double u[3], v[3], n[3], gu[3], gv[3];
  erm_kern_edges(p, 0, u, v);
  erm_kern_cross(u, v, n);
  const double D = erm_kern_dot(n, n), r = 1.0 / sqrt(D), h = 0.5 * r;
  for (int d = 0; d < 3; d++) n[d] *= h;
  erm_kern_cross(v, n, gu);
  erm_kern_cross(n, u, gv);
  if (A) *A = 0.5 * D * r;
  erm_kern_uv_to_grad(0, gu, gv, g);
}

/* H = d2A/dp2 = M [(r/4) Z - (r^3/8) G G^T] M^T = M [sum_ij f_ij ds_i ds_j^T + sum_i f_i d2s_i] M^T */
static inline void ErmTriangleAreaHessian(const double p[3][3], double H[81])
{
  ErmKernAreaScalars s;
  double             Z[6][6];
  erm_kern_area_scalars(p, &s);
  erm_kern_Z(s.u, s.v, s.al, s.be, s.ga, Z);
  const double c1 = 0.25 * s.r, c2 = -0.125 * s.r * s.r * s.r;
  for (int a = 0; a < 6; a++)
    for (int b = a; b < 6; b++) Z[a][b] = c1 * Z[a][b] + c2 * s.G[a] * s.G[b];
  erm_kern_uv_to_hess(0, (const double(*)[6])Z, H);
}

/* A, g = dA/dp and H = d2A/dp2 in one pass (g or H may be NULL) */
static inline void ErmTriangleAreaDerivatives(const double p[3][3], double *A, double g[9], double H[81])
{
  ErmKernAreaScalars s;
  double             Z[6][6];
  erm_kern_area_scalars(p, &s);
  const double c1 = 0.25 * s.r, c2 = -0.125 * s.r * s.r * s.r;
  if (A) *A = 0.5 * s.D * s.r;
  if (g) {
    double gu[3], gv[3];
    for (int d = 0; d < 3; d++) gu[d] = c1 * s.G[d], gv[d] = c1 * s.G[3 + d];
    erm_kern_uv_to_grad(0, gu, gv, g);
  }
  if (H) {
    erm_kern_Z(s.u, s.v, s.al, s.be, s.ga, Z);
    for (int a = 0; a < 6; a++)
      for (int b = a; b < 6; b++) Z[a][b] = c1 * Z[a][b] + c2 * s.G[a] * s.G[b];
    erm_kern_uv_to_hess(0, (const double(*)[6])Z, H);
  }
}

/* Hw = H w = grad(dA.w) = sum_ij f_ij d_j ds_i + sum_i f_i d2s_i w = (r/4) Z w - (r^3/8) (G.w) G,
   d_j = ds_j.w; H is never formed.
   Cost: about 165 flops plus one sqrt and one division (edges 6, wu and wv 6, s 15, n 9, G 24,
   D 5, d 17, G.w 11, Zw 48, combination 22, corner map 3). For comparison, forming H costs ~400 flops and H*w another 150. */
/* What the derivatives along a direction w (9, per corner) share: the scalars s of p, the edge
   parts wu, wv of w, d = (ds_j . w), Zw; returns G.w. */
static inline double erm_kern_area_along(const double p[3][3], const double w[9], ErmKernAreaScalars *s, double wu[3], double wv[3], double d[3], double Zw[6])
{
  erm_kern_area_scalars(p, s);
  for (int k = 0; k < 3; k++) {
    wu[k] = w[3 + k] - w[k];
    wv[k] = w[6 + k] - w[k];
  }
  d[0] = 2 * erm_kern_dot(s->u, wu);
  d[1] = 2 * erm_kern_dot(s->v, wv);
  d[2] = erm_kern_dot(s->v, wu) + erm_kern_dot(s->u, wv);
  erm_kern_Zw(s->u, s->v, s->al, s->be, s->ga, d, wu, wv, Zw);
  return erm_kern_dot(s->G, wu) + erm_kern_dot(s->G + 3, wv);
}

static inline void ErmTriangleAreaHessianVector(const double p[3][3], const double w[9], double Hw[9])
{
  ErmKernAreaScalars s;
  double             wu[3], wv[3], d[3], Zw[6];
  const double Gw = erm_kern_area_along(p, w, &s, wu, wv, d, Zw);
  const double c1 = 0.25 * s.r, c2 = -0.125 * s.r * s.r * s.r * Gw;
  for (int k = 0; k < 6; k++) Zw[k] = c1 * Zw[k] + c2 * s.G[k];
  erm_kern_uv_to_grad(0, Zw, Zw + 3, Hw);
}

/* g = dA/dp and Hw = H w in one straight-line pass (the per-face kernel of the bending + tension
   gradient): with N = u x v, m = N/(2|N|) and e_k = p[k+2] - p[k+1] (the edge opposite corner k),
   g_k = m x e_k, and along w: dN = du x v + u x dv, dm = (dN - N (N.dN)/|N|^2)/(2|N|),
   (Hw)_k = dm x e_k + m x de_k. About 130 flops, one sqrt and one division. */
static inline void ErmTriangleAreaGradientHessianVector(const double p[3][3], const double w[9], double g[9], double Hw[9])
{
  double u[3], v[3], du[3], dv[3], N[3], t[3], dN[3], m[3], dm[3];
  for (int d = 0; d < 3; d++) {
    u[d]  = p[1][d] - p[0][d];
    v[d]  = p[2][d] - p[0][d];
    du[d] = w[3 + d] - w[d];
    dv[d] = w[6 + d] - w[d];
  }
  erm_kern_cross(u, v, N);
  erm_kern_cross(du, v, dN);
  erm_kern_cross(u, dv, t);
  for (int d = 0; d < 3; d++) dN[d] += t[d];
  const double D = erm_kern_dot(N, N), h = 0.5 / sqrt(D), s = erm_kern_dot(N, dN) / D;
  for (int d = 0; d < 3; d++) {
    m[d]  = h * N[d];
    dm[d] = h * (dN[d] - s * N[d]);
  }
  for (int k = 0; k < 3; k++) {
    const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
    double    e[3], de[3], a[3], b[3];
    for (int d = 0; d < 3; d++) {
      e[d]  = p[k2][d] - p[k1][d];
      de[d] = w[3 * k2 + d] - w[3 * k1 + d];
    }
    erm_kern_cross(m, e, &g[3 * k]);
    erm_kern_cross(dm, e, a);
    erm_kern_cross(m, de, b);
    for (int d = 0; d < 3; d++) Hw[3 * k + d] = a[d] + b[d];
  }
}

/* The gradient's edge parts gu, gv (g = (-(gu + gv), gu, gv) at corners (k, k+1, k+2)) and the block
   row of corner k of H = d2A/dp2, (P + Q, -P, -Q), from the edges u = p[k+1] - p[k], v = p[k+2] - p[k]
   (the area does not depend on the base corner): with S = (r/4) Z - (r^3/8) G G^T in (u,v),
   P = S_uu + S_vu, Q = S_uv + S_vv. */
static inline void erm_kern_area_row(const double u[3], const double v[3], double gu[3], double gv[3], double P[3][3], double Q[3][3])
{
  double n[3], G[6], Z[6][6];
  erm_kern_cross(u, v, n);
  const double al = erm_kern_dot(u, u), be = erm_kern_dot(v, v), ga = erm_kern_dot(u, v), D = erm_kern_dot(n, n), r = 1.0 / sqrt(D);
  erm_kern_G(u, v, n, G);
  erm_kern_Z(u, v, al, be, ga, Z);
  const double c1 = 0.25 * r, c2 = -0.125 * r * r * r;
  for (int d = 0; d < 3; d++) gu[d] = c1 * G[d], gv[d] = c1 * G[3 + d];
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++) {
      P[a][b] = c1 * (Z[a][b] + Z[3 + a][b]) + c2 * (G[a] + G[3 + a]) * G[b];
      Q[a][b] = c1 * (Z[a][3 + b] + Z[3 + a][3 + b]) + c2 * (G[a] + G[3 + a]) * G[3 + b];
    }
}

/* g = dA/dp and the block row of corner k of H = d2A/dp2: R[9 e1 + 3 l + e2] = H[(3k + e1) 9 + 3l + e2]. */
static inline void ErmTriangleAreaGradientHessianRow(const double p[3][3], int k, double g[9], double R[27])
{
  double    u[3], v[3], gu[3], gv[3], P[3][3], Q[3][3];
  const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
  erm_kern_edges(p, k, u, v);
  erm_kern_area_row(u, v, gu, gv, P, Q);
  erm_kern_uv_to_grad(k, gu, gv, g);
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++) {
      R[9 * a + 3 * k + b]  = P[a][b] + Q[a][b];
      R[9 * a + 3 * k1 + b] = -P[a][b];
      R[9 * a + 3 * k2 + b] = -Q[a][b];
    }
}

/* T = d/dp (H w) = third derivative of A contracted with w (symmetric 9x9):
   T = sum_jk e_jk ds_j ds_k^T + sum_j (ds_j B_j^T + B_j ds_j^T) + sum_j c_j d2s_j with
   e_jk = sum_i f_ijk d_i, c_j = sum_i f_ij d_i, B_j = sum_i f_ij d2s_i w, evaluated (see the note
   above) as (3 r^5/16)(G.w) G G^T - (r^3/8)[(Zw) G^T + G (Zw)^T + (G.w) Z] + (r/4) Z'[w].
   Cost: about 150 flops of vectors and scalars, 9 x 73 for the three 3x3 (u,v) blocks (all 27
   entries, although only 21 are needed) and 100 for the corner map: roughly 900 flops, plus one
   sqrt and one division. */
static inline void ErmTriangleAreaThirdContractHessian(const double p[3][3], const double w[9], double h, double T[81]);
static inline void ErmTriangleAreaThirdContract(const double p[3][3], const double w[9], double T[81])
{
  ErmTriangleAreaThirdContractHessian(p, w, 0, T);
}

/* T = d/dp (H w) + h H: the third-derivative contraction plus a multiple of the Hessian from the
   same scalars (the per-face block of the bending + tension Hessian). */
static inline void ErmTriangleAreaThirdContractHessian(const double p[3][3], const double w[9], double h, double T[81])
{
  ErmKernAreaScalars s;
  double             wu[3], wv[3], d[3], Zw[6], X[6][6];
  const double Gw = erm_kern_area_along(p, w, &s, wu, wv, d, Zw);
  const double r2 = s.r * s.r, r3 = r2 * s.r, r5 = r3 * r2;
  const double c3 = 0.1875 * r5 * Gw - 0.125 * r3 * h, c2 = -0.125 * r3, cz = c2 * Gw + 0.25 * s.r * h, c1 = 0.25 * s.r;
  /* Z'[w] = sum_ij D_ij (ds_i b_j^T + b_j ds_i^T) + sum_i (sum_j D_ij d_j) d2s_i (b_j = d2s_j w) is the
     directional derivative of Z: Z'_uu = 2 d_beta I - 2 (v wv^T + wv v^T), Z'_vv = 2 d_alpha I - 2 (u wu^T + wu u^T),
     Z'_uv = 4 (u wv^T + wu v^T) - 2 (v wu^T + wv u^T) - 2 d_gamma I */
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++) {
      const double id  = a == b ? 1.0 : 0.0;
      const double Zuu = 2 * (s.be * id - s.v[a] * s.v[b]), Zvv = 2 * (s.al * id - s.u[a] * s.u[b]);
      const double Zuv = 4 * s.u[a] * s.v[b] - 2 * s.v[a] * s.u[b] - 2 * s.ga * id;
      const double Puu = 2 * (d[1] * id - s.v[a] * wv[b] - wv[a] * s.v[b]), Pvv = 2 * (d[0] * id - s.u[a] * wu[b] - wu[a] * s.u[b]);
      const double Puv = 4 * (s.u[a] * wv[b] + wu[a] * s.v[b]) - 2 * (s.v[a] * wu[b] + wv[a] * s.u[b] + d[2] * id);
      const int    ua = a, ub = b, va = 3 + a, vb = 3 + b;
      X[ua][ub]        = c3 * s.G[ua] * s.G[ub] + c2 * (Zw[ua] * s.G[ub] + s.G[ua] * Zw[ub]) + cz * Zuu + c1 * Puu;
      X[va][vb]        = c3 * s.G[va] * s.G[vb] + c2 * (Zw[va] * s.G[vb] + s.G[va] * Zw[vb]) + cz * Zvv + c1 * Pvv;
      X[ua][vb]        = c3 * s.G[ua] * s.G[vb] + c2 * (Zw[ua] * s.G[vb] + s.G[ua] * Zw[vb]) + cz * Zuv + c1 * Puv;
    }
  erm_kern_uv_to_hess(0, (const double(*)[6])X, T);
}

#endif
