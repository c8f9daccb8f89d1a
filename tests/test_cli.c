/* The command line as a user meets it: help on every command, bad input
 * (malformed XML, missing files, unknown plugins, NaN vertices, degenerate
 * triangles, absurd resolutions and sample counts, bad options) gives a
 * clear message and a non-zero exit, never a crash; render, info and
 * compare work end to end. Each case runs the binary in its own process. */
#define _POSIX_C_SOURCE 200809L
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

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
    const char *cmds[] = {"render", "info", "compare", "demo"};
    for (int i = 0; i < 4; ++i) {
        assert_int_equal(run("%s --help", cmds[i]), 0);
        assert_non_null(strstr(out_, "usage: penumbra"));
    }
    assert_int_equal(run("--help"), 0);
    assert_non_null(strstr(out_, "commands:"));
    assert_int_equal(run("frobnicate"), 2);
    assert_non_null(strstr(out_, "unknown command"));
    assert_int_equal(run(""), 2);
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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(help_everywhere),
        cmocka_unit_test(render_info_compare),
        cmocka_unit_test(bad_scenes),
        cmocka_unit_test(bad_options),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
