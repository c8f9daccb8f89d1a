/* The penumbra command: render, info, compare, demo and the derivative
 * subcommands fd, forward and backward. Uses only the public API
 * (penumbra/penumbra.h). Exit status: 0 success, 1 failure of the operation,
 * 2 bad command line. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdbool.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "group.h"
#include "npy.h"
#include "penumbra/penumbra.h"
#include "tangent.h"

#define MAX_DEFINES 64

typedef struct common_opts {
    const char *scene;
    const char *output;
    uint32_t spp;
    uint64_t seed;
    int has_seed;
    int threads;
    int quiet;
    int strict;
    uint32_t sensor; /* --sensor: which of the scene's sensors renders */
    uint64_t texture_mib; /* 0: the library's default */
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

/* The help lines of the options parse_common takes, ending every scene command's help. */
#define COMMON_OPTIONS_HELP                                                                                    \
    "  --threads T         worker threads (default: all cores)\n"                                               \
    "  --texture-budget MIB  texel memory the scene's textures and environment maps\n"                          \
    "                      may hold, at 12 bytes a texel (default: 1024)\n"                                     \
    "  -D name=value       define $name, overriding its <default> if any (repeatable; a name the scene does not " \
    "use\n"                                                                                                      \
    "                      is an error)\n"                                                                      \
    "  --strict            make the scene's warnings (a property penumbra does not use, ...) errors\n"          \
    "  --sensor I          render the scene's sensor I (0: the first, in file order)\n"                         \
    "  -q, --quiet         no progress bar or statistics\n"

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
        } else if (strcmp(a, "--texture-budget") == 0) {
            uint64_t v;
            if (!parse_u64(val, 1, 1u << 24, &v))
                return usage_error(cmd, "--texture-budget needs a size in MiB in [1, 16777216], got '%s'", val ? val : "");
            o->texture_mib = v;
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
        } else if (strcmp(a, "--strict") == 0) {
            o->strict = 1;
        } else if (strcmp(a, "--sensor") == 0) {
            uint64_t v;
            if (!parse_u64(val, 0, 1023, &v)) return usage_error(cmd, "--sensor needs an index in [0, 1023], got '%s'", val ? val : "");
            o->sensor = (uint32_t)v;
            ++i;
        } else if (a[0] == '-' && a[1]) {
            return usage_error(cmd, "unknown option '%s'", a);
        } else if (!o->scene) {
            o->scene = a;
        } else {
            return usage_error(cmd, "unexpected argument '%s'", a);
        }
    }
    /* in a process group, rank 0 alone prints progress, warnings and figures */
    if (group_rank() != 0) o->quiet = 1;
    return 0;
}

/* Loads o's scene, strictly with --strict, and chooses its --sensor; its
 * warnings go to stderr unless -q. */
