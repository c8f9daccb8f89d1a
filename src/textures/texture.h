/* Bitmap texture lookups (bilinear or nearest, repeat/mirror/clamp), and the
 * evaluation of possibly-textured parameters. Per-ray code: static inline. */
#ifndef PN_TEXTURES_TEXTURE_H
#define PN_TEXTURES_TEXTURE_H

#include "scene/scene.h"

/* Linear RGB value of t at surface uv (v up, so row 0 is v = 1). */
vec3 texture_eval(const texture *t, vec2 uv);

/* The value of p at uv: p->value, or its texture's value. */
static inline vec3 tparam_eval(const scene *s, const tparam *p, vec2 uv)
{
    return p->tex == PN_NONE ? p->value : texture_eval(&s->textures[p->tex], uv);
}

#endif
