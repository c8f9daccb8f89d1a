/* The command line as a user meets it: help on every command, bad input
 * (malformed XML, missing files, unknown plugins, NaN vertices, degenerate
 * triangles, absurd resolutions and sample counts, bad options) gives a
 * clear message and a non-zero exit, never a crash; render, info and
 * compare work end to end; fd is checked against exact linearity, and the
 * derivative commands' argument errors are clear (their numbers are tested
 * with the renderer's derivative tests). Each case runs the binary in its
 * own process. */
#define _POSIX_C_SOURCE 200809L
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

#include "penumbra/penumbra.h"

static char dir_[256];
static char out_[65536];

/* Runs the CLI with the given argument string; captures stdout+stderr into
 * out_ and returns the exit status (or 128 + signal when it crashed). */
static int run(const char *fmt, ...)
{
    char args[2048], cmd[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(args, sizeof args, fmt, ap);
    va_end(ap);
    snprintf(cmd, sizeof cmd, "cd %s && %s %s 2>&1", dir_, PN_CLI, args);
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    size_t n = fread(out_, 1, sizeof out_ - 1, p);
    out_[n] = 0;
    int st = pclose(p);
    if (WIFSIGNALED(st)) return 128 + WTERMSIG(st);
    return WEXITSTATUS(st);
}

static void write_file(const char *name, const char *text)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir_, name);
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

static int setup(void **state)
{
    (void)state;
    snprintf(dir_, sizeof dir_, "/tmp/pn_cli_XXXXXX");
    return mkdtemp(dir_) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[512];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir_);
    return system(cmd) == 0 ? 0 : -1;
}

#define SCENE_HEAD(defaults)                                                                \
    "<scene version=\"3.0.0\">\n" defaults                                                  \
    "  <sensor type=\"perspective\">\n"                                                     \
    "    <transform name=\"to_world\"><lookat origin=\"0,0,3\" target=\"0,0,0\" up=\"0,1,0\"/></transform>\n" \
    "    <film type=\"hdrfilm\"><integer name=\"width\" value=\"$res\"/><integer name=\"height\" value=\"8\"/></film>\n" \
    "    <sampler type=\"independent\"><integer name=\"sample_count\" value=\"$spp\"/></sampler>\n" \
    "  </sensor>\n"

static void help_everywhere(void **state)
{
    (void)state;
    const char *cmds[] = {"render", "info", "compare", "demo", "fd", "forward", "backward"};
    for (int i = 0; i < 7; ++i) {
        assert_int_equal(run("%s --help", cmds[i]), 0);
        assert_non_null(strstr(out_, "usage: penumbra"));
    }
    assert_int_equal(run("--help"), 0);
    assert_non_null(strstr(out_, "commands:"));
    /* every option of the derivative commands is documented */
    static const char *const fd_opts[] = {"--param", "--tangent", "translate:", "scale:", ".npy", "--eps",
                                          "--output", "--png", "--spp", "--seed", "--threads", "-D", "--quiet"};
    assert_int_equal(run("fd --help"), 0);
    for (size_t i = 0; i < sizeof fd_opts / sizeof fd_opts[0]; ++i) assert_non_null(strstr(out_, fd_opts[i]));
    assert_int_equal(run("forward --help"), 0);
    for (size_t i = 0; i < sizeof fd_opts / sizeof fd_opts[0]; ++i)
        if (strcmp(fd_opts[i], "--eps")) assert_non_null(strstr(out_, fd_opts[i]));
    assert_non_null(strstr(out_, "--sppc"));
    static const char *const bw_opts[] = {"--adjoint", "--loss l2", "--target", "--output DIR", "--param",
                                          "--spp", "--seed", "--threads", "-D", "--quiet"};
    assert_int_equal(run("backward --help"), 0);
    for (size_t i = 0; i < sizeof bw_opts / sizeof bw_opts[0]; ++i) assert_non_null(strstr(out_, bw_opts[i]));
    assert_int_equal(run("--help"), 0);
    assert_non_null(strstr(out_, "backward"));
    assert_int_equal(run("frobnicate"), 2);
    assert_non_null(strstr(out_, "unknown command"));
    assert_int_equal(run(""), 2);
}

