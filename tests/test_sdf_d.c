/* SDF grids (shapes/sdf.c): the surface the tracer intersects, the normals,
 * and the hit tangents against central finite differences.
 *
 * The references are written here in double precision from the surface's
 * definition, not from the library's formulas: the field is the global
 * trilinear interpolant of the grid values (clamped at the grid's faces);
 * the first hit along a ray is found by stepping 1/256 of a voxel along it
 * and bisecting the first sign change; the geometric normal is the field's
 * gradient by central differences inside the hit voxel, moved to the world
 * by the inverse transpose of to_world; the smooth normal is Mitsuba's
 * construction (the eight voxels' normalised face-difference gradients
 * around the nearest grid point, blended trilinearly), written again here.
 * The tracer's hits (Embree over the voxels) are checked against them, as
 * are rays grazing the surface inside one voxel (two crossings, neither
 * voxel face changes sign); then the library's tangents with respect to the
 * ray and the grid values against central differences of the references,
 * and its adjoint against its tangent (<a, J x> = <J^T a, x>). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "accel/accel.h"
#include "math/rng.h"
#include "shapes/kinds.h"
#include "shapes/sdf.h"
#include "shapes/shape.h"

#define PI_D 3.14159265358979323846

typedef struct dv { double x, y, z; } dv;
static dv dvm(double x, double y, double z) { dv r; r.x = x; r.y = y; r.z = z; return r; }
static dv dv_add(dv a, dv b) { return dvm(a.x + b.x, a.y + b.y, a.z + b.z); }
static dv dv_sub(dv a, dv b) { return dvm(a.x - b.x, a.y - b.y, a.z - b.z); }
static dv dv_scale(dv a, double s) { return dvm(a.x * s, a.y * s, a.z * s); }
static double dv_dot(dv a, dv b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static double dv_len(dv a) { return sqrt(dv_dot(a, a)); }
static dv dv_norm(dv a) { double l = dv_len(a); return l > 0 ? dv_scale(a, 1.0 / l) : a; }
static vec3 to_f(dv a) { return v3((float)a.x, (float)a.y, (float)a.z); }
static dv to_d(vec3 a) { return dvm(a.x, a.y, a.z); }
static double rnd(rng *r) { return (double)rng_next_float(r); }
static double comp(dv a, int k) { return k == 0 ? a.x : k == 1 ? a.y : a.z; }

/* ---- the test grid ----------------------------------------------------------
 * A torus's distance (radii 0.27 and 0.13 about the centre, axis z) plus a
 * small wobble (so that the values are no distance and the voxels differ),
 * on 10 x 9 x 8 points, under a to_world that rotates, scales unevenly and
 * translates. */
#define RX 10
#define RY 9
#define RZ 8
#define NG (RX * RY * RZ)

typedef struct world {
    double g[NG];      /* the values the references read */
    float gf[NG];      /* the shape's copy */
    double m[3][4];    /* to_world */
    double inv[3][4];  /* to_object */
    shape sh;
} world;

static size_t gidx(int i, int j, int k) { return ((size_t)k * RY + (size_t)j) * RX + (size_t)i; }

