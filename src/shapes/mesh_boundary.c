/* The boundary of a triangle mesh (DESIGN.md sections 3.1, 3.2): candidate
 * silhouette edges of the welded topology (open boundaries and non-coplanar
 * interior edges; concave edges of closed meshes left out), chosen in
 * proportion to length, with either uniform-sphere or silhouette-lune
 * directions; every map has its exact inverse, for guiding. An edge is a
 * silhouette for d when one face looks toward d and the other away (or it
 * is open), and mesh_edge_normal is the one rule for its boundary normal. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "math/warp.h"
#include "penumbra/penumbra.h"
#include "shapes/boundary_kinds.h"
#include "shapes/topology.h"

#define NO_FACE UINT32_MAX
/* Faces are coplanar (no silhouette) when the far corner of one lies within
 * this relative distance of the other's plane: rounding of float positions,
 * not a small dihedral angle. A slightly folded quad's diagonal (tube and
 * torus meshes: dihedral angles of 1e-3) is a silhouette wherever the
 * viewer is near edge-on, which is where outlines are. */
#define COPLANAR_REL 1e-6f
/* Below this |t x d| (or |nb . e|) the boundary normal is not defined. */
#define DEGENERATE_SIN 1e-6f

static uint32_t corner(const shape *sh, uint32_t f, uint32_t slot) { return sh->faces[3 * (size_t)f + slot]; }

/* Unit normal following the winding, cross(p1 - p0, p2 - p0); zero if degenerate. */
static vec3 face_normal(const shape *sh, uint32_t f)
{
    vec3 p0 = mesh_vertex(sh, corner(sh, f, 0)), p1 = mesh_vertex(sh, corner(sh, f, 1)),
         p2 = mesh_vertex(sh, corner(sh, f, 2));
    return v3_normalize(v3_cross(v3_sub(p1, p0), v3_sub(p2, p0)));
}

/* The slots of the two welded ends in face f (false if the face lacks one). */
static bool find_slots(const shape *sh, const uint32_t *weld, uint32_t f, uint32_t w0, uint32_t w1, uint8_t slot[2])
{
    int sa = -1, sb = -1;
    for (int k = 0; k < 3; ++k) {
        uint32_t wv = weld[corner(sh, f, (uint32_t)k)];
        if (wv == w0) sa = k;
        else if (wv == w1) sb = k;
    }
    if (sa < 0 || sb < 0) return false;
    slot[0] = (uint8_t)sa;
    slot[1] = (uint8_t)sb;
    return true;
}

/* Frame of the plane perpendicular to the edge axis t: e1 along n0, e2
 * perpendicular to both and turned toward n1, so that n1 sits at azimuth
 * alpha in (0, pi] and the two lunes are the azimuth ranges
 * (-pi/2, alpha - pi/2) (d.n0 > 0 > d.n1) and (pi/2, pi/2 + alpha)
 * (d.n0 < 0 < d.n1). */
static void lune_frame(vec3 n0, vec3 n1, vec3 t, vec3 *e1, vec3 *e2)
{
    *e1 = v3_normalize(v3_fma(n0, t, -v3_dot(n0, t)));
    *e2 = v3_cross(t, *e1);
    if (v3_dot(*e2, n1) < 0.0f) *e2 = v3_neg(*e2);
}

typedef struct edge_geom {
    vec3 pa, pb, t;
    float len;
} edge_geom;

static edge_geom edge_geometry(const shape *sh, const bedge *e)
{
    edge_geom g;
    g.pa = mesh_vertex(sh, e->a);
    g.pb = mesh_vertex(sh, e->b);
    vec3 ab = v3_sub(g.pb, g.pa);
    g.len = v3_length(ab);
    g.t = g.len > 0.0f ? v3_scale(ab, 1.0f / g.len) : v3s(0.0f);
    return g;
}

/* Unit in-plane direction from the edge into face f (perpendicular to t),
 * through the face's third corner. */
static vec3 into_face(const shape *sh, uint32_t f, const uint8_t slot[2], const edge_geom *g)
{
    uint32_t opp = corner(sh, f, (uint32_t)(3 - slot[0] - slot[1]));
    vec3 q = v3_sub(mesh_vertex(sh, opp), g->pa);
    return v3_normalize(v3_fma(q, g->t, -v3_dot(q, g->t)));
}
/* ---- build ---------------------------------------------------------------- */

