/* Triangle meshes: area distribution, uniform area sampling, and hit
 * construction from barycentrics (position from the vertices, not o + t d, so
 * that hit points lie on the triangle to float precision). */
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "math/warp.h"
#include "shapes/kinds.h"

static vec3 vtx(const float *a, uint32_t i) { return v3(a[3 * i], a[3 * i + 1], a[3 * i + 2]); }

bool mesh_commit(shape *sh)
{
    distrib1d_free(&sh->area_distrib);
    mem_free(sh->face_normals_cache);
    sh->face_normals_cache = NULL;
    sh->area = 0.0f;
    sh->has_derived = true;
    if (sh->face_count == 0) return true;
    float *areas = mem_malloc(sizeof(float) * sh->face_count);
    sh->face_normals_cache = mem_malloc(sizeof(float) * 3u * sh->face_count);
    if (!areas || !sh->face_normals_cache) {
        mem_free(areas);
        mem_free(sh->face_normals_cache);
        sh->face_normals_cache = NULL;
        return false;
    }
    double total = 0.0;
    for (uint32_t f = 0; f < sh->face_count; ++f) {
        const uint32_t *ix = sh->faces + 3 * f;
        vec3 p0 = vtx(sh->positions, ix[0]), p1 = vtx(sh->positions, ix[1]), p2 = vtx(sh->positions, ix[2]);
        vec3 c = v3_cross(v3_sub(p1, p0), v3_sub(p2, p0));
        float l = v3_length(c);
        areas[f] = 0.5f * l;
        total += (double)areas[f];
        vec3 n = l > 0.0f ? v3_scale(c, 1.0f / l) : v3s(0.0f);
        sh->face_normals_cache[3 * f] = n.x;
        sh->face_normals_cache[3 * f + 1] = n.y;
        sh->face_normals_cache[3 * f + 2] = n.z;
    }
    sh->area = (float)total;
    /* without positive finite area there is no distribution to build (area
     * sampling then fails); otherwise a failure is the allocation's */
    bool ok = distrib1d_init(&sh->area_distrib, areas, sh->face_count) || !(total > 0.0) || !isfinite(total);
    mem_free(areas);
    mem_free(sh->derived_normals);
    sh->derived_normals = NULL;
    if (!sh->normals && !sh->face_normals) ok = mesh_compute_vertex_normals(sh) && ok;
    return ok;
}

/* The per-vertex sums acc (3 * vertex_count) of angle-weighted face
 * normals that mesh_compute_vertex_normals normalises (and its derivatives
 * differentiate). */
static void derived_normal_sums(const shape *sh, double *acc)
{
    for (uint32_t f = 0; f < sh->face_count; ++f) {
        const uint32_t *ix = sh->faces + 3 * f;
        vec3 p[3] = {vtx(sh->positions, ix[0]), vtx(sh->positions, ix[1]), vtx(sh->positions, ix[2])};
        vec3 n = v3_normalize(v3_cross(v3_sub(p[1], p[0]), v3_sub(p[2], p[0])));
        if (v3_is_zero(n)) continue;
        for (int k = 0; k < 3; ++k) {
            vec3 e1 = v3_normalize(v3_sub(p[(k + 1) % 3], p[k])), e2 = v3_normalize(v3_sub(p[(k + 2) % 3], p[k]));
            double angle = (double)safe_acosf(v3_dot(e1, e2));
            double *a = acc + 3u * ix[k];
            a[0] += angle * (double)n.x;
            a[1] += angle * (double)n.y;
            a[2] += angle * (double)n.z;
        }
    }
}

/* Angle-weighted vertex normals (Thuermer and Wuethrich 1998), the rule
 * Mitsuba applies to meshes without stored normals. Computed on the mesh's
 * own (possibly split) vertices, as Mitsuba does, in double precision. */
