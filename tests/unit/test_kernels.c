/* Unit test of the pure math kernels (include/ermorph/private/kernels/): every analytic gradient,
   Hessian, Hessian-vector product and third-derivative contraction against central finite
   differences of the next lower order, plus symmetry, translation and rotation invariance, the
   cotangent formula of the area gradient and the angle sum. Plain C; returns 1 on any failure
   and names every failed check. */
#include <ermorph/private/kernels/angle.h>
#include <ermorph/private/kernels/segment.h>
#include <ermorph/private/kernels/triangle.h>
#include <ermorph/private/kernels/volume.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#define PI 3.14159265358979323846

/* tolerances (relative unless noted) */
#define TOL_GRAD 1e-7  /* gradient vs central differences of the value */
#define TOL_HESS 1e-6  /* Hessian vs central differences of the gradient */
#define TOL_HV   1e-12 /* Hessian-vector product vs H*w */
#define TOL_T    1e-6  /* third contraction vs central differences of H*w */
#define TOL_SYM  1e-13 /* symmetry of a Hessian */
#define TOL_INV  1e-12 /* translation / rotation invariance, identities */
#define TOL_SUM  1e-14 /* angle sum = pi (absolute) */

static int    nfail, ncheck;
static char   failed[64][160];
enum { C_GRAD, C_HESS, C_HV, C_T, C_SYM, C_INV, C_SUM, C_VAL, C_NCAT };
static const char *catname[C_NCAT] = {"gradient vs FD", "Hessian vs FD", "HessianVector vs H*w", "ThirdContract vs FD", "symmetry", "invariance/identity", "angle sum - pi", "value/consistency"};
static double      catmax[C_NCAT];

static void check(int cat, const char *tri, const char *what, double err, double tol)
{
  const int ok = err <= tol; /* NaN fails */
  ncheck++;
  printf("  %-4s %-14s %-46s err %9.3e (tol %.0e)\n", ok ? "ok" : "FAIL", tri, what, err, tol);
  if (err != err || err > catmax[cat]) catmax[cat] = err;
  if (!ok) {
    if (nfail < 64) snprintf(failed[nfail], sizeof failed[nfail], "%s: %s", tri, what);
    nfail++;
  }
}

static double maxabs(const double *a, int n)
{
  double m = 0;
  for (int i = 0; i < n; i++) m = fmax(m, fabs(a[i]));
  return m;
}

/* max|a - b| / max(max|b|, floor) */
static double relerr(const double *a, const double *b, int n, double floor)
{
  double m = 0;
  for (int i = 0; i < n; i++) {
    const double d = fabs(a[i] - b[i]);
    if (d != d) return NAN;
    m = fmax(m, d);
  }
  return m / fmax(maxabs(b, n), floor);
}

static double symerr(const double *H, int n)
{
  double m = 0;
  for (int i = 0; i < n; i++)
    for (int j = 0; j < i; j++) m = fmax(m, fabs(H[n * i + j] - H[n * j + i]));
  return m / fmax(maxabs(H, n * n), 1e-300);
}

static void matvec(const double *H, const double *w, int n, double *y)
{
  for (int i = 0; i < n; i++) {
    double s = 0;
    for (int j = 0; j < n; j++) s += H[n * i + j] * w[j];
    y[i] = s;
  }
}

/* deterministic random numbers in [-1, 1) */
static unsigned long long rng_state = 0x9E3779B97F4A7C15ULL;
static double             urand(void)
{
  rng_state ^= rng_state << 13;
  rng_state ^= rng_state >> 7;
  rng_state ^= rng_state << 17;
  return ((rng_state >> 11) * (1.0 / 9007199254740992.0)) * 2 - 1;
}

