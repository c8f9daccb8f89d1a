/* Projective sampling (Zhang, Roussel, Jakob 2023; DESIGN.md section 3.4):
 * ordinary path segments x_a -> (direction w) from the primal pass are
 * projected onto a nearby silhouette as seen from x_a, giving boundary
 * samples where the indirect integrand is likely non-zero; they fill the
 * guiding structure. Their density never enters an estimator, so a
 * projection may be approximate, and may fail (the seed is dropped). */
#ifndef PN_RENDER_PROJECTION_H
#define PN_RENDER_PROJECTION_H

#include "math/rng.h"
#include "render/camera.h"
#include "render/integrator.h"
#include "scene/projector.h"
#include "shapes/shape.h"

/* A seed of the projective initialisation, from r: a camera path through
 * a uniform point of the W x H film of cam; at each vertex the ray toward
 * an emitter sample (kept even when occluded: occluded shadow rays point at
 * occluders) and the BSDF-sampled ray are candidate segments (as
 * s->integrator.project_seed selects); one is kept by reservoir sampling
 * and projected (project_seed) as seen from x_a, or for a BSDF ray close to
 * the mirror direction from the previous vertex's mirror image
 * (proj_mirror_viewpoint). On success u holds the projected sample's
 * coordinates. */
bool projection_seed_path(const projector *pj, const render_view *v, const camera *cam, uint32_t W, uint32_t H, rng *r,
                          path_counters *c, float u[3]);

/* Segments leaving a receiver within this angle (radians) of the mirror
 * direction are projected from the mirror image of the previous vertex
 * (proj_mirror_viewpoint); angles from 0.03 to 0.3 measure alike
 * (docs/benchmarks.md). */
#define PROJ_MIRROR_ANGLE 0.1f

/* Where a BSDF-sampled seed segment x_a -> w (w leaving x_a, whose
 * shading normal is n; wi the unit direction from x_a toward the path's
 * previous vertex prev) is better projected from: when w is within
 * PROJ_MIRROR_ANGLE of wi's mirror direction, writes prev's image in x_a's
 * tangent plane to *view and returns true; otherwise the viewpoint stays
 * x_a (false). Projected from x_a, a segment seen in a near-specular
 * receiver turns out of the receiver's lobe (behind a near-mirror the
 * integrand vanishes a few thousandths of a radian away from the mirror
 * direction) and its integrand value is zero; projected from the image, it
 * meets the silhouette as the mirror shows it, and the line from the image
 * to the silhouette point crosses the receiver where the reflection law
 * holds (exactly for a planar receiver). */
bool proj_mirror_viewpoint(vec3 prev, vec3 xa, vec3 n, vec3 wi, vec3 w, vec3 *view);

#endif
