/* The continuous derivative term against central finite differences of the
 * primal renderer with common random numbers, on scenes that isolate it (no
 * silhouette, shadow or light edge moves, so the boundary terms vanish), and
 * reverse mode against forward mode for the same samples:
 * <adjoint, J t> = <J^T adjoint, t>. Tolerances were set by measuring each
 * case over several seeds (the spread is given beside each) and leave a
 * margin of 2-3x. */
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
#include "shards.h"

static pn_context *ctx_;
static char dir_[64];

static double sqr_d(double x) { return x * x; }

static int setup(void **state)
{
    (void)state;
    snprintf(dir_, sizeof dir_, "/tmp/pn_deriv_XXXXXX");
    if (!mkdtemp(dir_)) return -1;
    if (pn_context_create(2, &ctx_) != PN_OK) return -1;
    /* a smooth texture and a smooth environment map */
    enum { W = 64, H = 32 };
    static float tex[W * H * 3];
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            double u = (x + 0.5) / W, v = (y + 0.5) / H, pi2 = 6.283185307179586;
            float *p = tex + 3 * (y * W + x);
            p[0] = (float)(0.5 + 0.3 * sin(pi2 * u));
            p[1] = (float)(0.4 + 0.2 * cos(pi2 * v));
            p[2] = (float)(0.3 + 0.2 * sin(pi2 * (u + v)));
        }
    char path[128];
    snprintf(path, sizeof path, "%s/tex.exr", dir_);
    if (pn_image_write(ctx_, path, W, H, 3, tex) != PN_OK) return -1;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            double u = (x + 0.5) / W, v = (y + 0.5) / H, pi2 = 6.283185307179586;
            float *p = tex + 3 * (y * W + x);
            p[0] = (float)(1.0 + 0.8 * sin(pi2 * u) * sin(0.5 * pi2 * v));
            p[1] = (float)(1.0 + 0.5 * cos(pi2 * u));
            p[2] = (float)(0.8 + 0.6 * cos(0.5 * pi2 * v));
        }
    snprintf(path, sizeof path, "%s/env.exr", dir_);
    if (pn_image_write(ctx_, path, W, H, 3, tex) != PN_OK) return -1;
    /* a smooth normal map, (n + 1) / 2 of n = normalize(0.3 sin 2 pi u, 0.3 cos 2 pi v, 1) */
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            double u = (x + 0.5) / W, v = (y + 0.5) / H, pi2 = 6.283185307179586;
            double nx = 0.3 * sin(pi2 * u), ny = 0.3 * cos(pi2 * v), l = sqrt(nx * nx + ny * ny + 1.0);
            float *p = tex + 3 * (y * W + x);
            p[0] = (float)(0.5 * (nx / l + 1.0));
            p[1] = (float)(0.5 * (ny / l + 1.0));
            p[2] = (float)(0.5 * (1.0 / l + 1.0));
        }
    snprintf(path, sizeof path, "%s/normals.exr", dir_);
    if (pn_image_write(ctx_, path, W, H, 3, tex) != PN_OK) return -1;
    /* a bilinear height 0.2 + 0.5 u + 0.3 v + 0.8 u v, which bilinear
     * lookups reproduce exactly, so that its gradient is continuous (a bump
     * map's normal jumps across texel-centre lines otherwise:
     * docs/derivatives.md) */
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            double u = (x + 0.5) / W, v = (y + 0.5) / H;
            float *p = tex + 3 * (y * W + x);
            p[0] = p[1] = p[2] = (float)(0.2 + 0.5 * u + 0.3 * v + 0.8 * u * v);
        }
    snprintf(path, sizeof path, "%s/height.exr", dir_);
    if (pn_image_write(ctx_, path, W, H, 3, tex) != PN_OK) return -1;
    /* a 5 x 5 vertex sheet with smooth vertex colours and a one-channel attribute */
    snprintf(path, sizeof path, "%s/sheet.ply", dir_);
    FILE *f = fopen(path, "w");
    if (!f) return -1;
    fprintf(f, "ply\nformat ascii 1.0\nelement vertex 25\nproperty float x\nproperty float y\nproperty float z\n"
               "property float r\nproperty float g\nproperty float b\nproperty float w_x\n"
               "element face 32\nproperty list uchar int vertex_indices\nend_header\n");
    for (int j = 0; j < 5; ++j)
        for (int i = 0; i < 5; ++i)
            fprintf(f, "%g %g 0 %g %g %g %g\n", -2.0 + i, -2.0 + j, 0.2 + 0.15 * i, 0.3 + 0.1 * j,
                    0.8 - 0.1 * (i + j) / 2.0, 0.3 + 0.1 * ((i * j) % 3));
    for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) {
            int a = 5 * j + i;
            fprintf(f, "3 %d %d %d\n3 %d %d %d\n", a, a + 1, a + 6, a, a + 6, a + 5);
        }
    return fclose(f) == 0 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pn_context_destroy(ctx_);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir_);
    return system(cmd) == 0 ? 0 : -1;
}

typedef enum tangent_kind { TAN_CONST, TAN_VEC, TAN_SCALE, TAN_ROT_Y, TAN_ROT_Z } tangent_kind;

typedef struct check {
    double sum_rel;     /* |sum(fwd) - sum(fd)| / |sum(fd)| */
    double block_rmse;  /* relative RMSE of 4x4 block averages */
    double adj_rel;     /* |<a, J t> - <J^T a, t>| / |<a, J t>| */
    double fd_sum;
    double sum_rel_l1;  /* |sum(fwd) - sum(fd)| / sum(|fd|): for derivatives of both signs */
    unsigned gaps;      /* pn_render_stats.boundary_gaps of the forward render */
} check;

/* Loads xml, differentiates parameter `key` along a tangent (TAN_CONST:
 * every component 1; TAN_VEC: every 3-vector = v; TAN_SCALE: scaling about
 * the centroid), and compares forward mode with central differences (step
 * h, same seed) and with reverse mode. */
