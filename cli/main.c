/* The penumbra command: render, info, compare and demo subcommands. Uses only
 * the public API (penumbra/penumbra.h). Exit status: 0 success, 1 failure of
 * the operation, 2 bad command line. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "penumbra/penumbra.h"

#define MAX_DEFINES 64

typedef struct common_opts {
    const char *scene;
    const char *output;
    uint32_t spp;
    uint64_t seed;
    int has_seed;
    int threads;
    int quiet;
    pn_define defines[MAX_DEFINES];
    size_t define_count;
    char *define_storage[MAX_DEFINES];
} common_opts;

static void free_opts(common_opts *o)
{
    for (size_t i = 0; i < o->define_count; ++i) free(o->define_storage[i]);
}

static int usage_error(const char *cmd, const char *fmt, const char *arg)
{
    fprintf(stderr, "penumbra %s: ", cmd);
    fprintf(stderr, fmt, arg);
    fprintf(stderr, "\n(see 'penumbra %s --help')\n", cmd);
    return 2;
}

static int parse_u64(const char *s, uint64_t lo, uint64_t hi, uint64_t *out)
{
    if (!s || !*s || *s == '-') return 0;
    char *end;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    if (errno || *end || v < lo || v > hi) return 0;
    *out = (uint64_t)v;
    return 1;
}

/* Parses the options shared by scene commands. Returns 0 on success, else the exit code. */
static int parse_common(const char *cmd, int argc, char **argv, common_opts *o, int want_output)
{
    memset(o, 0, sizeof *o);
    o->threads = 0;
    for (int i = 0; i < argc; ++i) {
        const char *a = argv[i];
        const char *val = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) {
            if (!want_output) return usage_error(cmd, "unexpected option '%s'", a);
            if (!val) return usage_error(cmd, "'%s' needs a file name", a);
            o->output = val;
            ++i;
        } else if (strcmp(a, "--spp") == 0) {
            uint64_t v;
            if (!parse_u64(val, 1, 1u << 24, &v)) return usage_error(cmd, "--spp needs an integer in [1, 16777216], got '%s'", val ? val : "");
            o->spp = (uint32_t)v;
            ++i;
        } else if (strcmp(a, "--seed") == 0) {
            uint64_t v;
            if (!parse_u64(val, 0, UINT64_MAX, &v)) return usage_error(cmd, "--seed needs a non-negative integer, got '%s'", val ? val : "");
            o->seed = v;
            o->has_seed = 1;
            ++i;
        } else if (strcmp(a, "--threads") == 0) {
            uint64_t v;
            if (!parse_u64(val, 1, 1024, &v)) return usage_error(cmd, "--threads needs an integer in [1, 1024], got '%s'", val ? val : "");
            o->threads = (int)v;
            ++i;
        } else if (strcmp(a, "-D") == 0 || strncmp(a, "-D", 2) == 0) {
            const char *def = a[2] ? a + 2 : val;
            if (!a[2]) ++i;
            if (!def || !strchr(def, '=') || def[0] == '=') return usage_error(cmd, "-D needs name=value, got '%s'", def ? def : "");
            if (o->define_count >= MAX_DEFINES) return usage_error(cmd, "%s", "too many -D definitions");
            char *copy = malloc(strlen(def) + 1);
            if (!copy) return 1;
            strcpy(copy, def);
            char *eq = strchr(copy, '=');
            *eq = 0;
            o->define_storage[o->define_count] = copy;
            o->defines[o->define_count].name = copy;
            o->defines[o->define_count].value = eq + 1;
            o->define_count++;
        } else if (strcmp(a, "-q") == 0 || strcmp(a, "--quiet") == 0) {
            o->quiet = 1;
        } else if (a[0] == '-' && a[1]) {
            return usage_error(cmd, "unknown option '%s'", a);
        } else if (!o->scene) {
            o->scene = a;
        } else {
            return usage_error(cmd, "unexpected argument '%s'", a);
        }
    }
    return 0;
}

/* ---- progress bar ---------------------------------------------------------- */
typedef struct progress_state {
    double start;
    int last_percent;
} progress_state;

static double now_seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int progress_bar(void *user, const char *phase, double fraction)
{
    progress_state *p = (progress_state *)user;
    int percent = (int)(fraction * 100.0);
    if (percent == p->last_percent) return 0;
    p->last_percent = percent;
    double el = now_seconds() - p->start;
    double eta = fraction > 0.0 ? el * (1.0 - fraction) / fraction : 0.0;
    char bar[41];
    int filled = (int)(fraction * 40.0);
    for (int i = 0; i < 40; ++i) bar[i] = i < filled ? '#' : '.';
    bar[40] = 0;
    fprintf(stderr, "\r%-8s [%s] %3d%%  %6.1fs elapsed, %6.1fs left ", phase, bar, percent, el, eta);
    if (fraction >= 1.0) fputc('\n', stderr);
    fflush(stderr);
    return 0;
}

