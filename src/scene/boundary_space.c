/* The scene level of the boundary sample space: shapes concatenated along
 * u.x by weight, each shape's own map inside its slab (shapes/). */
#include "scene/boundary_space.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"

void boundary_space_free(boundary_space *bs)
{
    for (uint32_t i = 0; i < bs->count; ++i) shape_bspace_free(&bs->shapes[i]);
    mem_free(bs->shapes);
    mem_free(bs->cdf);
    memset(bs, 0, sizeof *bs);
}

pn_status boundary_space_build(boundary_space *bs, const scene *s, errbuf *err)
{
    memset(bs, 0, sizeof *bs);
    bs->shapes = mem_calloc(s->shape_count ? s->shape_count : 1u, sizeof *bs->shapes);
    if (!bs->shapes) return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "boundary space: out of memory");
    double *w = mem_malloc((s->shape_count ? s->shape_count : 1u) * sizeof *w);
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
        pn_status st = shape_bspace_build(bsh, sh, &wi, err);
        if (st != PN_OK) {
            mem_free(w);
            boundary_space_free(bs);
            return st;
        }
        if (!(wi > 0.0) || !isfinite(wi)) {
            shape_bspace_free(bsh);
            continue;
        }
        w[bs->count] = wi;
        sum += wi;
        ++bs->count;
    }
    bs->cdf = mem_malloc(((size_t)bs->count + 1) * sizeof *bs->cdf);
    if (!bs->cdf) {
        mem_free(w);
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
    mem_free(w);
    return PN_OK;
}

/* The shape along u, and u rescaled inside its slab. */
static uint32_t pick_shape(const boundary_space *bs, float u, float *rem)
{
    uint32_t lo = 0, hi = bs->count;
    while (lo + 1 < hi) {
        uint32_t mid = (lo + hi) / 2;
        if (bs->cdf[mid] <= u) lo = mid; else hi = mid;
    }
    float width = bs->cdf[lo + 1] - bs->cdf[lo];
    *rem = bspace_clamp_u(width > 0.0f ? (u - bs->cdf[lo]) / width : 0.5f);
    return lo;
}

void boundary_sample_eval(const boundary_space *bs, const scene *s, float u0, float u1, float u2, bdir_mode mode,
                          bsample *out)
{
    memset(out, 0, sizeof *out);
    out->shape = PN_NONE;
    if (bs->count == 0) return;
    u0 = bspace_clamp_u(u0);
    u1 = bspace_clamp_u(u1);
    u2 = bspace_clamp_u(u2);
    float us;
    uint32_t k = pick_shape(bs, u0, &us);
    const bshape *bsh = &bs->shapes[k];
    out->shape = bsh->shape;
    out->bshape = k;
    out->kind = bsh->kind;
    shape_bspace_sample(&s->shapes[bsh->shape], bsh, us, u1, u2, mode, out);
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

bool boundary_sample_invert(const boundary_space *bs, const scene *s, const bsample *smp, bdir_mode mode, float u[3])
{
    uint32_t k;
    if (!find_bshape(bs, smp, &k)) return false;
    const bshape *bsh = &bs->shapes[k];
    vec3 d = v3_normalize(smp->d);
    if (v3_is_zero(d) || !v3_is_finite(d) || !v3_is_finite(smp->xb)) return false;
    float us = 0.0f;
    if (!shape_bspace_invert(&s->shapes[bsh->shape], bsh, smp, d, mode, &us, u)) return false;
    u[0] = bspace_clamp_u(bspace_unscale(bs->cdf[k], bs->cdf[k + 1], us));
    return true;
}

float boundary_sample_pdf(const boundary_space *bs, const scene *s, const bsample *smp, bdir_mode mode)
{
    uint32_t k;
    if (!find_bshape(bs, smp, &k)) return 0.0f;
    const bshape *bsh = &bs->shapes[k];
    vec3 d = v3_normalize(smp->d);
    if (v3_is_zero(d) || !v3_is_finite(d)) return 0.0f;
    return shape_bspace_pdf(&s->shapes[bsh->shape], bsh, smp, d, mode);
}
