/* Reverse mode of the continuous term (DESIGN.md sections 2 and 4). The
 * forward pass stores the path step's vertex records (path_step.h: the ray
 * that found each vertex, its hit, BSDF closure, the emission and
 * next-event terms and the sampled BSDF weight), the primal's samples; the
 * reverse sweep runs from the last vertex to the first. With A_i the radiance arriving at vertex i without
 * its prefix throughput T_i,
 *     A_i = E_i + N_i + w_i * A_{i+1},   L = A_0,
 * the adjoint of every local term at vertex i is abar * T_i (E_i, N_i) and
 * abar * T_i * A_{i+1} (w_i); these are mapped through the local Jacobians
 * (d_bsdf_eval, texture and emitter derivatives) onto the shading normal,
 * the uv and the directions, then through d_shape_hit onto the ray origin
 * (the previous vertex: the chain of section 2), the ray direction (behind
 * delta lobes), and the moving primitive's parameters. */
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "emitters/emitter.h"
#include "math/warp.h"
#include "render/derivative.h"
#include "render/path_step.h"
#include "textures/texture.h"

/* ---- object -> parameter lookup -------------------------------------- */

static int32_t *fill(uint32_t n)
{
    int32_t *a = mem_malloc(sizeof(int32_t) * (n ? n : 1u));
    if (a)
        for (uint32_t i = 0; i < n; ++i) a[i] = -1;
    return a;
}

pn_status param_index_build(param_index *ix, const scene *s, const param_table *tab, errbuf *err)
{
    memset(ix, 0, sizeof *ix);
    ix->tab = tab;
    ix->shape_positions = fill(s->shape_count);
    ix->shape_normals = fill(s->shape_count);
    ix->shape_texcoords = fill(s->shape_count);
    ix->sphere_center = fill(s->shape_count);
    ix->sphere_radius = fill(s->shape_count);
    ix->curve_points = fill(s->shape_count);
    ix->sdf_grid = fill(s->shape_count);
    ix->texture_data = fill(s->texture_count);
    ix->attribute_base = fill(s->shape_count);
    uint32_t attrs = 0;
    for (uint32_t k = 0; k < s->shape_count && ix->attribute_base; ++k) {
        ix->attribute_base[k] = (int32_t)attrs;
        attrs += s->shapes[k].attribute_count;
    }
    ix->mesh_attribute = fill(attrs);
    bool ok = ix->shape_positions && ix->shape_normals && ix->shape_texcoords && ix->sphere_center &&
              ix->sphere_radius && ix->curve_points && ix->sdf_grid && ix->texture_data && ix->attribute_base &&
              ix->mesh_attribute;
    for (int k = 0; k < PARAM_KIND_COUNT && ok; ++k) {
        ix->bsdf_slot[k] = fill(s->bsdf_count);
        ix->emitter_slot[k] = fill(s->emitter_count);
        ok = ix->bsdf_slot[k] && ix->emitter_slot[k];
    }
    if (!ok) {
        param_index_free(ix);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the parameter index");
    }
    for (uint32_t i = 0; i < tab->count; ++i) {
        const param *p = &tab->items[i];
        int32_t o = p->object;
        switch (p->kind) {
        case PARAM_MESH_POSITIONS: ix->shape_positions[o] = (int32_t)i; break;
        case PARAM_MESH_NORMALS: ix->shape_normals[o] = (int32_t)i; break;
        case PARAM_MESH_TEXCOORDS: ix->shape_texcoords[o] = (int32_t)i; break;
        case PARAM_SPHERE_CENTER: ix->sphere_center[o] = (int32_t)i; break;
        case PARAM_SPHERE_RADIUS: ix->sphere_radius[o] = (int32_t)i; break;
        case PARAM_CURVE_CONTROL_POINTS: ix->curve_points[o] = (int32_t)i; break;
        case PARAM_SDF_GRID: ix->sdf_grid[o] = (int32_t)i; break;
        case PARAM_BSDF_REFLECTANCE:
        case PARAM_BSDF_SPECULAR_REFLECTANCE:
        case PARAM_BSDF_SPECULAR_TRANSMITTANCE:
        case PARAM_BSDF_ALPHA:
        case PARAM_BSDF_ALPHA_V:
        case PARAM_BSDF_WEIGHT:
        case PARAM_BSDF_ETA:
        case PARAM_BSDF_K:
        case PARAM_BSDF_SCALE: ix->bsdf_slot[p->kind][o] = (int32_t)i; break;
        case PARAM_MESH_ATTRIBUTE: ix->mesh_attribute[ix->attribute_base[o] + p->item] = (int32_t)i; break;
        case PARAM_EMITTER_RADIANCE:
        case PARAM_EMITTER_INTENSITY:
        case PARAM_EMITTER_IRRADIANCE:
        case PARAM_EMITTER_SCALE: ix->emitter_slot[p->kind][o] = (int32_t)i; break;
        case PARAM_TEXTURE_DATA: ix->texture_data[o] = (int32_t)i; break;
        case PARAM_KIND_COUNT: break;
        }
    }
    return PN_OK;
}

