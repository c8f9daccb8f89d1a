/* Rough dielectric interface (Walter et al. 2007, "Microfacet models for
 * refraction through rough surfaces"): microfacet reflection and refraction,
 * the lobe chosen by the Fresnel reflectance at the sampled microfacet;
 * transmitted radiance scaled by 1/eta^2 (Mitsuba 3 "roughdielectric",
 * radiance transport). Both sides of the surface are the same material seen
 * with eta or 1/eta. */
#include "bsdfs/fresnel.h"
#include "bsdfs/kinds.h"
#include "bsdfs/microfacet.h"

static microfacet distribution(const bsdf_closure *c)
{
    return microfacet_make(c->distribution, c->alpha, c->sample_visible);
}

/* Sampling distribution: without visible-normal sampling, Walter's widened
 * roughness alpha (1.2 - 0.2 sqrt|cos_i|) lowers the sample weights (eq. 30
 * discussion); visible sampling needs no such trick. */
static microfacet sampling_distribution(const bsdf_closure *c, float cos_i)
{
    float a = c->alpha;
    if (!c->sample_visible) a *= 1.2f - 0.2f * sqrtf(fminf(fabsf(cos_i), 1.0f));
    return microfacet_make(c->distribution, a, c->sample_visible);
}

/* The (generalised) half vector of wi, wo on the side of the macro normal,
 * with *reflect and *eta (eta_it for wi's side); *len = |h| and *sigma =
 * sign(h.z) before normalising (m = sigma h / len). False when undefined. */
static bool half_vector_ex(const bsdf_closure *c, vec3 wi, vec3 wo, bool *reflect, float *eta, vec3 *m,
                           float *len, float *sigma)
{
    *reflect = wi.z * wo.z > 0.0f;
    *eta = wi.z > 0.0f ? c->eta_rel : 1.0f / c->eta_rel;
    /* reflection: m ~ wi + wo; refraction: m ~ wi + eta wo (Walter eq. 16) */
    vec3 h = *reflect ? v3_add(wi, wo) : v3_fma(wi, wo, *eta);
    float l2 = v3_length2(h);
    if (!(l2 > 1e-14f)) return false;
    *len = sqrtf(l2);
    h = v3_scale(h, 1.0f / *len);
    *sigma = 1.0f;
    if (h.z < 0.0f) {
        h = v3_neg(h);
        *sigma = -1.0f;
    }
    *m = h;
    return h.z > 0.0f;
}

static bool half_vector(const bsdf_closure *c, vec3 wi, vec3 wo, bool *reflect, float *eta, vec3 *m)
{
    float len, sigma;
    return half_vector_ex(c, wi, wo, reflect, eta, m, &len, &sigma);
}

vec3 roughdielectric_eval(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    if (wi.z == 0.0f || wo.z == 0.0f || !(c->eta_rel > 0.0f)) return v3s(0.0f);
    bool reflect;
    float eta;
    vec3 m;
    if (!half_vector(c, wi, wo, &reflect, &eta, &m)) return v3s(0.0f);
    microfacet d = distribution(c);
    float D = microfacet_D(&d, m);
    if (D == 0.0f) return v3s(0.0f);
    float G = microfacet_G(&d, wi, wo, m); /* zero for wrong-sided microfacets */
    if (G == 0.0f) return v3s(0.0f);
    float dot_im = v3_dot(wi, m), dot_om = v3_dot(wo, m);
    float F = fresnel_dielectric(dot_im, c->eta_rel).F;
    if (reflect) /* f |cos_o| = F D G / (4 |cos_i|) */
        return v3_scale(c->specular_reflectance, F * D * G / (4.0f * fabsf(wi.z)));
    /* Walter eq. 21 times |cos_o|, times 1/eta^2 for radiance:
     * (1-F) D G eta^2 |wi.m| |wo.m| / (|cos_i| (wi.m + eta wo.m)^2) / eta^2 */
    float den = dot_im + eta * dot_om;
    float v = (1.0f - F) * D * G * fabsf(dot_im * dot_om) / (fabsf(wi.z) * den * den);
    return v3_scale(c->specular_transmittance, v);
}

/* Reflection: v = S F(wi.m) g; refraction: v = T (1 - F(wi.m)) g, where g
 * (d_microfacet_lobe) is D G W / |cos_i| with the generalised half vector of
 * the side's eta, and F is the dielectric Fresnel at wi.m, whose sign picks
 * the side (so arriving from below swaps eta). wi.m depends on cos_io only:
 * dF/dcos_io = dF/d(wi.m) d(wi.m)/dcos_io. dv/dS = F g, dv/dT = (1 - F) g. */
