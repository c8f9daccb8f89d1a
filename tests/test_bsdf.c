/* BSDF tests: chi-square goodness of fit of every non-delta sampler against
 * its pdf, sample/eval/pdf consistency, closed forms (Fresnel, D, G1),
 * energy bounds, reciprocity, and finite results for degenerate inputs. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "chi2.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bsdfs/bsdf.h"
#include "bsdfs/fresnel.h"
#include "bsdfs/kinds.h"
#include "bsdfs/microfacet.h"
#include "math/rng.h"
#include "math/warp.h"

#define PI_D 3.14159265358979323846

/* ---- helpers ------------------------------------------------------------ */

static void check_close(double a, double b, double rel, double abs_tol, const char *what, const char *file, int line)
{
    if (!(fabs(a - b) <= rel * fmax(fabs(a), fabs(b)) + abs_tol)) {
        print_message("%s: %.9g vs %.9g (rel %.3g, abs %.3g)\n", what, a, b, rel, abs_tol);
        _fail(file, line);
    }
}
#define CHECK_CLOSE(a, b, rel, abs_tol, what) \
    check_close((double)(a), (double)(b), (rel), (abs_tol), (what), __FILE__, __LINE__)

static bsdf_closure closure(bsdf_kind kind)
{
    bsdf_closure c;
    memset(&c, 0, sizeof c);
    c.kind = kind;
    c.reflectance = v3(0.2f, 0.5f, 0.8f);
    c.specular_reflectance = v3s(1.0f);
    c.specular_transmittance = v3s(1.0f);
    c.alpha = 0.1f;
    c.distribution = MICROFACET_GGX;
    c.sample_visible = true;
    c.eta_rel = 1.5f;
    return c;
}

static bsdf_closure rough(bsdf_kind kind, microfacet_kind dist, float alpha, bool visible)
{
    bsdf_closure c = closure(kind);
    c.distribution = dist;
    c.alpha = alpha;
    c.sample_visible = visible;
    if (kind == BSDF_ROUGHCONDUCTOR) { /* gold-like complex IOR */
        c.eta = v3(0.143f, 0.374f, 1.442f);
        c.k = v3(3.983f, 2.385f, 1.603f);
    }
    return c;
}

/* An anisotropic rough conductor: alpha_u along the frame's x, alpha_v along y. */
static bsdf_closure rough_aniso(microfacet_kind dist, float au, float av, bool visible)
{
    bsdf_closure c = rough(BSDF_ROUGHCONDUCTOR, dist, au, visible);
    c.anisotropic = true;
    c.alpha_v = av;
    return c;
}

/* Blend trees, in a scene the closures point to: bsdf 2 = blend(diffuse 0,
 * roughconductor 1; weight 0.4); bsdf 5 = blend(blend(diffuse 0,
 * anisotropic roughconductor 3; 0.7) 4, roughdielectric 6; 0.3). */
static scene g_blend_scene;
static bsdf g_blend_bsdfs[9];

static bsdf_closure blend_closure(int top)
{
    if (!g_blend_scene.bsdfs) {
        bsdf *b = g_blend_bsdfs;
        bsdf_set_defaults(&b[0], BSDF_DIFFUSE);
        b[0].reflectance.value = v3(0.2f, 0.5f, 0.8f);
        bsdf_set_defaults(&b[1], BSDF_ROUGHCONDUCTOR);
        b[1].distribution = MICROFACET_GGX;
        b[1].alpha.value = v3s(0.2f);
        b[1].eta = v3(0.143f, 0.374f, 1.442f);
        b[1].k = v3(3.983f, 2.385f, 1.603f);
        bsdf_set_defaults(&b[2], BSDF_BLENDBSDF);
        b[2].nested[0] = 0;
        b[2].nested[1] = 1;
        b[2].weight.value = v3s(0.4f);
        bsdf_set_defaults(&b[3], BSDF_ROUGHCONDUCTOR);
        b[3].anisotropic = true;
        b[3].alpha.value = v3s(0.05f);
        b[3].alpha_v.value = v3s(0.3f);
        bsdf_set_defaults(&b[4], BSDF_BLENDBSDF);
        b[4].nested[0] = 0;
        b[4].nested[1] = 3;
        b[4].weight.value = v3s(0.7f);
        bsdf_set_defaults(&b[5], BSDF_BLENDBSDF);
        b[5].nested[0] = 4;
        b[5].nested[1] = 6;
        b[5].weight.value = v3s(0.3f);
        bsdf_set_defaults(&b[6], BSDF_ROUGHDIELECTRIC);
        b[6].distribution = MICROFACET_GGX;
        b[6].alpha.value = v3s(0.3f);
        /* bsdf 7: mask(opacity 0.6) over the blend 2 */
        bsdf_set_defaults(&b[7], BSDF_MASK);
        b[7].nested[0] = 2;
        b[7].weight.value = v3s(0.6f);
        /* bsdf 8: normalmap over the blend 2 (its frame is set by normalmap_closure) */
        bsdf_set_defaults(&b[8], BSDF_NORMALMAP);
        b[8].nested[0] = 2;
        g_blend_scene.bsdfs = b;
        g_blend_scene.bsdf_count = 9;
    }
    return bsdf_resolve(&g_blend_scene, &g_blend_bsdfs[top], v2(0.5f, 0.5f));
}

/* The normalmap over blendbsdf(diffuse, roughconductor) in a perturbed frame
 * whose unperturbed normal is tilted by ~25 degrees (as bsdf_at_hit would
 * set it), with the bump-terminator shadowing: the side test rejects some
 * directions, the shadowing scales the rest. */
static bsdf_closure normalmap_closure(void)
{
    bsdf_closure c = blend_closure(8);
    c.base_n = v3_normalize(v3(0.35f, -0.2f, 0.9f));
    return c;
}

/* A roughplastic closure (diffuse reflectance (0.2, 0.5, 0.8)). Its coating
 * tables live in a pool of bsdfs, one per parameter set, since the closure
 * borrows them. */
static bsdf_closure rough_plastic(microfacet_kind dist, float alpha, float int_ior, bool visible)
{
    static bsdf pool[16];
    static int used = 0;
    int i = 0;
    while (i < used && !(pool[i].distribution == dist && pool[i].alpha.value.x == alpha &&
                         pool[i].int_ior == int_ior && pool[i].sample_visible == visible))
        ++i;
    if (i == used) {
        assert_true(used < 16);
        bsdf *b = &pool[used++];
        memset(b, 0, sizeof *b);
        bsdf_set_defaults(b, BSDF_ROUGHPLASTIC);
        b->distribution = dist;
        b->alpha.value = v3s(alpha);
        b->int_ior = int_ior;
        b->sample_visible = visible;
        b->reflectance.value = v3(0.2f, 0.5f, 0.8f);
        bsdf_precompute(b);
    }
    return bsdf_resolve(NULL, &pool[i], v2(0.0f, 0.0f));
}

static vec3 dir(float cos_theta, float phi)
{
    float s = safe_sqrtf(1.0f - cos_theta * cos_theta);
    return v3(s * cosf(phi), s * sinf(phi), cos_theta);
}

static vec2 rng2(rng *r)
{
    float a = rng_next_float(r);
    return v2(a, rng_next_float(r));
}

/* ---- regularised incomplete gamma, for chi-square p-values -------------- */


static void test_gamma_q(void **state)
{
    (void)state;
    /* Q(1, x) = exp(-x) and Q(1/2, x) = erfc(sqrt(x)): both branches, to
     * double rounding (1e-12 leaves room for lgamma and the series). */
    const double xs[] = {0.01, 0.7, 1.9, 5.0, 30.0};
    for (int i = 0; i < 5; ++i) {
        CHECK_CLOSE(gamma_q(1.0, xs[i]), exp(-xs[i]), 1e-10, 1e-14, "Q(1,x)");
        CHECK_CLOSE(gamma_q(0.5, xs[i]), erfc(sqrt(xs[i])), 1e-10, 1e-14, "Q(1/2,x)");
    }
    /* chi-square with 10 dof at its 0.001 critical value 29.588 */
    CHECK_CLOSE(gamma_q(5.0, 29.588 / 2.0), 1e-3, 1e-3, 0.0, "chi2 10 dof tail");
}

/* ---- chi-square goodness of fit ----------------------------------------- */

#define NT 20 /* theta bins over [0, pi]; an even count puts the horizon on a bin edge */
#define NP 40 /* phi bins over [0, 2 pi) */

typedef struct chi2_case {
    char name[96];
    bsdf_closure c;
    vec3 wi;
} chi2_case;

typedef struct chi2_result {
    double stat, p;
    int dof;
    double mass;     /* integral of bsdf_pdf over the sphere */
    double accepted; /* fraction of non-delta samples produced */
} chi2_result;

