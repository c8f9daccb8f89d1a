/* What every shape kind provides to the renderer: the description of a ray
 * hit, area sampling (for area emitters), and the per-kind hit construction.
 * Each kind's code lives in its own file (mesh.c, sphere.c, curve.c, sdf.c). */
#ifndef PN_SHAPES_SHAPE_H
#define PN_SHAPES_SHAPE_H

#include "scene/scene.h"

/* A ray's first hit on a surface, in world space. */
typedef struct surface_hit {
    vec3 p;          /* position */
    float t;         /* ray distance */
    vec3 ng;         /* unit geometric normal (already flipped by flip_normals) */
    vec3 ns;         /* unit shading normal (interpolated vertex normal, or ng) */
    vec2 uv;         /* surface texture coordinates */
    int32_t shape;   /* index into scene.shapes */
    uint32_t prim;   /* triangle index (meshes), 0 for spheres, segment (curves), voxel (sdfgrid) */
    vec2 bary;       /* barycentrics (b1, b2) of vertices 1 and 2 (meshes) */
} surface_hit;

/* A point sampled on a shape's surface. */
typedef struct shape_sample {
    vec3 p, n;       /* position and unit normal (flip_normals applied) */
    vec2 uv;
    float pdf_area;  /* density w.r.t. surface area */
    uint32_t prim;
    vec2 bary;
} shape_sample;

/* Derived data for one shape (area, the per-face area distribution, face
 * normals, derived vertex normals). Returns false only when memory ran out;
 * a shape of zero area commits with area 0 (and cannot be area-sampled). */
bool shape_commit(shape *sh);

/* Samples a point uniformly by area. Needs shape_commit. */
bool shape_sample_area(const shape *sh, vec2 u, shape_sample *out);

/* Fills the geometry of a hit found by the ray tracer: ray origin o, unit
 * direction d, distance t, primitive and barycentrics as the tracer reported. */
void shape_fill_hit(const shape *sh, int32_t shape_index, vec3 o, vec3 d, float t, uint32_t prim,
                    vec2 bary, surface_hit *h);

/* Ray-sphere intersection: nearest t in (tmin, tmax), or false. Shared by
 * the tracer's user geometry and by tests. */
bool sphere_intersect(vec3 center, float radius, vec3 o, vec3 d, float tmin, float tmax, float *t);

/* ---- derivatives (DESIGN.md section 2) ------------------------------------
 * A hit is the first intersection of the ray o + t d with the moving
 * surface. Forward mode maps tangents of the ray (o_dot, d_dot) and of the
 * shape's parameters to tangents of the hit; reverse mode maps adjoints of
 * the hit back, accumulating (+=) into the ray's adjoints and the shape's
 * gradient buffers. The ray direction is normally held fixed (d_dot = 0);
 * it moves only behind delta (mirror/refraction) lobes and toward point
 * lights. */

/* Tangents of one shape's parameters; NULL pointers and zeros mean static. */
typedef struct shape_tangent {
    const float *positions;   /* 3 * vertex_count */
    const float *normals;     /* 3 * vertex_count: tangents of the vertex normals in use
                                 (stored ones, or the derived ones: mesh_derived_normals_tangent) */
    const float *texcoords;   /* 2 * vertex_count */
    vec3 center;              /* spheres */
    float radius;
    const float *control_points; /* curves: 4 * cp_count (x, y, z, radius) */
    const float *grid;        /* sdfgrid: one per grid point */
} shape_tangent;

/* Tangent of a hit. */
typedef struct hit_tangent {
    float t;
    vec3 p, ng, ns;
    vec2 uv, bary;
} hit_tangent;

/* Forward mode: h is the hit of o + t d on sh (from shape_fill_hit). */
void shape_hit_tangent(const shape *sh, const surface_hit *h, vec3 o, vec3 d, vec3 o_dot, vec3 d_dot,
                       const shape_tangent *st, hit_tangent *out);

/* Adjoint of a hit's outputs. */
typedef struct hit_adjoint {
    vec3 p, ng, ns;
    vec2 uv;
    vec2 bary;                /* meshes: of the barycentrics b1, b2 (mesh attributes); ignored by other kinds */
} hit_adjoint;

/* Gradient buffers of one shape (accumulated); NULL pointers are skipped. */
typedef struct shape_grad {
    float *positions;         /* 3 * vertex_count */
    float *normals;           /* 3 * vertex_count: w.r.t. the vertex normals in use */
    float *texcoords;         /* 2 * vertex_count */
    float *center;            /* 3 */
    float *radius;            /* 1 */
    float *control_points;    /* curves: 4 * cp_count */
    float *grid;              /* sdfgrid: one per grid point */
} shape_grad;

/* Reverse mode of shape_hit_tangent: accumulates into *o_bar, *d_bar and g. */
void d_shape_hit(const shape *sh, const surface_hit *h, vec3 o, vec3 d, const hit_adjoint *adj, vec3 *o_bar,
                 vec3 *d_bar, const shape_grad *g);

/* Derived (angle-weighted) vertex normals of a mesh without stored normals:
 * their tangents from position tangents (n_dot: 3 * vertex_count, assigned),
 * and the reverse map from normal adjoints to position adjoints (+=).
 * Both use O(vertex_count) scratch and return false (outputs untouched) when
 * it cannot be allocated. */
bool mesh_derived_normals_tangent(const shape *sh, const float *pos_dot, float *n_dot);
bool d_mesh_derived_normals(const shape *sh, const float *n_bar, float *pos_bar);

#endif
