/* ErmEnergy Hessian: the matrix preallocated from the built terms' couplings, its assembly, and the
   colored finite-difference Hessian for checking. */
#include <ermorph/private/energyimpl.h>
#include <ermorph/private/hessasm.h>

/* Mark the local vertices coupled to v by the coupling kinds in `which`. */
static void ErmMarkCoupled(ErmMesh m, PetscInt v, PetscInt which, const PetscInt *vs_off, const PetscInt *vs, PetscInt *mark, PetscInt stamp, PetscInt *list, PetscInt *n)
{
  PetscInt ring[256], nr, ring2[256], nr2;

#define ERM_MARK(u) \
  do { \
    if (mark[u] != stamp) { \
      mark[u]    = stamp; \
      list[(*n)++] = (u); \
    } \
  } while (0)
  ERM_MARK(v);
  if (which & (ERM_COUPLING_FACE | ERM_COUPLING_STAR)) {
    nr = ErmMeshVertexRing(m, v, ring, 256);
    for (PetscInt i = 0; i < nr; i++) ERM_MARK(ring[i]);
    if (which & ERM_COUPLING_STAR)
      for (PetscInt i = -1; i < nr; i++) {
        PetscInt k = i < 0 ? v : ring[i];
        if (m->vflags[k] & ERM_VERTEX_EDGE) continue;
        nr2 = ErmMeshVertexRing(m, k, ring2, 256);
        ERM_MARK(k);
        for (PetscInt j = 0; j < nr2; j++) ERM_MARK(ring2[j]);
      }
  }
  if (which & ERM_COUPLING_SEGMENT)
    for (PetscInt i = vs_off[v]; i < vs_off[v + 1]; i++) ERM_MARK(vs[i]);
#undef ERM_MARK
}

/* Dynamic couplings (ErmTermOps.pattern): the union of the built terms' cliques at the current
   coordinates as owned vertex -> coupled vertices in global numbers, CSR (xo, xv; duplicates
   allowed), and each term's pattern state in states[] (0 for terms without a pattern). A clique
   made on one rank may hold vertices owned by others (a self-avoidance contact across the
   partition): it is sent once to each such owner, which adds its rows. */
