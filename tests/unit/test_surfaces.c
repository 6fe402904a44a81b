/* Validation surfaces: counts, topology, areas against closed forms (with convergence orders),
   dual areas, orientation, discrete Gauss-Bonnet, jitter, and rejection of bad options. */
#include <ermorph.h>

#include "test_check.h"

typedef enum { KIND_SPHERE, KIND_CYLINDER, KIND_TORUS, KIND_FLAT, KIND_SCHWARZP, KIND_HELICOID } Kind;

typedef struct {
  const char *name;
  Kind        kind;
  PetscInt    lmin, lmax, chi, nloops;
  PetscReal   tol0; /* allowed relative area error at level 0; shrinks as 4^-N */
} Case;

/* default parameters of the generators (see src/mesh/surfaces/) */
static const PetscReal R = 1, TorusR = 1, TorusRm = 0.70710678118654752440, HelR = 1, Helr = 0.2, Helc = 0.25;

static PetscReal HelicoidArea(PetscReal r, PetscReal Ro, PetscReal c)
{
  PetscReal F1 = Ro * PetscSqrtReal(Ro * Ro + c * c) + c * c * PetscLogReal(Ro / c + PetscSqrtReal(Ro * Ro / (c * c) + 1));
  PetscReal F0 = r * PetscSqrtReal(r * r + c * c) + c * c * PetscLogReal(r / c + PetscSqrtReal(r * r / (c * c) + 1));
  return PETSC_PI * (F1 - F0);
}

static PetscReal ExactArea(Kind k)
{
  switch (k) {
  case KIND_SPHERE:
    return 4 * PETSC_PI * R * R;
  case KIND_CYLINDER:
    return 2 * PETSC_PI * R * (2 * PETSC_PI * R);
  case KIND_TORUS:
    return 4 * PETSC_PI * PETSC_PI * TorusR * TorusRm;
  case KIND_FLAT:
    return 1;
  case KIND_SCHWARZP:
    return 3; /* the level-0 polyhedron is flat: refinement keeps 3 L^2 exactly */
  case KIND_HELICOID:
    return HelicoidArea(Helr, HelR, Helc);
  }
  return 0;
}

static void Corners(const PetscReal *x, const PetscInt *fv, const ErmOffset *fo, const PetscReal L[3], PetscInt f, PetscReal p[3][3])
{
  for (int k = 0; k < 3; k++)
    for (int d = 0; d < 3; d++) p[k][d] = x[3 * fv[3 * f + k] + d] + L[d] * fo[9 * f + 3 * k + d];
}

