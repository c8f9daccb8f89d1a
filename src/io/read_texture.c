/* Texture readers (bitmap, checkerboard) and the textured parameters of
 * other plugins. */
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "io/loader_internal.h"
#include "textures/texture.h"

/* A texture reader takes its properties, checks that none is left
 * (ld_check_unused) and adds the texture to the scene: *idx. */
typedef pn_status (*texture_reader)(loader *ld, props *ps, int32_t *idx);

static pn_status read_bitmap(loader *ld, props *ps, int32_t *idx);
static pn_status read_checkerboard(loader *ld, props *ps, int32_t *idx);
static pn_status read_mesh_attribute(loader *ld, props *ps, int32_t *idx);

static const struct texture_entry {
    const char *type;
    texture_reader read;
} texture_readers[] = {
    {"bitmap", read_bitmap},
    {"checkerboard", read_checkerboard},
    {"mesh_attribute", read_mesh_attribute},
};

/* to_uv as a texture holds it: Mitsuba uses the 2-D part (rows and columns
 * 0, 1 and 3), of which only scale and translation are representable here. */
static pn_status get_to_uv(loader *ld, props *ps, const char *what, texture *t)
{
    mat4 to_uv = mat4_identity();
    pn_status st = ld_get_transform(ld, ps, "to_uv", &to_uv);
    if (st != PN_OK) return st;
    if (to_uv.m[0][1] != 0.0f || to_uv.m[1][0] != 0.0f || to_uv.m[3][0] != 0.0f || to_uv.m[3][1] != 0.0f)
        return ld_fail(ld, ld_find_prop(ps, "to_uv")->node, PN_ERROR_UNSUPPORTED,
                       "to_uv of a %s texture may only scale and translate (no rotation or shear)", what);
    t->uv_scale[0] = to_uv.m[0][0];
    t->uv_scale[1] = to_uv.m[1][1];
    t->uv_offset[0] = to_uv.m[0][3];
    t->uv_offset[1] = to_uv.m[1][3];
    return PN_OK;
}

/* checkerboard (Mitsuba's): color0 where u and v (after to_uv, repeating)
 * are on the same side of 1/2, color1 elsewhere; held as a 2 x 2 texture
 * with nearest lookups and repeat wrapping, which is that pattern exactly
 * (its texels are its parameter, ID.data). The colors must be numbers. */
static pn_status read_checkerboard(loader *ld, props *ps, int32_t *idx)
{
    vec3 c0 = v3s(0.4f), c1 = v3s(0.2f);
    pn_status st;
    if ((st = ld_get_color(ld, ps, "color0", &c0)) != PN_OK || (st = ld_get_color(ld, ps, "color1", &c1)) != PN_OK)
        return st;
    texture tmp;
    memset(&tmp, 0, sizeof tmp);
    if ((st = get_to_uv(ld, ps, "checkerboard", &tmp)) != PN_OK || (st = ld_check_unused(ld, ps)) != PN_OK)
        return st;
    float *data = mem_malloc(12 * sizeof(float));
    if (!data) return ld_oom(ld, ps->owner);
    /* texel (i, j) covers u in [i/2, (i+1)/2), v in [j/2, (j+1)/2): row-major, top row (v < 1/2) first */
    const vec3 texel[4] = {c0, c1, c1, c0};
    for (int k = 0; k < 4; ++k) {
        data[3 * k] = texel[k].x;
        data[3 * k + 1] = texel[k].y;
        data[3 * k + 2] = texel[k].z;
    }
    *idx = scene_add_texture(ld->s);
    if (*idx < 0) {
        mem_free(data);
        return ld_oom(ld, ps->owner);
    }
    texture *t = &ld->s->textures[*idx];
    *t = tmp;
    t->data = data;
    t->width = t->height = 2;
    t->filter = TEX_FILTER_NEAREST;
    t->wrap = TEX_WRAP_REPEAT;
    t->raw = true;
    ld->textures.used += 4u * TEXTURE_TEXEL_BYTES;
    return PN_OK;
}

/* mesh_attribute (Mitsuba's): `name`, a vertex attribute of the mesh that
 * is hit (vertex_color, vertex_NAME; Mitsuba's face_ attributes are not
 * read), and `scale` (1). Whether each shape using it has the attribute is
 * checked with the shape (read_shape.c). */
static pn_status read_mesh_attribute(loader *ld, props *ps, int32_t *idx)
{
    const char *name = NULL;
    float scale = 1.0f;
    pn_status st;
    if ((st = ld_get_string(ld, ps, "name", &name)) != PN_OK || (st = ld_get_float(ld, ps, "scale", &scale)) != PN_OK)
        return st;
    if (!name) return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "the %s needs a string named name", ps->what);
    if (strncmp(name, "face_", 5) == 0)
        return ld_fail(ld, ld_find_prop(ps, "name")->node, PN_ERROR_UNSUPPORTED,
                       "face attributes ('%s') are not supported (vertex_ attributes are)", name);
    if (strncmp(name, "vertex_", 7) != 0)
        return ld_fail(ld, ld_find_prop(ps, "name")->node, PN_ERROR_SCENE,
                       "invalid mesh attribute name '%s': it must start with vertex_ (or face_)", name);
    if ((st = ld_check_unused(ld, ps)) != PN_OK) return st;
    char *copy = mem_strdup(name);
    if (!copy) return ld_oom(ld, ps->owner);
    *idx = scene_add_texture(ld->s);
    if (*idx < 0) {
        mem_free(copy);
        return ld_oom(ld, ps->owner);
    }
    texture *t = &ld->s->textures[*idx];
    memset(t, 0, sizeof *t);
    t->source = TEX_SOURCE_MESH_ATTRIBUTE;
    t->attribute = copy;
    t->attribute_scale = scale;
    t->uv_scale[0] = t->uv_scale[1] = 1.0f;
    t->raw = true;
    return PN_OK;
}

