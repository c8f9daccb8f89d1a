/* Image files by extension: dispatch, size limits, sRGB conversions, PFM and
 * NPY (our own code), PNG/JPEG/HDR through stb, and the diverging colour map
 * for derivative images. EXR lives in image_exr.c. */
#define _POSIX_C_SOURCE 200809L
#include "core/image.h"

#include "core/file.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include <stb/stb_image.h>
#include <stb/stb_image_write.h>

#include "core/alloc.h"

/* ---- common ----------------------------------------------------------- */

static pn_status open_error(errbuf *err, const char *path)
{
    return pn_error(err, PN_ERROR_IO, "cannot open '%s': %s", path, strerror(errno));
}

static pn_status check_size(uint64_t w, uint64_t h, uint64_t c, const char *path, errbuf *err)
{
    if (w == 0 || h == 0 || w > PN_IMAGE_MAX_DIM || h > PN_IMAGE_MAX_DIM ||
        w * h > PN_IMAGE_MAX_PIXELS)
        return pn_error(err, PN_ERROR_PARSE,
                        "'%s': image size %llux%llu is out of range (sides 1..%u, at most 2^28 pixels)",
                        path, (unsigned long long)w, (unsigned long long)h, PN_IMAGE_MAX_DIM);
    if (c == 0 || c > 4)
        return pn_error(err, PN_ERROR_PARSE, "'%s': %llu channels are not supported", path,
                        (unsigned long long)c);
    return PN_OK;
}

/* check_size, then the caller's pixel limit (lim: NULL for none), before
 * anything the size implies is allocated or decoded. */
static pn_status check_limits(uint64_t w, uint64_t h, uint64_t c, const image_limit *lim, const char *path,
                              errbuf *err)
{
    pn_status st = check_size(w, h, c, path, err);
    if (st == PN_OK && lim && w * h > lim->max_pixels)
        st = pn_error(err, PN_ERROR_SCENE, "'%s': a %llux%llu image exceeds %s", path, (unsigned long long)w,
                      (unsigned long long)h, lim->what ? lim->what : "the size allowed");
    return st;
}

pn_status image_alloc(image *out, uint32_t w, uint32_t h, uint32_t c, const char *path,
                      errbuf *err)
{
    out->width = out->height = out->channels = 0;
    out->data = NULL;
    pn_status st = check_size(w, h, c, path, err);
    if (st != PN_OK)
        return st;
    out->data = mem_malloc((size_t)w * h * c * sizeof(float));
    if (!out->data)
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "'%s': no memory for a %ux%u image", path, w,
                        h);
    out->width = w;
    out->height = h;
    out->channels = c;
    return PN_OK;
}

void image_free(image *img)
{
    if (!img)
        return;
    mem_free(img->data);
    img->data = NULL;
    img->width = img->height = img->channels = 0;
}

static pn_status check_image(const image *img, const char *path, errbuf *err)
{
    if (!img || !img->data)
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "'%s': no image data to write", path);
    /* Same limits as reading, but here a bad size is the caller's mistake. */
    return check_size(img->width, img->height, img->channels, path, err) == PN_OK
               ? PN_OK
               : PN_ERROR_INVALID_ARGUMENT;
}

/* The extension of path, lower-cased into buf ("" when there is none). */
static const char *extension(const char *path, char buf[8])
{
    const char *slash = strrchr(path, '/');
    const char *dot = strrchr(path, '.');
    buf[0] = '\0';
    if (!dot || (slash && dot < slash) || strlen(dot + 1) >= 8)
        return buf;
    size_t i = 0;
    for (const char *p = dot + 1; *p; p++, i++)
        buf[i] = (char)((*p >= 'A' && *p <= 'Z') ? *p - 'A' + 'a' : *p);
    buf[i] = '\0';
    return buf;
}

