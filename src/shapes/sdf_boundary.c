/* The primary boundary term of SDF grids (shapes/shape_boundary.h): the
 * silhouettes of the trilinear surface seen from the camera, which are
 *   - interior contours: inside a voxel, the points of the smooth patch
 *     f = 0 where the view ray is tangent, g = grad f . (x - c) = 0, and the
 *     patch bends away from the ray (its second derivative along the ray
 *     has the sign of the outside; elsewhere the ray runs inside the solid
 *     on both sides of x_b and x_b is no silhouette), boundary normal the
 *     surface normal;
 *   - perimeter curves: where the surface crosses a voxel face its normal
 *     jumps (the tangential derivatives agree, the normal one does not), a
 *     crease; it is a silhouette where the two sides face the camera
 *     oppositely (g below and above of opposite signs), and always on the
 *     grid's outer faces, where the surface ends.
 * Each voxel has 18 items: interior (3 slicing axes x 2 roots), its lower
 * faces (3 axes x 2 parameter axes) and, on the grid's upper layer, its
 * upper faces. An interior item of axis a is parameterised by the slice
 * coordinate s = w_a: in the slice the patch is bilinear,
 *   f = A + B u + C v + D u v,   v = -(A + B u) / (C + D u),
 * and g (C + D u) is a quadratic in u whose roots are the slice's contour
 * points (the two roots are the two items). A face item is parameterised
 * by one of the face's two coordinates, the other solved from the face's
 * bilinear f. Each point belongs to the one parameter axis along which the
 * curve's tangent is longest (the others reject it), so every point is
 * counted once and the speed |dx/ds| is at most sqrt 3 voxel sides: the
 * paper's per-voxel choice of the most stable axis, made per point. The
 * sampled density is uniform in the parameter, so per unit length it is
 * 1 / |dx/ds| (the implicit function theorem gives dx/ds exactly).
 * Voxels whose g cannot vanish (an interval bound over the voxel), and
 * faces whose two sides cannot face oppositely, have no items.
 *
 * The indirect term's sample space is not built yet (PN_GAP_SDF_BOUNDARY):
 * its sample, inverse and density report nothing. */
#include <math.h>
#include <string.h>

#include "penumbra/penumbra.h"
#include "shapes/boundary_kinds.h"
#include "shapes/kinds.h"
#include "shapes/sdf.h"

#define SDF_ITEMS 18u

/* The indirect term, and with analytic normals the shading creases along
 * the voxel faces (the normal jumps there: a shading discontinuity, as a
 * mesh's with face normals, that no term covers). */
uint32_t sdf_boundary_gaps(const shape *sh)
{
    return PN_GAP_SDF_BOUNDARY | (sh->grid_smooth ? 0u : PN_GAP_FLAT_CREASES);
}

/* The weight along u.x (used by no term yet: a render with an indirect
 * term and an SDF is refused) must be positive for the primary term to see
 * the shape: the occupied voxels' count. */
pn_status sdf_bspace_build(bshape *b, const shape *sh, double *weight, errbuf *err)
{
    (void)err;
    uint32_t total = sdf_voxel_total(sh), n = 0;
    for (uint32_t v = 0; v < total; ++v) n += sdf_voxel_occupied(sh, v) ? 1u : 0u;
    b->as.sdf_items = SDF_ITEMS * n;
    *weight = (double)n;
    return PN_OK;
}

uint32_t sdf_silhouette_cap(const bshape *b) { return b->as.sdf_items; }

/* ---- geometry helpers ------------------------------------------------------- */

typedef struct sdf_frame {
    double s[3];        /* grid points - 1 per axis: q = p s */
    double lin[3][3];   /* linear part of to_world */
    double inv[3][4];   /* to_object */
} sdf_frame;

static void frame_of(const shape *sh, sdf_frame *f)
{
    for (int a = 0; a < 3; ++a) {
        f->s[a] = (double)(sh->grid_res[a] - 1u);
        for (int b = 0; b < 3; ++b) f->lin[a][b] = (double)sh->grid_to_world.m[a][b];
        for (int b = 0; b < 4; ++b) f->inv[a][b] = (double)sh->grid_to_object.m[a][b];
    }
}

