/* Writes the binary seed corpora of the harnesses, with the project's own
 * writers where it has one and small hand-made ones for the variants it does
 * not write (EXR compressions, half and tiled EXR, 16-bit PNG, JPEG, HDR,
 * big-endian PFM, float64 and version-2 NPY, binary PLY):
 *     fuzz_seeds DIR   fills DIR/<harness>/ (the folders must exist).
 * The text seeds (scenes, OBJ, ASCII PLY) are files in tests/fuzz/corpus/. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <openexr.h>
#include <zlib.h>
#include <stb/stb_image_write.h>

#include "core/image.h"
#include "npy.h"

static const char *out_dir;

static const char *seed_path(const char *harness, const char *name)
{
    static char buf[1024];
    snprintf(buf, sizeof buf, "%s/%s/%s", out_dir, harness, name);
    return buf;
}

static void write_bytes(const char *path, const void *data, size_t size)
{
    FILE *f = fopen(path, "wb");
    if (!f || fwrite(data, 1, size, f) != size || fclose(f) != 0) {
        perror(path);
        exit(1);
    }
}

/* A w x h x c test pattern in [0, 1]. */
static float *pattern(uint32_t w, uint32_t h, uint32_t c)
{
    float *p = malloc((size_t)w * h * c * sizeof *p);
    if (!p) exit(1);
    for (size_t i = 0; i < (size_t)w * h * c; ++i) p[i] = (float)((i * 37u) % 101u) / 100.0f;
    return p;
}

static void write_image(const char *harness, const char *name, uint32_t w, uint32_t h, uint32_t c)
{
    image img = {w, h, c, pattern(w, h, c)};
    errbuf err;
    if (image_write(seed_path(harness, name), &img, &err) != PN_OK) {
        fprintf(stderr, "fuzz_seeds: %s\n", err.msg);
        exit(1);
    }
    free(img.data);
}

/* ---- EXR: each compression, half and float, scanline and tiled ---------- */

static exr_result_t exr_chunks(exr_context_t ctxt, bool tiled, uint32_t w, uint32_t h, uint32_t tile,
                               exr_pixel_type_t type, uint8_t *const planes[3])
{
    exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
    bool inited = false;
    exr_result_t rv = EXR_ERR_SUCCESS;
    int32_t lines = 1;
    size_t elem = type == EXR_PIXEL_HALF ? 2 : 4;
    if (!tiled) rv = exr_get_scanlines_per_chunk(ctxt, 0, &lines);
    uint32_t nx = tiled ? (w + tile - 1) / tile : 1, ny = tiled ? (h + tile - 1) / tile : (h + (uint32_t)lines - 1) / (uint32_t)lines;
    for (uint32_t ty = 0; rv == EXR_ERR_SUCCESS && ty < ny; ++ty)
        for (uint32_t tx = 0; rv == EXR_ERR_SUCCESS && tx < nx; ++tx) {
            exr_chunk_info_t ci;
            rv = tiled ? exr_write_tile_chunk_info(ctxt, 0, (int)tx, (int)ty, 0, 0, &ci)
                       : exr_write_scanline_chunk_info(ctxt, 0, (int)(ty * (uint32_t)lines), &ci);
            if (rv == EXR_ERR_SUCCESS)
                rv = inited ? exr_encoding_update(ctxt, 0, &ci, &enc) : exr_encoding_initialize(ctxt, 0, &ci, &enc);
            if (rv != EXR_ERR_SUCCESS) break;
            for (int16_t i = 0; i < enc.channel_count; ++i) {
                exr_coding_channel_info_t *ch = &enc.channels[i];
                int k = ch->channel_name[0] == 'R' ? 0 : ch->channel_name[0] == 'G' ? 1 : 2;
                ch->encode_from_ptr = planes[k] + ((size_t)ci.start_y * w + (size_t)ci.start_x) * elem;
                ch->user_pixel_stride = (int32_t)elem;
                ch->user_line_stride = (int32_t)(w * elem);
                ch->user_data_type = (uint16_t)type;
                ch->user_bytes_per_element = (int16_t)elem;
            }
            if (!inited) {
                rv = exr_encoding_choose_default_routines(ctxt, 0, &enc);
                inited = rv == EXR_ERR_SUCCESS;
            }
            if (rv == EXR_ERR_SUCCESS) rv = exr_encoding_run(ctxt, 0, &enc);
        }
    if (inited) exr_encoding_destroy(ctxt, &enc);
    return rv;
}

