/* Curves as Mitsuba 3's bsplinecurve and linearcurve and as Embree 3's round
 * curves intersect them (docs/derivatives.md, "Curves"):
 *   - a B-spline segment is the tube of circles of radius r(v) centred on
 *     C(v) in the planes perpendicular to C'(v) (Embree's sweep solves
 *     (p - C(v)).C'(v) = 0 and |p - C(v)| = r(v)), open at the curve's ends;
 *   - a linear segment is the envelope of the spheres of radius r(v) centred
 *     on C(v) (a cone touching the end spheres), closed by those spheres.
 * uv follows Mitsuba: u = atan2(rot.q, rad.q) / 2pi around the centre line
 * (curve_local_frame), v = (segment + local v) / segment_count along the
 * shape's segments. */
#include <string.h>

#include "shapes/curve.h"
#include "shapes/kinds.h"

bool curve_commit(shape *sh)
{
    /* Curves are not area-sampled (an area emitter on a curve is reached by
     * BSDF sampling only), so no area is kept. */
    sh->area = 0.0f;
    sh->has_derived = true;
    return true;
}

/* ---- the hit --------------------------------------------------------------- */

/* What a hit's construction and its derivatives share. */
typedef struct curve_frame {
    curve_eval e;      /* the segment at v */
    uint32_t seg;
    float v;           /* local parameter of the hit's circle (B-spline) or sphere (linear) */
    bool clamped;      /* linear: the hit is on an end sphere (v held at 0 or 1) */
    vec3 p, q;         /* the hit on the surface and q = p - C(v) */
    float qlen;
    vec3 n;            /* unit outward normal (before flip_normals) */
    vec3 nn;           /* B-spline: the unnormalised normal N = A q - r r' C' */
    float nlen, a;     /* |N| and A = |C'|^2 - q.C'' */
    vec3 t, rot, rad;  /* unit tangent of the centre line and Mitsuba's frame around it */
    float glen;        /* |z - t (t.z)|: 0 where rot is the fixed fallback */
    float c1len;
} curve_frame;

/* The local parameter of the sphere of a linear segment that p touches:
 * the stationary point of |p - C(v)| - r(v), clamped to [0, 1] (an end
 * sphere). With w = p - P0, a = w.D, L2 = |D|^2 (D = P1 - P0), h2 the
 * squared distance of p from the axis and x = (p - C(v)).D:
 * x = -r' |p - C(v)| gives x = -r' sqrt(h2) / sqrt(1 - r'^2 / L2) and
 * v = (a - x) / L2. */
static float linear_param(const shape *sh, uint32_t seg, vec3 p, bool *clamped)
{
    uint32_t i = sh->segments[seg];
    vec3 p0 = curve_cp_pos(sh, i), dd = v3_sub(curve_cp_pos(sh, i + 1), p0);
    float r1 = curve_cp_radius(sh, i + 1) - curve_cp_radius(sh, i);
    float l2 = v3_length2(dd);
    vec3 w = v3_sub(p, p0);
    float a = v3_dot(w, dd);
    float v;
    if (!(l2 > r1 * r1)) {
        v = r1 > 0.0f ? 1.0f : 0.0f; /* one end sphere holds the other */
    } else {
        float h2 = fmaxf(v3_length2(w) - a * a / l2, 0.0f);
        float x = -r1 * sqrtf(h2) / sqrtf(1.0f - r1 * r1 / l2);
        v = (a - x) / l2;
    }
    *clamped = !(v > 0.0f && v < 1.0f);
    return clampf(v, 0.0f, 1.0f);
}

/* The frame of the point p on segment seg at local parameter v (refined by
 * the caller); false where the normal is not defined. */