/* rotation matrix from a random unit quaternion */
static void random_rotation(double R[3][3])
{
  double q[4], n = 0;
  for (int i = 0; i < 4; i++) q[i] = urand(), n += q[i] * q[i];
  n = sqrt(n);
  for (int i = 0; i < 4; i++) q[i] /= n;
  const double a = q[0], b = q[1], c = q[2], d = q[3];
  R[0][0] = a * a + b * b - c * c - d * d, R[0][1] = 2 * (b * c - a * d), R[0][2] = 2 * (b * d + a * c);
  R[1][0] = 2 * (b * c + a * d), R[1][1] = a * a - b * b + c * c - d * d, R[1][2] = 2 * (c * d - a * b);
  R[2][0] = 2 * (b * d - a * c), R[2][1] = 2 * (c * d + a * b), R[2][2] = a * a - b * b - c * c + d * d;
}

static void rotate_vec9(double R[3][3], const double *x, double *y)
{
  for (int k = 0; k < 3; k++)
    for (int a = 0; a < 3; a++) y[3 * k + a] = R[a][0] * x[3 * k] + R[a][1] * x[3 * k + 1] + R[a][2] * x[3 * k + 2];
}

/* Y = Rb H Rb^T with Rb = blockdiag(R, R, R) */
static void rotate_mat9(double R[3][3], const double *H, double *Y)
{
  double Tm[81];
  for (int i = 0; i < 9; i++)
    for (int k = 0; k < 3; k++)
      for (int a = 0; a < 3; a++) Tm[9 * i + 3 * k + a] = R[a][0] * H[9 * i + 3 * k] + R[a][1] * H[9 * i + 3 * k + 1] + R[a][2] * H[9 * i + 3 * k + 2];
  for (int j = 0; j < 9; j++)
    for (int k = 0; k < 3; k++)
      for (int a = 0; a < 3; a++) Y[9 * (3 * k + a) + j] = R[a][0] * Tm[9 * (3 * k) + j] + R[a][1] * Tm[9 * (3 * k + 1) + j] + R[a][2] * Tm[9 * (3 * k + 2) + j];
}

/* ---- the functions under test, wrapped as functions of a 9-vector ---------------------------- */

static int g_k; /* corner for the angle wrappers */
static double w_glob[9];

static double f_area(const double x[9]) { return ErmTriangleArea((const double(*)[3])x); }
static void   g_area(const double x[9], double g[9])
{
  double A;
  ErmTriangleAreaGradient((const double(*)[3])x, &A, g);
}
static void h_area(const double x[9], double H[81]) { ErmTriangleAreaHessian((const double(*)[3])x, H); }
static void hw_area_full(const double x[9], double y[9]) /* H(x) w formed explicitly */
{
  double H[81];
  ErmTriangleAreaHessian((const double(*)[3])x, H);
  matvec(H, w_glob, 9, y);
}
static double f_angle(const double x[9]) { return ErmTriangleCornerAngle((const double(*)[3])x, g_k); }
static void   g_angle(const double x[9], double g[9])
{
  double t;
  ErmTriangleCornerAngleGradient((const double(*)[3])x, g_k, &t, g);
}
static void   h_angle(const double x[9], double H[81]) { ErmTriangleCornerAngleHessian((const double(*)[3])x, g_k, H); }
static double f_vol(const double x[9]) { return ErmTriangleVolume((const double(*)[3])x); }
static void   g_vol(const double x[9], double g[9]) { ErmTriangleVolumeDerivatives((const double(*)[3])x, NULL, g, NULL); }
static void   h_vol(const double x[9], double H[81]) { ErmTriangleVolumeDerivatives((const double(*)[3])x, NULL, NULL, H); }
static double f_seg(const double x[6]) { return ErmSegmentLength((const double(*)[3])x); }
static void   g_seg(const double x[6], double g[6])
{
  double l;
  ErmSegmentLengthGradient((const double(*)[3])x, &l, g);
}
static void h_seg(const double x[6], double H[36]) { ErmSegmentLengthDerivatives((const double(*)[3])x, NULL, NULL, H); }

/* central differences; the step is the one actually representable, (x+h) - (x-h) */
static void fd_grad(double (*f)(const double *), const double *x, int n, double h, double *g)
{
  double y[9];
  for (int j = 0; j < n; j++) {
    memcpy(y, x, n * sizeof(double));
    y[j]            = x[j] + h;
    const double xp = y[j], fp = f(y);
    y[j]            = x[j] - h;
    const double xm = y[j], fm = f(y);
    g[j]            = (fp - fm) / (xp - xm);
  }
}

