/* The loader's property machinery (io/loader_internal.h): messages, strict
 * number parsing, ids, the property list of an object element and its typed
 * getters. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "core/alloc.h"
#include "io/cie.h"
#include "io/loader_internal.h"

#define LD_CAT_NAME(e, s) s,
const char *const ld_cat_names[CAT_COUNT] = {LD_OBJ_CATEGORIES(LD_CAT_NAME)};

/* Tags of Mitsuba 3 that are valid there but outside penumbra's subset. */
static const char *const unsupported_tags[] = {"alias", "medium", "phase", "volume", "tensor"};

bool ld_str_ieq(const char *a, const char *b)
{
    for (; *a && *b; ++a, ++b) {
        char x = *a >= 'A' && *a <= 'Z' ? (char)(*a - 'A' + 'a') : *a;
        char y = *b >= 'A' && *b <= 'Z' ? (char)(*b - 'A' + 'a') : *b;
        if (x != y) return false;
    }
    return *a == *b;
}

void ld_list_add(char *buf, size_t size, const char *item)
{
    size_t len = strlen(buf);
    if (len + 1 >= size) return;
    snprintf(buf + len, size - len, "%s%s", len ? ", " : "", item);
}

#if defined(__GNUC__)
__attribute__((format(printf, 4, 5)))
#endif
pn_status ld_fail(loader *ld, const xml_node *n, pn_status st, const char *fmt, ...)
{
    char msg[1536];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return pn_error(ld->err, st, "%s:%u:%u: %s", n->file ? n->file : ld->file, n->line, n->column, msg);
}

/* Puts the element's position and `what` in front of a message that a mesh
 * or image reader left in the error buffer. */
pn_status ld_rewrap(loader *ld, const xml_node *n, pn_status st, const char *what)
{
    char inner[sizeof ld->err->msg];
    memcpy(inner, ld->err->msg, sizeof inner);
    inner[sizeof inner - 1] = '\0';
    return pn_error(ld->err, st, "%s:%u:%u: %s: %s", n->file ? n->file : ld->file, n->line, n->column, what, inner);
}

pn_status ld_warn(loader *ld, const xml_node *n, const char *fmt, ...)
{
    char msg[1536];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    const char *file = n->file ? n->file : ld->file;
    if (ld->strict || !ld->warnings)
        return pn_error(ld->err, PN_ERROR_SCENE, "%s:%u:%u: %s (an error in strict loading)", file, n->line,
                        n->column, msg);
    char full[2048];
    snprintf(full, sizeof full, "%s:%u:%u: %s; ignored", file, n->line, n->column, msg);
    return warnings_add(ld->warnings, full) ? PN_OK : ld_oom(ld, n);
}

pn_status ld_oom(loader *ld, const xml_node *n)
{
    return ld_fail(ld, n, PN_ERROR_OUT_OF_MEMORY, "out of memory");
}

/* Checks that every attribute of n is in `allowed` (NULL-terminated). */
pn_status ld_check_attrs(loader *ld, const xml_node *n, const char *const *allowed)
{
    for (uint32_t i = 0; i < n->attr_count; ++i) {
        bool ok = false;
        for (const char *const *a = allowed; *a; ++a) ok = ok || strcmp(*a, n->attrs[i].name) == 0;
        if (!ok)
            return ld_fail(ld, n, PN_ERROR_SCENE, "unexpected attribute '%s' on <%s>", n->attrs[i].name,
                           n->tag);
    }
    return PN_OK;
}

pn_status ld_need_attr(loader *ld, const xml_node *n, const char *name, const char **out)
{
    *out = xml_attr_get(n, name);
    if (!*out) return ld_fail(ld, n, PN_ERROR_SCENE, "<%s> needs a '%s' attribute", n->tag, name);
    return PN_OK;
}

pn_status ld_no_children(loader *ld, const xml_node *n)
{
    if (n->child_count)
        return ld_fail(ld, n->children[0], PN_ERROR_SCENE, "<%s> cannot contain <%s>", n->tag,
                       n->children[0]->tag);
    return PN_OK;
}

/* "<point name=\"center\">" or "<translate>", for messages. */
static const char *elem_desc(const xml_node *n, char *buf, size_t size)
{
    const char *name = xml_attr_get(n, "name");
    if (name) snprintf(buf, size, "<%s name=\"%s\">", n->tag, name);
    else snprintf(buf, size, "<%s>", n->tag);
    return buf;
}