/* Grid coordinates of world point x. */
static void world_to_q(const sdf_frame *f, vec3 x, double q[3])
{
    double p[3] = {(double)x.x, (double)x.y, (double)x.z};
    for (int a = 0; a < 3; ++a)
        q[a] = (f->inv[a][0] * p[0] + f->inv[a][1] * p[1] + f->inv[a][2] * p[2] + f->inv[a][3]) * f->s[a];
}

/* World point of grid coordinates q. */
static vec3 q_to_world(const shape *sh, const sdf_frame *f, const double q[3])
{
    double p[3] = {q[0] / f->s[0], q[1] / f->s[1], q[2] / f->s[2]};
    const mat4 *m = &sh->grid_to_world;
    double x[3];
    for (int a = 0; a < 3; ++a)
        x[a] = (double)m->m[a][0] * p[0] + (double)m->m[a][1] * p[1] + (double)m->m[a][2] * p[2] + (double)m->m[a][3];
    return v3((float)x[0], (float)x[1], (float)x[2]);
}

/* World vector of a grid-coordinate vector. */
static void qvec_to_world(const sdf_frame *f, const double dq[3], double out[3])
{
    double dp[3] = {dq[0] / f->s[0], dq[1] / f->s[1], dq[2] / f->s[2]};
    for (int a = 0; a < 3; ++a) out[a] = f->lin[a][0] * dp[0] + f->lin[a][1] * dp[1] + f->lin[a][2] * dp[2];
}

/* World unit normal of a grid-coordinate gradient: normalize(L^-T S g). */
static vec3 normal_to_world(const sdf_frame *f, const double g[3])
{
    double go[3] = {g[0] * f->s[0], g[1] * f->s[1], g[2] * f->s[2]}, n[3];
    for (int a = 0; a < 3; ++a) n[a] = f->inv[0][a] * go[0] + f->inv[1][a] * go[1] + f->inv[2][a] * go[2];
    double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (!(l > 0.0)) return v3s(0.0f);
    return v3((float)(n[0] / l), (float)(n[1] / l), (float)(n[2] / l));
}

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void cross3(const double a[3], const double b[3], double r[3])
{
    r[0] = a[1] * b[2] - a[2] * b[1];
    r[1] = a[2] * b[0] - a[0] * b[2];
    r[2] = a[0] * b[1] - a[1] * b[0];
}

/* Where the silhouettes are seen from, in grid coordinates: the vector
 * from the viewer to grid point q is rel = lam q - qc, with lam = 1 and qc
 * the camera's position (a pinhole, a lens point), or lam = 0 and qc minus
 * the view direction (an orthographic camera); `spread` bounds how far the
 * position may move (a lens disk: items for every point of it). */
typedef struct viewer {
    double qc[3], lam, spread[3];
    vec3 c, dir;
    bool parallel;
} viewer;

static void viewer_point(const sdf_frame *f, vec3 c, viewer *vw)
{
    memset(vw, 0, sizeof *vw);
    world_to_q(f, c, vw->qc);
    vw->lam = 1.0;
    vw->c = c;
}

static void viewer_parallel(const sdf_frame *f, vec3 dir, viewer *vw)
{
    memset(vw, 0, sizeof *vw);
    double d[3] = {(double)dir.x, (double)dir.y, (double)dir.z};
    for (int a = 0; a < 3; ++a) vw->qc[a] = -(f->inv[a][0] * d[0] + f->inv[a][1] * d[1] + f->inv[a][2] * d[2]) * f->s[a];
    vw->dir = dir;
    vw->parallel = true;
}

/* Local coordinates of the viewer for voxel v: rel = lam w - wc. */
static void viewer_local(const viewer *vw, const uint32_t v[3], double wc[3])
{
    for (int a = 0; a < 3; ++a) wc[a] = vw->qc[a] - vw->lam * (double)v[a];
}

/* Interval [lo, hi] of g = sum_a df/dw_a rel_a over the box [blo, bhi] of
 * local coordinates, rel_a = lam w_a - wc_a with wc_a within spread_a
 * (df/dw_a, bilinear in the other two coordinates, takes its extremes at
 * the box's corners). */