static check run_check(const char *xml, const char *key, tangent_kind tk, const float *v, float h, uint32_t spp)
{
    check out;
    memset(&out, 0, sizeof out);
    pn_scene *sc = NULL;
    pn_status st = pn_scene_load_string(ctx_, xml, dir_, NULL, 0, &sc);
    if (st != PN_OK) fprintf(stderr, "%s\n", pn_context_message(ctx_));
    assert_int_equal(st, PN_OK);
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, key, &idx), PN_OK);
    pn_param_info pi;
    assert_int_equal(pn_scene_param_info(sc, idx, &pi), PN_OK);
    pn_scene_info info;
    pn_scene_get_info(sc, &info);
    uint32_t w = info.width, hh = info.height;
    size_t n = (size_t)w * hh * 3u;
    float *p0 = malloc(sizeof(float) * pi.size), *p = malloc(sizeof(float) * pi.size), *t = malloc(sizeof(float) * pi.size);
    float *fw = malloc(sizeof(float) * n), *ip = malloc(sizeof(float) * n), *im = malloc(sizeof(float) * n),
          *adj = malloc(sizeof(float) * n);
    assert_int_equal(pn_scene_param_get(sc, idx, p0), PN_OK);
    double c[3] = {0, 0, 0};
    for (uint32_t i = 0; i < pi.size; ++i) c[i % 3] += 3.0 * (double)p0[i] / (double)pi.size;
    for (uint32_t i = 0; i < pi.size; ++i) {
        switch (tk) {
        case TAN_CONST: t[i] = 1.0f; break;
        case TAN_VEC: t[i] = v[i % 3]; break;
        case TAN_SCALE: t[i] = (float)((double)p0[i] - c[i % 3]); break;
        case TAN_ROT_Y: t[i] = i % 3 == 0 ? p0[i + 2] : (i % 3 == 1 ? 0.0f : -p0[i - 2]); break;
        case TAN_ROT_Z: t[i] = i % 3 == 0 ? -p0[i + 1] : (i % 3 == 1 ? p0[i - 1] : 0.0f); break;
        }
    }
    pn_derivative_options o;
    memset(&o, 0, sizeof o);
    o.spp = spp;
    o.has_seed = 1;
    o.seed = 11;
    assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, fw), PN_OK);
    pn_render_stats rs;
    pn_context_render_stats(ctx_, &rs);
    assert_int_equal(rs.nonfinite, 0);
    out.gaps = rs.boundary_gaps;
    pn_render_options ro;
    memset(&ro, 0, sizeof ro);
    ro.spp = spp;
    ro.has_seed = 1;
    ro.seed = 11;
    for (int sgn = -1; sgn <= 1; sgn += 2) {
        for (uint32_t i = 0; i < pi.size; ++i) p[i] = p0[i] + (float)sgn * h * t[i];
        assert_int_equal(pn_scene_param_set(sc, idx, p), PN_OK);
        assert_int_equal(pn_scene_commit(ctx_, sc), PN_OK);
        assert_int_equal(pn_render(ctx_, sc, &ro, sgn < 0 ? im : ip), PN_OK);
    }
    assert_int_equal(pn_scene_param_set(sc, idx, p0), PN_OK);
    assert_int_equal(pn_scene_commit(ctx_, sc), PN_OK);
    double sf = 0.0, sd = 0.0, l1 = 0.0;
    for (size_t i = 0; i < n; ++i) {
        sf += (double)fw[i];
        sd += ((double)ip[i] - (double)im[i]) / (2.0 * (double)h);
        l1 += fabs((double)ip[i] - (double)im[i]) / (2.0 * (double)h);
    }
    out.fd_sum = sd;
    out.sum_rel = fabs(sf - sd) / fabs(sd);
    out.sum_rel_l1 = fabs(sf - sd) / l1;
    double e2 = 0.0, d2 = 0.0;
    for (uint32_t by = 0; by + 4 <= hh; by += 4)
        for (uint32_t bx = 0; bx + 4 <= w; bx += 4)
            for (int k = 0; k < 3; ++k) {
                double a = 0.0, b = 0.0;
                for (uint32_t y = by; y < by + 4; ++y)
                    for (uint32_t x = bx; x < bx + 4; ++x) {
                        size_t i = 3u * ((size_t)y * w + x) + (size_t)k;
                        a += (double)fw[i];
                        b += ((double)ip[i] - (double)im[i]) / (2.0 * (double)h);
                    }
                e2 += (a - b) * (a - b);
                d2 += b * b;
            }
    out.block_rmse = sqrt(e2 / d2);
    /* reverse mode with a fixed pseudo-random adjoint, same samples */
    uint32_t np = pn_scene_param_count(sc);
    float **g = calloc(np, sizeof(float *));
    g[idx] = calloc(pi.size, sizeof(float));
    uint64_t x = 88172645463325252ull;
    for (size_t i = 0; i < n; ++i) {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        adj[i] = (float)((double)(x >> 11) * 0x1p-53) - 0.3f;
    }
    assert_int_equal(pn_render_backward(ctx_, sc, adj, &o, g), PN_OK);
    double ia = 0.0, ib = 0.0;
    for (size_t i = 0; i < n; ++i) ia += (double)adj[i] * (double)fw[i];
    for (uint32_t i = 0; i < pi.size; ++i) ib += (double)g[idx][i] * (double)t[i];
    out.adj_rel = fabs(ia - ib) / fabs(ia);
    fprintf(stderr, "  %-28s fd sum %10.5g  sum err %.4f (of L1 %.4f)  block rmse %.4f  fwd/bwd %.2e\n", key, sd,
            out.sum_rel, out.sum_rel_l1, out.block_rmse, out.adj_rel);
    free(g[idx]);
    free(g);
    free(p0);
    free(p);
    free(t);
    free(fw);
    free(ip);
    free(im);
    free(adj);
    pn_scene_destroy(sc);
    return out;
}

#define CAMERA(fov, origin, target, up, filter)                                                      \
    "<sensor type='perspective'><float name='fov' value='" fov "'/>"                                  \
    "<transform name='to_world'><lookat origin='" origin "' target='" target "' up='" up "'/></transform>" \
    "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/>"     \
    "<rfilter type='" filter "'/></film></sensor>"

/* A sphere of radius 2 filling the view of a camera 4 away, under the smooth
 * environment map env.exr, with the given path depth and bsdf element. */
#define ENVMAP_SPHERE(depth, bsdf)                                                                          \
    "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='" depth "'/></integrator>" \
    CAMERA("20", "0,0,4", "0,0,0", "0,1,0", "box")                                                          \
    "<emitter type='envmap' id='env'><string name='filename' value='env.exr'/></emitter>"                   \
    "<shape type='sphere' id='ball'><float name='radius' value='2'/>" bsdf "</shape></scene>"

static const char plane_point[] =
    "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
        "40", "0,0,3", "0,0,0", "0,1,0", "box")
    "<emitter type='point' id='light'><point name='position' x='0.3' y='0.2' z='1'/><rgb name='intensity' value='5'/></emitter>"
    "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='10'/></transform>"
    "<bsdf type='diffuse' id='mat'><rgb name='reflectance' value='0.7'/></bsdf></shape></scene>";

/* The image is linear in the albedo and in the light's intensity: exact up
 * to float rounding. */
static void linear_parameters(void **state)
{
    (void)state;
    check c = run_check(plane_point, "mat.reflectance.value", TAN_CONST, NULL, 0.05f, 16);
    assert_true(c.sum_rel < 1e-4 && c.block_rmse < 1e-4 && c.adj_rel < 1e-5);
    c = run_check(plane_point, "light.intensity.value", TAN_CONST, NULL, 0.5f, 16);
    assert_true(c.sum_rel < 1e-4 && c.block_rmse < 1e-4 && c.adj_rel < 1e-5);
}

/* A plane filling the view moving along its normal under a point light: the
 * chain of hit velocities, the moving light direction and 1/r^2. Smooth and
 * nearly noise-free (measured sum error 1e-4). */
static void plane_along_normal_point_light(void **state)
{
    (void)state;
    const float up[3] = {0.0f, 0.0f, 1.0f};
    check c = run_check(plane_point, "plane.vertex_positions", TAN_VEC, up, 0.01f, 16);
    assert_true(c.sum_rel < 2e-3 && c.block_rmse < 5e-3 && c.adj_rel < 1e-5);
    /* a point light's shadow edges have their term (render/delta_shadow.h): nothing is reported */
    assert_false(c.gaps & (PN_GAP_POINT_SHADOWS | PN_GAP_EMITTER_EDGES));
    assert_false(c.gaps & PN_GAP_FLAT_CREASES);
}

