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

vec3 bumpmap_normal(const scene *s, const bsdf *b, const surface_hit *h)
{
    const shape *sh = &s->shapes[h->shape];
    if (sh->kind != SHAPE_MESH || b->shading.tex == PN_NONE) return h->ns; /* a constant height: no bump */
    vec3 dpdu, dpdv, du, dv;
    bumpmap_dpduv(sh, h, &dpdu, &dpdv);
    texture_eval_duv(&s->textures[b->shading.tex], h->uv, &du, &dv);
    float gu = b->bump_scale * v3_luminance(du), gv = b->bump_scale * v3_luminance(dv);
    vec3 n = h->ns;
    vec3 U = v3_add(dpdu, v3_scale(n, gu - v3_dot(n, dpdu)));
    vec3 V = v3_add(dpdv, v3_scale(n, gv - v3_dot(n, dpdv)));
    vec3 m = v3_cross(U, V);
    float len = v3_length(m);
    if (!(len > 0.0f) || !isfinite(len)) return h->ns;
    m = v3_scale(m, 1.0f / len);
    return v3_dot(h->ng, m) < 0.0f ? v3_neg(m) : m;
}
