/* Derivatives seen through the orthographic sensor: its primary boundary
 * term (silhouettes seen along parallel rays), the continuous term, and the
 * indirect term connected to its parallel rays, each against central
 * finite differences (boundary_check.h gives the check and its bars). */
#define _POSIX_C_SOURCE 200809L
#include "boundary_check.h"

/* A 32 x 32 orthographic sensor with a box filter looking at the origin
 * from `origin`; its to_world scale s gives a view 2s wide. */
#define ORTHO(s, origin)                                                                                     \
    "<sensor type='orthographic'><transform name='to_world'><scale x='" s "' y='" s "'/>"                   \
    "<lookat origin='" origin "' target='0,0,0' up='0,1,0'/></transform>"                                    \
    "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/>"             \
    "<rfilter type='box'/></film></sensor>"

/* A smooth mesh translating over a constant background, seen along
 * parallel rays: its outline is the edges whose faces turn to and away from
 * the view direction, wherever they are. Seen along its symmetry axis, many
 * faces are exactly edge-on: the outline runs along them (it was missed,
 * 0.97, before such faces counted as turned away). Measured block RMSE
 * 0.034 (seed to seed, PN_BOUNDARY_NOISE=1: forward 0.026, FD 0.048, so
 * 0.039 predicted); with the primary term off (PN_BOUNDARY_OFF=p) 0.996. */
static void ortho_primary_mesh(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" ORTHO(
            "1", "0,0,4")
        "<emitter type='constant'><rgb name='radiance' value='1'/></emitter>"
        "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"
        "<transform name='to_world'><scale value='0.6'/></transform>"
        "<bsdf type='diffuse'><rgb name='reflectance' value='0.2'/></bsdf></shape></scene>";
    motion m = {"ball.vertex_positions", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 64, 64, 64, 1024, 0.005f);
    ASSERT_AGREES(r);
}

/* An analytic sphere seen obliquely along parallel rays: its outline is the
 * great circle across the view direction, not the contour a pinhole sees
 * (a pinhole's contour circle here would be 0.45 sqrt(1 - (0.45/D)^2),
 * smaller). Moving centre and growing radius: measured 0.018 and 0.021
 * (noise predicts 0.019 and 0.017); with the primary term off 1.0. */
static void ortho_primary_sphere(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" ORTHO(
            "0.8", "0,-2.5,4")
        "<emitter type='constant'><rgb name='radiance' value='1'/></emitter>"
        "<shape type='sphere' id='ball'><point name='center' x='0.12' y='0' z='0.1'/><float name='radius' value='0.45'/>"
        "<bsdf type='diffuse'/></shape></scene>";
    motion m = {"ball.center", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 0, 1024, 0, 2048, 0.01f);
    ASSERT_AGREES(r);
    /* the outline's lowest point lies 0.2 pixel from a pixel's border: a
     * smaller step keeps the difference quotient's spread off that border */
    motion mr = {"ball.radius", {1.0f, 0.0f, 0.0f}};
    r = check(xml, &mr, 1, 0, 1024, 0, 4096, 0.003f);
    ASSERT_AGREES(r);
}

/* The shadow of a mesh sphere moving between a small light and a plane,
 * seen orthographically from above with the sphere in view: all three
 * terms, the indirect one connecting x_a to the camera along the parallel
 * rays (importance W H / film area, no distance), unguided and guided by
 * the projective octree (the default). Measured 0.061 unguided (noise
 * predicts 0.056), 0.017 guided (0.026); with the indirect term off 0.59. */
#define ORTHO_SHADOW(guiding)                                                                                \
    "<scene version='3.0.0'><integrator type='prb_projective'><integer name='max_depth' value='2'/>"         \
    "<string name='guiding' value='" guiding "'/></integrator>" ORTHO("1.5", "0,-0.01,4") SMALL_LIGHT        \
    "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"                   \
    "<transform name='to_world'><scale value='0.25'/><translate x='0.3' z='1.2'/></transform>"               \
    "<bsdf type='diffuse'/></shape>" PLANE "</scene>"
