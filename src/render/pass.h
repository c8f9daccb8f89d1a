/* What every render pass shares (DESIGN.md section 4): its mode, the film
 * geometry (camera, reconstruction filter, the sampled pixel region cut into
 * tiles), the work cut into slices and merged in slice order, and the
 * reduction of reverse-mode gradient buffers.
 *
 * Determinism: every sample draws from a random stream keyed by its own
 * index (pixel and sample number, or boundary sample number), so what a
 * sample contributes does not depend on who computes it. A pass cuts its
 * work into a number of slices that depends only on the amount of work
 * (never on the thread count); the threads render slices into per-slot
 * buffers in rounds of one slice per slot, and after each round the slots
 * are merged into double-precision totals in slice order. The sum therefore
 * has the same grouping for any thread count, and a render is bit-identical
 * for a seed and sample count whatever the thread count. */
#ifndef PN_RENDER_PASS_H
#define PN_RENDER_PASS_H

#include "core/context.h"
#include "render/camera.h"
#include "render/film.h"
#include "math/rng.h"
#include "scene/scene.h"

/* What a pass computes: the image, a derivative image for one tangent, or
 * the gradient of sum(adjoint . image). */
#define PN_PASS_MODES(X) X(PRIMAL, "render") X(FORWARD, "forward") X(REVERSE, "backward")
#define PN_ENUM_ITEM_PASS(e, s) PASS_##e,
typedef enum pass_mode { PN_PASS_MODES(PN_ENUM_ITEM_PASS) PASS_MODE_COUNT } pass_mode;
/* The phase names reported to the progress callback. */
extern const char *const pass_mode_names[PASS_MODE_COUNT];

/* Square tiles of the film (pixels per side). */
#define PN_TILE 16

/* The film geometry of a pass: the sampled region is the image, grown by
 * the filter's reach when the film samples its border. */
typedef struct pass_film {
    camera cam;
    rfilter filt;
    uint32_t W, H;             /* image size */
    int border;                /* filter reach beyond a pixel */
    int sx0, sy0, sw, sh;      /* sampled pixel region */
    int tiles_x, tiles_y;
} pass_film;

void pass_film_init(pass_film *f, const sensor *sn);

static inline uint32_t pass_film_tile_count(const pass_film *f) { return (uint32_t)(f->tiles_x * f->tiles_y); }

/* Pixel range [x0, x1) x [y0, y1) of tile t (tiles in row-major order). */
static inline void pass_film_tile(const pass_film *f, uint32_t t, int *x0, int *y0, int *x1, int *y1)
{
    int tx = (int)t % f->tiles_x, ty = (int)t / f->tiles_x;
    *x0 = f->sx0 + tx * PN_TILE;
    *y0 = f->sy0 + ty * PN_TILE;
    *x1 = *x0 + PN_TILE < f->sx0 + f->sw ? *x0 + PN_TILE : f->sx0 + f->sw;
    *y1 = *y0 + PN_TILE < f->sy0 + f->sh ? *y0 + PN_TILE : f->sy0 + f->sh;
}

/* The key of a pixel's random streams: its index in the sampled region, so
 * border pixels get streams of their own. */
static inline uint64_t pass_pixel_key(const pass_film *f, int x, int y)
{
    return (uint64_t)(y - f->sy0) * (uint64_t)f->sw + (uint64_t)(x - f->sx0);
}

/* Camera sample s of pixel (x, y): its random stream, keyed by (seed,
 * pixel, sample), positioned after the film position (fx, fy) and, for a
 * camera with a lens, the lens sample it drew, and the camera ray (o, d)
 * through that position (when d is not NULL). Every pass over pixels
 * starts its samples here, so they all see the same samples. */
static inline rng pass_camera_sample(const pass_film *f, uint64_t seed, int x, int y, uint32_t s, float *fx, float *fy,
                                     vec3 *o, vec3 *d, float *tmin, float *tmax)
{
    rng r = rng_make(seed, pass_pixel_key(f, x, y), s, 0);
    *fx = (float)x + rng_next_float(&r);
    *fy = (float)y + rng_next_float(&r);
    vec2 lens = v2(0.0f, 0.0f);
    if (camera_has_lens(&f->cam)) {
        lens.x = rng_next_float(&r);
        lens.y = rng_next_float(&r);
    }
    if (d) camera_ray(&f->cam, *fx, *fy, lens, o, d, tmin, tmax);
    return r;
}

/* ---- slices --------------------------------------------------------------- */

/* Slices a pass's work is cut into (fewer when there are fewer units). */
#define PN_PASS_SLICES 32u

/* Number of slices for `units` work units: min(units, PN_PASS_SLICES), at
 * least 1. Depends on the work only. */
uint32_t pass_slice_count(uint64_t units);

/* Units [*lo, *hi) of slice i of `slices` over `units` (contiguous, in
 * order, sizes differing by at most one). */
void pass_slice_range(uint64_t units, uint32_t slices, uint32_t i, uint64_t *lo, uint64_t *hi);

/* Number of slots (per-slot buffers) pass_run_slices uses on ctx:
 * min(threads, slices). */
uint32_t pass_slot_count(const struct pn_context *ctx, uint32_t slices);

/* Renders `slice` into the buffers of `slot` (< pass_slot_count). */
typedef void (*slice_body)(void *user, uint32_t slice, uint32_t slot, int worker);
/* Adds the buffers of `slot`, which hold slice `slice`, to the totals and
 * clears them. Called on the calling thread, in increasing slice order.
 * Returns false when it runs out of memory (the pass then fails). */
typedef bool (*slice_merge)(void *user, uint32_t slice, uint32_t slot);

/* Runs body for slices 0 .. slices-1 in rounds of pass_slot_count slices,
 * merging each round in slice order. With a process group (core/comm.h)
 * only this process's slices (i % size == rank), still in slice order: the
 * caller adds the processes' totals (comm_sum_doubles). Progress is reported under `phase`
 * over the whole run. Errors: those of parallel_run, and
 * PN_ERROR_OUT_OF_MEMORY when a merge fails. */
pn_status pass_run_slices(struct pn_context *ctx, const char *phase, uint32_t slices, slice_body body,
                          slice_merge merge, void *user);

#endif
