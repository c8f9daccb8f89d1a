/* Mesh file readers. They fill a shape's mesh arrays (positions, optional
 * normals and texcoords, triangle faces) in the file's own coordinates; the
 * caller applies to_world (scene/procedural.h). Errors name file and line. */
#ifndef PN_IO_MESH_IO_H
#define PN_IO_MESH_IO_H

#include <stddef.h>

#include "core/error.h"
#include "scene/scene.h"

/* Wavefront OBJ: v/vt/vn, faces as v, v/vt, v//vn, v/vt/vn, negative indices,
 * polygons fan-triangulated. Vertices are split per distinct (v, vt, vn)
 * triple as in Mitsuba (so UV seams duplicate positions). */
pn_status mesh_read_obj(const char *path, shape *out, errbuf *err);
/* Stanford PLY, ascii and binary (both endiannesses): x/y/z (float or
 * double), optional nx/ny/nz and u/v (or s/t, texture_u/texture_v), faces as
 * vertex_indices / vertex_index lists (uchar/int counts, int/uint indices),
 * polygons fan-triangulated. */
pn_status mesh_read_ply(const char *path, shape *out, errbuf *err);

/* Reads a whole file into a malloc'ed buffer with a NUL appended (not counted
 * in *size). PN_ERROR_IO naming the file if it cannot be read. */
pn_status mesh_read_whole_file(const char *path, char **data, size_t *size, errbuf *err);

#endif