void param_index_free(param_index *ix)
{
    mem_free(ix->shape_positions);
    mem_free(ix->shape_normals);
    mem_free(ix->shape_texcoords);
    mem_free(ix->sphere_center);
    mem_free(ix->sphere_radius);
    mem_free(ix->curve_points);
    mem_free(ix->sdf_grid);
    mem_free(ix->texture_data);
    mem_free(ix->attribute_base);
    mem_free(ix->mesh_attribute);
    for (int k = 0; k < PARAM_KIND_COUNT; ++k) {
        mem_free(ix->bsdf_slot[k]);
        mem_free(ix->emitter_slot[k]);
    }
    memset(ix, 0, sizeof *ix);
}

/* ---- adjoint accumulation helpers ----------------------------------- */

static float *gbuf(grad_buffers *gb, int32_t pi) { return pi >= 0 ? gb->g[pi] : NULL; }

/* Adds an RGB adjoint to a 3-float or 1-float parameter. */
static void add_rgb(grad_buffers *gb, const param_index *ix, int32_t pi, vec3 a)
{
    float *g = gbuf(gb, pi);
    if (!g) return;
    if (ix->tab->items[pi].size >= 3) {
        g[0] += a.x;
        g[1] += a.y;
        g[2] += a.z;
    } else {
        g[0] += a.x + a.y + a.z;
    }
}

/* Adjoint of a possibly textured parameter evaluated at uv: to the value
 * parameter, or to the texture data and (through the lookup's uv partials)
 * to *uv_bar. */
static void slot_adjoint(const scene *s, const param_index *ix, grad_buffers *gb, const tparam *tp, int32_t value_param,
                         vec2 uv, vec3 a, vec2 *uv_bar)
{
    if (v3_is_zero(a)) return;
    if (tp->tex == PN_NONE) {
        add_rgb(gb, ix, value_param, a);
        return;
    }
    const texture *t = &s->textures[tp->tex];
    vec3 du, dv;
    texture_eval_duv(t, uv, &du, &dv);
    uv_bar->x += v3_dot(a, du);
    uv_bar->y += v3_dot(a, dv);
    float *g = gbuf(gb, ix->texture_data[tp->tex]);
    if (g) d_texture_eval_data(t, uv, a, g);
}

/* slot_adjoint for a bsdf's slot at a hit, whose texture may be a mesh
 * attribute: onto the barycentrics (*bary_bar) and the attribute's values. */
static void slot_adjoint_at(const scene *s, const param_index *ix, grad_buffers *gb, const tparam *tp,
                            int32_t value_param, const tex_point *at, vec3 a, vec2 *uv_bar, vec2 *bary_bar)
{
    if (tp->tex == PN_NONE || s->textures[tp->tex].source == TEX_SOURCE_TEXELS) {
        slot_adjoint(s, ix, gb, tp, value_param, at->uv, a, uv_bar);
        return;
    }
    if (v3_is_zero(a)) return;
    const texture *t = &s->textures[tp->tex];
    vec3 d1, d2;
    mesh_attribute_eval_dbary(s, t, at, &d1, &d2);
    bary_bar->x += v3_dot(a, d1);
    bary_bar->y += v3_dot(a, d2);
    const shape *sh = &s->shapes[at->shape];
    const shape_attribute *at_a = shape_find_attribute(sh, t->attribute);
    if (!at_a) return;
    float *g = gbuf(gb, ix->mesh_attribute[ix->attribute_base[at->shape] + (int32_t)(at_a - sh->attributes)]);
    if (g) d_mesh_attribute_eval_data(s, t, at, a, g);
}

/* The adjoints of the coordinates of bsdf_eval_d (cos_i, cos_o, cos_io,
 * tan_i, tan_o, cos_ob, cos_nb), and where the lookups' adjoints go. */
typedef struct coord_bar {
    float ci, co, cio, ti, to, cob, cnb;
    vec2 uv, bary;
} coord_bar;

/* Adjoints of a BSDF value with Jacobian dd, for value adjoint a: onto the
 * coordinates (accumulated in *k) and the closure's parameters, looked up
 * at `at`. */
