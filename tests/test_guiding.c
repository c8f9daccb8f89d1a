/* Guiding and projection: a guiding grid's, an octree's and their
 * mixture's densities integrate to one and match their sampling
 * (chi-square), the octree's mass floor raises leaves around support its
 * uniform samples missed, the uniform mixture keeps every cell reachable,
 * and projections from random seeds land on silhouettes as seen from the
 * seed's origin (n_b . d = 0, edge validity) on spheres and meshes of
 * varied smoothness. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "api/pn_scene.h"
#include "chi2.h"

#include "math/rng.h"
#include "math/warp.h"
#include "render/guiding.h"
#include "render/projection.h"

#include "context_fixture.h"

/* A bump around (0.3, 0.6, 0.5) and a small constant floor in one corner. */
static float bump(void *user, const float u[3], uint64_t key, int worker)
{
    (void)user;
    (void)key;
    (void)worker;
    float dx = u[0] - 0.3f, dy = u[1] - 0.6f, dz = u[2] - 0.5f;
    float v = expf(-(dx * dx + dy * dy + dz * dz) / 0.02f);
    if (u[0] > 0.9f && u[1] < 0.1f) v += 0.5f;
    return v;
}


/* Pearson's chi-square of observed counts against expected ones (pooled,
 * see chi2.h); prints it and returns its p-value. */
static double chi2_pvalue(const char *name, const uint32_t *obs, const double *expect, uint32_t n)
{
    double *o = malloc(sizeof(double) * n);
    for (uint32_t c = 0; c < n; ++c) o[c] = obs[c];
    int dof;
    double chi2 = chi2_pooled(o, expect, n, &dof);
    free(o);
    double p = gamma_q(0.5 * dof, 0.5 * chi2);
    fprintf(stderr, "  %s chi2 %.1f dof %d p %.3f\n", name, chi2, dof, p);
    return p;
}

static void grid_density(void **state)
{
    (void)state;
    guide_grid g;
    assert_int_equal(guide_grid_build(ctx_, &g, 20, 10, 10, 2, 0.05f, 7, bump, NULL), PN_OK);
    assert_false(g.empty);
    /* the density integrates to one: sum over cells of q * cell volume */
    double integral = 0.0;
    for (uint32_t i = 0; i < 20; ++i)
        for (uint32_t j = 0; j < 10; ++j)
            for (uint32_t k = 0; k < 10; ++k) {
                float u[3] = {((float)i + 0.5f) / 20.0f, ((float)j + 0.5f) / 10.0f, ((float)k + 0.5f) / 10.0f};
                double q = (double)guide_grid_pdf(&g, u);
                assert_true(q >= 0.05 * 0.999); /* the uniform part: nothing unreachable */
                integral += q / 2000.0;
            }
    assert_true(fabs(integral - 1.0) < 1e-4);
    /* sampling matches the density: chi-square over the 2000 cells from
     * 4e5 samples (expected counts from q; cells below 5 pooled), and every
     * sample reports q at its own point */
    enum { N = 400000 };
    static uint32_t hist[2000];
    memset(hist, 0, sizeof hist);
    rng r = rng_make(11, 0, 0, 0);
    for (int s = 0; s < N; ++s) {
        float u[3];
        float q = guide_grid_sample(&g, rng_next_float(&r), rng_next_float(&r), rng_next_float(&r), u);
        assert_true(fabsf(q - guide_grid_pdf(&g, u)) <= 1e-5f * q);
        uint32_t i = (uint32_t)(u[0] * 20.0f), j = (uint32_t)(u[1] * 10.0f), k = (uint32_t)(u[2] * 10.0f);
        hist[(i * 10 + j) * 10 + k]++;
    }
    static double e[2000];
    for (uint32_t c = 0; c < 2000; ++c) {
        uint32_t i = c / 100, j = (c / 10) % 10, k = c % 10;
        float u[3] = {((float)i + 0.5f) / 20.0f, ((float)j + 0.5f) / 10.0f, ((float)k + 0.5f) / 10.0f};
        e[c] = (double)guide_grid_pdf(&g, u) / 2000.0 * N;
    }
    double p = chi2_pvalue("grid", hist, e, 2000);
    assert_true(p > 1e-4);
    guide_grid_free(&g);
}

/* Checks an octree's density: it integrates to one (a Monte Carlo mean of
 * q over uniform u, within 4 standard errors), is at least its uniform
 * mixture `mix` everywhere, every sample reports q at its own point, and
 * sampling matches it (chi-square over leaves, the expected count of a
 * leaf N q(leaf) V_leaf: the density is constant over a leaf). */