/* Portable little/big-endian float decoding: assemble the bits, then copy. */
static float load_f32(const unsigned char *b, bool little)
{
    uint32_t u = little ? (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 |
                              (uint32_t)b[3] << 24
                        : (uint32_t)b[3] | (uint32_t)b[2] << 8 | (uint32_t)b[1] << 16 |
                              (uint32_t)b[0] << 24;
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

static double load_f64_le(const unsigned char *b)
{
    uint64_t u = 0;
    for (int i = 7; i >= 0; i--)
        u = u << 8 | b[i];
    double d;
    memcpy(&d, &u, sizeof d);
    return d;
}

static void store_f32_le(unsigned char *b, float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    b[0] = (unsigned char)(u & 0xffu);
    b[1] = (unsigned char)((u >> 8) & 0xffu);
    b[2] = (unsigned char)((u >> 16) & 0xffu);
    b[3] = (unsigned char)(u >> 24);
}

/* Writes the rows of img as little-endian float32, in file row order
 * (bottom_up for PFM). */
static bool write_rows_f32(FILE *f, const image *img, bool bottom_up)
{
    size_t row = (size_t)img->width * img->channels;
    unsigned char *buf = mem_malloc(row * 4);
    if (!buf)
        return false;
    bool ok = true;
    for (uint32_t r = 0; r < img->height && ok; r++) {
        uint32_t y = bottom_up ? img->height - 1 - r : r;
        const float *src = img->data + (size_t)y * row;
        for (size_t i = 0; i < row; i++)
            store_f32_le(buf + 4 * i, src[i]);
        ok = fwrite(buf, 4, row, f) == row;
    }
    mem_free(buf);
    return ok;
}

static pn_status close_written(FILE *f, bool ok, const char *path, errbuf *err)
{
    int e = ferror(f) ? errno : 0;
    if (fclose(f) != 0 && ok) {
        ok = false;
        e = errno;
    }
    if (!ok) {
        remove(path);
        return pn_error(err, PN_ERROR_IO, "cannot write '%s': %s", path,
                        e ? strerror(e) : "write failed");
    }
    return PN_OK;
}

/* ---- sRGB ------------------------------------------------------------- */

static double srgb_to_linear_d(double c)
{
    return c <= 0.04045 ? c / 12.92 : pow((c + 0.055) / 1.055, 2.4);
}

static double linear_to_srgb_d(double v)
{
    return v <= 0.0031308 ? 12.92 * v : 1.055 * pow(v, 1.0 / 2.4) - 0.055;
}

float image_srgb_to_linear(float c)
{
    return (float)srgb_to_linear_d((double)c);
}

static unsigned char srgb8(double v)
{
    if (!(v > 0.0)) /* negative and NaN */
        return 0;
    if (v >= 1.0)
        return 255;
    return (unsigned char)(linear_to_srgb_d(v) * 255.0 + 0.5);
}

void image_to_srgb8(const float *rgb, size_t n, unsigned char *out)
{
    for (size_t i = 0; i < n; i++)
        out[i] = srgb8((double)rgb[i]);
}

/* ---- PFM -------------------------------------------------------------- */
/* Portable float map: "PF" (RGB) or "Pf" (gray), width, height, scale as ASCII
 * tokens separated by whitespace, one whitespace byte, then rows bottom to top
 * as float32; a negative scale means little-endian. */

static bool is_space(int ch)
{
    return ch == ' ' || ch == '\t' || ch == '\n' || ch == '\r' || ch == '\f' || ch == '\v';
}

/* Reads one whitespace-delimited token (after skipping leading whitespace),
 * consuming the single delimiter after it. */
static bool read_token(FILE *f, char *tok, size_t cap)
{
    int ch;
    do
        ch = fgetc(f);
    while (ch != EOF && is_space(ch));
    size_t n = 0;
    while (ch != EOF && !is_space(ch)) {
        if (n + 1 >= cap)
            return false;
        tok[n++] = (char)ch;
        ch = fgetc(f);
    }
    tok[n] = '\0';
    return n > 0 && ch != EOF;
}

static bool parse_u64(const char *s, uint64_t *out)
{
    uint64_t v = 0;
    if (!*s)
        return false;
    for (; *s; s++) {
        if (*s < '0' || *s > '9' || v > 1000000000000ull)
            return false;
        v = v * 10 + (uint64_t)(*s - '0');
    }
    *out = v;
    return true;
}

static pn_status read_pfm(const char *path, const image_limit *lim, image *out, errbuf *err)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return open_error(err, path);
    char tok[64];
    uint64_t w = 0, h = 0;
    uint32_t c = 0;
    char *end = NULL;
    double scale = 0.0;
    pn_status st = PN_OK;
    if (!read_token(f, tok, sizeof tok) || (strcmp(tok, "PF") != 0 && strcmp(tok, "Pf") != 0)) {
        st = pn_error(err, PN_ERROR_PARSE, "'%s': not a PFM file (expected 'PF' or 'Pf')", path);
        goto done;
    }
    c = tok[1] == 'F' ? 3u : 1u;
    if (!read_token(f, tok, sizeof tok) || !parse_u64(tok, &w) ||
        !read_token(f, tok, sizeof tok) || !parse_u64(tok, &h)) {
        st = pn_error(err, PN_ERROR_PARSE, "'%s': bad PFM size", path);
        goto done;
    }
    if (!read_token(f, tok, sizeof tok) || (scale = strtod(tok, &end), *end != '\0') ||
        !isfinite(scale) || scale == 0.0) {
        st = pn_error(err, PN_ERROR_PARSE, "'%s': bad PFM scale (must be a non-zero number)",
                      path);
        goto done;
    }
    st = check_limits(w, h, c, lim, path, err);
    if (st != PN_OK)
        goto done;
    {
        /* the pixel data must be exactly what the header says, checked before allocating: a short file is
         * truncated, a longer one is not what its header describes */
        long at = ftell(f);
        struct stat sb;
        uint64_t need = w * h * c * 4u;
        if (at < 0 || fstat(fileno(f), &sb) != 0 || !S_ISREG(sb.st_mode)) {
            st = pn_error(err, PN_ERROR_IO, "'%s': not a regular file", path);
            goto done;
        }
        uint64_t have = (uint64_t)sb.st_size > (uint64_t)at ? (uint64_t)sb.st_size - (uint64_t)at : 0u;
        if (have != need) {
            st = pn_error(err, PN_ERROR_PARSE, "'%s': PFM pixel data is %s: %llu bytes after the header, %llu expected "
                          "for %llux%llu x %u floats", path, have < need ? "truncated" : "followed by trailing bytes",
                          (unsigned long long)have, (unsigned long long)need, (unsigned long long)w,
                          (unsigned long long)h, c);
            goto done;
        }
    }
    st = image_alloc(out, (uint32_t)w, (uint32_t)h, c, path, err);
    if (st != PN_OK)
        goto done;
    {
        size_t row = (size_t)w * c;
        unsigned char *buf = mem_malloc(row * 4);
        if (!buf) {
            st = pn_error(err, PN_ERROR_OUT_OF_MEMORY, "'%s': no memory", path);
            goto done;
        }
        bool little = scale < 0.0;
        for (uint64_t r = 0; r < h; r++) {
            if (fread(buf, 4, row, f) != row) {
                st = pn_error(err, PN_ERROR_PARSE, "'%s': PFM pixel data is truncated", path);
                break;
            }
            float *dst = out->data + (size_t)(h - 1 - r) * row; /* rows are stored bottom up */
            for (size_t i = 0; i < row; i++)
                dst[i] = load_f32(buf + 4 * i, little);
        }
        mem_free(buf);
    }
done:
    fclose(f);
    if (st != PN_OK)
        image_free(out);
    return st;
}

static pn_status write_pfm(const char *path, const image *img, errbuf *err)
{
    if (img->channels != 1 && img->channels != 3)
        return pn_error(err, PN_ERROR_UNSUPPORTED, "'%s': PFM holds 1 or 3 channels, not %u",
                        path, img->channels);
    FILE *f = fopen(path, "wb");
    if (!f)
        return open_error(err, path);
    bool ok = fprintf(f, "%s\n%u %u\n-1.0\n", img->channels == 3 ? "PF" : "Pf", img->width,
                      img->height) > 0;
    ok = ok && write_rows_f32(f, img, true);
    return close_written(f, ok, path, err);
}

/* ---- NPY -------------------------------------------------------------- */
/* NumPy .npy: "\x93NUMPY", version, header length (2 bytes in 1.x, 4 in 2.x
 * and 3.x, little-endian), an ASCII Python dict literal with 'descr',
 * 'fortran_order' and 'shape', padded with spaces and a newline, then the
 * array data. */

static const char npy_magic[6] = {'\x93', 'N', 'U', 'M', 'P', 'Y'};

/* Pointer to the value of key in the header dict (after the colon), or NULL. */
static const char *npy_value(const char *hdr, const char *key)
{
    char pat[32];
    const char *p = NULL;
    for (int q = 0; q < 2 && !p; q++) {
        char quote = q == 0 ? '\'' : '"';
        snprintf(pat, sizeof pat, "%c%s%c", quote, key, quote);
        p = strstr(hdr, pat);
    }
    if (!p)
        return NULL;
    p += strlen(pat);
    while (is_space((unsigned char)*p))
        p++;
    if (*p != ':')
        return NULL;
    p++;
    while (is_space((unsigned char)*p))
        p++;
    return p;
}

static pn_status npy_parse_header(const char *hdr, const char *path, int *itemsize,
                                  uint64_t shape[3], int *ndim, errbuf *err)
{
    const char *d = npy_value(hdr, "descr");
    if (!d || (*d != '\'' && *d != '"'))
        return pn_error(err, PN_ERROR_PARSE, "'%s': NPY header has no 'descr'", path);
    char descr[16];
    size_t n = 0;
    for (const char *p = d + 1; *p != *d; p++) {
        if (!*p || n + 1 >= sizeof descr)
            return pn_error(err, PN_ERROR_PARSE, "'%s': bad NPY 'descr'", path);
        descr[n++] = *p;
    }
    descr[n] = '\0';
    if (strcmp(descr, "<f4") == 0)
        *itemsize = 4;
    else if (strcmp(descr, "<f8") == 0)
        *itemsize = 8;
    else
        return pn_error(err, PN_ERROR_UNSUPPORTED,
                        "'%s': NPY dtype '%s' is not supported (use '<f4' or '<f8')", path, descr);

    const char *fo = npy_value(hdr, "fortran_order");
    if (!fo)
        return pn_error(err, PN_ERROR_PARSE, "'%s': NPY header has no 'fortran_order'", path);
    if (strncmp(fo, "True", 4) == 0)
        return pn_error(err, PN_ERROR_UNSUPPORTED,
                        "'%s': NPY array is in Fortran order; save it in C order "
                        "(numpy.ascontiguousarray)", path);
    if (strncmp(fo, "False", 5) != 0)
        return pn_error(err, PN_ERROR_PARSE, "'%s': bad NPY 'fortran_order'", path);

    const char *s = npy_value(hdr, "shape");
    if (!s || *s != '(')
        return pn_error(err, PN_ERROR_PARSE, "'%s': NPY header has no 'shape' tuple", path);
    s++;
    *ndim = 0;
    for (;;) {
        while (is_space((unsigned char)*s))
            s++;
        if (*s == ')')
            break;
        if (*ndim == 3 || *s < '0' || *s > '9')
            return pn_error(err, PN_ERROR_UNSUPPORTED,
                            "'%s': NPY shape must be (H, W) or (H, W, C)", path);
        uint64_t v = 0;
        for (; *s >= '0' && *s <= '9'; s++) {
            if (v > 0xffffffffull)
                return pn_error(err, PN_ERROR_PARSE, "'%s': NPY shape is absurdly large", path);
            v = v * 10 + (uint64_t)(*s - '0');
        }
        shape[(*ndim)++] = v;
        while (is_space((unsigned char)*s))
            s++;
        if (*s == ',')
            s++;
        else if (*s != ')')
            return pn_error(err, PN_ERROR_PARSE, "'%s': bad NPY 'shape'", path);
    }
    if (*ndim < 2)
        return pn_error(err, PN_ERROR_UNSUPPORTED, "'%s': NPY shape must be (H, W) or (H, W, C)",
                        path);
    return PN_OK;
}

static pn_status read_npy(const char *path, const image_limit *lim, image *out, errbuf *err)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return open_error(err, path);
    pn_status st = PN_OK;
    char *hdr = NULL;
    unsigned char *buf = NULL;
    unsigned char pre[12];
    if (fread(pre, 1, 10, f) != 10 || memcmp(pre, npy_magic, 6) != 0 || pre[6] < 1 ||
        pre[6] > 3) {
        st = pn_error(err, PN_ERROR_PARSE, "'%s': not an NPY file (bad magic or version)", path);
        goto done;
    }
    uint64_t hlen = (uint64_t)pre[8] | (uint64_t)pre[9] << 8;
    if (pre[6] >= 2) {
        if (fread(pre + 10, 1, 2, f) != 2) {
            st = pn_error(err, PN_ERROR_PARSE, "'%s': truncated NPY header", path);
            goto done;
        }
        hlen |= (uint64_t)pre[10] << 16 | (uint64_t)pre[11] << 24;
    }
    if (hlen > (1u << 20)) {
        st = pn_error(err, PN_ERROR_PARSE, "'%s': NPY header length %llu is absurd", path,
                      (unsigned long long)hlen);
        goto done;
    }
    hdr = mem_malloc((size_t)hlen + 1);
    if (!hdr || fread(hdr, 1, (size_t)hlen, f) != (size_t)hlen) {
        st = pn_error(err, hdr ? PN_ERROR_PARSE : PN_ERROR_OUT_OF_MEMORY,
                      "'%s': truncated NPY header", path);
        goto done;
    }
    hdr[hlen] = '\0';
    if (memchr(hdr, '\0', (size_t)hlen)) {
        st = pn_error(err, PN_ERROR_PARSE, "'%s': NPY header contains a NUL byte", path);
        goto done;
    }
    int itemsize = 4, ndim = 0;
    uint64_t shape[3] = {0, 0, 1};
    st = npy_parse_header(hdr, path, &itemsize, shape, &ndim, err);
    if (st != PN_OK)
        goto done;
    uint64_t h = shape[0], w = shape[1], c = ndim == 3 ? shape[2] : 1;
    if (c != 1 && c != 3 && c != 4) {
        st = pn_error(err, PN_ERROR_UNSUPPORTED, "'%s': NPY images need 1, 3 or 4 channels, not %llu",
                      path, (unsigned long long)c);
        goto done;
    }
    uint32_t keep = c == 4 ? 3u : (uint32_t)c; /* RGBA drops alpha */
    st = check_limits(w, h, c, lim, path, err);
    if (st == PN_OK) {
        /* the data the shape promises must be in the file, checked before allocating (a 16384 x 16384 header
         * over 8 bytes allocated 1 GB first) */
        long at = ftell(f);
        struct stat sb;
        uint64_t need = w * h * c * (uint64_t)itemsize;
        if (at >= 0 && fstat(fileno(f), &sb) == 0 && S_ISREG(sb.st_mode) && (uint64_t)sb.st_size - (uint64_t)at < need)
            st = pn_error(err, PN_ERROR_PARSE, "'%s': NPY data is truncated: %llu bytes after the header, %llu expected "
                          "for shape (%llu, %llu, %llu)", path, (unsigned long long)((uint64_t)sb.st_size - (uint64_t)at),
                          (unsigned long long)need, (unsigned long long)h, (unsigned long long)w, (unsigned long long)c);
    }
    if (st == PN_OK)
        st = image_alloc(out, (uint32_t)w, (uint32_t)h, keep, path, err);
    if (st != PN_OK)
        goto done;
    size_t row = (size_t)w * (size_t)c;
    buf = mem_malloc(row * (size_t)itemsize);
    if (!buf) {
        st = pn_error(err, PN_ERROR_OUT_OF_MEMORY, "'%s': no memory", path);
        goto done;
    }
    for (uint64_t y = 0; y < h && st == PN_OK; y++) {
        if (fread(buf, (size_t)itemsize, row, f) != row) {
            st = pn_error(err, PN_ERROR_PARSE, "'%s': NPY data is truncated", path);
            break;
        }
        float *dst = out->data + (size_t)y * w * keep;
        for (size_t x = 0; x < (size_t)w; x++)
            for (uint32_t k = 0; k < keep; k++) {
                const unsigned char *b = buf + (x * c + k) * (size_t)itemsize;
                dst[x * keep + k] = itemsize == 4 ? load_f32(b, true) : (float)load_f64_le(b);
            }
    }
done:
    mem_free(buf);
    mem_free(hdr);
    fclose(f);
    if (st != PN_OK)
        image_free(out);
    return st;
}

