/* Curves (bsplinecurve, linearcurve): the centre line C(v) and radius r(v)
 * of one segment at its local parameter v in [0, 1], with the derivatives
 * that hits, normals and their tangents need. A B-spline segment is the
 * uniform cubic B-spline of 4 consecutive control points, a linear one the
 * line between 2 (Mitsuba 3's and Embree's bases). Header-only so that the
 * boundary code can share it. */
#ifndef PN_SHAPES_CURVE_H
#define PN_SHAPES_CURVE_H

#include "scene/scene.h"

/* One segment evaluated at v. */
typedef struct curve_eval {
    vec3 c, c1, c2, c3;      /* C(v), C'(v), C''(v), C'''(v) */
    float r, r1, r2;         /* r(v), r'(v), r''(v) */
    float w[4], w1[4], w2[4]; /* weights of the segment's control points in C (and r), C' (and r'), C'' */
    uint32_t first, n;       /* first control point of the segment and its count (4 or 2) */
} curve_eval;

/* Basis weights of the uniform cubic B-spline at v and their first three
 * derivatives: b0 = (1-v)^3/6, b1 = (3v^3 - 6v^2 + 4)/6,
 * b2 = (-3v^3 + 3v^2 + 3v + 1)/6, b3 = v^3/6. */
static inline void curve_bspline_basis(float v, float w[4], float w1[4], float w2[4], float w3[4])
{
    float u = 1.0f - v, v2 = v * v, v3 = v2 * v;
    w[0] = u * u * u / 6.0f;
    w[1] = (3.0f * v3 - 6.0f * v2 + 4.0f) / 6.0f;
    w[2] = (-3.0f * v3 + 3.0f * v2 + 3.0f * v + 1.0f) / 6.0f;
    w[3] = v3 / 6.0f;
    w1[0] = -0.5f * u * u;
    w1[1] = 0.5f * (3.0f * v2 - 4.0f * v);
    w1[2] = 0.5f * (-3.0f * v2 + 2.0f * v + 1.0f);
    w1[3] = 0.5f * v2;
    w2[0] = u;
    w2[1] = 3.0f * v - 2.0f;
    w2[2] = 1.0f - 3.0f * v;
    w2[3] = v;
    w3[0] = -1.0f;
    w3[1] = 3.0f;
    w3[2] = -3.0f;
    w3[3] = 1.0f;
}

static inline vec3 curve_cp_pos(const shape *sh, uint32_t i)
{
    const float *c = sh->control_points + 4 * (size_t)i;
    return v3(c[0], c[1], c[2]);
}

static inline float curve_cp_radius(const shape *sh, uint32_t i) { return sh->control_points[4 * (size_t)i + 3]; }

/* Evaluates segment seg of sh at v. */
static inline void curve_segment_eval(const shape *sh, uint32_t seg, float v, curve_eval *e)
{
    float w3[4];
    e->first = sh->segments[seg];
    if (sh->curve_linear) {
        e->n = 2;
        e->w[0] = 1.0f - v;
        e->w[1] = v;
        e->w1[0] = -1.0f;
        e->w1[1] = 1.0f;
        e->w2[0] = e->w2[1] = 0.0f;
        w3[0] = w3[1] = 0.0f;
    } else {
        e->n = 4;
        curve_bspline_basis(v, e->w, e->w1, e->w2, w3);
    }
    e->c = e->c1 = e->c2 = e->c3 = v3s(0.0f);
    e->r = e->r1 = e->r2 = 0.0f;
    for (uint32_t k = 0; k < e->n; ++k) {
        vec3 p = curve_cp_pos(sh, e->first + k);
        float r = curve_cp_radius(sh, e->first + k);
        e->c = v3_fma(e->c, p, e->w[k]);
        e->c1 = v3_fma(e->c1, p, e->w1[k]);
        e->c2 = v3_fma(e->c2, p, e->w2[k]);
        e->c3 = v3_fma(e->c3, p, w3[k]);
        e->r += e->w[k] * r;
        e->r1 += e->w1[k] * r;
        e->r2 += e->w2[k] * r;
    }
}

/* Mitsuba's frame around a unit tangent T: rot is the world z axis made
 * perpendicular to T ((0, 1, 0) where T is along z), rad = rot x T. The
 * angular coordinate u = atan2(rot.q, rad.q) / 2pi of an offset q from the
 * centre line is measured in it. */
static inline void curve_local_frame(vec3 t, vec3 *rot, vec3 *rad)
{
    vec3 g = v3(-t.x * t.z, -t.y * t.z, 1.0f - t.z * t.z); /* z - t (t.z) */
    float l = v3_length(g);
    *rot = l > 1e-12f ? v3_scale(g, 1.0f / l) : v3(0.0f, 1.0f, 0.0f);
    *rad = v3_cross(*rot, t);
}

#endif
