/* The ray-tracing backend: closest-hit and occlusion queries over the
 * committed scene's shapes. Embree 3 implements it (accel/embree.c). A build
 * is immutable and safe to query from any number of threads at once. */
#ifndef PN_ACCEL_ACCEL_H
#define PN_ACCEL_ACCEL_H

#include "core/error.h"
#include "scene/scene.h"

typedef struct accel accel;

typedef struct ray_hit {
    float t;
    int32_t shape;   /* index into scene.shapes */
    uint32_t prim;   /* triangle index (meshes) */
    vec2 bary;       /* barycentrics of vertices 1 and 2 (meshes) */
} ray_hit;

/* Builds the acceleration structure over s (which must outlive it: sphere
 * data is read from it). `device` is the backend's device from
 * accel_device_create. */
pn_status accel_build(void *device, const scene *s, accel **out, errbuf *err);
void accel_free(accel *a);

/* Brings a build up to date after the geometry of some shapes moved
 * (moved[i] non-zero for shape i: mesh vertices, or a sphere's centre or
 * radius) while every mesh kept its faces: the moved meshes' vertices are
 * copied again and the hierarchy refit rather than rebuilt. The first refit
 * turns the build into a two-level one (each shape's hierarchy built once,
 * then refit); hits are the same triangles' up to which of two equally near
 * primitives a ray reports. Not thread safe with queries on a. */
pn_status accel_refit(accel *a, const scene *s, const uint8_t *moved, errbuf *err);

/* A backend device (one per context). */
pn_status accel_device_create(void **device, errbuf *err);
void accel_device_free(void *device);

/* Nearest hit along o + t d for t in (tmin, tmax); d need not be unit. */
bool accel_intersect(const accel *a, vec3 o, vec3 d, float tmin, float tmax, ray_hit *out);
/* True when anything lies along o + t d for t in (tmin, tmax). */
bool accel_occluded(const accel *a, vec3 o, vec3 d, float tmin, float tmax);

#endif
