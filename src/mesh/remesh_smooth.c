/* Tangential smoothing of the working copy (the last step of ErmMeshRemesh). */
#include "remeshimpl.h"

/* ------------------------------------------------------------------ smoothing */

/* Gauss-Seidel sweeps: interior vertices move toward the area-weighted centroid of their faces,
   with the normal component removed; edge vertices toward the midpoint of their two boundary
   neighbours, along the boundary tangent; fixed, tubule and junction vertices stay. A move that
   would turn a face over is halved (up to 4 times) or dropped. */
PetscErrorCode RMSmooth(RM *r, PetscInt iters, PetscReal step, PetscReal cos_fold, PetscReal *dmax, PetscReal *drms, PetscInt *nmoved)
{
  PetscReal *x0;
  PetscInt   fan[RM_MAXRING];
  uint8_t   *moved;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(3 * r->nv + 1, &x0));
  PetscCall(PetscCalloc1(r->nv + 1, &moved));
  if (r->nv) PetscCall(PetscArraycpy(x0, r->x, 3 * r->nv));
  for (PetscInt it = 0; it < iters; it++)
    for (PetscInt v = 0; v < r->nv; v++) {
      PetscInt  nfan;
      PetscReal disp[3] = {0, 0, 0}, xv[3], nrm[3] = {0, 0, 0}, nold[RM_MAXRING][3];
      int       pri = RMPriority(r, v);
      if (r->dead[v] || !(r->flags[v] & ERM_VERTEX_SHEET) || pri > 1) continue;
      nfan = RMFan(r, v, fan, RM_MAXRING);
      if (nfan <= 0) continue;
      for (int d = 0; d < 3; d++) xv[d] = r->x[3 * v + d];
      if (pri == 0) {
        PetscReal c[3] = {0, 0, 0}, A = 0;
        for (PetscInt i = 0; i < nfan; i++) {
          const PetscInt h = fan[i];
          int            s[3];
          PetscReal      p[3][3], n[3], a;
          for (int d = 0; d < 3; d++) s[d] = -r->fo[3 * h + d]; /* v's corner at offset 0 */
          RMCorner(r, h, s, p[0]);
          RMCorner(r, ErmHalfedgeNext(h), s, p[1]);
          RMCorner(r, ErmHalfedgePrev(h), s, p[2]);
          TriNormal(p[0], p[1], p[2], n);
          a = 0.5 * Norm(n);
          for (int d = 0; d < 3; d++) {
            c[d] += a * (p[0][d] + p[1][d] + p[2][d]) / 3;
            nrm[d] += n[d];
          }
          A += a;
        }
        if (!(A > 0) || !(Norm(nrm) > 0)) continue;
        for (int d = 0; d < 3; d++) {
          disp[d] = c[d] / A - xv[d];
        }
        {
          PetscReal nn = Norm(nrm), dn;
          for (int d = 0; d < 3; d++) nrm[d] /= nn;
          dn = erm_kern_dot(disp, nrm);
          for (int d = 0; d < 3; d++) disp[d] -= dn * nrm[d];
        }
      } else {
        /* the boundary neighbours: head of the outgoing boundary half-edge, tail of the incoming one */
        const PetscInt hout = fan[0], hin = ErmHalfedgePrev(fan[nfan - 1]);
        PetscReal      pn[3], pp[3], tg[3], tt, dt;
        int            s1[3], s2[3];
        if (r->twin[hout] >= 0 || r->twin[hin] >= 0) continue;
        for (int d = 0; d < 3; d++) {
          s1[d] = -r->fo[3 * hout + d];
          s2[d] = -r->fo[3 * fan[nfan - 1] + d];
        }
        RMCorner(r, ErmHalfedgeNext(hout), s1, pn);
        RMCorner(r, hin, s2, pp);
        for (int d = 0; d < 3; d++) tg[d] = pn[d] - pp[d];
        tt = Norm(tg);
        if (!(tt > 0)) continue;
        for (int d = 0; d < 3; d++) {
          tg[d] /= tt;
          disp[d] = 0.5 * (pn[d] + pp[d]) - xv[d];
        }
        dt = erm_kern_dot(disp, tg);
        for (int d = 0; d < 3; d++) disp[d] = dt * tg[d];
      }
      for (PetscInt i = 0; i < nfan; i++) {
        PetscReal p[3][3];
        for (int c = 0; c < 3; c++) RMCorner(r, 3 * (fan[i] / 3) + c, NULL, p[c]);
        TriNormal(p[0], p[1], p[2], nold[i]);
      }
      for (int tries = 0; tries < 5; tries++) {
        PetscBool good = PETSC_TRUE;
        PetscReal lam  = step * PetscPowReal(0.5, (PetscReal)tries);
        for (int d = 0; d < 3; d++) r->x[3 * v + d] = xv[d] + lam * disp[d];
        for (PetscInt i = 0; i < nfan && good; i++) {
          PetscReal p[3][3], n[3];
          for (int c = 0; c < 3; c++) RMCorner(r, 3 * (fan[i] / 3) + c, NULL, p[c]);
          TriNormal(p[0], p[1], p[2], n);
          if (ErmTriangleDegenerate(p[0], p[1], p[2]) || !(erm_kern_dot(n, nold[i]) > cos_fold * Norm(n) * Norm(nold[i]))) good = PETSC_FALSE;
        }
        if (good) break;
        for (int d = 0; d < 3; d++) r->x[3 * v + d] = xv[d];
      }
      if (r->x[3 * v] != xv[0] || r->x[3 * v + 1] != xv[1] || r->x[3 * v + 2] != xv[2]) moved[v] = 1;
    }
  *dmax   = 0;
  *drms   = 0;
  *nmoved = 0;
  for (PetscInt v = 0; v < r->nv; v++) {
    PetscReal dd = Dist(&r->x[3 * v], &x0[3 * v]);
    *dmax        = PetscMax(*dmax, dd);
    *drms += dd * dd;
    *nmoved += moved[v];
  }
  *drms = r->nv ? PetscSqrtReal(*drms / r->nv) : 0;
  PetscCall(PetscFree(x0));
  PetscCall(PetscFree(moved));
  PetscFunctionReturn(PETSC_SUCCESS);
}
