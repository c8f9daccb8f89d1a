/* The light side of delta lights' shadow edges (delta_shadow.h; the
 * derivation is in docs/derivatives.md, "Shadows of delta lights"). */
#include "render/delta_shadow.h"

#include <math.h>
#include <string.h>

#include "core/alloc.h"
#include "emitters/emitter.h"

/* Shapes whose silhouettes the term samples: those whose kind does not
 * leave delta lights' shadows out. */
static bool casts(const scene *s, const bshape *b)
{
    return !(shape_boundary_gaps(&s->shapes[b->shape]) & PN_GAP_POINT_SHADOWS);
}

pn_status delta_shadow_init(delta_shadow_set *set, const scene *s, const boundary_space *bs, errbuf *err)
{
    memset(set, 0, sizeof *set);
    uint32_t lights = 0, cap = 0;
    for (uint32_t e = 0; e < s->emitter_count; ++e) {
        vec3 at;
        if (emitter_shadow_caster(&s->emitters[e], &at) != CASTER_NONE) ++lights;
    }
    if (lights == 0) return PN_OK;
    for (uint32_t i = 0; i < bs->count; ++i)
        if (casts(s, &bs->shapes[i])) cap += shape_silhouette_cap(&bs->shapes[i]);
    if (cap == 0) return PN_OK;
    set->casters = mem_calloc(lights, sizeof(delta_caster));
    set->items = mem_malloc(sizeof(sil_item) * (size_t)cap * lights);
    float *w = mem_malloc(sizeof(float) * cap);
    pn_status st = set->casters && set->items && w ? PN_OK
                                                  : pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for shadow edges");
    uint32_t used = 0;
    for (uint32_t e = 0; st == PN_OK && e < s->emitter_count; ++e) {
        delta_caster *dc = &set->casters[set->count];
        emitter_caster kind = emitter_shadow_caster(&s->emitters[e], &dc->at);
        if (kind == CASTER_NONE) continue;
        dc->emitter = e;
        dc->parallel = kind == CASTER_PARALLEL;
        dc->first = used;
        uint32_t n = 0;
        for (uint32_t i = 0; i < bs->count; ++i) {
            const bshape *b = &bs->shapes[i];
            if (!casts(s, b)) continue;
            const shape *sh = &s->shapes[b->shape];
            sil_item *out = set->items + used + n;
            n += dc->parallel ? shape_silhouettes_parallel(sh, b, i, dc->at, out, w + n)
                              : shape_silhouettes(sh, b, i, dc->at, out, w + n);
        }
        /* a light that sees no silhouette (or only ones subtending no
         * angle) has nothing to sample */
        bool any = false;
        for (uint32_t k = 0; k < n && !any; ++k) any = isfinite(w[k]) && w[k] > 0.0f;
        if (!any) continue;
        if (!distrib1d_init(&dc->distrib, w, n)) {
            st = pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for shadow edges");
            break;
        }
        dc->count = n;
        used += n;
        set->count++;
    }
    mem_free(w);
    if (st != PN_OK) delta_shadow_free(set);
    return st;
}

void delta_shadow_free(delta_shadow_set *set)
{
    for (uint32_t i = 0; set->casters && i < set->count; ++i) distrib1d_free(&set->casters[i].distrib);
    mem_free(set->casters);
    mem_free(set->items);
    memset(set, 0, sizeof *set);
}

unsigned delta_shadow_gaps(const scene *s)
{
    unsigned gaps = 0;
    bool lights = false;
    for (uint32_t e = 0; e < s->emitter_count; ++e) {
        vec3 at;
        if (emitter_shadow_caster(&s->emitters[e], &at) == CASTER_NONE) continue;
        lights = true;
        if (emitter_profile_steps(&s->emitters[e])) gaps |= PN_GAP_EMITTER_EDGES;
    }
    for (uint32_t i = 0; lights && i < s->shape_count; ++i)
        gaps |= shape_boundary_gaps(&s->shapes[i]) & PN_GAP_POINT_SHADOWS;
    return gaps;
}

bool delta_shadow_sample(const delta_shadow_set *set, const scene *s, const boundary_space *bs, float u0, float u1,
                         bsample *b, const delta_caster **caster)
{
    if (set->count == 0) return false;
    /* u0 picks the light (uniformly) and, rescaled, its silhouette */
    float x = u0 * (float)set->count;
    uint32_t l = (uint32_t)x;
    if (l >= set->count) l = set->count - 1;
    const delta_caster *dc = &set->casters[l];
    float ur = x - (float)l;
    uint32_t k = distrib1d_sample(&dc->distrib, ur < 1.0f ? ur : 0x1.fffffep-1f, NULL);
    const sil_item *it = &set->items[dc->first + k];
    const bshape *bsh = &bs->shapes[it->bshape];
    const shape *sh = &s->shapes[bsh->shape];
    memset(b, 0, sizeof *b);
    b->shape = bsh->shape;
    b->bshape = it->bshape;
    b->kind = bsh->kind;
    vec3 t;
    float len;
    /* the silhouette's d runs from the light through x_b: the boundary
     * segment's d (toward the background, the light) is its opposite; n_b
     * and sin(phi) do not depend on its sign */
    bool ok = dc->parallel ? shape_silhouette_point_parallel(sh, bsh, it->item, dc->at, u1, b, &t, &len)
                           : shape_silhouette_point(sh, bsh, it->item, dc->at, u1, b, &t, &len);
    if (!ok || !(len > 0.0f)) return false;
    b->d = v3_neg(b->d);
    /* sin(phi) from the curve's tangent (a sphere's contour point leaves
     * geom unset: its primary term needs none) */
    b->geom = v3_length(v3_cross(t, b->d));
    b->pdf = dc->distrib.pmf[k] / ((float)set->count * len);
    if (!(b->pdf > 0.0f) || !isfinite(b->pdf) || !(b->geom > 0.0f)) return false;
    b->valid = true;
    *caster = dc;
    return true;
}

bool delta_shadow_light(const render_view *v, const delta_caster *caster, const bsample *b, vec3 o,
                        path_counters *c, vec3 *E, float *r_b)
{
    const scene *s = v->s;
    emitter_sample es;
    if (!emitter_sample_direction(s, &s->emitters[caster->emitter], b->xb, v2(0.0f, 0.0f), &es)) return false;
    if (v3_is_zero(es.weight)) return false;
    *E = es.weight;
    *r_b = es.dist;
    /* the lit side: o sees the light, as a shadow ray of next-event
     * estimation would (stopping a relative margin short of the light) */
    vec3 w = es.wi;
    float tmax = INFINITY;
    if (!caster->parallel) {
        vec3 to = v3_sub(caster->at, o);
        float dl = v3_length(to);
        if (!(dl > 0.0f)) return false;
        w = v3_scale(to, 1.0f / dl);
        tmax = dl * (1.0f - 1e-4f);
    }
    c->rays++;
    return !accel_occluded(v->a, o, w, 0.0f, tmax);
}
