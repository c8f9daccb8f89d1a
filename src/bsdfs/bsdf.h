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
#include "textures/texture.h"

typedef struct bsdf_closure {
    bsdf_kind kind;
    bool twosided;
    vec3 reflectance;            /* diffuse reflectance (diffuse, plastic) */
    vec3 specular_reflectance;
    vec3 specular_transmittance;
    float alpha;                 /* microfacet roughness (alpha_u when anisotropic) */
    float alpha_v;               /* roughconductor: roughness along the frame's t axis (anisotropic) */
    bool anisotropic;            /* the value depends on the frame's tangent (see bsdf_eval_d) */
    microfacet_kind distribution;
    bool sample_visible;
    vec3 eta, k;                 /* conductors (eta = k = 0: perfect mirror) */
    float eta_rel;               /* dielectrics, plastic: int_ior / ext_ior */
    bool nonlinear;
    const float *rough_t;        /* roughplastic: the bsdf's transmittance table (borrowed) */
    float rough_fdr_int;         /* roughplastic: internal diffuse reflectance */
    int32_t index;               /* the bsdf it was resolved from (index into scene.bsdfs; -1: none) */
    /* blendbsdf: the share of its second bsdf, and what resolving the two
     * nested bsdfs needs (they are resolved where they are evaluated) */
    float weight;
    bool weight_clipped;         /* the weight was clipped to 0 or 1 (its derivative is zero) */
    const scene *scene;
    tex_point at;                /* where its textures (and its nested bsdfs') are looked up */
    /* normalmap, bumpmap (top level only): the unperturbed shading normal,
     * on the viewer's side for a twosided one, in the perturbed frame the
     * closure is evaluated in (bsdf_at_hit), and use_shadowing_function */
    vec3 base_n;
    bool shadowing;
} bsdf_closure;

typedef struct bsdf_sample_rec {
    vec3 wo;          /* sampled direction, local frame */
    float pdf;        /* solid-angle density; for a delta lobe, its discrete probability */
    vec3 weight;      /* f * |cos theta_o| / pdf */
    float eta;        /* relative IOR crossed (1 for reflection) */
    bool delta;       /* sampled a specular (Dirac) lobe */
    uint32_t choice;  /* blendbsdf: bit d set when the second nested bsdf was chosen at nesting depth d */
} bsdf_sample_rec;

/* Deepest nesting of blendbsdfs (the loader refuses deeper ones). */
#define PN_MAX_BSDF_NESTING 8

/* Computes the data a kind derives from its parameters once rather than at
 * every hit (roughplastic's coating tables, from alpha, the distribution and
 * the IORs); the loader calls it, and it must run again when they change. */
void bsdf_precompute(bsdf *b);
/* Looks up the textured parameters of b at surface uv (mesh attributes
 * are black: they need bsdf_resolve_at)... */
bsdf_closure bsdf_resolve(const scene *s, const bsdf *b, vec2 uv);
/* ...or at a lookup point. A normalmap or bumpmap closure is complete only
 * from bsdf_at_hit (bsdfs/frame.h), which places it in its perturbed frame. */
bsdf_closure bsdf_resolve_at(const scene *s, const bsdf *b, const tex_point *at);
/* f(wi, wo) |cos theta_o| for the non-delta lobes. */
vec3 bsdf_eval(const bsdf_closure *c, vec3 wi, vec3 wo);
/* Solid-angle density of bsdf_sample producing wo (non-delta lobes only). */
float bsdf_pdf(const bsdf_closure *c, vec3 wi, vec3 wo);
/* Samples wo given wi with u1 (lobe choice) and u2. Returns false (and a
 * zero record) when no direction could be produced. */
bool bsdf_sample(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out);
/* Antithetic pairs (the derivative passes' `antithetic` integrator
 * property): true when c's kind draws them, the rough dielectric only, whose
 * narrow lobes make the continuous derivative's samples a dipole (the
 * BSDF's change under a turning normal is odd about the lobe's centre). */