/* Simpson's rule on an 8 x 8 grid over [t0,t1] x [p0,p1] of pdf * sin(theta).
 * Theta end points are nudged 1e-8 rad inward: on the horizon the float
 * direction would land on the upper side whichever rectangle asks. */
static double simpson_rect(const bsdf_closure *c, vec3 wi, double t0, double t1, double p0, double p1)
{
    const int n = 8;
    double dt = (t1 - t0) / n, dp = (p1 - p0) / n, sum = 0.0;
    for (int i = 0; i <= n; ++i) {
        double wt = (i == 0 || i == n) ? 1.0 : ((i & 1) ? 4.0 : 2.0);
        double th = i == 0 ? t0 + 1e-8 : (i == n ? t1 - 1e-8 : t0 + dt * i);
        double st = sin(th), ct = cos(th);
        for (int j = 0; j <= n; ++j) {
            double wp = (j == 0 || j == n) ? 1.0 : ((j & 1) ? 4.0 : 2.0);
            double ph = p0 + dp * j;
            vec3 wo = v3((float)(st * cos(ph)), (float)(st * sin(ph)), (float)ct);
            sum += wt * wp * st * (double)bsdf_pdf(c, wi, wo);
        }
    }
    return sum * dt * dp / 9.0;
}

/* Adaptive Simpson in 2-D: split into quadrants until they agree with the
 * whole to tol (then add the Richardson correction), at most 5 levels deep.
 * Peaky lobes (alpha 0.05 at grazing angles) need the refinement; smooth
 * bins stop at the first level. */
static double adaptive_rect(const bsdf_closure *c, vec3 wi, double t0, double t1, double p0, double p1,
                            double whole, double tol, int depth)
{
    double tm = 0.5 * (t0 + t1), pm = 0.5 * (p0 + p1);
    double q[4] = {simpson_rect(c, wi, t0, tm, p0, pm), simpson_rect(c, wi, tm, t1, p0, pm),
                   simpson_rect(c, wi, t0, tm, pm, p1), simpson_rect(c, wi, tm, t1, pm, p1)};
    double sum = q[0] + q[1] + q[2] + q[3];
    if (depth >= 5 || fabs(sum - whole) <= tol) return sum + (sum - whole) / 15.0;
    return adaptive_rect(c, wi, t0, tm, p0, pm, q[0], 0.25 * tol, depth + 1) +
           adaptive_rect(c, wi, tm, t1, p0, pm, q[1], 0.25 * tol, depth + 1) +
           adaptive_rect(c, wi, t0, tm, pm, p1, q[2], 0.25 * tol, depth + 1) +
           adaptive_rect(c, wi, tm, t1, pm, p1, q[3], 0.25 * tol, depth + 1);
}

/* Integral of bsdf_pdf(wi, .) over one (theta, phi) bin, to ~1e-7 absolute:
 * with 2e5 samples an expected count off by 0.02, far below its Poisson sd. */
static double bin_integral(const bsdf_closure *c, vec3 wi, int it, int ip)
{
    double t0 = PI_D * it / NT, t1 = PI_D * (it + 1) / NT;
    double p0 = 2.0 * PI_D * ip / NP, p1 = 2.0 * PI_D * (ip + 1) / NP;
    return adaptive_rect(c, wi, t0, t1, p0, p1, simpson_rect(c, wi, t0, t1, p0, p1), 1e-7, 0);
}

static chi2_result chi2_run(const chi2_case *tc, uint32_t n, uint64_t seed)
{
    static double observed[NT * NP], expected[NT * NP];
    memset(observed, 0, sizeof observed);
    rng r = rng_make(seed, 0x5eed, 0, 0);
    uint32_t accepted = 0;
    for (uint32_t s = 0; s < n; ++s) {
        float u1 = rng_next_float(&r);
        vec2 u2 = rng2(&r);
        bsdf_sample_rec rec;
        if (!bsdf_sample(&tc->c, tc->wi, u1, u2, &rec) || rec.delta) continue;
        ++accepted;
        double th = acos(fmin(fmax((double)rec.wo.z, -1.0), 1.0));
        double ph = atan2((double)rec.wo.y, (double)rec.wo.x);
        if (ph < 0.0) ph += 2.0 * PI_D;
        int it = (int)(th / PI_D * NT), ip = (int)(ph / (2.0 * PI_D) * NP);
        it = it < 0 ? 0 : (it >= NT ? NT - 1 : it);
        ip = ip < 0 ? 0 : (ip >= NP ? NP - 1 : ip);
        observed[it * NP + ip] += 1.0;
    }
    chi2_result res;
    res.mass = 0.0;
    for (int it = 0; it < NT; ++it)
        for (int ip = 0; ip < NP; ++ip) {
            double e = bin_integral(&tc->c, tc->wi, it, ip);
            res.mass += e;
            expected[it * NP + ip] = e * n;
        }
    res.accepted = (double)accepted / n;
    /* Pool the cells expected to hold fewer than 5 samples into one (the
     * chi-square approximation needs ~5 per cell); a pool that still falls
     * short joins the cells' statistic anyway, so samples where the pdf says
     * "none" still count against the fit. */
    double stat = 0.0, pool_e = 0.0, pool_o = 0.0;
    int cells = 0;
    for (int i = 0; i < NT * NP; ++i) {
        if (expected[i] < 5.0) {
            pool_e += expected[i];
            pool_o += observed[i];
        } else {
            double d = observed[i] - expected[i];
            stat += d * d / expected[i];
            ++cells;
        }
    }
    if (pool_e > 0.0 || pool_o > 0.0) {
        double d = pool_o - pool_e;
        stat += d * d / fmax(pool_e, 1.0);
        ++cells;
    }
    res.stat = stat;
    res.dof = cells - 1;
    res.p = res.dof > 0 ? gamma_q(0.5 * res.dof, 0.5 * stat) : 1.0;
    return res;
}

#define MAX_CASES 112
static chi2_case g_cases[MAX_CASES];

