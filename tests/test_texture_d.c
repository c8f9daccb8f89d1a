/* Texture and envmap derivatives: texture_eval_duv against central finite
 * differences of texture_eval for every wrap mode (with uv scale and offset),
 * the mirror's sign flip and the clamp's flat border, nearest filtering's zero
 * derivative; the data tangent against the difference of two lookups of
 * perturbed data (the lookup is linear in the data) and the adjoint against
 * the tangent (<a, J v> == <J^T a, v>); the same for the envmap; and the
 * shape point an area emitter sample reports. Scenes and textures are built in
 * code; fixed seeds. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "emitters/emitter.h"
#include "emitters/kinds.h"
#include "math/rng.h"
#include "textures/texture.h"

static float rand_range(rng *r, float lo, float hi) { return lo + (hi - lo) * rng_next_float(r); }

/* A w x h texture of random texels in [0, 1) (distinct, so a derivative that
 * picks the wrong texel pair shows). */
static texture make_texture(rng *r, uint32_t w, uint32_t h, tex_filter filter, tex_wrap wrap)
{
    texture t;
    memset(&t, 0, sizeof t);
    t.width = w;
    t.height = h;
    t.filter = filter;
    t.wrap = wrap;
    t.uv_scale[0] = t.uv_scale[1] = 1.0f;
    t.data = malloc(sizeof(float) * 3 * w * h);
    assert_non_null(t.data);
    for (uint32_t k = 0; k < 3 * w * h; ++k) t.data[k] = rng_next_float(r);
    return t;
}

static float *random_array(rng *r, size_t n, float lo, float hi)
{
    float *a = malloc(sizeof(float) * n);
    assert_non_null(a);
    for (size_t k = 0; k < n; ++k) a[k] = rand_range(r, lo, hi);
    return a;
}

/* Distance of x from the nearest integer. */
static float dist_to_int(float x) { return fabsf(x - roundf(x)); }

static double vdot(vec3 a, vec3 b) { return (double)a.x * (double)b.x + (double)a.y * (double)b.y + (double)a.z * (double)b.z; }

static float vmaxabs(vec3 a) { return fmaxf(fabsf(a.x), fmaxf(fabsf(a.y), fabsf(a.z))); }

static const tex_wrap WRAPS[3] = {TEX_WRAP_REPEAT, TEX_WRAP_MIRROR, TEX_WRAP_CLAMP};

/* ---- texture_eval_duv ---------------------------------------------------- */
static void test_duv_matches_finite_differences(void **state)
{
    (void)state;
    rng r = rng_make(71, 0, 0, 0);
    /* Scales of both signs (a negative scale flips the derivative) and
     * offsets that move the seams off the unit lattice. */
    const float scales[3][2] = {{1.0f, 1.0f}, {1.7f, -0.8f}, {-1.3f, 2.1f}};
    const float offsets[3][2] = {{0.0f, 0.0f}, {0.23f, -0.41f}, {-1.6f, 0.7f}};
    for (int wi = 0; wi < 3; ++wi)
        for (int si = 0; si < 3; ++si) {
            texture t = make_texture(&r, 5, 4, TEX_FILTER_BILINEAR, WRAPS[wi]);
            t.uv_scale[0] = scales[si][0];
            t.uv_scale[1] = scales[si][1];
            t.uv_offset[0] = offsets[si][0];
            t.uv_offset[1] = offsets[si][1];
            int checked = 0, nonzero = 0;
            for (int it = 0; it < 4000 && checked < 600; ++it) {
                /* uv drawn so that the scaled coordinates u s + o cover a
                 * few periods (repeat, mirror), or the clamp's interior with
                 * a margin of flat border */
                float lo = WRAPS[wi] == TEX_WRAP_CLAMP ? -0.5f : -2.0f, hi = WRAPS[wi] == TEX_WRAP_CLAMP ? 1.5f : 3.0f;
                vec2 uv = v2((rand_range(&r, lo, hi) - t.uv_offset[0]) / t.uv_scale[0],
                             (rand_range(&r, lo, hi) - t.uv_offset[1]) / t.uv_scale[1]);
                /* Texel coordinates before the fold: bilinear interpolation
                 * has its kinks where these are integers (texel-centre lines;
                 * the repeat and mirror seams fall half-way between centres,
                 * where the lookup stays smooth, and the clamp's flat border
                 * starts at the outer centre lines). With h = 1e-3 a step moves
                 * x by at most 1e-3 * 2.1 * 5 ~ 0.011 texels; a margin of 0.03
                 * keeps both FD points in the same cell. */
                float x = (uv.x * t.uv_scale[0] + t.uv_offset[0]) * 5.0f - 0.5f;
                float y = (uv.y * t.uv_scale[1] + t.uv_offset[1]) * 4.0f - 0.5f;
                if (dist_to_int(x) < 0.03f || dist_to_int(y) < 0.03f) continue;
                vec3 d_du, d_dv;
                vec3 f = texture_eval_duv(&t, uv, &d_du, &d_dv);
                /* the value is the primal lookup, bit for bit */
                vec3 f0 = texture_eval(&t, uv);
                assert_memory_equal(&f, &f0, sizeof f);
                /* Central differences with the step actually taken in float
                 * (u + h rounds), so the only error is rounding: lookups of
                 * size ~1 rounded to ~1e-7 over 2h = 2e-3 (5e-5), and the
                 * rounding of the scaled coordinate (~4e-7 at |u s + o| < 8)
                 * over a scaled step >= 1.6e-3 (3e-4 relative). Bilinear is
                 * linear along u within a cell, so there is no truncation
                 * error: 1e-3 * (1 + |d|) has a 3x margin. */
                const float h = 1e-3f;
                float up = uv.x + h, um = uv.x - h, vp = uv.y + h, vm = uv.y - h;
                vec3 fd_u = v3_scale(v3_sub(texture_eval(&t, v2(up, uv.y)), texture_eval(&t, v2(um, uv.y))), 1.0f / (up - um));
                vec3 fd_v = v3_scale(v3_sub(texture_eval(&t, v2(uv.x, vp)), texture_eval(&t, v2(uv.x, vm))), 1.0f / (vp - vm));
                assert_true(vmaxabs(v3_sub(fd_u, d_du)) <= 1e-3f * (1.0f + vmaxabs(d_du)));
                assert_true(vmaxabs(v3_sub(fd_v, d_dv)) <= 1e-3f * (1.0f + vmaxabs(d_dv)));
                if (vmaxabs(d_du) > 0.1f) ++nonzero;
                ++checked;
            }
            /* Enough points were tested, and most have a slope (random texels
             * differ by ~0.3, times the chain factor ~5), so the test does not
             * pass on zeros. Expected slopes: all points for repeat; 4/5 for
             * mirror (flat for one texel around each mirror seam); 2/5 for
             * clamp (flat outside the outer centres, [0.1, 0.9] of [-0.5, 1.5]). */
            assert_true(checked == 600);
            assert_true(nonzero > (WRAPS[wi] == TEX_WRAP_CLAMP ? 150 : 400));
            free(t.data);
        }
}

