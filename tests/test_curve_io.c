/* Curve files (io/curve_file.c) through the scene loader: Mitsuba's format
 * (a control point per line, blank lines between curves, CRLF and blank
 * lines of spaces accepted), to_world moving positions and not radii, the
 * parameter `ID.control_points`, and every malformed file refused with its
 * file and line. */
#define _POSIX_C_SOURCE 200809L
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "penumbra/penumbra.h"

#include "context_fixture.h"
#include "temp_dir.h"

static int setup_all(void **state)
{
    if (temp_dir_create("pn_curve_io") != 0) return -1;
    return setup(state);
}

static int teardown_all(void **state)
{
    if (temp_dir_remove() != 0) return -1;
    return teardown(state);
}

/* Writes `text` as dir_/name. */
static void write_file(const char *name, const char *text)
{
    char path[128];
    snprintf(path, sizeof path, "%s/%s", dir_, name);
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

/* Loads a scene with one curve shape of `type` reading `name`, with the
 * given transform; returns the status (the scene in *out when not NULL). */
static pn_status load_curve(const char *type, const char *name, const char *transform, pn_scene **out)
{
    char xml[1024];
    snprintf(xml, sizeof xml,
             "<scene version='3.0.0'><shape type='%s' id='c'><string name='filename' value='%s'/>%s</shape></scene>",
             type, name, transform);
    pn_scene *sc = NULL;
    pn_status st = pn_scene_load_string(ctx_, xml, dir_, NULL, 0, &sc);
    if (out) *out = sc;
    else if (sc) pn_scene_destroy(sc);
    return st;
}

static void two_curves(void **state)
{
    (void)state;
    /* two B-splines (4 and 5 points: 1 and 2 segments), CRLF, a blank line of spaces, leading blanks */
    write_file("two.txt", "0 0 0 0.1\r\n1 0 0 0.2\r\n2 0 0 0.3\r\n3 0 0 0.4\r\n  \t \r\n\n"
                          "  0 1 0 1\n1 1 0 1\n2 1 0 1\n3 1 0 1\n4 1 0 1.5\n\n");
    pn_scene *sc = NULL;
    assert_int_equal(load_curve("bsplinecurve", "two.txt",
                                "<transform name='to_world'><scale value='2'/><translate x='1'/></transform>", &sc),
                     PN_OK);
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "c.control_points", &idx), PN_OK);
    pn_param_info pi;
    pn_scene_param_info(sc, idx, &pi);
    assert_int_equal(pi.size, 4 * 9);
    float v[36];
    assert_int_equal(pn_scene_param_get(sc, idx, v), PN_OK);
    /* to_world scales and moves the positions; the radii stay (Mitsuba's rule) */
    assert_float_equal(v[4 * 1 + 0], 2.0f * 1.0f + 1.0f, 1e-6f);
    assert_float_equal(v[4 * 1 + 3], 0.2f, 1e-7f);
    assert_float_equal(v[4 * 8 + 0], 2.0f * 4.0f + 1.0f, 1e-6f);
    assert_float_equal(v[4 * 8 + 1], 2.0f, 1e-6f);
    assert_float_equal(v[4 * 8 + 3], 1.5f, 1e-7f);
    assert_int_equal(pn_scene_commit(ctx_, sc), PN_OK);
    pn_scene_destroy(sc);
    /* a linear curve needs only 2 points */
    write_file("lin.txt", "0 0 0 0.1\n1 0 0 0.1\n\n5 5 5 0.2\n6 5 5 0.2\n7 5 5 0.2\n");
    assert_int_equal(load_curve("linearcurve", "lin.txt", "", &sc), PN_OK);
    assert_int_equal(pn_scene_commit(ctx_, sc), PN_OK);
    pn_scene_destroy(sc);
}

/* Each bad file: the status and a message that names file and line. */
static void bad_files(void **state)
{
    (void)state;
    static const struct {
        const char *type, *text, *expect;
        pn_status st;
    } cases[] = {
        {"bsplinecurve", "0 0 0 1\n1 0 0 1\n2 0 0\n3 0 0 1\n", "bad.txt:3: expected 4 numbers", PN_ERROR_PARSE},
        {"bsplinecurve", "0 0 0 1\n1 0 0 1 7\n", "bad.txt:2: more than 4 numbers", PN_ERROR_PARSE},
        {"bsplinecurve", "0 0 0 1\n1 x 0 1\n", "bad.txt:2: malformed number", PN_ERROR_PARSE},
        {"bsplinecurve", "0 0 0 1\n1 0 0 nan\n", "bad.txt:2: non-finite", PN_ERROR_PARSE},
        {"bsplinecurve", "0 0 0 1\n1 0 0 -1\n", "bad.txt:2: negative radius", PN_ERROR_PARSE},
        {"bsplinecurve", "0 0 0 1\n1 0 0 1\n2 0 0 1\n3 0 0 1\n\n\n0 0 0 1\n1 0 0 1\n2 0 0 1\n",
         "bad.txt:7: the curve starting here has 3 control points (at least 4)", PN_ERROR_PARSE},
        {"linearcurve", "0 0 0 1\n\n1 0 0 1\n2 0 0 1\n", "bad.txt:1: the curve starting here has 1 control point",
         PN_ERROR_PARSE},
        {"linearcurve", "\n \n\t\n", "no control points", PN_ERROR_PARSE},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        write_file("bad.txt", cases[i].text);
        pn_status st = load_curve(cases[i].type, "bad.txt", "", NULL);
        const char *msg = pn_context_message(ctx_);
        if (st != cases[i].st || !strstr(msg, cases[i].expect)) fprintf(stderr, "case %zu: %s\n", i, msg);
        assert_int_equal(st, cases[i].st);
        assert_non_null(strstr(msg, cases[i].expect));
    }
    /* a line over 1024 characters */
    char *long_line = malloc(3000);
    strcpy(long_line, "0 0 0 1\n0");
    memset(long_line + 9, ' ', 2000);
    strcpy(long_line + 2009, " 0 0 1\n");
    write_file("bad.txt", long_line);
    free(long_line);
    assert_int_equal(load_curve("bsplinecurve", "bad.txt", "", NULL), PN_ERROR_PARSE);
    assert_non_null(strstr(pn_context_message(ctx_), "bad.txt:2: line longer than 1024"));
    /* a missing file */
    assert_int_equal(load_curve("bsplinecurve", "missing.txt", "", NULL), PN_ERROR_IO);
    assert_non_null(strstr(pn_context_message(ctx_), "missing.txt"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(two_curves),
        cmocka_unit_test(bad_files),
    };
    return cmocka_run_group_tests(tests, setup_all, teardown_all);
}
