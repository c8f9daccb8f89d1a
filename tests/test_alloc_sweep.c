/* The allocation-failure sweep (issue 22): against the library built with
 * PN_ALLOC_FAULTS (core/alloc_faults.h), a reference run of a small scene
 * through every phase (context, load with its commit, render, a parameter
 * update with its commit, forward and reverse derivative renders) counts
 * its allocations A; then for each N in 1..A the same run with the Nth
 * allocation failing. Each N must give PN_ERROR_OUT_OF_MEMORY with a
 * message from the phase that allocated, and then, with allocations
 * working again, that phase repeated and the rest of the run must give
 * images and gradients bitwise equal to the reference's: a failure may
 * leave nothing behind that changes a later result. After the scene and
 * the context are destroyed no block may be left allocated. Three scenes,
 * each swept on 1 worker thread, and from the render on (the phases that
 * allocate in worker threads) on 2; renders are bit-identical whatever the
 * thread count, so both compare with the same reference. Under the
 * sanitizers (make asan) only the 1-thread sweeps run. */
#define _POSIX_C_SOURCE 200809L /* clock_gettime, by core/clock.h */
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <zlib.h>

#include <cmocka.h>

#include "penumbra/penumbra.h"

#include "core/alloc_faults.h"
#include "core/clock.h"

/* Two scenes between them read every kind of input the loader knows (XML
 * with defaults and defines, a referenced sampler, OBJ and PLY meshes, curve
 * files, PFM, PNG and EXR images, procedural shapes, a thin lens) and use the
 * projective integrator with each guide
 * (octree, grid), so that the derivative renders build boundary spaces,
 * projectors and guides. The images $tex and $env are written by the test. */
static const char scene_a[] =
    "<scene version='3.0.0'><default name='spp' value='2'/>"
    "<integrator type='prb_projective'><integer name='max_depth' value='3'/><integer name='rr_depth' value='2'/>"
    "<string name='guiding' value='octree'/><boolean name='guiding_proj' value='true'/>"
    "<integer name='octree_leaf_spp' value='1'/></integrator>"
    "<sensor type='perspective'><float name='fov' value='35'/>"
    "<transform name='to_world'><lookat origin='0,-1.5,4' target='0,0,0' up='0,1,0'/></transform>"
    "<sampler type='independent'><integer name='sample_count' value='$spp'/><integer name='seed' value='3'/></sampler>"
    "<film type='hdrfilm'><integer name='width' value='16'/><integer name='height' value='16'/>"
    "<rfilter type='box'/></film></sensor>"
    "<texture type='bitmap' id='checker'><string name='filename' value='loader/tex.pfm'/>"
    "<string name='filter_type' value='nearest'/><boolean name='raw' value='true'/></texture>"
    "<shape type='rectangle'><transform name='to_world'><scale value='0.3'/><rotate x='1' angle='180'/>"
    "<translate x='0.6' z='3'/></transform><emitter type='area'><rgb name='radiance' value='20'/></emitter></shape>"
    "<emitter type='point'><point name='position' x='-1' y='-1' z='2'/><rgb name='intensity' value='2'/></emitter>"
    "<shape type='obj' id='ball'><string name='filename' value='boundary/icosphere.obj'/>"
    "<transform name='to_world'><scale value='0.3'/><translate x='0.2' z='0.5'/></transform>"
    "<bsdf type='diffuse'/></shape>"
    "<shape type='sphere'><point name='center' x='-0.5' y='0.3' z='0.3'/><float name='radius' value='0.2'/>"
    "<bsdf type='diffuse'><rgb name='reflectance' value='0.2,0.5,0.3'/></bsdf></shape>"
    "<shape type='bsplinecurve'><string name='filename' value='curves/strand.txt'/>"
    "<transform name='to_world'><scale value='0.3'/><translate y='-0.4' z='0.4'/></transform></shape>"
    "<shape type='rectangle' id='plane'><transform name='to_world'><scale value='3'/></transform>"
    "<bsdf type='diffuse'><ref name='reflectance' id='checker'/></bsdf></shape></scene>";

