/* Derivatives through refraction against finite differences: a rough
 * dielectric plate whose front is a height field in front of a textured
 * emitting backdrop (the magic-lens setup), an object moving behind it, a
 * rough dielectric sphere over a floor, and a smooth dielectric plate
 * (boundary_check.h gives the check). Each case states its bar, the
 * seed-to-seed noise that explains it (PN_BOUNDARY_NOISE=1 prints it) and
 * the figure with the term it tests switched off (PN_BOUNDARY_OFF). */
#define _POSIX_C_SOURCE 200809L
#include <unistd.h>

#include "boundary_check.h"

/* The plate's front: a GRID x GRID height field over [-1, 1]^2 at z = 0
 * (two bumps and a dip, slopes up to about 0.3), counter-clockwise seen
 * from +z, so the glass lies below it. */
enum { GRID = 12 };

static double height(double x, double y)
{
    return 0.08 * (exp(-((x - 0.35) * (x - 0.35) + (y - 0.2) * (y - 0.2)) / 0.12) +
                   0.8 * exp(-((x + 0.4) * (x + 0.4) + (y + 0.3) * (y + 0.3)) / 0.08) -
                   0.7 * exp(-((x + 0.1) * (x + 0.1) + (y - 0.5) * (y - 0.5)) / 0.1));
}

static char plate_obj[64], backdrop_exr[64];

/* check_blocks with every budget multiplied by PN_REFR_SPP_SCALE (default
 * 1): how the figures at larger budgets in the comments were measured. */
static result refr_check(const char *xml, const motion *m, int nm, uint32_t sppc, uint32_t sppp, uint32_t sppi,
                         uint32_t fd_spp, float h, uint32_t B)
{
    const char *e = getenv("PN_REFR_SPP_SCALE");
    uint32_t k = e ? (uint32_t)atoi(e) : 1u;
    if (k < 1u) k = 1u;
    return check_blocks(xml, m, nm, sppc * k, sppp * k, sppi * k, fd_spp * k, h, B);
}

static void write_plate(const char *path)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    for (int j = 0; j < GRID; ++j)
        for (int i = 0; i < GRID; ++i) {
            double x = -1.0 + 2.0 * i / (GRID - 1), y = -1.0 + 2.0 * j / (GRID - 1);
            fprintf(f, "v %.7f %.7f %.7f\n", x, y, height(x, y));
        }
    for (int j = 0; j + 1 < GRID; ++j)
        for (int i = 0; i + 1 < GRID; ++i) {
            int a = j * GRID + i + 1, b = a + 1, c = a + GRID + 1, d = a + GRID;
            fprintf(f, "f %d %d %d\nf %d %d %d\n", a, b, c, a, c, d);
        }
    fclose(f);
}

/* A smooth colour pattern (crossed sine waves, each channel its own, in
 * [0.1, 0.9]) so that a ray displaced in any direction changes colour; the
 * bilinear bitmap has no edges, so the backdrop adds no boundary term. */
static void write_backdrop(const char *path)
{
    enum { N = 128 };
    static float px[N * N * 3];
    const double pi2 = 6.283185307179586;
    for (int y = 0; y < N; ++y)
        for (int x = 0; x < N; ++x) {
            double u = (x + 0.5) / N, v = (y + 0.5) / N;
            float *p = px + 3 * (y * N + x);
            p[0] = (float)(0.5 + 0.4 * sin(pi2 * 8 * u) * cos(pi2 * 3 * v));
            p[1] = (float)(0.5 + 0.4 * sin(pi2 * 7 * v + 0.7));
            p[2] = (float)(0.5 + 0.4 * cos(pi2 * 5 * (u + v)));
        }
    assert_int_equal(pn_image_write(ctx_, path, N, N, 3, px), PN_OK);
}

static int group_setup(void **state)
{
    if (setup(state) != 0) return -1;
    snprintf(plate_obj, sizeof plate_obj, "/tmp/pn_refr_plate_%d.obj", (int)getpid());
    snprintf(backdrop_exr, sizeof backdrop_exr, "/tmp/pn_refr_backdrop_%d.exr", (int)getpid());
    write_plate(plate_obj);
    write_backdrop(backdrop_exr);
    return 0;
}

static int group_teardown(void **state)
{
    remove(plate_obj);
    remove(backdrop_exr);
    return teardown(state);
}

/* The plate scene: the camera 3 above the plate looking down -z (32 x 32,
 * box filter; the plate's outline lies outside the view), the height field
 * `front` with BSDF front_bsdf, the flat back 0.15 below it with back_bsdf
 * (facing -z), the 6 x 6 backdrop at z = -2.5 (radiance from the bitmap,
 * black otherwise; far behind the plate, so that a turning normal moves
 * the refracted ray a long way across it), and `extra` (more shapes). */
