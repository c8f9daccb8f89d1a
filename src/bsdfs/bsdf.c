/* BSDF dispatch: resolves textured parameters into a closure and forwards
 * eval/pdf/sample to the kind's file, handling the twosided flag (mirror both
 * directions to the upper side for opaque kinds, as Mitsuba's "twosided"). */
#include "bsdfs/bsdf.h"

#include <stdint.h>
#include <string.h>

#include "bsdfs/kinds.h"
#include "bsdfs/microfacet.h"
#include "textures/texture.h"

void bsdf_precompute(bsdf *b)
{
    if (b->kind == BSDF_ROUGHPLASTIC) roughplastic_precompute(b);
}

bsdf_closure bsdf_resolve(const scene *s, const bsdf *b, vec2 uv)
{
    tex_point at = tex_point_uv(uv);
    return bsdf_resolve_at(s, b, &at);
}

bsdf_closure bsdf_resolve_at(const scene *s, const bsdf *b, const tex_point *at)
{
    bsdf_closure c;
    memset(&c, 0, sizeof c);
    c.kind = b->kind;
    c.twosided = b->twosided;
    c.distribution = b->distribution;
    c.sample_visible = b->sample_visible;
    c.eta = b->eta;
    c.k = b->k;
    c.eta_rel = b->ext_ior > 0.0f ? b->int_ior / b->ext_ior : b->int_ior;
    c.nonlinear = b->nonlinear;
    c.alpha = PN_MIN_ALPHA;
    c.index = -1;
    if (s && s->bsdfs) { /* s may be NULL for an untextured bsdf outside any scene */
        uintptr_t addr = (uintptr_t)b, lo = (uintptr_t)s->bsdfs;
        if (addr >= lo && addr < lo + sizeof(bsdf) * s->bsdf_count) c.index = (int32_t)((addr - lo) / sizeof(bsdf));
    }
    c.scene = s;
    c.at = *at;
    c.base_n = v3(0.0f, 0.0f, 1.0f);
    c.shadowing = false;
    /* look up only the textures the kind reads */
    switch (b->kind) {
    case BSDF_DIFFUSE:
        c.reflectance = tparam_eval_at(s, &b->reflectance, at);
        break;
    case BSDF_CONDUCTOR:
        c.specular_reflectance = tparam_eval_at(s, &b->specular_reflectance, at);
        break;
    case BSDF_ROUGHCONDUCTOR:
        c.specular_reflectance = tparam_eval_at(s, &b->specular_reflectance, at);
        c.alpha = tparam_eval_at(s, &b->alpha, at).x;
        if (b->anisotropic) {
            c.anisotropic = true;
            c.alpha_v = tparam_eval_at(s, &b->alpha_v, at).x;
        }
        break;
    case BSDF_DIELECTRIC:
    case BSDF_THINDIELECTRIC:
        c.specular_reflectance = tparam_eval_at(s, &b->specular_reflectance, at);
        c.specular_transmittance = tparam_eval_at(s, &b->specular_transmittance, at);
        break;
    case BSDF_ROUGHDIELECTRIC:
        c.specular_reflectance = tparam_eval_at(s, &b->specular_reflectance, at);
        c.specular_transmittance = tparam_eval_at(s, &b->specular_transmittance, at);
        c.alpha = tparam_eval_at(s, &b->alpha, at).x;
        break;
    case BSDF_PLASTIC:
        c.reflectance = tparam_eval_at(s, &b->reflectance, at);
        c.specular_reflectance = tparam_eval_at(s, &b->specular_reflectance, at);
        break;
    case BSDF_ROUGHPLASTIC:
        c.reflectance = tparam_eval_at(s, &b->reflectance, at);
        c.specular_reflectance = tparam_eval_at(s, &b->specular_reflectance, at);
        c.alpha = b->alpha.value.x;
        c.rough_t = b->rough_transmittance;
        c.rough_fdr_int = b->rough_internal_reflectance;
        break;
    case BSDF_NORMALMAP:
    case BSDF_BUMPMAP:
        c.shadowing = b->shadowing; /* the frame is bsdf_at_hit's */
        break;
    case BSDF_BLENDBSDF:
    case BSDF_MASK: {
        float w = tparam_eval_at(s, &b->weight, at).x;
        c.weight_clipped = !(w > 0.0f && w < 1.0f);
        c.weight = w > 0.0f ? (w < 1.0f ? w : 1.0f) : 0.0f; /* NaN -> 0 */
        break;
    }
    case BSDF_KIND_COUNT:
        break;
    }
    /* as Mitsuba: roughness below 1e-4 overflows D (NaN -> the minimum too) */
    c.alpha = c.alpha > PN_MIN_ALPHA ? c.alpha : PN_MIN_ALPHA;
    c.alpha_v = c.alpha_v > PN_MIN_ALPHA ? c.alpha_v : PN_MIN_ALPHA;
    return c;
}

