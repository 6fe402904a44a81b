/* Unit test of the self-avoidance kernels (include/ermorph/private/kernels/selfavoid.h): face
   cross product Jacobian and contracted Hessian, normalisation, the vertex normal of a star
   (Jacobian and contracted Hessian), the ray-plane distance t(x, n, a, b, c) (gradient and
   Hessian) and the Lennard-Jones profile, all against central differences; plus symmetry,
   translation invariance of t, and t for a known geometry. Plain C; returns 1 on any failure. */
#include <ermorph/private/kernels/selfavoid.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

static int nfail, ncheck;

static void check(const char *what, double err, double tol)
{
  const int ok = err <= tol; /* NaN fails */
  ncheck++;
  printf("  %-4s %-60s err %9.3e (tol %.0e)\n", ok ? "ok" : "FAIL", what, err, tol);
  if (!ok) nfail++;
}

static double relerr(const double *a, const double *b, int n)
{
  double m = 0, s = 0;
  for (int i = 0; i < n; i++) {
    const double d = fabs(a[i] - b[i]);
    if (d != d) return NAN;
    m = fmax(m, d);
    s = fmax(s, fabs(b[i]));
  }
  return m / fmax(s, 1e-300);
}

static double asym(const double *H, int n)
{
  double m = 0, s = 0;
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      m = fmax(m, fabs(H[n * i + j] - H[n * j + i]));
      s = fmax(s, fabs(H[n * i + j]));
    }
  return m / fmax(s, 1e-300);
}

/* deterministic pseudo-random numbers in [-1, 1] */
static double rnd(void)
{
  static unsigned long long s = 88172645463325252ULL;
  s ^= s << 13, s ^= s >> 7, s ^= s << 17;
  return (double)(s % 2000001) / 1000000.0 - 1.0;
}

/* ------------------------------------------------------------- ray-plane distance */
static double T(const double y[15], double g[15], double H[225])
{
  double p[3][3], Q;
  for (int k = 0; k < 3; k++)
    for (int d = 0; d < 3; d++) p[k][d] = y[6 + 3 * k + d];
  return ErmRayPlaneDistance(y, y + 3, p, &Q, g, H);
}

static void test_ray(const char *label, const double y0[15])
{
  double       y[15], g[15], H[225], gfd[15], Hfd[225], gp[15], gm[15], tp, tm, t;
  const double h = 1e-6;
  char         what[128];
  memcpy(y, y0, sizeof y);
  t = T(y, g, H);
  for (int j = 0; j < 15; j++) {
    y[j] = y0[j] + h;
    tp   = T(y, gp, NULL);
    y[j] = y0[j] - h;
    tm   = T(y, gm, NULL);
    y[j] = y0[j];
    gfd[j] = (tp - tm) / (2 * h);
    for (int i = 0; i < 15; i++) Hfd[15 * i + j] = (gp[i] - gm[i]) / (2 * h);
  }
  printf("%s: t = %.10g\n", label, t);
  snprintf(what, sizeof what, "%s: grad t vs FD", label);
  check(what, relerr(g, gfd, 15), 1e-8);
  snprintf(what, sizeof what, "%s: Hessian t vs FD of gradient", label);
  check(what, relerr(H, Hfd, 225), 1e-7);
  snprintf(what, sizeof what, "%s: Hessian symmetry", label);
  check(what, asym(H, 15), 1e-15);
  {
    /* translating x, a, b, c together leaves t unchanged: the x, a, b, c gradient blocks sum to 0 */
    double s = 0, sc = 0;
    for (int d = 0; d < 3; d++) {
      const double v = g[d] + g[6 + d] + g[9 + d] + g[12 + d];
      s              = fmax(s, fabs(v));
    }
    for (int i = 0; i < 15; i++) sc = fmax(sc, fabs(g[i]));
    snprintf(what, sizeof what, "%s: translation invariance of t", label);
    check(what, s / sc, 1e-14);
  }
  {
    /* t is homogeneous of degree -1 in n: n . grad_n t = -t */
    const double e = y0[3] * g[3] + y0[4] * g[4] + y0[5] * g[5];
    snprintf(what, sizeof what, "%s: n . dt/dn = -t", label);
    check(what, fabs(e + t) / fabs(t), 1e-13);
  }
}

