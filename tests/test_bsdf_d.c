/* BSDF derivative tests: every partial of d_bsdf_eval and d_bsdf_delta
 * against central finite differences of the primal (bsdf_eval, and
 * weight * pdf of a delta bsdf_sample) over random configurations of every
 * kind; exact value outputs; zeros where the primal is zero; finite output
 * for degenerate inputs. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bsdfs/bsdf.h"
#include "bsdfs/fresnel.h"
#include "bsdfs/microfacet.h"
#include "math/rng.h"
#include "math/warp.h"

/* ---- configurations ------------------------------------------------------ */

static double urand(rng *r, double lo, double hi) { return lo + (hi - lo) * (double)rng_next_float(r); }

static vec3 rand_rgb(rng *r, double lo, double hi)
{
    float a = (float)urand(r, lo, hi), b = (float)urand(r, lo, hi);
    return v3(a, b, (float)urand(r, lo, hi));
}

/* roughplastic's coating tables for four (distribution, alpha, eta)
 * combinations, computed once (bsdf_precompute takes milliseconds). */
static const bsdf *rough_plastic_bsdf(uint32_t i)
{
    static bsdf b[4];
    static bool done = false;
    if (!done) {
        for (int k = 0; k < 4; ++k) {
            memset(&b[k], 0, sizeof b[k]);
            bsdf_set_defaults(&b[k], BSDF_ROUGHPLASTIC);
            b[k].distribution = (k & 1) ? MICROFACET_BECKMANN : MICROFACET_GGX;
            b[k].alpha.value = v3s((k & 2) ? 0.4f : 0.12f);
            b[k].int_ior = (k & 2) ? 1.9f : 1.4f;
            bsdf_precompute(&b[k]);
        }
        done = true;
    }
    return &b[i & 3u];
}

/* Points the closure at one of rough_plastic_bsdf's tables, with the alpha,
 * distribution and eta they were computed for. */
static void use_rough_plastic_tables(bsdf_closure *c, uint32_t i)
{
    const bsdf *b = rough_plastic_bsdf(i);
    c->alpha = b->alpha.value.x;
    c->distribution = b->distribution;
    c->eta_rel = b->int_ior / b->ext_ior;
    c->rough_t = b->rough_transmittance;
    c->rough_fdr_int = b->rough_internal_reflectance;
}

/* A random closure of `kind` with every parameter set (also those the kind
 * ignores, so their partials are checked to be zero). Roughness 0.1 - 0.8,
 * log-uniform: below ~0.1 the lobe is narrower than any finite-difference
 * step that float evaluation tolerates (see coordinate_step). */
static bsdf_closure random_closure(bsdf_kind kind, rng *r)
{
    bsdf_closure c;
    memset(&c, 0, sizeof c);
    c.kind = kind;
    c.twosided = rng_next_float(r) < 0.5f;
    c.reflectance = rand_rgb(r, 0.1, 0.9);
    c.specular_reflectance = rand_rgb(r, 0.3, 1.0);
    c.specular_transmittance = rand_rgb(r, 0.3, 1.0);
    c.alpha = (float)exp(urand(r, log(0.1), log(0.8)));
    c.distribution = rng_next_float(r) < 0.5f ? MICROFACET_GGX : MICROFACET_BECKMANN;
    c.sample_visible = rng_next_float(r) < 0.5f;
    c.eta = rand_rgb(r, 0.15, 2.5);
    c.k = rand_rgb(r, 0.3, 5.0);
    c.nonlinear = rng_next_float(r) < 0.5f;
    if (kind == BSDF_DIELECTRIC || kind == BSDF_ROUGHDIELECTRIC) {
        /* both kinds of interface: wi below also swaps eta */
        c.eta_rel = (float)urand(r, 1.15, 2.0);
        if (rng_next_float(r) < 0.3f) c.eta_rel = 1.0f / c.eta_rel;
    } else {
        c.eta_rel = (float)urand(r, 1.15, 2.0);
    }
    if (kind == BSDF_ROUGHPLASTIC) use_rough_plastic_tables(&c, rng_next_u32(r));
    return c;
}

/* (cos_i, cos_o, cos_io) and the sign of sin(phi) rebuilt into directions in
 * double precision: wi = (sin_i, 0, cos_i), wo = (sin_o cos phi, sin_o sin
 * phi, cos_o), cos phi = (cos_io - cos_i cos_o) / (sin_i sin_o). False when
 * the coordinates name no pair of directions. */
typedef struct coords {
    double ci, co, cio, sgn;
} coords;

static bool make_dirs(coords g, vec3 *wi, vec3 *wo)
{
    if (!(fabs(g.ci) < 1.0) || !(fabs(g.co) < 1.0)) return false;
    double si = sqrt(1.0 - g.ci * g.ci), so = sqrt(1.0 - g.co * g.co);
    double cphi = (g.cio - g.ci * g.co) / (si * so);
    if (!(fabs(cphi) <= 1.0)) return false;
    double sphi = g.sgn * sqrt(1.0 - cphi * cphi);
    *wi = v3((float)si, 0.0f, (float)g.ci);
    *wo = v3((float)(so * cphi), (float)(so * sphi), (float)g.co);
    return true;
}

static coords coords_of(vec3 wi, vec3 wo)
{
    coords g;
    g.ci = (double)wi.z;
    g.co = (double)wo.z;
    g.cio = (double)wi.x * (double)wo.x + (double)wi.y * (double)wo.y + (double)wi.z * (double)wo.z;
    /* sign of sin(phi) with wi's azimuth as phi = 0 */
    double cr = (double)wi.x * (double)wo.y - (double)wi.y * (double)wo.x;
    g.sgn = cr < 0.0 ? -1.0 : 1.0;
    return g;
}

static coords coord_add(coords g, int k, double h)
{
    if (k == 0) g.ci += h;
    else if (k == 1) g.co += h;
    else g.cio += h;
    return g;
}

/* ---- parameters ---------------------------------------------------------- */

enum { P_REFL, P_SPEC_R, P_SPEC_T, P_ALPHA, P_ETA, P_K, P_COUNT };
static const char *const param_name[P_COUNT] = {"reflectance", "specular_reflectance", "specular_transmittance",
                                                "alpha", "eta", "k"};

static vec3 d_param(const bsdf_eval_d *d, int p)
{
    switch (p) {
    case P_REFL: return d->reflectance;
    case P_SPEC_R: return d->specular_reflectance;
    case P_SPEC_T: return d->specular_transmittance;
    case P_ALPHA: return d->alpha;
    case P_ETA: return d->eta;
    default: return d->k;
    }
}

static vec3 d_coord(const bsdf_eval_d *d, int k) { return k == 0 ? d->cos_i : (k == 1 ? d->cos_o : d->cos_io); }

/* Finite-difference step of parameter p: the RGB ones move all channels at
 * once (channel c of the value depends only on channel c), by a step small
 * against their range; alpha and the conductor's eta, k relatively. */
static double param_step(const bsdf_closure *c, int p)
{
    switch (p) {
    case P_REFL: return 1e-3;
    case P_SPEC_R:
    case P_SPEC_T: return 1e-2; /* the value is linear in them */
    case P_ALPHA: return 3e-4 * (double)c->alpha;
    case P_ETA: return 1e-3 * fmax((double)v3_max_comp(c->eta), 0.1);
    default: return 1e-3 * fmax((double)v3_max_comp(c->k), 0.1);
    }
}

static bsdf_closure param_add(bsdf_closure c, int p, double h)
{
    float f = (float)h;
    switch (p) {
    case P_REFL: c.reflectance = v3_add(c.reflectance, v3s(f)); break;
    case P_SPEC_R: c.specular_reflectance = v3_add(c.specular_reflectance, v3s(f)); break;
    case P_SPEC_T: c.specular_transmittance = v3_add(c.specular_transmittance, v3s(f)); break;
    case P_ALPHA: c.alpha += f; break;
    case P_ETA: c.eta = v3_add(c.eta, v3s(f)); break;
    default: c.k = v3_add(c.k, v3s(f)); break;
    }
    return c;
}

