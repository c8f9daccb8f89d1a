/* The library context (opaque in the public header): error message, worker
 * thread count, progress callback, ray-tracing device, last render's figures. */
#ifndef PN_CORE_CONTEXT_H
#define PN_CORE_CONTEXT_H

#include "core/error.h"

struct pn_context {
    errbuf err;
    int threads;
    uint64_t texture_budget; /* bytes of texels a scene loaded through it may hold */
    bool strict;             /* loads turn warnings into errors */
    warning_list warnings;   /* of the last load */
    pn_progress_fn progress;
    void *progress_user;
    void *accel_device;
    pn_render_stats stats;
    pn_comm comm;            /* the process group (size 0 or 1: none) */
};

#endif
