/* Grid guiding of the indirect boundary term (see render/guiding.h). */
#include "render/guiding.h"

#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/comm.h"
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

/* The grid's shape and mixture; *cells its cell count, at most max_cells. */
static pn_status grid_init(struct pn_context *ctx, guide_grid *g, uint32_t nx, uint32_t ny, uint32_t nz, float mix,
                           uint64_t max_cells, uint64_t *cells)
{
    memset(g, 0, sizeof *g);
    g->nx = nx ? nx : 1;
    g->ny = ny ? ny : 1;
    g->nz = nz ? nz : 1;
    g->mix = clampf(mix, 0.0f, 1.0f);
    *cells = (uint64_t)g->nx * g->ny * g->nz;
    if (*cells > max_cells)
        return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "guiding grid of %llu cells is too large",
                        (unsigned long long)*cells);
    return PN_OK;
}

/* A distribution over n masses into *d; *empty when no mass is positive
 * (sampling is then uniform). Out of memory is an error, not an empty guide. */
static pn_status masses_init(struct pn_context *ctx, distrib1d *d, bool *empty, const float *mass, uint64_t n)
{
    *empty = true;
    for (uint64_t i = 0; i < n && *empty; ++i) *empty = !(isfinite(mass[i]) && mass[i] > 0.0f);
    if (*empty) return PN_OK;
    if (!distrib1d_init(d, mass, (uint32_t)n))
        return pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the guiding distribution");
    return PN_OK;
}

static pn_status grid_cells_init(struct pn_context *ctx, guide_grid *g, const float *mass, uint64_t n)
{
    return masses_init(ctx, &g->cells, &g->empty, mass, n);
}

pn_status guide_grid_build(struct pn_context *ctx, guide_grid *g, uint32_t nx, uint32_t ny, uint32_t nz, uint32_t spc,
                           float mix, uint64_t seed, guide_integrand f, void *user)
{
    uint64_t n;
    pn_status st0 = grid_init(ctx, g, nx, ny, nz, mix, 1ull << 28, &n);
    if (st0 != PN_OK) return st0;
    build_job j;
    j.g = g;
    j.mass = mem_calloc((size_t)n, sizeof(float));
    j.spc = spc ? spc : 1;
    j.items = (uint32_t)(ctx->threads > 0 ? ctx->threads : 1);
    j.seed = seed;
    j.ncells = n;
    j.f = f;
    j.user = user;
    if (!j.mass) return pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the guiding grid");
    pn_status st = parallel_run(ctx, "guiding", j.items, build_item, &j);
    if (st == PN_OK) st = grid_cells_init(ctx, g, j.mass, n);
    mem_free(j.mass);
    return st;
}