/* The plane under a spot light aimed obliquely at it, its profile falling
 * from 5 to 35 degrees (the cone's edge continuous: no boundary), moving
 * along its normal: the derivative takes the falloff's gradient as each
 * point's angle to the axis changes; and the intensity (linear). */
static void plane_along_normal_spot_light(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "40", "0,0,3", "0,0,0", "0,1,0", "box")
        "<emitter type='spot' id='light'><rgb name='intensity' value='8'/><float name='cutoff_angle' value='35'/>"
        "<float name='beam_width' value='5'/><transform name='to_world'>"
        "<lookat origin='0.3,0.2,1' target='0,-0.2,0' up='0,1,0'/></transform></emitter>"
        "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='10'/></transform>"
        "<bsdf type='diffuse' id='mat'><rgb name='reflectance' value='0.7'/></bsdf></shape></scene>";
    const float up[3] = {0.0f, 0.0f, 1.0f};
    check c = run_check(xml, "plane.vertex_positions", TAN_VEC, up, 0.01f, 16);
    assert_true(c.sum_rel < 2e-3 && c.block_rmse < 5e-3 && c.adj_rel < 1e-5);
    assert_false(c.gaps & (PN_GAP_POINT_SHADOWS | PN_GAP_EMITTER_EDGES)); /* a continuous profile */
    c = run_check(xml, "light.intensity.value", TAN_CONST, NULL, 0.1f, 16);
    assert_true(c.sum_rel < 1e-4 && c.adj_rel < 1e-5);
}

/* The plane under a projector casting the smooth texture tex.exr (64 x 32,
 * so its frustum is twice as wide as tall; fov 110 degrees along y puts the
 * frustum's edges outside the view), then under a spot light projecting the
 * same texture along its cone: moving along its normal, the weight changes through the
 * distance, the cosine and the texture lookup; the projector's irradiance
 * texels and scale, and the spot's texels, are linear parameters. */
static void plane_along_normal_textured_lights(void **state)
{
    (void)state;
    static const char projector[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "40", "0,0,3", "0,0,0", "0,1,0", "box")
        "<emitter type='projector' id='light'><texture type='bitmap' name='irradiance'>"
        "<string name='filename' value='tex.exr'/></texture><float name='fov' value='110'/>"
        "<string name='fov_axis' value='y'/><float name='scale' value='2'/><transform name='to_world'>"
        "<lookat origin='0.3,0.2,1.5' target='0,-0.2,0' up='0,1,0'/></transform></emitter>"
        "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='10'/></transform>"
        "<bsdf type='diffuse' id='mat'><rgb name='reflectance' value='0.7'/></bsdf></shape></scene>";
    const float up[3] = {0.0f, 0.0f, 1.0f};
    check c = run_check(projector, "plane.vertex_positions", TAN_VEC, up, 0.01f, 16);
    assert_true(c.sum_rel < 2e-3 && c.block_rmse < 5e-3 && c.adj_rel < 1e-5);
    assert_true(c.gaps & PN_GAP_EMITTER_EDGES); /* the frustum's edges (shadows have their term) */
    assert_false(c.gaps & PN_GAP_POINT_SHADOWS);
    c = run_check(projector, "light.irradiance.data", TAN_CONST, NULL, 0.05f, 16);
    assert_true(c.sum_rel < 1e-4 && c.adj_rel < 1e-5);
    c = run_check(projector, "light.scale", TAN_CONST, NULL, 0.1f, 16);
    assert_true(c.sum_rel < 1e-4 && c.adj_rel < 1e-5);
    static const char spot[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "40", "0,0,3", "0,0,0", "0,1,0", "box")
        "<emitter type='spot' id='light'><rgb name='intensity' value='8'/><float name='cutoff_angle' value='70'/>"
        "<float name='beam_width' value='10'/><texture type='bitmap' name='texture'>"
        "<string name='filename' value='tex.exr'/></texture><transform name='to_world'>"
        "<lookat origin='0.3,0.2,1' target='0,-0.2,0' up='0,1,0'/></transform></emitter>"
        "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='10'/></transform>"
        "<bsdf type='diffuse' id='mat'><rgb name='reflectance' value='0.7'/></bsdf></shape></scene>";
    c = run_check(spot, "plane.vertex_positions", TAN_VEC, up, 0.01f, 16);
    assert_true(c.sum_rel < 2e-3 && c.block_rmse < 5e-3 && c.adj_rel < 1e-5);
    c = run_check(spot, "light.texture.data", TAN_CONST, NULL, 0.05f, 16);
    assert_true(c.sum_rel < 1e-4 && c.adj_rel < 1e-5);
}

/* The same under an area light that encloses the scene (an inward-facing
 * emissive sphere, so no light edge moves; black, so that no light bounces
 * back from it: otherwise the plane's edges would cast moving shadows on it,
 * a boundary term), with a glossy plane and a point light: sum error
 * measured 1e-4 over seeds. */
static void plane_along_normal_area_light(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='3'/></integrator>" CAMERA(
            "40", "0,0,3", "0,0,0", "0,1,0", "gaussian")
        "<shape type='sphere'><float name='radius' value='20'/><boolean name='flip_normals' value='true'/>"
        "<bsdf type='diffuse'><rgb name='reflectance' value='0'/></bsdf><emitter type='area' id='light'><rgb name='radiance' value='1'/></emitter></shape>"
        "<emitter type='point' id='pl'><point name='position' x='0.3' y='0.2' z='1'/><rgb name='intensity' value='3'/></emitter>"
        "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='10'/></transform>"
        "<bsdf type='roughconductor' id='mat'><string name='distribution' value='ggx'/><float name='alpha' value='0.3'/></bsdf></shape></scene>";
    const float up[3] = {0.0f, 0.0f, 1.0f};
    check c = run_check(xml, "plane.vertex_positions", TAN_VEC, up, 0.01f, 256);
    assert_true(c.sum_rel < 2e-3 && c.block_rmse < 5e-3 && c.adj_rel < 1e-4);
    c = run_check(xml, "light.radiance.value", TAN_CONST, NULL, 0.1f, 16);
    assert_true(c.sum_rel < 1e-4 && c.adj_rel < 1e-5);
}

/* Roughness of a rough conductor lit by a large area light (alpha moves no
 * boundary): measured sum error 0.05-0.4% at 1024 spp. */
static void roughconductor_alpha(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='3'/></integrator>" CAMERA(
            "40", "0,0,3", "0,0,0", "0,1,0", "gaussian")
        "<shape type='rectangle'><transform name='to_world'><scale value='30'/><rotate x='1' angle='180'/>"
        "<translate z='6'/></transform><emitter type='area'><rgb name='radiance' value='2'/></emitter></shape>"
        "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='10'/></transform>"
        "<bsdf type='roughconductor' id='mat'><string name='distribution' value='ggx'/><float name='alpha' value='0.3'/></bsdf></shape></scene>";
    check c = run_check(xml, "mat.alpha.value", TAN_CONST, NULL, 0.005f, 1024);
    assert_true(c.sum_rel < 0.02 && c.block_rmse < 0.1 && c.adj_rel < 1e-4);
}

