/* The Surface Evolver (.fe) reader's state and its lexical layer (io_fe_lex.c: logical lines,
   #define macros, words, integers, expressions, PARAMETER; io_fe_report.c: unsupported and
   ignored constructs),
   shared by the files of the reader (io_fe*.c). Library code only. */
#ifndef ERMORPH_IO_FE_H
#define ERMORPH_IO_FE_H

#include "ioimpl.h"
#include <ctype.h>

#define FE_NAME_LEN 64

typedef enum {
  FE_NONE,
  FE_VERTICES,
  FE_EDGES,
  FE_FACES,
  FE_BODIES
} FeSection;

/* A compiled expression (a postfix program), evaluated for given values of its variables, so a
   formula such as a boundary's "x1: R*cos(p1)" can be evaluated again after loading. */
typedef struct _n_ErmExpr *ErmExpr;

/* The postfix program (io_fe_lex.c compiles and evaluates it, io_fe_expr.c prints it). */
typedef enum {
  FE_OP_CONST,
  FE_OP_VAR,
  FE_OP_NEG,
  FE_OP_ADD,
  FE_OP_SUB,
  FE_OP_MUL,
  FE_OP_DIV,
  FE_OP_POW,
  FE_OP_FUNC1,
  FE_OP_FUNC2
} FeOpCode;

typedef struct {
  FeOpCode  op;
  PetscInt  arg; /* variable or function */
  PetscReal c;
} FeOp;

struct _n_ErmExpr {
  PetscInt   n, cap, depth, maxdepth;
  FeOp      *code;
  PetscReal *stack;
};

/* Constructs gathered while reading, reported together: one line per keyword with every line
   it occurs on (the unsupported ones refuse the file; the ignored ones are one note). */
typedef struct {
  char     kw[FE_NAME_LEN]; /* as first written */
  PetscInt n, max;          /* lines it occurs on, ascending */
  int     *lines;
} FeReport;

typedef struct {
  FeReport *r;
  PetscInt  n, max;
} FeReports;

typedef struct {
  const char *path;
  char       *text; /* whole file, NUL-terminated */
  size_t      pos;
  int         pline; /* physical line at pos */
  char       *buf;   /* current logical line: comments removed, continuations joined, macros expanded */
  size_t      bufcap;
  int         line;  /* first physical line of buf */
  const char *s;     /* cursor in buf */
  int         depth; /* expression nesting, guards the recursion */
  PetscBool   failed;
  char        msg[ERM_IO_MSG_LEN];

  PetscInt npar, maxpar; /* PARAMETER name = value */
  char (*pname)[FE_NAME_LEN];
  PetscReal *pval;

  PetscInt nmac, maxmac; /* #define name text (names are case-sensitive, as in SE) */
  char (*mname)[FE_NAME_LEN];
  char **mtext;

  ErmExpr            expr, scratch; /* being compiled; reused by FeExpr */
  PetscInt           nvar;          /* variables of the expression being compiled */
  const char *const *var;

  FeReports unsupported, ignored;
  PetscBool skip_block; /* inside the continuation lines of an unsupported top-level construct */

  /* "// ermorph: cell Lx Ly Lz periodic px py pz", written by ErmMeshSaveFE */
  PetscBool has_pragma;
  int       pragma_line;
  PetscReal pragma_L[3];
  PetscBool pragma_periodic[3];

  PetscBool torus, have_periods;
  int       torus_line, periods_line;
  PetscReal period[9];

  FeSection section;

  PetscInt   nv, maxv;
  PetscInt  *vid, *vsort_id, *vsort_idx;
  PetscReal *vx;
  PetscBool *vfix;
  int       *vline;

  PetscInt   ne, maxe;
  PetscInt  *eid, *ev, *esort_id, *esort_idx;
  int       *ew, *eline;
  PetscBool *efix;
  PetscInt  *euse;   /* faces using each edge */
  PetscInt  *efaces; /* 3 ne: the first three faces (file ids) using each edge */

  PetscInt  nfc, maxfc; /* faces as given in the file */
  PetscInt *fid, *fsort_id;
  int      *fline;

  PetscInt   nt, maxt; /* triangles after splitting */
  PetscInt  *tv;
  ErmOffset *toff;

  PetscInt  nbody;
  int       body_line; /* the first body's line */
  PetscBool has_volume;
  PetscReal volume, volconst;

  /* several bodies and boundary wires (io_fe_bodies.c) */
  PetscInt  *fsort_idx; /* face lookup: sorted ids -> index */
  PetscInt  *tface;     /* per triangle: the file face it comes from */
  PetscInt  *fbody;     /* 2 per file face: the body behind it (listed +), in front (listed -); -1 */
  PetscInt   maxbody;
  PetscInt  *bid;       /* file id of each body */
  PetscBool *bhas;
  PetscReal *bvol;      /* volume - volconst */
  PetscInt   nwire, maxwire, open_wire; /* open_wire: the boundary whose x1: x2: x3: lines follow, -1 */
  PetscInt  *wid;
  int       *wline;
  ErmExpr   *wx;        /* 3 per wire */
  PetscInt  *vwire;     /* per vertex: wire index, -1 */
  PetscReal *vpar;      /* per vertex: parameter on its wire */
} FeParser;

