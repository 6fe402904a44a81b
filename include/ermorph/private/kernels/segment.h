/* Segment length and its exact derivatives. Plain C11, no PETSc, double precision.
   A segment is q[2][3] (ends 0,1, already unwrapped); derivative index 3*k + d; the Hessian is a
   dense row-major 6x6 (36 doubles), exactly symmetric. A zero-length segment has no derivative
   (inf/NaN is returned); callers must reject it. */
#ifndef ERMORPH_KERNELS_SEGMENT_H
#define ERMORPH_KERNELS_SEGMENT_H

#include <math.h>

/* l = |q1 - q0| */
static inline double ErmSegmentLength(const double q[2][3])
{
  const double e[3] = {q[1][0] - q[0][0], q[1][1] - q[0][1], q[1][2] - q[0][2]};
  return sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
}

/* g = dl/dq = (-t, t), t = (q1 - q0)/l */
static inline void ErmSegmentLengthGradient(const double q[2][3], double *l, double g[6])
{
  const double e[3] = {q[1][0] - q[0][0], q[1][1] - q[0][1], q[1][2] - q[0][2]};
  const double len  = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]), il = 1.0 / len;
  for (int d = 0; d < 3; d++) {
    g[3 + d] = e[d] * il;
    g[d]     = -g[3 + d];
  }
  if (l) *l = len;
}

/* l, g = (-t, t) and H = [[M, -M], [-M, M]] with M = (I - t t^T)/l; g or H may be NULL */
static inline void ErmSegmentLengthDerivatives(const double q[2][3], double *l, double g[6], double H[36])
{
  const double e[3] = {q[1][0] - q[0][0], q[1][1] - q[0][1], q[1][2] - q[0][2]};
  const double len  = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]), il = 1.0 / len;
  const double t[3] = {e[0] * il, e[1] * il, e[2] * il};
  if (l) *l = len;
  if (g)
    for (int d = 0; d < 3; d++) {
      g[3 + d] = t[d];
      g[d]     = -t[d];
    }
  if (H)
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++) {
        const double M = ((a == b ? 1.0 : 0.0) - t[a] * t[b]) * il;
        H[6 * a + b] = H[6 * (3 + a) + 3 + b] = M;
        H[6 * a + 3 + b] = H[6 * (3 + a) + b] = -M;
      }
}

#endif
