/* Image I/O: exact round trips through EXR/PFM/NPY, sRGB PNG round trips and
 * decoding against hand-computed values, the diverging colour map, and bad
 * input (truncated, garbage, absurd sizes, missing files) failing cleanly. */
#define _POSIX_C_SOURCE 200809L

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>

#include <openexr.h>
#include <stb/stb_image.h>
#include <stb/stb_image_write.h>

#include "core/image.h"

/* ---- helpers ---------------------------------------------------------- */

static char tmpdir[256];

static int setup_dir(void **state)
{
    (void)state;
    snprintf(tmpdir, sizeof tmpdir, "/tmp/pn_test_image_XXXXXX");
    return mkdtemp(tmpdir) ? 0 : -1;
}

static int remove_dir(void **state)
{
    (void)state;
    return rmdir(tmpdir); /* fails (and the test run reports it) if a test left a file */
}

static const char *tmp_path(const char *name, char *buf, size_t cap)
{
    snprintf(buf, cap, "%s/%s", tmpdir, name);
    return buf;
}

static void write_bytes(const char *path, const void *data, size_t n)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(data, 1, n, f), n);
    assert_int_equal(fclose(f), 0);
}

/* A string literal's bytes without its terminating NUL. */
#define write_lit(path, lit) write_bytes(path, lit, sizeof(lit) - 1)

static long file_size(const char *path)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fclose(f);
    return n;
}

/* Values that a lossy or badly byte-swapped path would change: negatives,
 * huge and tiny magnitudes, a denormal, infinities, a NaN. */
static float tricky(size_t i)
{
    static const float v[] = {0.0f,   -0.0f,   1.0f,    -1.5f,   3.14159274f, 1e30f,
                              -3e20f, 1e-30f,  1e-40f,  65504.0f, 0.1f,       -7.25f,
                              (float)INFINITY, -(float)INFINITY, 123456.789f, 2.5e-8f};
    if (i % 23 == 22)
        return (float)NAN;
    return v[i % (sizeof v / sizeof v[0])] * (float)(1 + i / 16);
}

static image make_image(uint32_t w, uint32_t h, uint32_t c)
{
    image img = {w, h, c, malloc((size_t)w * h * c * sizeof(float))};
    assert_non_null(img.data);
    for (size_t i = 0; i < (size_t)w * h * c; i++)
        img.data[i] = tricky(i);
    return img;
}

/* Bit-exact round trip of a w x h x c image through the file name. */
static void exact_round_trip(const char *name, uint32_t w, uint32_t h, uint32_t c)
{
    char path[512];
    tmp_path(name, path, sizeof path);
    image img = make_image(w, h, c), back;
    errbuf err = {{0}};
    assert_int_equal(image_write(path, &img, &err), PN_OK);
    pn_status st = image_read(path, false, &back, &err);
    if (st != PN_OK)
        fail_msg("%s", err.msg);
    assert_int_equal(back.width, w);
    assert_int_equal(back.height, h);
    assert_int_equal(back.channels, c);
    /* Exact: these formats store float32 losslessly (NaN payloads included). */
    assert_memory_equal(back.data, img.data, (size_t)w * h * c * sizeof(float));
    image_free(&back);
    image_free(&img);
    assert_int_equal(unlink(path), 0);
}

static void expect_error(const char *path, pn_status want)
{
    image img = {1, 1, 1, (float *)&img}; /* garbage that image_read must reset */
    errbuf err = {{0}};
    pn_status st = image_read(path, false, &img, &err);
    if (st != want)
        fail_msg("'%s': status %d, want %d (%s)", path, (int)st, (int)want, err.msg);
    assert_null(img.data);
    assert_int_equal(img.width, 0);
    assert_non_null(strstr(err.msg, path)); /* the message names the file */
}

/* Reading path under a 1 GiB address-space limit must fail as truncated, and
 * then the file is removed: a header promising gigabytes over a few bytes of
 * data is refused before allocating (out of memory before the fix). */
static void expect_truncated_within_1gib(const char *path)
{
    struct rlimit old, lim;
    getrlimit(RLIMIT_AS, &old);
    lim = old;
    lim.rlim_cur = (rlim_t)1 << 30;
    setrlimit(RLIMIT_AS, &lim);
    image back = {0, 0, 0, NULL};
    errbuf err = {{0}};
    pn_status st = image_read(path, false, &back, &err);
    setrlimit(RLIMIT_AS, &old);
    if (st != PN_ERROR_PARSE) fail_msg("status %d (%s)", (int)st, err.msg);
    assert_non_null(strstr(err.msg, "truncated"));
    assert_null(back.data);
    unlink(path);
}

/* ---- exact round trips ------------------------------------------------ */

static void test_exr_round_trip(void **state)
{
    (void)state;
    exact_round_trip("rgb.exr", 7, 5, 3);
    exact_round_trip("gray.EXR", 4, 37, 1); /* 37 rows: three ZIP chunks, the last partial */
}

static void test_pfm_round_trip(void **state)
{
    (void)state;
    exact_round_trip("rgb.pfm", 6, 4, 3);
    exact_round_trip("gray.pfm", 3, 5, 1);
}

static void test_npy_round_trip(void **state)
{
    (void)state;
    exact_round_trip("rgb.npy", 5, 3, 3);
    exact_round_trip("gray.npy", 2, 9, 1);
}

/* RGBA EXR: alpha is written, then dropped on reading. */
/* An EXR whose data window claims 16384 x 16384 in a file of a few hundred
 * bytes: refused as truncated before the image is allocated. Checked with the
 * address space limited to 1 GiB, where allocating its 3 GB first (as the
 * reader did) fails as out of memory instead. */