static void g_interval(const sdf_patch *p, const double blo[3], const double bhi[3], const double wc[3],
                       const viewer *vw, double *lo, double *hi)
{
    double glo[3], ghi[3];
    for (int a = 0; a < 3; ++a) {
        glo[a] = INFINITY;
        ghi[a] = -INFINITY;
    }
    for (int k = 0; k < 8; ++k) {
        double w[3], g[3], h[3][3];
        for (int a = 0; a < 3; ++a) w[a] = ((k >> a) & 1) ? bhi[a] : blo[a];
        sdf_patch_derivs(p, w, g, h);
        for (int a = 0; a < 3; ++a) {
            glo[a] = fmin(glo[a], g[a]);
            ghi[a] = fmax(ghi[a], g[a]);
        }
    }
    *lo = 0.0;
    *hi = 0.0;
    for (int a = 0; a < 3; ++a) {
        double x0 = vw->lam * blo[a] - wc[a] - vw->spread[a], x1 = vw->lam * bhi[a] - wc[a] + vw->spread[a];
        double c[4] = {glo[a] * x0, glo[a] * x1, ghi[a] * x0, ghi[a] * x1};
        *lo += fmin(fmin(c[0], c[1]), fmin(c[2], c[3]));
        *hi += fmax(fmax(c[0], c[1]), fmax(c[2], c[3]));
    }
}

/* Whether the face of p normal to axis a on side `side` can hold surface
 * (its four corners not all of one strict sign). */
static bool face_has_crossing(const sdf_patch *p, int a, int side)
{
    bool pos = true, neg = true;
    for (int k = 0; k < 8; ++k) {
        if (((k >> a) & 1) != side) continue;
        pos = pos && p->c[k] > 0.0;
        neg = neg && p->c[k] < 0.0;
    }
    return !pos && !neg;
}

/* ---- the silhouettes seen from c ------------------------------------------------ */

/* The items whose silhouettes vw may see, weighted by the angle a voxel
 * subtends at vw->c (parallel: by its size). */
static uint32_t silhouettes(const shape *sh, const sdf_frame *fr, uint32_t bi, const viewer *vw, sil_item *out,
                            float *angle)
{
    const sdf_frame f = *fr;
    uint32_t total = sdf_voxel_total(sh), n = 0;
    double diag = 0.0;
    {
        const double ones[3] = {1.0, 1.0, 1.0};
        double w[3];
        qvec_to_world(&f, ones, w);
        diag = sqrt(dot3(w, w));
    }
    for (uint32_t vi = 0; vi < total; ++vi) {
        if (!sdf_voxel_occupied(sh, vi)) continue;
        uint32_t v[3];
        sdf_voxel_coords(sh, vi, v);
        sdf_patch p;
        sdf_patch_of(sh, v, &p);
        double wc[3];
        viewer_local(vw, v, wc);
        double centre[3] = {v[0] + 0.5, v[1] + 0.5, v[2] + 0.5};
        vec3 xc = q_to_world(sh, &f, centre);
        float dist = vw->parallel ? 1.0f : v3_length(v3_sub(xc, vw->c));
        float ang = dist > 0.0f ? (float)diag / dist : 1.0f;
        if (!(ang > 0.0f) || !isfinite(ang)) continue;
        const double blo[3] = {0, 0, 0}, bhi[3] = {1, 1, 1};
        double lo, hi;
        g_interval(&p, blo, bhi, wc, vw, &lo, &hi);
        if (lo <= 0.0 && hi >= 0.0)
            for (uint32_t k = 0; k < 6; ++k) {
                out[n].bshape = bi;
                out[n].item = SDF_ITEMS * vi + k;
                angle[n++] = ang;
            }
        for (int a = 0; a < 3; ++a) {
            for (int side = 0; side < 2; ++side) {
                bool outer = side == 0 ? v[a] == 0 : v[a] + 2u == sh->grid_res[a];
                if (side == 1 && !outer) continue; /* an inner upper face is the next voxel's lower face */
                if (!face_has_crossing(&p, a, side)) continue;
                if (!outer) {
                    /* the face between v - e_a and v: the sides' g must be able to differ in sign */
                    uint32_t u[3] = {v[0], v[1], v[2]};
                    u[a] -= 1u;
                    sdf_patch q;
                    sdf_patch_of(sh, u, &q);
                    double flo[3] = {0, 0, 0}, fhi[3] = {1, 1, 1};
                    fhi[a] = 0.0;
                    double l1, h1, l2, h2;
                    g_interval(&p, flo, fhi, wc, vw, &l1, &h1);
                    double ulo[3] = {0, 0, 0}, uhi[3] = {1, 1, 1}, wu[3];
                    ulo[a] = 1.0;
                    viewer_local(vw, u, wu);
                    g_interval(&q, ulo, uhi, wu, vw, &l2, &h2);
                    bool same = (l1 > 0.0 && l2 > 0.0) || (h1 < 0.0 && h2 < 0.0);
                    if (same) continue;
                }
                for (uint32_t k = 0; k < 2; ++k) {
                    out[n].bshape = bi;
                    out[n].item = SDF_ITEMS * vi + (side ? 12u : 6u) + 2u * (uint32_t)a + k;
                    angle[n++] = 0.5f * ang;
                }
            }
        }
    }
    return n;
}