static void write_exr(const char *name, exr_compression_t comp, exr_pixel_type_t type, bool tiled)
{
    const uint32_t w = 19, h = 21, tile = 8; /* not multiples of chunk or tile sizes */
    const char *path = seed_path("image_exr", name);
    uint8_t *planes[3];
    for (int k = 0; k < 3; ++k) {
        planes[k] = malloc((size_t)w * h * 4);
        if (!planes[k]) exit(1);
        for (size_t i = 0; i < (size_t)w * h; ++i) {
            if (type == EXR_PIXEL_HALF) {
                uint16_t v = (uint16_t)(0x3000u + (i * 97u + (size_t)k * 13u) % 0x0c00u); /* 0.125 .. 1 */
                memcpy(planes[k] + 2 * i, &v, 2);
            } else {
                float v = (float)((i * 37u + (size_t)k) % 101u) / 100.0f;
                memcpy(planes[k] + 4 * i, &v, 4);
            }
        }
    }
    exr_context_t ctxt = NULL;
    int part = 0;
    exr_result_t rv = exr_start_write(&ctxt, path, EXR_WRITE_FILE_DIRECTLY, NULL);
    if (rv == EXR_ERR_SUCCESS) rv = exr_add_part(ctxt, NULL, tiled ? EXR_STORAGE_TILED : EXR_STORAGE_SCANLINE, &part);
    if (rv == EXR_ERR_SUCCESS) rv = exr_initialize_required_attr_simple(ctxt, 0, (int32_t)w, (int32_t)h, comp);
    if (rv == EXR_ERR_SUCCESS && tiled)
        rv = exr_set_tile_descriptor(ctxt, 0, tile, tile, EXR_TILE_ONE_LEVEL, EXR_TILE_ROUND_DOWN);
    static const char *const names[3] = {"B", "G", "R"};
    for (int k = 0; k < 3 && rv == EXR_ERR_SUCCESS; ++k)
        rv = exr_add_channel(ctxt, 0, names[k], type, EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1);
    if (rv == EXR_ERR_SUCCESS) rv = exr_write_header(ctxt);
    if (rv == EXR_ERR_SUCCESS) rv = exr_chunks(ctxt, tiled, w, h, tile, type, planes);
    if (ctxt) exr_finish(&ctxt);
    for (int k = 0; k < 3; ++k) free(planes[k]);
    if (rv != EXR_ERR_SUCCESS) {
        fprintf(stderr, "fuzz_seeds: %s: %s\n", path, exr_get_default_error_message(rv));
        exit(1);
    }
}

/* ---- PNG with 16-bit samples (stb writes 8-bit only) -------------------- */

static uint32_t png_crc32(const unsigned char *p, size_t n, uint32_t crc)
{
    crc = ~crc;
    for (size_t i = 0; i < n; ++i) {
        crc ^= p[i];
        for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

/* A serialized file of two triangles (each its own shape, version `version`,
 * flags as given: normals, uv, double precision) and the offset table. */
static void write_serialized(const char *name, int version, uint32_t flags)
{
    unsigned char out[2048];
    size_t len = 0, offs[2];
    for (int k = 0; k < 2; ++k) {
        unsigned char raw[512];
        size_t n = 0;
        memcpy(raw, &flags, 4);
        n = 4;
        if (version == 4) {
            memcpy(raw + n, "mesh", 5);
            n += 5;
        }
        const uint64_t counts[2] = {3, 1};
        memcpy(raw + n, counts, 16);
        n += 16;
        int per = 3 + ((flags & 1u) ? 3 : 0) + ((flags & 2u) ? 2 : 0);
        for (int i = 0; i < 3 * per; ++i) {
            double v = (double)((i * 7 + k) % 5) * 0.25;
            if (flags & 0x2000u) {
                memcpy(raw + n, &v, 8);
                n += 8;
            } else {
                float f = (float)v;
                memcpy(raw + n, &f, 4);
                n += 4;
            }
        }
        const uint32_t tri[3] = {0, 1, 2};
        memcpy(raw + n, tri, 12);
        n += 12;
        offs[k] = len;
        out[len++] = 0x1C;
        out[len++] = 0x04;
        out[len++] = (unsigned char)version;
        out[len++] = 0;
        uLongf clen = (uLongf)(sizeof out - len - 64);
        if (compress2(out + len, &clen, raw, n, 6) != Z_OK) {
            fprintf(stderr, "fuzz_seeds: compress2 failed\n");
            exit(1);
        }
        len += clen;
    }
    for (int k = 0; k < 2; ++k) {
        uint64_t o = offs[k];
        memcpy(out + len, &o, version == 4 ? 8 : 4);
        len += version == 4 ? 8 : 4;
    }
    const uint32_t count = 2;
    memcpy(out + len, &count, 4);
    len += 4;
    write_bytes(seed_path("serialized", name), out, len);
}

static void put_be32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v >> 24);
    p[1] = (unsigned char)(v >> 16);
    p[2] = (unsigned char)(v >> 8);
    p[3] = (unsigned char)v;
}

