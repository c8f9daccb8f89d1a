/* pn_render: argument checks, then the primal pass. */
#include "render/render.h"
#include "scene/pn_scene.h"

pn_status pn_render(pn_context *ctx, const pn_scene *sc, const pn_render_options *options, float *rgb)
{
    if (!ctx) return PN_ERROR_INVALID_ARGUMENT;
    if (!sc || !rgb) return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_render: scene and image must not be NULL");
    if (!sc->accel) return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_render: the scene is not committed");
    uint32_t spp = sc->s.sensor.spp;
    uint64_t seed = sc->s.sensor.seed;
    if (options) {
        if (options->spp) spp = options->spp;
        if (options->has_seed) seed = options->seed;
    }
    if (spp == 0 || spp > (1u << 24))
        return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "samples per pixel must be in [1, %u], got %u", 1u << 24, spp);
    render_view v;
    v.s = &sc->s;
    v.a = sc->accel;
    return render_primal(ctx, &v, spp, seed, rgb);
}
