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

/* Adds L at film position (fx, fy) to the block, for image size (W, H). */
static inline void film_block_splat(film_block *b, const rfilter *f, float fx, float fy, vec3 L)
{
    if (f->kind == RFILTER_BOX) {
        int x = (int)floorf(fx) - b->x0, y = (int)floorf(fy) - b->y0;
        if (x < 0 || y < 0 || x >= b->w || y >= b->h) return;
        float *p = b->data + 4 * ((size_t)y * (size_t)b->w + (size_t)x);
        p[0] += L.x;
        p[1] += L.y;
        p[2] += L.z;
        p[3] += 1.0f;
        return;
    }
    int xa = (int)ceilf(fx - 0.5f - f->radius), xb = (int)floorf(fx - 0.5f + f->radius);
    int ya = (int)ceilf(fy - 0.5f - f->radius), yb = (int)floorf(fy - 0.5f + f->radius);
    float wx[16], wy[16];
    if (xb - xa >= 16) xb = xa + 15;
    if (yb - ya >= 16) yb = ya + 15;
    for (int x = xa; x <= xb; ++x) wx[x - xa] = rfilter_eval(f, (float)x + 0.5f - fx);
    for (int y = ya; y <= yb; ++y) wy[y - ya] = rfilter_eval(f, (float)y + 0.5f - fy);
    for (int y = ya; y <= yb; ++y) {
        int by = y - b->y0;
        if (by < 0 || by >= b->h) continue;
        for (int x = xa; x <= xb; ++x) {
            int bx = x - b->x0;
            if (bx < 0 || bx >= b->w) continue;
            float w = wx[x - xa] * wy[y - ya];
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
