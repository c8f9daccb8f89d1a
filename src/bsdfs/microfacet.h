/* Isotropic microfacet distributions (GGX / Trowbridge-Reitz and Beckmann):
 * normal distribution D, Smith masking G1 and G, and the sampling of
 * microfacet normals, either of D(m) cos(theta_m) or of the normals visible
 * from a direction (Heitz 2018 "Sampling the GGX distribution of visible
 * normals" for GGX; the slope-space CDF inversion of Jakob 2014 / Heitz &
 * d'Eon 2014 for Beckmann). Walter et al. 2007 for D and G1. All vectors are
 * in the local frame (z = macro normal), unit length. */
#ifndef PN_BSDFS_MICROFACET_H
#define PN_BSDFS_MICROFACET_H

#include "math/vec.h"
#include "scene/scene.h"

/* Smallest roughness used (as in Mitsuba): below it D overflows floats. */
#define PN_MIN_ALPHA 1e-4f

typedef struct microfacet {
    microfacet_kind kind;
    float alpha;
    bool sample_visible;
} microfacet;

static inline microfacet microfacet_make(microfacet_kind kind, float alpha, bool sample_visible)
{
    microfacet d;
    d.kind = kind;
    d.alpha = fmaxf(alpha, PN_MIN_ALPHA);
    if (!(d.alpha < 1e4f)) d.alpha = 1e4f; /* also catches NaN */
    d.sample_visible = sample_visible;
    return d;
}

/* Inverse error function, single precision (Giles 2010, "Approximating the
 * erfinv function"); x is clamped into the open interval (-1, 1) so the result
 * stays finite (|result| <= ~3.9). */
static inline float pn_erfinvf(float x)
{
    x = clampf(x, -0.99999994f, 0.99999994f);
    float w = -logf((1.0f - x) * (1.0f + x)), p;
    if (w < 5.0f) {
        w -= 2.5f;
        p = 2.81022636e-08f;
        p = 3.43273939e-07f + p * w;
        p = -3.5233877e-06f + p * w;
        p = -4.39150654e-06f + p * w;
        p = 0.00021858087f + p * w;
        p = -0.00125372503f + p * w;
        p = -0.00417768164f + p * w;
        p = 0.246640727f + p * w;
        p = 1.50140941f + p * w;
    } else {
        w = sqrtf(w) - 3.0f;
        p = -0.000200214257f;
        p = 0.000100950558f + p * w;
        p = 0.00134934322f + p * w;
        p = -0.00367342844f + p * w;
        p = 0.00573950773f + p * w;
        p = -0.0076224613f + p * w;
        p = 0.00943887047f + p * w;
        p = 1.00167406f + p * w;
        p = 2.83297682f + p * w;
    }
    return p * x;
}

/* D(m) and the terms its partials reuse: xy = m.x^2 + m.y^2 (sin^2),
 * z2 = m.z^2, a2 = alpha^2, and q = t = xy/a^2 + z^2 (GGX) or e =
 * xy/(z^2 a^2) (Beckmann). D is 0 below the macro surface and where it is
 * cut to zero. */
typedef struct microfacet_terms {
    float D, xy, z2, a2, q;
} microfacet_terms;

