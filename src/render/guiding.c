/* Grid guiding of the indirect boundary term (see render/guiding.h). */
#include "render/guiding.h"

#include <stdlib.h>
#include <string.h>

#include "core/parallel.h"
#include "math/rng.h"
#include "math/vec.h"

typedef struct build_job {
    guide_grid *g;
    float *mass;
    uint32_t spc, items;
    uint64_t seed, ncells;
    guide_integrand f;
    void *user;
} build_job;

static void build_item(void *user, uint32_t item, int worker)
{
    build_job *j = (build_job *)user;
    const guide_grid *g = j->g;
    for (uint64_t c = item; c < j->ncells; c += j->items) {
        uint32_t iz = (uint32_t)(c % g->nz), iy = (uint32_t)((c / g->nz) % g->ny), ix = (uint32_t)(c / ((uint64_t)g->nz * g->ny));
        double acc = 0.0;
        for (uint32_t k = 0; k < j->spc; ++k) {
            rng r = rng_make(j->seed, c, k, 4);
            float u[3] = {((float)ix + rng_next_float(&r)) / (float)g->nx, ((float)iy + rng_next_float(&r)) / (float)g->ny,
                          ((float)iz + rng_next_float(&r)) / (float)g->nz};
            float v = j->f(j->user, u, c * 65536u + k, worker);
            if (isfinite(v) && v > 0.0f) acc += (double)v;
        }
        j->mass[c] = (float)(acc / (double)j->spc);
    }
}

pn_status guide_grid_build(struct pn_context *ctx, guide_grid *g, uint32_t nx, uint32_t ny, uint32_t nz, uint32_t spc,
                           float mix, uint64_t seed, guide_integrand f, void *user)
{
    memset(g, 0, sizeof *g);
    g->nx = nx ? nx : 1;
    g->ny = ny ? ny : 1;
    g->nz = nz ? nz : 1;
    g->mix = clampf(mix, 0.0f, 1.0f);
    uint64_t n = (uint64_t)g->nx * g->ny * g->nz;
    if (n > (1u << 28)) return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "guiding grid of %llu cells is too large",
                                        (unsigned long long)n);
    build_job j;
    j.g = g;
    j.mass = calloc((size_t)n, sizeof(float));
    j.spc = spc ? spc : 1;
    j.items = (uint32_t)(ctx->threads > 0 ? ctx->threads : 1);
    j.seed = seed;
    j.ncells = n;
    j.f = f;
    j.user = user;
    if (!j.mass) return pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the guiding grid");
    pn_status st = parallel_run(ctx, "guiding", j.items, build_item, &j);
    if (st == PN_OK) g->empty = !distrib1d_init(&g->cells, j.mass, (uint32_t)n);
    free(j.mass);
    return st;
}

typedef struct proj_job {
    guide_grid *g;
    double **sum;            /* per item */
    uint32_t **cnt;          /* per item */
    uint32_t items;
    uint64_t count, ncells;
    guide_seed f;
    void *user;
} proj_job;

static uint32_t cell_of(const guide_grid *g, const float u[3])
{
    uint32_t ix = (uint32_t)(u[0] * (float)g->nx), iy = (uint32_t)(u[1] * (float)g->ny), iz = (uint32_t)(u[2] * (float)g->nz);
    if (ix >= g->nx) ix = g->nx - 1;
    if (iy >= g->ny) iy = g->ny - 1;
    if (iz >= g->nz) iz = g->nz - 1;
    return (ix * g->ny + iy) * g->nz + iz;
}

static void proj_item(void *user, uint32_t item, int worker)
{
    proj_job *j = (proj_job *)user;
    for (uint64_t k = item; k < j->count; k += j->items) {
        float u[3], v;
        if (!j->f(j->user, k, worker, u, &v) || !isfinite(v) || !(v > 0.0f)) continue;
        uint32_t c = cell_of(j->g, u);
        j->sum[item][c] += (double)v;
        j->cnt[item][c] += 1u;
    }
}

