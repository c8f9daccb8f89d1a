/* The shading frame (frame.h): Mitsuba's tangent frame for BSDFs that use
 * the tangent, with its forward and reverse derivatives. With u = dp/du,
 * r = u - n (n.u) and s = r / |r|:
 *   s' = (r' - s (s.r')) / |r|,  r' = u' - n' (n.u) - n (n'.u + n.u'),
 * and in reverse, r_bar = (s_bar - s (s.s_bar)) / |r|,
 *   u_bar = r_bar - n (n.r_bar),  n_bar = -(n.u) r_bar - (n.r_bar) u.
 * A mesh's u = (a e1 - b e2) / det with e1 = p1 - p0, e2 = p2 - p0, a =
 * duv1.y, b = duv0.y, det = duv0.x duv1.y - duv0.y duv1.x (duv0 = uv1 - uv0,
 * duv1 = uv2 - uv0), so u' = ((a' e1 + a e1' - b' e2 - b e2') - u det') / det. */
#include "bsdfs/frame.h"

#include "bsdfs/bsdf.h"
#include "bsdfs/kinds.h"

static vec3 vtx3(const float *a, uint32_t i) { return v3(a[3 * i], a[3 * i + 1], a[3 * i + 2]); }
static vec2 vtx2(const float *a, uint32_t i) { return v2(a[2 * i], a[2 * i + 1]); }

static bool uses_tangent(const scene *s, const bsdf *b, int depth)
{
    if ((b->kind == BSDF_BLENDBSDF || b->kind == BSDF_MASK) && depth < PN_MAX_BSDF_NESTING && s->bsdfs) {
        for (int k = 0; k < (b->kind == BSDF_MASK ? 1 : 2); ++k)
            if (b->nested[k] >= 0 && (uint32_t)b->nested[k] < s->bsdf_count &&
                uses_tangent(s, &s->bsdfs[b->nested[k]], depth + 1))
                return true;
        return false;
    }
    /* a normal map's normals are given in Mitsuba's tangent frame */
    return (b->kind == BSDF_ROUGHCONDUCTOR && b->anisotropic) || b->kind == BSDF_NORMALMAP;
}

bool bsdf_uses_tangent(const scene *s, const bsdf *b) { return uses_tangent(s, b, 0); }

/* A triangle's data for dp/du. */
typedef struct tri {
    const uint32_t *ix;
    vec3 e1, e2;
    bool uv;
    vec2 duv0, duv1;
    float det, inv;
} tri;

static tri tri_of(const shape *sh, uint32_t prim)
{
    tri t;
    t.ix = sh->faces + 3 * prim;
    vec3 p0 = vtx3(sh->positions, t.ix[0]);
    t.e1 = v3_sub(vtx3(sh->positions, t.ix[1]), p0);
    t.e2 = v3_sub(vtx3(sh->positions, t.ix[2]), p0);
    t.uv = sh->texcoords != NULL;
    t.duv0 = t.duv1 = v2(0.0f, 0.0f);
    t.det = t.inv = 0.0f;
    if (t.uv) {
        vec2 uv0 = vtx2(sh->texcoords, t.ix[0]);
        vec2 uv1 = vtx2(sh->texcoords, t.ix[1]), uv2 = vtx2(sh->texcoords, t.ix[2]);
        t.duv0 = v2(uv1.x - uv0.x, uv1.y - uv0.y);
        t.duv1 = v2(uv2.x - uv0.x, uv2.y - uv0.y);
        t.det = t.duv0.x * t.duv1.y - t.duv0.y * t.duv1.x;
        t.inv = t.det != 0.0f ? 1.0f / t.det : 0.0f;
    }
    return t;
}

/* dp/du at h, unnormalised. */
static vec3 hit_dpdu(const shape *sh, const surface_hit *h)
{
    switch (sh->kind) {
    case SHAPE_MESH: {
        tri t = tri_of(sh, h->prim);
        if (!t.uv) return t.e1;
        return v3_scale(v3_sub(v3_scale(t.e1, t.duv1.y), v3_scale(t.e2, t.duv0.y)), t.inv);
    }
    case SHAPE_SPHERE: {
        vec3 l = v3_sub(h->p, sh->center);
        return v3(-l.y, l.x, 0.0f);
    }
    /* curves: none, so the frame is frame_from_normal's (and its derivative
     * the fallback's); Mitsuba's tangent there would be the azimuthal dp/du */
    case SHAPE_CURVE: break;
    case SHAPE_SDF: break; /* sdfgrid: no uv, so no dp/du (Mitsuba's frame is its normal's) */
    case SHAPE_KIND_COUNT: break;
    }
    return v3s(0.0f);
}

