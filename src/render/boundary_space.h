/* The boundary sample space of DESIGN.md section 3.1: every shape maps
 * u in [0,1)^3 to a boundary sample (x_b, d) with a known density, and
 * back. Meshes: candidate edges of the welded topology (open boundaries and
 * non-coplanar interior edges; concave edges of closed meshes left out),
 * u.x picks an edge in proportion to its length and, rescaled, the point
 * along it; (u.y, u.z) encode d as a uniform world-space sphere direction
 * (guided) or uniformly within the edge's silhouette lunes (unguided).
 * Spheres (interior term): (u.y, u.z) a uniform point on the surface, u.x
 * the tangent angle. The scene level concatenates shapes along u.x in
 * proportion to per-shape weights, then (per shape) its own coordinate.
 * Built per render from the committed scene; read-only during the passes. */
#ifndef PN_RENDER_BOUNDARY_SPACE_H
#define PN_RENDER_BOUNDARY_SPACE_H

#include "core/error.h"
#include "math/distrib.h"
#include "scene/scene.h"

/* One candidate edge of a mesh. */
typedef struct bedge {
    uint32_t a, b;          /* vertex ids (as in the mesh's faces) of the two ends, from face f0 */
    uint32_t f0, f1;        /* adjacent faces (f1 = UINT32_MAX: open boundary) */
    vec3 n0, n1;            /* unit face normals of f0, f1 (n1 = 0 for open boundaries) */
    float length;
    float lune;             /* solid angle of the silhouette directions (4 alpha; 4 pi when open) */
    uint8_t corner0[2];     /* corner slots (0..2) of a and b in face f0 */
    uint8_t corner1[2];     /* the same in f1 (0 when open) */
} bedge;

typedef struct bshape {
    int32_t shape;          /* index into scene.shapes */
    shape_kind kind;
    bedge *edges;           /* meshes */
    uint32_t edge_count;
    distrib1d edge_distrib; /* by length */
    float total_length;
    float weight;           /* probability of this shape along u.x */
} bshape;

typedef struct boundary_space {
    bshape *shapes;
    uint32_t count;
    float *cdf;             /* count + 1 entries over the shapes' weights */
} boundary_space;

/* Which direction encoding the mesh coordinates (u.y, u.z) use. */
typedef enum bdir_mode { BDIR_SPHERE, BDIR_LUNE } bdir_mode;

/* A boundary sample. */
typedef struct bsample {
    bool valid;             /* false: zero-weight sample (degenerate or outside a lune/validity) */
    int32_t shape;          /* the occluder (scene shape index) */
    uint32_t bshape;        /* index into boundary_space.shapes */
    vec3 xb;                /* point on the silhouette */
    vec3 d;                 /* unit direction from the sensor side through xb into the background */
    vec3 nb;                /* unit boundary normal: perpendicular to d (and to the edge), away from the occluder */
    float pdf;              /* density of (xb, d): per length per steradian (edges), per area per radian (spheres),
                               including the shape's selection probability */
    float geom;             /* sin(phi) = |t x d| for edges; |kappa| = 1/r for spheres */
    /* meshes: the edge and where on it */
    uint32_t edge;
    float s;                /* xb = (1 - s) p_a + s p_b */
    uint32_t face;          /* the adjacent face seen from the sensor side (its normal faces -d), for shading */
    vec2 bary;              /* barycentrics of xb on `face` (of its 2nd and 3rd vertices) */
} bsample;

/* Builds the space over every shape of s (static shapes included: their
 * silhouettes move relative to moving receivers). Shape weights: total
 * candidate edge length for meshes, 2 pi r for spheres, normalised.
 * Zero-length edges are skipped. */
pn_status boundary_space_build(boundary_space *bs, const scene *s, errbuf *err);
void boundary_space_free(boundary_space *bs);

/* u -> sample (sets valid = false for zero-density points). */
void boundary_sample_eval(const boundary_space *bs, const scene *s, float u0, float u1, float u2, bdir_mode mode,
                          bsample *out);
/* The inverse for guiding: the u of a sample given its shape, edge (meshes),
 * position and direction. Returns false when the sample has no preimage
 * (e.g. a direction outside every lune in BDIR_LUNE mode). */
bool boundary_sample_invert(const boundary_space *bs, const scene *s, const bsample *smp, bdir_mode mode, float u[3]);
/* Density of `smp` under `mode` (the same as boundary_sample_eval reports). */
float boundary_sample_pdf(const boundary_space *bs, const scene *s, const bsample *smp, bdir_mode mode);

#endif