static void make_world(world *w, bool smooth)
{
    memset(w, 0, sizeof *w);
    for (int k = 0; k < RZ; ++k)
        for (int j = 0; j < RY; ++j)
            for (int i = 0; i < RX; ++i) {
                double x = i / (double)(RX - 1) - 0.5, y = j / (double)(RY - 1) - 0.5, z = k / (double)(RZ - 1) - 0.5;
                double q = sqrt(x * x + y * y) - 0.27;
                w->g[gidx(i, j, k)] = sqrt(q * q + z * z) - 0.13 + 0.02 * sin(7.0 * x + 3.0 * y) * cos(5.0 * z);
            }
    for (size_t n = 0; n < NG; ++n) w->gf[n] = (float)w->g[n];
    /* to_world = T * R_x(35 deg) * S(1.6, 1.2, 0.9) */
    double c = cos(35.0 * PI_D / 180.0), s = sin(35.0 * PI_D / 180.0);
    double S[3] = {1.6, 1.2, 0.9};
    double R[3][3] = {{1, 0, 0}, {0, c, -s}, {0, s, c}};
    double T[3] = {0.3, -0.2, 1.1};
    for (int r = 0; r < 3; ++r) {
        for (int q = 0; q < 3; ++q) w->m[r][q] = R[r][q] * S[q];
        w->m[r][3] = T[r];
    }
    /* inverse: S^-1 R^T (x - T) */
    for (int r = 0; r < 3; ++r) {
        double t = 0.0;
        for (int q = 0; q < 3; ++q) {
            w->inv[r][q] = R[q][r] / S[r];
            t += w->inv[r][q] * T[q];
        }
        w->inv[r][3] = -t;
    }
    shape *sh = &w->sh;
    sh->kind = SHAPE_SDF;
    sh->grid = w->gf;
    sh->grid_res[0] = RX;
    sh->grid_res[1] = RY;
    sh->grid_res[2] = RZ;
    sh->grid_smooth = smooth;
    sh->grid_to_world = mat4_identity();
    sh->grid_to_object = mat4_identity();
    for (int r = 0; r < 3; ++r)
        for (int q = 0; q < 4; ++q) {
            sh->grid_to_world.m[r][q] = (float)w->m[r][q];
            sh->grid_to_object.m[r][q] = (float)w->inv[r][q];
        }
    sh->bsdf = 0;
    sh->emitter = PN_NONE;
}

static dv apply(const double m[3][4], dv p, double wgt)
{
    return dvm(m[0][0] * p.x + m[0][1] * p.y + m[0][2] * p.z + m[0][3] * wgt,
               m[1][0] * p.x + m[1][1] * p.y + m[1][2] * p.z + m[1][3] * wgt,
               m[2][0] * p.x + m[2][1] * p.y + m[2][2] * p.z + m[2][3] * wgt);
}

/* ---- reference field, hits, normals (double) ------------------------------- */
static const int RES[3] = {RX, RY, RZ};

/* The global interpolant at grid coordinates q, clamped to the grid. */
static double field_q(const double *g, dv q)
{
    int c[3];
    double f[3];
    for (int a = 0; a < 3; ++a) {
        double x = comp(q, a), hi = RES[a] - 1;
        x = x < 0 ? 0 : (x > hi ? hi : x);
        int i = (int)floor(x);
        if (i > RES[a] - 2) i = RES[a] - 2;
        c[a] = i;
        f[a] = x - i;
    }
    double acc = 0.0;
    for (int k = 0; k < 8; ++k) {
        int b[3] = {k & 1, (k >> 1) & 1, (k >> 2) & 1};
        double wgt = 1.0;
        for (int a = 0; a < 3; ++a) wgt *= b[a] ? f[a] : 1.0 - f[a];
        acc += wgt * g[gidx(c[0] + b[0], c[1] + b[1], c[2] + b[2])];
    }
    return acc;
}

static dv obj_to_q(dv p) { return dvm(p.x * (RX - 1), p.y * (RY - 1), p.z * (RZ - 1)); }

/* The field at a world point. */
static double field_w(const world *w, const double *g, dv p) { return field_q(g, obj_to_q(apply(w->inv, p, 1.0))); }

/* The first t in (t0, t1) where the field along o + t d changes sign. */
static bool ref_hit(const world *w, const double *g, dv o, dv d, double t0, double t1, double *t)
{
    /* step: 1/256 of the smallest voxel along the ray */
    dv dq = obj_to_q(apply(w->inv, d, 0.0));
    double speed = fmax(fabs(dq.x), fmax(fabs(dq.y), fabs(dq.z)));
    double h = 1.0 / (256.0 * speed);
    double a = t0, fa = field_w(w, g, dv_add(o, dv_scale(d, a)));
    for (double b = t0 + h; b < t1 + h; b += h) {
        double bb = b > t1 ? t1 : b;
        double fb = field_w(w, g, dv_add(o, dv_scale(d, bb)));
        if ((fa < 0) != (fb < 0) || fb == 0.0) {
            for (int it = 0; it < 200; ++it) {
                double m = 0.5 * (a + bb), fm = field_w(w, g, dv_add(o, dv_scale(d, m)));
                if ((fm < 0) == (fa < 0)) a = m, fa = fm;
                else bb = m;
            }
            *t = 0.5 * (a + bb);
            return true;
        }
        a = bb;
        fa = fb;
    }
    return false;
}

