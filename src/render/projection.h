/* Projective sampling (Zhang, Roussel, Jakob 2023; DESIGN.md section 3.4):
 * ordinary path segments x_a -> (direction w) from the primal pass are
 * projected onto a nearby silhouette as seen from x_a, giving boundary
 * samples where the indirect integrand is likely non-zero; they fill the
 * guiding structure. Their density never enters an estimator, so a
 * projection may be approximate, and may fail (the seed is dropped). */
#ifndef PN_RENDER_PROJECTION_H
#define PN_RENDER_PROJECTION_H

#include "math/rng.h"
#include "render/boundary_space.h"
#include "shapes/shape.h"

typedef struct proj_mesh {
    uint32_t *adj;           /* 3 per face: the face across edge (corner k, k+1), or UINT32_MAX */
    uint32_t *cand;          /* 3 per face: that edge's index among the shape's candidate edges, or UINT32_MAX */
    float extent;            /* bounding-box diagonal: the longest Jump step */
    uint32_t locate_steps;   /* bound on the faces crossed to find where a Jump lands */
} proj_mesh;

typedef struct projector {
    const boundary_space *bs;
    const scene *s;
    proj_mesh *meshes;       /* per boundary-space shape (unused for spheres) */
    int32_t *bshape_of;      /* scene shape -> boundary-space shape, or -1 */
    proj_mode mode;          /* from s->integrator.proj_mode */
    int walk_steps;          /* steps of each walk before giving up (s->integrator.proj_walk_steps; the paper's 30);
                                0 checks the start face only */
} projector;

/* Builds the per-mesh adjacency, reading the mode and walk length from
 * s->integrator (an unknown mode name is PN_ERROR_INVALID_ARGUMENT). */
pn_status projector_build(projector *p, const boundary_space *bs, const scene *s, errbuf *err);
void projector_free(projector *p);

/* Projects the seed x_a -> w whose ray hit h onto a silhouette of h's shape
 * as seen from x_a: spheres in closed form (the contour point in the plane
 * of the view axis and w), meshes by p->mode: Walk (across faces toward
 * ones seen edge-on from x_a, greedy with random steps) and/or Jump
 * (proj_jump), landing at a uniform point of the first silhouette edge met.
 * On success *out is a valid sample (BDIR_SPHERE encoding) and u its
 * coordinates. */
bool project_seed(const projector *p, vec3 xa, vec3 w, const surface_hit *h, rng *r, bsample *out, float u[3]);

/* Segments leaving a receiver within this angle (radians) of the mirror
 * direction are projected from the mirror image of the previous vertex
 * (proj_mirror_viewpoint). bench_boundary at 64 spp, seeds 3-6: 0.03, 0.1 and 0.3
 * within noise of each other on its three scenes. */
#define PROJ_MIRROR_ANGLE 0.1f

/* Where a BSDF-sampled seed segment x_a -> w (w leaving x_a, whose
 * shading normal is n; wi the unit direction from x_a toward the path's
 * previous vertex prev) is better projected from: when w is within
 * PROJ_MIRROR_ANGLE of wi's mirror direction, writes prev's image in x_a's
 * tangent plane to *view and returns true; otherwise the viewpoint stays
 * x_a (false). Projected from x_a, a segment seen in a near-specular
 * receiver turns out of the receiver's lobe (behind a near-mirror the
 * integrand vanishes a few thousandths of a radian away from the mirror
 * direction) and its integrand value is zero; projected from the image, it
 * meets the silhouette as the mirror shows it, and the line from the image
 * to the silhouette point crosses the receiver where the reflection law
 * holds (exactly for a planar receiver). */
bool proj_mirror_viewpoint(vec3 prev, vec3 xa, vec3 n, vec3 wi, vec3 w, vec3 *view);

/* Jump on mesh sh (boundary-space shape bi of p): from the point of face f
 * at barycentrics bary (of its 2nd and 3rd vertices), `steps` Newton steps
 * toward the smooth silhouette g(p) = n(p) . (p - x_a) = 0 of the
 * interpolated vertex normals, each followed by a return onto the mesh
 * (projection.c explains the step). Writes the face and barycentrics where
 * it lands; false when not even the first step is defined (a mesh shaded
 * with face normals, where g has no gradient along a face, or a seed at a
 * stationary point of g). */
bool proj_jump(const projector *p, uint32_t bi, vec3 xa, uint32_t f, vec2 bary, int steps, uint32_t *f_out,
               vec2 *bary_out);

#endif
