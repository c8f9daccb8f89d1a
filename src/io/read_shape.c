/* Shape readers: one per plugin type, registered in shape_readers; the
 * family reads the properties every shape has and its bsdf and emitter. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "io/curve_io.h"
#include "io/loader_internal.h"
#include "bsdfs/bsdf.h"
#include "textures/texture.h"
#include "io/mesh_io.h"
#include "io/vol_io.h"
#include "scene/procedural.h"

#define DISK_SEGMENTS 128u
#define CYLINDER_SEGMENTS 128u

/* A shape reader fills sh's geometry in world space (to_world applied). */
typedef pn_status (*shape_reader)(loader *ld, props *ps, shape *sh, mat4 to_world);

/* ---- meshes -------------------------------------------------------------------- */
/* Moves a mesh to world space and validates it; origin names it in messages
 * (NULL: the plugin type). */
static pn_status finish_mesh(loader *ld, props *ps, shape *sh, mat4 to_world, const char *origin)
{
    mesh_transform(sh, to_world);
    uint32_t removed = 0;
    pn_status st = mesh_validate(sh, origin ? origin : xml_attr_get(ps->owner, "type"), &removed, ld->err);
    return st == PN_OK ? st : ld_rewrap(ld, ps->owner, st, ps->what);
}

static pn_status read_mesh_file(loader *ld, props *ps, shape *sh, mat4 to_world, bool obj)
{
    char *path = NULL;
    bool flip_tex = true;
    pn_status st;
    if ((st = ld_get_filename(ld, ps, &path)) != PN_OK ||
        (st = ld_get_bool(ld, ps, "face_normals", &sh->face_normals)) != PN_OK)
        goto done;
    if (obj && (st = ld_get_bool(ld, ps, "flip_tex_coords", &flip_tex)) != PN_OK) goto done;
    st = obj ? mesh_read_obj(path, sh, ld->err) : mesh_read_ply(path, sh, ld->err);
    if (st != PN_OK) {
        st = ld_rewrap(ld, ps->owner, st, ps->what);
        goto done;
    }
    if (obj && flip_tex) mesh_flip_texcoords(sh);
    for (uint32_t k = 0; k < sh->attribute_count; ++k)
        if (sh->attributes[k].integer && sh->attributes[k].channels == 3 &&
            (st = ld_warn(ld, ps->owner,
                          "mesh attribute '%s' of %s has integer fields, taken as they are (as Mitsuba does): "
                          "colours are expected in [0, 1]",
                          sh->attributes[k].name, path)) != PN_OK)
            goto done;
    st = finish_mesh(ld, ps, sh, to_world, path);
done:
    mem_free(path);
    return st;
}

/* serialized: filename, shape_index (0), face_normals (the file's flag
 * unless given); texture coordinates are taken as stored (Mitsuba's). */
static pn_status read_serialized(loader *ld, props *ps, shape *sh, mat4 to_world)
{
    char *path = NULL;
    long long index = 0;
    bool file_face_normals = false;
    pn_status st;
    if ((st = ld_get_filename(ld, ps, &path)) != PN_OK ||
        (st = ld_get_int(ld, ps, "shape_index", 0, INT32_MAX, &index)) != PN_OK)
        goto done;
    if ((st = mesh_read_serialized(path, (uint32_t)index, sh, &file_face_normals, ld->err)) != PN_OK) {
        st = ld_rewrap(ld, ps->owner, st, ps->what);
        goto done;
    }
    sh->face_normals = file_face_normals;
    if ((st = ld_get_bool(ld, ps, "face_normals", &sh->face_normals)) != PN_OK) goto done;
    st = finish_mesh(ld, ps, sh, to_world, path);
done:
    mem_free(path);
    return st;
}

static pn_status read_obj(loader *ld, props *ps, shape *sh, mat4 to_world)
{
    return read_mesh_file(ld, ps, sh, to_world, true);
}

static pn_status read_ply(loader *ld, props *ps, shape *sh, mat4 to_world)
{
    return read_mesh_file(ld, ps, sh, to_world, false);
}

