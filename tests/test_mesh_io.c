/* Mesh readers (OBJ, PLY), procedural meshes, mesh_transform and
 * mesh_validate. Small files in tests/data/mesh/ hold the tricky-but-valid
 * inputs; error cases and binary PLYs are written to temporary files here so
 * the expected line numbers sit next to the text. */
#define _POSIX_C_SOURCE 200809L

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <zlib.h>

#include "io/mesh_io.h"
#include "scene/procedural.h"

#define DATA PN_TEST_DATA "/mesh/"
#define PI_D 3.14159265358979323846

/* |a - b| <= tol in double (this cmocka has no assert_double_equal) */
static void near_at(double a, double b, double tol, int line)
{
    if (!(fabs(a - b) <= tol)) fail_msg("line %d: %.17g vs %.17g (tol %g)", line, a, b, tol);
}
#define assert_near(a, b, tol) near_at((double)(a), (double)(b), (double)(tol), __LINE__)

static shape blank(void)
{
    shape s;
    memset(&s, 0, sizeof s);
    s.kind = SHAPE_SPHERE; /* the readers must set SHAPE_MESH */
    return s;
}

static void expect_faces(const shape *s, const uint32_t *want, uint32_t nf)
{
    assert_int_equal(s->face_count, nf);
    for (uint32_t i = 0; i < 3 * nf; ++i) assert_int_equal(s->faces[i], want[i]);
}

/* Writes `len` bytes to a fresh temporary file; path receives its name. */
static void write_temp(const void *data, size_t len, char path[64])
{
    strcpy(path, "/tmp/pn_mesh_test_XXXXXX");
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    assert_int_equal(write(fd, data, len), (ssize_t)len);
    close(fd);
}

/* Reads text as an OBJ (or PLY) from a temporary file; returns the status
 * and leaves the message in err. */
static pn_status read_text(const char *text, bool ply, errbuf *err, shape *s)
{
    char path[64];
    write_temp(text, strlen(text), path);
    pn_status st = ply ? mesh_read_ply(path, s, err) : mesh_read_obj(path, s, err);
    unlink(path);
    return st;
}

/* ---- OBJ: valid files ---------------------------------------------------- */
static void test_obj_quad(void **state)
{
    (void)state;
    shape s = blank();
    errbuf err;
    assert_int_equal(mesh_read_obj(DATA "quad.obj", &s, &err), PN_OK);
    assert_int_equal(s.kind, SHAPE_MESH);
    assert_int_equal(s.vertex_count, 4);
    /* fan triangulation (c0, ci, ci+1) */
    const uint32_t want[] = {0, 1, 2, 0, 2, 3};
    expect_faces(&s, want, 2);
    assert_null(s.normals);
    assert_null(s.texcoords);
    /* vertex 2 = (1, 1, 0), exactly as written */
    assert_true(s.positions[6] == 1.0f && s.positions[7] == 1.0f && s.positions[8] == 0.0f);
    mesh_free_arrays(&s);
    assert_null(s.positions);
}

static void test_obj_pentagon(void **state)
{
    (void)state;
    shape s = blank();
    errbuf err;
    assert_int_equal(mesh_read_obj(DATA "pentagon.obj", &s, &err), PN_OK);
    assert_int_equal(s.vertex_count, 5);
    const uint32_t want[] = {0, 1, 2, 0, 2, 3, 0, 3, 4};
    expect_faces(&s, want, 3);
    /* strtof of the text must give the same float as the compiler's literal */
    assert_true(s.positions[9] == -0.809017f && s.positions[10] == -0.587785f);
    mesh_free_arrays(&s);
}

static void test_obj_negative_indices(void **state)
{
    (void)state;
    shape s = blank();
    errbuf err;
    assert_int_equal(mesh_read_obj(DATA "negative.obj", &s, &err), PN_OK);
    /* -3 -2 -1 refers to the three latest vertices; "1 -2 3" after six
     * vertices is (0, 4, 2) */
    assert_int_equal(s.vertex_count, 6);
    const uint32_t want[] = {0, 1, 2, 3, 4, 5, 0, 4, 2};
    expect_faces(&s, want, 3);
    assert_true(s.positions[3 * 4 + 0] == 1.0f && s.positions[3 * 4 + 2] == 1.0f);
    mesh_free_arrays(&s);
}

static void test_obj_normals_split(void **state)
{
    (void)state;
    shape s = blank();
    errbuf err;
    assert_int_equal(mesh_read_obj(DATA "normals.obj", &s, &err), PN_OK);
    /* v//vn: vertices 2 and 3 appear with two different normals -> split,
     * 6 distinct (v, vn) pairs */
    assert_int_equal(s.vertex_count, 6);
    const uint32_t want[] = {0, 1, 2, 3, 4, 5};
    expect_faces(&s, want, 2);
    assert_non_null(s.normals);
    assert_null(s.texcoords);
    assert_true(s.normals[2] == 1.0f && s.normals[3 * 3 + 2] == -1.0f);
    /* output vertex 3 is position 2 (1, 0, 0) with the second normal */
    assert_true(s.positions[9] == 1.0f && s.positions[10] == 0.0f);
    mesh_free_arrays(&s);
}

