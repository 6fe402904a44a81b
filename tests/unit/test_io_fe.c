/* Surface Evolver (.fe) and OFF import/export: real SE examples, a periodic sheet, expressions,
   every refused input, and round trips that must reproduce coordinates bit for bit. */
#include <ermorph/private/meshimpl.h>

static int nfail = 0, ncheck = 0;

#define CHECK(cond, ...) \
  do { \
    ncheck++; \
    if (!(cond)) { \
      nfail++; \
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "FAIL %s:%d: ", __FILE__, __LINE__)); \
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, __VA_ARGS__)); \
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "\n")); \
    } \
  } while (0)

static char data[PETSC_MAX_PATH_LEN];

typedef PetscErrorCode (*Loader)(MPI_Comm, const char[], ErmMesh *);

/* Load expecting failure; the error text must contain frag. */
static PetscErrorCode ExpectFail(Loader load, const char path[], const char frag[])
{
  ErmMesh        m = NULL;
  PetscErrorCode ierr;
  const char    *text;
  char          *specific = NULL;

  PetscFunctionBeginUser;
  PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
  ierr = load(PETSC_COMM_WORLD, path, &m);
  PetscCall(PetscPopErrorHandler());
  CHECK(ierr != 0, "%s loaded, but it must be refused", path);
  CHECK(m == NULL, "%s: a refused file must not leave a mesh", path);
  if (m) PetscCall(ErmMeshDestroy(&m));
  if (ierr) {
    PetscCall(PetscErrorMessage(ierr, &text, &specific));
    CHECK(specific && strstr(specific, frag), "%s: message '%s' lacks '%s'", path, specific ? specific : "(none)", frag);
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "refused as expected: %s\n", specific ? specific : "(no message)"));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode WriteText(const char path[], const char text[])
{
  FILE *fp;

  PetscFunctionBeginUser;
  PetscCall(PetscFOpen(PETSC_COMM_WORLD, path, "w", &fp));
  PetscCall(PetscFPrintf(PETSC_COMM_WORLD, fp, "%s", text));
  PetscCall(PetscFClose(PETSC_COMM_WORLD, fp));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode Counts(ErmMesh m, PetscInt *nv, PetscInt *nf, PetscInt *chi)
{
  PetscFunctionBeginUser;
  PetscCall(ErmMeshGetSizes(m, nv, nf, NULL, NULL));
  PetscCall(ErmMeshGetEulerCharacteristic(m, chi));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Same cell, vertices (bitwise), fixed flags, faces and relative corner offsets. */
static PetscErrorCode CompareMeshes(ErmMesh a, ErmMesh b, PetscBool offsets, PetscBool flags, const char what[])
{
  const PetscReal *xa, *xb;
  PetscInt         bad = 0;

  PetscFunctionBeginUser;
  CHECK(a->nv == b->nv && a->nf == b->nf, "%s: sizes %" PetscInt_FMT "/%" PetscInt_FMT " vs %" PetscInt_FMT "/%" PetscInt_FMT, what, a->nv, a->nf, b->nv, b->nf);
  if (a->nv != b->nv || a->nf != b->nf) PetscFunctionReturn(PETSC_SUCCESS);
  for (int d = 0; d < 3; d++) CHECK(a->L[d] == b->L[d] && a->periodic[d] == b->periodic[d], "%s: cell differs in direction %d", what, d);
  PetscCall(ErmMeshGetLocalCoordinates(a, &xa));
  PetscCall(ErmMeshGetLocalCoordinates(b, &xb));
  for (PetscInt i = 0; i < 3 * a->nv; i++)
    if (xa[i] != xb[i]) bad++;
  PetscCall(ErmMeshRestoreLocalCoordinates(a, &xa));
  PetscCall(ErmMeshRestoreLocalCoordinates(b, &xb));
  CHECK(!bad, "%s: %" PetscInt_FMT " coordinates differ", what, bad);
  bad = 0;
  for (PetscInt i = 0; i < 3 * a->nf; i++)
    if (a->fv[i] != b->fv[i]) bad++;
  CHECK(!bad, "%s: %" PetscInt_FMT " face corners differ", what, bad);
  bad = 0;
  for (PetscInt f = 0; offsets && f < a->nf; f++)
    for (int k = 0; k < 9; k++)
      if (a->foff[9 * f + k] - a->foff[9 * f + k % 3] != b->foff[9 * f + k] - b->foff[9 * f + k % 3]) bad++;
  CHECK(!bad, "%s: %" PetscInt_FMT " relative lattice offsets differ", what, bad);
  bad = 0;
  for (PetscInt v = 0; flags && v < a->nv; v++)
    if ((a->vflags[v] & ERM_VERTEX_FIXED) != (b->vflags[v] & ERM_VERTEX_FIXED)) bad++;
  CHECK(!bad, "%s: %" PetscInt_FMT " fixed flags differ", what, bad);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode RoundTrip(ErmMesh m, const char name[], PetscBool off)
{
  ErmMesh   r;
  char      path[PETSC_MAX_PATH_LEN];
  PetscInt  nv, nf, chi, nv2, nf2, chi2;
  PetscBool has, has2;
  PetscReal vol, vol2;

  PetscFunctionBeginUser;
  PetscCall(Counts(m, &nv, &nf, &chi));
  PetscCall(ErmMeshGetTargetVolume(m, &has, &vol));
  PetscCall(PetscSNPrintf(path, sizeof(path), "rt_%s.fe", name));
  PetscCall(ErmMeshSaveFE(m, path));
  PetscCall(ErmMeshLoadFE(PETSC_COMM_WORLD, path, &r));
  PetscCall(Counts(r, &nv2, &nf2, &chi2));
  PetscCall(ErmMeshGetTargetVolume(r, &has2, &vol2));
  CHECK(nv == nv2 && nf == nf2 && chi == chi2, "%s .fe round trip: %" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT " became %" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT, name, nv, nf, chi, nv2, nf2, chi2);
  CHECK(has == has2 && vol == vol2, "%s .fe round trip: body volume changed", name);
  PetscCall(CompareMeshes(m, r, PETSC_TRUE, PETSC_TRUE, path));
  PetscCall(ErmMeshDestroy(&r));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "round trip %s: %" PetscInt_FMT " vertices, %" PetscInt_FMT " faces, chi %" PetscInt_FMT "\n", path, nv, nf, chi));
  if (!off) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCall(PetscSNPrintf(path, sizeof(path), "rt_%s.off", name));
  PetscCall(ErmMeshSaveOFF(m, path));
  PetscCall(ErmMeshLoadOFF(PETSC_COMM_WORLD, path, &r));
  PetscCall(Counts(r, &nv2, &nf2, &chi2));
  CHECK(nv == nv2 && nf == nf2 && chi == chi2, "%s .off round trip changed the counts", name);
  PetscCall(CompareMeshes(m, r, PETSC_FALSE, PETSC_FALSE, path));
  PetscCall(ErmMeshDestroy(&r));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "round trip %s: same counts, coordinates and faces\n", path));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode TestCube(void)
{
  ErmMesh   m;
  char      path[PETSC_MAX_PATH_LEN];
  PetscInt  nv, nf, chi;
  PetscBool has;
  PetscReal vol, area, V;

  PetscFunctionBeginUser;
  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/se/cube.fe", data));
  PetscCall(ErmMeshLoadFE(PETSC_COMM_WORLD, path, &m));
  PetscCall(Counts(m, &nv, &nf, &chi));
  PetscCall(ErmMeshGetTargetVolume(m, &has, &vol));
  PetscCall(ErmMeshGetArea(m, &area));
  PetscCall(ErmMeshGetVolume(m, &V));
  CHECK(nv == 14 && nf == 24 && chi == 2, "cube.fe: %" PetscInt_FMT " vertices, %" PetscInt_FMT " faces, chi %" PetscInt_FMT "; expected 14, 24, 2", nv, nf, chi);
  CHECK(has && vol == 1, "cube.fe: body volume 1 not recorded");
  CHECK(PetscAbsReal(area - 6) < 1e-12 && PetscAbsReal(V - 1) < 1e-12, "cube.fe: area %g volume %g, expected 6 and 1 (outward faces)", (double)area, (double)V);
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "cube.fe: 14 vertices, 24 faces, chi 2, area 6, volume 1, target volume 1\n"));
  PetscCall(RoundTrip(m, "cube", PETSC_TRUE));
  PetscCall(ErmMeshDestroy(&m));

  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/cube.off", data));
  PetscCall(ErmMeshLoadOFF(PETSC_COMM_WORLD, path, &m));
  PetscCall(Counts(m, &nv, &nf, &chi));
  PetscCall(ErmMeshGetVolume(m, &V));
  CHECK(nv == 14 && nf == 24 && chi == 2 && PetscAbsReal(V - 1) < 1e-12, "cube.off: %" PetscInt_FMT " %" PetscInt_FMT " chi %" PetscInt_FMT " volume %g", nv, nf, chi, (double)V);
  PetscCall(RoundTrip(m, "cubeoff", PETSC_TRUE));
  PetscCall(ErmMeshDestroy(&m));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode TestSheet(void)
{
  ErmMesh          m, p;
  char             path[PETSC_MAX_PATH_LEN];
  PetscInt         nv, nf, chi, nfixed = 0;
  PetscReal        area, L[3], Lp[3];
  PetscBool        per[3], perp[3] = {PETSC_TRUE, PETSC_TRUE, PETSC_FALSE};
  const PetscReal *x;

  PetscFunctionBeginUser;
  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/sheet_torus.fe", data));
  PetscCall(ErmMeshLoadFE(PETSC_COMM_WORLD, path, &m));
  PetscCall(Counts(m, &nv, &nf, &chi));
  PetscCall(ErmMeshGetCell(m, L, per));
  PetscCall(ErmMeshGetArea(m, &area));
  for (PetscInt v = 0; v < m->nv; v++)
    if (m->vflags[v] & ERM_VERTEX_FIXED) nfixed++;
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &nfixed, 1, MPIU_INT, MPI_SUM, PETSC_COMM_WORLD));
  CHECK(nv == 18 && nf == 36 && chi == 0, "sheet_torus.fe: %" PetscInt_FMT " vertices %" PetscInt_FMT " faces chi %" PetscInt_FMT "; expected 18 36 0", nv, nf, chi);
  CHECK(per[0] && per[1] && per[2] && L[0] == 1.5 && L[1] == 1.5 && L[2] == 2, "sheet_torus.fe: cell %g %g %g", (double)L[0], (double)L[1], (double)L[2]);
  CHECK(PetscAbsReal(area - 2.25) < 1e-12, "sheet_torus.fe: area %g, expected 2.25 (faces must not span the cell)", (double)area);
  CHECK(nfixed == 1, "sheet_torus.fe: %" PetscInt_FMT " fixed vertices, expected 1", nfixed);
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  /* local arrays: rank 0 holds the whole mesh */
  CHECK(m->nv == 0 || (x[3 * 4] == 0.5 && x[3 * 4 + 1] == 0.5 && x[3 * 4 + 2] == 1), "sheet_torus.fe: continued vertex 12 at (%g %g %g)", (double)x[12], (double)x[13], (double)x[14]);
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "sheet_torus.fe: torus cell 1.5 x 1.5 x 2, 18 vertices, 36 faces, chi 0, area 2.25\n"));
  PetscCall(RoundTrip(m, "sheet", PETSC_FALSE));
  /* OFF cannot hold the periodic faces */
  PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
  CHECK(ErmMeshSaveOFF(m, "rt_sheet.off") != 0, "saving a wrapped periodic mesh as OFF must be refused");
  PetscCall(PetscPopErrorHandler());

  /* the same sheet periodic in x and y only (the usual membrane cell) survives .fe as well */
  PetscCall(ErmMeshCreate(PETSC_COMM_WORLD, &p));
  Lp[0] = L[0];
  Lp[1] = L[1];
  Lp[2] = 0.75;
  PetscCall(ErmMeshSetCell(p, Lp, perp));
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  PetscCall(ErmMeshSetVertices(p, m->nv, x, NULL));
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  PetscCall(ErmMeshSetFaces(p, m->nf, m->fv, m->foff));
  PetscCall(ErmMeshSetUp(p));
  PetscCall(RoundTrip(p, "sheet_xy", PETSC_FALSE));
  PetscCall(ErmMeshDestroy(&p));
  PetscCall(ErmMeshDestroy(&m));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Expressions and lexical details through small files written here. */
