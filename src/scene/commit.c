/* Full commits and refreshes of a scene's derived data (scene/commit.h). */
#include "scene/commit.h"

#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "emitters/emitter.h"
#include "shapes/shape.h"
#include "shapes/topology.h"

bool integrator_projects(const integrator *it)
{
    bool indirect = it->max_depth < 0 || it->max_depth >= 2;
    bool grid = it->guiding == GUIDING_GRID && it->guiding_proj;
    return indirect && (grid || it->guiding == GUIDING_OCTREE);
}

static const char *name_of(const shape *sh) { return sh->id ? sh->id : ""; }

/* Checks shape i (a BSDF, finite geometry, faces in range) and grows the
 * bounds [*lo, *hi] by it. */
static pn_status check_and_bound(const scene *s, uint32_t i, vec3 *lo, vec3 *hi, errbuf *err)
{
    const shape *sh = &s->shapes[i];
    if (sh->bsdf < 0 || (uint32_t)sh->bsdf >= s->bsdf_count)
        return pn_error(err, PN_ERROR_SCENE, "shape %u ('%s') has no BSDF", i, name_of(sh));
    switch (sh->kind) {
    case SHAPE_MESH:
        for (uint32_t v = 0; v < sh->vertex_count; ++v) {
            vec3 p = v3(sh->positions[3 * v], sh->positions[3 * v + 1], sh->positions[3 * v + 2]);
            if (!v3_is_finite(p))
                return pn_error(err, PN_ERROR_SCENE, "shape '%s': vertex %u is not finite", name_of(sh), v);
            *lo = v3_min(*lo, p);
            *hi = v3_max(*hi, p);
        }
        for (uint32_t f = 0; f < 3 * sh->face_count; ++f)
            if (sh->faces[f] >= sh->vertex_count)
                return pn_error(err, PN_ERROR_SCENE, "shape '%s': face index out of range", name_of(sh));
        break;
    case SHAPE_SPHERE:
        if (!v3_is_finite(sh->center) || !isfinite(sh->radius) || !(sh->radius > 0.0f))
            return pn_error(err, PN_ERROR_SCENE, "sphere '%s': centre and radius must be finite, radius > 0",
                            name_of(sh));
        *lo = v3_min(*lo, v3_sub(sh->center, v3s(sh->radius)));
        *hi = v3_max(*hi, v3_add(sh->center, v3s(sh->radius)));
        break;
    case SHAPE_CURVE:
        /* a segment lies in the convex hull of its control points, grown by the largest radius */
        for (uint32_t v = 0; v < sh->cp_count; ++v) {
            const float *c = sh->control_points + 4 * (size_t)v;
            vec3 p = v3(c[0], c[1], c[2]);
            if (!v3_is_finite(p) || !isfinite(c[3]) || c[3] < 0.0f)
                return pn_error(err, PN_ERROR_SCENE, "curve '%s': control point %u is not finite or has a negative radius",
                                name_of(sh), v);
            *lo = v3_min(*lo, v3_sub(p, v3s(c[3])));
            *hi = v3_max(*hi, v3_add(p, v3s(c[3])));
        }
        for (uint32_t k = 0; k < sh->segment_count; ++k)
            if (sh->segments[k] > sh->cp_count - (sh->curve_linear ? 2u : 4u))
                return pn_error(err, PN_ERROR_SCENE, "curve '%s': segment index out of range", name_of(sh));
        break;
    case SHAPE_SDF: {
        size_t n = (size_t)sh->grid_res[0] * sh->grid_res[1] * sh->grid_res[2];
        if (sh->grid_res[0] < 2 || sh->grid_res[1] < 2 || sh->grid_res[2] < 2 || !sh->grid)
            return pn_error(err, PN_ERROR_SCENE, "sdfgrid '%s': the grid needs at least 2 points along each axis",
                            name_of(sh));
        for (size_t k = 0; k < n; ++k)
            if (!isfinite(sh->grid[k]))
                return pn_error(err, PN_ERROR_SCENE, "sdfgrid '%s': grid value %zu is not finite", name_of(sh), k);
        for (int c = 0; c < 8; ++c) {
            vec3 p = mat4_point(sh->grid_to_world, v3((float)(c & 1), (float)((c >> 1) & 1), (float)((c >> 2) & 1)));
            *lo = v3_min(*lo, p);
            *hi = v3_max(*hi, p);
        }
        break;
    }
    case SHAPE_KIND_COUNT: break;
    }
    return PN_OK;
}

