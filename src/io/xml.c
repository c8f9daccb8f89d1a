/* expat -> xml_node tree, with Mitsuba's $name substitution and <default>
 * handling done as elements open, so that a <default> only affects the
 * elements after it, as in Mitsuba. */
#include "io/xml.h"

#include <expat.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define XML_MAX_DEPTH 256

typedef struct define_entry {
    char *name;
    char *value;
    bool used;                 /* substituted somewhere, or named by a <default> */
} define_entry;

typedef struct parse_ctx {
    XML_Parser parser;
    const char *file;
    errbuf *err;
    pn_status status;          /* first error raised inside a handler */
    xml_node *root;
    xml_node *stack[XML_MAX_DEPTH];
    int depth;
    define_entry *defs;
    size_t def_count, def_cap;
    size_t expanded, expand_cap; /* bytes substituted for $names so far, and the most allowed */
} parse_ctx;

/* The most bytes $name substitutions may add over a whole document: 16
 * times the document and its -D values, and 1 MiB. A chain of <default>s,
 * each several copies of the one before, grows geometrically per link; the
 * cap turns such a scene into an error instead of gigabytes. */
#define XML_EXPAND_FACTOR 16u
#define XML_EXPAND_SLACK ((size_t)1 << 20)

static char *dup_range(const char *s, size_t n)
{
    char *r = malloc(n + 1);
    if (!r) return NULL;
    memcpy(r, s, n);
    r[n] = '\0';
    return r;
}

static char *dup_str(const char *s) { return dup_range(s, strlen(s)); }

/* Records the first error and stops expat; later handler calls are no-ops. */
#if defined(__GNUC__)
__attribute__((format(printf, 5, 6)))
#endif
static void fail(parse_ctx *c, pn_status st, uint32_t line, uint32_t col, const char *fmt, ...)
{
    if (c->status != PN_OK) return;
    char msg[1536];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    c->status = pn_error(c->err, st, "%s:%u:%u: %s", c->file, line, col, msg);
    XML_StopParser(c->parser, XML_FALSE);
}

