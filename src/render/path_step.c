/* The path step (path_step.h): unidirectional path tracing with next-event
 * estimation and BSDF sampling combined by the power heuristic, Russian
 * roulette from rr_depth, and Mitsuba's meaning of max_depth (-1 unlimited,
 * 1 emitters seen directly, 2 direct illumination). */
#include "render/path_step.h"

bool path_start(path_state *st, vec3 o, vec3 d, float tmin, float tmax, int depth0, int max_depth, bool hide)
{
    st->o = o;
    st->d = d;
    st->tmin = tmin;
    st->tmax = tmax;
    st->thr = v3s(1.0f);
    st->eta = 1.0f;
    st->prev_pdf = 1.0f;
    st->prev_delta = true;
    st->prev_p = o;
    st->depth = depth0;
    st->max_depth = max_depth < 0 ? INT32_MAX : max_depth;
    st->hide = hide;
    return st->max_depth > depth0;
}

void path_take_hit(const path_state *st, const surface_hit *h, path_vertex *x)
{
    x->o = st->o;
    x->d = st->d;
    x->hit = true;
    x->h = *h;
}

void path_intersect(const render_view *v, const path_state *st, path_vertex *x, path_counters *c)
{
    x->o = st->o;
    x->d = st->d;
    x->hit = trace_ray(v, st->o, st->d, st->tmin, st->tmax, &x->h, c);
}

/* Emission found by the state's ray: the infinite emitter on an escape,
 * the hit shape's emitter otherwise, with the MIS weight against emitter
 * sampling (weight 1 behind the camera or a delta lobe). */
static void shade_emission(const render_view *v, const path_state *st, path_vertex *x)
{
    const scene *s = v->s;
    x->Le = v3s(0.0f);
    x->w = 0.0f;
    x->E = v3s(0.0f);
    if (x->hidden) return;
    if (!x->hit) {
        if (s->env_emitter == PN_NONE) return;
        x->Le = emitter_eval_env(s, &s->emitters[s->env_emitter], x->d);
        x->w = env_weight(v, x->d, st->prev_delta, st->prev_pdf, 1.0f, 1.0f);
        x->E = v3_scale(x->Le, x->w);
        return;
    }
    int32_t ei = s->shapes[x->h.shape].emitter;
    if (ei == PN_NONE) return;
    x->Le = emitter_eval_area(s, &s->emitters[ei], &x->h, v3_neg(x->d));
    if (v3_is_zero(x->Le)) return;
    x->w = emission_weight(v, &x->h, st->prev_p, st->prev_delta, st->prev_pdf, 1.0f, 1.0f);
    x->E = v3_scale(x->Le, x->w);
}

/* The continuation: a BSDF sample, the state's next ray, then Russian
 * roulette on the throughput with the eta^2 correction. Returns x->sampled. */
static bool shade_continuation(const render_view *v, path_state *st, path_vertex *x, frame fr, rng *r)
{
    const integrator *it = &v->s->integrator;
    const surface_hit *h = &x->h;
    int depth = st->depth;
    float u1 = rng_next_float(r);
    vec2 u2 = v2(rng_next_float(r), rng_next_float(r));
    if (!bsdf_sample(&x->bc, x->wi_local, u1, u2, &x->bs)) return false;
    vec3 wo = frame_to_world(fr, x->bs.wo);
    /* Reject directions whose side disagrees between shading and
     * geometric normals (they would leak light through the surface). */
    if ((v3_dot(wo, h->ng) > 0.0f) != (x->bs.wo.z > 0.0f) && !x->bs.delta) return false;
    x->wo = wo;
    st->thr = v3_mul(st->thr, x->bs.weight);
    st->eta *= x->bs.eta;
    st->prev_pdf = x->bs.pdf;
    st->prev_delta = x->bs.delta;
    st->prev_p = h->p;
    st->o = spawn_origin(h->p, h->ng, wo);
    st->d = wo;
    st->tmin = 0.0f;
    st->tmax = INFINITY;
    st->depth = depth + 1;
    /* depth + 1 segments are traced once this ray is */
    if (depth + 1 >= it->rr_depth) {
        float tm = v3_max_comp(st->thr) * st->eta * st->eta;
        float q = fminf(tm, 0.95f);
        if (!(rng_next_float(r) < q)) return false;
        x->rr = 1.0f / q;
        st->thr = v3_scale(st->thr, x->rr);
    }
    x->w_next = v3_scale(x->bs.weight, x->rr);
    return true;
}

void path_shade(const render_view *v, path_state *st, path_vertex *x, rng *r)
{
    const scene *s = v->s;
    x->T = st->thr;
    x->hidden = st->hide;
    st->hide = false;
    x->shaded = x->nee_drawn = x->nee = x->sampled = x->next = x->outline = false;
    x->N = v3s(0.0f);
    x->rr = 1.0f;
    x->w_next = v3s(0.0f);
    shade_emission(v, st, x);
    if (!x->hit || st->depth + 1 >= st->max_depth) return;

    const surface_hit *h = &x->h;
    x->shaded = true;
    const bsdf *b = &s->bsdfs[s->shapes[h->shape].bsdf];
    frame fr = bsdf_at_hit(s, b, h, v3_neg(x->d), &x->bc);
    x->fr = fr;
    x->wi_local = frame_to_local(fr, v3_neg(x->d));
    if (bsdf_has_smooth(&x->bc)) {
        x->nee_drawn = true;
        x->nee = nee_candidate(v, h, fr, &x->bc, x->wi_local, r, 1.0f, 1.0f, &x->n);
    }
    x->sampled = shade_continuation(v, st, x, fr, r);
    x->next = x->sampled && !v3_is_zero(st->thr);
}

void path_shadow_result(path_vertex *x, bool occluded)
{
    if (!x->nee) return;
    x->nee = !occluded;
    if (x->nee) x->N = v3_scale(v3_mul(x->n.f, x->n.es.weight), x->n.mis_over_sel);
}

void path_shadow(const render_view *v, path_vertex *x, path_counters *c)
{
    if (x->nee) path_shadow_result(x, !nee_unoccluded(v, &x->n, c));
}

void path_outline(const render_view *v, const outline_set *o, path_vertex *x, int depth, const rng *r,
                  path_counters *c)
{
    x->outline = false;
    if (!o || !x->nee_drawn) return;
    /* the shading frame in which wi_local is (the BSDF's, with its tangent) */
    x->outline = outline_sample_at(v, o, &x->h, x->fr, &x->bc, x->wi_local, depth, r, c, &x->ol);
}
