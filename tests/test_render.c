/* End-to-end tests of the primal renderer against closed forms: furnace
 * tests, direct light from a point and from a small area light, agreement of
 * the BSDF-sampling, emitter-sampling and MIS estimators, and determinism
 * across thread counts. Scenes are XML strings through the public API. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "penumbra/penumbra.h"

#define PI 3.14159265358979323846

#include "context_fixture.h"

/* Loads xml (printf-formatted) and renders it; returns the image (malloc'd). */
static float *render_xml(uint32_t *w, uint32_t *h, uint32_t spp, const char *fmt, ...)
{
    char xml[8192];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(xml, sizeof xml, fmt, ap);
    va_end(ap);
    pn_scene *sc = NULL;
    pn_status st = pn_scene_load_string(ctx_, xml, NULL, NULL, 0, &sc);
    if (st != PN_OK) fprintf(stderr, "load failed: %s\n", pn_context_message(ctx_));
    assert_int_equal(st, PN_OK);
    pn_scene_info info;
    pn_scene_get_info(sc, &info);
    float *rgb = malloc(sizeof(float) * 3u * info.width * info.height);
    assert_non_null(rgb);
    pn_render_options ro;
    memset(&ro, 0, sizeof ro);
    ro.spp = spp;
    st = pn_render(ctx_, sc, &ro, rgb);
    if (st != PN_OK) fprintf(stderr, "render failed: %s\n", pn_context_message(ctx_));
    assert_int_equal(st, PN_OK);
    pn_render_stats rs;
    pn_context_render_stats(ctx_, &rs);
    assert_int_equal(rs.nonfinite, 0);
    *w = info.width;
    *h = info.height;
    pn_scene_destroy(sc);
    return rgb;
}

/* Camera at (0,0,4) looking at the origin; a unit sphere fills the centre. */
#define SPHERE_FURNACE                                                                          \
    "<scene version='3.0.0'>"                                                                   \
    "<integrator type='path'><integer name='max_depth' value='-1'/>"                            \
    "<integer name='rr_depth' value='100'/></integrator>"                                      \
    "<sensor type='perspective'><float name='fov' value='30'/>"                                 \
    "<transform name='to_world'><lookat origin='0,0,4' target='0,0,0' up='0,1,0'/></transform>" \
    "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/>" \
    "<rfilter type='box'/></film><sampler type='independent'><integer name='sample_count' value='16'/></sampler>" \
    "</sensor>"                                                                                 \
    "<emitter type='constant'><rgb name='radiance' value='1'/></emitter>"                       \
    "<shape type='sphere'>%s</shape></scene>"

/* Mean over the central 8x8 pixels (well inside the sphere's silhouette). */
static double centre_mean(const float *rgb, uint32_t w, uint32_t h, int channel)
{
    double s = 0.0;
    int n = 0;
    for (uint32_t y = h / 2 - 4; y < h / 2 + 4; ++y)
        for (uint32_t x = w / 2 - 4; x < w / 2 + 4; ++x, ++n) s += (double)rgb[3 * (y * w + x) + (uint32_t)channel];
    return s / n;
}

/* A diffuse sphere of albedo rho under a constant environment of radiance 1
 * reflects exactly rho (a convex object sees only the environment). The
 * estimate's noise at 16 spp x 64 pixels is below 0.3%; tolerance 1%. */
static void furnace_diffuse(void **state)
{
    (void)state;
    uint32_t w, h;
    float *img = render_xml(&w, &h, 64, SPHERE_FURNACE, "<bsdf type='diffuse'><rgb name='reflectance' value='0.2 0.5 0.8'/></bsdf>");
    assert_true(fabs(centre_mean(img, w, h, 0) - 0.2) < 0.01 * 0.2 + 1e-3);
    assert_true(fabs(centre_mean(img, w, h, 1) - 0.5) < 0.01 * 0.5);
    assert_true(fabs(centre_mean(img, w, h, 2) - 0.8) < 0.01 * 0.8);
    /* the corner pixel sees the environment only */
    assert_float_equal(img[0], 1.0f, 1e-6f);
    free(img);
}

