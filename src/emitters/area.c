/* Area light (Mitsuba 3 `area`): radiance (possibly textured, looked up at the
 * surface uv) leaving the front side of any shape, where the front is the side
 * the geometric normal points to (flip_normals already applied). Sampled by
 * the shape's uniform area sampler, converted to solid angle at the reference
 * point. */
#include "emitters/kinds.h"
#include "textures/texture.h"

bool area_commit(scene *s, emitter *e)
{
    if (e->shape < 0 || (uint32_t)e->shape >= s->shape_count) return true;
    shape *sh = &s->shapes[e->shape];
    /* The scene commit normally did this already; a scene built by hand may
     * not. shape_commit fails only when memory runs out. */
    return sh->has_derived || shape_commit(sh);
}

bool area_sample_direction(const scene *s, const emitter *e, vec3 ref, vec2 u, emitter_sample *out)
{
    if (e->shape < 0 || (uint32_t)e->shape >= s->shape_count) return false;
    const shape *sh = &s->shapes[e->shape];
    shape_sample ss;
    if (!shape_sample_area(sh, u, &ss)) return false;
    vec3 d = v3_sub(ss.p, ref);
    float dist2 = v3_length2(d);
    if (!(dist2 > 0.0f)) return false;
    float dist = sqrtf(dist2);
    vec3 wi = v3_scale(d, 1.0f / dist);
    /* cos at the light between its normal and the direction back to ref; the
     * back side emits nothing, so such samples are invalid rather than zero. */
    float cos_light = -v3_dot(ss.n, wi);
    if (!(cos_light > 0.0f)) return false;
    /* dA -> dw: dw = cos_light dA / dist^2 */
    float pdf = ss.pdf_area * dist2 / cos_light;
    if (!(pdf > 0.0f) || !isfinite(pdf)) return false;
    out->wi = wi;
    out->dist = dist;
    out->p = ss.p;
    out->n = ss.n;
    out->pdf = pdf;
    out->delta = false;
    out->weight = v3_scale(tparam_eval(s, &e->radiance, ss.uv), 1.0f / pdf);
    out->prim = ss.prim;
    out->bary = ss.bary;
    out->uv = ss.uv;
    return true;
}

float area_pdf_hit(const scene *s, const emitter *e, vec3 ref, const surface_hit *h)
{
    if (e->shape < 0 || h->shape != e->shape) return 0.0f;
    const shape *sh = &s->shapes[e->shape];
    if (!(sh->area > 0.0f)) return 0.0f;
    vec3 d = v3_sub(h->p, ref);
    float dist2 = v3_length2(d);
    if (!(dist2 > 0.0f)) return 0.0f;
    float cos_light = -v3_dot(h->ng, d) / sqrtf(dist2);
    if (!(cos_light > 0.0f)) return 0.0f;
    /* The same density as area_sample_direction: uniform by area (1 / area),
     * times the Jacobian dist^2 / cos_light. */
    return dist2 / (sh->area * cos_light);
}

vec3 area_eval(const scene *s, const emitter *e, const surface_hit *h, vec3 w)
{
    if (h->shape != e->shape || !(v3_dot(h->ng, w) > 0.0f)) return v3s(0.0f);
    return tparam_eval(s, &e->radiance, h->uv);
}

/* The light's outline is the silhouette of the shape it sits on: the open
 * boundary of a rectangle or disk, the silhouette edges of a closed mesh,
 * a sphere's contour (shapes/shape_boundary.h). */
int32_t area_outline_shape(const scene *s, const emitter *e)
{
    return e->shape >= 0 && (uint32_t)e->shape < s->shape_count ? e->shape : PN_NONE;
}
