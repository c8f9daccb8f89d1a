/* Curves (shapes/curve.c): the surface Embree's round curves intersect, and
 * the hit tangents against central finite differences.
 *
 * The references are written here in double precision from the surfaces'
 * definitions, not from the library's formulas:
 *   - B-spline: the tube of circles perpendicular to C'(v), i.e. the (t, v)
 *     that solve (o + t d - C(v)).C'(v) = 0 and |o + t d - C(v)| = r(v)
 *     (Newton in two unknowns); the normal is the gradient of that implicit
 *     surface, found by differencing its distance function;
 *   - linear: the envelope of the spheres |p - C(v)| = r(v), i.e. the first
 *     t where min_v (|o + t d - C(v)| - r(v)) = 0 over v in [0, 1]
 *     (golden-section for v, bisection for t), normal (p - C(v*)) / r(v*).
 * Embree's hits are checked against them (so the derivative below is the
 * derivative of the surface actually traced; the linear curve is also
 * shown to differ from circles perpendicular to its axis when its radius
 * varies), then the library's tangents against central differences of the
 * references, and its adjoint against its tangent (<a, J x> = <J^T a, x>). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "accel/accel.h"
#include "math/rng.h"
#include "shapes/curve.h"
#include "shapes/boundary_kinds.h"
#include "shapes/kinds.h"
#include "shapes/shape.h"

#define PI_D 3.14159265358979323846

typedef struct dv { double x, y, z; } dv;
static dv dvm(double x, double y, double z) { dv r; r.x = x; r.y = y; r.z = z; return r; }
static dv dv_add(dv a, dv b) { return dvm(a.x + b.x, a.y + b.y, a.z + b.z); }
static dv dv_sub(dv a, dv b) { return dvm(a.x - b.x, a.y - b.y, a.z - b.z); }
static dv dv_scale(dv a, double s) { return dvm(a.x * s, a.y * s, a.z * s); }
static double dv_dot(dv a, dv b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static dv dv_cross(dv a, dv b) { return dvm(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x); }
static double dv_len(dv a) { return sqrt(dv_dot(a, a)); }
static dv dv_norm(dv a) { return dv_scale(a, 1.0 / dv_len(a)); }
static vec3 to_f(dv a) { return v3((float)a.x, (float)a.y, (float)a.z); }
static dv to_d(vec3 a) { return dvm(a.x, a.y, a.z); }

/* ---- the test curves ------------------------------------------------------
 * x packs the control points (4 per point: x, y, z, r), then o and d. */
#define NCP_B 6 /* a B-spline of 3 segments */
#define NCP_L 4 /* a linear curve of 3 segments */
#define MAXX (4 * NCP_B + 6)

static const double CP_B[4 * NCP_B] = {
    -1.5, 0.2, 0.0, 0.20, -0.8, -0.3, 0.4, 0.25, 0.0, 0.4, -0.2, 0.35,
    0.7, -0.2, 0.3, 0.30, 1.4, 0.5, -0.1, 0.22, 2.0, 0.0, 0.2, 0.18,
};
static const double CP_L[4 * NCP_L] = {
    -1.2, 0.0, 0.1, 0.15, -0.2, 0.3, -0.2, 0.35, 0.8, -0.2, 0.1, 0.25, 1.6, 0.4, 0.3, 0.30,
};

typedef struct curve_case {
    bool linear;
    uint32_t ncp, seg;
    double v0;          /* where the ray aims on the centre line */
    double theta;       /* from which side */
} curve_case;

static uint32_t nx_of(const curve_case *c) { return 4 * c->ncp + 6; }

/* The shape of control points x (float copies; arrays owned by the caller's storage). */
static void make_shape(const curve_case *c, const double *x, shape *sh, float *cp, uint32_t *segs, uint32_t *first)
{
    memset(sh, 0, sizeof *sh);
    sh->kind = SHAPE_CURVE;
    sh->curve_linear = c->linear;
    sh->cp_count = c->ncp;
    for (uint32_t i = 0; i < 4 * c->ncp; ++i) cp[i] = (float)x[i];
    uint32_t per = c->linear ? 2u : 4u;
    sh->segment_count = c->ncp - per + 1;
    for (uint32_t k = 0; k < sh->segment_count; ++k) segs[k] = k;
    first[0] = 0;
    first[1] = sh->segment_count;
    sh->control_points = cp;
    sh->segments = segs;
    sh->curve_first = first;
    sh->curve_count = 1;
    sh->bsdf = 0;
    sh->emitter = PN_NONE;
}

/* ---- double evaluation of a segment --------------------------------------- */
typedef struct dseg { dv c, c1, c2; double r, r1; } dseg;

