/* Shared by the tests/test_boundary_*.c programs: the full derivative
 * C + P + B (continuous, primary and indirect boundary terms) of a scene
 * against central finite differences of the primal renderer with common
 * random numbers, and reverse mode against forward mode for the same
 * samples, through the public API only.
 *
 * Metrics (check): the relative RMSE of 4x4-pixel block sums (bar 0.1) and
 * the error of the image sum relative to the sum of |FD| (bar 0.05;
 * translations make the plain sum nearly cancel), and the relative
 * difference between <adjoint, forward image> and <gradient, tangent>
 * (bar 1e-3: the same samples, so only float rounding separates them).
 * check_means_agree: guided and unguided means of the indirect term over
 * seeds agree within 4 combined standard errors.
 *
 * PN_BOUNDARY_OFF=c, p or i (any combination) switches the continuous,
 * primary or indirect term off in every check: the way to see that a case
 * fails when the term it tests is missing (each case's comment gives the
 * figure measured so). PN_BOUNDARY_NOISE=1 also prints each check's
 * seed-to-seed noise (print_noise): the figures that justify a bar. */
#ifndef PN_TESTS_BOUNDARY_CHECK_H
#define PN_TESTS_BOUNDARY_CHECK_H

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "penumbra/penumbra.h"

#include "context_fixture.h"

/* Runs the group, with PN_TEST_FILTER=<name pattern> selecting a subset. */
#define BOUNDARY_RUN(tests)                                                                                  \
    (getenv("PN_TEST_FILTER") ? cmocka_set_test_filter(getenv("PN_TEST_FILTER")) : (void)0,                   \
     cmocka_run_group_tests(tests, setup, teardown))

typedef struct motion {
    const char *key;
    float v[3]; /* every 3-vector of the parameter moves by v */
} motion;

typedef struct result {
    double block_rmse, sum_err, adj_rel;
} result;

/* A budget as the options take it: 0 and a term named in PN_BOUNDARY_OFF
 * are PN_SPP_OFF. */
static inline uint32_t term_budget(uint32_t spp, char term)
{
    const char *off = getenv("PN_BOUNDARY_OFF");
    if (spp == 0 || (off && strchr(off, term))) return PN_SPP_OFF;
    return spp;
}

/* The block and sum metrics of a forward image fw against the central
 * difference (ip - im) / 2h, W x H x 3, over B x B-pixel blocks. */
static inline void compare_blocks_n(const double *fw, const float *ip, const float *im, uint32_t W, uint32_t H, float h,
                                    uint32_t B, result *out)
{
    double e2 = 0.0, d2 = 0.0, sf = 0.0, sd = 0.0, sa = 0.0;
    for (uint32_t by = 0; by + B <= H; by += B)
        for (uint32_t bx = 0; bx + B <= W; bx += B)
            for (int c = 0; c < 3; ++c) {
                double a = 0.0, b = 0.0;
                for (uint32_t y = by; y < by + B; ++y)
                    for (uint32_t x = bx; x < bx + B; ++x) {
                        size_t i = 3u * ((size_t)y * W + x) + (size_t)c;
                        double fd = ((double)ip[i] - (double)im[i]) / (2.0 * (double)h);
                        a += fw[i];
                        b += fd;
                        sf += fw[i];
                        sd += fd;
                        sa += fabs(fd);
                    }
                e2 += (a - b) * (a - b);
                d2 += b * b;
            }
    out->block_rmse = sqrt(e2 / d2);
    out->sum_err = fabs(sf - sd) / sa;
}

/* compare_blocks_n over 4 x 4 blocks. */
static inline void compare_blocks(const double *fw, const float *ip, const float *im, uint32_t W, uint32_t H, float h,
                                  result *out)
{
    compare_blocks_n(fw, ip, im, W, H, h, 4, out);
}

/* sqrt(sum (A - B)^2 / sum R^2) over the B x B-block sums A, B, R of the
 * W x H x 3 images a, b, ref: how far apart two estimates are, relative to
 * a signal. */
static inline double block_rel_diff(const double *a, const double *b, const double *ref, uint32_t W, uint32_t H,
                                    uint32_t B)
{
    double e2 = 0.0, r2 = 0.0;
    for (uint32_t by = 0; by + B <= H; by += B)
        for (uint32_t bx = 0; bx + B <= W; bx += B)
            for (int c = 0; c < 3; ++c) {
                double sa = 0.0, sb = 0.0, sr = 0.0;
                for (uint32_t y = by; y < by + B; ++y)
                    for (uint32_t x = bx; x < bx + B; ++x) {
                        size_t i = 3u * ((size_t)y * W + x) + (size_t)c;
                        sa += a[i];
                        sb += b[i];
                        sr += ref[i];
                    }
                e2 += (sa - sb) * (sa - sb);
                r2 += sr * sr;
            }
    return sqrt(e2 / r2);
}