/* Mirror: the lookup is symmetric about u = 1 (texture_eval(1 + e) ==
 * texture_eval(1 - e)), so the derivative flips sign there; clamp: outside
 * the outer texel centres the lookup is constant and the derivative is 0. */
static void test_duv_mirror_and_clamp(void **state)
{
    (void)state;
    rng r = rng_make(72, 0, 0, 0);
    texture tm = make_texture(&r, 6, 3, TEX_FILTER_BILINEAR, TEX_WRAP_MIRROR);
    texture tc = make_texture(&r, 6, 3, TEX_FILTER_BILINEAR, TEX_WRAP_CLAMP);
    int nonzero = 0;
    for (int it = 0; it < 500; ++it) {
        /* e in (0, 1), kept off the texel-centre lines (k + 0.5) / 6 */
        float e = rand_range(&r, 0.0f, 1.0f);
        if (dist_to_int(e * 6.0f - 0.5f) < 0.01f) continue;
        float v = rand_range(&r, 0.0f, 1.0f);
        vec3 a_du, a_dv, b_du, b_dv;
        texture_eval_duv(&tm, v2(1.0f + e, v), &a_du, &a_dv);
        texture_eval_duv(&tm, v2(1.0f - e, v), &b_du, &b_dv);
        /* the same four texels with the same weights up to the rounding of
         * 1 +- e (6e-8 in the weights, times texel differences of ~1 times
         * the chain factor 6): 1e-5 */
        assert_true(vmaxabs(v3_add(a_du, b_du)) <= 1e-5f * (1.0f + vmaxabs(a_du)));
        assert_true(vmaxabs(v3_sub(a_dv, b_dv)) <= 1e-5f * (1.0f + vmaxabs(a_dv)));
        if (vmaxabs(a_du) > 0.1f) ++nonzero;
    }
    assert_true(nonzero > 200);
    /* clamp: u < 0.5 / 6 or u > 1 - 0.5 / 6 (and far outside the fold range
     * [-1, 2]) is flat in u: exactly zero, since both texels are the same */
    const float flat_u[6] = {0.05f, -0.3f, -5.0f, 0.95f, 1.5f, 40.0f};
    for (int k = 0; k < 6; ++k) {
        vec3 d_du, d_dv;
        texture_eval_duv(&tc, v2(flat_u[k], 0.4f), &d_du, &d_dv);
        assert_true(vmaxabs(d_du) == 0.0f);
        /* ...while v = 0.4 is inside, so d/dv is a real slope */
        assert_true(vmaxabs(d_dv) > 0.0f);
    }
    free(tm.data);
    free(tc.data);
}