static void test_obj_uv_seam(void **state)
{
    (void)state;
    shape s = blank();
    errbuf err;
    assert_int_equal(mesh_read_obj(DATA "seam.obj", &s, &err), PN_OK);
    /* position 2 is used with vt 2 and vt 5 -> duplicated; 3/3 is shared */
    assert_int_equal(s.vertex_count, 5);
    const uint32_t want[] = {0, 1, 2, 3, 4, 2};
    expect_faces(&s, want, 2);
    assert_non_null(s.texcoords);
    assert_null(s.normals);
    assert_memory_equal(s.positions + 3, s.positions + 9, 3 * sizeof(float));
    /* the reader does not flip v (the loader does): vt 0.5 0.25 as written */
    assert_true(s.texcoords[6] == 0.5f && s.texcoords[7] == 0.25f);
    mesh_flip_texcoords(&s);
    assert_true(s.texcoords[6] == 0.5f && s.texcoords[7] == 0.75f);
    mesh_free_arrays(&s);
}

static void test_obj_mixed_lines(void **state)
{
    (void)state;
    shape s = blank();
    errbuf err;
    /* CRLF endings, tabs, trailing blanks, a trailing comment,
     * o/g/s/usemtl/mtllib, a 4-component v, a 3-component vt, no newline at
     * the end */
    pn_status st = mesh_read_obj(DATA "mixed.obj", &s, &err);
    if (st != PN_OK) fprintf(stderr, "%s\n", err.msg);
    assert_int_equal(st, PN_OK);
    assert_int_equal(s.vertex_count, 3);
    const uint32_t want[] = {0, 1, 2, 2, 1, 0};
    expect_faces(&s, want, 2);
    assert_non_null(s.normals);
    assert_non_null(s.texcoords);
    assert_true(s.positions[3] == 2.0f && s.positions[7] == 2.0f && s.positions[0] == 0.0f);
    assert_true(s.texcoords[2] == 1.0f && s.texcoords[3] == 0.0f && s.texcoords[5] == 1.0f);
    mesh_free_arrays(&s);
}

/* ---- OBJ: errors --------------------------------------------------------- */
static void expect_obj_error(const char *text, pn_status want, const char *fragment)
{
    shape s = blank();
    errbuf err;
    err.msg[0] = '\0';
    assert_int_equal(read_text(text, false, &err, &s), want);
    if (!strstr(err.msg, fragment)) fail_msg("message '%s' lacks '%s'", err.msg, fragment);
    /* a failed read leaves the shape untouched */
    assert_null(s.positions);
    assert_null(s.faces);
    assert_int_equal(s.face_count, 0);
}

static void test_obj_errors(void **state)
{
    (void)state;
    const char *tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    char buf[256];
    snprintf(buf, sizeof buf, "%s\nf 1 2 4\n", tri);
    expect_obj_error(buf, PN_ERROR_PARSE, ":5: vertex index 4 out of range");
    snprintf(buf, sizeof buf, "%sf 0 1 2\n", tri);
    expect_obj_error(buf, PN_ERROR_PARSE, ":4: vertex index 0");
    snprintf(buf, sizeof buf, "%sf -4 1 2\n", tri);
    expect_obj_error(buf, PN_ERROR_PARSE, ":4: vertex index -4");
    snprintf(buf, sizeof buf, "%svt 0 0\nf 1/2 2/1 3/1\n", tri);
    expect_obj_error(buf, PN_ERROR_PARSE, ":5: texture coordinate index 2");
    expect_obj_error("v 0 0 0\nv 1 0.5x 0\n", PN_ERROR_PARSE, ":2: malformed number '0.5x'");
    expect_obj_error("v 0 0 0\nv 1 - 0\n", PN_ERROR_PARSE, ":2: malformed number");
    expect_obj_error("# c\nv nan 0 0\n", PN_ERROR_PARSE, ":2: non-finite number");
    expect_obj_error("v 0 0 0\n\nv 1e999 0 0\n", PN_ERROR_PARSE, ":3: non-finite number");
    expect_obj_error("v 0 0 0\nv 1 0\n", PN_ERROR_PARSE, ":2: expected at least 3");
    snprintf(buf, sizeof buf, "%sfoo 1 2 3\n", tri);
    expect_obj_error(buf, PN_ERROR_PARSE, ":4: unknown keyword 'foo'");
    snprintf(buf, sizeof buf, "%sf 1 2\n", tri);
    expect_obj_error(buf, PN_ERROR_PARSE, ":4: face with 2 vertices");
    snprintf(buf, sizeof buf, "%sf 1 2x 3\n", tri);
    expect_obj_error(buf, PN_ERROR_PARSE, ":4: malformed face corner");
    snprintf(buf, sizeof buf, "%svt 0 0\nf 1/1 2/1 3/1\nf 1 2 3\n", tri);
    expect_obj_error(buf, PN_ERROR_PARSE, ":6: faces mix corners with and without texture");
    expect_obj_error(tri, PN_ERROR_PARSE, ": no faces");

    shape s = blank();
    errbuf err;
    assert_int_equal(mesh_read_obj(DATA "does_not_exist.obj", &s, &err), PN_ERROR_IO);
    assert_non_null(strstr(err.msg, "does_not_exist.obj"));
}

/* ---- PLY ------------------------------------------------------------------ */
static void test_ply_ascii_extras(void **state)
{
    (void)state;
    shape s = blank();
    errbuf err;
    pn_status st = mesh_read_ply(DATA "extras.ply", &s, &err);
    if (st != PN_OK) fprintf(stderr, "%s\n", err.msg);
    assert_int_equal(st, PN_OK);
    assert_int_equal(s.kind, SHAPE_MESH);
    assert_int_equal(s.vertex_count, 4);
    /* quad fan (0 1 2)(0 2 3), then the triangle; extra material element,
     * the red and flags properties and the texcoord list are skipped */
    const uint32_t want[] = {0, 1, 2, 0, 2, 3, 3, 2, 1};
    expect_faces(&s, want, 3);
    assert_non_null(s.normals);
    assert_non_null(s.texcoords);
    assert_true(s.positions[3] == 2.0f && s.positions[7] == 2.0f);
    assert_true(s.normals[2] == 1.0f && s.normals[5] == 1.0f);
    /* s/t name the texture coordinates: vertex 1 has (1, 0), vertex 3 (0, 1) */
    assert_true(s.texcoords[2] == 1.0f && s.texcoords[3] == 0.0f && s.texcoords[7] == 1.0f);
    mesh_free_arrays(&s);
}