static const char scene_b[] =
    "<scene version='3.0.0'><default name='tex' value=''/><default name='env' value=''/>"
    "<integrator type='prb_projective'><integer name='max_depth' value='3'/><integer name='rr_depth' value='2'/>"
    "<string name='guiding' value='grid'/><boolean name='guiding_proj' value='true'/>"
    "<integer name='grid_res_x' value='16'/><integer name='grid_res_y' value='2'/>"
    "<integer name='grid_res_z' value='2'/></integrator>"
    "<sampler type='independent' id='smp'><integer name='sample_count' value='2'/></sampler>"
    "<sensor type='thinlens'><float name='fov' value='40'/>"
    "<float name='aperture_radius' value='0.05'/><float name='focus_distance' value='3.6'/>"
    "<transform name='to_world'><lookat origin='0.5,-2,3' target='0,0,0' up='0,0,1'/></transform>"
    "<ref id='smp'/>"
    "<film type='hdrfilm'><integer name='width' value='16'/><integer name='height' value='12'/>"
    "<rfilter type='gaussian'/></film></sensor>"
    "<emitter type='envmap'><string name='filename' value='$env'/><float name='scale' value='0.5'/></emitter>"
    "<emitter type='directional'><vector name='direction' x='0.3' y='0.2' z='-1'/>"
    "<rgb name='irradiance' value='1'/></emitter>"
    "<shape type='ply' id='quad'><string name='filename' value='mesh/extras.ply'/>"
    "<transform name='to_world'><scale value='0.5'/><translate x='-0.3' z='0.4'/></transform>"
    "<bsdf type='roughconductor'><float name='alpha' value='0.2'/></bsdf></shape>"
    "<shape type='ply'><string name='filename' value='compat/features/parts/colored_sheet.ply'/>"
    "<transform name='to_world'><scale value='0.3'/><translate x='0.5' y='-0.5' z='0.6'/></transform>"
    "<bsdf type='normalmap'><rgb name='normalmap' value='0.6,0.5,0.9'/><bsdf type='diffuse'>"
    "<texture type='mesh_attribute' name='reflectance'><string name='name' value='vertex_color'/></texture>"
    "</bsdf></bsdf></shape>"
    "<shape type='cube' id='box'>"
    "<transform name='to_world'><scale value='0.3'/><translate x='0.4' z='0.3'/></transform>"
    "<bsdf type='twosided'><bsdf type='plastic'/></bsdf></shape>"
    "<shape type='sphere'><point name='center' x='-0.4' y='0.5' z='0.3'/><float name='radius' value='0.25'/>"
    "<bsdf type='dielectric'/></shape>"
    "<shape type='rectangle'><transform name='to_world'><scale value='3'/></transform>"
    "<bsdf type='diffuse'><texture type='bitmap' name='reflectance'><string name='filename' value='$tex'/>"
    "</texture></bsdf></shape></scene>";

/* Scene c, loaded from files that the test writes (c_main, which includes
 * c_parts and reads c_mesh), reads what the loader learned later: an
 * <include>, a serialized mesh, a $name defined only by the caller (spp), a
 * BSDF referenced before it is declared, a top-level area emitter
 * referenced from its shape, <spectrum> given per wavelength and flat,
 * thindielectric, a checkerboard, a spot light, two sensors (the update
 * also switches to the second) and a guide kept between the derivative
 * renders (guiding_reuse). (Not roughplastic: its coating tables, which
 * allocate nothing, take 0.04 s a load, and this scene is loaded a
 * thousand times.) */
