/* Emitter readers: one per kind, the plugin type being the kind's name,
 * dispatched by read_kind. */
#include <stdlib.h>

#include "core/alloc.h"
#include "io/loader_internal.h"
#include "textures/texture.h"

/* An emitter's texture is looked up by uv or direction: a mesh attribute
 * (which needs a bsdf's hit) is refused. */
static pn_status texels_only(loader *ld, props *ps, const char *name, const tparam *t)
{
    if (t->tex == PN_NONE || ld->s->textures[t->tex].source == TEX_SOURCE_TEXELS) return PN_OK;
    return ld_fail(ld, ld_find_prop(ps, name)->node, PN_ERROR_UNSUPPORTED,
                   "a mesh_attribute texture as the %s's %s is not supported (bsdf parameters take them)", ps->what,
                   name);
}

static pn_status read_area(loader *ld, props *ps, emitter *e)
{
    pn_status st = ld_get_tparam(ld, ps, "radiance", &e->radiance);
    return st != PN_OK ? st : texels_only(ld, ps, "radiance", &e->radiance);
}

static pn_status read_constant(loader *ld, props *ps, emitter *e)
{
    return ld_get_color(ld, ps, "radiance", &e->radiance.value);
}

/* The lat-long map is a texture of its own, read as radiance. */
static pn_status read_envmap(loader *ld, props *ps, emitter *e)
{
    char *path = NULL;
    pn_status st;
    if ((st = ld_get_filename(ld, ps, &path)) != PN_OK || (st = ld_get_float(ld, ps, "scale", &e->scale)) != PN_OK ||
        (st = ld_get_transform(ld, ps, "to_world", &e->to_world)) != PN_OK)
        goto done;
    if (!mat4_inverse(e->to_world, &e->to_local)) {
        st = ld_fail(ld, ld_find_prop(ps, "to_world")->node, PN_ERROR_SCENE, "singular to_world of the %s", ps->what);
        goto done;
    }
    int32_t t = scene_add_texture(ld->s);
    if (t < 0) {
        st = ld_oom(ld, ps->owner);
        goto done;
    }
    texture *tex = &ld->s->textures[t];
    /* Environment maps hold radiance: linear values, never sRGB-decoded. */
    if ((st = texture_load(tex, path, true, &ld->textures, ld->err)) != PN_OK) {
        st = ld_rewrap(ld, ps->owner, st, ps->what);
        goto done;
    }
    tex->filter = TEX_FILTER_BILINEAR;
    tex->wrap = TEX_WRAP_REPEAT;
    tex->raw = true;
    tex->uv_scale[0] = tex->uv_scale[1] = 1.0f;
    tex->uv_offset[0] = tex->uv_offset[1] = 0.0f;
    e->tex = t;
    e->radiance.tex = t;
    e->radiance.value = v3s(e->scale);
done:
    mem_free(path);
    return st;
}

/* A delta emitter's power (color property `power`) and placement: the
 * vector or point `name` (kind) into *v, or to_world, whose image of the
 * local +z direction or of the origin goes into *v; the frame into *m. */
static pn_status get_placement(loader *ld, props *ps, const char *power, vec3 *pw, const char *name,
                               prop_kind kind, vec3 *v, mat4 *m)
{
    bool has_v = ld_has_prop(ps, name), has_tw = ld_has_prop(ps, "to_world");
    if (has_v && has_tw)
        return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "the %s takes either %s or to_world, not both", ps->what,
                       name);
    *m = mat4_identity();
    pn_status st;
    if ((st = ld_get_color(ld, ps, power, pw)) != PN_OK || (st = ld_get_vec(ld, ps, name, kind, v)) != PN_OK ||
        (st = ld_get_transform(ld, ps, "to_world", m)) != PN_OK)
        return st;
    if (has_tw) *v = kind == PROP_POINT ? mat4_point(*m, v3s(0.0f)) : mat4_vector(*m, v3(0.0f, 0.0f, 1.0f));
    return PN_OK;
}

static pn_status read_directional(loader *ld, props *ps, emitter *e)
{
    vec3 d = v3(0.0f, 0.0f, 1.0f);
    pn_status st = get_placement(ld, ps, "irradiance", &e->irradiance, "direction", PROP_VECTOR, &d, &e->to_world);
    if (st != PN_OK) return st;
    if (!(v3_length(d) > 0.0f)) return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "zero direction of the %s", ps->what);
    e->direction = v3_normalize(d);
    return PN_OK;
}

