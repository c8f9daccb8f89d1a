/* Indirect boundary term in reflections and after two bounces: silhouettes
 * seen in a near-mirror floor, a shadow seen via a wall (boundary_check.h
 * gives the check and its bars). */
#define _POSIX_C_SOURCE 200809L
#include "boundary_check.h"

/* The paper's test setup without its shape: path tracing to depth 3, a
 * camera looking down at the near-mirror floor (GGX alpha = 0.005). */
#define MIRROR_SCENE                                                                                         \
    "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='3'/></integrator>"       \
    "<sensor type='perspective'><float name='fov' value='40'/><transform name='to_world'>"                    \
    "<lookat origin='0,1.6,4.5' target='0,0.45,-0.6' up='0,1,0'/></transform>"                                \
    "<film type='hdrfilm'><integer name='width' value='48'/><integer name='height' value='32'/>"             \
    "<rfilter type='box'/></film></sensor>"
#define MIRROR_FLOOR                                                                                         \
    "<shape type='rectangle' id='floor'><transform name='to_world'><rotate x='1' angle='-90'/>"               \
    "<scale x='4' y='1' z='4'/></transform><bsdf type='roughconductor'><string name='distribution' value='ggx'/>" \
    "<float name='alpha' value='0.005'/></bsdf></shape>"

/* The paper's test setup: a sphere in front of a uniform area emitter, seen
 * directly and reflected in a near-mirror floor (GGX alpha = 0.005),
 * translating sideways: its reflected silhouette is the hard indirect case
 * that projective sampling exists for (measured 0.039; 0.028 against FD at
 * 8192 spp; unguided, 0.94 at this budget; with the indirect term off,
 * 0.52). */
static void near_mirror_reflection(void **state)
{
    (void)state;
    static const char xml[] =
        MIRROR_SCENE
        "<shape type='sphere' id='ball'><point name='center' x='0' y='0.9' z='-0.6'/><float name='radius' value='0.5'/>"
        "<bsdf type='diffuse'/></shape>" MIRROR_FLOOR
        "<shape type='rectangle'><transform name='to_world'><scale x='3.5' y='1.5' z='1'/><translate y='1.5' z='-3'/></transform>"
        "<emitter type='area'><rgb name='radiance' value='1'/></emitter></shape></scene>";
    motion m = {"ball.center", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 256, 256, 2048, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* The two glowing sheets of sheets_with_a_gap standing on the near-mirror
 * floor, seen directly and in the floor: the indirect term's background
 * ray, when it started a boundary epsilon beside x_b and 2 epsilon toward
 * the sensor side, saw the sheet in front of the gap instead of the gap
 * (that measured 0.27; now 0.051; with the indirect term off, 0.51). */
static void sheets_with_a_gap_in_a_mirror(void **state)
{
    (void)state;
    static const char xml[] =
        MIRROR_SCENE MIRROR_FLOOR
        GLOWING_SHEETS("0.9", "-0.6", "-0.6002") "</scene>";
    result r = check(xml, sheets_move, 2, 16, 256, 1024, 1024, 0.005f);
    ASSERT_AGREES(r);
}

/* A boundary seen only after two bounces: the camera sees nothing but a
 * diffuse wall, lit by the light and by the floor, on which a black
 * sphere's shadow moves (16 x 16 pixels). The shadow's edge reaches the
 * image through camera -> wall -> floor -> edge, so the indirect term needs
 * the sensor-side walk (a direct camera connection from the floor falls
 * outside the frustum; without the walk the term is zero here). The
 * integrand is sparse, so the unguided budget is large (small floor and
 * wall: their open edges are boundary samples that rarely matter), and so
 * is the reference's: measured 0.076, sum error 0.0057 (0.075 at 32 x 32
 * for 4.5 times the time); at 16384 indirect and 16384 FD spp, 0.22; with
 * the indirect term off, 1.0. */
static void boundary_after_two_bounces(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='prb_projective'><integer name='max_depth' value='3'/>"
        "<string name='guiding' value='none'/></integrator>"
        "<sensor type='perspective'><float name='fov' value='30'/><transform name='to_world'>"
        "<lookat origin='-0.5,0,2' target='-1.5,0,0.8' up='0,0,1'/></transform>"
        "<film type='hdrfilm'><integer name='width' value='16'/><integer name='height' value='16'/>"
        "<rfilter type='box'/></film></sensor>"
        "<shape type='rectangle'><transform name='to_world'><scale value='0.8'/><rotate x='1' angle='180'/>"
        "<translate x='0.6' z='3'/></transform><emitter type='area'><rgb name='radiance' value='4'/></emitter></shape>"
        "<shape type='sphere' id='ball'><point name='center' x='0' y='0' z='1.2'/><float name='radius' value='0.35'/>"
        "<bsdf type='diffuse'><rgb name='reflectance' value='0'/></bsdf></shape>"
        "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='1.5'/></transform><bsdf type='diffuse'/></shape>"
        "<shape type='rectangle' id='wall'><transform name='to_world'><rotate y='1' angle='90'/>"
        "<scale x='1' y='1' z='1'/><translate x='-1.5' z='1.5'/></transform><bsdf type='diffuse'/></shape></scene>";
    motion m = {"ball.center", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 64, 64, 65536, 32768, 0.01f);
    ASSERT_AGREES(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(near_mirror_reflection),
        cmocka_unit_test(sheets_with_a_gap_in_a_mirror),
        cmocka_unit_test(boundary_after_two_bounces),
    };
    return BOUNDARY_RUN(tests);
}
