/* Indirect boundary term where the receiver moves: under a static
 * occluder, together with the occluder, and a wall standing on a floor
 * (boundary_check.h gives the check and its bars). */
#define _POSIX_C_SOURCE 200809L
#include "boundary_check.h"

/* A receiver moving along its normal under a static occluder: the static
 * occluder's silhouette moves relative to the receiver (v = n_b . -xdot_a),
 * and the light's edges bound a solid angle that grows as the receiver
 * approaches (measured 0.023; 0.28 unguided at this budget; with the
 * indirect term off, 1.0). */
static void receiver_under_static_occluder(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"
        "<transform name='to_world'><scale value='0.25'/><translate x='0.3' z='1.2'/></transform>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    motion m = {"plane.vertex_positions", {0.0f, 0.0f, 1.0f}};
    result r = check(xml, &m, 1, 256, 256, 2048, 4096, 0.005f);
    ASSERT_AGREES(r);
}


/* Occluder and receiver moving together toward the light: the shadow's
 * edges move relative to the receiver, and so do the light's own edges as
 * seen from it (measured 0.019, and 0.017 at 8192 indirect spp: the rest is
 * the reference's; with the indirect term off, 0.78). */
static void occluder_and_receiver_together(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='sphere' id='ball'><point name='center' x='0.3' y='0' z='1.2'/><float name='radius' value='0.25'/>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    motion m[2] = {{"ball.center", {0.0f, 0.0f, 1.0f}}, {"plane.vertex_positions", {0.0f, 0.0f, 1.0f}}};
    result r = check(xml, m, 2, 256, 256, 2048, 4096, 0.005f);
    ASSERT_AGREES(r);
}


/* A self-shadowing right angle: a wall standing on a floor, moving along
 * its normal toward a small area light. Its bottom edge lies on the floor
 * (rays must not start beneath it), it casts a shadow that starts at the
 * contact, and its lit face brightens as the light's edges sweep (measured
 * 0.025, and 0.022 at 8192 indirect spp; with the indirect term off,
 * 0.41). */
static void right_angle(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"
        "<sensor type='perspective'><float name='fov' value='40'/><transform name='to_world'>"
        "<lookat origin='2.5,-2.5,3' target='0,0,0.3' up='0,0,1'/></transform>"
        "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/><rfilter type='box'/></film></sensor>"
        "<shape type='rectangle'><transform name='to_world'><scale value='0.3'/><rotate y='1' angle='-120'/>"
        "<translate x='2' y='0.3' z='1.5'/></transform><emitter type='area'><rgb name='radiance' value='30'/></emitter></shape>"
        "<shape type='rectangle' id='floor'><transform name='to_world'><scale value='2'/></transform><bsdf type='diffuse'/></shape>"
        "<shape type='rectangle' id='wall'><transform name='to_world'><scale x='1' y='0.6' z='1'/><rotate y='1' angle='90'/>"
        "<translate z='1'/></transform><bsdf type='twosided'><bsdf type='diffuse'/></bsdf></shape></scene>";
    motion m = {"wall.vertex_positions", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 256, 256, 2048, 8192, 0.005f);
    ASSERT_AGREES(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(receiver_under_static_occluder),
        cmocka_unit_test(occluder_and_receiver_together),
        cmocka_unit_test(right_angle),
    };
    return BOUNDARY_RUN(tests);
}