bool mesh_compute_vertex_normals(shape *sh)
{
    double *acc = mem_calloc((size_t)sh->vertex_count * 3u, sizeof(double));
    sh->derived_normals = mem_malloc(sizeof(float) * 3u * sh->vertex_count);
    if (!acc || !sh->derived_normals) {
        mem_free(acc);
        mem_free(sh->derived_normals);
        sh->derived_normals = NULL;
        return false;
    }
    derived_normal_sums(sh, acc);
    for (uint32_t v = 0; v < sh->vertex_count; ++v) {
        double *a = acc + 3u * v;
        double l = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        for (int k = 0; k < 3; ++k) sh->derived_normals[3u * v + (uint32_t)k] = l > 0.0 ? (float)(a[k] / l) : 0.0f;
    }
    mem_free(acc);
    return true;
}

/* ---- derivatives of the derived normals ----------------------------------
 * Per face f with N = (p1 - p0) x (p2 - p0), unit n = N/|N|, and corner k
 * with edges a = p[k+1] - p[k], b = p[k+2] - p[k], cos c = a.b/(|a||b|),
 * angle = acos(c):
 *   acc_v = sum over corners at v of angle * n,   n_v = acc_v / |acc_v|.
 * Differentials:
 *   dn     = (dN - n (n.dN)) / |N|,  dN = da0 x e2' + e1' x de2'  (e1', e2' the
 *            face's edges from p0)
 *   dangle = -dc / sin(angle), and dc = da.(e_b - c e_a)/|a| + db.(e_a - c e_b)/|b|
 *            (e_a, e_b the unit edges), so
 *   dangle = ga.da + gb.db,  ga = -(e_b - c e_a)/(|a| sin),  gb = -(e_a - c e_b)/(|b| sin)
 *   dn_v   = (dacc_v - n_v (n_v.dacc_v)) / |acc_v|.
 * The adjoint runs the same steps transposed: the projections are symmetric,
 * and <N_bar, de1 x e2> = <de1, e2 x N_bar>, <N_bar, e1 x de2> = <de2, N_bar x e1>.
 * Faces the primal skips (zero normal) contribute nothing; a corner with
 * sin(angle) = 0 (only on a near-degenerate face) has zero angle derivative. */

/* One face's quantities shared by the tangent and the adjoint. */
typedef struct face_terms {
    vec3 e1, e2, n;         /* edges from p0, unit normal */
    float inv_len;          /* 1 / |N| */
    float angle[3];         /* corner angles */
    vec3 ga[3], gb[3];      /* gradients of corner k's angle w.r.t. a = p[k+1]-p[k], b = p[k+2]-p[k] */
} face_terms;

static bool face_terms_init(const shape *sh, uint32_t f, face_terms *ft)
{
    const uint32_t *ix = sh->faces + 3 * f;
    vec3 p[3] = {vtx(sh->positions, ix[0]), vtx(sh->positions, ix[1]), vtx(sh->positions, ix[2])};
    ft->e1 = v3_sub(p[1], p[0]);
    ft->e2 = v3_sub(p[2], p[0]);
    vec3 N = v3_cross(ft->e1, ft->e2);
    ft->n = v3_normalize(N);
    if (v3_is_zero(ft->n)) return false; /* the primal skips this face */
    ft->inv_len = 1.0f / v3_length(N);
    for (int k = 0; k < 3; ++k) {
        vec3 a = v3_sub(p[(k + 1) % 3], p[k]), b = v3_sub(p[(k + 2) % 3], p[k]);
        float la = v3_length(a), lb = v3_length(b);
        vec3 ea = v3_normalize(a), eb = v3_normalize(b);
        float c = v3_dot(ea, eb);
        ft->angle[k] = safe_acosf(c);
        float s = v3_length(v3_cross(ea, eb));
        if (la > 0.0f && lb > 0.0f && s > 0.0f) {
            ft->ga[k] = v3_scale(v3_fma(eb, ea, -c), -1.0f / (la * s));
            ft->gb[k] = v3_scale(v3_fma(ea, eb, -c), -1.0f / (lb * s));
        } else {
            ft->ga[k] = ft->gb[k] = v3s(0.0f);
        }
    }
    return true;
}

