/* Dispatch over shape kinds for the boundary terms: one switch per
 * operation of shapes/shape_boundary.h, no default:, so that -Wswitch-enum
 * names each one a new kind must fill. */
#include "shapes/shape_boundary.h"

#include <string.h>

#include "penumbra/penumbra.h"
#include "shapes/boundary_kinds.h"

pn_status shape_bspace_build(bshape *b, const shape *sh, double *weight, errbuf *err)
{
    *weight = 0.0;
    switch (b->kind) {
    case SHAPE_MESH: return mesh_bspace_build(b, sh, weight, err);
    case SHAPE_SPHERE: return sphere_bspace_build(b, sh, weight, err);
    case SHAPE_CURVE: return curve_bspace_build(b, sh, weight, err);
    case SHAPE_SDF: return sdf_bspace_build(b, sh, weight, err);
    case SHAPE_KIND_COUNT: break;
    }
    return PN_OK;
}

void shape_bspace_free(bshape *b)
{
    switch (b->kind) {
    case SHAPE_MESH: mesh_bspace_free(b); return;
    case SHAPE_SPHERE: return;
    case SHAPE_CURVE: return;
    case SHAPE_SDF: return;
    case SHAPE_KIND_COUNT: return;
    }
}

void shape_bspace_sample(const shape *sh, const bshape *b, float us, float u1, float u2, bdir_mode mode,
                         bsample *out)
{
    switch (b->kind) {
    case SHAPE_MESH: mesh_bspace_sample(sh, b, us, u1, u2, mode, out); return;
    case SHAPE_SPHERE: sphere_bspace_sample(sh, b, us, u1, u2, out); return;
    case SHAPE_CURVE: curve_bspace_sample(sh, b, us, u1, u2, out); return;
    case SHAPE_SDF: break;
    case SHAPE_KIND_COUNT: break;
    }
    out->valid = false;
    out->pdf = 0.0f;
    out->nb = v3s(0.0f);
}

bool shape_bspace_invert(const shape *sh, const bshape *b, const bsample *smp, vec3 d, bdir_mode mode, float *us,
                         float u[3])
{
    switch (b->kind) {
    case SHAPE_MESH: return mesh_bspace_invert(sh, b, smp, d, mode, us, u);
    case SHAPE_SPHERE: return sphere_bspace_invert(sh, smp, d, us, u);
    case SHAPE_CURVE: return curve_bspace_invert(sh, smp, d, us, u);
    case SHAPE_SDF: return false;
    case SHAPE_KIND_COUNT: break;
    }
    return false;
}

const float *shape_bspace_pieces(const shape *sh, const bshape *b, uint32_t *n, uint32_t *key_bound)
{
    switch (b->kind) {
    case SHAPE_MESH:
        *n = b->as.mesh.edge_count;
        *key_bound = 3u * sh->face_count;
        return b->as.mesh.edge_distrib.cdf;
    case SHAPE_CURVE: break;
    case SHAPE_SDF: break;
    case SHAPE_SPHERE: break;
    case SHAPE_KIND_COUNT: break;
    }
    *n = 1;
    *key_bound = 1;
    return NULL;
}

uint32_t shape_bspace_piece_key(const bshape *b, uint32_t i)
{
    switch (b->kind) {
    case SHAPE_MESH: {
        /* the edge's face and its corner opposite the edge (its two ends' corners may begin other edges) */
        const bedge *e = &b->as.mesh.edges[i];
        return 3u * e->f0 + (3u - e->corner0[0] - e->corner0[1]);
    }
    case SHAPE_SPHERE: return 0;
    case SHAPE_CURVE: return 0;
    case SHAPE_SDF: return 0;
    case SHAPE_KIND_COUNT: break;
    }
    return 0;
}

float shape_bspace_pdf(const shape *sh, const bshape *b, const bsample *smp, vec3 d, bdir_mode mode)
{
    switch (b->kind) {
    case SHAPE_MESH: return mesh_bspace_pdf(sh, b, smp, d, mode);
    case SHAPE_SPHERE: return sphere_bspace_pdf(sh, b);
    case SHAPE_CURVE: return curve_bspace_pdf(sh, b, smp, d);
    case SHAPE_SDF: return 0.0f;
    case SHAPE_KIND_COUNT: break;
    }
    return 0.0f;
}

