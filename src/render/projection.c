/* Projection operators for projective sampling (see render/projection.h). */
#include "render/projection.h"

#include <math.h>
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
    vec3 lo = v3s(INFINITY), hi = v3s(-INFINITY);
    for (uint32_t v = 0; v < sh->vertex_count; ++v) {
        lo = v3_min(lo, vpos(sh, v));
        hi = v3_max(hi, vpos(sh, v));
    }
    m->extent = sh->vertex_count ? v3_length(v3_sub(hi, lo)) : 0.0f;
    /* a Jump lands within about one mesh diameter, some sqrt(F) faces */
    m->locate_steps = 16u + 4u * (uint32_t)ceilf(sqrtf((float)sh->face_count));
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
    p->mode = s->integrator.proj_mode;
    /* an integrator that was zeroed rather than given its defaults
     * (integrator_set_defaults) gets 30 steps */
    p->walk_steps = s->integrator.proj_walk_steps > 0 ? s->integrator.proj_walk_steps : 30;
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

/* How a walk ended: with a sample, with a silhouette edge whose sample has
 * no preimage (the seed is dropped), or without a silhouette edge. */
typedef enum walk_end { WALK_SAMPLE, WALK_DROP, WALK_NONE } walk_end;

/* Walk: from face *f, check its edges for a silhouette edge as seen from
 * x_a, else step to a neighbour, at most `steps` times; *f is left where
 * the walk ended. */
static walk_end walk(const projector *p, uint32_t bi, const shape *sh, vec3 xa, rng *r, uint32_t *f_io, int steps,
                     bsample *out, float u[3])
{
    const proj_mesh *m = &p->meshes[bi];
    const bshape *b = &p->bs->shapes[bi];
    uint32_t f = *f_io;
    for (int step = 0;; ++step) {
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
            *f_io = f;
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
            return finish(p, out, u) ? WALK_SAMPLE : WALK_DROP;
        }
        if (step >= steps) break;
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
        if (k < 0) break;
        if (rng_next_float(r) < 0.2f) k = kr;
        f = m->adj[3 * (size_t)f + (size_t)k];
    }
    *f_io = f;
    return WALK_NONE;
}

/* The vertex normals the mesh shades with (stored, else the derived
 * angle-weighted ones; mesh.c's rule), or NULL for face normals. */
static const float *shading_normals(const shape *sh)
{
    return sh->face_normals ? NULL : (sh->normals ? sh->normals : sh->derived_normals);
}

/* Barycentrics (b0, b1, b2) of the orthogonal projection of q onto the
 * plane of face f: the least-squares solution of b1 e1 + b2 e2 = q - p0. */
static bool plane_bary(const shape *sh, uint32_t f, vec3 q, float b[3])
{
    const uint32_t *ix = sh->faces + 3 * (size_t)f;
    vec3 p0 = vpos(sh, ix[0]);
    vec3 e1 = v3_sub(vpos(sh, ix[1]), p0), e2 = v3_sub(vpos(sh, ix[2]), p0), rq = v3_sub(q, p0);
    float a11 = v3_dot(e1, e1), a12 = v3_dot(e1, e2), a22 = v3_dot(e2, e2);
    float det = a11 * a22 - a12 * a12;
    if (!(det > 1e-12f * a11 * a22)) return false;
    float r1 = v3_dot(rq, e1), r2 = v3_dot(rq, e2);
    b[1] = (a22 * r1 - a12 * r2) / det;
    b[2] = (a11 * r2 - a12 * r1) / det;
    b[0] = 1.0f - b[1] - b[2];
    return isfinite(b[1]) && isfinite(b[2]);
}

/* Jump (DESIGN.md 3.4): Newton's method on the smooth silhouette
 * condition. On face f with corners p_i and vertex normals n_i,
 * at barycentrics (b1, b2):
 *   p(b) = p0 + b1 e1 + b2 e2,  n(b) = n0 + b1 (n1 - n0) + b2 (n2 - n0)
 *   g(b) = n(b) . (p(b) - x_a)
 * (n left unnormalised: that scales g by a positive factor and keeps its
 * zero set, the smooth silhouette as seen from x_a). Its derivatives
 *   g_1 = (n1 - n0) . (p - x_a) + n . e1,  g_2 = (n2 - n0) . (p - x_a) + n . e2
 * define the in-plane gradient G = a e1 + c e2 with G . e_i = g_i (a 2x2
 * Gram system). The Newton step to the zero of the linearised g is
 *   p' = p - g G / |G|^2
 * in the triangle's plane, its length capped at the mesh's extent (near the
 * point that faces x_a head-on G -> 0 and the step grows without bound; the
 * cap still lands it toward the silhouette). p' generally lies off the
 * mesh: the landing point is its orthogonal projection onto the mesh,
 * found by walking from f across the edge opposite the most negative
 * barycentric of p' in the current face's plane until p' projects inside a
 * face (bounded steps; a step back to the face just left, at a ridge that
 * p' overhangs from both sides, also ends the search there). The next step
 * linearises g again on the face it landed on: on a smooth mesh sphere
 * |cos(n, view)| goes about 0.8 -> 0.1 -> 0.002 -> 1e-5 in three steps
 * (Newton's quadratic convergence), so project_mesh takes JUMP_STEPS.
 * One step from (f, bary); false when it is undefined. */
