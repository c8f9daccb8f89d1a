/* Boundary sample space (DESIGN.md 3.1): candidate edges on a split-vertex
 * cube, a tetrahedron, an open quad and a concave L prism; exact round trips
 * u -> sample -> u -> sample in both direction modes; the geometry of every
 * sample (lune validity, nb perpendicular to d and t and pointing away from
 * the faces); the densities against their analytic values and the sampled
 * frequencies (edges by length, lunes 1/2, azimuth and cos(theta) uniform,
 * sphere-mode validity = lune / 4 pi); the sphere interior term; degenerate
 * input; the motion of x_b and its adjoint; the camera's silhouettes
 * against the space's rule for the boundary normal. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "math/rng.h"
#include "math/warp.h"
#include "scene/boundary_space.h"
#include "scene/commit.h"
#include "scene/procedural.h"

#define PI_D 3.14159265358979323846

/* ---- building scenes --------------------------------------------------- */

static int32_t add_mesh(scene *s, const float *pos, uint32_t nv, const uint32_t *faces, uint32_t nf)
{
    int32_t i = scene_add_shape(s);
    assert_true(i >= 0);
    shape *sh = &s->shapes[i];
    sh->kind = SHAPE_MESH;
    sh->vertex_count = nv;
    sh->face_count = nf;
    sh->positions = malloc(3 * (size_t)nv * sizeof(float) + 1);
    sh->faces = malloc(3 * (size_t)nf * sizeof(uint32_t) + 1);
    assert_non_null(sh->positions);
    assert_non_null(sh->faces);
    memcpy(sh->positions, pos, 3 * (size_t)nv * sizeof(float));
    memcpy(sh->faces, faces, 3 * (size_t)nf * sizeof(uint32_t));
    return i;
}

static int32_t add_cube(scene *s)
{
    int32_t i = scene_add_shape(s);
    assert_true(i >= 0);
    errbuf err;
    assert_int_equal(mesh_make_cube(&s->shapes[i], &err), PN_OK);
    return i;
}

static int32_t add_quad(scene *s)
{
    int32_t i = scene_add_shape(s);
    assert_true(i >= 0);
    errbuf err;
    assert_int_equal(mesh_make_rectangle(&s->shapes[i], &err), PN_OK);
    return i;
}

/* Regular tetrahedron centred at c, faces wound outward. */
static int32_t add_tetra(scene *s, vec3 c)
{
    float pos[12] = {1, 1, 1, 1, -1, -1, -1, 1, -1, -1, -1, 1};
    uint32_t f[12] = {0, 1, 2, 0, 1, 3, 0, 2, 3, 1, 2, 3};
    for (int k = 0; k < 4; ++k) {
        vec3 p0 = v3(pos[3 * f[3 * k]], pos[3 * f[3 * k] + 1], pos[3 * f[3 * k] + 2]);
        vec3 p1 = v3(pos[3 * f[3 * k + 1]], pos[3 * f[3 * k + 1] + 1], pos[3 * f[3 * k + 1] + 2]);
        vec3 p2 = v3(pos[3 * f[3 * k + 2]], pos[3 * f[3 * k + 2] + 1], pos[3 * f[3 * k + 2] + 2]);
        vec3 n = v3_cross(v3_sub(p1, p0), v3_sub(p2, p0));
        if (v3_dot(n, v3_add(v3_add(p0, p1), p2)) < 0.0f) {
            uint32_t t = f[3 * k + 1];
            f[3 * k + 1] = f[3 * k + 2];
            f[3 * k + 2] = t;
        }
    }
    for (int v = 0; v < 4; ++v) {
        pos[3 * v] += c.x;
        pos[3 * v + 1] += c.y;
        pos[3 * v + 2] += c.z;
    }
    return add_mesh(s, pos, 4, f, 4);
}

/* L-shaped prism: the polygon (0,0) (2,0) (2,1) (1,1) (1,2) (0,2) (counter-
 * clockwise, reflex corner at (1,1)) extruded over z in [0, 1], shared
 * vertices, outward winding. 17 convex edges (12 cap rims, 5 vertical) and
 * one concave vertical edge at (1,1). With `extra`, a far-away triangle is
 * added so the mesh has open boundaries and is no longer closed. */
static int32_t add_lprism(scene *s, bool extra)
{
    static const float xy[6][2] = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
    float pos[3 * 15];
    uint32_t f[3 * 21];
    uint32_t nf = 0;
    for (int v = 0; v < 6; ++v)
        for (int z = 0; z < 2; ++z) {
            pos[3 * (2 * v + z)] = xy[v][0];
            pos[3 * (2 * v + z) + 1] = xy[v][1];
            pos[3 * (2 * v + z) + 2] = (float)z;
        }
#define B(v) (2u * (uint32_t)(v))
#define T(v) (2u * (uint32_t)(v) + 1u)
    /* caps: a fan from the reflex corner 3 */
    static const int fan[4][3] = {{3, 4, 5}, {3, 5, 0}, {3, 0, 1}, {3, 1, 2}};
    for (int k = 0; k < 4; ++k) {
        f[3 * nf] = T(fan[k][0]), f[3 * nf + 1] = T(fan[k][1]), f[3 * nf + 2] = T(fan[k][2]), ++nf;
        f[3 * nf] = B(fan[k][0]), f[3 * nf + 1] = B(fan[k][2]), f[3 * nf + 2] = B(fan[k][1]), ++nf;
    }
    for (int i = 0; i < 6; ++i) {
        int j = (i + 1) % 6;
        f[3 * nf] = B(i), f[3 * nf + 1] = B(j), f[3 * nf + 2] = T(j), ++nf;
        f[3 * nf] = B(i), f[3 * nf + 1] = T(j), f[3 * nf + 2] = T(i), ++nf;
    }
#undef B
#undef T
    uint32_t nv = 12;
    if (extra) {
        const float tri[9] = {10, 10, 10, 11, 10, 10, 10, 11, 10};
        memcpy(pos + 36, tri, sizeof tri);
        f[3 * nf] = 12, f[3 * nf + 1] = 13, f[3 * nf + 2] = 14, ++nf;
        nv = 15;
    }
    return add_mesh(s, pos, nv, f, nf);
}

static int32_t add_sphere(scene *s, vec3 c, float r)
{
    int32_t i = scene_add_shape(s);
    assert_true(i >= 0);
    s->shapes[i].kind = SHAPE_SPHERE;
    s->shapes[i].center = c;
    s->shapes[i].radius = r;
    return i;
}

/* The scene is built by hand, never committed: its meshes get their
 * topology here, as a commit would give them. */
static void build(boundary_space *bs, scene *s)
{
    errbuf err;
    pn_status st = scene_build_topology(s, &err);
    if (st != PN_OK) fail_msg("scene_build_topology: %s", err.msg);
    st = boundary_space_build(bs, s, &err);
    if (st != PN_OK) fail_msg("boundary_space_build: %s", err.msg);
}

/* ---- geometry seen independently of the implementation ------------------- */

static vec3 P(const shape *sh, uint32_t v)
{
    return v3(sh->positions[3 * v], sh->positions[3 * v + 1], sh->positions[3 * v + 2]);
}

static vec3 tangent(const shape *sh, const bedge *e) { return v3_normalize(v3_sub(P(sh, e->b), P(sh, e->a))); }

/* Direction from the edge into face f, perpendicular to the edge: through
 * the corner whose position is neither end. */
