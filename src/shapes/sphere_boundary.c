/* The boundary of an analytic sphere (DESIGN.md sections 3.1, 3.2, 3.4):
 * every point is a silhouette for the directions tangent to the surface
 * there (the interior term, |kappa| = 1/r), seen from a point outside it the
 * silhouette is one contour circle, and a seed projects onto that circle in
 * closed form. The boundary normal is the outward surface normal. */
#include <math.h>
#include <string.h>

#include "math/warp.h"
#include "shapes/boundary_kinds.h"

pn_status sphere_bspace_build(bshape *b, const shape *sh, double *weight, errbuf *err)
{
    (void)b;
    (void)err;
    /* 2 pi r, the length of any of its contours: a sphere draws as many
     * samples as a silhouette edge of that length would */
    if (sh->radius > 0.0f && isfinite(sh->radius) && v3_is_finite(sh->center))
        *weight = 2.0 * (double)PN_PI * (double)sh->radius;
    return PN_OK;
}

/* (u1, u2): a uniform point on the surface, us: the tangent angle. */
void sphere_bspace_sample(const shape *sh, const bshape *b, float us, float u1, float u2, bsample *out)
{
    float r = sh->radius;
    vec3 n = square_to_uniform_sphere(v2(u1, u2));
    frame f = frame_from_normal(n);
    float psi = 2.0f * PN_PI * us;
    out->xb = v3_fma(sh->center, n, r);
    out->d = v3_normalize(v3_add(v3_scale(f.s, cosf(psi)), v3_scale(f.t, sinf(psi))));
    out->nb = n;
    out->geom = 1.0f / r;
    out->pdf = sphere_bspace_pdf(sh, b);
    out->valid = out->pdf > 0.0f;
    if (!out->valid) out->nb = v3s(0.0f);
}

bool sphere_bspace_invert(const shape *sh, const bsample *smp, vec3 d, float *us, float u[3])
{
    vec3 n = v3_normalize(v3_sub(smp->xb, sh->center));
    if (v3_is_zero(n)) return false;
    vec2 q = uniform_sphere_to_square(n);
    frame f = frame_from_normal(n);
    float x = v3_dot(d, f.s), y = v3_dot(d, f.t);
    if (x == 0.0f && y == 0.0f) return false;
    float psi = atan2f(y, x) * PN_INV_2PI;
    if (psi < 0.0f) psi += 1.0f;
    *us = bspace_clamp_u(psi);
    u[1] = bspace_clamp_u(q.x);
    u[2] = bspace_clamp_u(q.y);
    return true;
}

float sphere_bspace_pdf(const shape *sh, const bshape *b)
{
    float r = sh->radius;
    /* p = weight / (4 pi r^2) / (2 pi) */
    float p = b->weight / (4.0f * PN_PI * r * r) * PN_INV_2PI;
    return p > 0.0f && isfinite(p) ? p : 0.0f;
}

/* The contour seen from c: its angle 2 pi r' / sqrt(D^2 - r^2), r' the
 * contour circle's radius; none from inside. */
uint32_t sphere_silhouettes(const shape *sh, uint32_t bi, vec3 c, sil_item *out, float *angle)
{
    float D = v3_length(v3_sub(sh->center, c));
    if (!(D > sh->radius)) return 0u;
    float rp = sh->radius * sqrtf(1.0f - sqrf(sh->radius / D));
    out[0].bshape = bi;
    out[0].item = 0u;
    angle[0] = 2.0f * PN_PI * rp / sqrtf(D * D - sh->radius * sh->radius);
    return 1u;
}

/* The contour point at azimuth 2 pi u about the view axis: the circle of
 * radius r' = r sqrt(1 - (r/D)^2) centred r^2/D before the centre. */
