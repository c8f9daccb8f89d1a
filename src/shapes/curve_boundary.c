/* The boundary terms of curves (shapes/shape_boundary.h), for B-splines:
 * the primary term's silhouettes seen from the camera, which are
 *   - the tube's contour (the paper's interior term seen from a point): on
 *     each segment and each side of the tube, the points where the normal is
 *     perpendicular to the view ray, found at a fixed curve parameter v by
 *     bisection over the azimuth (the paper's section 5.3), with the surface
 *     normal as boundary normal;
 *   - the rims of the open ends (a perimeter term): the end circles, where
 *     the tube's outside faces the camera (beyond the rim the ray passes into
 *     the open end, whose inside is culled, and sees what lies behind).
 * and the piece of the boundary sample space that the indirect term samples:
 * half of it the tube's surface (uniform in the curve parameter and the
 * azimuth, a tangent direction uniform in angle: the interior term, with the
 * normal curvature |kappa(d)| as foreshortening), half the rims with
 * directions uniform over the hemisphere where the outside faces the sensor
 * (the perimeter term, foreshortening |t x d|). A tangent line along which
 * the tube curves toward the line (kappa(d) < 0: a saddle direction on the
 * inner side of a bend) runs inside the tube on both sides of x_b and is no
 * silhouette: such samples, and such contour points, have zero value.
 * Linear curves have no boundary sample space yet; curve_boundary_gaps
 * reports them and a derivative render that would need them fails. The tube
 * is Embree's (shapes/curve.c): circles of radius r(v) perpendicular to
 * C'(v), normal N = A q - r r' C'. */
#include <math.h>
#include <string.h>

#include "math/warp.h"
#include "penumbra/penumbra.h"
#include "shapes/boundary_kinds.h"
#include "shapes/curve.h"
#include "shapes/kinds.h"

/* Step of the central difference that gives the contour's tangent and speed
 * (in the local parameter): truncation ~1e-6 of the speed, float rounding of
 * the bisected azimuth ~1e-5 of the radius over the step. */
#define CONTOUR_DV 2e-3f

/* Curves also leave delta lights' shadows out (render/delta_shadow.h
 * samples mesh and sphere silhouettes only: the contour seen from a light
 * has not been validated for curves); the bit counts where such a light is. */
uint32_t curve_boundary_gaps(const shape *sh)
{
    return (sh->curve_linear ? PN_GAP_CURVE_PRIMARY | PN_GAP_CURVE_INDIRECT : 0u) | PN_GAP_POINT_SHADOWS;
}

/* Weight along u.x: the tube's area, roughly (2 pi r |chord| per segment). */
pn_status curve_bspace_build(bshape *b, const shape *sh, double *weight, errbuf *err)
{
    (void)err;
    *weight = 0.0;
    if (sh->curve_linear) return PN_OK;
    b->as.curve_items = 2u * sh->segment_count + 2u * sh->curve_count;
    double w = 0.0;
    for (uint32_t k = 0; k < sh->segment_count; ++k) {
        curve_eval e0, e1;
        curve_segment_eval(sh, k, 0.0f, &e0);
        curve_segment_eval(sh, k, 1.0f, &e1);
        w += 2.0 * 3.14159265358979 * 0.5 * (double)(e0.r + e1.r) * (double)v3_length(v3_sub(e1.c, e0.c));
    }
    *weight = w;
    return PN_OK;
}

/* The tube around segment seg at (v, azimuth th) with its first partial
 * derivatives: the point, the normal and their derivatives along th and v
 * (the frame rot, rad turning with the tangent: T' = (C'' - T (T.C''))/|C'|,
 * g = z - T (T.z), rot' = (g' - rot (rot.g'))/|g|, rad' = rot' x T + rot x T'),
 * for the area element |p_v x p_th| and the normal curvature. */
typedef struct tube_geo {
    curve_eval e;
    vec3 rr, p, n;
    vec3 p_th, p_v, n_th, n_v;
} tube_geo;

