/* Derivative images of curves against central finite differences of the
 * primal renderer (boundary_check.h's metrics), for the continuous term:
 * a textured tube that fills the whole frame (so no silhouette is seen and
 * finite differences hold only the continuous part) under a directional
 * light from the camera's side, moved in several ways (control_points: 4
 * floats per point); the primary boundary term of B-splines (the tube's
 * contour and the rims of its open ends) in front of a constant background,
 * and their indirect term (a strand's shadow on a floor); and the refusal of derivative renders whose boundary terms would have to
 * cover curve silhouettes that no term covers yet. */
#define _POSIX_C_SOURCE 200809L
#include "boundary_check.h"

/* 48 x 12 pixels, the tube (radius 0.5..0.7 around the x axis, 6 units
 * long) 3 units away filling them. */
#define TUBE_SCENE(type, file)                                                                               \
    "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"      \
    "<sensor type='perspective'><float name='fov' value='40'/>"                                                \
    "<transform name='to_world'><lookat origin='0,0,3' target='0,0,0' up='0,1,0'/></transform>"               \
    "<film type='hdrfilm'><integer name='width' value='48'/><integer name='height' value='12'/>"              \
    "<rfilter type='box'/></film></sensor>"                                                                    \
    "<emitter type='directional'><vector name='direction' value='0.3,0.4,-1'/>"                                \
    "<rgb name='irradiance' value='3'/></emitter>"                                                             \
    "<shape type='" type "' id='tube'><string name='filename' value='curves/" file "'/>"                       \
    "<bsdf type='diffuse'><texture type='bitmap' name='reflectance'>"                                          \
    "<string name='filename' value='loader/tex.pfm'/></texture></bsdf></shape></scene>"

enum { MOVE_TRANSLATE, MOVE_RADII, MOVE_SCALE, MOVE_ONE_POINT };

/* The tangent of `kind` for control points p (n floats). */
static void make_tangent(int kind, const float *p, uint32_t n, float *t)
{
    double c[3] = {0.0, 0.0, 0.0};
    for (uint32_t i = 0; i < n; ++i)
        if (i % 4 < 3) c[i % 4] += (double)p[i] / (double)(n / 4);
    for (uint32_t i = 0; i < n; ++i) {
        uint32_t k = i % 4;
        switch (kind) {
        case MOVE_TRANSLATE: t[i] = k == 1 ? 1.0f : (k == 2 ? 0.5f : 0.0f); break;
        case MOVE_RADII: t[i] = k == 3 ? 1.0f : 0.0f; break;
        case MOVE_SCALE: t[i] = k < 3 ? (float)((double)p[i] - c[k]) : 0.0f; break;
        default: t[i] = (i / 4 == 2) ? (k == 1 ? 1.0f : (k == 2 ? -1.0f : (k == 3 ? 0.5f : 0.0f))) : 0.0f; break;
        }
    }
}

/* Forward (seed 5, the given budgets) against FD (seed 9) for one motion;
 * returns the block metrics and backward against forward. */
static result curve_check_blocks(const char *xml, int kind, uint32_t sppc, uint32_t sppp, uint32_t sppi,
                                 uint32_t fd_spp, float h, uint32_t B)
{
    pn_scene *sc = check_load(xml);
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "tube.control_points", &idx), PN_OK);
    pn_param_info pi;
    pn_scene_param_info(sc, idx, &pi);
    assert_int_equal(pi.size % 4, 0);
    float *p0 = malloc(sizeof(float) * pi.size), *t = malloc(sizeof(float) * pi.size);
    pn_scene_param_get(sc, idx, p0);
    make_tangent(kind, p0, pi.size, t);
    char label[32];
    snprintf(label, sizeof label, "motion %d", kind);
    uint32_t size = pi.size;
    result out = check_tangents(sc, &idx, &p0, &t, &size, 1, check_options(sppc, sppp, sppi), fd_spp, h, B, label);
    free(p0);
    free(t);
    pn_scene_destroy(sc);
    return out;
}

/* curve_check_blocks over 4 x 4 blocks. */
static result curve_check_terms(const char *xml, int kind, uint32_t sppc, uint32_t sppp, uint32_t sppi,
                                uint32_t fd_spp, float h)
{
    return curve_check_blocks(xml, kind, sppc, sppp, sppi, fd_spp, h, 4);
}

/* The continuous term alone. */
static result curve_check(const char *xml, int kind, uint32_t sppc, uint32_t fd_spp, float h)
{
    return curve_check_terms(xml, kind, sppc, 0, 0, fd_spp, h);
}

