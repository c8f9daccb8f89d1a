/* Per-kind boundary functions, dispatched by shapes/shape_boundary.c (see
 * shapes/shape_boundary.h for what each one does). */
#ifndef PN_SHAPES_BOUNDARY_KINDS_H
#define PN_SHAPES_BOUNDARY_KINDS_H

#include "shapes/shape_boundary.h"

/* Position of mesh vertex v. */
static inline vec3 mesh_vertex(const shape *sh, uint32_t v)
{
    const float *p = sh->positions + 3 * (size_t)v;
    return v3(p[0], p[1], p[2]);
}

/* ---- meshes (mesh_boundary.c, mesh_projection.c) ---------------------------- */
uint32_t mesh_boundary_gaps(const shape *sh);
void mesh_silhouette_hit(const shape *sh, const bsample *smp, surface_hit *h);
bool mesh_is_own_prim(const bshape *b, const bsample *smp, uint32_t prim);
pn_status mesh_bspace_build(bshape *b, const shape *sh, double *weight, errbuf *err);
void mesh_bspace_free(bshape *b);
vec3 mesh_xb_velocity(const shape *sh, const bshape *b, const bsample *smp, const shape_tangent *st);
void mesh_xb_adjoint(const shape *sh, const bshape *b, const bsample *smp, vec3 g, const shape_grad *sg);
void mesh_bspace_sample(const shape *sh, const bshape *b, float us, float u1, float u2, bdir_mode mode, bsample *out);
uint32_t mesh_silhouettes(const shape *sh, const bshape *b, uint32_t bi, vec3 c, sil_item *out, float *angle);
bool mesh_bspace_invert(const shape *sh, const bshape *b, const bsample *smp, vec3 d, bdir_mode mode, float *us,
                        float u[3]);
bool mesh_silhouette_point(const shape *sh, const bshape *b, uint32_t item, vec3 c, float u, bsample *out, vec3 *t,
                           float *len);
uint32_t mesh_silhouettes_parallel(const shape *sh, const bshape *b, uint32_t bi, vec3 dir, sil_item *out,
                                   float *len);
uint32_t mesh_silhouettes_disk(const shape *sh, const bshape *b, uint32_t bi, vec3 c, vec3 axis, float a,
                               sil_item *out, float *weight);
bool mesh_silhouette_point_parallel(const shape *sh, const bshape *b, uint32_t item, vec3 dir, float u, bsample *out,
                                    vec3 *t, float *len);
float mesh_bspace_pdf(const shape *sh, const bshape *b, const bsample *smp, vec3 d, bdir_mode mode);

pn_status mesh_proj_build(proj_mesh *m, const bshape *b, const shape *sh, errbuf *err);
void mesh_proj_free(proj_mesh *m);
bool mesh_project(const shape *sh, const bshape *b, const proj_mesh *m, proj_mode mode, int walk_steps,
                  vec3 xa, const surface_hit *h, rng *r, bsample *out);
/* Jump on mesh sh with projection data m: from the point of face f at
 * barycentrics bary (of its 2nd and 3rd vertices), `steps` Newton steps
 * toward the smooth silhouette g(p) = n(p) . (p - x_a) = 0 of the
 * interpolated vertex normals, each followed by a return onto the mesh
 * (mesh_projection.c explains the step). Writes the face and barycentrics
 * where it lands; false when not even the first step is defined (a mesh
 * shaded with face normals, where g has no gradient along a face, or a seed
 * at a stationary point of g). */
bool mesh_proj_jump(const shape *sh, const proj_mesh *m, vec3 xa, uint32_t f, vec2 bary, int steps, uint32_t *f_out,
                    vec2 *bary_out);

