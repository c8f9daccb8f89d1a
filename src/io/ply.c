/* Stanford PLY reader (Turk's format as Mitsuba 3's PLY loader reads it):
 * ascii and binary bodies, any elements and properties, of which vertex
 * x/y/z, nx/ny/nz, u/v (s/t, texture_u/texture_v), the face index list and
 * the vertex attributes that Mitsuba names are kept, everything else is
 * skipped. Attributes, as Mitsuba groups them: r g b (or red green blue) is
 * vertex_color; a run of one or three consecutive properties PREFIX_c with
 * one-letter postfixes in one of the orders x y z, r g b, 0 1 2, 1 2 3 is
 * vertex_PREFIX (vertex_PREFIX_color for r g b); other runs, alpha and
 * properties without a postfix are skipped, as Mitsuba skips them (with a
 * warning there). Integer values are taken as they are (uchar colours
 * 0-255, as Mitsuba 3 takes them, warning that colours are expected in
 * [0, 1]); shape_attribute.integer says so, for the loader's warning. */
#include "io/mesh_io.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"

typedef enum ply_type {
    PLY_CHAR, PLY_UCHAR, PLY_SHORT, PLY_USHORT, PLY_INT, PLY_UINT, PLY_FLOAT, PLY_DOUBLE, PLY_TYPE_COUNT
} ply_type;

static const size_t ply_type_size[PLY_TYPE_COUNT] = {1, 1, 2, 2, 4, 4, 4, 8};
/* The range of each integer type, which an ASCII value must fit as a binary one does. */
static const double ply_type_min[PLY_TYPE_COUNT] = {-128.0, 0.0, -32768.0, 0.0, -2147483648.0, 0.0, 0.0, 0.0};
static const double ply_type_max[PLY_TYPE_COUNT] = {127.0, 255.0, 32767.0, 65535.0, 2147483647.0, 4294967295.0,
                                                    0.0, 0.0};
static const char *const ply_type_name[PLY_TYPE_COUNT] = {"char", "uchar", "short", "ushort", "int", "uint",
                                                          "float", "double"};

typedef enum ply_format { PLY_ASCII, PLY_BINARY_LE, PLY_BINARY_BE } ply_format;

/* What a property feeds in the output (vertex element / face element). */
typedef enum ply_role {
    ROLE_NONE, ROLE_X, ROLE_Y, ROLE_Z, ROLE_NX, ROLE_NY, ROLE_NZ, ROLE_U, ROLE_V, ROLE_INDICES, ROLE_ATTR
} ply_role;

typedef struct ply_prop {
    ply_type type;        /* value type (item type for lists) */
    ply_type count_type;  /* lists only */
    bool is_list;
    ply_role role;
    char name[64];        /* vertex properties: the name, for the attribute grouping */
    uint32_t attr, channel; /* ROLE_ATTR: which attribute (index into the mesh's list) and channel */
} ply_prop;

typedef enum elem_kind { ELEM_OTHER, ELEM_VERTEX, ELEM_FACE } elem_kind;

typedef struct ply_elem {
    char name[64];
    uint64_t count;
    elem_kind kind;
    ply_prop *props;
    uint32_t prop_count;
} ply_elem;

typedef struct ply_reader {
    const char *path;
    errbuf *err;
    const unsigned char *p, *end;
    ply_format format;
    bool swap;             /* binary body endianness differs from the host's */
    uint32_t line;         /* ascii bodies: current line for messages */
    ply_elem *elems;
    uint32_t elem_count;
} ply_reader;

