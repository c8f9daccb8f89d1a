/* Forward mode of the continuous term: the path step's vertex records
 * (path_step.h, the primal's samples) with a tangent carried along
 * (DESIGN.md section 2). Per vertex: the hit's tangent from the moving ray
 * origin and the moving primitive; the BSDF factor's tangent from the
 * rotating shading normal (cos_i, cos_o), uv lookups and parameters;
 * emission tangents at the moving hit points. pdfs, MIS weights and Russian
 * roulette are detached, so with a throughput T and a factor w = f / pdf:
 * (T w)' = T' w + T f' / pdf. */
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "emitters/emitter.h"
#include "math/warp.h"
#include "render/derivative.h"
#include "render/path_step.h"
#include "textures/texture.h"

pn_status fwd_spec_init(fwd_spec *f, const scene *s, const param *p, const float *tangent, errbuf *err)
{
    memset(f, 0, sizeof *f);
    f->p = p;
    f->tangent = tangent;
    f->st = mem_calloc(s->shape_count ? s->shape_count : 1u, sizeof(shape_tangent));
    if (!f->st) return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for tangents");
    shape_tangent *st = p->object >= 0 && (uint32_t)p->object < s->shape_count ? &f->st[p->object] : NULL;
    switch (p->kind) {
    case PARAM_MESH_POSITIONS: {
        const shape *sh = &s->shapes[p->object];
        st->positions = tangent;
        if (sh->derived_normals) {
            /* smooth normals computed from the positions move with them */
            f->normals_dot = mem_malloc(sizeof(float) * 3u * sh->vertex_count);
            if (!f->normals_dot) return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for tangents");
            if (!mesh_derived_normals_tangent(sh, tangent, f->normals_dot))
                return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for normal tangents");
            st->normals = f->normals_dot;
        }
        break;
    }
    case PARAM_MESH_NORMALS: st->normals = tangent; break;
    case PARAM_MESH_TEXCOORDS: st->texcoords = tangent; break;
    case PARAM_SPHERE_CENTER: st->center = v3(tangent[0], tangent[1], tangent[2]); break;
    case PARAM_SPHERE_RADIUS: st->radius = tangent[0]; break;
    case PARAM_CURVE_CONTROL_POINTS: st->control_points = tangent; break;
    case PARAM_SDF_GRID: st->grid = tangent; break;
    /* material and emitter parameters are looked up where they are evaluated */
    case PARAM_BSDF_REFLECTANCE:
    case PARAM_BSDF_SPECULAR_REFLECTANCE:
    case PARAM_BSDF_SPECULAR_TRANSMITTANCE:
    case PARAM_BSDF_ALPHA:
    case PARAM_BSDF_ALPHA_V:
    case PARAM_BSDF_WEIGHT:
    case PARAM_BSDF_ETA:
    case PARAM_BSDF_K:
    case PARAM_EMITTER_RADIANCE:
    case PARAM_EMITTER_INTENSITY:
    case PARAM_EMITTER_IRRADIANCE:
    case PARAM_EMITTER_SCALE:
    case PARAM_TEXTURE_DATA:
    case PARAM_MESH_ATTRIBUTE:
    case PARAM_BSDF_SCALE:
    case PARAM_KIND_COUNT:
        break;
    }
    return PN_OK;
}

void fwd_spec_free(fwd_spec *f)
{
    mem_free(f->st);
    mem_free(f->normals_dot);
    memset(f, 0, sizeof *f);
}

static bool is_param(const fwd_spec *f, param_kind k, int32_t obj) { return f->p->kind == k && f->p->object == obj; }

/* The tangent as a colour: scalars are broadcast. */
static vec3 tan3(const fwd_spec *f)
{
    const float *t = f->tangent;
    return f->p->size >= 3 ? v3(t[0], t[1], t[2]) : v3s(t[0]);
}