static void set_bounds(scene *s, vec3 lo, vec3 hi)
{
    if (!(lo.x <= hi.x)) {
        lo = v3s(0.0f);
        hi = v3s(0.0f);
    }
    s->bbox_min = lo;
    s->bbox_max = hi;
    s->scene_center = v3_scale(v3_add(lo, hi), 0.5f);
    s->scene_radius = 0.5f * v3_length(v3_sub(hi, lo));
}

static pn_status commit_shape(shape *sh, uint32_t i, errbuf *err)
{
    if (!shape_commit(sh))
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the derived data of shape %u ('%s')", i,
                        name_of(sh));
    return PN_OK;
}

/* Replaces the topology of mesh sh by one built from its current arrays. */
static pn_status build_topology(shape *sh, errbuf *err)
{
    mem_free(sh->topo);
    sh->topo = NULL;
    return mesh_topology_create(sh->positions, sh->vertex_count, sh->faces, sh->face_count, &sh->topo, err);
}

pn_status scene_build_topology(scene *s, errbuf *err)
{
    for (uint32_t i = 0; i < s->shape_count; ++i) {
        shape *sh = &s->shapes[i];
        if (sh->kind != SHAPE_MESH || sh->topo) continue;
        pn_status st = build_topology(sh, err);
        if (st != PN_OK) return st;
    }
    return PN_OK;
}

/* Emitter distributions: every emitter when `all`, else the area emitters
 * on moved shapes (their shape's area changed). */
static pn_status commit_emitters(scene *s, const uint8_t *moved, bool all, errbuf *err)
{
    for (uint32_t i = 0; i < s->emitter_count; ++i) {
        emitter *e = &s->emitters[i];
        bool on_moved = e->kind == EMITTER_AREA && e->shape >= 0 && (uint32_t)e->shape < s->shape_count &&
                        moved[e->shape];
        if ((all || on_moved) && !emitter_commit(s, e))
            return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for emitter %u's distribution", i);
    }
    return PN_OK;
}

static void free_projector(commit_state *cs)
{
    if (cs->has_proj) projector_free(&cs->proj);
    memset(&cs->proj, 0, sizeof cs->proj);
    cs->has_proj = false;
}

/* The projector over cs->bs, where the integrator needs one. */
static pn_status build_projector(const scene *s, commit_state *cs, errbuf *err)
{
    free_projector(cs);
    if (!integrator_projects(&s->integrator)) return PN_OK;
    pn_status st = projector_build(&cs->proj, &cs->bs, s, err);
    if (st != PN_OK) return st;
    cs->has_proj = true;
    return PN_OK;
}

/* The boundary sample space (from the meshes' kept topology) and the
 * projector over it. */
static pn_status build_boundary(const scene *s, commit_state *cs, errbuf *err)
{
    free_projector(cs);
    boundary_space_free(&cs->bs);
    pn_status st = boundary_space_build(&cs->bs, s, err);
    if (st != PN_OK) return st;
    return build_projector(s, cs, err);
}

void commit_state_free(commit_state *cs)
{
    free_projector(cs);
    boundary_space_free(&cs->bs);
    accel_free(cs->accel);
    mem_free(cs->shape_changes);
    memset(cs, 0, sizeof *cs);
}

static void clear_changes(commit_state *cs)
{
    memset(cs->shape_changes, 0, cs->shape_count);
    cs->emitters_changed = false;
    cs->integrator_changed = false;
}

