/* Public scene functions: loading, commit (scene/commit.c derives the
 * data), descriptions. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/pn_scene.h"
#include "core/alloc.h"
#include "io/loader.h"
#include "render/boundary.h"
#include "scene/builtin.h"

/* scene_commit, then the parameter table after a full commit (a refresh
 * changes no parameter's size). A kept guide does not survive a new
 * topology, other integrator settings or other emitters. */
static pn_status commit(pn_context *ctx, struct pn_scene *sc)
{
    bool full = commit_is_full(&sc->cs, &sc->s);
    if (full || sc->cs.integrator_changed || sc->cs.emitters_changed) boundary_guides_reset(sc->guides);
    pn_status st = scene_commit(ctx, &sc->s, &sc->cs);
    if (st == PN_OK && full) st = param_table_update(&sc->params, &sc->s, &ctx->err);
    return st;
}

pn_status scene_commit_all(pn_context *ctx, struct pn_scene *sc)
{
    commit_mark_all(&sc->cs);
    return commit(ctx, sc);
}

static pn_status finish_load(pn_context *ctx, struct pn_scene *sc, pn_status st, pn_scene **out)
{
    if (st == PN_OK) st = commit(ctx, sc);
    if (st != PN_OK) {
        pn_scene_destroy(sc);
        return st;
    }
    *out = sc;
    return PN_OK;
}

static struct pn_scene *new_scene(pn_context *ctx)
{
    struct pn_scene *sc = mem_calloc(1, sizeof *sc);
    if (!sc) return NULL;
    sc->ctx = ctx;
    if (!(sc->guides = boundary_guides_create())) {
        mem_free(sc);
        return NULL;
    }
    return sc;
}

pn_status pn_scene_load_file(pn_context *ctx, const char *path, const pn_define *defines, size_t define_count,
                             pn_scene **out)
{
    if (!ctx) return PN_ERROR_INVALID_ARGUMENT;
    if (!path || !out || (define_count && !defines))
        return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_scene_load_file: invalid arguments");
    *out = NULL;
    struct pn_scene *sc = new_scene(ctx);
    if (!sc) return pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory");
    scene_load_opts o = {defines, define_count, ctx->texture_budget, ctx->strict, &ctx->warnings};
    pn_status st = scene_load_xml_file_opts(&sc->s, path, &o, &ctx->err);
    return finish_load(ctx, sc, st, out);
}

pn_status pn_scene_load_string(pn_context *ctx, const char *xml, const char *base_dir, const pn_define *defines,
                               size_t define_count, pn_scene **out)
{
    if (!ctx) return PN_ERROR_INVALID_ARGUMENT;
    if (!xml || !out || (define_count && !defines))
        return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_scene_load_string: invalid arguments");
    *out = NULL;
    struct pn_scene *sc = new_scene(ctx);
    if (!sc) return pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory");
    scene_load_opts o = {defines, define_count, ctx->texture_budget, ctx->strict, &ctx->warnings};
    pn_status st = scene_load_xml_string_opts(&sc->s, xml, base_dir, &o, &ctx->err);
    return finish_load(ctx, sc, st, out);
}

pn_status pn_scene_load_builtin(pn_context *ctx, const char *name, pn_scene **out)
{
    if (!ctx) return PN_ERROR_INVALID_ARGUMENT;
    if (!name || !out) return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_scene_load_builtin: invalid arguments");
    *out = NULL;
    struct pn_scene *sc = new_scene(ctx);
    if (!sc) return pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory");
    pn_status st = scene_build_builtin(&sc->s, name, &ctx->err);
    return finish_load(ctx, sc, st, out);
}

pn_status pn_scene_commit(pn_context *ctx, pn_scene *sc)
{
    if (!ctx) return PN_ERROR_INVALID_ARGUMENT;
    if (!sc) return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_scene_commit: scene is NULL");
    return commit(ctx, sc);
}

void pn_scene_destroy(pn_scene *sc)
{
    if (!sc) return;
    commit_state_free(&sc->cs);
    boundary_guides_free(sc->guides);
    param_table_free(&sc->params);
    scene_clear(&sc->s);
    mem_free(sc);
}

