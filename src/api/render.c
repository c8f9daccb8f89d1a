/* pn_render, pn_render_forward, pn_render_backward: argument checks, then
 * the passes over the committed scene. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <string.h>

#include "api/pn_scene.h"
#include "core/clock.h"
#include "core/comm.h"
#include "render/boundary.h"
#include "render/derivative.h"
#include "render/emitter_outline.h"
#include "render/gradient.h"
#include "render/render.h"

/* What the processes of a group must agree on for a render (pn_comm):
 * the scene's shape, the options and the tangent or adjoint. */
typedef struct call_summary {
    uint32_t mode, width, height, sensor, shapes, params, param;
    uint32_t spp, sppc, sppp, sppi;
    uint64_t seed, triangles, input;
} call_summary;

static pn_status agree(pn_context *ctx, const pn_scene *sc, call_summary *c, const char *what)
{
    if (comm_size(ctx) == 1) return PN_OK;
    pn_scene_info in;
    pn_scene_get_info(sc, &in);
    c->width = in.width;
    c->height = in.height;
    c->sensor = in.sensor;
    c->shapes = in.shape_count;
    c->triangles = in.triangle_count;
    c->params = sc->params.count;
    return comm_agree(ctx, what, c, sizeof *c);
}

/* The group's totals of the figures every rank counted for its share. */
static pn_status group_stats(pn_context *ctx)
{
    uint64_t v[3] = {ctx->stats.samples, ctx->stats.rays, ctx->stats.nonfinite};
    pn_status st = comm_sum_u64(ctx, v, 3);
    ctx->stats.samples = v[0];
    ctx->stats.rays = v[1];
    ctx->stats.nonfinite = v[2];
    return st;
}

pn_status pn_render(pn_context *ctx, const pn_scene *sc, const pn_render_options *options, float *rgb)
{
    if (!ctx) return PN_ERROR_INVALID_ARGUMENT;
    if (!sc || !rgb) return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_render: scene and image must not be NULL");
    if (!sc->cs.accel) return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_render: the scene is not committed");
    uint32_t spp = sc->s.sensor.spp;
    uint64_t seed = sc->s.sensor.seed;
    if (options) {
        if (options->spp) spp = options->spp;
        if (options->has_seed) seed = options->seed;
    }
    if (spp == 0 || spp > (1u << 24))
        return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "samples per pixel must be in [1, %u], got %u", 1u << 24, spp);
    call_summary c;
    memset(&c, 0, sizeof c);
    c.mode = PASS_PRIMAL;
    c.spp = spp;
    c.seed = seed;
    pn_status st = agree(ctx, sc, &c, "pn_render");
    if (st != PN_OK) return st;
    render_view v;
    v.s = &sc->s;
    v.a = sc->cs.accel;
    st = render_primal(ctx, &v, spp, seed, rgb);
    if (st == PN_OK) st = group_stats(ctx);
    return st;
}

/* A budget: the option if given, else the scene's if it set one (>= 0),
 * else the default spp (option, then the sampler's). */
static uint32_t budget(uint32_t option, int64_t scene_value, const pn_derivative_options *o, const pn_scene *sc)
{
    if (option == PN_SPP_OFF) return 0;
    if (option) return option;
    if (scene_value >= 0) return (uint32_t)scene_value;
    if (o && o->spp) return o->spp;
    return sc->s.sensor.spp;
}

/* The budgets and seed of a derivative render, checked. */
typedef struct budgets {
    uint32_t sppc, sppp, sppi;
    uint64_t seed;
} budgets;