static pn_status write_npy(const char *path, const image *img, errbuf *err)
{
    char dict[160];
    if (img->channels == 1)
        snprintf(dict, sizeof dict, "{'descr': '<f4', 'fortran_order': False, 'shape': (%u, %u), }",
                 img->height, img->width);
    else
        snprintf(dict, sizeof dict,
                 "{'descr': '<f4', 'fortran_order': False, 'shape': (%u, %u, %u), }", img->height,
                 img->width, img->channels);
    /* Pad with spaces so that magic + version + length + dict + '\n' is a
     * multiple of 64 bytes, as numpy does (keeps the data aligned). */
    size_t len = strlen(dict);
    size_t total = (10 + len + 1 + 63) / 64 * 64;
    size_t hlen = total - 10;
    unsigned char pre[10] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0, (unsigned char)(hlen & 0xffu),
                             (unsigned char)(hlen >> 8)};
    FILE *f = fopen(path, "wb");
    if (!f)
        return open_error(err, path);
    bool ok = fwrite(pre, 1, 10, f) == 10 && fwrite(dict, 1, len, f) == len;
    for (size_t i = len; ok && i + 1 < hlen; i++)
        ok = fputc(' ', f) != EOF;
    ok = ok && fputc('\n', f) != EOF;
    ok = ok && write_rows_f32(f, img, false);
    return close_written(f, ok, path, err);
}

