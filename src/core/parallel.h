/* A parallel loop over work items (tiles, batches) for the render passes.
 * Items are handed out in increasing order to `threads` workers; each call of
 * the body gets the item index and the worker's index (for per-thread
 * scratch). The result does not depend on which worker ran an item as long
 * as the body writes only to per-item outputs. Progress is reported through
 * the context's callback (serialised); a non-zero return cancels. */
#ifndef PN_CORE_PARALLEL_H
#define PN_CORE_PARALLEL_H

#include <stdint.h>

#include "core/context.h"

typedef void (*parallel_body)(void *user, uint32_t item, int worker);

/* Runs body for item = 0 .. count-1 on up to ctx->threads workers.
 * Returns PN_ERROR_CANCELLED if the progress callback asked to stop (items
 * not yet started are then skipped), PN_ERROR_INTERNAL if threads could not
 * be started, else PN_OK. */
pn_status parallel_run(struct pn_context *ctx, const char *phase, uint32_t count, parallel_body body,
                       void *user);

/* As parallel_run for one part of a longer phase: the fractions reported
 * run from f0 (before the first item) to f1 (after the last). */
pn_status parallel_run_part(struct pn_context *ctx, const char *phase, uint32_t count, parallel_body body,
                            void *user, double f0, double f1);

#endif
