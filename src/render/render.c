#define _POSIX_C_SOURCE 200809L
/* The primal and forward passes over film tiles, and the reverse pass of
 * the continuous term. Primal/forward: each tile owns a block of
 * accumulators that also covers the filter's border; blocks are merged
 * into the image in tile order after every tile is done. Reverse: tiles are
 * cut into slices (render/pass.h) whose gradient buffers are added to the
 * totals in slice order. With per-sample random streams keyed by (seed,
 * pixel, sample) both are independent of the thread count. */
#include "render/render.h"

#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/clock.h"
#include "core/comm.h"
#include "core/parallel.h"
#include "render/derivative.h"
#include "render/gradient.h"
#include "render/pass.h"

typedef struct pass {
    pass_mode mode;
    const fwd_spec *fwd;       /* PASS_FORWARD */
    const render_view *v;
    pass_film film;
    uint32_t spp;
    uint64_t seed;
    film_block *blocks;
    path_counters *counters; /* per worker */
    uint64_t *nonfinite;     /* per worker */
    uint64_t *samples;       /* per worker */
    uint32_t tile_first, tile_step; /* the tiles this process renders: first, first + step, ... */
} pass;

/* The derivative passes use the path tracer for every integrator kind; the
 * one-bounce kinds (direct, direct_projective) as path tracing with
 * max_depth 2, which has the same expectation. */
static int derivative_max_depth(const integrator *it)
{
    switch (it->kind) {
    case INTEGRATOR_DIRECT:
    case INTEGRATOR_DIRECT_PROJECTIVE:
        return it->max_depth >= 0 && it->max_depth < 2 ? it->max_depth : 2;
    case INTEGRATOR_PATH:
    case INTEGRATOR_PRB_PROJECTIVE:
    case INTEGRATOR_KIND_COUNT:
        break;
    }
    return it->max_depth;
}

static vec3 radiance(const pass *p, vec3 o, vec3 d, float tmin, float tmax, rng *r, path_counters *c)
{
    if (p->mode == PASS_FORWARD)
        return path_li_forward(p->v, p->fwd, derivative_max_depth(&p->v->s->integrator), o, d, tmin, tmax, r, c);
    switch (p->v->s->integrator.kind) {
    case INTEGRATOR_DIRECT:
    case INTEGRATOR_DIRECT_PROJECTIVE:
        return direct_li(p->v, o, d, tmin, tmax, r, c);
    case INTEGRATOR_PATH:
    case INTEGRATOR_PRB_PROJECTIVE:
        return path_li(p->v, o, d, tmin, tmax, r, c);
    case INTEGRATOR_KIND_COUNT: break;
    }
    return v3s(0.0f);
}

static void render_tile(void *user, uint32_t item, int worker)
{
    pass *p = (pass *)user;
    const pass_film *fm = &p->film;
    uint32_t t = p->tile_first + item * p->tile_step;
    film_block *b = &p->blocks[t];
    int x0, y0, x1, y1;
    pass_film_tile(fm, t, &x0, &y0, &x1, &y1);
    /* Counters live on the stack during the tile and are added to the
     * worker's slot once: per-ray writes to a shared array would bounce a
     * cache line between cores on every ray. */
    path_counters c = {0};
    uint64_t samples = 0, nonfinite = 0;
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            for (uint32_t s = 0; s < p->spp; ++s) {
                float fx, fy, tmin, tmax;
                vec3 o, d;
                rng r = pass_camera_sample(fm, p->seed, x, y, s, &fx, &fy, &o, &d, &tmin, &tmax);
                vec3 L = radiance(p, o, d, tmin, tmax, &r, &c);
                ++samples;
                if (!v3_is_finite(L)) {
                    ++nonfinite;
                    continue;
                }
                film_block_splat(b, &fm->filt, fx, fy, L);
            }
        }
    p->counters[worker].rays += c.rays;
    p->samples[worker] += samples;
    p->nonfinite[worker] += nonfinite;
}

/* Merges the tile blocks in tile order (a fixed summation order) and
 * normalises by the filter weights into rgb. */
