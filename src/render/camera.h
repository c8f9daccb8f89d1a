/* The sensors as Mitsuba 3 defines them: `perspective` (a pinhole),
 * `thinlens` (a pinhole's film seen through a lens disk of radius
 * aperture_radius in the camera's z = 0 plane, focused on the plane
 * z = focus_distance) and `orthographic` (parallel rays along +z from the
 * near plane over [-1, 1] x [-1/aspect, 1/aspect] of camera space, scaled
 * by to_world). Camera space looks along +z with +y up and +x to the left,
 * so film x grows to the right and film y downward. Film coordinates are in
 * pixels, (0, 0) the top-left corner of the image. */
#ifndef PN_RENDER_CAMERA_H
#define PN_RENDER_CAMERA_H

#include "math/warp.h"
#include "scene/scene.h"

typedef struct camera {
    sensor_kind kind;        /* a thinlens without aperture is held as a perspective camera */
    mat4 to_world, to_local;
    vec3 origin;             /* to_world's translation: the pinhole, the lens centre */
    vec3 forward;            /* unit viewing axis in world space (to_world's +z) */
    float tan_x, tan_y;      /* projective: half-extent of the image plane at z = 1;
                                orthographic: half-extent of the film in camera space */
    float near_clip, far_clip;
    float aperture, focus;   /* thinlens: lens radius, depth of the plane in focus */
    float film_area;         /* orthographic: world area of the film, perpendicular to the rays */
    float inv_w, inv_h;
    float W, H;
} camera;

/* Converts the sensor's fov and fov_axis into half-extents at unit depth
 * (the orthographic film: 1 and 1 / aspect, as Mitsuba). */
static inline camera camera_make(const sensor *s)
{
    camera c;
    c.kind = s->kind;
    c.to_world = s->to_world;
    if (!mat4_inverse(s->to_world, &c.to_local)) c.to_local = mat4_identity();
    c.origin = mat4_point(s->to_world, v3s(0.0f));
    c.forward = v3_normalize(mat4_vector(s->to_world, v3(0.0f, 0.0f, 1.0f)));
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
    c.aperture = 0.0f;
    c.focus = 0.0f;
    c.film_area = 0.0f;
    switch (s->kind) {
    case SENSOR_PERSPECTIVE: break;
    case SENSOR_THINLENS:
        /* without an aperture every ray leaves the lens centre */
        if (s->aperture_radius > 0.0f) {
            c.aperture = s->aperture_radius;
            c.focus = s->focus_distance;
        } else {
            c.kind = SENSOR_PERSPECTIVE;
        }
        break;
    case SENSOR_ORTHOGRAPHIC: {
        c.tan_x = 1.0f;
        c.tan_y = 1.0f / aspect;
        /* the film spans 2 tan_x column 0 by 2 tan_y column 1 of to_world;
         * seen along the rays its area is that parallelogram's projection */
        vec3 cx = mat4_vector(s->to_world, v3(1.0f, 0.0f, 0.0f)), cy = mat4_vector(s->to_world, v3(0.0f, 1.0f, 0.0f));
        c.film_area = 4.0f * c.tan_x * c.tan_y * fabsf(v3_dot(v3_cross(cx, cy), c.forward));
        break;
    }
    case SENSOR_KIND_COUNT: break;
    }
    c.near_clip = s->near_clip;
    c.far_clip = s->far_clip;
    c.W = (float)s->width;
    c.H = (float)s->height;
    c.inv_w = 1.0f / (float)s->width;
    c.inv_h = 1.0f / (float)s->height;
    return c;
}

/* The lens point for lens sample u in [0, 1)^2, in camera space: uniform
 * on a thinlens' disk (Mitsuba's concentric map), the origin otherwise. */
static inline vec3 camera_lens_point(const camera *c, vec2 u)
{
    if (c->kind != SENSOR_THINLENS) return v3s(0.0f);
    vec2 a = square_to_uniform_disk_concentric(u);
    return v3(c->aperture * a.x, c->aperture * a.y, 0.0f);
}

