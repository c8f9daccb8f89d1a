/* The shadow edges of a point light seen after a bounce: through
 * prb_projective's sensor-side walks (render/delta_shadow.h, boundary.c's
 * sensor_side), against finite differences (boundary_check.h gives the
 * check and its bars). Its own program: max_depth 3 costs about as much as
 * the whole of test_boundary_pointshadow. */
#define _POSIX_C_SOURCE 200809L
#include "boundary_check.h"

/* A quad's shadow on a floor, seen directly and in a low rough metal wall
 * behind it (GGX alpha 0.15, its top below the quad, so that the wall
 * reflects the floor and the shadow but not the quad): camera, wall,
 * floor, light. The reflected shadow is carried by the walks' connections
 * from the wall. Measured 0.031 (the two estimates' seed-to-seed noise
 * predicts 0.022; 0.026 at seeds 6 / 10); with the indirect budget off,
 * 1.0 (the camera sees no silhouette: the derivative is all shadow). */
static void shadow_in_a_rough_mirror(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='prb_projective'><integer name='max_depth' value='3'/></integrator>"
        "<sensor type='perspective'><float name='fov' value='45'/><transform name='to_world'>"
        "<lookat origin='0,-2.5,1.2' target='0.1,1,0.3' up='0,0,1'/></transform>"
        "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/>"
        "<rfilter type='box'/></film></sensor>"
        "<emitter type='point'><point name='position' x='0.6' y='0' z='3'/><rgb name='intensity' value='12'/></emitter>"
        "<shape type='rectangle' id='quad'><transform name='to_world'><scale value='0.25'/><rotate z='1' angle='20'/>"
        "<translate x='0.3' z='1.2'/></transform><bsdf type='diffuse'/></shape>" PLANE
        "<shape type='rectangle'><transform name='to_world'><scale x='1.5' y='0.45'/><rotate x='1' angle='90'/>"
        "<translate y='1.2' z='0.45'/></transform><bsdf type='roughconductor'><float name='alpha' value='0.15'/>"
        "</bsdf></shape></scene>";
    motion m = {"quad.vertex_positions", {1.0f, 0.3f, 0.0f}};
    result r = check(xml, &m, 1, 256, 256, 1024, 4096, 0.005f);
    ASSERT_AGREES(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(shadow_in_a_rough_mirror),
    };
    return BOUNDARY_RUN(tests);
}
