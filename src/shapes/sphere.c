/* Analytic spheres: ray intersection (numerically careful quadratic), uniform
 * area sampling, hit construction. uv follows Mitsuba's sphere: u = azimuth
 * / 2pi, v = polar angle / pi in the sphere's frame (here the world axes). */
#include "math/warp.h"
#include "shapes/kinds.h"

bool sphere_intersect(vec3 center, float radius, vec3 o, vec3 d, float tmin, float tmax, float *t)
{
    /* Solve |o + t d - c|^2 = r^2 in double with the stable quadratic form;
     * d need not be unit. */
    double ox = (double)o.x - (double)center.x, oy = (double)o.y - (double)center.y,
           oz = (double)o.z - (double)center.z;
    double dx = (double)d.x, dy = (double)d.y, dz = (double)d.z, r = (double)radius;
    double a = dx * dx + dy * dy + dz * dz;
    double b = 2.0 * (ox * dx + oy * dy + oz * dz);
    double c = ox * ox + oy * oy + oz * oz - r * r;
    double disc = b * b - 4.0 * a * c;
    if (!(disc >= 0.0) || !(a > 0.0)) return false;
    double sq = sqrt(disc);
    double q = b < 0.0 ? -0.5 * (b - sq) : -0.5 * (b + sq);
    double t0 = q / a, t1 = q != 0.0 ? c / q : t0;
    if (t0 > t1) {
        double tmp = t0;
        t0 = t1;
        t1 = tmp;
    }
    if (t0 > (double)tmin && t0 < (double)tmax) {
        *t = (float)t0;
        return true;
    }
    if (t1 > (double)tmin && t1 < (double)tmax) {
        *t = (float)t1;
        return true;
    }
    return false;
}

bool sphere_commit(shape *sh)
{
    sh->area = 4.0f * PN_PI * sh->radius * sh->radius;
    sh->has_derived = true;
    return sh->area > 0.0f;
}

static vec2 sphere_uv(vec3 local)
{
    float phi = atan2f(local.y, local.x);
    if (phi < 0.0f) phi += 2.0f * PN_PI;
    return v2(phi * PN_INV_2PI, safe_acosf(local.z) * PN_INV_PI);
}

bool sphere_sample_area(const shape *sh, vec2 u, shape_sample *out)
{
    if (!(sh->area > 0.0f)) return false;
    vec3 l = square_to_uniform_sphere(u);
    out->p = v3_fma(sh->center, l, sh->radius);
    out->n = sh->flip_normals ? v3_neg(l) : l;
    out->uv = sphere_uv(l);
    out->pdf_area = 1.0f / sh->area;
    out->prim = 0;
    out->bary = v2(0.0f, 0.0f);
    return true;
}

void sphere_fill_hit(const shape *sh, vec3 o, vec3 d, float t, surface_hit *h)
{
    vec3 p = v3_fma(o, d, t);
    vec3 l = v3_normalize(v3_sub(p, sh->center));
    /* Re-project onto the surface: removes the error of o + t d. */
    h->p = v3_fma(sh->center, l, sh->radius);
    h->ng = sh->flip_normals ? v3_neg(l) : l;
    h->ns = h->ng;
    h->uv = sphere_uv(l);
}