/* ---- comparison ---------------------------------------------------------- */

typedef struct dvec {
    double v[3];
} dvec;

static dvec dv_of(vec3 a)
{
    dvec r;
    r.v[0] = (double)a.x;
    r.v[1] = (double)a.y;
    r.v[2] = (double)a.z;
    return r;
}

static double vmax_abs(vec3 a) { return fmax(fabs((double)a.x), fmax(fabs((double)a.y), fabs((double)a.z))); }

typedef struct stats {
    long checked, kinks, failed;
    double worst; /* largest |analytic - fd| / tolerance seen */
} stats;

/* Compares analytic partials `a` (per channel) with central differences
 * taken at steps h and h/2: where those two disagree by more than 5% (plus
 * the noise floor), a kink lies within the stencil (total internal
 * reflection, a masking side test flipping, a cut-off) and the partial is
 * not compared but counted. Otherwise |a - fd| must stay below
 * rel |fd| + floor, fd the Richardson extrapolation of the two. */
static void compare(stats *s, const char *what, const bsdf_closure *c, vec3 a, dvec fd1, dvec fd2, double rel,
                    double floor)
{
    for (int j = 0; j < 3; ++j) {
        double av = (double)v3_get(a, j);
        if (!isfinite(av)) {
            ++s->failed;
            print_message("%s kind %d ch %d: analytic %g not finite\n", what, (int)c->kind, j, av);
            continue;
        }
        if (fabs(fd1.v[j] - fd2.v[j]) > 0.05 * fabs(fd2.v[j]) + 2.0 * floor) {
            ++s->kinks;
            continue;
        }
        ++s->checked;
        /* Richardson: (4 fd(h/2) - fd(h)) / 3 cancels the h^2 error term */
        double fd = (4.0 * fd2.v[j] - fd1.v[j]) / 3.0;
        double tol = rel * fabs(fd) + floor;
        double ratio = fabs(av - fd) / tol;
        if (ratio > s->worst) s->worst = ratio;
        if (ratio > 1.0) {
            ++s->failed;
            if (s->failed <= 10)
                print_message("%s kind %d ch %d: analytic %.7g fd %.7g (h/2 %.7g, h %.7g) tol %.3g "
                              "[alpha %g dist %d vis %d two %d eta_rel %g]\n",
                              what, (int)c->kind, j, av, fd, fd2.v[j], fd1.v[j], tol, (double)c->alpha,
                              (int)c->distribution, (int)c->sample_visible, (int)c->twosided,
                              (double)c->eta_rel);
        }
    }
}

/* ---- d_bsdf_eval --------------------------------------------------------- */

static bool eval_at(const bsdf_closure *c, coords g, dvec *out, double *vmax)
{
    vec3 wi, wo;
    if (!make_dirs(g, &wi, &wo)) return false;
    vec3 v = bsdf_eval(c, wi, wo);
    *out = dv_of(v);
    *vmax = fmax(*vmax, vmax_abs(v));
    return true;
}

static dvec central(dvec p, dvec m, double h)
{
    dvec r;
    for (int j = 0; j < 3; ++j) r.v[j] = (p.v[j] - m.v[j]) / (2.0 * h);
    return r;
}

/* Step for the direction coordinates. 1e-3 leaves float rounding of the
 * value (~1e-6 relative after the Fresnel and microfacet arithmetic) at
 * ~1e-3 of the value's scale per unit step. A microfacet lobe varies on the
 * scale alpha^2 in cos_h (and so in the coordinates), so for rough kinds the
 * step shrinks with alpha^2 to keep the O(h^2) truncation error below 1e-3:
 * h = 0.03 alpha^2 at most. */
static double coordinate_step(const bsdf_closure *c)
{
    double h = 1e-3;
    if (c->kind == BSDF_ROUGHCONDUCTOR || c->kind == BSDF_ROUGHDIELECTRIC || c->kind == BSDF_ROUGHPLASTIC)
        h = fmin(h, 0.03 * (double)c->alpha * (double)c->alpha);
    return h;
}

/* True when the stencil +-h around g stays away from the hemisphere
 * boundaries (cos_i, cos_o = 0: the lobes switch), the poles (sin = 0: the
 * reconstruction degenerates) and the edge of the valid cos_io range. */
static bool stencil_ok(coords g, double h)
{
    double m = 4.0 * h + 1e-3;
    if (fabs(g.ci) < m || fabs(g.co) < m || fabs(g.ci) > 1.0 - m || fabs(g.co) > 1.0 - m) return false;
    for (int k = 0; k < 3; ++k)
        for (int s = -1; s <= 1; s += 2) {
            coords p = coord_add(g, k, s * h);
            double psi = sqrt(fmax(1.0 - p.ci * p.ci, 0.0)), pso = sqrt(fmax(1.0 - p.co * p.co, 0.0));
            double cphi = (p.cio - p.ci * p.co) / (psi * pso);
            if (!(fabs(cphi) < 1.0 - 1e-3)) return false;
        }
    return true;
}

/* Rough dielectric: the microfacet Fresnel term has a square-root kink at the
 * critical angle; keep cos_t^2 at the centre 0.03 from zero (a stencil step
 * moves it by O(h) <= ~4e-3). */
static bool away_from_tir(const bsdf_closure *c, vec3 wi, vec3 wo)
{
    if (c->kind != BSDF_ROUGHDIELECTRIC) return true;
    bool reflect = wi.z * wo.z > 0.0f;
    float eta = wi.z > 0.0f ? c->eta_rel : 1.0f / c->eta_rel;
    vec3 h = reflect ? v3_add(wi, wo) : v3_fma(wi, wo, eta);
    float l = v3_length(h);
    if (!(l > 1e-3f)) return false;
    float x = fabsf(v3_dot(wi, h)) / l;
    float eta_ti = wi.z > 0.0f ? 1.0f / c->eta_rel : c->eta_rel;
    float ct2 = 1.0f - (1.0f - x * x) * eta_ti * eta_ti;
    return fabsf(ct2) > 0.03f;
}

/* roughplastic: the coating's transmittance is interpolated linearly
 * between 64 cosines, so the value has a kink at each; keep cos_i and cos_o
 * 4h from them. */
static bool away_from_knots(const bsdf_closure *c, coords g, double h)
{
    if (c->kind != BSDF_ROUGHPLASTIC) return true;
    const double n = PN_ROUGH_TRANSMITTANCE_RES - 1;
    double xi = fabs(g.ci) * n, xo = fabs(g.co) * n;
    return fabs(xi - round(xi)) > (4.0 * h + 1e-4) * n && fabs(xo - round(xo)) > (4.0 * h + 1e-4) * n;
}

/* Whether the non-delta value of `kind` depends on parameter p at all (the
 * partial of a parameter it does not read must be exactly zero). */
static bool eval_uses(bsdf_kind kind, int p)
{
    switch (kind) {
    case BSDF_DIFFUSE: return p == P_REFL;
    case BSDF_ROUGHCONDUCTOR: return p == P_SPEC_R || p == P_ALPHA || p == P_ETA || p == P_K;
    case BSDF_ROUGHDIELECTRIC: return p == P_SPEC_R || p == P_SPEC_T || p == P_ALPHA;
    case BSDF_PLASTIC: return p == P_REFL; /* specular_reflectance: delta lobe only */
    case BSDF_ROUGHPLASTIC: return p == P_REFL || p == P_SPEC_R;
    case BSDF_CONDUCTOR:
    case BSDF_DIELECTRIC:
    case BSDF_THINDIELECTRIC:
    case BSDF_BLENDBSDF:
    case BSDF_MASK:
    case BSDF_NORMALMAP: /* nesting kinds: their nested bsdfs' parameters (test_shading_nested) */
    case BSDF_BUMPMAP:
    case BSDF_KIND_COUNT:
        return false;
    }
    return false;
}

typedef struct eval_counts {
    stats coord, param;
    long configs, zero_configs, nonzero_configs, skipped;
} eval_counts;