/* Vertex attributes as Mitsuba groups them: red green blue (uchar, taken
 * as they are) is vertex_color, a run PREFIX_x PREFIX_y PREFIX_z is
 * vertex_PREFIX, a one-field run vertex_PREFIX with one channel, a run of
 * r g b postfixes vertex_PREFIX_color; alpha, two-field runs and names
 * without a postfix are skipped. */
static void test_ply_attributes(void **state)
{
    (void)state;
    static const char text[] =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n"
        "property float dir_x\nproperty float dir_y\nproperty float dir_z\nproperty double w_x\n"
        "property float tint_r\nproperty float tint_g\nproperty float tint_b\n"
        "property float pair_x\nproperty float pair_y\nproperty float plain\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0 255 128 0 7 1 0 0 0.5 0.1 0.2 0.3 9 9 9\n"
        "1 0 0 0 255 64 7 0 1 0 0.25 0.4 0.5 0.6 9 9 9\n"
        "0 1 0 10 20 30 7 0 0 1 0.125 0.7 0.8 0.9 9 9 9\n3 0 1 2\n";
    shape s = blank();
    errbuf err;
    pn_status st = read_text(text, true, &err, &s);
    if (st != PN_OK) fprintf(stderr, "%s\n", err.msg);
    assert_int_equal(st, PN_OK);
    assert_int_equal(s.attribute_count, 4);
    const char *names[4] = {"vertex_color", "vertex_dir", "vertex_w", "vertex_tint_color"};
    const uint32_t channels[4] = {3, 3, 1, 3};
    for (int k = 0; k < 4; ++k) {
        assert_string_equal(s.attributes[k].name, names[k]);
        assert_int_equal(s.attributes[k].channels, channels[k]);
    }
    assert_true(s.attributes[0].integer && !s.attributes[1].integer);
    const float *c = s.attributes[0].data;
    assert_true(c[0] == 255.0f && c[1] == 128.0f && c[2] == 0.0f && c[5] == 64.0f && c[8] == 30.0f);
    assert_true(s.attributes[1].data[4] == 1.0f && s.attributes[1].data[8] == 1.0f);
    assert_true(s.attributes[2].data[0] == 0.5f && s.attributes[2].data[2] == 0.125f);
    assert_true(s.attributes[3].data[3] == 0.4f && s.attributes[3].data[8] == 0.9f);
    mesh_free_arrays(&s);
    assert_null(s.attributes);
}

typedef struct bytes { unsigned char data[4096]; size_t n; bool be; } bytes;

static void put(bytes *b, const void *v, size_t size)
{
    const unsigned char *p = v;
    uint16_t one = 1;
    unsigned char lo;
    memcpy(&lo, &one, 1);
    bool swap = b->be == (lo == 1); /* host order differs from the file's */
    for (size_t i = 0; i < size; ++i) b->data[b->n + i] = p[swap ? size - 1 - i : i];
    b->n += size;
}
static void put_d(bytes *b, double x) { put(b, &x, 8); }
static void put_f(bytes *b, float x) { put(b, &x, 4); }
static void put_i(bytes *b, int32_t x) { put(b, &x, 4); }
static void put_u8(bytes *b, uint8_t x) { put(b, &x, 1); }
static void put_i16(bytes *b, int16_t x) { put(b, &x, 2); }

/* A binary PLY: an extra element with a list before the vertices, double
 * x/y/z with an extra short between them, float u/v, then faces of one quad
 * and one triangle with uchar (LE) or int (BE) counts, int (LE) or uint32
 * (BE) indices, and an extra float per face. */
static void make_binary_ply(bytes *b, bool be)
{
    memset(b, 0, sizeof *b);
    b->be = be;
    const char *hdr_le =
        "ply\nformat binary_little_endian 1.0\ncomment generated by test_mesh_io\n"
        "element junk 2\nproperty list uint8 int16 stuff\nproperty float64 w\n"
        "element vertex 5\nproperty double x\nproperty int16 extra\nproperty double y\nproperty float64 z\n"
        "property float u\nproperty float32 v\n"
        "element face 2\nproperty list uchar int vertex_indices\nproperty float quality\nend_header\n";
    const char *hdr_be =
        "ply\r\nformat binary_big_endian 1.0\r\n"
        "element junk 2\r\nproperty list uint8 int16 stuff\r\nproperty float64 w\r\n"
        "element vertex 5\r\nproperty double x\r\nproperty int16 extra\r\nproperty double y\r\nproperty float64 z\r\n"
        "property float texture_u\r\nproperty float32 texture_v\r\n"
        "element face 2\r\nproperty list int uint32 vertex_index\r\nproperty float quality\r\nend_header\r\n";
    const char *hdr = be ? hdr_be : hdr_le;
    memcpy(b->data, hdr, strlen(hdr));
    b->n = strlen(hdr);
    /* junk: (2 items, w) and (0 items, w) */
    put_u8(b, 2);
    put_i16(b, -7);
    put_i16(b, 9);
    put_d(b, 1.5);
    put_u8(b, 0);
    put_d(b, -2.5);
    for (int i = 0; i < 5; ++i) {
        put_d(b, 0.1 * i);
        put_i16(b, (int16_t)(100 + i));
        put_d(b, -0.2 * i);
        put_d(b, 1e-3 * i);
        put_f(b, 0.25f * (float)i);
        put_f(b, 1.0f - 0.25f * (float)i);
    }
    if (be) put_i(b, 4); else put_u8(b, 4);
    put_i(b, 0); put_i(b, 1); put_i(b, 2); put_i(b, 3);
    put_f(b, 0.5f);
    if (be) put_i(b, 3); else put_u8(b, 3);
    put_i(b, 4); put_i(b, 3); put_i(b, 2);
    put_f(b, 0.75f);
}