/* Tangent of a possibly textured parameter at a hit moving in uv. */
static vec3 slot_dot(const scene *s, const fwd_spec *f, const tparam *tp, param_kind k, int32_t obj, vec2 uv,
                     vec2 uv_dot)
{
    if (tp->tex == PN_NONE) return is_param(f, k, obj) ? tan3(f) : v3s(0.0f);
    const texture *t = &s->textures[tp->tex];
    vec3 du, dv;
    texture_eval_duv(t, uv, &du, &dv);
    vec3 r = v3_add(v3_scale(du, uv_dot.x), v3_scale(dv, uv_dot.y));
    if (is_param(f, PARAM_TEXTURE_DATA, tp->tex)) r = v3_add(r, texture_eval_data_tangent(t, uv, f->tangent));
    return r;
}

/* slot_dot for a bsdf's slot at a hit, whose texture may be a mesh
 * attribute: linear in the barycentrics (moving with the hit) and in the
 * attribute's values (the parameter `<shape>.<attribute>`). */
static vec3 slot_dot_at(const scene *s, const fwd_spec *f, const tparam *tp, param_kind k, int32_t obj,
                        const tex_point *at, vec2 uv_dot, vec2 bary_dot)
{
    if (tp->tex == PN_NONE || s->textures[tp->tex].source == TEX_SOURCE_TEXELS)
        return slot_dot(s, f, tp, k, obj, at->uv, uv_dot);
    const texture *t = &s->textures[tp->tex];
    vec3 d1, d2;
    mesh_attribute_eval_dbary(s, t, at, &d1, &d2);
    vec3 r = v3_add(v3_scale(d1, bary_dot.x), v3_scale(d2, bary_dot.y));
    if (f->p->kind == PARAM_MESH_ATTRIBUTE && f->p->object == at->shape) {
        const shape *sh = &s->shapes[at->shape];
        const shape_attribute *a = shape_find_attribute(sh, t->attribute);
        if (a && (uint32_t)(a - sh->attributes) == f->p->item)
            r = v3_add(r, mesh_attribute_eval_data_tangent(s, t, at, f->tangent));
    }
    return r;
}

static closure_dot closure_tangent(const scene *s, const fwd_spec *f, int32_t bi, const tex_point *at, vec2 uv_dot,
                                   vec2 bary_dot)
{
    const bsdf *b = &s->bsdfs[bi];
    closure_dot cd;
    memset(&cd, 0, sizeof cd);
    cd.reflectance = slot_dot_at(s, f, &b->reflectance, PARAM_BSDF_REFLECTANCE, bi, at, uv_dot, bary_dot);
    cd.specular_reflectance =
        slot_dot_at(s, f, &b->specular_reflectance, PARAM_BSDF_SPECULAR_REFLECTANCE, bi, at, uv_dot, bary_dot);
    cd.specular_transmittance =
        slot_dot_at(s, f, &b->specular_transmittance, PARAM_BSDF_SPECULAR_TRANSMITTANCE, bi, at, uv_dot, bary_dot);
    cd.alpha = slot_dot_at(s, f, &b->alpha, PARAM_BSDF_ALPHA, bi, at, uv_dot, bary_dot).x;
    if (b->anisotropic) cd.alpha_v = slot_dot_at(s, f, &b->alpha_v, PARAM_BSDF_ALPHA_V, bi, at, uv_dot, bary_dot).x;
    if (b->kind == BSDF_BLENDBSDF || b->kind == BSDF_MASK)
        cd.weight = slot_dot_at(s, f, &b->weight, PARAM_BSDF_WEIGHT, bi, at, uv_dot, bary_dot).x;
    if (is_param(f, PARAM_BSDF_ETA, bi)) cd.eta = tan3(f);
    if (is_param(f, PARAM_BSDF_K, bi)) cd.k = tan3(f);
    return cd;
}

