/* Remeshing: 1-to-4 refinement of every validation surface (counts, topology, areas, offsets,
   fixed flags, tubules), and its Hermite midpoints (higher order on spheres, helical edges and
   tubule circles); Delaunay flips on a jittered sphere and flat sheet; splits and collapses
   on very uneven meshes (edge lengths within bounds, topology unchanged); tangential smoothing
   (flat sheet stays exactly flat with area L^2, sphere vertices leave the sphere by O(h^2));
   fixed vertices never move; moves that would change the topology are refused. */
#include <ermorph.h>

#include "test_check.h"

static void Cross(const PetscReal a[3], const PetscReal b[3], PetscReal c[3])
{
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}
static PetscReal Dot(const PetscReal a[3], const PetscReal b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static PetscReal Angle(const PetscReal p[3], const PetscReal q[3], const PetscReal r[3])
{
  PetscReal u[3], w[3], c[3];
  for (int d = 0; d < 3; d++) {
    u[d] = q[d] - p[d];
    w[d] = r[d] - p[d];
  }
  Cross(u, w, c);
  return PetscAtan2Real(PetscSqrtReal(Dot(c, c)), Dot(u, w));
}

typedef struct {
  PetscInt         nv, nf, ns;
  const PetscReal *x;
  const PetscInt  *fv, *sv;
  const ErmOffset *fo, *so;
  const uint8_t   *flags;
  PetscReal        L[3];
  Vec              X;
} View;

static PetscErrorCode ViewGet(ErmMesh m, View *v)
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetSizes(m, &v->nv, &v->nf, NULL, &v->ns));
  PetscCall(ErmMeshGetCell(m, v->L, NULL));
  PetscCall(ErmMeshGetFaces(m, &v->fv, &v->fo));
  PetscCall(ErmMeshGetSegments(m, &v->sv, &v->so));
  PetscCall(ErmMeshGetVertexFlags(m, &v->flags));
  PetscCall(ErmMeshGetCoordinates(m, &v->X));
  PetscCall(VecGetArrayRead(v->X, &v->x));
  PetscFunctionReturn(PETSC_SUCCESS);
}
static PetscErrorCode ViewRestore(View *v)
{
  PetscFunctionBeginUser;
  PetscCall(VecRestoreArrayRead(v->X, &v->x));
  PetscFunctionReturn(PETSC_SUCCESS);
}
static void Corner(const View *v, PetscInt h, const int s[3], PetscReal p[3])
{
  for (int d = 0; d < 3; d++) p[d] = v->x[3 * v->fv[h] + d] + v->L[d] * (v->fo[3 * h + d] + (s ? s[d] : 0));
}
static PetscInt HNext(PetscInt h) { return h - h % 3 + (h % 3 + 1) % 3; }
static PetscInt HPrev(PetscInt h) { return h - h % 3 + (h % 3 + 2) % 3; }

/* twins of half-edges, by (vertices, wrap) keys */
typedef struct {
  PetscInt a, b, w[3], h;
} Key;
static int KeyCmp(const void *pa, const void *pb)
{
  const Key *x = (const Key *)pa, *y = (const Key *)pb;
  if (x->a != y->a) return x->a < y->a ? -1 : 1;
  if (x->b != y->b) return x->b < y->b ? -1 : 1;
  for (int d = 0; d < 3; d++)
    if (x->w[d] != y->w[d]) return x->w[d] < y->w[d] ? -1 : 1;
  return 0;
}
static PetscErrorCode Twins(const View *v, PetscInt **twin)
{
  Key     *k;
  PetscInt nh = 3 * v->nf;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(nh + 1, &k));
  PetscCall(PetscMalloc1(nh + 1, twin));
  for (PetscInt h = 0; h < nh; h++) {
    PetscInt a = v->fv[h], b = v->fv[HNext(h)], w[3], s = 0, flip;
    for (int d = 0; d < 3; d++) {
      w[d] = v->fo[3 * HNext(h) + d] - v->fo[3 * h + d];
      if (!s && w[d]) s = w[d] > 0 ? 1 : -1;
    }
    flip   = a > b || (a == b && s < 0);
    k[h].a = flip ? b : a;
    k[h].b = flip ? a : b;
    for (int d = 0; d < 3; d++) k[h].w[d] = flip ? -w[d] : w[d];
    k[h].h      = h;
    (*twin)[h]  = -1;
  }
  qsort(k, nh, sizeof(Key), KeyCmp);
  for (PetscInt i = 0; i + 1 < nh; i++)
    if (!KeyCmp(&k[i], &k[i + 1])) {
      (*twin)[k[i].h]     = k[i + 1].h;
      (*twin)[k[i + 1].h] = k[i].h;
    }
  PetscCall(PetscFree(k));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* the smallest angle, and the mean over faces of each face's smallest angle (degrees) */
