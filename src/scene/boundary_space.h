/* The boundary sample space of DESIGN.md section 3.1: every shape maps
 * u in [0,1)^3 to a boundary sample (x_b, d) with a known density, and
 * back. The scene level concatenates shapes along u.x in proportion to
 * per-shape weights; inside its slab each shape kind maps its own
 * coordinate and (u.y, u.z) (shapes/shape_boundary.h: mesh edges by length
 * with sphere or lune directions, sphere surfaces by area and tangent
 * angle). Built from the committed scene; read-only during the passes. */
#ifndef PN_SCENE_BOUNDARY_SPACE_H
#define PN_SCENE_BOUNDARY_SPACE_H

#include "core/error.h"
#include "scene/scene.h"
#include "shapes/shape_boundary.h"

typedef struct boundary_space {
    bshape *shapes;
    uint32_t count;
    float *cdf;             /* count + 1 entries over the shapes' weights */
} boundary_space;

/* Builds the space over every shape of s (static shapes included: their
 * silhouettes move relative to moving receivers). Shape weights: total
 * candidate edge length for meshes, 2 pi r for spheres, normalised; shapes
 * of weight 0 are left out. */
pn_status boundary_space_build(boundary_space *bs, const scene *s, errbuf *err);
void boundary_space_free(boundary_space *bs);

/* u -> sample (sets valid = false for zero-density points). */
void boundary_sample_eval(const boundary_space *bs, const scene *s, float u0, float u1, float u2, bdir_mode mode,
                          bsample *out);
/* The inverse for guiding: the u of a sample given its shape, its payload
 * (a mesh's edge), position and direction. Returns false when the sample
 * has no preimage (e.g. a direction outside every lune in BDIR_LUNE mode). */
bool boundary_sample_invert(const boundary_space *bs, const scene *s, const bsample *smp, bdir_mode mode, float u[3]);
/* Density of `smp` under `mode` (the same as boundary_sample_eval reports). */
float boundary_sample_pdf(const boundary_space *bs, const scene *s, const bsample *smp, bdir_mode mode);

#endif
