/* SDF grids (sdfgrid, as Mitsuba 3 reads them): a field given at the points
 * (i, j, k) / (res - 1) of [0, 1]^3 in object space and interpolated
 * trilinearly in each voxel; the surface is the field's zero set, placed in
 * the world by grid_to_world. The ray tracer (accel/embree.c) makes one user
 * primitive per voxel (its index: (z * (ry - 1) + y) * (rx - 1) + x), empty
 * where the voxel's eight corners are all of one strict sign. */
#ifndef PN_SHAPES_SDF_H
#define PN_SHAPES_SDF_H

#include "shapes/shape.h"

/* The largest grid side read (points along one axis): 18 boundary items
 * per voxel (sdf_boundary.c) stay within 32 bits. */
#define SDF_MAX_RES 512u

static inline uint32_t sdf_voxel_total(const shape *sh)
{
    return (sh->grid_res[0] - 1u) * (sh->grid_res[1] - 1u) * (sh->grid_res[2] - 1u);
}

static inline void sdf_voxel_coords(const shape *sh, uint32_t voxel, uint32_t v[3])
{
    uint32_t nx = sh->grid_res[0] - 1u, ny = sh->grid_res[1] - 1u;
    v[0] = voxel % nx;
    v[1] = (voxel / nx) % ny;
    v[2] = voxel / (nx * ny);
}

static inline size_t sdf_point_index(const shape *sh, uint32_t i, uint32_t j, uint32_t k)
{
    return ((size_t)k * sh->grid_res[1] + j) * sh->grid_res[0] + i;
}

/* The eight corner values of a voxel, bit 0 of the corner's number along x,
 * bit 1 along y, bit 2 along z. */
static inline void sdf_voxel_corners(const shape *sh, const uint32_t v[3], float c[8])
{
    for (int k = 0; k < 8; ++k)
        c[k] = sh->grid[sdf_point_index(sh, v[0] + (k & 1), v[1] + ((k >> 1) & 1), v[2] + ((k >> 2) & 1))];
}

/* A voxel's patch in double precision: f(w) = sum_k c[k] W_k(w) over local
 * coordinates w in [0, 1]^3, W_k the trilinear weights (corner numbering as
 * sdf_voxel_corners). */
typedef struct sdf_patch {
    double c[8];
} sdf_patch;

static inline void sdf_patch_of(const shape *sh, const uint32_t v[3], sdf_patch *p)
{
    float c[8];
    sdf_voxel_corners(sh, v, c);
    for (int k = 0; k < 8; ++k) p->c[k] = (double)c[k];
}

/* The trilinear weights of the eight corners at w. */
static inline void sdf_weights(const double w[3], double wk[8])
{
    for (int k = 0; k < 8; ++k) {
        double x = 1.0;
        for (int a = 0; a < 3; ++a) x *= ((k >> a) & 1) ? w[a] : 1.0 - w[a];
        wk[k] = x;
    }
}

static inline double sdf_patch_eval(const sdf_patch *p, const double w[3])
{
    double wk[8], f = 0.0;
    sdf_weights(w, wk);
    for (int k = 0; k < 8; ++k) f += wk[k] * p->c[k];
    return f;
}

/* Gradient and Hessian (zero diagonal) of the patch in local coordinates. */
static inline void sdf_patch_derivs(const sdf_patch *p, const double w[3], double g[3], double h[3][3])
{
    for (int a = 0; a < 3; ++a) {
        g[a] = 0.0;
        for (int b = 0; b < 3; ++b) h[a][b] = 0.0;
    }
    for (int k = 0; k < 8; ++k) {
        double f[3], df[3];
        for (int a = 0; a < 3; ++a) {
            f[a] = ((k >> a) & 1) ? w[a] : 1.0 - w[a];
            df[a] = ((k >> a) & 1) ? 1.0 : -1.0;
        }
        g[0] += p->c[k] * df[0] * f[1] * f[2];
        g[1] += p->c[k] * f[0] * df[1] * f[2];
        g[2] += p->c[k] * f[0] * f[1] * df[2];
        h[0][1] += p->c[k] * df[0] * df[1] * f[2];
        h[0][2] += p->c[k] * df[0] * f[1] * df[2];
        h[1][2] += p->c[k] * f[0] * df[1] * df[2];
    }
    h[1][0] = h[0][1];
    h[2][0] = h[0][2];
    h[2][1] = h[1][2];
}

/* False when the surface cannot pass through the voxel (all corners > 0 or
 * all < 0, Mitsuba's rule). */
bool sdf_voxel_occupied(const shape *sh, uint32_t voxel);

/* World-space bounds of a voxel (padded for rounding). */
void sdf_voxel_bounds(const shape *sh, uint32_t voxel, vec3 *lo, vec3 *hi);

/* The first root in (tmin, tmax) of the trilinear interpolant of voxel
 * `voxel` along the world ray o + t d, the exact root of the cubic the
 * interpolant becomes along the ray (found in double precision between the
 * cubic's turning points, so that a ray grazing the surface inside the voxel
 * finds both crossings). */
bool sdf_intersect(const shape *sh, uint32_t voxel, vec3 o, vec3 d, float tmin, float tmax, float *t);

/* The field at object-space point p (the global interpolant, p clamped to
 * [0, 1]^3) and its object-space gradient in voxel `voxel` (the voxel's
 * patch, extended beyond it). For tests and the boundary code. */
float sdf_field(const shape *sh, vec3 p);
vec3 sdf_voxel_gradient(const shape *sh, uint32_t voxel, vec3 p);

/* The hit at world point p (on the surface: a boundary point) of voxel
 * `voxel`, as sdf_fill_hit would make it; shape index si. */
void sdf_point_hit(const shape *sh, int32_t si, uint32_t voxel, vec3 p, surface_hit *h);

#endif
