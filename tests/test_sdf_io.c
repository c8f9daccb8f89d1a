/* SDF grid files (io/vol_file.c) and the sdfgrid, shapegroup and instance
 * plugins through the scene loader: Mitsuba's .vol format, the parameter
 * `ID.grid` in Mitsuba's order (x fastest), to_world composed with an
 * instance's, every malformed file and scene refused with a message that
 * names the file (and the scene's line), and the refusal of derivative
 * renders whose indirect term would have to cover an SDF's silhouettes. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "penumbra/penumbra.h"

#include "context_fixture.h"
#include "temp_dir.h"

static int setup_all(void **state)
{
    if (temp_dir_create("pn_sdf_io") != 0) return -1;
    return setup(state);
}

static int teardown_all(void **state)
{
    if (temp_dir_remove() != 0) return -1;
    return teardown(state);
}

static void put_i32(unsigned char *p, int32_t v)
{
    uint32_t u = (uint32_t)v;
    for (int k = 0; k < 4; ++k) p[k] = (unsigned char)(u >> (8 * k));
}

static void put_f32(unsigned char *p, float v)
{
    uint32_t u;
    memcpy(&u, &v, sizeof u);
    for (int k = 0; k < 4; ++k) p[k] = (unsigned char)(u >> (8 * k));
}

/* Writes dir_/name: a VOL header (version, encoding, size, channels) and
 * `count` values f(i) (count may differ from the header's, to test). */
static void write_vol(const char *name, int version, int enc, const int res[3], int channels, size_t count,
                      float (*f)(size_t))
{
    size_t n = 48 + 4 * count;
    unsigned char *b = calloc(n, 1);
    memcpy(b, "VOL", 3);
    b[3] = (unsigned char)version;
    put_i32(b + 4, enc);
    for (int a = 0; a < 3; ++a) put_i32(b + 8 + 4 * a, res[a]);
    put_i32(b + 20, channels);
    for (int a = 0; a < 6; ++a) put_f32(b + 24 + 4 * a, a < 3 ? 0.0f : 1.0f);
    for (size_t k = 0; k < count; ++k) put_f32(b + 48 + 4 * k, f(k));
    char path[128];
    snprintf(path, sizeof path, "%s/%s", dir_, name);
    FILE *fp = fopen(path, "wb");
    assert_non_null(fp);
    assert_int_equal(fwrite(b, 1, n, fp), n);
    fclose(fp);
    free(b);
}

/* A plane z = 0.5 tilted by x, as values: index k -> its (i, j, l) on a 3 x 4 x 5 grid. */
static float plane(size_t k)
{
    size_t i = k % 3, j = (k / 3) % 4, l = k / 12;
    return (float)l / 4.0f - 0.5f + 0.1f * (float)i + 0.001f * (float)j;
}

static float nan_at_7(size_t k) { return k == 7 ? NAN : plane(k); }

static pn_status load(const char *body, pn_scene **out)
{
    char xml[4096];
    snprintf(xml, sizeof xml, "<scene version='3.0.0'>%s</scene>", body);
    pn_scene *sc = NULL;
    pn_status st = pn_scene_load_string(ctx_, xml, dir_, NULL, 0, &sc);
    if (out) *out = sc;
    else if (sc) pn_scene_destroy(sc);
    return st;
}

/* A grid loads; ID.grid holds its values in the file's order (x fastest);
 * a scene with the grid renders and its primal sees it. */