static void check_octree(const char *name, const guide_octree *o, float mix, rng *r)
{
    double mean = 0.0, m2 = 0.0;
    enum { M = 200000 };
    for (int i = 0; i < M; ++i) {
        float u[3] = {rng_next_float(r), rng_next_float(r), rng_next_float(r)};
        double q = (double)guide_octree_pdf(o, u);
        assert_true(q >= (double)mix * 0.999);
        mean += q / M;
        m2 += q * q / M;
    }
    double se = sqrt((m2 - mean * mean) / M);
    fprintf(stderr, "  %s: %u leaves, integral %.4f +- %.4f\n", name, o->leaf_count, mean, se);
    assert_true(fabs(mean - 1.0) < 4.0 * se + 1e-3);
    uint32_t *hist = calloc(o->leaf_count, sizeof(uint32_t));
    enum { N = 400000 };
    for (int i = 0; i < N; ++i) {
        float u[3];
        float q = guide_octree_sample(o, rng_next_float(r), rng_next_float(r), rng_next_float(r), u);
        assert_true(fabsf(q - guide_octree_pdf(o, u)) <= 1e-5f * q);
        /* find the leaf by its bounds */
        for (uint32_t l = 0; l < o->leaf_count; ++l) {
            const oct_node *n = &o->nodes[o->leaf_node[l]];
            if (u[0] >= n->lo[0] && u[0] < n->hi[0] && u[1] >= n->lo[1] && u[1] < n->hi[1] && u[2] >= n->lo[2] &&
                u[2] < n->hi[2]) {
                hist[l]++;
                break;
            }
        }
    }
    double *e = malloc(sizeof(double) * o->leaf_count);
    for (uint32_t l = 0; l < o->leaf_count; ++l) {
        const oct_node *n = &o->nodes[o->leaf_node[l]];
        double vol = (double)(n->hi[0] - n->lo[0]) * (double)(n->hi[1] - n->lo[1]) * (double)(n->hi[2] - n->lo[2]);
        float c[3] = {0.5f * (n->lo[0] + n->hi[0]), 0.5f * (n->lo[1] + n->hi[1]), 0.5f * (n->lo[2] + n->hi[2])};
        e[l] = N * (double)guide_octree_pdf(o, c) * vol;
    }
    double p = chi2_pvalue(name, hist, e, o->leaf_count);
    free(e);
    free(hist);
    assert_true(p > 1e-4);
}

/* The octree built around clustered points (half near the bump, half
 * uniform): a density that its sampling matches (check_octree). */
static void octree_density(void **state)
{
    (void)state;
    enum { NP = 3000 };
    static float pts[3 * NP];
    rng r = rng_make(21, 0, 0, 0);
    for (int i = 0; i < NP; ++i) {
        /* half near the bump, half uniform */
        for (int k = 0; k < 3; ++k) {
            float c = k == 0 ? 0.3f : (k == 1 ? 0.6f : 0.5f);
            pts[3 * i + k] = i % 2 ? rng_next_float(&r) : clampf(c + 0.1f * (rng_next_float(&r) - 0.5f), 0.0f, 0.999f);
        }
    }
    guide_octree o;
    bool truncated = false;
    assert_int_equal(guide_octree_build(ctx_, &o, pts, NP, NULL, 0, 10, 1, 6, 20000, 16, 0.05f, 3, bump, NULL, &truncated), PN_OK);
    assert_false(o.empty);
    check_octree("octree", &o, 0.05f, &r);
    guide_octree_free(&o);
}

/* The bump plus a thin sheet |u.y - 0.9| < 1e-4 of value 50, which a
 * leaf's few uniform samples almost never hit. */
static float bump_sheet(void *user, const float u[3], uint64_t key, int worker)
{
    float v = bump(user, u, key, worker);
    if (fabsf(u[1] - 0.9f) < 1e-4f) v += 50.0f;
    return v;
}

/* The octree's mass floor: projected samples on a thin sheet that the
 * leaves' uniform samples miss give their leaves mass, their mean value
 * times the volume over leaf_spp + 1 (without them those leaves have only
 * the bump's faint tail); the density still integrates to one and matches
 * its sampling. */
