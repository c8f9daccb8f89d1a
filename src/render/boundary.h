/* The boundary terms of the derivative (DESIGN.md section 3): the primary
 * term (silhouettes seen directly by the camera, budget sppp) and the
 * indirect term (silhouettes seen after a bounce: shadows, reflections,
 * and the shadow edges of delta lights; budget sppi), in forward mode
 * (added to a derivative image) and reverse mode (added to gradient
 * buffers). */
#ifndef PN_RENDER_BOUNDARY_H
#define PN_RENDER_BOUNDARY_H

#include "core/context.h"
#include "scene/boundary_space.h"
#include "render/derivative.h"
#include "render/pass.h"
#include "render/projection.h"

struct grad_total;

/* The indirect term's guide kept between the derivative renders of one
 * scene (integrator guiding_reuse > 0; DESIGN.md section 3.3). The render
 * that builds it records the boundary sample space's layout along u.x (the
 * shapes' slabs and each mesh's candidate edges with their extents); a
 * later render maps the guide onto its own layout edge by edge: a sample
 * keeps its shape, its edge (known by its first face and the corner opposite)
 * and its place along the edge while lengths change and edges come and go,
 * and its density carries the change of measure. Samples on edges that are
 * no longer candidates are dropped and new candidates have only the
 * unguided share, so a stale guide is still a valid density: reuse changes
 * the noise, never the expectation. A guide is rebuilt after
 * guiding_reuse reuses, when the film size or the indirect budget changed,
 * and when the share of its guided samples that found a non-zero integrand
 * fell below half of that in the render that built it. Its owner (the
 * public scene) resets it when a commit changes topology, the integrator or
 * the emitters. */
typedef struct boundary_guides boundary_guides;

/* An empty keeper (NULL when out of memory). */
boundary_guides *boundary_guides_create(void);
/* Drops the kept guide: the next render builds one. */
void boundary_guides_reset(boundary_guides *g);
void boundary_guides_free(boundary_guides *g);

typedef struct boundary_job {
    pass_mode mode;            /* PASS_FORWARD or PASS_REVERSE */
    const render_view *v;
    const boundary_space *bs;
    const projector *proj;     /* over bs, for guiding built from projected samples; NULL when the scene's
                                  commit built none (integrator_projects in scene/commit.h) */
    uint32_t sppp, sppi;       /* samples per pixel of each term (times the pixel count in all) */
    uint64_t seed;
    boundary_guides *keep;     /* where guides are kept between renders (guiding_reuse); NULL: each render
                                  builds its own */
    const struct outline_set *outlines; /* the lights whose outlines the continuous pass samples
                                  (render/emitter_outline.h): the indirect term weights its samples on them
                                  by 1 - outline_weight; NULL: it samples every outline alone */
    /* PASS_FORWARD: the tangent; d_rgb receives += the terms' image */
    const fwd_spec *fwd;
    float *d_rgb;
    /* PASS_REVERSE: the adjoint image; total receives += the terms' gradient */
    const float *adjoint;
    const param_index *ix;
    struct grad_total *total;
} boundary_job;

/* The radiance jump Delta L = L_fg - L_bg across boundary sample b (x_b,
 * d, n_b and the payload set) seen from x_a, as the indirect term estimates
 * it: the background traced from just beside x_b along d, the foreground
 * on the silhouette primitive at x_b; both paths start at vertex depth0 of
 * max_depth's count. False when the background side is blocked right at
 * x_b (an edge lying on another surface): no jump to count. */
bool boundary_radiance_jump(const render_view *v, const bsample *b, vec3 xa, int depth0, rng *r, path_counters *c,
                            vec3 *dl);

/* Runs both terms (those with a non-zero budget; the indirect budget also
 * covers the shadow edges of delta lights, render/delta_shadow.h). Deterministic for a seed
 * whatever the thread count: samples are keyed by their index and cut into
 * slices merged in slice order (render/pass.h). Non-finite sample values
 * are dropped and added to ctx->stats.nonfinite. */
pn_status render_boundary(struct pn_context *ctx, const boundary_job *job);

#endif