static pn_status resolve_budgets(pn_context *ctx, const pn_scene *sc, const pn_derivative_options *o, budgets *b)
{
    b->sppc = budget(o ? o->sppc : 0, sc->s.integrator.sppc, o, sc);
    b->sppp = budget(o ? o->sppp : 0, sc->s.integrator.sppp, o, sc);
    b->sppi = budget(o ? o->sppi : 0, sc->s.integrator.sppi, o, sc);
    b->seed = o && o->has_seed ? o->seed : sc->s.sensor.seed;
    if (b->sppc > (1u << 24) || b->sppp > (1u << 24) || b->sppi > (1u << 24))
        return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "sppc, sppp and sppi must be at most %u", 1u << 24);
    return PN_OK;
}

/* The emitter outlines the continuous pass samples (render/emitter_outline.h):
 * where it runs and the integrator's emitter_outlines is set; *on says
 * whether o was built (and must be freed). */
static pn_status outlines_init(pn_context *ctx, const pn_scene *sc, const budgets *b, outline_set *o, bool *on)
{
    *on = false;
    if (b->sppc == 0 || !sc->s.integrator.emitter_outlines) return PN_OK;
    pn_status st = outline_set_init(o, &sc->s, &sc->cs.bs, &ctx->err);
    *on = st == PN_OK;
    return st;
}

/* The boundary terms with `job`'s mode fields set (fwd or adjoint), over
 * the boundary space and projector of the scene's commit. */
static pn_status run_boundary(pn_context *ctx, const pn_scene *sc, const budgets *b, boundary_job *job)
{
    if (b->sppp == 0 && b->sppi == 0) return PN_OK;
    job->bs = &sc->cs.bs;
    job->proj = sc->cs.has_proj ? &sc->cs.proj : NULL;
    job->sppp = b->sppp;
    job->sppi = b->sppi;
    job->seed = b->seed;
    job->keep = sc->guides;
    return render_boundary(ctx, job);
}

pn_status pn_render_forward(pn_context *ctx, const pn_scene *sc, uint32_t index, const float *tangent,
                            const pn_derivative_options *options, float *d_rgb)
{
    if (!ctx) return PN_ERROR_INVALID_ARGUMENT;
    if (!sc || !tangent || !d_rgb)
        return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_render_forward: scene, tangent and image must not be NULL");
    if (!sc->cs.accel) return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_render_forward: the scene is not committed");
    if (index >= sc->params.count)
        return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_render_forward: parameter index %u out of range (%u parameters)",
                        index, sc->params.count);
    const param *p = &sc->params.items[index];
    for (uint32_t i = 0; i < p->size; ++i)
        if (!isfinite(tangent[i]))
            return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_render_forward: tangent of '%s' is not finite at %u", p->key, i);
    budgets b;
    pn_status st = resolve_budgets(ctx, sc, options, &b);
    if (st != PN_OK) return st;
    call_summary c;
    memset(&c, 0, sizeof c);
    c.mode = PASS_FORWARD;
    c.param = index;
    c.sppc = b.sppc;
    c.sppp = b.sppp;
    c.sppi = b.sppi;
    c.seed = b.seed;
    if (comm_size(ctx) > 1) c.input = comm_fingerprint(tangent, sizeof(float) * p->size);
    st = agree(ctx, sc, &c, "pn_render_forward");
    if (st != PN_OK) return st;
    size_t n = (size_t)sc->s.sensor.width * sc->s.sensor.height * 3u;
    double t0 = clock_seconds();
    fwd_spec f;
    st = fwd_spec_init(&f, &sc->s, p, tangent, &ctx->err);
    outline_set ol;
    bool has_ol = false;
    if (st == PN_OK) st = outlines_init(ctx, sc, &b, &ol, &has_ol);
    f.outlines = has_ol ? &ol : NULL;
    render_view v;
    v.s = &sc->s;
    v.a = sc->cs.accel;
    if (st == PN_OK) {
        if (b.sppc > 0) {
            st = render_forward(ctx, &v, &f, b.sppc, b.seed, d_rgb);
        } else {
            for (size_t i = 0; i < n; ++i) d_rgb[i] = 0.0f;
            memset(&ctx->stats, 0, sizeof ctx->stats);
        }
    }
    if (st == PN_OK) {
        boundary_job job;
        memset(&job, 0, sizeof job);
        job.mode = PASS_FORWARD;
        job.v = &v;
        job.fwd = &f;
        job.d_rgb = d_rgb;
        job.outlines = f.outlines;
        st = run_boundary(ctx, sc, &b, &job);
    }
    if (has_ol) outline_set_free(&ol);
    fwd_spec_free(&f);
    if (st == PN_OK) st = group_stats(ctx);
    ctx->stats.seconds = clock_seconds() - t0;
    return st;
}

