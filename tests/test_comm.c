/* Renders shared by a process group (pn_comm, penumbra.h), with the group
 * played by threads in one process: each "rank" has its own context and
 * scene, and the allgatherv meets the others at a barrier. The results of 2
 * and 3 ranks against one context alone:
 * - primal images: byte-identical (tiles dealt to ranks, their blocks
 *   merged in tile order as one process does);
 * - forward and backward with every term and each guide: within double
 *   rounding of the rank-ordered sums, which after conversion to float is
 *   at most about 1 in 2^24 of a value; we require sum|a - b| <= 1e-6 *
 *   sum|b|, where a slice of the 32 lost or counted twice moves the result
 *   by about 3 % (and print how many floats differ at all);
 * - a rank that disagrees on the options makes every rank fail, and a
 *   failing collective fails the render. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "penumbra/penumbra.h"

static const char scene_xml[] =
    "<scene version='3.0.0'><default name='guiding' value='none'/><default name='proj' value='false'/>"
    "<integrator type='prb_projective'><integer name='max_depth' value='4'/><integer name='rr_depth' value='2'/>"
    "<string name='guiding' value='$guiding'/><boolean name='guiding_proj' value='$proj'/></integrator>"
    "<sensor type='perspective'><float name='fov' value='30'/>"
    "<transform name='to_world'><lookat origin='0,-1.5,4' target='0,0,0' up='0,1,0'/></transform>"
    "<film type='hdrfilm'><integer name='width' value='40'/><integer name='height' value='36'/>"
    "<rfilter type='gaussian'/></film></sensor>"
    "<shape type='rectangle'><transform name='to_world'><scale value='0.3'/><rotate x='1' angle='180'/>"
    "<translate x='0.6' z='3'/></transform><emitter type='area'><rgb name='radiance' value='20'/></emitter></shape>"
    "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"
    "<transform name='to_world'><scale value='0.3'/><translate x='0.2' z='0.5'/></transform>"
    "<bsdf type='diffuse'/></shape>"
    "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='3'/></transform>"
    "<bsdf type='roughconductor'><float name='alpha' value='0.05'/></bsdf></shape>"
    "<emitter type='constant'><rgb name='radiance' value='0.2'/></emitter></scene>";

#define MAX_RANKS 3

/* The threads' meeting point. */
typedef struct group {
    pthread_barrier_t bar;
    uint32_t size;
    const void *send[MAX_RANKS];
    size_t bytes[MAX_RANKS];
    int fail;                 /* every allgatherv fails (all ranks alike) */
} group;

typedef struct rank_job {
    group *g;
    uint32_t rank;
    const char *guiding, *proj;
    uint32_t spp;             /* of the primal render */
    pn_status st;             /* the first failure */
    float *img, *fwd, *grad;
    size_t n, gn;
} rank_job;

static int thread_allgatherv(void *user, const void *send, size_t bytes, void *recv, const size_t *counts)
{
    rank_job *j = (rank_job *)user;
    group *g = j->g;
    g->send[j->rank] = send;
    g->bytes[j->rank] = bytes;
    pthread_barrier_wait(&g->bar);
    int bad = g->fail;
    size_t at = 0;
    for (uint32_t r = 0; r < g->size; ++r) {
        if (g->bytes[r] != counts[r]) bad = 1;
        else if (!bad && counts[r]) memcpy((char *)recv + at, g->send[r], counts[r]);
        at += counts[r];
    }
    pthread_barrier_wait(&g->bar);
    return bad;
}

/* Primal, forward and backward renders of the scene on one context (g NULL:
 * alone, else as rank j->rank of g). */
