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
 * direction toward it, the BSDF value and the shadow ray. The primal and
 * the derivative passes all draw it here, so that they consume the random
 * numbers identically. True when it contributes (unoccluded, f != 0). */
typedef struct nee_rec {
    uint32_t emitter;
    emitter_sample es;
    vec3 wo_local;
    vec3 f;                    /* bsdf_eval(wi, wo) */
    float mis_over_sel;        /* MIS weight / emitter selection probability */
} nee_rec;
struct bsdf_closure;
bool nee_sample(const render_view *v, const surface_hit *h, frame fr, const struct bsdf_closure *bc, vec3 wi_local,
                rng *r, float light_count, float bsdf_count, path_counters *c, nee_rec *out);

/* Next-event estimation at a surface point: one emitter chosen uniformly,
 * one sample on it, shadow ray, MIS (power heuristic) against BSDF sampling
 * with weight `bsdf_count` times the BSDF pdf, `light_count` light samples.
 * f_local/wi_local: the closure and the local viewer direction; fr: frame. */
struct bsdf_closure;
vec3 sample_emitter_mis(const render_view *v, const surface_hit *h, frame fr,
                        const struct bsdf_closure *bc, vec3 wi_local, rng *r, float light_count,
                        float bsdf_count, path_counters *c);

/* Emission seen by a ray that hit emitter surface h coming from `ref`,
 * MIS-weighted against emitter sampling unless `prev_delta`; `prev_pdf` is
 * the BSDF density that produced the ray, `light_count`/`bsdf_count` as above. */
vec3 emission_mis(const render_view *v, const surface_hit *h, vec3 ref, vec3 d, bool prev_delta,
                  float prev_pdf, float light_count, float bsdf_count);
/* Emission of the infinite emitter for an escaped ray, MIS-weighted likewise. */
vec3 env_mis(const render_view *v, vec3 d, bool prev_delta, float prev_pdf, float light_count,
             float bsdf_count);

#endif
