/* The parameter table: Mitsuba-style keys (as traverse() names them) for the
 * floats a derivative pass may move (the public pn_scene_param_* calls are
 * in api/params.c).
 * Entries hold indices into the scene, never pointers, so the table stays
 * valid when the scene's arrays are rewritten in place; param_data resolves
 * an entry to its floats on demand. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "scene/params.h"

/* ---- building ---------------------------------------------------------- */
typedef struct builder {
    param_table t;
    uint32_t cap;
    const scene *s;
    errbuf *err;
} builder;

/* "a.b" */
static char *dup_str(const char *a, const char *b) { return mem_join(a, strlen(a), '.', b); }

/* Appends `<base>.<suffix>`; entries of size 0 (empty arrays) are skipped. */
static pn_status add(builder *b, const char *base, const char *suffix, param_kind kind, int32_t object,
                     uint64_t size)
{
    if (size == 0) return PN_OK;
    if (size > UINT32_MAX)
        return pn_error(b->err, PN_ERROR_SCENE, "parameter '%s.%s' has too many floats (%llu)", base, suffix,
                        (unsigned long long)size);
    if (b->t.count == b->cap) {
        uint32_t cap = b->cap ? 2 * b->cap : 16;
        param *p = mem_realloc(b->t.items, cap * sizeof *p);
        if (!p) return pn_error(b->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the parameter table");
        b->t.items = p;
        b->cap = cap;
    }
    param *p = &b->t.items[b->t.count];
    p->key = dup_str(base, suffix);
    if (!p->key) return pn_error(b->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the parameter table");
    p->kind = kind;
    p->object = object;
    p->item = 0;
    p->size = (uint32_t)size;
    b->t.count++;
    return PN_OK;
}

/* A slot that may be textured: `<base>.<slot>.value` (`floats` of them) or,
 * when textured, `<base>.<slot>.data` covering the texture's texels. */
static pn_status add_tparam(builder *b, const char *base, const char *slot, const tparam *tp, param_kind kind,
                            int32_t object, uint32_t floats)
{
    char suffix[64];
    if (tp->tex == PN_NONE) {
        snprintf(suffix, sizeof suffix, "%s.value", slot);
        return add(b, base, suffix, kind, object, floats);
    }
    if (tp->tex < 0 || (uint32_t)tp->tex >= b->s->texture_count)
        return pn_error(b->err, PN_ERROR_SCENE, "'%s': slot %s refers to a missing texture", base, slot);
    const texture *t = &b->s->textures[tp->tex];
    if (!t->data) return PN_OK;
    snprintf(suffix, sizeof suffix, "%s.data", slot);
    return add(b, base, suffix, PARAM_TEXTURE_DATA, tp->tex, 3ull * t->width * t->height);
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

/* Names of one family's objects (shapes, bsdfs or emitters): the id, else
 * `<prefix>_<i>`, with '_' appended while that collides with some object's
 * id of the same family (keys of different families never collide: their
 * suffixes differ). names[i] is malloc'd. */
static pn_status family_names(const char *prefix, char *const *ids, size_t stride, uint32_t n, char **names,
                              errbuf *err)
{
    const char **sorted = mem_malloc((n ? n : 1) * sizeof *sorted);
    if (!sorted) return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the parameter table");
    uint32_t m = 0;
    for (uint32_t i = 0; i < n; ++i) {
        const char *id = *(char *const *)((const char *)ids + i * stride);
        if (id) sorted[m++] = id;
    }
    qsort(sorted, m, sizeof *sorted, cmp_str);
    pn_status st = PN_OK;
    for (uint32_t i = 0; i < n && st == PN_OK; ++i) {
        const char *id = *(char *const *)((const char *)ids + i * stride);
        char buf[96];
        if (id) {
            names[i] = mem_malloc(strlen(id) + 1);
            if (names[i]) strcpy(names[i], id);
        } else {
            int len = snprintf(buf, sizeof buf - 8, "%s_%u", prefix, i);
            const char *key = buf;
            while (bsearch(&key, sorted, m, sizeof *sorted, cmp_str) && len < (int)sizeof buf - 1) {
                buf[len++] = '_';
                buf[len] = 0;
            }
            names[i] = mem_malloc((size_t)len + 1);
            if (names[i]) memcpy(names[i], buf, (size_t)len + 1);
        }
        if (!names[i]) st = pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the parameter table");
    }
    mem_free(sorted);
    return st;
}

static pn_status add_shape(builder *b, const char *name, int32_t i)
{
    const shape *sh = &b->s->shapes[i];
    pn_status st = PN_OK;
    switch (sh->kind) {
    case SHAPE_MESH:
        st = add(b, name, "vertex_positions", PARAM_MESH_POSITIONS, i, 3ull * sh->vertex_count);
        if (st == PN_OK && sh->normals)
            st = add(b, name, "vertex_normals", PARAM_MESH_NORMALS, i, 3ull * sh->vertex_count);
        if (st == PN_OK && sh->texcoords)
            st = add(b, name, "vertex_texcoords", PARAM_MESH_TEXCOORDS, i, 2ull * sh->vertex_count);
        /* its attributes under their own names, as Mitsuba's traverse lists them */
        for (uint32_t k = 0; k < sh->attribute_count && st == PN_OK; ++k) {
            st = add(b, name, sh->attributes[k].name, PARAM_MESH_ATTRIBUTE, i,
                     (uint64_t)sh->attributes[k].channels * sh->vertex_count);
            if (st == PN_OK) b->t.items[b->t.count - 1].item = k;
        }
        break;
    case SHAPE_SPHERE:
        st = add(b, name, "center", PARAM_SPHERE_CENTER, i, 3);
        if (st == PN_OK) st = add(b, name, "radius", PARAM_SPHERE_RADIUS, i, 1);
        break;
    case SHAPE_CURVE: st = add(b, name, "control_points", PARAM_CURVE_CONTROL_POINTS, i, 4ull * sh->cp_count); break;
    case SHAPE_SDF:
        st = add(b, name, "grid", PARAM_SDF_GRID, i,
                 (unsigned long long)sh->grid_res[0] * sh->grid_res[1] * sh->grid_res[2]);
        break;
    case SHAPE_KIND_COUNT: break;
    }
    return st;
}

static pn_status add_bsdf(builder *b, const char *name, int32_t i)
{
    const bsdf *bs = &b->s->bsdfs[i];
    pn_status st = PN_OK;
    /* which slots each kind reads, in Mitsuba's order and names */
    bool refl = false, spec = false, trans = false, alpha = false, ior = false;
    const char *refl_name = "reflectance";
    switch (bs->kind) {
    case BSDF_DIFFUSE: refl = true; break;
    case BSDF_PLASTIC:
    case BSDF_ROUGHPLASTIC: refl = spec = true; refl_name = "diffuse_reflectance"; break;
    case BSDF_CONDUCTOR: spec = ior = true; break;
    case BSDF_ROUGHCONDUCTOR: spec = ior = alpha = true; break;
    case BSDF_DIELECTRIC:
    case BSDF_THINDIELECTRIC: spec = trans = true; break;
    case BSDF_ROUGHDIELECTRIC: spec = trans = alpha = true; break;
    case BSDF_BLENDBSDF: return add_tparam(b, name, "weight", &bs->weight, PARAM_BSDF_WEIGHT, i, 1);
    case BSDF_MASK: return add_tparam(b, name, "opacity", &bs->weight, PARAM_BSDF_WEIGHT, i, 1);
    /* the perturbing texture's texels (a normal map given as a constant has none) and the bump scale; the
     * nested bsdf's parameters are its own */
    case BSDF_NORMALMAP:
        return bs->shading.tex == PN_NONE ? PN_OK : add_tparam(b, name, "normalmap", &bs->shading, PARAM_TEXTURE_DATA, i, 3);
    case BSDF_BUMPMAP:
        st = add_tparam(b, name, "nested_texture", &bs->shading, PARAM_TEXTURE_DATA, i, 3);
        return st != PN_OK ? st : add(b, name, "scale", PARAM_BSDF_SCALE, i, 1);
    case BSDF_KIND_COUNT: break;
    }
    if (refl) st = add_tparam(b, name, refl_name, &bs->reflectance, PARAM_BSDF_REFLECTANCE, i, 3);
    if (st == PN_OK && spec)
        st = add_tparam(b, name, "specular_reflectance", &bs->specular_reflectance, PARAM_BSDF_SPECULAR_REFLECTANCE,
                        i, 3);
    if (st == PN_OK && trans)
        st = add_tparam(b, name, "specular_transmittance", &bs->specular_transmittance,
                        PARAM_BSDF_SPECULAR_TRANSMITTANCE, i, 3);
    if (st == PN_OK && ior) {
        st = add(b, name, "eta", PARAM_BSDF_ETA, i, 3);
        if (st == PN_OK) st = add(b, name, "k", PARAM_BSDF_K, i, 3);
    }
    if (st == PN_OK && alpha && bs->anisotropic) {
        st = add_tparam(b, name, "alpha_u", &bs->alpha, PARAM_BSDF_ALPHA, i, 1);
        if (st == PN_OK) st = add_tparam(b, name, "alpha_v", &bs->alpha_v, PARAM_BSDF_ALPHA_V, i, 1);
    } else if (st == PN_OK && alpha) {
        st = add_tparam(b, name, "alpha", &bs->alpha, PARAM_BSDF_ALPHA, i, 1);
    }
    return st;
}

static pn_status add_emitter(builder *b, const char *name, int32_t i)
{
    const emitter *e = &b->s->emitters[i];
    switch (e->kind) {
    case EMITTER_AREA:
    case EMITTER_CONSTANT: return add_tparam(b, name, "radiance", &e->radiance, PARAM_EMITTER_RADIANCE, i, 3);
    case EMITTER_POINT:
    case EMITTER_SPOT: {
        /* Mitsuba's traverse: intensity, and texture.data when it has one */
        pn_status st = add(b, name, "intensity.value", PARAM_EMITTER_INTENSITY, i, 3);
        if (st != PN_OK || e->radiance.tex == PN_NONE) return st;
        return add_tparam(b, name, "texture", &e->radiance, PARAM_EMITTER_RADIANCE, i, 3);
    }
    case EMITTER_PROJECTOR: {
        pn_status st = add_tparam(b, name, "irradiance", &e->radiance, PARAM_EMITTER_RADIANCE, i, 3);
        return st != PN_OK ? st : add(b, name, "scale", PARAM_EMITTER_SCALE, i, 1);
    }
    case EMITTER_DIRECTIONAL: return add(b, name, "irradiance.value", PARAM_EMITTER_IRRADIANCE, i, 3);
    case EMITTER_ENVMAP: {
        pn_status st = add(b, name, "scale", PARAM_EMITTER_SCALE, i, 1);
        if (st != PN_OK || e->tex < 0 || (uint32_t)e->tex >= b->s->texture_count) return st;
        const texture *t = &b->s->textures[e->tex];
        if (!t->data) return PN_OK;
        return add(b, name, "data", PARAM_TEXTURE_DATA, e->tex, 3ull * t->width * t->height);
    }
    case EMITTER_KIND_COUNT: break;
    }
    return PN_OK;
}

/* One family: names, then entries. */
typedef pn_status (*add_fn)(builder *b, const char *name, int32_t i);

static pn_status add_family(builder *b, const char *prefix, char *const *ids, size_t stride, uint32_t n, add_fn fn)
{
    if (n == 0) return PN_OK;
    char **names = mem_calloc(n, sizeof *names);
    if (!names) return pn_error(b->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the parameter table");
    pn_status st = family_names(prefix, ids, stride, n, names, b->err);
    for (uint32_t i = 0; i < n && st == PN_OK; ++i) st = fn(b, names[i], (int32_t)i);
    for (uint32_t i = 0; i < n; ++i) mem_free(names[i]);
    mem_free(names);
    return st;
}

pn_status param_table_build(param_table *t, const scene *s, errbuf *err)
{
    builder b;
    memset(&b, 0, sizeof b);
    b.s = s;
    b.err = err;
    pn_status st = PN_OK;
    if (s->shape_count)
        st = add_family(&b, "shape", &s->shapes[0].id, sizeof(shape), s->shape_count, add_shape);
    if (st == PN_OK && s->bsdf_count)
        st = add_family(&b, "bsdf", &s->bsdfs[0].id, sizeof(bsdf), s->bsdf_count, add_bsdf);
    if (st == PN_OK && s->emitter_count)
        st = add_family(&b, "emitter", &s->emitters[0].id, sizeof(emitter), s->emitter_count, add_emitter);
    if (st != PN_OK) {
        param_table_free(&b.t);
        return st;
    }
    param_table_free(t);
    *t = b.t;
    return PN_OK;
}

void param_table_free(param_table *t)
{
    for (uint32_t i = 0; i < t->count; ++i) mem_free(t->items[i].key);
    mem_free(t->items);
    t->items = NULL;
    t->count = 0;
}

float *param_data(scene *s, const param *p)
{
    switch (p->kind) {
    case PARAM_MESH_POSITIONS: return s->shapes[p->object].positions;
    case PARAM_MESH_NORMALS: return s->shapes[p->object].normals;
    case PARAM_MESH_TEXCOORDS: return s->shapes[p->object].texcoords;
    case PARAM_SPHERE_CENTER: return &s->shapes[p->object].center.x;
    case PARAM_SPHERE_RADIUS: return &s->shapes[p->object].radius;
    case PARAM_CURVE_CONTROL_POINTS: return s->shapes[p->object].control_points;
    case PARAM_SDF_GRID: return s->shapes[p->object].grid;
    case PARAM_BSDF_REFLECTANCE: return &s->bsdfs[p->object].reflectance.value.x;
    case PARAM_BSDF_SPECULAR_REFLECTANCE: return &s->bsdfs[p->object].specular_reflectance.value.x;
    case PARAM_BSDF_SPECULAR_TRANSMITTANCE: return &s->bsdfs[p->object].specular_transmittance.value.x;
    case PARAM_BSDF_ALPHA: return &s->bsdfs[p->object].alpha.value.x;
    case PARAM_BSDF_ALPHA_V: return &s->bsdfs[p->object].alpha_v.value.x;
    case PARAM_BSDF_WEIGHT: return &s->bsdfs[p->object].weight.value.x;
    case PARAM_BSDF_ETA: return &s->bsdfs[p->object].eta.x;
    case PARAM_BSDF_K: return &s->bsdfs[p->object].k.x;
    case PARAM_EMITTER_RADIANCE: return &s->emitters[p->object].radiance.value.x;
    case PARAM_EMITTER_INTENSITY: return &s->emitters[p->object].intensity.x;
    case PARAM_EMITTER_IRRADIANCE: return &s->emitters[p->object].irradiance.x;
    /* envmap lookups multiply by e->scale (radiance.value only mirrors it at load) */
    case PARAM_EMITTER_SCALE: return &s->emitters[p->object].scale;
    case PARAM_TEXTURE_DATA: return s->textures[p->object].data;
    case PARAM_MESH_ATTRIBUTE: return s->shapes[p->object].attributes[p->item].data;
    case PARAM_BSDF_SCALE: return &s->bsdfs[p->object].bump_scale;
    case PARAM_KIND_COUNT: break;
    }
    return NULL;
}

int32_t param_table_find(const param_table *t, const char *key)
{
    for (uint32_t i = 0; i < t->count; ++i)
        if (strcmp(t->items[i].key, key) == 0) return (int32_t)i;
    return -1;
}

/* True when a and b list the same entries, so that a rebuilt table can be
 * dropped and the keys handed out before stay valid. */
static bool same_table(const param_table *a, const param_table *b)
{
    if (a->count != b->count) return false;
    for (uint32_t i = 0; i < a->count; ++i) {
        const param *p = &a->items[i], *q = &b->items[i];
        if (p->kind != q->kind || p->object != q->object || p->size != q->size || strcmp(p->key, q->key) != 0)
            return false;
    }
    return true;
}

pn_status param_table_update(param_table *t, const scene *s, errbuf *err)
{
    param_table fresh;
    memset(&fresh, 0, sizeof fresh);
    pn_status st = param_table_build(&fresh, s, err);
    if (st != PN_OK) return st;
    if (t->items && same_table(&fresh, t)) {
        param_table_free(&fresh);
    } else {
        param_table_free(t);
        *t = fresh;
    }
    return PN_OK;
}
