/* Mitsuba 3 scenes that load unchanged: <include> and <path>, references to
 * objects declared later, top-level area emitters referenced from shapes,
 * unused properties as warnings (errors when strict), -D defining a
 * $name without a <default>, and samplers, films and filters declared with
 * an id and referenced. Good scenes are checked for their content, bad
 * ones for their status and "file:line:" (tests/data/compat holds the
 * scene files). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <dirent.h>

#include <cmocka.h>

#include "io/loader.h"

#define DATA PN_TEST_DATA "/compat"
#define HEAD "<scene version=\"3.0.0\">\n"

/* Loads a file (xml NULL) or a string, non-strict unless asked, with the
 * given defines; the warnings go to *w. */
static pn_status load(const char *path, const char *xml, const char *base_dir, bool strict, const pn_define *defs,
                      size_t ndefs, scene *s, warning_list *w, errbuf *err)
{
    memset(s, 0, sizeof *s);
    memset(err, 0, sizeof *err);
    memset(w, 0, sizeof *w);
    scene_load_opts o = {defs, ndefs, PN_DEFAULT_TEXTURE_BUDGET, strict, w};
    return xml ? scene_load_xml_string_opts(s, xml, base_dir, &o, err) : scene_load_xml_file_opts(s, path, &o, err);
}

static void load_ok(const char *path, const char *xml, scene *s, warning_list *w)
{
    errbuf err;
    pn_status st = load(path, xml, DATA, false, NULL, 0, s, w, &err);
    if (st != PN_OK) {
        print_error("load failed: %s\n", err.msg);
        fail();
    }
}

/* Expects status `want` and a message holding sub1 and sub2 (NULL: none). */
static void expect_error(const char *path, const char *xml, bool strict, pn_status want, const char *sub1,
                         const char *sub2)
{
    scene s;
    errbuf err;
    warning_list w;
    pn_status st = load(path, xml, DATA, strict, NULL, 0, &s, &w, &err);
    if (st != want || !strstr(err.msg, sub1) || (sub2 && !strstr(err.msg, sub2))) {
        print_error("status %d (want %d), message: %s\n(want '%s'%s%s)\n%s\n", (int)st, (int)want, err.msg, sub1,
                    sub2 ? " and " : "", sub2 ? sub2 : "", xml ? xml : path);
        fail();
    }
    assert_int_equal(s.shape_count, 0);
    warnings_clear(&w);
}

static const shape *find_shape(const scene *s, const char *id)
{
    for (uint32_t i = 0; i < s->shape_count; ++i)
        if (s->shapes[i].id && strcmp(s->shapes[i].id, id) == 0) return &s->shapes[i];
    print_error("no shape '%s'\n", id);
    fail();
    return NULL;
}

/* ---- include and path ------------------------------------------------------ */
static void test_include_and_path(void **state)
{
    (void)state;
    scene s;
    warning_list w;
    load_ok(DATA "/main.xml", NULL, &s, &w);
    assert_int_equal(w.count, 0);
    assert_int_equal(s.shape_count, 3);
    /* document order across the include: inside, mesh (from the include), then after */
    assert_string_equal(s.shapes[0].id, "inside");
    assert_string_equal(s.shapes[1].id, "mesh");
    assert_string_equal(s.shapes[2].id, "after");
    /* $r of main.xml's <default> inside the include; $late of the include's <default> after it */
    assert_float_equal(s.shapes[0].radius, 2.0f, 0.0f);
    assert_float_equal(s.shapes[2].radius, 3.0f, 0.0f);
    /* tri.obj found in meshes/ through <path>: 3 vertices, 1 face */
    assert_int_equal(s.shapes[1].vertex_count, 3);
    assert_int_equal(s.shapes[1].face_count, 1);
    /* parts/bsdf.xml's root is a bsdf (not a <scene>): it stands where the include was */
    const bsdf *red = &s.bsdfs[s.shapes[2].bsdf];
    assert_string_equal(red->id, "red");
    assert_float_equal(red->reflectance.value.x, 0.8f, 1e-7f);
    assert_float_equal(red->reflectance.value.y, 0.1f, 1e-7f);
    scene_clear(&s);

    /* from a string: includes resolve against base_dir; an include inside an object gives it a nested object */
    load_ok(NULL, HEAD "<shape type=\"sphere\"><include filename=\"parts/bsdf.xml\"/></shape></scene>", &s, &w);
    assert_int_equal(s.bsdf_count, 1);
    assert_string_equal(s.bsdfs[s.shapes[0].bsdf].id, "red");
    scene_clear(&s);
}