static bool merge_blocks(const pass *p, float *rgb)
{
    const pass_film *fm = &p->film;
    size_t npix = (size_t)fm->W * fm->H;
    double *acc = mem_calloc(npix * 4u, sizeof(double));
    if (!acc) return false;
    for (uint32_t i = 0; i < pass_film_tile_count(fm); ++i) {
        const film_block *b = &p->blocks[i];
        for (int y = 0; y < b->h; ++y) {
            int iy = b->y0 + y;
            if (iy < 0 || iy >= (int)fm->H) continue;
            for (int x = 0; x < b->w; ++x) {
                int ix = b->x0 + x;
                if (ix < 0 || ix >= (int)fm->W) continue;
                const float *src = b->data + 4 * ((size_t)y * (size_t)b->w + (size_t)x);
                double *dst = acc + 4 * ((size_t)iy * fm->W + (size_t)ix);
                for (int k = 0; k < 4; ++k) dst[k] += (double)src[k];
            }
        }
    }
    for (size_t i = 0; i < npix; ++i) {
        double w = acc[4 * i + 3];
        for (int k = 0; k < 3; ++k) rgb[3 * i + (size_t)k] = w > 0.0 ? (float)(acc[4 * i + (size_t)k] / w) : 0.0f;
    }
    mem_free(acc);
    return true;
}

static pn_status alloc_blocks(struct pn_context *ctx, pass *p)
{
    const pass_film *fm = &p->film;
    uint32_t ntiles = pass_film_tile_count(fm);
    p->blocks = mem_calloc(ntiles, sizeof(film_block));
    if (!p->blocks) return pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory allocating the film");
    for (uint32_t i = 0; i < ntiles; ++i) {
        film_block *b = &p->blocks[i];
        int x1, y1;
        pass_film_tile(fm, i, &b->x0, &b->y0, &x1, &y1);
        b->x0 -= fm->border;
        b->y0 -= fm->border;
        b->w = PN_TILE + 2 * fm->border;
        b->h = PN_TILE + 2 * fm->border;
        b->data = mem_calloc((size_t)b->w * (size_t)b->h * 4u, sizeof(float));
        if (!b->data) return pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory allocating film tiles");
    }
    return PN_OK;
}

/* With a process group: every rank renders tiles rank, rank + size, ...;
 * the blocks (all of one size) are gathered so that every rank holds all of
 * them, and merge_blocks then sums them in tile order exactly as one process
 * does: the image is bit-identical whatever the group's size. */
static pn_status gather_blocks(struct pn_context *ctx, pass *p)
{
    uint32_t size = comm_size(ctx), ntiles = pass_film_tile_count(&p->film);
    if (size == 1) return PN_OK;
    size_t floats = (size_t)p->blocks[0].w * (size_t)p->blocks[0].h * 4u, bytes = floats * sizeof(float);
    uint64_t mine = comm_owned_count(ctx, ntiles, comm_rank(ctx));
    float *send = mem_malloc(bytes * (size_t)(mine ? mine : 1u));
    float *recv = mem_malloc(bytes * ntiles);
    size_t *counts = mem_malloc(sizeof(size_t) * size);
    pn_status st = send && recv && counts ? PN_OK : pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory gathering the film");
    if (st == PN_OK) {
        for (uint64_t k = 0; k < mine; ++k)
            memcpy(send + k * floats, p->blocks[comm_rank(ctx) + k * size].data, bytes);
        for (uint32_t r = 0; r < size; ++r) counts[r] = (size_t)comm_owned_count(ctx, ntiles, r) * bytes;
        st = comm_allgatherv(ctx, send, (size_t)mine * bytes, recv, counts);
    }
    /* rank r's k-th block is tile r + k * size */
    const float *at = recv;
    for (uint32_t r = 0; st == PN_OK && r < size; ++r)
        for (uint64_t k = 0; k < comm_owned_count(ctx, ntiles, r); ++k, at += floats)
            memcpy(p->blocks[r + k * size].data, at, bytes);
    mem_free(send);
    mem_free(recv);
    mem_free(counts);
    return st;
}

