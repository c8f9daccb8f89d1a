/* Environment map (Mitsuba 3 `envmap`): an infinitely distant emitter whose
 * radiance is a latitude-longitude image times `scale`, oriented by to_world.
 * Conventions follow Mitsuba 3's plugin (docs: mitsuba.readthedocs.io,
 * src/generated/plugins_emitters.html#environment-emitter-envmap; source:
 * mitsuba-renderer/mitsuba3 src/emitters/envmap.cpp): +y is up, and a local
 * direction v maps to
 *     u = atan2(v.x, -v.z) / (2 pi)   (wrapped to [0, 1)),
 *     v = acos(v.y) / pi               (0 at +y, the image's top row),
 * with v = to_local * d for the direction d of a ray escaping the scene (the
 * radiance arrives along -d). Texel values sit at u = (i + 0.5) / W and at
 * v = j / (H - 1): the top and bottom rows are the poles, and the lookup is
 * bilinear, periodic in u. Mitsuba ignores the bitmap's filter/wrap settings
 * here, so this lookup is our own rather than texture_eval.
 *
 * Importance sampling is piecewise constant over the W x (H - 1) bilinear
 * patches between texel centres (Mitsuba interpolates the density
 * bilinearly instead; both are unbiased): a patch's weight is the mean
 * luminance of its four corners times the mean of sin(theta) over its rows,
 * so no patch with light in it has zero weight, not even at the poles. */
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "emitters/kinds.h"

vec2 envmap_direction_to_uv(vec3 v)
{
    float u = atan2f(v.x, -v.z) * PN_INV_2PI;
    u -= floorf(u);
    if (u >= 1.0f) u = 0.0f; /* -tiny - floor(-tiny) rounds to 1 */
    return v2(u, safe_acosf(v.y) * PN_INV_PI);
}

vec3 envmap_uv_to_direction(vec2 uv)
{
    float theta = uv.y * PN_PI, phi = uv.x * (2.0f * PN_PI);
    float st = sinf(theta), ct = cosf(theta);
    return v3(sinf(phi) * st, ct, -cosf(phi) * st);
}

/* Row count of the texel grid in v (at least one patch for a one-row image). */
static uint32_t patch_rows(const texture *t) { return t->height > 1 ? t->height - 1 : 1; }

/* The four texels a lookup blends: columns x[0], x[1] with weight fx on
 * x[1], rows y[0], y[1] with weight fy on y[1]. */
typedef struct env_footprint {
    uint32_t x[2], y[2];
    float fx, fy;
} env_footprint;

static env_footprint lookup_footprint(const texture *t, vec2 uv)
{
    env_footprint fp;
    uint32_t w = t->width, h = t->height;
    /* u: texel i centred at (i + 0.5) / W, periodic */
    float x = uv.x * (float)w - 0.5f;
    x -= floorf(x / (float)w) * (float)w;
    uint32_t x0 = (uint32_t)x;
    if (x0 >= w) x0 = w - 1;
    fp.fx = clampf(x - (float)x0, 0.0f, 1.0f);
    fp.x[0] = x0;
    fp.x[1] = x0 + 1 == w ? 0 : x0 + 1;
    /* v: row j at j / (H - 1), clamped (Mitsuba wraps v = 1 to the top row,
     * a measure-zero quirk not copied) */
    float y = clampf(uv.y, 0.0f, 1.0f) * (float)(h - 1);
    uint32_t y0 = (uint32_t)y;
    if (y0 + 1 >= h) y0 = h > 1 ? h - 2 : 0;
    fp.y[0] = y0;
    fp.y[1] = h > 1 ? y0 + 1 : 0;
    fp.fy = clampf(y - (float)y0, 0.0f, 1.0f);
    return fp;
}

/* Texel (x, y) of an RGB array with t's layout (the image or a tangent of it). */
static vec3 texel_of(const texture *t, const float *data, uint32_t x, uint32_t y)
{
    const float *p = data + 3 * ((size_t)y * t->width + x);
    return v3(p[0], p[1], p[2]);
}

static vec3 texel(const texture *t, uint32_t x, uint32_t y) { return texel_of(t, t->data, x, y); }

static vec3 blend(const texture *t, const float *data, const env_footprint *fp)
{
    vec3 a = v3_lerp(texel_of(t, data, fp->x[0], fp->y[0]), texel_of(t, data, fp->x[1], fp->y[0]), fp->fx);
    vec3 b = v3_lerp(texel_of(t, data, fp->x[0], fp->y[1]), texel_of(t, data, fp->x[1], fp->y[1]), fp->fx);
    return v3_lerp(a, b, fp->fy);
}

vec3 envmap_lookup(const texture *t, vec2 uv)
{
    env_footprint fp = lookup_footprint(t, uv);
    return blend(t, t->data, &fp);
}