static void plate_scene(char *xml, size_t len, const char *integrator, const char *front_bsdf, const char *back_bsdf,
                        const char *extra)
{
    int n = snprintf(
        xml, len,
        "<scene version='3.0.0'>%s"
        "<sensor type='perspective'><float name='fov' value='30'/><transform name='to_world'>"
        "<lookat origin='0,0,3' target='0,0,0' up='0,1,0'/></transform>"
        "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/>"
        "<rfilter type='box'/></film></sensor>"
        "<shape type='obj' id='front'><string name='filename' value='%s'/>%s</shape>"
        "<shape type='rectangle' id='back'><boolean name='flip_normals' value='true'/>"
        "<transform name='to_world'><translate z='-0.15'/></transform>%s</shape>"
        "<shape type='rectangle' id='backdrop'><transform name='to_world'><scale value='3'/><translate z='-2.5'/>"
        "</transform><bsdf type='diffuse'><rgb name='reflectance' value='0'/></bsdf>"
        "<emitter type='area'><texture type='bitmap' name='radiance'><string name='filename' value='%s'/></texture>"
        "</emitter></shape>%s</scene>",
        integrator, plate_obj, front_bsdf, back_bsdf, backdrop_exr, extra);
    assert_true(n > 0 && (size_t)n < len);
}

#define ROUGH_GLASS(alpha)                                                                                   \
    "<bsdf type='roughdielectric'><string name='distribution' value='beckmann'/>"                            \
    "<float name='alpha' value='" alpha "'/><float name='int_ior' value='1.5'/></bsdf>"
#define SMOOTH_GLASS "<bsdf type='dielectric'><float name='int_ior' value='1.5'/></bsdf>"
#define PATH_TRACER(max_depth)                                                                               \
    "<integrator type='path'><integer name='max_depth' value='" max_depth "'/></integrator>"
#define PROJECTIVE(max_depth)                                                                                \
    "<integrator type='prb_projective'><integer name='max_depth' value='" max_depth "'/></integrator>"

/* The height field translating sideways, the front of a rough plate
 * (Beckmann alpha 0.1 front and back): the refracted backdrop shifts, all
 * of it the continuous term through two rough interfaces (no outline is in
 * view). Its samples carry the BSDF's change under the turning shading
 * normal, of order 1/alpha, a dipole about the lobe's centre that the
 * integrator's antithetic pairs (on by default, docs/derivatives.md) cancel
 * within each pair. With them, at this budget, measured 0.032 (0.032 at
 * seeds 6 / 10); seed to seed the forward estimate differs by 0.034 and FD
 * by 0.026, which predict 0.031. Without them (antithetic false) the
 * forward estimate is the noisy one: measured 0.084 (0.095 at seeds
 * 6 / 10), seed to seed 0.098 forward, predicting 0.072 (at 4 times the
 * budget 0.071 and 0.059 against 0.051; continuous term alone at 8192 spp
 * against three FD references at 4096 spp, 0.038: no bias beyond the
 * noise). The bar 0.12 holds either way (1.7 times the noise predicted
 * without pairs); with the continuous term off, 1.0. */