/* (v - n (n.v)) * s: the derivative of normalisation, n unit, s = 1/|x|. */
static vec3 project_scaled(vec3 v, vec3 n, float s) { return v3_scale(v3_fma(v, n, -v3_dot(n, v)), s); }

bool mesh_derived_normals_tangent(const shape *sh, const float *pos_dot, float *n_dot)
{
    size_t n3 = (size_t)sh->vertex_count * 3u;
    double *acc = mem_calloc(n3 * 2u, sizeof(double));
    if (!acc) return false;
    double *accd = acc + n3;
    derived_normal_sums(sh, acc);
    if (pos_dot) {
        for (uint32_t f = 0; f < sh->face_count; ++f) {
            face_terms ft;
            if (!face_terms_init(sh, f, &ft)) continue;
            const uint32_t *ix = sh->faces + 3 * f;
            vec3 pd[3] = {vtx(pos_dot, ix[0]), vtx(pos_dot, ix[1]), vtx(pos_dot, ix[2])};
            vec3 Nd = v3_add(v3_cross(v3_sub(pd[1], pd[0]), ft.e2), v3_cross(ft.e1, v3_sub(pd[2], pd[0])));
            vec3 nd = project_scaled(Nd, ft.n, ft.inv_len);
            for (int k = 0; k < 3; ++k) {
                vec3 ad = v3_sub(pd[(k + 1) % 3], pd[k]), bd = v3_sub(pd[(k + 2) % 3], pd[k]);
                float angd = v3_dot(ft.ga[k], ad) + v3_dot(ft.gb[k], bd);
                vec3 c = v3_add(v3_scale(ft.n, angd), v3_scale(nd, ft.angle[k]));
                double *a = accd + 3u * ix[k];
                a[0] += (double)c.x;
                a[1] += (double)c.y;
                a[2] += (double)c.z;
            }
        }
    }
    for (uint32_t v = 0; v < sh->vertex_count; ++v) {
        const double *a = acc + 3u * v, *ad = accd + 3u * v;
        double l = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        for (int k = 0; k < 3; ++k) n_dot[3u * v + (uint32_t)k] = 0.0f;
        if (!(l > 0.0)) continue;
        double nv[3] = {a[0] / l, a[1] / l, a[2] / l};
        double dn = nv[0] * ad[0] + nv[1] * ad[1] + nv[2] * ad[2];
        for (int k = 0; k < 3; ++k) n_dot[3u * v + (uint32_t)k] = (float)((ad[k] - nv[k] * dn) / l);
    }
    mem_free(acc);
    return true;
}

