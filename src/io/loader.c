/* Mitsuba 3 XML scene -> scene (docs/scene-format.md lists the subset).
 *
 * Each object element is read in two steps: its children are first collected
 * into a property list (values parsed and checked, transforms composed, refs
 * resolved, nested objects only recorded), then the plugin's reader takes
 * the properties it knows, building nested objects as it takes them. Whatever
 * is left untaken is an error, so that nothing in a scene file is silently
 * ignored. */
#include "io/loader.h"

#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/mesh_io.h"
#include "scene/procedural.h"
#include "io/xml.h"
#include "textures/texture.h"

/* ---- limits --------------------------------------------------------------- */
#define MAX_FILM_DIM 16384
#define MAX_FILM_PIXELS (1ll << 26)
#define MAX_SPP (1ll << 20)
#define DISK_SEGMENTS 128u

/* ---- object categories (the XML tags that create objects) ----------------- */
#define OBJ_CATEGORIES(X)                                                       \
    X(SHAPE, "shape") X(BSDF, "bsdf") X(EMITTER, "emitter") X(TEXTURE, "texture") \
    X(SENSOR, "sensor") X(FILM, "film") X(SAMPLER, "sampler") X(RFILTER, "rfilter") \
    X(INTEGRATOR, "integrator")
#define CAT_ITEM(e, s) CAT_##e,
typedef enum obj_cat { OBJ_CATEGORIES(CAT_ITEM) CAT_COUNT } obj_cat;
#define CAT_NAME(e, s) s,
static const char *const cat_names[CAT_COUNT] = {OBJ_CATEGORIES(CAT_NAME)};

/* ---- property kinds --------------------------------------------------------- */
#define PROP_KINDS(X)                                                           \
    X(INTEGER, "integer") X(FLOAT, "float") X(BOOLEAN, "boolean") X(STRING, "string") \
    X(RGB, "rgb") X(POINT, "point") X(VECTOR, "vector") X(TRANSFORM, "transform")  \
    X(OBJECT, "nested object") X(REF, "ref")
#define PROP_ITEM(e, s) PROP_##e,
typedef enum prop_kind { PROP_KINDS(PROP_ITEM) PROP_KIND_COUNT } prop_kind;

/* Tags of Mitsuba 3 that are valid there but outside penumbra's subset. */
static const char *const unsupported_tags[] = {"include", "alias", "path", "medium", "phase",
                                               "volume", "tensor"};

typedef struct prop {
    prop_kind kind;
    const char *name;          /* NULL for a nested object without name attribute */
    const xml_node *node;      /* the element, for positions */
    bool used;
    long long i;
    double f;
    bool b;
    const char *s;
    vec3 v;                    /* rgb, point, vector */
    mat4 m;                    /* transform */
    obj_cat cat;               /* OBJECT and REF */
    int32_t ref;               /* REF: index of the referenced object */
    const char *ref_id;
} prop;

typedef struct props {
    prop *p;
    uint32_t n;
    const xml_node *owner;
    char what[96];             /* "diffuse bsdf", for messages */
} props;

typedef struct id_entry {
    char *id;
    obj_cat cat;
    int32_t index;
    uint32_t line;
} id_entry;

typedef struct loader {
    scene *s;
    const char *file;          /* name used in messages */
    const char *base_dir;      /* relative file names resolve here (NULL: cwd) */
    errbuf *err;
    id_entry *ids;
    uint32_t id_count;
    const xml_node *sensor_node, *integrator_node, *env_node;
} loader;

/* ---- small helpers ------------------------------------------------------ */
static char *dup_str(const char *s)
{
    size_t n = strlen(s);
    char *r = malloc(n + 1);
    if (r) memcpy(r, s, n + 1);
    return r;
}

static bool str_ieq(const char *a, const char *b)
{
    for (; *a && *b; ++a, ++b) {
        char x = *a >= 'A' && *a <= 'Z' ? (char)(*a - 'A' + 'a') : *a;
        char y = *b >= 'A' && *b <= 'Z' ? (char)(*b - 'A' + 'a') : *b;
        if (x != y) return false;
    }
    return *a == *b;
}

#if defined(__GNUC__)
__attribute__((format(printf, 4, 5)))
#endif
static pn_status failf(loader *ld, const xml_node *n, pn_status st, const char *fmt, ...)
{
    char msg[1536];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return pn_error(ld->err, st, "%s:%u:%u: %s", ld->file, n->line, n->column, msg);
}

/* Puts the element's position and `what` in front of a message that a mesh
 * or image reader left in the error buffer. */
static pn_status rewrap(loader *ld, const xml_node *n, pn_status st, const char *what)
{
    char inner[sizeof ld->err->msg];
    memcpy(inner, ld->err->msg, sizeof inner);
    inner[sizeof inner - 1] = '\0';
    return pn_error(ld->err, st, "%s:%u:%u: %s: %s", ld->file, n->line, n->column, what, inner);
}

static pn_status oom(loader *ld, const xml_node *n)
{
    return failf(ld, n, PN_ERROR_OUT_OF_MEMORY, "out of memory");
}

/* Checks that every attribute of n is in `allowed` (NULL-terminated). */
static pn_status check_attrs(loader *ld, const xml_node *n, const char *const *allowed)
{
    for (uint32_t i = 0; i < n->attr_count; ++i) {
        bool ok = false;
        for (const char *const *a = allowed; *a; ++a) ok = ok || strcmp(*a, n->attrs[i].name) == 0;
        if (!ok)
            return failf(ld, n, PN_ERROR_SCENE, "unexpected attribute '%s' on <%s>", n->attrs[i].name,
                         n->tag);
    }
    return PN_OK;
}

static pn_status need_attr(loader *ld, const xml_node *n, const char *name, const char **out)
{
    *out = xml_attr_get(n, name);
    if (!*out) return failf(ld, n, PN_ERROR_SCENE, "<%s> needs a '%s' attribute", n->tag, name);
    return PN_OK;
}