static const char scene_c_main[] =
    "<scene version='3.0.0'>"
    "<integrator type='prb_projective'><integer name='max_depth' value='3'/><integer name='rr_depth' value='2'/>"
    "<string name='guiding' value='octree'/><boolean name='guiding_proj' value='true'/>"
    "<integer name='octree_leaf_spp' value='1'/><integer name='guiding_reuse' value='3'/></integrator>"
    "<sensor type='perspective'><float name='fov' value='35'/>"
    "<transform name='to_world'><lookat origin='0,-1.5,4' target='0,0,0' up='0,1,0'/></transform>"
    "<sampler type='independent'><integer name='sample_count' value='$spp'/></sampler>"
    "<film type='hdrfilm'><integer name='width' value='16'/><integer name='height' value='12'/>"
    "<rfilter type='box'/></film></sensor>"
    "<sensor type='perspective'><float name='fov' value='40'/>"
    "<transform name='to_world'><lookat origin='1,-2,3' target='0,0,0' up='0,0,1'/></transform>"
    "<sampler type='independent'><integer name='sample_count' value='$spp'/><integer name='seed' value='5'/>"
    "</sampler><film type='hdrfilm'><integer name='width' value='16'/><integer name='height' value='12'/>"
    "</film></sensor>"
    "<include filename='c_parts.xml'/>"
    "<emitter type='area' id='lamp'><spectrum name='radiance' value='6'/></emitter>"
    "<shape type='rectangle'><transform name='to_world'><scale value='0.3'/><rotate x='1' angle='180'/>"
    "<translate x='0.5' z='2.5'/></transform><ref id='lamp'/></shape>"
    "<emitter type='spot'><transform name='to_world'><lookat origin='-1,-1,2' target='0,0,0'/></transform>"
    "<rgb name='intensity' value='4'/><float name='cutoff_angle' value='40'/></emitter>"
    "<shape type='serialized' id='obj'><string name='filename' value='c_mesh.serialized'/>"
    "<transform name='to_world'><scale value='0.4'/><translate x='0.1' z='0.4'/></transform>"
    "<ref id='coat'/></shape>"
    "<shape type='sphere'><point name='center' x='-0.5' y='0.3' z='0.3'/><float name='radius' value='0.2'/>"
    "<bsdf type='thindielectric'/></shape>"
    "<bsdf type='plastic' id='coat'><spectrum name='diffuse_reflectance' "
    "value='400:0.2, 500:0.6, 600:0.4, 700:0.3'/></bsdf></scene>";
static const char scene_c_parts[] =
    "<scene version='3.0.0'><shape type='rectangle'><transform name='to_world'><scale value='3'/></transform>"
    "<bsdf type='diffuse'><texture type='checkerboard' name='reflectance'>"
    "<transform name='to_uv'><scale x='4' y='4'/></transform></texture></bsdf></shape></scene>";

/* Where the test writes scene_b's images and scene c's files (PN_TMP_DIR, else /tmp). */
static char tex_path[512], env_path[512], c_main_path[512], c_parts_path[512], c_mesh_path[512];

typedef struct scene_case {
    const char *xml;
    const char *moved; /* the parameter moved and differentiated */
} scene_case;

static const scene_case scenes[3] = {
    {scene_a, "ball.vertex_positions"}, {scene_b, "box.vertex_positions"}, {scene_c_main, "obj.vertex_positions"}};

typedef enum phase {
    PHASE_CONTEXT, PHASE_LOAD, PHASE_RENDER, PHASE_UPDATE, PHASE_FORWARD, PHASE_BACKWARD, PHASE_COUNT
} phase;
static const char *const phase_names[PHASE_COUNT] = {"context", "load", "render", "update", "forward", "backward"};

/* What a run produces, compared bitwise with the reference's. */
typedef struct outputs {
    size_t n;       /* floats per image */
    size_t gn;      /* floats of all gradients together */
    float *img, *fwd, *grad;
} outputs;

typedef struct run {
    int threads;
    const scene_case *scene;
    pn_context *ctx;
    pn_scene *sc;
    uint32_t param; /* the parameter moved and differentiated */
    float *moved;   /* its values after the update */
    float *tangent;
    outputs out;
} run;

static void outputs_free(outputs *o)
{
    free(o->img);
    free(o->fwd);
    free(o->grad);
    memset(o, 0, sizeof *o);
}

/* The test's own buffers, sized once the scene is loaded (plain malloc:
 * not counted, never failed). */
static void run_size(run *r)
{
    pn_scene_info info;
    assert_int_equal(pn_scene_get_info(r->sc, &info), PN_OK);
    r->out.n = (size_t)info.width * info.height * 3u;
    r->out.gn = 0;
    for (uint32_t i = 0; i < pn_scene_param_count(r->sc); ++i) {
        pn_param_info pi;
        assert_int_equal(pn_scene_param_info(r->sc, i, &pi), PN_OK);
        r->out.gn += pi.size;
    }
    r->out.img = calloc(r->out.n, sizeof(float));
    r->out.fwd = calloc(r->out.n, sizeof(float));
    r->out.grad = calloc(r->out.gn, sizeof(float));
    assert_non_null(r->out.img);
    assert_non_null(r->out.fwd);
    assert_non_null(r->out.grad);
}