static void test_exr_window_larger_than_file(void **state)
{
    (void)state;
    char path[512];
    tmp_path("window.exr", path, sizeof path);
    image img = make_image(4, 4, 3);
    errbuf err;
    assert_int_equal(image_write(path, &img, &err), PN_OK);
    image_free(&img);
    FILE *f = fopen(path, "r+b");
    assert_non_null(f);
    unsigned char buf[4096];
    size_t n = fread(buf, 1, sizeof buf, f);
    static const char key[] = "dataWindow\0box2i";
    unsigned char *at = NULL;
    for (size_t i = 0; i + sizeof key < n && !at; i++)
        if (memcmp(buf + i, key, sizeof key) == 0) at = buf + i + sizeof key + 4; /* past the attribute's size */
    assert_non_null(at);
    int32_t box[4] = {0, 0, 16383, 16383}; /* little endian on the machines this runs on */
    memcpy(at, box, sizeof box);
    fseek(f, 0, SEEK_SET);
    fwrite(buf, 1, n, f);
    fclose(f);
    expect_truncated_within_1gib(path);
}

/* A PNG whose IDAT chunk claims 2^31 - 1 bytes in a file of about a hundred:
 * refused as truncated before stb, which would grow its buffer to the stated
 * length first (the fuzzer found a 1.2 GB realloc from an 86-byte file). The
 * message names the chunk: stb's own failure ("outofdata") does not. */
static void test_png_chunk_longer_than_file(void **state)
{
    (void)state;
    char path[512];
    tmp_path("chunk.png", path, sizeof path);
    image img = make_image(4, 4, 3);
    errbuf err;
    assert_int_equal(image_write(path, &img, &err), PN_OK);
    image_free(&img);
    unsigned char buf[4096];
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    size_t n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    unsigned char *idat = NULL;
    for (size_t i = 4; i + 4 <= n && !idat; i++)
        if (memcmp(buf + i, "IDAT", 4) == 0) idat = buf + i - 4; /* its big-endian length */
    assert_non_null(idat);
    memcpy(idat, "\x7f\xff\xff\xff", 4);
    write_bytes(path, buf, n);
    expect_error(path, PN_ERROR_PARSE);
    image back = {0, 0, 0, NULL};
    assert_int_equal(image_read(path, false, &back, &err), PN_ERROR_PARSE);
    if (!strstr(err.msg, "truncated") || !strstr(err.msg, "IDAT")) fail_msg("%s", err.msg);
    /* the same chunk cut short by the end of the file, with its length intact */
    write_lit(path, "\x89PNG\r\n\x1a\n\0\0\0\x0dIHDR\0\0\0\x04\0\0\0\x04\x08\0\0\0\0\0\0\0\0"
                    "\0\0\0\x20IDATx^");
    assert_int_equal(image_read(path, false, &back, &err), PN_ERROR_PARSE);
    if (!strstr(err.msg, "truncated")) fail_msg("%s", err.msg);
    unlink(path);
}

static void test_exr_rgba_drops_alpha(void **state)
{
    (void)state;
    char path[512];
    tmp_path("rgba.exr", path, sizeof path);
    image img = make_image(3, 2, 4), back;
    errbuf err;
    assert_int_equal(image_write(path, &img, &err), PN_OK);
    assert_int_equal(image_read(path, false, &back, &err), PN_OK);
    assert_int_equal(back.channels, 3);
    for (size_t p = 0; p < 6; p++)
        assert_memory_equal(&back.data[3 * p], &img.data[4 * p], 3 * sizeof(float));
    image_free(&back);
    image_free(&img);
    unlink(path);
}

/* Writes a HALF RGB EXR through the core API, scanline or tiled (2x2 tiles
 * with partial edge tiles), with values that half represents exactly. */
static void write_half_exr(const char *path, bool tiled, uint32_t w, uint32_t h, const float *rgb)
{
    exr_context_t ctxt;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    int part;
    assert_int_equal(exr_start_write(&ctxt, path, EXR_WRITE_FILE_DIRECTLY, &init), 0);
    assert_int_equal(exr_add_part(ctxt, NULL, tiled ? EXR_STORAGE_TILED : EXR_STORAGE_SCANLINE,
                                  &part), 0);
    assert_int_equal(exr_initialize_required_attr_simple(ctxt, part, (int32_t)w, (int32_t)h,
                                                         EXR_COMPRESSION_ZIP), 0);
    if (tiled)
        assert_int_equal(exr_set_tile_descriptor(ctxt, part, 2, 2, EXR_TILE_ONE_LEVEL,
                                                 EXR_TILE_ROUND_DOWN), 0);
    const char *names[3] = {"R", "G", "B"};
    for (int k = 0; k < 3; k++)
        assert_int_equal(exr_add_channel(ctxt, part, names[k], EXR_PIXEL_HALF,
                                         EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1), 0);
    assert_int_equal(exr_write_header(ctxt), 0);
    uint32_t nx = tiled ? (w + 1) / 2 : 1, ny = tiled ? (h + 1) / 2 : h;
    int32_t lines = 1;
    if (!tiled) {
        assert_int_equal(exr_get_scanlines_per_chunk(ctxt, part, &lines), 0);
        ny = (h + (uint32_t)lines - 1) / (uint32_t)lines;
    }
    for (uint32_t ty = 0; ty < ny; ty++)
        for (uint32_t tx = 0; tx < nx; tx++) {
            exr_chunk_info_t ci;
            exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
            size_t x0 = tiled ? 2 * tx : 0, y0 = tiled ? 2 * ty : ty * (uint32_t)lines;
            if (tiled)
                assert_int_equal(exr_write_tile_chunk_info(ctxt, part, (int)tx, (int)ty, 0, 0, &ci), 0);
            else
                assert_int_equal(exr_write_scanline_chunk_info(ctxt, part, (int)y0, &ci), 0);
            assert_int_equal(exr_encoding_initialize(ctxt, part, &ci, &enc), 0);
            for (int i = 0; i < enc.channel_count; i++) {
                int k = enc.channels[i].channel_name[0] == 'R' ? 0
                        : enc.channels[i].channel_name[0] == 'G' ? 1 : 2;
                enc.channels[i].encode_from_ptr = (const uint8_t *)(rgb + 3 * (y0 * w + x0) + (size_t)k);
                enc.channels[i].user_pixel_stride = 12;
                enc.channels[i].user_line_stride = (int32_t)(12 * w);
                enc.channels[i].user_data_type = EXR_PIXEL_FLOAT;
                enc.channels[i].user_bytes_per_element = 4;
            }
            assert_int_equal(exr_encoding_choose_default_routines(ctxt, part, &enc), 0);
            assert_int_equal(exr_encoding_run(ctxt, part, &enc), 0);
            exr_encoding_destroy(ctxt, &enc);
        }
    assert_int_equal(exr_finish(&ctxt), 0);
}