uint32_t sdf_silhouettes(const shape *sh, uint32_t bi, vec3 c, sil_item *out, float *angle)
{
    sdf_frame f;
    frame_of(sh, &f);
    viewer vw;
    viewer_point(&f, c, &vw);
    return silhouettes(sh, &f, bi, &vw, out, angle);
}

uint32_t sdf_silhouettes_parallel(const shape *sh, uint32_t bi, vec3 dir, sil_item *out, float *len)
{
    sdf_frame f;
    frame_of(sh, &f);
    viewer vw;
    viewer_parallel(&f, dir, &vw);
    return silhouettes(sh, &f, bi, &vw, out, len);
}

/* Seen from the disk of centre c, unit normal axis and radius a: its
 * points lie within a * sqrt(1 - axis_i^2) of c along world axis i. */
uint32_t sdf_silhouettes_disk(const shape *sh, uint32_t bi, vec3 c, vec3 axis, float a, sil_item *out, float *weight)
{
    sdf_frame f;
    frame_of(sh, &f);
    viewer vw;
    viewer_point(&f, c, &vw);
    double e[3] = {(double)a * sqrt(fmax(0.0, 1.0 - (double)(axis.x * axis.x))),
                   (double)a * sqrt(fmax(0.0, 1.0 - (double)(axis.y * axis.y))),
                   (double)a * sqrt(fmax(0.0, 1.0 - (double)(axis.z * axis.z)))};
    for (int k = 0; k < 3; ++k)
        vw.spread[k] = f.s[k] * (fabs(f.inv[k][0]) * e[0] + fabs(f.inv[k][1]) * e[1] + fabs(f.inv[k][2]) * e[2]);
    return silhouettes(sh, &f, bi, &vw, out, weight);
}

/* The voxels whose boxes, grown by 1e-3 of a side, hold grid point q. */
static void set_own(const shape *sh, const double q[3], sdf_bpoint *b)
{
    uint32_t lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
        double top = (double)(sh->grid_res[a] - 2u);
        double l = floor(q[a] - 1e-3), h = floor(q[a] + 1e-3);
        l = l < 0.0 ? 0.0 : (l > top ? top : l);
        h = h < 0.0 ? 0.0 : (h > top ? top : h);
        lo[a] = (uint32_t)l;
        hi[a] = (uint32_t)h;
    }
    b->own_n = 0;
    uint32_t nx = sh->grid_res[0] - 1u, ny = sh->grid_res[1] - 1u;
    for (uint32_t k = lo[2]; k <= hi[2]; ++k)
        for (uint32_t j = lo[1]; j <= hi[1]; ++j)
            for (uint32_t i = lo[0]; i <= hi[0] && b->own_n < 8; ++i) b->own[b->own_n++] = (k * ny + j) * nx + i;
}