/* World normal from an object-space direction: normalize(L^-T g). */
static dv to_world_normal(const world *w, dv g)
{
    dv r = dvm(w->inv[0][0] * g.x + w->inv[1][0] * g.y + w->inv[2][0] * g.z,
               w->inv[0][1] * g.x + w->inv[1][1] * g.y + w->inv[2][1] * g.z,
               w->inv[0][2] * g.x + w->inv[1][2] * g.y + w->inv[2][2] * g.z);
    return dv_norm(r);
}

/* The patch of voxel v extended beyond it, at grid coordinates q. */
static double patch_q(const double *g, const int v[3], dv q)
{
    double f[3] = {q.x - v[0], q.y - v[1], q.z - v[2]}, acc = 0.0;
    for (int k = 0; k < 8; ++k) {
        int b[3] = {k & 1, (k >> 1) & 1, (k >> 2) & 1};
        double wgt = 1.0;
        for (int a = 0; a < 3; ++a) wgt *= b[a] ? f[a] : 1.0 - f[a];
        acc += wgt * g[gidx(v[0] + b[0], v[1] + b[1], v[2] + b[2])];
    }
    return acc;
}

/* Geometric normal at world point p of voxel v: the patch's gradient by
 * central differences (object space). */
static dv ref_ng(const world *w, const double *g, const int v[3], dv p)
{
    dv po = apply(w->inv, p, 1.0), grad;
    const double e = 1e-6;
    double gr[3];
    for (int a = 0; a < 3; ++a) {
        dv dp = dvm(a == 0 ? e : 0, a == 1 ? e : 0, a == 2 ? e : 0);
        gr[a] = (patch_q(g, v, obj_to_q(dv_add(po, dp))) - patch_q(g, v, obj_to_q(dv_sub(po, dp)))) / (2 * e);
    }
    grad = dvm(gr[0], gr[1], gr[2]);
    return to_world_normal(w, grad);
}

/* Mitsuba's smooth normal at world point p. */
static dv ref_ns(const world *w, const double *g, dv p)
{
    dv q = obj_to_q(apply(w->inv, p, 1.0));
    int r[3] = {(int)lround(q.x), (int)lround(q.y), (int)lround(q.z)};
    dv n[8];
    bool ok[8];
    for (int k = 0; k < 8; ++k) {
        int v[3] = {r[0] - 1 + (k & 1), r[1] - 1 + ((k >> 1) & 1), r[2] - 1 + ((k >> 2) & 1)};
        ok[k] = v[0] >= 0 && v[1] >= 0 && v[2] >= 0;
        double gr[3];
        for (int a = 0; a < 3; ++a) {
            double q0[3] = {q.x, q.y, q.z}, q1[3] = {q.x, q.y, q.z};
            q0[a] = v[a];
            q1[a] = v[a] + 1;
            gr[a] = (field_q(g, dvm(q1[0], q1[1], q1[2])) - field_q(g, dvm(q0[0], q0[1], q0[2]))) * (RES[a] - 1);
        }
        n[k] = ok[k] ? dv_norm(dvm(gr[0], gr[1], gr[2])) : dvm(0, 0, 0);
    }
    double u[3] = {q.x - r[0] + 0.5, q.y - r[1] + 0.5, q.z - r[2] + 0.5};
    for (int a = 0; a < 3; ++a) {
        bool lo = true, hi = true;
        for (int k = 0; k < 8; ++k) {
            if (((k >> a) & 1) == 0) lo = lo && !ok[k];
            else hi = hi && !ok[k];
        }
        if (lo) u[a] = 1;
        if (hi) u[a] = 0;
    }
    dv acc = dvm(0, 0, 0);
    for (int k = 0; k < 8; ++k) {
        double wgt = 1.0;
        for (int a = 0; a < 3; ++a) wgt *= ((k >> a) & 1) ? u[a] : 1.0 - u[a];
        acc = dv_add(acc, dv_scale(n[k], wgt));
    }
    return to_world_normal(w, acc);
}

