/* Collectives over the context's process group (see core/comm.h). */
#include "core/comm.h"

#include <string.h>

#include "core/alloc.h"

pn_status comm_allgatherv(struct pn_context *ctx, const void *send, size_t bytes, void *recv, const size_t *counts)
{
    if (comm_size(ctx) == 1) {
        if (bytes && recv != send) memmove(recv, send, bytes);
        return PN_OK;
    }
    if (ctx->comm.allgatherv(ctx->comm.user, send, bytes, recv, counts) != 0)
        return pn_error(&ctx->err, PN_ERROR_IO, "rank %u of %u: the process group's allgatherv failed", ctx->comm.rank,
                        ctx->comm.size);
    return PN_OK;
}

/* Scratch for the rank-ordered sums: at most this many bytes at once, the
 * vector cut into chunks of COMM_CHUNK_BYTES / size elements. */
#define COMM_CHUNK_BYTES ((size_t)32 << 20)

/* Gathers chunk [at, at + m) of every rank's vector of elements of `elem`
 * bytes into scratch (rank-major). */
static pn_status gather_chunk(struct pn_context *ctx, const void *v, size_t elem, size_t at, size_t m, void *scratch,
                              size_t *counts)
{
    uint32_t n = comm_size(ctx);
    for (uint32_t r = 0; r < n; ++r) counts[r] = m * elem;
    return comm_allgatherv(ctx, (const char *)v + at * elem, m * elem, scratch, counts);
}

/* Sums a vector of doubles or of integers across the group in rank order. */
static pn_status sum_vector(struct pn_context *ctx, void *v, size_t n, bool is_double)
{
    uint32_t size = comm_size(ctx);
    if (size == 1 || n == 0) return PN_OK;
    size_t elem = is_double ? sizeof(double) : sizeof(uint64_t);
    size_t chunk = COMM_CHUNK_BYTES / elem / size;
    if (chunk == 0) chunk = 1;
    if (chunk > n) chunk = n;
    void *scratch = mem_malloc(chunk * elem * size);
    size_t *counts = mem_malloc(sizeof(size_t) * size);
    pn_status st = scratch && counts ? PN_OK : pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for a reduction");
    for (size_t at = 0; st == PN_OK && at < n; at += chunk) {
        size_t m = n - at < chunk ? n - at : chunk;
        st = gather_chunk(ctx, v, elem, at, m, scratch, counts);
        if (st != PN_OK) break;
        if (is_double) {
            const double *x = (const double *)scratch;
            double *out = (double *)v + at;
            for (size_t e = 0; e < m; ++e) {
                double s = 0.0;
                for (uint32_t r = 0; r < size; ++r) s += x[(size_t)r * m + e];
                out[e] = s;
            }
        } else {
            const uint64_t *x = (const uint64_t *)scratch;
            uint64_t *out = (uint64_t *)v + at;
            for (size_t e = 0; e < m; ++e) {
                uint64_t s = 0;
                for (uint32_t r = 0; r < size; ++r) s += x[(size_t)r * m + e];
                out[e] = s;
            }
        }
    }
    mem_free(scratch);
    mem_free(counts);
    return st;
}

pn_status comm_sum_doubles(struct pn_context *ctx, double *v, size_t n) { return sum_vector(ctx, v, n, true); }

pn_status comm_sum_u64(struct pn_context *ctx, uint64_t *v, size_t n) { return sum_vector(ctx, v, n, false); }

/* FNV-1a, 64 bits: a summary's fingerprint. */
uint64_t comm_fingerprint(const void *data, size_t bytes)
{
    const unsigned char *b = (const unsigned char *)data;
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < bytes; ++i) h = (h ^ b[i]) * 0x100000001b3ull;
    return h;
}

pn_status comm_agree(struct pn_context *ctx, const char *what, const void *summary, size_t bytes)
{
    uint32_t size = comm_size(ctx);
    if (size == 1) return PN_OK;
    uint64_t h = comm_fingerprint(summary, bytes);
    uint64_t *all = mem_malloc(sizeof(uint64_t) * size);
    size_t *counts = mem_malloc(sizeof(size_t) * size);
    pn_status st = all && counts ? PN_OK : pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory for a reduction");
    if (st == PN_OK) {
        for (uint32_t r = 0; r < size; ++r) counts[r] = sizeof h;
        st = comm_allgatherv(ctx, &h, sizeof h, all, counts);
    }
    for (uint32_t r = 0; st == PN_OK && r < size; ++r)
        if (all[r] != all[0])
            st = pn_error(&ctx->err, PN_ERROR_INVALID_ARGUMENT,
                          "%s: the processes of the group do not agree on the scene and options (rank %u differs from "
                          "rank 0)", what, r);
    mem_free(all);
    mem_free(counts);
    return st;
}
