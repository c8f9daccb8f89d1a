/* The `path` integrator: unidirectional path tracing with next-event
 * estimation and BSDF sampling combined by the power heuristic, Russian
 * roulette from rr_depth, and Mitsuba's meaning of max_depth (-1 unlimited,
 * 1 emitters seen directly, 2 direct illumination). */
#include "bsdfs/bsdf.h"
#include "render/integrator.h"

vec3 path_li(const render_view *v, vec3 o, vec3 d, float tmin, float tmax, rng *r, path_counters *c)
{
    return path_li_ex(v, o, d, tmin, tmax, NULL, 0, v->s->integrator.hide_emitters, r, c);
}

vec3 path_li_ex(const render_view *v, vec3 o, vec3 d, float tmin, float tmax, const surface_hit *first, int depth0,
                bool hide, rng *r, path_counters *c)
{
    const scene *s = v->s;
    const integrator *it = &s->integrator;
    vec3 L = v3s(0.0f), thr = v3s(1.0f);
    float eta = 1.0f, prev_pdf = 1.0f;
    bool prev_delta = true;
    vec3 prev_p = o;
    int max_depth = it->max_depth < 0 ? INT32_MAX : it->max_depth;
    if (max_depth <= depth0) return L;
    for (int depth = depth0;; ++depth) {
        surface_hit h;
        bool hidden = depth == depth0 && hide;
        if (depth == depth0 && first) {
            h = *first;
        } else if (!trace_ray(v, o, d, tmin, tmax, &h, c)) {
            if (!hidden) L = v3_add(L, v3_mul(thr, env_mis(v, d, prev_delta, prev_pdf, 1.0f, 1.0f)));
            break;
        }
        if (!hidden)
            L = v3_add(L, v3_mul(thr, emission_mis(v, &h, prev_p, d, prev_delta, prev_pdf, 1.0f, 1.0f)));
        if (depth + 1 >= max_depth) break;

        const shape *sh = &s->shapes[h.shape];
        bsdf_closure bc = bsdf_resolve(s, &s->bsdfs[sh->bsdf], h.uv);
        frame fr = frame_from_normal(h.ns);
        vec3 wi_local = frame_to_local(fr, v3_neg(d));
        if (bsdf_has_smooth(&bc))
            L = v3_add(L, v3_mul(thr, sample_emitter_mis(v, &h, fr, &bc, wi_local, r, 1.0f, 1.0f, c)));

        float u1 = rng_next_float(r);
        vec2 u2 = v2(rng_next_float(r), rng_next_float(r));
        bsdf_sample_rec bs;
        if (!bsdf_sample(&bc, wi_local, u1, u2, &bs)) break;
        vec3 wo = frame_to_world(fr, bs.wo);
        /* Reject directions whose side disagrees between shading and
         * geometric normals (they would leak light through the surface). */
        if ((v3_dot(wo, h.ng) > 0.0f) != (bs.wo.z > 0.0f) && !bs.delta) break;
        thr = v3_mul(thr, bs.weight);
        eta *= bs.eta;
        prev_pdf = bs.pdf;
        prev_delta = bs.delta;
        prev_p = h.p;
        o = spawn_origin(h.p, h.ng, wo);
        d = wo;
        tmin = 0.0f;
        tmax = INFINITY;

        /* Russian roulette on the throughput with the eta^2 correction
         * (depth counts the segments traced so far). */
        if (depth + 1 >= it->rr_depth) {
            float tm = v3_max_comp(thr) * eta * eta;
            float q = fminf(tm, 0.95f);
            if (!(rng_next_float(r) < q)) break;
            thr = v3_scale(thr, 1.0f / q);
        }
        if (v3_is_zero(thr)) break;
    }
    return L;
}
