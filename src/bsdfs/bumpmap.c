/* bumpmap (Mitsuba 3's): the shading normal of a surface displaced along
 * its normal n by scale * h(u, v), h the luminance of the nested texture:
 *   U = dp/du + n (scale dh/du - n . dp/du),  V = dp/dv + n (scale dh/dv - n . dp/dv),
 *   n_bump = normalize(U x V), turned to the geometric normal's side.
 * dp/du and dp/dv are the triangle's (Mitsuba's: from positions and texture
 * coordinates; dp/db1, dp/db2 without texture coordinates; a frame about
 * the geometric normal where the uv parameterisation is degenerate). The
 * bsdf's evaluation in the perturbed frame is normalmap.c's; the frame is
 * built by bsdf_at_hit (frame.c). Meshes only (the loader refuses others). */
#include "bsdfs/kinds.h"
#include "shapes/shape.h"

#include <math.h>

static vec3 vtx3(const float *a, uint32_t i) { return v3(a[3 * i], a[3 * i + 1], a[3 * i + 2]); }
static vec2 vtx2(const float *a, uint32_t i) { return v2(a[2 * i], a[2 * i + 1]); }

void bumpmap_dpduv(const shape *sh, const surface_hit *h, vec3 *dpdu, vec3 *dpdv)
{
    const uint32_t *ix = sh->faces + 3 * (size_t)h->prim;
    vec3 p0 = vtx3(sh->positions, ix[0]);
    vec3 e1 = v3_sub(vtx3(sh->positions, ix[1]), p0), e2 = v3_sub(vtx3(sh->positions, ix[2]), p0);
    *dpdu = e1;
    *dpdv = e2;
    if (!sh->texcoords) return;
    vec2 t0 = vtx2(sh->texcoords, ix[0]), t1 = vtx2(sh->texcoords, ix[1]), t2 = vtx2(sh->texcoords, ix[2]);
    vec2 d0 = v2(t1.x - t0.x, t1.y - t0.y), d1 = v2(t2.x - t0.x, t2.y - t0.y);
    float det = d0.x * d1.y - d0.y * d1.x;
    if (det == 0.0f) {
        frame f = frame_from_normal(h->ng);
        *dpdu = f.s;
        *dpdv = f.t;
        return;
    }
    float inv = 1.0f / det;
    *dpdu = v3_scale(v3_sub(v3_scale(e1, d1.y), v3_scale(e2, d0.y)), inv);
    *dpdv = v3_scale(v3_sub(v3_scale(e2, d0.x), v3_scale(e1, d1.x)), inv);
}

/* What the bump-mapped normal is made of at a hit. */
typedef struct bump {
    bool active;                /* false: the unperturbed normal is returned (no texture, not a mesh, degenerate) */
    const texture *t;
    const uint32_t *ix;
    vec3 e1, e2, dpdu, dpdv;
    bool uv;                    /* dp/du, dp/dv from texture coordinates (det != 0) */
    vec2 d0, d1;
    float det;
    vec3 du, dv, duv;           /* the texture's partials (RGB) */
    float gu, gv;
    vec3 n, U, V, m0u;
    float len, kappa;           /* |U x V| and the turn to the geometric normal's side (+-1) */
} bump;

static bool bump_init(const scene *s, const bsdf *b, const surface_hit *h, bump *k)
{
    const shape *sh = &s->shapes[h->shape];
    k->active = false;
    if (sh->kind != SHAPE_MESH || b->shading.tex == PN_NONE) return false;
    k->t = &s->textures[b->shading.tex];
    k->ix = sh->faces + 3 * (size_t)h->prim;
    vec3 p0 = vtx3(sh->positions, k->ix[0]);
    k->e1 = v3_sub(vtx3(sh->positions, k->ix[1]), p0);
    k->e2 = v3_sub(vtx3(sh->positions, k->ix[2]), p0);
    k->uv = false;
    k->det = 0.0f;
    k->d0 = k->d1 = v2(0.0f, 0.0f);
    bumpmap_dpduv(sh, h, &k->dpdu, &k->dpdv);
    if (sh->texcoords) {
        vec2 t0 = vtx2(sh->texcoords, k->ix[0]), t1 = vtx2(sh->texcoords, k->ix[1]), t2 = vtx2(sh->texcoords, k->ix[2]);
        k->d0 = v2(t1.x - t0.x, t1.y - t0.y);
        k->d1 = v2(t2.x - t0.x, t2.y - t0.y);
        k->det = k->d0.x * k->d1.y - k->d0.y * k->d1.x;
        k->uv = k->det != 0.0f;
    }
    texture_eval_duv2(k->t, h->uv, &k->du, &k->dv, &k->duv);
    k->gu = b->bump_scale * v3_luminance(k->du);
    k->gv = b->bump_scale * v3_luminance(k->dv);
    k->n = h->ns;
    k->U = v3_add(k->dpdu, v3_scale(k->n, k->gu - v3_dot(k->n, k->dpdu)));
    k->V = v3_add(k->dpdv, v3_scale(k->n, k->gv - v3_dot(k->n, k->dpdv)));
    vec3 m = v3_cross(k->U, k->V);
    k->len = v3_length(m);
    if (!(k->len > 0.0f) || !isfinite(k->len)) return false;
    k->m0u = v3_scale(m, 1.0f / k->len);
    k->kappa = v3_dot(h->ng, k->m0u) < 0.0f ? -1.0f : 1.0f;
    k->active = true;
    return true;
}

