/* Mitsuba XML loader: a complete scene read into the right structs, $name
 * substitution, transform order, refs, twosided, spheres with to_world, and
 * one test per kind of bad input (status and "file:line:" in the message). */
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

#include <zlib.h>

#include "io/loader.h"
#include "scene/params.h"
#include "textures/texture.h"

#define DATA PN_TEST_DATA "/loader"
#define HEAD_ "<scene version=\"3.0.0\">\n"

/* Values that went through float parsing and float matrix products: 1e-6 is
 * a few float ulps at the magnitudes used (<= 10). */
#define EPS 1e-6f

static void assert_near(float got, float want, float tol, const char *what)
{
    if (!(got >= want - tol && got <= want + tol)) {
        print_error("%s: got %.9g, want %.9g (tol %g)\n", what, (double)got, (double)want, (double)tol);
        fail();
    }
}

static void assert_vec(vec3 got, float x, float y, float z, float tol, const char *what)
{
    assert_near(got.x, x, tol, what);
    assert_near(got.y, y, tol, what);
    assert_near(got.z, z, tol, what);
}

static void assert_mat(mat4 m, const float want[3][4], float tol, const char *what)
{
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 4; ++j) assert_near(m.m[i][j], want[i][j], tol, what);
    assert_near(m.m[3][0], 0.0f, 0.0f, what);
    assert_near(m.m[3][3], 1.0f, 0.0f, what);
}

static pn_status load(const char *xml, scene *s, errbuf *err)
{
    memset(s, 0, sizeof *s);
    memset(err, 0, sizeof *err);
    return scene_load_xml_string(s, xml, DATA, NULL, 0, PN_DEFAULT_TEXTURE_BUDGET, err);
}

/* Loads xml expecting success, with a useful message if it fails. */
static void load_ok(const char *xml, scene *s)
{
    errbuf err;
    pn_status st = load(xml, s, &err);
    if (st != PN_OK) {
        print_error("load failed: %s\n", err.msg);
        fail();
    }
}

static void expect_error(const char *xml, pn_status want, const char *sub1, const char *sub2)
{
    scene s;
    errbuf err;
    pn_status st = load(xml, &s, &err);
    if (st != want || !strstr(err.msg, sub1) || (sub2 && !strstr(err.msg, sub2))) {
        print_error("status %d (want %d), message: %s\n(want '%s'%s%s)\nxml:\n%s\n", (int)st, (int)want,
                    err.msg, sub1, sub2 ? " and " : "", sub2 ? sub2 : "", xml);
        fail();
    }
    /* On failure the scene is left cleared. */
    assert_null(s.shapes);
    assert_int_equal(s.shape_count, 0);
    assert_int_equal(s.bsdf_count, 0);
}

/* ---- the complete scene ------------------------------------------------- */
static void test_complete_scene(void **state)
{
    (void)state;
    scene s;
    memset(&s, 0, sizeof s);
    errbuf err;
    pn_status st = scene_load_xml_file(&s, DATA "/scene.xml", NULL, 0, PN_DEFAULT_TEXTURE_BUDGET, &err);
    if (st != PN_OK) print_error("%s\n", err.msg);
    assert_int_equal(st, PN_OK);
    assert_string_equal(s.path, DATA "/scene.xml");

    /* integrator */
    assert_int_equal(s.integrator.kind, INTEGRATOR_PATH);
    assert_int_equal(s.integrator.max_depth, 6);
    assert_int_equal(s.integrator.rr_depth, 3);
    assert_true(s.integrator.hide_emitters);

    /* sensor: lookat from (3,0,0) to the origin with up = z. dir = (-1,0,0),
     * left = normalize(cross(up, dir)) = (0,-1,0), up' = cross(dir, left) =
     * (0,0,1); the matrix columns are (left, up', dir, origin). */
    static const float cam[3][4] = {{0, 0, -1, 3}, {-1, 0, 0, 0}, {0, 1, 0, 0}};
    assert_mat(s.sensor.to_world, cam, EPS, "camera to_world");
    assert_near(s.sensor.fov, 45.0f, 0.0f, "fov");
    assert_int_equal(s.sensor.fov_axis, 'y');
    assert_near(s.sensor.near_clip, 0.1f, 0.0f, "near_clip");
    assert_near(s.sensor.far_clip, 100.0f, 0.0f, "far_clip");
    assert_int_equal(s.sensor.width, 64);
    assert_int_equal(s.sensor.height, 48);
    assert_int_equal(s.sensor.rfilter, RFILTER_GAUSSIAN);
    assert_near(s.sensor.rfilter_stddev, 0.25f, 0.0f, "stddev");
    assert_true(s.sensor.sample_border);
    assert_int_equal(s.sensor.spp, 16); /* through <default name="spp"> */
    assert_int_equal(s.sensor.seed, 7);

    /* texture: tex.pfm is 2 x 1 texels (0.25 0.5 0.75) (1 0 0.125) */
    assert_int_equal(s.texture_count, 1);
    const texture *t = &s.textures[0];
    assert_string_equal(t->id, "checker");
    assert_int_equal(t->width, 2);
    assert_int_equal(t->height, 1);
    assert_near(t->data[1], 0.5f, 0.0f, "texel 0 g");
    assert_near(t->data[5], 0.125f, 0.0f, "texel 1 b");
    assert_int_equal(t->filter, TEX_FILTER_NEAREST);
    assert_int_equal(t->wrap, TEX_WRAP_CLAMP);
    assert_true(t->raw);
    /* scale (4, 2) then translate (0.5, 0.25): uv' = (4u + 0.5, 2v + 0.25) */
    assert_near(t->uv_scale[0], 4.0f, 0.0f, "uv_scale u");
    assert_near(t->uv_scale[1], 2.0f, 0.0f, "uv_scale v");
    assert_near(t->uv_offset[0], 0.5f, 0.0f, "uv_offset u");
    assert_near(t->uv_offset[1], 0.25f, 0.0f, "uv_offset v");

    /* shapes */
    assert_int_equal(s.shape_count, 3);
    const shape *tri = &s.shapes[0];
    assert_string_equal(tri->id, "tri");
    assert_int_equal(tri->kind, SHAPE_MESH);
    assert_int_equal(tri->vertex_count, 3);
    assert_int_equal(tri->face_count, 1);
    /* to_world translate z = 2 applied to the vertices */
    for (int i = 0; i < 3; ++i) assert_near(tri->positions[3 * i + 2], 2.0f, 0.0f, "tri z");
    assert_near(tri->positions[3], 1.0f, 0.0f, "tri v1 x");
    /* flip_tex_coords (default true): vt (0,0) (1,0) (0,1) -> v' = 1 - v */
    assert_non_null(tri->texcoords);
    assert_near(tri->texcoords[1], 1.0f, 0.0f, "v0 v");
    assert_near(tri->texcoords[2], 1.0f, 0.0f, "v1 u");
    assert_near(tri->texcoords[3], 1.0f, 0.0f, "v1 v");
    assert_near(tri->texcoords[5], 0.0f, 0.0f, "v2 v");
    assert_int_equal(tri->emitter, PN_NONE);

    const bsdf *gold = &s.bsdfs[tri->bsdf];
    assert_string_equal(gold->id, "gold");
    assert_int_equal(gold->kind, BSDF_ROUGHCONDUCTOR);
    assert_int_equal(gold->distribution, MICROFACET_GGX);
    assert_near(gold->alpha.value.x, 0.05f, 0.0f, "alpha");
    assert_int_equal(gold->alpha.tex, PN_NONE);
    assert_false(gold->sample_visible);
    assert_vec(gold->eta, 0.143119f, 0.374957f, 1.44248f, 0.0f, "Au eta");
    assert_vec(gold->k, 3.98316f, 2.38572f, 1.60322f, 0.0f, "Au k");

    const shape *light = &s.shapes[1];
    assert_true(light->flip_normals);
    assert_int_equal(light->vertex_count, 4);
    /* scale 0.5 then translate z = 4: corners (+-0.5, +-0.5, 4) */
    for (int i = 0; i < 4; ++i) {
        assert_near(light->positions[3 * i + 0] * light->positions[3 * i + 0], 0.25f, EPS, "light x");
        assert_near(light->positions[3 * i + 2], 4.0f, EPS, "light z");
    }
    const bsdf *lb = &s.bsdfs[light->bsdf];
    assert_int_equal(lb->kind, BSDF_DIFFUSE);
    assert_int_equal(lb->reflectance.tex, 0); /* <ref name="reflectance" id="checker"/> */
    assert_int_not_equal(light->emitter, PN_NONE);
    const emitter *area = &s.emitters[light->emitter];
    assert_int_equal(area->kind, EMITTER_AREA);
    assert_int_equal(area->shape, 1);
    assert_vec(area->radiance.value, 5.0f, 4.0f, 3.0f, 0.0f, "area radiance");
    assert_int_equal(area->radiance.tex, PN_NONE);

    const shape *ball = &s.shapes[2];
    assert_int_equal(ball->kind, SHAPE_SPHERE);
    assert_vec(ball->center, 1.0f, 2.0f, 3.0f, 0.0f, "ball center");
    assert_near(ball->radius, 0.5f, 0.0f, "ball radius");
    const bsdf *glass = &s.bsdfs[ball->bsdf];
    assert_int_equal(glass->kind, BSDF_DIELECTRIC);
    assert_near(glass->int_ior, 1.333f, 0.0f, "water ior");
    assert_near(glass->ext_ior, 1.0f, 0.0f, "ext_ior");

    /* emitters: the area light and the constant environment */
    assert_int_equal(s.emitter_count, 2);
    const emitter *env = &s.emitters[1];
    assert_int_equal(env->kind, EMITTER_CONSTANT);
    /* a flat emission spectrum: 0.125 times the sRGB of a flat spectrum, as Mitsuba's RGB variants (test_spectra) */
    assert_vec(env->radiance.value, 0.125f * 1.204794f, 0.125f * 0.948291f, 0.125f * 0.908916f, 1e-6f,
               "constant radiance");
    assert_int_equal(s.env_emitter, 1);
    scene_clear(&s);
}

