/* The light side of the shadow edges that delta lights cast (point, spot
 * and projector lights from a point, directional lights along a
 * direction; docs/derivatives.md, "Shadows of delta lights"). No sampled
 * direction reaches a delta light, so these edges are not in the indirect
 * term's sample space: next-event estimation at a receiver point y joins y
 * to the light point x_L, and the visibility of that segment jumps where it
 * grazes an occluder's silhouette as seen from x_L. The radiance of a
 * delta light is a Dirac in direction, L(x_b, d) = E(x_b) delta(d - d_L),
 * E the light's weight at x_b (I / r_b^2 times a spot's profile, a
 * directional light's irradiance), so the boundary integral of DESIGN.md
 * section 3 collapses onto the silhouette curves seen from the light:
 *     int W(y, d) (-E(x_b)) sin(phi) n_b . (xdot_b - pdot) dl(x_b),
 * d = (x_L - x_b) / r_b toward the light, y the receiver (the first hit
 * from x_b along -d), W the importance arriving at y along d in the ray
 * measure (the indirect term's sensor side), sin(phi) = |t x d|, n_b the
 * boundary normal away from the occluder. The segment is held at both
 * ends, so its point at x_b moves as the interpolation of its ends:
 *     pdot = (r_b ydot + r_a xdot_L) / (r_a + r_b),  r_a = |y - x_b|,
 * (for a directional light pdot = ydot: its segments keep their
 * direction); no parameter moves a light, so xdot_L = 0 here. Delta L is
 * -E: the lit side (background) sees the light, the occluder's own
 * radiance toward y is smooth in d and carries no Dirac. This file picks
 * the light, the silhouette and the point and evaluates E; the indirect
 * term's code (boundary.c) finds y, its importance, and splats. */
#ifndef PN_RENDER_DELTA_SHADOW_H
#define PN_RENDER_DELTA_SHADOW_H

#include "core/error.h"
#include "render/integrator.h"
#include "scene/boundary_space.h"

/* One delta light's silhouettes, seen from its position or along its
 * direction. */
typedef struct delta_caster {
    uint32_t emitter;          /* index into scene.emitters */
    bool parallel;             /* a directional light: silhouettes seen along `at` */
    vec3 at;                   /* the light's position, or the direction its light travels */
    uint32_t first, count;     /* its items in delta_shadow_set.items */
    distrib1d distrib;         /* over them: by the angle each subtends at the light, or its length across `at` */
} delta_caster;

/* The delta lights of a scene and their silhouettes, built when a
 * derivative render starts (read-only during the passes). */
typedef struct delta_shadow_set {
    uint32_t count;            /* lights with something to sample */
    delta_caster *casters;
    sil_item *items;
} delta_shadow_set;

/* Builds the set over s's delta lights and the shapes of bs (count 0: no
 * delta light sees a silhouette, nothing to sample). Shapes whose kind
 * reports PN_GAP_POINT_SHADOWS (shape_boundary_gaps) are left out. */
pn_status delta_shadow_init(delta_shadow_set *set, const scene *s, const boundary_space *bs, errbuf *err);
void delta_shadow_free(delta_shadow_set *set);

/* The PN_GAP_* bits of the delta lights' discontinuities that the term
 * leaves out: shadows cast by shapes whose kind has no such term
 * (PN_GAP_POINT_SHADOWS) and steps in a light's own profile
 * (PN_GAP_EMITTER_EDGES); 0 without delta lights. */
unsigned delta_shadow_gaps(const scene *s);

/* One point of the silhouettes: a light uniformly among the set's, one of
 * its silhouettes by its distribution (u0), a uniform point along it (u1).
 * Fills *b (x_b, d toward the light, n_b, geom = sin(phi), the payload,
 * pdf per unit length with the choices of light and silhouette) and
 * *caster; false for a zero sample. */
bool delta_shadow_sample(const delta_shadow_set *set, const scene *s, const boundary_space *bs, float u0, float u1,
                         bsample *b, const delta_caster **caster);

/* The light's weight E at b's x_b (emitter_sample_direction's: arriving
 * radiance over the Dirac) and *r_b, the distance to the light (INFINITY
 * for a directional light), when the lit side of the edge sees it: the
 * segment from o (a point just beside x_b on the background side) to the
 * light is clear. False when it is blocked or E is zero. */
bool delta_shadow_light(const render_view *v, const delta_caster *caster, const bsample *b, vec3 o,
                        path_counters *c, vec3 *E, float *r_b);

#endif
