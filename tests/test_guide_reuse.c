/* Guides kept between derivative renders (integrator guiding_reuse,
 * render/boundary.h): a guide built for other positions of the occluder,
 * mapped edge by edge onto the current boundary sample space, still gives
 * the derivative that finite differences give, with the same expectation as
 * a fresh guide; and the rules for rebuilding it. The scene is the mesh
 * shadow of test_boundary_shadow.c (an icosphere between a small light and a
 * plane). */
#define _POSIX_C_SOURCE 200809L
#include <stdbool.h>

#include "boundary_check.h"

#define SHADOW_SCENE(reuse)                                                                                  \
    "<scene version='3.0.0'><integrator type='prb_projective'><integer name='max_depth' value='2'/>"          \
    "<integer name='guiding_reuse' value='" reuse "'/></integrator>" CAMERA("30", "0,-0.01,4") SMALL_LIGHT      \
    "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"                    \
    "<transform name='to_world'><scale value='0.25'/><translate x='0.3' z='1.2'/></transform>"               \
    "<bsdf type='diffuse'/></shape>" PLANE "</scene>"

static pn_scene *load(const char *xml)
{
    pn_scene *sc = NULL;
    pn_status st = pn_scene_load_string(ctx_, xml, PN_TEST_DATA, NULL, 0, &sc);
    if (st != PN_OK) fprintf(stderr, "%s\n", pn_context_message(ctx_));
    assert_int_equal(st, PN_OK);
    return sc;
}

/* The occluder's positions elsewhere: 15 % larger about its centre, moved
 * by (-0.06, 0.04, 0.03), and its vertex 0 pushed 40 % of the way to the
 * centre, which makes the edges around it concave (no candidates there)
 * where they are convex in p0. */
static void elsewhere(const float *p0, uint32_t size, float *p)
{
    double c[3] = {0.0, 0.0, 0.0};
    uint32_t n = size / 3;
    for (uint32_t i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) c[k] += (double)p0[3 * i + k] / (double)n;
    static const float shift[3] = {-0.06f, 0.04f, 0.03f};
    for (uint32_t i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) {
            float d = p0[3 * i + k] - (float)c[k];
            p[3 * i + k] = (float)c[k] + (i == 0 ? 0.6f : 1.15f) * d + shift[k];
        }
}

static pn_derivative_options budgets(uint32_t sppc, uint32_t sppp, uint32_t sppi, uint64_t seed)
{
    pn_derivative_options o;
    memset(&o, 0, sizeof o);
    o.sppc = term_budget(sppc, 'c');
    o.sppp = term_budget(sppp, 'p');
    o.sppi = term_budget(sppi, 'i');
    o.has_seed = 1;
    o.seed = seed;
    return o;
}

static int last_reused(void)
{
    pn_render_stats rs;
    pn_context_render_stats(ctx_, &rs);
    return rs.guiding_reused;
}

/* Builds the kept guide with the occluder elsewhere (when `away`), puts it
 * back and renders the forward derivative along +x with that guide; the
 * result against central differences at the true place. */
static result kept_guide_check(pn_scene *sc, uint32_t idx, const float *p0, const float *pa, const float *t,
                               uint32_t size, bool expect_reuse)
{
    pn_scene_info info;
    pn_scene_get_info(sc, &info);
    size_t n = (size_t)info.width * info.height * 3u;
    float *img = malloc(n * sizeof(float)), *ip = malloc(n * sizeof(float)), *im = malloc(n * sizeof(float));
    double *fw = calloc(n, sizeof(double));
    pn_derivative_options build = budgets(PN_SPP_OFF, PN_SPP_OFF, 1024, 3);
    assert_int_equal(pn_scene_param_set(sc, idx, pa), PN_OK);
    assert_int_equal(pn_scene_commit(ctx_, sc), PN_OK);
    assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &build, img), PN_OK);
    assert_int_equal(pn_scene_param_set(sc, idx, p0), PN_OK);
    assert_int_equal(pn_scene_commit(ctx_, sc), PN_OK);
    pn_derivative_options o = budgets(256, 256, 1024, 5);
    assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
    assert_int_equal(last_reused(), expect_reuse ? 1 : 0);
    for (size_t i = 0; i < n; ++i) fw[i] = img[i];
    float *p0s[1] = {(float *)p0}, *ts[1] = {(float *)t};
    render_fd(sc, &idx, p0s, ts, &size, 1, 2048, 0.005f, ip, im);
    result r;
    compare_blocks(fw, ip, im, info.width, info.height, 0.005f, &r);
    free(img);
    free(ip);
    free(im);
    free(fw);
    return r;
}

