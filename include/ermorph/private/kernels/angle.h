/* Corner angle of a triangle and its exact derivatives. Plain C11, no PETSc, double precision.
   Conventions as in triangle.h (p[3][3], index 3*k + d, row-major symmetric 9x9 Hessians).

   The angle at corner k is theta = atan2(|u x v|, u.v) with u = p[k+1] - p[k], v = p[k+2] - p[k]
   (indices mod 3), i.e. f(alpha,beta,gamma) = atan2(sqrt(D), gamma) with alpha = u.u, beta = v.v,
   gamma = u.v, D = alpha*beta - gamma^2 = |u x v|^2 = S^2 (and S^2 + gamma^2 = alpha*beta).
   Closed forms:
     f_alpha = gamma/(2 alpha S), f_beta = gamma/(2 beta S), f_gamma = -1/S,
     f_aa = -gamma/(2 alpha^2 S) - beta gamma/(4 alpha S^3), f_bb = -gamma/(2 beta^2 S) - alpha gamma/(4 beta S^3),
     f_ab = -gamma/(4 S^3), f_ag = beta/(2 S^3), f_bg = alpha/(2 S^3), f_gg = -gamma/S^3,
   then the same (u,v) chain rule and corner map as the area (triangle.h). theta is in [0, pi];
   a degenerate triangle (S = 0) has no derivative (inf/NaN is returned). */
#ifndef ERMORPH_KERNELS_ANGLE_H
#define ERMORPH_KERNELS_ANGLE_H

#include <ermorph/private/kernels/triangle.h>

/* theta_k = atan2(|u x v|, u.v), u = p[k+1] - p[k], v = p[k+2] - p[k] */
static inline double ErmTriangleCornerAngle(const double p[3][3], int k)
{
  double u[3], v[3], n[3];
  erm_kern_edges(p, k, u, v);
  erm_kern_cross(u, v, n);
  return atan2(sqrt(erm_kern_dot(n, n)), erm_kern_dot(u, v));
}

/* g = dtheta_k/dp: dtheta/du = (gamma u/alpha - v)/S = (u x n)/(alpha S),
   dtheta/dv = (gamma v/beta - u)/S = (n x v)/(beta S), n = u x v (cross products: no cancellation) */
static inline void ErmTriangleCornerAngleGradient(const double p[3][3], int k, double *theta, double g[9])
{
  double u[3], v[3], n[3], gu[3], gv[3];
  erm_kern_edges(p, k, u, v);
  erm_kern_cross(u, v, n);
  const double S = sqrt(erm_kern_dot(n, n)), al = erm_kern_dot(u, u), be = erm_kern_dot(v, v), ga = erm_kern_dot(u, v);
  erm_kern_cross(u, n, gu);
  erm_kern_cross(n, v, gv);
  const double cu = 1.0 / (al * S), cv = 1.0 / (be * S);
  for (int d = 0; d < 3; d++) gu[d] *= cu, gv[d] *= cv;
  if (theta) *theta = atan2(S, ga);
  erm_kern_uv_to_grad(k, gu, gv, g);
}

/* H = d2theta_k/dp2 (exact, symmetric) = M [sum_ij f_ij ds_i ds_j^T + sum_i f_i d2s_i] M^T, evaluated
   through theta = atan2(S, gamma): with rho^2 = S^2 + gamma^2 = alpha beta, dS = G/(2S),
   d2S = Z/(2S) - dS dS^T/S (G, Z as in triangle.h), dgamma = ds_gamma = (v, u), d2gamma = d2s_gamma,
     H = (theta_SS - theta_S/S) dS dS^T + theta_Sg (dS dg^T + dg dS^T) + theta_gg dg dg^T
         + theta_S Z/(2S) + theta_g d2s_gamma,
   theta_S = gamma/rho^2, theta_g = -S/rho^2, theta_SS = -2 S gamma/rho^4 = -theta_gg,
   theta_Sg = (S^2 - gamma^2)/rho^4. Term by term equal to the f_ij sum above, but every term
   stays of the size of the result (summing f_ij ds_i ds_j^T directly cancels ~ 1/sin^2 theta). */
static inline void ErmTriangleCornerAngleHessian(const double p[3][3], int k, double H[81])
{
  double u[3], v[3], n[3], G[6], Z[6][6], dS[6], dg[6];
  erm_kern_edges(p, k, u, v);
  erm_kern_cross(u, v, n);
  const double al = erm_kern_dot(u, u), be = erm_kern_dot(v, v), ga = erm_kern_dot(u, v);
  const double S = sqrt(erm_kern_dot(n, n)), iS = 1.0 / S, irho2 = 1.0 / (al * be), irho4 = irho2 * irho2;
  erm_kern_G(u, v, n, G);
  erm_kern_Z(u, v, al, be, ga, Z);
  for (int d = 0; d < 3; d++) {
    dS[d] = 0.5 * iS * G[d], dS[3 + d] = 0.5 * iS * G[3 + d];
    dg[d] = v[d], dg[3 + d] = u[d];
  }
  const double tS = ga * irho2, tg = -S * irho2, tSS = -2 * S * ga * irho4, tSg = (S - ga) * (S + ga) * irho4;
  const double a1 = tSS - tS * iS, a3 = -tSS, z = 0.5 * tS * iS;
  for (int a = 0; a < 6; a++)
    for (int b = a; b < 6; b++) Z[a][b] = a1 * dS[a] * dS[b] + tSg * (dS[a] * dg[b] + dg[a] * dS[b]) + a3 * dg[a] * dg[b] + z * Z[a][b];
  for (int d = 0; d < 3; d++) Z[d][3 + d] += tg;
  erm_kern_uv_to_hess(k, (const double(*)[6])Z, H);
}

#endif