static void test_duv_nearest_is_zero(void **state)
{
    (void)state;
    rng r = rng_make(73, 0, 0, 0);
    for (int wi = 0; wi < 3; ++wi) {
        texture t = make_texture(&r, 4, 4, TEX_FILTER_NEAREST, WRAPS[wi]);
        t.uv_scale[0] = 1.9f;
        t.uv_offset[1] = 0.3f;
        for (int it = 0; it < 200; ++it) {
            vec2 uv = v2(rand_range(&r, -2.0f, 3.0f), rand_range(&r, -2.0f, 3.0f));
            vec3 d_du = v3s(1.0f), d_dv = v3s(1.0f);
            vec3 f = texture_eval_duv(&t, uv, &d_du, &d_dv);
            vec3 f0 = texture_eval(&t, uv);
            /* piecewise constant: exactly zero; the value is the primal's */
            assert_memory_equal(&f, &f0, sizeof f);
            assert_true(vmaxabs(d_du) == 0.0f && vmaxabs(d_dv) == 0.0f);
        }
        free(t.data);
    }
}

/* ---- texture data tangent and adjoint ------------------------------------ */
static void test_texture_data_tangent_and_adjoint(void **state)
{
    (void)state;
    rng r = rng_make(74, 0, 0, 0);
    const uint32_t sizes[3][2] = {{5, 4}, {1, 3}, {7, 1}}; /* one-texel-wide images repeat a texel */
    for (int fi = 0; fi < 2; ++fi)
        for (int wi = 0; wi < 3; ++wi)
            for (int zi = 0; zi < 3; ++zi) {
                uint32_t w = sizes[zi][0], hgt = sizes[zi][1];
                size_t n = 3 * (size_t)w * hgt;
                texture t = make_texture(&r, w, hgt, fi ? TEX_FILTER_NEAREST : TEX_FILTER_BILINEAR, WRAPS[wi]);
                t.uv_scale[0] = -1.4f;
                t.uv_scale[1] = 2.3f;
                t.uv_offset[0] = 0.37f;
                t.uv_offset[1] = -0.11f;
                float *base = t.data;
                float *plus = malloc(sizeof(float) * n), *minus = malloc(sizeof(float) * n);
                float *d_data = malloc(sizeof(float) * n);
                assert_non_null(plus);
                assert_non_null(minus);
                assert_non_null(d_data);
                for (int it = 0; it < 100; ++it) {
                    /* seams and texel-centre lines included: the footprint
                     * does not depend on the data, so linearity holds anywhere */
                    vec2 uv = v2(rand_range(&r, -3.0f, 3.0f), rand_range(&r, -3.0f, 3.0f));
                    float *v = random_array(&r, n, -1.0f, 1.0f);
                    const float hs = 0.5f;
                    for (size_t k = 0; k < n; ++k) {
                        plus[k] = base[k] + hs * v[k];
                        minus[k] = base[k] - hs * v[k];
                    }
                    vec3 jv = texture_eval_data_tangent(&t, uv, v);
                    t.data = plus;
                    vec3 fp = texture_eval(&t, uv);
                    t.data = minus;
                    vec3 fm = texture_eval(&t, uv);
                    t.data = base;
                    vec3 fd = v3_scale(v3_sub(fp, fm), 1.0f / (2.0f * hs));
                    /* Linear, so no truncation error: only the rounding of
                     * base +- h v (values < 1.5, 1e-7) and of the blends
                     * (a few ulp of 1.5), over 2h = 1: 2e-6 absolute. */
                    assert_true(vmaxabs(v3_sub(fd, jv)) <= 2e-6f);
                    /* adjoint: <a, J v> == <J^T a, v>; d_data starts nonzero
                     * to check the adjoint accumulates rather than assigns */
                    vec3 a = v3(rand_range(&r, -1.0f, 1.0f), rand_range(&r, -1.0f, 1.0f), rand_range(&r, -1.0f, 1.0f));
                    for (size_t k = 0; k < n; ++k) d_data[k] = 0.25f;
                    d_texture_eval_data(&t, uv, a, d_data);
                    double lhs = vdot(a, jv), rhs = 0.0, mag = 0.0;
                    for (size_t k = 0; k < n; ++k) {
                        double g = (double)d_data[k] - 0.25;
                        rhs += g * (double)v[k];
                        mag += fabs(g * (double)v[k]);
                    }
                    /* Both sides are the same <= 12 products a_c w_k v_kc,
                     * formed in float in different orders (a few 1e-7
                     * relative each, and 0.25 + g rounds g to ~3e-8
                     * absolute): 1e-5 relative to the sum of magnitudes. */
                    assert_true(fabs(lhs - rhs) <= 1e-5 * (mag + fabs(lhs)) + 1e-7);
                    /* the weights sum to one: the data's own tangent is the value */
                    vec3 self = texture_eval_data_tangent(&t, uv, t.data);
                    vec3 f0 = texture_eval(&t, uv);
                    assert_memory_equal(&self, &f0, sizeof f0);
                    free(v);
                }
                free(plus);
                free(minus);
                free(d_data);
                free(t.data);
            }
}

