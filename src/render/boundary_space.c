/* The boundary sample space of DESIGN.md section 3.1: candidate silhouette
 * edges of meshes (welded topology) with length-proportional edge choice and
 * either uniform-sphere or silhouette-lune directions, and the interior term
 * of spheres (uniform surface point, uniform tangent angle). Every map has
 * its exact inverse, for guiding. */
#include "render/boundary_space.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "math/warp.h"
#include "shapes/topology.h"

#define NO_FACE UINT32_MAX
#define ONE_MINUS_EPS 0x1.fffffep-1f
/* Faces are coplanar (no silhouette) when the far corner of one lies within
 * this relative distance of the other's plane: rounding of float positions,
 * not a small dihedral angle. A slightly folded quad's diagonal (tube and
 * torus meshes: dihedral angles of 1e-3) is a silhouette wherever the
 * viewer is near edge-on, which is where outlines are. */
#define COPLANAR_REL 1e-6f
/* Below this |t x d| (or |nb . e|) the boundary normal is not defined. */
#define DEGENERATE_SIN 1e-6f

/* u in [0, 1) whatever comes in (NaN included). */
static float clamp_u(float u)
{
    if (!(u > 0.0f)) return 0.0f;
    return u >= 1.0f ? ONE_MINUS_EPS : u;
}

static vec3 vpos(const shape *sh, uint32_t v)
{
    const float *p = sh->positions + 3 * (size_t)v;
    return v3(p[0], p[1], p[2]);
}

static uint32_t corner(const shape *sh, uint32_t f, uint32_t slot) { return sh->faces[3 * (size_t)f + slot]; }