/* ---- strict number parsing ---------------------------------------------- */
/* One token: only digits, sign, '.', exponent; consumed whole; finite and
 * representable as a float. Rejects "nan", "inf", hex floats, "1.2.3". */
static bool parse_number_token(const char *s, size_t n, double *out)
{
    char buf[80];
    if (n == 0 || n >= sizeof buf) return false;
    for (size_t i = 0; i < n; ++i) {
        char c = s[i];
        if (!((c >= '0' && c <= '9') || c == '.' || c == '-' || c == '+' || c == 'e' || c == 'E'))
            return false;
    }
    memcpy(buf, s, n);
    buf[n] = '\0';
    char *end = NULL;
    double v = strtod(buf, &end);
    if (end != buf + n || !isfinite(v) || fabs(v) > (double)FLT_MAX) return false;
    *out = v;
    return true;
}

static bool is_sep(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == ','; }

/* Parses up to `max` numbers separated by commas and/or whitespace. Returns
 * the count, or -1 for a bad token or more than `max` numbers. */
int ld_parse_numbers(const char *s, double *out, int max)
{
    int count = 0;
    const char *p = s;
    for (;;) {
        while (*p && is_sep(*p)) ++p;
        if (!*p) break;
        const char *start = p;
        while (*p && !is_sep(*p)) ++p;
        if (count == max) return -1;
        if (!parse_number_token(start, (size_t)(p - start), &out[count])) return -1;
        ++count;
    }
    return count;
}

pn_status ld_attr_number(loader *ld, const xml_node *n, const char *attr, const char *v,
                             double *out)
{
    double tmp[1];
    char desc[160];
    if (ld_parse_numbers(v, tmp, 1) != 1)
        return ld_fail(ld, n, PN_ERROR_SCENE, "invalid number '%s' in attribute '%s' of %s", v, attr,
                       elem_desc(n, desc, sizeof desc));
    *out = tmp[0];
    return PN_OK;
}

static bool parse_integer(const char *s, long long *out)
{
    const char *p = s;
    while (*p == ' ' || *p == '\t') ++p;
    const char *start = p;
    if (*p == '+' || *p == '-') ++p;
    if (!(*p >= '0' && *p <= '9')) return false;
    while (*p >= '0' && *p <= '9') ++p;
    const char *end_digits = p;
    while (*p == ' ' || *p == '\t') ++p;
    if (*p) return false;
    char buf[40];
    size_t n = (size_t)(end_digits - start);
    if (n >= sizeof buf) return false;
    memcpy(buf, start, n);
    buf[n] = '\0';
    errno = 0;
    long long v = strtoll(buf, NULL, 10);
    if (errno == ERANGE) return false;
    *out = v;
    return true;
}

/* Reads a 3-vector from value="x y z" or from x=, y=, z= attributes (each
 * defaulting to def). With allow_scalar, value="s" means (s, s, s). */
pn_status ld_read_xyz(loader *ld, const xml_node *n, float def, bool allow_scalar, vec3 *out)
{
    const char *value = xml_attr_get(n, "value");
    const char *xyz[3] = {xml_attr_get(n, "x"), xml_attr_get(n, "y"), xml_attr_get(n, "z")};
    char desc[160];
    elem_desc(n, desc, sizeof desc);
    if (value) {
        if (xyz[0] || xyz[1] || xyz[2])
            return ld_fail(ld, n, PN_ERROR_SCENE, "%s takes either 'value' or 'x'/'y'/'z', not both", desc);
        double v[3];
        int c = ld_parse_numbers(value, v, 3);
        if (c == 1 && allow_scalar) {
            *out = v3s((float)v[0]);
            return PN_OK;
        }
        if (c != 3)
            return ld_fail(ld, n, PN_ERROR_SCENE, "invalid value '%s' of %s: expected %s", value, desc,
                           allow_scalar ? "1 or 3 numbers" : "3 numbers");
        *out = v3((float)v[0], (float)v[1], (float)v[2]);
        return PN_OK;
    }
    float r[3] = {def, def, def};
    static const char *const names[3] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i) {
        if (!xyz[i]) continue;
        double d = 0.0;
        pn_status st = ld_attr_number(ld, n, names[i], xyz[i], &d);
        if (st != PN_OK) return st;
        r[i] = (float)d;
    }
    *out = v3(r[0], r[1], r[2]);
    return PN_OK;
}

/* ---- ids and refs --------------------------------------------------------- */
/* FNV-1a of a NUL-terminated string. */
static uint32_t id_hash(const char *s)
{
    uint32_t h = 2166136261u;
    for (; *s; ++s) h = (h ^ (uint8_t)*s) * 16777619u;
    return h;
}

