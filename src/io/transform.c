/* <transform> elements: translate, rotate, scale, matrix and lookat
 * operations composed in document order (Mitsuba's conventions). */
#include <math.h>
#include <string.h>

#include "io/loader_internal.h"

/* x -> diag(s) x + t. */
static mat4 mat_scale_translate(vec3 s, vec3 t)
{
    mat4 m = mat4_identity();
    const float sv[3] = {s.x, s.y, s.z}, tv[3] = {t.x, t.y, t.z};
    for (int i = 0; i < 3; ++i) {
        m.m[i][i] = sv[i];
        m.m[i][3] = tv[i];
    }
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
    pn_status st = ld_check_attrs(ld, n, allowed);
    if (st != PN_OK) return st;
    vec3 p[3];
    static const char *const names[3] = {"origin", "target", "up"};
    for (int i = 0; i < 3; ++i) {
        const char *v = xml_attr_get(n, names[i]);
        /* 'up' may be left out (below) */
        if (i == 2 && (!v || !v[0])) {
            p[2] = v3(0.0f, 0.0f, 0.0f);
            continue;
        }
        if ((st = ld_need_attr(ld, n, names[i], &v)) != PN_OK) return st;
        double d[3];
        if (ld_parse_numbers(v, d, 3) != 3)
            return ld_fail(ld, n, PN_ERROR_SCENE, "invalid %s '%s' of <lookat>: expected 3 numbers",
                           names[i], v);
        p[i] = v3((float)d[0], (float)d[1], (float)d[2]);
    }
    /* Mitsuba's look_at: the camera looks along +z; columns are (left, up',
     * dir, origin) with left = normalize(cross(up, dir)), up' = cross(dir, left). */
    vec3 d = v3_sub(p[1], p[0]);
    if (v3_length(d) == 0.0f)
        return ld_fail(ld, n, PN_ERROR_SCENE, "degenerate <lookat>: origin and target coincide");
    vec3 dir = v3_normalize(d);
    /* as Mitsuba: without 'up' (or with a zero one), the first tangent of
     * the frame around the viewing direction */
    if (p[2].x == 0.0f && p[2].y == 0.0f && p[2].z == 0.0f) p[2] = frame_from_normal(dir).s;
    vec3 left = v3_cross(p[2], dir);
    if (!(v3_length(left) > 1e-6f * v3_length(p[2])) || v3_length(p[2]) == 0.0f)
        return ld_fail(ld, n, PN_ERROR_SCENE, "degenerate <lookat>: 'up' is parallel to the viewing "
                                            "direction");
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
    pn_status st = ld_no_children(ld, n);
    if (st != PN_OK) return st;
    const char *tag = n->tag;
    if (strcmp(tag, "translate") == 0 || strcmp(tag, "scale") == 0) {
        /* value="s" is a uniform scale; a translation takes three numbers. */
        static const char *const allowed[] = {"value", "x", "y", "z", NULL};
        bool scale = tag[0] == 's';
        vec3 v;
        if ((st = ld_check_attrs(ld, n, allowed)) != PN_OK ||
            (st = ld_read_xyz(ld, n, scale ? 1.0f : 0.0f, scale, &v)) != PN_OK)
            return st;
        *out = scale ? mat_scale_translate(v, v3s(0.0f)) : mat_scale_translate(v3s(1.0f), v);
    } else if (strcmp(tag, "rotate") == 0) {
        static const char *const allowed[] = {"value", "x", "y", "z", "angle", NULL};
        vec3 axis;
        const char *angle;
        double deg = 0.0;
        if ((st = ld_check_attrs(ld, n, allowed)) != PN_OK || (st = ld_read_xyz(ld, n, 0.0f, false, &axis)) != PN_OK ||
            (st = ld_need_attr(ld, n, "angle", &angle)) != PN_OK ||
            (st = ld_attr_number(ld, n, "angle", angle, &deg)) != PN_OK)
            return st;
        if (v3_length(axis) == 0.0f) return ld_fail(ld, n, PN_ERROR_SCENE, "<rotate> with a zero axis");
        *out = mat_rotate(axis, deg);
    } else if (strcmp(tag, "matrix") == 0) {
        static const char *const allowed[] = {"value", NULL};
        const char *v;
        if ((st = ld_check_attrs(ld, n, allowed)) != PN_OK || (st = ld_need_attr(ld, n, "value", &v)) != PN_OK)
            return st;
        double d[16];
        int c = ld_parse_numbers(v, d, 16);
        mat4 m = mat4_identity();
        if (c == 16) {
            for (int i = 0; i < 16; ++i) m.m[i / 4][i % 4] = (float)d[i];
            if (m.m[3][0] != 0.0f || m.m[3][1] != 0.0f || m.m[3][2] != 0.0f || m.m[3][3] != 1.0f)
                return ld_fail(ld, n, PN_ERROR_UNSUPPORTED,
                               "projective <matrix> (last row must be 0 0 0 1)");
        } else if (c == 9) {
            for (int i = 0; i < 9; ++i) m.m[i / 3][i % 3] = (float)d[i];
        } else {
            return ld_fail(ld, n, PN_ERROR_SCENE, "invalid <matrix> value '%s': expected 16 or 9 numbers", v);
        }
        *out = m;
    } else if (strcmp(tag, "lookat") == 0) {
        return parse_lookat(ld, n, out);
    } else {
        return ld_fail(ld, n, PN_ERROR_SCENE,
                       "<%s> is not a transform operation (translate, rotate, scale, matrix, lookat)", tag);
    }
    return PN_OK;
}

pn_status ld_parse_transform(loader *ld, const xml_node *n, mat4 *out)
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
                return ld_fail(ld, n, PN_ERROR_SCENE, "<transform name=\"%s\"> is not finite",
                               xml_attr_get(n, "name"));
    *out = m;
    return PN_OK;
}

