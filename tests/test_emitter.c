/* Emitters: chi-square tests of every sampler against its own pdf function,
 * irradiance from a rectangle light against the polygon (Lambert) formula,
 * the envmap's lat-long conventions and integral, and closed forms for the
 * delta lights. Scenes are built in code. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "chi2.h"
#include "emitters/emitter.h"
#include "emitters/kinds.h"
#include "io/loader.h"
#include "math/rng.h"

#define PI_D 3.14159265358979323846


static void test_gamma_q_known_values(void **state)
{
    (void)state;
    /* chi-square survival: dof 2 -> exp(-x/2) exactly; the tabulated 5% points
     * are 18.307 (dof 10) and 3.841 (dof 1). Tolerances: table rounding (4 digits). */
    assert_true(fabs(gamma_q(1.0, 3.0) - exp(-3.0)) < 1e-12);
    assert_true(fabs(gamma_q(5.0, 18.307 / 2.0) - 0.05) < 1e-4);
    assert_true(fabs(gamma_q(0.5, 3.841 / 2.0) - 0.05) < 1e-4);
}

/* ---- scene building ---------------------------------------------------- */
static void scene_init(scene *s) { memset(s, 0, sizeof *s); }

/* Quad c +- e1 +- e2 as two triangles; its geometric normal is along e1 x e2. */
static int32_t add_quad(scene *s, vec3 c, vec3 e1, vec3 e2, bool flip)
{
    int32_t i = scene_add_shape(s);
    assert_true(i >= 0);
    shape *sh = &s->shapes[i];
    sh->kind = SHAPE_MESH;
    sh->flip_normals = flip;
    sh->vertex_count = 4;
    sh->face_count = 2;
    sh->positions = malloc(sizeof(float) * 12);
    sh->faces = malloc(sizeof(uint32_t) * 6);
    assert_non_null(sh->positions);
    assert_non_null(sh->faces);
    vec3 p[4] = {v3_sub(v3_sub(c, e1), e2), v3_sub(v3_add(c, e1), e2), v3_add(v3_add(c, e1), e2),
                 v3_add(v3_sub(c, e1), e2)};
    for (int k = 0; k < 4; ++k) {
        sh->positions[3 * k] = p[k].x;
        sh->positions[3 * k + 1] = p[k].y;
        sh->positions[3 * k + 2] = p[k].z;
    }
    const uint32_t f[6] = {0, 1, 2, 0, 2, 3};
    memcpy(sh->faces, f, sizeof f);
    return i;
}

static int32_t add_sphere(scene *s, vec3 c, float r, bool flip)
{
    int32_t i = scene_add_shape(s);
    assert_true(i >= 0);
    shape *sh = &s->shapes[i];
    sh->kind = SHAPE_SPHERE;
    sh->center = c;
    sh->radius = r;
    sh->flip_normals = flip;
    return i;
}

static int32_t add_area_emitter(scene *s, int32_t shape_index, vec3 radiance)
{
    int32_t k = scene_add_emitter(s);
    assert_true(k >= 0);
    emitter *e = &s->emitters[k];
    emitter_set_defaults(e, EMITTER_AREA);
    e->shape = shape_index;
    e->radiance.value = radiance;
    s->shapes[shape_index].emitter = k;
    return k;
}

/* Rotation by angle (radians) about a unit axis (Rodrigues). */
static mat4 rotation(vec3 a, float angle)
{
    mat4 m = mat4_identity();
    float c = cosf(angle), s = sinf(angle), t = 1.0f - c;
    m.m[0][0] = t * a.x * a.x + c;
    m.m[0][1] = t * a.x * a.y - s * a.z;
    m.m[0][2] = t * a.x * a.z + s * a.y;
    m.m[1][0] = t * a.x * a.y + s * a.z;
    m.m[1][1] = t * a.y * a.y + c;
    m.m[1][2] = t * a.y * a.z - s * a.x;
    m.m[2][0] = t * a.x * a.z - s * a.y;
    m.m[2][1] = t * a.y * a.z + s * a.x;
    m.m[2][2] = t * a.z * a.z + c;
    return m;
}

#define ENV_W 16u
#define ENV_H 8u
#define SPOT_X 11u
#define SPOT_Y 2u

/* A 16x8 lat-long image: a smooth dim background, distinct per texel, with
 * one bright texel (SPOT_X, SPOT_Y). */
static int32_t add_env_texture(scene *s, bool uniform, vec3 uniform_value)
{
    int32_t i = scene_add_texture(s);
    assert_true(i >= 0);
    texture *t = &s->textures[i];
    t->width = ENV_W;
    t->height = ENV_H;
    t->uv_scale[0] = t->uv_scale[1] = 1.0f;
    t->data = malloc(sizeof(float) * 3 * ENV_W * ENV_H);
    assert_non_null(t->data);
    for (uint32_t y = 0; y < ENV_H; ++y)
        for (uint32_t x = 0; x < ENV_W; ++x) {
            float *p = t->data + 3 * (y * ENV_W + x);
            vec3 v = uniform ? uniform_value
                             : v3(0.1f + 0.05f * (float)x / ENV_W, 0.2f + 0.03f * (float)y, 0.05f + 0.01f * (float)((x * 7 + y * 3) % 5));
            if (!uniform && x == SPOT_X && y == SPOT_Y) v = v3(60.0f, 40.0f, 20.0f);
            p[0] = v.x;
            p[1] = v.y;
            p[2] = v.z;
        }
    return i;
}

static int32_t add_envmap(scene *s, int32_t tex, mat4 to_world, float scale)
{
    int32_t k = scene_add_emitter(s);
    assert_true(k >= 0);
    emitter *e = &s->emitters[k];
    emitter_set_defaults(e, EMITTER_ENVMAP);
    e->tex = tex;
    e->scale = scale;
    e->to_world = to_world;
    assert_true(mat4_inverse(to_world, &e->to_local));
    return k;
}

/* ---- analytic intersections the pdf integrals use ---------------------- */
typedef struct pdf_ctx {
    const scene *s;
    const emitter *e;
    vec3 ref;
    /* quad */
    vec3 c, e1, e2, n;
    /* sphere */
    vec3 center;
    float radius;
} pdf_ctx;

/* Solid-angle density of direction w from ref: ray-plane hit with the quad,
 * then the emitter's own pdf at that hit. */
static float quad_pdf(const pdf_ctx *q, vec3 w)
{
    double den = (double)v3_dot(w, q->n);
    if (den == 0.0) return 0.0f;
    double t = (double)v3_dot(v3_sub(q->c, q->ref), q->n) / den;
    if (!(t > 0.0)) return 0.0f;
    vec3 p = v3_fma(q->ref, w, (float)t);
    vec3 r = v3_sub(p, q->c);
    float a = v3_dot(r, q->e1) / v3_length2(q->e1), b = v3_dot(r, q->e2) / v3_length2(q->e2);
    if (fabsf(a) > 1.0f || fabsf(b) > 1.0f) return 0.0f;
    surface_hit h;
    memset(&h, 0, sizeof h);
    h.p = p;
    h.t = (float)t;
    h.ng = q->s->shapes[q->e->shape].flip_normals ? v3_neg(q->n) : q->n;
    h.ns = h.ng;
    h.shape = q->e->shape;
    return emitter_pdf_area_hit(q->s, q->e, q->ref, &h);
}

