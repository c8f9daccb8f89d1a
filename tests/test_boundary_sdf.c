/* The primary boundary term of SDF grids (shapes/sdf_boundary.c) against
 * central finite differences of the primal renderer (boundary_check.h's
 * metrics), with respect to the grid values (ID.grid) under a uniform
 * offset (the surface moves along its normal by the offset over the
 * gradient's length) and a bump of the values around one point, in front
 * of a constant background (diffuse 0.2 against radiance 1: Delta L = -0.8
 * at the silhouettes), 32 x 32 pixels. Its two parts are checked apart and
 * together (the paper's Fig. 17):
 *   - interior contours alone: a grid that is one trilinear function
 *     everywhere (tests/data/sdf/saddle.vol, no crease inside the grid), a
 *     hyperbolic cylinder seen close to its contour, whose ends (the grid's
 *     outer faces) lie outside the view;
 *   - perimeter creases alone: a grid affine in every voxel
 *     (octahedron.vol), whose surface is flat inside each voxel, so that
 *     every silhouette is a crease on a voxel face;
 *   - both: a torus's distance on a 20^3 grid (torus.vol), smooth normals. */
#define _POSIX_C_SOURCE 200809L
#include "boundary_check.h"

#define SDF_SCENE(sensor, file, normals, transform)                                                          \
    "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"      \
    sensor "<emitter type='constant'><rgb name='radiance' value='1'/></emitter>"                              \
    "<shape type='sdfgrid' id='sdf'><string name='filename' value='sdf/" file "'/>"                          \
    "<string name='normals' value='" normals "'/><transform name='to_world'>" transform "</transform>"        \
    "<bsdf type='diffuse'><rgb name='reflectance' value='0.2'/></bsdf></shape></scene>"

#define CENTRED "<translate x='-0.5' y='-0.5' z='-0.5'/><scale value='2'/>"

/* The saddle f = 0.14 - x y (x, y in [-1, 1], z in [-0.3, 0.3]), seen from
 * object point (1.25, 0, 0.58) toward its contour at
 * (0.625, 0.224) (off the grid's lines x, y = i / 5; the view's axis aside
 * of it so that the contour crosses the middle of its pixels, 0.5 pixel
 * from their boundary, more than the finite differences move it) through a 10 degree view: the grid's
 * outer faces, where the surface ends, are 12 degrees and more off the
 * view's axis (its half-width is 5 degrees). */
#define SADDLE_CAMERA                                                                                        \
    "<sensor type='perspective'><float name='fov' value='10'/>"                                               \
    "<transform name='to_world'><lookat origin='1.5,-1,0.05' target='0.2608,-0.552,0' up='0,0,1'/></transform>"   \
    "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/>"             \
    "<rfilter type='box'/></film></sensor>"
#define SADDLE_PLACE "<scale x='2' y='2' z='0.6'/><translate x='-1' y='-1' z='-0.3'/>"

enum { MOVE_OFFSET, MOVE_BUMP };

/* The tangent of the grid values p (n of them): -1 everywhere (the surface
 * grows), or a bump -exp(-|x - x0|^2 / 0.09) around object point x0 =
 * (0.55, 0.6, 0.55) over a grid of res points. */
static void make_tangent(int kind, const uint32_t res[3], uint32_t n, float *t)
{
    for (uint32_t k = 0; k < n; ++k) {
        uint32_t i = k % res[0], j = (k / res[0]) % res[1], l = k / (res[0] * res[1]);
        double x = (double)i / (res[0] - 1) - 0.55, y = (double)j / (res[1] - 1) - 0.6,
               z = (double)l / (res[2] - 1) - 0.55;
        t[k] = kind == MOVE_OFFSET ? -1.0f : (float)(-exp(-(x * x + y * y + z * z) / 0.09));
    }
}

/* Forward (seed 5) against FD (seed 9) for one motion over B x B blocks,
 * and backward against forward. */
static result sdf_check(const char *xml, int kind, const uint32_t res[3], uint32_t sppc, uint32_t sppp,
                        uint32_t fd_spp, float h, uint32_t B)
{
    pn_scene *sc = check_load(xml);
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "sdf.grid", &idx), PN_OK);
    pn_param_info pi;
    pn_scene_param_info(sc, idx, &pi);
    assert_int_equal(pi.size, res[0] * res[1] * res[2]);
    float *p0 = malloc(sizeof(float) * pi.size), *t = malloc(sizeof(float) * pi.size);
    pn_scene_param_get(sc, idx, p0);
    make_tangent(kind, res, pi.size, t);
    char label[32];
    snprintf(label, sizeof label, "motion %d", kind);
    uint32_t size = pi.size;
    result out = check_tangents(sc, &idx, &p0, &t, &size, 1, check_options(sppc, sppp, 0), fd_spp, h, B, label);
    free(p0);
    free(t);
    pn_scene_destroy(sc);
    return out;
}