/* st: the status of the mesh_make_* call that built sh. */
static pn_status finish_procedural(loader *ld, props *ps, shape *sh, mat4 to_world, pn_status st)
{
    if (st != PN_OK) return ld_rewrap(ld, ps->owner, st, ps->what);
    return finish_mesh(ld, ps, sh, to_world, NULL);
}

static pn_status read_rectangle(loader *ld, props *ps, shape *sh, mat4 to_world)
{
    return finish_procedural(ld, ps, sh, to_world, mesh_make_rectangle(sh, ld->err));
}

static pn_status read_cube(loader *ld, props *ps, shape *sh, mat4 to_world)
{
    return finish_procedural(ld, ps, sh, to_world, mesh_make_cube(sh, ld->err));
}

static pn_status read_disk(loader *ld, props *ps, shape *sh, mat4 to_world)
{
    return finish_procedural(ld, ps, sh, to_world, mesh_make_disk(sh, DISK_SEGMENTS, ld->err));
}

/* ---- spheres ------------------------------------------------------------------- */
/* Sphere to_world must be a similarity (rotation, uniform scale, translation):
 * the three columns of its linear part are orthogonal and of equal length. */
static bool similarity_scale(mat4 m, float *scale)
{
    vec3 c[3];
    for (int j = 0; j < 3; ++j) c[j] = v3(m.m[0][j], m.m[1][j], m.m[2][j]);
    float l = v3_length(c[0]);
    if (!(l > 0.0f)) return false;
    /* 1e-4 relative: float round-off of composed rotations is ~1e-7, a real
     * non-uniform scale differs by far more. */
    float tol = 1e-4f * l;
    for (int j = 1; j < 3; ++j)
        if (fabsf(v3_length(c[j]) - l) > tol) return false;
    if (fabsf(v3_dot(c[0], c[1])) > tol * l || fabsf(v3_dot(c[0], c[2])) > tol * l ||
        fabsf(v3_dot(c[1], c[2])) > tol * l)
        return false;
    *scale = l;
    return true;
}

static pn_status read_sphere(loader *ld, props *ps, shape *sh, mat4 to_world)
{
    vec3 center = v3s(0.0f);
    float radius = 1.0f, scale = 1.0f;
    pn_status st;
    if ((st = ld_get_vec(ld, ps, "center", PROP_POINT, &center)) != PN_OK ||
        (st = ld_get_float(ld, ps, "radius", &radius)) != PN_OK)
        return st;
    if (!(radius > 0.0f))
        return ld_fail(ld, ld_find_prop(ps, "radius")->node, PN_ERROR_SCENE, "sphere radius must be > 0");
    if (!similarity_scale(to_world, &scale))
        return ld_fail(ld, ld_find_prop(ps, "to_world")->node, PN_ERROR_SCENE,
                       "sphere to_world may only rotate, translate and scale uniformly");
    sh->center = mat4_point(to_world, center);
    sh->radius = radius * scale;
    return PN_OK;
}

/* ---- cylinders (as meshes) ---------------------------------------------------- */
/* cylinder: p0 (0,0,0), p1 (0,0,1) and radius (1) place the unit cylinder
 * as Mitsuba does, to_world * translate(p0) * frame(p1 - p0) * scale(r, r,
 * |p1 - p0|), where frame maps z onto the axis with the orthonormal frame
 * of math/vec.h (Mitsuba's). Mitsuba's cylinder is analytic; here it is a
 * mesh of CYLINDER_SEGMENTS quads, so that its silhouettes and boundary
 * derivatives are the mesh's. */
