/* Rough plastic (Mitsuba 3 "roughplastic"): a rough dielectric coating over
 * a Lambertian base. The coating reflects by Torrance-Sparrow microfacet
 * theory with the dielectric Fresnel term,
 *   f_s |cos_o| = S F(wi.m) D(m) G(wi, wo, m) / (4 cos_i),
 * and the base's light leaves through it attenuated, on the way in and out,
 * by the coating's directional transmittance t(cos), with the internal
 * reflections folded into 1 / (1 - Fdr_int [R]) as for the smooth plastic:
 *   f_d |cos_o| = R / (1 - Fdr_int [R]) t(cos_i) t(cos_o) cos_o / (pi eta^2).
 * t and Fdr_int depend on the roughness and eta only. As in Mitsuba they are
 * computed once: t at 64 cosines in [0, 1] (interpolated linearly between
 * them) as the expectation over visible normals m of (1 - F(wi.m)) G1(wt, m)
 * for the refracted direction wt, and Fdr_int as twice the mean over the
 * same 64 cosines of mu times the reflectance seen from inside,
 * E_m[F(wi.m, 1/eta) G1(wo, m)]; both expectations by a Gauss-Legendre
 * product rule over the visible-normal sampling square (32 x 32 nodes when
 * eta > 1, 128 x 128 otherwise). */
#include <math.h>

#include "bsdfs/fresnel.h"
#include "bsdfs/kinds.h"
#include "bsdfs/microfacet.h"
#include "math/warp.h"

/* ---- the coating's tables ------------------------------------------------- */

/* The n Gauss-Legendre nodes and weights on [-1, 1]: the roots of the
 * Legendre polynomial P_n by Newton's method from Tricomi's estimate, and
 * w = 2 / ((1 - x^2) P_n'(x)^2). n <= 128. */