pn_status pn_scene_set_sensor(pn_context *ctx, pn_scene *sc, uint32_t index)
{
    if (!ctx) return PN_ERROR_INVALID_ARGUMENT;
    if (!sc) return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_scene_set_sensor: no scene");
    scene *s = &sc->s;
    uint32_t count = s->sensor_count > 0 ? s->sensor_count : 1;
    if (index >= count)
        return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "sensor %u does not exist: the scene has %u (0 .. %u)",
                        index, count, count - 1);
    if (index == s->sensor_index) return PN_OK;
    s->sensor = s->sensors[index];
    s->sensor_index = index;
    boundary_guides_reset(sc->guides); /* a guide is built for one camera */
    return PN_OK;
}

pn_status pn_scene_get_info(const pn_scene *sc, pn_scene_info *info)
{
    if (!sc || !info) return PN_ERROR_INVALID_ARGUMENT;
    const scene *s = &sc->s;
    memset(info, 0, sizeof *info);
    info->width = s->sensor.width;
    info->height = s->sensor.height;
    info->spp = s->sensor.spp;
    info->seed = s->sensor.seed;
    info->sensor_count = s->sensor_count > 0 ? s->sensor_count : 1;
    info->sensor = s->sensor_index;
    info->shape_count = s->shape_count;
    info->bsdf_count = s->bsdf_count;
    info->emitter_count = s->emitter_count;
    info->texture_count = s->texture_count;
    for (uint32_t i = 0; i < s->shape_count; ++i)
        if (s->shapes[i].kind == SHAPE_MESH) info->triangle_count += s->shapes[i].face_count;
    info->integrator = integrator_kind_names[s->integrator.kind];
    info->max_depth = s->integrator.max_depth;
    return PN_OK;
}

static void rgb_str(char *buf, size_t n, const char *name, const tparam *t)
{
    if (t->tex != PN_NONE)
        snprintf(buf, n, "%s=texture", name);
    else
        snprintf(buf, n, "%s=(%g %g %g)", name, (double)t->value.x, (double)t->value.y, (double)t->value.z);
}

/* The error of pn_scene_describe for an index out of range. */
static pn_status describe_range(pn_scene *sc, const char *what, uint32_t index, uint32_t count)
{
    return pn_error(&sc->ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_scene_describe: %s %u out of range (the scene has %u)",
                    what, index, count);
}

/* A shape's line of pn_scene_describe, in sc->detail. */
static void describe_shape(pn_scene *sc, const shape *sh)
{
    if (sh->kind == SHAPE_MESH)
        snprintf(sc->detail, sizeof sc->detail, "%u vertices, %u triangles%s%s, area %g, bsdf #%d%s",
                 sh->vertex_count, sh->face_count, sh->normals && !sh->face_normals ? ", normals" : "",
                 sh->texcoords ? ", uv" : "", (double)sh->area, sh->bsdf,
                 sh->emitter != PN_NONE ? ", emitter" : "");
    else if (sh->kind == SHAPE_CURVE)
        snprintf(sc->detail, sizeof sc->detail, "%s, %u control points, %u segments, %u curves, bsdf #%d%s",
                 sh->curve_linear ? "linear" : "B-spline", sh->cp_count, sh->segment_count, sh->curve_count,
                 sh->bsdf, sh->emitter != PN_NONE ? ", emitter" : "");
    else if (sh->kind == SHAPE_SDF)
        snprintf(sc->detail, sizeof sc->detail, "%u x %u x %u grid, %s normals, bsdf #%d%s", sh->grid_res[0],
                 sh->grid_res[1], sh->grid_res[2], sh->grid_smooth ? "smooth" : "analytic", sh->bsdf,
                 sh->emitter != PN_NONE ? ", emitter" : "");
    else
        snprintf(sc->detail, sizeof sc->detail, "center (%g %g %g), radius %g, bsdf #%d%s",
                 (double)sh->center.x, (double)sh->center.y, (double)sh->center.z, (double)sh->radius,
                 sh->bsdf, sh->emitter != PN_NONE ? ", emitter" : "");
}

