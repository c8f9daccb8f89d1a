/* The public parameter calls (pn_scene_param_*) over the scene's parameter
 * table (scene/params.c); a set records for the next commit what it
 * changed. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "api/pn_scene.h"

/* The public kind names of pn_param_info, per entry kind. */
static const char *kind_name(param_kind k)
{
    switch (k) {
    case PARAM_MESH_POSITIONS: return "positions";
    case PARAM_MESH_NORMALS: return "normals";
    case PARAM_MESH_TEXCOORDS: return "texcoords";
    case PARAM_SPHERE_CENTER: return "point";
    case PARAM_CURVE_CONTROL_POINTS: return "control_points";
    case PARAM_SDF_GRID: return "grid";
    case PARAM_SPHERE_RADIUS:
    case PARAM_BSDF_ALPHA:
    case PARAM_BSDF_ALPHA_V:
    case PARAM_BSDF_WEIGHT:
    case PARAM_EMITTER_SCALE: return "scalar";
    case PARAM_BSDF_REFLECTANCE:
    case PARAM_BSDF_SPECULAR_REFLECTANCE:
    case PARAM_BSDF_SPECULAR_TRANSMITTANCE:
    case PARAM_BSDF_ETA:
    case PARAM_BSDF_K:
    case PARAM_EMITTER_RADIANCE:
    case PARAM_EMITTER_INTENSITY:
    case PARAM_EMITTER_IRRADIANCE: return "rgb";
    case PARAM_TEXTURE_DATA: return "texels";
    case PARAM_MESH_ATTRIBUTE: return "attribute";
    case PARAM_BSDF_SCALE: return "scalar";
    case PARAM_KIND_COUNT: break;
    }
    return "unknown";
}

uint32_t pn_scene_param_count(const pn_scene *sc) { return sc ? sc->params.count : 0; }

/* Checks sc and index; the message goes on the scene's context. */
static pn_status check_index(const pn_scene *sc, uint32_t index, const void *ptr, const char *fn)
{
    if (!sc) return PN_ERROR_INVALID_ARGUMENT;
    if (!ptr) return pn_error(&sc->ctx->err, PN_ERROR_INVALID_ARGUMENT, "%s: NULL output or values", fn);
    if (index >= sc->params.count)
        return pn_error(&sc->ctx->err, PN_ERROR_INVALID_ARGUMENT, "%s: parameter index %u out of range (the scene has %u)",
                        fn, index, sc->params.count);
    return PN_OK;
}

pn_status pn_scene_param_info(const pn_scene *sc, uint32_t index, pn_param_info *out)
{
    pn_status st = check_index(sc, index, out, "pn_scene_param_info");
    if (st != PN_OK) return st;
    const param *p = &sc->params.items[index];
    out->key = p->key;
    out->size = p->size;
    out->kind = kind_name(p->kind);
    return PN_OK;
}