static PetscErrorCode MinAngles(ErmMesh m, PetscReal *amin, PetscReal *amean)
{
  View v;

  PetscFunctionBeginUser;
  PetscCall(ViewGet(m, &v));
  *amin  = PETSC_MAX_REAL;
  *amean = 0;
  for (PetscInt f = 0; f < v.nf; f++) {
    PetscReal p[3][3], fmin = PETSC_MAX_REAL;
    for (int c = 0; c < 3; c++) Corner(&v, 3 * f + c, NULL, p[c]);
    for (int c = 0; c < 3; c++) fmin = PetscMin(fmin, Angle(p[c], p[(c + 1) % 3], p[(c + 2) % 3]) * 180 / PETSC_PI);
    *amin = PetscMin(*amin, fmin);
    *amean += fmin / v.nf;
  }
  PetscCall(ViewRestore(&v));
  PetscFunctionReturn(PETSC_SUCCESS);
}
static PetscErrorCode MinAngle(ErmMesh m, PetscReal *amin)
{
  PetscReal mean;

  PetscFunctionBeginUser;
  PetscCall(MinAngles(m, amin, &mean));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Interior edges with opposite angles summing above pi + 1e-12 where the dihedral is below 30 degrees. */
static PetscErrorCode DelaunayViolations(ErmMesh m, PetscInt *bad, PetscInt *creases, PetscReal *worst)
{
  View      v;
  PetscInt *twin;

  PetscFunctionBeginUser;
  PetscCall(ViewGet(m, &v));
  PetscCall(Twins(&v, &twin));
  *bad = *creases = 0;
  *worst          = 0;
  for (PetscInt h = 0; h < 3 * v.nf; h++) {
    PetscInt  t = twin[h];
    int       T[3];
    PetscReal pa[3], pb[3], pc[3], pd[3], n1[3], n2[3], e1[3], e2[3], e3[3], e4[3], s, cosd;
    if (t < h) continue;
    for (int d = 0; d < 3; d++) T[d] = v.fo[3 * h + d] - v.fo[3 * HNext(t) + d];
    Corner(&v, h, NULL, pa);
    Corner(&v, HNext(h), NULL, pb);
    Corner(&v, HPrev(h), NULL, pc);
    Corner(&v, HPrev(t), T, pd);
    for (int d = 0; d < 3; d++) {
      e1[d] = pb[d] - pa[d];
      e2[d] = pc[d] - pa[d];
      e3[d] = pa[d] - pb[d];
      e4[d] = pd[d] - pb[d];
    }
    Cross(e1, e2, n1);
    Cross(e3, e4, n2);
    cosd = Dot(n1, n2) / PetscSqrtReal(Dot(n1, n1) * Dot(n2, n2));
    s    = Angle(pc, pa, pb) + Angle(pd, pa, pb);
    if (cosd < PetscCosReal(PETSC_PI / 6)) {
      (*creases)++;
      continue;
    }
    *worst = PetscMax(*worst, s - PETSC_PI);
    if (s > PETSC_PI + 1e-12) (*bad)++;
  }
  PetscCall(PetscFree(twin));
  PetscCall(ViewRestore(&v));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode Topology(ErmMesh m, PetscInt *chi, PetscInt *loops)
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetEulerCharacteristic(m, chi));
  PetscCall(ErmMeshGetBoundaryLoopCount(m, loops));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode NoRemeshParams(ErmRemeshParams *p)
{
  PetscFunctionBeginUser;
  PetscCall(ErmRemeshParamsDefault(p));
  p->flip            = PETSC_FALSE;
  p->split_length    = 0;
  p->collapse_length = 0;
  p->weed_area       = 0;
  p->smooth          = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ refinement */

static PetscErrorCode TestRefine(void)
{
  const char *names[] = {"sphere", "cylinder", "torus", "flat", "schwarzp", "helicoid"};

  PetscFunctionBeginUser;
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "Refinement (ErmMeshRefine):\n"));
  for (int i = 0; i < 6; i++) {
    ErmSurfaceParams sp;
    ErmMesh          m, r;
    PetscInt         nv, nf, ne, nbe, chi, loops, nv2, nf2, ne2, nbe2, chi2, loops2, nfix = 0, nfix2 = 0;
    PetscReal        A, A2;
    View             v;

    PetscCall(ErmSurfaceParamsDefault(&sp));
    sp.refine    = 1;
    sp.fix_outer = (PetscBool)(i == 5);
    PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, names[i], &sp, &m));
    PetscCall(ErmMeshRefine(m, ERM_REFINE_MIDPOINT, &r));
    PetscCall(ErmMeshGetSizes(m, &nv, &nf, &nbe, NULL));
    PetscCall(ErmMeshGetSizes(r, &nv2, &nf2, &nbe2, NULL));
    PetscCall(ErmMeshGetEdgeCount(m, &ne));
    PetscCall(ErmMeshGetEdgeCount(r, &ne2));
    PetscCall(Topology(m, &chi, &loops));
    PetscCall(Topology(r, &chi2, &loops2));
    PetscCall(ErmMeshGetArea(m, &A));
    PetscCall(ErmMeshGetArea(r, &A2));
    PetscCall(ViewGet(m, &v));
    for (PetscInt k = 0; k < v.nv; k++) nfix += (v.flags[k] & ERM_VERTEX_FIXED) ? 1 : 0;
    PetscCall(ViewRestore(&v));
    PetscCall(ViewGet(r, &v));
    for (PetscInt k = 0; k < v.nv; k++) nfix2 += (v.flags[k] & ERM_VERTEX_FIXED) ? 1 : 0;
    PetscCall(ViewRestore(&v));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "  %-8s V %5" PetscInt_FMT " -> %5" PetscInt_FMT ", E %5" PetscInt_FMT " -> %5" PetscInt_FMT ", F %5" PetscInt_FMT " -> %5" PetscInt_FMT ", free edges %" PetscInt_FMT " -> %" PetscInt_FMT ", chi %" PetscInt_FMT " -> %" PetscInt_FMT ", loops %" PetscInt_FMT " -> %" PetscInt_FMT ", fixed %" PetscInt_FMT " -> %" PetscInt_FMT ", area %.15g -> %.15g\n", names[i], nv, nv2, ne, ne2, nf, nf2, nbe, nbe2, chi, chi2, loops, loops2, nfix, nfix2, (double)A, (double)A2));
    CHECK(nv2 == nv + ne && nf2 == 4 * nf && ne2 == 2 * ne + 3 * nf && nbe2 == 2 * nbe, "%s: refined counts V %" PetscInt_FMT " F %" PetscInt_FMT " E %" PetscInt_FMT ", expected V + E = %" PetscInt_FMT ", 4F = %" PetscInt_FMT ", 2E + 3F = %" PetscInt_FMT, names[i], nv2, nf2, ne2, nv + ne, 4 * nf, 2 * ne + 3 * nf);
    CHECK(chi2 == chi && loops2 == loops, "%s: refinement changed chi %" PetscInt_FMT " -> %" PetscInt_FMT " or loops %" PetscInt_FMT " -> %" PetscInt_FMT, names[i], chi, chi2, loops, loops2);
    /* midpoints lie on the flat faces: the area is unchanged; for flat it is L^2 exactly (offsets right) */
    CHECK(PetscAbsReal(A2 - A) <= 1e-13 * A, "%s: refinement changed the area %.15g -> %.15g", names[i], (double)A, (double)A2);
    if (i == 3) CHECK(PetscAbsReal(A2 - 1) <= 1e-14, "flat: refined periodic sheet has area %.17g, not L^2 = 1", (double)A2);
    if (i == 5) CHECK(nfix > 0 && nfix2 == 2 * nfix, "helicoid fix_outer: %" PetscInt_FMT " fixed -> %" PetscInt_FMT ", expected twice (a fixed midpoint on each fixed-fixed edge of the outer loop)", nfix, nfix2);
    if (i == 0) {
      /* projected onto the sphere, the refined area moves toward 4 pi */
      PetscScalar *x;
      PetscReal    A3;
      Vec          X;
      PetscCall(ErmMeshGetCoordinates(r, &X));
      PetscCall(VecGetArray(X, &x));
      for (PetscInt k = 0; k < nv2; k++) {
        PetscReal rr = PetscSqrtReal(x[3 * k] * x[3 * k] + x[3 * k + 1] * x[3 * k + 1] + x[3 * k + 2] * x[3 * k + 2]);
        for (int d = 0; d < 3; d++) x[3 * k + d] /= rr;
      }
      PetscCall(VecRestoreArray(X, &x));
      PetscCall(ErmMeshGetArea(r, &A3));
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "  sphere projected: area %.12g -> %.12g (4 pi = %.12g)\n", (double)A, (double)A3, (double)(4 * PETSC_PI)));
      CHECK(A3 > A && A3 < 4 * PETSC_PI, "sphere: refined+projected area %.12g is not between %.12g and 4 pi", (double)A3, (double)A);
    }
    PetscCall(ErmMeshDestroy(&m));
    PetscCall(ErmMeshDestroy(&r));
  }
  /* a closed tubule through a periodic cell: 3 segments -> 6 */
  {
    ErmMesh         m, r;
    const PetscReal L[3] = {3, 1, 1}, x[9] = {0.25, 0.5, 0.5, 1.25, 0.5, 0.5, 2.25, 0.5, 0.5};
    const PetscBool per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_TRUE};
    const PetscInt  sv[6] = {0, 1, 1, 2, 2, 0};
    const ErmOffset so[18] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0};
    PetscInt        nv, ns;
    PetscMPIInt     rank;
    PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
    PetscCall(ErmMeshCreate(PETSC_COMM_WORLD, &m));
    PetscCall(ErmMeshSetCell(m, L, per));
    PetscCall(ErmMeshSetVertices(m, rank ? 0 : 3, x, NULL));
    PetscCall(ErmMeshSetSegments(m, rank ? 0 : 3, sv, so));
    PetscCall(ErmMeshSetUp(m));
    PetscCall(ErmMeshRefine(m, ERM_REFINE_MIDPOINT, &r));
    PetscCall(ErmMeshGetSizes(r, &nv, NULL, NULL, &ns));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "  tubule loop: 3 vertices, 3 segments -> %" PetscInt_FMT " vertices, %" PetscInt_FMT " segments\n", nv, ns));
    CHECK(nv == 6 && ns == 6, "tubule refine gave %" PetscInt_FMT " vertices, %" PetscInt_FMT " segments; expected 6, 6", nv, ns);
    {
      View      v;
      PetscReal len = 0;
      PetscCall(ViewGet(r, &v));
      for (PetscInt s = 0; s < v.ns; s++) {
        PetscReal p[2][3], l2 = 0;
        for (int e = 0; e < 2; e++)
          for (int d = 0; d < 3; d++) p[e][d] = v.x[3 * v.sv[2 * s + e] + d] + L[d] * v.so[6 * s + 3 * e + d];
        for (int d = 0; d < 3; d++) l2 += PetscSqr(p[1][d] - p[0][d]);
        len += PetscSqrtReal(l2);
      }
      PetscCall(ViewRestore(&v));
      CHECK(PetscAbsReal(len - 3) < 1e-14, "refined tubule length %.17g, expected 3 (one period)", (double)len);
    }
    PetscCall(ErmMeshDestroy(&m));
    PetscCall(ErmMeshDestroy(&r));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Largest distance error of the vertices from the exact curve/surface the mesh samples: the sphere
   (radius 1 about the vertex centroid), the helicoid's edges (axis through the centroid, radii
   R and r; edge vertices only), or a circle of radius rc about (cx, cy) in the plane z = const. */
