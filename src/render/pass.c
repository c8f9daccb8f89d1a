/* Pass plumbing shared by the primal, forward and reverse passes and the
 * boundary terms (see render/pass.h). */
#include "render/pass.h"

#include "core/comm.h"
#include "core/parallel.h"

#define PN_PASS_NAME(e, s) s,
const char *const pass_mode_names[PASS_MODE_COUNT] = {PN_PASS_MODES(PN_PASS_NAME)};

void pass_film_init(pass_film *f, const sensor *sn)
{
    f->cam = camera_make(sn);
    f->filt = rfilter_make(sn);
    f->W = sn->width;
    f->H = sn->height;
    f->border = rfilter_border(&f->filt);
    int sb = sn->sample_border ? f->border : 0;
    f->sx0 = -sb;
    f->sy0 = -sb;
    f->sw = (int)sn->width + 2 * sb;
    f->sh = (int)sn->height + 2 * sb;
    f->tiles_x = (f->sw + PN_TILE - 1) / PN_TILE;
    f->tiles_y = (f->sh + PN_TILE - 1) / PN_TILE;
}

uint32_t pass_slice_count(uint64_t units)
{
    if (units == 0) return 1u;
    return units < PN_PASS_SLICES ? (uint32_t)units : PN_PASS_SLICES;
}

void pass_slice_range(uint64_t units, uint32_t slices, uint32_t i, uint64_t *lo, uint64_t *hi)
{
    /* the first (units % slices) slices hold one unit more */
    uint64_t q = units / slices, r = units % slices;
    *lo = q * i + (i < r ? i : r);
    *hi = *lo + q + (i < r ? 1u : 0u);
}

uint32_t pass_slot_count(const struct pn_context *ctx, uint32_t slices)
{
    uint32_t t = (uint32_t)(ctx->threads > 0 ? ctx->threads : 1);
    return t < slices ? t : slices;
}

typedef struct round_job {
    slice_body body;
    void *user;
    const uint32_t *own;       /* the slices this process renders */
    uint32_t first;            /* index into own of slot 0's slice */
} round_job;

static void round_item(void *user, uint32_t item, int worker)
{
    round_job *r = (round_job *)user;
    r->body(r->user, r->own[r->first + item], item, worker);
}

pn_status pass_run_slices(struct pn_context *ctx, const char *phase, uint32_t slices, slice_body body,
                          slice_merge merge, void *user)
{
    /* with a process group, this process's slices: i % size == rank */
    uint32_t own[PN_PASS_SLICES], count = 0;
    for (uint32_t i = 0; i < slices && count < PN_PASS_SLICES; ++i)
        if (comm_owns(ctx, i)) own[count++] = i;
    uint32_t slots = pass_slot_count(ctx, slices);
    round_job r = {body, user, own, 0};
    for (r.first = 0; r.first < count; r.first += slots) {
        uint32_t n = count - r.first < slots ? count - r.first : slots;
        double f0 = (double)r.first / (double)count, f1 = (double)(r.first + n) / (double)count;
        pn_status st = parallel_run_part(ctx, phase, n, round_item, &r, f0, f1);
        if (st != PN_OK) return st;
        for (uint32_t k = 0; k < n; ++k)
            if (!merge(user, own[r.first + k], k))
                return pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory merging the %s pass", phase);
    }
    return PN_OK;
}
