/* Indirect boundary term at shadows: occluders moving between a small area
 * light and a plane (boundary_check.h gives the check and its bars). */
#define _POSIX_C_SOURCE 200809L
#include "boundary_check.h"

/* The same two sheets seen from the shadow's side: between a small light
 * and a plane, square A and, 2e-4 nearer the light, a smaller rectangle B
 * whose left and right edges lie 1e-4 inside A's, both moving right. From
 * the plane B's edges are hidden behind A: only A's edges cast the shadow's
 * outline. The sensor-side ray, when it started beside x_b toward the
 * plane, passed outside A and counted B's edges as well (that measured
 * 0.77; now 0.084, and 0.032 at 32768 indirect and 65536 FD spp, the rest
 * the FD step's spread at an edge 0.07 pixel from a border; with the
 * indirect term off, 0.78). */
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
 * light and a diffuse plane (measured 0.018 and 0.025; 0.019 for the sphere
 * at 4096 indirect spp; with the indirect term off, 0.31 for the sphere). */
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


int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(sheets_casting_a_shadow),
        cmocka_unit_test(shadow_occluders),
        cmocka_unit_test(emissive_occluder),
    };
    return BOUNDARY_RUN(tests);
}