static void check_eval_config(const bsdf_closure *c, vec3 wi0, vec3 wo0, eval_counts *n)
{
    coords g = coords_of(wi0, wo0);
    double h = coordinate_step(c);
    if (!stencil_ok(g, h)) {
        ++n->skipped;
        return;
    }
    vec3 wi, wo;
    make_dirs(g, &wi, &wo);
    if (!away_from_tir(c, wi, wo) || !away_from_knots(c, g, h)) {
        ++n->skipped;
        return;
    }
    ++n->configs;
    bsdf_eval_d d;
    vec3 v = d_bsdf_eval(c, wi, wo, &d);
    vec3 v_ref = bsdf_eval(c, wi, wo);
    /* the value is the primal's, bit for bit */
    assert_true(v.x == v_ref.x && v.y == v_ref.y && v.z == v_ref.z);
    if (v_ref.x == 0.0f && v_ref.y == 0.0f && v_ref.z == 0.0f) {
        /* every parameter is positive, so a zero value is a structural zero
         * (wrong hemisphere, no microfacet): all partials are zero too */
        ++n->zero_configs;
        const float *p = (const float *)&d;
        for (size_t i = 0; i < sizeof d / sizeof(float); ++i) assert_true(p[i] == 0.0f);
        return;
    }
    ++n->nonzero_configs;
    for (int p = 0; p < P_COUNT; ++p)
        if (!eval_uses(c->kind, p)) assert_true(v3_is_zero(d_param(&d, p)));
    /* Noise floor of the Richardson estimate (4 fd(h/2) - fd(h)) / 3: with an
     * error e in each of its four evaluations it is off by up to 3 e / h.
     * e has two parts: float rounding inside the primal, ~1e-6 of the
     * value's largest channel (measured over these kinds: ~20 ulp after the
     * Fresnel and microfacet arithmetic), and the rounding of the rebuilt
     * directions to float (~6e-8 per component), which moves each coordinate
     * by up to ~1.5e-7 and the value by that times its largest partial. */
    dvec fd1[3], fd2[3];
    double vmax = vmax_abs(v), gmax = 0.0;
    for (int k = 0; k < 3; ++k) {
        dvec p1, m1, p2, m2;
        if (!eval_at(c, coord_add(g, k, h), &p1, &vmax) || !eval_at(c, coord_add(g, k, -h), &m1, &vmax) ||
            !eval_at(c, coord_add(g, k, 0.5 * h), &p2, &vmax) || !eval_at(c, coord_add(g, k, -0.5 * h), &m2, &vmax))
            fail_msg("stencil rebuild failed after stencil_ok");
        fd1[k] = central(p1, m1, h);
        fd2[k] = central(p2, m2, 0.5 * h);
        for (int j = 0; j < 3; ++j) gmax = fmax(gmax, fabs(fd2[k].v[j]));
    }
    static const char *const cname[3] = {"d/dcos_i", "d/dcos_o", "d/dcos_io"};
    for (int k = 0; k < 3; ++k)
        compare(&n->coord, cname[k], c, d_coord(&d, k), fd1[k], fd2[k], 2e-3, 3.0 * (1e-6 * vmax + 1.5e-7 * gmax) / h);
    for (int p = 0; p < P_COUNT; ++p) {
        /* roughplastic's alpha is no parameter: its coating tables depend on it */
        if (c->kind == BSDF_ROUGHPLASTIC && p == P_ALPHA) continue;
        double hp = param_step(c, p);
        double pmax = vmax_abs(v);
        bsdf_closure cp1 = param_add(*c, p, hp), cm1 = param_add(*c, p, -hp);
        bsdf_closure cp2 = param_add(*c, p, 0.5 * hp), cm2 = param_add(*c, p, -0.5 * hp);
        vec3 vp1 = bsdf_eval(&cp1, wi, wo), vm1 = bsdf_eval(&cm1, wi, wo);
        vec3 vp2 = bsdf_eval(&cp2, wi, wo), vm2 = bsdf_eval(&cm2, wi, wo);
        pmax = fmax(pmax, fmax(vmax_abs(vp1), vmax_abs(vm1)));
        dvec f1 = central(dv_of(vp1), dv_of(vm1), hp), f2 = central(dv_of(vp2), dv_of(vm2), 0.5 * hp);
        /* the same floor without the direction rounding (the directions are
         * fixed here); the float parameter steps differ from hp by up to
         * 6e-8 p / hp ~ 2e-4 relative, inside the 2e-3 tolerance */
        compare(&n->param, param_name[p], c, d_param(&d, p), f1, f2, 2e-3, 3e-6 * pmax / hp);
    }
}

static void report(const char *what, const stats *s)
{
    print_message("%-28s checked %7ld  kinks %5ld  failed %ld  worst err/tol %.3f\n", what, s->checked, s->kinks,
                  s->failed, s->worst);
}

static const bsdf_kind smooth_kinds[] = {BSDF_DIFFUSE, BSDF_ROUGHCONDUCTOR, BSDF_ROUGHDIELECTRIC, BSDF_PLASTIC,
                                         BSDF_ROUGHPLASTIC};

static void test_eval_fd(void **state)
{
    (void)state;
    for (size_t ki = 0; ki < sizeof smooth_kinds / sizeof smooth_kinds[0]; ++ki) {
        bsdf_kind kind = smooth_kinds[ki];
        rng r = rng_make(0x5eed0001u, (uint64_t)kind, 0, 0);
        eval_counts n;
        memset(&n, 0, sizeof n);
        for (int it = 0; it < 24000; ++it) {
            bsdf_closure c = random_closure(kind, &r);
            vec3 wi = square_to_uniform_sphere(v2(rng_next_float(&r), rng_next_float(&r)));
            vec3 wo = square_to_uniform_sphere(v2(rng_next_float(&r), rng_next_float(&r)));
            /* half the directions from the BSDF's own sampler, so narrow
             * lobes are hit where their value is not negligible */
            if (it % 2 == 0) {
                bsdf_sample_rec rec;
                float u1 = rng_next_float(&r);
                vec2 u2 = v2(rng_next_float(&r), rng_next_float(&r));
                if (bsdf_sample(&c, wi, u1, u2, &rec) && !rec.delta) wo = rec.wo;
            }
            check_eval_config(&c, wi, wo, &n);
        }
        char name[64];
        snprintf(name, sizeof name, "eval kind %d coords", (int)kind);
        report(name, &n.coord);
        snprintf(name, sizeof name, "eval kind %d params", (int)kind);
        report(name, &n.param);
        print_message("  configs %ld (nonzero %ld, zero %ld), skipped near kinks %ld\n", n.configs,
                      n.nonzero_configs, n.zero_configs, n.skipped);
        assert_int_equal(n.coord.failed, 0);
        assert_int_equal(n.param.failed, 0);
        /* the comparison must not be vacuous: most configurations compared,
         * few partials lost to detected kinks */
        assert_true(n.nonzero_configs > 1500);
        assert_true(n.coord.kinks * 50 < n.coord.checked);
        assert_true(n.param.kinks * 50 < n.param.checked);
    }
}

/* ---- anisotropic roughconductor ------------------------------------------
 * Its value depends on (cos_i, cos_o, cos_io, tan_i, tan_o), which are not
 * independent (two unit directions in a fixed frame have four degrees of
 * freedom), so the partials are those of one smooth extension and only
 * their combination along a real motion is meaningful. The test moves wi
 * (and then wo) along great circles, in the two directions tangent to the
 * sphere, and compares the central difference of bsdf_eval with
 *   d/dh = cos_i' dv/dcos_i + tan_i' dv/dtan_i + cos_io' dv/dcos_io
 * (cos_i' = e.z, tan_i' = e.x, cos_io' = e.wo for a motion e of wi). A
 * rotation of the frame is such a joint motion of both directions. */

static vec3 great_circle(vec3 w, vec3 e, double h)
{
    double c = cos(h), s = sin(h);
    return v3((float)(c * (double)w.x + s * (double)e.x), (float)(c * (double)w.y + s * (double)e.y),
              (float)(c * (double)w.z + s * (double)e.z));
}

