/* Renders are bit-identical for a seed whatever the thread count (the
 * header's promise): primal, forward and reverse mode, with every term,
 * every guiding method and every sensor, antithetic pairs at a rough
 * dielectric, on 1, 2 and 3 threads. Three threads split the
 * 32 slices of a pass unevenly (render/pass.h), so a sum that depended on
 * which thread took which slice would show here. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "penumbra/penumbra.h"

/* A small light, a mesh sphere (its bsdf ball_bsdf) casting a shadow on a
 * rough-conductor plane and seen in it, under an environment, through the
 * sensor given: primary, shadow and reflection boundaries all contribute.
 * The guiding method comes from the defines. */
#define SCENE_WITH(sensor, ball_bsdf)                                                                        \
    "<scene version='3.0.0'><default name='guiding' value='none'/><default name='proj' value='false'/>"      \
    "<integrator type='prb_projective'><integer name='max_depth' value='4'/><integer name='rr_depth' value='2'/>" \
    "<string name='guiding' value='$guiding'/><boolean name='guiding_proj' value='$proj'/></integrator>"      \
    sensor                                                                                                   \
    "<transform name='to_world'><lookat origin='0,-1.5,4' target='0,0,0' up='0,1,0'/></transform>"          \
    "<film type='hdrfilm'><integer name='width' value='24'/><integer name='height' value='20'/>"             \
    "<rfilter type='gaussian'/></film></sensor>"                                                            \
    "<shape type='rectangle'><transform name='to_world'><scale value='0.3'/><rotate x='1' angle='180'/>"     \
    "<translate x='0.6' z='3'/></transform><emitter type='area'><rgb name='radiance' value='20'/></emitter></shape>" \
    "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"                   \
    "<transform name='to_world'><scale value='0.3'/><translate x='0.2' z='0.5'/></transform>"               \
    ball_bsdf "</shape>"                                                                                     \
    "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='3'/></transform>"           \
    "<bsdf type='roughconductor'><float name='alpha' value='0.05'/></bsdf></shape>"                          \
    "<emitter type='constant'><rgb name='radiance' value='0.2'/></emitter></scene>"
#define SCENE(sensor) SCENE_WITH(sensor, "<bsdf type='diffuse'/>")
static const char scene_xml[] = SCENE("<sensor type='perspective'><float name='fov' value='30'/>");
/* the same through a thin lens (focused on the sphere) and orthographically */
static const char thinlens_xml[] = SCENE("<sensor type='thinlens'><float name='fov' value='30'/>"
                                         "<float name='aperture_radius' value='0.1'/>"
                                         "<float name='focus_distance' value='4'/>");
static const char ortho_xml[] = SCENE("<sensor type='orthographic'>");
/* the sphere of rough glass: the derivative paths split into antithetic pairs there (path_step.h) */
static const char glass_xml[] =
    SCENE_WITH("<sensor type='perspective'><float name='fov' value='30'/>",
               "<bsdf type='roughdielectric'><float name='alpha' value='0.1'/></bsdf>");

typedef struct outputs {
    float *img, *fwd, *grad;
    size_t n, gn;
} outputs;

static void render_all(const char *xml, const char *guiding, const char *proj, int threads, outputs *o)
{
    pn_context *ctx = NULL;
    assert_int_equal(pn_context_create(threads, &ctx), PN_OK);
    pn_define defs[2] = {{"guiding", guiding}, {"proj", proj}};
    pn_scene *sc = NULL;
    pn_status st = pn_scene_load_string(ctx, xml, PN_TEST_DATA, defs, 2, &sc);
    if (st != PN_OK) fprintf(stderr, "%s\n", pn_context_message(ctx));
    assert_int_equal(st, PN_OK);
    pn_scene_info info;
    pn_scene_get_info(sc, &info);
    o->n = (size_t)info.width * info.height * 3u;
    o->img = malloc(o->n * sizeof(float));
    o->fwd = malloc(o->n * sizeof(float));
    pn_render_options ro = {4, 7, 1};
    assert_int_equal(pn_render(ctx, sc, &ro, o->img), PN_OK);
    uint32_t idx;
    assert_int_equal(pn_scene_param_find(sc, "ball.vertex_positions", &idx), PN_OK);
    pn_param_info pi;
    pn_scene_param_info(sc, idx, &pi);
    o->gn = pi.size;
    float *tangent = malloc(pi.size * sizeof(float));
    for (uint32_t i = 0; i < pi.size; ++i) tangent[i] = i % 3 == 0 ? 1.0f : (i % 3 == 1 ? 0.5f : 0.0f);
    pn_derivative_options d;
    memset(&d, 0, sizeof d);
    d.sppc = 2;
    d.sppp = 2;
    d.sppi = 16;
    d.seed = 11;
    d.has_seed = 1;
    assert_int_equal(pn_render_forward(ctx, sc, idx, tangent, &d, o->fwd), PN_OK);
    float **grads = calloc(pn_scene_param_count(sc), sizeof(float *));
    o->grad = malloc(pi.size * sizeof(float));
    grads[idx] = o->grad;
    /* the primal image as the adjoint: every pixel carries weight */
    assert_int_equal(pn_render_backward(ctx, sc, o->img, &d, grads), PN_OK);
    free(grads);
    free(tangent);
    pn_scene_destroy(sc);
    pn_context_destroy(ctx);
}

static void free_outputs(outputs *o)
{
    free(o->img);
    free(o->fwd);
    free(o->grad);
}

static void check_scene(const char *xml, const char *guiding, const char *proj)
{
    outputs base;
    render_all(xml, guiding, proj, 1, &base);
    /* the derivatives are not trivially zero (a test that could pass on nothing) */
    double fsum = 0.0, gsum = 0.0;
    for (size_t i = 0; i < base.n; ++i) fsum += (double)(base.fwd[i] < 0 ? -base.fwd[i] : base.fwd[i]);
    for (size_t i = 0; i < base.gn; ++i) gsum += (double)(base.grad[i] < 0 ? -base.grad[i] : base.grad[i]);
    assert_true(fsum > 0.0 && gsum > 0.0);
    for (int t = 2; t <= 3; ++t) {
        outputs o;
        render_all(xml, guiding, proj, t, &o);
        if (memcmp(o.img, base.img, base.n * sizeof(float)) || memcmp(o.fwd, base.fwd, base.n * sizeof(float)) ||
            memcmp(o.grad, base.grad, base.gn * sizeof(float)))
            fail_msg("guiding %s (proj %s): %d threads differ from 1 thread", guiding, proj, t);
        free_outputs(&o);
    }
    free_outputs(&base);
}

static void check_method(const char *guiding, const char *proj) { check_scene(scene_xml, guiding, proj); }

static void unguided(void **state)
{
    (void)state;
    check_method("none", "false");
}

static void uniform_grid(void **state)
{
    (void)state;
    check_method("grid", "false");
}

static void projective_grid(void **state)
{
    (void)state;
    check_method("grid", "true");
}

static void octree(void **state)
{
    (void)state;
    check_method("octree", "true");
}

static void antithetic_pairs(void **state)
{
    (void)state;
    check_scene(glass_xml, "octree", "true");
}

static void other_sensors(void **state)
{
    (void)state;
    check_scene(thinlens_xml, "octree", "true");
    check_scene(ortho_xml, "octree", "true");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(unguided),
        cmocka_unit_test(other_sensors),
        cmocka_unit_test(antithetic_pairs),
        cmocka_unit_test(uniform_grid),
        cmocka_unit_test(projective_grid),
        cmocka_unit_test(octree),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