static pn_status read_point(loader *ld, props *ps, emitter *e)
{
    e->position = v3s(0.0f);
    return get_placement(ld, ps, "intensity", &e->intensity, "position", PROP_POINT, &e->position, &e->to_world);
}

/* spot: intensity, cutoff_angle (20 degrees), beam_width (3/4 of the
 * cutoff), texture (none; a texture, as Mitsuba requires), placed and
 * oriented by to_world (it shines along local +z). */
static pn_status read_spot(loader *ld, props *ps, emitter *e)
{
    pn_status st;
    e->to_world = mat4_identity();
    e->cutoff_angle = 20.0f;
    if ((st = ld_get_color(ld, ps, "intensity", &e->intensity)) != PN_OK ||
        (st = ld_get_tparam(ld, ps, "texture", &e->radiance)) != PN_OK ||
        (st = ld_get_transform(ld, ps, "to_world", &e->to_world)) != PN_OK ||
        (st = ld_get_float(ld, ps, "cutoff_angle", &e->cutoff_angle)) != PN_OK)
        return st;
    if (ld_has_prop(ps, "texture") && e->radiance.tex == PN_NONE)
        return ld_fail(ld, ld_find_prop(ps, "texture")->node, PN_ERROR_SCENE,
                       "the %s's texture must be a texture (bitmap or checkerboard), as Mitsuba requires", ps->what);
    if ((st = texels_only(ld, ps, "texture", &e->radiance)) != PN_OK) return st;
    e->beam_width = 0.75f * e->cutoff_angle;
    if ((st = ld_get_float(ld, ps, "beam_width", &e->beam_width)) != PN_OK) return st;
    if (!(e->cutoff_angle > 0.0f && e->cutoff_angle <= 180.0f))
        return ld_fail(ld, ld_find_prop(ps, "cutoff_angle")->node, PN_ERROR_SCENE,
                       "cutoff_angle of the %s must be in (0, 180] degrees", ps->what);
    if (!(e->beam_width >= 0.0f))
        return ld_fail(ld, ld_find_prop(ps, "beam_width")->node, PN_ERROR_SCENE, "beam_width of the %s must be >= 0",
                       ps->what);
    if (!mat4_inverse(e->to_world, &e->to_local))
        return ld_fail(ld, ld_find_prop(ps, "to_world")->node, PN_ERROR_SCENE, "singular to_world of the %s",
                       ps->what);
    e->position = mat4_point(e->to_world, v3s(0.0f));
    const float rad = 0.017453292519943295f;
    e->cutoff_rad = e->cutoff_angle * rad;
    e->cos_cutoff = cosf(e->cutoff_rad);
    e->cos_beam = cosf(e->beam_width * rad);
    /* beam_width >= cutoff_angle: a hard cone edge, no transition (boundary_gaps reports it) */
    e->inv_transition = e->beam_width < e->cutoff_angle ? 1.0f / (e->cutoff_rad - e->beam_width * rad) : 0.0f;
    return PN_OK;
}

/* projector: irradiance (1, a color or a texture), scale (1), fov /
 * fov_axis / focal_length as a sensor's, placed and oriented by to_world
 * (it shines along local +z). */
static pn_status read_projector(loader *ld, props *ps, emitter *e)
{
    pn_status st;
    if ((st = ld_get_tparam(ld, ps, "irradiance", &e->radiance)) != PN_OK ||
        (st = ld_get_float(ld, ps, "scale", &e->scale)) != PN_OK ||
        (st = ld_get_transform(ld, ps, "to_world", &e->to_world)) != PN_OK ||
        (st = ld_get_fov(ld, ps, &e->fov, &e->fov_axis)) != PN_OK)
        return st;
    if (!mat4_inverse(e->to_world, &e->to_local))
        return ld_fail(ld, ld_find_prop(ps, "to_world")->node, PN_ERROR_SCENE, "singular to_world of the %s",
                       ps->what);
    e->position = mat4_point(e->to_world, v3s(0.0f));
    return PN_OK;
}

/* The reader of e's kind, which takes its properties into e (holding the
 * kind's defaults and, for an area emitter, its shape). */