static void test_eval_fd_anisotropic(void **state)
{
    (void)state;
    rng r = rng_make(0x5eed0002u, 7, 0, 0);
    stats dir, par;
    memset(&dir, 0, sizeof dir);
    memset(&par, 0, sizeof par);
    long configs = 0, zero = 0;
    for (int it = 0; it < 24000; ++it) {
        bsdf_closure c = random_closure(BSDF_ROUGHCONDUCTOR, &r);
        c.anisotropic = true;
        c.alpha_v = (float)exp(urand(&r, log(0.1), log(0.8)));
        vec3 wi = square_to_uniform_sphere(v2(rng_next_float(&r), rng_next_float(&r)));
        vec3 wo = square_to_uniform_sphere(v2(rng_next_float(&r), rng_next_float(&r)));
        if (it % 2 == 0) {
            bsdf_sample_rec rec;
            if (bsdf_sample(&c, wi, 0.5f, v2(rng_next_float(&r), rng_next_float(&r)), &rec)) wo = rec.wo;
        }
        double amin = fmin((double)c.alpha, (double)c.alpha_v);
        double h = fmin(1e-3, 0.03 * amin * amin);
        double m = 4.0 * h + 1e-3;
        if (fabs((double)wi.z) < m || fabs((double)wo.z) < m) continue;
        bsdf_eval_d d;
        vec3 v = d_bsdf_eval(&c, wi, wo, &d);
        vec3 v_ref = bsdf_eval(&c, wi, wo);
        assert_true(v.x == v_ref.x && v.y == v_ref.y && v.z == v_ref.z);
        ++configs;
        if (v3_is_zero(v_ref)) {
            ++zero;
            const float *pd = (const float *)&d;
            for (size_t i = 0; i < sizeof d / sizeof(float); ++i) assert_true(pd[i] == 0.0f);
            continue;
        }
        assert_true(v3_is_zero(d.reflectance) && v3_is_zero(d.specular_transmittance));
        /* Float rounding of the primal: ~1e-6 of the value, except in
         * Beckmann's tail, where exp(-q) turns the rounding of its exponent
         * q (a few ulp of q) into q times that relative error of the value
         * (q reaches 80 before the cut-off); the floors below scale with it. */
        vec3 mh = v3_normalize(v3_add(wi, wo));
        double qb = 0.0;
        if (c.distribution == MICROFACET_BECKMANN)
            qb = ((double)(mh.x * mh.x) / ((double)c.alpha * (double)c.alpha) +
                 (double)(mh.y * mh.y) / ((double)c.alpha_v * (double)c.alpha_v)) / (double)(mh.z * mh.z);
        double vrel = 1e-6 * (1.0 + qb);
        /* the four motions: wi along its two tangents, then wo along its */
        for (int k = 0; k < 4; ++k) {
            bool move_i = k < 2;
            vec3 w = move_i ? wi : wo;
            frame tf = frame_from_normal(w);
            vec3 e = (k & 1) ? tf.t : tf.s;
            vec3 other = move_i ? wo : wi;
            dvec vals[4];
            const double hs[4] = {h, -h, 0.5 * h, -0.5 * h};
            double vmax = vmax_abs(v);
            for (int q = 0; q < 4; ++q) {
                vec3 wm = great_circle(w, e, hs[q]);
                vec3 f = move_i ? bsdf_eval(&c, wm, wo) : bsdf_eval(&c, wi, wm);
                vals[q] = dv_of(f);
                vmax = fmax(vmax, vmax_abs(f));
            }
            dvec fd1 = central(vals[0], vals[1], h), fd2 = central(vals[2], vals[3], 0.5 * h);
            vec3 a = move_i ? v3_add(v3_add(v3_scale(d.cos_i, e.z), v3_scale(d.tan_i, e.x)),
                                     v3_scale(d.cos_io, v3_dot(e, other)))
                            : v3_add(v3_add(v3_scale(d.cos_o, e.z), v3_scale(d.tan_o, e.x)),
                                     v3_scale(d.cos_io, v3_dot(e, other)));
            double gmax = 0.0;
            for (int j = 0; j < 3; ++j) gmax = fmax(gmax, fabs(fd2.v[j]));
            /* The three terms of the analytic sum can be far larger than the
             * sum (near the lobe's peak, where the directional derivative
             * vanishes), and each carries float rounding of ~1e-6 of itself
             * (measured against a double-precision evaluation: at most
             * 1.2e-6 of the terms' sum over 2e5 Beckmann configurations), so
             * 3e-6 of that sum joins the floor. */
            vec3 ci_t = move_i ? d.cos_i : d.cos_o, ti_t = move_i ? d.tan_i : d.tan_o;
            double terms = 0.0;
            for (int j = 0; j < 3; ++j)
                terms = fmax(terms, fabs((double)v3_get(ci_t, j) * (double)e.z) +
                                        fabs((double)v3_get(ti_t, j) * (double)e.x) +
                                        fabs((double)v3_get(d.cos_io, j) * (double)v3_dot(e, other)));
            compare(&dir, move_i ? "aniso d/dwi" : "aniso d/dwo", &c, a, fd1, fd2, 2e-3,
                    3.0 * (vrel * vmax + 1.5e-7 * gmax) / h + 3e-6 * terms);
        }
        /* parameters: specular_reflectance, alpha_u, alpha_v, eta, k */
        for (int p = 0; p < 5; ++p) {
            double hp;
            bsdf_closure cp[4];
            for (int q = 0; q < 4; ++q) cp[q] = c;
            const double sc[4] = {1.0, -1.0, 0.5, -0.5};
            vec3 an;
            const char *nm;
            switch (p) {
            case 0: hp = param_step(&c, P_SPEC_R); an = d.specular_reflectance; nm = "aniso specular_reflectance";
                for (int q = 0; q < 4; ++q) cp[q] = param_add(c, P_SPEC_R, sc[q] * hp);
                break;
            case 1: hp = 3e-4 * (double)c.alpha; an = d.alpha; nm = "aniso alpha_u";
                for (int q = 0; q < 4; ++q) cp[q].alpha += (float)(sc[q] * hp);
                break;
            case 2: hp = 3e-4 * (double)c.alpha_v; an = d.alpha_v; nm = "aniso alpha_v";
                for (int q = 0; q < 4; ++q) cp[q].alpha_v += (float)(sc[q] * hp);
                break;
            case 3: hp = param_step(&c, P_ETA); an = d.eta; nm = "aniso eta";
                for (int q = 0; q < 4; ++q) cp[q] = param_add(c, P_ETA, sc[q] * hp);
                break;
            default: hp = param_step(&c, P_K); an = d.k; nm = "aniso k";
                for (int q = 0; q < 4; ++q) cp[q] = param_add(c, P_K, sc[q] * hp);
                break;
            }
            vec3 f[4];
            double pmax = vmax_abs(v);
            for (int q = 0; q < 4; ++q) {
                f[q] = bsdf_eval(&cp[q], wi, wo);
                pmax = fmax(pmax, vmax_abs(f[q]));
            }
            dvec f1 = central(dv_of(f[0]), dv_of(f[1]), hp), f2 = central(dv_of(f[2]), dv_of(f[3]), 0.5 * hp);
            compare(&par, nm, &c, an, f1, f2, 2e-3, 3.0 * vrel * pmax / hp);
        }
    }
    report("eval aniso directions", &dir);
    report("eval aniso params", &par);
    print_message("  configs %ld (zero %ld)\n", configs, zero);
    assert_int_equal(dir.failed, 0);
    assert_int_equal(par.failed, 0);
    assert_true(configs - zero > 3000);
    assert_true(dir.kinks * 50 < dir.checked);
    assert_true(par.kinks * 50 < par.checked);
}

/* ---- d_bsdf_delta -------------------------------------------------------- */

typedef struct delta_case {
    bsdf_kind kind;
    float u1;     /* fixed lobe choice */
    bool reflect; /* the lobe it must pick */
    const char *name;
} delta_case;

/* u1 = 0 picks reflection wherever F > 0; u1 just below 1 picks refraction
 * wherever F < u1 (checked per stencil point). */
