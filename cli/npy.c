/* .npy reading and writing (format: numpy.lib.format, versions 1.0 to 3.0:
 * magic "\x93NUMPY", version bytes, little-endian header length of 2 bytes
 * (v1) or 4 bytes (v2, v3), an ASCII Python dict literal padded with spaces
 * to a multiple of 64 bytes and ending in '\n', then the raw data). */
#define _POSIX_C_SOURCE 200809L
#include "npy.h"

#include <ctype.h>
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* More elements than this is no tangent for any scene we load: refuse
 * before allocating. */
#define NPY_MAX_ELEMS ((uint64_t)1 << 31)

#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
static int failf(char *err, size_t errlen, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
    return -1;
}

static int host_little_endian(void)
{
    const uint16_t one = 1;
    unsigned char b[2];
    memcpy(b, &one, 2);
    return b[0] == 1;
}

static void swap_bytes(unsigned char *p, size_t size)
{
    for (size_t i = 0; i < size / 2; ++i) {
        unsigned char t = p[i];
        p[i] = p[size - 1 - i];
        p[size - 1 - i] = t;
    }
}

/* Pointer just past `'key':` (and spaces) in the header dict, or NULL. */
static const char *dict_value(const char *hdr, const char *key)
{
    char pat[32];
    const char *quotes = "'\"";
    for (int q = 0; q < 2; ++q) {
        snprintf(pat, sizeof pat, "%c%s%c", quotes[q], key, quotes[q]);
        const char *p = strstr(hdr, pat);
        if (!p) continue;
        p += strlen(pat);
        while (*p == ' ') ++p;
        if (*p != ':') return NULL;
        ++p;
        while (*p == ' ') ++p;
        return p;
    }
    return NULL;
}

int npy_read_floats(const char *path, float **data, size_t *count, char *err, size_t errlen)
{
    *data = NULL;
    *count = 0;
    FILE *f = fopen(path, "rb");
    if (!f) return failf(err, errlen, "cannot open '%s': %s", path, strerror(errno));
    unsigned char magic[10];
    char *hdr = NULL;
    float *out = NULL;
    int rc = -1;
    if (fread(magic, 1, 8, f) != 8 || memcmp(magic, "\x93NUMPY", 6) != 0) {
        failf(err, errlen, "'%s' is not a .npy file (no \\x93NUMPY magic)", path);
        goto done;
    }
    uint32_t hlen;
    if (magic[6] == 1) {
        if (fread(magic + 8, 1, 2, f) != 2) goto truncated;
        hlen = (uint32_t)magic[8] | (uint32_t)magic[9] << 8;
    } else if (magic[6] == 2 || magic[6] == 3) {
        unsigned char l[4];
        if (fread(l, 1, 4, f) != 4) goto truncated;
        hlen = (uint32_t)l[0] | (uint32_t)l[1] << 8 | (uint32_t)l[2] << 16 | (uint32_t)l[3] << 24;
    } else {
        failf(err, errlen, "'%s': unsupported .npy version %u.%u", path, magic[6], magic[7]);
        goto done;
    }
    if (hlen > (1u << 20)) {
        failf(err, errlen, "'%s': .npy header of %u bytes is implausibly long", path, hlen);
        goto done;
    }
    hdr = malloc((size_t)hlen + 1);
    if (!hdr) {
        failf(err, errlen, "'%s': out of memory", path);
        goto done;
    }
    if (fread(hdr, 1, hlen, f) != hlen) goto truncated;
    hdr[hlen] = 0;

    const char *d = dict_value(hdr, "descr");
    if (!d || (*d != '\'' && *d != '"')) {
        failf(err, errlen, "'%s': .npy header has no 'descr'", path);
        goto done;
    }
    size_t esize;
    if (strncmp(d + 1, "<f4", 3) == 0 && d[4] == d[0]) {
        esize = 4;
    } else if (strncmp(d + 1, "<f8", 3) == 0 && d[4] == d[0]) {
        esize = 8;
    } else {
        const char *e = strchr(d + 1, d[0]);
        failf(err, errlen, "'%s': element type %.*s is not float32 ('<f4') or float64 ('<f8')", path,
              e ? (int)(e - d + 1) : 8, d);
        goto done;
    }
    const char *fo = dict_value(hdr, "fortran_order");
    if (!fo || strncmp(fo, "False", 5) != 0) {
        failf(err, errlen,
              "'%s': only C-order arrays are read (fortran_order is not False; save np.ascontiguousarray(a))",
              path);
        goto done;
    }
    const char *sh = dict_value(hdr, "shape");
    if (!sh || *sh != '(') {
        failf(err, errlen, "'%s': .npy header has no 'shape'", path);
        goto done;
    }
    uint64_t n = 1;
    for (const char *p = sh + 1;;) {
        while (*p == ' ' || *p == ',') ++p;
        if (*p == ')') break;
        if (!isdigit((unsigned char)*p)) {
            failf(err, errlen, "'%s': malformed shape in the .npy header", path);
            goto done;
        }
        char *end;
        unsigned long long dim = strtoull(p, &end, 10);
        if (dim > NPY_MAX_ELEMS || (dim && n > NPY_MAX_ELEMS / dim)) {
            failf(err, errlen, "'%s': array too large", path);
            goto done;
        }
        n *= (uint64_t)dim;
        p = end;
        while (*p == 'L') ++p; /* Python 2 long suffix */
    }
    {
        /* the elements the shape promises must be in the file, checked before allocating (a shape of 2^31
         * over 8 bytes allocated 8 GB first) */
        long at = ftell(f);
        struct stat sb;
        if (at >= 0 && fstat(fileno(f), &sb) == 0 && S_ISREG(sb.st_mode) &&
            (uint64_t)sb.st_size - (uint64_t)at < n * esize) {
            failf(err, errlen, "'%s': truncated .npy file: %llu bytes of data for %llu values of %zu bytes", path,
                  (unsigned long long)((uint64_t)sb.st_size - (uint64_t)at), (unsigned long long)n, esize);
            goto done;
        }
    }
    out = malloc((n ? (size_t)n : 1) * sizeof(float));
    if (!out) {
        failf(err, errlen, "'%s': out of memory for %llu values", path, (unsigned long long)n);
        goto done;
    }
    int swap = !host_little_endian();
    for (uint64_t i = 0; i < n; ++i) {
        unsigned char b[8];
        if (fread(b, 1, esize, f) != esize) goto truncated;
        if (swap) swap_bytes(b, esize);
        if (esize == 4) {
            memcpy(&out[i], b, 4);
        } else {
            double v;
            memcpy(&v, b, 8);
            out[i] = (float)v;
        }
    }
    if (fgetc(f) != EOF) {
        failf(err, errlen, "'%s': more data than its shape holds", path);
        goto done;
    }
    *data = out;
    *count = (size_t)n;
    out = NULL;
    rc = 0;
    goto done;
truncated:
    failf(err, errlen, "'%s': truncated .npy file", path);
done:
    free(out);
    free(hdr);
    fclose(f);
    return rc;
}

