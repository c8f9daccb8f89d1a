/* Geometric derivatives (shapes/shape.h): hit tangents of meshes and spheres
 * against central finite differences, their adjoints against the tangents
 * (<a, J v> = <J^T a, v>), derived vertex normals likewise, and the
 * degenerate cases (parallel rays, zero-area triangles, grazing and polar
 * sphere hits) that must give zeros, never NaN.
 *
 * How the finite differences are made accurate: every hit output is also
 * computed by a double-precision reference written here from the definitions
 * (Moller-Trumbore, interpolation, normalisation; the sphere's quadratic),
 * and that reference is checked against the float primal (shape_fill_hit,
 * sphere_intersect, mesh_compute_vertex_normals) at the base point and at
 * every perturbed point. Differencing the double reference then has an error
 * far below float precision, so the tolerance on the float tangent is set by
 * the tangent's own float rounding, not by the difference quotient. The
 * tangents are also compared, at a tolerance set by float rounding of the
 * difference quotient, with differences of the float primal itself. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "math/rng.h"
#include "shapes/kinds.h"
#include "shapes/shape.h"

#define PI_D 3.14159265358979323846

/* ---- double vectors -------------------------------------------------- */
typedef struct dv { double x, y, z; } dv;
static dv dvm(double x, double y, double z) { dv r; r.x = x; r.y = y; r.z = z; return r; }
static dv dv_add(dv a, dv b) { return dvm(a.x + b.x, a.y + b.y, a.z + b.z); }
static dv dv_sub(dv a, dv b) { return dvm(a.x - b.x, a.y - b.y, a.z - b.z); }
static dv dv_scale(dv a, double s) { return dvm(a.x * s, a.y * s, a.z * s); }
static double dv_dot(dv a, dv b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static dv dv_cross(dv a, dv b) { return dvm(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x); }
static double dv_len(dv a) { return sqrt(dv_dot(a, a)); }
static dv dv_norm(dv a) { return dv_scale(a, 1.0 / dv_len(a)); }
static dv dv_at(const double *a, uint32_t i) { return dvm(a[3 * i], a[3 * i + 1], a[3 * i + 2]); }
static vec3 to_f(dv a) { return v3((float)a.x, (float)a.y, (float)a.z); }

static double urand(rng *r, double lo, double hi) { return lo + (hi - lo) * (double)rng_next_float(r); }
static dv rand_unit(rng *r)
{
    for (;;) {
        dv v = dvm(urand(r, -1, 1), urand(r, -1, 1), urand(r, -1, 1));
        double l = dv_len(v);
        if (l > 0.1 && l <= 1.0) return dv_scale(v, 1.0 / l);
    }
}

/* Finite-difference step for the double references: truncation ~h^2 f3/6
 * (f3 the third derivative) and rounding ~1e-16/h. Measured over h = 1e-4,
 * 1e-5, 1e-6, 1e-7: the worst tangent-vs-difference errors are the same
 * (1.3e-6 meshes, 1.5e-6 spheres, 3.3e-7 normals) for h <= 1e-5, i.e. set by
 * the float tangent, while at 1e-4 the sphere's truncation shows (1.9e-5). */
#define FD_H 1e-5

/* The same tangents are also compared with central differences of the
 * float primal itself, whose outputs carry ~1e-7 rounding: the difference
 * quotient then errs by ~1e-7/h from rounding plus ~h^2 f3/6 from
 * truncation. Measured worst errors (meshes / spheres / normals) for h =
 * 3e-4: 5.2e-4 / 1.2e-3 / 5.2e-4, 5e-4: 2.6e-4 / 6.2e-4 / 2.0e-4,
 * 1e-3: 2.7e-4 / 1.9e-3 / 1.4e-4, 4e-3: 3.7e-3 / 3.2e-2 / 3.2e-5 (the
 * sphere's uv has the largest third derivatives). FD_HF = 5e-4 and a
 * tolerance 5x the worst; a wrong term errs by O(0.1..1). */
#define FD_HF 5e-4
#define FD_TOL_F 3e-3

/* ---- meshes -----------------------------------------------------------
 * Five vertices, two faces; the second face uses vertices 4, 3, 1 so that a
 * wrong index in the gradient scatter shows. The parameter vector x packs
 * positions | normals | texcoords | o | d. */
#define NV 5
#define NF 2
#define X_POS 0
#define X_NRM (3 * NV)
#define X_TC (6 * NV)
#define X_O (8 * NV)
#define X_D (8 * NV + 3)
#define NX (8 * NV + 6)
static const uint32_t FACES[3 * NF] = {0, 1, 2, 4, 3, 1};

enum { VN_STORED, VN_DERIVED, VN_NONE }; /* which vertex normals a test mesh uses */
typedef struct mesh_cfg {
    int vn;
    bool flip, face_normals, has_tc;
    uint32_t prim;
} mesh_cfg;

/* Outputs packed as t | b1 b2 | p | ng | ns | uv. */
#define NY 14
static const char *const Y_NAMES[NY] = {"t", "b1", "b2", "p.x", "p.y", "p.z", "ng.x", "ng.y",
                                        "ng.z", "ns.x", "ns.y", "ns.z", "u", "v"};

/* Angle-weighted vertex normals in double (the rule of
 * mesh_compute_vertex_normals). */
static void ref_vertex_normals(const double *pos, uint32_t nv, const uint32_t *faces, uint32_t nf, double *out)
{
    memset(out, 0, sizeof(double) * 3u * nv);
    for (uint32_t f = 0; f < nf; ++f) {
        const uint32_t *ix = faces + 3 * f;
        dv p[3] = {dv_at(pos, ix[0]), dv_at(pos, ix[1]), dv_at(pos, ix[2])};
        dv n = dv_norm(dv_cross(dv_sub(p[1], p[0]), dv_sub(p[2], p[0])));
        for (int k = 0; k < 3; ++k) {
            dv e1 = dv_norm(dv_sub(p[(k + 1) % 3], p[k])), e2 = dv_norm(dv_sub(p[(k + 2) % 3], p[k]));
            double a = acos(dv_dot(e1, e2));
            out[3 * ix[k]] += a * n.x;
            out[3 * ix[k] + 1] += a * n.y;
            out[3 * ix[k] + 2] += a * n.z;
        }
    }
    for (uint32_t v = 0; v < nv; ++v) {
        dv n = dv_norm(dv_at(out, v));
        out[3 * v] = n.x;
        out[3 * v + 1] = n.y;
        out[3 * v + 2] = n.z;
    }
}

/* The hit of the double reference: Moller-Trumbore for t and the
 * barycentrics, then the definitions of p, ng, ns and uv. */
static void ref_mesh_hit(const mesh_cfg *c, const double *x, double *y)
{
    const uint32_t *ix = FACES + 3 * c->prim;
    dv p0 = dv_at(x + X_POS, ix[0]), p1 = dv_at(x + X_POS, ix[1]), p2 = dv_at(x + X_POS, ix[2]);
    dv o = dv_at(x + X_O, 0), d = dv_at(x + X_D, 0);
    dv e1 = dv_sub(p1, p0), e2 = dv_sub(p2, p0);
    dv pv = dv_cross(d, e2);
    double det = dv_dot(e1, pv);
    dv tv = dv_sub(o, p0), qv = dv_cross(tv, e1);
    double b1 = dv_dot(tv, pv) / det, b2 = dv_dot(d, qv) / det, t = dv_dot(e2, qv) / det;
    double b[3] = {1.0 - b1 - b2, b1, b2};
    double s = c->flip ? -1.0 : 1.0;
    dv p = dv_add(dv_add(dv_scale(p0, b[0]), dv_scale(p1, b[1])), dv_scale(p2, b[2]));
    dv ng = dv_scale(dv_norm(dv_cross(e1, e2)), s), ns = ng;
    double dn[3 * NV];
    const double *vn = NULL;
    if (!c->face_normals && c->vn == VN_STORED) vn = x + X_NRM;
    if (!c->face_normals && c->vn == VN_DERIVED) {
        ref_vertex_normals(x + X_POS, NV, FACES, NF, dn);
        vn = dn;
    }
    if (vn) {
        dv m = dvm(0, 0, 0);
        for (int i = 0; i < 3; ++i) m = dv_add(m, dv_scale(dv_at(vn, ix[i]), b[i]));
        ns = dv_scale(dv_norm(m), s);
    }
    double u = b1, v = b2;
    if (c->has_tc) {
        const double *tc = x + X_TC;
        u = v = 0.0;
        for (int i = 0; i < 3; ++i) {
            u += b[i] * tc[2 * ix[i]];
            v += b[i] * tc[2 * ix[i] + 1];
        }
    }
    double out[NY] = {t, b1, b2, p.x, p.y, p.z, ng.x, ng.y, ng.z, ns.x, ns.y, ns.z, u, v};
    memcpy(y, out, sizeof out);
}

/* The float shape for parameters x (no commit: face normals come from the
 * positions, derived normals from mesh_compute_vertex_normals). */
typedef struct fmesh {
    shape sh;
    float pos[3 * NV], nrm[3 * NV], tc[2 * NV];
    uint32_t faces[3 * NF];
} fmesh;

static void fmesh_build(fmesh *m, const mesh_cfg *c, const double *x)
{
    memset(m, 0, sizeof *m);
    for (int i = 0; i < 3 * NV; ++i) {
        m->pos[i] = (float)x[X_POS + i];
        m->nrm[i] = (float)x[X_NRM + i];
    }
    for (int i = 0; i < 2 * NV; ++i) m->tc[i] = (float)x[X_TC + i];
    memcpy(m->faces, FACES, sizeof FACES);
    m->sh.kind = SHAPE_MESH;
    m->sh.vertex_count = NV;
    m->sh.face_count = NF;
    m->sh.positions = m->pos;
    m->sh.faces = m->faces;
    m->sh.flip_normals = c->flip;
    m->sh.face_normals = c->face_normals;
    m->sh.texcoords = c->has_tc ? m->tc : NULL;
    m->sh.normals = c->vn == VN_STORED ? m->nrm : NULL;
    if (c->vn == VN_DERIVED) assert_true(mesh_compute_vertex_normals(&m->sh));
}
static void fmesh_free(fmesh *m) { free(m->sh.derived_normals); }

static void pack_tangent(const hit_tangent *ht, double *y)
{
    double out[NY] = {ht->t,    ht->bary.x, ht->bary.y, ht->p.x,  ht->p.y,  ht->p.z,  ht->ng.x,
                      ht->ng.y, ht->ng.z,   ht->ns.x,   ht->ns.y, ht->ns.z, ht->uv.x, ht->uv.y};
    memcpy(y, out, sizeof out);
}

/* The float primal at x: shape_fill_hit at the reference's t and
 * barycentrics (the tracer's job, done here by Moller-Trumbore in double). */
static void primal_mesh_hit(const mesh_cfg *c, const double *x, double *yf)
{
    double yref[NY];
    ref_mesh_hit(c, x, yref);
    fmesh m;
    fmesh_build(&m, c, x);
    surface_hit h;
    shape_fill_hit(&m.sh, 0, to_f(dv_at(x + X_O, 0)), to_f(dv_at(x + X_D, 0)), (float)yref[0], c->prim,
                   v2((float)yref[1], (float)yref[2]), &h);
    double out[NY] = {h.t,    h.bary.x, h.bary.y, h.p.x,  h.p.y,  h.p.z,  h.ng.x,
                      h.ng.y, h.ng.z,   h.ns.x,   h.ns.y, h.ns.z, h.uv.x, h.uv.y};
    memcpy(yf, out, sizeof out);
    fmesh_free(&m);
}

/* The float primal at x agrees with the reference (so the reference's
 * differences are the primal's). Outputs are O(1); float rounding of the
 * inputs and of the interpolation and normalisation stays near 1e-7
 * (measured max 4e-7 relative to 1 + |y|), so 5e-6 separates a real
 * disagreement. */
static void check_mesh_primal(const mesh_cfg *c, const double *x, const double *yref)
{
    double yf[NY];
    primal_mesh_hit(c, x, yf);
    for (int k = 0; k < NY; ++k) assert_true(fabs(yf[k] - yref[k]) < 5e-6 * (1.0 + fabs(yref[k])));
}

/* A random mesh with a ray that hits face c->prim well inside (every
 * barycentric >= 0.1) at an angle (|cos| >= 0.3), so the hit moves
 * smoothly and the linear solve is well conditioned. */
static void random_mesh_ray(rng *r, const mesh_cfg *c, double *x)
{
    for (;;) {
        for (int i = 0; i < 3 * NV; ++i) x[X_POS + i] = urand(r, -1, 1);
        const uint32_t *ix = FACES + 3 * c->prim;
        dv p0 = dv_at(x, ix[0]), p1 = dv_at(x, ix[1]), p2 = dv_at(x, ix[2]);
        dv N = dv_cross(dv_sub(p1, p0), dv_sub(p2, p0));
        dv N2 = dv_cross(dv_sub(dv_at(x, FACES[4]), dv_at(x, FACES[3])), dv_sub(dv_at(x, FACES[5]), dv_at(x, FACES[3])));
        dv N1 = dv_cross(dv_sub(dv_at(x, FACES[1]), dv_at(x, FACES[0])), dv_sub(dv_at(x, FACES[2]), dv_at(x, FACES[0])));
        if (dv_len(N1) < 0.4 || dv_len(N2) < 0.4) continue; /* keep both faces far from degenerate */
        dv n = dv_norm(N);
        /* vertex normals near the face normal, so their blend stays far from zero */
        for (uint32_t v = 0; v < NV; ++v) {
            dv vn = dv_norm(dv_add(n, dv_scale(rand_unit(r), 0.6)));
            x[X_NRM + 3 * v] = vn.x;
            x[X_NRM + 3 * v + 1] = vn.y;
            x[X_NRM + 3 * v + 2] = vn.z;
        }
        for (int i = 0; i < 2 * NV; ++i) x[X_TC + i] = urand(r, -1, 2);
        double b1 = urand(r, 0.1, 0.8), b2 = urand(r, 0.1, 0.9 - b1);
        dv q = dv_add(dv_add(dv_scale(p0, 1 - b1 - b2), dv_scale(p1, b1)), dv_scale(p2, b2));
        dv d = rand_unit(r);
        if (fabs(dv_dot(d, n)) < 0.3) continue;
        dv o = dv_sub(q, dv_scale(d, urand(r, 0.5, 2.0)));
        x[X_O] = o.x, x[X_O + 1] = o.y, x[X_O + 2] = o.z;
        x[X_D] = d.x, x[X_D + 1] = d.y, x[X_D + 2] = d.z;
        return;
    }
}

static void random_vector(rng *r, double *v, int n)
{
    for (int i = 0; i < n; ++i) v[i] = urand(r, -1, 1);
}

/* The float tangent at x along v, through shape_hit_tangent (for derived
 * normals the normal tangents come from mesh_derived_normals_tangent). */
static void mesh_tangent(const mesh_cfg *c, const double *x, const double *v, hit_tangent *ht)
{
    fmesh m;
    fmesh_build(&m, c, x);
    double yref[NY];
    ref_mesh_hit(c, x, yref);
    surface_hit h;
    vec3 o = to_f(dv_at(x + X_O, 0)), d = to_f(dv_at(x + X_D, 0));
    shape_fill_hit(&m.sh, 0, o, d, (float)yref[0], c->prim, v2((float)yref[1], (float)yref[2]), &h);
    float pd[3 * NV], nd[3 * NV], td[2 * NV];
    for (int i = 0; i < 3 * NV; ++i) {
        pd[i] = (float)v[X_POS + i];
        nd[i] = (float)v[X_NRM + i];
    }
    for (int i = 0; i < 2 * NV; ++i) td[i] = (float)v[X_TC + i];
    if (c->vn == VN_DERIVED) assert_true(mesh_derived_normals_tangent(&m.sh, pd, nd));
    shape_tangent st;
    memset(&st, 0, sizeof st);
    st.positions = pd;
    st.normals = nd;
    st.texcoords = td;
    shape_hit_tangent(&m.sh, &h, o, d, to_f(dv_at(v + X_O, 0)), to_f(dv_at(v + X_D, 0)), &st, ht);
    fmesh_free(&m);
}

static mesh_cfg cfg_for(int trial)
{
    mesh_cfg c;
    c.vn = trial % 3;
    c.flip = (trial / 3) % 2 == 1;
    c.has_tc = (trial / 6) % 2 == 1;
    c.face_normals = trial % 13 == 5;
    c.prim = (uint32_t)((trial / 12) % 2);
    return c;
}

/* Tangent vs central differences of the reference, 240 random cases over
 * every configuration. Tolerance: the float tangent rounds each of its O(10)
 * operations at 6e-8 relative and the inputs are conditioned as above
 * (1/(d.N) <= ~10); measured worst error 1.3e-6 relative to (1 + |fd|), so
 * 5e-5 leaves a 40x margin while an error in any term (typically O(0.1..1))
 * is caught. */
static void mesh_tangent_vs_fd(void **state)
{
    (void)state;
    rng r = rng_make(11, 0, 0, 0);
    double worst = 0.0, worst_f = 0.0;
    for (int trial = 0; trial < 240; ++trial) {
        mesh_cfg c = cfg_for(trial);
        double x[NX], v[NX], xp[NX], xm[NX], yp[NY], ym[NY], y0[NY], yt[NY];
        random_mesh_ray(&r, &c, x);
        random_vector(&r, v, NX);
        for (int i = 0; i < NX; ++i) {
            xp[i] = x[i] + FD_H * v[i];
            xm[i] = x[i] - FD_H * v[i];
        }
        ref_mesh_hit(&c, x, y0);
        ref_mesh_hit(&c, xp, yp);
        ref_mesh_hit(&c, xm, ym);
        check_mesh_primal(&c, x, y0);
        check_mesh_primal(&c, xp, yp);
        check_mesh_primal(&c, xm, ym);
        hit_tangent ht;
        mesh_tangent(&c, x, v, &ht);
        pack_tangent(&ht, yt);
        for (int k = 0; k < NY; ++k) {
            double fd = (yp[k] - ym[k]) / (2.0 * FD_H);
            double e = fabs(yt[k] - fd) / (1.0 + fabs(fd));
            if (e > worst) worst = e;
            if (e > 5e-5)
                fail_msg("trial %d (vn %d flip %d tc %d fn %d prim %u) %s: tangent %.8g fd %.8g", trial, c.vn, c.flip,
                         c.has_tc, c.face_normals, c.prim, Y_NAMES[k], yt[k], fd);
        }
        double yfp[NY], yfm[NY];
        for (int i = 0; i < NX; ++i) {
            xp[i] = x[i] + FD_HF * v[i];
            xm[i] = x[i] - FD_HF * v[i];
        }
        primal_mesh_hit(&c, xp, yfp);
        primal_mesh_hit(&c, xm, yfm);
        for (int k = 0; k < NY; ++k) {
            double fd = (yfp[k] - yfm[k]) / (2.0 * FD_HF);
            double e = fabs(yt[k] - fd) / (1.0 + fabs(fd));
            if (e > worst_f) worst_f = e;
            if (e > FD_TOL_F) fail_msg("trial %d %s: tangent %.8g float fd %.8g", trial, Y_NAMES[k], yt[k], fd);
        }
    }
    print_message("mesh hit tangent: worst error %.3g (float primal fd %.3g)\n", worst, worst_f);
}

/* <a, J v> through shape_hit_tangent equals <J^T a, v> through d_shape_hit.
 * Both sides are sums of ~50 float products of O(1) terms computed in
 * different orders; relative to the sum of the absolute terms their
 * difference is a few float ulps (measured max 9e-8), so 1e-5 relative. */
static void mesh_adjoint_identity(void **state)
{
    (void)state;
    rng r = rng_make(12, 0, 0, 0);
    for (int trial = 0; trial < 240; ++trial) {
        mesh_cfg c = cfg_for(trial);
        if (c.vn == VN_DERIVED) c.vn = VN_STORED; /* derived normals: see derived_normals_chain */
        double x[NX], v[NX];
        random_mesh_ray(&r, &c, x);
        random_vector(&r, v, NX);
        hit_tangent ht;
        mesh_tangent(&c, x, v, &ht);
        hit_adjoint a;
        a.p = v3((float)urand(&r, -1, 1), (float)urand(&r, -1, 1), (float)urand(&r, -1, 1));
        a.ng = v3((float)urand(&r, -1, 1), (float)urand(&r, -1, 1), (float)urand(&r, -1, 1));
        a.ns = v3((float)urand(&r, -1, 1), (float)urand(&r, -1, 1), (float)urand(&r, -1, 1));
        a.uv = v2((float)urand(&r, -1, 1), (float)urand(&r, -1, 1));
        a.bary = v2((float)urand(&r, -1, 1), (float)urand(&r, -1, 1));
        double lhs_terms[13] = {a.p.x * ht.p.x,   a.p.y * ht.p.y,   a.p.z * ht.p.z,  a.ng.x * ht.ng.x,
                                a.ng.y * ht.ng.y, a.ng.z * ht.ng.z, a.ns.x * ht.ns.x, a.ns.y * ht.ns.y,
                                a.ns.z * ht.ns.z, a.uv.x * ht.uv.x, a.uv.y * ht.uv.y, a.bary.x * ht.bary.x,
                                a.bary.y * ht.bary.y};
        double lhs = 0.0, scale = 0.0;
        for (int k = 0; k < 13; ++k) {
            lhs += lhs_terms[k];
            scale += fabs(lhs_terms[k]);
        }
        fmesh m;
        fmesh_build(&m, &c, x);
        double yref[NY];
        ref_mesh_hit(&c, x, yref);
        surface_hit h;
        vec3 o = to_f(dv_at(x + X_O, 0)), d = to_f(dv_at(x + X_D, 0));
        shape_fill_hit(&m.sh, 0, o, d, (float)yref[0], c.prim, v2((float)yref[1], (float)yref[2]), &h);
        float gp[3 * NV] = {0}, gn[3 * NV] = {0}, gt[2 * NV] = {0};
        shape_grad g;
        memset(&g, 0, sizeof g);
        g.positions = gp;
        g.normals = gn;
        g.texcoords = gt;
        vec3 ob = v3s(0.0f), db = v3s(0.0f);
        d_shape_hit(&m.sh, &h, o, d, &a, &ob, &db, &g);
        double rhs = 0.0, rscale = 0.0;
        for (int i = 0; i < 3 * NV; ++i) {
            double t1 = (double)gp[i] * (double)(float)v[X_POS + i], t2 = (double)gn[i] * (double)(float)v[X_NRM + i];
            rhs += t1 + t2;
            rscale += fabs(t1) + fabs(t2);
        }
        for (int i = 0; i < 2 * NV; ++i) {
            double t1 = (double)gt[i] * (double)(float)v[X_TC + i];
            rhs += t1;
            rscale += fabs(t1);
        }
        double ro[6] = {(double)ob.x * (double)(float)v[X_O], (double)ob.y * (double)(float)v[X_O + 1],
                        (double)ob.z * (double)(float)v[X_O + 2], (double)db.x * (double)(float)v[X_D],
                        (double)db.y * (double)(float)v[X_D + 1], (double)db.z * (double)(float)v[X_D + 2]};
        for (int k = 0; k < 6; ++k) {
            rhs += ro[k];
            rscale += fabs(ro[k]);
        }
        /* a hit moves, so both sides are far from zero for random inputs */
        assert_true(scale > 1e-3);
        if (fabs(lhs - rhs) > 1e-5 * (scale + rscale))
            fail_msg("trial %d: <a, Jv> = %.9g, <J^T a, v> = %.9g", trial, lhs, rhs);
        /* the gradient reaches only the hit face's vertices */
        const uint32_t *ix = FACES + 3 * c.prim;
        for (uint32_t vtx = 0; vtx < NV; ++vtx) {
            if (vtx == ix[0] || vtx == ix[1] || vtx == ix[2]) continue;
            for (int k = 0; k < 3; ++k) assert_true(gp[3 * vtx + k] == 0.0f && gn[3 * vtx + k] == 0.0f);
        }
        fmesh_free(&m);
    }
}

/* A ray in the triangle's plane and a zero-area triangle: all tangents are
 * exactly zero (the intersection has no defined motion), and the adjoint
 * adds nothing. */
static void mesh_degenerate(void **state)
{
    (void)state;
    float P[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    uint32_t F[3] = {0, 1, 2};
    float N[9] = {0, 0, 1, 0, 0, 1, 0, 0, 1};
    shape sh;
    memset(&sh, 0, sizeof sh);
    sh.kind = SHAPE_MESH;
    sh.vertex_count = 3;
    sh.face_count = 1;
    sh.positions = P;
    sh.faces = F;
    sh.normals = N;
    float pd[9] = {0.3f, -0.2f, 0.5f, 0.1f, 0.4f, -0.6f, 0.2f, 0.2f, 0.7f};
    shape_tangent st;
    memset(&st, 0, sizeof st);
    st.positions = pd;
    hit_adjoint a;
    memset(&a, 0, sizeof a);
    a.p = a.ng = a.ns = v3(1.0f, 1.0f, 1.0f);
    a.uv = v2(1.0f, 1.0f);
    for (int c = 0; c < 2; ++c) {
        vec3 o = v3(-1.0f, 0.25f, 0.0f), d = v3(1.0f, 0.0f, 0.0f); /* in the plane z = 0 */
        if (c == 1) {
            P[6] = 2.0f, P[7] = 0.0f; /* vertex 2 on the line through 0 and 1 */
            o = v3(0.5f, 0.0f, 1.0f);
            d = v3(0.0f, 0.0f, -1.0f);
        }
        surface_hit h;
        shape_fill_hit(&sh, 0, o, d, 1.0f, 0, v2(0.25f, 0.25f), &h);
        hit_tangent ht;
        shape_hit_tangent(&sh, &h, o, d, v3(0.1f, 0.2f, 0.3f), v3(0.3f, 0.1f, 0.2f), &st, &ht);
        double y[NY];
        pack_tangent(&ht, y);
        for (int k = 0; k < NY; ++k) assert_true(y[k] == 0.0);
        float gp[9] = {0};
        shape_grad g;
        memset(&g, 0, sizeof g);
        g.positions = gp;
        vec3 ob = v3s(0.0f), db = v3s(0.0f);
        d_shape_hit(&sh, &h, o, d, &a, &ob, &db, &g);
        for (int k = 0; k < 9; ++k) assert_true(gp[k] == 0.0f);
        assert_true(v3_is_zero(ob) && v3_is_zero(db));
    }
}

/* ---- spheres ----------------------------------------------------------
 * Parameters c | r | o | d; outputs t | p | ng | ns | uv. */
#define S_NX 10
#define S_NY 12
static const char *const S_NAMES[S_NY] = {"t", "p.x", "p.y", "p.z", "ng.x", "ng.y", "ng.z", "ns.x", "ns.y", "ns.z", "u", "v"};

/* Nearest root t > 0 of |o + t d - c| = r in double, then the definitions. */
static void ref_sphere_hit(bool flip, const double *x, double *y)
{
    dv c = dv_at(x, 0), o = dv_at(x + 4, 0), d = dv_at(x + 7, 0);
    double r = x[3];
    dv oc = dv_sub(o, c);
    double A = dv_dot(d, d), B = 2.0 * dv_dot(oc, d), C = dv_dot(oc, oc) - r * r;
    double sq = sqrt(B * B - 4.0 * A * C);
    double t = (-B - sq) / (2.0 * A);
    if (t <= 0.0) t = (-B + sq) / (2.0 * A);
    dv l = dv_scale(dv_sub(dv_add(o, dv_scale(d, t)), c), 1.0 / r);
    dv p = dv_add(c, dv_scale(l, r));
    dv n = dv_scale(l, flip ? -1.0 : 1.0);
    double phi = atan2(l.y, l.x);
    if (phi < 0.0) phi += 2.0 * PI_D;
    double out[S_NY] = {t, p.x, p.y, p.z, n.x, n.y, n.z, n.x, n.y, n.z, phi / (2.0 * PI_D), acos(l.z) / PI_D};
    memcpy(y, out, sizeof out);
}

typedef struct fsphere {
    shape sh;
    vec3 o, d;
    surface_hit h;
} fsphere;

/* The float primal through sphere_intersect and shape_fill_hit. */
static void fsphere_build(fsphere *s, bool flip, const double *x)
{
    memset(s, 0, sizeof *s);
    s->sh.kind = SHAPE_SPHERE;
    s->sh.center = to_f(dv_at(x, 0));
    s->sh.radius = (float)x[3];
    s->sh.flip_normals = flip;
    s->o = to_f(dv_at(x + 4, 0));
    s->d = to_f(dv_at(x + 7, 0));
    float t;
    assert_true(sphere_intersect(s->sh.center, s->sh.radius, s->o, s->d, 0.0f, INFINITY, &t));
    shape_fill_hit(&s->sh, 0, s->o, s->d, t, 0, v2(0.0f, 0.0f), &s->h);
}

static void primal_sphere_hit(bool flip, const double *x, double *yf)
{
    fsphere s;
    fsphere_build(&s, flip, x);
    double out[S_NY] = {s.h.t,    s.h.p.x,  s.h.p.y,  s.h.p.z,  s.h.ng.x, s.h.ng.y,
                        s.h.ng.z, s.h.ns.x, s.h.ns.y, s.h.ns.z, s.h.uv.x, s.h.uv.y};
    memcpy(yf, out, sizeof out);
}

/* Float primal vs the double reference: t has a relative error of a few
 * float ulps times the conditioning of the root (|l.d| >= 0.3 here); the
 * rest are O(1) values with errors ~1e-7 (measured max 7e-7 relative to
 * 1 + |y|), so 5e-6. */
static void check_sphere_primal(bool flip, const double *x, const double *yref)
{
    double yf[S_NY];
    primal_sphere_hit(flip, x, yf);
    for (int k = 0; k < S_NY; ++k) assert_true(fabs(yf[k] - yref[k]) < 5e-6 * (1.0 + fabs(yref[k])));
}

/* A random sphere and a ray hitting it at |l.d| >= 0.3, away from the poles
 * (|l.z| <= 0.9) and from the u seam at azimuth 0 (|phi| >= 0.1); the
 * origin is outside (the near root) or, every third case, inside (the far
 * root). */
static void random_sphere_ray(rng *r, double *x)
{
    for (;;) {
        dv c = dvm(urand(r, -2, 2), urand(r, -2, 2), urand(r, -2, 2));
        double rad = urand(r, 0.5, 2.0);
        dv l = rand_unit(r), d = rand_unit(r);
        if (fabs(l.z) > 0.9) continue;
        double phi = atan2(l.y, l.x);
        if (fabs(phi) < 0.1) continue;
        bool inside = rng_next_float(r) < 0.34f;
        double ld = dv_dot(l, d);
        if (inside ? ld < 0.3 : ld > -0.3) continue;
        /* from inside, step back less than the chord length 2 r |l.d| */
        double back = inside ? urand(r, 0.1, 1.9) * rad * ld : urand(r, 0.5, 2.0);
        dv o = dv_sub(dv_add(c, dv_scale(l, rad)), dv_scale(d, back));
        double v[S_NX] = {c.x, c.y, c.z, rad, o.x, o.y, o.z, d.x, d.y, d.z};
        memcpy(x, v, sizeof v);
        return;
    }
}

static void sphere_tangent(bool flip, const double *x, const double *v, hit_tangent *ht)
{
    fsphere s;
    fsphere_build(&s, flip, x);
    shape_tangent st;
    memset(&st, 0, sizeof st);
    st.center = to_f(dv_at(v, 0));
    st.radius = (float)v[3];
    shape_hit_tangent(&s.sh, &s.h, s.o, s.d, to_f(dv_at(v + 4, 0)), to_f(dv_at(v + 7, 0)), &st, ht);
}

/* Tangent vs central differences of the reference over 300 cases.
 * Tolerance as for meshes: measured worst 1.5e-6 relative to (1 + |fd|)
 * (the float t feeds every output), 5e-5 leaves a margin. */
static void sphere_tangent_vs_fd(void **state)
{
    (void)state;
    rng r = rng_make(21, 0, 0, 0);
    double worst = 0.0, worst_f = 0.0;
    for (int trial = 0; trial < 300; ++trial) {
        bool flip = trial % 2 == 1;
        double x[S_NX], v[S_NX], xp[S_NX], xm[S_NX], y0[S_NY], yp[S_NY], ym[S_NY];
        random_sphere_ray(&r, x);
        random_vector(&r, v, S_NX);
        for (int i = 0; i < S_NX; ++i) {
            xp[i] = x[i] + FD_H * v[i];
            xm[i] = x[i] - FD_H * v[i];
        }
        ref_sphere_hit(flip, x, y0);
        ref_sphere_hit(flip, xp, yp);
        ref_sphere_hit(flip, xm, ym);
        check_sphere_primal(flip, x, y0);
        check_sphere_primal(flip, xp, yp);
        check_sphere_primal(flip, xm, ym);
        hit_tangent ht;
        sphere_tangent(flip, x, v, &ht);
        double yt[S_NY] = {ht.t, ht.p.x, ht.p.y, ht.p.z, ht.ng.x, ht.ng.y, ht.ng.z,
                           ht.ns.x, ht.ns.y, ht.ns.z, ht.uv.x, ht.uv.y};
        assert_true(ht.bary.x == 0.0f && ht.bary.y == 0.0f);
        for (int k = 0; k < S_NY; ++k) {
            double fd = (yp[k] - ym[k]) / (2.0 * FD_H);
            double e = fabs(yt[k] - fd) / (1.0 + fabs(fd));
            if (e > worst) worst = e;
            if (e > 5e-5) fail_msg("trial %d %s: tangent %.8g fd %.8g", trial, S_NAMES[k], yt[k], fd);
        }
        double yfp[S_NY], yfm[S_NY];
        for (int i = 0; i < S_NX; ++i) {
            xp[i] = x[i] + FD_HF * v[i];
            xm[i] = x[i] - FD_HF * v[i];
        }
        primal_sphere_hit(flip, xp, yfp);
        primal_sphere_hit(flip, xm, yfm);
        for (int k = 0; k < S_NY; ++k) {
            double fd = (yfp[k] - yfm[k]) / (2.0 * FD_HF);
            double e = fabs(yt[k] - fd) / (1.0 + fabs(fd));
            if (e > worst_f) worst_f = e;
            if (e > FD_TOL_F) fail_msg("trial %d %s: tangent %.8g float fd %.8g", trial, S_NAMES[k], yt[k], fd);
        }
    }
    print_message("sphere hit tangent: worst error %.3g (float primal fd %.3g)\n", worst, worst_f);
}

/* Adjoint identity for spheres (tolerance as for meshes; measured max
 * relative difference 7e-8). */
static void sphere_adjoint_identity(void **state)
{
    (void)state;
    rng r = rng_make(22, 0, 0, 0);
    for (int trial = 0; trial < 300; ++trial) {
        bool flip = trial % 2 == 1;
        double x[S_NX], v[S_NX];
        random_sphere_ray(&r, x);
        random_vector(&r, v, S_NX);
        for (int i = 0; i < S_NX; ++i) v[i] = (double)(float)v[i];
        hit_tangent ht;
        sphere_tangent(flip, x, v, &ht);
        hit_adjoint a;
        memset(&a, 0, sizeof a);
        a.p = v3((float)urand(&r, -1, 1), (float)urand(&r, -1, 1), (float)urand(&r, -1, 1));
        a.ng = v3((float)urand(&r, -1, 1), (float)urand(&r, -1, 1), (float)urand(&r, -1, 1));
        a.ns = v3((float)urand(&r, -1, 1), (float)urand(&r, -1, 1), (float)urand(&r, -1, 1));
        a.uv = v2((float)urand(&r, -1, 1), (float)urand(&r, -1, 1));
        double lt[11] = {a.p.x * ht.p.x,   a.p.y * ht.p.y,   a.p.z * ht.p.z,  a.ng.x * ht.ng.x,
                         a.ng.y * ht.ng.y, a.ng.z * ht.ng.z, a.ns.x * ht.ns.x, a.ns.y * ht.ns.y,
                         a.ns.z * ht.ns.z, a.uv.x * ht.uv.x, a.uv.y * ht.uv.y};
        double lhs = 0.0, scale = 0.0;
        for (int k = 0; k < 11; ++k) {
            lhs += lt[k];
            scale += fabs(lt[k]);
        }
        fsphere s;
        fsphere_build(&s, flip, x);
        float gc[3] = {0}, gr[1] = {0};
        shape_grad g;
        memset(&g, 0, sizeof g);
        g.center = gc;
        g.radius = gr;
        vec3 ob = v3s(0.0f), db = v3s(0.0f);
        d_shape_hit(&s.sh, &s.h, s.o, s.d, &a, &ob, &db, &g);
        double rt[10] = {(double)gc[0] * v[0], (double)gc[1] * v[1], (double)gc[2] * v[2], (double)gr[0] * v[3],
                         (double)ob.x * v[4],  (double)ob.y * v[5],  (double)ob.z * v[6],  (double)db.x * v[7],
                         (double)db.y * v[8],  (double)db.z * v[9]};
        double rhs = 0.0;
        for (int k = 0; k < 10; ++k) {
            rhs += rt[k];
            scale += fabs(rt[k]);
        }
        assert_true(scale > 1e-3);
        if (fabs(lhs - rhs) > 1e-5 * scale) fail_msg("trial %d: <a, Jv> = %.9g, <J^T a, v> = %.9g", trial, lhs, rhs);
    }
}

/* A grazing hit (l.d = 0 exactly) has zero tangents and adjoints; a polar
 * hit keeps finite normal tangents and a zero uv tangent. */
static void sphere_degenerate(void **state)
{
    (void)state;
    shape sh;
    memset(&sh, 0, sizeof sh);
    sh.kind = SHAPE_SPHERE;
    sh.radius = 1.0f;
    shape_tangent st;
    memset(&st, 0, sizeof st);
    st.center = v3(0.1f, 0.2f, 0.3f);
    st.radius = 0.5f;
    hit_adjoint a;
    memset(&a, 0, sizeof a);
    a.p = a.ng = a.ns = v3(1.0f, 1.0f, 1.0f);
    a.uv = v2(1.0f, 1.0f);
    /* grazing: the ray (1, 0, -1) + t (0, 0, 1) touches the unit sphere at (1, 0, 0) */
    vec3 o = v3(1.0f, 0.0f, -1.0f), d = v3(0.0f, 0.0f, 1.0f);
    surface_hit h;
    shape_fill_hit(&sh, 0, o, d, 1.0f, 0, v2(0.0f, 0.0f), &h);
    hit_tangent ht;
    shape_hit_tangent(&sh, &h, o, d, v3(0.1f, 0.2f, 0.3f), v3(0.3f, 0.1f, 0.2f), &st, &ht);
    double y[NY];
    pack_tangent(&ht, y);
    for (int k = 0; k < NY; ++k) assert_true(y[k] == 0.0);
    float gc[3] = {0}, gr[1] = {0};
    shape_grad g;
    memset(&g, 0, sizeof g);
    g.center = gc;
    g.radius = gr;
    vec3 ob = v3s(0.0f), db = v3s(0.0f);
    d_shape_hit(&sh, &h, o, d, &a, &ob, &db, &g);
    assert_true(gc[0] == 0.0f && gc[1] == 0.0f && gc[2] == 0.0f && gr[0] == 0.0f);
    assert_true(v3_is_zero(ob) && v3_is_zero(db));
    /* the north pole, hit straight down; a sideways origin motion tilts the
     * normal by o_dot / r exactly (the hit point slides with the ray) */
    o = v3(0.0f, 0.0f, 3.0f);
    d = v3(0.0f, 0.0f, -1.0f);
    shape_fill_hit(&sh, 0, o, d, 2.0f, 0, v2(0.0f, 0.0f), &h);
    memset(&st, 0, sizeof st);
    shape_hit_tangent(&sh, &h, o, d, v3(0.5f, 0.0f, 0.0f), v3s(0.0f), &st, &ht);
    pack_tangent(&ht, y);
    for (int k = 0; k < NY; ++k) assert_true(isfinite(y[k]));
    assert_true(ht.uv.x == 0.0f && ht.uv.y == 0.0f);
    /* exact: n' = (o_dot - n (n.o_dot)) / r = (0.5, 0, 0), t' = 0 */
    assert_float_equal(ht.ng.x, 0.5f, 1e-7f);
    assert_float_equal(ht.t, 0.0f, 1e-7f);
    memset(&g, 0, sizeof g);
    ob = v3s(0.0f);
    d_shape_hit(&sh, &h, o, d, &a, &ob, NULL, &g);
    assert_true(v3_is_finite(ob));
}

/* ---- derived vertex normals -------------------------------------------
 * A jittered octahedron (closed, every vertex of valence 4). */
static const uint32_t OCTA_F[24] = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
static const double OCTA_P[18] = {1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1};

static void octa_shape(shape *sh, float *pos, uint32_t *faces, const double *x)
{
    memset(sh, 0, sizeof *sh);
    for (int i = 0; i < 18; ++i) pos[i] = (float)x[i];
    memcpy(faces, OCTA_F, sizeof OCTA_F);
    sh->kind = SHAPE_MESH;
    sh->vertex_count = 6;
    sh->face_count = 8;
    sh->positions = pos;
    sh->faces = faces;
}

/* Tangent vs central differences of the double reference (itself checked
 * against mesh_compute_vertex_normals to 2e-6: float acos and normalisation
 * at 1e-7, measured max 2.8e-7), 100 random meshes and tangents. Measured
 * worst tangent error 3.3e-7 relative to (1 + |fd|); tolerance 1e-5. */
static void derived_normals_vs_fd(void **state)
{
    (void)state;
    rng r = rng_make(31, 0, 0, 0);
    double worst = 0.0, worst_f = 0.0;
    for (int trial = 0; trial < 100; ++trial) {
        double x[18], v[18], xp[18], xm[18], np[18], nm[18], n0[18];
        for (int i = 0; i < 18; ++i) x[i] = OCTA_P[i] + urand(&r, -0.25, 0.25);
        random_vector(&r, v, 18);
        for (int i = 0; i < 18; ++i) {
            v[i] = (double)(float)v[i];
            xp[i] = x[i] + FD_H * v[i];
            xm[i] = x[i] - FD_H * v[i];
        }
        ref_vertex_normals(x, 6, OCTA_F, 8, n0);
        ref_vertex_normals(xp, 6, OCTA_F, 8, np);
        ref_vertex_normals(xm, 6, OCTA_F, 8, nm);
        shape sh;
        float pos[18], vf[18], nd[18];
        uint32_t faces[24];
        octa_shape(&sh, pos, faces, x);
        assert_true(mesh_compute_vertex_normals(&sh));
        for (int i = 0; i < 18; ++i) assert_true(fabs((double)sh.derived_normals[i] - n0[i]) < 2e-6);
        free(sh.derived_normals);
        for (int i = 0; i < 18; ++i) vf[i] = (float)v[i];
        assert_true(mesh_derived_normals_tangent(&sh, vf, nd));
        for (int i = 0; i < 18; ++i) {
            double fd = (np[i] - nm[i]) / (2.0 * FD_H);
            double e = fabs((double)nd[i] - fd) / (1.0 + fabs(fd));
            if (e > worst) worst = e;
            if (e > 1e-5) fail_msg("trial %d component %d: tangent %.8g fd %.8g", trial, i, (double)nd[i], fd);
        }
        float fp[18], fm[18];
        for (int side = 0; side < 2; ++side) {
            for (int i = 0; i < 18; ++i) xp[i] = x[i] + (side == 0 ? FD_HF : -FD_HF) * v[i];
            octa_shape(&sh, pos, faces, xp);
            assert_true(mesh_compute_vertex_normals(&sh));
            memcpy(side == 0 ? fp : fm, sh.derived_normals, sizeof fp);
            free(sh.derived_normals);
        }
        for (int i = 0; i < 18; ++i) {
            double fd = ((double)fp[i] - (double)fm[i]) / (2.0 * FD_HF);
            double e = fabs((double)nd[i] - fd) / (1.0 + fabs(fd));
            if (e > worst_f) worst_f = e;
            if (e > FD_TOL_F) fail_msg("trial %d component %d: tangent %.8g float fd %.8g", trial, i, (double)nd[i], fd);
        }
    }
    print_message("derived normals tangent: worst error %.3g (float primal fd %.3g)\n", worst, worst_f);
}

/* <n_bar, N' v> = <d_mesh_derived_normals(n_bar), v>, and the adjoint
 * accumulates: calling it twice doubles the result. Sums of ~20 float
 * products; measured max relative difference 8e-8, tolerance 1e-5. */
static void derived_normals_adjoint(void **state)
{
    (void)state;
    rng r = rng_make(32, 0, 0, 0);
    for (int trial = 0; trial < 100; ++trial) {
        double x[18];
        float v[18], nb[18], nd[18], pb[18] = {0};
        for (int i = 0; i < 18; ++i) {
            x[i] = OCTA_P[i] + urand(&r, -0.25, 0.25);
            v[i] = (float)urand(&r, -1, 1);
            nb[i] = (float)urand(&r, -1, 1);
        }
        shape sh;
        float pos[18];
        uint32_t faces[24];
        octa_shape(&sh, pos, faces, x);
        assert_true(mesh_derived_normals_tangent(&sh, v, nd));
        assert_true(d_mesh_derived_normals(&sh, nb, pb));
        double lhs = 0.0, rhs = 0.0, scale = 0.0;
        for (int i = 0; i < 18; ++i) {
            lhs += (double)nb[i] * (double)nd[i];
            rhs += (double)pb[i] * (double)v[i];
            scale += fabs((double)nb[i] * (double)nd[i]) + fabs((double)pb[i] * (double)v[i]);
        }
        assert_true(scale > 1e-3);
        if (fabs(lhs - rhs) > 1e-5 * scale) fail_msg("trial %d: %.9g vs %.9g", trial, lhs, rhs);
        float pb1[18];
        memcpy(pb1, pb, sizeof pb);
        assert_true(d_mesh_derived_normals(&sh, nb, pb));
        for (int i = 0; i < 18; ++i) assert_float_equal(pb[i], 2.0f * pb1[i], 1e-6f * (1.0f + fabsf(pb1[i])));
    }
}

/* The chain a renderer uses on a mesh without stored normals: hit ns
 * through the derived normals' tangent (covered per case in
 * mesh_tangent_vs_fd with vn = derived), and in reverse d_shape_hit's normal
 * gradient pushed through d_mesh_derived_normals to positions, which must
 * equal <a, J v> for a tangent that moves only positions. Tolerance as for
 * the other adjoint identities (measured max 3e-7). */
static void derived_normals_chain(void **state)
{
    (void)state;
    rng r = rng_make(33, 0, 0, 0);
    for (int trial = 0; trial < 100; ++trial) {
        mesh_cfg c = cfg_for(trial);
        c.vn = VN_DERIVED;
        c.face_normals = false;
        double x[NX], v[NX];
        random_mesh_ray(&r, &c, x);
        random_vector(&r, v, NX);
        /* only positions move (the derived normals follow them) */
        for (int i = X_NRM; i < NX; ++i) v[i] = 0.0;
        for (int i = 0; i < 3 * NV; ++i) v[i] = (double)(float)v[i];
        hit_tangent ht;
        mesh_tangent(&c, x, v, &ht);
        hit_adjoint a;
        memset(&a, 0, sizeof a);
        a.p = v3((float)urand(&r, -1, 1), (float)urand(&r, -1, 1), (float)urand(&r, -1, 1));
        a.ng = v3((float)urand(&r, -1, 1), (float)urand(&r, -1, 1), (float)urand(&r, -1, 1));
        a.ns = v3((float)urand(&r, -1, 1), (float)urand(&r, -1, 1), (float)urand(&r, -1, 1));
        a.uv = v2((float)urand(&r, -1, 1), (float)urand(&r, -1, 1));
        double lhs = (double)v3_dot(a.p, ht.p) + (double)v3_dot(a.ng, ht.ng) + (double)v3_dot(a.ns, ht.ns) +
                     (double)(a.uv.x * ht.uv.x + a.uv.y * ht.uv.y);
        fmesh m;
        fmesh_build(&m, &c, x);
        double yref[NY];
        ref_mesh_hit(&c, x, yref);
        surface_hit h;
        vec3 o = to_f(dv_at(x + X_O, 0)), d = to_f(dv_at(x + X_D, 0));
        shape_fill_hit(&m.sh, 0, o, d, (float)yref[0], c.prim, v2((float)yref[1], (float)yref[2]), &h);
        float gp[3 * NV] = {0}, gn[3 * NV] = {0};
        shape_grad g;
        memset(&g, 0, sizeof g);
        g.positions = gp;
        g.normals = gn;
        d_shape_hit(&m.sh, &h, o, d, &a, NULL, NULL, &g);
        assert_true(d_mesh_derived_normals(&m.sh, gn, gp));
        double rhs = 0.0, scale = fabs(lhs);
        for (int i = 0; i < 3 * NV; ++i) {
            rhs += (double)gp[i] * v[i];
            scale += fabs((double)gp[i] * v[i]);
        }
        assert_true(scale > 1e-3);
        if (fabs(lhs - rhs) > 1e-5 * scale) fail_msg("trial %d: %.9g vs %.9g", trial, lhs, rhs);
        fmesh_free(&m);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(mesh_tangent_vs_fd),      cmocka_unit_test(mesh_adjoint_identity),
        cmocka_unit_test(mesh_degenerate),         cmocka_unit_test(sphere_tangent_vs_fd),
        cmocka_unit_test(sphere_adjoint_identity), cmocka_unit_test(sphere_degenerate),
        cmocka_unit_test(derived_normals_vs_fd),   cmocka_unit_test(derived_normals_adjoint),
        cmocka_unit_test(derived_normals_chain),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