bool bsdf_has_pair(const bsdf_closure *c);
/* For such a kind, two samples from one (u1, u2): out[0] is bsdf_sample's
 * (bit for bit), out[1] its mirror image about the normal; each sample's
 * weight times share[k] (share[0] + share[1] = 1), summed over the pair, is
 * an unbiased estimate. ok[k] is false (and out[k] a zero record) where a
 * sample could not be produced. */
void bsdf_sample_pair(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec out[2], float share[2],
                      bool ok[2]);
/* For such a kind, the mirror image of bsdf_sample's sample for the same
 * (u1, u2): an ordinary unbiased sample (its weight allows for the density
 * it was drawn with; its pdf is bsdf_pdf's, for MIS) whose BSDF change is
 * about opposite to that of bsdf_sample's. The second branch of a pair
 * draws these past its split, so the branches' later vertices pair too. */
bool bsdf_sample_mirrored(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out);
/* True when the BSDF has a non-delta component (so emitter sampling helps). */
bool bsdf_has_smooth(const bsdf_closure *c);

/* ---- derivatives ---------------------------------------------------------
 * An isotropic BSDF value f(wi, wo)|cos_o| depends on the directions only
 * through cos_i = wi.z, cos_o = wo.z and cos_io = dot(wi, wo), taken here as
 * independent coordinates (so a rotating shading frame with fixed world
 * directions changes cos_i and cos_o, a moving point light changes cos_o
 * and cos_io). An anisotropic one (microfacets with alpha_u != alpha_v)
 * depends in addition on tan_i = wi.x and tan_o = wo.x, the directions'
 * components along the frame's unit tangent s: the t components enter only
 * squared, as 1 - x^2 - z^2, so these five coordinates determine the value,
 * and a frame turning about the normal changes tan_i and tan_o only. The
 * frame's tangent then follows the surface (bsdfs/frame.h). bsdf_eval_d
 * holds the Jacobian of the RGB value: for the
 * coordinates and alpha, d value_c / d x for each channel c; for the RGB
 * parameters, d value_c / d param_c (the value's channel c depends on the
 * parameter's channel c only). It is assigned, not accumulated. */
typedef struct bsdf_eval_d {
    vec3 cos_i, cos_o, cos_io;
    vec3 reflectance, specular_reflectance, specular_transmittance;
    vec3 alpha;
    vec3 eta, k;
    vec3 tan_i, tan_o;           /* anisotropic kinds only; zero otherwise */
    vec3 alpha_v;
    vec3 weight;                 /* blendbsdf: d value / d weight */
    /* normalmap, bumpmap: d value / d cos_ob and d value / d cos_nb, with
     * cos_ob = wo . n_b and cos_nb = n . n_b the outgoing direction's and the
     * perturbed normal n's cosines to the unperturbed normal n_b
     * (bsdf_closure.base_n); for a delta lobe, cos_ob's partial is taken with
     * wo as a coordinate of its own (its motion is the caller's) */
    vec3 cos_ob, cos_nb;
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

/* ---- nested BSDFs -----------------------------------------------------------
 * A blendbsdf's value is (1 - w) f_0 + w f_1 of its nested bsdfs (a mask's
 * o f_0 plus its pass-through, with d->weight its opacity's partial), whose
 * parameters are other bsdfs' parameters. For a blend, d_bsdf_eval and
 * d_bsdf_delta fill the coordinates' partials and d->weight only; the
 * visitors below hand out every node's own partials instead: fn(ctx, node,
 * d) for each node of the tree (the closure itself when it is no blend),
 * d holding the node's parameters' partials of the top value, scaled by
 * the blend weights above it, and, for leaves, their coordinates' partials
 * in the caller's frame (the sum over the nodes is the top value's
 * Jacobian). Both return the top value. */
typedef void (*bsdf_partials_fn)(void *ctx, const bsdf_closure *node, const bsdf_eval_d *d);
/* True when b is, or nests (blendbsdf, mask, normalmap, bumpmap), a bsdf of `kind`. */
bool bsdf_tree_has(const scene *s, const bsdf *b, bsdf_kind kind);
vec3 d_bsdf_eval_visit(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_partials_fn fn, void *ctx);
vec3 d_bsdf_delta_visit(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_partials_fn fn, void *ctx);

#endif
