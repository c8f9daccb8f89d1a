/* The full derivative C + P + B (continuous, primary and indirect boundary
 * terms) against central finite differences of the primal renderer with
 * common random numbers, on scenes that isolate one boundary case each, and
 * reverse mode against forward mode for the same samples. Metrics: the
 * relative RMSE of 4x4-pixel block sums (bar 0.1) and the error of the image
 * sum relative to the sum of |FD| (bar 0.05; translations make the plain sum
 * nearly cancel). Budgets were set by measurement: the values measured are
 * given beside each case. Meshes are smooth-shaded: a flat-shaded crease
 * between two visible faces is a discontinuity of shading that the boundary
 * terms (visibility silhouettes, DESIGN.md section 3) do not cover. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "penumbra/penumbra.h"

static pn_context *ctx_;

static int setup(void **state)
{
    (void)state;
    return pn_context_create(2, &ctx_) == PN_OK ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pn_context_destroy(ctx_);
    return 0;
}

typedef struct motion {
    const char *key;
    float v[3];          /* every 3-vector of the parameter moves by v */
} motion;

typedef struct result {
    double block_rmse, sum_err, adj_rel;
} result;

/* Forward (sum over the moving parameters) against FD moving all of them
 * together, and backward against forward. */
static result check(const char *xml, const motion *m, int nm, uint32_t sppc, uint32_t sppp, uint32_t sppi,
                    uint32_t fd_spp, float h)
{
    result out;
    pn_scene *sc = NULL;
    pn_status st = pn_scene_load_string(ctx_, xml, PN_TEST_DATA, NULL, 0, &sc);
    if (st != PN_OK) fprintf(stderr, "%s\n", pn_context_message(ctx_));
    assert_int_equal(st, PN_OK);
    pn_scene_info info;
    pn_scene_get_info(sc, &info);
    uint32_t W = info.width, H = info.height;
    size_t n = (size_t)W * H * 3u;
    double *fw = calloc(n, sizeof(double));
    float *img = malloc(n * sizeof(float)), *ip = malloc(n * sizeof(float)), *im = malloc(n * sizeof(float));
    float *adj = malloc(n * sizeof(float)), *img0 = malloc(n * sizeof(float));
    uint32_t idx[4];
    float *p0[4], *t[4];
    uint32_t size[4];
    pn_derivative_options o;
    memset(&o, 0, sizeof o);
    o.sppc = sppc ? sppc : PN_SPP_OFF;
    o.sppp = sppp ? sppp : PN_SPP_OFF;
    o.sppi = sppi ? sppi : PN_SPP_OFF;
    o.has_seed = 1;
    o.seed = 5;
    for (int k = 0; k < nm; ++k) {
        assert_int_equal(pn_scene_param_find(sc, m[k].key, &idx[k]), PN_OK);
        pn_param_info pi;
        pn_scene_param_info(sc, idx[k], &pi);
        size[k] = pi.size;
        p0[k] = malloc(sizeof(float) * pi.size);
        t[k] = malloc(sizeof(float) * pi.size);
        pn_scene_param_get(sc, idx[k], p0[k]);
        for (uint32_t i = 0; i < pi.size; ++i) t[k][i] = m[k].v[i % 3];
        assert_int_equal(pn_render_forward(ctx_, sc, idx[k], t[k], &o, img), PN_OK);
        if (k == 0) memcpy(img0, img, n * sizeof(float));
        pn_render_stats rs;
        pn_context_render_stats(ctx_, &rs);
        assert_int_equal(rs.nonfinite, 0);
        for (size_t i = 0; i < n; ++i) fw[i] += (double)img[i];
    }
    pn_render_options ro;
    memset(&ro, 0, sizeof ro);
    ro.spp = fd_spp;
    ro.has_seed = 1;
    ro.seed = 9;
    for (int sgn = -1; sgn <= 1; sgn += 2) {
        for (int k = 0; k < nm; ++k) {
            float *p = malloc(sizeof(float) * size[k]);
            for (uint32_t i = 0; i < size[k]; ++i) p[i] = p0[k][i] + (float)sgn * h * t[k][i];
            assert_int_equal(pn_scene_param_set(sc, idx[k], p), PN_OK);
            free(p);
        }
        assert_int_equal(pn_scene_commit(ctx_, sc), PN_OK);
        assert_int_equal(pn_render(ctx_, sc, &ro, sgn < 0 ? im : ip), PN_OK);
    }
    for (int k = 0; k < nm; ++k) pn_scene_param_set(sc, idx[k], p0[k]);
    pn_scene_commit(ctx_, sc);
    double e2 = 0.0, d2 = 0.0, sf = 0.0, sd = 0.0, sa = 0.0;
    for (uint32_t by = 0; by + 4 <= H; by += 4)
        for (uint32_t bx = 0; bx + 4 <= W; bx += 4)
            for (int c = 0; c < 3; ++c) {
                double a = 0.0, b = 0.0;
                for (uint32_t y = by; y < by + 4; ++y)
                    for (uint32_t x = bx; x < bx + 4; ++x) {
                        size_t i = 3u * ((size_t)y * W + x) + (size_t)c;
                        double fd = ((double)ip[i] - (double)im[i]) / (2.0 * (double)h);
                        a += fw[i];
                        b += fd;
                        sf += fw[i];
                        sd += fd;
                        sa += fabs(fd);
                    }
                e2 += (a - b) * (a - b);
                d2 += b * b;
            }
    out.block_rmse = sqrt(e2 / d2);
    out.sum_err = fabs(sf - sd) / sa;
    /* backward vs forward for the first parameter, same samples */
    uint64_t x = 88172645463325252ull;
    for (size_t i = 0; i < n; ++i) {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        adj[i] = (float)((double)(x >> 11) * 0x1p-53) - 0.3f;
    }
    /* the first parameter's forward image from above: same seed and scene */
    float **g = calloc(pn_scene_param_count(sc), sizeof(float *));
    g[idx[0]] = calloc(size[0], sizeof(float));
    assert_int_equal(pn_render_backward(ctx_, sc, adj, &o, g), PN_OK);
    double ia = 0.0, ib = 0.0;
    for (size_t i = 0; i < n; ++i) ia += (double)adj[i] * (double)img0[i];
    for (uint32_t i = 0; i < size[0]; ++i) ib += (double)g[idx[0]][i] * (double)t[0][i];
    out.adj_rel = fabs(ia - ib) / fabs(ia);
    fprintf(stderr, "  %-24s block rmse %.4f  sum err %.4f  fwd/bwd %.2e\n", m[0].key, out.block_rmse, out.sum_err,
            out.adj_rel);
    free(g[idx[0]]);
    free(g);
    for (int k = 0; k < nm; ++k) {
        free(p0[k]);
        free(t[k]);
    }
    free(fw);
    free(img);
    free(ip);
    free(im);
    free(adj);
    free(img0);
    pn_scene_destroy(sc);
    return out;
}

