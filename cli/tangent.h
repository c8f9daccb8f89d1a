/* Tangent directions for `penumbra fd` and `penumbra forward`: the
 * --tangent argument turned into one float per float of the parameter. */
#ifndef PN_CLI_TANGENT_H
#define PN_CLI_TANGENT_H

#include <stddef.h>
#include <stdint.h>

/* Parses `spec` for a parameter of `size` floats and public kind `kind`
 * ("positions", "point", "rgb", ...) whose current values are `values`:
 *   translate:x,y,z  positions, point: every 3-vector moves by (x, y, z)
 *   scale:s          positions, point: (v - c) * s with c the mean of the
 *                    3-vectors (a lone point has tangent 0)
 *                    (control_points, 4 floats per point: both move the
 *                    positions x, y, z and leave the radii)
 *   r,g,b            rgb, point, texels: every 3-vector gets (r, g, b)
 *   a number         every float gets it
 *   FILE.npy         exactly `size` float32 (or float64) values, any shape
 * On success *out is a malloc'd array of `size` floats and 0 is returned;
 * otherwise a message goes into err and the return is 2 for bad syntax or a
 * spec that does not fit the parameter, 1 when the file cannot be read. */
int tangent_parse(const char *spec, const char *kind, uint32_t size, const float *values, float **out, char *err,
                  size_t errlen);

#endif