/* Central differences with every parameter of m moved together by +-h,
 * at fd_spp with the given seed, into ip and im; the parameters are
 * restored. */
static inline void render_fd_seed(pn_scene *sc, const uint32_t *idx, float *const *p0, float *const *t,
                                  const uint32_t *size, int nm, uint32_t fd_spp, float h, uint64_t seed, float *ip,
                                  float *im)
{
    pn_render_options ro;
    memset(&ro, 0, sizeof ro);
    ro.spp = fd_spp;
    ro.has_seed = 1;
    ro.seed = seed;
    for (int sgn = -1; sgn <= 1; sgn += 2) {
        for (int k = 0; k < nm; ++k) {
            float *p = malloc(sizeof(float) * size[k]);
            for (uint32_t i = 0; i < size[k]; ++i) p[i] = p0[k][i] + (float)sgn * h * t[k][i];
            assert_int_equal(pn_scene_param_set(sc, idx[k], p), PN_OK);
            free(p);
        }
        assert_int_equal(pn_scene_commit(ctx_, sc), PN_OK);
        assert_int_equal(pn_render(ctx_, sc, &ro, sgn < 0 ? im : ip), PN_OK);
    }
    for (int k = 0; k < nm; ++k) pn_scene_param_set(sc, idx[k], p0[k]);
    assert_int_equal(pn_scene_commit(ctx_, sc), PN_OK);
}

/* render_fd_seed with seed 9 (the reference of check). */
static inline void render_fd(pn_scene *sc, const uint32_t *idx, float *const *p0, float *const *t,
                             const uint32_t *size, int nm, uint32_t fd_spp, float h, float *ip, float *im)
{
    render_fd_seed(sc, idx, p0, t, size, nm, fd_spp, h, 9, ip, im);
}

/* <adj, img0> against <gradient of the first parameter, its tangent> from
 * a backward render with the same options and a fixed pseudo-random
 * adjoint: relative difference. */
static inline double adjoint_mismatch(pn_scene *sc, uint32_t idx0, const float *t0, uint32_t size0, const float *img0,
                                      size_t n, const pn_derivative_options *o)
{
    float *adj = malloc(n * sizeof(float));
    uint64_t x = 88172645463325252ull;
    for (size_t i = 0; i < n; ++i) {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        adj[i] = (float)((double)(x >> 11) * 0x1p-53) - 0.3f;
    }
    float **g = calloc(pn_scene_param_count(sc), sizeof(float *));
    g[idx0] = calloc(size0, sizeof(float));
    assert_int_equal(pn_render_backward(ctx_, sc, adj, o, g), PN_OK);
    double ia = 0.0, ib = 0.0;
    for (size_t i = 0; i < n; ++i) ia += (double)adj[i] * (double)img0[i];
    for (uint32_t i = 0; i < size0; ++i) ib += (double)g[idx0][i] * (double)t0[i];
    free(g[idx0]);
    free(g);
    free(adj);
    return fabs(ia - ib) / fabs(ia);
}

/* The forward image summed over the nm moving parameters with the given
 * seed, into fw (zeroed first); the first parameter's image into img0
 * when not NULL. */
static inline void forward_sum(pn_scene *sc, const uint32_t *idx, float *const *t, int nm, pn_derivative_options o,
                               uint64_t seed, size_t n, double *fw, float *img0)
{
    float *img = malloc(n * sizeof(float));
    o.seed = seed;
    memset(fw, 0, n * sizeof(double));
    for (int k = 0; k < nm; ++k) {
        assert_int_equal(pn_render_forward(ctx_, sc, idx[k], t[k], &o, img), PN_OK);
        if (k == 0 && img0) memcpy(img0, img, n * sizeof(float));
        pn_render_stats rs;
        pn_context_render_stats(ctx_, &rs);
        assert_int_equal(rs.nonfinite, 0);
        for (size_t i = 0; i < n; ++i) fw[i] += (double)img[i];
    }
    free(img);
}

