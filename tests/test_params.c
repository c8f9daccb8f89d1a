/* The parameter table through the public API: Mitsuba-style keys and sizes
 * for every kind of object (textured and untextured slots, anonymous
 * objects), exact get/set round trips, set + commit changing a render by the
 * amount linearity predicts, and clear errors for NaN values, bad indices
 * and unknown keys. Scenes come from XML strings; their mesh and texture
 * files are written into a temporary folder first. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "penumbra/penumbra.h"

static char dir_[256];
static pn_context *ctx_;

/* The 2 x 2 texture every textured slot uses: distinct texel values so that
 * a get that read the wrong floats would show. */
static const float tex_[12] = {0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f, 0.7f, 0.8f, 0.9f, 0.25f, 0.35f, 0.45f};

static int setup(void **state)
{
    (void)state;
    snprintf(dir_, sizeof dir_, "/tmp/pn_params_XXXXXX");
    if (!mkdtemp(dir_)) return -1;
    if (pn_context_create(2, &ctx_) != PN_OK) return -1;
    char path[512];
    snprintf(path, sizeof path, "%s/t.pfm", dir_);
    if (pn_image_write(ctx_, path, 2, 2, 3, tex_) != PN_OK) return -1;
    /* a triangle with texcoords and no normals */
    snprintf(path, sizeof path, "%s/tri.obj", dir_);
    FILE *f = fopen(path, "wb");
    if (!f) return -1;
    fputs("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n", f);
    fclose(f);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    pn_context_destroy(ctx_);
    char cmd[512];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir_);
    return system(cmd) == 0 ? 0 : -1;
}

static pn_scene *load(const char *xml)
{
    pn_scene *sc = NULL;
    pn_status st = pn_scene_load_string(ctx_, xml, dir_, NULL, 0, &sc);
    if (st != PN_OK) fprintf(stderr, "load failed: %s\n", pn_context_message(ctx_));
    assert_int_equal(st, PN_OK);
    return sc;
}

#define SENSOR(w, h, spp)                                                                                        \
    "<sensor type=\"perspective\">"                                                                              \
    "<transform name=\"to_world\"><lookat origin=\"0,0,3\" target=\"0,0,0\" up=\"0,1,0\"/></transform>"         \
    "<film type=\"hdrfilm\"><integer name=\"width\" value=\"" #w "\"/><integer name=\"height\" value=\"" #h     \
    "\"/></film><sampler type=\"independent\"><integer name=\"sample_count\" value=\"" #spp "\"/></sampler>"    \
    "</sensor>"

#define TEX(name) "<texture type=\"bitmap\" name=\"" name "\"><string name=\"filename\" value=\"t.pfm\"/></texture>"

/* One object of every kind: meshes with and without stored normals, a
 * sphere, each BSDF kind (some slots textured), each emitter kind but
 * constant (one infinite emitter per scene; constant is in the next scene). */
static const char big_scene[] =
    "<scene version=\"3.0.0\">" SENSOR(4, 4, 1)
    "<bsdf type=\"diffuse\" id=\"diff\"><rgb name=\"reflectance\" value=\"0.2,0.3,0.4\"/></bsdf>"
    "<bsdf type=\"diffuse\" id=\"dtex\">" TEX("reflectance") "</bsdf>"
    "<bsdf type=\"plastic\" id=\"plas\"/>"
    "<bsdf type=\"conductor\" id=\"cond\"><rgb name=\"eta\" value=\"0.2,0.9,1.1\"/><rgb name=\"k\" value=\"3,2.5,2\"/></bsdf>"
    "<bsdf type=\"roughconductor\" id=\"rcond\">" TEX("alpha") "</bsdf>"
    "<bsdf type=\"dielectric\" id=\"diel\"/>"
    "<bsdf type=\"roughdielectric\" id=\"rdiel\"><float name=\"alpha\" value=\"0.3\"/>" TEX("specular_transmittance")
    "</bsdf>"
    "<shape type=\"rectangle\" id=\"rect\"><ref id=\"diff\"/>"
    "<emitter type=\"area\"><rgb name=\"radiance\" value=\"1,2,3\"/></emitter></shape>"
    "<shape type=\"obj\" id=\"tri\"><string name=\"filename\" value=\"tri.obj\"/><ref id=\"dtex\"/></shape>"
    "<shape type=\"sphere\"><point name=\"center\" x=\"1\" y=\"2\" z=\"3\"/><float name=\"radius\" value=\"0.5\"/>"
    "<ref id=\"plas\"/></shape>"
    "<shape type=\"sphere\" id=\"s1\"><ref id=\"cond\"/></shape>"
    "<shape type=\"sphere\" id=\"s2\"><ref id=\"rcond\"/></shape>"
    "<shape type=\"sphere\" id=\"s3\"><ref id=\"diel\"/></shape>"
    "<shape type=\"sphere\" id=\"s4\"><ref id=\"rdiel\"/></shape>"
    "<emitter type=\"point\" id=\"pt\"><rgb name=\"intensity\" value=\"5,6,7\"/><point name=\"position\" x=\"0\" y=\"4\" z=\"0\"/></emitter>"
    "<emitter type=\"directional\" id=\"sun\"><vector name=\"direction\" x=\"0\" y=\"-1\" z=\"0\"/>"
    "<rgb name=\"irradiance\" value=\"2,2,2\"/></emitter>"
    "<emitter type=\"envmap\" id=\"env\"><string name=\"filename\" value=\"t.pfm\"/><float name=\"scale\" value=\"1.5\"/></emitter>"
    "</scene>";