/* Mitsuba prepends each <path> to its file resolver: the latest is searched
 * first, the scene's folder after every <path>. alt/tri.obj is a square (4
 * vertices), meshes/tri.obj and loader/tri.obj triangles (3). */
static void test_path_order(void **state)
{
    (void)state;
    static const char *const orders[2] = {"<path value=\"meshes\"/><path value=\"alt\"/>",
                                          "<path value=\"alt\"/><path value=\"meshes\"/>"};
    static const uint32_t want[2] = {4, 3};
    for (int k = 0; k < 2; ++k) {
        char xml[512];
        snprintf(xml, sizeof xml, HEAD "%s<shape type=\"obj\"><string name=\"filename\" value=\"tri.obj\"/></shape></scene>",
                 orders[k]);
        scene s;
        warning_list w;
        load_ok(NULL, xml, &s, &w);
        assert_int_equal(s.shapes[0].vertex_count, want[k]);
        scene_clear(&s);
    }
    /* a <path> (absolute here) before the scene's own folder (tests/data/loader, which has tri.obj) */
    scene s;
    warning_list w;
    errbuf err;
    assert_int_equal(load(NULL, HEAD "<path value=\"" DATA "/alt\"/><shape type=\"obj\"><string name=\"filename\" "
                                     "value=\"tri.obj\"/></shape></scene>",
                          PN_TEST_DATA "/loader", false, NULL, 0, &s, &w, &err),
                     PN_OK);
    assert_int_equal(s.shapes[0].vertex_count, 4);
    scene_clear(&s);
}

static void test_include_errors(void **state)
{
    (void)state;
    /* an error inside an included file names that file and its line */
    expect_error(DATA "/bad_inside.xml", NULL, false, PN_ERROR_SCENE, DATA "/parts/bad.xml:4:", "radius");
    expect_error(DATA "/malformed_inside.xml", NULL, false, PN_ERROR_PARSE, DATA "/parts/malformed.xml:3:",
                 "(included from " DATA "/malformed_inside.xml:3)");
    /* a.xml -> b.xml -> ../cycle/a.xml, the first file by another name */
    expect_error(DATA "/cycle/a.xml", NULL, false, PN_ERROR_SCENE, DATA "/cycle/b.xml:3:", "includes itself");
    /* each of l1 .. l8 includes the next twice: 510 includes, refused at the 257th */
    expect_error(DATA "/deep/l1.xml", NULL, false, PN_ERROR_SCENE, "more than 256 includes", NULL);
    /* n1 -> n2 -> ... -> n17: the 16th nested include is refused where n16 makes it */
    expect_error(DATA "/deep/n1.xml", NULL, false, PN_ERROR_SCENE, DATA "/deep/n16.xml:2:", "deeper than 15");
    expect_error(NULL, HEAD "\n<include filename=\"parts/none.xml\"/></scene>", false, PN_ERROR_IO, "<string>:3:",
                 "file not found");
    expect_error(NULL, HEAD "<include filename=\"parts/bsdf.xml\">\n<float name=\"x\" value=\"1\"/></include></scene>",
                 false, PN_ERROR_SCENE, "<string>:3:", "inside <include>");
    expect_error(NULL, HEAD "<include file=\"parts/bsdf.xml\"/></scene>", false, PN_ERROR_SCENE, "<string>:2:",
                 "'file'");
    expect_error(NULL, HEAD "<shape type=\"sphere\">\n<path value=\"meshes\"/></shape></scene>", false, PN_ERROR_SCENE,
                 "<string>:3:", "<path> must be a child of <scene>");
    expect_error(NULL, HEAD "\n<path value=\"no_such_folder\"/></scene>", false, PN_ERROR_IO, "<string>:3:",
                 "folder not found");
    /* a file, not a folder */
    expect_error(NULL, HEAD "<path value=\"main.xml\"/></scene>", false, PN_ERROR_IO, "<string>:2:", "folder not found");
    /* the ids of included files share the scene's: a repeat names the first's file */
    expect_error(NULL, HEAD "<include filename=\"parts/bsdf.xml\"/>\n<bsdf type=\"diffuse\" id=\"red\"/></scene>", false,
                 PN_ERROR_SCENE, "<string>:3:", "duplicate id 'red' (already used by the bsdf at line 1 of");
}