vec3 d_roughdielectric_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d)
{
    vec3 v = roughdielectric_eval(c, wi, wo);
    if (wi.z == 0.0f || wo.z == 0.0f || !(c->eta_rel > 0.0f)) return v;
    bool reflect;
    float eta, len, sigma;
    vec3 m;
    if (!half_vector_ex(c, wi, wo, &reflect, &eta, &m, &len, &sigma)) return v;
    microfacet md = distribution(c);
    microfacet_lobe_d g = d_microfacet_lobe(&md, wi, wo, m, sigma, len, reflect ? 1.0f : eta, reflect);
    if (g.value == 0.0f) return v;
    float dF;
    float F = d_fresnel_dielectric(v3_dot(wi, m), c->eta_rel, &dF);
    float K = reflect ? F : 1.0f - F, dK = (reflect ? dF : -dF) * g.dot_im_cos_io;
    vec3 s = reflect ? c->specular_reflectance : c->specular_transmittance;
    d->cos_i = v3_scale(s, K * g.cos_i);
    d->cos_o = v3_scale(s, K * g.cos_o);
    d->cos_io = v3_scale(s, K * g.cos_io + dK * g.value);
    d->alpha = v3_scale(s, K * g.alpha * microfacet_alpha_chain(c->alpha));
    if (reflect) d->specular_reflectance = v3s(K * g.value);
    else d->specular_transmittance = v3s(K * g.value);
    return v;
}

float roughdielectric_pdf(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    if (wi.z == 0.0f || wo.z == 0.0f || !(c->eta_rel > 0.0f)) return 0.0f;
    bool reflect;
    float eta;
    vec3 m;
    if (!half_vector(c, wi, wo, &reflect, &eta, &m)) return 0.0f;
    float dot_im = v3_dot(wi, m), dot_om = v3_dot(wo, m);
    /* the side checks that G1 makes in eval and sample */
    if (dot_im * wi.z <= 0.0f || dot_om * wo.z <= 0.0f) return 0.0f;
    float jac; /* d(omega_m) / d(omega_o), Walter eqs. 14 and 17 */
    if (reflect) {
        jac = 1.0f / (4.0f * fabsf(dot_om));
    } else {
        float den = dot_im + eta * dot_om;
        jac = eta * eta * fabsf(dot_om) / (den * den);
    }
    microfacet sd = sampling_distribution(c, wi.z);
    vec3 wi_up = wi.z > 0.0f ? wi : v3_neg(wi);
    float pdf_m = microfacet_pdf(&sd, wi_up, m);
    float F = fresnel_dielectric(dot_im, c->eta_rel).F;
    return pdf_m * (reflect ? F : 1.0f - F) * jac;
}

/* The sample for microfacet normal m (drawn with density pdf_m by the
 * sampling distribution): reflection when u1 < F(wi.m), else refraction. */
static bool sample_at(const bsdf_closure *c, vec3 wi, vec3 m, float pdf_m, float u1, bsdf_sample_rec *out)
{
    if (!(pdf_m > 0.0f)) return false;
    float dot_im = v3_dot(wi, m);
    if (dot_im * wi.z <= 0.0f) return false; /* back of the microfacet */
    fresnel_dielectric_result fr = fresnel_dielectric(dot_im, c->eta_rel);
    vec3 wo, scale;
    float pdf;
    bool reflect = u1 < fr.F;
    if (reflect) {
        wo = v3_reflect(wi, m);
        if (wo.z * wi.z <= 0.0f) return false;
        pdf = fr.F * pdf_m / (4.0f * fabsf(dot_im));
        scale = c->specular_reflectance;
        out->eta = 1.0f;
    } else {
        if (!(fr.F < 1.0f)) return false;
        /* refraction about m: wo = (eta_ti wi.m + cos_t) m - eta_ti wi */
        wo = v3_sub(v3_scale(m, dot_im * fr.eta_ti + fr.cos_t), v3_scale(wi, fr.eta_ti));
        if (wo.z * wi.z >= 0.0f) return false;
        float dot_om = v3_dot(wo, m);
        float den = dot_im + fr.eta_it * dot_om;
        if (!(den * den > 0.0f)) return false;
        pdf = (1.0f - fr.F) * pdf_m * fr.eta_it * fr.eta_it * fabsf(dot_om) / (den * den);
        scale = v3_scale(c->specular_transmittance, fr.eta_ti * fr.eta_ti);
        out->eta = fr.eta_it;
    }
    microfacet d = distribution(c);
    float w;
    if (c->sample_visible) {
        w = microfacet_G1(&d, wo, m); /* as for the rough conductor, the lobe choice cancels F */
    } else {
        /* D G |wi.m| / (pdf_m |cos_i|); sd differs from d (widened alpha) */
        w = microfacet_D(&d, m) * microfacet_G(&d, wi, wo, m) * fabsf(dot_im) / (pdf_m * fabsf(wi.z));
    }
    if (!(w > 0.0f) || !(pdf > 0.0f)) return false;
    out->wo = wo;
    out->pdf = pdf;
    out->weight = v3_scale(scale, w);
    out->delta = false;
    return true;
}

