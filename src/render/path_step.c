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
    st->pairs = st->mirrored = false;
    st->share = 1.0f;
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

/* The continuation: a BSDF sample (branch 0), the first or second sample of
 * an antithetic pair (branch 1, 2) with its share, or a mirrored sample
 * (branch 3, on a pair's second branch), the state's next ray,
 * then Russian roulette on the throughput (without the shares) with the
 * eta^2 correction. Returns x->sampled. */
static bool shade_continuation(const render_view *v, path_state *st, path_vertex *x, frame fr, rng *r, int branch)
{
    const integrator *it = &v->s->integrator;
    const surface_hit *h = &x->h;
    int depth = st->depth;
    float u1 = rng_next_float(r);
    vec2 u2 = v2(rng_next_float(r), rng_next_float(r));
    float share = 1.0f;
    if (branch == 0) {
        if (!bsdf_sample(&x->bc, x->wi_local, u1, u2, &x->bs)) return false;
    } else if (branch == 3) {
        if (!bsdf_sample_mirrored(&x->bc, x->wi_local, u1, u2, &x->bs)) return false;
    } else {
        bsdf_sample_rec pair[2];
        float shares[2];
        bool ok[2];
        bsdf_sample_pair(&x->bc, x->wi_local, u1, u2, pair, shares, ok);
        x->bs = pair[branch - 1];
        if (!ok[branch - 1]) return false;
        share = shares[branch - 1];
    }
    vec3 wo = frame_to_world(fr, x->bs.wo);
    /* Reject directions whose side disagrees between shading and
     * geometric normals (they would leak light through the surface). */
    if ((v3_dot(wo, h->ng) > 0.0f) != (x->bs.wo.z > 0.0f) && !x->bs.delta) return false;
    x->wo = wo;
    st->thr = v3_mul(st->thr, x->bs.weight);
    if (branch == 1 || branch == 2) {
        st->thr = v3_scale(st->thr, share);
        st->share *= share;
        x->rr = share;
    }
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
        float tm = v3_max_comp(st->thr) / st->share * st->eta * st->eta;
        float q = fminf(tm, 0.95f);
        if (!(rng_next_float(r) < q)) return false;
        x->rr *= 1.0f / q;
        st->thr = v3_scale(st->thr, 1.0f / q);
    }
    x->w_next = v3_scale(x->bs.weight, x->rr);
    return true;
}

/* The random numbers of a next-event sample paired with the one drawn from
 * u: the point on the light moved by half along its first coordinate, which
 * keeps u uniform. On a rectangle (two triangles, each the other's image
 * through the centre, chosen by that coordinate) it is the point reflected
 * through the light's centre, so that the BSDF's change across the light
 * cancels to first order within the pair. */
static void mirror_nee(float u[3]) { u[1] = u[1] < 0.5f ? u[1] + 0.5f : u[1] - 0.5f; }

void path_shade(const render_view *v, path_state *st, path_vertex *x, rng *r)
{
    const scene *s = v->s;
    x->T = st->thr;
    x->hidden = st->hide;
    st->hide = false;
    x->shaded = x->nee_drawn = x->nee = x->sampled = x->next = x->outline = x->pair = false;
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
    bool has_pair = bsdf_has_pair(&x->bc);
    bool split = st->pairs && !st->mirrored && has_pair, mirrored = st->mirrored && has_pair;
    if (bsdf_has_smooth(&x->bc)) {
        x->nee_drawn = true;
        if (!mirrored) {
            x->nee = nee_candidate(v, h, fr, &x->bc, x->wi_local, r, 1.0f, 1.0f, &x->n);
        } else if (s->emitter_count) {
            float u[3];
            nee_numbers(r, u);
            mirror_nee(u);
            x->nee = nee_candidate_at(v, h, fr, &x->bc, x->wi_local, u, 1.0f, 1.0f, &x->n);
        }
        /* the pair's two next-event samples count half each */
        if (split && x->nee) x->n.mis_over_sel *= 0.5f;
    }
    int branch = mirrored ? 3 : 0;
    if (split) {
        st->pairs = false;
        x->pair = true;
        x->pair_st = *st;
        x->pair_r = *r;
        branch = 1;
    }
    x->sampled = shade_continuation(v, st, x, fr, r, branch);
    x->next = x->sampled && !v3_is_zero(st->thr);
}

bool path_pair(const render_view *v, path_vertex *x, path_state *st, rng *r, path_counters *c)
{
    *st = x->pair_st;
    *r = x->pair_r;
    x->pair = false;
    x->E = v3s(0.0f);
    x->outline = false;
    x->N = v3s(0.0f);
    if (x->nee_drawn && v->s->emitter_count) {
        float u[3] = {x->n.u[0], x->n.u[1], x->n.u[2]};
        mirror_nee(u);
        x->nee = nee_candidate_at(v, &x->h, x->fr, &x->bc, x->wi_local, u, 1.0f, 1.0f, &x->n);
        if (x->nee) {
            x->n.mis_over_sel *= 0.5f;
            path_shadow(v, x, c);
        }
    }
    x->rr = 1.0f;
    x->w_next = v3s(0.0f);
    x->sampled = shade_continuation(v, st, x, x->fr, r, 2);
    x->next = x->sampled && !v3_is_zero(st->thr);
    st->mirrored = true;
    return x->next;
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
