/* Dispatch over shape kinds for commit, sampling and hit construction. */
#include "shapes/shape.h"

#include "shapes/kinds.h"

bool shape_commit(shape *sh)
{
    switch (sh->kind) {
    case SHAPE_MESH: return mesh_commit(sh);
    case SHAPE_SPHERE: return sphere_commit(sh);
    case SHAPE_KIND_COUNT: break;
    }
    return false;
}

bool shape_sample_area(const shape *sh, vec2 u, shape_sample *out)
{
    switch (sh->kind) {
    case SHAPE_MESH: return mesh_sample_area(sh, u, out);
    case SHAPE_SPHERE: return sphere_sample_area(sh, u, out);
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
    case SHAPE_KIND_COUNT: break;
    }
}
