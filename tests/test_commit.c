/* Commit and refresh: after pn_scene_param_set + pn_scene_commit (a refresh
 * that refits the ray-tracing structure), a scene must be the scene loaded
 * with those values. Each case loads scene A, sets on it the values that
 * scene B was loaded with, commits, and compares:
 * - every derived structure (shape data, bounds, topology, boundary space,
 *   projector): bit for bit, since each is a function of the same inputs;
 * - the refit BVH against B's rebuilt one: the same hit for every ray of a
 *   fan. Embree's robust triangle test computes a hit from the triangle's
 *   vertices alone, so two structures over the same triangles can differ
 *   only in which of two equally near primitives a ray reports (a ray
 *   through a shared edge); the fan's rays are checked to meet none, and
 *   then the renders below must agree exactly;
 * - primal, forward and reverse renders: bit for bit.
 * Changes that feed no derived data (a BSDF value) must leave the derived
 * structures in place; a failed refresh must leave the scene uncommitted. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "api/pn_scene.h"
#include "math/rng.h"
#include "math/warp.h"
#include "shapes/topology.h"

#include "context_fixture.h"

/* The icosphere 'ball' (translated by $ty) and sphere 'moon' (centre
 * $mx,1,0) over a mirror-like floor, lit by an area light and a sky: the
 * default integrator guides its indirect term with the projective octree,
 * so the commit builds a projector. */
static const char scene_xml[] =
    "<scene version='3.0.0'><default name='ty' value='0'/><default name='mx' value='0.8'/>"
    "<default name='refl' value='0.5'/>"
    "<integrator type='path'><integer name='max_depth' value='3'/></integrator>"
    "<sensor type='perspective'><float name='fov' value='40'/><transform name='to_world'>"
    "<lookat origin='0,1.6,4.5' target='0,0.45,-0.6' up='0,1,0'/></transform>"
    "<film type='hdrfilm'><integer name='width' value='24'/><integer name='height' value='18'/>"
    "<rfilter type='box'/></film></sensor>"
    "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"
    "<transform name='to_world'><scale value='0.5'/><translate y='0.9' z='-0.6'/><translate y='$ty'/></transform>"
    "<bsdf type='diffuse' id='ball-bsdf'><rgb name='reflectance' value='$refl'/></bsdf></shape>"
    "<shape type='sphere' id='moon'><point name='center' x='$mx' y='1' z='0'/><float name='radius' value='0.25'/>"
    "<bsdf type='diffuse'/></shape>"
    "<shape type='rectangle' id='floor'><transform name='to_world'><rotate x='1' angle='-90'/>"
    "<scale x='4' y='1' z='4'/></transform><bsdf type='roughconductor'>"
    "<string name='distribution' value='ggx'/><float name='alpha' value='0.05'/></bsdf></shape>"
    "<shape type='rectangle'><transform name='to_world'><scale x='3.5' y='1.5' z='1'/>"
    "<translate y='1.5' z='-3'/></transform><emitter type='area'><rgb name='radiance' value='1'/></emitter></shape>"
    "<emitter type='constant'><rgb name='radiance' value='0.1'/></emitter></scene>";

static struct pn_scene *load(const char *ty, const char *mx, const char *refl)
{
    pn_define d[3] = {{"ty", ty}, {"mx", mx}, {"refl", refl}};
    pn_scene *sc = NULL;
    pn_status st = pn_scene_load_string(ctx_, scene_xml, PN_TEST_DATA, d, 3, &sc);
    if (st != PN_OK) fprintf(stderr, "load failed: %s\n", pn_context_message(ctx_));
    assert_int_equal(st, PN_OK);
    return sc;
}

static uint32_t find(const struct pn_scene *sc, const char *key)
{
    uint32_t i = 0;
    assert_int_equal(pn_scene_param_find(sc, key, &i), PN_OK);
    return i;
}

