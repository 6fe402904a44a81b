/* bending: kappa/2 sum over interior vertices of |K_i|^2 / A_i  (MODEL.md; docs/model.md).

   K_i = grad_{x_i} A = (1/2) sum cot (x_i - x_j) is the integrated mean-curvature normal
   (c1+c2) n A_i, and A_i = sum A_f / 3 the barycentric dual area, so each vertex contributes
   kappa/2 (c1+c2)^2 A_i. Vertices on free edges contribute nothing: there K_i carries the
   in-plane conormal term of the boundary, which is not curvature; dropping them makes a flat
   sheet with edges exactly 0 and costs an O(h) strip of area, so a helicoid tends to 0.

   Derivatives are exact: with e = kappa/2 Q/A, Q = K.K, J = dK, a = dA,
     de  = kappa K.J / A - kappa/2 Q a / A^2
     d2e = kappa/A (J^T J + sum_f d3A_f[K]) - kappa/A^2 (J^T K a^T + a K^T J)
           - kappa/2 Q/A^2 d2A + kappa Q/A^3 a a^T,
   using the triangle-area kernels (value, gradient, Hessian, Hessian-vector, third derivative). */
#include <ermorph/private/energyimpl.h>
#include <ermorph/private/kernels/triangle.h>

#define ERM_BENDING_MAX_STAR 32

typedef struct {
  PetscReal  kappa;
  PetscReal *w; /* 4 per local vertex (ErmBendingWeights), sized at setup */
} ErmBending;