/* ---- PNG / JPEG / HDR through stb -------------------------------------- */

typedef enum hdr_data { HDR_COMPLETE, HDR_TRUNCATED, HDR_EMPTY_RUN } hdr_data;

/* The end of the text line that starts at p (past its '\n'), or n if none. */
static size_t hdr_line_end(const unsigned char *d, size_t n, size_t p)
{
    while (p < n && d[p] != '\n')
        p++;
    return p < n ? p + 1 : n + 1;
}

/* stb's Radiance reader takes bytes past the end of the file as zeros, so a
 * truncated file decodes without an error (black from the cut on) and one
 * cut inside a run-length scanline, or holding a run of length 0, never ends.
 * This walks the w x h pixel data of d[0, n) the way stb reads it: the
 * identifier line, header lines up to an empty one, the resolution line,
 * then flat RGBE pixels (widths outside [8, 32768)) or scanlines, each
 * "2 2 hi lo" and four channels of runs (count > 128: one value repeated
 * count - 128 times) and dumps (count literal values); a scanline without
 * that prefix makes stb read the rest of the file as flat pixels from the
 * first one on. Counts that overrun a scanline are left to stb to report. */
static hdr_data hdr_walk(const unsigned char *d, size_t n, uint64_t w, uint64_t h)
{
    size_t p = hdr_line_end(d, n, 0);
    for (;;) {
        if (p >= n)
            return HDR_TRUNCATED;
        bool empty = d[p] == '\n' || d[p] == '\0';
        p = hdr_line_end(d, n, p);
        if (empty)
            break;
    }
    p = hdr_line_end(d, n, p);
    if (p > n)
        return HDR_TRUNCATED;
    if (w < 8 || w >= 32768)
        return (uint64_t)(n - p) >= 4 * w * h ? HDR_COMPLETE : HDR_TRUNCATED;
    for (uint64_t j = 0; j < h; j++) {
        if (n - p < 4)
            return HDR_TRUNCATED;
        if (d[p] != 2 || d[p + 1] != 2 || (d[p + 2] & 0x80))
            return (uint64_t)(n - p) >= 4 * w * h ? HDR_COMPLETE : HDR_TRUNCATED;
        if ((((uint64_t)d[p + 2] << 8) | d[p + 3]) != w)
            return HDR_COMPLETE; /* stb: "invalid decoded scanline length" */
        p += 4;
        for (int k = 0; k < 4; k++)
            for (uint64_t i = 0; i < w;) {
                if (p >= n)
                    return HDR_TRUNCATED;
                unsigned count = d[p++];
                size_t bytes = count > 128 ? 1 : count;
                count = count > 128 ? count - 128 : count;
                if (count == 0)
                    return HDR_EMPTY_RUN;
                if (count > w - i)
                    return HDR_COMPLETE; /* stb: "bad RLE data" */
                if (n - p < bytes)
                    return HDR_TRUNCATED;
                p += bytes;
                i += count;
            }
    }
    return HDR_COMPLETE;
}

