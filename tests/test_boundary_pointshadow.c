/* The shadow edges of delta lights (render/delta_shadow.h): occluders
 * between a point, spot, projector or directional light and a diffuse
 * plane, the full derivative against finite differences (boundary_check.h
 * gives the check and its bars), and what a render reports as left out.
 * Each case's figures: the block error measured, the error that the
 * forward and FD estimates' own seed-to-seed noise predicts
 * (PN_BOUNDARY_NOISE=1), and the error with the indirect budget, which
 * carries this term, off (PN_BOUNDARY_OFF=i; the other indirect boundaries
 * are nearly zero in these scenes at max_depth 2). */
#define _POSIX_C_SOURCE 200809L
#include "boundary_check.h"

#define DEPTH2 "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"

/* A point light above and right of the origin. */
#define POINT_LIGHT "<emitter type='point'><point name='position' x='0.6' y='0' z='3'/><rgb name='intensity' value='12'/></emitter>"

/* A square occluder of half-side 0.25 at height 1.2. */
#define QUAD "<shape type='rectangle' id='quad'><transform name='to_world'><scale value='0.25'/><rotate z='1' angle='20'/>" \
    "<translate x='0.3' z='1.2'/></transform><bsdf type='diffuse'/></shape>"

static const char quad_point[] = DEPTH2 CAMERA("30", "0,-0.01,4") POINT_LIGHT QUAD PLANE "</scene>";

/* The quad translating under the point light: its shadow's outline moves
 * (r_a + r_b) / r_b times as fast (measured 0.026, noise 0.026; off 0.39). */