/* ---- the tracer's hits against the reference --------------------------------- */
static void random_ray(rng *r, const world *w, dv *o, dv *d)
{
    /* from a sphere of radius 4 around the grid's centre toward a point near the centre */
    dv c = apply(w->m, dvm(0.5, 0.5, 0.5), 1.0);
    double z = 2.0 * rnd(r) - 1.0, phi = 2.0 * PI_D * rnd(r), s = sqrt(1 - z * z);
    *o = dv_add(c, dvm(4 * s * cos(phi), 4 * s * sin(phi), 4 * z));
    dv target = dv_add(c, dvm(0.9 * (rnd(r) - 0.5), 0.9 * (rnd(r) - 0.5), 0.7 * (rnd(r) - 0.5)));
    *d = dv_norm(dv_sub(target, *o));
}

typedef struct tracer {
    void *dev;
    accel *a;
    scene s;
} tracer;

static void tracer_build(tracer *tr, world *w)
{
    errbuf err;
    memset(tr, 0, sizeof *tr);
    assert_int_equal(accel_device_create(&tr->dev, &err), PN_OK);
    tr->s.shapes = &w->sh;
    tr->s.shape_count = 1;
    assert_int_equal(accel_build(tr->dev, &tr->s, &tr->a, &err), PN_OK);
}

static void tracer_free(tracer *tr)
{
    accel_free(tr->a);
    accel_device_free(tr->dev);
}

/* 3000 random rays: hit or miss as the reference says, at its distance
 * within 2e-6 of the ray's length to the grid; the occlusion query agrees.
 * The tracer may find a crossing the reference's steps pass over, where the
 * ray grazes the surface (the field dips below zero by less than 1e-6 over
 * less than a step): at most 3 of them (1 measured). */
static void hits_match_reference(void **state)
{
    (void)state;
    world w;
    make_world(&w, false);
    tracer tr;
    tracer_build(&tr, &w);
    rng r;
    r = rng_make(17, 0, 0, 0);
    int hits = 0, misses = 0, grazing = 0;
    for (int k = 0; k < 3000; ++k) {
        dv o, d;
        random_ray(&r, &w, &o, &d);
        o = to_d(to_f(o));
        d = to_d(to_f(d));
        double tr_ref = 0.0;
        bool ref = ref_hit(&w, w.g, o, d, 0.0, 10.0, &tr_ref);
        ray_hit h;
        bool got = accel_intersect(tr.a, to_f(o), to_f(d), 0.0f, INFINITY, &h);
        if (got && !ref) {
            /* a crossing thinner than the reference's step: the field dips below zero near the
               tracer's t by less than 1e-6 (a ray grazing the surface) */
            double lo = INFINITY;
            for (int q = -64; q <= 64; ++q) {
                double tq = (double)h.t + q * 1e-6;
                lo = fmin(lo, field_w(&w, w.g, dv_add(o, dv_scale(d, tq))));
            }
            fprintf(stderr, "  ray %d: grazing hit at t %.6f the reference stepped over (field down to %.1e)\n", k,
                    (double)h.t, lo);
            assert_true(lo < 0.0 && lo > -1e-6);
            ++grazing;
            ref = true;
            tr_ref = (double)h.t;
        }
        assert_int_equal(got, ref);
        assert_int_equal(accel_occluded(tr.a, to_f(o), to_f(d), 0.0f, INFINITY), ref);
        if (!got) {
            ++misses;
            continue;
        }
        ++hits;
        assert_true(fabs((double)h.t - tr_ref) < 2e-6 * 4.0);
        assert_int_equal(h.shape, 0);
        assert_true(h.prim < sdf_voxel_total(&w.sh));
    }
    fprintf(stderr, "  %d hits, %d misses, %d grazing hits the reference missed\n", hits, misses, grazing);
    assert_true(hits > 1000 && misses > 300 && grazing <= 3);
    tracer_free(&tr);
}