static int build_chi2_cases(chi2_case *cases)
{
    int n = 0;
    const float opaque_cos[3] = {0.95f, 0.6f, 0.2f};
    for (int w = 0; w < 3; ++w) {
        chi2_case *tc = &cases[n++];
        tc->c = closure(BSDF_DIFFUSE);
        tc->wi = dir(opaque_cos[w], 0.7f);
        snprintf(tc->name, sizeof tc->name, "diffuse cos_i=%.2f", (double)opaque_cos[w]);
    }
    { /* twosided diffuse seen from below */
        chi2_case *tc = &cases[n++];
        tc->c = closure(BSDF_DIFFUSE);
        tc->c.twosided = true;
        tc->wi = dir(-0.5f, 2.0f);
        snprintf(tc->name, sizeof tc->name, "twosided diffuse cos_i=-0.5");
    }
    const float alphas[3] = {0.05f, 0.3f, 0.8f};
    for (int d = 0; d < 2; ++d)
        for (int a = 0; a < 3; ++a)
            for (int v = 0; v < 2; ++v)
                for (int w = 0; w < 3; ++w) {
                    chi2_case *tc = &cases[n++];
                    microfacet_kind dist = d ? MICROFACET_BECKMANN : MICROFACET_GGX;
                    tc->c = rough(BSDF_ROUGHCONDUCTOR, dist, alphas[a], v == 1);
                    tc->wi = dir(opaque_cos[w], 0.7f);
                    snprintf(tc->name, sizeof tc->name, "roughconductor %s alpha=%.2f visible=%d cos_i=%.2f",
                             d ? "beckmann" : "ggx", (double)alphas[a], v, (double)opaque_cos[w]);
                }
    const float dalphas[2] = {0.1f, 0.5f};
    const float dcos[4] = {0.8f, 0.3f, -0.8f, -0.3f};
    for (int d = 0; d < 2; ++d)
        for (int a = 0; a < 2; ++a)
            for (int v = 0; v < 2; ++v)
                for (int w = 0; w < 4; ++w) {
                    chi2_case *tc = &cases[n++];
                    microfacet_kind dist = d ? MICROFACET_BECKMANN : MICROFACET_GGX;
                    tc->c = rough(BSDF_ROUGHDIELECTRIC, dist, dalphas[a], v == 1);
                    tc->wi = dir(dcos[w], -1.1f);
                    snprintf(tc->name, sizeof tc->name, "roughdielectric %s alpha=%.2f visible=%d cos_i=%.2f",
                             d ? "beckmann" : "ggx", (double)dalphas[a], v, (double)dcos[w]);
                }
    const float pcos[3] = {0.9f, 0.5f, 0.15f};
    for (int w = 0; w < 3; ++w) {
        chi2_case *tc = &cases[n++];
        tc->c = closure(BSDF_PLASTIC);
        tc->c.nonlinear = w == 1;
        tc->wi = dir(pcos[w], 0.3f);
        snprintf(tc->name, sizeof tc->name, "plastic (diffuse lobe) cos_i=%.2f", (double)pcos[w]);
    }
    const float ralphas[2] = {0.08f, 0.4f};
    for (int d = 0; d < 2; ++d)
        for (int a = 0; a < 2; ++a)
            for (int w = 0; w < 3; ++w) {
                chi2_case *tc = &cases[n++];
                microfacet_kind dist = d ? MICROFACET_BECKMANN : MICROFACET_GGX;
                tc->c = rough_plastic(dist, ralphas[a], 1.49f, (w & 1) == 0);
                tc->wi = dir(pcos[w], 0.3f);
                snprintf(tc->name, sizeof tc->name, "roughplastic %s alpha=%.2f cos_i=%.2f", d ? "beckmann" : "ggx",
                         (double)ralphas[a], (double)pcos[w]);
            }
    /* anisotropic roughconductor, wi off both axes (azimuth 0.7 and 2.5) */
    const float aniso[2][2] = {{0.05f, 0.4f}, {0.3f, 0.1f}};
    for (int d = 0; d < 2; ++d)
        for (int a = 0; a < 2; ++a)
            for (int v = 0; v < 2; ++v) {
                chi2_case *tc = &cases[n++];
                microfacet_kind dist = d ? MICROFACET_BECKMANN : MICROFACET_GGX;
                tc->c = rough_aniso(dist, aniso[a][0], aniso[a][1], v == 1);
                tc->wi = dir(a ? 0.3f : 0.7f, a ? 2.5f : 0.7f);
                snprintf(tc->name, sizeof tc->name, "roughconductor %s alpha_u=%.2f alpha_v=%.2f visible=%d cos_i=%.2f",
                         d ? "beckmann" : "ggx", (double)aniso[a][0], (double)aniso[a][1], v, (double)tc->wi.z);
            }
    for (int w = 0; w < 2; ++w) { /* the pass-through is a delta lobe: only the nested one is binned */
        chi2_case *tc = &cases[n++];
        tc->c = blend_closure(7);
        tc->wi = dir(w ? 0.35f : 0.8f, 1.3f);
        snprintf(tc->name, sizeof tc->name, "mask 0.6 of blendbsdf(diffuse, roughconductor) cos_i=%.2f",
                 (double)tc->wi.z);
    }
    for (int w = 0; w < 2; ++w) {
        chi2_case *tc = &cases[n++];
        tc->c = normalmap_closure();
        tc->wi = dir(w ? 0.35f : 0.8f, 1.3f);
        snprintf(tc->name, sizeof tc->name, "normalmap over blendbsdf(diffuse, roughconductor) cos_i=%.2f",
                 (double)tc->wi.z);
    }
    for (int top = 0; top < 2; ++top)
        for (int w = 0; w < 2; ++w) {
            chi2_case *tc = &cases[n++];
            tc->c = blend_closure(top ? 5 : 2);
            tc->wi = dir(w ? 0.35f : 0.8f, 1.3f);
            snprintf(tc->name, sizeof tc->name, "%s cos_i=%.2f",
                     top ? "blendbsdf(blendbsdf(diffuse, aniso roughconductor), roughdielectric)"
                         : "blendbsdf(diffuse, roughconductor)",
                     (double)tc->wi.z);
        }
    return n;
}

static void test_chi2(void **state)
{
    (void)state;
    int n = build_chi2_cases(g_cases);
    assert_true(n <= MAX_CASES);
    /* significance 1e-3 over the whole family (Bonferroni) */
    double alpha = 1e-3 / n;
    const uint32_t samples = 200000;
    int failures = 0;
    for (int i = 0; i < n; ++i) {
        const chi2_case *tc = &g_cases[i];
        chi2_result r = chi2_run(tc, samples, (uint64_t)i + 1);
        /* The pdf's integral must match the fraction of samples the sampler
         * produced (both exclude directions it rejects, e.g. reflections
         * below the horizon): binomial sd of that fraction, 5 sd, plus 2e-4
         * for the quadrature. */
        double sd = sqrt(fmax(r.accepted * (1.0 - r.accepted), 1e-12) / samples);
        bool mass_ok = fabs(r.mass - r.accepted) <= 5.0 * sd + 2e-4 && r.mass <= 1.0 + 2e-4;
        bool fit_ok = r.p >= alpha;
        if (getenv("PN_TEST_VERBOSE"))
            print_message("%s: chi2 %.1f dof %d p %.3g, pdf mass %.5f, accepted %.5f\n", tc->name, r.stat, r.dof,
                          r.p, r.mass, r.accepted);
        if (!mass_ok || !fit_ok) {
            print_message("FAIL %s: chi2 %.1f dof %d p %.3g (threshold %.2g), pdf mass %.5f, accepted %.5f\n",
                          tc->name, r.stat, r.dof, r.p, alpha, r.mass, r.accepted);
            ++failures;
        }
        if (tc->c.kind == BSDF_DIFFUSE) /* nothing is rejected: the pdf integrates to 1 */
            CHECK_CLOSE(r.mass, 1.0, 0.0, 2e-4, "diffuse pdf mass");
        if (tc->c.kind == BSDF_PLASTIC) /* the diffuse lobe's probability */
            CHECK_CLOSE(r.mass, 1.0 - (double)plastic_specular_probability(&tc->c, tc->wi.z), 0.0, 2e-4,
                        "plastic diffuse pdf mass");
        if (tc->c.kind == BSDF_ROUGHCONDUCTOR && tc->c.alpha < 0.1f && tc->wi.z > 0.9f)
            /* a smooth-ish lobe from near the normal loses almost nothing below the horizon */
            CHECK_CLOSE(r.mass, 1.0, 0.0, 3e-3, "roughconductor pdf mass at alpha 0.05");
    }
    assert_int_equal(failures, 0);
}

/* ---- sample / eval / pdf consistency ------------------------------------ */

static int build_all_closures(bsdf_closure *out)
{
    int n = 0;
    out[n++] = closure(BSDF_DIFFUSE);
    bsdf_closure ts = closure(BSDF_DIFFUSE);
    ts.twosided = true;
    out[n++] = ts;
    const float alphas[3] = {0.05f, 0.3f, 0.8f};
    for (int k = 0; k < 2; ++k)
        for (int d = 0; d < 2; ++d)
            for (int a = 0; a < 3; ++a)
                for (int v = 0; v < 2; ++v)
                    out[n++] = rough(k ? BSDF_ROUGHDIELECTRIC : BSDF_ROUGHCONDUCTOR,
                                     d ? MICROFACET_BECKMANN : MICROFACET_GGX, alphas[a], v == 1);
    bsdf_closure tr = rough(BSDF_ROUGHCONDUCTOR, MICROFACET_GGX, 0.3f, true);
    tr.twosided = true;
    out[n++] = tr;
    out[n++] = closure(BSDF_PLASTIC);
    bsdf_closure pn = closure(BSDF_PLASTIC);
    pn.nonlinear = true;
    pn.twosided = true;
    out[n++] = pn;
    out[n++] = closure(BSDF_CONDUCTOR);
    out[n++] = closure(BSDF_DIELECTRIC);
    out[n++] = rough_plastic(MICROFACET_BECKMANN, 0.1f, 1.49f, true);
    out[n++] = rough_plastic(MICROFACET_GGX, 0.3f, 1.7f, false);
    bsdf_closure rpn = rough_plastic(MICROFACET_GGX, 0.05f, 1.3f, true);
    rpn.nonlinear = true;
    rpn.twosided = true;
    out[n++] = rpn;
    for (int d = 0; d < 2; ++d)
        for (int v = 0; v < 2; ++v) out[n++] = rough_aniso(d ? MICROFACET_BECKMANN : MICROFACET_GGX, 0.08f, 0.5f, v == 1);
    out[n++] = blend_closure(2);
    out[n++] = blend_closure(5);
    out[n++] = blend_closure(7);
    out[n++] = normalmap_closure();
    return n;
}

static bool is_opaque(bsdf_kind k)
{
    return k != BSDF_DIELECTRIC && k != BSDF_ROUGHDIELECTRIC && k != BSDF_BLENDBSDF && k != BSDF_MASK &&
           k != BSDF_NORMALMAP && k != BSDF_BUMPMAP;
}

/* Anisotropic roughness with alpha_u = alpha_v is the isotropic lobe: value,
 * pdf and sampled directions agree (to float rounding of the two code paths). */
