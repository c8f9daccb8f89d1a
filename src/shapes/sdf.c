/* SDF grids (shapes/sdf.h; docs/derivatives.md, "SDF grids"): intersection,
 * hits and their derivatives with respect to the ray and the grid values.
 *
 * Coordinates: object space p in [0, 1]^3, grid space q = p * s with
 * s = res - 1 per axis (grid points at integer q), voxel space
 * u = q - v in [0, 1]^3 for voxel v. The voxel's patch is
 *   f(u) = a0 + ax u + ay v + az w + axy u v + axz u w + ayz v w + axyz u v w,
 * a cubic in t along a ray. Normals follow Mitsuba 3's sdfgrid:
 *   - geometric (and "analytic" shading): the patch's gradient, object-space
 *     g = s * grad_u f, in the world n = normalize(L^-T g) with L the linear
 *     part of to_world;
 *   - "smooth" shading: around the nearest grid point r = round(q), the
 *     normalised gradients of the eight voxels r - 1 + {0, 1}^3 (each the
 *     difference of the global clamped interpolant F across that voxel's
 *     faces, at p's other two coordinates), blended trilinearly by
 *     q - r + 1/2 (Hansson-Soderlund, Evans and Akenine-Moller 2022), voxels
 *     below index 0 left out as Mitsuba does.
 *
 * Derivatives (DESIGN.md section 2): the hit is the root of f(p(t), theta) = 0
 * with p = o + t d, so with y = o' + t d' and everything in object space,
 *   t' = -(f_theta . theta' + grad f . y) / (grad f . d),   p' = y + t' d,
 * which moves the hit along the ray by the change of the field over its
 * gradient. The normals are differentiated through their construction with
 * forward-mode dual numbers (value and tangent in double), in p (moving with
 * p') and in the grid values (the tangent grid). The reverse map is the
 * transpose, taken column by column: the forward map applied to each unit
 * input (o, d and the 3 x 3 x 3 grid points around the hit that any of the
 * normals reads). */
#include "shapes/sdf.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "shapes/kinds.h"

/* ---- the patch --------------------------------------------------------------- */

typedef struct patch {
    double a0, ax, ay, az, axy, axz, ayz, axyz;
} patch;

static void patch_from_corners(const float cf[8], patch *p)
{
    double c[8];
    for (int k = 0; k < 8; ++k) c[k] = (double)cf[k];
    p->a0 = c[0];
    p->ax = c[1] - c[0];
    p->ay = c[2] - c[0];
    p->az = c[4] - c[0];
    p->axy = c[3] - c[1] - c[2] + c[0];
    p->axz = c[5] - c[1] - c[4] + c[0];
    p->ayz = c[6] - c[2] - c[4] + c[0];
    p->axyz = c[7] - c[3] - c[5] - c[6] + c[1] + c[2] + c[4] - c[0];
}

bool sdf_voxel_occupied(const shape *sh, uint32_t voxel)
{
    uint32_t v[3];
    float c[8];
    sdf_voxel_coords(sh, voxel, v);
    sdf_voxel_corners(sh, v, c);
    bool pos = true, neg = true;
    for (int k = 0; k < 8; ++k) {
        pos = pos && c[k] > 0.0f;
        neg = neg && c[k] < 0.0f;
    }
    return !pos && !neg;
}

/* Object-space point of grid coordinates q. */
static vec3 grid_to_obj(const shape *sh, vec3 q)
{
    return v3(q.x / (float)(sh->grid_res[0] - 1u), q.y / (float)(sh->grid_res[1] - 1u),
              q.z / (float)(sh->grid_res[2] - 1u));
}

