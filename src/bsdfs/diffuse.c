/* Lambertian diffuse reflection, f = R / pi, sampled with the cosine-weighted
 * hemisphere (Mitsuba 3 "diffuse"). */
#include "bsdfs/kinds.h"
#include "math/warp.h"

vec3 diffuse_eval(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    if (!(wi.z > 0.0f) || !(wo.z > 0.0f)) return v3s(0.0f);
    return v3_scale(c->reflectance, PN_INV_PI * wo.z);
}

/* v = R cos_o / pi: dv/dcos_o = R / pi, dv/dR = cos_o / pi; nothing else. */
vec3 d_diffuse_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d)
{
    if (!(wi.z > 0.0f) || !(wo.z > 0.0f)) return v3s(0.0f);
    d->cos_o = v3_scale(c->reflectance, PN_INV_PI);
    d->reflectance = v3s(PN_INV_PI * wo.z);
    return diffuse_eval(c, wi, wo);
}

float diffuse_pdf(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    (void)c;
    if (!(wi.z > 0.0f)) return 0.0f;
    return square_to_cosine_hemisphere_pdf(wo);
}

bool diffuse_sample(const bsdf_closure *c, vec3 wi, vec2 u2, bsdf_sample_rec *out)
{
    if (!(wi.z > 0.0f)) return false;
    vec3 wo = square_to_cosine_hemisphere(u2);
    float pdf = square_to_cosine_hemisphere_pdf(wo);
    if (!(pdf > 0.0f)) return false;
    out->wo = wo;
    out->pdf = pdf;
    out->weight = c->reflectance; /* (R/pi) cos / (cos/pi) */
    out->eta = 1.0f;
    out->delta = false;
    return true;
}
