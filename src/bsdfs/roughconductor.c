/* Rough conductor: Torrance-Sparrow microfacet reflection
 * f = F(wi.m) D(m) G(wi, wo, m) / (4 cos_i cos_o), with the conductor Fresnel
 * at the microfacet (Walter et al. 2007; Mitsuba 3 "roughconductor"). */
#include "bsdfs/fresnel.h"
#include "bsdfs/kinds.h"
#include "bsdfs/microfacet.h"
#include "bsdfs/microfacet_aniso.h"

static microfacet distribution(const bsdf_closure *c)
{
    return microfacet_make(c->distribution, c->alpha, c->sample_visible);
}

/* ---- anisotropic roughness (alpha_u along the frame's s, alpha_v along t) ---- */
static microfacet_aniso distribution_aniso(const bsdf_closure *c)
{
    return microfacet_aniso_make(c->distribution, c->alpha, c->alpha_v, c->sample_visible);
}

static vec3 aniso_eval(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    vec3 m = v3_normalize(v3_add(wi, wo));
    microfacet_aniso d = distribution_aniso(c);
    float D = microfacet_aniso_D(&d, m);
    if (D == 0.0f) return v3s(0.0f);
    float G = microfacet_aniso_G1(&d, wi, m) * microfacet_aniso_G1(&d, wo, m);
    vec3 F = fresnel_conductor_rgb(v3_dot(wi, m), c->eta, c->k);
    return v3_scale(v3_mul(c->specular_reflectance, F), D * G / (4.0f * wi.z));
}

/* The lobe g = D G1(wi)/cos_i G1(wo) / 4 as a function of the coordinates
 * cos_i, cos_o, cos_io, tan_i, tan_o (bsdf_eval_d) and the roughnesses,
 * evaluated on dual numbers (valued at the primal's |wi + wo| and m.y^2,
 * which the coordinates would give with fewer digits); then v = S F(wi.m) g with wi.m = len/2,
 * len = sqrt(2 + 2 cos_io), so d(wi.m)/dcos_io = 1/(2 len). */
static vec3 d_aniso_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d)
{
    microfacet_aniso md = distribution_aniso(c);
    dual ci = dual_var(wi.z, DUAL_CI), co = dual_var(wo.z, DUAL_CO), cio = dual_var(v3_dot(wi, wo), DUAL_CIO);
    dual ti = dual_var(wi.x, DUAL_TI), to = dual_var(wo.x, DUAL_TO);
    dual au = dual_var(md.au, DUAL_AU), av = dual_var(md.av, DUAL_AV);
    /* len = sqrt(2 + 2 cos_io), valued as |wi + wo|: near back-scattering 1 + cos_io
     * keeps few digits of a float dot product */
    float lv = v3_length(v3_add(wi, wo));
    if (!(lv > 0.0f)) return aniso_eval(c, wi, wo);
    dual len = dual_apply(cio, lv, 1.0f / lv);
    dual mz = dual_div(dual_add(ci, co), len), mx = dual_div(dual_add(ti, to), len);
    vec3 m = v3_normalize(v3_add(wi, wo));
    dual D = aniso_D_dual(md.kind, mx, mz, au, av, m.y * m.y);
    if (D.v == 0.0f) return aniso_eval(c, wi, wo);
    dual g = dual_mul(dual_mul(D, aniso_G1_dual(md.kind, ci, ti, au, av, wi.y * wi.y, true)),
                      aniso_G1_dual(md.kind, co, to, au, av, wo.y * wo.y, false));
    g = dual_scale(g, 0.25f);
    vec3 dF_dc, dF_de, dF_dk;
    vec3 F = d_fresnel_conductor_rgb(0.5f * len.v, c->eta, c->k, &dF_dc, &dF_de, &dF_dk);
    vec3 S = c->specular_reflectance, SF = v3_mul(S, F);
    d->cos_i = v3_scale(SF, g.d[DUAL_CI]);
    d->cos_o = v3_scale(SF, g.d[DUAL_CO]);
    d->cos_io = v3_add(v3_scale(SF, g.d[DUAL_CIO]), v3_scale(v3_mul(S, dF_dc), g.v * len.d[DUAL_CIO] * 0.5f));
    d->tan_i = v3_scale(SF, g.d[DUAL_TI]);
    d->tan_o = v3_scale(SF, g.d[DUAL_TO]);
    d->alpha = v3_scale(SF, g.d[DUAL_AU] * microfacet_alpha_chain(c->alpha));
    d->alpha_v = v3_scale(SF, g.d[DUAL_AV] * microfacet_alpha_chain(c->alpha_v));
    d->specular_reflectance = v3_scale(F, g.v);
    d->eta = v3_scale(v3_mul(S, dF_de), g.v);
    d->k = v3_scale(v3_mul(S, dF_dk), g.v);
    return aniso_eval(c, wi, wo);
}

static float aniso_pdf(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    vec3 m = v3_normalize(v3_add(wi, wo));
    float dot_om = v3_dot(wo, m);
    if (!(dot_om > 0.0f)) return 0.0f;
    microfacet_aniso d = distribution_aniso(c);
    return microfacet_aniso_pdf(&d, wi, m) / (4.0f * dot_om);
}

