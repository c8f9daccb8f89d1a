/* The library's allocator: every allocation in src/ goes through these, so
 * that a test can make any one of them fail (tests/test_alloc_sweep.c).
 * In a normal build they are the C library's functions, inlined: no state,
 * no cost. Built with PN_ALLOC_FAULTS (the penumbra_faults library, for the
 * sweep only) they are the functions of core/alloc.c, which count
 * allocations and live blocks and fail a chosen one (core/alloc_faults.h).
 * A block from one family is released by the same family: mem_free for
 * these, stbi_image_free, XML_ParserFree and Embree's own for theirs. */
#ifndef PN_CORE_ALLOC_H
#define PN_CORE_ALLOC_H

#include <stdlib.h>
#include <string.h>

#ifdef PN_ALLOC_FAULTS
void *mem_malloc(size_t size);
void *mem_calloc(size_t count, size_t size);
/* realloc(NULL, n) counts as an allocation; a failure leaves p allocated. */
void *mem_realloc(void *p, size_t size);
void mem_free(void *p);
#else
static inline void *mem_malloc(size_t size) { return malloc(size); }
static inline void *mem_calloc(size_t count, size_t size) { return calloc(count, size); }
static inline void *mem_realloc(void *p, size_t size) { return realloc(p, size); }
static inline void mem_free(void *p) { free(p); }
#endif

/* A copy of the first n bytes of s with a NUL appended; NULL when out of memory. */
static inline char *mem_strndup(const char *s, size_t n)
{
    char *r = (char *)mem_malloc(n + 1u);
    if (r) {
        memcpy(r, s, n);
        r[n] = '\0';
    }
    return r;
}

/* A copy of the string s; NULL when out of memory. */
static inline char *mem_strdup(const char *s) { return mem_strndup(s, strlen(s)); }

/* A mem_malloc'ed copy of the first a_len bytes of a, then sep, then b (a
 * folder and a file name, a key's parts); NULL when out of memory. */
static inline char *mem_join(const char *a, size_t a_len, char sep, const char *b)
{
    size_t lb = strlen(b);
    char *r = mem_malloc(a_len + lb + 2);
    if (!r) return NULL;
    memcpy(r, a, a_len);
    r[a_len] = sep;
    memcpy(r + a_len + 1, b, lb + 1);
    return r;
}

#endif