/* Copies parameter `key` of `from` onto `to` (not committed). */
static void copy_param(struct pn_scene *to, const struct pn_scene *from, const char *key)
{
    uint32_t i = find(from, key);
    pn_param_info info;
    assert_int_equal(pn_scene_param_info(from, i, &info), PN_OK);
    float *v = malloc(sizeof(float) * info.size);
    assert_non_null(v);
    assert_int_equal(pn_scene_param_get(from, i, v), PN_OK);
    assert_int_equal(pn_scene_param_set(to, find(to, key), v), PN_OK);
    free(v);
}

static void commit(struct pn_scene *sc)
{
    pn_status st = pn_scene_commit(ctx_, sc);
    if (st != PN_OK) fprintf(stderr, "commit failed: %s\n", pn_context_message(ctx_));
    assert_int_equal(st, PN_OK);
}

#define SAME_BYTES(a, b, n) assert_memory_equal((const void *)(a), (const void *)(b), (n))

static void same_distrib(const distrib1d *a, const distrib1d *b)
{
    assert_int_equal(a->n, b->n);
    assert_true((a->cdf == NULL) == (b->cdf == NULL));
    if (!a->cdf) return;
    SAME_BYTES(a->cdf, b->cdf, sizeof(float) * (a->n + 1u));
    SAME_BYTES(a->pmf, b->pmf, sizeof(float) * a->n);
}

static void same_shape(const shape *a, const shape *b)
{
    assert_int_equal(a->kind, b->kind);
    assert_true(a->area == b->area);
    if (a->kind == SHAPE_SPHERE) {
        SAME_BYTES(&a->center, &b->center, sizeof a->center);
        assert_true(a->radius == b->radius);
        return;
    }
    assert_int_equal(a->vertex_count, b->vertex_count);
    SAME_BYTES(a->positions, b->positions, sizeof(float) * 3u * a->vertex_count);
    SAME_BYTES(a->face_normals_cache, b->face_normals_cache, sizeof(float) * 3u * a->face_count);
    assert_true((a->derived_normals == NULL) == (b->derived_normals == NULL));
    if (a->derived_normals) SAME_BYTES(a->derived_normals, b->derived_normals, sizeof(float) * 3u * a->vertex_count);
    same_distrib(&a->area_distrib, &b->area_distrib);
    const mesh_topology *ta = a->topo, *tb = b->topo;
    assert_non_null(ta);
    assert_non_null(tb);
    assert_int_equal(ta->edge_count, tb->edge_count);
    assert_int_equal(ta->welded_count, tb->welded_count);
    SAME_BYTES(ta->weld, tb->weld, sizeof(uint32_t) * a->vertex_count);
    SAME_BYTES(ta->edges, tb->edges, sizeof(mesh_edge) * ta->edge_count);
}

static void same_derived(const struct pn_scene *a, const struct pn_scene *b)
{
    assert_int_equal(a->s.shape_count, b->s.shape_count);
    for (uint32_t i = 0; i < a->s.shape_count; ++i) same_shape(&a->s.shapes[i], &b->s.shapes[i]);
    SAME_BYTES(&a->s.bbox_min, &b->s.bbox_min, sizeof a->s.bbox_min);
    SAME_BYTES(&a->s.bbox_max, &b->s.bbox_max, sizeof a->s.bbox_max);
    assert_true(a->s.scene_radius == b->s.scene_radius);
    const boundary_space *ba = &a->cs.bs, *bb = &b->cs.bs;
    assert_int_equal(ba->count, bb->count);
    SAME_BYTES(ba->cdf, bb->cdf, sizeof(float) * (ba->count + 1u));
    for (uint32_t k = 0; k < ba->count; ++k) {
        assert_int_equal(ba->shapes[k].kind, bb->shapes[k].kind);
        assert_true(ba->shapes[k].weight == bb->shapes[k].weight);
        if (ba->shapes[k].kind != SHAPE_MESH) continue;
        const mesh_bspace *x = &ba->shapes[k].as.mesh, *y = &bb->shapes[k].as.mesh;
        assert_int_equal(x->edge_count, y->edge_count);
        assert_true(x->total_length == y->total_length);
        if (x->edge_count) SAME_BYTES(x->edges, y->edges, sizeof(bedge) * x->edge_count);
        if (x->edge_count) same_distrib(&x->edge_distrib, &y->edge_distrib);
    }
    assert_true(a->cs.has_proj && b->cs.has_proj);
    for (uint32_t k = 0; k < ba->count; ++k) {
        if (ba->shapes[k].kind != SHAPE_MESH) continue;
        const proj_mesh *x = &a->cs.proj.shapes[k].as.mesh, *y = &b->cs.proj.shapes[k].as.mesh;
        uint32_t n = 3u * a->s.shapes[ba->shapes[k].shape].face_count;
        SAME_BYTES(x->adj, y->adj, sizeof(uint32_t) * n);
        SAME_BYTES(x->cand, y->cand, sizeof(uint32_t) * n);
        assert_true(x->extent == y->extent && x->locate_steps == y->locate_steps);
    }
}