typedef enum { EXACT_SPHERE, EXACT_HELICOID_EDGES, EXACT_CIRCLE } ExactShape;
static PetscErrorCode ExactError(ErmMesh m, ExactShape shape, PetscReal R, PetscReal r, PetscReal *err)
{
  View      v;
  PetscReal c[3] = {0, 0, 0};

  PetscFunctionBeginUser;
  PetscCall(ViewGet(m, &v));
  for (PetscInt k = 0; k < v.nv; k++)
    for (int d = 0; d < 3; d++) c[d] += v.x[3 * k + d] / v.nv;
  *err = 0;
  for (PetscInt k = 0; k < v.nv; k++) {
    const PetscReal *p = &v.x[3 * k];
    PetscReal        rho = PetscSqrtReal(PetscSqr(p[0] - c[0]) + PetscSqr(p[1] - c[1])), e;
    if (shape == EXACT_SPHERE) e = PetscAbsReal(PetscSqrtReal(PetscSqr(rho) + PetscSqr(p[2] - c[2])) - R);
    else if (shape == EXACT_CIRCLE) e = PetscAbsReal(rho - R);
    else if (v.flags[k] & ERM_VERTEX_EDGE) e = PetscMin(PetscAbsReal(rho - R), PetscAbsReal(rho - r));
    else e = 0;
    *err = PetscMax(*err, e);
  }
  PetscCall(ViewRestore(&v));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A closed tubule: a regular n-gon of radius rc in the plane z = 1/2 of a unit cell */
static PetscErrorCode TubuleCircle(PetscInt n, PetscReal rc, ErmMesh *m)
{
  const PetscReal L[3]   = {1, 1, 1};
  const PetscBool per[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_TRUE};
  PetscReal      *x;
  PetscInt       *sv;
  ErmOffset      *so;
  PetscMPIInt     rank;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
  PetscCall(PetscCalloc3(3 * n, &x, 2 * n, &sv, 6 * n, &so));
  for (PetscInt k = 0; k < n; k++) {
    x[3 * k]      = 0.5 + rc * PetscCosReal(2 * PETSC_PI * k / n);
    x[3 * k + 1]  = 0.5 + rc * PetscSinReal(2 * PETSC_PI * k / n);
    x[3 * k + 2]  = 0.5;
    sv[2 * k]     = k;
    sv[2 * k + 1] = (k + 1) % n;
  }
  PetscCall(ErmMeshCreate(PETSC_COMM_WORLD, m));
  PetscCall(ErmMeshSetCell(*m, L, per));
  PetscCall(ErmMeshSetVertices(*m, rank ? 0 : n, x, NULL));
  PetscCall(ErmMeshSetSegments(*m, rank ? 0 : n, sv, so));
  PetscCall(ErmMeshSetUp(*m));
  PetscCall(PetscFree3(x, sv, so));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Hermite refinement puts the new vertices closer to the smooth surface/curve than the chord
   midpoints (whose error is the sagitta, falling 4x per level): 16x per level on the helicoid's
   helical free edges and on a tubule circle, 7-14x smaller than the midpoints' on the sphere; a
   flat periodic sheet stays flat (area L^2). */
static PetscErrorCode TestRefineHermite(void)
{
  const char *cases[] = {"sphere", "helicoid edges", "tubule circle"};

  PetscFunctionBeginUser;
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "Refinement with Hermite midpoints (ERM_REFINE_HERMITE):\n"));
  for (int c = 0; c < 3; c++) {
    PetscReal err[2][3]; /* [rule][level] */
    for (int lv = 0; lv < 3; lv++) {
      ErmMesh          m, fine;
      ErmSurfaceParams sp;
      PetscReal        R = 1, r = 0;
      PetscCall(ErmSurfaceParamsDefault(&sp));
      sp.refine       = lv + 1;
      sp.radius       = 1;
      sp.minor_radius = r = 0.2;
      if (c == 0) PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "sphere", &sp, &m));
      else if (c == 1) PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "helicoid", &sp, &m));
      else PetscCall(TubuleCircle(8 << lv, R = 0.3, &m));
      for (int rule = 0; rule < 2; rule++) {
        PetscCall(ErmMeshRefine(m, rule ? ERM_REFINE_HERMITE : ERM_REFINE_MIDPOINT, &fine));
        PetscCall(ExactError(fine, c == 0 ? EXACT_SPHERE : c == 1 ? EXACT_HELICOID_EDGES : EXACT_CIRCLE, R, r, &err[rule][lv]));
        PetscCall(ErmMeshDestroy(&fine));
      }
      PetscCall(ErmMeshDestroy(&m));
    }
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "  %-14s max error, midpoint %.3e %.3e %.3e (ratios %.2f %.2f), hermite %.3e %.3e %.3e (ratios %.2f %.2f)\n", cases[c], (double)err[0][0], (double)err[0][1], (double)err[0][2], (double)(err[0][0] / err[0][1]), (double)(err[0][1] / err[0][2]), (double)err[1][0], (double)err[1][1], (double)err[1][2], (double)(err[1][0] / err[1][1]), (double)(err[1][1] / err[1][2])));
    for (int lv = 1; lv < 3; lv++) {
      /* curves: the tangents are exact to O(h^2), so the midpoint error is O(h^4); the sphere's
         area-weighted vertex normals are off by O(h) at irregular vertices: O(h^2), 7x smaller */
      const PetscReal rmid = err[0][lv - 1] / err[0][lv], rher = err[1][lv - 1] / err[1][lv];
      CHECK(rmid > 3.5 && rmid < 4.5, "%s: the midpoint error ratio %.3g is not the sagitta's 4", cases[c], (double)rmid);
      CHECK(c == 0 ? lv == 1 || rher > 3.5 : rher > 12, "%s: the Hermite error ratio %.3g is below %s", cases[c], (double)rher, c == 0 ? "second order" : "fourth order");
      CHECK(err[1][lv] < 0.2 * err[0][lv], "%s: the Hermite error %.3g is not well below the midpoint error %.3g", cases[c], (double)err[1][lv], (double)err[0][lv]);
    }
  }
  {
    ErmMesh          m, fine;
    ErmSurfaceParams sp;
    PetscReal        A;
    PetscCall(ErmSurfaceParamsDefault(&sp));
    sp.refine = 1;
    PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "flat", &sp, &m));
    PetscCall(ErmMeshRefine(m, ERM_REFINE_HERMITE, &fine));
    PetscCall(ErmMeshGetArea(fine, &A));
    CHECK(PetscAbsReal(A - 1) <= 1e-14, "flat: Hermite-refined periodic sheet has area %.17g, not L^2 = 1", (double)A);
    PetscCall(ErmMeshDestroy(&m));
    PetscCall(ErmMeshDestroy(&fine));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ flips */

