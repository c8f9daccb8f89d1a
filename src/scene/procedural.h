/* Procedural meshes and the operations on a shape's mesh arrays that every
 * source of meshes shares (the file readers in io/, the built-in scenes). */
#ifndef PN_SCENE_PROCEDURAL_H
#define PN_SCENE_PROCEDURAL_H

#include "core/error.h"
#include "scene/scene.h"

/* Mitsuba's built-in shapes, in their local frames. rectangle: [-1,1]^2 at
 * z = 0, normal +z. cube: [-1,1]^3, outward normals, per-face vertices.
 * disk: unit disk at z = 0, normal +z, tessellated into `segments` triangles. */
pn_status mesh_make_rectangle(shape *out, errbuf *err);
pn_status mesh_make_cube(shape *out, errbuf *err);
pn_status mesh_make_disk(shape *out, uint32_t segments, errbuf *err);
/* cylinder: Mitsuba's open unit cylinder x^2 + y^2 = 1, z in [0, 1], radial
 * normals, uv = (phi / 2pi, z), tessellated into `segments` quads along phi. */
pn_status mesh_make_cylinder(shape *out, uint32_t segments, errbuf *err);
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

#endif