/* Whether a camera ray needs a lens sample (camera_ray's `lens`). */
static inline bool camera_has_lens(const camera *c) { return c->kind == SENSOR_THINLENS; }

/* World-space ray through film position (fx, fy): origin *o, unit direction
 * *d and the clip interval along it; lens in [0, 1)^2 picks the lens point
 * of a thinlens (uniform on its disk, Mitsuba's concentric map) and is
 * ignored by the others. */
static inline void camera_ray(const camera *c, float fx, float fy, vec2 lens, vec3 *o, vec3 *d, float *tmin,
                              float *tmax)
{
    float x = -(2.0f * fx * c->inv_w - 1.0f) * c->tan_x, y = -(2.0f * fy * c->inv_h - 1.0f) * c->tan_y;
    switch (c->kind) {
    case SENSOR_PERSPECTIVE: {
        vec3 dl = v3(x, y, 1.0f);
        float len = v3_length(dl);
        *o = c->origin;
        *d = v3_normalize(mat4_vector(c->to_world, dl));
        /* clip planes are at camera-space depths near and far */
        *tmin = c->near_clip * len;
        *tmax = c->far_clip * len;
        return;
    }
    case SENSOR_THINLENS: {
        /* from the lens point toward the film position's point on the plane in focus */
        vec3 al = camera_lens_point(c, lens);
        vec3 dl = v3_normalize(v3_sub(v3(x * c->focus, y * c->focus, c->focus), al));
        *o = mat4_point(c->to_world, al);
        *d = v3_normalize(mat4_vector(c->to_world, dl));
        *tmin = c->near_clip / dl.z;
        *tmax = c->far_clip / dl.z;
        return;
    }
    case SENSOR_ORTHOGRAPHIC:
        /* from the near plane along +z, for far - near (Mitsuba's maxt) */
        *o = mat4_point(c->to_world, v3(x, y, c->near_clip));
        *d = c->forward;
        *tmin = 0.0f;
        *tmax = c->far_clip - c->near_clip;
        return;
    case SENSOR_KIND_COUNT: break;
    }
    *o = c->origin;
    *d = c->forward;
    *tmin = *tmax = 0.0f;
}

/* Film position of camera-space (x, y) on the unit-depth image plane
 * (orthographic: on the film). */
static inline void camera_film(const camera *c, float x, float y, float *fx, float *fy)
{
    *fx = (1.0f - x / c->tan_x) * 0.5f / c->inv_w;
    *fy = (1.0f - y / c->tan_y) * 0.5f / c->inv_h;
}

/* Film position of the camera ray that leaves camera-space lens point al
 * and passes world point p: through the pinhole (al = 0), through al toward
 * the point of the plane in focus that the film position sees (thinlens),
 * or along the axis (orthographic, al unused). False when p lies outside
 * the clip range (before the near plane, beyond the far one, behind). */
static inline bool camera_project_lens(const camera *c, vec3 al, vec3 p, float *fx, float *fy)
{
    vec3 l = mat4_point(c->to_local, p);
    if (!(l.z >= c->near_clip) || !(l.z <= c->far_clip)) return false;
    switch (c->kind) {
    case SENSOR_PERSPECTIVE: camera_film(c, l.x / l.z, l.y / l.z, fx, fy); return true;
    case SENSOR_THINLENS: {
        /* the ray's point on the plane in focus, seen through the lens centre */
        vec3 w = v3_sub(l, al);
        float k = c->focus / w.z;
        camera_film(c, (al.x + w.x * k) / c->focus, (al.y + w.y * k) / c->focus, fx, fy);
        return true;
    }
    case SENSOR_ORTHOGRAPHIC: camera_film(c, l.x, l.y, fx, fy); return true;
    case SENSOR_KIND_COUNT: break;
    }
    return false;
}

/* Film position of world point p as the pinhole (a thinlens: its lens
 * centre) or the orthographic camera sees it; false outside the clip range. */
static inline bool camera_project(const camera *c, vec3 p, float *fx, float *fy)
{
    return camera_project_lens(c, v3s(0.0f), p, fx, fy);
}

