/* Projection operators for projective sampling (see render/projection.h). */
#include "render/projection.h"

#include <stdlib.h>
#include <string.h>

#include "math/rng.h"
#include "shapes/topology.h"

static vec3 vpos(const shape *sh, uint32_t v) { return v3(sh->positions[3 * v], sh->positions[3 * v + 1], sh->positions[3 * v + 2]); }

/* The slot k of face f whose edge (k, k+1 mod 3) joins corner slots a and b. */
static int edge_slot(int a, int b)
{
    for (int k = 0; k < 3; ++k)
        if ((a == k && b == (k + 1) % 3) || (b == k && a == (k + 1) % 3)) return k;
    return -1;
}

static pn_status build_mesh(proj_mesh *m, const bshape *b, const shape *sh, errbuf *err)
{
    size_t n = (size_t)sh->face_count * 3u;
    m->adj = malloc(sizeof(uint32_t) * (n ? n : 1u));
    m->cand = malloc(sizeof(uint32_t) * (n ? n : 1u));
    if (!m->adj || !m->cand) return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for projection");
    for (size_t i = 0; i < n; ++i) m->adj[i] = m->cand[i] = UINT32_MAX;
    mesh_topology topo;
    pn_status st = mesh_topology_build(sh->positions, sh->vertex_count, sh->faces, sh->face_count, &topo, err);
    if (st != PN_OK) return st;
    for (uint32_t e = 0; e < topo.edge_count; ++e) {
        const mesh_edge *me = &topo.edges[e];
        if (me->f1 == UINT32_MAX) continue;
        uint32_t fs[2] = {me->f0, me->f1};
        for (int j = 0; j < 2; ++j) {
            int sa = -1, sb = -1;
            for (int k = 0; k < 3; ++k) {
                uint32_t w = topo.weld[sh->faces[3 * (size_t)fs[j] + (size_t)k]];
                if (w == me->v0) sa = k;
                if (w == me->v1) sb = k;
            }
            int k = sa >= 0 && sb >= 0 ? edge_slot(sa, sb) : -1;
            if (k >= 0) m->adj[3 * (size_t)fs[j] + (size_t)k] = fs[1 - j];
        }
    }
    mesh_topology_free(&topo);
    for (uint32_t e = 0; e < b->edge_count; ++e) {
        const bedge *be = &b->edges[e];
        int k = edge_slot(be->corner0[0], be->corner0[1]);
        if (k >= 0) m->cand[3 * (size_t)be->f0 + (size_t)k] = e;
        if (be->f1 != UINT32_MAX) {
            k = edge_slot(be->corner1[0], be->corner1[1]);
            if (k >= 0) m->cand[3 * (size_t)be->f1 + (size_t)k] = e;
        }
    }
    return PN_OK;
}

pn_status projector_build(projector *p, const boundary_space *bs, const scene *s, errbuf *err)
{
    memset(p, 0, sizeof *p);
    p->bs = bs;
    p->s = s;
    p->walk_steps = 60;
    p->meshes = calloc(bs->count ? bs->count : 1u, sizeof(proj_mesh));
    p->bshape_of = malloc(sizeof(int32_t) * (s->shape_count ? s->shape_count : 1u));
    if (!p->meshes || !p->bshape_of) {
        projector_free(p);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for projection");
    }
    for (uint32_t i = 0; i < s->shape_count; ++i) p->bshape_of[i] = -1;
    for (uint32_t i = 0; i < bs->count; ++i) {
        const bshape *b = &bs->shapes[i];
        p->bshape_of[b->shape] = (int32_t)i;
        if (b->kind != SHAPE_MESH) continue;
        pn_status st = build_mesh(&p->meshes[i], b, &s->shapes[b->shape], err);
        if (st != PN_OK) {
            projector_free(p);
            return st;
        }
    }
    return PN_OK;
}

void projector_free(projector *p)
{
    if (p->meshes)
        for (uint32_t i = 0; i < p->bs->count; ++i) {
            free(p->meshes[i].adj);
            free(p->meshes[i].cand);
        }
    free(p->meshes);
    free(p->bshape_of);
    memset(p, 0, sizeof *p);
}

/* cos of the angle between face f's normal and the direction to x_a
 * (positive: front-facing as seen from x_a). */
static float facing(const shape *sh, uint32_t f, vec3 xa)
{
    const uint32_t *ix = sh->faces + 3 * (size_t)f;
    vec3 p0 = vpos(sh, ix[0]), p1 = vpos(sh, ix[1]), p2 = vpos(sh, ix[2]);
    vec3 n = v3_normalize(v3_cross(v3_sub(p1, p0), v3_sub(p2, p0)));
    vec3 c = v3_scale(v3_add(v3_add(p0, p1), p2), 1.0f / 3.0f);
    return v3_dot(n, v3_normalize(v3_sub(xa, c)));
}

