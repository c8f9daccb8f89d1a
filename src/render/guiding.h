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

/* Builds the grid with `spc` samples per cell, deterministically for a seed
 * and thread count (cells are dealt to the context's workers). */
pn_status guide_grid_build(struct pn_context *ctx, guide_grid *g, uint32_t nx, uint32_t ny, uint32_t nz, uint32_t spc,
                           float mix, uint64_t seed, guide_integrand f, void *user);
/* A projected sample for the projective initialisation: seed `k` ->
 * coordinates u and the integrand there; false when the seed was dropped. */
typedef bool (*guide_seed)(void *user, uint64_t k, int worker, float u[3], float *value);

/* Projective initialisation: `count` seeds are projected and each cell's
 * mass is the mean integrand of the projected samples that fell in it
 * (cells none reached keep zero mass: the uniform mixture covers them). */
pn_status guide_grid_build_projective(struct pn_context *ctx, guide_grid *g, uint32_t nx, uint32_t ny, uint32_t nz,
                                      uint64_t count, float mix, guide_seed f, void *user);
void guide_grid_free(guide_grid *g);

/* Draws u from q with three uniform numbers; returns q(u). */
float guide_grid_sample(const guide_grid *g, float r0, float r1, float r2, float u[3]);
/* q(u). */
float guide_grid_pdf(const guide_grid *g, const float u[3]);

#endif