static pn_status load_scene(pn_context *ctx, const common_opts *o, pn_scene **sc)
{
    pn_context_set_strict(ctx, o->strict);
    pn_status st = pn_scene_load_file(ctx, o->scene, o->defines, o->define_count, sc);
    size_t n = pn_context_warning_count(ctx);
    for (size_t i = 0; i < n && !o->quiet; ++i) fprintf(stderr, "penumbra: warning: %s\n", pn_context_warning(ctx, i));
    if (st == PN_OK) st = pn_scene_set_sensor(ctx, *sc, o->sensor);
    return st;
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

/* Restarts the progress bar for the next render of a command. */
static void progress_reset(progress_state *ps)
{
    ps->start = now_seconds();
    ps->last_percent = -1;
}

static int cmp_float(const void *x, const void *y)
{
    float a = *(const float *)x, b = *(const float *)y;
    return (a > b) - (a < b);
}

/* The colour range of a derivative PNG: the 99.5th percentile of the
 * pixels' |mean of RGB| (a few extreme pixels, as boundary terms produce,
 * would otherwise wash the picture out); the largest value if that is 0. */
static float robust_range(const float *rgb, uint32_t w, uint32_t h)
{
    size_t n = (size_t)w * h;
    float *a = malloc(sizeof(float) * (n ? n : 1u));
    if (!a) return 0.0f;
    float mx = 0.0f;
    for (size_t i = 0; i < n; ++i) {
        a[i] = fabsf((rgb[3 * i] + rgb[3 * i + 1] + rgb[3 * i + 2]) / 3.0f);
        if (!isfinite(a[i])) a[i] = 0.0f;
        if (a[i] > mx) mx = a[i];
    }
    qsort(a, n, sizeof(float), cmp_float);
    float r = n ? a[(size_t)((double)(n - 1) * 0.995)] : 0.0f;
    free(a);
    return r > 0.0f ? r : mx;
}

/* A context for o's options; with `share`, its renders share the work of
 * the process group (cli/group.h), whose ranks on one machine then split
 * its cores between them unless --threads says otherwise. */
static pn_context *make_context(const common_opts *o, progress_state *ps, int share)
{
    pn_context *ctx = NULL;
    int threads = o->threads;
    if (share && !threads && group_local_size() > 1) {
        long cores = sysconf(_SC_NPROCESSORS_ONLN);
        threads = cores > group_local_size() ? (int)(cores / group_local_size()) : 1;
    }
    if (pn_context_create(threads, &ctx) != PN_OK) {
        fprintf(stderr, "penumbra: cannot create a context\n");
        return NULL;
    }
    pn_context_set_texture_budget(ctx, o->texture_mib << 20);
    if (!o->quiet && isatty(2)) {
        ps->start = now_seconds();
        ps->last_percent = -1;
        pn_context_set_progress(ctx, progress_bar, ps);
    }
    if (share) group_attach(ctx);
    return ctx;
}

static int fail(pn_context *ctx, pn_status st)
{
    if (group_size() > 1)
        fprintf(stderr, "penumbra (rank %d of %d): %s: %s\n", group_rank(), group_size(), pn_status_string(st),
                pn_context_message(ctx));
    else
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
    if (rs.guiding_seconds > 0.0) fprintf(stderr, ", guiding built in %.2f s", rs.guiding_seconds);
    if (rs.guiding_truncated)
        fprintf(stderr, "\nwarning: the guiding octree reached its leaf budget and is coarser than asked");
    if (rs.boundary_gaps & PN_GAP_FLAT_CREASES)
        fprintf(stderr, "\nwarning: shading creases of meshes with face_normals=true (and of sdfgrids with analytic "
                        "normals) are not differentiated");
    if (rs.boundary_gaps & PN_GAP_POINT_SHADOWS)
        fprintf(stderr, "\nwarning: shadow edges that point, spot, projector and directional lights cast from curves have "
                        "no boundary term (use a small area light)");
    if (rs.boundary_gaps & PN_GAP_EMITTER_EDGES)
        fprintf(stderr, "\nwarning: the edges of a projector's frustum and of a spot's cone with beam_width >= cutoff_angle "
                        "have no boundary term");
    if (rs.boundary_gaps & PN_GAP_MASKS)
        fprintf(stderr, "\nwarning: the boundary terms take masked surfaces (bsdf 'mask') as opaque; their opacity edges "
                        "have no boundary term");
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
    COMMON_OPTIONS_HELP;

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
    pn_context *ctx = make_context(&o, &ps, 1);
    if (!ctx) return free_opts(&o), 1;
    pn_scene *sc = NULL;
    pn_status st = load_scene(ctx, &o, &sc);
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
            /* in a process group every rank holds the image; rank 0 writes it */
            rc = group_rank() == 0 ? write_image(ctx, o.output, info.width, info.height, rgb) : 0;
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
    "usage: penumbra info SCENE.xml [-D name=value ...] [--texture-budget MIB] [--strict] [--sensor I] [-q]\n"
    "\n"
    "Loads a scene and lists its sensor, integrator, shapes, BSDFs, emitters,\n"
    "textures and differentiable parameters (key, number of floats, kind), the\n"
    "keys that --param of fd, forward and backward takes. A scene that fails\n"
    "to load gives its error and exit status 1.\n";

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
    pn_context_set_texture_budget(ctx, o.texture_mib << 20);
    pn_scene *sc = NULL;
    pn_status st = load_scene(ctx, &o, &sc);
    if (st != PN_OK) {
        rc = fail(ctx, st);
    } else {
        pn_scene_info in;
        pn_scene_get_info(sc, &in);
        printf("scene       %s\n", o.scene);
        if (in.sensor_count > 1) printf("sensor      %u of %u (--sensor)\n", in.sensor, in.sensor_count);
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
        uint32_t np = pn_scene_param_count(sc);
        printf("parameters (%u)\n", np);
        for (uint32_t i = 0; i < np; ++i) {
            pn_param_info p;
            if (pn_scene_param_info(sc, i, &p) == PN_OK) printf("  %-40s %9u  %s\n", p.key, p.size, p.kind);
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
    "machine-readable: mae=... rmse=... rel=... max=... nonfinite=...\n"
    "Values that are NaN or infinite in either image are left out of the\n"
    "figures and counted; any makes the exit status 1.\n";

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
        size_t m = (size_t)w[0] * h[0] * 3u, bad[2] = {0, 0}, both = 0;
        double sa = 0.0, s2 = 0.0, sb = 0.0, mx = 0.0;
        for (size_t i = 0; i < m; ++i) {
            bool fa = isfinite(img[0][i]), fb = isfinite(img[1][i]);
            bad[0] += !fa;
            bad[1] += !fb;
            if (!fa || !fb) {
                both++;
                continue;
            }
            double d = (double)img[0][i] - (double)img[1][i];
            sa += fabs(d);
            s2 += d * d;
            sb += fabs((double)img[1][i]);
            if (fabs(d) > mx) mx = fabs(d);
        }
        size_t ok = m - both;
        double mae = ok ? sa / (double)ok : 0.0, rmse = ok ? sqrt(s2 / (double)ok) : 0.0;
        double rel = sb > 0.0 ? sa / sb : (sa > 0.0 ? (double)INFINITY : 0.0);
        printf("images      %s vs %s (%u x %u)\n", paths[0], paths[1], w[0], h[0]);
        printf("MAE         %.6g\nRMSE        %.6g\nrelative    %.6g\nmax abs     %.6g\n", mae, rmse, rel, mx);
        if (both) {
            fprintf(stderr, "penumbra compare: %zu values are NaN or infinite in %s and %zu in %s; the figures leave "
                    "those %zu of %zu out\n", bad[0], paths[0], bad[1], paths[1], both, m);
            rc = 1;
        }
        printf("mae=%.9g rmse=%.9g rel=%.9g max=%.9g nonfinite=%zu\n", mae, rmse, rel, mx, both);
    }
    pn_free(img[0]);
    pn_free(img[1]);
    pn_context_destroy(ctx);
    return rc;
}

/* ---- demo ------------------------------------------------------------------ */
static const char demo_help[] =
    "usage: penumbra demo [--spp N] [--threads T] [--prefix P] [--no-derivative]\n"
    "\n"
    "Renders the built-in scene (a torus knot in front of a uniform area\n"
    "emitter, seen reflected in a rough conductor plane with GGX alpha 0.005)\n"
    "and writes P.exr and P.png (default prefix: demo); then its derivative\n"
    "with respect to the knot's horizontal translation (continuous, primary\n"
    "and indirect terms, the indirect one guided by the projective octree) as\n"
    "P_dknot.exr and P_dknot.png (diverging colour map, range printed), and\n"
    "prints how long each phase took.\n"
    "\n"
    "options:\n"
    "  --spp N             samples per pixel of the primal image (default 64)\n"
    "  --seed S, --threads T, -q   as for render\n"
    "  --prefix P          output file prefix\n"
    "  --no-derivative     the primal image only\n";

static int cmd_demo(int argc, char **argv)
{
    const char *prefix = "demo";
    int rest = 0, derivative = 1;
    char *args[64];
    for (int i = 0; i < argc; ++i) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) return fputs(demo_help, stdout), 0;
        if (!strcmp(argv[i], "--no-derivative")) {
            derivative = 0;
        } else if (!strcmp(argv[i], "--prefix")) {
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
    pn_context *ctx = make_context(&o, &ps, 0);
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
            uint32_t idx;
            if (!rc && derivative && pn_scene_param_find(sc, "knot.vertex_positions", &idx) == PN_OK) {
                pn_render_stats primal;
                pn_context_render_stats(ctx, &primal);
                pn_param_info pi;
                pn_scene_param_info(sc, idx, &pi);
                float *t = malloc(sizeof(float) * pi.size);
                if (!t) {
                    rc = 1;
                } else {
                    for (uint32_t i = 0; i < pi.size; ++i) t[i] = i % 3 == 0 ? 1.0f : 0.0f;
                    pn_derivative_options dopt;
                    memset(&dopt, 0, sizeof dopt);
                    dopt.sppc = 16;
                    dopt.sppp = 16;
                    dopt.sppi = 64;
                    dopt.seed = o.seed;
                    dopt.has_seed = o.has_seed;
                    progress_reset(&ps);
                    if ((st = pn_render_forward(ctx, sc, idx, t, &dopt, rgb)) != PN_OK) {
                        rc = fail(ctx, st);
                    } else {
                        pn_render_stats ds;
                        pn_context_render_stats(ctx, &ds);
                        snprintf(path, sizeof path, "%s_dknot.exr", prefix);
                        rc = write_image(ctx, path, info.width, info.height, rgb);
                        float range = 0.0f;
                        snprintf(path, sizeof path, "%s_dknot.png", prefix);
                        if (!rc && (st = pn_image_write_diverging_png(ctx, path, info.width, info.height, rgb,
                                                                       robust_range(rgb, info.width, info.height), &range)) != PN_OK)
                            rc = fail(ctx, st);
                        if (!rc) {
                            printf("wrote %s_dknot.exr and %s_dknot.png: d(image)/d(knot translation along x), "
                                   "colour range +-%g\n", prefix, prefix, (double)range);
                            printf("phases: primal %.2f s; derivative %.2f s (guiding construction %.2f s, "
                                   "sppc 16, sppp 16, sppi 64)\n", primal.seconds, ds.seconds, ds.guiding_seconds);
                            if (ds.nonfinite)
                                printf("%llu non-finite derivative samples dropped\n", (unsigned long long)ds.nonfinite);
                        }
                    }
                    free(t);
                }
            }
        }
        free(rgb);
    }
    pn_scene_destroy(sc);
    pn_context_destroy(ctx);
    free_opts(&o);
    return rc;
}

