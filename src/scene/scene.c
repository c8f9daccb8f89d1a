/* Scene containers: kind names, growable arrays, Mitsuba's defaults, release. */
#include "scene/scene.h"

#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"

#define PN_NAME_ITEM(e, s) s,
const char *const shape_kind_names[SHAPE_KIND_COUNT] = {PN_SHAPE_KINDS(PN_NAME_ITEM)};
const char *const bsdf_kind_names[BSDF_KIND_COUNT] = {PN_BSDF_KINDS(PN_NAME_ITEM)};
const char *const emitter_kind_names[EMITTER_KIND_COUNT] = {PN_EMITTER_KINDS(PN_NAME_ITEM)};
const char *const integrator_kind_names[INTEGRATOR_KIND_COUNT] = {PN_INTEGRATOR_KINDS(PN_NAME_ITEM)};
const char *const rfilter_kind_names[RFILTER_KIND_COUNT] = {PN_RFILTER_KINDS(PN_NAME_ITEM)};
const char *const sensor_kind_names[SENSOR_KIND_COUNT] = {PN_SENSOR_KINDS(PN_NAME_ITEM)};
const char *const guiding_mode_names[GUIDING_MODE_COUNT] = {PN_GUIDING_MODES(PN_NAME_ITEM)};
const char *const proj_seed_mode_names[PROJ_SEED_MODE_COUNT] = {PN_PROJ_SEEDS(PN_NAME_ITEM)};
const char *const proj_mode_names[PROJ_MODE_COUNT] = {PN_PROJ_MODES(PN_NAME_ITEM)};

/* Appends one zeroed element of `size` bytes to *arr (length *count). */
static int32_t grow(void **arr, uint32_t *count, size_t size)
{
    if (*count >= (uint32_t)INT32_MAX) return -1;
    void *p = mem_realloc(*arr, size * (*count + 1u));
    if (!p) return -1;
    *arr = p;
    memset((char *)p + size * *count, 0, size);
    return (int32_t)(*count)++;
}

int32_t scene_add_shape(scene *s)
{
    int32_t i = grow((void **)&s->shapes, &s->shape_count, sizeof(shape));
    if (i >= 0) s->shapes[i].bsdf = s->shapes[i].emitter = PN_NONE;
    return i;
}
int32_t scene_add_bsdf(scene *s) { return grow((void **)&s->bsdfs, &s->bsdf_count, sizeof(bsdf)); }
int32_t scene_add_emitter(scene *s)
{
    int32_t i = grow((void **)&s->emitters, &s->emitter_count, sizeof(emitter));
    if (i >= 0) s->emitters[i].shape = s->emitters[i].tex = PN_NONE;
    return i;
}
int32_t scene_add_texture(scene *s) { return grow((void **)&s->textures, &s->texture_count, sizeof(texture)); }

static tparam tconst(float v)
{
    tparam t;
    t.value = v3s(v);
    t.tex = PN_NONE;
    return t;
}

void bsdf_set_defaults(bsdf *b, bsdf_kind kind)
{
    char *id = b->id;
    memset(b, 0, sizeof *b);
    b->id = id;
    b->kind = kind;
    b->reflectance = tconst(0.5f);
    b->specular_reflectance = tconst(1.0f);
    b->specular_transmittance = tconst(1.0f);
    b->alpha = tconst(0.1f);
    b->alpha_v = tconst(0.1f);
    b->weight = tconst(0.5f); /* a mask's default opacity; a blend's weight is required */
    b->nested[0] = b->nested[1] = PN_NONE;
    b->shading = tconst(0.5f);
    b->bump_scale = 1.0f;
    b->flip_invalid_normals = true;
    b->shadowing = true;
    b->distribution = MICROFACET_BECKMANN;
    b->sample_visible = true;
    /* material "none": a perfect mirror, flagged by eta = k = 0 */
    b->eta = v3s(0.0f);
    b->k = v3s(0.0f);
    b->ext_ior = 1.000277f; /* air */
    b->int_ior = kind == BSDF_PLASTIC || kind == BSDF_ROUGHPLASTIC ? 1.49f : 1.5046f; /* polypropylene / bk7 */
    b->nonlinear = false;
}