id_entry *ld_find_id(const loader *ld, const char *id)
{
    if (!ld->id_slot_count) return NULL;
    uint32_t mask = ld->id_slot_count - 1u;
    for (uint32_t k = id_hash(id) & mask;; k = (k + 1u) & mask) {
        uint32_t v = ld->id_slots[k];
        if (!v) return NULL;
        if (strcmp(ld->ids[v - 1u].id, id) == 0) return &ld->ids[v - 1u];
    }
}

/* Puts id entry i into the index (which has room). */
static void id_index_put(loader *ld, uint32_t i)
{
    uint32_t mask = ld->id_slot_count - 1u, k = id_hash(ld->ids[i].id) & mask;
    while (ld->id_slots[k]) k = (k + 1u) & mask;
    ld->id_slots[k] = i + 1u;
}

/* Rebuilds the index with `slots` slots; false when out of memory. */
static bool id_index_grow(loader *ld, uint32_t slots)
{
    uint32_t *t = mem_calloc(slots, sizeof *t);
    if (!t) return false;
    mem_free(ld->id_slots);
    ld->id_slots = t;
    ld->id_slot_count = slots;
    for (uint32_t i = 0; i < ld->id_count; ++i) id_index_put(ld, i);
    return true;
}

/* Adds an entry for id (not yet in the index). */
static id_entry *add_id(loader *ld, const xml_node *n, const char *id, obj_cat cat)
{
    if (ld->id_count == UINT32_MAX / 4u) return NULL;
    if (ld->id_count == ld->id_cap) { /* doubling, so that loading stays linear in the objects */
        uint32_t cap = ld->id_cap ? 2u * ld->id_cap : 64u;
        id_entry *e = mem_realloc(ld->ids, cap * sizeof *e);
        if (!e) return NULL;
        ld->ids = e;
        ld->id_cap = cap;
    }
    if (2u * (ld->id_count + 1u) > ld->id_slot_count &&
        !id_index_grow(ld, ld->id_slot_count ? 2u * ld->id_slot_count : 128u))
        return NULL;
    id_entry *e = &ld->ids[ld->id_count];
    if (!(e->id = mem_strdup(id))) return NULL;
    e->cat = cat;
    e->index = PN_NONE;
    e->line = n->line;
    e->node = NULL;
    e->state = ID_DECLARED;
    id_index_put(ld, ld->id_count);
    ld->id_count++;
    return e;
}

static pn_status index_ids(loader *ld, const xml_node *n)
{
    for (uint32_t i = 0; i < n->child_count; ++i) {
        const xml_node *c = n->children[i];
        int cat = ld_category_of(c->tag);
        const char *id = cat >= 0 ? xml_attr_get(c, "id") : NULL;
        if (id) {
            if (!id[0]) return ld_fail(ld, c, PN_ERROR_SCENE, "empty id on <%s>", c->tag);
            const id_entry *e = ld_find_id(ld, id);
            if (e) {
                char where[600] = "";
                if (e->node && e->node->file && c->file && strcmp(e->node->file, c->file) != 0)
                    snprintf(where, sizeof where, " of %s", e->node->file);
                return ld_fail(ld, c, PN_ERROR_SCENE, "duplicate id '%s' (already used by the %s at line %u%s)", id,
                               ld_cat_names[e->cat], e->line, where);
            }
            id_entry *ne = add_id(ld, c, id, (obj_cat)cat);
            if (!ne) return ld_oom(ld, c);
            ne->node = c;
        }
        pn_status st = index_ids(ld, c);
        if (st != PN_OK) return st;
    }
    return PN_OK;
}

pn_status ld_index_ids(loader *ld, const xml_node *root) { return index_ids(ld, root); }

bool ld_already_built(const loader *ld, const xml_node *n, int32_t *idx)
{
    const char *id = xml_attr_get(n, "id");
    const id_entry *e = id ? ld_find_id(ld, id) : NULL;
    if (!e || e->node != n || e->state != ID_BUILT) return false;
    *idx = e->index;
    return true;
}

/* Fails on an empty id; *id gets n's id attribute (or NULL). Repeated ids
 * were refused by ld_index_ids. */
static pn_status check_new_id(loader *ld, const xml_node *n, const char **id)
{
    *id = xml_attr_get(n, "id");
    if (*id && !(*id)[0]) return ld_fail(ld, n, PN_ERROR_SCENE, "empty id on <%s>", n->tag);
    return PN_OK;
}