/* The continuous term is smooth here, so the bar is 0.04, four times the
 * error that the seed-to-seed noise predicts (PN_BOUNDARY_NOISE=1), rather
 * than the boundary checks' 0.1. */
#define ASSERT_CLOSE(r) assert_true((r).block_rmse < 0.04 && (r).sum_err < 0.05 && (r).adj_rel < 1e-3)

/* A B-spline tube, translated, its radii grown, scaled about the mean and
 * one control point moved in y, z and r: measured block RMSE 0.0092,
 * 0.0082, 0.0054, 0.0085, where the noise predicts 0.0091, 0.0084, 0.0056,
 * 0.0085; with the continuous term off (PN_BOUNDARY_OFF=c), 1.0. */
static void bspline_continuous(void **state)
{
    (void)state;
    static const char xml[] = TUBE_SCENE("bsplinecurve", "tube.txt");
    for (int kind = MOVE_TRANSLATE; kind <= MOVE_ONE_POINT; ++kind) {
        result r = curve_check(xml, kind, 16, 64, 0.01f);
        ASSERT_CLOSE(r);
    }
}

/* A straight linear tube whose radius grows then shrinks (two cones and the
 * joint sphere between them, all smooth): the same checks, measured 0.0029,
 * 0.0077, 0.0029 (noise predicts 0.0037, 0.0080, 0.0029). */
static void linear_continuous(void **state)
{
    (void)state;
    static const char xml[] = TUBE_SCENE("linearcurve", "tube_linear.txt");
    for (int kind = MOVE_TRANSLATE; kind <= MOVE_ONE_POINT; ++kind) {
        if (kind == MOVE_ONE_POINT) continue; /* 3 points: point 2 is the end, which leaves the frame filled */
        result r = curve_check(xml, kind, 16, 64, 0.01f);
        ASSERT_CLOSE(r);
    }
}

/* A 32 x 32 view of a B-spline curve in front of a constant background
 * (diffuse 0.2 against radiance 1: Delta L = -0.8 at the silhouettes). */
#define STRAND_SCENE(file, origin)                                                                           \
    "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"      \
    CAMERA("40", origin) "<emitter type='constant'><rgb name='radiance' value='1'/></emitter>"                \
    "<shape type='bsplinecurve' id='tube'><string name='filename' value='curves/" file "'/>"                   \
    "<bsdf type='diffuse'><rgb name='reflectance' value='0.2'/></bsdf></shape></scene>"

/* The primary term alone (the continuous term is heavy-tailed at a
 * contour, as at a sphere's, and near zero here: a diffuse tube under a
 * constant background). The contour of a strand whose ends lie outside the
 * view, translated and with its radii grown: measured block RMSE 0.040 and
 * 0.031 where the seed-to-seed noise predicts 0.042 and 0.035; with the
 * primary term off (PN_BOUNDARY_OFF=p), 1.0. */
static void primary_contour(void **state)
{
    (void)state;
    static const char xml[] = STRAND_SCENE("strand.txt", "0,0,4");
    result r = curve_check_terms(xml, MOVE_TRANSLATE, 0, 256, 0, 2048, 0.005f);
    ASSERT_AGREES(r);
    r = curve_check_terms(xml, MOVE_RADII, 0, 256, 0, 2048, 0.005f);
    ASSERT_AGREES(r);
}

/* The primary term with the open ends in view, seen obliquely (their rims:
 * a perimeter term), translated and scaled: measured 0.030 and 0.045 where
 * the noise predicts 0.027 and 0.053; without the rims' samples, 0.15. */
static void primary_rims(void **state)
{
    (void)state;
    static const char xml[] = STRAND_SCENE("short.txt", "1.5,1,3");
    result r = curve_check_terms(xml, MOVE_TRANSLATE, 0, 256, 0, 2048, 0.005f);
    ASSERT_AGREES(r);
    r = curve_check_terms(xml, MOVE_SCALE, 0, 256, 0, 2048, 0.005f);
    ASSERT_AGREES(r);
}

/* A strand 0.6 above a diffuse floor casting its shadow from a
 * downward-facing area light beside the view, seen from above. The floor
 * is just larger than the view (2.4 x 2.4): its open edges draw boundary
 * samples by their length, and a 6 x 6 floor left the strand 7 % of them
 * (three times the noise). */
