/* Boundary-term noise at equal time: the paper's test setup (a shape in
 * front of a uniform area emitter, seen reflected in a rough conductor
 * plane, GGX alpha 0.005) with three meshes of increasing complexity (an
 * icosphere, the torus knot of the demo, and Spot from ../shared/data when
 * it is there), derivative with respect to the shape's horizontal
 * translation. For guiding `none`, the uniform `grid`, the projective grid
 * and the projective octree (guiding_proj), the indirect term's forward
 * derivative image at equal total time (construction included) is
 * compared with a high-spp central-difference reference (common random
 * numbers): MAE and RMSE. Prints a table and writes PNG panels
 * (reference, each method, each error) with the diverging colour map.
 *
 * Only the indirect term is compared (guiding touches nothing else): the
 * reference is the FD image minus the continuous and primary terms at
 * --cp-spp, and each method renders the indirect term alone.
 *
 * Options: USAGE below (`bench_boundary --help`). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "api/pn_scene.h"
#include "bench_util.h"
#include "core/image.h"
#include "io/mesh_io.h"
#include "scene/builtin.h"
#include "scene/procedural.h"

/* The demo scene at a given resolution, with the knot replaced by the mesh
 * `ico` (an OBJ path, scaled by `size`) when it is given. */
static struct pn_scene *make_scene(pn_context *ctx, uint32_t w, const char *ico, float size)
{
    struct pn_scene *sc = calloc(1, sizeof *sc);
    sc->ctx = ctx;
    if (scene_build_builtin(&sc->s, "demo", &ctx->err) != PN_OK) return NULL;
    sc->s.sensor.width = w;
    sc->s.sensor.height = w * 3 / 4;
    if (ico) {
        shape *k = &sc->s.shapes[0];
        free(k->positions);
        free(k->normals);
        free(k->texcoords);
        free(k->faces);
        k->positions = k->normals = k->texcoords = NULL;
        k->faces = NULL;
        if (mesh_read_obj(ico, k, &ctx->err) != PN_OK) return NULL;
        mat4 m = mat4_identity();
        m.m[0][0] = m.m[1][1] = m.m[2][2] = size;
        m.m[1][3] = 0.9f;
        m.m[2][3] = -0.6f;
        mesh_transform(k, m);
    }
    if (scene_commit_all(ctx, sc) != PN_OK) return NULL;
    return sc;
}

typedef struct method {
    const char *name;
    guiding_mode guiding;
    bool proj;
    uint32_t spc;            /* uniform grid: samples per cell */
    const char *tag;
} method;

static void metrics(const float *a, const double *ref, size_t n, double *mae, double *rmse)
{
    double s1 = 0.0, s2 = 0.0;
    for (size_t i = 0; i < n; ++i) {
        double d = (double)a[i] - ref[i];
        s1 += fabs(d);
        s2 += d * d;
    }
    *mae = s1 / (double)n;
    *rmse = sqrt(s2 / (double)n);
}

static uint64_t bench_seed = 3;

/* the reference's central-difference step (--fd-step) */
static float fd_step = 0.0025f;


/* Whether the comma-separated `list` names `tag`. */
static bool has_tag(const char *list, const char *tag)
{
    size_t n = strlen(tag);
    for (const char *p = list; *p;) {
        const char *e = strchr(p, ',');
        size_t len = e ? (size_t)(e - p) : strlen(p);
        if (len == n && !strncmp(p, tag, n)) return true;
        if (!e) break;
        p = e + 1;
    }
    return false;
}

/* Time of one forward derivative (construction included); *build gets
 * the guiding construction's share. */