/* A smooth dielectric sphere in a furnace: every path eventually escapes and
 * nothing is absorbed, so the image is 1 everywhere (Russian roulette is
 * unbiased; with rr_depth 100 it barely acts). Tolerance 1.5%. */
static void furnace_dielectric(void **state)
{
    (void)state;
    uint32_t w, h;
    float *img = render_xml(&w, &h, 64, SPHERE_FURNACE, "<bsdf type='dielectric'/>");
    double m = centre_mean(img, w, h, 1);
    assert_true(fabs(m - 1.0) < 0.015);
    free(img);
}

/* A thin dielectric shell in the furnace: reflection and straight transmission sum to one at every bounce and
 * radiance is not rescaled, so the image is 1 everywhere (tolerance 1.5%). With a transmittance T = 0.5, the
 * centre, seen at normal incidence (the rays stay on the axis; the central pixels are within 15 degrees, where R
 * barely changes), sees R + b^2 / (1 - R), b = (1 - R) T, with the slab's R = 2r / (1 + r), r = 0.0406 for bk7
 * in air: 0.3085 (tolerance 0.01: noise and the off-axis pixels). */
static void furnace_thindielectric(void **state)
{
    (void)state;
    uint32_t w, h;
    float *img = render_xml(&w, &h, 64, SPHERE_FURNACE, "<bsdf type='thindielectric'/>");
    assert_true(fabs(centre_mean(img, w, h, 1) - 1.0) < 0.015);
    free(img);
    img = render_xml(&w, &h, 64, SPHERE_FURNACE,
                     "<bsdf type='thindielectric'><rgb name='specular_transmittance' value='0.5'/></bsdf>");
    double m = centre_mean(img, w, h, 1);
    print_message("thin shell, transmittance 0.5: centre %.4f\n", m);
    assert_true(fabs(m - 0.3085) < 0.01);
    free(img);
}

/* Energy conservation of the rough conductor: with a Fresnel factor of 1
 * (material none) the reflected radiance of the convex sphere is the
 * directional albedo of single-scattering Smith GGX. At alpha 0.3 it is
 * 0.8774 at normal incidence and 0.8741 at 15 degrees (the largest angle in
 * the central pixels), by independent quadrature of D G / (4 cos_i cos_o)
 * cos_o over the hemisphere. Noise ~0.3%; tolerance 0.01. */
static void furnace_roughconductor(void **state)
{
    (void)state;
    uint32_t w, h;
    float *img = render_xml(&w, &h, 64, SPHERE_FURNACE,
                            "<bsdf type='roughconductor'><string name='distribution' value='ggx'/>"
                            "<float name='alpha' value='0.3'/></bsdf>");
    double m = centre_mean(img, w, h, 0);
    assert_true(fabs(m - 0.876) < 0.01);
    free(img);
}

/* A diffuse plane z = 0 seen from (0,0,H) straight down, lit by a point light
 * at (0,0,zl). Radiance at x: rho/pi * I cos(theta) / r^2. The camera sees
 * each pixel's footprint; we compare against the analytic value averaged
 * over a 4x4 grid inside each pixel. Direct lighting from a point light is
 * noise-free apart from pixel jitter, so the tolerance is 1% per pixel. */
