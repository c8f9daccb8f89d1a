/* Mesh projection operators (render/projection.c): Walk, Jump and the
 * hybrid walk / Jump / walk. Every successful projection, in every mode,
 * must be a valid boundary sample on a silhouette edge as seen from the
 * seed's origin; the success rates per mode are measured on meshes of
 * varied smoothness and compared; one Jump step moves a seed toward the
 * smooth silhouette; the integrator properties that pick the mode parse;
 * near-specular seeds are projected from the mirror image of their previous
 * vertex. */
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
#include "render/projection.h"
#include "shapes/boundary_kinds.h"

#include "context_fixture.h"

static struct pn_scene *load(const char *xml)
{
    pn_scene *sc = NULL;
    pn_status st = pn_scene_load_string(ctx_, xml, PN_TEST_DATA, NULL, 0, &sc);
    if (st != PN_OK) fprintf(stderr, "%s\n", pn_context_message(ctx_));
    assert_int_equal(st, PN_OK);
    return sc;
}

/* Finds or adds the midpoint vertex of edge (a, b) in an open-addressing
 * table keyed by the vertex pair. */
static uint32_t midpoint(uint64_t *keys, uint32_t *vals, uint32_t mask, float *pos, uint32_t *nv, uint32_t a, uint32_t b)
{
    uint64_t key = a < b ? ((uint64_t)a << 32 | b) : ((uint64_t)b << 32 | a);
    uint32_t i = (uint32_t)(hash_u64(key) & mask);
    while (keys[i] != UINT64_MAX && keys[i] != key) i = (i + 1) & mask;
    if (keys[i] == key) return vals[i];
    keys[i] = key;
    vec3 m = v3_normalize(v3(pos[3 * a] + pos[3 * b], pos[3 * a + 1] + pos[3 * b + 1], pos[3 * a + 2] + pos[3 * b + 2]));
    pos[3 * *nv] = m.x;
    pos[3 * *nv + 1] = m.y;
    pos[3 * *nv + 2] = m.z;
    vals[i] = (*nv)++;
    return vals[i];
}

/* Refines shape 0 of sc (a unit icosphere without stored normals or uvs)
 * by `levels` midpoint subdivisions pushed onto the unit sphere, with
 * shared midpoints so that the derived vertex normals stay smooth, and
 * commits the scene again. */
static void refine_icosphere(struct pn_scene *sc, int levels)
{
    shape *sh = &sc->s.shapes[0];
    assert_null(sh->normals);
    assert_null(sh->texcoords);
    for (int l = 0; l < levels; ++l) {
        uint32_t nf = sh->face_count, nv = sh->vertex_count;
        uint32_t cap = 1;
        while (cap < 4u * nf) cap <<= 1;
        float *pos = malloc(sizeof(float) * 3u * (nv + 2u * nf));
        uint32_t *faces = malloc(sizeof(uint32_t) * 12u * nf);
        uint64_t *keys = malloc(sizeof(uint64_t) * cap);
        uint32_t *vals = malloc(sizeof(uint32_t) * cap);
        assert_true(pos && faces && keys && vals);
        memcpy(pos, sh->positions, sizeof(float) * 3u * nv);
        for (uint32_t i = 0; i < cap; ++i) keys[i] = UINT64_MAX;
        for (uint32_t f = 0; f < nf; ++f) {
            const uint32_t *ix = sh->faces + 3 * f;
            uint32_t m01 = midpoint(keys, vals, cap - 1u, pos, &nv, ix[0], ix[1]);
            uint32_t m12 = midpoint(keys, vals, cap - 1u, pos, &nv, ix[1], ix[2]);
            uint32_t m20 = midpoint(keys, vals, cap - 1u, pos, &nv, ix[2], ix[0]);
            const uint32_t sub[12] = {ix[0], m01, m20, m01, ix[1], m12, m20, m12, ix[2], m01, m12, m20};
            memcpy(faces + 12 * f, sub, sizeof sub);
        }
        free(keys);
        free(vals);
        free(sh->positions);
        free(sh->faces);
        sh->positions = pos;
        sh->faces = faces;
        sh->vertex_count = nv;
        sh->face_count = 4u * nf;
    }
    assert_int_equal(scene_commit_all(ctx_, sc), PN_OK);
}

