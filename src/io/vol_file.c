/* Grid volume files (io/vol_io.h). The size is checked against the header
 * before the grid is allocated, so a short or truncated file allocates
 * nothing beyond its own bytes. */
#include "io/vol_io.h"

#include <math.h>
#include <string.h>

#include "core/alloc.h"
#include "core/file.h"
#include "shapes/sdf.h"

#define VOL_HEADER_BYTES 48u

static int32_t read_i32(const unsigned char *p)
{
    uint32_t v = (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
    int32_t r;
    memcpy(&r, &v, sizeof r);
    return r;
}

static float read_f32(const unsigned char *p)
{
    uint32_t v = (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
    float r;
    memcpy(&r, &v, sizeof r);
    return r;
}

pn_status vol_read_grid(const char *path, shape *out, errbuf *err)
{
    char *data = NULL;
    size_t size = 0;
    pn_status st = file_read_all(path, "volume file", PN_MAX_VOL_FILE_BYTES, &data, &size, err);
    if (st != PN_OK) return st;
    const unsigned char *b = (const unsigned char *)data;
    if (size < VOL_HEADER_BYTES || memcmp(b, "VOL", 3) != 0) {
        st = pn_error(err, PN_ERROR_PARSE, "%s: not a volume file (it does not start with 'VOL' and a 48-byte header)",
                      path);
        goto done;
    }
    if (b[3] != 3) {
        st = pn_error(err, PN_ERROR_PARSE, "%s: volume file version %u (only version 3 is read)", path, (unsigned)b[3]);
        goto done;
    }
    int32_t enc = read_i32(b + 4), res[3] = {read_i32(b + 8), read_i32(b + 12), read_i32(b + 16)};
    int32_t channels = read_i32(b + 20);
    if (enc != 1) {
        st = pn_error(err, PN_ERROR_PARSE, "%s: volume encoding %d (only 1, float32, is read)", path, (int)enc);
        goto done;
    }
    if (channels != 1) {
        st = pn_error(err, PN_ERROR_PARSE, "%s: an SDF grid has 1 channel, this volume has %d", path, (int)channels);
        goto done;
    }
    for (int a = 0; a < 3; ++a)
        if (res[a] < 2 || res[a] > (int32_t)SDF_MAX_RES) {
            st = pn_error(err, PN_ERROR_PARSE, "%s: grid size %d x %d x %d (each side from 2 to %u points)", path,
                          (int)res[0], (int)res[1], (int)res[2], SDF_MAX_RES);
            goto done;
        }
    size_t n = (size_t)res[0] * (size_t)res[1] * (size_t)res[2];
    if (size - VOL_HEADER_BYTES != 4u * n) {
        st = pn_error(err, PN_ERROR_PARSE, "%s: %zu bytes of values, the header's %d x %d x %d grid needs %zu", path,
                      size - VOL_HEADER_BYTES, (int)res[0], (int)res[1], (int)res[2], 4u * n);
        goto done;
    }
    float *grid = mem_malloc(n * sizeof(float));
    if (!grid) {
        st = pn_error(err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory for a %zu-point grid", path, n);
        goto done;
    }
    for (size_t k = 0; k < n; ++k) {
        grid[k] = read_f32(b + VOL_HEADER_BYTES + 4u * k);
        if (!isfinite(grid[k])) {
            mem_free(grid);
            st = pn_error(err, PN_ERROR_PARSE, "%s: grid value %zu is not finite", path, k);
            goto done;
        }
    }
    mem_free(out->grid);
    out->grid = grid;
    for (int a = 0; a < 3; ++a) out->grid_res[a] = (uint32_t)res[a];
done:
    mem_free(data);
    return st;
}