/* A textured plane sliding within its plane under a constant environment:
 * the derivative is the texture's gradient at the moving uv (measured sum
 * error 5e-4); and the texels themselves (linear). */
static void textured_plane_sliding(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "30", "0,0,3", "0,0,0", "0,1,0", "box")
        "<emitter type='constant'><rgb name='radiance' value='1'/></emitter>"
        "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='1.2'/></transform>"
        "<bsdf type='diffuse' id='mat'><texture type='bitmap' name='reflectance'>"
        "<string name='filename' value='tex.exr'/></texture></bsdf></shape></scene>";
    const float dir[3] = {1.0f, 0.5f, 0.0f};
    check c = run_check(xml, "plane.vertex_positions", TAN_VEC, dir, 0.01f, 64);
    assert_true(c.sum_rel < 5e-3 && c.block_rmse < 0.03 && c.adj_rel < 1e-5);
    c = run_check(xml, "mat.reflectance.data", TAN_CONST, NULL, 0.01f, 16);
    assert_true(c.sum_rel < 1e-4 && c.adj_rel < 1e-5);
}

/* A glossy sphere filling the view under an environment map, moving
 * sideways: rotating shading frames and the hit chain; sum error measured
 * 0.4% at 4096 spp, 1-2% at 1024. And the envmap's texels (linear). */
static void sphere_under_envmap(void **state)
{
    (void)state;
    static const char xml[] =
        ENVMAP_SPHERE("3", "<bsdf type='roughconductor' id='mat'><string name='distribution' value='ggx'/>"
                                        "<float name='alpha' value='0.2'/></bsdf>");
    const float dir[3] = {1.0f, 0.0f, 0.0f};
    check c = run_check(xml, "ball.center", TAN_VEC, dir, 0.003f, 1024);
    assert_true(c.sum_rel < 0.05 && c.block_rmse < 0.2 && c.adj_rel < 1e-4);
    c = run_check(xml, "env.data", TAN_CONST, NULL, 0.01f, 64);
    assert_true(c.sum_rel < 1e-3 && c.adj_rel < 1e-5);
}

/* The same with a rough plastic (GGX, alpha 0.25; its coating's transmittance
 * interpolated from a table, whose slope the cosines' derivatives take):
 * the moving sphere (measured sum error 0.11%, block RMSE 2.9% at 1024 spp),
 * and the diffuse reflectance (the image is linear in it, but the lobe
 * choice depends on it through the sampling weight, so the two FD renders
 * draw different samples: measured 9e-4). */
static void roughplastic_sphere_under_envmap(void **state)
{
    (void)state;
    static const char xml[] =
        ENVMAP_SPHERE("3", "<bsdf type='roughplastic' id='mat'><string name='distribution' value='ggx'/>"
                                        "<float name='alpha' value='0.25'/><rgb name='diffuse_reflectance' "
                                        "value='0.6 0.4 0.2'/></bsdf>");
    const float dir[3] = {1.0f, 0.0f, 0.0f};
    check c = run_check(xml, "ball.center", TAN_VEC, dir, 0.003f, 1024);
    assert_true(c.sum_rel < 0.01 && c.block_rmse < 0.1 && c.adj_rel < 1e-4);
    c = run_check(xml, "mat.diffuse_reflectance.value", TAN_CONST, NULL, 0.01f, 64);
    assert_true(c.sum_rel < 3e-3 && c.adj_rel < 1e-5);
}

/* A smooth-normal mesh sphere (an icosphere without stored normals, so
 * the angle-weighted vertex normals move with it; planar uv) with a diffuse
 * texture, filling the view, rotating about y under an environment map:
 * measured sum error 0.1-0.6% at 1024 spp, block RMSE 3.4%. */
static void mesh_sphere_rotating_under_envmap(void **state)
{
    (void)state;
    char xml[2048];
    snprintf(xml, sizeof xml,
             "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='3'/></integrator>" CAMERA(
                 "20", "0,0,4", "0,0,0", "0,1,0", "box")
             "<emitter type='envmap' id='env'><string name='filename' value='env.exr'/></emitter>"
             "<shape type='obj' id='ball'><string name='filename' value='%s/derivative/icosphere_uv.obj'/>"
             "<transform name='to_world'><scale value='2'/></transform>"
             "<bsdf type='diffuse'><texture type='bitmap' name='reflectance'><string name='filename' value='tex.exr'/>"
             "</texture></bsdf></shape></scene>",
             PN_TEST_DATA);
    /* tangent of a rotation about y: omega x p = (z, 0, -x), built by the check */
    check c = run_check(xml, "ball.vertex_positions", TAN_ROT_Y, NULL, 0.002f, 1024);
    assert_true(c.sum_rel < 0.02 && c.block_rmse < 0.1 && c.adj_rel < 1e-4);
}

/* An anisotropic rough conductor (alpha_u 0.05 along u, alpha_v 0.4) on a
 * plane filling the view under a point light, the plane turning about its
 * normal: the normal, the hit points' depth and the light's directions stay
 * put, so the whole derivative is the highlight turning with the frame's
 * tangent dp/du (an isotropic material gives zero). Then the uv moving
 * (a shear of the texture coordinates turns dp/du too), and the two
 * roughnesses. A turning highlight brightens on one side and darkens on
 * the other, so the sum's error is taken against the derivative's L1 norm.
 * Measured block RMSE 1e-4 to 2e-4 (nearly noise-free: one point light);
 * with the tangent's derivative left out the turning gives zero. */
static const char aniso_plane[] =
    "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
        "40", "0,0,3", "0,0,0", "0,1,0", "box")
    "<emitter type='point' id='light'><point name='position' x='0.3' y='0.2' z='1'/><rgb name='intensity' value='5'/></emitter>"
    "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='10'/></transform>"
    "<bsdf type='roughconductor' id='mat'><string name='distribution' value='%s'/>"
    "<float name='alpha_u' value='0.05'/><float name='alpha_v' value='0.4'/></bsdf></shape></scene>";

static void anisotropic_plane_turning(void **state)
{
    (void)state;
    for (int d = 0; d < 2; ++d) {
        char xml[2048];
        snprintf(xml, sizeof xml, aniso_plane, d ? "beckmann" : "ggx");
        check c = run_check(xml, "plane.vertex_positions", TAN_ROT_Z, NULL, 0.002f, 16);
        assert_true(fabs(c.fd_sum) > 1.0);
        assert_true(c.sum_rel_l1 < 5e-3 && c.block_rmse < 0.02 && c.adj_rel < 1e-4);
        const float shear[3] = {0.3f, -0.2f, 0.5f};
        c = run_check(xml, "plane.vertex_texcoords", TAN_VEC, shear, 0.002f, 16);
        assert_true(fabs(c.fd_sum) > 1.0);
        assert_true(c.sum_rel_l1 < 5e-3 && c.block_rmse < 0.02 && c.adj_rel < 1e-4);
        c = run_check(xml, "mat.alpha_u.value", TAN_CONST, NULL, 0.002f, 16);
        assert_true(c.sum_rel < 5e-3 && c.block_rmse < 0.02 && c.adj_rel < 1e-4);
        c = run_check(xml, "mat.alpha_v.value", TAN_CONST, NULL, 0.005f, 16);
        assert_true(c.sum_rel < 5e-3 && c.block_rmse < 0.02 && c.adj_rel < 1e-4);
    }
}

