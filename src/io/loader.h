/* The Mitsuba 3 XML loader: turns a scene file into a scene (not yet
 * committed). The supported subset is documented in docs/scene-format.md. */
#ifndef PN_IO_LOADER_H
#define PN_IO_LOADER_H

#include <stddef.h>

#include "core/error.h"
#include "scene/scene.h"

/* Loads path into *out (zero-initialised by the caller). On failure *out is
 * cleared and err holds "file:line:column: message". */
pn_status scene_load_xml_file(scene *out, const char *path, const pn_define *defines,
                              size_t define_count, errbuf *err);
/* As above from a string; messages name the file "<string>"; relative file
 * names resolve against base_dir (NULL: the working directory). */
pn_status scene_load_xml_string(scene *out, const char *xml, const char *base_dir,
                                const pn_define *defines, size_t define_count, errbuf *err);

#endif
