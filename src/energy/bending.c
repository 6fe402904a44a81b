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
  PetscReal kappa;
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

static PetscErrorCode ErmBendingEnergyGradient(ErmTerm t, ErmMesh m, const PetscReal x[], PetscReal *E, PetscReal grad[])
{
  ErmBending        *b     = (ErmBending *)t->data;
  const PetscReal    kappa = b->kappa;
  PetscReal          e     = 0;
  const ErmGeometry *geo;
  const PetscReal   *Kv, *Av, *G;
  PetscBool          ok;

  PetscFunctionBeginUser;
  PetscCall(ErmBendingGeometry(t, m, &geo, &ok));
  if (!ok) PetscFunctionReturn(PETSC_SUCCESS);
  Kv = geo->vertexIntegratedMeanCurvatureNormals;
  Av = geo->vertexDualAreas;
  G  = geo->faceAreaGradients;
  for (PetscInt v = 0; v < m->nv_owned; v++)
    if (ErmBendingInterior(m, v)) e += 0.5 * kappa * (PetscSqr(Kv[3 * v]) + PetscSqr(Kv[3 * v + 1]) + PetscSqr(Kv[3 * v + 2])) / Av[v];
  *E += e;
  if (!grad) PetscFunctionReturn(PETSC_SUCCESS);
  /* Pass 2, per face: grad += H_f delta + c g_f, delta_k = kappa K_k / A_k, c = -kappa/6 sum Q_k/A_k^2 */
  for (PetscInt f = 0; f < m->nf; f++) {
    PetscReal        p[3][3], delta[9], Hd[9], c = 0;
    const PetscReal *g   = &G[9 * f];
    PetscBool        any = PETSC_FALSE;
    for (int k = 0; k < 3; k++) {
      PetscInt v = m->fv[3 * f + k];
      if (v < m->nv_owned && ErmBendingInterior(m, v)) { /* each vertex's term on its owner */
        const PetscReal *K = &Kv[3 * v];
        for (int d = 0; d < 3; d++) delta[3 * k + d] = kappa * K[d] / Av[v];
        c -= kappa / 6 * (K[0] * K[0] + K[1] * K[1] + K[2] * K[2]) / PetscSqr(Av[v]);
        any = PETSC_TRUE;
      } else
        for (int d = 0; d < 3; d++) delta[3 * k + d] = 0;
    }
    if (!any) continue;
    ErmFaceCorners(m, x, f, p);
    ErmTriangleAreaHessianVector(p, delta, Hd);
    for (int k = 0; k < 3; k++) {
      PetscInt v = m->fv[3 * f + k];
      for (int d = 0; d < 3; d++) grad[3 * v + d] += Hd[3 * k + d] + c * g[3 * k + d];
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmBendingHessian(ErmTerm t, ErmMesh m, const PetscReal x[], Mat H)
{
  ErmBending        *b     = (ErmBending *)t->data;
  const PetscReal    kappa = b->kappa;
  PetscInt           ring[ERM_BENDING_MAX_STAR], star[ERM_BENDING_MAX_STAR];
  PetscReal         *Hloc, *J, *a, *r;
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
  PetscCall(PetscMalloc4(PetscSqr(3 * ERM_BENDING_MAX_STAR), &Hloc, 9 * ERM_BENDING_MAX_STAR, &J, 3 * ERM_BENDING_MAX_STAR, &a, 3 * ERM_BENDING_MAX_STAR, &r));
  for (PetscInt i = 0; i < m->nv_owned; i++) {
    PetscInt         d, n, N, h;
    const PetscReal *K = &geo->vertexIntegratedMeanCurvatureNormals[3 * i];
    PetscReal        A = geo->vertexDualAreas[i], Q;
    if (!ErmBendingInterior(m, i)) continue;
    d = ErmMeshVertexRing(m, i, ring, ERM_BENDING_MAX_STAR);
    if (d >= ERM_BENDING_MAX_STAR) {
      big = PETSC_TRUE;
      PetscCall(PetscSNPrintf(msg, sizeof(msg), "vertex %" PetscInt_FMT " has %" PetscInt_FMT " neighbours; the bending Hessian supports fewer than %d", (m->vorig ? m->vorig[i] : m->vstart + i) + 1, d, ERM_BENDING_MAX_STAR));
      break;
    }
    n = d + 1;
    N = 3 * n;
    star[0] = i;
    for (PetscInt j = 0; j < d; j++) star[j + 1] = ring[j];
    Q = K[0] * K[0] + K[1] * K[1] + K[2] * K[2];
    PetscCall(PetscArrayzero(Hloc, N * N));
    PetscCall(PetscArrayzero(J, 3 * N));
    PetscCall(PetscArrayzero(a, N));
    /* faces of the fan: face j has corners (i, ring[j], ring[j+1]) at star slots (0, j+1, j+2 mod) */
    h = m->v_he[i];
    for (PetscInt j = 0; j < d; j++, h = m->he_twin[ErmHalfedgePrev(h)]) {
      const PetscInt f = h / 3, c0 = h % 3;
      PetscInt       slot[3];
      PetscReal      p[3][3], Af, g[9], Hf[81], w[9] = {0}, T[81];
      slot[c0]           = 0;
      slot[(c0 + 1) % 3] = j + 1;
      slot[(c0 + 2) % 3] = (j + 1) % d + 1;
      ErmFaceCorners(m, x, f, p);
      ErmTriangleAreaDerivatives(p, &Af, g, Hf);
      for (int e = 0; e < 3; e++) w[3 * c0 + e] = K[e];
      ErmTriangleAreaThirdContract(p, w, T);
      for (int k = 0; k < 3; k++)
        for (int l = 0; l < 3; l++)
          for (int e1 = 0; e1 < 3; e1++)
            for (int e2 = 0; e2 < 3; e2++) {
              const PetscInt row = 3 * slot[k] + e1, col = 3 * slot[l] + e2;
              Hloc[row * N + col] += kappa / A * T[(3 * k + e1) * 9 + 3 * l + e2] - kappa / 6 * Q / (A * A) * Hf[(3 * k + e1) * 9 + 3 * l + e2];
            }
      for (int l = 0; l < 3; l++)
        for (int e2 = 0; e2 < 3; e2++) {
          a[3 * slot[l] + e2] += g[3 * l + e2] / 3;
          for (int e1 = 0; e1 < 3; e1++) J[e1 * N + 3 * slot[l] + e2] += Hf[(3 * c0 + e1) * 9 + 3 * l + e2];
        }
    }
    for (PetscInt c = 0; c < N; c++) r[c] = J[c] * K[0] + J[N + c] * K[1] + J[2 * N + c] * K[2];
    for (PetscInt row = 0; row < N; row++)
      for (PetscInt col = 0; col < N; col++) {
        const PetscReal jj = J[row] * J[col] + J[N + row] * J[N + col] + J[2 * N + row] * J[2 * N + col];
        Hloc[row * N + col] += kappa / A * jj - kappa / (A * A) * (r[row] * a[col] + a[row] * r[col]) + kappa * Q / (A * A * A) * a[row] * a[col];
      }
    PetscCall(ErmMatAddStarBlock(H, n, star, Hloc));
  }
  PetscCall(PetscFree4(Hloc, J, a, r));
  PetscCall(ErmMeshRaise(m, big, msg));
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
  t->geometry            = ERM_GEOM_FACE_AREA_GRADIENTS | ERM_GEOM_VERTEX_DUAL_AREAS | ERM_GEOM_VERTEX_INTEGRATED_MEAN_CURVATURE_NORMALS;
  t->ops                 = (ErmTermOps){.setfromoptions = ErmBendingSetFromOptions, .needed = ErmBendingNeeded, .energy_gradient = ErmBendingEnergyGradient, .hessian = ErmBendingHessian, .view = ErmBendingView};
  PetscFunctionReturn(PETSC_SUCCESS);
}
