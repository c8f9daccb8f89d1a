/* Public context functions and the image entry points of the API. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "accel/accel.h"
#include "core/alloc.h"
#include "core/context.h"
#include "core/image.h"

pn_status pn_context_create(int threads, pn_context **out)
{
    if (!out) return PN_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    pn_context *ctx = mem_calloc(1, sizeof *ctx);
    if (!ctx) return PN_ERROR_OUT_OF_MEMORY;
    pn_context_set_threads(ctx, threads);
    ctx->texture_budget = PN_DEFAULT_TEXTURE_BUDGET;
    if (accel_device_create(&ctx->accel_device, &ctx->err) != PN_OK) {
        mem_free(ctx);
        return PN_ERROR_INTERNAL;
    }
    *out = ctx;
    return PN_OK;
}

void pn_context_set_texture_budget(pn_context *ctx, uint64_t bytes)
{
    if (ctx) ctx->texture_budget = bytes ? bytes : PN_DEFAULT_TEXTURE_BUDGET;
}

uint64_t pn_context_texture_budget(const pn_context *ctx)
{
    return ctx ? ctx->texture_budget : 0;
}

void pn_context_set_strict(pn_context *ctx, int strict)
{
    if (ctx) ctx->strict = strict != 0;
}

int pn_context_strict(const pn_context *ctx) { return ctx && ctx->strict; }

size_t pn_context_warning_count(const pn_context *ctx)
{
    if (!ctx) return 0;
    return ctx->warnings.count + (ctx->warnings.dropped ? 1u : 0u);
}

const char *pn_context_warning(const pn_context *ctx, size_t index)
{
    if (!ctx || index >= pn_context_warning_count(ctx)) return NULL;
    if (index < ctx->warnings.count) return ctx->warnings.msgs[index];
    return "(further warnings not kept)";
}

void pn_context_destroy(pn_context *ctx)
{
    if (!ctx) return;
    accel_device_free(ctx->accel_device);
    warnings_clear(&ctx->warnings);
    mem_free(ctx);
}

const char *pn_context_message(const pn_context *ctx) { return ctx ? ctx->err.msg : ""; }

int pn_context_threads(const pn_context *ctx) { return ctx ? ctx->threads : 0; }

void pn_context_set_threads(pn_context *ctx, int threads)
{
    if (!ctx) return;
    if (threads <= 0) {
        long n = sysconf(_SC_NPROCESSORS_ONLN);
        threads = n > 0 ? (int)n : 1;
    }
    ctx->threads = threads > 1024 ? 1024 : threads;
}

void pn_context_set_progress(pn_context *ctx, pn_progress_fn fn, void *user)
{
    if (!ctx) return;
    ctx->progress = fn;
    ctx->progress_user = user;
}

void pn_context_render_stats(const pn_context *ctx, pn_render_stats *out)
{
    if (!ctx || !out) return;
    *out = ctx->stats;
}

pn_status pn_image_write(pn_context *ctx, const char *path, uint32_t width, uint32_t height,
                         uint32_t channels, const float *data)
{
    if (!ctx) return PN_ERROR_INVALID_ARGUMENT;
    if (!path || !data || width == 0 || height == 0 || (channels != 1 && channels != 3))
        return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_image_write: invalid arguments");
    image img;
    img.width = width;
    img.height = height;
    img.channels = channels;
    img.data = (float *)(uintptr_t)data; /* image_write only reads it */
    return image_write(path, &img, &ctx->err);
}

pn_status pn_image_read(pn_context *ctx, const char *path, uint32_t *width, uint32_t *height, float **data)
{
    if (!ctx) return PN_ERROR_INVALID_ARGUMENT;
    if (!path || !width || !height || !data)
        return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_image_read: invalid arguments");
    *data = NULL;
    image img;
    memset(&img, 0, sizeof img);
    pn_status st = image_read(path, false, &img, &ctx->err);
    if (st != PN_OK) return st;
    *width = img.width;
    *height = img.height;
    if (img.channels == 3) {
        *data = img.data;
    } else {
        size_t n = (size_t)img.width * img.height;
        float *rgb = mem_malloc(n * 3u * sizeof(float));
        if (!rgb) {
            image_free(&img);
            return pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory reading '%s'", path);
        }
        for (size_t i = 0; i < n; ++i)
            for (uint32_t k = 0; k < 3; ++k)
                rgb[3 * i + k] = img.data[i * img.channels + (img.channels == 1 ? 0 : k)];
        image_free(&img);
        *data = rgb;
    }
    return PN_OK;
}

void pn_free(void *ptr) { mem_free(ptr); }

pn_status pn_image_write_diverging_png(pn_context *ctx, const char *path, uint32_t width, uint32_t height,
                                       const float *rgb, float range, float *range_used)
{
    if (!ctx) return PN_ERROR_INVALID_ARGUMENT;
    if (!path || !rgb || width == 0 || height == 0)
        return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT, "pn_image_write_diverging_png: invalid arguments");
    if (!(range > 0.0f) || !isfinite(range)) {
        /* the automatic range of image_write_diverging_png, computed here so
         * that the caller can print it next to the picture */
        size_t n = (size_t)width * height;
        range = 0.0f;
        for (size_t i = 0; i < n; ++i) {
            float x = (rgb[3 * i] + rgb[3 * i + 1] + rgb[3 * i + 2]) / 3.0f;
            if (isfinite(x) && fabsf(x) > range) range = fabsf(x);
        }
        if (!(range > 0.0f)) range = 1.0f;
    }
    if (range_used) *range_used = range;
    return image_write_diverging_png(path, width, height, rgb, range, &ctx->err);
}

pn_status pn_context_set_comm(pn_context *ctx, const pn_comm *comm)
{
    if (!ctx) return PN_ERROR_INVALID_ARGUMENT;
    if (!comm) {
        memset(&ctx->comm, 0, sizeof ctx->comm);
        return PN_OK;
    }
    if (comm->size == 0 || comm->rank >= comm->size || !comm->allgatherv)
        return pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT,
                        "pn_context_set_comm: needs size >= 1, rank < size and an allgatherv (got rank %u of %u)",
                        comm->rank, comm->size);
    ctx->comm = *comm;
    return PN_OK;
}