/* Where the camera ray from lens point al (camera space) that sees world
 * point p starts: the pinhole or lens point, or for an orthographic camera
 * the point of the near plane in front of p. */
static inline vec3 camera_eye(const camera *c, vec3 al, vec3 p)
{
    if (c->kind != SENSOR_ORTHOGRAPHIC) return mat4_point(c->to_world, al);
    vec3 l = mat4_point(c->to_local, p);
    return mat4_point(c->to_world, v3(l.x, l.y, c->near_clip));
}

/* Where that ray enters the clip range, as a distance from camera_eye
 * along the unit direction d (the near plane; 0 for an orthographic eye,
 * which lies on it). */
static inline float camera_near_t(const camera *c, vec3 d)
{
    if (c->kind == SENSOR_ORTHOGRAPHIC) return 0.0f;
    float cz = v3_dot(d, c->forward);
    return cz > 0.0f ? c->near_clip / cz : INFINITY;
}

/* Whether the film position lies on the image. */
static inline bool camera_on_film(const camera *c, float fx, float fy)
{
    return fx >= 0.0f && fy >= 0.0f && fx < c->W && fy < c->H;
}

/* A connection from world point x to the sensor (the importance side of a
 * path), u the lens sample: the sensor point *y that the segment x -> y
 * reaches (the pinhole, the lens point, the near-plane point in front of
 * x), the film position it lands on, and the factor *G such that the
 * importance arriving at x from y, per unit area at x and per unit of film
 * measure (pixels), is G |n_x . w| (w the unit direction toward y):
 *     projective: G = W H / (4 tan_x tan_y) / (r^2 cos^3 theta), r = |y - x|,
 *                 theta between w and the axis (a thinlens' lens pdf
 *                 1 / (pi a^2) cancels its importance's 1 / (pi a^2));
 *     orthographic: G = W H / film_area (parallel rays: no distance).
 * False when the camera does not see x (outside the clip range or off the
 * film). */
static inline bool camera_connect(const camera *c, vec3 x, vec2 u, vec3 *y, float *fx, float *fy, float *G)
{
    vec3 al = camera_lens_point(c, u);
    if (!camera_project_lens(c, al, x, fx, fy) || !camera_on_film(c, *fx, *fy)) return false;
    *y = camera_eye(c, al, x);
    if (c->kind == SENSOR_ORTHOGRAPHIC) {
        if (!(v3_length(v3_sub(x, *y)) <= c->far_clip - c->near_clip)) return false;
        *G = c->W * c->H / c->film_area;
    } else {
        vec3 w = v3_sub(mat4_point(c->to_local, x), al);
        float dist = v3_length(w);
        if (!(dist > 0.0f)) return false;
        float ct = w.z / dist;
        *G = c->W * c->H / (4.0f * c->tan_x * c->tan_y) / (dist * dist * ct * ct * ct);
    }
    return isfinite(*G) && *G > 0.0f;
}

/* |det[dpi/dt, dpi/dn]| at world point x of the film projection pi of the
 * rays from camera-space lens point al (camera_project_lens), for world
 * vectors t and n. For a projective camera pi is, up to a constant, the
 * central projection from al (the plane in focus and the film are
 * parallel); for an orthographic one, linear. */
static inline float camera_film_jacobian(const camera *c, vec3 al, vec3 x, vec3 t, vec3 n)
{
    vec3 X = v3_sub(mat4_point(c->to_local, x), al), tc = mat4_vector(c->to_local, t), nc = mat4_vector(c->to_local, n);
    float kx = -c->W / (2.0f * c->tan_x), ky = -c->H / (2.0f * c->tan_y);
    if (c->kind == SENSOR_ORTHOGRAPHIC) return fabsf(kx * ky * (tc.x * nc.y - nc.x * tc.y));
    float z2 = X.z * X.z;
    float a = kx * (tc.x * X.z - X.x * tc.z) / z2, b = kx * (nc.x * X.z - X.x * nc.z) / z2;
    float cc = ky * (tc.y * X.z - X.y * tc.z) / z2, d = ky * (nc.y * X.z - X.y * nc.z) / z2;
    return fabsf(a * d - b * cc);
}

#endif