static void test_exr_half_scanline_and_tiled(void **state)
{
    (void)state;
    enum { W = 5, H = 3 };
    float rgb[3 * W * H];
    for (int i = 0; i < 3 * W * H; i++) /* multiples of 1/8 up to 512: exact in half */
        rgb[i] = (float)(i * 37 % 41 - 20) * 0.125f * (float)(1 << (i % 6));
    for (int tiled = 0; tiled < 2; tiled++) {
        char path[512];
        tmp_path(tiled ? "tiled.exr" : "half.exr", path, sizeof path);
        write_half_exr(path, tiled != 0, W, H, rgb);
        image back;
        errbuf err;
        pn_status st = image_read(path, false, &back, &err);
        if (st != PN_OK)
            fail_msg("%s", err.msg);
        assert_int_equal(back.width, W);
        assert_int_equal(back.height, H);
        assert_int_equal(back.channels, 3);
        assert_memory_equal(back.data, rgb, sizeof rgb); /* exact: all values are halfs */
        image_free(&back);
        unlink(path);
    }
}

/* ---- PFM and NPY details ---------------------------------------------- */

/* A big-endian gray PFM written by hand: positive scale, rows bottom first. */
static void test_pfm_big_endian(void **state)
{
    (void)state;
    char path[512];
    tmp_path("be.pfm", path, sizeof path);
    /* 2x2: file rows (bottom first) 1.0, -2.0 / 0.5, 3.0 in big-endian. */
    const unsigned char data[] = {'P', 'f', '\n', '2', ' ', '2', '\n', '1', '.', '0', '\n',
                                  0x3f, 0x80, 0, 0, 0xc0, 0, 0, 0,
                                  0x3f, 0, 0, 0, 0x40, 0x40, 0, 0};
    write_bytes(path, data, sizeof data);
    image img;
    errbuf err;
    assert_int_equal(image_read(path, false, &img, &err), PN_OK);
    assert_int_equal(img.channels, 1);
    /* Top row of the image is the last file row. Exact: plain float decoding. */
    assert_true(img.data[0] == 0.5f && img.data[1] == 3.0f);
    assert_true(img.data[2] == 1.0f && img.data[3] == -2.0f);
    image_free(&img);
    unlink(path);
}

/* Our PFM writer puts the top image row last in the file, little-endian. */
static void test_pfm_layout(void **state)
{
    (void)state;
    char path[512];
    tmp_path("layout.pfm", path, sizeof path);
    float px[2] = {1.0f, 2.0f}; /* 1x2 gray: top 1.0, bottom 2.0 */
    image img = {1, 2, 1, px};
    errbuf err;
    assert_int_equal(image_write(path, &img, &err), PN_OK);
    FILE *f = fopen(path, "rb");
    unsigned char buf[64];
    size_t n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    const char head[] = "Pf\n1 2\n-1.0\n";
    size_t hl = sizeof head - 1;
    assert_int_equal(n, hl + 8);
    assert_memory_equal(buf, head, hl);
    const unsigned char body[8] = {0, 0, 0, 0x40, 0, 0, 0x80, 0x3f}; /* 2.0f then 1.0f, LE */
    assert_memory_equal(buf + hl, body, 8);
    unlink(path);
}

static void write_npy_raw(const char *path, const char *dict, const void *data, size_t n)
{
    size_t len = strlen(dict);
    size_t hlen = (10 + len + 1 + 63) / 64 * 64 - 10;
    unsigned char buf[512];
    assert_true(10 + hlen + n <= sizeof buf);
    unsigned char pre[10] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0, (unsigned char)hlen, 0};
    memcpy(buf, pre, 10);
    memcpy(buf + 10, dict, len);
    memset(buf + 10 + len, ' ', hlen - len - 1);
    buf[10 + hlen - 1] = '\n';
    memcpy(buf + 10 + hlen, data, n);
    write_bytes(path, buf, 10 + hlen + n);
}

static void test_npy_f8_and_header(void **state)
{
    (void)state;
    char path[512];
    tmp_path("f8.npy", path, sizeof path);
    const double d[6] = {0.5, -1.25, 1e10, 3.0, -0.0, 0.1}; /* shape (1, 2, 3) */
    unsigned char le[48];
    for (int i = 0; i < 6; i++) { /* little-endian bytes, whatever the host */
        uint64_t u;
        memcpy(&u, &d[i], 8);
        for (int b = 0; b < 8; b++)
            le[8 * i + b] = (unsigned char)(u >> (8 * b));
    }
    write_npy_raw(path, "{'descr': '<f8', 'fortran_order': False, 'shape': (1, 2, 3), }", le,
                  sizeof le);
    image img;
    errbuf err;
    assert_int_equal(image_read(path, false, &img, &err), PN_OK);
    assert_int_equal(img.width, 2);
    assert_int_equal(img.height, 1);
    assert_int_equal(img.channels, 3);
    for (int i = 0; i < 6; i++) /* exact: the nearest float of each double */
        assert_true(img.data[i] == (float)d[i]);
    image_free(&img);

    /* The header we write is what numpy writes: 64-byte aligned, '<f4', C order. */
    float px[6] = {1, 2, 3, 4, 5, 6};
    image out = {3, 2, 1, px};
    assert_int_equal(image_write(path, &out, &err), PN_OK);
    assert_int_equal(file_size(path), 128 + 24);
    FILE *f = fopen(path, "rb");
    char buf[129] = {0};
    assert_int_equal(fread(buf, 1, 128, f), 128);
    fclose(f);
    assert_non_null(strstr(buf + 10, "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }"));
    assert_int_equal(buf[127], '\n');

    /* Fortran order is refused with a message that says so. */
    write_npy_raw(path, "{'descr': '<f4', 'fortran_order': True, 'shape': (2, 3), }", px,
                  sizeof px);
    expect_error(path, PN_ERROR_UNSUPPORTED);
    assert_int_equal(image_read(path, false, &img, &err), PN_ERROR_UNSUPPORTED);
    assert_non_null(strstr(err.msg, "Fortran"));
    unlink(path);
}

