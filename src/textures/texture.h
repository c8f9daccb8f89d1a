/* Bitmap texture lookups (bilinear or nearest, repeat/mirror/clamp), and the
 * evaluation of possibly-textured parameters. Per-ray code: static inline. */
#ifndef PN_TEXTURES_TEXTURE_H
#define PN_TEXTURES_TEXTURE_H

#include "core/error.h"
#include "scene/scene.h"

/* Linear RGB value of t at surface uv. As in Mitsuba, uv (0, 0) is the top-left
 * corner of the image (row 0) and u grows to the right, v downward; OBJ texture
 * coordinates are flipped at load (flip_tex_coords) to match. The to_uv scale
 * and offset are applied first. */
vec3 texture_eval(const texture *t, vec2 uv);

/* The texel memory a scene may hold: `bytes` in all (TEXTURE_TEXEL_BYTES
 * a texel, whatever the file's format), `used` by the textures loaded. */
typedef struct texture_budget {
    uint64_t bytes, used;
} texture_budget;
#define TEXTURE_TEXEL_BYTES 12u

/* Reads the image at path (core/image.h: sRGB-decoded unless raw) into t's
 * width, height, data (3 floats per texel; 1-channel images are expanded to
 * gray RGB) and raw. The other fields are left as they are; t->data must not
 * own memory on entry. With a budget (NULL: none), an image larger than what
 * is left of it is refused from its header, before it is decoded, with
 * PN_ERROR_SCENE, and the texture's texels are added to budget->used. On
 * failure t->data is NULL and the message names path. */
pn_status texture_load(texture *t, const char *path, bool raw, texture_budget *budget, errbuf *err);

/* Where a texture is looked up: the surface uv and, for mesh attributes,
 * the mesh hit (shape index, triangle, barycentrics b1, b2 of vertices 1
 * and 2). shape -1: a lookup by uv alone (a mesh attribute is black there). */
typedef struct tex_point {
    vec2 uv;
    int32_t shape;
    uint32_t prim;
    vec2 bary;
} tex_point;

static inline tex_point tex_point_uv(vec2 uv)
{
    tex_point p;
    p.uv = uv;
    p.shape = -1;
    p.prim = 0;
    p.bary = v2(0.0f, 0.0f);
    return p;
}

/* ---- mesh_attribute (mesh_attribute.c) -------------------------------------
 * Mitsuba's mesh_attribute: the named vertex attribute of the mesh that is
 * hit, interpolated with the barycentrics and times the texture's scale; a
 * one-channel attribute is gray. */
/* The attribute of sh named `name`, or NULL. */
const shape_attribute *shape_find_attribute(const shape *sh, const char *name);
vec3 mesh_attribute_eval(const scene *s, const texture *t, const tex_point *p);
/* Its partials with respect to the barycentrics b1 and b2 (the attribute is
 * linear in them: scale (A_1 - A_0), scale (A_2 - A_0)). */
vec3 mesh_attribute_eval_dbary(const scene *s, const texture *t, const tex_point *p, vec3 *d_b1, vec3 *d_b2);
/* The lookup is linear in the attribute's values: its tangent for the value
 * tangent data_dot (channels * vertex_count floats of the hit mesh's
 * attribute)... */
vec3 mesh_attribute_eval_data_tangent(const scene *s, const texture *t, const tex_point *p, const float *data_dot);
/* ...and the adjoint, accumulated into d_data (same layout). */
void d_mesh_attribute_eval_data(const scene *s, const texture *t, const tex_point *p, vec3 adjoint, float *d_data);

/* The value of t at p: its texels at p->uv, or the mesh attribute. */
static inline vec3 texture_eval_at(const scene *s, const texture *t, const tex_point *p)
{
    switch (t->source) {
    case TEX_SOURCE_TEXELS: return texture_eval(t, p->uv);
    case TEX_SOURCE_MESH_ATTRIBUTE: return mesh_attribute_eval(s, t, p);
    }
    return v3s(0.0f);
}

/* The value of p at uv: p->value, or its texture's value (a texture of
 * texels: mesh attributes are looked up with tparam_eval_at). */
static inline vec3 tparam_eval(const scene *s, const tparam *p, vec2 uv)
{
    return p->tex == PN_NONE ? p->value : texture_eval(&s->textures[p->tex], uv);
}

/* The value of p at a lookup point. */
static inline vec3 tparam_eval_at(const scene *s, const tparam *p, const tex_point *at)
{
    return p->tex == PN_NONE ? p->value : texture_eval_at(s, &s->textures[p->tex], at);
}

/* ---- derivatives ---------------------------------------------------------- */
/* texture_eval and its partial derivatives with respect to u and v (zero
 * for nearest filtering, and across texel seams where the lookup is not
 * differentiable the one-sided value is used). */
vec3 texture_eval_duv(const texture *t, vec2 uv, vec3 *d_du, vec3 *d_dv);
/* The lookup is linear in the texel data: its value for the data tangent
 * `data_dot` (3 * width * height) at uv (forward mode)... */
vec3 texture_eval_data_tangent(const texture *t, vec2 uv, const float *data_dot);
/* ...and the adjoint: accumulates adjoint * weight into d_data (3 floats per texel). */
void d_texture_eval_data(const texture *t, vec2 uv, vec3 adjoint, float *d_data);

/* Second order, for bump maps (whose normal is the gradient's function):
 * texture_eval_duv's partials and the mixed partial d2f/du dv (the
 * bilinear lookup's d2f/du2 and d2f/dv2 are zero inside a texel cell; all
 * are zero for nearest filtering). Returns the value. */
vec3 texture_eval_duv2(const texture *t, vec2 uv, vec3 *d_du, vec3 *d_dv, vec3 *d_dudv);
/* The partials' tangents for the texel tangent data_dot... */
void texture_eval_duv_data_tangent(const texture *t, vec2 uv, const float *data_dot, vec3 *du_dot, vec3 *dv_dot);
/* ...and their adjoint: the adjoints a_du, a_dv of d f/du and d f/dv into
 * d_data (accumulated). */
void d_texture_eval_duv_data(const texture *t, vec2 uv, vec3 a_du, vec3 a_dv, float *d_data);

#endif
