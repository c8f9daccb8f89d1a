/* Everything a shape kind provides to the boundary terms (DESIGN.md section
 * 3): its piece of the boundary sample space, its silhouettes seen from the
 * camera, the projection of seeds onto them, the foreground hit on the
 * silhouette primitive, and the motion of the boundary point. src/render/
 * reaches a kind only through the functions below, each a tag + switch
 * over shape_kind without default: (shape_boundary.c), so -Wswitch-enum
 * names every switch that a new kind leaves out.
 *
 * A new shape kind K is its files in src/shapes/ (K.c: hit and its
 * derivative; K_boundary.c: what follows, declared in boundary_kinds.h),
 * plus one line in each switch of shape_boundary.c. Per switch, K provides:
 *   shape_bspace_build / _free       its piece of the sample space and its
 *                                    weight along u.x (0: no boundary)
 *   shape_bspace_sample / _invert    u -> (x_b, d, n_b, geom, pdf, payload)
 *   / _pdf                           in both direction modes, its exact
 *                                    inverse, and the density
 *   shape_silhouette_cap / shape_silhouettes
 *                                    the silhouettes seen from a point (the
 *                                    camera), each weighted by the angle it
 *                                    subtends
 *   shape_silhouette_point           the point at u along one of them, its
 *                                    boundary normal, tangent and length
 *   shape_silhouettes_parallel /     the same two seen along a direction
 *   shape_silhouette_point_parallel  (an orthographic camera)
 *   shape_silhouettes_disk           those seen from some point of a disk
 *                                    (a thin lens)
 *   shape_silhouette_hit             the hit on the silhouette primitive at x_b
 *   shape_is_own_prim                which ray hits are the silhouette's own
 *                                    primitive (visibility tests pass them)
 *   shape_xb_velocity / _adjoint     the tangent of x_b and its transpose
 *   shape_boundary_gaps              the PN_GAP_* cases its terms leave out
 *   shape_proj_build / _free,        projection of a seed onto a nearby
 *   shape_project                    silhouette (section 3.4)
 * (a line may return a constant where the kind has nothing to do: a sphere
 * frees nothing and owns every hit on itself) and, where its samples,
 * pieces or projection data need more than the common fields, a member of
 * the `as` unions below. The boundary normal n_b points away from the
 * occluder; each kind decides it in one place (meshes: mesh_edge_normal). */
#ifndef PN_SHAPES_SHAPE_BOUNDARY_H
#define PN_SHAPES_SHAPE_BOUNDARY_H

#include <math.h>

#include "core/error.h"
#include "math/distrib.h"
#include "math/rng.h"
#include "shapes/shape.h"

/* Which direction encoding a kind's (u.y, u.z) use: a uniform world-space
 * sphere direction (guided), or the kind's own cheaper one (unguided; mesh
 * edges: uniform inside the silhouette lunes). */
typedef enum bdir_mode { BDIR_SPHERE, BDIR_LUNE } bdir_mode;

/* ---- per-kind data ---------------------------------------------------------- */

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

/* A mesh's piece of the sample space: its candidate edges. */
typedef struct mesh_bspace {
    bedge *edges;
    uint32_t edge_count;
    distrib1d edge_distrib; /* by length */
    float total_length;
} mesh_bspace;

/* One shape's piece of the boundary sample space. */
typedef struct bshape {
    int32_t shape;          /* index into scene.shapes */
    shape_kind kind;        /* the key of `as` */
    float weight;           /* probability of this shape along u.x */
    union {
        mesh_bspace mesh;   /* spheres: nothing beyond the shape itself */
        uint32_t curve_items; /* curves: the number of silhouette items (curve_boundary.c) */
        uint32_t sdf_items;   /* SDF grids: an upper bound on their silhouette items (sdf_boundary.c) */
    } as;
} bshape;

/* Where on a mesh a boundary sample lies. */
typedef struct mesh_bpoint {
    uint32_t edge;          /* index into the shape's candidate edges */
    float s;                /* xb = (1 - s) p_a + s p_b */
    uint32_t face;          /* the adjacent face seen from the sensor side (its normal faces -d), for shading */
    vec2 bary;              /* barycentrics of xb on `face` (of its 2nd and 3rd vertices) */
} mesh_bpoint;

/* Where on a curve a boundary sample lies. */
typedef struct curve_bpoint {
    uint32_t seg;           /* the segment */
    float v;                /* its local parameter */
    bool rim;               /* on the rim of an open end (a perimeter sample), else on the tube's contour */
    uint32_t own_lo, own_hi; /* the segments a ray grazing x_b may report (its own and, near its ends, the next) */
} curve_bpoint;