pn_status ld_register_id(loader *ld, const xml_node *n, const char *id, obj_cat cat, int32_t index)
{
    if (!id) return PN_OK;
    id_entry *e = ld_find_id(ld, id);
    if (e && e->node && e->node != n && e->state == ID_BUILT)
        return ld_fail(ld, n, PN_ERROR_SCENE, "duplicate id '%s' (already used by the %s at line %u)", id,
                       ld_cat_names[e->cat], e->line);
    if (!e && !(e = add_id(ld, n, id, cat))) return ld_oom(ld, n);
    e->cat = cat;
    e->index = index;
    e->state = ID_BUILT;
    return PN_OK;
}

pn_status ld_object_type(loader *ld, const xml_node *n, const char **type, const char **id)
{
    static const char *const allowed[] = {"type", "id", "name", NULL};
    pn_status st;
    if ((st = ld_check_attrs(ld, n, allowed)) != PN_OK || (st = ld_need_attr(ld, n, "type", type)) != PN_OK ||
        (st = check_new_id(ld, n, id)) != PN_OK)
        return st;
    return PN_OK;
}

/* ---- property lists --------------------------------------------------------- */
int ld_category_of(const char *tag)
{
    for (int c = 0; c < CAT_COUNT; ++c)
        if (strcmp(ld_cat_names[c], tag) == 0) return c;
    return -1;
}

pn_status ld_check_unsupported_tag(loader *ld, const xml_node *n)
{
    for (size_t i = 0; i < sizeof unsupported_tags / sizeof unsupported_tags[0]; ++i)
        if (strcmp(n->tag, unsupported_tags[i]) == 0)
            return ld_fail(ld, n, PN_ERROR_UNSUPPORTED,
                           "<%s> is not supported (penumbra reads the subset of Mitsuba 3 described "
                           "in docs/scene-format.md)",
                           n->tag);
    return PN_OK;
}

/* A <spectrum> value as Mitsuba's RGB variants read it: one number (a flat
 * spectrum: grey for a reflectance, value * the sRGB of a flat spectrum for
 * an emitter's property) or "nm:value" pairs separated by commas, at
 * increasing wavelengths, integrated to linear sRGB (io/cie.h). */
static pn_status parse_spectrum(loader *ld, const xml_node *c, const char *name, const char *value, bool emissive,
                                vec3 *out)
{
    double d[1];
    if (!strchr(value, ':')) {
        if (ld_parse_numbers(value, d, 1) != 1)
            return ld_fail(ld, c, PN_ERROR_SCENE, "invalid value '%s' in <spectrum name=\"%s\">", value, name);
        *out = emissive ? spectrum_uniform_emission_srgb(d[0]) : v3s((float)d[0]);
        return PN_OK;
    }
    enum { MAX_PAIRS = 4096 };
    double *nm = mem_malloc(2 * MAX_PAIRS * sizeof(double));
    if (!nm) return ld_oom(ld, c);
    double *val = nm + MAX_PAIRS;
    size_t n = 0;
    pn_status st = PN_OK;
    const char *p = value;
    while (*p && st == PN_OK) {
        char *end;
        while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r' || *p == ',') ++p;
        if (!*p) break;
        double w = strtod(p, &end);
        if (end == p || *end != ':' || n >= MAX_PAIRS) {
            st = ld_fail(ld, c, PN_ERROR_SCENE, "invalid wavelength:value pair at '%.20s' in <spectrum name=\"%s\">%s",
                         p, name, n >= MAX_PAIRS ? " (more than 4096 pairs)" : "");
            break;
        }
        p = end + 1;
        double v = strtod(p, &end);
        if (end == p || !isfinite(w) || !isfinite(v) || (n > 0 && !(w > nm[n - 1]))) {
            st = ld_fail(ld, c, PN_ERROR_SCENE,
                         "<spectrum name=\"%s\">: pair %zu needs a finite value and a wavelength above the last",
                         name, n + 1);
            break;
        }
        nm[n] = w;
        val[n] = v;
        ++n;
        p = end;
    }
    if (st == PN_OK && n < 2)
        st = ld_fail(ld, c, PN_ERROR_SCENE, "<spectrum name=\"%s\">: at least two wavelength:value pairs", name);
    if (st == PN_OK) *out = spectrum_to_srgb(nm, val, n, emissive);
    mem_free(nm);
    return st;
}