/* A 1 x 2 float32 .npy image (H, W, 3) holding v in every value but the first, which is first. */
static void write_npy(const char *name, float first, float v)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir_, name);
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    char header[96] = "{'descr': '<f4', 'fortran_order': False, 'shape': (1, 2, 3), }";
    size_t hl = strlen(header);
    while ((10 + hl + 1) % 16) header[hl++] = ' ';
    header[hl++] = '\n';
    unsigned char pre[10] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0, (unsigned char)hl, 0};
    fwrite(pre, 1, 10, f);
    fwrite(header, 1, hl, f);
    float data[6] = {first, v, v, v, v, v};
    fwrite(data, sizeof(float), 6, f);
    fclose(f);
}

static void render_info_compare(void **state)
{
    (void)state;
    write_file("ok.xml", SCENE_HEAD("  <default name=\"res\" value=\"8\"/><default name=\"spp\" value=\"4\"/>\n")
               "  <emitter type=\"constant\"/>\n"
               "  <shape type=\"sphere\"><bsdf type=\"diffuse\"/></shape>\n"
               "</scene>\n");
    assert_int_equal(run("render ok.xml -o a.exr -q"), 0);
    assert_int_equal(run("render ok.xml -o b.exr -q --seed 3 -D res=8"), 0);
    assert_int_equal(run("render ok.xml -o a.png -q"), 0);
    assert_int_equal(run("render ok.xml -o a.npy -q --threads 1"), 0);
    assert_int_equal(run("compare a.exr a.exr"), 0);
    assert_non_null(strstr(out_, "mae=0 rmse=0 rel=0"));
    assert_int_equal(run("compare a.exr b.exr"), 0);
    assert_null(strstr(out_, "mae=0 "));
    assert_int_equal(run("compare a.exr a.npy"), 0);
    assert_non_null(strstr(out_, "mae=0 "));
    /* a NaN or an infinity is no zero difference: counted, left out, exit status 1 (it printed max=0) */
    write_npy("nan.npy", NAN, 0.5f);
    write_npy("inf.npy", INFINITY, 0.5f);
    write_npy("half.npy", 0.5f, 0.5f);
    assert_int_equal(run("compare nan.npy half.npy"), 1);
    assert_non_null(strstr(out_, "mae=0 rmse=0 rel=0 max=0 nonfinite=1"));
    assert_non_null(strstr(out_, "NaN or infinite"));
    assert_int_equal(run("compare half.npy inf.npy"), 1);
    assert_non_null(strstr(out_, "nonfinite=1"));
    assert_int_equal(run("compare half.npy half.npy"), 0);
    assert_non_null(strstr(out_, "nonfinite=0"));
    assert_int_equal(run("info ok.xml"), 0);
    assert_non_null(strstr(out_, "sphere"));
    assert_non_null(strstr(out_, "8 x 8, 4 spp"));
}

/* A bad scene must fail with exit status 1 and a message containing `want`. */
static void expect_fail(const char *file, const char *want)
{
    int rc = run("render %s -o x.exr -q", file);
    if (rc != 1 || !strstr(out_, want)) fprintf(stderr, "output for %s: %s\n", file, out_);
    assert_int_equal(rc, 1);
    assert_non_null(strstr(out_, want));
}