static void test_defaults_without_sensor(void **state)
{
    (void)state;
    scene s;
    load_ok("<scene version=\"3.0.0\"><shape type=\"cube\"/></scene>", &s);
    /* Mitsuba defaults: path integrator, 768 x 576, 4 spp, diffuse 0.5 bsdf */
    assert_int_equal(s.integrator.kind, INTEGRATOR_PATH);
    assert_int_equal(s.integrator.max_depth, -1);
    assert_int_equal(s.integrator.rr_depth, 5);
    assert_int_equal(s.sensor.width, 768);
    assert_int_equal(s.sensor.height, 576);
    assert_int_equal(s.sensor.spp, 4);
    assert_int_equal(s.shape_count, 1);
    assert_int_equal(s.shapes[0].vertex_count, 24);
    const bsdf *b = &s.bsdfs[s.shapes[0].bsdf];
    assert_int_equal(b->kind, BSDF_DIFFUSE);
    assert_vec(b->reflectance.value, 0.5f, 0.5f, 0.5f, 0.0f, "default reflectance");
    assert_int_equal(s.env_emitter, PN_NONE);
    scene_clear(&s);
}

static void test_focal_length(void **state)
{
    (void)state;
    scene s;
    /* Mitsuba: 35 mm equivalent, diagonal fov = 2 atan(sqrt(36^2 + 24^2) / (2 f));
     * f = 28 mm -> 2 atan(43.2666 / 56) = 75.380 degrees. */
    load_ok("<scene version=\"3.0.0\"><sensor type=\"perspective\">"
            "<string name=\"focal_length\" value=\"28mm\"/></sensor></scene>",
            &s);
    assert_near(s.sensor.fov, 75.3806f, 1e-3f, "fov from 28mm");
    assert_int_equal(s.sensor.fov_axis, 'd');
    scene_clear(&s);
}

/* ---- substitution -------------------------------------------------------- */
static const char *const subst_xml =
    "<scene version=\"3.0.0\">\n"
    "  <default name=\"spp\" value=\"8\"/>\n"
    "  <default name=\"name\" value=\"tri\"/>\n"
    "  <default name=\"r\" value=\"0.$spp\"/>\n"
    "  <sensor type=\"perspective\">\n"
    "    <sampler type=\"independent\"><integer name=\"sample_count\" value=\"$spp\"/></sampler>\n"
    "  </sensor>\n"
    "  <shape type=\"obj\" id=\"$name\"><string name=\"filename\" value=\"$name.obj\"/></shape>\n"
    "  <shape type=\"sphere\"><float name=\"radius\" value=\"$r\"/></shape>\n"
    "</scene>\n";

static void test_substitution(void **state)
{
    (void)state;
    scene s;
    load_ok(subst_xml, &s);
    assert_int_equal(s.sensor.spp, 8);
    assert_string_equal(s.shapes[0].id, "tri");
    assert_int_equal(s.shapes[0].vertex_count, 3);
    /* a default's value is itself substituted: r = "0.8" */
    assert_near(s.shapes[1].radius, 0.8f, 0.0f, "radius");
    scene_clear(&s);

    /* -D overrides the <default>s, including inside the later default r */
    pn_define defs[2] = {{"spp", "32"}, {"unused", "x"}};
    errbuf err;
    memset(&s, 0, sizeof s);
    assert_int_equal(scene_load_xml_string(&s, subst_xml, DATA, defs, 1, PN_DEFAULT_TEXTURE_BUDGET, &err), PN_OK);
    assert_int_equal(s.sensor.spp, 32);
    assert_near(s.shapes[1].radius, 0.32f, 0.0f, "radius from override");
    scene_clear(&s);
    /* a parameter the scene never names is refused (it was ignored: a typo went unnoticed), and so is one
     * given twice (the first won) */
    assert_int_equal(scene_load_xml_string(&s, subst_xml, DATA, defs, 2, PN_DEFAULT_TEXTURE_BUDGET, &err), PN_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(err.msg, "'unused'"));
    assert_null(s.shapes);
    pn_define twice[2] = {{"spp", "32"}, {"spp", "64"}};
    assert_int_equal(scene_load_xml_string(&s, subst_xml, DATA, twice, 2, PN_DEFAULT_TEXTURE_BUDGET, &err), PN_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(err.msg, "given twice"));
    assert_null(s.shapes);

    /* Mitsuba's rule: the longest defined name after the '$' wins, and the
     * rest of the identifier stays text: "$ab$a_x" -> "2" "1" "_x". */
    load_ok("<scene version=\"3.0.0\"><default name=\"a\" value=\"1\"/><default name=\"ab\" value=\"2\"/>"
            "<shape type=\"sphere\" id=\"$ab$a_x\"/><shape type=\"sphere\" id=\"cost$\"/></scene>",
            &s);
    assert_string_equal(s.shapes[0].id, "21_x");
    assert_string_equal(s.shapes[1].id, "cost$"); /* a lone '$' is kept */
    scene_clear(&s);
    /* a <default> applies only to the elements after it, as in Mitsuba */
    expect_error(HEAD_ "<shape type=\"sphere\" id=\"$late\"/>\n<default name=\"late\" value=\"x\"/></scene>",
                 PN_ERROR_SCENE, "<string>:2:", "'$late'");
}

/* ---- transforms ---------------------------------------------------------- */
static void test_transform_order(void **state)
{
    (void)state;
    scene s;
    /* Each child is left-multiplied: translate then scale is S * T, so the
     * translation is scaled too; scale then translate is T * S. */
    load_ok("<scene version=\"3.0.0\">"
            "<emitter type=\"point\"><transform name=\"to_world\">"
            "<translate x=\"1\" y=\"2\"/><scale value=\"2\"/></transform></emitter>"
            "<emitter type=\"point\"><transform name=\"to_world\">"
            "<scale value=\"2\"/><translate x=\"1\" y=\"2\"/></transform></emitter>"
            "<emitter type=\"point\"><transform name=\"to_world\">"
            "<rotate y=\"1\" angle=\"90\"/><translate value=\"0 0 5\"/></transform></emitter>"
            "<emitter type=\"point\"><transform name=\"to_world\">"
            "<matrix value=\"1 0 0 7  0 0 -1 0  0 1 0 0  0 0 0 1\"/>"
            "<scale x=\"1\" y=\"1\" z=\"3\"/></transform></emitter>"
            "</scene>",
            &s);
    assert_int_equal(s.emitter_count, 4);
    static const float st[3][4] = {{2, 0, 0, 2}, {0, 2, 0, 4}, {0, 0, 2, 0}};
    static const float ts[3][4] = {{2, 0, 0, 1}, {0, 2, 0, 2}, {0, 0, 2, 0}};
    assert_mat(s.emitters[0].to_world, st, 0.0f, "translate then scale");
    assert_vec(s.emitters[0].position, 2.0f, 4.0f, 0.0f, 0.0f, "position S*T");
    assert_mat(s.emitters[1].to_world, ts, 0.0f, "scale then translate");
    assert_vec(s.emitters[1].position, 1.0f, 2.0f, 0.0f, 0.0f, "position T*S");
    /* rotation by +90 degrees about y maps x to -z and z to x (right-handed):
     * R = [[0,0,1],[0,1,0],[-1,0,0]]; cos(pi/2) in double is 6e-17. */
    static const float rt[3][4] = {{0, 0, 1, 0}, {0, 1, 0, 0}, {-1, 0, 0, 5}};
    assert_mat(s.emitters[2].to_world, rt, EPS, "rotate then translate");
    /* S(1,1,3) * M: the matrix's rows scale, row 2 becomes (0 3 0 0) */
    static const float sm[3][4] = {{1, 0, 0, 7}, {0, 0, -1, 0}, {0, 3, 0, 0}};
    assert_mat(s.emitters[3].to_world, sm, 0.0f, "matrix then scale");
    scene_clear(&s);
}

static void test_sphere_to_world(void **state)
{
    (void)state;
    scene s;
    /* center (1,0,0), radius 2, then rotate 90 about z (x -> y), scale 3,
     * translate (0,0,1): center = (0,3,1), radius = 6. */
    load_ok("<scene version=\"3.0.0\"><shape type=\"sphere\">"
            "<point name=\"center\" value=\"1 0 0\"/><float name=\"radius\" value=\"2\"/>"
            "<transform name=\"to_world\"><rotate z=\"1\" angle=\"90\"/><scale value=\"3\"/>"
            "<translate z=\"1\"/></transform></shape></scene>",
            &s);
    assert_vec(s.shapes[0].center, 0.0f, 3.0f, 1.0f, 1e-6f, "center");
    assert_near(s.shapes[0].radius, 6.0f, 1e-6f, "radius");
    scene_clear(&s);
}