bool sphere_silhouette_point(const shape *sh, vec3 c, float u, bsample *out, vec3 *t, float *len)
{
    vec3 wv = v3_sub(sh->center, c);
    float D = v3_length(wv);
    wv = v3_scale(wv, 1.0f / D);
    float r2 = sh->radius * sh->radius / D;
    vec3 cc = v3_fma(sh->center, wv, -r2);
    float rp = sh->radius * sqrtf(1.0f - sqrf(sh->radius / D));
    frame fr = frame_from_normal(wv);
    float psi = 2.0f * PN_PI * u;
    vec3 radial = v3_add(v3_scale(fr.s, cosf(psi)), v3_scale(fr.t, sinf(psi)));
    out->xb = v3_fma(cc, radial, rp);
    *t = v3_sub(v3_scale(fr.t, cosf(psi)), v3_scale(fr.s, sinf(psi)));
    out->d = v3_normalize(v3_sub(out->xb, c));
    out->nb = v3_normalize(v3_sub(out->xb, sh->center));
    *len = 2.0f * PN_PI * rp;
    return true;
}

/* Seen from a disk of radius a around c that lies outside the sphere, one
 * contour, weighted by its angle from c. */
uint32_t sphere_silhouettes_disk(const shape *sh, uint32_t bi, vec3 c, float a, sil_item *out, float *weight)
{
    float D = v3_length(v3_sub(sh->center, c));
    if (!(D > sh->radius + a)) return 0u;
    return sphere_silhouettes(sh, bi, c, out, weight);
}

/* Seen along a direction, the contour is the great circle across it. */
uint32_t sphere_silhouettes_parallel(const shape *sh, uint32_t bi, sil_item *out, float *len)
{
    if (!(sh->radius > 0.0f)) return 0u;
    out[0].bshape = bi;
    out[0].item = 0u;
    len[0] = 2.0f * PN_PI * sh->radius;
    return 1u;
}

/* The point at azimuth 2 pi u on that great circle. */
bool sphere_silhouette_point_parallel(const shape *sh, vec3 dir, float u, bsample *out, vec3 *t, float *len)
{
    frame fr = frame_from_normal(dir);
    float psi = 2.0f * PN_PI * u;
    vec3 radial = v3_add(v3_scale(fr.s, cosf(psi)), v3_scale(fr.t, sinf(psi)));
    out->xb = v3_fma(sh->center, radial, sh->radius);
    *t = v3_sub(v3_scale(fr.t, cosf(psi)), v3_scale(fr.s, sinf(psi)));
    out->d = dir;
    out->nb = radial;
    *len = 2.0f * PN_PI * sh->radius;
    return true;
}

void sphere_silhouette_hit(const shape *sh, const bsample *smp, surface_hit *h)
{
    shape_fill_hit(sh, smp->shape, v3_sub(smp->xb, smp->d), smp->d, 1.0f, 0u, v2(0.0f, 0.0f), h);
}

/* x_b = c + r n moves with the centre and along n with the radius. */
vec3 sphere_xb_velocity(const shape *sh, const bsample *smp, const shape_tangent *st)
{
    return v3_fma(st->center, v3_normalize(v3_sub(smp->xb, sh->center)), st->radius);
}

void sphere_xb_adjoint(const shape *sh, const bsample *smp, vec3 g, const shape_grad *sg)
{
    if (sg->center) {
        sg->center[0] += g.x;
        sg->center[1] += g.y;
        sg->center[2] += g.z;
    }
    if (sg->radius) sg->radius[0] += v3_dot(g, v3_normalize(v3_sub(smp->xb, sh->center)));
}

/* The contour point as seen from x_a in the plane of the view axis and w
 * (any plane through the axis when w is along it). */
bool sphere_project(const shape *sh, vec3 xa, vec3 w, bsample *out)
{
    vec3 axis = v3_sub(sh->center, xa);
    float D = v3_length(axis);
    if (!(D > sh->radius * 1.0001f)) return false;
    axis = v3_scale(axis, 1.0f / D);
    vec3 e = v3_sub(w, v3_scale(axis, v3_dot(w, axis)));
    if (!(v3_length(e) > 1e-7f)) e = frame_from_normal(axis).s;
    e = v3_normalize(e);
    float rp = sh->radius * sqrtf(1.0f - sqrf(sh->radius / D));
    vec3 q = v3_fma(v3_fma(sh->center, axis, -sh->radius * sh->radius / D), e, rp);
    out->xb = q;
    out->d = v3_normalize(v3_sub(q, xa));
    out->nb = v3_normalize(v3_sub(q, sh->center));
    return true;
}