/* A fan of rays from around the scene toward its centre: the same hit
 * (shape, primitive, distance, barycentrics) through both structures. */
static void same_hits(const struct pn_scene *a, const struct pn_scene *b)
{
    rng r = rng_make(11, 0, 0, 0);
    vec3 c = a->s.scene_center;
    float rad = a->s.scene_radius;
    int hits = 0;
    for (int k = 0; k < 20000; ++k) {
        vec3 o = v3_fma(c, square_to_uniform_sphere(v2(rng_next_float(&r), rng_next_float(&r))), 2.0f * rad);
        vec3 t = v3_fma(c, square_to_uniform_sphere(v2(rng_next_float(&r), rng_next_float(&r))), 0.5f * rad);
        vec3 d = v3_normalize(v3_sub(t, o));
        ray_hit ha, hb;
        bool fa = accel_intersect(a->cs.accel, o, d, 0.0f, INFINITY, &ha);
        bool fb = accel_intersect(b->cs.accel, o, d, 0.0f, INFINITY, &hb);
        assert_true(fa == fb);
        if (!fa) continue;
        ++hits;
        assert_int_equal(ha.shape, hb.shape);
        assert_int_equal(ha.prim, hb.prim);
        assert_true(ha.t == hb.t && ha.bary.x == hb.bary.x && ha.bary.y == hb.bary.y);
    }
    assert_true(hits > 5000);
}

static void same_renders(struct pn_scene *a, struct pn_scene *b, const char *key)
{
    size_t n = (size_t)a->s.sensor.width * a->s.sensor.height * 3u;
    float *ia = malloc(sizeof(float) * n), *ib = malloc(sizeof(float) * n);
    assert_true(ia && ib);
    pn_render_options ro;
    memset(&ro, 0, sizeof ro);
    ro.spp = 16;
    ro.has_seed = 1;
    ro.seed = 5;
    assert_int_equal(pn_render(ctx_, a, &ro, ia), PN_OK);
    assert_int_equal(pn_render(ctx_, b, &ro, ib), PN_OK);
    SAME_BYTES(ia, ib, sizeof(float) * n);
    /* forward: every vertex of `key` moves along +x */
    uint32_t idx = find(a, key);
    assert_int_equal(idx, find(b, key));
    pn_param_info info;
    assert_int_equal(pn_scene_param_info(a, idx, &info), PN_OK);
    float *tan = malloc(sizeof(float) * info.size);
    assert_non_null(tan);
    for (uint32_t i = 0; i < info.size; ++i) tan[i] = i % 3 == 0 ? 1.0f : 0.0f;
    pn_derivative_options dopt;
    memset(&dopt, 0, sizeof dopt);
    dopt.sppc = 2;
    dopt.sppp = 4;
    dopt.sppi = 4;
    dopt.has_seed = 1;
    dopt.seed = 3;
    pn_status st = pn_render_forward(ctx_, a, idx, tan, &dopt, ia);
    if (st != PN_OK) fprintf(stderr, "forward failed: %s\n", pn_context_message(ctx_));
    assert_int_equal(st, PN_OK);
    assert_int_equal(pn_render_forward(ctx_, b, idx, tan, &dopt, ib), PN_OK);
    SAME_BYTES(ia, ib, sizeof(float) * n);
    /* reverse: the gradient of the image's sum */
    for (size_t i = 0; i < n; ++i) ia[i] = 1.0f;
    uint32_t np = pn_scene_param_count(a);
    float **ga = calloc(np, sizeof *ga), **gb = calloc(np, sizeof *gb);
    assert_true(ga && gb);
    for (uint32_t k = 0; k < np; ++k) {
        assert_int_equal(pn_scene_param_info(a, k, &info), PN_OK);
        ga[k] = malloc(sizeof(float) * info.size);
        gb[k] = malloc(sizeof(float) * info.size);
        assert_true(ga[k] && gb[k]);
    }
    assert_int_equal(pn_render_backward(ctx_, a, ia, &dopt, ga), PN_OK);
    assert_int_equal(pn_render_backward(ctx_, b, ia, &dopt, gb), PN_OK);
    for (uint32_t k = 0; k < np; ++k) {
        assert_int_equal(pn_scene_param_info(a, k, &info), PN_OK);
        SAME_BYTES(ga[k], gb[k], sizeof(float) * info.size);
        free(ga[k]);
        free(gb[k]);
    }
    free(ga);
    free(gb);
    free(tan);
    free(ia);
    free(ib);
}

