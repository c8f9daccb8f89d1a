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
