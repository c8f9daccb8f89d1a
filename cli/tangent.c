/* --tangent parsing: the few forms a user types by hand, plus .npy files for
 * everything else. */
#include "tangent.h"

#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "npy.h"

#if defined(__GNUC__)
__attribute__((format(printf, 4, 5)))
#endif
static int failf(int rc, char *err, size_t errlen, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
    return rc;
}

/* Parses exactly `n` comma-separated finite numbers filling all of s. */
static int parse_numbers(const char *s, float *v, int n)
{
    const char *p = s;
    for (int i = 0; i < n; ++i) {
        while (isspace((unsigned char)*p)) ++p;
        if (!*p) return 0;
        char *end;
        double x = strtod(p, &end);
        if (end == p || !isfinite(x) || fabs(x) > 3.0e38) return 0;
        v[i] = (float)x;
        p = end;
        while (isspace((unsigned char)*p)) ++p;
        if (i + 1 < n) {
            if (*p != ',') return 0;
            ++p;
        }
    }
    return *p == 0;
}

static int ends_with_npy(const char *s)
{
    size_t n = strlen(s);
    if (n < 4) return 0;
    const char *e = s + n - 4;
    return e[0] == '.' && tolower((unsigned char)e[1]) == 'n' && tolower((unsigned char)e[2]) == 'p' &&
           tolower((unsigned char)e[3]) == 'y';
}

static int is_kind(const char *kind, const char *a, const char *b)
{
    return strcmp(kind, a) == 0 || (b && strcmp(kind, b) == 0);
}

int tangent_parse(const char *spec, const char *kind, uint32_t size, const float *values, float **out, char *err,
                  size_t errlen)
{
    *out = NULL;
    if (!spec || !*spec) return failf(2, err, errlen, "empty --tangent");
    if (size == 0) return failf(2, err, errlen, "the parameter has no values");
    float *t = calloc(size, sizeof *t);
    if (!t) return failf(1, err, errlen, "out of memory for a tangent of %u floats", size);
    int rc = 0;
    float v[3];
    /* curve control points: 4 floats each (x, y, z, radius); the forms that
     * move positions leave the radii */
    bool cp = is_kind(kind, "control_points", NULL) && size % 4 == 0;
    uint32_t stride = cp ? 4u : 3u;
    if (strncmp(spec, "translate:", 10) == 0) {
        if (!cp && (!is_kind(kind, "positions", "point") || size % 3))
            rc = failf(2, err, errlen, "translate: applies to positions and points, not to a %s parameter", kind);
        else if (!parse_numbers(spec + 10, v, 3))
            rc = failf(2, err, errlen, "cannot parse '%s': expected translate:x,y,z with three finite numbers", spec);
        else
            for (uint32_t i = 0; i < size; ++i) t[i] = i % stride < 3 ? v[i % stride] : 0.0f;
    } else if (strncmp(spec, "scale:", 6) == 0) {
        if (!cp && (!is_kind(kind, "positions", "point") || size % 3)) {
            rc = failf(2, err, errlen, "scale: applies to positions and points, not to a %s parameter", kind);
        } else if (!parse_numbers(spec + 6, v, 1)) {
            rc = failf(2, err, errlen, "cannot parse '%s': expected scale:s with one finite number", spec);
        } else {
            /* d/ds of c + (1 + s) (p - c) at s = 0, scaled: the motion of
             * scaling about the vertices' mean c */
            double c[3] = {0.0, 0.0, 0.0};
            uint32_t m = size / stride;
            for (uint32_t i = 0; i < size; ++i)
                if (i % stride < 3) c[i % stride] += (double)values[i];
            for (int k = 0; k < 3; ++k) c[k] /= (double)m;
            for (uint32_t i = 0; i < size; ++i)
                t[i] = i % stride < 3 ? (float)(((double)values[i] - c[i % stride]) * (double)v[0]) : 0.0f;
        }
    } else if (ends_with_npy(spec)) {
        float *data = NULL;
        size_t n = 0;
        if (npy_read_floats(spec, &data, &n, err, errlen) != 0) {
            rc = 1;
        } else if (n != size) {
            rc = failf(2, err, errlen, "'%s' holds %zu values but the parameter has %u", spec, n, size);
        } else {
            for (size_t i = 0; i < n && !rc; ++i)
                if (!isfinite(data[i])) rc = failf(2, err, errlen, "'%s': value %zu is not finite", spec, i);
            if (!rc) memcpy(t, data, size * sizeof *t);
        }
        free(data);
    } else if (strchr(spec, ',')) {
        if (!is_kind(kind, "rgb", "point") && !is_kind(kind, "texels", NULL))
            rc = failf(2, err, errlen,
                       "r,g,b applies to rgb, point and texel parameters, not to %s (for positions use translate:x,y,z)",
                       kind);
        else if (!parse_numbers(spec, v, 3))
            rc = failf(2, err, errlen, "cannot parse '%s': expected r,g,b with three finite numbers", spec);
        else
            for (uint32_t i = 0; i < size; ++i) t[i] = v[i % 3];
    } else if (parse_numbers(spec, v, 1)) {
        for (uint32_t i = 0; i < size; ++i) t[i] = v[0];
    } else {
        rc = failf(2, err, errlen,
                   "cannot parse --tangent '%s': expected translate:x,y,z, scale:s, a number, r,g,b or FILE.npy", spec);
    }
    if (rc) {
        free(t);
        return rc;
    }
    *out = t;
    return 0;
}
