/* Derivatives seen through the thinlens sensor: its primary boundary term
 * (silhouettes seen from a lens point drawn per sample, with the film
 * mapping of the rays through it), the continuous term, and the indirect
 * term connected to a lens point, each against central finite differences
 * (boundary_check.h gives the check and its bars). */
#define _POSIX_C_SOURCE 200809L
#include "boundary_check.h"

/* A 32 x 32 thinlens sensor with a box filter looking at the origin from
 * `origin`, with its aperture radius and focus distance. */
#define THINLENS(fov, origin, aperture, focus)                                                               \
    "<sensor type='thinlens'><float name='fov' value='" fov "'/>"                                             \
    "<float name='aperture_radius' value='" aperture "'/><float name='focus_distance' value='" focus "'/>"     \
    "<transform name='to_world'><lookat origin='" origin "' target='0,0,0' up='0,1,0'/></transform>"          \
    "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/>"             \
    "<rfilter type='box'/></film></sensor>"

#define BALL_MESH                                                                                            \
    "<emitter type='constant'><rgb name='radiance' value='1'/></emitter>"                                    \
    "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"                   \
    "<transform name='to_world'><scale value='0.6'/></transform>"                                            \
    "<bsdf type='diffuse'><rgb name='reflectance' value='0.2'/></bsdf></shape></scene>"

/* A smooth mesh translating over a constant background, in focus and out
 * of focus (the plane in focus 1.5 before it: its outline blurred over
 * about 4 pixels). Each lens point sees its own silhouette edges; they are
 * drawn from the edges that some lens point sees as silhouettes. Measured
 * 0.046 in focus, 0.034 out of focus (seed-to-seed noise, PN_BOUNDARY_NOISE=1,
 * predicts 0.055 and 0.043); with the primary term off (PN_BOUNDARY_OFF=p)
 * 0.99. */
static void thinlens_primary_mesh(void **state)
{
    (void)state;
    static const char in_focus[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"
        THINLENS("40", "0,0,4", "0.1", "4") BALL_MESH;
    static const char blurred[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"
        THINLENS("40", "0,0,4", "0.1", "2.5") BALL_MESH;
    motion m = {"ball.vertex_positions", {1.0f, 0.0f, 0.0f}};
    result r = check(in_focus, &m, 1, 64, 256, 64, 1024, 0.005f);
    ASSERT_AGREES(r);
    r = check(blurred, &m, 1, 64, 256, 64, 1024, 0.005f);
    ASSERT_AGREES(r);
}

/* An analytic sphere seen obliquely through a wide lens out of focus: the
 * contour circle seen from each lens point. Measured 0.028 (noise predicts
 * 0.025); with the primary term off 1.0. */
static void thinlens_primary_sphere(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"
        THINLENS("35", "0,-2.5,4", "0.2", "3.5")
        "<emitter type='constant'><rgb name='radiance' value='1'/></emitter>"
        "<shape type='sphere' id='ball'><point name='center' x='0.1' y='0' z='0.6'/><float name='radius' value='0.45'/>"
        "<bsdf type='diffuse'/></shape></scene>";
    motion m = {"ball.center", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 0, 1024, 0, 2048, 0.01f);
    ASSERT_AGREES(r);
}

/* The shadow of a sphere moving between a small light and a plane, seen
 * through the lens: the indirect term connects x_a to a lens point drawn
 * per connection. All three terms. Measured 0.018 (noise predicts 0.021);
 * with the indirect term off 0.30. */
static void thinlens_shadow(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='prb_projective'><integer name='max_depth' value='2'/></integrator>"
        THINLENS("30", "0,-0.01,4", "0.2", "3") SMALL_LIGHT
        "<shape type='sphere' id='ball'><point name='center' x='0.3' y='0' z='1.2'/><float name='radius' value='0.25'/>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    motion m = {"ball.center", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 256, 256, 1024, 2048, 0.005f);
    ASSERT_AGREES(r);
}

/* The continuous term: a diffuse sphere filling the view, growing under a
 * point light (no outline of a light to see), out of focus. Measured
 * 0.0008; with the continuous term off 1.0. */
static void thinlens_continuous(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"
        THINLENS("20", "0,0,4", "0.2", "2")
        "<emitter type='point'><point name='position' x='0.8' y='0.5' z='3'/><rgb name='intensity' value='5'/></emitter>"
        "<shape type='sphere' id='ball'><float name='radius' value='1.5'/><bsdf type='diffuse'/></shape></scene>";
    motion m = {"ball.radius", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 256, 256, 1024, 1024, 0.005f);
    ASSERT_AGREES(r);
}

/* A thinlens without aperture is a pinhole: its images and derivatives are
 * the perspective sensor's, bit for bit. */
static void zero_aperture_is_a_pinhole(void **state)
{
    (void)state;
    static const char lens[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"
        THINLENS("40", "0,0,4", "0", "1") BALL_MESH;
    static const char pinhole[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"
        CAMERA("40", "0,0,4") BALL_MESH;
    float *img[2], *grad[2];
    for (int k = 0; k < 2; ++k) {
        pn_scene *sc = NULL;
        assert_int_equal(pn_scene_load_string(ctx_, k ? pinhole : lens, PN_TEST_DATA, NULL, 0, &sc), PN_OK);
        uint32_t idx;
        assert_int_equal(pn_scene_param_find(sc, "ball.vertex_positions", &idx), PN_OK);
        pn_param_info pi;
        pn_scene_param_info(sc, idx, &pi);
        float *t = malloc(sizeof(float) * pi.size);
        for (uint32_t i = 0; i < pi.size; ++i) t[i] = i % 3 == 0 ? 1.0f : 0.0f;
        img[k] = malloc(32 * 32 * 3 * sizeof(float));
        grad[k] = malloc(32 * 32 * 3 * sizeof(float));
        pn_render_options ro;
        memset(&ro, 0, sizeof ro);
        ro.spp = 8;
        assert_int_equal(pn_render(ctx_, sc, &ro, img[k]), PN_OK);
        pn_derivative_options o;
        memset(&o, 0, sizeof o);
        o.spp = 8;
        assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, grad[k]), PN_OK);
        free(t);
        pn_scene_destroy(sc);
    }
    assert_memory_equal(img[0], img[1], 32 * 32 * 3 * sizeof(float));
    assert_memory_equal(grad[0], grad[1], 32 * 32 * 3 * sizeof(float));
    for (int k = 0; k < 2; ++k) {
        free(img[k]);
        free(grad[k]);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(thinlens_primary_mesh),
        cmocka_unit_test(thinlens_primary_sphere),
        cmocka_unit_test(thinlens_shadow),
        cmocka_unit_test(thinlens_continuous),
        cmocka_unit_test(zero_aperture_is_a_pinhole),
    };
    return BOUNDARY_RUN(tests);
}
