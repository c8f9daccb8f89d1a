#include "core/error.h"

#include <stdarg.h>
#include <stdio.h>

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