static bool tube_geo_at(const shape *sh, uint32_t seg, float v, float th, tube_geo *g)
{
    curve_eval *e = &g->e;
    curve_segment_eval(sh, seg, v, e);
    float l1 = v3_length(e->c1);
    if (!(l1 > 0.0f) || !(e->r > 0.0f)) return false;
    vec3 t = v3_scale(e->c1, 1.0f / l1), rot, rad;
    curve_local_frame(t, &rot, &rad);
    vec3 gz = v3(-t.x * t.z, -t.y * t.z, 1.0f - t.z * t.z);
    float glen = v3_length(gz);
    float cs = cosf(th), sn = sinf(th);
    vec3 rr = v3_add(v3_scale(rad, cs), v3_scale(rot, sn)), rth = v3_sub(v3_scale(rot, cs), v3_scale(rad, sn));
    vec3 t1 = v3_scale(v3_fma(e->c2, t, -v3_dot(t, e->c2)), 1.0f / l1);
    vec3 rot1 = v3s(0.0f);
    if (glen > 1e-12f) {
        vec3 g1 = v3_neg(v3_add(v3_scale(t1, t.z), v3_scale(t, t1.z)));
        rot1 = v3_scale(v3_fma(g1, rot, -v3_dot(rot, g1)), 1.0f / glen);
    }
    vec3 rad1 = v3_add(v3_cross(rot1, t), v3_cross(rot, t1));
    vec3 rr1 = v3_add(v3_scale(rad1, cs), v3_scale(rot1, sn));
    vec3 q = v3_scale(rr, e->r);
    float a = v3_length2(e->c1) - v3_dot(q, e->c2);
    vec3 nn = v3_sub(v3_scale(q, a), v3_scale(e->c1, e->r * e->r1));
    float nl = v3_length(nn);
    if (!(nl > 0.0f) || !(a > 0.0f)) return false;
    g->rr = rr;
    g->p = v3_add(e->c, q);
    g->n = v3_scale(nn, 1.0f / nl);
    g->p_th = v3_scale(rth, e->r);
    vec3 q_v = v3_add(v3_scale(rr, e->r1), v3_scale(rr1, e->r));
    g->p_v = v3_add(e->c1, q_v);
    /* N_th = A_th q + A q_th (A_th = -q_th.C''), N_v = A_v q + A q_v - (r'^2 + r r'') C' - r r' C'' */
    float a_th = -v3_dot(g->p_th, e->c2);
    vec3 n_th = v3_add(v3_scale(q, a_th), v3_scale(g->p_th, a));
    float a_v = 2.0f * v3_dot(e->c1, e->c2) - v3_dot(q_v, e->c2) - v3_dot(q, e->c3);
    vec3 n_v = v3_add(v3_scale(q, a_v), v3_scale(q_v, a));
    n_v = v3_fma(n_v, e->c1, -(e->r1 * e->r1 + e->r * e->r2));
    n_v = v3_fma(n_v, e->c2, -e->r * e->r1);
    g->n_th = v3_scale(v3_fma(n_th, g->n, -v3_dot(g->n, n_th)), 1.0f / nl);
    g->n_v = v3_scale(v3_fma(n_v, g->n, -v3_dot(g->n, n_v)), 1.0f / nl);
    return true;
}

/* The normal curvature along the unit tangent d, positive where the tube
 * curves away from its tangent line (the line lies outside): d = a p_th +
 * b p_v, kappa = (a n_th + b n_v).d. */
static float tube_kappa(const tube_geo *g, vec3 d)
{
    float e = v3_length2(g->p_th), f = v3_dot(g->p_th, g->p_v), gg = v3_length2(g->p_v);
    float det = e * gg - f * f;
    if (!(det > 0.0f)) return 0.0f;
    float x = v3_dot(d, g->p_th), y = v3_dot(d, g->p_v);
    float a = (gg * x - f * y) / det, b = (e * y - f * x) / det;
    return v3_dot(v3_add(v3_scale(g->n_th, a), v3_scale(g->n_v, b)), d);
}

/* The azimuth of a point p on the circle of e (Mitsuba's u times 2 pi). */
static float tube_azimuth(const curve_eval *e, vec3 p)
{
    float l1 = v3_length(e->c1);
    vec3 t = v3_scale(e->c1, 1.0f / l1), rot, rad;
    curve_local_frame(t, &rot, &rad);
    vec3 q = v3_sub(p, e->c);
    float th = atan2f(v3_dot(rot, q), v3_dot(rad, q));
    return th < 0.0f ? th + 2.0f * PN_PI : th;
}

