/* Render passes over the committed scene. */
#ifndef PN_RENDER_RENDER_H
#define PN_RENDER_RENDER_H

#include "core/context.h"
#include "render/integrator.h"

/* The primal image: spp samples per pixel with the scene's integrator, seed
 * `seed`, into rgb (width * height * 3). Fills ctx->stats. */
pn_status render_primal(struct pn_context *ctx, const render_view *v, uint32_t spp, uint64_t seed,
                        float *rgb);

struct fwd_spec;
/* The forward-mode derivative image of the continuous term (same film
 * reconstruction as the primal, weights detached). */
pn_status render_forward(struct pn_context *ctx, const render_view *v, const struct fwd_spec *fwd, uint32_t spp,
                         uint64_t seed, float *rgb);

struct param_table;
/* Reverse mode: gradients of sum(adjoint . I) into grads[k] (size of
 * parameter k; NULL entries skipped). Deterministic for a seed and thread
 * count: tiles are dealt to a fixed number of work items, each with its own
 * gradient buffers, summed in item order. */
pn_status render_backward(struct pn_context *ctx, const render_view *v, const struct param_table *tab, uint32_t spp,
                          uint64_t seed, const float *adjoint, float **grads);

#endif
