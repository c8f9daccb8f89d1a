/* Perspective pinhole camera (Mitsuba's `perspective`): camera space looks
 * along +z with +y up and +x to the left, so film x grows to the right and
 * film y downward. Film coordinates are in pixels, (0, 0) the top-left
 * corner of the image. */
#ifndef PN_RENDER_CAMERA_H
#define PN_RENDER_CAMERA_H

#include "scene/scene.h"

typedef struct camera {
    mat4 to_world, to_local;
    vec3 origin;
    float tan_x, tan_y;      /* half-extent of the image plane at z = 1 */
    float near_clip, far_clip;
    float inv_w, inv_h;
} camera;

/* Converts the sensor's fov and fov_axis into half-extents at unit depth. */
static inline camera camera_make(const sensor *s)
{
    camera c;
    c.to_world = s->to_world;
    if (!mat4_inverse(s->to_world, &c.to_local)) c.to_local = mat4_identity();
    c.origin = mat4_point(s->to_world, v3s(0.0f));
    float aspect = (float)s->width / (float)s->height;
    float t = tanf(0.5f * s->fov * (PN_PI / 180.0f));
    char axis = s->fov_axis;
    if (axis == 's') axis = aspect > 1.0f ? 'y' : 'x';
    if (axis == 'l') axis = aspect > 1.0f ? 'x' : 'y';
    switch (axis) {
    case 'y':
        c.tan_y = t;
        c.tan_x = t * aspect;
        break;
    case 'd': {
        float diag = sqrtf(1.0f + aspect * aspect);
        c.tan_x = t * aspect / diag;
        c.tan_y = t / diag;
        break;
    }
    default:
        c.tan_x = t;
        c.tan_y = t / aspect;
        break;
    }
    c.near_clip = s->near_clip;
    c.far_clip = s->far_clip;
    c.inv_w = 1.0f / (float)s->width;
    c.inv_h = 1.0f / (float)s->height;
    return c;
}

/* World-space ray through film position (fx, fy): unit direction *d and the
 * clip interval along it. */
static inline void camera_ray(const camera *c, float fx, float fy, vec3 *d, float *tmin, float *tmax)
{
    vec3 dl = v3(-(2.0f * fx * c->inv_w - 1.0f) * c->tan_x, -(2.0f * fy * c->inv_h - 1.0f) * c->tan_y, 1.0f);
    float len = v3_length(dl);
    *d = v3_normalize(mat4_vector(c->to_world, dl));
    /* clip planes are at camera-space depths near and far */
    *tmin = c->near_clip * len;
    *tmax = c->far_clip * len;
}

/* Film position of world point p (the inverse of camera_ray); false when p is
 * behind the camera. */
static inline bool camera_project(const camera *c, vec3 p, float *fx, float *fy)
{
    vec3 l = mat4_point(c->to_local, p);
    if (!(l.z > 0.0f)) return false;
    float x = l.x / l.z, y = l.y / l.z;
    *fx = (1.0f - x / c->tan_x) * 0.5f / c->inv_w;
    *fy = (1.0f - y / c->tan_y) * 0.5f / c->inv_h;
    return true;
}

#endif