/* r = u - n (n.u); false where it is degenerate (the fallback frame). */
static bool tangent_r(vec3 n, vec3 u, vec3 *r)
{
    *r = v3_sub(u, v3_scale(n, v3_dot(n, u)));
    return v3_dot(*r, *r) > 0.0f;
}

frame bsdf_shading_frame(const scene *s, const bsdf *b, const surface_hit *h)
{
    frame f = frame_from_normal(h->ns);
    if (!bsdf_uses_tangent(s, b)) return f;
    vec3 r;
    if (!tangent_r(h->ns, hit_dpdu(&s->shapes[h->shape], h), &r)) return f;
    f.s = v3_scale(r, 1.0f / v3_length(r));
    f.t = v3_cross(h->ns, f.s);
    f.n = h->ns;
    return f;
}

/* frame_from_normal(n).s = (1 + g x^2 a, g x y a, -g x), g = sign(z),
 * a = -1 / (g + z), da/dz = a^2: its Jacobian applied to n_dot. */
static vec3 fallback_s_dot(vec3 n, vec3 nd)
{
    float g = copysignf(1.0f, n.z), a = -1.0f / (g + n.z), a2 = a * a;
    return v3(g * (2.0f * n.x * a * nd.x + n.x * n.x * a2 * nd.z),
              g * (n.y * a * nd.x + n.x * a * nd.y + n.x * n.y * a2 * nd.z), -g * nd.x);
}

/* Its transpose applied to s_bar. */
static vec3 fallback_n_bar(vec3 n, vec3 sb)
{
    float g = copysignf(1.0f, n.z), a = -1.0f / (g + n.z), a2 = a * a;
    return v3(g * (2.0f * n.x * a * sb.x + n.y * a * sb.y - sb.z), g * n.x * a * sb.y,
              g * (n.x * n.x * a2 * sb.x + n.x * n.y * a2 * sb.y));
}

vec3 bsdf_shading_tangent_dot(const scene *s, const bsdf *b, const surface_hit *h, vec3 ns_dot, vec3 p_dot,
                              const shape_tangent *st)
{
    if (!bsdf_uses_tangent(s, b)) return v3s(0.0f);
    const shape *sh = &s->shapes[h->shape];
    vec3 n = h->ns, u = hit_dpdu(sh, h), r;
    if (!tangent_r(n, u, &r)) return fallback_s_dot(n, ns_dot);
    vec3 ud = v3s(0.0f);
    switch (sh->kind) {
    case SHAPE_MESH: {
        tri t = tri_of(sh, h->prim);
        vec3 e1d = v3s(0.0f), e2d = v3s(0.0f);
        if (st && st->positions) {
            vec3 p0d = vtx3(st->positions, t.ix[0]);
            e1d = v3_sub(vtx3(st->positions, t.ix[1]), p0d);
            e2d = v3_sub(vtx3(st->positions, t.ix[2]), p0d);
        }
        if (!t.uv) {
            ud = e1d;
            break;
        }
        vec2 d0 = v2(0.0f, 0.0f), d1 = v2(0.0f, 0.0f);
        if (st && st->texcoords) {
            vec2 t0 = vtx2(st->texcoords, t.ix[0]);
            vec2 t1 = vtx2(st->texcoords, t.ix[1]), t2 = vtx2(st->texcoords, t.ix[2]);
            d0 = v2(t1.x - t0.x, t1.y - t0.y);
            d1 = v2(t2.x - t0.x, t2.y - t0.y);
        }
        float det_dot = d0.x * t.duv1.y + t.duv0.x * d1.y - d0.y * t.duv1.x - t.duv0.y * d1.x;
        vec3 num = v3_add(v3_sub(v3_scale(t.e1, d1.y), v3_scale(t.e2, d0.y)),
                          v3_sub(v3_scale(e1d, t.duv1.y), v3_scale(e2d, t.duv0.y)));
        ud = v3_scale(v3_sub(num, v3_scale(u, det_dot)), t.inv);
        break;
    }
    case SHAPE_SPHERE: {
        vec3 ld = v3_sub(p_dot, st ? st->center : v3s(0.0f));
        ud = v3(-ld.y, ld.x, 0.0f);
        break;
    }
    case SHAPE_CURVE: break; /* no dp/du: the fallback frame returned above */
    case SHAPE_SDF: break;
    case SHAPE_KIND_COUNT: break;
    }
    float len = v3_length(r);
    vec3 sv = v3_scale(r, 1.0f / len);
    vec3 rd = v3_sub(v3_sub(ud, v3_scale(ns_dot, v3_dot(n, u))), v3_scale(n, v3_dot(ns_dot, u) + v3_dot(n, ud)));
    return v3_scale(v3_sub(rd, v3_scale(sv, v3_dot(sv, rd))), 1.0f / len);
}

