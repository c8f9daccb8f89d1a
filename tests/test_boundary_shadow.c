/* Indirect boundary term at shadows: occluders, receivers and both moving
 * under a small area light (boundary_check.h gives the check and its bars). */
#define _POSIX_C_SOURCE 200809L
#include "boundary_check.h"

/* The same two sheets seen from the shadow's side: between a small light
 * and a plane, square A and, 2e-4 nearer the light, a smaller rectangle B
 * whose left and right edges lie 1e-4 inside A's, both moving right. From
 * the plane B's edges are hidden behind A: only A's edges cast the shadow's
 * outline. The sensor-side ray, when it started beside x_b toward the
 * plane, passed outside A and counted B's edges as well (measured 0.77;
 * 0.081 after, 0.032 at 32768 indirect and 65536 FD spp, the rest the
 * FD step's spread at an edge 0.07 pixel from a border). */
static void sheets_casting_a_shadow(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='rectangle' id='a'><transform name='to_world'><scale value='0.25'/><translate x='0.3' z='1.2'/>"
        "</transform><bsdf type='diffuse'/></shape>"
        "<shape type='rectangle' id='b'><transform name='to_world'><scale x='0.2499' y='0.2' z='1'/>"
        "<translate x='0.3' z='1.2002'/></transform><bsdf type='diffuse'/></shape>" PLANE "</scene>";
    result r = check(xml, sheets_move, 2, 256, 256, 4096, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* Shadows: an analytic sphere and a mesh sphere moving between a small area
 * light and a diffuse plane (measured 0.018 and 0.026 with the default
 * projective grid, 0.044 and 0.076 unguided). */
static void shadow_occluders(void **state)
{
    (void)state;
    static const char sphere[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='sphere' id='ball'><point name='center' x='0.3' y='0' z='1.2'/><float name='radius' value='0.25'/>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    motion m = {"ball.center", {1.0f, 0.0f, 0.0f}};
    result r = check(sphere, &m, 1, 256, 256, 1024, 4096, 0.005f);
    ASSERT_AGREES(r);
    static const char mesh[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"
        "<transform name='to_world'><scale value='0.25'/><translate x='0.3' z='1.2'/></transform>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    motion mm = {"ball.vertex_positions", {1.0f, 0.0f, 0.0f}};
    r = check(mesh, &mm, 1, 256, 256, 1024, 2048, 0.005f);
    ASSERT_AGREES(r);
}

/* An emissive occluder, so that L_fg is not zero: its shadow and its own
 * glow on the plane, seen by a camera that does not see the sphere, so that
 * only the indirect term carries the derivative (C and P are zero here).
 * Measured 0.040; with the indirect term off, 1.0. (Seen from above, the
 * sphere's bright silhouette carries almost all of the derivative: that
 * view measures 0.048 with the indirect term off, under the bar.) */
static void emissive_occluder(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"
        "<sensor type='perspective'><float name='fov' value='30'/><transform name='to_world'>"
        "<lookat origin='-2,0,1' target='0.2,0,0' up='0,0,1'/></transform>"
        "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/><rfilter type='box'/></film></sensor>"
        SMALL_LIGHT
        "<shape type='sphere' id='ball'><point name='center' x='0.3' y='0' z='1.2'/><float name='radius' value='0.25'/>"
        "<bsdf type='diffuse'/><emitter type='area'><rgb name='radiance' value='3'/></emitter></shape>" PLANE "</scene>";
    motion m = {"ball.center", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 256, 256, 2048, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* A receiver moving along its normal under a static occluder: the static
 * occluder's silhouette moves relative to the receiver (v = n_b . -xdot_a),
 * and the light's edges bound a solid angle that grows as the receiver
 * approaches (measured 0.034 with the projective grid; 0.28 unguided at
 * this budget). */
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
 * seen from it (measured 0.018; 0.060 unguided). */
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
 * 0.027; 0.079 unguided). */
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
        cmocka_unit_test(sheets_casting_a_shadow),
        cmocka_unit_test(shadow_occluders),
        cmocka_unit_test(emissive_occluder),
        cmocka_unit_test(receiver_under_static_occluder),
        cmocka_unit_test(occluder_and_receiver_together),
        cmocka_unit_test(right_angle),
    };
    return BOUNDARY_RUN(tests);
}
