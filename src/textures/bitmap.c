/* Bitmap texture lookup as Mitsuba 3's `bitmap` plugin does it: uv is scaled
 * and offset, then texel centres sit at (i + 0.5) / width; bilinear or nearest
 * filtering with repeat, mirror or clamp wrapping. */
#include "textures/texture.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "core/alloc.h"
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

/* The texels a lookup reads and how it weights them. For nearest filtering
 * i[1] == i[0], j[1] == j[0] and ax = ay = 0, so only texel (i[0], j[0])
 * counts. dx_du, dy_dv are the derivatives of the continuous texel
 * coordinates x, y with respect to the input u, v: the chain through
 * uv_scale, the wrap fold and the texel count (zero for nearest filtering,
 * non-finite input, or a clamp fold outside its range). */
typedef struct footprint {
    int32_t i[2], j[2];
    float ax, ay;
    float dx_du, dy_dv;
    bool nearest;
} footprint;

/* Derivative of reduce_coord: the repeat and mirror folds subtract a
 * piecewise constant, so it is 1 (the mirror's reflection happens in
 * wrap_index on the integer texel indices, which swaps the order of the two
 * texels blended and so flips the sign of the value's derivative by itself);
 * the clamp fold is constant outside [-1, 2] (there both texels clamp to the
 * same border texel, so the value's derivative would vanish anyway; the
 * zero here says so where the chain is formed). */
static float reduce_coord_d(float u, tex_wrap wrap)
{
    switch (wrap) {
    case TEX_WRAP_REPEAT:
    case TEX_WRAP_MIRROR: return 1.0f;
    case TEX_WRAP_CLAMP: return u < -1.0f || u > 2.0f ? 0.0f : 1.0f;
    }
    return 0.0f;
}

/* The footprint of a lookup at uv. False for an empty texture (the lookup
 * is zero then). The arithmetic is the one texture_eval has always used. */
static bool lookup_footprint(const texture *t, vec2 uv, footprint *fp)
{
    if (!t->data || t->width == 0 || t->height == 0)
        return false;
    /* a non-finite coordinate is replaced by 0: a constant, derivative 0 */
    float du = isfinite(uv.x) ? t->uv_scale[0] : 0.0f, dv = isfinite(uv.y) ? t->uv_scale[1] : 0.0f;
    float u = isfinite(uv.x) ? uv.x : 0.0f, v = isfinite(uv.y) ? uv.y : 0.0f;
    u = u * t->uv_scale[0] + t->uv_offset[0];
    v = v * t->uv_scale[1] + t->uv_offset[1];
    if (!isfinite(u)) {
        u = 0.0f;
        du = 0.0f;
    }
    if (!isfinite(v)) {
        v = 0.0f;
        dv = 0.0f;
    }
    du *= reduce_coord_d(u, t->wrap);
    dv *= reduce_coord_d(v, t->wrap);
    u = reduce_coord(u, t->wrap);
    v = reduce_coord(v, t->wrap);
    int32_t w = (int32_t)t->width, h = (int32_t)t->height;

    switch (t->filter) {
    case TEX_FILTER_NEAREST: {
        fp->nearest = true;
        fp->i[0] = fp->i[1] = wrap_index((int32_t)floorf(u * (float)w), w, t->wrap);
        fp->j[0] = fp->j[1] = wrap_index((int32_t)floorf(v * (float)h), h, t->wrap);
        fp->ax = fp->ay = 0.0f;
        fp->dx_du = fp->dy_dv = 0.0f;
        return true;
    }
    case TEX_FILTER_BILINEAR: {
        /* Texel centres at (i + 0.5) / w: shift by half a texel, then blend
         * the four texels around the point. */
        float x = u * (float)w - 0.5f, y = v * (float)h - 0.5f;
        float fx = floorf(x), fy = floorf(y);
        fp->nearest = false;
        fp->ax = x - fx;
        fp->ay = y - fy;
        int32_t x0 = (int32_t)fx, y0 = (int32_t)fy;
        fp->i[0] = wrap_index(x0, w, t->wrap);
        fp->i[1] = wrap_index(x0 + 1, w, t->wrap);
        fp->j[0] = wrap_index(y0, h, t->wrap);
        fp->j[1] = wrap_index(y0 + 1, h, t->wrap);
        fp->dx_du = du * (float)w;
        fp->dy_dv = dv * (float)h;
        return true;
    }
    }
    return false;
}

/* Texel (i, j) of an RGB array with t's layout (the texture's own data or a
 * tangent of it). */
static vec3 texel(const texture *t, const float *data, int32_t i, int32_t j)
{
    const float *p = data + 3 * ((size_t)j * t->width + (size_t)i);
    return v3(p[0], p[1], p[2]);
}

/* The lookup of `data` over footprint fp: the texel itself, or the blend of
 * two rows (each a blend of two texels along x). */