static const delta_case delta_cases[] = {
    {BSDF_CONDUCTOR, 0.5f, true, "conductor"},
    {BSDF_DIELECTRIC, 0.0f, true, "dielectric reflection"},
    {BSDF_DIELECTRIC, 0.99999994f, false, "dielectric refraction"},
    {BSDF_PLASTIC, 0.0f, true, "plastic specular"},
    {BSDF_THINDIELECTRIC, 0.0f, true, "thindielectric reflection"},
    {BSDF_THINDIELECTRIC, 0.99999994f, false, "thindielectric transmission"},
};

static vec3 wi_of(double ci) { return v3((float)sqrt(1.0 - ci * ci), 0.0f, (float)ci); }

/* weight * pdf of the delta sample drawn at wi_of(ci) with the case's u1;
 * false when no sample or the other lobe comes out */
static bool delta_value(const bsdf_closure *c, const delta_case *dc, double ci, dvec *out, double *vmax)
{
    if (!(fabs(ci) < 1.0)) return false;
    vec3 wi = wi_of(ci);
    bsdf_sample_rec rec;
    if (!bsdf_sample(c, wi, dc->u1, v2(0.5f, 0.5f), &rec) || !rec.delta) return false;
    if ((rec.wo.z * wi.z > 0.0f) != dc->reflect) return false;
    vec3 v = v3_scale(rec.weight, rec.pdf);
    *out = dv_of(v);
    *vmax = fmax(*vmax, vmax_abs(v));
    return true;
}

static void test_delta_fd(void **state)
{
    (void)state;
    for (size_t ci_ = 0; ci_ < sizeof delta_cases / sizeof delta_cases[0]; ++ci_) {
        const delta_case *dc = &delta_cases[ci_];
        rng r = rng_make(0x5eed0002u, (uint64_t)ci_, 0, 0);
        stats sc, sp;
        memset(&sc, 0, sizeof sc);
        memset(&sp, 0, sizeof sp);
        long configs = 0, no_lobe = 0;
        const double h = 1e-3; /* the values are smooth in cos_i on the scale 0.1 */
        for (int it = 0; it < 12000; ++it) {
            bsdf_closure c = random_closure(dc->kind, &r);
            double ci = urand(&r, -1.0, 1.0);
            double m = 4.0 * h + 1e-3;
            if (fabs(ci) < m || fabs(ci) > 1.0 - m) continue;
            if (dc->kind == BSDF_DIELECTRIC) {
                /* Fresnel's square-root kink at the critical angle */
                double eta_ti = ci > 0.0 ? 1.0 / (double)c.eta_rel : (double)c.eta_rel;
                if (fabs(1.0 - (1.0 - ci * ci) * eta_ti * eta_ti) < 0.03) continue;
            }
            vec3 wi = wi_of(ci);
            bsdf_sample_rec rec;
            if (!bsdf_sample(&c, wi, dc->u1, v2(0.5f, 0.5f), &rec) || !rec.delta ||
                (rec.wo.z * wi.z > 0.0f) != dc->reflect) {
                ++no_lobe;
                continue;
            }
            ++configs;
            bsdf_eval_d d;
            vec3 v = d_bsdf_delta(&c, wi, &rec, &d);
            vec3 ref = v3_scale(rec.weight, rec.pdf);
            assert_true(v.x == ref.x && v.y == ref.y && v.z == ref.z);
            /* the outgoing direction is a function of cos_i */
            assert_true(v3_is_zero(d.cos_o) && v3_is_zero(d.cos_io));
            dvec p1, m1, p2, m2;
            double vmax = vmax_abs(v);
            if (!delta_value(&c, dc, ci + h, &p1, &vmax) || !delta_value(&c, dc, ci - h, &m1, &vmax) ||
                !delta_value(&c, dc, ci + 0.5 * h, &p2, &vmax) || !delta_value(&c, dc, ci - 0.5 * h, &m2, &vmax)) {
                ++sc.kinks;
                continue;
            }
            dvec f1 = central(p1, m1, h), f2 = central(p2, m2, 0.5 * h);
            double gmax = fmax(fabs(f2.v[0]), fmax(fabs(f2.v[1]), fabs(f2.v[2])));
            /* the floor of check_eval_config (only wi is rebuilt here) */
            compare(&sc, "delta d/dcos_i", &c, d.cos_i, f1, f2, 2e-3, 3.0 * (1e-6 * vmax + 1.5e-7 * gmax) / h);
            for (int p = 0; p < P_COUNT; ++p) {
                double hp = param_step(&c, p), pmax = vmax_abs(v);
                bsdf_closure cp1 = param_add(c, p, hp), cm1 = param_add(c, p, -hp);
                bsdf_closure cp2 = param_add(c, p, 0.5 * hp), cm2 = param_add(c, p, -0.5 * hp);
                if (!delta_value(&cp1, dc, ci, &p1, &pmax) || !delta_value(&cm1, dc, ci, &m1, &pmax) ||
                    !delta_value(&cp2, dc, ci, &p2, &pmax) || !delta_value(&cm2, dc, ci, &m2, &pmax)) {
                    ++sp.kinks;
                    continue;
                }
                compare(&sp, param_name[p], &c, d_param(&d, p), central(p1, m1, hp), central(p2, m2, 0.5 * hp),
                        2e-3, 3e-6 * pmax / hp);
            }
        }
        char name[64];
        snprintf(name, sizeof name, "delta %s cos_i", dc->name);
        report(name, &sc);
        snprintf(name, sizeof name, "delta %s params", dc->name);
        report(name, &sp);
        print_message("  configs %ld, no such lobe %ld\n", configs, no_lobe);
        assert_int_equal(sc.failed, 0);
        assert_int_equal(sp.failed, 0);
        assert_true(configs > 1000);
        assert_true(sc.kinks * 50 < sc.checked);
        assert_true(sp.kinks * 50 < sp.checked);
    }
}

/* ---- blendbsdf -------------------------------------------------------------
 * A tree of two blends: bsdf 3 = blend(diffuse 0, roughconductor 1),
 * bsdf 4 = blend(3, plastic 2), its top sometimes two-sided. The top
 * value's partials in the coordinates come from d_bsdf_eval (and must equal
 * the sum over the visitor's nodes); each node's parameters' partials from
 * the visitor, against central differences of bsdf_eval after changing
 * that bsdf in the scene. The plastic's delta lobe the same way through
 * d_bsdf_delta_visit, with the lobe choice held by fixed random numbers. */

enum { BL_N = 5 };
typedef struct blend_scene {
    scene s;
    bsdf b[BL_N];
} blend_scene;

static void blend_scene_make(blend_scene *t, rng *r)
{
    memset(t, 0, sizeof *t);
    bsdf_set_defaults(&t->b[0], BSDF_DIFFUSE);
    t->b[0].reflectance.value = rand_rgb(r, 0.1, 0.9);
    bsdf_set_defaults(&t->b[1], BSDF_ROUGHCONDUCTOR);
    t->b[1].distribution = rng_next_float(r) < 0.5f ? MICROFACET_GGX : MICROFACET_BECKMANN;
    t->b[1].alpha.value = v3s((float)urand(r, 0.15, 0.6));
    t->b[1].eta = rand_rgb(r, 0.15, 2.5);
    t->b[1].k = rand_rgb(r, 0.3, 5.0);
    bsdf_set_defaults(&t->b[2], BSDF_PLASTIC);
    t->b[2].reflectance.value = rand_rgb(r, 0.1, 0.9);
    bsdf_set_defaults(&t->b[3], BSDF_BLENDBSDF);
    t->b[3].nested[0] = 0;
    t->b[3].nested[1] = 1;
    t->b[3].weight.value = v3s((float)urand(r, 0.1, 0.9));
    bsdf_set_defaults(&t->b[4], BSDF_BLENDBSDF);
    t->b[4].nested[0] = 3;
    t->b[4].nested[1] = 2;
    t->b[4].weight.value = v3s((float)urand(r, 0.1, 0.9));
    t->b[4].twosided = rng_next_float(r) < 0.5f;
    t->s.bsdfs = t->b;
    t->s.bsdf_count = BL_N;
}

