/* Mesh topology: welding and edge adjacency on small hand-built meshes whose
 * counts follow from Euler's formula, then the procedural cube and torus
 * knot (split vertices that must weld closed) and Spot (UV seams, genus 0). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/mesh_io.h"
#include "scene/procedural.h"
#include "shapes/topology.h"

static mesh_topology build(const float *pos, uint32_t nv, const uint32_t *faces, uint32_t nf)
{
    mesh_topology t;
    errbuf err;
    pn_status st = mesh_topology_build(pos, nv, faces, nf, &t, &err);
    if (st != PN_OK) fail_msg("mesh_topology_build: %s", err.msg);
    return t;
}

/* Edges sorted by (v0, v1) with v0 < v1; every edge's kind matches its
 * faces; the counters match the table. */
static void check_table(const mesh_topology *t)
{
    uint32_t nb = 0, nn = 0;
    for (uint32_t i = 0; i < t->edge_count; ++i) {
        const mesh_edge *e = &t->edges[i];
        assert_true(e->v0 < e->v1);
        assert_true(e->v1 < t->welded_count);
        if (i > 0) {
            const mesh_edge *p = &t->edges[i - 1];
            assert_true(p->v0 < e->v0 || (p->v0 == e->v0 && p->v1 < e->v1));
        }
        switch (e->kind) {
        case EDGE_BOUNDARY: ++nb; assert_int_equal(e->f1, UINT32_MAX); break;
        case EDGE_INTERIOR: assert_true(e->f0 < e->f1 && e->f1 != UINT32_MAX); break;
        case EDGE_NONMANIFOLD: ++nn; assert_true(e->f0 < e->f1 && e->f1 != UINT32_MAX); break;
        }
    }
    assert_int_equal(nb, t->boundary_edges);
    assert_int_equal(nn, t->nonmanifold_edges);
}

static void test_single_triangle(void **state)
{
    (void)state;
    const float pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t f[] = {0, 1, 2};
    mesh_topology t = build(pos, 3, f, 1);
    check_table(&t);
    assert_int_equal(t.welded_count, 3);
    assert_int_equal(t.edge_count, 3);
    assert_int_equal(t.boundary_edges, 3);
    assert_int_equal(t.degenerate_faces, 0);
    /* sorted: (0,1) (0,2) (1,2), all of face 0 */
    assert_true(t.edges[0].v0 == 0 && t.edges[0].v1 == 1);
    assert_true(t.edges[1].v0 == 0 && t.edges[1].v1 == 2);
    assert_true(t.edges[2].v0 == 1 && t.edges[2].v1 == 2);
    for (int i = 0; i < 3; ++i) assert_int_equal(t.edges[i].f0, 0);
    mesh_topology_free(&t);
    assert_null(t.edges);
}

static void test_two_triangles(void **state)
{
    (void)state;
    /* face 1 uses a copy (5) of vertex 2, as a UV seam would; vertex 4 is
     * (-0, 0, 0), which must weld with vertex 0's +0 */
    const float pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, -0.0f, 0, 0, 0, 1, 0};
    const uint32_t f[] = {0, 1, 2, 1, 3, 5};
    mesh_topology t = build(pos, 6, f, 2);
    check_table(&t);
    assert_int_equal(t.welded_count, 4);
    assert_int_equal(t.weld[4], 0);
    assert_int_equal(t.weld[5], 2);
    assert_int_equal(t.edge_count, 5);
    assert_int_equal(t.boundary_edges, 4);
    uint32_t interior = 0;
    for (uint32_t i = 0; i < t.edge_count; ++i)
        if (t.edges[i].kind == EDGE_INTERIOR) {
            ++interior;
            /* edge (1, 2) between faces 0 and 1 */
            assert_true(t.edges[i].v0 == 1 && t.edges[i].v1 == 2);
            assert_true(t.edges[i].f0 == 0 && t.edges[i].f1 == 1);
        }
    assert_int_equal(interior, 1);
    mesh_topology_free(&t);
}

static void test_tetrahedron(void **state)
{
    (void)state;
    const float pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
    const uint32_t f[] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
    mesh_topology t = build(pos, 4, f, 4);
    check_table(&t);
    /* closed: E = 3F/2 = 6, V - E + F = 2 */
    assert_int_equal(t.edge_count, 6);
    assert_int_equal(t.boundary_edges, 0);
    assert_int_equal(t.nonmanifold_edges, 0);
    assert_int_equal((int)t.welded_count - (int)t.edge_count + 4, 2);
    mesh_topology_free(&t);
}