static void octree_mass_floor(void **state)
{
    (void)state;
    enum { NP = 2000, NS = 40 };
    static float pts[3 * NP], samples[4 * (NP + NS)];
    rng r = rng_make(23, 0, 0, 0);
    for (int i = 0; i < NP; ++i) {
        for (int k = 0; k < 3; ++k) {
            float c = k == 0 ? 0.3f : (k == 1 ? 0.6f : 0.5f);
            pts[3 * i + k] = clampf(c + 0.2f * (rng_next_float(&r) - 0.5f), 0.0f, 0.999f);
            samples[4 * i + k] = pts[3 * i + k];
        }
        samples[4 * i + 3] = bump_sheet(NULL, pts + 3 * i, 0, 0);
    }
    float sheet[NS][3];
    for (int i = 0; i < NS; ++i) {
        float *sm = samples + 4 * (NP + i);
        sm[0] = sheet[i][0] = 0.05f + 0.9f * rng_next_float(&r);
        sm[1] = sheet[i][1] = 0.9f;
        sm[2] = sheet[i][2] = rng_next_float(&r);
        sm[3] = bump_sheet(NULL, sm, 0, 0);
        assert_true(sm[3] >= 50.0f);
    }
    const float mix = 0.05f;
    guide_octree plain, floored;
    bool truncated = false;
    assert_int_equal(guide_octree_build(ctx_, &plain, pts, NP, NULL, 0, 10, 1, 6, 20000, 16, mix, 3, bump_sheet, NULL,
                                        &truncated),
                     PN_OK);
    assert_int_equal(guide_octree_build(ctx_, &floored, pts, NP, samples, NP + NS, 10, 1, 6, 20000, 16, mix, 3,
                                        bump_sheet, NULL, &truncated),
                     PN_OK);
    /* on the sheet, the bump's tail alone (exp(-4.5) of its peak) without
     * the floor; with it, the sheet's value 50 over 17 times the volume of
     * each leaf the sheet crosses: those leaves then hold most of the mass,
     * so the sheet's density rises several-fold on average and nowhere
     * falls */
    double lo = INFINITY, sum_p = 0.0, sum_f = 0.0;
    for (int i = 0; i < NS; ++i) {
        float qp = guide_octree_pdf(&plain, sheet[i]), qf = guide_octree_pdf(&floored, sheet[i]);
        lo = fmin(lo, (double)qf / (double)qp);
        sum_p += (double)qp / NS;
        sum_f += (double)qf / NS;
    }
    fprintf(stderr, "  octree floor: density on the sheet %.3g without the floor, %.3g with it (least ratio %.3g)\n",
            sum_p, sum_f, lo);
    assert_true(lo > 1.0);
    assert_true(sum_f > 3.0 * sum_p);
    /* still a density, sampled as it says */
    check_octree("octree floor", &floored, mix, &r);
    guide_octree_free(&plain);
    guide_octree_free(&floored);
}

/* The octree mixed with a grid (the octree's default guide): the mixture
 * integrates to one, every sample reports q at its own point, and sampling
 * matches the density: chi-square over the grid's 2000 cells, the expected
 * count of a cell being N (share P_grid(cell) + (1 - share) sum over
 * leaves of q_octree(leaf) |leaf and cell|), both densities constant over
 * their own boxes. */