static vec3 vpos(const shape *sh, uint32_t v)
{
    return v3(sh->positions[3 * v], sh->positions[3 * v + 1], sh->positions[3 * v + 2]);
}

/* One seed: an origin outside the shape and the first hit of a ray from it
 * toward a point near the shape's centre. Seeds come from their own
 * generator, so that every mode is tried on the same seeds. */
static bool make_seed(struct pn_scene *sc, rng *r, vec3 *xa, vec3 *w, surface_hit *h)
{
    float radius = sc->s.scene_radius;
    vec3 c = sc->s.scene_center;
    /* 1.2 .. 4 bounding radii away: near origins see a small cap, far ones
     * nearly a hemisphere with the silhouette far from the seed */
    float dist = (1.2f + 2.8f * rng_next_float(r)) * radius;
    *xa = v3_fma(c, square_to_uniform_sphere(v2(rng_next_float(r), rng_next_float(r))), dist);
    vec3 target = v3_fma(c, square_to_uniform_sphere(v2(rng_next_float(r), rng_next_float(r))), 0.4f * radius);
    *w = v3_normalize(v3_sub(target, *xa));
    ray_hit rh;
    if (!accel_intersect(sc->cs.accel, *xa, *w, 0.0f, INFINITY, &rh) || rh.shape != 0) return false;
    shape_fill_hit(&sc->s.shapes[0], 0, *xa, *w, rh.t, rh.prim, rh.bary, h);
    return true;
}

/* Projects n seeds with the given mode and walk length and checks every
 * success; returns the success rate among seeds whose ray hit the shape. */
static double projection_rate(struct pn_scene *sc, proj_mode mode, int walk_steps, int n)
{
    boundary_space bs;
    errbuf err;
    assert_int_equal(boundary_space_build(&bs, &sc->s, &err), PN_OK);
    projector pj;
    assert_int_equal(projector_build(&pj, &bs, &sc->s, &err), PN_OK);
    pj.mode = mode;
    pj.walk_steps = walk_steps;
    const shape *sh = &sc->s.shapes[0];
    rng rs = rng_make(11, 0, 0, 0), rw = rng_make(12, (uint64_t)mode, (uint64_t)walk_steps, 0);
    int ok = 0, tried = 0;
    for (int k = 0; k < n; ++k) {
        vec3 xa, w;
        surface_hit h;
        if (!make_seed(sc, &rs, &xa, &w, &h)) continue;
        ++tried;
        bsample b;
        float u[3];
        if (!project_seed(&pj, xa, w, &h, &rw, &b, u)) continue;
        ++ok;
        assert_true(b.valid && b.pdf > 0.0f && b.shape == 0);
        /* d runs from the origin through x_b (float normalisation: 1e-4) */
        vec3 dd = v3_normalize(v3_sub(b.xb, xa));
        assert_true(v3_dot(dd, b.d) > 1.0f - 1e-4f);
        /* the boundary normal is perpendicular to d: the sample lies on the
         * silhouette as seen along d (1e-4: float cross products of unit vectors) */
        assert_true(fabsf(v3_dot(b.nb, b.d)) < 1e-4f);
        /* a silhouette edge: its two faces face the origin differently, or it is open */
        const bedge *e = &bs.shapes[b.bshape].as.mesh.edges[b.as.mesh.edge];
        if (e->f1 != UINT32_MAX) assert_true(v3_dot(e->n0, dd) * v3_dot(e->n1, dd) < 0.0f);
        /* x_b on that edge: its distance from the segment is float rounding
         * of a lerp (1e-5 of the scene radius) */
        vec3 pa = vpos(sh, e->a), pb = vpos(sh, e->b), ab = v3_sub(pb, pa);
        float t = clampf(v3_dot(v3_sub(b.xb, pa), ab) / v3_dot(ab, ab), 0.0f, 1.0f);
        assert_true(v3_length(v3_sub(b.xb, v3_fma(pa, ab, t))) < 1e-5f * sc->s.scene_radius);
    }
    projector_free(&pj);
    boundary_space_free(&bs);
    /* most rays toward the centre region hit the shape (the squashed ball
     * and Spot are the thinnest: still about half) */
    assert_true(tried > n / 3);
    return (double)ok / (double)tried;
}

