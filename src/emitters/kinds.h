/* Per-kind emitter functions behind the dispatch in emitter.c. Each kind's
 * file owns its model; the dispatcher resets an emitter_sample to zero when a
 * kind reports an invalid sample, so kinds need not. Internal to
 * src/emitters (and the tests). */
#ifndef PN_EMITTERS_KINDS_H
#define PN_EMITTERS_KINDS_H

#include "emitters/emitter.h"

/* area.c: a uniform-by-area light on any shape, one-sided. */
bool area_commit(scene *s, emitter *e);
bool area_sample_direction(const scene *s, const emitter *e, vec3 ref, vec2 u, emitter_sample *out);
float area_pdf_hit(const scene *s, const emitter *e, vec3 ref, const surface_hit *h);
vec3 area_eval(const scene *s, const emitter *e, const surface_hit *h, vec3 w);
int32_t area_outline_shape(const scene *s, const emitter *e);

/* constant.c: the same radiance from every direction. */
bool constant_sample_direction(const emitter *e, vec3 ref, vec2 u, emitter_sample *out);
float constant_pdf(void);
vec3 constant_eval(const emitter *e);

/* envmap.c: a lat-long environment image (Mitsuba 3 conventions). */
bool envmap_commit(scene *s, emitter *e);
bool envmap_sample_direction(const scene *s, const emitter *e, vec3 ref, vec2 u, emitter_sample *out);
float envmap_pdf(const scene *s, const emitter *e, vec3 d);
vec3 envmap_eval(const scene *s, const emitter *e, vec3 d);
/* Local direction <-> lat-long uv in [0,1)x[0,1]; exposed for the tests. */
vec2 envmap_direction_to_uv(vec3 v);
vec3 envmap_uv_to_direction(vec2 uv);
/* Radiance of the image at lat-long uv (bilinear, Mitsuba's texel layout),
 * without the scale. */
vec3 envmap_lookup(const texture *t, vec2 uv);

/* directional.c, point.c, spot.c and projector.c: delta lights; the last
 * three in position, with their emitter_delta_light. */
bool directional_sample_direction(const emitter *e, vec3 ref, emitter_sample *out);
/* The sample of a light at `position` seen from ref with weight `weight`: a
 * delta in position (pdf 1, no normal, no shape point); ref must differ from
 * position. Point, spot and projector lights share it. */
void position_light_sample(vec3 position, vec3 ref, vec3 weight, emitter_sample *out);
bool point_sample_direction(const emitter *e, vec3 ref, emitter_sample *out);
bool point_delta_light(const emitter *e, vec3 ref, bool partials, delta_light *out);
bool spot_sample_direction(const scene *s, const emitter *e, vec3 ref, emitter_sample *out);
bool spot_delta_light(const scene *s, const emitter *e, vec3 ref, bool partials, delta_light *out);
/* Whether the spot's profile is a step at its cone's edge (beam_width not
 * below cutoff_angle: no transition). */
bool spot_profile_steps(const emitter *e);
/* projector_commit derives tan_x, tan_y from the fov and the image's aspect. */
bool projector_commit(const scene *s, emitter *e);
bool projector_sample_direction(const scene *s, const emitter *e, vec3 ref, emitter_sample *out);
bool projector_delta_light(const scene *s, const emitter *e, vec3 ref, bool partials, delta_light *out);

#endif
