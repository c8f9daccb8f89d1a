/* One step of the `path` integrator, shared by the primal (path.c), forward
 * (forward.c) and reverse (backward.c) passes: all random numbers of a path
 * are drawn here (next-event sample, BSDF sample, Russian roulette), so the
 * three passes consume them identically by construction. A step turns the
 * path state's ray into one vertex record; the primal sums the records'
 * contributions, forward mode carries its tangents through them, reverse
 * mode stores them and sweeps back.
 *
 * Phases, each callable on its own:
 *   1. path_intersect: the closest hit of the state's ray (or path_take_hit
 *      for a hit the caller found), or the escape;
 *   2. path_shade: emission with its MIS weight, the next-event candidate
 *      with its shadow ray, the BSDF sample, Russian roulette, and the next
 *      ray in the state;
 *   3. path_shadow_result: whether the candidate's shadow ray (nee_rec.shadow)
 *      is blocked; path_shadow resolves it with one occlusion query;
 *   4. path_outline (derivative passes only): the emitter-outline sample
 *      (render/emitter_outline.h) where a next-event sample was drawn, from
 *      its own stream, so the path's random numbers stay the primal's.
 * Antithetic pairs (derivative passes only, the integrator's `antithetic`
 * property, set in the state's `pairs`): at the first vertex whose BSDF
 * draws them (bsdf_has_pair) the path splits in two. The record's
 * continuation is the first sample of the pair, the primal's own direction
 * with its share of the pair in rr; path_pair then turns a copy of the
 * record into the second, mirrored sample and its own state, which goes on
 * with the same random numbers as the first (the two branches stay alike but
 * for the mirrored direction, so that their derivatives' odd parts cancel;
 * at its later vertices with such BSDFs the second branch draws the mirror
 * images of the first's samples, bsdf_sample_mirrored and mirrored light
 * points, so that they pair too).
 * The split vertex's next-event sample pairs with one whose point on the
 * light is mirrored, half weight each; its emission and outline terms belong
 * to the first record only. Russian roulette divides the shares out of the
 * throughput, so the first branch is the primal's path, decision for
 * decision.
 * A batch version keeps N path states (structure of arrays) and per round
 * gathers the live states' rays into packets for phase 1, shades every lane
 * (phase 2), gathers the shadow rays of the lanes whose record has `nee` into
 * occlusion packets and hands each lane's answer to path_shadow_result
 * (phase 3), then accumulates the records and compacts the lanes whose
 * record has `next` false. No phase reads another lane's data and each lane
 * draws from its own rng, so a lane's samples do not depend on the batch. */
#ifndef PN_RENDER_PATH_STEP_H
#define PN_RENDER_PATH_STEP_H

#include "bsdfs/bsdf.h"
#include "bsdfs/frame.h"
#include "render/emitter_outline.h"
#include "render/integrator.h"

/* What a path carries from one vertex to the next. */
typedef struct path_state {
    vec3 o, d;                 /* the ray to trace next */
    float tmin, tmax;
    vec3 thr;                  /* throughput of the prefix (Russian roulette applied) */
    float eta;                 /* product of the relative IORs crossed (for roulette) */
    float prev_pdf;            /* BSDF density that produced d (MIS of emission found by it) */
    bool prev_delta;           /* d came from the camera or a delta lobe: no MIS */
    vec3 prev_p;               /* where d leaves from (emitter densities at its hit) */
    int depth;                 /* segments before this ray: its hit is vertex `depth` */
    int max_depth;             /* vertices up to max_depth - 1 are shaded; INT32_MAX: unlimited */
    bool hide;                 /* emission found by this ray is not counted */
    bool pairs;                /* the next vertex whose BSDF draws antithetic pairs splits the path (path_pair) */
    bool mirrored;             /* the pair's second branch: such vertices draw mirrored samples */
    float share;               /* product of the antithetic shares in thr (Russian roulette divides it out) */
} path_state;

/* What one step found and sampled at one vertex. Contributions are given
 * without the prefix throughput T: the vertex adds T * E (unless hidden)
 * and T * N (when nee_drawn), and passes T * w_next on. */