static void point_light_moving_occluder(void **state)
{
    (void)state;
    motion m = {"quad.vertex_positions", {1.0f, 0.3f, 0.0f}};
    result r = check(quad_point, &m, 1, 256, 256, 1024, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* The plane moving along its normal under the static quad: the receiver
 * point y slides along the camera ray, and the segment y -> x_L, pinned at
 * the light, moves at x_b by r_b / (r_a + r_b) of y's velocity (measured
 * 0.017, noise 0.013; off 0.32; with y's full velocity, as a segment of
 * fixed direction would move, 0.22). */
static void point_light_moving_receiver(void **state)
{
    (void)state;
    motion m = {"plane.vertex_positions", {0.0f, 0.0f, 1.0f}};
    result r = check(quad_point, &m, 1, 256, 256, 1024, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* Occluder and plane rising together: relative to them the light comes
 * down (no parameter moves a light), and the shadow grows about the
 * light's foot (measured 0.018, noise 0.019; off 0.23). */
static void point_light_relative_motion(void **state)
{
    (void)state;
    const motion m[2] = {{"quad.vertex_positions", {0.0f, 0.0f, 1.0f}},
                         {"plane.vertex_positions", {0.0f, 0.0f, 1.0f}}};
    result r = check(quad_point, m, 2, 256, 256, 1024, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* A spot light aimed down past the quad, its profile falling from 5 to 22
 * degrees across the shadow: the shadow's edge is weighted by the profile,
 * and the cone's edge itself, continuous (a kink: Mitsuba's profile is
 * linear in the angle), has no boundary (measured 0.027, noise 0.029; off
 * 0.34). */
static void spot_light(void **state)
{
    (void)state;
    static const char xml[] = DEPTH2 CAMERA("30", "0,-0.01,4")
        "<emitter type='spot'><rgb name='intensity' value='12'/><float name='cutoff_angle' value='22'/>"
        "<float name='beam_width' value='5'/><transform name='to_world'>"
        "<lookat origin='0.6,0,3' target='0.2,0,0' up='0,1,0'/></transform></emitter>" QUAD PLANE "</scene>";
    motion m = {"quad.vertex_positions", {1.0f, 0.3f, 0.0f}};
    result r = check(xml, &m, 1, 256, 256, 1024, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* An analytic sphere under the point light: its contour seen from the
 * light casts the shadow (measured 0.019, noise 0.023; off 0.34); and a
 * closed mesh sphere, whose shadow's outline is cast by the edges between
 * a face turned toward the light and one turned away (measured 0.027,
 * noise 0.018; seeds 6 / 10 0.015). */
static void point_light_spheres(void **state)
{
    (void)state;
    static const char xml[] = DEPTH2 CAMERA("30", "0,-0.01,4") POINT_LIGHT
        "<shape type='sphere' id='ball'><point name='center' x='0.3' y='0' z='1.2'/><float name='radius' value='0.25'/>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    motion m = {"ball.center", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 256, 256, 1024, 4096, 0.005f);
    ASSERT_AGREES(r);
    static const char mesh[] = DEPTH2 CAMERA("30", "0,-0.01,4") POINT_LIGHT
        "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"
        "<transform name='to_world'><scale value='0.25'/><translate x='0.3' z='1.2'/></transform>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    motion mm = {"ball.vertex_positions", {1.0f, 0.0f, 0.0f}};
    r = check(mesh, &mm, 1, 256, 256, 1024, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* A directional light, slanted: the silhouettes seen along its direction,
 * segments of fixed direction (measured 0.015, noise 0.031; off 0.78). */
static void directional_light(void **state)
{
    (void)state;
    static const char xml[] = DEPTH2 CAMERA("30", "0,-0.01,4")
        "<emitter type='directional'><vector name='direction' x='-0.3' y='0.1' z='-1'/>"
        "<rgb name='irradiance' value='2'/></emitter>" QUAD PLANE "</scene>";
    motion m = {"quad.vertex_positions", {1.0f, 0.3f, 0.0f}};
    result r = check(xml, &m, 1, 256, 256, 1024, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* A projector whose frustum's edges lie outside the view (its image
 * constant), and a point and a directional light together (a light is
 * picked uniformly per sample): measured 0.026 and 0.022, noise 0.026 and
 * 0.038. */
static void projector_and_two_lights(void **state)
{
    (void)state;
    static const char projector[] = DEPTH2 CAMERA("30", "0,-0.01,4")
        "<emitter type='projector'><rgb name='irradiance' value='1'/><float name='scale' value='2'/>"
        "<float name='fov' value='110'/><transform name='to_world'>"
        "<lookat origin='0.6,0,3' target='0.2,0,0' up='0,1,0'/></transform></emitter>" QUAD PLANE "</scene>";
    motion m = {"quad.vertex_positions", {1.0f, 0.3f, 0.0f}};
    result r = check(projector, &m, 1, 256, 256, 1024, 4096, 0.005f);
    ASSERT_AGREES(r);
    static const char two[] = DEPTH2 CAMERA("30", "0,-0.01,4") POINT_LIGHT
        "<emitter type='directional'><vector name='direction' x='0.4' y='-0.2' z='-1'/>"
        "<rgb name='irradiance' value='1'/></emitter>" QUAD PLANE "</scene>";
    r = check(two, &m, 1, 256, 256, 1024, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* The gap bits of a forward render of xml (every term on). */
static unsigned gaps_of(const char *xml, const char *key)
{
    pn_scene *sc = NULL;
    pn_status st = pn_scene_load_string(ctx_, xml, PN_TEST_DATA, NULL, 0, &sc);
    if (st != PN_OK) fprintf(stderr, "%s\n", pn_context_message(ctx_));
    assert_int_equal(st, PN_OK);
    pn_scene_info info;
    pn_scene_get_info(sc, &info);
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, key, &idx), PN_OK);
    pn_param_info pi;
    pn_scene_param_info(sc, idx, &pi);
    float *t = calloc(pi.size, sizeof(float));
    float *img = malloc(sizeof(float) * 3u * info.width * info.height);
    pn_derivative_options o;
    memset(&o, 0, sizeof o);
    o.sppc = 1;
    o.sppp = 1;
    o.sppi = 1;
    assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
    pn_render_stats rs;
    pn_context_render_stats(ctx_, &rs);
    free(t);
    free(img);
    pn_scene_destroy(sc);
    return rs.boundary_gaps;
}

/* Meshes and spheres under delta lights leave nothing out; a spot whose
 * profile is a step (beam_width = cutoff_angle) and a projector (its
 * frustum) have edges of their own that no term covers, and curves cast
 * shadows without a term. */
static void reported_gaps(void **state)
{
    (void)state;
    assert_int_equal(gaps_of(quad_point, "quad.vertex_positions") & (PN_GAP_POINT_SHADOWS | PN_GAP_EMITTER_EDGES), 0);
    static const char hard_spot[] = DEPTH2 CAMERA("30", "0,-0.01,4")
        "<emitter type='spot'><float name='cutoff_angle' value='30'/><float name='beam_width' value='30'/>"
        "<transform name='to_world'><lookat origin='0.6,0,3' target='0.2,0,0' up='0,1,0'/></transform></emitter>"
        QUAD PLANE "</scene>";
    unsigned g = gaps_of(hard_spot, "quad.vertex_positions");
    assert_true(g & PN_GAP_EMITTER_EDGES);
    assert_false(g & PN_GAP_POINT_SHADOWS);
    static const char projector[] = DEPTH2 CAMERA("30", "0,-0.01,4")
        "<emitter type='projector'><float name='fov' value='60'/><transform name='to_world'>"
        "<lookat origin='0.6,0,3' target='0.2,0,0' up='0,1,0'/></transform></emitter>" QUAD PLANE "</scene>";
    g = gaps_of(projector, "quad.vertex_positions");
    assert_true(g & PN_GAP_EMITTER_EDGES);
    assert_false(g & PN_GAP_POINT_SHADOWS);
    /* a B-spline curve casts no such term: under a point light it is
     * reported, under an area light it is not */
    static const char curve_point[] = DEPTH2 CAMERA("30", "0,-0.01,4") POINT_LIGHT
        "<shape type='bsplinecurve' id='tube'><string name='filename' value='curves/strand.txt'/></shape>" PLANE
        "</scene>";
    assert_true(gaps_of(curve_point, "tube.control_points") & PN_GAP_POINT_SHADOWS);
    static const char curve_area[] = DEPTH2 CAMERA("30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='bsplinecurve' id='tube'><string name='filename' value='curves/strand.txt'/></shape>" PLANE
        "</scene>";
    assert_false(gaps_of(curve_area, "tube.control_points") & PN_GAP_POINT_SHADOWS);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(point_light_moving_occluder),
        cmocka_unit_test(point_light_moving_receiver),
        cmocka_unit_test(point_light_relative_motion),
        cmocka_unit_test(spot_light),
        cmocka_unit_test(point_light_spheres),
        cmocka_unit_test(directional_light),
        cmocka_unit_test(projector_and_two_lights),
        cmocka_unit_test(reported_gaps),
    };
    return BOUNDARY_RUN(tests);
}