/* ---- references -------------------------------------------------------------- */
static void test_forward_references(void **state)
{
    (void)state;
    scene s;
    warning_list w;
    load_ok(DATA "/forward.xml", NULL, &s, &w);
    assert_int_equal(w.count, 0);
    /* the top-level area emitter belongs to the shape that references it */
    const shape *lamp = find_shape(&s, "lamp");
    assert_int_equal(s.emitter_count, 1);
    assert_int_equal(lamp->emitter, 0);
    assert_int_equal(s.emitters[0].kind, EMITTER_AREA);
    assert_string_equal(s.emitters[0].id, "light");
    assert_int_equal(s.emitters[0].shape, (int32_t)(lamp - s.shapes));
    assert_float_equal(s.emitters[0].radiance.value.x, 4.0f, 0.0f);
    /* white and gold are declared after the shapes that reference them */
    assert_string_equal(s.bsdfs[lamp->bsdf].id, "white");
    const bsdf *box = &s.bsdfs[find_shape(&s, "box")->bsdf];
    assert_int_equal(box->kind, BSDF_CONDUCTOR);
    assert_true(box->twosided);
    /* the texture nested in white, referenced after it: one texture, shared */
    assert_int_equal(s.texture_count, 1);
    assert_int_equal(s.bsdfs[lamp->bsdf].reflectance.tex, 0);
    assert_int_equal(s.bsdfs[find_shape(&s, "ball")->bsdf].reflectance.tex, 0);
    /* gold and white each once, the twosided copy of gold, and ball's diffuse */
    assert_int_equal(s.bsdf_count, 4);
    scene_clear(&s);

    /* a texture referenced before the bsdf that nests it is built once, at the reference */
    load_ok(NULL, HEAD "<shape type=\"sphere\"><bsdf type=\"diffuse\"><ref name=\"reflectance\" id=\"t\"/></bsdf></shape>"
                       "<bsdf type=\"diffuse\" id=\"b\"><texture type=\"bitmap\" name=\"reflectance\" id=\"t\">"
                       "<string name=\"filename\" value=\"../loader/tex.pfm\"/></texture></bsdf></scene>",
            &s, &w);
    assert_int_equal(s.texture_count, 1);
    assert_int_equal(s.bsdfs[1].reflectance.tex, 0);
    scene_clear(&s);
}

static void test_reference_errors(void **state)
{
    (void)state;
    expect_error(NULL, HEAD "<shape type=\"sphere\">\n<ref id=\"nothere\"/></shape></scene>", false, PN_ERROR_SCENE,
                 "<string>:3:", "unknown id");
    /* a reference back into the object being built */
    expect_error(NULL, HEAD "<bsdf type=\"twosided\" id=\"a\">\n<ref id=\"a\"/></bsdf></scene>", false, PN_ERROR_SCENE,
                 "<string>:3:", "reference cycle");
    expect_error(NULL, HEAD "<bsdf type=\"twosided\" id=\"a\"><ref id=\"b\"/></bsdf>\n"
                            "<bsdf type=\"twosided\" id=\"b\">\n<ref id=\"a\"/></bsdf></scene>",
                 false, PN_ERROR_SCENE, "<string>:4:", "reference cycle (the bsdf 'a' at line 2");
    /* Mitsuba: an area emitter is attached to a single shape */
    expect_error(NULL, HEAD "<emitter type=\"area\" id=\"l\"/>\n<shape type=\"sphere\"><ref id=\"l\"/></shape>\n"
                            "<shape type=\"sphere\">\n<ref id=\"l\"/></shape></scene>",
                 false, PN_ERROR_SCENE, "<string>:5:", "already attached to another shape");
    expect_error(NULL, HEAD "<shape type=\"sphere\"><ref id=\"l\"/></shape>\n<shape type=\"sphere\">\n"
                            "<emitter type=\"area\" id=\"l\"/></shape></scene>",
                 false, PN_ERROR_SCENE, "<string>:4:", "already attached to another shape");
    expect_error(NULL, HEAD "<emitter type=\"point\" id=\"p\"/>\n<shape type=\"sphere\">\n<ref id=\"p\"/></shape></scene>",
                 false, PN_ERROR_SCENE, "<string>:4:", "not a point emitter");
    /* the emitter's own errors are reported where it is declared */
    expect_error(NULL, HEAD "<emitter type=\"area\" id=\"l\">\n<float name=\"radiance\" value=\"x\"/></emitter>\n"
                            "<shape type=\"sphere\"><ref id=\"l\"/></shape></scene>",
                 false, PN_ERROR_SCENE, "<string>:3:", "radiance");
}