static PetscErrorCode TestFlips(void)
{
  const char *names[] = {"sphere", "flat"};

  PetscFunctionBeginUser;
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "Delaunay flips on jittered meshes (jitter 0.3):\n"));
  for (int i = 0; i < 2; i++) {
    ErmSurfaceParams sp;
    ErmRemeshParams  rp;
    ErmRemeshStats   st;
    ErmMesh          m, r;
    PetscInt         bad0, bad, cr0, cr, chi, chi2, lo, lo2;
    PetscReal        w0, w, A, A2, a0, a1, am0, am1;

    PetscCall(ErmSurfaceParamsDefault(&sp));
    sp.refine = i == 0 ? 3 : 4;
    sp.jitter = 0.3;
    PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, names[i], &sp, &m));
    PetscCall(NoRemeshParams(&rp));
    rp.flip = PETSC_TRUE;
    PetscCall(ErmMeshRemesh(m, &rp, &r, &st));
    PetscCall(DelaunayViolations(m, &bad0, &cr0, &w0));
    PetscCall(DelaunayViolations(r, &bad, &cr, &w));
    PetscCall(Topology(m, &chi, &lo));
    PetscCall(Topology(r, &chi2, &lo2));
    PetscCall(ErmMeshGetArea(m, &A));
    PetscCall(ErmMeshGetArea(r, &A2));
    PetscCall(MinAngles(m, &a0, &am0));
    PetscCall(MinAngles(r, &a1, &am1));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "  %-6s %" PetscInt_FMT " flips; non-Delaunay edges %" PetscInt_FMT " -> %" PetscInt_FMT " (worst excess %.3e -> %.3e rad; creases > 30 deg %" PetscInt_FMT "); min angle %.3f -> %.3f deg, mean smallest angle per face %.3f -> %.3f; chi %" PetscInt_FMT " -> %" PetscInt_FMT "; area %.15g -> %.15g\n", names[i], st.flips, bad0, bad, (double)w0, (double)w, cr, (double)st.min_angle_before, (double)st.min_angle_after, (double)am0, (double)am1, chi, chi2, (double)A, (double)A2));
    CHECK(st.flips > 0 && bad0 > 0, "%s: the jittered mesh needed no flips?", names[i]);
    CHECK(bad == 0, "%s: %" PetscInt_FMT " interior edges are still not Delaunay after the flips (worst excess %.3e)", names[i], bad, (double)w);
    /* Delaunay flips maximise the smallest angle; the worst triangle may already be Delaunay */
    CHECK(st.min_angle_after >= st.min_angle_before - 1e-12 && am1 > am0, "%s: flips did not raise the minimum angle (%.4f -> %.4f) and the mean smallest angle (%.4f -> %.4f)", names[i], (double)st.min_angle_before, (double)st.min_angle_after, (double)am0, (double)am1);
    CHECK(chi2 == chi && lo2 == lo && st.nv_after == st.nv_before && st.nf_after == st.nf_before, "%s: flips changed the topology or the counts", names[i]);
    if (i == 1) CHECK(PetscAbsReal(A2 - 1) < 1e-13, "flat: flips changed the area of the periodic sheet to %.17g", (double)A2);
    PetscCall(ErmMeshDestroy(&m));
    PetscCall(ErmMeshDestroy(&r));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ splits and collapses */