typedef struct proj_job {
    guide_grid *g;
    uint32_t *cell;          /* per seed: its cell, UINT32_MAX when dropped */
    float *value;            /* per seed: its integrand */
    uint32_t items;
    uint64_t count;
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

/* Projects the seeds of one contiguous range; each seed writes only its own
 * record, so the records do not depend on who projected them. */
static void proj_item(void *user, uint32_t item, int worker)
{
    proj_job *j = (proj_job *)user;
    uint64_t lo = j->count * item / j->items, hi = j->count * (item + 1u) / j->items;
    for (uint64_t k = lo; k < hi; ++k) {
        float u[3], v;
        j->cell[k] = UINT32_MAX;
        if (!j->f(j->user, k, worker, u, &v) || !isfinite(v) || !(v > 0.0f)) continue;
        j->cell[k] = cell_of(j->g, u);
        j->value[k] = v;
    }
}

pn_status guide_grid_build_projective(struct pn_context *ctx, guide_grid *g, uint32_t nx, uint32_t ny, uint32_t nz,
                                      uint64_t count, float mix, guide_seed f, void *user)
{
    uint64_t n;
    pn_status st = grid_init(ctx, g, nx, ny, nz, mix, 1ull << 26, &n);
    if (st != PN_OK) return st;
    if (count > (1ull << 32))
        return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "%llu projected seeds are too many (at most 2^32)",
                        (unsigned long long)count);
    proj_job j;
    memset(&j, 0, sizeof j);
    j.g = g;
    j.items = 64;
    j.count = count;
    j.f = f;
    j.user = user;
    j.cell = mem_malloc(sizeof(uint32_t) * (size_t)(count ? count : 1u));
    j.value = mem_malloc(sizeof(float) * (size_t)(count ? count : 1u));
    double *sum = mem_calloc((size_t)n, sizeof(double));
    uint32_t *cnt = mem_calloc((size_t)n, sizeof(uint32_t));
    float *mass = mem_malloc(sizeof(float) * (size_t)n);
    if (!j.cell || !j.value || !sum || !cnt || !mass)
        st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the guiding grid");
    if (st == PN_OK) st = parallel_run(ctx, "projection", j.items, proj_item, &j);
    if (st == PN_OK) {
        /* summed in seed order: the same masses for any thread count */
        for (uint64_t k = 0; k < count; ++k) {
            if (j.cell[k] == UINT32_MAX) continue;
            sum[j.cell[k]] += (double)j.value[k];
            cnt[j.cell[k]] += 1u;
        }
        for (uint64_t c = 0; c < n; ++c) mass[c] = cnt[c] ? (float)(sum[c] / (double)cnt[c]) : 0.0f;
        st = grid_cells_init(ctx, g, mass, n);
    }
    mem_free(j.cell);
    mem_free(j.value);
    mem_free(sum);
    mem_free(cnt);
    mem_free(mass);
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

/* ---- octree ------------------------------------------------------------- */

typedef struct oct_build {
    oct_node *nodes;
    uint32_t count, cap;
    uint32_t leaves;
    uint32_t max_leaves;
    bool truncated;
} oct_build;

static int32_t oct_push(oct_build *b, const float lo[3], const float hi[3])
{
    if (b->count == b->cap) {
        uint32_t cap = b->cap ? 2 * b->cap : 1024;
        oct_node *n = mem_realloc(b->nodes, sizeof(oct_node) * cap);
        if (!n) return -1;
        b->nodes = n;
        b->cap = cap;
    }
    oct_node *n = &b->nodes[b->count];
    for (int k = 0; k < 3; ++k) {
        n->lo[k] = lo[k];
        n->hi[k] = hi[k];
    }
    n->child = -1;
    n->leaf = -1;
    return (int32_t)b->count++;
}

/* A node of the level being split, with its points idx[off .. off+n). */
typedef struct oct_open {
    int32_t node;
    uint32_t off, n;
} oct_open;

/* More points first, then by node index (a deterministic total order). */
static int open_by_points(const void *pa, const void *pb)
{
    const oct_open *a = (const oct_open *)pa, *b = (const oct_open *)pb;
    if (a->n != b->n) return a->n > b->n ? -1 : 1;
    return (a->node > b->node) - (a->node < b->node);
}

/* Splits node o.node 8-ways, partitioning its points (through scratch)
 * and appending the children to `next`. */
static bool oct_split_node(oct_build *b, oct_open o, const float *pts, uint32_t *idx, uint32_t *scratch, oct_open *next,
                           uint32_t *next_n)
{
    float lo[3], hi[3], mid[3];
    for (int k = 0; k < 3; ++k) {
        lo[k] = b->nodes[o.node].lo[k];
        hi[k] = b->nodes[o.node].hi[k];
        mid[k] = 0.5f * (lo[k] + hi[k]);
    }
    int32_t first = -1;
    for (int c = 0; c < 8; ++c) {
        float clo[3], chi[3];
        for (int k = 0; k < 3; ++k) {
            bool up = (c >> k) & 1;
            clo[k] = up ? mid[k] : lo[k];
            chi[k] = up ? hi[k] : mid[k];
        }
        int32_t id = oct_push(b, clo, chi);
        if (id < 0) return false;
        if (c == 0) first = id;
    }
    b->nodes[o.node].child = first;
    b->leaves += 7;
    uint32_t counts[8] = {0}, pos[8];
    uint32_t *ix = idx + o.off;
    for (uint32_t i = 0; i < o.n; ++i) {
        const float *p = pts + 3 * (size_t)ix[i];
        counts[(p[0] >= mid[0]) | ((p[1] >= mid[1]) << 1) | ((p[2] >= mid[2]) << 2)]++;
    }
    uint32_t acc = 0;
    for (int c = 0; c < 8; ++c) {
        pos[c] = acc;
        next[(*next_n)++] = (oct_open){first + c, o.off + acc, counts[c]};
        acc += counts[c];
    }
    for (uint32_t i = 0; i < o.n; ++i) {
        const float *p = pts + 3 * (size_t)ix[i];
        scratch[pos[(p[0] >= mid[0]) | ((p[1] >= mid[1]) << 1) | ((p[2] >= mid[2]) << 2)]++] = ix[i];
    }
    memcpy(ix, scratch, sizeof(uint32_t) * o.n);
    return true;
}

/* Refines the tree level by level: at depth d every node is split that is
 * above min_depth or holds more than one point, up to max_depth. When a
 * level's splits would exceed the leaf budget, the nodes holding the most
 * points are split first and refinement stops there (*truncated): the
 * tree is uniformly coarser instead of refined in some slabs only. `cur`
 * holds the roots on entry. */
static bool oct_refine(oct_build *b, oct_open *cur, uint32_t cur_n, const float *pts, uint32_t *idx, uint32_t *scratch,
                       int min_depth, int max_depth)
{
    bool ok = true;
    for (int depth = 0; ok && depth < max_depth && cur_n > 0; ++depth) {
        uint32_t want = 0;
        for (uint32_t i = 0; i < cur_n; ++i)
            if (depth < min_depth || cur[i].n > 1) cur[want++] = cur[i];
        if (want == 0) break;
        uint64_t room = b->max_leaves > b->leaves ? (b->max_leaves - b->leaves) / 7u : 0u;
        if (want > room) {
            qsort(cur, want, sizeof *cur, open_by_points);
            want = (uint32_t)room;
            b->truncated = true;
        }
        oct_open *next = mem_malloc(sizeof(oct_open) * 8u * (size_t)(want ? want : 1u));
        uint32_t next_n = 0;
        ok = next != NULL;
        for (uint32_t i = 0; ok && i < want; ++i) ok = oct_split_node(b, cur[i], pts, idx, scratch, next, &next_n);
        mem_free(cur);
        cur = next;
        cur_n = next_n;
        if (b->truncated) break;
    }
    mem_free(cur);
    return ok;
}

static const oct_node *oct_find(const guide_octree *o, const float u[3])
{
    uint32_t s = (uint32_t)(u[0] * (float)o->root_slabs);
    if (s >= o->root_slabs) s = o->root_slabs - 1;
    const oct_node *n = &o->nodes[s];
    while (n->child >= 0) {
        int c = 0;
        for (int k = 0; k < 3; ++k)
            if (u[k] >= 0.5f * (n->lo[k] + n->hi[k])) c |= 1 << k;
        n = &o->nodes[n->child + c];
    }
    return n;
}

typedef struct leaf_job {
    guide_octree *o;
    float *mass;
    uint32_t spp, items;
    uint64_t seed;
    guide_integrand f;
    void *user;
    struct pn_context *ctx;
} leaf_job;

static void leaf_item(void *user, uint32_t item, int worker)
{
    leaf_job *j = (leaf_job *)user;
    const guide_octree *o = j->o;
    /* with a process group, this rank's leaves only: l % size == rank */
    uint32_t size = comm_size(j->ctx);
    for (uint64_t l64 = comm_rank(j->ctx) + (uint64_t)item * size; l64 < o->leaf_count; l64 += (uint64_t)j->items * size) {
        uint32_t l = (uint32_t)l64;
        const oct_node *n = &o->nodes[o->leaf_node[l]];
        double acc = 0.0;
        for (uint32_t k = 0; k < j->spp; ++k) {
            rng r = rng_make(j->seed, l, k, 7);
            float u[3];
            for (int q = 0; q < 3; ++q) u[q] = n->lo[q] + (n->hi[q] - n->lo[q]) * rng_next_float(&r);
            float v = j->f(j->user, u, ((uint64_t)l << 20) + k, worker);
            if (isfinite(v) && v > 0.0f) acc += (double)v;
        }
        double vol = (double)(n->hi[0] - n->lo[0]) * (double)(n->hi[1] - n->lo[1]) * (double)(n->hi[2] - n->lo[2]);
        j->mass[l] = (float)(acc / (double)j->spp * vol);
    }
}

/* With a process group: every rank's leaf masses (rank r computed leaves
 * r, r + size, ...) to every rank, so that all hold the same octree. Each
 * mass is computed by one rank alone: the result is the single-process one. */
static pn_status gather_masses(struct pn_context *ctx, float *mass, uint32_t leaf_count)
{
    uint32_t size = comm_size(ctx), rank = comm_rank(ctx);
    if (size == 1) return PN_OK;
    uint64_t mine = comm_owned_count(ctx, leaf_count, rank);
    float *send = mem_malloc(sizeof(float) * (size_t)(mine ? mine : 1u));
    float *recv = mem_malloc(sizeof(float) * (leaf_count ? leaf_count : 1u));
    size_t *counts = mem_malloc(sizeof(size_t) * size);
    pn_status st = send && recv && counts ? PN_OK : pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the octree");
    if (st == PN_OK) {
        for (uint64_t k = 0; k < mine; ++k) send[k] = mass[rank + k * size];
        for (uint32_t r = 0; r < size; ++r) counts[r] = sizeof(float) * (size_t)comm_owned_count(ctx, leaf_count, r);
        st = comm_allgatherv(ctx, send, sizeof(float) * (size_t)mine, recv, counts);
    }
    const float *at = recv;
    for (uint32_t r = 0; st == PN_OK && r < size; ++r)
        for (uint64_t k = 0; k < comm_owned_count(ctx, leaf_count, r); ++k) mass[r + k * size] = *at++;
    mem_free(send);
    mem_free(recv);
    mem_free(counts);
    return st;
}

/* Raises the masses of the leaves that hold projected samples to at least
 * their samples' mean value times the leaf's volume over spp + 1, as if one
 * more of the leaf's spp uniform samples had been taken and had hit at that
 * value. A leaf around a thin sliver of support often has all its uniform
 * samples miss it (its mass then 0 or far too small, and a sample that does
 * land there an outlier of the estimator), where the projected samples,
 * which lie on the support, did find it. `samples` are (u, value) records;
 * non-positive and non-finite values are skipped. */
static bool oct_floor_masses(const guide_octree *o, float *mass, uint32_t spp, const float *samples, uint64_t count)
{
    double *sum = mem_calloc(o->leaf_count ? o->leaf_count : 1u, sizeof(double));
    uint32_t *cnt = mem_calloc(o->leaf_count ? o->leaf_count : 1u, sizeof(uint32_t));
    if (!sum || !cnt) {
        mem_free(sum);
        mem_free(cnt);
        return false;
    }
    for (uint64_t i = 0; i < count; ++i) {
        const float *s = samples + 4 * (size_t)i;
        if (!(s[3] > 0.0f) || !isfinite(s[3])) continue;
        float u[3] = {clampf(s[0], 0.0f, 0x1.fffffep-1f), clampf(s[1], 0.0f, 0x1.fffffep-1f),
                      clampf(s[2], 0.0f, 0x1.fffffep-1f)};
        int32_t l = oct_find(o, u)->leaf;
        sum[l] += (double)s[3];
        cnt[l]++;
    }
    for (uint32_t l = 0; l < o->leaf_count; ++l) {
        if (!cnt[l]) continue;
        const oct_node *n = &o->nodes[o->leaf_node[l]];
        double vol = (double)(n->hi[0] - n->lo[0]) * (double)(n->hi[1] - n->lo[1]) * (double)(n->hi[2] - n->lo[2]);
        float fl = (float)(vol * sum[l] / (double)cnt[l] / (double)(spp + 1u));
        if (fl > mass[l] && isfinite(fl)) mass[l] = fl;
    }
    mem_free(sum);
    mem_free(cnt);
    return true;
}

pn_status guide_octree_build(struct pn_context *ctx, guide_octree *o, const float *points, uint64_t point_count,
                             const float *samples, uint64_t sample_count, uint32_t root_slabs, int min_depth,
                             int max_depth, uint32_t max_leaves, uint32_t leaf_spp, float mix, uint64_t seed,
                             guide_integrand f, void *user, bool *truncated)
{
    memset(o, 0, sizeof *o);
    o->mix = clampf(mix, 0.0f, 1.0f);
    o->root_slabs = root_slabs ? root_slabs : 1;
    if (point_count > UINT32_MAX) point_count = UINT32_MAX;
    uint32_t np = (uint32_t)point_count;
    oct_build b;
    memset(&b, 0, sizeof b);
    b.max_leaves = max_leaves > o->root_slabs ? max_leaves : o->root_slabs;
    b.leaves = o->root_slabs;
    uint32_t *idx = mem_malloc(sizeof(uint32_t) * (np ? np : 1u)), *scratch = mem_malloc(sizeof(uint32_t) * (np ? np : 1u));
    uint32_t *slab_count = mem_calloc(o->root_slabs, sizeof(uint32_t));
    pn_status st = PN_OK;
    if (!idx || !scratch || !slab_count) st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the octree");
    for (uint32_t s = 0; st == PN_OK && s < o->root_slabs; ++s) {
        float lo[3] = {(float)s / (float)o->root_slabs, 0.0f, 0.0f}, hi[3] = {(float)(s + 1) / (float)o->root_slabs, 1.0f, 1.0f};
        if (oct_push(&b, lo, hi) < 0) st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the octree");
    }
    if (st == PN_OK) {
        /* bucket the points by slab */
        for (uint32_t i = 0; i < np; ++i) {
            uint32_t s = (uint32_t)(points[3 * (size_t)i] * (float)o->root_slabs);
            slab_count[s < o->root_slabs ? s : o->root_slabs - 1]++;
        }
        uint32_t *off = mem_calloc(o->root_slabs + 1u, sizeof(uint32_t));
        if (!off) st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the octree");
        for (uint32_t s = 0; st == PN_OK && s < o->root_slabs; ++s) off[s + 1] = off[s] + slab_count[s];
        if (st == PN_OK) {
            uint32_t *fillp = mem_calloc(o->root_slabs, sizeof(uint32_t));
            for (uint32_t i = 0; fillp && i < np; ++i) {
                uint32_t s = (uint32_t)(points[3 * (size_t)i] * (float)o->root_slabs);
                if (s >= o->root_slabs) s = o->root_slabs - 1;
                idx[off[s] + fillp[s]++] = i;
            }
            if (!fillp) st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the octree");
            mem_free(fillp);
            oct_open *roots = st == PN_OK ? mem_malloc(sizeof(oct_open) * o->root_slabs) : NULL;
            if (st == PN_OK && !roots) st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the octree");
            for (uint32_t s = 0; roots && s < o->root_slabs; ++s) roots[s] = (oct_open){(int32_t)s, off[s], slab_count[s]};
            if (roots && !oct_refine(&b, roots, o->root_slabs, points, idx, scratch, min_depth, max_depth))
                st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the octree");
        }
        mem_free(off);
    }
    mem_free(idx);
    mem_free(scratch);
    mem_free(slab_count);
    o->nodes = b.nodes;
    o->node_count = b.count;
    if (truncated) *truncated = b.truncated;
    if (st != PN_OK) {
        guide_octree_free(o);
        return st;
    }
    /* number the leaves, estimate their masses */
    uint32_t nl = 0;
    for (uint32_t i = 0; i < o->node_count; ++i)
        if (o->nodes[i].child < 0) ++nl;
    o->leaf_node = mem_malloc(sizeof(uint32_t) * (nl ? nl : 1u));
    float *mass = mem_calloc(nl ? nl : 1u, sizeof(float));
    if (!o->leaf_node || !mass) {
        mem_free(mass);
        guide_octree_free(o);
        return pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the octree");
    }
    for (uint32_t i = 0; i < o->node_count; ++i)
        if (o->nodes[i].child < 0) {
            o->nodes[i].leaf = (int32_t)o->leaf_count;
            o->leaf_node[o->leaf_count++] = i;
        }
    leaf_job j;
    j.o = o;
    j.mass = mass;
    j.spp = leaf_spp ? leaf_spp : 1;
    j.items = (uint32_t)(ctx->threads > 0 ? ctx->threads : 1);
    j.seed = seed;
    j.f = f;
    j.user = user;
    j.ctx = ctx;
    st = parallel_run(ctx, "guiding", j.items, leaf_item, &j);
    if (st == PN_OK) st = gather_masses(ctx, mass, o->leaf_count);
    if (st == PN_OK && samples && !oct_floor_masses(o, mass, j.spp, samples, sample_count))
        st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the octree");
    if (st == PN_OK) st = masses_init(ctx, &o->leaves, &o->empty, mass, o->leaf_count);
    mem_free(mass);
    if (st != PN_OK) guide_octree_free(o);
    return st;
}

void guide_octree_free(guide_octree *o)
{
    if (!o->empty && o->leaves.cdf) distrib1d_free(&o->leaves);
    mem_free(o->nodes);
    mem_free(o->leaf_node);
    memset(o, 0, sizeof *o);
}

float guide_octree_pdf(const guide_octree *o, const float u[3])
{
    if (o->empty) return 1.0f;
    const oct_node *n = oct_find(o, u);
    float vol = (n->hi[0] - n->lo[0]) * (n->hi[1] - n->lo[1]) * (n->hi[2] - n->lo[2]);
    float q = o->leaves.pmf[n->leaf] / vol;
    return (1.0f - o->mix) * q + o->mix;
}

/* A uniform point in node n from t in [0,1)^3. */
static void oct_point(const oct_node *n, const float t[3], float u[3])
{
    for (int k = 0; k < 3; ++k) {
        u[k] = n->lo[k] + (n->hi[k] - n->lo[k]) * t[k];
        if (u[k] >= n->hi[k]) u[k] = nextafterf(n->hi[k], n->lo[k]);
    }
}

float guide_octree_sample(const guide_octree *o, float r0, float r1, float r2, float u[3])
{
    if (o->empty || r0 < o->mix) {
        float a = o->empty ? r0 : r0 / o->mix;
        u[0] = a < 1.0f ? a : 0x1.fffffep-1f;
        u[1] = r1;
        u[2] = r2;
        return guide_octree_pdf(o, u);
    }
    float rr;
    uint32_t l = distrib1d_sample(&o->leaves, (r0 - o->mix) / (1.0f - o->mix), &rr);
    const oct_node *n = &o->nodes[o->leaf_node[l]];
    float t[3] = {rr, r1, r2};
    oct_point(n, t, u);
    return guide_octree_pdf(o, u);
}

/* ---- mixture -------------------------------------------------------------- */

float guide_mixture_pdf(const guide_mixture *m, const float u[3])
{
    if (!m->oct) return guide_grid_pdf(m->grid, u);
    if (!m->grid) return guide_octree_pdf(m->oct, u);
    return (1.0f - m->grid_share) * guide_octree_pdf(m->oct, u) + m->grid_share * guide_grid_pdf(m->grid, u);
}

float guide_mixture_sample(const guide_mixture *m, float rs, float r0, float r1, float r2, float u[3])
{
    if (!m->oct) return guide_grid_sample(m->grid, r0, r1, r2, u);
    if (!m->grid) return guide_octree_sample(m->oct, r0, r1, r2, u);
    if (rs < m->grid_share) guide_grid_sample(m->grid, r0, r1, r2, u);
    else guide_octree_sample(m->oct, r0, r1, r2, u);
    return guide_mixture_pdf(m, u);
}