static pn_status read_cylinder(loader *ld, props *ps, shape *sh, mat4 to_world)
{
    vec3 p0 = v3s(0.0f), p1 = v3(0.0f, 0.0f, 1.0f);
    float radius = 1.0f, scale = 1.0f;
    pn_status st;
    if ((st = ld_get_vec(ld, ps, "p0", PROP_POINT, &p0)) != PN_OK ||
        (st = ld_get_vec(ld, ps, "p1", PROP_POINT, &p1)) != PN_OK ||
        (st = ld_get_float(ld, ps, "radius", &radius)) != PN_OK)
        return st;
    if (!(radius > 0.0f))
        return ld_fail(ld, ld_find_prop(ps, "radius")->node, PN_ERROR_SCENE, "cylinder radius must be > 0");
    vec3 d = v3_sub(p1, p0);
    float length = v3_length(d);
    if (!(length > 0.0f))
        return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "cylinder p0 and p1 coincide");
    if (!similarity_scale(to_world, &scale))
        return ld_fail(ld, ld_find_prop(ps, "to_world")->node, PN_ERROR_SCENE,
                       "cylinder to_world may only rotate, translate and scale uniformly (as Mitsuba requires)");
    frame f = frame_from_normal(v3_scale(d, 1.0f / length));
    mat4 place = mat4_identity();
    const vec3 cols[4] = {v3_scale(f.s, radius), v3_scale(f.t, radius), v3_scale(f.n, length), p0};
    for (int j = 0; j < 4; ++j) {
        place.m[0][j] = cols[j].x;
        place.m[1][j] = cols[j].y;
        place.m[2][j] = cols[j].z;
    }
    return finish_procedural(ld, ps, sh, mat4_mul(to_world, place),
                             mesh_make_cylinder(sh, CYLINDER_SEGMENTS, ld->err));
}

/* ---- curves -------------------------------------------------------------------- */
/* bsplinecurve, linearcurve: filename; to_world moves the positions and
 * leaves the radii (Mitsuba's rule). */
static pn_status read_curve(loader *ld, props *ps, shape *sh, mat4 to_world, bool linear)
{
    char *path = NULL;
    pn_status st = ld_get_filename(ld, ps, &path);
    if (st != PN_OK) return st;
    sh->curve_linear = linear;
    st = curve_read_file(path, linear ? 2u : 4u, sh, ld->err);
    mem_free(path);
    if (st != PN_OK) return ld_rewrap(ld, ps->owner, st, ps->what);
    for (uint32_t i = 0; i < sh->cp_count; ++i) {
        float *c = sh->control_points + 4 * (size_t)i;
        vec3 p = mat4_point(to_world, v3(c[0], c[1], c[2]));
        c[0] = p.x;
        c[1] = p.y;
        c[2] = p.z;
    }
    return PN_OK;
}

static pn_status read_bsplinecurve(loader *ld, props *ps, shape *sh, mat4 to_world)
{
    return read_curve(ld, ps, sh, to_world, false);
}

static pn_status read_linearcurve(loader *ld, props *ps, shape *sh, mat4 to_world)
{
    return read_curve(ld, ps, sh, to_world, true);
}

/* ---- SDF grids ----------------------------------------------------------------- */
/* sdfgrid: filename (a .vol grid of one channel) and normals ("smooth",
 * Mitsuba's default, or "analytic"); the grid spans [0, 1]^3 in object
 * space, placed by to_world (any affine map: a rotation, which Mitsuba asks
 * to give through an instance, works here as well). */
static pn_status read_sdfgrid(loader *ld, props *ps, shape *sh, mat4 to_world)
{
    char *path = NULL;
    const char *normals = "smooth";
    pn_status st;
    if ((st = ld_get_string(ld, ps, "normals", &normals)) != PN_OK) return st;
    if (strcmp(normals, "smooth") == 0) sh->grid_smooth = true;
    else if (strcmp(normals, "analytic") == 0) sh->grid_smooth = false;
    else
        return ld_fail(ld, ld_find_prop(ps, "normals")->node, PN_ERROR_SCENE,
                       "sdfgrid normals '%s' (expected \"smooth\" or \"analytic\")", normals);
    if ((st = ld_get_filename(ld, ps, &path)) != PN_OK) return st;
    st = vol_read_grid(path, sh, ld->err);
    mem_free(path);
    if (st != PN_OK) return ld_rewrap(ld, ps->owner, st, ps->what);
    sh->grid_to_world = to_world;
    if (!mat4_inverse(to_world, &sh->grid_to_object))
        return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "sdfgrid to_world is singular");
    return PN_OK;
}

