/* One fuzz input through one mesh reader: the bytes go to a file with the format's extension and
   ErmMeshLoad reads it. A clean outcome is a valid mesh, or a refusal as a file error whose
   message names the file; anything else (a crash, a hang, a memory error, an error without a
   message, a mesh left behind) is a finding. Used by fuzz_campaign.c (deterministic, in the
   suite) and, built with -DERM_LIBFUZZER, as a libFuzzer target (bench/fuzz.sh). */
#include "fuzz_target.h"
#include <unistd.h>

const char *ErmFuzzFormats[ERM_FUZZ_NFORMATS] = {"fe", "off", "h5"};

PetscErrorCode ErmFuzzLoad(const char dir[], int format, const unsigned char data[], size_t size, ErmFuzzOutcome *out, char why[], size_t len)
{
  char           path[PETSC_MAX_PATH_LEN];
  FILE          *fp;
  ErmMesh        m = NULL;
  PetscErrorCode ierr;
  PetscMPIInt    rank;

  PetscFunctionBeginUser;
  *out   = ERM_FUZZ_FINDING;
  why[0] = 0;
  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/mutant.%s", dir, ErmFuzzFormats[format]));
  /* rank 0 writes, every rank reads: a refusal must reach all ranks without a hang */
  PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
  if (rank == 0) {
    fp = fopen(path, "wb");
    PetscCheck(fp, PETSC_COMM_SELF, PETSC_ERR_FILE_OPEN, "Cannot write the fuzz input %s", path);
    PetscCheck(fwrite(data, 1, size, fp) == size && !fclose(fp), PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "Cannot write the fuzz input %s", path);
  }
  PetscCallMPI(MPI_Barrier(PETSC_COMM_WORLD));

  PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
  ierr = ErmMeshLoad(PETSC_COMM_WORLD, path, &m);
  PetscCall(PetscPopErrorHandler());
  if (!ierr) {
    PetscInt nv, nf;
    PetscCall(ErmMeshGetSizes(m, &nv, &nf, NULL, NULL)); /* global counts */
    if (nv > 0 && nf > 0)
      *out = ERM_FUZZ_LOADED;
    else
      PetscCall(PetscSNPrintf(why, len, "loaded a mesh with %" PetscInt_FMT " vertices and %" PetscInt_FMT " faces", nv, nf));
    PetscCall(ErmMeshDestroy(&m));
  } else {
    const char *text;
    char       *specific = NULL;
    PetscCall(PetscErrorMessage(ierr, &text, &specific));
    if (m)
      PetscCall(PetscSNPrintf(why, len, "refused (%s) but left a mesh", specific ? specific : text));
    else if (ierr == PETSC_ERR_MEM || ierr == PETSC_ERR_ARG_CORRUPT || ierr == PETSC_ERR_PLIB || ierr == PETSC_ERR_LIB || ierr == PETSC_ERR_FP)
      PetscCall(PetscSNPrintf(why, len, "refused as an internal error (%s): %s", text, specific ? specific : ""));
    else if (!specific || !strstr(specific, "mutant."))
      PetscCall(PetscSNPrintf(why, len, "the refusal does not name the file: '%s'", specific ? specific : text));
    else {
      *out = ERM_FUZZ_REFUSED;
      PetscCall(PetscSNPrintf(why, len, "%s", specific));
    }
  }
  PetscCallMPI(MPI_Barrier(PETSC_COMM_WORLD));
  if (rank == 0) (void)unlink(path);
  PetscFunctionReturn(PETSC_SUCCESS);
}

#if defined(ERM_LIBFUZZER)
/* The format is fixed at compile time (-DERM_FUZZ_FORMAT_NAME="fe", "off" or "h5"): one binary
   per reader. PETSc sees no options: libFuzzer's own (-max_total_time=...) are not PETSc's. */
static int format = -1;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
  (void)argc;
  (void)argv;
  PetscCall(PetscInitializeNoArguments());
  for (int f = 0; f < ERM_FUZZ_NFORMATS; f++)
    if (!strcmp(ErmFuzzFormats[f], ERM_FUZZ_FORMAT_NAME)) format = f;
  return format < 0;
}

int LLVMFuzzerTestOneInput(const unsigned char *data, size_t size)
{
  ErmFuzzOutcome out;
  char           why[2048];
  char           dir[64];

  (void)snprintf(dir, sizeof(dir), "/tmp/ermfuzz.%d", (int)getpid());
  (void)mkdir(dir, 0700);
  if (ErmFuzzLoad(dir, format, data, size, &out, why, sizeof(why))) abort();
  if (out == ERM_FUZZ_FINDING) {
    fprintf(stderr, "ermorph fuzz finding (%s reader): %s\n", ErmFuzzFormats[format], why);
    abort();
  }
  return 0;
}
#endif