/* Nearest ray-sphere hit (double precision quadratic), then the emitter pdf. */
static float sphere_pdf(const pdf_ctx *q, vec3 w)
{
    double ox = (double)q->ref.x - (double)q->center.x, oy = (double)q->ref.y - (double)q->center.y,
           oz = (double)q->ref.z - (double)q->center.z;
    double b = ox * (double)w.x + oy * (double)w.y + oz * (double)w.z;
    double c = ox * ox + oy * oy + oz * oz - (double)q->radius * (double)q->radius;
    double disc = b * b - c;
    if (disc < 0.0) return 0.0f;
    double t = -b - sqrt(disc);
    if (!(t > 0.0)) t = -b + sqrt(disc);
    if (!(t > 0.0)) return 0.0f;
    vec3 p = v3_fma(q->ref, w, (float)t);
    vec3 n = v3_normalize(v3_sub(p, q->center));
    surface_hit h;
    memset(&h, 0, sizeof h);
    h.p = p;
    h.t = (float)t;
    h.ng = q->s->shapes[q->e->shape].flip_normals ? v3_neg(n) : n;
    h.ns = h.ng;
    h.shape = q->e->shape;
    return emitter_pdf_area_hit(q->s, q->e, q->ref, &h);
}

static float env_pdf(const pdf_ctx *q, vec3 w) { return emitter_pdf_env(q->s, q->e, w); }

typedef float (*pdf_fn)(const pdf_ctx *q, vec3 w);

/* ---- the chi-square test ------------------------------------------------ */
typedef struct chi2_setup {
    vec3 axis;      /* histogram pole */
    double cos_lo;  /* bins cover cos(theta) in [cos_lo, 1] about axis */
    int nc, np;     /* bins in cos(theta) and phi */
    int sub;        /* quadrature points per bin and dimension */
    bool sqrt_edge; /* pdf ~ 1/sqrt(cos - cos_lo) at cos_lo (a sphere's rim):
                     * integrate in t = sqrt(cos - cos_lo), where it is smooth */
    uint32_t n;     /* samples */
    uint64_t seed;
} chi2_setup;

/* Histograms emitter_sample_direction's directions over (cos theta, phi) about
 * an axis, with two extra bins: invalid samples and directions below cos_lo.
 * Expected counts integrate the pdf function over each bin (midpoint rule,
 * sub x sub points; invalid = what the integrals leave). Along the way every
 * sample's pdf is compared with the pdf function at the sampled point.
 * Returns the p-value; *valid_mass receives the integral of the pdf. */
static double chi2_run(const pdf_ctx *q, pdf_fn pdf, const chi2_setup *cs, double *valid_mass)
{
    frame f = frame_from_normal(v3_normalize(cs->axis));
    int nb = cs->nc * cs->np;
    double *obs = calloc((size_t)nb + 2, sizeof(double));
    double *expc = calloc((size_t)nb + 2, sizeof(double));
    assert_non_null(obs);
    assert_non_null(expc);
    double dc = (1.0 - cs->cos_lo) / cs->nc, dp = 2.0 * (double)PN_PI / cs->np;
    rng r = rng_make(cs->seed, 1, 2, 3);
    uint32_t pdf_mismatch = 0;
    for (uint32_t i = 0; i < cs->n; ++i) {
        vec2 u = v2(rng_next_float(&r), rng_next_float(&r));
        emitter_sample es;
        if (!emitter_sample_direction(q->s, q->e, q->ref, u, &es)) {
            /* invalid samples report pdf 0 and weight 0 (header contract) */
            assert_true(es.pdf == 0.0f && v3_is_zero(es.weight));
            obs[nb] += 1.0;
            continue;
        }
        /* the sampled pdf against the pdf function at the sampled point;
         * cond is the factor the pdf divides by (cos at the light, or the
         * envmap's local sin(theta)), whose float error (~1e-7 absolute)
         * grows relative as it goes to zero */
        float p_fn, cond;
        if (q->e->kind == EMITTER_AREA) {
            surface_hit h;
            memset(&h, 0, sizeof h);
            h.p = es.p;
            h.ng = h.ns = es.n;
            h.shape = q->e->shape;
            p_fn = emitter_pdf_area_hit(q->s, q->e, q->ref, &h);
            cond = -v3_dot(es.n, es.wi);
        } else {
            p_fn = emitter_pdf_env(q->s, q->e, es.wi);
            vec3 v = v3_normalize(mat4_vector(q->e->to_local, es.wi));
            cond = q->e->kind == EMITTER_ENVMAP ? sqrtf(v.x * v.x + v.z * v.z) : 1.0f;
        }
        /* relative 1e-4 (plus the conditioning above): both are float formulas
         * of the same density; a different cell or a missing Jacobian would be
         * off by far more */
        if (!(fabsf(p_fn - es.pdf) <= (1e-4f + 1e-6f / cond) * es.pdf)) {
            ++pdf_mismatch;
            print_message("  pdf mismatch: sampled %g, pdf function %g\n", (double)es.pdf, (double)p_fn);
        }
        vec3 l = frame_to_local(f, es.wi);
        double c = (double)l.z;
        /* float directions may graze a setup's cos_lo from below by rounding
         * (1e-5); they belong to the first bin */
        if (c < cs->cos_lo - 1e-5) {
            obs[nb + 1] += 1.0;
            continue;
        }
        int ic = (int)((c - cs->cos_lo) / dc);
        if (ic >= cs->nc) ic = cs->nc - 1;
        if (ic < 0) ic = 0;
        double phi = atan2((double)l.y, (double)l.x);
        if (phi < 0.0) phi += 2.0 * (double)PN_PI;
        int ip = (int)(phi / dp);
        if (ip >= cs->np) ip = cs->np - 1;
        obs[ic * cs->np + ip] += 1.0;
    }
    /* a handful of samples may sit within rounding of a cell edge, where the
     * direction's re-derived uv falls in the neighbour cell */
    assert_true(pdf_mismatch <= cs->n / 100000u);

    double total = 0.0;
    for (int ic = 0; ic < cs->nc; ++ic)
        for (int ip = 0; ip < cs->np; ++ip) {
            double acc = 0.0;
            for (int a = 0; a < cs->sub; ++a)
                for (int b = 0; b < cs->sub; ++b) {
                    double c, jac; /* jac: dc per unit of the quadrature variable */
                    if (cs->sqrt_edge) {
                        double ta = sqrt(dc * ic), tb = sqrt(dc * (ic + 1));
                        double t = ta + (tb - ta) * (a + 0.5) / cs->sub;
                        c = cs->cos_lo + t * t;
                        jac = 2.0 * t * (tb - ta) / dc;
                    } else {
                        c = cs->cos_lo + dc * (ic + (a + 0.5) / cs->sub);
                        jac = 1.0;
                    }
                    double phi = dp * (ip + (b + 0.5) / cs->sub);
                    double st = sqrt(fmax(0.0, 1.0 - c * c));
                    vec3 w = frame_to_world(f, v3((float)(st * cos(phi)), (float)(st * sin(phi)), (float)c));
                    acc += (double)pdf(q, v3_normalize(w)) * jac;
                }
            double m = acc * dc * dp / ((double)cs->sub * cs->sub);
            expc[ic * cs->np + ip] = m * cs->n;
            total += m;
        }
    *valid_mass = total;
    expc[nb] = fmax(0.0, 1.0 - total) * cs->n;
    expc[nb + 1] = 0.0; /* setups put cos_lo below the emitter's extent */

    int dof;
    double stat = chi2_pooled(obs, expc, (size_t)nb + 2, &dof);
    free(obs);
    free(expc);
    double p = gamma_q(0.5 * dof, 0.5 * stat);
    print_message("  chi2 = %.1f, dof = %d, p = %.4f, pdf mismatches = %u\n", stat, dof, p, pdf_mismatch);
    return p;
}