static pn_status commit_full(pn_context *ctx, scene *s, commit_state *cs)
{
    errbuf *err = &ctx->err;
    commit_state_free(cs);
    /* one block: the change masks, then the refresh's moved flags */
    cs->shape_changes = mem_calloc(2u * (size_t)(s->shape_count ? s->shape_count : 1u), 1);
    if (!cs->shape_changes) return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory committing the scene");
    cs->moved = cs->shape_changes + s->shape_count;
    cs->shape_count = s->shape_count;
    vec3 lo = v3s(INFINITY), hi = v3s(-INFINITY);
    for (uint32_t i = 0; i < s->shape_count; ++i) {
        shape *sh = &s->shapes[i];
        pn_status st = check_and_bound(s, i, &lo, &hi, err);
        if (st == PN_OK) st = commit_shape(sh, i, err);
        if (st == PN_OK && sh->kind == SHAPE_MESH) st = build_topology(sh, err);
        if (st != PN_OK) return st;
    }
    set_bounds(s, lo, hi);
    s->env_emitter = PN_NONE;
    for (uint32_t i = 0; i < s->emitter_count; ++i) {
        const emitter *e = &s->emitters[i];
        if (e->kind == EMITTER_CONSTANT || e->kind == EMITTER_ENVMAP) {
            if (s->env_emitter != PN_NONE)
                return pn_error(err, PN_ERROR_UNSUPPORTED, "more than one infinite emitter (constant/envmap)");
            s->env_emitter = (int32_t)i;
        }
    }
    pn_status st = commit_emitters(s, cs->moved, true, err);
    if (st == PN_OK) st = accel_build(ctx->accel_device, s, &cs->accel, err);
    if (st == PN_OK) st = build_boundary(s, cs, err);
    return st;
}

/* Recomputes what the recorded changes reach: moved shapes' derived data,
 * the bounds, the emitters on them (or every emitter after an emitter
 * change), a refit of the ray-tracing structure, the boundary space and the
 * projector. Stored normals, texture coordinates and BSDF values feed
 * nothing derived. */
static pn_status commit_refresh(pn_context *ctx, scene *s, commit_state *cs)
{
    errbuf *err = &ctx->err;
    bool moved_any = false;
    for (uint32_t i = 0; i < s->shape_count; ++i) {
        cs->moved[i] = (cs->shape_changes[i] & (SHAPE_CHANGED_POSITIONS | SHAPE_CHANGED_SPHERE)) != 0;
        if (!cs->moved[i]) continue;
        moved_any = true;
        pn_status st = commit_shape(&s->shapes[i], i, err);
        if (st != PN_OK) return st;
    }
    if (moved_any) {
        vec3 lo = v3s(INFINITY), hi = v3s(-INFINITY);
        for (uint32_t i = 0; i < s->shape_count; ++i) {
            pn_status st = check_and_bound(s, i, &lo, &hi, err);
            if (st != PN_OK) return st;
        }
        set_bounds(s, lo, hi);
    }
    pn_status st = PN_OK;
    if (moved_any || cs->emitters_changed) st = commit_emitters(s, cs->moved, cs->emitters_changed, err);
    if (st != PN_OK) return st;
    if (moved_any) {
        st = accel_refit(cs->accel, s, cs->moved, err);
        if (st == PN_OK) st = build_boundary(s, cs, err);
    } else if (cs->integrator_changed) {
        st = build_projector(s, cs, err);
    }
    return st;
}

bool commit_is_full(const commit_state *cs, const scene *s)
{
    return !cs->committed || cs->rebuild || cs->shape_count != s->shape_count;
}

pn_status scene_commit(pn_context *ctx, scene *s, commit_state *cs)
{
    pn_status st = commit_is_full(cs, s) ? commit_full(ctx, s, cs) : commit_refresh(ctx, s, cs);
    if (st != PN_OK) {
        commit_state_free(cs);
        return st;
    }
    clear_changes(cs);
    cs->committed = true;
    cs->rebuild = false;
    return PN_OK;
}

void commit_mark_shape(commit_state *cs, uint32_t index, unsigned changed)
{
    if (!cs->committed) return;
    if (index >= cs->shape_count) {
        cs->rebuild = true;
        return;
    }
    cs->shape_changes[index] = (uint8_t)(cs->shape_changes[index] | changed);
}

void commit_mark_emitters(commit_state *cs) { cs->emitters_changed = true; }
void commit_mark_integrator(commit_state *cs) { cs->integrator_changed = true; }
void commit_mark_all(commit_state *cs) { cs->rebuild = true; }