/* Bump maps' second order: the mixed partial against central differences of
 * texture_eval_duv (d f_u / dv; d f_u / du is zero inside a cell), and the
 * partials' data tangent against differences of perturbed data with its
 * adjoint as its transpose (the partials are linear in the texels). */
static void test_duv2_and_gradient_data(void **state)
{
    (void)state;
    rng r = rng_make(75, 0, 0, 0);
    for (int wi = 0; wi < 3; ++wi) {
        texture t = make_texture(&r, 6, 5, TEX_FILTER_BILINEAR, WRAPS[wi]);
        t.uv_scale[0] = 1.3f;
        t.uv_scale[1] = -0.9f;
        t.uv_offset[0] = -0.21f;
        t.uv_offset[1] = 0.95f; /* v s + o in [0.14, 0.86]: inside the clamp's centres */
        size_t n = 3 * 6 * 5;
        float *v = random_array(&r, n, -1.0f, 1.0f), *g = malloc(sizeof(float) * n), *base = t.data;
        float *plus = malloc(sizeof(float) * n), *minus = malloc(sizeof(float) * n);
        assert_non_null(g);
        assert_non_null(plus);
        assert_non_null(minus);
        int checked = 0, nonzero = 0;
        for (int it = 0; it < 3000 && checked < 300; ++it) {
            vec2 uv = v2(rand_range(&r, 0.25f, 0.85f), rand_range(&r, 0.1f, 0.9f));
            float x = (uv.x * t.uv_scale[0] + t.uv_offset[0]) * 6.0f - 0.5f;
            float y = (uv.y * t.uv_scale[1] + t.uv_offset[1]) * 5.0f - 0.5f;
            /* a step of 1e-3 moves y by < 0.005 texels: both points in one cell */
            if (dist_to_int(x) < 0.03f || dist_to_int(y) < 0.03f) continue;
            vec3 du, dv, duv, dup, dvp, dum, dvm;
            texture_eval_duv2(&t, uv, &du, &dv, &duv);
            const float h = 1e-3f;
            float vp = uv.y + h, vm = uv.y - h;
            texture_eval_duv(&t, v2(uv.x, vp), &dup, &dvp);
            texture_eval_duv(&t, v2(uv.x, vm), &dum, &dvm);
            vec3 fd = v3_scale(v3_sub(dup, dum), 1.0f / (vp - vm));
            /* f_u is linear in v within a cell: rounding only, f_u ~ 10 rounded to 1e-6 over 2e-3 */
            assert_true(vmaxabs(v3_sub(fd, duv)) <= 2e-3f * (1.0f + vmaxabs(duv)));
            if (vmaxabs(duv) > 1.0f) ++nonzero;
            /* data: f_u and f_v of base +- v/2 */
            for (size_t k = 0; k < n; ++k) {
                plus[k] = base[k] + 0.5f * v[k];
                minus[k] = base[k] - 0.5f * v[k];
            }
            vec3 jdu, jdv, pu, pv, mu, mv;
            texture_eval_duv_data_tangent(&t, uv, v, &jdu, &jdv);
            t.data = plus;
            texture_eval_duv(&t, uv, &pu, &pv);
            t.data = minus;
            texture_eval_duv(&t, uv, &mu, &mv);
            t.data = base;
            /* linear: rounding of partials ~10 (1e-6) */
            assert_true(vmaxabs(v3_sub(v3_sub(pu, mu), jdu)) <= 1e-4f);
            assert_true(vmaxabs(v3_sub(v3_sub(pv, mv), jdv)) <= 1e-4f);
            vec3 au = v3(rand_range(&r, -1.0f, 1.0f), rand_range(&r, -1.0f, 1.0f), rand_range(&r, -1.0f, 1.0f));
            vec3 av = v3(rand_range(&r, -1.0f, 1.0f), rand_range(&r, -1.0f, 1.0f), rand_range(&r, -1.0f, 1.0f));
            for (size_t k = 0; k < n; ++k) g[k] = 0.25f;
            d_texture_eval_duv_data(&t, uv, au, av, g);
            double lhs = vdot(au, jdu) + vdot(av, jdv), rhs = 0.0, mag = 0.0;
            for (size_t k = 0; k < n; ++k) {
                rhs += ((double)g[k] - 0.25) * (double)v[k];
                mag += fabs(((double)g[k] - 0.25) * (double)v[k]);
            }
            assert_true(fabs(lhs - rhs) <= 1e-5 * (mag + fabs(lhs)) + 1e-6);
            ++checked;
        }
        assert_true(checked == 300 && nonzero > 200);
        free(v);
        free(g);
        free(plus);
        free(minus);
        free(t.data);
    }
}

