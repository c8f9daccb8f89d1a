/* Derivative images of SDF grids with respect to their grid values
 * (ID.grid) against central finite differences of the primal renderer
 * (boundary_check.h's metrics), for the continuous term: a height-field
 * grid (tests/data/sdf/terrain.vol, f = z - h(x, y)) placed through a
 * shapegroup and an instance so that it fills the whole frame (no
 * silhouette is seen and no shadow edge falls on it, so finite differences
 * hold only the continuous part), under a directional light, its values
 * moved uniformly (the surface moves along z by the offset over the
 * gradient) and by a bump around one point (its normals turn), with
 * analytic and smooth normals; reverse mode against forward mode. */
#define _POSIX_C_SOURCE 200809L
#include "boundary_check.h"

/* 32 x 32 pixels; the grid spans x, y in [-2, 2], the surface near z = 0.5,
 * seen from 3.5 above with a 30 degree field of view (x, y within +-0.94)
 * or orthographically (x, y within +-1.5). */
#define PERSPECTIVE                                                                                          \
    "<sensor type='perspective'><float name='fov' value='30'/>"                                               \
    "<transform name='to_world'><lookat origin='0,0,4' target='0,0,0' up='0,1,0'/></transform>"
#define ORTHOGRAPHIC                                                                                         \
    "<sensor type='orthographic'><transform name='to_world'><scale x='1.5' y='1.5'/>"                        \
    "<lookat origin='0,0,4' target='0,0,0' up='0,1,0'/></transform>"
#define TERRAIN_SCENE(sensor, normals)                                                                       \
    "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"      \
    sensor                                                                                                     \
    "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/>"              \
    "<rfilter type='box'/></film></sensor>"                                                                    \
    "<emitter type='directional'><vector name='direction' value='0.5,0.3,-1'/>"                                \
    "<rgb name='irradiance' value='3'/></emitter>"                                                             \
    "<shape type='shapegroup' id='g'><shape type='sdfgrid' id='terrain'>"                                     \
    "<string name='filename' value='sdf/terrain.vol'/><string name='normals' value='" normals "'/>"           \
    "<bsdf type='diffuse'><rgb name='reflectance' value='0.6,0.5,0.4'/></bsdf></shape></shape>"                \
    "<shape type='instance'><ref id='g'/><transform name='to_world'><scale x='4' y='4' z='1'/>"              \
    "<translate x='-2' y='-2'/></transform></shape></scene>"

enum { MOVE_OFFSET, MOVE_BUMP };

/* The tangent of the grid values (12 x 12 x 8, x fastest). */
static void make_tangent(int kind, uint32_t n, float *t)
{
    for (uint32_t k = 0; k < n; ++k) {
        uint32_t i = k % 12, j = (k / 12) % 12;
        double dx = ((double)i - 6.0) / 1.5, dy = ((double)j - 5.0) / 1.5;
        t[k] = kind == MOVE_OFFSET ? -1.0f : (float)(-exp(-(dx * dx + dy * dy)));
    }
}

/* Forward (seed 5) against FD (seed 9) for one motion over 4 x 4 blocks,
 * and backward against forward. */
static result sdf_check(const char *xml, int kind, uint32_t sppc, uint32_t fd_spp, float h)
{
    pn_scene *sc = check_load(xml);
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "terrain.grid", &idx), PN_OK);
    pn_param_info pi;
    pn_scene_param_info(sc, idx, &pi);
    assert_int_equal(pi.size, 12 * 12 * 8);
    float *p0 = malloc(sizeof(float) * pi.size), *t = malloc(sizeof(float) * pi.size);
    pn_scene_param_get(sc, idx, p0);
    make_tangent(kind, pi.size, t);
    char label[32];
    snprintf(label, sizeof label, "motion %d", kind);
    uint32_t size = pi.size;
    result out = check_tangents(sc, &idx, &p0, &t, &size, 1, check_options(sppc, 0, 0), fd_spp, h, 4, label);
    free(p0);
    free(t);
    pn_scene_destroy(sc);
    return out;
}

/* The continuous term is smooth here, so the bar is 0.04 (as for curves),
 * a few times the error the seed-to-seed noise predicts (PN_BOUNDARY_NOISE=1). */
#define ASSERT_CLOSE(r) assert_true((r).block_rmse < 0.04 && (r).sum_err < 0.05 && (r).adj_rel < 1e-3)

/* Smooth normals (Mitsuba's default), offset and bump: measured block
 * RMSE 0.0051 and 0.0034 (noise predicts 0.0049 and 0.0035); with the continuous term off (PN_BOUNDARY_OFF=c), 1.0. */
static void smooth_continuous(void **state)
{
    (void)state;
    static const char xml[] = TERRAIN_SCENE(PERSPECTIVE, "smooth");
    for (int kind = MOVE_OFFSET; kind <= MOVE_BUMP; ++kind) {
        result r = sdf_check(xml, kind, 16, 64, 0.01f);
        ASSERT_CLOSE(r);
    }
}

/* Analytic normals jump across voxel faces, so the shading has creases
 * along the curves where the surface crosses them (the perimeter curves of
 * the boundary term, not built yet): where the surface's motion moves them
 * in the image, finite differences hold their boundary integral (measured
 * under the offset in perspective: block RMSE 0.75, the FD itself noisy,
 * 0.28 seed to seed). Seen orthographically along z, with the surface
 * between two grid planes z = const, the creases are the surface's
 * crossings of the vertical planes x, y = const, whose images a motion
 * along z leaves in place: the bump (whose normals turn) checks the
 * analytic normals' derivative, measured 0.0130 (noise predicts 0.0150). */
static void analytic_continuous(void **state)
{
    (void)state;
    static const char xml[] = TERRAIN_SCENE(ORTHOGRAPHIC, "analytic");
    result r = sdf_check(xml, MOVE_BUMP, 16, 64, 0.01f);
    ASSERT_CLOSE(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(smooth_continuous),
        cmocka_unit_test(analytic_continuous),
    };
    return BOUNDARY_RUN(tests);
}