/* The anisotropic conductor on the analytic sphere under the environment
 * map, moving along the view's horizontal: the frame's tangent is the
 * azimuth's direction about the centre, which turns as the hit points slide
 * over the moving sphere. Seen from the side, so that the poles (where
 * that tangent swirls, a point singularity of the derivative) are out of
 * view. Noise-dominated: measured sum error 4.5% / 0.9% / 1.6% and block
 * RMSE 0.18 / 0.13 / 0.10 at 1024 / 2048 / 4096 spp; with the tangent's
 * derivative left out, 88% and 1.11 at 4096. */
static void anisotropic_sphere_under_envmap(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"
        CAMERA("20", "4,0,0.3", "0,0,0.3", "0,0,1", "box")
        "<emitter type='envmap' id='env'><string name='filename' value='env.exr'/></emitter>"
        "<shape type='sphere' id='ball'><float name='radius' value='2'/>"
        "<bsdf type='roughconductor' id='mat'><string name='distribution' value='ggx'/>"
        "<float name='alpha_u' value='0.1'/><float name='alpha_v' value='0.35'/></bsdf></shape></scene>";
    const float dir[3] = {0.0f, 1.0f, 0.0f};
    check c = run_check(xml, "ball.center", TAN_VEC, dir, 0.003f, 2048);
    assert_true(c.sum_rel < 0.05 && c.block_rmse < 0.3 && c.adj_rel < 1e-4);
}

/* A blendbsdf of a diffuse and a rough conductor on the plane under the
 * point light: the plane moving along its normal, the blend's weight and a
 * nested bsdf's parameter (its share of the value); then with the weight
 * a texture, the plane sliding in its plane under a constant environment
 * (the weight's uv gradient) and the weight's texels. */
static void blendbsdf_plane(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='3'/></integrator>" CAMERA(
            "40", "0,0,3", "0,0,0", "0,1,0", "box")
        "<emitter type='point' id='light'><point name='position' x='0.3' y='0.2' z='1'/><rgb name='intensity' value='5'/></emitter>"
        "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='10'/></transform>"
        "<bsdf type='blendbsdf' id='mat'><float name='weight' value='0.4'/>"
        "<bsdf type='diffuse' id='d'><rgb name='reflectance' value='0.7 0.5 0.3'/></bsdf>"
        "<bsdf type='roughconductor' id='c'><string name='distribution' value='ggx'/><float name='alpha' value='0.3'/></bsdf>"
        "</bsdf></shape></scene>";
    const float up[3] = {0.0f, 0.0f, 1.0f};
    check c = run_check(xml, "plane.vertex_positions", TAN_VEC, up, 0.01f, 16);
    assert_true(c.sum_rel < 2e-3 && c.block_rmse < 5e-3 && c.adj_rel < 1e-5);
    assert_false(c.gaps & PN_GAP_MASKS);
    c = run_check(xml, "mat.weight.value", TAN_CONST, NULL, 0.01f, 16);
    assert_true(c.sum_rel < 1e-3 && c.block_rmse < 5e-3 && c.adj_rel < 1e-5);
    c = run_check(xml, "d.reflectance.value", TAN_CONST, NULL, 0.01f, 16);
    assert_true(c.sum_rel < 1e-3 && c.block_rmse < 5e-3 && c.adj_rel < 1e-5);
    c = run_check(xml, "c.alpha.value", TAN_CONST, NULL, 0.005f, 16);
    assert_true(c.sum_rel < 5e-3 && c.block_rmse < 0.02 && c.adj_rel < 1e-5);
    static const char tex[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "30", "0,0,3", "0,0,0", "0,1,0", "box")
        "<emitter type='constant'><rgb name='radiance' value='1'/></emitter>"
        "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='1.2'/></transform>"
        "<bsdf type='blendbsdf' id='mat'><texture type='bitmap' name='weight'><string name='filename' value='tex.exr'/>"
        "</texture><bsdf type='diffuse'><rgb name='reflectance' value='0.8'/></bsdf>"
        "<bsdf type='diffuse'><rgb name='reflectance' value='0.1'/></bsdf></bsdf></shape></scene>";
    const float dir[3] = {1.0f, 0.5f, 0.0f};
    c = run_check(tex, "plane.vertex_positions", TAN_VEC, dir, 0.01f, 64);
    assert_true(c.sum_rel < 5e-3 && c.block_rmse < 0.03 && c.adj_rel < 1e-5);
    c = run_check(tex, "mat.weight.data", TAN_CONST, NULL, 0.01f, 16);
    assert_true(c.sum_rel < 1e-3 && c.adj_rel < 1e-5);
}

/* A mask (opacity 0.6 over a diffuse) plane filling the view in front of a
 * textured plane, under a constant environment: the back plane sliding in
 * its plane, seen through the pass-through (the chain continues straight
 * through the masked hit), and the opacity. No edge moves. Measured: sum
 * error 3e-4 and block RMSE 9e-4 (sliding), 0.23% and 0.063 (opacity). */
static void mask_plane(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='4'/></integrator>" CAMERA(
            "30", "0,0,3", "0,0,0", "0,1,0", "box")
        "<emitter type='constant'><rgb name='radiance' value='1'/></emitter>"
        "<shape type='rectangle' id='front'><transform name='to_world'><scale value='10'/></transform>"
        "<bsdf type='mask' id='mat'><float name='opacity' value='0.6'/>"
        "<bsdf type='diffuse'><rgb name='reflectance' value='0.5'/></bsdf></bsdf></shape>"
        "<shape type='rectangle' id='back'><transform name='to_world'><scale value='1.5'/><translate z='-1'/></transform>"
        "<bsdf type='diffuse'><texture type='bitmap' name='reflectance'><string name='filename' value='tex.exr'/>"
        "</texture></bsdf></shape></scene>";
    const float dir[3] = {1.0f, 0.5f, 0.0f};
    check c = run_check(xml, "back.vertex_positions", TAN_VEC, dir, 0.01f, 256);
    assert_true(c.sum_rel < 0.02 && c.block_rmse < 0.1 && c.adj_rel < 1e-4);
    /* the render says that the boundary terms take the mask as opaque */
    assert_true(c.gaps & PN_GAP_MASKS);
    /* the image's expectation is linear in the opacity, and the FD renders draw
     * different lobe choices where u1 falls between the two opacities: a wide step */
    c = run_check(xml, "mat.opacity.value", TAN_CONST, NULL, 0.1f, 256);
    assert_true(c.sum_rel < 0.02 && c.block_rmse < 0.15 && c.adj_rel < 1e-4);
}

/* A sphere seen only through a near-mirror (GGX alpha 0.02) plane that fills
 * the view, lit by a point light, scaled about its centre: its reflection
 * fills the mirror, so only shading changes. */
static void sphere_through_near_mirror(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='3'/></integrator>" CAMERA(
            "20", "0,0,1", "0,0,0", "0,1,0", "box")
        "<emitter type='point'><point name='position' x='0.6' y='0' z='1.1'/><rgb name='intensity' value='4'/></emitter>"
        "<shape type='sphere' id='ball'><point name='center' x='0' y='0' z='3'/><float name='radius' value='1.5'/>"
        "<bsdf type='diffuse'/></shape>"
        "<shape type='rectangle' id='mirror'><transform name='to_world'><scale value='10'/></transform>"
        "<bsdf type='roughconductor'><string name='distribution' value='ggx'/><float name='alpha' value='0.02'/></bsdf></shape></scene>";
    check c = run_check(xml, "ball.radius", TAN_CONST, NULL, 0.01f, 256);
    assert_true(c.sum_rel < 0.03 && c.block_rmse < 0.1 && c.adj_rel < 1e-4);
}

