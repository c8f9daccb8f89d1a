/* Projection of seeds onto a mesh's silhouettes (Zhang, Roussel, Jakob
 * 2023; DESIGN.md section 3.4): Walk across faces toward ones seen edge-on
 * from x_a, Jump by Newton steps on the smooth silhouette of the
 * interpolated vertex normals, or both, landing at a uniform point of the
 * first silhouette edge met. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "shapes/boundary_kinds.h"
#include "shapes/topology.h"

/* The slot k of face f whose edge (k, k+1 mod 3) joins corner slots a and b. */
static int edge_slot(int a, int b)
{
    for (int k = 0; k < 3; ++k)
        if ((a == k && b == (k + 1) % 3) || (b == k && a == (k + 1) % 3)) return k;
    return -1;
}

/* Face adjacency across the welded topology, and which candidate edge each
 * face edge is. */
pn_status mesh_proj_build(proj_mesh *m, const bshape *b, const shape *sh, errbuf *err)
{
    size_t n = (size_t)sh->face_count * 3u;
    m->adj = mem_malloc(sizeof(uint32_t) * (n ? n : 1u));
    m->cand = mem_malloc(sizeof(uint32_t) * (n ? n : 1u));
    if (!m->adj || !m->cand) return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for projection");
    for (size_t i = 0; i < n; ++i) m->adj[i] = m->cand[i] = UINT32_MAX;
    /* the topology is built once, at the scene's first commit */
    const mesh_topology *topo = sh->topo;
    if (!topo) return pn_error(err, PN_ERROR_INTERNAL, "mesh '%s' has no topology", sh->id ? sh->id : "");
    for (uint32_t e = 0; e < topo->edge_count; ++e) {
        const mesh_edge *me = &topo->edges[e];
        if (me->f1 == UINT32_MAX) continue;
        uint32_t fs[2] = {me->f0, me->f1};
        for (int j = 0; j < 2; ++j) {
            int sa = -1, sb = -1;
            for (int k = 0; k < 3; ++k) {
                uint32_t w = topo->weld[sh->faces[3 * (size_t)fs[j] + (size_t)k]];
                if (w == me->v0) sa = k;
                if (w == me->v1) sb = k;
            }
            int k = sa >= 0 && sb >= 0 ? edge_slot(sa, sb) : -1;
            if (k >= 0) m->adj[3 * (size_t)fs[j] + (size_t)k] = fs[1 - j];
        }
    }
    vec3 lo = v3s(INFINITY), hi = v3s(-INFINITY);
    for (uint32_t v = 0; v < sh->vertex_count; ++v) {
        lo = v3_min(lo, mesh_vertex(sh, v));
        hi = v3_max(hi, mesh_vertex(sh, v));
    }
    m->extent = sh->vertex_count ? v3_length(v3_sub(hi, lo)) : 0.0f;
    /* a Jump lands within about one mesh diameter, some sqrt(F) faces */
    m->locate_steps = 16u + 4u * (uint32_t)ceilf(sqrtf((float)sh->face_count));
    for (uint32_t e = 0; e < b->as.mesh.edge_count; ++e) {
        const bedge *be = &b->as.mesh.edges[e];
        int k = edge_slot(be->corner0[0], be->corner0[1]);
        if (k >= 0) m->cand[3 * (size_t)be->f0 + (size_t)k] = e;
        if (be->f1 != UINT32_MAX) {
            k = edge_slot(be->corner1[0], be->corner1[1]);
            if (k >= 0) m->cand[3 * (size_t)be->f1 + (size_t)k] = e;
        }
    }
    return PN_OK;
}

void mesh_proj_free(proj_mesh *m)
{
    mem_free(m->adj);
    mem_free(m->cand);
}

/* cos of the angle between face f's normal and the direction to x_a
 * (positive: front-facing as seen from x_a). */
