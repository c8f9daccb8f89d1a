/* The public scene handle: the scene data, what its commit derived from it
 * (scene/commit.h), its parameter table and the context it belongs to. */
#ifndef PN_API_PN_SCENE_H
#define PN_API_PN_SCENE_H

#include "core/context.h"
#include "scene/commit.h"
#include "scene/params.h"
#include "scene/scene.h"

struct pn_scene {
    scene s;
    commit_state cs;           /* the ray-tracing structure, boundary space, projector; changes since the last commit */
    pn_context *ctx;
    char detail[512];
    param_table params;        /* rebuilt by every full commit; kept as is when unchanged, so keys stay valid */
    struct boundary_guides *guides; /* the indirect term's guide kept between renders (guiding_reuse); reset by
                                       commits that change topology, the integrator or the emitters; may be NULL */
};

/* A full commit, for code that edited sc->s directly (faces included). */
pn_status scene_commit_all(pn_context *ctx, struct pn_scene *sc);

#endif