/* Interior contours alone (the saddle), offset: measured block RMSE 0.036
 * where the seed-to-seed noise predicts 0.048 (PN_BOUNDARY_NOISE=1); with
 * the primary term off (PN_BOUNDARY_OFF=p), 1.0. The contour moves a pixel
 * for an offset of 0.002 here: h is 0.0003. */
static void interior_contours(void **state)
{
    (void)state;
    static const char xml[] = SDF_SCENE(SADDLE_CAMERA, "saddle.vol", "smooth", SADDLE_PLACE);
    static const uint32_t res[3] = {6, 6, 3};
    result r = sdf_check(xml, MOVE_OFFSET, res, 32, 512, 2048, 0.0003f, 4);
    ASSERT_AGREES(r);
}

/* Perimeter creases alone (the octahedron), the bump: measured 0.041
 * (noise 0.039; the offset measured 0.031 against 0.029); with the primary
 * term off, 1.0. */
static void perimeter_creases(void **state)
{
    (void)state;
    static const char xml[] = SDF_SCENE(CAMERA("40", "0.7,1.1,3.6"), "octahedron.vol", "analytic", CENTRED);
    static const uint32_t res[3] = {5, 5, 5};
    result r = sdf_check(xml, MOVE_BUMP, res, 0, 256, 2048, 0.005f, 4);
    ASSERT_AGREES(r);
}

/* The perimeter creases through an orthographic and a thin-lens sensor
 * (the octahedron, offset): measured 0.031 and 0.040 (noise 0.037 and
 * 0.039); with the primary term off, 1.0. */
#define ORTHO_CAMERA                                                                                         \
    "<sensor type='orthographic'><transform name='to_world'><scale x='1.3' y='1.3'/>"                        \
    "<lookat origin='0.7,1.1,3.6' target='0,0,0' up='0,1,0'/></transform>"                                    \
    "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/>"             \
    "<rfilter type='box'/></film></sensor>"
#define LENS_CAMERA                                                                                          \
    "<sensor type='thinlens'><float name='fov' value='40'/><float name='aperture_radius' value='0.15'/>"     \
    "<float name='focus_distance' value='3'/>"                                                                \
    "<transform name='to_world'><lookat origin='0.7,1.1,3.6' target='0,0,0' up='0,1,0'/></transform>"       \
    "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/>"             \
    "<rfilter type='box'/></film></sensor>"

static void other_sensors(void **state)
{
    (void)state;
    static const char ortho[] = SDF_SCENE(ORTHO_CAMERA, "octahedron.vol", "analytic", CENTRED);
    static const char lens[] = SDF_SCENE(LENS_CAMERA, "octahedron.vol", "analytic", CENTRED);
    static const uint32_t res[3] = {5, 5, 5};
    result r = sdf_check(ortho, MOVE_OFFSET, res, 0, 256, 2048, 0.005f, 4);
    ASSERT_AGREES(r);
    r = sdf_check(lens, MOVE_OFFSET, res, 0, 256, 2048, 0.005f, 4);
    ASSERT_AGREES(r);
}

/* Both (the torus), offset and bump, the continuous term on as well:
 * measured 0.057 and 0.070 (noise 0.056 and 0.072). */
static void torus_both_parts(void **state)
{
    (void)state;
    static const char xml[] = SDF_SCENE(CAMERA("40", "0.3,1.6,3.4"), "torus.vol", "smooth", CENTRED);
    static const uint32_t res[3] = {20, 20, 20};
    result r = sdf_check(xml, MOVE_OFFSET, res, 32, 256, 2048, 0.002f, 4);
    ASSERT_AGREES(r);
    r = sdf_check(xml, MOVE_BUMP, res, 32, 256, 2048, 0.002f, 4);
    ASSERT_AGREES(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(interior_contours),
        cmocka_unit_test(perimeter_creases),
        cmocka_unit_test(other_sensors),
        cmocka_unit_test(torus_both_parts),
    };
    return BOUNDARY_RUN(tests);
}