void sdf_voxel_bounds(const shape *sh, uint32_t voxel, vec3 *lo, vec3 *hi)
{
    uint32_t v[3];
    sdf_voxel_coords(sh, voxel, v);
    *lo = v3s(INFINITY);
    *hi = v3s(-INFINITY);
    for (int k = 0; k < 8; ++k) {
        vec3 q = v3((float)(v[0] + (k & 1)), (float)(v[1] + ((k >> 1) & 1)), (float)(v[2] + ((k >> 2) & 1)));
        vec3 w = mat4_point(sh->grid_to_world, grid_to_obj(sh, q));
        *lo = v3_min(*lo, w);
        *hi = v3_max(*hi, w);
    }
    /* a relative pad so that rounding never clips the surface */
    float mag = fmaxf(fmaxf(fabsf(lo->x), fabsf(lo->y)), fmaxf(fabsf(lo->z), fmaxf(fabsf(hi->x), fmaxf(fabsf(hi->y), fabsf(hi->z)))));
    vec3 pad = v3_add(v3_scale(v3_sub(*hi, *lo), 1e-4f), v3s(1e-6f * (1.0f + mag)));
    *lo = v3_sub(*lo, pad);
    *hi = v3_add(*hi, pad);
}

/* ---- rays in double ------------------------------------------------------------ */

typedef struct dvec3 {
    double x, y, z;
} dvec3;

static dvec3 dapply(mat4 m, vec3 p, double w)
{
    double x = (double)p.x, y = (double)p.y, z = (double)p.z;
    dvec3 r;
    r.x = (double)m.m[0][0] * x + (double)m.m[0][1] * y + (double)m.m[0][2] * z + (double)m.m[0][3] * w;
    r.y = (double)m.m[1][0] * x + (double)m.m[1][1] * y + (double)m.m[1][2] * z + (double)m.m[1][3] * w;
    r.z = (double)m.m[2][0] * x + (double)m.m[2][1] * y + (double)m.m[2][2] * z + (double)m.m[2][3] * w;
    return r;
}

static dvec3 dpoint(mat4 m, vec3 p) { return dapply(m, p, 1.0); }

static dvec3 dvector(mat4 m, vec3 p) { return dapply(m, p, 0.0); }

/* A polynomial in t up to degree 3. */
typedef struct poly {
    double c[4];
} poly;

static poly poly_lin(double a, double b)
{
    poly p = {{a, b, 0.0, 0.0}};
    return p;
}

static poly poly_mul(poly a, poly b)
{
    poly r = {{0.0, 0.0, 0.0, 0.0}};
    for (int i = 0; i < 4; ++i)
        for (int j = 0; i + j < 4; ++j) r.c[i + j] += a.c[i] * b.c[j];
    return r;
}

static void poly_add(poly *r, poly a, double s)
{
    for (int i = 0; i < 4; ++i) r->c[i] += s * a.c[i];
}

static double poly_eval(const poly *p, double t) { return ((p->c[3] * t + p->c[2]) * t + p->c[1]) * t + p->c[0]; }

static double poly_deriv(const poly *p, double t) { return (3.0 * p->c[3] * t + 2.0 * p->c[2]) * t + p->c[1]; }

/* The root of p in [a, b], where p(a) and p(b) differ in sign and p is
 * monotone: Newton steps kept inside the bracket, bisection otherwise. */
static double bracket_root(const poly *p, double a, double b, double fa)
{
    double x = 0.5 * (a + b);
    for (int it = 0; it < 100; ++it) {
        double fx = poly_eval(p, x);
        if (fx == 0.0) return x;
        if ((fx < 0.0) == (fa < 0.0)) {
            a = x;
            fa = fx;
        } else {
            b = x;
        }
        double df = poly_deriv(p, x);
        double xn = df != 0.0 ? x - fx / df : 0.5 * (a + b);
        if (!(xn > a && xn < b)) xn = 0.5 * (a + b);
        if (fabs(xn - x) <= 1e-13 * (1.0 + fabs(x)) || b - a <= 1e-13 * (1.0 + fabs(x))) return xn;
        x = xn;
    }
    return x;
}

/* The first root of p in [a, b]: the interval cut at p's turning points
 * into monotone pieces, the first piece whose ends differ in sign (or one of
 * which is a zero) holds it. */