/* The guide built with the occluder elsewhere (larger, moved, one vertex
 * dented) serves the render at its true place: measured 4x4-block relative
 * RMSE 0.025 and sum error 0.0059 (a fresh guide at the same budgets: 0.025
 * and 0.012; the same scene with the indirect term off measures 0.31 in
 * test_boundary_shadow). Before the edges were keyed by their face and
 * opposite corner (by the corner of their first end, which two edges of a
 * face can share), the kept guide put samples on the wrong edges: 0.042 and
 * 0.020 here, and the expectation test below off by 7 standard errors. */
static void kept_guide_after_a_motion(void **state)
{
    (void)state;
    pn_scene *sc = load(SHADOW_SCENE("4"));
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "ball.vertex_positions", &idx), PN_OK);
    pn_param_info pi;
    pn_scene_param_info(sc, idx, &pi);
    float *p0 = malloc(sizeof(float) * pi.size), *pa = malloc(sizeof(float) * pi.size);
    float *t = malloc(sizeof(float) * pi.size);
    pn_scene_param_get(sc, idx, p0);
    elsewhere(p0, pi.size, pa);
    for (uint32_t i = 0; i < pi.size; ++i) t[i] = i % 3 == 0 ? 1.0f : 0.0f;
    result kept = kept_guide_check(sc, idx, p0, pa, t, pi.size, true);
    fprintf(stderr, "  kept guide   block rmse %.4f  sum err %.4f\n", kept.block_rmse, kept.sum_err);
    pn_scene_destroy(sc);
    sc = load(SHADOW_SCENE("0"));
    result fresh = kept_guide_check(sc, idx, p0, pa, t, pi.size, false);
    fprintf(stderr, "  fresh guide  block rmse %.4f  sum err %.4f\n", fresh.block_rmse, fresh.sum_err);
    pn_scene_destroy(sc);
    assert_true(kept.block_rmse < 0.1 && kept.sum_err < 0.05);
    assert_true(fresh.block_rmse < 0.1 && fresh.sum_err < 0.05);
    free(p0);
    free(pa);
    free(t);
}

/* The indirect term alone over SEEDS seeds: a guide kept from the occluder
 * elsewhere and a fresh guide per seed have the same mean image sums over
 * the left and right halves (within 4 combined standard errors); the kept
 * guide is built once and then serves every seed. Measured: left half 93.5
 * fresh, 94.1 kept (standard error 1.1); right -1.5 and -2.0 (0.94); the
 * unguided estimate at 16384 spp: 94.1 and -1.8. */
static void kept_guide_same_expectation(void **state)
{
    (void)state;
    enum { SEEDS = 8 };
    double mean[2][2] = {{0.0}}, sq[2][2] = {{0.0}};
    for (int kept = 0; kept < 2; ++kept) {
        pn_scene *sc = load(kept ? SHADOW_SCENE("64") : SHADOW_SCENE("0"));
        uint32_t idx;
        assert_int_equal(pn_scene_param_find(sc, "ball.vertex_positions", &idx), PN_OK);
        pn_param_info pi;
        pn_scene_param_info(sc, idx, &pi);
        pn_scene_info info;
        pn_scene_get_info(sc, &info);
        size_t n = (size_t)info.width * info.height * 3u;
        float *p0 = malloc(sizeof(float) * pi.size), *pa = malloc(sizeof(float) * pi.size);
        float *t = malloc(sizeof(float) * pi.size), *img = malloc(n * sizeof(float));
        pn_scene_param_get(sc, idx, p0);
        elsewhere(p0, pi.size, pa);
        for (uint32_t i = 0; i < pi.size; ++i) t[i] = i % 3 == 0 ? 1.0f : 0.0f;
        if (kept) {
            pn_derivative_options build = budgets(PN_SPP_OFF, PN_SPP_OFF, 512, 77);
            assert_int_equal(pn_scene_param_set(sc, idx, pa), PN_OK);
            assert_int_equal(pn_scene_commit(ctx_, sc), PN_OK);
            assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &build, img), PN_OK);
            assert_int_equal(pn_scene_param_set(sc, idx, p0), PN_OK);
            assert_int_equal(pn_scene_commit(ctx_, sc), PN_OK);
        }
        for (int k = 0; k < SEEDS; ++k) {
            pn_derivative_options o = budgets(PN_SPP_OFF, PN_SPP_OFF, 512, 100 + (uint64_t)k);
            assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
            assert_int_equal(last_reused(), kept);
            double half[2] = {0.0, 0.0};
            for (uint32_t y = 0; y < info.height; ++y)
                for (uint32_t x = 0; x < info.width; ++x)
                    for (int c = 0; c < 3; ++c) half[2 * x >= info.width] += (double)img[3 * ((size_t)y * info.width + x) + c];
            for (int h = 0; h < 2; ++h) {
                mean[kept][h] += half[h] / SEEDS;
                sq[kept][h] += half[h] * half[h] / SEEDS;
            }
        }
        free(p0);
        free(pa);
        free(t);
        free(img);
        pn_scene_destroy(sc);
    }
    for (int h = 0; h < 2; ++h) {
        double v0 = (sq[0][h] - mean[0][h] * mean[0][h]) * SEEDS / (SEEDS - 1);
        double v1 = (sq[1][h] - mean[1][h] * mean[1][h]) * SEEDS / (SEEDS - 1);
        double se = sqrt((v0 + v1) / SEEDS);
        fprintf(stderr, "  half %d: fresh %.4f, kept %.4f, combined standard error %.4f\n", h, mean[0][h], mean[1][h],
                se);
        assert_true(fabs(mean[0][h] - mean[1][h]) < 4.0 * se);
    }
    /* a signal there, not noise around zero: the left half holds the shadow's moving outline (the right half's
     * parts cancel) */
    assert_true(fabs(mean[0][0]) > 20.0 * sqrt((sq[0][0] - mean[0][0] * mean[0][0]) / (SEEDS - 1)));
}