typedef struct mode_rates {
    double none, jump0, walk, jump, hybrid, walk60;
} mode_rates;

static mode_rates measure(struct pn_scene *sc, const char *name, int n)
{
    mode_rates m;
    rng rs = rng_make(11, 0, 0, 0);
    int hits = 0;
    for (int k = 0; k < n; ++k) {
        vec3 xa, w;
        surface_hit h;
        hits += make_seed(sc, &rs, &xa, &w, &h) ? 1 : 0;
    }
    /* walk with no steps: only the seed's own face (the floor every
     * operator must beat) */
    m.none = projection_rate(sc, PROJ_WALK, 0, n);
    /* a Jump alone: the face it lands on, no walk after it */
    m.jump0 = projection_rate(sc, PROJ_JUMP, 0, n);
    m.walk = projection_rate(sc, PROJ_WALK, 30, n);
    m.jump = projection_rate(sc, PROJ_JUMP, 30, n);
    m.hybrid = projection_rate(sc, PROJ_HYBRID, 30, n);
    /* the same number of walk steps as hybrid, without the Jump */
    m.walk60 = projection_rate(sc, PROJ_WALK, 60, n);
    fprintf(stderr,
            "  %-18s (%5u faces, %4d seeds) seed face %.3f  jump only %.3f  walk %.3f  jump+walk %.3f  hybrid %.3f  "
            "walk60 %.3f\n",
            name, sc->s.shapes[0].face_count, hits, m.none, m.jump0, m.walk, m.jump, m.hybrid, m.walk60);
    return m;
}

/* Success rates per mode, 2000 seeds each; measured with these seeds
 * (seed generators 1, 2, 3 gave the same within 0.02):
 *                       faces  seed   jump   walk   jump   hybrid walk
 *                              face   only   30     +walk  30+30  60
 *   icosphere           1280   0.000  0.964  1.000  1.000  1.000  1.000
 *   fine icosphere     20480   0.000  0.961  0.000  1.000  1.000  0.614
 *   cube                  12   0.814  0.814  1.000  1.000  1.000  1.000
 *   squashed icosphere  1280   0.002  0.953  0.983  1.000  1.000  1.000
 *   spot                5856   0.012  0.759  0.833  0.986  0.988  0.925
 * (1500 .. 2000 of the 2000 rays hit the shape). A rate over 1500 seeds
 * has a standard error of 0.011 near 0.76, 0.008 near 0.9 and 0.004 near
 * 0.97, so the bounds below sit 3 or more standard errors under the
 * measured rates. What they check: a Jump alone lands on a silhouette face most of
 * the time on smooth meshes (Spot's concavities and uv-seam normals make
 * its smooth silhouette a poorer guide); the modes with a Jump are never
 * worse than walk alone (0.01 slack: paired seeds); on the fine icosphere,
 * whose silhouette lies beyond 30 walk steps from most seeds, the Jump
 * is what finds it, and hybrid beats 60 plain walk steps; the cube shades
 * with per-face normals, where Jump is undefined and jump only equals the
 * seed face exactly. */
