/* The fuzz target shared by the deterministic campaign and the libFuzzer build. */
#ifndef ERM_FUZZ_TARGET_H
#define ERM_FUZZ_TARGET_H

#include <ermorph.h>
#include <sys/stat.h>

#define ERM_FUZZ_NFORMATS 3
extern const char *ErmFuzzFormats[ERM_FUZZ_NFORMATS]; /* file extensions: fe, off, h5 */

typedef enum {
  ERM_FUZZ_LOADED,
  ERM_FUZZ_REFUSED,
  ERM_FUZZ_FINDING
} ErmFuzzOutcome;

/* Write data as DIR/mutant.EXT, load it, classify the outcome; why says what happened. */
PetscErrorCode ErmFuzzLoad(const char dir[], int format, const unsigned char data[], size_t size, ErmFuzzOutcome *out, char why[], size_t len);

#endif