void d_bsdf_shading_tangent(const scene *s, const bsdf *b, const surface_hit *h, vec3 s_bar, vec3 *ns_bar,
                            vec3 *p_bar, const shape_grad *g)
{
    if (!bsdf_uses_tangent(s, b) || v3_is_zero(s_bar)) return;
    const shape *sh = &s->shapes[h->shape];
    vec3 n = h->ns, u = hit_dpdu(sh, h), r;
    if (!tangent_r(n, u, &r)) {
        *ns_bar = v3_add(*ns_bar, fallback_n_bar(n, s_bar));
        return;
    }
    float len = v3_length(r);
    vec3 sv = v3_scale(r, 1.0f / len);
    vec3 rb = v3_scale(v3_sub(s_bar, v3_scale(sv, v3_dot(sv, s_bar))), 1.0f / len);
    float nrb = v3_dot(n, rb);
    vec3 ub = v3_sub(rb, v3_scale(n, nrb));
    *ns_bar = v3_sub(*ns_bar, v3_add(v3_scale(rb, v3_dot(n, u)), v3_scale(u, nrb)));
    switch (sh->kind) {
    case SHAPE_MESH: {
        tri t = tri_of(sh, h->prim);
        vec3 e1b, e2b;
        if (!t.uv) {
            e1b = ub;
            e2b = v3s(0.0f);
        } else {
            e1b = v3_scale(ub, t.duv1.y * t.inv);
            e2b = v3_scale(ub, -t.duv0.y * t.inv);
            if (g->texcoords) {
                float a_bar = t.inv * v3_dot(ub, t.e1), b_bar = -t.inv * v3_dot(ub, t.e2);
                float det_bar = -t.inv * v3_dot(ub, u);
                vec2 d0b = v2(det_bar * t.duv1.y, b_bar - det_bar * t.duv1.x);
                vec2 d1b = v2(-det_bar * t.duv0.y, a_bar + det_bar * t.duv0.x);
                float *tc = g->texcoords;
                tc[2 * t.ix[1]] += d0b.x;
                tc[2 * t.ix[1] + 1] += d0b.y;
                tc[2 * t.ix[2]] += d1b.x;
                tc[2 * t.ix[2] + 1] += d1b.y;
                tc[2 * t.ix[0]] -= d0b.x + d1b.x;
                tc[2 * t.ix[0] + 1] -= d0b.y + d1b.y;
            }
        }
        if (g->positions) {
            float *gp = g->positions;
            const uint32_t *ix = t.ix;
            gp[3 * ix[1]] += e1b.x;
            gp[3 * ix[1] + 1] += e1b.y;
            gp[3 * ix[1] + 2] += e1b.z;
            gp[3 * ix[2]] += e2b.x;
            gp[3 * ix[2] + 1] += e2b.y;
            gp[3 * ix[2] + 2] += e2b.z;
            gp[3 * ix[0]] -= e1b.x + e2b.x;
            gp[3 * ix[0] + 1] -= e1b.y + e2b.y;
            gp[3 * ix[0] + 2] -= e1b.z + e2b.z;
        }
        break;
    }
    case SHAPE_SPHERE: {
        vec3 lb = v3(ub.y, -ub.x, 0.0f);
        *p_bar = v3_add(*p_bar, lb);
        if (g->center) {
            g->center[0] -= lb.x;
            g->center[1] -= lb.y;
            g->center[2] -= lb.z;
        }
        break;
    }
    case SHAPE_CURVE: break; /* no dp/du: the fallback frame returned above */
    case SHAPE_SDF: break;
    case SHAPE_KIND_COUNT: break;
    }
}

/* The perturbed frame of a normalmap or bumpmap, as Mitsuba builds it: the
 * perturbed normal n_l in the unperturbed frame f0 = (s, t, n) (the normal
 * map's normalised value; the bump-mapped normal's components), mirrored
 * in x and y where it faces away from the viewer while n does not (Mitsuba's
 * flip_invalid_normals: cos_theta(wi) (wi . n_l) <= 0), placed in f0 with
 * its normal on the viewer's side for a twosided bsdf seen from below (the
 * mirror image that Mitsuba's twosided evaluates), with the tangent
 * s_l = normalize(e_x - n_l n_l.x) of Mitsuba's normalmap. The world normal
 * is m = sigma (n_l.x s + n_l.y t) + n_l.z side n (sigma = -1 where
 * flipped, side = -1 for the mirror image). */