/* One voxel whose field along the diagonal u = v = s at height w is
 * f = w - 1/2 + 2 (s - 1/2)^2: positive on all of the voxel's faces the ray
 * crosses, negative between s = 1/2 -+ sqrt((1/2 - w) / 2). A solver that
 * looked only at the ends would miss it; the cubic's turning point splits
 * it. At w = 0.4999 the crossings are 0.014 apart (a grazing ray); at
 * w = 0.5001 the ray passes 1e-4 above the surface and misses. */
static void grazing_inside_one_voxel(void **state)
{
    (void)state;
    /* f(u, v, w) = w + 2uv - u - v on the unit cube */
    float g[8] = {0, -1, -1, 0, 1, 0, 0, 1};
    shape sh;
    memset(&sh, 0, sizeof sh);
    sh.kind = SHAPE_SDF;
    sh.grid = g;
    sh.grid_res[0] = sh.grid_res[1] = sh.grid_res[2] = 2;
    sh.grid_to_world = mat4_identity();
    sh.grid_to_object = mat4_identity();
    const double ws[3] = {0.45, 0.4999, 0.5001};
    for (int k = 0; k < 3; ++k) {
        vec3 o = v3(-0.5f, -0.5f, (float)ws[k]), d = v3(0.70710678f, 0.70710678f, 0.0f);
        float t;
        bool hit = sdf_intersect(&sh, 0, o, d, 0.0f, INFINITY, &t);
        if (ws[k] > 0.5) {
            assert_false(hit);
            continue;
        }
        assert_true(hit);
        double s = 0.5 - sqrt((0.5 - (double)(float)ws[k]) / 2.0);
        double want = (0.5 + s) * sqrt(2.0);
        assert_true(fabs((double)t - want) < 2e-6);
    }
}

/* The normals of tracer hits against the references: analytic (ng, and ns
 * with normals="analytic") and smooth. */
static void normals_match_reference(void **state)
{
    (void)state;
    for (int smooth = 0; smooth < 2; ++smooth) {
        world w;
        make_world(&w, smooth != 0);
        tracer tr;
        tracer_build(&tr, &w);
        rng r;
        r = rng_make(5, 0, 0, 0);
        double worst_g = 0, worst_s = 0;
        int n = 0;
        for (int k = 0; k < 600; ++k) {
            dv o, d;
            random_ray(&r, &w, &o, &d);
            ray_hit rh;
            if (!accel_intersect(tr.a, to_f(o), to_f(d), 0.0f, INFINITY, &rh)) continue;
            surface_hit h;
            shape_fill_hit(&w.sh, 0, to_f(o), to_f(d), rh.t, rh.prim, rh.bary, &h);
            uint32_t v[3];
            sdf_voxel_coords(&w.sh, rh.prim, v);
            int vi[3] = {(int)v[0], (int)v[1], (int)v[2]};
            dv p = to_d(h.p);
            dv ng = ref_ng(&w, w.g, vi, p), ns = smooth ? ref_ns(&w, w.g, p) : ng;
            worst_g = fmax(worst_g, dv_len(dv_sub(to_d(h.ng), ng)));
            worst_s = fmax(worst_s, dv_len(dv_sub(to_d(h.ns), ns)));
            assert_true(fabsf(v3_length(h.ns) - 1.0f) < 1e-5f);
            ++n;
        }
        fprintf(stderr, "  %s: %d hits, worst |ng - ref| %.2e, |ns - ref| %.2e\n", smooth ? "smooth" : "analytic", n,
                worst_g, worst_s);
        assert_true(n > 200);
        assert_true(worst_g < 1e-4 && worst_s < 1e-4);
        tracer_free(&tr);
    }
}

/* ---- tangents -------------------------------------------------------------------- */
typedef struct ref_out { double t; dv p, ng, ns; } ref_out;