static double forward_time(pn_context *ctx, struct pn_scene *sc, uint32_t index, const float *t, uint32_t sppi,
                           uint32_t sppc, float *img, double *build)
{
    pn_derivative_options o;
    memset(&o, 0, sizeof o);
    o.sppc = sppc ? sppc : PN_SPP_OFF;
    o.sppp = sppc ? sppc : PN_SPP_OFF;
    o.sppi = sppi ? sppi : PN_SPP_OFF;
    o.has_seed = 1;
    o.seed = bench_seed;
    double t0 = bench_now();
    if (pn_render_forward(ctx, sc, index, t, &o, img) != PN_OK) {
        fprintf(stderr, "bench_boundary: %s\n", pn_context_message(ctx));
        return -1.0;
    }
    double dt = bench_now() - t0;
    pn_render_stats rs;
    pn_context_render_stats(ctx, &rs);
    *build = rs.guiding_seconds;
    return dt;
}

/* Central differences of the primal image along `t` at the parameter
 * value p0 (step fd_step, common random numbers: one seed for both sides):
 * `ip` gets the image at p0 + h t, `im` at p0 - h t. Leaves the scene at p0. */
static void fd_image(pn_context *ctx, struct pn_scene *sc, uint32_t idx, const float *p0, const float *t, uint32_t size,
                     uint32_t spp, uint64_t seed, float *ip, float *im)
{
    float *p = malloc(sizeof(float) * size);
    pn_render_options ro;
    memset(&ro, 0, sizeof ro);
    ro.spp = spp;
    ro.has_seed = 1;
    ro.seed = seed;
    for (int sg = -1; sg <= 1; sg += 2) {
        for (uint32_t i = 0; i < size; ++i) p[i] = p0[i] + (float)sg * fd_step * t[i];
        pn_scene_param_set(sc, idx, p);
        pn_scene_commit(ctx, sc);
        pn_render(ctx, sc, &ro, sg < 0 ? im : ip);
    }
    pn_scene_param_set(sc, idx, p0);
    pn_scene_commit(ctx, sc);
    free(p);
}

/* One PNG panel; a panel that cannot be written (a missing --out folder)
 * is reported, and the benchmark goes on. */
static void write_panel(const char *path, uint32_t w, uint32_t h, const float *img, float range)
{
    errbuf err;
    if (image_write_diverging_png(path, w, h, img, range, &err) != PN_OK)
        fprintf(stderr, "bench_boundary: %s\n", err.msg);
}

/* A float EXR for analysis elsewhere (--exr); a failure is reported, and
 * the benchmark goes on. */
static void write_exr(const char *path, uint32_t w, uint32_t h, float *img)
{
    errbuf err;
    image im = {w, h, 3, img};
    if (image_write(path, &im, &err) != PN_OK) fprintf(stderr, "bench_boundary: %s\n", err.msg);
}