static void point_light_plane(void **state)
{
    (void)state;
    const float rho = 0.7f, I = 5.0f, zl = 1.0f, H = 3.0f, fov = 40.0f;
    uint32_t w, h;
    float *img = render_xml(&w, &h, 256,
        "<scene version='3.0.0'><integrator type='direct'/>"
        "<sensor type='perspective'><float name='fov' value='%g'/>"
        "<transform name='to_world'><lookat origin='0,0,%g' target='0,0,0' up='0,1,0'/></transform>"
        "<film type='hdrfilm'><integer name='width' value='24'/><integer name='height' value='24'/><rfilter type='box'/></film></sensor>"
        "<emitter type='point'><point name='position' x='0' y='0' z='%g'/><rgb name='intensity' value='%g'/></emitter>"
        "<shape type='rectangle'><transform name='to_world'><scale value='10'/></transform>"
        "<bsdf type='diffuse'><rgb name='reflectance' value='%g'/></bsdf></shape></scene>",
        (double)fov, (double)H, (double)zl, (double)I, (double)rho);
    float t = tanf(0.5f * fov * 3.14159265f / 180.0f);
    double worst = 0.0;
    for (uint32_t py = 0; py < h; ++py)
        for (uint32_t px = 0; px < w; ++px) {
            double acc = 0.0;
            for (int sy = 0; sy < 4; ++sy)
                for (int sx = 0; sx < 4; ++sx) {
                    double fx = (px + (sx + 0.5) / 4.0) / w, fy = (py + (sy + 0.5) / 4.0) / h;
                    /* camera x is world -x (left), y is world y */
                    double X = (2.0 * fx - 1.0) * (double)t * (double)H, Y = -(2.0 * fy - 1.0) * (double)t * (double)H;
                    double r2 = X * X + Y * Y + (double)(zl * zl);
                    double c = (double)zl / sqrt(r2);
                    acc += (double)rho / PI * (double)I * c / r2;
                }
            acc /= 16.0;
            double got = (double)img[3 * (py * w + px)];
            double rel = fabs(got - acc) / acc;
            if (rel > worst) worst = rel;
        }
    assert_true(worst < 0.01);
    free(img);
}

/* Irradiance at the origin (normal +z) from a uniform polygon emitter of
 * radiance 1: E = 1/2 sum_i angle_i (n . unit(v_i x v_{i+1})) (Lambert's
 * polygon formula), vertices relative to the receiving point. */
static double polygon_irradiance(const double (*v)[3], int n)
{
    double E = 0.0;
    for (int i = 0; i < n; ++i) {
        const double *a = v[i], *b = v[(i + 1) % n];
        double la = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]), lb = sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
        double cosg = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (la * lb);
        double g = acos(cosg < -1 ? -1 : (cosg > 1 ? 1 : cosg));
        double cx = a[0] * b[1] - a[1] * b[0]; /* z of a x b */
        double cl = sqrt(pow(a[1] * b[2] - a[2] * b[1], 2) + pow(a[2] * b[0] - a[0] * b[2], 2) + cx * cx);
        E += g * cx / cl;
    }
    return fabs(0.5 * E);
}

/* A square light of half-side a at height zl above a diffuse plane, facing
 * down. The camera looks straight down at the point below the centre; the
 * central pixels cover a tiny footprint, so their value is rho/pi * E.
 * Run with the path integrator (max_depth 2: direct light, NEE + BSDF
 * sampling with MIS). Noise at 1024 spp x 16 pixels ~0.3%; tolerance 1.5%
 * (the footprint's variation is below 0.1%). */
static void area_light_plane(void **state)
{
    (void)state;
    const double rho = 0.5, a = 0.25, zl = 1.0, Le = 3.0;
    uint32_t w, h;
    float *img = render_xml(&w, &h, 1024,
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"
        "<sensor type='perspective'><float name='fov' value='2'/>"
        "<transform name='to_world'><lookat origin='0,0.001,0.5' target='0,0,0' up='0,1,0'/></transform>"
        "<film type='hdrfilm'><integer name='width' value='8'/><integer name='height' value='8'/><rfilter type='box'/></film></sensor>"
        "<shape type='rectangle'><transform name='to_world'><scale value='%g'/><rotate x='1' angle='180'/>"
        "<translate z='%g'/></transform>"
        "<emitter type='area'><rgb name='radiance' value='%g'/></emitter></shape>"
        "<shape type='rectangle'><transform name='to_world'><scale value='10'/></transform>"
        "<bsdf type='diffuse'><rgb name='reflectance' value='%g'/></bsdf></shape></scene>",
        a, zl, Le, rho);
    double v[4][3] = {{-a, -a, zl}, {a, -a, zl}, {a, a, zl}, {-a, a, zl}};
    double expect = rho / PI * Le * polygon_irradiance((const double(*)[3])v, 4);
    double m = centre_mean(img, w, h, 0);
    assert_true(fabs(m - expect) / expect < 0.015);
    free(img);
}