/* Where on an SDF grid a boundary sample lies. */
typedef struct sdf_bpoint {
    uint32_t voxel;         /* the voxel whose patch x_b is on (for a crease: the side facing the sensor) */
    float w[3];             /* x_b in the voxel's local coordinates */
    uint8_t mode;           /* 3: an interior contour point; 0..2: on a voxel face normal to that axis (a crease) */
    uint8_t own_n;          /* the voxels a ray grazing x_b may report (those within 1e-3 of it) */
    uint32_t own[8];
} sdf_bpoint;

/* A boundary sample. */
typedef struct bsample {
    bool valid;             /* false: zero-weight sample (degenerate or outside a lune/validity) */
    int32_t shape;          /* the occluder (scene shape index) */
    uint32_t bshape;        /* index into boundary_space.shapes */
    shape_kind kind;        /* the occluder's kind: the key of `as` */
    vec3 xb;                /* point on the silhouette */
    vec3 d;                 /* unit direction from the sensor side through xb into the background */
    vec3 nb;                /* unit boundary normal: perpendicular to d (and to the edge), away from the occluder */
    float pdf;              /* density of (xb, d): per length per steradian (edges), per area per radian (spheres),
                               including the shape's selection probability */
    float geom;             /* sin(phi) = |t x d| for edges; |kappa| = 1/r for spheres */
    union {
        mesh_bpoint mesh;   /* spheres: nothing */
        curve_bpoint curve;
        sdf_bpoint sdf;
    } as;
} bsample;

/* One silhouette seen from the camera: item indexes the shape's own set
 * (a mesh's candidate edge; 0 for a sphere's contour). */
typedef struct sil_item {
    uint32_t bshape, item;
} sil_item;

/* A mesh's projection data: face adjacency over the welded topology. */
typedef struct proj_mesh {
    uint32_t *adj;           /* 3 per face: the face across edge (corner k, k+1), or UINT32_MAX */
    uint32_t *cand;          /* 3 per face: that edge's index among the shape's candidate edges, or UINT32_MAX */
    float extent;            /* bounding-box diagonal: the longest Jump step */
    uint32_t locate_steps;   /* bound on the faces crossed to find where a Jump lands */
} proj_mesh;

/* One shape's projection data (keyed by its bshape's kind). */
typedef struct proj_shape {
    union {
        proj_mesh mesh;      /* spheres: nothing */
    } as;
} proj_shape;

/* u in [0, 1) whatever comes in (NaN included). */
static inline float bspace_clamp_u(float u)
{
    if (!(u > 0.0f)) return 0.0f;
    return u >= 1.0f ? 0x1.fffffep-1f : u;
}

/* x in [lo, hi) of a slab from the rescaled r in [0, 1): lo + r (hi - lo),
 * kept below hi so that the forward map picks the same slab. */
static inline float bspace_unscale(float lo, float hi, float r)
{
    float x = lo + r * (hi - lo);
    float top = nextafterf(hi, lo);
    if (x > top) x = top;
    return x < lo ? lo : x;
}

/* ---- the dispatch (shape_boundary.c) ---------------------------------------- */

/* Builds b's per-kind data for shape sh (b->shape and b->kind set by the
 * caller) and writes its weight along u.x to *weight (0: the shape has no
 * boundary; b then holds nothing to free). Static shapes count too: their
 * silhouettes move relative to moving receivers. */
pn_status shape_bspace_build(bshape *b, const shape *sh, double *weight, errbuf *err);
void shape_bspace_free(bshape *b);

/* u -> sample: us is the shape's own coordinate (u.x rescaled inside its
 * slab), u1, u2 in [0, 1). out arrives zeroed with shape, bshape and kind
 * set; sets valid = false for zero-density points. */
void shape_bspace_sample(const shape *sh, const bshape *b, float us, float u1, float u2, bdir_mode mode,
                         bsample *out);
/* The inverse: *us and u[1], u[2] of smp (unit direction d, finite xb);
 * false when smp has no preimage (e.g. a direction outside every lune in
 * BDIR_LUNE mode). */
bool shape_bspace_invert(const shape *sh, const bshape *b, const bsample *smp, vec3 d, bdir_mode mode, float *us,
                         float u[3]);
/* Density of smp with unit direction d under mode, as shape_bspace_sample reports it. */
float shape_bspace_pdf(const shape *sh, const bshape *b, const bsample *smp, vec3 d, bdir_mode mode);

