/* The counting, failing allocator of PN_ALLOC_FAULTS builds (core/alloc.h,
 * core/alloc_faults.h); empty in a normal build. */
#include "core/alloc.h"
#include "core/alloc_faults.h"

#ifdef PN_ALLOC_FAULTS

#include <stdatomic.h>

static atomic_uint_fast64_t attempts; /* since the last arming */
static atomic_uint_fast64_t fail_at;  /* the attempt to fail, 0 for none */
static atomic_int fired;
static atomic_int_fast64_t live;

void alloc_faults_fail_nth(uint64_t n)
{
    atomic_store(&fail_at, 0);
    atomic_store(&attempts, 0);
    atomic_store(&fired, 0);
    atomic_store(&fail_at, n);
}

uint64_t alloc_faults_count(void) { return atomic_load(&attempts); }

int alloc_faults_fired(void) { return atomic_load(&fired); }

int64_t alloc_faults_live(void) { return atomic_load(&live); }

/* Counts one attempt; true when it is the one to fail. The fetch_add makes
 * each attempt's number unique when worker threads allocate together. */
static int should_fail(void)
{
    uint_fast64_t k = atomic_fetch_add(&attempts, 1) + 1;
    if (k != atomic_load(&fail_at)) return 0;
    atomic_store(&fired, 1);
    return 1;
}

void *mem_malloc(size_t size)
{
    if (should_fail()) return NULL;
    void *p = malloc(size);
    if (p) atomic_fetch_add(&live, 1);
    return p;
}

void *mem_calloc(size_t count, size_t size)
{
    if (should_fail()) return NULL;
    void *p = calloc(count, size);
    if (p) atomic_fetch_add(&live, 1);
    return p;
}

void *mem_realloc(void *p, size_t size)
{
    if (should_fail()) return NULL;
    void *q = realloc(p, size);
    if (q && !p) atomic_fetch_add(&live, 1);
    return q;
}

void mem_free(void *p)
{
    if (p) atomic_fetch_add(&live, -1);
    free(p);
}

#else

/* ISO C wants at least one declaration in a translation unit. */
typedef int alloc_faults_disabled;

#endif