/* Delta lobes: the outgoing direction follows the moving normal. A sphere
 * seen through a perfect mirror (measured 5e-4 and 1e-4), and a glass
 * sphere filling the view in front of an environment map moving sideways,
 * where the escaping directions move through the lookup (measured 3e-4). */
static void delta_lobes(void **state)
{
    (void)state;
    static const char mirror[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='3'/></integrator>" CAMERA(
            "20", "0,0,1", "0,0,0", "0,1,0", "box")
        "<emitter type='point'><point name='position' x='0.6' y='0' z='1.1'/><rgb name='intensity' value='4'/></emitter>"
        "<shape type='sphere' id='ball'><point name='center' x='0' y='0' z='3'/><float name='radius' value='1.5'/>"
        "<bsdf type='diffuse'/></shape>"
        "<shape type='rectangle' id='mirror'><transform name='to_world'><scale value='10'/></transform>"
        "<bsdf type='conductor'/></shape></scene>";
    const float dir[3] = {1.0f, 0.0f, 0.0f};
    check c = run_check(mirror, "ball.radius", TAN_CONST, NULL, 0.01f, 64);
    assert_true(c.sum_rel < 5e-3 && c.block_rmse < 0.02 && c.adj_rel < 1e-4);
    c = run_check(mirror, "ball.center", TAN_VEC, dir, 0.01f, 64);
    assert_true(c.sum_rel < 5e-3 && c.block_rmse < 0.02 && c.adj_rel < 1e-4);
    static const char glass[] =
        ENVMAP_SPHERE("4", "<bsdf type='dielectric'/>");
    c = run_check(glass, "ball.center", TAN_VEC, dir, 0.003f, 256);
    assert_true(c.sum_rel < 0.02 && c.block_rmse < 0.15 && c.adj_rel < 1e-3);
    /* the same shell of thin glass: reflections move, transmissions pass straight, and the slab's reflectance
     * changes with the cosines. The derivative is small (the view through the shell barely changes), and each
     * finite-difference render flips the lobe choice of the samples whose random number lies near R: that noise
     * grows as 1/h (the FD sum goes -6.7, -8.0, -9.3, -9.3, -9.7 at h = 0.001 .. 0.05, 1024 spp, the forward
     * -9.72), so the step is 0.05, on a sphere of radius 2 whose image changes smoothly. Measured at 1024 spp:
     * sum error 3.0% (of a sum whose signs cancel to a third of its absolute value), block RMSE 3.8% */
    static const char thin[] =
        ENVMAP_SPHERE("4", "<bsdf type='thindielectric'/>");
    c = run_check(thin, "ball.center", TAN_VEC, dir, 0.05f, 1024);
    assert_true(c.sum_rel < 0.08 && c.block_rmse < 0.1 && c.adj_rel < 1e-3);
}

/* A rough glass sphere (GGX alpha 0.1) filling the view under the
 * environment map, translating: the continuous term through two rough
 * interfaces, with the integrator's antithetic pairs (docs/derivatives.md)
 * on and off. Deterministic checks only (test_boundary_refraction compares
 * the pairs with FD): reverse mode agrees with forward mode for the same
 * samples, pairs included (two branches summed at the split vertex; measured
 * 6e-6, float rounding); the primal does not read the property (bit-identical
 * images, hence the same FD reference for both); and the pairs change the
 * forward samples (their error against that reference differs), a check that
 * fails if the property is ignored. At 256 spp their block RMSE against FD
 * was 0.81 with the pairs and 1.18 without (both FD and forward are noisy
 * here; bench/refraction_variance.py measures the noise). */
#define ROUGH_GLASS_SPHERE(anti)                                                                            \
    "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='4'/>"                 \
    "<boolean name='antithetic' value='" anti "'/></integrator>" CAMERA("20", "0,0,4", "0,0,0", "0,1,0", "box") \
    "<emitter type='envmap' id='env'><string name='filename' value='env.exr'/></emitter>"                   \
    "<shape type='sphere' id='ball'><float name='radius' value='2'/><bsdf type='roughdielectric'>"          \
    "<string name='distribution' value='ggx'/><float name='alpha' value='0.1'/></bsdf></shape></scene>"

static void rough_glass_antithetic(void **state)
{
    (void)state;
    static const char on[] = ROUGH_GLASS_SPHERE("true"), off[] = ROUGH_GLASS_SPHERE("false");
    const float dir[3] = {1.0f, 0.0f, 0.0f};
    check c_on = run_check(on, "ball.center", TAN_VEC, dir, 0.003f, 32);
    check c_off = run_check(off, "ball.center", TAN_VEC, dir, 0.003f, 32);
    assert_true(c_on.adj_rel < 1e-4 && c_off.adj_rel < 1e-4);
    assert_true(c_on.fd_sum == c_off.fd_sum && c_on.block_rmse != c_off.block_rmse);
    /* the primal alike bit for bit */
    pn_scene *sa = NULL, *sb = NULL;
    assert_int_equal(pn_scene_load_string(ctx_, on, dir_, NULL, 0, &sa), PN_OK);
    assert_int_equal(pn_scene_load_string(ctx_, off, dir_, NULL, 0, &sb), PN_OK);
    enum { N = 32 * 32 * 3 };
    static float ia[N], ib[N];
    pn_render_options ro;
    memset(&ro, 0, sizeof ro);
    ro.spp = 16;
    ro.has_seed = 1;
    ro.seed = 3;
    assert_int_equal(pn_render(ctx_, sa, &ro, ia), PN_OK);
    assert_int_equal(pn_render(ctx_, sb, &ro, ib), PN_OK);
    assert_memory_equal(ia, ib, sizeof ia);
    pn_scene_destroy(sa);
    pn_scene_destroy(sb);
}

/* A plane filling the view under a point light, its bsdf perturbing the
 * shading frame: the perturbed normal follows the hit's uv (the plane
 * moving along its normal slides the hits over the map), the tangent frame
 * the normal map is given in (the plane turning about its normal), the
 * map's texels, a bump map's scale, and the nested bsdf's parameters; the
 * bump-terminator shadowing (on, Mitsuba's default) with them. */
#define PERTURBED_PLANE(bsdf)                                                                                  \
    "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA( \
        "40", "0,0,3", "0,0,0", "0,1,0", "box")                                                                 \
    "<emitter type='point' id='light'><point name='position' x='0.6' y='0.4' z='1.2'/>"                        \
    "<rgb name='intensity' value='5'/></emitter>"                                                               \
    "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='1.5'/></transform>" bsdf    \
    "</shape></scene>"

/* The light and the maps are smooth and 16 spp carry little noise: the
 * tolerances are 2-5x the errors measured (seed 11, given beside each).
 * They catch the terms that matter least: without the shadowing's cos_ob
 * partial the plane moving along its normal has block RMSE 1.9e-3 (the
 * mirror 3.2e-3), without the tangent frame's turn the turning plane 0.64. */