static bsdf_closure blend_top(blend_scene *t)
{
    t->s.bsdfs = t->b;
    return bsdf_resolve(&t->s, &t->b[4], v2(0.25f, 0.25f));
}

/* the parameters checked: (bsdf, which) */
enum { BP_REFL0, BP_ALPHA1, BP_SPEC1, BP_REFL2, BP_SPEC2, BP_W3, BP_W4, BP_COUNT };
static const int bp_bsdf[BP_COUNT] = {0, 1, 1, 2, 2, 3, 4};
static const char *const bp_name[BP_COUNT] = {"diffuse reflectance", "roughconductor alpha",
                                              "roughconductor specular_reflectance", "plastic diffuse_reflectance",
                                              "plastic specular_reflectance", "inner weight", "outer weight"};

static void bp_add(blend_scene *t, int p, double h)
{
    float f = (float)h;
    bsdf *b = &t->b[bp_bsdf[p]];
    switch (p) {
    case BP_REFL0:
    case BP_REFL2: b->reflectance.value = v3_add(b->reflectance.value, v3s(f)); break;
    case BP_SPEC1:
    case BP_SPEC2: b->specular_reflectance.value = v3_add(b->specular_reflectance.value, v3s(f)); break;
    case BP_ALPHA1: b->alpha.value.x += f; break;
    default: b->weight.value.x += f; break;
    }
}

static double bp_step(const blend_scene *t, int p)
{
    return p == BP_ALPHA1 ? 3e-4 * (double)t->b[1].alpha.value.x : 1e-3;
}

static vec3 bp_partial(const bsdf_eval_d *d, int p)
{
    switch (p) {
    case BP_REFL0:
    case BP_REFL2: return d->reflectance;
    case BP_SPEC1:
    case BP_SPEC2: return d->specular_reflectance;
    case BP_ALPHA1: return d->alpha;
    default: return d->weight;
    }
}

typedef struct node_acc {
    bsdf_eval_d d[BL_N];
    int visits[BL_N];
    vec3 ci, co, cio;
} node_acc;

static void collect_node(void *ctx, const bsdf_closure *node, const bsdf_eval_d *d)
{
    node_acc *a = ctx;
    assert_true(node->index >= 0 && node->index < BL_N);
    a->d[node->index] = *d;
    ++a->visits[node->index];
    a->ci = v3_add(a->ci, d->cos_i);
    a->co = v3_add(a->co, d->cos_o);
    a->cio = v3_add(a->cio, d->cos_io);
}

static void check_close3(vec3 a, vec3 b, double tol)
{
    for (int j = 0; j < 3; ++j)
        assert_true(fabs((double)v3_get(a, j) - (double)v3_get(b, j)) <= tol * (1.0 + fabs((double)v3_get(b, j))));
}

static void test_blend_fd(void **state)
{
    (void)state;
    rng r = rng_make(0x5eed0003u, 1, 0, 0);
    stats sc, sp, sd;
    memset(&sc, 0, sizeof sc);
    memset(&sp, 0, sizeof sp);
    memset(&sd, 0, sizeof sd);
    long configs = 0, deltas = 0;
    blend_scene t;
    for (int it = 0; it < 8000; ++it) {
        blend_scene_make(&t, &r);
        bsdf_closure c = blend_top(&t);
        vec3 wi = square_to_uniform_sphere(v2(rng_next_float(&r), rng_next_float(&r)));
        vec3 wo = square_to_uniform_sphere(v2(rng_next_float(&r), rng_next_float(&r)));
        float u1 = rng_next_float(&r);
        vec2 u2 = v2(rng_next_float(&r), rng_next_float(&r));
        bsdf_sample_rec rec;
        bool sampled = bsdf_sample(&c, wi, u1, u2, &rec);
        if (sampled && !rec.delta && it % 2 == 0) wo = rec.wo;
        /* the delta lobe (the plastic's specular) */
        if (sampled && rec.delta) {
            node_acc acc;
            memset(&acc, 0, sizeof acc);
            vec3 v = d_bsdf_delta_visit(&c, wi, &rec, collect_node, &acc);
            vec3 ref = v3_scale(rec.weight, rec.pdf);
            check_close3(v, ref, 1e-6);
            bsdf_eval_d dtop;
            d_bsdf_delta(&c, wi, &rec, &dtop);
            check_close3(acc.ci, dtop.cos_i, 1e-5);
            ++deltas;
            for (int p = 0; p < BP_COUNT; ++p) {
                if (p == BP_REFL0 || p == BP_ALPHA1 || p == BP_SPEC1 || p == BP_REFL2) {
                    /* not on the plastic's delta branch: untouched */
                    assert_true(v3_is_zero(bp_partial(&acc.d[bp_bsdf[p]], p)));
                    continue;
                }
                double hp = bp_step(&t, p);
                dvec vals[4];
                const double sc4[4] = {1.0, -1.0, 0.5, -0.5};
                bool same = true;
                double pmax = vmax_abs(v);
                for (int q = 0; q < 4 && same; ++q) {
                    blend_scene tq = t;
                    bp_add(&tq, p, sc4[q] * hp);
                    bsdf_closure cq = blend_top(&tq);
                    bsdf_sample_rec rq;
                    same = bsdf_sample(&cq, wi, u1, u2, &rq) && rq.delta && rq.choice == rec.choice;
                    vec3 vq = v3_scale(rq.weight, rq.pdf);
                    vals[q] = dv_of(vq);
                    pmax = fmax(pmax, vmax_abs(vq));
                }
                if (!same) {
                    ++sd.kinks;
                    continue;
                }
                compare(&sd, bp_name[p], &c, bp_partial(&acc.d[bp_bsdf[p]], p), central(vals[0], vals[1], hp),
                        central(vals[2], vals[3], 0.5 * hp), 2e-3, 3e-6 * pmax / hp);
            }
            continue;
        }
        coords g = coords_of(wi, wo);
        double h = fmin(1e-3, 0.03 * (double)t.b[1].alpha.value.x * (double)t.b[1].alpha.value.x);
        if (!stencil_ok(g, h)) continue;
        vec3 wr, wor;
        make_dirs(g, &wr, &wor);
        bsdf_eval_d d;
        vec3 v = d_bsdf_eval(&c, wr, wor, &d);
        vec3 vref = bsdf_eval(&c, wr, wor);
        assert_true(v.x == vref.x && v.y == vref.y && v.z == vref.z);
        if (v3_is_zero(v)) continue;
        ++configs;
        node_acc acc;
        memset(&acc, 0, sizeof acc);
        vec3 vv = d_bsdf_eval_visit(&c, wr, wor, collect_node, &acc);
        check_close3(vv, v, 1e-6);
        for (int i = 0; i < BL_N; ++i) assert_int_equal(acc.visits[i], 1);
        /* the leaves' coordinate partials sum to the top's */
        check_close3(acc.ci, d.cos_i, 1e-5);
        check_close3(acc.co, d.cos_o, 1e-5);
        check_close3(acc.cio, d.cos_io, 1e-5);
        double vmax = vmax_abs(v), gmax = 0.0;
        dvec fd1[3], fd2[3];
        for (int k = 0; k < 3; ++k) {
            dvec p1, m1, p2, m2;
            if (!eval_at(&c, coord_add(g, k, h), &p1, &vmax) || !eval_at(&c, coord_add(g, k, -h), &m1, &vmax) ||
                !eval_at(&c, coord_add(g, k, 0.5 * h), &p2, &vmax) || !eval_at(&c, coord_add(g, k, -0.5 * h), &m2, &vmax))
                fail_msg("stencil rebuild failed after stencil_ok");
            fd1[k] = central(p1, m1, h);
            fd2[k] = central(p2, m2, 0.5 * h);
            for (int j = 0; j < 3; ++j) gmax = fmax(gmax, fabs(fd2[k].v[j]));
        }
        static const char *const cname[3] = {"blend d/dcos_i", "blend d/dcos_o", "blend d/dcos_io"};
        for (int k = 0; k < 3; ++k)
            compare(&sc, cname[k], &c, d_coord(&d, k), fd1[k], fd2[k], 2e-3, 3.0 * (1e-6 * vmax + 1.5e-7 * gmax) / h);
        for (int p = 0; p < BP_COUNT; ++p) {
            double hp = bp_step(&t, p), pmax = vmax_abs(v);
            dvec vals[4];
            const double sc4[4] = {1.0, -1.0, 0.5, -0.5};
            for (int q = 0; q < 4; ++q) {
                blend_scene tq = t;
                bp_add(&tq, p, sc4[q] * hp);
                bsdf_closure cq = blend_top(&tq);
                vec3 vq = bsdf_eval(&cq, wr, wor);
                vals[q] = dv_of(vq);
                pmax = fmax(pmax, vmax_abs(vq));
            }
            compare(&sp, bp_name[p], &c, bp_partial(&acc.d[bp_bsdf[p]], p), central(vals[0], vals[1], hp),
                    central(vals[2], vals[3], 0.5 * hp), 2e-3, 3e-6 * pmax / hp);
        }
        /* the top weight's partial is d_bsdf_eval's too */
        check_close3(d.weight, acc.d[4].weight, 1e-6);
    }
    report("blend coords", &sc);
    report("blend params", &sp);
    report("blend delta params", &sd);
    print_message("  configs %ld, delta samples %ld\n", configs, deltas);
    assert_int_equal(sc.failed, 0);
    assert_int_equal(sp.failed, 0);
    assert_int_equal(sd.failed, 0);
    assert_true(configs > 2000 && deltas > 300);
    assert_true(sc.kinks * 50 < sc.checked && sp.kinks * 50 < sp.checked && sd.kinks * 20 < sd.checked);
}

