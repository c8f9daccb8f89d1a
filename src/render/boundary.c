/* Boundary terms (DESIGN.md section 3). For one boundary sample (x_b, d)
 * with boundary normal n_b (away from the occluder) the contribution is
 *     Delta L * W * geom * v / pdf,   Delta L = L_fg - L_bg,
 *     v = n_b . (xdot_b - xdot_a),
 * splatted at the pixel where the sensor side sees it.
 * - Primary: x_a is the (static) camera; silhouettes seen from its centre
 *   are sampled by the angle they subtend, and the film-space Jacobian
 *   J = |det[dpi/dt, dpi/dn_b]| turns the 1-D integral along the edge into
 *   one over the image's boundary curves.
 * - Indirect: (x_b, d) from the boundary sample space; the sensor side is
 *   traced along -d to x_a and connected to the camera directly, and for
 *   prb_projective also through short random walks from x_a (one
 *   connection kept by reservoir sampling, see indirect_eval); W is the
 *   camera's importance at x_a in ray measure: K(x_a) f(x_a; w_c, d) with
 *   K = W H / (4 tan_x tan_y) |n_a . w_c| / (r^2 cos^3 theta) the film-to-
 *   surface change of variables of a pixel, f without the cosine of d
 *   (the ray measure has it).
 * - Delta-light shadows (render/delta_shadow.h): x_b on a silhouette seen
 *   from a point, spot, projector or directional light, d toward it, the
 *   sensor side as the indirect term's, Delta L = -E (the light's weight
 *   at x_b), and x_a's velocity scaled by r_b / (r_a + r_b): the segment
 *   is pinned at the light. Its own sppi samples per pixel.
 * Background radiance is traced from x_b (offset along +n_b) along +d;
 * foreground radiance is estimated on the silhouette primitive at x_b
 * itself (never by tracing toward it), its shading normal bent just past
 * perpendicular when it faces away. Both respect max_depth counted along
 * the whole path; emission at their first vertex has MIS weight 1. */
#define _POSIX_C_SOURCE 200809L
#include "render/boundary.h"

#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "bsdfs/bsdf.h"
#include "bsdfs/frame.h"
#include "core/alloc.h"
#include "core/clock.h"
#include "core/comm.h"
#include "core/parallel.h"
#include "math/warp.h"
#include "render/camera.h"
#include "render/delta_shadow.h"
#include "render/emitter_outline.h"
#include "render/film.h"
#include "render/gradient.h"
#include "render/guiding.h"
#include "render/projection.h"
#include "emitters/emitter.h"

typedef struct bpass {
    const boundary_job *job;
    const scene *s;
    pass_film film;          /* camera, filter and image size */
    float filt_norm;         /* 1 / (integral of the 1-D filter)^2 */
    sil_item *sil;
    uint32_t sil_count;
    distrib1d sil_distrib;
    uint32_t threads;        /* workers: counters are per worker */
    uint32_t slices, slots;  /* the samples' slices and the buffers they are rendered into (render/pass.h) */
    uint64_t np, ni, nd;     /* sample counts of the primary, indirect and delta-shadow terms */
    delta_shadow_set ds;     /* the delta lights' silhouettes (nd > 0 only where it has some) */
    float **img;             /* forward: per slot */
    double *img_total;       /* forward: the merged image */
    bwd_worker *workers;     /* reverse: per slot */
    uint64_t *nonfinite;     /* per worker */
    path_counters *counters; /* per worker */
    const projector *proj;   /* projective initialisation */
    guide_mixture guide;     /* indirect guiding; both pointers NULL: unguided lune sampling */
    const struct guide_warp *warp; /* a kept guide's layout onto this render's (NULL: built by this render) */
    uint64_t (*guided)[2];   /* per worker: guided indirect draws, and those of non-zero value */
    bool walk;               /* sensor-side random walk (prb_projective, path) */
} bpass;

static float boundary_eps(const scene *s, vec3 x) { return 10.0f * ray_epsilon(x) + 1e-6f * s->scene_radius; }

/* ---- film splatting --------------------------------------------------- */

static float filter_integral(const rfilter *f)
{
    double acc = 0.0;
    const int n = 4096;
    for (int i = 0; i < n; ++i) {
        float x = -f->radius + 2.0f * f->radius * ((float)i + 0.5f) / (float)n;
        acc += (double)rfilter_eval(f, x);
    }
    return (float)(acc * 2.0 * (double)f->radius / n);
}

/* The foreground hit: the silhouette primitive at x_b, seen along d, with
 * the shading and geometric normals bent just past perpendicular where they
 * face away or graze. */
static void foreground_hit(const scene *s, const bsample *b, surface_hit *h)
{
    shape_silhouette_hit(&s->shapes[b->shape], b, h);
    vec3 wi = v3_neg(b->d);
    float c = v3_dot(h->ns, wi);
    if (c < 1e-3f) h->ns = v3_normalize(v3_fma(h->ns, wi, 1e-3f - c));
    /* the geometric normal likewise: at a sphere's outline it is perpendicular to wi up to rounding, and a sign
     * taken from that rounding put it inside the sphere for some samples, where the side checks reject the
     * BSDF's samples (the primary term 1.22x FD seen from 32 degrees above) */
    float cg = v3_dot(h->ng, wi);
    if (cg < -1e-3f) {
        h->ng = v3_neg(h->ng);
        cg = -cg;
    }
    if (cg < 1e-3f) h->ng = v3_normalize(v3_fma(h->ng, wi, 1e-3f - cg));
}

/* Where the indirect term's background ray starts: on the sensor-side ray
 * between x_a and x_b, s = min(2 eps, L / 2) before x_b (L the distance
 * from x_a), and a ray epsilon off it along +n_b, onto the background side
 * of the plane through the edge and d, where the edge's own faces are not
 * (the primary term's camera ray just beside x_b, seen from x_a). False
 * when something other than the occluder lies across that ray epsilon: an
 * edge lying on another surface (a wall's bottom edge on a floor) with n_b
 * pointing into it. A ray started a boundary epsilon beside x_b and 2
 * epsilon toward the sensor side would see the sheet in front of a gap
 * between two sheets (test sheets_with_a_gap_in_a_mirror), and a smaller
 * offset with the same step back would start beneath a receiver lying
 * within 2 epsilon of x_b (sheets_casting_a_shadow: B's shadow on A's rim). */
static bool background_origin(const render_view *v, const bsample *b, vec3 xa, float eps, path_counters *c, vec3 *o)
{
    float L = v3_dot(v3_sub(b->xb, xa), b->d);
    if (!(L > 0.0f)) return false;
    vec3 p1 = v3_fma(b->xb, b->d, -fminf(2.0f * eps, 0.5f * L));
    float lat = ray_epsilon(b->xb);
    *o = v3_fma(p1, b->nb, lat);
    ray_hit rh;
    c->rays++;
    if (!accel_intersect(v->a, p1, b->nb, 0.0f, lat, &rh)) return true;
    return rh.shape == b->shape;
}

/* Velocity of x_b (forward mode). */
static vec3 xb_velocity(const bpass *p, const bsample *b)
{
    return shape_xb_velocity(&p->s->shapes[b->shape], &p->job->bs->shapes[b->bshape], b, &p->job->fwd->st[b->shape]);
}

/* Reverse of xb_velocity: g = c * n_b onto what moves x_b. */
static void xb_adjoint(const bpass *p, bwd_worker *w, const bsample *b, vec3 g)
{
    shape_grad sg = shape_buffers(p->s, p->job->ix, &w->gb, w->derived_bar, b->shape);
    shape_xb_adjoint(&p->s->shapes[b->shape], &p->job->bs->shapes[b->bshape], b, g, &sg);
}

bool boundary_radiance_jump(const render_view *v, const bsample *b, vec3 xa, int depth0, rng *r, path_counters *c,
                            vec3 *dl)
{
    vec3 o;
    if (!background_origin(v, b, xa, boundary_eps(v->s, b->xb), c, &o)) return false;
    vec3 Lbg = path_li_ex(v, o, b->d, 0.0f, INFINITY, NULL, depth0, false, r, c);
    surface_hit hf;
    foreground_hit(v->s, b, &hf);
    vec3 Lfg = path_li_ex(v, xa, b->d, 0.0f, INFINITY, &hf, depth0, false, r, c);
    *dl = v3_sub(Lfg, Lbg);
    return true;
}

/* ---- the primary term ----------------------------------------------------- */

/* The silhouettes seen by the camera, every shape's, and their
 * distribution: seen from the pinhole by subtended angle
 * (shape_silhouettes), along the axis of an orthographic camera by length
 * across it (shape_silhouettes_parallel), and for a thinlens every
 * silhouette seen from some point of its lens, by the angle subtended at
 * its centre (shape_silhouettes_disk). */
static pn_status build_silhouettes(bpass *p, errbuf *err)
{
    const boundary_space *bs = p->job->bs;
    const scene *s = p->s;
    uint32_t cap = 0;
    for (uint32_t i = 0; i < bs->count; ++i) cap += shape_silhouette_cap(&bs->shapes[i]);
    p->sil = mem_malloc(sizeof(sil_item) * (cap ? cap : 1u));
    float *w = mem_malloc(sizeof(float) * (cap ? cap : 1u));
    if (!p->sil || !w) {
        mem_free(w);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for silhouettes");
    }
    uint32_t n = 0;
    for (uint32_t i = 0; i < bs->count; ++i) {
        const bshape *b = &bs->shapes[i];
        const shape *sh = &s->shapes[b->shape];
        const camera *cam = &p->film.cam;
        switch (cam->kind) {
        case SENSOR_PERSPECTIVE: n += shape_silhouettes(sh, b, i, cam->origin, p->sil + n, w + n); break;
        case SENSOR_THINLENS:
            n += shape_silhouettes_disk(sh, b, i, cam->origin, cam->forward, cam->aperture, p->sil + n, w + n);
            break;
        case SENSOR_ORTHOGRAPHIC: n += shape_silhouettes_parallel(sh, b, i, cam->forward, p->sil + n, w + n); break;
        case SENSOR_KIND_COUNT: break;
        }
    }
    /* silhouettes that all subtend no angle leave the primary term nothing
     * to sample; failing to build their distribution otherwise is memory */
    bool any = false;
    for (uint32_t i = 0; i < n && !any; ++i) any = isfinite(w[i]) && w[i] > 0.0f;
    bool ok = !any || distrib1d_init(&p->sil_distrib, w, n);
    p->sil_count = any && ok ? n : 0;
    mem_free(w);
    return ok ? PN_OK : pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for silhouettes");
}