static void normalmap_plane(void **state)
{
    (void)state;
    static const char xml[] = PERTURBED_PLANE(
        "<bsdf type='normalmap' id='mat'><texture type='bitmap' name='normalmap'><string name='filename' "
        "value='normals.exr'/><boolean name='raw' value='true'/></texture>"
        "<bsdf type='roughplastic' id='inner'><rgb name='diffuse_reflectance' value='0.5,0.4,0.3'/>"
        "<float name='alpha' value='0.3'/></bsdf></bsdf>");
    const float up[3] = {0.0f, 0.0f, 1.0f};
    check c = run_check(xml, "plane.vertex_positions", TAN_VEC, up, 0.01f, 16);
    assert_true(fabs(c.fd_sum) > 0.1);
    assert_true(c.sum_rel_l1 < 5e-4 && c.block_rmse < 5e-4 && c.adj_rel < 1e-5); /* 3e-5, 1.1e-4, 2e-7 */
    c = run_check(xml, "plane.vertex_positions", TAN_ROT_Z, NULL, 0.005f, 16);
    assert_true(c.sum_rel_l1 < 1e-3 && c.block_rmse < 3e-3 && c.adj_rel < 1e-5); /* 2e-4, 8e-4, 1.2e-6 */
    c = run_check(xml, "mat.normalmap.data", TAN_CONST, NULL, 0.005f, 16);
    assert_true(c.sum_rel_l1 < 5e-4 && c.block_rmse < 2e-3 && c.adj_rel < 1e-5); /* 1e-4, 6e-4 */
    c = run_check(xml, "inner.diffuse_reflectance.value", TAN_CONST, NULL, 0.05f, 16);
    assert_true(c.sum_rel < 1e-4 && c.adj_rel < 1e-5);
}

static void bumpmap_plane(void **state)
{
    (void)state;
    static const char xml[] = PERTURBED_PLANE(
        "<bsdf type='bumpmap' id='mat'><texture type='bitmap'><string name='filename' value='height.exr'/>"
        "<string name='wrap_mode' value='clamp'/></texture><float name='scale' value='0.5'/>"
        "<bsdf type='diffuse' id='inner'><rgb name='reflectance' value='0.6'/></bsdf></bsdf>");
    const float up[3] = {0.0f, 0.0f, 1.0f};
    check c = run_check(xml, "plane.vertex_positions", TAN_VEC, up, 0.01f, 16);
    assert_true(fabs(c.fd_sum) > 0.1);
    assert_true(c.sum_rel_l1 < 5e-4 && c.block_rmse < 5e-4 && c.adj_rel < 1e-5); /* 1e-5, 1e-4 */
    /* the plane scaled and tilted: dp/du and dp/dv change */
    c = run_check(xml, "plane.vertex_positions", TAN_SCALE, NULL, 0.01f, 16);
    assert_true(c.sum_rel_l1 < 5e-4 && c.block_rmse < 5e-4 && c.adj_rel < 1e-5); /* 1e-4, 1e-4 */
    c = run_check(xml, "plane.vertex_positions", TAN_ROT_Y, NULL, 0.005f, 16);
    assert_true(c.sum_rel_l1 < 5e-4 && c.block_rmse < 5e-4 && c.adj_rel < 2e-5); /* 0, 4e-5, 2.7e-6 */
    const float shear[3] = {0.3f, -0.2f, 0.5f};
    c = run_check(xml, "plane.vertex_texcoords", TAN_VEC, shear, 0.002f, 16);
    assert_true(c.sum_rel_l1 < 5e-4 && c.block_rmse < 2e-3 && c.adj_rel < 2e-5); /* 1e-4, 3e-4, 3.8e-6 */
    c = run_check(xml, "mat.scale", TAN_CONST, NULL, 0.005f, 16);
    assert_true(fabs(c.fd_sum) > 0.1);
    assert_true(c.sum_rel_l1 < 5e-4 && c.block_rmse < 5e-4 && c.adj_rel < 1e-5);
    /* texels scaled about their mean: the gradient scales (a constant tangent would not change it) */
    c = run_check(xml, "mat.nested_texture.data", TAN_SCALE, NULL, 0.005f, 16);
    assert_true(fabs(c.fd_sum) > 0.1);
    assert_true(c.sum_rel_l1 < 5e-4 && c.block_rmse < 5e-4 && c.adj_rel < 1e-5);
    c = run_check(xml, "inner.reflectance.value", TAN_CONST, NULL, 0.05f, 16);
    assert_true(c.sum_rel < 1e-4 && c.adj_rel < 1e-5);
}

/* A normal-mapped diffuse sphere filling the view from the side (its poles,
 * where the tangent frame's azimuth swirls, out of view) under a point
 * light beside the camera (the shadow terminator out of view), moving and
 * growing: the sphere's tangent frame and uv carry the perturbed normal. */
static void normalmap_sphere(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"
        CAMERA("20", "4,0,0.3", "0,0,0.3", "0,0,1", "box")
        "<emitter type='point'><point name='position' x='4' y='0.6' z='1'/><rgb name='intensity' value='20'/></emitter>"
        "<shape type='sphere' id='ball'><float name='radius' value='2'/>"
        "<bsdf type='normalmap'><texture type='bitmap' name='normalmap'><string name='filename' value='normals.exr'/>"
        "<string name='wrap_mode' value='repeat'/></texture><bsdf type='diffuse'/></bsdf></shape></scene>";
    const float dir[3] = {0.0f, 1.0f, 0.3f};
    check c = run_check(xml, "ball.center", TAN_VEC, dir, 0.003f, 16);
    assert_true(fabs(c.fd_sum) > 0.1);
    assert_true(c.sum_rel_l1 < 2e-3 && c.block_rmse < 2e-3 && c.adj_rel < 1e-5);
    c = run_check(xml, "ball.radius", TAN_CONST, NULL, 0.003f, 16);
    assert_true(c.sum_rel_l1 < 2e-3 && c.block_rmse < 2e-3 && c.adj_rel < 1e-5);
}

/* A normal-mapped mirror under the smooth environment map: the reflected
 * direction follows the perturbed normal as the plane slides (the delta
 * lobe's direction and the shadowing's cos_ob with it). */
static void normalmap_mirror(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "30", "0,0,3", "0,0,0", "0,1,0", "box")
        "<emitter type='envmap'><string name='filename' value='env.exr'/></emitter>"
        "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='1.5'/></transform>"
        "<bsdf type='normalmap'><texture type='bitmap' name='normalmap'><string name='filename' value='normals.exr'/>"
        "</texture><bsdf type='conductor' id='inner'/></bsdf></shape></scene>";
    const float up[3] = {0.0f, 0.0f, 1.0f};
    check c = run_check(xml, "plane.vertex_positions", TAN_VEC, up, 0.01f, 16);
    assert_true(fabs(c.fd_sum) > 0.1);
    assert_true(c.sum_rel_l1 < 5e-4 && c.block_rmse < 2e-3 && c.adj_rel < 1e-5); /* 0, 6e-4, 2.7e-7 */
}

/* A PLY sheet's vertex colours (mesh_attribute) as the diffuse
 * reflectance and its one-channel attribute as a blend weight, under a
 * point light: linear in the attribute values; the sheet sliding in its
 * plane moves the barycentrics of every hit. */
