/* The emitter-outline estimator (render/emitter_outline.h,
 * docs/derivatives.md "Emitter outlines") against finite differences on
 * scenes whose derivative is carried by an area light's outline: the light
 * moving, the receiver moving toward it, a closed emitting mesh and a
 * sphere moving, a textured light, a glossy receiver (where the estimator
 * and the indirect term share the outline by outline_weight), and the same
 * scene with the estimator switched off (the indirect term alone). Each
 * case's comment gives its figure measured with the estimator on and off
 * (emitter_outlines = false), 4x4-block relative RMSE; bars in
 * boundary_check.h. */
#define _POSIX_C_SOURCE 200809L
#include "boundary_check.h"

#include "bsdfs/bsdf.h"
#include "render/emitter_outline.h"

/* prb_projective at max_depth 2 with the estimator on or off ($outlines),
 * and a camera looking down at the floor from z = 4. */
#define OPEN(md)                                                                                             \
    "<scene version='3.0.0'><default name='outlines' value='true'/>"                                         \
    "<integrator type='prb_projective'><integer name='max_depth' value='" md "'/>"                           \
    "<boolean name='emitter_outlines' value='$outlines'/></integrator>" CAMERA("30", "0,-0.01,4")
#define LIGHT_AT(z, inner)                                                                                   \
    "<shape type='rectangle' id='light'><transform name='to_world'><scale value='0.3'/>"                     \
    "<rotate x='1' angle='180'/><translate x='0.6' z='" z "'/></transform>" inner "</shape>"
#define RADIANCE "<emitter type='area'><rgb name='radiance' value='20'/></emitter>"
#define GLOSSY_PLANE                                                                                         \
    "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='3'/></transform>"          \
    "<bsdf type='roughconductor'><float name='alpha' value='0.15'/></bsdf></shape>"

/* The light moving down toward the floor: the floor brightens through the
 * outline alone, and the light's own silhouette seen by the camera moves
 * (measured 0.059; 0.101 with the estimator off, which fails the bar). */