static pn_context *make_context(int threads, int quiet, progress_state *ps)
{
    pn_context *ctx = NULL;
    if (pn_context_create(threads, &ctx) != PN_OK) {
        fprintf(stderr, "penumbra: cannot create a context\n");
        return NULL;
    }
    if (!quiet && isatty(2)) {
        ps->start = now_seconds();
        ps->last_percent = -1;
        pn_context_set_progress(ctx, progress_bar, ps);
    }
    return ctx;
}

static int fail(pn_context *ctx, pn_status st)
{
    fprintf(stderr, "penumbra: %s: %s\n", pn_status_string(st), pn_context_message(ctx));
    return 1;
}

/* Writes the image; a .png next to it when `png` is non-NULL. */
static int write_image(pn_context *ctx, const char *path, uint32_t w, uint32_t h, const float *rgb)
{
    pn_status st = pn_image_write(ctx, path, w, h, 3, rgb);
    if (st != PN_OK) return fail(ctx, st);
    return 0;
}

static void print_stats(pn_context *ctx, const char *what)
{
    pn_render_stats rs;
    pn_context_render_stats(ctx, &rs);
    fprintf(stderr, "%s: %.2f s, %llu samples, %.2f M rays/s", what, rs.seconds, (unsigned long long)rs.samples,
            rs.seconds > 0.0 ? (double)rs.rays / rs.seconds * 1e-6 : 0.0);
    if (rs.nonfinite) fprintf(stderr, ", %llu non-finite samples dropped", (unsigned long long)rs.nonfinite);
    fputc('\n', stderr);
}

/* ---- render ---------------------------------------------------------------- */
static const char render_help[] =
    "usage: penumbra render SCENE.xml -o OUT [options]\n"
    "\n"
    "Renders a Mitsuba 3 XML scene with its integrator and writes the image.\n"
    "The output format follows the extension: .exr (float RGB), .png (sRGB),\n"
    ".pfm, .npy (float32, H x W x 3).\n"
    "\n"
    "options:\n"
    "  -o, --output FILE   output image (required)\n"
    "  --spp N             samples per pixel (default: the scene's sampler)\n"
    "  --seed S            random seed (default: the scene's sampler seed)\n"
    "  --threads T         worker threads (default: all cores)\n"
    "  -D name=value       override a <default> of the scene (repeatable)\n"
    "  -q, --quiet         no progress bar or statistics\n";

static int cmd_render(int argc, char **argv)
{
    for (int i = 0; i < argc; ++i)
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) return fputs(render_help, stdout), 0;
    common_opts o;
    int rc = parse_common("render", argc, argv, &o, 1);
    if (rc) return free_opts(&o), rc;
    if (!o.scene) return free_opts(&o), usage_error("render", "%s", "missing SCENE");
    if (!o.output) return free_opts(&o), usage_error("render", "%s", "missing -o OUT");
    progress_state ps;
    pn_context *ctx = make_context(o.threads, o.quiet, &ps);
    if (!ctx) return free_opts(&o), 1;
    pn_scene *sc = NULL;
    pn_status st = pn_scene_load_file(ctx, o.scene, o.defines, o.define_count, &sc);
    if (st != PN_OK) {
        rc = fail(ctx, st);
    } else {
        pn_scene_info info;
        pn_scene_get_info(sc, &info);
        float *rgb = malloc(sizeof(float) * 3u * info.width * info.height);
        pn_render_options ro;
        memset(&ro, 0, sizeof ro);
        ro.spp = o.spp;
        ro.seed = o.seed;
        ro.has_seed = o.has_seed;
        if (!rgb) {
            fprintf(stderr, "penumbra: out of memory for a %ux%u image\n", info.width, info.height);
            rc = 1;
        } else if ((st = pn_render(ctx, sc, &ro, rgb)) != PN_OK) {
            rc = fail(ctx, st);
        } else {
            rc = write_image(ctx, o.output, info.width, info.height, rgb);
            if (!rc && !o.quiet) print_stats(ctx, o.output);
        }
        free(rgb);
    }
    pn_scene_destroy(sc);
    pn_context_destroy(ctx);
    free_opts(&o);
    return rc;
}

/* ---- info ------------------------------------------------------------------ */
static const char info_help[] =
    "usage: penumbra info SCENE.xml [-D name=value ...]\n"
    "\n"
    "Loads a scene and lists its sensor, integrator, shapes, BSDFs, emitters\n"
    "and textures. A scene that fails to load gives its error and exit status 1.\n";