bool roughdielectric_sample(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out)
{
    if (wi.z == 0.0f || !isfinite(wi.z) || !(c->eta_rel > 0.0f)) return false;
    microfacet sd = sampling_distribution(c, wi.z);
    vec3 wi_up = wi.z > 0.0f ? wi : v3_neg(wi);
    float pdf_m;
    vec3 m = microfacet_sample(&sd, wi_up, u2, &pdf_m);
    return sample_at(c, wi, m, pdf_m, u1, out);
}

/* The antithetic pair: m as roughdielectric_sample draws it and its mirror
 * m' = (-m.x, -m.y, m.z), the same u1 choosing each one's lobe. Turning m by
 * pi about the normal is an involution T that keeps solid angle, so with p
 * the sampling density of m and K the integrand over m,
 *     G = (K(m) + K(m')) / (p(m) + p(m'))
 * has expectation int K (substitute m -> T m in the second half): sample k
 * is an ordinary sample, weight K / p, times share_k = p(m_k) / (p(m) +
 * p(m')). Where p is symmetric (Walter's sampling of D cos) both shares are
 * 1/2; visible-normal sampling gives them by its density at wi. */
bool roughdielectric_sample_pair(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec out[2],
                                 float share[2], bool ok[2])
{
    share[0] = share[1] = 0.0f;
    ok[0] = ok[1] = false;
    if (wi.z == 0.0f || !isfinite(wi.z) || !(c->eta_rel > 0.0f)) return false;
    microfacet sd = sampling_distribution(c, wi.z);
    vec3 wi_up = wi.z > 0.0f ? wi : v3_neg(wi);
    float pdf_m;
    vec3 m = microfacet_sample(&sd, wi_up, u2, &pdf_m);
    if (!(pdf_m > 0.0f)) return false;
    vec3 m2 = v3(-m.x, -m.y, m.z);
    float pdf_m2 = microfacet_pdf(&sd, wi_up, m2);
    float sum = pdf_m + pdf_m2;
    share[0] = pdf_m / sum;
    share[1] = pdf_m2 / sum;
    ok[0] = sample_at(c, wi, m, pdf_m, u1, &out[0]);
    ok[1] = sample_at(c, wi, m2, pdf_m2, u1, &out[1]);
    return ok[0] || ok[1];
}

/* The mirrored sample of a pair's second branch past its split: m drawn as
 * roughdielectric_sample draws it, turned by pi about the normal (m' = T m)
 * where the sampling density there is within a factor 2 of its density at
 * m, kept otherwise. The rule holds for m' exactly when it holds for m, so
 * the map T' is an involution that keeps solid angle and the sample's
 * density at T' m is p(m): its weight is K(T' m) / p(m), the ordinary
 * weight times p(m') / p(m) (1 for Walter's symmetric sampling; at most 2,
 * where an unrestricted mirror would divide by a vanishing p(m) near
 * grazing). The density for MIS stays the ordinary one at wo: the weights
 * still sum to 1 over the two strategies. */
bool roughdielectric_sample_mirrored(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out)
{
    if (wi.z == 0.0f || !isfinite(wi.z) || !(c->eta_rel > 0.0f)) return false;
    microfacet sd = sampling_distribution(c, wi.z);
    vec3 wi_up = wi.z > 0.0f ? wi : v3_neg(wi);
    float pdf_m;
    vec3 m = microfacet_sample(&sd, wi_up, u2, &pdf_m);
    if (!(pdf_m > 0.0f)) return false;
    vec3 m2 = v3(-m.x, -m.y, m.z);
    float pdf_m2 = microfacet_pdf(&sd, wi_up, m2);
    if (!(pdf_m2 >= 0.5f * pdf_m && pdf_m2 <= 2.0f * pdf_m)) return sample_at(c, wi, m, pdf_m, u1, out);
    if (!sample_at(c, wi, m2, pdf_m2, u1, out)) return false;
    if (pdf_m2 != pdf_m) out->weight = v3_scale(out->weight, pdf_m2 / pdf_m);
    return true;
}
