/* Thin dielectric (Mitsuba 3 "thindielectric"): a slab too thin to resolve,
 * such as a window pane. Light either reflects in the mirror direction or
 * passes straight through (wo = -wi, no bending, no radiance scaling), with
 * the slab's reflectance summed over its internal bounces,
 * R = r + (1 - r)^2 r / (1 - r^2) = 2r / (1 + r), r the interface's Fresnel
 * reflectance at |cos_i| (the same from both sides: the slab is symmetric),
 * and transmittance 1 - R. Both lobes are deltas. */
#include "bsdfs/fresnel.h"
#include "bsdfs/kinds.h"

/* R = 2r / (1 + r) at |cos_i| and dR/dcos_i (signed with cos_i). */
static float slab_reflectance(const bsdf_closure *c, float cos_i, float *d_cos)
{
    float dr;
    float r = d_fresnel_dielectric(fabsf(cos_i), c->eta_rel, &dr);
    float den = 1.0f + r;
    if (d_cos) *d_cos = (cos_i < 0.0f ? -dr : dr) * 2.0f / (den * den);
    return 2.0f * r / den;
}

bool thindielectric_sample(const bsdf_closure *c, vec3 wi, float u1, bsdf_sample_rec *out)
{
    if (wi.z == 0.0f || !isfinite(wi.z)) return false;
    float R = slab_reflectance(c, wi.z, NULL);
    out->delta = true;
    out->eta = 1.0f;
    if (u1 < R) {
        out->wo = v3(-wi.x, -wi.y, wi.z);
        out->pdf = R;
        out->weight = c->specular_reflectance; /* R / R */
    } else {
        if (!(R < 1.0f)) return false; /* only reachable with u1 >= 1 */
        out->wo = v3_neg(wi);
        out->pdf = 1.0f - R;
        out->weight = c->specular_transmittance;
    }
    return true;
}

/* Reflection: value S R(cos_i); transmission: T (1 - R(cos_i)).
 * dv/dcos_i = +-S|T dR/dcos_i, dv/dS = R, dv/dT = 1 - R; the lobe is told
 * apart by the side of rec->wo. */
vec3 d_thindielectric_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_eval_d *d)
{
    if (wi.z == 0.0f || !isfinite(wi.z)) return v3s(0.0f);
    float dR;
    float R = slab_reflectance(c, wi.z, &dR);
    if (rec->wo.z * wi.z > 0.0f) {
        d->cos_i = v3_scale(c->specular_reflectance, dR);
        d->specular_reflectance = v3s(R);
    } else {
        d->cos_i = v3_scale(c->specular_transmittance, -dR);
        d->specular_transmittance = v3s(1.0f - R);
    }
    return v3_scale(rec->weight, rec->pdf);
}