/* The curve that segment seg belongs to. */
static uint32_t curve_of(const shape *sh, uint32_t seg)
{
    uint32_t lo = 0, hi = sh->curve_count;
    while (lo + 1 < hi) {
        uint32_t mid = (lo + hi) / 2;
        if (sh->curve_first[mid] <= seg) lo = mid;
        else hi = mid;
    }
    return lo;
}

uint32_t curve_silhouette_cap(const bshape *b) { return b->as.curve_items; }

/* Point and unnormalised normal of the tube at azimuth th (the angle u 2pi
 * of Mitsuba's uv) on the circle of e. */
static void tube_point(const curve_eval *e, vec3 rot, vec3 rad, float th, vec3 *p, vec3 *nn, vec3 *r_dir)
{
    vec3 rr = v3_add(v3_scale(rad, cosf(th)), v3_scale(rot, sinf(th)));
    vec3 q = v3_scale(rr, e->r);
    float a = v3_length2(e->c1) - v3_dot(q, e->c2);
    *p = v3_add(e->c, q);
    *nn = v3_sub(v3_scale(q, a), v3_scale(e->c1, e->r * e->r1));
    if (r_dir) *r_dir = rr;
}

/* The contour point of segment seg at v on side `side` (0, 1) seen from c:
 * g(th) = N(th).(p(th) - c) is negative where the tube faces c (th_front,
 * the azimuth toward c) and positive half a turn on (th_back); each side's
 * root is bisected between them. */
static bool contour_point(const shape *sh, uint32_t seg, float v, int side, vec3 c, vec3 *xb, vec3 *n)
{
    curve_eval e;
    curve_segment_eval(sh, seg, v, &e);
    float l1 = v3_length(e.c1);
    if (!(l1 > 0.0f) || !(e.r > 0.0f)) return false;
    vec3 t = v3_scale(e.c1, 1.0f / l1), rot, rad;
    curve_local_frame(t, &rot, &rad);
    vec3 w = v3_sub(e.c, c);
    vec3 wp = v3_fma(w, t, -v3_dot(w, t));
    if (!(v3_length(wp) > e.r)) return false; /* c inside the tube's cylinder here */
    float phi = atan2f(v3_dot(rot, wp), v3_dot(rad, wp));
    float lo = phi + PN_PI, hi = side == 0 ? phi + 2.0f * PN_PI : phi; /* front -> back */
    vec3 p, nn;
    tube_point(&e, rot, rad, lo, &p, &nn, NULL);
    float glo = v3_dot(nn, v3_sub(p, c));
    tube_point(&e, rot, rad, hi, &p, &nn, NULL);
    float ghi = v3_dot(nn, v3_sub(p, c));
    if (!(glo < 0.0f) || !(ghi > 0.0f)) return false;
    for (int it = 0; it < 40; ++it) {
        float mid = 0.5f * (lo + hi);
        if (mid == lo || mid == hi) break;
        tube_point(&e, rot, rad, mid, &p, &nn, NULL);
        if (v3_dot(nn, v3_sub(p, c)) < 0.0f) lo = mid;
        else hi = mid;
    }
    tube_point(&e, rot, rad, 0.5f * (lo + hi), xb, &nn, NULL);
    float nl = v3_length(nn);
    if (!(nl > 0.0f)) return false;
    *n = v3_scale(nn, 1.0f / nl);
    return true;
}

/* Items: 2 per segment (the contour's two sides), then 2 per curve (its
 * rims at the start and the end). Weights: the angle each subtends, about
 * (chord + 2 r) / distance for a contour piece and 2 pi r / distance for a
 * rim. */
