/* Fresnel reflectance of dielectric and conductor interfaces (unpolarised
 * light), and the diffuse Fresnel reflectance used by the plastic model.
 * Formulas: Born & Wolf, "Principles of Optics", ch. 1.5 and 14.2; the
 * conductor form is the usual real-arithmetic expansion of the complex one. */
#ifndef PN_BSDFS_FRESNEL_H
#define PN_BSDFS_FRESNEL_H

#include "math/vec.h"

typedef struct fresnel_dielectric_result {
    float F;      /* reflectance */
    float cos_t;  /* cosine of the refracted direction, sign opposite to cos_i */
    float eta_it; /* relative IOR crossed: eta when arriving from outside, 1/eta from inside */
    float eta_ti; /* 1 / eta_it */
} fresnel_dielectric_result;

/* cos_i is measured against the normal on the outside of the interface, so a
 * negative cos_i means the ray arrives from inside; eta = int_ior / ext_ior.
 * Total internal reflection gives F = 1 and cos_t = 0. */
static inline fresnel_dielectric_result fresnel_dielectric(float cos_i, float eta)
{
    fresnel_dielectric_result r;
    bool outside = cos_i >= 0.0f;
    float inv_eta = eta > 0.0f ? 1.0f / eta : 1.0f;
    r.eta_it = outside ? eta : inv_eta;
    r.eta_ti = outside ? inv_eta : eta;
    float ci = fminf(fabsf(cos_i), 1.0f);
    /* Snell: sin_t = sin_i * eta_ti */
    float cos_t2 = 1.0f - (1.0f - ci * ci) * r.eta_ti * r.eta_ti;
    float ct = safe_sqrtf(cos_t2);
    if (eta == 1.0f || !(eta > 0.0f)) {
        r.F = 0.0f; /* index matched: nothing reflects */
    } else if (ci == 0.0f || cos_t2 <= 0.0f) {
        r.F = 1.0f; /* grazing or total internal reflection */
    } else {
        /* r_s = (cos_i - eta cos_t)/(cos_i + eta cos_t), r_p = (cos_t - eta cos_i)/(cos_t + eta cos_i) */
        float rs = (ci - r.eta_it * ct) / (ci + r.eta_it * ct);
        float rp = (ct - r.eta_it * ci) / (ct + r.eta_it * ci);
        r.F = 0.5f * (rs * rs + rp * rp);
    }
    r.cos_t = outside ? -ct : ct;
    return r;
}

/* fresnel_dielectric's F (returned) and dF/dcos_i. With ci = |cos_i|,
 * n = eta_it and cos_t = sqrt(1 - (1 - ci^2) / n^2):
 *   dcos_t/dci = ci / (n^2 cos_t),
 *   drs/dci = 2n (cos_t - ci dcos_t) / (ci + n cos_t)^2,
 *   drp/dci = 2n (ci dcos_t - cos_t) / (cos_t + n ci)^2,
 *   dF/dci = rs drs + rp drp,
 * and the side flips the sign, as F depends on |cos_i|. Zero where F is
 * constant (index matched, grazing, total internal reflection) and where
 * the primal clamps |cos_i| to 1. */
static inline float d_fresnel_dielectric(float cos_i, float eta, float *d_cos)
{
    bool outside = cos_i >= 0.0f;
    float inv_eta = eta > 0.0f ? 1.0f / eta : 1.0f;
    float eta_it = outside ? eta : inv_eta, eta_ti = outside ? inv_eta : eta;
    float ci = fminf(fabsf(cos_i), 1.0f);
    float cos_t2 = 1.0f - (1.0f - ci * ci) * eta_ti * eta_ti;
    float ct = safe_sqrtf(cos_t2);
    *d_cos = 0.0f;
    if (eta == 1.0f || !(eta > 0.0f)) return 0.0f;
    if (ci == 0.0f || cos_t2 <= 0.0f) return 1.0f;
    float den_s = ci + eta_it * ct, den_p = ct + eta_it * ci;
    float rs = (ci - eta_it * ct) / den_s;
    float rp = (ct - eta_it * ci) / den_p;
    if (fabsf(cos_i) < 1.0f && ct > 0.0f) {
        float dct = ci * eta_ti * eta_ti / ct;
        float drs = 2.0f * eta_it * (ct - ci * dct) / (den_s * den_s);
        float drp = 2.0f * eta_it * (ci * dct - ct) / (den_p * den_p);
        float dF = rs * drs + rp * drp;
        *d_cos = outside ? dF : -dF;
    }
    return 0.5f * (rs * rs + rp * rp);
}