/* mesh_attribute: the barycentric interpolation of a mesh's vertex
 * attribute (3 channels, and 1 channel as gray) times the scale, its
 * barycentric partials against differences (exact: it is linear), its data
 * tangent and adjoint; a lookup without a mesh hit is black. */
static void test_mesh_attribute(void **state)
{
    (void)state;
    float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0}, col[9] = {0.1f, 0.2f, 0.3f, 0.5f, 0.4f, 0.9f, 0.7f, 0.0f, 0.6f};
    float w1[3] = {0.25f, 0.75f, 0.5f};
    uint32_t faces[3] = {0, 1, 2};
    shape_attribute attrs[2] = {{"vertex_color", 3, col, false}, {"vertex_w", 1, w1, false}};
    shape sh;
    memset(&sh, 0, sizeof sh);
    sh.kind = SHAPE_MESH;
    sh.vertex_count = 3;
    sh.face_count = 1;
    sh.positions = pos;
    sh.faces = faces;
    sh.attributes = attrs;
    sh.attribute_count = 2;
    scene s;
    memset(&s, 0, sizeof s);
    s.shapes = &sh;
    s.shape_count = 1;
    texture t;
    memset(&t, 0, sizeof t);
    t.source = TEX_SOURCE_MESH_ATTRIBUTE;
    t.attribute = "vertex_color";
    t.attribute_scale = 2.0f;
    tex_point p = {v2(0.0f, 0.0f), 0, 0, v2(0.2f, 0.3f)};
    vec3 c = texture_eval_at(&s, &t, &p);
    /* 2 (0.5 (0.1, 0.2, 0.3) + 0.2 (0.5, 0.4, 0.9) + 0.3 (0.7, 0, 0.6)) */
    assert_true(fabsf(c.x - 0.72f) < 1e-6f && fabsf(c.y - 0.36f) < 1e-6f && fabsf(c.z - 1.02f) < 1e-6f);
    vec3 d1, d2;
    mesh_attribute_eval_dbary(&s, &t, &p, &d1, &d2);
    tex_point q = p;
    q.bary.x += 0.1f;
    vec3 c1 = texture_eval_at(&s, &t, &q);
    assert_true(vmaxabs(v3_sub(v3_scale(v3_sub(c1, c), 10.0f), d1)) < 1e-5f);
    q = p;
    q.bary.y += 0.1f;
    vec3 c2 = texture_eval_at(&s, &t, &q);
    assert_true(vmaxabs(v3_sub(v3_scale(v3_sub(c2, c), 10.0f), d2)) < 1e-5f);
    float vdot_[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, g[9] = {0};
    vec3 jt = mesh_attribute_eval_data_tangent(&s, &t, &p, vdot_);
    assert_true(fabsf(jt.x - 1.0f) < 1e-6f && fabsf(jt.y - 0.4f) < 1e-6f && fabsf(jt.z - 0.6f) < 1e-6f);
    vec3 a = v3(0.3f, -0.7f, 0.2f);
    d_mesh_attribute_eval_data(&s, &t, &p, a, g);
    double rhs = 0.0;
    for (int k = 0; k < 9; ++k) rhs += (double)g[k] * (double)vdot_[k];
    assert_true(fabs(vdot(a, jt) - rhs) < 1e-6);
    t.attribute = "vertex_w";
    c = texture_eval_at(&s, &t, &p);
    assert_true(fabsf(c.x - 2.0f * (0.5f * 0.25f + 0.2f * 0.75f + 0.3f * 0.5f)) < 1e-6f && c.x == c.y && c.y == c.z);
    float gw[3] = {0};
    d_mesh_attribute_eval_data(&s, &t, &p, v3(1.0f, 1.0f, 1.0f), gw);
    assert_true(fabsf(gw[0] - 3.0f) < 1e-6f && fabsf(gw[1] - 1.2f) < 1e-6f && fabsf(gw[2] - 1.8f) < 1e-6f);
    tex_point none = tex_point_uv(v2(0.3f, 0.3f));
    assert_true(v3_is_zero(texture_eval_at(&s, &t, &none)));
    t.attribute = "vertex_missing";
    assert_true(v3_is_zero(texture_eval_at(&s, &t, &p)));
}