static pn_status run_phase(run *r, phase p)
{
    switch (p) {
    case PHASE_CONTEXT:
        return pn_context_create(r->threads, &r->ctx);
    case PHASE_LOAD: {
        if (r->scene->xml == scene_c_main) {
            pn_define spp = {"spp", "2"};
            return pn_scene_load_file(r->ctx, c_main_path, &spp, 1, &r->sc);
        }
        pn_define defs[2] = {{"tex", tex_path}, {"env", env_path}};
        return pn_scene_load_string(r->ctx, r->scene->xml, PN_TEST_DATA, defs, r->scene->xml == scene_b ? 2 : 0,
                                    &r->sc);
    }
    case PHASE_RENDER: {
        pn_render_options ro = {0, 5, 1};
        return pn_render(r->ctx, r->sc, &ro, r->out.img);
    }
    case PHASE_UPDATE: {
        pn_status st = r->scene->xml == scene_c_main ? pn_scene_set_sensor(r->ctx, r->sc, 1) : PN_OK;
        if (st == PN_OK) st = pn_scene_param_set(r->sc, r->param, r->moved);
        return st != PN_OK ? st : pn_scene_commit(r->ctx, r->sc);
    }
    case PHASE_FORWARD: {
        pn_derivative_options d = {0, 1, 1, 2, 11, 1};
        return pn_render_forward(r->ctx, r->sc, r->param, r->tangent, &d, r->out.fwd);
    }
    case PHASE_BACKWARD: {
        pn_derivative_options d = {0, 1, 1, 2, 13, 1};
        uint32_t count = pn_scene_param_count(r->sc);
        float **grads = calloc(count, sizeof(float *));
        assert_non_null(grads);
        float *g = r->out.grad;
        for (uint32_t i = 0; i < count; ++i) {
            pn_param_info pi;
            assert_int_equal(pn_scene_param_info(r->sc, i, &pi), PN_OK);
            grads[i] = g;
            g += pi.size;
        }
        /* the primal image as the adjoint: every pixel carries weight */
        pn_status st = pn_render_backward(r->ctx, r->sc, r->out.img, &d, grads);
        free(grads);
        return st;
    }
    case PHASE_COUNT:
        break;
    }
    return PN_ERROR_INTERNAL;
}

/* After the load: the parameter to move, its values moved, and a tangent. */
static void run_prepare(run *r)
{
    run_size(r);
    assert_int_equal(pn_scene_param_find(r->sc, r->scene->moved, &r->param), PN_OK);
    pn_param_info pi;
    assert_int_equal(pn_scene_param_info(r->sc, r->param, &pi), PN_OK);
    r->moved = malloc(pi.size * sizeof(float));
    r->tangent = malloc(pi.size * sizeof(float));
    assert_non_null(r->moved);
    assert_non_null(r->tangent);
    assert_int_equal(pn_scene_param_get(r->sc, r->param, r->moved), PN_OK);
    for (uint32_t i = 0; i < pi.size; ++i) {
        if (i % 3 == 0) r->moved[i] += 0.01f;
        r->tangent[i] = i % 3 == 0 ? 1.0f : (i % 3 == 1 ? 0.5f : 0.0f);
    }
}

static void run_free(run *r)
{
    pn_scene_destroy(r->sc);
    pn_context_destroy(r->ctx);
    free(r->moved);
    free(r->tangent);
    outputs_free(&r->out);
    memset(r, 0, sizeof *r);
}

static bool same(const float *a, const float *b, size_t n) { return memcmp(a, b, n * sizeof(float)) == 0; }

/* The reference run: every phase without a failure; marks[p] receives the
 * allocations counted up to the end of phase p. */