/* Spreads the low 10 bits of v to every third bit (Morton code). */
static uint32_t spread3(uint32_t v)
{
    v &= 0x3ffu;
    v = (v | (v << 16)) & 0x030000ffu;
    v = (v | (v << 8)) & 0x0300f00fu;
    v = (v | (v << 4)) & 0x030c30c3u;
    v = (v | (v << 2)) & 0x09249249u;
    return v;
}

typedef struct edge_key {
    uint32_t code, index;
} edge_key;

static int edge_key_cmp(const void *pa, const void *pb)
{
    const edge_key *a = (const edge_key *)pa, *b = (const edge_key *)pb;
    if (a->code != b->code) return a->code < b->code ? -1 : 1;
    return a->index < b->index ? -1 : (a->index > b->index);
}

/* Orders edges[0..n) along a Morton curve of their midpoints, so that
 * neighbouring u.x (and so neighbouring cells of a guiding grid or octree)
 * are neighbouring edges in space. False when scratch memory ran out (the
 * order is then left as it was). */
static bool sort_edges_spatially(bedge *edges, uint32_t n, const shape *sh)
{
    edge_key *keys = mem_malloc(sizeof *keys * (n ? n : 1u));
    bedge *tmp = mem_malloc(sizeof *tmp * (n ? n : 1u));
    if (!keys || !tmp) {
        mem_free(keys);
        mem_free(tmp);
        return false;
    }
    vec3 lo = v3s(INFINITY), hi = v3s(-INFINITY);
    for (uint32_t i = 0; i < n; ++i) {
        vec3 m = v3_scale(v3_add(mesh_vertex(sh, edges[i].a), mesh_vertex(sh, edges[i].b)), 0.5f);
        lo = v3_min(lo, m);
        hi = v3_max(hi, m);
    }
    vec3 ext = v3_sub(hi, lo);
    for (uint32_t i = 0; i < n; ++i) {
        vec3 m = v3_scale(v3_add(mesh_vertex(sh, edges[i].a), mesh_vertex(sh, edges[i].b)), 0.5f);
        uint32_t q[3];
        for (int k = 0; k < 3; ++k) {
            float e = v3_get(ext, k);
            float t = e > 0.0f ? (v3_get(m, k) - v3_get(lo, k)) / e : 0.0f;
            q[k] = (uint32_t)clampf(t * 1023.0f, 0.0f, 1023.0f);
        }
        keys[i].code = spread3(q[0]) | (spread3(q[1]) << 1) | (spread3(q[2]) << 2);
        keys[i].index = i;
    }
    qsort(keys, n, sizeof *keys, edge_key_cmp);
    for (uint32_t i = 0; i < n; ++i) tmp[i] = edges[keys[i].index];
    memcpy(edges, tmp, sizeof *tmp * n);
    mem_free(keys);
    mem_free(tmp);
    return true;
}

/* The candidate edge of topology edge te (welded ids weld) in *e; false
 * when te is no candidate: degenerate, coplanar, or concave on a closed
 * surface. */
static bool candidate_edge(const shape *sh, const uint32_t *weld, const mesh_edge *te, bool closed, bedge *e)
{
    memset(e, 0, sizeof *e);
    e->f0 = te->f0;
    if (!find_slots(sh, weld, e->f0, te->v0, te->v1, e->corner0)) return false;
    e->a = corner(sh, e->f0, e->corner0[0]);
    e->b = corner(sh, e->f0, e->corner0[1]);
    edge_geom g = edge_geometry(sh, e);
    if (!(g.len > 0.0f) || !isfinite(g.len)) return false;
    e->length = g.len;
    e->n0 = face_normal(sh, e->f0);
    if (v3_is_zero(e->n0)) return false;
    switch (te->kind) {
    case EDGE_BOUNDARY:
        e->f1 = NO_FACE;
        e->n1 = v3s(0.0f);
        e->lune = 4.0f * PN_PI;
        break;
    case EDGE_INTERIOR:
    case EDGE_NONMANIFOLD: {
        /* non-manifold edges: judged between their first two faces */
        e->f1 = te->f1;
        if (!find_slots(sh, weld, e->f1, te->v0, te->v1, e->corner1)) return false;
        e->n1 = face_normal(sh, e->f1);
        if (v3_is_zero(e->n1)) return false;
        float c = v3_dot(e->n0, e->n1);
        /* the height of f1's third corner over f0's plane */
        vec3 q = v3_sub(mesh_vertex(sh, corner(sh, e->f1, (uint32_t)(3 - e->corner1[0] - e->corner1[1]))), g.pa);
        float h = v3_dot(q, e->n0);
        bool flat = fabsf(h) <= COPLANAR_REL * v3_length(q);
        if (flat && c > 0.0f) return false;
        if (closed) {
            /* convex iff f1's third corner lies below f0's plane; a
             * zero-thickness fold (normals opposite, corner in the
             * plane) is a knife edge and convex too */
            bool knife = flat && c < 0.0f;
            if (!(h < 0.0f) && !knife) return false;
        }
        vec3 e1, e2;
        lune_frame(e->n0, e->n1, g.t, &e1, &e2);
        /* e2 leans toward n1, so the sine is >= 0 up to rounding (which
         * must not turn a knife edge's alpha = pi into -pi) */
        float alpha = atan2f(fabsf(v3_dot(e->n1, e2)), v3_dot(e->n1, e1));
        if (!(alpha > 0.0f)) return false;
        e->lune = 4.0f * alpha;
        break;
    }
    }
    return true;
}