static void bsdf_value_adjoint(const scene *s, const param_index *ix, grad_buffers *gb, int32_t bi, const tex_point *at,
                               const bsdf_eval_d *dd, vec3 a, coord_bar *k)
{
    const bsdf *b = &s->bsdfs[bi];
    vec2 *uv_bar = &k->uv, *bary_bar = &k->bary;
    k->ci += v3_dot(a, dd->cos_i);
    k->co += v3_dot(a, dd->cos_o);
    k->cio += v3_dot(a, dd->cos_io);
    k->ti += v3_dot(a, dd->tan_i);
    k->to += v3_dot(a, dd->tan_o);
    k->cob += v3_dot(a, dd->cos_ob);
    k->cnb += v3_dot(a, dd->cos_nb);
    float avbar = v3_dot(a, dd->alpha_v);
    if (avbar != 0.0f)
        slot_adjoint_at(s, ix, gb, &b->alpha_v, ix->bsdf_slot[PARAM_BSDF_ALPHA_V][bi], at, v3(avbar, 0.0f, 0.0f), uv_bar, bary_bar);
    slot_adjoint_at(s, ix, gb, &b->reflectance, ix->bsdf_slot[PARAM_BSDF_REFLECTANCE][bi], at, v3_mul(a, dd->reflectance), uv_bar, bary_bar);
    slot_adjoint_at(s, ix, gb, &b->specular_reflectance, ix->bsdf_slot[PARAM_BSDF_SPECULAR_REFLECTANCE][bi], at,
                 v3_mul(a, dd->specular_reflectance), uv_bar, bary_bar);
    slot_adjoint_at(s, ix, gb, &b->specular_transmittance, ix->bsdf_slot[PARAM_BSDF_SPECULAR_TRANSMITTANCE][bi], at,
                 v3_mul(a, dd->specular_transmittance), uv_bar, bary_bar);
    /* alpha is a scalar (the texture's first channel) */
    float abar = v3_dot(a, dd->alpha);
    if (abar != 0.0f) slot_adjoint_at(s, ix, gb, &b->alpha, ix->bsdf_slot[PARAM_BSDF_ALPHA][bi], at, v3(abar, 0.0f, 0.0f), uv_bar, bary_bar);
    add_rgb(gb, ix, ix->bsdf_slot[PARAM_BSDF_ETA][bi], v3_mul(a, dd->eta));
    add_rgb(gb, ix, ix->bsdf_slot[PARAM_BSDF_K][bi], v3_mul(a, dd->k));
    float wbar = v3_dot(a, dd->weight);
    if (wbar != 0.0f) slot_adjoint_at(s, ix, gb, &b->weight, ix->bsdf_slot[PARAM_BSDF_WEIGHT][bi], at, v3(wbar, 0.0f, 0.0f), uv_bar, bary_bar);
}

/* bsdf_value_adjoint over every node of a closure's tree (the visitors of
 * bsdf.h): each node's parameters get their share. */
typedef struct value_adjoint_ctx {
    const scene *s;
    const param_index *ix;
    grad_buffers *gb;
    tex_point at;
    vec3 a;
    coord_bar *k;
} value_adjoint_ctx;

static void node_adjoint(void *ctx, const bsdf_closure *node, const bsdf_eval_d *d)
{
    value_adjoint_ctx *v = ctx;
    if (node->index < 0) return;
    bsdf_value_adjoint(v->s, v->ix, v->gb, node->index, &v->at, d, v->a, v->k);
}

/* The adjoint a of the BSDF value at (wi, wo) (or of the delta lobe of rec
 * when rec is not NULL) at hit h onto the coordinates and every parameter. */
static void bsdf_tree_adjoint(const scene *s, const param_index *ix, grad_buffers *gb, const bsdf_closure *c,
                              const surface_hit *h, vec3 wi, vec3 wo, const bsdf_sample_rec *rec, vec3 a, coord_bar *k)
{
    value_adjoint_ctx v = {s, ix, gb, {h->uv, h->shape, h->prim, h->bary}, a, k};
    if (rec)
        d_bsdf_delta_visit(c, wi, rec, node_adjoint, &v);
    else
        d_bsdf_eval_visit(c, wi, wo, node_adjoint, &v);
}

/* Adjoint of the infinite emitter's radiance for direction d. */
static void env_adjoint(const scene *s, const param_index *ix, grad_buffers *gb, vec3 d, vec3 a)
{
    if (s->env_emitter == PN_NONE || v3_is_zero(a)) return;
    int32_t ei = s->env_emitter;
    const emitter *e = &s->emitters[ei];
    if (e->kind == EMITTER_CONSTANT) {
        add_rgb(gb, ix, ix->emitter_slot[PARAM_EMITTER_RADIANCE][ei], a);
    } else if (e->kind == EMITTER_ENVMAP) {
        float *g = gbuf(gb, ix->emitter_slot[PARAM_EMITTER_SCALE][ei]);
        if (g && e->scale != 0.0f) g[0] += v3_dot(a, emitter_eval_env(s, e, d)) / e->scale;
        float *gd = gbuf(gb, ix->texture_data[e->tex]);
        if (gd) d_envmap_eval_data(s, e, d, a, gd);
    }
}

shape_grad shape_buffers(const scene *s, const param_index *ix, grad_buffers *gb, float *const *derived_bar,
                         int32_t si)
{
    shape_grad g;
    memset(&g, 0, sizeof g);
    const shape *sh = &s->shapes[si];
    g.positions = gbuf(gb, ix->shape_positions[si]);
    g.texcoords = gbuf(gb, ix->shape_texcoords[si]);
    g.center = gbuf(gb, ix->sphere_center[si]);
    g.radius = gbuf(gb, ix->sphere_radius[si]);
    g.control_points = gbuf(gb, ix->curve_points[si]);
    g.grid = gbuf(gb, ix->sdf_grid[si]);
    if (sh->normals)
        g.normals = gbuf(gb, ix->shape_normals[si]);
    else if (sh->derived_normals && g.positions)
        g.normals = derived_bar[si]; /* converted to positions after the pass */
    return g;
}

/* ---- the recorded path ---------------------------------------------- */

#define MAX_RECORDED 1024

/* Where the path split into an antithetic pair (path_step.h): the index
 * of the split vertex in the first branch (-1: none), and the second
 * branch's state and stream. */
typedef struct pair_split {
    int at;
    path_state st;
    rng r;
} pair_split;

/* Records a branch of a path with the path step from state st: its hit
 * vertices go to vs[n0..n) (n returned, at most MAX_RECORDED), vs[i] at path
 * depth i + depth_off; when its last ray escaped with the infinite emitter
 * counted, vs[n] is the escape and *escaped is set. At the vertex that
 * splits an antithetic pair (only when split is not NULL), split is filled
 * and *second is the record of the pair's second sample (path_pair). */
