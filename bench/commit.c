/* Commit cost in an optimisation loop: on the built-in "demo-heavy" scene
 * (a torus knot of 1,048,576 triangles), the median time of
 * - a position-only update: pn_scene_param_set on knot.vertex_positions
 *   (every vertex translated by a small step, alternately up and down) then
 *   pn_scene_commit, which refreshes the derived data and refits the BVH;
 *   the first update is shown apart (it builds Embree's two-level
 *   structure that later updates refit);
 * - a full load (pn_scene_load_builtin: building the mesh, every derived
 *   structure and the BVH from scratch);
 * - a 64-spp primal render (pn_render) of the loaded scene and of the
 *   updated one (a refit BVH may trace more slowly);
 * and the update's cost relative to the load and to the render. The
 * scene's integrator guides with the projective octree, so its commit
 * holds the boundary sample space and the projector: the update refreshes
 * both. Uses only penumbra.h.
 *
 * Options: `bench_commit --help`. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench_util.h"
#include "penumbra/penumbra.h"

static const char usage[] =
    "usage: bench_commit [--updates N] [--loads N] [--renders N] [--spp N] [--threads T] [--scene NAME]\n"
    "  --updates N   position-only updates timed after the first (default 9)\n"
    "  --loads N     full loads timed (default 3)\n"
    "  --renders N   renders timed, per BVH (default 3)\n"
    "  --spp N       samples per pixel of the renders (default 64)\n"
    "  --threads T   worker threads (default: all cores)\n"
    "  --scene NAME  built-in scene (default demo-heavy)\n";

static int fail(pn_context *ctx, const char *what)
{
    fprintf(stderr, "bench_commit: %s failed: %s\n", what, pn_context_message(ctx));
    return 1;
}

/* Median seconds of `n` renders of sc at spp. */
static int time_renders(pn_context *ctx, const pn_scene *sc, uint32_t spp, int n, float *img, double *median)
{
    double *t = malloc(sizeof(double) * (size_t)n);
    if (!t) return 1;
    pn_render_options ro;
    memset(&ro, 0, sizeof ro);
    ro.spp = spp;
    for (int i = 0; i < n; ++i) {
        double t0 = bench_now();
        if (pn_render(ctx, sc, &ro, img) != PN_OK) {
            free(t);
            return fail(ctx, "pn_render");
        }
        t[i] = bench_now() - t0;
    }
    *median = bench_median(t, (size_t)n);
    free(t);
    return 0;
}

typedef struct figures {
    double first_update, update, load, render_loaded, render_updated;
} figures;

static int run(pn_context *ctx, const char *name, int updates, int loads, int renders, uint32_t spp, figures *f)
{
    double *t = malloc(sizeof(double) * (size_t)(updates > loads ? updates : loads));
    if (!t) return 1;
    pn_scene *sc = NULL;
    for (int i = 0; i < loads; ++i) {
        pn_scene_destroy(sc);
        sc = NULL;
        double t0 = bench_now();
        if (pn_scene_load_builtin(ctx, name, &sc) != PN_OK) return fail(ctx, "pn_scene_load_builtin");
        t[i] = bench_now() - t0;
    }
    f->load = bench_median(t, (size_t)loads);
    pn_scene_info info;
    pn_scene_get_info(sc, &info);
    float *img = malloc(sizeof(float) * 3u * info.width * info.height);
    uint32_t idx = 0;
    if (!img) return 1;
    if (pn_scene_param_find(sc, "knot.vertex_positions", &idx) != PN_OK) return fail(ctx, "pn_scene_param_find");
    pn_param_info pi;
    pn_scene_param_info(sc, idx, &pi);
    float *pos = malloc(sizeof(float) * pi.size);
    if (!pos) return 1;
    pn_scene_param_get(sc, idx, pos);
    if (time_renders(ctx, sc, spp, renders, img, &f->render_loaded)) return 1;
    /* translations of 1e-3 (the knot spans about 1.3) along y, alternating */
    for (int i = 0; i <= updates; ++i) {
        float step = i % 2 ? -1e-3f : 1e-3f;
        for (uint32_t k = 1; k < pi.size; k += 3) pos[k] += step;
        double t0 = bench_now();
        if (pn_scene_param_set(sc, idx, pos) != PN_OK) return fail(ctx, "pn_scene_param_set");
        if (pn_scene_commit(ctx, sc) != PN_OK) return fail(ctx, "pn_scene_commit");
        double dt = bench_now() - t0;
        if (i == 0)
            f->first_update = dt;
        else
            t[i - 1] = dt;
    }
    f->update = updates > 0 ? bench_median(t, (size_t)updates) : f->first_update;
    if (time_renders(ctx, sc, spp, renders, img, &f->render_updated)) return 1;
    printf("scene %s: %llu triangles, %ux%u, %d threads\n", name, (unsigned long long)info.triangle_count,
           info.width, info.height, pn_context_threads(ctx));
    free(pos);
    free(img);
    free(t);
    pn_scene_destroy(sc);
    return 0;
}

int main(int argc, char **argv)
{
    int r = bench_args(argc, argv, usage);
    if (r >= 0) return r;
    int updates = 9, loads = 3, renders = 3, threads = 0;
    uint32_t spp = 64;
    const char *name = "demo-heavy";
    for (int i = 1; i + 1 < argc; i += 2) {
        const char *o = argv[i], *v = argv[i + 1];
        if (!strcmp(o, "--updates")) updates = atoi(v);
        else if (!strcmp(o, "--loads")) loads = atoi(v);
        else if (!strcmp(o, "--renders")) renders = atoi(v);
        else if (!strcmp(o, "--spp")) spp = (uint32_t)atoi(v);
        else if (!strcmp(o, "--threads")) threads = atoi(v);
        else if (!strcmp(o, "--scene")) name = v;
        else return bench_unknown(argv[0], o, usage);
    }
    if (updates < 0 || loads < 1 || renders < 1 || spp < 1) {
        fputs(usage, stderr);
        return 2;
    }
    pn_context *ctx = NULL;
    if (pn_context_create(threads, &ctx) != PN_OK) return 1;
    figures f;
    if (run(ctx, name, updates, loads, renders, spp, &f)) return 1;
    printf("position-only update (param_set + commit), median of %d: %8.1f ms  (first: %.1f ms)\n", updates,
           1e3 * f.update, 1e3 * f.first_update);
    printf("full load (pn_scene_load_builtin), median of %d:         %8.1f ms\n", loads, 1e3 * f.load);
    printf("%u-spp render after load, median of %d:                 %8.1f ms\n", spp, renders, 1e3 * f.render_loaded);
    printf("%u-spp render after updates (refit BVH), median of %d:  %8.1f ms\n", spp, renders,
           1e3 * f.render_updated);
    printf("update / load   = %.3f\n", f.update / f.load);
    printf("update / render = %.3f\n", f.update / f.render_loaded);
    printf("render after updates / after load = %.3f\n", f.render_updated / f.render_loaded);
    pn_context_destroy(ctx);
    return 0;
}
