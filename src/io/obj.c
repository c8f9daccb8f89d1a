/* Wavefront OBJ reader. Like Mitsuba 3's OBJ loader it makes one output
 * vertex per distinct (v, vt, vn) index triple, so UV seams and hard edges
 * duplicate positions; unlike it, texture v is left as in the file (the XML
 * loader applies flip_tex_coords with mesh_flip_texcoords). */
#include "io/mesh_io.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/file.h"

#define NO_INDEX UINT32_MAX

pn_status mesh_read_file(const char *path, mesh_parser parse, shape *out, errbuf *err)
{
    char *text;
    size_t size;
    pn_status st = file_read_all(path, "mesh file", PN_MAX_MESH_FILE_BYTES, &text, &size, err);
    if (st != PN_OK) return st;
    st = parse(path, text, size, out, err);
    mem_free(text);
    return st;
}

void mesh_take_arrays(shape *out, uint32_t nv, float *pos, float *nrm, float *uv, uint32_t *faces, size_t face_ints)
{
    uint32_t *trimmed = mem_realloc(faces, face_ints * sizeof(uint32_t));
    out->kind = SHAPE_MESH;
    out->vertex_count = nv;
    out->face_count = (uint32_t)(face_ints / 3);
    out->positions = pos;
    out->normals = nrm;
    out->texcoords = uv;
    out->faces = trimmed ? trimmed : faces;
}

/* ---- growable arrays --------------------------------------------------- */
/* Makes room for `extra` more elements of `elem` bytes beyond *count. */
static bool reserve(void **data, size_t *cap, size_t count, size_t extra, size_t elem)
{
    if (count + extra <= *cap) return true;
    size_t nc = *cap ? *cap : 256;
    while (nc < count + extra) {
        if (nc > SIZE_MAX / 2 / elem) return false;
        nc *= 2;
    }
    void *p = mem_realloc(*data, nc * elem);
    if (!p) return false;
    *data = p;
    *cap = nc;
    return true;
}

typedef struct farray { float *data; size_t count, cap; } farray;
typedef struct uarray { uint32_t *data; size_t count, cap; } uarray;

/* ---- (v, vt, vn) -> output vertex map ---------------------------------- */
/* Open addressing with linear probing; slots hold output vertex ids whose
 * keys live in `keys` (3 per vertex), so a key is stored once. */
typedef struct vmap {
    uint32_t *slots;   /* NO_INDEX = empty */
    size_t mask;       /* slot count - 1 (a power of two) */
    uarray keys;       /* 3 * vertex count */
} vmap;

static size_t key_hash(uint32_t p, uint32_t t, uint32_t n)
{
    uint64_t h = (uint64_t)p * 0x9E3779B97F4A7C15ull;
    h ^= ((uint64_t)t + 0x632BE59BD9B4E019ull) * 0xC2B2AE3D27D4EB4Full;
    h ^= ((uint64_t)n + 0x165667B19E3779F9ull) * 0x85EBCA77C2B2AE63ull;
    h ^= h >> 29;
    h *= 0xBF58476D1CE4E5B9ull;
    h ^= h >> 32;
    return (size_t)h;
}

static bool vmap_rehash(vmap *m, size_t slot_count)
{
    uint32_t *s = mem_malloc(slot_count * sizeof *s);
    if (!s) return false;
    memset(s, 0xff, slot_count * sizeof *s);
    size_t mask = slot_count - 1;
    size_t nv = m->keys.count / 3;
    for (size_t v = 0; v < nv; ++v) {
        const uint32_t *k = m->keys.data + 3 * v;
        size_t i = key_hash(k[0], k[1], k[2]) & mask;
        while (s[i] != NO_INDEX) i = (i + 1) & mask;
        s[i] = (uint32_t)v;
    }
    mem_free(m->slots);
    m->slots = s;
    m->mask = mask;
    return true;
}