/* The primary visibility ray stops short of x_b by this fraction of its
 * distance from the camera, and the background ray passes x_b this far
 * (times the distance) on the background side (1e-5: about 2e-3 pixel at
 * the benchmark's 40 degrees and 160 pixels, far above the rounding of a
 * ray-triangle test). */
#define PRIMARY_OFFSET 1e-5f

/* The first hit along o + t w, t in [tmin, tmax), that is not the
 * silhouette's own primitive: the faces of the edge (they lie on one side
 * of the plane through the edge and d, so a ray along d meets them only at
 * x_b, but where a face is nearly edge-on the hit's distance is
 * ill-conditioned), or the sphere the ray is tangent to. Other faces of the
 * same mesh count: a fold's sheet in front of an inner silhouette hides it.
 * 1 with the hit in *rh, 0 when there is none, -1 when eight own hits in a
 * row left the question open. */
static int foreign_hit(const bpass *p, const bsample *b, vec3 o, vec3 w, float tmin, float tmax, path_counters *c,
                       ray_hit *rh)
{
    const bshape *bsh = &p->job->bs->shapes[b->bshape];
    for (int k = 0; k < 8 && tmin < tmax; ++k) {
        c->rays++;
        if (!accel_intersect(p->job->v->a, o, w, tmin, tmax, rh)) return 0;
        bool own = rh->shape == (int32_t)b->shape && shape_is_own_prim(bsh, b, rh->prim);
        if (!own) return 1;
        tmin = nextafterf(rh->t, INFINITY);
    }
    return tmin >= tmax ? 0 : -1;
}

/* Nothing between the camera ray's start eye (the pinhole, lens point or
 * near-plane point) and x_b, at distance dist, but the silhouette's own
 * primitive. */
static bool primary_visible(const bpass *p, const bsample *b, vec3 eye, float dist, path_counters *c)
{
    ray_hit rh;
    float t0 = camera_near_t(&p->film.cam, b->d);
    return foreign_hit(p, b, eye, b->d, t0, dist * (1.0f - PRIMARY_OFFSET), c, &rh) == 0;
}

/* The point at u along silhouette `item` of bsh as the camera sees it from
 * camera-space lens point al (see build_silhouettes). */
static bool primary_point(const bpass *p, const shape *sh, const bshape *bsh, uint32_t item, vec3 al, float u,
                          bsample *b, vec3 *t, float *len)
{
    const camera *cam = &p->film.cam;
    switch (cam->kind) {
    case SENSOR_PERSPECTIVE: return shape_silhouette_point(sh, bsh, item, cam->origin, u, b, t, len);
    case SENSOR_THINLENS:
        return shape_silhouette_point(sh, bsh, item, mat4_point(cam->to_world, al), u, b, t, len);
    case SENSOR_ORTHOGRAPHIC: return shape_silhouette_point_parallel(sh, bsh, item, cam->forward, u, b, t, len);
    case SENSOR_KIND_COUNT: break;
    }
    return false;
}

/* One primary sample: fills b (x_b, d, n_b, ...) and returns the value
 * Delta L * J / pdf (per unit normal velocity); false for a zero sample.
 * A thinlens first draws its lens point al uniformly (the pixel value
 * averages over the lens, so the lens density cancels that average): the
 * term is then the pinhole's, seen from al, with the film mapping of the
 * rays through al. */
static bool primary_sample(const bpass *p, rng *r, path_counters *c, bsample *b, vec3 *value, float *fx, float *fy)
{
    const scene *s = p->s;
    const camera *cam = &p->film.cam;
    if (p->sil_count == 0) return false;
    float u0 = rng_next_float(r), u1 = rng_next_float(r);
    vec3 al = v3s(0.0f);
    if (camera_has_lens(cam)) {
        vec2 ul;
        ul.x = rng_next_float(r);
        ul.y = rng_next_float(r);
        al = camera_lens_point(cam, ul);
    }
    uint32_t k = distrib1d_sample(&p->sil_distrib, u0, NULL);
    const sil_item *it = &p->sil[k];
    const bshape *bsh = &p->job->bs->shapes[it->bshape];
    const shape *sh = &s->shapes[bsh->shape];
    memset(b, 0, sizeof *b);
    b->shape = bsh->shape;
    b->bshape = it->bshape;
    b->kind = bsh->kind;
    float len, Jt;
    vec3 t;
    if (!primary_point(p, sh, bsh, it->item, al, u1, b, &t, &len)) return false;
    float pdf_len = p->sil_distrib.pmf[k] / len;
    if (!camera_project_lens(cam, al, b->xb, fx, fy) || !camera_on_film(cam, *fx, *fy)) return false;
    /* Visible: nothing on the way from the camera to x_b itself (the
     * edge's own faces are met at x_b, not before). Seen from the camera, a
     * tessellated smooth surface near edge-on folds into several silhouette
     * edges a fraction of a pixel and 1e-4 of depth apart, and a sheet in
     * front hides the inner ones. The background is what the camera sees
     * just beside x_b on the background side: the camera ray through
     * x_b + PRIMARY_OFFSET dist n_b. (A ray along d started a boundary
     * epsilon beside x_b and toward the camera would step over the fold's
     * other sheets there: into the sheet in front of a gap between two,
     * tests sheets_a_hair_apart, sheets_with_a_gap.)
     * An edge lying on a surface (a wall standing on a floor) sees that
     * surface just beyond x_b, which is its background. */
    vec3 eye = camera_eye(cam, al, b->xb);
    float dist = v3_length(v3_sub(b->xb, eye));
    if (!primary_visible(p, b, eye, dist, c)) return false;
    Jt = camera_film_jacobian(cam, al, b->xb, t, b->nb);
    if (!(Jt > 0.0f) || !(pdf_len > 0.0f)) return false;
    bool hide = s->integrator.hide_emitters;
    vec3 q = v3_fma(b->xb, b->nb, PRIMARY_OFFSET * dist), eye_bg = camera_eye(cam, al, q);
    vec3 dbg = cam->kind == SENSOR_ORTHOGRAPHIC ? b->d : v3_normalize(v3_sub(q, eye_bg));
    vec3 Lbg = path_li_ex(p->job->v, eye_bg, dbg, camera_near_t(cam, dbg), INFINITY, NULL, 0, hide, r, c);
    surface_hit hf;
    foreground_hit(s, b, &hf);
    vec3 Lfg = path_li_ex(p->job->v, eye, b->d, 0.0f, INFINITY, &hf, 0, hide, r, c);
    b->valid = true;
    *value = v3_scale(v3_sub(Lfg, Lbg), Jt / pdf_len);
    return true;
}

/* ---- the indirect term ---------------------------------------------------- */

/* The sensor side of an indirect sample, as the chain of section 2 sees
 * it: link 0 is the camera ray to the connected vertex, each further link
 * the fixed-direction ray from the previous vertex to the next, the last
 * one hitting x_a. A link's `delta` says that the direction leaving its
 * hit toward the next link was a Dirac lobe (it then follows the normal,
 * with relative IOR eta along the chain). */
#define SENSOR_WALK_MAX 6 /* vertices of a sensor-side walk, x_a included */
#define SENSOR_WALKS 4    /* walks per boundary sample (they share its Delta L) */

typedef struct sensor_link {
    surface_hit h;
    vec3 o, d;
    float eta;
    bool delta;
} sensor_link;

typedef struct sensor_vertex {
    sensor_link l[SENSOR_WALK_MAX];
    int n;
} sensor_vertex;

typedef struct walk_vertex {
    surface_hit h;
    vec3 wl;                 /* toward the light side: +d at x_a, else toward the previous vertex */
    vec3 wn;                 /* sampled toward the camera side */
    bsdf_sample_rec bs;
} walk_vertex;

/* Importance arriving at walk vertex x from the camera in the ray measure
 * of its light-side direction: W = K f(w_c, w_l) |n_s.w_l| / |n_g.w_l|,
 * with K = G |n_g.w_c| the film-to-surface change of variables of a pixel
 * (camera_connect: G = W H / (4 tan_x tan_y) / (r^2 cos^3 theta) for a
 * pinhole or a lens point drawn from `lens`, W H / film area for an
 * orthographic camera). *y: the sensor point the connection reaches.
 * False when the camera does not see x. */
static bool connect_to_camera(const bpass *p, const surface_hit *h, const bsdf_closure *bc, frame fr, vec3 wl_local,
                              float cos_l, vec2 lens, path_counters *c, vec3 *W, vec3 *y, float *fx, float *fy)
{
    float G;
    if (!camera_connect(&p->film.cam, h->p, lens, y, fx, fy, &G)) return false;
    vec3 wc = v3_sub(*y, h->p);
    float dist = v3_length(wc);
    if (!(dist > 0.0f)) return false;
    wc = v3_scale(wc, 1.0f / dist);
    float cos_a = fabsf(v3_dot(h->ng, wc));
    if (!(cos_a > 0.0f)) return false;
    vec3 fe = bsdf_eval(bc, frame_to_local(fr, wc), wl_local);
    if (v3_is_zero(fe)) return false;
    c->rays++;
    if (accel_occluded(p->job->v->a, spawn_origin(h->p, h->ng, wc), wc, 0.0f, dist * (1.0f - 1e-4f))) return false;
    *W = v3_scale(fe, G * cos_a / cos_l);
    return true;
}