static void test_anisotropic_reduces(void **state)
{
    (void)state;
    rng r = rng_make(11, 2, 3, 4);
    long checked = 0;
    for (int d = 0; d < 2; ++d)
        for (int v = 0; v < 2; ++v) {
            microfacet_kind dist = d ? MICROFACET_BECKMANN : MICROFACET_GGX;
            bsdf_closure iso = rough(BSDF_ROUGHCONDUCTOR, dist, 0.25f, v == 1);
            bsdf_closure an = rough_aniso(dist, 0.25f, 0.25f, v == 1);
            for (int s = 0; s < 2000; ++s) {
                vec3 wi = square_to_uniform_hemisphere(rng2(&r));
                if (wi.z < 0.05f) continue;
                vec2 u2 = rng2(&r);
                bsdf_sample_rec ri, ra;
                bool oi = bsdf_sample(&iso, wi, 0.5f, u2, &ri), oa = bsdf_sample(&an, wi, 0.5f, u2, &ra);
                assert_true(oi == oa);
                if (!oi) continue;
                CHECK_CLOSE(ra.wo.x, ri.wo.x, 0.0, 2e-4, "sampled wo.x");
                CHECK_CLOSE(ra.wo.z, ri.wo.z, 0.0, 2e-4, "sampled wo.z");
                vec3 fi = bsdf_eval(&iso, wi, ri.wo), fa = bsdf_eval(&an, wi, ri.wo);
                CHECK_CLOSE(fa.y, fi.y, 1e-4, 1e-7, "eval");
                CHECK_CLOSE(bsdf_pdf(&an, wi, ri.wo), bsdf_pdf(&iso, wi, ri.wo), 1e-4, 1e-7, "pdf");
                ++checked;
            }
        }
    assert_true(checked > 6000);
}

static void test_consistency(void **state)
{
    (void)state;
    bsdf_closure cs[48];
    int n = build_all_closures(cs);
    assert_true(n <= (int)(sizeof cs / sizeof cs[0]));
    rng r = rng_make(7, 1, 2, 3);
    long checked = 0;
    for (int i = 0; i < n; ++i) {
        const bsdf_closure *c = &cs[i];
        for (int s = 0; s < 3000; ++s) {
            vec3 wi = square_to_uniform_sphere(rng2(&r));
            if (fabsf(wi.z) < 0.02f) continue; /* grazing: see test_degenerate */
            float u1 = rng_next_float(&r);
            bsdf_sample_rec rec;
            bool ok = bsdf_sample(c, wi, u1, rng2(&r), &rec);
            if (is_opaque(c->kind) && !c->twosided && wi.z < 0.0f) {
                /* opaque and one-sided: black from below */
                assert_false(ok);
                vec3 e = bsdf_eval(c, wi, square_to_uniform_sphere(rng2(&r)));
                assert_true(v3_is_zero(e));
                continue;
            }
            if (!ok) continue;
            /* unit direction to float rounding */
            CHECK_CLOSE(v3_length(rec.wo), 1.0, 0.0, 1e-5, "|wo|");
            if (rec.delta) {
                /* pure-delta kinds have nothing to evaluate (plastic's diffuse lobe does) */
                if (!bsdf_has_smooth(c)) assert_true(v3_is_zero(bsdf_eval(c, wi, rec.wo)));
                continue;
            }
            vec3 f = bsdf_eval(c, wi, rec.wo);
            float pdf = bsdf_pdf(c, wi, rec.wo);
            /* the brief's 1e-3: far above float rounding in D and the half
             * vector at alpha >= 0.05, far below any missing factor */
            CHECK_CLOSE(rec.pdf, pdf, 1e-3, 0.0, "sample pdf vs bsdf_pdf");
            CHECK_CLOSE(rec.weight.x, f.x / pdf, 1e-3, 0.0, "weight.x vs eval/pdf");
            CHECK_CLOSE(rec.weight.y, f.y / pdf, 1e-3, 0.0, "weight.y vs eval/pdf");
            CHECK_CLOSE(rec.weight.z, f.z / pdf, 1e-3, 0.0, "weight.z vs eval/pdf");
            /* eta: 1 for reflection, the relative IOR crossed otherwise */
            bool refl = rec.wo.z * wi.z > 0.0f;
            float eta_exp = refl ? 1.0f : (wi.z > 0.0f ? c->eta_rel : 1.0f / c->eta_rel);
            CHECK_CLOSE(rec.eta, eta_exp, 1e-6, 0.0, "sample eta");
            ++checked;
        }
    }
    assert_true(checked > 30000); /* most samples are non-delta and valid */
}

/* ---- closed forms ------------------------------------------------------- */

typedef struct cplx { double re, im; } cplx;
static cplx cx(double re, double im) { cplx z; z.re = re; z.im = im; return z; }
static cplx cadd(cplx a, cplx b) { return cx(a.re + b.re, a.im + b.im); }
static cplx csub(cplx a, cplx b) { return cx(a.re - b.re, a.im - b.im); }
static cplx cmul(cplx a, cplx b) { return cx(a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re); }
static cplx cdiv(cplx a, cplx b)
{
    double d = b.re * b.re + b.im * b.im;
    return cx((a.re * b.re + a.im * b.im) / d, (a.im * b.re - a.re * b.im) / d);
}
static cplx csqrt_p(cplx z)
{
    double m = hypot(z.re, z.im);
    double re = sqrt(0.5 * (m + z.re)), im = sqrt(fmax(0.5 * (m - z.re), 0.0));
    return cx(re, z.im < 0.0 ? -im : im);
}
static double cabs2(cplx z) { return z.re * z.re + z.im * z.im; }

/* Fresnel from the complex amplitudes (Born & Wolf): an independent route. */
static double fresnel_complex(double cos_i, double eta, double k)
{
    cplx n = cx(eta, k), ci = cx(cos_i, 0.0);
    double s2 = 1.0 - cos_i * cos_i;
    cplx ct = csqrt_p(csub(cx(1.0, 0.0), cdiv(cx(s2, 0.0), cmul(n, n)))); /* sqrt(1 - sin^2/n^2) */
    cplx rs = cdiv(csub(ci, cmul(n, ct)), cadd(ci, cmul(n, ct)));
    cplx rp = cdiv(csub(cmul(n, ci), ct), cadd(cmul(n, ci), ct));
    return 0.5 * (cabs2(rs) + cabs2(rp));
}