vec3 bumpmap_normal(const scene *s, const bsdf *b, const surface_hit *h)
{
    bump k;
    if (!bump_init(s, b, h, &k)) return h->ns;
    return v3_scale(k.m0u, k.kappa);
}

/* The luminance weights: lum(x) = w . x. */
static vec3 lum_w(void) { return v3(0.212671f, 0.715160f, 0.072169f); }

/* Forward mode, step by step:
 *   dp/du' = ((a' e1 + a e1' - b' e2 - b e2') - dp/du det') / det   (a = d1.y, b = d0.y),
 *   dp/dv' = ((d' e2 + d e2' - c' e1 - c e1') - dp/dv det') / det   (c = d1.x, d = d0.x),
 *   gu' = scale' lum(f_u) + scale (lum(f_uv) v' + lum(f_u[data'])), gv' likewise with u',
 *   U' = dp/du' + n' (gu - n.dp/du) + n (gu' - n'.dp/du - n.dp/du'),  V' likewise,
 *   m0' = kappa (r' - m0u (m0u.r')) / |r|,  r = U x V,  r' = U' x V + U x V'. */
vec3 bumpmap_normal_dot(const scene *s, const bsdf *b, const surface_hit *h, const bump_tangent *bt)
{
    bump k;
    if (!bump_init(s, b, h, &k)) return bt->ns_dot;
    const shape_tangent *st = bt->st;
    vec3 e1d = v3s(0.0f), e2d = v3s(0.0f);
    if (st && st->positions) {
        vec3 p0d = vtx3(st->positions, k.ix[0]);
        e1d = v3_sub(vtx3(st->positions, k.ix[1]), p0d);
        e2d = v3_sub(vtx3(st->positions, k.ix[2]), p0d);
    }
    vec3 dpdu_dot = e1d, dpdv_dot = e2d;
    if (k.uv) {
        vec2 d0d = v2(0.0f, 0.0f), d1d = v2(0.0f, 0.0f);
        if (st && st->texcoords) {
            vec2 t0 = vtx2(st->texcoords, k.ix[0]), t1 = vtx2(st->texcoords, k.ix[1]), t2 = vtx2(st->texcoords, k.ix[2]);
            d0d = v2(t1.x - t0.x, t1.y - t0.y);
            d1d = v2(t2.x - t0.x, t2.y - t0.y);
        }
        float det_dot = d0d.x * k.d1.y + k.d0.x * d1d.y - d0d.y * k.d1.x - k.d0.y * d1d.x, inv = 1.0f / k.det;
        vec3 nu = v3_sub(v3_add(v3_scale(k.e1, d1d.y), v3_scale(e1d, k.d1.y)),
                         v3_add(v3_scale(k.e2, d0d.y), v3_scale(e2d, k.d0.y)));
        vec3 nv = v3_sub(v3_add(v3_scale(k.e2, d0d.x), v3_scale(e2d, k.d0.x)),
                         v3_add(v3_scale(k.e1, d1d.x), v3_scale(e1d, k.d1.x)));
        dpdu_dot = v3_scale(v3_sub(nu, v3_scale(k.dpdu, det_dot)), inv);
        dpdv_dot = v3_scale(v3_sub(nv, v3_scale(k.dpdv, det_dot)), inv);
    } else if (s->shapes[h->shape].texcoords) {
        dpdu_dot = dpdv_dot = v3s(0.0f); /* a frame about the geometric normal: held fixed (docs/derivatives.md) */
    }
    float sc = b->bump_scale, luv = v3_luminance(k.duv);
    vec3 du_d = v3s(0.0f), dv_d = v3s(0.0f);
    if (bt->tex_dot) texture_eval_duv_data_tangent(k.t, h->uv, bt->tex_dot, &du_d, &dv_d);
    float gu_dot = bt->scale_dot * v3_luminance(k.du) + sc * (luv * bt->uv_dot.y + v3_luminance(du_d));
    float gv_dot = bt->scale_dot * v3_luminance(k.dv) + sc * (luv * bt->uv_dot.x + v3_luminance(dv_d));
    vec3 n = k.n, nd = bt->ns_dot;
    vec3 U_dot = v3_add(v3_add(dpdu_dot, v3_scale(nd, k.gu - v3_dot(n, k.dpdu))),
                        v3_scale(n, gu_dot - v3_dot(nd, k.dpdu) - v3_dot(n, dpdu_dot)));
    vec3 V_dot = v3_add(v3_add(dpdv_dot, v3_scale(nd, k.gv - v3_dot(n, k.dpdv))),
                        v3_scale(n, gv_dot - v3_dot(nd, k.dpdv) - v3_dot(n, dpdv_dot)));
    vec3 r_dot = v3_add(v3_cross(U_dot, k.V), v3_cross(k.U, V_dot));
    return v3_scale(v3_sub(r_dot, v3_scale(k.m0u, v3_dot(k.m0u, r_dot))), k.kappa / k.len);
}