/* Parses one property element (integer ... vector, spectrum) into p;
 * emissive: the property belongs to an emitter (spectra are emissions). */
static pn_status parse_value_prop(loader *ld, const xml_node *c, prop *p, bool emissive)
{
    const char *tag = c->tag;
    pn_status st = ld_no_children(ld, c);
    if (st != PN_OK) return st;
    bool xyz = strcmp(tag, "point") == 0 || strcmp(tag, "vector") == 0;
    static const char *const allowed_nv[] = {"name", "value", NULL};
    static const char *const allowed_xyz[] = {"name", "value", "x", "y", "z", NULL};
    if (strcmp(tag, "spectrum") == 0) {
        if (xml_attr_get(c, "filename"))
            return ld_fail(ld, c, PN_ERROR_UNSUPPORTED, "<spectrum> from a file is not supported");
    }
    if ((st = ld_check_attrs(ld, c, xyz ? allowed_xyz : allowed_nv)) != PN_OK) return st;
    const char *value = xml_attr_get(c, "value");
    if (!xyz && !value) return ld_need_attr(ld, c, "value", &value);
    if (strcmp(tag, "integer") == 0) {
        p->kind = PROP_INTEGER;
        if (!parse_integer(value, &p->i))
            return ld_fail(ld, c, PN_ERROR_SCENE, "invalid integer '%s' in <integer name=\"%s\">", value,
                           p->name);
    } else if (strcmp(tag, "float") == 0) {
        p->kind = PROP_FLOAT;
        double tmp[1];
        if (ld_parse_numbers(value, tmp, 1) != 1)
            return ld_fail(ld, c, PN_ERROR_SCENE, "invalid number '%s' in <float name=\"%s\">", value,
                           p->name);
        p->f = tmp[0];
    } else if (strcmp(tag, "boolean") == 0) {
        p->kind = PROP_BOOLEAN;
        if (ld_str_ieq(value, "true")) {
            p->b = true;
        } else if (ld_str_ieq(value, "false")) {
            p->b = false;
        } else {
            return ld_fail(ld, c, PN_ERROR_SCENE,
                           "invalid boolean '%s' in <boolean name=\"%s\"> (true or false)", value, p->name);
        }
    } else if (strcmp(tag, "string") == 0) {
        p->kind = PROP_STRING;
        p->s = value;
    } else if (strcmp(tag, "rgb") == 0) {
        p->kind = PROP_RGB;
        double d[3];
        int n = ld_parse_numbers(value, d, 3);
        if (n == 1) {
            p->v = v3s((float)d[0]);
        } else if (n == 3) {
            p->v = v3((float)d[0], (float)d[1], (float)d[2]);
        } else {
            return ld_fail(ld, c, PN_ERROR_SCENE,
                           "invalid value '%s' in <rgb name=\"%s\">: expected 1 or 3 numbers", value, p->name);
        }
    } else if (strcmp(tag, "spectrum") == 0) {
        p->kind = PROP_RGB;
        return parse_spectrum(ld, c, p->name, value, emissive, &p->v);
    } else {
        p->kind = strcmp(tag, "point") == 0 ? PROP_POINT : PROP_VECTOR;
        return ld_read_xyz(ld, c, 0.0f, false, &p->v);
    }
    return PN_OK;
}

bool ld_is_value_tag(const char *tag)
{
    static const char *const tags[] = {"integer", "float", "boolean", "string", "rgb",
                                       "spectrum", "point", "vector"};
    for (size_t i = 0; i < sizeof tags / sizeof tags[0]; ++i)
        if (strcmp(tag, tags[i]) == 0) return true;
    return false;
}

void ld_props_free(props *ps)
{
    mem_free(ps->p);
    ps->p = NULL;
    ps->n = 0;
}

/* The object <ref id="id"> (element c) names, into p; a bsdf or texture
 * not built yet is built now. */
