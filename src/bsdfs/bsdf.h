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
    const float *rough_t;        /* roughplastic: the bsdf's transmittance table (borrowed) */
    float rough_fdr_int;         /* roughplastic: internal diffuse reflectance */
} bsdf_closure;

typedef struct bsdf_sample_rec {
    vec3 wo;          /* sampled direction, local frame */
    float pdf;        /* solid-angle density; for a delta lobe, its discrete probability */
    vec3 weight;      /* f * |cos theta_o| / pdf */
    float eta;        /* relative IOR crossed (1 for reflection) */
    bool delta;       /* sampled a specular (Dirac) lobe */
} bsdf_sample_rec;

/* Computes the data a kind derives from its parameters once rather than at
 * every hit (roughplastic's coating tables, from alpha, the distribution and
 * the IORs); the loader calls it, and it must run again when they change. */
void bsdf_precompute(bsdf *b);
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

/* ---- derivatives ---------------------------------------------------------
 * An isotropic BSDF value f(wi, wo)|cos_o| depends on the directions only
 * through cos_i = wi.z, cos_o = wo.z and cos_io = dot(wi, wo), taken here as
 * independent coordinates (so a rotating shading frame with fixed world
 * directions changes cos_i and cos_o, a moving point light changes cos_o
 * and cos_io). bsdf_eval_d holds the Jacobian of the RGB value: for the
 * coordinates and alpha, d value_c / d x for each channel c; for the RGB
 * parameters, d value_c / d param_c (the value's channel c depends on the
 * parameter's channel c only). It is assigned, not accumulated. */
typedef struct bsdf_eval_d {
    vec3 cos_i, cos_o, cos_io;
    vec3 reflectance, specular_reflectance, specular_transmittance;
    vec3 alpha;
    vec3 eta, k;
} bsdf_eval_d;

/* Returns bsdf_eval(c, wi, wo) and fills *d. Partials that would overflow
 * float (only at near-Dirac peaks of alpha ~ 1e-4 lobes whose value itself
 * reaches ~1e18) come back as 0, never inf or NaN. */
vec3 d_bsdf_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d);

/* For a delta sample `rec` drawn by bsdf_sample(c, wi, ...): returns the
 * lobe's value (rec->weight * rec->pdf, i.e. f|cos| integrated over the
 * Dirac) and fills *d with its derivatives with respect to cos_i (the
 * outgoing direction follows the normal, so cos_o and cos_io are functions
 * of cos_i and folded in; d->cos_o = d->cos_io = 0) and the parameters. */
vec3 d_bsdf_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_eval_d *d);

#endif