uint32_t curve_silhouettes(const shape *sh, uint32_t bi, vec3 c, sil_item *out, float *angle)
{
    if (sh->curve_linear) return 0u;
    uint32_t n = 0;
    for (uint32_t k = 0; k < sh->segment_count; ++k) {
        curve_eval e0, e1, em;
        curve_segment_eval(sh, k, 0.0f, &e0);
        curve_segment_eval(sh, k, 1.0f, &e1);
        curve_segment_eval(sh, k, 0.5f, &em);
        float dist = v3_length(v3_sub(em.c, c));
        if (!(dist > 0.0f)) continue;
        float a = (v3_length(v3_sub(e1.c, e0.c)) + 2.0f * em.r) / dist;
        for (uint32_t s = 0; s < 2; ++s) {
            out[n].bshape = bi;
            out[n].item = 2u * k + s;
            angle[n++] = a;
        }
    }
    for (uint32_t j = 0; j < sh->curve_count; ++j)
        for (uint32_t end = 0; end < 2; ++end) {
            uint32_t seg = end ? sh->curve_first[j + 1] - 1u : sh->curve_first[j];
            curve_eval e;
            curve_segment_eval(sh, seg, end ? 1.0f : 0.0f, &e);
            float dist = v3_length(v3_sub(e.c, c));
            if (!(dist > 0.0f) || !(e.r > 0.0f)) continue;
            out[n].bshape = bi;
            out[n].item = 2u * sh->segment_count + 2u * j + end;
            angle[n++] = 2.0f * PN_PI * e.r / dist;
        }
    return n;
}

/* The segment of a sample at v on seg and, within a tenth of its ends, the
 * neighbour of the same curve there: a ray grazing x_b may report it. */
static void set_own(const shape *sh, uint32_t seg, float v, bsample *out)
{
    uint32_t lo = seg, hi = seg;
    for (uint32_t j = 0; j < sh->curve_count; ++j)
        if (seg >= sh->curve_first[j] && seg < sh->curve_first[j + 1]) {
            if (v < 0.1f && seg > sh->curve_first[j]) lo = seg - 1u;
            if (v > 0.9f && seg + 1u < sh->curve_first[j + 1]) hi = seg + 1u;
        }
    out->as.curve.own_lo = lo;
    out->as.curve.own_hi = hi;
}

/* A point of the rim of curve j's end (0: start, 1: end) at azimuth 2 pi u. */
static bool rim_point(const shape *sh, uint32_t item, vec3 c, float u, bsample *out, vec3 *t, float *len)
{
    uint32_t j = (item - 2u * sh->segment_count) / 2u, end = (item - 2u * sh->segment_count) % 2u;
    if (j >= sh->curve_count) return false;
    uint32_t seg = end ? sh->curve_first[j + 1] - 1u : sh->curve_first[j];
    float v = end ? 1.0f : 0.0f;
    curve_eval e;
    curve_segment_eval(sh, seg, v, &e);
    float l1 = v3_length(e.c1);
    if (!(l1 > 0.0f) || !(e.r > 0.0f)) return false;
    vec3 tt = v3_scale(e.c1, 1.0f / l1), rot, rad, rr, nn;
    curve_local_frame(tt, &rot, &rad);
    tube_point(&e, rot, rad, 2.0f * PN_PI * u, &out->xb, &nn, &rr);
    out->d = v3_normalize(v3_sub(out->xb, c));
    /* only where the tube's outside faces the camera */
    if (!(v3_dot(nn, out->d) < 0.0f)) return false;
    *t = v3_cross(tt, rr);
    *len = 2.0f * PN_PI * e.r;
    vec3 nb = v3_cross(out->d, *t);
    float l = v3_length(nb);
    if (!(l > 1e-6f)) return false;
    nb = v3_scale(nb, 1.0f / l);
    /* away from the tube, which runs on from the rim along +-(C' + r' R) */
    vec3 inward = v3_scale(v3_fma(e.c1, rr, e.r1), end ? -1.0f : 1.0f);
    if (v3_dot(nb, inward) > 0.0f) nb = v3_neg(nb);
    out->nb = nb;
    out->as.curve.seg = seg;
    out->as.curve.v = v;
    out->as.curve.rim = true;
    set_own(sh, seg, v, out);
    return true;
}

