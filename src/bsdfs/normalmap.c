/* normalmap and bumpmap (Mitsuba 3's): a nested bsdf evaluated in a
 * perturbed shading frame. The frame is built where the bsdf is placed at a
 * hit (bsdf_at_hit, bsdfs/frame.c: the normal map's normal here, the bump
 * map's in bumpmap.c), so these functions see wi and wo in the perturbed
 * frame and only add what the perturbation brings on top of the nested
 * value, with n_b the unperturbed normal (closure.base_n):
 *   - directions must lie on the same side of both normals,
 *     (wo . n_b) wo.z > 0, else the value is zero;
 *   - with use_shadowing_function, Estevez et al.'s bump-terminator
 *     shadowing (Ray Tracing Gems, 2019) multiplies the value:
 *       G = 2 / (1 + sqrt(1 + a T)),  a = min(tan^2(n, n_b) / 8, 1),
 *       T = tan^2(wo, n_b) = 1 / cos_ob^2 - 1,  tan^2(n, n_b) = 1 / cos_nb^2 - 1.
 * Sampling is the nested bsdf's (its density unchanged), the sample dropped
 * where the side test fails and its weight times G. */
#include <math.h>

#include "bsdfs/kinds.h"

/* G and its partials in cos_ob and cos_nb (1 and 0 without shadowing). */
static float shadow_term(const bsdf_closure *c, float co, float *dg_dco, float *dg_dcn)
{
    *dg_dco = *dg_dcn = 0.0f;
    if (!c->shadowing) return 1.0f;
    float cn = c->base_n.z;
    float tn = (1.0f - cn * cn) / (cn * cn);
    tn = tn > 0.0f ? tn : 0.0f;
    float a = 0.125f * tn, da_dcn = -0.25f / (cn * cn * cn); /* d/dcn (1/cn^2 - 1) / 8 */
    if (a >= 1.0f) {
        a = 1.0f;
        da_dcn = 0.0f;
    }
    if (tn == 0.0f) da_dcn = 0.0f;
    float t = (1.0f - co * co) / (co * co), dt_dco = -2.0f / (co * co * co);
    if (!(t > 0.0f)) {
        t = 0.0f;
        dt_dco = 0.0f;
    }
    float q = sqrtf(1.0f + a * t);
    float g = 2.0f / (1.0f + q), dg_dq = -2.0f / ((1.0f + q) * (1.0f + q));
    *dg_dco = dg_dq * a * dt_dco / (2.0f * q);
    *dg_dcn = dg_dq * t * da_dcn / (2.0f * q);
    return g;
}

/* The side test: wo on the same side of the perturbed and the unperturbed
 * normal. */
static bool same_side(const bsdf_closure *c, vec3 wo, float *co)
{
    *co = v3_dot(wo, c->base_n);
    return *co * wo.z > 0.0f;
}

vec3 normalmap_eval(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    float co, a, b;
    if (!same_side(c, wo, &co)) return v3s(0.0f);
    bsdf_closure n = blendbsdf_nested(c, 0);
    return v3_scale(bsdf_eval(&n, wi, wo), shadow_term(c, co, &a, &b));
}

float normalmap_pdf(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    float co;
    if (!same_side(c, wo, &co)) return 0.0f;
    bsdf_closure n = blendbsdf_nested(c, 0);
    return bsdf_pdf(&n, wi, wo);
}

bool normalmap_sample(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out)
{
    bsdf_closure n = blendbsdf_nested(c, 0);
    if (!bsdf_sample(&n, wi, u1, u2, out)) return false;
    float co, a, b;
    if (!same_side(c, out->wo, &co)) return false;
    out->weight = v3_scale(out->weight, shadow_term(c, co, &a, &b));
    return true;
}

bool normalmap_has_smooth(const bsdf_closure *c)
{
    bsdf_closure n = blendbsdf_nested(c, 0);
    return bsdf_has_smooth(&n);
}