static bool curve_frame_at(const shape *sh, uint32_t seg, float v, bool clamped, vec3 p, curve_frame *f)
{
    memset(f, 0, sizeof *f);
    f->seg = seg;
    f->v = v;
    f->clamped = clamped;
    curve_segment_eval(sh, seg, v, &f->e);
    const curve_eval *e = &f->e;
    f->c1len = v3_length(e->c1);
    if (!(f->c1len > 0.0f)) return false;
    f->t = v3_scale(e->c1, 1.0f / f->c1len);
    vec3 q = v3_sub(p, e->c);
    if (!sh->curve_linear) q = v3_fma(q, f->t, -v3_dot(q, f->t)); /* in the circle's plane */
    float ql = v3_length(q);
    if (!(ql > 0.0f) || !(e->r > 0.0f)) return false;
    /* Re-project onto the surface: removes the error of o + t d. */
    f->q = v3_scale(q, e->r / ql);
    f->qlen = e->r;
    f->p = v3_add(e->c, f->q);
    if (sh->curve_linear) {
        f->n = v3_scale(q, 1.0f / ql);
    } else {
        f->a = v3_length2(e->c1) - v3_dot(f->q, e->c2);
        f->nn = v3_sub(v3_scale(f->q, f->a), v3_scale(e->c1, e->r * e->r1));
        f->nlen = v3_length(f->nn);
        if (!(f->nlen > 0.0f) || !(f->a > 0.0f)) return false;
        f->n = v3_scale(f->nn, 1.0f / f->nlen);
    }
    vec3 g = v3(-f->t.x * f->t.z, -f->t.y * f->t.z, 1.0f - f->t.z * f->t.z);
    f->glen = v3_length(g) > 1e-12f ? v3_length(g) : 0.0f;
    curve_local_frame(f->t, &f->rot, &f->rad);
    return true;
}

/* Newton on f(v) = (p - C(v)).C'(v) = 0 (the circle through p), from the
 * tracer's v: f'(v) = -|C'|^2 + (p - C).C''. */
static float bspline_param(const shape *sh, uint32_t seg, vec3 p, float v)
{
    v = clampf(v, 0.0f, 1.0f);
    for (int it = 0; it < 8; ++it) {
        curve_eval e;
        curve_segment_eval(sh, seg, v, &e);
        vec3 q = v3_sub(p, e.c);
        float fv = -v3_length2(e.c1) + v3_dot(q, e.c2);
        if (!(fv < 0.0f)) break;
        float step = v3_dot(q, e.c1) / fv;
        float nv = clampf(v - step, 0.0f, 1.0f);
        if (nv == v) break;
        v = nv;
        if (fabsf(step) < 1e-7f) break;
    }
    return v;
}

static vec2 frame_uv(const shape *sh, const curve_frame *f)
{
    float u = atan2f(v3_dot(f->rot, f->q), v3_dot(f->rad, f->q)) * PN_INV_2PI;
    if (u < 0.0f) u += 1.0f;
    if (u >= 1.0f) u = 0.0f;
    return v2(u, ((float)f->seg + f->v) / (float)sh->segment_count);
}

/* The frame of hit h (from curve_fill_hit: its refined v in bary.x). */
static bool hit_frame(const shape *sh, const surface_hit *h, curve_frame *f)
{
    if (h->prim >= sh->segment_count) return false;
    bool clamped = false;
    if (sh->curve_linear) linear_param(sh, h->prim, h->p, &clamped);
    return curve_frame_at(sh, h->prim, h->bary.x, clamped, h->p, f);
}

void curve_fill_hit(const shape *sh, vec3 o, vec3 d, float t, uint32_t prim, vec2 bary, surface_hit *h)
{
    vec3 p = v3_fma(o, d, t);
    h->p = p;
    h->ng = h->ns = v3s(0.0f);
    h->uv = v2(0.0f, 0.0f);
    if (prim >= sh->segment_count) return;
    bool clamped = false;
    float v = sh->curve_linear ? linear_param(sh, prim, p, &clamped) : bspline_param(sh, prim, p, bary.x);
    h->bary = v2(v, 0.0f);
    curve_frame f;
    if (!curve_frame_at(sh, prim, v, clamped, p, &f)) return;
    h->p = f.p;
    h->ng = h->ns = sh->flip_normals ? v3_neg(f.n) : f.n;
    h->uv = frame_uv(sh, &f);
}

