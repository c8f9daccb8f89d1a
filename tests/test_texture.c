/* Bitmap texture lookups against hand-computed values: nearest and bilinear
 * on 2x2 and 3x2 textures at texel centres, edges and between texels, the
 * three wrap modes outside [0, 1], the uv scale/offset, non-finite uv, and
 * texture_load's expansion of gray images. */
#define _POSIX_C_SOURCE 200809L

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "core/image.h"
#include "textures/texture.h"

/* Texel values: R as given, G = R + 10, B = R + 20, so a swapped channel or
 * a wrong texel shows as a wrong number. */
static float data2x2[12], data3x2[18];

static texture make_tex(float *data, const float *r, uint32_t w, uint32_t h, tex_filter filter,
                        tex_wrap wrap)
{
    for (uint32_t i = 0; i < w * h; i++) {
        data[3 * i] = r[i];
        data[3 * i + 1] = r[i] + 10.0f;
        data[3 * i + 2] = r[i] + 20.0f;
    }
    texture t;
    memset(&t, 0, sizeof t);
    t.width = w;
    t.height = h;
    t.data = data;
    t.filter = filter;
    t.wrap = wrap;
    t.uv_scale[0] = t.uv_scale[1] = 1.0f;
    return t;
}

/* Row 0 (top): 0 1 / row 1: 2 3. */
static texture tex2(tex_filter f, tex_wrap w)
{
    static const float r[4] = {0, 1, 2, 3};
    return make_tex(data2x2, r, 2, 2, f, w);
}

/* Row 0 (top): 0 1 4 / row 1: 9 16 25 (squares, so mixing rows or columns up
 * cannot give the right number by accident). */
static texture tex3(tex_filter f, tex_wrap w)
{
    static const float r[6] = {0, 1, 4, 9, 16, 25};
    return make_tex(data3x2, r, 3, 2, f, w);
}

/* 1e-5: the expected values are exact in real arithmetic; float rounding of
 * uv * size - 0.5 and the blend weights is below 1e-6 relative. */
#define TOL 1e-5f

static void check(const texture *t, float u, float v, float want)
{
    vec3 c = texture_eval(t, v2(u, v));
    if (fabsf(c.x - want) > TOL || fabsf(c.y - (want + 10.0f)) > TOL ||
        fabsf(c.z - (want + 20.0f)) > TOL)
        fail_msg("uv (%g, %g): got (%g, %g, %g), want R = %g", (double)u, (double)v, (double)c.x,
                 (double)c.y, (double)c.z, (double)want);
}

static void test_bilinear_2x2(void **state)
{
    (void)state;
    texture t = tex2(TEX_FILTER_BILINEAR, TEX_WRAP_CLAMP);
    check(&t, 0.25f, 0.25f, 0.0f); /* texel centres (i + 0.5) / 2 give the texel itself */
    check(&t, 0.75f, 0.25f, 1.0f);
    check(&t, 0.25f, 0.75f, 2.0f); /* v grows downward: row 1 */
    check(&t, 0.75f, 0.75f, 3.0f);
    check(&t, 0.5f, 0.5f, 1.5f);   /* the middle: mean of all four */
    check(&t, 0.5f, 0.25f, 0.5f);  /* between the two top texels */
    check(&t, 0.375f, 0.25f, 0.25f); /* a quarter of the way: x = 0.25 */
    check(&t, 0.0f, 0.25f, 0.0f);  /* edges: clamp holds the edge texel */
    check(&t, 1.0f, 0.25f, 1.0f);
    check(&t, 1.0f, 1.0f, 3.0f);

    t = tex2(TEX_FILTER_BILINEAR, TEX_WRAP_REPEAT);
    check(&t, 0.0f, 0.25f, 0.5f);  /* x = -0.5: half texel 1 (wrapped), half texel 0 */
    check(&t, 0.0f, 0.0f, 1.5f);   /* the corner blends all four */
    check(&t, 1.25f, 0.25f, 0.0f); /* period 1 */
    check(&t, -0.75f, 0.25f, 0.0f);
    check(&t, 2.75f, 1.75f, 3.0f);

    t = tex2(TEX_FILTER_BILINEAR, TEX_WRAP_MIRROR);
    check(&t, 0.0f, 0.25f, 0.0f);  /* x = -0.5 mirrors onto texel 0 */
    check(&t, 1.25f, 0.25f, 1.0f); /* mirror image of u = 0.75 */
    check(&t, -0.25f, 0.25f, 0.0f); /* mirror image of u = 0.25 */
    check(&t, 1.75f, 0.25f, 0.0f); /* 2 - 1.75 = 0.25 */
    check(&t, 2.25f, 0.75f, 2.0f); /* period 2 */

    t = tex2(TEX_FILTER_BILINEAR, TEX_WRAP_CLAMP);
    check(&t, 5.0f, -3.0f, 1.0f);  /* top-right corner */
    check(&t, -2.0f, 7.0f, 2.0f);  /* bottom-left corner */
}

