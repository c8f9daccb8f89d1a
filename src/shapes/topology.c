/* Mesh topology for the boundary (silhouette) terms: vertices welded by
 * exact position, then the edge table over welded ids, built with two stable
 * counting-sort passes (O(F + V)) so the output is sorted by (v0, v1) and,
 * within an edge, by face index. */
#include "shapes/topology.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"

#define EMPTY UINT32_MAX

/* Position bits, with -0 turned into +0 by adding +0.0f (x + 0 = x for
 * every other value), so both zeros weld. */
static void key_of(const float *p, uint32_t k[3])
{
    for (int i = 0; i < 3; ++i) {
        float x = p[i] + 0.0f;
        memcpy(&k[i], &x, sizeof x);
    }
}

static size_t hash3(const uint32_t k[3])
{
    uint64_t h = (uint64_t)k[0] * 0x9E3779B97F4A7C15ull;
    h ^= ((uint64_t)k[1] + 0x632BE59BD9B4E019ull) * 0xC2B2AE3D27D4EB4Full;
    h ^= ((uint64_t)k[2] + 0x165667B19E3779F9ull) * 0x85EBCA77C2B2AE63ull;
    h ^= h >> 29;
    h *= 0xBF58476D1CE4E5B9ull;
    h ^= h >> 32;
    return (size_t)h;
}

/* Welded ids in order of first appearance (deterministic). Returns false on
 * allocation failure. */
static bool weld(const float *pos, uint32_t nv, uint32_t *weld_of, uint32_t *welded_count)
{
    size_t cap = 16;
    while (cap < 2 * (size_t)nv) cap *= 2;
    uint32_t *slot = mem_malloc(cap * sizeof *slot);   /* original vertex that owns the slot */
    if (!slot) return false;
    memset(slot, 0xff, cap * sizeof *slot);
    size_t mask = cap - 1;
    uint32_t n = 0;
    for (uint32_t v = 0; v < nv; ++v) {
        uint32_t k[3], o[3];
        key_of(pos + 3 * (size_t)v, k);
        size_t i = hash3(k) & mask;
        for (;;) {
            if (slot[i] == EMPTY) {
                slot[i] = v;
                weld_of[v] = n++;
                break;
            }
            key_of(pos + 3 * (size_t)slot[i], o);
            if (o[0] == k[0] && o[1] == k[1] && o[2] == k[2]) {
                weld_of[v] = weld_of[slot[i]];
                break;
            }
            i = (i + 1) & mask;
        }
    }
    mem_free(slot);
    *welded_count = n;
    return true;
}

/* Zero area as mesh_validate judges it: |e1 x e2| <= 1e-12 |e1| |e2|. */
static bool zero_area(const float *pos, uint32_t a, uint32_t b, uint32_t c)
{
    double e1[3], e2[3];
    for (int k = 0; k < 3; ++k) {
        e1[k] = (double)pos[3 * (size_t)b + (size_t)k] - (double)pos[3 * (size_t)a + (size_t)k];
        e2[k] = (double)pos[3 * (size_t)c + (size_t)k] - (double)pos[3 * (size_t)a + (size_t)k];
    }
    double x = e1[1] * e2[2] - e1[2] * e2[1], y = e1[2] * e2[0] - e1[0] * e2[2], z = e1[0] * e2[1] - e1[1] * e2[0];
    double l1 = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2];
    double l2 = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2];
    return sqrt(x * x + y * y + z * z) <= 1e-12 * sqrt(l1) * sqrt(l2);
}

typedef struct half { uint32_t v0, v1, f; } half;

/* Stable counting sort of src into dst by key (v0 or v1), keys < n. (src is
 * not const: gcc 12 then warns maybe-uninitialized about malloc'ed input.) */
static void counting_sort(half *src, half *dst, size_t m, uint32_t n, uint32_t *count, bool by_v0)
{
    memset(count, 0, ((size_t)n + 1) * sizeof *count);
    for (size_t i = 0; i < m; ++i) ++count[(by_v0 ? src[i].v0 : src[i].v1) + 1];
    for (uint32_t k = 0; k < n; ++k) count[k + 1] += count[k];
    for (size_t i = 0; i < m; ++i) dst[count[by_v0 ? src[i].v0 : src[i].v1]++] = src[i];
}

void mesh_topology_free(mesh_topology *t)
{
    mem_free(t->weld);
    mem_free(t->edges);
    memset(t, 0, sizeof *t);
}

