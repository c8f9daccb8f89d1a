/* The context's process group (pn_comm, penumbra.h): which share of a
 * pass's work this process renders, and the collectives that put the
 * shares together in a fixed order. Without a group (or with one process)
 * every process owns all the work and the collectives do nothing. */
#ifndef PN_CORE_COMM_H
#define PN_CORE_COMM_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "core/context.h"

static inline uint32_t comm_size(const struct pn_context *ctx) { return ctx->comm.size > 1 ? ctx->comm.size : 1u; }
static inline uint32_t comm_rank(const struct pn_context *ctx) { return ctx->comm.size > 1 ? ctx->comm.rank : 0u; }

/* Whether work unit i (a film tile, a slice) is this process's: units are
 * dealt to the ranks in turn, unit i to rank i % size. */
static inline bool comm_owns(const struct pn_context *ctx, uint64_t i)
{
    return i % comm_size(ctx) == comm_rank(ctx);
}

/* How many of units 0 .. units-1 rank r owns. */
static inline uint64_t comm_owned_count(const struct pn_context *ctx, uint64_t units, uint32_t r)
{
    uint32_t n = comm_size(ctx);
    return units > r ? (units - r + n - 1u) / n : 0u;
}

/* The group's allgatherv (every rank's bytes, in rank order, into recv;
 * counts[r] from rank r). Errors: PN_ERROR_IO when the caller's collective
 * fails. */
pn_status comm_allgatherv(struct pn_context *ctx, const void *send, size_t bytes, void *recv, const size_t *counts);

/* v[e] = sum over ranks r in rank order of rank r's v[e], on every rank, for
 * n doubles (n the same on every rank), in chunks of bounded scratch.
 * Errors: PN_ERROR_OUT_OF_MEMORY, PN_ERROR_IO. */
pn_status comm_sum_doubles(struct pn_context *ctx, double *v, size_t n);
/* The same for n integers. */
pn_status comm_sum_u64(struct pn_context *ctx, uint64_t *v, size_t n);

/* A 64-bit fingerprint (FNV-1a) of bytes, for summaries. */
uint64_t comm_fingerprint(const void *data, size_t bytes);

/* Checks that every rank passed the same summary (`bytes` bytes describing
 * the call: sizes, options, inputs); fails with PN_ERROR_INVALID_ARGUMENT on
 * every rank, naming `what`, when they differ. */
pn_status comm_agree(struct pn_context *ctx, const char *what, const void *summary, size_t bytes);

#endif