/* Opaque kinds honour the twosided flag; dielectrics are two-sided anyway. */
static bool mirrors_to_upper(const bsdf_closure *c, vec3 wi)
{
    if (!c->twosided || !(wi.z < 0.0f)) return false;
    switch (c->kind) {
    case BSDF_DIFFUSE:
    case BSDF_CONDUCTOR:
    case BSDF_ROUGHCONDUCTOR:
    case BSDF_PLASTIC:
    case BSDF_ROUGHPLASTIC:
    case BSDF_BLENDBSDF: /* a twosided blend or mask mirrors for its nested bsdfs, as Mitsuba's twosided */
    case BSDF_MASK:
        return true;
    case BSDF_DIELECTRIC:
    case BSDF_ROUGHDIELECTRIC:
    case BSDF_THINDIELECTRIC:
    case BSDF_NORMALMAP: /* a twosided one is mirrored by its frame (bsdf_at_hit) */
    case BSDF_BUMPMAP:
    case BSDF_KIND_COUNT:
        return false;
    }
    return false;
}

vec3 bsdf_eval(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    if (mirrors_to_upper(c, wi)) {
        wi.z = -wi.z;
        wo.z = -wo.z;
    }
    switch (c->kind) {
    case BSDF_DIFFUSE: return diffuse_eval(c, wi, wo);
    case BSDF_ROUGHCONDUCTOR: return roughconductor_eval(c, wi, wo);
    case BSDF_ROUGHDIELECTRIC: return roughdielectric_eval(c, wi, wo);
    case BSDF_PLASTIC: return plastic_eval(c, wi, wo);
    case BSDF_ROUGHPLASTIC: return roughplastic_eval(c, wi, wo);
    case BSDF_BLENDBSDF: return blendbsdf_eval(c, wi, wo);
    case BSDF_MASK: return mask_eval(c, wi, wo);
    case BSDF_NORMALMAP:
    case BSDF_BUMPMAP: return normalmap_eval(c, wi, wo);
    case BSDF_CONDUCTOR:
    case BSDF_DIELECTRIC:
    case BSDF_THINDIELECTRIC:
    case BSDF_KIND_COUNT:
        return v3s(0.0f); /* delta lobes only */
    }
    return v3s(0.0f);
}

float bsdf_pdf(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    if (mirrors_to_upper(c, wi)) {
        wi.z = -wi.z;
        wo.z = -wo.z;
    }
    switch (c->kind) {
    case BSDF_DIFFUSE: return diffuse_pdf(c, wi, wo);
    case BSDF_ROUGHCONDUCTOR: return roughconductor_pdf(c, wi, wo);
    case BSDF_ROUGHDIELECTRIC: return roughdielectric_pdf(c, wi, wo);
    case BSDF_PLASTIC: return plastic_pdf(c, wi, wo);
    case BSDF_ROUGHPLASTIC: return roughplastic_pdf(c, wi, wo);
    case BSDF_BLENDBSDF: return blendbsdf_pdf(c, wi, wo);
    case BSDF_MASK: return mask_pdf(c, wi, wo);
    case BSDF_NORMALMAP:
    case BSDF_BUMPMAP: return normalmap_pdf(c, wi, wo);
    case BSDF_CONDUCTOR:
    case BSDF_DIELECTRIC:
    case BSDF_THINDIELECTRIC:
    case BSDF_KIND_COUNT:
        return 0.0f;
    }
    return 0.0f;
}

