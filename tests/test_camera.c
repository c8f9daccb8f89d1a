/* The sensors' geometry (render/camera.h) for the perspective, thinlens and
 * orthographic cameras: camera rays and the projection through a lens
 * point invert each other, the film Jacobian of the primary boundary term
 * against central finite differences of that projection, and the
 * importance of a connection to the sensor (G |n . w|) against the film
 * area that a small patch at the connected point covers. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "math/rng.h"
#include "render/camera.h"

/* A camera of kind k on a 40 x 30 film, looking at the origin from
 * (1, -3, 2) (rotation: a right-handed frame whose +z points at the origin;
 * orthographic: scaled by (1.7, 1.7, 1) first, a view 3.4 wide). */
static camera make(sensor_kind k)
{
    sensor s;
    sensor_set_defaults(&s);
    s.kind = k;
    s.width = 40;
    s.height = 30;
    s.fov = 35.0f;
    s.fov_axis = 'x';
    s.aperture_radius = 0.2f;
    s.focus_distance = 2.5f;
    s.near_clip = 0.3f;
    vec3 o = v3(1.0f, -3.0f, 2.0f), z = v3_normalize(v3_neg(o));
    vec3 x = v3_normalize(v3_cross(v3(0.0f, 0.0f, 1.0f), z)), y = v3_cross(z, x);
    float sc = k == SENSOR_ORTHOGRAPHIC ? 1.7f : 1.0f;
    mat4 m = mat4_identity();
    for (int r = 0; r < 3; ++r) {
        m.m[r][0] = sc * v3_get(x, r);
        m.m[r][1] = sc * v3_get(y, r);
        m.m[r][2] = v3_get(z, r);
        m.m[r][3] = v3_get(o, r);
    }
    s.to_world = m;
    return camera_make(&s);
}

static const sensor_kind kinds[3] = {SENSOR_PERSPECTIVE, SENSOR_THINLENS, SENSOR_ORTHOGRAPHIC};

/* A ray through a film position, followed to any depth, projects back onto
 * that position through its own lens point; it starts where camera_eye
 * says, on the near plane for the clipped cameras' tmin. */
static void rays_and_projection_invert(void **state)
{
    (void)state;
    rng r = rng_make(1, 2, 3, 4);
    for (int k = 0; k < 3; ++k) {
        camera c = make(kinds[k]);
        for (int i = 0; i < 200; ++i) {
            float fx = 40.0f * rng_next_float(&r), fy = 30.0f * rng_next_float(&r);
            vec2 u = v2(rng_next_float(&r), rng_next_float(&r));
            vec3 o, d;
            float tmin, tmax;
            camera_ray(&c, fx, fy, u, &o, &d, &tmin, &tmax);
            assert_true(fabsf(v3_length(d) - 1.0f) < 1e-5f);
            vec3 al = camera_lens_point(&c, u);
            float t = tmin + (1.0f + 4.0f * rng_next_float(&r));
            vec3 p = v3_fma(o, d, t);
            float gx = -1.0f, gy = -1.0f;
            assert_true(camera_project_lens(&c, al, p, &gx, &gy));
            assert_true(fabsf(gx - fx) < 2e-3f && fabsf(gy - fy) < 2e-3f);
            vec3 e = camera_eye(&c, al, p);
            assert_true(v3_length(v3_sub(e, o)) < 1e-4f);
            /* the clip range starts on the near plane */
            vec3 near_p = mat4_point(c.to_local, v3_fma(o, d, tmin));
            assert_true(fabsf(near_p.z - 0.3f) < 1e-4f);
            assert_true(fabsf(camera_near_t(&c, d) - tmin) < 1e-4f * (1.0f + tmin));
        }
    }
}

/* Film position of p through al (the projection must succeed). */
static vec2 film_at(const camera *c, vec3 al, vec3 p)
{
    float fx = 0.0f, fy = 0.0f;
    assert_true(camera_project_lens(c, al, p, &fx, &fy));
    return v2(fx, fy);
}