static bool aniso_sample(const bsdf_closure *c, vec3 wi, vec2 u2, bsdf_sample_rec *out)
{
    microfacet_aniso d = distribution_aniso(c);
    float pdf_m;
    vec3 m = microfacet_aniso_sample(&d, wi, u2, &pdf_m);
    float dot_im = v3_dot(wi, m);
    if (!(pdf_m > 0.0f) || !(dot_im > 0.0f)) return false;
    vec3 wo = v3_reflect(wi, m);
    if (!(wo.z > 0.0f)) return false;
    float w;
    if (d.sample_visible)
        w = microfacet_aniso_G1(&d, wo, m);
    else
        w = microfacet_aniso_G1(&d, wi, m) * microfacet_aniso_G1(&d, wo, m) * dot_im / (wi.z * m.z);
    if (!(w > 0.0f)) return false;
    vec3 F = fresnel_conductor_rgb(dot_im, c->eta, c->k);
    out->wo = wo;
    out->pdf = pdf_m / (4.0f * dot_im);
    out->weight = v3_scale(v3_mul(c->specular_reflectance, F), w);
    out->eta = 1.0f;
    out->delta = false;
    return true;
}

vec3 roughconductor_eval(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    if (!(wi.z > 0.0f) || !(wo.z > 0.0f)) return v3s(0.0f);
    if (c->anisotropic) return aniso_eval(c, wi, wo);
    vec3 m = v3_normalize(v3_add(wi, wo));
    microfacet d = distribution(c);
    float D = microfacet_D(&d, m);
    if (D == 0.0f) return v3s(0.0f);
    float G = microfacet_G(&d, wi, wo, m);
    vec3 F = fresnel_conductor_rgb(v3_dot(wi, m), c->eta, c->k);
    /* f |cos_o| = F D G / (4 cos_i) */
    return v3_scale(v3_mul(c->specular_reflectance, F), D * G / (4.0f * wi.z));
}

/* v = S F(wi.m) g with g = D G / (4 cos_i) (d_microfacet_lobe has g's
 * partials; m = (wi + wo)/|wi + wo|, so wi.m = |wi + wo|/2 depends on cos_io
 * only). Product rule: dv/dx = S (F dg/dx + g dF/d(wi.m) d(wi.m)/dx) for the
 * coordinates, S F dg/dalpha, S g dF/deta, S g dF/dk, and dv/dS = F g. */
vec3 d_roughconductor_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d)
{
    if (!(wi.z > 0.0f) || !(wo.z > 0.0f)) return v3s(0.0f);
    if (c->anisotropic) return d_aniso_eval(c, wi, wo, d);
    vec3 h = v3_add(wi, wo);
    float len = v3_length(h);
    vec3 m = v3_normalize(h);
    microfacet md = distribution(c);
    microfacet_lobe_d g = d_microfacet_lobe(&md, wi, wo, m, 1.0f, len, 1.0f, true);
    if (g.value == 0.0f) return roughconductor_eval(c, wi, wo);
    vec3 dF_dc, dF_de, dF_dk;
    vec3 F = d_fresnel_conductor_rgb(v3_dot(wi, m), c->eta, c->k, &dF_dc, &dF_de, &dF_dk);
    vec3 SF = v3_mul(c->specular_reflectance, F);
    d->cos_i = v3_scale(SF, g.cos_i);
    d->cos_o = v3_scale(SF, g.cos_o);
    d->cos_io = v3_add(v3_scale(SF, g.cos_io),
                       v3_scale(v3_mul(c->specular_reflectance, dF_dc), g.value * g.dot_im_cos_io));
    d->alpha = v3_scale(SF, g.alpha * microfacet_alpha_chain(c->alpha));
    d->specular_reflectance = v3_scale(F, g.value);
    d->eta = v3_scale(v3_mul(c->specular_reflectance, dF_de), g.value);
    d->k = v3_scale(v3_mul(c->specular_reflectance, dF_dk), g.value);
    return roughconductor_eval(c, wi, wo);
}

float roughconductor_pdf(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    if (!(wi.z > 0.0f) || !(wo.z > 0.0f)) return 0.0f;
    if (c->anisotropic) return aniso_pdf(c, wi, wo);
    vec3 m = v3_normalize(v3_add(wi, wo));
    float dot_om = v3_dot(wo, m);
    if (!(dot_om > 0.0f)) return 0.0f;
    microfacet d = distribution(c);
    /* reflection Jacobian d(omega_m)/d(omega_o) = 1 / (4 wo.m) */
    return microfacet_pdf(&d, wi, m) / (4.0f * dot_om);
}

bool roughconductor_sample(const bsdf_closure *c, vec3 wi, vec2 u2, bsdf_sample_rec *out)
{
    if (!(wi.z > 0.0f)) return false;
    if (c->anisotropic) return aniso_sample(c, wi, u2, out);
    microfacet d = distribution(c);
    float pdf_m;
    vec3 m = microfacet_sample(&d, wi, u2, &pdf_m);
    float dot_im = v3_dot(wi, m);
    if (!(pdf_m > 0.0f) || !(dot_im > 0.0f)) return false;
    vec3 wo = v3_reflect(wi, m);
    if (!(wo.z > 0.0f)) return false;
    float w;
    if (d.sample_visible)
        w = microfacet_G1(&d, wo, m); /* D G1(wi) G1(wo) / (4 cos_i) over D G1(wi) / (4 cos_i) */
    else
        w = microfacet_G(&d, wi, wo, m) * dot_im / (wi.z * m.z); /* pdf_m = D cos_m */
    if (!(w > 0.0f)) return false;
    vec3 F = fresnel_conductor_rgb(dot_im, c->eta, c->k);
    out->wo = wo;
    out->pdf = pdf_m / (4.0f * dot_im);
    out->weight = v3_scale(v3_mul(c->specular_reflectance, F), w);
    out->eta = 1.0f;
    out->delta = false;
    return true;
}
