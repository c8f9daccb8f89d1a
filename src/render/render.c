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
