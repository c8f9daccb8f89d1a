/* Triangle meshes: area distribution, uniform area sampling, and hit
 * construction from barycentrics (position from the vertices, not o + t d, so
 * that hit points lie on the triangle to float precision). */
#include <stdlib.h>

#include "math/warp.h"
#include "shapes/kinds.h"

static vec3 vtx(const float *a, uint32_t i) { return v3(a[3 * i], a[3 * i + 1], a[3 * i + 2]); }

bool mesh_commit(shape *sh)
{
    distrib1d_free(&sh->area_distrib);
    free(sh->face_normals_cache);
    sh->face_normals_cache = NULL;
    sh->area = 0.0f;
    sh->has_derived = true;
    if (sh->face_count == 0) return false;
    float *areas = malloc(sizeof(float) * sh->face_count);
    sh->face_normals_cache = malloc(sizeof(float) * 3u * sh->face_count);
    if (!areas || !sh->face_normals_cache) {
        free(areas);
        free(sh->face_normals_cache);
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
    bool ok = distrib1d_init(&sh->area_distrib, areas, sh->face_count);
    free(areas);
    free(sh->derived_normals);
    sh->derived_normals = NULL;
    if (!sh->normals && !sh->face_normals) ok = mesh_compute_vertex_normals(sh) && ok;
    return ok;
}

/* Angle-weighted vertex normals (Thuermer and Wuethrich 1998), the rule
 * Mitsuba applies to meshes without stored normals. Computed on the mesh's
 * own (possibly split) vertices, as Mitsuba does, in double precision. */
bool mesh_compute_vertex_normals(shape *sh)
{
    double *acc = calloc((size_t)sh->vertex_count * 3u, sizeof(double));
    sh->derived_normals = malloc(sizeof(float) * 3u * sh->vertex_count);
    if (!acc || !sh->derived_normals) {
        free(acc);
        free(sh->derived_normals);
        sh->derived_normals = NULL;
        return false;
    }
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
    for (uint32_t v = 0; v < sh->vertex_count; ++v) {
        double *a = acc + 3u * v;
        double l = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        for (int k = 0; k < 3; ++k) sh->derived_normals[3u * v + (uint32_t)k] = l > 0.0 ? (float)(a[k] / l) : 0.0f;
    }
    free(acc);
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
