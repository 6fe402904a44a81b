/* The self-avoidance energy is a function of the current mesh only (issue 14, item 1): a relaxed
   scene whose layers start out of reach (so a term decided at the start shape stayed out) and end
   within the cutoff; its final mesh written to HDF5, read back and evaluated afresh must give the
   relaxation's energy to rounding, and the selfavoid term must equal a brute-force sum over every
   face copy (no cell list, no DDA walk). */
#include <ermorph.h>
#include "test_check.h"
#include "test_eval.h"

/* 4 B sum_i A_i phi(delta_i), phi(t) = (Delta/t)^12 - (Delta/t)^6 (MODEL.md), delta_i the smallest
   |t| of x_i + t n_i on any face copy (f, s), s in [-S, S]^3 along periodic axes, |t| <= c, not
   touching i's first ring (-selfavoid_exclude 2): O(N^2) on one rank. */
static PetscErrorCode BruteForce(ErmMesh m, PetscReal B, PetscReal Delta, PetscReal c, PetscReal *E, PetscInt *nhit)
{
  PetscInt           nv, nf, S[3];
  const PetscInt    *fv;
  const ErmOffset   *fo;
  const uint8_t     *flags;
  const PetscScalar *x;
  PetscReal          L[3];
  PetscBool          per[3];
  Vec                X;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetSizes(m, &nv, &nf, NULL, NULL));
  PetscCall(ErmMeshGetFaces(m, &fv, &fo));
  PetscCall(ErmMeshGetVertexFlags(m, &flags));
  PetscCall(ErmMeshGetCell(m, L, per));
  PetscCall(ErmMeshGetCoordinates(m, &X));
  PetscCall(VecGetArrayRead(X, &x));
  for (int d = 0; d < 3; d++) S[d] = per[d] ? (PetscInt)PetscCeilReal(c / L[d]) + 1 : 0;
  *E    = 0;
  *nhit = 0;
  for (PetscInt i = 0; i < nv; i++) {
    PetscReal n[3] = {0, 0, 0}, A = 0, best = PETSC_MAX_REAL, nn;
    PetscInt  nring = 0, ring_v[256];
    int       ring_o[256][3];
    if (!(flags[i] & ERM_VERTEX_SHEET)) continue;
    for (PetscInt f = 0; f < nf; f++)
      for (int k = 0; k < 3; k++) {
        PetscReal p[3][3], u[3], w[3];
        if (fv[3 * f + k] != i) continue;
        for (int j = 0; j < 3; j++) { /* corners relative to i's copy, the first ring's offsets */
          for (int d = 0; d < 3; d++) p[j][d] = x[3 * fv[3 * f + j] + d] + L[d] * (fo[9 * f + 3 * j + d] - fo[9 * f + 3 * k + d]);
          PetscCheck(nring < 256, PETSC_COMM_SELF, PETSC_ERR_SUP, "vertex degree too high for the test");
          ring_v[nring] = fv[3 * f + j];
          for (int d = 0; d < 3; d++) ring_o[nring][d] = fo[9 * f + 3 * j + d] - fo[9 * f + 3 * k + d];
          nring++;
        }
        for (int d = 0; d < 3; d++) u[d] = p[1][d] - p[0][d], w[d] = p[2][d] - p[0][d];
        n[0] += u[1] * w[2] - u[2] * w[1];
        n[1] += u[2] * w[0] - u[0] * w[2];
        n[2] += u[0] * w[1] - u[1] * w[0];
        A += 0.5 * PetscSqrtReal(PetscSqr(u[1] * w[2] - u[2] * w[1]) + PetscSqr(u[2] * w[0] - u[0] * w[2]) + PetscSqr(u[0] * w[1] - u[1] * w[0])) / 3;
      }
    nn = PetscSqrtReal(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int d = 0; d < 3; d++) n[d] /= nn;
    for (PetscInt f = 0; f < nf; f++)
      for (PetscInt s0 = -S[0]; s0 <= S[0]; s0++)
        for (PetscInt s1 = -S[1]; s1 <= S[1]; s1++)
          for (PetscInt s2 = -S[2]; s2 <= S[2]; s2++) {
            const PetscInt s[3] = {s0, s1, s2};
            PetscReal      q[3][3], u[3], w[3], N[3], r[3], Q, t, y[3], b1, b2, uu, uw, ww, yu, yw, den;
            PetscBool      near = PETSC_FALSE;
            for (int j = 0; j < 3 && !near; j++)
              for (PetscInt z = 0; z < nring && !near; z++)
                if (ring_v[z] == fv[3 * f + j] && ring_o[z][0] == fo[9 * f + 3 * j] + s[0] && ring_o[z][1] == fo[9 * f + 3 * j + 1] + s[1] && ring_o[z][2] == fo[9 * f + 3 * j + 2] + s[2]) near = PETSC_TRUE;
            if (near) continue;
            for (int j = 0; j < 3; j++)
              for (int d = 0; d < 3; d++) q[j][d] = x[3 * fv[3 * f + j] + d] + L[d] * (fo[9 * f + 3 * j + d] + s[d]);
            for (int d = 0; d < 3; d++) u[d] = q[1][d] - q[0][d], w[d] = q[2][d] - q[0][d], r[d] = q[0][d] - x[3 * i + d];
            N[0] = u[1] * w[2] - u[2] * w[1];
            N[1] = u[2] * w[0] - u[0] * w[2];
            N[2] = u[0] * w[1] - u[1] * w[0];
            Q    = n[0] * N[0] + n[1] * N[1] + n[2] * N[2];
            if (PetscAbsReal(Q) <= 1e-12 * PetscSqrtReal(N[0] * N[0] + N[1] * N[1] + N[2] * N[2])) continue;
            t = (r[0] * N[0] + r[1] * N[1] + r[2] * N[2]) / Q;
            if (PetscAbsReal(t) > c || PetscAbsReal(t) >= best) continue;
            /* barycentric coordinates of the crossing in (q0; u, w) */
            for (int d = 0; d < 3; d++) y[d] = x[3 * i + d] + t * n[d] - q[0][d];
            uu  = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
            uw  = u[0] * w[0] + u[1] * w[1] + u[2] * w[2];
            ww  = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
            yu  = y[0] * u[0] + y[1] * u[1] + y[2] * u[2];
            yw  = y[0] * w[0] + y[1] * w[1] + y[2] * w[2];
            den = uu * ww - uw * uw;
            b1  = (ww * yu - uw * yw) / den;
            b2  = (uu * yw - uw * yu) / den;
            if (b1 < -1e-12 || b2 < -1e-12 || b1 + b2 > 1 + 1e-12) continue;
            best = PetscAbsReal(t);
          }
    if (best <= c) {
      *E += 4 * B * A * (PetscPowReal(Delta / best, 12) - PetscPowReal(Delta / best, 6));
      (*nhit)++;
    }
  }
  PetscCall(VecRestoreArrayRead(X, &x));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* relax the scene of `options`, then compare the relaxation's energy, its final mesh evaluated
   afresh, the mesh written and read back, and the brute-force selfavoid sum */