static bool name_to_type(const char *s, ply_type *t)
{
    static const struct { const char *name; ply_type type; } names[] = {
        {"char", PLY_CHAR},     {"int8", PLY_CHAR},      {"uchar", PLY_UCHAR},    {"uint8", PLY_UCHAR},
        {"short", PLY_SHORT},   {"int16", PLY_SHORT},    {"ushort", PLY_USHORT},  {"uint16", PLY_USHORT},
        {"int", PLY_INT},       {"int32", PLY_INT},      {"uint", PLY_UINT},      {"uint32", PLY_UINT},
        {"float", PLY_FLOAT},   {"float32", PLY_FLOAT},  {"double", PLY_DOUBLE},  {"float64", PLY_DOUBLE},
    };
    for (size_t i = 0; i < sizeof names / sizeof names[0]; ++i)
        if (strcmp(s, names[i].name) == 0) {
            *t = names[i].type;
            return true;
        }
    return false;
}

static ply_role vertex_role(const char *s)
{
    static const struct { const char *name; ply_role role; } names[] = {
        {"x", ROLE_X}, {"y", ROLE_Y}, {"z", ROLE_Z}, {"nx", ROLE_NX}, {"ny", ROLE_NY}, {"nz", ROLE_NZ},
        {"u", ROLE_U}, {"v", ROLE_V}, {"s", ROLE_U}, {"t", ROLE_V},
        {"texture_u", ROLE_U}, {"texture_v", ROLE_V}, {"texture_s", ROLE_U}, {"texture_t", ROLE_V},
    };
    for (size_t i = 0; i < sizeof names / sizeof names[0]; ++i)
        if (strcmp(s, names[i].name) == 0) return names[i].role;
    return ROLE_NONE;
}

/* ---- header ------------------------------------------------------------ */
#define MAX_TOKENS 8

/* Splits a header line (copied into buf) into blank-separated tokens. */
static int split(char *buf, char **tok)
{
    int n = 0;
    char *q = buf;
    for (;;) {
        while (*q == ' ' || *q == '\t' || *q == '\r') ++q;
        if (!*q) break;
        if (n == MAX_TOKENS) return MAX_TOKENS + 1;
        tok[n++] = q;
        while (*q && *q != ' ' && *q != '\t' && *q != '\r') ++q;
        if (*q) *q++ = '\0';
    }
    return n;
}

static pn_status add_prop(ply_reader *r, ply_elem *e, ply_prop pr, uint32_t line)
{
    ply_prop *np = mem_realloc(e->props, (e->prop_count + 1) * sizeof *np);
    if (!np) return pn_error(r->err, PN_ERROR_OUT_OF_MEMORY, "%s:%u: out of memory", r->path, line);
    e->props = np;
    e->props[e->prop_count++] = pr;
    return PN_OK;
}