typedef struct expect {
    const char *key;
    uint32_t size;
    const char *kind;
} expect;

static void keys_and_sizes(void **state)
{
    (void)state;
    pn_scene *sc = load(big_scene);
    /* The sphere without id is shape 2, its bsdf the plastic "plas"; the
     * rectangle's area emitter is anonymous emitter 0. */
    static const expect want[] = {
        {"rect.vertex_positions", 12, "positions"},
        {"rect.vertex_normals", 12, "normals"},
        {"rect.vertex_texcoords", 8, "texcoords"},
        {"tri.vertex_positions", 9, "positions"},
        {"tri.vertex_texcoords", 6, "texcoords"},
        {"shape_2.center", 3, "point"},
        {"shape_2.radius", 1, "scalar"},
        {"s1.center", 3, "point"},
        {"s4.radius", 1, "scalar"},
        {"diff.reflectance.value", 3, "rgb"},
        {"dtex.reflectance.data", 12, "texels"},
        {"plas.diffuse_reflectance.value", 3, "rgb"},
        {"plas.specular_reflectance.value", 3, "rgb"},
        {"cond.specular_reflectance.value", 3, "rgb"},
        {"cond.eta", 3, "rgb"},
        {"cond.k", 3, "rgb"},
        {"rcond.specular_reflectance.value", 3, "rgb"},
        {"rcond.eta", 3, "rgb"},
        {"rcond.k", 3, "rgb"},
        {"rcond.alpha.data", 12, "texels"},
        {"diel.specular_reflectance.value", 3, "rgb"},
        {"diel.specular_transmittance.value", 3, "rgb"},
        {"rdiel.specular_reflectance.value", 3, "rgb"},
        {"rdiel.specular_transmittance.data", 12, "texels"},
        {"rdiel.alpha.value", 1, "scalar"},
        {"emitter_0.radiance.value", 3, "rgb"},
        {"pt.intensity.value", 3, "rgb"},
        {"sun.irradiance.value", 3, "rgb"},
        {"env.scale", 1, "scalar"},
        {"env.data", 12, "texels"},
    };
    size_t nwant = sizeof want / sizeof want[0];
    /* Every key above and nothing else: rect 3, tri 2, five spheres 2 each,
     * bsdfs 1 + 1 + 2 + 3 + 4 + 2 + 3 = 16, emitters 1 + 1 + 1 + 2 = 5. */
    assert_int_equal(pn_scene_param_count(sc), 36);
    for (size_t i = 0; i < nwant; ++i) {
        uint32_t idx = UINT32_MAX;
        pn_status st = pn_scene_param_find(sc, want[i].key, &idx);
        if (st != PN_OK) fprintf(stderr, "%s: %s\n", want[i].key, pn_context_message(ctx_));
        assert_int_equal(st, PN_OK);
        pn_param_info info;
        assert_int_equal(pn_scene_param_info(sc, idx, &info), PN_OK);
        assert_string_equal(info.key, want[i].key);
        assert_int_equal(info.size, want[i].size);
        assert_string_equal(info.kind, want[i].kind);
    }
    /* keys are unique: each one finds its own index */
    for (uint32_t i = 0; i < pn_scene_param_count(sc); ++i) {
        pn_param_info info;
        uint32_t idx;
        assert_int_equal(pn_scene_param_info(sc, i, &info), PN_OK);
        assert_int_equal(pn_scene_param_find(sc, info.key, &idx), PN_OK);
        assert_int_equal(idx, i);
    }
    /* values read back are the scene's: loaded numbers, exactly */
    float v[12];
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "diff.reflectance.value", &idx), PN_OK);
    assert_int_equal(pn_scene_param_get(sc, idx, v), PN_OK);
    assert_true(v[0] == 0.2f && v[1] == 0.3f && v[2] == 0.4f);
    assert_int_equal(pn_scene_param_find(sc, "shape_2.center", &idx), PN_OK);
    assert_int_equal(pn_scene_param_get(sc, idx, v), PN_OK);
    assert_true(v[0] == 1.0f && v[1] == 2.0f && v[2] == 3.0f);
    assert_int_equal(pn_scene_param_find(sc, "cond.k", &idx), PN_OK);
    assert_int_equal(pn_scene_param_get(sc, idx, v), PN_OK);
    assert_true(v[0] == 3.0f && v[1] == 2.5f && v[2] == 2.0f);
    assert_int_equal(pn_scene_param_find(sc, "env.scale", &idx), PN_OK);
    assert_int_equal(pn_scene_param_get(sc, idx, v), PN_OK);
    assert_true(v[0] == 1.5f);
    /* float PFM texels are stored as written (no sRGB decoding) */
    assert_int_equal(pn_scene_param_find(sc, "dtex.reflectance.data", &idx), PN_OK);
    assert_int_equal(pn_scene_param_get(sc, idx, v), PN_OK);
    assert_memory_equal(v, tex_, sizeof tex_);
    assert_int_equal(pn_scene_param_find(sc, "tri.vertex_positions", &idx), PN_OK);
    assert_int_equal(pn_scene_param_get(sc, idx, v), PN_OK);
    assert_true(v[3] == 1.0f && v[7] == 1.0f && v[0] == 0.0f);
    pn_scene_destroy(sc);
}

