/* Guiding changes the noise of the indirect boundary term, never its
 * expectation: guided and unguided means over seeds agree
 * (check_means_agree in boundary_check.h). */
#define _POSIX_C_SOURCE 200809L
#include "boundary_check.h"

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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(guided_and_unguided_agree),
    };
    return BOUNDARY_RUN(tests);
}