static void light_moving(void **state)
{
    (void)state;
    static const char xml[] = OPEN("2") LIGHT_AT("3", RADIANCE) PLANE "</scene>";
    motion m = {"light.vertex_positions", {0.0f, 0.0f, -1.0f}};
    result r = check(xml, &m, 1, 128, 128, 128, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* The floor moving off its plane toward the light (measured 0.034; 0.062
 * with the estimator off). */
static void receiver_moving(void **state)
{
    (void)state;
    static const char xml[] = OPEN("2") LIGHT_AT("3", RADIANCE) PLANE "</scene>";
    motion m = {"plane.vertex_positions", {0.0f, 0.0f, 1.0f}};
    result r = check(xml, &m, 1, 128, 128, 128, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* The same with the estimator off: the indirect term samples the outline
 * alone, with the same expectation at eight times the indirect budget
 * (measured 0.016). */
static void receiver_moving_outlines_off(void **state)
{
    (void)state;
    static const char xml[] = "<scene version='3.0.0'><integrator type='prb_projective'>"
                              "<integer name='max_depth' value='2'/><boolean name='emitter_outlines' value='false'/>"
                              "</integrator>" CAMERA("30", "0,-0.01,4") LIGHT_AT("3", RADIANCE) PLANE "</scene>";
    motion m = {"plane.vertex_positions", {0.0f, 0.0f, 1.0f}};
    result r = check(xml, &m, 1, 128, 128, 1024, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* A glowing cube above the floor, out of the camera's view, moving down
 * toward it: the outline is its silhouette edges seen from each floor point
 * (measured 0.058; 0.120 with the estimator off, which fails the bar).
 * Moving sideways, the
 * leading and trailing edges cancel to a small net derivative and both
 * estimators are far noisier relative to it (docs/derivatives.md). */
static void cube_light_moving(void **state)
{
    (void)state;
    static const char xml[] =
        OPEN("2") "<shape type='cube' id='glow'><transform name='to_world'><scale value='0.2'/><rotate z='1' angle='30'/>"
                  "<translate x='0.3' z='4.6'/></transform><bsdf type='diffuse'><rgb name='reflectance' value='0'/></bsdf>"
                  "<emitter type='area'><rgb name='radiance' value='40'/></emitter></shape>" PLANE "</scene>";
    motion m = {"glow.vertex_positions", {0.0f, 0.0f, -1.0f}};
    result r = check(xml, &m, 1, 128, 128, 128, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* A glowing sphere out of view moving down toward the floor: its contour
 * seen from each floor point (measured 0.059; 0.098 with the estimator
 * off). */
static void sphere_light_moving(void **state)
{
    (void)state;
    static const char xml[] =
        OPEN("2") "<shape type='sphere' id='glow'><point name='center' x='0.3' y='0' z='4.6'/><float name='radius' value='0.25'/>"
                  "<bsdf type='diffuse'><rgb name='reflectance' value='0'/></bsdf>"
                  "<emitter type='area'><rgb name='radiance' value='40'/></emitter></shape>" PLANE "</scene>";
    motion m = {"glow.center", {0.0f, 0.0f, -1.0f}};
    result r = check(xml, &m, 1, 128, 128, 128, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* A textured light (two texels, filtered into a ramp) and the floor
 * moving toward it: Delta L takes the radiance at the outline point
 * (measured 0.048; 0.065 with the estimator off). */
static void textured_light(void **state)
{
    (void)state;
    static const char xml[] = OPEN("2") LIGHT_AT("3", "<emitter type='area'><texture type='bitmap' name='radiance'>"
                                                      "<string name='filename' value='loader/tex.pfm'/></texture></emitter>")
        PLANE "</scene>";
    motion m = {"plane.vertex_positions", {0.0f, 0.0f, 1.0f}};
    result r = check(xml, &m, 1, 128, 128, 128, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* A rough conductor floor (alpha 0.15: a peak density of about 3.5, where
 * outline_weight shares the outline between the estimator and the indirect
 * term) reflecting a light out of the camera's view, the light moving down
 * (measured 0.018; 0.020 with the estimator off: at this roughness the two
 * strategies are about even). */
static void glossy_receiver(void **state)
{
    (void)state;
    static const char xml[] = OPEN("2") "<shape type='rectangle' id='light'><transform name='to_world'><scale value='0.3'/>"
                                        "<rotate x='1' angle='150'/><translate y='-1' z='2'/></transform>" RADIANCE
                                        "</shape>" GLOSSY_PLANE "</scene>";
    motion m = {"light.vertex_positions", {0.0f, 0.0f, -1.0f}};
    result r = check(xml, &m, 1, 256, 128, 256, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* Under a static occluder with max_depth 3 (the outline also seen from
 * the occluder's lit side and after a bounce; measured 0.035, and 0.035
 * with the estimator off at this indirect budget: the occluder's shadow and
 * the reference's noise dominate). */
static void receiver_under_occluder_depth3(void **state)
{
    (void)state;
    static const char xml[] =
        OPEN("3") LIGHT_AT("3", RADIANCE) "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"
                                          "<transform name='to_world'><scale value='0.25'/><translate x='0.3' z='1.2'/></transform>"
                                          "<bsdf type='diffuse'/></shape>" PLANE "</scene>";
    motion m = {"plane.vertex_positions", {0.0f, 0.0f, 1.0f}};
    result r = check(xml, &m, 1, 256, 256, 1024, 4096, 0.005f);
    ASSERT_AGREES(r);
}

/* The partition weight: 1 for a diffuse lobe and a very rough one, 0 at a
 * glossy peak, in between for a moderately rough one (the bounds are 1 and
 * 8 per steradian). */
static void partition_weight(void **state)
{
    (void)state;
    bsdf_closure c;
    memset(&c, 0, sizeof c);
    c.kind = BSDF_DIFFUSE;
    c.reflectance = v3s(0.5f);
    vec3 up = v3(0.0f, 0.0f, 1.0f), tilt = v3_normalize(v3(0.3f, 0.0f, 1.0f));
    assert_true(outline_weight(&c, up, tilt) == 1.0f);
    c.kind = BSDF_ROUGHCONDUCTOR;
    c.distribution = MICROFACET_GGX;
    c.alpha = 0.005f;
    c.specular_reflectance = v3s(1.0f);
    /* at the mirror direction the density is about 1 / (4 pi alpha^2) = 3183 */
    assert_true(outline_weight(&c, up, up) == 0.0f);
    c.alpha = 0.06f;
    /* 1 / (4 pi 0.06^2) = 22: above them */
    assert_true(outline_weight(&c, up, up) == 0.0f);
    c.alpha = 0.15f;
    /* 1 / (4 pi 0.15^2) = 3.5: between them */
    float w = outline_weight(&c, up, up);
    assert_true(w > 0.0f && w < 1.0f);
    c.alpha = 0.5f;
    assert_true(outline_weight(&c, up, up) == 1.0f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(partition_weight),
        cmocka_unit_test(light_moving),
        cmocka_unit_test(receiver_moving),
        cmocka_unit_test(receiver_moving_outlines_off),
        cmocka_unit_test(cube_light_moving),
        cmocka_unit_test(sphere_light_moving),
        cmocka_unit_test(textured_light),
        cmocka_unit_test(glossy_receiver),
        cmocka_unit_test(receiver_under_occluder_depth3),
    };
    return BOUNDARY_RUN(tests);
}
