/* Small dense linear algebra for the k x k systems of the volume constraints (k <= 8). Plain C11,
   no PETSc. */
#ifndef ERMORPH_KERNELS_DENSE_H
#define ERMORPH_KERNELS_DENSE_H

#include <math.h>

/* Solve A x = b in place (A row-major n x n, destroyed; b becomes x) by Gaussian elimination with
   partial pivoting. Returns 0, or 1 when a pivot is below tol times the largest entry of A. */
static inline int ErmDenseSolve(int n, double *A, double *b, double tol)
{
  double amax = 0;
  for (int i = 0; i < n * n; i++) amax = fmax(amax, fabs(A[i]));
  if (!(amax > 0)) return 1;
  for (int c = 0; c < n; c++) {
    int p = c;
    for (int r = c + 1; r < n; r++)
      if (fabs(A[r * n + c]) > fabs(A[p * n + c])) p = r;
    if (!(fabs(A[p * n + c]) > tol * amax)) return 1;
    if (p != c) {
      for (int j = 0; j < n; j++) {
        double t = A[c * n + j];
        A[c * n + j] = A[p * n + j];
        A[p * n + j] = t;
      }
      double t = b[c];
      b[c]     = b[p];
      b[p]     = t;
    }
    for (int r = c + 1; r < n; r++) {
      double f = A[r * n + c] / A[c * n + c];
      for (int j = c; j < n; j++) A[r * n + j] -= f * A[c * n + j];
      b[r] -= f * b[c];
    }
  }
  for (int r = n - 1; r >= 0; r--) {
    double s = b[r];
    for (int j = r + 1; j < n; j++) s -= A[r * n + j] * b[j];
    b[r] = s / A[r * n + r];
  }
  return 0;
}

#endif