static pn_status parse_header(ply_reader *r, const char *text, size_t size, size_t *body)
{
    const char *cur = text, *end = text + size;
    uint32_t line = 0;
    bool have_format = false;
    char buf[1024];
    char *tok[MAX_TOKENS];
    for (;;) {
        if (cur >= end) return pn_error(r->err, PN_ERROR_PARSE, "%s: header has no end_header", r->path);
        const char *nl = memchr(cur, '\n', (size_t)(end - cur));
        size_t len = (size_t)((nl ? nl : end) - cur);
        ++line;
        if (len >= sizeof buf) return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: header line too long", r->path, line);
        memcpy(buf, cur, len);
        buf[len] = '\0';
        cur = nl ? nl + 1 : end;
        if (strlen(buf) != len) return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: NUL byte in header", r->path, line);
        int n = split(buf, tok);
        if (line == 1) {
            if (n != 1 || strcmp(tok[0], "ply") != 0)
                return pn_error(r->err, PN_ERROR_PARSE, "%s:1: not a PLY file (no 'ply' magic line)", r->path);
            continue;
        }
        if (n == 0) continue;
        if (strcmp(tok[0], "comment") == 0 || strcmp(tok[0], "obj_info") == 0) continue;
        if (n > MAX_TOKENS) return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: too many words", r->path, line);
        if (strcmp(tok[0], "format") == 0) {
            if (n != 3) return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: malformed format line", r->path, line);
            if (strcmp(tok[1], "ascii") == 0) r->format = PLY_ASCII;
            else if (strcmp(tok[1], "binary_little_endian") == 0) r->format = PLY_BINARY_LE;
            else if (strcmp(tok[1], "binary_big_endian") == 0) r->format = PLY_BINARY_BE;
            else return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: unknown format '%s'", r->path, line, tok[1]);
            if (strcmp(tok[2], "1.0") != 0)
                return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: unsupported version '%s'", r->path, line, tok[2]);
            have_format = true;
        } else if (strcmp(tok[0], "element") == 0) {
            if (n != 3) return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: malformed element line", r->path, line);
            char *e_end;
            unsigned long long count = strtoull(tok[2], &e_end, 10);
            if (*e_end || tok[2][0] == '-' || tok[2][0] == '+' || count > UINT32_MAX)
                return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: bad element count '%s'", r->path, line, tok[2]);
            ply_elem *ne = mem_realloc(r->elems, (r->elem_count + 1) * sizeof *ne);
            if (!ne) return pn_error(r->err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", r->path);
            r->elems = ne;
            ply_elem *e = &r->elems[r->elem_count++];
            memset(e, 0, sizeof *e);
            snprintf(e->name, sizeof e->name, "%s", tok[1]);
            e->count = count;
            e->kind = strcmp(tok[1], "vertex") == 0 ? ELEM_VERTEX : strcmp(tok[1], "face") == 0 ? ELEM_FACE : ELEM_OTHER;
            for (uint32_t i = 0; i + 1 < r->elem_count; ++i)
                if (e->kind != ELEM_OTHER && r->elems[i].kind == e->kind)
                    return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: second '%s' element", r->path, line, tok[1]);
        } else if (strcmp(tok[0], "property") == 0) {
            if (r->elem_count == 0)
                return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: property before any element", r->path, line);
            ply_elem *e = &r->elems[r->elem_count - 1];
            ply_prop pr;
            memset(&pr, 0, sizeof pr);
            const char *pname;
            if (n >= 2 && strcmp(tok[1], "list") == 0) {
                if (n != 5) return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: malformed list property", r->path, line);
                if (!name_to_type(tok[2], &pr.count_type) || !name_to_type(tok[3], &pr.type))
                    return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: unknown type in list property", r->path, line);
                if (pr.count_type == PLY_FLOAT || pr.count_type == PLY_DOUBLE)
                    return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: list count must be an integer type", r->path, line);
                pr.is_list = true;
                pname = tok[4];
            } else {
                if (n != 3) return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: malformed property", r->path, line);
                if (!name_to_type(tok[1], &pr.type))
                    return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: unknown type '%s'", r->path, line, tok[1]);
                pname = tok[2];
            }
            if (e->kind == ELEM_VERTEX && !pr.is_list) pr.role = vertex_role(pname);
            snprintf(pr.name, sizeof pr.name, "%s", pname);
            if (e->kind == ELEM_FACE && (strcmp(pname, "vertex_indices") == 0 || strcmp(pname, "vertex_index") == 0)) {
                if (!pr.is_list || pr.type == PLY_FLOAT || pr.type == PLY_DOUBLE)
                    return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: '%s' must be a list of integers", r->path,
                                    line, pname);
                pr.role = ROLE_INDICES;
            }
            for (uint32_t i = 0; i < e->prop_count; ++i)
                if (pr.role != ROLE_NONE && e->props[i].role == pr.role)
                    return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: duplicate property '%s'", r->path, line, pname);
            pn_status st = add_prop(r, e, pr, line);
            if (st != PN_OK) return st;
        } else if (strcmp(tok[0], "end_header") == 0) {
            if (!have_format) return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: no format line", r->path, line);
            *body = (size_t)(cur - text);
            r->line = line + 1;
            return PN_OK;
        } else {
            return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: unknown header keyword '%s'", r->path, line, tok[0]);
        }
    }
}