/* ---- warnings ------------------------------------------------------------------- */
static void test_unused_properties(void **state)
{
    (void)state;
    scene s;
    warning_list w;
    load_ok(DATA "/unused.xml", NULL, &s, &w);
    /* the film is read, the ignored properties reported with their lines */
    assert_int_equal(s.sensor.width, 32);
    assert_int_equal(w.count, 3);
    assert_non_null(strstr(w.msgs[0], DATA "/unused.xml:4:"));
    assert_non_null(strstr(w.msgs[0], "'focus_distance'"));
    assert_non_null(strstr(w.msgs[1], DATA "/unused.xml:8:"));
    assert_non_null(strstr(w.msgs[1], "'banner'"));
    assert_non_null(strstr(w.msgs[2], DATA "/unused.xml:11:"));
    assert_non_null(strstr(w.msgs[2], "'spare' is not referenced by any shape"));
    assert_int_equal(s.emitter_count, 0);
    warnings_clear(&w);
    scene_clear(&s);
    /* strict: the first warning is the error */
    expect_error(DATA "/unused.xml", NULL, true, PN_ERROR_SCENE, DATA "/unused.xml:4:", "strict");
    /* wrong kinds and values stay errors */
    expect_error(NULL, HEAD "<sensor type=\"perspective\">\n<string name=\"fov\" value=\"45\"/></sensor></scene>", false,
                 PN_ERROR_SCENE, "<string>:3:", "must be a <float>");
    expect_error(NULL, HEAD "<shape type=\"sphere\">\n<float name=\"radius\" value=\"0\"/></shape></scene>", false,
                 PN_ERROR_SCENE, "<string>:3:", "radius");
    /* so do unused nested objects */
    expect_error(NULL, HEAD "<shape type=\"sphere\">\n<sensor type=\"perspective\"/></shape></scene>", false,
                 PN_ERROR_SCENE, "<string>:3:", "nested <sensor> is not used");
    /* more warnings than kept are counted */
    char xml[16384];
    size_t n = (size_t)snprintf(xml, sizeof xml, HEAD "<shape type=\"sphere\">");
    for (int i = 0; i < PN_MAX_WARNINGS + 5; ++i)
        n += (size_t)snprintf(xml + n, sizeof xml - n, "<float name=\"x%d\" value=\"1\"/>", i);
    snprintf(xml + n, sizeof xml - n, "</shape></scene>");
    load_ok(NULL, xml, &s, &w);
    assert_int_equal(w.count, PN_MAX_WARNINGS);
    assert_int_equal(w.dropped, 5);
    warnings_clear(&w);
    scene_clear(&s);
}

/* ---- -D ------------------------------------------------------------------------- */
static void test_define_without_default(void **state)
{
    (void)state;
    static const char xml[] = HEAD "<sensor type=\"perspective\"><sampler type=\"independent\">"
                                   "<integer name=\"sample_count\" value=\"$spp\"/></sampler></sensor></scene>";
    pn_define d[2] = {{"spp", "16"}, {"typo", "1"}};
    scene s;
    warning_list w;
    errbuf err;
    assert_int_equal(load(NULL, xml, DATA, false, d, 1, &s, &w, &err), PN_OK);
    assert_int_equal(s.sensor.spp, 16);
    scene_clear(&s);
    /* without it, $spp is undefined; a -D that nothing uses stays an error */
    assert_int_equal(load(NULL, xml, DATA, false, NULL, 0, &s, &w, &err), PN_ERROR_SCENE);
    assert_non_null(strstr(err.msg, "'$spp'"));
    assert_int_equal(load(NULL, xml, DATA, false, d, 2, &s, &w, &err), PN_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(err.msg, "'typo'"));
    /* a -D used only inside an included file counts as used */
    pn_define r = {"late", "5"};
    assert_int_equal(load(DATA "/main.xml", NULL, NULL, false, &r, 1, &s, &w, &err), PN_OK);
    assert_float_equal(find_shape(&s, "after")->radius, 5.0f, 0.0f);
    scene_clear(&s);
}

