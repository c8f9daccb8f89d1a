/* Spot light (Mitsuba 3 `spot`): a point light at the origin of to_world
 * that shines along its local +z axis. Its intensity (W/sr) in a direction
 * at angle theta from the axis is I times Mitsuba's falloff profile: 1 within
 * beam_width, falling linearly in theta to 0 at cutoff_angle, 0 beyond. The
 * profile is continuous (when beam_width < cutoff_angle), so it moves no
 * boundary; a delta in position, like the point light (pdf 1, weight
 * I falloff / dist^2). */
#include <math.h>

#include "emitters/kinds.h"

float spot_falloff(const emitter *e, vec3 u, vec3 *grad)
{
    /* l = M u in the light's frame (M: to_local's linear part), cos = l.z / |l| */
    vec3 l = mat4_vector(e->to_local, u);
    float len = v3_length(l);
    if (grad) *grad = v3s(0.0f);
    if (!(len > 0.0f)) return 0.0f;
    float c = l.z / len;
    if (!(c > e->cos_cutoff)) return 0.0f;
    if (c >= e->cos_beam) return 1.0f;
    float theta = acosf(fminf(c, 1.0f));
    float f = (e->cutoff_rad - theta) * e->inv_transition;
    if (grad) {
        /* df/dc = inv_transition / sin(theta); dc/dl = (e_z - c l / len) / len; dc/du = M^T dc/dl */
        float s = sqrtf(fmaxf(1.0f - c * c, 0.0f));
        if (s > 0.0f) {
            vec3 dc_dl = v3_scale(v3_sub(v3(0.0f, 0.0f, 1.0f), v3_scale(l, c / len)), 1.0f / len);
            vec3 dc_du = mat4_normal_inv(e->to_local, dc_dl) /* M^T */;
            *grad = v3_scale(dc_du, e->inv_transition / s);
        }
    }
    return f;
}

bool spot_sample_direction(const emitter *e, vec3 ref, emitter_sample *out)
{
    vec3 d = v3_sub(e->position, ref);
    float dist2 = v3_length2(d);
    if (!(dist2 > 0.0f)) return false;
    float f = spot_falloff(e, v3_neg(d), NULL);
    if (!(f > 0.0f)) return false;
    float dist = sqrtf(dist2);
    out->wi = v3_scale(d, 1.0f / dist);
    out->dist = dist;
    out->p = e->position;
    out->n = v3s(0.0f);
    out->pdf = 1.0f;
    out->delta = true;
    out->weight = v3_scale(e->intensity, f / dist2);
    out->prim = 0;
    out->bary = out->uv = v2(0.0f, 0.0f);
    return true;
}