void curve_point_hit(const shape *sh, int32_t si, uint32_t seg, float v, vec3 p, surface_hit *h)
{
    memset(h, 0, sizeof *h);
    h->shape = si;
    h->prim = seg;
    h->t = 1.0f;
    h->p = p;
    h->bary = v2(v, 0.0f);
    if (seg >= sh->segment_count) return;
    bool clamped = false;
    if (sh->curve_linear) linear_param(sh, seg, p, &clamped);
    curve_frame f;
    if (!curve_frame_at(sh, seg, v, clamped, p, &f)) return;
    h->p = f.p;
    h->ng = h->ns = sh->flip_normals ? v3_neg(f.n) : f.n;
    h->uv = frame_uv(sh, &f);
}

/* ---- derivatives of a hit ---------------------------------------------------
 * Tangents enter through the ray (o', d') and through the segment at the
 * hit's fixed v: c' = sum_k w_k P_k', c1' = sum_k w1_k P_k', c2' (with w2),
 * rr' = sum_k w_k r_k', rr1' = sum_k w1_k r_k' (curve_dot). With
 * y = o' + t d' and p' = y + t' d:
 *
 * B-spline (circles perpendicular to C'): the hit solves
 *   f = (p - C(v)).C'(v) = 0,   g = (|p - C(v)|^2 - r(v)^2)/2 = 0
 * for (t, v). Differentiating, with q = p - C, A = |C'|^2 - q.C'':
 *   (C'.d) t' - A v'      = -(C'.y - c'.C' + q.c1')
 *   (q.d) t' - r r' v'    = -(q.y - q.c' - r rr')
 * whose determinant is N.d, N = A q - r r' C' the (unnormalised) normal, the
 * gradient of g once v is eliminated with f. The normal's tangent follows
 * from N with every factor moving totally: C -> c' + C' v', C' -> c1' +
 * C'' v', C'' -> c2' + C''' v', r -> rr' + r' v', r' -> rr1' + r'' v':
 *   N' = A' q + A q' - (r' rtot' + r r1tot') C' - r r' C1tot',
 *   A' = 2 C'.C1tot' - q'.C'' - q.C2tot',   n' = (N' - n (n.N')) / |N|.
 *
 * Linear (sphere envelope): the hit solves G = |p - C(v)| - r(v) = 0 at the
 * stationary v (dG/dv = 0) or at a clamped end (v' = 0), so in both cases
 *   n.(p' - c') - rr' = 0  ->  t' = (n.c' + rr' - n.y) / (n.d),
 * and v' (inside the segment) from S = q.D + r'|q| = 0 (D = C', r' const):
 *   v' = ((p' - c').(D + r' n) + q.c1' + rr1' |q|) / (|D|^2 - r'^2),
 *   q' = p' - c' - D v',   n' = (q' - n (n.q')) / |q|.
 *
 * uv: u = atan2(y_, x_) / 2pi with x_ = rad.q, y_ = rot.q, rot = g/|g|,
 * g = z - T (T.z), rad = rot x T, T = C'/|C'|:
 *   T' = (C1tot' - T (T.C1tot')) / |C'|,  g' = -(T' (T.z) + T (T'.z)),
 *   rot' = (g' - rot (rot.g')) / |g|,  rad' = rot' x T + rot x T',
 *   u' = (x_ y_' - y_ x_') / (x_^2 + y_^2) / 2pi,   v_uv' = v' / segment_count.
 * A grazing hit (N.d = 0 or n.d = 0) has no defined motion: zero tangents. */

typedef struct curve_dot {
    vec3 o, d, c, c1, c2;
    float r, r1;
} curve_dot;

typedef struct curve_hit_dot {
    float t, v;
    vec3 p, n;
    vec2 uv;
} curve_hit_dot;