static void reference(int threads, const scene_case *sc, outputs *ref, uint64_t marks[PHASE_COUNT])
{
    run r = {threads, sc, NULL, NULL, 0, NULL, NULL, {0, 0, NULL, NULL, NULL}};
    alloc_faults_fail_nth(0);
    for (int p = 0; p < PHASE_COUNT; ++p) {
        pn_status st = run_phase(&r, (phase)p);
        if (st != PN_OK) fprintf(stderr, "%s: %s\n", phase_names[p], r.ctx ? pn_context_message(r.ctx) : "");
        assert_int_equal(st, PN_OK);
        if (p == PHASE_LOAD) run_prepare(&r);
        marks[p] = alloc_faults_count();
    }
    *ref = r.out;
    r.out.img = r.out.fwd = r.out.grad = NULL;
    run_free(&r);
    assert_int_equal(alloc_faults_live(), 0);
}

/* One run with allocation n failing; returns the number of problems found
 * (each printed). failed[p] counts the runs whose phase p gave the error,
 * failed[PHASE_COUNT] those where no phase did (a failure the library got
 * around, or with several threads one that came after the last allocation). */
static int sweep_one(int threads, const scene_case *sc, uint64_t n, const outputs *ref,
                     unsigned failed[PHASE_COUNT + 1])
{
    int failed_phase = PHASE_COUNT;
    int problems = 0;
    run r = {threads, sc, NULL, NULL, 0, NULL, NULL, {0, 0, NULL, NULL, NULL}};
    alloc_faults_fail_nth(n);
    for (int p = 0; p < PHASE_COUNT; ++p) {
        pn_status st = run_phase(&r, (phase)p);
        if (st != PN_OK) {
            if (failed_phase == PHASE_COUNT) failed_phase = p;
            const char *msg = r.ctx ? pn_context_message(r.ctx) : "";
            if (!alloc_faults_fired() || st != PN_ERROR_OUT_OF_MEMORY || (r.ctx && msg[0] == '\0')) {
                fprintf(stderr, "[%d threads] allocation %llu: %s failed with '%s' (%s)%s\n", threads,
                        (unsigned long long)n, phase_names[p], pn_status_string(st), msg,
                        alloc_faults_fired() ? "" : " before the failure");
                ++problems;
            }
            if (p == PHASE_CONTEXT && r.ctx) {
                fprintf(stderr, "[%d threads] allocation %llu: a failed context create returned a context\n",
                        threads, (unsigned long long)n);
                ++problems;
            }
            if (p == PHASE_LOAD && r.sc) {
                fprintf(stderr, "[%d threads] allocation %llu: a failed load returned a scene\n", threads,
                        (unsigned long long)n);
                ++problems;
            }
            if (p <= PHASE_LOAD) break;
            /* allocations work again: the phase repeated must succeed */
            alloc_faults_fail_nth(0);
            st = run_phase(&r, (phase)p);
            if (st != PN_OK) {
                fprintf(stderr, "[%d threads] allocation %llu: %s failed again without a failure: %s\n", threads,
                        (unsigned long long)n, phase_names[p], pn_context_message(r.ctx));
                ++problems;
                break;
            }
        }
        if (p == PHASE_LOAD) run_prepare(&r);
        if (p == PHASE_BACKWARD) {
            const char *wrong = !same(r.out.img, ref->img, ref->n)   ? "image"
                                : !same(r.out.fwd, ref->fwd, ref->n) ? "forward derivative"
                                : !same(r.out.grad, ref->grad, ref->gn) ? "gradient"
                                                                         : NULL;
            if (wrong) {
                fprintf(stderr, "[%d threads] allocation %llu: the %s differs from the reference's\n", threads,
                        (unsigned long long)n, wrong);
                ++problems;
            }
        }
    }
    run_free(&r);
    ++failed[failed_phase];
    if (failed_phase == PHASE_COUNT && getenv("PN_SWEEP_VERBOSE"))
        fprintf(stderr, "[%d threads] allocation %llu: no error\n", threads, (unsigned long long)n);
    alloc_faults_fail_nth(0);
    int64_t live = alloc_faults_live();
    if (live != 0) {
        fprintf(stderr, "[%d threads] allocation %llu: %lld blocks left allocated\n", threads, (unsigned long long)n,
                (long long)live);
        ++problems;
    }
    return problems;
}

/* Sweeps scene `which` on `threads` workers from the first allocation of
 * phase `from` on (the ones before it are single-threaded whatever the
 * thread count, and swept on 1 thread). */