static void grid_parameter(void **state)
{
    (void)state;
    const int res[3] = {3, 4, 5};
    write_vol("plane.vol", 3, 1, res, 1, 60, plane);
    pn_scene *sc = NULL;
    assert_int_equal(load("<shape type='sdfgrid' id='s'><string name='filename' value='plane.vol'/>"
                          "<string name='normals' value='analytic'/></shape>",
                          &sc),
                     PN_OK);
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "s.grid", &idx), PN_OK);
    pn_param_info pi;
    pn_scene_param_info(sc, idx, &pi);
    assert_int_equal(pi.size, 60);
    float v[60];
    assert_int_equal(pn_scene_param_get(sc, idx, v), PN_OK);
    for (size_t k = 0; k < 60; ++k) assert_float_equal(v[k], plane(k), 0.0f);
    assert_int_equal(pn_scene_commit(ctx_, sc), PN_OK);
    /* a grid moved past its own extent commits (every voxel empty: nothing to hit) */
    for (size_t k = 0; k < 60; ++k) v[k] += 10.0f;
    assert_int_equal(pn_scene_param_set(sc, idx, v), PN_OK);
    assert_int_equal(pn_scene_commit(ctx_, sc), PN_OK);
    pn_scene_destroy(sc);
}

/* A unit sphere grid seen from the camera: the image's lit fraction follows
 * the grid's placement through a shapegroup and an instance (to_world of
 * the instance after the shape's own), and the group's shape keeps its id. */
#define CAMERA_AND_LIGHT                                                                                        \
    "<integrator type='path'><integer name='max_depth' value='2'/></integrator>"                               \
    "<sensor type='orthographic'><transform name='to_world'><scale x='2' y='2'/>"                              \
    "<lookat origin='0,0,5' target='0,0,0' up='0,1,0'/></transform>"                                          \
    "<sampler type='independent'><integer name='sample_count' value='4'/></sampler>"                           \
    "<film type='hdrfilm'><integer name='width' value='40'/><integer name='height' value='40'/>"              \
    "<rfilter type='box'/></film></sensor><emitter type='constant'><rgb name='radiance' value='1'/></emitter>"

static float ball(size_t k)
{
    size_t i = k % 9, j = (k / 9) % 9, l = k / 81;
    double x = (double)i / 8.0 - 0.5, y = (double)j / 8.0 - 0.5, z = (double)l / 8.0 - 0.5;
    return (float)(sqrt(x * x + y * y + z * z) - 0.5);
}

/* The share of pixels darker than the background (diffuse 0.5 under radiance 1). */
static double covered(pn_scene *sc)
{
    pn_scene_info info;
    pn_scene_get_info(sc, &info);
    size_t n = (size_t)info.width * info.height;
    float *img = malloc(3 * n * sizeof(float));
    assert_int_equal(pn_render(ctx_, sc, NULL, img), PN_OK);
    size_t c = 0;
    for (size_t k = 0; k < n; ++k) c += img[3 * k] < 0.9f;
    free(img);
    return (double)c / (double)n;
}

static void instance_places_group(void **state)
{
    (void)state;
    const int res[3] = {9, 9, 9};
    write_vol("ball.vol", 3, 1, res, 1, 729, ball);
    /* the ball of radius 0.5 around (0.5, 0.5, 0.5), moved to the origin and scaled by 2 (radius 1): it
       covers pi / 16 of the 4 x 4 view */
    pn_scene *sc = NULL;
    assert_int_equal(load(CAMERA_AND_LIGHT
                          "<shape type='shapegroup' id='g'><shape type='sdfgrid' id='ball'>"
                          "<string name='filename' value='ball.vol'/><transform name='to_world'>"
                          "<translate x='-0.5' y='-0.5' z='-0.5'/></transform></shape></shape>"
                          "<shape type='instance' id='i'><ref id='g'/><transform name='to_world'><scale value='2'/>"
                          "</transform></shape>",
                          &sc),
                     PN_OK);
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "ball.grid", &idx), PN_OK);
    double c = covered(sc);
    fprintf(stderr, "  covered %.4f (a disk of radius 1 in the 4 x 4 view: %.4f)\n", c, 3.14159265 / 16.0);
    assert_true(fabs(c - 3.14159265 / 16.0) < 0.02);
    pn_scene_destroy(sc);
    /* without the instance, the group's shape is not in the scene */
    assert_int_equal(load(CAMERA_AND_LIGHT "<shape type='shapegroup' id='g'><shape type='sdfgrid' id='ball'>"
                                           "<string name='filename' value='ball.vol'/></shape></shape>",
                          &sc),
                     PN_OK);
    assert_int_equal(pn_scene_param_find(sc, "ball.grid", &idx), PN_ERROR_INVALID_ARGUMENT);
    assert_true(covered(sc) == 0.0);
    pn_scene_destroy(sc);
}