#define MIS_SCENE                                                                                \
    "<scene version='3.0.0'><integrator type='direct'><integer name='emitter_samples' value='%d'/>" \
    "<integer name='bsdf_samples' value='%d'/></integrator>"                                    \
    "<sensor type='perspective'><float name='fov' value='50'/>"                                 \
    "<transform name='to_world'><lookat origin='0,-2,1.5' target='0,0,0' up='0,0,1'/></transform>" \
    "<film type='hdrfilm'><integer name='width' value='16'/><integer name='height' value='16'/><rfilter type='box'/></film></sensor>" \
    "<shape type='sphere'><point name='center' x='0.3' y='0.5' z='1.2'/><float name='radius' value='0.3'/>" \
    "<emitter type='area'><rgb name='radiance' value='4'/></emitter></shape>"                  \
    "<shape type='rectangle'><transform name='to_world'><scale value='3'/></transform>"        \
    "<bsdf type='roughconductor'><string name='distribution' value='ggx'/><float name='alpha' value='0.2'/></bsdf></shape></scene>"

static double image_mean(const float *img, uint32_t w, uint32_t h)
{
    double s = 0.0;
    for (size_t i = 0; i < (size_t)w * h * 3u; ++i) s += (double)img[i];
    return s / (double)(w * h * 3u);
}

/* Emitter sampling only, BSDF sampling only and MIS estimate the same
 * integral (a glossy plane lit by a spherical light; the shadow rays toward
 * the light at grazing angles are what this caught once). The image means
 * must agree within 2.5%: the relative standard error of the BSDF-sampling
 * estimate at 2048 spp is about 0.75% (measured over seeds), the others'
 * smaller. */
static void estimators_agree(void **state)
{
    (void)state;
    uint32_t w, h;
    float *nee = render_xml(&w, &h, 2048, MIS_SCENE, 1, 0);
    float *bsdf = render_xml(&w, &h, 2048, MIS_SCENE, 0, 1);
    float *mis = render_xml(&w, &h, 2048, MIS_SCENE, 1, 1);
    double a = image_mean(nee, w, h), b = image_mean(bsdf, w, h), c = image_mean(mis, w, h);
    assert_true(a > 0.01);
    assert_true(fabs(a - c) / c < 0.025);
    assert_true(fabs(b - c) / c < 0.025);
    free(nee);
    free(bsdf);
    free(mis);
}

/* The same seed gives bit-identical images with 1 and 2 threads; another
 * seed gives a different image. */
static void determinism(void **state)
{
    (void)state;
    pn_context *c1 = NULL;
    assert_int_equal(pn_context_create(1, &c1), PN_OK);
    char xml[4096];
    snprintf(xml, sizeof xml, MIS_SCENE, 1, 1);
    pn_scene *s1 = NULL, *s2 = NULL;
    assert_int_equal(pn_scene_load_string(c1, xml, NULL, NULL, 0, &s1), PN_OK);
    assert_int_equal(pn_scene_load_string(ctx_, xml, NULL, NULL, 0, &s2), PN_OK);
    size_t n = 16 * 16 * 3;
    float *a = malloc(n * sizeof(float)), *b = malloc(n * sizeof(float)), *c = malloc(n * sizeof(float));
    pn_render_options ro;
    memset(&ro, 0, sizeof ro);
    ro.spp = 8;
    ro.has_seed = 1;
    ro.seed = 7;
    assert_int_equal(pn_render(c1, s1, &ro, a), PN_OK);
    assert_int_equal(pn_render(ctx_, s2, &ro, b), PN_OK);
    assert_memory_equal(a, b, n * sizeof(float));
    ro.seed = 8;
    assert_int_equal(pn_render(ctx_, s2, &ro, c), PN_OK);
    assert_memory_not_equal(a, c, n * sizeof(float));
    free(a);
    free(b);
    free(c);
    pn_scene_destroy(s1);
    pn_scene_destroy(s2);
    pn_context_destroy(c1);
}

/* Several sensors: pn_scene_set_sensor(1) renders what the scene holding only that sensor renders, bit for bit,
 * at its own film size; back to 0 likewise; an index beyond them is an error. */
#define TWO_SENSOR_BODY                                                                                          \
    "<emitter type='constant'/><shape type='sphere'><bsdf type='diffuse'/></shape>"