pn_status mesh_topology_build(const float *positions, uint32_t vertex_count, const uint32_t *faces,
                              uint32_t face_count, mesh_topology *out, errbuf *err)
{
    memset(out, 0, sizeof *out);
    if ((vertex_count && !positions) || (face_count && !faces))
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "mesh topology: NULL array");
    for (size_t i = 0; i < 3 * (size_t)face_count; ++i)
        if (faces[i] >= vertex_count)
            return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "mesh topology: face %zu has vertex index %u out of range (%u vertices)",
                            i / 3, faces[i], vertex_count);

    out->weld = mem_malloc(((size_t)vertex_count + 1) * sizeof(uint32_t));
    if (!out->weld || !weld(positions, vertex_count, out->weld, &out->welded_count)) {
        mesh_topology_free(out);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "mesh topology: out of memory");
    }
    const uint32_t *w = out->weld;

    size_t m = 3 * (size_t)face_count;
    half *h = mem_malloc((m + 1) * sizeof *h), *tmp = mem_malloc((m + 1) * sizeof *tmp);
    uint32_t *count = mem_malloc(((size_t)out->welded_count + 1) * sizeof *count);
    if (!h || !tmp || !count) {
        mem_free(h);
        mem_free(tmp);
        mem_free(count);
        mesh_topology_free(out);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "mesh topology: out of memory");
    }
    /* one record per face side, emitted in face order so that the stable
     * sorts keep faces ascending along each edge */
    size_t nh = 0;
    for (uint32_t f = 0; f < face_count; ++f) {
        const uint32_t *fv = faces + 3 * (size_t)f;
        uint32_t a = w[fv[0]], b = w[fv[1]], c = w[fv[2]];
        if (a == b || b == c || a == c || zero_area(positions, fv[0], fv[1], fv[2])) {
            ++out->degenerate_faces;
            continue;
        }
        uint32_t s[3][2] = {{a, b}, {b, c}, {c, a}};
        for (int k = 0; k < 3; ++k) {
            h[nh].v0 = s[k][0] < s[k][1] ? s[k][0] : s[k][1];
            h[nh].v1 = s[k][0] < s[k][1] ? s[k][1] : s[k][0];
            h[nh].f = f;
            ++nh;
        }
    }
    /* LSD radix over (v0, v1): by v1, then stably by v0 */
    counting_sort(h, tmp, nh, out->welded_count, count, false);
    counting_sort(tmp, h, nh, out->welded_count, count, true);
    mem_free(tmp);
    mem_free(count);

    size_t ne = 0;
    for (size_t i = 0; i < nh; ++i)
        if (i == 0 || h[i].v0 != h[i - 1].v0 || h[i].v1 != h[i - 1].v1) ++ne;
    out->edges = ne > UINT32_MAX ? NULL : mem_malloc((ne + 1) * sizeof *out->edges);
    if (!out->edges) {
        mem_free(h);
        mesh_topology_free(out);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "mesh topology: out of memory");
    }
    size_t e = 0;
    for (size_t i = 0; i < nh;) {
        size_t j = i + 1;
        while (j < nh && h[j].v0 == h[i].v0 && h[j].v1 == h[i].v1) ++j;
        mesh_edge *ed = &out->edges[e++];
        ed->v0 = h[i].v0;
        ed->v1 = h[i].v1;
        ed->f0 = h[i].f;
        ed->f1 = j - i >= 2 ? h[i + 1].f : UINT32_MAX;
        if (j - i == 1) {
            ed->kind = EDGE_BOUNDARY;
            ++out->boundary_edges;
        } else if (j - i == 2) {
            ed->kind = EDGE_INTERIOR;
        } else {
            ed->kind = EDGE_NONMANIFOLD;
            ++out->nonmanifold_edges;
        }
        i = j;
    }
    mem_free(h);
    out->edge_count = (uint32_t)ne;
    return PN_OK;
}

pn_status mesh_topology_create(const float *positions, uint32_t vertex_count, const uint32_t *faces,
                               uint32_t face_count, mesh_topology **out, errbuf *err)
{
    *out = NULL;
    mesh_topology t;
    pn_status st = mesh_topology_build(positions, vertex_count, faces, face_count, &t, err);
    if (st != PN_OK) return st;
    /* the struct, then the edges, then the weld table: each part stays
     * aligned for its type (a mesh_edge holds only 4-byte fields) */
    size_t edges = (size_t)t.edge_count * sizeof *t.edges, weld = (size_t)vertex_count * sizeof *t.weld;
    mesh_topology *one = mem_malloc(sizeof *one + edges + weld);
    if (!one) {
        mesh_topology_free(&t);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "mesh topology: out of memory");
    }
    *one = t;
    one->edges = (mesh_edge *)(void *)(one + 1);
    one->weld = (uint32_t *)(void *)((char *)(one + 1) + edges);
    if (edges) memcpy(one->edges, t.edges, edges);
    if (weld) memcpy(one->weld, t.weld, weld);
    mesh_topology_free(&t);
    *out = one;
    return PN_OK;
}
