/* Wall-clock time for render statistics (POSIX monotonic clock). Files
 * that include this define _POSIX_C_SOURCE 200809L before any header. */
#ifndef PN_CORE_CLOCK_H
#define PN_CORE_CLOCK_H

#include <time.h>

/* Seconds since an arbitrary fixed point; differences are elapsed time. */
static inline double clock_seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

#endif