/* Bodies and wires (io_fe_bodies.c) */
PETSC_INTERN PetscErrorCode FeBoundary(FeParser *);
PETSC_INTERN PetscBool      FeWireFormulaLine(FeParser *);
PETSC_INTERN PetscErrorCode FeWireFormula(FeParser *);
PETSC_INTERN PetscErrorCode FeLookupWire(FeParser *, PetscInt id, PetscInt *w);
PETSC_INTERN PetscErrorCode FeVertexOnWire(FeParser *, PetscInt v, PetscInt w, PetscReal param);
PETSC_INTERN PetscErrorCode FeBodyFaces(FeParser *, PetscInt body, PetscInt nf, const PetscInt faces[]);
PETSC_INTERN PetscErrorCode FeBodiesAndWiresToMesh(FeParser *, MPI_Comm, PetscInt nv, const PetscInt map[], ErmMesh);
PETSC_INTERN PetscErrorCode FeBodiesDestroy(FeParser *);

/* Report a file error once (file:line: ...); parsing stops at the next FE_CHECK. */
PETSC_INTERN PetscErrorCode FeFail(FeParser *, const char fmt[], ...) PETSC_ATTRIBUTE_FORMAT(2, 3);

/* Report a file error and return from the calling parse function. */
#define FE_FAIL(p, ...)                  \
  do {                                   \
    PetscCall(FeFail((p), __VA_ARGS__)); \
    PetscFunctionReturn(PETSC_SUCCESS);  \
  } while (0)
#define FE_CHECK(p)                                      \
  do {                                                   \
    if ((p)->failed) PetscFunctionReturn(PETSC_SUCCESS); \
  } while (0)

/* Lines and words */
PETSC_INTERN PetscErrorCode FeNextLine(FeParser *, PetscBool *eof);
PETSC_INTERN void           FeSkip(FeParser *);
PETSC_INTERN PetscBool      FeAtEnd(FeParser *);
PETSC_INTERN void           FePeekWord(FeParser *, char name[FE_NAME_LEN], const char **end);
PETSC_INTERN PetscBool      FeIs(const char a[], const char b[]);
PETSC_INTERN PetscBool      FeIntStarts(FeParser *);
PETSC_INTERN PetscErrorCode FeReadInt(FeParser *, const char what[], PetscInt *);

/* Expressions: numbers, + - * / ^ **, parentheses, pi, functions, PARAMETERs (and variables) */
PETSC_INTERN PetscBool      FeExprStarts(FeParser *);
PETSC_INTERN PetscErrorCode FeExpr(FeParser *, PetscBool list, PetscReal *);
PETSC_INTERN PetscErrorCode FeExprCompile(FeParser *, PetscBool list, PetscInt nvar, const char *const var[], ErmExpr *);
PETSC_INTERN PetscReal      ErmExprEvaluate(ErmExpr, const PetscReal var[]);
PETSC_INTERN PetscErrorCode ErmExprDestroy(ErmExpr *);
PETSC_INTERN PetscErrorCode ErmExprBcast(MPI_Comm, ErmExpr *);
PETSC_INTERN const char    *FeFunctionName(PetscInt nargs, PetscInt i);
/* io_fe_expr.c: an expression as text that compiles back to the same program (constants %.17g,
   every operation parenthesised), and a formula in the variables var compiled from such text. */
PETSC_INTERN PetscErrorCode ErmExprToString(ErmExpr, const char *const var[], char **text);
PETSC_INTERN PetscErrorCode ErmExprParse(const char text[], PetscInt nvar, const char *const var[], ErmExpr *, PetscBool *ok, char msg[], size_t len);
PETSC_INTERN PetscErrorCode FeReadNumbers(FeParser *, PetscInt n, const char what[], PetscReal v[]);
PETSC_INTERN PetscErrorCode FeParameter(FeParser *);

/* Reports */
PETSC_INTERN PetscErrorCode FeUnsupported(FeParser *, const char kw[]);
PETSC_INTERN PetscErrorCode FeIgnored(FeParser *, const char kw[]);
PETSC_INTERN PetscBool      FeIsContinuation(FeParser *);
PETSC_INTERN PetscErrorCode FeMessage(FeParser *, char msg[], size_t len);
PETSC_INTERN PetscErrorCode FeNoteIgnored(FeParser *);
PETSC_INTERN PetscErrorCode FeReportsDestroy(FeReports *);
PETSC_INTERN PetscErrorCode FeLexDestroy(FeParser *);

#endif