/* ---- the family ---------------------------------------------------------------- */
/* Plugin type -> reader and the kind of shape it makes. */
static const struct shape_entry {
    const char *type;
    shape_kind kind;
    shape_reader read;
} shape_readers[] = {
    {"obj", SHAPE_MESH, read_obj},
    {"ply", SHAPE_MESH, read_ply},
    {"serialized", SHAPE_MESH, read_serialized},
    {"rectangle", SHAPE_MESH, read_rectangle},
    {"cube", SHAPE_MESH, read_cube},
    {"disk", SHAPE_MESH, read_disk},
    {"cylinder", SHAPE_MESH, read_cylinder},
    {"sphere", SHAPE_SPHERE, read_sphere},
    {"bsplinecurve", SHAPE_CURVE, read_bsplinecurve},
    {"linearcurve", SHAPE_CURVE, read_linearcurve},
    {"sdfgrid", SHAPE_SDF, read_sdfgrid},
};

/* Mitsuba 3 shapes outside the subset. */
static const char *const unsupported_shapes[] = {"ellipsoids", "ellipsoidsmesh", "merge", NULL};

/* What the bsdf tree at bi asks of the shape sh that holds it: a bump map
 * needs a mesh (its dp/du and dp/dv), a normalmap or bumpmap must be the
 * tree's top, and each mesh_attribute texture needs the mesh to have the
 * attribute. */
static pn_status check_tex(loader *ld, props *ps, const shape *sh, const tparam *t)
{
    if (t->tex == PN_NONE) return PN_OK;
    const texture *tx = &ld->s->textures[t->tex];
    if (tx->source != TEX_SOURCE_MESH_ATTRIBUTE) return PN_OK;
    const shape_attribute *a = sh->kind == SHAPE_MESH ? shape_find_attribute(sh, tx->attribute) : NULL;
    if (!a)
        return ld_fail(ld, ps->owner, PN_ERROR_SCENE,
                       "the %s has no attribute '%s' that its bsdf's mesh_attribute texture asks for", ps->what,
                       tx->attribute);
    return PN_OK;
}

static pn_status check_bsdf_needs(loader *ld, props *ps, const shape *sh, int32_t bi, int depth)
{
    if (bi < 0 || (uint32_t)bi >= ld->s->bsdf_count || depth > PN_MAX_BSDF_NESTING + 1) return PN_OK;
    const bsdf *b = &ld->s->bsdfs[bi];
    if (b->kind == BSDF_BUMPMAP && sh->kind != SHAPE_MESH)
        return ld_fail(ld, ps->owner, PN_ERROR_UNSUPPORTED, "a bumpmap bsdf on a %s is not supported (meshes only)",
                       ps->what);
    const tparam *ts[] = {&b->reflectance, &b->specular_reflectance, &b->specular_transmittance, &b->alpha,
                          &b->alpha_v, &b->weight, &b->shading};
    pn_status st;
    for (size_t k = 0; k < sizeof ts / sizeof ts[0]; ++k)
        if ((st = check_tex(ld, ps, sh, ts[k])) != PN_OK) return st;
    for (int k = 0; k < 2; ++k)
        if ((st = check_bsdf_needs(ld, ps, sh, b->nested[k], depth + 1)) != PN_OK) return st;
    return PN_OK;
}

/* The bsdf of shape idx: one nested or referenced; Mitsuba's default is
 * diffuse 0.5, and diffuse 0 on a shape that emits (read its emitter
 * first). */