static void chunk(FILE *f, const char *type, const unsigned char *data, uint32_t len)
{
    unsigned char head[8], tail[4];
    put_be32(head, len);
    memcpy(head + 4, type, 4);
    put_be32(tail, png_crc32(data, len, png_crc32(head + 4, 4, 0)));
    fwrite(head, 1, 8, f);
    fwrite(data, 1, len, f);
    fwrite(tail, 1, 4, f);
}

unsigned char *stbi_zlib_compress(unsigned char *data, int data_len, int *out_len, int quality);

static void write_png16(const char *name, uint32_t w, uint32_t h, int gray)
{
    uint32_t c = gray ? 1 : 3;
    size_t row = 1 + (size_t)w * c * 2, n = row * h;
    unsigned char *raw = calloc(n, 1);
    if (!raw) exit(1);
    for (size_t y = 0; y < h; ++y)
        for (size_t i = 0; i < (size_t)w * c; ++i) {
            unsigned v = (unsigned)((y * 977u + i * 131u) % 65536u);
            raw[y * row + 1 + 2 * i] = (unsigned char)(v >> 8);
            raw[y * row + 2 + 2 * i] = (unsigned char)v;
        }
    int zlen = 0;
    unsigned char *z = stbi_zlib_compress(raw, (int)n, &zlen, 8);
    unsigned char ihdr[13] = {0};
    put_be32(ihdr, w);
    put_be32(ihdr + 4, h);
    ihdr[8] = 16;
    ihdr[9] = gray ? 0 : 2;
    FILE *f = fopen(seed_path("image_stb", name), "wb");
    if (!f || !z) exit(1);
    fwrite("\x89PNG\r\n\x1a\n", 1, 8, f);
    chunk(f, "IHDR", ihdr, 13);
    chunk(f, "IDAT", z, (uint32_t)zlen);
    chunk(f, "IEND", NULL, 0);
    if (fclose(f) != 0) exit(1);
    free(z);
    free(raw);
}

/* ---- NPY variants that image_write does not produce --------------------- */

static void write_npy(const char *harness, const char *name, int version, const char *descr, const char *shape,
                      size_t count)
{
    char dict[128];
    int len = snprintf(dict, sizeof dict, "{'descr': '%s', 'fortran_order': False, 'shape': %s, }", descr, shape);
    size_t pre = version == 1 ? 10 : 12, hlen = ((pre + (size_t)len + 1 + 63) / 64) * 64 - pre;
    size_t esize = strcmp(descr, "<f8") == 0 ? 8 : 4, size = pre + hlen + count * esize;
    unsigned char *b = calloc(size, 1);
    if (!b) exit(1);
    memcpy(b, "\x93NUMPY", 6);
    b[6] = (unsigned char)version;
    for (size_t i = 0; i < pre - 8; ++i) b[8 + i] = (unsigned char)(hlen >> (8 * i));
    memset(b + pre, ' ', hlen);
    memcpy(b + pre, dict, (size_t)len);
    b[pre + hlen - 1] = '\n';
    for (size_t i = 0; i < count; ++i) {
        double v = (double)(i % 7) / 8.0; /* little-endian hosts only: seeds need not be portable */
        float f = (float)v;
        memcpy(b + pre + hlen + i * esize, esize == 8 ? (const void *)&v : (const void *)&f, esize);
    }
    write_bytes(seed_path(harness, name), b, size);
    free(b);
}

/* ---- binary PLY --------------------------------------------------------- */

