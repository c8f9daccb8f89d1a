/* Smooth plastic (Mitsuba 3 "plastic", after Weidlich & Wilkie 2007): a
 * smooth dielectric coating (delta reflection, Fresnel F) over a Lambertian
 * base whose light bounces between base and coating; the internal
 * reflections sum to the geometric series 1 / (1 - Fdr_int R) (nonlinear) or
 * are folded in as 1 / (1 - Fdr_int) (linear, Mitsuba's default). */
#include "bsdfs/fresnel.h"
#include "bsdfs/kinds.h"
#include "math/warp.h"

/* The diffuse lobe's f |cos_o| without the cos_o / pi:
 * R / (1 - Fdr_int [R]) (1 - F_i)(1 - F_o) / eta^2. */
static vec3 diffuse_part(const bsdf_closure *c, float cos_i, float cos_o)
{
    float eta = c->eta_rel;
    float fdr_int = fresnel_diffuse_reflectance(1.0f / eta);
    float f_i = fresnel_dielectric(cos_i, eta).F, f_o = fresnel_dielectric(cos_o, eta).F;
    vec3 r = c->reflectance;
    vec3 den = c->nonlinear ? v3_sub(v3s(1.0f), v3_scale(r, fdr_int)) : v3s(1.0f - fdr_int);
    vec3 diff = v3(den.x > 0.0f ? r.x / den.x : 0.0f, den.y > 0.0f ? r.y / den.y : 0.0f,
                   den.z > 0.0f ? r.z / den.z : 0.0f);
    return v3_scale(diff, (1.0f - f_i) * (1.0f - f_o) / (eta * eta));
}

float plastic_specular_probability(const bsdf_closure *c, float cos_theta_i)
{
    /* Mitsuba: steer by the Fresnel term and the mean reflectances,
     * p_s ~ F_i s / (s + d), p_d ~ (1 - F_i) d / (s + d) */
    float sw = plastic_specular_weight(c);
    float f_i = fresnel_dielectric(cos_theta_i, c->eta_rel).F;
    float ps = f_i * sw, pd = (1.0f - f_i) * (1.0f - sw);
    return ps + pd > 0.0f ? ps / (ps + pd) : 0.0f;
}

vec3 plastic_eval(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    if (!(wi.z > 0.0f) || !(wo.z > 0.0f) || !(c->eta_rel > 0.0f)) return v3s(0.0f);
    return v3_scale(diffuse_part(c, wi.z, wo.z), wo.z * PN_INV_PI);
}

/* v = R / den (1 - F_i)(1 - F_o) cos_o / (pi eta^2), den = 1 - Fdr_int R
 * (nonlinear) or 1 - Fdr_int: d(R/den)/dR = 1/den^2 (as den + Fdr_int R = 1)
 * or 1/den. dv/dcos_i = -(R/den) F_i' (1 - F_o) cos_o / (pi eta^2);
 * dv/dcos_o = (R/den) (1 - F_i) ((1 - F_o) - F_o' cos_o) / (pi eta^2).
 * The specular lobe is a delta (d_plastic_delta), so dv/dS = 0 here. */
vec3 d_plastic_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d)
{
    vec3 v = plastic_eval(c, wi, wo);
    if (!(wi.z > 0.0f) || !(wo.z > 0.0f) || !(c->eta_rel > 0.0f)) return v;
    float eta = c->eta_rel;
    float fdr_int = fresnel_diffuse_reflectance(1.0f / eta);
    float df_i, df_o;
    float f_i = d_fresnel_dielectric(wi.z, eta, &df_i), f_o = d_fresnel_dielectric(wo.z, eta, &df_o);
    float k = PN_INV_PI / (eta * eta);
    float diff[3], ddiff[3];
    for (int j = 0; j < 3; ++j) {
        float r = v3_get(c->reflectance, j);
        float den = c->nonlinear ? 1.0f - r * fdr_int : 1.0f - fdr_int;
        diff[j] = den > 0.0f ? r / den : 0.0f;
        ddiff[j] = den > 0.0f ? (c->nonlinear ? 1.0f / (den * den) : 1.0f / den) : 0.0f;
    }
    vec3 rd = v3(diff[0], diff[1], diff[2]);
    d->cos_i = v3_scale(rd, -df_i * (1.0f - f_o) * wo.z * k);
    d->cos_o = v3_scale(rd, (1.0f - f_i) * ((1.0f - f_o) - df_o * wo.z) * k);
    d->reflectance = v3_scale(v3(ddiff[0], ddiff[1], ddiff[2]), (1.0f - f_i) * (1.0f - f_o) * wo.z * k);
    return v;
}

float plastic_pdf(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    if (!(wi.z > 0.0f) || !(wo.z > 0.0f) || !(c->eta_rel > 0.0f)) return 0.0f;
    return (1.0f - plastic_specular_probability(c, wi.z)) * square_to_cosine_hemisphere_pdf(wo);
}

bool plastic_sample(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out)
{
    if (!(wi.z > 0.0f) || !(c->eta_rel > 0.0f)) return false;
    float ps = plastic_specular_probability(c, wi.z);
    out->eta = 1.0f;
    if (u1 < ps) {
        float f_i = fresnel_dielectric(wi.z, c->eta_rel).F;
        out->wo = v3(-wi.x, -wi.y, wi.z);
        out->pdf = ps;
        out->weight = v3_scale(c->specular_reflectance, f_i / ps);
        out->delta = true;
        return true;
    }
    float pd = 1.0f - ps;
    vec3 wo = square_to_cosine_hemisphere(u2);
    if (!(wo.z > 0.0f) || !(pd > 0.0f)) return false;
    out->wo = wo;
    out->pdf = pd * square_to_cosine_hemisphere_pdf(wo);
    out->weight = v3_scale(diffuse_part(c, wi.z, wo.z), 1.0f / pd); /* cos/pi cancels */
    out->delta = false;
    return true;
}

/* The specular lobe's value is S F(cos_i) (weight S F / p_s, probability
 * p_s): dv/dcos_i = S dF/dcos_i, dv/dS = F. The diffuse reflectance only
 * steers p_s, which cancels. */
vec3 d_plastic_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_eval_d *d)
{
    if (!(wi.z > 0.0f) || !(c->eta_rel > 0.0f)) return v3s(0.0f);
    float dF;
    float F = d_fresnel_dielectric(wi.z, c->eta_rel, &dF);
    d->cos_i = v3_scale(c->specular_reflectance, dF);
    d->specular_reflectance = v3s(F);
    return v3_scale(rec->weight, rec->pdf);
}