bool d_mesh_derived_normals(const shape *sh, const float *n_bar, float *pos_bar)
{
    size_t n3 = (size_t)sh->vertex_count * 3u;
    double *acc = mem_calloc(n3, sizeof(double));
    if (!acc) return false;
    derived_normal_sums(sh, acc);
    /* acc becomes acc_bar = (n_bar - n_v (n_v.n_bar)) / |acc| in place */
    for (uint32_t v = 0; v < sh->vertex_count; ++v) {
        double *a = acc + 3u * v;
        const float *nb = n_bar + 3u * v;
        double l = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        if (!(l > 0.0)) {
            a[0] = a[1] = a[2] = 0.0;
            continue;
        }
        double nv[3] = {a[0] / l, a[1] / l, a[2] / l};
        double dn = nv[0] * (double)nb[0] + nv[1] * (double)nb[1] + nv[2] * (double)nb[2];
        for (int k = 0; k < 3; ++k) a[k] = ((double)nb[k] - nv[k] * dn) / l;
    }
    for (uint32_t f = 0; f < sh->face_count; ++f) {
        face_terms ft;
        if (!face_terms_init(sh, f, &ft)) continue;
        const uint32_t *ix = sh->faces + 3 * f;
        vec3 pb[3] = {v3s(0.0f), v3s(0.0f), v3s(0.0f)};
        vec3 nf_bar = v3s(0.0f);
        for (int k = 0; k < 3; ++k) {
            const double *a = acc + 3u * ix[k];
            vec3 ab = v3((float)a[0], (float)a[1], (float)a[2]);
            nf_bar = v3_fma(nf_bar, ab, ft.angle[k]);
            float ang_bar = v3_dot(ab, ft.n);
            vec3 a_bar = v3_scale(ft.ga[k], ang_bar), b_bar = v3_scale(ft.gb[k], ang_bar);
            pb[(k + 1) % 3] = v3_add(pb[(k + 1) % 3], a_bar);
            pb[(k + 2) % 3] = v3_add(pb[(k + 2) % 3], b_bar);
            pb[k] = v3_sub(pb[k], v3_add(a_bar, b_bar));
        }
        vec3 N_bar = project_scaled(nf_bar, ft.n, ft.inv_len);
        vec3 e1_bar = v3_cross(ft.e2, N_bar), e2_bar = v3_cross(N_bar, ft.e1);
        pb[1] = v3_add(pb[1], e1_bar);
        pb[2] = v3_add(pb[2], e2_bar);
        pb[0] = v3_sub(pb[0], v3_add(e1_bar, e2_bar));
        for (int k = 0; k < 3; ++k) {
            float *o = pos_bar + 3u * ix[k];
            o[0] += pb[k].x;
            o[1] += pb[k].y;
            o[2] += pb[k].z;
        }
    }
    mem_free(acc);
    return true;
}

/* Geometric normal of face f, with the mesh's orientation (counter-clockwise
 * front) and flip_normals applied; the unflipped normal is cached at commit. */
static vec3 face_normal(const shape *sh, uint32_t f)
{
    if (sh->face_normals_cache) {
        vec3 c = vtx(sh->face_normals_cache, f);
        return sh->flip_normals ? v3_neg(c) : c;
    }
    const uint32_t *ix = sh->faces + 3 * f;
    vec3 p0 = vtx(sh->positions, ix[0]), p1 = vtx(sh->positions, ix[1]), p2 = vtx(sh->positions, ix[2]);
    vec3 n = v3_normalize(v3_cross(v3_sub(p1, p0), v3_sub(p2, p0)));
    return sh->flip_normals ? v3_neg(n) : n;
}

/* Interpolated attributes at barycentrics (b1, b2) of face f. */
static void interpolate(const shape *sh, uint32_t f, vec2 b, vec3 *p, vec3 *ng, vec3 *ns, vec2 *uv)
{
    const uint32_t *ix = sh->faces + 3 * f;
    float b0 = 1.0f - b.x - b.y;
    vec3 p0 = vtx(sh->positions, ix[0]), p1 = vtx(sh->positions, ix[1]), p2 = vtx(sh->positions, ix[2]);
    *p = v3_add(v3_add(v3_scale(p0, b0), v3_scale(p1, b.x)), v3_scale(p2, b.y));
    *ng = face_normal(sh, f);
    *ns = *ng;
    const float *vn = sh->face_normals ? NULL : (sh->normals ? sh->normals : sh->derived_normals);
    if (vn) {
        vec3 n = v3_add(v3_add(v3_scale(vtx(vn, ix[0]), b0), v3_scale(vtx(vn, ix[1]), b.x)), v3_scale(vtx(vn, ix[2]), b.y));
        n = v3_normalize(n);
        if (sh->flip_normals) n = v3_neg(n);
        if (!v3_is_zero(n)) *ns = n;
    }
    if (sh->texcoords) {
        const float *t = sh->texcoords;
        uv->x = b0 * t[2 * ix[0]] + b.x * t[2 * ix[1]] + b.y * t[2 * ix[2]];
        uv->y = b0 * t[2 * ix[0] + 1] + b.x * t[2 * ix[1] + 1] + b.y * t[2 * ix[2] + 1];
    } else {
        /* Mitsuba's default: the barycentrics themselves */
        *uv = b;
    }
}

