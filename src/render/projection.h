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
} proj_mesh;

typedef struct projector {
    const boundary_space *bs;
    const scene *s;
    proj_mesh *meshes;       /* per boundary-space shape (unused for spheres) */
    int32_t *bshape_of;      /* scene shape -> boundary-space shape, or -1 */
    int walk_steps;          /* steps of the walk before giving up (the paper walks 30, twice) */
} projector;

pn_status projector_build(projector *p, const boundary_space *bs, const scene *s, errbuf *err);
void projector_free(projector *p);

/* Projects the seed x_a -> w whose ray hit h onto a silhouette of h's shape
 * as seen from x_a: spheres in closed form (the contour point in the plane
 * of the view axis and w), meshes by a walk across faces toward ones seen
 * edge-on from x_a (greedy with random steps), landing at a uniform point
 * of the first silhouette edge met. On success *out is a valid sample (BDIR_SPHERE encoding) and
 * u its coordinates. */
bool project_seed(const projector *p, vec3 xa, vec3 w, const surface_hit *h, rng *r, bsample *out, float u[3]);

#endif