static void gauss_legendre(int n, double *x, double *w)
{
    for (int i = 0; i < n; ++i) {
        double z = cos(3.14159265358979323846 * ((double)i + 0.75) / ((double)n + 0.5)), dp = 1.0;
        for (int it = 0; it < 100; ++it) {
            /* P_n(z) and P_n'(z) by the three-term recurrence */
            double p0 = 1.0, p1 = z;
            for (int k = 2; k <= n; ++k) {
                double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            dp = n * (z * p1 - p0) / (z * z - 1.0);
            double step = p1 / dp;
            z -= step;
            if (fabs(step) < 1e-15) break;
        }
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
}

/* E over visible normals m of wi (cos_theta_i = mu) of the coating's
 * reflectance F(wi.m) G1(wo, m) (transmit = false, eta as given) or
 * transmittance (1 - F(wi.m)) G1(wt, m) (transmit = true). */
static double coating_expectation(const microfacet *d, double mu, float eta, bool transmit, int n,
                                  const double *x, const double *w)
{
    vec3 wi = v3((float)sqrt(fmax(0.0, 1.0 - mu * mu)), 0.0f, (float)mu);
    /* Beckmann's x slope (a Newton solve) depends on u.x alone: solved once
     * per row, and the y slopes once per column; the normals are
     * microfacet_sample's, bit for bit */
    bool beckmann = d->kind == MICROFACET_BECKMANN && d->sample_visible;
    vec3 ws = microfacet_stretch(d->alpha, wi);
    beckmann_visible_frame f = beckmann_visible_frame_of(ws);
    float sy[128];
    if (beckmann)
        for (int b = 0; b < n; ++b) sy[b] = beckmann_visible_sy((float)(0.5 * x[b] + 0.5));
    double sum = 0.0;
    for (int a = 0; a < n; ++a) {
        float sx = beckmann ? beckmann_visible_sx(f, (float)(0.5 * x[a] + 0.5)) : 0.0f;
        for (int b = 0; b < n; ++b) {
            vec2 u = v2((float)(0.5 * x[a] + 0.5), (float)(0.5 * x[b] + 0.5));
            float pdf_m;
            vec3 m = beckmann ? beckmann_visible_normal(d->alpha, f, sx, sy[b]) : microfacet_sample(d, wi, u, &pdf_m);
            float im = v3_dot(wi, m);
            fresnel_dielectric_result fr = fresnel_dielectric(im, eta);
            double value;
            if (!transmit) {
                vec3 wo = v3_reflect(wi, m);
                value = wo.z > 0.0f && wi.z > 0.0f ? (double)(fr.F * microfacet_G1(d, wo, m)) : 0.0;
            } else {
                /* wt = -eta_ti wi + (eta_ti (wi.m) + cos_t) m, cos_t < 0 from outside */
                vec3 wt = v3_add(v3_scale(wi, -fr.eta_ti), v3_scale(m, im * fr.eta_ti + fr.cos_t));
                value = wt.z * wi.z < 0.0f ? (double)((1.0f - fr.F) * microfacet_G1(d, wt, m)) : 0.0;
            }
            sum += value * w[a] * w[b] * 0.25;
        }
    }
    return sum;
}

void roughplastic_precompute(bsdf *b)
{
    float eta = b->ext_ior > 0.0f ? b->int_ior / b->ext_ior : b->int_ior;
    float alpha = b->alpha.value.x > PN_MIN_ALPHA ? b->alpha.value.x : PN_MIN_ALPHA;
    /* the expectations are over visible normals whatever b->sample_visible says */
    microfacet d = microfacet_make(b->distribution, alpha, true);
    double x[128], w[128];
    int n_out = eta > 1.0f ? 32 : 128, n_in = 1.0f / eta > 1.0f ? 32 : 128;
    gauss_legendre(n_out, x, w);
    for (int i = 0; i < PN_ROUGH_TRANSMITTANCE_RES; ++i) {
        double mu = fmax(1e-6, (double)i / (PN_ROUGH_TRANSMITTANCE_RES - 1));
        b->rough_transmittance[i] = (float)coating_expectation(&d, mu, eta, true, n_out, x, w);
    }
    gauss_legendre(n_in, x, w);
    double sum = 0.0;
    for (int i = 0; i < PN_ROUGH_TRANSMITTANCE_RES; ++i) {
        double mu = fmax(1e-6, (double)i / (PN_ROUGH_TRANSMITTANCE_RES - 1));
        sum += coating_expectation(&d, mu, 1.0f / eta, false, n_in, x, w) * mu;
    }
    b->rough_internal_reflectance = (float)(2.0 * sum / PN_ROUGH_TRANSMITTANCE_RES);
}

/* t(cos) by linear interpolation in the table, and dt/dcos (the slope of
 * the segment; the table's knots are where t is not differentiable). */
static float transmittance(const bsdf_closure *c, float cos_theta, float *d_cos)
{
    const int last = PN_ROUGH_TRANSMITTANCE_RES - 1;
    float x = fminf(fmaxf(cos_theta, 0.0f), 1.0f) * (float)last;
    int i = (int)x;
    i = i < last - 1 ? i : last - 1;
    float v0 = c->rough_t[i], v1 = c->rough_t[i + 1];
    if (d_cos) *d_cos = (v1 - v0) * (float)last;
    return v0 + (v1 - v0) * (x - (float)i);
}

static microfacet distribution(const bsdf_closure *c)
{
    return microfacet_make(c->distribution, c->alpha, c->sample_visible);
}

/* Probability of sampling the coating's lobe, as Mitsuba: (1 - t_i) s over
 * (1 - t_i) s + t_i (1 - s), s = plastic_specular_weight. */
static float specular_probability(const bsdf_closure *c, float cos_theta_i)
{
    float sw = plastic_specular_weight(c);
    float t_i = transmittance(c, cos_theta_i, NULL);
    float ps = (1.0f - t_i) * sw, pd = t_i * (1.0f - sw);
    return ps + pd > 0.0f ? ps / (ps + pd) : 0.0f;
}

/* R / (1 - Fdr_int [R]) per channel, and its derivative in R. */
static vec3 base_albedo(const bsdf_closure *c, vec3 *d_r)
{
    float out[3], dout[3];
    for (int j = 0; j < 3; ++j) {
        float r = v3_get(c->reflectance, j);
        float den = c->nonlinear ? 1.0f - r * c->rough_fdr_int : 1.0f - c->rough_fdr_int;
        out[j] = den > 0.0f ? r / den : 0.0f;
        dout[j] = den > 0.0f ? (c->nonlinear ? 1.0f / (den * den) : 1.0f / den) : 0.0f;
    }
    if (d_r) *d_r = v3(dout[0], dout[1], dout[2]);
    return v3(out[0], out[1], out[2]);
}

vec3 roughplastic_eval(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    if (!(wi.z > 0.0f) || !(wo.z > 0.0f) || !(c->eta_rel > 0.0f)) return v3s(0.0f);
    vec3 m = v3_normalize(v3_add(wi, wo));
    microfacet d = distribution(c);
    vec3 v = v3s(0.0f);
    float D = microfacet_D(&d, m);
    if (D > 0.0f) {
        float F = fresnel_dielectric(v3_dot(wi, m), c->eta_rel).F;
        float G = microfacet_G(&d, wi, wo, m);
        v = v3_scale(c->specular_reflectance, F * D * G / (4.0f * wi.z));
    }
    float k = transmittance(c, wi.z, NULL) * transmittance(c, wo.z, NULL) * wo.z * PN_INV_PI /
              (c->eta_rel * c->eta_rel);
    return v3_add(v, v3_scale(base_albedo(c, NULL), k));
}

/* Coating: v_s = S F(wi.m) g, g = D G / (4 cos_i) with d_microfacet_lobe's
 * partials, wi.m a function of cos_io alone (as roughconductor's):
 *   dv_s/dx = S (F dg/dx + g dF/d(wi.m) d(wi.m)/dx),  dv_s/dS = F g.
 * Base: v_d = A t_i t_o cos_o kappa, A = R / (1 - Fdr_int [R]), kappa =
 * 1 / (pi eta^2): dv_d/dcos_i = A t_i' t_o cos_o kappa, dv_d/dcos_o =
 * A t_i (t_o' cos_o + t_o) kappa, dv_d/dR = A' t_i t_o cos_o kappa.
 * The roughness is not a parameter here (the tables depend on it). */
vec3 d_roughplastic_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d)
{
    vec3 v = roughplastic_eval(c, wi, wo);
    if (!(wi.z > 0.0f) || !(wo.z > 0.0f) || !(c->eta_rel > 0.0f)) return v;
    vec3 h = v3_add(wi, wo);
    float len = v3_length(h);
    vec3 m = v3_normalize(h);
    microfacet md = distribution(c);
    microfacet_lobe_d g = d_microfacet_lobe(&md, wi, wo, m, 1.0f, len, 1.0f, true);
    if (g.value != 0.0f) {
        float dF;
        float F = d_fresnel_dielectric(v3_dot(wi, m), c->eta_rel, &dF);
        vec3 S = c->specular_reflectance;
        d->cos_i = v3_scale(S, F * g.cos_i);
        d->cos_o = v3_scale(S, F * g.cos_o);
        d->cos_io = v3_scale(S, F * g.cos_io + g.value * dF * g.dot_im_cos_io);
        d->specular_reflectance = v3s(F * g.value);
    }
    float dt_i, dt_o;
    float t_i = transmittance(c, wi.z, &dt_i), t_o = transmittance(c, wo.z, &dt_o);
    float kappa = PN_INV_PI / (c->eta_rel * c->eta_rel);
    vec3 dA;
    vec3 A = base_albedo(c, &dA);
    d->cos_i = v3_add(d->cos_i, v3_scale(A, dt_i * t_o * wo.z * kappa));
    d->cos_o = v3_add(d->cos_o, v3_scale(A, t_i * (dt_o * wo.z + t_o) * kappa));
    d->reflectance = v3_scale(dA, t_i * t_o * wo.z * kappa);
    return v;
}

float roughplastic_pdf(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    if (!(wi.z > 0.0f) || !(wo.z > 0.0f) || !(c->eta_rel > 0.0f)) return 0.0f;
    float ps = specular_probability(c, wi.z);
    vec3 m = v3_normalize(v3_add(wi, wo));
    float dot_om = v3_dot(wo, m);
    microfacet d = distribution(c);
    float p_spec = dot_om > 0.0f ? microfacet_pdf(&d, wi, m) / (4.0f * dot_om) : 0.0f;
    return ps * p_spec + (1.0f - ps) * square_to_cosine_hemisphere_pdf(wo);
}

bool roughplastic_sample(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out)
{
    if (!(wi.z > 0.0f) || !(c->eta_rel > 0.0f)) return false;
    float ps = specular_probability(c, wi.z);
    vec3 wo;
    if (u1 < ps) {
        microfacet d = distribution(c);
        float pdf_m;
        vec3 m = microfacet_sample(&d, wi, u2, &pdf_m);
        if (!(pdf_m > 0.0f)) return false;
        wo = v3_reflect(wi, m);
    } else {
        wo = square_to_cosine_hemisphere(u2);
    }
    if (!(wo.z > 0.0f)) return false;
    float pdf = roughplastic_pdf(c, wi, wo);
    if (!(pdf > 0.0f)) return false;
    out->wo = wo;
    out->pdf = pdf;
    out->weight = v3_scale(roughplastic_eval(c, wi, wo), 1.0f / pdf);
    out->eta = 1.0f;
    out->delta = false;
    return true;
}