static void modes_land_on_silhouettes(void **state)
{
    (void)state;
    enum { N = 2000 };
    struct pn_scene *sc =
        load("<scene version='3.0.0'><shape type='obj'><string name='filename' value='boundary/icosphere.obj'/></shape></scene>");
    mode_rates m = measure(sc, "icosphere", N);
    assert_true(m.jump0 > 0.93);
    assert_true(m.walk > 0.98 && m.jump > 0.99 && m.hybrid > 0.99);
    pn_scene_destroy(sc);

    sc = load("<scene version='3.0.0'><shape type='obj'><string name='filename' value='boundary/icosphere.obj'/></shape></scene>");
    refine_icosphere(sc, 2);
    m = measure(sc, "fine icosphere", N);
    assert_true(m.jump0 > 0.93);
    assert_true(m.walk < 0.05 && m.jump > 0.99 && m.hybrid > 0.99 && m.hybrid > m.walk60 + 0.3);
    pn_scene_destroy(sc);

    sc = load("<scene version='3.0.0'><shape type='cube'/></scene>");
    m = measure(sc, "cube", N);
    assert_true(m.jump0 == m.none);
    assert_true(m.walk > 0.99 && m.jump > 0.99 && m.hybrid > 0.99);
    pn_scene_destroy(sc);

    sc = load("<scene version='3.0.0'><shape type='obj'><string name='filename' value='derivative/icosphere_uv.obj'/>"
              "<transform name='to_world'><scale x='1' y='0.4' z='0.8'/><rotate x='1' angle='30'/></transform></shape></scene>");
    m = measure(sc, "squashed icosphere", N);
    assert_true(m.jump0 > 0.92);
    assert_true(m.walk > 0.96 && m.jump > 0.99 && m.hybrid > 0.99);
    assert_true(m.hybrid >= m.walk - 0.01 && m.jump >= m.walk - 0.01);
    pn_scene_destroy(sc);

    FILE *f = fopen(PN_SHARED_DATA "/meshes/spot_triangulated.obj", "rb");
    if (!f) {
        fprintf(stderr, "  spot: %s/meshes/spot_triangulated.obj not found, skipped\n", PN_SHARED_DATA);
        return;
    }
    fclose(f);
    char xml[512];
    snprintf(xml, sizeof xml,
             "<scene version='3.0.0'><shape type='obj'><string name='filename' value='%s/meshes/spot_triangulated.obj'/>"
             "</shape></scene>",
             PN_SHARED_DATA);
    sc = load(xml);
    m = measure(sc, "spot", N);
    assert_true(m.jump0 > 0.7);
    assert_true(m.walk > 0.78 && m.jump > 0.96 && m.hybrid > 0.96);
    assert_true(m.hybrid >= m.walk - 0.01 && m.jump >= m.walk - 0.01 && m.hybrid > m.walk60 + 0.02);
    pn_scene_destroy(sc);
}

/* |cos| between the smooth shading normal at (f, bary) and the view ray
 * from x_a: 0 on the smooth silhouette. */
static float silhouette_cos(const shape *sh, vec3 xa, uint32_t f, vec2 bary)
{
    surface_hit h;
    shape_fill_hit(sh, 0, xa, v3(0.0f, 0.0f, 1.0f), 1.0f, f, bary, &h);
    return fabsf(v3_dot(h.ns, v3_normalize(v3_sub(h.p, xa))));
}

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* Jump on a smooth mesh sphere moves a seed toward the smooth silhouette:
 * |cos(n, view)| drops. One Newton step already improves every seed (g is
 * quadratic on a sphere, the step overshoots or undershoots but lands much
 * nearer the contour); three steps (what project_mesh takes) converge,
 * quadratically, to the contour. */