/* The tangent of a BSDF value summed over the nodes of its tree (the
 * visitors of bsdf.h), each with its own parameters' tangents. */
/* The tangents of the coordinates of bsdf_eval_d: cos_i, cos_o, cos_io,
 * tan_i, tan_o, and for a normalmap or bumpmap cos_ob and cos_nb. */
typedef struct coord_dot {
    float ci, co, cio, ti, to, cob, cnb;
} coord_dot;

typedef struct value_tangent_ctx {
    const scene *s;
    const fwd_spec *f;
    tex_point at;
    vec2 uv_dot, bary_dot;
    coord_dot k;
    vec3 sum;
} value_tangent_ctx;

static void node_tangent(void *ctx, const bsdf_closure *node, const bsdf_eval_d *d)
{
    value_tangent_ctx *v = ctx;
    closure_dot cd;
    if (node->index >= 0) {
        cd = closure_tangent(v->s, v->f, node->index, &v->at, v->uv_dot, v->bary_dot);
    } else {
        memset(&cd, 0, sizeof cd);
    }
    const coord_dot *k = &v->k;
    vec3 r = bsdf_value_tangent_aniso(d, k->ci, k->co, k->cio, k->ti, k->to, &cd);
    r = v3_add(r, v3_add(v3_scale(d->cos_ob, k->cob), v3_scale(d->cos_nb, k->cnb)));
    v->sum = v3_add(v->sum, r);
}

/* The value (returned) and its tangent *dot at (wi, wo), or of the delta
 * lobe of rec when rec is not NULL, for the closure c of hit h (hit
 * tangent ht). */
static vec3 bsdf_tree_tangent(const scene *s, const fwd_spec *f, const bsdf_closure *c, const surface_hit *h,
                              const hit_tangent *ht, vec3 wi, vec3 wo, const bsdf_sample_rec *rec, const coord_dot *k,
                              vec3 *dot)
{
    value_tangent_ctx v = {s, f, {h->uv, h->shape, h->prim, h->bary}, ht->uv, ht->bary, *k, v3s(0.0f)};
    vec3 r = rec ? d_bsdf_delta_visit(c, wi, rec, node_tangent, &v) : d_bsdf_eval_visit(c, wi, wo, node_tangent, &v);
    *dot = v.sum;
    return r;
}

/* Tangent of the infinite emitter's radiance for escape direction d (the
 * direction is fixed). */
static vec3 env_le_dot(const scene *s, const fwd_spec *f, vec3 d)
{
    if (s->env_emitter == PN_NONE) return v3s(0.0f);
    int32_t ei = s->env_emitter;
    const emitter *e = &s->emitters[ei];
    vec3 r = v3s(0.0f);
    if (e->kind == EMITTER_CONSTANT) {
        if (is_param(f, PARAM_EMITTER_RADIANCE, ei)) r = tan3(f);
    } else if (e->kind == EMITTER_ENVMAP) {
        if (is_param(f, PARAM_EMITTER_SCALE, ei) && e->scale != 0.0f)
            r = v3_scale(emitter_eval_env(s, e, d), f->tangent[0] / e->scale);
        if (is_param(f, PARAM_TEXTURE_DATA, e->tex)) r = v3_add(r, envmap_eval_data_tangent(s, e, d, f->tangent));
    }
    return r;
}

/* The tangents a path carries: of the next ray's origin and direction and
 * of the throughput. */
typedef struct path_tangent {
    vec3 o_dot, d_dot, T_dot;
} path_tangent;

/* The tangents at a shaded vertex: of cos_i, of tan_i = s.wi and of the
 * frame's tangent s (anisotropic BSDFs; zero otherwise); the frame's normal
 * n (the shading normal, or a normalmap's or bumpmap's perturbed normal)
 * and its tangent, and for those the unperturbed normal n_b, its tangent
 * and that of cos_nb = n . n_b (zero otherwise). */