static void write_ply_binary(const char *name, int big)
{
    static const float pos[4][5] = {{0, 0, 0, 0, 0}, {1, 0, 0, 1, 0}, {1, 1, 0, 1, 1}, {0, 1, 0, 0, 1}};
    char head[512];
    int n = snprintf(head, sizeof head,
                     "ply\nformat binary_%s_endian 1.0\ncomment fuzz seed\nelement vertex 4\n"
                     "property float x\nproperty float y\nproperty float z\nproperty float u\nproperty float v\n"
                     "element face 1\nproperty list uchar int vertex_indices\nend_header\n",
                     big ? "big" : "little");
    unsigned char body[4 * 5 * 4 + 1 + 4 * 4];
    size_t at = 0;
    for (int i = 0; i < 4; ++i)
        for (int k = 0; k < 5; ++k) {
            uint32_t u;
            memcpy(&u, &pos[i][k], 4);
            for (int j = 0; j < 4; ++j) body[at++] = (unsigned char)(u >> (8 * (big ? 3 - j : j)));
        }
    body[at++] = 4;
    for (uint32_t i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) body[at++] = (unsigned char)(i >> (8 * (big ? 3 - j : j)));
    FILE *f = fopen(seed_path("ply", name), "wb");
    if (!f || fwrite(head, 1, (size_t)n, f) != (size_t)n || fwrite(body, 1, at, f) != at || fclose(f) != 0) exit(1);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: fuzz_seeds DIR\n");
        return 2;
    }
    out_dir = argv[1];

    write_image("image_exr", "rgb.exr", 5, 3, 3);
    write_image("image_exr", "y.exr", 5, 3, 1);
    write_image("image_exr", "rgba.exr", 3, 2, 4);
    static const struct { const char *name; exr_compression_t comp; } comps[] = {
        {"none", EXR_COMPRESSION_NONE}, {"rle", EXR_COMPRESSION_RLE},     {"zips", EXR_COMPRESSION_ZIPS},
        {"piz", EXR_COMPRESSION_PIZ},   {"pxr24", EXR_COMPRESSION_PXR24}, {"b44", EXR_COMPRESSION_B44},
        {"b44a", EXR_COMPRESSION_B44A}}; /* OpenEXRCore 3.1 writes no DWA */
    for (size_t i = 0; i < sizeof comps / sizeof comps[0]; ++i) {
        char name[64];
        /* B44 compresses half channels only */
        exr_pixel_type_t t = comps[i].comp == EXR_COMPRESSION_B44 || comps[i].comp == EXR_COMPRESSION_B44A
                                 ? EXR_PIXEL_HALF
                                 : EXR_PIXEL_FLOAT;
        snprintf(name, sizeof name, "%s.exr", comps[i].name);
        write_exr(name, comps[i].comp, t, false);
        snprintf(name, sizeof name, "%s_half_tiled.exr", comps[i].name);
        write_exr(name, comps[i].comp, EXR_PIXEL_HALF, true);
    }

    write_image("image_stb", "rgb.png", 5, 3, 3);
    write_image("image_stb", "gray.png", 4, 4, 1);
    write_image("image_stb", "rgba.png", 3, 2, 4);
    write_png16("rgb16.png", 5, 3, 0);
    write_png16("gray16.png", 3, 3, 1);
    {
        float *p = pattern(9, 7, 3);
        unsigned char px[9 * 7 * 3];
        image_to_srgb8(p, sizeof px, px);
        if (!stbi_write_jpg(seed_path("image_stb", "rgb.jpg"), 9, 7, 3, px, 90) ||
            !stbi_write_jpg(seed_path("image_stb", "gray.jpg"), 9, 7, 1, px, 50) ||
            !stbi_write_hdr(seed_path("image_stb", "rgb.hdr"), 9, 7, 3, p))
            return 1;
        free(p);
    }

    write_image("image_pfm", "rgb.pfm", 5, 3, 3);
    write_image("image_pfm", "gray.pfm", 4, 2, 1);
    {
        /* big-endian: a positive scale */
        unsigned char b[64];
        int n = snprintf((char *)b, sizeof b, "Pf\n2 1\n1.0\n");
        memcpy(b + n, "\x3f\x80\x00\x00\x3f\x00\x00\x00", 8);
        write_bytes(seed_path("image_pfm", "gray_be.pfm"), b, (size_t)n + 8);
    }

    write_image("image_npy", "rgb.npy", 5, 3, 3);
    write_image("image_npy", "gray.npy", 4, 2, 1);
    write_npy("image_npy", "rgba_f8.npy", 1, "<f8", "(2, 3, 4)", 24);
    write_npy("image_npy", "v2.npy", 2, "<f4", "(3, 2)", 6);
    write_npy("image_npy", "v3.npy", 3, "<f4", "(1, 1, 3)", 3);

    {
        float t[12];
        for (int i = 0; i < 12; ++i) t[i] = (float)i / 12.0f;
        char err[256];
        const uint64_t flat[1] = {12}, grid[2] = {4, 3};
        if (npy_write_floats(seed_path("tangent", "flat.npy"), t, flat, 1, err, sizeof err) ||
            npy_write_floats(seed_path("tangent", "grid.npy"), t, grid, 2, err, sizeof err)) {
            fprintf(stderr, "fuzz_seeds: %s\n", err);
            return 1;
        }
    }
    write_npy("tangent", "f8.npy", 1, "<f8", "(4, 3)", 12);
    write_npy("tangent", "v2.npy", 2, "<f4", "(12,)", 12);

    write_ply_binary("quad_le.ply", 0);
    write_ply_binary("quad_be.ply", 1);
    write_serialized("two_v4.serialized", 4, 0x1003u);
    write_serialized("two_v3_double.serialized", 3, 0x2000u);
    return 0;
}
