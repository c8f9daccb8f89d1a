/* The emitter-outline estimator (emitter_outline.h; the derivation is in
 * docs/derivatives.md, "Emitter outlines"). */
#include "render/emitter_outline.h"

#include <math.h>
#include <string.h>

#include "core/alloc.h"
#include "emitters/emitter.h"
#include "render/boundary.h"

pn_status outline_set_init(outline_set *o, const scene *s, const boundary_space *bs, errbuf *err)
{
    memset(o, 0, sizeof *o);
    o->bs = bs;
    o->shape_count = s->shape_count;
    o->emitter = mem_malloc(sizeof(uint32_t) * (s->emitter_count ? s->emitter_count : 1u));
    o->bshape = mem_malloc(sizeof(uint32_t) * (s->emitter_count ? s->emitter_count : 1u));
    o->covered = mem_calloc(s->shape_count ? s->shape_count : 1u, sizeof(bool));
    if (!o->emitter || !o->bshape || !o->covered) {
        outline_set_free(o);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for emitter outlines");
    }
    for (uint32_t e = 0; e < s->emitter_count; ++e) {
        int32_t si = emitter_outline_shape(s, &s->emitters[e]);
        if (si < 0) continue;
        /* the shape's piece of the boundary space (shapes without a boundary have none) */
        for (uint32_t k = 0; k < bs->count; ++k) {
            if (bs->shapes[k].shape != si) continue;
            if (shape_silhouette_cap(&bs->shapes[k]) > OUTLINE_MAX_ITEMS) break;
            o->emitter[o->count] = e;
            o->bshape[o->count++] = k;
            o->covered[si] = true;
            break;
        }
    }
    return PN_OK;
}

void outline_set_free(outline_set *o)
{
    mem_free(o->emitter);
    mem_free(o->bshape);
    mem_free(o->covered);
    memset(o, 0, sizeof *o);
}

/* The partition's bounds on the lobe's density (per steradian): diffuse
 * lobes peak at 1 / pi, GGX ones near 1 / (4 pi alpha^2) (1 at alpha 0.28,
 * 8 at alpha 0.1). Sampled along the outline without regard to the lobe,
 * this estimator's variance grows with the lobe's peak; weighted by
 * outline_weight its integrand stays below f at density 8. With bounds 8
 * and 64 a GGX floor of alpha 0.06 reflecting a light gave 3x the indirect
 * term's noise alone (4x4 blocks, 128 spp per term: 0.046 against 0.014);
 * with 1 and 8, 0.014, and at alpha 0.15 0.032 against 0.038. */
#define OUTLINE_PDF_FULL 1.0f
#define OUTLINE_PDF_NONE 8.0f

float outline_weight(const bsdf_closure *bc, vec3 wv, vec3 wl)
{
    float p = bsdf_pdf(bc, wv, wl);
    if (!(p > OUTLINE_PDF_FULL)) return 1.0f;
    if (!(p < OUTLINE_PDF_NONE)) return 0.0f;
    return logf(OUTLINE_PDF_NONE / p) / logf(OUTLINE_PDF_NONE / OUTLINE_PDF_FULL);
}

/* Nothing between x (leaving along d from o) and x_b but the light's own
 * silhouette primitive, which a ray grazing the outline may meet at x_b
 * within rounding (a sphere's contour, an edge's faces). */
static bool outline_visible(const render_view *v, const bshape *bsh, const bsample *b, vec3 o, path_counters *c)
{
    vec3 w = v3_sub(b->xb, o);
    float dist = v3_length(w);
    if (!(dist > 0.0f)) return false;
    w = v3_scale(w, 1.0f / dist);
    float tmin = 0.0f, tmax = dist * (1.0f - 1e-4f);
    for (int k = 0; k < 8 && tmin < tmax; ++k) {
        ray_hit rh;
        c->rays++;
        if (!accel_intersect(v->a, o, w, tmin, tmax, &rh)) return true;
        if (rh.shape != b->shape || !shape_is_own_prim(bsh, b, rh.prim)) return false;
        tmin = nextafterf(rh.t, INFINITY);
    }
    return tmin >= tmax;
}

/* Picks one silhouette of bsh seen from x by subtended angle: its item and
 * its probability. */
static bool pick_silhouette(const shape *sh, const bshape *bsh, uint32_t bi, vec3 x, float u, uint32_t *item,
                            float *pmf)
{
    sil_item items[OUTLINE_MAX_ITEMS];
    float angle[OUTLINE_MAX_ITEMS];
    uint32_t n = shape_silhouettes(sh, bsh, bi, x, items, angle);
    float total = 0.0f;
    for (uint32_t k = 0; k < n; ++k) total += angle[k];
    if (!(total > 0.0f) || !isfinite(total)) return false;
    float target = u * total, acc = 0.0f;
    uint32_t k = 0;
    for (; k + 1 < n; ++k) {
        if (target < acc + angle[k]) break;
        acc += angle[k];
    }
    *item = items[k].item;
    *pmf = angle[k] / total;
    return *pmf > 0.0f;
}

bool outline_sample_at(const render_view *v, const outline_set *o, const surface_hit *h, frame fr,
                       const bsdf_closure *bc, vec3 wv_local, int depth, const rng *key, path_counters *c,
                       outline_sample *out)
{
    const scene *s = v->s;
    if (o->count == 0) return false;
    rng r = rng_make(key->state, key->inc, 0x6f75746cu, 0);
    float u0 = rng_next_float(&r), u1 = rng_next_float(&r), u2 = rng_next_float(&r);
    uint32_t j = (uint32_t)(u0 * (float)o->count);
    if (j >= o->count) j = o->count - 1;
    const bshape *bsh = &o->bs->shapes[o->bshape[j]];
    const shape *sh = &s->shapes[bsh->shape];
    uint32_t item;
    float pmf;
    if (!pick_silhouette(sh, bsh, o->bshape[j], h->p, u1, &item, &pmf)) return false;
    bsample *b = &out->b;
    memset(b, 0, sizeof *b);
    b->shape = bsh->shape;
    b->bshape = o->bshape[j];
    b->kind = bsh->kind;
    vec3 t;
    float len;
    if (!shape_silhouette_point(sh, bsh, item, h->p, u2, b, &t, &len) || !(len > 0.0f)) return false;
    vec3 wl = frame_to_local(fr, b->d);
    float w = outline_weight(bc, wv_local, wl);
    if (!(w > 0.0f)) return false;
    vec3 f = bsdf_eval(bc, wv_local, wl);
    if (v3_is_zero(f)) return false;
    float r2 = v3_length2(v3_sub(b->xb, h->p));
    float sinphi = v3_length(v3_cross(t, b->d));
    /* density of x_b per unit length: light 1 / count, silhouette pmf, uniform along it 1 / len */
    float pdf = pmf / ((float)o->count * len);
    if (!(r2 > 0.0f) || !(sinphi > 0.0f) || !(pdf > 0.0f)) return false;
    if (!outline_visible(v, bsh, b, spawn_origin(h->p, h->ng, b->d), c)) return false;
    vec3 dl;
    if (!boundary_radiance_jump(v, b, h->p, depth + 1, &r, c, &dl) || v3_is_zero(dl)) return false;
    b->valid = true;
    b->geom = sinphi;
    b->pdf = pdf;
    /* f Delta L sin(phi) / r^2 per unit length of x_b, over its density, times the partition weight */
    out->value = v3_scale(v3_mul(f, dl), sinphi * w / (r2 * pdf));
    return v3_is_finite(out->value);
}