static PetscErrorCode ErmBendingSetFromOptions(ErmTerm t)
{
  ErmBending *b = (ErmBending *)t->data;

  PetscFunctionBeginUser;
  PetscOptionsBegin(t->comm, t->prefix, "Energy term bending (MODEL.md; energies in kT)", "ErmEnergy");
  PetscCall(PetscOptionsReal("-kappa", "Bending modulus: kappa/2 Int (c1+c2)^2 dA", "ErmEnergy", b->kappa, &b->kappa, NULL));
  PetscOptionsEnd();
  PetscCall(ErmTermCheckFinite(t, "-kappa", b->kappa));
  PetscCheck(b->kappa >= 0, t->comm, PETSC_ERR_ARG_OUTOFRANGE, "-kappa %g: the bending modulus must be >= 0", (double)b->kappa);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Built when kappa != 0 and some sheet vertex is not on a free edge. */
static PetscErrorCode ErmBendingNeeded(ErmTerm t, ErmMesh m, PetscBool *needed)
{
  ErmBending *b = (ErmBending *)t->data;
  PetscInt    l = 0, g;

  PetscFunctionBeginUser;
  for (PetscInt v = 0; v < m->nv_owned && !l; v++)
    if ((m->vflags[v] & ERM_VERTEX_SHEET) && !(m->vflags[v] & ERM_VERTEX_EDGE)) l = 1;
  PetscCall(MPIU_Allreduce(&l, &g, 1, MPIU_INT, MPI_MAX, m->comm));
  *needed = (b->kappa != 0 && g) ? PETSC_TRUE : PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscBool ErmBendingInterior(ErmMesh m, PetscInt v) { return (m->vflags[v] & ERM_VERTEX_SHEET) && !(m->vflags[v] & ERM_VERTEX_EDGE) ? PETSC_TRUE : PETSC_FALSE; }

/* K_i (grad_x A), A_i and the face area gradients from the geometry cache: one fused pass over
   the faces per configuration, shared with tension (ErmGeometryComputeAreaGradients). False
   (with a message) on a degenerate face. */
static PetscErrorCode ErmBendingGeometry(ErmTerm t, ErmMesh m, const ErmGeometry **g, PetscBool *ok)
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetGeometry(m, g));
  *ok = PETSC_TRUE;
  for (PetscInt f = 0; f < m->nf; f++) {
    const PetscReal A = (*g)->faceAreas[f];
    if (!(A > 0) || PetscIsInfOrNanReal(A)) {
      PetscCall(PetscSNPrintf(t->bad, sizeof(t->bad), "face %" PetscInt_FMT " is degenerate (area %g)", f + 1, (double)A));
      *ok = PETSC_FALSE;
      break;
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Per local vertex the factors the face passes read, 4 contiguous: delta = kappa K/A and
   q = kappa Q/(6 A^2) on owned interior vertices (each vertex's term on its owner), 0 elsewhere.
   Returns the energy. */
static PetscReal ErmBendingWeights(ErmMesh m, const ErmGeometry *geo, PetscReal kappa, PetscReal *w)
{
  const PetscReal *Kv = geo->vertexIntegratedMeanCurvatureNormals, *Av = geo->vertexDualAreas;
  PetscReal        e  = 0;

  for (PetscInt v = 0; v < m->nv; v++) {
    PetscReal *wv = &w[4 * v];
    if (v < m->nv_owned && ErmBendingInterior(m, v)) {
      const PetscReal *K = &Kv[3 * v], ka = kappa / Av[v], Q = K[0] * K[0] + K[1] * K[1] + K[2] * K[2];
      e += 0.5 * ka * Q;
      for (int d = 0; d < 3; d++) wv[d] = ka * K[d];
      wv[3] = ka * Q / (6 * Av[v]);
    } else
      for (int d = 0; d < 4; d++) wv[d] = 0;
  }
  return e;
}

/* Face f contributes: an owned face with tension fused, or a corner with a nonzero factor. */
static inline PetscBool ErmBendingFaceActive(ErmMesh m, const PetscReal *w, PetscReal mu, PetscInt f)
{
  if (f < m->nf_owned && mu != 0) return PETSC_TRUE;
  for (int k = 0; k < 3; k++) {
    const PetscReal *wk = &w[4 * m->fv[3 * f + k]];
    if (wk[0] != 0 || wk[1] != 0 || wk[2] != 0 || wk[3] != 0) return PETSC_TRUE;
  }
  return PETSC_FALSE;
}

/* Face f's direction delta (9) and factor c = mu_f - sum_k q_k (mu on owned faces when tension is
   fused); false when the face contributes nothing. */
static inline PetscBool ErmBendingFace(ErmMesh m, const PetscReal *w, PetscReal mu, PetscInt f, PetscReal delta[9], PetscReal *c)
{
  *c = f < m->nf_owned ? mu : 0;
  for (int k = 0; k < 3; k++) {
    const PetscReal *wk = &w[4 * m->fv[3 * f + k]];
    for (int d = 0; d < 3; d++) delta[3 * k + d] = wk[d];
    *c -= wk[3];
  }
  return ErmBendingFaceActive(m, w, mu, f);
}

#define ERM_BENDING_BATCH 64

/* grad contributions Hd + c g of n <= ERM_BENDING_BATCH consecutive faces (fv: theirs) into
   out[3k+d][i]: ErmTriangleAreaGradientHessianVector and c operation for operation, from the stored
   corners without the lattice offsets (the caller redoes the faces that wrap), in a loop over the
   faces that the compiler vectorises (the AVX2 clone gathers 4 faces' corners and factors). */
/* corner k's rows of the face batch: out[3k+d][i] = ((dm x e) + (m x de)) + c (m x e) */
static inline void ErmBendingFaceCorner(const PetscReal m[3], const PetscReal dm[3], PetscReal ex, PetscReal ey, PetscReal ez, PetscReal dx, PetscReal dy, PetscReal dz, PetscReal c, PetscInt i, PetscReal (*restrict out)[ERM_BENDING_BATCH])
{
  const PetscReal gx = m[1] * ez - m[2] * ey, gy = m[2] * ex - m[0] * ez, gz = m[0] * ey - m[1] * ex;
  const PetscReal ax = dm[1] * ez - dm[2] * ey, ay = dm[2] * ex - dm[0] * ez, az = dm[0] * ey - dm[1] * ex;
  const PetscReal bx = m[1] * dz - m[2] * dy, by = m[2] * dx - m[0] * dz, bz = m[0] * dy - m[1] * dx;
  out[0][i] = (ax + bx) + c * gx;
  out[1][i] = (ay + by) + c * gy;
  out[2][i] = (az + bz) + c * gz;
}

ERM_KERN_CLONES static void ErmBendingFaceBatch(PetscInt n, const PetscInt *restrict fv, const PetscReal *restrict x, const PetscReal *restrict w, const PetscReal *restrict c0, PetscReal (*restrict out)[ERM_BENDING_BATCH])
{
  for (PetscInt i = 0; i < n; i++) {
    const PetscInt   i0 = fv[3 * i], i1 = fv[3 * i + 1], i2 = fv[3 * i + 2];
    const PetscInt   a0 = 3 * i0, a1 = 3 * i1, a2 = 3 * i2, q0 = 4 * i0, q1 = 4 * i1, q2 = 4 * i2; /* indices, not pointers: gathers */
    const PetscReal  c  = ((c0[i] - w[q0 + 3]) - w[q1 + 3]) - w[q2 + 3];
    const PetscReal  ux = x[a1] - x[a0], uy = x[a1 + 1] - x[a0 + 1], uz = x[a1 + 2] - x[a0 + 2], vx = x[a2] - x[a0], vy = x[a2 + 1] - x[a0 + 1], vz = x[a2 + 2] - x[a0 + 2];
    const PetscReal  dux = w[q1] - w[q0], duy = w[q1 + 1] - w[q0 + 1], duz = w[q1 + 2] - w[q0 + 2], dvx = w[q2] - w[q0], dvy = w[q2 + 1] - w[q0 + 1], dvz = w[q2 + 2] - w[q0 + 2];
    const PetscReal  Nx = uy * vz - uz * vy, Ny = uz * vx - ux * vz, Nz = ux * vy - uy * vx;
    const PetscReal  dNx = (duy * vz - duz * vy) + (uy * dvz - uz * dvy), dNy = (duz * vx - dux * vz) + (uz * dvx - ux * dvz), dNz = (dux * vy - duy * vx) + (ux * dvy - uy * dvx);
    const PetscReal  D = Nx * Nx + Ny * Ny + Nz * Nz, h = 0.5 / PetscSqrtReal(D), sN = (Nx * dNx + Ny * dNy + Nz * dNz) / D;
    const PetscReal  m[3] = {h * Nx, h * Ny, h * Nz}, dm[3] = {h * (dNx - sN * Nx), h * (dNy - sN * Ny), h * (dNz - sN * Nz)};
    ErmBendingFaceCorner(m, dm, x[a2] - x[a1], x[a2 + 1] - x[a1 + 1], x[a2 + 2] - x[a1 + 2], w[q2] - w[q1], w[q2 + 1] - w[q1 + 1], w[q2 + 2] - w[q1 + 2], c, i, out);
    ErmBendingFaceCorner(m, dm, x[a0] - x[a2], x[a0 + 1] - x[a2 + 1], x[a0 + 2] - x[a2 + 2], w[q0] - w[q2], w[q0 + 1] - w[q2 + 1], w[q0 + 2] - w[q2 + 2], c, i, out + 3);
    ErmBendingFaceCorner(m, dm, x[a1] - x[a0], x[a1 + 1] - x[a0 + 1], x[a1 + 2] - x[a0 + 2], w[q1] - w[q0], w[q1 + 1] - w[q0 + 1], w[q1 + 2] - w[q0 + 2], c, i, out + 6);
  }
}

#define ERM_BENDING_HBATCH 32

/* The face scalars the (u, v) blocks of the face-Hessian batch share. */
typedef struct {
  PetscReal u[3], v[3], wu[3], wv[3], G[6], Zw[6], al, be, ga, d0, d1, d2, c1, c2, c3, cz;
} ErmBendingFaceScalars;

/* Entry (a, b) of the uu, vv and uv blocks of X = c3 G G^T + c2 (Zw G^T + G Zw^T) + cz Z + c1 Z'[w]
   (ErmTriangleAreaThirdContractHessian), called with constant a, b so the batch loop is straight-line. */
static inline void ErmBendingFaceX(int a, int b, const ErmBendingFaceScalars *s, PetscInt i, PetscReal (*restrict X)[ERM_BENDING_HBATCH])
{
  const PetscReal *u = s->u, *v = s->v, *wu = s->wu, *wv = s->wv, *G = s->G, *Zw = s->Zw;
  const PetscReal  id  = a == b ? 1.0 : 0.0;
  const PetscReal  Zuu = 2 * (s->be * id - v[a] * v[b]), Zvv = 2 * (s->al * id - u[a] * u[b]);
  const PetscReal  Zuv = 4 * u[a] * v[b] - 2 * v[a] * u[b] - 2 * s->ga * id;
  const PetscReal  Puu = 2 * (s->d1 * id - v[a] * wv[b] - wv[a] * v[b]), Pvv = 2 * (s->d0 * id - u[a] * wu[b] - wu[a] * u[b]);
  const PetscReal  Puv = 4 * (u[a] * wv[b] + wu[a] * v[b]) - 2 * (v[a] * wu[b] + wv[a] * u[b] + s->d2 * id);
  X[3 * a + b][i]      = s->c3 * G[a] * G[b] + s->c2 * (Zw[a] * G[b] + G[a] * Zw[b]) + s->cz * Zuu + s->c1 * Puu;
  X[9 + 3 * a + b][i]  = s->c3 * G[3 + a] * G[3 + b] + s->c2 * (Zw[3 + a] * G[3 + b] + G[3 + a] * Zw[3 + b]) + s->cz * Zvv + s->c1 * Pvv;
  X[18 + 3 * a + b][i] = s->c3 * G[a] * G[3 + b] + s->c2 * (Zw[a] * G[3 + b] + G[a] * Zw[3 + b]) + s->cz * Zuv + s->c1 * Puv;
}

/* Entry (a, b) of the corner map's upper blocks (erm_kern_uv_to_hess with k = 0, mirrored): block
   (0, 0) takes its upper entry (lo, hi), so it is whole and symmetric. */
static inline void ErmBendingFaceT(int a, int b, PetscInt i, PetscReal (*restrict X)[ERM_BENDING_HBATCH], PetscReal (*restrict T)[ERM_BENDING_HBATCH])
{
  const int       lo = a < b ? a : b, hi = a < b ? b : a;
  const PetscReal uu = X[3 * lo + hi][i], vv = X[9 + 3 * lo + hi][i], uv = X[18 + 3 * a + b][i], vu = X[18 + 3 * b + a][i];
  const PetscReal ul = X[18 + 3 * lo + hi][i], lu = X[18 + 3 * hi + lo][i];
  T[9 * a + b][i]           = (uu + ul) + (lu + vv);
  T[9 * a + 3 + b][i]       = -(uu + vu);
  T[9 * a + 6 + b][i]       = -(uv + vv);
  T[9 * (3 + a) + 3 + b][i] = uu;
  T[9 * (3 + a) + 6 + b][i] = uv;
  T[9 * (6 + a) + 6 + b][i] = vv;
}

/* The per-face Hessian blocks d3A_f[delta] + c d2A_f (ErmTriangleAreaThirdContractHessian) of
   n <= ERM_BENDING_HBATCH consecutive faces, operation for operation, from the stored corners
   without the lattice offsets (the caller redoes the faces that wrap), in two loops over the faces
   that the compiler vectorises: the (u, v) blocks (uu, vv, uv: 9 each, into X[27][.]), then the
   upper block triangle of the corner map into T[81][.] (entry 9 (3k + a) + 3l + b, k <= l). */
ERM_KERN_CLONES static void ErmBendingFaceHessianBatch(PetscInt n, const PetscInt *restrict fv, const PetscReal *restrict x, const PetscReal *restrict w, const PetscReal *restrict c0, PetscReal (*restrict X)[ERM_BENDING_HBATCH], PetscReal (*restrict T)[ERM_BENDING_HBATCH])
{
  for (PetscInt i = 0; i < n; i++) {
    const PetscInt        i0 = fv[3 * i], i1 = fv[3 * i + 1], i2 = fv[3 * i + 2];
    const PetscInt        a0 = 3 * i0, a1 = 3 * i1, a2 = 3 * i2, q0 = 4 * i0, q1 = 4 * i1, q2 = 4 * i2;
    const PetscReal       h  = ((c0[i] - w[q0 + 3]) - w[q1 + 3]) - w[q2 + 3];
    ErmBendingFaceScalars s;
    for (int d = 0; d < 3; d++) {
      s.u[d]  = x[a1 + d] - x[a0 + d];
      s.v[d]  = x[a2 + d] - x[a0 + d];
      s.wu[d] = w[q1 + d] - w[q0 + d];
      s.wv[d] = w[q2 + d] - w[q0 + d];
    }
    const PetscReal *u = s.u, *v = s.v, *wu = s.wu, *wv = s.wv;
    const PetscReal  nx = u[1] * v[2] - u[2] * v[1], ny = u[2] * v[0] - u[0] * v[2], nz = u[0] * v[1] - u[1] * v[0];
    const PetscReal  D = nx * nx + ny * ny + nz * nz, r = 1.0 / PetscSqrtReal(D);
    s.al = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    s.be = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    s.ga = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    s.G[0] = (v[1] * nz - v[2] * ny) * 2;
    s.G[1] = (v[2] * nx - v[0] * nz) * 2;
    s.G[2] = (v[0] * ny - v[1] * nx) * 2;
    s.G[3] = (ny * u[2] - nz * u[1]) * 2;
    s.G[4] = (nz * u[0] - nx * u[2]) * 2;
    s.G[5] = (nx * u[1] - ny * u[0]) * 2;
    s.d0 = 2 * (u[0] * wu[0] + u[1] * wu[1] + u[2] * wu[2]);
    s.d1 = 2 * (v[0] * wv[0] + v[1] * wv[1] + v[2] * wv[2]);
    s.d2 = (v[0] * wu[0] + v[1] * wu[1] + v[2] * wu[2]) + (u[0] * wv[0] + u[1] * wv[1] + u[2] * wv[2]);
    const PetscReal Gw = (s.G[0] * wu[0] + s.G[1] * wu[1] + s.G[2] * wu[2]) + (s.G[3] * wv[0] + s.G[4] * wv[1] + s.G[5] * wv[2]);
    const PetscReal r2 = r * r, r3 = r2 * r, r5 = r3 * r2;
    s.c3 = 0.1875 * r5 * Gw - 0.125 * r3 * h;
    s.c2 = -0.125 * r3;
    s.cz = s.c2 * Gw + 0.25 * r * h;
    s.c1 = 0.25 * r;
    for (int k = 0; k < 3; k++) {
      s.Zw[k]     = 2 * (s.d1 * u[k] - s.d2 * v[k] + s.be * wu[k] - s.ga * wv[k]);
      s.Zw[3 + k] = 2 * (s.d0 * v[k] - s.d2 * u[k] + s.al * wv[k] - s.ga * wu[k]);
    }
    ErmBendingFaceX(0, 0, &s, i, X), ErmBendingFaceX(0, 1, &s, i, X), ErmBendingFaceX(0, 2, &s, i, X);
    ErmBendingFaceX(1, 0, &s, i, X), ErmBendingFaceX(1, 1, &s, i, X), ErmBendingFaceX(1, 2, &s, i, X);
    ErmBendingFaceX(2, 0, &s, i, X), ErmBendingFaceX(2, 1, &s, i, X), ErmBendingFaceX(2, 2, &s, i, X);
  }
  for (PetscInt i = 0; i < n; i++) {
    ErmBendingFaceT(0, 0, i, X, T), ErmBendingFaceT(0, 1, i, X, T), ErmBendingFaceT(0, 2, i, X, T);
    ErmBendingFaceT(1, 0, i, X, T), ErmBendingFaceT(1, 1, i, X, T), ErmBendingFaceT(1, 2, i, X, T);
    ErmBendingFaceT(2, 0, i, X, T), ErmBendingFaceT(2, 1, i, X, T), ErmBendingFaceT(2, 2, i, X, T);
  }
}

/* One pass over the vertices (energy and the factors) and one over the faces:
   grad += H_f delta + c g_f, both from the same area scalars (the derivative of sum_v e_v with
   K and A summed from the faces), with tension's mu g_f when fused. */
static PetscErrorCode ErmBendingEnergyGradient(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal *E, PetscReal grad[])
{
  ErmBending        *b = (ErmBending *)t->data;
  const ErmGeometry *geo;
  PetscReal          mu;
  PetscBool          ok;

  PetscFunctionBeginUser;
  PetscCall(ErmBendingGeometry(t, m, &geo, &ok));
  if (!ok) PetscFunctionReturn(PETSC_SUCCESS);
  *E += ErmBendingWeights(m, geo, b->kappa, b->w);
  if (!grad) PetscFunctionReturn(PETSC_SUCCESS);
  mu = ErmEnergyFusedTension(t->energy);
  for (PetscInt f0 = 0; f0 < m->nf; f0 += ERM_BENDING_BATCH) {
    const PetscInt nb = PetscMin(ERM_BENDING_BATCH, m->nf - f0);
    PetscReal      out[9][ERM_BENDING_BATCH], c0[ERM_BENDING_BATCH];
    for (PetscInt i = 0; i < nb; i++) c0[i] = f0 + i < m->nf_owned ? mu : 0;
    ErmBendingFaceBatch(nb, &m->fv[3 * f0], x, b->w, c0, out);
    for (PetscInt i = 0; i < nb; i++) {
      const PetscInt  f = f0 + i, *fv = &m->fv[3 * f];
      if (!ErmBendingFaceActive(m, b->w, mu, f)) continue;
      if (ErmMeshFaceWraps(m, f)) {
        PetscReal p[3][3], delta[9], g[9], Hd[9], c;
        (void)ErmBendingFace(m, b->w, mu, f, delta, &c);
        ErmFaceCorners(m, x, f, p);
        ErmTriangleAreaGradientHessianVector(p, delta, g, Hd);
        for (int j = 0; j < 9; j++) out[j][i] = Hd[j] + c * g[j];
      }
      for (int k = 0; k < 3; k++)
        for (int d = 0; d < 3; d++) grad[3 * fv[k] + d] += out[3 * k + d][i];
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The star's dense block s J^T J - sA (rk a^T + a rk^T) + sQ a a^T (J: 3 rows of stride ld), row by
   row in chunks of 4 that the compiler turns into one AVX2 instruction each (two SSE2 ones in the
   portable clone; no FMA, so the clones give the same bits). Every entry is a symmetric expression
   of (r, c), rounded the same way for (c, r): the block is exactly symmetric, and only its upper
   block triangle is computed (ErmMatAddStarBlock adds the lower one as its transpose). The
   arrays are padded to ld >= N + 3 with zeros, so the last chunk of a row needs no remainder loop. */
ERM_KERN_CLONES static void ErmBendingStarBlock(PetscInt N, PetscInt ld, const PetscReal *restrict J, const PetscReal *restrict a, const PetscReal *restrict rk, PetscReal s, PetscReal sA, PetscReal sQ, PetscReal *restrict H)
{
  const PetscReal *J0 = J, *J1 = J + ld, *J2 = J + 2 * ld;

  for (PetscInt r = 0; r < N; r += 3) { /* the three rows of a vertex slot share the column loads */
    const PetscReal j00 = J0[r], j10 = J1[r], j20 = J2[r], k0 = rk[r], a0 = a[r];
    const PetscReal j01 = J0[r + 1], j11 = J1[r + 1], j21 = J2[r + 1], k1 = rk[r + 1], a1 = a[r + 1];
    const PetscReal j02 = J0[r + 2], j12 = J1[r + 2], j22 = J2[r + 2], k2 = rk[r + 2], a2 = a[r + 2];
    PetscReal      *h0 = &H[r * ld], *h1 = h0 + ld, *h2 = h1 + ld;
    for (PetscInt c0 = r; c0 < N; c0 += 4)
      for (int k = 0; k < 4; k++) {
        const PetscInt  c  = c0 + k;
        const PetscReal x0 = J0[c], x1 = J1[c], x2 = J2[c], ac = a[c], kc = rk[c];
        h0[c]              = s * (j00 * x0 + j10 * x1 + j20 * x2) - sA * (k0 * ac + a0 * kc) + sQ * (a0 * ac);
        h1[c]              = s * (j01 * x0 + j11 * x1 + j21 * x2) - sA * (k1 * ac + a1 * kc) + sQ * (a1 * ac);
        h2[c]              = s * (j02 * x0 + j12 * x1 + j22 * x2) - sA * (k2 * ac + a2 * kc) + sQ * (a2 * ac);
      }
  }
}

/* The fan faces' area gradients and block rows of d2A at the star's centre (erm_kern_area_row), n
   faces with corners c[3l+d][j] (l = 0 the centre, then the face's order), in a loop over the faces
   that the compiler vectorises: o[0..5][j] = (gu, gv), o[6 + 3a + b][j] = P_ab, o[15 + 3a + b][j] = Q_ab. */
ERM_KERN_CLONES static void ErmBendingFanRows(PetscInt n, PetscReal (*restrict c)[ERM_BENDING_MAX_STAR], PetscReal (*restrict o)[ERM_BENDING_MAX_STAR])
{
  for (PetscInt j = 0; j < n; j++) {
    PetscReal u[3], v[3], gu[3], gv[3], P[3][3], Q[3][3];
    for (int d = 0; d < 3; d++) {
      u[d] = c[3 + d][j] - c[d][j];
      v[d] = c[6 + d][j] - c[d][j];
    }
    erm_kern_area_row(u, v, gu, gv, P, Q);
    for (int d = 0; d < 3; d++) {
      o[d][j]     = gu[d];
      o[3 + d][j] = gv[d];
    }
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++) {
        o[6 + 3 * a + b][j]  = P[a][b];
        o[15 + 3 * a + b][j] = Q[a][b];
      }
  }
}

/* d2e_v = kappa/A (J^T J - (r a^T + a r^T)/A + Q/A^2 a a^T) + sum_f (kappa/A d3A_f[K] - kappa Q/(6 A^2) d2A_f)
   with J = dK, a = dA, r = J^T K. The face parts of all vertices sum per face to
   d3A_f[delta] + c d2A_f (one 9 x 9 block per face, with tension's mu d2A_f when fused); the star
   part needs only the block row of its vertex of each fan face's d2A_f. The star part equals
   kappa/A B^T B, B = J - K a^T/A, but that form (positive semidefinite to round-off) sent the
   helicoid Newton run of docs/benchmarks-speed.md into slivers, and this one does not. */
static PetscErrorCode ErmBendingHessian(ErmTerm t, ErmMesh m, const PetscReal x[], Mat H)
{
  ErmBending        *b     = (ErmBending *)t->data;
  const PetscReal    kappa = b->kappa;
  PetscInt           ring[ERM_BENDING_MAX_STAR], star[ERM_BENDING_MAX_STAR];
  PetscReal         *Hloc, *J, *a, *rk, mu, fc[9][ERM_BENDING_MAX_STAR], fo[24][ERM_BENDING_MAX_STAR];
  const ErmGeometry *geo;
  PetscBool          ok, big = PETSC_FALSE;
  char               msg[160] = "";

  PetscFunctionBeginUser;
  /* every rank reaches one ErmMeshRaise: a vertex with too many neighbours on one rank must not
     leave the others waiting in the assembly */
  PetscCall(ErmBendingGeometry(t, m, &geo, &ok));
  if (!ok) {
    PetscCall(ErmMeshRaise(m, PETSC_FALSE, ""));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  (void)ErmBendingWeights(m, geo, kappa, b->w);
  mu = ErmEnergyFusedTension(t->energy);
  for (PetscInt f0 = 0; f0 < m->nf; f0 += ERM_BENDING_HBATCH) {
    const PetscInt nb = PetscMin(ERM_BENDING_HBATCH, m->nf - f0);
    PetscReal      X[27][ERM_BENDING_HBATCH], T[81][ERM_BENDING_HBATCH], c0[ERM_BENDING_HBATCH];
    for (PetscInt i = 0; i < nb; i++) c0[i] = f0 + i < m->nf_owned ? mu : 0;
    ErmBendingFaceHessianBatch(nb, &m->fv[3 * f0], x, b->w, c0, X, T);
    for (PetscInt i = 0; i < nb; i++) {
      const PetscInt f = f0 + i;
      if (!ErmBendingFaceActive(m, b->w, mu, f)) continue;
      if (ErmMeshFaceWraps(m, f)) {
        PetscReal p[3][3], delta[9], Tf[81], c;
        (void)ErmBendingFace(m, b->w, mu, f, delta, &c);
        ErmFaceCorners(m, x, f, p);
        ErmTriangleAreaThirdContractHessian(p, delta, c, Tf);
        for (int e = 0; e < 81; e++) T[e][i] = Tf[e];
      }
      PetscCall(ErmMatAddFaceBlock(H, m, f, ERM_BENDING_HBATCH, &T[0][i]));
    }
  }
  PetscCall(PetscMalloc4(3 * ERM_BENDING_MAX_STAR * (3 * ERM_BENDING_MAX_STAR + 3), &Hloc, 3 * (3 * ERM_BENDING_MAX_STAR + 3), &J, 3 * ERM_BENDING_MAX_STAR + 3, &a, 3 * ERM_BENDING_MAX_STAR + 3, &rk));
  for (PetscInt i = 0; i < m->nv_owned; i++) {
    PetscInt         d, n, N, h, ld;
    const PetscReal *K = &geo->vertexIntegratedMeanCurvatureNormals[3 * i];
    PetscReal        A = geo->vertexDualAreas[i], s = kappa / A, Q = K[0] * K[0] + K[1] * K[1] + K[2] * K[2];
    if (!ErmBendingInterior(m, i)) continue;
    d = ErmMeshVertexRing(m, i, ring, ERM_BENDING_MAX_STAR);
    if (d >= ERM_BENDING_MAX_STAR) {
      big = PETSC_TRUE;
      PetscCall(PetscSNPrintf(msg, sizeof(msg), "vertex %" PetscInt_FMT " has %" PetscInt_FMT " neighbours; the bending Hessian supports fewer than %d", (m->vorig ? m->vorig[i] : m->vstart + i) + 1, d, ERM_BENDING_MAX_STAR));
      break;
    }
    n       = d + 1;
    N       = 3 * n;
    star[0] = i;
    for (PetscInt j = 0; j < d; j++) star[j + 1] = ring[j];
    ld = N + 3;
    /* faces of the fan: face j has corners (i, ring[j], ring[j+1]) at star slots (0, j+1, j+2 mod) */
    h = m->v_he[i];
    for (PetscInt j = 0; j < d; j++, h = m->he_twin[ErmHalfedgePrev(h)]) {
      const PetscInt c0 = h % 3;
      PetscReal      p[3][3];
      ErmFaceCorners(m, x, h / 3, p);
      for (int l = 0; l < 3; l++)
        for (int e = 0; e < 3; e++) fc[3 * l + e][j] = p[(c0 + l) % 3][e];
    }
    ErmBendingFanRows(d, fc, fo);
    /* a = dA and J = dK summed from 0 in the order of the fan faces: the centre from all of them,
       ring slot k from face k - 1 (as its second corner) and face k - 2 (as its third) */
    for (int e2 = 0; e2 < 3; e2++) {
      PetscReal sa = 0;
      for (PetscInt j = 0; j < d; j++) sa += -(fo[e2][j] + fo[3 + e2][j]) / 3;
      a[e2] = sa;
      for (int e1 = 0; e1 < 3; e1++) {
        PetscReal sj = 0;
        for (PetscInt j = 0; j < d; j++) sj += fo[6 + 3 * e1 + e2][j] + fo[15 + 3 * e1 + e2][j];
        J[e1 * ld + e2] = sj;
      }
    }
    for (PetscInt k = 1; k <= d; k++) {
      const PetscInt j1 = k - 1, j2 = (k + d - 2) % d;
      for (int e2 = 0; e2 < 3; e2++) {
        const PetscReal g1 = fo[e2][j1] / 3, g2 = fo[3 + e2][j2] / 3;
        a[3 * k + e2] = k == 1 ? (0.0 + g1) + g2 : (0.0 + g2) + g1;
        for (int e1 = 0; e1 < 3; e1++) {
          const PetscReal P = -fo[6 + 3 * e1 + e2][j1], Qb = -fo[15 + 3 * e1 + e2][j2];
          J[e1 * ld + 3 * k + e2] = k == 1 ? (0.0 + P) + Qb : (0.0 + Qb) + P;
        }
      }
    }
    for (PetscInt c = N; c < ld; c++) a[c] = J[c] = J[ld + c] = J[2 * ld + c] = 0; /* the padding */
    for (PetscInt c = 0; c < ld; c++) rk[c] = J[c] * K[0] + J[ld + c] * K[1] + J[2 * ld + c] * K[2];
    ErmBendingStarBlock(N, ld, J, a, rk, s, s / A, s * Q / (A * A), Hloc);
    PetscCall(ErmMatAddStarBlock(H, n, star, ld, Hloc));
  }
  PetscCall(PetscFree4(Hloc, J, a, rk));
  PetscCall(ErmMeshRaise(m, big, msg));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmBendingSetUp(ErmTerm t, ErmMesh m)
{
  ErmBending *b = (ErmBending *)t->data;

  PetscFunctionBeginUser;
  PetscCall(PetscFree(b->w));
  PetscCall(PetscMalloc1(4 * m->nv + 1, &b->w));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmBendingReset(ErmTerm t)
{
  ErmBending *b = (ErmBending *)t->data;

  PetscFunctionBeginUser;
  PetscCall(PetscFree(b->w));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmBendingView(ErmTerm t, PetscViewer viewer)
{
  PetscFunctionBeginUser;
  (void)t;
  PetscCall(PetscViewerASCIIPrintf(viewer, "cotangent mean-curvature normal, barycentric dual areas, interior vertices only\n"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmTermCreate_Bending(ErmTerm t)
{
  ErmBending *b;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&b));
  b->kappa               = 5;
  t->data                = b;
  PetscCall(ErmTermAddCoefficient(t, "kappa", &b->kappa));
  t->coupling            = ERM_COUPLING_STAR;
  t->hessian_blocks = PETSC_TRUE;
  t->geometry            = ERM_GEOM_FACE_AREAS | ERM_GEOM_VERTEX_DUAL_AREAS | ERM_GEOM_VERTEX_INTEGRATED_MEAN_CURVATURE_NORMALS;
  t->ops                 = (ErmTermOps){.setfromoptions = ErmBendingSetFromOptions, .needed = ErmBendingNeeded, .setup = ErmBendingSetUp, .reset = ErmBendingReset, .energy_gradient = ErmBendingEnergyGradient, .hessian = ErmBendingHessian, .view = ErmBendingView};
  PetscFunctionReturn(PETSC_SUCCESS);
}
