/* Constant environment (Mitsuba 3 `constant`): the same radiance arriving from
 * every direction, sampled uniformly on the sphere (pdf 1 / (4 pi)). The
 * radiance is a plain value: a constant has no uv to look a texture up at. */
#include "emitters/kinds.h"
#include "math/warp.h"

bool constant_sample_direction(const emitter *e, vec3 ref, vec2 u, emitter_sample *out)
{
    vec3 wi = square_to_uniform_sphere(u);
    out->wi = wi;
    out->dist = INFINITY;
    out->p = ref; /* no light point at a finite distance */
    out->n = v3_neg(wi);
    out->pdf = square_to_uniform_sphere_pdf();
    out->delta = false;
    out->weight = v3_scale(e->radiance.value, 4.0f * PN_PI);
    out->prim = 0; /* no shape point */
    out->bary = out->uv = v2(0.0f, 0.0f);
    return true;
}

float constant_pdf(void) { return square_to_uniform_sphere_pdf(); }

vec3 constant_eval(const emitter *e) { return e->radiance.value; }