/* ---- derivative commands: shared pieces -------------------------------------- */
enum {
    OPT_PARAM = 1,       /* --param KEY (repeatable for backward) */
    OPT_TANGENT = 2,     /* --tangent T */
    OPT_EPS = 4,         /* --eps h */
    OPT_PNG = 8,         /* --png FILE */
    OPT_SPPC = 16,       /* --sppc N, --sppp N, --sppi N */
    OPT_ADJOINT = 32,    /* --adjoint FILE, --loss l2, --target FILE */
};

typedef struct deriv_opts {
    const char **params; /* argc entries */
    size_t param_count;
    const char *tangent, *png, *adjoint, *loss, *target;
    double eps;
    int has_eps;
    uint32_t sppc, sppp, sppi;
    char **rest;         /* arguments left for parse_common */
    int rest_count;
} deriv_opts;

static void free_deriv(deriv_opts *d)
{
    free(d->params);
    free(d->rest);
}

/* Takes the command's own options (those in `allowed`) out of argv; the
 * rest goes to parse_common. Returns 0 or the exit code. */
static int split_deriv(const char *cmd, int argc, char **argv, int allowed, deriv_opts *d)
{
    memset(d, 0, sizeof *d);
    d->params = malloc(sizeof *d->params * (size_t)(argc + 1));
    d->rest = malloc(sizeof *d->rest * (size_t)(argc + 1));
    if (!d->params || !d->rest) return fprintf(stderr, "penumbra %s: out of memory\n", cmd), 1;
    static const struct {
        const char *name;
        int flag;
    } opts[] = {{"--param", OPT_PARAM}, {"--tangent", OPT_TANGENT}, {"--eps", OPT_EPS}, {"--png", OPT_PNG},
                {"--sppc", OPT_SPPC}, {"--sppp", OPT_SPPC}, {"--sppi", OPT_SPPC}, {"--adjoint", OPT_ADJOINT}, {"--loss", OPT_ADJOINT}, {"--target", OPT_ADJOINT}};
    for (int i = 0; i < argc; ++i) {
        const char *a = argv[i];
        int k = -1;
        for (int j = 0; j < (int)(sizeof opts / sizeof opts[0]); ++j)
            if (!strcmp(a, opts[j].name) && (allowed & opts[j].flag)) k = j;
        if (k < 0) {
            /* -D takes its value as the next argument: keep them together so
             * that a value starting with "--" is not taken for an option */
            d->rest[d->rest_count++] = argv[i];
            if ((!strcmp(a, "-D") || !strcmp(a, "-o") || !strcmp(a, "--output") || !strcmp(a, "--spp") ||
                 !strcmp(a, "--seed") || !strcmp(a, "--threads")) && i + 1 < argc)
                d->rest[d->rest_count++] = argv[++i];
            continue;
        }
        const char *val = i + 1 < argc ? argv[i + 1] : NULL;
        if (!val) return usage_error(cmd, "'%s' needs a value", a);
        ++i;
        if (!strcmp(a, "--param")) {
            if (d->param_count && !(allowed & OPT_ADJOINT)) return usage_error(cmd, "%s", "--param given twice");
            d->params[d->param_count++] = val;
        } else if (!strcmp(a, "--tangent")) {
            d->tangent = val;
        } else if (!strcmp(a, "--png")) {
            d->png = val;
        } else if (!strcmp(a, "--adjoint")) {
            d->adjoint = val;
        } else if (!strcmp(a, "--loss")) {
            if (strcmp(val, "l2")) return usage_error(cmd, "unknown --loss '%s' (supported: l2)", val);
            d->loss = val;
        } else if (!strcmp(a, "--target")) {
            d->target = val;
        } else if (!strcmp(a, "--eps")) {
            char *end;
            errno = 0;
            double h = strtod(val, &end);
            if (errno || end == val || *end || !isfinite(h) || !(h > 0.0))
                return usage_error(cmd, "--eps needs a positive finite number, got '%s'", val);
            d->eps = h;
            d->has_eps = 1;
        } else if (!strcmp(a, "--sppc") || !strcmp(a, "--sppp") || !strcmp(a, "--sppi")) {
            uint64_t v;
            if (!parse_u64(val, 0, 1u << 24, &v))
                return usage_error(cmd, "budgets need an integer in [0, 16777216] (0: term off), got '%s'", val);
            uint32_t b = v == 0 ? PN_SPP_OFF : (uint32_t)v;
            if (!strcmp(a, "--sppc")) d->sppc = b;
            else if (!strcmp(a, "--sppp")) d->sppp = b;
            else d->sppi = b;
        }
    }
    return 0;
}

