/* SDF grids (sdfgrid, as Mitsuba 3 reads them): a field given at the points
 * (i, j, k) / (res - 1) of [0, 1]^3 in object space and interpolated
 * trilinearly in each voxel; the surface is the field's zero set, placed in
 * the world by grid_to_world. The ray tracer (accel/embree.c) makes one user
 * primitive per voxel (its index: (z * (ry - 1) + y) * (rx - 1) + x), empty
 * where the voxel's eight corners are all of one strict sign. */
#ifndef PN_SHAPES_SDF_H
#define PN_SHAPES_SDF_H

#include "scene/scene.h"

/* The largest grid side read (points along one axis). */
#define SDF_MAX_RES 2048u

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

#endif