static void *render_all(void *arg)
{
    rank_job *j = (rank_job *)arg;
    pn_context *ctx = NULL;
    pn_scene *sc = NULL;
    if ((j->st = pn_context_create(1, &ctx)) != PN_OK) return NULL;
    if (j->g) {
        pn_comm comm = {j->rank, j->g->size, thread_allgatherv, j};
        j->st = pn_context_set_comm(ctx, &comm);
    }
    pn_define defs[2] = {{"guiding", j->guiding}, {"proj", j->proj}};
    if (j->st == PN_OK) j->st = pn_scene_load_string(ctx, scene_xml, PN_TEST_DATA, defs, 2, &sc);
    pn_scene_info info;
    uint32_t idx = 0;
    pn_param_info pi;
    if (j->st == PN_OK) j->st = pn_scene_get_info(sc, &info);
    if (j->st == PN_OK) j->st = pn_scene_param_find(sc, "ball.vertex_positions", &idx);
    if (j->st == PN_OK) j->st = pn_scene_param_info(sc, idx, &pi);
    float *tangent = NULL;
    float **grads = NULL;
    if (j->st == PN_OK) {
        j->n = (size_t)info.width * info.height * 3u;
        j->gn = pi.size;
        j->img = malloc(j->n * sizeof(float));
        j->fwd = malloc(j->n * sizeof(float));
        j->grad = malloc(j->gn * sizeof(float));
        tangent = malloc(pi.size * sizeof(float));
        grads = calloc(pn_scene_param_count(sc), sizeof(float *));
        for (uint32_t i = 0; i < pi.size; ++i) tangent[i] = i % 3 == 0 ? 1.0f : (i % 3 == 1 ? 0.5f : 0.0f);
        grads[idx] = j->grad;
        pn_render_options ro = {j->spp, 7, 1};
        j->st = pn_render(ctx, sc, &ro, j->img);
    }
    pn_derivative_options d;
    memset(&d, 0, sizeof d);
    d.sppc = 2;
    d.sppp = 2;
    d.sppi = 16;
    d.seed = 11;
    d.has_seed = 1;
    if (j->st == PN_OK) j->st = pn_render_forward(ctx, sc, idx, tangent, &d, j->fwd);
    /* the primal image as the adjoint: every pixel carries weight */
    if (j->st == PN_OK) j->st = pn_render_backward(ctx, sc, j->img, &d, grads);
    if (j->st != PN_OK && j->g && !strstr(pn_context_message(ctx), "agree") && !j->g->fail)
        fprintf(stderr, "rank %u: %s\n", j->rank, pn_context_message(ctx));
    free(grads);
    free(tangent);
    pn_scene_destroy(sc);
    pn_context_destroy(ctx);
    return NULL;
}

static void free_job(rank_job *j)
{
    free(j->img);
    free(j->fwd);
    free(j->grad);
}

/* Runs a group of `size` rank threads; job[r] gets rank r's results. */
static void run_group(uint32_t size, const char *guiding, const char *proj, const uint32_t *spp, int fail,
                      rank_job *job)
{
    group g;
    memset(&g, 0, sizeof g);
    g.size = size;
    g.fail = fail;
    pthread_barrier_init(&g.bar, NULL, size);
    pthread_t th[MAX_RANKS];
    for (uint32_t r = 0; r < size; ++r) {
        memset(&job[r], 0, sizeof job[r]);
        job[r].g = &g;
        job[r].rank = r;
        job[r].guiding = guiding;
        job[r].proj = proj;
        job[r].spp = spp[r];
        assert_int_equal(pthread_create(&th[r], NULL, render_all, &job[r]), 0);
    }
    for (uint32_t r = 0; r < size; ++r) pthread_join(th[r], NULL);
    pthread_barrier_destroy(&g.bar);
}

/* sum|a - b| / sum|b| over n floats, and how many differ. */
static double rel_diff(const float *a, const float *b, size_t n, size_t *differ)
{
    double d = 0.0, s = 0.0;
    *differ = 0;
    for (size_t i = 0; i < n; ++i) {
        d += fabs((double)a[i] - (double)b[i]);
        s += fabs((double)b[i]);
        *differ += a[i] != b[i];
    }
    return s > 0.0 ? d / s : (d > 0.0 ? (double)INFINITY : 0.0);
}