static void height_field_plate(void **state)
{
    (void)state;
    static char xml[4096];
    plate_scene(xml, sizeof xml, PATH_TRACER("4"), ROUGH_GLASS("0.1"), ROUGH_GLASS("0.1"), "");
    motion m = {"front.vertex_positions", {1.0f, 0.0f, 0.0f}};
    result r = refr_check(xml, &m, 1, 2048, 16, 16, 2048, 0.01f, 4);
    assert_true(r.block_rmse < 0.12 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

/* A diffuse sphere lit by a point light moving sideways between the rough
 * plate and the backdrop: its outline is seen only through the plate's two
 * rough interfaces (the indirect term, its sensor side a walk from the
 * plate's back through its front to the camera). Measured 0.063 (0.046 at
 * seeds 6 / 10); seed to seed the forward estimate differs by 0.043 and FD
 * by 0.042, which predict 0.042 (without the antithetic pairs 0.053, 0.047
 * at seeds 6 / 10, predicting 0.041), hence the bar 0.08; with the
 * indirect term off, 0.94. At four times every budget
 * (PN_REFR_SPP_SCALE=4) 0.0256 (0.0250 at seeds 6 / 10) where the noise
 * predicts 0.0252: the error falls with the noise. */
static void object_behind_plate(void **state)
{
    (void)state;
    static char xml[4096];
    plate_scene(xml, sizeof xml, PROJECTIVE("5"), ROUGH_GLASS("0.1"), ROUGH_GLASS("0.1"),
                "<shape type='sphere' id='ball'><point name='center' x='0.1' y='0' z='-0.9'/>"
                "<float name='radius' value='0.35'/><bsdf type='diffuse'><rgb name='reflectance' value='0.8,0.5,0.3'/>"
                "</bsdf></shape><emitter type='point'><point name='position' x='0.3' y='1.5' z='-0.6'/>"
                "<rgb name='intensity' value='3'/></emitter>");
    motion m = {"ball.center", {1.0f, 0.0f, 0.0f}};
    result r = refr_check(xml, &m, 1, 256, 16, 512, 2048, 0.005f, 4);
    assert_true(r.block_rmse < 0.08 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

/* A rough dielectric sphere (GGX alpha 0.1) translating over a diffuse
 * floor under a small area light: its outline seen directly (the primary
 * term, the foreground shaded through the sphere), its shadow on the floor
 * (the indirect term) and the light refracted and reflected by it (the
 * continuous term). max_depth 3 leaves out the caustic (floor, sphere,
 * sphere, light): at max_depth 5 its paths make both estimates noisy
 * beyond any budget here (seed to seed 1.85 forward at 1024 spp, 0.76 FD
 * at 2048). Needs the foreground's geometric normal bent toward the camera
 * at the contour (test_boundary_primary's sphere_outline_seen_obliquely):
 * with it flipped by the sign of a rounding-sized dot product, measured
 * 0.17 here. With it and the antithetic pairs (the default), 0.076 (0.118
 * at seeds 6 / 10); seed to seed the forward estimate differs by 0.119 and
 * FD by 0.051, which predict 0.091. Without the pairs, 0.113 (0.116 at
 * seeds 6 / 10), seed to seed 0.16 forward, predicting 0.117. The forward
 * noise is the continuous term's at the sphere's contour, where the
 * fixed-direction hit moves as 1/cos and the microfacet lobe changes
 * fastest: heavy-tailed, it fell only from 0.18 to 0.16 between 4096 and
 * 16384 spp (without pairs). The bar 0.15 is 1.3 times the noise predicted
 * without pairs; with the continuous term off, 0.38; the primary, 0.51; the
 * indirect, 0.49. */
static void rough_sphere_over_floor(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'>" PROJECTIVE("3") CAMERA("35", "0,-2.5,4") SMALL_LIGHT PLANE
        "<shape type='sphere' id='ball'><point name='center' x='0' y='0' z='0.6'/><float name='radius' value='0.45'/>"
        "<bsdf type='roughdielectric'><string name='distribution' value='ggx'/><float name='alpha' value='0.1'/>"
        "<float name='int_ior' value='1.5'/></bsdf></shape></scene>";
    motion m = {"ball.center", {1.0f, 0.0f, 0.0f}};
    result r = refr_check(xml, &m, 1, 16384, 256, 256, 4096, 0.02f, 4);
    assert_true(r.block_rmse < 0.15 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

/* The height field translating, the front of a smooth plate (dielectric
 * front and back): the continuous term through a chain of Dirac
 * refractions, whose directions turn with the moving normals (the backdrop
 * is smooth and there are no diffuse surfaces, so no caustics). Measured
 * 0.0175 (0.0175 at seeds 6 / 10); seed to seed the forward estimate
 * differs by 0.018 and FD by 0.014, which predict 0.017, hence the bar
 * 0.05; with the continuous term off, 1.0. An object behind such a plate
 * has no boundary term (README, limits): moving it, the derivative misses
 * its outline (0.94). */
static void smooth_plate(void **state)
{
    (void)state;
    static char xml[4096];
    plate_scene(xml, sizeof xml, PATH_TRACER("4"), SMOOTH_GLASS, SMOOTH_GLASS, "");
    motion m = {"front.vertex_positions", {1.0f, 0.0f, 0.0f}};
    result r = refr_check(xml, &m, 1, 256, 16, 16, 256, 0.01f, 4);
    assert_true(r.block_rmse < 0.05 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(height_field_plate),
        cmocka_unit_test(object_behind_plate),
        cmocka_unit_test(rough_sphere_over_floor),
        cmocka_unit_test(smooth_plate),
    };
    if (getenv("PN_TEST_FILTER")) cmocka_set_test_filter(getenv("PN_TEST_FILTER"));
    return cmocka_run_group_tests(tests, group_setup, group_teardown);
}
