#include "core/error.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"

pn_status pn_error(errbuf *e, pn_status status, const char *fmt, ...)
{
    if (e) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(e->msg, sizeof e->msg, fmt, ap);
        va_end(ap);
    }
    return status;
}

bool warnings_add(warning_list *w, const char *msg)
{
    if (w->count == PN_MAX_WARNINGS) {
        w->dropped++;
        return true;
    }
    size_t n = strlen(msg);
    char *m = mem_malloc(n + 1);
    if (!m) return false;
    memcpy(m, msg, n + 1);
    w->msgs[w->count++] = m;
    return true;
}

void warnings_clear(warning_list *w)
{
    for (size_t i = 0; i < w->count; ++i) mem_free(w->msgs[i]);
    memset(w, 0, sizeof *w);
}

void warnings_move(warning_list *dst, warning_list *src)
{
    warnings_clear(dst);
    *dst = *src;
    memset(src, 0, sizeof *src);
}

const char *pn_status_string(pn_status status)
{
    switch (status) {
    case PN_OK: return "ok";
    case PN_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case PN_ERROR_IO: return "i/o error";
    case PN_ERROR_PARSE: return "parse error";
    case PN_ERROR_SCENE: return "scene error";
    case PN_ERROR_OUT_OF_MEMORY: return "out of memory";
    case PN_ERROR_UNSUPPORTED: return "unsupported";
    case PN_ERROR_CANCELLED: return "cancelled";
    case PN_ERROR_INTERNAL: return "internal error";
    }
    return "unknown status";
}