/* ---- body values ------------------------------------------------------- */
static pn_status truncated(ply_reader *r, const ply_elem *e, uint64_t i)
{
    return pn_error(r->err, PN_ERROR_PARSE, "%s: file truncated in element '%s' (item %llu of %llu)", r->path,
                    e->name, (unsigned long long)i, (unsigned long long)e->count);
}

/* Reads one value of type t as a double (exact for every PLY type). */
static pn_status read_value(ply_reader *r, ply_type t, const ply_elem *e, uint64_t i, double *out)
{
    if (r->format == PLY_ASCII) {
        while (r->p < r->end && (*r->p == ' ' || *r->p == '\t' || *r->p == '\r' || *r->p == '\n')) {
            if (*r->p == '\n') ++r->line;
            ++r->p;
        }
        if (r->p >= r->end) return truncated(r, e, i);
        char *q;
        double x = strtod((const char *)r->p, &q);
        const unsigned char *uq = (const unsigned char *)q;
        if (uq == r->p || (uq < r->end && *uq != ' ' && *uq != '\t' && *uq != '\r' && *uq != '\n') ||
            (t != PLY_FLOAT && t != PLY_DOUBLE && x != floor(x))) {
            int len = 0;
            while (r->p + len < r->end && len < 32 && r->p[len] > ' ') ++len;
            return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: malformed number '%.*s' in element '%s'", r->path,
                            r->line, len, (const char *)r->p, e->name);
        }
        if (t != PLY_FLOAT && t != PLY_DOUBLE && (x < ply_type_min[t] || x > ply_type_max[t])) {
            int len = 0;
            while (r->p + len < r->end && len < 32 && r->p[len] > ' ') ++len;
            return pn_error(r->err, PN_ERROR_PARSE, "%s:%u: '%.*s' in element '%s' is out of range for its type %s",
                            r->path, r->line, len, (const char *)r->p, e->name, ply_type_name[t]);
        }
        r->p = uq;
        *out = x;
        return PN_OK;
    }
    size_t n = ply_type_size[t];
    if ((size_t)(r->end - r->p) < n) return truncated(r, e, i);
    unsigned char b[8];
    for (size_t k = 0; k < n; ++k) b[k] = r->p[r->swap ? n - 1 - k : k];
    r->p += n;
    switch (t) {
    case PLY_CHAR: { int8_t v; memcpy(&v, b, 1); *out = v; break; }
    case PLY_UCHAR: { uint8_t v; memcpy(&v, b, 1); *out = v; break; }
    case PLY_SHORT: { int16_t v; memcpy(&v, b, 2); *out = v; break; }
    case PLY_USHORT: { uint16_t v; memcpy(&v, b, 2); *out = v; break; }
    case PLY_INT: { int32_t v; memcpy(&v, b, 4); *out = v; break; }
    case PLY_UINT: { uint32_t v; memcpy(&v, b, 4); *out = v; break; }
    case PLY_FLOAT: { float v; memcpy(&v, b, 4); *out = (double)v; break; }
    case PLY_DOUBLE: { memcpy(out, b, 8); break; }
    case PLY_TYPE_COUNT: *out = 0.0; break;
    }
    return PN_OK;
}

/* Skips a binary scalar without decoding it. */
static pn_status skip_value(ply_reader *r, ply_type t, const ply_elem *e, uint64_t i)
{
    if (r->format == PLY_ASCII) {
        double dummy;
        return read_value(r, t, e, i, &dummy);
    }
    if ((size_t)(r->end - r->p) < ply_type_size[t]) return truncated(r, e, i);
    r->p += ply_type_size[t];
    return PN_OK;
}

/* Smallest number of body bytes one item of e can take, to reject counts
 * that the file cannot hold before allocating for them. */
static uint64_t min_item_bytes(const ply_reader *r, const ply_elem *e)
{
    uint64_t s = 0;
    for (uint32_t k = 0; k < e->prop_count; ++k) {
        const ply_prop *pr = &e->props[k];
        if (r->format == PLY_ASCII) s += 2; /* a digit and a separator (the last one may lack it) */
        else s += ply_type_size[pr->is_list ? pr->count_type : pr->type];
    }
    return s;
}