static float facing(const shape *sh, uint32_t f, vec3 xa)
{
    const uint32_t *ix = sh->faces + 3 * (size_t)f;
    vec3 p0 = mesh_vertex(sh, ix[0]), p1 = mesh_vertex(sh, ix[1]), p2 = mesh_vertex(sh, ix[2]);
    vec3 n = v3_normalize(v3_cross(v3_sub(p1, p0), v3_sub(p2, p0)));
    vec3 c = v3_scale(v3_add(v3_add(p0, p1), p2), 1.0f / 3.0f);
    return v3_dot(n, v3_normalize(v3_sub(xa, c)));
}

/* Walk: from face *f, check its edges for a silhouette edge as seen from
 * x_a, else step to a neighbour, at most `steps` times; *f is left where
 * the walk ended. True when it met a silhouette edge: *out then holds a
 * uniform point on it (edge, s, x_b, d). */
static bool walk(const shape *sh, const bshape *b, const proj_mesh *m, vec3 xa, rng *r, uint32_t *f_io, int steps,
                 bsample *out)
{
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
            const bedge *be = &b->as.mesh.edges[e];
            float s = rng_next_float(r);
            out->as.mesh.edge = e;
            out->as.mesh.s = s;
            out->xb = v3_lerp(mesh_vertex(sh, be->a), mesh_vertex(sh, be->b), s);
            out->d = v3_normalize(v3_sub(out->xb, xa));
            return true;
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
    return false;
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
    vec3 p0 = mesh_vertex(sh, ix[0]);
    vec3 e1 = v3_sub(mesh_vertex(sh, ix[1]), p0), e2 = v3_sub(mesh_vertex(sh, ix[2]), p0), rq = v3_sub(q, p0);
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
 * (Newton's quadratic convergence), so mesh_project takes JUMP_STEPS.
 * One step from (f, bary); false when it is undefined. */
static bool newton_step(const shape *sh, const proj_mesh *m, vec3 xa, uint32_t f, vec2 bary, uint32_t *f_out,
                        vec2 *bary_out)
{
    const float *vn = shading_normals(sh);
    if (!vn || f >= sh->face_count) return false;
    const uint32_t *ix = sh->faces + 3 * (size_t)f;
    vec3 p0 = mesh_vertex(sh, ix[0]), p1 = mesh_vertex(sh, ix[1]), p2 = mesh_vertex(sh, ix[2]);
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

bool mesh_proj_jump(const shape *sh, const proj_mesh *m, vec3 xa, uint32_t f, vec2 bary, int steps, uint32_t *f_out,
                    vec2 *bary_out)
{
    bool moved = false;
    for (int i = 0; i < steps; ++i) {
        if (!newton_step(sh, m, xa, f, bary, &f, &bary)) break;
        moved = true;
    }
    if (!moved) return false;
    *f_out = f;
    *bary_out = bary;
    return true;
}

/* Newton steps per Jump: the third reaches float precision on smooth meshes */
enum { JUMP_STEPS = 3 };

bool mesh_project(const shape *sh, const bshape *b, const proj_mesh *m, proj_mode mode, int walk_steps,
                  vec3 xa, const surface_hit *h, rng *r, bsample *out)
{
    uint32_t f = h->prim, fj = f;
    vec2 bj;
    bool found = false;
    switch (mode) {
    case PROJ_WALK: found = walk(sh, b, m, xa, r, &f, walk_steps, out); break;
    case PROJ_JUMP:
        /* Jump from the seed, then walk from where it landed (or from the
         * seed when the step is undefined) */
        if (mesh_proj_jump(sh, m, xa, f, h->bary, JUMP_STEPS, &fj, &bj)) f = fj;
        found = walk(sh, b, m, xa, r, &f, walk_steps, out);
        break;
    case PROJ_HYBRID:
        found = walk(sh, b, m, xa, r, &f, walk_steps, out);
        if (found) break;
        /* Jump once from where the walk ended (its centroid when the walk
         * moved off the seed's face), then walk again */
        if (mesh_proj_jump(sh, m, xa, f, f == h->prim ? h->bary : v2(1.0f / 3.0f, 1.0f / 3.0f), JUMP_STEPS, &fj,
                           &bj))
            f = fj;
        found = walk(sh, b, m, xa, r, &f, walk_steps, out);
        break;
    case PROJ_MODE_COUNT: break;
    }
    return found;
}