static PetscErrorCode CheckScene(const char *label, const char *options, PetscBool need_hits)
{
  const PetscReal B = 1, Delta = 0.1, c = 0.3; /* cutoff 3 Delta, the default */
  const char     *file = "selfavoid_history.h5";
  ErmScene        scene;
  ErmMesh         relaxed, loaded;
  ErmRelax        relax;
  ErmRelaxInfo    info;
  PetscReal       E0, Esa0, E1, Esa1, Eb;
  PetscInt        nhit = 0;
  PetscBool       built0, built1;

  PetscFunctionBeginUser;
  PetscCall(PetscOptionsClear(NULL));
  PetscCall(PetscOptionsInsertString(NULL, options));
  PetscCall(PetscOptionsInsertString(NULL, "-phase_refine 1 -relax_remesh 0 -kappa 5 -kappa_G 5 -B 1 -Delta 0.1 -relax_quiet -options_left no"));
  PetscCall(ErmSceneCreate(PETSC_COMM_WORLD, &scene));
  PetscCall(ErmSceneSetQuiet(scene, PETSC_TRUE));
  PetscCall(ErmSceneSetFromOptions(scene));
  PetscCall(ErmSceneRun(scene));
  PetscCall(ErmSceneGetRelax(scene, &relax));
  PetscCall(ErmRelaxGetInfo(relax, &info));
  PetscCall(ErmSceneGetMesh(scene, &relaxed));
  PetscCall(ErmTestTermEnergy(relaxed, "selfavoid", &E0, &built0, &Esa0));
  PetscCall(ErmMeshSave(relaxed, file));
  PetscCall(ErmMeshLoad(PETSC_COMM_WORLD, file, &loaded));
  PetscCall(ErmTestTermEnergy(loaded, "selfavoid", &E1, &built1, &Esa1));
  PetscCall(BruteForce(loaded, B, Delta, c, &Eb, &nhit));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s (%s): relaxation E %.15g; its mesh evaluated afresh E %.15g (selfavoid %.15g); written and read back E %.15g (selfavoid %.15g); brute force over every face copy: selfavoid %.15g (%" PetscInt_FMT " vertices within the cutoff)\n", label, info.reason, (double)info.energy, (double)E0, (double)Esa0, (double)E1, (double)Esa1, (double)Eb, nhit));
  CHECK(built0 && built1, "%s: selfavoid not built on the relaxed mesh (B = 1)", label);
  CHECK(!need_hits || (nhit > 0 && Esa1 != 0), "%s: the relaxation did not bring a layer within the cutoff: the test checks nothing", label);
  CHECK(PetscAbsReal(E0 - info.energy) <= 1e-12 * PetscAbsReal(info.energy), "%s: the relaxation's energy %.17g differs from its own final mesh evaluated afresh, %.17g", label, (double)info.energy, (double)E0);
  CHECK(PetscAbsReal(E1 - E0) <= 1e-12 * PetscAbsReal(E0), "%s: written and read back: %.17g against %.17g", label, (double)E1, (double)E0);
  CHECK(PetscAbsReal(Esa1 - Eb) <= 1e-12 * PetscAbsReal(Eb), "%s: selfavoid %.17g against the brute-force sum %.17g", label, (double)Esa1, (double)Eb);
  PetscCall(ErmMeshDestroy(&loaded));
  PetscCall(ErmSceneDestroy(&scene));
  (void)remove(file);
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  PetscCall(ErmInitialize());
  /* a droplet of radius 0.45 in a cell of 1.6, 0.7 from its images (beyond 2 cutoffs); mu < 0 grows
     it until its images repel (no volume constraint) */
  PetscCall(CheckScene("droplet", "-phase droplet -cell_size 1.6 -droplet_radius 0.45 -mu -0.3", PETSC_TRUE));
  /* the helicoid of the relaxed diagram (issue 14): its terraces come within reach during the
     relaxation; a term decided at the start shape gave -29.42 relaxed, 44075 read back */
  PetscCall(CheckScene("helicoid", "-phase helicoid -helicoid_spacing 2 -helicoid_pitch 1 -helicoid_core 0.3 -mu 2 -gamma 3", PETSC_FALSE));
  ERM_TEST_END("test_selfavoid_history");
  PetscCall(PetscFinalize());
  return nfail ? 1 : 0;
}
