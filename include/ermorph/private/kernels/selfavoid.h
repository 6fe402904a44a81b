/* Self-avoidance kernels: face cross products, the normalised vertex normal, the ray-plane
   distance t along a vertex normal, and the Lennard-Jones profile, each with exact first and
   second derivatives. Plain C11, no PETSc, double precision. Conventions as in triangle.h
   (corner-major vectors 3*k + d, row-major dense matrices).

   Notation: [w]_x is the cross-product matrix, [w]_x v = w x v.

   Face cross product m_f = (p1 - p0) x (p2 - p0) = p0 x p1 + p1 x p2 + p2 x p0 (= 2 A_f n_f):
     dm_f/dp0 = [p2 - p1]_x,  dm_f/dp1 = [p0 - p2]_x,  dm_f/dp2 = [p1 - p0]_x,
     d2(w . m_f)/dp_k dp_{k+1} = -[w]_x,  d2(w . m_f)/dp_{k+1} dp_k = [w]_x  (k mod 3), 0 on the
     diagonal blocks (m_f is bilinear).

   Normalisation n = m / rho, rho = |m|:
     dn/dm = (I - n n^T) / rho,
     d2(w . n)/dm2 = [3 (w.n) n n^T - (w.n) I - w n^T - n w^T] / rho^2.

   Ray-plane distance. The point x + t n lies on the plane of the triangle (a, b, c) for
     t = P / Q,  P = (a - x) . N = det[a - x, b - x, c - x],  Q = n . N,  N = (b - a) x (c - a),
   with n any (not necessarily unit) direction. Variables y = (x, n, a, b, c), 15 of them:
     grad P = (-N, 0, (b-x) x (c-x), (c-x) x (a-x), (a-x) x (b-x)),
     grad Q = (0, N, (b-c) x n, (c-a) x n, (a-b) x n),
     grad t = (grad P - t grad Q) / Q,
     grad2 t = (grad2 P - t grad2 Q - grad t grad Q^T - grad Q grad t^T) / Q,
   where grad2 P is trilinear in (a', b', c') = (a - x, b - x, c - x) (blocks -[c']_x etc., mapped
   to x by d/dx = -(d/da' + d/db' + d/dc')), and grad2 Q has the n-(a,b,c) blocks dN/d(a,b,c) and
   the (a,b,c) blocks of d2(n . N) above. t does not depend on where in the triangle the ray
   lands: only the plane enters. */
#ifndef ERMORPH_KERNELS_SELFAVOID_H
#define ERMORPH_KERNELS_SELFAVOID_H

#include <ermorph/private/kernels/triangle.h>

/* S = [w]_x, row-major 3x3 */
static inline void erm_kern_skew(const double w[3], double S[9])
{
  S[0] = 0, S[1] = -w[2], S[2] = w[1];
  S[3] = w[2], S[4] = 0, S[5] = -w[0];
  S[6] = -w[1], S[7] = w[0], S[8] = 0;
}

/* m = (p1 - p0) x (p2 - p0) and J = dm/dp (3 x 9, row-major: J[9 r + 3 k + d] = dm_r / dp_k,d);
   J may be NULL */