static vec3 blend(const texture *t, const float *data, const footprint *fp)
{
    if (fp->nearest)
        return texel(t, data, fp->i[0], fp->j[0]);
    float ax = fp->ax, ay = fp->ay;
    vec3 top = v3_add(v3_scale(texel(t, data, fp->i[0], fp->j[0]), 1.0f - ax),
                      v3_scale(texel(t, data, fp->i[1], fp->j[0]), ax));
    vec3 bot = v3_add(v3_scale(texel(t, data, fp->i[0], fp->j[1]), 1.0f - ax),
                      v3_scale(texel(t, data, fp->i[1], fp->j[1]), ax));
    return v3_add(v3_scale(top, 1.0f - ay), v3_scale(bot, ay));
}

vec3 texture_eval(const texture *t, vec2 uv)
{
    footprint fp;
    if (!lookup_footprint(t, uv, &fp))
        return v3(0.0f, 0.0f, 0.0f);
    return blend(t, t->data, &fp);
}

/* Derivatives of the bilinear lookup. With T_ab the texel (i[a], j[b]),
 *     f = (1 - ay) [(1 - ax) T_00 + ax T_10] + ay [(1 - ax) T_01 + ax T_11],
 * ax = x - floor(x), x = fold(u s_u + o_u) w - 1/2 (and likewise y from v):
 *     df/dax = (1 - ay) (T_10 - T_00) + ay (T_11 - T_01),
 *     df/day = (1 - ax) (T_01 - T_00) + ax (T_11 - T_10),
 *     df/du  = df/dax * dx_du,  dx_du = w s_u fold'(.)  (df/dv likewise).
 * floor(x) is piecewise constant, so dax/dx = 1 between texel-centre lines;
 * on a line the floor picks the cell to the right (the one-sided value).
 * The mirror wrap needs no sign of its own: in a mirrored period
 * i[1] = i[0] - 1, so T_10 - T_00 already points the other way. Where the
 * clamp wrap makes i[0] == i[1] (outside the outer texel centres) the
 * difference, and so the derivative, is zero. Nearest filtering is piecewise
 * constant: derivative zero. */
vec3 texture_eval_duv(const texture *t, vec2 uv, vec3 *d_du, vec3 *d_dv)
{
    footprint fp;
    *d_du = *d_dv = v3(0.0f, 0.0f, 0.0f);
    if (!lookup_footprint(t, uv, &fp))
        return v3(0.0f, 0.0f, 0.0f);
    vec3 f = blend(t, t->data, &fp);
    if (fp.nearest)
        return f;
    vec3 t00 = texel(t, t->data, fp.i[0], fp.j[0]), t10 = texel(t, t->data, fp.i[1], fp.j[0]);
    vec3 t01 = texel(t, t->data, fp.i[0], fp.j[1]), t11 = texel(t, t->data, fp.i[1], fp.j[1]);
    vec3 d_ax = v3_add(v3_scale(v3_sub(t10, t00), 1.0f - fp.ay), v3_scale(v3_sub(t11, t01), fp.ay));
    vec3 d_ay = v3_add(v3_scale(v3_sub(t01, t00), 1.0f - fp.ax), v3_scale(v3_sub(t11, t10), fp.ax));
    *d_du = v3_scale(d_ax, fp.dx_du);
    *d_dv = v3_scale(d_ay, fp.dy_dv);
    return f;
}

/* The lookup is linear in the data with the footprint's weights, so its
 * tangent is the same lookup applied to the tangent data (blend, with the
 * same arithmetic as the value). */
vec3 texture_eval_data_tangent(const texture *t, vec2 uv, const float *data_dot)
{
    footprint fp;
    if (!data_dot || !lookup_footprint(t, uv, &fp))
        return v3(0.0f, 0.0f, 0.0f);
    return blend(t, data_dot, &fp);
}

static void accumulate(const texture *t, float *d_data, int32_t i, int32_t j, vec3 a, float weight)
{
    float *p = d_data + 3 * ((size_t)j * t->width + (size_t)i);
    p[0] += a.x * weight;
    p[1] += a.y * weight;
    p[2] += a.z * weight;
}

/* The transpose of blend: texel (i[a], j[b]) gets the adjoint times its
 * weight, wx_a wy_b with wx = (1 - ax, ax), wy = (1 - ay, ay); nearest
 * gives its single texel weight 1. A texel that appears twice (the clamp
 * wrap at the border, or a one-texel-wide image) accumulates both weights. */
void d_texture_eval_data(const texture *t, vec2 uv, vec3 adjoint, float *d_data)
{
    footprint fp;
    if (!d_data || !lookup_footprint(t, uv, &fp))
        return;
    if (fp.nearest) {
        accumulate(t, d_data, fp.i[0], fp.j[0], adjoint, 1.0f);
        return;
    }
    float wx[2] = {1.0f - fp.ax, fp.ax}, wy[2] = {1.0f - fp.ay, fp.ay};
    for (int b = 0; b < 2; b++)
        for (int a = 0; a < 2; a++)
            accumulate(t, d_data, fp.i[a], fp.j[b], adjoint, wx[a] * wy[b]);
}

