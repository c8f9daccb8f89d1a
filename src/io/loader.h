/* The Mitsuba 3 XML loader: turns a scene file into a scene (not yet
 * committed). The supported subset is documented in docs/scene-format.md. */
#ifndef PN_IO_LOADER_H
#define PN_IO_LOADER_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "core/error.h"
#include "scene/scene.h"

/* How a scene is loaded. */
typedef struct scene_load_opts {
    const pn_define *defines;
    size_t define_count;
    uint64_t texture_bytes;    /* see texture_load; PN_DEFAULT_TEXTURE_BUDGET in penumbra.h */
    bool strict;               /* warnings (an unused property, ...) are errors */
    warning_list *warnings;    /* cleared, then filled (NULL: as strict) */
} scene_load_opts;

/* Loads path into *out (zero-initialised by the caller). On failure *out is
 * cleared and err holds "file:line:column: message"; the warnings gathered
 * until then stay in opts->warnings. */
pn_status scene_load_xml_file_opts(scene *out, const char *path, const scene_load_opts *opts, errbuf *err);
/* As above from a string, named "<string>" in messages; relative file names
 * (and includes) resolve against base_dir (NULL: the working directory). */
pn_status scene_load_xml_string_opts(scene *out, const char *xml, const char *base_dir, const scene_load_opts *opts,
                                     errbuf *err);

/* Strict loads (scene_load_opts.strict) without a warning list: */
/* Loads path into *out (zero-initialised by the caller). The scene's textures
 * and environment maps may hold texture_bytes bytes of texels in all (see
 * texture_load; PN_DEFAULT_TEXTURE_BUDGET in penumbra.h). On failure *out is
 * cleared and err holds "file:line:column: message". */
pn_status scene_load_xml_file(scene *out, const char *path, const pn_define *defines,
                              size_t define_count, uint64_t texture_bytes, errbuf *err);
/* As above from a string; messages name the file "<string>"; relative file
 * names resolve against base_dir (NULL: the working directory). */
pn_status scene_load_xml_string(scene *out, const char *xml, const char *base_dir,
                                const pn_define *defines, size_t define_count, uint64_t texture_bytes,
                                errbuf *err);

/* Sets one property of the scene's integrator as the scene file would
 * (<integer>, <float>, <boolean> or <string> by the value's form: "true",
 * "12", "0.5", "octree"), keeping the others. The property is checked as the
 * loader checks it; on failure the integrator is unchanged and err holds
 * the message. */
pn_status scene_set_integrator_option(scene *s, const char *name, const char *value, errbuf *err);

#endif
