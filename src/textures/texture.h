/* Bitmap texture lookups (bilinear or nearest, repeat/mirror/clamp), and the
 * evaluation of possibly-textured parameters. Per-ray code: static inline. */
#ifndef PN_TEXTURES_TEXTURE_H
#define PN_TEXTURES_TEXTURE_H

#include "scene/scene.h"

/* Linear RGB value of t at surface uv. As in Mitsuba, uv (0, 0) is the top-left
 * corner of the image (row 0) and u grows to the right, v downward; OBJ texture
 * coordinates are flipped at load (flip_tex_coords) to match. The to_uv scale
 * and offset are applied first. */
vec3 texture_eval(const texture *t, vec2 uv);

/* The value of p at uv: p->value, or its texture's value. */
static inline vec3 tparam_eval(const scene *s, const tparam *p, vec2 uv)
{
    return p->tex == PN_NONE ? p->value : texture_eval(&s->textures[p->tex], uv);
}

#endif