/* value = G(cos_ob, cos_nb) f_n(wi, wo): the nested partials times G, and
 * G's own partials times f_n. */
static void scale_coordinates(bsdf_eval_d *d, const bsdf_eval_d *dn, float g)
{
    d->cos_i = v3_scale(dn->cos_i, g);
    d->cos_o = v3_scale(dn->cos_o, g);
    d->cos_io = v3_scale(dn->cos_io, g);
    d->tan_i = v3_scale(dn->tan_i, g);
    d->tan_o = v3_scale(dn->tan_o, g);
}

vec3 d_normalmap_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d)
{
    float co, dg_dco, dg_dcn;
    if (!same_side(c, wo, &co)) return v3s(0.0f);
    float g = shadow_term(c, co, &dg_dco, &dg_dcn);
    bsdf_closure n = blendbsdf_nested(c, 0);
    bsdf_eval_d dn;
    vec3 v = d_bsdf_eval(&n, wi, wo, &dn);
    scale_coordinates(d, &dn, g);
    d->cos_ob = v3_scale(v, dg_dco);
    d->cos_nb = v3_scale(v, dg_dcn);
    return v3_scale(v, g);
}

vec3 d_normalmap_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_eval_d *d)
{
    float co, dg_dco, dg_dcn;
    if (!same_side(c, rec->wo, &co)) return v3s(0.0f);
    float g = shadow_term(c, co, &dg_dco, &dg_dcn);
    bsdf_closure n = blendbsdf_nested(c, 0);
    bsdf_eval_d dn;
    vec3 v = d_bsdf_delta(&n, wi, rec, &dn);
    d->cos_i = v3_scale(dn.cos_i, g);
    d->cos_ob = v3_scale(v, dg_dco);
    d->cos_nb = v3_scale(v, dg_dcn);
    return v3_scale(v, g);
}

float normalmap_shadow_term(const bsdf_closure *c, float cos_ob, float *dg_dco, float *dg_dcn)
{
    return shadow_term(c, cos_ob, dg_dco, dg_dcn);
}

bool normalmap_same_side(const bsdf_closure *c, vec3 wo, float *cos_ob) { return same_side(c, wo, cos_ob); }

vec3 normalmap_local_normal(const scene *s, const bsdf *b, const tex_point *at)
{
    /* the texture holds (n + 1) / 2 */
    vec3 m = tparam_eval_at(s, &b->shading, at);
    return v3(2.0f * m.x - 1.0f, 2.0f * m.y - 1.0f, 2.0f * m.z - 1.0f);
}

/* raw = 2 m(uv) - 1 is linear in the texture's lookup: raw' = 2 (dm/du u' +
 * dm/dv v' + m_data'), and its adjoint goes to uv and to the texels. */
vec3 normalmap_local_normal_dot(const scene *s, const bsdf *b, const tex_point *at, vec2 uv_dot, const float *tex_dot)
{
    if (b->shading.tex == PN_NONE) return v3s(0.0f);
    const texture *t = &s->textures[b->shading.tex];
    vec3 du, dv;
    texture_eval_duv(t, at->uv, &du, &dv);
    vec3 r = v3_add(v3_scale(du, uv_dot.x), v3_scale(dv, uv_dot.y));
    if (tex_dot) r = v3_add(r, texture_eval_data_tangent(t, at->uv, tex_dot));
    return v3_scale(r, 2.0f);
}

void d_normalmap_local_normal(const scene *s, const bsdf *b, const tex_point *at, vec3 raw_bar, vec2 *uv_bar,
                              float *tex_grad)
{
    if (b->shading.tex == PN_NONE) return;
    const texture *t = &s->textures[b->shading.tex];
    vec3 a = v3_scale(raw_bar, 2.0f), du, dv;
    texture_eval_duv(t, at->uv, &du, &dv);
    uv_bar->x += v3_dot(a, du);
    uv_bar->y += v3_dot(a, dv);
    if (tex_grad) d_texture_eval_data(t, at->uv, a, tex_grad);
}