static int cmd_info(int argc, char **argv)
{
    for (int i = 0; i < argc; ++i)
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) return fputs(info_help, stdout), 0;
    common_opts o;
    int rc = parse_common("info", argc, argv, &o, 0);
    if (rc) return free_opts(&o), rc;
    if (!o.scene) return free_opts(&o), usage_error("info", "%s", "missing SCENE");
    pn_context *ctx = NULL;
    if (pn_context_create(1, &ctx) != PN_OK) return free_opts(&o), 1;
    pn_scene *sc = NULL;
    pn_status st = pn_scene_load_file(ctx, o.scene, o.defines, o.define_count, &sc);
    if (st != PN_OK) {
        rc = fail(ctx, st);
    } else {
        pn_scene_info in;
        pn_scene_get_info(sc, &in);
        printf("scene       %s\n", o.scene);
        printf("film        %u x %u, %u spp, seed %llu\n", in.width, in.height, in.spp, (unsigned long long)in.seed);
        printf("integrator  %s (max_depth %d)\n", in.integrator, in.max_depth);
        printf("triangles   %llu\n", (unsigned long long)in.triangle_count);
        static const char *const heads[] = {"shapes", "bsdfs", "emitters", "textures"};
        uint32_t counts[] = {in.shape_count, in.bsdf_count, in.emitter_count, in.texture_count};
        for (int k = 0; k < 4; ++k) {
            printf("%s (%u)\n", heads[k], counts[k]);
            for (uint32_t i = 0; i < counts[k]; ++i) {
                pn_object_desc d;
                if (pn_scene_describe(sc, (pn_object_kind)k, i, &d) == PN_OK)
                    printf("  #%-3u %-16s %-16s %s\n", i, d.id[0] ? d.id : "-", d.type, d.detail);
            }
        }
    }
    pn_scene_destroy(sc);
    pn_context_destroy(ctx);
    free_opts(&o);
    return rc;
}

/* ---- compare --------------------------------------------------------------- */
static const char compare_help[] =
    "usage: penumbra compare A B\n"
    "\n"
    "Compares two images of the same size (.exr, .pfm, .npy, .png, ...) and\n"
    "prints the mean absolute error, root-mean-square error and relative error\n"
    "sum|A-B| / sum|B| over all pixels and channels. The last line is\n"
    "machine-readable: mae=... rmse=... rel=... max=...\n";

static int cmd_compare(int argc, char **argv)
{
    const char *paths[2] = {NULL, NULL};
    int n = 0;
    for (int i = 0; i < argc; ++i) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) return fputs(compare_help, stdout), 0;
        if (argv[i][0] == '-' && argv[i][1]) return usage_error("compare", "unknown option '%s'", argv[i]);
        if (n >= 2) return usage_error("compare", "unexpected argument '%s'", argv[i]);
        paths[n++] = argv[i];
    }
    if (n != 2) return usage_error("compare", "%s", "needs two images");
    pn_context *ctx = NULL;
    if (pn_context_create(1, &ctx) != PN_OK) return 1;
    uint32_t w[2], h[2];
    float *img[2] = {NULL, NULL};
    int rc = 0;
    for (int k = 0; k < 2 && !rc; ++k) {
        pn_status st = pn_image_read(ctx, paths[k], &w[k], &h[k], &img[k]);
        if (st != PN_OK) rc = fail(ctx, st);
    }
    if (!rc && (w[0] != w[1] || h[0] != h[1])) {
        fprintf(stderr, "penumbra compare: sizes differ: %ux%u vs %ux%u\n", w[0], h[0], w[1], h[1]);
        rc = 1;
    }
    if (!rc) {
        size_t m = (size_t)w[0] * h[0] * 3u;
        double sa = 0.0, s2 = 0.0, sb = 0.0, mx = 0.0;
        for (size_t i = 0; i < m; ++i) {
            double d = (double)img[0][i] - (double)img[1][i];
            sa += fabs(d);
            s2 += d * d;
            sb += fabs((double)img[1][i]);
            if (fabs(d) > mx) mx = fabs(d);
        }
        double mae = sa / (double)m, rmse = sqrt(s2 / (double)m), rel = sb > 0.0 ? sa / sb : (sa > 0.0 ? (double)INFINITY : 0.0);
        printf("images      %s vs %s (%u x %u)\n", paths[0], paths[1], w[0], h[0]);
        printf("MAE         %.6g\nRMSE        %.6g\nrelative    %.6g\nmax abs     %.6g\n", mae, rmse, rel, mx);
        printf("mae=%.9g rmse=%.9g rel=%.9g max=%.9g\n", mae, rmse, rel, mx);
    }
    pn_free(img[0]);
    pn_free(img[1]);
    pn_context_destroy(ctx);
    return rc;
}