static int record_branch(const render_view *v, const outline_set *ol, path_state *st, rng *r, path_counters *c,
                         path_vertex *vs, int n0, int depth_off, bool *escaped, pair_split *split,
                         path_vertex *second)
{
    *escaped = false;
    int n = n0;
    while (n < MAX_RECORDED) {
        path_vertex *x = &vs[n];
        bool more = path_step(v, st, NULL, x, r, c);
        path_outline(v, ol, x, n + depth_off, r, c);
        if (!x->hit) {
            *escaped = !x->hidden && v->s->env_emitter != PN_NONE;
            break;
        }
        if (x->pair && split) {
            *second = *x;
            path_pair(v, second, &split->st, &split->r, c);
            split->at = n;
        }
        ++n;
        if (!more) break;
    }
    return n;
}

void d_delta_direction(vec3 wi, vec3 n, vec3 wo, float eta, vec3 wo_bar, vec3 *wi_bar, vec3 *n_bar)
{
    float c = v3_dot(wi, n);
    bool refracted = v3_dot(wo, n) * c < 0.0f;
    if (!refracted) {
        /* wo = 2 c n - wi, c = wi.n */
        float c_bar = 2.0f * v3_dot(wo_bar, n);
        *n_bar = v3_add(*n_bar, v3_add(v3_scale(wo_bar, 2.0f * c), v3_scale(wi, c_bar)));
        *wi_bar = v3_add(*wi_bar, v3_sub(v3_scale(n, c_bar), wo_bar));
        return;
    }
    float sign = 1.0f;
    if (c < 0.0f) {
        n = v3_neg(n);
        c = -c;
        sign = -1.0f;
    }
    float k = 1.0f / eta;
    float ct = safe_sqrtf(1.0f - k * k * (1.0f - c * c));
    if (!(ct > 1e-6f)) return;
    /* wt = -k wi + (k c - ct) n, ct' = k^2 c c' / ct, c = wi.n (oriented) */
    float m = k * c - ct;
    float s_bar = v3_dot(wo_bar, n);               /* adjoint of the scalar (k c - ct) */
    float c_bar = s_bar * (k - k * k * c / ct);
    vec3 nb = v3_add(v3_scale(wo_bar, m), v3_scale(wi, c_bar));
    *n_bar = v3_add(*n_bar, v3_scale(nb, sign));
    *wi_bar = v3_add(*wi_bar, v3_add(v3_scale(wo_bar, -k), v3_scale(n, c_bar)));
}

/* True when everything the sweep multiplies is finite. */
static bool path_finite(const path_vertex *vs, int n, vec3 env_E)
{
    if (!v3_is_finite(env_E)) return false;
    for (int i = 0; i < n; ++i) {
        const path_vertex *x = &vs[i];
        if (!v3_is_finite(x->T) || !v3_is_finite(x->E) || !v3_is_finite(x->N) || !v3_is_finite(x->w_next) ||
            !v3_is_finite(x->h.p) || !v3_is_finite(x->h.ns))
            return false;
    }
    return true;
}

/* Where the sweep writes. */
typedef struct sweep {
    const scene *s;
    const param_index *ix;
    const outline_set *ol;
    grad_buffers *gb;
    float *const *derived_bar;
} sweep;

/* The adjoints gathered at one vertex, onto its hit (position, shading
 * normal, uv), its viewer direction wi = -d, cos_i = ns.wi, tan_i = s.wi and
 * the frame's tangent s (anisotropic BSDFs). */
typedef struct vertex_bar {
    vec3 p, ns, wi;            /* ns: of the frame's normal n (the shading normal, or a perturbed one) */
    vec2 uv, bary;
    float ci;
    float ti;
    vec3 s;
    vec3 nb;                   /* normalmap, bumpmap: of the unperturbed normal n_b */
    float cnb;                 /* and of cos_nb = n . n_b */
} vertex_bar;

/* The coordinates' adjoints that every estimate shares: cos_i, tan_i,
 * cos_nb and the lookups'. */
static void add_coord_bar(vertex_bar *b, const coord_bar *k)
{
    b->ci += k->ci;
    b->ti += k->ti;
    b->cnb += k->cnb;
    b->uv.x += k->uv.x;
    b->uv.y += k->uv.y;
    b->bary.x += k->bary.x;
    b->bary.y += k->bary.y;
}

/* Emission seen at the vertex: E = Le * w with w detached, so dE = dLe *
 * (E / Le) channel-wise; Abar = abar * T. */
static void emission_adjoint(const sweep *sw, const path_vertex *x, vec3 Abar, vertex_bar *b)
{
    if (v3_is_zero(x->E)) return;
    const scene *s = sw->s;
    int32_t ei = s->shapes[x->h.shape].emitter;
    vec3 Le = x->Le;
    vec3 wmis = v3(Le.x != 0.0f ? x->E.x / Le.x : 0.0f, Le.y != 0.0f ? x->E.y / Le.y : 0.0f,
                   Le.z != 0.0f ? x->E.z / Le.z : 0.0f);
    slot_adjoint(s, sw->ix, sw->gb, &s->emitters[ei].radiance, sw->ix->emitter_slot[PARAM_EMITTER_RADIANCE][ei],
                 x->h.uv, v3_mul(Abar, wmis), &b->uv);
}