/* With PN_BOUNDARY_NOISE set, the seed-to-seed noise behind a check's
 * figure, printed: the forward image at seed 6 against seed 5 and the FD
 * reference at seed 10 against seed 9 (B x B-block differences relative to
 * the seed-9 reference's norm), the error that noise alone predicts for
 * the check, sqrt((fw^2 + fd^2) / 2) (each estimate's own noise is its
 * seed-to-seed difference over sqrt 2), and the check's figure at the
 * second seeds. */
static inline void print_noise(pn_scene *sc, const uint32_t *idx, float *const *p0, float *const *t,
                               const uint32_t *size, int nm, const pn_derivative_options *o, uint32_t fd_spp, float h,
                               uint32_t W, uint32_t H, uint32_t B, const double *fw5, const float *ip9,
                               const float *im9)
{
    size_t n = (size_t)W * H * 3u;
    double *fw6 = malloc(n * sizeof(double)), *fd9 = malloc(n * sizeof(double)), *fd10 = malloc(n * sizeof(double));
    float *ip = malloc(n * sizeof(float)), *im = malloc(n * sizeof(float));
    forward_sum(sc, idx, t, nm, *o, 6, n, fw6, NULL);
    render_fd_seed(sc, idx, p0, t, size, nm, fd_spp, h, 10, ip, im);
    for (size_t i = 0; i < n; ++i) {
        fd9[i] = ((double)ip9[i] - (double)im9[i]) / (2.0 * (double)h);
        fd10[i] = ((double)ip[i] - (double)im[i]) / (2.0 * (double)h);
    }
    double nf = block_rel_diff(fw5, fw6, fd9, W, H, B), nd = block_rel_diff(fd9, fd10, fd9, W, H, B);
    result r2;
    compare_blocks_n(fw6, ip, im, W, H, h, B, &r2);
    fprintf(stderr,
            "  noise (%ux%u blocks): forward seed to seed %.4f, FD seed to seed %.4f, predicted %.4f; "
            "at seeds 6 / 10 %.4f (sum err %.4f)\n",
            B, B, nf, nd, sqrt(0.5 * (nf * nf + nd * nd)), r2.block_rmse, r2.sum_err);
    free(fw6);
    free(fd9);
    free(fd10);
    free(ip);
    free(im);
}

/* Forward (summed over the nm <= 4 parameters idx moving along t, seed 5 of
 * o) against FD moving all of them together by h from p0 (seed 9, fd_spp)
 * over B x B-pixel blocks, and backward against forward for the first
 * parameter; prints the figures under `label` (and the noise that explains
 * them with PN_BOUNDARY_NOISE=1). */
static inline result check_tangents(pn_scene *sc, const uint32_t *idx, float *const *p0, float *const *t,
                                    const uint32_t *size, int nm, pn_derivative_options o, uint32_t fd_spp, float h,
                                    uint32_t B, const char *label)
{
    result out;
    pn_scene_info info;
    pn_scene_get_info(sc, &info);
    uint32_t W = info.width, H = info.height;
    size_t n = (size_t)W * H * 3u;
    double *fw = calloc(n, sizeof(double));
    float *ip = malloc(n * sizeof(float)), *im = malloc(n * sizeof(float));
    float *img0 = malloc(n * sizeof(float));
    forward_sum(sc, idx, t, nm, o, 5, n, fw, img0);
    render_fd(sc, idx, p0, t, size, nm, fd_spp, h, ip, im);
    compare_blocks_n(fw, ip, im, W, H, h, B, &out);
    out.adj_rel = adjoint_mismatch(sc, idx[0], t[0], size[0], img0, n, &o);
    fprintf(stderr, "  %-24s block rmse %.4f  sum err %.4f  fwd/bwd %.2e\n", label, out.block_rmse, out.sum_err,
            out.adj_rel);
    if (getenv("PN_BOUNDARY_NOISE")) print_noise(sc, idx, p0, t, size, nm, &o, fd_spp, h, W, H, B, fw, ip, im);
    free(fw);
    free(ip);
    free(im);
    free(img0);
    return out;
}

/* The derivative options of a check: the three terms' budgets (0 switches
 * a term off, PN_BOUNDARY_OFF too) and seed 5. */
static inline pn_derivative_options check_options(uint32_t sppc, uint32_t sppp, uint32_t sppi)
{
    pn_derivative_options o;
    memset(&o, 0, sizeof o);
    o.sppc = term_budget(sppc, 'c');
    o.sppp = term_budget(sppp, 'p');
    o.sppi = term_budget(sppi, 'i');
    o.has_seed = 1;
    o.seed = 5;
    return o;
}

/* Loads xml from PN_TEST_DATA's folder, failing the test with the loader's
 * message. */
