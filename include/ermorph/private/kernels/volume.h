/* Signed volume of the tetrahedron (origin, p0, p1, p2) and its exact derivatives. Plain C11,
   no PETSc, double precision. Conventions as in triangle.h. Summed over the faces of a closed,
   consistently (outward, counter-clockwise) oriented surface it gives the enclosed volume,
   independent of the origin; per face it is not translation invariant, so periodic or open
   surfaces need a reference point chosen by the caller (subtract it from p before calling). */
#ifndef ERMORPH_KERNELS_VOLUME_H
#define ERMORPH_KERNELS_VOLUME_H

#include <ermorph/private/kernels/triangle.h>

/* V = p0 . (p1 x p2) / 6 */
static inline double ErmTriangleVolume(const double p[3][3])
{
  double n[3];
  erm_kern_cross(p[1], p[2], n);
  return erm_kern_dot(p[0], n) / 6.0;
}

/* V, g = (p1 x p2, p2 x p0, p0 x p1)/6 and H: H_kk = 0, H_{k,k+1} = -[p_{k+2}]_x/6,
   H_{k+1,k} = [p_{k+2}]_x/6 (indices mod 3, [a]_x b = a x b); g or H may be NULL */
static inline void ErmTriangleVolumeDerivatives(const double p[3][3], double *V, double g[9], double H[81])
{
  double n[3][3];
  for (int k = 0; k < 3; k++) erm_kern_cross(p[(k + 1) % 3], p[(k + 2) % 3], n[k]);
  if (V) *V = erm_kern_dot(p[0], n[0]) / 6.0;
  if (g)
    for (int k = 0; k < 3; k++)
      for (int d = 0; d < 3; d++) g[3 * k + d] = n[k][d] / 6.0;
  if (H) {
    for (int i = 0; i < 81; i++) H[i] = 0;
    for (int k = 0; k < 3; k++) {
      const int    k1 = (k + 1) % 3;
      const double *a = p[(k + 2) % 3];
      /* X = [a]_x / 6 */
      const double X[3][3] = {
        {0,          -a[2] / 6.0, a[1] / 6.0 },
        {a[2] / 6.0, 0,           -a[0] / 6.0},
        {-a[1] / 6.0, a[0] / 6.0, 0          }
      };
      for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
          H[9 * (3 * k + r) + 3 * k1 + c] = -X[r][c];
          H[9 * (3 * k1 + r) + 3 * k + c] = X[r][c];
        }
    }
  }
}

/* Hw = H w: (Hw)_k = (w_{k+1} x p_{k+2} + p_{k+1} x w_{k+2})/6 */
static inline void ErmTriangleVolumeHessianVector(const double p[3][3], const double w[9], double Hw[9])
{
  for (int k = 0; k < 3; k++) {
    const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
    double    a[3], b[3];
    erm_kern_cross(&w[3 * k1], p[k2], a);
    erm_kern_cross(p[k1], &w[3 * k2], b);
    for (int d = 0; d < 3; d++) Hw[3 * k + d] = (a[d] + b[d]) / 6.0;
  }
}

/* The antisymmetric matrix of the bilinear form (u, v) -> c . (u x v). */
static inline void erm_kern_triple_form(const double c[3], double M[3][3])
{
  M[0][0] = M[1][1] = M[2][2] = 0;
  M[0][1] = c[2], M[0][2] = -c[1], M[1][2] = c[0];
  M[1][0] = -c[2], M[2][0] = c[1], M[2][1] = -c[0];
}

/* Volume contribution of a face in a periodic cell, a function of the stored (wrapped) vertex
   positions x[k] and of the edge wraps a[k] = L .* (o[k+1] - o[k]) of the half-edges k -> k+1
   only, not of how the face is lifted (Surface Evolver's torus volume: the divergence theorem
   with wrap corrections). With a = 0 it is ErmTriangleVolume. Summed over a closed surface in the
   periodic cell it is the volume the normals point away from, up to a multiple of the cell
   volume. 6 V = [x0,x1,x2] + sum_i ( (1/2)[a_{i+1} - a_{i+2}, x_i, x_{i+1}] + [x_i, a_{i+2}, a_i] ),
   [u,v,w] = u . (v x w); g or H may be NULL. */
static inline void ErmTriangleTorusVolumeDerivatives(const double x[3][3], const double a[3][3], double *V, double g[9], double H[81])
{
  double V0, t = 0;

  ErmTriangleVolumeDerivatives(x, &V0, g, H);
  for (int i = 0; i < 3; i++) {
    const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
    double    c[3], xc[3], cx[3], aa[3];
    for (int d = 0; d < 3; d++) c[d] = a[i1][d] - a[i2][d];
    erm_kern_cross(x[i1], c, xc); /* d/dx_i  of c . (x_i x x_i1) */
    erm_kern_cross(c, x[i], cx);  /* d/dx_i1 of c . (x_i x x_i1) */
    erm_kern_cross(a[i2], a[i], aa);
    t += 0.5 * erm_kern_dot(x[i], xc) + erm_kern_dot(x[i], aa);
    if (g)
      for (int d = 0; d < 3; d++) {
        g[3 * i + d] += (0.5 * xc[d] + aa[d]) / 6.0;
        g[3 * i1 + d] += 0.5 * cx[d] / 6.0;
      }
    if (H) {
      double M[3][3];
      erm_kern_triple_form(c, M);
      for (int r = 0; r < 3; r++)
        for (int q = 0; q < 3; q++) {
          H[9 * (3 * i + r) + 3 * i1 + q] += 0.5 * M[r][q] / 6.0;
          H[9 * (3 * i1 + q) + 3 * i + r] += 0.5 * M[r][q] / 6.0;
        }
    }
  }
  if (V) *V = V0 + t / 6.0;
}

#endif
