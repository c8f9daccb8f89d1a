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

/* The shape whose silhouettes bound e's emission as seen from a point (an
 * area light's own shape), or PN_NONE: infinite and delta emitters have no
 * outline. Under the fixed-direction parameterisation (DESIGN.md section 2)
 * a vertex moving relative to an area light sees its solid angle change
 * only there (render/emitter_outline.h). */
int32_t emitter_outline_shape(const scene *s, const emitter *e);

/* Where e's shadows are cast from: a point (point, spot and projector
 * lights: *at is the position), a direction (a directional light: *at is
 * the unit direction its light travels), or neither (area and infinite
 * lights, whose shadow edges the indirect boundary term samples). The
 * delta lights' shadow edges are render/delta_shadow.h's. */
typedef enum emitter_caster { CASTER_NONE, CASTER_POINT, CASTER_PARALLEL } emitter_caster;
emitter_caster emitter_shadow_caster(const emitter *e, vec3 *at);
/* Whether e's own profile has a step that moves no shadow: a spot whose
 * beam_width is not below its cutoff_angle (the cone's edge), a
 * projector (its frustum's sides). No boundary term covers those. */
bool emitter_profile_steps(const emitter *e);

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
/* A delta-position light (point, spot, projector) seen from ref, with what
 * the derivative passes need: its weight is tex(uv) * tex_factor per
 * channel, tex the light's texture (the emitter's `radiance` slot: a spot's
 * projected texture, a projector's irradiance; 1 for a point light and a
 * spot without one) looked up at uv, and equally intensity *
 * intensity_factor (point, spot). */
typedef struct delta_light {
    vec3 weight;           /* what emitter_sample_direction's weight is; zero outside the light's support */
    vec3 grad[3];          /* gradients of weight.x, .y, .z with respect to ref (partials only) */
    vec2 uv;               /* the texture lookup (spot with a texture, projector) */
    vec3 tex_factor;       /* weight = tex(uv) * tex_factor */
    vec3 intensity_factor; /* point, spot: weight = intensity * intensity_factor; projector 0 */
    vec3 d_scale;          /* projector: d weight / d scale; others 0 */
} delta_light;

/* Fills *out for delta-position light e (point, spot, projector) at ref;
 * with partials, also grad. Returns false (out zero) outside its support
 * (behind a projector, outside a cone or frustum, at the light itself). */
bool emitter_delta_light(const scene *s, const emitter *e, vec3 ref, bool partials, delta_light *out);

/* A spot light's falloff profile (in [0, 1]) toward the point at u from the
 * light (u = x - position, world space, any length), and its gradient with
 * respect to u into *grad (NULL: not wanted; zero where the profile is flat
 * or zero). */
float spot_falloff(const emitter *e, vec3 u, vec3 *grad);

#endif