/* Reads a Radiance file whole into *data (n bytes), which stb then decodes
 * from memory, refusing it when its pixel data is incomplete (see hdr_walk). */
static pn_status hdr_read_checked(const char *path, uint64_t w, uint64_t h, char **data, size_t *n, errbuf *err)
{
    /* at most 4 bytes a pixel flat; runs add a byte per 128 and 4 a scanline */
    pn_status st = file_read_all(path, "HDR image", (size_t)(5 * w * h + 4 * h + (1u << 20)), data, n, err);
    if (st != PN_OK)
        return st;
    hdr_data r = hdr_walk((const unsigned char *)*data, *n, w, h);
    if (r != HDR_COMPLETE) {
        mem_free(*data);
        *data = NULL;
    }
    if (r == HDR_TRUNCATED)
        return pn_error(err, PN_ERROR_PARSE, "'%s': HDR file is truncated (%zu bytes do not hold its %llux%llu "
                        "pixels)", path, *n, (unsigned long long)w, (unsigned long long)h);
    if (r == HDR_EMPTY_RUN)
        return pn_error(err, PN_ERROR_PARSE, "'%s': corrupt HDR file (a run-length count of 0)", path);
    return PN_OK;
}

/* stb grows its IDAT buffer to each chunk's stated length before reading the
 * chunk, so a PNG's chunks (length, type, data, CRC) must fit in the file,
 * checked before stb sees it; f is left at the start. Not a PNG: PN_OK. */