/* A bsdf's line of pn_scene_describe, in sc->detail. */
static void describe_bsdf(pn_scene *sc, const bsdf *bs)
{
    char a[160], b[160];
    switch (bs->kind) {
    case BSDF_DIFFUSE: rgb_str(a, sizeof a, "reflectance", &bs->reflectance); b[0] = 0; break;
    case BSDF_PLASTIC:
    case BSDF_ROUGHPLASTIC: rgb_str(a, sizeof a, "diffuse_reflectance", &bs->reflectance); snprintf(b, sizeof b, " ior %g", (double)(bs->int_ior / bs->ext_ior)); break;
    case BSDF_CONDUCTOR:
    case BSDF_ROUGHCONDUCTOR:
        snprintf(a, sizeof a, "eta=(%g %g %g) k=(%g %g %g)", (double)bs->eta.x, (double)bs->eta.y,
                 (double)bs->eta.z, (double)bs->k.x, (double)bs->k.y, (double)bs->k.z);
        b[0] = 0;
        break;
    case BSDF_DIELECTRIC:
    case BSDF_ROUGHDIELECTRIC:
    case BSDF_THINDIELECTRIC:
        snprintf(a, sizeof a, "ior %g", (double)(bs->int_ior / bs->ext_ior));
        b[0] = 0;
        break;
    case BSDF_BLENDBSDF:
        snprintf(a, sizeof a, "weight %g of bsdfs %d and %d", (double)bs->weight.value.x, (int)bs->nested[0],
                 (int)bs->nested[1]);
        b[0] = 0;
        break;
    case BSDF_MASK:
        snprintf(a, sizeof a, "opacity %g of bsdf %d", (double)bs->weight.value.x, (int)bs->nested[0]);
        b[0] = 0;
        break;
    case BSDF_NORMALMAP:
        snprintf(a, sizeof a, "normal map texture %d over bsdf %d", (int)bs->shading.tex, (int)bs->nested[0]);
        b[0] = 0;
        break;
    case BSDF_BUMPMAP:
        snprintf(a, sizeof a, "height texture %d, scale %g, over bsdf %d", (int)bs->shading.tex,
                 (double)bs->bump_scale, (int)bs->nested[0]);
        b[0] = 0;
        break;
    case BSDF_KIND_COUNT: a[0] = b[0] = 0; break;
    }
    if (bs->kind == BSDF_ROUGHCONDUCTOR || bs->kind == BSDF_ROUGHDIELECTRIC) {
        size_t l = strlen(b);
        snprintf(b + l, sizeof b - l, " %s alpha=%g", bs->distribution == MICROFACET_GGX ? "ggx" : "beckmann",
                 (double)bs->alpha.value.x);
        if (bs->anisotropic) {
            l = strlen(b);
            snprintf(b + l, sizeof b - l, " alpha_v=%g", (double)bs->alpha_v.value.x);
        }
    }
    snprintf(sc->detail, sizeof sc->detail, "%s%s%s", a, b, bs->twosided ? " twosided" : "");
}

/* An emitter's line of pn_scene_describe, in sc->detail. */
static void describe_emitter(pn_scene *sc, const emitter *e)
{
    char a[160];
    switch (e->kind) {
    case EMITTER_AREA: rgb_str(a, sizeof a, "radiance", &e->radiance); snprintf(sc->detail, sizeof sc->detail, "%s on shape #%d", a, e->shape); break;
    case EMITTER_CONSTANT: rgb_str(sc->detail, sizeof sc->detail, "radiance", &e->radiance); break;
    case EMITTER_ENVMAP: snprintf(sc->detail, sizeof sc->detail, "texture #%d scale %g", e->tex, (double)e->scale); break;
    case EMITTER_DIRECTIONAL:
        snprintf(sc->detail, sizeof sc->detail, "irradiance (%g %g %g) direction (%g %g %g)", (double)e->irradiance.x,
                 (double)e->irradiance.y, (double)e->irradiance.z, (double)e->direction.x,
                 (double)e->direction.y, (double)e->direction.z);
        break;
    case EMITTER_POINT:
        snprintf(sc->detail, sizeof sc->detail, "intensity (%g %g %g) at (%g %g %g)", (double)e->intensity.x,
                 (double)e->intensity.y, (double)e->intensity.z, (double)e->position.x,
                 (double)e->position.y, (double)e->position.z);
        break;
    case EMITTER_SPOT:
        snprintf(sc->detail, sizeof sc->detail, "intensity (%g %g %g) at (%g %g %g), cutoff %g, beam %g degrees",
                 (double)e->intensity.x, (double)e->intensity.y, (double)e->intensity.z, (double)e->position.x,
                 (double)e->position.y, (double)e->position.z, (double)e->cutoff_angle, (double)e->beam_width);
        if (e->radiance.tex != PN_NONE) {
            size_t n = strlen(sc->detail);
            snprintf(sc->detail + n, sizeof sc->detail - n, ", texture #%d", e->radiance.tex);
        }
        break;
    case EMITTER_PROJECTOR:
        if (e->radiance.tex != PN_NONE)
            snprintf(sc->detail, sizeof sc->detail, "irradiance texture #%d", e->radiance.tex);
        else
            snprintf(sc->detail, sizeof sc->detail, "irradiance (%g %g %g)", (double)e->radiance.value.x,
                     (double)e->radiance.value.y, (double)e->radiance.value.z);
        {
            size_t n = strlen(sc->detail);
            snprintf(sc->detail + n, sizeof sc->detail - n, " at (%g %g %g), fov %g, scale %g",
                     (double)e->position.x, (double)e->position.y, (double)e->position.z, (double)e->fov,
                     (double)e->scale);
        }
        break;
    case EMITTER_KIND_COUNT: sc->detail[0] = 0; break;
    }
}

