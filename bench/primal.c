/* Primal throughput: samples/s and rays/s of the path tracer on the demo
 * scene and on a ~1M-triangle variant, and, in the same run on the same
 * threads, the raw Embree closest-hit throughput on comparable incoherent
 * rays (camera-ray hit points shooting cosine-distributed bounce rays, the
 * bulk of a path tracer's rays). Prints the ratio integrator/raw; the
 * project's bar is >= 0.5.
 *
 * Options: `bench_primal --help`. */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "api/pn_scene.h"
#include "bench_util.h"
#include "math/rng.h"
#include "math/warp.h"
#include "render/camera.h"
#include "render/integrator.h"

typedef struct ray_set {
    vec3 *o, *d;
    size_t n;
} ray_set;

/* Bounce rays from the first hits of random camera rays. */
static void make_rays(const struct pn_scene *sc, size_t n, ray_set *rs)
{
    rs->o = malloc(n * sizeof(vec3));
    rs->d = malloc(n * sizeof(vec3));
    rs->n = 0;
    camera cam = camera_make(&sc->s.sensor);
    rng r = rng_make(1, 2, 3, 4);
    size_t tries = 0;
    while (rs->n < n && tries < 20 * n) {
        ++tries;
        float fx = rng_next_float(&r) * (float)sc->s.sensor.width, fy = rng_next_float(&r) * (float)sc->s.sensor.height;
        vec3 o, d;
        float tmin, tmax;
        camera_ray(&cam, fx, fy, v2(0.5f, 0.5f), &o, &d, &tmin, &tmax);
        ray_hit h;
        if (!accel_intersect(sc->cs.accel, o, d, tmin, tmax, &h)) continue;
        surface_hit sh;
        shape_fill_hit(&sc->s.shapes[h.shape], h.shape, o, d, h.t, h.prim, h.bary, &sh);
        vec3 nf = v3_dot(sh.ng, d) < 0.0f ? sh.ng : v3_neg(sh.ng);
        frame f = frame_from_normal(nf);
        vec3 w = frame_to_world(f, square_to_cosine_hemisphere(v2(rng_next_float(&r), rng_next_float(&r))));
        rs->o[rs->n] = spawn_origin(sh.p, nf, w);
        rs->d[rs->n] = w;
        rs->n++;
    }
}

typedef struct raw_job {
    const accel *a;
    const ray_set *rs;
    size_t begin, end;
    size_t hits;
} raw_job;

static void *raw_worker(void *p)
{
    raw_job *j = (raw_job *)p;
    ray_hit h;
    for (size_t i = j->begin; i < j->end; ++i)
        if (accel_intersect(j->a, j->rs->o[i], j->rs->d[i], 0.0f, INFINITY, &h)) j->hits++;
    return NULL;
}

static double raw_rays_per_second(const struct pn_scene *sc, const ray_set *rs, int threads)
{
    pthread_t th[64];
    raw_job jobs[64];
    if (threads > 64) threads = 64;
    double t0 = bench_now();
    for (int i = 0; i < threads; ++i) {
        jobs[i].a = sc->cs.accel;
        jobs[i].rs = rs;
        jobs[i].begin = rs->n * (size_t)i / (size_t)threads;
        jobs[i].end = rs->n * (size_t)(i + 1) / (size_t)threads;
        jobs[i].hits = 0;
        pthread_create(&th[i], NULL, raw_worker, &jobs[i]);
    }
    for (int i = 0; i < threads; ++i) pthread_join(th[i], NULL);
    return (double)rs->n / (bench_now() - t0);
}

static int bench_scene(pn_context *ctx, const char *name, uint32_t spp, int repeat)
{
    pn_scene *sc = NULL;
    double tl = bench_now();
    if (pn_scene_load_builtin(ctx, name, &sc) != PN_OK) {
        fprintf(stderr, "bench_primal: %s\n", pn_context_message(ctx));
        return 1;
    }
    tl = bench_now() - tl;
    pn_scene_info info;
    pn_scene_get_info(sc, &info);
    float *rgb = malloc(sizeof(float) * 3u * info.width * info.height);
    ray_set rs;
    make_rays(sc, 2000000, &rs);
    double sps[16], rps[16], raw[16], ratio[16];
    if (repeat > 16) repeat = 16;
    for (int k = 0; k < repeat; ++k) {
        pn_render_options ro;
        memset(&ro, 0, sizeof ro);
        ro.spp = spp;
        pn_render(ctx, sc, &ro, rgb);
        pn_render_stats st;
        pn_context_render_stats(ctx, &st);
        sps[k] = (double)st.samples / st.seconds;
        rps[k] = (double)st.rays / st.seconds;
        raw[k] = raw_rays_per_second(sc, &rs, pn_context_threads(ctx));
        ratio[k] = rps[k] / raw[k];
    }
    printf("%-11s %9llu tris  load+build %5.2f s  %8.3f Msamples/s  %7.3f Mrays/s  raw Embree %7.3f Mrays/s  ratio %.3f\n",
           name, (unsigned long long)info.triangle_count, tl, bench_median(sps, (size_t)repeat) * 1e-6, bench_median(rps, (size_t)repeat) * 1e-6,
           bench_median(raw, (size_t)repeat) * 1e-6, bench_median(ratio, (size_t)repeat));
    free(rs.o);
    free(rs.d);
    free(rgb);
    pn_scene_destroy(sc);
    return 0;
}

static const char USAGE[] =
    "usage: bench_primal [--spp N] [--threads T] [--repeat R]\n"
    "Path tracer throughput (samples/s, rays/s) on the demo scene and a ~1M-triangle variant against raw\n"
    "Embree closest-hit throughput on comparable rays, same threads; medians of R runs (default 16 spp,\n"
    "all cores, 3 runs).\n";

int main(int argc, char **argv)
{
    int a = bench_args(argc, argv, USAGE);
    if (a >= 0) return a;
    uint32_t spp = 16;
    int threads = 0, repeat = 3;
    for (int i = 1; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--spp")) spp = (uint32_t)atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--threads")) threads = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--repeat")) repeat = atoi(argv[i + 1]);
        else return bench_unknown(argv[0], argv[i], USAGE);
    }
    if (repeat < 1) repeat = 1;
    pn_context *ctx = NULL;
    if (pn_context_create(threads, &ctx) != PN_OK) return 1;
    printf("bench_primal: %d threads, %u spp, median of %d runs (path tracer, max_depth 4)\n",
           pn_context_threads(ctx), spp, repeat);
    int rc = bench_scene(ctx, "demo", spp, repeat);
    rc |= bench_scene(ctx, "demo-heavy", spp, repeat);
    pn_context_destroy(ctx);
    return rc;
}
