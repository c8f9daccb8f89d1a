/* Analytic spheres: ray intersection (numerically careful quadratic), uniform
 * area sampling, hit construction. uv follows Mitsuba's sphere: u = azimuth
 * / 2pi, v = polar angle / pi in the sphere's frame (here the world axes). */
#include <string.h>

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
    return true;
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

/* ---- derivatives of a hit ------------------------------------------------
 * The hit p = o + t d lies on |p - c| = r. With l = (p - c)/r, differentiating
 * |o + t d - c|^2 = r^2 gives r l.(o' + t' d + t d' - c') = r r', so
 *   t' = (r' - l.y)/(l.d),   y = o' + t d' - c',
 *   p' = c' + w,   w = y + t' d  (= p' - c'),
 *   l' = (w - l (l.w))/r   (the derivative of normalising p - c; l.w = r'),
 *   ng' = ns' = s l'  (s = -1 under flip_normals),
 *   u' = (l.x l.y' - l.y l.x')/(2 pi rho^2),  v' = -l.z'/(pi rho),  rho^2 = l.x^2 + l.y^2
 * (d acos(z)/dz = -1/sqrt(1 - z^2) and sqrt(1 - l.z^2) = rho on the unit
 * sphere; rho is the more accurate form near the poles). A grazing hit
 * (l.d = 0) has no defined motion and gets zero tangents; at the poles
 * (rho = 0) uv's tangent is zero. */

/* Unit offset of the hit from the centre, as sphere_fill_hit forms it. */
static vec3 hit_offset(const shape *sh, const surface_hit *h, vec3 o, vec3 d)
{
    return v3_normalize(v3_sub(v3_fma(o, d, h->t), sh->center));
}

void sphere_hit_tangent(const shape *sh, const surface_hit *h, vec3 o, vec3 d, vec3 o_dot, vec3 d_dot,
                        const shape_tangent *st, hit_tangent *out)
{
    memset(out, 0, sizeof *out);
    vec3 l = hit_offset(sh, h, o, d);
    float ld = v3_dot(l, d);
    float inv_ld = 1.0f / ld; /* infinite for ld = 0 or a denormal ld */
    if (!(sh->radius > 0.0f) || !isfinite(inv_ld) || v3_is_zero(l)) return;
    vec3 c_dot = st ? st->center : v3s(0.0f);
    float r_dot = st ? st->radius : 0.0f;
    float s = sh->flip_normals ? -1.0f : 1.0f;
    vec3 y = v3_sub(v3_fma(o_dot, d_dot, h->t), c_dot);
    out->t = (r_dot - v3_dot(l, y)) * inv_ld;
    vec3 w = v3_fma(y, d, out->t);
    out->p = v3_add(c_dot, w);
    vec3 l_dot = v3_scale(v3_fma(w, l, -v3_dot(l, w)), 1.0f / sh->radius);
    out->ng = out->ns = v3_scale(l_dot, s);
    float rho2 = l.x * l.x + l.y * l.y;
    if (rho2 > 0.0f) {
        out->uv.x = (l.x * l_dot.y - l.y * l_dot.x) / rho2 * PN_INV_2PI;
        out->uv.y = -l_dot.z / sqrtf(rho2) * PN_INV_PI;
    }
}

/* Transpose of sphere_hit_tangent: l's adjoint collects from ng, ns and uv,
 * passes the (symmetric) projection to w; p' = c' + w and w = y + t' d feed
 * the adjoint of t' (w_bar.d), which the t' row sends to r (1/(l.d)) and to y
 * (-l/(l.d)); y = o' + t d' - c' distributes to o, d and c. */
void d_sphere_hit(const shape *sh, const surface_hit *h, vec3 o, vec3 d, const hit_adjoint *adj, vec3 *o_bar,
                  vec3 *d_bar, const shape_grad *g)
{
    vec3 l = hit_offset(sh, h, o, d);
    float ld = v3_dot(l, d);
    float inv_ld = 1.0f / ld; /* infinite for ld = 0 or a denormal ld */
    if (!(sh->radius > 0.0f) || !isfinite(inv_ld) || v3_is_zero(l)) return;
    float s = sh->flip_normals ? -1.0f : 1.0f;
    vec3 l_bar = v3_scale(v3_add(adj->ng, adj->ns), s);
    float rho2 = l.x * l.x + l.y * l.y;
    if (rho2 > 0.0f) {
        float cu = adj->uv.x * PN_INV_2PI / rho2;
        l_bar.x -= l.y * cu;
        l_bar.y += l.x * cu;
        l_bar.z -= adj->uv.y * PN_INV_PI / sqrtf(rho2);
    }
    vec3 w_bar = v3_add(adj->p, v3_scale(v3_fma(l_bar, l, -v3_dot(l, l_bar)), 1.0f / sh->radius));
    float t_bar = v3_dot(w_bar, d);
    vec3 y_bar = v3_fma(w_bar, l, -t_bar * inv_ld);
    if (o_bar) *o_bar = v3_add(*o_bar, y_bar);
    if (d_bar) *d_bar = v3_fma(*d_bar, y_bar, h->t);
    if (!g) return;
    if (g->center) {
        /* c enters p directly and y with a minus sign */
        vec3 cb = v3_sub(adj->p, y_bar);
        g->center[0] += cb.x;
        g->center[1] += cb.y;
        g->center[2] += cb.z;
    }
    if (g->radius) g->radius[0] += t_bar * inv_ld;
}