/* Builds the chain of the walk vertices wv[0..m] seen from the camera's
 * sensor point y through wv[m]: each hit rebuilt for the ray of its own
 * link. */
static bool build_chain(const bpass *p, const walk_vertex *wv, int m0, vec3 y, sensor_vertex *sv)
{
    const scene *s = p->s;
    sv->n = m0 + 1;
    for (int k = 0; k <= m0; ++k) {
        int m = m0 - k;
        sensor_link *l = &sv->l[k];
        l->o = k == 0 ? y : wv[m + 1].h.p;
        vec3 seg = v3_sub(wv[m].h.p, l->o);
        float t = v3_length(seg);
        if (!(t > 0.0f)) return false;
        l->d = v3_scale(seg, 1.0f / t);
        shape_fill_hit(&s->shapes[wv[m].h.shape], wv[m].h.shape, l->o, l->d, t, wv[m].h.prim, wv[m].h.bary, &l->h);
        /* the connected vertex's direction toward the next is held fixed,
         * and x_a's own (d) is not part of the chain */
        l->delta = k > 0 && m > 0 && wv[m].bs.delta;
        l->eta = l->delta ? 1.0f / wv[m].bs.eta : 1.0f;
    }
    return true;
}

/* Weighted reservoir over candidate camera connections. */
typedef struct reservoir {
    float wsum, w;
    vec3 W;
    int m;
    float fx, fy;
} reservoir;

static void reservoir_add(reservoir *rs, const bpass *p, const walk_vertex *wv, int m, vec3 W, vec3 y, float fx,
                          float fy, rng *r, sensor_vertex *sv)
{
    float w = v3_max_comp(v3(fabsf(W.x), fabsf(W.y), fabsf(W.z)));
    if (!(w > 0.0f) || !isfinite(w)) return;
    rs->wsum += w;
    if (!(rng_next_float(r) * rs->wsum < w)) return;
    if (!build_chain(p, wv, m, y, sv)) return;
    rs->w = w;
    rs->W = W;
    rs->m = m;
    rs->fx = fx;
    rs->fy = fy;
}

/* x_a: the first surface along -d from x_b other than the silhouette's own
 * faces (or the sphere it is tangent to), as primary_visible sees x_b from
 * the camera. The ray starts a ray epsilon beyond x_b along +d, so that a
 * surface through x_b (the floor under a wall's bottom edge: the shadow's
 * contact) is met, not stepped over. A ray along -d started a boundary
 * epsilon beside x_b and toward the sensor side would pass in front of the
 * sheet that hides an inner fold edge from x_a, and count the fold (test
 * sheets_casting_a_shadow). */
static bool sensor_hit(const bpass *p, const bsample *b, path_counters *c, surface_hit *h)
{
    vec3 o = v3_fma(b->xb, b->d, ray_epsilon(b->xb)), w = v3_neg(b->d);
    ray_hit rh;
    if (foreign_hit(p, b, o, w, 0.0f, INFINITY, c, &rh) != 1) return false;
    shape_fill_hit(&p->s->shapes[rh.shape], rh.shape, o, w, rh.t, rh.prim, rh.bary, h);
    return true;
}

/* The sensor side of boundary sample b, x_a = wv[0].h found by the caller
 * (the first hit along -d): x_a connected directly to the camera, and for
 * prb_projective also SENSOR_WALKS short random walks from it toward the
 * camera (BSDF sampling in importance transport: the weight of a step from
 * light side w_l to w is f(w, w_l) |n_s.w_l| |n_g.w| / (|n_s.w| |n_g.w_l|
 * pdf), with f(w, w_l) = f(w_l, w) eta^2 across a refraction). Every walk
 * vertex with a smooth lobe is a candidate camera connection (its
 * importance divided by the number of walks); one candidate is kept by
 * weighted reservoir sampling on its importance and scaled by (sum of
 * weights) / (its weight), which keeps the sum over all connections in
 * expectation (uniform weights would give the count of valid
 * connections). Delta vertices only pass a walk on. The whole path
 * respects max_depth: vertex m of a walk is at depth m (the camera
 * connection's hit is depth 0) and the boundary segment's far end at depth
 * m + 1. `shared`: x_a's BSDF factor is weighted by 1 - outline_weight (a
 * light's outline that the continuous pass samples too; delta lobes are
 * left whole). On success *W is the kept connection's importance, *m its
 * vertex, sv its chain and (fx, fy) its film position. */
static bool sensor_side(const bpass *p, const bsample *b, bool shared, rng *r, path_counters *c, walk_vertex *wv,
                        sensor_vertex *sv, vec3 *W, int *m_kept, float *fx, float *fy)
{
    const scene *s = p->s;
    const render_view *v = p->job->v;
    wv[0].wl = b->d;
    int walk = p->walk ? SENSOR_WALK_MAX : 1;
    int md = s->integrator.max_depth;
    if (md >= 0 && walk > md - 1) walk = md - 1;
    reservoir rs = {0.0f, 0.0f, {0.0f, 0.0f, 0.0f}, -1, 0.0f, 0.0f};
    const float inv_walks = 1.0f / (float)SENSOR_WALKS;
    for (int j = 0; j < (walk > 1 ? SENSOR_WALKS : 1); ++j) {
        vec3 beta = v3s(1.0f);
        for (int m = 0; m < walk; ++m) {
            walk_vertex *x = &wv[m];
            const shape *sh = &s->shapes[x->h.shape];
            bsdf_closure bc;
            frame fr = bsdf_at_hit(s, &s->bsdfs[sh->bsdf], &x->h, x->wl, &bc);
            vec3 wl_local = frame_to_local(fr, x->wl);
            float cos_l = fabsf(v3_dot(x->h.ng, x->wl));
            if (!(cos_l > 1e-6f)) break;
            vec3 Wm, y;
            float mx, my;
            /* x_a's direct connection is the same for every walk: once */
            if ((m > 0 || j == 0) && bsdf_has_smooth(&bc)) {
                vec2 lens = v2(0.0f, 0.0f);
                if (camera_has_lens(&p->film.cam)) {
                    lens.x = rng_next_float(r);
                    lens.y = rng_next_float(r);
                }
                if (connect_to_camera(p, &x->h, &bc, fr, wl_local, cos_l, lens, c, &Wm, &y, &mx, &my)) {
                    float keep = 1.0f;
                    if (shared && m == 0 && j == 0)
                        keep = 1.0f - outline_weight(&bc, frame_to_local(fr, v3_normalize(v3_sub(y, x->h.p))), wl_local);
                    if (keep > 0.0f)
                        reservoir_add(&rs, p, wv, m, v3_scale(v3_mul(Wm, beta), (m > 0 ? inv_walks : 1.0f) * keep), y,
                                      mx, my, r, sv);
                }
            }
            if (m + 1 >= walk) break;
            float u1 = rng_next_float(r);
            vec2 u2 = v2(rng_next_float(r), rng_next_float(r));
            if (!bsdf_sample(&bc, wl_local, u1, u2, &x->bs)) break;
            vec3 wn = frame_to_world(fr, x->bs.wo);
            float cos_n = fabsf(v3_dot(x->h.ng, wn));
            if (!x->bs.delta && (v3_dot(wn, x->h.ng) > 0.0f) != (x->bs.wo.z > 0.0f)) break;
            if (!(fabsf(x->bs.wo.z) > 1e-6f) || !(cos_n > 1e-6f)) break;
            float k = x->bs.eta * x->bs.eta * fabsf(wl_local.z) * cos_n / (fabsf(x->bs.wo.z) * cos_l);
            if (shared && m == 0 && !x->bs.delta) k *= 1.0f - outline_weight(&bc, x->bs.wo, wl_local);
            beta = v3_mul(beta, v3_scale(x->bs.weight, k));
            if (v3_is_zero(beta) || !v3_is_finite(beta)) break;
            x->wn = wn;
            if (!trace_ray(v, spawn_origin(x->h.p, x->h.ng, wn), wn, 0.0f, INFINITY, &wv[m + 1].h, c)) break;
            wv[m + 1].wl = v3_neg(wn);
        }
    }
    if (rs.m < 0) return false;
    *fx = rs.fx;
    *fy = rs.fy;
    *m_kept = rs.m;
    *W = v3_scale(rs.W, rs.wsum / rs.w);
    return true;
}

/* The indirect sample at u (mode: how u encodes the direction): the sensor
 * side (sensor_side) from x_a, the first hit along -d, and the radiance
 * jump across the segment, both estimates starting at the depth of the
 * kept connection. */
static bool indirect_eval(const bpass *p, const float u[3], bdir_mode mode, rng *r, path_counters *c, bsample *b,
                          sensor_vertex *sv, vec3 *value, float *fx, float *fy)
{
    const scene *s = p->s;
    const render_view *v = p->job->v;
    boundary_sample_eval(p->job->bs, s, u[0], u[1], u[2], mode, b);
    if (!b->valid || !(b->pdf > 0.0f)) return false;
    b->valid = false;
    float eps = boundary_eps(s, b->xb);
    walk_vertex wv[SENSOR_WALK_MAX];
    vec3 o;
    if (!sensor_hit(p, b, c, &wv[0].h) || !background_origin(v, b, wv[0].h.p, eps, c, &o)) return false;
    /* a light's outline seen from x_a through a smooth lobe is shared with
     * the continuous pass's outline samples (emitter_outline.h) */
    const struct outline_set *ol = p->job->outlines;
    bool shared = ol && ol->covered[b->shape];
    vec3 W;
    int m;
    if (!sensor_side(p, b, shared, r, c, wv, sv, &W, &m, fx, fy)) return false;
    vec3 Lbg = path_li_ex(v, o, b->d, 0.0f, INFINITY, NULL, 1 + m, false, r, c);
    surface_hit hf;
    foreground_hit(s, b, &hf);
    vec3 Lfg = path_li_ex(v, wv[0].h.p, b->d, 0.0f, INFINITY, &hf, 1 + m, false, r, c);
    *value = v3_scale(v3_mul(v3_sub(Lfg, Lbg), W), b->geom / b->pdf);
    b->valid = true;
    return true;
}

