/* Curve files as Mitsuba 3's bsplinecurve and linearcurve plugins read them
 * (src/shapes/bsplinecurve.cpp there): a control point per line, blank lines
 * between curves. Stricter than Mitsuba where it would read past a mistake:
 * a line must hold exactly four numbers and a radius must not be negative. */
#include "io/curve_io.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/file.h"

#define MAX_LINE 1024u

static bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

/* The end of the line starting at p (its '\n' or the end of the text). */
static const char *line_end(const char *p, const char *end)
{
    const char *q = memchr(p, '\n', (size_t)(end - p));
    return q ? q : end;
}

static bool line_is_empty(const char *p, const char *eol)
{
    while (p < eol && is_blank(*p)) ++p;
    return p == eol;
}

/* Parses the four numbers of a control point line [p, eol) (eol is a '\n'
 * or the text's NUL, so strtof stops there). */
static pn_status parse_point(const char *path, unsigned line, const char *p, const char *eol, float v[4],
                             errbuf *err)
{
    for (int k = 0; k < 4; ++k) {
        while (p < eol && is_blank(*p)) ++p;
        if (p == eol)
            return pn_error(err, PN_ERROR_PARSE, "%s:%u: expected 4 numbers (x y z radius), found %d", path, line, k);
        char *e;
        float x = strtof(p, &e);
        if (e == p || (e < eol && !is_blank(*e)))
            return pn_error(err, PN_ERROR_PARSE, "%s:%u: malformed number '%.*s'", path, line,
                            (int)((size_t)(eol - p) < 32 ? (size_t)(eol - p) : 32), p);
        if (!isfinite(x)) return pn_error(err, PN_ERROR_PARSE, "%s:%u: non-finite number", path, line);
        v[k] = x;
        p = e;
    }
    if (!line_is_empty(p, eol))
        return pn_error(err, PN_ERROR_PARSE, "%s:%u: more than 4 numbers on a control point line (x y z radius)",
                        path, line);
    if (v[3] < 0.0f) return pn_error(err, PN_ERROR_PARSE, "%s:%u: negative radius %g", path, line, (double)v[3]);
    return PN_OK;
}

/* Ends the curve whose points are [first, n) (n - first is 0 or at least
 * min_points): appends its segments. */
static void finish_curve(uint32_t first, uint32_t n, uint32_t min_points, shape *out)
{
    if (n == first) return;
    out->curve_first[out->curve_count++] = out->segment_count;
    for (uint32_t i = first; i + min_points <= n; ++i) out->segments[out->segment_count++] = i;
}

/* The error of a curve of too few points, starting at `line`. */
static pn_status short_curve(const char *path, unsigned line, uint32_t got, uint32_t min_points, errbuf *err)
{
    return pn_error(err, PN_ERROR_PARSE, "%s:%u: the curve starting here has %u control point%s (at least %u)", path,
                    line, got, got == 1 ? "" : "s", min_points);
}

pn_status curve_read_file(const char *path, uint32_t min_points, shape *out, errbuf *err)
{
    char *text;
    size_t size;
    pn_status st = file_read_all(path, "curve file", PN_MAX_CURVE_FILE_BYTES, &text, &size, err);
    if (st != PN_OK) return st;
    const char *end = text + size;
    /* first pass: line lengths, and the count of control points */
    size_t points = 0;
    unsigned line = 1;
    for (const char *p = text; p < end; ++line) {
        const char *eol = line_end(p, end);
        if ((size_t)(eol - p) > MAX_LINE) {
            mem_free(text);
            return pn_error(err, PN_ERROR_PARSE, "%s:%u: line longer than %u characters", path, line, MAX_LINE);
        }
        if (!line_is_empty(p, eol)) ++points;
        p = eol + 1;
    }
    if (points == 0) {
        mem_free(text);
        return pn_error(err, PN_ERROR_PARSE, "%s: no control points (an empty curve file)", path);
    }
    if (points > (size_t)(UINT32_MAX / 4u) - 1u) {
        mem_free(text);
        return pn_error(err, PN_ERROR_PARSE, "%s: too many control points (%zu)", path, points);
    }
    out->control_points = mem_malloc(4 * points * sizeof(float));
    out->segments = mem_malloc(points * sizeof(uint32_t));
    out->curve_first = mem_malloc((points + 1) * sizeof(uint32_t));
    if (!out->control_points || !out->segments || !out->curve_first) {
        mem_free(text);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the %zu control points of %s", points, path);
    }
    out->cp_count = out->segment_count = out->curve_count = 0;
    /* second pass: the points, curve by curve */
    uint32_t first = 0, n = 0;
    unsigned first_line = 0;
    line = 1;
    for (const char *p = text; p < end && st == PN_OK; ++line) {
        const char *eol = line_end(p, end);
        if (line_is_empty(p, eol)) {
            if (n > first && n - first < min_points) st = short_curve(path, first_line, n - first, min_points, err);
            else finish_curve(first, n, min_points, out);
            first = n;
        } else {
            if (n == first) first_line = line;
            st = parse_point(path, line, p, eol, out->control_points + 4 * (size_t)n, err);
            ++n;
        }
        p = eol + 1;
    }
    if (st == PN_OK && n > first && n - first < min_points) st = short_curve(path, first_line, n - first, min_points, err);
    if (st == PN_OK) finish_curve(first, n, min_points, out);
    out->cp_count = n;
    out->curve_first[out->curve_count] = out->segment_count;
    mem_free(text);
    return st;
}