uint32_t shape_silhouette_cap(const bshape *b)
{
    switch (b->kind) {
    case SHAPE_MESH: return b->as.mesh.edge_count;
    case SHAPE_SPHERE: return 1u;
    case SHAPE_CURVE: return curve_silhouette_cap(b);
    case SHAPE_SDF: return sdf_silhouette_cap(b);
    case SHAPE_KIND_COUNT: break;
    }
    return 0u;
}

uint32_t shape_silhouettes(const shape *sh, const bshape *b, uint32_t bi, vec3 c, sil_item *out, float *angle)
{
    switch (b->kind) {
    case SHAPE_MESH: return mesh_silhouettes(sh, b, bi, c, out, angle);
    case SHAPE_SPHERE: return sphere_silhouettes(sh, bi, c, out, angle);
    case SHAPE_CURVE: return curve_silhouettes(sh, bi, c, out, angle);
    case SHAPE_SDF: return sdf_silhouettes(sh, bi, c, out, angle);
    case SHAPE_KIND_COUNT: break;
    }
    return 0u;
}

bool shape_silhouette_point(const shape *sh, const bshape *b, uint32_t item, vec3 c, float u, bsample *out, vec3 *t,
                            float *len)
{
    switch (b->kind) {
    case SHAPE_MESH: return mesh_silhouette_point(sh, b, item, c, u, out, t, len);
    case SHAPE_SPHERE: return sphere_silhouette_point(sh, c, u, out, t, len);
    case SHAPE_CURVE: return curve_silhouette_point(sh, item, c, u, out, t, len);
    case SHAPE_SDF: return sdf_silhouette_point(sh, item, c, u, out, t, len);
    case SHAPE_KIND_COUNT: break;
    }
    return false;
}

uint32_t shape_silhouettes_parallel(const shape *sh, const bshape *b, uint32_t bi, vec3 dir, sil_item *out, float *len)
{
    switch (b->kind) {
    case SHAPE_MESH: return mesh_silhouettes_parallel(sh, b, bi, dir, out, len);
    case SHAPE_SPHERE: return sphere_silhouettes_parallel(sh, bi, out, len);
    case SHAPE_CURVE: return 0u; /* not yet: shape_has_sensor_silhouettes */
    case SHAPE_SDF: return sdf_silhouettes_parallel(sh, bi, dir, out, len);
    case SHAPE_KIND_COUNT: break;
    }
    return 0u;
}

bool shape_has_sensor_silhouettes(const shape *sh)
{
    switch (sh->kind) {
    case SHAPE_MESH: return true;
    case SHAPE_SPHERE: return true;
    case SHAPE_CURVE: return false;
    case SHAPE_SDF: return true;
    case SHAPE_KIND_COUNT: break;
    }
    return false;
}

uint32_t shape_silhouettes_disk(const shape *sh, const bshape *b, uint32_t bi, vec3 c, vec3 axis, float a,
                                sil_item *out, float *weight)
{
    switch (b->kind) {
    case SHAPE_MESH: return mesh_silhouettes_disk(sh, b, bi, c, axis, a, out, weight);
    case SHAPE_SPHERE: return sphere_silhouettes_disk(sh, bi, c, a, out, weight);
    case SHAPE_CURVE: return 0u; /* not yet: shape_has_sensor_silhouettes */
    case SHAPE_SDF: return sdf_silhouettes_disk(sh, bi, c, axis, a, out, weight);
    case SHAPE_KIND_COUNT: break;
    }
    return 0u;
}

bool shape_silhouette_point_parallel(const shape *sh, const bshape *b, uint32_t item, vec3 dir, float u, bsample *out,
                                     vec3 *t, float *len)
{
    switch (b->kind) {
    case SHAPE_MESH: return mesh_silhouette_point_parallel(sh, b, item, dir, u, out, t, len);
    case SHAPE_SPHERE: return sphere_silhouette_point_parallel(sh, dir, u, out, t, len);
    case SHAPE_CURVE: return false;
    case SHAPE_SDF: return sdf_silhouette_point_parallel(sh, item, dir, u, out, t, len);
    case SHAPE_KIND_COUNT: break;
    }
    return false;
}

