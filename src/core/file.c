/* Bounded whole-file reads (core/file.h). */
#define _POSIX_C_SOURCE 200809L
#include "core/file.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "core/alloc.h"

pn_status file_read_all(const char *path, const char *what, size_t max_bytes, char **data, size_t *size, errbuf *err)
{
    *data = NULL;
    *size = 0;
    FILE *f = fopen(path, "rb");
    if (!f) return pn_error(err, PN_ERROR_IO, "cannot open %s '%s': %s", what, path, strerror(errno));
    struct stat sb;
    if (fstat(fileno(f), &sb) != 0) {
        int e = errno;
        fclose(f);
        return pn_error(err, PN_ERROR_IO, "cannot read %s '%s': %s", what, path, strerror(e));
    }
    if (!S_ISREG(sb.st_mode)) {
        fclose(f);
        return pn_error(err, PN_ERROR_IO, "%s '%s' is not a regular file (a device, pipe or folder)", what, path);
    }
    if (sb.st_size < 0 || (unsigned long long)sb.st_size > (unsigned long long)max_bytes) {
        fclose(f);
        return pn_error(err, PN_ERROR_IO, "%s '%s' is %lld bytes, more than the %zu read at most", what, path,
                        (long long)sb.st_size, max_bytes);
    }
    size_t n = (size_t)sb.st_size;
    char *buf = mem_malloc(n + 1);
    if (!buf) {
        fclose(f);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "%s '%s': out of memory for its %zu bytes", what, path, n);
    }
    size_t got = n ? fread(buf, 1, n, f) : 0;
    /* a file that grew since fstat is read as it was then; one that shrank is an error */
    int bad = ferror(f) || got != n;
    fclose(f);
    if (bad) {
        mem_free(buf);
        return pn_error(err, PN_ERROR_IO, "cannot read %s '%s' (read %zu of its %zu bytes)", what, path, got, n);
    }
    buf[n] = '\0';
    *data = buf;
    *size = n;
    return PN_OK;
}
