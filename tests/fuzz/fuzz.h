/* Shared by the libFuzzer harnesses (tests/fuzz/fuzz_*.c): the entry point's
 * prototype and a per-process scratch folder for readers that only take a
 * path. */
#ifndef PN_FUZZ_FUZZ_H
#define PN_FUZZ_FUZZ_H

#include <stddef.h>
#include <stdint.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerInitialize(int *argc, char ***argv);

/* The path of `name` in this process's scratch folder (created on first use
 * under $TMPDIR or /tmp, removed with its files at exit). The string is
 * valid until the next call. */
const char *fuzz_path(const char *name);
/* Replaces the file at path with size bytes of data; aborts on failure (a
 * harness that cannot write its input would test nothing). */
void fuzz_write(const char *path, const uint8_t *data, size_t size);

#endif
