/* Emitter outlines: the derivative of scenes whose smooth part is carried by
 * the boundary at an area light's outline (docs/derivatives.md, "Emitter
 * outlines"), with the emitter-outline estimator on (integrator
 * emitter_outlines = true, the default) and off (the indirect term alone
 * samples the outlines). Per scene and setting: the 4x4-block and per-pixel
 * relative RMSE of the whole forward derivative (C + P + B at --spp samples
 * per pixel per term) against central finite differences (common random
 * numbers, --fd-spp, step --h), the median (and range) over --seeds seeds, and the time
 * of the derivative relative to the primal render at equal spp (medians
 * over the same runs, primal and derivative renders alternating). The
 * reference's own noise is printed too (two FD seeds against each other).
 *
 * Options: `bench_emitter_outline --help`. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench_util.h"
#include "penumbra/penumbra.h"

#define OPEN(md)                                                                                             \
    "<scene version='3.0.0'><default name='outlines' value='true'/><default name='res' value='64'/>"                                         \
    "<integrator type='prb_projective'><integer name='max_depth' value='" md "'/>"                           \
    "<boolean name='emitter_outlines' value='$outlines'/></integrator>"                                      \
    "<sensor type='perspective'><float name='fov' value='30'/>"                                              \
    "<transform name='to_world'><lookat origin='0,-0.01,4' target='0,0,0' up='0,1,0'/></transform>"          \
    "<film type='hdrfilm'><integer name='width' value='$res'/><integer name='height' value='$res'/>"   \
    "<rfilter type='box'/></film></sensor>"
#define LIGHT(id, inner)                                                                                     \
    "<shape type='rectangle' id='" id "'><transform name='to_world'><scale value='0.3'/>"                    \
    "<rotate x='1' angle='180'/><translate x='0.6' z='3'/></transform>" inner "</shape>"
#define RADIANCE "<emitter type='area'><rgb name='radiance' value='20'/></emitter>"
#define PLANE "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='3'/></transform><bsdf type='diffuse'/></shape>"
#define BALL                                                                                                 \
    "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"                  \
    "<transform name='to_world'><scale value='0.25'/><translate x='0.3' z='1.2'/></transform>"              \
    "<bsdf type='diffuse'/></shape>"

typedef struct bscene {
    const char *name, *xml, *key;
    float t[3];
} bscene;

static const bscene SCENES[] = {
    /* the floor moving off its plane toward a small light, under a static occluder */
    {"receiver", OPEN("2") LIGHT("light", RADIANCE) BALL PLANE "</scene>", "plane.vertex_positions", {0, 0, 1}},
    /* the light moving down toward the floor */
    {"light", OPEN("2") LIGHT("light", RADIANCE) BALL PLANE "</scene>", "light.vertex_positions", {0, 0, -1}},
    /* a glowing cube (a closed emitting mesh: its silhouette edges) behind the camera, moving sideways */
    {"mesh", OPEN("2")
     "<shape type='cube' id='glow'><transform name='to_world'><scale value='0.2'/><rotate z='1' angle='30'/>"
     "<translate x='0.3' z='4.6'/></transform><bsdf type='diffuse'><rgb name='reflectance' value='0'/></bsdf>"
     "<emitter type='area'><rgb name='radiance' value='40'/></emitter></shape>" BALL PLANE "</scene>",
     "glow.vertex_positions", {1, 0, 0}},
    /* a glowing sphere (its contour) behind the camera, moving sideways */
    {"sphere", OPEN("2")
     "<shape type='sphere' id='glow'><point name='center' x='0.3' y='0' z='4.6'/><float name='radius' value='0.25'/>"
     "<bsdf type='diffuse'><rgb name='reflectance' value='0'/></bsdf>"
     "<emitter type='area'><rgb name='radiance' value='40'/></emitter></shape>" BALL PLANE "</scene>",
     "glow.center", {1, 0, 0}},
    /* a textured light (two texels, filtered: a ramp across it), the floor moving toward it */
    {"textured", OPEN("2")
     LIGHT("light", "<emitter type='area'><texture type='bitmap' name='radiance'>"
                    "<string name='filename' value='loader/tex.pfm'/></texture></emitter>") BALL PLANE "</scene>",
     "plane.vertex_positions", {0, 0, 1}},
    /* one more bounce: the receiver under the light with max_depth 3 */
    {"receiver-d3", OPEN("3") LIGHT("light", RADIANCE) BALL PLANE "</scene>", "plane.vertex_positions", {0, 0, 1}},
};

