/* Error messages: a fixed buffer owned by the context (never global). */
#ifndef PN_CORE_ERROR_H
#define PN_CORE_ERROR_H

#include <stddef.h>

#include "penumbra/penumbra.h"

typedef struct errbuf {
    char msg[2048];
} errbuf;

/* Formats the message into e (if e is not NULL) and returns `status`. */
#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
pn_status pn_error(errbuf *e, pn_status status, const char *fmt, ...);

#endif
