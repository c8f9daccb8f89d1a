#define _POSIX_C_SOURCE 200809L
/* The primal pass: the film is cut into fixed 16x16 tiles; each tile owns a
 * block of accumulators that also covers the filter's border; blocks are
 * merged into the image in tile order after every tile is done. With
 * per-sample random streams keyed by (seed, pixel, sample) this makes the
 * image independent of the thread count. */
#include "render/render.h"

#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "core/parallel.h"
#include "render/camera.h"
#include "render/derivative.h"
#include "render/film.h"

#define TILE 16

typedef enum pass_mode { PASS_PRIMAL, PASS_FORWARD } pass_mode;

typedef struct pass {
    pass_mode mode;
    const fwd_spec *fwd;       /* PASS_FORWARD */
    const render_view *v;
    camera cam;
    rfilter filt;
    int border;           /* filter reach beyond a pixel */
    int sx0, sy0, sw, sh; /* sampled pixel region (larger than the image with sample_border) */
    int tiles_x, tiles_y;
    uint32_t spp;
    uint64_t seed;
    film_block *blocks;
    path_counters *counters; /* per worker */
    uint64_t *nonfinite;     /* per worker */
    uint64_t *samples;       /* per worker */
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
    const sensor *sn = &p->v->s->sensor;
    film_block *b = &p->blocks[item];
    int tx = (int)item % p->tiles_x, ty = (int)item / p->tiles_x;
    int x0 = p->sx0 + tx * TILE, y0 = p->sy0 + ty * TILE;
    int x1 = x0 + TILE < p->sx0 + p->sw ? x0 + TILE : p->sx0 + p->sw;
    int y1 = y0 + TILE < p->sy0 + p->sh ? y0 + TILE : p->sy0 + p->sh;
    /* Counters live on the stack during the tile and are added to the
     * worker's slot once: per-ray writes to a shared array would bounce a
     * cache line between cores on every ray. */
    path_counters cl = {0};
    path_counters *c = &cl;
    uint64_t samples = 0, nonfinite = 0;
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            /* Pixel key over the sampled region, so border pixels get their own streams. */
            uint64_t key = (uint64_t)(y - p->sy0) * (uint64_t)p->sw + (uint64_t)(x - p->sx0);
            for (uint32_t s = 0; s < p->spp; ++s) {
                rng r = rng_make(p->seed, key, s, 0);
                float fx = (float)x + rng_next_float(&r), fy = (float)y + rng_next_float(&r);
                vec3 d;
                float tmin, tmax;
                camera_ray(&p->cam, fx, fy, &d, &tmin, &tmax);
                vec3 L = radiance(p, p->cam.origin, d, tmin, tmax, &r, c);
                ++samples;
                if (!v3_is_finite(L)) {
                    ++nonfinite;
                    continue;
                }
                film_block_splat(b, &p->filt, fx, fy, L);
            }
        }
    p->counters[worker].rays += cl.rays;
    p->samples[worker] += samples;
    p->nonfinite[worker] += nonfinite;
    (void)sn;
}