pn_status pn_render_backward(pn_context *ctx, const pn_scene *sc, const float *adjoint,
                             const pn_derivative_options *options, float **grads)
{
    if (!ctx) return PN_ERROR_INVALID_ARGUMENT;
    if (!sc || !adjoint || !grads)
        return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_render_backward: scene, adjoint and grads must not be NULL");
    if (!sc->cs.accel) return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_render_backward: the scene is not committed");
    size_t npix = (size_t)sc->s.sensor.width * sc->s.sensor.height;
    for (size_t i = 0; i < npix * 3u; ++i)
        if (!isfinite(adjoint[i]))
            return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_render_backward: the adjoint image is not finite at pixel %zu",
                            i / 3u);
    budgets b;
    pn_status st = resolve_budgets(ctx, sc, options, &b);
    if (st != PN_OK) return st;
    call_summary c;
    memset(&c, 0, sizeof c);
    c.mode = PASS_REVERSE;
    c.sppc = b.sppc;
    c.sppp = b.sppp;
    c.sppi = b.sppi;
    c.seed = b.seed;
    if (comm_size(ctx) > 1) {
        /* the adjoint and which gradients are asked for */
        uint64_t h[2] = {comm_fingerprint(adjoint, sizeof(float) * npix * 3u), 0};
        for (uint32_t k = 0; k < sc->params.count; ++k) h[1] = h[1] * 31u + (grads[k] != NULL);
        c.input = comm_fingerprint(h, sizeof h);
    }
    st = agree(ctx, sc, &c, "pn_render_backward");
    if (st != PN_OK) return st;
    double t0 = clock_seconds();
    render_view v;
    v.s = &sc->s;
    v.a = sc->cs.accel;
    param_index ix;
    st = param_index_build(&ix, &sc->s, &sc->params, &ctx->err);
    if (st != PN_OK) return st;
    grad_total total;
    outline_set ol;
    bool has_ol = false;
    st = grad_total_init(&total, &sc->s, &ix, grads, &ctx->err);
    if (st == PN_OK) st = outlines_init(ctx, sc, &b, &ol, &has_ol);
    if (st == PN_OK) {
        if (b.sppc > 0)
            st = render_backward(ctx, &v, &ix, has_ol ? &ol : NULL, b.sppc, b.seed, adjoint, &total);
        else
            memset(&ctx->stats, 0, sizeof ctx->stats);
    }
    if (st == PN_OK && (b.sppp > 0 || b.sppi > 0)) {
        boundary_job job;
        memset(&job, 0, sizeof job);
        job.mode = PASS_REVERSE;
        job.v = &v;
        job.adjoint = adjoint;
        job.ix = &ix;
        job.total = &total;
        job.outlines = has_ol ? &ol : NULL;
        st = run_boundary(ctx, sc, &b, &job);
    }
    if (has_ol) outline_set_free(&ol);
    if (st == PN_OK) st = grad_total_reduce(ctx, &total, &sc->s);
    if (st == PN_OK) st = group_stats(ctx);
    if (st == PN_OK) st = grad_total_write(&total, &sc->s, &ix, grads, &ctx->stats.nonfinite, &ctx->err);
    grad_total_free(&total);
    param_index_free(&ix);
    ctx->stats.seconds = clock_seconds() - t0;
    return st;
}