/* Make the mesh very uneven: sphere: polar angle theta -> theta^2 / pi (tiny faces at the north
   pole, stretched ones at the south); flat: x -> x + 0.13 L sin(2 pi x / L) in x and y (periodic). */
static PetscErrorCode Distort(ErmMesh m, const char name[])
{
  PetscScalar *x;
  Vec          X;
  PetscInt     nv;
  PetscBool    sphere, flat;

  PetscFunctionBeginUser;
  PetscCall(PetscStrcmp(name, "sphere", &sphere));
  PetscCall(PetscStrcmp(name, "flat", &flat));
  PetscCall(ErmMeshGetSizes(m, &nv, NULL, NULL, NULL));
  PetscCall(ErmMeshGetCoordinates(m, &X));
  PetscCall(VecGetArray(X, &x));
  for (PetscInt v = 0; v < nv && (sphere || flat); v++) {
    PetscScalar *p = &x[3 * v];
    if (sphere) {
      PetscReal rr = PetscSqrtReal(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]), th = PetscAcosReal(p[2] / rr), ph = PetscAtan2Real(p[1], p[0]), t2 = th * th / PETSC_PI;
      p[0] = PetscSinReal(t2) * PetscCosReal(ph);
      p[1] = PetscSinReal(t2) * PetscSinReal(ph);
      p[2] = PetscCosReal(t2);
    } else
      for (int d = 0; d < 2; d++) p[d] += 0.13 * PetscSinReal(2 * PETSC_PI * p[d]);
  }
  PetscCall(VecRestoreArray(X, &x));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode EdgeRange(ErmMesh m, PetscReal lo, PetscReal hi, PetscReal *lmin, PetscReal *lmax, PetscInt *nout)
{
  const ErmGeometry *g;
  PetscInt           ne;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshRequireGeometry(m, ERM_GEOM_EDGE_LENGTHS));
  PetscCall(ErmMeshGetGeometry(m, &g));
  PetscCall(ErmMeshGetEdgeCount(m, &ne));
  *lmin = PETSC_MAX_REAL;
  *lmax = 0;
  *nout = 0;
  for (PetscInt e = 0; e < ne; e++) {
    *lmin = PetscMin(*lmin, g->edgeLengths[e]);
    *lmax = PetscMax(*lmax, g->edgeLengths[e]);
    if (g->edgeLengths[e] < lo || g->edgeLengths[e] > hi) (*nout)++;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode TestSplitCollapse(void)
{
  const char     *names[] = {"sphere", "torus", "schwarzp", "helicoid", "cylinder", "flat"};
  const PetscInt  chis[]  = {2, 0, -4, 0, 0, 0}, loops[] = {0, 0, 0, 2, 0, 0};

  PetscFunctionBeginUser;
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "Splits and collapses on uneven meshes (bounds [0.5, 1.4] x mean edge length):\n"));
  for (int i = 0; i < 6; i++) {
    ErmSurfaceParams sp;
    ErmRemeshParams  rp;
    ErmRemeshStats   st;
    ErmMesh          m, r;
    PetscInt         chi, lo, out0, out;
    PetscReal        l0min, l0max, lmin, lmax, amin0, amin;

    PetscCall(ErmSurfaceParamsDefault(&sp));
    sp.refine = (i == 2) ? 2 : (i == 3 || i == 4) ? 1 : 3;
    sp.jitter = (i == 0 || i == 5) ? 0 : 0.3;
    PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, names[i], &sp, &m));
    PetscCall(Distort(m, names[i]));
    PetscCall(NoRemeshParams(&rp));
    rp.flip            = PETSC_TRUE;
    rp.split_length    = 1.4;
    rp.collapse_length = 0.5;
    rp.weed_area       = 0.05;
    PetscCall(ErmMeshRemesh(m, &rp, &r, &st));
    PetscCall(EdgeRange(m, 0.5 * st.mean_edge_length, 1.4 * st.mean_edge_length, &l0min, &l0max, &out0));
    PetscCall(EdgeRange(r, 0.5 * st.mean_edge_length, 1.4 * st.mean_edge_length, &lmin, &lmax, &out));
    PetscCall(MinAngle(m, &amin0));
    PetscCall(MinAngle(r, &amin));
    PetscCall(Topology(r, &chi, &lo));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "  %-8s V %5" PetscInt_FMT " -> %5" PetscInt_FMT ", F %5" PetscInt_FMT " -> %5" PetscInt_FMT "; edges/mean [%.3f, %.3f] -> [%.3f, %.3f], %" PetscInt_FMT " -> %" PetscInt_FMT " outside; splits %" PetscInt_FMT ", collapses %" PetscInt_FMT ", flips %" PetscInt_FMT ", refused %" PetscInt_FMT " topology + %" PetscInt_FMT " geometry; min angle %.2f -> %.2f; chi %" PetscInt_FMT ", loops %" PetscInt_FMT "\n", names[i], st.nv_before, st.nv_after, st.nf_before, st.nf_after, (double)(l0min / st.mean_edge_length), (double)(l0max / st.mean_edge_length), (double)(lmin / st.mean_edge_length), (double)(lmax / st.mean_edge_length), out0, out, st.splits, st.collapses, st.flips, st.refused_topology, st.refused_geometry, (double)amin0, (double)amin, chi, lo));
    CHECK(chi == chis[i] && lo == loops[i], "%s: chi %" PetscInt_FMT " loops %" PetscInt_FMT " after split/collapse, expected %" PetscInt_FMT ", %" PetscInt_FMT, names[i], chi, lo, chis[i], loops[i]);
    CHECK(out0 > 0 && st.splits + st.collapses > 0, "%s: the uneven mesh had nothing to split or collapse", names[i]);
    CHECK(lmax <= 1.4 * st.mean_edge_length * (1 + 1e-12), "%s: an edge of %.3f x mean is longer than the split bound", names[i], (double)(lmax / st.mean_edge_length));
    CHECK(out <= st.refused_topology + st.refused_geometry, "%s: %" PetscInt_FMT " edges outside the bounds but only %" PetscInt_FMT " refused moves reported", names[i], out, st.refused_topology + st.refused_geometry);
    if (i == 5) {
      View      v;
      PetscReal A, zmax = 0;
      PetscCall(ErmMeshGetArea(r, &A));
      PetscCall(ViewGet(r, &v));
      for (PetscInt k = 0; k < v.nv; k++) zmax = PetscMax(zmax, PetscAbsReal(v.x[3 * k + 2]));
      PetscCall(ViewRestore(&v));
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "           flat: area %.17g, max |z| %g\n", (double)A, (double)zmax));
      CHECK(zmax == 0 && PetscAbsReal(A - 1) < 1e-13, "flat: split/collapse moved the sheet off z = 0 (%g) or changed its area (%.17g)", (double)zmax, (double)A);
    }
    PetscCall(ErmMeshDestroy(&m));
    PetscCall(ErmMeshDestroy(&r));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ smoothing */