static void mixture_density(void **state)
{
    (void)state;
    enum { NP = 3000 };
    static float pts[3 * NP];
    rng r = rng_make(23, 0, 0, 0);
    for (int i = 0; i < 3 * NP; ++i) pts[i] = clampf(0.4f + 0.2f * (rng_next_float(&r) - 0.5f), 0.0f, 0.999f);
    guide_octree o;
    guide_grid g;
    bool truncated = false;
    assert_int_equal(guide_octree_build(ctx_, &o, pts, NP, NULL, 0, 10, 1, 6, 20000, 16, 0.05f, 3, bump, NULL, &truncated), PN_OK);
    assert_int_equal(guide_grid_build(ctx_, &g, 20, 10, 10, 2, 0.0f, 7, bump, NULL), PN_OK);
    guide_mixture m = {&o, &g, 0.3f};
    double mean = 0.0, m2 = 0.0;
    enum { M = 200000 };
    for (int i = 0; i < M; ++i) {
        float u[3] = {rng_next_float(&r), rng_next_float(&r), rng_next_float(&r)};
        double q = (double)guide_mixture_pdf(&m, u);
        mean += q / M;
        m2 += q * q / M;
    }
    double se = sqrt((m2 - mean * mean) / M);
    fprintf(stderr, "  mixture: integral %.4f +- %.4f\n", mean, se);
    assert_true(fabs(mean - 1.0) < 4.0 * se + 1e-3);
    enum { N = 400000 };
    static uint32_t hist[2000];
    memset(hist, 0, sizeof hist);
    for (int i = 0; i < N; ++i) {
        float u[3];
        float q = guide_mixture_sample(&m, rng_next_float(&r), rng_next_float(&r), rng_next_float(&r),
                                       rng_next_float(&r), u);
        assert_true(fabsf(q - guide_mixture_pdf(&m, u)) <= 1e-5f * q);
        uint32_t a = (uint32_t)(u[0] * 20.0f), b = (uint32_t)(u[1] * 10.0f), c = (uint32_t)(u[2] * 10.0f);
        hist[(a * 10 + b) * 10 + c]++;
    }
    static double e[2000];
    for (uint32_t c = 0; c < 2000; ++c) {
        float u[3] = {((float)(c / 100) + 0.5f) / 20.0f, ((float)((c / 10) % 10) + 0.5f) / 10.0f,
                      ((float)(c % 10) + 0.5f) / 10.0f};
        e[c] = N * 0.3 * (double)guide_grid_pdf(&g, u) / 2000.0;
    }
    for (uint32_t l = 0; l < o.leaf_count; ++l) {
        const oct_node *n = &o.nodes[o.leaf_node[l]];
        float ctr[3] = {0.5f * (n->lo[0] + n->hi[0]), 0.5f * (n->lo[1] + n->hi[1]), 0.5f * (n->lo[2] + n->hi[2])};
        double ql = (double)guide_octree_pdf(&o, ctr);
        static const double size[3] = {1.0 / 20.0, 1.0 / 10.0, 1.0 / 10.0};
        int lo[3], hi[3];
        for (int k = 0; k < 3; ++k) {
            lo[k] = (int)floor((double)n->lo[k] / size[k]);
            hi[k] = (int)ceil((double)n->hi[k] / size[k]);
        }
        for (int a = lo[0]; a < hi[0]; ++a)
            for (int b = lo[1]; b < hi[1]; ++b)
                for (int c = lo[2]; c < hi[2]; ++c) {
                    int cell[3] = {a, b, c};
                    double ov = 1.0;
                    for (int k = 0; k < 3; ++k)
                        ov *= fmax(0.0, fmin((double)n->hi[k], (cell[k] + 1) * size[k]) - fmax((double)n->lo[k], cell[k] * size[k]));
                    e[(a * 10 + b) * 10 + c] += N * 0.7 * ql * ov;
                }
    }
    double p = chi2_pvalue("mixture", hist, e, 2000);
    assert_true(p > 1e-4);
    guide_grid_free(&g);
    guide_octree_free(&o);
}

/* A leaf budget too small for the points: the tree comes out uniformly
 * coarser. Points spread evenly over all slabs must refine every slab to
 * the same depth (give or take the last, partial level), and the budget
 * holds; refining slab by slab would leave the last slabs unsplit. */
static void octree_truncates_evenly(void **state)
{
    (void)state;
    enum { NP = 20000, SLABS = 10 };
    static float pts[3 * NP];
    rng r = rng_make(22, 0, 0, 0);
    for (int i = 0; i < 3 * NP; ++i) pts[i] = rng_next_float(&r);
    guide_octree o;
    bool truncated = false;
    const uint32_t budget = 3000;
    assert_int_equal(guide_octree_build(ctx_, &o, pts, NP, NULL, 0, SLABS, 1, 8, budget, 4, 0.05f, 3, bump, NULL, &truncated), PN_OK);
    assert_true(truncated);
    assert_true(o.leaf_count <= budget);
    /* per slab, the shallowest and deepest leaf (volume ratio 8 per level) */
    for (uint32_t sl = 0; sl < SLABS; ++sl) {
        double vmin = 1.0, vmax = 0.0;
        for (uint32_t l = 0; l < o.leaf_count; ++l) {
            const oct_node *n = &o.nodes[o.leaf_node[l]];
            if ((uint32_t)(0.5f * (n->lo[0] + n->hi[0]) * SLABS) != sl) continue;
            double v = (double)(n->hi[0] - n->lo[0]) * (double)(n->hi[1] - n->lo[1]) * (double)(n->hi[2] - n->lo[2]);
            vmin = fmin(vmin, v);
            vmax = fmax(vmax, v);
        }
        /* 3000 leaves over 10 slabs: every slab reaches depth 2 (64 leaves) */
        assert_true(vmax <= 1.0 / SLABS / 64.0 * 1.0001);
        assert_true(vmax / vmin <= 8.0 * 1.0001);
    }
    guide_octree_free(&o);
}

static struct pn_scene *load(const char *xml)
{
    pn_scene *sc = NULL;
    pn_status st = pn_scene_load_string(ctx_, xml, PN_TEST_DATA, NULL, 0, &sc);
    if (st != PN_OK) fprintf(stderr, "%s\n", pn_context_message(ctx_));
    assert_int_equal(st, PN_OK);
    return sc;
}