static int wants_help(int argc, char **argv)
{
    for (int i = 0; i < argc; ++i)
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) return 1;
    return 0;
}

/* Looks the parameter up; 0, or 1 with the library's message (it lists the keys). */
static int find_param(pn_context *ctx, pn_scene *sc, const char *key, uint32_t *index, pn_param_info *info)
{
    pn_status st = pn_scene_param_find(sc, key, index);
    if (st == PN_OK) st = pn_scene_param_info(sc, *index, info);
    return st == PN_OK ? 0 : fail(ctx, st);
}

/* Reads the tangent for the parameter into a malloc'd array; 0 or the exit code. */
static int read_tangent(const char *cmd, pn_context *ctx, pn_scene *sc, uint32_t index, const pn_param_info *info,
                        const char *spec, float **tangent)
{
    float *values = malloc(sizeof(float) * info->size);
    if (!values) return fprintf(stderr, "penumbra %s: out of memory\n", cmd), 1;
    pn_status st = pn_scene_param_get(sc, index, values);
    if (st != PN_OK) {
        free(values);
        return fail(ctx, st);
    }
    char msg[1024];
    int rc = tangent_parse(spec, info->kind, info->size, values, tangent, msg, sizeof msg);
    free(values);
    if (rc == 2) return usage_error(cmd, "%s", msg);
    if (rc) fprintf(stderr, "penumbra %s: %s\n", cmd, msg);
    return rc;
}

/* Writes a derivative image: `out` by its extension, and with `png` the
 * diverging colour map, whose range is printed. */
/* Whether path ends in ".png" (any case). */
static bool is_png_path(const char *path)
{
    size_t n = strlen(path);
    if (n < 4) return false;
    const char *e = path + n - 4;
    return e[0] == '.' && (e[1] | 32) == 'p' && (e[2] | 32) == 'n' && (e[3] | 32) == 'g';
}

/* Writes a derivative image to out, and with png its diverging colour map.
 * An 8-bit PNG holds no signed values (a plain one showed every negative
 * derivative as black), so an out ending in .png gets the colour map too. */
static int write_derivative(pn_context *ctx, const char *out, const char *png, uint32_t w, uint32_t h,
                            const float *rgb, int quiet)
{
    bool out_png = is_png_path(out);
    if (!out_png) {
        int rc = write_image(ctx, out, w, h, rgb);
        if (rc) return rc;
    }
    const char *maps[2] = {out_png ? out : NULL, png && (!out_png || strcmp(png, out) != 0) ? png : NULL};
    float range = robust_range(rgb, w, h);
    for (int k = 0; k < 2; ++k) {
        if (!maps[k]) continue;
        float used = 0.0f;
        pn_status st = pn_image_write_diverging_png(ctx, maps[k], w, h, rgb, range, &used);
        if (st != PN_OK) return fail(ctx, st);
        if (!quiet) printf("%s: diverging colour map, blue -%g .. white 0 .. red +%g (mean of RGB)\n", maps[k],
                           (double)used, (double)used);
    }
    return 0;
}

/* ---- fd -------------------------------------------------------------------- */
static const char fd_help[] =
    "usage: penumbra fd SCENE.xml --param KEY --tangent T --eps H -o OUT [options]\n"
    "\n"
    "Central finite differences of the rendered image along a tangent of one\n"
    "parameter, with common random numbers: renders at pi + H*T and at\n"
    "pi - H*T with the same seed and writes (I+ - I-) / (2H). The parameter is\n"
    "restored afterwards. The reference that derivative images are checked\n"
    "against ('penumbra forward').\n"
    "\n"
    "options:\n"
    "  --param KEY         the parameter ('penumbra info SCENE' lists them)\n"
    "  --tangent T         direction in parameter space:\n"
    "                        translate:x,y,z  every 3-vector of positions or a point moves by (x,y,z)\n"
    "                        scale:s          positions or a point: (v - c) * s, c the mean of the\n"
    "                                         vertices (scaling about it; zero for a lone point)\n"
    "                                         (curve control_points: positions move, radii stay)\n"
    "                        r,g,b            rgb, point or texel parameters: every 3-vector gets it\n"
    "                        NUMBER           every float gets it\n"
    "                        FILE.npy         exactly size float32/float64 values, any shape\n"
    "  --eps H             step (required; in the parameter's units, e.g. scene units)\n"
    "  -o, --output FILE   derivative image: .exr, .npy, .pfm (required)\n"
    "  --png FILE          also a PNG with a diverging colour map (symmetric range, printed);\n"
    "                      -o X.png writes that map too (a PNG holds no signed values)\n"
    "  --spp N             samples per pixel of each render (default: the scene's sampler)\n"
    "  --seed S            the seed both renders share (default: the scene's sampler seed)\n"
    COMMON_OPTIONS_HELP;

