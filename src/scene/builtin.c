/* Scenes compiled into the library. "demo" is the test setup of Zhang et
 * al. 2023 (Fig. 10): a shape (a torus knot) in front of a uniform area
 * emitter, seen reflected in a near-mirror rough conductor plane (GGX,
 * alpha = 0.005), so that its silhouette against the emitter appears as a
 * reflection boundary. */
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "scene/builtin.h"
#include "scene/procedural.h"

static mat4 translate_scale(vec3 t, vec3 s)
{
    mat4 m = mat4_identity();
    m.m[0][0] = s.x;
    m.m[1][1] = s.y;
    m.m[2][2] = s.z;
    m.m[0][3] = t.x;
    m.m[1][3] = t.y;
    m.m[2][3] = t.z;
    return m;
}

/* Rotation by 90 degrees about x taking +z to -y... expressed directly: maps
 * (x, y, z) -> (x, -z, y) so a rectangle facing +z faces -y. */
static mat4 rot_x(float deg)
{
    float a = deg * (PN_PI / 180.0f), c = cosf(a), s = sinf(a);
    mat4 m = mat4_identity();
    m.m[1][1] = c;
    m.m[1][2] = -s;
    m.m[2][1] = s;
    m.m[2][2] = c;
    return m;
}

/* Camera-to-world matrix of Mitsuba's lookat. */
static mat4 lookat(vec3 origin, vec3 target, vec3 up)
{
    vec3 dir = v3_normalize(v3_sub(target, origin));
    vec3 left = v3_normalize(v3_cross(up, dir));
    vec3 nup = v3_cross(dir, left);
    mat4 m = mat4_identity();
    vec3 cols[4] = {left, nup, dir, origin};
    for (int c = 0; c < 4; ++c) {
        m.m[0][c] = cols[c].x;
        m.m[1][c] = cols[c].y;
        m.m[2][c] = cols[c].z;
    }
    return m;
}

static pn_status build_demo(scene *s, uint32_t knot_segments, uint32_t knot_sides, errbuf *err)
{
    integrator_set_defaults(&s->integrator, INTEGRATOR_PATH);
    s->integrator.max_depth = 4;
    sensor_set_defaults(&s->sensor);
    s->sensor.width = 400;
    s->sensor.height = 300;
    s->sensor.spp = 64;
    s->sensor.fov = 40.0f;
    s->sensor.rfilter = RFILTER_BOX;
    s->sensor.to_world = lookat(v3(0.0f, 1.6f, 4.5f), v3(0.0f, 0.45f, -0.6f), v3(0.0f, 1.0f, 0.0f));

    /* materials: 0 grey diffuse knot, 1 near-mirror floor, 2 black emitter backing */
    int32_t knot_b = scene_add_bsdf(s), floor_b = scene_add_bsdf(s);
    if (knot_b < 0 || floor_b < 0) return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory");
    bsdf_set_defaults(&s->bsdfs[knot_b], BSDF_DIFFUSE);
    s->bsdfs[knot_b].reflectance.value = v3(0.6f, 0.45f, 0.3f);
    s->bsdfs[knot_b].id = mem_strdup("knot-bsdf");
    bsdf_set_defaults(&s->bsdfs[floor_b], BSDF_ROUGHCONDUCTOR);
    s->bsdfs[floor_b].distribution = MICROFACET_GGX;
    s->bsdfs[floor_b].alpha.value = v3s(0.005f);
    s->bsdfs[floor_b].specular_reflectance.value = v3s(0.9f);
    s->bsdfs[floor_b].id = mem_strdup("floor-bsdf");

    pn_status st;
    int32_t knot = scene_add_shape(s);
    if (knot < 0) return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory");
    st = mesh_make_torus_knot(&s->shapes[knot], 2, 3, 0.5f, 0.14f, knot_segments, knot_sides, err);
    if (st != PN_OK) return st;
    mesh_transform(&s->shapes[knot], translate_scale(v3(0.0f, 0.9f, -0.6f), v3s(1.0f)));
    s->shapes[knot].bsdf = knot_b;
    s->shapes[knot].id = mem_strdup("knot");

    int32_t fl = scene_add_shape(s);
    if (fl < 0) return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory");
    st = mesh_make_rectangle(&s->shapes[fl], err);
    if (st != PN_OK) return st;
    /* rectangle faces +z; rotate by -90 degrees about x so it faces +y */
    mesh_transform(&s->shapes[fl], mat4_mul(translate_scale(v3(0.0f, 0.0f, 0.0f), v3(4.0f, 1.0f, 4.0f)), rot_x(-90.0f)));
    s->shapes[fl].bsdf = floor_b;
    s->shapes[fl].id = mem_strdup("floor");

    /* The uniform emitter: a vertical panel behind the knot facing the camera (+z). */
    int32_t em_b = scene_add_bsdf(s);
    int32_t panel = scene_add_shape(s);
    int32_t em = scene_add_emitter(s);
    if (em_b < 0 || panel < 0 || em < 0) return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory");
    bsdf_set_defaults(&s->bsdfs[em_b], BSDF_DIFFUSE);
    s->bsdfs[em_b].reflectance.value = v3s(0.0f);
    st = mesh_make_rectangle(&s->shapes[panel], err);
    if (st != PN_OK) return st;
    mesh_transform(&s->shapes[panel], translate_scale(v3(0.0f, 1.5f, -3.0f), v3(3.5f, 1.5f, 1.0f)));
    s->shapes[panel].bsdf = em_b;
    s->shapes[panel].emitter = em;
    s->shapes[panel].id = mem_strdup("emitter");
    emitter_set_defaults(&s->emitters[em], EMITTER_AREA);
    s->emitters[em].shape = panel;
    s->emitters[em].radiance.value = v3s(1.0f);
    s->emitters[em].id = mem_strdup("emitter-light");

    /* a dim sky so that the knot's front is not black */
    int32_t sky = scene_add_emitter(s);
    if (sky < 0) return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory");
    emitter_set_defaults(&s->emitters[sky], EMITTER_CONSTANT);
    s->emitters[sky].radiance.value = v3(0.12f, 0.14f, 0.18f);
    s->emitters[sky].id = mem_strdup("sky");
    return PN_OK;
}

pn_status scene_build_builtin(scene *s, const char *name, errbuf *err)
{
    pn_status st;
    if (strcmp(name, "demo") == 0)
        st = build_demo(s, 256, 24, err);
    else if (strcmp(name, "demo-heavy") == 0)
        st = build_demo(s, 8192, 64, err); /* 1,048,576 knot triangles, for benchmarks */
    else
        st = pn_error(err, PN_ERROR_INVALID_ARGUMENT, "unknown built-in scene '%s' (known: demo, demo-heavy)", name);
    if (st != PN_OK) scene_clear(s);
    return st;
}