/* Mesh positions: A refreshed onto B's, twice (the second commit refits a
 * structure that was already refit once). */
static void test_positions_refresh(void **state)
{
    (void)state;
    struct pn_scene *a = load("0", "0.8", "0.5"), *b = load("0.05", "0.8", "0.5"), *c = load("0.11", "0.8", "0.5");
    copy_param(a, c, "ball.vertex_positions");
    commit(a);
    copy_param(a, b, "ball.vertex_positions");
    commit(a);
    same_derived(a, b);
    same_hits(a, b);
    same_renders(a, b, "ball.vertex_positions");
    pn_scene_destroy(a);
    pn_scene_destroy(b);
    pn_scene_destroy(c);
}

/* A sphere's centre: the same through its user geometry's new bounds. */
static void test_sphere_refresh(void **state)
{
    (void)state;
    struct pn_scene *a = load("0", "0.8", "0.5"), *b = load("0", "0.55", "0.5");
    copy_param(a, b, "moon.center");
    commit(a);
    same_derived(a, b);
    same_hits(a, b);
    same_renders(a, b, "moon.center");
    pn_scene_destroy(a);
    pn_scene_destroy(b);
}

/* A BSDF value feeds nothing derived: the commit keeps every structure
 * (the same allocations) and the scene renders as B. */
static void test_material_keeps_derived(void **state)
{
    (void)state;
    struct pn_scene *a = load("0", "0.8", "0.5"), *b = load("0", "0.8", "0.25");
    const accel *acc = a->cs.accel;
    const bshape *bsh = a->cs.bs.shapes;
    const float *fn = a->s.shapes[0].face_normals_cache;
    copy_param(a, b, "ball-bsdf.reflectance.value");
    commit(a);
    assert_ptr_equal(a->cs.accel, acc);
    assert_ptr_equal(a->cs.bs.shapes, bsh);
    assert_ptr_equal(a->s.shapes[0].face_normals_cache, fn);
    same_derived(a, b);
    same_renders(a, b, "ball.vertex_positions");
    pn_scene_destroy(a);
    pn_scene_destroy(b);
}

/* A full commit after a direct edit (scene_commit_all) and a refresh give
 * the same scene. */
static void test_full_and_refresh_agree(void **state)
{
    (void)state;
    struct pn_scene *a = load("0", "0.8", "0.5"), *b = load("0", "0.8", "0.5"), *c = load("0.05", "0.8", "0.5");
    copy_param(a, c, "ball.vertex_positions");
    commit(a);
    copy_param(b, c, "ball.vertex_positions");
    assert_int_equal(scene_commit_all(ctx_, b), PN_OK);
    same_derived(a, b);
    same_hits(a, b);
    pn_scene_destroy(a);
    pn_scene_destroy(b);
    pn_scene_destroy(c);
}