static void sweep(int which, int threads, phase from)
{
    static outputs refs[3]; /* the first reference of each scene, which every thread count must give */
    const scene_case *sc = &scenes[which];
    outputs mine;
    uint64_t marks[PHASE_COUNT];
    reference(threads, sc, &mine, marks);
    outputs *ref = &refs[which];
    if (!ref->img) {
        *ref = mine;
    } else {
        assert_true(same(mine.img, ref->img, ref->n));
        assert_true(same(mine.fwd, ref->fwd, ref->n));
        assert_true(same(mine.grad, ref->grad, ref->gn));
        outputs_free(&mine);
    }
    uint64_t total = marks[PHASE_COUNT - 1];
    printf("alloc sweep, scene %c, %d thread%s: %llu allocation points (", 'a' + which, threads,
           threads == 1 ? "" : "s", (unsigned long long)total);
    for (int p = 0; p < PHASE_COUNT; ++p)
        printf("%s%s %llu", p ? ", " : "", phase_names[p], (unsigned long long)(marks[p] - (p ? marks[p - 1] : 0)));
    printf(")\n");
    uint64_t first = from > 0 ? marks[from - 1] + 1 : 1;
    /* PN_SWEEP_FROM=N starts at N instead, to rerun from a failure */
    const char *env = getenv("PN_SWEEP_FROM");
    if (env) first = strtoull(env, NULL, 10);
    double t0 = clock_seconds();
    int problems = 0;
    unsigned failed[PHASE_COUNT + 1] = {0};
    for (uint64_t n = first; n <= total; ++n) problems += sweep_one(threads, sc, n, ref, failed);
    printf("alloc sweep, scene %c, %d thread%s: allocations %llu..%llu swept in %.1f s, %d problems; out of memory in",
           'a' + which, threads, threads == 1 ? "" : "s", (unsigned long long)first, (unsigned long long)total,
           clock_seconds() - t0, problems);
    for (int p = 0; p < PHASE_COUNT; ++p) printf("%s %s %u", p ? "," : "", phase_names[p], failed[p]);
    printf("; no error (a failure the library got around) %u\n", failed[PHASE_COUNT]);
    fflush(stdout);
    assert_int_equal(problems, 0);
}

static void test_scene_a_1_thread(void **state)
{
    (void)state;
    sweep(0, 1, PHASE_CONTEXT);
}

static void test_scene_a_2_threads(void **state)
{
    (void)state;
#ifdef PN_UNDER_SANITIZER
    skip();
#endif
    sweep(0, 2, PHASE_RENDER);
}

static void test_scene_b_1_thread(void **state)
{
    (void)state;
    sweep(1, 1, PHASE_CONTEXT);
}

static void test_scene_b_2_threads(void **state)
{
    (void)state;
#ifdef PN_UNDER_SANITIZER
    skip();
#endif
    sweep(1, 2, PHASE_RENDER);
}

static void test_scene_c_1_thread(void **state)
{
    (void)state;
    sweep(2, 1, PHASE_CONTEXT);
}

static void test_scene_c_2_threads(void **state)
{
    (void)state;
#ifdef PN_UNDER_SANITIZER
    skip();
#endif
    sweep(2, 2, PHASE_RENDER);
}

/* Writes `size` bytes to `path`; false on failure. */
static bool write_file(const char *path, const void *data, size_t size)
{
    FILE *f = fopen(path, "wb");
    if (!f) return false;
    bool ok = fwrite(data, 1, size, f) == size;
    return fclose(f) == 0 && ok;
}

/* An octahedron (6 vertices, 8 faces, with uv) in Mitsuba's serialized
 * format, version 4 (header, then one zlib stream: flags, counts, float
 * positions, uv, indices). */
