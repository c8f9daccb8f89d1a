/* Warps from the unit square to common domains, with their densities.
 * Each square_to_X has a matching square_to_X_pdf in the measure named. */
#ifndef PN_MATH_WARP_H
#define PN_MATH_WARP_H

#include "math/vec.h"

/* Concentric map (Shirley-Chiu) to the unit disk; density 1/pi. */
static inline vec2 square_to_uniform_disk_concentric(vec2 u)
{
    float x = 2.0f * u.x - 1.0f, y = 2.0f * u.y - 1.0f;
    if (x == 0.0f && y == 0.0f) return v2(0.0f, 0.0f);
    float r, phi;
    if (fabsf(x) > fabsf(y)) {
        r = x;
        phi = (PN_PI / 4.0f) * (y / x);
    } else {
        r = y;
        phi = (PN_PI / 2.0f) - (PN_PI / 4.0f) * (x / y);
    }
    return v2(r * cosf(phi), r * sinf(phi));
}

/* Cosine-weighted hemisphere around +z; density cos(theta)/pi (solid angle). */
static inline vec3 square_to_cosine_hemisphere(vec2 u)
{
    vec2 d = square_to_uniform_disk_concentric(u);
    float z = safe_sqrtf(1.0f - d.x * d.x - d.y * d.y);
    return v3(d.x, d.y, z);
}
static inline float square_to_cosine_hemisphere_pdf(vec3 v) { return v.z > 0.0f ? v.z * PN_INV_PI : 0.0f; }

/* Uniform sphere; density 1/(4 pi). */
static inline vec3 square_to_uniform_sphere(vec2 u)
{
    float z = 1.0f - 2.0f * u.y;
    float r = safe_sqrtf(1.0f - z * z);
    float phi = 2.0f * PN_PI * u.x;
    return v3(r * cosf(phi), r * sinf(phi), z);
}
static inline float square_to_uniform_sphere_pdf(void) { return PN_INV_4PI; }
/* Inverse of square_to_uniform_sphere. */
static inline vec2 uniform_sphere_to_square(vec3 v)
{
    float phi = atan2f(v.y, v.x) * PN_INV_2PI;
    if (phi < 0.0f) phi += 1.0f;
    return v2(phi, clampf((1.0f - v.z) * 0.5f, 0.0f, 1.0f));
}

/* Uniform hemisphere around +z; density 1/(2 pi). */
static inline vec3 square_to_uniform_hemisphere(vec2 u)
{
    float z = u.y;
    float r = safe_sqrtf(1.0f - z * z);
    float phi = 2.0f * PN_PI * u.x;
    return v3(r * cosf(phi), r * sinf(phi), z);
}

/* Uniform cone around +z with cos(theta_max) = cos_max; density 1/(2 pi (1 - cos_max)). */
static inline vec3 square_to_uniform_cone(vec2 u, float cos_max)
{
    float z = 1.0f - u.y * (1.0f - cos_max);
    float r = safe_sqrtf(1.0f - z * z);
    float phi = 2.0f * PN_PI * u.x;
    return v3(r * cosf(phi), r * sinf(phi), z);
}
static inline float square_to_uniform_cone_pdf(float cos_max) { return 1.0f / (2.0f * PN_PI * (1.0f - cos_max)); }

/* Uniform barycentrics (b1, b2) on a triangle; b0 = 1 - b1 - b2. */
static inline vec2 square_to_uniform_triangle(vec2 u)
{
    float t = safe_sqrtf(1.0f - u.x);
    return v2(1.0f - t, u.y * t);
}

/* Power heuristic with exponent 2 (Veach 1997), written to avoid overflow. */
static inline float mis_power(float pdf_a, float pdf_b)
{
    if (!(pdf_a > 0.0f)) return 0.0f;
    if (!isfinite(pdf_a)) return 1.0f;
    float r = pdf_b / pdf_a;
    return 1.0f / (1.0f + r * r);
}

#endif