/* Finds or adds the triple; returns false on allocation failure or overflow. */
static bool vmap_get(vmap *m, uint32_t p, uint32_t t, uint32_t n, uint32_t *out)
{
    size_t nv = m->keys.count / 3;
    /* keep the load factor under 1/2 so probes stay short */
    if (2 * (nv + 1) > m->mask + 1 && !vmap_rehash(m, 2 * (m->mask + 1))) return false;
    size_t i = key_hash(p, t, n) & m->mask;
    for (;;) {
        uint32_t v = m->slots[i];
        if (v == NO_INDEX) break;
        const uint32_t *k = m->keys.data + 3 * (size_t)v;
        if (k[0] == p && k[1] == t && k[2] == n) {
            *out = v;
            return true;
        }
        i = (i + 1) & m->mask;
    }
    if (nv >= (size_t)UINT32_MAX - 1) return false;
    if (!reserve((void **)&m->keys.data, &m->keys.cap, m->keys.count, 3, sizeof(uint32_t))) return false;
    m->keys.data[m->keys.count++] = p;
    m->keys.data[m->keys.count++] = t;
    m->keys.data[m->keys.count++] = n;
    m->slots[i] = (uint32_t)nv;
    *out = (uint32_t)nv;
    return true;
}

/* ---- the parser -------------------------------------------------------- */
typedef struct obj_parser {
    const char *path;
    const char *p;        /* cursor inside the current line */
    const char *eol;      /* end of the current line ('\n' or the final NUL) */
    uint32_t line;
    errbuf *err;
    farray v, vt, vn;     /* 3, 2, 3 floats per entry */
    uarray faces;         /* output vertex ids, 3 per triangle */
    vmap map;
    int has_vt, has_vn;   /* -1 until the first face corner decides */
    uarray corners;       /* scratch: one polygon's output vertex ids */
} obj_parser;

static bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

static void skip_blanks(obj_parser *ps)
{
    while (ps->p < ps->eol && is_blank(*ps->p)) ++ps->p;
}

/* End of the line's content: its end or a '#' comment after a blank. */
static bool at_eol(obj_parser *ps)
{
    skip_blanks(ps);
    return ps->p >= ps->eol || *ps->p == '#';
}

/* The current token, for messages: at most 32 characters. */
static int token_len(const obj_parser *ps)
{
    const char *q = ps->p;
    while (q < ps->eol && !is_blank(*q) && q - ps->p < 32) ++q;
    return (int)(q - ps->p);
}

static pn_status parse_error(obj_parser *ps, const char *what)
{
    return pn_error(ps->err, PN_ERROR_PARSE, "%s:%u: %s '%.*s'", ps->path, ps->line, what,
                    token_len(ps), ps->p);
}

/* Parses one finite float; the number must end at a blank or the line end. */
static pn_status parse_float(obj_parser *ps, float *out)
{
    skip_blanks(ps);
    if (ps->p >= ps->eol) return pn_error(ps->err, PN_ERROR_PARSE, "%s:%u: missing number", ps->path, ps->line);
    char *end;
    float x = strtof(ps->p, &end);
    if (end == ps->p || (end < ps->eol && !is_blank(*end))) return parse_error(ps, "malformed number");
    if (!isfinite(x)) return parse_error(ps, "non-finite number");
    ps->p = end;
    *out = x;
    return PN_OK;
}

/* Reads `min`..`max` floats into out (unread ones untouched); the rest of
 * the line must be empty. */
static pn_status parse_floats(obj_parser *ps, float *out, int min, int max, int *got)
{
    int n = 0;
    while (!at_eol(ps)) {
        if (n == max)
            return pn_error(ps->err, PN_ERROR_PARSE, "%s:%u: more than %d numbers", ps->path, ps->line, max);
        pn_status st = parse_float(ps, &out[n]);
        if (st != PN_OK) return st;
        ++n;
    }
    if (n < min)
        return pn_error(ps->err, PN_ERROR_PARSE, "%s:%u: expected at least %d numbers, got %d", ps->path,
                        ps->line, min, n);
    if (got) *got = n;
    return PN_OK;
}