static void jump_moves_toward_silhouette(void **state)
{
    (void)state;
    struct pn_scene *sc =
        load("<scene version='3.0.0'><shape type='obj'><string name='filename' value='boundary/icosphere.obj'/></shape></scene>");
    const shape *sh = &sc->s.shapes[0];
    assert_non_null(sh->derived_normals); /* the obj has no normals: the derived ones */
    boundary_space bs;
    errbuf err;
    assert_int_equal(boundary_space_build(&bs, &sc->s, &err), PN_OK);
    projector pj;
    assert_int_equal(projector_build(&pj, &bs, &sc->s, &err), PN_OK);
    assert_int_equal(pj.mode, PROJ_HYBRID); /* the default */
    assert_int_equal(pj.walk_steps, 30);
    enum { N = 1000 };
    float *c0 = malloc(sizeof(float) * N), *c1 = malloc(sizeof(float) * N), *c3 = malloc(sizeof(float) * N);
    assert_true(c0 && c1 && c3);
    rng r = rng_make(21, 0, 0, 0);
    int tried = 0, better = 0;
    for (int k = 0; k < N; ++k) {
        vec3 xa, w;
        surface_hit h;
        if (!make_seed(sc, &r, &xa, &w, &h)) continue;
        uint32_t f, f3;
        vec2 b, b3;
        assert_true(mesh_proj_jump(sh, &pj.shapes[0].as.mesh, xa, h.prim, h.bary, 1, &f, &b));
        assert_true(f < sh->face_count && b.x >= 0.0f && b.y >= 0.0f && b.x + b.y <= 1.0f + 1e-6f);
        assert_true(mesh_proj_jump(sh, &pj.shapes[0].as.mesh, xa, h.prim, h.bary, 3, &f3, &b3));
        c0[tried] = silhouette_cos(sh, xa, h.prim, h.bary);
        c1[tried] = silhouette_cos(sh, xa, f, b);
        c3[tried] = silhouette_cos(sh, xa, f3, b3);
        if (c1[tried] < c0[tried]) ++better;
        ++tried;
    }
    assert_true(tried > N / 2);
    qsort(c0, (size_t)tried, sizeof(float), cmp_float);
    qsort(c1, (size_t)tried, sizeof(float), cmp_float);
    qsort(c3, (size_t)tried, sizeof(float), cmp_float);
    float m0 = c0[tried / 2], m1 = c1[tried / 2], m3 = c3[tried / 2], q3 = c3[(tried * 99) / 100];
    fprintf(stderr,
            "  jump: %d of %d seeds closer after one step; median |cos| %.4f -> %.4f (1 step) -> %.6f (3 steps), "
            "99th percentile after 3 steps %.6f\n",
            better, tried, (double)m0, (double)m1, (double)m3, (double)q3);
    /* measured: 1000 of 1000 closer; median 0.79 -> 0.097 -> 1e-6; 99th percentile 3e-4 */
    assert_true(better == tried);
    assert_true(m1 < 0.25f * m0);
    /* 1e-3 rad off the contour: three float Newton steps from |cos| ~ 0.8 */
    assert_true(q3 < 1e-3f);
    free(c0);
    free(c1);
    free(c3);

    /* the cube shades with per-face normals: g has no gradient along a
     * face, the step is undefined */
    pn_scene_destroy(sc);
    sc = load("<scene version='3.0.0'><shape type='cube'/></scene>");
    projector_free(&pj);
    boundary_space_free(&bs);
    assert_int_equal(boundary_space_build(&bs, &sc->s, &err), PN_OK);
    assert_int_equal(projector_build(&pj, &bs, &sc->s, &err), PN_OK);
    uint32_t f;
    vec2 b;
    const proj_mesh *cube = &pj.shapes[0].as.mesh;
    assert_false(mesh_proj_jump(&sc->s.shapes[0], cube, v3(3.0f, 2.0f, 1.0f), 0, v2(0.3f, 0.3f), 3, &f, &b));
    projector_free(&pj);
    boundary_space_free(&bs);
    pn_scene_destroy(sc);
}

/* The mirror viewpoint of a near-specular seed (proj_mirror_viewpoint):
 * for random tangent planes, previous vertices and segments within
 * PROJ_MIRROR_ANGLE of the mirror direction, the viewpoint is the previous
 * vertex's image (as far from the plane, on the other side), and the line
 * from it to any point along the segment crosses the plane where the
 * reflection law holds; a segment further from the mirror direction, or
 * transmitted, keeps its own origin. */
static void mirror_viewpoint(void **state)
{
    (void)state;
    rng r = rng_make(7, 0, 0, 0);
    for (int k = 0; k < 1000; ++k) {
        vec3 n = square_to_uniform_sphere(v2(rng_next_float(&r), rng_next_float(&r)));
        vec3 xa = v3(rng_next_float(&r), rng_next_float(&r), rng_next_float(&r));
        vec3 wi = square_to_uniform_sphere(v2(rng_next_float(&r), rng_next_float(&r)));
        if (fabsf(v3_dot(wi, n)) < 0.05f) continue;
        vec3 prev = v3_fma(xa, wi, 0.5f + 2.0f * rng_next_float(&r));
        vec3 m = v3_reflect(wi, n);
        frame f = frame_from_normal(m);
        float a = PROJ_MIRROR_ANGLE * rng_next_float(&r) * 0.99f, phi = 6.2831853f * rng_next_float(&r);
        vec3 w = frame_to_world(f, v3(sinf(a) * cosf(phi), sinf(a) * sinf(phi), cosf(a)));
        vec3 view;
        assert_true(proj_mirror_viewpoint(prev, xa, n, wi, w, &view));
        assert_float_equal(v3_dot(v3_sub(view, xa), n), -v3_dot(v3_sub(prev, xa), n), 1e-5f);
        vec3 along = v3_sub(v3_sub(view, xa), v3_scale(n, v3_dot(v3_sub(view, xa), n)));
        vec3 along_prev = v3_sub(v3_sub(prev, xa), v3_scale(n, v3_dot(v3_sub(prev, xa), n)));
        assert_true(v3_length(v3_sub(along, along_prev)) < 1e-5f);
        /* the reflection law where the line from the image to xb crosses the plane */
        vec3 xb = v3_fma(xa, w, 0.3f + rng_next_float(&r));
        vec3 dv = v3_normalize(v3_sub(xb, view));
        float t = v3_dot(v3_sub(xa, view), n) / v3_dot(dv, n);
        vec3 y = v3_fma(view, dv, t);
        vec3 to_prev = v3_normalize(v3_sub(prev, y)), to_xb = v3_normalize(v3_sub(xb, y));
        assert_true(v3_length(v3_sub(v3_reflect(to_prev, n), to_xb)) < 1e-4f);
        /* the same with the normal flipped */
        vec3 view2;
        assert_true(proj_mirror_viewpoint(prev, xa, v3_neg(n), wi, w, &view2));
        assert_true(v3_length(v3_sub(view, view2)) < 1e-5f);
        /* off the mirror direction, and through the surface: no change */
        float b = PROJ_MIRROR_ANGLE * 1.5f;
        vec3 off = frame_to_world(f, v3(sinf(b) * cosf(phi), sinf(b) * sinf(phi), cosf(b)));
        assert_false(proj_mirror_viewpoint(prev, xa, n, wi, off, &view2));
        assert_false(proj_mirror_viewpoint(prev, xa, n, wi, v3_neg(wi), &view2));
    }
}

