/* Shapes: ray-sphere intersection, vertex normals derived for meshes
 * without stored normals (Mitsuba's angle-weighted rule), hit construction
 * and area sampling. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "math/rng.h"
#include "shapes/shape.h"

static void sphere_hits(void **state)
{
    (void)state;
    float t;
    vec3 c = v3(1.0f, 2.0f, 3.0f);
    /* from outside along the axis: near side at distance 5 - 2 */
    assert_true(sphere_intersect(c, 2.0f, v3(1.0f, 2.0f, 8.0f), v3(0.0f, 0.0f, -1.0f), 0.0f, INFINITY, &t));
    assert_float_equal(t, 3.0f, 1e-6f);
    /* tmax before the sphere: no hit; tmin past the near side: the far side */
    assert_false(sphere_intersect(c, 2.0f, v3(1.0f, 2.0f, 8.0f), v3(0.0f, 0.0f, -1.0f), 0.0f, 2.9f, &t));
    assert_true(sphere_intersect(c, 2.0f, v3(1.0f, 2.0f, 8.0f), v3(0.0f, 0.0f, -1.0f), 3.1f, INFINITY, &t));
    assert_float_equal(t, 7.0f, 1e-6f);
    /* from the centre: the far side at the radius, for a non-unit direction too */
    assert_true(sphere_intersect(c, 2.0f, c, v3(0.0f, 2.0f, 0.0f), 0.0f, INFINITY, &t));
    assert_float_equal(t, 1.0f, 1e-6f);
    /* a ray passing at distance 2.001 misses */
    assert_false(sphere_intersect(c, 2.0f, v3(3.001f, 2.0f, 8.0f), v3(0.0f, 0.0f, -1.0f), 0.0f, INFINITY, &t));
    /* a far-away sphere keeps relative precision (double-precision quadratic) */
    assert_true(sphere_intersect(v3(0.0f, 0.0f, 1e4f), 1.0f, v3s(0.0f), v3(0.0f, 0.0f, 1.0f), 0.0f, INFINITY, &t));
    assert_float_equal(t, 9999.0f, 1e-3f);
}

/* Regular octahedron: by symmetry each vertex's angle-weighted normal is
 * its own axis direction. */
static void derived_normals_octahedron(void **state)
{
    (void)state;
    static const float P[] = {1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1};
    static const uint32_t F[] = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
    shape sh;
    memset(&sh, 0, sizeof sh);
    sh.kind = SHAPE_MESH;
    sh.vertex_count = 6;
    sh.face_count = 8;
    sh.positions = malloc(sizeof P);
    sh.faces = malloc(sizeof F);
    memcpy(sh.positions, P, sizeof P);
    memcpy(sh.faces, F, sizeof F);
    assert_true(shape_commit(&sh));
    assert_non_null(sh.derived_normals);
    for (int v = 0; v < 6; ++v)
        for (int k = 0; k < 3; ++k) assert_float_equal(sh.derived_normals[3 * v + k], P[3 * v + k], 1e-6f);
    /* a hit's shading normal interpolates them; its geometric normal is the face's */
    surface_hit h;
    shape_fill_hit(&sh, 0, v3s(0.0f), v3s(0.0f), 0.0f, 0, v2(0.25f, 0.25f), &h);
    vec3 expect_ns = v3_normalize(v3(0.5f, 0.25f, 0.25f));
    assert_float_equal(h.ns.x, expect_ns.x, 1e-6f);
    assert_float_equal(h.ns.z, expect_ns.z, 1e-6f);
    float s3 = 1.0f / sqrtf(3.0f);
    assert_float_equal(h.ng.x, s3, 1e-6f);
    assert_float_equal(h.ng.y, s3, 1e-6f);
    assert_float_equal(h.p.x, 0.5f, 1e-6f);
    /* flip_normals applies at lookup, even after commit */
    sh.flip_normals = true;
    shape_fill_hit(&sh, 0, v3s(0.0f), v3s(0.0f), 0.0f, 0, v2(0.25f, 0.25f), &h);
    assert_float_equal(h.ng.x, -s3, 1e-6f);
    assert_float_equal(h.ns.x, -expect_ns.x, 1e-6f);
    /* face_normals: no derived normals, ns == ng */
    sh.flip_normals = false;
    sh.face_normals = true;
    assert_true(shape_commit(&sh));
    assert_null(sh.derived_normals);
    shape_fill_hit(&sh, 0, v3s(0.0f), v3s(0.0f), 0.0f, 0, v2(0.25f, 0.25f), &h);
    assert_float_equal(h.ns.x, h.ng.x, 0.0f);
    free(sh.positions);
    free(sh.faces);
    free(sh.face_normals_cache);
    distrib1d_free(&sh.area_distrib);
}

/* Two triangles of areas 1 and 3: uniform area sampling picks the second
 * three times as often, and the sample mean converges to the area-weighted
 * centroid (within 4 standard errors of 2e5 samples). */
static void area_sampling(void **state)
{
    (void)state;
    static const float P[] = {0, 0, 0, 1, 0, 0, 0, 2, 0, 10, 0, 0, 13, 0, 0, 10, 2, 0};
    static const uint32_t F[] = {0, 1, 2, 3, 4, 5};
    shape sh;
    memset(&sh, 0, sizeof sh);
    sh.kind = SHAPE_MESH;
    sh.vertex_count = 6;
    sh.face_count = 2;
    sh.positions = (float *)P;
    sh.faces = (uint32_t *)F;
    sh.face_normals = true;
    assert_true(shape_commit(&sh));
    assert_float_equal(sh.area, 4.0f, 1e-6f);
    rng r = rng_make(3, 0, 0, 0);
    double mx = 0.0, my = 0.0, n2 = 0.0;
    const int N = 200000;
    for (int i = 0; i < N; ++i) {
        shape_sample ss;
        assert_true(shape_sample_area(&sh, v2(rng_next_float(&r), rng_next_float(&r)), &ss));
        assert_float_equal(ss.pdf_area, 0.25f, 1e-7f);
        assert_float_equal(ss.n.z, 1.0f, 1e-6f);
        mx += (double)ss.p.x;
        my += (double)ss.p.y;
        n2 += ss.prim == 1 ? 1.0 : 0.0;
    }
    mx /= N;
    my /= N;
    /* centroids (1/3, 2/3) with weight 1/4 and (11, 2/3) with weight 3/4 */
    double ex = 0.25 / 3.0 + 0.75 * 11.0, ey = 2.0 / 3.0;
    assert_true(fabs(mx - ex) < 4.0 * 4.8 / sqrt((double)N));
    assert_true(fabs(my - ey) < 4.0 * 0.5 / sqrt((double)N));
    assert_true(fabs(n2 / N - 0.75) < 4.0 * sqrt(0.75 * 0.25 / N));
    free(sh.face_normals_cache);
    distrib1d_free(&sh.area_distrib);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(sphere_hits),
        cmocka_unit_test(derived_normals_octahedron),
        cmocka_unit_test(area_sampling),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
