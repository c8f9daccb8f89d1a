/* Image files through pn_image_read, one harness per reader: built with
 * FUZZ_EXT ".exr" (OpenEXR), ".png" (stb: the input is named .jpg when it
 * starts as a JPEG does and .hdr as a Radiance file does, since a file must
 * be what its extension says), ".pfm" or ".npy". */
#include <stdlib.h>
#include <string.h>

#include "fuzz.h"
#include "penumbra/penumbra.h"

#ifndef FUZZ_EXT
#error "build with -DFUZZ_EXT=\".exr\" (or .png, .pfm, .npy)"
#endif

static pn_context *ctx;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    if (pn_context_create(1, &ctx) != PN_OK) abort();
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *name = "input" FUZZ_EXT;
    if (strcmp(FUZZ_EXT, ".png") == 0 && size >= 2 && data[0] == 0xFF && data[1] == 0xD8) name = "input.jpg";
    if (strcmp(FUZZ_EXT, ".png") == 0 && size >= 2 && data[0] == '#' && data[1] == '?') name = "input.hdr";
    const char *path = fuzz_path(name);
    fuzz_write(path, data, size);
    uint32_t w = 0, h = 0;
    float *px = NULL;
    if (pn_image_read(ctx, path, &w, &h, &px) == PN_OK) {
        /* every pixel must be readable: ASan finds a buffer smaller than w x h */
        volatile float sum = 0.0f;
        for (size_t i = 0; i < (size_t)w * h * 3; ++i) sum += px[i];
        (void)sum;
    }
    pn_free(px);
    return 0;
}