pn_status pn_scene_describe(pn_scene *sc, pn_object_kind kind, uint32_t index, pn_object_desc *out)
{
    if (!sc || !out) return PN_ERROR_INVALID_ARGUMENT;
    const scene *s = &sc->s;
    switch (kind) {
    case PN_OBJECT_SHAPE: {
        if (index >= s->shape_count) return describe_range(sc, "shape", index, s->shape_count);
        const shape *sh = &s->shapes[index];
        out->id = sh->id ? sh->id : "";
        out->type = shape_kind_names[sh->kind];
        describe_shape(sc, sh);
        break;
    }
    case PN_OBJECT_BSDF: {
        if (index >= s->bsdf_count) return describe_range(sc, "bsdf", index, s->bsdf_count);
        const bsdf *bs = &s->bsdfs[index];
        out->id = bs->id ? bs->id : "";
        out->type = bsdf_kind_names[bs->kind];
        describe_bsdf(sc, bs);
        break;
    }
    case PN_OBJECT_EMITTER: {
        if (index >= s->emitter_count) return describe_range(sc, "emitter", index, s->emitter_count);
        const emitter *e = &s->emitters[index];
        out->id = e->id ? e->id : "";
        out->type = emitter_kind_names[e->kind];
        describe_emitter(sc, e);
        break;
    }
    case PN_OBJECT_TEXTURE: {
        if (index >= s->texture_count) return describe_range(sc, "texture", index, s->texture_count);
        const texture *t = &s->textures[index];
        out->id = t->id ? t->id : "";
        out->type = "bitmap";
        snprintf(sc->detail, sizeof sc->detail, "%u x %u", t->width, t->height);
        break;
    }
    default: return PN_ERROR_INVALID_ARGUMENT;
    }
    out->detail = sc->detail;
    return PN_OK;
}

/* Copies n floats from src into a new allocation (NULL when src is NULL). */
static pn_status copy_array(const void *src, size_t bytes, void **out)
{
    *out = NULL;
    if (!src) return PN_OK;
    *out = mem_malloc(bytes ? bytes : 1);
    if (!*out) return PN_ERROR_OUT_OF_MEMORY;
    memcpy(*out, src, bytes);
    return PN_OK;
}

/* Checks the arrays of pn_scene_set_mesh; the message goes on err. */
static pn_status check_mesh_arrays(errbuf *err, const char *name, const float *positions, uint32_t vertex_count,
                                   const uint32_t *faces, uint32_t face_count, const float *texcoords)
{
    if (!positions || !faces || vertex_count < 3 || face_count < 1)
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT,
                        "pn_scene_set_mesh('%s'): a mesh needs positions and faces (%u vertices, %u faces given)", name,
                        vertex_count, face_count);
    if (vertex_count > (1u << 28) || face_count > (1u << 28))
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "pn_scene_set_mesh('%s'): at most 2^28 vertices and faces", name);
    for (size_t i = 0; i < 3u * (size_t)vertex_count; ++i)
        if (!isfinite(positions[i]))
            return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "pn_scene_set_mesh('%s'): position of vertex %zu is not finite",
                            name, i / 3u);
    for (size_t i = 0; texcoords && i < 2u * (size_t)vertex_count; ++i)
        if (!isfinite(texcoords[i]))
            return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "pn_scene_set_mesh('%s'): texcoord of vertex %zu is not finite",
                            name, i / 2u);
    for (size_t i = 0; i < 3u * (size_t)face_count; ++i)
        if (faces[i] >= vertex_count)
            return pn_error(err, PN_ERROR_INVALID_ARGUMENT,
                            "pn_scene_set_mesh('%s'): face %zu names vertex %u, but the mesh has %u", name, i / 3u, faces[i],
                            vertex_count);
    return PN_OK;
}

