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

/* Mitsuba's serialized format, versions 3 and 4 (io/serialized.c): shape
 * `shape_index` of the file; *face_normals (may be NULL) gets the file's
 * face-normals flag. Counts that the compressed bytes cannot hold are
 * refused before allocating; version 5 is PN_ERROR_UNSUPPORTED. */
pn_status mesh_read_serialized(const char *path, uint32_t shape_index, shape *out, bool *face_normals, errbuf *err);

/* A mesh format's parser: fills out from the file's text[size] (with a NUL
 * after it); path names the file in messages. */
typedef pn_status (*mesh_parser)(const char *path, const char *text, size_t size, shape *out, errbuf *err);
/* Reads the file whole and parses it with parse; PN_ERROR_IO naming the
 * file if it cannot be read (io/obj.c). */
pn_status mesh_read_file(const char *path, mesh_parser parse, shape *out, errbuf *err);
/* Makes out a mesh of the arrays, which it takes over: nv vertices (nrm and
 * uv may be NULL) and face_ints / 3 triangles, faces trimmed to face_ints
 * entries (io/obj.c). */
void mesh_take_arrays(shape *out, uint32_t nv, float *pos, float *nrm, float *uv, uint32_t *faces,
                      size_t face_ints);

#endif