/* Each bad file or scene: the status and a message naming what is wrong. */
static void bad_input(void **state)
{
    (void)state;
    const int res[3] = {3, 4, 5}, small[3] = {3, 1, 5};
    write_vol("v2.vol", 2, 1, res, 1, 60, plane);
    write_vol("enc.vol", 3, 2, res, 1, 60, plane);
    write_vol("rgb.vol", 3, 1, res, 3, 180, plane);
    write_vol("short.vol", 3, 1, res, 1, 59, plane);
    write_vol("long.vol", 3, 1, res, 1, 61, plane);
    write_vol("flat.vol", 3, 1, small, 1, 15, plane);
    write_vol("nan.vol", 3, 1, res, 1, 60, nan_at_7);
    write_vol("ok.vol", 3, 1, res, 1, 60, plane);
    char path[128];
    snprintf(path, sizeof path, "%s/text.vol", dir_);
    FILE *fp = fopen(path, "wb");
    fputs("not a volume\n", fp);
    fclose(fp);
    static const struct {
        const char *body, *expect;
        pn_status st;
    } cases[] = {
        {"<shape type='sdfgrid'><string name='filename' value='v2.vol'/></shape>", "v2.vol: volume file version 2",
         PN_ERROR_PARSE},
        {"<shape type='sdfgrid'><string name='filename' value='enc.vol'/></shape>", "enc.vol: volume encoding 2",
         PN_ERROR_PARSE},
        {"<shape type='sdfgrid'><string name='filename' value='rgb.vol'/></shape>", "rgb.vol: an SDF grid has 1 channel",
         PN_ERROR_PARSE},
        {"<shape type='sdfgrid'><string name='filename' value='short.vol'/></shape>",
         "short.vol: 236 bytes of values, the header's 3 x 4 x 5 grid needs 240", PN_ERROR_PARSE},
        {"<shape type='sdfgrid'><string name='filename' value='long.vol'/></shape>", "long.vol: 244 bytes",
         PN_ERROR_PARSE},
        {"<shape type='sdfgrid'><string name='filename' value='flat.vol'/></shape>", "flat.vol: grid size 3 x 1 x 5",
         PN_ERROR_PARSE},
        {"<shape type='sdfgrid'><string name='filename' value='nan.vol'/></shape>", "nan.vol: grid value 7 is not finite",
         PN_ERROR_PARSE},
        {"<shape type='sdfgrid'><string name='filename' value='text.vol'/></shape>", "text.vol: not a volume file",
         PN_ERROR_PARSE},
        {"<shape type='sdfgrid'><string name='filename' value='missing.vol'/></shape>", "missing.vol", PN_ERROR_IO},
        {"<shape type='sdfgrid'/>", "filename", PN_ERROR_SCENE},
        {"<shape type='sdfgrid'><string name='filename' value='ok.vol'/><string name='normals' value='flat'/></shape>",
         "sdfgrid normals 'flat'", PN_ERROR_SCENE},
        {"<shape type='sdfgrid'><string name='filename' value='ok.vol'/><transform name='to_world'>"
         "<scale x='0'/></transform></shape>",
         "singular", PN_ERROR_SCENE},
        {"<shape type='shapegroup'><shape type='sdfgrid'><string name='filename' value='ok.vol'/></shape></shape>",
         "a shapegroup needs an id", PN_ERROR_SCENE},
        {"<shape type='shapegroup' id='g'><bsdf type='diffuse'/></shape><shape type='instance'><ref id='g'/></shape>",
         "a shapegroup holds shapes only", PN_ERROR_SCENE},
        {"<shape type='instance'/>", "an instance needs a <ref", PN_ERROR_SCENE},
        {"<bsdf type='diffuse' id='b'/><shape type='instance'><ref id='b'/></shape>",
         "an instance references a shapegroup", PN_ERROR_SCENE},
        {"<shape type='shapegroup' id='g'><shape type='sdfgrid'><string name='filename' value='ok.vol'/></shape>"
         "</shape><shape type='instance'><ref id='g'/></shape><shape type='instance'><ref id='g'/></shape>",
         "instanced a second time", PN_ERROR_UNSUPPORTED},
        {"<shape type='shapegroup' id='g'><shape type='sdfgrid'><string name='filename' value='ok.vol'/></shape>"
         "</shape><shape type='instance'><ref id='g'/><float name='x' value='1'/></shape>",
         "an instance takes one <ref>", PN_ERROR_SCENE},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        pn_status st = load(cases[i].body, NULL);
        const char *msg = pn_context_message(ctx_);
        if (st != cases[i].st || !strstr(msg, cases[i].expect)) fprintf(stderr, "case %zu: %d %s\n", i, (int)st, msg);
        assert_int_equal(st, cases[i].st);
        assert_non_null(strstr(msg, cases[i].expect));
    }
}

