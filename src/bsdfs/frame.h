/* The shading frame a BSDF is evaluated in, and its derivatives. Isotropic
 * BSDFs take any frame about the shading normal (frame_from_normal); those
 * whose value depends on the tangent (bsdf_uses_tangent) take Mitsuba 3's:
 * s = dp/du orthogonalised against the shading normal n and normalised,
 * t = n x s, with dp/du of the surface's uv parameterisation (meshes: of
 * the triangle's positions and texture coordinates, or dp/db1 = p1 - p0
 * without them; spheres: the azimuth's direction (-l.y, l.x, 0) of the
 * local point l). Where dp/du is degenerate (zero, or along n) the frame
 * falls back to frame_from_normal(n), as Mitsuba's coordinate_system.
 *
 * The frame's tangent s is a smooth function of n, of the triangle's
 * vertices and texture coordinates (meshes) or of the hit point and the
 * centre (spheres); the functions below carry its derivatives, so that the
 * derivative passes follow an anisotropic highlight as the mesh moves. */
#ifndef PN_BSDFS_FRAME_H
#define PN_BSDFS_FRAME_H

#include "math/vec.h"
#include "scene/scene.h"
#include "shapes/shape.h"

/* True when b's value depends on the frame's tangent (anisotropic
 * roughness, also nested in a blendbsdf of s). */
bool bsdf_uses_tangent(const scene *s, const bsdf *b);

/* The frame b is evaluated in at hit h of shape s->shapes[h->shape]. */
frame bsdf_shading_frame(const scene *s, const bsdf *b, const surface_hit *h);

/* b resolved at hit h for a viewer in direction wi (world, unit, away from
 * the surface): its closure in *c (textures and mesh attributes looked up at
 * h) and the frame it is evaluated in: bsdf_shading_frame's, or for a
 * normalmap or bumpmap the perturbed frame (normalmap.c), whose closure
 * then holds the unperturbed normal. */
struct bsdf_closure;
frame bsdf_at_hit(const scene *s, const bsdf *b, const surface_hit *h, vec3 wi, struct bsdf_closure *c);

/* Tangent (forward mode) of the frame's s for bsdf_uses_tangent(b), given
 * the tangents of the shading normal (ns_dot) and of the hit point (p_dot)
 * and the shape's parameter tangents st (NULL: none); zero otherwise. */
vec3 bsdf_shading_tangent_dot(const scene *s, const bsdf *b, const surface_hit *h, vec3 ns_dot, vec3 p_dot,
                              const shape_tangent *st);

/* Reverse mode of the frame's s: for s_bar, the adjoint of s, accumulates
 * into *ns_bar, into *p_bar (the hit point's adjoint: spheres) and into g
 * (mesh positions and texture coordinates, a sphere's centre). Does nothing
 * unless bsdf_uses_tangent(b). */
void d_bsdf_shading_tangent(const scene *s, const bsdf *b, const surface_hit *h, vec3 s_bar, vec3 *ns_bar,
                            vec3 *p_bar, const shape_grad *g);

/* ---- the perturbed normal of normalmap and bumpmap ----------------------
 * The frame bsdf_at_hit gives a normalmap or bumpmap has the perturbed
 * normal m, a smooth function of the unperturbed shading normal (and the
 * tangent frame about it), the lookup's uv, the perturbing texture's texels,
 * the bump scale and (bump maps) the triangle's vertices and texture
 * coordinates; the choices that Mitsuba makes from the directions (the flip
 * of invalid normals, the twosided mirror image) are held as they are. For
 * other bsdfs m is the shading normal itself. */
typedef struct frame_motion {
    const shape_tangent *st;   /* the hit shape's parameter tangents (NULL: none) */
    vec3 ns_dot, p_dot;        /* of the hit's shading normal and point */
    vec2 uv_dot;               /* of its uv */
    const float *tex_dot;      /* of the perturbing texture's texels (NULL: fixed) */
    float scale_dot;           /* bumpmap: of its scale */
} frame_motion;
vec3 bsdf_frame_normal_dot(const scene *s, const bsdf *b, const surface_hit *h, vec3 wi, const frame_motion *fm);

typedef struct frame_grad {
    const shape_grad *g;       /* the hit shape's gradient buffers */
    float *tex;                /* the perturbing texture's texels' gradient (NULL: none) */
    float *scale;              /* bumpmap: its scale's (NULL: none) */
} frame_grad;
/* m_bar, the adjoint of m, onto *ns_bar, *p_bar, *uv_bar and fg (+=). */
void d_bsdf_frame_normal(const scene *s, const bsdf *b, const surface_hit *h, vec3 wi, vec3 m_bar,
                         const frame_grad *fg, vec3 *ns_bar, vec3 *p_bar, vec2 *uv_bar);
/* The unperturbed normal n_b of a normalmap or bumpmap in world space (the
 * shading normal, turned to the viewer for a twosided one seen from below;
 * its tangent is +-ns_dot likewise); zero for other bsdfs. */
vec3 bsdf_base_normal(const scene *s, const bsdf *b, const surface_hit *h, vec3 wi);

#endif