bool mesh_sample_area(const shape *sh, vec2 u, shape_sample *out)
{
    if (!(sh->area > 0.0f) || !sh->area_distrib.cdf) return false;
    float ux;
    uint32_t f = distrib1d_sample(&sh->area_distrib, u.x, &ux);
    vec2 b = square_to_uniform_triangle(v2(ux, u.y));
    vec3 ns;
    interpolate(sh, f, b, &out->p, &out->n, &ns, &out->uv);
    out->pdf_area = 1.0f / sh->area;
    out->prim = f;
    out->bary = b;
    return true;
}

void mesh_fill_hit(const shape *sh, vec3 o, vec3 d, float t, uint32_t prim, vec2 bary, surface_hit *h)
{
    (void)o;
    (void)d;
    (void)t;
    interpolate(sh, prim, bary, &h->p, &h->ng, &h->ns, &h->uv);
}

/* ---- derivatives of a hit ------------------------------------------------
 * The hit solves o + t d = b0 p0 + b1 p1 + b2 p2 (b0 = 1 - b1 - b2).
 * Linearised, with e1 = p1 - p0, e2 = p2 - p0, N = e1 x e2, D = d.N and the
 * material-point velocity pm = b0 p0' + b1 p1' + b2 p2':
 *   -t' d + b1' e1 + b2' e2 = r,   r = o' + t d' - pm
 * and by Cramer's rule (dotting with N, d x e2, d x e1):
 *   t' = -(r.N)/D,  b1' = -(r.(d x e2))/D,  b2' = (r.(d x e1))/D.
 * Then p' = pm + b1' e1 + b2' e2 (equal to o' + t' d + t d'),
 *   ng' = s (N' - n (n.N'))/|N|, N' = e1' x e2 + e1 x e2', n = N/|N|,
 *   ns' = s (m' - u (u.m'))/|m|, m = sum b_i n_i, m' = sum b_i' n_i + b_i n_i', u = m/|m|,
 *   uv' = sum b_i' uv_i + b_i uv_i'   (or (b1', b2') without texcoords),
 * with s = -1 under flip_normals. A ray in the triangle's plane (D = 0) or a
 * zero-area triangle has no defined hit motion: every tangent is zero. */

/* The triangle of a hit and the quantities its tangent and adjoint share. */
typedef struct tri_terms {
    const uint32_t *ix;
    vec3 e1, e2, n;          /* edges from p0, unit normal (unflipped) */
    float inv_len, inv_D;    /* 1/|N|, 1/(d.N) */
    float b[3];              /* barycentrics */
    float s;                 /* -1 under flip_normals */
    const float *vn;         /* vertex normals in use, or NULL */
    vec3 u;                  /* unit interpolated vertex normal (unflipped) when vn */
    float inv_mlen;          /* 1/|m|, 0 when ns falls back to ng */
} tri_terms;

