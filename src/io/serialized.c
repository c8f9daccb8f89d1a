/* Mitsuba's `serialized` meshes, versions 3 and 4 (the ones Mitsuba 0.5 to 3
 * write, and that Mitsuba's example scenes hold). A file is a sequence of
 * shapes followed by a table of where each starts; all little-endian.
 * Each shape: uint16 0x041C, uint16 version, then a zlib stream holding
 * uint32 flags (0x0001 vertex normals, 0x0002 texture coordinates, 0x0008
 * vertex colours, 0x0010 face normals, 0x2000 double precision), the shape's
 * name NUL-terminated (version 4 only), uint64 vertex and triangle counts,
 * then positions, normals, texture coordinates and colours (3, 3, 2 and 3
 * values a vertex, float or double) and 3 uint32 indices a triangle. The
 * table at the end: each shape's offset (uint64 in version 4, uint32 in
 * version 3) and a uint32 shape count. Colours are read and dropped. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <zlib.h>

#include "core/alloc.h"
#include "core/file.h"
#include "io/mesh_io.h"

#define SERIALIZED_MAGIC 0x041Cu
#define SER_NORMALS 0x0001u
#define SER_TEXCOORDS 0x0002u
#define SER_COLORS 0x0008u
#define SER_FACE_NORMALS 0x0010u
#define SER_DOUBLE 0x2000u
/* zlib's deflate expands data by at most about 1032:1: a shape claiming more
 * than that many bytes per compressed byte is corrupt, refused before its
 * arrays are allocated */
#define SER_MAX_RATIO 1032u

