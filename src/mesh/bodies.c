/* Bodies (Surface Evolver `bodies`) and per-vertex tags (docs/mesh.md, "Bodies and wires").

   A body is a region bounded by sheets. On a manifold mesh the two sides of a connected surface
   are the same regions all over it, so each sheet vertex carries the body behind its faces (their
   normals point out of it) and the body in front; a face takes the bodies of its corners, which
   must agree. Body b's volume is sum_f s_bf V_f, s = +1 behind, -1 in front, V_f the torus volume
   (kernels/volume.h). So a body's volume is a signed sum of the interface volumes V_ab (the faces
   between bodies a and b): the constraints are dependent exactly when the rows of the body x
   interface sign matrix are, e.g. when bodies fill the cell (every interface has a body on each
   side, the rows sum to zero, and the volumes to the cell's). ErmMeshGetVolumeConstraints keeps a
   maximal independent set and checks that the implied volumes agree with their targets. */
#include <ermorph/private/meshimpl.h>
#include <ermorph/private/kernels/dense.h>

/* On a set-up mesh (a reader's, still undistributed) this is collective and validates at once. */
PetscErrorCode ErmMeshSetVertexTags(ErmMesh m, const ErmVertexTag tags[])
{
  PetscFunctionBeginUser;
  PetscCheck(!m->distributed, m->comm, PETSC_ERR_ARG_WRONGSTATE, "Vertex tags are set before ErmMeshDistribute");
  PetscCall(PetscFree(m->vtag));
  if (tags) {
    PetscCall(PetscMalloc1(m->nv + 1, &m->vtag));
    if (m->nv) PetscCall(PetscArraycpy(m->vtag, tags, m->nv));
  }
  if (m->setup) {
    char             msg[PETSC_MAX_PATH_LEN * 2] = "";
    PetscBool        bad;
    const PetscReal *x;
    PetscCall(ErmMeshCheckTags(m, msg, sizeof(msg), &bad));
    PetscCall(ErmMeshRaise(m, bad, msg));
    PetscCall(ErmMeshGetLocalCoordinates(m, &x));
    PetscCall(ErmMeshCheckOnWires(m, x, msg, sizeof(msg), &bad));
    PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
    PetscCall(ErmMeshRaise(m, bad, msg));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshGetVertexTags(ErmMesh m, const ErmVertexTag **tags)
{
  PetscFunctionBeginUser;
  *tags = m->vtag;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSetBodies(ErmMesh m, PetscInt n, const PetscBool has_volume[], const PetscReal volume[])
{
  PetscFunctionBeginUser;
  PetscCheck(n >= 0, m->comm, PETSC_ERR_ARG_OUTOFRANGE, "Negative body count %" PetscInt_FMT, n);
  PetscCall(PetscFree2(m->body_has_volume, m->body_volume));
  m->nbodies = n;
  PetscCall(PetscMalloc2(n + 1, &m->body_has_volume, n + 1, &m->body_volume));
  for (PetscInt b = 0; b < n; b++) {
    m->body_has_volume[b] = has_volume ? has_volume[b] : PETSC_FALSE;
    m->body_volume[b]     = volume ? volume[b] : 0;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshGetBodies(ErmMesh m, PetscInt *n, const PetscBool **has_volume, const PetscReal **volume)
{
  PetscFunctionBeginUser;
  if (n) *n = m->nbodies;
  if (has_volume) *has_volume = m->body_has_volume;
  if (volume) *volume = m->body_volume;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshCopyBodiesAndWires(ErmMesh src, ErmMesh dst)
{
  PetscFunctionBeginUser;
  if (src->nbodies) PetscCall(ErmMeshSetBodies(dst, src->nbodies, src->body_has_volume, src->body_volume));
  if (src->wires) PetscCall(ErmMeshSetWires(dst, src->wires));
  dst->content_volume = src->content_volume;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshCheckTags(ErmMesh m, char *msg, size_t len, PetscBool *bad)
{
  PetscInt nw = 0;

  PetscFunctionBeginUser;
  *bad = PETSC_FALSE;
  if (!m->vtag) PetscFunctionReturn(PETSC_SUCCESS);
  if (m->wires) PetscCall(ErmWiresGetSize(m->wires, &nw));
  for (PetscInt v = 0; v < m->nv && !*bad; v++) {
    const ErmVertexTag *t = &m->vtag[v];
    for (int s = 0; s < 2; s++)
      if (t->body[s] < -1 || t->body[s] >= m->nbodies) {
        PetscCall(PetscSNPrintf(msg, len, "vertex %" PetscInt_FMT " names body %" PetscInt_FMT ", but the mesh has %" PetscInt_FMT " bodies", v + 1, t->body[s] + 1, m->nbodies));
        *bad = PETSC_TRUE;
      }
    if (t->wire < -1 || t->wire >= nw) {
      PetscCall(PetscSNPrintf(msg, len, "vertex %" PetscInt_FMT " lies on wire %" PetscInt_FMT ", but the mesh has %" PetscInt_FMT " wires", v + 1, t->wire + 1, nw));
      *bad = PETSC_TRUE;
    }
  }
  for (PetscInt f = 0; f < m->nf && !*bad; f++)
    for (int k = 1; k < 3; k++) {
      const ErmVertexTag *a = &m->vtag[m->fv[3 * f]], *c = &m->vtag[m->fv[3 * f + k]];
      if (a->body[0] != c->body[0] || a->body[1] != c->body[1]) {
        PetscCall(PetscSNPrintf(msg, len, "face %" PetscInt_FMT " separates bodies (%" PetscInt_FMT ", %" PetscInt_FMT ") at one corner and (%" PetscInt_FMT ", %" PetscInt_FMT ") at another: every connected surface must separate the same two bodies all over", f + 1, a->body[0] + 1, a->body[1] + 1, c->body[0] + 1, c->body[1] + 1));
        *bad = PETSC_TRUE;
        break;
      }
    }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscBool ErmMeshFullyPeriodic(ErmMesh m) { return (PetscBool)(m->periodic[0] && m->periodic[1] && m->periodic[2] && m->L[0] * m->L[1] * m->L[2] > 0); }

/* Raw body volumes (sum over ranks, not reduced modulo the cell). */
static PetscErrorCode ErmMeshRawBodyVolumes(ErmMesh m, PetscReal V[])
{
  const PetscReal *x;
  PetscReal        l[64];

  PetscFunctionBeginUser;
  PetscCheck(m->nbodies <= 64, m->comm, PETSC_ERR_SUP, "At most 64 bodies");
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  for (PetscInt b = 0; b < m->nbodies; b++) {
    l[b] = 0;
    PetscCall(ErmMeshAddBodyVolume(m, x, b, 1, &l[b], NULL, NULL));
  }
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  PetscCall(MPIU_Allreduce(l, V, (PetscMPIInt)m->nbodies, MPIU_REAL, MPIU_SUM, m->comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshGetBodyVolumes(ErmMesh m, PetscReal V[])
{
  const PetscReal Vcell = m->L[0] * m->L[1] * m->L[2];

  PetscFunctionBeginUser;
  if (!m->nbodies) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(ErmMeshRawBodyVolumes(m, V));
  /* the torus volume is defined up to a multiple of the cell volume */
  if (ErmMeshFullyPeriodic(m))
    for (PetscInt b = 0; b < m->nbodies; b++) {
      PetscReal ref = m->body_has_volume[b] ? m->body_volume[b] : 0.5 * Vcell;
      V[b] += Vcell * PetscFloorReal((ref - V[b]) / Vcell + 0.5);
    }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Which (behind, front) body pairs the faces separate, over all ranks: pair[(a+1)(nb+1) + b+1]. */
static PetscErrorCode ErmMeshInterfaces(ErmMesh m, PetscInt **pair)
{
  const PetscInt n = (m->nbodies + 1) * (m->nbodies + 1);
  PetscInt      *l;

  PetscFunctionBeginUser;
  PetscCall(PetscCalloc1(n, &l));
  PetscCall(PetscMalloc1(n, pair));
  for (PetscInt f = 0; f < m->nf_owned && m->vtag; f++) {
    const ErmVertexTag *t = &m->vtag[m->fv[3 * f]];
    l[(t->body[0] + 1) * (m->nbodies + 1) + t->body[1] + 1] = 1;
  }
  PetscCall(MPIU_Allreduce(l, *pair, (PetscMPIInt)n, MPIU_INT, MPI_MAX, m->comm));
  PetscCall(PetscFree(l));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshGetVolumeConstraints(ErmMesh m, PetscInt *n, PetscInt body[], PetscReal target[])
{
  const PetscInt  nb = m->nbodies, np = (nb + 1) * (nb + 1);
  const PetscReal Vcell = m->L[0] * m->L[1] * m->L[2];
  PetscInt       *pair, k = 0;
  PetscReal      *rows; /* the selected bodies' rows of the body x interface sign matrix */
  PetscBool       any = PETSC_FALSE;

  PetscFunctionBeginUser;
  *n = 0;
  for (PetscInt b = 0; b < nb; b++) any = (PetscBool)(any || m->body_has_volume[b]);
  if (!any) {
    if (m->has_target_volume) {
      *n        = 1;
      body[0]   = -1;
      target[0] = m->target_volume;
    }
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  PetscCheck(!m->has_target_volume, m->comm, PETSC_ERR_ARG_INCOMP, "The mesh has both body volumes and a whole-surface target volume; give one");
  PetscCall(ErmMeshInterfaces(m, &pair));
  PetscCall(PetscCalloc1(ERM_MAX_VOLUME_CONSTRAINTS * np, &rows));
  for (PetscInt b = 0; b < nb; b++) {
    PetscReal r[4096], G[ERM_MAX_VOLUME_CONSTRAINTS * ERM_MAX_VOLUME_CONSTRAINTS], c[ERM_MAX_VOLUME_CONSTRAINTS], res = 0, nrm = 0;
    if (!m->body_has_volume[b]) continue;
    PetscCheck(np <= 4096, m->comm, PETSC_ERR_SUP, "At most 63 bodies");
    for (PetscInt i = 0; i < np; i++) {
      PetscInt behind = i / (nb + 1) - 1, front = i % (nb + 1) - 1;
      r[i] = pair[i] ? (PetscReal)((behind == b) - (front == b)) : 0;
      nrm += r[i] * r[i];
    }
    PetscCheck(nrm > 0, m->comm, PETSC_ERR_ARG_WRONG, "Body %" PetscInt_FMT " has a volume but no faces (or only faces with it on both sides)", b + 1);
    /* least squares of r on the selected rows: (R R^T) c = R r */
    for (PetscInt i = 0; i < k; i++) {
      c[i] = 0;
      for (PetscInt q = 0; q < np; q++) c[i] += rows[i * np + q] * r[q];
      for (PetscInt j = 0; j < k; j++) {
        G[i * k + j] = 0;
        for (PetscInt q = 0; q < np; q++) G[i * k + j] += rows[i * np + q] * rows[j * np + q];
      }
    }
    if (k) PetscCheck(!ErmDenseSolve((int)k, G, c, 1e-12), m->comm, PETSC_ERR_PLIB, "Volume constraints: the selected rows are dependent");
    for (PetscInt q = 0; q < np; q++) {
      PetscReal s = r[q];
      for (PetscInt i = 0; i < k; i++) s -= c[i] * rows[i * np + q];
      res += s * s;
    }
    if (res > 1e-12 * nrm) {
      PetscCheck(k < ERM_MAX_VOLUME_CONSTRAINTS, m->comm, PETSC_ERR_SUP, "At most %d independent body volumes", ERM_MAX_VOLUME_CONSTRAINTS);
      for (PetscInt q = 0; q < np; q++) rows[k * np + q] = r[q];
      body[k]   = b;
      target[k] = m->body_volume[b];
      k++;
    } else {
      /* implied by the others: its target must be theirs combined (modulo the cell in a 3-torus) */
      PetscReal implied = 0, diff, scale = PetscAbsReal(m->body_volume[b]);
      for (PetscInt i = 0; i < k; i++) implied += c[i] * target[i], scale += PetscAbsReal(c[i] * target[i]);
      diff = m->body_volume[b] - implied;
      if (ErmMeshFullyPeriodic(m)) diff -= Vcell * PetscFloorReal(diff / Vcell + 0.5), scale += Vcell;
      PetscCheck(PetscAbsReal(diff) <= 1e-8 * scale, m->comm, PETSC_ERR_ARG_WRONG, "Body %" PetscInt_FMT "'s volume %g is fixed by the other bodies' volumes to %g%s; make the volumes agree or drop body %" PetscInt_FMT "'s volume", b + 1, (double)m->body_volume[b], (double)(ErmMeshFullyPeriodic(m) ? m->body_volume[b] - diff : implied), ErmMeshFullyPeriodic(m) ? " (the bodies fill the cell)" : "", b + 1);
      PetscCall(PetscInfo(NULL, "body %" PetscInt_FMT ": its volume is implied by the other bodies'; its constraint is dropped\n", b + 1));
    }
  }
  *n = k;
  PetscCall(PetscFree(rows));
  PetscCall(PetscFree(pair));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Body b's raw volume (b = -1: the whole surface; summed over ranks, not reduced modulo the cell)
   at the mesh's coordinates and, if grad is not NULL, its gradient as a global Vec. */
PetscErrorCode ErmMeshComputeBodyVolume(ErmMesh m, PetscInt b, PetscReal *V, Vec grad)
{
  const PetscReal *x;
  PetscScalar     *g  = NULL;
  PetscReal        v  = 0;
  Vec              Gl = NULL; /* local gradient (owned + ghosts) on distributed meshes */

  PetscFunctionBeginUser;
  if (grad) {
    PetscCall(VecZeroEntries(grad));
    if (m->g2l) {
      PetscCall(VecDuplicate(m->Xl, &Gl));
      PetscCall(VecZeroEntries(Gl));
    }
    PetscCall(VecGetArray(Gl ? Gl : grad, &g));
  }
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  PetscCall(ErmMeshAddBodyVolume(m, x, b, 1, &v, g, NULL));
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  if (grad) {
    PetscCall(VecRestoreArray(Gl ? Gl : grad, &g));
    if (Gl) {
      PetscCall(VecScatterBegin(m->g2l, Gl, grad, ADD_VALUES, SCATTER_REVERSE));
      PetscCall(VecScatterEnd(m->g2l, Gl, grad, ADD_VALUES, SCATTER_REVERSE));
      PetscCall(VecDestroy(&Gl));
    }
  }
  PetscCall(MPIU_Allreduce(&v, V, 1, MPIU_REAL, MPIU_SUM, m->comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}
