/* Reverse-mode totals (DESIGN.md section 4): the gradient of every
 * requested parameter and the adjoints of derived vertex normals, in double
 * precision. A pass adds its per-slot worker buffers slice by slice, in
 * slice order (render/pass.h); the continuous and the boundary terms add to
 * the same totals, which are written out once at the end. */
#ifndef PN_RENDER_GRADIENT_H
#define PN_RENDER_GRADIENT_H

#include "render/derivative.h"

typedef struct grad_total {
    const param_table *tab;
    double **g;                /* per parameter; NULL where no gradient was requested */
    double **derived;          /* per shape: adjoints of its derived vertex normals, or NULL */
    uint32_t shape_count;
} grad_total;

/* Totals for the parameters whose grads[k] is non-NULL (and the derived
 * normals of meshes whose positions are among them), all zero. */
pn_status grad_total_init(grad_total *t, const scene *s, const param_index *ix, float *const *grads, errbuf *err);
void grad_total_free(grad_total *t);

/* Adds worker w's buffers (float sums and their double-precision flushes)
 * to the totals and clears them, so the worker can take the next slice. */
void grad_total_add(grad_total *t, const scene *s, bwd_worker *w);

/* With a process group (core/comm.h): every rank's totals summed in rank
 * order, on every rank. Errors: PN_ERROR_OUT_OF_MEMORY, PN_ERROR_IO. */
pn_status grad_total_reduce(struct pn_context *ctx, grad_total *t, const scene *s);

/* Writes the totals into grads (assigning; NULL entries skipped): the
 * derived-normal adjoints converted to position gradients, non-finite
 * entries set to zero and counted in *nonfinite. Errors:
 * PN_ERROR_OUT_OF_MEMORY (scratch of the conversion). */
pn_status grad_total_write(const grad_total *t, const scene *s, const param_index *ix, float *const *grads,
                           uint64_t *nonfinite, errbuf *err);

#endif