static inline microfacet_terms microfacet_D_terms(const microfacet *d, vec3 m)
{
    microfacet_terms k = {0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
    if (!(m.z > 0.0f)) return k;
    k.a2 = d->alpha * d->alpha;
    k.xy = m.x * m.x + m.y * m.y;
    k.z2 = m.z * m.z;
    float r = 0.0f;
    switch (d->kind) {
    case MICROFACET_GGX:
        /* D = 1 / (pi a^2 cos^4 (1 + tan^2/a^2)^2) = 1 / (pi a^2 (xy/a^2 + z^2)^2) */
        k.q = k.xy / k.a2 + k.z2;
        r = 1.0f / (PN_PI * k.a2 * k.q * k.q);
        break;
    case MICROFACET_BECKMANN: {
        /* D = exp(-tan^2/a^2) / (pi a^2 cos^4); past e = 80 the value is far
         * below the cut-off below, and z2 may have underflowed */
        float za = k.z2 * k.a2;
        k.q = za > 0.0f ? k.xy / za : 81.0f;
        if (k.q > 80.0f) return k;
        r = expf(-k.q) / (PN_PI * k.a2 * k.z2 * k.z2);
        break;
    }
    }
    /* Tiny values only cost denormal arithmetic downstream (Mitsuba does the same). */
    k.D = r * m.z > 1e-20f ? r : 0.0f;
    return k;
}

/* D(m), per unit solid angle of m; zero for m below the macro surface. */
static inline float microfacet_D(const microfacet *d, vec3 m) { return microfacet_D_terms(d, m).D; }

/* D(m) (returned) and its partials along the unit sphere: *d_z with
 * respect to cos(theta_m) = m.z (sin^2 = 1 - z^2 moving with it) and *d_alpha.
 *   GGX: D = 1 / (pi a^2 t^2), t = (1 - z^2)/a^2 + z^2:
 *        dD/dz = -2 D (dt/dz) / t, dt/dz = 2 z (1 - 1/a^2);
 *        dD/dalpha = D (2/alpha) (2 sin^2 / (a^2 t) - 1).
 *   Beckmann: D = exp(-e) / (pi a^2 z^4), e = (1 - z^2) / (z^2 a^2):
 *        dD/dz = D (2 / (z^3 a^2) - 4 / z); dD/dalpha = D (2/alpha) (e - 1).
 * Zero wherever the primal cuts D to zero. */
static inline float d_microfacet_D(const microfacet *d, vec3 m, float *d_z, float *d_alpha)
{
    microfacet_terms k = microfacet_D_terms(d, m);
    *d_z = *d_alpha = 0.0f;
    if (k.D == 0.0f) return 0.0f;
    float r = k.D, al = d->alpha;
    switch (d->kind) {
    case MICROFACET_GGX:
        *d_z = -4.0f * r * m.z * (1.0f - 1.0f / k.a2) / k.q;
        *d_alpha = r * (2.0f / al) * (2.0f * k.xy / (k.a2 * k.q) - 1.0f);
        break;
    case MICROFACET_BECKMANN:
        *d_z = r * (2.0f / (k.z2 * k.a2 * m.z) - 4.0f / m.z);
        *d_alpha = r * (2.0f / al) * (k.q - 1.0f);
        break;
    }
    return r;
}

/* Smith masking G1(v, m); zero when v sees the back of m or v lies on the
 * other side of the macro surface than m faces it from. Exact forms: GGX
 * 2 / (1 + sqrt(1 + a^2 tan^2)); Beckmann 1 / (1 + Lambda(a)) with
 * a = 1/(alpha tan) and Lambda = (exp(-a^2)/(a sqrt(pi)) - erfc(a)) / 2. */
static inline float microfacet_G1(const microfacet *d, vec3 v, vec3 m)
{
    if (v3_dot(v, m) * v.z <= 0.0f) return 0.0f;
    float xy = d->alpha * d->alpha * (v.x * v.x + v.y * v.y); /* alpha^2 sin^2 */
    if (xy == 0.0f) return 1.0f;
    float z2 = v.z * v.z;
    switch (d->kind) {
    case MICROFACET_GGX:
        return 2.0f / (1.0f + sqrtf(1.0f + xy / z2));
    case MICROFACET_BECKMANN: {
        float a = fabsf(v.z) / sqrtf(xy);
        if (a >= 4.5f) return 1.0f; /* Lambda < 1e-10 */
        float lambda = 0.5f * (expf(-a * a) / (a * 1.77245385f) - erfcf(a));
        return 1.0f / (1.0f + fmaxf(lambda, 0.0f));
    }
    }
    return 0.0f;
}

/* G1(v, m) (returned) and its partials with respect to v.z (sin^2 =
 * 1 - z^2 moving with it; m only enters through the side test) and alpha.
 *   GGX: G1 = 2 / (1 + r), r = sqrt(1 + s), s = alpha^2 (1 - z^2) / z^2:
 *        dG1/ds = -G1^2 / (4 r), ds/dz = -2 s / (z sin^2), ds/dalpha = 2 s / alpha,
 *        evaluated as (G1/z) (G1 s/r) / (2 sin^2), which stays finite at
 *        grazing z (G1 ~ z, s/r ~ 1/z).
 *   Beckmann: G1 = 1 / (1 + Lambda(a)), a = |z| / (alpha sqrt(1 - z^2)):
 *        dLambda/da = -exp(-a^2) / (2 sqrt(pi) a^2), dG1/dLambda = -G1^2,
 *        da/dz = a / (z sin^2), da/dalpha = -a / alpha; (G1/a)^2 stays
 *        finite as a -> 0.
 * Zero where the primal is constant (cut-offs, normal incidence). */
static inline float d_microfacet_G1(const microfacet *d, vec3 v, vec3 m, float *d_z, float *d_alpha)
{
    *d_z = *d_alpha = 0.0f;
    if (v3_dot(v, m) * v.z <= 0.0f) return 0.0f;
    float sin2 = v.x * v.x + v.y * v.y;
    float xy = d->alpha * d->alpha * sin2;
    if (xy == 0.0f) return 1.0f;
    float z2 = v.z * v.z;
    switch (d->kind) {
    case MICROFACET_GGX: {
        float s = xy / z2, r = sqrtf(1.0f + s);
        float g = 2.0f / (1.0f + r);
        if (!(g > 0.0f)) return g;
        float gsr = g * (s / r);
        *d_z = (g / v.z) * gsr / (2.0f * sin2);
        *d_alpha = -g * gsr / (2.0f * d->alpha);
        return g;
    }
    case MICROFACET_BECKMANN: {
        float a = fabsf(v.z) / sqrtf(xy);
        if (a >= 4.5f) return 1.0f;
        float ea = expf(-a * a);
        float lambda = 0.5f * (ea / (a * 1.77245385f) - erfcf(a));
        float g = 1.0f / (1.0f + fmaxf(lambda, 0.0f));
        if (!(lambda > 0.0f)) return g;
        float ga = g / a;
        float dg_da = ga * ga * ea / (2.0f * 1.77245385f); /* -G1^2 dLambda/da */
        *d_z = dg_da * (v.z > 0.0f ? 1.0f : -1.0f) / (sqrtf(xy) * sin2); /* a / z = sign / sqrt(xy) */
        *d_alpha = -dg_da * a / d->alpha;
        return g;
    }
    }
    return 0.0f;
}

/* G1(v, m) / |v.z| (returned) and its partials in v.z and alpha, for the
 * 1/|cos_i| of a microfacet BSDF: both factors blow up at grazing z while
 * their product does not, so it is differentiated as one function.
 *   GGX: G1/|z| = 2 / (|z| + q), q = sqrt(z^2 + alpha^2 sin^2):
 *        d/dz = -2 (sign z + z (1 - alpha^2) / q) / (|z| + q)^2,
 *        d/dalpha = -2 alpha sin^2 / (q (|z| + q)^2).
 *   Beckmann: G1/|z| = 1/N, N = |z| (1 + Lambda)
 *        = |z| + alpha sin exp(-a^2) / (2 sqrt(pi)) - |z| erfc(a) / 2
 *        (with alpha sin a = |z|), so
 *        dN/dz = sign z (1 - erfc(a)/2) - alpha z exp(-a^2) / (2 sqrt(pi) sin),
 *        dN/dalpha = sin exp(-a^2) / (2 sqrt(pi)), and d(1/N) = -dN / N^2.
 * Where the primal's G1 is 1 (cut-offs): 1/|z|, d/dz = -sign z / z^2. */
static inline float d_microfacet_G1_over_cos(const microfacet *d, vec3 v, vec3 m, float *d_z, float *d_alpha)
{
    *d_z = *d_alpha = 0.0f;
    if (v3_dot(v, m) * v.z <= 0.0f) return 0.0f;
    float az = fabsf(v.z), sgn = v.z > 0.0f ? 1.0f : -1.0f;
    float sin2 = v.x * v.x + v.y * v.y;
    float al = d->alpha;
    float xy = al * al * sin2;
    bool one = xy == 0.0f;
    float a = 0.0f, ea = 0.0f, lambda = 0.0f;
    if (!one && d->kind == MICROFACET_BECKMANN) {
        a = az / sqrtf(xy);
        if (a >= 4.5f) {
            one = true;
        } else {
            ea = expf(-a * a);
            lambda = 0.5f * (ea / (a * 1.77245385f) - erfcf(a));
            one = !(lambda > 0.0f);
        }
    }
    if (one) {
        *d_z = -sgn / (az * az);
        return 1.0f / az;
    }
    switch (d->kind) {
    case MICROFACET_GGX: {
        float q = sqrtf(v.z * v.z + xy), n = az + q;
        *d_z = -2.0f * (sgn + v.z * (1.0f - al * al) / q) / (n * n);
        *d_alpha = -2.0f * al * sin2 / (q * n * n);
        return 2.0f / n;
    }
    case MICROFACET_BECKMANN: {
        float sn = sqrtf(sin2);
        float N = az * (1.0f + lambda);
        float dN_dz = sgn * (1.0f - 0.5f * erfcf(a)) - al * v.z * ea / (2.0f * 1.77245385f * sn);
        float dN_da = sn * ea / (2.0f * 1.77245385f);
        *d_z = -dN_dz / (N * N);
        *d_alpha = -dN_da / (N * N);
        return 1.0f / N;
    }
    }
    return 0.0f;
}

/* Separable Smith shadowing-masking G(wi, wo, m) = G1(wi, m) G1(wo, m). */
static inline float microfacet_G(const microfacet *d, vec3 wi, vec3 wo, vec3 m)
{
    return microfacet_G1(d, wi, m) * microfacet_G1(d, wo, m);
}

/* The geometric part of a microfacet lobe, g = D(m) G1(wi) G1(wo) W / |cos_i|,
 * with W = 1/4 for reflection and |wi.m wo.m| / (wi.m + eta wo.m)^2 for
 * refraction (Walter et al. 2007, eqs. 20-21 times |cos_o|), and its partials
 * in the coordinates cos_i, cos_o, cos_io and alpha. The half vector is
 * h = wi + eta wo (eta = 1 for reflection), len = |h|, m = sigma h / len
 * with sigma = sign(h.z), so that
 *   |h|^2 = 1 + eta^2 + 2 eta cos_io,          cos_h = sigma (cos_i + eta cos_o) / len,
 *   wi.m = sigma (1 + eta cos_io) / len,       wo.m = sigma (cos_io + eta) / len,
 *   dcos_h/dcos_i = sigma / len, dcos_h/dcos_o = sigma eta / len,
 *   dcos_h/dcos_io = -cos_h eta / len^2,
 *   d(wi.m)/dcos_io = eta^2 wo.m / len^2,   d(wo.m)/dcos_io = wi.m / len^2,
 * and wi.m + eta wo.m = sigma len, so for refraction
 *   dW/dcos_io = (sign(wi.m wo.m) (eta^2 (wo.m)^2 + (wi.m)^2) / den^2 - 2 eta W) / den^2.
 * G1(wi) / |cos_i| is one factor (d_microfacet_G1_over_cos), finite at
 * grazing incidence. The G1 side tests are locally constant. dot_im_cos_io returns
 * d(wi.m)/dcos_io for the caller's Fresnel term. All zero where g is. */
typedef struct microfacet_lobe_d {
    float value;
    float cos_i, cos_o, cos_io, alpha;
    float dot_im_cos_io;
} microfacet_lobe_d;

static inline microfacet_lobe_d d_microfacet_lobe(const microfacet *d, vec3 wi, vec3 wo, vec3 m, float sigma,
                                                  float len, float eta, bool reflect)
{
    microfacet_lobe_d r;
    r.value = r.cos_i = r.cos_o = r.cos_io = r.alpha = r.dot_im_cos_io = 0.0f;
    float dD_dz, dD_da, dgi_dz, dgi_da, dGo_dz, dGo_da;
    float D = d_microfacet_D(d, m, &dD_dz, &dD_da);
    float gi = d_microfacet_G1_over_cos(d, wi, m, &dgi_dz, &dgi_da); /* G1(wi) / |cos_i| */
    float Go = d_microfacet_G1(d, wo, m, &dGo_dz, &dGo_da);
    float lsq = len * len;
    if (D == 0.0f || gi == 0.0f || Go == 0.0f || !(lsq > 0.0f)) return r;
    float im = v3_dot(wi, m), om = v3_dot(wo, m);
    float W = 0.25f, dW = 0.0f;
    if (!reflect) {
        float den = im + eta * om, den2 = den * den;
        if (!(den2 > 0.0f)) return r;
        float p = im * om;
        W = fabsf(p) / den2;
        float sgn = p > 0.0f ? 1.0f : (p < 0.0f ? -1.0f : 0.0f);
        dW = (sgn * (eta * eta * om * om + im * im) / den2 - 2.0f * eta * W) / den2;
    }
    r.value = D * gi * Go * W;
    float dz_di = sigma / len, dz_do = sigma * eta / len, dz_dio = -m.z * eta / lsq;
    r.cos_i = (dD_dz * dz_di * gi + D * dgi_dz) * Go * W;
    r.cos_o = (dD_dz * dz_do * Go + D * dGo_dz) * gi * W;
    r.cos_io = (dD_dz * dz_dio * W + D * dW) * gi * Go;
    r.alpha = (dD_da * gi * Go + D * (dgi_da * Go + gi * dGo_da)) * W;
    r.dot_im_cos_io = eta * eta * om / lsq;
    return r;
}

/* d(microfacet_make(kind, alpha, ...).alpha) / d alpha: the clamps are flat. */
static inline float microfacet_alpha_chain(float alpha)
{
    return (alpha >= PN_MIN_ALPHA && alpha < 1e4f) ? 1.0f : 0.0f;
}

/* Density of microfacet_sample producing m, per unit solid angle of m.
 * wi must lie in the upper hemisphere (callers flip it). Visible:
 * D(m) G1(wi, m) |wi.m| / cos(theta_i); otherwise D(m) cos(theta_m). */
static inline float microfacet_pdf(const microfacet *d, vec3 wi, vec3 m)
{
    float D = microfacet_D(d, m);
    if (D == 0.0f) return 0.0f;
    if (!d->sample_visible) return D * m.z;
    if (!(wi.z > 0.0f)) return 0.0f;
    return D * microfacet_G1(d, wi, m) * fabsf(v3_dot(wi, m)) / wi.z;
}

/* x slope of the visible Beckmann slopes for alpha = 1 and incidence at
 * tan(theta) = tan_t in the xz plane (Jakob 2014, "An improved visible normal
 * sampling routine for the Beckmann distribution"). The marginal density is
 * (1 - x tan_t) exp(-x^2) / sqrt(pi) for x < cot_t; in the variable
 * b = erf(x) its CDF is
 *   C(b) = (1 + b + tan_t/sqrt(pi) exp(-x^2)) / (1 + erf(cot_t) + tan_t/sqrt(pi) exp(-cot_t^2)),
 * increasing with dC/db = (1 - x tan_t) / norm. C(b) = u is solved by Newton
 * iteration kept inside a shrinking bisection bracket, so it always
 * converges. */
static inline float beckmann_visible_slope_x(float tan_t, float u)
{
    const float inv_sqrt_pi = 0.564189584f;
    if (tan_t < 1e-6f) return pn_erfinvf(2.0f * u - 1.0f); /* normal incidence: a Gaussian */
    float cot_t = 1.0f / tan_t;
    float maxval = erff(cot_t);
    float k = tan_t * inv_sqrt_pi;
    float norm = 1.0f + maxval + k * expf(-cot_t * cot_t);
    float target = u * norm;
    float lo = -1.0f, hi = maxval;
    /* start from the CDF without the tan term */
    float b = clampf(-1.0f + u * (1.0f + maxval), lo, hi);
    for (int i = 0; i < 32; ++i) {
        float x = pn_erfinvf(b);
        float g = 1.0f + b + k * expf(-x * x) - target;
        if (g < 0.0f) lo = b;
        else hi = b;
        float dg = 1.0f - x * tan_t;
        float bn = dg > 0.0f ? b - g / dg : 0.5f * (lo + hi);
        if (!(bn > lo && bn < hi)) bn = 0.5f * (lo + hi);
        float step = fabsf(bn - b);
        b = bn;
        if (step < 2e-7f || hi - lo < 2e-7f) break;
    }
    return pn_erfinvf(b);
}

/* Beckmann's visible normals in two halves, so that a caller sampling many
 * u for one wi (roughplastic's tables) solves for the x slope once per u.x:
 * the frame of wi stretched to alpha = 1 (its azimuth and tan theta), and
 * the normal from the slopes (sx, sy) in that frame. */
typedef struct beckmann_visible_frame {
    float cos_phi, sin_phi, tan_t;
} beckmann_visible_frame;

static inline beckmann_visible_frame beckmann_visible_frame_of(vec3 ws)
{
    float sin_t = sqrtf(ws.x * ws.x + ws.y * ws.y);
    beckmann_visible_frame f = {1.0f, 0.0f, 0.0f};
    if (sin_t > 0.0f) {
        f.cos_phi = ws.x / sin_t;
        f.sin_phi = ws.y / sin_t;
    }
    f.tan_t = fminf(ws.z > 0.0f ? sin_t / ws.z : 1e7f, 1e7f);
    return f;
}

/* The x slope for u.x (the 1e-6 clamp cuts ~1e-6 of the tails, which keeps
 * the slopes finite) and the y slope for u.y. */
static inline float beckmann_visible_sx(beckmann_visible_frame f, float ux)
{
    return beckmann_visible_slope_x(f.tan_t, clampf(ux, 1e-6f, 1.0f - 1e-6f));
}
static inline float beckmann_visible_sy(float uy) { return pn_erfinvf(2.0f * uy - 1.0f); }

/* Rotates the slopes back to wi's azimuth and unstretches them. */
static inline vec3 beckmann_visible_normal(float alpha, beckmann_visible_frame f, float sx, float sy)
{
    float px = alpha * (f.cos_phi * sx - f.sin_phi * sy);
    float py = alpha * (f.sin_phi * sx + f.cos_phi * sy);
    return v3_normalize(v3(-px, -py, 1.0f));
}

/* wi stretched to the alpha = 1 configuration of visible-normal sampling
 * (zero when wi lies in the surface). */
static inline vec3 microfacet_stretch(float alpha, vec3 wi)
{
    return v3_normalize(v3(alpha * wi.x, alpha * wi.y, fmaxf(wi.z, 0.0f)));
}

/* Samples a microfacet normal for wi (upper hemisphere) with u in [0,1)^2;
 * *pdf receives microfacet_pdf(d, wi, m) (zero for a failed sample). */
static inline vec3 microfacet_sample(const microfacet *d, vec3 wi, vec2 u, float *pdf)
{
    float a = d->alpha;
    vec3 m;
    if (!d->sample_visible) {
        float tan2 = 0.0f;
        switch (d->kind) {
        case MICROFACET_GGX:
            /* CDF of D cos in tan^2: (tan^2/a^2) / (1 + tan^2/a^2) */
            tan2 = a * a * u.x / fmaxf(1.0f - u.x, 1e-12f);
            break;
        case MICROFACET_BECKMANN:
            /* CDF 1 - exp(-tan^2/a^2) */
            tan2 = -a * a * logf(fmaxf(1.0f - u.x, 1e-12f));
            break;
        }
        float cos_t = 1.0f / sqrtf(1.0f + tan2);
        float sin_t = safe_sqrtf(1.0f - cos_t * cos_t);
        float phi = 2.0f * PN_PI * u.y;
        m = v3(sin_t * cosf(phi), sin_t * sinf(phi), cos_t);
    } else {
        vec3 ws = microfacet_stretch(a, wi);
        if (ws.z == 0.0f && ws.x == 0.0f && ws.y == 0.0f) {
            *pdf = 0.0f;
            return v3(0.0f, 0.0f, 1.0f);
        }
        switch (d->kind) {
        case MICROFACET_GGX: {
            /* Heitz 2018: uniform point on the projected hemisphere of ws */
            float len2 = ws.x * ws.x + ws.y * ws.y;
            vec3 t1 = len2 > 0.0f ? v3_scale(v3(-ws.y, ws.x, 0.0f), 1.0f / sqrtf(len2)) : v3(1.0f, 0.0f, 0.0f);
            vec3 t2 = v3_cross(ws, t1);
            float r = sqrtf(u.x), phi = 2.0f * PN_PI * u.y;
            float p1 = r * cosf(phi), p2 = r * sinf(phi);
            float s = 0.5f * (1.0f + ws.z);
            p2 = (1.0f - s) * safe_sqrtf(1.0f - p1 * p1) + s * p2;
            vec3 nh = v3_add(v3_add(v3_scale(t1, p1), v3_scale(t2, p2)),
                             v3_scale(ws, safe_sqrtf(1.0f - p1 * p1 - p2 * p2)));
            m = v3_normalize(v3(a * nh.x, a * nh.y, fmaxf(nh.z, 0.0f)));
            break;
        }
        case MICROFACET_BECKMANN: {
            beckmann_visible_frame f = beckmann_visible_frame_of(ws);
            m = beckmann_visible_normal(a, f, beckmann_visible_sx(f, u.x), beckmann_visible_sy(u.y));
            break;
        }
        }
    }
    *pdf = microfacet_pdf(d, wi, m);
    return m;
}

#endif