/* Significance 1%: a correct sampler fails with that chance for a random seed;
 * the seeds are fixed, and a wrong pdf (a missing Jacobian, a mirrored axis, a
 * half-texel shift) gives p << 1e-6 at these sample counts. */
#define CHI2_ALPHA 0.01

static void test_chi2_area_quad(void **state)
{
    (void)state;
    scene s;
    scene_init(&s);
    /* a tilted 1.2 x 0.8 rectangle facing the origin; the origin is off its axis */
    vec3 c = v3(0.4f, -0.3f, 2.0f);
    vec3 e1 = v3(0.6f, 0.0f, 0.0f);
    vec3 e2 = v3_scale(v3_normalize(v3(0.0f, -1.0f, 0.35f)), 0.4f);
    int32_t sh = add_quad(&s, c, e1, e2, false);
    int32_t k = add_area_emitter(&s, sh, v3(2.0f, 3.0f, 4.0f));
    assert_true(emitter_commit(&s, &s.emitters[k]));
    pdf_ctx q;
    memset(&q, 0, sizeof q);
    q.s = &s;
    q.e = &s.emitters[k];
    q.ref = v3(0.0f, 0.0f, 0.0f);
    q.c = c;
    q.e1 = e1;
    q.e2 = e2;
    q.n = v3_normalize(v3_cross(e1, e2));
    assert_true(v3_dot(q.n, v3_sub(q.ref, c)) > 0.0f); /* the front faces ref */
    chi2_setup cs;
    cs.axis = v3_sub(c, q.ref);
    /* the cone through the corners contains the convex quad */
    double cmin = 1.0;
    vec3 ax = v3_normalize(cs.axis);
    for (int i = 0; i < 4; ++i) {
        vec3 p = v3_add(v3_add(c, v3_scale(e1, (i & 1) ? 1.0f : -1.0f)), v3_scale(e2, (i & 2) ? 1.0f : -1.0f));
        cmin = fmin(cmin, (double)v3_dot(ax, v3_normalize(v3_sub(p, q.ref))));
    }
    cs.cos_lo = cmin - 0.2 * (1.0 - cmin);
    cs.nc = 16;
    cs.np = 32;
    cs.sub = 24;
    cs.sqrt_edge = false;
    cs.n = 300000;
    cs.seed = 11;
    double mass;
    double p = chi2_run(&q, quad_pdf, &cs, &mass);
    /* every direction of the sampler hits the quad from the front: the pdf
     * integrates to 1 (up to the midpoint rule at the quad's edges, ~1e-3) */
    assert_true(fabs(mass - 1.0) < 3e-3);
    assert_true(p > CHI2_ALPHA);
    scene_clear(&s);
}

static void test_chi2_area_sphere(void **state)
{
    (void)state;
    scene s;
    scene_init(&s);
    vec3 c = v3(0.5f, 1.0f, -0.5f);
    float r = 0.7f;
    int32_t sh = add_sphere(&s, c, r, false);
    int32_t k = add_area_emitter(&s, sh, v3(1.0f, 1.0f, 1.0f));
    assert_true(emitter_commit(&s, &s.emitters[k]));
    pdf_ctx q;
    memset(&q, 0, sizeof q);
    q.s = &s;
    q.e = &s.emitters[k];
    q.ref = v3(-0.8f, -0.4f, 0.6f);
    q.center = c;
    q.radius = r;
    float dist = v3_length(v3_sub(c, q.ref));
    chi2_setup cs;
    cs.axis = v3_sub(c, q.ref);
    double cos_max = sqrt(1.0 - (double)(r * r) / (double)(dist * dist));
    /* the bins end exactly at the silhouette, where the pdf blows up */
    cs.cos_lo = cos_max;
    cs.sqrt_edge = true;
    cs.nc = 16;
    cs.np = 32;
    cs.sub = 24;
    cs.n = 300000;
    cs.seed = 12;
    double mass;
    double p = chi2_run(&q, sphere_pdf, &cs, &mass);
    /* uniform area sampling keeps the samples on the cap visible from ref:
     * its area fraction is (1 - r / dist) / 2; midpoint-rule error ~1e-3 */
    double visible = 0.5 * (1.0 - (double)r / (double)dist);
    assert_true(fabs(mass - visible) < 3e-3);
    assert_true(p > CHI2_ALPHA);
    scene_clear(&s);
}

/* The sphere light seen from inside with flipped normals (a luminous dome):
 * every sample is valid, and the sampled pdf matches the pdf function. */
static void test_area_sphere_inside_flipped(void **state)
{
    (void)state;
    scene s;
    scene_init(&s);
    int32_t sh = add_sphere(&s, v3(0.0f, 0.0f, 0.0f), 2.0f, true);
    int32_t k = add_area_emitter(&s, sh, v3(1.5f, 1.5f, 1.5f));
    assert_true(emitter_commit(&s, &s.emitters[k]));
    pdf_ctx q;
    memset(&q, 0, sizeof q);
    q.s = &s;
    q.e = &s.emitters[k];
    q.ref = v3(0.3f, -0.5f, 0.9f);
    q.center = v3(0.0f, 0.0f, 0.0f);
    q.radius = 2.0f;
    chi2_setup cs;
    cs.axis = v3(0.2f, 1.0f, 0.1f);
    cs.cos_lo = -1.0;
    cs.nc = 16;
    cs.np = 32;
    cs.sub = 8;
    cs.n = 200000;
    cs.sqrt_edge = false;
    cs.seed = 13;
    double mass;
    double p = chi2_run(&q, sphere_pdf, &cs, &mass);
    /* smooth pdf over the whole sphere: the midpoint rule is accurate to ~1e-4 */
    assert_true(fabs(mass - 1.0) < 1e-3);
    assert_true(p > CHI2_ALPHA);
    /* Mean weight is the integral of the radiance over the sphere: 4 pi L,
     * the radiance is constant so every weight is L / pdf and the estimate
     * checks the Jacobian; 4 standard errors. */
    rng r = rng_make(5, 0, 0, 0);
    double sum = 0.0, sum2 = 0.0;
    const uint32_t n = 50000;
    for (uint32_t i = 0; i < n; ++i) {
        emitter_sample es;
        vec2 u = v2(rng_next_float(&r), rng_next_float(&r));
        assert_true(emitter_sample_direction(&s, q.e, q.ref, u, &es));
        double w = (double)es.weight.x;
        sum += w;
        sum2 += w * w;
    }
    double mean = sum / n, se = sqrt(fmax(0.0, sum2 / n - mean * mean) / n);
    assert_true(fabs(mean - 4.0 * PI_D * 1.5) < 4.0 * se + 1e-9);
    scene_clear(&s);
}

static void test_chi2_envmap(void **state)
{
    (void)state;
    scene s;
    scene_init(&s);
    int32_t tex = add_env_texture(&s, false, v3s(0.0f));
    mat4 rot = mat4_mul(rotation(v3(0.0f, 1.0f, 0.0f), 1.2f), rotation(v3(1.0f, 0.0f, 0.0f), 0.7f));
    int32_t k = add_envmap(&s, tex, rot, 1.7f);
    assert_true(emitter_commit(&s, &s.emitters[k]));
    pdf_ctx q;
    memset(&q, 0, sizeof q);
    q.s = &s;
    q.e = &s.emitters[k];
    q.ref = v3(1.0f, 2.0f, 3.0f);
    chi2_setup cs;
    cs.axis = v3(0.3f, 0.8f, 0.5f);
    cs.cos_lo = -1.0;
    cs.nc = 20;
    cs.np = 40;
    cs.sub = 24;
    cs.n = 400000;
    cs.sqrt_edge = false;
    cs.seed = 14;
    double mass;
    double p = chi2_run(&q, env_pdf, &cs, &mass);
    /* the density is piecewise constant in uv with a 1/sin(theta) blow-up at
     * the poles; the midpoint rule gets its integral to ~1e-3 */
    assert_true(fabs(mass - 1.0) < 3e-3);
    assert_true(p > CHI2_ALPHA);
    scene_clear(&s);
}