/* Reflectance of a conductor with complex IOR eta + i k (relative to the
 * outside medium) at incidence cosine cos_i (clamped to [0, 1]). */
/* The intermediate terms of fresnel_conductor's expansion, shared with its
 * derivative. With n^2 - sin^2 = a^2 - b^2 + 2iab (a, b real): */
typedef struct conductor_terms {
    float c, c2, s2, t1, a2pb2, a, t2, t3, den_s, rs, t4, t5, den_p;
} conductor_terms;

static inline conductor_terms conductor_expand(float cos_i, float eta, float k)
{
    conductor_terms q;
    q.c = clampf(cos_i, 0.0f, 1.0f);
    q.c2 = q.c * q.c;
    q.s2 = 1.0f - q.c2;
    float s4 = q.s2 * q.s2;
    q.t1 = eta * eta - k * k - q.s2;
    q.a2pb2 = safe_sqrtf(q.t1 * q.t1 + 4.0f * eta * eta * k * k); /* a^2 + b^2 */
    q.a = safe_sqrtf(0.5f * (q.a2pb2 + q.t1));
    q.t2 = q.a2pb2 + q.c2;
    q.t3 = 2.0f * q.a * q.c;
    q.den_s = q.t2 + q.t3;
    q.rs = q.den_s > 0.0f ? (q.t2 - q.t3) / q.den_s : 1.0f;
    q.t4 = q.a2pb2 * q.c2 + s4;
    q.t5 = q.t3 * q.s2;
    q.den_p = q.t4 + q.t5;
    return q;
}

static inline float fresnel_conductor(float cos_i, float eta, float k)
{
    conductor_terms q = conductor_expand(cos_i, eta, k);
    float rp = q.den_p > 0.0f ? q.rs * (q.t4 - q.t5) / q.den_p : q.rs;
    return 0.5f * (q.rs + rp);
}

/* Partial derivatives of fresnel_conductor (returned) with respect to
 * cos_i, eta and k, by forward differentiation of the same expansion (each
 * intermediate carries its three partials, in that order):
 *   t1' = 2 eta eta' - 2 k k' - s2',  A = a^2 + b^2, A' = (t1 t1' + 4 eta k (eta k)') / A,
 *   a' = (A' + t1') / (4 a),  rs = (t2 - t3)/(t2 + t3) -> rs' = 2 (t2' t3 - t2 t3') / (t2 + t3)^2,
 * and the same quotient rule for rp / rs = (t4 - t5)/(t4 + t5). Zero in cos_i
 * outside [0, 1], where the primal clamps. */