/* Candidate edges of one mesh; weight: their total length (0 when it has none). */
pn_status mesh_bspace_build(bshape *b, const shape *sh, double *weight, errbuf *err)
{
    mesh_bspace *bsh = &b->as.mesh;
    /* the topology is built once, at the scene's first commit */
    const mesh_topology *topo = sh->topo;
    if (!topo) return pn_error(err, PN_ERROR_INTERNAL, "mesh '%s' has no topology", sh->id ? sh->id : "");
    if (topo->edge_count == 0) return PN_OK;
    /* A closed orientable surface: its concave edges can never be silhouettes
     * (the occluder itself hides them from every side). */
    bool closed = topo->boundary_edges == 0 && topo->nonmanifold_edges == 0;
    bedge *edges = mem_malloc(topo->edge_count * sizeof *edges);
    float *lengths = mem_malloc(topo->edge_count * sizeof *lengths);
    if (!edges || !lengths) {
        mem_free(edges);
        mem_free(lengths);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "boundary space: out of memory");
    }
    uint32_t n = 0;
    double total = 0.0;
    for (uint32_t i = 0; i < topo->edge_count; ++i) {
        bedge e;
        if (!candidate_edge(sh, topo->weld, &topo->edges[i], closed, &e)) continue;
        edges[n] = e;
        lengths[n] = e.length;
        total += (double)e.length;
        ++n;
    }
    if (n == 0 || !(total > 0.0)) {
        mem_free(edges);
        mem_free(lengths);
        return PN_OK;
    }
    if (!sort_edges_spatially(edges, n, sh)) {
        mem_free(edges);
        mem_free(lengths);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "boundary space: out of memory");
    }
    for (uint32_t i = 0; i < n; ++i) lengths[i] = edges[i].length;
    bool ok = distrib1d_init(&bsh->edge_distrib, lengths, n);
    mem_free(lengths);
    if (!ok) {
        mem_free(edges);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "boundary space: out of memory");
    }
    bedge *shrunk = mem_realloc(edges, n * sizeof *edges);
    bsh->edges = shrunk ? shrunk : edges;
    bsh->edge_count = n;
    bsh->total_length = (float)total;
    *weight = (double)bsh->total_length;
    return PN_OK;
}

void mesh_bspace_free(bshape *b)
{
    mem_free(b->as.mesh.edges);
    distrib1d_free(&b->as.mesh.edge_distrib);
}

/* ---- the boundary normal ------------------------------------------------------ */

/* The one rule for a mesh edge's boundary normal (DESIGN.md section 3),
 * used by the sample space, its density and the primary silhouettes: e is
 * a silhouette for d when one face looks toward d and the other away (or e
 * is open); n_b = +-(d x t) / sin(phi), sin(phi) = |d x t| (written to
 * *sinphi whatever the outcome), turned away from the occluder. Both faces
 * lie on the occluder's side of the plane (t, d); the face seen more nearly
 * edge-on says least, so the side is judged by the other one. *face is the
 * face seen from the sensor side (its normal faces -d; f0 when open). False
 * when e is not a silhouette for d or the normal is not defined. */