static void oom(parse_ctx *c)
{
    if (c->status != PN_OK) return;
    c->status = pn_error(c->err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory while parsing", c->file);
    XML_StopParser(c->parser, XML_FALSE);
}

static define_entry *lookup(const parse_ctx *c, const char *name, size_t n)
{
    for (size_t i = 0; i < c->def_count; ++i)
        if (strlen(c->defs[i].name) == n && memcmp(c->defs[i].name, name, n) == 0) return &c->defs[i];
    return NULL;
}

static bool add_define(parse_ctx *c, const char *name, const char *value)
{
    define_entry *had = lookup(c, name, strlen(name));
    if (had) { /* first definition wins: a -D overrides the scene's <default> */
        had->used = true;
        return true;
    }
    if (c->def_count == c->def_cap) {
        size_t cap = c->def_cap ? 2 * c->def_cap : 16;
        define_entry *d = realloc(c->defs, cap * sizeof *d);
        if (!d) return false;
        c->defs = d;
        c->def_cap = cap;
    }
    char *n = dup_str(name), *v = dup_str(value);
    if (!n || !v) {
        free(n);
        free(v);
        return false;
    }
    c->defs[c->def_count].name = n;
    c->defs[c->def_count].value = v;
    c->defs[c->def_count].used = false;
    c->def_count++;
    return true;
}

static bool is_ident_char(char ch)
{
    return (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
           ch == '_';
}

/* The longest defined name that starts the text at p, as Mitsuba (which
 * replaces "$" + name for every name, longest first); NULL if none. */
static define_entry *match_define(const parse_ctx *c, const char *p)
{
    define_entry *best = NULL;
    size_t best_len = 0;
    for (size_t i = 0; i < c->def_count; ++i) {
        size_t n = strlen(c->defs[i].name);
        if (n > best_len && strncmp(p, c->defs[i].name, n) == 0) {
            best = &c->defs[i];
            best_len = n;
        }
    }
    return best;
}

/* Returns a malloc'd copy of v with every $name replaced; NULL after an error
 * (already recorded). Replacement text is not scanned again. */
static char *substitute(parse_ctx *c, const char *v, const char *tag, const char *attr,
                        uint32_t line, uint32_t col)
{
    size_t cap = strlen(v) + 1, len = 0;
    char *out = malloc(cap);
    if (!out) {
        oom(c);
        return NULL;
    }
    for (const char *p = v; *p;) {
        const char *piece = p;
        size_t piece_len = 1;
        if (*p == '$' && is_ident_char(p[1])) {
            define_entry *d = match_define(c, p + 1);
            if (!d) {
                size_t n = 1;
                while (is_ident_char(p[n])) ++n;
                fail(c, PN_ERROR_SCENE, line, col,
                     "undefined parameter '$%.*s' in attribute '%s' of <%s> (define it with "
                     "<default name=\"%.*s\" value=\"...\"/> or -D %.*s=...)",
                     (int)(n - 1), p + 1, attr, tag, (int)(n - 1), p + 1, (int)(n - 1), p + 1);
                free(out);
                return NULL;
            }
            piece = d->value;
            piece_len = strlen(d->value);
            p += 1 + strlen(d->name);
            d->used = true;
            if (piece_len > c->expand_cap - c->expanded) {
                fail(c, PN_ERROR_SCENE, line, col,
                     "attribute '%s' of <%s>: $%s makes the scene's substitutions exceed %zu bytes (%u times the "
                     "scene and its -D values, and 1 MiB): a chain of <default>s that multiplies its value?",
                     attr, tag, d->name, c->expand_cap, XML_EXPAND_FACTOR);
                free(out);
                return NULL;
            }
            c->expanded += piece_len;
        } else {
            ++p;
        }
        if (len + piece_len + 1 > cap) {
            while (len + piece_len + 1 > cap) cap *= 2;
            char *o = realloc(out, cap);
            if (!o) {
                free(out);
                oom(c);
                return NULL;
            }
            out = o;
        }
        memcpy(out + len, piece, piece_len);
        len += piece_len;
    }
    out[len] = '\0';
    return out;
}

static bool append_child(xml_node *parent, xml_node *child)
{
    xml_node **ch = realloc(parent->children, (parent->child_count + 1u) * sizeof *ch);
    if (!ch) return false;
    parent->children = ch;
    ch[parent->child_count++] = child;
    return true;
}

static void XMLCALL on_start(void *user, const XML_Char *tag, const XML_Char **attrs)
{
    parse_ctx *c = user;
    if (c->status != PN_OK) return;
    uint32_t line = (uint32_t)XML_GetCurrentLineNumber(c->parser);
    uint32_t col = (uint32_t)XML_GetCurrentColumnNumber(c->parser) + 1u;
    if (c->depth >= XML_MAX_DEPTH) {
        fail(c, PN_ERROR_PARSE, line, col, "elements nested deeper than %d levels", XML_MAX_DEPTH);
        return;
    }
    xml_node *n = calloc(1, sizeof *n);
    if (!n) {
        oom(c);
        return;
    }
    n->line = line;
    n->column = col;
    /* Attach first so that the tree owns n whatever fails below. */
    if (c->depth == 0) {
        c->root = n;
    } else if (!append_child(c->stack[c->depth - 1], n)) {
        free(n);
        oom(c);
        return;
    }
    c->stack[c->depth++] = n;
    n->tag = dup_str(tag);
    uint32_t count = 0;
    while (attrs[2 * count]) ++count;
    n->attrs = count ? calloc(count, sizeof *n->attrs) : NULL;
    if (!n->tag || (count && !n->attrs)) {
        oom(c);
        return;
    }
    for (uint32_t i = 0; i < count; ++i) {
        n->attrs[i].name = dup_str(attrs[2 * i]);
        if (!n->attrs[i].name) {
            oom(c);
            return;
        }
        n->attr_count = i + 1u;
        n->attrs[i].value = substitute(c, attrs[2 * i + 1], tag, attrs[2 * i], line, col);
        if (!n->attrs[i].value) return;
    }
    if (strcmp(tag, "default") == 0) {
        const char *name = xml_attr_get(n, "name"), *value = xml_attr_get(n, "value");
        if (!name || !value) {
            fail(c, PN_ERROR_SCENE, line, col, "<default> needs both 'name' and 'value' attributes");
            return;
        }
        bool ok = name[0] != '\0';
        for (const char *p = name; *p; ++p) ok = ok && is_ident_char(*p);
        if (!ok) {
            fail(c, PN_ERROR_SCENE, line, col,
                 "<default> name '%s' is not a valid parameter name ([A-Za-z0-9_]+)", name);
            return;
        }
        if (!add_define(c, name, value)) oom(c);
    }
}

static void XMLCALL on_end(void *user, const XML_Char *tag)
{
    (void)tag;
    parse_ctx *c = user;
    if (c->status != PN_OK) return;
    if (c->depth > 0) c->depth--;
}

static void XMLCALL on_text(void *user, const XML_Char *s, int len)
{
    parse_ctx *c = user;
    if (c->status != PN_OK) return;
    for (int i = 0; i < len; ++i) {
        char ch = s[i];
        if (ch != ' ' && ch != '\t' && ch != '\n' && ch != '\r') {
            const char *tag = c->depth > 0 ? c->stack[c->depth - 1]->tag : "?";
            fail(c, PN_ERROR_SCENE, (uint32_t)XML_GetCurrentLineNumber(c->parser),
                 (uint32_t)XML_GetCurrentColumnNumber(c->parser) + 1u,
                 "unexpected text inside <%s> (scene elements carry their values in attributes)",
                 tag);
            return;
        }
    }
}

pn_status xml_parse(const char *text, size_t len, const char *file, const pn_define *defines,
                    size_t define_count, xml_node **root, errbuf *err)
{
    *root = NULL;
    parse_ctx c;
    memset(&c, 0, sizeof c);
    c.file = file;
    c.err = err;
    c.status = PN_OK;
    size_t base = len;
    for (size_t i = 0; i < define_count; ++i)
        if (defines[i].value) base += strlen(defines[i].value);
    c.expand_cap = base > (SIZE_MAX - XML_EXPAND_SLACK) / XML_EXPAND_FACTOR ? SIZE_MAX
                                                                             : XML_EXPAND_FACTOR * base + XML_EXPAND_SLACK;
    c.parser = XML_ParserCreate(NULL); /* honour the encoding declaration */
    if (!c.parser) return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", file);
    for (size_t i = 0; i < define_count; ++i) {
        if (!defines[i].name || !defines[i].value) {
            XML_ParserFree(c.parser);
            free(c.defs);
            return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "define %zu has a NULL name or value", i);
        }
        for (size_t j = 0; j < i; ++j)
            if (strcmp(defines[j].name, defines[i].name) == 0) {
                XML_ParserFree(c.parser);
                for (size_t k = 0; k < c.def_count; ++k) {
                    free(c.defs[k].name);
                    free(c.defs[k].value);
                }
                free(c.defs);
                return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "%s: parameter '%s' is given twice (-D %s=%s and -D %s=%s)",
                                file, defines[i].name, defines[j].name, defines[j].value, defines[i].name,
                                defines[i].value);
            }
        if (!add_define(&c, defines[i].name, defines[i].value)) {
            c.status = pn_error(err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", file);
            break;
        }
    }
    if (c.status == PN_OK) {
        XML_SetUserData(c.parser, &c);
        XML_SetElementHandler(c.parser, on_start, on_end);
        XML_SetCharacterDataHandler(c.parser, on_text);
        /* Feed in chunks: XML_Parse takes an int length. */
        size_t off = 0;
        do {
            size_t chunk = len - off > (1u << 30) ? (1u << 30) : len - off;
            int last = off + chunk == len;
            if (XML_Parse(c.parser, text + off, (int)chunk, last) == XML_STATUS_ERROR) {
                if (c.status == PN_OK)
                    c.status = pn_error(err, PN_ERROR_PARSE, "%s:%lu:%lu: malformed XML: %s", file,
                                        (unsigned long)XML_GetCurrentLineNumber(c.parser),
                                        (unsigned long)XML_GetCurrentColumnNumber(c.parser) + 1ul,
                                        XML_ErrorString(XML_GetErrorCode(c.parser)));
                break;
            }
            off += chunk;
        } while (off < len);
        if (c.status == PN_OK && !c.root)
            c.status = pn_error(err, PN_ERROR_PARSE, "%s:1:1: malformed XML: no element found", file);
        /* the caller's parameters come first in c.defs: one the scene never names is most likely a typo */
        for (size_t i = 0; c.status == PN_OK && i < define_count; ++i)
            if (!c.defs[i].used)
                c.status = pn_error(err, PN_ERROR_INVALID_ARGUMENT,
                                    "%s: parameter '%s' (-D %s=...) is not used by the scene: it has no <default "
                                    "name=\"%s\"> and no $%s",
                                    file, c.defs[i].name, c.defs[i].name, c.defs[i].name, c.defs[i].name);
    }
    XML_ParserFree(c.parser);
    for (size_t i = 0; i < c.def_count; ++i) {
        free(c.defs[i].name);
        free(c.defs[i].value);
    }
    free(c.defs);
    if (c.status != PN_OK) {
        xml_free(c.root);
        return c.status;
    }
    *root = c.root;
    return PN_OK;
}

void xml_free(xml_node *n)
{
    if (!n) return;
    for (uint32_t i = 0; i < n->child_count; ++i) xml_free(n->children[i]);
    for (uint32_t i = 0; i < n->attr_count; ++i) {
        free(n->attrs[i].name);
        free(n->attrs[i].value);
    }
    free(n->children);
    free(n->attrs);
    free(n->tag);
    free(n);
}

const char *xml_attr_get(const xml_node *n, const char *name)
{
    for (uint32_t i = 0; i < n->attr_count; ++i)
        if (strcmp(n->attrs[i].name, name) == 0) return n->attrs[i].value;
    return NULL;
}