/* A second scene: constant emitter, anonymous everything. */
static void anonymous_and_constant(void **state)
{
    (void)state;
    pn_scene *sc = load("<scene version=\"3.0.0\">" SENSOR(4, 4, 1)
                        "<emitter type=\"constant\"><rgb name=\"radiance\" value=\"0.5,0.5,0.5\"/></emitter>"
                        "<shape type=\"sphere\"><bsdf type=\"diffuse\"/></shape>"
                        "<shape type=\"sphere\" id=\"shape_0\"><bsdf type=\"dielectric\"/></shape>"
                        "</scene>");
    /* The anonymous sphere 0 would be "shape_0", which the second sphere's
     * id already is: the anonymous one gets a '_' appended. */
    static const expect want[] = {
        {"shape_0_.center", 3, "point"}, {"shape_0.center", 3, "point"}, {"bsdf_0.reflectance.value", 3, "rgb"},
        {"bsdf_1.specular_transmittance.value", 3, "rgb"}, {"emitter_0.radiance.value", 3, "rgb"},
    };
    assert_int_equal(pn_scene_param_count(sc), 2 + 2 + 1 + 2 + 1);
    for (size_t i = 0; i < sizeof want / sizeof want[0]; ++i) {
        uint32_t idx;
        assert_int_equal(pn_scene_param_find(sc, want[i].key, &idx), PN_OK);
        pn_param_info info;
        assert_int_equal(pn_scene_param_info(sc, idx, &info), PN_OK);
        assert_int_equal(info.size, want[i].size);
        assert_string_equal(info.kind, want[i].kind);
    }
    pn_scene_destroy(sc);
}

