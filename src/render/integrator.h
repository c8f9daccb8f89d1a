/* Primal integrators: radiance along one camera ray. Shared pieces (ray
 * spawning offsets, emitter selection, MIS) are here; each integrator kind
 * has its own file (path.c, direct.c). */
#ifndef PN_RENDER_INTEGRATOR_H
#define PN_RENDER_INTEGRATOR_H

#include "accel/accel.h"
#include "emitters/emitter.h"
#include "math/rng.h"
#include "scene/scene.h"
#include "shapes/shape.h"

/* What a pass reads: the committed scene and its acceleration structure. */
typedef struct render_view {
    const scene *s;
    const accel *a;
} render_view;

/* Counters a worker accumulates (summed after the pass). */
typedef struct path_counters {
    uint64_t rays;
} path_counters;

/* Offset used to leave a surface at p: relative to the magnitude of p. */
static inline float ray_epsilon(vec3 p)
{
    float m = fmaxf(fabsf(p.x), fmaxf(fabsf(p.y), fabsf(p.z)));
    return 1e-5f * (1.0f + m);
}

/* Origin for a ray leaving surface point p (geometric normal ng) along d:
 * pushed off the surface to the side d goes. */
static inline vec3 spawn_origin(vec3 p, vec3 ng, vec3 d)
{
    float e = ray_epsilon(p);
    return v3_fma(p, ng, v3_dot(d, ng) >= 0.0f ? e : -e);
}

/* Traces o + t d and fills h on a hit. */
bool trace_ray(const render_view *v, vec3 o, vec3 d, float tmin, float tmax, surface_hit *h,
               path_counters *c);

/* Radiance of the `path` integrator along a camera ray. */
vec3 path_li(const render_view *v, vec3 o, vec3 d, float tmin, float tmax, rng *r, path_counters *c);
/* The path tracer for a ray that continues a path: `depth0` segments were
 * used before this ray (its first hit is vertex depth0 of max_depth's
 * count), emission at the first hit gets MIS weight 1 and is skipped when
 * `hide`, and when `first` is given it is taken as the first hit without
 * tracing (the boundary terms build it on the silhouette primitive). */
vec3 path_li_ex(const render_view *v, vec3 o, vec3 d, float tmin, float tmax, const surface_hit *first, int depth0,
                bool hide, rng *r, path_counters *c);
/* Radiance of the `direct` integrator along a camera ray. */
vec3 direct_li(const render_view *v, vec3 o, vec3 d, float tmin, float tmax, rng *r, path_counters *c);

/* One next-event sample at a surface point: an emitter chosen uniformly, a
 * direction toward it, the BSDF value, the MIS weight and the shadow ray.
 * The path step (path_step.h) and the direct integrator draw it here. */
typedef struct shadow_ray {
    vec3 o, d;                 /* from the offset surface point, t in [0, tmax) */
    float tmax;
} shadow_ray;
typedef struct nee_rec {
    uint32_t emitter;
    emitter_sample es;
    vec3 wo_local;
    vec3 f;                    /* bsdf_eval(wi, wo) */
    float mis_over_sel;        /* MIS weight / emitter selection probability */
    shadow_ray shadow;         /* it contributes when this ray is unoccluded */
    float u[3];                /* the random numbers it was drawn from: emitter choice, point on it */
} nee_rec;
struct bsdf_closure;
/* Draws the sample (three random numbers when the scene has emitters) into
 * *out. True when it contributes if its shadow ray is unoccluded (a valid
 * direction, f != 0); the shadow ray is left to nee_unoccluded. */
bool nee_candidate(const render_view *v, const surface_hit *h, frame fr, const struct bsdf_closure *bc,
                   vec3 wi_local, rng *r, float light_count, float bsdf_count, nee_rec *out);
/* The random numbers nee_candidate draws from r (when the scene has emitters). */
void nee_numbers(rng *r, float u[3]);
/* nee_candidate from the given random numbers u (out->u keeps them). */
bool nee_candidate_at(const render_view *v, const surface_hit *h, frame fr, const struct bsdf_closure *bc,
                      vec3 wi_local, const float u[3], float light_count, float bsdf_count, nee_rec *out);
/* True when the candidate's shadow ray reaches the light (one query). */
bool nee_unoccluded(const render_view *v, const nee_rec *n, path_counters *c);

/* Next-event estimation at a surface point: one emitter chosen uniformly,
 * one sample on it, shadow ray, MIS (power heuristic) against BSDF sampling
 * with weight `bsdf_count` times the BSDF pdf, `light_count` light samples.
 * bc/wi_local: the closure and the local viewer direction; fr: frame. */
vec3 sample_emitter_mis(const render_view *v, const surface_hit *h, frame fr,
                        const struct bsdf_closure *bc, vec3 wi_local, rng *r, float light_count,
                        float bsdf_count, path_counters *c);

/* MIS weight of emission seen by a ray that hit emitter surface h (h's
 * shape has an emitter) coming from `ref`: 1 when `prev_delta` or without
 * light samples, else the power heuristic of `prev_pdf` (the BSDF density
 * that produced the ray) times `bsdf_count` against the emitter density
 * times `light_count`. */
float emission_weight(const render_view *v, const surface_hit *h, vec3 ref, bool prev_delta, float prev_pdf,
                      float light_count, float bsdf_count);
/* Emission seen at h, MIS-weighted (emission_weight); zero without an emitter. */
vec3 emission_mis(const render_view *v, const surface_hit *h, vec3 ref, vec3 d, bool prev_delta,
                  float prev_pdf, float light_count, float bsdf_count);
/* MIS weight of the infinite emitter (the scene has one) for an escaped
 * ray along d, as emission_weight. */
float env_weight(const render_view *v, vec3 d, bool prev_delta, float prev_pdf, float light_count,
                 float bsdf_count);
/* Emission of the infinite emitter for an escaped ray, MIS-weighted likewise;
 * zero without one. */
vec3 env_mis(const render_view *v, vec3 d, bool prev_delta, float prev_pdf, float light_count,
             float bsdf_count);

#endif