pn_status texture_load(texture *t, const char *path, bool raw, texture_budget *budget, errbuf *err)
{
    image img;
    t->data = NULL;
    t->width = t->height = 0;
    char what[192];
    image_limit lim = {UINT64_MAX, what};
    if (budget) {
        uint64_t left = budget->used < budget->bytes ? budget->bytes - budget->used : 0;
        lim.max_pixels = left / TEXTURE_TEXEL_BYTES;
        snprintf(what, sizeof what, "the scene's texture budget (%.1f MiB of %.1f MiB left, at %u bytes a texel; "
                 "raise it with --texture-budget or texture_budget=)", (double)left / 1048576.0,
                 (double)budget->bytes / 1048576.0, TEXTURE_TEXEL_BYTES);
    }
    pn_status st = image_read_limited(path, raw, budget ? &lim : NULL, &img, err);
    if (st != PN_OK)
        return st;
    uint32_t w = img.width, h = img.height, c = img.channels;
    size_t n = (size_t)w * h;
    if (c == 3) {
        t->data = img.data;
    } else {
        float *rgb = mem_malloc(3 * n * sizeof(float));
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
    /* a NaN or infinite texel would render black (or poison every sum it enters) without a word */
    for (size_t i = 0; i < 3 * n; i++)
        if (!isfinite(t->data[i])) {
            size_t px = i / 3;
            float v = t->data[i];
            mem_free(t->data);
            t->data = NULL;
            return pn_error(err, PN_ERROR_PARSE, "'%s': texel (%zu, %zu) is %s: textures and environment maps must be "
                            "finite", path, px % w, px / w, isnan(v) ? "NaN" : "infinite");
        }
    t->width = w;
    t->height = h;
    t->raw = raw;
    if (budget)
        budget->used += (uint64_t)TEXTURE_TEXEL_BYTES * n;
    return PN_OK;
}

/* Second order. With the notation of texture_eval_duv,
 *     d2f/dax day = T_11 - T_10 - T_01 + T_00,
 * so d2f/du dv = (T_11 - T_10 - T_01 + T_00) dx_du dy_dv. The partials are
 * linear in the texels with the weights
 *     df/du: dx_du (-(1 - ay), (1 - ay), -ay, ay) on (T_00, T_10, T_01, T_11),
 *     df/dv: dy_dv (-(1 - ax), -ax, (1 - ax), ax),
 * which the data tangent applies and the adjoint transposes. */
vec3 texture_eval_duv2(const texture *t, vec2 uv, vec3 *d_du, vec3 *d_dv, vec3 *d_dudv)
{
    footprint fp;
    vec3 f = texture_eval_duv(t, uv, d_du, d_dv);
    *d_dudv = v3s(0.0f);
    if (!lookup_footprint(t, uv, &fp) || fp.nearest) return f;
    vec3 t00 = texel(t, t->data, fp.i[0], fp.j[0]), t10 = texel(t, t->data, fp.i[1], fp.j[0]);
    vec3 t01 = texel(t, t->data, fp.i[0], fp.j[1]), t11 = texel(t, t->data, fp.i[1], fp.j[1]);
    *d_dudv = v3_scale(v3_add(v3_sub(v3_sub(t11, t10), t01), t00), fp.dx_du * fp.dy_dv);
    return f;
}

/* The weights of the partials on texels (i[a], j[b]), index a + 2 b. */
static void duv_weights(const footprint *fp, float wu[4], float wv[4])
{
    wu[0] = -(1.0f - fp->ay) * fp->dx_du;
    wu[1] = (1.0f - fp->ay) * fp->dx_du;
    wu[2] = -fp->ay * fp->dx_du;
    wu[3] = fp->ay * fp->dx_du;
    wv[0] = -(1.0f - fp->ax) * fp->dy_dv;
    wv[1] = -fp->ax * fp->dy_dv;
    wv[2] = (1.0f - fp->ax) * fp->dy_dv;
    wv[3] = fp->ax * fp->dy_dv;
}

void texture_eval_duv_data_tangent(const texture *t, vec2 uv, const float *data_dot, vec3 *du_dot, vec3 *dv_dot)
{
    footprint fp;
    *du_dot = *dv_dot = v3s(0.0f);
    if (!data_dot || !lookup_footprint(t, uv, &fp) || fp.nearest) return;
    float wu[4], wv[4];
    duv_weights(&fp, wu, wv);
    for (int b = 0; b < 2; b++)
        for (int a = 0; a < 2; a++) {
            vec3 d = texel(t, data_dot, fp.i[a], fp.j[b]);
            *du_dot = v3_add(*du_dot, v3_scale(d, wu[a + 2 * b]));
            *dv_dot = v3_add(*dv_dot, v3_scale(d, wv[a + 2 * b]));
        }
}

void d_texture_eval_duv_data(const texture *t, vec2 uv, vec3 a_du, vec3 a_dv, float *d_data)
{
    footprint fp;
    if (!d_data || !lookup_footprint(t, uv, &fp) || fp.nearest) return;
    float wu[4], wv[4];
    duv_weights(&fp, wu, wv);
    for (int b = 0; b < 2; b++)
        for (int a = 0; a < 2; a++) {
            accumulate(t, d_data, fp.i[a], fp.j[b], a_du, wu[a + 2 * b]);
            accumulate(t, d_data, fp.i[a], fp.j[b], a_dv, wv[a + 2 * b]);
        }
}