static pn_status run_pass(struct pn_context *ctx, const render_view *v, pass_mode mode, const fwd_spec *fwd,
                          uint32_t spp, uint64_t seed, float *rgb)
{
    double t0 = clock_seconds();
    pass p;
    memset(&p, 0, sizeof p);
    p.mode = mode;
    p.fwd = fwd;
    p.v = v;
    pass_film_init(&p.film, &v->s->sensor);
    p.spp = spp;
    p.seed = seed;
    uint32_t ntiles = pass_film_tile_count(&p.film);
    int nw = ctx->threads > 0 ? ctx->threads : 1;
    p.counters = mem_calloc((size_t)nw, sizeof(path_counters));
    p.nonfinite = mem_calloc((size_t)nw, sizeof(uint64_t));
    p.samples = mem_calloc((size_t)nw, sizeof(uint64_t));
    pn_status st = PN_OK;
    if (!p.counters || !p.nonfinite || !p.samples)
        st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory allocating the film");
    if (st == PN_OK) st = alloc_blocks(ctx, &p);
    p.tile_first = comm_rank(ctx);
    p.tile_step = comm_size(ctx);
    if (st == PN_OK)
        st = parallel_run(ctx, pass_mode_names[mode], (uint32_t)comm_owned_count(ctx, ntiles, comm_rank(ctx)), render_tile, &p);
    if (st == PN_OK) st = gather_blocks(ctx, &p);
    if (st == PN_OK && !merge_blocks(&p, rgb))
        st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory merging the film");
    if (st == PN_OK) {
        memset(&ctx->stats, 0, sizeof ctx->stats);
        for (int w = 0; w < nw; ++w) {
            ctx->stats.rays += p.counters[w].rays;
            ctx->stats.nonfinite += p.nonfinite[w];
            ctx->stats.samples += p.samples[w];
        }
        ctx->stats.seconds = clock_seconds() - t0;
    }
    if (p.blocks)
        for (uint32_t i = 0; i < ntiles; ++i) mem_free(p.blocks[i].data);
    mem_free(p.blocks);
    mem_free(p.counters);
    mem_free(p.nonfinite);
    mem_free(p.samples);
    return st;
}

pn_status render_primal(struct pn_context *ctx, const render_view *v, uint32_t spp, uint64_t seed, float *rgb)
{
    return run_pass(ctx, v, PASS_PRIMAL, NULL, spp, seed, rgb);
}

pn_status render_forward(struct pn_context *ctx, const render_view *v, const fwd_spec *fwd, uint32_t spp,
                         uint64_t seed, float *rgb)
{
    return run_pass(ctx, v, PASS_FORWARD, fwd, spp, seed, rgb);
}

/* ---- reverse mode ---------------------------------------------------- */

typedef struct bwd_job {
    pass p;
    const param_index *ix;
    const struct outline_set *ol; /* emitter outlines the paths sample, or NULL */
    const float *adjoint;      /* width * height * 3 */
    const double *wsum;        /* film weight per pixel */
    bwd_worker *workers;       /* one per slot */
    grad_total *total;
    uint32_t slices, ntiles;
    int max_depth;
    uint64_t *dropped;         /* per slot */
} bwd_job;

/* The adjoint of one sample: sum over the pixels it splats onto of
 * adjoint(p) * filter weight / total weight(p). */
static vec3 sample_adjoint(const bwd_job *j, float fx, float fy)
{
    const pass_film *fm = &j->p.film;
    footprint fp;
    film_footprint(&fm->filt, fx, fy, &fp);
    size_t idx[256];
    float w[256];
    int n = footprint_pixels(&fp, fm->W, fm->H, idx, w);
    vec3 a = v3s(0.0f);
    for (int q = 0; q < n; ++q) {
        size_t i = idx[q];
        if (!(j->wsum[i] > 0.0)) continue;
        float k = (float)((double)w[q] / j->wsum[i]);
        a = v3_add(a, v3_scale(v3(j->adjoint[3 * i], j->adjoint[3 * i + 1], j->adjoint[3 * i + 2]), k));
    }
    return a;
}

/* The film's weight per pixel, from the same sample positions as the primal. */
static void film_weights(const pass *p, double *wsum)
{
    const pass_film *fm = &p->film;
    size_t idx[256];
    float w[256];
    for (int y = fm->sy0; y < fm->sy0 + fm->sh; ++y)
        for (int x = fm->sx0; x < fm->sx0 + fm->sw; ++x) {
            for (uint32_t k = 0; k < p->spp; ++k) {
                float fx, fy;
                pass_camera_sample(fm, p->seed, x, y, k, &fx, &fy, NULL, NULL, NULL, NULL);
                footprint fp;
                film_footprint(&fm->filt, fx, fy, &fp);
                int n = footprint_pixels(&fp, fm->W, fm->H, idx, w);
                for (int q = 0; q < n; ++q) wsum[idx[q]] += (double)w[q];
            }
        }
}

