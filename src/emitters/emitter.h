/* The emitter interface used by the integrators. Radiance is RGB. Directions
 * are unit, world space. Each kind lives in its own file; the switch in
 * emitter.c dispatches on the kind. */
#ifndef PN_EMITTERS_EMITTER_H
#define PN_EMITTERS_EMITTER_H

#include "scene/scene.h"
#include "shapes/shape.h"

typedef struct emitter_sample {
    vec3 wi;       /* from the reference point toward the light */
    float dist;    /* distance to the light point; INFINITY for infinite emitters */
    vec3 p, n;     /* the light point and its unit normal (area emitters) */
    float pdf;     /* solid-angle density at the reference point; 1 for delta emitters */
    bool delta;    /* point and directional emitters */
    vec3 weight;   /* arriving radiance / pdf (point: intensity / dist^2) */
    /* area emitters: where on the shape the point lies (for derivatives) */
    uint32_t prim;
    vec2 bary, uv;
} emitter_sample;

/* Derived data (the envmap's importance distribution). Returns false only
 * when memory ran out; an emitter that cannot emit (an all-black envmap, a
 * zero-area shape) commits with nothing to sample, and its samples fail. */
bool emitter_commit(scene *s, emitter *e);

/* Samples a direction toward e from reference point ref. Returns false (and
 * pdf = 0) when the sample is invalid (e.g. the back of an area light). */
bool emitter_sample_direction(const scene *s, const emitter *e, vec3 ref, vec2 u,
                              emitter_sample *out);

/* Solid-angle density with which emitter_sample_direction from ref would have
 * produced the area-light point h (area emitters). */
float emitter_pdf_area_hit(const scene *s, const emitter *e, vec3 ref, const surface_hit *h);
/* Solid-angle density of producing direction d (infinite emitters). */
float emitter_pdf_env(const scene *s, const emitter *e, vec3 d);

/* Radiance leaving area emitter e at hit h toward direction w (unit, away from
 * the surface): zero on the back side. */
vec3 emitter_eval_area(const scene *s, const emitter *e, const surface_hit *h, vec3 w);
/* Radiance arriving from infinity along direction -d for a ray travelling in
 * direction d that escaped the scene (constant and envmap emitters). */
vec3 emitter_eval_env(const scene *s, const emitter *e, vec3 d);

/* ---- derivatives ---------------------------------------------------------- */
/* Envmap radiance arriving along -d: its value for a tangent of the
 * texel data (data_dot, 3 per texel; the scale is applied), and the adjoint
 * accumulated into d_data. The scale's derivative is the value / scale. */
vec3 envmap_eval_data_tangent(const scene *s, const emitter *e, vec3 d, const float *data_dot);
void d_envmap_eval_data(const scene *s, const emitter *e, vec3 d, vec3 adjoint, float *d_data);
/* Envmap radiance's tangent for a moving (unit) direction d with tangent
 * d_dot, and the adjoint onto the direction (returned). */
vec3 envmap_eval_dir_tangent(const scene *s, const emitter *e, vec3 d, vec3 d_dot);
vec3 d_envmap_eval_dir(const scene *s, const emitter *e, vec3 d, vec3 adjoint);
/* A spot light's falloff profile (in [0, 1]) toward the point at u from the
 * light (u = x - position, world space, any length), and its gradient with
 * respect to u into *grad (NULL: not wanted; zero where the profile is flat
 * or zero). */
float spot_falloff(const emitter *e, vec3 u, vec3 *grad);

#endif