/* ---- the shadows of delta lights ------------------------------------------ */

/* One sample of the delta lights' shadow edges (render/delta_shadow.h):
 * x_b on a silhouette seen from the light, d toward the light, the
 * receiver y = x_a the first hit along -d (as the indirect term finds it),
 * its importance from the sensor side (sensor_side, no outline sharing: a
 * delta light has no outline), and the value W (-E) sin(phi) / pdf, E the
 * light's weight at x_b. *ka = r_b / (r_a + r_b): the share of x_a's
 * velocity in that of the segment's point at x_b (1 for a directional
 * light, whose segments keep their direction). */
static bool delta_sample(const bpass *p, rng *r, path_counters *c, bsample *b, sensor_vertex *sv, vec3 *value,
                         float *fx, float *fy, float *ka)
{
    const scene *s = p->s;
    const render_view *v = p->job->v;
    const delta_caster *dc;
    float u0 = rng_next_float(r), u1 = rng_next_float(r);
    if (!delta_shadow_sample(&p->ds, s, p->job->bs, u0, u1, b, &dc)) return false;
    b->valid = false;
    walk_vertex wv[SENSOR_WALK_MAX];
    vec3 o, E, W;
    float r_b;
    int m;
    if (!sensor_hit(p, b, c, &wv[0].h) || !background_origin(v, b, wv[0].h.p, boundary_eps(s, b->xb), c, &o))
        return false;
    if (!delta_shadow_light(v, dc, b, o, c, &E, &r_b)) return false;
    if (!sensor_side(p, b, false, r, c, wv, sv, &W, &m, fx, fy)) return false;
    float r_a = v3_length(v3_sub(b->xb, wv[0].h.p));
    *ka = isinf(r_b) ? 1.0f : r_b / (r_a + r_b);
    *value = v3_scale(v3_mul(E, W), -b->geom / b->pdf);
    b->valid = true;
    return true;
}

/* Velocity of x_a along the chain (forward mode): every link's origin moves
 * with the previous hit; directions are fixed except behind delta lobes. */
static vec3 xa_velocity(const bpass *p, const sensor_vertex *sv)
{
    const scene *s = p->s;
    vec3 o_dot = v3s(0.0f), d_dot = v3s(0.0f);
    hit_tangent ht;
    memset(&ht, 0, sizeof ht);
    for (int k = 0; k < sv->n; ++k) {
        const sensor_link *l = &sv->l[k];
        shape_hit_tangent(&s->shapes[l->h.shape], &l->h, l->o, l->d, o_dot, d_dot, &p->job->fwd->st[l->h.shape], &ht);
        if (k + 1 < sv->n)
            d_dot = l->delta ? delta_direction_dot(v3_neg(l->d), v3_neg(d_dot), l->h.ns, ht.ns, sv->l[k + 1].d, l->eta)
                             : v3s(0.0f);
        o_dot = ht.p;
    }
    return ht.p;
}

/* Reverse of xa_velocity: the adjoint g of x_a's position, back along the
 * chain to every primitive that moves a link's hit. */
static void xa_adjoint(const bpass *p, bwd_worker *w, const sensor_vertex *sv, vec3 g)
{
    const scene *s = p->s;
    vec3 p_bar = g, d_bar = v3s(0.0f); /* adjoints of the current hit and of the direction leaving it */
    for (int k = sv->n - 1; k >= 0; --k) {
        const sensor_link *l = &sv->l[k];
        hit_adjoint ha;
        memset(&ha, 0, sizeof ha);
        ha.p = p_bar;
        vec3 dk_bar = v3s(0.0f);
        if (l->delta && k + 1 < sv->n) {
            vec3 wi_bar = v3s(0.0f);
            d_delta_direction(v3_neg(l->d), l->h.ns, sv->l[k + 1].d, l->eta, d_bar, &wi_bar, &ha.ns);
            dk_bar = v3_neg(wi_bar);
        }
        shape_grad sg = shape_buffers(s, p->job->ix, &w->gb, w->derived_bar, l->h.shape);
        vec3 o_bar = v3s(0.0f);
        d_shape_hit(&s->shapes[l->h.shape], &l->h, l->o, l->d, &ha, &o_bar, &dk_bar, &sg);
        p_bar = o_bar;
        d_bar = dk_bar;
    }
}

static float warp_from_guide(const bpass *p, const float ug[3], float u[3]);
static float warp_to_guide(const bpass *p, const float u[3], float ug[3]);

/* One indirect sample: unguided (lune directions), or guided by the grid
 * or the octree over uniform sphere directions, mixed with the unguided
 * lune strategy with probability guiding_mix. The guided densities are
 * built without a uniform part; the sample is weighted by the mixture
 * density in the boundary measure, (1 - a) q(u_sphere) p_sphere + a p_lune
 * (one-sample MIS with the balance heuristic). A region the guide missed is
 * thus covered by the lune strategy, whose directions are all valid ones
 * (the uniform sphere wastes most of them on edges of smooth meshes), which
 * bounds the weight of such samples far tighter. */
static bool indirect_sample(const bpass *p, rng *r, path_counters *c, bsample *b, sensor_vertex *sv, vec3 *value,
                            float *fx, float *fy, uint64_t guided[2])
{
    float u[3];
    float r0 = rng_next_float(r), r1 = rng_next_float(r), r2 = rng_next_float(r);
    if (!p->guide.grid && !p->guide.oct) {
        u[0] = r0;
        u[1] = r1;
        u[2] = r2;
        return indirect_eval(p, u, BDIR_LUNE, r, c, b, sv, value, fx, fy);
    }
    float a = p->s->integrator.guiding_mix;
    bool lune = rng_next_float(r) < a;
    float q = 0.0f;
    if (lune) {
        u[0] = r0;
        u[1] = r1;
        u[2] = r2;
    } else {
        float rs = p->guide.grid && p->guide.oct ? rng_next_float(r) : 0.0f;
        float ug[3];
        q = guide_mixture_sample(&p->guide, rs, r0, r1, r2, p->warp ? ug : u);
        if (p->warp) q *= warp_from_guide(p, ug, u);
        guided[0]++;
        if (!(q > 0.0f)) return false;
    }
    if (!indirect_eval(p, u, lune ? BDIR_LUNE : BDIR_SPHERE, r, c, b, sv, value, fx, fy)) return false;
    if (!lune && (value->x != 0.0f || value->y != 0.0f || value->z != 0.0f)) guided[1]++;
    const boundary_space *bs = p->job->bs;
    if (lune) {
        float us[3], ug[3];
        if (boundary_sample_invert(bs, p->s, b, BDIR_SPHERE, us)) {
            if (!p->warp) {
                q = guide_mixture_pdf(&p->guide, us);
            } else {
                float f = warp_to_guide(p, us, ug);
                q = f > 0.0f ? guide_mixture_pdf(&p->guide, ug) / f : 0.0f;
            }
        }
    }
    float ps = boundary_sample_pdf(bs, p->s, b, BDIR_SPHERE), pl = boundary_sample_pdf(bs, p->s, b, BDIR_LUNE);
    float pm = (1.0f - a) * q * ps + a * pl;
    if (!(pm > 0.0f)) return false;
    *value = v3_scale(*value, b->pdf / pm);
    return true;
}

/* The guiding target: max over channels of |Delta L W geom / p| at u, no
 * motion term, so one structure serves every parameter. */
static float indirect_target(void *user, const float u[3], uint64_t key, int worker)
{
    bpass *p = (bpass *)user;
    rng r = rng_make(p->job->seed, key, 0, 5);
    bsample b;
    sensor_vertex sv;
    vec3 value;
    float fx, fy;
    if (!indirect_eval(p, u, BDIR_SPHERE, &r, &p->counters[worker], &b, &sv, &value, &fx, &fy)) return 0.0f;
    return fmaxf(fabsf(value.x), fmaxf(fabsf(value.y), fabsf(value.z)));
}

/* ---- projective seeds ------------------------------------------------------ */

/* Seed k of the projective initialisation (projection_seed_path). */
static bool projective_point(bpass *p, uint64_t k, int worker, float u[3])
{
    rng r = rng_make(p->job->seed, k, 0, 6);
    return projection_seed_path(p->proj, p->job->v, &p->film.cam, p->film.W, p->film.H, &r, &p->counters[worker], u);
}

/* A projected sample and the integrand there (projective grid). */
static bool projective_seed(void *user, uint64_t k, int worker, float u[3], float *value)
{
    bpass *p = (bpass *)user;
    if (!projective_point(p, k, worker, u)) return false;
    *value = indirect_target(p, u, k ^ 0x70726f6au, worker);
    return true;
}

/* The guiding grid's resolution: the integrator's grid_res_*, or where
 * unset, scaled with the budget. The paper's grid is 10000 x 100 x 100 (x:
 * the shapes' 1-D coordinate); ours has about one cell per four indirect
 * samples at that aspect ratio, within [100 x 4 x 4, 10000 x 100 x 100]. */
static void grid_resolution(const bpass *p, uint32_t res[3])
{
    const integrator *it = &p->s->integrator;
    for (int k = 0; k < 3; ++k) res[k] = it->grid_res[k];
    if (res[0] && res[1] && res[2]) return;
    double k = cbrt((double)p->ni / 4.0 / 100.0);
    if (k < 4.0) k = 4.0;
    if (k > 100.0) k = 100.0;
    if (!res[0]) res[0] = (uint32_t)(100.0 * k);
    if (!res[1]) res[1] = (uint32_t)k;
    if (!res[2]) res[2] = (uint32_t)k;
}