/* Sets the parameter to base + step * tangent, commits and renders. */
static int render_at(pn_context *ctx, pn_scene *sc, uint32_t index, uint32_t size, const float *base,
                     const float *tangent, double step, float *work, const pn_render_options *ro, float *rgb,
                     progress_state *ps)
{
    for (uint32_t i = 0; i < size; ++i) work[i] = (float)((double)base[i] + step * (double)tangent[i]);
    pn_status st = pn_scene_param_set(sc, index, work);
    if (st == PN_OK) st = pn_scene_commit(ctx, sc);
    progress_reset(ps);
    if (st == PN_OK) st = pn_render(ctx, sc, ro, rgb);
    return st == PN_OK ? 0 : fail(ctx, st);
}

static int cmd_fd(int argc, char **argv)
{
    if (wants_help(argc, argv)) return fputs(fd_help, stdout), 0;
    deriv_opts d;
    common_opts o;
    memset(&o, 0, sizeof o);
    int rc = split_deriv("fd", argc, argv, OPT_PARAM | OPT_TANGENT | OPT_EPS | OPT_PNG, &d);
    if (!rc) rc = parse_common("fd", d.rest_count, d.rest, &o, 1);
    if (!rc && !o.scene) rc = usage_error("fd", "%s", "missing SCENE");
    if (!rc && !d.param_count) rc = usage_error("fd", "%s", "missing --param KEY");
    if (!rc && !d.tangent) rc = usage_error("fd", "%s", "missing --tangent T");
    if (!rc && !d.has_eps) rc = usage_error("fd", "%s", "missing --eps H");
    if (!rc && !o.output) rc = usage_error("fd", "%s", "missing -o OUT");
    if (rc) return free_deriv(&d), free_opts(&o), rc;
    progress_state ps;
    pn_context *ctx = make_context(&o, &ps, 1);
    if (!ctx) return free_deriv(&d), free_opts(&o), 1;
    pn_scene *sc = NULL;
    float *base = NULL, *work = NULL, *tangent = NULL, *plus = NULL, *minus = NULL;
    pn_status st = load_scene(ctx, &o, &sc);
    uint32_t index = 0;
    pn_param_info pi;
    if (st != PN_OK) rc = fail(ctx, st);
    if (!rc) rc = find_param(ctx, sc, d.params[0], &index, &pi);
    if (!rc) rc = read_tangent("fd", ctx, sc, index, &pi, d.tangent, &tangent);
    pn_scene_info info;
    memset(&info, 0, sizeof info);
    if (!rc) {
        pn_scene_get_info(sc, &info);
        size_t n = (size_t)3 * info.width * info.height;
        base = malloc(sizeof(float) * pi.size);
        work = malloc(sizeof(float) * pi.size);
        plus = malloc(sizeof(float) * n);
        minus = malloc(sizeof(float) * n);
        if (!base || !work || !plus || !minus) {
            fprintf(stderr, "penumbra fd: out of memory\n");
            rc = 1;
        } else if ((st = pn_scene_param_get(sc, index, base)) != PN_OK) {
            rc = fail(ctx, st);
        }
    }
    if (!rc) {
        /* a step below float resolution at the parameter's magnitude moves nothing: all-zero differences that
         * look like a derivative of zero */
        uint32_t moving = 0, stuck = 0;
        for (uint32_t i = 0; i < pi.size; ++i) {
            if (tangent[i] == 0.0f) continue;
            moving++;
            float up = (float)((double)base[i] + d.eps * (double)tangent[i]);
            float down = (float)((double)base[i] - d.eps * (double)tangent[i]);
            stuck += up == base[i] || down == base[i];
        }
        if (moving && stuck == moving) {
            fprintf(stderr, "penumbra fd: --eps %g moves none of the %u values of '%s' that the tangent moves: "
                    "it is below float resolution at their magnitude\n", d.eps, moving, pi.key);
            rc = 1;
        } else if (stuck) {
            fprintf(stderr, "penumbra fd: warning: --eps %g leaves %u of the %u values of '%s' that the tangent moves "
                    "where they are (below float resolution at their magnitude)\n", d.eps, stuck, moving, pi.key);
        }
    }
    if (!rc) {
        pn_render_options ro;
        memset(&ro, 0, sizeof ro);
        ro.spp = o.spp;
        ro.seed = o.seed;
        ro.has_seed = o.has_seed;
        rc = render_at(ctx, sc, index, pi.size, base, tangent, d.eps, work, &ro, plus, &ps);
        if (!rc) rc = render_at(ctx, sc, index, pi.size, base, tangent, -d.eps, work, &ro, minus, &ps);
        /* restore pi (exactly: the saved floats) */
        if ((st = pn_scene_param_set(sc, index, base)) == PN_OK) st = pn_scene_commit(ctx, sc);
        if (!rc && st != PN_OK) rc = fail(ctx, st);
    }
    if (!rc) {
        size_t n = (size_t)3 * info.width * info.height;
        double inv = 1.0 / (2.0 * d.eps);
        for (size_t i = 0; i < n; ++i) plus[i] = (float)(((double)plus[i] - (double)minus[i]) * inv);
        rc = group_rank() == 0 ? write_derivative(ctx, o.output, d.png, info.width, info.height, plus, o.quiet) : 0;
        if (!rc && !o.quiet) print_stats(ctx, "fd (last of 2 renders)");
    }
    free(base);
    free(work);
    free(tangent);
    free(plus);
    free(minus);
    pn_scene_destroy(sc);
    pn_context_destroy(ctx);
    free_deriv(&d);
    free_opts(&o);
    return rc;
}

