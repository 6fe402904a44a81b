/* np: 1 2
   Boundary wires (SE's `boundary N parameters 1`) on the catenoid files: the gauge gives a fixed
   wire vertex no direction and a sliding one exactly its wire's unit tangent; refinement puts the
   new vertices of the ring edges on the wire at the parameter midpoint (also across the jump of
   the parameter from 5 pi/3 to 0), fixed iff the edge is fixed, and the midpoints of edges that
   leave the wires free; projection onto a wire recovers the parameter; formulas survive as text. */
#include <ermorph.h>
#include "test_check.h"

static const PetscReal R = 1.5088795, H = 0.6;

/* Owned vertices: how many lie on wires, and the worst distance from the rings. */
static PetscErrorCode RingStats(ErmMesh m, PetscInt *on, PetscInt *fixed, PetscReal *dist)
{
  const ErmVertexTag *tag;
  const uint8_t      *flags;
  const PetscScalar  *x;
  Vec                 X;
  PetscInt            nv, l[2] = {0, 0};
  PetscReal           d = 0;

  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetVertexTags(m, &tag));
  PetscCall(ErmMeshGetVertexFlags(m, &flags));
  PetscCall(ErmMeshGetCoordinates(m, &X));
  PetscCall(VecGetLocalSize(X, &nv));
  nv /= 3;
  PetscCall(VecGetArrayRead(X, &x));
  for (PetscInt v = 0; v < nv; v++) {
    if (tag[v].wire < 0) continue;
    l[0]++;
    if (flags[v] & ERM_VERTEX_FIXED) l[1]++;
    d = PetscMax(d, PetscAbsReal(PetscSqrtReal(PetscSqr(x[3 * v]) + PetscSqr(x[3 * v + 1])) - R));
    d = PetscMax(d, PetscAbsReal(PetscAbsReal(x[3 * v + 2]) - H));
    /* the parameter names the position */
    d = PetscMax(d, PetscAbsReal(x[3 * v] - R * PetscCosReal(tag[v].param)) + PetscAbsReal(x[3 * v + 1] - R * PetscSinReal(tag[v].param)));
  }
  PetscCall(VecRestoreArrayRead(X, &x));
  PetscCall(MPIU_Allreduce(l, &on[0], 1, MPIU_INT, MPI_SUM, PETSC_COMM_WORLD));
  PetscCall(MPIU_Allreduce(&l[1], fixed, 1, MPIU_INT, MPI_SUM, PETSC_COMM_WORLD));
  PetscCall(MPIU_Allreduce(&d, dist, 1, MPIU_REAL, MPIU_MAX, PETSC_COMM_WORLD));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Per owned wire vertex: the number of gauge columns, and for one column its distance from +-the
   unit tangent (-sin p, cos p, 0). */
