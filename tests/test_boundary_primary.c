/* Primary boundary term: silhouettes seen by the camera (boundary_check.h
 * gives the check and its bars). */
#define _POSIX_C_SOURCE 200809L
#include "boundary_check.h"

/* Primary silhouettes: a smooth mesh translating over a constant
 * background (measured block RMSE 0.046; with the primary term off,
 * PN_BOUNDARY_OFF=p, 0.99). */
static void primary_mesh(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "40", "0,0,4")
        "<emitter type='constant'><rgb name='radiance' value='1'/></emitter>"
        "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"
        "<transform name='to_world'><scale value='0.6'/></transform>"
        "<bsdf type='diffuse'><rgb name='reflectance' value='0.2'/></bsdf></shape></scene>";
    motion m = {"ball.vertex_positions", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 64, 64, 64, 1024, 0.005f);
    ASSERT_AGREES(r);
}

/* Two sheets a hair apart, as a smooth mesh folds near edge-on: square A,
 * and behind it by 2e-4 a smaller square B whose left and right edges lie
 * 1e-4 (a thousandth of a pixel) inside A's, both moving right. B is hidden:
 * only A's edges count. The earlier visibility test, toward the background
 * ray's start a boundary epsilon (1.5e-4 here) beside x_b, stepped over A's
 * edge and counted B's edges as visible too: twice the derivative.
 * Measured 0.020; with the primary term off, 1.0. */
static void sheets_a_hair_apart(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "40", "0,0,4")
        "<emitter type='constant'><rgb name='radiance' value='1'/></emitter>"
        "<shape type='rectangle' id='a'><transform name='to_world'><scale value='0.5'/></transform>"
        "<bsdf type='diffuse'><rgb name='reflectance' value='0.2'/></bsdf></shape>"
        "<shape type='rectangle' id='b'><transform name='to_world'><scale x='0.4999' y='0.45' z='1'/>"
        "<translate z='-2e-4'/></transform>"
        "<bsdf type='diffuse'><rgb name='reflectance' value='0.2'/></bsdf></shape></scene>";
    result r = check(xml, sheets_move, 2, 16, 256, 16, 1024, 0.005f);
    ASSERT_AGREES(r);
}

/* Two glowing sheets a hair apart with a gap: square A (radiance 2), and
 * behind it by 2e-4 a rectangle B (radiance 0.5) whose left edge lies 1e-4
 * (a thousandth of a pixel) to the right of A's right edge, both moving
 * right. Behind A's right edge and in front of B's left edge is the gap,
 * dark: the combined outline moves rigidly, so finite differences see
 * 2 - 0.5 along it at any step. A background ray started a boundary epsilon
 * (1.5e-4 here) beside x_b and 2 epsilon toward the camera starts beside
 * B's left edge in front of A and sees A (and beside A's edge, B): twice
 * the derivative there. Measured 0.020; with the primary term off, 1.0. */
static void sheets_with_a_gap(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "40", "0,0,4")
        GLOWING_SHEETS("0", "0", "-2e-4") "</scene>";
    result r = check(xml, sheets_move, 2, 16, 256, 16, 1024, 0.005f);
    ASSERT_AGREES(r);
}

/* An analytic sphere's outline seen obliquely (the camera 32 degrees above
 * the sphere's horizon), diffuse under a constant background: Delta L =
 * 0.5 - 1 all along the contour. There the geometric normal is
 * perpendicular to the view ray, so the side it is turned to before the
 * foreground is shaded must not hang on the sign of a dot product that is
 * rounding: turned away from the camera, the contour is shaded from
 * inside, the foreground comes out too dark and the term too large
 * (measured 0.22 with the normal flipped by that sign, the primary term
 * 1.22 times FD over the left half; 0.020 with it bent toward the camera
 * like the shading normal, where FD's seed-to-seed noise 0.031 predicts
 * 0.022). The continuous and indirect terms are off: under 1 % of this
 * derivative, and the continuous one is heavy-tailed at the contour (seed
 * to seed 0.30 at 16 spp). */
static void sphere_outline_seen_obliquely(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "35", "0,-2.5,4")
        "<emitter type='constant'><rgb name='radiance' value='1'/></emitter>"
        "<shape type='sphere' id='ball'><point name='center' x='0' y='0' z='0.6'/><float name='radius' value='0.45'/>"
        "<bsdf type='diffuse'/></shape></scene>";
    motion m = {"ball.center", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 0, 1024, 0, 2048, 0.01f);
    ASSERT_AGREES(r);
}

/* Degenerate configurations give zero-weight samples, never NaN: a cube
 * seen exactly edge-on (faces parallel to the view rays, the camera looking
 * straight along an edge), with every term on. */
static void degenerate_views(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='3'/></integrator>"
        "<sensor type='perspective'><float name='fov' value='40'/><transform name='to_world'>"
        "<lookat origin='1,1,5' target='1,1,0' up='0,1,0'/></transform>"
        "<film type='hdrfilm'><integer name='width' value='16'/><integer name='height' value='16'/><rfilter type='gaussian'/></film></sensor>"
        "<emitter type='constant'/>" SMALL_LIGHT
        "<shape type='cube' id='box'><bsdf type='diffuse'/></shape>" PLANE "</scene>";
    pn_scene *sc = NULL;
    assert_int_equal(pn_scene_load_string(ctx_, xml, NULL, NULL, 0, &sc), PN_OK);
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "box.vertex_positions", &idx), PN_OK);
    pn_param_info pi;
    pn_scene_param_info(sc, idx, &pi);
    float *t = malloc(sizeof(float) * pi.size), *img = malloc(16 * 16 * 3 * sizeof(float));
    for (uint32_t i = 0; i < pi.size; ++i) t[i] = i % 3 == 0 ? 1.0f : 0.0f;
    pn_derivative_options o;
    memset(&o, 0, sizeof o);
    o.spp = 64;
    assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
    pn_render_stats rs;
    pn_context_render_stats(ctx_, &rs);
    assert_int_equal(rs.nonfinite, 0);
    for (int i = 0; i < 16 * 16 * 3; ++i) assert_true(isfinite(img[i]));
    free(t);
    free(img);
    pn_scene_destroy(sc);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(primary_mesh),
        cmocka_unit_test(sheets_a_hair_apart),
        cmocka_unit_test(sheets_with_a_gap),
        cmocka_unit_test(sphere_outline_seen_obliquely),
        cmocka_unit_test(degenerate_views),
    };
    return BOUNDARY_RUN(tests);
}
