/* Reverse mode of the continuous term (DESIGN.md sections 2 and 4). The
 * forward pass replays path.c's path tracer and records each vertex (the
 * ray that found it, its hit, BSDF closure, the emission and next-event
 * terms and the sampled BSDF weight); the reverse sweep runs from the last
 * vertex to the first. With A_i the radiance arriving at vertex i without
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

#include "emitters/emitter.h"
#include "math/warp.h"
#include "render/derivative.h"
#include "textures/texture.h"

/* ---- object -> parameter lookup -------------------------------------- */

static int32_t *fill(uint32_t n)
{
    int32_t *a = malloc(sizeof(int32_t) * (n ? n : 1u));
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
    ix->texture_data = fill(s->texture_count);
    bool ok = ix->shape_positions && ix->shape_normals && ix->shape_texcoords && ix->sphere_center &&
              ix->sphere_radius && ix->texture_data;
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
        case PARAM_BSDF_REFLECTANCE:
        case PARAM_BSDF_SPECULAR_REFLECTANCE:
        case PARAM_BSDF_SPECULAR_TRANSMITTANCE:
        case PARAM_BSDF_ALPHA:
        case PARAM_BSDF_ETA:
        case PARAM_BSDF_K: ix->bsdf_slot[p->kind][o] = (int32_t)i; break;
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
    free(ix->shape_positions);
    free(ix->shape_normals);
    free(ix->shape_texcoords);
    free(ix->sphere_center);
    free(ix->sphere_radius);
    free(ix->texture_data);
    for (int k = 0; k < PARAM_KIND_COUNT; ++k) {
        free(ix->bsdf_slot[k]);
        free(ix->emitter_slot[k]);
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

/* Adjoints of a BSDF value with Jacobian dd, for value adjoint a: onto the
 * coordinates (returned in *ci, *co, *cio) and the closure's parameters. */
static void bsdf_value_adjoint(const scene *s, const param_index *ix, grad_buffers *gb, int32_t bi, vec2 uv,
                               const bsdf_eval_d *dd, vec3 a, float *ci, float *co, float *cio, vec2 *uv_bar)
{
    const bsdf *b = &s->bsdfs[bi];
    *ci += v3_dot(a, dd->cos_i);
    *co += v3_dot(a, dd->cos_o);
    *cio += v3_dot(a, dd->cos_io);
    slot_adjoint(s, ix, gb, &b->reflectance, ix->bsdf_slot[PARAM_BSDF_REFLECTANCE][bi], uv, v3_mul(a, dd->reflectance), uv_bar);
    slot_adjoint(s, ix, gb, &b->specular_reflectance, ix->bsdf_slot[PARAM_BSDF_SPECULAR_REFLECTANCE][bi], uv,
                 v3_mul(a, dd->specular_reflectance), uv_bar);
    slot_adjoint(s, ix, gb, &b->specular_transmittance, ix->bsdf_slot[PARAM_BSDF_SPECULAR_TRANSMITTANCE][bi], uv,
                 v3_mul(a, dd->specular_transmittance), uv_bar);
    /* alpha is a scalar (the texture's first channel) */
    float abar = v3_dot(a, dd->alpha);
    if (abar != 0.0f) slot_adjoint(s, ix, gb, &b->alpha, ix->bsdf_slot[PARAM_BSDF_ALPHA][bi], uv, v3(abar, 0.0f, 0.0f), uv_bar);
    add_rgb(gb, ix, ix->bsdf_slot[PARAM_BSDF_ETA][bi], v3_mul(a, dd->eta));
    add_rgb(gb, ix, ix->bsdf_slot[PARAM_BSDF_K][bi], v3_mul(a, dd->k));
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
    if (sh->normals)
        g.normals = gbuf(gb, ix->shape_normals[si]);
    else if (sh->derived_normals && g.positions)
        g.normals = derived_bar[si]; /* converted to positions after the pass */
    return g;
}

/* ---- the recorded path ---------------------------------------------- */

typedef struct rvertex {
    vec3 o, d;                 /* the ray that found this vertex */
    surface_hit h;
    vec3 T;                    /* throughput before the vertex */
    vec3 E;                    /* emission seen here, MIS-weighted (no prefix) */
    /* next-event estimate */
    bool nee;
    uint32_t nee_emitter;
    emitter_sample es;
    vec3 nee_f;                /* BSDF value toward the light */
    float nee_scale;           /* MIS weight / selection probability */
    vec3 N;                    /* its contribution (no prefix) */
    /* the sampled continuation */
    bool next;
    bsdf_sample_rec bs;
    vec3 wo;
    vec3 w;                    /* bs.weight / q (Russian roulette) */
    float rr;                  /* 1/q */
} rvertex;

#define MAX_RECORDED 1024

static float select_pdf(const scene *s) { return s->emitter_count ? 1.0f / (float)s->emitter_count : 0.0f; }

/* The forward replay of path_li, recording vertices. Returns the count; the
 * escape of the last ray (if any) sets *env_d / *env_E. */
static int record_path(const render_view *v, int max_depth, vec3 o, vec3 d, float tmin, float tmax, rng *r,
                       path_counters *c, rvertex *vs, bool *escaped, vec3 *env_E, float *env_w)
{
    const scene *s = v->s;
    const integrator *it = &s->integrator;
    vec3 T = v3s(1.0f);
    float eta = 1.0f, prev_pdf = 1.0f;
    bool prev_delta = true;
    vec3 prev_p = o;
    int n = 0;
    *escaped = false;
    *env_E = v3s(0.0f);
    *env_w = 0.0f;
    if (max_depth < 0) max_depth = INT32_MAX;
    if (max_depth == 0) return 0;
    for (int depth = 0; n < MAX_RECORDED; ++depth) {
        bool hidden = depth == 0 && it->hide_emitters;
        rvertex *x = &vs[n];
        memset(x, 0, sizeof *x);
        if (!trace_ray(v, o, d, tmin, tmax, &x->h, c)) {
            if (!hidden && s->env_emitter != PN_NONE) {
                const emitter *e = &s->emitters[s->env_emitter];
                vec3 Le = emitter_eval_env(s, e, d);
                float w = prev_delta ? 1.0f : mis_power(prev_pdf, emitter_pdf_env(s, e, d) * select_pdf(s));
                *env_E = v3_scale(Le, w);
                *env_w = w;
                *escaped = true;
            }
            break;
        }
        x->o = o;
        x->d = d;
        x->T = T;
        ++n;
        const surface_hit *h = &x->h;
        const shape *sh = &s->shapes[h->shape];
        if (!hidden && sh->emitter != PN_NONE) {
            const emitter *e = &s->emitters[sh->emitter];
            vec3 Le = emitter_eval_area(s, e, h, v3_neg(d));
            if (!v3_is_zero(Le)) {
                float w = prev_delta ? 1.0f : mis_power(prev_pdf, emitter_pdf_area_hit(s, e, prev_p, h) * select_pdf(s));
                x->E = v3_scale(Le, w);
            }
        }
        if (depth + 1 >= max_depth) break;
        bsdf_closure bc = bsdf_resolve(s, &s->bsdfs[sh->bsdf], h->uv);
        frame fr = frame_from_normal(h->ns);
        vec3 wi_local = frame_to_local(fr, v3_neg(d));
        nee_rec nr;
        if (bsdf_has_smooth(&bc) && nee_sample(v, h, fr, &bc, wi_local, r, 1.0f, 1.0f, c, &nr)) {
            x->nee = true;
            x->nee_emitter = nr.emitter;
            x->es = nr.es;
            x->nee_f = nr.f;
            x->nee_scale = nr.mis_over_sel;
            x->N = v3_scale(v3_mul(nr.f, nr.es.weight), nr.mis_over_sel);
        }
        float u1 = rng_next_float(r);
        vec2 u2 = v2(rng_next_float(r), rng_next_float(r));
        bsdf_sample_rec bs;
        if (!bsdf_sample(&bc, wi_local, u1, u2, &bs)) break;
        vec3 wo = frame_to_world(fr, bs.wo);
        if ((v3_dot(wo, h->ng) > 0.0f) != (bs.wo.z > 0.0f) && !bs.delta) break;
        x->next = true;
        x->bs = bs;
        x->wo = wo;
        x->rr = 1.0f;
        eta *= bs.eta;
        vec3 Tn = v3_mul(T, bs.weight);
        prev_pdf = bs.pdf;
        prev_delta = bs.delta;
        prev_p = h->p;
        o = spawn_origin(h->p, h->ng, wo);
        d = wo;
        tmin = 0.0f;
        tmax = INFINITY;
        if (depth + 1 >= it->rr_depth) {
            float tmx = v3_max_comp(Tn) * eta * eta;
            float q = fminf(tmx, 0.95f);
            if (!(rng_next_float(r) < q)) {
                x->next = false;
                break;
            }
            x->rr = 1.0f / q;
        }
        x->w = v3_scale(bs.weight, x->rr);
        T = v3_scale(Tn, x->rr);
        if (v3_is_zero(T)) {
            x->next = false;
            break;
        }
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
static bool path_finite(const rvertex *vs, int n, vec3 env_E)
{
    if (!v3_is_finite(env_E)) return false;
    for (int i = 0; i < n; ++i) {
        const rvertex *x = &vs[i];
        if (!v3_is_finite(x->T) || !v3_is_finite(x->E) || !v3_is_finite(x->N) || !v3_is_finite(x->w) ||
            !v3_is_finite(x->h.p) || !v3_is_finite(x->h.ns))
            return false;
    }
    return true;
}

/* Returns false (and writes nothing) when the path had non-finite values. */
static bool backward_path(const render_view *v, const param_index *ix, int max_depth, vec3 o, vec3 d, float tmin,
                          float tmax, vec3 abar, rng *r, grad_buffers *gb, float *const *derived_bar, rvertex *vs,
                          path_counters *c)
{
    const scene *s = v->s;
    bool escaped;
    vec3 env_E;
    float env_w;
    int n = record_path(v, max_depth, o, d, tmin, tmax, r, c, vs, &escaped, &env_E, &env_w);
    if (!path_finite(vs, n, env_E)) return false;
    /* A_{n}: what arrives at the last vertex along its continuation */
    vec3 A_next = v3s(0.0f);
    if (escaped) {
        vec3 Tn = n > 0 ? v3_mul(vs[n - 1].T, vs[n - 1].w) : v3s(1.0f);
        vec3 dn = n > 0 ? vs[n - 1].wo : d;
        /* E = Le(d) * w with the MIS weight w detached */
        env_adjoint(s, ix, gb, dn, v3_scale(v3_mul(abar, Tn), env_w));
        A_next = env_E;
    }
    vec3 p_bar_next = v3s(0.0f);   /* adjoint of this vertex's position from the next ray's origin */
    vec3 wo_bar_next = v3s(0.0f);  /* adjoint of the outgoing direction (delta lobes only) */
    if (escaped && n > 0 && vs[n - 1].bs.delta && s->env_emitter != PN_NONE &&
        s->emitters[s->env_emitter].kind == EMITTER_ENVMAP) {
        /* the escape direction follows the last (delta) vertex's normal */
        vec3 Tn = v3_mul(vs[n - 1].T, vs[n - 1].w);
        wo_bar_next = d_envmap_eval_dir(s, &s->emitters[s->env_emitter], vs[n - 1].wo, v3_scale(v3_mul(abar, Tn), env_w));
    }
    for (int i = n - 1; i >= 0; --i) {
        rvertex *x = &vs[i];
        const surface_hit *h = &x->h;
        const shape *sh = &s->shapes[h->shape];
        vec3 Abar = v3_mul(abar, x->T);
        vec3 A_in = v3_add(v3_add(x->E, x->N), x->next ? v3_mul(x->w, A_next) : v3s(0.0f));
        vec3 p_bar = p_bar_next, ns_bar = v3s(0.0f), wi_bar = v3s(0.0f);
        vec2 uv_bar = v2(0.0f, 0.0f);
        vec3 wi = v3_neg(x->d);

        /* emission seen at this vertex */
        if (!v3_is_zero(x->E)) {
            const emitter *e = &s->emitters[sh->emitter];
            vec3 Le = emitter_eval_area(s, e, h, wi);
            /* E = Le * w with w detached: dE = dLe * (E / Le) channel-wise */
            vec3 wmis = v3(Le.x != 0.0f ? x->E.x / Le.x : 0.0f, Le.y != 0.0f ? x->E.y / Le.y : 0.0f,
                           Le.z != 0.0f ? x->E.z / Le.z : 0.0f);
            slot_adjoint(s, ix, gb, &e->radiance, ix->emitter_slot[PARAM_EMITTER_RADIANCE][sh->emitter], h->uv,
                         v3_mul(Abar, wmis), &uv_bar);
        }

        bool shaded = x->nee || x->next;
        bsdf_closure bc;
        frame fr;
        vec3 wi_local = v3s(0.0f);
        if (shaded) {
            bc = bsdf_resolve(s, &s->bsdfs[sh->bsdf], h->uv);
            fr = frame_from_normal(h->ns);
            wi_local = frame_to_local(fr, wi);
        }
        float ci_bar = 0.0f;

        /* next-event estimate: N = f * weight * scale */
        if (x->nee) {
            const emitter *e = &s->emitters[x->nee_emitter];
            const emitter_sample *es = &x->es;
            vec3 wo = es->wi;
            vec3 wo_local = frame_to_local(fr, wo);
            bsdf_eval_d dd;
            d_bsdf_eval(&bc, wi_local, wo_local, &dd);
            vec3 f_bar = v3_scale(v3_mul(Abar, es->weight), x->nee_scale);
            vec3 weight_bar = v3_scale(v3_mul(Abar, x->nee_f), x->nee_scale);
            float co_bar = 0.0f, cio_bar = 0.0f;
            bsdf_value_adjoint(s, ix, gb, sh->bsdf, h->uv, &dd, f_bar, &ci_bar, &co_bar, &cio_bar, &uv_bar);
            vec3 wo_bar = v3s(0.0f);
            switch (e->kind) {
            case EMITTER_AREA: {
                /* weight = Le(x_L) / pdf; x_L = hit of the fixed direction from x */
                const shape *lsh = &s->shapes[e->shape];
                surface_hit hl;
                shape_fill_hit(lsh, e->shape, h->p, wo, es->dist, es->prim, es->bary, &hl);
                vec2 uvl_bar = v2(0.0f, 0.0f);
                slot_adjoint(s, ix, gb, &e->radiance, ix->emitter_slot[PARAM_EMITTER_RADIANCE][x->nee_emitter], hl.uv,
                             v3_scale(weight_bar, 1.0f / es->pdf), &uvl_bar);
                if (uvl_bar.x != 0.0f || uvl_bar.y != 0.0f) {
                    hit_adjoint ha;
                    memset(&ha, 0, sizeof ha);
                    ha.uv = uvl_bar;
                    vec3 ob = v3s(0.0f), db = v3s(0.0f);
                    shape_grad g = shape_buffers(s, ix, gb, derived_bar, e->shape);
                    d_shape_hit(lsh, &hl, h->p, wo, &ha, &ob, &db, &g);
                    p_bar = v3_add(p_bar, ob);
                }
                break;
            }
            case EMITTER_POINT: {
                float dist = es->dist;
                vec3 I = e->intensity;
                /* weight = I / dist^2, dist = |p_L - x|: d weight/dx = I 2 wo / dist^3 */
                p_bar = v3_add(p_bar, v3_scale(wo, 2.0f * v3_dot(weight_bar, I) / (dist * dist * dist)));
                add_rgb(gb, ix, ix->emitter_slot[PARAM_EMITTER_INTENSITY][x->nee_emitter],
                        v3_scale(weight_bar, 1.0f / (dist * dist)));
                /* wo = (p_L - x)/dist moves with x: wo_bar onto x */
                wo_bar = v3_add(v3_scale(h->ns, co_bar), v3_scale(wi, cio_bar));
                vec3 proj = v3_sub(wo_bar, v3_scale(wo, v3_dot(wo, wo_bar)));
                p_bar = v3_sub(p_bar, v3_scale(proj, 1.0f / dist));
                break;
            }
            case EMITTER_DIRECTIONAL:
                add_rgb(gb, ix, ix->emitter_slot[PARAM_EMITTER_IRRADIANCE][x->nee_emitter], weight_bar);
                break;
            case EMITTER_CONSTANT:
            case EMITTER_ENVMAP:
                env_adjoint(s, ix, gb, wo, v3_scale(weight_bar, 1.0f / es->pdf));
                break;
            case EMITTER_KIND_COUNT: break;
            }
            /* cos_o = ns.wo, cos_io = wi.wo (wo fixed but for point lights, done above) */
            ns_bar = v3_add(ns_bar, v3_scale(wo, co_bar));
            wi_bar = v3_add(wi_bar, v3_scale(wo, cio_bar));
        }

        /* the sampled continuation: w = f / pdf (pdf detached), times 1/q */
        if (x->next) {
            vec3 wbar = v3_scale(v3_mul(Abar, A_next), x->rr / x->bs.pdf);
            bsdf_eval_d dd;
            float co_bar = 0.0f, cio_bar = 0.0f;
            if (!x->bs.delta) {
                d_bsdf_eval(&bc, wi_local, x->bs.wo, &dd);
                bsdf_value_adjoint(s, ix, gb, sh->bsdf, h->uv, &dd, wbar, &ci_bar, &co_bar, &cio_bar, &uv_bar);
                ns_bar = v3_add(ns_bar, v3_scale(x->wo, co_bar));
                wi_bar = v3_add(wi_bar, v3_scale(x->wo, cio_bar));
            } else {
                d_bsdf_delta(&bc, wi_local, &x->bs, &dd);
                bsdf_value_adjoint(s, ix, gb, sh->bsdf, h->uv, &dd, wbar, &ci_bar, &co_bar, &cio_bar, &uv_bar);
                /* the outgoing direction follows the normal */
                d_delta_direction(wi, h->ns, x->wo, x->bs.eta, wo_bar_next, &wi_bar, &ns_bar);
            }
        }
        /* cos_i = ns.wi */
        ns_bar = v3_add(ns_bar, v3_scale(wi, ci_bar));
        wi_bar = v3_add(wi_bar, v3_scale(h->ns, ci_bar));

        /* onto the hit: its position, shading normal and uv */
        hit_adjoint ha;
        memset(&ha, 0, sizeof ha);
        ha.p = p_bar;
        ha.ns = ns_bar;
        ha.uv = uv_bar;
        vec3 o_bar = v3s(0.0f), d_bar = v3_neg(wi_bar);
        shape_grad g = shape_buffers(s, ix, gb, derived_bar, h->shape);
        d_shape_hit(sh, h, x->o, x->d, &ha, &o_bar, &d_bar, &g);
        p_bar_next = o_bar;      /* the origin was the previous vertex */
        wo_bar_next = d_bar;     /* the direction was the previous vertex's outgoing one */
        A_next = A_in;
    }
    return true;
}

/* ---- the pass ------------------------------------------------------- */

bool path_li_backward(const render_view *v, const param_index *ix, int max_depth, vec3 o, vec3 d, float tmin,
                      float tmax, vec3 adjoint, rng *r, bwd_worker *w, path_counters *c)
{
    return backward_path(v, ix, max_depth, o, d, tmin, tmax, adjoint, r, &w->gb, w->derived_bar, w->vs, c);
}

pn_status bwd_worker_init(bwd_worker *w, const scene *s, const param_table *tab, errbuf *err)
{
    memset(w, 0, sizeof *w);
    w->gb.count = tab->count;
    w->gb.g = calloc(tab->count ? tab->count : 1u, sizeof(float *));
    w->acc = calloc(tab->count ? tab->count : 1u, sizeof(double *));
    w->derived_bar = calloc(s->shape_count ? s->shape_count : 1u, sizeof(float *));
    w->vs = malloc(sizeof(rvertex) * (MAX_RECORDED + 1));
    if (!w->gb.g || !w->acc || !w->derived_bar || !w->vs) goto oom;
    for (uint32_t i = 0; i < tab->count; ++i) {
        w->gb.g[i] = calloc(tab->items[i].size ? tab->items[i].size : 1u, sizeof(float));
        if (!w->gb.g[i]) goto oom;
        if (tab->items[i].size <= PN_SMALL_PARAM) {
            w->acc[i] = calloc(tab->items[i].size ? tab->items[i].size : 1u, sizeof(double));
            if (!w->acc[i]) goto oom;
        }
    }
    for (uint32_t i = 0; i < s->shape_count; ++i) {
        const shape *sh = &s->shapes[i];
        if (sh->kind == SHAPE_MESH && sh->derived_normals) {
            w->derived_bar[i] = calloc((size_t)sh->vertex_count * 3u, sizeof(float));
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
        for (uint32_t i = 0; i < w->gb.count; ++i) free(w->gb.g[i]);
    if (w->acc)
        for (uint32_t i = 0; i < w->gb.count; ++i) free(w->acc[i]);
    free(w->gb.g);
    free(w->acc);
    if (w->derived_bar)
        for (uint32_t i = 0; i < w->shape_count; ++i) free(w->derived_bar[i]);
    free(w->derived_bar);
    free(w->vs);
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

bool bwd_derived_to_positions(const scene *s, const param_index *ix, bwd_worker *ws, uint32_t n, float *const *grads)
{
    for (uint32_t si = 0; si < s->shape_count; ++si) {
        const shape *sh = &s->shapes[si];
        int32_t pk = ix->shape_positions[si];
        if (n == 0 || !ws[0].derived_bar[si] || pk < 0 || !grads[pk]) continue;
        float *nb = ws[0].derived_bar[si];
        for (uint32_t i = 1; i < n; ++i)
            for (size_t e = 0; e < (size_t)sh->vertex_count * 3u; ++e) nb[e] += ws[i].derived_bar[si][e];
        if (!d_mesh_derived_normals(sh, nb, grads[pk])) return false;
        for (uint32_t i = 0; i < n; ++i) memset(ws[i].derived_bar[si], 0, sizeof(float) * (size_t)sh->vertex_count * 3u);
    }
    return true;
}