pn_status pn_scene_param_find(const pn_scene *sc, const char *key, uint32_t *index)
{
    if (!sc) return PN_ERROR_INVALID_ARGUMENT;
    if (!key || !index)
        return pn_error(&sc->ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_scene_param_find: NULL key or index");
    int32_t i = param_table_find(&sc->params, key);
    if (i >= 0) {
        *index = (uint32_t)i;
        return PN_OK;
    }
    /* list the keys, as many as the message holds */
    errbuf *err = &sc->ctx->err;
    size_t cap = sizeof err->msg, len;
    int n = snprintf(err->msg, cap, "no parameter '%s'; the scene has %u:", key, sc->params.count);
    len = n < 0 ? 0 : (size_t)n < cap ? (size_t)n : cap - 1;
    for (uint32_t k = 0; k < sc->params.count && len + 1 < cap; ++k) {
        size_t kl = strlen(sc->params.items[k].key);
        if (len + kl + 8 >= cap) {
            snprintf(err->msg + len, cap - len, " ...");
            break;
        }
        n = snprintf(err->msg + len, cap - len, " %s", sc->params.items[k].key);
        if (n > 0) len += (size_t)n;
    }
    if (sc->params.count == 0) snprintf(err->msg + len, cap - len, " (none)");
    return PN_ERROR_INVALID_ARGUMENT;
}

pn_status pn_scene_param_get(const pn_scene *sc, uint32_t index, float *values)
{
    pn_status st = check_index(sc, index, values, "pn_scene_param_get");
    if (st != PN_OK) return st;
    const param *p = &sc->params.items[index];
    /* param_data takes a mutable scene; this call only reads through it */
    const float *src = param_data((scene *)(uintptr_t)&sc->s, p);
    if (!src) return pn_error(&sc->ctx->err, PN_ERROR_INTERNAL, "parameter '%s' has no data", p->key);
    memcpy(values, src, p->size * sizeof(float));
    return PN_OK;
}

/* Records for the next commit what setting p changed, so that it refreshes
 * only what depends on it. */
static void record_change(commit_state *cs, const param *p)
{
    uint32_t obj = (uint32_t)p->object;
    switch (p->kind) {
    case PARAM_MESH_POSITIONS: commit_mark_shape(cs, obj, SHAPE_CHANGED_POSITIONS); break;
    case PARAM_MESH_NORMALS: commit_mark_shape(cs, obj, SHAPE_CHANGED_NORMALS); break;
    case PARAM_MESH_TEXCOORDS: commit_mark_shape(cs, obj, SHAPE_CHANGED_TEXCOORDS); break;
    case PARAM_SPHERE_CENTER:
    case PARAM_SPHERE_RADIUS: commit_mark_shape(cs, obj, SHAPE_CHANGED_SPHERE); break;
    case PARAM_CURVE_CONTROL_POINTS:
    case PARAM_SDF_GRID: commit_mark_shape(cs, obj, SHAPE_CHANGED_POSITIONS); break;
    /* BSDF values: nothing derived at commit reads them */
    case PARAM_BSDF_REFLECTANCE:
    case PARAM_BSDF_SPECULAR_REFLECTANCE:
    case PARAM_BSDF_SPECULAR_TRANSMITTANCE:
    case PARAM_BSDF_ALPHA:
    case PARAM_BSDF_ALPHA_V:
    case PARAM_BSDF_WEIGHT:
    case PARAM_BSDF_ETA:
    case PARAM_BSDF_K:
    case PARAM_BSDF_SCALE:
    case PARAM_MESH_ATTRIBUTE: break;
    /* emitter values and texels (an envmap's distribution follows its texture) */
    case PARAM_EMITTER_RADIANCE:
    case PARAM_EMITTER_INTENSITY:
    case PARAM_EMITTER_IRRADIANCE:
    case PARAM_EMITTER_SCALE:
    case PARAM_TEXTURE_DATA: commit_mark_emitters(cs); break;
    case PARAM_KIND_COUNT: commit_mark_all(cs); break;
    }
}

pn_status pn_scene_param_set(pn_scene *sc, uint32_t index, const float *values)
{
    pn_status st = check_index(sc, index, values, "pn_scene_param_set");
    if (st != PN_OK) return st;
    const param *p = &sc->params.items[index];
    for (uint32_t i = 0; i < p->size; ++i)
        if (!isfinite(values[i]))
            return pn_error(&sc->ctx->err, PN_ERROR_INVALID_ARGUMENT,
                            "pn_scene_param_set: value %u of parameter '%s' is not finite (%g); nothing was changed",
                            i, p->key, (double)values[i]);
    float *dst = param_data(&sc->s, p);
    if (!dst) return pn_error(&sc->ctx->err, PN_ERROR_INTERNAL, "parameter '%s' has no data", p->key);
    memcpy(dst, values, p->size * sizeof(float));
    record_change(&sc->cs, p);
    return PN_OK;
}