static void dseg_eval(const curve_case *cc, const double *x, uint32_t seg, double v, dseg *e)
{
    double w[4], w1[4], w2[4];
    uint32_t n;
    if (cc->linear) {
        n = 2;
        w[0] = 1 - v, w[1] = v, w1[0] = -1, w1[1] = 1, w2[0] = w2[1] = 0;
    } else {
        n = 4;
        double u = 1 - v;
        w[0] = u * u * u / 6, w[1] = (3 * v * v * v - 6 * v * v + 4) / 6;
        w[2] = (-3 * v * v * v + 3 * v * v + 3 * v + 1) / 6, w[3] = v * v * v / 6;
        w1[0] = -0.5 * u * u, w1[1] = 0.5 * (3 * v * v - 4 * v), w1[2] = 0.5 * (-3 * v * v + 2 * v + 1),
        w1[3] = 0.5 * v * v;
        w2[0] = u, w2[1] = 3 * v - 2, w2[2] = 1 - 3 * v, w2[3] = v;
    }
    memset(e, 0, sizeof *e);
    for (uint32_t k = 0; k < n; ++k) {
        const double *p = x + 4 * (seg + k);
        dv pk = dvm(p[0], p[1], p[2]);
        e->c = dv_add(e->c, dv_scale(pk, w[k]));
        e->c1 = dv_add(e->c1, dv_scale(pk, w1[k]));
        e->c2 = dv_add(e->c2, dv_scale(pk, w2[k]));
        e->r += w[k] * p[3];
        e->r1 += w1[k] * p[3];
    }
}

/* ---- reference hits --------------------------------------------------------- */
typedef struct ref_hit { double t, v; dv p, n; double u, vv; bool ok; } ref_hit;

/* Signed distance-like function of the B-spline tube near the circle of
 * parameter v(p): |p - C(v)| - r(v) at the v with (p - C(v)).C'(v) = 0. */
static double bspline_v_of(const curve_case *cc, const double *x, uint32_t seg, dv p, double v)
{
    for (int it = 0; it < 50; ++it) {
        dseg e;
        dseg_eval(cc, x, seg, v, &e);
        dv q = dv_sub(p, e.c);
        double f = dv_dot(q, e.c1), fv = -dv_dot(e.c1, e.c1) + dv_dot(q, e.c2);
        double step = f / fv;
        v -= step;
        if (fabs(step) < 1e-15) break;
    }
    return v;
}

static double bspline_field(const curve_case *cc, const double *x, uint32_t seg, dv p, double v)
{
    v = bspline_v_of(cc, x, seg, p, v);
    dseg e;
    dseg_eval(cc, x, seg, v, &e);
    return dv_len(dv_sub(p, e.c)) - e.r;
}

/* Linear: min over v in [0, 1] of |p - C(v)| - r(v) (convex in v: golden section). */
static double linear_field(const curve_case *cc, const double *x, uint32_t seg, dv p, double *vmin)
{
    double a = 0.0, b = 1.0, g = (sqrt(5.0) - 1.0) / 2.0;
    double c = b - g * (b - a), d = a + g * (b - a);
    dseg e;
    for (int it = 0; it < 200; ++it) {
        dseg_eval(cc, x, seg, c, &e);
        double fc = dv_len(dv_sub(p, e.c)) - e.r;
        dseg_eval(cc, x, seg, d, &e);
        double fd = dv_len(dv_sub(p, e.c)) - e.r;
        if (fc < fd) b = d;
        else a = c;
        c = b - g * (b - a);
        d = a + g * (b - a);
    }
    double v = 0.5 * (a + b);
    dseg_eval(cc, x, seg, v, &e);
    if (vmin) *vmin = v;
    return dv_len(dv_sub(p, e.c)) - e.r;
}

static double field(const curve_case *cc, const double *x, dv p, double v_hint, double *v_out)
{
    if (cc->linear) return linear_field(cc, x, cc->seg, p, v_out);
    double v = bspline_v_of(cc, x, cc->seg, p, v_hint);
    if (v_out) *v_out = v;
    return bspline_field(cc, x, cc->seg, p, v_hint);
}

static void ray_of(const curve_case *cc, const double *x, dv *o, dv *d)
{
    uint32_t n = nx_of(cc);
    *o = dvm(x[n - 6], x[n - 5], x[n - 4]);
    *d = dvm(x[n - 3], x[n - 2], x[n - 1]);
}