/* Projected sample positions for the octree, gathered per slice of the
 * seeds and concatenated in slice order: in seed order, whatever the
 * thread count. */
typedef struct point_job {
    bpass *p;
    uint64_t count;
    uint32_t slices;
    float **pts;             /* per slice: x, y, z, value */
    uint64_t *n, *cap;
    uint32_t *own;           /* the slices this process projects (all without a process group) */
    atomic_bool oom;         /* a slice could not grow its list (set by any worker) */
} point_job;

static void point_item(void *user, uint32_t k_own, int worker)
{
    point_job *j = (point_job *)user;
    uint32_t item = j->own[k_own];
    uint64_t lo, hi;
    pass_slice_range(j->count, j->slices, item, &lo, &hi);
    for (uint64_t k = lo; k < hi; ++k) {
        float u[4];
        /* only points where the integrand is non-zero refine the tree: in
         * glossy scenes most projected directions fall outside the lobe,
         * and leaves spent around them would starve the support */
        if (!projective_point(j->p, k, worker, u)) continue;
        u[3] = indirect_target(j->p, u, k ^ 0x70726f6au, worker);
        if (!(u[3] > 0.0f) || !isfinite(u[3])) continue;
        if (j->n[item] == j->cap[item]) {
            uint64_t cap = j->cap[item] ? 2 * j->cap[item] : 4096;
            float *q = mem_realloc(j->pts[item], sizeof(float) * 4u * (size_t)cap);
            if (!q) {
                atomic_store(&j->oom, true);
                return;
            }
            j->pts[item] = q;
            j->cap[item] = cap;
        }
        memcpy(j->pts[item] + 4 * (size_t)j->n[item], u, sizeof u);
        j->n[item]++;
    }
}

/* All slices' points (x, y, z, value) into all4 (total of them) in slice
 * order, whichever rank projected them: every rank sends its slices'
 * points, in slice order, and the ranks' parts are put back in slice
 * order (j->n holds every slice's count on every rank). */
static pn_status gather_points(struct pn_context *ctx, const point_job *j, float *all4, uint64_t total)
{
    uint32_t size = comm_size(ctx);
    if (size == 1) {
        uint64_t at = 0;
        for (uint32_t i = 0; i < j->slices; ++i) {
            if (j->n[i]) memcpy(all4 + 4 * (size_t)at, j->pts[i], sizeof(float) * 4u * (size_t)j->n[i]);
            at += j->n[i];
        }
        return PN_OK;
    }
    const size_t point = sizeof(float) * 4u;
    size_t *counts = mem_calloc(size, sizeof(size_t));
    uint64_t *start = mem_calloc(j->slices, sizeof(uint64_t)); /* of each slice in all4, in points */
    float *recv = mem_malloc(point * (size_t)(total ? total : 1u));
    uint64_t mine = 0;
    pn_status st = counts && start && recv ? PN_OK : pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for projection");
    for (uint32_t i = 0; st == PN_OK && i < j->slices; ++i) {
        start[i] = i ? start[i - 1] + j->n[i - 1] : 0;
        counts[i % size] += (size_t)j->n[i] * point;
        if (comm_owns(ctx, i)) mine += j->n[i];
    }
    float *send = st == PN_OK ? mem_malloc(point * (size_t)(mine ? mine : 1u)) : NULL;
    if (st == PN_OK && !send) st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for projection");
    if (st == PN_OK) {
        uint64_t at = 0;
        for (uint32_t i = comm_rank(ctx); i < j->slices; i += size) {
            if (j->n[i]) memcpy(send + 4 * (size_t)at, j->pts[i], point * (size_t)j->n[i]);
            at += j->n[i];
        }
        st = comm_allgatherv(ctx, send, point * (size_t)mine, recv, counts);
    }
    /* rank r's part holds slices r, r + size, ... in that order */
    const float *from = recv;
    for (uint32_t r = 0; st == PN_OK && r < size; ++r)
        for (uint32_t i = r; i < j->slices; i += size) {
            if (j->n[i]) memcpy(all4 + 4 * (size_t)start[i], from, point * (size_t)j->n[i]);
            from += 4 * (size_t)j->n[i];
        }
    mem_free(send);
    mem_free(recv);
    mem_free(start);
    mem_free(counts);
    return st;
}

/* The stored projected samples (x, y, z, value) as seeds of a grid. */
static bool stored_seed(void *user, uint64_t k, int worker, float u[3], float *value)
{
    (void)worker;
    const float *q = (const float *)user + 4 * (size_t)k;
    memcpy(u, q, sizeof(float) * 3u);
    *value = q[3];
    return true;
}

/* The octree's shape: the paper's 100 root slabs along u.x, split to <= 1
 * projected sample after at least min_depth levels (3), at most 9; leaf
 * masses from octree_leaf_spp uniform samples, floored by the projected
 * samples' values in the leaves that hold some (guide_octree_build). The
 * leaf budget scales with the indirect budget: one leaf per 32 samples, at
 * least twice the minimum tree; beyond it the tree is refined
 * breadth-first, busiest nodes first. Below about 800 k indirect samples
 * the minimum depth drops a level per factor 8 (at most one minimum-tree
 * leaf per 16 samples), or the 51200 leaves of the 3-level tree would cost
 * a small render many times its own samples. */
static void octree_budget(const bpass *p, int *min_depth, uint32_t *max_leaves)
{
    int md = 3;
    while (md > 0 && 100.0 * (double)(1u << (3 * md)) > (double)p->ni / 16.0) --md;
    double min_leaves = 100.0 * (double)(1u << (3 * md));
    *min_depth = md;
    *max_leaves = (uint32_t)fmin(4.0e6, fmax(2.0 * min_leaves, (double)p->ni / 32.0));
}

/* The octree (and with `grid` the projective grid) from the gathered
 * samples all4 (x, y, z, value; total of them). The tree is refined around
 * the samples above octree_point_threshold times their mean value (where
 * the integrand is large); the grid takes them all. */
static pn_status octree_from_points(struct pn_context *ctx, bpass *p, const float *all4, uint64_t total,
                                    guide_octree *oct, guide_grid *grid)
{
    float *all = mem_malloc(sizeof(float) * 3u * (size_t)(total ? total : 1u));
    if (!all) return pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for projection");
    double vsum = 0.0;
    for (uint64_t q = 0; q < total; ++q) vsum += (double)all4[4 * q + 3];
    double thresh = total ? (double)p->s->integrator.octree_point_threshold * vsum / (double)total : 0.0;
    uint64_t kept = 0;
    for (uint64_t q = 0; q < total; ++q)
        if ((double)all4[4 * q + 3] > thresh) memcpy(all + 3 * (size_t)kept++, all4 + 4 * q, sizeof(float) * 3u);
    int min_depth;
    uint32_t max_leaves;
    octree_budget(p, &min_depth, &max_leaves);
    bool truncated = false;
    pn_status st = guide_octree_build(ctx, oct, all, kept, all4, total, 100, min_depth, 9, max_leaves,
                                      p->s->integrator.octree_leaf_spp, 0.0f, p->job->seed ^ 0x6f6374ull,
                                      indirect_target, p, &truncated);
    if (truncated) ctx->stats.guiding_truncated = 1;
    if (st == PN_OK && grid) {
        uint32_t res[3];
        grid_resolution(p, res);
        st = guide_grid_build_projective(ctx, grid, res[0], res[1], res[2], total, 0.0f, stored_seed, (void *)all4);
        if (st != PN_OK) guide_octree_free(oct);
    }
    mem_free(all);
    return st;
}

/* The octree from `seeds` projected samples; with `grid`, also the
 * projective grid of the same samples. */
static pn_status build_octree(struct pn_context *ctx, bpass *p, uint64_t seeds, guide_octree *oct, guide_grid *grid)
{
    point_job j;
    memset(&j, 0, sizeof j);
    atomic_init(&j.oom, false);
    j.p = p;
    j.count = seeds;
    j.slices = pass_slice_count(seeds);
    j.pts = mem_calloc(j.slices, sizeof(float *));
    j.n = mem_calloc(j.slices, sizeof(uint64_t));
    j.cap = mem_calloc(j.slices, sizeof(uint64_t));
    /* with a process group, each rank projects its slices (i % size == rank) */
    j.own = mem_calloc(j.slices, sizeof(uint32_t));
    uint32_t own_count = 0;
    for (uint32_t i = 0; j.own && i < j.slices; ++i)
        if (comm_owns(ctx, i)) j.own[own_count++] = i;
    pn_status st = (j.pts && j.n && j.cap && j.own) ? parallel_run(ctx, "projection", own_count, point_item, &j)
                                                  : pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for projection");
    if (st == PN_OK && atomic_load(&j.oom))
        st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for projected samples");
    /* every rank learns every slice's count (the others' are 0 here) */
    if (st == PN_OK) st = comm_sum_u64(ctx, j.n, j.slices);
    uint64_t total = 0;
    for (uint32_t i = 0; st == PN_OK && i < j.slices; ++i) total += j.n[i];
    float *all4 = st == PN_OK ? mem_malloc(sizeof(float) * 4u * (size_t)(total ? total : 1u)) : NULL;
    if (st == PN_OK && !all4) st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for projection");
    if (st == PN_OK) st = gather_points(ctx, &j, all4, total);
    if (st == PN_OK) st = octree_from_points(ctx, p, all4, total, oct, grid);
    mem_free(all4);
    mem_free(j.own);
    for (uint32_t i = 0; j.pts && i < j.slices; ++i) mem_free(j.pts[i]);
    mem_free(j.pts);
    mem_free(j.n);
    mem_free(j.cap);
    return st;
}

/* ---- the passes ------------------------------------------------------------ */

/* Splats one sample's value at (fx, fy): forward mode adds value * v_n to
 * the slot's image, v_n = n_b . (xdot_b - ka xdot_a), reverse mode scatters
 * the adjoint's share along n_b to the parameters that move x_b and (ka
 * times, opposite) x_a: ka is 0 for the primary term (a static camera), 1
 * for the indirect term, the segment's lever for delta shadows. */