/* J[i][j] = d F_i / d x_j for a vector function F: R^n -> R^n; stored row-major */
static void fd_jac(void (*F)(const double *, double *), const double *x, int n, double h, double *J)
{
  double y[9], Fp[9], Fm[9];
  for (int j = 0; j < n; j++) {
    memcpy(y, x, n * sizeof(double));
    y[j]            = x[j] + h;
    const double xp = y[j];
    F(y, Fp);
    y[j]            = x[j] - h;
    const double xm = y[j];
    F(y, Fm);
    for (int i = 0; i < n; i++) J[n * i + j] = (Fp[i] - Fm[i]) / (xp - xm);
  }
}

/* translation invariance: gradient sums over corners to zero per component; Hessian block rows too */
static double trans_grad(const double *g, int nc)
{
  double m = 0;
  for (int d = 0; d < 3; d++) {
    double s = 0;
    for (int k = 0; k < nc; k++) s += g[3 * k + d];
    m = fmax(m, fabs(s));
  }
  return m / fmax(maxabs(g, 3 * nc), 1e-300);
}
static double trans_hess(const double *H, int nc)
{
  const int n = 3 * nc;
  double    m = 0;
  for (int i = 0; i < n; i++)
    for (int d = 0; d < 3; d++) {
      double s = 0;
      for (int k = 0; k < nc; k++) s += H[n * i + 3 * k + d];
      m = fmax(m, fabs(s));
    }
  return m / fmax(maxabs(H, n * n), 1e-300);
}

/* naive (alpha,beta,gamma) chain rule, as documented in the headers: Huv = sum_ij F_ij ds_i ds_j^T
   + sum_i f_i d2s_i, mapped to corners k, k+1, k+2. Used to check the documented closed forms. */
static void naive_hessian(const double p[3][3], int k, const double f[3], double F[3][3], double H[81])
{
  double u[3], v[3], ds[3][6], Huv[6][6];
  erm_kern_edges(p, k, u, v);
  for (int d = 0; d < 3; d++) {
    ds[0][d] = 2 * u[d], ds[0][3 + d] = 0;
    ds[1][d] = 0, ds[1][3 + d] = 2 * v[d];
    ds[2][d] = v[d], ds[2][3 + d] = u[d];
  }
  for (int a = 0; a < 6; a++)
    for (int b = 0; b < 6; b++) {
      double h = 0;
      for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) h += F[i][j] * ds[i][a] * ds[j][b];
      Huv[a][b] = h;
    }
  for (int d = 0; d < 3; d++) {
    Huv[d][d] += 2 * f[0];
    Huv[3 + d][3 + d] += 2 * f[1];
    Huv[d][3 + d] += f[2];
    Huv[3 + d][d] += f[2];
  }
  erm_kern_uv_to_hess(k, (const double(*)[6])Huv, H);
}

static void naive_scalars(const double p[3][3], int k, double *al, double *be, double *ga)
{
  double u[3], v[3];
  erm_kern_edges(p, k, u, v);
  *al = erm_kern_dot(u, u), *be = erm_kern_dot(v, v), *ga = erm_kern_dot(u, v);
}

/* ---- per-triangle checks ------------------------------------------------------------------- */

static double min_altitude(const double p[3][3])
{
  const double A = ErmTriangleArea(p);
  double       lmax = 0;
  for (int k = 0; k < 3; k++) {
    const double q[2][3] = {
      {p[k][0],           p[k][1],           p[k][2]          },
      {p[(k + 1) % 3][0], p[(k + 1) % 3][1], p[(k + 1) % 3][2]}
    };
    lmax = fmax(lmax, ErmSegmentLength(q));
  }
  return 2 * A / lmax;
}

