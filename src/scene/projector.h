/* The projector of projective sampling (Zhang, Roussel, Jakob 2023;
 * DESIGN.md section 3.4): per-shape projection data over the boundary
 * sample space (meshes: face adjacency across the welded topology), built
 * at commit when the integrator's guiding uses projected samples, and the
 * projection of one seed segment onto a nearby silhouette. The seed paths
 * that feed it are render/projection.h. */
#ifndef PN_SCENE_PROJECTOR_H
#define PN_SCENE_PROJECTOR_H

#include "math/rng.h"
#include "scene/boundary_space.h"
#include "shapes/shape.h"

typedef struct projector {
    const boundary_space *bs;
    const scene *s;
    proj_shape *shapes;      /* per boundary-space shape: its kind's projection data */
    int32_t *bshape_of;      /* scene shape -> boundary-space shape, or -1 */
    proj_mode mode;          /* from s->integrator.proj_mode */
    int walk_steps;          /* steps of each walk before giving up (s->integrator.proj_walk_steps; the paper's 30);
                                0 checks the start face only */
} projector;

/* Builds each shape's projection data (meshes: face adjacency), reading the
 * mode and walk length from s->integrator. Errors: PN_ERROR_OUT_OF_MEMORY,
 * PN_ERROR_INTERNAL (a mesh without its committed topology). */
pn_status projector_build(projector *p, const boundary_space *bs, const scene *s, errbuf *err);
void projector_free(projector *p);

/* Projects the seed x_a -> w whose ray hit h onto a silhouette of h's shape
 * as seen from x_a (shape_project: spheres in closed form, meshes by
 * p->mode: Walk and/or Jump, landing at a uniform point of the first
 * silhouette edge met), completed through the inverse map so that it is
 * exactly a point of the sample space. On success *out is a valid sample
 * (BDIR_SPHERE encoding) and u its coordinates. */
bool project_seed(const projector *p, vec3 xa, vec3 w, const surface_hit *h, rng *r, bsample *out, float u[3]);

#endif