/* -------------------------------------------------------------- vertex normal of a star */
#define NSL 7 /* centre + 6 ring vertices */
static const int star_slot[6][3] = {
  {0, 1, 2},
  {0, 2, 3},
  {0, 3, 4},
  {0, 4, 5},
  {0, 5, 6},
  {0, 6, 1}
};

static void star_faces(const double z[3 * NSL], double p[6][3][3])
{
  for (int f = 0; f < 6; f++)
    for (int k = 0; k < 3; k++)
      for (int d = 0; d < 3; d++) p[f][k][d] = z[3 * star_slot[f][k] + d];
}

/* w . n as a function of the star coordinates */
static double wn(const double z[3 * NSL], const double w[3], double grad[3 * NSL])
{
  double p[6][3][3], m[3], n[3], Jm[9 * NSL], Jn[9 * NSL];
  star_faces(z, p);
  ErmVertexNormalDerivatives(6, (const double(*)[3][3])p, star_slot, NSL, m, n, Jm, Jn);
  if (grad)
    for (int c = 0; c < 3 * NSL; c++) grad[c] = w[0] * Jn[c] + w[1] * Jn[3 * NSL + c] + w[2] * Jn[6 * NSL + c];
  return erm_kern_dot(w, n);
}

static void test_star(void)
{
  const int    nz = 3 * NSL;
  double       z0[3 * NSL], z[3 * NSL], w[3] = {0.3, -1.2, 0.7}, g[3 * NSL], gfd[3 * NSL], H[9 * NSL * NSL], Hfd[9 * NSL * NSL], gp[3 * NSL], gm[3 * NSL];
  double       p[6][3][3], m[3], n[3], Jm[9 * NSL], Jn[9 * NSL];
  const double h = 1e-6;
  /* a jittered, bumped hexagonal star */
  z0[0] = 0.01, z0[1] = -0.02, z0[2] = 0.05;
  for (int j = 0; j < 6; j++) {
    const double a = j * 3.14159265358979 / 3;
    z0[3 * (j + 1)]     = cos(a) + 0.1 * rnd();
    z0[3 * (j + 1) + 1] = sin(a) + 0.1 * rnd();
    z0[3 * (j + 1) + 2] = 0.2 * rnd();
  }
  memcpy(z, z0, sizeof z);
  wn(z, w, g);
  for (int i = 0; i < nz * nz; i++) H[i] = 0;
  star_faces(z, p);
  ErmVertexNormalDerivatives(6, (const double(*)[3][3])p, star_slot, NSL, m, n, Jm, Jn);
  ErmVertexNormalHessianContract(6, star_slot, NSL, m, Jm, w, 1.0, H);
  for (int j = 0; j < nz; j++) {
    double ep, em;
    z[j] = z0[j] + h;
    ep   = wn(z, w, gp);
    z[j] = z0[j] - h;
    em   = wn(z, w, gm);
    z[j] = z0[j];
    gfd[j] = (ep - em) / (2 * h);
    for (int i = 0; i < nz; i++) Hfd[nz * i + j] = (gp[i] - gm[i]) / (2 * h);
  }
  printf("vertex normal of a jittered star: n = (%.6f, %.6f, %.6f), |m| = %.6f\n", n[0], n[1], n[2], sqrt(erm_kern_dot(m, m)));
  check("star: d(w.n)/dz (Jn) vs FD", relerr(g, gfd, nz), 1e-8);
  check("star: d2(w.n)/dz2 vs FD of gradient", relerr(H, Hfd, nz * nz), 1e-7);
  check("star: Hessian symmetry", asym(H, nz), 1e-13);
  {
    /* n is unit and Jn is orthogonal to n (n . dn = 0) */
    double e = 0;
    for (int c = 0; c < nz; c++) e = fmax(e, fabs(n[0] * Jn[c] + n[1] * Jn[nz + c] + n[2] * Jn[2 * nz + c]));
    check("star: |n| = 1", fabs(sqrt(erm_kern_dot(n, n)) - 1), 1e-15);
    check("star: n . dn/dz = 0", e, 1e-14);
  }
  {
    /* face cross product: Jacobian and contracted Hessian vs FD of one face */
    double pf[3][3], mf[3], J[27], Jfd[27], Hc[81], Hcfd[81], wm[3] = {0.4, 0.1, -0.9};
    memcpy(pf, p[2], sizeof pf);
    ErmFaceCrossDerivatives(pf, mf, J);
    ErmFaceCrossHessianContract(wm, Hc);
    for (int j = 0; j < 9; j++) {
      double mp[3], mm[3], Jp[27], Jmm[27];
      const double v = pf[j / 3][j % 3];
      pf[j / 3][j % 3] = v + h;
      ErmFaceCrossDerivatives(pf, mp, Jp);
      pf[j / 3][j % 3] = v - h;
      ErmFaceCrossDerivatives(pf, mm, Jmm);
      pf[j / 3][j % 3] = v;
      for (int r = 0; r < 3; r++) Jfd[9 * r + j] = (mp[r] - mm[r]) / (2 * h);
      for (int i = 0; i < 9; i++) Hcfd[9 * i + j] = (wm[0] * (Jp[i] - Jmm[i]) + wm[1] * (Jp[9 + i] - Jmm[9 + i]) + wm[2] * (Jp[18 + i] - Jmm[18 + i])) / (2 * h);
    }
    check("face cross product: Jacobian vs FD", relerr(J, Jfd, 27), 1e-9);
    check("face cross product: d2(w.m) vs FD", relerr(Hc, Hcfd, 81), 1e-9);
    check("face cross product = 2 A n (|m| = 2 area)", fabs(sqrt(erm_kern_dot(mf, mf)) - 2 * ErmTriangleArea((const double(*)[3])pf)) / sqrt(erm_kern_dot(mf, mf)), 1e-14);
  }
}