static void check_binary_ply(bool be)
{
    bytes b;
    make_binary_ply(&b, be);
    char path[64];
    write_temp(b.data, b.n, path);
    shape s = blank();
    errbuf err;
    pn_status st = mesh_read_ply(path, &s, &err);
    if (st != PN_OK) fprintf(stderr, "%s\n", err.msg);
    assert_int_equal(st, PN_OK);
    assert_int_equal(s.vertex_count, 5);
    const uint32_t want[] = {0, 1, 2, 0, 2, 3, 4, 3, 2};
    expect_faces(&s, want, 3);
    assert_null(s.normals);
    assert_non_null(s.texcoords);
    for (int i = 0; i < 5; ++i) {
        /* doubles narrowed to float exactly once: equal to the cast */
        assert_true(s.positions[3 * i] == (float)(0.1 * i));
        assert_true(s.positions[3 * i + 1] == (float)(-0.2 * i));
        assert_true(s.positions[3 * i + 2] == (float)(1e-3 * i));
        assert_true(s.texcoords[2 * i] == 0.25f * (float)i);
        assert_true(s.texcoords[2 * i + 1] == 1.0f - 0.25f * (float)i);
    }
    mesh_free_arrays(&s);

    /* cut off inside the last face: truncated, and the message names the file */
    write_temp(b.data, b.n - 3, path);
    s = blank();
    assert_int_equal(mesh_read_ply(path, &s, &err), PN_ERROR_PARSE);
    assert_non_null(strstr(err.msg, path));
    assert_non_null(strstr(err.msg, "truncated"));
    assert_null(s.positions);
    unlink(path);
    /* cut off at a header line boundary: no end_header */
    b.data[b.n - 1] = '\0';
    const char *cut = strstr((const char *)b.data, "element face");
    assert_non_null(cut);
    write_temp(b.data, (size_t)(cut - (const char *)b.data), path);
    assert_int_equal(mesh_read_ply(path, &s, &err), PN_ERROR_PARSE);
    assert_non_null(strstr(err.msg, "end_header"));
    unlink(path);
}

static void test_ply_binary_le(void **state)
{
    (void)state;
    check_binary_ply(false);
}

static void test_ply_binary_be(void **state)
{
    (void)state;
    check_binary_ply(true);
}

static void expect_ply_error(const char *text, const char *fragment)
{
    shape s = blank();
    errbuf err;
    err.msg[0] = '\0';
    assert_int_equal(read_text(text, true, &err, &s), PN_ERROR_PARSE);
    if (!strstr(err.msg, fragment)) fail_msg("message '%s' lacks '%s'", err.msg, fragment);
    assert_null(s.positions);
}

static void test_ply_errors(void **state)
{
    (void)state;
    const char *body = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    char buf[512];
    expect_ply_error("plx\nformat ascii 1.0\nend_header\n", ":1: not a PLY file");
    snprintf(buf, sizeof buf, "ply\nformat ascii 1.0\nelement vertex 3\nproperty flot x\n%s", body);
    expect_ply_error(buf, ":4: unknown type 'flot'");
    snprintf(buf, sizeof buf, "ply\nformat text 1.0\n%s", body);
    expect_ply_error(buf, ":2: unknown format");
    expect_ply_error("ply\nformat ascii 1.0\nproperty float x\nend_header\n", ":3: property before any element");
    expect_ply_error("ply\nformat ascii 1.0\nelement vertex 3\nbogus line\nend_header\n", ":4: unknown header keyword");
    const char *hdr = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    snprintf(buf, sizeof buf, "%s0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", hdr);
    expect_ply_error(buf, "index 3 out of range");
    /* line 10 of the file is the body's first line */
    snprintf(buf, sizeof buf, "%s0 0 0\n1 0 0\n0 1 0\n3 0 1.5 2\n", hdr);
    expect_ply_error(buf, ":13: malformed number '1.5'");
    snprintf(buf, sizeof buf, "%s0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", hdr);
    expect_ply_error(buf, "vertex 1 has a non-finite coordinate");
    snprintf(buf, sizeof buf, "%s0 0 0\n1 0 0\n0 1 0\n", hdr);
    expect_ply_error(buf, "truncated in element 'face'");
    /* a count the file cannot possibly hold is refused before allocating */
    expect_ply_error("ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
                     "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                     "end_header\n\x01\x02",
                     "truncated");
    /* ASCII values must fit their declared type, as binary ones do: a uchar list length of 300 was read as 300 */
    snprintf(buf, sizeof buf, "%s0 0 0\n1 0 0\n0 1 0\n300 0 1 2\n", hdr);
    expect_ply_error(buf, ":13: '300' in element 'face' is out of range for its type uchar");
    snprintf(buf, sizeof buf, "%s0 0 0\n1 0 0\n0 1 0\n3 0 1 3000000000\n", hdr);
    expect_ply_error(buf, "'3000000000' in element 'face' is out of range for its type int");
    /* a list longer than the rest of the file is truncation, refused before allocating for it (a 4e9 uint
     * length asked for 16 GB, and the message said "out of memory") */
    const char *uhdr = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                       "property float z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n";
    snprintf(buf, sizeof buf, "%s0 0 0\n1 0 0\n0 1 0\n4000000000 0 1 2\n", uhdr);
    expect_ply_error(buf, "truncated in element 'face'");
    expect_ply_error("ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                     "property float y\nproperty float z\nelement face 1\nproperty list uint int vertex_indices\n"
                     "end_header\n\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01"
                     "\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01\x01"
                     "\xff\xff\xff\xff\x01\x01\x01\x01",
                     "truncated in element 'face'");
}

