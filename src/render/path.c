/* The `path` integrator: the radiance of a path built by path_step.h's
 * step, summed over its vertex records. */
#include "render/path_step.h"

vec3 path_li(const render_view *v, vec3 o, vec3 d, float tmin, float tmax, rng *r, path_counters *c)
{
    return path_li_ex(v, o, d, tmin, tmax, NULL, 0, v->s->integrator.hide_emitters, r, c);
}

vec3 path_li_ex(const render_view *v, vec3 o, vec3 d, float tmin, float tmax, const surface_hit *first, int depth0,
                bool hide, rng *r, path_counters *c)
{
    vec3 L = v3s(0.0f);
    path_state st;
    if (!path_start(&st, o, d, tmin, tmax, depth0, v->s->integrator.max_depth, hide)) return L;
    path_vertex x;
    for (const surface_hit *given = first;; given = NULL) {
        bool more = path_step(v, &st, given, &x, r, c);
        if (!x.hidden) L = v3_add(L, v3_mul(x.T, x.E));
        if (x.nee_drawn) L = v3_add(L, v3_mul(x.T, x.N));
        if (!more) break;
    }
    return L;
}