static bool write_serialized(const char *path)
{
    static const float pos[18] = {1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1};
    static const uint32_t tri[24] = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
    unsigned char raw[512], file[600];
    /* flags: uv (0x0002), single-precision (0x1000); then the name, here empty */
    const uint32_t flags = 0x1002u;
    size_t n = 0;
    memcpy(raw + n, &flags, 4);
    n += 4;
    raw[n++] = '\0';
    const uint64_t counts[2] = {6, 8};
    memcpy(raw + n, counts, sizeof counts);
    n += sizeof counts;
    memcpy(raw + n, pos, sizeof pos);
    n += sizeof pos;
    for (int i = 0; i < 6; ++i) {
        const float uv[2] = {0.5f + 0.5f * pos[3 * i], 0.5f + 0.5f * pos[3 * i + 1]};
        memcpy(raw + n, uv, sizeof uv);
        n += sizeof uv;
    }
    memcpy(raw + n, tri, sizeof tri);
    n += sizeof tri;
    file[0] = 0x1C;
    file[1] = 0x04;
    file[2] = 4;
    file[3] = 0;
    uLongf clen = sizeof file - 4;
    if (compress2(file + 4, &clen, raw, n, 6) != Z_OK) return false;
    return write_file(path, file, 4 + clen);
}

/* scene_b's images, written before any sweep (a 4x2 PNG texture and an
 * 8x4 EXR environment), and scene c's files. */
static int write_images(void **state)
{
    (void)state;
    const char *dir = getenv("PN_TMP_DIR");
    if (!dir) dir = "/tmp";
    snprintf(tex_path, sizeof tex_path, "%s/pn_alloc_sweep_%ld_tex.png", dir, (long)getpid());
    snprintf(env_path, sizeof env_path, "%s/pn_alloc_sweep_%ld_env.exr", dir, (long)getpid());
    /* scene c's include and mesh are found beside its main file */
    snprintf(c_main_path, sizeof c_main_path, "%s/pn_alloc_sweep_%ld_c/c_main.xml", dir, (long)getpid());
    snprintf(c_parts_path, sizeof c_parts_path, "%s/pn_alloc_sweep_%ld_c/c_parts.xml", dir, (long)getpid());
    snprintf(c_mesh_path, sizeof c_mesh_path, "%s/pn_alloc_sweep_%ld_c/c_mesh.serialized", dir, (long)getpid());
    char c_dir[512];
    snprintf(c_dir, sizeof c_dir, "%s/pn_alloc_sweep_%ld_c", dir, (long)getpid());
    if (mkdir(c_dir, 0700) != 0 || !write_file(c_main_path, scene_c_main, strlen(scene_c_main)) ||
        !write_file(c_parts_path, scene_c_parts, strlen(scene_c_parts)) || !write_serialized(c_mesh_path))
        return -1;
    float tex[4 * 2 * 3], env[8 * 4 * 3];
    for (size_t i = 0; i < sizeof tex / sizeof tex[0]; ++i) tex[i] = (float)((i * 7u) % 11u) / 10.0f;
    for (size_t i = 0; i < sizeof env / sizeof env[0]; ++i) env[i] = 0.2f + (float)((i * 5u) % 13u) / 6.0f;
    pn_context *ctx = NULL;
    if (pn_context_create(1, &ctx) != PN_OK) return -1;
    int ok = pn_image_write(ctx, tex_path, 4, 2, 3, tex) == PN_OK &&
             pn_image_write(ctx, env_path, 8, 4, 3, env) == PN_OK;
    pn_context_destroy(ctx);
    return ok ? 0 : -1;
}

static int remove_images(void **state)
{
    (void)state;
    remove(tex_path);
    remove(env_path);
    remove(c_main_path);
    remove(c_parts_path);
    remove(c_mesh_path);
    char c_dir[512];
    snprintf(c_dir, sizeof c_dir, "%s", c_main_path);
    char *slash = strrchr(c_dir, '/');
    if (slash) {
        *slash = '\0';
        rmdir(c_dir);
    }
    return 0;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_scene_a_1_thread),
        cmocka_unit_test(test_scene_a_2_threads),
        cmocka_unit_test(test_scene_b_1_thread),
        cmocka_unit_test(test_scene_b_2_threads),
        cmocka_unit_test(test_scene_c_1_thread),
        cmocka_unit_test(test_scene_c_2_threads),
    };
    /* PN_SWEEP_ONLY=test_scene_b_1_thread (a pattern): run only those */
    if (getenv("PN_SWEEP_ONLY")) cmocka_set_test_filter(getenv("PN_SWEEP_ONLY"));
    return cmocka_run_group_tests(tests, write_images, remove_images);
}
