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

#endif