static pn_status resolve_ref(loader *ld, const xml_node *c, const char *id, prop *p)
{
    id_entry *e = ld_find_id(ld, id);
    if (!e) return ld_fail(ld, c, PN_ERROR_SCENE, "<ref id=\"%s\">: unknown id (no object has id=\"%s\")", id, id);
    if (e->state == ID_BUILDING)
        return ld_fail(ld, c, PN_ERROR_SCENE,
                       "<ref id=\"%s\">: a reference cycle (the %s '%s' at line %u contains this reference to itself)",
                       id, ld_cat_names[e->cat], id, e->line);
    if (e->state == ID_DECLARED && e->node && (e->cat == CAT_BSDF || e->cat == CAT_TEXTURE)) {
        const xml_node *n = e->node;
        int32_t idx;
        pn_status st = e->cat == CAT_BSDF ? ld_read_bsdf(ld, n, &idx) : ld_read_texture(ld, n, &idx);
        if (st != PN_OK) return st;
        e = ld_find_id(ld, id); /* the table may have moved */
    }
    p->kind = PROP_REF;
    p->cat = e->cat;
    p->ref = e->state == ID_BUILT ? e->index : PN_NONE;
    p->ref_id = e->id;
    p->ref_node = e->node;
    return PN_OK;
}

/* Collects the children of `owner` (an object element described by `what`). */
pn_status ld_collect(loader *ld, const xml_node *owner, const char *what, props *ps)
{
    memset(ps, 0, sizeof *ps);
    ps->owner = owner;
    snprintf(ps->what, sizeof ps->what, "%s", what);
    if (owner->child_count) {
        ps->p = mem_calloc(owner->child_count, sizeof *ps->p);
        if (!ps->p) return ld_oom(ld, owner);
    }
    for (uint32_t i = 0; i < owner->child_count; ++i) {
        const xml_node *c = owner->children[i];
        const char *tag = c->tag;
        prop p;
        memset(&p, 0, sizeof p);
        p.node = c;
        p.ref = PN_NONE;
        pn_status st = PN_OK;
        if (strcmp(tag, "default") == 0) continue; /* handled by the XML reader */
        if ((st = ld_check_unsupported_tag(ld, c)) != PN_OK) return st;
        int cat = ld_category_of(tag);
        if (cat >= 0) {
            static const char *const allowed[] = {"type", "id", "name", NULL};
            if ((st = ld_check_attrs(ld, c, allowed)) != PN_OK) return st;
            p.kind = PROP_OBJECT;
            p.cat = (obj_cat)cat;
            p.name = xml_attr_get(c, "name");
        } else if (strcmp(tag, "ref") == 0) {
            static const char *const allowed[] = {"id", "name", NULL};
            const char *id;
            if ((st = ld_check_attrs(ld, c, allowed)) != PN_OK || (st = ld_need_attr(ld, c, "id", &id)) != PN_OK ||
                (st = ld_no_children(ld, c)) != PN_OK)
                return st;
            if ((st = resolve_ref(ld, c, id, &p)) != PN_OK) return st;
            p.name = xml_attr_get(c, "name");
        } else if (strcmp(tag, "transform") == 0) {
            static const char *const allowed[] = {"name", NULL};
            if ((st = ld_check_attrs(ld, c, allowed)) != PN_OK ||
                (st = ld_need_attr(ld, c, "name", &p.name)) != PN_OK ||
                (st = ld_parse_transform(ld, c, &p.m)) != PN_OK)
                return st;
            p.kind = PROP_TRANSFORM;
        } else if (ld_is_value_tag(tag)) {
            if ((st = ld_need_attr(ld, c, "name", &p.name)) != PN_OK ||
                (st = parse_value_prop(ld, c, &p, strcmp(owner->tag, "emitter") == 0)) != PN_OK)
                return st;
        } else if (strcmp(tag, "scene") == 0) {
            return ld_fail(ld, c, PN_ERROR_SCENE, "<scene> cannot be nested");
        } else {
            return ld_fail(ld, c, PN_ERROR_SCENE, "unknown element <%s> in %s", tag, ps->what);
        }
        if (p.name) {
            for (uint32_t j = 0; j < ps->n; ++j)
                if (ps->p[j].name && strcmp(ps->p[j].name, p.name) == 0)
                    return ld_fail(ld, c, PN_ERROR_SCENE,
                                   "property '%s' of %s is given twice (first at line %u)", p.name, ps->what,
                                   ps->p[j].node->line);
        }
        ps->p[ps->n++] = p;
    }
    return PN_OK;
}

prop *ld_find_prop(props *ps, const char *name)
{
    for (uint32_t i = 0; i < ps->n; ++i)
        if (ps->p[i].name && strcmp(ps->p[i].name, name) == 0) return &ps->p[i];
    return NULL;
}

bool ld_has_prop(props *ps, const char *name) { return ld_find_prop(ps, name) != NULL; }

static const char *describe_kind(const prop *p)
{
    if (p->kind == PROP_OBJECT || p->kind == PROP_REF) return ld_cat_names[p->cat];
    return p->node->tag;
}