static void splat_sample(bpass *p, uint32_t slot, float ka, const bsample *b, const sensor_vertex *sv, vec3 value,
                         float fx, float fy, uint64_t *flush)
{
    const boundary_job *job = p->job;
    footprint fp;
    film_footprint(&p->film.filt, fx, fy, &fp);
    size_t idx[256];
    float w[256];
    int n = footprint_pixels(&fp, p->film.W, p->film.H, idx, w);
    if (job->mode == PASS_FORWARD) {
        vec3 vel = xb_velocity(p, b);
        if (ka != 0.0f) vel = v3_sub(vel, v3_scale(xa_velocity(p, sv), ka));
        float vn = v3_dot(b->nb, vel);
        if (vn == 0.0f) return;
        for (int q = 0; q < n; ++q) {
            float wq = w[q] * p->filt_norm;
            float *px = p->img[slot] + 3 * idx[q];
            px[0] += value.x * vn * wq;
            px[1] += value.y * vn * wq;
            px[2] += value.z * vn * wq;
        }
        return;
    }
    vec3 a = v3s(0.0f);
    for (int q = 0; q < n; ++q) {
        const float *ad = job->adjoint + 3 * idx[q];
        a = v3_add(a, v3_scale(v3(ad[0], ad[1], ad[2]), w[q] * p->filt_norm));
    }
    float cs = v3_dot(a, value);
    if (cs == 0.0f) return;
    bwd_worker *bw = &p->workers[slot];
    xb_adjoint(p, bw, b, v3_scale(b->nb, cs));
    if (ka != 0.0f) xa_adjoint(p, bw, sv, v3_scale(b->nb, -cs * ka));
    if (++*flush % 256 == 0) bwd_worker_flush(bw, job->ix->tab);
}

/* Slice `slice` of the samples of the three terms (primary samples 0 ..
 * np-1, then indirect samples, then delta-shadow samples; each keyed by its
 * own index) into `slot`. */
static void boundary_slice(void *user, uint32_t slice, uint32_t slot, int worker)
{
    bpass *p = (bpass *)user;
    const boundary_job *job = p->job;
    path_counters c = {0};
    uint64_t nonfinite = 0, flush = 0, guided[2] = {0, 0}, lo, hi;
    pass_slice_range(p->np + p->ni + p->nd, p->slices, slice, &lo, &hi);
    for (uint64_t q = lo; q < hi; ++q) {
        int term = q < p->np ? 0 : q < p->np + p->ni ? 1 : 2;
        uint64_t k = term == 0 ? q : term == 1 ? q - p->np : q - p->np - p->ni;
        rng r = rng_make(job->seed, k, 0, term == 0 ? 2u : term == 1 ? 3u : 8u);
        bsample b;
        sensor_vertex sv;
        vec3 value;
        float fx, fy, ka = (float)term;
        bool ok = term == 0 ? primary_sample(p, &r, &c, &b, &value, &fx, &fy)
                  : term == 1 ? indirect_sample(p, &r, &c, &b, &sv, &value, &fx, &fy, guided)
                              : delta_sample(p, &r, &c, &b, &sv, &value, &fx, &fy, &ka);
        if (!ok) continue;
        if (!v3_is_finite(value)) {
            ++nonfinite;
            continue;
        }
        value = v3_scale(value, 1.0f / (float)(term == 0 ? p->np : term == 1 ? p->ni : p->nd));
        splat_sample(p, slot, ka, &b, &sv, value, fx, fy, &flush);
    }
    if (job->mode == PASS_REVERSE) bwd_worker_flush(&p->workers[slot], job->ix->tab);
    p->counters[worker].rays += c.rays;
    p->nonfinite[worker] += nonfinite;
    p->guided[worker][0] += guided[0];
    p->guided[worker][1] += guided[1];
}

/* Adds the slot's buffers to the totals (in slice order) and clears them. */
static bool boundary_merge(void *user, uint32_t slice, uint32_t slot)
{
    (void)slice;
    bpass *p = (bpass *)user;
    if (p->job->mode == PASS_REVERSE) {
        grad_total_add(p->job->total, p->s, &p->workers[slot]);
        return true;
    }
    float *img = p->img[slot];
    for (size_t e = 0; e < (size_t)p->film.W * p->film.H * 3u; ++e) {
        p->img_total[e] += (double)img[e];
        img[e] = 0.0f;
    }
    return true;
}

/* The pass's film geometry and sample counts. */
static void bpass_init(bpass *p, const boundary_job *job, int threads)
{
    const scene *s = job->v->s;
    const sensor *sn = &s->sensor;
    memset(p, 0, sizeof *p);
    p->job = job;
    p->s = s;
    pass_film_init(&p->film, sn);
    float fi = filter_integral(&p->film.filt);
    p->filt_norm = fi > 0.0f ? 1.0f / (fi * fi) : 0.0f;
    p->walk = s->integrator.kind != INTEGRATOR_DIRECT_PROJECTIVE && s->integrator.kind != INTEGRATOR_DIRECT;
    p->threads = (uint32_t)(threads > 0 ? threads : 1);
    uint64_t npix = (uint64_t)p->film.W * p->film.H;
    p->np = job->bs->count ? (uint64_t)job->sppp * npix : 0;
    p->ni = job->bs->count && (s->integrator.max_depth < 0 || s->integrator.max_depth >= 2) ? (uint64_t)job->sppi * npix
                                                                                            : 0;
}

/* Per-worker counters and per-slot images (forward) or gradient buffers
 * (reverse) for p->slots slots. */
static pn_status bpass_alloc(struct pn_context *ctx, bpass *p)
{
    const boundary_job *job = p->job;
    size_t npix = (size_t)p->film.W * p->film.H;
    p->nonfinite = mem_calloc(p->threads, sizeof(uint64_t));
    p->counters = mem_calloc(p->threads, sizeof(path_counters));
    p->guided = mem_calloc(p->threads, sizeof *p->guided);
    bool ok = p->nonfinite && p->counters && p->guided;
    if (ok && job->mode == PASS_FORWARD) {
        p->img_total = mem_calloc(npix * 3u, sizeof(double));
        p->img = mem_calloc(p->slots, sizeof(float *));
        ok = p->img_total && p->img;
        for (uint32_t i = 0; ok && i < p->slots; ++i) ok = (p->img[i] = mem_calloc(npix * 3u, sizeof(float))) != NULL;
    } else if (ok) {
        p->workers = mem_calloc(p->slots, sizeof(bwd_worker));
        ok = p->workers != NULL;
        for (uint32_t i = 0; ok && i < p->slots; ++i)
            if (bwd_worker_init(&p->workers[i], p->s, job->ix->tab, &ctx->err) != PN_OK) return PN_ERROR_OUT_OF_MEMORY;
    }
    return ok ? PN_OK : pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the boundary terms");
}

static void bpass_free(bpass *p)
{
    if (p->img)
        for (uint32_t i = 0; i < p->slots; ++i) mem_free(p->img[i]);
    mem_free(p->img);
    mem_free(p->img_total);
    if (p->workers)
        for (uint32_t i = 0; i < p->slots; ++i) bwd_worker_free(&p->workers[i]);
    mem_free(p->workers);
    mem_free(p->nonfinite);
    mem_free(p->counters);
    mem_free(p->guided);
    mem_free(p->sil);
    if (p->sil_count) distrib1d_free(&p->sil_distrib);
    delta_shadow_free(&p->ds);
}

/* Guiding structures of the indirect term. */
typedef struct bguides {
    guide_grid grid;
    guide_octree oct;
    guide_mixture mix;       /* into grid and oct; both NULL when nothing is built */
} bguides;

static void bguides_free(bguides *g)
{
    if (g->mix.grid) guide_grid_free(&g->grid);
    if (g->mix.oct) guide_octree_free(&g->oct);
    memset(g, 0, sizeof *g);
}

/* ---- guides kept between renders (guiding_reuse) ---------------------------- */

/* One slab of the boundary sample space along u.x as a kept guide saw it:
 * its shape and the pieces of the shape's own coordinate (their extents and
 * keys, shape_bspace_pieces). */
typedef struct layout_slab {
    int32_t shape;
    uint32_t pieces;
    float *cdf;              /* pieces + 1 extents, or NULL for one piece over [0, 1) */
    uint32_t *key;           /* pieces keys */
} layout_slab;

struct boundary_guides {
    bool built;
    bool stale;              /* rebuild at the next render */
    bguides g;
    uint32_t uses;           /* renders served, the building one included */
    uint32_t width, height;  /* of the film it was built for */
    uint64_t ni;             /* and of the indirect budget */
    double hit_rate;         /* share of the building render's guided draws with a non-zero value */
    uint32_t slab_count;
    float *cdf;              /* slab_count + 1: the slabs along u.x */
    layout_slab *slabs;
};

boundary_guides *boundary_guides_create(void) { return mem_calloc(1, sizeof(boundary_guides)); }

void boundary_guides_reset(boundary_guides *g)
{
    if (!g) return;
    bguides_free(&g->g);
    for (uint32_t i = 0; i < g->slab_count; ++i) {
        mem_free(g->slabs[i].cdf);
        mem_free(g->slabs[i].key);
    }
    mem_free(g->slabs);
    mem_free(g->cdf);
    memset(g, 0, sizeof *g);
}

void boundary_guides_free(boundary_guides *g)
{
    boundary_guides_reset(g);
    mem_free(g);
}

