/* Running a slice of a cmocka program's cases. A program whose cases take
 * long in all (test_derivative) is registered with ctest as several tests,
 * each running every k-th case: `test_derivative 1/4` runs cases 1, 5, 9...
 * (counted from 0), so that ctest spreads them over its jobs and each slice
 * has a timeout of its own. Without an argument every case runs. */
#ifndef PN_TESTS_SHARDS_H
#define PN_TESTS_SHARDS_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>

#include <cmocka.h>

/* Runs the cases of `tests` (an array) that the slice argument "i/k" of
 * argv[1] selects, with the group's setup and teardown; 2 for a malformed
 * argument. */
#define run_test_shard(argc, argv, tests, setup, teardown) \
    run_test_shard_(argc, argv, #tests, tests, sizeof(tests) / sizeof((tests)[0]), setup, teardown)

static inline int run_test_shard_(int argc, char **argv, const char *name, const struct CMUnitTest *tests,
                                  size_t n, CMFixtureFunction setup, CMFixtureFunction teardown)
{
    unsigned i = 0, k = 1;
    char tail;
    if (argc > 1 && (sscanf(argv[1], "%u/%u%c", &i, &k, &tail) != 2 || k == 0 || i >= k)) {
        fprintf(stderr, "%s: the argument must be a slice i/k with i < k, as 0/4; got '%s'\n", argv[0], argv[1]);
        return 2;
    }
    struct CMUnitTest *pick = calloc(n ? n : 1, sizeof *pick);
    if (!pick) return 1;
    size_t m = 0;
    for (size_t j = 0; j < n; j++)
        if (j % k == i) pick[m++] = tests[j];
    int rc = _cmocka_run_group_tests(name, pick, m, setup, teardown);
    free(pick);
    return rc;
}

#endif
