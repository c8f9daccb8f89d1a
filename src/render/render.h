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

struct param_index;
struct grad_total;
struct outline_set;
/* Reverse mode of the continuous term: adds the gradient of
 * sum(adjoint . I) to `total` (render/gradient.h), with the emitter-outline
 * samples over ol's lights (NULL: none; the forward pass takes them from
 * fwd_spec.outlines). Tiles are cut into slices whose gradient buffers are
 * added in slice order, so the result is the same for any thread count. */
pn_status render_backward(struct pn_context *ctx, const render_view *v, const struct param_index *ix,
                          const struct outline_set *ol, uint32_t spp, uint64_t seed, const float *adjoint,
                          struct grad_total *total);

#endif