static void test_chi2_constant(void **state)
{
    (void)state;
    scene s;
    scene_init(&s);
    int32_t k = scene_add_emitter(&s);
    emitter_set_defaults(&s.emitters[k], EMITTER_CONSTANT);
    s.emitters[k].radiance.value = v3(0.5f, 1.0f, 2.0f);
    assert_true(emitter_commit(&s, &s.emitters[k]));
    pdf_ctx q;
    memset(&q, 0, sizeof q);
    q.s = &s;
    q.e = &s.emitters[k];
    q.ref = v3(0.0f, 0.0f, 0.0f);
    chi2_setup cs;
    cs.axis = v3(1.0f, -0.4f, 0.2f);
    cs.cos_lo = -1.0;
    cs.nc = 10;
    cs.np = 20;
    cs.sub = 2;
    cs.n = 100000;
    cs.sqrt_edge = false;
    cs.seed = 15;
    double mass;
    double p = chi2_run(&q, env_pdf, &cs, &mass);
    assert_true(fabs(mass - 1.0) < 1e-5); /* constant pdf: exact up to rounding */
    assert_true(p > CHI2_ALPHA);
    /* weight = L / (1 / 4 pi) and eval = L exactly (float products) */
    emitter_sample es;
    assert_true(emitter_sample_direction(&s, q.e, q.ref, v2(0.3f, 0.6f), &es));
    assert_true(fabsf(es.weight.z - 2.0f * 4.0f * PN_PI) < 1e-5f);
    assert_true(fabsf(es.pdf - PN_INV_4PI) < 1e-8f);
    assert_true(isinf(es.dist) && !es.delta);
    vec3 l = emitter_eval_env(&s, q.e, v3(0.0f, 0.0f, 1.0f));
    assert_true(l.x == 0.5f && l.y == 1.0f && l.z == 2.0f);
    scene_clear(&s);
}

/* ---- irradiance from a rectangle light ---------------------------------- */
/* Lambert's polygon formula: E = L / 2 * |sum_i angle(v_i, v_i+1) * (n . unit(v_i x v_i+1))|
 * with v_i the unit directions from x to the vertices (polygon above the horizon). */
static double polygon_irradiance(const vec3 *p, int n, vec3 x, vec3 nrm, double radiance)
{
    double sum = 0.0;
    for (int i = 0; i < n; ++i) {
        vec3 a = v3_normalize(v3_sub(p[i], x)), b = v3_normalize(v3_sub(p[(i + 1) % n], x));
        double ang = acos(fmax(-1.0, fmin(1.0, (double)v3_dot(a, b))));
        sum += ang * (double)v3_dot(nrm, v3_normalize(v3_cross(a, b)));
    }
    return 0.5 * radiance * fabs(sum);
}

/* Form factor from a differential area to a parallel a x b rectangle with one
 * corner straight above it at height h (the standard catalogue entry), with
 * X = a/h, Y = b/h:
 * F = 1/(2 pi) [X/sqrt(1+X^2) atan(Y/sqrt(1+X^2)) + Y/sqrt(1+Y^2) atan(X/sqrt(1+Y^2))]. */
static double corner_form_factor(double a, double b, double h)
{
    double x = a / h, y = b / h;
    double sx = sqrt(1.0 + x * x), sy = sqrt(1.0 + y * y);
    return (x / sx * atan(y / sx) + y / sy * atan(x / sy)) / (2.0 * PI_D);
}

/* Monte Carlo E = mean(weight . cos) with emitter sampling, against a closed form. */
static void check_irradiance(const scene *s, const emitter *e, vec3 x, vec3 nrm, double expected, uint64_t seed)
{
    rng r = rng_make(seed, 7, 7, 7);
    const uint32_t n = 200000;
    double sum = 0.0, sum2 = 0.0;
    for (uint32_t i = 0; i < n; ++i) {
        emitter_sample es;
        vec2 u = v2(rng_next_float(&r), rng_next_float(&r));
        double v = 0.0;
        if (emitter_sample_direction(s, e, x, u, &es)) v = (double)es.weight.x * fmax(0.0, (double)v3_dot(es.wi, nrm));
        sum += v;
        sum2 += v * v;
    }
    double mean = sum / n, se = sqrt(fmax(0.0, sum2 / n - mean * mean) / n);
    print_message("  E = %.6f +- %.6f, closed form %.6f\n", mean, se, expected);
    /* 4 standard errors: a correct estimator fails 6e-5 of the time */
    assert_true(fabs(mean - expected) < 4.0 * se);
    /* and the estimate is informative: se well below the value */
    assert_true(se < 0.01 * expected);
}

static void test_irradiance_rectangle(void **state)
{
    (void)state;
    const double radiance = 3.0, a = 0.75, h = 1.3;
    scene s;
    scene_init(&s);
    /* square of side 2a centred above the origin, facing down (e1 x e2 = -z) */
    vec3 c = v3(0.0f, 0.0f, (float)h);
    vec3 e1 = v3((float)a, 0.0f, 0.0f), e2 = v3(0.0f, (float)-a, 0.0f);
    int32_t sh = add_quad(&s, c, e1, e2, false);
    int32_t k = add_area_emitter(&s, sh, v3s((float)radiance));
    assert_true(emitter_commit(&s, &s.emitters[k]));
    vec3 verts[4] = {v3((float)-a, (float)a, (float)h), v3((float)a, (float)a, (float)h),
                     v3((float)a, (float)-a, (float)h), v3((float)-a, (float)-a, (float)h)};
    double e_poly = polygon_irradiance(verts, 4, v3s(0.0f), v3(0.0f, 0.0f, 1.0f), radiance);
    /* four corner rectangles a x a: E = pi L F */
    double e_ff = PI_D * radiance * 4.0 * corner_form_factor(a, a, h);
    /* two exact formulas; float vertex rounding only (1e-6) */
    assert_true(fabs(e_poly - e_ff) < 1e-5 * e_ff);
    check_irradiance(&s, &s.emitters[k], v3s(0.0f), v3(0.0f, 0.0f, 1.0f), e_poly, 21);

    /* a tilted receiver off the light's axis: only the polygon formula */
    vec3 x = v3(0.5f, -0.2f, 0.1f), nrm = v3_normalize(v3(0.2f, 0.3f, 1.0f));
    double e_off = polygon_irradiance(verts, 4, x, nrm, radiance);
    check_irradiance(&s, &s.emitters[k], x, nrm, e_off, 22);
    scene_clear(&s);
}

/* A textured quad light: a 2x2 nearest-filtered radiance texture over the
 * quad's (0,0)..(1,1) texcoords. The sampler must look the texture up at the
 * sampled point's uv: its irradiance is the sum over the four texel
 * sub-rectangles of texel radiance x polygon formula. */