/* ---- mask ------------------------------------------------------------------
 * mask(opacity o) over a roughconductor (bsdf 0) and over a plastic (bsdf
 * 2, whose specular lobe is delta), a third of them two-sided: the value o f and its partials in the
 * coordinates and o, and the delta lobes (the pass-through, 1 - o, and the
 * plastic's, o times its own) in o, against central differences. */
static void test_mask_fd(void **state)
{
    (void)state;
    rng r = rng_make(0x5eed0004u, 1, 0, 0);
    stats sc, so, sd;
    memset(&sc, 0, sizeof sc);
    memset(&so, 0, sizeof so);
    memset(&sd, 0, sizeof sd);
    long configs = 0, nulls = 0, nested_deltas = 0;
    for (int it = 0; it < 16000; ++it) {
        bsdf b[4];
        bsdf_set_defaults(&b[0], BSDF_ROUGHCONDUCTOR);
        b[0].distribution = MICROFACET_GGX;
        b[0].alpha.value = v3s((float)urand(&r, 0.2, 0.6));
        b[0].eta = rand_rgb(&r, 0.15, 2.5);
        b[0].k = rand_rgb(&r, 0.3, 5.0);
        bsdf_set_defaults(&b[1], BSDF_MASK);
        b[1].nested[0] = 0;
        b[1].weight.value = v3s((float)urand(&r, 0.1, 0.9));
        bsdf_set_defaults(&b[2], BSDF_PLASTIC);
        bsdf_set_defaults(&b[3], BSDF_MASK);
        b[3].nested[0] = 2;
        b[3].weight.value = b[1].weight.value;
        /* two-sided masks mirror wi and wo below the surface for the nested bsdf */
        b[1].twosided = b[3].twosided = it % 3 == 0;
        scene s;
        memset(&s, 0, sizeof s);
        s.bsdfs = b;
        s.bsdf_count = 4;
        int top = it % 2 ? 3 : 1;
        bsdf_closure c = bsdf_resolve(&s, &b[top], v2(0.5f, 0.5f));
        vec3 wi = square_to_uniform_sphere(v2(rng_next_float(&r), rng_next_float(&r)));
        float u1 = rng_next_float(&r);
        vec2 u2 = v2(rng_next_float(&r), rng_next_float(&r));
        bsdf_sample_rec rec;
        double ho = 1e-3;
        if (bsdf_sample(&c, wi, u1, u2, &rec) && rec.delta) {
            bsdf_eval_d d;
            vec3 v = d_bsdf_delta(&c, wi, &rec, &d);
            vec3 ref = v3_scale(rec.weight, rec.pdf);
            assert_true(fabsf(v.x - ref.x) <= 1e-6f * (1.0f + fabsf(ref.x)));
            if (rec.choice & 1u) ++nested_deltas;
            else {
                ++nulls;
                assert_true(rec.wo.x == -wi.x && rec.wo.y == -wi.y && rec.wo.z == -wi.z && rec.eta == 1.0f);
            }
            dvec vals[4];
            const double sc4[4] = {1.0, -1.0, 0.5, -0.5};
            bool same = true;
            for (int q = 0; q < 4 && same; ++q) {
                bsdf bq[4];
                memcpy(bq, b, sizeof bq);
                bq[top].weight.value.x += (float)(sc4[q] * ho);
                scene sq = s;
                sq.bsdfs = bq;
                bsdf_closure cq = bsdf_resolve(&sq, &bq[top], v2(0.5f, 0.5f));
                bsdf_sample_rec rq;
                same = bsdf_sample(&cq, wi, u1, u2, &rq) && rq.delta && rq.choice == rec.choice;
                vals[q] = dv_of(v3_scale(rq.weight, rq.pdf));
            }
            if (!same) {
                ++sd.kinks;
                continue;
            }
            compare(&sd, "mask delta d/dopacity", &c, d.weight, central(vals[0], vals[1], ho),
                    central(vals[2], vals[3], 0.5 * ho), 2e-3, 3e-6 * fmax(vmax_abs(v), 1.0) / ho);
            continue;
        }
        if (top != 1) continue;
        vec3 wo = square_to_uniform_sphere(v2(rng_next_float(&r), rng_next_float(&r)));
        if (it % 4 == 1 && bsdf_sample(&c, wi, 0.0f, u2, &rec) && !rec.delta) wo = rec.wo;
        coords g = coords_of(wi, wo);
        double h = fmin(1e-3, 0.03 * (double)b[0].alpha.value.x * (double)b[0].alpha.value.x);
        if (!stencil_ok(g, h)) continue;
        vec3 wr, wor;
        make_dirs(g, &wr, &wor);
        bsdf_eval_d d;
        vec3 v = d_bsdf_eval(&c, wr, wor, &d);
        if (v3_is_zero(v)) continue;
        ++configs;
        double vmax = vmax_abs(v), gmax = 0.0;
        dvec fd1[3], fd2[3];
        for (int k = 0; k < 3; ++k) {
            dvec p1, m1, p2, m2;
            if (!eval_at(&c, coord_add(g, k, h), &p1, &vmax) || !eval_at(&c, coord_add(g, k, -h), &m1, &vmax) ||
                !eval_at(&c, coord_add(g, k, 0.5 * h), &p2, &vmax) || !eval_at(&c, coord_add(g, k, -0.5 * h), &m2, &vmax))
                fail_msg("stencil rebuild failed after stencil_ok");
            fd1[k] = central(p1, m1, h);
            fd2[k] = central(p2, m2, 0.5 * h);
            for (int j = 0; j < 3; ++j) gmax = fmax(gmax, fabs(fd2[k].v[j]));
        }
        static const char *const cname[3] = {"mask d/dcos_i", "mask d/dcos_o", "mask d/dcos_io"};
        for (int k = 0; k < 3; ++k)
            compare(&sc, cname[k], &c, d_coord(&d, k), fd1[k], fd2[k], 2e-3, 3.0 * (1e-6 * vmax + 1.5e-7 * gmax) / h);
        dvec vals[4];
        const double sc4[4] = {1.0, -1.0, 0.5, -0.5};
        for (int q = 0; q < 4; ++q) {
            bsdf bq[4];
            memcpy(bq, b, sizeof bq);
            bq[1].weight.value.x += (float)(sc4[q] * ho);
            scene sq = s;
            sq.bsdfs = bq;
            bsdf_closure cq = bsdf_resolve(&sq, &bq[1], v2(0.5f, 0.5f));
            vals[q] = dv_of(bsdf_eval(&cq, wr, wor));
        }
        compare(&so, "mask d/dopacity", &c, d.weight, central(vals[0], vals[1], ho), central(vals[2], vals[3], 0.5 * ho),
                2e-3, 3e-6 * vmax / ho);
    }
    report("mask coords", &sc);
    report("mask opacity", &so);
    report("mask delta opacity", &sd);
    print_message("  configs %ld, pass-through samples %ld, nested delta samples %ld\n", configs, nulls, nested_deltas);
    assert_int_equal(sc.failed, 0);
    assert_int_equal(so.failed, 0);
    assert_int_equal(sd.failed, 0);
    assert_true(configs > 500 && nulls > 1000 && nested_deltas > 100);
    assert_true(sc.kinks * 50 < sc.checked && sd.kinks * 20 < sd.checked);
}

