/* Shared estimators of the primal integrators: tracing, next-event estimation
 * with multiple importance sampling, emission at hits and escapes. Emitters
 * are chosen uniformly (probability 1/N), as in Mitsuba. */
#include "bsdfs/bsdf.h"
#include "emitters/emitter.h"
#include "math/warp.h"
#include "render/integrator.h"

bool trace_ray(const render_view *v, vec3 o, vec3 d, float tmin, float tmax, surface_hit *h,
               path_counters *c)
{
    ray_hit rh;
    c->rays++;
    if (!accel_intersect(v->a, o, d, tmin, tmax, &rh)) return false;
    shape_fill_hit(&v->s->shapes[rh.shape], rh.shape, o, d, rh.t, rh.prim, rh.bary, h);
    return true;
}

static float emitter_select_pdf(const scene *s) { return s->emitter_count ? 1.0f / (float)s->emitter_count : 0.0f; }

void nee_numbers(rng *r, float u[3])
{
    float u0 = rng_next_float(r);
    vec2 u2 = v2(rng_next_float(r), rng_next_float(r));
    u[0] = u0;
    u[1] = u2.x;
    u[2] = u2.y;
}

bool nee_candidate(const render_view *v, const surface_hit *h, frame fr, const bsdf_closure *bc, vec3 wi_local,
                   rng *r, float light_count, float bsdf_count, nee_rec *out)
{
    if (v->s->emitter_count == 0) return false;
    float u[3];
    nee_numbers(r, u);
    return nee_candidate_at(v, h, fr, bc, wi_local, u, light_count, bsdf_count, out);
}

bool nee_candidate_at(const render_view *v, const surface_hit *h, frame fr, const bsdf_closure *bc, vec3 wi_local,
                      const float uu[3], float light_count, float bsdf_count, nee_rec *out)
{
    const scene *s = v->s;
    for (int i = 0; i < 3; ++i) out->u[i] = uu[i];
    if (s->emitter_count == 0) return false;
    float u = uu[0];
    vec2 u2 = v2(uu[1], uu[2]);
    uint32_t idx = (uint32_t)(u * (float)s->emitter_count);
    if (idx >= s->emitter_count) idx = s->emitter_count - 1;
    const emitter *e = &s->emitters[idx];
    emitter_sample *es = &out->es;
    if (!emitter_sample_direction(s, e, h->p, u2, es) || !(es->pdf > 0.0f)) return false;
    out->emitter = idx;
    out->wo_local = frame_to_local(fr, es->wi);
    out->f = bsdf_eval(bc, wi_local, out->wo_local);
    if (v3_is_zero(out->f)) return false;
    /* The shadow ray leaves the surface on the side of wi. For a finite
     * light it aims from the offset origin at the light point and stops a
     * relative margin short of it: the margin must exceed the error of the
     * light surface's own intersection, which grows as 1/cos at grazing
     * angles (an absolute epsilon self-occludes area lights there). */
    shadow_ray *sr = &out->shadow;
    sr->o = spawn_origin(h->p, h->ng, es->wi);
    sr->d = es->wi;
    sr->tmax = INFINITY;
    if (!isinf(es->dist)) {
        vec3 to = v3_sub(es->p, sr->o);
        float dl = v3_length(to);
        if (!(dl > 0.0f)) return false;
        sr->d = v3_scale(to, 1.0f / dl);
        sr->tmax = dl * (1.0f - 1e-4f);
    }
    float sel = emitter_select_pdf(s);
    float w = 1.0f;
    if (!es->delta) {
        float pb = bsdf_pdf(bc, wi_local, out->wo_local);
        w = mis_power(es->pdf * sel * light_count, pb * bsdf_count);
    }
    out->mis_over_sel = w / sel;
    return true;
}

bool nee_unoccluded(const render_view *v, const nee_rec *n, path_counters *c)
{
    c->rays++;
    return !accel_occluded(v->a, n->shadow.o, n->shadow.d, 0.0f, n->shadow.tmax);
}

vec3 sample_emitter_mis(const render_view *v, const surface_hit *h, frame fr, const bsdf_closure *bc,
                        vec3 wi_local, rng *r, float light_count, float bsdf_count, path_counters *c)
{
    nee_rec n;
    if (!nee_candidate(v, h, fr, bc, wi_local, r, light_count, bsdf_count, &n) || !nee_unoccluded(v, &n, c))
        return v3s(0.0f);
    return v3_scale(v3_mul(n.f, n.es.weight), n.mis_over_sel);
}

float emission_weight(const render_view *v, const surface_hit *h, vec3 ref, bool prev_delta, float prev_pdf,
                      float light_count, float bsdf_count)
{
    if (prev_delta || light_count <= 0.0f) return 1.0f;
    const scene *s = v->s;
    const emitter *e = &s->emitters[s->shapes[h->shape].emitter];
    float pl = emitter_pdf_area_hit(s, e, ref, h) * emitter_select_pdf(s);
    return mis_power(prev_pdf * bsdf_count, pl * light_count);
}

vec3 emission_mis(const render_view *v, const surface_hit *h, vec3 ref, vec3 d, bool prev_delta,
                  float prev_pdf, float light_count, float bsdf_count)
{
    const scene *s = v->s;
    const shape *sh = &s->shapes[h->shape];
    if (sh->emitter == PN_NONE) return v3s(0.0f);
    vec3 Le = emitter_eval_area(s, &s->emitters[sh->emitter], h, v3_neg(d));
    if (v3_is_zero(Le) || prev_delta || light_count <= 0.0f) return Le;
    return v3_scale(Le, emission_weight(v, h, ref, prev_delta, prev_pdf, light_count, bsdf_count));
}

float env_weight(const render_view *v, vec3 d, bool prev_delta, float prev_pdf, float light_count, float bsdf_count)
{
    if (prev_delta || light_count <= 0.0f) return 1.0f;
    const scene *s = v->s;
    float pl = emitter_pdf_env(s, &s->emitters[s->env_emitter], d) * emitter_select_pdf(s);
    return mis_power(prev_pdf * bsdf_count, pl * light_count);
}

vec3 env_mis(const render_view *v, vec3 d, bool prev_delta, float prev_pdf, float light_count, float bsdf_count)
{
    const scene *s = v->s;
    if (s->env_emitter == PN_NONE) return v3s(0.0f);
    vec3 Le = emitter_eval_env(s, &s->emitters[s->env_emitter], d);
    if (v3_is_zero(Le) || prev_delta || light_count <= 0.0f) return Le;
    return v3_scale(Le, env_weight(v, d, prev_delta, prev_pdf, light_count, bsdf_count));
}
