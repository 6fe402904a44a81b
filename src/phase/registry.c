/* Phase generators: the initial periodic meshes of the paper's morphologies, registered by name
   (-phase NAME), one refinement option for all of them (-phase_refine N), and the topology check
   every generated mesh must pass (docs/phases.md). */
#include "phaseimpl.h"

PetscFunctionList ErmPhaseList       = NULL;
static PetscBool  ErmPhaseRegistered = PETSC_FALSE;

static PetscErrorCode ErmPhaseFinalize(void)
{
  PetscFunctionBeginUser;
  PetscCall(PetscFunctionListDestroy(&ErmPhaseList));
  ErmPhaseRegistered = PETSC_FALSE;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmPhaseRegisterAll(void)
{
  PetscFunctionBeginUser;
  if (ErmPhaseRegistered) PetscFunctionReturn(PETSC_SUCCESS);
  ErmPhaseRegistered = PETSC_TRUE;
  PetscCall(PetscFunctionListAdd(&ErmPhaseList, "flat", ErmPhaseCreate_Flat));
  PetscCall(PetscFunctionListAdd(&ErmPhaseList, "helicoid", ErmPhaseCreate_Helicoid));
  PetscCall(PetscFunctionListAdd(&ErmPhaseList, "sponge", ErmPhaseCreate_Sponge));
  PetscCall(PetscFunctionListAdd(&ErmPhaseList, "droplet", ErmPhaseCreate_Droplet));
  PetscCall(PetscFunctionListAdd(&ErmPhaseList, "nematic", ErmPhaseCreate_Nematic));
  PetscCall(PetscFunctionListAdd(&ErmPhaseList, "yjunction", ErmPhaseCreate_Yjunction));
  PetscCall(PetscFunctionListAdd(&ErmPhaseList, "saddle", ErmPhaseCreate_Saddle));
  PetscCall(PetscRegisterFinalize(ErmPhaseFinalize));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmPhaseRegister(const char name[], ErmPhaseGenerator gen)
{
  PetscFunctionBeginUser;
  PetscCall(ErmPhaseRegisterAll());
  PetscCall(PetscFunctionListAdd(&ErmPhaseList, name, gen));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ helpers for generators */

PetscErrorCode ErmPhaseRefine(ErmMesh *mesh, PetscInt refine, ErmPhaseProjectFn project, void *ctx)
{
  PetscFunctionBeginUser;
  for (PetscInt l = 0; l < refine; l++) {
    ErmMesh  fine;
    PetscInt nv_old;
    Vec      X;
    PetscCall(ErmMeshGetCoordinates(*mesh, &X));
    PetscCall(VecGetLocalSize(X, &nv_old));
    nv_old /= 3;
    PetscCall(ErmMeshRefine(*mesh, ERM_REFINE_MIDPOINT, &fine));
    PetscCall(ErmMeshDestroy(mesh));
    *mesh = fine;
    if (project) {
      PetscScalar   *x;
      const uint8_t *flags;
      PetscInt       n;
      PetscCall(ErmMeshGetCoordinates(fine, &X));
      PetscCall(VecGetLocalSize(X, &n));
      PetscCall(ErmMeshGetVertexFlags(fine, &flags));
      PetscCall(VecGetArray(X, &x));
      /* ErmMeshRefine appends the midpoints after the old vertices */
      for (PetscInt v = nv_old; v < n / 3; v++) project(ctx, flags[v], &x[3 * v]);
      PetscCall(VecRestoreArray(X, &x));
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmPhaseCheckPositive(MPI_Comm comm, const char opt[], PetscReal v)
{
  PetscFunctionBeginUser;
  PetscCheck(!PetscIsInfOrNanReal(v) && v > 0, comm, PETSC_ERR_ARG_OUTOFRANGE, "%s must be a positive number, not %g", opt, (double)v);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* -cell_size as given: one value (cubic) or three (orthorhombic, only where allowed). */
PetscErrorCode ErmPhaseOptionsCellSize(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, const char phase[], PetscBool allow3, PetscReal L[3])
{
  PetscReal c[3] = {L[0], L[1], L[2]};
  PetscInt  n    = 3;
  PetscBool set;

  PetscFunctionBeginUser;
  PetscCall(PetscOptionsRealArray("-cell_size", allow3 ? "Cell edge lengths Lx,Ly,Lz (one value: cubic)" : "Cubic cell edge length lambda", "ErmPhaseCreate", c, &n, &set));
  if (set) {
    PetscCheck(n == 1 || (allow3 && n == 3), comm, PETSC_ERR_ARG_WRONG, "-phase %s: -cell_size takes %s, not %" PetscInt_FMT " values", phase, allow3 ? "one value (cubic) or three (Lx,Ly,Lz)" : "one value (the cell is cubic)", n);
    if (n == 1) c[1] = c[2] = c[0];
    for (int d = 0; d < 3; d++) L[d] = c[d];
  }
  for (int d = 0; d < 3; d++) PetscCall(ErmPhaseCheckPositive(comm, "-cell_size", L[d]));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* ------------------------------------------------------------------ topology */

PetscErrorCode ErmPhaseGetTopology(ErmMesh mesh, ErmPhaseTopology *t)
{
  const uint8_t *flags;
  Vec            X;
  PetscInt       n, loc = 0;
  MPI_Comm       comm;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(PetscObjectGetComm((PetscObject)X, &comm));
  PetscCall(ErmMeshGetSizes(mesh, NULL, NULL, &t->free_edges, &t->segments));
  PetscCall(ErmMeshGetEulerCharacteristic(mesh, &t->chi));
  PetscCall(ErmMeshGetBoundaryLoopCount(mesh, &t->loops));
  PetscCall(ErmMeshGetVertexFlags(mesh, &flags));
  PetscCall(VecGetLocalSize(X, &n));
  for (PetscInt v = 0; v < n / 3; v++) /* owned vertices only */
    if (flags[v] & ERM_VERTEX_JUNCTION) loc++;
  PetscCall(MPIU_Allreduce(&loc, &t->junctions, 1, MPIU_INT, MPI_SUM, comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmPhaseTopologyView(PetscViewer viewer, const char what[], const ErmPhaseTopology *t)
{
  PetscFunctionBeginUser;
  PetscCall(PetscViewerASCIIPrintf(viewer, "  %s: chi %" PetscInt_FMT ", %" PetscInt_FMT " free edges in %" PetscInt_FMT " boundary loops, %" PetscInt_FMT " tubule segments, %" PetscInt_FMT " junctions\n", what, t->chi, t->free_edges, t->loops, t->segments, t->junctions));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmPhaseCreate(MPI_Comm comm, const char name[], PetscInt refine, PetscViewer viewer, ErmMesh *mesh)
{
  ErmPhaseGenerator gen = NULL;
  ErmPhaseTopology  want, got;
  PetscInt          nv, nf;
  PetscReal         L[3];

  PetscFunctionBeginUser;
  PetscCall(ErmPhaseRegisterAll());
  PetscCall(PetscFunctionListFind(ErmPhaseList, name, &gen));
  if (!gen) {
    const char **names;
    int          n;
    char         choices[512] = "";
    PetscCall(PetscFunctionListGet(ErmPhaseList, &names, &n));
    for (int i = 0; i < n; i++) {
      if (!names[i]) continue;
      PetscCall(PetscStrlcat(choices, " ", sizeof(choices)));
      PetscCall(PetscStrlcat(choices, names[i], sizeof(choices)));
    }
    PetscCall(PetscFree(names));
    SETERRQ(comm, PETSC_ERR_ARG_UNKNOWN_TYPE, "Unknown -phase %s; the choices are:%s", name, choices);
  }
  PetscCheck(refine >= 0 && refine <= 8, comm, PETSC_ERR_ARG_OUTOFRANGE, "-phase_refine must be in 0..8 (each level multiplies the face count by 4), not %" PetscInt_FMT, refine);
  PetscCall(PetscMemzero(&want, sizeof(want)));
  *mesh = NULL;
  PetscCall((*gen)(comm, refine, mesh, &want));
  PetscCheck(*mesh, comm, PETSC_ERR_PLIB, "Phase generator %s returned no mesh", name);
  PetscCall(ErmPhaseGetTopology(*mesh, &got));
  PetscCall(ErmMeshGetSizes(*mesh, &nv, &nf, NULL, NULL));
  PetscCall(ErmMeshGetCell(*mesh, L, NULL));
  if (viewer) {
    PetscCall(PetscViewerASCIIPrintf(viewer, "Phase %s: refine %" PetscInt_FMT ", cell %g x %g x %g, %" PetscInt_FMT " vertices, %" PetscInt_FMT " faces\n", name, refine, (double)L[0], (double)L[1], (double)L[2], nv, nf));
    PetscCall(ErmPhaseTopologyView(viewer, "built   ", &got));
    PetscCall(ErmPhaseTopologyView(viewer, "expected", &want));
  }
  PetscCheck(got.chi == want.chi && got.free_edges == want.free_edges && got.loops == want.loops && got.segments == want.segments && got.junctions == want.junctions, comm, PETSC_ERR_PLIB,
             "-phase %s built the wrong topology: chi %" PetscInt_FMT ", %" PetscInt_FMT " free edges, %" PetscInt_FMT " loops, %" PetscInt_FMT " segments, %" PetscInt_FMT " junctions; the morphology needs chi %" PetscInt_FMT ", %" PetscInt_FMT ", %" PetscInt_FMT ", %" PetscInt_FMT ", %" PetscInt_FMT
             " (try other lattice parameters; this is a generator bug if they are sensible)",
             name, got.chi, got.free_edges, got.loops, got.segments, got.junctions, want.chi, want.free_edges, want.loops, want.segments, want.junctions);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmPhaseCreateFromOptions(MPI_Comm comm, ErmMesh *mesh)
{
  char              name[64] = "flat";
  PetscInt          refine   = 1;
  PetscBool         view     = PETSC_FALSE;
  PetscViewer       viewer   = NULL;
  PetscViewerFormat format;

  PetscFunctionBeginUser;
  PetscCall(ErmPhaseRegisterAll());
  PetscOptionsBegin(comm, NULL, "Phases: initial meshes of the paper's morphologies (docs/phases.md)", "ErmPhase");
  PetscCall(PetscOptionsFList("-phase", "Morphology whose initial mesh is generated", "ErmPhaseCreate", ErmPhaseList, name, name, sizeof(name), NULL));
  PetscCall(PetscOptionsInt("-phase_refine", "Refinement level N of the generated mesh (N 1-to-4 splits of level 0)", "ErmPhaseCreate", refine, &refine, NULL));
  PetscCall(PetscOptionsName("-phase_view", "Print the phases, the parameters and the topology built (viewer: ascii[:file])", "ErmPhaseCreate", &view));
  PetscOptionsEnd();
  if (view) {
    PetscCall(PetscOptionsGetViewer(comm, NULL, NULL, "-phase_view", &viewer, &format, &view));
    PetscCall(PetscViewerPushFormat(viewer, format));
    {
      const char **names;
      int          n;
      PetscCall(PetscFunctionListGet(ErmPhaseList, &names, &n));
      PetscCall(PetscViewerASCIIPrintf(viewer, "Phases:"));
      for (int i = 0; i < n; i++)
        if (names[i]) PetscCall(PetscViewerASCIIPrintf(viewer, " %s", names[i]));
      PetscCall(PetscViewerASCIIPrintf(viewer, "\n"));
      PetscCall(PetscFree(names));
    }
  }
  PetscCall(ErmPhaseCreate(comm, name, refine, viewer, mesh));
  if (viewer) {
    PetscCall(PetscViewerPopFormat(viewer));
    PetscCall(PetscViewerDestroy(&viewer));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}