typedef struct placement {
    frame f0;
    float side, sigma;
    vec3 raw;                  /* normalmap: 2 m - 1; bumpmap: the bump normal m0 (world) */
    float raw_len;
    vec3 nl;                   /* the perturbed normal in f0, flipped and with the side applied to z */
    tex_point at;
} placement;

static bool perturbs(const bsdf *b) { return b->kind == BSDF_NORMALMAP || b->kind == BSDF_BUMPMAP; }

static void place(const scene *s, const bsdf *b, const surface_hit *h, vec3 wi, placement *pl)
{
    pl->f0 = bsdf_shading_frame(s, b, h);
    frame f0 = pl->f0;
    pl->side = b->twosided && v3_dot(wi, f0.n) < 0.0f ? -1.0f : 1.0f;
    tex_point at = {h->uv, h->shape, h->prim, h->bary};
    pl->at = at;
    vec3 nl;
    if (b->kind == BSDF_NORMALMAP) {
        pl->raw = normalmap_local_normal(s, b, &at);
        nl = pl->raw;
    } else {
        pl->raw = bumpmap_normal(s, b, h);
        nl = frame_to_local(f0, pl->raw);
    }
    pl->raw_len = v3_length(nl);
    nl = pl->raw_len > 0.0f && isfinite(pl->raw_len) ? v3_scale(nl, 1.0f / pl->raw_len) : v3(0.0f, 0.0f, 1.0f);
    if (!(pl->raw_len > 0.0f && isfinite(pl->raw_len))) pl->raw_len = 0.0f;
    frame fm = f0;
    fm.n = v3_scale(f0.n, pl->side);
    vec3 wl = frame_to_local(fm, wi);
    pl->sigma = b->flip_invalid_normals && wl.z * v3_dot(wl, nl) <= 0.0f ? -1.0f : 1.0f;
    pl->nl = v3(pl->sigma * nl.x, pl->sigma * nl.y, nl.z);
}

static frame perturbed_frame(const placement *pl, vec3 *base)
{
    frame fm = pl->f0;
    fm.n = v3_scale(pl->f0.n, pl->side);
    vec3 nl = pl->nl;
    vec3 sl = v3_sub(v3(1.0f, 0.0f, 0.0f), v3_scale(nl, nl.x));
    float sl_len = v3_length(sl);
    sl = sl_len > 1e-6f ? v3_scale(sl, 1.0f / sl_len) : frame_from_normal(nl).s;
    frame f;
    f.n = frame_to_world(fm, nl);
    f.s = frame_to_world(fm, sl);
    f.t = frame_to_world(fm, v3_cross(nl, sl));
    *base = frame_to_local(f, fm.n);
    return f;
}

frame bsdf_at_hit(const scene *s, const bsdf *b, const surface_hit *h, vec3 wi, bsdf_closure *c)
{
    tex_point at = {h->uv, h->shape, h->prim, h->bary};
    *c = bsdf_resolve_at(s, b, &at);
    if (!perturbs(b)) return bsdf_shading_frame(s, b, h);
    placement pl;
    place(s, b, h, wi, &pl);
    return perturbed_frame(&pl, &c->base_n);
}

vec3 bsdf_base_normal(const scene *s, const bsdf *b, const surface_hit *h, vec3 wi)
{
    (void)s;
    if (!perturbs(b)) return v3s(0.0f);
    return b->twosided && v3_dot(wi, h->ns) < 0.0f ? v3_neg(h->ns) : h->ns;
}

/* Forward mode of m. The unit normal before the flip, u = raw / |raw| (in f0
 * for the normal map, in the world for the bump map), has the tangent
 * u' = (raw' - u (u.raw')) / |raw|. For the normal map, with n_l = (sigma
 * u.x, sigma u.y, side u.z):
 *   m' = n_l'.x s + n_l.x s' + n_l'.y t + n_l.y t' + n_l'.z n + n_l.z n',
 *   t = n x s, t' = n' x s + n x s'  (s' from the tangent frame: frame.h).
 * For the bump map m = sigma u + (side - sigma)(u.n) n, independent of s:
 *   m' = sigma u' + (side - sigma)((u'.n + u.n') n + (u.n) n'). */