static bool first_root(const poly *p, double a, double b, double *t)
{
    double cuts[4];
    int n = 0;
    cuts[n++] = a;
    double qa = 3.0 * p->c[3], qb = 2.0 * p->c[2], qc = p->c[1];
    double r[2];
    int nr = 0;
    double scale = fabs(qa) + fabs(qb) + fabs(qc);
    if (fabs(qa) > 1e-12 * scale) {
        double disc = qb * qb - 4.0 * qa * qc;
        if (disc >= 0.0) {
            double sq = sqrt(disc);
            double q = -0.5 * (qb + (qb >= 0.0 ? sq : -sq));
            r[nr++] = q / qa;
            if (q != 0.0) r[nr++] = qc / q;
        }
    } else if (fabs(qb) > 0.0) {
        r[nr++] = -qc / qb;
    }
    if (nr == 2 && r[1] < r[0]) {
        double x = r[0];
        r[0] = r[1];
        r[1] = x;
    }
    for (int k = 0; k < nr; ++k)
        if (r[k] > a && r[k] < b) cuts[n++] = r[k];
    cuts[n++] = b;
    double f0 = poly_eval(p, cuts[0]);
    if (f0 == 0.0) {
        *t = cuts[0];
        return true;
    }
    for (int k = 1; k < n; ++k) {
        double f1 = poly_eval(p, cuts[k]);
        if (f1 == 0.0) {
            *t = cuts[k];
            return true;
        }
        if ((f0 < 0.0) != (f1 < 0.0)) {
            *t = bracket_root(p, cuts[k - 1], cuts[k], f0);
            return true;
        }
        f0 = f1;
    }
    return false;
}

bool sdf_intersect(const shape *sh, uint32_t voxel, vec3 o, vec3 d, float tmin, float tmax, float *t)
{
    uint32_t v[3];
    float c[8];
    sdf_voxel_coords(sh, voxel, v);
    sdf_voxel_corners(sh, v, c);
    dvec3 oo = dpoint(sh->grid_to_object, o), dd = dvector(sh->grid_to_object, d);
    double s[3] = {(double)(sh->grid_res[0] - 1u), (double)(sh->grid_res[1] - 1u), (double)(sh->grid_res[2] - 1u)};
    double ol[3] = {oo.x * s[0] - v[0], oo.y * s[1] - v[1], oo.z * s[2] - v[2]};
    double dl[3] = {dd.x * s[0], dd.y * s[1], dd.z * s[2]};
    double ta = tmin, tb = tmax;
    for (int a = 0; a < 3; ++a) {
        if (dl[a] == 0.0) {
            if (ol[a] < 0.0 || ol[a] > 1.0) return false;
            continue;
        }
        double t0 = (0.0 - ol[a]) / dl[a], t1 = (1.0 - ol[a]) / dl[a];
        if (t0 > t1) {
            double x = t0;
            t0 = t1;
            t1 = x;
        }
        if (t0 > ta) ta = t0;
        if (t1 < tb) tb = t1;
    }
    if (!(ta <= tb)) return false;
    patch pa;
    patch_from_corners(c, &pa);
    poly u = poly_lin(ol[0], dl[0]), w1 = poly_lin(ol[1], dl[1]), w2 = poly_lin(ol[2], dl[2]);
    poly uv = poly_mul(u, w1), uw = poly_mul(u, w2), vw = poly_mul(w1, w2);
    poly f = {{pa.a0, 0.0, 0.0, 0.0}};
    poly_add(&f, u, pa.ax);
    poly_add(&f, w1, pa.ay);
    poly_add(&f, w2, pa.az);
    poly_add(&f, uv, pa.axy);
    poly_add(&f, uw, pa.axz);
    poly_add(&f, vw, pa.ayz);
    poly_add(&f, poly_mul(uv, w2), pa.axyz);
    double root;
    if (!first_root(&f, ta, tb, &root)) return false;
    float tf = (float)root;
    if (!(tf > tmin && tf < tmax)) return false;
    *t = tf;
    return true;
}