/* The transpose of bumpmap_normal_dot, from m0 back to the texture, the
 * scale, the normal and the triangle: r_bar = kappa (m_bar - m0u (m0u.m_bar))
 * / |r|, U_bar = V x r_bar, V_bar = r_bar x U; from U = dp/du + n gu - n
 * (n.dp/du): dp/du_bar = U_bar - n (n.U_bar), gu_bar = n.U_bar, n_bar =
 * (gu - n.dp/du) U_bar - (n.U_bar) dp/du; then the quotient rule's
 * transpose onto e1, e2 and the uv differences. */
void d_bumpmap_normal(const scene *s, const bsdf *b, const surface_hit *h, vec3 m_bar, vec3 *ns_bar, vec2 *uv_bar,
                      const bump_grad *bg)
{
    bump k;
    if (!bump_init(s, b, h, &k)) {
        *ns_bar = v3_add(*ns_bar, m_bar);
        return;
    }
    vec3 r_bar = v3_scale(v3_sub(m_bar, v3_scale(k.m0u, v3_dot(k.m0u, m_bar))), k.kappa / k.len);
    vec3 U_bar = v3_cross(k.V, r_bar), V_bar = v3_cross(r_bar, k.U);
    vec3 n = k.n;
    float nU = v3_dot(n, U_bar), nV = v3_dot(n, V_bar);
    vec3 dpdu_bar = v3_sub(U_bar, v3_scale(n, nU)), dpdv_bar = v3_sub(V_bar, v3_scale(n, nV));
    float gu_bar = nU, gv_bar = nV;
    *ns_bar = v3_add(*ns_bar, v3_sub(v3_add(v3_scale(U_bar, k.gu - v3_dot(n, k.dpdu)), v3_scale(V_bar, k.gv - v3_dot(n, k.dpdv))),
                                     v3_add(v3_scale(k.dpdu, nU), v3_scale(k.dpdv, nV))));
    float sc = b->bump_scale, luv = v3_luminance(k.duv);
    if (bg->scale) bg->scale[0] += gu_bar * v3_luminance(k.du) + gv_bar * v3_luminance(k.dv);
    uv_bar->y += sc * gu_bar * luv;
    uv_bar->x += sc * gv_bar * luv;
    if (bg->tex) d_texture_eval_duv_data(k.t, h->uv, v3_scale(lum_w(), sc * gu_bar), v3_scale(lum_w(), sc * gv_bar), bg->tex);
    vec3 e1_bar = dpdu_bar, e2_bar = dpdv_bar;
    const shape_grad *g = bg->g;
    if (k.uv) {
        float inv = 1.0f / k.det;
        e1_bar = v3_scale(v3_sub(v3_scale(dpdu_bar, k.d1.y), v3_scale(dpdv_bar, k.d1.x)), inv);
        e2_bar = v3_scale(v3_sub(v3_scale(dpdv_bar, k.d0.x), v3_scale(dpdu_bar, k.d0.y)), inv);
        if (g && g->texcoords) {
            float ue1 = v3_dot(dpdu_bar, k.e1) * inv, ue2 = v3_dot(dpdu_bar, k.e2) * inv;
            float ve1 = v3_dot(dpdv_bar, k.e1) * inv, ve2 = v3_dot(dpdv_bar, k.e2) * inv;
            float det_bar = -(v3_dot(dpdu_bar, k.dpdu) + v3_dot(dpdv_bar, k.dpdv)) * inv;
            vec2 d0b = v2(ve2 + det_bar * k.d1.y, -ue2 - det_bar * k.d1.x);
            vec2 d1b = v2(-ve1 - det_bar * k.d0.y, ue1 + det_bar * k.d0.x);
            float *tc = g->texcoords;
            tc[2 * k.ix[1]] += d0b.x;
            tc[2 * k.ix[1] + 1] += d0b.y;
            tc[2 * k.ix[2]] += d1b.x;
            tc[2 * k.ix[2] + 1] += d1b.y;
            tc[2 * k.ix[0]] -= d0b.x + d1b.x;
            tc[2 * k.ix[0] + 1] -= d0b.y + d1b.y;
        }
    } else if (s->shapes[h->shape].texcoords) {
        e1_bar = e2_bar = v3s(0.0f);
    }
    if (g && g->positions) {
        float *gp = g->positions;
        for (int c = 0; c < 3; ++c) {
            float a1 = c == 0 ? e1_bar.x : c == 1 ? e1_bar.y : e1_bar.z;
            float a2 = c == 0 ? e2_bar.x : c == 1 ? e2_bar.y : e2_bar.z;
            gp[3 * k.ix[1] + (uint32_t)c] += a1;
            gp[3 * k.ix[2] + (uint32_t)c] += a2;
            gp[3 * k.ix[0] + (uint32_t)c] -= a1 + a2;
        }
    }
}