/* Unit normal following the winding, cross(p1 - p0, p2 - p0); zero if degenerate. */
static vec3 face_normal(const shape *sh, uint32_t f)
{
    vec3 p0 = vpos(sh, corner(sh, f, 0)), p1 = vpos(sh, corner(sh, f, 1)), p2 = vpos(sh, corner(sh, f, 2));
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
    g.pa = vpos(sh, e->a);
    g.pb = vpos(sh, e->b);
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
    vec3 q = v3_sub(vpos(sh, opp), g->pa);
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
    edge_key *keys = malloc(sizeof *keys * (n ? n : 1u));
    bedge *tmp = malloc(sizeof *tmp * (n ? n : 1u));
    if (!keys || !tmp) {
        free(keys);
        free(tmp);
        return false;
    }
    vec3 lo = v3s(INFINITY), hi = v3s(-INFINITY);
    for (uint32_t i = 0; i < n; ++i) {
        vec3 m = v3_scale(v3_add(vpos(sh, edges[i].a), vpos(sh, edges[i].b)), 0.5f);
        lo = v3_min(lo, m);
        hi = v3_max(hi, m);
    }
    vec3 ext = v3_sub(hi, lo);
    for (uint32_t i = 0; i < n; ++i) {
        vec3 m = v3_scale(v3_add(vpos(sh, edges[i].a), vpos(sh, edges[i].b)), 0.5f);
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
    free(keys);
    free(tmp);
    return true;
}

/* Candidate edges of one mesh. Leaves bsh->edge_count = 0 when it has none. */
static pn_status build_mesh(bshape *bsh, const shape *sh, errbuf *err)
{
    mesh_topology topo;
    pn_status st = mesh_topology_build(sh->positions, sh->vertex_count, sh->faces, sh->face_count, &topo, err);
    if (st != PN_OK) return st;
    if (topo.edge_count == 0) {
        mesh_topology_free(&topo);
        return PN_OK;
    }
    /* A closed orientable surface: its concave edges can never be silhouettes
     * (the occluder itself hides them from every side). */
    bool closed = topo.boundary_edges == 0 && topo.nonmanifold_edges == 0;
    bedge *edges = malloc(topo.edge_count * sizeof *edges);
    float *lengths = malloc(topo.edge_count * sizeof *lengths);
    if (!edges || !lengths) {
        free(edges);
        free(lengths);
        mesh_topology_free(&topo);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "boundary space: out of memory");
    }
    uint32_t n = 0;
    double total = 0.0;
    for (uint32_t i = 0; i < topo.edge_count; ++i) {
        const mesh_edge *te = &topo.edges[i];
        bedge e;
        memset(&e, 0, sizeof e);
        e.f0 = te->f0;
        if (!find_slots(sh, topo.weld, e.f0, te->v0, te->v1, e.corner0)) continue;
        e.a = corner(sh, e.f0, e.corner0[0]);
        e.b = corner(sh, e.f0, e.corner0[1]);
        edge_geom g = edge_geometry(sh, &e);
        if (!(g.len > 0.0f) || !isfinite(g.len)) continue;
        e.length = g.len;
        e.n0 = face_normal(sh, e.f0);
        if (v3_is_zero(e.n0)) continue;
        switch (te->kind) {
        case EDGE_BOUNDARY:
            e.f1 = NO_FACE;
            e.n1 = v3s(0.0f);
            e.lune = 4.0f * PN_PI;
            break;
        case EDGE_INTERIOR:
        case EDGE_NONMANIFOLD: {
            /* non-manifold edges: judged between their first two faces */
            e.f1 = te->f1;
            if (!find_slots(sh, topo.weld, e.f1, te->v0, te->v1, e.corner1)) continue;
            e.n1 = face_normal(sh, e.f1);
            if (v3_is_zero(e.n1)) continue;
            float c = v3_dot(e.n0, e.n1);
            /* the height of f1's third corner over f0's plane */
            vec3 q = v3_sub(vpos(sh, corner(sh, e.f1, (uint32_t)(3 - e.corner1[0] - e.corner1[1]))), g.pa);
            float h = v3_dot(q, e.n0);
            bool flat = fabsf(h) <= COPLANAR_REL * v3_length(q);
            if (flat && c > 0.0f) continue;
            if (closed) {
                /* convex iff f1's third corner lies below f0's plane; a
                 * zero-thickness fold (normals opposite, corner in the
                 * plane) is a knife edge and convex too */
                bool knife = flat && c < 0.0f;
                if (!(h < 0.0f) && !knife) continue;
            }
            vec3 e1, e2;
            lune_frame(e.n0, e.n1, g.t, &e1, &e2);
            /* e2 leans toward n1, so the sine is >= 0 up to rounding (which
             * must not turn a knife edge's alpha = pi into -pi) */
            float alpha = atan2f(fabsf(v3_dot(e.n1, e2)), v3_dot(e.n1, e1));
            if (!(alpha > 0.0f)) continue;
            e.lune = 4.0f * alpha;
            break;
        }
        }
        edges[n] = e;
        lengths[n] = e.length;
        total += (double)e.length;
        ++n;
    }
    mesh_topology_free(&topo);
    if (n == 0 || !(total > 0.0)) {
        free(edges);
        free(lengths);
        return PN_OK;
    }
    if (!sort_edges_spatially(edges, n, sh)) {
        free(edges);
        free(lengths);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "boundary space: out of memory");
    }
    for (uint32_t i = 0; i < n; ++i) lengths[i] = edges[i].length;
    bool ok = distrib1d_init(&bsh->edge_distrib, lengths, n);
    free(lengths);
    if (!ok) {
        free(edges);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "boundary space: out of memory");
    }
    bedge *shrunk = realloc(edges, n * sizeof *edges);
    bsh->edges = shrunk ? shrunk : edges;
    bsh->edge_count = n;
    bsh->total_length = (float)total;
    return PN_OK;
}

void boundary_space_free(boundary_space *bs)
{
    for (uint32_t i = 0; i < bs->count; ++i) {
        free(bs->shapes[i].edges);
        distrib1d_free(&bs->shapes[i].edge_distrib);
    }
    free(bs->shapes);
    free(bs->cdf);
    memset(bs, 0, sizeof *bs);
}