/* ---- envmap data tangent and adjoint ------------------------------------- */
static mat4 rotation(vec3 a, float angle)
{
    mat4 m = mat4_identity();
    float c = cosf(angle), s = sinf(angle), t = 1.0f - c;
    m.m[0][0] = t * a.x * a.x + c;
    m.m[0][1] = t * a.x * a.y - s * a.z;
    m.m[0][2] = t * a.x * a.z + s * a.y;
    m.m[1][0] = t * a.x * a.y + s * a.z;
    m.m[1][1] = t * a.y * a.y + c;
    m.m[1][2] = t * a.y * a.z - s * a.x;
    m.m[2][0] = t * a.x * a.z - s * a.y;
    m.m[2][1] = t * a.y * a.z + s * a.x;
    m.m[2][2] = t * a.z * a.z + c;
    return m;
}

static void test_envmap_data_tangent_and_adjoint(void **state)
{
    (void)state;
    rng r = rng_make(75, 0, 0, 0);
    const uint32_t sizes[3][2] = {{12, 6}, {1, 4}, {5, 1}}; /* degenerate rows/columns too */
    for (int zi = 0; zi < 3; ++zi) {
        scene s;
        memset(&s, 0, sizeof s);
        uint32_t w = sizes[zi][0], hgt = sizes[zi][1];
        size_t n = 3 * (size_t)w * hgt;
        int32_t ti = scene_add_texture(&s);
        assert_true(ti >= 0);
        texture *t = &s.textures[ti];
        t->width = w;
        t->height = hgt;
        t->uv_scale[0] = t->uv_scale[1] = 1.0f;
        t->data = random_array(&r, n, 0.0f, 2.0f);
        int32_t k = scene_add_emitter(&s);
        assert_true(k >= 0);
        emitter *e = &s.emitters[k];
        emitter_set_defaults(e, EMITTER_ENVMAP);
        e->tex = ti;
        e->scale = 1.7f;
        e->to_world = rotation(v3_normalize(v3(0.3f, 1.0f, -0.5f)), 0.9f);
        assert_true(mat4_inverse(e->to_world, &e->to_local));
        assert_true(emitter_commit(&s, e));
        float *base = t->data;
        float *plus = malloc(sizeof(float) * n), *minus = malloc(sizeof(float) * n);
        float *d_data = malloc(sizeof(float) * n);
        assert_non_null(plus);
        assert_non_null(minus);
        assert_non_null(d_data);
        for (int it = 0; it < 300; ++it) {
            vec3 d;
            if (it < 4) {
                /* the poles and the u seam of the local frame */
                const vec3 loc[4] = {v3(0.0f, 1.0f, 0.0f), v3(0.0f, -1.0f, 0.0f), v3(0.0f, 0.0f, -1.0f), v3(1e-7f, 0.3f, -1.0f)};
                d = v3_normalize(mat4_vector(e->to_world, loc[it]));
            } else {
                d = v3_normalize(v3(rand_range(&r, -1.0f, 1.0f), rand_range(&r, -1.0f, 1.0f), rand_range(&r, -1.0f, 1.0f)));
            }
            float *v = random_array(&r, n, -1.0f, 1.0f);
            const float hs = 0.5f;
            for (size_t q = 0; q < n; ++q) {
                plus[q] = base[q] + hs * v[q];
                minus[q] = base[q] - hs * v[q];
            }
            vec3 jv = envmap_eval_data_tangent(&s, e, d, v);
            t->data = plus;
            vec3 fp = emitter_eval_env(&s, e, d);
            t->data = minus;
            vec3 fm = emitter_eval_env(&s, e, d);
            t->data = base;
            vec3 fd = v3_scale(v3_sub(fp, fm), 1.0f / (2.0f * hs));
            /* linear in the data: rounding only (values < 2.5 times scale
             * 1.7, a few ulp ~ 1e-6, over 2h = 1): 4e-6 absolute */
            assert_true(vmaxabs(v3_sub(fd, jv)) <= 4e-6f);
            vec3 a = v3(rand_range(&r, -1.0f, 1.0f), rand_range(&r, -1.0f, 1.0f), rand_range(&r, -1.0f, 1.0f));
            for (size_t q = 0; q < n; ++q) d_data[q] = -0.5f;
            d_envmap_eval_data(&s, e, d, a, d_data);
            double lhs = vdot(a, jv), rhs = 0.0, mag = 0.0;
            for (size_t q = 0; q < n; ++q) {
                double g = (double)d_data[q] + 0.5;
                rhs += g * (double)v[q];
                mag += fabs(g * (double)v[q]);
            }
            /* as for textures: the same <= 12 products in another order, and
             * -0.5 + g rounds g to ~6e-8 absolute: 1e-5 of the magnitude */
            assert_true(fabs(lhs - rhs) <= 1e-5 * (mag + fabs(lhs)) + 2e-7);
            /* weights sum to one: the data's own tangent is the radiance */
            vec3 self = envmap_eval_data_tangent(&s, e, d, base);
            vec3 l = emitter_eval_env(&s, e, d);
            assert_memory_equal(&self, &l, sizeof l);
            free(v);
        }
        free(plus);
        free(minus);
        free(d_data);
        scene_clear(&s);
    }
}