static void mesh_attribute_sheet(void **state)
{
    (void)state;
    static const char xml[] =
        "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>" CAMERA(
            "40", "0,0,3", "0,0,0", "0,1,0", "box")
        "<emitter type='point'><point name='position' x='0.6' y='0.4' z='1.2'/><rgb name='intensity' value='5'/></emitter>"
        "<shape type='ply' id='sheet'><string name='filename' value='sheet.ply'/>"
        "<bsdf type='blendbsdf'><texture type='mesh_attribute' name='weight'><string name='name' value='vertex_w'/>"
        "</texture><bsdf type='diffuse'><texture type='mesh_attribute' name='reflectance'>"
        "<string name='name' value='vertex_color'/></texture></bsdf>"
        "<bsdf type='diffuse'><rgb name='reflectance' value='0.9,0.1,0.1'/></bsdf></bsdf></shape></scene>";
    check c = run_check(xml, "sheet.vertex_color", TAN_CONST, NULL, 0.05f, 16);
    assert_true(c.sum_rel < 1e-4 && c.adj_rel < 1e-5);
    c = run_check(xml, "sheet.vertex_w", TAN_CONST, NULL, 0.05f, 16);
    assert_true(c.sum_rel < 1e-4 && c.adj_rel < 1e-5);
    const float dir[3] = {0.3f, 0.2f, 0.0f};
    c = run_check(xml, "sheet.vertex_positions", TAN_VEC, dir, 0.01f, 16);
    assert_true(fabs(c.fd_sum) > 0.1);
    assert_true(c.sum_rel_l1 < 5e-4 && c.block_rmse < 6e-3 && c.adj_rel < 1e-5); /* 1e-4, 2.3e-3, 2.2e-7 */
}

/* The gradient of an L2 loss against finite differences of the loss: with
 * the adjoint 2 (I - T) / N, backward gives d loss / d rho. */
static void l2_loss_gradient(void **state)
{
    (void)state;
    pn_scene *sc = NULL;
    assert_int_equal(pn_scene_load_string(ctx_, plane_point, dir_, NULL, 0, &sc), PN_OK);
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "mat.reflectance.value", &idx), PN_OK);
    size_t n = 32 * 32 * 3;
    float *img = malloc(n * sizeof(float)), *target = malloc(n * sizeof(float)), *adj = malloc(n * sizeof(float));
    pn_render_options ro;
    memset(&ro, 0, sizeof ro);
    ro.spp = 16;
    ro.has_seed = 1;
    ro.seed = 3;
    float rho[3] = {0.7f, 0.7f, 0.7f}, tgt[3] = {0.4f, 0.5f, 0.9f};
    assert_int_equal(pn_scene_param_set(sc, idx, tgt), PN_OK);
    assert_int_equal(pn_scene_commit(ctx_, sc), PN_OK);
    assert_int_equal(pn_render(ctx_, sc, &ro, target), PN_OK);
    double loss[2];
    for (int k = 0; k < 2; ++k) {
        float r[3];
        for (int c = 0; c < 3; ++c) r[c] = rho[c] + (k ? -1.0f : 1.0f) * 0.01f;
        pn_scene_param_set(sc, idx, r);
        pn_scene_commit(ctx_, sc);
        pn_render(ctx_, sc, &ro, img);
        double l = 0.0;
        for (size_t i = 0; i < n; ++i) l += sqr_d((double)img[i] - (double)target[i]);
        loss[k] = l / (double)n;
    }
    pn_scene_param_set(sc, idx, rho);
    pn_scene_commit(ctx_, sc);
    pn_render(ctx_, sc, &ro, img);
    for (size_t i = 0; i < n; ++i) adj[i] = 2.0f * (img[i] - target[i]) / (float)n;
    float **g = calloc(pn_scene_param_count(sc), sizeof(float *));
    float grad[3];
    g[idx] = grad;
    pn_derivative_options o;
    memset(&o, 0, sizeof o);
    o.spp = 16;
    o.has_seed = 1;
    o.seed = 3;
    assert_int_equal(pn_render_backward(ctx_, sc, adj, &o, g), PN_OK);
    double fd = (loss[0] - loss[1]) / 0.02, sum = (double)grad[0] + (double)grad[1] + (double)grad[2];
    /* the loss is quadratic in rho, so the central difference is exact */
    assert_true(fabs(sum - fd) < 1e-4 * fabs(fd) + 1e-9);
    free(g);
    free(img);
    free(target);
    free(adj);
    pn_scene_destroy(sc);
}

/* Backward is bit-identical for a seed and thread count. */
static void backward_deterministic(void **state)
{
    (void)state;
    pn_scene *sc = NULL;
    assert_int_equal(pn_scene_load_string(ctx_, plane_point, dir_, NULL, 0, &sc), PN_OK);
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "plane.vertex_positions", &idx), PN_OK);
    size_t n = 32 * 32 * 3;
    float *adj = malloc(n * sizeof(float));
    for (size_t i = 0; i < n; ++i) adj[i] = (float)(i % 7) * 0.1f - 0.2f;
    float a[12], b[12];
    float **g = calloc(pn_scene_param_count(sc), sizeof(float *));
    pn_derivative_options o;
    memset(&o, 0, sizeof o);
    o.spp = 8;
    g[idx] = a;
    assert_int_equal(pn_render_backward(ctx_, sc, adj, &o, g), PN_OK);
    g[idx] = b;
    assert_int_equal(pn_render_backward(ctx_, sc, adj, &o, g), PN_OK);
    assert_memory_equal(a, b, sizeof a);
    assert_true(a[2] != 0.0f);
    free(g);
    free(adj);
    pn_scene_destroy(sc);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(linear_parameters),
        cmocka_unit_test(plane_along_normal_point_light),
        cmocka_unit_test(plane_along_normal_spot_light),
        cmocka_unit_test(plane_along_normal_textured_lights),
        cmocka_unit_test(plane_along_normal_area_light),
        cmocka_unit_test(roughconductor_alpha),
        cmocka_unit_test(textured_plane_sliding),
        cmocka_unit_test(sphere_under_envmap),
        cmocka_unit_test(roughplastic_sphere_under_envmap),
        cmocka_unit_test(mesh_sphere_rotating_under_envmap),
        cmocka_unit_test(sphere_through_near_mirror),
        cmocka_unit_test(anisotropic_plane_turning),
        cmocka_unit_test(anisotropic_sphere_under_envmap),
        cmocka_unit_test(blendbsdf_plane),
        cmocka_unit_test(mask_plane),
        cmocka_unit_test(delta_lobes),
        cmocka_unit_test(rough_glass_antithetic),
        cmocka_unit_test(normalmap_plane),
        cmocka_unit_test(bumpmap_plane),
        cmocka_unit_test(normalmap_mirror),
        cmocka_unit_test(normalmap_sphere),
        cmocka_unit_test(mesh_attribute_sheet),
        cmocka_unit_test(l2_loss_gradient),
        cmocka_unit_test(backward_deterministic),
    };
    if (getenv("PN_TEST_FILTER")) cmocka_set_test_filter(getenv("PN_TEST_FILTER"));
    return run_test_shard(argc, argv, tests, setup, teardown);
}