static vec3 into(const shape *sh, uint32_t f, const bedge *e)
{
    vec3 pa = P(sh, e->a), pb = P(sh, e->b), t = tangent(sh, e);
    for (int k = 0; k < 3; ++k) {
        vec3 p = P(sh, sh->faces[3 * f + (uint32_t)k]);
        if (v3_length(v3_sub(p, pa)) > 0.0f && v3_length(v3_sub(p, pb)) > 0.0f) {
            vec3 q = v3_sub(p, pa);
            return v3_normalize(v3_fma(q, t, -v3_dot(q, t)));
        }
    }
    fail_msg("face %u has no third corner", f);
    return v3s(0.0f);
}

static vec3 winding_normal(const shape *sh, uint32_t f)
{
    vec3 p0 = P(sh, sh->faces[3 * f]), p1 = P(sh, sh->faces[3 * f + 1]), p2 = P(sh, sh->faces[3 * f + 2]);
    return v3_normalize(v3_cross(v3_sub(p1, p0), v3_sub(p2, p0)));
}

/* Upper 1e-5 tail of chi-square with k degrees of freedom (Wilson-Hilferty,
 * z = 4.265): a correct sampler fails such a test with probability 1e-5. */
static double chi2_crit(int k)
{
    double a = 2.0 / (9.0 * k);
    double c = 1.0 - a + 4.265 * sqrt(a);
    return k * c * c * c;
}

static double chi2(const double *obs, const double *expect, int n)
{
    double x = 0.0;
    for (int i = 0; i < n; ++i) x += (obs[i] - expect[i]) * (obs[i] - expect[i]) / expect[i];
    return x;
}

/* ---- candidate edges --------------------------------------------------- */

static void check_edges_consistent(const scene *s, const bshape *b)
{
    const shape *sh = &s->shapes[b->shape];
    double total = 0.0;
    for (uint32_t i = 0; i < b->as.mesh.edge_count; ++i) {
        const bedge *e = &b->as.mesh.edges[i];
        /* the ends are corners of f0 (and, by position, of f1) */
        int found = 0;
        for (int k = 0; k < 3; ++k) found += sh->faces[3 * e->f0 + (uint32_t)k] == e->a || sh->faces[3 * e->f0 + (uint32_t)k] == e->b;
        assert_int_equal(found, 2);
        /* float length of the same difference: equal to rounding (1e-6 rel) */
        assert_float_equal(e->length, v3_length(v3_sub(P(sh, e->b), P(sh, e->a))), 1e-6f * e->length);
        vec3 n0 = winding_normal(sh, e->f0);
        assert_true(v3_length(v3_sub(n0, e->n0)) < 1e-6f);
        if (e->f1 != UINT32_MAX) {
            vec3 n1 = winding_normal(sh, e->f1);
            assert_true(v3_length(v3_sub(n1, e->n1)) < 1e-6f);
            /* lune = 4 * angle between the normals, from atan2 (acos is ill
             * conditioned near 0, where nearly coplanar edges are); 1e-5
             * covers float rounding */
            float alpha = atan2f(v3_length(v3_cross(n0, n1)), v3_dot(n0, n1));
            assert_float_equal(e->lune, 4.0f * alpha, 1e-5f);
        } else {
            assert_float_equal(e->lune, 4.0f * PN_PI, 1e-6f);
        }
        total += (double)e->length;
    }
    assert_float_equal(b->as.mesh.total_length, (float)total, 1e-5f * (float)total);
}

static void test_candidates(void **state)
{
    (void)state;
    scene s;
    memset(&s, 0, sizeof s);
    add_cube(&s);
    add_tetra(&s, v3(5, 0, 0));
    add_quad(&s);
    add_lprism(&s, false);
    add_lprism(&s, true);
    add_sphere(&s, v3(0, 5, 0), 0.5f);
    boundary_space bs;
    build(&bs, &s);
    assert_int_equal(bs.count, 6);
    /* cube: 18 welded edges, 6 coplanar diagonals out, 12 rims of 2 at 90 degrees */
    assert_int_equal(bs.shapes[0].as.mesh.edge_count, 12);
    assert_float_equal(bs.shapes[0].as.mesh.total_length, 24.0f, 1e-5f);
    for (uint32_t i = 0; i < 12; ++i) assert_float_equal(bs.shapes[0].as.mesh.edges[i].lune, 2.0f * PN_PI, 1e-5f);
    /* tetrahedron: 6 edges, normals at acos(-1/3) */
    assert_int_equal(bs.shapes[1].as.mesh.edge_count, 6);
    for (uint32_t i = 0; i < 6; ++i)
        assert_float_equal(bs.shapes[1].as.mesh.edges[i].lune, 4.0f * acosf(-1.0f / 3.0f), 1e-5f);
    /* quad: 4 open rims, the coplanar diagonal left out */
    assert_int_equal(bs.shapes[2].as.mesh.edge_count, 4);
    for (uint32_t i = 0; i < 4; ++i) assert_int_equal(bs.shapes[2].as.mesh.edges[i].f1, UINT32_MAX);
    /* closed L prism: the concave edge at (1, 1) left out */
    assert_int_equal(bs.shapes[3].as.mesh.edge_count, 17);
    const shape *lp = &s.shapes[3];
    for (uint32_t i = 0; i < 17; ++i) {
        const bedge *e = &bs.shapes[3].as.mesh.edges[i];
        vec3 a = P(lp, e->a), b = P(lp, e->b);
        assert_false(a.x == 1.0f && a.y == 1.0f && b.x == 1.0f && b.y == 1.0f);
    }
    /* not closed any more: the concave edge is kept, plus 3 open rims */
    assert_int_equal(bs.shapes[4].as.mesh.edge_count, 21);
    assert_int_equal(bs.shapes[5].as.mesh.edge_count, 0);
    for (uint32_t k = 0; k < 5; ++k) check_edges_consistent(&s, &bs.shapes[k]);

    /* weights: lengths and 2 pi r, normalised */
    double w[6];
    double sum = 0.0;
    for (int k = 0; k < 5; ++k) w[k] = (double)bs.shapes[k].as.mesh.total_length;
    w[5] = 2.0 * PI_D * 0.5;
    for (int k = 0; k < 6; ++k) sum += w[k];
    for (uint32_t k = 0; k < 6; ++k) {
        assert_int_equal(bs.shapes[k].shape, (int32_t)k);
        assert_float_equal(bs.shapes[k].weight, (float)(w[k] / sum), 1e-6f);
        assert_float_equal(bs.cdf[k + 1] - bs.cdf[k], (float)(w[k] / sum), 1e-6f);
    }
    assert_float_equal(bs.cdf[6], 1.0f, 0.0f);
    boundary_space_free(&bs);
    scene_clear(&s);
}

/* Coplanar means coplanar up to rounding, not a small dihedral angle: a quad
 * folded along its diagonal by 1e-3 rad (the twist of a tube mesh's quads)
 * keeps the diagonal, a silhouette for viewers within 1e-3 rad of edge-on
 * (where outlines are), with lune 4 x 1e-3; the same quad flat, rotated and
 * moved far from the origin so that its corners are rounded, leaves it out. */