bool curve_silhouette_point(const shape *sh, uint32_t item, vec3 c, float u, bsample *out, vec3 *t, float *len)
{
    if (sh->curve_linear) return false;
    if (item >= 2u * sh->segment_count) return rim_point(sh, item, c, u, out, t, len);
    uint32_t seg = item / 2u;
    int side = (int)(item % 2u);
    vec3 n, xp, xm, nd;
    float v = u;
    if (!contour_point(sh, seg, v, side, c, &out->xb, &n)) return false;
    if (!contour_point(sh, seg, v + CONTOUR_DV, side, c, &xp, &nd) ||
        !contour_point(sh, seg, v - CONTOUR_DV, side, c, &xm, &nd))
        return false;
    /* the density is uniform in v: per unit length it is 1 / |dx_b/dv| */
    vec3 dx = v3_scale(v3_sub(xp, xm), 0.5f / CONTOUR_DV);
    *len = v3_length(dx);
    if (!(*len > 0.0f)) return false;
    *t = v3_scale(dx, 1.0f / *len);
    out->d = v3_normalize(v3_sub(out->xb, c));
    /* a contour point where the tube curves toward the view ray lies behind the tube's own surface */
    tube_geo g;
    curve_eval e;
    curve_segment_eval(sh, seg, v, &e);
    if (!tube_geo_at(sh, seg, v, tube_azimuth(&e, out->xb), &g) || !(tube_kappa(&g, out->d) > 0.0f)) return false;
    out->nb = n;
    out->as.curve.seg = seg;
    out->as.curve.v = v;
    out->as.curve.rim = false;
    set_own(sh, seg, v, out);
    return true;
}

void curve_silhouette_hit(const shape *sh, const bsample *smp, surface_hit *h)
{
    curve_point_hit(sh, smp->shape, smp->as.curve.seg, smp->as.curve.v, smp->xb, h);
}

bool curve_is_own_prim(const bsample *smp, uint32_t prim)
{
    return prim >= smp->as.curve.own_lo && prim <= smp->as.curve.own_hi;
}

/* x_b moves as the material point at its (v, azimuth): with R the unit
 * offset from C(v) and T = C'/|C'|, keeping R perpendicular to the moving
 * tangent, x_b' = c' + rr' R + r R',  R' = -(R.T') T,  T' = (c1' - T (T.c1')) / |C'|.
 * Only its component along n_b matters (n_b is perpendicular to the
 * contour, or to the rim), and that component is the surface's normal
 * speed for contour points (docs/derivatives.md). */
static void xb_frame(const shape *sh, const bsample *smp, curve_eval *e, vec3 *rr, vec3 *t, float *l1)
{
    curve_segment_eval(sh, smp->as.curve.seg, smp->as.curve.v, e);
    *l1 = v3_length(e->c1);
    *t = *l1 > 0.0f ? v3_scale(e->c1, 1.0f / *l1) : v3s(0.0f);
    vec3 q = v3_sub(smp->xb, e->c);
    q = v3_fma(q, *t, -v3_dot(q, *t));
    *rr = v3_normalize(q);
}

vec3 curve_xb_velocity(const shape *sh, const bsample *smp, const shape_tangent *st)
{
    if (!st || !st->control_points || smp->as.curve.seg >= sh->segment_count) return v3s(0.0f);
    curve_eval e;
    vec3 rr, t;
    float l1;
    xb_frame(sh, smp, &e, &rr, &t, &l1);
    if (!(l1 > 0.0f)) return v3s(0.0f);
    vec3 cd = v3s(0.0f), c1d = v3s(0.0f);
    float rd = 0.0f;
    for (uint32_t k = 0; k < e.n; ++k) {
        const float *p = st->control_points + 4 * (size_t)(e.first + k);
        vec3 pd = v3(p[0], p[1], p[2]);
        cd = v3_fma(cd, pd, e.w[k]);
        c1d = v3_fma(c1d, pd, e.w1[k]);
        rd += e.w[k] * p[3];
    }
    float rtd = v3_dot(rr, c1d) / l1; /* R.T' (R is perpendicular to T) */
    return v3_fma(v3_fma(cd, rr, rd), t, -e.r * rtd);
}