pn_status ld_kind_error(loader *ld, const props *ps, const prop *p, const char *expected)
{
    return ld_fail(ld, p->node, PN_ERROR_SCENE, "property '%s' of the %s must be %s, not a %s%s%s%s", p->name,
                   ps->what, expected, p->kind == PROP_REF ? "reference to a " : "", describe_kind(p),
                   p->kind == PROP_REF ? " " : "", p->kind == PROP_REF ? p->ref_id : "");
}

/* Property `name`, marked used; NULL when absent. */
static prop *use_prop(props *ps, const char *name)
{
    prop *p = ld_find_prop(ps, name);
    if (p) p->used = true;
    return p;
}

/* *p gets property `name` (NULL: absent), marked used; a kind other than
 * `kind` is an error that names `expected`. */
static pn_status use_kind(loader *ld, props *ps, const char *name, prop_kind kind, const char *expected, prop **p)
{
    *p = use_prop(ps, name);
    return !*p || (*p)->kind == kind ? PN_OK : ld_kind_error(ld, ps, *p, expected);
}

/* The value of a <float> or <integer>: false (and *out unchanged) for
 * other kinds. */
static bool scalar_value(const prop *p, float *out)
{
    if (p->kind == PROP_FLOAT) *out = (float)p->f;
    else if (p->kind == PROP_INTEGER) *out = (float)p->i;
    else return false;
    return true;
}

/* The value getters leave *out unchanged when the property is absent, so the
 * caller sets the default first. */
pn_status ld_get_float(loader *ld, props *ps, const char *name, float *out)
{
    prop *p = use_prop(ps, name);
    return !p || scalar_value(p, out) ? PN_OK : ld_kind_error(ld, ps, p, "a <float>");
}

pn_status ld_get_int(loader *ld, props *ps, const char *name, long long lo, long long hi, long long *out)
{
    prop *p;
    pn_status st = use_kind(ld, ps, name, PROP_INTEGER, "an <integer>", &p);
    if (st != PN_OK || !p) return st;
    if (p->i < lo || p->i > hi)
        return ld_fail(ld, p->node, PN_ERROR_SCENE, "%s '%s' = %lld is outside [%lld, %lld]", ps->what,
                       name, p->i, lo, hi);
    *out = p->i;
    return PN_OK;
}

/* The getters of the kinds taken as they are (*out = p->field). */
#define EXACT_GETTER(fn, type, kind, field, expected)                                                        \
    pn_status fn(loader *ld, props *ps, const char *name, type *out)                                         \
    {                                                                                                        \
        prop *p;                                                                                             \
        pn_status st = use_kind(ld, ps, name, kind, expected, &p);                                           \
        if (st == PN_OK && p) *out = p->field;                                                               \
        return st;                                                                                           \
    }
EXACT_GETTER(ld_get_bool, bool, PROP_BOOLEAN, b, "a <boolean>")
EXACT_GETTER(ld_get_string, const char *, PROP_STRING, s, "a <string>")
EXACT_GETTER(ld_get_transform, mat4, PROP_TRANSFORM, m, "a <transform>")

pn_status ld_get_color(loader *ld, props *ps, const char *name, vec3 *out)
{
    prop *p = use_prop(ps, name);
    float x;
    if (!p) return PN_OK;
    if (p->kind == PROP_RGB) *out = p->v;
    else if (scalar_value(p, &x)) *out = v3s(x);
    else return ld_kind_error(ld, ps, p, "an <rgb> or <float>");
    return PN_OK;
}

pn_status ld_get_vec(loader *ld, props *ps, const char *name, prop_kind kind, vec3 *out)
{
    prop *p;
    pn_status st = use_kind(ld, ps, name, kind, kind == PROP_POINT ? "a <point>" : "a <vector>", &p);
    if (st == PN_OK && p) *out = p->v;
    return st;
}

/* Finds the nested objects and refs of a category: returns their count, the
 * first two in *a and *b, and marks them used. */
uint32_t ld_take_objects(props *ps, obj_cat cat, prop **a, prop **b)
{
    uint32_t count = 0;
    *a = *b = NULL;
    for (uint32_t i = 0; i < ps->n; ++i) {
        prop *p = &ps->p[i];
        if ((p->kind == PROP_OBJECT || p->kind == PROP_REF) && p->cat == cat) {
            if (count == 0) *a = p;
            else if (count == 1) *b = p;
            ++count;
            p->used = true;
        }
    }
    return count;
}