#define SHADOW_SCENE(file)                                                                                   \
    "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/>"                   \
    "<string name='guiding' value='none'/></integrator>"                                                     \
    "<sensor type='perspective'><float name='fov' value='30'/>"                                               \
    "<transform name='to_world'><lookat origin='0,-0.01,4' target='0,0,0' up='0,1,0'/></transform>"          \
    "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/>"             \
    "<rfilter type='box'/></film></sensor>"                                                                    \
    "<shape type='rectangle'><transform name='to_world'><scale value='0.5'/><rotate x='1' angle='180'/>"     \
    "<translate x='1.2' z='2'/></transform><emitter type='area'><rgb name='radiance' value='8'/></emitter></shape>" \
    "<shape type='bsplinecurve' id='tube'><string name='filename' value='curves/" file "'/>"                   \
    "<transform name='to_world'><scale value='0.5'/><translate z='0.6'/></transform>"                        \
    "<bsdf type='diffuse'/></shape><shape type='rectangle'><transform name='to_world'><scale value='1.2'/>"    \
    "</transform><bsdf type='diffuse'/></shape></scene>"

/* The indirect term: a strand's shadow on a floor, the strand translated,
 * every term on, 32 x 32 pixels in 8 x 8 blocks. Unguided (curves have no
 * projection yet, so guides learn little about them) the indirect term is
 * noisy: at 8192 samples per pixel the seed-to-seed noise predicts 0.14 for
 * the check and it measured 0.157 (0.153 at the second seeds); with the
 * indirect term off, 0.96. The bar, 0.35, is set
 * by that noise: this check finds a missing or wrong-signed term, not an
 * error of a few percent (docs/derivatives.md). */
static void shadow_on_floor(void **state)
{
    (void)state;
    static const char xml[] = SHADOW_SCENE("strand.txt");
    result r = curve_check_blocks(xml, MOVE_TRANSLATE, 64, 256, 8192, 2048, 0.005f, 8);
    assert_true(r.block_rmse < 0.35 && r.sum_err < 0.1 && r.adj_rel < 1e-3);
}

/* A derivative render that would need a boundary term no curve has yet
 * fails, naming the shape, rather than return a derivative without it:
 * both boundary terms of linear curves (B-splines have both). With those
 * terms off it renders. */
static void uncovered_terms_refused(void **state)
{
    (void)state;
    static const char *const xmls[2] = {TUBE_SCENE("bsplinecurve", "tube.txt"),
                                        TUBE_SCENE("linearcurve", "tube_linear.txt")};
    for (int k = 0; k < 2; ++k) {
        pn_scene *sc = NULL;
        assert_int_equal(pn_scene_load_string(ctx_, xmls[k], PN_TEST_DATA, NULL, 0, &sc), PN_OK);
        pn_scene_info info;
        pn_scene_get_info(sc, &info);
        uint32_t idx;
        assert_int_equal(pn_scene_param_find(sc, "tube.control_points", &idx), PN_OK);
        pn_param_info pi;
        pn_scene_param_info(sc, idx, &pi);
        float *t = calloc(pi.size, sizeof(float));
        float *img = malloc(sizeof(float) * 3u * info.width * info.height);
        pn_derivative_options o;
        memset(&o, 0, sizeof o);
        o.sppc = 1;
        o.sppp = 1;
        o.sppi = PN_SPP_OFF;
        /* B-splines have a primary term, linear curves not */
        assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), k == 0 ? PN_OK : PN_ERROR_UNSUPPORTED);
        if (k == 1) assert_non_null(strstr(pn_context_message(ctx_), "'tube'"));
        o.sppp = PN_SPP_OFF;
        o.sppi = 1;
        pn_status want = k == 0 ? PN_OK : PN_ERROR_UNSUPPORTED;
        assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), want);
        if (k == 1) assert_non_null(strstr(pn_context_message(ctx_), "'tube'"));
        float **g = calloc(pn_scene_param_count(sc), sizeof(float *));
        g[idx] = calloc(pi.size, sizeof(float));
        assert_int_equal(pn_render_backward(ctx_, sc, img, &o, g), want);
        o.sppi = PN_SPP_OFF;
        assert_int_equal(pn_render_forward(ctx_, sc, idx, t, &o, img), PN_OK);
        free(g[idx]);
        free(g);
        free(t);
        free(img);
        pn_scene_destroy(sc);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(bspline_continuous),
        cmocka_unit_test(linear_continuous),
        cmocka_unit_test(primary_contour),
        cmocka_unit_test(primary_rims),
        cmocka_unit_test(shadow_on_floor),
        cmocka_unit_test(uncovered_terms_refused),
    };
    return BOUNDARY_RUN(tests);
}
