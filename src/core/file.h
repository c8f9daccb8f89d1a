/* Reading a whole input file, bounded: the path must name a regular file
 * (not a device, FIFO or folder, which could stream without end) of at most
 * a given size, checked before anything is allocated. */
#ifndef PN_CORE_FILE_H
#define PN_CORE_FILE_H

#include <stddef.h>

#include "core/error.h"

/* The largest scene file read (XML). */
#define PN_MAX_SCENE_FILE_BYTES ((size_t)256 << 20)
/* The largest mesh file read (OBJ, PLY). */
#define PN_MAX_MESH_FILE_BYTES ((size_t)4 << 30)

/* Reads `path` into a malloc'ed buffer with a NUL appended (not counted in
 * *size). `what` names the file's kind in messages ("scene file"). Errors:
 * PN_ERROR_IO (cannot open or read, not a regular file, larger than
 * max_bytes: each message names the file), PN_ERROR_OUT_OF_MEMORY. */
pn_status file_read_all(const char *path, const char *what, size_t max_bytes, char **data, size_t *size, errbuf *err);

#endif
