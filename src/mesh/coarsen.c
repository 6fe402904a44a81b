/* Coarsening for the multilevel start of a fine input (src/relax/multilevel.c, docs/relax.md
   "Fine and imported starts"): half-edge collapses, shortest edges first, each leaving its kept end
   where it was, so every coarse vertex is a vertex of the input (its parent) at the same place.
   The remesher's checks apply (link condition with lattice offsets, no fold, no corner below
   20 degrees that was not there, no edge longer than 2.5 mean edge lengths, the invariants): a
   fixed vertex is never removed, a free edge collapses only along itself. Delaunay flips follow
   every batch. And the prolongation back: a displacement of the coarse vertices extended to the
   fine ones, harmonically (the graph Laplacian's mean over the neighbours), with the parents'
   values held. */
#include "remeshimpl.h"

typedef struct {
  RM      *r;
  PetscInt target;
} CoarsenCtx;

static PetscReal RMMeanEdge(const RM *r)
{
  PetscReal s = 0;
  PetscInt  n = 0;
  for (PetscInt h = 0; h < 3 * r->nf; h++) {
    PetscReal p[3], q[3];
    if (r->fv[h - h % 3] < 0 || (r->twin[h] >= 0 && r->twin[h] < h)) continue;
    RMCorner(r, h, NULL, p);
    RMCorner(r, ErmHalfedgeNext(h), NULL, q);
    s += Dist(p, q);
    n++;
  }
  return n ? s / n : 0;
}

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
  for (PetscInt pass = 0; pass < 400 && r->nv > c->target; pass++) {
    Move     *mv;
    PetscInt  n = 0, applied = 0, refused = 0, rt, rg;
    PetscReal h = RMMeanEdge(r);
    pp.collapse = fac * h;
    pp.split    = 2.5 * h;
    PetscCall(RMPlanCollapses(r, &pp, &mv, &n, &rt, &rg));
    n = PetscMin(n, r->nv - c->target); /* the shortest first: the plan is sorted by length */
    PetscCall(RMApplyBatch(r, &inv0, mv, n, &applied, &refused));
    PetscCall(PetscFree(mv));
    pf          = pp;
    pf.split    = 0;
    pf.collapse = 0;
    PetscCall(RMFlipAll(r, &pf, &inv0, 100, &st));
    if (!applied) {
      fac *= 1.25;
      if (fac > 4) break; /* nothing more can go: the coarse mesh stays above the target */
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshCoarsen(ErmMesh m, PetscInt target, ErmMesh *coarse, PetscInt **parent)
{
  RM r;

  PetscFunctionBeginUser;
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