/* The slice (or face) bilinear of patch p on the plane w_a = s, in the
 * other two axes (b0 < b1): f = A + B w_b0 + C w_b1 + D w_b0 w_b1. */
static void plane_bilinear(const sdf_patch *p, int a, double s, int b0, int b1, double co[4])
{
    double f[4];
    for (int k = 0; k < 4; ++k) {
        double w[3];
        w[a] = s;
        w[b0] = (double)(k & 1);
        w[b1] = (double)((k >> 1) & 1);
        f[k] = sdf_patch_eval(p, w);
    }
    co[0] = f[0];
    co[1] = f[1] - f[0];
    co[2] = f[2] - f[0];
    co[3] = f[3] - f[1] - f[2] + f[0];
}

/* The same for df/dw_a (bilinear in the other two, independent of w_a). */
static void plane_da(const sdf_patch *p, int a, int b0, int b1, double co[4])
{
    double f[4];
    for (int k = 0; k < 4; ++k) {
        double w[3], g[3], h[3][3];
        w[a] = 0.5;
        w[b0] = (double)(k & 1);
        w[b1] = (double)((k >> 1) & 1);
        sdf_patch_derivs(p, w, g, h);
        f[k] = g[a];
    }
    co[0] = f[0];
    co[1] = f[1] - f[0];
    co[2] = f[2] - f[0];
    co[3] = f[3] - f[1] - f[2] + f[0];
}

/* Whether axis a is the one along which tangent T is longest (ties to the lower axis). */
static bool dominant(const double t[3], int a)
{
    for (int b = 0; b < 3; ++b) {
        if (b == a) continue;
        if (fabs(t[b]) > fabs(t[a]) || (fabs(t[b]) == fabs(t[a]) && b < a)) return false;
    }
    return true;
}

static bool in_unit(double x) { return x >= 0.0 && x <= 1.0; }

/* The quadratic's real roots, ascending; returns their count. */
static int quad_roots(double a, double b, double c, double r[2])
{
    double scale = fabs(a) + fabs(b) + fabs(c);
    if (!(scale > 0.0)) return 0;
    if (fabs(a) <= 1e-12 * scale) {
        if (!(fabs(b) > 0.0)) return 0;
        r[0] = -c / b;
        return 1;
    }
    double disc = b * b - 4.0 * a * c;
    if (disc < 0.0) return 0;
    double sq = sqrt(disc), q = -0.5 * (b + (b >= 0.0 ? sq : -sq));
    if (q == 0.0) {
        r[0] = 0.0;
        return 1;
    }
    r[0] = q / a;
    r[1] = c / q;
    if (r[1] < r[0]) {
        double x = r[0];
        r[0] = r[1];
        r[1] = x;
    }
    return 2;
}

/* Fills what every sample shares: x_b, d, the payload. */
static void finish(const shape *sh, const sdf_frame *f, uint32_t voxel, const uint32_t v[3], const double w[3],
                   int mode, const viewer *vw, bsample *out)
{
    double q[3] = {v[0] + w[0], v[1] + w[1], v[2] + w[2]};
    out->xb = q_to_world(sh, f, q);
    out->d = vw->parallel ? vw->dir : v3_normalize(v3_sub(out->xb, vw->c));
    out->as.sdf.voxel = voxel;
    for (int a = 0; a < 3; ++a) out->as.sdf.w[a] = (float)w[a];
    out->as.sdf.mode = (uint8_t)mode;
    set_own(sh, q, &out->as.sdf);
}

