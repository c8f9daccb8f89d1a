/* The public scene handle: the scene data, its acceleration structure and
 * the context it belongs to. */
#ifndef PN_SCENE_PN_SCENE_H
#define PN_SCENE_PN_SCENE_H

#include "accel/accel.h"
#include "core/context.h"
#include "scene/params.h"
#include "scene/scene.h"

struct pn_scene {
    scene s;
    accel *accel;
    pn_context *ctx;
    char detail[512];
    param_table params;        /* rebuilt by every commit; kept as is when unchanged, so keys stay valid */
};

/* Derived data for every shape and emitter, bounds, the acceleration structure. */
pn_status scene_commit(pn_context *ctx, struct pn_scene *sc);

/* Rebuilds sc->params from the scene (params.c); the old table, and the key
 * strings handed out from it, survive when nothing changed. */
pn_status scene_params_update(struct pn_scene *sc, errbuf *err);

/* Builds the built-in scene `name` into s (not committed). */
pn_status scene_build_builtin(scene *s, const char *name, errbuf *err);

#endif