#define CAMERA(fov, origin)                                                                                  \
    "<sensor type='perspective'><float name='fov' value='" fov "'/>"                                          \
    "<transform name='to_world'><lookat origin='" origin "' target='0,0,0' up='0,1,0'/></transform>"          \
    "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/>"             \
    "<rfilter type='box'/></film></sensor>"

#define SMALL_LIGHT                                                                                          \
    "<shape type='rectangle'><transform name='to_world'><scale value='0.3'/><rotate x='1' angle='180'/>"     \
    "<translate x='0.6' z='3'/></transform><emitter type='area'><rgb name='radiance' value='20'/></emitter></shape>"

#define PLANE "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='3'/></transform><bsdf type='diffuse'/></shape>"

/* Primary silhouettes: a smooth mesh translating over a constant
 * background (measured block RMSE 0.051). */
static void primary_mesh(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "40", "0,0,4")
        "<emitter type='constant'><rgb name='radiance' value='1'/></emitter>"
        "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"
        "<transform name='to_world'><scale value='0.6'/></transform>"
        "<bsdf type='diffuse'><rgb name='reflectance' value='0.2'/></bsdf></shape></scene>";
    motion m = {"ball.vertex_positions", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 64, 64, 64, 1024, 0.005f);
    assert_true(r.block_rmse < 0.1 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

/* Two glowing sheets with a gap (sheets_with_a_gap): square A of radiance
 * 2 translated by (0, Y, ZA), and rectangle B of radiance 0.5 whose left
 * edge lies 1e-4 right of A's right edge, at depth ZB (2e-4 behind A). */
#define GLOWING_SHEETS(Y, ZA, ZB)                                                                            \
    "<shape type='rectangle' id='a'><transform name='to_world'><scale value='0.5'/>"                       \
    "<translate y='" Y "' z='" ZA "'/></transform><bsdf type='diffuse'><rgb name='reflectance' value='0'/></bsdf>" \
    "<emitter type='area'><rgb name='radiance' value='2'/></emitter></shape>"                              \
    "<shape type='rectangle' id='b'><transform name='to_world'><scale x='0.49995' y='0.45' z='1'/>"         \
    "<translate x='1.00005' y='" Y "' z='" ZB "'/></transform>"                                              \
    "<bsdf type='diffuse'><rgb name='reflectance' value='0'/></bsdf>"                                       \
    "<emitter type='area'><rgb name='radiance' value='0.5'/></emitter></shape>"

/* both sheets of a two-sheet test translate along x */
static const motion sheets_move[2] = {{"a.vertex_positions", {1.0f, 0.0f, 0.0f}},
                                      {"b.vertex_positions", {1.0f, 0.0f, 0.0f}}};

/* Two sheets a hair apart, as a smooth mesh folds near edge-on: square A,
 * and behind it by 2e-4 a smaller square B whose left and right edges lie
 * 1e-4 (a thousandth of a pixel) inside A's, both moving right. B is hidden:
 * only A's edges count. The earlier visibility test, toward the background
 * ray's start a boundary epsilon (1.5e-4 here) beside x_b, stepped over A's
 * edge and counted B's edges as visible too: twice the derivative. */
static void sheets_a_hair_apart(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "40", "0,0,4")
        "<emitter type='constant'><rgb name='radiance' value='1'/></emitter>"
        "<shape type='rectangle' id='a'><transform name='to_world'><scale value='0.5'/></transform>"
        "<bsdf type='diffuse'><rgb name='reflectance' value='0.2'/></bsdf></shape>"
        "<shape type='rectangle' id='b'><transform name='to_world'><scale x='0.4999' y='0.45' z='1'/>"
        "<translate z='-2e-4'/></transform>"
        "<bsdf type='diffuse'><rgb name='reflectance' value='0.2'/></bsdf></shape></scene>";
    result r = check(xml, sheets_move, 2, 16, 256, 16, 1024, 0.005f);
    assert_true(r.block_rmse < 0.1 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

/* Two glowing sheets a hair apart with a gap: square A (radiance 2), and
 * behind it by 2e-4 a rectangle B (radiance 0.5) whose left edge lies 1e-4
 * (a thousandth of a pixel) to the right of A's right edge, both moving
 * right. Behind A's right edge and in front of B's left edge is the gap,
 * dark: the combined outline moves rigidly, so finite differences see
 * 2 - 0.5 along it at any step. A background ray started a boundary epsilon
 * (1.5e-4 here) beside x_b and 2 epsilon toward the camera starts beside
 * B's left edge in front of A and sees A (and beside A's edge, B): twice
 * the derivative there. */
static void sheets_with_a_gap(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "40", "0,0,4")
        GLOWING_SHEETS("0", "0", "-2e-4") "</scene>";
    result r = check(xml, sheets_move, 2, 16, 256, 16, 1024, 0.005f);
    assert_true(r.block_rmse < 0.1 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

/* The same two sheets seen from the shadow's side: between a small light
 * and a plane, square A and, 2e-4 nearer the light, a smaller rectangle B
 * whose left and right edges lie 1e-4 inside A's, both moving right. From
 * the plane B's edges are hidden behind A: only A's edges cast the shadow's
 * outline. The sensor-side ray, when it started beside x_b toward the
 * plane, passed outside A and counted B's edges as well (measured 0.77;
 * 0.081 after, 0.032 at 32768 indirect and 65536 FD spp, the rest the
 * FD step's spread at an edge 0.07 pixel from a border). */
static void sheets_casting_a_shadow(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='rectangle' id='a'><transform name='to_world'><scale value='0.25'/><translate x='0.3' z='1.2'/>"
        "</transform><bsdf type='diffuse'/></shape>"
        "<shape type='rectangle' id='b'><transform name='to_world'><scale x='0.2499' y='0.2' z='1'/>"
        "<translate x='0.3' z='1.2002'/></transform><bsdf type='diffuse'/></shape>" PLANE "</scene>";
    result r = check(xml, sheets_move, 2, 256, 256, 4096, 4096, 0.005f);
    assert_true(r.block_rmse < 0.1 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

/* Shadows: an analytic sphere and a mesh sphere moving between a small area
 * light and a diffuse plane (measured 0.018 and 0.026 with the default
 * projective grid, 0.044 and 0.076 unguided). */
static void shadow_occluders(void **state)
{
    (void)state;
    static const char sphere[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='sphere' id='ball'><point name='center' x='0.3' y='0' z='1.2'/><float name='radius' value='0.25'/>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    motion m = {"ball.center", {1.0f, 0.0f, 0.0f}};
    result r = check(sphere, &m, 1, 256, 256, 4096, 4096, 0.005f);
    assert_true(r.block_rmse < 0.1 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
    static const char mesh[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"
        "<transform name='to_world'><scale value='0.25'/><translate x='0.3' z='1.2'/></transform>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    motion mm = {"ball.vertex_positions", {1.0f, 0.0f, 0.0f}};
    r = check(mesh, &mm, 1, 256, 256, 1024, 2048, 0.005f);
    assert_true(r.block_rmse < 0.1 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

/* An emissive occluder, so that L_fg is not zero: its shadow on the plane
 * and its own silhouette (measured 0.042). */
static void emissive_occluder(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='sphere' id='ball'><point name='center' x='0.3' y='0' z='1.2'/><float name='radius' value='0.25'/>"
        "<bsdf type='diffuse'/><emitter type='area'><rgb name='radiance' value='3'/></emitter></shape>" PLANE "</scene>";
    motion m = {"ball.center", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 256, 256, 1024, 2048, 0.005f);
    assert_true(r.block_rmse < 0.1 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

/* A receiver moving along its normal under a static occluder: the static
 * occluder's silhouette moves relative to the receiver (v = n_b . -xdot_a),
 * and the light's edges bound a solid angle that grows as the receiver
 * approaches (measured 0.034 with the projective grid; 0.28 unguided at
 * this budget). */
static void receiver_under_static_occluder(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"
        "<transform name='to_world'><scale value='0.25'/><translate x='0.3' z='1.2'/></transform>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    motion m = {"plane.vertex_positions", {0.0f, 0.0f, 1.0f}};
    result r = check(xml, &m, 1, 256, 256, 2048, 4096, 0.005f);
    assert_true(r.block_rmse < 0.1 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

/* Occluder and receiver moving together toward the light: the shadow's
 * edges move relative to the receiver, and so do the light's own edges as
 * seen from it (measured 0.018; 0.060 unguided). */
static void occluder_and_receiver_together(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='sphere' id='ball'><point name='center' x='0.3' y='0' z='1.2'/><float name='radius' value='0.25'/>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    motion m[2] = {{"ball.center", {0.0f, 0.0f, 1.0f}}, {"plane.vertex_positions", {0.0f, 0.0f, 1.0f}}};
    result r = check(xml, m, 2, 256, 256, 8192, 4096, 0.005f);
    assert_true(r.block_rmse < 0.1 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

/* The paper's test setup: a sphere in front of a uniform area emitter, seen
 * directly and reflected in a near-mirror floor (GGX alpha = 0.005),
 * translating sideways: its reflected silhouette is the hard indirect case
 * that projective sampling exists for (measured 0.028 against FD at 8192
 * spp; unguided, 0.94 at this budget). */
static void near_mirror_reflection(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='3'/></integrator>"
        "<sensor type='perspective'><float name='fov' value='40'/><transform name='to_world'>"
        "<lookat origin='0,1.6,4.5' target='0,0.45,-0.6' up='0,1,0'/></transform>"
        "<film type='hdrfilm'><integer name='width' value='48'/><integer name='height' value='32'/><rfilter type='box'/></film></sensor>"
        "<shape type='sphere' id='ball'><point name='center' x='0' y='0.9' z='-0.6'/><float name='radius' value='0.5'/>"
        "<bsdf type='diffuse'/></shape>"
        "<shape type='rectangle' id='floor'><transform name='to_world'><rotate x='1' angle='-90'/><scale x='4' y='1' z='4'/>"
        "</transform><bsdf type='roughconductor'><string name='distribution' value='ggx'/><float name='alpha' value='0.005'/></bsdf></shape>"
        "<shape type='rectangle'><transform name='to_world'><scale x='3.5' y='1.5' z='1'/><translate y='1.5' z='-3'/></transform>"
        "<emitter type='area'><rgb name='radiance' value='1'/></emitter></shape></scene>";
    motion m = {"ball.center", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 256, 256, 2048, 4096, 0.005f);
    assert_true(r.block_rmse < 0.1 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

/* The two glowing sheets of sheets_with_a_gap standing on the near-mirror
 * floor, seen directly and in the floor: the indirect term's background
 * ray, when it started a boundary epsilon beside x_b and 2 epsilon toward
 * the sensor side, saw the sheet in front of the gap instead of the gap
 * (measured 0.27). */
static void sheets_with_a_gap_in_a_mirror(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='3'/></integrator>"
        "<sensor type='perspective'><float name='fov' value='40'/><transform name='to_world'>"
        "<lookat origin='0,1.6,4.5' target='0,0.45,-0.6' up='0,1,0'/></transform>"
        "<film type='hdrfilm'><integer name='width' value='48'/><integer name='height' value='32'/><rfilter type='box'/></film></sensor>"
        "<shape type='rectangle' id='floor'><transform name='to_world'><rotate x='1' angle='-90'/><scale x='4' y='1' z='4'/>"
        "</transform><bsdf type='roughconductor'><string name='distribution' value='ggx'/><float name='alpha' value='0.005'/></bsdf></shape>"
        GLOWING_SHEETS("0.9", "-0.6", "-0.6002") "</scene>";
    result r = check(xml, sheets_move, 2, 16, 256, 1024, 1024, 0.005f);
    assert_true(r.block_rmse < 0.1 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

/* Spot (UV seams: split vertices that the welded topology joins back) under
 * an environment map, translating: silhouettes and self-shadowing, and no
 * spurious contributions along the seams (measured 0.076 against FD at
 * 8192 spp, whose own noise against FD at 4096 spp is 0.052). Skipped
 * without the shared data folder. */
static void spot_under_envmap(void **state)
{
    (void)state;
    FILE *f = fopen(PN_SHARED_DATA "/meshes/spot_triangulated.obj", "rb");
    if (!f) skip();
    fclose(f);
    /* a smooth environment: two lobes of different colours */
    enum { W = 64, H = 32 };
    static float env[W * H * 3];
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            double u = (x + 0.5) / W, v = (y + 0.5) / H, pi2 = 6.283185307179586;
            float *p = env + 3 * (y * W + x);
            p[0] = (float)(1.0 + 0.8 * sin(pi2 * u) * sin(0.5 * pi2 * v));
            p[1] = (float)(1.0 + 0.5 * cos(pi2 * u));
            p[2] = (float)(0.8 + 0.6 * cos(0.5 * pi2 * v));
        }
    char path[256], xml[2048];
    snprintf(path, sizeof path, "/tmp/pn_boundary_env_%d.exr", (int)getpid());
    assert_int_equal(pn_image_write(ctx_, path, W, H, 3, env), PN_OK);
    snprintf(xml, sizeof xml,
             "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"
             "<sensor type='perspective'><float name='fov' value='35'/><transform name='to_world'>"
             "<lookat origin='2.2,0.6,2.2' target='0,0.1,0' up='0,1,0'/></transform>"
             "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/>"
             "<rfilter type='box'/></film></sensor>"
             "<emitter type='envmap'><string name='filename' value='%s'/></emitter>"
             "<shape type='obj' id='spot'><string name='filename' value='%s/meshes/spot_triangulated.obj'/>"
             "<bsdf type='diffuse'/></shape></scene>",
             path, PN_SHARED_DATA);
    motion m = {"spot.vertex_positions", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 512, 256, 8192, 8192, 0.003f);
    remove(path);
    assert_true(r.block_rmse < 0.1 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

/* A self-shadowing right angle: a wall standing on a floor, moving along
 * its normal toward a small area light. Its bottom edge lies on the floor
 * (rays must not start beneath it), it casts a shadow that starts at the
 * contact, and its lit face brightens as the light's edges sweep (measured
 * 0.027; 0.079 unguided). */
static void right_angle(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"
        "<sensor type='perspective'><float name='fov' value='40'/><transform name='to_world'>"
        "<lookat origin='2.5,-2.5,3' target='0,0,0.3' up='0,0,1'/></transform>"
        "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/><rfilter type='box'/></film></sensor>"
        "<shape type='rectangle'><transform name='to_world'><scale value='0.3'/><rotate y='1' angle='-120'/>"
        "<translate x='2' y='0.3' z='1.5'/></transform><emitter type='area'><rgb name='radiance' value='30'/></emitter></shape>"
        "<shape type='rectangle' id='floor'><transform name='to_world'><scale value='2'/></transform><bsdf type='diffuse'/></shape>"
        "<shape type='rectangle' id='wall'><transform name='to_world'><scale x='1' y='0.6' z='1'/><rotate y='1' angle='90'/>"
        "<translate z='1'/></transform><bsdf type='twosided'><bsdf type='diffuse'/></bsdf></shape></scene>";
    motion m = {"wall.vertex_positions", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 256, 256, 8192, 8192, 0.005f);
    assert_true(r.block_rmse < 0.1 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

/* Sums of the indirect term over the left and right image halves for
 * SEEDS seeds with each guiding method in `methods` (bits: 1 uniform grid,
 * 2 projective grid, 4 octree; set through the scene's defines guiding and
 * proj), and the check that every guided mean agrees with the unguided one
 * within 4 combined standard errors. */
static void check_means_agree(const char *xml, const char *key, uint32_t W, uint32_t H, uint32_t sppi, unsigned methods)
{
    static const char *const guiding[4] = {"none", "grid", "grid", "octree"};
    static const char *const proj[4] = {"false", "false", "true", "true"};
    static const char *const names[4] = {"unguided", "uniform grid", "projective grid", "octree"};
    enum { SEEDS = 8 };
    double mean[4][2] = {{0.0}}, se[4][2] = {{0.0}};
    float *img = malloc((size_t)W * H * 3 * sizeof(float));
    for (int g = 0; g < 4; ++g) {
        if (g > 0 && !(methods & (1u << (g - 1)))) continue;
        pn_define defs[2] = {{"guiding", guiding[g]}, {"proj", proj[g]}};
        pn_scene *sc = NULL;
        assert_int_equal(pn_scene_load_string(ctx_, xml, PN_TEST_DATA, defs, 2, &sc), PN_OK);
        uint32_t idx;
        assert_int_equal(pn_scene_param_find(sc, key, &idx), PN_OK);
        pn_param_info pi;
        pn_scene_param_info(sc, idx, &pi);
        float *t = malloc(sizeof(float) * pi.size); /* every 3-vector moves along +x */
        for (uint32_t i = 0; i < pi.size; ++i) t[i] = i % 3 == 0 ? 1.0f : 0.0f;
        double acc[2][SEEDS];
        for (int k = 0; k < SEEDS; ++k) {
            pn_derivative_options o;
            memset(&o, 0, sizeof o);
            o.sppc = PN_SPP_OFF;
            o.sppp = PN_SPP_OFF;
            o.sppi = sppi;
            o.has_seed = 1;
            o.seed = (uint64_t)(100 + k);
            assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
            acc[0][k] = acc[1][k] = 0.0;
            for (uint32_t y = 0; y < H; ++y)
                for (uint32_t x = 0; x < W; ++x)
                    for (int c = 0; c < 3; ++c) acc[x >= W / 2][k] += (double)img[3 * (y * W + x) + (uint32_t)c];
        }
        for (int h = 0; h < 2; ++h) {
            double m = 0.0, v = 0.0;
            for (int k = 0; k < SEEDS; ++k) m += acc[h][k] / SEEDS;
            for (int k = 0; k < SEEDS; ++k) v += (acc[h][k] - m) * (acc[h][k] - m) / (SEEDS - 1);
            mean[g][h] = m;
            se[g][h] = sqrt(v / SEEDS);
        }
        free(t);
        pn_scene_destroy(sc);
    }
    int best = 0; /* the most precise estimate, for the non-zero check */
    for (int h = 0; h < 2; ++h) {
        fprintf(stderr, "  half %d:", h);
        for (int g = 0; g < 4; ++g)
            if (g == 0 || (methods & (1u << (g - 1))))
                fprintf(stderr, " %s %.2f +- %.2f", names[g], mean[g][h], se[g][h]);
        fputc('\n', stderr);
        for (int g = 1; g < 4; ++g) {
            if (!(methods & (1u << (g - 1)))) continue;
            assert_true(fabs(mean[0][h] - mean[g][h]) < 4.0 * sqrt(se[0][h] * se[0][h] + se[g][h] * se[g][h]));
            if (se[g][0] + se[g][1] < se[best][0] + se[best][1]) best = g;
        }
    }
    /* and the term is not trivially zero */
    assert_true(fabs(mean[best][0]) + fabs(mean[best][1]) > 4.0 * (se[best][0] + se[best][1]));
    free(img);
}

/* A scene's opening for check_means_agree: prb_projective with the guiding
 * method set by the defines guiding and proj, max_depth, and further
 * integrator properties. */
#define GUIDED_SCENE(max_depth, props)                                                                       \
    "<scene version='3.0.0'><default name='guiding' value='none'/><default name='proj' value='false'/>"      \
    "<integrator type='prb_projective'><integer name='max_depth' value='" max_depth "'/>"                    \
    "<string name='guiding' value='$guiding'/><boolean name='guiding_proj' value='$proj'/>" props "</integrator>"

/* Guiding never changes the expectation: on the shadow scene the uniform
 * grid, the projective grid and the octree agree with unguided sampling
 * over seeds, and on the paper's test setup (an icosphere reflected in a
 * near-mirror floor) the projective grid and the octree do. (The uniform
 * grid is left out there: with one sample per cell it misses the sparse
 * integrand, and its estimate is so heavy-tailed that 8 seeds say nothing
 * about its mean: measured 47.6 and 1214.6 on two seeds at 4096 spp.) */
static void guided_and_unguided_agree(void **state)
{
    (void)state;
    static const char shadow[] =
        GUIDED_SCENE("2", "") CAMERA("30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='sphere' id='ball'><point name='center' x='0.3' y='0' z='1.2'/><float name='radius' value='0.25'/>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    check_means_agree(shadow, "ball.center", 32, 32, 512, 7u);
    static const char paper[] =
        GUIDED_SCENE("3", "")
        "<sensor type='perspective'><float name='fov' value='40'/><transform name='to_world'>"
        "<lookat origin='0,1.6,4.5' target='0,0.45,-0.6' up='0,1,0'/></transform>"
        "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='24'/><rfilter type='box'/></film></sensor>"
        "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"
        "<transform name='to_world'><scale value='0.5'/><translate y='0.9' z='-0.6'/></transform><bsdf type='diffuse'/></shape>"
        "<shape type='rectangle' id='floor'><transform name='to_world'><rotate x='1' angle='-90'/><scale x='4' y='1' z='4'/>"
        "</transform><bsdf type='roughconductor'><string name='distribution' value='ggx'/><float name='alpha' value='0.005'/></bsdf></shape>"
        "<shape type='rectangle'><transform name='to_world'><scale x='3.5' y='1.5' z='1'/><translate y='1.5' z='-3'/></transform>"
        "<emitter type='area'><rgb name='radiance' value='1'/></emitter></shape></scene>";
    check_means_agree(paper, "ball.vertex_positions", 32, 24, 2048, 6u);
}

/* Guiding never changes the expectation, even for a small shadowed feature
 * that the construction nearly misses: a speck (an icosphere of radius
 * 0.03) moving between the light and the plane beside a static sphere whose
 * larger shadow holds almost all of the guide's mass, with one projection
 * seed per pixel (the speck's faint shadow spans a few of the 32 x 32
 * pixels, so a few seeds at most reach it). Its shadow is
 * sampled mostly through the guides' uniform share (guiding_mix), and the
 * guided means must still agree with the unguided one (measured: left half
 * unguided 2.34 +- 0.11, uniform grid 1.46 +- 0.46, projective grid 1.62 +-
 * 0.53, octree 1.82 +- 0.47; with guiding_mix 1e-4 instead of 0.05 the
 * projective grid misses the speck, 0.05 +- 0.05, the octree gives 1.51 +-
 * 0.23, and the check fails). */
static void small_feature_nearly_missed(void **state)
{
    (void)state;
    static const char xml[] =
        GUIDED_SCENE("2", "<integer name='proj_seed_spp' value='1'/>") CAMERA("30", "0,-0.01,4") SMALL_LIGHT
        "<shape type='sphere'><point name='center' x='0.3' y='0.35' z='1.2'/><float name='radius' value='0.2'/>"
        "<bsdf type='diffuse'/></shape>"
        "<shape type='obj' id='speck'><string name='filename' value='boundary/icosphere.obj'/>"
        "<transform name='to_world'><scale value='0.03'/><translate x='0.24' y='-0.36' z='1.2'/></transform>"
        "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    check_means_agree(xml, "speck.vertex_positions", 32, 32, 2048, 7u);
}

/* Degenerate configurations give zero-weight samples, never NaN: a cube
 * seen exactly edge-on (faces parallel to the view rays, the camera looking
 * straight along an edge), with every term on. */
static void degenerate_views(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='3'/></integrator>"
        "<sensor type='perspective'><float name='fov' value='40'/><transform name='to_world'>"
        "<lookat origin='1,1,5' target='1,1,0' up='0,1,0'/></transform>"
        "<film type='hdrfilm'><integer name='width' value='16'/><integer name='height' value='16'/><rfilter type='gaussian'/></film></sensor>"
        "<emitter type='constant'/>" SMALL_LIGHT
        "<shape type='cube' id='box'><bsdf type='diffuse'/></shape>" PLANE "</scene>";
    pn_scene *sc = NULL;
    assert_int_equal(pn_scene_load_string(ctx_, xml, NULL, NULL, 0, &sc), PN_OK);
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "box.vertex_positions", &idx), PN_OK);
    pn_param_info pi;
    pn_scene_param_info(sc, idx, &pi);
    float *t = malloc(sizeof(float) * pi.size), *img = malloc(16 * 16 * 3 * sizeof(float));
    for (uint32_t i = 0; i < pi.size; ++i) t[i] = i % 3 == 0 ? 1.0f : 0.0f;
    pn_derivative_options o;
    memset(&o, 0, sizeof o);
    o.spp = 64;
    assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
    pn_render_stats rs;
    pn_context_render_stats(ctx_, &rs);
    assert_int_equal(rs.nonfinite, 0);
    for (int i = 0; i < 16 * 16 * 3; ++i) assert_true(isfinite(img[i]));
    free(t);
    free(img);
    pn_scene_destroy(sc);
}

/* A boundary seen only after two bounces: the camera sees nothing but a
 * diffuse wall, lit by the light and by the floor, on which a black
 * sphere's shadow moves. The shadow's edge reaches the image through
 * camera -> wall -> floor -> edge, so the indirect term needs the
 * sensor-side walk (a direct camera connection from the floor falls
 * outside the frustum; without the walk the term is zero here). The
 * integrand is sparse, so the unguided budget is large (small floor and
 * wall: their open edges are boundary samples that rarely matter). The
 * reference's own noise (FD at 8192 spp vs 32768) is 0.067; at 32768
 * indirect spp the forward image measured 0.124-0.135, sum error 0.024-0.029,
 * and at this budget 0.076, sum error 0.032. */
static void boundary_after_two_bounces(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='prb_projective'><integer name='max_depth' value='3'/>"
        "<string name='guiding' value='none'/></integrator>"
        "<sensor type='perspective'><float name='fov' value='30'/><transform name='to_world'>"
        "<lookat origin='-0.5,0,2' target='-1.5,0,0.8' up='0,0,1'/></transform>"
        "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/>"
        "<rfilter type='box'/></film></sensor>"
        "<shape type='rectangle'><transform name='to_world'><scale value='0.8'/><rotate x='1' angle='180'/>"
        "<translate x='0.6' z='3'/></transform><emitter type='area'><rgb name='radiance' value='4'/></emitter></shape>"
        "<shape type='sphere' id='ball'><point name='center' x='0' y='0' z='1.2'/><float name='radius' value='0.35'/>"
        "<bsdf type='diffuse'><rgb name='reflectance' value='0'/></bsdf></shape>"
        "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='1.5'/></transform><bsdf type='diffuse'/></shape>"
        "<shape type='rectangle' id='wall'><transform name='to_world'><rotate y='1' angle='90'/>"
        "<scale x='1' y='1' z='1'/><translate x='-1.5' z='1.5'/></transform><bsdf type='diffuse'/></shape></scene>";
    motion m = {"ball.center", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 64, 64, 65536, 32768, 0.01f);
    assert_true(r.block_rmse < 0.1 && r.sum_err < 0.05 && r.adj_rel < 1e-3);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(primary_mesh),
        cmocka_unit_test(sheets_a_hair_apart),
        cmocka_unit_test(sheets_with_a_gap),
        cmocka_unit_test(sheets_casting_a_shadow),
        cmocka_unit_test(shadow_occluders),
        cmocka_unit_test(emissive_occluder),
        cmocka_unit_test(receiver_under_static_occluder),
        cmocka_unit_test(occluder_and_receiver_together),
        cmocka_unit_test(right_angle),
        cmocka_unit_test(near_mirror_reflection),
        cmocka_unit_test(sheets_with_a_gap_in_a_mirror),
        cmocka_unit_test(boundary_after_two_bounces),
        cmocka_unit_test(spot_under_envmap),
        cmocka_unit_test(guided_and_unguided_agree),
        cmocka_unit_test(small_feature_nearly_missed),
        cmocka_unit_test(degenerate_views),
    };
    /* PN_TEST_FILTER=<name pattern> runs a subset while debugging */
    if (getenv("PN_TEST_FILTER")) cmocka_set_test_filter(getenv("PN_TEST_FILTER"));
    return cmocka_run_group_tests(tests, setup, teardown);
}