static bool mesh_edge_normal(const shape *sh, const bedge *e, const edge_geom *g, vec3 d, vec3 *nb, float *sinphi,
                             uint32_t *face)
{
    bool open = e->f1 == NO_FACE;
    vec3 m = v3_cross(d, g->t);
    *sinphi = v3_length(m);
    if (!(*sinphi > DEGENERATE_SIN) || !(g->len > 0.0f)) return false;
    float c0 = v3_dot(d, e->n0), c1 = v3_dot(d, e->n1);
    /* silhouette: one face toward the sensor, one away (3, validity); a
     * face seen exactly edge-on (c = 0, as faces along a mesh's symmetry
     * axis are from an orthographic camera on it) counts as turned away, so
     * that the outline running along it is counted once, at the edge it
     * shares with a face turned toward the sensor */
    if (!open && (c0 < 0.0f) == (c1 < 0.0f)) return false;
    vec3 n = v3_scale(m, 1.0f / *sinphi);
    float k0 = v3_dot(n, into_face(sh, e->f0, e->corner0, g));
    float k = k0;
    if (!open) {
        float k1 = v3_dot(n, into_face(sh, e->f1, e->corner1, g));
        if (fabsf(k1) > fabsf(k0)) k = k1;
    }
    if (!(fabsf(k) > DEGENERATE_SIN)) return false;
    *nb = k > 0.0f ? v3_neg(n) : n;
    *face = !open && !(c0 < 0.0f) ? e->f1 : e->f0;
    return true;
}

/* Barycentrics (of the 2nd and 3rd corner) of the point s along edge e in
 * face f, whose corner slots of a and b are slot. */
static vec2 edge_bary(const uint8_t slot[2], float s)
{
    float b[3] = {0.0f, 0.0f, 0.0f};
    b[slot[0]] = 1.0f - s;
    b[slot[1]] = s;
    return v2(b[1], b[2]);
}

static void set_invalid(bsample *out)
{
    out->valid = false;
    out->pdf = 0.0f;
    out->nb = v3s(0.0f);
}

/* Point s of candidate edge e (index ei) into out: the payload's edge and
 * s, and x_b; returns the edge's geometry. */
static edge_geom edge_point(const shape *sh, const bedge *e, uint32_t ei, float s, bsample *out)
{
    edge_geom g = edge_geometry(sh, e);
    out->as.mesh.edge = ei;
    out->as.mesh.s = s;
    out->xb = v3_lerp(g.pa, g.pb, s);
    return g;
}

/* The sample at point s of candidate edge ei seen along unit d: x_b, the
 * boundary normal, sin(phi), the sensor-side face and its barycentrics, and
 * pdf = weight (len / total) (1 / len) pdf_dir, pdf_dir the density of d
 * in the direction measure of the mode. */
static void edge_sample(const shape *sh, const bshape *bsh, uint32_t ei, float s, vec3 d, float pdf_dir,
                        bsample *out)
{
    const bedge *e = &bsh->as.mesh.edges[ei];
    edge_geom g = edge_point(sh, e, ei, s, out);
    mesh_bpoint *mp = &out->as.mesh;
    out->d = d;
    mp->face = e->f0;
    mp->bary = edge_bary(e->corner0, s);
    if (!mesh_edge_normal(sh, e, &g, d, &out->nb, &out->geom, &mp->face)) {
        set_invalid(out);
        return;
    }
    if (mp->face != e->f0) mp->bary = edge_bary(e->corner1, s);
    out->pdf = bsh->weight * pdf_dir / bsh->as.mesh.total_length;
    out->valid = out->pdf > 0.0f && isfinite(out->pdf);
    if (!out->valid) set_invalid(out);
}

/* ---- the maps ------------------------------------------------------------- */

static bool lune_mode(const bedge *e, bdir_mode mode) { return mode == BDIR_LUNE && e->f1 != NO_FACE; }

/* A direction uniform inside e's two silhouette lunes: u1 picks a lune (1/2
 * each) and the azimuth uniformly inside it, u2 cos(theta) about t
 * uniformly (uniform area on the lunes); density 1 / lune. */