static pn_status push_floats(obj_parser *ps, farray *a, const float *x, size_t n)
{
    if (!reserve((void **)&a->data, &a->cap, a->count, n, sizeof(float)))
        return pn_error(ps->err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", ps->path);
    memcpy(a->data + a->count, x, n * sizeof(float));
    a->count += n;
    return PN_OK;
}

/* One OBJ index (1-based, or negative = relative to the `count` entries read
 * so far) -> 0-based index. */
static pn_status parse_index(obj_parser *ps, size_t count, const char *kind, uint32_t *out)
{
    const char *q = ps->p;
    bool neg = false;
    if (q < ps->eol && (*q == '-' || *q == '+')) neg = *q++ == '-';
    if (q >= ps->eol || *q < '0' || *q > '9') return parse_error(ps, "malformed face index in");
    int64_t v = 0;
    while (q < ps->eol && *q >= '0' && *q <= '9') {
        v = v * 10 + (*q++ - '0');
        if (v > (int64_t)UINT32_MAX) return parse_error(ps, "face index out of range in");
    }
    int64_t idx = neg ? (int64_t)count - v : v - 1;
    if (v == 0 || idx < 0 || idx >= (int64_t)count)
        return pn_error(ps->err, PN_ERROR_PARSE, "%s:%u: %s index %s%lld out of range (%zu defined so far)",
                        ps->path, ps->line, kind, neg ? "-" : "", (long long)v, count);
    ps->p = q;
    *out = (uint32_t)idx;
    return PN_OK;
}

/* One face corner: v, v/vt, v//vn or v/vt/vn. */
static pn_status parse_corner(obj_parser *ps, uint32_t *vid)
{
    const char *start = ps->p;
    uint32_t p, t = NO_INDEX, n = NO_INDEX;
    pn_status st = parse_index(ps, ps->v.count / 3, "vertex", &p);
    if (st != PN_OK) return st;
    if (ps->p < ps->eol && *ps->p == '/') {
        ++ps->p;
        if (ps->p < ps->eol && *ps->p != '/') {
            st = parse_index(ps, ps->vt.count / 2, "texture coordinate", &t);
            if (st != PN_OK) return st;
        }
        if (ps->p < ps->eol && *ps->p == '/') {
            ++ps->p;
            st = parse_index(ps, ps->vn.count / 3, "normal", &n);
            if (st != PN_OK) return st;
        }
    }
    if (ps->p < ps->eol && !is_blank(*ps->p)) {
        ps->p = start;
        return parse_error(ps, "malformed face corner");
    }
    /* All corners must agree on having vt and vn (one vertex layout per
     * mesh): a mix is an error, not zero-filled, as in Mitsuba. */
    int ht = t != NO_INDEX, hn = n != NO_INDEX;
    if (ps->has_vt < 0) {
        ps->has_vt = ht;
        ps->has_vn = hn;
    } else if (ps->has_vt != ht || ps->has_vn != hn) {
        ps->p = start;
        return parse_error(ps, ps->has_vt != ht
                                   ? "faces mix corners with and without texture coordinates at"
                                   : "faces mix corners with and without normals at");
    }
    if (!vmap_get(&ps->map, p, t, n, vid))
        return pn_error(ps->err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", ps->path);
    return PN_OK;
}

/* f c0 c1 ... : fan-triangulated as (c0, ci, ci+1). */
static pn_status parse_face(obj_parser *ps)
{
    ps->corners.count = 0;
    while (!at_eol(ps)) {
        uint32_t vid = 0;
        pn_status st = parse_corner(ps, &vid);
        if (st != PN_OK) return st;
        if (!reserve((void **)&ps->corners.data, &ps->corners.cap, ps->corners.count, 1, sizeof(uint32_t)))
            return pn_error(ps->err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", ps->path);
        ps->corners.data[ps->corners.count++] = vid;
    }
    size_t nc = ps->corners.count;
    if (nc < 3)
        return pn_error(ps->err, PN_ERROR_PARSE, "%s:%u: face with %zu vertices (at least 3 needed)", ps->path,
                        ps->line, nc);
    if (!reserve((void **)&ps->faces.data, &ps->faces.cap, ps->faces.count, 3 * (nc - 2), sizeof(uint32_t)))
        return pn_error(ps->err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", ps->path);
    for (size_t i = 1; i + 1 < nc; ++i) {
        ps->faces.data[ps->faces.count++] = ps->corners.data[0];
        ps->faces.data[ps->faces.count++] = ps->corners.data[i];
        ps->faces.data[ps->faces.count++] = ps->corners.data[i + 1];
    }
    if (ps->faces.count / 3 > (size_t)UINT32_MAX)
        return pn_error(ps->err, PN_ERROR_PARSE, "%s:%u: too many faces", ps->path, ps->line);
    return PN_OK;
}

static bool keyword_is(const char *kw, size_t len, const char *s)
{
    return strlen(s) == len && memcmp(kw, s, len) == 0;
}

static pn_status parse_line(obj_parser *ps)
{
    if (at_eol(ps) || *ps->p == '#') return PN_OK;
    const char *kw = ps->p;
    while (ps->p < ps->eol && !is_blank(*ps->p)) ++ps->p;
    size_t len = (size_t)(ps->p - kw);
    float x[7];
    pn_status st;
    if (keyword_is(kw, len, "v")) {
        /* x y z, then an optional w or the r g b some exporters append: ignored */
        st = parse_floats(ps, x, 3, 7, NULL);
        return st != PN_OK ? st : push_floats(ps, &ps->v, x, 3);
    }
    if (keyword_is(kw, len, "vt")) {
        int n = 0;
        x[1] = 0.0f; /* the OBJ spec's default for a missing v */
        st = parse_floats(ps, x, 1, 3, &n);
        return st != PN_OK ? st : push_floats(ps, &ps->vt, x, 2);
    }
    if (keyword_is(kw, len, "vn")) {
        st = parse_floats(ps, x, 3, 3, NULL);
        return st != PN_OK ? st : push_floats(ps, &ps->vn, x, 3);
    }
    if (keyword_is(kw, len, "f")) return parse_face(ps);
    /* Grouping, smoothing, materials, and the non-surface elements (points,
     * lines, parameter-space vertices) carry no triangle geometry. */
    if (keyword_is(kw, len, "o") || keyword_is(kw, len, "g") || keyword_is(kw, len, "s") ||
        keyword_is(kw, len, "usemtl") || keyword_is(kw, len, "mtllib") || keyword_is(kw, len, "l") ||
        keyword_is(kw, len, "p") || keyword_is(kw, len, "vp"))
        return PN_OK;
    ps->p = kw;
    return parse_error(ps, "unknown keyword");
}

static void parser_free(obj_parser *ps)
{
    mem_free(ps->v.data);
    mem_free(ps->vt.data);
    mem_free(ps->vn.data);
    mem_free(ps->faces.data);
    mem_free(ps->map.slots);
    mem_free(ps->map.keys.data);
    mem_free(ps->corners.data);
}

/* The OBJ parser (mesh_parser). */
static pn_status parse_obj(const char *path, const char *text, size_t size, shape *out, errbuf *err)
{
    obj_parser ps;
    memset(&ps, 0, sizeof ps);
    ps.path = path;
    ps.err = err;
    ps.has_vt = ps.has_vn = -1;
    if (!vmap_rehash(&ps.map, 1024)) return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", path);
    pn_status st = PN_OK;
    const char *end = text + size;
    const char *cur = text;
    while (cur < end && st == PN_OK) {
        const char *nl = memchr(cur, '\n', (size_t)(end - cur));
        ps.eol = nl ? nl : end;
        ps.p = cur;
        ++ps.line;
        if (memchr(cur, '\0', (size_t)(ps.eol - cur)))
            st = pn_error(err, PN_ERROR_PARSE, "%s:%u: NUL byte in text", path, ps.line);
        else
            st = parse_line(&ps);
        cur = ps.eol + 1;
    }
    if (st == PN_OK && ps.faces.count == 0) st = pn_error(err, PN_ERROR_PARSE, "%s: no faces", path);
    if (st != PN_OK) {
        parser_free(&ps);
        return st;
    }

    size_t nv = ps.map.keys.count / 3;
    float *pos = mem_malloc(3 * nv * sizeof(float));
    float *uv = ps.has_vt == 1 ? mem_malloc(2 * nv * sizeof(float)) : NULL;
    float *nrm = ps.has_vn == 1 ? mem_malloc(3 * nv * sizeof(float)) : NULL;
    if (!pos || (ps.has_vt == 1 && !uv) || (ps.has_vn == 1 && !nrm)) {
        mem_free(pos);
        mem_free(uv);
        mem_free(nrm);
        parser_free(&ps);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", path);
    }
    for (size_t i = 0; i < nv; ++i) {
        const uint32_t *k = ps.map.keys.data + 3 * i;
        memcpy(pos + 3 * i, ps.v.data + 3 * (size_t)k[0], 3 * sizeof(float));
        if (uv) memcpy(uv + 2 * i, ps.vt.data + 2 * (size_t)k[1], 2 * sizeof(float));
        if (nrm) memcpy(nrm + 3 * i, ps.vn.data + 3 * (size_t)k[2], 3 * sizeof(float));
    }
    mesh_take_arrays(out, (uint32_t)nv, pos, nrm, uv, ps.faces.data, ps.faces.count);
    ps.faces.data = NULL;
    parser_free(&ps);
    return PN_OK;
}

pn_status mesh_read_obj(const char *path, shape *out, errbuf *err)
{
    return mesh_read_file(path, parse_obj, out, err);
}