/* The first root of the field along the ray from t_lo (outside) to t_hi (inside). */
static void ref_hit_of(const curve_case *cc, const double *x, double t_guess, double v_guess, ref_hit *h)
{
    dv o, d;
    ray_of(cc, x, &o, &d);
    double lo = t_guess - 0.05, hi = t_guess + 0.05, vh = v_guess;
    double flo = field(cc, x, dv_add(o, dv_scale(d, lo)), vh, NULL);
    double fhi = field(cc, x, dv_add(o, dv_scale(d, hi)), vh, NULL);
    h->ok = flo > 0.0 && fhi < 0.0;
    if (!h->ok) return;
    for (int it = 0; it < 200; ++it) {
        double m = 0.5 * (lo + hi);
        double fm = field(cc, x, dv_add(o, dv_scale(d, m)), vh, NULL);
        if (fm > 0.0) lo = m;
        else hi = m;
    }
    h->t = 0.5 * (lo + hi);
    h->p = dv_add(o, dv_scale(d, h->t));
    field(cc, x, h->p, vh, &h->v);
    /* normal: the field's gradient (central differences at 1e-6) */
    dv g;
    double e = 1e-6;
    double *gc[3] = {&g.x, &g.y, &g.z};
    for (int k = 0; k < 3; ++k) {
        dv a = h->p, b = h->p;
        if (k == 0) a.x += e, b.x -= e;
        if (k == 1) a.y += e, b.y -= e;
        if (k == 2) a.z += e, b.z -= e;
        *gc[k] = (field(cc, x, a, h->v, NULL) - field(cc, x, b, h->v, NULL)) / (2 * e);
    }
    h->n = dv_norm(g);
    /* uv in Mitsuba's frame around the centre line */
    dseg s;
    dseg_eval(cc, x, cc->seg, h->v, &s);
    dv t = dv_norm(s.c1), z = dvm(0, 0, 1);
    dv rot = dv_norm(dv_sub(z, dv_scale(t, dv_dot(t, z)))), rad = dv_cross(rot, t);
    dv q = dv_sub(h->p, s.c);
    double u = atan2(dv_dot(rot, q), dv_dot(rad, q)) / (2 * PI_D);
    if (u < 0) u += 1;
    h->u = u;
    uint32_t segs = cc->ncp - (cc->linear ? 2u : 4u) + 1;
    h->vv = (cc->seg + h->v) / segs;
}

/* x for case cc: its control points and a ray aimed at C(v0) from the side theta. */
static void make_x(const curve_case *cc, double *x, double *t_guess)
{
    const double *cp = cc->linear ? CP_L : CP_B;
    memcpy(x, cp, sizeof(double) * 4 * cc->ncp);
    dseg e;
    dseg_eval(cc, x, cc->seg, cc->v0, &e);
    dv t = dv_norm(e.c1), z = dvm(0.3, -0.2, 1);
    dv a = dv_norm(dv_sub(z, dv_scale(t, dv_dot(t, z)))), b = dv_cross(a, t);
    dv side = dv_add(dv_scale(a, cos(cc->theta)), dv_scale(b, sin(cc->theta)));
    /* from 3 units away, slightly oblique to the centre line */
    dv o = dv_add(e.c, dv_add(dv_scale(side, 3.0), dv_scale(t, 0.4)));
    dv d = dv_norm(dv_sub(e.c, o));
    uint32_t n = nx_of(cc);
    x[n - 6] = o.x, x[n - 5] = o.y, x[n - 4] = o.z;
    x[n - 3] = d.x, x[n - 2] = d.y, x[n - 1] = d.z;
    *t_guess = dv_len(dv_sub(e.c, o)) - e.r;
}

static const curve_case CASES[] = {
    {false, NCP_B, 0, 0.35, 0.3}, {false, NCP_B, 1, 0.6, 2.1}, {false, NCP_B, 2, 0.2, -1.9},
    {false, NCP_B, 1, 0.1, 4.0},  {true, NCP_L, 0, 0.5, 0.7},  {true, NCP_L, 1, 0.4, 2.6},
    {true, NCP_L, 2, 0.6, -1.2},  {true, NCP_L, 0, 0.02, 1.4}, /* near the end sphere */
};
#define NCASES (sizeof CASES / sizeof CASES[0])

/* The library's hit of case cc at x (from the reference's t and v, as the tracer would report them). */
static void lib_hit(const curve_case *cc, const double *x, const ref_hit *r, shape *sh, float *cp, uint32_t *segs,
                    uint32_t *first, surface_hit *h)
{
    make_shape(cc, x, sh, cp, segs, first);
    dv o, d;
    ray_of(cc, x, &o, &d);
    shape_fill_hit(sh, 0, to_f(o), to_f(d), (float)r->t, cc->seg, v2((float)r->v, 0.0f), h);
}