static inline pn_scene *check_load(const char *xml)
{
    pn_scene *sc = NULL;
    pn_status st = pn_scene_load_string(ctx_, xml, PN_TEST_DATA, NULL, 0, &sc);
    if (st != PN_OK) fprintf(stderr, "%s\n", pn_context_message(ctx_));
    assert_int_equal(st, PN_OK);
    return sc;
}

/* check_tangents for the nm <= 4 motions m of the scene xml (each
 * parameter's 3-vectors moving by m[k].v). Budgets of 0 switch a term off. */
static inline result check_blocks(const char *xml, const motion *m, int nm, uint32_t sppc, uint32_t sppp,
                                  uint32_t sppi, uint32_t fd_spp, float h, uint32_t B)
{
    pn_scene *sc = check_load(xml);
    uint32_t idx[4], size[4];
    float *p0[4], *t[4];
    for (int k = 0; k < nm; ++k) {
        assert_int_equal(pn_scene_param_find(sc, m[k].key, &idx[k]), PN_OK);
        pn_param_info pi;
        pn_scene_param_info(sc, idx[k], &pi);
        size[k] = pi.size;
        p0[k] = malloc(sizeof(float) * pi.size);
        t[k] = malloc(sizeof(float) * pi.size);
        pn_scene_param_get(sc, idx[k], p0[k]);
        for (uint32_t i = 0; i < pi.size; ++i) t[k][i] = m[k].v[i % 3];
    }
    result out = check_tangents(sc, idx, p0, t, size, nm, check_options(sppc, sppp, sppi), fd_spp, h, B, m[0].key);
    for (int k = 0; k < nm; ++k) {
        free(p0[k]);
        free(t[k]);
    }
    pn_scene_destroy(sc);
    return out;
}

/* check_blocks over 4 x 4 blocks. */
static inline result check(const char *xml, const motion *m, int nm, uint32_t sppc, uint32_t sppp, uint32_t sppi,
                           uint32_t fd_spp, float h)
{
    return check_blocks(xml, m, nm, sppc, sppp, sppi, fd_spp, h, 4);
}

/* The bars every check case must meet (see the opening comment). */
#define ASSERT_AGREES(r) assert_true((r).block_rmse < 0.1 && (r).sum_err < 0.05 && (r).adj_rel < 1e-3)

/* A 32 x 32 perspective sensor with a box filter looking at the origin. */
#define CAMERA(fov, origin)                                                                                  \
    "<sensor type='perspective'><float name='fov' value='" fov "'/>"                                          \
    "<transform name='to_world'><lookat origin='" origin "' target='0,0,0' up='0,1,0'/></transform>"          \
    "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/>"             \
    "<rfilter type='box'/></film></sensor>"

/* A small downward-facing area light above and right of the origin. */
#define SMALL_LIGHT                                                                                          \
    "<shape type='rectangle'><transform name='to_world'><scale value='0.3'/><rotate x='1' angle='180'/>"     \
    "<translate x='0.6' z='3'/></transform><emitter type='area'><rgb name='radiance' value='20'/></emitter></shape>"

/* A diffuse receiver plane, 6 x 6, at z = 0. */
#define PLANE "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='3'/></transform><bsdf type='diffuse'/></shape>"

/* Two glowing sheets with a gap (sheets_with_a_gap): square A of radiance
 * 2 translated by (0, Y, ZA), and rectangle B of radiance 0.5 whose left
 * edge lies 1e-4 right of A's right edge, at depth ZB (2e-4 behind A). */
#define GLOWING_SHEETS(Y, ZA, ZB)                                                                            \
    "<shape type='rectangle' id='a'><transform name='to_world'><scale value='0.5'/>"                       \
    "<translate y='" Y "' z='" ZA "'/></transform><bsdf type='diffuse'><rgb name='reflectance' value='0'/></bsdf>" \
    "<emitter type='area'><rgb name='radiance' value='2'/></emitter></shape>"                              \
    "<shape type='rectangle' id='b'><transform name='to_world'><scale x='0.49995' y='0.45' z='1'/>"         \
    "<translate x='1.00005' y='" Y "' z='" ZB "'/></transform>"                                              \
    "<bsdf type='diffuse'><rgb name='reflectance' value='0'/></bsdf>"                                       \
    "<emitter type='area'><rgb name='radiance' value='0.5'/></emitter></shape>"

/* both sheets of a two-sheet test translate along x */
static const motion sheets_move[2] = {{"a.vertex_positions", {1.0f, 0.0f, 0.0f}},
                                      {"b.vertex_positions", {1.0f, 0.0f, 0.0f}}};