static void test_irradiance_textured_rectangle(void **state)
{
    (void)state;
    scene s;
    scene_init(&s);
    vec3 c = v3(0.2f, 0.1f, 1.0f), e1 = v3(0.6f, 0.0f, 0.0f), e2 = v3(0.0f, -0.5f, 0.0f);
    int32_t sh = add_quad(&s, c, e1, e2, false);
    shape *q = &s.shapes[sh];
    q->texcoords = malloc(sizeof(float) * 8);
    assert_non_null(q->texcoords);
    const float tc[8] = {0, 0, 1, 0, 1, 1, 0, 1}; /* vertex k at c + (+-e1) + (+-e2), see add_quad */
    memcpy(q->texcoords, tc, sizeof tc);
    int32_t ti = scene_add_texture(&s);
    texture *t = &s.textures[ti];
    t->width = t->height = 2;
    t->filter = TEX_FILTER_NEAREST;
    t->wrap = TEX_WRAP_CLAMP;
    t->uv_scale[0] = t->uv_scale[1] = 1.0f;
    t->data = malloc(sizeof(float) * 12);
    assert_non_null(t->data);
    const float texels[12] = {1, 1, 1, 4, 4, 4, 2, 2, 2, 8, 8, 8}; /* row 0: 1, 4; row 1: 2, 8 */
    memcpy(t->data, texels, sizeof texels);
    int32_t k = add_area_emitter(&s, sh, v3s(0.0f));
    s.emitters[k].radiance.tex = ti;
    assert_true(emitter_commit(&s, &s.emitters[k]));
    /* uv (a, b) in [0,1]^2 maps to c + (2a - 1) e1 + (2b - 1) e2; texel (i, j)
     * covers a in [i/2, (i+1)/2], b in [j/2, (j+1)/2] (row j = v) */
    double expected = 0.0;
    vec3 x = v3(0.0f, 0.0f, 0.0f), nrm = v3(0.0f, 0.0f, 1.0f);
    for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i) {
            vec3 corner[4];
            const float a[4] = {0.5f * (float)i, 0.5f * (float)(i + 1), 0.5f * (float)(i + 1), 0.5f * (float)i};
            const float b[4] = {0.5f * (float)j, 0.5f * (float)j, 0.5f * (float)(j + 1), 0.5f * (float)(j + 1)};
            for (int m = 0; m < 4; ++m)
                corner[m] = v3_add(c, v3_add(v3_scale(e1, 2.0f * a[m] - 1.0f), v3_scale(e2, 2.0f * b[m] - 1.0f)));
            expected += polygon_irradiance(corner, 4, x, nrm, (double)texels[3 * (2 * j + i)]);
        }
    check_irradiance(&s, &s.emitters[k], x, nrm, expected, 23);
    /* eval at a hit reads the texture at the hit's uv, front side only */
    surface_hit h;
    memset(&h, 0, sizeof h);
    h.p = c;
    h.ng = h.ns = v3(0.0f, 0.0f, -1.0f);
    h.uv = v2(0.75f, 0.25f);
    h.shape = sh;
    vec3 l = emitter_eval_area(&s, &s.emitters[k], &h, v3(0.0f, 0.0f, -1.0f));
    assert_true(l.x == 4.0f && l.z == 4.0f);
    scene_clear(&s);
}

/* ---- envmap conventions ------------------------------------------------- */
/* Reference bilinear lookup written from Mitsuba's description: texel (i, j)
 * sits at u = (i + 0.5) / W (periodic) and v = j / (H - 1). */
static vec3 ref_lookup(const texture *t, double u, double v)
{
    double tx = u * t->width - 0.5;
    tx = tx - floor(tx / t->width) * t->width;
    int i0 = (int)floor(tx);
    double fx = tx - i0;
    int i1 = (i0 + 1) % (int)t->width;
    double ty = v * (t->height - 1);
    int j0 = (int)floor(ty);
    if (j0 > (int)t->height - 2) j0 = (int)t->height - 2;
    double fy = ty - j0;
    vec3 r;
    float *out[3] = {&r.x, &r.y, &r.z};
    for (int ch = 0; ch < 3; ++ch) {
        double v00 = t->data[3 * (j0 * (int)t->width + i0) + ch], v10 = t->data[3 * (j0 * (int)t->width + i1) + ch];
        double v01 = t->data[3 * ((j0 + 1) * (int)t->width + i0) + ch],
               v11 = t->data[3 * ((j0 + 1) * (int)t->width + i1) + ch];
        *out[ch] = (float)((1 - fy) * ((1 - fx) * v00 + fx * v10) + fy * ((1 - fx) * v01 + fx * v11));
    }
    return r;
}

static vec3 texel_value(const texture *t, uint32_t x, uint32_t y)
{
    const float *p = t->data + 3 * (y * t->width + x);
    return v3(p[0], p[1], p[2]);
}

static bool close_rel(vec3 a, vec3 b, float tol)
{
    return fabsf(a.x - b.x) <= tol * fmaxf(fabsf(b.x), 1e-6f) && fabsf(a.y - b.y) <= tol * fmaxf(fabsf(b.y), 1e-6f) &&
           fabsf(a.z - b.z) <= tol * fmaxf(fabsf(b.z), 1e-6f);
}

static vec3 avg4(vec3 a, vec3 b, vec3 c, vec3 d) { return v3_scale(v3_add(v3_add(a, b), v3_add(c, d)), 0.25f); }

static void test_envmap_mapping(void **state)
{
    (void)state;
    /* direction -> uv -> direction, all over the sphere: exact to 1e-5 */
    rng r = rng_make(31, 0, 0, 0);
    for (int i = 0; i < 10000; ++i) {
        vec2 u = v2(rng_next_float(&r), rng_next_float(&r));
        float z = 1.0f - 2.0f * u.y, rr = safe_sqrtf(1.0f - z * z), phi = 2.0f * PN_PI * u.x;
        vec3 d = v3(rr * cosf(phi), rr * sinf(phi), z);
        vec2 uv = envmap_direction_to_uv(d);
        assert_true(uv.x >= 0.0f && uv.x < 1.0f && uv.y >= 0.0f && uv.y <= 1.0f);
        vec3 back = envmap_uv_to_direction(uv);
        assert_true(v3_length(v3_sub(back, d)) < 1e-5f);
    }
    /* Mitsuba's axes: +y is v = 0 (the top row), -z is u = 0, +x is u = 1/4,
     * +z is u = 1/2; exact float results up to atan2/acos rounding (1e-6) */
    vec2 uv = envmap_direction_to_uv(v3(0.0f, 0.0f, -1.0f));
    assert_true(fabsf(uv.x) < 1e-6f && fabsf(uv.y - 0.5f) < 1e-6f);
    uv = envmap_direction_to_uv(v3(1.0f, 0.0f, 0.0f));
    assert_true(fabsf(uv.x - 0.25f) < 1e-6f);
    uv = envmap_direction_to_uv(v3(0.0f, 0.0f, 1.0f));
    assert_true(fabsf(uv.x - 0.5f) < 1e-6f);
    uv = envmap_direction_to_uv(v3(-1.0f, 0.0f, 0.0f));
    assert_true(fabsf(uv.x - 0.75f) < 1e-6f);
    uv = envmap_direction_to_uv(v3(0.0f, 1.0f, 0.0f));
    assert_true(fabsf(uv.y) < 1e-6f);
    uv = envmap_direction_to_uv(v3(0.0f, -1.0f, 0.0f));
    assert_true(fabsf(uv.y - 1.0f) < 1e-6f);
}