static pn_status png_chunks_fit(FILE *f, const char *path, errbuf *err)
{
    unsigned char b[8];
    struct stat sb;
    pn_status st = PN_OK;
    if (fread(b, 1, 8, f) == 8 && memcmp(b, "\x89PNG\r\n\x1a\n", 8) == 0 && fstat(fileno(f), &sb) == 0) {
        uint64_t at = 8, size = (uint64_t)sb.st_size, idat = 0, raw = 0;
        while (at + 8 <= size && fseek(f, (long)at, SEEK_SET) == 0 && fread(b, 1, 8, f) == 8) {
            uint64_t len = (uint64_t)b[0] << 24 | (uint64_t)b[1] << 16 | (uint64_t)b[2] << 8 | b[3];
            unsigned char ih[13];
            if (memcmp(b + 4, "IHDR", 4) == 0 && len >= 13 && fread(ih, 1, 13, f) == 13) {
                /* the bytes the image's scanlines take once inflated: a filter byte and w x channels x depth bits
                 * a row (an upper bound over the colour types: 4 channels of 16 bits) */
                uint64_t w = (uint64_t)ih[0] << 24 | (uint64_t)ih[1] << 16 | (uint64_t)ih[2] << 8 | ih[3];
                uint64_t h = (uint64_t)ih[4] << 24 | (uint64_t)ih[5] << 16 | (uint64_t)ih[6] << 8 | ih[7];
                static const unsigned channels[7] = {1, 0, 3, 1, 2, 0, 4};
                unsigned ch = ih[9] < 7 ? channels[ih[9]] : 0;
                raw = h * (1 + (w * (ch ? ch : 1) * (ih[8] ? ih[8] : 1) + 7) / 8);
            }
            if (memcmp(b + 4, "IDAT", 4) == 0)
                idat += len;
            if (at + 12 + len > size) {
                st = pn_error(err, PN_ERROR_PARSE, "'%s': PNG is truncated: its chunk '%.4s' at byte %llu "
                              "holds %llu bytes and a CRC, the file ends %llu bytes after the chunk's type", path,
                              (const char *)b + 4, (unsigned long long)at, (unsigned long long)len,
                              (unsigned long long)(size - at - 8));
                break;
            }
            if (memcmp(b + 4, "IEND", 4) == 0)
                break;
            at += 12 + len;
        }
        /* deflate expands at most about 1032:1, and stb allocates the whole image before it inflates: a 93-byte
         * PNG claiming 32771 x 4098 RGBA asked for 537 MB */
        if (st == PN_OK && raw > 0 && raw / 1032 > idat + 64)
            st = pn_error(err, PN_ERROR_PARSE, "'%s': PNG is truncated: %llu bytes of image data cannot inflate to the "
                          "%llu bytes of its scanlines", path, (unsigned long long)idat, (unsigned long long)raw);
    }
    rewind(f);
    return st;
}

/* stb decodes the part of a JPEG that is missing as grey, so a few hundred
 * bytes claiming 65535 x 255 pixels decode to 200 MB. Every 8 x 8 block of
 * the first component costs at least a bit in the entropy-coded data
 * (its DC difference, in any mode, progressive included): a file smaller
 * than that is truncated, refused before decoding. */
static pn_status jpeg_fits(FILE *f, const char *path, uint64_t w, uint64_t h, errbuf *err)
{
    struct stat sb;
    if (fstat(fileno(f), &sb) != 0) return PN_OK;
    uint64_t blocks = ((w + 7) / 8) * ((h + 7) / 8);
    if ((uint64_t)sb.st_size < blocks / 8)
        return pn_error(err, PN_ERROR_PARSE, "'%s': JPEG file is truncated: %lld bytes cannot code the %llu blocks of "
                        "a %llux%llu image", path, (long long)sb.st_size, (unsigned long long)blocks,
                        (unsigned long long)w, (unsigned long long)h);
    return PN_OK;
}

/* The file must be what its extension says: stb decodes a dozen formats by
 * their content (BMP, GIF, PSD, TGA, PNM, ...), each with its own ways to
 * claim a large image from a few bytes, and only PNG, JPEG and Radiance HDR
 * are checked here before decoding. */
static pn_status stb_signature(FILE *f, const char *path, const char *ext, errbuf *err)
{
    unsigned char b[8] = {0};
    size_t n = fread(b, 1, sizeof b, f);
    rewind(f);
    bool ok;
    const char *what;
    if (strcmp(ext, "png") == 0) {
        ok = n == 8 && memcmp(b, "\x89PNG\r\n\x1a\n", 8) == 0;
        what = "PNG";
    } else if (strcmp(ext, "hdr") == 0) {
        ok = n >= 2 && b[0] == '#' && b[1] == '?';
        what = "Radiance HDR";
    } else {
        ok = n >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF;
        what = "JPEG";
    }
    return ok ? PN_OK : pn_error(err, PN_ERROR_PARSE, "'%s': not a %s file (its first bytes are not the format's "
                                 "signature)", path, what);
}

