/* Smooth conductor: a perfect mirror weighted by the conductor Fresnel
 * reflectance of the complex IOR eta + ik (Mitsuba 3 "conductor"). */
#include "bsdfs/fresnel.h"
#include "bsdfs/kinds.h"

bool conductor_sample(const bsdf_closure *c, vec3 wi, bsdf_sample_rec *out)
{
    if (!(wi.z > 0.0f)) return false;
    out->wo = v3(-wi.x, -wi.y, wi.z);
    out->pdf = 1.0f;
    out->weight = v3_mul(c->specular_reflectance, fresnel_conductor_rgb(wi.z, c->eta, c->k));
    out->eta = 1.0f;
    out->delta = true;
    return true;
}

/* The mirror lobe's value is S F(cos_i; eta, k) (weight S F, probability 1):
 * dv/dcos_i = S dF/dcos_i, dv/deta = S dF/deta, dv/dk = S dF/dk, dv/dS = F. */
vec3 d_conductor_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_eval_d *d)
{
    if (!(wi.z > 0.0f)) return v3s(0.0f);
    vec3 dF_dc, dF_de, dF_dk;
    vec3 F = d_fresnel_conductor_rgb(wi.z, c->eta, c->k, &dF_dc, &dF_de, &dF_dk);
    d->cos_i = v3_mul(c->specular_reflectance, dF_dc);
    d->eta = v3_mul(c->specular_reflectance, dF_de);
    d->k = v3_mul(c->specular_reflectance, dF_dk);
    d->specular_reflectance = F;
    return v3_scale(rec->weight, rec->pdf);
}
