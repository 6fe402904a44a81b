/* Hessian assembly through preassembled block rows (include/ermorph/private/hessasm.h).

   The terms add dense blocks over a few vertices (a face, a vertex star, a segment). Sent to
   PETSc one block at a time (MatSetValuesBlockedLocal), each 3 x 3 block is mapped local-to-global
   and searched for in its row of the matrix, and an AIJ matrix searches once per scalar row.
   Here the local block-CSR pattern (the cliques the topology gives: every local face, the star of
   every owned interior sheet vertex, every segment) is built once, with the position of every
   block of every face and star in it. A serial AIJ matrix whose pattern is exactly this one (set
   with zeros at its first assembly) has the block rows' layout in its value array, and the terms
   add straight into the matrix, each block row zeroed at its first value when every term adds
   through here (no MatZeroEntries pass). Faces and stars are symmetric: their upper block
   triangle is added with its transposes. Otherwise they add into a buffer of the same layout that
   ErmHessAsmEnd sends to the matrix, one sorted MatSetValuesBlocked call per row. A block outside
   the pattern (a dynamic coupling) goes to the matrix directly, so the result never depends on
   the pattern being complete. */
#include <ermorph/private/hessasm.h>

struct _n_ErmHessAsm {
  PetscInt   nrow, nblk; /* local vertices (owned, then ghosts); blocks in the pattern */
  PetscInt  *rp;         /* nrow + 1 */
  PetscInt  *cl, *cg;    /* per block: local and global column vertex, rows sorted by global column */
  PetscInt  *rg;         /* per row: global vertex */
  PetscReal *buf;        /* row v: a 3 x 3 nb(v) row-major array at 9 rp[v] (MatSetValuesBlocked's layout); made when needed */
  PetscReal *val;        /* where the terms add: buf, or the AIJ array of the matrix */
  PetscBool *touched;    /* per row: received values in the current assembly */
  PetscInt   nowned;
  PetscInt  *fpos;       /* per local face, 9 block positions (9 rp[v] + 3 b) of (corner k, corner l) */
  PetscInt  *spos, *soff; /* per owned vertex, the n^2 block positions of its star (soff: nv_owned + 1) */
  /* a serial AIJ matrix whose assembled pattern is exactly this one takes the values in place */
  PetscInt64       direct_id;
  PetscObjectState direct_nz;
  PetscBool        direct; /* in the current assembly */
  PetscBool        lazy;   /* direct, and each row zeroed at its first values */
  PetscInt         nfallback; /* blocks sent directly in the current assembly */
};