pn_status boundary_space_build(boundary_space *bs, const scene *s, errbuf *err)
{
    memset(bs, 0, sizeof *bs);
    bs->shapes = calloc(s->shape_count ? s->shape_count : 1u, sizeof *bs->shapes);
    if (!bs->shapes) return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "boundary space: out of memory");
    double *w = malloc((s->shape_count ? s->shape_count : 1u) * sizeof *w);
    if (!w) {
        boundary_space_free(bs);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "boundary space: out of memory");
    }
    double sum = 0.0;
    for (uint32_t i = 0; i < s->shape_count; ++i) {
        const shape *sh = &s->shapes[i];
        bshape *bsh = &bs->shapes[bs->count];
        memset(bsh, 0, sizeof *bsh);
        bsh->shape = (int32_t)i;
        bsh->kind = sh->kind;
        double wi = 0.0;
        switch (sh->kind) {
        case SHAPE_MESH: {
            pn_status st = build_mesh(bsh, sh, err);
            if (st != PN_OK) {
                free(w);
                boundary_space_free(bs);
                return st;
            }
            wi = (double)bsh->total_length;
            break;
        }
        case SHAPE_SPHERE:
            /* 2 pi r, the length of any of its contours: a sphere draws as
             * many samples as a silhouette edge of that length would */
            if (sh->radius > 0.0f && isfinite(sh->radius) && v3_is_finite(sh->center))
                wi = 2.0 * (double)PN_PI * (double)sh->radius;
            break;
        case SHAPE_KIND_COUNT: break;
        }
        if (!(wi > 0.0) || !isfinite(wi)) continue;
        w[bs->count] = wi;
        sum += wi;
        ++bs->count;
    }
    bs->cdf = malloc(((size_t)bs->count + 1) * sizeof *bs->cdf);
    if (!bs->cdf) {
        free(w);
        boundary_space_free(bs);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "boundary space: out of memory");
    }
    double acc = 0.0;
    bs->cdf[0] = 0.0f;
    for (uint32_t k = 0; k < bs->count; ++k) {
        bs->shapes[k].weight = (float)(w[k] / sum);
        acc += w[k];
        bs->cdf[k + 1] = (float)(acc / sum);
    }
    if (bs->count) bs->cdf[bs->count] = 1.0f;
    free(w);
    return PN_OK;
}

/* ---- the maps ------------------------------------------------------------- */

/* The shape along u, and u rescaled inside its slab. */
static uint32_t pick_shape(const boundary_space *bs, float u, float *rem)
{
    uint32_t lo = 0, hi = bs->count;
    while (lo + 1 < hi) {
        uint32_t mid = (lo + hi) / 2;
        if (bs->cdf[mid] <= u) lo = mid; else hi = mid;
    }
    float width = bs->cdf[lo + 1] - bs->cdf[lo];
    *rem = clamp_u(width > 0.0f ? (u - bs->cdf[lo]) / width : 0.5f);
    return lo;
}

/* x in [lo, hi) of a slab from the rescaled r in [0, 1): lo + r (hi - lo),
 * kept below hi so that the forward map picks the same slab. */
static float unscale(float lo, float hi, float r)
{
    float x = lo + r * (hi - lo);
    float top = nextafterf(hi, lo);
    if (x > top) x = top;
    return x < lo ? lo : x;
}

static void set_invalid(bsample *out)
{
    out->valid = false;
    out->pdf = 0.0f;
    out->nb = v3s(0.0f);
}

/* The rest of an edge sample once the edge, s and d are known: validity,
 * boundary normal, shading face, geom and pdf (pdf_dir in the direction
 * measure of the mode). */
static void edge_finish(const shape *sh, const bshape *bsh, const bedge *e, vec3 d, float pdf_dir, bsample *out)
{
    edge_geom g = edge_geometry(sh, e);
    bool open = e->f1 == NO_FACE;
    out->xb = v3_lerp(g.pa, g.pb, out->s);
    out->d = d;
    out->face = e->f0;
    float b[3] = {0.0f, 0.0f, 0.0f};
    b[e->corner0[0]] = 1.0f - out->s;
    b[e->corner0[1]] = out->s;
    out->bary = v2(b[1], b[2]);
    vec3 m = v3_cross(d, g.t);
    float sinphi = v3_length(m);
    out->geom = sinphi;
    if (!(sinphi > DEGENERATE_SIN) || !(g.len > 0.0f)) {
        set_invalid(out);
        return;
    }
    float c0 = v3_dot(d, e->n0), c1 = v3_dot(d, e->n1);
    /* silhouette: one face toward the sensor, one away (3, validity) */
    if (!open && !(c0 * c1 < 0.0f)) {
        set_invalid(out);
        return;
    }
    vec3 nb = v3_scale(m, 1.0f / sinphi);
    /* both faces lie on the occluder side of the plane (t, d); the face
     * seen more nearly edge-on says least, so judge by the other one */
    float k0 = v3_dot(nb, into_face(sh, e->f0, e->corner0, &g));
    float k = k0;
    if (!open) {
        float k1 = v3_dot(nb, into_face(sh, e->f1, e->corner1, &g));
        if (fabsf(k1) > fabsf(k0)) k = k1;
    }
    if (!(fabsf(k) > DEGENERATE_SIN)) {
        set_invalid(out);
        return;
    }
    out->nb = k > 0.0f ? v3_neg(nb) : nb;
    if (!open && !(c0 < 0.0f)) {
        out->face = e->f1;
        b[0] = b[1] = b[2] = 0.0f;
        b[e->corner1[0]] = 1.0f - out->s;
        b[e->corner1[1]] = out->s;
        out->bary = v2(b[1], b[2]);
    }
    /* p = weight (len / total) (1 / len) pdf_dir */
    out->pdf = bsh->weight * pdf_dir / bsh->total_length;
    out->valid = out->pdf > 0.0f && isfinite(out->pdf);
    if (!out->valid) set_invalid(out);
}