static vec3 lune_direction(const shape *sh, const bedge *e, float u1, float u2)
{
    edge_geom g = edge_geometry(sh, e);
    vec3 e1, e2;
    lune_frame(e->n0, e->n1, g.t, &e1, &e2);
    float alpha = 0.25f * e->lune;
    int lune = u1 < 0.5f ? 0 : 1;
    float v = lune ? 2.0f * u1 - 1.0f : 2.0f * u1;
    float phi = (lune ? 0.5f * PN_PI : -0.5f * PN_PI) + alpha * v;
    float z = 1.0f - 2.0f * u2;
    float rr = safe_sqrtf(1.0f - z * z);
    vec3 d = v3_add(v3_add(v3_scale(e1, rr * cosf(phi)), v3_scale(e2, rr * sinf(phi))), v3_scale(g.t, z));
    return v3_normalize(d);
}

void mesh_bspace_sample(const shape *sh, const bshape *b, float us, float u1, float u2, bdir_mode mode, bsample *out)
{
    float sr;
    uint32_t ei = distrib1d_sample(&b->as.mesh.edge_distrib, us, &sr);
    const bedge *e = &b->as.mesh.edges[ei];
    if (lune_mode(e, mode)) {
        vec3 d = lune_direction(sh, e, u1, u2);
        edge_sample(sh, b, ei, sr, d, 1.0f / e->lune, out);
    } else {
        edge_sample(sh, b, ei, sr, square_to_uniform_sphere(v2(u1, u2)), PN_INV_4PI, out);
    }
}

/* Angle a - lo brought into [-tol, 2 pi - tol). */
static float wrap_from(float a, float lo)
{
    const float tol = 1e-6f;
    float x = a - lo;
    while (x < -tol) x += 2.0f * PN_PI;
    while (x >= 2.0f * PN_PI - tol) x -= 2.0f * PN_PI;
    return x;
}

/* The inverse of lune_direction; false outside both lunes. */
static bool lune_invert(const bedge *e, const edge_geom *g, vec3 d, float u[3])
{
    vec3 e1, e2;
    lune_frame(e->n0, e->n1, g->t, &e1, &e2);
    float alpha = 0.25f * e->lune;
    float phi = atan2f(v3_dot(d, e2), v3_dot(d, e1));
    const float tol = 1e-6f;
    float a0 = wrap_from(phi, -0.5f * PN_PI), a1 = wrap_from(phi, 0.5f * PN_PI);
    int lune;
    float a;
    if (a0 <= alpha + tol) {
        lune = 0;
        a = a0;
    } else if (a1 <= alpha + tol) {
        lune = 1;
        a = a1;
    } else {
        return false;
    }
    float v = bspace_clamp_u(a / alpha);
    u[1] = bspace_clamp_u(lune ? 0.5f + 0.5f * v : 0.5f * v);
    u[2] = bspace_clamp_u((1.0f - clampf(v3_dot(d, g->t), -1.0f, 1.0f)) * 0.5f);
    return true;
}

bool mesh_bspace_invert(const shape *sh, const bshape *b, const bsample *smp, vec3 d, bdir_mode mode, float *us,
                        float u[3])
{
    const mesh_bspace *ms = &b->as.mesh;
    if (smp->as.mesh.edge >= ms->edge_count) return false;
    const bedge *e = &ms->edges[smp->as.mesh.edge];
    edge_geom g = edge_geometry(sh, e);
    if (!(g.len > 0.0f)) return false;
    /* s from the position: its projection onto the edge */
    float sp = bspace_clamp_u(v3_dot(v3_sub(smp->xb, g.pa), g.t) / g.len);
    const distrib1d *ed = &ms->edge_distrib;
    *us = bspace_unscale(ed->cdf[smp->as.mesh.edge], ed->cdf[smp->as.mesh.edge + 1], sp);
    if (lune_mode(e, mode)) return lune_invert(e, &g, d, u);
    vec2 q = uniform_sphere_to_square(d);
    u[1] = bspace_clamp_u(q.x);
    u[2] = bspace_clamp_u(q.y);
    return true;
}

float mesh_bspace_pdf(const shape *sh, const bshape *b, const bsample *smp, vec3 d, bdir_mode mode)
{
    uint32_t ei = smp->as.mesh.edge;
    if (ei >= b->as.mesh.edge_count) return 0.0f;
    const bedge *e = &b->as.mesh.edges[ei];
    bsample tmp = *smp;
    edge_sample(sh, b, ei, clampf(smp->as.mesh.s, 0.0f, 1.0f), d, lune_mode(e, mode) ? 1.0f / e->lune : PN_INV_4PI,
                &tmp);
    return tmp.pdf;
}