/* proj_mode and proj_walk_steps reach the projector; bad values are scene
 * errors that name the value. */
static void integrator_properties(void **state)
{
    (void)state;
    struct pn_scene *sc = load("<scene version='3.0.0'><integrator type='prb_projective'>"
                               "<string name='proj_mode' value='walk'/><integer name='proj_walk_steps' value='12'/>"
                               "</integrator><shape type='cube'/></scene>");
    assert_int_equal(sc->s.integrator.proj_mode, PROJ_WALK);
    assert_int_equal(sc->s.integrator.proj_walk_steps, 12);
    boundary_space bs;
    errbuf err;
    assert_int_equal(boundary_space_build(&bs, &sc->s, &err), PN_OK);
    projector pj;
    assert_int_equal(projector_build(&pj, &bs, &sc->s, &err), PN_OK);
    assert_int_equal(pj.mode, PROJ_WALK);
    assert_int_equal(pj.walk_steps, 12);
    projector_free(&pj);
    boundary_space_free(&bs);
    pn_scene_destroy(sc);
    sc = load("<scene version='3.0.0'><integrator type='prb_projective'><string name='proj_mode' value='jump'/>"
              "</integrator><shape type='cube'/></scene>");
    assert_int_equal(sc->s.integrator.proj_mode, PROJ_JUMP);
    assert_int_equal(sc->s.integrator.proj_walk_steps, 30);
    pn_scene_destroy(sc);

    pn_scene *bad = NULL;
    assert_int_equal(pn_scene_load_string(ctx_,
                                          "<scene version='3.0.0'><integrator type='prb_projective'>"
                                          "<string name='proj_mode' value='leap'/></integrator></scene>",
                                          PN_TEST_DATA, NULL, 0, &bad),
                     PN_ERROR_SCENE);
    assert_null(bad);
    assert_non_null(strstr(pn_context_message(ctx_), "'leap'"));
    assert_int_equal(pn_scene_load_string(ctx_,
                                          "<scene version='3.0.0'><integrator type='prb_projective'>"
                                          "<integer name='proj_walk_steps' value='0'/></integrator></scene>",
                                          PN_TEST_DATA, NULL, 0, &bad),
                     PN_ERROR_SCENE);
    assert_non_null(strstr(pn_context_message(ctx_), "proj_walk_steps"));
    assert_int_equal(pn_scene_load_string(ctx_,
                                          "<scene version='3.0.0'><integrator type='prb_projective'>"
                                          "<integer name='proj_walk_steps' value='10001'/></integrator></scene>",
                                          PN_TEST_DATA, NULL, 0, &bad),
                     PN_ERROR_SCENE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(modes_land_on_silhouettes),
        cmocka_unit_test(jump_moves_toward_silhouette),
        cmocka_unit_test(integrator_properties),
        cmocka_unit_test(mirror_viewpoint),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