/* The reference hit of o + t d near t_guess in voxel v with grid g. */
static bool ref_at(const world *w, const double *g, const int v[3], dv o, dv d, double t_guess, bool smooth,
                   ref_out *out)
{
    /* Newton on the voxel's patch along the ray, from the unperturbed t */
    double t = t_guess;
    for (int it = 0; it < 50; ++it) {
        const double e = 1e-7;
        double f = patch_q(g, v, obj_to_q(apply(w->inv, dv_add(o, dv_scale(d, t)), 1.0)));
        double f1 = patch_q(g, v, obj_to_q(apply(w->inv, dv_add(o, dv_scale(d, t + e)), 1.0)));
        double f0 = patch_q(g, v, obj_to_q(apply(w->inv, dv_add(o, dv_scale(d, t - e)), 1.0)));
        double step = f / ((f1 - f0) / (2 * e));
        t -= step;
        if (fabs(step) < 1e-14) break;
    }
    out->t = t;
    out->p = dv_add(o, dv_scale(d, t));
    out->ng = ref_ng(w, g, v, out->p);
    out->ns = smooth ? ref_ns(w, g, out->p) : out->ng;
    return isfinite(t);
}

/* Central differences of the reference against shape_hit_tangent for
 * tangents of o, of d, and of the grid values (random values on the
 * 4 x 4 x 4 points around the hit), at 80 hits per normal mode, and the
 * adjoint against the tangent. */
