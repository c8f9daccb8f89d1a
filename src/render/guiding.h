/* Guiding of the indirect boundary term (DESIGN.md section 3.3). A guide
 * is a density q(u) over the boundary sample space [0,1)^3, always mixed
 * with the uniform density, q = (1 - mix) q_g + mix, so that no region is
 * left unsampled (a region the construction missed would otherwise bias the
 * gradient silently). The estimator divides by q. */
#ifndef PN_RENDER_GUIDING_H
#define PN_RENDER_GUIDING_H

#include "core/context.h"
#include "math/distrib.h"

/* A regular grid (Zhang et al. 2020): each cell's mass is the mean of the
 * integrand |F| over jittered samples in it (the "uniform" initialisation). */
typedef struct guide_grid {
    uint32_t nx, ny, nz;
    distrib1d cells;         /* over nx * ny * nz cells, x slowest */
    bool empty;              /* every cell had zero mass: sampling is uniform */
    float mix;
} guide_grid;

/* The integrand at u for the construction (max over channels of
 * |Delta L W geom / p|, without the motion term); `worker` selects scratch. */
typedef float (*guide_integrand)(void *user, const float u[3], uint64_t key, int worker);

/* Builds the grid with `spc` jittered samples per cell; each cell's samples
 * are keyed by the cell, so the grid is the same for any thread count. */
pn_status guide_grid_build(struct pn_context *ctx, guide_grid *g, uint32_t nx, uint32_t ny, uint32_t nz, uint32_t spc,
                           float mix, uint64_t seed, guide_integrand f, void *user);
/* A projected sample for the projective initialisation: seed `k` ->
 * coordinates u and the integrand there; false when the seed was dropped. */
typedef bool (*guide_seed)(void *user, uint64_t k, int worker, float u[3], float *value);

/* Projective initialisation: `count` seeds (at most 2^32) are projected and
 * each cell's mass is the mean integrand of the projected samples that fell
 * in it (cells none reached keep zero mass: the uniform mixture covers
 * them). The seeds' records are summed in seed order, so the grid is the
 * same for any thread count. */
pn_status guide_grid_build_projective(struct pn_context *ctx, guide_grid *g, uint32_t nx, uint32_t ny, uint32_t nz,
                                      uint64_t count, float mix, guide_seed f, void *user);
void guide_grid_free(guide_grid *g);

/* Draws u from q with three uniform numbers; returns q(u). */
float guide_grid_sample(const guide_grid *g, float r0, float r1, float r2, float u[3]);
/* q(u). */
float guide_grid_pdf(const guide_grid *g, const float u[3]);

/* An adaptive octree (Zhang, Roussel, Jakob 2023, section 5.3): root_slabs
 * slabs along u.x, each box split 8-ways while it holds more than one
 * of the `points` (and always down to min_depth), up to max_depth; each
 * leaf's mass is the mean integrand of `leaf_spp` uniform samples in it
 * times its volume, raised, in a leaf that holds some of the `samples`
 * ((u, value) records: the projected samples with their integrand; may be
 * NULL), to at least their mean value times its volume over leaf_spp + 1
 * (as if one more uniform sample had hit at that value: uniform samples
 * miss thin support that projected samples found, and without the floor
 * such a leaf's mass is 0 or far too small and a sample landing there an
 * outlier); sampled by mass, uniformly inside. The tree is refined
 * level by level; when a level's splits would exceed max_leaves, the nodes
 * holding the most points are split while the budget lasts and refinement
 * stops there (a uniformly coarser tree, not one refined in some slabs
 * only), and *truncated is set. */
typedef struct oct_node {
    float lo[3], hi[3];
    int32_t child;           /* index of the first of 8 children, or -1 for a leaf */
    int32_t leaf;            /* leaf index, or -1 */
} oct_node;

typedef struct guide_octree {
    oct_node *nodes;
    uint32_t node_count;
    uint32_t root_slabs;     /* nodes 0 .. root_slabs-1 are the roots */
    uint32_t *leaf_node;     /* leaf -> node */
    uint32_t leaf_count;
    distrib1d leaves;        /* by mass */
    bool empty;
    float mix;
} guide_octree;

pn_status guide_octree_build(struct pn_context *ctx, guide_octree *o, const float *points, uint64_t point_count,
                             const float *samples, uint64_t sample_count, uint32_t root_slabs, int min_depth,
                             int max_depth, uint32_t max_leaves, uint32_t leaf_spp, float mix, uint64_t seed,
                             guide_integrand f, void *user, bool *truncated);
void guide_octree_free(guide_octree *o);
float guide_octree_sample(const guide_octree *o, float r0, float r1, float r2, float u[3]);
float guide_octree_pdf(const guide_octree *o, const float u[3]);

/* The guided density of the indirect term: the octree, the grid, or both
 * mixed, q = (1 - grid_share) q_octree + grid_share q_grid (the octree's
 * leaves are fitted tightly around its projected samples, and the support
 * next to them often lies in leaves whose few uniform samples all missed
 * it; a projective grid of the same samples keeps density there). The
 * pointer not used is NULL; at least one is set. */
typedef struct guide_mixture {
    const guide_octree *oct;
    const guide_grid *grid;
    float grid_share;        /* in (0, 1), with both */
} guide_mixture;

/* q(u). */
float guide_mixture_pdf(const guide_mixture *m, const float u[3]);
/* Draws u from q with three uniform numbers; rs picks the structure (only
 * read when both are set). Returns q(u). */
float guide_mixture_sample(const guide_mixture *m, float rs, float r0, float r1, float r2, float u[3]);

#endif