static void test_lj(void)
{
  const double Delta = 0.1, h = 1e-7;
  for (int s = -1; s <= 1; s += 2) {
    const double t = s * 0.1234;
    double       phi, d1, d2, pp, pm, dp, dm;
    ErmLennardJones(Delta, t, &phi, &d1, &d2);
    ErmLennardJones(Delta, t + h, &pp, &dp, NULL);
    ErmLennardJones(Delta, t - h, &pm, &dm, NULL);
    printf("Lennard-Jones at t = %g: phi %.10g phi' %.10g phi'' %.10g\n", t, phi, d1, d2);
    check("LJ: phi' vs FD", fabs(d1 - (pp - pm) / (2 * h)) / fabs(d1), 1e-7);
    check("LJ: phi'' vs FD", fabs(d2 - (dp - dm) / (2 * h)) / fabs(d2), 1e-7);
  }
  {
    /* minimum at 2^(1/6) Delta, value -1/4 */
    double phi, d1;
    ErmLennardJones(Delta, pow(2.0, 1.0 / 6) * Delta, &phi, &d1, NULL);
    check("LJ: phi(2^(1/6) Delta) = -1/4", fabs(phi + 0.25), 1e-15);
    check("LJ: phi'(2^(1/6) Delta) = 0", fabs(d1) * Delta, 1e-13);
  }
}

int main(void)
{
  {
    /* a known geometry: triangle in the plane z = 0.7, vertex at the origin, tilted ray */
    const double x[3] = {0, 0, 0}, n[3] = {0.1, 0.2, 1}, p[3][3] = {
                                                              {-1, -1, 0.7},
                                                              {2,  -1, 0.7},
                                                              {0,  2,  0.7}
    };
    double Q, t = ErmRayPlaneDistance(x, n, p, &Q, NULL, NULL);
    printf("plane z = 0.7, direction (0.1, 0.2, 1): t = %.17g\n", t);
    check("t = 0.7 / n_z for a horizontal plane", fabs(t - 0.7), 1e-15);
    check("ray inside the triangle", ErmRayTriangleInside(x, n, p, (double[3]){0, 0, 9}, t, 1e-12) ? 0 : 1, 0);
  }
  {
    double y[15];
    for (int i = 0; i < 15; i++) y[i] = 0.5 * rnd();
    y[3] = 0.2, y[4] = -0.1, y[5] = 0.97;                                 /* direction */
    y[6 + 2] += 0.6, y[9 + 2] += 0.7, y[12 + 2] += 0.65;                  /* triangle above */
    y[6] += -0.8, y[9] += 0.9, y[13] += 0.9;                              /* spread it out */
    test_ray("random triangle above", y);
    y[3] = 1.3, y[4] = 0.4, y[5] = -2.1; /* non-unit direction, hit behind (t < 0) */
    test_ray("non-unit direction, t < 0", y);
  }
  test_star();
  test_lj();
  printf("%s: %d of %d checks failed\n", nfail ? "FAILED" : "PASSED", nfail, ncheck);
  return nfail ? 1 : 0;
}
