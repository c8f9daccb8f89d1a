/* Image files: reading and writing float RGB images by file extension.
 * EXR through OpenEXR's C core library, PNG/JPEG/HDR through stb, PFM and NPY
 * by our own small code. */
#ifndef PN_CORE_IMAGE_H
#define PN_CORE_IMAGE_H

#include <stdint.h>

#include "core/error.h"

typedef struct image {
    uint32_t width, height, channels; /* channels: 1, 3 (or 4 when read with keep_alpha) */
    float *data;                      /* width * height * channels, row-major, top row first; malloc'd */
} image;

/* Reads path into *out as linear float. 8-bit formats (PNG, JPEG) are
 * decoded from sRGB unless raw is true. Single-channel images keep one
 * channel; RGBA drops alpha (channels = 3). Errors name the file. */
pn_status image_read(const char *path, bool raw, image *out, errbuf *err);
/* Writes by extension: .exr (float32), .png (sRGB-encoded, 8-bit, clamped),
 * .pfm, .npy (float32, shape H x W x C, or H x W when C == 1). */
pn_status image_write(const char *path, const image *img, errbuf *err);
void image_free(image *img);

#endif