/* The next-event estimate N = f * weight * scale (scale = MIS weight /
 * selection probability, detached): f's adjoint through the BSDF's
 * Jacobian, weight's onto the emitter's parameters and, where the light
 * point or direction follows the vertex, onto its position. */
static void nee_adjoint(const sweep *sw, const path_vertex *x, vec3 Abar, vertex_bar *b)
{
    const scene *s = sw->s;
    const param_index *ix = sw->ix;
    grad_buffers *gb = sw->gb;
    const surface_hit *h = &x->h;
    const nee_rec *nr = &x->n;
    const emitter *e = &s->emitters[nr->emitter];
    const emitter_sample *es = &nr->es;
    vec3 wo = es->wi, wi = v3_neg(x->d);
    vec3 f_bar = v3_scale(v3_mul(Abar, es->weight), nr->mis_over_sel);
    vec3 weight_bar = v3_scale(v3_mul(Abar, nr->f), nr->mis_over_sel);
    coord_bar k;
    memset(&k, 0, sizeof k);
    bsdf_tree_adjoint(s, ix, gb, &x->bc, h, x->wi_local, nr->wo_local, NULL, f_bar, &k);
    add_coord_bar(b, &k);
    float co_bar = k.co, cio_bar = k.cio, to_bar = k.to, cob_bar = k.cob;
    switch (e->kind) {
    case EMITTER_AREA: {
        /* weight = Le(x_L) / pdf; x_L = hit of the fixed direction from x */
        const shape *lsh = &s->shapes[e->shape];
        surface_hit hl;
        shape_fill_hit(lsh, e->shape, h->p, wo, es->dist, es->prim, es->bary, &hl);
        vec2 uvl_bar = v2(0.0f, 0.0f);
        slot_adjoint(s, ix, gb, &e->radiance, ix->emitter_slot[PARAM_EMITTER_RADIANCE][nr->emitter], hl.uv,
                     v3_scale(weight_bar, 1.0f / es->pdf), &uvl_bar);
        if (uvl_bar.x != 0.0f || uvl_bar.y != 0.0f) {
            hit_adjoint ha;
            memset(&ha, 0, sizeof ha);
            ha.uv = uvl_bar;
            vec3 ob = v3s(0.0f), db = v3s(0.0f);
            shape_grad g = shape_buffers(s, ix, gb, sw->derived_bar, e->shape);
            d_shape_hit(lsh, &hl, h->p, wo, &ha, &ob, &db, &g);
            b->p = v3_add(b->p, ob);
        }
        break;
    }
    case EMITTER_POINT:
    case EMITTER_SPOT:
    case EMITTER_PROJECTOR: {
        float dist = es->dist;
        /* the weight follows x (emitter_delta_light: its gradient in x, and its factors for the intensity, the
         * texture and the scale) */
        delta_light dl;
        emitter_delta_light(s, e, h->p, true, &dl);
        b->p = v3_add(b->p, v3_add(v3_add(v3_scale(dl.grad[0], weight_bar.x), v3_scale(dl.grad[1], weight_bar.y)),
                                   v3_scale(dl.grad[2], weight_bar.z)));
        add_rgb(gb, ix, ix->emitter_slot[PARAM_EMITTER_INTENSITY][nr->emitter], v3_mul(weight_bar, dl.intensity_factor));
        if (e->kind != EMITTER_POINT) {
            vec2 uv_bar = v2(0.0f, 0.0f); /* the lookup's motion is in grad already */
            slot_adjoint(s, ix, gb, &e->radiance, ix->emitter_slot[PARAM_EMITTER_RADIANCE][nr->emitter], dl.uv,
                         v3_mul(weight_bar, dl.tex_factor), &uv_bar);
        }
        float *gs = gbuf(gb, ix->emitter_slot[PARAM_EMITTER_SCALE][nr->emitter]);
        if (gs) gs[0] += v3_dot(weight_bar, dl.d_scale);
        /* wo = (p_L - x)/dist moves with x: wo_bar onto x */
        vec3 wo_bar = v3_add(v3_add(v3_scale(x->fr.n, co_bar), v3_scale(wi, cio_bar)), v3_scale(x->fr.s, to_bar));
        wo_bar = v3_add(wo_bar, v3_scale(bsdf_base_normal(s, &s->bsdfs[s->shapes[h->shape].bsdf], h, wi), cob_bar));
        vec3 proj = v3_sub(wo_bar, v3_scale(wo, v3_dot(wo, wo_bar)));
        b->p = v3_sub(b->p, v3_scale(proj, 1.0f / dist));
        break;
    }
    case EMITTER_DIRECTIONAL:
        add_rgb(gb, ix, ix->emitter_slot[PARAM_EMITTER_IRRADIANCE][nr->emitter], weight_bar);
        break;
    case EMITTER_CONSTANT:
    case EMITTER_ENVMAP:
        env_adjoint(s, ix, gb, wo, v3_scale(weight_bar, 1.0f / es->pdf));
        break;
    case EMITTER_KIND_COUNT: break;
    }
    /* cos_o = n.wo, cos_io = wi.wo, tan_o = s.wo, cos_ob = n_b.wo (wo fixed but for point lights, done above) */
    b->ns = v3_add(b->ns, v3_scale(wo, co_bar));
    b->wi = v3_add(b->wi, v3_scale(wo, cio_bar));
    b->s = v3_add(b->s, v3_scale(wo, to_bar));
    b->nb = v3_add(b->nb, v3_scale(wo, cob_bar));
}

