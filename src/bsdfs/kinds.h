/* Per-kind BSDF functions behind the dispatch in bsdf.c. They see wi already
 * mirrored to the upper side for twosided opaque materials; the dispatcher
 * zeroes the sample record before calling a kind's sample, so a kind only
 * fills it on success. Likewise it zeroes the bsdf_eval_d before a kind's
 * d_ function, which fills only the partials that can be nonzero, and
 * undoes the mirroring of the cosines' partials. Internal to src/bsdfs (and
 * the tests). */
#ifndef PN_BSDFS_KINDS_H
#define PN_BSDFS_KINDS_H

#include "bsdfs/bsdf.h"

/* diffuse.c: Lambertian reflection, cosine-weighted sampling. */
vec3 diffuse_eval(const bsdf_closure *c, vec3 wi, vec3 wo);
vec3 d_diffuse_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d);
float diffuse_pdf(const bsdf_closure *c, vec3 wi, vec3 wo);
bool diffuse_sample(const bsdf_closure *c, vec3 wi, vec2 u2, bsdf_sample_rec *out);

/* conductor.c: smooth mirror with conductor Fresnel (delta only). */
bool conductor_sample(const bsdf_closure *c, vec3 wi, bsdf_sample_rec *out);
vec3 d_conductor_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_eval_d *d);

/* roughconductor.c: microfacet reflection with conductor Fresnel. */
vec3 roughconductor_eval(const bsdf_closure *c, vec3 wi, vec3 wo);
vec3 d_roughconductor_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d);
float roughconductor_pdf(const bsdf_closure *c, vec3 wi, vec3 wo);
bool roughconductor_sample(const bsdf_closure *c, vec3 wi, vec2 u2, bsdf_sample_rec *out);

/* dielectric.c: smooth interface, delta reflection and refraction. */
bool dielectric_sample(const bsdf_closure *c, vec3 wi, float u1, bsdf_sample_rec *out);
vec3 d_dielectric_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_eval_d *d);

/* thindielectric.c: a thin slab, delta reflection and straight transmission. */
bool thindielectric_sample(const bsdf_closure *c, vec3 wi, float u1, bsdf_sample_rec *out);
vec3 d_thindielectric_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_eval_d *d);

/* roughdielectric.c: Walter et al. 2007 rough interface. */
vec3 roughdielectric_eval(const bsdf_closure *c, vec3 wi, vec3 wo);
vec3 d_roughdielectric_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d);
float roughdielectric_pdf(const bsdf_closure *c, vec3 wi, vec3 wo);
bool roughdielectric_sample(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out);
/* An antithetic pair from one (u1, u2): roughdielectric_sample's sample and
 * the one of its microfacet normal turned by pi about the normal, with their
 * shares (summing to 1); a false ok[k] leaves out[k] unset. */
bool roughdielectric_sample_pair(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec out[2],
                                 float share[2], bool ok[2]);
/* The sample of the normal turned by pi (where the density there is within a
 * factor 2), weighted for the density it was drawn with. */
bool roughdielectric_sample_mirrored(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out);

/* plastic.c: smooth dielectric coating over a diffuse base. */
vec3 plastic_eval(const bsdf_closure *c, vec3 wi, vec3 wo);
vec3 d_plastic_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d);
float plastic_pdf(const bsdf_closure *c, vec3 wi, vec3 wo);
bool plastic_sample(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out);
vec3 d_plastic_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_eval_d *d);
/* The plastics' share of the specular lobe in their lobe choice, as
 * Mitsuba's s / (s + d) of the mean specular and diffuse reflectances (of
 * the values at this point; Mitsuba takes whole-texture means, which changes
 * which lobe is sampled, never the estimate's expectation). */
static inline float plastic_specular_weight(const bsdf_closure *c)
{
    float s = v3_avg(c->specular_reflectance), d = v3_avg(c->reflectance);
    return s + d > 0.0f ? s / (s + d) : 0.0f;
}
/* Probability that plastic_sample picks the specular lobe for cos_theta_i. */
float plastic_specular_probability(const bsdf_closure *c, float cos_theta_i);

/* roughplastic.c: rough dielectric coating over a diffuse base (no delta
 * lobe). roughplastic_precompute fills b's coating tables from its alpha,
 * distribution and IORs; it must run whenever they change. */
void roughplastic_precompute(bsdf *b);
vec3 roughplastic_eval(const bsdf_closure *c, vec3 wi, vec3 wo);
vec3 d_roughplastic_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d);
float roughplastic_pdf(const bsdf_closure *c, vec3 wi, vec3 wo);
bool roughplastic_sample(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out);

