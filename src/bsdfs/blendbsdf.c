/* blendbsdf (Mitsuba 3's): f = (1 - w) f_0 + w f_1 with w the weight (a
 * number or texture, clipped to [0, 1]) and f_0, f_1 two nested bsdfs,
 * resolved at the same uv where they are evaluated. Sampling picks bsdf 1
 * with probability w (the lobe choice u1 rescaled for the nested sampler)
 * and then, for a non-delta direction, weighs it by the mixture, f / p with
 * p = (1 - w) p_0 + w p_1, as Mitsuba does; a delta direction keeps the
 * nested sample's weight, and its probability is the choice's times the
 * nested one. The record's choice bits say which bsdf was taken at each
 * nesting depth (bit 0 here), so that the delta lobe's derivatives can
 * follow the same branch. */
#include "bsdfs/kinds.h"

#include <string.h>

bsdf_closure blendbsdf_nested(const bsdf_closure *c, int k)
{
    const scene *s = c->scene;
    const bsdf *b = s && c->index >= 0 ? &s->bsdfs[c->index] : NULL;
    if (!b || b->nested[k] < 0 || (uint32_t)b->nested[k] >= s->bsdf_count) {
        /* not resolved from a scene: black */
        bsdf_closure z;
        memset(&z, 0, sizeof z);
        z.kind = BSDF_DIFFUSE;
        z.index = -1;
        return z;
    }
    return bsdf_resolve_at(s, &s->bsdfs[b->nested[k]], &c->at);
}

vec3 blendbsdf_eval(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    float w = c->weight;
    bsdf_closure c0 = blendbsdf_nested(c, 0), c1 = blendbsdf_nested(c, 1);
    vec3 v = v3s(0.0f);
    if (w < 1.0f) v = v3_scale(bsdf_eval(&c0, wi, wo), 1.0f - w);
    if (w > 0.0f) v = v3_add(v, v3_scale(bsdf_eval(&c1, wi, wo), w));
    return v;
}

float blendbsdf_pdf(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    float w = c->weight, p = 0.0f;
    bsdf_closure c0 = blendbsdf_nested(c, 0), c1 = blendbsdf_nested(c, 1);
    if (w < 1.0f) p = (1.0f - w) * bsdf_pdf(&c0, wi, wo);
    if (w > 0.0f) p += w * bsdf_pdf(&c1, wi, wo);
    return p;
}

bool blendbsdf_sample(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out)
{
    float w = c->weight;
    int k = u1 < w ? 1 : 0;
    float share = k ? w : 1.0f - w;
    if (!(share > 0.0f)) return false;
    float un = k ? u1 / w : (u1 - w) / (1.0f - w);
    un = clampf(un, 0.0f, 0.99999994f);
    bsdf_closure ck = blendbsdf_nested(c, k);
    bsdf_sample_rec r;
    if (!bsdf_sample(&ck, wi, un, u2, &r)) return false;
    *out = r;
    out->choice = (r.choice << 1) | (uint32_t)k;
    if (r.delta) {
        out->pdf = share * r.pdf;
        return true;
    }
    vec3 f = blendbsdf_eval(c, wi, r.wo);
    float p = blendbsdf_pdf(c, wi, r.wo);
    if (!(p > 0.0f)) return false;
    out->pdf = p;
    out->weight = v3_scale(f, 1.0f / p);
    return true;
}

bool blendbsdf_has_smooth(const bsdf_closure *c)
{
    bsdf_closure c0 = blendbsdf_nested(c, 0), c1 = blendbsdf_nested(c, 1);
    return (c->weight < 1.0f && bsdf_has_smooth(&c0)) || (c->weight > 0.0f && bsdf_has_smooth(&c1));
}

/* d(clip(w))/dw: 1 inside [0, 1], 0 where the clip holds it. */
static float weight_chain(const bsdf_closure *c) { return c->weight_clipped ? 0.0f : 1.0f; }

static void add_coords(bsdf_eval_d *d, const bsdf_eval_d *n, float s)
{
    d->cos_i = v3_add(d->cos_i, v3_scale(n->cos_i, s));
    d->cos_o = v3_add(d->cos_o, v3_scale(n->cos_o, s));
    d->cos_io = v3_add(d->cos_io, v3_scale(n->cos_io, s));
    d->tan_i = v3_add(d->tan_i, v3_scale(n->tan_i, s));
    d->tan_o = v3_add(d->tan_o, v3_scale(n->tan_o, s));
}

vec3 d_blendbsdf_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d)
{
    float w = c->weight;
    bsdf_closure c0 = blendbsdf_nested(c, 0), c1 = blendbsdf_nested(c, 1);
    bsdf_eval_d d0, d1;
    vec3 v0 = d_bsdf_eval(&c0, wi, wo, &d0), v1 = d_bsdf_eval(&c1, wi, wo, &d1);
    add_coords(d, &d0, 1.0f - w);
    add_coords(d, &d1, w);
    d->weight = v3_scale(v3_sub(v1, v0), weight_chain(c));
    return blendbsdf_eval(c, wi, wo);
}

/* The delta lobe of the branch rec->choice took: w_k times the nested
 * one's value (rec->pdf = w_k p_k, so the nested record has p_k). */
vec3 d_blendbsdf_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_eval_d *d)
{
    int k = (int)(rec->choice & 1u);
    float w = c->weight, share = k ? w : 1.0f - w;
    if (!(share > 0.0f)) return v3s(0.0f);
    bsdf_closure ck = blendbsdf_nested(c, k);
    bsdf_sample_rec r = *rec;
    r.choice >>= 1;
    r.pdf = rec->pdf / share;
    bsdf_eval_d dk;
    vec3 v = d_bsdf_delta(&ck, wi, &r, &dk);
    add_coords(d, &dk, share);
    d->weight = v3_scale(v, (k ? 1.0f : -1.0f) * weight_chain(c));
    return v3_scale(v, share);
}