/* ---- dual numbers ------------------------------------------------------------- */

typedef struct dual {
    double v, d;
} dual;

typedef struct dual3 {
    dual x, y, z;
} dual3;

static dual dn(double v, double d)
{
    dual r = {v, d};
    return r;
}
static dual dadd(dual a, dual b) { return dn(a.v + b.v, a.d + b.d); }
static dual dsub(dual a, dual b) { return dn(a.v - b.v, a.d - b.d); }
static dual dmul(dual a, dual b) { return dn(a.v * b.v, a.d * b.v + a.v * b.d); }
static dual dscale(dual a, double s) { return dn(a.v * s, a.d * s); }
static dual d3dot(dual3 a, dual3 b) { return dadd(dadd(dmul(a.x, b.x), dmul(a.y, b.y)), dmul(a.z, b.z)); }

static dual3 d3(dual x, dual y, dual z)
{
    dual3 r = {x, y, z};
    return r;
}

static dual3 d3scale(dual3 a, dual s) { return d3(dmul(a.x, s), dmul(a.y, s), dmul(a.z, s)); }

static dual3 d3add(dual3 a, dual3 b) { return d3(dadd(a.x, b.x), dadd(a.y, b.y), dadd(a.z, b.z)); }

/* a / |a| (zero for a zero vector). */
static dual3 d3normalize(dual3 a)
{
    dual l2 = d3dot(a, a);
    if (!(l2.v > 0.0)) return d3(dn(0, 0), dn(0, 0), dn(0, 0));
    double l = sqrt(l2.v);
    dual inv = dn(1.0 / l, -0.5 * l2.d / (l2.v * l));
    return d3scale(a, inv);
}

/* Grid values with their tangents: the tangent grid `full`, or the unit
 * tangent of the one point `one` (SIZE_MAX: none). */
typedef struct grid_tan {
    const float *full;
    size_t one;
} grid_tan;

static dual grid_at(const shape *sh, const grid_tan *gt, uint32_t i, uint32_t j, uint32_t k)
{
    size_t idx = sdf_point_index(sh, i, j, k);
    double d = gt->full ? (double)gt->full[idx] : (idx == gt->one ? 1.0 : 0.0);
    return dn((double)sh->grid[idx], d);
}

/* The trilinear weights' coordinate of grid coordinate q along an axis of
 * n points: the cell (clamped to the grid, q clamped to [0, n - 1]) and the
 * fraction, whose tangent is q's inside the grid and 0 where clamped. */
static void cell_of(dual q, uint32_t n, uint32_t *cell, dual *frac)
{
    double hi = (double)(n - 1u);
    if (!(q.v > 0.0)) {
        *cell = 0;
        *frac = dn(0.0, 0.0);
        return;
    }
    if (!(q.v < hi)) {
        *cell = n - 2u;
        *frac = dn(1.0, 0.0);
        return;
    }
    uint32_t c = (uint32_t)floor(q.v);
    if (c > n - 2u) c = n - 2u;
    *cell = c;
    *frac = dn(q.v - (double)c, q.d);
}

/* The global interpolant F at grid coordinates q (clamped to the grid). */
static dual field_q(const shape *sh, const grid_tan *gt, dual3 q)
{
    uint32_t c[3];
    dual f[3];
    cell_of(q.x, sh->grid_res[0], &c[0], &f[0]);
    cell_of(q.y, sh->grid_res[1], &c[1], &f[1]);
    cell_of(q.z, sh->grid_res[2], &c[2], &f[2]);
    dual acc = dn(0.0, 0.0);
    for (int k = 0; k < 8; ++k) {
        int bx = k & 1, by = (k >> 1) & 1, bz = (k >> 2) & 1;
        dual w = dmul(dmul(bx ? f[0] : dsub(dn(1, 0), f[0]), by ? f[1] : dsub(dn(1, 0), f[1])),
                      bz ? f[2] : dsub(dn(1, 0), f[2]));
        acc = dadd(acc, dmul(w, grid_at(sh, gt, c[0] + (uint32_t)bx, c[1] + (uint32_t)by, c[2] + (uint32_t)bz)));
    }
    return acc;
}