/* ---- PNG and sRGB ----------------------------------------------------- */

static double srgb_encode(double v)
{
    return v <= 0.0031308 ? 12.92 * v : 1.055 * pow(v, 1.0 / 2.4) - 0.055;
}

/* An NPY whose shape claims 16384 x 16384 floats over 8 bytes of data: refused as
 * truncated before the image is allocated. Checked with the address space limited
 * to 1 GiB, where allocating its 1 GB first (as the reader did) fails as out of
 * memory instead. */
static void test_npy_shape_larger_than_file(void **state)
{
    (void)state;
    char path[512];
    tmp_path("shape.npy", path, sizeof path);
    const float px[2] = {1, 2};
    write_npy_raw(path, "{'descr': '<f4', 'fortran_order': False, 'shape': (16384, 16384), }", px, sizeof px);
    expect_truncated_within_1gib(path);
}

static void test_srgb8_values(void **state)
{
    (void)state;
    /* Hand-computed: 0.5 -> 187.516 -> 188; 0.18 -> 117.646 -> 118;
     * 0.001 -> 12.92 * 0.001 * 255 = 3.29 -> 3; 0.9 -> 243.445 -> 243;
     * clamps: -1 -> 0, 2 -> 255, NaN -> 0. */
    const float in[8] = {0.0f, 1.0f, 0.5f, 0.18f, 0.001f, 0.9f, -1.0f, 2.0f};
    const unsigned char want[8] = {0, 255, 188, 118, 3, 243, 0, 255};
    unsigned char out[8];
    image_to_srgb8(in, 8, out);
    assert_memory_equal(out, want, 8);
    float nan = (float)NAN;
    image_to_srgb8(&nan, 1, out);
    assert_int_equal(out[0], 0);
}

/* A PNG written by stb in the test, decoded against the sRGB formula. */
static void test_png_decode_known(void **state)
{
    (void)state;
    char path[512];
    tmp_path("known.png", path, sizeof path);
    const unsigned char px[6] = {0, 1, 10, 11, 128, 255}; /* 2x1 RGB */
    assert_true(stbi_write_png(path, 2, 1, 3, px, 6) != 0);
    /* Hand-computed linear values: b/255/12.92 for b/255 <= 0.04045, else
     * ((b/255 + 0.055)/1.055)^2.4: 1 -> 3.0353e-4, 10 -> 3.0353e-3,
     * 11 -> 3.34654e-3, 128 -> 0.215861. */
    const float want[6] = {0.0f, 3.035270e-4f, 3.035270e-3f, 3.346536e-3f, 0.2158605f, 1.0f};
    image img;
    errbuf err;
    assert_int_equal(image_read(path, false, &img, &err), PN_OK);
    assert_int_equal(img.width, 2);
    assert_int_equal(img.channels, 3);
    for (int i = 0; i < 6; i++) /* 1e-6 relative: float rounding of the formula */
        assert_float_equal(img.data[i], want[i], 1e-6f * want[i] + 1e-9f);
    image_free(&img);
    /* raw: plain b / 255 */
    assert_int_equal(image_read(path, true, &img, &err), PN_OK);
    for (int i = 0; i < 6; i++)
        assert_float_equal(img.data[i], (float)px[i] / 255.0f, 1e-7f);
    image_free(&img);

    /* Gray+alpha PNG -> one channel, RGBA -> three (alpha dropped). */
    const unsigned char ga[4] = {128, 7, 255, 9};
    assert_true(stbi_write_png(path, 2, 1, 2, ga, 4) != 0);
    assert_int_equal(image_read(path, true, &img, &err), PN_OK);
    assert_int_equal(img.channels, 1);
    assert_float_equal(img.data[0], 128.0f / 255.0f, 1e-7f);
    assert_float_equal(img.data[1], 1.0f, 1e-7f);
    image_free(&img);
    const unsigned char rgba[4] = {10, 20, 30, 40};
    assert_true(stbi_write_png(path, 1, 1, 4, rgba, 4) != 0);
    assert_int_equal(image_read(path, true, &img, &err), PN_OK);
    assert_int_equal(img.channels, 3);
    assert_float_equal(img.data[2], 30.0f / 255.0f, 1e-7f);
    image_free(&img);
    unlink(path);
}

static void png_round_trip(uint32_t c)
{
    char path[512];
    tmp_path(c == 1 ? "rt1.png" : "rt3.PNG", path, sizeof path);
    enum { W = 16, H = 8 };
    image img = {W, H, c, malloc(W * H * c * sizeof(float))}, back;
    for (size_t i = 0; i < (size_t)W * H * c; i++) /* in-range values, dense near 0 */
        img.data[i] = powf((float)i / (float)(W * H * c - 1), 2.2f);
    errbuf err;
    assert_int_equal(image_write(path, &img, &err), PN_OK);
    assert_int_equal(image_read(path, false, &back, &err), PN_OK);
    assert_int_equal(back.channels, c);
    for (size_t i = 0; i < (size_t)W * H * c; i++) {
        /* 8-bit quantisation in sRGB space: at most half a step (plus float
         * noise), i.e. well within 1/255. */
        double d = fabs(srgb_encode((double)back.data[i]) - srgb_encode((double)img.data[i]));
        assert_true(d <= 0.5 / 255.0 + 1e-6);
    }
    image_free(&back);
    image_free(&img);
    unlink(path);
}

