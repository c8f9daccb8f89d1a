/* Scenes compiled into the library ("demo", "demo-heavy"). */
#ifndef PN_SCENE_BUILTIN_H
#define PN_SCENE_BUILTIN_H

#include "core/error.h"
#include "scene/scene.h"

/* Builds the built-in scene `name` into s (not committed). */
pn_status scene_build_builtin(scene *s, const char *name, errbuf *err);

#endif
