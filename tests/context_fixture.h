/* The context a test program's cases share: two worker threads, created by
 * the group setup and released by the group teardown
 * (cmocka_run_group_tests(tests, setup, teardown)). Include after
 * penumbra/penumbra.h. */
#ifndef PN_TESTS_CONTEXT_FIXTURE_H
#define PN_TESTS_CONTEXT_FIXTURE_H

static pn_context *ctx_;

static int setup(void **state)
{
    (void)state;
    return pn_context_create(2, &ctx_) == PN_OK ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pn_context_destroy(ctx_);
    return 0;
}

#endif