/* ---- forward --------------------------------------------------------------- */
static const char forward_help[] =
    "usage: penumbra forward SCENE.xml --param KEY --tangent T -o OUT [options]\n"
    "\n"
    "Forward-mode derivative image dI/dpi . T of one parameter along a tangent\n"
    "(continuous, primary and indirect boundary terms; compare with 'penumbra fd').\n"
    "\n"
    "options:\n"
    "  --param KEY         the parameter ('penumbra info SCENE' lists them)\n"
    "  --tangent T         direction in parameter space:\n"
    "                        translate:x,y,z  every 3-vector of positions or a point moves by (x,y,z)\n"
    "                        scale:s          positions or a point: (v - c) * s, c the mean of the\n"
    "                                         vertices (scaling about it; zero for a lone point)\n"
    "                                         (curve control_points: positions move, radii stay)\n"
    "                        r,g,b            rgb, point or texel parameters: every 3-vector gets it\n"
    "                        NUMBER           every float gets it\n"
    "                        FILE.npy         exactly size float32/float64 values, any shape\n"
    "  -o, --output FILE   derivative image: .exr, .npy, .pfm (required)\n"
    "  --png FILE          also a PNG with a diverging colour map (symmetric range, printed);\n"
    "                      -o X.png writes that map too (a PNG holds no signed values)\n"
    "  --spp N             default sample budget of every term (default: the scene's sampler)\n"
    "  --sppc N            samples per pixel of the continuous term (default: the integrator's\n"
    "                      sppc, else --spp; 0 switches the term off)\n"
    "  --sppp N            samples per pixel of the primary boundary term (silhouettes seen\n"
    "                      by the camera), as --sppc\n"
    "  --sppi N            samples per pixel of the indirect boundary term (shadows,\n"
    "                      reflections), as --sppc\n"
    "  --seed S            random seed (default: the scene's sampler seed)\n"
    COMMON_OPTIONS_HELP;

static int cmd_forward(int argc, char **argv)
{
    if (wants_help(argc, argv)) return fputs(forward_help, stdout), 0;
    deriv_opts d;
    common_opts o;
    memset(&o, 0, sizeof o);
    int rc = split_deriv("forward", argc, argv, OPT_PARAM | OPT_TANGENT | OPT_PNG | OPT_SPPC, &d);
    if (!rc) rc = parse_common("forward", d.rest_count, d.rest, &o, 1);
    if (!rc && !o.scene) rc = usage_error("forward", "%s", "missing SCENE");
    if (!rc && !d.param_count) rc = usage_error("forward", "%s", "missing --param KEY");
    if (!rc && !d.tangent) rc = usage_error("forward", "%s", "missing --tangent T");
    if (!rc && !o.output) rc = usage_error("forward", "%s", "missing -o OUT");
    if (rc) return free_deriv(&d), free_opts(&o), rc;
    progress_state ps;
    pn_context *ctx = make_context(&o, &ps, 1);
    if (!ctx) return free_deriv(&d), free_opts(&o), 1;
    pn_scene *sc = NULL;
    float *tangent = NULL, *rgb = NULL;
    pn_status st = load_scene(ctx, &o, &sc);
    uint32_t index = 0;
    pn_param_info pi;
    if (st != PN_OK) rc = fail(ctx, st);
    if (!rc) rc = find_param(ctx, sc, d.params[0], &index, &pi);
    if (!rc) rc = read_tangent("forward", ctx, sc, index, &pi, d.tangent, &tangent);
    pn_scene_info info;
    memset(&info, 0, sizeof info);
    if (!rc) {
        pn_scene_get_info(sc, &info);
        rgb = malloc(sizeof(float) * 3u * info.width * info.height);
        if (!rgb) fprintf(stderr, "penumbra forward: out of memory\n"), rc = 1;
    }
    if (!rc) {
        pn_derivative_options dopt;
        memset(&dopt, 0, sizeof dopt);
        dopt.spp = o.spp;
        dopt.sppc = d.sppc;
        dopt.sppp = d.sppp;
        dopt.sppi = d.sppi;
        dopt.seed = o.seed;
        dopt.has_seed = o.has_seed;
        progress_reset(&ps);
        if ((st = pn_render_forward(ctx, sc, index, tangent, &dopt, rgb)) != PN_OK) rc = fail(ctx, st);
    }
    if (!rc) {
        rc = group_rank() == 0 ? write_derivative(ctx, o.output, d.png, info.width, info.height, rgb, o.quiet) : 0;
        if (!rc && !o.quiet) print_stats(ctx, o.output);
    }
    free(tangent);
    free(rgb);
    pn_scene_destroy(sc);
    pn_context_destroy(ctx);
    free_deriv(&d);
    free_opts(&o);
    return rc;
}

/* ---- backward -------------------------------------------------------------- */
static const char backward_help[] =
    "usage: penumbra backward SCENE.xml (--adjoint ADJ | --loss l2 --target REF) -o DIR [options]\n"
    "\n"
    "Reverse mode: the gradient of a scalar loss with respect to every\n"
    "parameter (or the --param ones), written as DIR/KEY.npy (float32; shape\n"
    "(n/3, 3) for positions, normals, points, colours and texels, (n/2, 2) for\n"
    "texcoords, (n,) otherwise; '/' in a key becomes '_'). DIR is created if\n"
    "missing.\n"
    "\n"
    "options:\n"
    "  --adjoint FILE      dloss/dI as an image of the film's size (.exr, .npy, .pfm);\n"
    "                      the gradient is that of sum(adjoint * I)\n"
    "  --loss l2           loss = sum((I - target)^2) / (W*H*3), with I rendered first at\n"
    "  --target FILE         the same --spp and --seed; the loss value is printed\n"
    "  -o, --output DIR    output folder (required)\n"
    "  --param KEY         only this parameter's gradient (repeatable; default: all)\n"
    "  --spp N             samples per pixel (default: the scene's sampler)\n"
    "  --sppc N, --sppp N, --sppi N\n"
    "                      budgets of the continuous, primary and indirect terms (default:\n"
    "                      the integrator's, else --spp; 0 switches a term off)\n"
    "  --seed S            random seed (default: the scene's sampler seed)\n"
    COMMON_OPTIONS_HELP;