void emitter_set_defaults(emitter *e, emitter_kind kind)
{
    char *id = e->id;
    memset(e, 0, sizeof *e);
    e->id = id;
    e->kind = kind;
    e->radiance = tconst(1.0f);
    e->intensity = v3s(1.0f);
    e->irradiance = v3s(1.0f);
    e->shape = PN_NONE;
    e->tex = PN_NONE;
    e->direction = v3(0.0f, 0.0f, 1.0f);
    e->to_world = mat4_identity();
    e->to_local = mat4_identity();
    e->scale = 1.0f;
}

void sensor_set_defaults(sensor *c)
{
    memset(c, 0, sizeof *c);
    c->to_world = mat4_identity();
    c->fov = 39.597755f; /* Mitsuba's default 50 mm focal length on a 36 mm film, x axis */
    c->fov_axis = 'x';
    c->near_clip = 1e-2f;
    c->far_clip = 1e4f;
    c->focus_distance = 1e4f;
    c->width = 768;
    c->height = 576;
    c->rfilter = RFILTER_GAUSSIAN;
    c->rfilter_stddev = 0.5f;
    c->sample_border = false;
    c->spp = 4;
    c->seed = 0;
}

void integrator_set_defaults(integrator *it, integrator_kind kind)
{
    memset(it, 0, sizeof *it);
    it->kind = kind;
    it->max_depth = -1;
    it->rr_depth = 5;
    it->hide_emitters = false;
    it->antithetic = true;
    it->emitter_samples = 1;
    it->bsdf_samples = 1;
    it->sppc = it->sppp = it->sppi = -1;
    /* the projective octree, as in Mitsuba (bench/boundary: the best guide
     * at equal time on every benchmark scene) */
    it->guiding = GUIDING_OCTREE;
    it->guiding_proj = true;
    it->proj_seed_spp = -1;
    it->grid_spc = 1;
    it->guiding_mix = 0.05f;
    it->project_seed = PROJ_SEED_BOTH;
    it->proj_mode = PROJ_HYBRID;
    it->proj_walk_steps = 30;
    it->octree_leaf_spp = 32;
    it->octree_point_threshold = 0.1f;
    it->octree_grid_share = 0.3f;
    it->emitter_outlines = false;
}

void scene_clear(scene *s)
{
    for (uint32_t i = 0; i < s->shape_count; ++i) {
        shape *sh = &s->shapes[i];
        mem_free(sh->id);
        mem_free(sh->positions);
        mem_free(sh->normals);
        mem_free(sh->texcoords);
        mem_free(sh->faces);
        for (uint32_t k = 0; k < sh->attribute_count; ++k) {
            mem_free(sh->attributes[k].name);
            mem_free(sh->attributes[k].data);
        }
        mem_free(sh->attributes);
        distrib1d_free(&sh->area_distrib);
        mem_free(sh->face_normals_cache);
        mem_free(sh->derived_normals);
        mem_free(sh->topo);
        mem_free(sh->control_points);
        mem_free(sh->segments);
        mem_free(sh->curve_first);
        mem_free(sh->grid);
    }
    for (uint32_t i = 0; i < s->bsdf_count; ++i) mem_free(s->bsdfs[i].id);
    for (uint32_t i = 0; i < s->emitter_count; ++i) {
        mem_free(s->emitters[i].id);
        distrib2d_free(&s->emitters[i].env_distrib);
    }
    for (uint32_t i = 0; i < s->texture_count; ++i) {
        mem_free(s->textures[i].id);
        mem_free(s->textures[i].data);
        mem_free(s->textures[i].attribute);
    }
    mem_free(s->sensors);
    mem_free(s->shapes);
    mem_free(s->bsdfs);
    mem_free(s->emitters);
    mem_free(s->textures);
    mem_free(s->path);
    memset(s, 0, sizeof *s);
}
