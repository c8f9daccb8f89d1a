/* Guiding changes the noise of the indirect boundary term, never its
 * expectation: guided and unguided means over seeds agree. */
#define _POSIX_C_SOURCE 200809L
#include "boundary_check.h"

/* Sums of the indirect term over the left and right image halves for
 * SEEDS seeds with each guiding method in `methods` (bits: 1 uniform grid,
 * 2 projective grid, 4 octree; set through the scene's defines guiding and
 * proj), and the check that every guided mean agrees with the unguided one
 * within 4 combined standard errors. */
static void check_means_agree(const char *xml, const char *key, uint32_t W, uint32_t H, uint32_t sppi, unsigned methods)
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

/* Guiding never changes the expectation: on the shadow scene the uniform
 * grid, the projective grid and the octree agree with unguided sampling
 * over seeds, and on the paper's test setup (an icosphere reflected in a
 * near-mirror floor) the projective grid and the octree do. (The uniform
 * grid is left out there: with one sample per cell it misses the sparse
 * integrand, and its estimate is so heavy-tailed that 8 seeds say nothing
 * about its mean: measured 47.6 and 1214.6 on two seeds at 4096 spp.)
 * Measured, left half: shadow unguided 94.0 +- 2.4, uniform grid 80.5 +-
 * 7.3, projective grid 93.8 +- 0.35, octree 94.8 +- 0.25; paper unguided
 * 117.7 +- 21.7, projective grid 126.7 +- 1.6, octree 124.4 +- 1.6. With
 * the indirect term off (PN_BOUNDARY_OFF=i) every mean is 0 and the check
 * fails. */
static void guided_and_unguided_agree(void **state)
{
    (void)state;
    static const char shadow[] =
        GUIDED_SCENE("2", "") CAMERA("30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='sphere' id='ball'><point name='center' x='0.3' y='0' z='1.2'/><float name='radius' value='0.25'/>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    check_means_agree(shadow, "ball.center", 32, 32, 512, 7u);
    static const char paper[] =
        GUIDED_SCENE("3", "")
        "<sensor type='perspective'><float name='fov' value='40'/><transform name='to_world'>"
        "<lookat origin='0,1.6,4.5' target='0,0.45,-0.6' up='0,1,0'/></transform>"
        "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='24'/><rfilter type='box'/></film></sensor>"
        "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"
        "<transform name='to_world'><scale value='0.5'/><translate y='0.9' z='-0.6'/></transform><bsdf type='diffuse'/></shape>"
        "<shape type='rectangle' id='floor'><transform name='to_world'><rotate x='1' angle='-90'/><scale x='4' y='1' z='4'/>"
        "</transform><bsdf type='roughconductor'><string name='distribution' value='ggx'/><float name='alpha' value='0.005'/></bsdf></shape>"
        "<shape type='rectangle'><transform name='to_world'><scale x='3.5' y='1.5' z='1'/><translate y='1.5' z='-3'/></transform>"
        "<emitter type='area'><rgb name='radiance' value='1'/></emitter></shape></scene>";
    check_means_agree(paper, "ball.vertex_positions", 32, 24, 2048, 6u);
}

/* Guiding never changes the expectation, even for a small shadowed feature
 * that the construction nearly misses: a speck (an icosphere of radius
 * 0.03) moving between the light and the plane beside a static sphere whose
 * larger shadow holds almost all of the guide's mass, with one projection
 * seed per pixel (the speck's faint shadow spans a few of the 32 x 32
 * pixels, so a few seeds at most reach it). Its shadow is
 * sampled mostly through the guides' uniform share (guiding_mix), and the
 * guided means must still agree with the unguided one (measured: left half
 * unguided 2.34 +- 0.11, uniform grid 1.46 +- 0.46, projective grid 1.62 +-
 * 0.53, octree 1.82 +- 0.47; with guiding_mix 1e-4 instead of 0.05 the
 * projective grid misses the speck, 0.05 +- 0.05, the octree gives 1.51 +-
 * 0.23, and the check fails). */
static void small_feature_nearly_missed(void **state)
{
    (void)state;
    static const char xml[] =
        GUIDED_SCENE("2", "<integer name='proj_seed_spp' value='1'/>") CAMERA("30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='sphere'><point name='center' x='0.3' y='0.35' z='1.2'/><float name='radius' value='0.2'/>"
        "<bsdf type='diffuse'/></shape>"
        "<shape type='obj' id='speck'><string name='filename' value='boundary/icosphere.obj'/>"
        "<transform name='to_world'><scale value='0.03'/><translate x='0.24' y='-0.36' z='1.2'/></transform>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    check_means_agree(xml, "speck.vertex_positions", 32, 32, 2048, 7u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(guided_and_unguided_agree),
        cmocka_unit_test(small_feature_nearly_missed),
    };
    return BOUNDARY_RUN(tests);
}