static void bad_scenes(void **state)
{
    (void)state;
    write_file("malformed.xml", "<scene version=\"3.0.0\">\n  <shape type=\"sphere\">\n</scene>\n");
    expect_fail("malformed.xml", "malformed.xml:3");
    expect_fail("does-not-exist.xml", "does-not-exist.xml");
    write_file("unknown.xml", "<scene version=\"3.0.0\">\n  <shape type=\"teapot\"/>\n</scene>\n");
    expect_fail("unknown.xml", "unknown.xml:2");
    expect_fail("unknown.xml", "teapot");
    write_file("missing_mesh.xml", "<scene version=\"3.0.0\">\n<shape type=\"obj\">\n"
                                   "<string name=\"filename\" value=\"nowhere.obj\"/></shape>\n</scene>\n");
    expect_fail("missing_mesh.xml", "nowhere.obj");
    write_file("nan.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n");
    write_file("nan.xml", "<scene version=\"3.0.0\">\n<shape type=\"obj\">\n"
                          "<string name=\"filename\" value=\"nan.obj\"/></shape>\n</scene>\n");
    expect_fail("nan.xml", "nan.obj");
    write_file("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
    write_file("flat.xml", "<scene version=\"3.0.0\">\n<shape type=\"obj\">\n"
                           "<string name=\"filename\" value=\"flat.obj\"/></shape>\n</scene>\n");
    expect_fail("flat.xml", "flat.obj");
    write_file("res.xml", SCENE_HEAD("") "</scene>\n");
    assert_int_equal(run("render res.xml -o x.exr -q -D res=100000000 -D spp=1"), 1);
    assert_non_null(strstr(out_, "width"));
    assert_int_equal(run("render res.xml -o x.exr -q -D res=8 -D spp=0"), 1);
    assert_non_null(strstr(out_, "sample_count"));
    assert_int_equal(run("render res.xml -o x.exr -q -D res=-5 -D spp=1"), 1);
    assert_int_equal(run("render res.xml -o x.exr -q -D res=8"), 1);
    assert_non_null(strstr(out_, "spp"));
}

static void bad_options(void **state)
{
    (void)state;
    write_file("ok2.xml", SCENE_HEAD("<default name=\"res\" value=\"8\"/><default name=\"spp\" value=\"1\"/>") "</scene>\n");
    assert_int_equal(run("render ok2.xml -o x.exr --spp 0"), 2);
    assert_int_equal(run("render ok2.xml -o x.exr --spp 1e9"), 2);
    assert_int_equal(run("render ok2.xml -o x.exr --spp 99999999999"), 2);
    assert_int_equal(run("render ok2.xml -o x.exr --threads -1"), 2);
    assert_int_equal(run("render ok2.xml -o x.exr --bogus"), 2);
    assert_int_equal(run("render ok2.xml"), 2);
    assert_non_null(strstr(out_, "-o"));
    assert_int_equal(run("render ok2.xml -o x.exr -D novalue"), 2);
    assert_int_equal(run("render ok2.xml -o x.unknown -q"), 1);
    assert_non_null(strstr(out_, "x.unknown"));
    assert_int_equal(run("compare only-one.exr"), 2);
    assert_int_equal(run("compare missing1.exr missing2.exr"), 1);
    assert_non_null(strstr(out_, "missing1.exr"));
}


/* ---- parameters and derivative commands ---------------------------------- */

/* A diffuse plane lit by a point light, seen directly (max_depth 2), and a
 * sphere with its own BSDF shadowing part of it: every pixel is linear in
 * the plane's reflectance, and no sampling decision depends on it. */
#define PLANE_SCENE                                                                                           \
    "<scene version=\"3.0.0\">\n"                                                                             \
    "  <default name=\"rho\" value=\"0.5\"/>\n"                                                               \
    "  <integrator type=\"path\"><integer name=\"max_depth\" value=\"2\"/></integrator>\n"                    \
    "  <sensor type=\"perspective\">\n"                                                                       \
    "    <transform name=\"to_world\"><lookat origin=\"0,0,3\" target=\"0,0,0\" up=\"0,1,0\"/></transform>\n" \
    "    <film type=\"hdrfilm\"><integer name=\"width\" value=\"16\"/><integer name=\"height\" value=\"12\"/></film>\n" \
    "    <sampler type=\"independent\"><integer name=\"sample_count\" value=\"8\"/></sampler>\n"            \
    "  </sensor>\n"                                                                                           \
    "  <emitter type=\"point\" id=\"lamp\"><point name=\"position\" x=\"0.5\" y=\"0.5\" z=\"2\"/>"            \
    "<rgb name=\"intensity\" value=\"4,4,4\"/></emitter>\n"                                                   \
    "  <shape type=\"rectangle\" id=\"floor\"><transform name=\"to_world\"><scale value=\"3\"/></transform>\n" \
    "    <bsdf type=\"diffuse\" id=\"mat\"><rgb name=\"reflectance\" value=\"$rho\"/></bsdf></shape>\n"      \
    "  <shape type=\"sphere\" id=\"ball\"><point name=\"center\" x=\"0\" y=\"0\" z=\"0.5\"/>"                \
    "<float name=\"radius\" value=\"0.3\"/><bsdf type=\"diffuse\"/></shape>\n"                               \
    "</scene>\n"

/* Reads an image of the test folder (16 x 12 expected). */
static float *read_image(const char *name)
{
    pn_context *ctx = NULL;
    assert_int_equal(pn_context_create(1, &ctx), PN_OK);
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir_, name);
    uint32_t w = 0, h = 0;
    float *img = NULL;
    pn_status st = pn_image_read(ctx, path, &w, &h, &img);
    if (st != PN_OK) fprintf(stderr, "%s\n", pn_context_message(ctx));
    assert_int_equal(st, PN_OK);
    assert_int_equal(w, 16);
    assert_int_equal(h, 12);
    pn_context_destroy(ctx);
    return img;
}

