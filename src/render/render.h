/* Render passes over the committed scene. */
#ifndef PN_RENDER_RENDER_H
#define PN_RENDER_RENDER_H

#include "core/context.h"
#include "render/integrator.h"

/* The primal image: spp samples per pixel with the scene's integrator, seed
 * `seed`, into rgb (width * height * 3). Fills ctx->stats. */
pn_status render_primal(struct pn_context *ctx, const render_view *v, uint32_t spp, uint64_t seed,
                        float *rgb);

#endif
