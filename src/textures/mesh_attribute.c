/* mesh_attribute (Mitsuba 3's): the value of a named vertex attribute of the
 * hit mesh, A = b0 A_0 + b1 A_1 + b2 A_2 over the triangle's vertices
 * (b0 = 1 - b1 - b2), times the texture's scale. One-channel attributes are
 * gray. The attributes are the PLY file's (io/ply.c), named as Mitsuba names
 * them: vertex_color for r g b (red green blue), vertex_NAME otherwise. */
#include <string.h>

#include "textures/texture.h"

const shape_attribute *shape_find_attribute(const shape *sh, const char *name)
{
    if (!name) return NULL;
    for (uint32_t k = 0; k < sh->attribute_count; ++k)
        if (strcmp(sh->attributes[k].name, name) == 0) return &sh->attributes[k];
    return NULL;
}

/* The hit's attribute and triangle, or NULL when the lookup has no mesh hit
 * or the mesh lacks the attribute (the loader refuses such scenes). */
static const shape_attribute *hit_attribute(const scene *s, const texture *t, const tex_point *p,
                                            const uint32_t **ix)
{
    if (p->shape < 0 || (uint32_t)p->shape >= s->shape_count) return NULL;
    const shape *sh = &s->shapes[p->shape];
    if (sh->kind != SHAPE_MESH || p->prim >= sh->face_count) return NULL;
    *ix = sh->faces + 3 * (size_t)p->prim;
    return shape_find_attribute(sh, t->attribute);
}

static vec3 vertex_value(const shape_attribute *a, const float *data, uint32_t v)
{
    if (a->channels == 1) return v3s(data[v]);
    const float *q = data + 3 * (size_t)v;
    return v3(q[0], q[1], q[2]);
}

static vec3 interpolate(const shape_attribute *a, const float *data, const uint32_t *ix, vec2 b)
{
    float b0 = 1.0f - b.x - b.y;
    vec3 r = v3_scale(vertex_value(a, data, ix[0]), b0);
    r = v3_add(r, v3_scale(vertex_value(a, data, ix[1]), b.x));
    return v3_add(r, v3_scale(vertex_value(a, data, ix[2]), b.y));
}

vec3 mesh_attribute_eval(const scene *s, const texture *t, const tex_point *p)
{
    const uint32_t *ix;
    const shape_attribute *a = hit_attribute(s, t, p, &ix);
    if (!a) return v3s(0.0f);
    return v3_scale(interpolate(a, a->data, ix, p->bary), t->attribute_scale);
}

vec3 mesh_attribute_eval_dbary(const scene *s, const texture *t, const tex_point *p, vec3 *d_b1, vec3 *d_b2)
{
    const uint32_t *ix;
    *d_b1 = *d_b2 = v3s(0.0f);
    const shape_attribute *a = hit_attribute(s, t, p, &ix);
    if (!a) return v3s(0.0f);
    vec3 a0 = vertex_value(a, a->data, ix[0]);
    *d_b1 = v3_scale(v3_sub(vertex_value(a, a->data, ix[1]), a0), t->attribute_scale);
    *d_b2 = v3_scale(v3_sub(vertex_value(a, a->data, ix[2]), a0), t->attribute_scale);
    return v3_scale(interpolate(a, a->data, ix, p->bary), t->attribute_scale);
}

vec3 mesh_attribute_eval_data_tangent(const scene *s, const texture *t, const tex_point *p, const float *data_dot)
{
    const uint32_t *ix;
    const shape_attribute *a = hit_attribute(s, t, p, &ix);
    if (!a || !data_dot) return v3s(0.0f);
    return v3_scale(interpolate(a, data_dot, ix, p->bary), t->attribute_scale);
}

/* The transpose of interpolate: vertex k gets b_k * scale * adjoint (a gray
 * attribute the sum of the channels' adjoints). */
void d_mesh_attribute_eval_data(const scene *s, const texture *t, const tex_point *p, vec3 adjoint, float *d_data)
{
    const uint32_t *ix;
    const shape_attribute *a = hit_attribute(s, t, p, &ix);
    if (!a || !d_data) return;
    float w[3] = {1.0f - p->bary.x - p->bary.y, p->bary.x, p->bary.y};
    for (int k = 0; k < 3; ++k) {
        vec3 g = v3_scale(adjoint, w[k] * t->attribute_scale);
        if (a->channels == 1) {
            d_data[ix[k]] += g.x + g.y + g.z;
        } else {
            float *q = d_data + 3 * (size_t)ix[k];
            q[0] += g.x;
            q[1] += g.y;
            q[2] += g.z;
        }
    }
}