static bool tri_terms_init(const shape *sh, const surface_hit *h, vec3 d, tri_terms *tt)
{
    const uint32_t *ix = sh->faces + 3 * h->prim;
    tt->ix = ix;
    vec3 p0 = vtx(sh->positions, ix[0]), p1 = vtx(sh->positions, ix[1]), p2 = vtx(sh->positions, ix[2]);
    tt->e1 = v3_sub(p1, p0);
    tt->e2 = v3_sub(p2, p0);
    vec3 N = v3_cross(tt->e1, tt->e2);
    float len = v3_length(N), D = v3_dot(d, N);
    if (!(len > 0.0f) || D == 0.0f) return false;
    tt->inv_len = 1.0f / len;
    tt->inv_D = 1.0f / D;
    if (!isfinite(tt->inv_len) || !isfinite(tt->inv_D)) return false;
    tt->n = v3_scale(N, tt->inv_len);
    tt->b[0] = 1.0f - h->bary.x - h->bary.y;
    tt->b[1] = h->bary.x;
    tt->b[2] = h->bary.y;
    tt->s = sh->flip_normals ? -1.0f : 1.0f;
    tt->vn = sh->face_normals ? NULL : (sh->normals ? sh->normals : sh->derived_normals);
    tt->inv_mlen = 0.0f;
    if (tt->vn) {
        vec3 m = v3s(0.0f);
        for (int i = 0; i < 3; ++i) m = v3_fma(m, vtx(tt->vn, ix[i]), tt->b[i]);
        float ml = v3_length(m);
        if (ml > 0.0f) {
            tt->inv_mlen = 1.0f / ml;
            tt->u = v3_scale(m, tt->inv_mlen);
        }
    }
    return true;
}

void mesh_hit_tangent(const shape *sh, const surface_hit *h, vec3 o, vec3 d, vec3 o_dot, vec3 d_dot,
                      const shape_tangent *st, hit_tangent *out)
{
    (void)o;
    memset(out, 0, sizeof *out);
    tri_terms tt;
    if (!tri_terms_init(sh, h, d, &tt)) return;
    const uint32_t *ix = tt.ix;
    vec3 pd[3] = {v3s(0.0f), v3s(0.0f), v3s(0.0f)};
    if (st && st->positions)
        for (int i = 0; i < 3; ++i) pd[i] = vtx(st->positions, ix[i]);
    vec3 pm = v3_add(v3_add(v3_scale(pd[0], tt.b[0]), v3_scale(pd[1], tt.b[1])), v3_scale(pd[2], tt.b[2]));
    vec3 r = v3_sub(v3_fma(o_dot, d_dot, h->t), pm);
    vec3 N = v3_cross(tt.e1, tt.e2);
    out->t = -v3_dot(r, N) * tt.inv_D;
    float b1d = -v3_dot(r, v3_cross(d, tt.e2)) * tt.inv_D;
    float b2d = v3_dot(r, v3_cross(d, tt.e1)) * tt.inv_D;
    float bd[3] = {-b1d - b2d, b1d, b2d};
    out->bary = v2(b1d, b2d);
    out->p = v3_fma(v3_fma(pm, tt.e1, b1d), tt.e2, b2d);
    vec3 Nd = v3_add(v3_cross(v3_sub(pd[1], pd[0]), tt.e2), v3_cross(tt.e1, v3_sub(pd[2], pd[0])));
    out->ng = project_scaled(Nd, tt.n, tt.s * tt.inv_len);
    out->ns = out->ng;
    if (tt.inv_mlen > 0.0f) {
        vec3 md = v3s(0.0f);
        for (int i = 0; i < 3; ++i) {
            md = v3_fma(md, vtx(tt.vn, ix[i]), bd[i]);
            if (st && st->normals) md = v3_fma(md, vtx(st->normals, ix[i]), tt.b[i]);
        }
        out->ns = project_scaled(md, tt.u, tt.s * tt.inv_mlen);
    }
    if (sh->texcoords) {
        const float *tc = sh->texcoords, *tcd = st ? st->texcoords : NULL;
        for (int i = 0; i < 3; ++i) {
            out->uv.x += bd[i] * tc[2 * ix[i]];
            out->uv.y += bd[i] * tc[2 * ix[i] + 1];
            if (tcd) {
                out->uv.x += tt.b[i] * tcd[2 * ix[i]];
                out->uv.y += tt.b[i] * tcd[2 * ix[i] + 1];
            }
        }
    } else {
        out->uv = out->bary;
    }
}