static const char USAGE[] =
    "usage: bench_boundary [--res W] [--ref-spp N] [--cp-spp N] [--sppi N] [--seed S] [--seeds N]\n"
    "                      [--leaf-spp N] [--mix A] [--grid-share S] [--point-threshold T] [--seed-spp N]\n"
    "                      [--scene NAME] [--methods LIST] [--ref-check 1] [--pairs 1] [--equal-spp 1]\n"
    "                      [--fd-step H] [--ref-cache DIR] [--out DIR] [--exr DIR]\n"
    "The indirect boundary term of the paper's test setup (icosphere, torus knot, Spot) at equal time for\n"
    "guiding none, uniform grid (5 and 64 per cell), projective grid and projective octree, against a\n"
    "central-difference reference: MAE, RMSE, construction time; PNG panels in --out (default .).\n"
    "  --res W            film width (height 3/4 of it; default 160)\n"
    "  --ref-spp N        the reference's spp (16384); --cp-spp N its continuous and primary terms' (1024)\n"
    "  --fd-step H        the reference's central-difference step in world units (0.0025, about a sixth of a\n"
    "                     pixel at the shapes): a silhouette within H of a pixel's border spreads its derivative\n"
    "                     over both pixels, so a larger step has more bias there; the noise grows as\n"
    "                     1 / sqrt(H spp)\n"
    "  --sppi N           the unguided run's indirect spp, which sets the time budget (256)\n"
    "  --seed S --seeds N render seeds S .. S+N-1 (3, 1; N <= 16): a row per seed, then medians and the\n"
    "                     bars' ratios (projective grid's MAE gain over the uniform grids, octree's RMSE gain\n"
    "                     over the projective grid)\n"
    "  --leaf-spp N --mix A --grid-share S --point-threshold T\n"
    "                     the integrator's octree_leaf_spp, guiding_mix, octree_grid_share, octree_point_threshold\n"
    "  --seed-spp N       the integrator's proj_seed_spp: projection seeds per pixel (default a quarter of the\n"
    "                     indirect samples)\n"
    "  --scene NAME       knot, icosphere or spot only\n"
    "  --methods LIST     comma-separated: none, grid5, grid64, projgrid, octree (none always runs)\n"
    "  --ref-check 1      also print the reference's own noise: the error between it and a second one from\n"
    "                     other seeds, over sqrt 2 (the floor under every method's error)\n"
    "  --pairs 1          also each method's error without the reference: the difference between the images\n"
    "                     of seeds S and S+1, S+2 and S+3, ... over sqrt 2 (an unbiased estimator's own noise;\n"
    "                     the reference's finite-difference bias does not enter), with its medians and ratios\n"
    "  --equal-spp 1      every method at --sppi instead of equal time\n"
    "  --ref-cache DIR    keep each scene's finite-difference image as a float EXR in DIR, named by scene,\n"
    "                     resolution, spp, step and first seed, and read it from there when\n"
    "                     it exists (minutes each); the continuous and primary terms are rendered every run\n"
    "  --out DIR          where the PNG panels go (.)\n"
    "  --exr DIR          also write every run's image (each method and seed) as a float EXR in DIR, named\n"
    "                     boundary_SCENE_METHOD_SEED.exr, and the reference as boundary_SCENE_reference.exr\n";

