/* Shared by the line and tubule terms: coef * sum of polyline segment lengths. */
#include <ermorph/private/energyimpl.h>
#include <ermorph/private/kernels/segment.h>

/* Adds coef * |q1 - q0| and its gradient for the segment between local vertices v[0], v[1]. */
PetscBool ErmLengthAdd(PetscReal coef, const PetscReal q[2][3], const PetscInt v[2], PetscReal *E, PetscReal grad[])
{
  PetscReal l, g[6];

  if (!grad) {
    l = ErmSegmentLength(q);
  } else {
    ErmSegmentLengthGradient(q, &l, g);
    for (int k = 0; k < 2; k++)
      for (int d = 0; d < 3; d++) grad[3 * v[k] + d] += coef * g[3 * k + d];
  }
  *E += coef * l;
  return l > 0 ? PETSC_TRUE : PETSC_FALSE;
}

PetscErrorCode ErmLengthAddHessian(PetscReal coef, const PetscReal q[2][3], const PetscInt v[2], Mat H)
{
  PetscReal l, g[6], Hs[36];

  PetscFunctionBeginUser;
  ErmSegmentLengthDerivatives(q, &l, g, Hs);
  for (int i = 0; i < 36; i++) Hs[i] *= coef;
  PetscCall(ErmMatAddBlocks(H, 2, v, Hs));
  PetscFunctionReturn(PETSC_SUCCESS);
}