static void test_nonmanifold_fan(void **state)
{
    (void)state;
    /* three triangles on edge (0, 1) */
    const float pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1};
    const uint32_t f[] = {0, 1, 2, 1, 0, 3, 0, 1, 4};
    mesh_topology t = build(pos, 5, f, 3);
    check_table(&t);
    /* 1 shared + 2 per triangle */
    assert_int_equal(t.edge_count, 7);
    assert_int_equal(t.nonmanifold_edges, 1);
    assert_int_equal(t.boundary_edges, 6);
    assert_true(t.edges[0].v0 == 0 && t.edges[0].v1 == 1 && t.edges[0].kind == EDGE_NONMANIFOLD);
    /* first two faces */
    assert_true(t.edges[0].f0 == 0 && t.edges[0].f1 == 1);
    mesh_topology_free(&t);
}

static void test_degenerate_skipped(void **state)
{
    (void)state;
    /* face 1 repeats a welded vertex (3 is a copy of 1), face 2 is collinear */
    const float pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 0, 0, 2, 0, 0};
    const uint32_t f[] = {0, 1, 2, 1, 3, 2, 0, 1, 4};
    mesh_topology t = build(pos, 5, f, 3);
    check_table(&t);
    assert_int_equal(t.degenerate_faces, 2);
    assert_int_equal(t.edge_count, 3);
    assert_int_equal(t.boundary_edges, 3);
    mesh_topology_free(&t);

    /* an index out of range is an argument error */
    const uint32_t bad[] = {0, 1, 5};
    errbuf err;
    assert_int_equal(mesh_topology_build(pos, 5, bad, 1, &t, &err), PN_ERROR_INVALID_ARGUMENT);
    assert_null(t.edges);
}

static void test_cube_welds_closed(void **state)
{
    (void)state;
    shape s;
    memset(&s, 0, sizeof s);
    errbuf err;
    assert_int_equal(mesh_make_cube(&s, &err), PN_OK);
    mesh_topology t = build(s.positions, s.vertex_count, s.faces, s.face_count);
    check_table(&t);
    /* 24 split vertices weld to the 8 corners; 12 cube edges + 6 diagonals */
    assert_int_equal(t.welded_count, 8);
    assert_int_equal(t.edge_count, 18);
    assert_int_equal(t.boundary_edges, 0);
    assert_int_equal(t.nonmanifold_edges, 0);
    mesh_topology_free(&t);
    mesh_free_arrays(&s);
}

static void test_torus_knot_closed(void **state)
{
    (void)state;
    shape s;
    memset(&s, 0, sizeof s);
    errbuf err;
    const uint32_t seg = 200, sides = 16;
    assert_int_equal(mesh_make_torus_knot(&s, 2, 3, 1.0f, 0.2f, seg, sides, &err), PN_OK);
    mesh_topology t = build(s.positions, s.vertex_count, s.faces, s.face_count);
    check_table(&t);
    /* the seam copies weld: a closed torus, V - E + F = 0 */
    assert_int_equal(t.welded_count, seg * sides);
    assert_int_equal(t.edge_count, 3 * seg * sides);
    assert_int_equal(t.boundary_edges, 0);
    assert_int_equal(t.nonmanifold_edges, 0);
    assert_int_equal(t.degenerate_faces, 0);
    mesh_topology_free(&t);
    mesh_free_arrays(&s);
}

static void test_spot(void **state)
{
    (void)state;
    const char *path = PN_SHARED_DATA "/meshes/spot_triangulated.obj";
    FILE *f = fopen(path, "rb");
    if (!f) skip();
    fclose(f);
    shape s;
    memset(&s, 0, sizeof s);
    errbuf err;
    pn_status st = mesh_read_obj(path, &s, &err);
    if (st != PN_OK) fail_msg("%s", err.msg);
    assert_int_equal(s.face_count, 5856);
    /* UV seams split positions: more output vertices than the 2930 'v' lines */
    assert_true(s.vertex_count > 2930);
    mesh_topology t = build(s.positions, s.vertex_count, s.faces, s.face_count);
    check_table(&t);
    assert_int_equal(t.welded_count, 2930);
    assert_int_equal(t.degenerate_faces, 0);
    assert_int_equal(t.boundary_edges, 0);
    assert_int_equal(t.nonmanifold_edges, 0);
    assert_int_equal(t.edge_count, 3 * 5856 / 2);
    /* genus 0 */
    assert_int_equal((int64_t)t.welded_count - (int64_t)t.edge_count + (int64_t)s.face_count, 2);
    mesh_topology_free(&t);
    mesh_free_arrays(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_single_triangle),  cmocka_unit_test(test_two_triangles),
        cmocka_unit_test(test_tetrahedron),      cmocka_unit_test(test_nonmanifold_fan),
        cmocka_unit_test(test_degenerate_skipped), cmocka_unit_test(test_cube_welds_closed),
        cmocka_unit_test(test_torus_knot_closed), cmocka_unit_test(test_spot),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
