/* np: 1 2 3
   Energy, gradient and Hessian of a METIS-distributed mesh equal the serial ones to 1e-12
   relative, on meshes with periodic wraps, free edges, tubules and a junction, on Schwarz P with
   the periodic volume (pressure), and on Schwarz P with self-avoidance, whose contacts cross the
   partition (a wall sees the opposite wall), and with -ordering metis. Run on 1, 2 and 3 ranks.
   Also: gathering the distributed mesh back gives the serial mesh (ErmMeshGatherSerial: its faces
   and segments in their order), and the relaxation and the
   stability analysis refuse a mesh held undistributed on several ranks. */
#include <ermorph/private/energyimpl.h>
#include "test_check.h"
#include "test_meshes.h"


typedef PetscErrorCode (*Builder)(MPI_Comm, ErmMesh *);

static PetscReal   selfavoidEnergy; /* of the last Evaluate; 0 when the term was not built */
static const char *onlyTerm;        /* evaluate this term alone (NULL: all) */

static PetscErrorCode SheetWithEverything(MPI_Comm comm, ErmMesh *m) { return BuildSheet(comm, m, PETSC_TRUE, PETSC_TRUE); }

/* A jittered validation surface */
static PetscErrorCode JitteredSurface(MPI_Comm comm, const char name[], PetscInt refine, PetscReal jitter, ErmMesh *m)
{
  ErmSurfaceParams p;

  PetscFunctionBeginUser;
  PetscCall(ErmSurfaceParamsDefault(&p));
  p.refine = refine;
  p.jitter = jitter;
  PetscCall(ErmSurfaceCreate(comm, name, &p, m));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode SchwarzP(MPI_Comm comm, ErmMesh *m) { return JitteredSurface(comm, "schwarzp", 2, 0.2, m); }

/* A jittered, bumpy flat periodic sheet in the unit cube: every vertex sees its own periodic
   images (self-avoidance through the lattice shift, the flat phase's stacking) */
static PetscErrorCode FlatStack(MPI_Comm comm, ErmMesh *m)
{
  PetscFunctionBeginUser;
  PetscCall(JitteredSurface(comm, "flat", 3, 0.3, m));
  { /* bumps in z, so the normals tilt and the hits move (a flat sheet's gradient is zero) */
    Vec          X;
    PetscScalar *x;
    PetscInt     n;
    PetscCall(ErmMeshGetCoordinates(*m, &X));
    PetscCall(VecGetLocalSize(X, &n));
    PetscCall(VecGetArray(X, &x));
    for (PetscInt i = 0; i < n; i += 3) x[i + 2] += 0.03 * PetscSinReal(2 * PETSC_PI * x[i]) * PetscCosReal(2 * PETSC_PI * x[i + 1]);
    PetscCall(VecRestoreArray(X, &x));
    PetscCall(ErmMeshSetCoordinates(*m, X));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* E, the gradient and H r for a fixed random r, in the serial vertex order, on every rank. */
static PetscErrorCode Evaluate(ErmMesh mesh, PetscReal *E, PetscInt n, PetscReal g[], PetscReal Hr[])
{
  ErmEnergy          energy;
  Vec                X, G, R, Y;
  Mat                H;
  PetscInt           nown, *orig, *idx;
  const PetscScalar *a;
  PetscReal         *gl, *hl;
  PetscMPIInt        size;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_size(mesh->comm, &size));
  PetscCall(ErmEnergyCreate(mesh, &energy));
  PetscCall(ErmEnergySetFromOptions(energy));
  if (onlyTerm) PetscCall(ErmEnergySetOnly(energy, onlyTerm));
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(VecDuplicate(X, &G));
  PetscCall(VecDuplicate(X, &R));
  PetscCall(VecDuplicate(X, &Y));
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, E, G));
  {
    PetscBool built;
    PetscCall(ErmEnergyGetTermEnergy(energy, "selfavoid", &built, &selfavoidEnergy));
    if (!built) selfavoidEnergy = 0;
  }
  PetscCall(ErmEnergyCreateHessianMatrix(energy, &H));
  PetscCall(ErmEnergyComputeHessian(energy, X, H));
  nown = mesh->nv_owned;
  PetscCall(PetscMalloc2(nown + 1, &orig, 3 * nown + 1, &idx));
  PetscCall(ErmMeshGetOriginalNumbers(mesh, orig));
  {
    PetscScalar *r;
    PetscCall(VecGetArray(R, &r));
    for (PetscInt v = 0; v < nown; v++)
      for (int d = 0; d < 3; d++) r[3 * v + d] = PetscSinReal(1.0 + 3 * orig[v] + d); /* the same r in any order */
    PetscCall(VecRestoreArray(R, &r));
  }
  PetscCall(MatMult(H, R, Y));
  /* back to the serial order, summed over ranks */
  PetscCall(PetscCalloc2(3 * n, &gl, 3 * n, &hl));
  PetscCall(VecGetArrayRead(G, &a));
  for (PetscInt v = 0; v < nown; v++)
    for (int d = 0; d < 3; d++) gl[3 * orig[v] + d] = a[3 * v + d];
  PetscCall(VecRestoreArrayRead(G, &a));
  PetscCall(VecGetArrayRead(Y, &a));
  for (PetscInt v = 0; v < nown; v++)
    for (int d = 0; d < 3; d++) hl[3 * orig[v] + d] = a[3 * v + d];
  PetscCall(VecRestoreArrayRead(Y, &a));
  PetscCall(MPIU_Allreduce(gl, g, 3 * n, MPIU_REAL, MPIU_SUM, mesh->comm));
  PetscCall(MPIU_Allreduce(hl, Hr, 3 * n, MPIU_REAL, MPIU_SUM, mesh->comm));
  PetscCall(PetscFree2(gl, hl));
  PetscCall(PetscFree2(orig, idx));
  PetscCall(MatDestroy(&H));
  PetscCall(VecDestroy(&G));
  PetscCall(VecDestroy(&R));
  PetscCall(VecDestroy(&Y));
  PetscCall(ErmEnergyDestroy(&energy));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscReal MaxRelDiff(PetscInt n, const PetscReal a[], const PetscReal b[])
{
  PetscReal d = 0, s = 0;
  for (PetscInt i = 0; i < n; i++) {
    d = PetscMax(d, PetscAbsReal(a[i] - b[i]));
    s = PetscMax(s, PetscAbsReal(b[i]));
  }
  return s > 0 ? d / s : d;
}

static PetscErrorCode Compare(const char *name, Builder build)
{
  ErmMesh     serial, dist, back;
  PetscInt    n, nb, chi, chib, nbe, nbeb;
  PetscReal   Es, Ed, *gs, *gd, *hs, *hd, eg, eh, As, Ab;
  PetscMPIInt size;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_size(PETSC_COMM_WORLD, &size));
  PetscCall(build(PETSC_COMM_SELF, &serial)); /* the reference, on every rank alone */
  PetscCall(ErmMeshGetSizes(serial, &n, NULL, NULL, NULL));
  PetscCall(PetscMalloc4(3 * n, &gs, 3 * n, &gd, 3 * n, &hs, 3 * n, &hd));
  PetscCall(Evaluate(serial, &Es, n, gs, hs));
  PetscCall(build(PETSC_COMM_WORLD, &dist));
  PetscCall(ErmMeshDistribute(&dist));
  PetscCall(ErmMeshPartitionView(dist, PETSC_VIEWER_STDOUT_WORLD));
  PetscCall(Evaluate(dist, &Ed, n, gd, hd));
  eg = MaxRelDiff(3 * n, gd, gs);
  eh = MaxRelDiff(3 * n, hd, hs);
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%-22s on %d rank(s): E serial %.15g, distributed %.15g (rel diff %.1e); gradient %.1e; H r %.1e\n", name, size, (double)Es, (double)Ed, (double)(PetscAbsReal(Ed - Es) / PetscAbsReal(Es)), (double)eg, (double)eh));
  CHECK(PetscAbsReal(Ed - Es) <= 1e-12 * PetscAbsReal(Es), "%s: energy differs: %.17g vs %.17g", name, (double)Ed, (double)Es);
  CHECK(eg <= 1e-12, "%s: gradient differs by %g relative", name, (double)eg);
  CHECK(eh <= 1e-12, "%s: Hessian action differs by %g relative", name, (double)eh);
  /* the same topology and geometry when gathered back */
  PetscCall(ErmMeshGather(dist, &back));
  PetscCall(ErmMeshGetSizes(back, &nb, NULL, &nbeb, NULL));
  PetscCall(ErmMeshGetEulerCharacteristic(back, &chib));
  PetscCall(ErmMeshGetEulerCharacteristic(serial, &chi));
  PetscCall(ErmMeshGetSizes(serial, NULL, NULL, &nbe, NULL));
  PetscCall(ErmMeshGetArea(serial, &As));
  PetscCall(ErmMeshGetArea(back, &Ab));
  CHECK(nb == n && chib == chi && nbeb == nbe, "%s: gathered mesh differs (%" PetscInt_FMT " vertices, chi %" PetscInt_FMT ", %" PetscInt_FMT " free edges)", name, nb, chib, nbeb);
  CHECK(PetscAbsReal(As - Ab) <= 1e-12 * As, "%s: gathered area %.15g vs %.15g", name, (double)Ab, (double)As);
  PetscCall(ErmMeshDestroy(&back));
  PetscCall(ErmMeshGatherSerial(dist, PETSC_FALSE, &back));
  {
    /* and in the serial order, on rank 0 the serial arrays (sums over faces and the remesher's
       plans depend on the order) */
    PetscMPIInt      rank;
    const PetscInt  *fs, *fb, *ss, *sb;
    const ErmOffset *os, *ob, *oss, *osb;
    PetscInt         nfs, nss;
    PetscBool        same[4] = {PETSC_FALSE, PETSC_FALSE, PETSC_FALSE, PETSC_FALSE};
    PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
    PetscCall(ErmMeshGetSizes(serial, NULL, &nfs, NULL, &nss));
    PetscCall(ErmMeshGetFaces(serial, &fs, &os));
    PetscCall(ErmMeshGetFaces(back, &fb, &ob));
    PetscCall(ErmMeshGetSegments(serial, &ss, &oss));
    PetscCall(ErmMeshGetSegments(back, &sb, &osb));
    if (rank == 0 && back->nf == nfs && back->ns == nss) {
      PetscCall(PetscArraycmp(fs, fb, 3 * nfs, &same[0]));
      PetscCall(PetscArraycmp(os, ob, 9 * nfs, &same[1]));
      PetscCall(PetscArraycmp(ss, sb, 2 * nss, &same[2]));
      PetscCall(PetscArraycmp(oss, osb, 6 * nss, &same[3]));
    }
    CHECK(rank > 0 || (same[0] && same[1] && same[2] && same[3]), "%s: the gathered faces or segments are not the serial ones in their order", name);
  }
  PetscCall(ErmMeshDestroy(&back));
  PetscCall(ErmMeshDestroy(&dist));
  PetscCall(ErmMeshDestroy(&serial));
  PetscCall(PetscFree4(gs, gd, hs, hd));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A mesh held undistributed on several ranks is refused by the solvers, with the layout error */
static PetscErrorCode CheckUndistributedRefused(void)
{
  ErmMesh        m;
  ErmEnergy      energy;
  ErmRelax       relax;
  ErmStability   stab;
  PetscErrorCode ierr_relax, ierr_stab;
  PetscMPIInt    size;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_size(PETSC_COMM_WORLD, &size));
  if (size == 1) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(SheetWithEverything(PETSC_COMM_WORLD, &m));
  PetscCall(ErmEnergyCreate(m, &energy));
  PetscCall(ErmEnergySetFromOptions(energy));
  PetscCall(ErmRelaxCreate(energy, &relax));
  PetscCall(ErmStabilityCreate(energy, &stab));
  PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
  ierr_relax = ErmRelaxSolve(relax);
  ierr_stab  = ErmStabilitySolve(stab);
  PetscCall(PetscPopErrorHandler());
  CHECK(ierr_relax == PETSC_ERR_ARG_WRONGSTATE, "ErmRelaxSolve on an undistributed mesh returned %d", (int)ierr_relax);
  CHECK(ierr_stab == PETSC_ERR_ARG_WRONGSTATE, "ErmStabilitySolve on an undistributed mesh returned %d", (int)ierr_stab);
  PetscCall(ErmStabilityDestroy(&stab));
  PetscCall(ErmRelaxDestroy(&relax));
  PetscCall(ErmEnergyDestroy(&energy));
  PetscCall(ErmMeshDestroy(&m));
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  PetscCall(ErmInitialize());
  PetscCall(PetscOptionsSetValue(NULL, "-kappa", "1.3"));
  PetscCall(PetscOptionsSetValue(NULL, "-kappa_G", "-0.7"));
  PetscCall(PetscOptionsSetValue(NULL, "-mu", "0.4"));
  PetscCall(PetscOptionsSetValue(NULL, "-gamma", "0.6"));
  PetscCall(PetscOptionsSetValue(NULL, "-tubule_gamma", "1.1"));
  PetscCall(Compare("sheet+hole+tubules", SheetWithEverything));
  PetscCall(PetscOptionsSetValue(NULL, "-pressure", "0.9"));
  PetscCall(Compare("schwarzp+pressure", SchwarzP));
  CHECK(selfavoidEnergy == 0, "self-avoidance built without -B");
  PetscCall(PetscOptionsClearValue(NULL, "-pressure"));
  PetscCall(PetscOptionsSetValue(NULL, "-B", "0.8"));
  PetscCall(PetscOptionsSetValue(NULL, "-Delta", "0.3"));
  PetscCall(PetscOptionsSetValue(NULL, "-selfavoid_cutoff", "0.9"));
  PetscCall(Compare("schwarzp+selfavoid", SchwarzP));
  CHECK(selfavoidEnergy != 0, "self-avoidance found no contact on Schwarz P (energy %g)", (double)selfavoidEnergy);
  onlyTerm = "selfavoid"; /* alone, so its share is not hidden under bending */
  PetscCall(Compare("schwarzp selfavoid only", SchwarzP));
  PetscCall(PetscOptionsSetValue(NULL, "-Delta", "0.8"));
  PetscCall(PetscOptionsSetValue(NULL, "-selfavoid_cutoff", "1.5"));
  PetscCall(Compare("flat stack selfavoid", FlatStack));
  CHECK(selfavoidEnergy != 0, "self-avoidance found no image on the flat stack");
  onlyTerm = NULL;
  PetscCall(PetscOptionsClearValue(NULL, "-B"));
  /* -ordering metis renumbers each part (also on one rank): the same numbers, in the old order */
  PetscCall(PetscOptionsSetValue(NULL, "-ordering", "metis"));
  PetscCall(Compare("sheet, metis order", SheetWithEverything));
  {
    ErmMesh  m;
    PetscInt n, moved = 0, *orig;
    PetscCall(SheetWithEverything(PETSC_COMM_WORLD, &m));
    PetscCall(ErmMeshDistribute(&m));
    PetscCall(ErmMeshGetSizes(m, NULL, NULL, NULL, NULL));
    n = m->nv_owned;
    PetscCall(PetscMalloc1(n + 1, &orig));
    PetscCall(ErmMeshGetOriginalNumbers(m, orig));
    for (PetscInt v = 0; v < n; v++) moved += orig[v] != m->vstart + v;
    PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &moved, 1, MPIU_INT, MPI_SUM, PETSC_COMM_WORLD));
    CHECK(m->distributed && moved > 0, "-ordering metis left the numbering unchanged");
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "-ordering metis moved %" PetscInt_FMT " vertices\n", moved));
    PetscCall(PetscFree(orig));
    PetscCall(ErmMeshDestroy(&m));
  }
  PetscCall(PetscOptionsClearValue(NULL, "-ordering"));
  PetscCall(CheckUndistributedRefused());
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s: %d failures\n", nfail ? "FAILED" : "PASSED", nfail));
  PetscCall(PetscFinalize());
  return nfail ? 1 : 0;
}