static void test_closed_forms(void **state)
{
    (void)state;
    /* diffuse: f cos = R cos / pi */
    bsdf_closure d = closure(BSDF_DIFFUSE);
    vec3 e = bsdf_eval(&d, dir(0.3f, 0.1f), dir(0.6f, 2.0f));
    CHECK_CLOSE(e.y, 0.5 * 0.6 / PI_D, 1e-6, 0.0, "diffuse eval");
    CHECK_CLOSE(bsdf_pdf(&d, dir(0.3f, 0.1f), dir(0.6f, 2.0f)), 0.6 / PI_D, 1e-6, 0.0, "diffuse pdf");

    /* conductor Fresnel (gold's RGB eta, k): normal incidence
     * ((eta-1)^2 + k^2) / ((eta+1)^2 + k^2), other angles against the
     * complex-amplitude route; 1e-5 covers float rounding */
    const float eta[3] = {0.143f, 0.374f, 1.442f}, kk[3] = {3.983f, 2.385f, 1.603f};
    for (int ch = 0; ch < 3; ++ch) {
        double n1 = (double)eta[ch], k1 = (double)kk[ch];
        double f0 = ((n1 - 1) * (n1 - 1) + k1 * k1) / ((n1 + 1) * (n1 + 1) + k1 * k1);
        CHECK_CLOSE(fresnel_conductor(1.0f, eta[ch], kk[ch]), f0, 1e-5, 0.0, "conductor F(0)");
        for (int a = 1; a <= 9; ++a) {
            double ci = cos(a * 0.17);
            CHECK_CLOSE(fresnel_conductor((float)ci, eta[ch], kk[ch]), fresnel_complex(ci, n1, k1), 1e-4, 1e-6,
                        "conductor F(theta)");
        }
    }
    /* material "none": eta = k = 0 is a perfect mirror at all angles */
    vec3 fn = fresnel_conductor_rgb(1.0f, v3s(0.0f), v3s(0.0f));
    assert_true(fn.x == 1.0f && fn.y == 1.0f && fn.z == 1.0f);
    CHECK_CLOSE(fresnel_conductor_rgb(0.3f, v3s(0.0f), v3s(0.0f)).x, 1.0, 0.0, 0.0, "none F");
    bsdf_closure cond = closure(BSDF_CONDUCTOR);
    cond.eta = v3(eta[0], eta[1], eta[2]);
    cond.k = v3(kk[0], kk[1], kk[2]);
    cond.specular_reflectance = v3s(0.5f);
    bsdf_sample_rec rec;
    vec3 wi = dir(0.4f, 1.0f);
    assert_true(bsdf_sample(&cond, wi, 0.5f, v2(0.5f, 0.5f), &rec));
    assert_true(rec.delta);
    CHECK_CLOSE(rec.weight.x, 0.5 * fresnel_complex(0.4, 0.143, 3.983), 1e-4, 0.0, "conductor weight");
    CHECK_CLOSE(rec.wo.x, -wi.x, 0.0, 1e-7, "mirror x");
    CHECK_CLOSE(rec.wo.z, wi.z, 0.0, 1e-7, "mirror z");

    /* dielectric Fresnel: ((n-1)/(n+1))^2 at normal incidence from either
     * side, against the complex route (k = 0) elsewhere, TIR past the
     * critical angle asin(1/n) from inside */
    double n = 1.5;
    CHECK_CLOSE(fresnel_dielectric(1.0f, 1.5f).F, ((n - 1) / (n + 1)) * ((n - 1) / (n + 1)), 1e-5, 0.0, "F(0)");
    CHECK_CLOSE(fresnel_dielectric(-1.0f, 1.5f).F, 0.04, 1e-5, 0.0, "F(0) inside");
    for (int a = 1; a <= 8; ++a) {
        double ci = cos(a * 0.19);
        CHECK_CLOSE(fresnel_dielectric((float)ci, 1.5f).F, fresnel_complex(ci, 1.5, 0.0), 1e-4, 1e-7, "F(theta)");
    }
    double crit = asin(1.0 / n);
    CHECK_CLOSE(fresnel_dielectric(-(float)cos(crit + 0.01), 1.5f).F, 1.0, 0.0, 0.0, "TIR");
    CHECK_CLOSE(fresnel_dielectric(-(float)cos(crit + 0.01), 1.5f).cos_t, 0.0, 0.0, 0.0, "TIR cos_t");
    assert_true(fresnel_dielectric(-(float)cos(crit - 0.01), 1.5f).F < 0.9f);
    /* Snell: sin_t = sin_i / eta, cos_t opposite in sign to cos_i */
    fresnel_dielectric_result fr = fresnel_dielectric(0.6f, 1.5f);
    CHECK_CLOSE(sqrt(1.0 - (double)(fr.cos_t * fr.cos_t)), 0.8 / 1.5, 1e-5, 0.0, "Snell");
    assert_true(fr.cos_t < 0.0f);

    /* D integrates to 1 against cos(theta_m): 2 pi int D cos sin dtheta,
     * Simpson with 40000 steps (step << alpha); 2e-4 covers float D */
    const float alphas[4] = {0.05f, 0.3f, 0.8f, 1.0f};
    for (int kd = 0; kd < 2; ++kd)
        for (int a = 0; a < 4; ++a) {
            microfacet mf = microfacet_make(kd ? MICROFACET_BECKMANN : MICROFACET_GGX, alphas[a], true);
            const int steps = 40000;
            double h = 0.5 * PI_D / steps, sum = 0.0;
            for (int i = 0; i <= steps; ++i) {
                double th = h * i, w = (i == 0 || i == steps) ? 1.0 : ((i & 1) ? 4.0 : 2.0);
                vec3 m = v3((float)sin(th), 0.0f, (float)cos(th));
                sum += w * (double)microfacet_D(&mf, m) * cos(th) * sin(th);
            }
            CHECK_CLOSE(2.0 * PI_D * sum * h / 3.0, 1.0, 0.0, 2e-4, "int D cos = 1");
        }

    /* Smith G1 of GGX: closed form 2 cos / (cos + sqrt(a^2 + (1 - a^2) cos^2)) */
    for (int a = 0; a < 4; ++a)
        for (int t = 0; t < 9; ++t) {
            float ct = 0.05f + 0.1f * (float)t;
            microfacet mf = microfacet_make(MICROFACET_GGX, alphas[a], true);
            double al = (double)alphas[a], c2 = (double)ct * (double)ct;
            double g = 2.0 * (double)ct / ((double)ct + sqrt(al * al + (1.0 - al * al) * c2));
            CHECK_CLOSE(microfacet_G1(&mf, dir(ct, 0.4f), v3(0.0f, 0.0f, 1.0f)), g, 1e-5, 0.0, "GGX G1");
        }
    /* Both distributions: G1(v) = cos(theta_v) / int D(m) max(0, v.m) dm, the
     * projected-area constraint that defines Smith's G1 (Heitz 2014 eq. 7).
     * 2-D Simpson; 2e-3 covers its error at the worst alpha/angle here. */
    for (int kd = 0; kd < 2; ++kd)
        for (int a = 1; a < 3; ++a)
            for (int t = 0; t < 3; ++t) {
                microfacet mf = microfacet_make(kd ? MICROFACET_BECKMANN : MICROFACET_GGX, alphas[a], true);
                const float cts[3] = {0.866f, 0.5f, 0.17f};
                vec3 v = dir(cts[t], 0.0f);
                const int nt = 800, np = 200;
                double ht = 0.5 * PI_D / nt, hp = PI_D / np, sum = 0.0;
                for (int i = 0; i <= nt; ++i) {
                    double th = ht * i, wt = (i == 0 || i == nt) ? 1.0 : ((i & 1) ? 4.0 : 2.0);
                    for (int j = 0; j <= np; ++j) { /* phi in [0, pi], doubled by symmetry */
                        double ph = hp * j, wp = (j == 0 || j == np) ? 1.0 : ((j & 1) ? 4.0 : 2.0);
                        vec3 m = v3((float)(sin(th) * cos(ph)), (float)(sin(th) * sin(ph)), (float)cos(th));
                        double vm = (double)v3_dot(v, m);
                        if (vm > 0.0) sum += wt * wp * (double)microfacet_D(&mf, m) * vm * sin(th);
                    }
                }
                double proj = 2.0 * sum * ht * hp / 9.0;
                vec3 m0 = v3(0.0f, 0.0f, 1.0f);
                CHECK_CLOSE(microfacet_G1(&mf, v, m0), (double)v.z / proj, 2e-3, 0.0, "G1 projected area");
            }

    /* erfinv inverts erf: 2e-6 is a few float ulps of x */
    for (int i = -999; i <= 999; ++i) {
        float x = (float)i / 1000.0f;
        CHECK_CLOSE(erf((double)pn_erfinvf(x)), x, 0.0, 2e-6, "erf(erfinv(x))");
    }

    /* diffuse Fresnel fits against quadrature of 2 int F(mu) mu dmu */
    const float etas[4] = {1.33f, 1.49f, 1.0f / 1.49f, 1.0f / 1.33f};
    for (int i = 0; i < 4; ++i) {
        const int steps = 20000;
        double h = 1.0 / steps, sum = 0.0;
        for (int j = 0; j <= steps; ++j) {
            double mu = h * j, w = (j == 0 || j == steps) ? 1.0 : ((j & 1) ? 4.0 : 2.0);
            sum += w * 2.0 * mu * (double)fresnel_dielectric((float)mu, etas[i]).F;
        }
        /* the fits' stated accuracy is 0.1-0.6%; 1% leaves margin */
        CHECK_CLOSE(fresnel_diffuse_reflectance(etas[i]), sum * h / 3.0, 1e-2, 0.0, "Fdr fit");
    }

    /* plastic: f cos = R/(1 - Fdr_int) (1-F_i)(1-F_o)/eta^2 cos_o/pi (linear) */
    bsdf_closure p = closure(BSDF_PLASTIC);
    vec3 wi_p = dir(0.7f, 0.0f), wo_p = dir(0.4f, 1.0f);
    double fi = (double)fresnel_dielectric(0.7f, 1.5f).F, fo = (double)fresnel_dielectric(0.4f, 1.5f).F;
    double fdr = (double)fresnel_diffuse_reflectance(1.0f / 1.5f);
    double expect = 0.5 / (1.0 - fdr) * (1.0 - fi) * (1.0 - fo) / 2.25 * 0.4 / PI_D;
    CHECK_CLOSE(bsdf_eval(&p, wi_p, wo_p).y, expect, 1e-5, 0.0, "plastic eval");
    p.nonlinear = true;
    expect = 0.5 / (1.0 - 0.5 * fdr) * (1.0 - fi) * (1.0 - fo) / 2.25 * 0.4 / PI_D;
    CHECK_CLOSE(bsdf_eval(&p, wi_p, wo_p).y, expect, 1e-5, 0.0, "plastic eval nonlinear");
    /* specular lobe: probability F s/(s+d) normalised against the diffuse
     * lobe's (1-F) d/(s+d); weight F / p_s */
    double sw = 1.0 / (1.0 + 0.5);
    double ps = fi * sw / (fi * sw + (1.0 - fi) * (1.0 - sw));
    CHECK_CLOSE(plastic_specular_probability(&p, 0.7f), ps, 1e-5, 0.0, "plastic p_spec");
    assert_true(bsdf_sample(&p, wi_p, 0.5f * (float)ps, v2(0.3f, 0.3f), &rec));
    assert_true(rec.delta);
    CHECK_CLOSE(rec.weight.x, fi / ps, 1e-5, 0.0, "plastic specular weight");
    CHECK_CLOSE(rec.pdf, ps, 1e-5, 0.0, "plastic specular pdf");
    assert_true(bsdf_has_smooth(&p));
}

/* ---- energy ------------------------------------------------------------- */

typedef struct albedo { double mean, se; } albedo;