static PetscErrorCode TestSmooth(void)
{
  ErmSurfaceParams sp;
  ErmRemeshParams  rp;
  ErmRemeshStats   st;
  ErmMesh          m, r;
  View             v;
  PetscReal        A, zmax = 0, dev0 = 0, dev = 0;

  PetscFunctionBeginUser;
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "Tangential smoothing (5 iterations):\n"));
  PetscCall(NoRemeshParams(&rp));
  rp.smooth = 5;
  /* flat periodic sheet: z stays exactly 0, the area L^2 */
  PetscCall(ErmSurfaceParamsDefault(&sp));
  sp.refine = 4;
  sp.jitter = 0.3;
  PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "flat", &sp, &m));
  PetscCall(ErmMeshRemesh(m, &rp, &r, &st));
  PetscCall(ErmMeshGetArea(r, &A));
  PetscCall(ViewGet(r, &v));
  for (PetscInt k = 0; k < v.nv; k++) zmax = PetscMax(zmax, PetscAbsReal(v.x[3 * k + 2]));
  PetscCall(ViewRestore(&v));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "  flat:   %" PetscInt_FMT " vertices moved, max displacement %.3e (h %.3e); max |z| %g; area - L^2 = %.3e; min angle %.2f -> %.2f\n", st.smoothed, (double)st.smooth_max_displacement, (double)st.mean_edge_length, (double)zmax, (double)(A - 1), (double)st.min_angle_before, (double)st.min_angle_after));
  CHECK(st.smoothed > 0 && st.smooth_max_displacement > 0, "flat: smoothing moved nothing");
  CHECK(zmax == 0, "flat: smoothing moved the sheet off z = 0 (max |z| %g)", (double)zmax);
  CHECK(PetscAbsReal(A - 1) < 1e-13, "flat: smoothing changed the area to %.17g", (double)A);
  CHECK(st.min_angle_after > st.min_angle_before, "flat: smoothing did not raise the minimum angle");
  PetscCall(ErmMeshDestroy(&m));
  PetscCall(ErmMeshDestroy(&r));
  /* sphere: jittered, put back on the unit sphere, smoothed: off the sphere by O(h^2) */
  for (PetscInt lev = 2; lev <= 4; lev++) {
    PetscScalar *x;
    Vec          X;
    PetscInt     nv;
    sp.refine = lev;
    PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "sphere", &sp, &m));
    PetscCall(ErmMeshGetSizes(m, &nv, NULL, NULL, NULL));
    PetscCall(ErmMeshGetCoordinates(m, &X));
    PetscCall(VecGetArray(X, &x));
    dev0 = 0;
    for (PetscInt k = 0; k < nv; k++) {
      PetscReal rr = PetscSqrtReal(x[3 * k] * x[3 * k] + x[3 * k + 1] * x[3 * k + 1] + x[3 * k + 2] * x[3 * k + 2]);
      for (int d = 0; d < 3; d++) x[3 * k + d] /= rr;
      rr   = PetscSqrtReal(x[3 * k] * x[3 * k] + x[3 * k + 1] * x[3 * k + 1] + x[3 * k + 2] * x[3 * k + 2]);
      dev0 = PetscMax(dev0, PetscAbsReal(rr - 1));
    }
    PetscCall(VecRestoreArray(X, &x));
    PetscCall(ErmMeshRemesh(m, &rp, &r, &st));
    PetscCall(ViewGet(r, &v));
    dev = 0;
    for (PetscInt k = 0; k < v.nv; k++) dev = PetscMax(dev, PetscAbsReal(PetscSqrtReal(v.x[3 * k] * v.x[3 * k] + v.x[3 * k + 1] * v.x[3 * k + 1] + v.x[3 * k + 2] * v.x[3 * k + 2]) - 1));
    PetscCall(ViewRestore(&v));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "  sphere level %" PetscInt_FMT ": h %.4f, max displacement %.3e (%.2f h), max | |x| - 1 | %.1e -> %.3e = %.3f h^2; min angle %.2f -> %.2f\n", lev, (double)st.mean_edge_length, (double)st.smooth_max_displacement, (double)(st.smooth_max_displacement / st.mean_edge_length), (double)dev0, (double)dev, (double)(dev / PetscSqr(st.mean_edge_length)), (double)st.min_angle_before, (double)st.min_angle_after));
    CHECK(dev <= 0.5 * PetscSqr(st.mean_edge_length), "sphere level %" PetscInt_FMT ": smoothing moved a vertex %.3e off the sphere, more than h^2/2 = %.3e", lev, (double)dev, (double)(0.5 * PetscSqr(st.mean_edge_length)));
    PetscCall(ErmMeshDestroy(&m));
    PetscCall(ErmMeshDestroy(&r));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ fixed vertices */