/* ---- serialized ------------------------------------------------------------ */
/* Appends n little-endian bytes of v to buf at *len. */
static void put_le(unsigned char *buf, size_t *len, uint64_t v, int n)
{
    for (int i = 0; i < n; ++i) buf[(*len)++] = (unsigned char)(v >> (8 * i));
}

static void put_real(unsigned char *buf, size_t *len, double v, bool dbl)
{
    uint64_t u;
    if (dbl) {
        memcpy(&u, &v, 8);
        put_le(buf, len, u, 8);
    } else {
        float f = (float)v;
        uint32_t w;
        memcpy(&w, &f, 4);
        put_le(buf, len, w, 4);
    }
}

/* One serialized shape (header and zlib stream) at out + *len: a triangle
 * whose vertex i is (i + k, 2i, 3i) with normal +z and uv (0.25 i, 0.5), the
 * normals, uv and colours as flags say. */
static void put_serialized_shape(unsigned char *out, size_t *len, uint16_t version, uint32_t flags, int k)
{
    unsigned char raw[1024];
    size_t n = 0;
    bool dbl = (flags & 0x2000u) != 0;
    put_le(raw, &n, flags, 4);
    if (version == 4) {
        memcpy(raw + n, "tri", 4);
        n += 4;
    }
    put_le(raw, &n, 3, 8);
    put_le(raw, &n, 1, 8);
    for (int i = 0; i < 3; ++i) {
        put_real(raw, &n, i + k, dbl);
        put_real(raw, &n, 2 * i, dbl);
        put_real(raw, &n, 3 * i, dbl);
    }
    if (flags & 1u)
        for (int i = 0; i < 3; ++i) put_real(raw, &n, 0, dbl), put_real(raw, &n, 0, dbl), put_real(raw, &n, 1, dbl);
    if (flags & 2u)
        for (int i = 0; i < 3; ++i) put_real(raw, &n, 0.25 * i, dbl), put_real(raw, &n, 0.5, dbl);
    if (flags & 8u)
        for (int i = 0; i < 9; ++i) put_real(raw, &n, 0.5, dbl);
    for (uint32_t i = 0; i < 3; ++i) put_le(raw, &n, i, 4);
    put_le(out, len, 0x041C, 2);
    put_le(out, len, version, 2);
    uLongf clen = 2048;
    assert_int_equal(compress2(out + *len, &clen, raw, n, 6), Z_OK);
    *len += clen;
}

/* Mitsuba's serialized meshes, versions 3 and 4: single and double precision, normals, uv and colours, several
 * shapes reached through the end-of-file table; and broken files refused with a message, none allocating for
 * counts the file cannot hold. */
static void test_serialized(void **state)
{
    (void)state;
    static unsigned char buf[16384];
    char path[64];
    errbuf err;
    const uint32_t flag_sets[4] = {0x1000u, 0x1003u, 0x200Bu, 0x1012u};
    for (uint16_t version = 3; version <= 4; ++version)
        for (int f = 0; f < 4; ++f) {
            size_t len = 0, offs[3];
            for (int k = 0; k < 3; ++k) {
                offs[k] = len;
                put_serialized_shape(buf, &len, version, flag_sets[f], 10 * k);
            }
            for (int k = 0; k < 3; ++k) put_le(buf, &len, offs[k], version == 4 ? 8 : 4);
            put_le(buf, &len, 3, 4);
            write_temp(buf, len, path);
            for (uint32_t k = 0; k < 3; ++k) {
                shape s = blank();
                bool fn = false;
                pn_status st = mesh_read_serialized(path, k, &s, &fn, &err);
                if (st != PN_OK) fail_msg("version %u flags %x shape %u: %s", version, flag_sets[f], k, err.msg);
                assert_int_equal(s.vertex_count, 3);
                assert_int_equal(s.face_count, 1);
                expect_faces(&s, (const uint32_t[]){0, 1, 2}, 1);
                assert_true(s.positions[3] == 1.0f + 10.0f * (float)k && s.positions[7] == 4.0f &&
                            s.positions[8] == 6.0f);
                assert_int_equal(s.normals != NULL, (flag_sets[f] & 1u) != 0);
                if (s.normals) assert_true(s.normals[2] == 1.0f && s.normals[0] == 0.0f);
                assert_int_equal(s.texcoords != NULL, (flag_sets[f] & 2u) != 0);
                if (s.texcoords) assert_true(s.texcoords[2] == 0.25f && s.texcoords[3] == 0.5f); /* as stored */
                assert_int_equal(fn, (flag_sets[f] & 0x10u) != 0);
                mesh_free_arrays(&s);
            }
            shape s = blank();
            assert_int_equal(mesh_read_serialized(path, 3, &s, NULL, &err), PN_ERROR_PARSE);
            assert_non_null(strstr(err.msg, "out of range (the file holds 3 shapes)"));
            /* cut inside the last shape's stream */
            write_temp(buf, offs[2] + 20, path);
            assert_int_equal(mesh_read_serialized(path, 0, &s, NULL, &err), PN_OK);
            mesh_free_arrays(&s);
            s = blank();
            unlink(path);
            char cut[64];
            write_temp(buf, offs[0] + 30, cut);
            assert_int_equal(mesh_read_serialized(cut, 0, &s, NULL, &err), PN_ERROR_PARSE);
            assert_non_null(strstr(err.msg, "truncated or corrupt"));
            assert_null(s.positions);
            unlink(cut);
        }
    /* bad magic, an unsupported version, a count no compressed stream of this size could hold */
    shape s = blank();
    size_t len = 0;
    put_le(buf, &len, 0x1234, 2);
    put_le(buf, &len, 4, 2);
    write_temp(buf, len, path);
    assert_int_equal(mesh_read_serialized(path, 0, &s, NULL, &err), PN_ERROR_PARSE);
    assert_non_null(strstr(err.msg, "not a serialized mesh"));
    unlink(path);
    len = 0;
    put_le(buf, &len, 0x041C, 2);
    put_le(buf, &len, 5, 2);
    write_temp(buf, len, path);
    assert_int_equal(mesh_read_serialized(path, 0, &s, NULL, &err), PN_ERROR_UNSUPPORTED);
    assert_non_null(strstr(err.msg, "version 5"));
    unlink(path);
    unsigned char raw[32];
    size_t n = 0;
    put_le(raw, &n, 0x1000u, 4);
    put_le(raw, &n, 1000000000u, 8); /* 10^9 vertices in a few bytes: 12 GB asked for before the check */
    put_le(raw, &n, 1, 8);
    len = 0;
    put_le(buf, &len, 0x041C, 2);
    put_le(buf, &len, 3, 2);
    uLongf clen = 256;
    assert_int_equal(compress2(buf + len, &clen, raw, n, 6), Z_OK);
    len += clen;
    write_temp(buf, len, path);
    assert_int_equal(mesh_read_serialized(path, 0, &s, NULL, &err), PN_ERROR_PARSE);
    assert_non_null(strstr(err.msg, "cannot fit"));
    unlink(path);
}