static void info_lists_parameters(void **state)
{
    (void)state;
    write_file("plane.xml", PLANE_SCENE);
    assert_int_equal(run("info plane.xml"), 0);
    /* rectangle: positions, normals, texcoords; sphere: centre, radius; two
     * diffuse reflectances; the point light's intensity */
    assert_non_null(strstr(out_, "parameters (8)"));
    const char *line = strstr(out_, "floor.vertex_positions");
    assert_non_null(line);
    assert_true(strncmp(line + strcspn(line, "0123456789"), "12  positions", 13) == 0);
    assert_non_null(strstr(out_, "ball.radius"));
    assert_non_null(strstr(out_, "mat.reflectance.value"));
    assert_non_null(strstr(out_, "bsdf_1.reflectance.value"));
    assert_non_null(strstr(out_, "lamp.intensity.value"));
}

static void fd_is_exact_for_linear_parameter(void **state)
{
    (void)state;
    write_file("plane.xml", PLANE_SCENE);
    const char *fd = "fd plane.xml --param mat.reflectance.value --tangent 1 --seed 3 --threads 2 -q";
    assert_int_equal(run("%s --eps 0.1 -o fd1.exr --png fd1.png", fd), 0);
    assert_int_equal(run("%s --eps 0.01 -o fd2.npy", fd), 0);
    assert_int_equal(run("render plane.xml -D rho=0.6 --seed 3 --threads 2 -q -o a.exr"), 0);
    assert_int_equal(run("render plane.xml -D rho=0.4 --seed 3 --threads 2 -q -o b.exr"), 0);
    float *f1 = read_image("fd1.exr"), *f2 = read_image("fd2.npy");
    float *a = read_image("a.exr"), *b = read_image("b.exr");
    int lit = 0, dark = 0;
    for (int i = 0; i < 16 * 12 * 3; ++i) {
        /* I is rho times a fixed sum (plus what rho does not touch), so the
         * FD quotient does not depend on h: what separates h = 0.1 from 0.01
         * is float rounding of I+ and I- (ulps of |I| over 8 samples and
         * the film sums) divided by the smaller step: up to 2e-5 relative to
         * the larger of the pixel's derivative and its value in this scene;
         * 1e-4 leaves room. Pixels rho does not touch are exactly 0 in both. */
        float scale = fmaxf(fabsf(f1[i]), a[i]);
        assert_true(fabsf(f1[i] - f2[i]) <= 1e-4f * scale);
        /* 0.5 +- 0.1 rounds to the same floats as -D rho=0.6 / 0.4, and the
         * renders share the seed: the same images, so the same quotient up
         * to the last rounding of the float result */
        float want = (float)(((double)a[i] - (double)b[i]) / 0.2);
        assert_true(fabsf(f1[i] - want) <= 1e-6f * fabsf(want));
        if (f1[i] > 0.0f) ++lit;
        else if (f1[i] == 0.0f) ++dark;
    }
    /* the test means something only if most pixels see the lit plane and
     * some see what rho does not touch (the sphere, its shadow): exact 0 */
    assert_true(lit > 16 * 12 * 3 / 2);
    assert_true(lit + dark == 16 * 12 * 3);
    assert_true(dark > 0);
    free(f1);
    free(f2);
    free(a);
    free(b);
    assert_int_equal(run("%s --eps 0.1 -o fd1.exr --png fd1.png", "fd plane.xml --param mat.reflectance.value --tangent 1 --seed 3"), 0);
    assert_non_null(strstr(out_, "fd1.png: diverging colour map"));
    /* -o *.png gets the colour map: a negative derivative (tangent -1) is blue, where a plain 8-bit PNG clamped
     * it to black */
    assert_int_equal(run("fd plane.xml --param mat.reflectance.value --tangent -1 --seed 3 --eps 0.1 -o neg.png"), 0);
    assert_non_null(strstr(out_, "neg.png: diverging colour map"));
    float *neg = read_image("neg.png");
    int blue = 0;
    for (int i = 0; i < 16 * 12; ++i) blue += neg[3 * i + 2] > 0.5f && neg[3 * i + 2] > neg[3 * i] + 0.1f;
    assert_true(blue > 16 * 12 / 2);
    free(neg);
}