void shape_silhouette_hit(const shape *sh, const bsample *smp, surface_hit *h)
{
    switch (smp->kind) {
    case SHAPE_MESH: mesh_silhouette_hit(sh, smp, h); return;
    case SHAPE_SPHERE: sphere_silhouette_hit(sh, smp, h); return;
    case SHAPE_CURVE: curve_silhouette_hit(sh, smp, h); return;
    case SHAPE_SDF: sdf_silhouette_hit(sh, smp, h); return;
    case SHAPE_KIND_COUNT: break;
    }
    memset(h, 0, sizeof *h);
    h->shape = smp->shape;
}

bool shape_is_own_prim(const bshape *b, const bsample *smp, uint32_t prim)
{
    switch (b->kind) {
    case SHAPE_MESH: return mesh_is_own_prim(b, smp, prim);
    case SHAPE_SPHERE: return true;
    case SHAPE_CURVE: return curve_is_own_prim(smp, prim);
    case SHAPE_SDF: return sdf_is_own_prim(smp, prim);
    case SHAPE_KIND_COUNT: break;
    }
    return false;
}

vec3 shape_xb_velocity(const shape *sh, const bshape *b, const bsample *smp, const shape_tangent *st)
{
    switch (b->kind) {
    case SHAPE_MESH: return mesh_xb_velocity(sh, b, smp, st);
    case SHAPE_SPHERE: return sphere_xb_velocity(sh, smp, st);
    case SHAPE_CURVE: return curve_xb_velocity(sh, smp, st);
    case SHAPE_SDF: return sdf_xb_velocity(sh, smp, st);
    case SHAPE_KIND_COUNT: break;
    }
    return v3s(0.0f);
}

void shape_xb_adjoint(const shape *sh, const bshape *b, const bsample *smp, vec3 g, const shape_grad *sg)
{
    switch (b->kind) {
    case SHAPE_MESH: mesh_xb_adjoint(sh, b, smp, g, sg); return;
    case SHAPE_SPHERE: sphere_xb_adjoint(sh, smp, g, sg); return;
    case SHAPE_CURVE: curve_xb_adjoint(sh, smp, g, sg); return;
    case SHAPE_SDF: sdf_xb_adjoint(sh, smp, g, sg); return;
    case SHAPE_KIND_COUNT: return;
    }
}

uint32_t shape_boundary_gaps(const shape *sh)
{
    switch (sh->kind) {
    case SHAPE_MESH: return mesh_boundary_gaps(sh);
    case SHAPE_SPHERE: return 0u;
    case SHAPE_CURVE: return curve_boundary_gaps(sh);
    case SHAPE_SDF: return sdf_boundary_gaps(sh);
    case SHAPE_KIND_COUNT: break;
    }
    return 0u;
}

pn_status shape_proj_build(proj_shape *ps, const bshape *b, const shape *sh, errbuf *err)
{
    switch (b->kind) {
    case SHAPE_MESH: return mesh_proj_build(&ps->as.mesh, b, sh, err);
    case SHAPE_SPHERE: return PN_OK;
    case SHAPE_CURVE: return PN_OK;
    case SHAPE_SDF: return PN_OK;
    case SHAPE_KIND_COUNT: break;
    }
    return PN_OK;
}

void shape_proj_free(proj_shape *ps, const bshape *b)
{
    switch (b->kind) {
    case SHAPE_MESH: mesh_proj_free(&ps->as.mesh); return;
    case SHAPE_SPHERE: return;
    case SHAPE_CURVE: return;
    case SHAPE_SDF: return;
    case SHAPE_KIND_COUNT: return;
    }
}

bool shape_project(const shape *sh, const bshape *b, const proj_shape *ps, proj_mode mode,
                   int walk_steps, vec3 xa, vec3 w, const surface_hit *h, rng *r, bsample *out)
{
    switch (b->kind) {
    case SHAPE_MESH: return mesh_project(sh, b, &ps->as.mesh, mode, walk_steps, xa, h, r, out);
    case SHAPE_SPHERE: return sphere_project(sh, xa, w, out);
    case SHAPE_CURVE: return false;
    case SHAPE_SDF: return false;
    case SHAPE_KIND_COUNT: break;
    }
    return false;
}