typedef struct path_vertex {
    vec3 o, d;                 /* the ray that found the vertex */
    bool hit;                  /* false: the ray escaped (only T, hidden, Le, w, E are set) */
    surface_hit h;
    vec3 T;                    /* throughput before the vertex */
    bool hidden;               /* emission here is not counted (Le, w, E are zero) */
    vec3 Le;                   /* radiance of the area emitter at h, or of the infinite emitter on escape */
    float w;                   /* its MIS weight (detached) */
    vec3 E;                    /* Le * w */
    bool shaded;               /* the BSDF was sampled here (depth + 1 < max_depth) */
    bsdf_closure bc;           /* the BSDF at h (when shaded) */
    frame fr;                  /* its shading frame (bsdfs/frame.h) */
    vec3 wi_local;             /* -d in the shading frame of h */
    bool nee_drawn;            /* a next-event sample was drawn (the BSDF has smooth lobes) */
    bool nee;                  /* and it contributes (after phase 3: unoccluded) */
    nee_rec n;
    vec3 N;                    /* its contribution n.f * n.es.weight * n.mis_over_sel (when nee) */
    bool sampled;              /* a continuation was sampled and survived Russian roulette */
    bool next;                 /* and the throughput it leaves is nonzero: the path goes on */
    bsdf_sample_rec bs;
    vec3 wo;                   /* bs.wo in world space */
    float rr;                  /* the factor on bs.weight: Russian roulette's 1/q times the antithetic share
                                  (1 when neither acted) */
    vec3 w_next;               /* bs.weight * rr (zero unless sampled) */
    bool pair;                 /* the continuation is the first sample of an antithetic pair: path_pair gives
                                  the second from pair_st and pair_r */
    path_state pair_st;        /* the state before the continuation (when pair) */
    rng pair_r;                /* and the stream */
    bool outline;              /* phase 4 drew a non-zero emitter-outline sample: T * ol.value * v_n */
    outline_sample ol;
} path_vertex;

/* Starts a path along o + t d, t in [tmin, tmax): its first hit is vertex
 * depth0 of max_depth's count (max_depth < 0: unlimited), emission found by
 * the first ray is skipped when `hide`. False when max_depth leaves no
 * vertex to count. */
bool path_start(path_state *st, vec3 o, vec3 d, float tmin, float tmax, int depth0, int max_depth, bool hide);

/* Phase 1: traces the state's ray and fills x's ray and hit (x->hit). */
void path_intersect(const render_view *v, const path_state *st, path_vertex *x, path_counters *c);
/* Phase 1 for a hit h of the state's ray found by the caller. */
void path_take_hit(const path_state *st, const surface_hit *h, path_vertex *x);
/* Phase 2: the rest of x (see path_vertex) and the state's next ray;
 * draws the path's random numbers for this vertex from r. */
void path_shade(const render_view *v, path_state *st, path_vertex *x, rng *r);
/* Phase 3: the answer of x's shadow query (x->n.shadow, asked when x->nee). */
void path_shadow_result(path_vertex *x, bool occluded);
/* Phase 3 by one occlusion query. */
void path_shadow(const render_view *v, path_vertex *x, path_counters *c);
/* Phase 4: x's emitter-outline sample over the lights of o (x at path depth
 * `depth`), where x drew a next-event sample; its stream is keyed by r's
 * state after phase 2, and r is not advanced. */
void path_outline(const render_view *v, const outline_set *o, path_vertex *x, int depth, const rng *r,
                  path_counters *c);

/* The second sample of the antithetic pair that x's continuation began
 * (x->pair): x becomes the pair's second record, its continuation fields
 * (bs, wo, rr, w_next, sampled, next) the mirrored sample's, its next-event
 * sample (n, nee, N: resolved with one shadow query) the mirror of the
 * first's, at half weight each, and no emission or outline (E, outline: the
 * first record's); x->pair is cleared, and *st and *r become the second
 * branch's state and stream. Returns x->next. */
bool path_pair(const render_view *v, path_vertex *x, path_state *st, rng *r, path_counters *c);

/* One whole step: phases 1-3 for the state's ray (or, when `given` is not
 * NULL, for that hit of it). Returns x->next. */
static inline bool path_step(const render_view *v, path_state *st, const surface_hit *given, path_vertex *x, rng *r,
                             path_counters *c)
{
    if (given)
        path_take_hit(st, given, x);
    else
        path_intersect(v, st, x, c);
    path_shade(v, st, x, r);
    path_shadow(v, x, c);
    return x->next;
}

#endif
