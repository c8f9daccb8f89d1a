/* Anisotropic microfacet distributions (GGX and Beckmann with roughness
 * alpha_u along the frame's x axis and alpha_v along y, as Mitsuba 3's
 * MicrofacetDistribution): D, Smith G1, and the sampling of normals (all of
 * D cos, or of those visible from wi by stretching wi to the unit-roughness
 * configuration, sampling as the isotropic case does, and unstretching).
 * With alpha_u = alpha_v every function equals its microfacet.h
 * counterpart. The derivatives of a lobe in the coordinates of bsdf_eval_d
 * are carried by the dual numbers below. */
#ifndef PN_BSDFS_MICROFACET_ANISO_H
#define PN_BSDFS_MICROFACET_ANISO_H

#include "bsdfs/microfacet.h"

typedef struct microfacet_aniso {
    microfacet_kind kind;
    float au, av;
    bool sample_visible;
} microfacet_aniso;

static inline float aniso_alpha_clamp(float a)
{
    a = fmaxf(a, PN_MIN_ALPHA);
    return a < 1e4f ? a : 1e4f; /* also catches NaN */
}

static inline microfacet_aniso microfacet_aniso_make(microfacet_kind kind, float au, float av, bool sample_visible)
{
    microfacet_aniso d;
    d.kind = kind;
    d.au = aniso_alpha_clamp(au);
    d.av = aniso_alpha_clamp(av);
    d.sample_visible = sample_visible;
    return d;
}

/* D(m): GGX 1 / (pi au av (x^2/au^2 + y^2/av^2 + z^2)^2), Beckmann
 * exp(-(x^2/au^2 + y^2/av^2) / z^2) / (pi au av z^4); zero below the macro
 * surface and where D cos is below 1e-20, as in Mitsuba. */
static inline float microfacet_aniso_D(const microfacet_aniso *d, vec3 m)
{
    if (!(m.z > 0.0f)) return 0.0f;
    float e = m.x * m.x / (d->au * d->au) + m.y * m.y / (d->av * d->av), z2 = m.z * m.z, r = 0.0f;
    switch (d->kind) {
    case MICROFACET_GGX: {
        float q = e + z2;
        r = 1.0f / (PN_PI * d->au * d->av * q * q);
        break;
    }
    case MICROFACET_BECKMANN: {
        float q = z2 > 0.0f ? e / z2 : 81.0f;
        if (q > 80.0f) return 0.0f;
        r = expf(-q) / (PN_PI * d->au * d->av * z2 * z2);
        break;
    }
    }
    return r * m.z > 1e-20f ? r : 0.0f;
}

/* Smith G1(v, m) with the projected roughness: alpha^2 sin^2 of the
 * isotropic forms becomes au^2 v.x^2 + av^2 v.y^2. */
static inline float microfacet_aniso_G1(const microfacet_aniso *d, vec3 v, vec3 m)
{
    if (v3_dot(v, m) * v.z <= 0.0f) return 0.0f;
    float xy = d->au * d->au * v.x * v.x + d->av * d->av * v.y * v.y;
    if (xy == 0.0f) return 1.0f;
    float z2 = v.z * v.z;
    switch (d->kind) {
    case MICROFACET_GGX: return 2.0f / (1.0f + sqrtf(1.0f + xy / z2));
    case MICROFACET_BECKMANN: {
        float a = fabsf(v.z) / sqrtf(xy);
        if (a >= 4.5f) return 1.0f;
        float lambda = 0.5f * (expf(-a * a) / (a * 1.77245385f) - erfcf(a));
        return 1.0f / (1.0f + fmaxf(lambda, 0.0f));
    }
    }
    return 0.0f;
}

/* Density of microfacet_aniso_sample producing m (per solid angle of m);
 * wi in the upper hemisphere. */
static inline float microfacet_aniso_pdf(const microfacet_aniso *d, vec3 wi, vec3 m)
{
    float D = microfacet_aniso_D(d, m);
    if (D == 0.0f) return 0.0f;
    if (!d->sample_visible) return D * m.z;
    if (!(wi.z > 0.0f)) return 0.0f;
    return D * microfacet_aniso_G1(d, wi, m) * fabsf(v3_dot(wi, m)) / wi.z;
}

