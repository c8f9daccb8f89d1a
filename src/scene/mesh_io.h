/* Mesh files and procedural meshes. Readers fill a shape's mesh arrays
 * (positions, optional normals and texcoords, triangle faces) in the file's
 * own coordinates; the caller applies to_world. Errors name file and line. */
#ifndef PN_SCENE_MESH_IO_H
#define PN_SCENE_MESH_IO_H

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

/* Mitsuba's built-in shapes, in their local frames. rectangle: [-1,1]^2 at
 * z = 0, normal +z. cube: [-1,1]^3, outward normals, per-face vertices.
 * disk: unit disk at z = 0, normal +z, tessellated into `segments` triangles. */
pn_status mesh_make_rectangle(shape *out, errbuf *err);
pn_status mesh_make_cube(shape *out, errbuf *err);
pn_status mesh_make_disk(shape *out, uint32_t segments, errbuf *err);
/* A (p, q) torus knot tube of the given radii, for the demo scene. */
pn_status mesh_make_torus_knot(shape *out, int p, int q, float knot_radius, float tube_radius,
                               uint32_t segments, uint32_t sides, errbuf *err);

/* Applies an affine transform to positions and (inverse-transpose) normals. */
void mesh_transform(shape *sh, mat4 to_world);
/* Checks a mesh read from `origin` (a file name): finite positions, indices in
 * range. Degenerate (zero-area) triangles are removed, counted in *removed. */
pn_status mesh_validate(shape *sh, const char *origin, uint32_t *removed, errbuf *err);

/* Replaces every texture v by 1 - v: Mitsuba's OBJ/PLY flip_tex_coords
 * (default true), which the readers leave to the XML loader. */
void mesh_flip_texcoords(shape *sh);
/* Frees a shape's mesh arrays and sets them to NULL and the counts to 0. */
void mesh_free_arrays(shape *sh);
/* Reads a whole file into a malloc'ed buffer with a NUL appended (not counted
 * in *size). PN_ERROR_IO naming the file if it cannot be read. */
pn_status mesh_read_whole_file(const char *path, char **data, size_t *size, errbuf *err);

#endif