static bool lune_mode(const bedge *e, bdir_mode mode) { return mode == BDIR_LUNE && e->f1 != NO_FACE; }

static void sphere_sample(const shape *sh, const bshape *bsh, float u0, float u1, float u2, bsample *out)
{
    float r = sh->radius;
    vec3 n = square_to_uniform_sphere(v2(u1, u2));
    frame f = frame_from_normal(n);
    float psi = 2.0f * PN_PI * u0;
    out->xb = v3_fma(sh->center, n, r);
    out->d = v3_normalize(v3_add(v3_scale(f.s, cosf(psi)), v3_scale(f.t, sinf(psi))));
    out->nb = n;
    out->geom = 1.0f / r;
    /* p = weight / (4 pi r^2) / (2 pi) */
    out->pdf = bsh->weight / (4.0f * PN_PI * r * r) * PN_INV_2PI;
    out->valid = out->pdf > 0.0f && isfinite(out->pdf);
    if (!out->valid) set_invalid(out);
}

void boundary_sample_eval(const boundary_space *bs, const scene *s, float u0, float u1, float u2, bdir_mode mode,
                          bsample *out)
{
    memset(out, 0, sizeof *out);
    out->shape = PN_NONE;
    if (bs->count == 0) return;
    u0 = clamp_u(u0);
    u1 = clamp_u(u1);
    u2 = clamp_u(u2);
    float us;
    uint32_t k = pick_shape(bs, u0, &us);
    const bshape *bsh = &bs->shapes[k];
    const shape *sh = &s->shapes[bsh->shape];
    out->shape = bsh->shape;
    out->bshape = k;
    switch (bsh->kind) {
    case SHAPE_MESH: {
        float sr;
        uint32_t ei = distrib1d_sample(&bsh->edge_distrib, us, &sr);
        const bedge *e = &bsh->edges[ei];
        out->edge = ei;
        out->s = sr;
        vec3 d;
        float pdf_dir;
        if (lune_mode(e, mode)) {
            edge_geom g = edge_geometry(sh, e);
            vec3 e1, e2;
            lune_frame(e->n0, e->n1, g.t, &e1, &e2);
            float alpha = 0.25f * e->lune;
            /* u1: lune (1/2 each), then the azimuth uniformly inside it */
            int lune = u1 < 0.5f ? 0 : 1;
            float v = lune ? 2.0f * u1 - 1.0f : 2.0f * u1;
            float phi = (lune ? 0.5f * PN_PI : -0.5f * PN_PI) + alpha * v;
            /* u2: cos(theta) about t uniform, i.e. uniform area on the lunes */
            float z = 1.0f - 2.0f * u2;
            float rr = safe_sqrtf(1.0f - z * z);
            d = v3_add(v3_add(v3_scale(e1, rr * cosf(phi)), v3_scale(e2, rr * sinf(phi))), v3_scale(g.t, z));
            d = v3_normalize(d);
            pdf_dir = 1.0f / e->lune;
        } else {
            d = square_to_uniform_sphere(v2(u1, u2));
            pdf_dir = PN_INV_4PI;
        }
        edge_finish(sh, bsh, e, d, pdf_dir, out);
        break;
    }
    case SHAPE_SPHERE: sphere_sample(sh, bsh, us, u1, u2, out); break;
    case SHAPE_KIND_COUNT: set_invalid(out); break;
    }
}

/* The boundary shape of smp: its bshape index when that matches its scene
 * shape, else the first bshape of that scene shape. */