static void test_png_round_trip(void **state)
{
    (void)state;
    png_round_trip(3);
    png_round_trip(1);
}

/* Out-of-range values clamp on writing: -1 -> 0, NaN -> 0, 7 -> 255. */
static void test_png_clamp(void **state)
{
    (void)state;
    char path[512];
    tmp_path("clamp.png", path, sizeof path);
    float px[3] = {-1.0f, (float)NAN, 7.0f};
    image img = {3, 1, 1, px}, back;
    errbuf err;
    assert_int_equal(image_write(path, &img, &err), PN_OK);
    assert_int_equal(image_read(path, true, &back, &err), PN_OK);
    assert_true(back.data[0] == 0.0f && back.data[1] == 0.0f && back.data[2] == 1.0f);
    image_free(&back);
    unlink(path);
}

/* Radiance HDR stays linear (no sRGB decoding, raw or not); JPEG is decoded
 * from sRGB. */
static void test_hdr_and_jpeg(void **state)
{
    (void)state;
    char path[512];
    tmp_path("lin.hdr", path, sizeof path);
    const float px[6] = {0.5f, 2.0f, 100.0f, 0.01f, 0.25f, 1.0f};
    assert_true(stbi_write_hdr(path, 2, 1, 3, px) != 0);
    image img;
    errbuf err;
    assert_int_equal(image_read(path, false, &img, &err), PN_OK);
    assert_int_equal(img.channels, 3);
    for (int i = 0; i < 6; i++) {
        /* RGBE shares one exponent per pixel with 8-bit mantissas: the error is
         * below 1/128 of the pixel's largest component. */
        float scale = i < 3 ? 100.0f : 1.0f;
        assert_float_equal(img.data[i], px[i], scale / 128.0f);
    }
    image_free(&img);
    unlink(path);

    tmp_path("gray.JPG", path, sizeof path);
    unsigned char g[64];
    memset(g, 128, sizeof g);
    assert_true(stbi_write_jpg(path, 8, 8, 1, g, 100) != 0);
    assert_int_equal(image_read(path, false, &img, &err), PN_OK);
    assert_int_equal(img.channels, 3); /* stb's JPEG writer always stores YCbCr */
    /* A flat block at quality 100 decodes to 128 +- 1: linear 0.2159 within
     * the sRGB slope there (about 0.0018 per level). */
    for (int i = 0; i < 3 * 64; i++)
        assert_float_equal(img.data[i], 0.2158605f, 0.002f);
    image_free(&img);
    unlink(path);
}

/* ---- diverging colour map --------------------------------------------- */

static void test_diverging(void **state)
{
    (void)state;
    unsigned char c[3];
    image_diverging_color(-1.0f, c); /* exact end colours: CIELAB round trip + rounding */
    assert_true(c[0] == 59 && c[1] == 76 && c[2] == 192);
    image_diverging_color(0.0f, c);
    assert_true(c[0] == 255 && c[1] == 255 && c[2] == 255);
    image_diverging_color(1.0f, c);
    assert_true(c[0] == 180 && c[1] == 4 && c[2] == 38);
    image_diverging_color(-0.5f, c); /* half way: a lighter blue */
    assert_true(c[2] > c[0] && c[0] > 59 && c[0] < 255);
    image_diverging_color(0.5f, c); /* a lighter red */
    assert_true(c[0] > c[2] && c[2] > 38 && c[2] < 255);
    /* Lightness (green, the main part of luminance here) falls monotonically
     * from the white centre to both ends. */
    int prev_neg = 256, prev_pos = 256;
    for (int i = 0; i <= 20; i++) {
        image_diverging_color(-0.05f * (float)i, c);
        assert_true(c[1] <= prev_neg);
        prev_neg = c[1];
        image_diverging_color(0.05f * (float)i, c);
        assert_true(c[1] <= prev_pos);
        prev_pos = c[1];
    }

    /* The PNG: per-pixel mean, automatic range = max |mean| = 2, clamping. */
    char path[512];
    tmp_path("div.png", path, sizeof path);
    const float rgb[5 * 3] = {-2, -2, -2,  3, -3, 0,  6, 0, 0,  1, 1, 1,  (float)NAN, 0, 0};
    errbuf err;
    assert_int_equal(image_write_diverging_png(path, 5, 1, rgb, 0.0f, &err), PN_OK);
    int w, h, n;
    unsigned char *p = stbi_load(path, &w, &h, &n, 3);
    assert_non_null(p);
    assert_true(w == 5 && h == 1);
    unsigned char want[5][3] = {{59, 76, 192}, {255, 255, 255}, {180, 4, 38}, {0, 0, 0},
                                      {0, 0, 0}};
    image_diverging_color(0.5f, c); /* mean 1 of range 2 */
    memcpy(want[3], c, 3);
    assert_memory_equal(p, want, 15);
    stbi_image_free(p);
    /* An explicit range of 1 clamps the mean -2 to the blue end and maps 1 to red. */
    assert_int_equal(image_write_diverging_png(path, 5, 1, rgb, 1.0f, &err), PN_OK);
    p = stbi_load(path, &w, &h, &n, 3);
    assert_non_null(p);
    assert_true(p[0] == 59 && p[2] == 192 && p[9] == 180 && p[11] == 38);
    stbi_image_free(p);
    unlink(path);
}

/* ---- bad input -------------------------------------------------------- */

