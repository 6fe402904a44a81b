/* Finite-difference checks of the energy at X0, shared by the derivative tests:
   gerr  = max_j |(E(X0 + h e_j) - E(X0 - h e_j)) / 2h - g_j| / |g|_inf,
   herr  = |H_fd - H|_F / |H|_F with H_fd from central differences of the analytic gradient,
           inserted into H's preallocated pattern (so a missing coupling is an error),
   fdnorm: the same against MatFDColoring (ErmEnergyComputeHessianFD),
   rerr  = |H2 - H|_F / |H|_F with H2 the Hessian assembled again into the same matrix (a serial AIJ
           matrix then takes the preassembled rows by copy, src/energy/hessasm.c).
   Restores the mesh to X0. */
#ifndef ERM_TEST_FD_H
#define ERM_TEST_FD_H

#include <ermorph/private/energyimpl.h>

typedef struct {
  PetscReal E, gmax, gerr, hnorm, herr, fdnorm, rerr;
} ErmFDErrors;

static inline PetscErrorCode ErmFDCheck(ErmEnergy energy, ErmMesh mesh, PetscReal step, ErmFDErrors *r)
{
  Vec       X, X0, G, Gp, Gm, col;
  Mat       H, Hfd;
  PetscReal Ep, Em;
  PetscInt  n;

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(r, sizeof(*r)));
  PetscCall(ErmMeshGetCoordinates(mesh, &X));
  PetscCall(VecDuplicate(X, &X0));
  PetscCall(VecCopy(X, X0));
  PetscCall(VecDuplicate(X, &G));
  PetscCall(VecDuplicate(X, &Gp));
  PetscCall(VecDuplicate(X, &Gm));
  PetscCall(VecDuplicate(X, &col));
  PetscCall(ErmEnergyComputeObjectiveGradient(energy, X0, &r->E, G));
  PetscCall(VecNorm(G, NORM_INFINITY, &r->gmax));
  PetscCall(VecGetSize(X0, &n));
  PetscCall(ErmEnergyCreateHessianMatrix(energy, &H));
  PetscCall(ErmEnergyComputeHessian(energy, X0, H));
  PetscCall(MatDuplicate(H, MAT_COPY_VALUES, &Hfd));
  PetscCall(ErmEnergyComputeHessian(energy, X0, H));
  PetscCall(MatAXPY(Hfd, -1, H, DIFFERENT_NONZERO_PATTERN));
  PetscCall(MatNorm(Hfd, NORM_FROBENIUS, &r->rerr));
  PetscCall(MatDestroy(&Hfd));
  PetscCall(MatDuplicate(H, MAT_DO_NOT_COPY_VALUES, &Hfd));
  for (PetscInt j = 0; j < n; j++) {
    Vec         Xp;
    PetscScalar gj;
    PetscCall(VecDuplicate(X0, &Xp));
    PetscCall(VecCopy(X0, Xp));
    PetscCall(VecSetValue(Xp, j, step, ADD_VALUES));
    PetscCall(VecAssemblyBegin(Xp));
    PetscCall(VecAssemblyEnd(Xp));
    PetscCall(ErmEnergyComputeObjectiveGradient(energy, Xp, &Ep, Gp));
    PetscCall(VecSetValue(Xp, j, -2 * step, ADD_VALUES));
    PetscCall(VecAssemblyBegin(Xp));
    PetscCall(VecAssemblyEnd(Xp));
    PetscCall(ErmEnergyComputeObjectiveGradient(energy, Xp, &Em, Gm));
    PetscCall(VecDestroy(&Xp));
    PetscCall(VecGetValues(G, 1, &j, &gj));
    r->gerr = PetscMax(r->gerr, PetscAbsReal((Ep - Em) / (2 * step) - gj));
    PetscCall(VecWAXPY(col, -1, Gm, Gp));
    PetscCall(VecScale(col, 1 / (2 * step)));
    {
      const PetscScalar *c;
      PetscCall(VecGetArrayRead(col, &c));
      for (PetscInt i = 0; i < n; i++)
        if (c[i] != 0) PetscCall(MatSetValue(Hfd, i, j, c[i], INSERT_VALUES));
      PetscCall(VecRestoreArrayRead(col, &c));
    }
  }
  PetscCall(MatAssemblyBegin(Hfd, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(Hfd, MAT_FINAL_ASSEMBLY));
  PetscCall(MatNorm(H, NORM_FROBENIUS, &r->hnorm));
  PetscCall(MatAXPY(Hfd, -1, H, SUBSET_NONZERO_PATTERN));
  PetscCall(MatNorm(Hfd, NORM_FROBENIUS, &r->herr));
  r->gerr /= PetscMax(r->gmax, 1e-300);
  r->herr /= PetscMax(r->hnorm, 1e-300);
  r->rerr /= PetscMax(r->hnorm, 1e-300);
  PetscCall(MatDestroy(&Hfd));
  PetscCall(MatDuplicate(H, MAT_DO_NOT_COPY_VALUES, &Hfd));
  PetscCall(ErmEnergyComputeHessianFD(energy, X0, Hfd));
  PetscCall(MatAXPY(Hfd, -1, H, SAME_NONZERO_PATTERN));
  PetscCall(MatNorm(Hfd, NORM_FROBENIUS, &r->fdnorm));
  r->fdnorm /= PetscMax(r->hnorm, 1e-300);
  PetscCall(ErmMeshSetCoordinates(mesh, X0));
  PetscCall(MatDestroy(&H));
  PetscCall(MatDestroy(&Hfd));
  PetscCall(VecDestroy(&X0));
  PetscCall(VecDestroy(&G));
  PetscCall(VecDestroy(&Gp));
  PetscCall(VecDestroy(&Gm));
  PetscCall(VecDestroy(&col));
  PetscFunctionReturn(PETSC_SUCCESS);
}

#endif