/* ---- spheres (sphere_boundary.c) -------------------------------------------- */
pn_status sphere_bspace_build(bshape *b, const shape *sh, double *weight, errbuf *err);
void sphere_bspace_sample(const shape *sh, const bshape *b, float us, float u1, float u2, bsample *out);
bool sphere_bspace_invert(const shape *sh, const bsample *smp, vec3 d, float *us, float u[3]);
float sphere_bspace_pdf(const shape *sh, const bshape *b);
uint32_t sphere_silhouettes(const shape *sh, uint32_t bi, vec3 c, sil_item *out, float *angle);
bool sphere_silhouette_point(const shape *sh, vec3 c, float u, bsample *out, vec3 *t, float *len);
uint32_t sphere_silhouettes_parallel(const shape *sh, uint32_t bi, sil_item *out, float *len);
uint32_t sphere_silhouettes_disk(const shape *sh, uint32_t bi, vec3 c, float a, sil_item *out, float *weight);
bool sphere_silhouette_point_parallel(const shape *sh, vec3 dir, float u, bsample *out, vec3 *t, float *len);
void sphere_silhouette_hit(const shape *sh, const bsample *smp, surface_hit *h);
vec3 sphere_xb_velocity(const shape *sh, const bsample *smp, const shape_tangent *st);
void sphere_xb_adjoint(const shape *sh, const bsample *smp, vec3 g, const shape_grad *sg);
bool sphere_project(const shape *sh, vec3 xa, vec3 w, bsample *out);

/* ---- curves (curve_boundary.c) ---------------------------------------------- */
pn_status curve_bspace_build(bshape *b, const shape *sh, double *weight, errbuf *err);
void curve_bspace_sample(const shape *sh, const bshape *b, float us, float u1, float u2, bsample *out);
bool curve_bspace_invert(const shape *sh, const bsample *smp, vec3 d, float *us, float u[3]);
float curve_bspace_pdf(const shape *sh, const bshape *b, const bsample *smp, vec3 d);
uint32_t curve_boundary_gaps(const shape *sh);
uint32_t curve_silhouette_cap(const bshape *b);
uint32_t curve_silhouettes(const shape *sh, uint32_t bi, vec3 c, sil_item *out, float *angle);
bool curve_silhouette_point(const shape *sh, uint32_t item, vec3 c, float u, bsample *out, vec3 *t, float *len);
void curve_silhouette_hit(const shape *sh, const bsample *smp, surface_hit *h);
bool curve_is_own_prim(const bsample *smp, uint32_t prim);
vec3 curve_xb_velocity(const shape *sh, const bsample *smp, const shape_tangent *st);
void curve_xb_adjoint(const shape *sh, const bsample *smp, vec3 g, const shape_grad *sg);

/* ---- SDF grids (sdf_boundary.c) ----------------------------------------------- */
pn_status sdf_bspace_build(bshape *b, const shape *sh, double *weight, errbuf *err);
uint32_t sdf_boundary_gaps(const shape *sh);
uint32_t sdf_silhouette_cap(const bshape *b);
uint32_t sdf_silhouettes(const shape *sh, uint32_t bi, vec3 c, sil_item *out, float *angle);
bool sdf_silhouette_point(const shape *sh, uint32_t item, vec3 c, float u, bsample *out, vec3 *t, float *len);
uint32_t sdf_silhouettes_parallel(const shape *sh, uint32_t bi, vec3 dir, sil_item *out, float *len);
bool sdf_silhouette_point_parallel(const shape *sh, uint32_t item, vec3 dir, float u, bsample *out, vec3 *t,
                                   float *len);
uint32_t sdf_silhouettes_disk(const shape *sh, uint32_t bi, vec3 c, vec3 axis, float a, sil_item *out, float *weight);
void sdf_silhouette_hit(const shape *sh, const bsample *smp, surface_hit *h);
bool sdf_is_own_prim(const bsample *smp, uint32_t prim);
vec3 sdf_xb_velocity(const shape *sh, const bsample *smp, const shape_tangent *st);
void sdf_xb_adjoint(const shape *sh, const bsample *smp, vec3 g, const shape_grad *sg);

#endif