static void test_envmap_eval(void **state)
{
    (void)state;
    scene s;
    scene_init(&s);
    int32_t tex = add_env_texture(&s, false, v3s(0.0f));
    int32_t k = add_envmap(&s, tex, mat4_identity(), 2.0f);
    int32_t tc = add_env_texture(&s, true, v3(0.3f, 0.6f, 0.9f));
    int32_t kc = add_envmap(&s, tc, rotation(v3(0.0f, 0.0f, 1.0f), 0.4f), 1.5f);
    assert_true(emitter_commit(&s, &s.emitters[k]));
    assert_true(emitter_commit(&s, &s.emitters[kc]));
    const texture *t = &s.textures[tex];
    const emitter *e = &s.emitters[k];
    /* Horizon points between texel centres: the bilinear value is the mean of
     * four texels (rounding of float weights only, 1e-5):
     * +z: u = 1/2 -> x = 7.5, v = 1/2 -> y = 3.5 */
    vec3 l = emitter_eval_env(&s, e, v3(0.0f, 0.0f, 1.0f));
    vec3 want = v3_scale(avg4(texel_value(t, 7, 3), texel_value(t, 8, 3), texel_value(t, 7, 4), texel_value(t, 8, 4)), 2.0f);
    assert_true(close_rel(l, want, 1e-5f));
    /* -z: u = 0 -> x = -0.5, between the last and the first column */
    l = emitter_eval_env(&s, e, v3(0.0f, 0.0f, -1.0f));
    want = v3_scale(avg4(texel_value(t, 15, 3), texel_value(t, 0, 3), texel_value(t, 15, 4), texel_value(t, 0, 4)), 2.0f);
    assert_true(close_rel(l, want, 1e-5f));
    /* arbitrary directions against the reference lookup (float vs double
     * arithmetic on a 60:0.1 contrast: 1e-4) */
    rng r = rng_make(32, 0, 0, 0);
    for (int i = 0; i < 2000; ++i) {
        vec2 uv = v2(rng_next_float(&r), rng_next_float(&r));
        vec3 d = envmap_uv_to_direction(uv);
        vec2 uv2 = envmap_direction_to_uv(d);
        vec3 got = emitter_eval_env(&s, e, d);
        vec3 ref = v3_scale(ref_lookup(t, (double)uv2.x, (double)uv2.y), 2.0f);
        assert_true(close_rel(got, ref, 1e-4f));
    }
    /* a constant envmap is the constant times scale in every direction (exact
     * up to bilinear weights summing to 1 in float: 1e-6) */
    for (int i = 0; i < 200; ++i) {
        vec3 d = v3_normalize(v3(rng_next_float(&r) - 0.5f, rng_next_float(&r) - 0.5f, rng_next_float(&r) - 0.5f));
        vec3 lc = emitter_eval_env(&s, &s.emitters[kc], d);
        assert_true(close_rel(lc, v3(0.45f, 0.9f, 1.35f), 1e-5f));
    }
    scene_clear(&s);
}

static void test_envmap_rotation_moves_spot(void **state)
{
    (void)state;
    scene s;
    scene_init(&s);
    int32_t tex = add_env_texture(&s, false, v3s(0.0f));
    mat4 rot = mat4_mul(rotation(v3(0.0f, 0.0f, 1.0f), 0.9f), rotation(v3(0.0f, 1.0f, 0.0f), -2.1f));
    int32_t k = add_envmap(&s, tex, rot, 1.0f);
    assert_true(emitter_commit(&s, &s.emitters[k]));
    const emitter *e = &s.emitters[k];
    /* the bright texel's local direction (it sits exactly on a texel centre) */
    vec3 dl = envmap_uv_to_direction(v2(((float)SPOT_X + 0.5f) / ENV_W, (float)SPOT_Y / (ENV_H - 1)));
    vec3 dw = mat4_vector(rot, dl);
    vec3 at_spot = emitter_eval_env(&s, e, dw);
    /* the spot's value, to float rounding of the bilinear weights x contrast */
    assert_true(close_rel(at_spot, v3(60.0f, 40.0f, 20.0f), 1e-4f));
    /* the unrotated position of the spot is now dim (background < 0.5) */
    vec3 at_old = emitter_eval_env(&s, e, dl);
    assert_true(at_old.x < 0.5f);
    /* and importance samples crowd around the rotated spot: its four bilinear
     * patches carry most of the luminance weight (> 50% of samples within
     * 0.5 rad, against ~6% of the sphere's solid angle) */
    rng r = rng_make(33, 0, 0, 0);
    int near = 0;
    const int n = 20000;
    for (int i = 0; i < n; ++i) {
        emitter_sample es;
        vec2 u = v2(rng_next_float(&r), rng_next_float(&r));
        if (emitter_sample_direction(&s, e, v3s(0.0f), u, &es) && v3_dot(es.wi, dw) > cosf(0.5f)) ++near;
    }
    assert_true(near > n / 2);
    scene_clear(&s);
}

/* Lat-long integral of the radiance: importance-sampled mean weight against
 * a midpoint quadrature of L(u, v) * 2 pi^2 sin(pi v) over [0,1]^2. */
static void test_envmap_integral(void **state)
{
    (void)state;
    scene s;
    scene_init(&s);
    int32_t tex = add_env_texture(&s, false, v3s(0.0f));
    int32_t k = add_envmap(&s, tex, rotation(v3_normalize(v3(1.0f, 1.0f, 0.0f)), 0.8f), 0.7f);
    assert_true(emitter_commit(&s, &s.emitters[k]));
    const texture *t = &s.textures[tex];
    const int qu = 1024, qv = 512;
    double quad[3] = {0.0, 0.0, 0.0};
    for (int j = 0; j < qv; ++j)
        for (int i = 0; i < qu; ++i) {
            double u = (i + 0.5) / qu, v = (j + 0.5) / qv;
            vec3 l = ref_lookup(t, u, v);
            double jac = 2.0 * PI_D * PI_D * sin(PI_D * v) / ((double)qu * qv);
            quad[0] += (double)l.x * jac;
            quad[1] += (double)l.y * jac;
            quad[2] += (double)l.z * jac;
        }
    for (int ch = 0; ch < 3; ++ch) quad[ch] *= 0.7;
    rng r = rng_make(34, 0, 0, 0);
    const uint32_t n = 200000;
    double sum[3] = {0, 0, 0}, sum2[3] = {0, 0, 0};
    for (uint32_t i = 0; i < n; ++i) {
        emitter_sample es;
        vec2 u = v2(rng_next_float(&r), rng_next_float(&r));
        if (!emitter_sample_direction(&s, &s.emitters[k], v3s(0.0f), u, &es)) continue;
        double w[3] = {(double)es.weight.x, (double)es.weight.y, (double)es.weight.z};
        for (int ch = 0; ch < 3; ++ch) {
            sum[ch] += w[ch];
            sum2[ch] += w[ch] * w[ch];
        }
    }
    for (int ch = 0; ch < 3; ++ch) {
        double mean = sum[ch] / n, se = sqrt(fmax(0.0, sum2[ch] / n - mean * mean) / n);
        print_message("  channel %d: MC %.5f +- %.5f, quadrature %.5f\n", ch, mean, se, quad[ch]);
        /* 4 standard errors; the quadrature error (~1e-6 relative) is far below */
        assert_true(fabs(mean - quad[ch]) < 4.0 * se);
        assert_true(se < 0.01 * quad[ch]);
    }
    scene_clear(&s);
}

static void test_envmap_black_and_invalid(void **state)
{
    (void)state;
    scene s;
    scene_init(&s);
    int32_t tex = add_env_texture(&s, true, v3s(0.0f));
    int32_t k = add_envmap(&s, tex, mat4_identity(), 1.0f);
    /* an all-black map can never emit: it commits (that is no error; false
     * means out of memory) with nothing to sample, and sampling fails cleanly */
    assert_true(emitter_commit(&s, &s.emitters[k]));
    emitter_sample es;
    assert_false(emitter_sample_direction(&s, &s.emitters[k], v3s(0.0f), v2(0.5f, 0.5f), &es));
    assert_true(es.pdf == 0.0f);
    assert_true(emitter_pdf_env(&s, &s.emitters[k], v3(0.0f, 1.0f, 0.0f)) == 0.0f);
    /* a missing texture as well */
    s.emitters[k].tex = 5;
    assert_true(emitter_commit(&s, &s.emitters[k]));
    assert_false(emitter_sample_direction(&s, &s.emitters[k], v3s(0.0f), v2(0.5f, 0.5f), &es));
    assert_true(v3_is_zero(emitter_eval_env(&s, &s.emitters[k], v3(0.0f, 1.0f, 0.0f))));
    /* committing twice rebuilds without leaking (checked under ASan) */
    s.emitters[k].tex = add_env_texture(&s, false, v3s(0.0f));
    assert_true(emitter_commit(&s, &s.emitters[k]));
    assert_true(emitter_commit(&s, &s.emitters[k]));
    scene_clear(&s);
}