static PetscErrorCode ErmEnergyDynamicPattern(ErmEnergy e, PetscInt **xo, PetscInt **xv, PetscObjectState states[])
{
  ErmMesh          m  = e->mesh;
  const PetscInt   lo = m->vstart, hi = m->vstart + m->nv_owned;
  const PetscReal *x;
  PetscInt         ncl = 0, nent = 0, *coff, *cv, *cnt = NULL;

  PetscFunctionBeginUser;
  /* this rank's cliques, in one list */
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  for (int pass = 0; pass < 2; pass++) {
    if (pass == 1) {
      PetscCall(PetscMalloc2(ncl + 1, &coff, nent + 1, &cv));
      coff[0] = 0;
      ncl = nent = 0;
    }
    for (PetscInt i = 0; i < e->nterms; i++) {
      ErmTerm          t = e->terms[i];
      PetscInt         nc;
      const PetscInt  *off, *vs;
      PetscObjectState st;
      states[i] = 0;
      if (!t->built || !t->ops.pattern) continue;
      PetscCall(t->ops.pattern(t, m, x, &nc, &off, &vs, &st));
      states[i] = st;
      if (pass == 1) {
        PetscCall(PetscArraycpy(&cv[nent], &vs[off[0]], off[nc] - off[0]));
        for (PetscInt c = 0; c < nc; c++) coff[ncl + c + 1] = nent + off[c + 1] - off[0];
      }
      ncl += nc;
      nent += off[nc] - off[0];
    }
  }
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  if (m->distributed) {
    /* send each clique once to every other owner of one of its vertices: [size, vertices...] */
    PetscMPIInt     size, *scnt, *rcnt, *sdisp, *rdisp, *fill;
    const PetscInt *ranges;
    PetscInt       *sbuf, *rbuf, nr;
    PetscCallMPI(MPI_Comm_size(m->comm, &size));
    PetscCall(VecGetOwnershipRanges(m->X, &ranges)); /* 3 per vertex */
    PetscCall(PetscCalloc5(size, &scnt, size, &rcnt, size + 1, &sdisp, size + 1, &rdisp, size, &fill));
    for (int pass = 0; pass < 2; pass++) {
      for (PetscInt c = 0; c < ncl; c++) {
        PetscMPIInt owners[64];
        PetscInt    no = 0;
        for (PetscInt a = coff[c]; a < coff[c + 1]; a++) {
          const PetscInt u = cv[a];
          PetscMPIInt    q, l = 0, r = size;
          PetscBool      seen = PETSC_FALSE;
          if (u >= lo && u < hi) continue;
          while (r - l > 1) { /* owner: ranges[q] <= 3 u < ranges[q + 1] */
            q = (l + r) / 2;
            if (ranges[q] <= 3 * u) l = q;
            else r = q;
          }
          for (PetscInt k = 0; k < no && !seen; k++) seen = owners[k] == l ? PETSC_TRUE : PETSC_FALSE;
          if (seen) continue;
          PetscCheck(no < 64, PETSC_COMM_SELF, PETSC_ERR_PLIB, "a Hessian clique spans more than 64 ranks");
          owners[no++] = l;
          if (pass == 0) scnt[l] += (PetscMPIInt)(1 + coff[c + 1] - coff[c]);
          else {
            PetscInt *d = &sbuf[sdisp[l] + fill[l]];
            d[0]        = coff[c + 1] - coff[c];
            PetscCall(PetscArraycpy(&d[1], &cv[coff[c]], d[0]));
            fill[l] += (PetscMPIInt)(1 + d[0]);
          }
        }
      }
      if (pass == 0) {
        for (PetscMPIInt r = 0; r < size; r++) sdisp[r + 1] = sdisp[r] + scnt[r];
        PetscCall(PetscMalloc1(sdisp[size] + 1, &sbuf));
      }
    }
    PetscCallMPI(MPI_Alltoall(scnt, 1, MPI_INT, rcnt, 1, MPI_INT, m->comm));
    for (PetscMPIInt r = 0; r < size; r++) rdisp[r + 1] = rdisp[r] + rcnt[r];
    PetscCall(PetscMalloc1(rdisp[size] + 1, &rbuf));
    PetscCallMPI(MPI_Alltoallv(sbuf, scnt, sdisp, MPIU_INT, rbuf, rcnt, rdisp, MPIU_INT, m->comm));
    /* append the received cliques */
    nr = 0;
    for (PetscInt k = 0; k < rdisp[size]; k += 1 + rbuf[k]) nr++;
    {
      PetscInt *coff2, *cv2, n2 = ncl, e2 = nent;
      PetscCall(PetscMalloc2(ncl + nr + 1, &coff2, nent + rdisp[size] + 1, &cv2));
      PetscCall(PetscArraycpy(coff2, coff, ncl + 1));
      PetscCall(PetscArraycpy(cv2, cv, nent));
      for (PetscInt k = 0; k < rdisp[size]; k += 1 + rbuf[k]) {
        PetscCall(PetscArraycpy(&cv2[e2], &rbuf[k + 1], rbuf[k]));
        e2 += rbuf[k];
        coff2[++n2] = e2;
      }
      PetscCall(PetscFree2(coff, cv));
      coff = coff2;
      cv   = cv2;
      ncl  = n2;
      nent = e2;
    }
    PetscCall(PetscFree(sbuf));
    PetscCall(PetscFree(rbuf));
    PetscCall(PetscFree5(scnt, rcnt, sdisp, rdisp, fill));
  }
  /* owned rows */
  PetscCall(PetscCalloc1(m->nv_owned + 1, xo));
  for (int pass = 0; pass < 2; pass++) {
    if (pass == 1) {
      for (PetscInt v = 0; v < m->nv_owned; v++) (*xo)[v + 1] += (*xo)[v];
      PetscCall(PetscMalloc1((*xo)[m->nv_owned] + 1, xv));
      PetscCall(PetscCalloc1(m->nv_owned + 1, &cnt));
    }
    for (PetscInt c = 0; c < ncl; c++)
      for (PetscInt a = coff[c]; a < coff[c + 1]; a++) {
        const PetscInt u = cv[a];
        if (u < lo || u >= hi) continue;
        if (pass == 0) (*xo)[u - lo + 1] += coff[c + 1] - coff[c];
        else
          for (PetscInt b = coff[c]; b < coff[c + 1]; b++) (*xv)[(*xo)[u - lo] + cnt[u - lo]++] = cv[b];
      }
  }
  PetscCall(PetscFree(cnt));
  PetscCall(PetscFree2(coff, cv));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The pattern states a matrix was preallocated for, composed on it as "ErmPatternStates". */
static PetscErrorCode ErmHessianComposeStates(Mat H, PetscInt n, const PetscObjectState states[])
{
  PetscContainer    c;
  PetscObjectState *copy;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(n, &copy));
  PetscCall(PetscArraycpy(copy, states, n));
  PetscCall(PetscContainerCreate(PETSC_COMM_SELF, &c));
  PetscCall(PetscContainerSetPointer(c, copy));
  PetscCall(PetscContainerSetUserDestroy(c, PetscContainerUserDestroyDefault));
  PetscCall(PetscObjectCompose((PetscObject)H, "ErmPatternStates", (PetscObject)c));
  PetscCall(PetscContainerDestroy(&c));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmHessianRequireAIJ(Mat H, const char consumer[])
{
  PetscBool aij;
  MatType   type;

  PetscFunctionBeginUser;
  PetscCall(PetscObjectTypeCompareAny((PetscObject)H, &aij, MATAIJ, MATSEQAIJ, MATMPIAIJ, ""));
  PetscCall(MatGetType(H, &type));
  PetscCheck(aij, PetscObjectComm((PetscObject)H), PETSC_ERR_SUP, "-hessian_mat_type %s: %s forms B^T H B with MatPtAP, which PETSc 3.18 has only for aij (baij and sbaij serve -eval_hessian)", type, consumer);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyCreateHessianMatrix(ErmEnergy e, Mat *H)
{
  ErmMesh          m;
  PetscInt         which = 0, *dnnz, *onnz, *unnz, *mark, *list, *vs_off, *vs, n, *xo, *xv;
  const PetscInt  *l2g;
  PetscBool        sbaij;
  PetscObjectState *states;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergySetUp(e));
  m = e->mesh;
  PetscCall(PetscMalloc1(e->nterms, &states));
  for (PetscInt i = 0; i < e->nterms; i++)
    if (e->terms[i]->built) which |= e->terms[i]->coupling;
  PetscCall(ErmEnergyDynamicPattern(e, &xo, &xv, states));
  /* vertex -> segment neighbours, CSR */
  PetscCall(PetscCalloc1(m->nv + 1, &vs_off));
  PetscCall(PetscMalloc1(2 * m->ns + 1, &vs));
  for (PetscInt s = 0; s < m->ns; s++) {
    vs_off[m->sv[2 * s] + 1]++;
    vs_off[m->sv[2 * s + 1] + 1]++;
  }
  for (PetscInt v = 0; v < m->nv; v++) vs_off[v + 1] += vs_off[v];
  {
    PetscInt *fill;
    PetscCall(PetscCalloc1(m->nv, &fill));
    for (PetscInt s = 0; s < m->ns; s++) {
      PetscInt a = m->sv[2 * s], b = m->sv[2 * s + 1];
      vs[vs_off[a] + fill[a]++] = b;
      vs[vs_off[b] + fill[b]++] = a;
    }
    PetscCall(PetscFree(fill));
  }
  PetscCall(MatCreate(m->comm, H));
  PetscCall(MatSetSizes(*H, 3 * m->nv_owned, 3 * m->nv_owned, PETSC_DETERMINE, PETSC_DETERMINE));
  PetscCall(MatSetBlockSize(*H, 3));
  PetscCall(MatSetType(*H, MATAIJ));
  PetscCall(MatSetOptionsPrefix(*H, "hessian_"));
  PetscCall(MatSetFromOptions(*H));
  PetscCall(PetscObjectTypeCompareAny((PetscObject)*H, &sbaij, MATSBAIJ, MATSEQSBAIJ, MATMPISBAIJ, ""));
  PetscCall(ISLocalToGlobalMappingGetBlockIndices(m->ltog, &l2g));
  PetscCall(PetscMalloc5(m->nv_owned, &dnnz, m->nv_owned, &onnz, m->nv_owned, &unnz, m->nv, &mark, m->nv, &list));
  for (PetscInt v = 0; v < m->nv; v++) mark[v] = -1;
  for (PetscInt v = 0; v < m->nv_owned; v++) {
    const PetscInt gv = m->vstart + v, hi = m->vstart + m->nv_owned;
    n = 0;
    ErmMarkCoupled(m, v, which, vs_off, vs, mark, v, list, &n);
    dnnz[v] = onnz[v] = unnz[v] = 0;
    if (xo[v + 1] == xo[v]) { /* topology only: local numbers, owned first */
      for (PetscInt i = 0; i < n; i++) {
        if (list[i] < m->nv_owned) dnnz[v]++, unnz[v] += list[i] >= v;
        else onnz[v]++;
      }
    } else { /* with dynamic couplings, in global numbers */
      PetscInt *gl, ng = n + xo[v + 1] - xo[v];
      PetscCall(PetscMalloc1(ng, &gl));
      for (PetscInt i = 0; i < n; i++) gl[i] = l2g[list[i]];
      PetscCall(PetscArraycpy(&gl[n], &xv[xo[v]], xo[v + 1] - xo[v]));
      PetscCall(PetscSortRemoveDupsInt(&ng, gl));
      for (PetscInt i = 0; i < ng; i++) {
        if (gl[i] >= m->vstart && gl[i] < hi) dnnz[v]++, unnz[v] += gl[i] >= gv;
        else onnz[v]++;
      }
      PetscCall(PetscFree(gl));
    }
  }
  PetscCall(ISLocalToGlobalMappingRestoreBlockIndices(m->ltog, &l2g));
  /* sbaij stores the upper triangle: its off-diagonal count stays an upper bound */
  PetscCall(MatXAIJSetPreallocation(*H, 3, sbaij ? unnz : dnnz, onnz, sbaij ? unnz : NULL, sbaij ? onnz : NULL));
  if (sbaij) PetscCall(MatSetOption(*H, MAT_IGNORE_LOWER_TRIANGULAR, PETSC_TRUE));
  PetscCall(MatSetOption(*H, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_TRUE));
  PetscCall(MatSetLocalToGlobalMapping(*H, m->ltog, m->ltog));
  PetscCall(ErmHessianComposeStates(*H, e->nterms, states));
  PetscCall(PetscFree(states));
  PetscCall(PetscFree5(dnnz, onnz, unnz, mark, list));
  PetscCall(ErmFreeArrays(&xo, &xv, &vs_off, &vs, NULL));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The assembly that ErmMatAddBlocks adds into while ErmEnergyComputeHessian runs the terms
   (the terms' hessian ops receive only the Mat). */
static ErmHessAsm ErmHessAsmActive  = NULL;
static Mat        ErmHessAsmActiveH = NULL;

PetscErrorCode ErmMatAddBlocks(Mat H, PetscInt n, const PetscInt verts[], const PetscReal vals[])
{
  PetscFunctionBeginUser;
  if (ErmHessAsmActive && H == ErmHessAsmActiveH) PetscCall(ErmHessAsmAdd(ErmHessAsmActive, H, n, verts, vals));
  else PetscCall(MatSetValuesBlockedLocal(H, n, verts, n, verts, vals, ADD_VALUES));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMatAddFaceBlock(Mat H, ErmMesh m, PetscInt f, PetscInt stride, const PetscReal vals[])
{
  PetscFunctionBeginUser;
  if (ErmHessAsmActive && H == ErmHessAsmActiveH) PetscCall(ErmHessAsmAddFace(ErmHessAsmActive, H, m, f, stride, vals));
  else {
    PetscReal T[81];
    for (int e = 0; e < 81; e++) T[e] = vals[e * stride];
    ErmHessAsmMirror(3, 9, T);
    PetscCall(MatSetValuesBlockedLocal(H, 3, &m->fv[3 * f], 3, &m->fv[3 * f], T, ADD_VALUES));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMatAddStarBlock(Mat H, PetscInt n, const PetscInt star[], PetscInt ld, PetscReal vals[])
{
  PetscFunctionBeginUser;
  if (ErmHessAsmActive && H == ErmHessAsmActiveH) PetscCall(ErmHessAsmAddStar(ErmHessAsmActive, H, n, star, ld, vals));
  else {
    ErmHessAsmMirror(n, ld, vals);
    PetscCall(MatSetValuesBlockedLocal(H, n, star, n, star, vals, ADD_VALUES));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyComputeHessian(ErmEnergy e, Vec X, Mat H)
{
  ErmMesh          m;
  const PetscReal *x;
  PetscBool        topological = PETSC_TRUE; /* no term with couplings of its own (ops.pattern) */
  PetscBool        blocks      = PETSC_TRUE; /* every active term adds through ErmMatAdd*Block(s) */

  PetscFunctionBeginUser;
  PetscCall(ErmEnergySetUp(e));
  m = e->mesh;
  PetscCall(ErmMeshSetCoordinates(m, X));
  {
    /* Dynamic couplings (self-avoidance contacts) move with X. The rule: a matrix is
       preallocated for the contacts at the coordinates of ErmEnergyCreateHessianMatrix. When a
       term's pattern state differs now (or H was not made by ErmEnergyCreateHessianMatrix, e.g.
       MatDuplicate), new nonzeros are allowed (the values stay exact; insertion may malloc, which
       is slow) and -info says so; re-create the matrix, e.g. once per relax cycle, to get the
       preallocated speed back. */
    PetscContainer    c;
    PetscObjectState *made = NULL;
    const PetscReal  *x;
    PetscCall(PetscObjectQuery((PetscObject)H, "ErmPatternStates", (PetscObject *)&c));
    if (c) PetscCall(PetscContainerGetPointer(c, (void **)&made));
    PetscBool changed = PETSC_FALSE;
    PetscCall(ErmMeshGetLocalCoordinates(m, &x));
    for (PetscInt i = 0; i < e->nterms; i++) {
      ErmTerm          t = e->terms[i];
      PetscInt         nc;
      const PetscInt  *off, *vs;
      PetscObjectState st;
      if (!ErmEnergyActive(e, i) || !t->ops.pattern) continue;
      PetscCall(t->ops.pattern(t, m, x, &nc, &off, &vs, &st));
      if (!made || made[i] != st) {
        PetscCall(PetscInfo(H, "%s: couplings changed since the Hessian matrix was preallocated; allowing new nonzeros (re-create the matrix to restore preallocation)\n", t->name));
        changed = PETSC_TRUE;
      }
    }
    PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
    /* a contact on one rank may add entries to another rank's rows */
    PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &changed, 1, MPIU_BOOL, MPI_LOR, m->comm));
    if (changed) PetscCall(MatSetOption(H, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_FALSE));
  }
  for (PetscInt i = 0; i < e->nterms; i++)
    if (ErmEnergyActive(e, i)) {
      if (e->terms[i]->ops.pattern) topological = PETSC_FALSE;
      if (!e->terms[i]->hessian_blocks) blocks = PETSC_FALSE;
    }
  if (!e->hasm) {
    PetscInt which = 0;
    for (PetscInt i = 0; i < e->nterms; i++)
      if (e->terms[i]->built) which |= e->terms[i]->coupling;
    PetscCall(ErmHessAsmCreate(m, which, &e->hasm));
  }
  /* every owned row is flushed with its diagonal block, even for vertices no active term touches
     (factorisations and colourings need the diagonal); Begin zeroes H (a lazy direct assembly row by row) */
  PetscCall(ErmHessAsmBegin(e->hasm, H, topological, blocks));
  ErmHessAsmActive  = e->hasm;
  ErmHessAsmActiveH = H;
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  for (PetscInt i = 0; i < e->nterms; i++) {
    ErmTerm t = e->terms[i];
    if (!ErmEnergyActive(e, i)) continue;
    PetscCall(PetscLogEventBegin(t->event_hessian, 0, 0, 0, 0));
    PetscCall(t->ops.hessian(t, m, x, H));
    PetscCall(PetscLogEventEnd(t->event_hessian, 0, 0, 0, 0));
  }
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  ErmHessAsmActive  = NULL;
  ErmHessAsmActiveH = NULL;
  PetscCall(ErmHessAsmEnd(e->hasm, H));
  PetscCall(MatAssemblyBegin(H, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(H, MAT_FINAL_ASSEMBLY));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* MatFDColoring calls f(sctx, X, G, fctx); the context is the fctx given to SetFunction. */
static PetscErrorCode ErmEnergyFDGradient(void *unused, Vec X, Vec G, void *ctx)
{
  ErmEnergy e = (ErmEnergy)ctx;
  PetscReal E;

  PetscFunctionBeginUser;
  (void)unused;
  PetscCall(ErmEnergyComputeObjectiveGradient(e, X, &E, G));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmEnergyComputeHessianFD(ErmEnergy e, Vec X, Mat H)
{
  Vec           Xc;
  MatColoring   mc;
  ISColoring    iscoloring;
  MatFDColoring fd;

  PetscFunctionBeginUser;
  /* A checking tool, not a hot path: colour H's current pattern on every call. */
  PetscCall(ErmEnergyComputeHessian(e, X, H));
  PetscCall(MatColoringCreate(H, &mc));
  PetscCall(MatColoringSetDistance(mc, 2));
  PetscCall(MatColoringSetType(mc, MATCOLORINGSL));
  PetscCall(MatColoringApply(mc, &iscoloring));
  PetscCall(MatColoringDestroy(&mc));
  PetscCall(MatFDColoringCreate(H, iscoloring, &fd));
  PetscCall(MatFDColoringSetFunction(fd, (PetscErrorCode(*)(void))(void (*)(void))ErmEnergyFDGradient, e));
  PetscCall(MatFDColoringSetFromOptions(fd));
  PetscCall(MatFDColoringSetUp(H, iscoloring, fd));
  PetscCall(ISColoringDestroy(&iscoloring));
  PetscCall(VecDuplicate(X, &Xc));
  PetscCall(VecCopy(X, Xc)); /* the gradient calls move the mesh coordinates */
  PetscCall(MatFDColoringApply(H, fd, Xc, e));
  PetscCall(ErmMeshSetCoordinates(e->mesh, Xc));
  PetscCall(MatFDColoringDestroy(&fd));
  PetscCall(VecDestroy(&Xc));
  PetscFunctionReturn(PETSC_SUCCESS);
}
