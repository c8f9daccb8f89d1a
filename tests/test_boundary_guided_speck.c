/* Guiding never changes the expectation of the indirect boundary term,
 * even for a feature its construction nearly misses (check_means_agree in
 * boundary_check.h). */
#define _POSIX_C_SOURCE 200809L
#include "boundary_check.h"

/* Guiding never changes the expectation, even for a small shadowed feature
 * that the construction nearly misses: a speck (an icosphere of radius
 * 0.03) moving between the light and the plane beside a static sphere whose
 * larger shadow holds almost all of the guide's mass, with one projection
 * seed per pixel (the speck's faint shadow spans a few of the 32 x 32
 * pixels, so a few seeds at most reach it). Its shadow is
 * sampled mostly through the guides' uniform share (guiding_mix), and the
 * guided means must still agree with the unguided one (measured: left half
 * unguided 2.33 +- 0.11, uniform grid 1.45 +- 0.46, projective grid 1.61 +-
 * 0.53, octree 1.80 +- 0.37; with guiding_mix 1e-4 instead of 0.05 the
 * projective grid misses the speck, 0.05 +- 0.05, the uniform grid gives
 * 0.54 +- 0.21, the octree 1.74 +- 0.24, and the check fails; with the
 * indirect term off every mean is 0 and it fails too). */
static void small_feature_nearly_missed(void **state)
{
    (void)state;
    static const char xml[] =
        GUIDED_SCENE("2", "<integer name='proj_seed_spp' value='1'/>") CAMERA("30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='sphere'><point name='center' x='0.3' y='0.35' z='1.2'/><float name='radius' value='0.2'/>"
        "<bsdf type='diffuse'/></shape>"
        "<shape type='obj' id='speck'><string name='filename' value='boundary/icosphere.obj'/>"
        "<transform name='to_world'><scale value='0.03'/><translate x='0.24' y='-0.36' z='1.2'/></transform>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    check_means_agree(xml, "speck.vertex_positions", 32, 32, 2048, 7u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(small_feature_nearly_missed),
    };
    return BOUNDARY_RUN(tests);
}
