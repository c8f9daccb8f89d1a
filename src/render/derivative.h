/* The continuous derivative term (DESIGN.md sections 1-2) in forward and
 * reverse mode. Every path vertex is the first hit of a ray whose origin is
 * the previous (moving) vertex and whose direction is held fixed; pdfs, MIS
 * weights and Russian roulette are detached. The only smooth dependence on
 * the parameters is then through what is evaluated at the moving hits:
 * shading frames, uv lookups, BSDF and emitter parameters, and the hit
 * positions' chain. Directions move only behind delta lobes (they follow the
 * normal) and toward point lights (they follow the vertex). */
#ifndef PN_RENDER_DERIVATIVE_H
#define PN_RENDER_DERIVATIVE_H

#include "bsdfs/bsdf.h"
#include "render/integrator.h"
#include "scene/params.h"

/* Forward mode: the parameter being moved and its tangent. */
typedef struct fwd_spec {
    const param *p;            /* kind, object, size */
    const float *tangent;      /* p->size floats */
    shape_tangent *st;         /* per shape; all zero but the moved one */
    float *normals_dot;        /* derived-normal tangents of the moved mesh (owned) */
    const struct outline_set *outlines; /* lights whose outlines the paths sample (emitter_outline.h); NULL: none */
} fwd_spec;

/* Builds the per-shape tangents for moving parameter p along `tangent`. */
pn_status fwd_spec_init(fwd_spec *f, const scene *s, const param *p, const float *tangent, errbuf *err);
void fwd_spec_free(fwd_spec *f);

/* Tangent of the radiance of the `path` integrator along a camera ray
 * (built on the path step of path_step.h, so its samples are path_li's). */
vec3 path_li_forward(const render_view *v, const fwd_spec *f, int max_depth, vec3 o, vec3 d, float tmin,
                     float tmax, rng *r, path_counters *c);

/* Reverse mode: per-worker gradient buffers, one array per parameter of the
 * table (p->size floats each). */
typedef struct grad_buffers {
    float **g;                 /* indexed by parameter */
    uint32_t count;
} grad_buffers;

/* Lookup from scene objects to the parameters that cover them (-1 if none). */
typedef struct param_index {
    const param_table *tab;
    int32_t *shape_positions, *shape_normals, *shape_texcoords, *sphere_center, *sphere_radius,
        *curve_points, *sdf_grid; /* per shape */
    int32_t *bsdf_slot[PARAM_KIND_COUNT];  /* per bsdf, for the BSDF kinds */
    int32_t *emitter_slot[PARAM_KIND_COUNT];
    int32_t *texture_data;     /* per texture */
    int32_t *attribute_base;   /* per shape: where its attributes start in mesh_attribute */
    int32_t *mesh_attribute;   /* per attribute of every shape */
} param_index;

pn_status param_index_build(param_index *ix, const scene *s, const param_table *tab, errbuf *err);
void param_index_free(param_index *ix);

/* One reverse-mode worker's buffers: gradients per parameter, adjoints of
 * derived vertex normals per shape (converted to positions after the
 * pass), and the recorded path. */
struct path_vertex;
typedef struct bwd_worker {
    grad_buffers gb;
    double **acc;              /* small parameters: float sums flushed into double precision */
    float **derived_bar;
    uint32_t shape_count;
    struct path_vertex *vs;    /* the recorded path (path_step.h) */
} bwd_worker;

pn_status bwd_worker_init(bwd_worker *w, const scene *s, const param_table *tab, errbuf *err);
void bwd_worker_free(bwd_worker *w);
/* Moves the float sums of small parameters (which every sample touches, so a
 * float accumulator would lose precision over a render) into doubles. */
void bwd_worker_flush(bwd_worker *w, const param_table *tab);
/* Parameters up to this many floats are flushed per pixel (the continuous
 * term) or per 256 samples (the boundary terms). */
#define PN_SMALL_PARAM 64

/* Adds adjoint . d(radiance)/d(pi) for the camera ray to the worker's
 * buffers (the path recorded by the path step, so its samples are path_li's;
 * with the emitter-outline samples over ol's lights when ol is not NULL,
 * as path_li_forward draws them from fwd_spec.outlines). Returns false, having
 * written nothing, when the path carried non-finite values. */
bool path_li_backward(const render_view *v, const param_index *ix, const struct outline_set *ol, int max_depth, vec3 o,
                      vec3 d, float tmin, float tmax, vec3 adjoint, rng *r, bwd_worker *w, path_counters *c);

/* Gradient buffers of shape si's parameters for d_shape_hit (derived vertex
 * normals go to derived_bar[si], converted to positions after the pass). */
shape_grad shape_buffers(const scene *s, const param_index *ix, grad_buffers *gb, float *const *derived_bar,
                         int32_t si);

/* Tangent of a delta lobe's outgoing direction wo (mirror reflection of wi
 * about n, or refraction with relative IOR eta = n_t / n_i as in
 * bsdf_sample_rec.eta) from the tangents of wi and n. */
vec3 delta_direction_dot(vec3 wi, vec3 wi_dot, vec3 n, vec3 n_dot, vec3 wo, float eta);
/* Its transpose: the adjoint wo_bar onto *wi_bar and *n_bar (accumulated). */
void d_delta_direction(vec3 wi, vec3 n, vec3 wo, float eta, vec3 wo_bar, vec3 *wi_bar, vec3 *n_bar);

/* Tangents of the textured/untextured BSDF parameters at a hit. */
typedef struct closure_dot {
    vec3 reflectance, specular_reflectance, specular_transmittance, eta, k;
    float alpha, alpha_v, weight;
} closure_dot;

/* The BSDF value's tangent from its Jacobian and the tangents of its
 * coordinates (cos_i, cos_o, cos_io) and parameters; an anisotropic BSDF's
 * tan_i and tan_o terms are added by bsdf_value_tangent_aniso. */
static inline vec3 bsdf_value_tangent(const bsdf_eval_d *d, float ci_dot, float co_dot, float cio_dot,
                                      const closure_dot *cd)
{
    vec3 r = v3_add(v3_add(v3_scale(d->cos_i, ci_dot), v3_scale(d->cos_o, co_dot)), v3_scale(d->cos_io, cio_dot));
    r = v3_add(r, v3_mul(d->reflectance, cd->reflectance));
    r = v3_add(r, v3_mul(d->specular_reflectance, cd->specular_reflectance));
    r = v3_add(r, v3_mul(d->specular_transmittance, cd->specular_transmittance));
    r = v3_add(r, v3_scale(d->alpha, cd->alpha));
    r = v3_add(r, v3_mul(d->eta, cd->eta));
    r = v3_add(r, v3_mul(d->k, cd->k));
    r = v3_add(r, v3_scale(d->alpha_v, cd->alpha_v));
    r = v3_add(r, v3_scale(d->weight, cd->weight));
    return r;
}

/* bsdf_value_tangent plus the terms of tan_i = s.wi and tan_o = s.wo. */
static inline vec3 bsdf_value_tangent_aniso(const bsdf_eval_d *d, float ci_dot, float co_dot, float cio_dot,
                                            float ti_dot, float to_dot, const closure_dot *cd)
{
    vec3 r = bsdf_value_tangent(d, ci_dot, co_dot, cio_dot, cd);
    return v3_add(r, v3_add(v3_scale(d->tan_i, ti_dot), v3_scale(d->tan_o, to_dot)));
}

#endif
