/* Mitsuba's grid volume files (.vol, version 3), as its sdfgrid reads them:
 * "VOL", the version byte 3, then little-endian int32 encoding (1: float32,
 * the only one read), int32 xres, yres, zres, int32 channel count, six
 * float32 of a bounding box (unused by sdfgrid: its grid spans [0, 1]^3),
 * and xres * yres * zres * channels float32 values, x fastest, then y,
 * then z, channels innermost. */
#ifndef PN_IO_VOL_IO_H
#define PN_IO_VOL_IO_H

#include "core/error.h"
#include "scene/scene.h"

/* The largest volume file read. */
#define PN_MAX_VOL_FILE_BYTES ((size_t)2 << 30)

/* Reads a one-channel grid into out->grid and out->grid_res. Errors name the
 * file: PN_ERROR_IO (cannot read), PN_ERROR_PARSE (not a version-3 VOL file,
 * an encoding other than float32, a channel count other than 1, a side
 * below 2 or above SDF_MAX_RES, a size that does not match the header, a
 * value that is not finite), PN_ERROR_OUT_OF_MEMORY. */
pn_status vol_read_grid(const char *path, shape *out, errbuf *err);

#endif