static uint16_t le16(const unsigned char *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static uint32_t le32(const unsigned char *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
static uint64_t le64(const unsigned char *p) { return (uint64_t)le32(p) | ((uint64_t)le32(p + 4) << 32); }

/* Inflates exactly n bytes into dst (NULL: into a scratch buffer, dropped). */
static bool inflate_exact(z_stream *z, void *dst, size_t n)
{
    unsigned char scratch[4096];
    while (n > 0) {
        size_t chunk = n;
        if (!dst && chunk > sizeof scratch) chunk = sizeof scratch;
        if (chunk > UINT32_MAX) chunk = UINT32_MAX;
        z->next_out = dst ? (unsigned char *)dst : scratch;
        z->avail_out = (uInt)chunk;
        while (z->avail_out > 0) {
            int rc = inflate(z, Z_NO_FLUSH);
            if (rc == Z_STREAM_END && z->avail_out > 0) return false;
            if (rc != Z_OK && rc != Z_STREAM_END) return false;
            if (rc == Z_OK && z->avail_in == 0 && z->avail_out > 0) return false;
        }
        if (dst) dst = (unsigned char *)dst + chunk;
        n -= chunk;
    }
    return true;
}

/* Inflates n values of 4 or 8 bytes (double) into floats at out. */
static bool inflate_reals(z_stream *z, bool dbl, float *out, size_t n)
{
    if (!dbl) {
        if (!inflate_exact(z, out, n * sizeof(float))) return false;
        for (size_t i = 0; i < n; ++i) {
            unsigned char b[4];
            memcpy(b, &out[i], 4);
            uint32_t u = le32(b);
            memcpy(&out[i], &u, 4);
        }
        return true;
    }
    double buf[512];
    for (size_t i = 0; i < n;) {
        size_t m = n - i < 512 ? n - i : 512;
        if (!inflate_exact(z, buf, m * sizeof(double))) return false;
        for (size_t k = 0; k < m; ++k) {
            unsigned char b[8];
            memcpy(b, &buf[k], 8);
            uint64_t u = le64(b);
            double d;
            memcpy(&d, &u, 8);
            out[i + k] = (float)d;
        }
        i += m;
    }
    return true;
}

/* The offset of shape `index` in data[0, n), from the end-of-file table. */
static pn_status shape_offset(const char *path, const unsigned char *data, size_t n, uint16_t version,
                              uint32_t index, size_t *offset, errbuf *err)
{
    if (index == 0) {
        *offset = 0;
        return PN_OK;
    }
    if (n < 8) return pn_error(err, PN_ERROR_PARSE, "%s: serialized file too short for its shape table", path);
    uint32_t count = le32(data + n - 4);
    if (index >= count)
        return pn_error(err, PN_ERROR_PARSE, "%s: shape_index %u is out of range (the file holds %u shapes)", path,
                        index, count);
    size_t entry = version >= 4 ? 8 : 4;
    if ((uint64_t)count * entry > n - 4)
        return pn_error(err, PN_ERROR_PARSE, "%s: serialized shape table (%u shapes) larger than the file", path,
                        count);
    const unsigned char *e = data + n - 4 - (size_t)(count - index) * entry;
    uint64_t off = version >= 4 ? le64(e) : le32(e);
    if (off > n - 4)
        return pn_error(err, PN_ERROR_PARSE, "%s: shape %u's offset %llu lies beyond the file", path, index,
                        (unsigned long long)off);
    *offset = (size_t)off;
    return PN_OK;
}

pn_status mesh_read_serialized(const char *path, uint32_t shape_index, shape *out, bool *face_normals, errbuf *err)
{
    char *text = NULL;
    size_t n = 0;
    pn_status st = file_read_all(path, "mesh file", PN_MAX_MESH_FILE_BYTES, &text, &n, err);
    if (st != PN_OK) return st;
    const unsigned char *data = (const unsigned char *)text;
    float *pos = NULL, *nrm = NULL, *uv = NULL;
    uint32_t *faces = NULL;
    z_stream z;
    memset(&z, 0, sizeof z);
    bool z_open = false;
    size_t off = 0;
    if (n < 4 || le16(data) != SERIALIZED_MAGIC) {
        st = pn_error(err, PN_ERROR_PARSE, "%s: not a serialized mesh (no 0x041C header)", path);
        goto done;
    }
    uint16_t version = le16(data + 2);
    if (version != 3 && version != 4) {
        st = pn_error(err, version == 5 ? PN_ERROR_UNSUPPORTED : PN_ERROR_PARSE,
                      "%s: serialized version %u is not supported (versions 3 and 4 are read)", path, version);
        goto done;
    }
    if ((st = shape_offset(path, data, n, version, shape_index, &off, err)) != PN_OK) goto done;
    if (n - off < 4 || le16(data + off) != SERIALIZED_MAGIC || le16(data + off + 2) != version) {
        st = pn_error(err, PN_ERROR_PARSE, "%s: shape %u has no serialized header at offset %zu", path, shape_index,
                      off);
        goto done;
    }
    if (inflateInit(&z) != Z_OK) {
        st = pn_error(err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", path);
        goto done;
    }
    z_open = true;
    z.next_in = (unsigned char *)(uintptr_t)(data + off + 4);
    z.avail_in = (uInt)((n - off - 4) > UINT32_MAX ? UINT32_MAX : n - off - 4);
    unsigned char head[16];
    if (!inflate_exact(&z, head, 4)) goto corrupt;
    uint32_t flags = le32(head);
    if (version == 4) { /* the name, dropped */
        unsigned char c = 1;
        for (int k = 0; c != 0; ++k)
            if (k > 65536 || !inflate_exact(&z, &c, 1)) goto corrupt;
    }
    if (!inflate_exact(&z, head, 16)) goto corrupt;
    uint64_t nv = le64(head), nf = le64(head + 8);
    if (nv == 0 || nf == 0 || nv > UINT32_MAX - 2 || nf > UINT32_MAX / 3) {
        st = pn_error(err, PN_ERROR_PARSE, "%s: %llu vertices and %llu triangles are out of range", path,
                      (unsigned long long)nv, (unsigned long long)nf);
        goto done;
    }
    bool dbl = (flags & SER_DOUBLE) != 0;
    uint64_t per_vertex = 3u + ((flags & SER_NORMALS) ? 3u : 0u) + ((flags & SER_TEXCOORDS) ? 2u : 0u) +
                          ((flags & SER_COLORS) ? 3u : 0u);
    uint64_t need = nv * per_vertex * (dbl ? 8u : 4u) + nf * 12u;
    if (need / SER_MAX_RATIO > (uint64_t)(n - off)) {
        st = pn_error(err, PN_ERROR_PARSE, "%s: truncated: %llu vertices and %llu triangles cannot fit in %zu "
                      "compressed bytes", path, (unsigned long long)nv, (unsigned long long)nf, n - off);
        goto done;
    }
    pos = mem_malloc((size_t)nv * 3 * sizeof(float));
    if (flags & SER_NORMALS) nrm = mem_malloc((size_t)nv * 3 * sizeof(float));
    if (flags & SER_TEXCOORDS) uv = mem_malloc((size_t)nv * 2 * sizeof(float));
    faces = mem_malloc((size_t)nf * 3 * sizeof(uint32_t));
    if (!pos || !faces || ((flags & SER_NORMALS) && !nrm) || ((flags & SER_TEXCOORDS) && !uv)) {
        st = pn_error(err, PN_ERROR_OUT_OF_MEMORY, "%s: no memory for %llu vertices", path, (unsigned long long)nv);
        goto done;
    }
    if (!inflate_reals(&z, dbl, pos, (size_t)nv * 3) || (nrm && !inflate_reals(&z, dbl, nrm, (size_t)nv * 3)) ||
        (uv && !inflate_reals(&z, dbl, uv, (size_t)nv * 2)) ||
        ((flags & SER_COLORS) && !inflate_exact(&z, NULL, (size_t)nv * 3 * (dbl ? 8u : 4u))) ||
        !inflate_exact(&z, faces, (size_t)nf * 3 * sizeof(uint32_t)))
        goto corrupt;
    for (size_t i = 0; i < (size_t)nf * 3; ++i) {
        unsigned char b[4];
        memcpy(b, &faces[i], 4);
        faces[i] = le32(b);
    }
    if (face_normals) *face_normals = (flags & SER_FACE_NORMALS) != 0;
    mesh_take_arrays(out, (uint32_t)nv, pos, nrm, uv, faces, (size_t)nf * 3);
    pos = nrm = uv = NULL;
    faces = NULL;
    goto done;
corrupt:
    st = pn_error(err, PN_ERROR_PARSE, "%s: shape %u's compressed data is truncated or corrupt", path, shape_index);
done:
    if (z_open) inflateEnd(&z);
    mem_free(pos);
    mem_free(nrm);
    mem_free(uv);
    mem_free(faces);
    mem_free(text);
    return st;
}
