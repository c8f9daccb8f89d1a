/* The boundary terms of the derivative (DESIGN.md section 3): the primary
 * term (silhouettes seen directly by the camera, budget sppp) and the
 * indirect term (silhouettes seen after a bounce: shadows, reflections;
 * budget sppi), in forward mode (added to a derivative image) and reverse
 * mode (added to gradient buffers). */
#ifndef PN_RENDER_BOUNDARY_H
#define PN_RENDER_BOUNDARY_H

#include "core/context.h"
#include "scene/boundary_space.h"
#include "render/derivative.h"
#include "render/pass.h"
#include "render/projection.h"

struct grad_total;

typedef struct boundary_job {
    pass_mode mode;            /* PASS_FORWARD or PASS_REVERSE */
    const render_view *v;
    const boundary_space *bs;
    const projector *proj;     /* over bs, for guiding built from projected samples; NULL when the scene's
                                  commit built none (integrator_projects in scene/commit.h) */
    uint32_t sppp, sppi;       /* samples per pixel of each term (times the pixel count in all) */
    uint64_t seed;
    /* PASS_FORWARD: the tangent; d_rgb receives += the terms' image */
    const fwd_spec *fwd;
    float *d_rgb;
    /* PASS_REVERSE: the adjoint image; total receives += the terms' gradient */
    const float *adjoint;
    const param_index *ix;
    struct grad_total *total;
} boundary_job;

/* Runs both terms (those with a non-zero budget). Deterministic for a seed
 * whatever the thread count: samples are keyed by their index and cut into
 * slices merged in slice order (render/pass.h). Non-finite sample values
 * are dropped and added to ctx->stats.nonfinite. */
pn_status render_boundary(struct pn_context *ctx, const boundary_job *job);

#endif