static PetscErrorCode ErmHessAsmAddClique(PetscInt n, const PetscInt v[], PetscInt *cnt, PetscInt **rows, PetscInt pass)
{
  PetscFunctionBeginUser;
  for (PetscInt a = 0; a < n; a++)
    for (PetscInt b = 0; b < n; b++) {
      if (pass) rows[v[a]][cnt[v[a]]] = v[b];
      cnt[v[a]]++;
    }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Every clique of the couplings in `which`, in two passes: count (pass 0), then fill (pass 1).
   These are within the matrix's preallocation (ErmEnergyCreateHessianMatrix), so the zero blocks
   of a flushed row never add nonzeros. */
static PetscErrorCode ErmHessAsmCliques(ErmMesh m, PetscInt which, PetscInt *cnt, PetscInt **rows, PetscInt pass)
{
  PetscInt ring[ERM_HESSASM_MAX_STAR], star[ERM_HESSASM_MAX_STAR + 1];

  PetscFunctionBeginUser;
  if (which & (ERM_COUPLING_FACE | ERM_COUPLING_STAR))
    for (PetscInt f = 0; f < m->nf; f++) PetscCall(ErmHessAsmAddClique(3, &m->fv[3 * f], cnt, rows, pass));
  if (which & ERM_COUPLING_SEGMENT)
    for (PetscInt s = 0; s < m->ns; s++) PetscCall(ErmHessAsmAddClique(2, &m->sv[2 * s], cnt, rows, pass));
  for (PetscInt v = 0; v < m->nv_owned && (which & ERM_COUPLING_STAR); v++) {
    PetscInt d;
    if (!(m->vflags[v] & ERM_VERTEX_SHEET) || (m->vflags[v] & ERM_VERTEX_EDGE)) continue;
    d = ErmMeshVertexRing(m, v, ring, ERM_HESSASM_MAX_STAR);
    if (d >= ERM_HESSASM_MAX_STAR) continue; /* such a star goes through the fallback */
    star[0] = v;
    for (PetscInt j = 0; j < d; j++) star[j + 1] = ring[j];
    PetscCall(ErmHessAsmAddClique(d + 1, star, cnt, rows, pass));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The position of block (v, u) in the pattern, -1 if absent. */
static PetscInt ErmHessAsmFind(ErmHessAsm a, PetscInt v, PetscInt u)
{
  for (PetscInt b = a->rp[v]; b < a->rp[v + 1]; b++)
    if (a->cl[b] == u) return 9 * a->rp[v] + 3 * (b - a->rp[v]);
  return -1;
}

/* The block positions of every face and every owned star, once per topology. */
static PetscErrorCode ErmHessAsmPositions(ErmHessAsm a, ErmMesh m, PetscInt which)
{
  PetscInt ring[ERM_HESSASM_MAX_STAR], star[ERM_HESSASM_MAX_STAR + 1];

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(9 * m->nf + 1, &a->fpos));
  PetscCall(PetscCalloc1(m->nv_owned + 1, &a->soff));
  for (PetscInt f = 0; f < m->nf; f++)
    for (int k = 0; k < 3; k++)
      for (int l = 0; l < 3; l++) a->fpos[9 * f + 3 * k + l] = (which & (ERM_COUPLING_FACE | ERM_COUPLING_STAR)) ? ErmHessAsmFind(a, m->fv[3 * f + k], m->fv[3 * f + l]) : -1;
  for (int pass = 0; pass < 2; pass++) {
    if (pass) PetscCall(PetscMalloc1(a->soff[m->nv_owned] + 1, &a->spos));
    for (PetscInt v = 0; v < m->nv_owned; v++) {
      PetscInt d = -1;
      if ((which & ERM_COUPLING_STAR) && (m->vflags[v] & ERM_VERTEX_SHEET) && !(m->vflags[v] & ERM_VERTEX_EDGE)) d = ErmMeshVertexRing(m, v, ring, ERM_HESSASM_MAX_STAR);
      if (d < 0 || d >= ERM_HESSASM_MAX_STAR) d = -1;
      if (!pass) {
        a->soff[v + 1] = a->soff[v] + (d + 1) * (d + 1);
        continue;
      }
      star[0] = v;
      for (PetscInt j = 0; j < d; j++) star[j + 1] = ring[j];
      for (PetscInt i = 0; i <= d; i++)
        for (PetscInt j = 0; j <= d; j++) a->spos[a->soff[v] + i * (d + 1) + j] = ErmHessAsmFind(a, star[i], star[j]);
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmHessAsmCreate(ErmMesh m, PetscInt which, ErmHessAsm *out)
{
  ErmHessAsm      a;
  PetscInt       *cnt, **rows, *work, total = 0;
  const PetscInt *l2g;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&a));
  a->nrow      = m->nv;
  a->nowned    = m->nv_owned;
  a->direct_id = -1;
  PetscCall(PetscCalloc1(m->nv + 1, &cnt));
  PetscCall(PetscMalloc1(m->nv + 1, &rows));
  PetscCall(ErmHessAsmCliques(m, which, cnt, rows, 0));
  for (PetscInt v = 0; v < m->nv; v++) total += cnt[v] + 1; /* + the diagonal */
  PetscCall(PetscMalloc1(total + 1, &work));
  for (PetscInt v = 0, o = 0; v < m->nv; v++) {
    rows[v] = &work[o];
    o += cnt[v] + 1;
    cnt[v] = 0;
  }
  PetscCall(ErmHessAsmCliques(m, which, cnt, rows, 1));
  PetscCall(ISLocalToGlobalMappingGetBlockIndices(m->ltog, &l2g));
  PetscCall(PetscMalloc2(m->nv + 1, &a->rp, m->nv, &a->rg));
  a->rp[0] = 0;
  for (PetscInt v = 0; v < m->nv; v++) {
    PetscInt n   = cnt[v];
    rows[v][n++] = v;
    for (PetscInt i = 0; i < n; i++) rows[v][i] = l2g[rows[v][i]]; /* sort and dedupe in global numbers */
    PetscCall(PetscSortRemoveDupsInt(&n, rows[v]));
    cnt[v]       = n;
    a->rp[v + 1] = a->rp[v] + n;
    a->rg[v]     = l2g[v];
  }
  a->nblk = a->rp[m->nv];
  PetscCall(PetscMalloc3(a->nblk, &a->cl, a->nblk, &a->cg, m->nv, &a->touched));
  {
    /* global -> local for the local vertices: ghosts are few, so a sorted table of (global, local) */
    PetscInt *gs, *ls;
    PetscCall(PetscMalloc2(m->nv, &gs, m->nv, &ls));
    for (PetscInt v = 0; v < m->nv; v++) gs[v] = l2g[v], ls[v] = v;
    PetscCall(PetscSortIntWithArray(m->nv, gs, ls));
    for (PetscInt v = 0; v < m->nv; v++)
      for (PetscInt i = 0; i < cnt[v]; i++) {
        PetscInt loc;
        PetscCall(PetscFindInt(rows[v][i], m->nv, gs, &loc));
        PetscCheck(loc >= 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Hessian pattern: global vertex %" PetscInt_FMT " is not local", rows[v][i]);
        a->cg[a->rp[v] + i] = rows[v][i];
        a->cl[a->rp[v] + i] = ls[loc];
      }
    PetscCall(PetscFree2(gs, ls));
  }
  PetscCall(ISLocalToGlobalMappingRestoreBlockIndices(m->ltog, &l2g));
  PetscCall(ErmFreeArrays(&work, &rows, &cnt, NULL));
  PetscCall(ErmHessAsmPositions(a, m, which));
  PetscCall(PetscInfo(NULL, "Hessian assembly pattern: %" PetscInt_FMT " local rows, %" PetscInt_FMT " 3x3 blocks\n", a->nrow, a->nblk));
  *out = a;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmHessAsmDestroy(ErmHessAsm *a)
{
  PetscFunctionBeginUser;
  if (!a || !*a) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscFree2((*a)->rp, (*a)->rg));
  PetscCall(PetscFree3((*a)->cl, (*a)->cg, (*a)->touched));
  PetscCall(ErmFreeArrays(&(*a)->buf, &(*a)->fpos, &(*a)->spos, &(*a)->soff, NULL));
  PetscCall(PetscFree(*a));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Block row v's values (3 scalar rows of 3 nb(v), consecutive in the AIJ array too), marked as
   received; a lazy direct assembly zeroes a row at its first contribution, while it is in cache (no
   MatZeroEntries pass over the whole matrix). */
static inline PetscReal *ErmHessAsmRow(ErmHessAsm a, PetscInt v)
{
  PetscReal *row = &a->val[9 * a->rp[v]];
  if (!a->touched[v]) {
    a->touched[v] = PETSC_TRUE;
    if (a->lazy) (void)PetscArrayzero(row, 9 * (a->rp[v + 1] - a->rp[v]));
  }
  return row;
}

PetscErrorCode ErmHessAsmAdd(ErmHessAsm a, Mat H, PetscInt n, const PetscInt verts[], const PetscReal vals[])
{
  const PetscInt N = 3 * n;

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < n; i++) {
    const PetscInt  v = verts[i], r0 = a->rp[v], nb = a->rp[v + 1] - r0, ld = 3 * nb;
    const PetscInt *cl  = &a->cl[r0];
    PetscReal      *row = ErmHessAsmRow(a, v);
    for (PetscInt j = 0; j < n; j++) {
      const PetscInt   u   = verts[j];
      const PetscReal *blk = &vals[3 * i * N + 3 * j];
      PetscInt         b   = 0;
      while (b < nb && cl[b] != u) b++;
      if (b == nb) { /* outside the pattern */
        PetscReal tmp[9];
        for (int r = 0; r < 3; r++)
          for (int c = 0; c < 3; c++) tmp[3 * r + c] = blk[r * N + c];
        PetscCall(MatSetValuesBlockedLocal(H, 1, &v, 1, &u, tmp, ADD_VALUES));
        a->nfallback++;
        continue;
      }
      for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) row[r * ld + 3 * b + c] += blk[r * N + c];
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Add the 3n x 3n block vals at the n x n block positions pos (-1: outside the pattern). */
static inline PetscErrorCode ErmHessAsmAddAt(ErmHessAsm a, Mat H, PetscInt n, const PetscInt verts[], const PetscInt pos[], const PetscReal vals[])
{
  const PetscInt N = 3 * n;

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < n; i++) {
    const PetscInt v = verts[i], ld = 3 * (a->rp[v + 1] - a->rp[v]);
    (void)ErmHessAsmRow(a, v);
    for (PetscInt j = 0; j < n; j++) {
      const PetscReal *blk = &vals[3 * i * N + 3 * j];
      PetscReal       *dst = &a->val[pos[i * n + j]];
      if (pos[i * n + j] < 0) { /* not reached for the pattern's own cliques */
        PetscReal tmp[9];
        for (int r = 0; r < 3; r++)
          for (int c = 0; c < 3; c++) tmp[3 * r + c] = blk[r * N + c];
        PetscCall(MatSetValuesBlockedLocal(H, 1, &v, 1, &verts[j], tmp, ADD_VALUES));
        a->nfallback++;
        continue;
      }
      for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) dst[r * ld + c] += blk[r * N + c];
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

void ErmHessAsmMirror(PetscInt n, PetscInt ld, PetscReal vals[])
{
  const PetscInt N = 3 * n;

  for (PetscInt r = 0; r < N; r++)
    for (PetscInt c = 0; c < 3 * (r / 3); c++) vals[r * ld + c] = vals[c * ld + r];
  for (PetscInt r = 1; r < N && ld != N; r++) PetscCallAbort(PETSC_COMM_SELF, PetscArraymove(&vals[r * N], &vals[r * ld], N));
}

/* Block (i, j) (entry (r, c) at blk[r sr + c sc]) at p (row stride ldp) and, off the diagonal, its
   transpose at q (stride ldq). */
static inline void ErmHessAsmAddPair(PetscReal *restrict p, PetscInt ldp, PetscReal *restrict q, PetscInt ldq, const PetscReal *restrict blk, PetscInt sr, PetscInt sc, PetscBool diag)
{
  PetscReal b[9];

  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++) b[3 * r + c] = blk[r * sr + c * sc];
  for (int r = 0; r < 3; r++, p += ldp)
    for (int c = 0; c < 3; c++) p[c] += b[3 * r + c];
  if (diag) return;
  for (int c = 0; c < 3; c++, q += ldq)
    for (int r = 0; r < 3; r++) q[r] += b[3 * r + c];
}

PetscErrorCode ErmHessAsmAddFace(ErmHessAsm a, Mat H, ErmMesh m, PetscInt f, PetscInt stride, const PetscReal vals[])
{
  const PetscInt *fv = &m->fv[3 * f], *pos = &a->fpos[9 * f];
  PetscInt        ld[3];

  PetscFunctionBeginUser;
  if (pos[0] < 0) { /* the pattern has no face cliques (ErmHessAsmPositions: then none is found) */
    PetscReal T[81];
    for (int e = 0; e < 81; e++) T[e] = vals[e * stride];
    ErmHessAsmMirror(3, 9, T);
    PetscCall(ErmHessAsmAddAt(a, H, 3, fv, pos, T));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  for (int k = 0; k < 3; k++) {
    (void)ErmHessAsmRow(a, fv[k]);
    ld[k] = 3 * (a->rp[fv[k] + 1] - a->rp[fv[k]]);
  }
  for (int k = 0; k < 3; k++)
    for (int l = k; l < 3; l++) ErmHessAsmAddPair(&a->val[pos[3 * k + l]], ld[k], &a->val[pos[3 * l + k]], ld[l], &vals[(27 * k + 3 * l) * stride], 9 * stride, stride, k == l ? PETSC_TRUE : PETSC_FALSE);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmHessAsmAddStar(ErmHessAsm a, Mat H, PetscInt n, const PetscInt star[], PetscInt lv, PetscReal vals[])
{
  const PetscInt  v = star[0];
  const PetscInt *pos;
  PetscInt        ld[ERM_HESSASM_MAX_STAR + 1];

  PetscFunctionBeginUser;
  if (v >= a->nowned || a->soff[v + 1] - a->soff[v] != n * n) {
    ErmHessAsmMirror(n, lv, vals);
    PetscCall(ErmHessAsmAdd(a, H, n, star, vals));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  /* the star's own clique is in the pattern: every position exists; each value is added once, the
     lower blocks as the transposes of the upper (the same bits: the block is exactly symmetric) */
  pos = &a->spos[a->soff[v]];
  for (PetscInt i = 0; i < n; i++) {
    (void)ErmHessAsmRow(a, star[i]);
    ld[i] = 3 * (a->rp[star[i] + 1] - a->rp[star[i]]);
  }
  for (PetscInt i = 0; i < n; i++)
    for (PetscInt j = i; j < n; j++) ErmHessAsmAddPair(&a->val[pos[i * n + j]], ld[i], &a->val[pos[j * n + i]], ld[j], &vals[3 * i * lv + 3 * j], lv, 1, i == j ? PETSC_TRUE : PETSC_FALSE);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* H is a SeqAIJ matrix whose rows are exactly the pattern's, in the same order (as after an
   assembly from this pattern with nothing outside it). */
static PetscErrorCode ErmHessAsmMatchesAIJ(ErmHessAsm a, Mat H, PetscBool *match)
{
  PetscBool       aij, done;
  PetscInt        n;
  const PetscInt *ia, *ja;

  PetscFunctionBeginUser;
  *match = PETSC_FALSE;
  PetscCall(PetscObjectTypeCompare((PetscObject)H, MATSEQAIJ, &aij));
  if (!aij || a->nowned != a->nrow) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(MatGetRowIJ(H, 0, PETSC_FALSE, PETSC_FALSE, &n, &ia, &ja, &done));
  if (done && n == 3 * a->nrow) {
    PetscBool ok = PETSC_TRUE;
    for (PetscInt v = 0; v < a->nrow && ok; v++) {
      const PetscInt r0 = a->rp[v], nb = a->rp[v + 1] - r0;
      for (int r = 0; r < 3 && ok; r++) {
        const PetscInt row = 3 * v + r;
        if (ia[row + 1] - ia[row] != 3 * nb) ok = PETSC_FALSE;
        for (PetscInt b = 0; b < nb && ok; b++)
          for (int c = 0; c < 3; c++)
            if (ja[ia[row] + 3 * b + c] != 3 * a->cg[r0 + b] + c) ok = PETSC_FALSE;
      }
    }
    *match = ok;
  }
  PetscCall(MatRestoreRowIJ(H, 0, PETSC_FALSE, PETSC_FALSE, &n, &ia, &ja, &done));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Give a serial AIJ matrix that holds no values yet this pattern: zero rows, one
   MatSetValuesBlocked per row into the preallocation (a CSR copy, MatSeqAIJSetPreallocationCSR,
   costs the same and a temporary of the matrix's column indices on top of the peak memory). */
static PetscErrorCode ErmHessAsmSetPattern(ErmHessAsm a, Mat H)
{
  PetscReal *zero;
  PetscInt   nbmax = 0;

  PetscFunctionBeginUser;
  for (PetscInt v = 0; v < a->nrow; v++) nbmax = PetscMax(nbmax, a->rp[v + 1] - a->rp[v]);
  PetscCall(PetscCalloc1(9 * nbmax + 1, &zero));
  for (PetscInt v = 0; v < a->nrow; v++) PetscCall(MatSetValuesBlocked(H, 1, &a->rg[v], a->rp[v + 1] - a->rp[v], &a->cg[a->rp[v]], zero, INSERT_VALUES));
  PetscCall(PetscFree(zero));
  PetscCall(MatAssemblyBegin(H, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(H, MAT_FINAL_ASSEMBLY));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmHessAsmBegin(ErmHessAsm a, Mat H, PetscBool topological, PetscBool lazy)
{
  PetscInt64       id;
  PetscObjectState nz;
  PetscBool        assembled, aij;

  PetscFunctionBeginUser;
  PetscCall(PetscObjectGetId((PetscObject)H, &id));
  PetscCall(MatAssembled(H, &assembled));
  PetscCall(PetscObjectTypeCompare((PetscObject)H, MATSEQAIJ, &aij));
  if (topological && aij && !assembled && a->nowned == a->nrow) {
    PetscBool identity = PETSC_TRUE; /* local vertex v is matrix block row v */
    for (PetscInt v = 0; v < a->nrow && identity; v++) identity = a->rg[v] == v ? PETSC_TRUE : PETSC_FALSE;
    if (identity) PetscCall(ErmHessAsmSetPattern(a, H));
    assembled = identity;
  }
  PetscCall(MatGetNonzeroState(H, &nz));
  if (assembled && (id != a->direct_id || nz != a->direct_nz)) {
    PetscBool match;
    PetscCall(ErmHessAsmMatchesAIJ(a, H, &match));
    a->direct_id = match ? id : -1;
    a->direct_nz = nz;
  }
  a->direct    = (topological && id == a->direct_id && nz == a->direct_nz) ? PETSC_TRUE : PETSC_FALSE;
  a->nfallback = 0;
  PetscCall(PetscArrayzero(a->touched, a->nrow));
  a->lazy      = (a->direct && lazy) ? PETSC_TRUE : PETSC_FALSE;
  if (!a->lazy) PetscCall(MatZeroEntries(H));
  if (a->direct) {
    /* the AIJ rows of block row v are the three scalar rows of its 3 x 3 nb array */
    PetscCall(PetscFree(a->buf));
    PetscCall(MatSeqAIJGetArray(H, &a->val));
  } else {
    if (!a->buf) PetscCall(PetscMalloc1(9 * a->nblk + 1, &a->buf));
    PetscCall(PetscArrayzero(a->buf, 9 * a->nblk));
    a->val = a->buf;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmHessAsmEnd(ErmHessAsm a, Mat H)
{
  PetscFunctionBeginUser;
  if (a->direct) {
    for (PetscInt v = 0; v < a->nrow; v++) (void)ErmHessAsmRow(a, v); /* lazy: rows no term touched */
    PetscCall(MatSeqAIJRestoreArray(H, &a->val));
    a->val = NULL;
    PetscCheck(!a->nfallback, PETSC_COMM_SELF, PETSC_ERR_PLIB, "%" PetscInt_FMT " Hessian blocks outside the topological pattern in a direct assembly", a->nfallback);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  for (PetscInt v = 0; v < a->nrow; v++) {
    const PetscInt r0 = a->rp[v], nb = a->rp[v + 1] - r0;
    if (v >= a->nowned && !a->touched[v]) continue;
    PetscCall(MatSetValuesBlocked(H, 1, &a->rg[v], nb, &a->cg[r0], &a->buf[9 * r0], ADD_VALUES));
  }
  if (a->nfallback) PetscCall(PetscInfo(H, "%" PetscInt_FMT " Hessian blocks outside the topological pattern were added directly\n", a->nfallback));
  PetscFunctionReturn(PETSC_SUCCESS);
}