/* ---- procedural meshes ---------------------------------------------------- */
static double tri_area(const shape *s, uint32_t f, double n[3])
{
    const float *a = s->positions + 3 * s->faces[3 * f];
    const float *b = s->positions + 3 * s->faces[3 * f + 1];
    const float *c = s->positions + 3 * s->faces[3 * f + 2];
    double e1[3], e2[3];
    for (int k = 0; k < 3; ++k) {
        e1[k] = (double)b[k] - (double)a[k];
        e2[k] = (double)c[k] - (double)a[k];
    }
    n[0] = e1[1] * e2[2] - e1[2] * e2[1];
    n[1] = e1[2] * e2[0] - e1[0] * e2[2];
    n[2] = e1[0] * e2[1] - e1[1] * e2[0];
    double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int k = 0; k < 3; ++k) n[k] /= l;
    return 0.5 * l;
}

/* Total area; checks that every vertex normal is unit (1e-6: float
 * rounding of a normalised vector) and that each face's geometric normal
 * agrees with its vertices' normals (dot > min_dot). */
static double mesh_area_checked(const shape *s, double min_dot)
{
    double area = 0.0;
    for (uint32_t i = 0; i < s->vertex_count; ++i) {
        const float *n = s->normals + 3 * i;
        double l = sqrt((double)n[0] * (double)n[0] + (double)n[1] * (double)n[1] + (double)n[2] * (double)n[2]);
        assert_true(fabs(l - 1.0) < 1e-6);
    }
    for (uint32_t f = 0; f < s->face_count; ++f) {
        double n[3];
        area += tri_area(s, f, n);
        for (int k = 0; k < 3; ++k) {
            const float *vn = s->normals + 3 * s->faces[3 * f + k];
            double d = n[0] * (double)vn[0] + n[1] * (double)vn[1] + n[2] * (double)vn[2];
            if (!(d > min_dot)) fail_msg("face %u corner %d: n_geo . n_vertex = %g", f, k, d);
        }
    }
    return area;
}

static void test_rectangle(void **state)
{
    (void)state;
    shape s = blank();
    errbuf err;
    assert_int_equal(mesh_make_rectangle(&s, &err), PN_OK);
    assert_int_equal(s.kind, SHAPE_MESH);
    assert_int_equal(s.vertex_count, 4);
    assert_int_equal(s.face_count, 2);
    /* flat: geometric and vertex normals coincide (1 - 1e-9) */
    assert_near(mesh_area_checked(&s, 1.0 - 1e-9), 4.0, 1e-12);
    for (uint32_t i = 0; i < 4; ++i) {
        /* Mitsuba's uv = ((x + 1) / 2, (y + 1) / 2), normal +z */
        assert_true(s.texcoords[2 * i] == 0.5f * (s.positions[3 * i] + 1.0f));
        assert_true(s.texcoords[2 * i + 1] == 0.5f * (s.positions[3 * i + 1] + 1.0f));
        assert_true(s.normals[3 * i + 2] == 1.0f && s.positions[3 * i + 2] == 0.0f);
    }
    mesh_free_arrays(&s);
}

