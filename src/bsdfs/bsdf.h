/* The BSDF interface used by the integrators. A bsdf (scene data) is first
 * resolved at a hit point into a bsdf_closure (textures looked up); eval,
 * pdf and sample then work in the local shading frame (z = shading normal).
 *
 * Conventions (Mitsuba's): wi points toward the previous path vertex (the
 * viewer), wo toward the next (the light); both unit, both pointing away from
 * the surface. eval returns f(wi, wo) * |cos theta_o|. sample returns the
 * weight f * |cos theta_o| / pdf. Non-twosided opaque BSDFs are black when
 * seen from below (wi.z <= 0); twosided ones mirror both directions to the
 * upper side. Dielectrics are two-sided by nature.
 *
 * Each kind lives in its own file; the switch here dispatches on the kind. */
#ifndef PN_BSDFS_BSDF_H
#define PN_BSDFS_BSDF_H

#include "scene/scene.h"

typedef struct bsdf_closure {
    bsdf_kind kind;
    bool twosided;
    vec3 reflectance;            /* diffuse reflectance (diffuse, plastic) */
    vec3 specular_reflectance;
    vec3 specular_transmittance;
    float alpha;                 /* microfacet roughness */
    microfacet_kind distribution;
    bool sample_visible;
    vec3 eta, k;                 /* conductors (eta = k = 0: perfect mirror) */
    float eta_rel;               /* dielectrics, plastic: int_ior / ext_ior */
    bool nonlinear;
} bsdf_closure;

typedef struct bsdf_sample_rec {
    vec3 wo;          /* sampled direction, local frame */
    float pdf;        /* solid-angle density; for a delta lobe, its discrete probability */
    vec3 weight;      /* f * |cos theta_o| / pdf */
    float eta;        /* relative IOR crossed (1 for reflection) */
    bool delta;       /* sampled a specular (Dirac) lobe */
} bsdf_sample_rec;

/* Looks up the textured parameters of b at surface uv. */
bsdf_closure bsdf_resolve(const scene *s, const bsdf *b, vec2 uv);
/* f(wi, wo) |cos theta_o| for the non-delta lobes. */
vec3 bsdf_eval(const bsdf_closure *c, vec3 wi, vec3 wo);
/* Solid-angle density of bsdf_sample producing wo (non-delta lobes only). */
float bsdf_pdf(const bsdf_closure *c, vec3 wi, vec3 wo);
/* Samples wo given wi with u1 (lobe choice) and u2. Returns false (and a
 * zero record) when no direction could be produced. */
bool bsdf_sample(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out);
/* True when the BSDF has a non-delta component (so emitter sampling helps). */
bool bsdf_has_smooth(const bsdf_closure *c);

#endif