typedef struct frame_dot {
    float ci, ti;
    vec3 s;
    vec3 n, n_dot, nb, nb_dot;
    float cnb;
} frame_dot;

/* The frame tangents of vertex x (hit tangent ht, viewer direction wi_w
 * with tangent wi_w_dot). The perturbed frame of a normalmap or bumpmap
 * follows the surface, the lookup and its own parameters (its texture's
 * texels, the bump scale); its tangent s is not needed (its nested bsdf is
 * isotropic: the loader refuses others). */
static void vertex_frame_dot(const scene *s, const fwd_spec *f, const path_vertex *x, const hit_tangent *ht, vec3 wi_w,
                             vec3 wi_w_dot, frame_dot *fd)
{
    const shape *sh = &s->shapes[x->h.shape];
    const bsdf *b = &s->bsdfs[sh->bsdf];
    bool perturbed = b->kind == BSDF_NORMALMAP || b->kind == BSDF_BUMPMAP;
    frame_motion fm = {&f->st[x->h.shape], ht->ns, ht->p, ht->uv, NULL, 0.0f};
    if (perturbed && b->shading.tex != PN_NONE && is_param(f, PARAM_TEXTURE_DATA, b->shading.tex))
        fm.tex_dot = f->tangent;
    if (is_param(f, PARAM_BSDF_SCALE, sh->bsdf)) fm.scale_dot = f->tangent[0];
    fd->n = x->fr.n;
    fd->n_dot = bsdf_frame_normal_dot(s, b, &x->h, wi_w, &fm);
    fd->nb = bsdf_base_normal(s, b, &x->h, wi_w);
    fd->nb_dot = v3_dot(fd->nb, x->h.ns) < 0.0f ? v3_neg(ht->ns) : perturbed ? ht->ns : v3s(0.0f);
    fd->cnb = v3_dot(fd->n_dot, fd->nb) + v3_dot(fd->n, fd->nb_dot);
    fd->ci = v3_dot(fd->n_dot, wi_w) + v3_dot(fd->n, wi_w_dot);
    fd->s = perturbed ? v3s(0.0f) : bsdf_shading_tangent_dot(s, b, &x->h, ht->ns, ht->p, &f->st[x->h.shape]);
    fd->ti = v3_dot(fd->s, wi_w) + v3_dot(x->fr.s, wi_w_dot);
}

/* Tangent of the next-event estimate N = f * weight * mis/sel of vertex x
 * (drawn by the path step) times its throughput x->T, whose tangent is
 * T_dot. fd: the vertex's frame tangents; wi_w, wi_w_dot: the viewer
 * direction -x->d and its tangent. */