static pn_status shape_bsdf(loader *ld, props *ps, int32_t idx)
{
    prop *a, *b;
    uint32_t nb = ld_take_objects(ps, CAT_BSDF, &a, &b);
    if (nb > 1)
        return ld_fail(ld, b->node, PN_ERROR_SCENE, "the %s takes one bsdf (a second one is given here)", ps->what);
    int32_t bi = PN_NONE;
    pn_status st;
    if (nb == 1 && a->kind == PROP_REF) bi = a->ref;
    else if (nb == 1 && (st = ld_read_bsdf(ld, a->node, &bi)) != PN_OK) return st;
    if (bi == PN_NONE) {
        bi = scene_add_bsdf(ld->s);
        if (bi < 0) return ld_oom(ld, ps->owner);
        bsdf_set_defaults(&ld->s->bsdfs[bi], BSDF_DIFFUSE);
        if (ld->s->shapes[idx].emitter != PN_NONE) ld->s->bsdfs[bi].reflectance.value = v3s(0.0f);
    }
    ld->s->shapes[idx].bsdf = bi;
    return check_bsdf_needs(ld, ps, &ld->s->shapes[idx], bi, 0);
}

/* The area emitter nested in shape idx, if any. */
static pn_status shape_emitter(loader *ld, props *ps, int32_t idx)
{
    prop *a, *b;
    uint32_t ne = ld_take_objects(ps, CAT_EMITTER, &a, &b);
    if (ne > 1)
        return ld_fail(ld, b->node, PN_ERROR_SCENE, "the %s takes one emitter (a second one is given here)",
                       ps->what);
    if (ne == 0) return PN_OK;
    if (a->kind == PROP_OBJECT) return ld_read_emitter(ld, a->node, idx);
    /* A top-level area emitter is built by the shape that references it; a
     * second shape cannot take it (Mitsuba: "an endpoint can be only be
     * attached to a single shape"). */
    const char *type = a->ref_node ? xml_attr_get(a->ref_node, "type") : NULL;
    if (!a->ref_node || !type || strcmp(type, "area") != 0)
        return ld_fail(ld, a->node, PN_ERROR_SCENE, "<ref id=\"%s\">: a shape takes an area emitter, not a %s emitter",
                       a->ref_id, type ? type : "built-in");
    if (a->ref != PN_NONE)
        return ld_fail(ld, a->node, PN_ERROR_SCENE,
                       "<ref id=\"%s\">: the area emitter at line %u is already attached to another shape (an area "
                       "emitter belongs to one shape, as in Mitsuba)",
                       a->ref_id, a->ref_node->line);
    return ld_read_emitter(ld, a->ref_node, idx);
}

static pn_status build_shape(loader *ld, props *ps, const ld_object *o, void *ctx, int32_t *idx)
{
    (void)ctx;
    const struct shape_entry *r = o->entry;
    *idx = scene_add_shape(ld->s);
    if (*idx < 0) return ld_oom(ld, o->node);
    shape *sh = &ld->s->shapes[*idx];
    sh->kind = r->kind;
    mat4 to_world = mat4_identity();
    pn_status st;
    if ((st = ld_copy_id(ld, o, &sh->id)) != PN_OK ||
        (st = ld_get_bool(ld, ps, "flip_normals", &sh->flip_normals)) != PN_OK ||
        (st = ld_get_transform(ld, ps, "to_world", &to_world)) != PN_OK)
        return st;
    if (ld->instance_to_world) to_world = mat4_mul(*ld->instance_to_world, to_world);
    if ((st = r->read(ld, ps, sh, to_world)) != PN_OK || (st = shape_emitter(ld, ps, *idx)) != PN_OK)
        return st;
    return shape_bsdf(ld, ps, *idx);
}

static const ld_family shape_family = {
    .cat = CAT_SHAPE, .table = LD_TABLE(shape_readers), .unsupported = unsupported_shapes, .build = build_shape,
};

/* ---- shapegroup and instance ------------------------------------------------------
 * A shapegroup (with an id) holds shapes that are built only through an
 * <instance>, which references it and places its shapes with its to_world
 * (applied after each shape's own). The instance's shapes are ordinary
 * shapes of the scene, keeping their ids (so an sdfgrid's `ID.grid` is a
 * parameter through its instance); a group is therefore instanced once. */
static bool has_type(const xml_node *n, const char *type)
{
    const char *t = xml_attr_get(n, "type");
    return t && strcmp(t, type) == 0;
}