static void test_cube(void **state)
{
    (void)state;
    shape s = blank();
    errbuf err;
    assert_int_equal(mesh_make_cube(&s, &err), PN_OK);
    assert_int_equal(s.vertex_count, 24);
    assert_int_equal(s.face_count, 12);
    assert_near(mesh_area_checked(&s, 1.0 - 1e-9), 24.0, 1e-12);
    for (uint32_t f = 0; f < 12; ++f) {
        double n[3], c[3] = {0, 0, 0};
        tri_area(&s, f, n);
        for (int k = 0; k < 3; ++k)
            for (int j = 0; j < 3; ++j) c[j] += (double)s.positions[3 * s.faces[3 * f + k] + j] / 3.0;
        /* outward: the centroid lies on the normal's side, at distance 1 from the plane through 0 */
        assert_near(c[0] * n[0] + c[1] * n[1] + c[2] * n[2], 1.0, 1e-12);
    }
    /* each face's four uvs are the corners of [0,1]^2 */
    for (uint32_t f = 0; f < 6; ++f) {
        double su = 0, sv = 0;
        for (int k = 0; k < 4; ++k) {
            su += (double)s.texcoords[2 * (4 * f + k)];
            sv += (double)s.texcoords[2 * (4 * f + k) + 1];
        }
        assert_true(su == 2.0 && sv == 2.0);
    }
    mesh_free_arrays(&s);
}

static void test_disk(void **state)
{
    (void)state;
    shape s = blank();
    errbuf err;
    assert_int_equal(mesh_make_disk(&s, 2, &err), PN_ERROR_INVALID_ARGUMENT);
    const uint32_t n = 1024;
    assert_int_equal(mesh_make_disk(&s, n, &err), PN_OK);
    assert_int_equal(s.face_count, n);
    /* inscribed n-gon: (n/2) sin(2pi/n), within float rounding (1e-6 rel);
     * that is pi (1 - (2pi/n)^2 / 6), 6.3e-6 below pi */
    double area = mesh_area_checked(&s, 1.0 - 1e-9);
    double ngon = 0.5 * n * sin(2.0 * PI_D / n);
    assert_near(area, ngon, 1e-6 * ngon);
    assert_near(area, PI_D, 1e-5 * PI_D);
    /* uv = (r, phi / 2pi): u = 1 on the rim, 0 at the centre; v from the angle */
    for (uint32_t f = 0; f < n; ++f) {
        const uint32_t *t = s.faces + 3 * f;
        assert_true(s.texcoords[2 * t[0]] == 0.0f && s.texcoords[2 * t[1]] == 1.0f);
        float x = s.positions[3 * t[1]], y = s.positions[3 * t[1] + 1];
        double phi = atan2((double)y, (double)x);
        if (phi < 0) phi += 2.0 * PI_D;
        /* 1e-6: float positions' angle error */
        assert_near(s.texcoords[2 * t[1] + 1], phi / (2.0 * PI_D), 1e-6);
    }
    mesh_free_arrays(&s);
}

static void test_cylinder(void **state)
{
    (void)state;
    shape s = blank();
    errbuf err;
    assert_int_equal(mesh_make_cylinder(&s, 2, &err), PN_ERROR_INVALID_ARGUMENT);
    const uint32_t n = 512;
    assert_int_equal(mesh_make_cylinder(&s, n, &err), PN_OK);
    assert_int_equal(s.face_count, 2 * n);
    /* outward (each face's normal within half a step, pi/512, of its corners' radial normals): the inscribed
     * n-gon prism's side area, n chords 2 sin(pi/n) for unit height (Mitsuba's analytic one is 2pi) */
    double area = mesh_area_checked(&s, cos(PI_D / n) - 1e-6);
    double prism = 2.0 * n * sin(PI_D / n);
    assert_near(area, prism, 1e-6 * prism);
    for (uint32_t i = 0; i < s.vertex_count; ++i) {
        const float *p = s.positions + 3 * i, *t = s.texcoords + 2 * i;
        /* on the unit cylinder, z in {0, 1} = v, u = phi / 2pi (1 on the seam's closing column) */
        assert_near(sqrt((double)p[0] * (double)p[0] + (double)p[1] * (double)p[1]), 1.0, 1e-6);
        assert_true((p[2] == 0.0f || p[2] == 1.0f) && t[1] == p[2]);
        assert_true(s.normals[3 * i] == p[0] && s.normals[3 * i + 1] == p[1] && s.normals[3 * i + 2] == 0.0f);
        double phi = atan2((double)p[1], (double)p[0]);
        if (phi < 0) phi += 2.0 * PI_D;
        if (t[0] == 1.0f) assert_true(p[1] == 0.0f && p[0] == 1.0f);
        else assert_near(t[0], phi / (2.0 * PI_D), 1e-6);
    }
    mesh_free_arrays(&s);
}

static void test_torus_knot(void **state)
{
    (void)state;
    shape s = blank();
    errbuf err;
    const float R = 1.0f, r = 0.1f;
    const uint32_t seg = 512, sides = 48;
    assert_int_equal(mesh_make_torus_knot(&s, 2, 3, R, r, seg, sides, &err), PN_OK);
    assert_int_equal(s.face_count, 2 * seg * sides);
    /* smooth normals differ from face normals by at most half a step
     * around (pi/48) and along: require cos > 0.9, and outward */
    double area = mesh_area_checked(&s, 0.9);
    /* a tube of radius r around a closed curve of length L has area
     * 2 pi r L (r below the curvature radius); L by a fine midpoint sum.
     * Tolerance 1%: the inscribed 48-gon loses (2pi/48)^2/6 = 0.3%. */
    double L = 0.0;
    const int N = 200000;
    for (int i = 0; i < N; ++i) {
        double t = 2.0 * PI_D * (i + 0.5) / N, q = 3.0, p = 2.0;
        double rr = 1.0 + 0.5 * cos(q * t), dr = -0.5 * q * sin(q * t);
        double dx = dr * cos(p * t) - rr * p * sin(p * t), dy = dr * sin(p * t) + rr * p * cos(p * t);
        double dz = 0.5 * q * cos(q * t);
        L += sqrt(dx * dx + dy * dy + dz * dz) * 2.0 * PI_D / N;
    }
    assert_near(area, 2.0 * PI_D * (double)r * L, 0.01 * 2.0 * PI_D * (double)r * L);
    mesh_free_arrays(&s);
}