/* Projects seeds from random origins toward random points of the shape
 * and checks that every successful projection is a valid boundary sample
 * on a silhouette as seen from the origin; returns the success rate. */
static double check_projections(struct pn_scene *sc, int32_t target_shape, float radius, int n)
{
    boundary_space bs;
    errbuf err;
    assert_int_equal(boundary_space_build(&bs, &sc->s, &err), PN_OK);
    projector pj;
    assert_int_equal(projector_build(&pj, &bs, &sc->s, &err), PN_OK);
    rng r = rng_make(5, 0, 0, 0);
    int ok = 0, tried = 0;
    for (int k = 0; k < n; ++k) {
        vec3 xa = v3_scale(square_to_uniform_sphere(v2(rng_next_float(&r), rng_next_float(&r))), 3.0f * radius);
        vec3 target = v3_scale(square_to_uniform_sphere(v2(rng_next_float(&r), rng_next_float(&r))), 0.5f * radius);
        vec3 w = v3_normalize(v3_sub(target, xa));
        ray_hit rh;
        if (!accel_intersect(sc->cs.accel, xa, w, 0.0f, INFINITY, &rh) || rh.shape != target_shape) continue;
        surface_hit h;
        shape_fill_hit(&sc->s.shapes[rh.shape], rh.shape, xa, w, rh.t, rh.prim, rh.bary, &h);
        ++tried;
        bsample b;
        float u[3];
        if (!project_seed(&pj, xa, w, &h, &r, &b, u)) continue;
        ++ok;
        assert_true(b.valid && b.pdf > 0.0f && b.shape == target_shape);
        /* d runs from the origin through x_b */
        vec3 dd = v3_normalize(v3_sub(b.xb, xa));
        assert_true(v3_dot(dd, b.d) > 1.0f - 1e-4f);
        assert_true(fabsf(v3_dot(b.nb, b.d)) < 1e-4f);
        const shape *sh = &sc->s.shapes[target_shape];
        if (sh->kind == SHAPE_SPHERE) {
            /* on the contour: the normal is perpendicular to the view ray */
            vec3 nrm = v3_normalize(v3_sub(b.xb, sh->center));
            assert_true(fabsf(v3_dot(nrm, dd)) < 1e-3f);
        } else {
            const bedge *e = &bs.shapes[b.bshape].as.mesh.edges[b.as.mesh.edge];
            if (e->f1 != UINT32_MAX) assert_true(v3_dot(e->n0, dd) * v3_dot(e->n1, dd) < 0.0f);
        }
    }
    projector_free(&pj);
    boundary_space_free(&bs);
    assert_true(tried > n / 4);
    return (double)ok / (double)tried;
}

static void projections_land_on_silhouettes(void **state)
{
    (void)state;
    struct pn_scene *sc = load("<scene version='3.0.0'><shape type='sphere'><float name='radius' value='0.7'/></shape></scene>");
    double rate = check_projections(sc, 0, 0.7f, 2000);
    fprintf(stderr, "  sphere: %.3f of seeds projected\n", rate);
    assert_true(rate > 0.99);
    pn_scene_destroy(sc);
    /* a smooth mesh (fine tessellation), a coarse one and a flat-faced cube */
    sc = load("<scene version='3.0.0'><shape type='obj'><string name='filename' value='boundary/icosphere.obj'/></shape></scene>");
    rate = check_projections(sc, 0, 1.0f, 2000);
    fprintf(stderr, "  icosphere: %.3f of seeds projected\n", rate);
    assert_true(rate > 0.9);
    pn_scene_destroy(sc);
    sc = load("<scene version='3.0.0'><shape type='cube'/></scene>");
    rate = check_projections(sc, 0, 1.0f, 2000);
    fprintf(stderr, "  cube: %.3f of seeds projected\n", rate);
    assert_true(rate > 0.9);
    pn_scene_destroy(sc);
    sc = load("<scene version='3.0.0'><shape type='obj'><string name='filename' value='derivative/icosphere_uv.obj'/>"
              "<transform name='to_world'><scale x='1' y='0.4' z='0.8'/><rotate x='1' angle='30'/></transform></shape></scene>");
    rate = check_projections(sc, 0, 1.0f, 2000);
    fprintf(stderr, "  squashed icosphere: %.3f of seeds projected\n", rate);
    assert_true(rate > 0.9);
    pn_scene_destroy(sc);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(grid_density),
        cmocka_unit_test(octree_density),
        cmocka_unit_test(octree_truncates_evenly),
        cmocka_unit_test(octree_mass_floor),
        cmocka_unit_test(mixture_density),
        cmocka_unit_test(projections_land_on_silhouettes),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
