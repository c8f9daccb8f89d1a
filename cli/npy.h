/* NumPy .npy arrays of floats for the command line: tangents read from
 * files, gradients written per parameter. Version 1-3 headers; data
 * little-endian float32 ('<f4') or float64 ('<f8', converted to float32 on
 * reading), C order. */
#ifndef PN_CLI_NPY_H
#define PN_CLI_NPY_H

#include <stddef.h>
#include <stdint.h>

/* Reads every element of the array in `path`, whatever its shape, into a
 * malloc'd float array (*data, *count elements). Returns 0, or -1 with a
 * message naming the file in err. */
int npy_read_floats(const char *path, float **data, size_t *count, char *err, size_t errlen);

/* Writes `data` as a float32 array of the given shape (ndim 1 to 4; the
 * product of shape is the element count). Returns 0, or -1 with a message. */
int npy_write_floats(const char *path, const float *data, const uint64_t *shape, int ndim, char *err,
                     size_t errlen);

#endif