/* Voxel v's patch at grid coordinates q (extended beyond the voxel) and its
 * gradient in grid coordinates. */
static dual patch_q(const shape *sh, const grid_tan *gt, const uint32_t v[3], dual3 q, dual3 *grad)
{
    dual c[8];
    for (int k = 0; k < 8; ++k) c[k] = grid_at(sh, gt, v[0] + (k & 1), v[1] + ((k >> 1) & 1), v[2] + ((k >> 2) & 1));
    dual u = dsub(q.x, dn(v[0], 0)), w1 = dsub(q.y, dn(v[1], 0)), w2 = dsub(q.z, dn(v[2], 0));
    dual a0 = c[0], ax = dsub(c[1], c[0]), ay = dsub(c[2], c[0]), az = dsub(c[4], c[0]);
    dual axy = dadd(dsub(dsub(c[3], c[1]), c[2]), c[0]);
    dual axz = dadd(dsub(dsub(c[5], c[1]), c[4]), c[0]);
    dual ayz = dadd(dsub(dsub(c[6], c[2]), c[4]), c[0]);
    dual axyz = dsub(dadd(dadd(dadd(dsub(dsub(dsub(c[7], c[3]), c[5]), c[6]), c[1]), c[2]), c[4]), c[0]);
    if (grad) {
        grad->x = dadd(dadd(ax, dmul(axy, w1)), dadd(dmul(axz, w2), dmul(axyz, dmul(w1, w2))));
        grad->y = dadd(dadd(ay, dmul(axy, u)), dadd(dmul(ayz, w2), dmul(axyz, dmul(u, w2))));
        grad->z = dadd(dadd(az, dmul(axz, u)), dadd(dmul(ayz, w1), dmul(axyz, dmul(u, w1))));
    }
    dual f = dadd(dadd(a0, dmul(ax, u)), dadd(dmul(ay, w1), dmul(az, w2)));
    f = dadd(f, dadd(dadd(dmul(axy, dmul(u, w1)), dmul(axz, dmul(u, w2))), dmul(ayz, dmul(w1, w2))));
    return dadd(f, dmul(axyz, dmul(u, dmul(w1, w2))));
}

static void grid_scale(const shape *sh, double s[3])
{
    for (int a = 0; a < 3; ++a) s[a] = (double)(sh->grid_res[a] - 1u);
}

/* Object-space gradient of voxel v's patch at grid coordinates q. */
static dual3 analytic_dir(const shape *sh, const grid_tan *gt, const uint32_t v[3], dual3 q)
{
    double s[3];
    grid_scale(sh, s);
    dual3 g;
    patch_q(sh, gt, v, q, &g);
    return d3(dscale(g.x, s[0]), dscale(g.y, s[1]), dscale(g.z, s[2]));
}

/* Mitsuba's voxel_grad: the differences of F across voxel v's faces along
 * each axis, at q's other coordinates (object units). v may lie beyond the
 * grid's upper end (F clamps). */
static dual3 voxel_grad(const shape *sh, const grid_tan *gt, const int32_t v[3], dual3 q)
{
    double s[3];
    grid_scale(sh, s);
    dual3 g;
    dual *gc[3] = {&g.x, &g.y, &g.z};
    for (int a = 0; a < 3; ++a) {
        dual3 q0 = q, q1 = q;
        dual *c0 = a == 0 ? &q0.x : a == 1 ? &q0.y : &q0.z;
        dual *c1 = a == 0 ? &q1.x : a == 1 ? &q1.y : &q1.z;
        *c0 = dn((double)v[a], 0.0);
        *c1 = dn((double)v[a] + 1.0, 0.0);
        *gc[a] = dscale(dsub(field_q(sh, gt, q1), field_q(sh, gt, q0)), s[a]);
    }
    return g;
}

