/* Coarsening and prolongation of the multilevel start (src/mesh/coarsen.c): Schwarz P at level 4
   (periodic, lattice offsets) and a helicoid with a fixed outer rim and a free inner edge are
   coarsened about 4x; the vertex count is the target, the topology (Euler characteristic, boundary
   edges up to the collapses along them) stays, every coarse vertex sits within two fine edges of its parent (the smoothing),
   every fixed vertex survives fixed, the coarse area is within 5% of the fine one (the generator's
   Schwarz P is a polyhedron whose creases the collapses round: 3.0 -> 2.87); the zero
   displacement prolongates to zero exactly and a rigid translation to itself (1e-14); the
   piecewise-linear map (ErmMeshProlongMap) places 99% of the free vertices, within two fine edges
   (onto the coarse surface), and adds a translation exactly. The coarse mesh's smallest corner is
   at least the fine one's or the collapses' 20-degree bound, less the smoothing's and flips' slack
   (half): collapses in one batch must be independent (src/mesh/remesh_moves.c). */
#include <ermorph.h>

#include "test_check.h"

/* the smallest corner of a mesh's faces (lattice offsets applied), in degrees */
static PetscReal SmallestCorner(ErmMesh m, const PetscReal x[])
{
  const PetscInt  *fv;
  const ErmOffset *fo;
  PetscInt         nf;
  PetscReal        L[3], amin = 180;
  PetscBool        per[3];

  PetscCallAbort(PETSC_COMM_SELF, ErmMeshGetSizes(m, NULL, &nf, NULL, NULL));
  PetscCallAbort(PETSC_COMM_SELF, ErmMeshGetFaces(m, &fv, &fo));
  PetscCallAbort(PETSC_COMM_SELF, ErmMeshGetCell(m, L, per));
  for (PetscInt f = 0; f < nf; f++) {
    PetscReal p[3][3];
    for (int k = 0; k < 3; k++)
      for (int d = 0; d < 3; d++) p[k][d] = x[3 * fv[3 * f + k] + d] + L[d] * fo[9 * f + 3 * k + d];
    for (int k = 0; k < 3; k++) {
      PetscReal u[3], w[3], uw = 0, uu = 0, ww = 0;
      for (int d = 0; d < 3; d++) {
        u[d] = p[(k + 1) % 3][d] - p[k][d];
        w[d] = p[(k + 2) % 3][d] - p[k][d];
        uw += u[d] * w[d];
        uu += u[d] * u[d];
        ww += w[d] * w[d];
      }
      amin = PetscMin(amin, PetscAcosReal(PetscMax(-1.0, PetscMin(1.0, uw / PetscSqrtReal(uu * ww)))) * 180 / PETSC_PI);
    }
  }
  return amin;
}