/* |det[dpi/da, dpi/db]| by central differences (step h). */
static double fd_det(const camera *c, vec3 al, vec3 x, vec3 a, vec3 b, float h)
{
    vec2 pa = film_at(c, al, v3_fma(x, a, h)), ma = film_at(c, al, v3_fma(x, a, -h));
    vec2 pb = film_at(c, al, v3_fma(x, b, h)), mb = film_at(c, al, v3_fma(x, b, -h));
    double h2 = 2.0 * (double)h;
    double ax = ((double)pa.x - (double)ma.x) / h2, ay = ((double)pa.y - (double)ma.y) / h2;
    double bx = ((double)pb.x - (double)mb.x) / h2, by = ((double)pb.y - (double)mb.y) / h2;
    return fabs(ax * by - ay * bx);
}

/* Points in view: near the origin, within the film for every lens point. */
static vec3 point_in_view(rng *r)
{
    return v3(0.8f * (rng_next_float(r) - 0.5f), 0.8f * (rng_next_float(r) - 0.5f), 0.8f * (rng_next_float(r) - 0.5f));
}

static vec3 random_dir(rng *r)
{
    return v3_normalize(v3(rng_next_float(r) - 0.5f, rng_next_float(r) - 0.5f, rng_next_float(r) - 0.5f));
}

/* camera_film_jacobian against differences of camera_project_lens along
 * two world vectors (float rounding of the film position, ~1e-5 pixel,
 * over a step of 1e-3 gives ~1e-2 pixel per unit against Jacobians of 100
 * to 1000 square pixels per square unit: 1e-3 relative). */
static void film_jacobian_matches_differences(void **state)
{
    (void)state;
    rng r = rng_make(5, 6, 7, 8);
    for (int k = 0; k < 3; ++k) {
        camera c = make(kinds[k]);
        for (int i = 0; i < 200; ++i) {
            vec3 x = point_in_view(&r), t = random_dir(&r), n = random_dir(&r);
            vec3 al = camera_lens_point(&c, v2(rng_next_float(&r), rng_next_float(&r)));
            double J = (double)camera_film_jacobian(&c, al, x, t, n), F = fd_det(&c, al, x, t, n, 1e-3f);
            if (fabs(J - F) > 2e-3 * (fabs(F) + 10.0)) {
                print_error("kind %d: J %g, differences %g\n", k, J, F);
                fail();
            }
        }
    }
}

/* The importance of a connection, G |n . w| per unit area at x, is the
 * film area (pixels) per unit area of the surface through x with normal n,
 * seen through the connection's lens point: |det| of the film mapping over
 * two orthonormal tangents of that surface. */
static void connection_importance_is_the_film_area(void **state)
{
    (void)state;
    rng r = rng_make(9, 10, 11, 12);
    for (int k = 0; k < 3; ++k) {
        camera c = make(kinds[k]);
        int checked = 0;
        for (int i = 0; i < 300; ++i) {
            vec3 x = point_in_view(&r), n = random_dir(&r);
            vec2 u = v2(rng_next_float(&r), rng_next_float(&r));
            vec3 y;
            float fx, fy, G;
            if (!camera_connect(&c, x, u, &y, &fx, &fy, &G)) continue;
            vec3 al = camera_lens_point(&c, u);
            vec2 f = film_at(&c, al, x);
            assert_true(fabsf(f.x - fx) < 1e-3f && fabsf(f.y - fy) < 1e-3f);
            assert_true(v3_length(v3_sub(y, camera_eye(&c, al, x))) < 1e-5f);
            vec3 w = v3_normalize(v3_sub(y, x));
            frame fr = frame_from_normal(n);
            double K = (double)G * fabs((double)v3_dot(n, w)), F = fd_det(&c, al, x, fr.s, fr.t, 1e-3f);
            if (fabs(K - F) > 2e-3 * (F + 10.0)) {
                print_error("kind %d: G |n.w| %g, film area %g\n", k, K, F);
                fail();
            }
            ++checked;
        }
        assert_true(checked > 250);
    }
}

/* A thinlens without aperture is held as the pinhole. */
static void zero_aperture(void **state)
{
    (void)state;
    sensor s;
    sensor_set_defaults(&s);
    s.kind = SENSOR_THINLENS;
    s.aperture_radius = 0.0f;
    camera c = camera_make(&s);
    assert_int_equal(c.kind, SENSOR_PERSPECTIVE);
    assert_false(camera_has_lens(&c));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(rays_and_projection_invert),
        cmocka_unit_test(film_jacobian_matches_differences),
        cmocka_unit_test(connection_importance_is_the_film_area),
        cmocka_unit_test(zero_aperture),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