int npy_write_floats(const char *path, const float *data, const uint64_t *shape, int ndim, char *err,
                     size_t errlen)
{
    if (ndim < 1 || ndim > 4) return failf(err, errlen, "'%s': %d dimensions", path, ndim);
    char dict[256];
    int len = snprintf(dict, sizeof dict, "{'descr': '<f4', 'fortran_order': False, 'shape': (");
    uint64_t n = 1;
    for (int i = 0; i < ndim; ++i) {
        len += snprintf(dict + len, sizeof dict - (size_t)len, "%llu,%s", (unsigned long long)shape[i],
                        i + 1 < ndim ? " " : "");
        n *= shape[i];
    }
    /* (n,) keeps its comma; (a, b) reads better without the trailing one */
    if (ndim > 1) --len;
    len += snprintf(dict + len, sizeof dict - (size_t)len, "), }");
    /* pad so that magic (6) + version (2) + length (2) + dict + '\n' is a multiple of 64 */
    size_t total = 10 + (size_t)len + 1;
    size_t pad = (64 - total % 64) % 64;
    FILE *f = fopen(path, "wb");
    if (!f) return failf(err, errlen, "cannot write '%s': %s", path, strerror(errno));
    size_t hlen = (size_t)len + pad + 1;
    unsigned char pre[10] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0, (unsigned char)(hlen & 0xff),
                             (unsigned char)(hlen >> 8)};
    int ok = fwrite(pre, 1, 10, f) == 10 && fwrite(dict, 1, (size_t)len, f) == (size_t)len;
    for (size_t i = 0; ok && i < pad; ++i) ok = fputc(' ', f) != EOF;
    ok = ok && fputc('\n', f) != EOF;
    int swap = !host_little_endian();
    for (uint64_t i = 0; ok && i < n; ++i) {
        unsigned char b[4];
        memcpy(b, &data[i], 4);
        if (swap) swap_bytes(b, 4);
        ok = fwrite(b, 1, 4, f) == 4;
    }
    if (fclose(f) != 0) ok = 0;
    if (!ok) {
        int e = errno;
        /* a truncated array would read back as something else, or fail later and far away; only a regular
         * file is removed (never a device such as /dev/full) */
        struct stat sb;
        if (stat(path, &sb) == 0 && S_ISREG(sb.st_mode)) remove(path);
        return failf(err, errlen, "cannot write '%s': %s", path, strerror(e));
    }
    return 0;
}