/* The emitter-outline sample: its detached value T * value times
 * v_n = n_b . (xdot_b - xdot), so the share cs = Abar . value goes along n_b
 * to what moves x_b and, with the opposite sign, onto the vertex. */
static void outline_adjoint(const sweep *sw, const path_vertex *x, vec3 Abar, vertex_bar *b)
{
    const bsample *smp = &x->ol.b;
    float cs = v3_dot(Abar, x->ol.value);
    if (cs == 0.0f) return;
    vec3 g = v3_scale(smp->nb, cs);
    shape_grad sg = shape_buffers(sw->s, sw->ix, sw->gb, sw->derived_bar, smp->shape);
    shape_xb_adjoint(&sw->s->shapes[smp->shape], &sw->ol->bs->shapes[smp->bshape], smp, g, &sg);
    b->p = v3_sub(b->p, g);
}

/* The sampled continuation: w = f / pdf (pdf detached) times 1/q, whose
 * adjoint is Abar * A_next; behind a delta lobe the outgoing direction
 * follows the normal and takes wo_bar (the next ray's direction adjoint). */
static void continuation_adjoint(const sweep *sw, const path_vertex *x, vec3 Abar, vec3 A_next, vec3 wo_bar,
                                 vertex_bar *b)
{
    const scene *s = sw->s;
    const surface_hit *h = &x->h;
    vec3 wbar = v3_scale(v3_mul(Abar, A_next), x->rr / x->bs.pdf);
    coord_bar k;
    memset(&k, 0, sizeof k);
    if (!x->bs.delta) {
        bsdf_tree_adjoint(s, sw->ix, sw->gb, &x->bc, h, x->wi_local, x->bs.wo, NULL, wbar, &k);
        add_coord_bar(b, &k);
        b->ns = v3_add(b->ns, v3_scale(x->wo, k.co));
        b->wi = v3_add(b->wi, v3_scale(x->wo, k.cio));
        b->s = v3_add(b->s, v3_scale(x->wo, k.to));
        b->nb = v3_add(b->nb, v3_scale(x->wo, k.cob));
    } else {
        bsdf_tree_adjoint(s, sw->ix, sw->gb, &x->bc, h, x->wi_local, x->bs.wo, &x->bs, wbar, &k);
        add_coord_bar(b, &k);
        /* cos_ob = n_b.wo with wo following the frame's normal */
        vec3 nb = bsdf_base_normal(s, &s->bsdfs[s->shapes[h->shape].bsdf], h, v3_neg(x->d));
        b->nb = v3_add(b->nb, v3_scale(x->wo, k.cob));
        wo_bar = v3_add(wo_bar, v3_scale(nb, k.cob));
        d_delta_direction(v3_neg(x->d), x->fr.n, x->wo, x->bs.eta, wo_bar, &b->wi, &b->ns);
    }
}

/* The escape of the last ray: the infinite emitter's adjoint and, behind a
 * delta lobe, that of the escape direction, returned as the adjoint of the
 * last vertex's outgoing direction. */
static vec3 escape_adjoint(const sweep *sw, const path_vertex *vs, int n, vec3 d, vec3 abar)
{
    const scene *s = sw->s;
    const path_vertex *esc = &vs[n];
    vec3 Tn = n > 0 ? v3_mul(vs[n - 1].T, vs[n - 1].w_next) : v3s(1.0f);
    vec3 dn = n > 0 ? vs[n - 1].wo : d;
    /* E = Le(d) * w with the MIS weight w detached */
    env_adjoint(s, sw->ix, sw->gb, dn, v3_scale(v3_mul(abar, Tn), esc->w));
    if (n == 0 || !vs[n - 1].bs.delta || s->emitters[s->env_emitter].kind != EMITTER_ENVMAP) return v3s(0.0f);
    Tn = v3_mul(vs[n - 1].T, vs[n - 1].w_next);
    return d_envmap_eval_dir(s, &s->emitters[s->env_emitter], vs[n - 1].wo, v3_scale(v3_mul(abar, Tn), esc->w));
}

/* The frame's adjoints at shaded vertex x onto its hit: returns the
 * shading normal's. The frame's tangent follows the normal and the surface
 * (anisotropic BSDFs); a normalmap's or bumpmap's perturbed normal takes
 * b->ns and passes it on to the hit, the uv and its own parameters, and the
 * unperturbed normal n_b = +-ns its own share. */
