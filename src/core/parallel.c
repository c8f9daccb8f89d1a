/* Worker threads for parallel_run (POSIX threads). Threads are started per
 * call: a render pass lasts far longer than thread start-up. */
#include "core/parallel.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>

#include "core/alloc.h"

typedef struct job {
    struct pn_context *ctx;
    const char *phase;
    uint32_t count;
    parallel_body body;
    void *user;
    atomic_uint next;
    atomic_int cancelled;
    pthread_mutex_t lock; /* guards done and the progress callback */
    uint32_t done;
    uint32_t report_every;
    double f0, f1;        /* fractions reported before the first and after the last item */
} job;

typedef struct worker_arg {
    job *j;
    int index;
} worker_arg;

static void *worker_main(void *p)
{
    worker_arg *w = (worker_arg *)p;
    job *j = w->j;
    for (;;) {
        if (atomic_load(&j->cancelled)) break;
        uint32_t item = atomic_fetch_add(&j->next, 1u);
        if (item >= j->count) break;
        j->body(j->user, item, w->index);
        if (j->ctx->progress) {
            pthread_mutex_lock(&j->lock);
            uint32_t d = ++j->done;
            if (d % j->report_every == 0 || d == j->count) {
                double t = (double)d / (double)j->count;
                if (j->ctx->progress(j->ctx->progress_user, j->phase, j->f0 + (j->f1 - j->f0) * t))
                    atomic_store(&j->cancelled, 1);
            }
            pthread_mutex_unlock(&j->lock);
        }
    }
    return NULL;
}

pn_status parallel_run(struct pn_context *ctx, const char *phase, uint32_t count, parallel_body body,
                       void *user)
{
    return parallel_run_part(ctx, phase, count, body, user, 0.0, 1.0);
}

pn_status parallel_run_part(struct pn_context *ctx, const char *phase, uint32_t count, parallel_body body,
                            void *user, double f0, double f1)
{
    job j;
    j.ctx = ctx;
    j.phase = phase;
    j.count = count;
    j.body = body;
    j.user = user;
    atomic_init(&j.next, 0u);
    atomic_init(&j.cancelled, 0);
    j.done = 0;
    j.report_every = count / 200u + 1u;
    j.f0 = f0;
    j.f1 = f1;
    pthread_mutex_init(&j.lock, NULL);
    if (ctx->progress && ctx->progress(ctx->progress_user, phase, f0)) {
        pthread_mutex_destroy(&j.lock);
        return pn_error(&ctx->err, PN_ERROR_CANCELLED, "%s cancelled", phase);
    }
    int n = ctx->threads > 0 ? ctx->threads : 1;
    if ((uint32_t)n > count) n = count > 0 ? (int)count : 1;
    pthread_t *th = mem_calloc((size_t)n, sizeof(pthread_t));
    worker_arg *args = mem_calloc((size_t)n, sizeof(worker_arg));
    pn_status st = PN_OK;
    if (!th || !args) {
        st = pn_error(&ctx->err, PN_ERROR_OUT_OF_MEMORY, "out of memory starting threads");
    } else {
        int started = 0;
        for (int i = 1; i < n; ++i) {
            args[i].j = &j;
            args[i].index = i;
            if (pthread_create(&th[i], NULL, worker_main, &args[i]) != 0) break;
            ++started;
        }
        args[0].j = &j;
        args[0].index = 0;
        worker_main(&args[0]); /* the calling thread is worker 0 */
        for (int i = 1; i <= started; ++i) pthread_join(th[i], NULL);
        if (atomic_load(&j.cancelled)) st = pn_error(&ctx->err, PN_ERROR_CANCELLED, "%s cancelled", phase);
    }
    mem_free(th);
    mem_free(args);
    pthread_mutex_destroy(&j.lock);
    return st;
}