/* ---- refs, textures, twosided -------------------------------------------- */
static void test_refs_and_twosided(void **state)
{
    (void)state;
    scene s;
    /* a shape takes one bsdf */
    expect_error("<scene version=\"3.0.0\">\n"
                 "<bsdf type=\"diffuse\" id=\"red\"/>\n"
                 "<shape type=\"disk\"><ref id=\"red\"/>\n"
                 "<bsdf type=\"conductor\"/></shape>\n"
                 "</scene>",
                 PN_ERROR_SCENE, "<string>:4:", "one bsdf");

    load_ok("<scene version=\"3.0.0\">"
            "<bsdf type=\"diffuse\" id=\"red\"><rgb name=\"reflectance\" value=\"0.8 0.1 0.1\"/></bsdf>"
            "<bsdf type=\"twosided\" id=\"ts\"><bsdf type=\"plastic\">"
            "<float name=\"diffuse_reflectance\" value=\"0.2\"/><string name=\"int_ior\" value=\"diamond\"/>"
            "<boolean name=\"nonlinear\" value=\"true\"/></bsdf></bsdf>"
            "<bsdf type=\"twosided\" id=\"red2\"><ref id=\"red\"/></bsdf>"
            "<shape type=\"sphere\"><ref id=\"ts\"/></shape>"
            "<shape type=\"sphere\"><ref name=\"bsdf\" id=\"red\"/></shape>"
            "<shape type=\"disk\"><ref id=\"red2\"/></shape>"
            "</scene>",
            &s);
    assert_int_equal(s.shape_count, 3);
    const bsdf *ts = &s.bsdfs[s.shapes[0].bsdf];
    assert_true(ts->twosided);
    assert_string_equal(ts->id, "ts");
    assert_int_equal(ts->kind, BSDF_PLASTIC);
    assert_near(ts->reflectance.value.y, 0.2f, 0.0f, "plastic diffuse");
    assert_near(ts->int_ior, 2.419f, 0.0f, "diamond");
    assert_near(ts->ext_ior, 1.000277f, 0.0f, "air default");
    assert_true(ts->nonlinear);
    const bsdf *red = &s.bsdfs[s.shapes[1].bsdf];
    assert_string_equal(red->id, "red");
    assert_false(red->twosided); /* wrapping a ref copies it */
    assert_vec(red->reflectance.value, 0.8f, 0.1f, 0.1f, 0.0f, "red");
    const bsdf *red2 = &s.bsdfs[s.shapes[2].bsdf];
    assert_int_not_equal(s.shapes[2].bsdf, s.shapes[1].bsdf);
    assert_true(red2->twosided);
    assert_string_equal(red2->id, "red2");
    assert_vec(red2->reflectance.value, 0.8f, 0.1f, 0.1f, 0.0f, "red2");
    assert_int_equal(s.shapes[2].vertex_count > 128, 1); /* disk: 128 segments */
    scene_clear(&s);
}

static void test_textures(void **state)
{
    (void)state;
    scene s;
    load_ok("<scene version=\"3.0.0\">"
            "<texture type=\"bitmap\" id=\"t\"><string name=\"filename\" value=\"tex.pfm\"/></texture>"
            "<shape type=\"rectangle\"><bsdf type=\"roughdielectric\">"
            "<ref name=\"alpha\" id=\"t\"/>"
            "<texture type=\"bitmap\" name=\"specular_transmittance\">"
            "<string name=\"filename\" value=\"tex.pfm\"/></texture>"
            "<float name=\"specular_reflectance\" value=\"0.5\"/>"
            "</bsdf></shape>"
            "<emitter type=\"envmap\"><string name=\"filename\" value=\"tex.pfm\"/>"
            "<float name=\"scale\" value=\"2\"/>"
            "<transform name=\"to_world\"><rotate x=\"1\" angle=\"-90\"/></transform></emitter>"
            "</scene>",
            &s);
    assert_int_equal(s.texture_count, 3);
    const bsdf *b = &s.bsdfs[s.shapes[0].bsdf];
    assert_int_equal(b->kind, BSDF_ROUGHDIELECTRIC);
    assert_int_equal(b->alpha.tex, 0);
    assert_int_equal(b->specular_transmittance.tex, 1);
    assert_int_equal(b->specular_reflectance.tex, PN_NONE);
    assert_near(b->specular_reflectance.value.x, 0.5f, 0.0f, "specular_reflectance");
    assert_near(b->int_ior, 1.5046f, 0.0f, "bk7 default");
    /* default texture settings */
    assert_int_equal(s.textures[1].filter, TEX_FILTER_BILINEAR);
    assert_int_equal(s.textures[1].wrap, TEX_WRAP_REPEAT);
    assert_near(s.textures[1].uv_scale[0], 1.0f, 0.0f, "uv scale");
    const emitter *e = &s.emitters[0];
    assert_int_equal(e->kind, EMITTER_ENVMAP);
    assert_int_equal(e->tex, 2);
    assert_true(s.textures[2].raw);
    assert_near(e->scale, 2.0f, 0.0f, "scale");
    assert_int_equal(e->radiance.tex, 2);
    /* to_local is the inverse rotation: to_local * to_world = I */
    mat4 p = mat4_mul(e->to_local, e->to_world);
    static const float id[3][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}};
    assert_mat(p, id, EPS, "to_local * to_world");
    scene_clear(&s);
}

static void test_emitters_and_integrators(void **state)
{
    (void)state;
    scene s;
    load_ok("<scene version=\"2.1\">"
            "<emitter type=\"directional\"><vector name=\"direction\" value=\"0 0 -2\"/>"
            "<rgb name=\"irradiance\" value=\"3\"/></emitter>"
            "<emitter type=\"directional\"><transform name=\"to_world\">"
            "<lookat origin=\"0 0 0\" target=\"1 0 0\" up=\"0 1 0\"/></transform></emitter>"
            "<emitter type=\"point\"><point name=\"position\" value=\"1,2,3\"/>"
            "<rgb name=\"intensity\" value=\"10 20 30\"/></emitter>"
            "<integrator type=\"prb_projective\"><integer name=\"max_depth\" value=\"3\"/>"
            "<integer name=\"sppc\" value=\"32\"/><integer name=\"sppp\" value=\"16\"/>"
            "<integer name=\"sppi\" value=\"128\"/><string name=\"guiding\" value=\"grid\"/>"
            "<boolean name=\"guiding_proj\" value=\"false\"/>"
            "<integer name=\"proj_seed_spp\" value=\"64\"/><string name=\"project_seed\" value=\"bsdf\"/>"
            "</integrator></scene>",
            &s);
    assert_vec(s.emitters[0].direction, 0.0f, 0.0f, -1.0f, 0.0f, "direction normalised");
    assert_vec(s.emitters[0].irradiance, 3.0f, 3.0f, 3.0f, 0.0f, "irradiance");
    assert_vec(s.emitters[1].direction, 1.0f, 0.0f, 0.0f, EPS, "direction from to_world +z");
    assert_vec(s.emitters[2].position, 1.0f, 2.0f, 3.0f, 0.0f, "position");
    assert_vec(s.emitters[2].intensity, 10.0f, 20.0f, 30.0f, 0.0f, "intensity");
    const integrator *it = &s.integrator;
    assert_int_equal(it->kind, INTEGRATOR_PRB_PROJECTIVE);
    assert_int_equal(it->max_depth, 3);
    assert_int_equal(it->rr_depth, 5);
    assert_int_equal(it->sppc, 32);
    assert_int_equal(it->sppp, 16);
    assert_int_equal(it->sppi, 128);
    assert_int_equal(it->guiding, GUIDING_GRID);
    assert_false(it->guiding_proj);
    assert_int_equal(it->proj_seed_spp, 64);
    assert_int_equal(it->project_seed, PROJ_SEED_BSDF);
    scene_clear(&s);

    load_ok("<scene version=\"3.5.0\"><integrator type=\"direct\">"
            "<integer name=\"shading_samples\" value=\"4\"/><integer name=\"bsdf_samples\" value=\"2\"/>"
            "</integrator></scene>",
            &s);
    assert_int_equal(s.integrator.kind, INTEGRATOR_DIRECT);
    assert_int_equal(s.integrator.emitter_samples, 4);
    assert_int_equal(s.integrator.bsdf_samples, 2);
    scene_clear(&s);

    load_ok("<scene version=\"3.0.0\"><integrator type=\"direct_projective\">"
            "<integer name=\"sppi\" value=\"0\"/></integrator></scene>",
            &s);
    assert_int_equal(s.integrator.kind, INTEGRATOR_DIRECT_PROJECTIVE);
    assert_int_equal(s.integrator.max_depth, 2);
    assert_int_equal(s.integrator.sppi, 0);
    assert_int_equal(s.integrator.sppc, -1); /* not set */
    assert_int_equal(s.integrator.guiding, GUIDING_OCTREE); /* the projective octree, as in Mitsuba */
    assert_true(s.integrator.guiding_proj);
    scene_clear(&s);

    load_ok("<scene version=\"3.0.0\"><integrator type=\"prb_projective\">"
            "<string name=\"guiding\" value=\"grid\"/><boolean name=\"guiding_proj\" value=\"false\"/>"
            "<integer name=\"grid_res_x\" value=\"200\"/><integer name=\"grid_spc\" value=\"4\"/>"
            "<float name=\"guiding_mix\" value=\"0.2\"/></integrator></scene>",
            &s);
    assert_int_equal(s.integrator.guiding, GUIDING_GRID);
    assert_false(s.integrator.guiding_proj);
    assert_int_equal(s.integrator.grid_res[0], 200);
    assert_int_equal(s.integrator.grid_res[1], 0);
    assert_int_equal(s.integrator.grid_spc, 4);
    assert_float_equal(s.integrator.guiding_mix, 0.2f, 0.0f);
    assert_float_equal(s.integrator.octree_point_threshold, 0.1f, 0.0f); /* defaults */
    assert_float_equal(s.integrator.octree_grid_share, 0.3f, 0.0f);
    scene_clear(&s);

    load_ok("<scene version=\"3.0.0\"><integrator type=\"prb_projective\">"
            "<string name=\"guiding\" value=\"octree\"/><float name=\"octree_point_threshold\" value=\"0\"/>"
            "<float name=\"octree_grid_share\" value=\"0.5\"/></integrator></scene>",
            &s);
    assert_float_equal(s.integrator.octree_point_threshold, 0.0f, 0.0f);
    assert_float_equal(s.integrator.octree_grid_share, 0.5f, 0.0f);
    scene_clear(&s);
}