static void tangents_match_fd(void **state)
{
    (void)state;
    for (int smooth = 0; smooth < 2; ++smooth) {
        world w;
        make_world(&w, smooth != 0);
        tracer tr;
        tracer_build(&tr, &w);
        rng r;
        r = rng_make(11, 0, 0, 0);
        double worst[4] = {0, 0, 0, 0}, worst_adj = 0;
        int n = 0;
        for (int k = 0; k < 400 && n < 80; ++k) {
            dv o, d;
            random_ray(&r, &w, &o, &d);
            ray_hit rh;
            vec3 of = to_f(o), df = to_f(d);
            if (!accel_intersect(tr.a, of, df, 0.0f, INFINITY, &rh)) continue;
            surface_hit h;
            shape_fill_hit(&w.sh, 0, of, df, rh.t, rh.prim, rh.bary, &h);
            uint32_t v[3];
            sdf_voxel_coords(&w.sh, rh.prim, v);
            int vi[3] = {(int)v[0], (int)v[1], (int)v[2]};
            /* keep away from voxel faces (where the smooth normal's nearest grid point or the
               voxel would change under the perturbation) and from grazing hits */
            dv q = obj_to_q(apply(w.inv, to_d(h.p), 1.0));
            bool near_face = false;
            for (int a = 0; a < 3; ++a) {
                double fr = comp(q, a) - floor(comp(q, a));
                if (fr < 0.02 || fr > 0.98 || fabs(fr - 0.5) < 0.02) near_face = true;
            }
            if (near_face || fabs(dv_dot(to_d(h.ng), d)) < 0.15) continue;
            ++n;
            /* the tangent: o', d' and grid' */
            dv od = dvm(rnd(&r) - 0.5, rnd(&r) - 0.5, rnd(&r) - 0.5);
            dv dd = dvm(rnd(&r) - 0.5, rnd(&r) - 0.5, rnd(&r) - 0.5);
            static float gt[NG];
            double gtd[NG];
            memset(gt, 0, sizeof gt);
            for (int kk = 0; kk < RZ; ++kk)
                for (int jj = 0; jj < RY; ++jj)
                    for (int ii = 0; ii < RX; ++ii) {
                        bool near = abs(ii - vi[0] - 1) <= 2 && abs(jj - vi[1] - 1) <= 2 && abs(kk - vi[2] - 1) <= 2;
                        gt[gidx(ii, jj, kk)] = near ? (float)(0.2 * (rnd(&r) - 0.5)) : 0.0f;
                    }
            for (size_t m = 0; m < NG; ++m) gtd[m] = gt[m];
            shape_tangent st;
            memset(&st, 0, sizeof st);
            st.grid = gt;
            hit_tangent ht;
            shape_hit_tangent(&w.sh, &h, of, df, to_f(od), to_f(dd), &st, &ht);
            /* central differences */
            const double eps = 1e-5;
            ref_out rp, rm;
            double gp[NG], gm[NG];
            for (size_t m = 0; m < NG; ++m) {
                gp[m] = w.g[m] + eps * gtd[m];
                gm[m] = w.g[m] - eps * gtd[m];
            }
            dv o_ = to_d(of), d_ = to_d(df);
            assert_true(ref_at(&w, gp, vi, dv_add(o_, dv_scale(od, eps)), dv_add(d_, dv_scale(dd, eps)), h.t, smooth, &rp));
            assert_true(ref_at(&w, gm, vi, dv_sub(o_, dv_scale(od, eps)), dv_sub(d_, dv_scale(dd, eps)), h.t, smooth, &rm));
            double fd_t = (rp.t - rm.t) / (2 * eps);
            dv fd_p = dv_scale(dv_sub(rp.p, rm.p), 1 / (2 * eps));
            dv fd_ng = dv_scale(dv_sub(rp.ng, rm.ng), 1 / (2 * eps));
            dv fd_ns = dv_scale(dv_sub(rp.ns, rm.ns), 1 / (2 * eps));
            double scale_p = 1.0 + dv_len(fd_p), scale_n = 1.0 + dv_len(fd_ns) + dv_len(fd_ng);
            worst[0] = fmax(worst[0], fabs((double)ht.t - fd_t) / (1.0 + fabs(fd_t)));
            worst[1] = fmax(worst[1], dv_len(dv_sub(to_d(ht.p), fd_p)) / scale_p);
            worst[2] = fmax(worst[2], dv_len(dv_sub(to_d(ht.ng), fd_ng)) / scale_n);
            worst[3] = fmax(worst[3], dv_len(dv_sub(to_d(ht.ns), fd_ns)) / scale_n);
            /* adjoint: <a, J x> = <J^T a, x> */
            hit_adjoint adj;
            memset(&adj, 0, sizeof adj);
            adj.p = v3((float)(rnd(&r) - 0.5), (float)(rnd(&r) - 0.5), (float)(rnd(&r) - 0.5));
            adj.ng = v3((float)(rnd(&r) - 0.5), (float)(rnd(&r) - 0.5), (float)(rnd(&r) - 0.5));
            adj.ns = v3((float)(rnd(&r) - 0.5), (float)(rnd(&r) - 0.5), (float)(rnd(&r) - 0.5));
            static float gbar[NG];
            memset(gbar, 0, sizeof gbar);
            vec3 ob = v3s(0.0f), db = v3s(0.0f);
            shape_grad sg;
            memset(&sg, 0, sizeof sg);
            sg.grid = gbar;
            d_shape_hit(&w.sh, &h, of, df, &adj, &ob, &db, &sg);
            double lhs = (double)v3_dot(adj.p, ht.p) + (double)v3_dot(adj.ng, ht.ng) + (double)v3_dot(adj.ns, ht.ns);
            double rhs = (double)v3_dot(ob, to_f(od)) + (double)v3_dot(db, to_f(dd)), mag = fabs(rhs);
            for (size_t m = 0; m < NG; ++m) {
                rhs += (double)gbar[m] * (double)gt[m];
                mag += fabs((double)gbar[m] * (double)gt[m]);
            }
            worst_adj = fmax(worst_adj, fabs(lhs - rhs) / (1e-3 + mag));
        }
        fprintf(stderr, "  %s: %d hits, worst relative error t %.2e p %.2e ng %.2e ns %.2e, adjoint %.2e\n",
                smooth ? "smooth" : "analytic", n, worst[0], worst[1], worst[2], worst[3], worst_adj);
        assert_true(n >= 60);
        for (int a = 0; a < 4; ++a) assert_true(worst[a] < 2e-3);
        assert_true(worst_adj < 1e-4);
        tracer_free(&tr);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(hits_match_reference),
        cmocka_unit_test(grazing_inside_one_voxel),
        cmocka_unit_test(normals_match_reference),
        cmocka_unit_test(tangents_match_fd),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