/* Records the layout of bs (over s) into kg; false when out of memory. */
static bool layout_record(boundary_guides *kg, const boundary_space *bs, const scene *s)
{
    kg->cdf = mem_malloc(sizeof(float) * (bs->count + 1u));
    kg->slabs = mem_calloc(bs->count ? bs->count : 1u, sizeof(layout_slab));
    if (!kg->cdf || !kg->slabs) return false;
    /* only now: boundary_guides_reset frees slab_count slabs */
    kg->slab_count = bs->count;
    memcpy(kg->cdf, bs->cdf, sizeof(float) * (bs->count + 1u));
    for (uint32_t k = 0; k < bs->count; ++k) {
        const bshape *b = &bs->shapes[k];
        layout_slab *ls = &kg->slabs[k];
        uint32_t bound;
        const float *cdf = shape_bspace_pieces(&s->shapes[b->shape], b, &ls->pieces, &bound);
        ls->shape = b->shape;
        ls->key = mem_malloc(sizeof(uint32_t) * (ls->pieces ? ls->pieces : 1u));
        if (!ls->key) return false;
        for (uint32_t i = 0; i < ls->pieces; ++i) ls->key[i] = shape_bspace_piece_key(b, i);
        if (cdf) {
            if (!(ls->cdf = mem_malloc(sizeof(float) * (ls->pieces + 1u)))) return false;
            memcpy(ls->cdf, cdf, sizeof(float) * (ls->pieces + 1u));
        }
    }
    return true;
}

/* A kept guide's layout against the current render's: for each slab (and
 * piece) of either, its counterpart in the other, or UINT32_MAX. */
typedef struct guide_warp {
    const boundary_guides *kg;
    const boundary_space *bs;
    const scene *s;
    uint32_t *slab_now;      /* per kept slab */
    uint32_t *slab_then;     /* per current slab */
    uint32_t **piece_now;    /* per kept slab: per piece */
    uint32_t **piece_then;   /* per current slab: per piece */
} guide_warp;

static void warp_free(guide_warp *w)
{
    for (uint32_t k = 0; w->piece_now && k < w->kg->slab_count; ++k) mem_free(w->piece_now[k]);
    for (uint32_t k = 0; w->piece_then && k < w->bs->count; ++k) mem_free(w->piece_then[k]);
    mem_free(w->piece_now);
    mem_free(w->piece_then);
    mem_free(w->slab_now);
    mem_free(w->slab_then);
}

/* Matches the kept layout with bs: slabs by shape, pieces by key. */
static bool warp_build(guide_warp *w, const boundary_guides *kg, const boundary_space *bs, const scene *s)
{
    memset(w, 0, sizeof *w);
    w->kg = kg;
    w->bs = bs;
    w->s = s;
    uint32_t nk = kg->slab_count ? kg->slab_count : 1u, nb = bs->count ? bs->count : 1u;
    w->slab_now = mem_malloc(sizeof(uint32_t) * nk);
    w->slab_then = mem_malloc(sizeof(uint32_t) * nb);
    w->piece_now = mem_calloc(nk, sizeof(uint32_t *));
    w->piece_then = mem_calloc(nb, sizeof(uint32_t *));
    if (!w->slab_now || !w->slab_then || !w->piece_now || !w->piece_then) return false;
    for (uint32_t k = 0; k < kg->slab_count; ++k) w->slab_now[k] = UINT32_MAX;
    for (uint32_t j = 0; j < bs->count; ++j) {
        w->slab_then[j] = UINT32_MAX;
        for (uint32_t k = 0; k < kg->slab_count; ++k)
            if (kg->slabs[k].shape == bs->shapes[j].shape) {
                w->slab_then[j] = k;
                w->slab_now[k] = j;
                break;
            }
    }
    for (uint32_t j = 0; j < bs->count; ++j) {
        uint32_t k = w->slab_then[j];
        if (k == UINT32_MAX) continue;
        const bshape *b = &bs->shapes[j];
        const layout_slab *ls = &kg->slabs[k];
        uint32_t n, bound;
        shape_bspace_pieces(&s->shapes[b->shape], b, &n, &bound);
        uint32_t *at = mem_malloc(sizeof(uint32_t) * bound);
        w->piece_then[j] = mem_malloc(sizeof(uint32_t) * (n ? n : 1u));
        w->piece_now[k] = mem_malloc(sizeof(uint32_t) * (ls->pieces ? ls->pieces : 1u));
        if (!at || !w->piece_then[j] || !w->piece_now[k]) {
            mem_free(at);
            return false;
        }
        for (uint32_t i = 0; i < bound; ++i) at[i] = UINT32_MAX;
        for (uint32_t i = 0; i < n; ++i) {
            uint32_t key = shape_bspace_piece_key(b, i);
            if (key < bound) at[key] = i;
            w->piece_then[j][i] = UINT32_MAX;
        }
        for (uint32_t i = 0; i < ls->pieces; ++i) {
            uint32_t now = ls->key[i] < bound ? at[ls->key[i]] : UINT32_MAX;
            w->piece_now[k][i] = now;
            if (now != UINT32_MAX) w->piece_then[j][now] = i;
        }
        mem_free(at);
    }
    return true;
}

/* Largest i < n with cdf[i] <= x (cdf holds n + 1 extents). */
static uint32_t extent_find(const float *cdf, uint32_t n, float x)
{
    uint32_t lo = 0, hi = n;
    while (lo + 1 < hi) {
        uint32_t mid = (lo + hi) / 2;
        if (cdf[mid] <= x) lo = mid; else hi = mid;
    }
    return lo;
}

/* The extent [lo, hi) of piece i over cdf (NULL: the one piece [0, 1)). */
static void piece_extent(const float *cdf, uint32_t i, float *lo, float *hi)
{
    *lo = cdf ? cdf[i] : 0.0f;
    *hi = cdf ? cdf[i + 1] : 1.0f;
}

/* Maps u.x from one layout to the other (kept -> current when `now`, else
 * current -> kept), keeping the slab's shape, the piece and the place in
 * it; u.y and u.z are the same in both. Returns |d x_from / d x_to| (the
 * factor from a density over the source layout to one over the target),
 * or 0 when the piece has no counterpart. */
static float warp_map(const guide_warp *w, bool now, const float in[3], float out[3])
{
    const boundary_guides *kg = w->kg;
    const boundary_space *bs = w->bs;
    uint32_t ns = now ? kg->slab_count : bs->count;
    if (ns == 0) return 0.0f;
    const float *scdf = now ? kg->cdf : bs->cdf;
    uint32_t k = extent_find(scdf, ns, in[0]);
    uint32_t j = now ? w->slab_now[k] : w->slab_then[k];
    if (j == UINT32_MAX) return 0.0f;
    const float *dcdf = now ? bs->cdf : kg->cdf;
    float s0 = scdf[k], s1 = scdf[k + 1], d0 = dcdf[j], d1 = dcdf[j + 1];
    if (!(s1 > s0) || !(d1 > d0)) return 0.0f;
    /* the pieces of the source and target slabs */
    uint32_t nsrc, ndst, bound;
    const float *pc_src, *pc_dst;
    const uint32_t *piece_map;
    if (now) {
        nsrc = kg->slabs[k].pieces;
        pc_src = kg->slabs[k].cdf;
        const bshape *b = &bs->shapes[j];
        pc_dst = shape_bspace_pieces(&w->s->shapes[b->shape], b, &ndst, &bound);
        piece_map = w->piece_now[k];
    } else {
        const bshape *b = &bs->shapes[k];
        pc_src = shape_bspace_pieces(&w->s->shapes[b->shape], b, &nsrc, &bound);
        ndst = kg->slabs[j].pieces;
        pc_dst = kg->slabs[j].cdf;
        piece_map = w->piece_then[k];
    }
    if (nsrc == 0 || ndst == 0 || !piece_map) return 0.0f;
    float l = (in[0] - s0) / (s1 - s0);
    uint32_t i = pc_src ? extent_find(pc_src, nsrc, l) : 0;
    uint32_t i2 = piece_map[i];
    if (i2 == UINT32_MAX || i2 >= ndst) return 0.0f;
    float a0, a1, b0, b1;
    piece_extent(pc_src, i, &a0, &a1);
    piece_extent(pc_dst, i2, &b0, &b1);
    if (!(a1 > a0) || !(b1 > b0)) return 0.0f;
    float t = bspace_clamp_u((l - a0) / (a1 - a0));
    float l2 = bspace_unscale(b0, b1, t);
    out[0] = bspace_clamp_u(bspace_unscale(d0, d1, l2));
    out[1] = in[1];
    out[2] = in[2];
    return ((s1 - s0) * (a1 - a0)) / ((d1 - d0) * (b1 - b0));
}

/* A kept guide's sample ug onto this render's layout: u, and the factor
 * from the guide's density to the density at u (0: dropped). */
static float warp_from_guide(const bpass *p, const float ug[3], float u[3]) { return warp_map(p->warp, true, ug, u); }

/* This render's u in the kept guide's layout: ug, and |du/dug| (the guide's
 * density at ug over it is the density at u; 0: no counterpart). */
static float warp_to_guide(const bpass *p, const float u[3], float ug[3]) { return warp_map(p->warp, false, u, ug); }

/* ---- building the guides ------------------------------------------------------ */

/* Builds the indirect term's guide (integrator.guiding) into g, for
 * `renders` renders: the default budget of projected seeds (a quarter of
 * the indirect samples, and 4096) is spent once per render it will serve (up
 * to 512 seeds per pixel), so that a kept guide costs each render what a
 * fresh one would and is the better for it. */