/* ---- silhouettes seen from the camera --------------------------------------- */

/* Candidate edges with one face toward the viewer and one away, or open:
 * seen from point c, or along unit direction dir when parallel (an
 * orthographic camera). Each is weighted by the angle it subtends at c,
 * or by its length across dir. */
static uint32_t silhouettes_seen(const shape *sh, const bshape *b, uint32_t bi, vec3 c, vec3 dir, bool parallel,
                                 sil_item *out, float *weight)
{
    uint32_t n = 0;
    for (uint32_t k = 0; k < b->as.mesh.edge_count; ++k) {
        const bedge *e = &b->as.mesh.edges[k];
        vec3 pa = mesh_vertex(sh, e->a), pb = mesh_vertex(sh, e->b);
        vec3 q = parallel ? dir : v3_sub(pa, c);
        bool sil = e->f1 == NO_FACE || (v3_dot(e->n0, q) < 0.0f) != (v3_dot(e->n1, q) < 0.0f); /* as mesh_edge_normal */
        if (!sil) continue;
        float w = parallel ? v3_length(v3_cross(v3_sub(pb, pa), dir))
                           : safe_acosf(v3_dot(v3_normalize(q), v3_normalize(v3_sub(pb, c))));
        if (!(w > 0.0f)) continue;
        out[n].bshape = bi;
        out[n].item = k;
        weight[n++] = w;
    }
    return n;
}

uint32_t mesh_silhouettes(const shape *sh, const bshape *b, uint32_t bi, vec3 c, sil_item *out, float *angle)
{
    return silhouettes_seen(sh, b, bi, c, v3s(0.0f), false, out, angle);
}

uint32_t mesh_silhouettes_parallel(const shape *sh, const bshape *b, uint32_t bi, vec3 dir, sil_item *out,
                                   float *len)
{
    return silhouettes_seen(sh, b, bi, v3s(0.0f), dir, true, out, len);
}

/* Barycentrics (of the 2nd and 3rd corner) of a point x in the plane of
 * face f, by least squares. */
static vec2 face_bary(const shape *sh, uint32_t f, vec3 x)
{
    const uint32_t *ix = sh->faces + 3 * (size_t)f;
    vec3 p0 = mesh_vertex(sh, ix[0]), e1 = v3_sub(mesh_vertex(sh, ix[1]), p0), e2 = v3_sub(mesh_vertex(sh, ix[2]), p0);
    vec3 q = v3_sub(x, p0);
    float d11 = v3_dot(e1, e1), d12 = v3_dot(e1, e2), d22 = v3_dot(e2, e2), q1 = v3_dot(q, e1), q2 = v3_dot(q, e2);
    float det = d11 * d22 - d12 * d12;
    if (!(fabsf(det) > 0.0f)) return v2(0.0f, 0.0f);
    return v2((d22 * q1 - d12 * q2) / det, (d11 * q2 - d12 * q1) / det);
}

/* Candidate edges that some point y of the disk (centre c, unit normal
 * axis, radius a) sees with one face toward it and one away, or open. Over
 * the disk, n . (p_a - y) ranges over n . (p_a - c) +- a |n - (n.axis) axis|:
 * an edge is left out only when both faces keep one and the same side for
 * every y (mesh_edge_normal's sides: n . (p_a - y) < 0 toward y, >= 0
 * away). Each is weighted by the angle it subtends at c (or, seen
 * end-on from c, by a tenth of its angle from the disk's rim). */
uint32_t mesh_silhouettes_disk(const shape *sh, const bshape *b, uint32_t bi, vec3 c, vec3 axis, float a,
                               sil_item *out, float *weight)
{
    uint32_t n = 0;
    for (uint32_t k = 0; k < b->as.mesh.edge_count; ++k) {
        const bedge *e = &b->as.mesh.edges[k];
        vec3 pa = mesh_vertex(sh, e->a), pb = mesh_vertex(sh, e->b);
        vec3 q = v3_sub(pa, c);
        if (e->f1 != NO_FACE) {
            float s0 = v3_dot(e->n0, q), s1 = v3_dot(e->n1, q);
            float r0 = a * v3_length(v3_fma(e->n0, axis, -v3_dot(e->n0, axis)));
            float r1 = a * v3_length(v3_fma(e->n1, axis, -v3_dot(e->n1, axis)));
            bool away = s0 - r0 >= 0.0f && s1 - r1 >= 0.0f, toward = s0 + r0 < 0.0f && s1 + r1 < 0.0f;
            if (away || toward) continue;
        }
        float w = safe_acosf(v3_dot(v3_normalize(q), v3_normalize(v3_sub(pb, c))));
        if (!(w > 0.0f)) {
            vec3 side = frame_from_normal(axis).s;
            vec3 rim = v3_fma(c, side, a);
            w = 0.1f * safe_acosf(v3_dot(v3_normalize(v3_sub(pa, rim)), v3_normalize(v3_sub(pb, rim))));
        }
        if (!(w > 0.0f)) continue;
        out[n].bshape = bi;
        out[n].item = k;
        weight[n++] = w;
    }
    return n;
}