/* ---- demo ------------------------------------------------------------------ */
static const char demo_help[] =
    "usage: penumbra demo [--spp N] [--threads T] [--prefix P]\n"
    "\n"
    "Renders the built-in scene (a torus knot in front of a uniform area\n"
    "emitter, seen reflected in a rough conductor plane with GGX alpha 0.005)\n"
    "and writes P.exr and P.png (default prefix: demo).\n";

static int cmd_demo(int argc, char **argv)
{
    const char *prefix = "demo";
    int rest = 0;
    char *args[64];
    for (int i = 0; i < argc; ++i) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) return fputs(demo_help, stdout), 0;
        if (!strcmp(argv[i], "--prefix")) {
            if (i + 1 >= argc) return usage_error("demo", "%s", "--prefix needs a value");
            prefix = argv[++i];
        } else if (rest < 64) {
            args[rest++] = argv[i];
        }
    }
    common_opts o;
    int rc = parse_common("demo", rest, args, &o, 0);
    if (rc) return free_opts(&o), rc;
    if (o.scene) return free_opts(&o), usage_error("demo", "unexpected argument '%s'", o.scene);
    progress_state ps;
    pn_context *ctx = make_context(o.threads, o.quiet, &ps);
    if (!ctx) return free_opts(&o), 1;
    pn_scene *sc = NULL;
    pn_status st = pn_scene_load_builtin(ctx, "demo", &sc);
    if (st != PN_OK) {
        rc = fail(ctx, st);
    } else {
        pn_scene_info info;
        pn_scene_get_info(sc, &info);
        float *rgb = malloc(sizeof(float) * 3u * info.width * info.height);
        pn_render_options ro;
        memset(&ro, 0, sizeof ro);
        ro.spp = o.spp;
        ro.seed = o.seed;
        ro.has_seed = o.has_seed;
        if (!rgb) {
            rc = 1;
        } else if ((st = pn_render(ctx, sc, &ro, rgb)) != PN_OK) {
            rc = fail(ctx, st);
        } else {
            char path[4096];
            snprintf(path, sizeof path, "%s.exr", prefix);
            rc = write_image(ctx, path, info.width, info.height, rgb);
            if (!rc) {
                print_stats(ctx, "primal render");
                snprintf(path, sizeof path, "%s.png", prefix);
                rc = write_image(ctx, path, info.width, info.height, rgb);
                if (!rc) printf("wrote %s.exr and %s.png (%u x %u)\n", prefix, prefix, info.width, info.height);
            }
        }
        free(rgb);
    }
    pn_scene_destroy(sc);
    pn_context_destroy(ctx);
    free_opts(&o);
    return rc;
}

/* ---- main ------------------------------------------------------------------ */
static const char main_help[] =
    "usage: penumbra COMMAND [options]\n"
    "\n"
    "penumbra renders Mitsuba 3 XML scenes (and, in later versions, their\n"
    "derivatives with respect to geometry and materials).\n"
    "\n"
    "commands:\n"
    "  render    render a scene to an image\n"
    "  info      list what a scene contains\n"
    "  compare   error figures between two images\n"
    "  demo      render the built-in demonstration scene\n"
    "  help      this text; 'penumbra COMMAND --help' for a command's options\n"
    "\n"
    "  --version prints the version.\n";

int main(int argc, char **argv)
{
    if (argc < 2) {
        fputs(main_help, stderr);
        return 2;
    }
    const char *cmd = argv[1];
    if (!strcmp(cmd, "render")) return cmd_render(argc - 2, argv + 2);
    if (!strcmp(cmd, "info")) return cmd_info(argc - 2, argv + 2);
    if (!strcmp(cmd, "compare")) return cmd_compare(argc - 2, argv + 2);
    if (!strcmp(cmd, "demo")) return cmd_demo(argc - 2, argv + 2);
    if (!strcmp(cmd, "help") || !strcmp(cmd, "--help") || !strcmp(cmd, "-h")) return fputs(main_help, stdout), 0;
    if (!strcmp(cmd, "--version")) {
        printf("penumbra %d.%d.%d\n", PN_VERSION_MAJOR, PN_VERSION_MINOR, PN_VERSION_PATCH);
        return 0;
    }
    fprintf(stderr, "penumbra: unknown command '%s'\n\n", cmd);
    fputs(main_help, stderr);
    return 2;
}