typedef struct ply_mesh {
    uint32_t nv;
    float *pos, *nrm, *uv;
    shape_attribute *attrs;
    uint32_t attr_count;
    uint32_t *faces;
    size_t face_ints, face_cap;   /* 3 per triangle */
    uint32_t *poly;               /* scratch for one polygon */
    size_t poly_cap;
} ply_mesh;

/* Skips property pr of row i of element e (a list: its length, then its
 * items). */
static pn_status skip_prop(ply_reader *r, const ply_elem *e, const ply_prop *pr, uint64_t i)
{
    if (!pr->is_list) return skip_value(r, pr->type, e, i);
    double cnt;
    pn_status st = read_value(r, pr->count_type, e, i, &cnt);
    if (st != PN_OK) return st;
    if (cnt < 0.0) return pn_error(r->err, PN_ERROR_PARSE, "%s: negative list length in '%s'", r->path, e->name);
    for (uint64_t j = 0; j < (uint64_t)cnt && st == PN_OK; ++j) st = skip_value(r, pr->type, e, i);
    return st;
}

/* ---- vertex attributes ------------------------------------------------- */
static pn_status add_attribute(ply_reader *r, ply_mesh *m, const char *name, uint32_t channels, uint32_t *index)
{
    shape_attribute *na = mem_realloc(m->attrs, (m->attr_count + 1) * sizeof *na);
    if (!na) return pn_error(r->err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", r->path);
    m->attrs = na;
    shape_attribute *a = &m->attrs[m->attr_count];
    memset(a, 0, sizeof *a);
    a->name = mem_strdup(name);
    if (!a->name) return pn_error(r->err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", r->path);
    a->channels = channels;
    *index = m->attr_count++;
    return PN_OK;
}

static int find_prop(const ply_elem *e, const char *name)
{
    for (uint32_t k = 0; k < e->prop_count; ++k)
        if (!e->props[k].is_list && e->props[k].role == ROLE_NONE && strcmp(e->props[k].name, name) == 0) return (int)k;
    return -1;
}

static void mark(ply_elem *e, ply_mesh *m, int k, uint32_t attr, uint32_t channel)
{
    if (e->props[k].type != PLY_FLOAT && e->props[k].type != PLY_DOUBLE) m->attrs[attr].integer = true;
    e->props[k].role = ROLE_ATTR;
    e->props[k].attr = attr;
    e->props[k].channel = channel;
}

/* The postfix orders a run may follow (Mitsuba's). */
static const char *const postfix_orders[4] = {"xyzw", "rgba", "0123", "1234"};

/* Marks the vertex properties that form attributes and adds those to m
 * (their data is allocated by read_body). */
static pn_status group_attributes(ply_reader *r, ply_elem *e, ply_mesh *m)
{
    pn_status st;
    uint32_t ai;
    int c[3] = {find_prop(e, "r"), find_prop(e, "g"), find_prop(e, "b")};
    if (c[0] < 0 || c[1] < 0 || c[2] < 0) {
        c[0] = find_prop(e, "red");
        c[1] = find_prop(e, "green");
        c[2] = find_prop(e, "blue");
    }
    if (c[0] >= 0 && c[1] >= 0 && c[2] >= 0) {
        if ((st = add_attribute(r, m, "vertex_color", 3, &ai)) != PN_OK) return st;
        for (uint32_t k = 0; k < 3; ++k) mark(e, m, c[k], ai, k);
    }
    for (uint32_t k = 0; k < e->prop_count;) {
        const ply_prop *pr = &e->props[k];
        const char *us = strrchr(pr->name, '_');
        int order = -1;
        if (!pr->is_list && pr->role == ROLE_NONE && us && us[1] && !us[2] && us != pr->name)
            for (int o = 0; o < 4; ++o)
                if (us[1] == postfix_orders[o][0]) order = o;
        if (order < 0) {
            ++k;
            continue;
        }
        size_t plen = (size_t)(us - pr->name);
        uint32_t n = 1;
        while (k + n < e->prop_count && n < 4) {
            const ply_prop *q = &e->props[k + n];
            if (q->is_list || q->role != ROLE_NONE || strlen(q->name) != plen + 2 ||
                strncmp(q->name, pr->name, plen + 1) != 0 || q->name[plen + 1] != postfix_orders[order][n])
                break;
            ++n;
        }
        if (n == 1 || n == 3) {
            char name[96];
            snprintf(name, sizeof name, "vertex_%.*s%s", (int)plen, pr->name, order == 1 ? "_color" : "");
            if ((st = add_attribute(r, m, name, n, &ai)) != PN_OK) return st;
            for (uint32_t j = 0; j < n; ++j) mark(e, m, (int)(k + j), ai, j);
        }
        k += n;
    }
    return PN_OK;
}

static pn_status read_vertices(ply_reader *r, const ply_elem *e, ply_mesh *m)
{
    double v[ROLE_ATTR + 1];
    for (uint64_t i = 0; i < e->count; ++i) {
        for (uint32_t k = 0; k < e->prop_count; ++k) {
            const ply_prop *pr = &e->props[k];
            pn_status st;
            if (pr->role == ROLE_ATTR) {
                double x;
                if ((st = read_value(r, pr->type, e, i, &x)) != PN_OK) return st;
                shape_attribute *a = &m->attrs[pr->attr];
                a->data[(size_t)a->channels * i + pr->channel] = (float)x;
                continue;
            }
            st = pr->is_list || pr->role == ROLE_NONE ? skip_prop(r, e, pr, i)
                                                      : read_value(r, pr->type, e, i, &v[pr->role]);
            if (st != PN_OK) return st;
        }
        for (int c = 0; c < 3; ++c) {
            float x = (float)v[ROLE_X + c];
            if (!isfinite(x))
                return pn_error(r->err, PN_ERROR_PARSE, "%s: vertex %llu has a non-finite coordinate", r->path,
                                (unsigned long long)i);
            m->pos[3 * i + (uint64_t)c] = x;
            if (m->nrm) m->nrm[3 * i + (uint64_t)c] = (float)v[ROLE_NX + c];
        }
        if (m->uv) {
            m->uv[2 * i] = (float)v[ROLE_U];
            m->uv[2 * i + 1] = (float)v[ROLE_V];
        }
    }
    return PN_OK;
}

static bool grow_u32(uint32_t **a, size_t *cap, size_t need)
{
    if (need <= *cap) return true;
    size_t nc = *cap ? *cap : 1024;
    while (nc < need) {
        if (nc > SIZE_MAX / 8) return false;
        nc *= 2;
    }
    uint32_t *p = mem_realloc(*a, nc * sizeof *p);
    if (!p) return false;
    *a = p;
    *cap = nc;
    return true;
}

static pn_status read_faces(ply_reader *r, const ply_elem *e, ply_mesh *m)
{
    for (uint64_t i = 0; i < e->count; ++i) {
        for (uint32_t k = 0; k < e->prop_count; ++k) {
            const ply_prop *pr = &e->props[k];
            pn_status st = PN_OK;
            if (!pr->is_list) {
                st = skip_value(r, pr->type, e, i);
                if (st != PN_OK) return st;
                continue;
            }
            double cnt;
            st = read_value(r, pr->count_type, e, i, &cnt);
            if (st != PN_OK) return st;
            if (cnt < 0.0) return pn_error(r->err, PN_ERROR_PARSE, "%s: negative list length in face %llu", r->path, (unsigned long long)i);
            uint64_t nc = (uint64_t)cnt;
            if (pr->role != ROLE_INDICES) {
                for (uint64_t j = 0; j < nc && st == PN_OK; ++j) st = skip_value(r, pr->type, e, i);
                if (st != PN_OK) return st;
                continue;
            }
            if (nc < 3)
                return pn_error(r->err, PN_ERROR_PARSE, "%s: face %llu has %llu vertices (at least 3 needed)",
                                r->path, (unsigned long long)i, (unsigned long long)nc);
            /* a list longer than the rest of the file can hold (a value takes its size in binary, a digit and a
             * separator in ASCII) is truncation, caught before allocating for it */
            if (nc > (uint64_t)(r->end - r->p) / (r->format == PLY_ASCII ? 1 : ply_type_size[pr->type]))
                return truncated(r, e, i);
            if (!grow_u32(&m->poly, &m->poly_cap, (size_t)nc) ||
                !grow_u32(&m->faces, &m->face_cap, m->face_ints + 3 * (size_t)(nc - 2)))
                return pn_error(r->err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", r->path);
            for (uint64_t j = 0; j < nc; ++j) {
                double x;
                st = read_value(r, pr->type, e, i, &x);
                if (st != PN_OK) return st;
                /* range against the vertex count is checked once all elements are read */
                if (x < 0.0 || x >= (double)UINT32_MAX)
                    return pn_error(r->err, PN_ERROR_PARSE, "%s: face %llu has vertex index %.0f out of range",
                                    r->path, (unsigned long long)i, x);
                m->poly[j] = (uint32_t)x;
            }
            for (uint64_t j = 1; j + 1 < nc; ++j) {
                m->faces[m->face_ints++] = m->poly[0];
                m->faces[m->face_ints++] = m->poly[j];
                m->faces[m->face_ints++] = m->poly[j + 1];
            }
            if (m->face_ints / 3 > UINT32_MAX)
                return pn_error(r->err, PN_ERROR_PARSE, "%s: too many faces", r->path);
        }
    }
    return PN_OK;
}

static pn_status skip_element(ply_reader *r, const ply_elem *e)
{
    for (uint64_t i = 0; i < e->count; ++i)
        for (uint32_t k = 0; k < e->prop_count; ++k) {
            pn_status st = skip_prop(r, e, &e->props[k], i);
            if (st != PN_OK) return st;
        }
    return PN_OK;
}

static pn_status read_body(ply_reader *r, ply_mesh *m)
{
    const ply_elem *ve = NULL, *fe = NULL;
    for (uint32_t i = 0; i < r->elem_count; ++i) {
        if (r->elems[i].kind == ELEM_VERTEX) ve = &r->elems[i];
        if (r->elems[i].kind == ELEM_FACE) fe = &r->elems[i];
    }
    if (!ve) return pn_error(r->err, PN_ERROR_PARSE, "%s: no 'vertex' element", r->path);
    if (!fe) return pn_error(r->err, PN_ERROR_PARSE, "%s: no 'face' element", r->path);
    bool has[ROLE_ATTR + 1] = {false};
    for (uint32_t k = 0; k < ve->prop_count; ++k) has[ve->props[k].role] = true;
    if (!has[ROLE_X] || !has[ROLE_Y] || !has[ROLE_Z])
        return pn_error(r->err, PN_ERROR_PARSE, "%s: vertex element lacks x, y or z", r->path);
    bool fidx = false;
    for (uint32_t k = 0; k < fe->prop_count; ++k) fidx |= fe->props[k].role == ROLE_INDICES;
    if (!fidx) return pn_error(r->err, PN_ERROR_PARSE, "%s: face element has no vertex_indices list", r->path);

    /* counts the rest of the file cannot hold are truncation, caught before allocating */
    uint64_t need = 0, avail = (uint64_t)(r->end - r->p);
    for (uint32_t i = 0; i < r->elem_count; ++i) {
        uint64_t b = min_item_bytes(r, &r->elems[i]);
        if (b && r->elems[i].count > (avail + 1) / b + 1) return truncated(r, &r->elems[i], 0);
        need += b * r->elems[i].count;
        if (need > avail + 1) return truncated(r, &r->elems[i], 0);
    }

    m->nv = (uint32_t)ve->count;
    size_t nv = m->nv;
    m->pos = mem_malloc(3 * nv * sizeof(float) + 1);
    if (has[ROLE_NX] && has[ROLE_NY] && has[ROLE_NZ]) m->nrm = mem_malloc(3 * nv * sizeof(float) + 1);
    if (has[ROLE_U] && has[ROLE_V]) m->uv = mem_malloc(2 * nv * sizeof(float) + 1);
    if (!m->pos || (has[ROLE_NX] && has[ROLE_NY] && has[ROLE_NZ] && !m->nrm) || (has[ROLE_U] && has[ROLE_V] && !m->uv))
        return pn_error(r->err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", r->path);

    pn_status gst = group_attributes(r, &r->elems[ve - r->elems], m);
    if (gst != PN_OK) return gst;
    for (uint32_t k = 0; k < m->attr_count; ++k) {
        m->attrs[k].data = mem_malloc((size_t)m->attrs[k].channels * nv * sizeof(float) + 1);
        if (!m->attrs[k].data) return pn_error(r->err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", r->path);
    }
    for (uint32_t i = 0; i < r->elem_count; ++i) {
        const ply_elem *e = &r->elems[i];
        pn_status st;
        switch (e->kind) {
        case ELEM_VERTEX: st = read_vertices(r, e, m); break;
        case ELEM_FACE: st = read_faces(r, e, m); break;
        case ELEM_OTHER: st = skip_element(r, e); break;
        }
        if (st != PN_OK) return st;
    }
    if (m->face_ints == 0) return pn_error(r->err, PN_ERROR_PARSE, "%s: no faces", r->path);
    for (size_t k = 0; k < m->face_ints; ++k)
        if (m->faces[k] >= m->nv)
            return pn_error(r->err, PN_ERROR_PARSE, "%s: face %zu has vertex index %u out of range (%u vertices)",
                            r->path, k / 3, m->faces[k], m->nv);
    return PN_OK;
}

/* The PLY parser (mesh_parser). */
static pn_status parse_ply(const char *path, const char *text, size_t size, shape *out, errbuf *err)
{
    ply_reader r;
    memset(&r, 0, sizeof r);
    r.path = path;
    r.err = err;
    size_t body = 0;
    ply_mesh m;
    memset(&m, 0, sizeof m);
    pn_status st = parse_header(&r, text, size, &body);
    if (st == PN_OK) {
        uint16_t one = 1;
        unsigned char lo;
        memcpy(&lo, &one, 1);
        bool host_le = lo == 1;
        r.swap = (r.format == PLY_BINARY_LE && !host_le) || (r.format == PLY_BINARY_BE && host_le);
        r.p = (const unsigned char *)text + body;
        r.end = (const unsigned char *)text + size;
        st = read_body(&r, &m);
    }
    for (uint32_t i = 0; i < r.elem_count; ++i) mem_free(r.elems[i].props);
    mem_free(r.elems);
    mem_free(m.poly);
    if (st != PN_OK) {
        mem_free(m.pos);
        mem_free(m.nrm);
        mem_free(m.uv);
        mem_free(m.faces);
        for (uint32_t k = 0; k < m.attr_count; ++k) {
            mem_free(m.attrs[k].name);
            mem_free(m.attrs[k].data);
        }
        mem_free(m.attrs);
        return st;
    }
    mesh_take_arrays(out, m.nv, m.pos, m.nrm, m.uv, m.faces, m.face_ints);
    out->attributes = m.attrs;
    out->attribute_count = m.attr_count;
    return PN_OK;
}

pn_status mesh_read_ply(const char *path, shape *out, errbuf *err)
{
    return mesh_read_file(path, parse_ply, out, err);
}
