/* Image files: reading and writing float RGB images by file extension.
 * EXR through OpenEXR's C core library, PNG/JPEG/HDR through stb, PFM and NPY
 * by our own small code. */
#ifndef PN_CORE_IMAGE_H
#define PN_CORE_IMAGE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "core/error.h"

typedef struct image {
    uint32_t width, height, channels; /* 1 or 3 from image_read; image_write also takes 4 */
    float *data;                      /* width * height * channels, row-major, top row first; malloc'd */
} image;

/* Size limits for every format: width and height in [1, PN_IMAGE_MAX_DIM] and
 * at most PN_IMAGE_MAX_PIXELS pixels, so that a corrupt header cannot make us
 * allocate gigabytes. */
#define PN_IMAGE_MAX_DIM 65536u
#define PN_IMAGE_MAX_PIXELS (1u << 28)

/* Reads path into *out as linear float. The format is chosen by extension
 * (case-insensitive): .exr, .pfm, .npy, .png, .jpg/.jpeg, .hdr. 8-bit and
 * 16-bit formats (PNG, JPEG) are decoded from sRGB (exact sRGB curve) unless raw
 * is true. Single-channel images keep one channel; RGBA drops alpha
 * (channels = 3). EXR: channels R, G, B (or Y alone), HALF/FLOAT/UINT, scanline
 * or tiled (first level), first part; the data window becomes the image.
 * NPY: '<f4' or '<f8', C order, shape (H, W) or (H, W, C), C in {1, 3, 4}.
 * Errors (out->data is NULL): PN_ERROR_IO "cannot open 'path': reason",
 * PN_ERROR_PARSE for corrupt or oversized files, PN_ERROR_UNSUPPORTED for an
 * unknown extension or a valid file outside the subset. Messages name the file.
 * Thread-safe, except that stb's failure-reason text may be shared. */
pn_status image_read(const char *path, bool raw, image *out, errbuf *err);
/* A caller's bound on the pixels of an image read: checked from the file's
 * header, before the image is decoded or allocated. `what` ends the message
 * "'path': a WxH image exceeds <what>" (NULL: "the size allowed"). */
typedef struct image_limit {
    uint64_t max_pixels;
    const char *what;
} image_limit;
/* image_read within `lim` (NULL: only the limits above); a larger image is
 * PN_ERROR_SCENE. */
pn_status image_read_limited(const char *path, bool raw, const image_limit *lim, image *out, errbuf *err);
/* Writes by extension: .exr (float32, ZIP; RGB, Y for 1 channel, RGBA for 4),
 * .png (sRGB-encoded, 8-bit, clamped; gray/RGB/RGBA with alpha stored linearly),
 * .pfm (1 or 3 channels, little-endian), .npy (float32, shape H x W x C, or
 * H x W when C == 1). Unknown extension -> PN_ERROR_UNSUPPORTED. */
pn_status image_write(const char *path, const image *img, errbuf *err);
void image_free(image *img);

/* Linear -> sRGB 8-bit, one byte per float: clamp to [0, 1], NaN -> 0, exact
 * sRGB curve, round to nearest. n is the number of floats. */
void image_to_srgb8(const float *rgb, size_t n, unsigned char *out);
/* sRGB-encoded value in [0, 1] -> linear (exact sRGB curve). */
float image_srgb_to_linear(float c);

/* Writes a w x h PNG of a derivative image rgb (3 floats per pixel): the mean
 * x of each pixel's three channels is mapped through a symmetric diverging
 * colour map, blue (59, 76, 192) at x = -range, white at 0, red (180, 4, 38) at
 * +range, interpolated in CIELAB from white to each end (smooth, like
 * Moreland's "coolwarm"); values beyond the range are clamped; NaN pixels are
 * black. range <= 0 (or non-finite) means the largest finite |x| in the image
 * (1 if the image is all zero). */
pn_status image_write_diverging_png(const char *path, uint32_t w, uint32_t h, const float *rgb,
                                    float range, errbuf *err);
/* The colour map of image_write_diverging_png: t in [-1, 1] -> sRGB bytes. */
void image_diverging_color(float t, unsigned char out[3]);

/* ---- internal, shared by image.c and image_exr.c ---------------------- */
/* Checks w x h x c against the size limits and allocates out->data
 * (uninitialised). Errors name path. */
pn_status image_alloc(image *out, uint32_t w, uint32_t h, uint32_t c, const char *path,
                      errbuf *err);
pn_status image_read_exr(const char *path, const image_limit *lim, image *out, errbuf *err);
pn_status image_write_exr(const char *path, const image *img, errbuf *err);

#endif