static void test_nearest_2x2(void **state)
{
    (void)state;
    texture t = tex2(TEX_FILTER_NEAREST, TEX_WRAP_REPEAT);
    check(&t, 0.25f, 0.25f, 0.0f);
    check(&t, 0.49f, 0.51f, 2.0f); /* floor(0.98) = 0, floor(1.02) = 1 */
    check(&t, 0.5f, 0.0f, 1.0f);   /* the boundary belongs to the right texel */
    check(&t, 0.99f, 0.99f, 3.0f);
    check(&t, 1.0f, 0.25f, 0.0f);  /* u = 1 wraps to texel 0 */
    check(&t, -0.25f, 0.25f, 1.0f);
    t.wrap = TEX_WRAP_CLAMP;
    check(&t, 1.0f, 1.0f, 3.0f);
    check(&t, -0.25f, 0.25f, 0.0f);
}

static void test_bilinear_3x2(void **state)
{
    (void)state;
    texture t = tex3(TEX_FILTER_BILINEAR, TEX_WRAP_CLAMP);
    const float c[3] = {1.0f / 6.0f, 0.5f, 5.0f / 6.0f}, r[2] = {0.25f, 0.75f};
    const float want[6] = {0, 1, 4, 9, 16, 25};
    for (int j = 0; j < 2; j++)
        for (int i = 0; i < 3; i++)
            check(&t, c[i], r[j], want[3 * j + i]); /* texel centres */
    check(&t, 1.0f / 3.0f, 0.25f, 0.5f);   /* x = 0.5: halfway 0 -> 1 */
    check(&t, 0.5f, 0.5f, 8.5f);           /* (1 + 16) / 2 */
    check(&t, 2.0f / 3.0f, 0.5f, 11.5f);   /* ((1 + 4) / 2 + (16 + 25) / 2) / 2 */
    /* (0.4, 0.6): x = 0.7, y = 0.7: top 0.3*0 + 0.7*1 = 0.7, bottom
     * 0.3*9 + 0.7*16 = 13.9, result 0.3*0.7 + 0.7*13.9 = 9.94. */
    check(&t, 0.4f, 0.6f, 9.94f);
    check(&t, 1.0f, 1.0f, 25.0f);

    t.wrap = TEX_WRAP_REPEAT;
    check(&t, 0.0f, 0.25f, 2.0f);  /* texels 2 (wrapped) and 0, half each: (4 + 0) / 2 */
    check(&t, 1.4f, -0.4f, 9.94f); /* (0.4, 0.6) shifted by whole periods */
    t.wrap = TEX_WRAP_MIRROR;
    check(&t, 0.0f, 0.25f, 0.0f);
    check(&t, 1.6f, 0.6f, 9.94f);  /* 2 - 1.6 = 0.4 */
    check(&t, 1.0f, 0.25f, 4.0f);  /* x = 2.5: texel 2 and its mirror image */
}

static void test_nearest_3x2(void **state)
{
    (void)state;
    texture t = tex3(TEX_FILTER_NEAREST, TEX_WRAP_REPEAT);
    check(&t, 0.1f, 0.1f, 0.0f);
    check(&t, 0.5f, 0.9f, 16.0f);
    check(&t, 0.99f, 0.3f, 4.0f);
    check(&t, 0.33f, 0.3f, 0.0f);  /* floor(0.99) */
    check(&t, 0.34f, 0.3f, 1.0f);  /* floor(1.02) */
    check(&t, 1.1f, 0.1f, 0.0f);   /* floor(3.3) = 3 -> 0 */
    check(&t, -0.1f, 0.1f, 4.0f);  /* -1 -> 2 */
    t.wrap = TEX_WRAP_MIRROR;
    check(&t, -0.1f, 0.1f, 0.0f);  /* -1 mirrors to 0 */
    check(&t, 1.1f, 0.1f, 4.0f);   /* 3 mirrors to 2 */
    check(&t, 1.1f, 1.2f, 25.0f);  /* rows too: floor(2.4) = 2 mirrors to 1 */
    t.wrap = TEX_WRAP_CLAMP;
    check(&t, 1.5f, -1.0f, 4.0f);
    check(&t, -7.0f, 3.0f, 9.0f);
}