static const texture *env_texture(const scene *s, const emitter *e)
{
    if (e->tex < 0 || (uint32_t)e->tex >= s->texture_count) return NULL;
    const texture *t = &s->textures[e->tex];
    if (!t->data || t->width == 0 || t->height == 0) return NULL;
    return t;
}

bool envmap_commit(scene *s, emitter *e)
{
    distrib2d_free(&e->env_distrib);
    memset(&e->env_distrib, 0, sizeof e->env_distrib);
    mat4 inv;
    if (mat4_inverse(e->to_world, &inv)) e->to_local = inv;
    const texture *t = env_texture(s, e);
    if (!t || !(e->scale > 0.0f)) return true;
    uint32_t w = t->width, h = t->height, rows = patch_rows(t);
    float *wts = mem_malloc(sizeof(float) * (size_t)w * rows);
    if (!wts) return false;
    double dtheta = (double)PN_PI / (double)rows;
    for (uint32_t j = 0; j < rows; ++j) {
        /* mean of sin(theta) over [theta0, theta1] = (cos theta0 - cos theta1) / dtheta */
        double mean_sin = (cos(dtheta * j) - cos(dtheta * (j + 1))) / dtheta;
        uint32_t j1 = h > 1 ? j + 1 : j;
        for (uint32_t i = 0; i < w; ++i) {
            uint32_t i1 = i + 1 == w ? 0 : i + 1;
            double lum = (double)v3_luminance(texel(t, i, j)) + (double)v3_luminance(texel(t, i1, j)) +
                         (double)v3_luminance(texel(t, i, j1)) + (double)v3_luminance(texel(t, i1, j1));
            wts[(size_t)j * w + i] = (float)(0.25 * lum * mean_sin);
        }
    }
    /* a black map has nothing to sample (its samples fail); otherwise the
     * distribution fails to build only when memory runs out */
    bool any = false;
    for (size_t i = 0; i < (size_t)w * rows && !any; ++i) any = isfinite(wts[i]) && wts[i] > 0.0f;
    bool ok = !any || distrib2d_init(&e->env_distrib, wts, w, rows);
    mem_free(wts);
    if (!any || !ok) memset(&e->env_distrib, 0, sizeof e->env_distrib);
    return ok;
}

bool envmap_sample_direction(const scene *s, const emitter *e, vec3 ref, vec2 u, emitter_sample *out)
{
    const texture *t = env_texture(s, e);
    if (!t || !e->env_distrib.rows) return false;
    float x, y;
    float pdf_uv = distrib2d_sample(&e->env_distrib, u.x, u.y, &x, &y);
    /* patch i starts at texel centre i, i.e. at u = (i + 0.5) / W */
    float uu = x + 0.5f / (float)t->width;
    if (uu >= 1.0f) uu -= 1.0f;
    vec2 uv = v2(uu, y);
    float sin_theta = sinf(y * PN_PI);
    if (!(pdf_uv > 0.0f) || !(sin_theta > 0.0f)) return false;
    /* d(uv) -> dw: dw = 2 pi^2 sin(theta) du dv */
    float pdf = pdf_uv / (2.0f * PN_PI * PN_PI * sin_theta);
    vec3 wi = v3_normalize(mat4_vector(e->to_world, envmap_uv_to_direction(uv)));
    out->wi = wi;
    out->dist = INFINITY;
    out->p = ref;
    out->n = v3_neg(wi);
    out->pdf = pdf;
    out->delta = false;
    out->weight = v3_scale(envmap_lookup(t, uv), e->scale / pdf);
    out->prim = 0;
    out->bary = out->uv = v2(0.0f, 0.0f);
    return true;
}

float envmap_pdf(const scene *s, const emitter *e, vec3 d)
{
    const texture *t = env_texture(s, e);
    if (!t || !e->env_distrib.rows) return 0.0f;
    vec3 v = v3_normalize(mat4_vector(e->to_local, d));
    vec2 uv = envmap_direction_to_uv(v);
    float sin_theta = sqrtf(v.x * v.x + v.z * v.z);
    if (!(sin_theta > 0.0f)) return 0.0f;
    float x = uv.x - 0.5f / (float)t->width;
    if (x < 0.0f) x += 1.0f;
    return distrib2d_pdf(&e->env_distrib, x, uv.y) / (2.0f * PN_PI * PN_PI * sin_theta);
}

vec3 envmap_eval(const scene *s, const emitter *e, vec3 d)
{
    const texture *t = env_texture(s, e);
    if (!t) return v3s(0.0f);
    vec3 v = v3_normalize(mat4_vector(e->to_local, d));
    return v3_scale(envmap_lookup(t, envmap_direction_to_uv(v)), e->scale);
}

