/* Surface Evolver datafile (.fe) export: a file that both Surface Evolver and ermorph read. */
#include "ioimpl.h"

#ifndef ERM_VERSION
  #define ERM_VERSION "unknown"
#endif

static char FeWrapSymbol(int w) { return w > 0 ? '+' : (w < 0 ? '-' : '*'); }

static PetscErrorCode ErmMeshSaveFESerial(ErmMesh m, const char path[])
{
  PetscMPIInt      rank;
  FILE            *fp = NULL;
  char             tmp[PETSC_MAX_PATH_LEN + 32];
  const PetscReal *x;
  PetscBool        torus = m->periodic[0] || m->periodic[1] || m->periodic[2];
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
  PetscCall(ErmAtomicFileOpen(m->comm, path, &fp, tmp, sizeof(tmp)));
  if (rank == 0) {
    fprintf(fp, "// Surface Evolver datafile written by ermorph %s\n", ERM_VERSION);
    fprintf(fp, "// %" PetscInt_FMT " vertices, %" PetscInt_FMT " edges, %" PetscInt_FMT " triangles\n", m->nv, m->ne, m->nf);
    fprintf(fp, "// ermorph: cell %.17g %.17g %.17g periodic %d %d %d\n\n", (double)m->L[0], (double)m->L[1], (double)m->L[2], (int)m->periodic[0], (int)m->periodic[1], (int)m->periodic[2]);
    if (torus) {
      /* TORUS_FILLED would make SE drop one body's volume constraint, so a body needs TORUS */
      fprintf(fp, "%s\n\nperiods\n", m->has_target_volume ? "TORUS" : "TORUS_FILLED");
      fprintf(fp, "%.17g 0 0\n0 %.17g 0\n0 0 %.17g\n\n", (double)P[0], (double)P[1], (double)P[2]);
    }
    fprintf(fp, "vertices\n");
    for (PetscInt v = 0; v < m->nv; v++) fprintf(fp, "%" PetscInt_FMT " %.17g %.17g %.17g%s\n", v + 1, (double)x[3 * v], (double)x[3 * v + 1], (double)x[3 * v + 2], m->vflags[v] & ERM_VERTEX_FIXED ? " fixed" : "");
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
    }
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