static void test_uv_transform(void **state)
{
    (void)state;
    texture t = tex3(TEX_FILTER_BILINEAR, TEX_WRAP_REPEAT);
    /* uv' = uv * scale + offset, before anything else. */
    t.uv_scale[0] = 2.0f;
    t.uv_scale[1] = 1.0f;
    t.uv_offset[0] = 0.1f;
    t.uv_offset[1] = -0.25f;
    check(&t, 0.15f, 0.5f, 0.7f);  /* -> (0.4, 0.25): x = 0.7, row 0 only */
    t.uv_scale[0] = 0.5f;
    t.uv_scale[1] = 2.0f;
    t.uv_offset[0] = t.uv_offset[1] = 0.0f;
    check(&t, 0.8f, 0.3f, 9.94f);  /* -> (0.4, 0.6) */
    t.filter = TEX_FILTER_NEAREST;
    check(&t, 0.7f, 0.2f, 1.0f);   /* -> (0.35, 0.4): texel (1, 0) */
}

/* Non-finite uv is looked up as 0; huge uv stays finite and deterministic;
 * nothing returns NaN. */
static void test_non_finite(void **state)
{
    (void)state;
    const float odd[] = {(float)NAN, (float)INFINITY, -(float)INFINITY, 1e30f, -1e30f, FLT_MAX,
                         -FLT_MAX, 1e-40f, -0.0f, 0.9999999f, 16777216.5f};
    const tex_wrap wraps[3] = {TEX_WRAP_REPEAT, TEX_WRAP_MIRROR, TEX_WRAP_CLAMP};
    const tex_filter filters[2] = {TEX_FILTER_BILINEAR, TEX_FILTER_NEAREST};
    for (int f = 0; f < 2; f++)
        for (int w = 0; w < 3; w++) {
            texture t = tex3(filters[f], wraps[w]);
            vec3 zero = texture_eval(&t, v2(0.0f, 0.0f));
            for (int k = 0; k < 3; k++) {
                /* NaN and infinities behave exactly like 0. */
                vec3 a = texture_eval(&t, v2(odd[k], odd[k]));
                assert_memory_equal(&a, &zero, sizeof a);
            }
            for (size_t i = 0; i < sizeof odd / sizeof odd[0]; i++)
                for (size_t j = 0; j < sizeof odd / sizeof odd[0]; j++) {
                    vec3 a = texture_eval(&t, v2(odd[i], odd[j]));
                    vec3 b = texture_eval(&t, v2(odd[i], odd[j]));
                    assert_true(isfinite(a.x) && isfinite(a.y) && isfinite(a.z));
                    assert_memory_equal(&a, &b, sizeof a);
                    /* Any lookup is a convex blend of texels: R within [0, 25]. */
                    assert_true(a.x >= 0.0f && a.x <= 25.0f);
                }
            /* A scale that overflows to infinity also falls back to 0. */
            t.uv_scale[0] = t.uv_scale[1] = FLT_MAX;
            vec3 c = texture_eval(&t, v2(10.0f, 10.0f));
            assert_memory_equal(&c, &zero, sizeof c);
        }
}

static void test_texture_load(void **state)
{
    (void)state;
    char dir[] = "/tmp/pn_test_texture_XXXXXX";
    assert_non_null(mkdtemp(dir));
    char path[256];
    snprintf(path, sizeof path, "%s/gray.pfm", dir);
    float px[6] = {0.5f, -1.0f, 2.0f, 3.0f, 4.0f, 5.0f};
    image img = {3, 2, 1, px};
    errbuf err;
    assert_int_equal(image_write(path, &img, &err), PN_OK);
    texture t;
    memset(&t, 0, sizeof t);
    t.filter = TEX_FILTER_NEAREST;
    assert_int_equal(texture_load(&t, path, true, NULL, &err), PN_OK);
    assert_int_equal(t.width, 3);
    assert_int_equal(t.height, 2);
    assert_true(t.raw);
    assert_int_equal(t.filter, TEX_FILTER_NEAREST); /* untouched */
    for (int i = 0; i < 6; i++) /* gray expanded to three equal channels, exactly */
        for (int k = 0; k < 3; k++)
            assert_true(t.data[3 * i + k] == px[i]);
    free(t.data);
    assert_int_equal(unlink(path), 0);
    /* A missing file: I/O error naming it, no data. */
    assert_int_equal(texture_load(&t, path, false, NULL, &err), PN_ERROR_IO);
    assert_null(t.data);
    assert_non_null(strstr(err.msg, path));
    assert_int_equal(rmdir(dir), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bilinear_2x2), cmocka_unit_test(test_nearest_2x2),
        cmocka_unit_test(test_bilinear_3x2), cmocka_unit_test(test_nearest_3x2),
        cmocka_unit_test(test_uv_transform), cmocka_unit_test(test_non_finite),
        cmocka_unit_test(test_texture_load),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