int main(int argc, char **argv)
{
    int a = bench_args(argc, argv, USAGE);
    if (a >= 0) return a;
    float mix = 0.0f, grid_share = -1.0f, point_threshold = -1.0f;
    uint64_t first_seed = 3;
    bool ref_check = false, equal_spp = false, pairs = false;
    uint32_t nseeds = 1;
    uint32_t res = 160, ref_spp = 16384, sppi = 256, leaf_spp = 0, cp_spp = 1024, seed_spp = 0;
    const char *out = ".", *exr_dir = NULL, *only_scene = NULL, *only_methods = NULL, *ref_cache = NULL;
    const char *ico = PN_BENCH_DATA "/boundary/icosphere.obj";
    for (int i = 1; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--res")) res = (uint32_t)atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--ref-spp")) ref_spp = (uint32_t)atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--sppi")) sppi = (uint32_t)atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--out")) out = argv[i + 1];
        else if (!strcmp(argv[i], "--exr")) exr_dir = argv[i + 1];
        else if (!strcmp(argv[i], "--seed")) first_seed = (uint64_t)atoll(argv[i + 1]);
        else if (!strcmp(argv[i], "--seeds")) nseeds = (uint32_t)atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--leaf-spp")) leaf_spp = (uint32_t)atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--seed-spp")) seed_spp = (uint32_t)atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--cp-spp")) cp_spp = (uint32_t)atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--scene")) only_scene = argv[i + 1];
        else if (!strcmp(argv[i], "--mix")) mix = (float)atof(argv[i + 1]);
        else if (!strcmp(argv[i], "--grid-share")) grid_share = (float)atof(argv[i + 1]);
        else if (!strcmp(argv[i], "--point-threshold")) point_threshold = (float)atof(argv[i + 1]);
        else if (!strcmp(argv[i], "--methods")) only_methods = argv[i + 1];
        else if (!strcmp(argv[i], "--ref-check")) ref_check = atoi(argv[i + 1]) != 0;
        else if (!strcmp(argv[i], "--equal-spp")) equal_spp = atoi(argv[i + 1]) != 0;
        else if (!strcmp(argv[i], "--pairs")) pairs = atoi(argv[i + 1]) != 0;
        else if (!strcmp(argv[i], "--ref-cache")) ref_cache = argv[i + 1];
        else if (!strcmp(argv[i], "--fd-step")) fd_step = (float)atof(argv[i + 1]);
        else return bench_unknown(argv[0], argv[i], USAGE);
    }
    if (!(fd_step > 0.0f && fd_step < 1.0f)) {
        fprintf(stderr, "bench_boundary: --fd-step must lie in (0, 1)\n");
        return 2;
    }
    if (nseeds < 1) nseeds = 1;
    if (nseeds > 16) nseeds = 16;
    pn_context *ctx = NULL;
    if (pn_context_create(0, &ctx) != PN_OK) return 1;
    const char *scenes[3] = {"knot", "icosphere", "spot"};
    const char *spot = PN_BENCH_DATA "/../../../shared/data/meshes/spot_triangulated.obj";
    FILE *sf = fopen(spot, "rb");
    int nscenes = sf ? 3 : 2;
    if (sf) fclose(sf);
    const method methods[5] = {{"none", GUIDING_NONE, false, 1, "none"},
                               {"uniform grid/5", GUIDING_GRID, false, 5, "grid5"},
                               {"uniform grid/64", GUIDING_GRID, false, 64, "grid64"},
                               {"projective grid", GUIDING_GRID, true, 1, "projgrid"},
                               {"proj. octree", GUIDING_OCTREE, true, 1, "octree"}};
    printf("bench_boundary: %ux%u, indirect term only; reference: central differences (step %g) at %u spp minus the "
           "continuous and primary terms at %u spp; methods at equal %s (unguided sppi %u)\n",
           res, res * 3 / 4, (double)fd_step, ref_spp, cp_spp, equal_spp ? "spp" : "time", sppi);
    printf("%-10s %-15s %4s %6s %9s %9s %11s %11s\n", "scene", "method", "seed", "sppi", "time s", "build s", "MAE", "RMSE");
    static char summary[64][160];
    int summary_n = 0;
    for (int k = 0; k < nscenes; ++k) {
        if (only_scene && strcmp(only_scene, scenes[k]) != 0) continue;
        struct pn_scene *sc = make_scene(ctx, res, k == 1 ? ico : (k == 2 ? spot : NULL), k == 2 ? 0.9f : 0.55f);
        if (!sc) {
            fprintf(stderr, "bench_boundary: %s\n", pn_context_message(ctx));
            return 1;
        }
        uint32_t idx;
        if (pn_scene_param_find(sc, "knot.vertex_positions", &idx) != PN_OK) return 1;
        pn_param_info pi;
        pn_scene_param_info(sc, idx, &pi);
        float *t = malloc(sizeof(float) * pi.size), *p0 = malloc(sizeof(float) * pi.size);
        for (uint32_t i = 0; i < pi.size; ++i) t[i] = i % 3 == 0 ? 1.0f : 0.0f;
        pn_scene_param_get(sc, idx, p0);
        size_t n = (size_t)sc->s.sensor.width * sc->s.sensor.height * 3u;
        float *ip = malloc(n * sizeof(float)), *im = malloc(n * sizeof(float)), *img = malloc(n * sizeof(float));
        float *best = malloc(n * sizeof(float));
        double *ref = malloc(n * sizeof(double));
        /* the indirect term's reference: FD minus the continuous and
         * primary terms (which guiding does not touch) at cp_spp; the cache
         * keeps the FD image only (it depends on the primal renderer alone),
         * so that a change to a derivative term never leaves it stale */
        bench_seed = first_seed; /* every scene's reference the same, whichever scenes run */
        float *reff = malloc(n * sizeof(float));
        char cache[512] = "";
        if (ref_cache)
            snprintf(cache, sizeof cache, "%s/boundary_fd_%s_%u_%u_h%g_%llu.exr", ref_cache, scenes[k], res, ref_spp,
                     (double)fd_step, (unsigned long long)first_seed);
        image cached = {0};
        errbuf cerr;
        if (ref_cache && image_read(cache, true, &cached, &cerr) == PN_OK && cached.channels == 3 &&
            (size_t)cached.width * cached.height * 3u == n) {
            memcpy(reff, cached.data, n * sizeof(float));
            fprintf(stderr, "bench_boundary: finite differences read from %s\n", cache);
        } else {
            fd_image(ctx, sc, idx, p0, t, pi.size, ref_spp, 1, ip, im);
            for (size_t i = 0; i < n; ++i)
                reff[i] = (float)(((double)ip[i] - (double)im[i]) / (2.0 * (double)fd_step));
            if (ref_cache) {
                image w = {sc->s.sensor.width, sc->s.sensor.height, 3, reff};
                if (image_write(cache, &w, &cerr) != PN_OK) fprintf(stderr, "bench_boundary: %s\n", cerr.msg);
            }
        }
        double tb0 = 0.0;
        if (forward_time(ctx, sc, idx, t, 0, cp_spp, img, &tb0) < 0.0) return 1;
        for (size_t i = 0; i < n; ++i) reff[i] -= img[i];
        image_free(&cached);
        for (size_t i = 0; i < n; ++i) ref[i] = (double)reff[i];
        if (exr_dir) {
            char rpath[512];
            snprintf(rpath, sizeof rpath, "%s/boundary_%s_reference.exr", exr_dir, scenes[k]);
            write_exr(rpath, sc->s.sensor.width, sc->s.sensor.height, reff);
        }
        if (ref_check) {
            /* the reference's own noise: a second one from another seed (and the continuous and primary terms
             * from another seed too); the error between two independent references over sqrt 2 */
            double tb1 = 0.0;
            float *img2 = malloc(n * sizeof(float));
            uint64_t keep = bench_seed;
            bench_seed = keep + 1000;
            fd_image(ctx, sc, idx, p0, t, pi.size, ref_spp, 2, ip, im);
            if (forward_time(ctx, sc, idx, t, 0, cp_spp, img2, &tb1) < 0.0) return 1;
            bench_seed = keep;
            for (size_t i = 0; i < n; ++i)
                img2[i] = (float)(((double)ip[i] - (double)im[i]) / (2.0 * (double)fd_step) - (double)img2[i]);
            double mae, rmse;
            metrics(img2, ref, n, &mae, &rmse);
            printf("%-10s reference noise (two references, seeds 1 and 2, error over sqrt 2): MAE %.5g RMSE %.5g\n",
                   scenes[k], mae / sqrt(2.0), rmse / sqrt(2.0));
            free(img2);
        }
        char path[512];
        float range = 0.0f;
        for (size_t i = 0; i < n; ++i) range = fmaxf(range, fabsf(reff[i]));
        range *= 0.5f;
        snprintf(path, sizeof path, "%s/boundary_%s_reference.png", out, scenes[k]);
        write_panel(path, sc->s.sensor.width, sc->s.sensor.height, reff, range);
        enum { MAX_SEEDS = 16 };
        double r_mae[5][MAX_SEEDS], r_rmse[5][MAX_SEEDS], r_build[5][MAX_SEEDS];
        double p_mae[5][MAX_SEEDS / 2], p_rmse[5][MAX_SEEDS / 2];
        double *first_of_pair[5] = {NULL}; /* the first seed's image of each pair */
        for (uint32_t si = 0; si < nseeds; ++si) {
            bench_seed = first_seed + si;
            double t_budget = -1.0;
            for (int mi = 0; mi < 5; ++mi) {
                if (mi > 0 && only_methods && !has_tag(only_methods, methods[mi].tag)) continue;
                sc->s.integrator.guiding = methods[mi].guiding;
                sc->s.integrator.guiding_proj = methods[mi].proj;
                sc->s.integrator.grid_spc = methods[mi].spc;
                if (leaf_spp) sc->s.integrator.octree_leaf_spp = leaf_spp;
                if (mix > 0.0f) sc->s.integrator.guiding_mix = mix;
                if (seed_spp) sc->s.integrator.proj_seed_spp = (int64_t)seed_spp;
                if (grid_share >= 0.0f && grid_share < 1.0f) sc->s.integrator.octree_grid_share = grid_share;
                if (point_threshold >= 0.0f) sc->s.integrator.octree_point_threshold = point_threshold;
                commit_mark_integrator(&sc->cs);
                pn_scene_commit(ctx, sc);
                uint32_t s_i = sppi;
                double tb = 0.0;
                double tt = forward_time(ctx, sc, idx, t, s_i, 0, img, &tb);
                if (mi == 0) {
                    t_budget = tt;
                } else if (!equal_spp) {
                    /* equal time: rescale the budget (construction included) and rerun, up to 8 times
                     * (the time is neither linear in sppi nor steady on a shared machine); the run
                     * closest to the budget is the one reported */
                    uint32_t s_best = s_i;
                    double tt_best = tt, tb_best = tb;
                    memcpy(best, img, n * sizeof(float));
                    for (int it = 0; it < 8 && tt > 0.0 && fabs(tt - t_budget) > 0.05 * t_budget; ++it) {
                        fprintf(stderr, "  %s %s seed %llu: sppi %u took %.2f s of %.2f\n", scenes[k], methods[mi].tag,
                                (unsigned long long)bench_seed, s_i, tt, t_budget);
                        s_i = (uint32_t)fmax(1.0, floor((double)s_i * t_budget / tt));
                        tt = forward_time(ctx, sc, idx, t, s_i, 0, img, &tb);
                        if (fabs(tt - t_budget) < fabs(tt_best - t_budget)) {
                            s_best = s_i;
                            tt_best = tt;
                            tb_best = tb;
                            memcpy(best, img, n * sizeof(float));
                        }
                    }
                    s_i = s_best;
                    tt = tt_best;
                    tb = tb_best;
                    memcpy(img, best, n * sizeof(float));
                }
                double mae, rmse;
                metrics(img, ref, n, &mae, &rmse);
                r_mae[mi][si] = mae;
                r_rmse[mi][si] = rmse;
                r_build[mi][si] = tb;
                printf("%-10s %-15s %4llu %6u %9.2f %9.2f %11.5g %11.5g\n", scenes[k], methods[mi].name,
                       (unsigned long long)bench_seed, s_i, tt, tb, mae, rmse);
                if (exr_dir) {
                    snprintf(path, sizeof path, "%s/boundary_%s_%s_%llu.exr", exr_dir, scenes[k], methods[mi].tag,
                             (unsigned long long)bench_seed);
                    write_exr(path, sc->s.sensor.width, sc->s.sensor.height, img);
                }
                if (pairs && si % 2 == 0) {
                    if (!first_of_pair[mi]) first_of_pair[mi] = malloc(n * sizeof(double));
                    if (first_of_pair[mi])
                        for (size_t i = 0; i < n; ++i) first_of_pair[mi][i] = (double)img[i];
                } else if (pairs && first_of_pair[mi]) {
                    double pm, pr;
                    metrics(img, first_of_pair[mi], n, &pm, &pr);
                    p_mae[mi][si / 2] = pm / sqrt(2.0);
                    p_rmse[mi][si / 2] = pr / sqrt(2.0);
                    printf("%-10s %-15s %4s %6s %9s %9s %11.5g %11.5g  (seeds %llu, %llu: no reference)\n", scenes[k],
                           methods[mi].name, "pair", "", "", "", p_mae[mi][si / 2], p_rmse[mi][si / 2],
                           (unsigned long long)bench_seed - 1, (unsigned long long)bench_seed);
                }
                if (si == 0) {
                    snprintf(path, sizeof path, "%s/boundary_%s_%s.png", out, scenes[k], methods[mi].tag);
                    write_panel(path, sc->s.sensor.width, sc->s.sensor.height, img, range);
                    for (size_t i = 0; i < n; ++i) img[i] -= reff[i];
                    snprintf(path, sizeof path, "%s/boundary_%s_%s_error.png", out, scenes[k], methods[mi].tag);
                    write_panel(path, sc->s.sensor.width, sc->s.sensor.height, img, range);
                }
                fflush(stdout);
            }
        }
        /* medians over the seeds, and the guiding bars' ratios */
        double med_mae[5] = {0}, med_rmse[5] = {0};
        for (int mi = 0; mi < 5; ++mi) {
            if (mi > 0 && only_methods && !has_tag(only_methods, methods[mi].tag)) continue;
            med_mae[mi] = bench_median(r_mae[mi], nseeds);
            med_rmse[mi] = bench_median(r_rmse[mi], nseeds);
            char line[160];
            snprintf(line, sizeof line, "%-10s %-15s %4s %6s %9s %9.2f %11.5g %11.5g", scenes[k], methods[mi].name, "med",
                     "", "", bench_median(r_build[mi], nseeds), med_mae[mi], med_rmse[mi]);
            snprintf(summary[summary_n++], sizeof summary[0], "%s", line);
        }
        if (med_mae[1] > 0.0 && med_mae[2] > 0.0 && med_mae[3] > 0.0 && med_rmse[4] > 0.0) {
            char line[160];
            snprintf(line, sizeof line,
                     "%-10s projective grid MAE gain: %.2fx over uniform grid/5, %.2fx over /64; octree RMSE gain over "
                     "projective grid: %.2fx",
                     scenes[k], med_mae[1] / med_mae[3], med_mae[2] / med_mae[3], med_rmse[3] / med_rmse[4]);
            snprintf(summary[summary_n++], sizeof summary[0], "%s", line);
        }
        uint32_t npairs = nseeds / 2;
        if (pairs && npairs > 0) {
            double pm_mae[5] = {0}, pm_rmse[5] = {0};
            for (int mi = 0; mi < 5; ++mi) {
                if (mi > 0 && only_methods && !has_tag(only_methods, methods[mi].tag)) continue;
                pm_mae[mi] = bench_median(p_mae[mi], npairs);
                pm_rmse[mi] = bench_median(p_rmse[mi], npairs);
                snprintf(summary[summary_n++], sizeof summary[0], "%-10s %-15s %4s %6s %9s %9s %11.5g %11.5g", scenes[k],
                         methods[mi].name, "pmed", "", "", "", pm_mae[mi], pm_rmse[mi]);
            }
            if (pm_mae[1] > 0.0 && pm_mae[3] > 0.0)
                snprintf(summary[summary_n++], sizeof summary[0],
                         "%-10s no reference: projective grid MAE gain over uniform grid/5: %.2fx", scenes[k],
                         pm_mae[1] / pm_mae[3]);
            if (pm_rmse[3] > 0.0 && pm_rmse[4] > 0.0)
                snprintf(summary[summary_n++], sizeof summary[0],
                         "%-10s no reference: octree RMSE gain over projective grid: %.2fx (MAE %.2fx)", scenes[k],
                         pm_rmse[3] / pm_rmse[4], pm_mae[3] / pm_mae[4]);
        }
        for (int mi = 0; mi < 5; ++mi) free(first_of_pair[mi]);
        free(t);
        free(p0);
        free(ip);
        free(im);
        free(img);
        free(best);
        free(ref);
        free(reff);
        pn_scene_destroy(sc);
    }
    printf("\nmedians over %u seed(s) from %llu (build s: median construction time)\n", nseeds,
           (unsigned long long)first_seed);
    for (int i = 0; i < summary_n; ++i) printf("%s\n", summary[i]);
    pn_context_destroy(ctx);
    return 0;
}