/* Embree intersects the reference surface: its t within 2e-5 of the
 * reference's (float rounding of a hit 3 units away is ~1e-6; Embree's own
 * tolerance is a few ulps of the curve's extent). */
static void embree_matches_reference(void **state)
{
    (void)state;
    errbuf err;
    memset(&err, 0, sizeof err);
    void *dev = NULL;
    assert_int_equal(accel_device_create(&dev, &err), PN_OK);
    for (size_t ci = 0; ci < NCASES; ++ci) {
        const curve_case *cc = &CASES[ci];
        double x[MAXX], tg;
        make_x(cc, x, &tg);
        ref_hit r;
        ref_hit_of(cc, x, tg, cc->v0, &r);
        assert_true(r.ok);
        scene s;
        memset(&s, 0, sizeof s);
        shape sh;
        float cp[4 * NCP_B];
        uint32_t segs[NCP_B], first[2];
        make_shape(cc, x, &sh, cp, segs, first);
        s.shapes = &sh;
        s.shape_count = 1;
        accel *a = NULL;
        assert_int_equal(accel_build(dev, &s, &a, &err), PN_OK);
        dv o, d;
        ray_of(cc, x, &o, &d);
        ray_hit hit;
        assert_true(accel_intersect(a, to_f(o), to_f(d), 0.0f, INFINITY, &hit));
        print_message("case %zu (%s): Embree t %.7f, reference t %.7f (diff %.2e)\n", ci,
                      cc->linear ? "linear" : "bspline", (double)hit.t, r.t, (double)hit.t - r.t);
        assert_true(fabs((double)hit.t - r.t) < 2e-5);
        /* the library's hit from Embree's report: position, normal and uv as the reference's */
        surface_hit h;
        shape_fill_hit(&sh, 0, to_f(o), to_f(d), hit.t, hit.prim, hit.bary, &h);
        assert_int_equal(hit.prim, cc->seg);
        assert_true(dv_len(dv_sub(to_d(h.p), r.p)) < 3e-5);
        assert_true(dv_len(dv_sub(to_d(h.ng), r.n)) < 1e-4);
        assert_true(fabs((double)h.uv.x - r.u) < 1e-4 && fabs((double)h.uv.y - r.vv) < 1e-5);
        accel_free(a);
    }
    accel_device_free(dev);
}

/* Curves are seen from outside only (Mitsuba's Embree culls their back
 * faces): a ray down the axis of a straight open B-spline tube, or one from
 * its inside, meets nothing; the same ray from the side meets it. */
static void inside_is_culled(void **state)
{
    (void)state;
    errbuf err;
    memset(&err, 0, sizeof err);
    void *dev = NULL;
    assert_int_equal(accel_device_create(&dev, &err), PN_OK);
    float cp[16] = {-3, 0, 0, 0.5f, -1, 0, 0, 0.5f, 1, 0, 0, 0.5f, 3, 0, 0, 0.5f};
    uint32_t segs[1] = {0}, first[2] = {0, 1};
    shape sh;
    memset(&sh, 0, sizeof sh);
    sh.kind = SHAPE_CURVE;
    sh.cp_count = 4;
    sh.segment_count = 1;
    sh.curve_count = 1;
    sh.control_points = cp;
    sh.segments = segs;
    sh.curve_first = first;
    scene s;
    memset(&s, 0, sizeof s);
    s.shapes = &sh;
    s.shape_count = 1;
    accel *a = NULL;
    assert_int_equal(accel_build(dev, &s, &a, &err), PN_OK);
    ray_hit hit;
    /* the tube runs from x = -1 to 1 (the B-spline of 4 collinear points spans their middle third) */
    assert_false(accel_intersect(a, v3(-5.0f, 0.1f, 0.0f), v3(1.0f, 0.0f, 0.0f), 0.0f, INFINITY, &hit));
    assert_false(accel_intersect(a, v3(0.0f, 0.0f, 0.0f), v3(0.0f, 1.0f, 0.0f), 0.0f, INFINITY, &hit));
    assert_false(accel_occluded(a, v3(0.0f, 0.0f, 0.0f), v3(0.0f, 0.0f, 1.0f), 0.0f, INFINITY));
    assert_true(accel_intersect(a, v3(0.0f, 3.0f, 0.0f), v3(0.0f, -1.0f, 0.0f), 0.0f, INFINITY, &hit));
    assert_true(fabsf(hit.t - 2.5f) < 1e-4f);
    /* and on through: its far wall faces away, the ray leaves */
    assert_false(accel_intersect(a, v3(0.0f, 3.0f, 0.0f), v3(0.0f, -1.0f, 0.0f), hit.t + 1e-3f, INFINITY, &hit));
    accel_free(a);
    accel_device_free(dev);
}

