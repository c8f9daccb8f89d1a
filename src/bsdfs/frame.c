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
    return b->kind == BSDF_ROUGHCONDUCTOR && b->anisotropic;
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