static pn_status build_guides(struct pn_context *ctx, bpass *p, bguides *g, uint32_t renders)
{
    const boundary_job *job = p->job;
    const integrator *it = &p->s->integrator;
    bool grid = it->guiding == GUIDING_GRID;
    if (it->guiding == GUIDING_OCTREE && !it->guiding_proj)
        return pn_error(&ctx->err, PN_ERROR_UNSUPPORTED,
                        "the octree is built from projected samples: guiding_proj must be true "
                        "(the uniform grid is guiding=grid with guiding_proj=false)");
    uint64_t npix = (uint64_t)p->film.W * p->film.H;
    uint64_t base = p->ni / 4 + 4096, cap = base > 512 * npix ? base : 512 * npix;
    uint64_t seeds = it->proj_seed_spp > 0 ? (uint64_t)it->proj_seed_spp * npix
                                           : (base * renders < cap ? base * renders : cap);
    pn_status st = PN_OK;
    if (it->guiding_proj) {
        /* the scene's commit built the projector that guiding from projected samples needs */
        if (!job->proj)
            st = pn_error(&ctx->err, PN_ERROR_INTERNAL, "the scene's commit built no projector for its guiding");
        p->proj = job->proj;
    }
    if (st == PN_OK && !grid) {
        float share = it->octree_grid_share;
        st = build_octree(ctx, p, seeds, &g->oct, share > 0.0f ? &g->grid : NULL);
        if (st == PN_OK) {
            g->mix.oct = &g->oct;
            if (share > 0.0f) g->mix.grid = &g->grid;
            g->mix.grid_share = share;
        }
    } else if (st == PN_OK) {
        uint32_t res[3];
        grid_resolution(p, res);
        if (it->guiding_proj)
            st = guide_grid_build_projective(ctx, &g->grid, res[0], res[1], res[2], seeds, 0.0f, projective_seed, p);
        else
            st = guide_grid_build(ctx, &g->grid, res[0], res[1], res[2], it->grid_spc, 0.0f,
                                  job->seed ^ 0x6772696475ull, indirect_target, p);
        if (st == PN_OK) g->mix.grid = &g->grid;
    }
    return st;
}

/* The indirect term's guide for this render: built into *own, or into the
 * job's keeper, or a guide kept there mapped through *warp. */
static pn_status prepare_guides(struct pn_context *ctx, bpass *p, bguides *own, guide_warp *warp)
{
    const integrator *it = &p->s->integrator;
    if (p->ni == 0 || (it->guiding != GUIDING_GRID && it->guiding != GUIDING_OCTREE)) return PN_OK;
    double t0 = clock_seconds();
    boundary_guides *kg = it->guiding_reuse > 0 ? p->job->keep : NULL;
    pn_status st = PN_OK;
    if (kg && kg->built && !kg->stale && kg->uses <= it->guiding_reuse && kg->width == p->film.W &&
        kg->height == p->film.H && kg->ni == p->ni) {
        if (!warp_build(warp, kg, p->job->bs, p->s)) {
            warp_free(warp);
            memset(warp, 0, sizeof *warp);
            st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the kept guide");
        } else {
            kg->uses++;
            p->guide = kg->g.mix;
            p->warp = warp;
            ctx->stats.guiding_reused = 1;
        }
    } else if (kg) {
        boundary_guides_reset(kg);
        st = build_guides(ctx, p, &kg->g, 1u + it->guiding_reuse);
        if (st == PN_OK && !layout_record(kg, p->job->bs, p->s))
            st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the kept guide");
        if (st == PN_OK) {
            kg->built = true;
            kg->uses = 1;
            kg->width = p->film.W;
            kg->height = p->film.H;
            kg->ni = p->ni;
            p->guide = kg->g.mix;
        } else {
            boundary_guides_reset(kg);
        }
    } else {
        st = build_guides(ctx, p, own, 1);
        if (st == PN_OK) p->guide = own->mix;
        else bguides_free(own);
    }
    ctx->stats.guiding_seconds += clock_seconds() - t0;
    return st;
}

/* After the render: the kept guide's hit rate, recorded by the render that
 * built it and compared by those that reuse it. */
static void judge_kept_guide(const bpass *p, const uint64_t guided[2])
{
    boundary_guides *kg = p->s->integrator.guiding_reuse > 0 ? p->job->keep : NULL;
    if (!kg || !kg->built || (!p->guide.grid && !p->guide.oct)) return;
    uint64_t n = guided[0], hits = guided[1];
    double rate = n ? (double)hits / (double)n : 0.0;
    if (!p->warp) kg->hit_rate = rate;
    else if (rate < 0.5 * kg->hit_rate) kg->stale = true;
}

/* The discontinuities the boundary terms cannot account for. */
static unsigned boundary_gaps(const bpass *p)
{
    const scene *s = p->s;
    unsigned gaps = 0;
    for (uint32_t i = 0; i < s->shape_count; ++i) {
        gaps |= shape_boundary_gaps(&s->shapes[i]) & ~PN_GAP_POINT_SHADOWS;
        int32_t bi = s->shapes[i].bsdf;
        if (bi >= 0 && (uint32_t)bi < s->bsdf_count && bsdf_tree_has(s, &s->bsdfs[bi], BSDF_MASK)) gaps |= PN_GAP_MASKS;
    }
    /* the delta lights' discontinuities that the delta-shadow term leaves out */
    if (p->ni > 0) gaps |= delta_shadow_gaps(s);
    return gaps;
}

/* Fails when a term with samples would miss silhouettes that no boundary
 * sample space covers yet (PN_GAP_CURVE_*, PN_GAP_SDF_BOUNDARY): a
 * derivative without them would look plausible and be wrong. */
static pn_status check_uncovered(const bpass *p, errbuf *err)
{
    const scene *s = p->s;
    bool indirect = s->integrator.max_depth < 0 || s->integrator.max_depth >= 2;
    for (uint32_t i = 0; i < s->shape_count; ++i) {
        if (p->film.cam.kind != SENSOR_PERSPECTIVE && p->job->sppp > 0 && !shape_has_sensor_silhouettes(&s->shapes[i]))
            return pn_error(err, PN_ERROR_UNSUPPORTED,
                            "shape %u ('%s') is a %s, whose silhouettes seen by the %s sensor have no primary "
                            "boundary term yet: the derivative would miss them (set sppp=0, or use a perspective "
                            "sensor)",
                            i, s->shapes[i].id ? s->shapes[i].id : "", shape_kind_names[s->shapes[i].kind],
                            sensor_kind_names[s->sensor.kind]);
        uint32_t g = shape_boundary_gaps(&s->shapes[i]);
        if ((g & PN_GAP_SDF_BOUNDARY) && p->job->sppi > 0 && indirect)
            return pn_error(err, PN_ERROR_UNSUPPORTED,
                            "shape %u ('%s') is an sdfgrid, whose indirect boundary term is not built yet: the "
                            "derivative would miss its silhouettes seen after a bounce and its shadows (set sppi=0 "
                            "to render the continuous and primary terms)",
                            i, s->shapes[i].id ? s->shapes[i].id : "");
        bool primary = (g & PN_GAP_CURVE_PRIMARY) && p->job->sppp > 0;
        bool bounced = (g & PN_GAP_CURVE_INDIRECT) && p->job->sppi > 0 && indirect;
        if (primary || bounced)
            return pn_error(err, PN_ERROR_UNSUPPORTED,
                            "shape %u ('%s') is a curve, whose silhouettes have no %s boundary term yet: the "
                            "derivative would miss them (set sppp=0%s to render the continuous term alone)",
                            i, s->shapes[i].id ? s->shapes[i].id : "", primary ? "primary" : "indirect",
                            indirect ? " and sppi=0" : "");
    }
    return PN_OK;
}

pn_status render_boundary(struct pn_context *ctx, const boundary_job *job)
{
    bpass p;
    bpass_init(&p, job, ctx->threads);
    pn_status cst = check_uncovered(&p, &ctx->err);
    if (cst != PN_OK) return cst;
    if (p.np == 0 && p.ni == 0) return PN_OK;
    ctx->stats.boundary_gaps |= boundary_gaps(&p);
    /* the delta lights' shadow edges take the indirect budget as well */
    pn_status st = p.ni > 0 ? delta_shadow_init(&p.ds, p.s, job->bs, &ctx->err) : PN_OK;
    if (st != PN_OK) return st;
    p.nd = p.ds.count > 0 ? p.ni : 0;
    p.slices = pass_slice_count(p.np + p.ni + p.nd);
    p.slots = pass_slot_count(ctx, p.slices);
    st = build_silhouettes(&p, &ctx->err);
    if (st == PN_OK) st = bpass_alloc(ctx, &p);
    bguides own;
    guide_warp warp;
    memset(&own, 0, sizeof own);
    memset(&warp, 0, sizeof warp);
    if (st == PN_OK) st = prepare_guides(ctx, &p, &own, &warp);
    if (st == PN_OK)
        st = pass_run_slices(ctx, "boundary", p.slices, boundary_slice, boundary_merge, &p);
    /* with a process group: the ranks' image totals (added in rank order)
     * and guided-sample counts, so that every rank judges a kept guide alike */
    size_t nimg = (size_t)p.film.W * p.film.H * 3u;
    uint64_t guided[2] = {0, 0};
    for (uint32_t i = 0; st == PN_OK && i < p.threads; ++i) {
        guided[0] += p.guided[i][0];
        guided[1] += p.guided[i][1];
    }
    if (st == PN_OK && job->mode == PASS_FORWARD) st = comm_sum_doubles(ctx, p.img_total, nimg);
    if (st == PN_OK) st = comm_sum_u64(ctx, guided, 2);
    if (st == PN_OK) {
        if (job->mode == PASS_FORWARD)
            for (size_t e = 0; e < nimg; ++e) job->d_rgb[e] += (float)p.img_total[e];
        for (uint32_t i = 0; i < p.threads; ++i) {
            ctx->stats.nonfinite += p.nonfinite[i];
            ctx->stats.rays += p.counters[i].rays;
        }
        /* this rank's samples (the group's total is summed by the caller) */
        for (uint32_t i = comm_rank(ctx); i < p.slices; i += comm_size(ctx)) {
            uint64_t lo, hi;
            pass_slice_range(p.np + p.ni + p.nd, p.slices, i, &lo, &hi);
            ctx->stats.samples += hi - lo;
        }
        judge_kept_guide(&p, guided);
    }
    if (p.warp) warp_free(&warp);
    bguides_free(&own);
    bpass_free(&p);
    return st;
}