/* Transpose of mesh_hit_tangent, step by step backwards: the adjoints of
 * the barycentrics collect from uv, ns and p; b0 = 1 - b1 - b2 folds b0's
 * into b1's and b2's; the Cramer rows give r_bar = (-b1_bar (d x e2) +
 * b2_bar (d x e1))/D (t has no adjoint input); r = o' + t d' - pm sends it to
 * o, d and the vertices; ng's adjoint goes through the normalisation to N and
 * from N = e1 x e2 to the edges (e1_bar = e2 x N_bar, e2_bar = N_bar x e1). */
void d_mesh_hit(const shape *sh, const surface_hit *h, vec3 o, vec3 d, const hit_adjoint *adj, vec3 *o_bar,
                vec3 *d_bar, const shape_grad *g)
{
    (void)o;
    tri_terms tt;
    if (!tri_terms_init(sh, h, d, &tt)) return;
    const uint32_t *ix = tt.ix;
    float bb[3] = {0.0f, 0.0f, 0.0f};
    vec3 ng_bar = adj->ng;
    if (sh->texcoords) {
        const float *tc = sh->texcoords;
        for (int i = 0; i < 3; ++i) {
            bb[i] += adj->uv.x * tc[2 * ix[i]] + adj->uv.y * tc[2 * ix[i] + 1];
            if (g && g->texcoords) {
                g->texcoords[2 * ix[i]] += tt.b[i] * adj->uv.x;
                g->texcoords[2 * ix[i] + 1] += tt.b[i] * adj->uv.y;
            }
        }
    } else {
        bb[1] += adj->uv.x;
        bb[2] += adj->uv.y;
    }
    bb[1] += adj->bary.x;
    bb[2] += adj->bary.y;
    if (tt.inv_mlen > 0.0f) {
        vec3 m_bar = project_scaled(adj->ns, tt.u, tt.s * tt.inv_mlen);
        for (int i = 0; i < 3; ++i) {
            bb[i] += v3_dot(m_bar, vtx(tt.vn, ix[i]));
            if (g && g->normals) {
                float *gn = g->normals + 3 * ix[i];
                gn[0] += tt.b[i] * m_bar.x;
                gn[1] += tt.b[i] * m_bar.y;
                gn[2] += tt.b[i] * m_bar.z;
            }
        }
    } else {
        ng_bar = v3_add(ng_bar, adj->ns);
    }
    float b1_bar = bb[1] - bb[0] + v3_dot(adj->p, tt.e1);
    float b2_bar = bb[2] - bb[0] + v3_dot(adj->p, tt.e2);
    vec3 r_bar = v3_scale(v3_sub(v3_scale(v3_cross(d, tt.e1), b2_bar), v3_scale(v3_cross(d, tt.e2), b1_bar)),
                          tt.inv_D);
    if (o_bar) *o_bar = v3_add(*o_bar, r_bar);
    if (d_bar) *d_bar = v3_fma(*d_bar, r_bar, h->t);
    if (!g || !g->positions) return;
    /* pm enters p directly and r with a minus sign */
    vec3 pm_bar = v3_sub(adj->p, r_bar);
    vec3 N_bar = project_scaled(ng_bar, tt.n, tt.s * tt.inv_len);
    vec3 e1_bar = v3_cross(tt.e2, N_bar), e2_bar = v3_cross(N_bar, tt.e1);
    vec3 pb[3] = {v3_sub(v3_scale(pm_bar, tt.b[0]), v3_add(e1_bar, e2_bar)), v3_fma(e1_bar, pm_bar, tt.b[1]),
                  v3_fma(e2_bar, pm_bar, tt.b[2])};
    for (int i = 0; i < 3; ++i) {
        float *gp = g->positions + 3 * ix[i];
        gp[0] += pb[i].x;
        gp[1] += pb[i].y;
        gp[2] += pb[i].z;
    }
}