/* The pieces of b's own coordinate us (u.x rescaled inside its slab), for
 * guides kept from one commit to the next (render/boundary.h): returns the
 * extents cdf[0..*n] of *n pieces, piece i over [cdf[i], cdf[i+1]), or NULL
 * for a single piece over [0, 1). Each piece maps linearly onto a part of
 * the shape that stays the same while its topology does (a mesh's candidate
 * edge: us within the piece is the position along the edge; its key is
 * its first face and the corner opposite it in that face), known by
 * shape_bspace_piece_key, a number below *key_bound. */
const float *shape_bspace_pieces(const shape *sh, const bshape *b, uint32_t *n, uint32_t *key_bound);
uint32_t shape_bspace_piece_key(const bshape *b, uint32_t i);

/* An upper bound on the silhouette items of b seen from any point. */
uint32_t shape_silhouette_cap(const bshape *b);
/* The silhouettes of b (bshape index bi) seen from c: writes items and
 * their subtended angles (> 0) and returns how many. */
uint32_t shape_silhouettes(const shape *sh, const bshape *b, uint32_t bi, vec3 c, sil_item *out, float *angle);
/* The point at u in [0, 1) along silhouette `item` of b seen from c: fills
 * xb, d = normalize(xb - c), nb and the payload of *out (arriving zeroed,
 * shape, bshape and kind set), the unit tangent *t of the curve there and
 * the curve's length *len. False when it is not a silhouette for d or the
 * normal is not defined. */
bool shape_silhouette_point(const shape *sh, const bshape *b, uint32_t item, vec3 c, float u, bsample *out, vec3 *t,
                            float *len);
/* The same two for parallel views along unit direction dir (an
 * orthographic camera): the silhouettes where rays along dir graze the
 * shape, each weighted by its length across dir (> 0), and the point at u
 * along one of them, with d = dir. */
uint32_t shape_silhouettes_parallel(const shape *sh, const bshape *b, uint32_t bi, vec3 dir, sil_item *out,
                                    float *len);
/* Whether sh's kind has shape_silhouettes_parallel and _disk, the
 * silhouettes of the orthographic and thinlens sensors (curves: not yet; a
 * primary term through those sensors fails for them). */
bool shape_has_sensor_silhouettes(const shape *sh);
/* Every silhouette of b seen from some point of the disk of centre c,
 * unit normal axis and radius a (a thin lens; a superset is allowed), each
 * weighted by a positive number (the angle it subtends at c); the point
 * along one of them seen from a given point of the disk is
 * shape_silhouette_point's, which fails where it is not a silhouette from
 * there. */
uint32_t shape_silhouettes_disk(const shape *sh, const bshape *b, uint32_t bi, vec3 c, vec3 axis, float a,
                                sil_item *out, float *weight);
bool shape_silhouette_point_parallel(const shape *sh, const bshape *b, uint32_t item, vec3 dir, float u, bsample *out,
                                     vec3 *t, float *len);

/* The surface interaction on the silhouette primitive at smp's x_b, seen
 * along smp's d (its shading normal as the primitive gives it). */
void shape_silhouette_hit(const shape *sh, const bsample *smp, surface_hit *h);
/* Whether primitive prim of the occluder is the silhouette's own (a mesh
 * edge's two faces; the whole sphere): a ray along the boundary segment
 * meets it only at x_b, where the hit's distance is ill-conditioned. */
bool shape_is_own_prim(const bshape *b, const bsample *smp, uint32_t prim);

/* Velocity of x_b along the shape's tangent st (forward mode). */
vec3 shape_xb_velocity(const shape *sh, const bshape *b, const bsample *smp, const shape_tangent *st);
/* Its transpose: the adjoint g of x_b onto g's buffers (accumulated). */
void shape_xb_adjoint(const shape *sh, const bshape *b, const bsample *smp, vec3 g, const shape_grad *sg);

/* PN_GAP_* bits of what the boundary terms do not cover on sh
 * (PN_GAP_POINT_SHADOWS: its silhouettes cast no delta-light shadow term;
 * it counts only in scenes with such a light). */
uint32_t shape_boundary_gaps(const shape *sh);

/* Builds / frees b's projection data in *ps (arriving zeroed). */
pn_status shape_proj_build(proj_shape *ps, const bshape *b, const shape *sh, errbuf *err);
void shape_proj_free(proj_shape *ps, const bshape *b);
/* Projects the seed x_a -> w whose ray hit h (on sh) onto a silhouette of
 * sh as seen from x_a; meshes follow mode and walk_steps. On success *out
 * holds x_b, d and the payload of a sample that the caller completes
 * through the inverse map. */
bool shape_project(const shape *sh, const bshape *b, const proj_shape *ps, proj_mode mode,
                   int walk_steps, vec3 xa, vec3 w, const surface_hit *h, rng *r, bsample *out);

#endif