static bool newton_step(const projector *p, uint32_t bi, vec3 xa, uint32_t f, vec2 bary, uint32_t *f_out,
                        vec2 *bary_out)
{
    const shape *sh = &p->s->shapes[p->bs->shapes[bi].shape];
    const proj_mesh *m = &p->meshes[bi];
    const float *vn = shading_normals(sh);
    if (!vn || f >= sh->face_count) return false;
    const uint32_t *ix = sh->faces + 3 * (size_t)f;
    vec3 p0 = vpos(sh, ix[0]), p1 = vpos(sh, ix[1]), p2 = vpos(sh, ix[2]);
    vec3 n0 = v3(vn[3 * ix[0]], vn[3 * ix[0] + 1], vn[3 * ix[0] + 2]);
    vec3 n1 = v3(vn[3 * ix[1]], vn[3 * ix[1] + 1], vn[3 * ix[1] + 2]);
    vec3 n2 = v3(vn[3 * ix[2]], vn[3 * ix[2] + 1], vn[3 * ix[2] + 2]);
    vec3 e1 = v3_sub(p1, p0), e2 = v3_sub(p2, p0);
    vec3 dn1 = v3_sub(n1, n0), dn2 = v3_sub(n2, n0);
    vec3 pp = v3_fma(v3_fma(p0, e1, bary.x), e2, bary.y);
    vec3 nn = v3_fma(v3_fma(n0, dn1, bary.x), dn2, bary.y);
    vec3 rel = v3_sub(pp, xa);
    float g = v3_dot(nn, rel);
    float g1 = v3_dot(dn1, rel) + v3_dot(nn, e1), g2 = v3_dot(dn2, rel) + v3_dot(nn, e2);
    float a11 = v3_dot(e1, e1), a12 = v3_dot(e1, e2), a22 = v3_dot(e2, e2);
    float det = a11 * a22 - a12 * a12;
    if (!(det > 1e-12f * a11 * a22)) return false;
    float ga = (a22 * g1 - a12 * g2) / det, gc = (a11 * g2 - a12 * g1) / det;
    vec3 G = v3_add(v3_scale(e1, ga), v3_scale(e2, gc));
    float G2 = ga * g1 + gc * g2; /* |G|^2 = G . (a e1 + c e2) = a g_1 + c g_2 */
    if (!(G2 > 0.0f) || !isfinite(G2)) return false;
    vec3 step = v3_scale(G, -g / G2);
    float len = v3_length(step);
    if (!isfinite(len)) return false;
    if (len > m->extent) step = v3_scale(step, m->extent / len);
    vec3 q = v3_add(pp, step);
    uint32_t prev = UINT32_MAX;
    float b[3];
    for (uint32_t it = 0;; ++it) {
        if (!plane_bary(sh, f, q, b)) return false;
        int j = 0;
        for (int k = 1; k < 3; ++k)
            if (b[k] < b[j]) j = k;
        if (b[j] >= 0.0f || it >= m->locate_steps) break;
        /* the edge opposite corner j joins corners j+1 and j+2: slot (j+1) mod 3 */
        uint32_t nf = m->adj[3 * (size_t)f + (size_t)((j + 1) % 3)];
        if (nf == UINT32_MAX || nf == prev) break;
        prev = f;
        f = nf;
    }
    /* the nearest point of the face: clamp into the triangle */
    for (int k = 0; k < 3; ++k) b[k] = fmaxf(b[k], 0.0f);
    float sum = b[0] + b[1] + b[2];
    if (!(sum > 0.0f)) return false;
    *f_out = f;
    *bary_out = v2(b[1] / sum, b[2] / sum);
    return true;
}

bool proj_jump(const projector *p, uint32_t bi, vec3 xa, uint32_t f, vec2 bary, int steps, uint32_t *f_out,
               vec2 *bary_out)
{
    bool moved = false;
    for (int i = 0; i < steps; ++i) {
        if (!newton_step(p, bi, xa, f, bary, &f, &bary)) break;
        moved = true;
    }
    if (!moved) return false;
    *f_out = f;
    *bary_out = bary;
    return true;
}

/* Newton steps per Jump: the third reaches float precision on smooth meshes */
enum { JUMP_STEPS = 3 };

static bool project_mesh(const projector *p, uint32_t bi, const shape *sh, vec3 xa, const surface_hit *h, rng *r,
                         bsample *out, float u[3])
{
    uint32_t f = h->prim, fj = f;
    vec2 bj;
    walk_end e = WALK_NONE;
    switch (p->mode) {
    case PROJ_WALK: e = walk(p, bi, sh, xa, r, &f, p->walk_steps, out, u); break;
    case PROJ_JUMP:
        /* Jump from the seed, then walk from where it landed (or from the
         * seed when the step is undefined) */
        if (proj_jump(p, bi, xa, f, h->bary, JUMP_STEPS, &fj, &bj)) f = fj;
        e = walk(p, bi, sh, xa, r, &f, p->walk_steps, out, u);
        break;
    case PROJ_HYBRID:
        e = walk(p, bi, sh, xa, r, &f, p->walk_steps, out, u);
        if (e != WALK_NONE) break;
        /* Jump once from where the walk ended (its centroid when the walk
         * moved off the seed's face), then walk again */
        if (proj_jump(p, bi, xa, f, f == h->prim ? h->bary : v2(1.0f / 3.0f, 1.0f / 3.0f), JUMP_STEPS, &fj, &bj))
            f = fj;
        e = walk(p, bi, sh, xa, r, &f, p->walk_steps, out, u);
        break;
    case PROJ_MODE_COUNT: break;
    }
    return e == WALK_SAMPLE;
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

bool proj_mirror_viewpoint(vec3 prev, vec3 xa, vec3 n, vec3 wi, vec3 w, vec3 *view)
{
    if (!(v3_dot(v3_reflect(wi, n), w) >= cosf(PROJ_MIRROR_ANGLE))) return false;
    *view = v3_sub(prev, v3_scale(n, 2.0f * v3_dot(v3_sub(prev, xa), n)));
    return true;
}
