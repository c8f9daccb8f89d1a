/* Dispatch over shape kinds for commit, sampling and hit construction. */
#include "shapes/shape.h"

#include <string.h>

#include "shapes/kinds.h"

bool shape_commit(shape *sh)
{
    switch (sh->kind) {
    case SHAPE_MESH: return mesh_commit(sh);
    case SHAPE_SPHERE: return sphere_commit(sh);
    case SHAPE_CURVE: return curve_commit(sh);
    case SHAPE_SDF: return sdf_commit(sh);
    case SHAPE_KIND_COUNT: break;
    }
    return false;
}

bool shape_sample_area(const shape *sh, vec2 u, shape_sample *out)
{
    switch (sh->kind) {
    case SHAPE_MESH: return mesh_sample_area(sh, u, out);
    case SHAPE_SPHERE: return sphere_sample_area(sh, u, out);
    case SHAPE_CURVE: return false;
    case SHAPE_SDF: return false;
    case SHAPE_KIND_COUNT: break;
    }
    return false;
}

void shape_fill_hit(const shape *sh, int32_t shape_index, vec3 o, vec3 d, float t, uint32_t prim,
                    vec2 bary, surface_hit *h)
{
    h->shape = shape_index;
    h->prim = prim;
    h->t = t;
    h->bary = bary;
    switch (sh->kind) {
    case SHAPE_MESH: mesh_fill_hit(sh, o, d, t, prim, bary, h); break;
    case SHAPE_SPHERE: sphere_fill_hit(sh, o, d, t, h); break;
    case SHAPE_CURVE: curve_fill_hit(sh, o, d, t, prim, bary, h); break;
    case SHAPE_SDF: sdf_fill_hit(sh, o, d, t, prim, h); break;
    case SHAPE_KIND_COUNT: break;
    }
}

/* The hit's tangent is the derivative of shape_fill_hit's outputs along the
 * moving ray and surface (DESIGN.md section 2); each kind differentiates its
 * own intersection. A NULL st means a static shape. */
void shape_hit_tangent(const shape *sh, const surface_hit *h, vec3 o, vec3 d, vec3 o_dot, vec3 d_dot,
                       const shape_tangent *st, hit_tangent *out)
{
    switch (sh->kind) {
    case SHAPE_MESH: mesh_hit_tangent(sh, h, o, d, o_dot, d_dot, st, out); return;
    case SHAPE_SPHERE: sphere_hit_tangent(sh, h, o, d, o_dot, d_dot, st, out); return;
    case SHAPE_CURVE: curve_hit_tangent(sh, h, o, d, o_dot, d_dot, st, out); return;
    case SHAPE_SDF: sdf_hit_tangent(sh, h, o, d, o_dot, d_dot, st, out); return;
    case SHAPE_KIND_COUNT: break;
    }
    memset(out, 0, sizeof *out);
}

/* Transpose of shape_hit_tangent (the same linear map, applied backwards);
 * NULL o_bar, d_bar or g, and NULL buffers inside g, are skipped. */
void d_shape_hit(const shape *sh, const surface_hit *h, vec3 o, vec3 d, const hit_adjoint *adj, vec3 *o_bar,
                 vec3 *d_bar, const shape_grad *g)
{
    switch (sh->kind) {
    case SHAPE_MESH: d_mesh_hit(sh, h, o, d, adj, o_bar, d_bar, g); return;
    case SHAPE_SPHERE: d_sphere_hit(sh, h, o, d, adj, o_bar, d_bar, g); return;
    case SHAPE_CURVE: d_curve_hit(sh, h, o, d, adj, o_bar, d_bar, g); return;
    case SHAPE_SDF: d_sdf_hit(sh, h, o, d, adj, o_bar, d_bar, g); return;
    case SHAPE_KIND_COUNT: break;
    }
}