static PetscErrorCode TestFixed(void)
{
  ErmSurfaceParams sp;
  ErmRemeshParams  rp;
  ErmRemeshStats   st;
  ErmMesh          m, r;
  View             a, b;
  PetscInt         nfix = 0, found = 0, nfix2 = 0, chi, lo;

  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceParamsDefault(&sp));
  sp.refine    = 2;
  sp.jitter    = 0.3;
  sp.fix_outer = PETSC_TRUE;
  PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "helicoid", &sp, &m));
  PetscCall(ErmRemeshParamsDefault(&rp));
  rp.smooth          = 5;
  rp.collapse_length = 0.6;
  rp.split_length    = 1.3;
  PetscCall(ErmMeshRemesh(m, &rp, &r, &st));
  PetscCall(Topology(r, &chi, &lo));
  PetscCall(ViewGet(m, &a));
  PetscCall(ViewGet(r, &b));
  for (PetscInt i = 0; i < a.nv; i++) {
    if (!(a.flags[i] & ERM_VERTEX_FIXED)) continue;
    nfix++;
    for (PetscInt j = 0; j < b.nv; j++)
      if ((b.flags[j] & ERM_VERTEX_FIXED) && b.x[3 * j] == a.x[3 * i] && b.x[3 * j + 1] == a.x[3 * i + 1] && b.x[3 * j + 2] == a.x[3 * i + 2]) {
        found++;
        break;
      }
  }
  for (PetscInt j = 0; j < b.nv; j++) nfix2 += (b.flags[j] & ERM_VERTEX_FIXED) ? 1 : 0;
  PetscCall(ViewRestore(&a));
  PetscCall(ViewRestore(&b));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "Fixed vertices (helicoid, fix_outer, full remesh): %" PetscInt_FMT " fixed, %" PetscInt_FMT " found unmoved, %" PetscInt_FMT " fixed after; splits %" PetscInt_FMT " collapses %" PetscInt_FMT " flips %" PetscInt_FMT " smoothed %" PetscInt_FMT "; refused %" PetscInt_FMT " + %" PetscInt_FMT "; chi %" PetscInt_FMT " loops %" PetscInt_FMT "; min angle %.2f -> %.2f\n", nfix, found, nfix2, st.splits, st.collapses, st.flips, st.smoothed, st.refused_topology, st.refused_geometry, chi, lo, (double)st.min_angle_before, (double)st.min_angle_after));
  CHECK(nfix > 0 && found == nfix && nfix2 >= nfix, "helicoid: %" PetscInt_FMT " of %" PetscInt_FMT " fixed vertices moved or vanished", nfix - found, nfix);
  CHECK(chi == 0 && lo == 2, "helicoid: chi %" PetscInt_FMT " loops %" PetscInt_FMT " after remesh", chi, lo);
  PetscCall(ErmMeshDestroy(&m));
  PetscCall(ErmMeshDestroy(&r));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ refused moves */

