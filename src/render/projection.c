/* Projective sampling (see render/projection.h): the seed paths and the
 * mirror viewpoint; the projector itself is scene/projector.c. */
#include "render/projection.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bsdfs/bsdf.h"
#include "bsdfs/frame.h"
#include "emitters/emitter.h"
#include "math/warp.h"

typedef struct seed_cand {
    vec3 xa, w;
    surface_hit h;
} seed_cand;

/* A seed of the projective initialisation: a camera path; at each vertex
 * the ray toward an emitter sample (kept even when occluded: occluded
 * shadow rays point at occluders) and the BSDF-sampled ray are candidate
 * segments; one is kept by reservoir sampling, projected onto a nearby
 * silhouette (as seen from x_a, or for a BSDF ray close to the mirror
 * direction, from the previous vertex's mirror image:
 * proj_mirror_viewpoint), and the integrand evaluated there. */
bool projection_seed_path(const projector *pj, const render_view *v, const camera *cam, uint32_t W, uint32_t H, rng *r,
                          path_counters *c, float u[3])
{
    const scene *s = v->s;
    vec3 o, d;
    float tmin, tmax;
    /* y is drawn before x (as arguments of one call they had no order: this fixes one) */
    float fy = rng_next_float(r) * (float)H;
    float fx = rng_next_float(r) * (float)W;
    vec2 lens = v2(0.0f, 0.0f);
    if (camera_has_lens(cam)) {
        lens.x = rng_next_float(r);
        lens.y = rng_next_float(r);
    }
    camera_ray(cam, fx, fy, lens, &o, &d, &tmin, &tmax);
    int max_depth = s->integrator.max_depth < 0 ? 8 : s->integrator.max_depth;
    proj_seed_mode mode = s->integrator.project_seed;
    bool use_nee = mode != PROJ_SEED_BSDF, use_bsdf = mode != PROJ_SEED_EMITTER;
    seed_cand chosen;
    int n = 0;
    vec3 prev = o; /* the path's previous vertex */
    for (int depth = 0; depth + 1 < max_depth; ++depth) {
        surface_hit h;
        if (!trace_ray(v, o, d, tmin, tmax, &h, c)) break;
        const shape *sh = &s->shapes[h.shape];
        bsdf_closure bc;
        frame fr = bsdf_at_hit(s, &s->bsdfs[sh->bsdf], &h, v3_neg(d), &bc);
        vec3 wi_local = frame_to_local(fr, v3_neg(d));
        if (use_nee && bsdf_has_smooth(&bc) && s->emitter_count > 0) {
            uint32_t ei = (uint32_t)(rng_next_float(r) * (float)s->emitter_count);
            if (ei >= s->emitter_count) ei = s->emitter_count - 1;
            const emitter *e = &s->emitters[ei];
            emitter_sample es;
            vec2 u2 = v2(rng_next_float(r), rng_next_float(r));
            if (emitter_sample_direction(s, e, h.p, u2, &es)) {
                seed_cand cand;
                cand.xa = h.p;
                cand.w = es.wi;
                bool have = trace_ray(v, spawn_origin(h.p, h.ng, es.wi), es.wi, 0.0f,
                                      isinf(es.dist) ? INFINITY : es.dist * (1.0f - 1e-4f), &cand.h, c);
                if (!have && e->kind == EMITTER_AREA) {
                    /* unoccluded: the light itself, whose edges bound its solid angle */
                    shape_fill_hit(&s->shapes[e->shape], e->shape, h.p, es.wi, es.dist, es.prim, es.bary, &cand.h);
                    have = true;
                }
                if (have && rng_next_float(r) * (float)(++n) < 1.0f) chosen = cand;
            }
        }
        bsdf_sample_rec bs;
        float u1 = rng_next_float(r);
        vec2 u2 = v2(rng_next_float(r), rng_next_float(r));
        if (!bsdf_sample(&bc, wi_local, u1, u2, &bs)) break;
        vec3 wo = frame_to_world(fr, bs.wo);
        o = spawn_origin(h.p, h.ng, wo);
        if (use_bsdf) {
            seed_cand cand;
            cand.xa = h.p;
            cand.w = wo;
            if (trace_ray(v, o, wo, 0.0f, INFINITY, &cand.h, c) && rng_next_float(r) * (float)(++n) < 1.0f) {
                /* seen in a near-mirror: from the previous vertex's image */
                vec3 img;
                if (proj_mirror_viewpoint(prev, h.p, h.ns, v3_neg(d), wo, &img) &&
                    v3_length(v3_sub(cand.h.p, img)) > 0.0f) {
                    cand.xa = img;
                    cand.w = v3_normalize(v3_sub(cand.h.p, img));
                }
                chosen = cand;
            }
        }
        prev = h.p;
        d = wo;
        tmin = 0.0f;
        tmax = INFINITY;
    }
    if (n == 0) return false;
    bsample b;
    return project_seed(pj, chosen.xa, chosen.w, &chosen.h, r, &b, u);
}

bool proj_mirror_viewpoint(vec3 prev, vec3 xa, vec3 n, vec3 wi, vec3 w, vec3 *view)
{
    if (!(v3_dot(v3_reflect(wi, n), w) >= cosf(PROJ_MIRROR_ANGLE))) return false;
    *view = v3_sub(prev, v3_scale(n, 2.0f * v3_dot(v3_sub(prev, xa), n)));
    return true;
}