/* The linear map above: in -> out (out zero and false at a grazing hit). */
static bool frame_tangent(const shape *sh, const curve_frame *f, float t, vec3 d, const curve_dot *in,
                          curve_hit_dot *out)
{
    memset(out, 0, sizeof *out);
    const curve_eval *e = &f->e;
    vec3 y = v3_fma(in->o, in->d, t);
    vec3 q = f->q;
    float vd = 0.0f;
    vec3 qd, nd;
    if (sh->curve_linear) {
        float ndir = v3_dot(f->n, d);
        float inv = 1.0f / ndir;
        if (!isfinite(inv)) return false;
        out->t = (v3_dot(f->n, in->c) + in->r - v3_dot(f->n, y)) * inv;
        out->p = v3_fma(y, d, out->t);
        vec3 pc = v3_sub(out->p, in->c);
        if (!f->clamped) {
            float den = v3_length2(e->c1) - e->r1 * e->r1;
            if (den > 0.0f)
                vd = (v3_dot(pc, v3_fma(e->c1, f->n, e->r1)) + v3_dot(q, in->c1) + in->r1 * f->qlen) / den;
        }
        qd = v3_fma(pc, e->c1, -vd);
        nd = v3_scale(v3_fma(qd, f->n, -v3_dot(f->n, qd)), 1.0f / f->qlen);
    } else {
        float cd = v3_dot(e->c1, d), qdd = v3_dot(q, d);
        float gv = -e->r * e->r1, fv = -f->a;
        float det = cd * gv - fv * qdd;
        float inv = 1.0f / det;
        if (!isfinite(inv)) return false;
        float b1 = -(v3_dot(e->c1, y) - v3_dot(in->c, e->c1) + v3_dot(q, in->c1));
        float b2 = -(v3_dot(q, y) - v3_dot(q, in->c) - e->r * in->r);
        out->t = (b1 * gv - fv * b2) * inv;
        vd = (cd * b2 - qdd * b1) * inv;
        out->p = v3_fma(y, d, out->t);
        vec3 ctot = v3_fma(in->c, e->c1, vd), c1tot = v3_fma(in->c1, e->c2, vd), c2tot = v3_fma(in->c2, e->c3, vd);
        float rtot = in->r + e->r1 * vd, r1tot = in->r1 + e->r2 * vd;
        qd = v3_sub(out->p, ctot);
        float ad = 2.0f * v3_dot(e->c1, c1tot) - v3_dot(qd, e->c2) - v3_dot(q, c2tot);
        vec3 nnd = v3_add(v3_scale(q, ad), v3_scale(qd, f->a));
        nnd = v3_fma(nnd, e->c1, -(e->r1 * rtot + e->r * r1tot));
        nnd = v3_fma(nnd, c1tot, -e->r * e->r1);
        nd = v3_scale(v3_fma(nnd, f->n, -v3_dot(f->n, nnd)), 1.0f / f->nlen);
    }
    out->v = vd;
    out->n = nd;
    /* uv */
    vec3 c1tot = v3_fma(in->c1, e->c2, vd);
    vec3 tt = f->t;
    vec3 td = v3_scale(v3_fma(c1tot, tt, -v3_dot(tt, c1tot)), 1.0f / f->c1len);
    vec3 rotd = v3s(0.0f);
    if (f->glen > 0.0f) {
        vec3 gd = v3_neg(v3_add(v3_scale(td, tt.z), v3_scale(tt, td.z)));
        rotd = v3_scale(v3_fma(gd, f->rot, -v3_dot(f->rot, gd)), 1.0f / f->glen);
    }
    vec3 radd = v3_add(v3_cross(rotd, tt), v3_cross(f->rot, td));
    float xs = v3_dot(f->rad, q), ys = v3_dot(f->rot, q);
    float xsd = v3_dot(radd, q) + v3_dot(f->rad, qd), ysd = v3_dot(rotd, q) + v3_dot(f->rot, qd);
    float rho2 = xs * xs + ys * ys;
    if (rho2 > 0.0f) out->uv.x = (xs * ysd - ys * xsd) / rho2 * PN_INV_2PI;
    out->uv.y = vd / (float)sh->segment_count;
    return true;
}