static PetscErrorCode BuildMesh(PetscInt nv, const PetscReal x[], PetscInt nf, const PetscInt fv[], const ErmOffset fo[], const PetscReal L[3], const PetscBool per[3], ErmMesh *m)
{
  PetscMPIInt rank;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
  PetscCall(ErmMeshCreate(PETSC_COMM_WORLD, m));
  PetscCall(ErmMeshSetCell(*m, L, per));
  PetscCall(ErmMeshSetVertices(*m, rank ? 0 : nv, x, NULL));
  PetscCall(ErmMeshSetFaces(*m, rank ? 0 : nf, fv, fo));
  PetscCall(ErmMeshSetUp(*m));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode CheckRefused(const char name[], ErmMesh m, PetscReal collapse)
{
  ErmRemeshParams rp;
  ErmRemeshStats  st;
  ErmMesh         r;
  PetscInt        chi, lo, chi2, lo2, nv, nv2;

  PetscFunctionBeginUser;
  PetscCall(NoRemeshParams(&rp));
  rp.collapse_length = collapse;
  PetscCall(ErmMeshRemesh(m, &rp, &r, &st));
  PetscCall(Topology(m, &chi, &lo));
  PetscCall(Topology(r, &chi2, &lo2));
  PetscCall(ErmMeshGetSizes(m, &nv, NULL, NULL, NULL));
  PetscCall(ErmMeshGetSizes(r, &nv2, NULL, NULL, NULL));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "  %-12s collapses %" PetscInt_FMT ", refused %" PetscInt_FMT " (topology) + %" PetscInt_FMT " (geometry); V %" PetscInt_FMT " -> %" PetscInt_FMT ", chi %" PetscInt_FMT " -> %" PetscInt_FMT ", loops %" PetscInt_FMT " -> %" PetscInt_FMT "\n", name, st.collapses, st.refused_topology, st.refused_geometry, nv, nv2, chi, chi2, lo, lo2));
  CHECK(st.collapses == 0 && st.refused_topology > 0 && nv2 == nv && chi2 == chi && lo2 == lo, "%s: a collapse that changes the topology was not refused", name);
  PetscCall(ErmMeshDestroy(&r));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode TestRefused(void)
{
  const PetscBool none[3] = {PETSC_FALSE, PETSC_FALSE, PETSC_FALSE};
  ErmMesh         m;

  PetscFunctionBeginUser;
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "Moves that would change the topology:\n"));
  /* tetrahedron: its three short edges are collapse candidates */
  {
    const PetscReal x[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1}, L[3] = {0, 0, 0};
    const PetscInt  fv[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
    PetscCall(BuildMesh(4, x, 4, fv, NULL, L, none, &m));
    PetscCall(CheckRefused("tetrahedron", m, 0.9));
    PetscCall(ErmMeshDestroy(&m));
  }
  /* a strip one triangle wide, periodic in x (an annulus, 2 loops): the rungs would pinch it */
  {
    enum { N = 6 };
    const PetscReal L[3] = {N, 1, 1}, w = 0.1;
    const PetscBool per[3] = {PETSC_TRUE, PETSC_FALSE, PETSC_FALSE};
    PetscReal       x[6 * N];
    PetscInt        fv[6 * N];
    ErmOffset       fo[18 * N];
    PetscCall(PetscArrayzero(fo, 18 * N));
    for (PetscInt i = 0; i < N; i++) {
      x[3 * i]           = i;
      x[3 * i + 1]       = 0;
      x[3 * i + 2]       = 0;
      x[3 * (N + i)]     = i; /* rungs of length w */
      x[3 * (N + i) + 1] = w;
      x[3 * (N + i) + 2] = 0;
    }
    for (PetscInt i = 0; i < N; i++) {
      const PetscInt j = (i + 1) % N;
      const int      o = i + 1 == N;
      /* (b_i, b_j, t_i) and (b_j, t_j, t_i), counter-clockwise from +z */
      fv[6 * i]           = i;
      fv[6 * i + 1]       = j;
      fv[6 * i + 2]       = N + i;
      fo[18 * i + 3]      = (ErmOffset)o;
      fv[6 * i + 3]       = j;
      fv[6 * i + 4]       = N + j;
      fv[6 * i + 5]       = N + i;
      fo[18 * i + 9]      = (ErmOffset)o;
      fo[18 * i + 12]     = (ErmOffset)o;
    }
    PetscCall(BuildMesh(2 * N, x, 2 * N, fv, fo, L, per, &m));
    PetscCall(CheckRefused("thin strip", m, 0.4));
    PetscCall(ErmMeshDestroy(&m));
  }
  /* a narrow triangular tube, periodic in z: the ring edges would close it */
  {
    enum { NZ = 4 };
    const PetscReal L[3] = {1, 1, NZ}, rad = 0.05;
    const PetscBool per[3] = {PETSC_FALSE, PETSC_FALSE, PETSC_TRUE};
    PetscReal       x[9 * NZ];
    PetscInt        fv[18 * NZ], f = 0;
    ErmOffset       fo[54 * NZ];
    PetscCall(PetscArrayzero(fo, 54 * NZ));
    for (PetscInt j = 0; j < NZ; j++)
      for (PetscInt i = 0; i < 3; i++) {
        const PetscReal t = 2 * PETSC_PI * (i + 0.5 * j) / 3;
        x[3 * (3 * j + i)]     = 0.5 + rad * PetscCosReal(t);
        x[3 * (3 * j + i) + 1] = 0.5 + rad * PetscSinReal(t);
        x[3 * (3 * j + i) + 2] = j;
      }
    for (PetscInt j = 0; j < NZ; j++)
      for (PetscInt i = 0; i < 3; i++, f += 2) {
        const PetscInt GI[4] = {i, i + 1, i, i + 1}, GJ[4] = {j, j, j + 1, j + 1};
        const int      tri[2][3] = {
          {0, 1, 2},
          {1, 3, 2}
        };
        PetscInt v[4], oz[4];
        for (int c = 0; c < 4; c++) {
          PetscInt ii = GI[c], jj = GJ[c];
          oz[c] = 0;
          if (jj == NZ) {
            jj    = 0;
            ii   += NZ / 2; /* NZ half-step turns: ring NZ is ring 0 turned by NZ/2 steps */
            oz[c] = 1;
          }
          v[c] = 3 * jj + ii % 3;
        }
        for (int t = 0; t < 2; t++)
          for (int k = 0; k < 3; k++) {
            fv[3 * (f + t) + k]         = v[tri[t][k]];
            fo[9 * (f + t) + 3 * k + 2] = (ErmOffset)oz[tri[t][k]];
          }
      }
    PetscCall(BuildMesh(3 * NZ, x, 6 * NZ, fv, fo, L, per, &m));
    PetscCall(CheckRefused("narrow tube", m, 0.4));
    PetscCall(ErmMeshDestroy(&m));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ options */

static PetscErrorCode TestOptions(void)
{
  ErmRemeshParams p;
  PetscErrorCode  ierr;

  PetscFunctionBeginUser;
  PetscCall(ErmRemeshParamsDefault(&p));
  PetscCall(PetscOptionsSetValue(NULL, "-remesh_collapse_length", "0.9"));
  PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
  ierr = ErmRemeshSetFromOptions(PETSC_COMM_WORLD, &p);
  PetscCall(PetscPopErrorHandler());
  PetscCall(PetscOptionsClearValue(NULL, "-remesh_collapse_length"));
  CHECK(ierr != 0, "-remesh_collapse_length 0.9 with -remesh_split_length 1.6 was accepted");
  PetscCall(ErmRemeshParamsDefault(&p));
  PetscCall(PetscOptionsSetValue(NULL, "-remesh_smooth", "3"));
  PetscCall(ErmRemeshSetFromOptions(PETSC_COMM_WORLD, &p));
  PetscCall(PetscOptionsClearValue(NULL, "-remesh_smooth"));
  CHECK(p.smooth == 3, "-remesh_smooth 3 was not read");
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "Options: a collapse length above half the split length is refused; -remesh_smooth is read\n"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  PetscCall(ErmInitialize());
  PetscCall(TestRefine());
  PetscCall(TestRefineHermite());
  PetscCall(TestFlips());
  PetscCall(TestSplitCollapse());
  PetscCall(TestSmooth());
  PetscCall(TestFixed());
  PetscCall(TestRefused());
  PetscCall(TestOptions());
  ERM_TEST_END("test_remesh");
  PetscCall(PetscFinalize());
  return nfail ? 1 : 0;
}