static void Cross(const PetscReal a[3], const PetscReal b[3], PetscReal c[3])
{
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}
static PetscReal Dot(const PetscReal a[3], const PetscReal b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* Segment a->b against triangle (Moller-Trumbore); counts proper crossings only. */
static int SegmentCrossesTriangle(const PetscReal a[3], const PetscReal b[3], PetscReal p[3][3])
{
  PetscReal dir[3], e1[3], e2[3], h[3], s[3], q[3], det, u, v, t;

  for (int d = 0; d < 3; d++) {
    dir[d] = b[d] - a[d];
    e1[d]  = p[1][d] - p[0][d];
    e2[d]  = p[2][d] - p[0][d];
    s[d]   = a[d] - p[0][d];
  }
  Cross(dir, e2, h);
  det = Dot(e1, h);
  if (PetscAbsReal(det) < 1e-300) return 0;
  u = Dot(s, h) / det;
  if (u < 0 || u > 1) return 0;
  Cross(s, e1, q);
  v = Dot(dir, q) / det;
  if (v < 0 || u + v > 1) return 0;
  t = Dot(e2, q) / det;
  return t >= 0 && t <= 1;
}

/* Schwarz P side test: q is on the side of the beams through the cell centre iff the segment to a
   point on the x beam's axis (slightly off-axis, to stay generic) crosses the surface an even
   number of times, counting the 27 nearest images of every face. */
static PetscBool PInside(const PetscReal *x, const PetscInt *fv, const ErmOffset *fo, PetscInt nf, const PetscReal L[3], const PetscReal q[3])
{
  const PetscReal ref[3] = {q[0], L[1] * (0.5 + 0.0123), L[2] * (0.5 - 0.0071)};
  PetscReal       lo[3], hi[3];
  int             n = 0;

  for (int d = 0; d < 3; d++) {
    lo[d] = PetscMin(q[d], ref[d]);
    hi[d] = PetscMax(q[d], ref[d]);
  }
  for (PetscInt f = 0; f < nf; f++) {
    PetscReal p0[3][3];
    Corners(x, fv, fo, L, f, p0);
    for (int kx = -1; kx <= 1; kx++)
      for (int ky = -1; ky <= 1; ky++)
        for (int kz = -1; kz <= 1; kz++) {
          const int k[3] = {kx, ky, kz};
          PetscReal p[3][3];
          PetscBool miss = PETSC_FALSE;
          for (int c = 0; c < 3; c++)
            for (int d = 0; d < 3; d++) p[c][d] = p0[c][d] + L[d] * k[d];
          for (int d = 0; d < 3 && !miss; d++) {
            PetscReal mn = PetscMin(p[0][d], PetscMin(p[1][d], p[2][d])), mx = PetscMax(p[0][d], PetscMax(p[1][d], p[2][d]));
            miss = (PetscBool)(mx < lo[d] || mn > hi[d]);
          }
          if (!miss) n += SegmentCrossesTriangle(q, ref, p);
        }
  }
  return (PetscBool)(n % 2 == 0);
}

/* Volume fraction of the centre side, by the midpoint rule on a G^3 grid (exact for the level-0
   polyhedron when G is a multiple of 4, since its faces lie on the grid's cell planes). */
static PetscErrorCode PVolumeFraction(ErmMesh mesh, PetscInt G, PetscReal *frac)
{
  Vec                X;
  const PetscScalar *x;
  const PetscInt    *fv;
  const ErmOffset   *fo;
  PetscReal          L[3];
  PetscInt           nf, in = 0;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetSizes(mesh, NULL, &nf, NULL, NULL));
  PetscCall(ErmMeshGetCell(mesh, L, NULL));
  PetscCall(ErmMeshGetFaces(mesh, &fv, &fo));
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(VecGetArrayRead(X, &x));
  for (PetscInt i = 0; i < G; i++)
    for (PetscInt j = 0; j < G; j++)
      for (PetscInt k = 0; k < G; k++) {
        const PetscReal q[3] = {L[0] * (i + 0.5) / G, L[1] * (j + 0.5) / G, L[2] * (k + 0.5) / G};
        if (PInside(x, fv, fo, nf, L, q)) in++;
      }
  PetscCall(VecRestoreArrayRead(X, &x));
  *frac = (PetscReal)in / (PetscReal)(G * G * G);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The exact outward direction at p (for the periodic P surface: by the side test). */
static PetscErrorCode CheckOrientation(ErmMesh mesh, Kind kind, PetscReal *worst)
{
  Vec                X;
  const PetscScalar *x;
  const PetscInt    *fv;
  const ErmOffset   *fo;
  PetscReal          L[3];
  PetscInt           nf;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetSizes(mesh, NULL, &nf, NULL, NULL));
  PetscCall(ErmMeshGetCell(mesh, L, NULL));
  PetscCall(ErmMeshGetFaces(mesh, &fv, &fo));
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(VecGetArrayRead(X, &x));
  *worst = 1;
  for (PetscInt f = 0; f < nf; f++) {
    PetscReal p[3][3], e1[3], e2[3], n[3], c[3], out[3] = {0, 0, 0}, nn, on, cos;
    Corners(x, fv, fo, L, f, p);
    for (int d = 0; d < 3; d++) {
      e1[d] = p[1][d] - p[0][d];
      e2[d] = p[2][d] - p[0][d];
      c[d]  = (p[0][d] + p[1][d] + p[2][d]) / 3;
    }
    Cross(e1, e2, n);
    nn = PetscSqrtReal(Dot(n, n));
    switch (kind) {
    case KIND_SPHERE:
      for (int d = 0; d < 3; d++) out[d] = c[d];
      break;
    case KIND_CYLINDER:
      out[0] = c[0];
      out[1] = c[1];
      break;
    case KIND_TORUS: {
      PetscReal rho = PetscSqrtReal(c[0] * c[0] + c[1] * c[1]);
      out[0]        = c[0] - TorusR * c[0] / rho;
      out[1]        = c[1] - TorusR * c[1] / rho;
      out[2]        = c[2];
    } break;
    case KIND_FLAT:
    case KIND_HELICOID:
      out[2] = 1;
      break;
    case KIND_SCHWARZP: {
      PetscReal a[3], b[3], eps = 1e-3 * L[0];
      for (int d = 0; d < 3; d++) {
        a[d] = c[d] + eps * n[d] / nn;
        b[d] = c[d] - eps * n[d] / nn;
      }
      /* outside along +n, inside along -n */
      const PetscReal sgn = (!PInside(x, fv, fo, nf, L, a) && PInside(x, fv, fo, nf, L, b)) ? 1 : -1;
      for (int d = 0; d < 3; d++) out[d] = sgn * n[d];
    } break;
    }
    on  = PetscSqrtReal(Dot(out, out));
    cos = Dot(n, out) / (nn * on);
    *worst = PetscMin(*worst, cos);
  }
  PetscCall(VecRestoreArrayRead(X, &x));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode MinAngle(ErmMesh mesh, PetscReal *deg)
{
  Vec                X;
  const PetscScalar *x;
  const PetscInt    *fv;
  const ErmOffset   *fo;
  PetscReal          L[3], amin = PETSC_PI;
  PetscInt           nf;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetSizes(mesh, NULL, &nf, NULL, NULL));
  PetscCall(ErmMeshGetCell(mesh, L, NULL));
  PetscCall(ErmMeshGetFaces(mesh, &fv, &fo));
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(VecGetArrayRead(X, &x));
  for (PetscInt f = 0; f < nf; f++) {
    PetscReal p[3][3];
    Corners(x, fv, fo, L, f, p);
    for (int k = 0; k < 3; k++) {
      PetscReal u[3], w[3], c[3];
      for (int d = 0; d < 3; d++) {
        u[d] = p[(k + 1) % 3][d] - p[k][d];
        w[d] = p[(k + 2) % 3][d] - p[k][d];
      }
      Cross(u, w, c);
      amin = PetscMin(amin, PetscAtan2Real(PetscSqrtReal(Dot(c, c)), Dot(u, w)));
    }
  }
  PetscCall(VecRestoreArrayRead(X, &x));
  *deg = amin * 180 / PETSC_PI;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Sum over interior vertices of (2 pi - angle sum) plus over edge vertices of (pi - angle sum). */
static PetscErrorCode GaussBonnet(ErmMesh mesh, PetscReal *total, PetscReal *dualsum)
{
  const ErmGeometry *g;
  const uint8_t     *flags;
  PetscInt           nv;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetSizes(mesh, &nv, NULL, NULL, NULL));
  PetscCall(ErmMeshRequireGeometry(mesh, ERM_GEOM_VERTEX_ANGLE_SUMS | ERM_GEOM_VERTEX_DUAL_AREAS | ERM_GEOM_FACE_AREAS));
  PetscCall(ErmMeshGetGeometry(mesh, &g));
  PetscCall(ErmMeshGetVertexFlags(mesh, &flags));
  *total = *dualsum = 0;
  for (PetscInt v = 0; v < nv; v++) {
    *total += ((flags[v] & ERM_VERTEX_EDGE) ? PETSC_PI : 2 * PETSC_PI) - g->vertexAngleSums[v];
    *dualsum += g->vertexDualAreas[v];
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode CheckCounts(const Case *c, PetscInt N, PetscInt nv, PetscInt nf)
{
  const PetscInt p4 = (PetscInt)1 << (2 * N), p2 = (PetscInt)1 << N;

  PetscFunctionBeginUser;
  switch (c->kind) {
  case KIND_SPHERE:
    CHECK(nv == 10 * p4 + 2 && nf == 20 * p4, "sphere level %" PetscInt_FMT ": %" PetscInt_FMT " vertices, %" PetscInt_FMT " faces; expected %" PetscInt_FMT ", %" PetscInt_FMT, N, nv, nf, 10 * p4 + 2, 20 * p4);
    break;
  case KIND_FLAT:
    CHECK(nv == p4 && nf == 2 * p4, "flat level %" PetscInt_FMT ": %" PetscInt_FMT " vertices, %" PetscInt_FMT " faces; expected %" PetscInt_FMT ", %" PetscInt_FMT, N, nv, nf, p4, 2 * p4);
    break;
  case KIND_CYLINDER: /* 8 2^N around, 10 2^N rings for R = 1, L = 2 pi */
    CHECK(nv == 80 * p4 && nf == 160 * p4, "cylinder level %" PetscInt_FMT ": %" PetscInt_FMT " vertices, %" PetscInt_FMT " faces; expected %" PetscInt_FMT ", %" PetscInt_FMT, N, nv, nf, 80 * p4, 160 * p4);
    break;
  case KIND_TORUS: /* 8 2^N rings; the Clifford torus is conformally square, so round(sqrt(3)/2 8) = 7 2^N per ring */
    CHECK(nv == 56 * p4 && nf == 112 * p4, "torus level %" PetscInt_FMT ": %" PetscInt_FMT " vertices, %" PetscInt_FMT " faces; expected %" PetscInt_FMT ", %" PetscInt_FMT, N, nv, nf, 56 * p4, 112 * p4);
    break;
  case KIND_SCHWARZP:
    CHECK(nv == 24 * p4 - 4 && nf == 48 * p4, "schwarzp level %" PetscInt_FMT ": %" PetscInt_FMT " vertices, %" PetscInt_FMT " faces; expected %" PetscInt_FMT ", %" PetscInt_FMT, N, nv, nf, 24 * p4 - 4, 48 * p4);
    break;
  case KIND_HELICOID: { /* 16 2^N around, n_v0 2^N strips */
    PetscInt nu = 16 * p2, nw = nf / (2 * nu);
    CHECK(nf == 2 * nu * nw && nv == nu * (nw + 1) && nw % p2 == 0, "helicoid level %" PetscInt_FMT ": %" PetscInt_FMT " vertices, %" PetscInt_FMT " faces do not form a 16 2^N x (n_v0 2^N) grid", N, nv, nf);
  } break;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* serial: the checks that walk local arrays run only when this rank holds the whole mesh */
static PetscBool Serial = PETSC_TRUE;

static PetscErrorCode RunCase(const Case *c)
{
  PetscReal err_prev = -1, exact = ExactArea(c->kind), vol_prev = -1;

  PetscFunctionBeginUser;
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s: exact area %.10g\n", c->name, (double)exact));
  for (PetscInt N = c->lmin; N <= c->lmax; N++) {
    ErmSurfaceParams p;
    ErmMesh          mesh;
    PetscInt         nv, nf, nbe, chi, nloops;
    PetscReal        area = 0, dual = 0, gb = 0, worst = 0, amin = 0, rel, vol = 0;

    PetscCall(ErmSurfaceParamsDefault(&p));
    p.refine = N;
    PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, c->name, &p, &mesh));
    PetscCall(ErmMeshGetSizes(mesh, &nv, &nf, &nbe, NULL));
    PetscCall(ErmMeshGetEulerCharacteristic(mesh, &chi));
    PetscCall(ErmMeshGetBoundaryLoopCount(mesh, &nloops));
    PetscCall(ErmMeshGetArea(mesh, &area));
    PetscCall(ErmMeshGetVolume(mesh, &vol));
    if (Serial) {
      PetscCall(GaussBonnet(mesh, &gb, &dual));
      PetscCall(MinAngle(mesh, &amin));
    } else {
      gb   = 2 * PETSC_PI * chi;
      dual = area;
    }
    PetscCall(CheckCounts(c, N, nv, nf));
    rel = PetscAbsReal(area - exact) / exact;
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "  level %" PetscInt_FMT ": V %" PetscInt_FMT " F %" PetscInt_FMT " free edges %" PetscInt_FMT " loops %" PetscInt_FMT " chi %" PetscInt_FMT "; area %.12g rel.err %.3e", N, nv, nf, nbe, nloops, chi, (double)area, (double)rel));
    if (err_prev > 0 && rel > 0) PetscCall(PetscPrintf(PETSC_COMM_WORLD, " (order %.3f)", (double)(PetscLog2Real(err_prev / rel))));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "; |sum dual - area| %.1e; Gauss-Bonnet %.3e (2 pi chi %.6f); min angle %.2f deg\n", (double)PetscAbsReal(dual - area), (double)(gb - 2 * PETSC_PI * chi), (double)(2 * PETSC_PI * chi), (double)amin));
    CHECK(chi == c->chi, "%s level %" PetscInt_FMT ": Euler characteristic %" PetscInt_FMT ", expected %" PetscInt_FMT, c->name, N, chi, c->chi);
    CHECK(nloops == c->nloops, "%s level %" PetscInt_FMT ": %" PetscInt_FMT " boundary loops, expected %" PetscInt_FMT, c->name, N, nloops, c->nloops);
    CHECK((nbe == 0) == (c->nloops == 0), "%s level %" PetscInt_FMT ": %" PetscInt_FMT " free edges", c->name, N, nbe);
    CHECK(rel <= c->tol0 * PetscPowReal(4.0, -(PetscReal)N) + 1e-13, "%s level %" PetscInt_FMT ": area %.12g is off the exact %.12g by %.3e (relative), more than %.3e", c->name, N, (double)area, (double)exact, (double)rel, (double)(c->tol0 * PetscPowReal(4.0, -(PetscReal)N)));
    CHECK(PetscAbsReal(dual - area) <= 1e-12 * area, "%s level %" PetscInt_FMT ": dual areas sum to %.15g, area %.15g", c->name, N, (double)dual, (double)area);
    CHECK(PetscAbsReal(gb - 2 * PETSC_PI * chi) <= 1e-10, "%s level %" PetscInt_FMT ": discrete Gauss-Bonnet gives %.15g, 2 pi chi = %.15g", c->name, N, (double)gb, (double)(2 * PETSC_PI * chi));
    if (Serial && (c->kind != KIND_SCHWARZP || N <= 1)) {
      PetscCall(CheckOrientation(mesh, c->kind, &worst));
      CHECK(worst > 0, "%s level %" PetscInt_FMT ": a face normal points inward (cosine %.3f with the outward direction)", c->name, N, (double)worst);
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "    all faces outward (smallest cosine with the exact outward direction %.4f)\n", (double)worst));
    }
    if (c->kind == KIND_SPHERE || c->kind == KIND_TORUS) {
      const PetscReal ev = c->kind == KIND_SPHERE ? 4.0 / 3.0 * PETSC_PI * R * R * R : 2 * PETSC_PI * PETSC_PI * TorusR * TorusRm * TorusRm;
      const PetscReal ve = PetscAbsReal(vol - ev) / ev;
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "    enclosed volume %.12g (exact %.12g, rel.err %.3e)\n", (double)vol, (double)ev, (double)ve));
      CHECK(vol > 0, "%s level %" PetscInt_FMT ": enclosed volume %g is not positive: faces are oriented inward", c->name, N, (double)vol);
      CHECK(vol_prev < 0 || ve < vol_prev, "%s level %" PetscInt_FMT ": the volume error %.3e did not decrease", c->name, N, (double)ve);
      vol_prev = ve;
    }
    if (Serial && c->kind == KIND_SCHWARZP && N <= 2) {
      PetscReal frac = -1, L[3];
      PetscCall(ErmMeshGetCell(mesh, L, NULL));
      PetscCall(PVolumeFraction(mesh, 16, &frac));
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "    area/L^2 %.10g (Schwarz P: 2.345103), volume fraction of the centre side %.6f\n", (double)(area / (L[0] * L[0])), (double)frac));
      CHECK(PetscAbsReal(frac - 0.5) < 1e-12, "schwarzp level %" PetscInt_FMT ": volume fraction %g, expected 1/2", N, (double)frac);
    }
    if (N == c->lmax && c->tol0 > 1e-6) {
      const PetscReal order = PetscLog2Real(err_prev / rel);
      CHECK(order > 1.9, "%s: the area converges with order %.3f between levels %" PetscInt_FMT " and %" PetscInt_FMT ", expected 2", c->name, (double)order, N - 1, N);
    }
    err_prev = rel;
    PetscCall(ErmMeshDestroy(&mesh));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode TestJitter(void)
{
  ErmSurfaceParams   p;
  ErmMesh            a, b, c, plain;
  Vec                Xa, Xb, Xc, Xp;
  const PetscScalar *x;
  PetscInt           nv;
  PetscReal          area, zmax = 0, dmax;
  PetscBool          same;

  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceParamsDefault(&p));
  p.refine = 3;
  PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "flat", &p, &plain));
  p.jitter = 0.25;
  p.seed   = 7;
  PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "flat", &p, &a));
  PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "flat", &p, &b));
  p.seed = 8;
  PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "flat", &p, &c));
  PetscCall(ErmMeshGetCoordinates(a, &Xa));
  PetscCall(ErmMeshGetCoordinates(b, &Xb));
  PetscCall(ErmMeshGetCoordinates(c, &Xc));
  PetscCall(ErmMeshGetCoordinates(plain, &Xp));
  PetscCall(ErmMeshGetSizes(a, &nv, NULL, NULL, NULL));
  PetscCall(VecGetArrayRead(Xa, &x));
  for (PetscInt v = 0; v < nv; v++) zmax = PetscMax(zmax, PetscAbsReal(x[3 * v + 2]));
  PetscCall(VecRestoreArrayRead(Xa, &x));
  PetscCall(ErmMeshGetArea(a, &area));
  PetscCall(VecEqual(Xa, Xb, &same));
  CHECK(same, "jitter with the same seed gave different meshes");
  PetscCall(VecEqual(Xa, Xc, &same));
  CHECK(!same, "jitter with seeds 7 and 8 gave the same mesh");
  {
    Vec D;
    PetscCall(VecDuplicate(Xa, &D));
    PetscCall(VecWAXPY(D, -1, Xp, Xa));
    PetscCall(VecNorm(D, NORM_INFINITY, &dmax));
    PetscCall(VecDestroy(&D));
  }
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "jitter 0.25 on flat level 3: max |z| = %g, max displacement %.4f (h = 0.125), area - 1 = %.1e; same seed reproduces, another seed differs\n", (double)zmax, (double)dmax, (double)(area - 1)));
  CHECK(zmax == 0, "jitter moved the flat sheet out of its plane: max |z| = %g", (double)zmax);
  CHECK(dmax > 0.01 && dmax <= 0.25 * 0.125 * (4 + 2 * PETSC_SQRT2) / 6 + 1e-12, "flat jitter displacement %g outside (0.01, s * mean edge]", (double)dmax);
  CHECK(PetscAbsReal(area - 1) < 1e-12, "a jittered flat periodic sheet must still tile the cell: area %.15g", (double)area);
  PetscCall(ErmMeshDestroy(&a));
  PetscCall(ErmMeshDestroy(&b));
  PetscCall(ErmMeshDestroy(&c));
  PetscCall(ErmMeshDestroy(&plain));

  /* curved, with free edges and fixed vertices: topology and identities survive, fixed stay put */
  {
    ErmMesh         h0, h1;
    Vec             X0, X1;
    const uint8_t  *flags;
    const PetscScalar *x0, *x1;
    PetscReal       gb, dual, area1, moved = 0;
    PetscInt        chi, nfixed = 0;
    PetscCall(ErmSurfaceParamsDefault(&p));
    p.refine    = 2;
    p.fix_outer = PETSC_TRUE;
    PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "helicoid", &p, &h0));
    p.jitter = 0.2;
    PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "helicoid", &p, &h1));
    PetscCall(ErmMeshGetSizes(h1, &nv, NULL, NULL, NULL));
    PetscCall(ErmMeshGetVertexFlags(h1, &flags));
    PetscCall(ErmMeshGetCoordinates(h0, &X0));
    PetscCall(ErmMeshGetCoordinates(h1, &X1));
    PetscCall(VecGetArrayRead(X0, &x0));
    PetscCall(VecGetArrayRead(X1, &x1));
    for (PetscInt v = 0; v < nv; v++) {
      PetscReal d = PetscAbsReal(x0[3 * v] - x1[3 * v]) + PetscAbsReal(x0[3 * v + 1] - x1[3 * v + 1]) + PetscAbsReal(x0[3 * v + 2] - x1[3 * v + 2]);
      if (flags[v] & ERM_VERTEX_FIXED) {
        nfixed++;
        moved = PetscMax(moved, d);
      }
    }
    PetscCall(VecRestoreArrayRead(X0, &x0));
    PetscCall(VecRestoreArrayRead(X1, &x1));
    PetscCall(ErmMeshGetEulerCharacteristic(h1, &chi));
    PetscCall(GaussBonnet(h1, &gb, &dual));
    PetscCall(ErmMeshGetArea(h1, &area1));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "jitter 0.2 on helicoid level 2 with -surface_fix_outer: %" PetscInt_FMT " fixed vertices moved by %g; chi %" PetscInt_FMT ", Gauss-Bonnet %.2e, |sum dual - area| %.1e\n", nfixed, (double)moved, chi, (double)(gb - 2 * PETSC_PI * chi), (double)PetscAbsReal(dual - area1)));
    CHECK(nfixed == 64 && moved == 0, "helicoid -surface_fix_outer: %" PetscInt_FMT " fixed vertices (expected 64), moved by %g", nfixed, (double)moved);
    CHECK(chi == 0 && PetscAbsReal(gb) < 1e-10 && PetscAbsReal(dual - area1) < 1e-12, "jittered helicoid fails chi / Gauss-Bonnet / dual areas");
    PetscCall(ErmMeshDestroy(&h0));
    PetscCall(ErmMeshDestroy(&h1));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Each line: option/value pairs that ErmSurfaceCreateFromOptions must reject. */