/* The segment's tangents at the hit's v from the control points' tangents. */
static void segment_dot(const curve_frame *f, const float *cp_dot, curve_dot *in)
{
    const curve_eval *e = &f->e;
    for (uint32_t k = 0; k < e->n; ++k) {
        const float *c = cp_dot + 4 * (size_t)(e->first + k);
        vec3 pd = v3(c[0], c[1], c[2]);
        in->c = v3_fma(in->c, pd, e->w[k]);
        in->c1 = v3_fma(in->c1, pd, e->w1[k]);
        in->c2 = v3_fma(in->c2, pd, e->w2[k]);
        in->r += e->w[k] * c[3];
        in->r1 += e->w1[k] * c[3];
    }
}

void curve_hit_tangent(const shape *sh, const surface_hit *h, vec3 o, vec3 d, vec3 o_dot, vec3 d_dot,
                       const shape_tangent *st, hit_tangent *out)
{
    (void)o;
    memset(out, 0, sizeof *out);
    curve_frame f;
    if (!hit_frame(sh, h, &f)) return;
    curve_dot in;
    memset(&in, 0, sizeof in);
    in.o = o_dot;
    in.d = d_dot;
    if (st && st->control_points) segment_dot(&f, st->control_points, &in);
    curve_hit_dot hd;
    if (!frame_tangent(sh, &f, h->t, d, &in, &hd)) return;
    float s = sh->flip_normals ? -1.0f : 1.0f;
    out->t = hd.t;
    out->p = hd.p;
    out->ng = out->ns = v3_scale(hd.n, s);
    out->uv = hd.uv;
    out->bary = v2(hd.v, 0.0f);
}

/* The transpose of curve_hit_tangent, column by column: the map is linear in
 * the 17 numbers of curve_dot, so each unit input gives one column of its
 * Jacobian and the adjoint of that input is the column's dot product with the
 * outputs' adjoints; the segment's adjoints then spread to its control
 * points with the basis weights that segment_dot gathers them with. */
void d_curve_hit(const shape *sh, const surface_hit *h, vec3 o, vec3 d, const hit_adjoint *adj, vec3 *o_bar,
                 vec3 *d_bar, const shape_grad *g)
{
    (void)o;
    curve_frame f;
    if (!hit_frame(sh, h, &f)) return;
    float s = sh->flip_normals ? -1.0f : 1.0f;
    vec3 n_bar = v3_scale(v3_add(adj->ng, adj->ns), s);
    float bar[17];
    for (int j = 0; j < 17; ++j) {
        float x[17];
        memset(x, 0, sizeof x);
        x[j] = 1.0f;
        curve_dot in;
        in.o = v3(x[0], x[1], x[2]);
        in.d = v3(x[3], x[4], x[5]);
        in.c = v3(x[6], x[7], x[8]);
        in.c1 = v3(x[9], x[10], x[11]);
        in.c2 = v3(x[12], x[13], x[14]);
        in.r = x[15];
        in.r1 = x[16];
        curve_hit_dot hd;
        if (!frame_tangent(sh, &f, h->t, d, &in, &hd)) return;
        bar[j] = v3_dot(adj->p, hd.p) + v3_dot(n_bar, hd.n) + adj->uv.x * hd.uv.x + adj->uv.y * hd.uv.y;
    }
    if (o_bar) *o_bar = v3_add(*o_bar, v3(bar[0], bar[1], bar[2]));
    if (d_bar) *d_bar = v3_add(*d_bar, v3(bar[3], bar[4], bar[5]));
    if (!g || !g->control_points) return;
    const curve_eval *e = &f.e;
    for (uint32_t k = 0; k < e->n; ++k) {
        float *c = g->control_points + 4 * (size_t)(e->first + k);
        for (int a = 0; a < 3; ++a) c[a] += e->w[k] * bar[6 + a] + e->w1[k] * bar[9 + a] + e->w2[k] * bar[12 + a];
        c[3] += e->w[k] * bar[15] + e->w1[k] * bar[16];
    }
}