static vec3 frame_adjoint(const sweep *sw, const path_vertex *x, vertex_bar *b, shape_grad *g)
{
    const scene *s = sw->s;
    const surface_hit *h = &x->h;
    int32_t bi = s->shapes[h->shape].bsdf;
    const bsdf *bs = &s->bsdfs[bi];
    vec3 wi = v3_neg(x->d), ns_bar = v3s(0.0f);
    if (bs->kind != BSDF_NORMALMAP && bs->kind != BSDF_BUMPMAP) {
        ns_bar = b->ns;
        d_bsdf_shading_tangent(s, bs, h, b->s, &ns_bar, &b->p, g);
        return ns_bar;
    }
    vec3 nb = bsdf_base_normal(s, bs, h, wi);
    b->ns = v3_add(b->ns, v3_scale(nb, b->cnb));
    b->nb = v3_add(b->nb, v3_scale(x->fr.n, b->cnb));
    ns_bar = v3_dot(nb, h->ns) < 0.0f ? v3_neg(b->nb) : b->nb;
    frame_grad fg = {g, NULL, gbuf(sw->gb, sw->ix->bsdf_slot[PARAM_BSDF_SCALE][bi])};
    if (bs->shading.tex != PN_NONE) fg.tex = gbuf(sw->gb, sw->ix->texture_data[bs->shading.tex]);
    d_bsdf_frame_normal(s, bs, h, wi, b->ns, &fg, &ns_bar, &b->p, &b->uv);
    return ns_bar;
}

/* The sweep at vertex x: with A_i = E_i + N_i + w_i A_{i+1}, the local
 * terms' adjoints onto the hit and through d_shape_hit onto the ray that
 * found it (the previous vertex's position and outgoing direction, in
 * *p_bar and *wo_bar on return; they come in as the next ray's). Returns
 * A_i. */
static vec3 vertex_adjoint(const sweep *sw, const path_vertex *x, vec3 abar, vec3 A_next, vec3 *p_bar, vec3 *wo_bar)
{
    const surface_hit *h = &x->h;
    vec3 Abar = v3_mul(abar, x->T);
    vec3 A_in = v3_add(v3_add(x->E, x->N), x->next ? v3_mul(x->w_next, A_next) : v3s(0.0f));
    vertex_bar b = {*p_bar, v3s(0.0f), v3s(0.0f), v2(0.0f, 0.0f), v2(0.0f, 0.0f), 0.0f, 0.0f, v3s(0.0f), v3s(0.0f), 0.0f};
    vec3 wi = v3_neg(x->d);
    emission_adjoint(sw, x, Abar, &b);
    if (x->nee) nee_adjoint(sw, x, Abar, &b);
    if (x->outline) outline_adjoint(sw, x, Abar, &b);
    if (x->next) continuation_adjoint(sw, x, Abar, A_next, *wo_bar, &b);
    shape_grad g = shape_buffers(sw->s, sw->ix, sw->gb, sw->derived_bar, h->shape);
    vec3 ns_bar = b.ns;
    if (x->shaded) {
        /* cos_i = n.wi, tan_i = s.wi, cos_nb = n.n_b */
        b.ns = v3_add(b.ns, v3_scale(wi, b.ci));
        b.wi = v3_add(b.wi, v3_scale(x->fr.n, b.ci));
        b.s = v3_add(b.s, v3_scale(wi, b.ti));
        b.wi = v3_add(b.wi, v3_scale(x->fr.s, b.ti));
        ns_bar = frame_adjoint(sw, x, &b, &g);
    }
    hit_adjoint ha;
    memset(&ha, 0, sizeof ha);
    ha.p = b.p;
    ha.ns = ns_bar;
    ha.uv = b.uv;
    ha.bary = b.bary;
    vec3 o_bar = v3s(0.0f), d_bar = v3_neg(b.wi);
    d_shape_hit(&sw->s->shapes[h->shape], h, x->o, x->d, &ha, &o_bar, &d_bar, &g);
    *p_bar = o_bar;
    *wo_bar = d_bar;
    return A_in;
}

/* The sweep over vertices vs[hi - 1] down to vs[lo] of a branch with n
 * vertices (an escape at vs[n] when `escaped`, whose emission is env_E;
 * starts there when hi == n): A, p_bar and wo_bar as in vertex_adjoint,
 * updated in place. */
static void sweep_branch(const sweep *sw, const path_vertex *vs, int n, bool escaped, vec3 env_E, int hi, int lo,
                         vec3 d, vec3 abar, vec3 *A, vec3 *p_bar, vec3 *wo_bar)
{
    if (hi == n && escaped) {
        *wo_bar = escape_adjoint(sw, vs, n, d, abar);
        *A = env_E;
    }
    for (int i = hi - 1; i >= lo; --i) *A = vertex_adjoint(sw, &vs[i], abar, *A, p_bar, wo_bar);
}

/* Returns false (and writes nothing) when the path had non-finite values.
 * With an antithetic pair, the second branch (vs2: the split vertex's second
 * record, then its own vertices) is swept down to the split vertex, whose
 * adjoints are linear in what arrives along each continuation, so the two
 * branches' are summed there and the shared prefix is swept once. */