/* Samples a normal for wi (upper hemisphere); *pdf gets microfacet_aniso_pdf. */
static inline vec3 microfacet_aniso_sample(const microfacet_aniso *d, vec3 wi, vec2 u, float *pdf)
{
    vec3 m;
    if (!d->sample_visible) {
        /* the azimuth's CDF of D cos: tan(phi) = (av/au) tan(2 pi u.y), on the branch of 2 pi u.y; then
         * the isotropic inversion in tan^2 theta with alpha^2 = 1 / (cos^2/au^2 + sin^2/av^2) */
        float phi = atanf(d->av / d->au * tanf(PN_PI + 2.0f * PN_PI * u.y)) + PN_PI * floorf(2.0f * u.y + 0.5f);
        float cp = cosf(phi), sp = sinf(phi);
        float a2 = 1.0f / (cp * cp / (d->au * d->au) + sp * sp / (d->av * d->av));
        float tan2 = 0.0f;
        switch (d->kind) {
        case MICROFACET_GGX: tan2 = a2 * u.x / fmaxf(1.0f - u.x, 1e-12f); break;
        case MICROFACET_BECKMANN: tan2 = -a2 * logf(fmaxf(1.0f - u.x, 1e-12f)); break;
        }
        float cos_t = 1.0f / sqrtf(1.0f + tan2), sin_t = safe_sqrtf(1.0f - cos_t * cos_t);
        m = v3(sin_t * cp, sin_t * sp, cos_t);
    } else {
        vec3 ws = v3_normalize(v3(d->au * wi.x, d->av * wi.y, fmaxf(wi.z, 0.0f)));
        if (ws.z == 0.0f && ws.x == 0.0f && ws.y == 0.0f) {
            *pdf = 0.0f;
            return v3(0.0f, 0.0f, 1.0f);
        }
        /* the unit-roughness normal visible from ws */
        microfacet unit = microfacet_make(d->kind, 1.0f, true);
        float unused;
        vec3 nh = microfacet_sample(&unit, ws, u, &unused);
        m = v3_normalize(v3(d->au * nh.x, d->av * nh.y, fmaxf(nh.z, 0.0f)));
    }
    *pdf = microfacet_aniso_pdf(d, wi, m);
    return m;
}

/* ---- dual numbers for the lobe's partials ------------------------------
 * A value with its partials in the coordinates of an anisotropic lobe:
 * cos_i, cos_o, cos_io, tan_i, tan_o, alpha_u, alpha_v. */
enum { DUAL_CI, DUAL_CO, DUAL_CIO, DUAL_TI, DUAL_TO, DUAL_AU, DUAL_AV, DUAL_N };
typedef struct dual {
    float v, d[DUAL_N];
} dual;

static inline dual dual_const(float v)
{
    dual r;
    r.v = v;
    for (int i = 0; i < DUAL_N; ++i) r.d[i] = 0.0f;
    return r;
}
static inline dual dual_var(float v, int i)
{
    dual r = dual_const(v);
    r.d[i] = 1.0f;
    return r;
}
static inline dual dual_add(dual a, dual b)
{
    a.v += b.v;
    for (int i = 0; i < DUAL_N; ++i) a.d[i] += b.d[i];
    return a;
}
static inline dual dual_sub(dual a, dual b)
{
    a.v -= b.v;
    for (int i = 0; i < DUAL_N; ++i) a.d[i] -= b.d[i];
    return a;
}
static inline dual dual_scale(dual a, float s)
{
    a.v *= s;
    for (int i = 0; i < DUAL_N; ++i) a.d[i] *= s;
    return a;
}
static inline dual dual_mul(dual a, dual b)
{
    dual r;
    r.v = a.v * b.v;
    for (int i = 0; i < DUAL_N; ++i) r.d[i] = a.d[i] * b.v + a.v * b.d[i];
    return r;
}
static inline dual dual_div(dual a, dual b)
{
    dual r;
    r.v = a.v / b.v;
    for (int i = 0; i < DUAL_N; ++i) r.d[i] = (a.d[i] - r.v * b.d[i]) / b.v;
    return r;
}
/* f(a) with f(a.v) = fv and f'(a.v) = df */
static inline dual dual_apply(dual a, float fv, float df)
{
    dual r;
    r.v = fv;
    for (int i = 0; i < DUAL_N; ++i) r.d[i] = df * a.d[i];
    return r;
}
static inline dual dual_sqrt(dual a)
{
    float s = sqrtf(a.v);
    return dual_apply(a, s, s > 0.0f ? 0.5f / s : 0.0f);
}
static inline dual dual_exp(dual a)
{
    float e = expf(a.v);
    return dual_apply(a, e, e);
}

