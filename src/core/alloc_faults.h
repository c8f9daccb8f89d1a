/* Fault injection into the library's allocator (core/alloc.h), for the
 * allocation-failure sweep only: declared and defined when the library is
 * built with PN_ALLOC_FAULTS. The state is one process-wide set of atomic
 * counters (the one exception to "no global state", and only in that
 * build), so allocations in worker threads count exactly. */
#ifndef PN_CORE_ALLOC_FAULTS_H
#define PN_CORE_ALLOC_FAULTS_H

#include <stdint.h>

#ifdef PN_ALLOC_FAULTS
/* From now on, the nth allocation (1: the next one) fails and returns
 * NULL; the ones after it succeed again. 0: none fails. Also resets the
 * count of allocations and the flag of alloc_faults_fired. */
void alloc_faults_fail_nth(uint64_t n);
/* Allocations attempted (mem_malloc, mem_calloc, mem_realloc) since the
 * last alloc_faults_fail_nth, the failed one included. */
uint64_t alloc_faults_count(void);
/* Whether the armed failure has happened. */
int alloc_faults_fired(void);
/* Blocks allocated and not yet released, over the whole process. */
int64_t alloc_faults_live(void);
#endif

#endif