/* When a guide is kept and when it is rebuilt. */
static void kept_guide_rules(void **state)
{
    (void)state;
    pn_scene *sc = load(SHADOW_SCENE("2"));
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "ball.vertex_positions", &idx), PN_OK);
    pn_param_info pi;
    pn_scene_param_info(sc, idx, &pi);
    pn_scene_info info;
    pn_scene_get_info(sc, &info);
    float *t = calloc(pi.size, sizeof(float)), *img = malloc((size_t)info.width * info.height * 3u * sizeof(float));
    for (uint32_t i = 0; i < pi.size; i += 3) t[i] = 1.0f;
    pn_derivative_options o = budgets(PN_SPP_OFF, PN_SPP_OFF, 64, 1);
    /* built, reused twice (guiding_reuse = 2), built again */
    static const int expect[5] = {0, 1, 1, 0, 1};
    for (int k = 0; k < 5; ++k) {
        o.seed = (uint64_t)k;
        assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
        assert_int_equal(last_reused(), expect[k]);
    }
    /* reverse mode shares it */
    float **g = calloc(pn_scene_param_count(sc), sizeof(float *));
    g[idx] = calloc(pi.size, sizeof(float));
    assert_int_equal(pn_render_backward(ctx_, sc, img, &o, g), PN_OK);
    assert_int_equal(last_reused(), 1);
    /* another indirect budget: rebuilt */
    o.sppi = 128;
    assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
    assert_int_equal(last_reused(), 0);
    /* setting an option to the value it has keeps the guide; another value drops it */
    assert_int_equal(pn_scene_set_integrator_option(ctx_, sc, "guiding_reuse", "2"), PN_OK);
    assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
    assert_int_equal(last_reused(), 1);
    assert_int_equal(pn_scene_set_integrator_option(ctx_, sc, "guiding_reuse", "3"), PN_OK);
    assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
    assert_int_equal(last_reused(), 0);
    /* new triangles (a full commit): rebuilt */
    uint32_t nv = pi.size / 3, nf = 0;
    float *pos = malloc(sizeof(float) * pi.size);
    pn_scene_param_get(sc, idx, pos);
    assert_int_equal(pn_scene_mesh_faces(sc, "ball", NULL, 0, &nf), PN_OK);
    uint32_t *faces = malloc(sizeof(uint32_t) * 3u * nf);
    assert_int_equal(pn_scene_mesh_faces(sc, "ball", faces, nf, &nf), PN_OK);
    assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
    assert_int_equal(last_reused(), 1);
    assert_int_equal(pn_scene_set_mesh(ctx_, sc, "ball", pos, nv, faces, nf, NULL), PN_OK);
    assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
    assert_int_equal(last_reused(), 0);
    /* guiding_reuse = 0: never kept */
    assert_int_equal(pn_scene_set_integrator_option(ctx_, sc, "guiding_reuse", "0"), PN_OK);
    for (int k = 0; k < 2; ++k) {
        assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
        assert_int_equal(last_reused(), 0);
    }
    free(pos);
    free(faces);
    free(g[idx]);
    free(g);
    free(t);
    free(img);
    pn_scene_destroy(sc);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(kept_guide_after_a_motion),
        cmocka_unit_test(kept_guide_same_expectation),
        cmocka_unit_test(kept_guide_rules),
    };
    return BOUNDARY_RUN(tests);
}