/* mkdir -p: creates each missing folder of path. 0, or 1 with a message. */
static int make_dirs(const char *path)
{
    size_t n = strlen(path);
    char *p = malloc(n + 1);
    if (!p) return 1;
    memcpy(p, path, n + 1);
    int rc = 0;
    for (size_t i = 1; i <= n && !rc; ++i) {
        if (p[i] != '/' && p[i] != 0) continue;
        char c = p[i];
        p[i] = 0;
        struct stat sb;
        if (mkdir(p, 0777) != 0 && !(errno == EEXIST && stat(p, &sb) == 0 && S_ISDIR(sb.st_mode))) {
            fprintf(stderr, "penumbra backward: cannot create folder '%s': %s\n", p,
                    errno == EEXIST ? "a file of that name exists" : strerror(errno));
            rc = 1;
        }
        p[i] = c;
    }
    free(p);
    return rc;
}

/* Reads an image that must have the film's size into *out; 0 or 1. */
static int read_film_image(pn_context *ctx, const char *what, const char *path, const pn_scene_info *info,
                           float **out)
{
    uint32_t w = 0, h = 0;
    pn_status st = pn_image_read(ctx, path, &w, &h, out);
    if (st != PN_OK) return fail(ctx, st);
    if (w != info->width || h != info->height) {
        fprintf(stderr, "penumbra backward: %s '%s' is %u x %u but the film is %u x %u\n", what, path, w, h,
                info->width, info->height);
        pn_free(*out);
        *out = NULL;
        return 1;
    }
    return 0;
}

/* Writes one gradient as DIR/KEY.npy and prints its size and norm. */
static int write_gradient(const char *dir, const pn_param_info *pi, const float *g, int quiet)
{
    size_t n = strlen(dir) + strlen(pi->key) + 8;
    char *path = malloc(n);
    if (!path) return 1;
    snprintf(path, n, "%s/%s.npy", dir, pi->key);
    for (char *c = path + strlen(dir) + 1; *c; ++c)
        if (*c == '/' || *c == '\\') *c = '_';
    uint64_t shape[2];
    int ndim = 1;
    shape[0] = pi->size;
    int vec3 = !strcmp(pi->kind, "positions") || !strcmp(pi->kind, "normals") || !strcmp(pi->kind, "point") ||
               !strcmp(pi->kind, "rgb") || !strcmp(pi->kind, "texels");
    if (vec3 && pi->size % 3 == 0) {
        shape[0] = pi->size / 3;
        shape[1] = 3;
        ndim = 2;
    } else if (!strcmp(pi->kind, "texcoords") && pi->size % 2 == 0) {
        shape[0] = pi->size / 2;
        shape[1] = 2;
        ndim = 2;
    }
    char msg[1024];
    int rc = 0;
    if (npy_write_floats(path, g, shape, ndim, msg, sizeof msg) != 0) {
        fprintf(stderr, "penumbra backward: %s\n", msg);
        rc = 1;
    } else if (!quiet) {
        double s2 = 0.0;
        for (uint32_t i = 0; i < pi->size; ++i) s2 += (double)g[i] * (double)g[i];
        printf("  %-44s %9u  |grad| %.6g\n", path, pi->size, sqrt(s2));
    }
    free(path);
    return rc;
}

