/* Surface Evolver datafile (.fe) export: a file that both Surface Evolver and ermorph read. */
#include "ioimpl.h"

#ifndef ERM_VERSION
  #define ERM_VERSION "unknown"
#endif

static char FeWrapSymbol(int w) { return w > 0 ? '+' : (w < 0 ? '-' : '*'); }

/* Several bodies (docs/mesh.md, "Bodies and wires"): each with its faces signed, + where it is
   behind the face. */
static void FeWriteBodies(FILE *fp, ErmMesh m)
{
  fprintf(fp, "\nbodies\n");
  for (PetscInt b = 0; b < m->nbodies; b++) {
    PetscInt n = 0;
    fprintf(fp, "%" PetscInt_FMT, b + 1);
    for (PetscInt f = 0; f < m->nf; f++) {
      const ErmVertexTag *t = &m->vtag[m->fv[3 * f]];
      const int           s = (t->body[0] == b) - (t->body[1] == b);
      if (!s) continue;
      fprintf(fp, " %" PetscInt_FMT "%s", s * (f + 1), ++n % 16 ? "" : " \\\n ");
    }
    if (m->body_has_volume[b]) fprintf(fp, " volume %.17g", (double)m->body_volume[b]);
    fprintf(fp, "\n");
  }
}

/* The boundary wires as Surface Evolver writes them: one parameter p1, a formula per coordinate. */
static PetscErrorCode FeWriteWires(FILE *fp, ErmWires w)
{
  PetscInt n;

  PetscFunctionBeginUser;
  PetscCall(ErmWiresGetSize(w, &n));
  for (PetscInt b = 0; b < n; b++) {
    fprintf(fp, "boundary %" PetscInt_FMT " parameters 1\n", b + 1);
    for (PetscInt d = 0; d < 3; d++) {
      const char *f;
      PetscCall(ErmWiresGetFormula(w, b, d, &f));
      fprintf(fp, "x%d: %s\n", (int)d + 1, f);
    }
    fprintf(fp, "\n");
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmMeshSaveFESerial(ErmMesh m, const char path[])
{
  PetscMPIInt      rank;
  FILE            *fp = NULL;
  char             tmp[PETSC_MAX_PATH_LEN + 32];
  const PetscReal *x;
  PetscBool        torus = m->periodic[0] || m->periodic[1] || m->periodic[2], filled = PETSC_FALSE, held = m->has_target_volume;
  PetscReal        P[3];
  int              bad = 0;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshCheckOnRoot(m, ".fe"));
  PetscCheck(!m->ns_global, m->comm, PETSC_ERR_SUP, "Cannot write %s: Surface Evolver files have no tubule segments; this mesh has %" PetscInt_FMT " (save as .h5 instead)", path, m->ns_global);
  PetscCallMPI(MPI_Comm_rank(m->comm, &rank));
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  /* SE's torus is periodic in all three directions: a free direction gets a period far larger
     than the surface, and the ermorph cell line restores it on reading. */
  for (int d = 0; d < 3; d++) {
    PetscReal lo = PETSC_MAX_REAL, hi = -PETSC_MAX_REAL;
    P[d] = m->L[d];
    if (m->periodic[d]) continue;
    for (PetscInt v = 0; v < m->nv; v++) {
      lo = PetscMin(lo, x[3 * v + d]);
      hi = PetscMax(hi, x[3 * v + d]);
    }
    P[d] = m->nv ? 10 * (hi - lo + m->L[d]) : 1;
    if (!(P[d] > 0)) P[d] = 1;
  }
  /* SE wrap symbols encode one period per edge */
  for (PetscInt h = 0; rank == 0 && h < 3 * m->nf && !bad; h++)
    for (int d = 0; d < 3; d++) {
      int w = m->foff[3 * ErmHalfedgeNext(h) + d] - m->foff[3 * h + d];
      if (w > 1 || w < -1) bad = (int)(h / 3) + 1;
    }
  PetscCallMPI(MPI_Bcast(&bad, 1, MPI_INT, 0, m->comm));
  if (bad) {
    PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
    SETERRQ(m->comm, PETSC_ERR_SUP, "Cannot write %s: an edge of face %d spans more than one period, which Surface Evolver wrap symbols (+ - *) cannot express", path, bad);
  }
  if (m->nbodies && m->vtag) {
    /* SE's TORUS_FILLED drops the last body's volume constraint: right when the bodies fill the cell */
    PetscInt  k, nheld = 0, body[ERM_MAX_VOLUME_CONSTRAINTS];
    PetscReal target[ERM_MAX_VOLUME_CONSTRAINTS];
    PetscCall(ErmMeshGetVolumeConstraints(m, &k, body, target));
    for (PetscInt b = 0; b < m->nbodies; b++) nheld += m->body_has_volume[b] ? 1 : 0;
    filled = (PetscBool)(k < nheld);
    held   = (PetscBool)(nheld > 0);
  }
  if (m->wires) {
    const char *f;
    PetscCall(ErmWiresGetFormula(m->wires, 0, 0, &f));
    if (!f) PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
    PetscCheck(f, m->comm, PETSC_ERR_SUP, "Cannot write %s: the mesh's boundary wires were given as functions, not formulas, which a .fe file cannot hold", path);
  }
  PetscCall(ErmAtomicFileOpen(m->comm, path, &fp, tmp, sizeof(tmp)));
  if (rank == 0) {
    fprintf(fp, "// Surface Evolver datafile written by ermorph %s\n", ERM_VERSION);
    fprintf(fp, "// %" PetscInt_FMT " vertices, %" PetscInt_FMT " edges, %" PetscInt_FMT " triangles\n", m->nv, m->ne, m->nf);
    fprintf(fp, "// ermorph: cell %.17g %.17g %.17g periodic %d %d %d\n\n", (double)m->L[0], (double)m->L[1], (double)m->L[2], (int)m->periodic[0], (int)m->periodic[1], (int)m->periodic[2]);
    if (torus) {
      /* TORUS_FILLED would make SE drop one body's volume constraint, so a body needs TORUS */
      fprintf(fp, "%s\n\nperiods\n", held && !filled ? "TORUS" : "TORUS_FILLED");
      fprintf(fp, "%.17g 0 0\n0 %.17g 0\n0 0 %.17g\n\n", (double)P[0], (double)P[1], (double)P[2]);
    }
    if (m->wires) PetscCall(FeWriteWires(fp, m->wires));
    fprintf(fp, "vertices\n");
    for (PetscInt v = 0; v < m->nv; v++) {
      const char *fixed = m->vflags[v] & ERM_VERTEX_FIXED ? " fixed" : "";
      /* a wire vertex is given by its parameter, so the reader puts it exactly on its wire */
      if (m->wires && m->vtag && m->vtag[v].wire >= 0) fprintf(fp, "%" PetscInt_FMT " %.17g boundary %" PetscInt_FMT "%s\n", v + 1, (double)m->vtag[v].param, m->vtag[v].wire + 1, fixed);
      else fprintf(fp, "%" PetscInt_FMT " %.17g %.17g %.17g%s\n", v + 1, (double)x[3 * v], (double)x[3 * v + 1], (double)x[3 * v + 2], fixed);
    }
    fprintf(fp, "\nedges\n");
    for (PetscInt e = 0; e < m->ne; e++) {
      PetscInt h = m->edge_he[e], n = ErmHalfedgeNext(h);
      fprintf(fp, "%" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT, e + 1, m->fv[h] + 1, m->fv[n] + 1);
      if (torus)
        for (int d = 0; d < 3; d++) fprintf(fp, " %c", FeWrapSymbol(m->foff[3 * n + d] - m->foff[3 * h + d]));
      fprintf(fp, "\n");
    }
    /* each triangle as a loop from its corner 0: the reader puts corner 0 at offset 0, which
       moves the whole face by a lattice vector, the same surface */
    fprintf(fp, "\nfaces\n");
    for (PetscInt f = 0; f < m->nf; f++) {
      fprintf(fp, "%" PetscInt_FMT, f + 1);
      for (int k = 0; k < 3; k++) {
        PetscInt h = 3 * f + k, e = m->he_edge[h];
        fprintf(fp, " %" PetscInt_FMT, m->edge_he[e] == h ? e + 1 : -(e + 1));
      }
      fprintf(fp, "\n");
    }
    if (m->has_target_volume) {
      fprintf(fp, "\nbodies\n1");
      for (PetscInt f = 0; f < m->nf; f++) fprintf(fp, " %" PetscInt_FMT "%s", f + 1, (f + 1) % 16 ? "" : " \\\n ");
      fprintf(fp, " volume %.17g\n", (double)m->target_volume);
    } else if (m->nbodies && m->vtag) FeWriteBodies(fp, m);
    fprintf(fp, "\nread\n");
  }
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  PetscCall(ErmAtomicFileCommit(m->comm, fp, tmp, path));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmMeshSaveFE(ErmMesh m, const char path[])
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshSaveWhole(m, path, ErmMeshSaveFESerial));
  PetscFunctionReturn(PETSC_SUCCESS);
}
