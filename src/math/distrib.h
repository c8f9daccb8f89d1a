/* Discrete 1-D distributions over n bins (a normalised CDF) and the piecewise-
 * constant 2-D distribution built from them (marginal rows, conditional
 * columns). Storage is owned by the caller-visible struct; see distrib.c. */
#ifndef PN_MATH_DISTRIB_H
#define PN_MATH_DISTRIB_H

#include <stdbool.h>
#include <stdint.h>

typedef struct distrib1d {
    uint32_t n;
    float *cdf;    /* n + 1 entries, cdf[0] = 0, cdf[n] = 1 */
    float *pmf;    /* n entries */
    double sum;    /* sum of the unnormalised weights */
} distrib1d;

/* Builds from n non-negative weights (non-finite and negative weights count as
 * zero). Returns false on allocation failure or when every weight is zero. */
bool distrib1d_init(distrib1d *d, const float *w, uint32_t n);
void distrib1d_free(distrib1d *d);
/* Picks a bin for u in [0,1); *u_remap receives u rescaled to [0,1) inside it. */
uint32_t distrib1d_sample(const distrib1d *d, float u, float *u_remap);

typedef struct distrib2d {
    uint32_t w, h;
    distrib1d marginal;   /* over rows (h) */
    distrib1d *rows;      /* h conditionals over columns (w) */
} distrib2d;

/* Weights are row-major, w * h. Continuous density over [0,1]^2. Returns
 * false on allocation failure (of any row's distribution too) or when every
 * weight is zero; a row of zeros alone is never sampled. */
bool distrib2d_init(distrib2d *d, const float *wts, uint32_t w, uint32_t h);
void distrib2d_free(distrib2d *d);
/* Samples a point in [0,1)^2 and returns its density w.r.t. area on [0,1]^2. */
float distrib2d_sample(const distrib2d *d, float u0, float u1, float *x, float *y);
float distrib2d_pdf(const distrib2d *d, float x, float y);

#endif