/* ---- the compatibility scenes ----------------------------------------------- */
/* Every scene of tests/data/compat/features (written for Mitsuba 3, one feature each; bench/mitsuba_compat.py
 * renders them with both renderers) loads unchanged, strictly (no warning), with a shape and a light. */
static void test_feature_scenes(void **state)
{
    (void)state;
    DIR *d = opendir(DATA "/features");
    assert_non_null(d);
    unsigned count = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        size_t n = strlen(e->d_name);
        if (n < 5 || strcmp(e->d_name + n - 4, ".xml") != 0) continue;
        char path[512];
        snprintf(path, sizeof path, DATA "/features/%s", e->d_name);
        scene s;
        warning_list w;
        errbuf err;
        pn_status st = load(path, NULL, NULL, true, NULL, 0, &s, &w, &err);
        if (st != PN_OK) {
            print_error("%s: %s\n", e->d_name, err.msg);
            fail();
        }
        assert_int_equal(w.count, 0);
        assert_true(s.shape_count > 0 && s.emitter_count > 0);
        scene_clear(&s);
        warnings_clear(&w);
        ++count;
    }
    closedir(d);
    /* the set of bench/mitsuba_compat.py (a scene lost would go unnoticed) */
    assert_true(count >= 13);
}

/* ---- sensors and their parts ------------------------------------------------------ */
/* Top-level samplers, films and filters with an id, referenced from sensors
 * and films (Mitsuba's documentation scenes share one sampler so); the
 * orthographic and thinlens sensors. */
/* normalmap, bumpmap and mesh_attribute: what the feature scenes load to,
 * the integer-colour warning Mitsuba gives too, and the errors. */