static vec3 nee_forward(const render_view *v, const fwd_spec *f, const path_vertex *x, const hit_tangent *ht,
                        vec3 wi_w, vec3 wi_w_dot, const frame_dot *fd, vec3 T_dot)
{
    const scene *s = v->s;
    const surface_hit *h = &x->h;
    vec3 T = x->T;
    uint32_t idx = x->n.emitter;
    const emitter *e = &s->emitters[idx];
    const emitter_sample es = x->n.es;
    float w = x->n.mis_over_sel;
    vec3 wo = es.wi, wo_dot = v3s(0.0f), weight_dot = v3s(0.0f);
    switch (e->kind) {
    case EMITTER_AREA: {
        /* the light point is the hit of the fixed direction from the moving vertex */
        const shape *lsh = &s->shapes[e->shape];
        surface_hit hl;
        shape_fill_hit(lsh, e->shape, h->p, es.wi, es.dist, es.prim, es.bary, &hl);
        hit_tangent htl;
        shape_hit_tangent(lsh, &hl, h->p, es.wi, ht->p, v3s(0.0f), &f->st[e->shape], &htl);
        weight_dot = v3_scale(slot_dot(s, f, &e->radiance, PARAM_EMITTER_RADIANCE, (int32_t)idx, hl.uv, htl.uv),
                              1.0f / es.pdf);
        break;
    }
    case EMITTER_POINT:
    case EMITTER_SPOT:
    case EMITTER_PROJECTOR: {
        /* wo = (p_L - x)/dist moves with x, and so does the weight (emitter_delta_light: its gradient in x, and
         * its factors for the intensity, the texture and the scale) */
        float dist = es.dist;
        wo_dot = v3_scale(v3_sub(v3_scale(wo, v3_dot(wo, ht->p)), ht->p), 1.0f / dist);
        delta_light dl;
        emitter_delta_light(s, e, h->p, true, &dl);
        weight_dot = v3(v3_dot(dl.grad[0], ht->p), v3_dot(dl.grad[1], ht->p), v3_dot(dl.grad[2], ht->p));
        if (is_param(f, PARAM_EMITTER_INTENSITY, (int32_t)idx))
            weight_dot = v3_add(weight_dot, v3_mul(tan3(f), dl.intensity_factor));
        if (e->kind != EMITTER_POINT)
            weight_dot = v3_add(weight_dot, v3_mul(slot_dot(s, f, &e->radiance, PARAM_EMITTER_RADIANCE, (int32_t)idx,
                                                            dl.uv, v2(0.0f, 0.0f)),
                                                   dl.tex_factor));
        if (is_param(f, PARAM_EMITTER_SCALE, (int32_t)idx))
            weight_dot = v3_add(weight_dot, v3_scale(dl.d_scale, f->tangent[0]));
        break;
    }
    case EMITTER_DIRECTIONAL:
        if (is_param(f, PARAM_EMITTER_IRRADIANCE, (int32_t)idx)) weight_dot = tan3(f);
        break;
    case EMITTER_CONSTANT:
    case EMITTER_ENVMAP:
        weight_dot = v3_scale(env_le_dot(s, f, es.wi), 1.0f / es.pdf);
        break;
    case EMITTER_KIND_COUNT: break;
    }
    coord_dot k = {fd->ci, v3_dot(fd->n_dot, wo) + v3_dot(fd->n, wo_dot), v3_dot(wi_w_dot, wo) + v3_dot(wi_w, wo_dot),
                   fd->ti, v3_dot(fd->s, wo) + v3_dot(x->fr.s, wo_dot),
                   v3_dot(fd->nb_dot, wo) + v3_dot(fd->nb, wo_dot), fd->cnb};
    vec3 f_dot;
    vec3 fv = bsdf_tree_tangent(s, f, &x->bc, h, ht, x->wi_local, x->n.wo_local, NULL, &k, &f_dot);
    vec3 dC = v3_add(v3_add(v3_mul(v3_mul(T_dot, fv), es.weight), v3_mul(v3_mul(T, f_dot), es.weight)),
                     v3_mul(v3_mul(T, fv), weight_dot));
    return v3_scale(dC, w);
}

vec3 delta_direction_dot(vec3 wi, vec3 wi_dot, vec3 n, vec3 n_dot, vec3 wo, float eta)
{
    float c = v3_dot(wi, n);
    float c_dot = v3_dot(wi_dot, n) + v3_dot(wi, n_dot);
    bool refracted = v3_dot(wo, n) * c < 0.0f;
    if (!refracted) {
        /* wo = 2 (wi.n) n - wi */
        return v3_sub(v3_add(v3_scale(n, 2.0f * c_dot), v3_scale(n_dot, 2.0f * c)), wi_dot);
    }
    /* orient the normal to wi's side: wt = -k wi + (k c - ct) n, k = 1/eta,
     * ct = sqrt(1 - k^2 (1 - c^2)) */
    if (c < 0.0f) {
        n = v3_neg(n);
        n_dot = v3_neg(n_dot);
        c = -c;
        c_dot = -c_dot;
    }
    float k = 1.0f / eta;
    float ct = safe_sqrtf(1.0f - k * k * (1.0f - c * c));
    if (!(ct > 1e-6f)) return v3s(0.0f);
    float ct_dot = k * k * c * c_dot / ct;
    return v3_add(v3_add(v3_scale(wi_dot, -k), v3_scale(n, k * c_dot - ct_dot)), v3_scale(n_dot, k * c - ct));
}