/* The shape index of mesh `name` (as its keys name it), or -1. */
static int32_t find_mesh(const struct pn_scene *sc, const char *name)
{
    char key[160];
    int n = snprintf(key, sizeof key, "%s.vertex_positions", name);
    if (n < 0 || (size_t)n >= sizeof key) return -1;
    int32_t pi = param_table_find(&sc->params, key);
    return pi < 0 ? -1 : sc->params.items[pi].object;
}

pn_status pn_scene_mesh_faces(const pn_scene *sc, const char *name, uint32_t *faces, uint32_t capacity,
                              uint32_t *face_count)
{
    if (!sc) return PN_ERROR_INVALID_ARGUMENT;
    if (!name || !face_count)
        return pn_error(&sc->ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_scene_mesh_faces: NULL name or face_count");
    int32_t si = find_mesh(sc, name);
    if (si < 0) return pn_error(&sc->ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_scene_mesh_faces: the scene has no mesh '%s'", name);
    const shape *sh = &sc->s.shapes[si];
    *face_count = sh->face_count;
    if (faces && capacity >= sh->face_count) memcpy(faces, sh->faces, 3u * (size_t)sh->face_count * sizeof(uint32_t));
    return PN_OK;
}

pn_status pn_scene_set_mesh(pn_context *ctx, pn_scene *sc, const char *name, const float *positions,
                            uint32_t vertex_count, const uint32_t *faces, uint32_t face_count, const float *texcoords)
{
    if (!ctx) return PN_ERROR_INVALID_ARGUMENT;
    if (!sc || !name) return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_scene_set_mesh: scene and name must not be NULL");
    int32_t si = find_mesh(sc, name);
    if (si < 0) return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_scene_set_mesh: the scene has no mesh '%s'", name);
    pn_status st = check_mesh_arrays(&ctx->err, name, positions, vertex_count, faces, face_count, texcoords);
    if (st != PN_OK) return st;
    void *p = NULL, *f = NULL, *t = NULL;
    size_t nv = vertex_count, nf = face_count;
    if (copy_array(positions, nv * 3u * sizeof(float), &p) != PN_OK ||
        copy_array(faces, nf * 3u * sizeof(uint32_t), &f) != PN_OK ||
        copy_array(texcoords, nv * 2u * sizeof(float), &t) != PN_OK) {
        mem_free(p);
        mem_free(f);
        mem_free(t);
        return pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "pn_scene_set_mesh('%s'): out of memory", name);
    }
    shape *sh = &sc->s.shapes[si];
    mem_free(sh->positions);
    mem_free(sh->faces);
    mem_free(sh->texcoords);
    mem_free(sh->normals);
    mem_free(sh->topo);
    sh->positions = p;
    sh->faces = f;
    sh->texcoords = t;
    sh->normals = NULL;
    sh->topo = NULL;
    sh->vertex_count = vertex_count;
    sh->face_count = face_count;
    return scene_commit_all(ctx, sc);
}

pn_status pn_scene_set_integrator_option(pn_context *ctx, pn_scene *sc, const char *name, const char *value)
{
    if (!ctx) return PN_ERROR_INVALID_ARGUMENT;
    if (!sc || !name || !value)
        return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_scene_set_integrator_option: NULL argument");
    /* a byte copy: the option is set in place, so equal bytes mean no change (a loop that passes the same
     * options with every render keeps what the commit derived, and a kept guide) */
    integrator before;
    memcpy(&before, &sc->s.integrator, sizeof before);
    pn_status st = scene_set_integrator_option(&sc->s, name, value, &ctx->err);
    if (st != PN_OK) return st;
    if (memcmp(&before, &sc->s.integrator, sizeof before) == 0) return PN_OK;
    commit_mark_integrator(&sc->cs);
    return commit(ctx, sc);
}