static bool backward_path(const render_view *v, const param_index *ix, const outline_set *ol, int max_depth, vec3 o,
                          vec3 d, float tmin, float tmax, vec3 abar, rng *r, grad_buffers *gb,
                          float *const *derived_bar, path_vertex *vs, path_counters *c)
{
    path_state st;
    if (!path_start(&st, o, d, tmin, tmax, 0, max_depth, v->s->integrator.hide_emitters)) return true;
    st.pairs = v->s->integrator.antithetic;
    path_vertex *vs2 = vs + MAX_RECORDED + 1;
    pair_split split;
    split.at = -1;
    bool escaped, escaped2 = false;
    int n = record_branch(v, ol, &st, r, c, vs, 0, 0, &escaped, &split, vs2);
    bool two = split.at >= 0;
    int n2 = two ? 1 : 0;             /* the second record, then the vertices its continuation finds */
    if (two && vs2[0].next) n2 = record_branch(v, ol, &split.st, &split.r, c, vs2, 1, split.at, &escaped2, NULL, NULL);
    vec3 env_E = escaped ? v3_scale(vs[n].Le, vs[n].w) : v3s(0.0f);
    vec3 env_E2 = escaped2 ? v3_scale(vs2[n2].Le, vs2[n2].w) : v3s(0.0f);
    if (!path_finite(vs, n, env_E) || (two && !path_finite(vs2, n2, env_E2))) return false;
    sweep sw = {v->s, ix, ol, gb, derived_bar};
    vec3 A_next = v3s(0.0f);          /* what arrives at vertex i along its continuation */
    vec3 p_bar = v3s(0.0f);           /* adjoint of vertex i's position from the next ray's origin */
    vec3 wo_bar = v3s(0.0f);          /* adjoint of its outgoing direction (delta lobes only) */
    if (!two) {
        sweep_branch(&sw, vs, n, escaped, env_E, n, 0, d, abar, &A_next, &p_bar, &wo_bar);
        return true;
    }
    int k = split.at;
    vec3 A2 = v3s(0.0f), p2 = v3s(0.0f), wo2 = v3s(0.0f);
    sweep_branch(&sw, vs2, n2, escaped2, env_E2, n2, 0, d, abar, &A2, &p2, &wo2);
    sweep_branch(&sw, vs, n, escaped, env_E, n, k, d, abar, &A_next, &p_bar, &wo_bar);
    A_next = v3_add(A_next, A2);
    p_bar = v3_add(p_bar, p2);
    wo_bar = v3_add(wo_bar, wo2);
    sweep_branch(&sw, vs, n, false, env_E, k, 0, d, abar, &A_next, &p_bar, &wo_bar);
    return true;
}

/* ---- the pass ------------------------------------------------------- */

bool path_li_backward(const render_view *v, const param_index *ix, const outline_set *ol, int max_depth, vec3 o,
                      vec3 d, float tmin, float tmax, vec3 adjoint, rng *r, bwd_worker *w, path_counters *c)
{
    return backward_path(v, ix, ol, max_depth, o, d, tmin, tmax, adjoint, r, &w->gb, w->derived_bar, w->vs, c);
}

pn_status bwd_worker_init(bwd_worker *w, const scene *s, const param_table *tab, errbuf *err)
{
    memset(w, 0, sizeof *w);
    w->gb.count = tab->count;
    w->gb.g = mem_calloc(tab->count ? tab->count : 1u, sizeof(float *));
    w->acc = mem_calloc(tab->count ? tab->count : 1u, sizeof(double *));
    w->derived_bar = mem_calloc(s->shape_count ? s->shape_count : 1u, sizeof(float *));
    w->vs = mem_malloc(sizeof(path_vertex) * 2u * (MAX_RECORDED + 1)); /* both branches of a pair */
    if (!w->gb.g || !w->acc || !w->derived_bar || !w->vs) goto oom;
    for (uint32_t i = 0; i < tab->count; ++i) {
        w->gb.g[i] = mem_calloc(tab->items[i].size ? tab->items[i].size : 1u, sizeof(float));
        if (!w->gb.g[i]) goto oom;
        if (tab->items[i].size <= PN_SMALL_PARAM) {
            w->acc[i] = mem_calloc(tab->items[i].size ? tab->items[i].size : 1u, sizeof(double));
            if (!w->acc[i]) goto oom;
        }
    }
    for (uint32_t i = 0; i < s->shape_count; ++i) {
        const shape *sh = &s->shapes[i];
        if (sh->derived_normals) {
            w->derived_bar[i] = mem_calloc((size_t)sh->vertex_count * 3u, sizeof(float));
            if (!w->derived_bar[i]) goto oom;
        }
    }
    w->shape_count = s->shape_count;
    return PN_OK;
oom:
    w->shape_count = s->shape_count;
    bwd_worker_free(w);
    return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for gradient buffers");
}

void bwd_worker_free(bwd_worker *w)
{
    if (w->gb.g)
        for (uint32_t i = 0; i < w->gb.count; ++i) mem_free(w->gb.g[i]);
    if (w->acc)
        for (uint32_t i = 0; i < w->gb.count; ++i) mem_free(w->acc[i]);
    mem_free(w->gb.g);
    mem_free(w->acc);
    if (w->derived_bar)
        for (uint32_t i = 0; i < w->shape_count; ++i) mem_free(w->derived_bar[i]);
    mem_free(w->derived_bar);
    mem_free(w->vs);
    memset(w, 0, sizeof *w);
}

void bwd_worker_flush(bwd_worker *w, const param_table *tab)
{
    for (uint32_t i = 0; i < tab->count; ++i) {
        if (!w->acc[i]) continue;
        for (uint32_t e = 0; e < tab->items[i].size; ++e) {
            w->acc[i][e] += (double)w->gb.g[i][e];
            w->gb.g[i][e] = 0.0f;
        }
    }
}
