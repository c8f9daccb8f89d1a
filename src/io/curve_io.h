/* Mitsuba 3's curve files (bsplinecurve, linearcurve): one control point
 * `x y z radius` per line, curves separated by one or more blank lines. */
#ifndef PN_IO_CURVE_IO_H
#define PN_IO_CURVE_IO_H

#include "core/error.h"
#include "scene/scene.h"

/* The largest curve file read. */
#define PN_MAX_CURVE_FILE_BYTES ((size_t)1 << 30)

/* Reads the curves of `path` into out's curve arrays (control_points,
 * segments, curve_first and their counts) in the file's own coordinates;
 * the caller applies to_world to the positions (never to the radii, as in
 * Mitsuba). Each curve needs at least min_points control points (4 for
 * B-splines: a curve of n points has n - 3 segments; 2 for linear curves:
 * n - 1 segments). Memory is bounded by the file's size: the control points
 * are counted before anything is allocated. Errors name the file and line:
 * PN_ERROR_IO (cannot read), PN_ERROR_PARSE (a line that is not four finite
 * numbers, a negative radius, a line over 1024 characters, a curve with too
 * few points, no control point at all), PN_ERROR_OUT_OF_MEMORY. */
pn_status curve_read_file(const char *path, uint32_t min_points, shape *out, errbuf *err);

#endif