static pn_status read_stb(const char *path, const char *ext, bool raw, const image_limit *lim, image *out,
                          errbuf *err)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return open_error(err, path);
    pn_status st = stb_signature(f, path, ext, err);
    if (st != PN_OK)
        goto done;
    int w = 0, h = 0, comp = 0;
    /* Header first, so an absurd size is refused before stb allocates. */
    if (!stbi_info_from_file(f, &w, &h, &comp)) {
        st = pn_error(err, PN_ERROR_PARSE, "'%s': cannot decode image (%s)", path,
                      stbi_failure_reason());
        goto done;
    }
    st = check_limits(w > 0 ? (uint64_t)w : 0, h > 0 ? (uint64_t)h : 0, 1, lim, path, err);
    /* the signature says which format stb will decode: each has its check of the data against the header */
    bool png = strcmp(ext, "png") == 0, hdr = strcmp(ext, "hdr") == 0;
    if (st == PN_OK && png)
        st = png_chunks_fit(f, path, err);
    if (st == PN_OK && !png && !hdr)
        st = jpeg_fits(f, path, (uint64_t)w, (uint64_t)h, err);
    if (st != PN_OK)
        goto done;
    int want = comp <= 2 ? 1 : 3; /* gray(+alpha) -> 1, RGB(A) -> 3 */
    size_t n = (size_t)w * (size_t)h * (size_t)want;
    int rw = 0, rh = 0, rc = 0;
    if (hdr) {
        /* Radiance HDR is linear already: no sRGB decoding, raw or not. Read once, checked, decoded from memory. */
        char *bytes = NULL;
        size_t nb = 0;
        if ((st = hdr_read_checked(path, (uint64_t)w, (uint64_t)h, &bytes, &nb, err)) != PN_OK)
            goto done;
        float *p = nb <= INT_MAX ? stbi_loadf_from_memory((const stbi_uc *)bytes, (int)nb, &rw, &rh, &rc, want) : NULL;
        mem_free(bytes);
        if (p && rw == w && rh == h)
            st = image_alloc(out, (uint32_t)w, (uint32_t)h, (uint32_t)want, path, err);
        if (p && st == PN_OK && out->data)
            memcpy(out->data, p, n * sizeof(float));
        stbi_image_free(p);
        if (!p)
            st = pn_error(err, PN_ERROR_PARSE, "'%s': cannot decode image (%s)", path,
                          stbi_failure_reason());
    } else if (stbi_is_16_bit_from_file(f)) {
        unsigned short *p = stbi_load_from_file_16(f, &rw, &rh, &rc, want);
        if (p && rw == w && rh == h)
            st = image_alloc(out, (uint32_t)w, (uint32_t)h, (uint32_t)want, path, err);
        if (p && st == PN_OK && out->data)
            for (size_t i = 0; i < n; i++) {
                double v = (double)p[i] / 65535.0;
                out->data[i] = (float)(raw ? v : srgb_to_linear_d(v));
            }
        stbi_image_free(p);
        if (!p)
            st = pn_error(err, PN_ERROR_PARSE, "'%s': cannot decode image (%s)", path,
                          stbi_failure_reason());
    } else {
        unsigned char *p = stbi_load_from_file(f, &rw, &rh, &rc, want);
        if (p && rw == w && rh == h)
            st = image_alloc(out, (uint32_t)w, (uint32_t)h, (uint32_t)want, path, err);
        if (p && st == PN_OK && out->data) {
            float table[256];
            for (int i = 0; i < 256; i++) {
                double v = (double)i / 255.0;
                table[i] = (float)(raw ? v : srgb_to_linear_d(v));
            }
            for (size_t i = 0; i < n; i++)
                out->data[i] = table[p[i]];
        }
        stbi_image_free(p);
        if (!p)
            st = pn_error(err, PN_ERROR_PARSE, "'%s': cannot decode image (%s)", path,
                          stbi_failure_reason());
    }
    if (st == PN_OK && !out->data)
        st = pn_error(err, PN_ERROR_PARSE, "'%s': image size changed while decoding", path);
done:
    fclose(f);
    if (st != PN_OK)
        image_free(out);
    return st;
}

typedef struct png_sink {
    FILE *f;
    bool ok;
} png_sink;

static void png_write_cb(void *ctx, void *data, int size)
{
    png_sink *s = ctx;
    if (s->ok && size > 0)
        s->ok = fwrite(data, 1, (size_t)size, s->f) == (size_t)size;
}

/* Writes 8-bit pixels (c = 1, 3 or 4 bytes each) as PNG. */
static pn_status write_png8(const char *path, uint32_t w, uint32_t h, uint32_t c,
                            const unsigned char *px, errbuf *err)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return open_error(err, path);
    png_sink s = {f, true};
    bool ok = stbi_write_png_to_func(png_write_cb, &s, (int)w, (int)h, (int)c, px,
                                     (int)(w * c)) != 0;
    return close_written(f, ok && s.ok, path, err);
}

static pn_status write_png(const char *path, const image *img, errbuf *err)
{
    size_t n = (size_t)img->width * img->height * img->channels;
    unsigned char *px = mem_malloc(n);
    if (!px)
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "'%s': no memory", path);
    if (img->channels == 4) {
        /* Colour is sRGB-encoded; alpha is coverage, stored linearly. */
        for (size_t i = 0; i < n; i += 4) {
            image_to_srgb8(img->data + i, 3, px + i);
            float a = img->data[i + 3];
            px[i + 3] = !(a > 0.0f) ? 0 : a >= 1.0f ? 255 : (unsigned char)(a * 255.0f + 0.5f);
        }
    } else {
        image_to_srgb8(img->data, n, px);
    }
    pn_status st = write_png8(path, img->width, img->height, img->channels, px, err);
    mem_free(px);
    return st;
}

/* ---- diverging colour map --------------------------------------------- */
/* Interpolating in CIELAB from white to each end colour gives a ramp whose
 * lightness changes evenly, as in Moreland's "coolwarm" (whose end colours we
 * use), but with a white centre so zero reads as "no change". */

static const double srgb_to_xyz[3][3] = {{0.4124564, 0.3575761, 0.1804375},
                                         {0.2126729, 0.7151522, 0.0721750},
                                         {0.0193339, 0.1191920, 0.9503041}};
static const double xyz_to_srgb[3][3] = {{3.2404542, -1.5371385, -0.4985314},
                                         {-0.9692660, 1.8760108, 0.0415560},
                                         {0.0556434, -0.2040259, 1.0572252}};
static const double d65_white[3] = {0.95047, 1.0, 1.08883};

static double lab_f(double t)
{
    const double d = 6.0 / 29.0;
    return t > d * d * d ? cbrt(t) : t / (3.0 * d * d) + 4.0 / 29.0;
}

static double lab_finv(double t)
{
    const double d = 6.0 / 29.0;
    return t > d ? t * t * t : 3.0 * d * d * (t - 4.0 / 29.0);
}

static void srgb8_to_lab(const unsigned char c[3], double lab[3])
{
    double lin[3], xyz[3];
    for (int i = 0; i < 3; i++)
        lin[i] = srgb_to_linear_d((double)c[i] / 255.0);
    for (int i = 0; i < 3; i++)
        xyz[i] = (srgb_to_xyz[i][0] * lin[0] + srgb_to_xyz[i][1] * lin[1] +
                  srgb_to_xyz[i][2] * lin[2]) / d65_white[i];
    double fx = lab_f(xyz[0]), fy = lab_f(xyz[1]), fz = lab_f(xyz[2]);
    lab[0] = 116.0 * fy - 16.0;
    lab[1] = 500.0 * (fx - fy);
    lab[2] = 200.0 * (fy - fz);
}