/* ---- symmetry, degenerate inputs ------------------------------------------ */

static void check_d_finite(const bsdf_eval_d *d)
{
    const float *p = (const float *)d;
    for (size_t i = 0; i < sizeof *d / sizeof(float); ++i) assert_true(isfinite(p[i]));
}

/* Twosided opaque kinds: the partials at (wi, wo) seen from below are those
 * from above with cos_i, cos_o negated (the mirroring is exact in float). */
static void test_twosided_mirror(void **state)
{
    (void)state;
    rng r = rng_make(0x5eed0003u, 0, 0, 0);
    const bsdf_kind kinds[] = {BSDF_DIFFUSE, BSDF_ROUGHCONDUCTOR, BSDF_PLASTIC, BSDF_ROUGHPLASTIC};
    int nonzero = 0;
    for (int it = 0; it < 800; ++it) {
        bsdf_closure c = random_closure(kinds[it % 4], &r);
        c.twosided = true;
        vec3 wi = square_to_cosine_hemisphere(v2(rng_next_float(&r), rng_next_float(&r)));
        bsdf_sample_rec rec;
        if (!bsdf_sample(&c, wi, rng_next_float(&r), v2(rng_next_float(&r), rng_next_float(&r)), &rec) || rec.delta)
            continue;
        vec3 wo = rec.wo;
        bsdf_eval_d up, down;
        vec3 vu = d_bsdf_eval(&c, wi, wo, &up);
        vec3 vd = d_bsdf_eval(&c, v3(wi.x, wi.y, -wi.z), v3(wo.x, wo.y, -wo.z), &down);
        assert_memory_equal(&vu, &vd, sizeof vu);
        nonzero += !v3_is_zero(vu);
        vec3 ni = v3_neg(down.cos_i), no = v3_neg(down.cos_o);
        assert_memory_equal(&up.cos_i, &ni, sizeof ni);
        assert_memory_equal(&up.cos_o, &no, sizeof no);
        assert_memory_equal(&up.cos_io, &down.cos_io, sizeof up.cos_io);
        for (int p = 0; p < P_COUNT; ++p) {
            vec3 a = d_param(&up, p), b = d_param(&down, p);
            assert_memory_equal(&a, &b, sizeof a);
        }
    }
    assert_true(nonzero > 400);
}

/* Grazing and axis-aligned directions, wo = +-wi, mirror and refraction
 * directions (where D peaks at alpha = 1e-4), index-matched dielectrics,
 * perfect-mirror conductor channels: every output finite, the value the
 * primal's. */
static void test_degenerate(void **state)
{
    (void)state;
    const vec3 wis[] = {v3(0.0f, 0.0f, 1.0f), v3(1.0f, 0.0f, 0.0f), v3(1.0f, 0.0f, 1e-7f), v3(1.0f, 0.0f, 1e-30f),
                        v3(0.6f, 0.0f, 0.8f), v3(0.6f, 0.0f, -0.8f), v3(1.0f, 0.0f, -1e-7f), v3(0.0f, 0.0f, -1.0f),
                        v3(0.9999f, 0.0f, 0.0141418f)};
    const float alphas[] = {1e-4f, 0.3f, 1.0f, 1e-5f};
    const float etas[] = {1.5f, 1.0f / 1.5f, 1.0f};
    long evaluated = 0;
    for (int kind = 0; kind < BSDF_KIND_COUNT; ++kind)
        for (int ai = 0; ai < 4; ++ai)
            for (int ei = 0; ei < 3; ++ei)
                for (int flags = 0; flags < 8; ++flags) {
                    bsdf_closure c;
                    memset(&c, 0, sizeof c);
                    c.kind = (bsdf_kind)kind;
                    c.twosided = (flags & 1) != 0;
                    c.distribution = (flags & 2) ? MICROFACET_BECKMANN : MICROFACET_GGX;
                    c.sample_visible = (flags & 4) != 0;
                    c.alpha = alphas[ai];
                    c.eta_rel = etas[ei];
                    c.reflectance = v3(0.0f, 0.5f, 1.0f);
                    c.specular_reflectance = v3s(1.0f);
                    c.specular_transmittance = v3s(1.0f);
                    c.nonlinear = ei == 0;
                    c.eta = v3(0.0f, 0.2f, 1.5f); /* channel 0 a perfect mirror */
                    if (c.kind == BSDF_ROUGHPLASTIC) { /* tables for alpha 0.12 or 0.4, not alphas[ai] */
                        const bsdf *rp = rough_plastic_bsdf((uint32_t)flags);
                        c.rough_t = rp->rough_transmittance;
                        c.rough_fdr_int = rp->rough_internal_reflectance;
                    }
                    c.k = v3(0.0f, 3.0f, 0.0f);   /* channel 2 without absorption */
                    for (size_t i = 0; i < sizeof wis / sizeof wis[0]; ++i) {
                        vec3 wi = wis[i];
                        fresnel_dielectric_result fr = fresnel_dielectric(wi.z, c.eta_rel);
                        const vec3 wos[] = {wi,
                                            v3_neg(wi),
                                            v3(-wi.x, -wi.y, wi.z),
                                            v3(-fr.eta_ti * wi.x, -fr.eta_ti * wi.y, fr.cos_t),
                                            v3(0.0f, 0.0f, 1.0f),
                                            v3(0.0f, 0.0f, -1.0f),
                                            v3(0.0f, 1.0f, 0.0f),
                                            v3(-1.0f, 0.0f, 1e-7f),
                                            v3(-1.0f, 0.0f, -1e-7f)};
                        for (size_t o = 0; o < sizeof wos / sizeof wos[0]; ++o) {
                            bsdf_eval_d d;
                            vec3 v = d_bsdf_eval(&c, wi, wos[o], &d);
                            vec3 ref = bsdf_eval(&c, wi, wos[o]);
                            assert_memory_equal(&v, &ref, sizeof v);
                            if (v3_is_finite(ref)) check_d_finite(&d);
                            /* below the minimum roughness the primal clamps alpha: flat */
                            if (c.alpha < PN_MIN_ALPHA) assert_true(v3_is_zero(d.alpha));
                            ++evaluated;
                        }
                        for (int u = 0; u < 3; ++u) {
                            const float u1s[] = {0.0f, 0.5f, 0.99999994f};
                            bsdf_sample_rec rec;
                            if (!bsdf_sample(&c, wi, u1s[u], v2(0.3f, 0.7f), &rec)) continue;
                            bsdf_eval_d d;
                            vec3 v = d_bsdf_delta(&c, wi, &rec, &d);
                            check_d_finite(&d);
                            assert_true(v3_is_finite(v));
                            if (!rec.delta) {
                                /* no delta lobe sampled: nothing to differentiate */
                                assert_true(v3_is_zero(v));
                                const float *p = (const float *)&d;
                                for (size_t k = 0; k < sizeof d / sizeof(float); ++k) assert_true(p[k] == 0.0f);
                            }
                        }
                    }
                }
    assert_true(evaluated > 10000);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_eval_fd),
        cmocka_unit_test(test_eval_fd_anisotropic),
        cmocka_unit_test(test_blend_fd),
        cmocka_unit_test(test_mask_fd),
        cmocka_unit_test(test_delta_fd),
        cmocka_unit_test(test_twosided_mirror),
        cmocka_unit_test(test_degenerate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