/* ---- area emitter samples report their shape point ----------------------- */
static void test_area_sample_reports_shape_point(void **state)
{
    (void)state;
    scene s;
    memset(&s, 0, sizeof s);
    int32_t si = scene_add_shape(&s);
    assert_true(si >= 0);
    shape *sh = &s.shapes[si];
    sh->kind = SHAPE_MESH;
    sh->vertex_count = 4;
    sh->face_count = 2;
    const float pos[12] = {-1.0f, -1.0f, 2.0f, 1.0f, -1.0f, 2.0f, 1.0f, 1.0f, 2.0f, -1.0f, 1.0f, 2.0f};
    const float tc[8] = {0.1f, 0.2f, 0.9f, 0.2f, 0.9f, 0.7f, 0.1f, 0.7f};
    const uint32_t f[6] = {0, 1, 2, 0, 2, 3};
    sh->positions = malloc(sizeof pos);
    sh->texcoords = malloc(sizeof tc);
    sh->faces = malloc(sizeof f);
    assert_non_null(sh->positions);
    assert_non_null(sh->texcoords);
    assert_non_null(sh->faces);
    memcpy(sh->positions, pos, sizeof pos);
    memcpy(sh->texcoords, tc, sizeof tc);
    memcpy(sh->faces, f, sizeof f);
    int32_t k = scene_add_emitter(&s);
    assert_true(k >= 0);
    emitter *e = &s.emitters[k];
    emitter_set_defaults(e, EMITTER_AREA);
    e->shape = si;
    e->radiance.value = v3s(1.0f);
    sh->emitter = k;
    assert_true(emitter_commit(&s, e));
    rng r = rng_make(76, 0, 0, 0);
    int seen[2] = {0, 0};
    for (int it = 0; it < 200; ++it) {
        emitter_sample es;
        /* the quad at z = 2 has normal (p1 - p0) x (p2 - p0) along +z, so a
         * reference point above it sees the front */
        assert_true(emitter_sample_direction(&s, e, v3(0.2f, -0.1f, 5.0f), v2(rng_next_float(&r), rng_next_float(&r)), &es));
        assert_true(es.prim < 2);
        seen[es.prim]++;
        const uint32_t *ix = f + 3 * es.prim;
        float b0 = 1.0f - es.bary.x - es.bary.y;
        /* barycentrics inside the triangle (float rounding: 1e-6) */
        assert_true(es.bary.x >= 0.0f && es.bary.y >= 0.0f && b0 >= -1e-6f);
        /* p and uv are the barycentric blend of face prim's vertices
         * (coordinates of size <= 2 in float: 1e-6) */
        for (int c = 0; c < 3; ++c) {
            float want = b0 * pos[3 * ix[0] + c] + es.bary.x * pos[3 * ix[1] + c] + es.bary.y * pos[3 * ix[2] + c];
            float got = c == 0 ? es.p.x : c == 1 ? es.p.y : es.p.z;
            assert_true(fabsf(got - want) <= 1e-6f);
        }
        float wu = b0 * tc[2 * ix[0]] + es.bary.x * tc[2 * ix[1]] + es.bary.y * tc[2 * ix[2]];
        float wv = b0 * tc[2 * ix[0] + 1] + es.bary.x * tc[2 * ix[1] + 1] + es.bary.y * tc[2 * ix[2] + 1];
        assert_true(fabsf(es.uv.x - wu) <= 1e-6f && fabsf(es.uv.y - wv) <= 1e-6f);
    }
    /* both faces are sampled (equal areas: ~100 each) */
    assert_true(seen[0] > 50 && seen[1] > 50);
    /* a point light has no shape point: zeros */
    int32_t kp = scene_add_emitter(&s);
    assert_true(kp >= 0);
    emitter *ep = &s.emitters[kp];
    emitter_set_defaults(ep, EMITTER_POINT);
    ep->position = v3(0.0f, 0.0f, 3.0f);
    ep->intensity = v3s(1.0f);
    emitter_sample es;
    memset(&es, 0xff, sizeof es);
    assert_true(emitter_sample_direction(&s, ep, v3(0.0f, 0.0f, 0.0f), v2(0.5f, 0.5f), &es));
    assert_true(es.prim == 0 && es.bary.x == 0.0f && es.bary.y == 0.0f && es.uv.x == 0.0f && es.uv.y == 0.0f);
    scene_clear(&s);
}

