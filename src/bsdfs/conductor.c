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