#define SENSOR_A                                                                                                 \
    "<sensor type='perspective'><transform name='to_world'><lookat origin='0,0,4' target='0,0,0' up='0,1,0'/>"   \
    "</transform><film type='hdrfilm'><integer name='width' value='12'/><integer name='height' value='8'/></film>" \
    "</sensor>"
#define SENSOR_B                                                                                                 \
    "<sensor type='perspective'><float name='fov' value='50'/><transform name='to_world'>"                      \
    "<lookat origin='3,1,2' target='0,0,0' up='0,1,0'/></transform><film type='hdrfilm'>"                       \
    "<integer name='width' value='10'/><integer name='height' value='6'/></film></sensor>"
static void several_sensors(void **state)
{
    (void)state;
    pn_scene *both = NULL, *only_b = NULL, *only_a = NULL;
    assert_int_equal(pn_scene_load_string(ctx_, "<scene version='3.0.0'>" SENSOR_A SENSOR_B TWO_SENSOR_BODY "</scene>",
                                          NULL, NULL, 0, &both), PN_OK);
    assert_int_equal(pn_scene_load_string(ctx_, "<scene version='3.0.0'>" SENSOR_B TWO_SENSOR_BODY "</scene>", NULL,
                                          NULL, 0, &only_b), PN_OK);
    assert_int_equal(pn_scene_load_string(ctx_, "<scene version='3.0.0'>" SENSOR_A TWO_SENSOR_BODY "</scene>", NULL,
                                          NULL, 0, &only_a), PN_OK);
    pn_scene_info in;
    pn_scene_get_info(both, &in);
    assert_int_equal(in.sensor_count, 2);
    assert_int_equal(in.sensor, 0);
    assert_int_equal(in.width, 12);
    pn_render_options ro;
    memset(&ro, 0, sizeof ro);
    ro.spp = 4;
    float a[12 * 8 * 3], b[12 * 8 * 3], ref[12 * 8 * 3];
    assert_int_equal(pn_scene_set_sensor(ctx_, both, 1), PN_OK);
    pn_scene_get_info(both, &in);
    assert_true(in.sensor == 1 && in.width == 10 && in.height == 6);
    assert_int_equal(pn_render(ctx_, both, &ro, b), PN_OK);
    assert_int_equal(pn_render(ctx_, only_b, &ro, ref), PN_OK);
    assert_memory_equal(b, ref, 10 * 6 * 3 * sizeof(float));
    assert_int_equal(pn_scene_set_sensor(ctx_, both, 0), PN_OK);
    assert_int_equal(pn_render(ctx_, both, &ro, a), PN_OK);
    assert_int_equal(pn_render(ctx_, only_a, &ro, ref), PN_OK);
    assert_memory_equal(a, ref, sizeof a);
    assert_int_equal(pn_scene_set_sensor(ctx_, both, 2), PN_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(pn_context_message(ctx_), "has 2"));
    /* a scene without a sensor has the default one */
    pn_scene_get_info(only_a, &in);
    assert_int_equal(in.sensor_count, 1);
    assert_int_equal(pn_scene_set_sensor(ctx_, only_a, 1), PN_ERROR_INVALID_ARGUMENT);
    pn_scene_destroy(both);
    pn_scene_destroy(only_a);
    pn_scene_destroy(only_b);
}

/* Rendering arguments are checked. */
static void bad_arguments(void **state)
{
    (void)state;
    float px[3];
    assert_int_equal(pn_render(ctx_, NULL, NULL, px), PN_ERROR_INVALID_ARGUMENT);
    assert_true(strlen(pn_context_message(ctx_)) > 0);
    pn_scene *s = NULL;
    assert_int_equal(pn_scene_load_builtin(ctx_, "nope", &s), PN_ERROR_INVALID_ARGUMENT);
    assert_null(s);
    assert_non_null(strstr(pn_context_message(ctx_), "nope"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(furnace_diffuse),   cmocka_unit_test(furnace_dielectric),
        cmocka_unit_test(furnace_roughconductor), cmocka_unit_test(point_light_plane),
        cmocka_unit_test(area_light_plane),  cmocka_unit_test(estimators_agree),
        cmocka_unit_test(determinism),       cmocka_unit_test(bad_arguments),
        cmocka_unit_test(several_sensors),
        cmocka_unit_test(furnace_thindielectric),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