static pn_status check_group_child(loader *ld, const xml_node *c)
{
    if (strcmp(c->tag, "shape") != 0)
        return ld_fail(ld, c, PN_ERROR_SCENE, "a shapegroup holds shapes only, not <%s>", c->tag);
    if (has_type(c, "shapegroup") || has_type(c, "instance"))
        return ld_fail(ld, c, PN_ERROR_UNSUPPORTED, "a shapegroup holds no shapegroup or instance (nesting is not read)");
    return PN_OK;
}

static pn_status read_shapegroup(loader *ld, const xml_node *n)
{
    const char *type, *id;
    pn_status st = ld_object_type(ld, n, &type, &id);
    if (st != PN_OK) return st;
    if (!id) return ld_fail(ld, n, PN_ERROR_SCENE, "a shapegroup needs an id (an <instance> references it)");
    for (uint32_t i = 0; i < n->child_count; ++i)
        if ((st = check_group_child(ld, n->children[i])) != PN_OK) return st;
    return PN_OK;
}

static pn_status read_instance(loader *ld, const xml_node *n)
{
    const char *type, *id, *ref = NULL;
    const xml_node *ref_node = NULL;
    mat4 m = mat4_identity();
    bool have_m = false;
    pn_status st = ld_object_type(ld, n, &type, &id);
    if (st != PN_OK) return st;
    for (uint32_t i = 0; i < n->child_count; ++i) {
        const xml_node *c = n->children[i];
        const char *name = xml_attr_get(c, "name");
        if (strcmp(c->tag, "ref") == 0 && !ref) {
            static const char *const allowed[] = {"id", "name", NULL};
            if ((st = ld_check_attrs(ld, c, allowed)) != PN_OK || (st = ld_need_attr(ld, c, "id", &ref)) != PN_OK)
                return st;
            ref_node = c;
        } else if (strcmp(c->tag, "transform") == 0 && name && strcmp(name, "to_world") == 0 && !have_m) {
            if ((st = ld_parse_transform(ld, c, &m)) != PN_OK) return st;
            have_m = true;
        } else {
            return ld_fail(ld, c, PN_ERROR_SCENE,
                           "an instance takes one <ref> to a shapegroup and one <transform name=\"to_world\">, not "
                           "this <%s>",
                           c->tag);
        }
    }
    if (!ref) return ld_fail(ld, n, PN_ERROR_SCENE, "an instance needs a <ref id=\"...\"> to a shapegroup");
    id_entry *e = ld_find_id(ld, ref);
    if (!e || !e->node || strcmp(e->node->tag, "shape") != 0 || !has_type(e->node, "shapegroup"))
        return ld_fail(ld, ref_node, PN_ERROR_SCENE, "<ref id=\"%s\">: an instance references a shapegroup", ref);
    if (e->state == ID_BUILT)
        return ld_fail(ld, n, PN_ERROR_UNSUPPORTED,
                       "the shapegroup '%s' is instanced a second time: a shapegroup is instanced once here (its "
                       "shapes keep their ids and parameters)",
                       ref);
    const xml_node *g = e->node;
    if ((st = read_shapegroup(ld, g)) != PN_OK) return st;
    if (ld->instance_to_world) return ld_fail(ld, n, PN_ERROR_INTERNAL, "nested instance");
    ld->instance_to_world = &m;
    uint32_t first = ld->s->shape_count;
    for (uint32_t i = 0; i < g->child_count && st == PN_OK; ++i)
        st = ld_read_object(ld, g->children[i], &shape_family, NULL, NULL, NULL);
    ld->instance_to_world = NULL;
    if (st != PN_OK) return st;
    if ((st = ld_register_id(ld, g, ref, CAT_SHAPE, (int32_t)first)) != PN_OK) return st;
    return ld_register_id(ld, n, id, CAT_SHAPE, (int32_t)first);
}

pn_status ld_read_shape(loader *ld, const xml_node *n)
{
    if (has_type(n, "shapegroup")) return read_shapegroup(ld, n);
    if (has_type(n, "instance")) return read_instance(ld, n);
    return ld_read_object(ld, n, &shape_family, NULL, NULL, NULL);
}