static void lab_to_srgb8(const double lab[3], unsigned char out[3])
{
    double fy = (lab[0] + 16.0) / 116.0;
    double xyz[3] = {d65_white[0] * lab_finv(fy + lab[1] / 500.0), d65_white[1] * lab_finv(fy),
                     d65_white[2] * lab_finv(fy - lab[2] / 200.0)};
    for (int i = 0; i < 3; i++)
        out[i] = srgb8(xyz_to_srgb[i][0] * xyz[0] + xyz_to_srgb[i][1] * xyz[1] +
                       xyz_to_srgb[i][2] * xyz[2]);
}

typedef struct diverging_map {
    double white[3], neg[3], pos[3];
} diverging_map;

static void diverging_init(diverging_map *m)
{
    const unsigned char white[3] = {255, 255, 255}, blue[3] = {59, 76, 192},
                        red[3] = {180, 4, 38};
    srgb8_to_lab(white, m->white);
    srgb8_to_lab(blue, m->neg);
    srgb8_to_lab(red, m->pos);
}

static void diverging_eval(const diverging_map *m, float t, unsigned char out[3])
{
    if (isnan(t)) {
        out[0] = out[1] = out[2] = 0;
        return;
    }
    double a = t < 0.0f ? -(double)t : (double)t;
    if (a > 1.0)
        a = 1.0;
    const double *end = t < 0.0f ? m->neg : m->pos;
    double lab[3];
    for (int i = 0; i < 3; i++)
        lab[i] = m->white[i] + a * (end[i] - m->white[i]);
    lab_to_srgb8(lab, out);
}

void image_diverging_color(float t, unsigned char out[3])
{
    diverging_map m;
    diverging_init(&m);
    diverging_eval(&m, t, out);
}

pn_status image_write_diverging_png(const char *path, uint32_t w, uint32_t h, const float *rgb,
                                    float range, errbuf *err)
{
    if (!rgb)
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "'%s': no image data to write", path);
    pn_status st = check_size(w, h, 3, path, err);
    if (st != PN_OK)
        return st;
    size_t n = (size_t)w * h;
    if (!(range > 0.0f) || !isfinite(range)) {
        range = 0.0f;
        for (size_t i = 0; i < n; i++) {
            float x = (rgb[3 * i] + rgb[3 * i + 1] + rgb[3 * i + 2]) / 3.0f;
            if (isfinite(x) && fabsf(x) > range)
                range = fabsf(x);
        }
        if (!(range > 0.0f))
            range = 1.0f;
    }
    unsigned char *px = mem_malloc(3 * n);
    if (!px)
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "'%s': no memory", path);
    diverging_map m;
    diverging_init(&m);
    for (size_t i = 0; i < n; i++) {
        float x = (rgb[3 * i] + rgb[3 * i + 1] + rgb[3 * i + 2]) / 3.0f;
        float t = x / range;
        if (isinf(t))
            t = t > 0.0f ? 1.0f : -1.0f;
        diverging_eval(&m, t, px + 3 * i);
    }
    st = write_png8(path, w, h, 3, px, err);
    mem_free(px);
    return st;
}

/* ---- dispatch --------------------------------------------------------- */

pn_status image_read(const char *path, bool raw, image *out, errbuf *err)
{
    return image_read_limited(path, raw, NULL, out, err);
}

pn_status image_read_limited(const char *path, bool raw, const image_limit *lim, image *out, errbuf *err)
{
    if (!out)
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "image_read: no output image");
    out->width = out->height = out->channels = 0;
    out->data = NULL;
    if (!path)
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "image_read: no path");
    char buf[8];
    const char *ext = extension(path, buf);
    if (strcmp(ext, "exr") == 0)
        return image_read_exr(path, lim, out, err);
    if (strcmp(ext, "pfm") == 0)
        return read_pfm(path, lim, out, err);
    if (strcmp(ext, "npy") == 0)
        return read_npy(path, lim, out, err);
    if (strcmp(ext, "png") == 0 || strcmp(ext, "jpg") == 0 || strcmp(ext, "jpeg") == 0 ||
        strcmp(ext, "hdr") == 0)
        return read_stb(path, ext, raw, lim, out, err);
    return pn_error(err, PN_ERROR_UNSUPPORTED,
                    "'%s': unknown image format (expected .exr, .pfm, .npy, .png, .jpg, .jpeg or .hdr)",
                    path);
}

pn_status image_write(const char *path, const image *img, errbuf *err)
{
    if (!path)
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "image_write: no path");
    char buf[8];
    const char *ext = extension(path, buf);
    bool known = strcmp(ext, "exr") == 0 || strcmp(ext, "png") == 0 || strcmp(ext, "pfm") == 0 ||
                 strcmp(ext, "npy") == 0;
    if (!known)
        return pn_error(err, PN_ERROR_UNSUPPORTED,
                        "'%s': cannot write this image format (expected .exr, .png, .pfm or .npy)",
                        path);
    pn_status st = check_image(img, path, err);
    if (st != PN_OK)
        return st;
    if (strcmp(ext, "exr") == 0)
        return image_write_exr(path, img, err);
    if (strcmp(ext, "png") == 0)
        return write_png(path, img, err);
    if (strcmp(ext, "pfm") == 0)
        return write_pfm(path, img, err);
    return write_npy(path, img, err);
}