static inline void ErmFaceCrossDerivatives(const double p[3][3], double m[3], double J[27])
{
  double u[3], v[3];
  erm_kern_edges(p, 0, u, v);
  erm_kern_cross(u, v, m);
  if (!J) return;
  for (int k = 0; k < 3; k++) {
    const double *a = p[(k + 1) % 3], *b = p[(k + 2) % 3];
    double        w[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, S[9];
    erm_kern_skew(w, S);
    for (int r = 0; r < 3; r++)
      for (int d = 0; d < 3; d++) J[9 * r + 3 * k + d] = S[3 * r + d];
  }
}

/* H = d2(w . m)/dp2 (9 x 9), constant in p */
static inline void ErmFaceCrossHessianContract(const double w[3], double H[81])
{
  double S[9];
  erm_kern_skew(w, S);
  for (int i = 0; i < 81; i++) H[i] = 0;
  for (int k = 0; k < 3; k++) {
    const int k1 = (k + 1) % 3;
    for (int r = 0; r < 3; r++)
      for (int c = 0; c < 3; c++) {
        H[9 * (3 * k + r) + 3 * k1 + c] = -S[3 * r + c];
        H[9 * (3 * k1 + r) + 3 * k + c] = S[3 * r + c];
      }
  }
}

/* n = m / |m| and Jn = dn/dm = (I - n n^T)/|m| (3x3); returns |m| (0: n undefined, n and Jn untouched) */
static inline double ErmNormalizeDerivatives(const double m[3], double n[3], double Jn[9])
{
  const double rho = sqrt(erm_kern_dot(m, m));
  if (!(rho > 0)) return 0;
  for (int d = 0; d < 3; d++) n[d] = m[d] / rho;
  if (Jn)
    for (int r = 0; r < 3; r++)
      for (int c = 0; c < 3; c++) Jn[3 * r + c] = ((r == c ? 1.0 : 0.0) - n[r] * n[c]) / rho;
  return rho;
}

/* H = d2(w . n)/dm2 = [3 (w.n) n n^T - (w.n) I - w n^T - n w^T] / rho^2 (3x3, symmetric) */
static inline void ErmNormalizeHessianContract(const double m[3], const double w[3], double H[9])
{
  const double rho2 = erm_kern_dot(m, m), rho = sqrt(rho2);
  double       n[3], wn;
  for (int d = 0; d < 3; d++) n[d] = m[d] / rho;
  wn = erm_kern_dot(w, n);
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++) H[3 * r + c] = (3 * wn * n[r] * n[c] - (r == c ? wn : 0.0) - w[r] * n[c] - n[r] * w[c]) / rho2;
}

/* t = ((a - x) . N)/(n . N) for the triangle p = (a, b, c), with gradient g (15: x, n, a, b, c)
   and Hessian H (15 x 15) if not NULL. Returns Q = n . N through *Q (0: the ray is parallel to
   the plane and t is undefined; then nothing else is written). */