/* ---- delta lights, back sides ------------------------------------------- */
static void test_point_light(void **state)
{
    (void)state;
    scene s;
    scene_init(&s);
    int32_t k = scene_add_emitter(&s);
    emitter *e = &s.emitters[k];
    emitter_set_defaults(e, EMITTER_POINT);
    e->position = v3(1.0f, 2.0f, -2.0f);
    e->intensity = v3(3.0f, 2.0f, 1.0f);
    assert_true(emitter_commit(&s, e));
    emitter_sample es;
    vec3 ref = v3(0.0f, 0.0f, 0.0f);
    assert_true(emitter_sample_direction(&s, e, ref, v2(0.1f, 0.9f), &es));
    /* dist = 3, weight = I / 9, wi = (1, 2, -2) / 3; float rounding 1e-6 */
    assert_true(es.delta && es.pdf == 1.0f);
    assert_true(fabsf(es.dist - 3.0f) < 1e-6f);
    assert_true(v3_length(v3_sub(es.wi, v3(1.0f / 3.0f, 2.0f / 3.0f, -2.0f / 3.0f))) < 1e-6f);
    assert_true(close_rel(es.weight, v3(3.0f / 9.0f, 2.0f / 9.0f, 1.0f / 9.0f), 1e-6f));
    /* at the light itself: no direction, invalid */
    assert_false(emitter_sample_direction(&s, e, e->position, v2(0.1f, 0.9f), &es));
    assert_true(es.pdf == 0.0f);
    /* delta lights have no density for directions or hits */
    assert_true(emitter_pdf_env(&s, e, v3(0.0f, 0.0f, 1.0f)) == 0.0f);
    scene_clear(&s);
}

/* A spot light as the loader builds it from xml (its derived cosines and frame). */
static void load_spot(const char *xml, scene *s)
{
    errbuf err;
    memset(s, 0, sizeof *s);
    pn_status st = scene_load_xml_string(s, xml, NULL, NULL, 0, PN_DEFAULT_TEXTURE_BUDGET, &err);
    if (st != PN_OK) fail_msg("%s", err.msg);
}

/* Mitsuba's spot profile: 1 within beam_width, linear in the angle down to 0 at cutoff_angle, nothing beyond;
 * weight I falloff / dist^2; the falloff's gradient against central differences; a rotated and scaled frame. */
static void test_spot_light(void **state)
{
    (void)state;
    scene s;
    load_spot("<scene version='3.0.0'><emitter type='spot'><rgb name='intensity' value='2'/>"
              "<float name='cutoff_angle' value='30'/><float name='beam_width' value='10'/></emitter></scene>",
              &s);
    const emitter *e = &s.emitters[0];
    assert_int_equal(e->kind, EMITTER_SPOT);
    emitter_sample es;
    assert_true(emitter_sample_direction(&s, e, v3(0.0f, 0.0f, 2.0f), v2(0.5f, 0.5f), &es));
    assert_true(es.delta && es.pdf == 1.0f);
    assert_true(close_rel(es.weight, v3s(0.5f), 1e-6f)); /* on the axis: 2 / 2^2 */
    const double deg = 3.14159265358979323846 / 180.0;
    vec3 at20 = v3((float)(2.0 * sin(20.0 * deg)), 0.0f, (float)(2.0 * cos(20.0 * deg)));
    assert_true(emitter_sample_direction(&s, e, at20, v2(0.5f, 0.5f), &es));
    assert_true(close_rel(es.weight, v3s(0.25f), 1e-5f)); /* (30 - 20) / (30 - 10) of 0.5 */
    assert_true(fabsf(spot_falloff(e, v3(0.0f, (float)sin(5.0 * deg), (float)cos(5.0 * deg)), NULL) - 1.0f) == 0.0f);
    assert_false(emitter_sample_direction(&s, e, v3((float)sin(31.0 * deg), 0.0f, (float)cos(31.0 * deg)),
                                          v2(0.5f, 0.5f), &es));
    assert_false(emitter_sample_direction(&s, e, v3(0.0f, 0.0f, -1.0f), v2(0.5f, 0.5f), &es)); /* behind it */
    /* the gradient in the transition, against central differences (step 1e-3) */
    const vec3 us[3] = {at20, v3(0.3f, -0.5f, 1.2f), v3(-0.2f, 0.1f, 0.45f)};
    for (int i = 0; i < 3; ++i) {
        vec3 g;
        float f = spot_falloff(e, us[i], &g);
        assert_true(f > 0.0f && f < 1.0f);
        for (int k = 0; k < 3; ++k) {
            vec3 du = v3(k == 0 ? 1e-3f : 0.0f, k == 1 ? 1e-3f : 0.0f, k == 2 ? 1e-3f : 0.0f);
            double fd = ((double)spot_falloff(e, v3_add(us[i], du), NULL) -
                         (double)spot_falloff(e, v3_sub(us[i], du), NULL)) / 2e-3;
            if (!(fabs((double)v3_get(g, k) - fd) <= 2e-3 * fabs(fd) + 2e-3))
                fail_msg("spot gradient %d.%d: %g vs fd %g", i, k, (double)v3_get(g, k), fd);
        }
    }
    scene_clear(&s);
    /* rotated to shine along -y and scaled by 3: angles are those of the rotated axis, distances the world's */
    load_spot("<scene version='3.0.0'><emitter type='spot'><transform name='to_world'><scale value='3'/>"
              "<rotate x='1' angle='90'/><translate y='1'/></transform></emitter></scene>",
              &s);
    e = &s.emitters[0];
    assert_true(fabsf(e->cutoff_angle - 20.0f) == 0.0f && fabsf(e->beam_width - 15.0f) == 0.0f);
    assert_true(emitter_sample_direction(&s, e, v3(0.0f, -1.0f, 0.0f), v2(0.5f, 0.5f), &es));
    assert_true(close_rel(es.weight, v3s(0.25f), 1e-5f)); /* on the axis, 2 below the light at y = 1 */
    vec3 off = v3((float)(2.0 * sin(17.5 * deg)), (float)(1.0 - 2.0 * cos(17.5 * deg)), 0.0f);
    assert_true(emitter_sample_direction(&s, e, off, v2(0.5f, 0.5f), &es));
    assert_true(close_rel(es.weight, v3s(0.125f), 1e-4f)); /* halfway through the transition 15..20 */
    scene_clear(&s);
}

/* Mitsuba's projector: at local l (z > 0) the image's sample uv = (1/2 - l.x / (2 l.z tan_x), 1/2 - l.y / (2 l.z
 * tan_y)), and the weight pi scale E(uv) / (l.z^2 cos); dark outside the frustum and behind. Here a 2 x 1
 * image (nearest: left texel (0.25 0.5 0.75), right (1 0 0.125)), so tan_y = tan_x / 2, fov 90 along x. */