/* ---- transform, validate -------------------------------------------------- */
static void test_transform(void **state)
{
    (void)state;
    shape s = blank();
    errbuf err;
    assert_int_equal(mesh_make_cube(&s, &err), PN_OK);
    mat4 m = mat4_identity();
    m.m[0][0] = 2.0f;
    m.m[1][1] = 3.0f;
    m.m[2][2] = 4.0f;
    m.m[0][3] = 1.0f;
    m.m[1][3] = 2.0f;
    m.m[2][3] = 3.0f;
    mesh_transform(&s, m);
    /* box [-1,3] x [-1,5] x [-1,7]: area 2 (4*6 + 6*8 + 4*8) = 208, exact in float */
    assert_near(mesh_area_checked(&s, 1.0 - 1e-9), 208.0, 1e-9);
    /* vertex 0 was (1, -1, -1) -> (3, -1, -1) */
    assert_true(s.positions[0] == 3.0f && s.positions[1] == -1.0f && s.positions[2] == -1.0f);
    mesh_free_arrays(&s);

    /* A slanted normal under a non-uniform scale: n = (1, 1, 0)/sqrt2 with
     * scale (2, 1, 1) becomes inverse-transpose (1/2, 1, 0), i.e. (1, 2, 0)/sqrt5. */
    float pos[9] = {1, 0, 0, 0, 1, 0, 1, 0, 1};
    float nrm[9];
    for (int i = 0; i < 3; ++i) {
        nrm[3 * i] = nrm[3 * i + 1] = 0.70710678f;
        nrm[3 * i + 2] = 0.0f;
    }
    s = blank();
    s.vertex_count = 3;
    s.positions = pos;
    s.normals = nrm;
    mat4 sc = mat4_identity();
    sc.m[0][0] = 2.0f;
    mesh_transform(&s, sc);
    /* 1e-6: float rounding */
    assert_float_equal(nrm[0], 1.0f / sqrtf(5.0f), 1e-6f);
    assert_float_equal(nrm[1], 2.0f / sqrtf(5.0f), 1e-6f);
    assert_float_equal(nrm[2], 0.0f, 1e-6f);
    /* the geometric normal of (2,0,0) (0,1,0) (2,0,1) is also along (1, 2, 0) */
    assert_true(pos[0] == 2.0f && pos[6] == 2.0f);
}

static void test_validate(void **state)
{
    (void)state;
    errbuf err;
    float pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0, 0, 1, 1, 0};
    /* good, repeated index, collinear (0, 1, 3 on the x axis), good */
    uint32_t faces[] = {0, 1, 2, 1, 1, 2, 0, 1, 3, 1, 4, 2};
    shape s = blank();
    s.vertex_count = 5;
    s.face_count = 4;
    s.positions = pos;
    s.faces = faces;
    uint32_t removed = 99;
    assert_int_equal(mesh_validate(&s, "t.obj", &removed, &err), PN_OK);
    assert_int_equal(removed, 2);
    const uint32_t want[] = {0, 1, 2, 1, 4, 2};
    expect_faces(&s, want, 2);

    /* all degenerate */
    uint32_t bad[] = {0, 1, 3, 2, 2, 2};
    s.faces = bad;
    s.face_count = 2;
    assert_int_equal(mesh_validate(&s, "t.obj", &removed, &err), PN_ERROR_SCENE);
    assert_int_equal(removed, 2);
    assert_non_null(strstr(err.msg, "t.obj"));

    /* index out of range */
    uint32_t oob[] = {0, 1, 5};
    s.faces = oob;
    s.face_count = 1;
    assert_int_equal(mesh_validate(&s, "t.obj", &removed, &err), PN_ERROR_SCENE);
    assert_non_null(strstr(err.msg, "index 5"));

    /* NaN position at vertex 2, named */
    s.faces = faces;
    s.face_count = 2;
    pos[7] = NAN;
    assert_int_equal(mesh_validate(&s, "t.obj", &removed, &err), PN_ERROR_SCENE);
    assert_non_null(strstr(err.msg, "t.obj: vertex 2"));
    pos[7] = 1.0f;

    /* infinite normal */
    float nrm[15] = {0};
    nrm[14] = INFINITY;
    s.normals = nrm;
    assert_int_equal(mesh_validate(&s, "t.obj", &removed, &err), PN_ERROR_SCENE);
    assert_non_null(strstr(err.msg, "vertex 4 has a non-finite normal"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_obj_quad),         cmocka_unit_test(test_obj_pentagon),
        cmocka_unit_test(test_obj_negative_indices), cmocka_unit_test(test_obj_normals_split),
        cmocka_unit_test(test_obj_uv_seam),      cmocka_unit_test(test_obj_mixed_lines),
        cmocka_unit_test(test_obj_errors),       cmocka_unit_test(test_ply_ascii_extras),
        cmocka_unit_test(test_ply_binary_le),    cmocka_unit_test(test_ply_binary_be),
        cmocka_unit_test(test_ply_errors),       cmocka_unit_test(test_ply_attributes),       cmocka_unit_test(test_serialized),       cmocka_unit_test(test_rectangle),
        cmocka_unit_test(test_cube),             cmocka_unit_test(test_disk), cmocka_unit_test(test_cylinder),
        cmocka_unit_test(test_torus_knot),       cmocka_unit_test(test_transform),
        cmocka_unit_test(test_validate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