/* A derivative render whose indirect boundary term has samples fails,
 * naming the shape, rather than return a derivative without the SDF's
 * silhouettes seen after a bounce. The continuous and primary terms
 * render. */
#define REFUSAL_SCENE(sensor)                                                                                \
    "<integrator type='path'><integer name='max_depth' value='3'/></integrator>"                             \
    "<sensor type='" sensor "'><transform name='to_world'><lookat origin='0,0,4' target='0,0,0' "            \
    "up='0,1,0'/></transform><film type='hdrfilm'><integer name='width' value='8'/>"                         \
    "<integer name='height' value='8'/></film></sensor>"                                                      \
    "<emitter type='constant'/><shape type='sdfgrid' id='ball'>"                                              \
    "<string name='filename' value='ball.vol'/></shape>"

static void boundary_terms_refused(void **state)
{
    (void)state;
    const int res[3] = {9, 9, 9};
    write_vol("ball.vol", 3, 1, res, 1, 729, ball);
    pn_scene *sc = NULL;
    assert_int_equal(load(REFUSAL_SCENE("perspective"), &sc), PN_OK);
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "ball.grid", &idx), PN_OK);
    float t[729], img[8 * 8 * 3];
    for (int k = 0; k < 729; ++k) t[k] = 1.0f;
    pn_derivative_options o;
    memset(&o, 0, sizeof o);
    o.sppc = 1;
    o.sppp = 1;
    o.sppi = 1;
    assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_ERROR_UNSUPPORTED);
    assert_non_null(strstr(pn_context_message(ctx_), "'ball'"));
    assert_non_null(strstr(pn_context_message(ctx_), "sdfgrid"));
    float **g = calloc(pn_scene_param_count(sc), sizeof(float *));
    g[idx] = calloc(729, sizeof(float));
    assert_int_equal(pn_render_backward(ctx_, sc, img, &o, g), PN_ERROR_UNSUPPORTED);
    o.sppi = PN_SPP_OFF;
    assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
    pn_render_stats rs;
    pn_context_render_stats(ctx_, &rs);
    assert_true((rs.boundary_gaps & PN_GAP_SDF_BOUNDARY) != 0);
    assert_true((rs.boundary_gaps & PN_GAP_FLAT_CREASES) == 0); /* smooth normals */
    assert_int_equal(pn_render_backward(ctx_, sc, img, &o, g), PN_OK);
    free(g[idx]);
    free(g);
    pn_scene_destroy(sc);
    /* the orthographic sensor has the primary term too */
    assert_int_equal(load(REFUSAL_SCENE("orthographic"), &sc), PN_OK);
    assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
    pn_scene_destroy(sc);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(grid_parameter),
        cmocka_unit_test(instance_places_group),
        cmocka_unit_test(bad_input),
        cmocka_unit_test(boundary_terms_refused),
    };
    return cmocka_run_group_tests(tests, setup_all, teardown_all);
}