pn_status guide_grid_build_projective(struct pn_context *ctx, guide_grid *g, uint32_t nx, uint32_t ny, uint32_t nz,
                                      uint64_t count, float mix, guide_seed f, void *user)
{
    memset(g, 0, sizeof *g);
    g->nx = nx ? nx : 1;
    g->ny = ny ? ny : 1;
    g->nz = nz ? nz : 1;
    g->mix = clampf(mix, 0.0f, 1.0f);
    uint64_t n = (uint64_t)g->nx * g->ny * g->nz;
    if (n > (1u << 26)) return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "guiding grid of %llu cells is too large",
                                        (unsigned long long)n);
    proj_job j;
    memset(&j, 0, sizeof j);
    j.g = g;
    j.items = (uint32_t)(ctx->threads > 0 ? ctx->threads : 1);
    j.count = count;
    j.ncells = n;
    j.f = f;
    j.user = user;
    j.sum = calloc(j.items, sizeof(double *));
    j.cnt = calloc(j.items, sizeof(uint32_t *));
    float *mass = malloc(sizeof(float) * (size_t)n);
    pn_status st = PN_OK;
    bool ok = j.sum && j.cnt && mass;
    for (uint32_t i = 0; ok && i < j.items; ++i) {
        j.sum[i] = calloc((size_t)n, sizeof(double));
        j.cnt[i] = calloc((size_t)n, sizeof(uint32_t));
        ok = j.sum[i] && j.cnt[i];
    }
    if (!ok) st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the guiding grid");
    if (st == PN_OK) st = parallel_run(ctx, "projection", j.items, proj_item, &j);
    if (st == PN_OK) {
        for (uint64_t c = 0; c < n; ++c) {
            double sm = 0.0;
            uint64_t cn = 0;
            for (uint32_t i = 0; i < j.items; ++i) {
                sm += j.sum[i][c];
                cn += j.cnt[i][c];
            }
            mass[c] = cn ? (float)(sm / (double)cn) : 0.0f;
        }
        g->empty = !distrib1d_init(&g->cells, mass, (uint32_t)n);
    }
    for (uint32_t i = 0; i < j.items; ++i) {
        if (j.sum) free(j.sum[i]);
        if (j.cnt) free(j.cnt[i]);
    }
    free(j.sum);
    free(j.cnt);
    free(mass);
    return st;
}

void guide_grid_free(guide_grid *g)
{
    if (!g->empty) distrib1d_free(&g->cells);
    memset(g, 0, sizeof *g);
}

float guide_grid_sample(const guide_grid *g, float r0, float r1, float r2, float u[3])
{
    if (g->empty || r0 < g->mix) {
        /* the uniform part: r0 rescaled is the first coordinate */
        float a = g->empty ? r0 : r0 / g->mix;
        u[0] = a < 1.0f ? a : 0x1.fffffep-1f;
        u[1] = r1;
        u[2] = r2;
    } else {
        float rr;
        uint32_t c = distrib1d_sample(&g->cells, (r0 - g->mix) / (1.0f - g->mix), &rr);
        uint32_t iz = c % g->nz, iy = (c / g->nz) % g->ny, ix = c / (g->nz * g->ny);
        u[0] = ((float)ix + rr) / (float)g->nx;
        u[1] = ((float)iy + r1) / (float)g->ny;
        u[2] = ((float)iz + r2) / (float)g->nz;
    }
    return guide_grid_pdf(g, u);
}

float guide_grid_pdf(const guide_grid *g, const float u[3])
{
    if (g->empty) return 1.0f;
    uint32_t ix = (uint32_t)(u[0] * (float)g->nx), iy = (uint32_t)(u[1] * (float)g->ny), iz = (uint32_t)(u[2] * (float)g->nz);
    if (ix >= g->nx) ix = g->nx - 1;
    if (iy >= g->ny) iy = g->ny - 1;
    if (iz >= g->nz) iz = g->nz - 1;
    uint32_t c = (ix * g->ny + iy) * g->nz + iz;
    float n = (float)g->nx * (float)g->ny * (float)g->nz;
    return (1.0f - g->mix) * g->cells.pmf[c] * n + g->mix;
}