static void test_nearly_coplanar(void **state)
{
    (void)state;
    const float fold = 1e-3f;
    /* triangles (0, 1, 2) and (0, 2, 3) share the diagonal 0-2 along x = y;
     * corner 3 is lifted so that the second face turns by `fold` about it */
    const float d = 1.0f / sqrtf(2.0f); /* corner 1 / 3 distance from the diagonal */
    const float folded[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, d * sinf(fold)};
    const uint32_t f[] = {0, 1, 2, 0, 2, 3};
    scene s;
    memset(&s, 0, sizeof s);
    add_mesh(&s, folded, 4, f, 2);
    float flat[12];
    const float base[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    frame fr = frame_from_normal(v3_normalize(v3(0.3f, 0.8f, 0.52f)));
    for (int k = 0; k < 4; ++k) {
        vec3 p = v3_fma(v3_fma(v3(37.3f, -21.9f, 14.1f), fr.s, base[3 * k]), fr.t, base[3 * k + 1]);
        flat[3 * k] = p.x;
        flat[3 * k + 1] = p.y;
        flat[3 * k + 2] = p.z;
    }
    add_mesh(&s, flat, 4, f, 2);
    boundary_space bs;
    build(&bs, &s);
    assert_int_equal(bs.shapes[0].as.mesh.edge_count, 5);
    int diagonals = 0;
    for (uint32_t i = 0; i < 5; ++i) {
        const bedge *e = &bs.shapes[0].as.mesh.edges[i];
        if (e->f1 == UINT32_MAX) continue;
        ++diagonals;
        assert_float_equal(e->lune, 4.0f * fold, 1e-4f * 4.0f * fold + 2e-6f);
    }
    assert_int_equal(diagonals, 1);
    assert_int_equal(bs.shapes[1].as.mesh.edge_count, 4);
    check_edges_consistent(&s, &bs.shapes[0]);
    boundary_space_free(&bs);
    scene_clear(&s);
}

/* A closed sheet of zero thickness (one triangle twice, opposite windings):
 * its rims are knife edges, convex although f1's third corner lies in f0's
 * plane, with normals opposite (alpha = pi): every direction but the
 * sheet's plane is a silhouette. */
static void test_knife_edges(void **state)
{
    (void)state;
    scene s;
    memset(&s, 0, sizeof s);
    const float pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t f[] = {0, 1, 2, 0, 2, 1};
    add_mesh(&s, pos, 3, f, 2);
    boundary_space bs;
    build(&bs, &s);
    assert_int_equal(bs.count, 1);
    assert_int_equal(bs.shapes[0].as.mesh.edge_count, 3);
    for (uint32_t k = 0; k < 3; ++k) {
        assert_true(bs.shapes[0].as.mesh.edges[k].f1 != UINT32_MAX);
        assert_float_equal(bs.shapes[0].as.mesh.edges[k].lune, 4.0f * PN_PI, 1e-5f);
    }
    rng r = rng_make(14, 1, 2, 3);
    for (int i = 0; i < 2000; ++i) {
        bsample a;
        boundary_sample_eval(&bs, &s, rng_next_float(&r), rng_next_float(&r), rng_next_float(&r), BDIR_LUNE, &a);
        assert_true(a.valid);
        /* nb points out of the sheet's rim, within the plane's normal
         * section: away from the opposite corner */
        const bedge *e = &bs.shapes[0].as.mesh.edges[a.as.mesh.edge];
        assert_true(v3_dot(a.nb, into(&s.shapes[0], e->f0, e)) < 0.0f);
        float v[3];
        assert_true(boundary_sample_invert(&bs, &s, &a, BDIR_LUNE, v));
        bsample b;
        boundary_sample_eval(&bs, &s, v[0], v[1], v[2], BDIR_LUNE, &b);
        assert_true(v3_length(v3_sub(a.d, b.d)) < 1e-5f); /* float round trip */
    }
    boundary_space_free(&bs);
    scene_clear(&s);
}

/* ---- round trips ------------------------------------------------------- */

static void make_mixed(scene *s)
{
    memset(s, 0, sizeof *s);
    add_cube(s);
    add_tetra(s, v3(5, 0, 0));
    add_quad(s);
    add_lprism(s, false);
    add_sphere(s, v3(0, 5, 0), 0.5f);
}

/* distance of two u coordinates, periodic for the azimuths */
static float du(float a, float b, bool periodic)
{
    float x = fabsf(a - b);
    return periodic && x > 0.5f ? 1.0f - x : x;
}

/* Two samples of the same u (or of u and its round trip). */
static void same_sample(const bsample *a, const bsample *b)
{
    assert_true(a->valid && b->valid);
    assert_int_equal(a->shape, b->shape);
    assert_int_equal(a->bshape, b->bshape);
    assert_int_equal(a->as.mesh.edge, b->as.mesh.edge);
    /* positions of size ~5 and unit vectors after a float round trip of u:
     * a few ulps of 1, amplified by trig and by the rescales of u.x */
    assert_true(v3_length(v3_sub(a->xb, b->xb)) < 1e-5f);
    assert_true(v3_length(v3_sub(a->d, b->d)) < 1e-5f);
    /* nb = normalize(d x t): the error in d grows by 1/|t x d| */
    if (a->geom > 0.05f) assert_true(v3_length(v3_sub(a->nb, b->nb)) < 1e-4f);
    assert_float_equal(a->pdf, b->pdf, 1e-5f * a->pdf);
}

/* sin of the polar angle of the axis about which u.y is an azimuth */
static float azimuth_radius(const boundary_space *bs, const scene *s, const bsample *a, bdir_mode mode)
{
    const bshape *b = &bs->shapes[a->bshape];
    const shape *sh = &s->shapes[b->shape];
    if (b->kind == SHAPE_SPHERE) {
        vec3 n = v3_normalize(v3_sub(a->xb, sh->center));
        return sqrtf(fmaxf(0.0f, 1.0f - n.z * n.z));
    }
    const bedge *e = &b->as.mesh.edges[a->as.mesh.edge];
    if (mode == BDIR_LUNE && e->f1 != UINT32_MAX) {
        float z = v3_dot(a->d, tangent(sh, e));
        return sqrtf(fmaxf(0.0f, 1.0f - z * z));
    }
    return sqrtf(fmaxf(0.0f, 1.0f - a->d.z * a->d.z));
}

static bool u1_periodic(const boundary_space *bs, const bsample *a, bdir_mode mode)
{
    const bshape *b = &bs->shapes[a->bshape];
    if (b->kind == SHAPE_SPHERE) return true;
    return mode == BDIR_SPHERE || b->as.mesh.edges[a->as.mesh.edge].f1 == UINT32_MAX;
}

static void test_round_trip_u(void **state)
{
    (void)state;
    scene s;
    make_mixed(&s);
    boundary_space bs;
    build(&bs, &s);
    rng r = rng_make(11, 1, 2, 3);
    for (int m = 0; m < 2; ++m) {
        bdir_mode mode = m ? BDIR_LUNE : BDIR_SPHERE;
        int valid = 0, n = 4000;
        for (int i = 0; i < n; ++i) {
            float u[3] = {rng_next_float(&r), rng_next_float(&r), rng_next_float(&r)};
            bsample a, b;
            boundary_sample_eval(&bs, &s, u[0], u[1], u[2], mode, &a);
            if (!a.valid) {
                assert_float_equal(a.pdf, 0.0f, 0.0f);
                continue;
            }
            ++valid;
            float v[3];
            assert_true(boundary_sample_invert(&bs, &s, &a, mode, v));
            /* u.x and the polar coordinate: float round trip, a few ulps
             * amplified by the slab rescales (x ~10) */
            assert_true(du(u[0], v[0], false) < 1e-5f);
            assert_true(du(u[2], v[2], false) < 1e-5f);
            /* the azimuth: its error grows as 1/sin(polar angle) */
            float rad = azimuth_radius(&bs, &s, &a, mode);
            if (rad > 1e-3f) assert_true(du(u[1], v[1], u1_periodic(&bs, &a, mode)) < 1e-5f / rad);
            boundary_sample_eval(&bs, &s, v[0], v[1], v[2], mode, &b);
            same_sample(&a, &b);
            const bshape *ba = &bs.shapes[a.bshape];
            if (fabsf(v3_dot(a.d, ba->kind == SHAPE_MESH ? ba->as.mesh.edges[a.as.mesh.edge].n0 : a.nb)) > 1e-4f)
                assert_int_equal(a.as.mesh.face, b.as.mesh.face);
        }
        /* lune mode wastes nothing; sphere mode keeps the open quad's
         * samples, the sphere's and about half of the others */
        if (mode == BDIR_LUNE) assert_int_equal(valid, n);
        else assert_true(valid > n / 3 && valid < n);
    }
    boundary_space_free(&bs);
    scene_clear(&s);
}

static vec3 random_dir(rng *r)
{
    float a = rng_next_float(r), b = rng_next_float(r);
    return square_to_uniform_sphere(v2(a, b));
}

/* Samples made by hand (a random point on every edge and a random
 * direction), inverted and evaluated again. */
static void test_round_trip_sample(void **state)
{
    (void)state;
    scene s;
    make_mixed(&s);
    boundary_space bs;
    build(&bs, &s);
    rng r = rng_make(12, 1, 2, 3);
    int outside = 0, inside = 0;
    for (uint32_t k = 0; k < bs.count; ++k) {
        const bshape *b = &bs.shapes[k];
        const shape *sh = &s.shapes[b->shape];
        uint32_t ne = b->kind == SHAPE_MESH ? b->as.mesh.edge_count : 1;
        for (uint32_t ei = 0; ei < ne; ++ei)
            for (int j = 0; j < 60; ++j) {
                bsample smp;
                memset(&smp, 0, sizeof smp);
                smp.shape = b->shape;
                smp.kind = b->kind;
                /* a wrong bshape index: found again through the scene shape */
                smp.bshape = j % 2 ? k : UINT32_MAX;
                float prod = 1.0f;
                bool open = true;
                if (b->kind == SHAPE_MESH) {
                    const bedge *e = &b->as.mesh.edges[ei];
                    smp.as.mesh.edge = ei;
                    smp.as.mesh.s = 0.02f + 0.96f * rng_next_float(&r);
                    smp.xb = v3_lerp(P(sh, e->a), P(sh, e->b), smp.as.mesh.s);
                    smp.d = random_dir(&r);
                    open = e->f1 == UINT32_MAX;
                    prod = v3_dot(smp.d, e->n0) * v3_dot(smp.d, e->n1);
                    /* too close to a lune's rim to call in float */
                    if (!open && fabsf(prod) < 1e-4f) continue;
                } else {
                    vec3 n = random_dir(&r);
                    frame f = frame_from_normal(n);
                    float psi = 2.0f * PN_PI * rng_next_float(&r);
                    smp.xb = v3_fma(sh->center, n, sh->radius);
                    smp.d = v3_add(v3_scale(f.s, cosf(psi)), v3_scale(f.t, sinf(psi)));
                }
                for (int m = 0; m < 2; ++m) {
                    bdir_mode mode = m ? BDIR_LUNE : BDIR_SPHERE;
                    float u[3];
                    bool ok = boundary_sample_invert(&bs, &s, &smp, mode, u);
                    bool in_lune = open || prod < 0.0f;
                    /* sphere mode inverts everything; lune mode exactly the
                     * silhouette directions */
                    assert_true(ok == (mode == BDIR_SPHERE || in_lune));
                    float pdf = boundary_sample_pdf(&bs, &s, &smp, mode);
                    if (!ok) {
                        ++outside;
                        assert_float_equal(pdf, 0.0f, 0.0f);
                        continue;
                    }
                    bsample a;
                    boundary_sample_eval(&bs, &s, u[0], u[1], u[2], mode, &a);
                    assert_int_equal(a.valid, in_lune);
                    if (!in_lune) {
                        assert_float_equal(a.pdf, 0.0f, 0.0f);
                        assert_float_equal(pdf, 0.0f, 0.0f);
                        continue;
                    }
                    ++inside;
                    assert_int_equal(a.shape, smp.shape);
                    assert_int_equal(a.bshape, k);
                    assert_int_equal(a.as.mesh.edge, smp.as.mesh.edge);
                    /* float round trip of positions of size ~5 (see same_sample) */
                    assert_true(v3_length(v3_sub(a.xb, smp.xb)) < 1e-5f);
                    assert_true(v3_length(v3_sub(a.d, smp.d)) < 1e-5f);
                    /* the density of the sample as given is the one eval reports */
                    assert_float_equal(pdf, a.pdf, 1e-6f * a.pdf);
                }
            }
    }
    /* both outcomes happened many times */
    assert_true(outside > 200 && inside > 1000);
    boundary_space_free(&bs);
    scene_clear(&s);
}

/* ---- the geometry of samples ------------------------------------------- */

static void check_sample_geometry(const boundary_space *bs, const scene *s, const bsample *a, bdir_mode mode)
{
    const bshape *b = &bs->shapes[a->bshape];
    const shape *sh = &s->shapes[b->shape];
    /* |d| = |nb| = 1 and perpendicularity: float rounding of unit vectors */
    assert_float_equal(v3_length(a->d), 1.0f, 1e-5f);
    assert_float_equal(v3_length(a->nb), 1.0f, 1e-5f);
    assert_true(fabsf(v3_dot(a->nb, a->d)) < 1e-5f);
    assert_true(isfinite(a->pdf) && a->pdf > 0.0f);
    assert_float_equal(boundary_sample_pdf(bs, s, a, mode), a->pdf, 1e-6f * a->pdf);
    if (b->kind == SHAPE_SPHERE) return;
    const bedge *e = &b->as.mesh.edges[a->as.mesh.edge];
    vec3 t = tangent(sh, e);
    bool open = e->f1 == UINT32_MAX;
    assert_true(fabsf(v3_dot(a->nb, t)) < 1e-5f);
    assert_float_equal(a->geom, v3_length(v3_cross(t, a->d)), 1e-6f);
    /* on the edge at s */
    vec3 x = v3_lerp(P(sh, e->a), P(sh, e->b), a->as.mesh.s);
    assert_true(v3_length(v3_sub(x, a->xb)) < 1e-6f);
    /* a silhouette direction; nb away from the faces */
    if (!open) assert_true(v3_dot(a->d, e->n0) * v3_dot(a->d, e->n1) < 0.0f);
    assert_true(v3_dot(a->nb, into(sh, e->f0, e)) < 0.0f);
    if (!open) assert_true(v3_dot(a->nb, into(sh, e->f1, e)) < 0.0f);
    /* the shading face faces the sensor side (the open quad: its one face) */
    if (!open) {
        assert_true(a->as.mesh.face == e->f0 || a->as.mesh.face == e->f1);
        assert_true(v3_dot(winding_normal(sh, a->as.mesh.face), a->d) < 0.0f);
    } else {
        assert_int_equal(a->as.mesh.face, e->f0);
    }
    /* the barycentrics reproduce x_b on that face (float: 1e-6 of size ~5) */
    const uint32_t *fv = sh->faces + 3 * a->as.mesh.face;
    vec2 bc = a->as.mesh.bary;
    vec3 y = v3_add(v3_add(v3_scale(P(sh, fv[0]), 1.0f - bc.x - bc.y), v3_scale(P(sh, fv[1]), bc.x)),
                    v3_scale(P(sh, fv[2]), bc.y));
    assert_true(v3_length(v3_sub(y, a->xb)) < 1e-5f);
    /* pdf = weight * pdf_dir / total length */
    float pdf_dir = (mode == BDIR_LUNE && !open) ? 1.0f / e->lune : 1.0f / (4.0f * PN_PI);
    assert_float_equal(a->pdf, b->weight * pdf_dir / b->as.mesh.total_length, 1e-6f * a->pdf);
}

static void test_sample_geometry(void **state)
{
    (void)state;
    scene s;
    make_mixed(&s);
    boundary_space bs;
    build(&bs, &s);
    rng r = rng_make(13, 1, 2, 3);
    for (int m = 0; m < 2; ++m) {
        bdir_mode mode = m ? BDIR_LUNE : BDIR_SPHERE;
        for (int i = 0; i < 20000; ++i) {
            bsample a;
            boundary_sample_eval(&bs, &s, rng_next_float(&r), rng_next_float(&r), rng_next_float(&r), mode, &a);
            if (mode == BDIR_LUNE) assert_true(a.valid);
            if (a.valid) check_sample_geometry(&bs, &s, &a, mode);
        }
    }
    boundary_space_free(&bs);
    scene_clear(&s);
}

/* ---- frequencies ------------------------------------------------------- */

/* One mesh alone: edges by length, lunes half each, the azimuth inside the
 * lune and cos(theta) about the edge uniform (chi-square at p = 1e-5). */
static void check_lune_frequencies(void (*make)(scene *), uint64_t seed)
{
    scene s;
    memset(&s, 0, sizeof s);
    make(&s);
    boundary_space bs;
    build(&bs, &s);
    assert_int_equal(bs.count, 1);
    const bshape *b = &bs.shapes[0];
    const shape *sh = &s.shapes[0];
    enum { N = 60000, BINS = 20 };
    uint32_t ne = b->as.mesh.edge_count;
    double *edge_obs = calloc(ne, sizeof(double)), *edge_exp = calloc(ne, sizeof(double));
    assert_non_null(edge_obs);
    assert_non_null(edge_exp);
    double az[BINS] = {0}, cz[BINS] = {0}, flat[BINS];
    int lune0 = 0;
    rng r = rng_make(seed, 1, 2, 3);
    for (int i = 0; i < N; ++i) {
        bsample a;
        boundary_sample_eval(&bs, &s, rng_next_float(&r), rng_next_float(&r), rng_next_float(&r), BDIR_LUNE, &a);
        assert_true(a.valid);
        const bedge *e = &b->as.mesh.edges[a.as.mesh.edge];
        edge_obs[a.as.mesh.edge] += 1.0;
        vec3 t = tangent(sh, e);
        /* the lune's frame, computed apart from the implementation: e2 the
         * part of n1 perpendicular to n0, the lunes start at -e2 and +e2 */
        vec3 e2 = v3_normalize(v3_fma(e->n1, e->n0, -v3_dot(e->n1, e->n0)));
        float alpha = acosf(v3_dot(e->n0, e->n1));
        float z = v3_dot(a.d, t);
        vec3 w = v3_normalize(v3_fma(a.d, t, -z));
        bool first = v3_dot(a.d, e->n0) > 0.0f;
        lune0 += first;
        float ang = acosf(clampf(v3_dot(w, first ? v3_neg(e2) : e2), -1.0f, 1.0f));
        int bin = (int)(ang / alpha * BINS);
        az[bin < 0 ? 0 : (bin >= BINS ? BINS - 1 : bin)] += 1.0;
        int zb = (int)((z + 1.0f) * 0.5f * BINS);
        cz[zb < 0 ? 0 : (zb >= BINS ? BINS - 1 : zb)] += 1.0;
    }
    for (uint32_t k = 0; k < ne; ++k) edge_exp[k] = N * (double)b->as.mesh.edges[k].length / (double)b->as.mesh.total_length;
    for (int k = 0; k < BINS; ++k) flat[k] = (double)N / BINS;
    assert_true(chi2(edge_obs, edge_exp, (int)ne) < chi2_crit((int)ne - 1));
    assert_true(chi2(az, flat, BINS) < chi2_crit(BINS - 1));
    assert_true(chi2(cz, flat, BINS) < chi2_crit(BINS - 1));
    /* binomial(N, 1/2) within 4 sigma */
    assert_true(fabs(lune0 - N / 2.0) < 4.0 * sqrt(N * 0.25));
    free(edge_obs);
    free(edge_exp);
    boundary_space_free(&bs);
    scene_clear(&s);
}

static void make_lprism(scene *s) { add_lprism(s, false); }
static void make_tetra(scene *s) { add_tetra(s, v3(0, 0, 0)); }
static void make_cube(scene *s) { add_cube(s); }
static void make_quad(scene *s) { add_quad(s); }

static void test_lune_frequencies(void **state)
{
    (void)state;
    check_lune_frequencies(make_lprism, 21); /* unequal lengths, alpha = pi/2 */
    check_lune_frequencies(make_tetra, 22);  /* alpha = acos(-1/3) */
}

/* Sphere mode: the fraction of valid samples on each edge is lune / 4 pi. */
static void check_sphere_validity(void (*make)(scene *), uint64_t seed)
{
    scene s;
    memset(&s, 0, sizeof s);
    make(&s);
    boundary_space bs;
    build(&bs, &s);
    const bshape *b = &bs.shapes[0];
    enum { N = 60000 };
    double tot[32] = {0}, ok[32] = {0};
    assert_true(b->as.mesh.edge_count <= 32);
    rng r = rng_make(seed, 1, 2, 3);
    for (int i = 0; i < N; ++i) {
        bsample a;
        boundary_sample_eval(&bs, &s, rng_next_float(&r), rng_next_float(&r), rng_next_float(&r), BDIR_SPHERE, &a);
        tot[a.as.mesh.edge] += 1.0;
        ok[a.as.mesh.edge] += a.valid;
    }
    for (uint32_t k = 0; k < b->as.mesh.edge_count; ++k) {
        assert_true(tot[k] > 1000.0);
        if (b->as.mesh.edges[k].f1 == UINT32_MAX) {
            /* open: every direction except the measure-zero degenerate ones */
            assert_float_equal(ok[k], tot[k], 0.0);
            continue;
        }
        double p = (double)b->as.mesh.edges[k].lune / (4.0 * PI_D);
        /* binomial within 4 sigma */
        assert_true(fabs(ok[k] / tot[k] - p) <= 4.0 * sqrt(p * (1.0 - p) / tot[k]));
    }
    boundary_space_free(&bs);
    scene_clear(&s);
}

static void test_sphere_mode_validity(void **state)
{
    (void)state;
    check_sphere_validity(make_cube, 31);  /* 1/2 */
    check_sphere_validity(make_tetra, 32); /* acos(-1/3)/pi = 0.608 */
    check_sphere_validity(make_quad, 33);  /* open: 1 */
}

/* ---- spheres ----------------------------------------------------------- */

static void test_sphere_samples(void **state)
{
    (void)state;
    scene s;
    memset(&s, 0, sizeof s);
    vec3 c = v3(1, 2, 3);
    float radius = 0.5f;
    add_sphere(&s, c, radius);
    boundary_space bs;
    build(&bs, &s);
    assert_int_equal(bs.count, 1);
    assert_float_equal(bs.shapes[0].weight, 1.0f, 0.0f);
    enum { N = 40000, BINS = 20 };
    double zb[BINS] = {0}, pb[BINS] = {0}, flat[BINS];
    rng r = rng_make(41, 1, 2, 3);
    float expect_pdf = 1.0f / (4.0f * PN_PI * radius * radius) / (2.0f * PN_PI);
    for (int i = 0; i < N; ++i) {
        bsample a;
        float u0 = rng_next_float(&r);
        boundary_sample_eval(&bs, &s, u0, rng_next_float(&r), rng_next_float(&r), BDIR_LUNE, &a);
        assert_true(a.valid);
        vec3 n = v3_scale(v3_sub(a.xb, c), 1.0f / radius);
        /* on the surface, d tangent, nb the outward normal: float rounding */
        assert_float_equal(v3_length(n), 1.0f, 1e-5f);
        assert_true(fabsf(v3_dot(a.d, n)) < 1e-5f);
        assert_float_equal(v3_length(a.d), 1.0f, 1e-5f);
        assert_true(v3_length(v3_sub(a.nb, n)) < 1e-5f);
        assert_float_equal(a.geom, 1.0f / radius, 1e-6f);
        assert_float_equal(a.pdf, expect_pdf, 1e-6f * expect_pdf);
        assert_float_equal(boundary_sample_pdf(&bs, &s, &a, BDIR_SPHERE), expect_pdf, 1e-6f * expect_pdf);
        int k = (int)((n.z + 1.0f) * 0.5f * BINS);
        zb[k < 0 ? 0 : (k >= BINS ? BINS - 1 : k)] += 1.0;
        /* psi = angle of d in the frame of n: uniform, and equal to 2 pi u0 */
        frame f = frame_from_normal(v3_normalize(n));
        float psi = atan2f(v3_dot(a.d, f.t), v3_dot(a.d, f.s));
        if (psi < 0.0f) psi += 2.0f * PN_PI;
        assert_true(du(psi / (2.0f * PN_PI), u0, true) < 1e-5f);
        k = (int)(psi / (2.0f * PN_PI) * BINS);
        pb[k < 0 ? 0 : (k >= BINS ? BINS - 1 : k)] += 1.0;
    }
    for (int k = 0; k < BINS; ++k) flat[k] = (double)N / BINS;
    /* uniform area on a sphere = uniform z (Archimedes) */
    assert_true(chi2(zb, flat, BINS) < chi2_crit(BINS - 1));
    assert_true(chi2(pb, flat, BINS) < chi2_crit(BINS - 1));
    boundary_space_free(&bs);
    scene_clear(&s);
}

/* ---- degenerate input --------------------------------------------------- */

static bool sample_finite(const bsample *a)
{
    return v3_is_finite(a->xb) && v3_is_finite(a->d) && v3_is_finite(a->nb) && isfinite(a->pdf) &&
           isfinite(a->geom) && isfinite(a->as.mesh.s) && isfinite(a->as.mesh.bary.x) && isfinite(a->as.mesh.bary.y);
}

static void test_degenerate(void **state)
{
    (void)state;
    /* empty scene: nothing to sample */
    scene s;
    memset(&s, 0, sizeof s);
    boundary_space bs;
    build(&bs, &s);
    assert_int_equal(bs.count, 0);
    bsample a;
    boundary_sample_eval(&bs, &s, 0.3f, 0.3f, 0.3f, BDIR_LUNE, &a);
    assert_false(a.valid);
    assert_float_equal(a.pdf, 0.0f, 0.0f);
    float u[3];
    assert_false(boundary_sample_invert(&bs, &s, &a, BDIR_LUNE, u));
    assert_float_equal(boundary_sample_pdf(&bs, &s, &a, BDIR_LUNE), 0.0f, 0.0f);
    boundary_space_free(&bs);

    /* a triangle with a zero-length edge (vertices 1 and 2 coincide) next
     * to a proper one, a mesh of only that triangle and a zero sphere */
    const float pos[] = {0, 0, 0, 1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
    const uint32_t good[] = {0, 1, 2, 0, 3, 4};
    const uint32_t bad[] = {0, 1, 2};
    add_mesh(&s, pos, 5, good, 2);
    add_mesh(&s, pos, 5, bad, 1);
    add_sphere(&s, v3(0, 0, 0), 0.0f);
    build(&bs, &s);
    /* only the good triangle: its 3 open rims */
    assert_int_equal(bs.count, 1);
    assert_int_equal(bs.shapes[0].as.mesh.edge_count, 3);
    for (uint32_t k = 0; k < 3; ++k) assert_true(bs.shapes[0].as.mesh.edges[k].length > 0.5f);
    const float us[] = {0.0f, 0x1p-24f, 0.5f, 0x1.fffffep-1f, 1.0f, -1.0f, NAN};
    int n = (int)(sizeof us / sizeof us[0]);
    for (int m = 0; m < 2; ++m)
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j)
                for (int k = 0; k < n; ++k) {
                    boundary_sample_eval(&bs, &s, us[i], us[j], us[k], m ? BDIR_LUNE : BDIR_SPHERE, &a);
                    assert_true(sample_finite(&a));
                    if (!a.valid) assert_float_equal(a.pdf, 0.0f, 0.0f);
                }
    boundary_space_free(&bs);
    scene_clear(&s);

    /* the cube: u.z = 0 gives d = t in lune mode (cos theta = 1), where nb
     * is undefined: invalid, zero pdf, finite */
    memset(&s, 0, sizeof s);
    add_cube(&s);
    build(&bs, &s);
    boundary_sample_eval(&bs, &s, 0.4f, 0.3f, 0.0f, BDIR_LUNE, &a);
    assert_false(a.valid);
    assert_float_equal(a.pdf, 0.0f, 0.0f);
    assert_true(sample_finite(&a));
    assert_float_equal(boundary_sample_pdf(&bs, &s, &a, BDIR_LUNE), 0.0f, 0.0f);
    /* a direction into both faces is no silhouette: no preimage in lune
     * mode, zero density in both */
    boundary_sample_eval(&bs, &s, 0.4f, 0.3f, 0.5f, BDIR_LUNE, &a);
    assert_true(a.valid);
    const bedge *e = &bs.shapes[0].as.mesh.edges[a.as.mesh.edge];
    a.d = v3_normalize(v3_neg(v3_add(e->n0, e->n1)));
    assert_false(boundary_sample_invert(&bs, &s, &a, BDIR_LUNE, u));
    assert_true(boundary_sample_invert(&bs, &s, &a, BDIR_SPHERE, u));
    assert_float_equal(boundary_sample_pdf(&bs, &s, &a, BDIR_LUNE), 0.0f, 0.0f);
    assert_float_equal(boundary_sample_pdf(&bs, &s, &a, BDIR_SPHERE), 0.0f, 0.0f);
    /* an edge index out of range */
    a.as.mesh.edge = 99;
    assert_false(boundary_sample_invert(&bs, &s, &a, BDIR_SPHERE, u));
    assert_float_equal(boundary_sample_pdf(&bs, &s, &a, BDIR_SPHERE), 0.0f, 0.0f);
    boundary_space_free(&bs);
    scene_clear(&s);
}

/* ---- the motion of x_b and the camera's silhouettes ---------------------- */

static float urand(rng *r) { return 2.0f * rng_next_float(r) - 1.0f; }

/* x_b keeps its place on its primitive (s along the edge; the direction n
 * from the centre on a sphere) while the shape moves (DESIGN.md section 2):
 * shape_xb_velocity against a central difference of that point on the
 * moved shape, and shape_xb_adjoint as its exact transpose,
 * <g, v(t)> = <adj(g), t>. Both maps are linear in the tangent, so h = 0.01
 * leaves only float rounding: positions of size ~5 (6e-7) over 2h, 1e-4;
 * the dot products of a few terms of size ~1, 1e-5. */
static void test_xb_motion(void **state)
{
    (void)state;
    scene s;
    make_mixed(&s);
    boundary_space bs;
    build(&bs, &s);
    rng r = rng_make(14, 1, 2, 3);
    int tested[SHAPE_KIND_COUNT] = {0};
    const float h = 0.01f;
    for (int i = 0; i < 400; ++i) {
        bsample a;
        boundary_sample_eval(&bs, &s, rng_next_float(&r), rng_next_float(&r), rng_next_float(&r), BDIR_LUNE, &a);
        if (!a.valid) continue;
        const bshape *b = &bs.shapes[a.bshape];
        const shape *sh = &s.shapes[b->shape];
        size_t n = sh->kind == SHAPE_MESH ? 3u * sh->vertex_count : 0u;
        float *tp = calloc(n + 1, sizeof(float)), *gp = calloc(n + 1, sizeof(float));
        assert_true(tp && gp);
        shape_tangent st;
        shape_grad sg;
        memset(&st, 0, sizeof st);
        memset(&sg, 0, sizeof sg);
        float gc[3] = {0.0f, 0.0f, 0.0f}, gr = 0.0f;
        vec3 xp, xm;
        double rhs = 0.0;
        if (sh->kind == SHAPE_MESH) {
            for (size_t k = 0; k < n; ++k) tp[k] = urand(&r);
            st.positions = tp;
            sg.positions = gp;
            const bedge *e = &b->as.mesh.edges[a.as.mesh.edge];
            vec3 ta = v3(tp[3 * e->a], tp[3 * e->a + 1], tp[3 * e->a + 2]);
            vec3 tb = v3(tp[3 * e->b], tp[3 * e->b + 1], tp[3 * e->b + 2]);
            float sa = a.as.mesh.s;
            xp = v3_lerp(v3_fma(P(sh, e->a), ta, h), v3_fma(P(sh, e->b), tb, h), sa);
            xm = v3_lerp(v3_fma(P(sh, e->a), ta, -h), v3_fma(P(sh, e->b), tb, -h), sa);
        } else {
            st.center = v3(urand(&r), urand(&r), urand(&r));
            st.radius = urand(&r);
            sg.center = gc;
            sg.radius = &gr;
            vec3 nrm = v3_normalize(v3_sub(a.xb, sh->center));
            xp = v3_fma(v3_fma(sh->center, st.center, h), nrm, sh->radius + h * st.radius);
            xm = v3_fma(v3_fma(sh->center, st.center, -h), nrm, sh->radius - h * st.radius);
        }
        vec3 v = shape_xb_velocity(sh, b, &a, &st);
        vec3 fd = v3_scale(v3_sub(xp, xm), 0.5f / h);
        assert_true(v3_length(v3_sub(v, fd)) < 1e-4f);
        vec3 g = v3(urand(&r), urand(&r), urand(&r));
        shape_xb_adjoint(sh, b, &a, g, &sg);
        for (size_t k = 0; k < n; ++k) rhs += (double)gp[k] * (double)tp[k];
        rhs += (double)gc[0] * (double)st.center.x + (double)gc[1] * (double)st.center.y +
               (double)gc[2] * (double)st.center.z + (double)gr * (double)st.radius;
        assert_true(fabs((double)v3_dot(g, v) - rhs) < 1e-5);
        ++tested[sh->kind];
        free(tp);
        free(gp);
    }
    assert_true(tested[SHAPE_MESH] > 100 && tested[SHAPE_SPHERE] > 5);
    boundary_space_free(&bs);
    scene_clear(&s);
}

/* The silhouettes of b seen along dir (parallel) into items / w; returns the count. */
static uint32_t parallel_silhouettes(const scene *s, const boundary_space *bs, vec3 dir, sil_item *items, float *w)
{
    uint32_t n = 0;
    for (uint32_t i = 0; i < bs->count; ++i)
        n += shape_silhouettes_parallel(&s->shapes[bs->shapes[i].shape], &bs->shapes[i], i, dir, items + n, w + n);
    return n;
}

/* Seen along a direction (an orthographic camera), the outline's points
 * have d = dir, n_b across d and the edge, and are valid samples of the
 * space with that normal (a sphere's: on its great circle across dir); and
 * the edges are those seen from a point far back along -dir. Seen from a
 * lens disk, the edges drawn include every silhouette edge of every lens
 * point (the primary term through a thin lens is unbiased only then). */
static void test_parallel_and_lens_silhouettes(void **state)
{
    (void)state;
    scene s;
    make_mixed(&s);
    boundary_space bs;
    build(&bs, &s);
    uint32_t cap = 0;
    for (uint32_t i = 0; i < bs.count; ++i) cap += shape_silhouette_cap(&bs.shapes[i]);
    sil_item *items = malloc(sizeof *items * cap), *far = malloc(sizeof *far * cap);
    float *w = malloc(sizeof *w * cap), *wf = malloc(sizeof *wf * cap);
    assert_true(items && far && w && wf);
    rng r = rng_make(16, 1, 2, 3);
    int points = 0, compared = 0;
    for (int c = 0; c < 6; ++c) {
        vec3 dir = square_to_uniform_sphere(v2(rng_next_float(&r), rng_next_float(&r)));
        uint32_t n = parallel_silhouettes(&s, &bs, dir, items, w);
        assert_true(n > 0);
        /* from 100 back, the same edges, but for those that the rays' spread there (objects
         * within 6 of the origin: 0.06 rad) can turn edge-on */
        uint32_t nf = 0;
        for (uint32_t i = 0; i < bs.count; ++i)
            nf += shape_silhouettes(&s.shapes[bs.shapes[i].shape], &bs.shapes[i], i, v3_scale(dir, -100.0f), far + nf,
                                    wf + nf);
        for (uint32_t k = 0; k < n; ++k) {
            assert_true(w[k] > 0.0f);
            const bshape *b = &bs.shapes[items[k].bshape];
            const shape *sh = &s.shapes[b->shape];
            bool found = false;
            for (uint32_t q = 0; q < nf && !found; ++q)
                found = far[q].bshape == items[k].bshape && far[q].item == items[k].item;
            if (b->kind == SHAPE_MESH) {
                const bedge *e = &b->as.mesh.edges[items[k].item];
                bool near_edge_on = e->f1 != UINT32_MAX && fminf(fabsf(v3_dot(dir, e->n0)), fabsf(v3_dot(dir, e->n1))) < 0.07f;
                if (!near_edge_on) {
                    assert_true(found);
                    ++compared;
                }
            }
            bsample a;
            memset(&a, 0, sizeof a);
            a.shape = b->shape;
            a.bshape = items[k].bshape;
            a.kind = b->kind;
            vec3 t;
            float len;
            if (!shape_silhouette_point_parallel(sh, b, items[k].item, dir, 0.05f + 0.9f * rng_next_float(&r), &a, &t,
                                                 &len))
                continue;
            assert_true(len > 0.0f);
            assert_true(v3_length(v3_sub(a.d, dir)) < 1e-6f);
            assert_true(fabsf(v3_dot(a.nb, a.d)) < 1e-5f && fabsf(v3_dot(a.nb, t)) < 1e-5f);
            if (b->kind == SHAPE_SPHERE) {
                assert_true(fabsf(v3_dot(v3_normalize(v3_sub(a.xb, sh->center)), dir)) < 1e-5f);
                assert_true(fabsf(v3_length(v3_sub(a.xb, sh->center)) - sh->radius) < 1e-5f * (1.0f + sh->radius));
                continue;
            }
            const bedge *e = &b->as.mesh.edges[a.as.mesh.edge];
            if (e->f1 != UINT32_MAX && fabsf(v3_dot(a.d, e->n0) * v3_dot(a.d, e->n1)) < 1e-4f) continue;
            float u[3];
            assert_true(boundary_sample_invert(&bs, &s, &a, BDIR_SPHERE, u));
            bsample q;
            boundary_sample_eval(&bs, &s, u[0], u[1], u[2], BDIR_SPHERE, &q);
            assert_true(q.valid);
            assert_int_equal(q.as.mesh.face, a.as.mesh.face);
            assert_true(v3_length(v3_sub(q.nb, a.nb)) < 1e-4f);
            ++points;
        }
    }
    assert_true(points > 10 && compared > 10);
    /* lens disks of radius 0.5 and 2, 12 from the origin (outside the sphere) */
    int lens_checked = 0;
    for (int c = 0; c < 4; ++c) {
        vec3 centre = v3_scale(square_to_uniform_sphere(v2(rng_next_float(&r), rng_next_float(&r))), 12.0f);
        vec3 axis = v3_normalize(v3_neg(centre));
        float a = c % 2 ? 2.0f : 0.5f;
        uint32_t n = 0;
        for (uint32_t i = 0; i < bs.count; ++i)
            n += shape_silhouettes_disk(&s.shapes[bs.shapes[i].shape], &bs.shapes[i], i, centre, axis, a, items + n,
                                        w + n);
        for (uint32_t k = 0; k < n; ++k) assert_true(w[k] > 0.0f);
        frame fr = frame_from_normal(axis);
        for (int j = 0; j < 16; ++j) {
            vec2 dk = square_to_uniform_disk_concentric(v2(rng_next_float(&r), rng_next_float(&r)));
            vec3 y = v3_add(centre, v3_add(v3_scale(fr.s, a * dk.x), v3_scale(fr.t, a * dk.y)));
            uint32_t ny = 0;
            for (uint32_t i = 0; i < bs.count; ++i)
                ny += shape_silhouettes(&s.shapes[bs.shapes[i].shape], &bs.shapes[i], i, y, far + ny, wf + ny);
            for (uint32_t q = 0; q < ny; ++q) {
                bool found = false;
                for (uint32_t k = 0; k < n && !found; ++k)
                    found = far[q].bshape == items[k].bshape && far[q].item == items[k].item;
                assert_true(found);
                ++lens_checked;
            }
        }
    }
    assert_true(lens_checked > 100);
    free(items);
    free(far);
    free(w);
    free(wf);
    boundary_space_free(&bs);
    scene_clear(&s);
}

/* The silhouettes seen from a camera point follow the sample space's rule:
 * every point of them, seen from there, is a valid sample of the space with
 * the same boundary normal and (meshes) the same sensor-side face, and on a
 * sphere it is on the contour (n_b . d = 0). Tolerances: float rounding of
 * unit vectors through a round trip of u (see same_sample). */
static void test_silhouettes_follow_the_space(void **state)
{
    (void)state;
    scene s;
    make_mixed(&s);
    boundary_space bs;
    build(&bs, &s);
    const vec3 cams[3] = {v3(3.0f, 4.0f, 9.0f), v3(-7.0f, 2.0f, 1.0f), v3(2.5f, -6.0f, -3.0f)};
    rng r = rng_make(15, 1, 2, 3);
    int points = 0;
    for (int c = 0; c < 3; ++c) {
        uint32_t cap = 0;
        for (uint32_t i = 0; i < bs.count; ++i) cap += shape_silhouette_cap(&bs.shapes[i]);
        sil_item *items = malloc(sizeof *items * cap);
        float *ang = malloc(sizeof *ang * cap);
        assert_true(items && ang);
        uint32_t n = 0;
        for (uint32_t i = 0; i < bs.count; ++i)
            n += shape_silhouettes(&s.shapes[bs.shapes[i].shape], &bs.shapes[i], i, cams[c], items + n, ang + n);
        assert_true(n > 0);
        for (uint32_t k = 0; k < n; ++k) {
            assert_true(ang[k] > 0.0f && ang[k] < PN_PI);
            const bshape *b = &bs.shapes[items[k].bshape];
            const shape *sh = &s.shapes[b->shape];
            bsample a;
            memset(&a, 0, sizeof a);
            a.shape = b->shape;
            a.bshape = items[k].bshape;
            a.kind = b->kind;
            vec3 t;
            float len;
            if (!shape_silhouette_point(sh, b, items[k].item, cams[c], 0.05f + 0.9f * rng_next_float(&r), &a, &t,
                                        &len))
                continue;
            assert_true(len > 0.0f);
            assert_true(fabsf(v3_dot(a.nb, a.d)) < 1e-5f && fabsf(v3_dot(a.nb, t)) < 1e-5f);
            float u[3];
            assert_true(boundary_sample_invert(&bs, &s, &a, BDIR_SPHERE, u));
            bsample q;
            boundary_sample_eval(&bs, &s, u[0], u[1], u[2], BDIR_SPHERE, &q);
            if (b->kind == SHAPE_SPHERE) {
                assert_true(fabsf(v3_dot(v3_normalize(v3_sub(a.xb, sh->center)), a.d)) < 1e-5f);
                continue;
            }
            /* too close to edge-on to call in float */
            const bedge *e = &b->as.mesh.edges[a.as.mesh.edge];
            if (e->f1 != UINT32_MAX && fabsf(v3_dot(a.d, e->n0) * v3_dot(a.d, e->n1)) < 1e-4f) continue;
            assert_true(q.valid);
            assert_int_equal(q.as.mesh.edge, a.as.mesh.edge);
            assert_int_equal(q.as.mesh.face, a.as.mesh.face);
            assert_true(v3_length(v3_sub(q.nb, a.nb)) < 1e-4f);
            ++points;
        }
        free(items);
        free(ang);
    }
    assert_true(points > 10);
    boundary_space_free(&bs);
    scene_clear(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_candidates),
        cmocka_unit_test(test_nearly_coplanar),
        cmocka_unit_test(test_knife_edges),
        cmocka_unit_test(test_round_trip_u),
        cmocka_unit_test(test_round_trip_sample),
        cmocka_unit_test(test_sample_geometry),
        cmocka_unit_test(test_lune_frequencies),
        cmocka_unit_test(test_sphere_mode_validity),
        cmocka_unit_test(test_sphere_samples),
        cmocka_unit_test(test_degenerate),
        cmocka_unit_test(test_xb_motion),
        cmocka_unit_test(test_silhouettes_follow_the_space),
        cmocka_unit_test(test_parallel_and_lens_silhouettes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