/* blendbsdf.c: (1 - w) f_0 + w f_1 of two nested bsdfs. */
bsdf_closure blendbsdf_nested(const bsdf_closure *c, int k);
vec3 blendbsdf_eval(const bsdf_closure *c, vec3 wi, vec3 wo);
vec3 d_blendbsdf_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d);
float blendbsdf_pdf(const bsdf_closure *c, vec3 wi, vec3 wo);
bool blendbsdf_sample(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out);
bool blendbsdf_has_smooth(const bsdf_closure *c);
vec3 d_blendbsdf_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_eval_d *d);

/* mask.c: opacity times the nested bsdf (nested[0], resolved by
 * blendbsdf_nested(c, 0)) plus a pass-through of probability 1 - opacity. */
vec3 mask_eval(const bsdf_closure *c, vec3 wi, vec3 wo);
vec3 d_mask_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d);
float mask_pdf(const bsdf_closure *c, vec3 wi, vec3 wo);
bool mask_sample(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out);
bool mask_has_smooth(const bsdf_closure *c);
vec3 d_mask_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_eval_d *d);

/* normalmap.c: normalmap and bumpmap, the nested bsdf (nested[0], resolved
 * by blendbsdf_nested(c, 0)) in the perturbed frame of bsdf_at_hit, zero
 * where wo is not on the same side of the perturbed and the unperturbed
 * normal (c->base_n), times the bump-terminator shadowing G with
 * c->shadowing. */
vec3 normalmap_eval(const bsdf_closure *c, vec3 wi, vec3 wo);
vec3 d_normalmap_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d);
float normalmap_pdf(const bsdf_closure *c, vec3 wi, vec3 wo);
bool normalmap_sample(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out);
bool normalmap_has_smooth(const bsdf_closure *c);
vec3 d_normalmap_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_eval_d *d);
/* The side test for wo (its cos_ob = wo . base_n in *cos_ob) and G with its
 * partials in cos_ob and cos_nb = base_n.z (the visitors' share). */
bool normalmap_same_side(const bsdf_closure *c, vec3 wo, float *cos_ob);
float normalmap_shadow_term(const bsdf_closure *c, float cos_ob, float *dg_dco, float *dg_dcn);
/* The normal map's normal at `at` in the unperturbed shading frame,
 * 2 m - 1 for the texture's value m (not normalised). */
vec3 normalmap_local_normal(const scene *s, const bsdf *b, const tex_point *at);
/* Its tangent for the lookup's uv tangent and the texels' tangent tex_dot
 * (NULL: fixed), and its adjoint onto *uv_bar and tex_grad (NULL: none). */
vec3 normalmap_local_normal_dot(const scene *s, const bsdf *b, const tex_point *at, vec2 uv_dot, const float *tex_dot);
void d_normalmap_local_normal(const scene *s, const bsdf *b, const tex_point *at, vec3 raw_bar, vec2 *uv_bar,
                              float *tex_grad);

/* bumpmap.c: the bump-mapped normal (world, unit, on the geometric
 * normal's side) at mesh hit h, and the triangle's dp/du, dp/dv it uses. */
struct surface_hit;
struct shape;
vec3 bumpmap_normal(const scene *s, const bsdf *b, const struct surface_hit *h);
void bumpmap_dpduv(const struct shape *sh, const struct surface_hit *h, vec3 *dpdu, vec3 *dpdv);
/* What moves the bump-mapped normal, and where its adjoint goes. */
struct shape_tangent;
struct shape_grad;
typedef struct bump_tangent {
    const struct shape_tangent *st; /* the mesh's parameter tangents (positions, texcoords; NULL: none) */
    vec3 ns_dot;                /* of the unperturbed shading normal */
    vec2 uv_dot;                /* of the lookup */
    const float *tex_dot;       /* of the height texture's texels (NULL: fixed) */
    float scale_dot;            /* of the scale */
} bump_tangent;
typedef struct bump_grad {
    const struct shape_grad *g; /* the mesh's gradient buffers (positions, texcoords) */
    float *tex;                 /* the height texture's texels' (NULL: none) */
    float *scale;               /* the scale's (NULL: none) */
} bump_grad;
vec3 bumpmap_normal_dot(const scene *s, const bsdf *b, const struct surface_hit *h, const bump_tangent *bt);
/* m_bar, the adjoint of bumpmap_normal, onto *ns_bar, *uv_bar and bg. */
void d_bumpmap_normal(const scene *s, const bsdf *b, const struct surface_hit *h, vec3 m_bar, vec3 *ns_bar,
                      vec2 *uv_bar, const bump_grad *bg);

#endif
