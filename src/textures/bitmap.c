/* Bitmap texture lookup as Mitsuba 3's `bitmap` plugin does it: uv is scaled
 * and offset, then texel centres sit at (i + 0.5) / width; bilinear or nearest
 * filtering with repeat, mirror or clamp wrapping. */
#include "textures/texture.h"

#include <stdlib.h>

#include "core/image.h"

/* Folds u into one period of the wrap mode before scaling to texels, so that
 * huge coordinates cannot overflow the integer texel index; the lookup is
 * periodic with that period, so the result does not change. */
static float reduce_coord(float u, tex_wrap wrap)
{
    switch (wrap) {
    case TEX_WRAP_REPEAT: return u - floorf(u);
    case TEX_WRAP_MIRROR: return u - 2.0f * floorf(0.5f * u);
    case TEX_WRAP_CLAMP: return u < -1.0f ? -1.0f : u > 2.0f ? 2.0f : u;
    }
    return 0.0f;
}

static int32_t wrap_index(int32_t i, int32_t n, tex_wrap wrap)
{
    switch (wrap) {
    case TEX_WRAP_REPEAT: {
        int32_t m = i % n;
        return m < 0 ? m + n : m;
    }
    case TEX_WRAP_MIRROR: {
        int32_t m = i % (2 * n);
        if (m < 0)
            m += 2 * n;
        return m >= n ? 2 * n - 1 - m : m;
    }
    case TEX_WRAP_CLAMP: return i < 0 ? 0 : i >= n ? n - 1 : i;
    }
    return 0;
}

static vec3 texel(const texture *t, int32_t i, int32_t j)
{
    const float *p = t->data + 3 * ((size_t)j * t->width + (size_t)i);
    return v3(p[0], p[1], p[2]);
}

vec3 texture_eval(const texture *t, vec2 uv)
{
    if (!t->data || t->width == 0 || t->height == 0)
        return v3(0.0f, 0.0f, 0.0f);
    float u = isfinite(uv.x) ? uv.x : 0.0f, v = isfinite(uv.y) ? uv.y : 0.0f;
    u = u * t->uv_scale[0] + t->uv_offset[0];
    v = v * t->uv_scale[1] + t->uv_offset[1];
    if (!isfinite(u))
        u = 0.0f;
    if (!isfinite(v))
        v = 0.0f;
    u = reduce_coord(u, t->wrap);
    v = reduce_coord(v, t->wrap);
    int32_t w = (int32_t)t->width, h = (int32_t)t->height;

    switch (t->filter) {
    case TEX_FILTER_NEAREST: {
        int32_t i = wrap_index((int32_t)floorf(u * (float)w), w, t->wrap);
        int32_t j = wrap_index((int32_t)floorf(v * (float)h), h, t->wrap);
        return texel(t, i, j);
    }
    case TEX_FILTER_BILINEAR: {
        /* Texel centres at (i + 0.5) / w: shift by half a texel, then blend
         * the four texels around the point. */
        float x = u * (float)w - 0.5f, y = v * (float)h - 0.5f;
        float fx = floorf(x), fy = floorf(y);
        float ax = x - fx, ay = y - fy;
        int32_t x0 = (int32_t)fx, y0 = (int32_t)fy;
        int32_t i0 = wrap_index(x0, w, t->wrap), i1 = wrap_index(x0 + 1, w, t->wrap);
        int32_t j0 = wrap_index(y0, h, t->wrap), j1 = wrap_index(y0 + 1, h, t->wrap);
        vec3 top = v3_add(v3_scale(texel(t, i0, j0), 1.0f - ax), v3_scale(texel(t, i1, j0), ax));
        vec3 bot = v3_add(v3_scale(texel(t, i0, j1), 1.0f - ax), v3_scale(texel(t, i1, j1), ax));
        return v3_add(v3_scale(top, 1.0f - ay), v3_scale(bot, ay));
    }
    }
    return v3(0.0f, 0.0f, 0.0f);
}

pn_status texture_load(texture *t, const char *path, bool raw, errbuf *err)
{
    image img;
    t->data = NULL;
    t->width = t->height = 0;
    pn_status st = image_read(path, raw, &img, err);
    if (st != PN_OK)
        return st;
    uint32_t w = img.width, h = img.height, c = img.channels;
    size_t n = (size_t)w * h;
    if (c == 3) {
        t->data = img.data;
    } else {
        float *rgb = malloc(3 * n * sizeof(float));
        if (!rgb) {
            image_free(&img);
            return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "'%s': no memory for the texture", path);
        }
        for (size_t i = 0; i < n; i++)
            for (uint32_t k = 0; k < 3; k++)
                rgb[3 * i + k] = img.data[i * c + (c == 1 ? 0 : k)];
        image_free(&img);
        t->data = rgb;
    }
    t->width = w;
    t->height = h;
    t->raw = raw;
    return PN_OK;
}