/* ---- envmap direction tangent and adjoint -------------------------------- */
/* The radiance's tangent for a moving direction against central differences
 * of envmap_eval along a great circle (d(e) = normalize(d + e v), v ⟂ d),
 * away from texel-centre lines and the poles where the bilinear lookup has
 * kinks; and the adjoint identity. h = 1e-3 rad moves the lookup by about
 * 0.01 texel on a 12x6 map; the float lookup's rounding (~1e-6 relative)
 * over 2h gives ~1e-3 absolute noise, hence the tolerance 5e-3 (1 + |d|). */
static void test_envmap_direction_derivative(void **state)
{
    (void)state;
    rng r = rng_make(76, 0, 0, 0);
    scene s;
    memset(&s, 0, sizeof s);
    int32_t ti = scene_add_texture(&s);
    texture *t = &s.textures[ti];
    t->width = 12;
    t->height = 6;
    t->uv_scale[0] = t->uv_scale[1] = 1.0f;
    t->data = random_array(&r, 3u * 12u * 6u, 0.0f, 2.0f);
    int32_t k = scene_add_emitter(&s);
    emitter *e = &s.emitters[k];
    emitter_set_defaults(e, EMITTER_ENVMAP);
    e->tex = ti;
    e->scale = 1.3f;
    e->to_world = rotation(v3_normalize(v3(0.3f, 1.0f, -0.5f)), 0.9f);
    assert_true(mat4_inverse(e->to_world, &e->to_local));
    assert_true(emitter_commit(&s, e));
    int checked = 0;
    for (int it = 0; it < 400; ++it) {
        vec3 d = v3_normalize(v3(rand_range(&r, -1.0f, 1.0f), rand_range(&r, -1.0f, 1.0f), rand_range(&r, -1.0f, 1.0f)));
        vec3 v = v3(rand_range(&r, -1.0f, 1.0f), rand_range(&r, -1.0f, 1.0f), rand_range(&r, -1.0f, 1.0f));
        v = v3_normalize(v3_sub(v, v3_scale(d, v3_dot(v, d))));
        /* skip lookups near kinks: texel-centre columns/rows, poles */
        vec3 l = v3_normalize(mat4_vector(e->to_local, d));
        vec2 uv = envmap_direction_to_uv(l);
        float fx = uv.x * 12.0f - 0.5f, fy = uv.y * 5.0f;
        if (fabsf(fx - roundf(fx)) < 0.05f || fabsf(fy - roundf(fy)) < 0.05f || fabsf(l.y) > 0.95f) continue;
        const float h = 1e-3f;
        vec3 dp = v3_normalize(v3_fma(d, v, h)), dm = v3_normalize(v3_fma(d, v, -h));
        vec3 fd = v3_scale(v3_sub(envmap_eval(&s, e, dp), envmap_eval(&s, e, dm)), 0.5f / h);
        vec3 an = envmap_eval_dir_tangent(&s, e, d, v);
        for (int c = 0; c < 3; ++c)
            if (!(fabsf(v3_get(fd, c) - v3_get(an, c)) < 5e-3f * (1.0f + fabsf(v3_get(an, c)))))
                fail_msg("direction derivative: fd %g analytic %g (channel %d, uv %g %g)", (double)v3_get(fd, c),
                         (double)v3_get(an, c), c, (double)uv.x, (double)uv.y);
        vec3 a = v3(rand_range(&r, -1.0f, 1.0f), rand_range(&r, -1.0f, 1.0f), rand_range(&r, -1.0f, 1.0f));
        vec3 db = d_envmap_eval_dir(&s, e, d, a);
        float lhs = v3_dot(a, an), rhs = v3_dot(db, v);
        /* relative to the magnitudes summed (terms may cancel) */
        float mag = fabsf(a.x * an.x) + fabsf(a.y * an.y) + fabsf(a.z * an.z) + fabsf(db.x * v.x) + fabsf(db.y * v.y) +
                    fabsf(db.z * v.z);
        if (!(fabsf(lhs - rhs) <= 1e-5f * mag + 1e-7f)) fail_msg("adjoint identity: %g vs %g (mag %g)", (double)lhs, (double)rhs, (double)mag);
        ++checked;
    }
    assert_true(checked > 100);
    scene_clear(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_duv_matches_finite_differences),
        cmocka_unit_test(test_duv_mirror_and_clamp),
        cmocka_unit_test(test_duv_nearest_is_zero),
        cmocka_unit_test(test_texture_data_tangent_and_adjoint),
        cmocka_unit_test(test_duv2_and_gradient_data),
        cmocka_unit_test(test_mesh_attribute),
        cmocka_unit_test(test_envmap_data_tangent_and_adjoint),
        cmocka_unit_test(test_envmap_direction_derivative),
        cmocka_unit_test(test_area_sample_reports_shape_point),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