pn_status ld_take_nested(loader *ld, props *ps, obj_cat cat, const xml_node **node)
{
    prop *a, *b;
    uint32_t c = ld_take_objects(ps, cat, &a, &b);
    *node = NULL;
    if (c > 1)
        return ld_fail(ld, b->node, PN_ERROR_SCENE, "the %s takes one %s (a second one is given here)", ps->what,
                       ld_cat_names[cat]);
    if (c == 1) *node = a->kind == PROP_REF ? a->ref_node : a->node;
    return PN_OK;
}

pn_status ld_check_unused(loader *ld, props *ps)
{
    for (uint32_t i = 0; i < ps->n; ++i) {
        prop *p = &ps->p[i];
        if (p->used) continue;
        if (p->kind == PROP_OBJECT)
            return ld_fail(ld, p->node, PN_ERROR_SCENE, "nested <%s%s%s%s> is not used by the %s%s",
                           p->node->tag, p->name ? " name=\"" : "", p->name ? p->name : "",
                           p->name ? "\"" : "", ps->what,
                           p->cat == CAT_TEXTURE && !p->name
                             ? " (a nested texture needs a name attribute naming its parameter, "
                               "e.g. name=\"reflectance\")"
                             : "");
        if (p->kind == PROP_REF)
            return ld_fail(ld, p->node, PN_ERROR_SCENE, "<ref id=\"%s\"%s%s%s> (a %s) is not used by the %s",
                           p->ref_id, p->name ? " name=\"" : "", p->name ? p->name : "",
                           p->name ? "\"" : "", ld_cat_names[p->cat], ps->what);
        p->used = true;
        pn_status st = ld_warn(ld, p->node, "unknown or unused property '%s' (<%s>) of the %s", p->name,
                               p->node->tag, ps->what);
        if (st != PN_OK) return st;
    }
    return PN_OK;
}

static char *join_dir(const char *dir, size_t dir_len, const char *name)
{
    if (name[0] == '/' || !dir || !dir_len) return mem_strdup(name);
    return mem_join(dir, dir_len, '/', name);
}

static bool is_file(const char *path)
{
    struct stat sb;
    return stat(path, &sb) == 0 && S_ISREG(sb.st_mode);
}

/* Mitsuba's search order for a relative file name: the <path> folders, the
 * latest first, then the scene file's folder; then the folder of the
 * included file that names it (where Mitsuba would not find it). When no
 * candidate exists, the one in the scene's folder, for the message. */
static char *resolve_path(const loader *ld, const xml_node *n, const char *name)
{
    if (name[0] == '/') return mem_strdup(name);
    uint32_t np = ld->doc ? ld->doc->path_count : 0;
    for (uint32_t k = 0; k < np; ++k) {
        const char *dir = ld->doc->paths[np - 1u - k];
        char *r = join_dir(dir, strlen(dir), name);
        if (!r || is_file(r)) return r;
        mem_free(r);
    }
    const char *base = ld->base_dir;
    char *r = join_dir(base, base ? strlen(base) : 0, name);
    if (!r || is_file(r) || !n->file || n->file == ld->file) return r;
    const char *slash = strrchr(n->file, '/');
    char *own = join_dir(n->file, slash ? (slash == n->file ? 1u : (size_t)(slash - n->file)) : 0, name);
    if (own && is_file(own)) {
        mem_free(r);
        return own;
    }
    mem_free(own);
    return r;
}

pn_status ld_get_filename(loader *ld, props *ps, char **out)
{
    const char *name = NULL;
    pn_status st = ld_get_string(ld, ps, "filename", &name);
    if (st != PN_OK) return st;
    if (!name) return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "the %s needs a <string name=\"filename\">", ps->what);
    if (!name[0]) return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "empty filename in the %s", ps->what);
    *out = resolve_path(ld, ld_find_prop(ps, "filename")->node, name);
    if (!*out) return ld_oom(ld, ps->owner);
    return PN_OK;
}

pn_status ld_enum_value(loader *ld, props *ps, const char *name, const char *s, const char *const *names,
                        int count, int *out)
{
    if (!s) return PN_OK;
    for (int i = 0; i < count; ++i)
        if (strcmp(s, names[i]) == 0) {
            *out = i;
            return PN_OK;
        }
    char list[256] = "";
    for (int i = 0; i < count; ++i) ld_list_add(list, sizeof list, names[i]);
    return ld_fail(ld, ld_find_prop(ps, name)->node, PN_ERROR_SCENE, "invalid %s '%s' (%s)", name, s, list);
}