/* Interior item: slicing axis a, root r, slice coordinate s. */
static bool interior_point(const shape *sh, const sdf_frame *f, uint32_t vi, int a, int r, double s,
                           const viewer *vw, bsample *out, vec3 *t, float *len)
{
    uint32_t v[3];
    sdf_voxel_coords(sh, vi, v);
    sdf_patch p;
    sdf_patch_of(sh, v, &p);
    double wc[3], lam = vw->lam;
    viewer_local(vw, v, wc);
    int b0 = a == 0 ? 1 : 0, b1 = a == 2 ? 1 : 2;
    double fc[4], dc[4];
    plane_bilinear(&p, a, s, b0, b1, fc);
    plane_da(&p, a, b0, b1, dc);
    /* free coordinate u (axis fu), solved v (axis fv): the better conditioned way round */
    int fu = b0, fv = b1;
    double A = fc[0], B = fc[1], C = fc[2], D = fc[3];
    double A1 = dc[0], B1 = dc[1], C1 = dc[2], D1 = dc[3];
    if (fmax(fabs(C), fabs(C + D)) < fmax(fabs(B), fabs(B + D))) {
        fu = b1;
        fv = b0;
        double x = B;
        B = C;
        C = x;
        x = B1;
        B1 = C1;
        C1 = x;
    }
    /* G(u) = g (C + D u), with rel = lam w - wc: a quadratic (docs/derivatives.md) */
    double S = lam * s - wc[a], cu = wc[fu], cv = wc[fv];
    double g0 = S * (A1 * C - C1 * A) - (B * C - A * D) * cu - lam * C * A - cv * C * C;
    double g1 = S * (A1 * D + B1 * C - C1 * B - D1 * A) + lam * (B * C - A * D) - lam * (C * B + D * A) -
                2.0 * cv * C * D;
    double g2 = S * (B1 * D - D1 * B) - lam * D * B - cv * D * D;
    double roots[2];
    int nr = quad_roots(g2, g1, g0, roots);
    if (r >= nr) return false;
    double u = roots[r], e = C + D * u;
    if (!in_unit(u) || !(fabs(e) > 0.0)) return false;
    double vv = -(A + B * u) / e;
    if (!in_unit(vv)) return false;
    double w[3];
    w[a] = s;
    w[fu] = u;
    w[fv] = vv;
    double g[3], h[3][3];
    sdf_patch_derivs(&p, w, g, h);
    double rel[3] = {lam * w[0] - wc[0], lam * w[1] - wc[1], lam * w[2] - wc[2]}, gg[3], tt[3];
    for (int k = 0; k < 3; ++k) gg[k] = h[k][0] * rel[0] + h[k][1] * rel[1] + h[k][2] * rel[2] + lam * g[k];
    cross3(g, gg, tt);
    if (!dominant(tt, a) || !(fabs(tt[a]) > 0.0)) return false;
    /* the patch must bend away from the view ray (outside on both sides of x_b) */
    double hr[3];
    for (int k = 0; k < 3; ++k) hr[k] = h[k][0] * rel[0] + h[k][1] * rel[1] + h[k][2] * rel[2];
    if (!(dot3(rel, hr) > 0.0)) return false;
    double dq[3] = {tt[0] / tt[a], tt[1] / tt[a], tt[2] / tt[a]}, dx[3];
    qvec_to_world(f, dq, dx);
    double l = sqrt(dot3(dx, dx));
    if (!(l > 0.0) || !isfinite(l)) return false;
    *len = (float)l;
    *t = v3((float)(dx[0] / l), (float)(dx[1] / l), (float)(dx[2] / l));
    finish(sh, f, vi, v, w, 3, vw, out);
    out->nb = normal_to_world(f, g);
    return v3_length2(out->nb) > 0.0f;
}

/* Face item: the face of voxel vi normal to axis a on side `side` (0:
 * w_a = 0, 1: w_a = 1), parameterised along its pick-th in-plane axis. */