/* The point at u along edge `item`, seen along d = normalize(x_b - c), or
 * along dir when parallel. */
static bool silhouette_point_seen(const shape *sh, const bshape *b, uint32_t item, vec3 c, vec3 dir, bool parallel,
                                  float u, bsample *out, vec3 *t, float *len)
{
    const bedge *e = &b->as.mesh.edges[item];
    edge_geom g = edge_point(sh, e, item, u, out);
    mesh_bpoint *mp = &out->as.mesh;
    *t = g.t;
    *len = e->length;
    out->d = parallel ? dir : v3_normalize(v3_sub(out->xb, c));
    if (!mesh_edge_normal(sh, e, &g, out->d, &out->nb, &out->geom, &mp->face)) return false;
    mp->bary = face_bary(sh, mp->face, out->xb);
    return true;
}

bool mesh_silhouette_point(const shape *sh, const bshape *b, uint32_t item, vec3 c, float u, bsample *out, vec3 *t,
                           float *len)
{
    return silhouette_point_seen(sh, b, item, c, v3s(0.0f), false, u, out, t, len);
}

bool mesh_silhouette_point_parallel(const shape *sh, const bshape *b, uint32_t item, vec3 dir, float u, bsample *out,
                                    vec3 *t, float *len)
{
    return silhouette_point_seen(sh, b, item, v3s(0.0f), dir, true, u, out, t, len);
}

/* The edge's sensor-side face at x_b (exactly on the edge). */
void mesh_silhouette_hit(const shape *sh, const bsample *smp, surface_hit *h)
{
    shape_fill_hit(sh, smp->shape, v3_sub(smp->xb, smp->d), smp->d, 1.0f, smp->as.mesh.face, smp->as.mesh.bary, h);
    h->p = smp->xb;
}

bool mesh_is_own_prim(const bshape *b, const bsample *smp, uint32_t prim)
{
    const bedge *e = &b->as.mesh.edges[smp->as.mesh.edge];
    return prim == e->f0 || prim == e->f1;
}

/* x_b = (1 - s) p_a + s p_b moves with the edge's two ends. */
vec3 mesh_xb_velocity(const shape *sh, const bshape *b, const bsample *smp, const shape_tangent *st)
{
    (void)sh;
    if (!st->positions) return v3s(0.0f);
    const bedge *e = &b->as.mesh.edges[smp->as.mesh.edge];
    const float *pd = st->positions;
    float s = smp->as.mesh.s;
    vec3 va = v3(pd[3 * e->a], pd[3 * e->a + 1], pd[3 * e->a + 2]);
    vec3 vb = v3(pd[3 * e->b], pd[3 * e->b + 1], pd[3 * e->b + 2]);
    return v3_add(v3_scale(va, 1.0f - s), v3_scale(vb, s));
}

void mesh_xb_adjoint(const shape *sh, const bshape *b, const bsample *smp, vec3 g, const shape_grad *sg)
{
    (void)sh;
    if (!sg->positions) return;
    const bedge *e = &b->as.mesh.edges[smp->as.mesh.edge];
    float s = smp->as.mesh.s;
    for (int k = 0; k < 3; ++k) {
        sg->positions[3 * e->a + (uint32_t)k] += (1.0f - s) * v3_get(g, k);
        sg->positions[3 * e->b + (uint32_t)k] += s * v3_get(g, k);
    }
}

/* A mesh shaded with face normals has a discontinuity of shading at every
 * crease between two visible faces, which no silhouette covers. */
uint32_t mesh_boundary_gaps(const shape *sh) { return sh->face_normals ? PN_GAP_FLAT_CREASES : 0u; }
