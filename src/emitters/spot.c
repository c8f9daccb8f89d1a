/* Spot light (Mitsuba 3 `spot`): a point light at the origin of to_world
 * that shines along its local +z axis. Its intensity (W/sr) in a direction
 * at angle theta from the axis is I times Mitsuba's falloff profile: 1 within
 * beam_width, falling linearly in theta to 0 at cutoff_angle, 0 beyond. The
 * profile is continuous (when beam_width < cutoff_angle), so it moves no
 * boundary; a delta in position, like the point light (pdf 1, weight
 * I falloff / dist^2), times its optional `texture` projected along the
 * cone as Mitsuba does. */
#include <math.h>
#include <string.h>

#include "emitters/kinds.h"
#include "textures/texture.h"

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

bool spot_profile_steps(const emitter *e) { return !(e->beam_width < e->cutoff_angle); }

/* Mitsuba's projection of the texture along the cone: the direction l (in
 * the light's frame) looks up uv = 1/2 + l.xy / (2 l.z tan(cutoff)), so
 * that the texture's unit square spans [-tan(cutoff), tan(cutoff)]^2 at
 * l.z = 1, around the cone's cross-section.
 * *grad_u, *grad_v (when not NULL): the gradients of u and v with respect
 * to the world-space u_w = ref - position. Returns false when l.z is 0. */
static bool spot_uv(const emitter *e, vec3 u_w, vec2 *uv, vec3 *grad_u, vec3 *grad_v)
{
    vec3 l = mat4_vector(e->to_local, u_w);
    float k = tanf(e->cutoff_rad);
    if (l.z == 0.0f || k == 0.0f) return false;
    float iz = 1.0f / l.z, c = 0.5f / k;
    *uv = v2(0.5f + c * l.x * iz, 0.5f + c * l.y * iz);
    if (grad_u) {
        *grad_u = mat4_normal_inv(e->to_local, v3(c * iz, 0.0f, -c * l.x * iz * iz));
        *grad_v = mat4_normal_inv(e->to_local, v3(0.0f, c * iz, -c * l.y * iz * iz));
    }
    return true;
}

/* weight = I T(uv) f / dist^2 (T = 1 without a texture), f the falloff. */
bool spot_delta_light(const scene *s, const emitter *e, vec3 ref, bool partials, delta_light *out)
{
    vec3 u = v3_sub(ref, e->position);
    float dist2 = v3_length2(u);
    if (!(dist2 > 0.0f)) return false;
    vec3 gf;
    float f = spot_falloff(e, u, partials ? &gf : NULL);
    if (!(f > 0.0f)) return false;
    float k = f / dist2;
    vec3 T = v3s(1.0f), Tu = v3s(0.0f), Tv = v3s(0.0f), gu = v3s(0.0f), gv = v3s(0.0f);
    if (e->radiance.tex != PN_NONE) {
        if (!spot_uv(e, u, &out->uv, partials ? &gu : NULL, partials ? &gv : NULL)) return false;
        const texture *t = &s->textures[e->radiance.tex];
        T = partials ? texture_eval_duv(t, out->uv, &Tu, &Tv) : texture_eval(t, out->uv);
    }
    out->weight = v3_scale(v3_mul(e->intensity, T), k);
    out->tex_factor = v3_scale(e->intensity, k);
    out->intensity_factor = v3_scale(T, k);
    if (partials) {
        /* grad k = grad f / dist^2 + f grad(1/dist^2) = (grad f - 2 f u / dist^2) / dist^2 */
        vec3 gk = v3_scale(v3_sub(gf, v3_scale(u, 2.0f * f / dist2)), 1.0f / dist2);
        const float Ic[3] = {e->intensity.x, e->intensity.y, e->intensity.z};
        const float Tc[3] = {T.x, T.y, T.z}, Tuc[3] = {Tu.x, Tu.y, Tu.z}, Tvc[3] = {Tv.x, Tv.y, Tv.z};
        for (int c = 0; c < 3; ++c)
            out->grad[c] = v3_scale(v3_add(v3_scale(gk, Tc[c]), v3_scale(v3_add(v3_scale(gu, Tuc[c]),
                                                                              v3_scale(gv, Tvc[c])), k)), Ic[c]);
    }
    return true;
}

bool spot_sample_direction(const scene *s, const emitter *e, vec3 ref, emitter_sample *out)
{
    delta_light dl;
    memset(&dl, 0, sizeof dl);
    if (!spot_delta_light(s, e, ref, false, &dl)) return false;
    position_light_sample(e->position, ref, dl.weight, out);
    return true;
}