/* A refresh that fails (a radius <= 0) leaves the scene uncommitted, so
 * renders refuse it; the next commit rebuilds everything, and the scene is
 * again the one loaded with its values. */
static void test_failed_refresh(void **state)
{
    (void)state;
    struct pn_scene *a = load("0", "0.8", "0.5"), *b = load("0", "0.8", "0.5");
    uint32_t r = find(a, "moon.radius");
    float bad = -1.0f, good = 0.25f;
    assert_int_equal(pn_scene_param_set(a, r, &bad), PN_OK);
    assert_int_equal(pn_scene_commit(ctx_, a), PN_ERROR_SCENE);
    float rgb[24 * 18 * 3];
    assert_int_equal(pn_render(ctx_, a, NULL, rgb), PN_ERROR_INVALID_ARGUMENT);
    assert_int_equal(pn_scene_param_set(a, r, &good), PN_OK);
    commit(a);
    same_derived(a, b);
    same_renders(a, b, "moon.center");
    pn_scene_destroy(a);
    pn_scene_destroy(b);
}

/* pn_scene_set_mesh with another scene's triangles (B's positions, A's own
 * faces from pn_scene_mesh_faces): A is then the scene loaded as B; an
 * invalid face leaves A as it was. */
static void test_set_mesh(void **state)
{
    (void)state;
    struct pn_scene *a = load("0", "0.8", "0.5"), *b = load("0.05", "0.8", "0.5"), *a0 = load("0", "0.8", "0.5");
    uint32_t nf = 0;
    assert_int_equal(pn_scene_mesh_faces(a, "ball", NULL, 0, &nf), PN_OK);
    assert_true(nf > 0);
    uint32_t *faces = malloc(sizeof(uint32_t) * 3u * nf);
    assert_non_null(faces);
    assert_int_equal(pn_scene_mesh_faces(a, "ball", faces, nf, &nf), PN_OK);
    pn_param_info info;
    uint32_t pi = find(b, "ball.vertex_positions");
    assert_int_equal(pn_scene_param_info(b, pi, &info), PN_OK);
    float *pos = malloc(sizeof(float) * info.size);
    assert_non_null(pos);
    assert_int_equal(pn_scene_param_get(b, pi, pos), PN_OK);
    uint32_t nv = info.size / 3u;
    /* a face naming a vertex past the end: refused, nothing changed */
    uint32_t keep = faces[4];
    faces[4] = nv;
    assert_int_equal(pn_scene_set_mesh(ctx_, a, "ball", pos, nv, faces, nf, NULL), PN_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(pn_context_message(ctx_), "face 1"));
    same_derived(a, a0);
    faces[4] = keep;
    assert_int_equal(pn_scene_set_mesh(ctx_, a, "nobody", pos, nv, faces, nf, NULL), PN_ERROR_INVALID_ARGUMENT);
    assert_int_equal(pn_scene_set_mesh(ctx_, a, "ball", pos, nv, faces, nf, NULL), PN_OK);
    same_derived(a, b);
    same_hits(a, b);
    same_renders(a, b, "ball.vertex_positions");
    /* half the triangles and three vertices fewer: the key stays, its size follows */
    uint32_t half = nf / 2u, n2 = 0;
    for (uint32_t i = 0; i < 3u * half; ++i) faces[i] %= nv - 3u;
    assert_int_equal(pn_scene_set_mesh(ctx_, a, "ball", pos, nv - 3u, faces, half, NULL), PN_OK);
    assert_int_equal(pn_scene_mesh_faces(a, "ball", NULL, 0, &n2), PN_OK);
    assert_int_equal(n2, half);
    assert_int_equal(pn_scene_param_info(a, find(a, "ball.vertex_positions"), &info), PN_OK);
    assert_int_equal(info.size, 3u * (nv - 3u));
    free(faces);
    free(pos);
    pn_scene_destroy(a);
    pn_scene_destroy(b);
    pn_scene_destroy(a0);
}

/* pn_scene_set_integrator_option: a property of the integrator's kind is
 * set (and the projector follows the guiding), the others stay; unknown
 * properties, values out of range and markup are refused with the
 * integrator unchanged. */