/* A linear curve whose radius varies is not the tube of circles
 * perpendicular to its axis: at the reference hit, such a circle through the
 * hit has a radius that differs from r(v) by far more than the tolerance
 * above (the cone's circles sit shifted along the axis by -r r'/|C'|^2 and
 * are smaller by sqrt(1 - r'^2/|C'|^2)). */
static void linear_is_sphere_envelope(void **state)
{
    (void)state;
    const curve_case *cc = &CASES[4];
    double x[MAXX], tg;
    make_x(cc, x, &tg);
    ref_hit r;
    ref_hit_of(cc, x, tg, cc->v0, &r);
    assert_true(r.ok);
    /* the circle perpendicular to the axis through p */
    const double *p0 = x + 4 * cc->seg, *p1 = p0 + 4;
    dv a = dvm(p0[0], p0[1], p0[2]), ax = dv_sub(dvm(p1[0], p1[1], p1[2]), a);
    double vp = dv_dot(dv_sub(r.p, a), ax) / dv_dot(ax, ax);
    dv c = dv_add(a, dv_scale(ax, vp));
    double rc = p0[3] + vp * (p1[3] - p0[3]);
    double gap = fabs(dv_len(dv_sub(r.p, c)) - rc);
    print_message("linear: distance from the perpendicular circle's radius %.4f\n", gap);
    assert_true(gap > 1e-3);
}

/* Tangent of the library against central differences of the reference. */
#define FD_H 1e-5

static void tangent_vs_fd(void **state)
{
    (void)state;
    rng r = rng_make(7, 0, 0, 0);
    double worst = 0.0;
    for (size_t ci = 0; ci < NCASES; ++ci) {
        const curve_case *cc = &CASES[ci];
        uint32_t nx = nx_of(cc);
        double x[MAXX], tg;
        make_x(cc, x, &tg);
        ref_hit base;
        ref_hit_of(cc, x, tg, cc->v0, &base);
        assert_true(base.ok);
        for (int trial = 0; trial < 6; ++trial) {
            /* trial 0..3: one group of inputs at a time (positions, radii, o, d); 4, 5: all */
            double dx[MAXX];
            memset(dx, 0, sizeof dx);
            for (uint32_t i = 0; i < nx; ++i) {
                bool is_cp = i < 4 * cc->ncp, is_r = is_cp && i % 4 == 3;
                bool is_o = !is_cp && i < nx - 3, is_d = i >= nx - 3;
                bool on = trial >= 4 || (trial == 0 && is_cp && !is_r) || (trial == 1 && is_r) ||
                          (trial == 2 && is_o) || (trial == 3 && is_d);
                if (on) dx[i] = 2.0 * (double)rng_next_float(&r) - 1.0;
                if (on && is_r) dx[i] *= 0.2;
            }
            double xp[MAXX], xm[MAXX];
            for (uint32_t i = 0; i < nx; ++i) xp[i] = x[i] + FD_H * dx[i], xm[i] = x[i] - FD_H * dx[i];
            ref_hit hp, hm;
            ref_hit_of(cc, xp, base.t, base.v, &hp);
            ref_hit_of(cc, xm, base.t, base.v, &hm);
            assert_true(hp.ok && hm.ok);
            double fd[11];
            fd[0] = (hp.t - hm.t) / (2 * FD_H);
            dv fp = dv_scale(dv_sub(hp.p, hm.p), 1 / (2 * FD_H)), fn = dv_scale(dv_sub(hp.n, hm.n), 1 / (2 * FD_H));
            fd[1] = fp.x, fd[2] = fp.y, fd[3] = fp.z, fd[4] = fn.x, fd[5] = fn.y, fd[6] = fn.z;
            fd[7] = (hp.u - hm.u) / (2 * FD_H);
            fd[8] = (hp.vv - hm.vv) / (2 * FD_H);
            /* the library */
            shape sh;
            float cp[4 * NCP_B], cpd[4 * NCP_B];
            uint32_t segs[NCP_B], first[2];
            surface_hit h;
            lib_hit(cc, x, &base, &sh, cp, segs, first, &h);
            for (uint32_t i = 0; i < 4 * cc->ncp; ++i) cpd[i] = (float)dx[i];
            shape_tangent st;
            memset(&st, 0, sizeof st);
            st.control_points = cpd;
            dv o, d;
            ray_of(cc, x, &o, &d);
            hit_tangent ht;
            shape_hit_tangent(&sh, &h, to_f(o), to_f(d), v3((float)dx[nx - 6], (float)dx[nx - 5], (float)dx[nx - 4]),
                              v3((float)dx[nx - 3], (float)dx[nx - 2], (float)dx[nx - 1]), &st, &ht);
            double lib[11] = {ht.t, ht.p.x, ht.p.y, ht.p.z, ht.ng.x, ht.ng.y, ht.ng.z, ht.uv.x, ht.uv.y};
            static const char *const names[9] = {"t", "p.x", "p.y", "p.z", "n.x", "n.y", "n.z", "u", "v"};
            for (int k = 0; k < 9; ++k) {
                /* float tangents of a hit 3 units away: ~1e-5 rounding relative to the
                 * inputs' scale; a wrong term errs by O(0.1) */
                double err = fabs(lib[k] - fd[k]) / (1.0 + fabs(fd[k]));
                if (err > worst) worst = err;
                if (err > 2e-3)
                    print_message("case %zu trial %d %s: library %.6f, fd %.6f\n", ci, trial, names[k], lib[k], fd[k]);
                assert_true(err <= 2e-3);
            }
            /* the ray's tangent is also checked with ns = ng */
            assert_true(v3_length(v3_sub(ht.ns, ht.ng)) == 0.0f);
        }
    }
    print_message("worst relative tangent error %.2e\n", worst);
}