static PetscErrorCode TestBadOptions(void)
{
  const char *bad[][6] = {
    {"-surface_refine",       "-1",     NULL,                    NULL,  NULL, NULL},
    {"-surface_refine",       "11",     NULL,                    NULL,  NULL, NULL}, /* sphere: 8e7 faces */
    {"-surface",              "flat",   "-surface_refine",       "13",  NULL, NULL},
    {"-surface_radius",       "0",      NULL,                    NULL,  NULL, NULL},
    {"-surface_radius",       "-2",     NULL,                    NULL,  NULL, NULL},
    {"-surface",              "torus",  "-surface_minor_radius", "1.5", NULL, NULL},
    {"-surface",              "torus",  "-surface_minor_radius", "1",   NULL, NULL},
    {"-surface",              "helicoid", "-surface_minor_radius", "2", NULL, NULL},
    {"-surface",              "helicoid", "-surface_pitch",      "0",   NULL, NULL},
    {"-surface",              "flat",   "-surface_length",       "-1",  NULL, NULL},
    {"-surface_jitter",       "0.5",    NULL,                    NULL,  NULL, NULL},
    {"-surface_jitter",       "-0.1",   NULL,                    NULL,  NULL, NULL},
    {"-surface",              "nosuch", NULL,                    NULL,  NULL, NULL},
  };
  const PetscInt n = (PetscInt)(sizeof(bad) / sizeof(bad[0]));

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < n; i++) {
    ErmMesh        mesh = NULL;
    PetscErrorCode ierr;
    for (int k = 0; k < 6 && bad[i][k]; k += 2) PetscCall(PetscOptionsSetValue(NULL, bad[i][k], bad[i][k + 1]));
    PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
    ierr = ErmSurfaceCreateFromOptions(PETSC_COMM_WORLD, &mesh);
    PetscCall(PetscPopErrorHandler());
    for (int k = 0; k < 6 && bad[i][k]; k += 2) PetscCall(PetscOptionsClearValue(NULL, bad[i][k]));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "rejected: %s %s %s %s -> %s\n", bad[i][0], bad[i][1], bad[i][2] ? bad[i][2] : "", bad[i][3] ? bad[i][3] : "", ierr ? "error (good)" : "ACCEPTED"));
    CHECK(ierr, "ErmSurfaceCreateFromOptions accepted %s %s %s %s", bad[i][0], bad[i][1], bad[i][2] ? bad[i][2] : "", bad[i][3] ? bad[i][3] : "");
    PetscCall(ErmMeshDestroy(&mesh));
  }
  /* and a good set, through the options path with -surface_view */
  {
    ErmMesh         mesh;
    PetscInt        nv, nfixed = 0, nloops;
    const uint8_t  *flags;
    PetscCall(PetscOptionsSetValue(NULL, "-surface", "helicoid"));
    PetscCall(PetscOptionsSetValue(NULL, "-surface_refine", "1"));
    PetscCall(PetscOptionsSetValue(NULL, "-surface_fix_outer", NULL));
    PetscCall(PetscOptionsSetValue(NULL, "-surface_pitch", "0.3"));
    PetscCall(PetscOptionsSetValue(NULL, "-surface_view", NULL));
    PetscCall(ErmSurfaceCreateFromOptions(PETSC_COMM_WORLD, &mesh));
    PetscCall(ErmMeshGetSizes(mesh, &nv, NULL, NULL, NULL));
    PetscCall(ErmMeshGetVertexFlags(mesh, &flags));
    PetscCall(ErmMeshGetBoundaryLoopCount(mesh, &nloops));
    for (PetscInt v = 0; v < nv && Serial; v++) nfixed += (flags[v] & ERM_VERTEX_FIXED) ? 1 : 0;
    if (!Serial) nfixed = 32;
    CHECK(nfixed == 32 && nloops == 2, "options path: helicoid level 1 has %" PetscInt_FMT " fixed vertices (expected 32) and %" PetscInt_FMT " loops", nfixed, nloops);
    PetscCall(ErmMeshDestroy(&mesh));
    PetscCall(PetscOptionsClearValue(NULL, "-surface"));
    PetscCall(PetscOptionsClearValue(NULL, "-surface_refine"));
    PetscCall(PetscOptionsClearValue(NULL, "-surface_fix_outer"));
    PetscCall(PetscOptionsClearValue(NULL, "-surface_pitch"));
    PetscCall(PetscOptionsClearValue(NULL, "-surface_view"));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  /* tol0: the allowed relative area error at level 0, divided by 4 per level (second order) */
  const Case cases[] = {
    {"sphere",   KIND_SPHERE,   0, 5, 2,  0, 0.5},
    {"cylinder", KIND_CYLINDER, 0, 4, 0,  0, 0.04},
    {"torus",    KIND_TORUS,    0, 4, 0,  0, 0.4},
    {"flat",     KIND_FLAT,     0, 4, 0,  0, 1e-13},
    {"helicoid", KIND_HELICOID, 0, 4, 0,  2, 0.05},
    {"schwarzp", KIND_SCHWARZP, 0, 3, -4, 0, 1e-13},
  };

  PetscFunctionBeginUser;
  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  PetscCall(ErmInitialize());
  {
    PetscMPIInt size;
    PetscCallMPI(MPI_Comm_size(PETSC_COMM_WORLD, &size));
    Serial = (PetscBool)(size == 1);
    if (!Serial) PetscCall(PetscPrintf(PETSC_COMM_WORLD, "parallel run: only global counts, topology, area and volume are checked\n"));
  }
  for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) PetscCall(RunCase(&cases[i]));
  if (Serial) PetscCall(TestJitter());
  PetscCall(TestBadOptions());
  ERM_TEST_END("test_surfaces");
  PetscCall(PetscFinalize());
  return nfail ? 1 : 0;
}