static inline float d_fresnel_conductor(float cos_i, float eta, float k, float *d_cos, float *d_eta, float *d_k)
{
    conductor_terms e = conductor_expand(cos_i, eta, k);
    float c = e.c, c2 = e.c2, s2 = e.s2, t1 = e.t1, a2pb2 = e.a2pb2, a = e.a, t2 = e.t2, t3 = e.t3;
    float den_s = e.den_s, rs = e.rs, t4 = e.t4, t5 = e.t5, den_p = e.den_p;
    float q = den_p > 0.0f ? (t4 - t5) / den_p : 1.0f;
    float rp = rs * q;
    /* tangents: index 0 = cos_i, 1 = eta, 2 = k */
    float dc[3] = { (cos_i >= 0.0f && cos_i <= 1.0f) ? 1.0f : 0.0f, 0.0f, 0.0f };
    float de[3] = { 0.0f, 1.0f, 0.0f }, dk[3] = { 0.0f, 0.0f, 1.0f };
    float out[3];
    for (int j = 0; j < 3; ++j) {
        float dc2 = 2.0f * c * dc[j], ds2 = -dc2, ds4 = 2.0f * s2 * ds2;
        float dt1 = 2.0f * eta * de[j] - 2.0f * k * dk[j] - ds2;
        float dA = a2pb2 > 0.0f
                       ? (t1 * dt1 + 4.0f * eta * k * (de[j] * k + eta * dk[j])) / a2pb2
                       : 0.0f;
        float da = a > 0.0f ? 0.25f * (dA + dt1) / a : 0.0f;
        float dt2 = dA + dc2, dt3 = 2.0f * (da * c + a * dc[j]);
        float drs = den_s > 0.0f ? 2.0f * (dt2 * t3 - t2 * dt3) / (den_s * den_s) : 0.0f;
        float dt4 = dA * c2 + a2pb2 * dc2 + ds4, dt5 = dt3 * s2 + t3 * ds2;
        float dq = den_p > 0.0f ? 2.0f * (dt4 * t5 - t4 * dt5) / (den_p * den_p) : 0.0f;
        out[j] = 0.5f * (drs + drs * q + rs * dq);
    }
    *d_cos = out[0];
    *d_eta = out[1];
    *d_k = out[2];
    return 0.5f * (rs + rp);
}

/* Per channel; a channel with eta = k = 0 is a perfect mirror (material
 * "none"), where the formula above would be 0/0 at normal incidence. */
static inline vec3 fresnel_conductor_rgb(float cos_i, vec3 eta, vec3 k)
{
    vec3 r;
    r.x = (eta.x == 0.0f && k.x == 0.0f) ? 1.0f : fresnel_conductor(cos_i, eta.x, k.x);
    r.y = (eta.y == 0.0f && k.y == 0.0f) ? 1.0f : fresnel_conductor(cos_i, eta.y, k.y);
    r.z = (eta.z == 0.0f && k.z == 0.0f) ? 1.0f : fresnel_conductor(cos_i, eta.z, k.z);
    return r;
}

/* fresnel_conductor_rgb and its partials (cos_i per channel, eta and k
 * channel-wise); the perfect-mirror channels are constant. */
static inline vec3 d_fresnel_conductor_rgb(float cos_i, vec3 eta, vec3 k, vec3 *d_cos, vec3 *d_eta, vec3 *d_k)
{
    float f[3], dc[3], de[3], dk[3];
    for (int j = 0; j < 3; ++j) {
        float e = v3_get(eta, j), kk = v3_get(k, j);
        if (e == 0.0f && kk == 0.0f) {
            f[j] = 1.0f;
            dc[j] = de[j] = dk[j] = 0.0f;
        } else {
            f[j] = d_fresnel_conductor(cos_i, e, kk, &dc[j], &de[j], &dk[j]);
        }
    }
    *d_cos = v3(dc[0], dc[1], dc[2]);
    *d_eta = v3(de[0], de[1], de[2]);
    *d_k = v3(dk[0], dk[1], dk[2]);
    return v3(f[0], f[1], f[2]);
}

/* Diffuse Fresnel reflectance Fdr(eta) = int_0^1 F(mu, eta) 2 mu dmu: the
 * fraction of uniformly diffuse light that an interface of relative IOR eta
 * reflects. Fits as in Mitsuba: Egan & Hilgeman 1973 for eta < 1, d'Eon &
 * Irving 2011 (polynomial in 1/eta) for eta >= 1; both within ~0.6% for
 * ordinary IORs (tests/test_bsdf.c compares them with quadrature). */
static inline float fresnel_diffuse_reflectance(float eta)
{
    if (!(eta > 0.0f)) return 0.0f;
    float ie = 1.0f / eta;
    if (eta < 1.0f) return -1.4399f * eta * eta + 0.7099f * eta + 0.6681f + 0.0636f * ie;
    float ie2 = ie * ie, ie3 = ie2 * ie, ie4 = ie3 * ie, ie5 = ie4 * ie;
    return 0.919317f - 3.4793f * ie + 6.75335f * ie2 - 7.80989f * ie3 + 4.98554f * ie4 - 1.36881f * ie5;
}

#endif
