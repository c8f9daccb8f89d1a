/* Directional light (Mitsuba 3 `directional`): irradiance (W/m^2 on a surface
 * facing the light) arriving along `direction`, the direction the light
 * travels. A delta in direction: pdf 1, weight = irradiance. */
#include "emitters/kinds.h"

bool directional_sample_direction(const emitter *e, vec3 ref, emitter_sample *out)
{
    vec3 wi = v3_neg(v3_normalize(e->direction));
    if (v3_is_zero(wi)) return false;
    out->wi = wi;
    out->dist = INFINITY;
    out->p = ref;
    out->n = v3_neg(wi);
    out->pdf = 1.0f;
    out->delta = true;
    out->weight = e->irradiance;
    out->prim = 0; /* no shape point */
    out->bary = out->uv = v2(0.0f, 0.0f);
    return true;
}