typedef struct opts {
    uint32_t spp, fd_spp, seeds;
    float h;
    const char *only, *res;
} opts;

static pn_scene *load(pn_context *ctx, const bscene *b, const opts *o, bool outlines)
{
    pn_define d[2] = {{"outlines", outlines ? "true" : "false"}, {"res", o->res}};
    pn_scene *sc = NULL;
    if (pn_scene_load_string(ctx, b->xml, PN_BENCH_DATA, d, 2, &sc) != PN_OK ||
        pn_scene_commit(ctx, sc) != PN_OK) {
        fprintf(stderr, "bench_emitter_outline: %s\n", pn_context_message(ctx));
        exit(1);
    }
    return sc;
}

static void check(pn_context *ctx, pn_status st)
{
    if (st == PN_OK) return;
    fprintf(stderr, "bench_emitter_outline: %s\n", pn_context_message(ctx));
    exit(1);
}

/* (I(+h) - I(-h)) / 2h at fd_spp with the given seed. */
static void fd_image(pn_context *ctx, pn_scene *sc, uint32_t idx, const float *t, uint32_t size, const opts *o,
                     uint64_t seed, size_t n, double *out)
{
    float *p0 = malloc(sizeof(float) * size), *p = malloc(sizeof(float) * size);
    float *ip = malloc(sizeof(float) * n), *im = malloc(sizeof(float) * n);
    pn_scene_param_get(sc, idx, p0);
    pn_render_options ro;
    memset(&ro, 0, sizeof ro);
    ro.spp = o->fd_spp;
    ro.has_seed = 1;
    ro.seed = seed;
    for (int sg = -1; sg <= 1; sg += 2) {
        for (uint32_t i = 0; i < size; ++i) p[i] = p0[i] + (float)sg * o->h * t[i];
        check(ctx, pn_scene_param_set(sc, idx, p));
        check(ctx, pn_scene_commit(ctx, sc));
        check(ctx, pn_render(ctx, sc, &ro, sg < 0 ? im : ip));
    }
    check(ctx, pn_scene_param_set(sc, idx, p0));
    check(ctx, pn_scene_commit(ctx, sc));
    for (size_t i = 0; i < n; ++i) out[i] = ((double)ip[i] - (double)im[i]) / (2.0 * (double)o->h);
    free(p0);
    free(p);
    free(ip);
    free(im);
}

/* Relative RMSE of a against ref over B x B block sums (B = 1: per pixel). */
static double rel_rmse(const double *a, const double *ref, uint32_t W, uint32_t H, uint32_t B)
{
    double e2 = 0.0, r2 = 0.0;
    for (uint32_t by = 0; by + B <= H; by += B)
        for (uint32_t bx = 0; bx + B <= W; bx += B)
            for (int c = 0; c < 3; ++c) {
                double sa = 0.0, sr = 0.0;
                for (uint32_t y = by; y < by + B; ++y)
                    for (uint32_t x = bx; x < bx + B; ++x) {
                        size_t i = 3u * ((size_t)y * W + x) + (size_t)c;
                        sa += a[i];
                        sr += ref[i];
                    }
                e2 += (sa - sr) * (sa - sr);
                r2 += sr * sr;
            }
    return sqrt(e2 / r2);
}

static double primal_seconds(pn_context *ctx, pn_scene *sc, uint32_t spp, float *img)
{
    pn_render_options ro;
    memset(&ro, 0, sizeof ro);
    ro.spp = spp;
    double t0 = bench_now();
    check(ctx, pn_render(ctx, sc, &ro, img));
    return bench_now() - t0;
}

