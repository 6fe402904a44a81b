/* The special conformal fields: with translations, rotations and the dilation, the infinitesimal
   Moebius maps, which leave the Willmore energy of a closed surface unchanged (ErmEnergyIsMoebiusInvariant).
   Plain C11, no PETSc.

   The map x -> (x - t |x|^2 e_b) / (1 - 2 t x_b + t^2 |x|^2) (an inversion, a translation by t e_b
   and the inversion again) has the derivative v_b(x) = 2 x_b x - |x|^2 e_b at t = 0, x relative
   to the map's centre. On a round sphere about that centre v_b . n = R x_b: a translation's normal
   part, so the sphere has no conformal mode of its own. */
#ifndef ERMORPH_KERNELS_CONFORMAL_H
#define ERMORPH_KERNELS_CONFORMAL_H

static inline void ErmConformalField(const double x[3], int b, double v[3])
{
  const double xx = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
  for (int d = 0; d < 3; d++) v[d] = 2 * x[b] * x[d] - (d == b ? xx : 0);
}

#endif