static PetscErrorCode CheckCoarsen(const char *name, ErmMesh fine, PetscInt target)
{
  ErmMesh          coarse;
  PetscInt        *parent, nvf, nvc, nbf, nbc, chif, chic, nfixed = 0, nfixed_c = 0;
  const PetscReal *xf, *xc;
  const uint8_t   *ff, *fc;
  Vec              Xf, Xc;
  PetscReal        af, ac, *dc, *df, t[3] = {0.0123, -0.0456, 0.0789}, err0 = 0, errt = 0, L[3], dmax = 0, h = 0;
  PetscBool        per[3];
  const PetscInt  *fv;
  const ErmOffset *fo;
  PetscInt         nff;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshCoarsen(fine, target, &coarse, &parent));
  PetscCall(ErmMeshGetSizes(fine, &nvf, NULL, &nbf, NULL));
  PetscCall(ErmMeshGetSizes(coarse, &nvc, NULL, &nbc, NULL));
  PetscCall(ErmMeshGetEulerCharacteristic(fine, &chif));
  PetscCall(ErmMeshGetEulerCharacteristic(coarse, &chic));
  PetscCall(ErmMeshGetArea(fine, &af));
  PetscCall(ErmMeshGetArea(coarse, &ac));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s: %" PetscInt_FMT " -> %" PetscInt_FMT " vertices (target %" PetscInt_FMT "), boundary edges %" PetscInt_FMT " -> %" PetscInt_FMT ", area %.6f -> %.6f\n", name, nvf, nvc, target, nbf, nbc, (double)af, (double)ac));
  CHECK(nvc == target, "%s: %" PetscInt_FMT " coarse vertices, not the target %" PetscInt_FMT, name, nvc, target);
  CHECK(chic == chif, "%s: Euler characteristic %" PetscInt_FMT " -> %" PetscInt_FMT, name, chif, chic);
  CHECK((nbf == 0) == (nbc == 0) && nbc <= nbf, "%s: boundary edges %" PetscInt_FMT " -> %" PetscInt_FMT, name, nbf, nbc);
  CHECK(PetscAbsReal(ac - af) < 0.05 * af, "%s: area %g -> %g", name, (double)af, (double)ac);
  PetscCall(ErmMeshGetCoordinates(fine, &Xf));
  PetscCall(ErmMeshGetCoordinates(coarse, &Xc));
  PetscCall(VecGetArrayRead(Xf, &xf));
  PetscCall(VecGetArrayRead(Xc, &xc));
  PetscCall(ErmMeshGetCell(fine, L, per));
  PetscCall(ErmMeshGetSizes(fine, NULL, &nff, NULL, NULL));
  PetscCall(ErmMeshGetFaces(fine, &fv, &fo));
  for (PetscInt f = 0; f < nff; f++)
    for (int k = 0; k < 3; k++) {
      PetscReal l = 0;
      for (int d = 0; d < 3; d++) l += PetscSqr(xf[3 * fv[3 * f + (k + 1) % 3] + d] + L[d] * fo[9 * f + 3 * ((k + 1) % 3) + d] - xf[3 * fv[3 * f + k] + d] - L[d] * fo[9 * f + 3 * k + d]);
      h += PetscSqrtReal(l) / (3 * nff);
    }
  PetscCall(ErmMeshGetVertexFlags(fine, &ff));
  PetscCall(ErmMeshGetVertexFlags(coarse, &fc));
  for (PetscInt v = 0; v < nvf; v++) nfixed += (ff[v] & ERM_VERTEX_FIXED) ? 1 : 0;
  for (PetscInt i = 0; i < nvc; i++) {
    const PetscInt v = parent[i];
    PetscReal      dist = 0;
    for (int d = 0; d < 3; d++) {
      PetscReal t = xc[3 * i + d] - xf[3 * v + d];
      if (per[d]) t -= L[d] * PetscFloorReal(t / L[d] + 0.5);
      dist += t * t;
    }
    dmax = PetscMax(dmax, PetscSqrtReal(dist));
    CHECK(!(ff[v] & ERM_VERTEX_FIXED) == !(fc[i] & ERM_VERTEX_FIXED), "%s: the fixed flag of vertex %" PetscInt_FMT " changed", name, v);
    nfixed_c += (fc[i] & ERM_VERTEX_FIXED) ? 1 : 0;
  }
  {
    const PetscReal af_min = SmallestCorner(fine, xf), ac_min = SmallestCorner(coarse, xc);
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s: smallest corner %.2f -> %.2f degrees\n", name, (double)af_min, (double)ac_min));
    CHECK(ac_min >= 0.5 * PetscMin(af_min, 20.0), "%s: smallest corner %g -> %g degrees", name, (double)af_min, (double)ac_min);
  }
  CHECK(dmax < 2 * h, "%s: a coarse vertex is %g from its parent, more than two fine mean edge lengths %g", name, (double)dmax, (double)h);
  CHECK(nfixed_c == nfixed, "%s: %" PetscInt_FMT " fixed vertices, %" PetscInt_FMT " of them left", name, nfixed, nfixed_c);
  PetscCall(VecRestoreArrayRead(Xf, &xf));
  PetscCall(VecRestoreArrayRead(Xc, &xc));
  PetscCall(PetscMalloc2(3 * nvc, &dc, 3 * nvf, &df));
  for (PetscInt i = 0; i < 3 * nvc; i++) dc[i] = 0;
  PetscCall(ErmMeshProlongDisplacement(fine, nvc, parent, dc, df));
  for (PetscInt i = 0; i < 3 * nvf; i++) err0 = PetscMax(err0, PetscAbsReal(df[i]));
  for (PetscInt i = 0; i < nvc; i++)
    for (int d = 0; d < 3; d++) dc[3 * i + d] = t[d];
  PetscCall(ErmMeshProlongDisplacement(fine, nvc, parent, dc, df));
  for (PetscInt v = 0; v < nvf; v++)
    for (int d = 0; d < 3; d++) errt = PetscMax(errt, PetscAbsReal(df[3 * v + d] - t[d]));
  CHECK(err0 == 0, "%s: the zero displacement prolongates to %g", name, (double)err0);
  CHECK(errt < 1e-14, "%s: a translation prolongates with error %g", name, (double)errt);
  {
    /* the piecewise-linear map: the zero displacement puts the vertices onto the coarse surface
       (moves below two fine edges), a translation adds itself exactly */
    PetscReal *y0, *yt, move = 0, errm = 0;
    PetscInt   n0, nt, nfree = 0;
    PetscCall(PetscMalloc2(3 * nvf, &y0, 3 * nvf, &yt));
    PetscCall(VecGetArrayRead(Xf, &xf));
    PetscCall(VecGetArrayRead(Xc, &xc));
    PetscCall(PetscArraycpy(y0, xf, 3 * nvf));
    PetscCall(PetscArraycpy(yt, xf, 3 * nvf));
    for (PetscInt i = 0; i < 3 * nvc; i++) dc[i] = 0;
    PetscCall(ErmMeshProlongMap(fine, nvc, parent, coarse, xc, dc, 2 * h, 16, y0, &n0));
    for (PetscInt i = 0; i < nvc; i++)
      for (int d = 0; d < 3; d++) dc[3 * i + d] = t[d];
    PetscCall(ErmMeshProlongMap(fine, nvc, parent, coarse, xc, dc, 2 * h, 16, yt, &nt));
    for (PetscInt v = 0; v < nvf; v++) {
      PetscReal m2 = 0;
      nfree += (ff[v] & (ERM_VERTEX_FIXED | ERM_VERTEX_EDGE)) ? 0 : 1;
      for (int d = 0; d < 3; d++) m2 += PetscSqr(y0[3 * v + d] - xf[3 * v + d]);
      move = PetscMax(move, PetscSqrtReal(m2));
      if (y0[3 * v] != xf[3 * v] || y0[3 * v + 1] != xf[3 * v + 1] || y0[3 * v + 2] != xf[3 * v + 2])
        for (int d = 0; d < 3; d++) errm = PetscMax(errm, PetscAbsReal(yt[3 * v + d] - y0[3 * v + d] - t[d]));
    }
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s: the map placed %" PetscInt_FMT " of %" PetscInt_FMT " free vertices, moved them by at most %.3g (fine mean edge %.3g)\n", name, n0, nfree, (double)move, (double)h));
    CHECK(n0 == nt && n0 >= 0.99 * nfree, "%s: the map placed %" PetscInt_FMT " and %" PetscInt_FMT " of %" PetscInt_FMT " free vertices", name, n0, nt, nfree);
    CHECK(move < 2 * h, "%s: the map moved a vertex by %g, more than two fine edges %g", name, (double)move, (double)(2 * h));
    CHECK(errm < 1e-14, "%s: a translation maps with error %g", name, (double)errm);
    PetscCall(VecRestoreArrayRead(Xf, &xf));
    PetscCall(VecRestoreArrayRead(Xc, &xc));
    PetscCall(PetscFree2(y0, yt));
  }
  PetscCall(PetscFree2(dc, df));
  PetscCall(PetscFree(parent));
  PetscCall(ErmMeshDestroy(&coarse));
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  ErmSurfaceParams p;
  ErmMesh          m;
  PetscInt         nv;

  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  PetscCall(ErmInitialize());
  PetscCall(ErmSurfaceParamsDefault(&p));
  p.refine = 4;
  PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "schwarzp", &p, &m));
  PetscCall(ErmMeshGetSizes(m, &nv, NULL, NULL, NULL));
  PetscCall(CheckCoarsen("schwarzp level 4", m, nv / 4));
  PetscCall(ErmMeshDestroy(&m));
  PetscCall(ErmSurfaceParamsDefault(&p));
  p.refine    = 3;
  p.fix_outer = PETSC_TRUE;
  PetscCall(ErmSurfaceCreate(PETSC_COMM_WORLD, "helicoid", &p, &m));
  PetscCall(ErmMeshGetSizes(m, &nv, NULL, NULL, NULL));
  PetscCall(CheckCoarsen("helicoid level 3, outer rim fixed", m, nv / 2));
  PetscCall(ErmMeshDestroy(&m));
  ERM_TEST_END("test_coarsen");
  PetscCall(PetscFinalize());
  return nfail ? 1 : 0;
}
