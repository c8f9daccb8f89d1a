/* Tabulated 1-D and 2-D distributions (see math/distrib.h). */
#include "math/distrib.h"

#include <math.h>
#include <stdlib.h>

#include "core/alloc.h"

bool distrib1d_init(distrib1d *d, const float *w, uint32_t n)
{
    d->n = n;
    d->cdf = mem_malloc(sizeof(float) * (n + 1u));
    d->pmf = mem_malloc(sizeof(float) * (n ? n : 1u));
    d->sum = 0.0;
    if (!d->cdf || !d->pmf || n == 0) {
        distrib1d_free(d);
        return false;
    }
    double acc = 0.0;
    d->cdf[0] = 0.0f;
    for (uint32_t i = 0; i < n; ++i) {
        double wi = (isfinite(w[i]) && w[i] > 0.0f) ? (double)w[i] : 0.0;
        acc += wi;
        d->cdf[i + 1] = (float)acc;
    }
    d->sum = acc;
    if (!(acc > 0.0)) {
        distrib1d_free(d);
        return false;
    }
    double prev = 0.0;
    for (uint32_t i = 0; i < n; ++i) {
        double c = (double)d->cdf[i + 1] / acc;
        d->pmf[i] = (float)(c - prev);
        prev = c;
        d->cdf[i + 1] = (float)c;
    }
    d->cdf[n] = 1.0f;
    return true;
}

void distrib1d_free(distrib1d *d)
{
    mem_free(d->cdf);
    mem_free(d->pmf);
    d->cdf = d->pmf = NULL;
    d->n = 0;
}

uint32_t distrib1d_sample(const distrib1d *d, float u, float *u_remap)
{
    /* Largest i with cdf[i] <= u, skipping empty bins. */
    uint32_t lo = 0, hi = d->n;
    while (lo + 1 < hi) {
        uint32_t mid = (lo + hi) / 2;
        if (d->cdf[mid] <= u) lo = mid; else hi = mid;
    }
    while (lo + 1 < d->n && d->pmf[lo] <= 0.0f) ++lo;
    if (u_remap) {
        float p = d->pmf[lo];
        float r = p > 0.0f ? (u - d->cdf[lo]) / p : 0.5f;
        *u_remap = r < 0.0f ? 0.0f : (r >= 1.0f ? 0x1.fffffep-1f : r);
    }
    return lo;
}

/* Whether a weight counts (distrib1d_init): finite and positive. */
static bool any_positive(const float *w, uint32_t n)
{
    for (uint32_t i = 0; i < n; ++i)
        if (isfinite(w[i]) && w[i] > 0.0f) return true;
    return false;
}

bool distrib2d_init(distrib2d *d, const float *wts, uint32_t w, uint32_t h)
{
    d->w = w;
    d->h = h;
    d->rows = mem_calloc(h ? h : 1u, sizeof(distrib1d));
    float *marg = mem_malloc(sizeof(float) * (h ? h : 1u));
    if (!d->rows || !marg || w == 0 || h == 0) {
        mem_free(marg);
        mem_free(d->rows);
        d->rows = NULL;
        return false;
    }
    for (uint32_t y = 0; y < h; ++y) {
        const float *row = wts + (size_t)y * w;
        if (distrib1d_init(&d->rows[y], row, w)) {
            marg[y] = (float)d->rows[y].sum;
        } else if (any_positive(row, w)) {
            /* out of memory, not an empty row: no distribution */
            mem_free(marg);
            distrib2d_free(d);
            return false;
        } else {
            marg[y] = 0.0f;
        }
    }
    bool ok = distrib1d_init(&d->marginal, marg, h);
    mem_free(marg);
    if (!ok) distrib2d_free(d);
    return ok;
}

void distrib2d_free(distrib2d *d)
{
    if (d->rows)
        for (uint32_t y = 0; y < d->h; ++y) distrib1d_free(&d->rows[y]);
    mem_free(d->rows);
    d->rows = NULL;
    distrib1d_free(&d->marginal);
}

float distrib2d_sample(const distrib2d *d, float u0, float u1, float *x, float *y)
{
    float ry, rx;
    uint32_t row = distrib1d_sample(&d->marginal, u1, &ry);
    uint32_t col = distrib1d_sample(&d->rows[row], u0, &rx);
    *x = ((float)col + rx) / (float)d->w;
    *y = ((float)row + ry) / (float)d->h;
    return d->marginal.pmf[row] * d->rows[row].pmf[col] * (float)d->w * (float)d->h;
}

float distrib2d_pdf(const distrib2d *d, float x, float y)
{
    int col = (int)(x * (float)d->w), row = (int)(y * (float)d->h);
    if (col < 0) col = 0;
    if (row < 0) row = 0;
    if (col >= (int)d->w) col = (int)d->w - 1;
    if (row >= (int)d->h) row = (int)d->h - 1;
    if (d->rows[row].n == 0) return 0.0f;
    return d->marginal.pmf[row] * d->rows[row].pmf[col] * (float)d->w * (float)d->h;
}
