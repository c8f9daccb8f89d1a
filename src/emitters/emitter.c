/* Emitter dispatch: one switch per entry point over the closed list of kinds
 * (no default, so -Wswitch-enum names the switch a new kind misses). The
 * models live in one file per kind (see kinds.h). */
#include "emitters/emitter.h"

#include <string.h>

#include "emitters/kinds.h"

bool emitter_commit(scene *s, emitter *e)
{
    bool ok = true;
    switch (e->kind) {
    case EMITTER_AREA: ok = area_commit(s, e); break;
    case EMITTER_ENVMAP: ok = envmap_commit(s, e); break;
    case EMITTER_PROJECTOR: ok = projector_commit(s, e); break;
    case EMITTER_CONSTANT:
    case EMITTER_DIRECTIONAL:
    case EMITTER_POINT:
    case EMITTER_SPOT: break;
    case EMITTER_KIND_COUNT: ok = false; break;
    }
    e->has_derived = true;
    return ok;
}

bool emitter_sample_direction(const scene *s, const emitter *e, vec3 ref, vec2 u,
                              emitter_sample *out)
{
    bool ok = false;
    switch (e->kind) {
    case EMITTER_AREA: ok = area_sample_direction(s, e, ref, u, out); break;
    case EMITTER_CONSTANT: ok = constant_sample_direction(e, ref, u, out); break;
    case EMITTER_ENVMAP: ok = envmap_sample_direction(s, e, ref, u, out); break;
    case EMITTER_DIRECTIONAL: ok = directional_sample_direction(e, ref, out); break;
    case EMITTER_POINT: ok = point_sample_direction(e, ref, out); break;
    case EMITTER_SPOT: ok = spot_sample_direction(s, e, ref, out); break;
    case EMITTER_PROJECTOR: ok = projector_sample_direction(s, e, ref, out); break;
    case EMITTER_KIND_COUNT: break;
    }
    /* A failed sample is a zero-weight sample with pdf 0 (header contract);
     * a non-finite weight would poison the film, so it fails as well. */
    if (!ok || !(out->pdf > 0.0f) || !v3_is_finite(out->weight)) {
        memset(out, 0, sizeof *out);
        return false;
    }
    return true;
}

int32_t emitter_outline_shape(const scene *s, const emitter *e)
{
    switch (e->kind) {
    case EMITTER_AREA: return area_outline_shape(s, e);
    case EMITTER_PROJECTOR:
    case EMITTER_CONSTANT:
    case EMITTER_ENVMAP:
    case EMITTER_DIRECTIONAL:
    case EMITTER_POINT:
    case EMITTER_SPOT:
    case EMITTER_KIND_COUNT: break;
    }
    return PN_NONE;
}

emitter_caster emitter_shadow_caster(const emitter *e, vec3 *at)
{
    switch (e->kind) {
    case EMITTER_POINT:
    case EMITTER_SPOT:
    case EMITTER_PROJECTOR: *at = e->position; return CASTER_POINT;
    case EMITTER_DIRECTIONAL:
        *at = v3_normalize(e->direction);
        return v3_is_zero(*at) ? CASTER_NONE : CASTER_PARALLEL;
    case EMITTER_AREA:
    case EMITTER_CONSTANT:
    case EMITTER_ENVMAP:
    case EMITTER_KIND_COUNT: break;
    }
    *at = v3s(0.0f);
    return CASTER_NONE;
}

bool emitter_profile_steps(const emitter *e)
{
    switch (e->kind) {
    case EMITTER_SPOT: return spot_profile_steps(e);
    case EMITTER_PROJECTOR: return true;
    case EMITTER_AREA:
    case EMITTER_CONSTANT:
    case EMITTER_ENVMAP:
    case EMITTER_DIRECTIONAL:
    case EMITTER_POINT:
    case EMITTER_KIND_COUNT: break;
    }
    return false;
}

float emitter_pdf_area_hit(const scene *s, const emitter *e, vec3 ref, const surface_hit *h)
{
    switch (e->kind) {
    case EMITTER_AREA: return area_pdf_hit(s, e, ref, h);
    case EMITTER_CONSTANT:
    case EMITTER_ENVMAP:
    case EMITTER_DIRECTIONAL:
    case EMITTER_POINT:
    case EMITTER_SPOT:
    case EMITTER_PROJECTOR:
    case EMITTER_KIND_COUNT: break;
    }
    return 0.0f;
}

float emitter_pdf_env(const scene *s, const emitter *e, vec3 d)
{
    switch (e->kind) {
    case EMITTER_CONSTANT: return constant_pdf();
    case EMITTER_ENVMAP: return envmap_pdf(s, e, d);
    case EMITTER_AREA:
    case EMITTER_DIRECTIONAL:
    case EMITTER_POINT:
    case EMITTER_SPOT:
    case EMITTER_PROJECTOR:
    case EMITTER_KIND_COUNT: break;
    }
    return 0.0f;
}

vec3 emitter_eval_area(const scene *s, const emitter *e, const surface_hit *h, vec3 w)
{
    switch (e->kind) {
    case EMITTER_AREA: return area_eval(s, e, h, w);
    case EMITTER_CONSTANT:
    case EMITTER_ENVMAP:
    case EMITTER_DIRECTIONAL:
    case EMITTER_POINT:
    case EMITTER_SPOT:
    case EMITTER_PROJECTOR:
    case EMITTER_KIND_COUNT: break;
    }
    return v3s(0.0f);
}

vec3 emitter_eval_env(const scene *s, const emitter *e, vec3 d)
{
    switch (e->kind) {
    case EMITTER_CONSTANT: return constant_eval(e);
    case EMITTER_ENVMAP: return envmap_eval(s, e, d);
    case EMITTER_AREA:
    case EMITTER_DIRECTIONAL:
    case EMITTER_POINT:
    case EMITTER_SPOT:
    case EMITTER_PROJECTOR:
    case EMITTER_KIND_COUNT: break;
    }
    return v3s(0.0f);
}

bool emitter_delta_light(const scene *s, const emitter *e, vec3 ref, bool partials, delta_light *out)
{
    memset(out, 0, sizeof *out);
    bool ok = false;
    switch (e->kind) {
    case EMITTER_POINT: ok = point_delta_light(e, ref, partials, out); break;
    case EMITTER_SPOT: ok = spot_delta_light(s, e, ref, partials, out); break;
    case EMITTER_PROJECTOR: ok = projector_delta_light(s, e, ref, partials, out); break;
    case EMITTER_AREA:
    case EMITTER_CONSTANT:
    case EMITTER_ENVMAP:
    case EMITTER_DIRECTIONAL:
    case EMITTER_KIND_COUNT: break;
    }
    if (!ok) memset(out, 0, sizeof *out);
    return ok;
}