static PetscErrorCode GaugeOnWires(ErmMesh m, PetscInt *maxcols_fixed, PetscInt *mincols_sliding, PetscInt *maxcols_sliding, PetscReal *tangent_err)
{
  ErmGauge            G;
  Mat                 B;
  const ErmVertexTag *tag;
  const uint8_t      *flags;
  PetscInt            rstart, rend, l[3] = {0, PETSC_MAX_INT, 0};
  PetscReal           err = 0;

  PetscFunctionBeginUser;
  PetscCall(ErmGaugeCreate(m, &G));
  PetscCall(ErmGaugeGetMatrix(G, &B));
  PetscCall(ErmMeshGetVertexTags(m, &tag));
  PetscCall(ErmMeshGetVertexFlags(m, &flags));
  PetscCall(MatGetOwnershipRange(B, &rstart, &rend));
  for (PetscInt row = rstart; row < rend; row += 3) {
    const PetscInt v = (row - rstart) / 3;
    PetscInt       cols[3][8], nc[3], ncol = 0;
    PetscReal      c[3] = {0, 0, 0}, t[3];
    if (tag[v].wire < 0) continue;
    for (int d = 0; d < 3; d++) {
      const PetscInt    *ci;
      const PetscScalar *vals;
      PetscInt           n;
      PetscCall(MatGetRow(B, row + d, &n, &ci, &vals));
      nc[d] = PetscMin(n, 8);
      for (PetscInt i = 0; i < nc[d]; i++) {
        cols[d][i] = ci[i];
        if (i == 0) c[d] = PetscRealPart(vals[0]);
      }
      PetscCall(MatRestoreRow(B, row + d, &n, &ci, &vals)); /* zeroes n */
    }
    /* distinct columns over the three rows */
    {
      PetscInt all[24], n = 0;
      for (int d = 0; d < 3; d++)
        for (PetscInt i = 0; i < nc[d]; i++) all[n++] = cols[d][i];
      PetscCall(PetscSortRemoveDupsInt(&n, all));
      ncol = n;
    }
    if (flags[v] & ERM_VERTEX_FIXED) l[0] = PetscMax(l[0], ncol);
    else {
      l[1] = PetscMin(l[1], ncol);
      l[2] = PetscMax(l[2], ncol);
      t[0] = -PetscSinReal(tag[v].param), t[1] = PetscCosReal(tag[v].param), t[2] = 0;
      {
        PetscReal dp = 0, dm = 0;
        for (int d = 0; d < 3; d++) dp += PetscAbsReal(c[d] - t[d]), dm += PetscAbsReal(c[d] + t[d]);
        err = PetscMax(err, PetscMin(dp, dm));
      }
    }
  }
  PetscCall(MPIU_Allreduce(&l[0], maxcols_fixed, 1, MPIU_INT, MPI_MAX, PETSC_COMM_WORLD));
  PetscCall(MPIU_Allreduce(&l[1], mincols_sliding, 1, MPIU_INT, MPI_MIN, PETSC_COMM_WORLD));
  PetscCall(MPIU_Allreduce(&l[2], maxcols_sliding, 1, MPIU_INT, MPI_MAX, PETSC_COMM_WORLD));
  PetscCall(MPIU_Allreduce(&err, tangent_err, 1, MPIU_REAL, MPIU_MAX, PETSC_COMM_WORLD));
  PetscCall(ErmGaugeDestroy(&G));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode TestFile(const char data[], const char name[], PetscBool sliding)
{
  char      path[PETSC_MAX_PATH_LEN];
  ErmMesh   m, r;
  PetscInt  on, fixed, nv, nfix_all, cf, cs_min, cs_max;
  PetscReal dist, terr;

  PetscFunctionBeginUser;
  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/%s", data, name));
  PetscCall(ErmMeshLoad(PETSC_COMM_WORLD, path, &m));
  PetscCall(ErmMeshDistribute(&m));
  /* two refinements: 6 -> 12 -> 24 vertices per ring, all on the ring */
  PetscCall(ErmMeshRefine(m, ERM_REFINE_HERMITE, &r));
  PetscCall(ErmMeshDestroy(&m));
  PetscCall(ErmMeshRefine(r, ERM_REFINE_HERMITE, &m));
  PetscCall(ErmMeshDestroy(&r));
  PetscCall(RingStats(m, &on, &fixed, &dist));
  CHECK(on == 48 && fixed == (sliding ? 0 : 48), "%s refined twice: %" PetscInt_FMT " wire vertices (%" PetscInt_FMT " fixed), want 48 (%d)", name, on, fixed, sliding ? 0 : 48);
  CHECK(dist < 1e-12, "%s refined twice: wire vertices %g off their rings or their parameters", name, (double)dist);
  {
    /* the vertical edges between the rings were not fixed: their midpoints (and all others) are free */
    const uint8_t *flags;
    PetscInt       l = 0;
    Vec X;
    PetscCall(ErmMeshGetCoordinates(m, &X));
    PetscCall(VecGetLocalSize(X, &nv));
    nv /= 3; /* owned */
    PetscCall(ErmMeshGetVertexFlags(m, &flags));
    for (PetscInt v = 0; v < nv; v++) l += (flags[v] & ERM_VERTEX_FIXED) ? 1 : 0;
    PetscCall(MPIU_Allreduce(&l, &nfix_all, 1, MPIU_INT, MPI_SUM, PETSC_COMM_WORLD));
    CHECK(nfix_all == fixed, "%s: %" PetscInt_FMT " fixed vertices, but only the %" PetscInt_FMT " on the rings may be", name, nfix_all, fixed);
  }
  PetscCall(GaugeOnWires(m, &cf, &cs_min, &cs_max, &terr));
  if (sliding) CHECK(cs_min == 1 && cs_max == 1 && terr < 1e-8, "%s: a sliding wire vertex has %" PetscInt_FMT "..%" PetscInt_FMT " gauge columns (want 1, the tangent; off by %g)", name, cs_min, cs_max, (double)terr);
  else CHECK(cf == 0, "%s: a fixed wire vertex has %" PetscInt_FMT " gauge columns (want 0)", name, cf);
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s: %" PetscInt_FMT " wire vertices after two refinements, %g off the rings; gauge %s\n", name, on, (double)dist, sliding ? "one column along the tangent" : "no column"));
  PetscCall(ErmMeshDestroy(&m));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode TestProject(const char data[])
{
  char      path[PETSC_MAX_PATH_LEN];
  ErmMesh   m;
  ErmWires  w;
  PetscReal y[3] = {2 * R * PetscCosReal(1.0), 2 * R * PetscSinReal(1.0), 0.3}, p;

  PetscFunctionBeginUser;
  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/cat06.fe", data));
  PetscCall(ErmMeshLoad(PETSC_COMM_WORLD, path, &m));
  PetscCall(ErmMeshGetWires(m, &w));
  /* the nearest point of the upper ring to a point outside it at angle 1 */
  PetscCall(ErmWiresProject(w, 0, y, 0.5, &p));
  CHECK(PetscAbsReal(p - 1.0) < 1e-10, "projection onto ring 1: parameter %.15g, want 1", (double)p);
  PetscCall(ErmMeshDestroy(&m));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* A wire's formulas as text and back (what checkpoints and .fe export store): the text compiles to
   the same program, so both evaluate bit for bit alike; every operator, function and a negative
   constant; the catenoid file's wires carry the formulas of its PARAMETERs, folded to numbers. */
static PetscErrorCode TestFormulas(const char data[])
{
  const char *const src[6] = {"-2.5*cos(p1)^2 + sqrt(abs(p1)) - 3/(1 + p1*p1)", "atan2(sin(p1), -cos(p1)) ** 2", "maximum(p1, 0.5) - minimum(-p1, exp(-p1)) + pi", "RMAX * cos(p1)", "1e-3 * sinh(p1) / cosh(p1) - -p1", "0.6"};
  const char       *text[6];
  ErmWires          a, b, c;
  char              path[PETSC_MAX_PATH_LEN];
  ErmMesh           m;
  PetscBool         bad = PETSC_FALSE;
  PetscErrorCode    ierr;

  PetscFunctionBeginUser;
  /* RMAX is no formula in p1 */
  PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
  ierr = ErmWiresCreateFromFormulas(PETSC_COMM_WORLD, 2, src, &a);
  PetscCall(PetscPopErrorHandler());
  CHECK(ierr == PETSC_ERR_FILE_UNEXPECTED, "a formula naming an unknown PARAMETER is refused (error %d)", (int)ierr);
  {
    const char *ok[6] = {src[0], src[1], src[2], "1.5088795 * cos(p1)", src[4], src[5]};
    PetscCall(ErmWiresCreateFromFormulas(PETSC_COMM_WORLD, 2, ok, &a));
  }
  for (PetscInt i = 0; i < 6; i++) PetscCall(ErmWiresGetFormula(a, i / 3, i % 3, &text[i]));
  PetscCall(ErmWiresCreateFromFormulas(PETSC_COMM_WORLD, 2, text, &b));
  for (PetscInt w = 0; w < 2; w++)
    for (PetscReal p = -3; p <= 3; p += 0.37) {
      PetscReal xa[3], xb[3];
      PetscCall(ErmWiresEvaluate(a, w, p, xa, NULL));
      PetscCall(ErmWiresEvaluate(b, w, p, xb, NULL));
      for (int d = 0; d < 3; d++)
        if (xa[d] != xb[d] && !(PetscIsNanReal(xa[d]) && PetscIsNanReal(xb[d]))) bad = PETSC_TRUE;
    }
  CHECK(!bad, "wires from their own text evaluate as the originals (text of x1: %s)", text[0]);
  {
    PetscReal x[3];
    PetscCall(ErmWiresEvaluate(b, 0, 1.0, x, NULL));
    CHECK(PetscAbsReal(x[0] - (-2.5 * PetscSqr(PetscCosReal(1.0)) + 1 - 1.5)) < 1e-15, "x1(1) = %.17g, want %.17g", (double)x[0], (double)(-2.5 * PetscSqr(PetscCosReal(1.0)) + 1 - 1.5));
  }
  PetscCall(ErmWiresDestroy(&a));
  PetscCall(ErmWiresDestroy(&b));
  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/cat06.fe", data));
  PetscCall(ErmMeshLoad(PETSC_COMM_WORLD, path, &m));
  PetscCall(ErmMeshGetWires(m, &c));
  PetscCall(ErmWiresGetFormula(c, 1, 2, &text[0]));
  CHECK(text[0] && !strcmp(text[0], "(-0.59999999999999998)"), "cat06.fe's lower ring: x3 is '%s', want -ZMAX as a number", text[0] ? text[0] : "(none)");
  PetscCall(ErmMeshDestroy(&m));
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  const char *e;
  char        data[PETSC_MAX_PATH_LEN];

  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  PetscCall(ErmInitialize());
  e = getenv("ERM_TEST_DATA");
  PetscCall(PetscStrncpy(data, e ? e : "tests/data", sizeof(data)));
  PetscCall(TestFile(data, "cat06.fe", PETSC_FALSE));
  PetscCall(TestFile(data, "cat06_sliding.fe", PETSC_TRUE));
  PetscCall(TestProject(data));
  PetscCall(TestFormulas(data));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "test_wires: %d failed\n", nfail));
  PetscCall(PetscFinalize());
  return nfail ? 1 : 0;
}