/* D of the normal m = (wi + wo)/|wi + wo| given through its coordinates
 * mx = (tan_i + tan_o)/len, mz = (cos_i + cos_o)/len, my^2 = 1 - mx^2 - mz^2,
 * len = sqrt(2 + 2 cos_io), au and av (duals); value 0 where the primal cuts D.
 * my2 is the primal's m.y^2: 1 - mx^2 - mz^2 loses its digits to
 * cancellation when m.y is small, which the division by av^2 and z^2
 * amplifies, so only its partials are taken from that form. */
static inline dual aniso_D_dual(microfacet_kind kind, dual mx, dual mz, dual au, dual av, float my2)
{
    if (!(mz.v > 0.0f)) return dual_const(0.0f);
    dual x2 = dual_mul(mx, mx), z2 = dual_mul(mz, mz);
    dual y2 = dual_sub(dual_sub(dual_const(1.0f), x2), z2);
    y2.v = my2;
    dual e = dual_add(dual_div(x2, dual_mul(au, au)), dual_div(y2, dual_mul(av, av)));
    dual norm = dual_scale(dual_mul(au, av), PN_PI), D;
    switch (kind) {
    case MICROFACET_GGX: {
        dual q = dual_add(e, z2);
        D = dual_div(dual_const(1.0f), dual_mul(norm, dual_mul(q, q)));
        break;
    }
    case MICROFACET_BECKMANN:
    default: {
        if (!(z2.v > 0.0f)) return dual_const(0.0f);
        dual q = dual_div(e, z2);
        if (q.v > 80.0f) return dual_const(0.0f);
        D = dual_div(dual_exp(dual_scale(q, -1.0f)), dual_mul(norm, dual_mul(z2, z2)));
        break;
    }
    }
    return D.v * mz.v > 1e-20f ? D : dual_const(0.0f);
}

/* Smith G1 of a direction with z = c > 0 and x = t (y^2 = 1 - t^2 - c^2,
 * valued at the primal's y2 as in aniso_D_dual), divided by c when
 * over_cos (the 1/cos_i of the lobe); the side test wi.m > 0 always holds
 * for reflection. */
static inline dual aniso_G1_dual(microfacet_kind kind, dual c, dual t, dual au, dual av, float y2v, bool over_cos)
{
    dual t2 = dual_mul(t, t), c2 = dual_mul(c, c);
    dual y2 = dual_sub(dual_sub(dual_const(1.0f), t2), c2);
    y2.v = y2v;
    dual xy = dual_add(dual_mul(dual_mul(au, au), t2), dual_mul(dual_mul(av, av), y2));
    dual one = over_cos ? dual_div(dual_const(1.0f), c) : dual_const(1.0f);
    if (!(xy.v > 0.0f)) return one;
    switch (kind) {
    case MICROFACET_GGX: {
        /* G1 / c = 2 / (c + sqrt(c^2 + xy)), G1 = 2 c / (c + sqrt(c^2 + xy)) */
        dual den = dual_add(c, dual_sqrt(dual_add(c2, xy)));
        return dual_div(over_cos ? dual_const(2.0f) : dual_scale(c, 2.0f), den);
    }
    case MICROFACET_BECKMANN:
    default: {
        dual a = dual_div(c, dual_sqrt(xy));
        if (a.v >= 4.5f) return one;
        float ea = expf(-a.v * a.v);
        /* Lambda(a) = (exp(-a^2) / (a sqrt(pi)) - erfc(a)) / 2, Lambda' = -exp(-a^2) / (2 sqrt(pi) a^2) */
        float lam = 0.5f * (ea / (a.v * 1.77245385f) - erfcf(a.v));
        if (!(lam > 0.0f)) return one;
        dual L = dual_apply(a, lam, -ea / (2.0f * 1.77245385f * a.v * a.v));
        dual den = dual_add(dual_const(1.0f), L);
        if (over_cos) den = dual_mul(den, c);
        return dual_div(dual_const(1.0f), den);
    }
    }
}

#endif
