/* mask (Mitsuba 3's): f = o f_n for the nested bsdf n, o the opacity (a
 * number or texture, clipped to [0, 1]), plus a null event of probability
 * 1 - o: the path goes on straight through (wo = -wi) with weight 1, a delta
 * lobe of value 1 - o that counts as a bounce, as in Mitsuba. Sampling takes
 * the nested bsdf with probability o (its weight kept, its density times
 * o). The record's choice bit 0 is set for the nested bsdf, clear for the
 * pass-through. Shadow rays and the boundary terms see the masked surface
 * as opaque (see docs/scene-format.md). */
#include "bsdfs/kinds.h"

vec3 mask_eval(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    if (!(c->weight > 0.0f)) return v3s(0.0f);
    bsdf_closure n = blendbsdf_nested(c, 0);
    return v3_scale(bsdf_eval(&n, wi, wo), c->weight);
}

float mask_pdf(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    if (!(c->weight > 0.0f)) return 0.0f;
    bsdf_closure n = blendbsdf_nested(c, 0);
    return c->weight * bsdf_pdf(&n, wi, wo);
}

bool mask_sample(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out)
{
    float o = c->weight;
    if (u1 < o) {
        bsdf_closure n = blendbsdf_nested(c, 0);
        if (!bsdf_sample(&n, wi, clampf(u1 / o, 0.0f, 0.99999994f), u2, out)) return false;
        out->pdf *= o;
        out->choice = (out->choice << 1) | 1u;
        return true;
    }
    if (!(o < 1.0f)) return false;
    out->wo = v3_neg(wi);
    out->pdf = 1.0f - o;
    out->weight = v3s(1.0f);
    out->eta = 1.0f;
    out->delta = true;
    out->choice = 0;
    return true;
}

bool mask_has_smooth(const bsdf_closure *c)
{
    if (!(c->weight > 0.0f)) return false;
    bsdf_closure n = blendbsdf_nested(c, 0);
    return bsdf_has_smooth(&n);
}

static float opacity_chain(const bsdf_closure *c) { return c->weight_clipped ? 0.0f : 1.0f; }

vec3 d_mask_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d)
{
    bsdf_closure n = blendbsdf_nested(c, 0);
    bsdf_eval_d dn;
    vec3 v = d_bsdf_eval(&n, wi, wo, &dn);
    float o = c->weight;
    d->cos_i = v3_scale(dn.cos_i, o);
    d->cos_o = v3_scale(dn.cos_o, o);
    d->cos_io = v3_scale(dn.cos_io, o);
    d->tan_i = v3_scale(dn.tan_i, o);
    d->tan_o = v3_scale(dn.tan_o, o);
    d->weight = v3_scale(v, opacity_chain(c));
    return v3_scale(v, o);
}

/* The nested bsdf's delta lobe (o times its value) or the pass-through
 * (1 - o, no dependence on the directions). */
vec3 d_mask_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_eval_d *d)
{
    float o = c->weight;
    if (!(rec->choice & 1u)) {
        d->weight = v3s(-opacity_chain(c));
        return v3s(1.0f - o);
    }
    if (!(o > 0.0f)) return v3s(0.0f);
    bsdf_closure n = blendbsdf_nested(c, 0);
    bsdf_sample_rec r = *rec;
    r.choice >>= 1;
    r.pdf = rec->pdf / o;
    bsdf_eval_d dn;
    vec3 v = d_bsdf_delta(&n, wi, &r, &dn);
    d->cos_i = v3_scale(dn.cos_i, o);
    d->weight = v3_scale(v, opacity_chain(c));
    return v3_scale(v, o);
}