/* Slice `slice` (tiles slice, slice + slices, ...) into the buffers of `slot`. */
static void backward_slice(void *user, uint32_t slice, uint32_t slot, int worker)
{
    (void)worker;
    bwd_job *j = (bwd_job *)user;
    pass *p = &j->p;
    const pass_film *fm = &p->film;
    path_counters c = {0};
    uint64_t samples = 0, dropped = 0;
    /* every slices-th tile: each slice samples the whole film, so the
     * slices of a round cost about the same */
    for (uint64_t t = slice; t < j->ntiles; t += j->slices) {
        int x0, y0, x1, y1;
        pass_film_tile(fm, (uint32_t)t, &x0, &y0, &x1, &y1);
        for (int y = y0; y < y1; ++y)
            for (int x = x0; x < x1; ++x) {
                for (uint32_t s = 0; s < p->spp; ++s) {
                    float fx, fy, tmin, tmax;
                    vec3 o, d;
                    rng r = pass_camera_sample(fm, p->seed, x, y, s, &fx, &fy, &o, &d, &tmin, &tmax);
                    vec3 a = sample_adjoint(j, fx, fy);
                    if (v3_is_zero(a)) continue;
                    ++samples;
                    if (!path_li_backward(p->v, j->ix, j->ol, j->max_depth, o, d, tmin, tmax, a, &r,
                                          &j->workers[slot], &c))
                        ++dropped;
                }
                /* per pixel: the small parameters' float sums stay short, whose terms can be large and
                 * cancel (antithetic pairs at rough dielectrics: path_step.h) */
                bwd_worker_flush(&j->workers[slot], j->ix->tab);
            }
    }
    p->counters[slot].rays += c.rays;
    p->samples[slot] += samples;
    j->dropped[slot] += dropped;
}

static bool backward_merge(void *user, uint32_t slice, uint32_t slot)
{
    (void)slice;
    bwd_job *j = (bwd_job *)user;
    grad_total_add(j->total, j->p.v->s, &j->workers[slot]);
    return true;
}

pn_status render_backward(struct pn_context *ctx, const render_view *v, const param_index *ix,
                          const struct outline_set *ol, uint32_t spp, uint64_t seed, const float *adjoint,
                          grad_total *total)
{
    const scene *s = v->s;
    double t0 = clock_seconds();
    bwd_job j;
    memset(&j, 0, sizeof j);
    pass *p = &j.p;
    p->mode = PASS_REVERSE;
    p->v = v;
    pass_film_init(&p->film, &s->sensor);
    p->spp = spp;
    p->seed = seed;
    j.ntiles = pass_film_tile_count(&p->film);
    j.slices = pass_slice_count(j.ntiles);
    uint32_t slots = pass_slot_count(ctx, j.slices);
    j.adjoint = adjoint;
    j.ix = ix;
    j.ol = ol;
    j.total = total;
    j.max_depth = derivative_max_depth(&s->integrator);
    double *wsum = mem_calloc((size_t)p->film.W * p->film.H, sizeof(double));
    j.workers = mem_calloc(slots, sizeof(bwd_worker));
    p->counters = mem_calloc(slots, sizeof(path_counters));
    p->samples = mem_calloc(slots, sizeof(uint64_t));
    j.dropped = mem_calloc(slots, sizeof(uint64_t));
    pn_status st = PN_OK;
    if (!wsum || !j.workers || !p->counters || !p->samples || !j.dropped)
        st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the backward pass");
    if (st == PN_OK) {
        film_weights(p, wsum);
        j.wsum = wsum;
    }
    for (uint32_t i = 0; i < slots && st == PN_OK; ++i) st = bwd_worker_init(&j.workers[i], s, ix->tab, &ctx->err);
    if (st == PN_OK) st = pass_run_slices(ctx, pass_mode_names[PASS_REVERSE], j.slices, backward_slice, backward_merge, &j);
    if (st == PN_OK) {
        memset(&ctx->stats, 0, sizeof ctx->stats);
        for (uint32_t i = 0; i < slots; ++i) {
            ctx->stats.rays += p->counters[i].rays;
            ctx->stats.samples += p->samples[i];
            ctx->stats.nonfinite += j.dropped[i];
        }
        ctx->stats.seconds = clock_seconds() - t0;
    }
    if (j.workers)
        for (uint32_t i = 0; i < slots; ++i) bwd_worker_free(&j.workers[i]);
    mem_free(j.workers);
    mem_free(wsum);
    mem_free(p->counters);
    mem_free(p->samples);
    mem_free(j.dropped);
    return st;
}