static pn_status run_pass(struct pn_context *ctx, const render_view *v, pass_mode mode, const fwd_spec *fwd,
                          uint32_t spp, uint64_t seed, float *rgb)
{
    const sensor *sn = &v->s->sensor;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    pass p;
    memset(&p, 0, sizeof p);
    p.mode = mode;
    p.fwd = fwd;
    p.v = v;
    p.cam = camera_make(sn);
    p.filt = rfilter_make(sn);
    p.border = rfilter_border(&p.filt);
    int sb = sn->sample_border ? p.border : 0;
    p.sx0 = -sb;
    p.sy0 = -sb;
    p.sw = (int)sn->width + 2 * sb;
    p.sh = (int)sn->height + 2 * sb;
    p.tiles_x = (p.sw + TILE - 1) / TILE;
    p.tiles_y = (p.sh + TILE - 1) / TILE;
    p.spp = spp;
    p.seed = seed;
    uint32_t ntiles = (uint32_t)(p.tiles_x * p.tiles_y);
    int nw = ctx->threads > 0 ? ctx->threads : 1;
    p.blocks = calloc(ntiles, sizeof(film_block));
    p.counters = calloc((size_t)nw, sizeof(path_counters));
    p.nonfinite = calloc((size_t)nw, sizeof(uint64_t));
    p.samples = calloc((size_t)nw, sizeof(uint64_t));
    pn_status st = PN_OK;
    if (!p.blocks || !p.counters || !p.nonfinite || !p.samples) {
        st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory allocating the film");
        goto done;
    }
    for (uint32_t i = 0; i < ntiles; ++i) {
        film_block *b = &p.blocks[i];
        int tx = (int)i % p.tiles_x, ty = (int)i / p.tiles_x;
        b->x0 = p.sx0 + tx * TILE - p.border;
        b->y0 = p.sy0 + ty * TILE - p.border;
        b->w = TILE + 2 * p.border;
        b->h = TILE + 2 * p.border;
        b->data = calloc((size_t)b->w * (size_t)b->h * 4u, sizeof(float));
        if (!b->data) {
            st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory allocating film tiles");
            goto done;
        }
    }
    st = parallel_run(ctx, mode == PASS_PRIMAL ? "render" : "forward", ntiles, render_tile, &p);
    if (st != PN_OK) goto done;

    /* Merge blocks in tile order (fixed summation order), then normalise. */
    size_t npix = (size_t)sn->width * sn->height;
    double *acc = calloc(npix * 4u, sizeof(double));
    if (!acc) {
        st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory merging the film");
        goto done;
    }
    for (uint32_t i = 0; i < ntiles; ++i) {
        const film_block *b = &p.blocks[i];
        for (int y = 0; y < b->h; ++y) {
            int iy = b->y0 + y;
            if (iy < 0 || iy >= (int)sn->height) continue;
            for (int x = 0; x < b->w; ++x) {
                int ix = b->x0 + x;
                if (ix < 0 || ix >= (int)sn->width) continue;
                const float *src = b->data + 4 * ((size_t)y * (size_t)b->w + (size_t)x);
                double *dst = acc + 4 * ((size_t)iy * sn->width + (size_t)ix);
                for (int k = 0; k < 4; ++k) dst[k] += (double)src[k];
            }
        }
    }
    for (size_t i = 0; i < npix; ++i) {
        double w = acc[4 * i + 3];
        for (int k = 0; k < 3; ++k) rgb[3 * i + (size_t)k] = w > 0.0 ? (float)(acc[4 * i + (size_t)k] / w) : 0.0f;
    }
    free(acc);

    memset(&ctx->stats, 0, sizeof ctx->stats);
    for (int w = 0; w < nw; ++w) {
        ctx->stats.rays += p.counters[w].rays;
        ctx->stats.nonfinite += p.nonfinite[w];
        ctx->stats.samples += p.samples[w];
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    ctx->stats.seconds = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
done:
    if (p.blocks)
        for (uint32_t i = 0; i < ntiles; ++i) free(p.blocks[i].data);
    free(p.blocks);
    free(p.counters);
    free(p.nonfinite);
    free(p.samples);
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
    const float *adjoint;      /* width * height * 3 */
    const double *wsum;        /* film weight per pixel */
    bwd_worker *workers;       /* one per item */
    uint32_t items, ntiles;
    int max_depth;
    uint64_t *dropped;         /* per item */
} bwd_job;

/* The adjoint of one sample: sum over the pixels it splats onto of
 * adjoint(p) * filter weight / total weight(p). */
static vec3 sample_adjoint(const bwd_job *j, float fx, float fy)
{
    const pass *p = &j->p;
    const sensor *sn = &p->v->s->sensor;
    const rfilter *f = &p->filt;
    int xa, xb, ya, yb;
    if (f->kind == RFILTER_BOX) {
        xa = xb = (int)floorf(fx);
        ya = yb = (int)floorf(fy);
    } else {
        xa = (int)ceilf(fx - 0.5f - f->radius);
        xb = (int)floorf(fx - 0.5f + f->radius);
        ya = (int)ceilf(fy - 0.5f - f->radius);
        yb = (int)floorf(fy - 0.5f + f->radius);
    }
    vec3 a = v3s(0.0f);
    for (int y = ya; y <= yb; ++y) {
        if (y < 0 || y >= (int)sn->height) continue;
        float wy = f->kind == RFILTER_BOX ? 1.0f : rfilter_eval(f, (float)y + 0.5f - fy);
        for (int x = xa; x <= xb; ++x) {
            if (x < 0 || x >= (int)sn->width) continue;
            float w = wy * (f->kind == RFILTER_BOX ? 1.0f : rfilter_eval(f, (float)x + 0.5f - fx));
            size_t i = (size_t)y * sn->width + (size_t)x;
            if (!(w > 0.0f) || !(j->wsum[i] > 0.0)) continue;
            float k = (float)((double)w / j->wsum[i]);
            a = v3_add(a, v3_scale(v3(j->adjoint[3 * i], j->adjoint[3 * i + 1], j->adjoint[3 * i + 2]), k));
        }
    }
    return a;
}

/* Item `item` handles tiles item, item + items, ...: each item owns its
 * buffers, so the sum does not depend on thread timing. */
static void backward_item(void *user, uint32_t item, int worker)
{
    (void)worker;
    bwd_job *j = (bwd_job *)user;
    pass *p = &j->p;
    path_counters c = {0};
    uint64_t samples = 0, dropped = 0;
    for (uint32_t t = item; t < j->ntiles; t += j->items) {
        int tx = (int)t % p->tiles_x, ty = (int)t / p->tiles_x;
        int x0 = p->sx0 + tx * TILE, y0 = p->sy0 + ty * TILE;
        int x1 = x0 + TILE < p->sx0 + p->sw ? x0 + TILE : p->sx0 + p->sw;
        int y1 = y0 + TILE < p->sy0 + p->sh ? y0 + TILE : p->sy0 + p->sh;
        for (int y = y0; y < y1; ++y)
            for (int x = x0; x < x1; ++x) {
                uint64_t key = (uint64_t)(y - p->sy0) * (uint64_t)p->sw + (uint64_t)(x - p->sx0);
                for (uint32_t s = 0; s < p->spp; ++s) {
                    rng r = rng_make(p->seed, key, s, 0);
                    float fx = (float)x + rng_next_float(&r), fy = (float)y + rng_next_float(&r);
                    vec3 a = sample_adjoint(j, fx, fy);
                    if (v3_is_zero(a)) continue;
                    vec3 d;
                    float tmin, tmax;
                    camera_ray(&p->cam, fx, fy, &d, &tmin, &tmax);
                    ++samples;
                    if (!path_li_backward(p->v, j->ix, j->max_depth, p->cam.origin, d, tmin, tmax, a, &r,
                                          &j->workers[item], &c))
                        ++dropped;
                }
            }
        bwd_worker_flush(&j->workers[item], j->ix->tab);
    }
    p->counters[item].rays += c.rays;
    p->samples[item] += samples;
    j->dropped[item] += dropped;
}

pn_status render_backward(struct pn_context *ctx, const render_view *v, const param_table *tab, uint32_t spp,
                          uint64_t seed, const float *adjoint, float **grads)
{
    const scene *s = v->s;
    const sensor *sn = &s->sensor;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    bwd_job j;
    memset(&j, 0, sizeof j);
    pass *p = &j.p;
    p->mode = PASS_PRIMAL;
    p->v = v;
    p->cam = camera_make(sn);
    p->filt = rfilter_make(sn);
    p->border = rfilter_border(&p->filt);
    int sb = sn->sample_border ? p->border : 0;
    p->sx0 = -sb;
    p->sy0 = -sb;
    p->sw = (int)sn->width + 2 * sb;
    p->sh = (int)sn->height + 2 * sb;
    p->tiles_x = (p->sw + TILE - 1) / TILE;
    p->tiles_y = (p->sh + TILE - 1) / TILE;
    p->spp = spp;
    p->seed = seed;
    j.ntiles = (uint32_t)(p->tiles_x * p->tiles_y);
    j.items = (uint32_t)(ctx->threads > 0 ? ctx->threads : 1);
    j.adjoint = adjoint;
    j.max_depth = derivative_max_depth(&s->integrator);
    size_t npix = (size_t)sn->width * sn->height;
    double *wsum = calloc(npix, sizeof(double));
    param_index ix;
    memset(&ix, 0, sizeof ix);
    j.workers = calloc(j.items, sizeof(bwd_worker));
    p->counters = calloc(j.items, sizeof(path_counters));
    p->samples = calloc(j.items, sizeof(uint64_t));
    j.dropped = calloc(j.items, sizeof(uint64_t));
    pn_status st = PN_OK;
    if (!wsum || !j.workers || !p->counters || !p->samples || !j.dropped) {
        st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the backward pass");
        goto done;
    }
    /* the film's weight per pixel: the same sample positions as the primal */
    for (int y = p->sy0; y < p->sy0 + p->sh; ++y)
        for (int x = p->sx0; x < p->sx0 + p->sw; ++x) {
            uint64_t key = (uint64_t)(y - p->sy0) * (uint64_t)p->sw + (uint64_t)(x - p->sx0);
            for (uint32_t k = 0; k < spp; ++k) {
                rng r = rng_make(seed, key, k, 0);
                float fx = (float)x + rng_next_float(&r), fy = (float)y + rng_next_float(&r);
                int xa = (int)ceilf(fx - 0.5f - p->filt.radius), xb = (int)floorf(fx - 0.5f + p->filt.radius);
                int ya = (int)ceilf(fy - 0.5f - p->filt.radius), yb = (int)floorf(fy - 0.5f + p->filt.radius);
                if (p->filt.kind == RFILTER_BOX) {
                    xa = xb = (int)floorf(fx);
                    ya = yb = (int)floorf(fy);
                }
                for (int yy = ya; yy <= yb; ++yy) {
                    if (yy < 0 || yy >= (int)sn->height) continue;
                    float wy = p->filt.kind == RFILTER_BOX ? 1.0f : rfilter_eval(&p->filt, (float)yy + 0.5f - fy);
                    for (int xx = xa; xx <= xb; ++xx) {
                        if (xx < 0 || xx >= (int)sn->width) continue;
                        float w = wy * (p->filt.kind == RFILTER_BOX ? 1.0f : rfilter_eval(&p->filt, (float)xx + 0.5f - fx));
                        if (w > 0.0f) wsum[(size_t)yy * sn->width + (size_t)xx] += (double)w;
                    }
                }
            }
        }
    j.wsum = wsum;
    st = param_index_build(&ix, s, tab, &ctx->err);
    if (st != PN_OK) goto done;
    j.ix = &ix;
    for (uint32_t i = 0; i < j.items && st == PN_OK; ++i) st = bwd_worker_init(&j.workers[i], s, tab, &ctx->err);
    if (st != PN_OK) goto done;
    st = parallel_run(ctx, "backward", j.items, backward_item, &j);
    if (st != PN_OK) goto done;

    /* reduce in item order */
    uint64_t nonfinite = 0;
    for (uint32_t k = 0; k < tab->count; ++k) {
        if (!grads[k]) continue;
        uint32_t n = tab->items[k].size;
        for (uint32_t e = 0; e < n; ++e) {
            double acc = 0.0;
            for (uint32_t i = 0; i < j.items; ++i)
                acc += (double)j.workers[i].gb.g[k][e] + (j.workers[i].acc[k] ? j.workers[i].acc[k][e] : 0.0);
            grads[k][e] = (float)acc;
        }
    }
    if (!bwd_derived_to_positions(s, &ix, j.workers, j.items, grads)) {
        st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory converting normal gradients");
        goto done;
    }
    for (uint32_t k = 0; k < tab->count; ++k) {
        if (!grads[k]) continue;
        for (uint32_t e = 0; e < tab->items[k].size; ++e)
            if (!isfinite(grads[k][e])) {
                grads[k][e] = 0.0f;
                ++nonfinite;
            }
    }
    memset(&ctx->stats, 0, sizeof ctx->stats);
    for (uint32_t i = 0; i < j.items; ++i) {
        ctx->stats.rays += p->counters[i].rays;
        ctx->stats.samples += p->samples[i];
        ctx->stats.nonfinite += j.dropped[i];
    }
    ctx->stats.nonfinite += nonfinite;
    clock_gettime(CLOCK_MONOTONIC, &t1);
    ctx->stats.seconds = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
done:
    if (j.workers)
        for (uint32_t i = 0; i < j.items; ++i) bwd_worker_free(&j.workers[i]);
    free(j.workers);
    param_index_free(&ix);
    free(wsum);
    free(p->counters);
    free(p->samples);
    free(j.dropped);
    return st;
}