vec3 bsdf_frame_normal_dot(const scene *s, const bsdf *b, const surface_hit *h, vec3 wi, const frame_motion *fm)
{
    if (!perturbs(b)) return fm->ns_dot;
    placement pl;
    place(s, b, h, wi, &pl);
    if (pl.raw_len == 0.0f) return v3s(0.0f);
    vec3 n = pl.f0.n, nd = fm->ns_dot;
    if (b->kind == BSDF_NORMALMAP) {
        vec3 raw_dot = normalmap_local_normal_dot(s, b, &pl.at, fm->uv_dot, fm->tex_dot);
        vec3 u = v3_scale(pl.raw, 1.0f / pl.raw_len);
        vec3 ud = v3_scale(v3_sub(raw_dot, v3_scale(u, v3_dot(u, raw_dot))), 1.0f / pl.raw_len);
        vec3 nld = v3(pl.sigma * ud.x, pl.sigma * ud.y, pl.side * ud.z);
        vec3 nl = v3(pl.nl.x, pl.nl.y, pl.side * pl.nl.z);
        vec3 sv = pl.f0.s, tv = pl.f0.t;
        vec3 sd = bsdf_shading_tangent_dot(s, b, h, nd, fm->p_dot, fm->st);
        vec3 td = v3_add(v3_cross(nd, sv), v3_cross(n, sd));
        vec3 r = v3_add(v3_add(v3_scale(sv, nld.x), v3_scale(sd, nl.x)), v3_add(v3_scale(tv, nld.y), v3_scale(td, nl.y)));
        return v3_add(r, v3_add(v3_scale(n, nld.z), v3_scale(nd, nl.z)));
    }
    bump_tangent bt = {fm->st, nd, fm->uv_dot, fm->tex_dot, fm->scale_dot};
    vec3 ud = bumpmap_normal_dot(s, b, h, &bt);
    vec3 u = pl.raw;
    float k = pl.side - pl.sigma, un = v3_dot(u, n);
    return v3_add(v3_scale(ud, pl.sigma),
                  v3_scale(v3_add(v3_scale(n, v3_dot(ud, n) + v3_dot(u, nd)), v3_scale(nd, un)), k));
}

/* Reverse mode: the transposes of the steps above, in the opposite order;
 * for the normal map s_bar = n_l.x m_bar + t_bar x n, n_bar += n_l.z m_bar
 * + s x t_bar with t_bar = n_l.y m_bar, and s_bar goes on through the
 * tangent frame (d_bsdf_shading_tangent). */
void d_bsdf_frame_normal(const scene *s, const bsdf *b, const surface_hit *h, vec3 wi, vec3 m_bar,
                         const frame_grad *fg, vec3 *ns_bar, vec3 *p_bar, vec2 *uv_bar)
{
    if (!perturbs(b)) {
        *ns_bar = v3_add(*ns_bar, m_bar);
        return;
    }
    placement pl;
    place(s, b, h, wi, &pl);
    if (pl.raw_len == 0.0f) return;
    vec3 n = pl.f0.n;
    if (b->kind == BSDF_NORMALMAP) {
        vec3 nl = v3(pl.nl.x, pl.nl.y, pl.side * pl.nl.z);
        vec3 sv = pl.f0.s, tv = pl.f0.t;
        vec3 nlb = v3(v3_dot(m_bar, sv), v3_dot(m_bar, tv), v3_dot(m_bar, n));
        vec3 t_bar = v3_scale(m_bar, nl.y);
        vec3 s_bar = v3_add(v3_scale(m_bar, nl.x), v3_cross(t_bar, n));
        *ns_bar = v3_add(*ns_bar, v3_add(v3_scale(m_bar, nl.z), v3_cross(sv, t_bar)));
        d_bsdf_shading_tangent(s, b, h, s_bar, ns_bar, p_bar, fg->g);
        vec3 ub = v3(pl.sigma * nlb.x, pl.sigma * nlb.y, pl.side * nlb.z);
        vec3 u = v3_scale(pl.raw, 1.0f / pl.raw_len);
        vec3 raw_bar = v3_scale(v3_sub(ub, v3_scale(u, v3_dot(u, ub))), 1.0f / pl.raw_len);
        d_normalmap_local_normal(s, b, &pl.at, raw_bar, uv_bar, fg->tex);
        return;
    }
    vec3 u = pl.raw;
    float k = pl.side - pl.sigma, un = v3_dot(u, n), nm = v3_dot(n, m_bar);
    vec3 ub = v3_add(v3_scale(m_bar, pl.sigma), v3_scale(n, k * nm));
    *ns_bar = v3_add(*ns_bar, v3_scale(v3_add(v3_scale(u, nm), v3_scale(m_bar, un)), k));
    bump_grad bg = {fg->g, fg->tex, fg->scale};
    d_bumpmap_normal(s, b, h, ub, ns_bar, uv_bar, &bg);
}