static void set_get_round_trip_and_errors(void **state)
{
    (void)state;
    pn_scene *sc = load(big_scene);
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "rect.vertex_positions", &idx), PN_OK);
    pn_param_info info;
    assert_int_equal(pn_scene_param_info(sc, idx, &info), PN_OK);
    const char *key_before = info.key;
    float p[12], q[12];
    assert_int_equal(pn_scene_param_get(sc, idx, p), PN_OK);
    for (int i = 0; i < 12; ++i) p[i] += 0.125f * (float)(i + 1);
    assert_int_equal(pn_scene_param_set(sc, idx, p), PN_OK);
    assert_int_equal(pn_scene_commit(ctx_, sc), PN_OK);
    assert_int_equal(pn_scene_param_get(sc, idx, q), PN_OK);
    assert_memory_equal(p, q, sizeof p); /* exact: copied floats */
    /* commit keeps the table (and its key strings) when nothing changed shape */
    assert_int_equal(pn_scene_param_info(sc, idx, &info), PN_OK);
    assert_ptr_equal(info.key, key_before);

    /* NaN and infinity are refused and leave the values as they were */
    float bad[12];
    memcpy(bad, p, sizeof bad);
    bad[5] = NAN;
    assert_int_equal(pn_scene_param_set(sc, idx, bad), PN_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(pn_context_message(ctx_), "not finite"));
    assert_non_null(strstr(pn_context_message(ctx_), "rect.vertex_positions"));
    bad[5] = INFINITY;
    assert_int_equal(pn_scene_param_set(sc, idx, bad), PN_ERROR_INVALID_ARGUMENT);
    assert_int_equal(pn_scene_param_get(sc, idx, q), PN_OK);
    assert_memory_equal(p, q, sizeof p);

    /* bad indices and keys */
    uint32_t n = pn_scene_param_count(sc);
    assert_int_equal(pn_scene_param_get(sc, n, q), PN_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(pn_context_message(ctx_), "out of range"));
    assert_int_equal(pn_scene_param_set(sc, n, q), PN_ERROR_INVALID_ARGUMENT);
    assert_int_equal(pn_scene_param_info(sc, n + 7, &info), PN_ERROR_INVALID_ARGUMENT);
    assert_int_equal(pn_scene_param_find(sc, "rect.no_such_thing", &idx), PN_ERROR_INVALID_ARGUMENT);
    const char *msg = pn_context_message(ctx_);
    assert_non_null(strstr(msg, "no parameter 'rect.no_such_thing'"));
    assert_non_null(strstr(msg, "rect.vertex_positions")); /* it lists what there is */
    assert_int_equal(pn_scene_param_count(NULL), 0);
    assert_int_equal(pn_scene_param_find(sc, NULL, &idx), PN_ERROR_INVALID_ARGUMENT);

    /* texels round-trip too, and a texture loaded twice (dtex and env both
     * read t.pfm) is two sets of floats: writing one leaves the other */
    uint32_t a, b;
    assert_int_equal(pn_scene_param_find(sc, "dtex.reflectance.data", &a), PN_OK);
    assert_int_equal(pn_scene_param_find(sc, "env.data", &b), PN_OK);
    float t[12];
    for (int i = 0; i < 12; ++i) t[i] = 0.05f * (float)i;
    assert_int_equal(pn_scene_param_set(sc, a, t), PN_OK);
    assert_int_equal(pn_scene_param_get(sc, a, q), PN_OK);
    assert_memory_equal(q, t, sizeof t);
    assert_int_equal(pn_scene_param_get(sc, b, q), PN_OK);
    assert_memory_equal(q, tex_, sizeof tex_);
    pn_scene_destroy(sc);
}

/* A diffuse rectangle filling the view under a constant sky, direct light
 * only: every pixel is rho times a reflectance-independent integral, and the
 * sampling does not depend on rho, so with the same seed halving rho halves
 * each pixel up to float rounding. */
static void set_commit_changes_render(void **state)
{
    (void)state;
    pn_scene *sc = load("<scene version=\"3.0.0\">"
                        "<integrator type=\"path\"><integer name=\"max_depth\" value=\"2\"/></integrator>"
                        SENSOR(8, 8, 4)
                        "<emitter type=\"constant\"/>"
                        "<shape type=\"rectangle\" id=\"floor\"><transform name=\"to_world\"><scale value=\"3\"/></transform>"
                        "<bsdf type=\"diffuse\" id=\"mat\"><rgb name=\"reflectance\" value=\"0.5,0.5,0.5\"/></bsdf></shape>"
                        "</scene>");
    float a[8 * 8 * 3], b[8 * 8 * 3];
    pn_render_options ro;
    memset(&ro, 0, sizeof ro);
    ro.seed = 7;
    ro.has_seed = 1;
    assert_int_equal(pn_render(ctx_, sc, &ro, a), PN_OK);
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "mat.reflectance.value", &idx), PN_OK);
    const float rho[3] = {0.25f, 0.5f, 0.125f};
    assert_int_equal(pn_scene_param_set(sc, idx, rho), PN_OK);
    assert_int_equal(pn_scene_commit(ctx_, sc), PN_OK);
    assert_int_equal(pn_render(ctx_, sc, &ro, b), PN_OK);
    double worst = 0.0;
    for (int i = 0; i < 8 * 8 * 3; ++i) {
        assert_true(a[i] > 0.0f);
        double want = (double)a[i] * (double)rho[i % 3] / 0.5;
        double rel = fabs((double)b[i] - want) / want;
        if (rel > worst) worst = rel;
    }
    /* float rounding of a handful of products and sums: well under 1e-5 */
    assert_true(worst < 1e-5);
    pn_scene_destroy(sc);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(keys_and_sizes),
        cmocka_unit_test(anonymous_and_constant),
        cmocka_unit_test(set_get_round_trip_and_errors),
        cmocka_unit_test(set_commit_changes_render),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