static bool face_point(const shape *sh, const sdf_frame *f, uint32_t vi, int a, int side, int pick, double u,
                       const viewer *vw, bsample *out, vec3 *t, float *len)
{
    uint32_t v[3];
    sdf_voxel_coords(sh, vi, v);
    sdf_patch p;
    sdf_patch_of(sh, v, &p);
    int b0 = a == 0 ? 1 : 0, b1 = a == 2 ? 1 : 2;
    double fc[4];
    plane_bilinear(&p, a, (double)side, b0, b1, fc);
    int fu = pick ? b1 : b0, fv = pick ? b0 : b1;
    double A = fc[0], B = pick ? fc[2] : fc[1], C = pick ? fc[1] : fc[2], D = fc[3];
    double e = C + D * u;
    if (!(fabs(e) > 0.0)) return false;
    double vv = -(A + B * u) / e;
    if (!in_unit(vv)) return false;
    /* in-plane gradient (df/du, df/dv); the curve's tangent is (-df/dv, df/du) */
    double gu = B + D * vv, gv = e;
    if (fabs(gv) < fabs(gu) || (fabs(gv) == fabs(gu) && pick == 1)) return false;
    double w[3];
    w[a] = (double)side;
    w[fu] = u;
    w[fv] = vv;
    double dq[3] = {0, 0, 0};
    dq[fu] = 1.0;
    dq[fv] = -gu / gv;
    double dx[3];
    qvec_to_world(f, dq, dx);
    double l = sqrt(dot3(dx, dx));
    if (!(l > 0.0) || !isfinite(l)) return false;
    *len = (float)l;
    *t = v3((float)(dx[0] / l), (float)(dx[1] / l), (float)(dx[2] / l));
    /* the two sides: lo (w_a < face) and hi; on the grid's outer faces one of them */
    double q[3] = {v[0] + w[0], v[1] + w[1], v[2] + w[2]};
    uint32_t sv[2][3];
    bool has[2];
    double gs[2], grad[2][3];
    for (int k = 0; k < 2; ++k) {
        /* k = 0: the lower side, k = 1: the upper side */
        for (int m = 0; m < 3; ++m) sv[k][m] = v[m];
        if (side == 0) {
            has[k] = k == 1 || v[a] > 0;
            if (k == 0 && has[k]) sv[k][a] -= 1u;
        } else {
            has[k] = k == 0; /* an upper face is only read on the grid's outer layer */
        }
        if (!has[k]) continue;
        sdf_patch ps;
        sdf_patch_of(sh, sv[k], &ps);
        double wl[3] = {q[0] - sv[k][0], q[1] - sv[k][1], q[2] - sv[k][2]}, h[3][3];
        sdf_patch_derivs(&ps, wl, grad[k], h);
        double rel[3] = {vw->lam * q[0] - vw->qc[0], vw->lam * q[1] - vw->qc[1], vw->lam * q[2] - vw->qc[2]};
        gs[k] = dot3(grad[k], rel);
    }
    if (has[0] && has[1] && !(gs[0] * gs[1] < 0.0)) return false;
    /* the side facing the camera gives the hit; its sheet runs from the crease into its voxel */
    int front = has[0] && has[1] ? (gs[0] < 0.0 ? 0 : 1) : (has[0] ? 0 : 1);
    uint32_t fvi = (sv[front][2] * (sh->grid_res[1] - 1u) + sv[front][1]) * (sh->grid_res[0] - 1u) + sv[front][0];
    double wf[3] = {q[0] - sv[front][0], q[1] - sv[front][1], q[2] - sv[front][2]};
    finish(sh, f, fvi, sv[front], wf, a, vw, out);
    double sheet[3], sw[3];
    cross3(grad[front], dq, sheet);
    if ((sheet[a] < 0.0) != (front == 0)) for (int m = 0; m < 3; ++m) sheet[m] = -sheet[m];
    qvec_to_world(f, sheet, sw);
    vec3 nb = v3_cross(out->d, *t);
    float nl = v3_length(nb);
    if (!(nl > 1e-6f)) return false;
    nb = v3_scale(nb, 1.0f / nl);
    if (v3_dot(nb, v3((float)sw[0], (float)sw[1], (float)sw[2])) > 0.0f) nb = v3_neg(nb);
    out->nb = nb;
    return true;
}

static bool silhouette_point(const shape *sh, const sdf_frame *f, uint32_t item, const viewer *vw, float u,
                             bsample *out, vec3 *t, float *len)
{
    uint32_t vi = item / SDF_ITEMS, code = item % SDF_ITEMS;
    if (vi >= sdf_voxel_total(sh)) return false;
    double s = (double)u;
    if (code < 6u) return interior_point(sh, f, vi, (int)(code / 2u), (int)(code % 2u), s, vw, out, t, len);
    uint32_t k = code < 12u ? code - 6u : code - 12u;
    return face_point(sh, f, vi, (int)(k / 2u), code < 12u ? 0 : 1, (int)(k % 2u), s, vw, out, t, len);
}