/* Transpose: g.x_b' = g.c' + rr' (g.R) - r (g.T) (R.c1') / |C'|. */
void curve_xb_adjoint(const shape *sh, const bsample *smp, vec3 g, const shape_grad *sg)
{
    if (!sg->control_points || smp->as.curve.seg >= sh->segment_count) return;
    curve_eval e;
    vec3 rr, t;
    float l1;
    xb_frame(sh, smp, &e, &rr, &t, &l1);
    if (!(l1 > 0.0f)) return;
    vec3 c1_bar = v3_scale(rr, -e.r * v3_dot(g, t) / l1);
    float r_bar = v3_dot(g, rr);
    for (uint32_t k = 0; k < e.n; ++k) {
        float *p = sg->control_points + 4 * (size_t)(e.first + k);
        p[0] += e.w[k] * g.x + e.w1[k] * c1_bar.x;
        p[1] += e.w[k] * g.y + e.w1[k] * c1_bar.y;
        p[2] += e.w[k] * g.z + e.w1[k] * c1_bar.z;
        p[3] += e.w[k] * r_bar;
    }
}

/* ---- the indirect term's sample space -------------------------------------- */

/* The density of the tube point at (seg, v, th) per unit area, per unit of
 * the slab coordinate and u1: 1 / (S 2 pi |p_v x p_th|). */
static float interior_area_pdf(const shape *sh, const tube_geo *g)
{
    float da = v3_length(v3_cross(g->p_v, g->p_th));
    float p = 1.0f / ((float)sh->segment_count * 2.0f * PN_PI * da);
    return p > 0.0f && isfinite(p) ? p : 0.0f;
}

/* The rim of curve j's end (0: start, 1: end): its segment and parameter. */
static void rim_of(const shape *sh, uint32_t j, uint32_t end, uint32_t *seg, float *v)
{
    *seg = end ? sh->curve_first[j + 1] - 1u : sh->curve_first[j];
    *v = end ? 1.0f : 0.0f;
}

/* Boundary normal of a rim sample: d x t turned away from the tube. */
static bool rim_normal(const tube_geo *g, uint32_t end, vec3 d, vec3 *nb, float *sin_phi)
{
    vec3 t = v3_normalize(g->p_th);
    vec3 x = v3_cross(d, t);
    float l = v3_length(x);
    if (!(l > 1e-6f)) return false;
    x = v3_scale(x, 1.0f / l);
    vec3 inward = v3_scale(g->p_v, end ? -1.0f : 1.0f);
    if (v3_dot(x, inward) > 0.0f) x = v3_neg(x);
    *nb = x;
    *sin_phi = l;
    return true;
}

/* us < 1/2: the tube (us' = 2 us along the shape's segments, u1 the
 * azimuth, u2 the tangent angle in frame_from_normal(n)); us >= 1/2: a rim
 * (us' = 2 us - 1 picks the rim and its azimuth, (u1, u2) a direction
 * uniform over the hemisphere where d.n < 0). The density, per area (or
 * length) and per radian (or steradian), includes the shape's weight and
 * the half of each type. */
void curve_bspace_sample(const shape *sh, const bshape *b, float us, float u1, float u2, bsample *out)
{
    out->valid = false;
    out->pdf = 0.0f;
    out->nb = v3s(0.0f);
    if (sh->curve_linear || sh->segment_count == 0) return;
    tube_geo g;
    if (us < 0.5f) {
        float x = 2.0f * us * (float)sh->segment_count;
        uint32_t seg = (uint32_t)x;
        if (seg >= sh->segment_count) seg = sh->segment_count - 1u;
        float v = clampf(x - (float)seg, 0.0f, 1.0f);
        if (!tube_geo_at(sh, seg, v, 2.0f * PN_PI * u1, &g)) return;
        frame f = frame_from_normal(g.n);
        float psi = 2.0f * PN_PI * u2;
        out->xb = g.p;
        out->d = v3_normalize(v3_add(v3_scale(f.s, cosf(psi)), v3_scale(f.t, sinf(psi))));
        out->nb = g.n;
        float k = tube_kappa(&g, out->d);
        out->geom = fabsf(k);
        out->pdf = b->weight * 0.5f * interior_area_pdf(sh, &g) * PN_INV_2PI;
        out->as.curve.seg = seg;
        out->as.curve.v = v;
        out->as.curve.rim = false;
        set_own(sh, seg, v, out);
        out->valid = k > 0.0f && out->pdf > 0.0f;
    } else {
        float x = (2.0f * us - 1.0f) * 2.0f * (float)sh->curve_count;
        uint32_t k = (uint32_t)x;
        if (k >= 2u * sh->curve_count) k = 2u * sh->curve_count - 1u;
        uint32_t seg, end = k % 2u;
        float v;
        rim_of(sh, k / 2u, end, &seg, &v);
        if (!tube_geo_at(sh, seg, v, 2.0f * PN_PI * clampf(x - (float)k, 0.0f, 1.0f), &g)) return;
        frame f = frame_from_normal(g.n);
        out->xb = g.p;
        out->d = v3_neg(frame_to_world(f, square_to_uniform_hemisphere(v2(u1, u2))));
        float sin_phi;
        if (!rim_normal(&g, end, out->d, &out->nb, &sin_phi)) {
            out->nb = v3s(0.0f);
            return;
        }
        out->geom = sin_phi;
        out->pdf = b->weight * 0.5f / (2.0f * (float)sh->curve_count) / (2.0f * PN_PI * g.e.r) * PN_INV_2PI;
        out->as.curve.seg = seg;
        out->as.curve.v = v;
        out->as.curve.rim = true;
        set_own(sh, seg, v, out);
        out->valid = out->pdf > 0.0f && isfinite(out->pdf);
    }
}