bool bsdf_sample(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out)
{
    memset(out, 0, sizeof *out);
    bool flip = mirrors_to_upper(c, wi);
    if (flip) wi.z = -wi.z;
    bool ok = false;
    switch (c->kind) {
    case BSDF_DIFFUSE: ok = diffuse_sample(c, wi, u2, out); break;
    case BSDF_CONDUCTOR: ok = conductor_sample(c, wi, out); break;
    case BSDF_ROUGHCONDUCTOR: ok = roughconductor_sample(c, wi, u2, out); break;
    case BSDF_DIELECTRIC: ok = dielectric_sample(c, wi, u1, out); break;
    case BSDF_ROUGHDIELECTRIC: ok = roughdielectric_sample(c, wi, u1, u2, out); break;
    case BSDF_PLASTIC: ok = plastic_sample(c, wi, u1, u2, out); break;
    case BSDF_ROUGHPLASTIC: ok = roughplastic_sample(c, wi, u1, u2, out); break;
    case BSDF_THINDIELECTRIC: ok = thindielectric_sample(c, wi, u1, out); break;
    case BSDF_BLENDBSDF: ok = blendbsdf_sample(c, wi, u1, u2, out); break;
    case BSDF_MASK: ok = mask_sample(c, wi, u1, u2, out); break;
    case BSDF_NORMALMAP:
    case BSDF_BUMPMAP: ok = normalmap_sample(c, wi, u1, u2, out); break;
    case BSDF_KIND_COUNT: break;
    }
    if (!ok || !(out->pdf > 0.0f) || !v3_is_finite(out->weight) || !v3_is_finite(out->wo)) {
        memset(out, 0, sizeof *out);
        return false;
    }
    if (flip) out->wo.z = -out->wo.z;
    return true;
}

/* Only the rough dielectric: a tag test rather than a switch over every
 * kind, since a pair sampler is an opt-in that a new kind need not consider. */
bool bsdf_has_pair(const bsdf_closure *c) { return c->kind == BSDF_ROUGHDIELECTRIC; }

void bsdf_sample_pair(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec out[2], float share[2],
                      bool ok[2])
{
    memset(out, 0, 2 * sizeof *out);
    share[0] = share[1] = 0.0f;
    ok[0] = ok[1] = false;
    if (!bsdf_has_pair(c)) return;
    roughdielectric_sample_pair(c, wi, u1, u2, out, share, ok);
    for (int k = 0; k < 2; ++k) {
        out[k].choice = 0;
        if (ok[k] && (!(out[k].pdf > 0.0f) || !v3_is_finite(out[k].weight) || !v3_is_finite(out[k].wo) ||
                      !(share[k] > 0.0f)))
            ok[k] = false;
        if (!ok[k]) memset(&out[k], 0, sizeof out[k]);
    }
}

bool bsdf_sample_mirrored(const bsdf_closure *c, vec3 wi, float u1, vec2 u2, bsdf_sample_rec *out)
{
    memset(out, 0, sizeof *out);
    bool ok = bsdf_has_pair(c) && roughdielectric_sample_mirrored(c, wi, u1, u2, out);
    if (!ok || !(out->pdf > 0.0f) || !v3_is_finite(out->weight) || !v3_is_finite(out->wo)) {
        memset(out, 0, sizeof *out);
        return false;
    }
    return true;
}

bool bsdf_has_smooth(const bsdf_closure *c)
{
    switch (c->kind) {
    case BSDF_DIFFUSE:
    case BSDF_ROUGHCONDUCTOR:
    case BSDF_ROUGHDIELECTRIC:
    case BSDF_PLASTIC:
    case BSDF_ROUGHPLASTIC:
        return true;
    case BSDF_BLENDBSDF: return blendbsdf_has_smooth(c);
    case BSDF_MASK: return mask_has_smooth(c);
    case BSDF_NORMALMAP:
    case BSDF_BUMPMAP: return normalmap_has_smooth(c);
    case BSDF_CONDUCTOR:
    case BSDF_DIELECTRIC:
    case BSDF_THINDIELECTRIC:
    case BSDF_KIND_COUNT:
        return false;
    }
    return false;
}

/* Mirroring maps (cos_i, cos_o, cos_io) to (-cos_i, -cos_o, cos_io), so the
 * partials in the unmirrored cosines change sign; cos_io's does not. */
static void unmirror(bsdf_eval_d *d)
{
    d->cos_i = v3_neg(d->cos_i);
    d->cos_o = v3_neg(d->cos_o);
}

