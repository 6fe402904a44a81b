/* A deterministic fuzz campaign over the mesh readers: every seed file in the corpus (one folder
   per format: fe/, off/, h5/) gives -fuzz_mutants mutants from a fixed seed, and each must load
   or be refused cleanly (fuzz_target.c). A mutant that hangs for -fuzz_timeout seconds stops the
   campaign. Mutant k of seed file F is the same on every machine, so a finding is reproduced with
   -fuzz_only F:k (its bytes are kept as DIR/finding.EXT). */
#include "fuzz_target.h"
#include <ctype.h>
#include <dirent.h>
#include <signal.h>
#include <unistd.h>

typedef struct {
  unsigned char *b;
  size_t         n, cap;
} Buf;

static PetscErrorCode BufReserve(Buf *b, size_t n)
{
  PetscFunctionBeginUser;
  if (n <= b->cap) PetscFunctionReturn(PETSC_SUCCESS);
  b->cap = PetscMax(2 * b->cap, n);
  PetscCall(PetscRealloc(b->cap, &b->b));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode BufInsert(Buf *b, size_t at, const unsigned char *src, size_t len)
{
  PetscFunctionBeginUser;
  PetscCall(BufReserve(b, b->n + len + 1));
  memmove(b->b + at + len, b->b + at, b->n - at);
  memcpy(b->b + at, src, len);
  b->n += len;
  PetscFunctionReturn(PETSC_SUCCESS);
}

static void BufErase(Buf *b, size_t at, size_t len)
{
  len = PetscMin(len, b->n - at);
  memmove(b->b + at, b->b + at + len, b->n - at - len);
  b->n -= len;
}

/* splitmix64: one stream per (campaign seed, file, mutant) */
static uint64_t Next(uint64_t *s)
{
  uint64_t z = (*s += 0x9e3779b97f4a7c15ULL);
  z          = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z          = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
static size_t Below(uint64_t *s, size_t n)
{
  return n ? (size_t)(Next(s) % n) : 0;
}

static uint64_t Hash(const char *t)
{
  uint64_t h = 1469598103934665603ULL;
  for (; *t; t++) h = (h ^ (unsigned char)*t) * 1099511628211ULL;
  return h;
}

/* Tokens that reach the corners of the grammars: extreme numbers, structure, comments, macros. */
static const char *const Tokens[] = {
    " 2147483648",
    " -2147483649",
    " 9223372036854775807",
    " 4294967296",
    " 1e999",
    " -1e-999",
    " nan",
    " inf",
    " 0x10",
    " -0",
    " 0",
    " -1",
    "\n",
    "\\\n",
    "/*",
    "*/",
    "//",
    "\"",
    "(",
    ")",
    "((((((((((((",
    " ^ ",
    " ** ",
    " / 0",
    ",",
    ";",
    ":",
    ":=",
    "TORUS\n",
    "TORUS_FILLED\nperiods\n1 0 0\n0 1 0\n0 0 1\n",
    "periods\n",
    "vertices\n",
    "edges\n",
    "faces\n",
    "bodies\n",
    "read\n",
    "#define A A\n",
    "#define B 2*B\n",
    "#define C\n",
    "PARAMETER q = 2^1023*8\n",
    "PARAMETER r = sqrt(-1)\n",
    " * * *",
    " + - *",
    " fixed",
    " volume 1",
    " volconst 1e308",
    " boundary 1",
    " constraint 1",
    " color red",
    "view_transforms 2\n",
    "view_matrix 1 0 0 0\n",
    "integral_order\n",
    "symmetric_content\n",
    "{",
    "}",
    "OFF\n",
    "3 0 1 2\n",
    "4 0 1 2 3\n",
    "2000000000 1 0\n",
    "\0",
    "\xff\xfe",
};
/* 32-bit patterns for binary files */
static const uint32_t Words[] = {0, 1, 0x7fffffffu, 0x80000000u, 0xffffffffu, 0x7ff00000u, 0x100u};

static PetscErrorCode Mutate(Buf *b, uint64_t *s, PetscBool binary)
{
  int nmut = 1 + (int)Below(s, 4);

  PetscFunctionBeginUser;
  for (int k = 0; k < nmut; k++) {
    size_t at = Below(s, b->n + 1), len;
    switch (Below(s, binary ? 6 : 8)) {
    case 0: /* flip a bit */
      if (b->n) b->b[Below(s, b->n)] ^= (unsigned char)(1u << Below(s, 8));
      break;
    case 1: /* any byte */
      if (b->n) b->b[Below(s, b->n)] = (unsigned char)Below(s, 256);
      break;
    case 2: /* delete a run */
      if (at < b->n) BufErase(b, at, 1 + Below(s, binary ? 64 : 16));
      break;
    case 3: { /* repeat a run */
      size_t from = Below(s, b->n);
      len         = PetscMin(b->n - from, 1 + Below(s, 256));
      if (b->n) {
        unsigned char *copy;
        PetscCall(PetscMalloc1(len, &copy));
        memcpy(copy, b->b + from, len);
        PetscCall(BufInsert(b, at, copy, len));
        PetscCall(PetscFree(copy));
      }
    } break;
    case 4: /* truncate */
      b->n = at;
      break;
    case 5:
      if (binary && b->n >= 4) { /* an extreme 32-bit word, at a 4-byte boundary */
        uint32_t w = Words[Below(s, sizeof(Words) / sizeof(Words[0]))];
        memcpy(b->b + (Below(s, b->n / 4) * 4), &w, 4);
      } else if (!binary) { /* a token */
        const char *t = Tokens[Below(s, sizeof(Tokens) / sizeof(Tokens[0]))];
        PetscCall(BufInsert(b, at, (const unsigned char *)t, t[0] ? strlen(t) : 1));
      }
      break;
    case 6: { /* replace the number at or after a position by an extreme one */
      size_t      i = at, j;
      const char *t = Tokens[Below(s, 12)];
      while (i < b->n && !isdigit(b->b[i])) i++;
      for (j = i; j < b->n && (isdigit(b->b[j]) || b->b[j] == '.'); j++) {
      }
      BufErase(b, i, j - i);
      PetscCall(BufInsert(b, PetscMin(i, b->n), (const unsigned char *)t + 1, strlen(t) - 1));
    } break;
    default: { /* move a line elsewhere */
      size_t i = at, j;
      while (i > 0 && b->b[i - 1] != '\n') i--;
      for (j = i; j < b->n && b->b[j] != '\n'; j++) {
      }
      len = j - i;
      if (len && len < 4096) {
        unsigned char line[4096];
        memcpy(line, b->b + i, len);
        BufErase(b, i, len);
        PetscCall(BufInsert(b, Below(s, b->n + 1), line, len));
      }
    }
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ReadAll(const char path[], Buf *b)
{
  FILE *fp = fopen(path, "rb");
  long  n;

  PetscFunctionBeginUser;
  PetscCheck(fp, PETSC_COMM_SELF, PETSC_ERR_FILE_OPEN, "Cannot open seed %s", path);
  PetscCheck(!fseek(fp, 0, SEEK_END) && (n = ftell(fp)) >= 0 && !fseek(fp, 0, SEEK_SET), PETSC_COMM_SELF, PETSC_ERR_FILE_READ, "Cannot size seed %s", path);
  PetscCall(BufReserve(b, (size_t)n + 1));
  b->n = fread(b->b, 1, (size_t)n, fp);
  (void)fclose(fp);
  PetscCheck(b->n == (size_t)n, PETSC_COMM_SELF, PETSC_ERR_FILE_READ, "Short read of seed %s", path);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static volatile sig_atomic_t current = -1;
static void                  OnAlarm(int sig)
{
  static const char msg[] = "fuzz_campaign: a mutant hangs (see the last 'mutant' line; its bytes are DIR/finding.*)\n";
  (void)sig;
  (void)!write(2, msg, sizeof(msg) - 1);
  _exit(3);
}

/* Sorted seed names of one format's folder. */
static PetscErrorCode ListSeeds(const char dir[], char ***names, PetscInt *n)
{
  DIR           *d = opendir(dir);
  struct dirent *e;

  PetscFunctionBeginUser;
  *n     = 0;
  *names = NULL;
  if (!d) PetscFunctionReturn(PETSC_SUCCESS);
  while ((e = readdir(d))) {
    if (e->d_name[0] == '.') continue;
    PetscCall(PetscRealloc((*n + 1) * sizeof(char *), names));
    PetscCall(PetscStrallocpy(e->d_name, &(*names)[(*n)++]));
  }
  (void)closedir(d);
  for (PetscInt i = 1; i < *n; i++)
    for (PetscInt j = i; j > 0 && strcmp((*names)[j - 1], (*names)[j]) > 0; j--) {
      char *t         = (*names)[j];
      (*names)[j]     = (*names)[j - 1];
      (*names)[j - 1] = t;
    }
  PetscFunctionReturn(PETSC_SUCCESS);
}

int main(int argc, char **argv)
{
  char      corpus[PETSC_MAX_PATH_LEN] = "tests/fuzz/corpus", work[PETSC_MAX_PATH_LEN] = "fuzz_work", only[PETSC_MAX_PATH_LEN] = "";
  PetscInt  nmut = 40, seed = 20261217, timeout = 60, count[ERM_FUZZ_NFORMATS][3] = {{0}}, nfind = 0;
  PetscBool verbose = PETSC_FALSE;
  Buf       orig = {0}, b = {0};

  PetscCall(PetscInitialize(&argc, &argv, NULL, "Deterministic fuzz campaign over the mesh readers"));
  PetscOptionsBegin(PETSC_COMM_WORLD, NULL, "Fuzz campaign", NULL);
  PetscCall(PetscOptionsString("-fuzz_corpus", "Seed corpus (folders fe, off, h5)", NULL, corpus, corpus, sizeof(corpus), NULL));
  PetscCall(PetscOptionsString("-fuzz_work", "Folder for the mutants and findings", NULL, work, work, sizeof(work), NULL));
  PetscCall(PetscOptionsInt("-fuzz_mutants", "Mutants per seed file", NULL, nmut, &nmut, NULL));
  PetscCall(PetscOptionsInt("-fuzz_seed", "Campaign seed", NULL, seed, &seed, NULL));
  PetscCall(PetscOptionsInt("-fuzz_timeout", "Seconds a mutant may take before it counts as a hang", NULL, timeout, &timeout, NULL));
  PetscCall(PetscOptionsString("-fuzz_only", "Run one mutant, FORMAT/FILE:K", NULL, only, only, sizeof(only), NULL));
  PetscCall(PetscOptionsBool("-fuzz_verbose", "Print every outcome", NULL, verbose, &verbose, NULL));
  PetscOptionsEnd();
  (void)mkdir(work, 0777);
  (void)signal(SIGALRM, OnAlarm);

  for (int f = 0; f < ERM_FUZZ_NFORMATS; f++) {
    char     dir[PETSC_MAX_PATH_LEN];
    char   **names;
    PetscInt nseed;
    PetscCall(PetscSNPrintf(dir, sizeof(dir), "%s/%s", corpus, ErmFuzzFormats[f]));
    PetscCall(ListSeeds(dir, &names, &nseed));
    PetscCheck(nseed > 0, PETSC_COMM_WORLD, PETSC_ERR_FILE_OPEN, "No seed files in %s: give the corpus folder with -fuzz_corpus", dir);
    for (PetscInt i = 0; i < nseed; i++) {
      char path[PETSC_MAX_PATH_LEN], id[PETSC_MAX_PATH_LEN];
      PetscCall(PetscSNPrintf(id, sizeof(id), "%s/%s", ErmFuzzFormats[f], names[i]));
      PetscCall(PetscSNPrintf(path, sizeof(path), "%s/%s", corpus, id));
      PetscCall(ReadAll(path, &orig));
      for (PetscInt k = -1; k < nmut; k++) { /* k = -1: the seed itself */
        ErmFuzzOutcome out;
        char           why[2048], key[PETSC_MAX_PATH_LEN + 32];
        uint64_t       s = (uint64_t)seed ^ Hash(id) ^ ((uint64_t)(k + 1) << 32);
        PetscCall(PetscSNPrintf(key, sizeof(key), "%s:%" PetscInt_FMT, id, k));
        if (only[0] && strcmp(only, key)) continue;
        b.n = 0;
        PetscCall(BufInsert(&b, 0, orig.b, orig.n));
        if (k >= 0) PetscCall(Mutate(&b, &s, f == 2 ? PETSC_TRUE : PETSC_FALSE));
        {
          /* keep the bytes under a stable name first: a crash or hang leaves them behind */
          char  keep[PETSC_MAX_PATH_LEN];
          FILE *fp;
          PetscCall(PetscSNPrintf(keep, sizeof(keep), "%s/finding.%s", work, ErmFuzzFormats[f]));
          fp = fopen(keep, "wb");
          if (fp) {
            (void)!fwrite(b.b, 1, b.n, fp);
            (void)fclose(fp);
          }
        }
        if (verbose || only[0]) PetscCall(PetscPrintf(PETSC_COMM_WORLD, "mutant %s (%zu bytes)\n", key, b.n));
        current = (sig_atomic_t)k;
        alarm((unsigned)timeout);
        PetscCall(ErmFuzzLoad(work, f, b.b, b.n, &out, why, sizeof(why)));
        alarm(0);
        count[f][out]++;
        if (out == ERM_FUZZ_FINDING) {
          nfind++;
          PetscCall(PetscPrintf(PETSC_COMM_WORLD, "FINDING %s: %s\n", key, why));
        } else if (verbose || only[0])
          PetscCall(PetscPrintf(PETSC_COMM_WORLD, "  %s: %s\n", out == ERM_FUZZ_LOADED ? "loaded" : "refused", out == ERM_FUZZ_LOADED ? "" : why));
        if (k == -1 && !only[0] && out != ERM_FUZZ_LOADED) {
          nfind++;
          PetscCall(PetscPrintf(PETSC_COMM_WORLD, "FINDING %s: the seed itself must load (%s)\n", key, why));
        }
      }
      PetscCall(PetscFree(names[i]));
    }
    PetscCall(PetscFree(names));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "fuzz_campaign %s: %" PetscInt_FMT " seeds, %" PetscInt_FMT " loaded, %" PetscInt_FMT " refused cleanly, %" PetscInt_FMT " findings\n", ErmFuzzFormats[f], nseed, count[f][ERM_FUZZ_LOADED], count[f][ERM_FUZZ_REFUSED], count[f][ERM_FUZZ_FINDING]));
  }
  PetscCall(PetscFree(orig.b));
  PetscCall(PetscFree(b.b));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "fuzz_campaign: seed %" PetscInt_FMT ", %" PetscInt_FMT " mutants per seed file, %" PetscInt_FMT " findings\n", seed, nmut, nfind));
  PetscCall(PetscFinalize());
  return nfind ? 1 : 0;
}