/* Finishes a projected sample: fills it through the inverse map, so that
 * it is exactly a point of the sample space. */
static bool finish(const projector *p, bsample *b, float u[3])
{
    if (!boundary_sample_invert(p->bs, p->s, b, BDIR_SPHERE, u)) return false;
    boundary_sample_eval(p->bs, p->s, u[0], u[1], u[2], BDIR_SPHERE, b);
    return b->valid && b->pdf > 0.0f;
}

static bool project_sphere(const projector *p, uint32_t bi, const shape *sh, vec3 xa, vec3 w, bsample *out, float u[3])
{
    vec3 axis = v3_sub(sh->center, xa);
    float D = v3_length(axis);
    if (!(D > sh->radius * 1.0001f)) return false;
    axis = v3_scale(axis, 1.0f / D);
    vec3 e = v3_sub(w, v3_scale(axis, v3_dot(w, axis)));
    if (!(v3_length(e) > 1e-7f)) e = frame_from_normal(axis).s;
    e = v3_normalize(e);
    float rp = sh->radius * sqrtf(1.0f - sqrf(sh->radius / D));
    vec3 q = v3_fma(v3_fma(sh->center, axis, -sh->radius * sh->radius / D), e, rp);
    memset(out, 0, sizeof *out);
    out->shape = p->bs->shapes[bi].shape;
    out->bshape = bi;
    out->xb = q;
    out->d = v3_normalize(v3_sub(q, xa));
    out->nb = v3_normalize(v3_sub(q, sh->center));
    return finish(p, out, u);
}

static bool project_mesh(const projector *p, uint32_t bi, const shape *sh, vec3 xa, const surface_hit *h, rng *r,
                         bsample *out, float u[3])
{
    const proj_mesh *m = &p->meshes[bi];
    const bshape *b = &p->bs->shapes[bi];
    uint32_t f = h->prim;
    for (int step = 0; step <= p->walk_steps; ++step) {
        bool front = facing(sh, f, xa) > 0.0f;
        /* a silhouette edge of f: an open candidate edge, or a candidate
         * edge whose neighbour faces the other way */
        uint32_t sil[3];
        int ns = 0;
        for (int k = 0; k < 3; ++k) {
            uint32_t e = m->cand[3 * (size_t)f + (size_t)k];
            if (e == UINT32_MAX) continue;
            uint32_t g = m->adj[3 * (size_t)f + (size_t)k];
            if (g == UINT32_MAX || (facing(sh, g, xa) > 0.0f) != front) sil[ns++] = e;
        }
        if (ns > 0) {
            uint32_t e = sil[(uint32_t)(rng_next_float(r) * (float)ns) % (uint32_t)ns];
            const bedge *be = &b->edges[e];
            float s = rng_next_float(r);
            memset(out, 0, sizeof *out);
            out->shape = b->shape;
            out->bshape = bi;
            out->edge = e;
            out->s = s;
            out->xb = v3_lerp(vpos(sh, be->a), vpos(sh, be->b), s);
            out->d = v3_normalize(v3_sub(out->xb, xa));
            return finish(p, out, u);
        }
        /* step across an edge toward the silhouette: mostly to the
         * neighbour that is closest to edge-on as seen from x_a (greedy
         * descent of |cos|), sometimes to a random one so that the walk
         * does not stall in a local minimum */
        int k = -1, kr = -1, nn = 0;
        float best = INFINITY;
        for (int q = 0; q < 3; ++q) {
            uint32_t g = m->adj[3 * (size_t)f + (size_t)q];
            if (g == UINT32_MAX) continue;
            float cg = fabsf(facing(sh, g, xa));
            if (cg < best) {
                best = cg;
                k = q;
            }
            if (rng_next_float(r) * (float)(++nn) < 1.0f) kr = q;
        }
        if (k < 0) return false;
        if (rng_next_float(r) < 0.2f) k = kr;
        uint32_t g = m->adj[3 * (size_t)f + (size_t)k];
        if (g == UINT32_MAX) return false;
        f = g;
    }
    return false;
}

bool project_seed(const projector *p, vec3 xa, vec3 w, const surface_hit *h, rng *r, bsample *out, float u[3])
{
    if (!h || h->shape < 0 || (uint32_t)h->shape >= p->s->shape_count) return false;
    int32_t bi = p->bshape_of[h->shape];
    if (bi < 0) return false;
    const shape *sh = &p->s->shapes[h->shape];
    switch (sh->kind) {
    case SHAPE_SPHERE: return project_sphere(p, (uint32_t)bi, sh, xa, w, out, u);
    case SHAPE_MESH: return project_mesh(p, (uint32_t)bi, sh, xa, h, r, out, u);
    case SHAPE_KIND_COUNT: break;
    }
    return false;
}