bool sdf_silhouette_point(const shape *sh, uint32_t item, vec3 c, float u, bsample *out, vec3 *t, float *len)
{
    sdf_frame f;
    frame_of(sh, &f);
    viewer vw;
    viewer_point(&f, c, &vw);
    return silhouette_point(sh, &f, item, &vw, u, out, t, len);
}

bool sdf_silhouette_point_parallel(const shape *sh, uint32_t item, vec3 dir, float u, bsample *out, vec3 *t,
                                   float *len)
{
    sdf_frame f;
    frame_of(sh, &f);
    viewer vw;
    viewer_parallel(&f, dir, &vw);
    return silhouette_point(sh, &f, item, &vw, u, out, t, len);
}

void sdf_silhouette_hit(const shape *sh, const bsample *smp, surface_hit *h)
{
    sdf_point_hit(sh, smp->shape, smp->as.sdf.voxel, smp->xb, h);
}

bool sdf_is_own_prim(const bsample *smp, uint32_t prim)
{
    for (uint32_t k = 0; k < smp->as.sdf.own_n; ++k)
        if (smp->as.sdf.own[k] == prim) return true;
    return false;
}

/* ---- the motion of x_b ----------------------------------------------------------
 * A grid tangent changes the field at x_b by fdot = sum_k W_k(w) theta_k'
 * (the voxel's eight corners; on a face only the face's four weigh). The
 * surface moves along its gradient G (grid coordinates) by -fdot / |G|^2
 * G, and a crease within its face by the same with G's component along the
 * face's axis removed: any other motion that keeps x_b on the surface (and
 * the face) differs by a vector along the silhouette, which n_b is
 * perpendicular to. */
static bool motion_frame(const shape *sh, const bsample *smp, double wk[8], size_t idx[8], double dir[3])
{
    uint32_t vi = smp->as.sdf.voxel;
    if (vi >= sdf_voxel_total(sh)) return false;
    uint32_t v[3];
    sdf_voxel_coords(sh, vi, v);
    double w[3] = {(double)smp->as.sdf.w[0], (double)smp->as.sdf.w[1], (double)smp->as.sdf.w[2]};
    sdf_patch p;
    sdf_patch_of(sh, v, &p);
    double g[3], h[3][3];
    sdf_patch_derivs(&p, w, g, h);
    if (smp->as.sdf.mode < 3) g[smp->as.sdf.mode] = 0.0;
    double g2 = dot3(g, g);
    if (!(g2 > 0.0)) return false;
    sdf_weights(w, wk);
    for (int k = 0; k < 8; ++k)
        idx[k] = sdf_point_index(sh, v[0] + (uint32_t)(k & 1), v[1] + (uint32_t)((k >> 1) & 1),
                                 v[2] + (uint32_t)((k >> 2) & 1));
    sdf_frame f;
    frame_of(sh, &f);
    double dq[3] = {-g[0] / g2, -g[1] / g2, -g[2] / g2};
    qvec_to_world(&f, dq, dir);
    return true;
}

vec3 sdf_xb_velocity(const shape *sh, const bsample *smp, const shape_tangent *st)
{
    if (!st || !st->grid) return v3s(0.0f);
    double wk[8], dir[3];
    size_t idx[8];
    if (!motion_frame(sh, smp, wk, idx, dir)) return v3s(0.0f);
    double fd = 0.0;
    for (int k = 0; k < 8; ++k) fd += wk[k] * (double)st->grid[idx[k]];
    return v3((float)(fd * dir[0]), (float)(fd * dir[1]), (float)(fd * dir[2]));
}

void sdf_xb_adjoint(const shape *sh, const bsample *smp, vec3 g, const shape_grad *sg)
{
    if (!sg->grid) return;
    double wk[8], dir[3];
    size_t idx[8];
    if (!motion_frame(sh, smp, wk, idx, dir)) return;
    double c = (double)g.x * dir[0] + (double)g.y * dir[1] + (double)g.z * dir[2];
    for (int k = 0; k < 8; ++k) sg->grid[idx[k]] += (float)(wk[k] * c);
}