static inline double ErmRayPlaneDistance(const double x[3], const double n[3], const double p[3][3], double *Q, double g[15], double H[225])
{
  double N[3], ap[3][3], gP[15] = {0}, gQ[15] = {0}, P, q, t;
  ErmFaceCrossDerivatives(p, N, NULL);
  for (int k = 0; k < 3; k++)
    for (int d = 0; d < 3; d++) ap[k][d] = p[k][d] - x[d];
  {
    double bc[3];
    erm_kern_cross(ap[1], ap[2], bc);
    P = erm_kern_dot(ap[0], bc);
  }
  q  = erm_kern_dot(n, N);
  *Q = q;
  if (q == 0) return 0;
  t = P / q;
  if (!g && !H) return t;
  /* grad P: corners (a', b', c') -> a'_{k+1} x a'_{k+2}; x gets minus their sum (= -N) */
  for (int k = 0; k < 3; k++) {
    double c[3];
    erm_kern_cross(ap[(k + 1) % 3], ap[(k + 2) % 3], c);
    for (int d = 0; d < 3; d++) gP[6 + 3 * k + d] = c[d];
  }
  for (int d = 0; d < 3; d++) gP[d] = -N[d];
  /* grad Q: n -> N; corner k -> (p_{k+1} - p_{k+2}) x n */
  for (int d = 0; d < 3; d++) gQ[3 + d] = N[d];
  for (int k = 0; k < 3; k++) {
    const double *a = p[(k + 1) % 3], *b = p[(k + 2) % 3];
    double        w[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]}, c[3];
    erm_kern_cross(w, n, c);
    for (int d = 0; d < 3; d++) gQ[6 + 3 * k + d] = c[d];
  }
  {
    double gt[15];
    for (int i = 0; i < 15; i++) gt[i] = (gP[i] - t * gQ[i]) / q;
    if (g)
      for (int i = 0; i < 15; i++) g[i] = gt[i];
    if (H) {
      double HP[225] = {0}, HQ[225] = {0};
      /* grad2 P in (a', b', c'): block (k, k+1) = -[a'_{k+2}]_x, (k+1, k) = +[a'_{k+2}]_x; map to
         variable blocks V = (x, a, b, c) with coefficients coef[V][k] (x: -1 for every k) */
      static const int    blk[4] = {0, 2, 3, 4}; /* variable block of x, a, b, c in y */
      static const double coef[4][3] = {
        {-1, -1, -1},
        {1,  0,  0 },
        {0,  1,  0 },
        {0,  0,  1 }
      };
      double Hp[3][3][9] = {{{0}}};
      for (int k = 0; k < 3; k++) {
        const int k1 = (k + 1) % 3;
        double    S[9];
        erm_kern_skew(ap[(k + 2) % 3], S);
        for (int i = 0; i < 9; i++) {
          const int r = i / 3, c = i % 3;
          Hp[k][k1][i] = -S[i];
          Hp[k1][k][3 * c + r] = -S[i]; /* transpose */
        }
      }
      for (int V = 0; V < 4; V++)
        for (int W = 0; W < 4; W++)
          for (int k = 0; k < 3; k++)
            for (int l = 0; l < 3; l++) {
              const double s = coef[V][k] * coef[W][l];
              if (s == 0 || k == l) continue;
              for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++) HP[15 * (3 * blk[V] + r) + 3 * blk[W] + c] += s * Hp[k][l][3 * r + c];
            }
      /* grad2 Q: (n, corner k) = dN/dp_k = [p_{k+2} - p_{k+1}]_x; (corners) = d2(n . N) */
      {
        double J[27], Hc[81];
        ErmFaceCrossDerivatives(p, N, J);
        for (int r = 0; r < 3; r++)
          for (int c = 0; c < 9; c++) {
            HQ[15 * (3 + r) + 6 + c] = J[9 * r + c];
            HQ[15 * (6 + c) + 3 + r] = J[9 * r + c];
          }
        ErmFaceCrossHessianContract(n, Hc);
        for (int r = 0; r < 9; r++)
          for (int c = 0; c < 9; c++) HQ[15 * (6 + r) + 6 + c] = Hc[9 * r + c];
      }
      for (int r = 0; r < 15; r++)
        for (int c = 0; c < 15; c++) H[15 * r + c] = (HP[15 * r + c] - t * HQ[15 * r + c] - gt[r] * gQ[c] - gQ[r] * gt[c]) / q;
      /* exact symmetry */
      for (int r = 0; r < 15; r++)
        for (int c = 0; c < r; c++) H[15 * r + c] = H[15 * c + r] = 0.5 * (H[15 * r + c] + H[15 * c + r]);
    }
  }
  return t;
}

/* Does the line x + t n cross the closed triangle p (with N = its cross product)? Signed
   sub-areas of the crossing point, with a relative tolerance tol so shared edges and vertices
   count for both faces; the caller keeps the nearest |t|, which is continuous across edges. */