/* A partial beyond float range is dropped (set to zero) rather than returned
 * as inf or NaN, as the splatting would drop it. This happens only at
 * near-Dirac peaks whose value is itself extreme: an index-matched rough
 * dielectric (eta_rel = 1) at alpha ~ 1e-4 seen along the pass-through
 * direction, where the primal reaches 1e18 and d/dcos_io ~1e41. */
static void drop_non_finite3(vec3 *v)
{
    if (!isfinite(v->x)) v->x = 0.0f;
    if (!isfinite(v->y)) v->y = 0.0f;
    if (!isfinite(v->z)) v->z = 0.0f;
}

static void drop_non_finite(bsdf_eval_d *d)
{
    drop_non_finite3(&d->cos_i);
    drop_non_finite3(&d->cos_o);
    drop_non_finite3(&d->cos_io);
    drop_non_finite3(&d->reflectance);
    drop_non_finite3(&d->specular_reflectance);
    drop_non_finite3(&d->specular_transmittance);
    drop_non_finite3(&d->alpha);
    drop_non_finite3(&d->eta);
    drop_non_finite3(&d->k);
    drop_non_finite3(&d->tan_i);
    drop_non_finite3(&d->tan_o);
    drop_non_finite3(&d->alpha_v);
    drop_non_finite3(&d->weight);
    drop_non_finite3(&d->cos_ob);
    drop_non_finite3(&d->cos_nb);
}

vec3 d_bsdf_eval(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_eval_d *d)
{
    memset(d, 0, sizeof *d);
    bool flip = mirrors_to_upper(c, wi);
    if (flip) {
        wi.z = -wi.z;
        wo.z = -wo.z;
    }
    vec3 v = v3s(0.0f);
    switch (c->kind) {
    case BSDF_DIFFUSE: v = d_diffuse_eval(c, wi, wo, d); break;
    case BSDF_ROUGHCONDUCTOR: v = d_roughconductor_eval(c, wi, wo, d); break;
    case BSDF_ROUGHDIELECTRIC: v = d_roughdielectric_eval(c, wi, wo, d); break;
    case BSDF_PLASTIC: v = d_plastic_eval(c, wi, wo, d); break;
    case BSDF_ROUGHPLASTIC: v = d_roughplastic_eval(c, wi, wo, d); break;
    case BSDF_BLENDBSDF: v = d_blendbsdf_eval(c, wi, wo, d); break;
    case BSDF_MASK: v = d_mask_eval(c, wi, wo, d); break;
    case BSDF_NORMALMAP:
    case BSDF_BUMPMAP: v = d_normalmap_eval(c, wi, wo, d); break;
    case BSDF_CONDUCTOR:
    case BSDF_DIELECTRIC:
    case BSDF_THINDIELECTRIC:
    case BSDF_KIND_COUNT:
        break; /* delta lobes only */
    }
    if (flip) unmirror(d);
    drop_non_finite(d);
    return v;
}

vec3 d_bsdf_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_eval_d *d)
{
    memset(d, 0, sizeof *d);
    if (!rec->delta || !(rec->pdf > 0.0f)) return v3s(0.0f);
    bool flip = mirrors_to_upper(c, wi);
    bsdf_sample_rec r = *rec;
    if (flip) {
        wi.z = -wi.z;
        r.wo.z = -r.wo.z;
    }
    vec3 v = v3s(0.0f);
    switch (c->kind) {
    case BSDF_CONDUCTOR: v = d_conductor_delta(c, wi, &r, d); break;
    case BSDF_DIELECTRIC: v = d_dielectric_delta(c, wi, &r, d); break;
    case BSDF_PLASTIC: v = d_plastic_delta(c, wi, &r, d); break;
    case BSDF_THINDIELECTRIC: v = d_thindielectric_delta(c, wi, &r, d); break;
    case BSDF_BLENDBSDF: v = d_blendbsdf_delta(c, wi, &r, d); break;
    case BSDF_MASK: v = d_mask_delta(c, wi, &r, d); break;
    case BSDF_NORMALMAP:
    case BSDF_BUMPMAP: v = d_normalmap_delta(c, wi, &r, d); break;
    case BSDF_DIFFUSE:
    case BSDF_ROUGHCONDUCTOR:
    case BSDF_ROUGHDIELECTRIC:
    case BSDF_ROUGHPLASTIC:
    case BSDF_KIND_COUNT:
        break; /* no delta lobe */
    }
    if (flip) unmirror(d);
    drop_non_finite(d);
    return v;
}

