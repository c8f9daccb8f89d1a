/* A folder of a test program's own for the files its cases write: made
 * under /tmp by the group setup (temp_dir_create), removed with everything
 * in it by the group teardown (temp_dir_remove). */
#ifndef PN_TESTS_TEMP_DIR_H
#define PN_TESTS_TEMP_DIR_H

#include <stdio.h>
#include <stdlib.h>

static char dir_[64];

/* Makes /tmp/PREFIX_XXXXXX (a fresh name) into dir_; 0 on success. */
static int temp_dir_create(const char *prefix)
{
    int n = snprintf(dir_, sizeof dir_, "/tmp/%s_XXXXXX", prefix);
    if (n < 0 || (size_t)n >= sizeof dir_) return -1;
    return mkdtemp(dir_) ? 0 : -1;
}

/* Removes dir_ and its contents; 0 on success. */
static int temp_dir_remove(void)
{
    char cmd[96];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir_);
    return system(cmd) == 0 ? 0 : -1;
}

#endif