static void fd_argument_errors(void **state)
{
    (void)state;
    write_file("plane.xml", PLANE_SCENE);
    const char *base = "fd plane.xml --eps 0.1 -o x.exr -q";
    assert_int_equal(run("%s --param mat.reflectance.value --tangent abc", base), 2);
    assert_non_null(strstr(out_, "cannot parse --tangent 'abc'"));
    assert_int_equal(run("%s --param mat.reflectance.value --tangent 1,2", base), 2);
    assert_non_null(strstr(out_, "three finite numbers"));
    assert_int_equal(run("%s --param mat.reflectance.value --tangent translate:1,0,0", base), 2);
    assert_non_null(strstr(out_, "positions and points"));
    assert_int_equal(run("%s --param floor.vertex_positions --tangent 1,0,0", base), 2);
    assert_non_null(strstr(out_, "translate:"));
    assert_int_equal(run("%s --param ball.center --tangent translate:1,0", base), 2);
    assert_int_equal(run("%s --param ball.radius --tangent inf", base), 2);
    {
        /* a .npy whose shape claims 2^31 float64 values over 8 bytes: refused before its 16 GB are allocated, with a
         * message giving both counts */
        static const char head[] = "\x93NUMPY\x01\x00\x46\x00{'descr': '<f8', 'fortran_order': False, "
                                   "'shape': (2147483648,), }";
        char path[512];
        snprintf(path, sizeof path, "%s/huge.npy", dir_);
        FILE *f = fopen(path, "wb");
        assert_non_null(f);
        fwrite(head, 1, sizeof head - 1, f);
        for (size_t i = sizeof head - 1; i < 10 + 0x45; ++i) fputc(' ', f);
        fputc('\n', f);
        fwrite("\0\0\0\0\0\0\xf0\x3f", 1, 8, f);
        fclose(f);
        assert_int_equal(run("%s --param mat.reflectance.value --tangent huge.npy", base), 1);
        if (!strstr(out_, "8 bytes of data for 2147483648 values")) fail_msg("%s", out_);
    }
    assert_int_equal(run("%s --param mat.nothing --tangent 1", base), 1);
    assert_non_null(strstr(out_, "no parameter 'mat.nothing'"));
    assert_non_null(strstr(out_, "mat.reflectance.value")); /* the keys are listed */
    assert_int_equal(run("fd plane.xml --param mat.reflectance.value --tangent 1 -o x.exr"), 2);
    assert_non_null(strstr(out_, "--eps"));
    assert_int_equal(run("fd plane.xml --param mat.reflectance.value --tangent 1 --eps 0 -o x.exr"), 2);
    assert_int_equal(run("fd plane.xml --param mat.reflectance.value --eps 0.1 -o x.exr"), 2);
    assert_non_null(strstr(out_, "--tangent"));
    /* a step below float resolution moved nothing and wrote an all-zero \"derivative\" with status 0 */
    assert_int_equal(run("fd plane.xml --param mat.reflectance.value --tangent 1 --eps 1e-12 -o x.exr -q"), 1);
    assert_non_null(strstr(out_, "below float resolution"));
    assert_int_equal(run("fd plane.xml --tangent 1 --eps 0.1 -o x.exr"), 2);
    assert_non_null(strstr(out_, "--param"));
    /* .npy tangents: any shape with the right count (here 1 x 4 x 3 for 4
     * vertices), else a message with both counts */
    pn_context *ctx = NULL;
    assert_int_equal(pn_context_create(1, &ctx), PN_OK);
    float t[12] = {0};
    char path[512];
    snprintf(path, sizeof path, "%s/t12.npy", dir_);
    assert_int_equal(pn_image_write(ctx, path, 4, 1, 3, t), PN_OK);
    snprintf(path, sizeof path, "%s/t6.npy", dir_);
    assert_int_equal(pn_image_write(ctx, path, 2, 1, 3, t), PN_OK);
    pn_context_destroy(ctx);
    assert_int_equal(run("%s --param floor.vertex_positions --tangent t12.npy", base), 0);
    /* a zero tangent gives a zero image */
    float *z = read_image("x.exr");
    for (int i = 0; i < 16 * 12 * 3; ++i) assert_true(z[i] == 0.0f);
    free(z);
    assert_int_equal(run("%s --param floor.vertex_positions --tangent t6.npy", base), 2);
    assert_non_null(strstr(out_, "holds 6 values but the parameter has 12"));
    assert_int_equal(run("%s --param floor.vertex_positions --tangent missing.npy", base), 1);
    assert_non_null(strstr(out_, "missing.npy"));
    write_file("junk.npy", "not an array");
    assert_int_equal(run("%s --param floor.vertex_positions --tangent junk.npy", base), 1);
    assert_non_null(strstr(out_, "not a .npy file"));
    /* a step that makes the scene invalid fails cleanly */
    assert_int_equal(run("fd plane.xml --param ball.radius --tangent -1 --eps 1 -o x.exr -q"), 1);
    assert_non_null(strstr(out_, "radius"));
}