/* The smooth shading direction (object space, unnormalised) at q. */
static dual3 smooth_dir(const shape *sh, const grid_tan *gt, dual3 q)
{
    int32_t r[3] = {(int32_t)lround(q.x.v), (int32_t)lround(q.y.v), (int32_t)lround(q.z.v)};
    dual3 n[8];
    bool ok[8];
    for (int k = 0; k < 8; ++k) {
        int32_t v[3] = {r[0] - 1 + (k & 1), r[1] - 1 + ((k >> 1) & 1), r[2] - 1 + ((k >> 2) & 1)};
        ok[k] = v[0] >= 0 && v[1] >= 0 && v[2] >= 0;
        n[k] = ok[k] ? d3normalize(voxel_grad(sh, gt, v, q)) : d3(dn(0, 0), dn(0, 0), dn(0, 0));
    }
    dual w[3] = {dadd(dsub(q.x, dn(r[0], 0)), dn(0.5, 0)), dadd(dsub(q.y, dn(r[1], 0)), dn(0.5, 0)),
                 dadd(dsub(q.z, dn(r[2], 0)), dn(0.5, 0))};
    /* an axis whose lower (upper) layer of voxels is all left out weighs the other layer alone */
    for (int a = 0; a < 3; ++a) {
        bool lo_bad = true, hi_bad = true;
        for (int k = 0; k < 8; ++k) {
            if (((k >> a) & 1) == 0) lo_bad = lo_bad && !ok[k];
            else hi_bad = hi_bad && !ok[k];
        }
        if (lo_bad) w[a] = dn(1.0, 0.0);
        if (hi_bad) w[a] = dn(0.0, 0.0);
    }
    dual3 acc = d3(dn(0, 0), dn(0, 0), dn(0, 0));
    for (int k = 0; k < 8; ++k) {
        dual wk = dn(1.0, 0.0);
        for (int a = 0; a < 3; ++a) wk = dmul(wk, ((k >> a) & 1) ? w[a] : dsub(dn(1, 0), w[a]));
        acc = d3add(acc, d3scale(n[k], wk));
    }
    return acc;
}

/* World normal from an object-space direction g: normalize(L^-T g). */
static dual3 world_normal(const shape *sh, dual3 g)
{
    const mat4 *m = &sh->grid_to_object; /* L^-T g = (to_object's linear part)^T g */
    dual3 r;
    r.x = dadd(dadd(dscale(g.x, m->m[0][0]), dscale(g.y, m->m[1][0])), dscale(g.z, m->m[2][0]));
    r.y = dadd(dadd(dscale(g.x, m->m[0][1]), dscale(g.y, m->m[1][1])), dscale(g.z, m->m[2][1]));
    r.z = dadd(dadd(dscale(g.x, m->m[0][2]), dscale(g.y, m->m[1][2])), dscale(g.z, m->m[2][2]));
    return d3normalize(r);
}

static vec3 d3val(dual3 a) { return v3((float)a.x.v, (float)a.y.v, (float)a.z.v); }

static vec3 d3tan(dual3 a) { return v3((float)a.x.d, (float)a.y.d, (float)a.z.d); }

/* Grid coordinates of object-space point p with tangent pt. */
static dual3 to_grid(const shape *sh, dvec3 p, dvec3 pt)
{
    double s[3];
    grid_scale(sh, s);
    return d3(dn(p.x * s[0], pt.x * s[0]), dn(p.y * s[1], pt.y * s[1]), dn(p.z * s[2], pt.z * s[2]));
}

float sdf_field(const shape *sh, vec3 p)
{
    grid_tan gt = {NULL, SIZE_MAX};
    dvec3 pp = {p.x, p.y, p.z}, z = {0, 0, 0};
    return (float)field_q(sh, &gt, to_grid(sh, pp, z)).v;
}

