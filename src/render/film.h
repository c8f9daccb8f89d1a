/* Film reconstruction (Mitsuba's hdrfilm): each sample is splatted onto the
 * pixels within the filter radius with weight f(dx) f(dy), and a pixel's value
 * is sum(w L) / sum(w). Splats go into per-tile blocks that are merged in tile
 * order, so the image does not depend on which thread rendered which tile. */
#ifndef PN_RENDER_FILM_H
#define PN_RENDER_FILM_H

#include "scene/scene.h"

typedef struct rfilter {
    rfilter_kind kind;
    float radius;
    float stddev;
    float offset;   /* gaussian: value at the radius, subtracted so f(radius) = 0 */
} rfilter;

rfilter rfilter_make(const sensor *s);
float rfilter_eval(const rfilter *f, float x);

/* A block of (r, g, b, weight) accumulators covering pixels [x0, x0 + w) x [y0, y0 + h). */
typedef struct film_block {
    int x0, y0, w, h;
    float *data;
} film_block;

/* The pixels a sample at film position (fx, fy) reaches and its filter
 * weight in each: the filter is separable, so the footprint is the columns
 * [x0, x0 + nx) and rows [y0, y0 + ny) with weights wx, wy (the box filter:
 * the sample's own pixel, weight 1). A pixel's weight is wx * wy and may be
 * zero at the filter's edge; pixels may lie outside the image. Every pass
 * (film splats, boundary splats, adjoint lookups) reads it from here. */
typedef struct footprint {
    int x0, y0, nx, ny;
    float wx[16], wy[16];
} footprint;

static inline void film_footprint(const rfilter *f, float fx, float fy, footprint *fp)
{
    if (f->kind == RFILTER_BOX) {
        fp->x0 = (int)floorf(fx);
        fp->y0 = (int)floorf(fy);
        fp->nx = fp->ny = 1;
        fp->wx[0] = fp->wy[0] = 1.0f;
        return;
    }
    int xa = (int)ceilf(fx - 0.5f - f->radius), xb = (int)floorf(fx - 0.5f + f->radius);
    int ya = (int)ceilf(fy - 0.5f - f->radius), yb = (int)floorf(fy - 0.5f + f->radius);
    if (xb - xa >= 16) xb = xa + 15;
    if (yb - ya >= 16) yb = ya + 15;
    fp->x0 = xa;
    fp->y0 = ya;
    fp->nx = xb - xa + 1;
    fp->ny = yb - ya + 1;
    for (int x = xa; x <= xb; ++x) fp->wx[x - xa] = rfilter_eval(f, (float)x + 0.5f - fx);
    for (int y = ya; y <= yb; ++y) fp->wy[y - ya] = rfilter_eval(f, (float)y + 0.5f - fy);
}

/* The pixels of fp inside a W x H image whose weight is positive: their
 * indices y * W + x into idx and weights into w (room for 256), rows then
 * columns in increasing order. Returns their number. */
static inline int footprint_pixels(const footprint *fp, uint32_t W, uint32_t H, size_t *idx, float *w)
{
    int n = 0;
    for (int j = 0; j < fp->ny; ++j) {
        int y = fp->y0 + j;
        if (y < 0 || y >= (int)H) continue;
        for (int i = 0; i < fp->nx; ++i) {
            int x = fp->x0 + i;
            float wi = fp->wy[j] * fp->wx[i];
            if (x < 0 || x >= (int)W || !(wi > 0.0f)) continue;
            idx[n] = (size_t)y * W + (size_t)x;
            w[n++] = wi;
        }
    }
    return n;
}

/* Adds L at film position (fx, fy) to the block. */
static inline void film_block_splat(film_block *b, const rfilter *f, float fx, float fy, vec3 L)
{
    footprint fp;
    film_footprint(f, fx, fy, &fp);
    for (int j = 0; j < fp.ny; ++j) {
        int by = fp.y0 + j - b->y0;
        if (by < 0 || by >= b->h) continue;
        for (int i = 0; i < fp.nx; ++i) {
            int bx = fp.x0 + i - b->x0;
            if (bx < 0 || bx >= b->w) continue;
            float w = fp.wx[i] * fp.wy[j];
            if (!(w > 0.0f)) continue;
            float *p = b->data + 4 * ((size_t)by * (size_t)b->w + (size_t)bx);
            p[0] += w * L.x;
            p[1] += w * L.y;
            p[2] += w * L.z;
            p[3] += w;
        }
    }
}

/* Pixels beyond a sample's own pixel that its splat can reach. */
int rfilter_border(const rfilter *f);

#endif
