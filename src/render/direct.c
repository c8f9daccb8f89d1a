/* The `direct` integrator (Mitsuba's): emission seen directly plus direct
 * illumination from emitter_samples emitter samples and bsdf_samples BSDF
 * samples at the first hit, combined by the power heuristic with the sample
 * counts as weights. */
#include "bsdfs/bsdf.h"
#include "bsdfs/frame.h"
#include "render/integrator.h"

vec3 direct_li(const render_view *v, vec3 o, vec3 d, float tmin, float tmax, rng *r, path_counters *c)
{
    const scene *s = v->s;
    const integrator *it = &s->integrator;
    surface_hit h;
    if (!trace_ray(v, o, d, tmin, tmax, &h, c))
        return it->hide_emitters ? v3s(0.0f) : env_mis(v, d, true, 1.0f, 0.0f, 1.0f);
    vec3 L = it->hide_emitters ? v3s(0.0f) : emission_mis(v, &h, o, d, true, 1.0f, 0.0f, 1.0f);
    if (it->max_depth >= 0 && it->max_depth < 2) return L;

    const shape *sh = &s->shapes[h.shape];
    bsdf_closure bc;
    frame fr = bsdf_at_hit(s, &s->bsdfs[sh->bsdf], &h, v3_neg(d), &bc);
    vec3 wi_local = frame_to_local(fr, v3_neg(d));
    float ne = (float)it->emitter_samples, nb = (float)it->bsdf_samples;
    if (bsdf_has_smooth(&bc) && it->emitter_samples > 0) {
        for (uint32_t i = 0; i < it->emitter_samples; ++i)
            L = v3_add(L, v3_scale(sample_emitter_mis(v, &h, fr, &bc, wi_local, r, ne, nb, c), 1.0f / ne));
    }
    for (uint32_t i = 0; i < it->bsdf_samples; ++i) {
        float u1 = rng_next_float(r);
        vec2 u2 = v2(rng_next_float(r), rng_next_float(r));
        bsdf_sample_rec bs;
        if (!bsdf_sample(&bc, wi_local, u1, u2, &bs)) continue;
        vec3 wo = frame_to_world(fr, bs.wo);
        if ((v3_dot(wo, h.ng) > 0.0f) != (bs.wo.z > 0.0f) && !bs.delta) continue;
        vec3 o2 = spawn_origin(h.p, h.ng, wo);
        surface_hit h2;
        vec3 Le;
        /* Delta lobes cannot be reached by emitter sampling: full weight. */
        float lc = bs.delta ? 0.0f : ne;
        if (trace_ray(v, o2, wo, 0.0f, INFINITY, &h2, c))
            Le = emission_mis(v, &h2, h.p, wo, bs.delta, bs.pdf, lc, nb);
        else
            Le = env_mis(v, wo, bs.delta, bs.pdf, lc, nb);
        L = v3_add(L, v3_scale(v3_mul(bs.weight, Le), 1.0f / nb));
    }
    return L;
}