/* ---- bad input ------------------------------------------------------------ */
#define HEAD "<scene version=\"3.0.0\">\n"

static void test_error_positions(void **state)
{
    (void)state;
    expect_error(HEAD "<integrator type=\"prb_projective\">\n<float name=\"octree_grid_share\" value=\"1\"/></integrator></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "octree_grid_share must be in [0, 1)");
    expect_error(HEAD "<integrator type=\"prb_projective\">\n<float name=\"octree_point_threshold\" value=\"-1\"/></integrator></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "octree_point_threshold must be");
    /* each mode names the valid values; guiding_rounds is not a property */
    expect_error(HEAD "<sensor type=\"perspective\">\n<transform name=\"to_world\"><scale value=\"0\"/></transform>"
                      "</sensor></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "singular");
    expect_error(HEAD "<integrator type=\"prb_projective\">\n<boolean name=\"guiding_proj\" value=\"false\"/>"
                      "</integrator></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "needs guiding_proj = true");
    expect_error(HEAD "<integrator type=\"prb_projective\">\n<string name=\"guiding\" value=\"tree\"/></integrator></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "invalid guiding 'tree' (none, grid, octree)");
    expect_error(HEAD "<integrator type=\"prb_projective\">\n<string name=\"project_seed\" value=\"all\"/></integrator></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "invalid project_seed 'all' (both, bsdf, emitter)");
    expect_error(HEAD "<integrator type=\"direct_projective\">\n<string name=\"proj_mode\" value=\"leap\"/></integrator></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "invalid proj_mode 'leap' (walk, jump, hybrid)");
    expect_error(HEAD "<integrator type=\"prb_projective\">\n<integer name=\"guiding_rounds\" value=\"3\"/></integrator></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "unknown or unused property 'guiding_rounds'");
    /* line 3 is where expat finds the mismatched </scene> */
    expect_error(HEAD "  <shape type=\"sphere\">\n</scene>\n", PN_ERROR_PARSE, "<string>:3:", "mismatched tag");
    expect_error(HEAD "    <bsdf type=\"foo\"/>\n</scene>", PN_ERROR_UNSUPPORTED, "<string>:2:5:", "'foo'");
    expect_error(HEAD "<shape type=\"teapot\"/>\n</scene>", PN_ERROR_UNSUPPORTED, "<string>:2:", "teapot");
    expect_error(HEAD "<shape type=\"sphere\">\n  <float name=\"radiuz\" value=\"1\"/>\n</shape></scene>",
                 PN_ERROR_SCENE, "<string>:3:3:", "'radiuz'");
    expect_error(HEAD "<bsdf type=\"diffuse\">\n<float name=\"alpha\" value=\"0.1\"/></bsdf></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "'alpha' (<float>) of the diffuse bsdf");
    expect_error(HEAD "<sensor type=\"perspective\">\n<string name=\"fov\" value=\"45\"/></sensor></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "'fov' of the perspective sensor must be a <float>");
    expect_error(HEAD "<sensor type=\"perspective\"><sampler type=\"independent\">\n"
                      "<integer name=\"sample_count\" value=\"$spp\"/></sampler></sensor></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "'$spp'");
    expect_error(HEAD "<shape type=\"sphere\">\n<ref id=\"nothere\"/></shape></scene>", PN_ERROR_SCENE,
                 "<string>:3:", "nothere");
    expect_error(HEAD "<bsdf type=\"diffuse\" id=\"a\"/>\n<bsdf type=\"diffuse\" id=\"a\"/></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "duplicate id 'a'");
    /* a ref of the wrong kind in a texture slot, and in a shape */
    expect_error(HEAD "<bsdf type=\"diffuse\" id=\"a\"/>\n<bsdf type=\"diffuse\">\n"
                      "<ref name=\"reflectance\" id=\"a\"/></bsdf></scene>",
                 PN_ERROR_SCENE, "<string>:4:", "reference to a bsdf a");
    expect_error(HEAD "<texture type=\"bitmap\" id=\"t\"><string name=\"filename\" value=\"tex.pfm\"/>"
                      "</texture>\n<shape type=\"cube\">\n<ref id=\"t\"/></shape></scene>",
                 PN_ERROR_SCENE, "<string>:4:", "a texture) is not used by the cube shape");
    expect_error(HEAD "<shape type=\"sphere\">\n<sensor type=\"perspective\"/></shape></scene>", PN_ERROR_SCENE,
                 "<string>:3:", "nested <sensor> is not used by the sphere shape");
    expect_error("<scene>\n</scene>", PN_ERROR_SCENE, "<string>:1:1:", "version");
    expect_error("<scene version=\"0.6.0\">\n</scene>", PN_ERROR_UNSUPPORTED, "<string>:1:", "0.6.0");
    expect_error(HEAD "<include filename=\"x.xml\"/>\n</scene>", PN_ERROR_IO, "<string>:2:", "file not found");
    expect_error(HEAD "<alias id=\"a\" as=\"b\"/>\n</scene>", PN_ERROR_UNSUPPORTED, "<string>:2:", "<alias>");
    expect_error(HEAD "<path value=\"x\"/>\n</scene>", PN_ERROR_IO, "<string>:2:", "folder not found");
    expect_error(HEAD "<shape type=\"sphere\" colour=\"red\"/>\n</scene>", PN_ERROR_SCENE, "<string>:2:",
                 "'colour'");
    expect_error(HEAD "<shape type=\"sphere\">hello</shape>\n</scene>", PN_ERROR_SCENE, "<string>:2:",
                 "unexpected text");
}

static void test_bad_numbers(void **state)
{
    (void)state;
    static const char *const bad[] = {"1.2.3", "nan", "inf", "-inf", "1e99", "0x10", "", "1 2", "1,5"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        char xml[256];
        snprintf(xml, sizeof xml, HEAD "<shape type=\"sphere\">\n<float name=\"radius\" value=\"%s\"/></shape></scene>",
                 bad[i]);
        expect_error(xml, PN_ERROR_SCENE, "<string>:3:", "radius");
    }
    expect_error(HEAD "<sensor type=\"perspective\"><sampler type=\"independent\">\n"
                      "<integer name=\"sample_count\" value=\"12abc\"/></sampler></sensor></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "12abc");
    expect_error(HEAD "<sensor type=\"perspective\"><sampler type=\"independent\">\n"
                      "<integer name=\"seed\" value=\"99999999999999999999999\"/></sampler></sensor></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "seed");
    expect_error(HEAD "<shape type=\"sphere\">\n<boolean name=\"flip_normals\" value=\"yes\"/></shape></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "'yes'");
    expect_error(HEAD "<shape type=\"sphere\">\n<point name=\"center\" value=\"1 2\"/></shape></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "center");
    expect_error(HEAD "<shape type=\"sphere\">\n<transform name=\"to_world\">"
                      "<translate x=\"nan\"/></transform></shape></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "'nan'");
}

/* $name substitutions are capped at 16 times the scene (and its -D values)
 * plus 1 MiB: a chain of <default>s, each ten copies of the one before, took
 * 642 MB from a 536-byte scene before the cap; now an error at the link that
 * crosses it. Substitutions well inside the cap still load. */
static void test_expansion_cap(void **state)
{
    (void)state;
    char xml[2048];
    /* d0 is ten characters; each d(k+1) is ten copies of d(k) */
    size_t n = (size_t)snprintf(xml, sizeof xml, HEAD_ "<default name=\"d0\" value=\"xxxxxxxxxx\"/>\n");
    for (int i = 1; i < 9; ++i) {
        n += (size_t)snprintf(xml + n, sizeof xml - n, "<default name=\"d%d\" value=\"", i);
        for (int k = 0; k < 10; ++k) n += (size_t)snprintf(xml + n, sizeof xml - n, "$d%d", i - 1);
        n += (size_t)snprintf(xml + n, sizeof xml - n, "\"/>\n");
    }
    snprintf(xml + n, sizeof xml - n, "<shape type=\"sphere\" id=\"$d8\"/></scene>");
    expect_error(xml, PN_ERROR_SCENE, "<string>:7:", "substitutions exceed"); /* d5, ten copies of d4 */
    /* 1000 uses of a 100-byte value: 100 kB of substitutions from a 12 kB scene, within 1 MiB */
    static char ok[16384];
    n = (size_t)snprintf(ok, sizeof ok, HEAD_ "<default name=\"v\" value=\"%0100d\"/>\n<shape type=\"sphere\" id=\"", 0);
    for (int k = 0; k < 1000; ++k) n += (size_t)snprintf(ok + n, sizeof ok - n, "$v");
    snprintf(ok + n, sizeof ok - n, "\"/></scene>");
    scene s;
    load_ok(ok, &s);
    scene_clear(&s);
}

/* Many ids (looked up through a hash index since loading 40,000 objects took
 * 8.5 s): references to any of them resolve, and a repeated one is refused
 * naming the line of the first. */
static void test_many_ids(void **state)
{
    (void)state;
    enum { N = 3000 };
    size_t cap = (size_t)N * 64 + 512, n = 0;
    char *xml = malloc(cap);
    assert_non_null(xml);
    n += (size_t)snprintf(xml + n, cap - n, HEAD_);
    for (int i = 0; i < N; ++i)
        n += (size_t)snprintf(xml + n, cap - n, "<bsdf type=\"diffuse\" id=\"b%d\"/>\n", i);
    size_t body = n;
    snprintf(xml + n, cap - n, "<shape type=\"sphere\"><ref id=\"b2718\"/></shape></scene>");
    scene s;
    load_ok(xml, &s);
    assert_int_equal(s.bsdf_count, N);
    assert_int_equal(s.shapes[0].bsdf, 2718);
    scene_clear(&s);
    snprintf(xml + body, cap - body, "<bsdf type=\"diffuse\" id=\"b1234\"/></scene>");
    expect_error(xml, PN_ERROR_SCENE, "duplicate id 'b1234'", "line 1236");
    free(xml);
}

static void test_limits(void **state)
{
    (void)state;
    expect_error(HEAD "<sensor type=\"perspective\"><film type=\"hdrfilm\">\n"
                      "<integer name=\"width\" value=\"100000\"/></film></sensor></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "100000");
    expect_error(HEAD "<sensor type=\"perspective\"><film type=\"hdrfilm\">\n"
                      "<integer name=\"height\" value=\"0\"/></film></sensor></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "height");
    /* each side within 16384, but 16384^2 > 2^26 pixels */
    expect_error(HEAD "<sensor type=\"perspective\">\n<film type=\"hdrfilm\">"
                      "<integer name=\"width\" value=\"16384\"/><integer name=\"height\" value=\"16384\"/>"
                      "</film></sensor></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "16384 x 16384");
    expect_error(HEAD "<sensor type=\"perspective\"><sampler type=\"independent\">\n"
                      "<integer name=\"sample_count\" value=\"2000000\"/></sampler></sensor></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "2000000");
    expect_error(HEAD "<sensor type=\"perspective\"><sampler type=\"independent\">\n"
                      "<integer name=\"sample_count\" value=\"0\"/></sampler></sensor></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "sample_count");
    expect_error(HEAD "<integrator type=\"path\">\n<integer name=\"max_depth\" value=\"-2\"/></integrator></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "max_depth");
    expect_error(HEAD "<integrator type=\"path\">\n<integer name=\"rr_depth\" value=\"-1\"/></integrator></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "rr_depth");
    expect_error(HEAD "<integrator type=\"volpath\"/>\n</scene>", PN_ERROR_UNSUPPORTED, "<string>:2:", "volpath");
    expect_error(HEAD "<sensor type=\"radiancemeter\"/>\n</scene>", PN_ERROR_UNSUPPORTED, "<string>:2:", "radiancemeter");
    expect_error(HEAD "<sensor type=\"perspective\"><sampler type=\"stratified\"/>\n</sensor></scene>",
                 PN_ERROR_UNSUPPORTED, "<string>:2:", "stratified");
    expect_error(HEAD "<sensor type=\"perspective\">\n<float name=\"fov\" value=\"180\"/></sensor></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "fov");
}

/* An anisotropic roughconductor: alpha_u and alpha_v kept, and they are its
 * parameters (Mitsuba's names) in place of alpha. */
static void test_anisotropic_roughconductor(void **state)
{
    (void)state;
    scene s;
    load_ok(HEAD "<bsdf type=\"roughconductor\" id=\"m\"><float name=\"alpha_u\" value=\"0.05\"/>"
                 "<float name=\"alpha_v\" value=\"0.3\"/></bsdf></scene>",
            &s);
    assert_int_equal(s.bsdf_count, 1);
    assert_true(s.bsdfs[0].anisotropic);
    assert_near(s.bsdfs[0].alpha.value.x, 0.05f, 0.0f, "alpha_u");
    assert_near(s.bsdfs[0].alpha_v.value.x, 0.3f, 0.0f, "alpha_v");
    param_table t;
    memset(&t, 0, sizeof t);
    errbuf err;
    assert_int_equal(param_table_build(&t, &s, &err), PN_OK);
    int32_t iu = param_table_find(&t, "m.alpha_u.value"), iv = param_table_find(&t, "m.alpha_v.value");
    assert_true(iu >= 0 && iv >= 0);
    assert_true(param_table_find(&t, "m.alpha.value") < 0);
    assert_true(*param_data(&s, &t.items[iv]) == 0.3f);
    param_table_free(&t);
    scene_clear(&s);
    /* alpha alone stays isotropic */
    load_ok(HEAD "<bsdf type=\"roughconductor\"><float name=\"alpha\" value=\"0.2\"/></bsdf></scene>", &s);
    assert_false(s.bsdfs[0].anisotropic);
    scene_clear(&s);
}

/* blendbsdf and mask: their nested bsdfs (nested or referenced, shared),
 * their weight or opacity, and the errors. */
static void test_nested_bsdfs(void **state)
{
    (void)state;
    scene s;
    load_ok(HEAD "<bsdf type=\"diffuse\" id=\"d\"/>\n"
                 "<bsdf type=\"blendbsdf\" id=\"b\"><float name=\"weight\" value=\"0.25\"/><ref id=\"d\"/>"
                 "<bsdf type=\"conductor\"/></bsdf>\n"
                 "<bsdf type=\"mask\" id=\"m\"><ref id=\"b\"/></bsdf></scene>",
            &s);
    assert_int_equal(s.bsdf_count, 4);
    const bsdf *b = &s.bsdfs[2], *m = &s.bsdfs[3];
    assert_int_equal(b->kind, BSDF_BLENDBSDF);
    assert_int_equal(b->nested[0], 0); /* the referenced diffuse, shared */
    assert_int_equal(s.bsdfs[b->nested[1]].kind, BSDF_CONDUCTOR);
    assert_near(b->weight.value.x, 0.25f, 0.0f, "weight");
    assert_int_equal(m->kind, BSDF_MASK);
    assert_int_equal(m->nested[0], 2);
    assert_near(m->weight.value.x, 0.5f, 0.0f, "default opacity");
    param_table t;
    memset(&t, 0, sizeof t);
    errbuf err;
    assert_int_equal(param_table_build(&t, &s, &err), PN_OK);
    assert_true(param_table_find(&t, "b.weight.value") >= 0 && param_table_find(&t, "m.opacity.value") >= 0);
    param_table_free(&t);
    scene_clear(&s);
    expect_error(HEAD "<bsdf type=\"blendbsdf\">\n<bsdf type=\"diffuse\"/><bsdf type=\"diffuse\"/></bsdf></scene>",
                 PN_ERROR_SCENE, "<string>:2:", "needs a weight");
    expect_error(HEAD "<bsdf type=\"blendbsdf\">\n<float name=\"weight\" value=\"0.5\"/><bsdf type=\"diffuse\"/>"
                      "</bsdf></scene>",
                 PN_ERROR_SCENE, "<string>:2:", "exactly two nested bsdfs (it has 1)");
    expect_error(HEAD "<bsdf type=\"mask\">\n<bsdf type=\"diffuse\"/><bsdf type=\"diffuse\"/></bsdf></scene>",
                 PN_ERROR_SCENE, "<string>:2:", "exactly one nested bsdf (it has 2)");
    /* nine masks deep */
    char xml[2048];
    size_t len = (size_t)snprintf(xml, sizeof xml, "%s", HEAD);
    for (int i = 0; i < 9; ++i) len += (size_t)snprintf(xml + len, sizeof xml - len, "<bsdf type=\"mask\">");
    len += (size_t)snprintf(xml + len, sizeof xml - len, "<bsdf type=\"diffuse\"/>");
    for (int i = 0; i < 9; ++i) len += (size_t)snprintf(xml + len, sizeof xml - len, "</bsdf>");
    snprintf(xml + len, sizeof xml - len, "</scene>");
    expect_error(xml, PN_ERROR_SCENE, "<string>:2:", "nested 9 deep (at most 8)");
}

static void test_unsupported_content(void **state)
{
    (void)state;
    expect_error(HEAD "<bsdf type=\"roughdielectric\">\n<float name=\"alpha_u\" value=\"0.1\"/>\n"
                      "<float name=\"alpha_v\" value=\"0.2\"/></bsdf></scene>",
                 PN_ERROR_UNSUPPORTED, "<string>:4:", "anisotropic");
    expect_error(HEAD "<bsdf type=\"roughconductor\">\n<float name=\"alpha_u\" value=\"0.1\"/>\n"
                      "<float name=\"alpha_v\" value=\"-0.2\"/></bsdf></scene>",
                 PN_ERROR_SCENE, "<string>:4:", "roughness");
    expect_error(HEAD "<emitter type=\"area\"/>\n</scene>", PN_ERROR_SCENE, "<string>:2:", "area emitter");
    expect_error(HEAD "<shape type=\"sphere\">\n<emitter type=\"point\"/></shape></scene>", PN_ERROR_SCENE,
                 "<string>:3:", "only an area emitter");
    expect_error(HEAD "<emitter type=\"constant\"/>\n<emitter type=\"constant\"/></scene>", PN_ERROR_UNSUPPORTED,
                 "<string>:3:", "second infinite emitter");
    expect_error(HEAD "<bsdf type=\"twosided\">\n<bsdf type=\"diffuse\"/>\n<bsdf type=\"diffuse\"/></bsdf></scene>",
                 PN_ERROR_UNSUPPORTED, "<string>:4:", "twosided");
    expect_error(HEAD "<bsdf type=\"conductor\">\n<string name=\"material\" value=\"Unobtainium\"/></bsdf></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "Au, Ag, Al, Cu, Cr");
    expect_error(HEAD "<bsdf type=\"dielectric\">\n<string name=\"int_ior\" value=\"glass\"/></bsdf></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "bk7");
    expect_error(HEAD "<shape type=\"sphere\">\n<transform name=\"to_world\"><scale x=\"2\"/></transform>"
                      "</shape></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "uniformly");
    expect_error(HEAD "<texture type=\"bitmap\"><string name=\"filename\" value=\"tex.pfm\"/>\n"
                      "<transform name=\"to_uv\"><rotate z=\"1\" angle=\"30\"/></transform></texture></scene>",
                 PN_ERROR_UNSUPPORTED, "<string>:3:", "to_uv");
    expect_error(HEAD "<texture type=\"mesh_attribute\"/>\n</scene>", PN_ERROR_SCENE, "<string>:2:",
                 "needs a string named name");
    expect_error(HEAD "<shape type=\"sphere\">\n<transform name=\"to_world\"><lookat origin=\"0 0 0\" "
                      "target=\"0 1 0\" up=\"0 1 0\"/></transform></shape></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "lookat");
}

/* <lookat> without 'up' (Mitsuba 3 allows it): the first tangent of the frame around the viewing direction, for
 * a view along -x the z axis, so the camera of test_scene_file's sensor (up = z) again. */
static void test_lookat_without_up(void **state)
{
    (void)state;
    scene s;
    load_ok(HEAD "<sensor type=\"perspective\"><transform name=\"to_world\">"
                 "<lookat origin=\"3 0 0\" target=\"0 0 0\"/></transform></sensor></scene>",
            &s);
    static const float cam[3][4] = {{0, 0, -1, 3}, {-1, 0, 0, 0}, {0, 1, 0, 0}};
    assert_mat(s.sensor.to_world, cam, EPS, "camera to_world without up");
    scene_clear(&s);
    load_ok(HEAD "<sensor type=\"perspective\"><transform name=\"to_world\">"
                 "<lookat origin=\"3 0 0\" target=\"0 0 0\" up=\"0 0 0\"/></transform></sensor></scene>",
            &s);
    assert_mat(s.sensor.to_world, cam, EPS, "camera to_world with a zero up");
    scene_clear(&s);
}

static void test_files(void **state)
{
    (void)state;
    scene s;
    errbuf err;
    memset(&s, 0, sizeof s);
    assert_int_equal(scene_load_xml_file(&s, DATA "/no_such_scene.xml", NULL, 0, PN_DEFAULT_TEXTURE_BUDGET, &err), PN_ERROR_IO);
    assert_non_null(strstr(err.msg, "no_such_scene.xml"));

    expect_error(HEAD "<shape type=\"obj\">\n<string name=\"filename\" value=\"missing.obj\"/></shape></scene>",
                 PN_ERROR_IO, "<string>:2:", DATA "/missing.obj");
    expect_error(HEAD "<texture type=\"bitmap\">\n<string name=\"filename\" value=\"missing.exr\"/></texture></scene>",
                 PN_ERROR_IO, "<string>:2:", "missing.exr");
    expect_error(HEAD "<shape type=\"obj\"/>\n</scene>", PN_ERROR_SCENE, "<string>:2:", "filename");
    /* the OBJ reader refuses a NaN coordinate itself */
    expect_error(HEAD "<shape type=\"obj\">\n<string name=\"filename\" value=\"nan.obj\"/></shape></scene>",
                 PN_ERROR_PARSE, "<string>:2:", "nan.obj");
    /* a finite vertex (3e38) that to_world (scale 10) sends to infinity is
     * caught by mesh_validate */
    expect_error(HEAD "<shape type=\"obj\">\n<string name=\"filename\" value=\"huge.obj\"/>"
                      "<transform name=\"to_world\"><scale value=\"10\"/></transform></shape></scene>",
                 PN_ERROR_SCENE, "<string>:2:", "non-finite");
    /* a NaN texel (in a 2 x 1 PFM) is refused naming the texel: it rendered black */
    char pfm[64];
    snprintf(pfm, sizeof pfm, "/tmp/pn_nan_texel_%d.pfm", (int)getpid());
    FILE *f = fopen(pfm, "wb");
    assert_non_null(f);
    fputs("PF\n2 1\n-1.0\n", f);
    float texels[6] = {0.5f, 0.5f, 0.5f, 0.5f, NAN, 0.5f};
    fwrite(texels, sizeof(float), 6, f);
    fclose(f);
    char xml[512];
    snprintf(xml, sizeof xml, HEAD "<texture type=\"bitmap\">\n<string name=\"filename\" value=\"%s\"/></texture></scene>", pfm);
    expect_error(xml, PN_ERROR_PARSE, "texel (1, 0) is NaN", NULL);
    snprintf(xml, sizeof xml, HEAD "<emitter type=\"envmap\">\n<string name=\"filename\" value=\"%s\"/></emitter></scene>", pfm);
    expect_error(xml, PN_ERROR_PARSE, "texel (1, 0) is NaN", NULL);
    remove(pfm);
    /* only regular files are read: a device or folder would stream without end or fail late (info /dev/zero
     * grew until the kernel killed it) */
    memset(&s, 0, sizeof s);
    assert_int_equal(scene_load_xml_file(&s, "/dev/zero", NULL, 0, PN_DEFAULT_TEXTURE_BUDGET, &err), PN_ERROR_IO);
    assert_non_null(strstr(err.msg, "not a regular file"));
    assert_int_equal(scene_load_xml_file(&s, DATA, NULL, 0, PN_DEFAULT_TEXTURE_BUDGET, &err), PN_ERROR_IO);
    assert_non_null(strstr(err.msg, "not a regular file"));
    expect_error(HEAD "<shape type=\"obj\">\n<string name=\"filename\" value=\"/dev/zero\"/></shape></scene>",
                 PN_ERROR_IO, "<string>:2:", "not a regular file");
    expect_error(HEAD "<shape type=\"ply\">\n<string name=\"filename\" value=\"/dev/zero\"/></shape></scene>",
                 PN_ERROR_IO, "<string>:2:", "not a regular file");
}

/* roughplastic: Mitsuba's defaults (Beckmann, alpha 0.1, polypropylene in air), its coating tables computed at
 * load, its parameters those of plastic; a textured alpha and equal IORs are refused. */
static void test_roughplastic(void **state)
{
    (void)state;
    scene s;
    load_ok(HEAD "<bsdf type=\"roughplastic\" id=\"rp\"/>\n"
                 "<bsdf type=\"roughplastic\" id=\"rq\"><string name=\"distribution\" value=\"ggx\"/>"
                 "<float name=\"alpha\" value=\"0.3\"/><rgb name=\"diffuse_reflectance\" value=\"0.1 0.2 0.3\"/>"
                 "<boolean name=\"nonlinear\" value=\"true\"/><float name=\"int_ior\" value=\"1.7\"/></bsdf></scene>",
            &s);
    assert_int_equal(s.bsdf_count, 2);
    const bsdf *rp = &s.bsdfs[0], *rq = &s.bsdfs[1];
    assert_int_equal(rp->kind, BSDF_ROUGHPLASTIC);
    assert_int_equal(rp->distribution, MICROFACET_BECKMANN);
    assert_near(rp->alpha.value.x, 0.1f, 0.0f, "alpha default");
    assert_near(rp->int_ior, 1.49f, 0.0f, "polypropylene");
    assert_near(rp->reflectance.value.y, 0.5f, 0.0f, "diffuse default");
    /* the tables: transmittance near 1 - F(1) = 0.961 at normal incidence, an internal reflectance in (0, 1) */
    assert_true(rp->rough_transmittance[PN_ROUGH_TRANSMITTANCE_RES - 1] > 0.9f);
    assert_true(rp->rough_internal_reflectance > 0.3f && rp->rough_internal_reflectance < 0.8f);
    assert_int_equal(rq->distribution, MICROFACET_GGX);
    assert_true(rq->nonlinear);
    assert_vec(rq->reflectance.value, 0.1f, 0.2f, 0.3f, 0.0f, "diffuse");
    assert_true(rq->rough_internal_reflectance != rp->rough_internal_reflectance);
    scene_clear(&s);
    expect_error(HEAD "<bsdf type=\"roughplastic\">\n<texture type=\"bitmap\" name=\"alpha\">"
                 "<string name=\"filename\" value=\"tex.pfm\"/></texture></bsdf></scene>",
                 PN_ERROR_UNSUPPORTED, "textured alpha", NULL);
    load_ok(HEAD "<bsdf type=\"thindielectric\"><rgb name=\"specular_transmittance\" value=\"0.5\"/></bsdf></scene>", &s);
    assert_int_equal(s.bsdfs[0].kind, BSDF_THINDIELECTRIC);
    assert_near(s.bsdfs[0].int_ior, 1.5046f, 0.0f, "bk7");
    assert_near(s.bsdfs[0].specular_transmittance.value.y, 0.5f, 0.0f, "transmittance");
    scene_clear(&s);
    expect_error(HEAD "<bsdf type=\"roughplastic\">\n<float name=\"int_ior\" value=\"1.2\"/>"
                 "<float name=\"ext_ior\" value=\"1.2\"/></bsdf></scene>",
                 PN_ERROR_SCENE, "<string>:2:", "must differ");
}

/* checkerboard: Mitsuba's pattern (color0 where u and v are on the same side of 1/2 after to_uv, repeating)
 * from a 2 x 2 nearest texture; colors must be numbers. */
static void test_checkerboard(void **state)
{
    (void)state;
    scene s;
    load_ok(HEAD "<bsdf type=\"diffuse\"><texture type=\"checkerboard\" name=\"reflectance\" id=\"chk\">"
                 "<rgb name=\"color0\" value=\"1 0 0\"/><rgb name=\"color1\" value=\"0 0 1\"/>"
                 "<transform name=\"to_uv\"><scale x=\"2\" y=\"2\"/></transform></texture></bsdf>"
                 "<bsdf type=\"diffuse\"><texture type=\"checkerboard\" name=\"reflectance\"/></bsdf></scene>",
            &s);
    assert_int_equal(s.texture_count, 2);
    const texture *t = &s.textures[0];
    assert_string_equal(t->id, "chk");
    /* uv scaled by 2: (0.1, 0.1) -> (0.2, 0.2) color0; (0.3, 0.1) -> (0.6, 0.2) color1; (0.6, 0.6) -> (1.2, 1.2)
     * repeats to (0.2, 0.2) color0; (0.1, 0.4) -> (0.2, 0.8) color1 */
    assert_vec(texture_eval(t, v2(0.1f, 0.1f)), 1.0f, 0.0f, 0.0f, 0.0f, "color0");
    assert_vec(texture_eval(t, v2(0.3f, 0.1f)), 0.0f, 0.0f, 1.0f, 0.0f, "color1");
    assert_vec(texture_eval(t, v2(0.6f, 0.6f)), 1.0f, 0.0f, 0.0f, 0.0f, "color0 repeated");
    assert_vec(texture_eval(t, v2(0.1f, 0.4f)), 0.0f, 0.0f, 1.0f, 0.0f, "color1 below");
    /* Mitsuba's defaults 0.4 and 0.2 */
    assert_vec(texture_eval(&s.textures[1], v2(0.8f, 0.9f)), 0.4f, 0.4f, 0.4f, 0.0f, "default color0");
    assert_vec(texture_eval(&s.textures[1], v2(0.2f, 0.9f)), 0.2f, 0.2f, 0.2f, 0.0f, "default color1");
    scene_clear(&s);
    expect_error(HEAD "<bsdf type=\"diffuse\"><texture type=\"checkerboard\" name=\"reflectance\">\n"
                 "<string name=\"color0\" value=\"red\"/></texture></bsdf></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "color0");
}

/* A shape without a bsdf gets Mitsuba's default, diffuse 0.5, or diffuse 0 when it emits (Mitsuba's shapes do
 * so; with 0.5 a light reflected the scene back, 0.3% of the image in bench/mitsuba_materials.py). */
static void test_default_bsdfs(void **state)
{
    (void)state;
    scene s;
    load_ok(HEAD "<shape type=\"rectangle\"><emitter type=\"area\"/></shape><shape type=\"sphere\"/></scene>", &s);
    assert_near(s.bsdfs[s.shapes[0].bsdf].reflectance.value.y, 0.0f, 0.0f, "emitter's default bsdf");
    assert_near(s.bsdfs[s.shapes[1].bsdf].reflectance.value.y, 0.5f, 0.0f, "default bsdf");
    assert_int_equal(s.bsdfs[s.shapes[0].bsdf].kind, BSDF_DIFFUSE);
    scene_clear(&s);
}

/* <shape type="cylinder">: p0, p1 and radius place Mitsuba's unit cylinder (here a mesh): every vertex on the
 * cylinder of radius r around the axis, at one of its ends, its normal radial; u = phi / 2pi from the frame's
 * first tangent, for the axis +z the x axis; a zero radius, coinciding ends and a non-uniform scale are
 * errors at their element. */
static void test_cylinder_shape(void **state)
{
    (void)state;
    scene s;
    load_ok(HEAD "<shape type=\"cylinder\"><point name=\"p0\" x=\"1\" y=\"2\" z=\"3\"/>"
                 "<point name=\"p1\" x=\"1\" y=\"2\" z=\"5\"/><float name=\"radius\" value=\"0.5\"/>"
                 "<transform name=\"to_world\"><scale value=\"2\"/></transform></shape></scene>",
            &s);
    assert_int_equal(s.shape_count, 1);
    const shape *c = &s.shapes[0];
    assert_int_equal(c->kind, SHAPE_MESH);
    for (uint32_t i = 0; i < c->vertex_count; ++i) {
        const float *p = c->positions + 3 * i, *n = c->normals + 3 * i, *t = c->texcoords + 2 * i;
        /* scaled by 2: axis x = 2, y = 4, z from 6 to 10, radius 1 */
        float dx = p[0] - 2.0f, dy = p[1] - 4.0f;
        assert_near(sqrtf(dx * dx + dy * dy), 1.0f, 1e-5f, "on the cylinder");
        assert_true(fabsf(p[2] - 6.0f) < 1e-5f || fabsf(p[2] - 10.0f) < 1e-5f);
        assert_near(t[1], (p[2] - 6.0f) / 4.0f, 1e-6f, "v along the axis");
        assert_near(n[0], dx, 1e-5f, "radial normal x");
        assert_near(n[1], dy, 1e-5f, "radial normal y");
        assert_near(n[2], 0.0f, 1e-6f, "radial normal z");
        float phi = atan2f(dy, dx);
        if (phi < 0.0f) phi += 2.0f * (float)PN_PI;
        if (t[0] < 1.0f) assert_near(t[0], phi / (2.0f * (float)PN_PI), 1e-5f, "u around the axis");
    }
    scene_clear(&s);
    expect_error(HEAD "<shape type=\"cylinder\">\n<float name=\"radius\" value=\"0\"/></shape></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "radius");
    expect_error(HEAD "<shape type=\"cylinder\"><point name=\"p1\" x=\"0\" y=\"0\" z=\"0\"/>\n</shape></scene>",
                 PN_ERROR_SCENE, "<string>:2:", "coincide");
    expect_error(HEAD "<shape type=\"cylinder\">\n<transform name=\"to_world\"><scale x=\"2\"/></transform>"
                      "</shape></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "uniformly");
}

/* <shape type="serialized">: the file's face-normals flag unless face_normals says otherwise; shape_index beyond
 * the file is an error at the element. (The format itself: test_mesh_io.) */
static void test_serialized_shape(void **state)
{
    (void)state;
    unsigned char raw[128], file[256];
    size_t n = 0;
    const uint32_t head[5] = {0x1010u, 3, 0, 1, 0}; /* flags (face normals, float), 3 vertices, 1 triangle */
    memcpy(raw, head, 20);
    n = 20;
    const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    memcpy(raw + n, pos, sizeof pos);
    n += sizeof pos;
    const uint32_t tri[3] = {0, 1, 2};
    memcpy(raw + n, tri, sizeof tri);
    n += sizeof tri;
    file[0] = 0x1C;
    file[1] = 0x04;
    file[2] = 3;
    file[3] = 0;
    uLongf clen = sizeof file - 4;
    assert_int_equal(compress2(file + 4, &clen, raw, n, 6), Z_OK);
    char path[64];
    snprintf(path, sizeof path, "/tmp/pn_serialized_%d.serialized", (int)getpid());
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(file, 1, 4 + clen, f), 4 + clen);
    fclose(f);
    char xml[512];
    scene s;
    snprintf(xml, sizeof xml, HEAD "<shape type=\"serialized\"><string name=\"filename\" value=\"%s\"/></shape>"
                                   "<shape type=\"serialized\"><string name=\"filename\" value=\"%s\"/>"
                                   "<boolean name=\"face_normals\" value=\"false\"/></shape></scene>", path, path);
    load_ok(xml, &s);
    assert_int_equal(s.shape_count, 2);
    assert_int_equal(s.shapes[0].face_count, 1);
    assert_true(s.shapes[0].face_normals);
    assert_false(s.shapes[1].face_normals);
    scene_clear(&s);
    snprintf(xml, sizeof xml, HEAD "<shape type=\"serialized\">\n<string name=\"filename\" value=\"%s\"/>"
                                   "<integer name=\"shape_index\" value=\"1\"/></shape></scene>", path);
    /* this file has no end-of-file table (one shape): what lies there is taken for one and does not fit */
    expect_error(xml, PN_ERROR_PARSE, "<string>:2:", "shape table");
    remove(path);
}

/* <spectrum> at wavelengths, as Mitsuba's RGB variants read it: the Cornell box's red wall gives Mitsuba's own
 * colour (mi.spectrum_list_to_srgb: 0.49132, 0.049228, 0.050922); a flat reflectance stays grey within 1% (D65 is
 * sRGB's white); an emitter's spectrum is not weighted by D65 and not clamped to 1, and a flat emission is
 * value * the sRGB of a flat spectrum (1.204794, 0.948291, 0.908916), as Mitsuba; malformed pairs are errors. */
static void test_spectra(void **state)
{
    (void)state;
    scene s;
    load_ok(HEAD "<bsdf type=\"diffuse\"><spectrum name=\"reflectance\" value=\"400:0.04, 404:0.046, 408:0.048, "
                 "412:0.053, 416:0.049, 420:0.05, 424:0.053, 428:0.055, 432:0.057, 436:0.056, 440:0.059, 444:0.057, "
                 "448:0.061, 452:0.061, 456:0.06, 460:0.062, 464:0.062, 468:0.062, 472:0.061, 476:0.062, 480:0.06, "
                 "484:0.059, 488:0.057, 492:0.058, 496:0.058, 500:0.058, 504:0.056, 508:0.055, 512:0.056, 516:0.059, "
                 "520:0.057, 524:0.055, 528:0.059, 532:0.059, 536:0.058, 540:0.059, 544:0.061, 548:0.061, 552:0.063, "
                 "556:0.063, 560:0.067, 564:0.068, 568:0.072, 572:0.08, 576:0.09, 580:0.099, 584:0.124, 588:0.154, "
                 "592:0.192, 596:0.255, 600:0.287, 604:0.349, 608:0.402, 612:0.443, 616:0.487, 620:0.513, 624:0.558, "
                 "628:0.584, 632:0.62, 636:0.606, 640:0.609, 644:0.651, 648:0.612, 652:0.61, 656:0.65, 660:0.638, "
                 "664:0.627, 668:0.62, 672:0.63, 676:0.628, 680:0.642, 684:0.639, 688:0.657, 692:0.639, 696:0.635, "
                 "700:0.642\"/></bsdf>\n"
                 "<bsdf type=\"diffuse\"><spectrum name=\"reflectance\" value=\"400:0.78, 500:0.78, 600:0.78, 700:0.78\"/></bsdf>\n"
                 "<shape type=\"rectangle\"><emitter type=\"area\"><spectrum name=\"radiance\" "
                 "value=\"400:0, 500:8, 600:15.6, 700:18.4\"/></emitter></shape>\n"
                 "<shape type=\"rectangle\"><emitter type=\"area\"><spectrum name=\"radiance\" value=\"2\"/></emitter></shape>"
                 "</scene>",
            &s);
    assert_vec(s.bsdfs[0].reflectance.value, 0.49132f, 0.049228f, 0.050922f, 1e-4f, "red wall");
    for (int k = 0; k < 3; ++k) assert_near(v3_get(s.bsdfs[1].reflectance.value, k), 0.78f, 0.0078f, "flat");
    /* Mitsuba: 20.7108, 10.8546, 2.77115 */
    assert_vec(s.emitters[0].radiance.value, 20.7108f, 10.8546f, 2.77115f, 2e-3f, "light");
    assert_vec(s.emitters[1].radiance.value, 2.0f * 1.204794f, 2.0f * 0.948291f, 2.0f * 0.908916f, 1e-5f, "flat light");
    scene_clear(&s);
    expect_error(HEAD "<bsdf type=\"diffuse\">\n<spectrum name=\"reflectance\" value=\"500:0.5, 400:0.5\"/></bsdf></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "wavelength above the last");
    expect_error(HEAD "<bsdf type=\"diffuse\">\n<spectrum name=\"reflectance\" value=\"500:0.5\"/></bsdf></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "at least two");
    expect_error(HEAD "<bsdf type=\"diffuse\">\n<spectrum name=\"reflectance\" value=\"500:x, 600:1\"/></bsdf></scene>",
                 PN_ERROR_SCENE, "<string>:3:", "pair 1");
}

/* Several sensors: each from the defaults with its own film and sampler, kept in file order; the first is the
 * one rendered. */
static void test_sensors(void **state)
{
    (void)state;
    scene s;
    load_ok(HEAD "<sensor type=\"perspective\"><film type=\"hdrfilm\"><integer name=\"width\" value=\"40\"/>"
                 "<integer name=\"height\" value=\"30\"/></film></sensor>\n"
                 "<sensor type=\"perspective\"><float name=\"fov\" value=\"60\"/>"
                 "<sampler type=\"independent\"><integer name=\"sample_count\" value=\"7\"/></sampler></sensor></scene>",
            &s);
    assert_int_equal(s.sensor_count, 2);
    assert_int_equal(s.sensor_index, 0);
    assert_int_equal(s.sensor.width, 40);
    assert_int_equal(s.sensors[0].height, 30);
    assert_int_equal(s.sensors[1].width, 768); /* the defaults again, not the first sensor's film */
    assert_int_equal(s.sensors[1].spp, 7);
    assert_near(s.sensors[1].fov, 60.0f, 0.0f, "fov");
    assert_int_not_equal(s.sensors[0].spp, 7);
    scene_clear(&s);
    load_ok(HEAD "<shape type=\"sphere\"/></scene>", &s);
    assert_int_equal(s.sensor_count, 0); /* no sensor: the default one renders */
    scene_clear(&s);
}

/* The texture budget (12 bytes a texel, textures and environment maps together): the 2 x 1 tex.pfm takes 24
 * bytes; a texture that would exceed what is left is refused naming the file and the scene's line (a 780 KB
 * PNG decoded to 4 GB, and any number of textures could be loaded). */
static void test_texture_budget(void **state)
{
    (void)state;
    static const char one[] = HEAD "<texture type=\"bitmap\" id=\"a\">\n<string name=\"filename\" value=\"tex.pfm\"/>"
                              "</texture></scene>";
    static const char two[] = HEAD "<texture type=\"bitmap\" id=\"a\"><string name=\"filename\" value=\"tex.pfm\"/>"
                              "</texture>\n<emitter type=\"envmap\"><string name=\"filename\" value=\"tex.pfm\"/>"
                              "</emitter></scene>";
    scene s;
    errbuf err;
    memset(&s, 0, sizeof s);
    assert_int_equal(scene_load_xml_string(&s, one, DATA, NULL, 0, 24, &err), PN_OK);
    scene_clear(&s);
    memset(&s, 0, sizeof s);
    assert_int_equal(scene_load_xml_string(&s, one, DATA, NULL, 0, 23, &err), PN_ERROR_SCENE);
    assert_non_null(strstr(err.msg, "<string>:2:"));
    assert_non_null(strstr(err.msg, "tex.pfm"));
    assert_non_null(strstr(err.msg, "texture budget"));
    assert_null(s.textures);
    /* the budget is the scene's: the second texture finds 24 of 47 bytes used */
    memset(&s, 0, sizeof s);
    assert_int_equal(scene_load_xml_string(&s, two, DATA, NULL, 0, 48, &err), PN_OK);
    scene_clear(&s);
    memset(&s, 0, sizeof s);
    assert_int_equal(scene_load_xml_string(&s, two, DATA, NULL, 0, 47, &err), PN_ERROR_SCENE);
    assert_non_null(strstr(err.msg, "<string>:3:"));
    assert_non_null(strstr(err.msg, "texture budget"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_complete_scene),
        cmocka_unit_test(test_defaults_without_sensor),
        cmocka_unit_test(test_focal_length),
        cmocka_unit_test(test_substitution),
        cmocka_unit_test(test_transform_order),
        cmocka_unit_test(test_sphere_to_world),
        cmocka_unit_test(test_refs_and_twosided),
        cmocka_unit_test(test_textures),
        cmocka_unit_test(test_emitters_and_integrators),
        cmocka_unit_test(test_error_positions),
        cmocka_unit_test(test_bad_numbers),
        cmocka_unit_test(test_expansion_cap),
        cmocka_unit_test(test_many_ids),
        cmocka_unit_test(test_limits),
        cmocka_unit_test(test_anisotropic_roughconductor),
        cmocka_unit_test(test_nested_bsdfs),
        cmocka_unit_test(test_unsupported_content),
        cmocka_unit_test(test_lookat_without_up),
        cmocka_unit_test(test_files),
        cmocka_unit_test(test_texture_budget),
        cmocka_unit_test(test_roughplastic),
        cmocka_unit_test(test_checkerboard),
        cmocka_unit_test(test_sensors),
        cmocka_unit_test(test_spectra),
        cmocka_unit_test(test_serialized_shape),
        cmocka_unit_test(test_cylinder_shape),
        cmocka_unit_test(test_default_bsdfs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