static inline int ErmRayTriangleInside(const double x[3], const double n[3], const double p[3][3], const double N[3], double t, double tol)
{
  const double NN = erm_kern_dot(N, N);
  double       y[3];
  for (int d = 0; d < 3; d++) y[d] = x[d] + t * n[d];
  for (int k = 0; k < 3; k++) {
    const double *a = p[k], *b = p[(k + 1) % 3];
    double        e[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, r[3] = {y[0] - a[0], y[1] - a[1], y[2] - a[2]}, c[3];
    erm_kern_cross(e, r, c);
    if (erm_kern_dot(c, N) < -tol * NN) return 0;
  }
  return 1;
}

/* Vertex normal over a star of nface faces: m = sum_f m_f (face cross products, area-weighted),
   n = m/|m|. Face f has corners p[f] sitting in variable slots slot[f][0..2] (0 <= slot < nslot;
   a slot is one unwrapped vertex copy). Outputs m, n, Jm = dm/dz and Jn = dn/dz (3 x 3 nslot,
   row-major); returns |m| (0: the normal is undefined and n, Jn are not written). */
static inline double ErmVertexNormalDerivatives(int nface, const double p[][3][3], const int slot[][3], int nslot, double m[3], double n[3], double Jm[], double Jn[])
{
  const int ncol = 3 * nslot;
  double    P[9], rho;
  for (int d = 0; d < 3; d++) m[d] = 0;
  for (int i = 0; i < 3 * ncol; i++) Jm[i] = 0;
  for (int f = 0; f < nface; f++) {
    double mf[3], J[27];
    ErmFaceCrossDerivatives(p[f], mf, J);
    for (int r = 0; r < 3; r++) {
      m[r] += mf[r];
      for (int k = 0; k < 3; k++)
        for (int d = 0; d < 3; d++) Jm[ncol * r + 3 * slot[f][k] + d] += J[9 * r + 3 * k + d];
    }
  }
  rho = ErmNormalizeDerivatives(m, n, P);
  if (rho == 0) return 0;
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < ncol; c++) Jn[ncol * r + c] = P[3 * r] * Jm[c] + P[3 * r + 1] * Jm[ncol + c] + P[3 * r + 2] * Jm[2 * ncol + c];
  return rho;
}

/* H += alpha d2(w . n)/dz2 (3 nslot square, row-major), with m and Jm from
   ErmVertexNormalDerivatives: d2(w . n) = Jm^T [d2(w . n)/dm2] Jm + sum_f d2(g . m_f),
   g = d(w . n)/dm = (I - n n^T) w / |m|. */
static inline void ErmVertexNormalHessianContract(int nface, const int slot[][3], int nslot, const double m[3], const double Jm[], const double w[3], double alpha, double H[])
{
  const int ncol = 3 * nslot;
  double    Hw[9], P[9], n[3], g[3], Hc[81];
  ErmNormalizeHessianContract(m, w, Hw);
  ErmNormalizeDerivatives(m, n, P);
  for (int r = 0; r < 3; r++) g[r] = P[3 * r] * w[0] + P[3 * r + 1] * w[1] + P[3 * r + 2] * w[2];
  for (int a = 0; a < ncol; a++) {
    double t[3];
    for (int r = 0; r < 3; r++) t[r] = Hw[3 * r] * Jm[a] + Hw[3 * r + 1] * Jm[ncol + a] + Hw[3 * r + 2] * Jm[2 * ncol + a];
    if (t[0] == 0 && t[1] == 0 && t[2] == 0) continue;
    for (int b = 0; b < ncol; b++) H[ncol * b + a] += alpha * (Jm[b] * t[0] + Jm[ncol + b] * t[1] + Jm[2 * ncol + b] * t[2]);
  }
  ErmFaceCrossHessianContract(g, Hc);
  for (int f = 0; f < nface; f++)
    for (int k = 0; k < 3; k++)
      for (int l = 0; l < 3; l++)
        for (int r = 0; r < 3; r++)
          for (int c = 0; c < 3; c++) H[ncol * (3 * slot[f][k] + r) + 3 * slot[f][l] + c] += alpha * Hc[9 * (3 * k + r) + 3 * l + c];
}

/* phi(t) = (Delta/t)^12 - (Delta/t)^6 (even in t), and its first two derivatives */
static inline void ErmLennardJones(double Delta, double t, double *phi, double *dphi, double *d2phi)
{
  const double s = Delta / t, s6 = s * s * s * s * s * s, s12 = s6 * s6;
  *phi = s12 - s6;
  if (dphi) *dphi = (-12 * s12 + 6 * s6) / t;
  if (d2phi) *d2phi = (156 * s12 - 42 * s6) / (t * t);
}

#endif
