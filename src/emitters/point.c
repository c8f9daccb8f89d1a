/* Point light (Mitsuba 3 `point`): intensity (W/sr) radiated equally in all
 * directions from `position`. A delta in position: pdf 1, and the weight is the
 * irradiance at the reference point, intensity / dist^2 (inverse square law). */
#include "emitters/kinds.h"

void position_light_sample(vec3 position, vec3 ref, vec3 weight, emitter_sample *out)
{
    vec3 d = v3_sub(position, ref);
    float dist = v3_length(d);
    out->wi = v3_scale(d, 1.0f / dist);
    out->dist = dist;
    out->p = position;
    out->n = v3s(0.0f); /* a point has no normal */
    out->pdf = 1.0f;
    out->delta = true;
    out->weight = weight;
    out->prim = 0; /* no shape point */
    out->bary = out->uv = v2(0.0f, 0.0f);
}

bool point_sample_direction(const emitter *e, vec3 ref, emitter_sample *out)
{
    float dist2 = v3_length2(v3_sub(e->position, ref));
    if (!(dist2 > 0.0f)) return false;
    position_light_sample(e->position, ref, v3_scale(e->intensity, 1.0f / dist2), out);
    return true;
}

/* weight = I / dist^2: grad = 2 I (x_L - ref) / dist^4 */
bool point_delta_light(const emitter *e, vec3 ref, bool partials, delta_light *out)
{
    vec3 d = v3_sub(e->position, ref);
    float dist2 = v3_length2(d);
    if (!(dist2 > 0.0f)) return false;
    float k = 1.0f / dist2;
    out->weight = v3_scale(e->intensity, k);
    out->intensity_factor = v3s(k);
    if (partials) {
        vec3 gk = v3_scale(d, 2.0f * k * k);
        out->grad[0] = v3_scale(gk, e->intensity.x);
        out->grad[1] = v3_scale(gk, e->intensity.y);
        out->grad[2] = v3_scale(gk, e->intensity.z);
    }
    return true;
}