/* Tangent of the emission x->E = Le * w seen by vertex x (w detached):
 * the area emitter at the hit (hit tangent ht) or the infinite emitter on
 * an escape, whose direction moves behind delta lobes. */
static vec3 emission_forward(const render_view *v, const fwd_spec *f, const path_vertex *x, const hit_tangent *ht,
                             const path_tangent *t)
{
    const scene *s = v->s;
    vec3 Le_dot;
    if (x->hit) {
        int32_t ei = s->shapes[x->h.shape].emitter;
        Le_dot = slot_dot(s, f, &s->emitters[ei].radiance, PARAM_EMITTER_RADIANCE, ei, x->h.uv, ht->uv);
    } else {
        const emitter *e = &s->emitters[s->env_emitter];
        Le_dot = env_le_dot(s, f, x->d);
        if (e->kind == EMITTER_ENVMAP && !v3_is_zero(t->d_dot))
            Le_dot = v3_add(Le_dot, envmap_eval_dir_tangent(s, e, x->d, t->d_dot));
    }
    return v3_scale(v3_add(v3_mul(t->T_dot, x->Le), v3_mul(x->T, Le_dot)), x->w);
}

/* Moves the tangents over the continuation of vertex x: (T w)' = T' w +
 * T f' / pdf with w = f / pdf (times Russian roulette's 1/q), the next
 * origin with the hit, the next direction with the normal behind a delta
 * lobe. */
static void continuation_forward(const scene *s, const fwd_spec *f, const path_vertex *x, const hit_tangent *ht,
                                 vec3 wi_w, vec3 wi_w_dot, const frame_dot *fd, path_tangent *t)
{
    const bsdf_sample_rec *bs = &x->bs;
    vec3 w_dot, next_d_dot = v3s(0.0f);
    if (!bs->delta) {
        coord_dot k = {fd->ci, v3_dot(fd->n_dot, x->wo), v3_dot(wi_w_dot, x->wo), fd->ti, v3_dot(fd->s, x->wo),
                       v3_dot(fd->nb_dot, x->wo), fd->cnb};
        bsdf_tree_tangent(s, f, &x->bc, &x->h, ht, x->wi_local, bs->wo, NULL, &k, &w_dot);
        w_dot = v3_scale(w_dot, 1.0f / bs->pdf);
    } else {
        /* the direction follows the frame's normal; cos_ob follows the direction */
        next_d_dot = delta_direction_dot(wi_w, wi_w_dot, fd->n, fd->n_dot, x->wo, bs->eta);
        coord_dot k = {fd->ci, 0.0f, 0.0f, 0.0f, 0.0f, v3_dot(fd->nb_dot, x->wo) + v3_dot(fd->nb, next_d_dot), fd->cnb};
        bsdf_tree_tangent(s, f, &x->bc, &x->h, ht, x->wi_local, bs->wo, bs, &k, &w_dot);
        w_dot = v3_scale(w_dot, 1.0f / bs->pdf);
    }
    t->T_dot = v3_add(v3_mul(t->T_dot, bs->weight), v3_mul(x->T, w_dot));
    if (x->rr != 1.0f) t->T_dot = v3_scale(t->T_dot, x->rr);
    t->o_dot = ht->p;
    t->d_dot = next_d_dot;
}

/* Tangent of vertex x's emitter-outline sample (emitter_outline.h): its
 * value times the outline's normal speed relative to the vertex,
 * n_b . (xdot_b - xdot), xdot = x_dot the hit's own tangent. */
