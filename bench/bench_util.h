/* Helpers shared by the benchmark programs (header only: each benchmark
 * is one executable). Needs _POSIX_C_SOURCE >= 199309L for the clock. */
#ifndef PN_BENCH_UTIL_H
#define PN_BENCH_UTIL_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Seconds on the monotonic clock. */
static inline double bench_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static inline int bench_cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The median of v[0..n), n >= 1 (v is sorted in place). */
static inline double bench_median(double *v, size_t n)
{
    qsort(v, n, sizeof *v, bench_cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* The command line's shape: every option is `--name value`. Prints
 * `usage` and returns 0 for --help or -h (the caller exits 0), prints it to
 * stderr and returns 2 when an option lacks its value (the caller exits 2),
 * else returns -1. */
static inline int bench_args(int argc, char **argv, const char *usage)
{
    for (int i = 1; i < argc; ++i)
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            fputs(usage, stdout);
            return 0;
        }
    if (argc % 2 == 0) {
        fprintf(stderr, "%s: option %s needs a value\n%s", argv[0], argv[argc - 1], usage);
        return 2;
    }
    return -1;
}

/* Reports an unknown option (the caller exits 2). */
static inline int bench_unknown(const char *prog, const char *opt, const char *usage)
{
    fprintf(stderr, "%s: unknown option %s\n%s", prog, opt, usage);
    return 2;
}

#endif