/* ---- the visitors ------------------------------------------------------ */

static void scale_partials(bsdf_eval_d *d, float s)
{
    vec3 *p = (vec3 *)d;
    for (size_t i = 0; i < sizeof *d / sizeof(vec3); ++i) p[i] = v3_scale(p[i], s);
}

static bool perturbs(const bsdf_closure *c) { return c->kind == BSDF_NORMALMAP || c->kind == BSDF_BUMPMAP; }

static vec3 visit_eval(const bsdf_closure *c, vec3 wi, vec3 wo, float scale, bool flip, int depth,
                       bsdf_partials_fn fn, void *ctx)
{
    bsdf_eval_d d;
    if (perturbs(c) && depth < PN_MAX_BSDF_NESTING) {
        /* G f_n: the nested tree scaled by G, then G's own partials (no mirroring: the frame did it) */
        float co, dg_dco, dg_dcn;
        memset(&d, 0, sizeof d);
        if (!normalmap_same_side(c, wo, &co)) {
            fn(ctx, c, &d);
            return v3s(0.0f);
        }
        float g = normalmap_shadow_term(c, co, &dg_dco, &dg_dcn);
        bsdf_closure n = blendbsdf_nested(c, 0);
        vec3 v = visit_eval(&n, wi, wo, scale * g, flip, depth + 1, fn, ctx);
        d.cos_ob = v3_scale(v, scale * dg_dco);
        d.cos_nb = v3_scale(v, scale * dg_dcn);
        drop_non_finite(&d);
        fn(ctx, c, &d);
        return v3_scale(v, g);
    }
    if (c->kind == BSDF_MASK && depth < PN_MAX_BSDF_NESTING) {
        float o = c->weight;
        bool f = mirrors_to_upper(c, wi);
        if (f) {
            wi.z = -wi.z;
            wo.z = -wo.z;
        }
        bsdf_closure n = blendbsdf_nested(c, 0);
        vec3 v = visit_eval(&n, wi, wo, scale * o, flip != f, depth + 1, fn, ctx);
        memset(&d, 0, sizeof d);
        d.weight = c->weight_clipped ? v3s(0.0f) : v3_scale(v, scale);
        drop_non_finite(&d);
        fn(ctx, c, &d);
        return v3_scale(v, o);
    }
    if (c->kind != BSDF_BLENDBSDF || depth >= PN_MAX_BSDF_NESTING) {
        vec3 v = d_bsdf_eval(c, wi, wo, &d);
        scale_partials(&d, scale);
        if (flip) unmirror(&d);
        fn(ctx, c, &d);
        return v;
    }
    bool f = mirrors_to_upper(c, wi);
    if (f) {
        wi.z = -wi.z;
        wo.z = -wo.z;
    }
    float w = c->weight;
    bsdf_closure c0 = blendbsdf_nested(c, 0), c1 = blendbsdf_nested(c, 1);
    vec3 v0 = visit_eval(&c0, wi, wo, scale * (1.0f - w), flip != f, depth + 1, fn, ctx);
    vec3 v1 = visit_eval(&c1, wi, wo, scale * w, flip != f, depth + 1, fn, ctx);
    memset(&d, 0, sizeof d);
    d.weight = c->weight_clipped ? v3s(0.0f) : v3_scale(v3_sub(v1, v0), scale);
    drop_non_finite(&d);
    fn(ctx, c, &d);
    return v3_add(v3_scale(v0, 1.0f - w), v3_scale(v1, w));
}

vec3 d_bsdf_eval_visit(const bsdf_closure *c, vec3 wi, vec3 wo, bsdf_partials_fn fn, void *ctx)
{
    return visit_eval(c, wi, wo, 1.0f, false, 0, fn, ctx);
}