static void forward_backward_argument_errors(void **state)
{
    (void)state;
    write_file("plane.xml", PLANE_SCENE);
    assert_int_equal(run("forward plane.xml --param mat.reflectance.value -o d.exr"), 2);
    assert_non_null(strstr(out_, "missing --tangent"));
    assert_int_equal(run("forward plane.xml --tangent 1 -o d.exr"), 2);
    assert_non_null(strstr(out_, "missing --param"));
    assert_int_equal(run("forward plane.xml --param mat.reflectance.value --tangent 1"), 2);
    assert_non_null(strstr(out_, "-o"));
    assert_int_equal(run("forward plane.xml --param mat.reflectance.value --tangent x -o d.exr"), 2);
    assert_int_equal(run("forward plane.xml --param mat.reflectance.value --tangent 1 --sppc -1 -o d.exr"), 2);
    assert_int_equal(run("forward plane.xml --param nope --tangent 1 -o d.exr"), 1);
    assert_non_null(strstr(out_, "no parameter 'nope'"));

    assert_int_equal(run("backward plane.xml -o g"), 2);
    assert_non_null(strstr(out_, "missing --adjoint"));
    assert_int_equal(run("backward plane.xml --loss l2 -o g"), 2);
    assert_non_null(strstr(out_, "--target"));
    assert_int_equal(run("backward plane.xml --target ref.exr -o g"), 2);
    assert_int_equal(run("backward plane.xml --loss l1 --target ref.exr -o g"), 2);
    assert_non_null(strstr(out_, "l1"));
    assert_int_equal(run("backward plane.xml --adjoint a.exr --loss l2 --target a.exr -o g"), 2);
    assert_non_null(strstr(out_, "not both"));
    assert_int_equal(run("backward plane.xml --adjoint a.exr"), 2);
    assert_non_null(strstr(out_, "-o DIR"));
    /* an adjoint or target of the wrong size names both sizes */
    write_file("small.xml", SCENE_HEAD("<default name=\"res\" value=\"8\"/><default name=\"spp\" value=\"1\"/>")
               "<emitter type=\"constant\"/></scene>\n");
    assert_int_equal(run("render small.xml -o small.exr -q"), 0);
    assert_int_equal(run("backward plane.xml --adjoint small.exr -o g -q"), 1);
    assert_non_null(strstr(out_, "adjoint image 'small.exr' is 8 x 8 but the film is 16 x 12"));
    assert_int_equal(run("backward plane.xml --loss l2 --target small.exr -o g -q"), 1);
    assert_non_null(strstr(out_, "target image 'small.exr' is 8 x 8"));
    assert_int_equal(run("backward plane.xml --adjoint missing.exr -o g -q"), 1);
    assert_non_null(strstr(out_, "missing.exr"));
    assert_int_equal(run("backward plane.xml --adjoint small.exr --param nope -o g -q"), 1);
    assert_non_null(strstr(out_, "no parameter 'nope'"));
    /* a write error (files limited to 0 bytes) leaves no truncated .npy behind: it left one */
    assert_int_equal(run("render plane.xml -o adj.exr -q"), 0);
    char cmd[4096];
    snprintf(cmd, sizeof cmd,
             "cd %s && (ulimit -f 0; trap '' XFSZ; %s backward plane.xml --adjoint adj.exr --param mat.reflectance.value "
             "--spp 1 -o full -q) 2>&1; echo \"rc=$?\"; ls full",
             dir_, PN_CLI);
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    size_t got = fread(out_, 1, sizeof out_ - 1, p);
    out_[got] = 0;
    pclose(p);
    assert_non_null(strstr(out_, "cannot write"));
    const char *listing = strstr(out_, "rc=1\n");
    assert_non_null(listing);
    assert_null(strstr(listing, ".npy")); /* ls full lists nothing */
}

