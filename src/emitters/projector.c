/* Projector (Mitsuba 3 `projector`): a pinhole at the origin of to_world
 * that projects its `irradiance` image along its local +z axis, like a
 * camera run backwards. A point at l (light frame, l.z > 0) sees the image
 * at Mitsuba's sample coordinates
 *   uv = (1/2 - l.x / (2 l.z tan_x), 1/2 - l.y / (2 l.z tan_y)),
 * tan_x and tan_y the half-extents at z = 1 from `fov` along `fov_axis`
 * and the image's aspect ratio; outside [0, 1]^2 it is dark. The weight at
 * the point is Mitsuba's
 *   pi scale E(uv) / (l.z^2 cos),  cos = n . (x - p) / |x - p|,
 * n the frame's z axis (to_world applied), so that a plane at unit depth
 * facing the projector receives pi scale E. A delta in position: pdf 1.
 * The frustum's sides are a step in the weight, a boundary that no term
 * covers (reported as PN_GAP_EMITTER_EDGES; the shadows it casts have
 * their term, render/delta_shadow.h). */
#include <math.h>
#include <string.h>

#include "emitters/kinds.h"
#include "textures/texture.h"

bool projector_commit(const scene *s, emitter *e)
{
    /* the aspect ratio of the image (1 for a constant irradiance) */
    float aspect = 1.0f;
    if (e->radiance.tex != PN_NONE) {
        const texture *t = &s->textures[e->radiance.tex];
        if (t->width > 0 && t->height > 0) aspect = (float)t->width / (float)t->height;
    }
    float t = tanf(0.5f * e->fov * (PN_PI / 180.0f));
    char axis = e->fov_axis;
    if (axis == 's') axis = aspect > 1.0f ? 'y' : 'x';
    if (axis == 'l') axis = aspect > 1.0f ? 'x' : 'y';
    switch (axis) {
    case 'y':
        e->tan_y = t;
        e->tan_x = t * aspect;
        break;
    case 'd': {
        float diag = sqrtf(1.0f + aspect * aspect);
        e->tan_x = t * aspect / diag;
        e->tan_y = t / diag;
        break;
    }
    default:
        e->tan_x = t;
        e->tan_y = t / aspect;
        break;
    }
    return true;
}

bool projector_delta_light(const scene *s, const emitter *e, vec3 ref, bool partials, delta_light *out)
{
    vec3 l = mat4_point(e->to_local, ref);
    if (!(l.z > 0.0f)) return false;
    float iz = 1.0f / l.z, cx = 0.5f / e->tan_x, cy = 0.5f / e->tan_y;
    vec2 uv = v2(0.5f - cx * l.x * iz, 0.5f - cy * l.y * iz);
    if (!(uv.x >= 0.0f && uv.x <= 1.0f && uv.y >= 0.0f && uv.y <= 1.0f)) return false;
    vec3 r = v3_sub(ref, e->position), n = mat4_vector(e->to_world, v3(0.0f, 0.0f, 1.0f));
    float dist = v3_length(r), nr = v3_dot(n, r);
    float g = l.z * l.z * nr / dist;
    if (!(g > 0.0f)) return false;
    vec3 E = e->radiance.value, Eu = v3s(0.0f), Ev = v3s(0.0f);
    const texture *t = e->radiance.tex != PN_NONE ? &s->textures[e->radiance.tex] : NULL;
    if (t) E = partials ? texture_eval_duv(t, uv, &Eu, &Ev) : texture_eval(t, uv);
    float k = PN_PI * e->scale / g;
    out->uv = uv;
    out->weight = v3_scale(E, k);
    out->tex_factor = v3s(k);
    out->intensity_factor = v3s(0.0f);
    out->d_scale = v3_scale(E, PN_PI / g);
    if (partials) {
        /* grad l.z = M^T e_z; grad (n.r / dist) = n / dist - (n.r) r / dist^3;
         * grad g = 2 l.z (n.r / dist) grad l.z + l.z^2 grad (n.r / dist) */
        vec3 gz = mat4_normal_inv(e->to_local, v3(0.0f, 0.0f, 1.0f));
        vec3 gc = v3_sub(v3_scale(n, 1.0f / dist), v3_scale(r, nr / (dist * dist * dist)));
        vec3 gg = v3_add(v3_scale(gz, 2.0f * l.z * nr / dist), v3_scale(gc, l.z * l.z));
        vec3 gu = mat4_normal_inv(e->to_local, v3(-cx * iz, 0.0f, cx * l.x * iz * iz));
        vec3 gv = mat4_normal_inv(e->to_local, v3(0.0f, -cy * iz, cy * l.y * iz * iz));
        /* weight_c = pi scale E_c / g: grad = k (E_u,c grad u + E_v,c grad v) - weight_c grad g / g */
        const float Euc[3] = {Eu.x, Eu.y, Eu.z}, Evc[3] = {Ev.x, Ev.y, Ev.z};
        const float Wc[3] = {out->weight.x, out->weight.y, out->weight.z};
        for (int c = 0; c < 3; ++c)
            out->grad[c] = v3_sub(v3_scale(v3_add(v3_scale(gu, Euc[c]), v3_scale(gv, Evc[c])), k),
                                  v3_scale(gg, Wc[c] / g));
    }
    return true;
}

bool projector_sample_direction(const scene *s, const emitter *e, vec3 ref, emitter_sample *out)
{
    delta_light dl;
    memset(&dl, 0, sizeof dl);
    if (!projector_delta_light(s, e, ref, false, &dl)) return false;
    position_light_sample(e->position, ref, dl.weight, out);
    return true;
}
