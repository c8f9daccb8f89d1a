/* What every shape kind provides to the renderer: the description of a ray
 * hit, area sampling (for area emitters), and the per-kind hit construction.
 * Each kind's code lives in its own file (mesh.c, sphere.c). */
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
    uint32_t prim;   /* triangle index (meshes), 0 for spheres */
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

/* Derived data for one shape (area and the per-face area distribution).
 * Returns false when the shape has zero area. */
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

#endif