static void test_triangle(const char *name, const double p[3][3])
{
  const double *x = &p[0][0];
  const double  h = 1e-6 * min_altitude(p); /* FD step: 1e-6 of the smallest length of the shape */
  double        g[9], gfd[9], H[81], Hfd[81], A, A2, g2[9], H2[81];
  double        R[3][3], pr[3][3], gr[9], Hr[81], Rg[9], RH[81];
  char          what[96];

  printf("%s (FD step %.2e)\n", name, h);
  random_rotation(R);
  for (int k = 0; k < 3; k++)
    for (int a = 0; a < 3; a++) pr[k][a] = R[a][0] * p[k][0] + R[a][1] * p[k][1] + R[a][2] * p[k][2];

  /* ---------------- area ---------------- */
  {
    double u[3], v[3], n[3];
    erm_kern_edges(p, 1, u, v); /* independent: cross product at corner 1 */
    erm_kern_cross(u, v, n);
    const double Aref = 0.5 * sqrt(erm_kern_dot(n, n));
    check(C_VAL, name, "area value vs |u x v|/2 at corner 1", fabs(ErmTriangleArea(p) - Aref) / Aref, 1e-12);
  }
  g_area(x, g);
  fd_grad(f_area, x, 9, h, gfd);
  check(C_GRAD, name, "area gradient vs FD", relerr(g, gfd, 9, 0), TOL_GRAD);
  h_area(x, H);
  fd_jac(g_area, x, 9, h, Hfd);
  check(C_HESS, name, "area Hessian vs FD of gradient", relerr(H, Hfd, 81, 0), TOL_HESS);
  check(C_SYM, name, "area Hessian symmetry", symerr(H, 9), TOL_SYM);
  {
    /* documented closed forms f_i = D_i r/4, f_ij = (1/4)[D_ij r - (1/2) D_i D_j r^3] */
    double       al, be, ga, Hn[81], F[3][3], f[3];
    naive_scalars(p, 0, &al, &be, &ga);
    const double D = al * be - ga * ga, r = 1 / sqrt(D), r3 = r / D, Dg[3] = {be, al, -2 * ga};
    const double Dh[3][3] = {
      {0, 1, 0 },
      {1, 0, 0 },
      {0, 0, -2}
    };
    for (int i = 0; i < 3; i++) {
      f[i] = 0.25 * Dg[i] * r;
      for (int j = 0; j < 3; j++) F[i][j] = 0.25 * (Dh[i][j] * r - 0.5 * Dg[i] * Dg[j] * r3);
    }
    naive_hessian(p, 0, f, F, Hn);
    const double sn2 = D / (al * be);
    check(C_VAL, name, "area Hessian = naive f_ij sum (cond 1/sin^2)", relerr(Hn, H, 81, 0), 1e-13 / sn2);
  }
  ErmTriangleAreaDerivatives(p, &A, g2, H2);
  ErmTriangleAreaGradient(p, &A2, gfd);
  check(C_VAL, name, "AreaDerivatives vs Area/Gradient/Hessian", fmax(fmax(fabs(A - A2) / A, fabs(A - ErmTriangleArea(p)) / A), fmax(relerr(g2, g, 9, 0), relerr(H2, H, 81, 0))), 1e-15);
  check(C_INV, name, "area gradient translation invariance", trans_grad(g, 3), TOL_INV);
  check(C_INV, name, "area Hessian translation invariance", trans_hess(H, 3), TOL_INV);
  ErmTriangleAreaGradient((const double(*)[3])pr, &A2, gr);
  ErmTriangleAreaHessian((const double(*)[3])pr, Hr);
  rotate_vec9(R, g, Rg);
  rotate_mat9(R, H, RH);
  check(C_INV, name, "area rotation invariance: A, R g, R H R^T", fmax(fabs(A2 - A) / A, fmax(relerr(gr, Rg, 9, 0), relerr(Hr, RH, 81, 0))), TOL_INV);

  /* cotangent formula: grad_{p_i} A = (1/2) [cot(theta_{i+2}) (p_i - p_{i+1}) + cot(theta_{i+1}) (p_i - p_{i+2})].
     The reference itself cancels for near-degenerate angles (cot ~ 1/theta): the tolerance is
     scaled by kappa = max_i (|cot| |e| + |cot| |e|) / (2 |g_i|), the reference's own amplification. */
  {
    double e = 0, kappa = 1;
    for (int i = 0; i < 3; i++) {
      const int    i1 = (i + 1) % 3, i2 = (i + 2) % 3;
      const double c1 = 1 / tan(ErmTriangleCornerAngle(p, i1)), c2 = 1 / tan(ErmTriangleCornerAngle(p, i2));
      double       ref[3], e1[3], e2[3];
      for (int d = 0; d < 3; d++) {
        e1[d]  = p[i][d] - p[i1][d];
        e2[d]  = p[i][d] - p[i2][d];
        ref[d] = 0.5 * (c2 * e1[d] + c1 * e2[d]);
      }
      e     = fmax(e, relerr(&g[3 * i], ref, 3, maxabs(g, 9)));
      kappa = fmax(kappa, 0.5 * (fabs(c2) * sqrt(erm_kern_dot(e1, e1)) + fabs(c1) * sqrt(erm_kern_dot(e2, e2))) / maxabs(g, 9));
    }
    snprintf(what, sizeof what, "area gradient = (1/2) sum cot (p_i - p_j) [k=%.0e]", kappa);
    check(C_INV, name, what, e, TOL_INV * kappa);
  }

  /* Hessian-vector product and third contraction, several directions */
  for (int t = 0; t < 3; t++) {
    double w[9], Hw[9], Hwref[9], T[81], Tfd[81], Tr[81], RT[81], wr[9], Hwr[9], RHw[9];
    for (int i = 0; i < 9; i++) w[i] = urand();
    memcpy(w_glob, w, sizeof w);
    ErmTriangleAreaHessianVector(p, w, Hw);
    matvec(H, w, 9, Hwref);
    snprintf(what, sizeof what, "area HessianVector vs H*w (w #%d)", t);
    check(C_HV, name, what, relerr(Hw, Hwref, 9, 0), TOL_HV);
    ErmTriangleAreaThirdContract(p, w, T);
    fd_jac(hw_area_full, x, 9, h, Tfd);
    snprintf(what, sizeof what, "area ThirdContract vs FD of H*w (w #%d)", t);
    check(C_T, name, what, relerr(T, Tfd, 81, 0), TOL_T);
    snprintf(what, sizeof what, "area ThirdContract symmetry (w #%d)", t);
    check(C_SYM, name, what, symerr(T, 9), TOL_SYM);
    {
      /* the fused kernels of the bending + tension face passes against the ones above */
      double gv[9], Hwv[9], gk[9], Rk[27], TH[81], THref[81], erow = 0;
      ErmTriangleAreaGradientHessianVector(p, w, gv, Hwv);
      snprintf(what, sizeof what, "area GradientHessianVector vs g, H*w (w #%d)", t);
      check(C_HV, name, what, fmax(relerr(gv, g, 9, 0), relerr(Hwv, Hwref, 9, 0)), TOL_HV);
      for (int k = 0; k < 3; k++) {
        ErmTriangleAreaGradientHessianRow(p, k, gk, Rk);
        erow = fmax(erow, fmax(relerr(gk, g, 9, 0), relerr(Rk, &H[27 * k], 27, maxabs(H, 81))));
      }
      check(C_VAL, name, "area GradientHessianRow vs g and the rows of H", erow, TOL_HV);
      ErmTriangleAreaThirdContractHessian(p, w, 0.7, TH);
      for (int i = 0; i < 81; i++) THref[i] = T[i] + 0.7 * H[i];
      snprintf(what, sizeof what, "area ThirdContractHessian vs T + 0.7 H (w #%d)", t);
      check(C_VAL, name, what, relerr(TH, THref, 81, 0), TOL_HV);
    }
    if (t == 0) {
      check(C_INV, name, "area HessianVector translation invariance", trans_grad(Hw, 3), TOL_INV);
      check(C_INV, name, "area ThirdContract translation invariance", trans_hess(T, 3), TOL_INV);
      rotate_vec9(R, w, wr);
      ErmTriangleAreaHessianVector((const double(*)[3])pr, wr, Hwr);
      ErmTriangleAreaThirdContract((const double(*)[3])pr, wr, Tr);
      rotate_vec9(R, Hw, RHw);
      rotate_mat9(R, T, RT);
      check(C_INV, name, "area rotation invariance: Hw, T", fmax(relerr(Hwr, RHw, 9, 0), relerr(Tr, RT, 81, 0)), TOL_INV);
    }
  }

  /* ---------------- corner angles ---------------- */
  {
    double sum = 0, gs[9] = {0}, Hs[81] = {0}, gmax = 0, Hmax = 0;
    for (int k = 0; k < 3; k++) {
      double th, th2, u[3], v[3], a[3], b[3], nu, nv;
      g_k = k;
      /* independent value: theta = 2 atan2(|u/|u| - v/|v||, |u/|u| + v/|v||) */
      erm_kern_edges(p, k, u, v);
      nu = sqrt(erm_kern_dot(u, u)), nv = sqrt(erm_kern_dot(v, v));
      for (int d = 0; d < 3; d++) a[d] = u[d] / nu - v[d] / nv, b[d] = u[d] / nu + v[d] / nv;
      const double thref = 2 * atan2(sqrt(erm_kern_dot(a, a)), sqrt(erm_kern_dot(b, b)));
      th                 = ErmTriangleCornerAngle(p, k);
      snprintf(what, sizeof what, "angle %d value vs half-angle formula", k);
      check(C_VAL, name, what, fabs(th - thref) / thref, 1e-12);
      sum += th;
      ErmTriangleCornerAngleGradient(p, k, &th2, g);
      fd_grad(f_angle, x, 9, h, gfd);
      snprintf(what, sizeof what, "angle %d gradient vs FD", k);
      check(C_GRAD, name, what, relerr(g, gfd, 9, 0), TOL_GRAD);
      h_angle(x, H);
      fd_jac(g_angle, x, 9, h, Hfd);
      snprintf(what, sizeof what, "angle %d Hessian vs FD of gradient", k);
      check(C_HESS, name, what, relerr(H, Hfd, 81, 0), TOL_HESS);
      {
        /* documented closed forms f_i, f_ij of atan2(sqrt(D), gamma) */
        double al, be, ga, Hn[81], F[3][3], f[3];
        naive_scalars(p, k, &al, &be, &ga);
        const double S = sqrt(al * be - ga * ga), S3 = S * S * S;
        f[0] = ga / (2 * al * S), f[1] = ga / (2 * be * S), f[2] = -1 / S;
        F[0][0] = -ga / (2 * al * al * S) - be * ga / (4 * al * S3);
        F[1][1] = -ga / (2 * be * be * S) - al * ga / (4 * be * S3);
        F[0][1] = F[1][0] = -ga / (4 * S3);
        F[0][2] = F[2][0] = be / (2 * S3);
        F[1][2] = F[2][1] = al / (2 * S3);
        F[2][2] = -ga / S3;
        naive_hessian(p, k, f, F, Hn);
        snprintf(what, sizeof what, "angle %d Hessian = naive f_ij sum (cond 1/sin^2)", k);
        const double sn = S / sqrt(al * be);
        check(C_VAL, name, what, relerr(Hn, H, 81, 0), 1e-13 / (sn * sn));
      }
      snprintf(what, sizeof what, "angle %d Hessian symmetry", k);
      check(C_SYM, name, what, symerr(H, 9), TOL_SYM);
      snprintf(what, sizeof what, "angle %d translation invariance (g, H)", k);
      check(C_INV, name, what, fmax(trans_grad(g, 3), trans_hess(H, 3)), TOL_INV);
      ErmTriangleCornerAngleGradient((const double(*)[3])pr, k, &th, gr);
      ErmTriangleCornerAngleHessian((const double(*)[3])pr, k, Hr);
      rotate_vec9(R, g, Rg);
      rotate_mat9(R, H, RH);
      snprintf(what, sizeof what, "angle %d rotation invariance: theta, R g, R H R^T", k);
      check(C_INV, name, what, fmax(fabs(th - th2) / th2, fmax(relerr(gr, Rg, 9, 0), relerr(Hr, RH, 81, 0))), TOL_INV);
      for (int i = 0; i < 9; i++) gs[i] += g[i];
      for (int i = 0; i < 81; i++) Hs[i] += H[i];
      gmax = fmax(gmax, maxabs(g, 9));
      Hmax = fmax(Hmax, maxabs(H, 81));
    }
    check(C_SUM, name, "angle sum - pi (absolute)", fabs(sum - PI), TOL_SUM);
    check(C_INV, name, "sum of angle gradients = 0", maxabs(gs, 9) / gmax, TOL_INV);
    check(C_INV, name, "sum of angle Hessians = 0", maxabs(Hs, 81) / Hmax, TOL_INV);
  }

  /* ---------------- volume ---------------- */
  {
    double V, Vr, w[9], Hw[9], Hwref[9];
    ErmTriangleVolumeDerivatives(p, &V, g, H);
    check(C_VAL, name, "volume value vs ErmTriangleVolume", fabs(V - ErmTriangleVolume(p)) / fabs(V), 1e-15);
    const double hv = 1e-6 * maxabs(x, 9); /* V is not translation invariant: its scale is |p| */
    fd_grad(f_vol, x, 9, hv, gfd);
    check(C_GRAD, name, "volume gradient vs FD", relerr(g, gfd, 9, 0), TOL_GRAD);
    fd_jac(g_vol, x, 9, hv, Hfd);
    check(C_HESS, name, "volume Hessian vs FD of gradient", relerr(H, Hfd, 81, 0), TOL_HESS);
    check(C_SYM, name, "volume Hessian symmetry", symerr(H, 9), TOL_SYM);
    {
      double Hchk[81];
      h_vol(x, Hchk);
      check(C_VAL, name, "volume Hessian-only call = full call", relerr(Hchk, H, 81, 0), 0);
    }
    for (int i = 0; i < 9; i++) w[i] = urand();
    ErmTriangleVolumeHessianVector(p, w, Hw);
    matvec(H, w, 9, Hwref);
    check(C_HV, name, "volume HessianVector vs H*w", relerr(Hw, Hwref, 9, 0), TOL_HV);
    ErmTriangleVolumeDerivatives((const double(*)[3])pr, &Vr, gr, Hr);
    rotate_vec9(R, g, Rg);
    rotate_mat9(R, H, RH);
    check(C_INV, name, "volume rotation invariance: V, R g, R H R^T", fmax(fabs(Vr - V) / fabs(V), fmax(relerr(gr, Rg, 9, 0), relerr(Hr, RH, 81, 0))), 1e-11);
    /* homogeneity: V is cubic, so p . g = 3 V */
    double pg = 0;
    for (int i = 0; i < 9; i++) pg += x[i] * g[i];
    check(C_INV, name, "volume Euler identity p.g = 3V", fabs(pg - 3 * V) / fabs(V), 1e-11);
  }

  /* ---------------- segments: the three edges ---------------- */
  for (int k = 0; k < 3; k++) {
    const int q1 = (k + 1) % 3;
    double    y[6], l, l2, gq[6], gqfd[6], gq2[6], Hq[36], Hqfd[36];
    memcpy(y, p[k], 3 * sizeof(double));
    memcpy(y + 3, p[q1], 3 * sizeof(double));
    const double(*q)[3] = (const double(*)[3])y;
    const double hs     = 1e-6 * ErmSegmentLength(q);
    ErmSegmentLengthDerivatives(q, &l, gq, Hq);
    ErmSegmentLengthGradient(q, &l2, gq2);
    snprintf(what, sizeof what, "segment %d%d value, gradient variants agree", k, q1);
    check(C_VAL, name, what, fmax(fmax(fabs(l - l2), fabs(l - f_seg(y))) / l, relerr(gq, gq2, 6, 0)), 0);
    fd_grad(f_seg, y, 6, hs, gqfd);
    snprintf(what, sizeof what, "segment %d%d gradient vs FD", k, q1);
    check(C_GRAD, name, what, relerr(gq, gqfd, 6, 0), TOL_GRAD);
    fd_jac(g_seg, y, 6, hs, Hqfd);
    snprintf(what, sizeof what, "segment %d%d Hessian vs FD of gradient", k, q1);
    check(C_HESS, name, what, relerr(Hq, Hqfd, 36, 0), TOL_HESS);
    {
      double Hchk[36];
      h_seg(y, Hchk);
      snprintf(what, sizeof what, "segment %d%d Hessian symmetry, invariance", k, q1);
      check(C_SYM, name, what, fmax(symerr(Hchk, 6), fmax(trans_grad(gq, 2), trans_hess(Hchk, 2))), TOL_SYM);
    }
  }
}

