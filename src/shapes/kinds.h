/* Per-kind shape functions, dispatched by shapes/shape.c. */
#ifndef PN_SHAPES_KINDS_H
#define PN_SHAPES_KINDS_H

#include "shapes/shape.h"

bool mesh_commit(shape *sh);
bool mesh_compute_vertex_normals(shape *sh);
bool mesh_sample_area(const shape *sh, vec2 u, shape_sample *out);
void mesh_fill_hit(const shape *sh, vec3 o, vec3 d, float t, uint32_t prim, vec2 bary, surface_hit *h);
void mesh_hit_tangent(const shape *sh, const surface_hit *h, vec3 o, vec3 d, vec3 o_dot, vec3 d_dot,
                      const shape_tangent *st, hit_tangent *out);
void d_mesh_hit(const shape *sh, const surface_hit *h, vec3 o, vec3 d, const hit_adjoint *adj, vec3 *o_bar,
                vec3 *d_bar, const shape_grad *g);

bool sphere_commit(shape *sh);
bool sphere_sample_area(const shape *sh, vec2 u, shape_sample *out);
void sphere_fill_hit(const shape *sh, vec3 o, vec3 d, float t, surface_hit *h);
void sphere_hit_tangent(const shape *sh, const surface_hit *h, vec3 o, vec3 d, vec3 o_dot, vec3 d_dot,
                        const shape_tangent *st, hit_tangent *out);
void d_sphere_hit(const shape *sh, const surface_hit *h, vec3 o, vec3 d, const hit_adjoint *adj, vec3 *o_bar,
                  vec3 *d_bar, const shape_grad *g);

bool curve_commit(shape *sh);
void curve_fill_hit(const shape *sh, vec3 o, vec3 d, float t, uint32_t prim, vec2 bary, surface_hit *h);
void curve_hit_tangent(const shape *sh, const surface_hit *h, vec3 o, vec3 d, vec3 o_dot, vec3 d_dot,
                       const shape_tangent *st, hit_tangent *out);
/* The hit at point p of segment seg at local parameter v (p on the surface:
 * a boundary point), as curve_fill_hit would make it; shape index si. */
void curve_point_hit(const shape *sh, int32_t si, uint32_t seg, float v, vec3 p, surface_hit *h);
void d_curve_hit(const shape *sh, const surface_hit *h, vec3 o, vec3 d, const hit_adjoint *adj, vec3 *o_bar,
                 vec3 *d_bar, const shape_grad *g);

bool sdf_commit(shape *sh);
void sdf_fill_hit(const shape *sh, vec3 o, vec3 d, float t, uint32_t prim, surface_hit *h);
void sdf_hit_tangent(const shape *sh, const surface_hit *h, vec3 o, vec3 d, vec3 o_dot, vec3 d_dot,
                     const shape_tangent *st, hit_tangent *out);
void d_sdf_hit(const shape *sh, const surface_hit *h, vec3 o, vec3 d, const hit_adjoint *adj, vec3 *o_bar,
               vec3 *d_bar, const shape_grad *g);

#endif