/* Monte Carlo directional albedo (luminance-free: channel x) from n samples;
 * importance = true multiplies transmitted weights by eta^2, undoing the
 * radiance scaling so that energy conservation reads albedo <= 1. */
static albedo directional_albedo(const bsdf_closure *c, vec3 wi, int n, bool importance, uint64_t seed)
{
    rng r = rng_make(seed, 11, 12, 13);
    double s = 0.0, s2 = 0.0;
    for (int i = 0; i < n; ++i) {
        float u1 = rng_next_float(&r);
        bsdf_sample_rec rec;
        double w = 0.0;
        if (bsdf_sample(c, wi, u1, rng2(&r), &rec)) {
            w = (double)rec.weight.x;
            if (importance) w *= (double)(rec.eta * rec.eta);
        }
        s += w;
        s2 += w * w;
    }
    albedo a;
    a.mean = s / n;
    a.se = sqrt(fmax(s2 / n - a.mean * a.mean, 0.0) / n);
    return a;
}

/* ---- roughplastic's coating tables --------------------------------------- */

/* The coating's expectation over visible normals at cos_theta_i = mu, by a
 * midpoint rule over the normal's spherical coordinates: the density
 * D(m) G1(wi, m) max(0, wi.m) / cos_i times (1 - F) G1(wt, m) for the
 * refracted wt (transmit) or F G1(wo, m) for the reflected wo. An
 * independent route from bsdf_precompute's (Gauss-Legendre over the
 * visible-normal sampler's square). */
static double coating_reference(microfacet_kind dist, float alpha, float eta, double mu, bool transmit)
{
    microfacet d = microfacet_make(dist, alpha, true);
    vec3 wi = v3((float)sqrt(1.0 - mu * mu), 0.0f, (float)mu);
    const int nt = 600, np = 240;
    double sum = 0.0, dt = 0.5 * PI_D / nt, dp = 2.0 * PI_D / np;
    for (int a = 0; a < nt; ++a) {
        double th = (a + 0.5) * dt;
        for (int b = 0; b < np; ++b) {
            double ph = (b + 0.5) * dp;
            vec3 m = v3((float)(sin(th) * cos(ph)), (float)(sin(th) * sin(ph)), (float)cos(th));
            float im = v3_dot(wi, m);
            if (!(im > 0.0f)) continue;
            double dens = (double)(microfacet_D(&d, m) * microfacet_G1(&d, wi, m) * im) / mu;
            fresnel_dielectric_result fr = fresnel_dielectric(im, eta);
            double f = 0.0;
            if (transmit) {
                vec3 wt = v3_add(v3_scale(wi, -fr.eta_ti), v3_scale(m, im * fr.eta_ti + fr.cos_t));
                if (wt.z < 0.0f) f = (double)((1.0f - fr.F) * microfacet_G1(&d, wt, m));
            } else {
                vec3 wo = v3_reflect(wi, m);
                if (wo.z > 0.0f) f = (double)(fr.F * microfacet_G1(&d, wo, m));
            }
            sum += dens * f * sin(th) * dt * dp;
        }
    }
    return sum;
}

/* bsdf_precompute's transmittance table and internal reflectance against
 * coating_reference within 3e-4 (they agree to 5e-5: the midpoint rule's
 * error on lobes of width 0.3 at these steps and float rounding); the smooth limit (alpha 0.005) against the smooth plastic's
 * 1 - F and Fdr fit; and the whole BSDF's directional albedo at most 1. */
static void test_roughplastic_tables(void **state)
{
    (void)state;
    const int last = PN_ROUGH_TRANSMITTANCE_RES - 1;
    for (int k = 0; k < 2; ++k) {
        microfacet_kind dist = k ? MICROFACET_BECKMANN : MICROFACET_GGX;
        float eta = k ? 1.49f : 1.7f;
        bsdf b;
        memset(&b, 0, sizeof b);
        bsdf_set_defaults(&b, BSDF_ROUGHPLASTIC);
        b.distribution = dist;
        b.alpha.value = v3s(0.3f);
        b.int_ior = eta * b.ext_ior;
        bsdf_precompute(&b);
        const int knots[] = {3, 20, 40, 62};
        for (size_t i = 0; i < sizeof knots / sizeof knots[0]; ++i) {
            double mu = (double)knots[i] / last;
            double ref = coating_reference(dist, 0.3f, eta, mu, true);
            CHECK_CLOSE(b.rough_transmittance[knots[i]], ref, 0.0, 3e-4, "roughplastic transmittance");
        }
        double sum = 0.0;
        for (int i = 0; i <= last; ++i) {
            double mu = fmax(1e-6, (double)i / last);
            sum += coating_reference(dist, 0.3f, 1.0f / eta, mu, false) * mu;
        }
        CHECK_CLOSE(b.rough_internal_reflectance, 2.0 * sum / (last + 1), 0.0, 3e-4, "roughplastic Fdr_int");

        /* nearly smooth: t = 1 - F(mu) away from grazing (where masking takes over), and Fdr_int the smooth
         * plastic's fit within 3%: Mitsuba's rule, a mean over 64 cosines with both ends, is ~2% from the
         * integral, the fit within 0.6% of it */
        b.alpha.value = v3s(0.005f);
        bsdf_precompute(&b);
        for (int i = 13; i <= last; i += 10) {
            double mu = (double)i / last;
            CHECK_CLOSE(b.rough_transmittance[i], 1.0 - (double)fresnel_dielectric((float)mu, eta).F, 0.0, 5e-3,
                        "smooth-limit transmittance");
        }
        CHECK_CLOSE(b.rough_internal_reflectance, fresnel_diffuse_reflectance(1.0f / eta), 3e-2, 0.0,
                    "smooth-limit Fdr_int");
    }
    /* white base and coating: the directional albedo stays at most 1 (3 standard errors) */
    const float alphas[3] = {0.05f, 0.3f, 0.7f};
    for (int a = 0; a < 3; ++a)
        for (int w = 0; w < 3; ++w) {
            bsdf_closure c = rough_plastic(MICROFACET_GGX, alphas[a], 1.49f, true);
            c.reflectance = v3s(1.0f);
            albedo al = directional_albedo(&c, dir(0.15f + 0.4f * (float)w, 0.0f), 200000, false, 31u + (uint64_t)w);
            if (!(al.mean <= 1.0 + 3.0 * al.se))
                fail_msg("roughplastic alpha %.2f: albedo %.4f +- %.4f above 1", (double)alphas[a], al.mean, al.se);
        }
}