static pn_status no_children(loader *ld, const xml_node *n)
{
    if (n->child_count)
        return failf(ld, n->children[0], PN_ERROR_SCENE, "<%s> cannot contain <%s>", n->tag,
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
static int parse_numbers(const char *s, double *out, int max)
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

static pn_status attr_number(loader *ld, const xml_node *n, const char *attr, const char *v,
                             double *out)
{
    double tmp[1];
    char desc[160];
    if (parse_numbers(v, tmp, 1) != 1)
        return failf(ld, n, PN_ERROR_SCENE, "invalid number '%s' in attribute '%s' of %s", v, attr,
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
static pn_status read_xyz(loader *ld, const xml_node *n, float def, bool allow_scalar, vec3 *out)
{
    const char *value = xml_attr_get(n, "value");
    const char *xyz[3] = {xml_attr_get(n, "x"), xml_attr_get(n, "y"), xml_attr_get(n, "z")};
    char desc[160];
    elem_desc(n, desc, sizeof desc);
    if (value) {
        if (xyz[0] || xyz[1] || xyz[2])
            return failf(ld, n, PN_ERROR_SCENE, "%s takes either 'value' or 'x'/'y'/'z', not both", desc);
        double v[3];
        int c = parse_numbers(value, v, 3);
        if (c == 1 && allow_scalar) {
            *out = v3s((float)v[0]);
            return PN_OK;
        }
        if (c != 3)
            return failf(ld, n, PN_ERROR_SCENE, "invalid value '%s' of %s: expected %s", value, desc,
                         allow_scalar ? "1 or 3 numbers" : "3 numbers");
        *out = v3((float)v[0], (float)v[1], (float)v[2]);
        return PN_OK;
    }
    float r[3] = {def, def, def};
    static const char *const names[3] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i) {
        if (!xyz[i]) continue;
        double d = 0.0;
        pn_status st = attr_number(ld, n, names[i], xyz[i], &d);
        if (st != PN_OK) return st;
        r[i] = (float)d;
    }
    *out = v3(r[0], r[1], r[2]);
    return PN_OK;
}

/* ---- transforms ----------------------------------------------------------- */
static mat4 mat_translate(vec3 t)
{
    mat4 m = mat4_identity();
    m.m[0][3] = t.x;
    m.m[1][3] = t.y;
    m.m[2][3] = t.z;
    return m;
}

static mat4 mat_scale(vec3 s)
{
    mat4 m = mat4_identity();
    m.m[0][0] = s.x;
    m.m[1][1] = s.y;
    m.m[2][2] = s.z;
    return m;
}

/* Rotation by `deg` degrees about `axis` (right-handed), Rodrigues' formula
 * R = cos(a) I + sin(a) [k]x + (1 - cos(a)) k k^T with k the unit axis. */
static mat4 mat_rotate(vec3 axis, double deg)
{
    double ax = (double)axis.x, ay = (double)axis.y, az = (double)axis.z;
    double l = sqrt(ax * ax + ay * ay + az * az);
    double k[3] = {ax / l, ay / l, az / l};
    double a = deg * (3.14159265358979323846 / 180.0);
    double c = cos(a), s = sin(a), t = 1.0 - c;
    double r[3][3] = {
        {c + t * k[0] * k[0], t * k[0] * k[1] - s * k[2], t * k[0] * k[2] + s * k[1]},
        {t * k[0] * k[1] + s * k[2], c + t * k[1] * k[1], t * k[1] * k[2] - s * k[0]},
        {t * k[0] * k[2] - s * k[1], t * k[1] * k[2] + s * k[0], c + t * k[2] * k[2]},
    };
    mat4 m = mat4_identity();
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) m.m[i][j] = (float)r[i][j];
    return m;
}

static pn_status parse_lookat(loader *ld, const xml_node *n, mat4 *out)
{
    static const char *const allowed[] = {"origin", "target", "up", NULL};
    pn_status st = check_attrs(ld, n, allowed);
    if (st != PN_OK) return st;
    vec3 p[3];
    static const char *const names[3] = {"origin", "target", "up"};
    for (int i = 0; i < 3; ++i) {
        const char *v;
        if ((st = need_attr(ld, n, names[i], &v)) != PN_OK) return st;
        double d[3];
        if (parse_numbers(v, d, 3) != 3)
            return failf(ld, n, PN_ERROR_SCENE, "invalid %s '%s' of <lookat>: expected 3 numbers",
                         names[i], v);
        p[i] = v3((float)d[0], (float)d[1], (float)d[2]);
    }
    /* Mitsuba's look_at: the camera looks along +z; columns are (left, up',
     * dir, origin) with left = normalize(cross(up, dir)), up' = cross(dir, left). */
    vec3 d = v3_sub(p[1], p[0]);
    if (v3_length(d) == 0.0f)
        return failf(ld, n, PN_ERROR_SCENE, "degenerate <lookat>: origin and target coincide");
    vec3 dir = v3_normalize(d);
    vec3 left = v3_cross(p[2], dir);
    if (!(v3_length(left) > 1e-6f * v3_length(p[2])) || v3_length(p[2]) == 0.0f)
        return failf(ld, n, PN_ERROR_SCENE, "degenerate <lookat>: 'up' is zero or parallel to the "
                                            "viewing direction");
    left = v3_normalize(left);
    vec3 up = v3_cross(dir, left);
    mat4 m = mat4_identity();
    vec3 cols[4] = {left, up, dir, p[0]};
    for (int j = 0; j < 4; ++j) {
        m.m[0][j] = cols[j].x;
        m.m[1][j] = cols[j].y;
        m.m[2][j] = cols[j].z;
    }
    *out = m;
    return PN_OK;
}

static pn_status parse_transform_op(loader *ld, const xml_node *n, mat4 *out)
{
    pn_status st = no_children(ld, n);
    if (st != PN_OK) return st;
    const char *tag = n->tag;
    if (strcmp(tag, "translate") == 0) {
        static const char *const allowed[] = {"value", "x", "y", "z", NULL};
        vec3 t;
        if ((st = check_attrs(ld, n, allowed)) != PN_OK || (st = read_xyz(ld, n, 0.0f, false, &t)) != PN_OK)
            return st;
        *out = mat_translate(t);
    } else if (strcmp(tag, "scale") == 0) {
        static const char *const allowed[] = {"value", "x", "y", "z", NULL};
        vec3 s;
        if ((st = check_attrs(ld, n, allowed)) != PN_OK || (st = read_xyz(ld, n, 1.0f, true, &s)) != PN_OK)
            return st;
        *out = mat_scale(s);
    } else if (strcmp(tag, "rotate") == 0) {
        static const char *const allowed[] = {"value", "x", "y", "z", "angle", NULL};
        vec3 axis;
        const char *angle;
        double deg = 0.0;
        if ((st = check_attrs(ld, n, allowed)) != PN_OK || (st = read_xyz(ld, n, 0.0f, false, &axis)) != PN_OK ||
            (st = need_attr(ld, n, "angle", &angle)) != PN_OK ||
            (st = attr_number(ld, n, "angle", angle, &deg)) != PN_OK)
            return st;
        if (v3_length(axis) == 0.0f) return failf(ld, n, PN_ERROR_SCENE, "<rotate> with a zero axis");
        *out = mat_rotate(axis, deg);
    } else if (strcmp(tag, "matrix") == 0) {
        static const char *const allowed[] = {"value", NULL};
        const char *v;
        if ((st = check_attrs(ld, n, allowed)) != PN_OK || (st = need_attr(ld, n, "value", &v)) != PN_OK)
            return st;
        double d[16];
        int c = parse_numbers(v, d, 16);
        mat4 m = mat4_identity();
        if (c == 16) {
            for (int i = 0; i < 16; ++i) m.m[i / 4][i % 4] = (float)d[i];
            if (m.m[3][0] != 0.0f || m.m[3][1] != 0.0f || m.m[3][2] != 0.0f || m.m[3][3] != 1.0f)
                return failf(ld, n, PN_ERROR_UNSUPPORTED,
                             "projective <matrix> (last row must be 0 0 0 1)");
        } else if (c == 9) {
            for (int i = 0; i < 9; ++i) m.m[i / 3][i % 3] = (float)d[i];
        } else {
            return failf(ld, n, PN_ERROR_SCENE, "invalid <matrix> value '%s': expected 16 or 9 numbers", v);
        }
        *out = m;
    } else if (strcmp(tag, "lookat") == 0) {
        return parse_lookat(ld, n, out);
    } else {
        return failf(ld, n, PN_ERROR_SCENE,
                     "<%s> is not a transform operation (translate, rotate, scale, matrix, lookat)", tag);
    }
    return PN_OK;
}

/* Children apply in document order, each left-multiplied: M = op * M. */
static pn_status parse_transform(loader *ld, const xml_node *n, mat4 *out)
{
    mat4 m = mat4_identity();
    for (uint32_t i = 0; i < n->child_count; ++i) {
        mat4 op;
        pn_status st = parse_transform_op(ld, n->children[i], &op);
        if (st != PN_OK) return st;
        m = mat4_mul(op, m);
    }
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            if (!isfinite(m.m[i][j]))
                return failf(ld, n, PN_ERROR_SCENE, "<transform name=\"%s\"> is not finite",
                             xml_attr_get(n, "name"));
    *out = m;
    return PN_OK;
}

/* ---- ids and refs --------------------------------------------------------- */
static const id_entry *find_id(const loader *ld, const char *id)
{
    for (uint32_t i = 0; i < ld->id_count; ++i)
        if (strcmp(ld->ids[i].id, id) == 0) return &ld->ids[i];
    return NULL;
}

/* Fails if n's id attribute (if any) is taken; *id gets it (or NULL). */
static pn_status check_new_id(loader *ld, const xml_node *n, const char **id)
{
    *id = xml_attr_get(n, "id");
    if (!*id) return PN_OK;
    if (!(*id)[0]) return failf(ld, n, PN_ERROR_SCENE, "empty id on <%s>", n->tag);
    const id_entry *e = find_id(ld, *id);
    if (e)
        return failf(ld, n, PN_ERROR_SCENE, "duplicate id '%s' (already used by the %s at line %u)", *id,
                     cat_names[e->cat], e->line);
    return PN_OK;
}

static pn_status register_id(loader *ld, const xml_node *n, const char *id, obj_cat cat, int32_t index)
{
    if (!id) return PN_OK;
    id_entry *e = realloc(ld->ids, (ld->id_count + 1u) * sizeof *e);
    if (!e) return oom(ld, n);
    ld->ids = e;
    e[ld->id_count].id = dup_str(id);
    if (!e[ld->id_count].id) return oom(ld, n);
    e[ld->id_count].cat = cat;
    e[ld->id_count].index = index;
    e[ld->id_count].line = n->line;
    ld->id_count++;
    return PN_OK;
}

/* ---- property lists --------------------------------------------------------- */
static int category_of(const char *tag)
{
    for (int c = 0; c < CAT_COUNT; ++c)
        if (strcmp(cat_names[c], tag) == 0) return c;
    return -1;
}

static pn_status check_unsupported_tag(loader *ld, const xml_node *n)
{
    for (size_t i = 0; i < sizeof unsupported_tags / sizeof unsupported_tags[0]; ++i)
        if (strcmp(n->tag, unsupported_tags[i]) == 0)
            return failf(ld, n, PN_ERROR_UNSUPPORTED,
                         "<%s> is not supported (penumbra reads the subset of Mitsuba 3 described "
                         "in docs/scene-format.md)",
                         n->tag);
    return PN_OK;
}

/* Parses one property element (integer ... vector, spectrum) into p. */
static pn_status parse_value_prop(loader *ld, const xml_node *c, prop *p)
{
    const char *tag = c->tag;
    pn_status st = no_children(ld, c);
    if (st != PN_OK) return st;
    bool xyz = strcmp(tag, "point") == 0 || strcmp(tag, "vector") == 0;
    static const char *const allowed_nv[] = {"name", "value", NULL};
    static const char *const allowed_xyz[] = {"name", "value", "x", "y", "z", NULL};
    if (strcmp(tag, "spectrum") == 0) {
        if (xml_attr_get(c, "filename"))
            return failf(ld, c, PN_ERROR_UNSUPPORTED, "<spectrum> from a file is not supported");
    }
    if ((st = check_attrs(ld, c, xyz ? allowed_xyz : allowed_nv)) != PN_OK) return st;
    const char *value = xml_attr_get(c, "value");
    if (!xyz && !value) return need_attr(ld, c, "value", &value);
    if (strcmp(tag, "integer") == 0) {
        p->kind = PROP_INTEGER;
        if (!parse_integer(value, &p->i))
            return failf(ld, c, PN_ERROR_SCENE, "invalid integer '%s' in <integer name=\"%s\">", value,
                         p->name);
    } else if (strcmp(tag, "float") == 0) {
        p->kind = PROP_FLOAT;
        double tmp[1];
        if (parse_numbers(value, tmp, 1) != 1)
            return failf(ld, c, PN_ERROR_SCENE, "invalid number '%s' in <float name=\"%s\">", value,
                         p->name);
        p->f = tmp[0];
    } else if (strcmp(tag, "boolean") == 0) {
        p->kind = PROP_BOOLEAN;
        if (str_ieq(value, "true")) {
            p->b = true;
        } else if (str_ieq(value, "false")) {
            p->b = false;
        } else {
            return failf(ld, c, PN_ERROR_SCENE,
                         "invalid boolean '%s' in <boolean name=\"%s\"> (true or false)", value, p->name);
        }
    } else if (strcmp(tag, "string") == 0) {
        p->kind = PROP_STRING;
        p->s = value;
    } else if (strcmp(tag, "rgb") == 0) {
        p->kind = PROP_RGB;
        double d[3];
        int n = parse_numbers(value, d, 3);
        if (n == 1) {
            p->v = v3s((float)d[0]);
        } else if (n == 3) {
            p->v = v3((float)d[0], (float)d[1], (float)d[2]);
        } else {
            return failf(ld, c, PN_ERROR_SCENE,
                         "invalid value '%s' in <rgb name=\"%s\">: expected 1 or 3 numbers", value, p->name);
        }
    } else if (strcmp(tag, "spectrum") == 0) {
        /* Only a constant spectrum maps onto RGB without a spectral model. */
        p->kind = PROP_RGB;
        double d[1];
        if (strchr(value, ':') || parse_numbers(value, d, 1) != 1)
            return failf(ld, c, PN_ERROR_UNSUPPORTED,
                         "<spectrum name=\"%s\" value=\"%s\">: only a single constant value is "
                         "supported (use <rgb>)",
                         p->name, value);
        p->v = v3s((float)d[0]);
    } else {
        p->kind = strcmp(tag, "point") == 0 ? PROP_POINT : PROP_VECTOR;
        return read_xyz(ld, c, 0.0f, false, &p->v);
    }
    return PN_OK;
}

static bool is_value_tag(const char *tag)
{
    static const char *const tags[] = {"integer", "float", "boolean", "string", "rgb",
                                       "spectrum", "point", "vector"};
    for (size_t i = 0; i < sizeof tags / sizeof tags[0]; ++i)
        if (strcmp(tag, tags[i]) == 0) return true;
    return false;
}

static void props_free(props *ps)
{
    free(ps->p);
    ps->p = NULL;
    ps->n = 0;
}

/* Collects the children of `owner` (an object element described by `what`). */
static pn_status collect(loader *ld, const xml_node *owner, const char *what, props *ps)
{
    memset(ps, 0, sizeof *ps);
    ps->owner = owner;
    snprintf(ps->what, sizeof ps->what, "%s", what);
    if (owner->child_count) {
        ps->p = calloc(owner->child_count, sizeof *ps->p);
        if (!ps->p) return oom(ld, owner);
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
        if ((st = check_unsupported_tag(ld, c)) != PN_OK) return st;
        int cat = category_of(tag);
        if (cat >= 0) {
            static const char *const allowed[] = {"type", "id", "name", NULL};
            if ((st = check_attrs(ld, c, allowed)) != PN_OK) return st;
            p.kind = PROP_OBJECT;
            p.cat = (obj_cat)cat;
            p.name = xml_attr_get(c, "name");
        } else if (strcmp(tag, "ref") == 0) {
            static const char *const allowed[] = {"id", "name", NULL};
            const char *id;
            if ((st = check_attrs(ld, c, allowed)) != PN_OK || (st = need_attr(ld, c, "id", &id)) != PN_OK ||
                (st = no_children(ld, c)) != PN_OK)
                return st;
            const id_entry *e = find_id(ld, id);
            if (!e)
                return failf(ld, c, PN_ERROR_SCENE,
                             "<ref id=\"%s\">: unknown id (objects must be declared before they are "
                             "referenced)",
                             id);
            p.kind = PROP_REF;
            p.cat = e->cat;
            p.ref = e->index;
            p.ref_id = e->id;
            p.name = xml_attr_get(c, "name");
        } else if (strcmp(tag, "transform") == 0) {
            static const char *const allowed[] = {"name", NULL};
            if ((st = check_attrs(ld, c, allowed)) != PN_OK || (st = need_attr(ld, c, "name", &p.name)) != PN_OK ||
                (st = parse_transform(ld, c, &p.m)) != PN_OK)
                return st;
            p.kind = PROP_TRANSFORM;
        } else if (is_value_tag(tag)) {
            if ((st = need_attr(ld, c, "name", &p.name)) != PN_OK || (st = parse_value_prop(ld, c, &p)) != PN_OK)
                return st;
        } else if (strcmp(tag, "scene") == 0) {
            return failf(ld, c, PN_ERROR_SCENE, "<scene> cannot be nested");
        } else {
            return failf(ld, c, PN_ERROR_SCENE, "unknown element <%s> in %s", tag, ps->what);
        }
        if (p.name) {
            for (uint32_t j = 0; j < ps->n; ++j)
                if (ps->p[j].name && strcmp(ps->p[j].name, p.name) == 0)
                    return failf(ld, c, PN_ERROR_SCENE,
                                 "property '%s' of %s is given twice (first at line %u)", p.name, ps->what,
                                 ps->p[j].node->line);
        }
        ps->p[ps->n++] = p;
    }
    return PN_OK;
}

static prop *find_prop(props *ps, const char *name)
{
    for (uint32_t i = 0; i < ps->n; ++i)
        if (ps->p[i].name && strcmp(ps->p[i].name, name) == 0) return &ps->p[i];
    return NULL;
}

static bool has_prop(props *ps, const char *name) { return find_prop(ps, name) != NULL; }

static const char *describe_kind(const prop *p)
{
    if (p->kind == PROP_OBJECT || p->kind == PROP_REF) return cat_names[p->cat];
    return p->node->tag;
}

static pn_status kind_error(loader *ld, const props *ps, const prop *p, const char *expected)
{
    return failf(ld, p->node, PN_ERROR_SCENE, "property '%s' of the %s must be %s, not a %s%s%s%s", p->name,
                 ps->what, expected, p->kind == PROP_REF ? "reference to a " : "", describe_kind(p),
                 p->kind == PROP_REF ? " " : "", p->kind == PROP_REF ? p->ref_id : "");
}

/* The value getters leave *out unchanged when the property is absent, so the
 * caller sets the default first. */
static pn_status get_float(loader *ld, props *ps, const char *name, float *out)
{
    prop *p = find_prop(ps, name);
    if (!p) return PN_OK;
    p->used = true;
    if (p->kind == PROP_FLOAT) *out = (float)p->f;
    else if (p->kind == PROP_INTEGER) *out = (float)p->i;
    else return kind_error(ld, ps, p, "a <float>");
    return PN_OK;
}

static pn_status get_int(loader *ld, props *ps, const char *name, long long lo, long long hi,
                         long long *out)
{
    prop *p = find_prop(ps, name);
    if (!p) return PN_OK;
    p->used = true;
    if (p->kind != PROP_INTEGER) return kind_error(ld, ps, p, "an <integer>");
    if (p->i < lo || p->i > hi)
        return failf(ld, p->node, PN_ERROR_SCENE, "%s '%s' = %lld is outside [%lld, %lld]", ps->what,
                     name, p->i, lo, hi);
    *out = p->i;
    return PN_OK;
}

static pn_status get_bool(loader *ld, props *ps, const char *name, bool *out)
{
    prop *p = find_prop(ps, name);
    if (!p) return PN_OK;
    p->used = true;
    if (p->kind != PROP_BOOLEAN) return kind_error(ld, ps, p, "a <boolean>");
    *out = p->b;
    return PN_OK;
}

static pn_status get_string(loader *ld, props *ps, const char *name, const char **out)
{
    prop *p = find_prop(ps, name);
    if (!p) return PN_OK;
    p->used = true;
    if (p->kind != PROP_STRING) return kind_error(ld, ps, p, "a <string>");
    *out = p->s;
    return PN_OK;
}

static pn_status get_color(loader *ld, props *ps, const char *name, vec3 *out)
{
    prop *p = find_prop(ps, name);
    if (!p) return PN_OK;
    p->used = true;
    if (p->kind == PROP_RGB) *out = p->v;
    else if (p->kind == PROP_FLOAT) *out = v3s((float)p->f);
    else if (p->kind == PROP_INTEGER) *out = v3s((float)p->i);
    else return kind_error(ld, ps, p, "an <rgb> or <float>");
    return PN_OK;
}

static pn_status get_vec(loader *ld, props *ps, const char *name, prop_kind kind, vec3 *out)
{
    prop *p = find_prop(ps, name);
    if (!p) return PN_OK;
    p->used = true;
    if (p->kind != kind) return kind_error(ld, ps, p, kind == PROP_POINT ? "a <point>" : "a <vector>");
    *out = p->v;
    return PN_OK;
}

static pn_status get_transform(loader *ld, props *ps, const char *name, mat4 *out)
{
    prop *p = find_prop(ps, name);
    if (!p) return PN_OK;
    p->used = true;
    if (p->kind != PROP_TRANSFORM) return kind_error(ld, ps, p, "a <transform>");
    *out = p->m;
    return PN_OK;
}

/* Finds the nested objects and refs of a category: returns their count, the
 * first two in *a and *b, and marks them used. */
static uint32_t take_objects(props *ps, obj_cat cat, prop **a, prop **b)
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

static pn_status check_unused(loader *ld, const props *ps)
{
    for (uint32_t i = 0; i < ps->n; ++i) {
        const prop *p = &ps->p[i];
        if (p->used) continue;
        if (p->kind == PROP_OBJECT)
            return failf(ld, p->node, PN_ERROR_SCENE, "nested <%s%s%s%s> is not used by the %s%s",
                         p->node->tag, p->name ? " name=\"" : "", p->name ? p->name : "",
                         p->name ? "\"" : "", ps->what,
                         p->cat == CAT_TEXTURE && !p->name
                             ? " (a nested texture needs a name attribute naming its parameter, "
                               "e.g. name=\"reflectance\")"
                             : "");
        if (p->kind == PROP_REF)
            return failf(ld, p->node, PN_ERROR_SCENE, "<ref id=\"%s\"%s%s%s> (a %s) is not used by the %s",
                         p->ref_id, p->name ? " name=\"" : "", p->name ? p->name : "",
                         p->name ? "\"" : "", cat_names[p->cat], ps->what);
        return failf(ld, p->node, PN_ERROR_SCENE, "unknown or unused property '%s' (<%s>) of the %s",
                     p->name, p->node->tag, ps->what);
    }
    return PN_OK;
}

/* ---- files ---------------------------------------------------------------- */
static char *resolve_path(const loader *ld, const char *name)
{
    if (name[0] == '/' || !ld->base_dir || !ld->base_dir[0]) return dup_str(name);
    size_t a = strlen(ld->base_dir), b = strlen(name);
    char *r = malloc(a + b + 2);
    if (!r) return NULL;
    memcpy(r, ld->base_dir, a);
    r[a] = '/';
    memcpy(r + a + 1, name, b + 1);
    return r;
}

static pn_status get_filename(loader *ld, props *ps, char **out)
{
    const char *name = NULL;
    pn_status st = get_string(ld, ps, "filename", &name);
    if (st != PN_OK) return st;
    if (!name) return failf(ld, ps->owner, PN_ERROR_SCENE, "the %s needs a <string name=\"filename\">", ps->what);
    if (!name[0]) return failf(ld, ps->owner, PN_ERROR_SCENE, "empty filename in the %s", ps->what);
    *out = resolve_path(ld, name);
    if (!*out) return oom(ld, ps->owner);
    return PN_OK;
}

/* ---- textures ------------------------------------------------------------- */
static pn_status parse_texture(loader *ld, const xml_node *n, int32_t *out)
{
    const char *type, *id;
    pn_status st;
    static const char *const allowed[] = {"type", "id", "name", NULL};
    if ((st = check_attrs(ld, n, allowed)) != PN_OK || (st = need_attr(ld, n, "type", &type)) != PN_OK ||
        (st = check_new_id(ld, n, &id)) != PN_OK)
        return st;
    if (strcmp(type, "bitmap") != 0)
        return failf(ld, n, PN_ERROR_UNSUPPORTED, "texture type '%s' is not supported (supported: bitmap)", type);
    props ps;
    char *path = NULL;
    if ((st = collect(ld, n, "bitmap texture", &ps)) != PN_OK) goto done;
    const char *filter = "bilinear", *wrap = "repeat";
    bool raw = false;
    mat4 to_uv = mat4_identity();
    if ((st = get_filename(ld, &ps, &path)) != PN_OK || (st = get_string(ld, &ps, "filter_type", &filter)) != PN_OK ||
        (st = get_string(ld, &ps, "wrap_mode", &wrap)) != PN_OK || (st = get_bool(ld, &ps, "raw", &raw)) != PN_OK ||
        (st = get_transform(ld, &ps, "to_uv", &to_uv)) != PN_OK || (st = check_unused(ld, &ps)) != PN_OK)
        goto done;
    tex_filter tf;
    tex_wrap tw;
    if (strcmp(filter, "bilinear") == 0) tf = TEX_FILTER_BILINEAR;
    else if (strcmp(filter, "nearest") == 0) tf = TEX_FILTER_NEAREST;
    else {
        st = failf(ld, find_prop(&ps, "filter_type")->node, PN_ERROR_SCENE,
                   "invalid filter_type '%s' (bilinear or nearest)", filter);
        goto done;
    }
    if (strcmp(wrap, "repeat") == 0) tw = TEX_WRAP_REPEAT;
    else if (strcmp(wrap, "mirror") == 0) tw = TEX_WRAP_MIRROR;
    else if (strcmp(wrap, "clamp") == 0) tw = TEX_WRAP_CLAMP;
    else {
        st = failf(ld, find_prop(&ps, "wrap_mode")->node, PN_ERROR_SCENE,
                   "invalid wrap_mode '%s' (repeat, mirror or clamp)", wrap);
        goto done;
    }
    /* Mitsuba uses the 2-D part of to_uv (rows and columns 0, 1 and 3); only
     * its scale and translation are representable here. */
    if (to_uv.m[0][1] != 0.0f || to_uv.m[1][0] != 0.0f || to_uv.m[3][0] != 0.0f || to_uv.m[3][1] != 0.0f) {
        st = failf(ld, find_prop(&ps, "to_uv")->node, PN_ERROR_UNSUPPORTED,
                   "to_uv of a bitmap texture may only scale and translate (no rotation or shear)");
        goto done;
    }
    int32_t idx = scene_add_texture(ld->s);
    if (idx < 0) {
        st = oom(ld, n);
        goto done;
    }
    texture *t = &ld->s->textures[idx];
    if ((st = texture_load(t, path, raw, ld->err)) != PN_OK) {
        st = rewrap(ld, n, st, "bitmap texture");
        goto done;
    }
    t->filter = tf;
    t->wrap = tw;
    t->raw = raw;
    t->uv_scale[0] = to_uv.m[0][0];
    t->uv_scale[1] = to_uv.m[1][1];
    t->uv_offset[0] = to_uv.m[0][3];
    t->uv_offset[1] = to_uv.m[1][3];
    if (id && !(t->id = dup_str(id))) {
        st = oom(ld, n);
        goto done;
    }
    if ((st = register_id(ld, n, id, CAT_TEXTURE, idx)) != PN_OK) goto done;
    *out = idx;
done:
    free(path);
    props_free(&ps);
    return st;
}

/* A possibly textured parameter: <float>, <rgb>, a nested <texture> or a
 * <ref> to one. */
static pn_status get_tparam(loader *ld, props *ps, const char *name, tparam *out)
{
    prop *p = find_prop(ps, name);
    if (!p) return PN_OK;
    p->used = true;
    switch (p->kind) {
    case PROP_FLOAT: out->value = v3s((float)p->f); out->tex = PN_NONE; return PN_OK;
    case PROP_INTEGER: out->value = v3s((float)p->i); out->tex = PN_NONE; return PN_OK;
    case PROP_RGB: out->value = p->v; out->tex = PN_NONE; return PN_OK;
    case PROP_OBJECT:
    case PROP_REF:
        if (p->cat != CAT_TEXTURE) break;
        if (p->kind == PROP_REF) {
            out->tex = p->ref;
        } else {
            pn_status st = parse_texture(ld, p->node, &out->tex);
            if (st != PN_OK) return st;
        }
        out->value = v3s(1.0f);
        return PN_OK;
    case PROP_BOOLEAN:
    case PROP_STRING:
    case PROP_POINT:
    case PROP_VECTOR:
    case PROP_TRANSFORM:
    case PROP_KIND_COUNT:
        break;
    }
    return kind_error(ld, ps, p, "an <rgb>, <float> or <texture>");
}

/* ---- BSDFs ---------------------------------------------------------------- */
typedef struct ior_entry {
    const char *name;
    float value;
} ior_entry;

/* Mitsuba's table of indices of refraction (Hecht, Optics; ~589 nm). */
static const ior_entry ior_table[] = {
    {"vacuum", 1.0f}, {"helium", 1.000036f}, {"hydrogen", 1.000132f}, {"air", 1.000277f},
    {"carbon dioxide", 1.00045f}, {"water", 1.3330f}, {"acetone", 1.36f}, {"ethanol", 1.361f},
    {"carbon tetrachloride", 1.461f}, {"glycerol", 1.4729f}, {"benzene", 1.501f},
    {"silicone oil", 1.52045f}, {"bromine", 1.661f}, {"water ice", 1.31f},
    {"fused quartz", 1.458f}, {"pyrex", 1.470f}, {"acrylic glass", 1.49f},
    {"polypropylene", 1.49f}, {"bk7", 1.5046f}, {"sodium chloride", 1.544f}, {"amber", 1.55f},
    {"pet", 1.5750f}, {"diamond", 2.419f},
};

/* RGB fits of measured complex indices of refraction (eta, k). */
typedef struct metal_entry {
    const char *name;
    float eta[3], k[3];
} metal_entry;
static const metal_entry metal_table[] = {
    {"Au", {0.143119f, 0.374957f, 1.44248f}, {3.98316f, 2.38572f, 1.60322f}},
    {"Ag", {0.155265f, 0.116723f, 0.138342f}, {4.82835f, 3.12225f, 2.14696f}},
    {"Al", {1.65746f, 0.880369f, 0.521229f}, {9.22387f, 6.26952f, 4.837f}},
    {"Cu", {0.200438f, 0.924033f, 1.10221f}, {3.91295f, 2.45285f, 2.14219f}},
    {"Cr", {4.36968f, 2.9167f, 1.6547f}, {5.20643f, 4.23136f, 3.75495f}},
};

/* An index of refraction given as a number or a material name. */
static pn_status get_ior(loader *ld, props *ps, const char *name, float *out)
{
    prop *p = find_prop(ps, name);
    if (!p) return PN_OK;
    if (p->kind != PROP_STRING) {
        pn_status st = get_float(ld, ps, name, out);
        if (st != PN_OK) return st;
    } else {
        p->used = true;
        bool found = false;
        for (size_t i = 0; i < sizeof ior_table / sizeof ior_table[0] && !found; ++i)
            if (str_ieq(p->s, ior_table[i].name)) {
                *out = ior_table[i].value;
                found = true;
            }
        if (!found) {
            char list[1024];
            size_t len = 0;
            list[0] = '\0';
            for (size_t i = 0; i < sizeof ior_table / sizeof ior_table[0]; ++i)
                len += (size_t)snprintf(list + len, sizeof list - len, "%s%s", i ? ", " : "",
                                        ior_table[i].name);
            return failf(ld, p->node, PN_ERROR_SCENE, "unknown %s '%s' of the %s; known materials: %s", name,
                         p->s, ps->what, list);
        }
    }
    if (!(*out > 0.0f))
        return failf(ld, p->node, PN_ERROR_SCENE, "%s of the %s must be positive", name, ps->what);
    return PN_OK;
}

/* Conductor IOR: material name, or eta and k (Mitsuba: eta defaults to 0 and
 * k to 1 once either is given; neither with material "none" is the perfect
 * mirror, flagged by eta = k = 0). */
static pn_status get_conductor_ior(loader *ld, props *ps, bsdf *b)
{
    const char *material = NULL;
    pn_status st = get_string(ld, ps, "material", &material);
    if (st != PN_OK) return st;
    bool has_eta = has_prop(ps, "eta"), has_k = has_prop(ps, "k");
    if (has_eta || has_k) {
        if (material && strcmp(material, "none") != 0)
            return failf(ld, find_prop(ps, "material")->node, PN_ERROR_SCENE,
                         "the %s takes either (eta, k) or a material, not both", ps->what);
        b->eta = v3s(0.0f);
        b->k = v3s(1.0f);
        if ((st = get_color(ld, ps, "eta", &b->eta)) != PN_OK || (st = get_color(ld, ps, "k", &b->k)) != PN_OK)
            return st;
        return PN_OK;
    }
    if (!material || strcmp(material, "none") == 0) {
        b->eta = b->k = v3s(0.0f);
        return PN_OK;
    }
    for (size_t i = 0; i < sizeof metal_table / sizeof metal_table[0]; ++i)
        if (strcmp(material, metal_table[i].name) == 0) {
            const metal_entry *m = &metal_table[i];
            b->eta = v3(m->eta[0], m->eta[1], m->eta[2]);
            b->k = v3(m->k[0], m->k[1], m->k[2]);
            return PN_OK;
        }
    char list[256];
    size_t len = (size_t)snprintf(list, sizeof list, "none");
    for (size_t i = 0; i < sizeof metal_table / sizeof metal_table[0]; ++i)
        len += (size_t)snprintf(list + len, sizeof list - len, ", %s", metal_table[i].name);
    return failf(ld, find_prop(ps, "material")->node, PN_ERROR_SCENE,
                 "unknown conductor material '%s' of the %s; known materials: %s (or give eta and k)",
                 material, ps->what, list);
}

/* distribution, alpha (or alpha_u = alpha_v), sample_visible. */
static pn_status get_microfacet(loader *ld, props *ps, bsdf *b)
{
    const char *dist = NULL;
    pn_status st = get_string(ld, ps, "distribution", &dist);
    if (st != PN_OK) return st;
    if (dist) {
        if (strcmp(dist, "beckmann") == 0) b->distribution = MICROFACET_BECKMANN;
        else if (strcmp(dist, "ggx") == 0) b->distribution = MICROFACET_GGX;
        else
            return failf(ld, find_prop(ps, "distribution")->node, PN_ERROR_SCENE,
                         "invalid distribution '%s' of the %s (beckmann or ggx)", dist, ps->what);
    }
    if ((st = get_bool(ld, ps, "sample_visible", &b->sample_visible)) != PN_OK) return st;
    prop *pu = find_prop(ps, "alpha_u"), *pv = find_prop(ps, "alpha_v");
    if (pu || pv) {
        prop *pa = find_prop(ps, "alpha");
        if (pa)
            return failf(ld, pa->node, PN_ERROR_SCENE, "the %s takes either alpha or alpha_u/alpha_v, not both",
                         ps->what);
        if (!pu || !pv)
            return failf(ld, (pu ? pu : pv)->node, PN_ERROR_SCENE,
                         "the %s needs both alpha_u and alpha_v", ps->what);
        tparam u = b->alpha, v = b->alpha;
        if ((st = get_tparam(ld, ps, "alpha_u", &u)) != PN_OK || (st = get_tparam(ld, ps, "alpha_v", &v)) != PN_OK)
            return st;
        if (u.tex != v.tex || u.value.x != v.value.x)
            return failf(ld, pv->node, PN_ERROR_UNSUPPORTED,
                         "anisotropic roughness (alpha_u != alpha_v) in the %s is not supported", ps->what);
        b->alpha = u;
    } else if ((st = get_tparam(ld, ps, "alpha", &b->alpha)) != PN_OK) {
        return st;
    }
    if (b->alpha.tex == PN_NONE && !(b->alpha.value.x >= 0.0f))
        return failf(ld, find_prop(ps, pu ? "alpha_u" : "alpha")->node, PN_ERROR_SCENE,
                     "roughness of the %s must be >= 0", ps->what);
    return PN_OK;
}

static pn_status get_dielectric_iors(loader *ld, props *ps, bsdf *b)
{
    pn_status st;
    if ((st = get_ior(ld, ps, "int_ior", &b->int_ior)) != PN_OK || (st = get_ior(ld, ps, "ext_ior", &b->ext_ior)) != PN_OK)
        return st;
    return PN_OK;
}

static pn_status parse_bsdf(loader *ld, const xml_node *n, int32_t *out);

/* twosided: the single nested (or referenced) bsdf becomes two-sided and
 * takes the wrapper's id. A referenced bsdf is copied so that other users of
 * it stay one-sided. */
static pn_status parse_twosided(loader *ld, const xml_node *n, const char *id, int32_t *out)
{
    props ps;
    pn_status st = collect(ld, n, "twosided bsdf", &ps);
    if (st != PN_OK) goto done;
    prop *a, *b;
    uint32_t count = take_objects(&ps, CAT_BSDF, &a, &b);
    if (count == 0) {
        st = failf(ld, n, PN_ERROR_SCENE, "a twosided bsdf needs one nested bsdf");
        goto done;
    }
    if (count > 1) {
        st = failf(ld, b->node, PN_ERROR_UNSUPPORTED,
                   "twosided with different front and back bsdfs is not supported");
        goto done;
    }
    if ((st = check_unused(ld, &ps)) != PN_OK) goto done;
    int32_t inner;
    if (a->kind == PROP_REF) {
        int32_t copy = scene_add_bsdf(ld->s);
        if (copy < 0) {
            st = oom(ld, n);
            goto done;
        }
        ld->s->bsdfs[copy] = ld->s->bsdfs[a->ref];
        ld->s->bsdfs[copy].id = NULL;
        inner = copy;
    } else if ((st = parse_bsdf(ld, a->node, &inner)) != PN_OK) {
        goto done;
    }
    bsdf *bs = &ld->s->bsdfs[inner];
    bs->twosided = true;
    if (id) {
        free(bs->id);
        if (!(bs->id = dup_str(id))) {
            st = oom(ld, n);
            goto done;
        }
    }
    *out = inner;
done:
    props_free(&ps);
    return st;
}

static const char *const unsupported_bsdfs[] = {"thindielectric", "roughplastic", "principled",
                                                "principledthin", "blendbsdf", "mask", "bumpmap",
                                                "normalmap", "null", "measured", "polarizer",
                                                "retarder", "pplastic", "hair", "circular"};

static pn_status parse_bsdf(loader *ld, const xml_node *n, int32_t *out)
{
    const char *type, *id;
    pn_status st;
    static const char *const allowed[] = {"type", "id", "name", NULL};
    if ((st = check_attrs(ld, n, allowed)) != PN_OK || (st = need_attr(ld, n, "type", &type)) != PN_OK ||
        (st = check_new_id(ld, n, &id)) != PN_OK)
        return st;
    if (strcmp(type, "twosided") == 0) {
        if ((st = parse_twosided(ld, n, id, out)) != PN_OK) return st;
        return register_id(ld, n, id, CAT_BSDF, *out);
    }
    int kind = -1;
    for (int k = 0; k < BSDF_KIND_COUNT; ++k)
        if (strcmp(type, bsdf_kind_names[k]) == 0) kind = k;
    if (kind < 0) {
        bool known = false;
        for (size_t i = 0; i < sizeof unsupported_bsdfs / sizeof unsupported_bsdfs[0]; ++i)
            known = known || strcmp(type, unsupported_bsdfs[i]) == 0;
        return failf(ld, n, PN_ERROR_UNSUPPORTED,
                     "%s bsdf type '%s' (supported: diffuse, conductor, roughconductor, dielectric, "
                     "roughdielectric, plastic, twosided)",
                     known ? "unsupported" : "unknown", type);
    }
    char what[64];
    snprintf(what, sizeof what, "%s bsdf", type);
    props ps;
    if ((st = collect(ld, n, what, &ps)) != PN_OK) goto done;
    bsdf b;
    memset(&b, 0, sizeof b);
    bsdf_set_defaults(&b, (bsdf_kind)kind);
    switch ((bsdf_kind)kind) {
    case BSDF_DIFFUSE:
        st = get_tparam(ld, &ps, "reflectance", &b.reflectance);
        break;
    case BSDF_ROUGHCONDUCTOR:
        if ((st = get_microfacet(ld, &ps, &b)) != PN_OK) break;
        /* fall through */
    case BSDF_CONDUCTOR:
        if ((st = get_conductor_ior(ld, &ps, &b)) != PN_OK) break;
        st = get_tparam(ld, &ps, "specular_reflectance", &b.specular_reflectance);
        break;
    case BSDF_ROUGHDIELECTRIC:
        if ((st = get_microfacet(ld, &ps, &b)) != PN_OK) break;
        /* fall through */
    case BSDF_DIELECTRIC:
        if ((st = get_dielectric_iors(ld, &ps, &b)) != PN_OK ||
            (st = get_tparam(ld, &ps, "specular_reflectance", &b.specular_reflectance)) != PN_OK)
            break;
        st = get_tparam(ld, &ps, "specular_transmittance", &b.specular_transmittance);
        break;
    case BSDF_PLASTIC:
        if ((st = get_dielectric_iors(ld, &ps, &b)) != PN_OK ||
            (st = get_tparam(ld, &ps, "diffuse_reflectance", &b.reflectance)) != PN_OK ||
            (st = get_tparam(ld, &ps, "specular_reflectance", &b.specular_reflectance)) != PN_OK)
            break;
        st = get_bool(ld, &ps, "nonlinear", &b.nonlinear);
        break;
    case BSDF_KIND_COUNT:
        break;
    }
    if (st != PN_OK || (st = check_unused(ld, &ps)) != PN_OK) goto done;
    if (id && !(b.id = dup_str(id))) {
        st = oom(ld, n);
        goto done;
    }
    int32_t idx = scene_add_bsdf(ld->s);
    if (idx < 0) {
        free(b.id);
        st = oom(ld, n);
        goto done;
    }
    ld->s->bsdfs[idx] = b;
    *out = idx;
    st = register_id(ld, n, id, CAT_BSDF, idx);
done:
    props_free(&ps);
    return st;
}

/* ---- emitters -------------------------------------------------------------- */
static const char *const unsupported_emitters[] = {"spot", "projector", "directionalarea", "sunsky",
                                                   "sky", "sun"};

/* shape: the shape an area emitter sits on, or PN_NONE at the top level. */
static pn_status parse_emitter(loader *ld, const xml_node *n, int32_t shape_idx)
{
    const char *type, *id;
    pn_status st;
    static const char *const allowed[] = {"type", "id", "name", NULL};
    if ((st = check_attrs(ld, n, allowed)) != PN_OK || (st = need_attr(ld, n, "type", &type)) != PN_OK ||
        (st = check_new_id(ld, n, &id)) != PN_OK)
        return st;
    int kind = -1;
    for (int k = 0; k < EMITTER_KIND_COUNT; ++k)
        if (strcmp(type, emitter_kind_names[k]) == 0) kind = k;
    if (kind < 0) {
        bool known = false;
        for (size_t i = 0; i < sizeof unsupported_emitters / sizeof unsupported_emitters[0]; ++i)
            known = known || strcmp(type, unsupported_emitters[i]) == 0;
        return failf(ld, n, PN_ERROR_UNSUPPORTED,
                     "%s emitter type '%s' (supported: area, constant, envmap, directional, point)",
                     known ? "unsupported" : "unknown", type);
    }
    if (kind == EMITTER_AREA && shape_idx == PN_NONE)
        return failf(ld, n, PN_ERROR_SCENE, "an area emitter must be nested inside a <shape>");
    if (kind != EMITTER_AREA && shape_idx != PN_NONE)
        return failf(ld, n, PN_ERROR_SCENE, "only an area emitter can be nested inside a <shape>, not %s",
                     type);
    if (kind == EMITTER_CONSTANT || kind == EMITTER_ENVMAP) {
        if (ld->env_node)
            return failf(ld, n, PN_ERROR_UNSUPPORTED,
                         "a second infinite emitter (constant/envmap; the first is at line %u)",
                         ld->env_node->line);
        ld->env_node = n;
    }
    char what[64];
    snprintf(what, sizeof what, "%s emitter", type);
    props ps;
    char *path = NULL;
    if ((st = collect(ld, n, what, &ps)) != PN_OK) goto done;
    int32_t idx = scene_add_emitter(ld->s);
    if (idx < 0) {
        st = oom(ld, n);
        goto done;
    }
    emitter *e = &ld->s->emitters[idx];
    emitter_set_defaults(e, (emitter_kind)kind);
    if (id && !(e->id = dup_str(id))) {
        st = oom(ld, n);
        goto done;
    }
    switch ((emitter_kind)kind) {
    case EMITTER_AREA:
        e->shape = shape_idx;
        ld->s->shapes[shape_idx].emitter = idx;
        st = get_tparam(ld, &ps, "radiance", &e->radiance);
        break;
    case EMITTER_CONSTANT:
        st = get_color(ld, &ps, "radiance", &e->radiance.value);
        break;
    case EMITTER_ENVMAP: {
        if ((st = get_filename(ld, &ps, &path)) != PN_OK || (st = get_float(ld, &ps, "scale", &e->scale)) != PN_OK ||
            (st = get_transform(ld, &ps, "to_world", &e->to_world)) != PN_OK)
            break;
        if (!mat4_inverse(e->to_world, &e->to_local)) {
            st = failf(ld, find_prop(&ps, "to_world")->node, PN_ERROR_SCENE, "singular to_world of the %s",
                       what);
            break;
        }
        int32_t t = scene_add_texture(ld->s);
        if (t < 0) {
            st = oom(ld, n);
            break;
        }
        /* Environment maps hold radiance: linear values, never sRGB-decoded. */
        if ((st = texture_load(&ld->s->textures[t], path, true, ld->err)) != PN_OK) {
            st = rewrap(ld, n, st, what);
            break;
        }
        ld->s->textures[t].filter = TEX_FILTER_BILINEAR;
        ld->s->textures[t].wrap = TEX_WRAP_REPEAT;
        ld->s->textures[t].raw = true;
        ld->s->textures[t].uv_scale[0] = ld->s->textures[t].uv_scale[1] = 1.0f;
        ld->s->textures[t].uv_offset[0] = ld->s->textures[t].uv_offset[1] = 0.0f;
        e->tex = t;
        e->radiance.tex = t;
        e->radiance.value = v3s(e->scale);
        break;
    }
    case EMITTER_DIRECTIONAL: {
        bool has_dir = has_prop(&ps, "direction"), has_tw = has_prop(&ps, "to_world");
        if (has_dir && has_tw) {
            st = failf(ld, n, PN_ERROR_SCENE, "the %s takes either direction or to_world, not both", what);
            break;
        }
        mat4 m = mat4_identity();
        vec3 d = v3(0.0f, 0.0f, 1.0f);
        if ((st = get_color(ld, &ps, "irradiance", &e->irradiance)) != PN_OK ||
            (st = get_vec(ld, &ps, "direction", PROP_VECTOR, &d)) != PN_OK ||
            (st = get_transform(ld, &ps, "to_world", &m)) != PN_OK)
            break;
        if (has_tw) d = mat4_vector(m, v3(0.0f, 0.0f, 1.0f));
        if (!(v3_length(d) > 0.0f)) {
            st = failf(ld, n, PN_ERROR_SCENE, "zero direction of the %s", what);
            break;
        }
        e->direction = v3_normalize(d);
        e->to_world = m;
        break;
    }
    case EMITTER_POINT: {
        bool has_pos = has_prop(&ps, "position"), has_tw = has_prop(&ps, "to_world");
        if (has_pos && has_tw) {
            st = failf(ld, n, PN_ERROR_SCENE, "the %s takes either position or to_world, not both", what);
            break;
        }
        mat4 m = mat4_identity();
        vec3 p = v3s(0.0f);
        if ((st = get_color(ld, &ps, "intensity", &e->intensity)) != PN_OK ||
            (st = get_vec(ld, &ps, "position", PROP_POINT, &p)) != PN_OK ||
            (st = get_transform(ld, &ps, "to_world", &m)) != PN_OK)
            break;
        if (has_tw) p = mat4_point(m, v3s(0.0f));
        e->position = p;
        e->to_world = m;
        break;
    }
    case EMITTER_KIND_COUNT:
        break;
    }
    if (st != PN_OK || (st = check_unused(ld, &ps)) != PN_OK) goto done;
    st = register_id(ld, n, id, CAT_EMITTER, idx);
done:
    free(path);
    props_free(&ps);
    return st;
}

/* ---- shapes ----------------------------------------------------------------- */
typedef enum mesh_source { SRC_OBJ, SRC_PLY, SRC_RECTANGLE, SRC_CUBE, SRC_DISK, SRC_SPHERE } mesh_source;

static const char *const unsupported_shapes[] = {"serialized", "cylinder", "shapegroup", "instance",
                                                 "bsplinecurve", "linearcurve", "sdfgrid",
                                                 "ellipsoids", "ellipsoidsmesh", "merge"};

/* Sphere to_world must be a similarity (rotation, uniform scale, translation):
 * the three columns of its linear part are orthogonal and of equal length. */
static bool similarity_scale(mat4 m, float *scale)
{
    vec3 c[3];
    for (int j = 0; j < 3; ++j) c[j] = v3(m.m[0][j], m.m[1][j], m.m[2][j]);
    float l = v3_length(c[0]);
    if (!(l > 0.0f)) return false;
    /* 1e-4 relative: float round-off of composed rotations is ~1e-7, a real
     * non-uniform scale differs by far more. */
    float tol = 1e-4f * l;
    for (int j = 1; j < 3; ++j)
        if (fabsf(v3_length(c[j]) - l) > tol) return false;
    if (fabsf(v3_dot(c[0], c[1])) > tol * l || fabsf(v3_dot(c[0], c[2])) > tol * l ||
        fabsf(v3_dot(c[1], c[2])) > tol * l)
        return false;
    *scale = l;
    return true;
}

static pn_status parse_shape(loader *ld, const xml_node *n)
{
    const char *type, *id;
    pn_status st;
    static const char *const allowed[] = {"type", "id", "name", NULL};
    if ((st = check_attrs(ld, n, allowed)) != PN_OK || (st = need_attr(ld, n, "type", &type)) != PN_OK ||
        (st = check_new_id(ld, n, &id)) != PN_OK)
        return st;
    static const char *const src_names[] = {"obj", "ply", "rectangle", "cube", "disk", "sphere"};
    int src = -1;
    for (int i = 0; i < 6; ++i)
        if (strcmp(type, src_names[i]) == 0) src = i;
    if (src < 0) {
        bool known = false;
        for (size_t i = 0; i < sizeof unsupported_shapes / sizeof unsupported_shapes[0]; ++i)
            known = known || strcmp(type, unsupported_shapes[i]) == 0;
        return failf(ld, n, PN_ERROR_UNSUPPORTED,
                     "%s shape type '%s' (supported: obj, ply, rectangle, cube, disk, sphere)",
                     known ? "unsupported" : "unknown", type);
    }
    char what[64];
    snprintf(what, sizeof what, "%s shape", type);
    props ps;
    char *path = NULL;
    if ((st = collect(ld, n, what, &ps)) != PN_OK) goto done;
    int32_t idx = scene_add_shape(ld->s);
    if (idx < 0) {
        st = oom(ld, n);
        goto done;
    }
    shape *sh = &ld->s->shapes[idx];
    sh->kind = src == SRC_SPHERE ? SHAPE_SPHERE : SHAPE_MESH;
    if (id && !(sh->id = dup_str(id))) {
        st = oom(ld, n);
        goto done;
    }
    mat4 to_world = mat4_identity();
    if ((st = get_bool(ld, &ps, "flip_normals", &sh->flip_normals)) != PN_OK ||
        (st = get_transform(ld, &ps, "to_world", &to_world)) != PN_OK)
        goto done;
    switch ((mesh_source)src) {
    case SRC_OBJ:
    case SRC_PLY: {
        bool flip_tex = true;
        if ((st = get_filename(ld, &ps, &path)) != PN_OK || (st = get_bool(ld, &ps, "face_normals", &sh->face_normals)) != PN_OK)
            goto done;
        if (src == SRC_OBJ && (st = get_bool(ld, &ps, "flip_tex_coords", &flip_tex)) != PN_OK) goto done;
        st = src == SRC_OBJ ? mesh_read_obj(path, sh, ld->err) : mesh_read_ply(path, sh, ld->err);
        if (st != PN_OK) {
            st = rewrap(ld, n, st, what);
            goto done;
        }
        if (src == SRC_OBJ && flip_tex) mesh_flip_texcoords(sh);
        break;
    }
    case SRC_RECTANGLE:
        st = mesh_make_rectangle(sh, ld->err);
        break;
    case SRC_CUBE:
        st = mesh_make_cube(sh, ld->err);
        break;
    case SRC_DISK:
        st = mesh_make_disk(sh, DISK_SEGMENTS, ld->err);
        break;
    case SRC_SPHERE: {
        vec3 center = v3s(0.0f);
        float radius = 1.0f, scale = 1.0f;
        if ((st = get_vec(ld, &ps, "center", PROP_POINT, &center)) != PN_OK ||
            (st = get_float(ld, &ps, "radius", &radius)) != PN_OK)
            goto done;
        if (!(radius > 0.0f)) {
            st = failf(ld, find_prop(&ps, "radius")->node, PN_ERROR_SCENE, "sphere radius must be > 0");
            goto done;
        }
        if (!similarity_scale(to_world, &scale)) {
            st = failf(ld, find_prop(&ps, "to_world")->node, PN_ERROR_SCENE,
                       "sphere to_world may only rotate, translate and scale uniformly");
            goto done;
        }
        sh->center = mat4_point(to_world, center);
        sh->radius = radius * scale;
        break;
    }
    }
    if (st != PN_OK) {
        st = rewrap(ld, n, st, what);
        goto done;
    }
    if (sh->kind == SHAPE_MESH) {
        mesh_transform(sh, to_world);
        uint32_t removed = 0;
        if ((st = mesh_validate(sh, path ? path : type, &removed, ld->err)) != PN_OK) {
            st = rewrap(ld, n, st, what);
            goto done;
        }
    }
    /* The bsdf: one nested or referenced; Mitsuba's default is diffuse 0.5. */
    prop *a, *b;
    uint32_t nb = take_objects(&ps, CAT_BSDF, &a, &b);
    if (nb > 1) {
        st = failf(ld, b->node, PN_ERROR_SCENE, "the %s takes one bsdf (a second one is given here)", what);
        goto done;
    }
    int32_t bi = PN_NONE;
    if (nb == 1 && a->kind == PROP_REF) bi = a->ref;
    else if (nb == 1 && (st = parse_bsdf(ld, a->node, &bi)) != PN_OK) goto done;
    if (bi == PN_NONE) {
        bi = scene_add_bsdf(ld->s);
        if (bi < 0) {
            st = oom(ld, n);
            goto done;
        }
        bsdf_set_defaults(&ld->s->bsdfs[bi], BSDF_DIFFUSE);
    }
    ld->s->shapes[idx].bsdf = bi;
    uint32_t ne = take_objects(&ps, CAT_EMITTER, &a, &b);
    if (ne > 1) {
        st = failf(ld, b->node, PN_ERROR_SCENE, "the %s takes one emitter (a second one is given here)", what);
        goto done;
    }
    if (ne == 1) {
        if (a->kind == PROP_REF) {
            st = failf(ld, a->node, PN_ERROR_UNSUPPORTED, "a shape's emitter must be nested, not referenced");
            goto done;
        }
        if ((st = parse_emitter(ld, a->node, idx)) != PN_OK) goto done;
    }
    if ((st = check_unused(ld, &ps)) != PN_OK) goto done;
    st = register_id(ld, n, id, CAT_SHAPE, idx);
done:
    free(path);
    props_free(&ps);
    return st;
}

/* ---- sensor, film, sampler, rfilter ----------------------------------------- */
static pn_status object_type(loader *ld, const xml_node *n, const char **type, const char **id)
{
    static const char *const allowed[] = {"type", "id", "name", NULL};
    pn_status st;
    if ((st = check_attrs(ld, n, allowed)) != PN_OK || (st = need_attr(ld, n, "type", type)) != PN_OK ||
        (st = check_new_id(ld, n, id)) != PN_OK)
        return st;
    return PN_OK;
}

/* Takes the single nested object of a category (none: *node = NULL). */
static pn_status take_nested(loader *ld, props *ps, obj_cat cat, const xml_node **node)
{
    prop *a, *b;
    uint32_t c = take_objects(ps, cat, &a, &b);
    *node = NULL;
    if (c > 1)
        return failf(ld, b->node, PN_ERROR_SCENE, "the %s takes one %s (a second one is given here)", ps->what,
                     cat_names[cat]);
    if (c == 1 && a->kind == PROP_REF)
        return failf(ld, a->node, PN_ERROR_UNSUPPORTED, "a %s must be nested in the %s, not referenced",
                     cat_names[cat], ps->what);
    if (c == 1) *node = a->node;
    return PN_OK;
}

static pn_status parse_rfilter(loader *ld, const xml_node *n)
{
    const char *type, *id;
    pn_status st = object_type(ld, n, &type, &id);
    if (st != PN_OK) return st;
    int kind = -1;
    for (int k = 0; k < RFILTER_KIND_COUNT; ++k)
        if (strcmp(type, rfilter_kind_names[k]) == 0) kind = k;
    if (kind < 0)
        return failf(ld, n, PN_ERROR_UNSUPPORTED, "rfilter type '%s' is not supported (box, tent, gaussian)",
                     type);
    char what[64];
    snprintf(what, sizeof what, "%s rfilter", type);
    props ps;
    if ((st = collect(ld, n, what, &ps)) != PN_OK) goto done;
    sensor *c = &ld->s->sensor;
    c->rfilter = (rfilter_kind)kind;
    c->rfilter_stddev = 0.5f;
    if (kind == RFILTER_GAUSSIAN) {
        if ((st = get_float(ld, &ps, "stddev", &c->rfilter_stddev)) != PN_OK) goto done;
        if (!(c->rfilter_stddev > 0.0f)) {
            st = failf(ld, find_prop(&ps, "stddev")->node, PN_ERROR_SCENE, "gaussian stddev must be > 0");
            goto done;
        }
    }
    if ((st = check_unused(ld, &ps)) != PN_OK) goto done;
    st = register_id(ld, n, id, CAT_RFILTER, 0);
done:
    props_free(&ps);
    return st;
}

static pn_status parse_film(loader *ld, const xml_node *n)
{
    const char *type, *id;
    pn_status st = object_type(ld, n, &type, &id);
    if (st != PN_OK) return st;
    if (strcmp(type, "hdrfilm") != 0)
        return failf(ld, n, PN_ERROR_UNSUPPORTED, "film type '%s' is not supported (hdrfilm)", type);
    props ps;
    if ((st = collect(ld, n, "hdrfilm film", &ps)) != PN_OK) goto done;
    sensor *c = &ld->s->sensor;
    long long w = c->width, h = c->height;
    const char *pixel_format = "rgb", *component_format = "float16", *file_format = "openexr";
    const xml_node *rf;
    if ((st = get_int(ld, &ps, "width", 1, MAX_FILM_DIM, &w)) != PN_OK ||
        (st = get_int(ld, &ps, "height", 1, MAX_FILM_DIM, &h)) != PN_OK ||
        (st = get_bool(ld, &ps, "sample_border", &c->sample_border)) != PN_OK ||
        (st = get_string(ld, &ps, "pixel_format", &pixel_format)) != PN_OK ||
        (st = get_string(ld, &ps, "component_format", &component_format)) != PN_OK ||
        (st = get_string(ld, &ps, "file_format", &file_format)) != PN_OK ||
        (st = take_nested(ld, &ps, CAT_RFILTER, &rf)) != PN_OK)
        goto done;
    if (w * h > MAX_FILM_PIXELS) {
        st = failf(ld, n, PN_ERROR_SCENE, "film resolution %lld x %lld exceeds %lld pixels", w, h,
                   MAX_FILM_PIXELS);
        goto done;
    }
    if (strcmp(pixel_format, "rgb") != 0 && strcmp(pixel_format, "rgba") != 0) {
        st = failf(ld, find_prop(&ps, "pixel_format")->node, PN_ERROR_UNSUPPORTED,
                   "pixel_format '%s' is not supported (rgb, rgba)", pixel_format);
        goto done;
    }
    if (strcmp(component_format, "float16") != 0 && strcmp(component_format, "float32") != 0) {
        st = failf(ld, find_prop(&ps, "component_format")->node, PN_ERROR_UNSUPPORTED,
                   "component_format '%s' is not supported (float16, float32)", component_format);
        goto done;
    }
    if (strcmp(file_format, "openexr") != 0 && strcmp(file_format, "exr") != 0) {
        st = failf(ld, find_prop(&ps, "file_format")->node, PN_ERROR_UNSUPPORTED,
                   "file_format '%s' is not supported (openexr)", file_format);
        goto done;
    }
    c->width = (uint32_t)w;
    c->height = (uint32_t)h;
    if (rf && (st = parse_rfilter(ld, rf)) != PN_OK) goto done;
    if ((st = check_unused(ld, &ps)) != PN_OK) goto done;
    st = register_id(ld, n, id, CAT_FILM, 0);
done:
    props_free(&ps);
    return st;
}

static pn_status parse_sampler(loader *ld, const xml_node *n)
{
    const char *type, *id;
    pn_status st = object_type(ld, n, &type, &id);
    if (st != PN_OK) return st;
    if (strcmp(type, "independent") != 0)
        return failf(ld, n, PN_ERROR_UNSUPPORTED, "sampler type '%s' is not supported (independent)", type);
    props ps;
    if ((st = collect(ld, n, "independent sampler", &ps)) != PN_OK) goto done;
    long long spp = ld->s->sensor.spp, seed = 0;
    if ((st = get_int(ld, &ps, "sample_count", 1, MAX_SPP, &spp)) != PN_OK ||
        (st = get_int(ld, &ps, "seed", 0, INT64_MAX, &seed)) != PN_OK || (st = check_unused(ld, &ps)) != PN_OK)
        goto done;
    ld->s->sensor.spp = (uint32_t)spp;
    ld->s->sensor.seed = (uint64_t)seed;
    st = register_id(ld, n, id, CAT_SAMPLER, 0);
done:
    props_free(&ps);
    return st;
}

static pn_status parse_sensor(loader *ld, const xml_node *n)
{
    const char *type, *id;
    pn_status st = object_type(ld, n, &type, &id);
    if (st != PN_OK) return st;
    if (ld->sensor_node)
        return failf(ld, n, PN_ERROR_UNSUPPORTED, "more than one sensor (the first is at line %u)",
                     ld->sensor_node->line);
    ld->sensor_node = n;
    if (strcmp(type, "perspective") != 0)
        return failf(ld, n, PN_ERROR_UNSUPPORTED, "sensor type '%s' is not supported (perspective)", type);
    props ps;
    if ((st = collect(ld, n, "perspective sensor", &ps)) != PN_OK) goto done;
    sensor *c = &ld->s->sensor;
    const char *axis = NULL, *focal = NULL;
    const xml_node *film, *sampler;
    if ((st = get_transform(ld, &ps, "to_world", &c->to_world)) != PN_OK ||
        (st = get_float(ld, &ps, "near_clip", &c->near_clip)) != PN_OK ||
        (st = get_float(ld, &ps, "far_clip", &c->far_clip)) != PN_OK ||
        (st = get_string(ld, &ps, "fov_axis", &axis)) != PN_OK ||
        (st = get_string(ld, &ps, "focal_length", &focal)) != PN_OK ||
        (st = take_nested(ld, &ps, CAT_FILM, &film)) != PN_OK ||
        (st = take_nested(ld, &ps, CAT_SAMPLER, &sampler)) != PN_OK)
        goto done;
    prop *pf = find_prop(&ps, "fov");
    if (pf && focal) {
        st = failf(ld, pf->node, PN_ERROR_SCENE, "the perspective sensor takes either fov or focal_length, not both");
        goto done;
    }
    if (pf) {
        if ((st = get_float(ld, &ps, "fov", &c->fov)) != PN_OK) goto done;
        c->fov_axis = 'x';
        if (axis) {
            static const char *const axes[] = {"x", "y", "diagonal", "smaller", "larger"};
            static const char codes[] = {'x', 'y', 'd', 's', 'l'};
            int found = -1;
            for (int i = 0; i < 5; ++i)
                if (str_ieq(axis, axes[i])) found = i;
            if (found < 0) {
                st = failf(ld, find_prop(&ps, "fov_axis")->node, PN_ERROR_SCENE,
                           "invalid fov_axis '%s' (x, y, diagonal, smaller, larger)", axis);
                goto done;
            }
            c->fov_axis = codes[found];
        }
        if (!(c->fov > 0.0f && c->fov < 180.0f)) {
            st = failf(ld, pf->node, PN_ERROR_SCENE, "fov %g is outside (0, 180) degrees", (double)c->fov);
            goto done;
        }
    } else {
        if (axis) {
            st = failf(ld, find_prop(&ps, "fov_axis")->node, PN_ERROR_SCENE,
                       "fov_axis needs fov (a focal length always gives a diagonal field of view)");
            goto done;
        }
        /* Mitsuba: focal length in 35 mm equivalents (36 x 24 mm film), giving
         * a diagonal field of view 2 atan(sqrt(36^2 + 24^2) / (2 f)). */
        double f = 50.0;
        if (focal) {
            char buf[64];
            size_t len = strlen(focal);
            if (len > 2 && strcmp(focal + len - 2, "mm") == 0) len -= 2;
            double v[1];
            bool ok = len < sizeof buf;
            if (ok) {
                memcpy(buf, focal, len);
                buf[len] = '\0';
                ok = parse_numbers(buf, v, 1) == 1 && v[0] > 0.0;
            }
            if (!ok) {
                st = failf(ld, find_prop(&ps, "focal_length")->node, PN_ERROR_SCENE,
                           "invalid focal_length '%s' (a positive number of mm, e.g. \"50mm\")", focal);
                goto done;
            }
            f = v[0];
        }
        c->fov = (float)(2.0 * atan(sqrt(36.0 * 36.0 + 24.0 * 24.0) / (2.0 * f)) *
                         (180.0 / 3.14159265358979323846));
        c->fov_axis = 'd';
    }
    if (!(c->near_clip > 0.0f && c->far_clip > c->near_clip)) {
        st = failf(ld, n, PN_ERROR_SCENE, "the perspective sensor needs 0 < near_clip < far_clip (got %g, %g)",
                   (double)c->near_clip, (double)c->far_clip);
        goto done;
    }
    if ((st = check_unused(ld, &ps)) != PN_OK) goto done;
    if (film && (st = parse_film(ld, film)) != PN_OK) goto done;
    if (sampler && (st = parse_sampler(ld, sampler)) != PN_OK) goto done;
    st = register_id(ld, n, id, CAT_SENSOR, 0);
done:
    props_free(&ps);
    return st;
}

/* ---- integrators ------------------------------------------------------------ */
/* The string value s (NULL: the property is absent, *out is kept) of property
 * `name` as an index into names[count]; an unknown value is an error that
 * lists the valid ones. */
static pn_status parse_mode(loader *ld, props *ps, const char *name, const char *s, const char *const *names,
                            int count, int *out)
{
    if (!s) return PN_OK;
    for (int i = 0; i < count; ++i)
        if (strcmp(s, names[i]) == 0) {
            *out = i;
            return PN_OK;
        }
    char list[256];
    size_t len = 0;
    list[0] = '\0';
    for (int i = 0; i < count && len < sizeof list; ++i)
        len += (size_t)snprintf(list + len, sizeof list - len, "%s%s", i ? ", " : "", names[i]);
    return failf(ld, find_prop(ps, name)->node, PN_ERROR_SCENE, "invalid %s '%s' (%s)", name, s, list);
}

static pn_status parse_integrator(loader *ld, const xml_node *n)
{
    const char *type, *id;
    pn_status st = object_type(ld, n, &type, &id);
    if (st != PN_OK) return st;
    if (ld->integrator_node)
        return failf(ld, n, PN_ERROR_SCENE, "more than one integrator (the first is at line %u)",
                     ld->integrator_node->line);
    ld->integrator_node = n;
    int kind = -1;
    for (int k = 0; k < INTEGRATOR_KIND_COUNT; ++k)
        if (strcmp(type, integrator_kind_names[k]) == 0) kind = k;
    if (kind < 0)
        return failf(ld, n, PN_ERROR_UNSUPPORTED,
                     "integrator type '%s' is not supported (path, direct, prb_projective, "
                     "direct_projective)",
                     type);
    char what[64];
    snprintf(what, sizeof what, "%s integrator", type);
    props ps;
    if ((st = collect(ld, n, what, &ps)) != PN_OK) goto done;
    integrator *it = &ld->s->integrator;
    integrator_set_defaults(it, (integrator_kind)kind);
    if ((st = get_bool(ld, &ps, "hide_emitters", &it->hide_emitters)) != PN_OK) goto done;
    switch ((integrator_kind)kind) {
    case INTEGRATOR_PATH:
    case INTEGRATOR_PRB_PROJECTIVE:
    case INTEGRATOR_DIRECT_PROJECTIVE: {
        long long md = it->max_depth, rr = it->rr_depth;
        if ((st = get_int(ld, &ps, "max_depth", -1, INT32_MAX, &md)) != PN_OK ||
            (st = get_int(ld, &ps, "rr_depth", 0, INT32_MAX, &rr)) != PN_OK)
            goto done;
        it->max_depth = (int)md;
        it->rr_depth = (int)rr;
        if (kind == INTEGRATOR_PATH) break;
        /* Mitsuba's direct_projective reads the path settings but always
         * renders direct light: max_depth = rr_depth = 2. */
        if (kind == INTEGRATOR_DIRECT_PROJECTIVE) it->max_depth = it->rr_depth = 2;
        long long v;
        int64_t *spps[3] = {&it->sppc, &it->sppp, &it->sppi};
        static const char *const spp_names[3] = {"sppc", "sppp", "sppi"};
        for (int i = 0; i < 3; ++i) {
            v = -1;
            if ((st = get_int(ld, &ps, spp_names[i], 0, MAX_SPP, &v)) != PN_OK) goto done;
            *spps[i] = v;
        }
        v = it->proj_seed_spp;
        if ((st = get_int(ld, &ps, "proj_seed_spp", 0, MAX_SPP, &v)) != PN_OK) goto done;
        it->proj_seed_spp = v;
        if ((st = get_bool(ld, &ps, "guiding_proj", &it->guiding_proj)) != PN_OK) goto done;
        /* penumbra's grid guiding settings */
        static const char *const res_names[3] = {"grid_res_x", "grid_res_y", "grid_res_z"};
        for (int i = 0; i < 3; ++i) {
            v = 0;
            if ((st = get_int(ld, &ps, res_names[i], 0, 1 << 20, &v)) != PN_OK) goto done;
            it->grid_res[i] = (uint32_t)v;
        }
        v = it->grid_spc;
        if ((st = get_int(ld, &ps, "grid_spc", 1, 1 << 16, &v)) != PN_OK) goto done;
        it->grid_spc = (uint32_t)v;
        if ((st = get_float(ld, &ps, "guiding_mix", &it->guiding_mix)) != PN_OK) goto done;
        if (!(it->guiding_mix > 0.0f && it->guiding_mix <= 1.0f)) {
            st = failf(ld, find_prop(&ps, "guiding_mix")->node, PN_ERROR_SCENE,
                       "guiding_mix must be in (0, 1]: a guided density needs a uniform part");
            goto done;
        }
        v = it->proj_walk_steps;
        if ((st = get_int(ld, &ps, "proj_walk_steps", 1, 10000, &v)) != PN_OK) goto done;
        it->proj_walk_steps = (int)v;
        v = it->octree_leaf_spp;
        if ((st = get_int(ld, &ps, "octree_leaf_spp", 1, 4096, &v)) != PN_OK) goto done;
        it->octree_leaf_spp = (uint32_t)v;
        if ((st = get_float(ld, &ps, "octree_point_threshold", &it->octree_point_threshold)) != PN_OK) goto done;
        if (!(it->octree_point_threshold >= 0.0f && isfinite(it->octree_point_threshold))) {
            st = failf(ld, find_prop(&ps, "octree_point_threshold")->node, PN_ERROR_SCENE,
                       "octree_point_threshold must be a finite number >= 0");
            goto done;
        }
        if ((st = get_float(ld, &ps, "octree_grid_share", &it->octree_grid_share)) != PN_OK) goto done;
        if (!(it->octree_grid_share >= 0.0f && it->octree_grid_share < 1.0f)) {
            st = failf(ld, find_prop(&ps, "octree_grid_share")->node, PN_ERROR_SCENE,
                       "octree_grid_share must be in [0, 1): the octree needs a share of the samples");
            goto done;
        }
        const char *guiding = NULL, *seed = NULL, *pmode = NULL;
        if ((st = get_string(ld, &ps, "guiding", &guiding)) != PN_OK ||
            (st = get_string(ld, &ps, "project_seed", &seed)) != PN_OK ||
            (st = get_string(ld, &ps, "proj_mode", &pmode)) != PN_OK)
            goto done;
        int g = (int)it->guiding, sd = (int)it->project_seed, pm = (int)it->proj_mode;
        if ((st = parse_mode(ld, &ps, "guiding", guiding, guiding_mode_names, GUIDING_MODE_COUNT, &g)) != PN_OK ||
            (st = parse_mode(ld, &ps, "project_seed", seed, proj_seed_mode_names, PROJ_SEED_MODE_COUNT, &sd)) != PN_OK ||
            (st = parse_mode(ld, &ps, "proj_mode", pmode, proj_mode_names, PROJ_MODE_COUNT, &pm)) != PN_OK)
            goto done;
        it->guiding = (guiding_mode)g;
        it->project_seed = (proj_seed_mode)sd;
        it->proj_mode = (proj_mode)pm;
        break;
    }
    case INTEGRATOR_DIRECT: {
        long long shading = 1, es = -1, bs = -1;
        if ((st = get_int(ld, &ps, "shading_samples", 0, MAX_SPP, &shading)) != PN_OK ||
            (st = get_int(ld, &ps, "emitter_samples", 0, MAX_SPP, &es)) != PN_OK ||
            (st = get_int(ld, &ps, "bsdf_samples", 0, MAX_SPP, &bs)) != PN_OK)
            goto done;
        it->emitter_samples = (uint32_t)(es >= 0 ? es : shading);
        it->bsdf_samples = (uint32_t)(bs >= 0 ? bs : shading);
        it->max_depth = 2;
        break;
    }
    case INTEGRATOR_KIND_COUNT:
        break;
    }
    if ((st = check_unused(ld, &ps)) != PN_OK) goto done;
    st = register_id(ld, n, id, CAT_INTEGRATOR, 0);
done:
    props_free(&ps);
    return st;
}

/* ---- the scene ------------------------------------------------------------- */
/* Accepts "3.x.y" and "2.x[.y]" like Mitsuba 3 (older files use other property
 * names and would need Mitsuba's upgrade step). */
static pn_status check_version(loader *ld, const xml_node *root)
{
    const char *v = xml_attr_get(root, "version");
    if (!v)
        return failf(ld, root, PN_ERROR_SCENE, "<scene> needs a version attribute (e.g. version=\"3.0.0\")");
    long parts[3] = {0, 0, 0};
    int count = 0;
    const char *p = v;
    bool ok = true;
    while (ok && count < 3) {
        if (!(*p >= '0' && *p <= '9')) {
            ok = false;
            break;
        }
        long x = 0;
        while (*p >= '0' && *p <= '9' && x < 100000) x = x * 10 + (*p++ - '0');
        parts[count++] = x;
        if (*p == '.') ++p;
        else break;
    }
    if (!ok || *p != '\0')
        return failf(ld, root, PN_ERROR_SCENE, "invalid scene version '%s' (expected e.g. \"3.0.0\")", v);
    if (parts[0] != 2 && parts[0] != 3)
        return failf(ld, root, PN_ERROR_UNSUPPORTED,
                     "scene version '%s' is not supported (Mitsuba 2.x and 3.x scenes are read)", v);
    return PN_OK;
}

static pn_status load_root(loader *ld, const xml_node *root)
{
    if (strcmp(root->tag, "scene") != 0)
        return failf(ld, root, PN_ERROR_SCENE, "the root element must be <scene>, not <%s>", root->tag);
    static const char *const allowed[] = {"version", NULL};
    pn_status st;
    if ((st = check_attrs(ld, root, allowed)) != PN_OK || (st = check_version(ld, root)) != PN_OK) return st;
    sensor_set_defaults(&ld->s->sensor);
    integrator_set_defaults(&ld->s->integrator, INTEGRATOR_PATH);
    for (uint32_t i = 0; i < root->child_count; ++i) {
        const xml_node *c = root->children[i];
        const char *tag = c->tag;
        int32_t dummy;
        if (strcmp(tag, "default") == 0) continue;
        if ((st = check_unsupported_tag(ld, c)) != PN_OK) return st;
        int cat = category_of(tag);
        switch (cat) {
        case CAT_SHAPE: st = parse_shape(ld, c); break;
        case CAT_BSDF: st = parse_bsdf(ld, c, &dummy); break;
        case CAT_EMITTER: st = parse_emitter(ld, c, PN_NONE); break;
        case CAT_TEXTURE: st = parse_texture(ld, c, &dummy); break;
        case CAT_SENSOR: st = parse_sensor(ld, c); break;
        case CAT_INTEGRATOR: st = parse_integrator(ld, c); break;
        case CAT_FILM:
        case CAT_SAMPLER:
        case CAT_RFILTER:
            st = failf(ld, c, PN_ERROR_SCENE, "<%s> must be nested in a %s", tag,
                       cat == CAT_RFILTER ? "<film>" : "<sensor>");
            break;
        default:
            if (is_value_tag(tag) || strcmp(tag, "transform") == 0 || strcmp(tag, "ref") == 0)
                st = failf(ld, c, PN_ERROR_SCENE, "<%s> cannot appear directly in <scene>", tag);
            else
                st = failf(ld, c, PN_ERROR_SCENE, "unknown element <%s> in <scene>", tag);
            break;
        }
        if (st != PN_OK) return st;
    }
    return PN_OK;
}

static bool tparam_ok(const scene *s, tparam t)
{
    return t.tex == PN_NONE || (t.tex >= 0 && (uint32_t)t.tex < s->texture_count);
}

/* Cross-reference checks on the finished scene: every index in range. */
static pn_status check_scene(loader *ld)
{
    const scene *s = ld->s;
    for (uint32_t i = 0; i < s->shape_count; ++i) {
        const shape *sh = &s->shapes[i];
        if (sh->bsdf < 0 || (uint32_t)sh->bsdf >= s->bsdf_count)
            return pn_error(ld->err, PN_ERROR_INTERNAL, "%s: shape %u has no bsdf", ld->file, i);
        if (sh->emitter != PN_NONE &&
            (sh->emitter < 0 || (uint32_t)sh->emitter >= s->emitter_count || s->emitters[sh->emitter].shape != (int32_t)i))
            return pn_error(ld->err, PN_ERROR_INTERNAL, "%s: shape %u has an invalid emitter", ld->file, i);
    }
    for (uint32_t i = 0; i < s->bsdf_count; ++i) {
        const bsdf *b = &s->bsdfs[i];
        if (!tparam_ok(s, b->reflectance) || !tparam_ok(s, b->specular_reflectance) ||
            !tparam_ok(s, b->specular_transmittance) || !tparam_ok(s, b->alpha))
            return pn_error(ld->err, PN_ERROR_INTERNAL, "%s: bsdf %u has an invalid texture", ld->file, i);
    }
    for (uint32_t i = 0; i < s->emitter_count; ++i) {
        const emitter *e = &s->emitters[i];
        bool ok = tparam_ok(s, e->radiance) && (e->tex == PN_NONE || (e->tex >= 0 && (uint32_t)e->tex < s->texture_count));
        if (e->kind == EMITTER_AREA)
            ok = ok && e->shape >= 0 && (uint32_t)e->shape < s->shape_count && s->shapes[e->shape].emitter == (int32_t)i;
        if (e->kind == EMITTER_ENVMAP) ok = ok && e->tex != PN_NONE;
        if (!ok) return pn_error(ld->err, PN_ERROR_INTERNAL, "%s: emitter %u has an invalid index", ld->file, i);
    }
    return PN_OK;
}

static pn_status load_text(scene *out, const char *text, size_t len, const char *file, const char *base_dir,
                           const pn_define *defines, size_t define_count, errbuf *err)
{
    loader ld;
    memset(&ld, 0, sizeof ld);
    ld.s = out;
    ld.file = file;
    ld.base_dir = base_dir;
    ld.err = err;
    xml_node *root = NULL;
    pn_status st = xml_parse(text, len, file, defines, define_count, &root, err);
    if (st == PN_OK) st = load_root(&ld, root);
    if (st == PN_OK) st = check_scene(&ld);
    if (st == PN_OK) {
        out->env_emitter = PN_NONE;
        for (uint32_t i = 0; i < out->emitter_count; ++i)
            if (out->emitters[i].kind == EMITTER_CONSTANT || out->emitters[i].kind == EMITTER_ENVMAP)
                out->env_emitter = (int32_t)i;
    }
    xml_free(root);
    for (uint32_t i = 0; i < ld.id_count; ++i) free(ld.ids[i].id);
    free(ld.ids);
    if (st != PN_OK) scene_clear(out);
    return st;
}

pn_status scene_load_xml_string(scene *out, const char *xml, const char *base_dir, const pn_define *defines,
                                size_t define_count, errbuf *err)
{
    errbuf local;
    if (!err) err = &local;
    if (!out || !xml || (define_count && !defines))
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "scene_load_xml_string: NULL argument");
    return load_text(out, xml, strlen(xml), "<string>", base_dir, defines, define_count, err);
}

pn_status scene_load_xml_file(scene *out, const char *path, const pn_define *defines, size_t define_count,
                              errbuf *err)
{
    errbuf local;
    if (!err) err = &local;
    if (!out || !path || (define_count && !defines))
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "scene_load_xml_file: NULL argument");
    FILE *f = fopen(path, "rb");
    if (!f) return pn_error(err, PN_ERROR_IO, "cannot open scene file '%s': %s", path, strerror(errno));
    char *text = NULL;
    size_t len = 0, cap = 0;
    pn_status st = PN_OK;
    for (;;) {
        if (len + 65536 + 1 > cap) {
            size_t ncap = cap ? 2 * cap : 65536 * 2;
            char *t = realloc(text, ncap);
            if (!t) {
                st = pn_error(err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory reading the scene", path);
                break;
            }
            text = t;
            cap = ncap;
        }
        size_t got = fread(text + len, 1, 65536, f);
        len += got;
        if (got < 65536) {
            if (ferror(f)) st = pn_error(err, PN_ERROR_IO, "cannot read scene file '%s'", path);
            break;
        }
    }
    fclose(f);
    if (st != PN_OK) {
        free(text);
        return st;
    }
    text[len] = '\0';
    /* Relative names resolve against the scene file's folder. */
    char *dir = NULL;
    const char *slash = strrchr(path, '/');
    if (slash) {
        size_t n = slash == path ? 1 : (size_t)(slash - path);
        dir = malloc(n + 1);
        if (!dir) {
            free(text);
            return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", path);
        }
        memcpy(dir, path, n);
        dir[n] = '\0';
    }
    st = load_text(out, text, len, path, dir, defines, define_count, err);
    free(text);
    free(dir);
    if (st == PN_OK && !(out->path = dup_str(path))) {
        scene_clear(out);
        st = pn_error(err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", path);
    }
    return st;
}
