/* Coarsening for the multilevel start of a fine input (src/relax/multilevel.c, docs/relax.md
   "Fine and imported starts"): half-edge collapses, shortest edges first, each leaving its kept end
   where it was, so every coarse vertex is a vertex of the input (its parent). The remesher's checks
   apply (link condition with lattice offsets, no fold, no corner below 20 degrees that was not
   there, no edge longer than 2.5 mean edge lengths, the invariants): a fixed vertex is never
   removed, a free edge collapses only along itself. Delaunay flips and two tangential smoothing
   passes follow every batch, so a coarse vertex sits near its parent, not on it. And two
   prolongations back: a displacement extended harmonically (the mean of the neighbours, the
   parents' values held), and the piecewise-linear map through the coarse faces. */
#include "remeshimpl.h"

typedef struct {
  RM      *r;
  PetscInt target;
} CoarsenCtx;

static PetscErrorCode CoarsenLocal(void *ctx)
{
  CoarsenCtx    *c = (CoarsenCtx *)ctx;
  RM            *r = c->r;
  PlanParams     pp, pf;
  Invariants     inv0;
  ErmRemeshStats st;
  PetscBool      ok;
  char           why[PETSC_MAX_PATH_LEN];
  PetscReal      fac = 1.2; /* candidates: edges below this x the mean; raised when none applies */

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(&st, sizeof(st)));
  PetscCall(RMBuild(r, &ok, why, sizeof(why)));
  PetscCheck(ok, PETSC_COMM_SELF, PETSC_ERR_ARG_WRONG, "Coarsen: the input mesh is invalid: %s", why);
  inv0            = r->inv;
  pp.flip         = PETSC_TRUE;
  pp.halfedge     = PETSC_TRUE;
  pp.cos_dihedral = PetscCosReal(30 * PETSC_PI / 180);
  pp.weed_area    = 0;
  pp.cos_fold     = 0.5;
  pp.min_angle    = 20 * PETSC_PI / 180;
  PetscInt pass;
  for (pass = 0; pass < 400 && r->nv > c->target; pass++) {
    Move     *mv;
    PetscInt  n = 0, applied = 0, refused = 0, rt, rg;
    PetscReal h, amean;
    RMMeans(r, &h, &amean);
    pp.collapse = fac * h;
    pp.split    = 2.5 * h;
    PetscCall(RMPlanCollapses(r, &pp, &mv, &n, &rt, &rg));
    n = PetscMin(n, r->nv - c->target); /* the shortest first: the plan is sorted by length */
    PetscCall(RMApplyBatch(r, &inv0, mv, n, &applied, &refused));
    PetscCall(PetscFree(mv));
    pf          = pp;
    pf.split    = 0;
    pf.collapse = 0;
    PetscCall(RMFlipAll(r, &pf, &inv0, 1, &st)); /* one pass a batch: the next batch flips again */
    {
      /* and tangential smoothing: a collapsed mesh's corners near the 20-degree bound stop the next
         collapses (Schwarz P level 5's 6,143 stopped at 4,509 without) */
      PetscReal dmax, drms;
      PetscInt  nmoved;
      PetscCall(RMSmooth(r, 1, 0.5, pp.cos_fold, &dmax, &drms, &nmoved));
    }
    if (!applied) {
      fac *= 1.25;
      if (fac > 4) break; /* nothing more can go: the coarse mesh stays above the target */
    }
  }
  PetscCall(PetscInfo(NULL, "coarsened to %" PetscInt_FMT " vertices in %" PetscInt_FMT " batches\n", r->nv, pass));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshCoarsen(ErmMesh m, PetscInt target, ErmMesh *coarse, PetscInt **parent)
{
  RM            r;
  PetscLogEvent ev;

  PetscFunctionBeginUser;
  PetscCall(ErmLogEventGet("ErmMeshCoarsen", &ev));
  PetscCall(PetscLogEventBegin(ev, 0, 0, 0, 0));
  PetscCall(RMCheckLayout(m));
  PetscCall(RMFromMesh(m, &r));
  r.tracked = PETSC_TRUE;
  PetscCall(PetscMalloc1(r.cv + 1, &r.id));
  for (PetscInt v = 0; v < r.nv; v++) r.id[v] = v;
  {
    CoarsenCtx     c    = {&r, target};
    PetscErrorCode ierr = ErmMeshRunLocal(m, CoarsenLocal, &c);
    if (ierr) PetscCall(RMDestroy(&r));
    PetscCall(ierr);
  }
  PetscCall(PetscMalloc1(r.nv + 1, parent));
  for (PetscInt v = 0; v < r.nv; v++) {
    PetscCheck(r.id[v] >= 0 && r.id[v] < m->nv, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Coarsen: coarse vertex %" PetscInt_FMT " has no parent", v);
    (*parent)[v] = r.id[v];
  }
  PetscCall(RMToMesh(&r, m, coarse));
  PetscCall(RMDestroy(&r));
  PetscCall(PetscLogEventEnd(ev, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The vertex adjacency from the faces (CSR; each edge from both of its faces, once on a free
   edge). A displacement needs no lattice offsets. */
static PetscErrorCode ErmMeshAdjacency(ErmMesh m, PetscInt **start, PetscInt **adj)
{
  PetscInt *fill;

  PetscFunctionBeginUser;
  PetscCall(PetscCalloc1(m->nv + 1, start));
  for (PetscInt h = 0; h < 3 * m->nf; h++) (*start)[m->fv[h] + 1] += 2;
  for (PetscInt v = 0; v < m->nv; v++) (*start)[v + 1] += (*start)[v];
  PetscCall(PetscMalloc1((*start)[m->nv] + 1, adj));
  PetscCall(PetscMalloc1(m->nv + 1, &fill));
  for (PetscInt v = 0; v < m->nv; v++) fill[v] = (*start)[v];
  for (PetscInt f = 0; f < m->nf; f++)
    for (int k = 0; k < 3; k++) {
      const PetscInt a = m->fv[3 * f + k], b = m->fv[3 * f + (k + 1) % 3];
      (*adj)[fill[a]++] = b;
      (*adj)[fill[b]++] = a;
    }
  PetscCall(PetscFree(fill));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshProlongDisplacement(ErmMesh fine, PetscInt nc, const PetscInt parent[], const PetscReal dc[], PetscReal df[])
{
  const PetscInt nv = fine->nv;
  PetscInt      *start, *adj, *queue, nq = 0;
  uint8_t       *known;
  PetscReal      dmax = 0;

  PetscFunctionBeginUser;
  PetscCall(RMCheckLayout(fine));
  PetscCall(ErmMeshAdjacency(fine, &start, &adj));
  PetscCall(PetscCalloc1(nv + 1, &known));
  PetscCall(PetscMalloc1(nv + 1, &queue));
  for (PetscInt i = 0; i < 3 * nv; i++) df[i] = 0;
  for (PetscInt i = 0; i < nc; i++) {
    const PetscInt v = parent[i];
    PetscCheck(v >= 0 && v < nv && !known[v], PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE, "Prolong: parent %" PetscInt_FMT " of coarse vertex %" PetscInt_FMT " is not a distinct fine vertex", v, i);
    known[v] = 2;
    for (int d = 0; d < 3; d++) {
      df[3 * v + d] = dc[3 * i + d];
      dmax          = PetscMax(dmax, PetscAbsReal(dc[3 * i + d]));
    }
    queue[nq++] = v;
  }
  /* a first guess by breadth-first search: a vertex takes the mean of its neighbours reached before */
  for (PetscInt q = 0; q < nq; q++) {
    const PetscInt v = queue[q];
    for (PetscInt j = start[v]; j < start[v + 1]; j++) {
      const PetscInt u = adj[j];
      PetscReal      s[3] = {0, 0, 0};
      PetscInt       k    = 0;
      if (known[u]) continue;
      for (PetscInt l = start[u]; l < start[u + 1]; l++)
        if (known[adj[l]]) {
          for (int d = 0; d < 3; d++) s[d] += df[3 * adj[l] + d];
          k++;
        }
      for (int d = 0; d < 3; d++) df[3 * u + d] = s[d] / k;
      known[u]    = 1;
      queue[nq++] = u;
    }
  }
  /* Gauss-Seidel on the free vertices to 1e-12 of the largest coarse displacement */
  for (PetscInt it = 0; it < 500 && dmax > 0; it++) {
    PetscReal change = 0;
    for (PetscInt v = 0; v < nv; v++) {
      PetscReal s[3] = {0, 0, 0};
      PetscInt  k    = start[v + 1] - start[v];
      if (known[v] != 1 || !k) continue;
      for (PetscInt j = start[v]; j < start[v + 1]; j++)
        for (int d = 0; d < 3; d++) s[d] += df[3 * adj[j] + d];
      for (int d = 0; d < 3; d++) {
        change        = PetscMax(change, PetscAbsReal(s[d] / k - df[3 * v + d]));
        df[3 * v + d] = s[d] / k;
      }
    }
    if (change <= 1e-12 * dmax) break;
  }
  PetscCall(ErmFreeArrays(&start, &adj, &known, &queue, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}


/* Moller-Trumbore: the ray p + t n through triangle (a, b, c) at barycentric (1 - u - w, u, w). */
static PetscBool RayHits(const PetscReal p[3], const PetscReal n[3], const PetscReal a[3], const PetscReal b[3], const PetscReal c[3], PetscReal *t, PetscReal *u, PetscReal *w)
{
  PetscReal e1[3], e2[3], s[3], q[3], pv[3], det;
  for (int d = 0; d < 3; d++) {
    e1[d] = b[d] - a[d];
    e2[d] = c[d] - a[d];
    s[d]  = p[d] - a[d];
  }
  erm_kern_cross(n, e2, pv);
  det = erm_kern_dot(e1, pv);
  if (PetscAbsReal(det) < 1e-300) return PETSC_FALSE;
  *u = erm_kern_dot(s, pv) / det;
  if (*u < -1e-12 || *u > 1 + 1e-12) return PETSC_FALSE;
  erm_kern_cross(s, e1, q);
  *w = erm_kern_dot(n, q) / det;
  if (*w < -1e-12 || *u + *w > 1 + 1e-12) return PETSC_FALSE;
  *t = erm_kern_dot(e2, q) / det;
  return PETSC_TRUE;
}

PetscErrorCode ErmMeshProlongMap(ErmMesh fine, PetscInt nc, const PetscInt parent[], ErmMesh coarse, const PetscReal xc[], const PetscReal dc[], PetscReal reach, PetscInt smooth, PetscReal xf[], PetscInt *nmapped)
{
  const PetscInt   nv = fine->nv;
  const PetscReal *x;
  PetscInt        *start, *adj, *src, *queue, nq = 0, *cstart, *cfaces, *fill, *seen;
  PetscReal       *n;
  PetscLogEvent    ev;

  PetscFunctionBeginUser;
  PetscCall(ErmLogEventGet("ErmMeshProlongMap", &ev));
  PetscCall(PetscLogEventBegin(ev, 0, 0, 0, 0));
  PetscCall(RMCheckLayout(fine));
  *nmapped = 0;
  PetscCall(ErmMeshGetLocalCoordinates(fine, &x));
  PetscCall(ErmMeshAdjacency(fine, &start, &adj));
  /* each fine vertex searches near the coarse vertex of the parent nearest it in the graph */
  PetscCall(PetscMalloc2(nv + 1, &src, nv + 1, &queue));
  for (PetscInt v = 0; v < nv; v++) src[v] = -1;
  for (PetscInt i = 0; i < nc; i++) {
    src[parent[i]] = i;
    queue[nq++]    = parent[i];
  }
  for (PetscInt q = 0; q < nq; q++)
    for (PetscInt j = start[queue[q]]; j < start[queue[q] + 1]; j++)
      if (src[adj[j]] < 0) {
        src[adj[j]] = src[queue[q]];
        queue[nq++] = adj[j];
      }
  /* the fine mesh's area-weighted vertex normals */
  PetscCall(PetscCalloc1(3 * nv + 1, &n));
  for (PetscInt f = 0; f < fine->nf; f++) {
    PetscReal p[3][3], c[3];
    for (int k = 0; k < 3; k++)
      for (int d = 0; d < 3; d++) p[k][d] = x[3 * fine->fv[3 * f + k] + d] + fine->L[d] * fine->foff[9 * f + 3 * k + d];
    TriNormal(p[0], p[1], p[2], c);
    for (int k = 0; k < 3; k++)
      for (int d = 0; d < 3; d++) n[3 * fine->fv[3 * f + k] + d] += c[d];
  }
  /* smoothed over a few rings: a crease's normals turn within a row of faces, and their rays
     crossed before the coarse surface that cuts the crease off (degenerate faces) */
  {
    PetscReal *m;
    PetscCall(PetscMalloc1(3 * nv + 1, &m));
    for (PetscInt v = 0; v < nv; v++) {
      const PetscReal l = Norm(&n[3 * v]);
      for (int d = 0; d < 3 && l > 0; d++) n[3 * v + d] /= l;
    }
    for (PetscInt it = 0; it < smooth; it++) {
      for (PetscInt v = 0; v < nv; v++) {
        PetscReal l;
        for (int d = 0; d < 3; d++) m[3 * v + d] = n[3 * v + d];
        for (PetscInt j = start[v]; j < start[v + 1]; j++)
          for (int d = 0; d < 3; d++) m[3 * v + d] += n[3 * adj[j] + d];
        l = Norm(&m[3 * v]);
        for (int d = 0; d < 3 && l > 0; d++) m[3 * v + d] /= l;
      }
      PetscCall(PetscArraycpy(n, m, 3 * nv));
    }
    PetscCall(PetscFree(m));
  }
  /* the coarse faces of each coarse vertex */
  PetscCall(PetscCalloc1(coarse->nv + 1, &cstart));
  for (PetscInt h = 0; h < 3 * coarse->nf; h++) cstart[coarse->fv[h] + 1]++;
  for (PetscInt v = 0; v < coarse->nv; v++) cstart[v + 1] += cstart[v];
  PetscCall(PetscMalloc2(cstart[coarse->nv] + 1, &cfaces, coarse->nv + 1, &fill));
  for (PetscInt v = 0; v < coarse->nv; v++) fill[v] = cstart[v];
  for (PetscInt h = 0; h < 3 * coarse->nf; h++) cfaces[fill[coarse->fv[h]]++] = h / 3;
  PetscCall(PetscMalloc1(coarse->nf + 1, &seen)); /* the last fine vertex that tried each coarse face: a face is in many rings */
  for (PetscInt g = 0; g < coarse->nf; g++) seen[g] = -1;
  for (PetscInt v = 0; v < nv; v++) {
    PetscReal nn = Norm(&n[3 * v]), nu[3], tbest = PETSC_MAX_REAL, ybest[3] = {0, 0, 0};
    PetscInt  c = src[v];
    if (c < 0 || !(nn > 0) || (fine->vflags[v] & (ERM_VERTEX_FIXED | ERM_VERTEX_EDGE))) continue;
    for (int d = 0; d < 3; d++) nu[d] = n[3 * v + d] / nn;
    /* the faces around the coarse vertices of the faces around c: its two rings */
    for (PetscInt i = cstart[c]; i < cstart[c + 1]; i++)
      for (int k = 0; k < 3; k++) {
        const PetscInt u = coarse->fv[3 * cfaces[i] + k];
        for (PetscInt l = cstart[u]; l < cstart[u + 1]; l++) {
          const PetscInt g = cfaces[l];
          PetscReal      p[3][3], y[3][3], t, bu, bw;
          if (seen[g] == v) continue;
          seen[g] = v;
          for (int kk = 0; kk < 3; kk++)
            for (int d = 0; d < 3; d++) {
              const PetscInt cv = coarse->fv[3 * g + kk];
              p[kk][d]          = xc[3 * cv + d] + coarse->L[d] * coarse->foff[9 * g + 3 * kk + d];
              y[kk][d]          = p[kk][d] + dc[3 * cv + d];
            }
          for (int d = 0; d < 3; d++)
            if (coarse->periodic[d] && coarse->L[d] > 0) {
              /* the face's image nearest the fine vertex */
              const PetscReal s = coarse->L[d] * PetscFloorReal((x[3 * v + d] - (p[0][d] + p[1][d] + p[2][d]) / 3) / coarse->L[d] + 0.5);
              for (int kk = 0; kk < 3; kk++) {
                p[kk][d] += s;
                y[kk][d] += s;
              }
            }
          if (RayHits(&x[3 * v], nu, p[0], p[1], p[2], &t, &bu, &bw) && PetscAbsReal(t) < PetscAbsReal(tbest)) {
            tbest = t;
            for (int d = 0; d < 3; d++) ybest[d] = (1 - bu - bw) * y[0][d] + bu * y[1][d] + bw * y[2][d];
          }
        }
      }
    if (PetscAbsReal(tbest) <= reach) {
      for (int d = 0; d < 3; d++) xf[3 * v + d] = ybest[d];
      (*nmapped)++;
    }
  }
  PetscCall(ErmMeshRestoreLocalCoordinates(fine, &x));
  PetscCall(ErmFreeArrays(&start, &adj, &n, &cstart, &seen, NULL));
  PetscCall(PetscFree2(src, queue));
  PetscCall(PetscFree2(cfaces, fill));
  PetscCall(PetscLogEventEnd(ev, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}