vec3 sdf_voxel_gradient(const shape *sh, uint32_t voxel, vec3 p)
{
    grid_tan gt = {NULL, SIZE_MAX};
    uint32_t v[3];
    sdf_voxel_coords(sh, voxel, v);
    dvec3 pp = {p.x, p.y, p.z}, z = {0, 0, 0};
    return d3val(analytic_dir(sh, &gt, v, to_grid(sh, pp, z)));
}

/* ---- shape functions ---------------------------------------------------------- */

bool sdf_commit(shape *sh)
{
    /* SDF grids are not area-sampled (an area emitter on one is reached by
     * BSDF sampling only). */
    sh->area = 0.0f;
    sh->has_derived = true;
    return true;
}

void sdf_point_hit(const shape *sh, int32_t si, uint32_t voxel, vec3 p, surface_hit *h)
{
    memset(h, 0, sizeof *h);
    h->shape = si;
    h->prim = voxel;
    h->t = 1.0f;
    sdf_fill_hit(sh, p, v3s(0.0f), 0.0f, voxel, h);
}

void sdf_fill_hit(const shape *sh, vec3 o, vec3 d, float t, uint32_t prim, surface_hit *h)
{
    h->p = v3_fma(o, d, t);
    h->ng = h->ns = v3s(0.0f);
    h->uv = v2(0.0f, 0.0f);
    h->bary = v2(0.0f, 0.0f);
    if (prim >= sdf_voxel_total(sh)) return;
    grid_tan gt = {NULL, SIZE_MAX};
    uint32_t v[3];
    sdf_voxel_coords(sh, prim, v);
    dvec3 z = {0, 0, 0};
    dual3 q = to_grid(sh, dpoint(sh->grid_to_object, h->p), z);
    vec3 ng = d3val(world_normal(sh, analytic_dir(sh, &gt, v, q)));
    vec3 ns = sh->grid_smooth ? d3val(world_normal(sh, smooth_dir(sh, &gt, q))) : ng;
    if (!(v3_length2(ns) > 0.0f)) ns = ng;
    if (sh->flip_normals) {
        ng = v3_neg(ng);
        ns = v3_neg(ns);
    }
    h->ng = ng;
    h->ns = ns;
}

/* The forward map of the header comment: tangents of t, p, ng and ns (before
 * flip_normals) from o', d' and the grid's tangents. False at a grazing hit
 * (grad f . d = 0), whose motion is not defined. */
static bool hit_tangent_map(const shape *sh, const surface_hit *h, vec3 d, vec3 od, vec3 ddot, const grid_tan *gt,
                            hit_tangent *out)
{
    memset(out, 0, sizeof *out);
    if (h->prim >= sdf_voxel_total(sh)) return false;
    uint32_t v[3];
    sdf_voxel_coords(sh, h->prim, v);
    dvec3 p = dpoint(sh->grid_to_object, h->p);
    vec3 y = v3_fma(od, ddot, h->t);
    dvec3 yo = dvector(sh->grid_to_object, y), dob = dvector(sh->grid_to_object, d);
    /* f along y (and the grid's tangent), and the gradient in object space */
    dual3 gq;
    dual f = patch_q(sh, gt, v, to_grid(sh, p, yo), &gq);
    double s[3];
    grid_scale(sh, s);
    double den = gq.x.v * s[0] * dob.x + gq.y.v * s[1] * dob.y + gq.z.v * s[2] * dob.z;
    if (!(fabs(den) > 0.0)) return false;
    double tt = -f.d / den;
    if (!isfinite(tt)) return false;
    out->t = (float)tt;
    out->p = v3_fma(y, d, out->t);
    dvec3 po = {yo.x + tt * dob.x, yo.y + tt * dob.y, yo.z + tt * dob.z};
    dual3 q = to_grid(sh, p, po);
    vec3 ng = d3tan(world_normal(sh, analytic_dir(sh, gt, v, q)));
    vec3 ns = ng;
    if (sh->grid_smooth) {
        dual3 sd = smooth_dir(sh, gt, q);
        grid_tan none = {NULL, SIZE_MAX};
        dual3 sv = smooth_dir(sh, &none, q);
        if (d3dot(sv, sv).v > 0.0) ns = d3tan(world_normal(sh, sd));
    }
    float sg = sh->flip_normals ? -1.0f : 1.0f;
    out->ng = v3_scale(ng, sg);
    out->ns = v3_scale(ns, sg);
    return true;
}

