/* --tangent FILE.npy as `penumbra fd` and `penumbra forward` read it
 * (cli/tangent.c over cli/npy.c), for a parameter of 12 floats: the four
 * vertex positions of a quad. */
#include <stdlib.h>

#include "fuzz.h"
#include "npy.h"
#include "tangent.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const float values[12] = {-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0};
    const char *path = fuzz_path("tangent.npy");
    fuzz_write(path, data, size);
    char err[512];
    float *t = NULL;
    if (tangent_parse(path, "positions", 12, values, &t, err, sizeof err) == 0) free(t);
    /* and the reader alone, whatever the element count */
    float *all = NULL;
    size_t n = 0;
    if (npy_read_floats(path, &all, &n, err, sizeof err) == 0) {
        volatile float sum = 0.0f;
        for (size_t i = 0; i < n; ++i) sum += all[i];
        (void)sum;
        free(all);
    }
    return 0;
}