static void test_missing_and_unknown(void **state)
{
    (void)state;
    const char *names[] = {"none.exr", "none.pfm", "none.npy", "none.png", "none.jpg", "none.hdr"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        char path[512];
        tmp_path(names[i], path, sizeof path);
        expect_error(path, PN_ERROR_IO);
        errbuf err;
        image img;
        image_read(path, false, &img, &err);
        assert_non_null(strstr(err.msg, "cannot open"));
        assert_non_null(strstr(err.msg, "No such file"));
    }
    char path[512];
    tmp_path("picture.tiff", path, sizeof path);
    write_lit(path, "II*");
    expect_error(path, PN_ERROR_UNSUPPORTED);
    float px[3] = {0, 0, 0};
    image img = {1, 1, 3, px};
    errbuf err;
    assert_int_equal(image_write(path, &img, &err), PN_ERROR_UNSUPPORTED);
    assert_non_null(strstr(err.msg, path));
    unlink(path);
    /* Writing into a directory that does not exist: an I/O error naming it. */
    const char *bad = "/nonexistent-dir-pn/out.exr";
    assert_int_equal(image_write(bad, &img, &err), PN_ERROR_IO);
    assert_non_null(strstr(err.msg, bad));
}

static void test_corrupt_files(void **state)
{
    (void)state;
    char path[512];
    errbuf err;
    /* Truncated EXR: inside the header, and inside the pixel data. */
    tmp_path("trunc.exr", path, sizeof path);
    image img = make_image(64, 64, 3);
    for (size_t i = 0; i < 64 * 64 * 3; i++)
        img.data[i] = (float)(i % 97) * 0.37f; /* finite, poorly compressible */
    assert_int_equal(image_write(path, &img, &err), PN_OK);
    image_free(&img);
    long full = file_size(path);
    assert_int_equal(truncate(path, full - 100), 0);
    expect_error(path, PN_ERROR_PARSE);
    assert_int_equal(truncate(path, 40), 0);
    expect_error(path, PN_ERROR_PARSE);
    /* Valid EXR whose dataWindow is patched to absurd sizes: refused before
     * any pixel memory is allocated. */
    const int32_t sizes[3][2] = {{100000, 1}, {1, 70000}, {20000, 20000}};
    for (int k = 0; k < 3; k++) {
        image one = make_image(1, 1, 3);
        assert_int_equal(image_write(path, &one, &err), PN_OK);
        image_free(&one);
        unsigned char buf[4096];
        FILE *f = fopen(path, "rb");
        size_t n = fread(buf, 1, sizeof buf, f);
        fclose(f);
        assert_true(n < sizeof buf);
        /* "dataWindow\0box2i\0" + int32 size + xMin yMin xMax yMax */
        unsigned char *dwp = NULL;
        for (size_t i = 0; i + 17 < n && !dwp; i++)
            if (memcmp(buf + i, "dataWindow\0box2i\0", 17) == 0)
                dwp = buf + i + 17 + 4;
        assert_non_null(dwp);
        for (int a = 0; a < 2; a++) {
            uint32_t v = (uint32_t)(sizes[k][a] - 1);
            for (int b = 0; b < 4; b++)
                dwp[8 + 4 * a + b] = (unsigned char)(v >> (8 * b));
        }
        write_bytes(path, buf, n);
        expect_error(path, PN_ERROR_PARSE);
    }
    write_lit(path, "garbage, not an EXR at all");
    expect_error(path, PN_ERROR_PARSE);
    unlink(path);

    tmp_path("garbage.png", path, sizeof path);
    write_lit(path, "\x89PNG\r\n\x1a\nthis is not a PNG stream");
    expect_error(path, PN_ERROR_PARSE);
    write_lit(path, "");
    expect_error(path, PN_ERROR_PARSE);
    unlink(path);

    tmp_path("bad.npy", path, sizeof path);
    write_lit(path, "\x93NUMPY\x01\x00\x20\x00{'descr': '<f4', 'shape': (2,");
    expect_error(path, PN_ERROR_PARSE);
    write_lit(path, "NOTNPY");
    expect_error(path, PN_ERROR_PARSE);
    float px[2] = {1, 2};
    write_npy_raw(path, "{'descr': '<f4', 'fortran_order': False, 'shape': (4, 4), }", px,
                  sizeof px); /* 16 floats promised, 2 present */
    expect_error(path, PN_ERROR_PARSE);
    write_npy_raw(path, "{'descr': '<f4', 'fortran_order': False, 'shape': (100000, 100000), }",
                  px, sizeof px);
    expect_error(path, PN_ERROR_PARSE);
    write_npy_raw(path, "{'descr': '<i4', 'fortran_order': False, 'shape': (1, 2), }", px,
                  sizeof px);
    expect_error(path, PN_ERROR_UNSUPPORTED);
    unlink(path);

    tmp_path("bad.pfm", path, sizeof path);
    write_lit(path, "PF\n100000 100000\n-1.0\n"); /* over 65536 per side */
    expect_error(path, PN_ERROR_PARSE);
    write_lit(path, "PF\n30000 30000\n-1.0\n"); /* sides fine, 9e8 pixels > 2^28 */
    expect_error(path, PN_ERROR_PARSE);
    write_lit(path, "PF\n99999999999999999999 1\n-1.0\n"); /* overflowing number */
    expect_error(path, PN_ERROR_PARSE);
    write_lit(path, "PF\n0 4\n-1.0\n");
    expect_error(path, PN_ERROR_PARSE);
    write_lit(path, "PF\n4 4\n-1.0\n\0\0\0\0"); /* truncated data */
    expect_error(path, PN_ERROR_PARSE);
    /* a 16384 x 16384 header over 4 bytes: refused before its 3 GB are allocated */
    write_lit(path, "PF\n16384 16384\n-1.0\n\0\0\0\0");
    expect_error(path, PN_ERROR_PARSE);
    /* trailing bytes after the pixels the header describes (1 x 1 x 3 floats and 4 more): it was accepted */
    write_lit(path, "PF\n1 1\n-1.0\n\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0");
    expect_error(path, PN_ERROR_PARSE);
    write_lit(path, "PF\n1 1\n-1.0\n\0\0\0\0\0\0\0\0\0\0\0\0"); /* exactly the pixels: fine */
    {
        image ok = {0, 0, 0, NULL};
        errbuf e = {{0}};
        assert_int_equal(image_read(path, false, &ok, &e), PN_OK);
        assert_int_equal(ok.width, 1);
        image_free(&ok);
    }
    write_lit(path, "P6\n4 4\n255\n");
    expect_error(path, PN_ERROR_PARSE);
    unlink(path);
}