static void test_energy(void **state)
{
    (void)state;
    const float alphas[4] = {0.05f, 0.3f, 0.8f, 1.0f};
    const float cosines[4] = {1.0f, 0.7f, 0.4f, 0.15f};
    const int n = 20000;
    for (int kd = 0; kd < 2; ++kd)
        for (int v = 0; v < 2; ++v)
            for (int a = 0; a < 4; ++a)
                for (int t = 0; t < 4; ++t) {
                    /* F = 1 (eta = k = 0): only masking loses energy */
                    bsdf_closure c = rough(BSDF_ROUGHCONDUCTOR, kd ? MICROFACET_BECKMANN : MICROFACET_GGX,
                                           alphas[a], v == 1);
                    c.eta = v3s(0.0f);
                    c.k = v3s(0.0f);
                    albedo al = directional_albedo(&c, dir(cosines[t], 0.2f), n, false, (uint64_t)(a * 4 + t));
                    /* 4 standard errors (printed on failure) */
                    /* >= 0.97 at alpha 0.05 up to 66 degrees; at 81 degrees masking
                     * and the horizon take ~5% even of so smooth a surface */
                    bool low_ok = !(a == 0 && t < 3) || al.mean >= 0.97 - 4.0 * al.se;
                    if (!(al.mean <= 1.0 + 4.0 * al.se + 1e-6) || !low_ok) {
                        print_message("roughconductor albedo %.5f +- %.5f (kind %d visible %d alpha %.2f cos %.2f)\n",
                                      al.mean, al.se, kd, v, (double)alphas[a], (double)cosines[t]);
                        fail();
                    }
                    /* dielectric in importance mode: reflection + transmission <= 1 */
                    bsdf_closure dc = rough(BSDF_ROUGHDIELECTRIC, kd ? MICROFACET_BECKMANN : MICROFACET_GGX,
                                            alphas[a], v == 1);
                    for (int side = 0; side < 2; ++side) {
                        vec3 wi = dir(side ? -cosines[t] : cosines[t], 0.2f);
                        albedo ad = directional_albedo(&dc, wi, n, true, (uint64_t)(100 + a * 4 + t));
                        bool dlow_ok = !(a == 0 && t < 3) || ad.mean >= 0.97 - 4.0 * ad.se;
                        if (!(ad.mean <= 1.0 + 4.0 * ad.se + 1e-6) || !dlow_ok) { /* 1e-6: float rounding of weights that are exactly 1 */
                            print_message("roughdielectric albedo %.7f +- %.3g (kind %d visible %d alpha %.2f cos %.2f)\n",
                                          ad.mean, ad.se, kd, v, (double)alphas[a], (double)wi.z);
                            fail();
                        }
                    }
                }

    /* smooth dielectric: the two lobes' probabilities sum to 1, reflection's
     * is F, and transmission carries T / eta^2 in radiance mode */
    bsdf_closure dl = closure(BSDF_DIELECTRIC);
    dl.specular_transmittance = v3s(0.9f);
    for (int t = 0; t < 4; ++t)
        for (int side = 0; side < 2; ++side) {
            vec3 wi = dir(side ? -cosines[t] : cosines[t], 0.5f);
            bsdf_sample_rec rr, rt;
            assert_true(bsdf_sample(&dl, wi, 0.0f, v2(0.5f, 0.5f), &rr));
            bool has_t = bsdf_sample(&dl, wi, 0.99999994f, v2(0.5f, 0.5f), &rt);
            fresnel_dielectric_result fr = fresnel_dielectric(wi.z, 1.5f);
            CHECK_CLOSE(rr.pdf, fr.F, 1e-6, 0.0, "dielectric P(reflect)");
            assert_true(rr.delta && rr.wo.z == wi.z);
            if (fr.F < 1.0f) {
                assert_true(has_t && rt.delta);
                CHECK_CLOSE(rr.pdf + rt.pdf, 1.0, 0.0, 1e-6, "dielectric probabilities sum");
                CHECK_CLOSE(rt.weight.x, 0.9 * (double)(fr.eta_ti * fr.eta_ti), 1e-6, 0.0, "T / eta^2");
                CHECK_CLOSE(rt.eta, fr.eta_it, 1e-6, 0.0, "dielectric eta");
                assert_true(rt.wo.z * wi.z < 0.0f);
            } else {
                CHECK_CLOSE(rr.pdf, 1.0, 0.0, 0.0, "TIR reflects all");
            }
            assert_true(v3_is_zero(bsdf_eval(&dl, wi, rr.wo)));
            assert_true(bsdf_pdf(&dl, wi, rr.wo) == 0.0f);
        }
    assert_false(bsdf_has_smooth(&dl));

    /* rough dielectric at alpha 1e-3 reflects with the smooth Fresnel
     * probability (binomial, 5 sd) */
    bsdf_closure sm = rough(BSDF_ROUGHDIELECTRIC, MICROFACET_GGX, 1e-3f, true);
    vec3 wi = dir(0.5f, 0.0f);
    rng r = rng_make(99, 0, 0, 0);
    int refl = 0, ns = 20000;
    for (int i = 0; i < ns; ++i) {
        float u1 = rng_next_float(&r);
        bsdf_sample_rec rec;
        if (bsdf_sample(&sm, wi, u1, rng2(&r), &rec) && rec.wo.z > 0.0f) ++refl;
    }
    double F = (double)fresnel_dielectric(0.5f, 1.5f).F;
    CHECK_CLOSE((double)refl / ns, F, 0.0, 5.0 * sqrt(F * (1.0 - F) / ns), "rough -> smooth Fresnel");
}

/* ---- reciprocity -------------------------------------------------------- */

static void test_reciprocity(void **state)
{
    (void)state;
    bsdf_closure cs[14];
    int n = 0;
    cs[n++] = closure(BSDF_DIFFUSE);
    const float alphas[3] = {0.05f, 0.3f, 0.8f};
    for (int d = 0; d < 2; ++d)
        for (int a = 0; a < 3; ++a)
            for (int v = 0; v < 2; ++v)
                cs[n++] = rough(BSDF_ROUGHCONDUCTOR, d ? MICROFACET_BECKMANN : MICROFACET_GGX, alphas[a], v == 1);
    rng r = rng_make(3, 3, 3, 3);
    for (int i = 0; i < n; ++i)
        for (int s = 0; s < 2000; ++s) {
            vec3 a = square_to_cosine_hemisphere(rng2(&r)), b = square_to_cosine_hemisphere(rng2(&r));
            if (a.z < 1e-3f || b.z < 1e-3f) continue;
            vec3 fab = bsdf_eval(&cs[i], a, b), fba = bsdf_eval(&cs[i], b, a);
            /* f(a,b) = f(b,a): 1e-4 covers float rounding of the half vector */
            CHECK_CLOSE(fab.x / b.z, fba.x / a.z, 1e-4, 1e-30, "reciprocity x");
            CHECK_CLOSE(fab.z / b.z, fba.z / a.z, 1e-4, 1e-30, "reciprocity z");
        }
}

/* ---- degenerate inputs -------------------------------------------------- */

static void check_finite_outputs(const bsdf_closure *c, vec3 wi, vec3 wo, float u1, vec2 u2)
{
    vec3 f = bsdf_eval(c, wi, wo);
    float pdf = bsdf_pdf(c, wi, wo);
    assert_true(v3_is_finite(f) && f.x >= 0.0f && f.y >= 0.0f && f.z >= 0.0f);
    assert_true(isfinite(pdf) && pdf >= 0.0f);
    bsdf_sample_rec rec;
    if (bsdf_sample(c, wi, u1, u2, &rec)) {
        assert_true(v3_is_finite(rec.weight) && v3_is_finite(rec.wo));
        assert_true(rec.weight.x >= 0.0f && rec.weight.y >= 0.0f && rec.weight.z >= 0.0f);
        assert_true(isfinite(rec.pdf) && rec.pdf > 0.0f && isfinite(rec.eta) && rec.eta > 0.0f);
        CHECK_CLOSE(v3_length(rec.wo), 1.0, 0.0, 1e-3, "degenerate |wo|");
    } else {
        assert_true(rec.pdf == 0.0f && v3_is_zero(rec.weight));
    }
}

static void test_degenerate(void **state)
{
    (void)state;
    bsdf_closure cs[64];
    int n = 0;
    cs[n++] = closure(BSDF_DIFFUSE);
    cs[n++] = closure(BSDF_CONDUCTOR);
    cs[n++] = closure(BSDF_DIELECTRIC);
    cs[n++] = closure(BSDF_PLASTIC);
    const float alphas[2] = {1e-4f, 1.0f};
    for (int k = 0; k < 2; ++k)
        for (int d = 0; d < 2; ++d)
            for (int a = 0; a < 2; ++a)
                for (int v = 0; v < 2; ++v)
                    cs[n++] = rough(k ? BSDF_ROUGHDIELECTRIC : BSDF_ROUGHCONDUCTOR,
                                    d ? MICROFACET_BECKMANN : MICROFACET_GGX, alphas[a], v == 1);
    bsdf_closure idx = rough(BSDF_ROUGHDIELECTRIC, MICROFACET_GGX, 0.3f, true);
    idx.eta_rel = 1.0f; /* index matched: the straight-through direction is singular */
    cs[n++] = idx;
    bsdf_closure sdm = closure(BSDF_DIELECTRIC);
    sdm.eta_rel = 1.0f;
    cs[n++] = sdm;
    int base = n;
    for (int i = 0; i < base; ++i) { /* and every one twosided */
        cs[n] = cs[i];
        cs[n++].twosided = true;
    }
    const vec3 wis[8] = {v3(1.0f, 0.0f, 0.0f), v3(0.0f, 0.0f, 1.0f), v3(0.0f, 0.0f, -1.0f),
                         v3_normalize(v3(1.0f, 0.0f, 1e-7f)), v3_normalize(v3(1.0f, 1.0f, -1e-7f)),
                         v3(0.6f, 0.0f, -0.8f), v3(0.0f, 0.6f, 0.8f), v3(0.0f, -1.0f, 0.0f)};
    const float us[4] = {0.0f, 0.5f, 0.99999994f, 1e-7f};
    for (int i = 0; i < n; ++i)
        for (int w = 0; w < 8; ++w) {
            vec3 wi = wis[w];
            const vec3 wos[7] = {v3_neg(wi), wi, v3(-wi.x, -wi.y, wi.z), v3(0.0f, 0.0f, 1.0f),
                                 v3(0.0f, 0.0f, -1.0f), v3(1.0f, 0.0f, 0.0f), v3(-wi.x, -wi.y, -wi.z * 0.5f)};
            for (int o = 0; o < 7; ++o)
                for (int a = 0; a < 4; ++a)
                    for (int b = 0; b < 4; ++b)
                        check_finite_outputs(&cs[i], wi, v3_normalize(wos[o]), us[a], v2(us[b], us[(a + b) & 3]));
        }
}

/* ---- twosided ----------------------------------------------------------- */