/* ---- derivatives ---------------------------------------------------------- */
/* L(d) = scale * sum_ab wx_a wy_b T[x_a, y_b], wx = (1 - fx, fx),
 * wy = (1 - fy, fy), with the footprint fixed by d alone: L is linear in the
 * texel data T. Its tangent is the same lookup of the tangent data, and its
 * adjoint adds scale * wx_a wy_b * adjoint to each of the four texels (a
 * texel met twice, as in a one-column or one-row image, gets both). */
vec3 envmap_eval_data_tangent(const scene *s, const emitter *e, vec3 d, const float *data_dot)
{
    const texture *t = env_texture(s, e);
    if (!t || !data_dot) return v3s(0.0f);
    vec3 v = v3_normalize(mat4_vector(e->to_local, d));
    env_footprint fp = lookup_footprint(t, envmap_direction_to_uv(v));
    return v3_scale(blend(t, data_dot, &fp), e->scale);
}

static void accumulate(const texture *t, float *d_data, uint32_t x, uint32_t y, vec3 a, float weight)
{
    float *p = d_data + 3 * ((size_t)y * t->width + x);
    p[0] += a.x * weight;
    p[1] += a.y * weight;
    p[2] += a.z * weight;
}

void d_envmap_eval_data(const scene *s, const emitter *e, vec3 d, vec3 adjoint, float *d_data)
{
    const texture *t = env_texture(s, e);
    if (!t || !d_data) return;
    vec3 v = v3_normalize(mat4_vector(e->to_local, d));
    env_footprint fp = lookup_footprint(t, envmap_direction_to_uv(v));
    vec3 a = v3_scale(adjoint, e->scale);
    float wx[2] = {1.0f - fp.fx, fp.fx}, wy[2] = {1.0f - fp.fy, fp.fy};
    for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i) accumulate(t, d_data, fp.x[i], fp.y[j], a, wx[i] * wy[j]);
}

/* Direction derivatives (behind delta lobes the escaping direction moves).
 * With v = to_local d (unit), u = atan2(v.x, -v.z) / (2 pi) and
 * w = acos(v.y) / pi:
 *   du/dv = (-v.z, 0, v.x) / (2 pi (v.x^2 + v.z^2)),
 *   dw/dv = (0, -1 / (pi sqrt(1 - v.y^2)), 0),
 * and the bilinear lookup's partials are W * (difference across columns)
 * and (H - 1) * (difference across rows), each blended by the other
 * weight. Zero at the poles, where u is undefined. */
static bool env_partials(const scene *s, const emitter *e, vec3 d, vec3 *dL_du, vec3 *dL_dw, vec3 *du_dd, vec3 *dw_dd)
{
    const texture *t = env_texture(s, e);
    if (!t) return false;
    vec3 v = v3_normalize(mat4_vector(e->to_local, d));
    float r2 = v.x * v.x + v.z * v.z;
    if (!(r2 > 1e-12f)) return false;
    env_footprint fp = lookup_footprint(t, envmap_direction_to_uv(v));
    vec3 t00 = texel(t, fp.x[0], fp.y[0]), t10 = texel(t, fp.x[1], fp.y[0]);
    vec3 t01 = texel(t, fp.x[0], fp.y[1]), t11 = texel(t, fp.x[1], fp.y[1]);
    *dL_du = v3_scale(v3_add(v3_scale(v3_sub(t10, t00), 1.0f - fp.fy), v3_scale(v3_sub(t11, t01), fp.fy)),
                      (float)t->width * e->scale);
    *dL_dw = t->height > 1 ? v3_scale(v3_add(v3_scale(v3_sub(t01, t00), 1.0f - fp.fx), v3_scale(v3_sub(t11, t10), fp.fx)),
                                      (float)(t->height - 1) * e->scale)
                           : v3s(0.0f);
    /* chain through v = to_local d (d unit, so its normalisation is dropped) */
    vec3 du_dv = v3_scale(v3(-v.z, 0.0f, v.x), PN_INV_2PI / r2);
    vec3 dw_dv = v3(0.0f, -PN_INV_PI / sqrtf(r2), 0.0f);
    *du_dd = mat4_normal_inv(e->to_local, du_dv); /* transpose of to_local applied */
    *dw_dd = mat4_normal_inv(e->to_local, dw_dv);
    return true;
}

vec3 envmap_eval_dir_tangent(const scene *s, const emitter *e, vec3 d, vec3 d_dot)
{
    vec3 a, b, du, dw;
    if (!env_partials(s, e, d, &a, &b, &du, &dw)) return v3s(0.0f);
    return v3_add(v3_scale(a, v3_dot(du, d_dot)), v3_scale(b, v3_dot(dw, d_dot)));
}

vec3 d_envmap_eval_dir(const scene *s, const emitter *e, vec3 d, vec3 adjoint)
{
    vec3 a, b, du, dw;
    if (!env_partials(s, e, d, &a, &b, &du, &dw)) return v3s(0.0f);
    return v3_add(v3_scale(du, v3_dot(adjoint, a)), v3_scale(dw, v3_dot(adjoint, b)));
}