static void run_scene(pn_context *ctx, const bscene *b, const opts *o)
{
    pn_scene *ref = load(ctx, b, o, true);
    pn_scene_info info;
    pn_scene_get_info(ref, &info);
    uint32_t W = info.width, H = info.height, idx;
    size_t n = (size_t)W * H * 3u;
    check(ctx, pn_scene_param_find(ref, b->key, &idx));
    pn_param_info pi;
    pn_scene_param_info(ref, idx, &pi);
    float *t = malloc(sizeof(float) * pi.size);
    for (uint32_t i = 0; i < pi.size; ++i) t[i] = b->t[i % 3];
    double *fd = malloc(sizeof(double) * n), *fd2 = malloc(sizeof(double) * n), *fw = malloc(sizeof(double) * n);
    float *img = malloc(sizeof(float) * n);
    fd_image(ctx, ref, idx, t, pi.size, o, 9, n, fd);
    fd_image(ctx, ref, idx, t, pi.size, o, 10, n, fd2);
    pn_scene_destroy(ref);
    /* two references' difference over sqrt 2: one reference's own noise */
    printf("%-12s FD reference noise: blocks %.4f, pixels %.4f\n", b->name,
           rel_rmse(fd2, fd, W, H, 4) / sqrt(2.0), rel_rmse(fd2, fd, W, H, 1) / sqrt(2.0));
    for (int on = 0; on <= 1; ++on) {
        pn_scene *sc = load(ctx, b, o, on != 0);
        double blk[64], pix[64], ratio[64], tc[64], tpb[64];
        uint32_t ns = o->seeds > 64 ? 64 : o->seeds;
        for (uint32_t k = 0; k < ns; ++k) {
            double tp = primal_seconds(ctx, sc, o->spp, img);
            pn_derivative_options d;
            memset(&d, 0, sizeof d);
            d.spp = o->spp;
            d.has_seed = 1;
            d.seed = 100 + k;
            double t0 = bench_now();
            check(ctx, pn_render_forward(ctx, sc, idx, t, &d, img));
            double tf = bench_now() - t0;
            for (size_t i = 0; i < n; ++i) fw[i] = (double)img[i];
            blk[k] = rel_rmse(fw, fd, W, H, 4);
            pix[k] = rel_rmse(fw, fd, W, H, 1);
            ratio[k] = tf / tp;
            /* the continuous pass alone, then the boundary terms alone */
            d.sppp = d.sppi = PN_SPP_OFF;
            t0 = bench_now();
            check(ctx, pn_render_forward(ctx, sc, idx, t, &d, img));
            tc[k] = (bench_now() - t0) / tp;
            d.sppp = d.sppi = 0;
            d.sppc = PN_SPP_OFF;
            t0 = bench_now();
            check(ctx, pn_render_forward(ctx, sc, idx, t, &d, img));
            tpb[k] = (bench_now() - t0) / tp;
        }
        double med = bench_median(blk, ns); /* sorts blk */
        printf("%-12s outlines %-3s  block rmse %.4f (%.4f-%.4f)  pixel rmse %.4f  time / primal %.2f (C %.2f, "
               "P+B %.2f)\n",
               b->name, on ? "on" : "off", med, blk[0], blk[ns - 1], bench_median(pix, ns), bench_median(ratio, ns),
               bench_median(tc, ns), bench_median(tpb, ns));
        fflush(stdout);
        pn_scene_destroy(sc);
    }
    free(t);
    free(fd);
    free(fd2);
    free(fw);
    free(img);
}

static const char USAGE[] =
    "usage: bench_emitter_outline [--spp N] [--fd-spp N] [--h H] [--seeds S] [--scene NAME] [--res R]\n"
    "The forward derivative (C + P + B, N samples per pixel per term, default 64) of scenes lit through an\n"
    "area light's outline, with the emitter-outline estimator on and off: 4x4-block and per-pixel relative\n"
    "RMSE against central differences (fd-spp 4096, h 0.01), medians over S seeds (3), and the time\n"
    "relative to the primal at equal spp, on R x R images (64). Scenes: receiver, light, mesh, sphere,\n"
    "textured, receiver-d3.\n";

int main(int argc, char **argv)
{
    int a = bench_args(argc, argv, USAGE);
    if (a >= 0) return a;
    opts o = {64, 4096, 3, 0.01f, NULL, "64"};
    for (int i = 1; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--spp")) o.spp = (uint32_t)atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--fd-spp")) o.fd_spp = (uint32_t)atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--h")) o.h = (float)atof(argv[i + 1]);
        else if (!strcmp(argv[i], "--seeds")) o.seeds = (uint32_t)atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--scene")) o.only = argv[i + 1];
        else if (!strcmp(argv[i], "--res")) o.res = argv[i + 1];
        else return bench_unknown(argv[0], argv[i], USAGE);
    }
    if (o.seeds < 1) o.seeds = 1;
    pn_context *ctx = NULL;
    if (pn_context_create(0, &ctx) != PN_OK) return 1;
    for (size_t k = 0; k < sizeof SCENES / sizeof SCENES[0]; ++k)
        if (!o.only || !strcmp(o.only, SCENES[k].name)) run_scene(ctx, &SCENES[k], &o);
    pn_context_destroy(ctx);
    return 0;
}
