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

/* The value of p at uv: p->value, or its texture's value. */
static inline vec3 tparam_eval(const scene *s, const tparam *p, vec2 uv)
{
    return p->tex == PN_NONE ? p->value : texture_eval(&s->textures[p->tex], uv);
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

#endif
