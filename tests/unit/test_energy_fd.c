/* Every energy term alone and their sum: gradient against central differences of the energy,
   Hessian against central differences of the gradient and against MatFDColoring; invariance
   under translation and lattice shifts. Meshes: a jittered bumpy periodic sheet with a hole
   (free edges), a tubule loop wrapping in z with a junction on the hole, and a closed octahedron. */
#include <ermorph/private/energyimpl.h>
#include "test_check.h"
#include "test_fd.h"
#include "test_meshes.h"


/* Gradient and Hessian of the active terms against central differences. */
static PetscErrorCode CheckTerm(ErmEnergy energy, ErmMesh mesh, const char *label)
{
  ErmFDErrors r;

  PetscFunctionBeginUser;
  PetscCall(ErmFDCheck(energy, mesh, 1e-5, &r));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%-28s E = %-14.8g |g|inf = %-10.4g grad rel err %.2e  Hessian rel err %.2e (|H|_F %.4g), MatFDColoring %.2e\n", label, (double)r.E, (double)r.gmax, (double)r.gerr, (double)r.herr, (double)r.hnorm, (double)r.fdnorm));
  CHECK(r.gerr < 1e-6, "%s: gradient relative error %g >= 1e-6", label, (double)r.gerr);
  CHECK(r.herr < 1e-5, "%s: Hessian relative error %g >= 1e-5", label, (double)r.herr);
  CHECK(r.fdnorm < 1e-5, "%s: MatFDColoring Hessian relative error %g", label, (double)r.fdnorm);
  CHECK(r.rerr <= 1e-14, "%s: the Hessian assembled again into the same matrix differs by %g (relative)", label, (double)r.rerr);
  CHECK(PetscIsNormalReal(r.E) || r.E == 0, "%s: energy not finite", label);
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Translation and lattice-shift invariance of the total energy. */
static PetscErrorCode CheckInvariance(ErmEnergy energy, ErmMesh mesh, const char *label)
{
  Vec       X, X0, Xt;
  PetscReal E0, E1, E2;
  PetscInt  k[3] = {1, -1, 1}, nv;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(VecDuplicate(X, &X0));
  PetscCall(VecCopy(X, X0));
  PetscCall(VecDuplicate(X, &Xt));
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, X0, &E0, NULL));
  {
    PetscScalar *x;
    PetscCall(VecCopy(X0, Xt));
    PetscCall(VecGetArray(Xt, &x));
    PetscCall(VecGetLocalSize(Xt, &nv));
    for (PetscInt i = 0; i < nv; i++) x[i] += 0.123 + 0.01 * (i % 3);
    PetscCall(VecRestoreArray(Xt, &x));
  }
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, Xt, &E1, NULL));
  CHECK(PetscAbsReal(E1 - E0) <= 1e-12 * PetscMax(1, PetscAbsReal(E0)), "%s: translation changes the energy %.15g -> %.15g", label, (double)E0, (double)E1);
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, X0, &E0, NULL));
  if (mesh->periodic[0] && mesh->nv > 3) {
    PetscCall(ErmMeshShiftVertex(mesh, 3, k));
    PetscCall(ErmMeshGetCoordinates(mesh, &X));
    PetscCall(ErmEnergyComputeObjectiveGradient(energy, X, &E2, NULL));
    CHECK(PetscAbsReal(E2 - E0) <= 1e-12 * PetscMax(1, PetscAbsReal(E0)), "%s: lattice shift changes the energy %.15g -> %.15g", label, (double)E0, (double)E2);
    k[0] = -k[0], k[1] = -k[1], k[2] = -k[2];
    PetscCall(ErmMeshShiftVertex(mesh, 3, k));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%-28s invariant under translation (|dE| %.1e) and lattice shift (|dE| %.1e)\n", label, (double)PetscAbsReal(E1 - E0), (double)PetscAbsReal(E2 - E0)));
  } else {
    /* no periodic direction: rotation invariance too */
    const PetscReal a = 0.7, b = -1.1, ca = PetscCosReal(a), sa = PetscSinReal(a), cb = PetscCosReal(b), sb = PetscSinReal(b);
    const PetscReal Rm[3][3] = {{ca, -sa * cb, sa * sb}, {sa, ca * cb, -ca * sb}, {0, sb, cb}};
    PetscScalar    *x;
    PetscCall(VecCopy(X0, Xt));
    PetscCall(VecGetArray(Xt, &x));
    PetscCall(VecGetLocalSize(Xt, &nv));
    for (PetscInt i = 0; i < nv; i += 3) {
      PetscReal y[3] = {x[i], x[i + 1], x[i + 2]};
      for (int r = 0; r < 3; r++) x[i + r] = Rm[r][0] * y[0] + Rm[r][1] * y[1] + Rm[r][2] * y[2];
    }
    PetscCall(VecRestoreArray(Xt, &x));
    PetscCall(ErmEnergyComputeObjectiveGradient(energy, Xt, &E2, NULL));
    CHECK(PetscAbsReal(E2 - E0) <= 1e-12 * PetscMax(1, PetscAbsReal(E0)), "%s: rotation changes the energy %.15g -> %.15g", label, (double)E0, (double)E2);
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%-28s invariant under translation (|dE| %.1e) and rotation (|dE| %.1e)\n", label, (double)PetscAbsReal(E1 - E0), (double)PetscAbsReal(E2 - E0)));
  }
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, X0, &E0, NULL));
  PetscCall(VecDestroy(&X0));
  PetscCall(VecDestroy(&Xt));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode RunMesh(ErmMesh mesh, const char *name)
{
  ErmEnergy          energy;
  PetscInt           nterms;
  const char *const *names;

  PetscFunctionBeginUser;
  PetscCall(ErmEnergyCreate(mesh, &energy));
  PetscCall(ErmEnergySetFromOptions(energy));
  PetscCall(ErmEnergyGetTermNames(energy, &nterms, &names));
  for (PetscInt i = 0; i < nterms; i++) {
    PetscBool built;
    PetscReal E;
    char      label[64];
    PetscCall(ErmEnergyGetTermEnergy(energy, names[i], &built, &E));
    if (!built) continue;
    PetscCall(ErmEnergySetOnly(energy, names[i]));
    PetscCall(PetscSNPrintf(label, sizeof(label), "%s/%s", name, names[i]));
    PetscCall(CheckTerm(energy, mesh, label));
  }
  PetscCall(ErmEnergySetOnly(energy, NULL));
  {
    char label[64];
    PetscCall(PetscSNPrintf(label, sizeof(label), "%s/total", name));
    PetscCall(CheckTerm(energy, mesh, label));
    PetscCall(CheckInvariance(energy, mesh, label));
  }
  PetscCall(ErmEnergyDestroy(&energy));
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  ErmMesh mesh;

  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  PetscCall(PetscOptionsSetValue(NULL, "-kappa", "1.3"));
  PetscCall(PetscOptionsSetValue(NULL, "-kappa_G", "-0.7"));
  PetscCall(PetscOptionsSetValue(NULL, "-mu", "0.4"));
  PetscCall(PetscOptionsSetValue(NULL, "-gamma", "0.6"));
  PetscCall(PetscOptionsSetValue(NULL, "-tubule_gamma", "1.1"));
  PetscCall(PetscOptionsSetValue(NULL, "-tubule_bending_kappa", "0.8"));
  PetscCall(PetscOptionsSetValue(NULL, "-edge_bending_kappa", "0.7"));
  PetscCall(PetscOptionsSetValue(NULL, "-edge_bending_curvature", "0.3"));

  PetscCall(BuildSheet(PETSC_COMM_WORLD, &mesh, PETSC_TRUE, PETSC_TRUE));
  PetscCall(RunMesh(mesh, "sheet+hole+tubules"));
  PetscCall(ErmMeshDestroy(&mesh));

  PetscCall(BuildSheet(PETSC_COMM_WORLD, &mesh, PETSC_FALSE, PETSC_FALSE));
  PetscCall(RunMesh(mesh, "closed periodic sheet"));
  PetscCall(ErmMeshDestroy(&mesh));

  /* the helicoid phase (free edges, the core boundary) jittered and remeshed: irregular valences
     and uneven faces, where the bending Hessian's round-off matters most (docs/benchmarks.md) */
  {
    ErmMesh         helicoid;
    ErmRemeshParams rp;
    ErmRemeshStats  st;
    Vec             X;
    PetscRandom     rnd;
    PetscCall(ErmInitialize());
    PetscCall(ErmPhaseCreate(PETSC_COMM_WORLD, "helicoid", 1, NULL, &helicoid));
    PetscCall(ErmMeshGetCoordinates(helicoid, &X));
    PetscCall(PetscRandomCreate(PETSC_COMM_WORLD, &rnd));
    PetscCall(PetscRandomSetInterval(rnd, -0.02, 0.02));
    PetscCall(PetscRandomSetSeed(rnd, 11));
    PetscCall(PetscRandomSeed(rnd));
    {
      Vec dX;
      PetscCall(VecDuplicate(X, &dX));
      PetscCall(VecSetRandom(dX, rnd));
      PetscCall(VecAXPY(X, 1, dX));
      PetscCall(VecDestroy(&dX));
    }
    PetscCall(PetscRandomDestroy(&rnd));
    PetscCall(ErmRemeshParamsDefault(&rp));
    rp.split_length    = 1.3;
    rp.collapse_length = 0.6;
    PetscCall(ErmMeshRemesh(helicoid, &rp, &mesh, &st));
    PetscCall(ErmMeshDestroy(&helicoid));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "helicoid remeshed: %" PetscInt_FMT " -> %" PetscInt_FMT " vertices, %" PetscInt_FMT " flips, %" PetscInt_FMT " splits, %" PetscInt_FMT " collapses, min angle %.1f deg\n", st.nv_before, st.nv_after, st.flips, st.splits, st.collapses, (double)st.min_angle_after));
    CHECK(st.flips > 0 && st.splits + st.collapses > 0, "helicoid: the remesh changed nothing (%" PetscInt_FMT " flips, %" PetscInt_FMT " splits, %" PetscInt_FMT " collapses)", st.flips, st.splits, st.collapses);
    PetscCall(RunMesh(mesh, "helicoid (remeshed)"));
    PetscCall(ErmMeshDestroy(&mesh));
  }

  /* pressure in a periodic cell: Schwarz P divides the cell (jittered, so no symmetry helps) */
  PetscCall(PetscOptionsSetValue(NULL, "-pressure", "0.9"));
  {
    ErmSurfaceParams sp;
    PetscCall(ErmInitialize());
    PetscCall(ErmSurfaceParamsDefault(&sp));
    sp.refine = 1;
    sp.jitter = 0.2;
    PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "schwarzp", &sp, &mesh));
    PetscCall(RunMesh(mesh, "schwarzp (periodic volume)"));
    PetscCall(ErmMeshDestroy(&mesh));
  }

  PetscCall(BuildOctahedron(PETSC_COMM_WORLD, &mesh));
  PetscCall(RunMesh(mesh, "octahedron"));
  PetscCall(ErmMeshDestroy(&mesh));

  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s: %d failures\n", nfail ? "FAILED" : "PASSED", nfail));
  PetscCall(PetscFinalize());
  return nfail ? 1 : 0;
}