static void ortho_shadow(void **state)
{
    (void)state;
    motion m = {"ball.vertex_positions", {1.0f, 0.0f, 0.0f}};
    result r = check(ORTHO_SHADOW("none"), &m, 1, 256, 256, 1024, 2048, 0.005f);
    ASSERT_AGREES(r);
    r = check(ORTHO_SHADOW("octree"), &m, 1, 256, 256, 1024, 2048, 0.005f);
    ASSERT_AGREES(r);
}

/* The continuous term alone: a diffuse sphere larger than the view, growing
 * under an area light (its shading changes, no silhouette is in view; the
 * light's outline, seen from the moving points, is in the indirect term).
 * Measured 0.019 (noise predicts 0.020); with the continuous term off 0.33. */
static void ortho_continuous(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" ORTHO(
            "0.5", "0,0,4") SMALL_LIGHT
        "<shape type='sphere' id='ball'><float name='radius' value='1'/><bsdf type='diffuse'/></shape></scene>";
    motion m = {"ball.radius", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 256, 256, 1024, 1024, 0.005f);
    ASSERT_AGREES(r);
}

/* Guiding over a scene seen orthographically: the guided means of the
 * indirect term (projective seeds start on the near plane) agree with the
 * unguided one (measured, left half: unguided 44.7 +- 3.7, uniform grid
 * 19.8 +- 11.4, projective grid 48.1 +- 0.5, octree 49.3 +- 1.0). */
static void ortho_guided_means(void **state)
{
    (void)state;
    static const char xml[] =
        GUIDED_SCENE("2", "")
        ORTHO("1.5", "0,-0.01,4") SMALL_LIGHT
        "<shape type='sphere' id='ball'><point name='center' x='0.3' y='0' z='1.2'/><float name='radius' value='0.25'/>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    check_means_agree(xml, "ball.center", 32, 32, 64, 7u);
}

/* Curves have no silhouettes for the orthographic and thinlens sensors yet:
 * a derivative render with their primary term fails, naming the shape and
 * the sensor; without it (sppp 0, and sppi 0 as curves' indirect term
 * wants too) it renders. */
static void curves_refused(void **state)
{
    (void)state;
    static const char *const sensors[2] = {
        ORTHO("1", "0,0,4"),
        "<sensor type='thinlens'><float name='aperture_radius' value='0.1'/><float name='focus_distance' value='4'/>"
        "<transform name='to_world'><lookat origin='0,0,4' target='0,0,0' up='0,1,0'/></transform>"
        "<film type='hdrfilm'><integer name='width' value='16'/><integer name='height' value='16'/></film></sensor>"};
    for (int k = 0; k < 2; ++k) {
        char xml[2048];
        snprintf(xml, sizeof xml,
                 "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>%s"
                 "<emitter type='constant'/><shape type='bsplinecurve' id='tube'>"
                 "<string name='filename' value='curves/strand.txt'/></shape></scene>",
                 sensors[k]);
        pn_scene *sc = NULL;
        assert_int_equal(pn_scene_load_string(ctx_, xml, PN_TEST_DATA, NULL, 0, &sc), PN_OK);
        uint32_t idx;
        assert_int_equal(pn_scene_param_find(sc, "tube.control_points", &idx), PN_OK);
        pn_param_info pi;
        pn_scene_param_info(sc, idx, &pi);
        pn_scene_info info;
        pn_scene_get_info(sc, &info);
        float *t = calloc(pi.size, sizeof(float)), *img = malloc((size_t)info.width * info.height * 3 * sizeof(float));
        pn_derivative_options o;
        memset(&o, 0, sizeof o);
        o.spp = 2;
        assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_ERROR_UNSUPPORTED);
        assert_non_null(strstr(pn_context_message(ctx_), "'tube'"));
        assert_non_null(strstr(pn_context_message(ctx_), k ? "thinlens" : "orthographic"));
        o.sppp = PN_SPP_OFF;
        o.sppi = PN_SPP_OFF;
        assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
        free(t);
        free(img);
        pn_scene_destroy(sc);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(ortho_primary_mesh),
        cmocka_unit_test(ortho_primary_sphere),
        cmocka_unit_test(ortho_shadow),
        cmocka_unit_test(ortho_continuous),
        cmocka_unit_test(ortho_guided_means),
        cmocka_unit_test(curves_refused),
    };
    return BOUNDARY_RUN(tests);
}