static void check_method(const char *guiding, const char *proj)
{
    rank_job base;
    memset(&base, 0, sizeof base);
    base.guiding = guiding;
    base.proj = proj;
    base.spp = 4;
    render_all(&base);
    assert_int_equal(base.st, PN_OK);
    size_t differ;
    /* the derivatives are not zero (a comparison of zeros would pass on nothing) */
    float *zero = calloc(base.n, sizeof(float));
    assert_true(rel_diff(zero, base.fwd, base.n, &differ) > 0.5 && rel_diff(zero, base.grad, base.gn, &differ) > 0.5);
    free(zero);
    for (uint32_t size = 2; size <= MAX_RANKS; ++size) {
        rank_job job[MAX_RANKS];
        uint32_t spp[MAX_RANKS] = {4, 4, 4};
        run_group(size, guiding, proj, spp, 0, job);
        for (uint32_t r = 0; r < size; ++r) {
            assert_int_equal(job[r].st, PN_OK);
            if (memcmp(job[r].img, base.img, base.n * sizeof(float)))
                fail_msg("guiding %s: the primal image of rank %u of %u differs from one process's", guiding, r, size);
            double fr = rel_diff(job[r].fwd, base.fwd, base.n, &differ);
            if (r == 0) printf("guiding %s, %u ranks: forward rel %.3g (%zu of %zu floats differ)", guiding, size, fr, differ, base.n);
            assert_true(fr <= 1e-6);
            double gr = rel_diff(job[r].grad, base.grad, base.gn, &differ);
            if (r == 0) printf(", backward rel %.3g (%zu of %zu differ)\n", gr, differ, base.gn);
            assert_true(gr <= 1e-6);
            /* every rank holds the same result */
            assert_memory_equal(job[r].fwd, job[0].fwd, base.n * sizeof(float));
            assert_memory_equal(job[r].grad, job[0].grad, base.gn * sizeof(float));
        }
        for (uint32_t r = 0; r < size; ++r) free_job(&job[r]);
    }
    free_job(&base);
}

static void unguided(void **state)
{
    (void)state;
    check_method("none", "false");
}

static void projective_grid(void **state)
{
    (void)state;
    check_method("grid", "true");
}

static void octree(void **state)
{
    (void)state;
    check_method("octree", "true");
}

/* Ranks that disagree (another spp on rank 1) all fail, with the message;
 * a failing collective fails the render on every rank. */
static void disagreement_and_failure(void **state)
{
    (void)state;
    rank_job job[MAX_RANKS];
    uint32_t spp[MAX_RANKS] = {4, 5, 4};
    run_group(3, "none", "false", spp, 0, job);
    for (uint32_t r = 0; r < 3; ++r) {
        assert_int_equal(job[r].st, PN_ERROR_INVALID_ARGUMENT);
        free_job(&job[r]);
    }
    uint32_t same[MAX_RANKS] = {4, 4, 4};
    run_group(2, "none", "false", same, 1, job);
    for (uint32_t r = 0; r < 2; ++r) {
        assert_int_equal(job[r].st, PN_ERROR_IO);
        free_job(&job[r]);
    }
}

static void bad_arguments(void **state)
{
    (void)state;
    pn_context *ctx = NULL;
    assert_int_equal(pn_context_create(1, &ctx), PN_OK);
    pn_comm c = {2, 2, thread_allgatherv, NULL};
    assert_int_equal(pn_context_set_comm(ctx, &c), PN_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(pn_context_message(ctx), "rank 2 of 2"));
    c.rank = 0;
    c.size = 0;
    assert_int_equal(pn_context_set_comm(ctx, &c), PN_ERROR_INVALID_ARGUMENT);
    c.size = 2;
    c.allgatherv = NULL;
    assert_int_equal(pn_context_set_comm(ctx, &c), PN_ERROR_INVALID_ARGUMENT);
    assert_int_equal(pn_context_set_comm(ctx, NULL), PN_OK);
    assert_int_equal(pn_context_set_comm(NULL, NULL), PN_ERROR_INVALID_ARGUMENT);
    pn_context_destroy(ctx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(unguided),
        cmocka_unit_test(projective_grid),
        cmocka_unit_test(octree),
        cmocka_unit_test(disagreement_and_failure),
        cmocka_unit_test(bad_arguments),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