static vec3 visit_delta(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, float scale, bool flip,
                        int depth, bsdf_partials_fn fn, void *ctx)
{
    bsdf_eval_d d;
    if (perturbs(c) && depth < PN_MAX_BSDF_NESTING) {
        float co, dg_dco, dg_dcn;
        memset(&d, 0, sizeof d);
        if (!rec->delta || !(rec->pdf > 0.0f) || !normalmap_same_side(c, rec->wo, &co)) {
            fn(ctx, c, &d);
            return v3s(0.0f);
        }
        float g = normalmap_shadow_term(c, co, &dg_dco, &dg_dcn);
        bsdf_closure n = blendbsdf_nested(c, 0);
        vec3 v = visit_delta(&n, wi, rec, scale * g, flip, depth + 1, fn, ctx);
        d.cos_ob = v3_scale(v, scale * dg_dco);
        d.cos_nb = v3_scale(v, scale * dg_dcn);
        drop_non_finite(&d);
        fn(ctx, c, &d);
        return v3_scale(v, g);
    }
    if (c->kind == BSDF_MASK && depth < PN_MAX_BSDF_NESTING && rec->delta && rec->pdf > 0.0f) {
        float o = c->weight;
        memset(&d, 0, sizeof d);
        vec3 v;
        if (!(rec->choice & 1u)) { /* the pass-through: 1 - o */
            d.weight = v3s(c->weight_clipped ? 0.0f : -scale);
            v = v3s(1.0f - o);
        } else {
            if (!(o > 0.0f)) return v3s(0.0f);
            bsdf_closure n = blendbsdf_nested(c, 0);
            bsdf_sample_rec r = *rec;
            bool f = mirrors_to_upper(c, wi);
            if (f) {
                wi.z = -wi.z;
                r.wo.z = -r.wo.z;
            }
            r.choice >>= 1;
            r.pdf /= o;
            vec3 vn = visit_delta(&n, wi, &r, scale * o, flip != f, depth + 1, fn, ctx);
            d.weight = c->weight_clipped ? v3s(0.0f) : v3_scale(vn, scale);
            v = v3_scale(vn, o);
        }
        drop_non_finite(&d);
        fn(ctx, c, &d);
        return v;
    }
    if (c->kind != BSDF_BLENDBSDF || depth >= PN_MAX_BSDF_NESTING) {
        vec3 v = d_bsdf_delta(c, wi, rec, &d);
        scale_partials(&d, scale);
        if (flip) unmirror(&d);
        fn(ctx, c, &d);
        return v;
    }
    memset(&d, 0, sizeof d);
    if (!rec->delta || !(rec->pdf > 0.0f)) return v3s(0.0f);
    bool f = mirrors_to_upper(c, wi);
    bsdf_sample_rec r = *rec;
    if (f) {
        wi.z = -wi.z;
        r.wo.z = -r.wo.z;
    }
    int k = (int)(r.choice & 1u);
    float w = c->weight, share = k ? w : 1.0f - w;
    if (!(share > 0.0f)) return v3s(0.0f);
    bsdf_closure ck = blendbsdf_nested(c, k);
    r.choice >>= 1;
    r.pdf /= share;
    vec3 v = visit_delta(&ck, wi, &r, scale * share, flip != f, depth + 1, fn, ctx);
    d.weight = c->weight_clipped ? v3s(0.0f) : v3_scale(v, (k ? 1.0f : -1.0f) * scale);
    drop_non_finite(&d);
    fn(ctx, c, &d);
    return v3_scale(v, share);
}

vec3 d_bsdf_delta_visit(const bsdf_closure *c, vec3 wi, const bsdf_sample_rec *rec, bsdf_partials_fn fn, void *ctx)
{
    return visit_delta(c, wi, rec, 1.0f, false, 0, fn, ctx);
}

bool bsdf_tree_has(const scene *s, const bsdf *b, bsdf_kind kind)
{
    for (int depth = 0; depth <= PN_MAX_BSDF_NESTING; ++depth) {
        if (b->kind == kind) return true;
        if (b->kind == BSDF_BLENDBSDF) {
            if (b->nested[0] >= 0 && (uint32_t)b->nested[0] < s->bsdf_count &&
                bsdf_tree_has(s, &s->bsdfs[b->nested[0]], kind))
                return true;
            if (!(b->nested[1] >= 0 && (uint32_t)b->nested[1] < s->bsdf_count)) return false;
            b = &s->bsdfs[b->nested[1]];
        } else if (b->kind == BSDF_MASK || b->kind == BSDF_NORMALMAP || b->kind == BSDF_BUMPMAP) {
            if (!(b->nested[0] >= 0 && (uint32_t)b->nested[0] < s->bsdf_count)) return false;
            b = &s->bsdfs[b->nested[0]];
        } else {
            return false;
        }
    }
    return false;
}
