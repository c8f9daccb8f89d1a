/* Smooth dielectric interface: Fresnel-weighted choice between the mirror
 * direction and the Snell refraction; radiance crossing the interface is
 * scaled by 1/eta^2 (radiance transport, as Mitsuba 3 "dielectric"). */
#include "bsdfs/fresnel.h"
#include "bsdfs/kinds.h"

bool dielectric_sample(const bsdf_closure *c, vec3 wi, float u1, bsdf_sample_rec *out)
{
    if (wi.z == 0.0f || !isfinite(wi.z)) return false;
    fresnel_dielectric_result fr = fresnel_dielectric(wi.z, c->eta_rel);
    out->delta = true;
    if (u1 < fr.F) {
        out->wo = v3(-wi.x, -wi.y, wi.z);
        out->pdf = fr.F;
        out->weight = c->specular_reflectance; /* F / F */
        out->eta = 1.0f;
    } else {
        if (!(fr.F < 1.0f)) return false; /* only reachable with u1 >= 1 */
        /* wo = -eta_ti wi_tangential + cos_t n */
        out->wo = v3(-fr.eta_ti * wi.x, -fr.eta_ti * wi.y, fr.cos_t);
        out->pdf = 1.0f - fr.F;
        out->weight = v3_scale(c->specular_transmittance, fr.eta_ti * fr.eta_ti); /* (1-F)/(1-F) / eta^2 */
        out->eta = fr.eta_it;
    }
    return true;
}

/* Reflection: value S F(cos_i) (weight S, probability F); refraction:
 * T (1 - F(cos_i)) / eta_it^2 (weight T / eta_it^2, probability 1 - F). F
 * depends on |cos_i| with the side's eta (d_fresnel_dielectric folds in the
 * sign), and eta_it is constant on each side, so dv/dcos_i = +-S|T dF/dcos_i
 * (/ eta_it^2), dv/dS = F, dv/dT = (1 - F) / eta_it^2. The sampled lobe is
 * told apart by the side of rec->wo. */
vec3 d_dielectric_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_eval_d *d)
{
    if (wi.z == 0.0f || !isfinite(wi.z)) return v3s(0.0f);
    float dF;
    float F = d_fresnel_dielectric(wi.z, c->eta_rel, &dF);
    if (rec->wo.z * wi.z > 0.0f) {
        d->cos_i = v3_scale(c->specular_reflectance, dF);
        d->specular_reflectance = v3s(F);
    } else {
        float inv_eta = wi.z > 0.0f ? 1.0f / c->eta_rel : c->eta_rel; /* eta_ti */
        float s = inv_eta * inv_eta;
        d->cos_i = v3_scale(c->specular_transmittance, -dF * s);
        d->specular_transmittance = v3s((1.0f - F) * s);
    }
    return v3_scale(rec->weight, rec->pdf);
}
