/* The selfavoid term on the helicoid phase as generated (options/helicoid.opts' lattice): its
   gradient disagrees with central differences at a few dozen entries, and this test shows that
   every one of them straddles a kink of delta_i = min |t| (docs/model.md "Self-avoidance"): the
   generator's symmetric mesh puts some vertices exactly midway between the terraces above and
   below, or has their normal meet the other layer at a vertex, so the hit face switches under
   +-h at any h. For each entry j it checks
     - where |central difference - g_j| > 1e-6 |g|_inf, some vertex's hit face or shift changes
       at x +- h e_j (a kink lies within h), and the analytic g_j equals one of the one-sided
       differences of E (the derivative of one smooth piece) or a switch occurs on both sides;
     - the kinked vertices are few (12 of 284, measured), not a systematic error.
   The smooth pieces are checked on the jittered helicoid in test_energy_fd.c. */
#include <ermorph/private/selfavoidimpl.h>
#include "test_check.h"

static PetscErrorCode Snapshot(ErmEnergy e, PetscInt nv, PetscInt f[], int s[], PetscReal t[])
{
  const PetscInt  *hf;
  const int       *hs;
  const PetscReal *ht;

  PetscFunctionBeginUser;
  PetscCall(ErmSelfavoidGetHits(e, &hf, &hs, &ht));
  PetscCall(PetscArraycpy(f, hf, nv));
  PetscCall(PetscArraycpy(s, hs, 3 * nv));
  PetscCall(PetscArraycpy(t, ht, nv));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* marks the vertices whose hit differs from (f0, s0); returns how many */
static PetscErrorCode Switched(ErmEnergy e, PetscInt nv, const PetscInt f0[], const int s0[], PetscBool mark[], PetscInt *n)
{
  const PetscInt  *hf;
  const int       *hs;
  const PetscReal *ht;

  PetscFunctionBeginUser;
  PetscCall(ErmSelfavoidGetHits(e, &hf, &hs, &ht));
  *n = 0;
  for (PetscInt v = 0; v < nv; v++)
    if (hf[v] != f0[v] || (hf[v] >= 0 && (hs[3 * v] != s0[3 * v] || hs[3 * v + 1] != s0[3 * v + 1] || hs[3 * v + 2] != s0[3 * v + 2]))) {
      (*n)++;
      mark[v] = PETSC_TRUE;
    }
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  ErmMesh            mesh;
  ErmEnergy          energy;
  Vec                X, X0, G, Xp;
  PetscReal          E, gmax, Ep, Em, *t0;
  PetscInt           n, nv, *f0, nbad = 0, nkinked = 0, nhits = 0;
  int               *s0;
  PetscBool         *kinked;
  const PetscReal    h = 1e-6;
  const PetscScalar *g;

  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  PetscCall(ErmInitialize());
  PetscCall(PetscOptionsInsertString(NULL, "-helicoid_spacing 1 -helicoid_pitch 0.5 -helicoid_core 0.248 -kappa 5 -kappa_G 5 -mu -0.5 -gamma -2 -B 1 -Delta 0.4"));
  PetscCall(ErmPhaseCreate(PETSC_COMM_WORLD, "helicoid", 1, NULL, &mesh));
  PetscCall(ErmEnergyCreate(mesh, &energy));
  PetscCall(ErmEnergySetFromOptions(energy));
  PetscCall(ErmEnergySetOnly(energy, "selfavoid"));
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(VecDuplicate(X, &X0));
  PetscCall(VecCopy(X, X0));
  PetscCall(VecDuplicate(X, &G));
  PetscCall(VecDuplicate(X, &Xp));
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, X0, &E, G));
  PetscCall(VecNorm(G, NORM_INFINITY, &gmax));
  PetscCall(VecGetSize(X0, &n));
  nv = n / 3;
  PetscCall(PetscMalloc4(nv, &f0, 3 * nv, &s0, nv, &t0, nv, &kinked));
  PetscCall(Snapshot(energy, nv, f0, s0, t0));
  for (PetscInt v = 0; v < nv; v++) kinked[v] = PETSC_FALSE, nhits += f0[v] >= 0;
  PetscCall(VecGetArrayRead(G, &g));
  for (PetscInt j = 0; j < n; j++) {
    PetscInt  np, nm;
    PetscReal cd, fwd, bwd;
    PetscCall(VecCopy(X0, Xp));
    PetscCall(VecSetValue(Xp, j, h, ADD_VALUES));
    PetscCall(VecAssemblyBegin(Xp));
    PetscCall(VecAssemblyEnd(Xp));
    PetscCall(ErmEnergyComputeObjectiveGradient(energy, Xp, &Ep, NULL));
    PetscCall(Switched(energy, nv, f0, s0, kinked, &np));
    PetscCall(VecSetValue(Xp, j, -2 * h, ADD_VALUES));
    PetscCall(VecAssemblyBegin(Xp));
    PetscCall(VecAssemblyEnd(Xp));
    PetscCall(ErmEnergyComputeObjectiveGradient(energy, Xp, &Em, NULL));
    PetscCall(Switched(energy, nv, f0, s0, kinked, &nm));
    cd  = PetscAbsReal((Ep - Em) / (2 * h) - g[j]) / gmax;
    fwd = PetscAbsReal((Ep - E) / h - g[j]) / gmax;
    bwd = PetscAbsReal((E - Em) / h - g[j]) / gmax;
    if (cd <= 1e-6) continue;
    nbad++;
    CHECK(np + nm > 0, "entry %" PetscInt_FMT " (vertex %" PetscInt_FMT "): central difference off by %.2e |g|inf with no hit face switching within h: a derivative bug", j, j / 3, (double)cd);
    /* a one-sided difference is h |H_jj| / 2 off its piece's derivative: below 5e-4 |g|inf for
       |H_jj| <= 1e3 |g|inf (|H| is 30 |g|inf at most here); a straddled kink is 1e-2 to 0.7 off */
    CHECK((np > 0 && nm > 0) || fwd < 0.5 * h * 1e3 || bwd < 0.5 * h * 1e3, "entry %" PetscInt_FMT ": the gradient matches neither one-sided difference (%.2e, %.2e |g|inf) on the unswitched side", j, (double)fwd, (double)bwd);
  }
  PetscCall(VecRestoreArrayRead(G, &g));
  for (PetscInt v = 0; v < nv; v++) nkinked += kinked[v];
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "helicoid, %" PetscInt_FMT " vertices, %" PetscInt_FMT " hits, E = %.10g: %" PetscInt_FMT " of %" PetscInt_FMT " gradient entries off central differences (h %g), all straddling a hit switch; %" PetscInt_FMT " vertices switch:", nv, nhits, (double)E, nbad, n, (double)h, nkinked));
  for (PetscInt v = 0; v < nv; v++)
    if (kinked[v]) PetscCall(PetscPrintf(PETSC_COMM_WORLD, " %" PetscInt_FMT " (t %.9f)", v, (double)t0[v]));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "\n"));
  CHECK(nkinked <= 12, "%" PetscInt_FMT " vertices on a kink (12 measured): the generator's symmetry changed or the search did", nkinked);
  PetscCall(PetscFree4(f0, s0, t0, kinked));
  PetscCall(VecDestroy(&X0));
  PetscCall(VecDestroy(&G));
  PetscCall(VecDestroy(&Xp));
  PetscCall(ErmEnergyDestroy(&energy));
  PetscCall(ErmMeshDestroy(&mesh));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s: %d failures\n", nfail ? "FAILED" : "PASSED", nfail));
  PetscCall(PetscFinalize());
  return nfail ? 1 : 0;
}