static pn_status read_kind(loader *ld, props *ps, emitter *e)
{
    switch (e->kind) {
    case EMITTER_AREA: return read_area(ld, ps, e);
    case EMITTER_CONSTANT: return read_constant(ld, ps, e);
    case EMITTER_ENVMAP: return read_envmap(ld, ps, e);
    case EMITTER_DIRECTIONAL: return read_directional(ld, ps, e);
    case EMITTER_POINT: return read_point(ld, ps, e);
    case EMITTER_SPOT: return read_spot(ld, ps, e);
    case EMITTER_PROJECTOR: return read_projector(ld, ps, e);
    case EMITTER_KIND_COUNT: break;
    }
    return ld_fail(ld, ps->owner, PN_ERROR_INTERNAL, "no reader for the %s", ps->what);
}

/* Where an emitter may stand: nested in a shape (area lights) or at the top
 * level; an infinite one (at most one per scene) at the top level. */
typedef enum emitter_place { ON_SHAPE, TOP_LEVEL, INFINITE } emitter_place;

static emitter_place place_of(emitter_kind kind)
{
    switch (kind) {
    case EMITTER_AREA: return ON_SHAPE;
    case EMITTER_CONSTANT:
    case EMITTER_ENVMAP: return INFINITE;
    case EMITTER_DIRECTIONAL:
    case EMITTER_POINT:
    case EMITTER_SPOT:
    case EMITTER_PROJECTOR:
    case EMITTER_KIND_COUNT: break;
    }
    return TOP_LEVEL;
}

/* Mitsuba 3 emitters outside the subset. */
static const char *const unsupported_emitters[] = {"directionalarea", "sunsky",
                                                   "sky", "sun", NULL};

static pn_status check_place(loader *ld, const xml_node *n, const char *type, emitter_place place, int32_t shape_idx)
{
    if (place == ON_SHAPE && shape_idx == PN_NONE)
        return ld_fail(ld, n, PN_ERROR_SCENE, "an area emitter must be nested inside a <shape>");
    if (place != ON_SHAPE && shape_idx != PN_NONE)
        return ld_fail(ld, n, PN_ERROR_SCENE, "only an area emitter can be nested inside a <shape>, not %s", type);
    if (place == INFINITE) {
        if (ld->env_node)
            return ld_fail(ld, n, PN_ERROR_UNSUPPORTED,
                           "a second infinite emitter (constant/envmap; the first is at line %u)",
                           ld->env_node->line);
        ld->env_node = n;
    }
    return PN_OK;
}

/* ctx: the index of the shape the emitter is nested in, or PN_NONE. */
static pn_status build_emitter(loader *ld, props *ps, const ld_object *o, void *ctx, int32_t *idx)
{
    int32_t shape_idx = *(const int32_t *)ctx;
    *idx = scene_add_emitter(ld->s);
    if (*idx < 0) return ld_oom(ld, o->node);
    emitter *e = &ld->s->emitters[*idx];
    emitter_set_defaults(e, (emitter_kind)o->index);
    pn_status st = ld_copy_id(ld, o, &e->id);
    if (st != PN_OK) return st;
    if (shape_idx != PN_NONE) {
        e->shape = shape_idx;
        ld->s->shapes[shape_idx].emitter = *idx;
    }
    return read_kind(ld, ps, e);
}

/* The plugin types are the kinds' names (scene/scene.h). */
static const ld_family emitter_family = {
    .cat = CAT_EMITTER, .table = LD_TABLE(emitter_kind_names), .unsupported = unsupported_emitters,
    .build = build_emitter,
};

pn_status ld_read_emitter(loader *ld, const xml_node *n, int32_t shape_idx)
{
    int32_t built;
    if (ld_already_built(ld, n, &built)) /* by a shape's <ref> to it */
        return ld_fail(ld, n, PN_ERROR_SCENE,
                       "this area emitter is already attached to another shape, which references it (an area emitter "
                       "belongs to one shape, as in Mitsuba)");
    ld_object o;
    pn_status st = ld_find_plugin(ld, n, &emitter_family, NULL, &o);
    if (st == PN_OK) st = check_place(ld, n, o.type, place_of((emitter_kind)o.index), shape_idx);
    if (st == PN_OK) st = ld_build_object(ld, &emitter_family, &o, &shape_idx, NULL);
    return st;
}