/* --texture-budget MIB bounds the texels a scene may hold (12 bytes each): a 512 x 512 texture (3 MiB) is
 * refused under 2 MiB, naming the file and the line, and loads under 4; the value is checked. */
static void texture_budget_option(void **state)
{
    (void)state;
    char path[512];
    snprintf(path, sizeof path, "%s/big.pfm", dir_);
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    fputs("PF\n512 512\n-1.0\n", f);
    static float row[512 * 3];
    for (int y = 0; y < 512; ++y) assert_int_equal(fwrite(row, sizeof row, 1, f), 1);
    fclose(f);
    write_file("tex.xml", "<scene version=\"3.0.0\">\n<bsdf type=\"diffuse\">\n"
                          "<texture type=\"bitmap\" name=\"reflectance\"><string name=\"filename\" value=\"big.pfm\"/>"
                          "</texture></bsdf></scene>\n");
    assert_int_equal(run("info tex.xml --texture-budget 2"), 1);
    assert_non_null(strstr(out_, "tex.xml:3:"));
    assert_non_null(strstr(out_, "big.pfm"));
    assert_non_null(strstr(out_, "texture budget (2.0 MiB of 2.0 MiB left"));
    assert_int_equal(run("info tex.xml --texture-budget 4"), 0);
    assert_int_equal(run("info tex.xml"), 0);
    assert_int_equal(run("info tex.xml --texture-budget 0"), 2);
    assert_int_equal(run("render tex.xml -o x.exr --texture-budget x"), 2);
    assert_non_null(strstr(out_, "--texture-budget needs a size in MiB"));
}

/* --sensor I renders the scene's sensor I (its own film), info says which; out of range is an error. */
static void sensor_option(void **state)
{
    (void)state;
    write_file("two.xml", "<scene version=\"3.0.0\"><sensor type=\"perspective\"><film type=\"hdrfilm\">"
                          "<integer name=\"width\" value=\"8\"/><integer name=\"height\" value=\"4\"/></film></sensor>"
                          "<sensor type=\"perspective\"><film type=\"hdrfilm\"><integer name=\"width\" value=\"6\"/>"
                          "<integer name=\"height\" value=\"2\"/></film></sensor><emitter type=\"constant\"/></scene>\n");
    assert_int_equal(run("info two.xml --sensor 1"), 0);
    assert_non_null(strstr(out_, "sensor      1 of 2"));
    assert_non_null(strstr(out_, "film        6 x 2"));
    assert_int_equal(run("render two.xml --sensor 1 --spp 1 -q -o s1.pfm"), 0);
    char path[512];
    snprintf(path, sizeof path, "%s/s1.pfm", dir_);
    pn_context *ctx = NULL;
    assert_int_equal(pn_context_create(1, &ctx), PN_OK);
    uint32_t w = 0, h = 0;
    float *img = NULL;
    assert_int_equal(pn_image_read(ctx, path, &w, &h, &img), PN_OK);
    assert_true(w == 6 && h == 2);
    free(img);
    pn_context_destroy(ctx);
    assert_int_equal(run("render two.xml --sensor 2 --spp 1 -q -o s2.pfm"), 1);
    assert_non_null(strstr(out_, "the scene has 2"));
    assert_int_equal(run("render two.xml --sensor x -o s2.pfm"), 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(help_everywhere),
        cmocka_unit_test(render_info_compare),
        cmocka_unit_test(bad_scenes),
        cmocka_unit_test(bad_options),
        cmocka_unit_test(info_lists_parameters),
        cmocka_unit_test(fd_is_exact_for_linear_parameter),
        cmocka_unit_test(fd_argument_errors),
        cmocka_unit_test(forward_backward_argument_errors),
        cmocka_unit_test(texture_budget_option),
        cmocka_unit_test(sensor_option),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