static void test_integrator_option(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='prb_projective'><integer name='max_depth' value='3'/>"
        "<integer name='sppi' value='7'/></integrator>"
        "<sensor type='perspective'><film type='hdrfilm'><integer name='width' value='8'/>"
        "<integer name='height' value='8'/></film></sensor>"
        "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/><bsdf type='diffuse'/></shape>"
        "<shape type='rectangle'><transform name='to_world'><translate z='3'/></transform>"
        "<emitter type='area'><rgb name='radiance' value='1'/></emitter></shape></scene>";
    pn_scene *sc = NULL;
    assert_int_equal(pn_scene_load_string(ctx_, xml, PN_TEST_DATA, NULL, 0, &sc), PN_OK);
    assert_true(sc->cs.has_proj); /* the default guide, the projective octree */
    assert_int_equal(pn_scene_set_integrator_option(ctx_, sc, "guiding", "none"), PN_OK);
    assert_int_equal(sc->s.integrator.guiding, GUIDING_NONE);
    assert_false(sc->cs.has_proj);
    assert_int_equal(sc->s.integrator.sppi, 7);
    assert_int_equal(sc->s.integrator.max_depth, 3);
    assert_int_equal(pn_scene_set_integrator_option(ctx_, sc, "guiding", "octree"), PN_OK);
    assert_true(sc->cs.has_proj);
    assert_int_equal(pn_scene_set_integrator_option(ctx_, sc, "guiding_mix", "0.5"), PN_OK);
    assert_true(sc->s.integrator.guiding_mix == 0.5f);
    /* the octree is built from projected samples: refused where it is set, the integrator unchanged */
    assert_int_equal(pn_scene_set_integrator_option(ctx_, sc, "guiding_proj", "false"), PN_ERROR_SCENE);
    assert_non_null(strstr(pn_context_message(ctx_), "guiding_proj"));
    assert_true(sc->s.integrator.guiding_proj);
    assert_int_equal(pn_scene_set_integrator_option(ctx_, sc, "guiding", "grid"), PN_OK);
    assert_int_equal(pn_scene_set_integrator_option(ctx_, sc, "guiding_proj", "false"), PN_OK);
    assert_false(sc->s.integrator.guiding_proj);
    integrator before = sc->s.integrator;
    assert_int_equal(pn_scene_set_integrator_option(ctx_, sc, "nonsense", "1"), PN_ERROR_SCENE);
    assert_non_null(strstr(pn_context_message(ctx_), "nonsense"));
    assert_int_equal(pn_scene_set_integrator_option(ctx_, sc, "sppi", "-2"), PN_ERROR_SCENE);
    assert_int_equal(pn_scene_set_integrator_option(ctx_, sc, "guiding", "sideways"), PN_ERROR_SCENE);
    assert_int_equal(pn_scene_set_integrator_option(ctx_, sc, "guiding_mix", "0"), PN_ERROR_SCENE);
    assert_int_equal(pn_scene_set_integrator_option(ctx_, sc, "guiding", "a\"/><x"), PN_ERROR_INVALID_ARGUMENT);
    assert_int_equal(pn_scene_set_integrator_option(ctx_, sc, "a b", "1"), PN_ERROR_INVALID_ARGUMENT);
    assert_memory_equal(&before, &sc->s.integrator, sizeof before);
    float rgb[8 * 8 * 3];
    assert_int_equal(pn_render(ctx_, sc, NULL, rgb), PN_OK);
    pn_scene_destroy(sc);
}

int main(void)
{
    const char *filter = getenv("PN_TEST_FILTER");
    if (filter) cmocka_set_test_filter(filter);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_positions_refresh),
        cmocka_unit_test(test_sphere_refresh),
        cmocka_unit_test(test_material_keeps_derived),
        cmocka_unit_test(test_full_and_refresh_agree),
        cmocka_unit_test(test_failed_refresh),
        cmocka_unit_test(test_set_mesh),
        cmocka_unit_test(test_integrator_option),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