static pn_status bitmap_modes(loader *ld, props *ps, const char *filter, const char *wrap, tex_filter *tf,
                              tex_wrap *tw)
{
    if (strcmp(filter, "bilinear") == 0) *tf = TEX_FILTER_BILINEAR;
    else if (strcmp(filter, "nearest") == 0) *tf = TEX_FILTER_NEAREST;
    else
        return ld_fail(ld, ld_find_prop(ps, "filter_type")->node, PN_ERROR_SCENE,
                       "invalid filter_type '%s' (bilinear or nearest)", filter);
    if (strcmp(wrap, "repeat") == 0) *tw = TEX_WRAP_REPEAT;
    else if (strcmp(wrap, "mirror") == 0) *tw = TEX_WRAP_MIRROR;
    else if (strcmp(wrap, "clamp") == 0) *tw = TEX_WRAP_CLAMP;
    else
        return ld_fail(ld, ld_find_prop(ps, "wrap_mode")->node, PN_ERROR_SCENE,
                       "invalid wrap_mode '%s' (repeat, mirror or clamp)", wrap);
    return PN_OK;
}

static pn_status read_bitmap(loader *ld, props *ps, int32_t *idx)
{
    const xml_node *n = ps->owner;
    char *path = NULL;
    const char *filter = "bilinear", *wrap = "repeat";
    bool raw = false;
    texture place; /* to_uv's scale and offset */
    memset(&place, 0, sizeof place);
    tex_filter tf = TEX_FILTER_BILINEAR;
    tex_wrap tw = TEX_WRAP_REPEAT;
    pn_status st;
    if ((st = ld_get_filename(ld, ps, &path)) != PN_OK ||
        (st = ld_get_string(ld, ps, "filter_type", &filter)) != PN_OK ||
        (st = ld_get_string(ld, ps, "wrap_mode", &wrap)) != PN_OK || (st = ld_get_bool(ld, ps, "raw", &raw)) != PN_OK ||
        (st = get_to_uv(ld, ps, "bitmap", &place)) != PN_OK || (st = ld_check_unused(ld, ps)) != PN_OK ||
        (st = bitmap_modes(ld, ps, filter, wrap, &tf, &tw)) != PN_OK)
        goto done;
    *idx = scene_add_texture(ld->s);
    if (*idx < 0) {
        st = ld_oom(ld, n);
        goto done;
    }
    texture *t = &ld->s->textures[*idx];
    if ((st = texture_load(t, path, raw, &ld->textures, ld->err)) != PN_OK) {
        st = ld_rewrap(ld, n, st, "bitmap texture");
        goto done;
    }
    t->filter = tf;
    t->wrap = tw;
    t->raw = raw;
    memcpy(t->uv_scale, place.uv_scale, sizeof t->uv_scale);
    memcpy(t->uv_offset, place.uv_offset, sizeof t->uv_offset);
done:
    mem_free(path);
    return st;
}

static pn_status build_texture(loader *ld, props *ps, const ld_object *o, void *ctx, int32_t *idx)
{
    (void)ctx;
    const struct texture_entry *e = o->entry;
    pn_status st = e->read(ld, ps, idx);
    return st != PN_OK ? st : ld_copy_id(ld, o, &ld->s->textures[*idx].id);
}

static const ld_family texture_family = {
    .cat = CAT_TEXTURE, .table = LD_TABLE(texture_readers), .list_label = "supported: ", .build = build_texture,
};

pn_status ld_read_texture(loader *ld, const xml_node *n, int32_t *out)
{
    return ld_read_object(ld, n, &texture_family, NULL, NULL, out);
}

/* A possibly textured parameter: <float>, <rgb>, a nested <texture> or a
 * <ref> to one. */
pn_status ld_get_tparam(loader *ld, props *ps, const char *name, tparam *out)
{
    prop *p = ld_find_prop(ps, name);
    if (!p) return PN_OK;
    p->used = true;
    switch (p->kind) {
    case PROP_FLOAT: out->value = v3s((float)p->f); out->tex = PN_NONE; return PN_OK;
    case PROP_INTEGER: out->value = v3s((float)p->i); out->tex = PN_NONE; return PN_OK;
    case PROP_RGB: out->value = p->v; out->tex = PN_NONE; return PN_OK;
    case PROP_OBJECT:
    case PROP_REF:
        if (p->cat != CAT_TEXTURE) break;
        if (p->kind == PROP_REF) {
            out->tex = p->ref;
        } else {
            pn_status st = ld_read_texture(ld, p->node, &out->tex);
            if (st != PN_OK) return st;
        }
        out->value = v3s(1.0f);
        return PN_OK;
    case PROP_BOOLEAN:
    case PROP_STRING:
    case PROP_POINT:
    case PROP_VECTOR:
    case PROP_TRANSFORM:
    case PROP_KIND_COUNT:
        break;
    }
    return ld_kind_error(ld, ps, p, "an <rgb>, <float> or <texture>");
}