static int cmd_backward(int argc, char **argv)
{
    if (wants_help(argc, argv)) return fputs(backward_help, stdout), 0;
    deriv_opts d;
    common_opts o;
    memset(&o, 0, sizeof o);
    int rc = split_deriv("backward", argc, argv, OPT_PARAM | OPT_ADJOINT | OPT_SPPC, &d);
    if (!rc) rc = parse_common("backward", d.rest_count, d.rest, &o, 1);
    if (!rc && !o.scene) rc = usage_error("backward", "%s", "missing SCENE");
    if (!rc && d.adjoint && (d.loss || d.target))
        rc = usage_error("backward", "%s", "give either --adjoint or --loss l2 --target, not both");
    if (!rc && !d.adjoint && !d.loss && !d.target)
        rc = usage_error("backward", "%s", "missing --adjoint ADJ or --loss l2 --target REF");
    if (!rc && d.loss && !d.target) rc = usage_error("backward", "%s", "--loss l2 needs --target REF");
    if (!rc && d.target && !d.loss) rc = usage_error("backward", "%s", "--target needs --loss l2");
    if (!rc && !o.output) rc = usage_error("backward", "%s", "missing -o DIR");
    if (rc) return free_deriv(&d), free_opts(&o), rc;
    progress_state ps;
    pn_context *ctx = make_context(&o, &ps, 1);
    if (!ctx) return free_deriv(&d), free_opts(&o), 1;
    pn_scene *sc = NULL;
    float *adjoint = NULL, *image = NULL, *target = NULL;
    float **grads = NULL;
    uint32_t count = 0;
    pn_status st = load_scene(ctx, &o, &sc);
    if (st != PN_OK) rc = fail(ctx, st);
    pn_scene_info info;
    memset(&info, 0, sizeof info);
    if (!rc) {
        pn_scene_get_info(sc, &info);
        count = pn_scene_param_count(sc);
        grads = calloc(count ? count : 1, sizeof *grads);
        if (!grads) fprintf(stderr, "penumbra backward: out of memory\n"), rc = 1;
    }
    /* the parameters asked for (all by default), with their buffers */
    for (size_t k = 0; !rc && k < d.param_count; ++k) {
        uint32_t index;
        pn_param_info pi;
        rc = find_param(ctx, sc, d.params[k], &index, &pi);
        if (!rc && !grads[index] && !(grads[index] = malloc(sizeof(float) * pi.size)))
            fprintf(stderr, "penumbra backward: out of memory\n"), rc = 1;
    }
    for (uint32_t i = 0; !rc && !d.param_count && i < count; ++i) {
        pn_param_info pi;
        if ((st = pn_scene_param_info(sc, i, &pi)) != PN_OK) rc = fail(ctx, st);
        else if (!(grads[i] = malloc(sizeof(float) * pi.size)))
            fprintf(stderr, "penumbra backward: out of memory\n"), rc = 1;
    }
    if (!rc && d.adjoint) rc = read_film_image(ctx, "adjoint image", d.adjoint, &info, &adjoint);
    if (!rc && d.loss) {
        /* l2: loss = sum (I - T)^2 / N and dloss/dI = 2 (I - T) / N, N = W H 3 */
        rc = read_film_image(ctx, "target image", d.target, &info, &target);
        size_t n = (size_t)3 * info.width * info.height;
        if (!rc && (!(image = malloc(sizeof(float) * n)) || !(adjoint = malloc(sizeof(float) * n))))
            fprintf(stderr, "penumbra backward: out of memory\n"), rc = 1;
        if (!rc) {
            pn_render_options ro;
            memset(&ro, 0, sizeof ro);
            ro.spp = o.spp;
            ro.seed = o.seed;
            ro.has_seed = o.has_seed;
            progress_reset(&ps);
            if ((st = pn_render(ctx, sc, &ro, image)) != PN_OK) rc = fail(ctx, st);
        }
        if (!rc) {
            double loss = 0.0, inv = 1.0 / (double)n;
            for (size_t i = 0; i < n; ++i) {
                double r = (double)image[i] - (double)target[i];
                loss += r * r;
                adjoint[i] = (float)(2.0 * r * inv);
            }
            loss *= inv;
            if (group_rank() == 0) printf("loss (l2, mean over pixels and channels) %.9g\nloss=%.9g\n", loss, loss);
        }
    }
    if (!rc) {
        pn_derivative_options dopt;
        memset(&dopt, 0, sizeof dopt);
        dopt.spp = o.spp;
        dopt.sppc = d.sppc;
        dopt.sppp = d.sppp;
        dopt.sppi = d.sppi;
        dopt.seed = o.seed;
        dopt.has_seed = o.has_seed;
        progress_reset(&ps);
        if ((st = pn_render_backward(ctx, sc, adjoint, &dopt, grads)) != PN_OK) rc = fail(ctx, st);
    }
    if (!rc && group_rank() == 0) rc = make_dirs(o.output);
    if (!rc && !o.quiet) printf("gradients in %s:\n", o.output);
    for (uint32_t i = 0; !rc && group_rank() == 0 && i < count; ++i) {
        if (!grads[i]) continue;
        pn_param_info pi;
        if ((st = pn_scene_param_info(sc, i, &pi)) != PN_OK) rc = fail(ctx, st);
        else rc = write_gradient(o.output, &pi, grads[i], o.quiet);
    }
    if (!rc && !o.quiet) print_stats(ctx, "backward");
    for (uint32_t i = 0; grads && i < count; ++i) free(grads[i]);
    free(grads);
    pn_free(target);
    free(image);
    if (d.adjoint) pn_free(adjoint);
    else free(adjoint);
    pn_scene_destroy(sc);
    pn_context_destroy(ctx);
    free_deriv(&d);
    free_opts(&o);
    return rc;
}

/* ---- main ------------------------------------------------------------------ */
static const char main_help[] =
    "usage: penumbra COMMAND [options]\n"
    "\n"
    "penumbra renders Mitsuba 3 XML scenes and their derivatives with respect\n"
    "to geometry, materials and lights.\n"
    "\n"
    "commands:\n"
    "  render    render a scene to an image\n"
    "  forward   derivative image along a tangent of one parameter\n"
    "  backward  gradients of a loss with respect to the parameters (KEY.npy files)\n"
    "  fd        finite-difference derivative image (reference for forward)\n"
    "  info      list what a scene contains and its parameters\n"
    "  compare   error figures between two images\n"
    "  demo      render the built-in demonstration scene\n"
    "  help      this text; 'penumbra COMMAND --help' for a command's options\n"
    "\n"
    "  --version prints the version.\n"
    "\n"
    "Built with MPI and started by mpirun or srun, render, forward, backward and fd\n"
    "share each render's work between the ranks; rank 0 writes the outputs\n"
    "(docs/cluster.md).\n";

static int run_command(int argc, char **argv)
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
    if (!strcmp(cmd, "fd")) return cmd_fd(argc - 2, argv + 2);
    if (!strcmp(cmd, "forward")) return cmd_forward(argc - 2, argv + 2);
    if (!strcmp(cmd, "backward")) return cmd_backward(argc - 2, argv + 2);
    if (!strcmp(cmd, "help") || !strcmp(cmd, "--help") || !strcmp(cmd, "-h")) return fputs(main_help, stdout), 0;
    if (!strcmp(cmd, "--version")) {
        printf("penumbra %d.%d.%d\n", PN_VERSION_MAJOR, PN_VERSION_MINOR, PN_VERSION_PATCH);
        return 0;
    }
    fprintf(stderr, "penumbra: unknown command '%s'\n\n", cmd);
    fputs(main_help, stderr);
    return 2;
}

int main(int argc, char **argv)
{
    if (group_init(&argc, &argv)) return 1;
    return group_finish(run_command(argc, argv));
}