static vec3 outline_forward(const render_view *v, const fwd_spec *f, const path_vertex *x, vec3 x_dot)
{
    const bsample *b = &x->ol.b;
    const shape *sh = &v->s->shapes[b->shape];
    vec3 xb_dot = shape_xb_velocity(sh, &f->outlines->bs->shapes[b->bshape], b, &f->st[b->shape]);
    float vn = v3_dot(b->nb, v3_sub(xb_dot, x_dot));
    return v3_scale(v3_mul(x->T, x->ol.value), vn);
}

vec3 path_li_forward(const render_view *v, const fwd_spec *f, int max_depth, vec3 o, vec3 d, float tmin,
                     float tmax, rng *r, path_counters *c)
{
    const scene *s = v->s;
    vec3 L_dot = v3s(0.0f);
    path_tangent t = {v3s(0.0f), v3s(0.0f), v3s(0.0f)};
    path_state st;
    if (!path_start(&st, o, d, tmin, tmax, 0, max_depth, s->integrator.hide_emitters)) return L_dot;
    st.pairs = s->integrator.antithetic;
    path_vertex x;
    /* the second branch of an antithetic pair (path_step.h), traced once the first ends */
    bool pending = false;
    path_state st2;
    path_tangent t2;
    rng r2;
    int depth2 = 0;
    for (int depth = 0;; ++depth) {
        path_step(v, &st, NULL, &x, r, c);
        path_outline(v, f->outlines, &x, depth, r, c);
        if (!x.hit) {
            if (!x.hidden && s->env_emitter != PN_NONE) L_dot = v3_add(L_dot, emission_forward(v, f, &x, NULL, &t));
            goto branch_end;
        }
        const shape *sh = &s->shapes[x.h.shape];
        hit_tangent ht;
        shape_hit_tangent(sh, &x.h, x.o, x.d, t.o_dot, t.d_dot, &f->st[x.h.shape], &ht);
        if (!x.hidden && sh->emitter != PN_NONE && !v3_is_zero(x.Le))
            L_dot = v3_add(L_dot, emission_forward(v, f, &x, &ht, &t));
        if (!x.shaded) goto branch_end;

        vec3 wi_w = v3_neg(x.d), wi_w_dot = v3_neg(t.d_dot);
        frame_dot fd;
        vertex_frame_dot(s, f, &x, &ht, wi_w, wi_w_dot, &fd);
        if (x.nee_drawn)
            L_dot = v3_add(L_dot, x.nee ? nee_forward(v, f, &x, &ht, wi_w, wi_w_dot, &fd, t.T_dot) : v3s(0.0f));
        if (x.outline) L_dot = v3_add(L_dot, outline_forward(v, f, &x, ht.p));
        if (x.pair) {
            /* the pair's second record leaves the same vertex with the same prefix tangents */
            path_vertex x2 = x;
            t2 = t;
            path_pair(v, &x2, &st2, &r2, c);
            if (x2.nee) L_dot = v3_add(L_dot, nee_forward(v, f, &x2, &ht, wi_w, wi_w_dot, &fd, t.T_dot));
            if (x2.sampled) {
                continuation_forward(s, f, &x2, &ht, wi_w, wi_w_dot, &fd, &t2);
                pending = !(v3_is_zero(st2.thr) && v3_is_zero(t2.T_dot));
                depth2 = depth;
            }
        }
        if (!x.sampled) goto branch_end;
        continuation_forward(s, f, &x, &ht, wi_w, wi_w_dot, &fd, &t);
        /* a path whose throughput vanished still carries its tangent */
        if (v3_is_zero(st.thr) && v3_is_zero(t.T_dot)) goto branch_end;
        continue;
    branch_end:
        /* the branch ended: the path ends, or its pair's second branch goes on */
        if (!pending) break;
        pending = false;
        st = st2;
        t = t2;
        *r = r2;
        depth = depth2;
    }
    return L_dot;
}