/* Sums of the indirect term over the left and right image halves for
 * SEEDS seeds with each guiding method in `methods` (bits: 1 uniform grid,
 * 2 projective grid, 4 octree; set through the scene's defines guiding and
 * proj), and the check that every guided mean agrees with the unguided one
 * within 4 combined standard errors. */
static inline void check_means_agree(const char *xml, const char *key, uint32_t W, uint32_t H, uint32_t sppi, unsigned methods)
{
    static const char *const guiding[4] = {"none", "grid", "grid", "octree"};
    static const char *const proj[4] = {"false", "false", "true", "true"};
    static const char *const names[4] = {"unguided", "uniform grid", "projective grid", "octree"};
    enum { SEEDS = 8 };
    double mean[4][2] = {{0.0}}, se[4][2] = {{0.0}};
    float *img = malloc((size_t)W * H * 3 * sizeof(float));
    for (int g = 0; g < 4; ++g) {
        if (g > 0 && !(methods & (1u << (g - 1)))) continue;
        pn_define defs[2] = {{"guiding", guiding[g]}, {"proj", proj[g]}};
        pn_scene *sc = NULL;
        assert_int_equal(pn_scene_load_string(ctx_, xml, PN_TEST_DATA, defs, 2, &sc), PN_OK);
        uint32_t idx;
        assert_int_equal(pn_scene_param_find(sc, key, &idx), PN_OK);
        pn_param_info pi;
        pn_scene_param_info(sc, idx, &pi);
        float *t = malloc(sizeof(float) * pi.size); /* every 3-vector moves along +x */
        for (uint32_t i = 0; i < pi.size; ++i) t[i] = i % 3 == 0 ? 1.0f : 0.0f;
        double acc[2][SEEDS];
        for (int k = 0; k < SEEDS; ++k) {
            pn_derivative_options o;
            memset(&o, 0, sizeof o);
            o.sppc = PN_SPP_OFF;
            o.sppp = PN_SPP_OFF;
            o.sppi = term_budget(sppi, 'i');
            o.has_seed = 1;
            o.seed = (uint64_t)(100 + k);
            assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
            acc[0][k] = acc[1][k] = 0.0;
            for (uint32_t y = 0; y < H; ++y)
                for (uint32_t x = 0; x < W; ++x)
                    for (int c = 0; c < 3; ++c) acc[x >= W / 2][k] += (double)img[3 * (y * W + x) + (uint32_t)c];
        }
        for (int h = 0; h < 2; ++h) {
            double m = 0.0, v = 0.0;
            for (int k = 0; k < SEEDS; ++k) m += acc[h][k] / SEEDS;
            for (int k = 0; k < SEEDS; ++k) v += (acc[h][k] - m) * (acc[h][k] - m) / (SEEDS - 1);
            mean[g][h] = m;
            se[g][h] = sqrt(v / SEEDS);
        }
        free(t);
        pn_scene_destroy(sc);
    }
    int best = 0; /* the most precise estimate, for the non-zero check */
    for (int h = 0; h < 2; ++h) {
        fprintf(stderr, "  half %d:", h);
        for (int g = 0; g < 4; ++g)
            if (g == 0 || (methods & (1u << (g - 1))))
                fprintf(stderr, " %s %.2f +- %.2f", names[g], mean[g][h], se[g][h]);
        fputc('\n', stderr);
        for (int g = 1; g < 4; ++g) {
            if (!(methods & (1u << (g - 1)))) continue;
            assert_true(fabs(mean[0][h] - mean[g][h]) < 4.0 * sqrt(se[0][h] * se[0][h] + se[g][h] * se[g][h]));
            if (se[g][0] + se[g][1] < se[best][0] + se[best][1]) best = g;
        }
    }
    /* and the term is not trivially zero */
    assert_true(fabs(mean[best][0]) + fabs(mean[best][1]) > 4.0 * (se[best][0] + se[best][1]));
    free(img);
}

/* A scene's opening for check_means_agree: prb_projective with the guiding
 * method set by the defines guiding and proj, max_depth, and further
 * integrator properties. */
#define GUIDED_SCENE(max_depth, props)                                                                       \
    "<scene version='3.0.0'><default name='guiding' value='none'/><default name='proj' value='false'/>"      \
    "<integrator type='prb_projective'><integer name='max_depth' value='" max_depth "'/>"                    \
    "<string name='guiding' value='$guiding'/><boolean name='guiding_proj' value='$proj'/>" props "</integrator>"

#endif
