/* Commit: the data derived from a scene's plain arrays, computed once and
 * then only read by the render passes.
 * - per shape (shape_commit): area, area distribution, face normals,
 *   derived vertex normals; per mesh its topology (welding and edge
 *   adjacency, shape.topo), built by a full commit and then kept: faces
 *   never change after load, so neither does the welding (by the positions
 *   of that commit)
 * - bounds, the infinite emitter, emitter distributions
 * - the ray-tracing structure (accel.h)
 * - the boundary sample space, and the projector where the integrator's
 *   guiding uses projected samples
 * A full commit builds all of it. A later commit is a refresh: it
 * recomputes only what the changes recorded since (commit_mark_*) reach,
 * and refits the ray-tracing structure instead of rebuilding it. */
#ifndef PN_SCENE_COMMIT_H
#define PN_SCENE_COMMIT_H

#include "accel/accel.h"
#include "core/context.h"
#include "scene/boundary_space.h"
#include "scene/projector.h"
#include "scene/scene.h"

/* What changed in one shape since the last commit (bits). */
enum {
    SHAPE_CHANGED_POSITIONS = 1u,  /* mesh vertex positions */
    SHAPE_CHANGED_NORMALS = 2u,    /* stored vertex normals: nothing derived reads them */
    SHAPE_CHANGED_TEXCOORDS = 4u,  /* nothing derived reads them */
    SHAPE_CHANGED_SPHERE = 8u      /* sphere centre or radius */
};

typedef struct commit_state {
    bool committed;            /* the derived data below is current up to the recorded changes */
    bool rebuild;              /* the next commit is a full one */
    uint32_t shape_count;      /* of the last full commit */
    uint8_t *shape_changes;    /* shape_count SHAPE_CHANGED_* masks */
    uint8_t *moved;            /* shape_count flags: scratch of a refresh (geometry moved) */
    bool emitters_changed;     /* emitter values or texture data: the emitters' distributions */
    bool integrator_changed;   /* integrator settings: the projector */
    accel *accel;
    boundary_space bs;
    projector proj;
    bool has_proj;             /* proj is built (integrator_projects) */
} commit_state;

/* Commits s: a full commit the first time, after commit_mark_all or when
 * the shape count changed, else a refresh of what was marked. On failure
 * every derived structure of cs is released (the scene is not committed
 * and the next commit is a full one). */
pn_status scene_commit(pn_context *ctx, scene *s, commit_state *cs);

/* True when the next scene_commit on (s, cs) is a full one. */
bool commit_is_full(const commit_state *cs, const scene *s);

/* Records a change for the next commit. Before the first commit there is
 * nothing to refresh and these do nothing. */
void commit_mark_shape(commit_state *cs, uint32_t index, unsigned changed);
void commit_mark_emitters(commit_state *cs);
void commit_mark_integrator(commit_state *cs);
/* Anything, faces included (code that edits the scene arrays directly). */
void commit_mark_all(commit_state *cs);

/* Releases every derived structure cs holds (not the shapes' own). */
void commit_state_free(commit_state *cs);

/* Builds shape.topo for every mesh of s that has none (for scenes built by
 * hand and never committed). */
pn_status scene_build_topology(scene *s, errbuf *err);

/* Whether the integrator's indirect-term guiding is built from projected
 * samples (guiding "grid" with guiding_proj, or "octree") and its paths
 * have an indirect term at all: then a commit builds the projector. */
bool integrator_projects(const integrator *it);

#endif