static PetscErrorCode TestExpressions(void)
{
  ErmMesh          m;
  const PetscReal *x;
  const char      *text = "/* block comment\n spanning lines */ PARAMETER a = 2\n"
                          "parameter B := -a^2 + 2**3  // -4 + 8 = 4\n"
                          "SOAPFILM\nscale_factor 0.2\n"
                          "vertices\n"
                          "7 a -a a - 1\n"              /* 2, -2, 1: spaced minus is binary */
                          "3 sqrt(B)*cos(0) abs(-3) (1+2)*(3-1)/4\n" /* 2, 3, 1.5 */
                          "5 exp(0)+log(1) 2^3^0 atan(1)*4/pi fixed\n" /* 1, 2, 1 */
                          "edges\n1 7 3\n2 3 5 color red\n3 5 7\n"
                          "faces\n9 1 2 3\n"
                          "read\nthis is not data: boundary }}}\n";

  PetscFunctionBeginUser;
  PetscCall(WriteText("expr.fe", text));
  PetscCall(ErmMeshLoadFE(PETSC_COMM_WORLD, "expr.fe", &m));
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  if (m->nv == 3) {
    const PetscReal want[9] = {2, -2, 1, 2, 3, 1.5, 1, 2, 1};
    for (int i = 0; i < 9; i++) CHECK(PetscAbsReal(x[i] - want[i]) < 1e-14, "expr.fe: coordinate %d is %.17g, expected %g", i, (double)x[i], (double)want[i]);
    CHECK(m->vflags[2] & ERM_VERTEX_FIXED, "expr.fe: vertex 5 should be fixed");
    CHECK(!(m->vflags[0] & ERM_VERTEX_FIXED), "expr.fe: vertex 7 should be free");
  } else CHECK(m->nv_global == 3 && m->nv == 0, "expr.fe: %" PetscInt_FMT " vertices, expected 3", m->nv_global);
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  PetscCall(ErmMeshDestroy(&m));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "expressions: parameters, ^ ** sqrt cos abs exp log atan pi, list minus, comments, read\n"));

  /* #define macros (re-scanned, defined in any order before use), SE's comma and colon blanks,
     two-argument functions; a body's volconst is subtracted from its target */
  text = "#define R 2*H\n#define H (1+1)\nPARAMETER s := 3\n"
         "view_transform_generators 1\nswap_colors 1 0 0 0  0 1 0 0\n 0 0 1 0  0 0 0 1\nintegral_order 4\n"
         "vertices\n"
         "1 R, 0, 0\n"                                /* 4, 0, 0 */
         "2 atan2(1, -1)*4/pi maximum(1,2) minimum(3,-s)\n" /* 3, 2, -3 */
         "3 sqr(2) cosh(0) floor(2.5)\n"             /* 4, 1, 2 */
         "4 0 0 1\n"
         "edges\n1 1 2\n2 2 3\n3 3 1\n4 1 4\n5 2 4\n6 3 4\n"
         "faces\n1 -3 -2 -1\n2 1 5 -4\n3 2 6 -5\n4 3 4 -6\n"
         "bodies\n1 1 2 3 4 volume 2 volconst 0.5\n";
  PetscCall(WriteText("expr_define.fe", text));
  PetscCall(ErmMeshLoadFE(PETSC_COMM_WORLD, "expr_define.fe", &m));
  PetscCall(ErmMeshGetLocalCoordinates(m, &x));
  if (m->nv == 4) {
    const PetscReal want[9] = {4, 0, 0, 3, 2, -3, 4, 1, 2};
    for (int i = 0; i < 9; i++) CHECK(PetscAbsReal(x[i] - want[i]) < 1e-14, "expr_define.fe: coordinate %d is %.17g, expected %g", i, (double)x[i], (double)want[i]);
  } else CHECK(m->nv_global == 4 && m->nv == 0, "expr_define.fe: %" PetscInt_FMT " vertices, expected 4", m->nv_global);
  PetscCall(ErmMeshRestoreLocalCoordinates(m, &x));
  {
    PetscBool has;
    PetscReal vol;
    PetscCall(ErmMeshGetTargetVolume(m, &has, &vol));
    CHECK(has && vol == 1.5, "expr_define.fe: target volume %g, expected volume - volconst = 1.5", (double)vol);
  }
  PetscCall(ErmMeshDestroy(&m));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "#define macros, commas, atan2 maximum minimum sqr cosh floor, volconst, ignored view controls\n"));
  PetscCall(WriteText("expr_macro_loop.fe", "#define A B+1\n#define B A+1\nvertices\n1 A 0 0\n"));
  PetscCall(ExpectFail(ErmMeshLoadFE, "expr_macro_loop.fe", "expr_macro_loop.fe:4: the #define macros on this line expand without end"));
  PetscCall(WriteText("expr_huge.fe", "vertices\n1 1e999 0 0\n"));
  PetscCall(ExpectFail(ErmMeshLoadFE, "expr_huge.fe", "expr_huge.fe:2: the number '1e999' is out of range for double precision"));

  PetscCall(WriteText("expr_bad.fe", "vertices\n1 0 0 foo\n"));
  PetscCall(ExpectFail(ErmMeshLoadFE, "expr_bad.fe", "expr_bad.fe:2: 'foo' not supported"));
  PetscCall(WriteText("expr_paren.fe", "vertices\n1 0 0 (1+2\n"));
  PetscCall(ExpectFail(ErmMeshLoadFE, "expr_paren.fe", "expr_paren.fe:2: missing ')'"));
  PetscCall(WriteText("expr_undef.fe", "PARAMETER r = 2*q\n"));
  PetscCall(ExpectFail(ErmMeshLoadFE, "expr_undef.fe", "'q' is not a number, a known function or a PARAMETER"));
  PetscCall(WriteText("expr_dupv.fe", "vertices\n1 0 0 0\n\n1 1 0 0\nedges\n"));
  PetscCall(ExpectFail(ErmMeshLoadFE, "expr_dupv.fe", "expr_dupv.fe:4: vertex 1 is defined twice (first on line 2)"));
  PetscCall(WriteText("expr_comment.fe", "vertices\n1 0 0 0 /* never closed\n"));
  PetscCall(ExpectFail(ErmMeshLoadFE, "expr_comment.fe", "expr_comment.fe:2: the comment '/*' opened here is never closed"));
  PetscCall(WriteText("missing.off", ""));
  PetscCall(ExpectFail(ErmMeshLoadOFF, "does_not_exist.off", "Cannot open mesh file does_not_exist.off"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode TestRefused(void)
{
  char path[PETSC_MAX_PATH_LEN];
  /* name, fragment: kept in step with tests/cli/bad_inputs.sh */
  const char *fe[][2] = {
    {"nonmanifold_edge.fe", "nonmanifold_edge.fe:9: edge 1 is shared by 3 faces (1, 2, 3): edges shared by three or more faces are junctions"},
    {"bowtie.fe", "vertex 1 is non-manifold"},
    {"orientation.fe", "have inconsistent orientation"},
    {"degenerate.fe", "is degenerate: its area is zero"},
    {"duplicate.fe", "face 2 duplicates face 1"},
    {"vertex_range.fe", "vertex_range.fe:9: edge 3 refers to vertex 9, which is not defined"},
    {"wraps_open.fe", "wraps_open.fe:16: face 1: edge wraps do not close up (sum -1 0 0)"},
    {"nan.fe", "nan.fe:4: vertex 2 has a NaN or Inf coordinate"},
    {"period_zero.fe", "period_zero.fe:3: period 2 is (0, 0, 0): periods must be finite and positive"},
    {"period_skew.fe", "non-orthorhombic periods are not supported"},
    {"constraint.fe", "constraint.fe:2: 'constraint' not supported (also line 5)"},
    {"loop_open.fe", "loop_open.fe:12: face 1: edge 3 does not start where edge 2 ends"},
    {"id_range.fe", "id_range.fe:4: '2147483648' is out of range for a vertex number"},
    {"unsupported.fe", "unsupported.fe:2: 'SYMMETRIC_CONTENT' not supported\n"},
    {"unsupported.fe", "unsupported.fe:4: 'constraint' not supported (also lines 15-17)\n"},
    {"unsupported.fe", "unsupported.fe:27: 'density' not supported"},
    {"body_sides.fe", "body_sides.fe:17: faces 1 and 3 meet but do not separate the same bodies"},
    {"boundary_surface.fe", "boundary_surface.fe:2: boundary 1 has 2 parameters: ermorph's boundaries are wires"},
  };
  const char *off[][2] = {
    {"vertex_range.off", "vertex_range.off:6: face 0 refers to vertex 7, out of range 0..2"},
    {"nan.off", "nan.off:5: vertex 1 has a NaN or Inf coordinate"},
    {"header.off", "header.off:1: expected the header 'OFF'"},
    {"truncated.off", "the file ends after 1 of 2 faces"},
    {"index_range.off", "index_range.off:7: face 0 refers to vertex 4294967296, out of range 0..2"},
    {"count_range.off", "count_range.off:2: the number of vertices is 9223372036854775807, out of range"},
    {"face_size.off", "face_size.off:7: face 0 announces 2000000000 vertices, more than its line holds"},
  };

  PetscFunctionBeginUser;
  for (size_t i = 0; i < sizeof(fe) / sizeof(fe[0]); i++) {
    PetscCall(PetscSNPrintf(path, sizeof(path), "%s/bad/%s", data, fe[i][0]));
    PetscCall(ExpectFail(ErmMeshLoadFE, path, fe[i][1]));
  }
  for (size_t i = 0; i < sizeof(off) / sizeof(off[0]); i++) {
    PetscCall(PetscSNPrintf(path, sizeof(path), "%s/bad/%s", data, off[i][0]));
    PetscCall(ExpectFail(ErmMeshLoadOFF, path, off[i][1]));
  }
  /* real Surface Evolver files that are not membranes */
  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/se/octa.fe", data));
  PetscCall(ExpectFail(ErmMeshLoadFE, path, "octa.fe:28: edge 13 is shared by 4 faces (1, 4, 5, ...), and so are 5 more edges"));
  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/se/twointor.fe", data));
  PetscCall(ExpectFail(ErmMeshLoadFE, path, "twointor.fe:27: edge 1 is shared by 3 faces (1, 5, 11), and so are 23 more edges"));
  /* a directory is refused by name (ftell on one reports LONG_MAX) */
  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/bad", data));
  PetscCall(ExpectFail(ErmMeshLoadFE, path, "bad: it is a directory"));
  PetscCall(ExpectFail(ErmMeshLoadOFF, path, "bad: it is a directory"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* Several bodies: the sides of each face, the body volumes, the independent constraints. */
static PetscErrorCode TestBodies(void)
{
  char             path[PETSC_MAX_PATH_LEN];
  ErmMesh          m;
  PetscInt         nb, k, body[ERM_MAX_VOLUME_CONSTRAINTS];
  PetscReal        V[2], target[ERM_MAX_VOLUME_CONSTRAINTS];
  const PetscBool *has;
  const PetscReal *vol;

  PetscFunctionBeginUser;
  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/two_tetrahedra.fe", data));
  PetscCall(ErmMeshLoadFE(PETSC_COMM_WORLD, path, &m));
  PetscCall(ErmMeshGetBodies(m, &nb, &has, &vol));
  PetscCall(ErmMeshGetBodyVolumes(m, V));
  PetscCall(ErmMeshGetVolumeConstraints(m, &k, body, target));
  CHECK(nb == 2 && has[0] && has[1] && vol[0] == 0.2 && vol[1] == 0.2, "two tetrahedra: %" PetscInt_FMT " bodies, targets %g %g", nb, (double)vol[0], (double)vol[1]);
  CHECK(PetscAbsReal(V[0] - 1.0 / 6) < 1e-15 && PetscAbsReal(V[1] - 1.0 / 6) < 1e-15, "two tetrahedra: body volumes %.17g %.17g, want 1/6", (double)V[0], (double)V[1]);
  CHECK(k == 2 && body[0] == 0 && body[1] == 1, "two separate bodies: %" PetscInt_FMT " independent constraints, want 2", k);
  PetscCall(ErmMeshDestroy(&m));

  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/schwarzp_bodies.fe", data));
  PetscCall(ErmMeshLoadFE(PETSC_COMM_WORLD, path, &m));
  PetscCall(ErmMeshGetBodyVolumes(m, V));
  PetscCall(ErmMeshGetVolumeConstraints(m, &k, body, target));
  /* the bars are 12 a^2 - 16 a^3 = 1/2 of the cell at a = 1/4; the labyrinths fill the cell */
  CHECK(PetscAbsReal(V[0] - 0.5) < 1e-14 && PetscAbsReal(V[1] - 0.5) < 1e-14, "labyrinths: body volumes %.17g %.17g, want 1/2", (double)V[0], (double)V[1]);
  CHECK(k == 1 && body[0] == 0 && target[0] == 0.5, "bodies filling the cell: %" PetscInt_FMT " independent constraints, want 1 (body 2's is implied)", k);
  PetscCall(ErmMeshDestroy(&m));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* SE's catenoid: ring vertices given by their parameter, fixed, exactly on their boundary. */
static PetscErrorCode TestWires(void)
{
  char                path[PETSC_MAX_PATH_LEN];
  ErmMesh             m;
  ErmWires            w;
  const ErmVertexTag *tag;
  const uint8_t      *flags;
  const PetscReal     R = 1.5088795;
  PetscInt            nv, nw, on = 0, fixed = 0;
  PetscReal           dmax = 0, tdot = 0;
  Vec                 X;
  const PetscScalar  *x;

  PetscFunctionBeginUser;
  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/se/cat.fe", data));
  PetscCall(ErmMeshLoadFE(PETSC_COMM_WORLD, path, &m));
  PetscCall(ErmMeshGetSizes(m, &nv, NULL, NULL, NULL));
  PetscCall(ErmMeshGetWires(m, &w));
  PetscCall(ErmWiresGetSize(w, &nw));
  PetscCall(ErmMeshGetVertexTags(m, &tag));
  PetscCall(ErmMeshGetVertexFlags(m, &flags));
  PetscCall(ErmMeshGetCoordinates(m, &X));
  PetscCall(VecGetArrayRead(X, &x));
  for (PetscInt v = 0; v < nv; v++) {
    PetscReal r, t[3], y[3];
    if (tag[v].wire < 0) continue;
    on++;
    if (flags[v] & ERM_VERTEX_FIXED) fixed++;
    r    = PetscSqrtReal(PetscSqr(x[3 * v]) + PetscSqr(x[3 * v + 1]));
    dmax = PetscMax(dmax, PetscMax(PetscAbsReal(r - R), PetscAbsReal(PetscAbsReal(x[3 * v + 2]) - 1)));
    /* the tangent (central difference, h = 1e-5 (1 + p): error h^2 R / 6 < 1e-8) against R (-sin p, cos p, 0) */
    PetscCall(ErmWiresEvaluate(w, tag[v].wire, tag[v].param, y, t));
    tdot = PetscMax(tdot, PetscAbsReal(t[0] + R * PetscSinReal(tag[v].param)) + PetscAbsReal(t[1] - R * PetscCosReal(tag[v].param)) + PetscAbsReal(t[2]));
  }
  PetscCall(VecRestoreArrayRead(X, &x));
  CHECK(nw == 2 && nv == 18 && on == 12 && fixed == 12, "cat.fe: %" PetscInt_FMT " wires, %" PetscInt_FMT " vertices, %" PetscInt_FMT " on wires (%" PetscInt_FMT " fixed); want 2, 18, 12, 12", nw, nv, on, fixed);
  CHECK(dmax < 1e-14, "cat.fe: ring vertices %g off their rings", (double)dmax);
  CHECK(tdot < 1e-8, "cat.fe: wire tangent off by %g", (double)tdot);
  PetscCall(ErmMeshDestroy(&m));
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  const char *e;

  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  e = getenv("ERM_TEST_DATA");
  PetscCall(PetscStrncpy(data, e ? e : "tests/data", sizeof(data)));
  PetscCall(TestCube());
  PetscCall(TestSheet());
  PetscCall(TestExpressions());
  PetscCall(TestRefused());
  PetscCall(TestBodies());
  PetscCall(TestWires());
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "test_io_fe: %d checks, %d failed\n", ncheck, nfail));
  PetscCall(PetscFinalize());
  return nfail ? 1 : 0;
}