/* Reads path back whole into buf (at most cap bytes); returns its size. */
static size_t read_back(const char *path, unsigned char *buf, size_t cap)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    size_t n = fread(buf, 1, cap, f);
    fclose(f);
    return n;
}

/* stb reads zeros past the end of a Radiance file: a truncated one decoded
 * (black from the cut on) without an error, and one cut inside a run-length
 * scanline, or holding a run of length 0, never finished decoding. */
static void test_hdr_truncated(void **state)
{
    (void)state;
    char path[512];
    tmp_path("cut.hdr", path, sizeof path);
    enum { W = 16, H = 4 }; /* widths 8..32767 are written run-length encoded */
    float px[W * H * 3];
    for (int i = 0; i < W * H * 3; i++)
        px[i] = (float)((i * 37) % 11) * 0.25f + (i % 4 == 0 ? 0.5f : 0.0f);
    assert_true(stbi_write_hdr(path, W, H, 3, px) != 0);
    static unsigned char full[4096];
    size_t n = read_back(path, full, sizeof full);
    assert_true(n > 64 && n < sizeof full);
    image img;
    errbuf err;
    assert_int_equal(image_read(path, false, &img, &err), PN_OK);
    assert_float_equal(img.data[3 * W * H - 1], px[3 * W * H - 1], 0.05f);
    image_free(&img);
    /* every cut inside the pixel data, one byte short included, and a file ending after its header */
    size_t data = 0;
    for (size_t i = 0; i + 1 < n && !data; i++)
        if (full[i] == '\n' && full[i + 1] == '-')
            data = i + 1;
    assert_true(data > 0);
    while (full[data] != '\n')
        data++;
    data++;
    for (size_t cut = data; cut < n; cut += cut + 7 < n ? 7 : 1) {
        write_bytes(path, full, cut);
        expect_error(path, PN_ERROR_PARSE);
    }
    /* a run of length 0 (a dump count of 0 in the first scanline) */
    memcpy(full + data, "\x02\x02\x00\x10\x00", 5);
    write_bytes(path, full, n);
    expect_error(path, PN_ERROR_PARSE);

    /* flat pixels (width 2): one byte short */
    assert_true(stbi_write_hdr(path, 2, 1, 3, px) != 0);
    n = read_back(path, full, sizeof full);
    write_bytes(path, full, n - 1);
    expect_error(path, PN_ERROR_PARSE);
    write_bytes(path, full, n);
    assert_int_equal(image_read(path, false, &img, &err), PN_OK);
    image_free(&img);
    unlink(path);
}

/* image_read_limited refuses an image above the caller's pixel count from
 * its header, for every reader: a PNG's header claiming 16384 x 16384 (a
 * few hundred bytes that stb would decode into gigabytes) is refused before
 * any decoding. */
static void test_read_limited(void **state)
{
    (void)state;
    char path[512];
    image img = {0, 0, 0, NULL};
    errbuf err = {{0}};
    image_limit lim = {15, "the test's budget"};
    tmp_path("lim.pfm", path, sizeof path);
    write_lit(path, "PF\n4 4\n-1.0\n");
    {
        FILE *f = fopen(path, "ab");
        float z[48] = {0};
        assert_int_equal(fwrite(z, sizeof(float), 48, f), 48);
        fclose(f);
    }
    assert_int_equal(image_read_limited(path, false, &lim, &img, &err), PN_ERROR_SCENE);
    assert_non_null(strstr(err.msg, "4x4 image exceeds the test's budget"));
    assert_null(img.data);
    lim.max_pixels = 16;
    assert_int_equal(image_read_limited(path, false, &lim, &img, &err), PN_OK);
    image_free(&img);
    unlink(path);

    tmp_path("big.png", path, sizeof path);
    write_lit(path, "\x89PNG\r\n\x1a\n\x00\x00\x00\x0dIHDR\x00\x00\x40\x00\x00\x00\x40\x00\x08\x00\x00\x00\x00"
                    "\x00\x00\x00\x00\x00\x00\x00\x00IEND\x00\x00\x00\x00");
    lim.max_pixels = 1u << 20;
    assert_int_equal(image_read_limited(path, false, &lim, &img, &err), PN_ERROR_SCENE);
    assert_non_null(strstr(err.msg, "16384x16384 image exceeds"));
    expect_error(path, PN_ERROR_PARSE); /* without the limit: no image data */
    unlink(path);

    tmp_path("lim.exr", path, sizeof path);
    float px[2 * 3 * 3] = {0};
    image src = {3, 2, 3, px};
    assert_int_equal(image_write(path, &src, &err), PN_OK);
    lim.max_pixels = 5;
    assert_int_equal(image_read_limited(path, false, &lim, &img, &err), PN_ERROR_SCENE);
    assert_non_null(strstr(err.msg, "3x2 image exceeds"));
    unlink(path);
}

/* A JPEG's header claiming far more pixels than its coded data can hold: stb decoded the missing part as grey
 * (a 544-byte file found by fuzz_image_stb gave a 65289 x 255 image, 200 MB); every 8 x 8 block costs at least a
 * bit, so it is refused as truncated. The 8 x 8 original still reads. */