/* The tube geometry at a sample: its segment and v from the payload, its
 * azimuth from x_b. */
static bool sample_geo(const shape *sh, const bsample *smp, tube_geo *g, float *th)
{
    if (sh->curve_linear || smp->as.curve.seg >= sh->segment_count) return false;
    curve_eval e;
    curve_segment_eval(sh, smp->as.curve.seg, smp->as.curve.v, &e);
    if (!(v3_length(e.c1) > 0.0f)) return false;
    *th = tube_azimuth(&e, smp->xb);
    return tube_geo_at(sh, smp->as.curve.seg, smp->as.curve.v, *th, g);
}

bool curve_bspace_invert(const shape *sh, const bsample *smp, vec3 d, float *us, float u[3])
{
    tube_geo g;
    float th;
    if (!sample_geo(sh, smp, &g, &th)) return false;
    frame f = frame_from_normal(g.n);
    if (!smp->as.curve.rim) {
        float x = v3_dot(d, f.s), y = v3_dot(d, f.t);
        if (x == 0.0f && y == 0.0f) return false;
        float psi = atan2f(y, x) * PN_INV_2PI;
        if (psi < 0.0f) psi += 1.0f;
        *us = bspace_clamp_u(0.5f * ((float)smp->as.curve.seg + smp->as.curve.v) / (float)sh->segment_count);
        if (*us >= 0.5f) *us = nextafterf(0.5f, 0.0f);
        u[1] = bspace_clamp_u(th * PN_INV_2PI);
        u[2] = bspace_clamp_u(psi);
        return true;
    }
    vec3 l = v3_neg(frame_to_local(f, d));
    if (!(l.z > 0.0f)) return false;
    uint32_t j = curve_of(sh, smp->as.curve.seg), end = smp->as.curve.v > 0.5f ? 1u : 0u;
    float k = (float)(2u * j + end) + bspace_clamp_u(th * PN_INV_2PI);
    *us = bspace_clamp_u(0.5f + 0.5f * k / (2.0f * (float)sh->curve_count));
    float phi = atan2f(l.y, l.x) * PN_INV_2PI;
    if (phi < 0.0f) phi += 1.0f;
    u[1] = bspace_clamp_u(phi);
    u[2] = bspace_clamp_u(l.z);
    return true;
}

float curve_bspace_pdf(const shape *sh, const bshape *b, const bsample *smp, vec3 d)
{
    tube_geo g;
    float th;
    if (!sample_geo(sh, smp, &g, &th)) return 0.0f;
    if (!smp->as.curve.rim) return b->weight * 0.5f * interior_area_pdf(sh, &g) * PN_INV_2PI;
    if (!(v3_dot(d, g.n) < 0.0f)) return 0.0f;
    float p = b->weight * 0.5f / (2.0f * (float)sh->curve_count) / (2.0f * PN_PI * g.e.r) * PN_INV_2PI;
    return p > 0.0f && isfinite(p) ? p : 0.0f;
}