/* <a, J x> = <J^T a, x>: d_shape_hit is the transpose of shape_hit_tangent. */
static void adjoint_identity(void **state)
{
    (void)state;
    rng r = rng_make(11, 0, 0, 0);
    for (size_t ci = 0; ci < NCASES; ++ci) {
        const curve_case *cc = &CASES[ci];
        uint32_t nx = nx_of(cc);
        double x[MAXX], tg;
        make_x(cc, x, &tg);
        ref_hit base;
        ref_hit_of(cc, x, tg, cc->v0, &base);
        shape sh;
        float cp[4 * NCP_B], cpd[4 * NCP_B], gcp[4 * NCP_B];
        uint32_t segs[NCP_B], first[2];
        surface_hit h;
        lib_hit(cc, x, &base, &sh, cp, segs, first, &h);
        dv o, d;
        ray_of(cc, x, &o, &d);
        for (uint32_t i = 0; i < 4 * cc->ncp; ++i) cpd[i] = 2.0f * rng_next_float(&r) - 1.0f;
        vec3 od = v3(rng_next_float(&r), rng_next_float(&r), rng_next_float(&r));
        vec3 dd = v3(rng_next_float(&r), rng_next_float(&r), rng_next_float(&r));
        shape_tangent st;
        memset(&st, 0, sizeof st);
        st.control_points = cpd;
        hit_tangent ht;
        shape_hit_tangent(&sh, &h, to_f(o), to_f(d), od, dd, &st, &ht);
        hit_adjoint adj;
        memset(&adj, 0, sizeof adj);
        adj.p = v3(rng_next_float(&r), rng_next_float(&r), rng_next_float(&r));
        adj.ng = v3(rng_next_float(&r), rng_next_float(&r), rng_next_float(&r));
        adj.ns = v3(rng_next_float(&r), rng_next_float(&r), rng_next_float(&r));
        adj.uv = v2(rng_next_float(&r), rng_next_float(&r));
        double lhs = (double)(v3_dot(adj.p, ht.p) + v3_dot(adj.ng, ht.ng) + v3_dot(adj.ns, ht.ns) +
                              adj.uv.x * ht.uv.x + adj.uv.y * ht.uv.y);
        memset(gcp, 0, sizeof gcp);
        shape_grad g;
        memset(&g, 0, sizeof g);
        g.control_points = gcp;
        vec3 ob = v3s(0.0f), db = v3s(0.0f);
        d_shape_hit(&sh, &h, to_f(o), to_f(d), &adj, &ob, &db, &g);
        double rhs = (double)(v3_dot(ob, od) + v3_dot(db, dd));
        for (uint32_t i = 0; i < 4 * cc->ncp; ++i) rhs += (double)gcp[i] * (double)cpd[i];
        (void)nx;
        /* the same float operations in two orders: ~1e-6 relative */
        assert_true(fabs(lhs - rhs) <= 1e-4 * (1.0 + fabs(lhs)));
    }
}