static bool find_bshape(const boundary_space *bs, const bsample *smp, uint32_t *k)
{
    if (smp->bshape < bs->count && bs->shapes[smp->bshape].shape == smp->shape) {
        *k = smp->bshape;
        return true;
    }
    for (uint32_t i = 0; i < bs->count; ++i)
        if (bs->shapes[i].shape == smp->shape) {
            *k = i;
            return true;
        }
    return false;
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

bool boundary_sample_invert(const boundary_space *bs, const scene *s, const bsample *smp, bdir_mode mode, float u[3])
{
    uint32_t k;
    if (!find_bshape(bs, smp, &k)) return false;
    const bshape *bsh = &bs->shapes[k];
    const shape *sh = &s->shapes[bsh->shape];
    vec3 d = v3_normalize(smp->d);
    if (v3_is_zero(d) || !v3_is_finite(d) || !v3_is_finite(smp->xb)) return false;
    float us = 0.0f;
    switch (bsh->kind) {
    case SHAPE_MESH: {
        if (smp->edge >= bsh->edge_count) return false;
        const bedge *e = &bsh->edges[smp->edge];
        edge_geom g = edge_geometry(sh, e);
        if (!(g.len > 0.0f)) return false;
        /* s from the position: its projection onto the edge */
        float sp = clamp_u(v3_dot(v3_sub(smp->xb, g.pa), g.t) / g.len);
        const distrib1d *ed = &bsh->edge_distrib;
        us = unscale(ed->cdf[smp->edge], ed->cdf[smp->edge + 1], sp);
        if (lune_mode(e, mode)) {
            vec3 e1, e2;
            lune_frame(e->n0, e->n1, g.t, &e1, &e2);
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
            float v = clamp_u(a / alpha);
            u[1] = clamp_u(lune ? 0.5f + 0.5f * v : 0.5f * v);
            u[2] = clamp_u((1.0f - clampf(v3_dot(d, g.t), -1.0f, 1.0f)) * 0.5f);
        } else {
            vec2 q = uniform_sphere_to_square(d);
            u[1] = clamp_u(q.x);
            u[2] = clamp_u(q.y);
        }
        break;
    }
    case SHAPE_SPHERE: {
        vec3 n = v3_normalize(v3_sub(smp->xb, sh->center));
        if (v3_is_zero(n)) return false;
        vec2 q = uniform_sphere_to_square(n);
        frame f = frame_from_normal(n);
        float x = v3_dot(d, f.s), y = v3_dot(d, f.t);
        if (x == 0.0f && y == 0.0f) return false;
        float psi = atan2f(y, x) * PN_INV_2PI;
        if (psi < 0.0f) psi += 1.0f;
        us = clamp_u(psi);
        u[1] = clamp_u(q.x);
        u[2] = clamp_u(q.y);
        break;
    }
    case SHAPE_KIND_COUNT: return false;
    }
    u[0] = clamp_u(unscale(bs->cdf[k], bs->cdf[k + 1], us));
    return true;
}

float boundary_sample_pdf(const boundary_space *bs, const scene *s, const bsample *smp, bdir_mode mode)
{
    uint32_t k;
    if (!find_bshape(bs, smp, &k)) return 0.0f;
    const bshape *bsh = &bs->shapes[k];
    const shape *sh = &s->shapes[bsh->shape];
    vec3 d = v3_normalize(smp->d);
    if (v3_is_zero(d) || !v3_is_finite(d)) return 0.0f;
    switch (bsh->kind) {
    case SHAPE_MESH: {
        if (smp->edge >= bsh->edge_count) return 0.0f;
        const bedge *e = &bsh->edges[smp->edge];
        bsample tmp = *smp;
        tmp.s = clampf(smp->s, 0.0f, 1.0f);
        edge_finish(sh, bsh, e, d, lune_mode(e, mode) ? 1.0f / e->lune : PN_INV_4PI, &tmp);
        return tmp.pdf;
    }
    case SHAPE_SPHERE: {
        float r = sh->radius;
        float p = bsh->weight / (4.0f * PN_PI * r * r) * PN_INV_2PI;
        return p > 0.0f && isfinite(p) ? p : 0.0f;
    }
    case SHAPE_KIND_COUNT: return 0.0f;
    }
    return 0.0f;
}