static void test_jpeg_truncated(void **state)
{
    (void)state;
    char path[512];
    tmp_path("big.jpg", path, sizeof path);
    unsigned char g[64];
    memset(g, 100, sizeof g);
    assert_true(stbi_write_jpg(path, 8, 8, 1, g, 90) != 0);
    static unsigned char buf[4096];
    size_t n = read_back(path, buf, sizeof buf);
    image img;
    errbuf err;
    assert_int_equal(image_read(path, false, &img, &err), PN_OK);
    image_free(&img);
    size_t sof = 0;
    for (size_t i = 0; i + 8 < n && !sof; i++)
        if (buf[i] == 0xFF && buf[i + 1] == 0xC0) sof = i;
    assert_true(sof > 0);
    /* FF C0, length (2), precision (1), height (2), width (2) */
    buf[sof + 5] = 0x00;
    buf[sof + 6] = 0xFF;
    buf[sof + 7] = 0xFF;
    buf[sof + 8] = 0x09;
    write_bytes(path, buf, n);
    expect_error(path, PN_ERROR_PARSE);
    assert_int_equal(image_read(path, false, &img, &err), PN_ERROR_PARSE);
    assert_non_null(strstr(err.msg, "JPEG file is truncated"));
    unlink(path);
}

/* A PNG whose image data cannot inflate to its header's size (deflate expands at most ~1032:1): stb allocated the
 * whole image first (a 93-byte file found by fuzz_image_stb asked for 537 MB); refused as truncated now. */
static void test_png_idat_too_small(void **state)
{
    (void)state;
    char path[512];
    tmp_path("tiny.png", path, sizeof path);
    /* IHDR 32771 x 4098 RGBA 8-bit, then a 4-byte IDAT ("xxxx", not even a zlib stream) and IEND; CRCs zero */
    write_lit(path, "\x89PNG\r\n\x1a\n\x00\x00\x00\x0dIHDR\x00\x00\x80\x03\x00\x00\x10\x02\x08\x06\x00\x00\x00"
                    "\x00\x00\x00\x00\x00\x00\x00\x04IDATxxxx\x00\x00\x00\x00\x00\x00\x00\x00IEND\x00\x00\x00\x00");
    expect_error(path, PN_ERROR_PARSE);
    image img;
    errbuf err;
    assert_int_equal(image_read(path, false, &img, &err), PN_ERROR_PARSE);
    assert_non_null(strstr(err.msg, "cannot inflate"));
    unlink(path);
}

/* A file must be what its extension says: stb would decode a BMP, GIF, PSD ... named .png (each with its own ways
 * to claim a large image from a few bytes; only PNG, JPEG and HDR are checked before decoding), and a JPEG named
 * .png decoded as the JPEG. */
static void test_signature_matches_extension(void **state)
{
    (void)state;
    char jpg[512], png[512];
    tmp_path("real.jpg", jpg, sizeof jpg);
    tmp_path("fake.png", png, sizeof png);
    unsigned char g[64];
    memset(g, 90, sizeof g);
    assert_true(stbi_write_jpg(jpg, 8, 8, 1, g, 90) != 0);
    static unsigned char buf[4096];
    size_t n = read_back(jpg, buf, sizeof buf);
    write_bytes(png, buf, n);
    image img;
    errbuf err;
    assert_int_equal(image_read(png, false, &img, &err), PN_ERROR_PARSE);
    assert_non_null(strstr(err.msg, "not a PNG file"));
    assert_int_equal(image_read(jpg, false, &img, &err), PN_OK);
    image_free(&img);
    /* a BMP header named .png, and a PNG named .hdr */
    write_lit(png, "BM\x3e\x00\x00\x00\x00\x00\x00\x00\x36\x00\x00\x00\x28\x00\x00\x00\xff\xff\x00\x00\xff\xff\x00\x00"
                   "\x01\x00\x18\x00");
    assert_int_equal(image_read(png, false, &img, &err), PN_ERROR_PARSE);
    assert_non_null(strstr(err.msg, "not a PNG file"));
    unlink(png);
    tmp_path("fake.hdr", png, sizeof png);
    assert_true(stbi_write_png(png, 2, 2, 1, g, 2) != 0);
    assert_int_equal(image_read(png, false, &img, &err), PN_ERROR_PARSE);
    assert_non_null(strstr(err.msg, "not a Radiance HDR file"));
    unlink(png);
    unlink(jpg);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exr_round_trip),
        cmocka_unit_test(test_pfm_round_trip),
        cmocka_unit_test(test_npy_round_trip),
        cmocka_unit_test(test_exr_rgba_drops_alpha),
        cmocka_unit_test(test_exr_half_scanline_and_tiled),
        cmocka_unit_test(test_pfm_big_endian),
        cmocka_unit_test(test_pfm_layout),
        cmocka_unit_test(test_npy_f8_and_header),
        cmocka_unit_test(test_srgb8_values),
        cmocka_unit_test(test_png_decode_known),
        cmocka_unit_test(test_png_round_trip),
        cmocka_unit_test(test_png_clamp),
        cmocka_unit_test(test_hdr_and_jpeg),
        cmocka_unit_test(test_diverging),
        cmocka_unit_test(test_missing_and_unknown),
        cmocka_unit_test(test_corrupt_files),
        cmocka_unit_test(test_exr_window_larger_than_file),
        cmocka_unit_test(test_hdr_truncated),
        cmocka_unit_test(test_read_limited),
        cmocka_unit_test(test_jpeg_truncated),
        cmocka_unit_test(test_png_idat_too_small),
        cmocka_unit_test(test_signature_matches_extension),
        cmocka_unit_test(test_png_chunk_longer_than_file),
        cmocka_unit_test(test_npy_shape_larger_than_file),
    };
    return cmocka_run_group_tests(tests, setup_dir, remove_dir);
}
