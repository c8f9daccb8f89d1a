/* Error messages: a fixed buffer owned by the context (never global). */
#ifndef PN_CORE_ERROR_H
#define PN_CORE_ERROR_H

#include <stdbool.h>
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

/* Warnings of one load (a context keeps those of its last load): the first
 * PN_MAX_WARNINGS messages, and how many more there were. */
#define PN_MAX_WARNINGS 100
typedef struct warning_list {
    char *msgs[PN_MAX_WARNINGS];
    size_t count;              /* kept, <= PN_MAX_WARNINGS */
    size_t dropped;            /* beyond those */
} warning_list;

/* Keeps a copy of msg (or counts it as dropped); false when out of memory. */
bool warnings_add(warning_list *w, const char *msg);
void warnings_clear(warning_list *w);
/* Moves src's warnings to dst, which is cleared first; src is left empty. */
void warnings_move(warning_list *dst, warning_list *src);

#endif