static void test_twosided(void **state)
{
    (void)state;
    bsdf_closure c = rough(BSDF_ROUGHCONDUCTOR, MICROFACET_BECKMANN, 0.3f, true);
    bsdf_closure t = c;
    t.twosided = true;
    vec3 wi = dir(0.6f, 0.3f), wo = dir(0.8f, 2.5f);
    vec3 wi_b = v3(wi.x, wi.y, -wi.z), wo_b = v3(wo.x, wo.y, -wo.z);
    /* from below: black one-sided, the mirrored value twosided (exact) */
    assert_true(v3_is_zero(bsdf_eval(&c, wi_b, wo_b)));
    assert_true(bsdf_eval(&t, wi_b, wo_b).x == bsdf_eval(&c, wi, wo).x);
    assert_true(bsdf_pdf(&t, wi_b, wo_b) == bsdf_pdf(&c, wi, wo));
    bsdf_sample_rec a, b;
    assert_true(bsdf_sample(&t, wi_b, 0.3f, v2(0.2f, 0.7f), &a));
    assert_true(bsdf_sample(&c, wi, 0.3f, v2(0.2f, 0.7f), &b));
    assert_true(a.wo.z == -b.wo.z && a.wo.x == b.wo.x && a.weight.x == b.weight.x);
    /* dielectrics ignore the flag: they are two-sided already */
    bsdf_closure d = rough(BSDF_ROUGHDIELECTRIC, MICROFACET_GGX, 0.3f, true);
    bsdf_closure dt = d;
    dt.twosided = true;
    assert_true(bsdf_eval(&d, wi_b, wo).x == bsdf_eval(&dt, wi_b, wo).x);
}

/* ---- resolve ------------------------------------------------------------ */

static void test_resolve(void **state)
{
    (void)state;
    bsdf b;
    memset(&b, 0, sizeof b);
    bsdf_set_defaults(&b, BSDF_PLASTIC);
    b.reflectance.value = v3(0.1f, 0.2f, 0.3f);
    bsdf_closure c = bsdf_resolve(NULL, &b, v2(0.5f, 0.5f)); /* untextured: no scene needed */
    assert_int_equal(c.kind, BSDF_PLASTIC);
    CHECK_CLOSE(c.eta_rel, 1.49 / 1.000277, 1e-6, 0.0, "plastic eta_rel");
    CHECK_CLOSE(c.reflectance.z, 0.3, 1e-7, 0.0, "reflectance");
    bsdf_set_defaults(&b, BSDF_ROUGHCONDUCTOR);
    b.alpha.value = v3s(0.0f);
    c = bsdf_resolve(NULL, &b, v2(0.0f, 0.0f));
    CHECK_CLOSE(c.alpha, 1e-4, 1e-6, 0.0, "alpha clamped to 1e-4");
    assert_true(c.distribution == MICROFACET_BECKMANN && c.sample_visible);
    /* default material "none": F = 1 */
    bsdf_set_defaults(&b, BSDF_CONDUCTOR);
    c = bsdf_resolve(NULL, &b, v2(0.0f, 0.0f));
    bsdf_sample_rec rec;
    assert_true(bsdf_sample(&c, dir(0.5f, 0.0f), 0.5f, v2(0.5f, 0.5f), &rec));
    assert_true(rec.weight.x == 1.0f && rec.weight.z == 1.0f);
}

/* The rough dielectric's antithetic pairs (bsdf_sample_pair) and mirrored
 * samples (bsdf_sample_mirrored): the pair's first sample is bsdf_sample's
 * bit for bit; the shares sum to 1 (1/2 each without visible-normal
 * sampling, whose density of m is symmetric about the normal); the mirrored
 * sample's pdf is bsdf_pdf's at its direction; the paired and the mirrored
 * estimates of int f |cos_o| h(wo) have the plain estimate's expectation
 * for an h with even and odd parts (their means over N samples each agree
 * within 4 standard errors of the difference). From
 * above, below and near grazing. Printed: the paired variance of the odd
 * part over the plain one (measured 0.12-0.93: the lobe choice's share of
 * the variance stays, and bench/refraction_variance.py measures what the
 * pairs do to derivatives). */
static void test_antithetic_pair(void **state)
{
    (void)state;
    const bsdf_closure cs[4] = {rough(BSDF_ROUGHDIELECTRIC, MICROFACET_GGX, 0.1f, true),
                                rough(BSDF_ROUGHDIELECTRIC, MICROFACET_BECKMANN, 0.1f, true),
                                rough(BSDF_ROUGHDIELECTRIC, MICROFACET_BECKMANN, 0.3f, false),
                                rough(BSDF_ROUGHDIELECTRIC, MICROFACET_GGX, 0.05f, false)};
    const vec3 wis[3] = {dir(0.8f, 0.3f), dir(-0.5f, 1.0f), dir(0.15f, 2.0f)};
    assert_false(bsdf_has_pair(&(bsdf_closure){.kind = BSDF_ROUGHCONDUCTOR}));
    enum { N = 20000 };
    rng r = rng_make(11, 4, 5, 6);
    for (int ci = 0; ci < 4; ++ci)
        for (int wj = 0; wj < 3; ++wj) {
            const bsdf_closure *c = &cs[ci];
            vec3 wi = wis[wj];
            assert_true(bsdf_has_pair(c));
            /* sums over samples of the plain and paired estimates of h = 1 + wo.x + wo.y (full) and wo.x + wo.y (odd) */
            double m[3][2] = {{0.0}}, m2[3][2] = {{0.0}};
            for (int i = 0; i < N; ++i) {
                float u1 = rng_next_float(&r);
                vec2 u2 = rng2(&r);
                bsdf_sample_rec plain, pair[2];
                float share[2];
                bool ok[2];
                bool okp = bsdf_sample(c, wi, u1, u2, &plain);
                bsdf_sample_pair(c, wi, u1, u2, pair, share, ok);
                assert_true(okp == ok[0]);
                assert_memory_equal(&plain, &pair[0], sizeof plain);
                assert_true(fabsf(share[0] + share[1] - 1.0f) < 1e-6f || (share[0] == 0.0f && share[1] == 0.0f));
                if (!c->sample_visible && share[0] > 0.0f) assert_true(share[0] == 0.5f && share[1] == 0.5f);
                double est[3][2] = {{0.0}};
                bsdf_sample_rec mir;
                if (bsdf_sample_mirrored(c, wi, u1, u2, &mir)) {
                    double odd = (double)mir.wo.x + (double)mir.wo.y;
                    est[2][0] = (double)mir.weight.x * (1.0 + odd);
                    est[2][1] = (double)mir.weight.x * odd;
                    /* its pdf is the ordinary density at its direction (for MIS) */
                    check_close(mir.pdf, bsdf_pdf(c, wi, mir.wo), 2e-3, 1e-6, "mirrored pdf", __FILE__, __LINE__);
                }
                if (okp) {
                    double odd = (double)plain.wo.x + (double)plain.wo.y;
                    est[0][0] = (double)plain.weight.x * (1.0 + odd);
                    est[0][1] = (double)plain.weight.x * odd;
                }
                for (int k = 0; k < 2; ++k) {
                    if (!ok[k]) continue;
                    double odd = (double)pair[k].wo.x + (double)pair[k].wo.y;
                    est[1][0] += (double)share[k] * (double)pair[k].weight.x * (1.0 + odd);
                    est[1][1] += (double)share[k] * (double)pair[k].weight.x * odd;
                }
                for (int a = 0; a < 3; ++a)
                    for (int b = 0; b < 2; ++b) {
                        m[a][b] += est[a][b];
                        m2[a][b] += est[a][b] * est[a][b];
                    }
            }
            double var[3][2];
            for (int a = 0; a < 3; ++a)
                for (int b = 0; b < 2; ++b) {
                    m[a][b] /= N;
                    var[a][b] = m2[a][b] / N - m[a][b] * m[a][b];
                }
            for (int a = 1; a < 3; ++a)
                for (int b = 0; b < 2; ++b) {
                    double se = sqrt((var[0][b] + var[a][b]) / N);
                    if (!(fabs(m[0][b] - m[a][b]) < 4.0 * se + 1e-9))
                        fail_msg("closure %d wi %d h %d: plain %.5f %s %.5f (se %.5f)", ci, wj, b, m[0][b],
                                 a == 1 ? "paired" : "mirrored", m[a][b], se);
                }
            fprintf(stderr, "  closure %d wi %d: odd variance ratio %.3f\n", ci, wj, var[1][1] / var[0][1]);
        }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gamma_q),     cmocka_unit_test(test_closed_forms),
        cmocka_unit_test(test_consistency), cmocka_unit_test(test_reciprocity),
        cmocka_unit_test(test_twosided),    cmocka_unit_test(test_resolve),
        cmocka_unit_test(test_degenerate),  cmocka_unit_test(test_energy),
        cmocka_unit_test(test_chi2),
        cmocka_unit_test(test_anisotropic_reduces),
        cmocka_unit_test(test_roughplastic_tables),
        cmocka_unit_test(test_antithetic_pair),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
