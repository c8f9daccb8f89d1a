/* Reverse-mode totals (see render/gradient.h). */
#include "render/gradient.h"

#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/comm.h"

pn_status grad_total_init(grad_total *t, const scene *s, const param_index *ix, float *const *grads, errbuf *err)
{
    memset(t, 0, sizeof *t);
    const param_table *tab = ix->tab;
    t->tab = tab;
    t->shape_count = s->shape_count;
    t->g = mem_calloc(tab->count ? tab->count : 1u, sizeof(double *));
    t->derived = mem_calloc(s->shape_count ? s->shape_count : 1u, sizeof(double *));
    bool ok = t->g && t->derived;
    for (uint32_t k = 0; ok && k < tab->count; ++k)
        if (grads[k]) ok = (t->g[k] = mem_calloc(tab->items[k].size ? tab->items[k].size : 1u, sizeof(double))) != NULL;
    for (uint32_t si = 0; ok && si < s->shape_count; ++si) {
        int32_t pk = ix->shape_positions[si];
        if (s->shapes[si].derived_normals && pk >= 0 && grads[pk])
            ok = (t->derived[si] = mem_calloc((size_t)s->shapes[si].vertex_count * 3u, sizeof(double))) != NULL;
    }
    if (!ok) {
        grad_total_free(t);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the gradient totals");
    }
    return PN_OK;
}

void grad_total_free(grad_total *t)
{
    if (t->g && t->tab)
        for (uint32_t k = 0; k < t->tab->count; ++k) mem_free(t->g[k]);
    if (t->derived)
        for (uint32_t si = 0; si < t->shape_count; ++si) mem_free(t->derived[si]);
    mem_free(t->g);
    mem_free(t->derived);
    memset(t, 0, sizeof *t);
}

/* total[e] += buf[e] and buf[e] = 0 for every non-zero entry: a slice
 * touches few entries of a large parameter, and reading the buffer costs
 * far less than rewriting it (total may be NULL: only clear). */
static void add_sparse(double *total, float *buf, size_t n)
{
    for (size_t e = 0; e < n; ++e) {
        float x = buf[e];
        if (x == 0.0f) continue;
        if (total) total[e] += (double)x;
        buf[e] = 0.0f;
    }
}

void grad_total_add(grad_total *t, const scene *s, bwd_worker *w)
{
    const param_table *tab = t->tab;
    for (uint32_t k = 0; k < tab->count; ++k) {
        float *g = w->gb.g[k];
        double *acc = w->acc[k];
        uint32_t n = tab->items[k].size;
        if (!acc) {
            add_sparse(t->g[k], g, n);
            continue;
        }
        /* small parameters: the float sums and their double flushes */
        if (t->g[k])
            for (uint32_t e = 0; e < n; ++e) t->g[k][e] += (double)g[e] + acc[e];
        memset(g, 0, sizeof(float) * n);
        memset(acc, 0, sizeof(double) * n);
    }
    for (uint32_t si = 0; si < s->shape_count; ++si)
        if (w->derived_bar[si])
            add_sparse(t->derived[si], w->derived_bar[si], (size_t)s->shapes[si].vertex_count * 3u);
}

pn_status grad_total_reduce(struct pn_context *ctx, grad_total *t, const scene *s)
{
    pn_status st = PN_OK;
    /* the same buffers exist on every rank: the same gradients are asked for */
    for (uint32_t k = 0; st == PN_OK && k < t->tab->count; ++k)
        if (t->g[k]) st = comm_sum_doubles(ctx, t->g[k], t->tab->items[k].size);
    for (uint32_t si = 0; st == PN_OK && si < t->shape_count; ++si)
        if (t->derived[si]) st = comm_sum_doubles(ctx, t->derived[si], (size_t)s->shapes[si].vertex_count * 3u);
    return st;
}

/* Position gradients of the derived normals' adjoints, added to the totals'
 * copy in out (3 * vertex_count floats). */
static bool derived_to_positions(const grad_total *t, const scene *s, uint32_t si, float *out)
{
    const shape *sh = &s->shapes[si];
    size_t n = (size_t)sh->vertex_count * 3u;
    float *nb = mem_malloc(sizeof(float) * n), *pb = mem_calloc(n, sizeof(float));
    bool ok = nb && pb;
    if (ok) {
        for (size_t e = 0; e < n; ++e) nb[e] = (float)t->derived[si][e];
        ok = d_mesh_derived_normals(sh, nb, pb);
    }
    if (ok)
        for (size_t e = 0; e < n; ++e) out[e] += pb[e];
    mem_free(nb);
    mem_free(pb);
    return ok;
}

pn_status grad_total_write(const grad_total *t, const scene *s, const param_index *ix, float *const *grads,
                           uint64_t *nonfinite, errbuf *err)
{
    const param_table *tab = t->tab;
    for (uint32_t k = 0; k < tab->count; ++k) {
        if (!grads[k] || !t->g[k]) continue;
        for (uint32_t e = 0; e < tab->items[k].size; ++e) grads[k][e] = (float)t->g[k][e];
    }
    for (uint32_t si = 0; si < s->shape_count; ++si) {
        if (!t->derived[si]) continue;
        if (!derived_to_positions(t, s, si, grads[ix->shape_positions[si]]))
            return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory converting normal gradients");
    }
    for (uint32_t k = 0; k < tab->count; ++k) {
        if (!grads[k]) continue;
        for (uint32_t e = 0; e < tab->items[k].size; ++e)
            if (!isfinite(grads[k][e])) {
                grads[k][e] = 0.0f;
                ++*nonfinite;
            }
    }
    return PN_OK;
}
