#include "render/film.h"

#include <math.h>

rfilter rfilter_make(const sensor *s)
{
    rfilter f;
    f.kind = s->rfilter;
    f.stddev = s->rfilter_stddev;
    f.offset = 0.0f;
    switch (f.kind) {
    case RFILTER_BOX: f.radius = 0.5f; break;
    case RFILTER_TENT: f.radius = 1.0f; break;
    case RFILTER_GAUSSIAN:
        /* Mitsuba: radius 4 sigma, shifted down so that it reaches zero there */
        f.radius = 4.0f * f.stddev;
        f.offset = expf(-0.5f * 16.0f);
        break;
    case RFILTER_KIND_COUNT: f.radius = 0.5f; break;
    }
    if (f.radius > 7.5f) f.radius = 7.5f; /* splat buffers hold 16 taps per axis */
    return f;
}

float rfilter_eval(const rfilter *f, float x)
{
    float ax = fabsf(x);
    switch (f->kind) {
    case RFILTER_BOX: return ax <= 0.5f ? 1.0f : 0.0f;
    case RFILTER_TENT: return fmaxf(0.0f, 1.0f - ax);
    case RFILTER_GAUSSIAN: {
        float s = f->stddev;
        return fmaxf(0.0f, expf(-0.5f * x * x / (s * s)) - f->offset);
    }
    case RFILTER_KIND_COUNT: break;
    }
    return 0.0f;
}

int rfilter_border(const rfilter *f)
{
    if (f->kind == RFILTER_BOX) return 0;
    return (int)ceilf(f->radius - 0.5f);
}