static void test_projector(void **state)
{
    (void)state;
    scene s;
    load_spot("<scene version='3.0.0'><emitter type='projector'><texture type='bitmap' name='irradiance'>"
              "<string name='filename' value='" PN_TEST_DATA "/loader/tex.pfm'/><string name='filter_type' "
              "value='nearest'/></texture><float name='fov' value='90'/><float name='scale' value='2'/>"
              "<transform name='to_world'><translate z='-1'/></transform></emitter></scene>",
              &s);
    assert_true(emitter_commit(&s, &s.emitters[0])); /* tan_x, tan_y */
    const emitter *e = &s.emitters[0];
    assert_int_equal(e->kind, EMITTER_PROJECTOR);
    assert_true(fabsf(e->tan_x - 1.0f) < 1e-6f && fabsf(e->tan_y - 0.5f) < 1e-6f);
    emitter_sample es;
    const float pi = 3.14159265f;
    /* 2 in front (l.z = 2), at l.x = -1: u = 1/2 + 1/4 = 3/4, the right texel; cos = 2 / sqrt(5) */
    assert_true(emitter_sample_direction(&s, e, v3(-1.0f, 0.0f, 1.0f), v2(0.5f, 0.5f), &es));
    assert_true(es.delta && es.pdf == 1.0f);
    float k = pi * 2.0f / (4.0f * 2.0f / sqrtf(5.0f));
    assert_true(close_rel(es.weight, v3(k, 0.0f, 0.125f * k), 1e-5f));
    /* l.x = +1: u = 1/4, the left texel */
    assert_true(emitter_sample_direction(&s, e, v3(1.0f, 0.0f, 1.0f), v2(0.5f, 0.5f), &es));
    assert_true(close_rel(es.weight, v3(0.25f * k, 0.5f * k, 0.75f * k), 1e-5f));
    /* beyond the frustum (|l.y| / l.z > tan_y) and behind the projector: dark */
    assert_false(emitter_sample_direction(&s, e, v3(0.0f, 1.2f, 1.0f), v2(0.5f, 0.5f), &es));
    assert_false(emitter_sample_direction(&s, e, v3(0.0f, 0.0f, -2.0f), v2(0.5f, 0.5f), &es));
    /* the delta-light record: the factors that the derivative passes use */
    delta_light dl;
    assert_true(emitter_delta_light(&s, e, v3(-1.0f, 0.0f, 1.0f), true, &dl));
    assert_true(close_rel(dl.tex_factor, v3s(k), 1e-5f) && close_rel(dl.d_scale, v3_scale(dl.weight, 0.5f), 1e-5f));
    assert_true(fabsf(dl.uv.x - 0.75f) < 1e-6f && fabsf(dl.uv.y - 0.5f) < 1e-6f);
    scene_clear(&s);
}

static void test_directional_light(void **state)
{
    (void)state;
    scene s;
    scene_init(&s);
    int32_t k = scene_add_emitter(&s);
    emitter *e = &s.emitters[k];
    emitter_set_defaults(e, EMITTER_DIRECTIONAL);
    e->direction = v3(0.0f, -3.0f, 4.0f); /* not unit on purpose */
    e->irradiance = v3(5.0f, 6.0f, 7.0f);
    assert_true(emitter_commit(&s, e));
    emitter_sample es;
    assert_true(emitter_sample_direction(&s, e, v3(9.0f, 9.0f, 9.0f), v2(0.7f, 0.2f), &es));
    /* wi = -direction / 5, weight = irradiance, infinitely far (rounding 1e-6) */
    assert_true(es.delta && es.pdf == 1.0f && isinf(es.dist));
    assert_true(v3_length(v3_sub(es.wi, v3(0.0f, 0.6f, -0.8f))) < 1e-6f);
    assert_true(es.weight.x == 5.0f && es.weight.y == 6.0f && es.weight.z == 7.0f);
    assert_true(v3_is_zero(emitter_eval_env(&s, e, v3(0.0f, 0.6f, -0.8f))));
    scene_clear(&s);
}

static void test_area_back_side(void **state)
{
    (void)state;
    scene s;
    scene_init(&s);
    /* quad at z = 1 facing -z; ref above it at z = 2 sees its back */
    int32_t sh = add_quad(&s, v3(0.0f, 0.0f, 1.0f), v3(0.5f, 0.0f, 0.0f), v3(0.0f, -0.5f, 0.0f), false);
    int32_t k = add_area_emitter(&s, sh, v3(1.0f, 2.0f, 3.0f));
    assert_true(emitter_commit(&s, &s.emitters[k]));
    const emitter *e = &s.emitters[k];
    rng r = rng_make(41, 0, 0, 0);
    for (int i = 0; i < 1000; ++i) {
        emitter_sample es;
        vec2 u = v2(rng_next_float(&r), rng_next_float(&r));
        assert_false(emitter_sample_direction(&s, e, v3(0.1f, 0.2f, 2.0f), u, &es));
        assert_true(es.pdf == 0.0f && v3_is_zero(es.weight));
        /* from below the same samples are valid, with pdf dist^2 / (A cos) */
        assert_true(emitter_sample_direction(&s, e, v3(0.1f, 0.2f, 0.0f), u, &es));
        float cosl = -v3_dot(es.n, es.wi), d2 = es.dist * es.dist;
        assert_true(fabsf(es.pdf - d2 / (1.0f * cosl)) < 1e-5f * es.pdf); /* area 1 */
        assert_true(close_rel(v3_scale(es.weight, es.pdf), v3(1.0f, 2.0f, 3.0f), 1e-5f));
    }
    surface_hit h;
    memset(&h, 0, sizeof h);
    h.p = v3(0.1f, 0.1f, 1.0f);
    h.ng = h.ns = v3(0.0f, 0.0f, -1.0f);
    h.shape = sh;
    assert_true(emitter_pdf_area_hit(&s, e, v3(0.0f, 0.0f, 2.0f), &h) == 0.0f);
    assert_true(v3_is_zero(emitter_eval_area(&s, e, &h, v3(0.0f, 0.0f, 1.0f))));
    vec3 front = emitter_eval_area(&s, e, &h, v3_normalize(v3(0.3f, 0.0f, -1.0f)));
    assert_true(front.x == 1.0f && front.y == 2.0f && front.z == 3.0f);
    /* flip_normals turns the emitting side around */
    s.shapes[sh].flip_normals = true;
    h.ng = h.ns = v3(0.0f, 0.0f, 1.0f);
    assert_true(emitter_pdf_area_hit(&s, e, v3(0.0f, 0.0f, 2.0f), &h) > 0.0f);
    emitter_sample es;
    assert_true(emitter_sample_direction(&s, e, v3(0.1f, 0.2f, 2.0f), v2(0.3f, 0.3f), &es));
    scene_clear(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gamma_q_known_values),
        cmocka_unit_test(test_chi2_area_quad),
        cmocka_unit_test(test_chi2_area_sphere),
        cmocka_unit_test(test_area_sphere_inside_flipped),
        cmocka_unit_test(test_chi2_envmap),
        cmocka_unit_test(test_chi2_constant),
        cmocka_unit_test(test_irradiance_rectangle),
        cmocka_unit_test(test_irradiance_textured_rectangle),
        cmocka_unit_test(test_envmap_mapping),
        cmocka_unit_test(test_envmap_eval),
        cmocka_unit_test(test_envmap_rotation_moves_spot),
        cmocka_unit_test(test_envmap_integral),
        cmocka_unit_test(test_envmap_black_and_invalid),
        cmocka_unit_test(test_point_light),
        cmocka_unit_test(test_spot_light),
        cmocka_unit_test(test_projector),
        cmocka_unit_test(test_directional_light),
        cmocka_unit_test(test_area_back_side),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