/* A grazing ray and a degenerate segment give zero tangents, never NaN. */
static void degenerate_is_zero(void **state)
{
    (void)state;
    shape sh;
    float cp[16] = {0, 0, 0, 0.2f, 0, 0, 0, 0.2f, 0, 0, 0, 0.2f, 0, 0, 0, 0.2f};
    uint32_t segs[1] = {0}, first[2] = {0, 1};
    memset(&sh, 0, sizeof sh);
    sh.kind = SHAPE_CURVE;
    sh.cp_count = 4;
    sh.segment_count = 1;
    sh.curve_count = 1;
    sh.control_points = cp;
    sh.segments = segs;
    sh.curve_first = first;
    surface_hit h;
    shape_fill_hit(&sh, 0, v3(0, 0, 2), v3(0, 0, -1), 1.8f, 0, v2(0.5f, 0), &h);
    float cpd[16];
    for (int i = 0; i < 16; ++i) cpd[i] = 1.0f;
    shape_tangent st;
    memset(&st, 0, sizeof st);
    st.control_points = cpd;
    hit_tangent ht;
    shape_hit_tangent(&sh, &h, v3(0, 0, 2), v3(0, 0, -1), v3s(1.0f), v3s(0.0f), &st, &ht);
    assert_true(ht.t == 0.0f && v3_is_zero(ht.p) && v3_is_zero(ht.ng));
    assert_true(v3_is_finite(h.p) && v3_is_finite(h.ng));
}


/* The indirect term's sample space of a B-spline (curve_boundary.c) against
 * the double references: its area element (the density of tube samples,
 * 1 / (S 2 pi |p_v x p_th|) times 1/2 for the type and 1/(2 pi) for the
 * angle) from central differences of the reference tube, the normal
 * curvature along the sampled direction from the second difference of the
 * reference surface along it (kappa = -n.p'', positive where the surface
 * bends away from the line), the pdf function and the inverse map. */