#define EMIT "<emitter type=\"constant\"/>"
#define TRI "<shape type=\"ply\"><string name=\"filename\" value=\"meshes/uchar_colors.ply\"/>\n"
static void test_shading_plugins(void **state)
{
    (void)state;
    scene s;
    warning_list w;
    load_ok(DATA "/features/normalmap.xml", NULL, &s, &w);
    assert_int_equal(s.bsdfs[s.shapes[0].bsdf].kind, BSDF_NORMALMAP);
    assert_true(s.bsdfs[s.shapes[0].bsdf].twosided && s.bsdfs[s.shapes[0].bsdf].shadowing);
    assert_int_equal(s.bsdfs[s.bsdfs[s.shapes[1].bsdf].nested[0]].kind, BSDF_DIFFUSE);
    scene_clear(&s);
    warnings_clear(&w);
    load_ok(DATA "/features/bumpmap.xml", NULL, &s, &w);
    assert_int_equal(s.bsdfs[s.shapes[1].bsdf].kind, BSDF_BUMPMAP);
    assert_true(s.bsdfs[s.shapes[1].bsdf].bump_scale == 0.05f);
    scene_clear(&s);
    warnings_clear(&w);
    load_ok(DATA "/features/mesh_attribute.xml", NULL, &s, &w);
    assert_int_equal(s.shapes[0].attribute_count, 2);
    assert_string_equal(s.shapes[0].attributes[0].name, "vertex_color");
    assert_string_equal(s.shapes[0].attributes[1].name, "vertex_gloss");
    scene_clear(&s);
    warnings_clear(&w);
    /* uchar colours are taken as they are (0-255), with Mitsuba's warning */
    load_ok(NULL, HEAD EMIT TRI "<bsdf type=\"diffuse\"><texture type=\"mesh_attribute\" name=\"reflectance\">"
                  "<string name=\"name\" value=\"vertex_color\"/></texture></bsdf></shape></scene>", &s, &w);
    assert_int_equal(w.count, 1);
    assert_non_null(strstr(w.msgs[0], "integer fields"));
    assert_true(s.shapes[0].attributes[0].data[0] == 255.0f);
    scene_clear(&s);
    warnings_clear(&w);
    expect_error(NULL, HEAD EMIT TRI "<bsdf type=\"diffuse\"><texture type=\"mesh_attribute\" name=\"reflectance\">"
                 "<string name=\"name\" value=\"vertex_uv\"/></texture></bsdf></shape></scene>", false,
                 PN_ERROR_SCENE, "no attribute 'vertex_uv'", NULL);
    expect_error(NULL, HEAD EMIT TRI "<bsdf type=\"diffuse\"><texture type=\"mesh_attribute\" name=\"reflectance\">"
                 "<string name=\"name\" value=\"face_color\"/></texture></bsdf></shape></scene>", false,
                 PN_ERROR_UNSUPPORTED, "face attributes", NULL);
    expect_error(NULL, HEAD EMIT TRI "<bsdf type=\"diffuse\"><texture type=\"mesh_attribute\" name=\"reflectance\">"
                 "<string name=\"name\" value=\"color\"/></texture></bsdf></shape></scene>", false,
                 PN_ERROR_SCENE, "must start with vertex_", NULL);
    expect_error(NULL, HEAD TRI "<emitter type=\"area\"><texture type=\"mesh_attribute\" name=\"radiance\">"
                 "<string name=\"name\" value=\"vertex_color\"/></texture></emitter></shape></scene>", false,
                 PN_ERROR_UNSUPPORTED, "mesh_attribute", "radiance");
    expect_error(NULL, HEAD EMIT "<shape type=\"sphere\"><bsdf type=\"bumpmap\"><texture type=\"checkerboard\"/>"
                 "<bsdf type=\"diffuse\"/></bsdf></shape></scene>", false, PN_ERROR_UNSUPPORTED, "meshes only", NULL);
    expect_error(NULL, HEAD EMIT "<shape type=\"rectangle\"><bsdf type=\"blendbsdf\"><float name=\"weight\" "
                 "value=\"0.5\"/><bsdf type=\"normalmap\"><rgb name=\"normalmap\" value=\"0.5,0.5,1\"/>"
                 "<bsdf type=\"diffuse\"/></bsdf><bsdf type=\"diffuse\"/></bsdf></shape></scene>", false,
                 PN_ERROR_UNSUPPORTED, "normalmap or bumpmap nested", NULL);
    expect_error(NULL, HEAD EMIT "<shape type=\"rectangle\"><bsdf type=\"normalmap\"><bsdf type=\"diffuse\"/>"
                 "</bsdf></shape></scene>", false, PN_ERROR_SCENE, "needs a texture named normalmap", NULL);
    expect_error(NULL, HEAD EMIT "<shape type=\"rectangle\"><bsdf type=\"normalmap\"><rgb name=\"normalmap\" "
                 "value=\"0.5,0.5,1\"/><bsdf type=\"roughconductor\"><float name=\"alpha_u\" value=\"0.1\"/>"
                 "<float name=\"alpha_v\" value=\"0.3\"/></bsdf></bsdf></shape></scene>", false,
                 PN_ERROR_UNSUPPORTED, "anisotropic", NULL);
    expect_error(NULL, HEAD EMIT "<shape type=\"rectangle\"><bsdf type=\"bumpmap\"><bsdf type=\"diffuse\"/>"
                 "</bsdf></shape></scene>", false, PN_ERROR_SCENE, "exactly one nested texture", NULL);
}

static void test_sensor_parts(void **state)
{
    (void)state;
    scene s;
    warning_list w;
    load_ok(DATA "/sensor_parts.xml", NULL, &s, &w);
    assert_int_equal(s.sensor_count, 2);
    const sensor *a = &s.sensors[0], *b = &s.sensors[1];
    assert_int_equal(a->kind, SENSOR_ORTHOGRAPHIC);
    assert_int_equal(a->spp, 24);
    assert_int_equal(a->seed, 7);
    assert_int_equal(a->width, 40);
    assert_int_equal(a->height, 30);
    assert_int_equal(a->rfilter, RFILTER_BOX);
    assert_float_equal(a->near_clip, 0.5f, 0.0f);
    /* to_world keeps its scale: the film's half-width is 2 */
    assert_float_equal(a->to_world.m[0][0], -2.0f, 1e-6f);
    assert_int_equal(b->kind, SENSOR_THINLENS);
    assert_int_equal(b->spp, 24);
    assert_int_equal(b->width, 20);
    assert_int_equal(b->rfilter, RFILTER_TENT);
    assert_float_equal(b->aperture_radius, 0.1f, 0.0f);
    assert_float_equal(b->focus_distance, 4.0f, 0.0f);
    assert_float_equal(b->fov, 30.0f, 0.0f);
    /* the sampler nothing references is reported */
    assert_int_equal(w.count, 1);
    assert_non_null(strstr(w.msgs[0], DATA "/sensor_parts.xml:38:"));
    assert_non_null(strstr(w.msgs[0], "'spare' is not referenced by any sensor"));
    warnings_clear(&w);
    scene_clear(&s);
    /* a thinlens without focus_distance focuses at far_clip, as Mitsuba */
    load_ok(NULL, HEAD "<sensor type=\"thinlens\"><float name=\"aperture_radius\" value=\"0\"/>"
                       "<float name=\"far_clip\" value=\"50\"/></sensor></scene>", &s, &w);
    assert_float_equal(s.sensor.focus_distance, 50.0f, 0.0f);
    scene_clear(&s);
}