/* triangle from plane coordinates (x,y) of its corners, then rotated and shifted into general position */
static void place(const double c[3][2], double p[3][3])
{
  static const double shift[3] = {0.31, -0.22, 0.74};
  double              R[3][3];
  random_rotation(R);
  for (int k = 0; k < 3; k++)
    for (int a = 0; a < 3; a++) p[k][a] = R[a][0] * c[k][0] + R[a][1] * c[k][1] + shift[a];
}

int main(void)
{
  double p[3][3];
  char   name[32];

  for (int t = 0; t < 4; t++) {
    for (int i = 0; i < 9; i++) (&p[0][0])[i] = urand();
    snprintf(name, sizeof name, "random%d", t);
    test_triangle(name, (const double(*)[3])p);
  }
  {
    const double c[3][2] = {
      {0,    0},
      {1,    0},
      {0.2, 1}
    };
    place(c, p);
    test_triangle("acute", (const double(*)[3])p);
  }
  {
    /* needle: one short edge, aspect ratio (longest edge / smallest altitude) 1e3 */
    const double c[3][2] = {
      {0, 0   },
      {1, 0   },
      {1, 1e-3}
    };
    place(c, p);
    test_triangle("skinny-needle", (const double(*)[3])p);
  }
  {
    /* cap: an angle near 180 degrees, aspect ratio 1e3 */
    const double c[3][2] = {
      {0,   0   },
      {1,   0   },
      {0.4, 1e-3}
    };
    place(c, p);
    test_triangle("skinny-cap", (const double(*)[3])p);
  }
  {
    /* obtuse: 170 degrees at corner 0 */
    const double t       = 170 * PI / 180;
    const double c[3][2] = {
      {0,                0               },
      {1,                0               },
      {0.8 * cos(t), 0.8 * sin(t)}
    };
    place(c, p);
    test_triangle("obtuse170", (const double(*)[3])p);
  }
  {
    /* almost right isosceles: right angle at corner 0 up to 1e-7 */
    const double c[3][2] = {
      {0,    0          },
      {1,    0          },
      {1e-7, 1 + 1e-7}
    };
    place(c, p);
    test_triangle("right-isosceles", (const double(*)[3])p);
  }
  {
    /* far from the origin (coordinates ~100): translation-invariant kernels must not care */
    for (int i = 0; i < 9; i++) (&p[0][0])[i] = urand() + (i % 3 == 0 ? 100 : -60);
    test_triangle("far-away", (const double(*)[3])p);
  }

  printf("\nworst error per category:\n");
  for (int c = 0; c < C_NCAT; c++) printf("  %-24s %9.3e\n", catname[c], catmax[c]);
  if (nfail) {
    printf("\nFAILED %d of %d checks:\n", nfail, ncheck);
    for (int i = 0; i < nfail && i < 64; i++) printf("  %s\n", failed[i]);
    return 1;
  }
  printf("\nall %d kernel checks passed\n", ncheck);
  return 0;
}