static void boundary_space_vs_reference(void **state)
{
    (void)state;
    const curve_case cc = {false, NCP_B, 0, 0.5, 0.0};
    double x[MAXX], tg;
    make_x(&cc, x, &tg);
    shape sh;
    float cp[4 * NCP_B];
    uint32_t segs[NCP_B], first[2];
    make_shape(&cc, x, &sh, cp, segs, first);
    bshape b;
    memset(&b, 0, sizeof b);
    b.kind = SHAPE_CURVE;
    double w;
    errbuf err;
    memset(&err, 0, sizeof err);
    assert_int_equal(shape_bspace_build(&b, &sh, &w, &err), PN_OK);
    assert_true(w > 0.0);
    b.weight = 1.0f;
    rng r = rng_make(13, 0, 0, 0);
    int tested = 0, convex = 0;
    double worst_pdf = 0.0, worst_k = 0.0;
    for (int i = 0; i < 400; ++i) {
        float us = 0.5f * rng_next_float(&r), u1 = rng_next_float(&r), u2 = rng_next_float(&r);
        bsample smp;
        memset(&smp, 0, sizeof smp);
        smp.kind = SHAPE_CURVE;
        shape_bspace_sample(&sh, &b, us, u1, u2, BDIR_SPHERE, &smp);
        if (!(smp.pdf > 0.0f)) continue;
        uint32_t seg = smp.as.curve.seg;
        double v = (double)smp.as.curve.v, th = 2.0 * PI_D * (double)u1;
        curve_case c2 = cc;
        c2.seg = seg;
        /* reference point p(v, th) in Mitsuba's frame, and its area element */
        double h = 1e-5, dA;
        dv pv, pt, p0;
        {
            dv pts[5];
            double vs[5] = {v, v + h, v - h, v, v}, ts[5] = {th, th, th, th + h, th - h};
            for (int k = 0; k < 5; ++k) {
                dseg e;
                dseg_eval(&c2, x, seg, vs[k], &e);
                dv t = dv_norm(e.c1), z = dvm(0, 0, 1);
                dv rot = dv_norm(dv_sub(z, dv_scale(t, dv_dot(t, z)))), rad = dv_cross(rot, t);
                pts[k] = dv_add(e.c, dv_scale(dv_add(dv_scale(rad, cos(ts[k])), dv_scale(rot, sin(ts[k]))), e.r));
            }
            p0 = pts[0];
            pv = dv_scale(dv_sub(pts[1], pts[2]), 1 / (2 * h));
            pt = dv_scale(dv_sub(pts[3], pts[4]), 1 / (2 * h));
            dA = dv_len(dv_cross(pv, pt));
        }
        double pdf_ref = 0.5 / ((double)sh.segment_count * 2 * PI_D * dA) / (2 * PI_D);
        double e_pdf = fabs((double)smp.pdf - pdf_ref) / pdf_ref;
        if (e_pdf > worst_pdf) worst_pdf = e_pdf;
        assert_true(dv_len(dv_sub(to_d(smp.xb), p0)) < 1e-5);
        /* the pdf function and the inverse map */
        assert_true(fabsf(shape_bspace_pdf(&sh, &b, &smp, smp.d, BDIR_SPHERE) - smp.pdf) <= 1e-5f * smp.pdf);
        float ui[3], usi;
        assert_true(shape_bspace_invert(&sh, &b, &smp, smp.d, BDIR_SPHERE, &usi, ui));
        assert_true(fabsf(usi - us) < 2e-5f && fabsf(ui[1] - u1) < 2e-5f && fabsf(ui[2] - u2) < 2e-5f);
        /* normal curvature along d: p(s) on the reference surface along d */
        dv n = dv_norm(dv_cross(pv, pt)), d = to_d(smp.d);
        if (dv_dot(n, to_d(smp.nb)) < 0) n = dv_scale(n, -1);
        /* the step small against the section's radius 1/kappa (truncation ~(hs kappa)^2 / 12) */
        double hs = 1e-3 / (1.0 + (double)smp.geom), pr[3];
        for (int k = 0; k < 3; ++k) {
            double s = (k - 1) * hs, lam = 0.0;
            for (int it = 0; it < 30; ++it) {
                dv q = dv_add(dv_add(p0, dv_scale(d, s)), dv_scale(n, lam));
                lam -= bspline_field(&c2, x, seg, q, v);
            }
            pr[k] = lam;
        }
        /* the surface's height above the tangent line along n: p'' . n = (h(+) - 2 h(0) + h(-)) / hs^2 */
        double kref = -(pr[0] - 2 * pr[1] + pr[2]) / (hs * hs);
        double e_k = fabs((double)smp.geom - fabs(kref)) / (1.0 + fabs(kref));
        if (e_k > worst_k) worst_k = e_k;
        assert_true(smp.valid == (kref > 0.0) || fabs(kref) < 1e-2);
        convex += kref > 0.0;
        ++tested;
    }
    print_message("%d tube samples (%d convex along d): worst pdf error %.2e, worst curvature error %.2e\n", tested,
                  convex, worst_pdf, worst_k);
    /* float evaluation of the area element and curvature: ~1e-5 relative */
    assert_true(tested > 300 && worst_pdf < 1e-3 && worst_k < 5e-3);
    /* rims: uniform in azimuth along the end circles (2 pi r long), directions over the hemisphere d.n < 0 */
    int rims = 0;
    for (int i = 0; i < 200; ++i) {
        float us = 0.5f + 0.5f * rng_next_float(&r), u1 = rng_next_float(&r), u2 = rng_next_float(&r);
        bsample smp;
        memset(&smp, 0, sizeof smp);
        smp.kind = SHAPE_CURVE;
        shape_bspace_sample(&sh, &b, us, u1, u2, BDIR_SPHERE, &smp);
        if (!smp.valid) continue;
        assert_true(smp.as.curve.rim);
        dseg es;
        dseg_eval(&cc, x, smp.as.curve.seg, (double)smp.as.curve.v, &es);
        double pdf_ref = 0.5 / 2.0 / (2 * PI_D * es.r) / (2 * PI_D);
        assert_true(fabs((double)smp.pdf - pdf_ref) < 1e-5 * pdf_ref);
        assert_true(fabs(dv_len(dv_sub(to_d(smp.xb), es.c)) - es.r) < 1e-5);
        dv t = dv_norm(dv_cross(dv_norm(es.c1), dv_sub(to_d(smp.xb), es.c)));
        assert_true(fabs((double)smp.geom - dv_len(dv_cross(t, to_d(smp.d)))) < 1e-4);
        assert_true(fabsf(v3_dot(smp.nb, smp.d)) < 1e-5f);
        float ui[3], usi;
        assert_true(shape_bspace_invert(&sh, &b, &smp, smp.d, BDIR_SPHERE, &usi, ui));
        assert_true(fabsf(usi - us) < 2e-5f && fabsf(ui[1] - u1) < 2e-5f && fabsf(ui[2] - u2) < 2e-5f);
        assert_true(fabsf(shape_bspace_pdf(&sh, &b, &smp, smp.d, BDIR_SPHERE) - smp.pdf) <= 1e-5f * smp.pdf);
        assert_true(shape_bspace_pdf(&sh, &b, &smp, v3_neg(smp.d), BDIR_SPHERE) == 0.0f);
        ++rims;
    }
    assert_true(rims > 150);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(embree_matches_reference), cmocka_unit_test(inside_is_culled),
        cmocka_unit_test(linear_is_sphere_envelope),
        cmocka_unit_test(tangent_vs_fd), cmocka_unit_test(adjoint_identity), cmocka_unit_test(degenerate_is_zero),
        cmocka_unit_test(boundary_space_vs_reference),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
