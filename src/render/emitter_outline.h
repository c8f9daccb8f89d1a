/* The emitter-outline estimator (docs/derivatives.md, "Emitter outlines";
 * DESIGN.md section 2, consequence 4). With sampled directions held fixed,
 * a vertex x moving relative to an area light sees the light's solid angle
 * change only at its outline, so the derivative of the light reflected at
 * x is the boundary integral along the outline curves seen from x:
 *     int f(w_v, d) Delta L(x_b, d) n_b . (xdot_b - xdot) sin(phi) / r^2 dl(x_b),
 * d = (x_b - x) / r, Delta L = L_fg - L_bg across the outline (the light's
 * surface against what lies beyond it), n_b the boundary normal away from
 * the light, sin(phi) = |t x d|. At every vertex where next-event
 * estimation is done (a smooth BSDF, depth below max_depth - 1), the
 * continuous pass draws one sample of it: a light chosen uniformly among
 * those with an outline, one of its silhouettes seen from x by the angle it
 * subtends, a uniform point along it, one visibility ray, Delta L as the
 * indirect term estimates it. The indirect term's samples on the same
 * outlines seen from the same kind of vertex are weighted by the
 * complement of the same partition weight (outline_weight), so the two
 * never count one boundary twice: the estimator here takes rough lobes,
 * the indirect term's guide the near-specular ones it finds better. */
#ifndef PN_RENDER_EMITTER_OUTLINE_H
#define PN_RENDER_EMITTER_OUTLINE_H

#include "bsdfs/bsdf.h"
#include "core/error.h"
#include "render/integrator.h"
#include "scene/boundary_space.h"

/* Silhouette items of one light gathered per sample on the stack: lights
 * on shapes whose silhouettes can hold more (meshes of more candidate
 * edges) are left to the indirect term. */
#define OUTLINE_MAX_ITEMS 256

/* The lights whose outlines the continuous pass samples, built when a
 * derivative render starts (read-only during the passes). */
typedef struct outline_set {
    const boundary_space *bs;
    uint32_t count;            /* lights with a sampled outline */
    uint32_t *emitter;         /* count emitter indices */
    uint32_t *bshape;          /* count: their shapes' pieces of bs */
    uint32_t shape_count;
    bool *covered;             /* per scene shape: its silhouettes are a sampled light's outline */
} outline_set;

/* Builds the set over s's area lights with a piece in bs (count 0: none,
 * and nothing to sample). */
pn_status outline_set_init(outline_set *o, const scene *s, const boundary_space *bs, errbuf *err);
void outline_set_free(outline_set *o);

/* The share of the boundary at a light's outline, seen from a vertex whose
 * BSDF is bc with local viewer direction wv and local direction wl toward
 * the outline, that the estimator here takes: 1 where the lobe's density
 * bsdf_pdf(wv, wl) is at most 1 (diffuse, rough), 0 from 8 on
 * (glossy, near-specular), log-linear between. The indirect term weights the same
 * boundary by 1 - outline_weight. */
float outline_weight(const bsdf_closure *bc, vec3 wv, vec3 wl);

/* One sample of the outline integral at a vertex. */
typedef struct outline_sample {
    bsample b;                 /* x_b on the light's silhouette, d, n_b and the payload */
    vec3 value;                /* f Delta L sin(phi) w / (r^2 pdf): times n_b . (xdot_b - xdot) */
} outline_sample;

/* Draws the sample at hit h (depth `depth` of the path; bc, fr and wv_local
 * as the path step resolved them) from its own stream keyed by `key` (the
 * path's stream, which it does not advance). False when the sample is zero. */
bool outline_sample_at(const render_view *v, const outline_set *o, const surface_hit *h, frame fr,
                       const bsdf_closure *bc, vec3 wv_local, int depth, const rng *key, path_counters *c,
                       outline_sample *out);

#endif