static void test_sensor_errors(void **state)
{
    (void)state;
    /* a part at the top level needs an id, and a second one is still an error */
    expect_error(NULL, HEAD "<sampler type=\"independent\"/>\n</scene>", false, PN_ERROR_SCENE, "<string>:2:",
                 "declared with an id");
    expect_error(NULL, HEAD "<film type=\"hdrfilm\" id=\"f\"/>\n<sensor type=\"perspective\"><ref id=\"f\"/>\n"
                            "<film type=\"hdrfilm\"/></sensor></scene>",
                 false, PN_ERROR_SCENE, "<string>:4:", "takes one film");
    /* the referenced part's own errors are reported where it is declared */
    expect_error(NULL, HEAD "<sampler type=\"independent\" id=\"s\">\n<integer name=\"sample_count\" value=\"0\"/>"
                            "</sampler>\n<sensor type=\"perspective\"><ref id=\"s\"/></sensor></scene>",
                 false, PN_ERROR_SCENE, "<string>:3:", "sample_count");
    expect_error(NULL, HEAD "<sampler type=\"stratified\" id=\"s\"/>\n<sensor type=\"perspective\"><ref id=\"s\"/>"
                            "</sensor></scene>",
                 false, PN_ERROR_UNSUPPORTED, "<string>:2:", "stratified");
    /* Mitsuba's thinlens needs its aperture_radius and refuses a scaling to_world */
    expect_error(NULL, HEAD "<sensor type=\"thinlens\">\n</sensor></scene>", false, PN_ERROR_SCENE, "<string>:2:",
                 "aperture_radius");
    expect_error(NULL, HEAD "<sensor type=\"thinlens\"><float name=\"aperture_radius\" value=\"-1\"/>\n</sensor>"
                            "</scene>",
                 false, PN_ERROR_SCENE, "<string>:2:", ">= 0");
    expect_error(NULL, HEAD "<sensor type=\"thinlens\"><float name=\"aperture_radius\" value=\"0.1\"/>\n"
                            "<float name=\"focus_distance\" value=\"0\"/></sensor></scene>",
                 false, PN_ERROR_SCENE, "<string>:3:", "focus_distance");
    expect_error(NULL, HEAD "<sensor type=\"thinlens\"><float name=\"aperture_radius\" value=\"0.1\"/>\n"
                            "<transform name=\"to_world\"><scale value=\"2\"/></transform></sensor></scene>",
                 false, PN_ERROR_SCENE, "<string>:3:", "must not scale");
    /* the orthographic sensor: a singular to_world, clip planes; it has no fov (a warning) */
    expect_error(NULL, HEAD "<sensor type=\"orthographic\">\n<transform name=\"to_world\"><scale x=\"0\"/>"
                            "</transform></sensor></scene>",
                 false, PN_ERROR_SCENE, "<string>:3:", "singular");
    expect_error(NULL, HEAD "<sensor type=\"orthographic\">\n<float name=\"near_clip\" value=\"2\"/>"
                            "<float name=\"far_clip\" value=\"1\"/></sensor></scene>",
                 false, PN_ERROR_SCENE, "<string>:2:", "near_clip < far_clip");
    expect_error(NULL, HEAD "<sensor type=\"orthographic\">\n<float name=\"fov\" value=\"30\"/></sensor></scene>",
                 true, PN_ERROR_SCENE, "<string>:3:", "'fov'");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_include_and_path),
        cmocka_unit_test(test_path_order),
        cmocka_unit_test(test_include_errors),
        cmocka_unit_test(test_forward_references),
        cmocka_unit_test(test_reference_errors),
        cmocka_unit_test(test_unused_properties),
        cmocka_unit_test(test_define_without_default),
        cmocka_unit_test(test_feature_scenes),
        cmocka_unit_test(test_shading_plugins),
        cmocka_unit_test(test_sensor_parts),
        cmocka_unit_test(test_sensor_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