void sdf_hit_tangent(const shape *sh, const surface_hit *h, vec3 o, vec3 d, vec3 o_dot, vec3 d_dot,
                     const shape_tangent *st, hit_tangent *out)
{
    (void)o;
    grid_tan gt = {st ? st->grid : NULL, SIZE_MAX}; /* no tangent grid: static values */
    hit_tangent_map(sh, h, d, o_dot, d_dot, &gt, out);
}

/* The grid points the hit's normals read: 3 x 3 x 3 around the nearest grid
 * point (clamped to the grid), which hold the hit voxel's corners. */
static void hit_block(const shape *sh, const surface_hit *h, uint32_t lo[3], uint32_t hi[3])
{
    dvec3 z = {0, 0, 0};
    dual3 q = to_grid(sh, dpoint(sh->grid_to_object, h->p), z);
    double qq[3] = {q.x.v, q.y.v, q.z.v};
    uint32_t v[3];
    sdf_voxel_coords(sh, h->prim, v);
    for (int a = 0; a < 3; ++a) {
        long r = lround(qq[a]);
        long l = r - 1, u = r + 1;
        if (l > (long)v[a]) l = (long)v[a];
        if (u < (long)v[a] + 1) u = (long)v[a] + 1;
        if (l < 0) l = 0;
        if (u > (long)sh->grid_res[a] - 1) u = (long)sh->grid_res[a] - 1;
        lo[a] = (uint32_t)l;
        hi[a] = (uint32_t)u;
    }
}

static float hit_dot(const hit_tangent *ht, const hit_adjoint *adj)
{
    return v3_dot(adj->p, ht->p) + v3_dot(adj->ng, ht->ng) + v3_dot(adj->ns, ht->ns);
}

void d_sdf_hit(const shape *sh, const surface_hit *h, vec3 o, vec3 d, const hit_adjoint *adj, vec3 *o_bar,
               vec3 *d_bar, const shape_grad *g)
{
    (void)o;
    if (h->prim >= sdf_voxel_total(sh)) return;
    grid_tan none = {NULL, SIZE_MAX};
    hit_tangent ht;
    const vec3 e[3] = {v3(1, 0, 0), v3(0, 1, 0), v3(0, 0, 1)};
    float ob[3], db[3];
    for (int a = 0; a < 3; ++a) {
        if (!hit_tangent_map(sh, h, d, e[a], v3s(0.0f), &none, &ht)) return;
        ob[a] = hit_dot(&ht, adj);
        hit_tangent_map(sh, h, d, v3s(0.0f), e[a], &none, &ht);
        db[a] = hit_dot(&ht, adj);
    }
    if (o_bar) *o_bar = v3_add(*o_bar, v3(ob[0], ob[1], ob[2]));
    if (d_bar) *d_bar = v3_add(*d_bar, v3(db[0], db[1], db[2]));
    if (!g || !g->grid) return;
    uint32_t lo[3], hi[3];
    hit_block(sh, h, lo, hi);
    for (uint32_t k = lo[2]; k <= hi[2]; ++k)
        for (uint32_t j = lo[1]; j <= hi[1]; ++j)
            for (uint32_t i = lo[0]; i <= hi[0]; ++i) {
                grid_tan one = {NULL, sdf_point_index(sh, i, j, k)};
                if (!hit_tangent_map(sh, h, d, v3s(0.0f), v3s(0.0f), &one, &ht)) continue;
                g->grid[one.one] += hit_dot(&ht, adj);
            }
}
