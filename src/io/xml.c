/* expat -> xml_node tree, with Mitsuba's $name substitution and <default>
 * handling done as elements open, so that a <default> only affects the
 * elements after it, as in Mitsuba. An <include> is read when it opens, by
 * a nested parse that shares the definitions and the caps, and its content
 * is spliced into its place once the whole scene is read. */
#define _POSIX_C_SOURCE 200809L
#include "io/xml.h"

#include <expat.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "core/alloc.h"
#include "core/file.h"

#define XML_MAX_DEPTH 256
/* <path> elements in all: every relative file name is looked up in each. */
#define XML_MAX_PATHS 256

typedef struct define_entry {
    char *name;
    char *value;
    bool used;                 /* substituted somewhere, or named by a <default> */
} define_entry;

/* What the documents of one scene (the main one and its includes) share. */
typedef struct parse_shared {
    define_entry *defs;
    size_t def_count, def_cap;
    size_t expanded, expand_cap; /* bytes substituted for $names so far, and the most allowed */
    xml_doc *doc;              /* NULL: <include> and <path> are plain elements (xml_parse) */
    const char *main_dir;      /* the main document's folder (NULL: the working directory) */
    uint32_t include_count;
    size_t bytes_read;         /* of the main document and its includes */
} parse_shared;

typedef struct parse_ctx {
    XML_Parser parser;
    const char *file;
    const char *dir;           /* this document's folder (NULL: the working directory) */
    errbuf *err;
    pn_status status;          /* first error raised inside a handler */
    xml_node *root;
    xml_node *stack[XML_MAX_DEPTH];
    int depth;
    int depth_base;            /* elements above stack[0] (an include's ancestors) */
    int root_level;            /* the stack index of the document's root: 0, or 1 below its <include> */
    parse_shared *sh;
    const struct parse_ctx *outer; /* the including document's parse (NULL: the main document) */
    const xml_node *include;   /* the <include> that reads this document */
    int include_depth;
    bool has_identity;         /* dev, ino: the file, for include cycles */
    dev_t dev;
    ino_t ino;
} parse_ctx;

/* The most bytes $name substitutions may add over a whole document: 16
 * times the document and its -D values, and 1 MiB. A chain of <default>s,
 * each several copies of the one before, grows geometrically per link; the
 * cap turns such a scene into an error instead of gigabytes. */
#define XML_EXPAND_FACTOR 16u
#define XML_EXPAND_SLACK ((size_t)1 << 20)

/* " (included from a.xml:3)" for each include that led to c's document. */
static void include_chain(const parse_ctx *c, char *buf, size_t size)
{
    buf[0] = '\0';
    size_t len = 0;
    for (const parse_ctx *p = c; p->outer && len + 1 < size; p = p->outer)
        len += (size_t)snprintf(buf + len, size - len, " (included from %s:%u)", p->outer->file, p->include->line);
}

/* Records the first error and stops expat; later handler calls are no-ops. */
#if defined(__GNUC__)
__attribute__((format(printf, 5, 6)))
#endif
static void fail(parse_ctx *c, pn_status st, uint32_t line, uint32_t col, const char *fmt, ...)
{
    if (c->status != PN_OK) return;
    char msg[1536], chain[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    include_chain(c, chain, sizeof chain);
    c->status = pn_error(c->err, st, "%s:%u:%u: %s%s", c->file, line, col, msg, chain);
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
    for (size_t i = 0; i < c->sh->def_count; ++i)
        if (strlen(c->sh->defs[i].name) == n && memcmp(c->sh->defs[i].name, name, n) == 0) return &c->sh->defs[i];
    return NULL;
}

static bool add_define(parse_ctx *c, const char *name, const char *value)
{
    define_entry *had = lookup(c, name, strlen(name));
    if (had) { /* first definition wins: a -D overrides the scene's <default> */
        had->used = true;
        return true;
    }
    if (c->sh->def_count == c->sh->def_cap) {
        size_t cap = c->sh->def_cap ? 2 * c->sh->def_cap : 16;
        define_entry *d = mem_realloc(c->sh->defs, cap * sizeof *d);
        if (!d) return false;
        c->sh->defs = d;
        c->sh->def_cap = cap;
    }
    char *n = mem_strdup(name), *v = mem_strdup(value);
    if (!n || !v) {
        mem_free(n);
        mem_free(v);
        return false;
    }
    c->sh->defs[c->sh->def_count].name = n;
    c->sh->defs[c->sh->def_count].value = v;
    c->sh->defs[c->sh->def_count].used = false;
    c->sh->def_count++;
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
    for (size_t i = 0; i < c->sh->def_count; ++i) {
        size_t n = strlen(c->sh->defs[i].name);
        if (n > best_len && strncmp(p, c->sh->defs[i].name, n) == 0) {
            best = &c->sh->defs[i];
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
    char *out = mem_malloc(cap);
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
                mem_free(out);
                return NULL;
            }
            piece = d->value;
            piece_len = strlen(d->value);
            p += 1 + strlen(d->name);
            d->used = true;
            if (piece_len > c->sh->expand_cap - c->sh->expanded) {
                fail(c, PN_ERROR_SCENE, line, col,
                     "attribute '%s' of <%s>: $%s makes the scene's substitutions exceed %zu bytes (%u times the "
                     "scene and its -D values, and 1 MiB): a chain of <default>s that multiplies its value?",
                     attr, tag, d->name, c->sh->expand_cap, XML_EXPAND_FACTOR);
                mem_free(out);
                return NULL;
            }
            c->sh->expanded += piece_len;
        } else {
            ++p;
        }
        if (len + piece_len + 1 > cap) {
            while (len + piece_len + 1 > cap) cap *= 2;
            char *o = mem_realloc(out, cap);
            if (!o) {
                mem_free(out);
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
    xml_node **ch = mem_realloc(parent->children, (parent->child_count + 1u) * sizeof *ch);
    if (!ch) return false;
    parent->children = ch;
    ch[parent->child_count++] = child;
    return true;
}

static pn_status parse_document(parse_ctx *c, const char *text, size_t len);

/* A malloc'ed "dir/name" (dir NULL or empty: name). */
static char *join_path(const char *dir, const char *name)
{
    if (!dir || !dir[0] || name[0] == '/') return mem_strdup(name);
    return mem_join(dir, strlen(dir), '/', name);
}

/* The malloc'ed folder part of path (NULL when it has none, or out of memory). */
static char *dir_of(const char *path)
{
    const char *slash = strrchr(path, '/');
    if (!slash) return NULL;
    return mem_strndup(path, slash == path ? 1 : (size_t)(slash - path));
}

static bool push_string(char ***list, uint32_t *count, char *s)
{
    char **l = mem_realloc(*list, (*count + 1u) * sizeof *l);
    if (!l) return false;
    *list = l;
    l[(*count)++] = s;
    return true;
}

/* The first of dir/name, then each <path> folder (the latest first), then
 * the main document's folder that names an existing entry of the kind
 * wanted (a folder or a regular file); NULL if none does (*oom_out set when
 * out of memory). */
static char *find_in_paths(const parse_ctx *c, const char *name, bool folder, bool *oom_out)
{
    const xml_doc *d = c->sh->doc;
    *oom_out = false;
    for (int64_t k = -1; k <= (int64_t)d->path_count; ++k) {
        const char *dir = k < 0 ? c->dir : k < (int64_t)d->path_count ? d->paths[d->path_count - 1u - (uint32_t)k]
                                                                     : c->sh->main_dir;
        if (k == (int64_t)d->path_count && c->dir == c->sh->main_dir) break;
        char *p = join_path(dir, name);
        if (!p) {
            *oom_out = true;
            return NULL;
        }
        struct stat sb;
        if (stat(p, &sb) == 0 && (folder ? S_ISDIR(sb.st_mode) : S_ISREG(sb.st_mode))) return p;
        mem_free(p);
        if (name[0] == '/') break;
    }
    return NULL;
}

/* <path value="d"/>: records folder d for the includes and file names that
 * follow. n is at stack index c->depth - 1. */
static void read_path(parse_ctx *c, xml_node *n)
{
    int at = c->depth - 1;
    if (at != c->root_level + 1 || strcmp(c->stack[c->root_level]->tag, "scene") != 0) {
        fail(c, PN_ERROR_SCENE, n->line, n->column, "<path> must be a child of <scene>");
        return;
    }
    const char *v = xml_attr_get(n, "value");
    for (uint32_t i = 0; i < n->attr_count; ++i)
        if (strcmp(n->attrs[i].name, "value") != 0) {
            fail(c, PN_ERROR_SCENE, n->line, n->column, "unexpected attribute '%s' on <path>", n->attrs[i].name);
            return;
        }
    if (!v || !v[0]) {
        fail(c, PN_ERROR_SCENE, n->line, n->column, "<path> needs a non-empty 'value' attribute (a folder)");
        return;
    }
    xml_doc *d = c->sh->doc;
    if (d->path_count >= XML_MAX_PATHS) {
        fail(c, PN_ERROR_SCENE, n->line, n->column, "more than %d <path> elements", XML_MAX_PATHS);
        return;
    }
    bool no_mem;
    char *p = find_in_paths(c, v, true, &no_mem);
    if (no_mem) {
        oom(c);
        return;
    }
    if (!p) {
        fail(c, PN_ERROR_IO, n->line, n->column, "<path value=\"%s\">: folder not found (relative to %s)", v,
             c->dir && c->dir[0] ? c->dir : "the working directory");
        return;
    }
    if (!push_string(&d->paths, &d->path_count, p)) {
        mem_free(p);
        oom(c);
    }
}

/* <include filename="f"/>: parses f with the include node n (at stack index
 * c->depth - 1) as the parent of its root element. */
static void read_include(parse_ctx *c, xml_node *n)
{
    const char *name = xml_attr_get(n, "filename");
    for (uint32_t i = 0; i < n->attr_count; ++i)
        if (strcmp(n->attrs[i].name, "filename") != 0) {
            fail(c, PN_ERROR_SCENE, n->line, n->column, "unexpected attribute '%s' on <include>", n->attrs[i].name);
            return;
        }
    if (!name || !name[0]) {
        fail(c, PN_ERROR_SCENE, n->line, n->column, "<include> needs a non-empty 'filename' attribute");
        return;
    }
    parse_shared *sh = c->sh;
    if (c->include_depth >= XML_MAX_INCLUDE_DEPTH) {
        fail(c, PN_ERROR_SCENE, n->line, n->column,
             "<include filename=\"%s\">: includes nested deeper than %d levels", name, XML_MAX_INCLUDE_DEPTH);
        return;
    }
    if (sh->include_count >= XML_MAX_INCLUDES) {
        fail(c, PN_ERROR_SCENE, n->line, n->column, "<include filename=\"%s\">: more than %d includes in the scene",
             name, XML_MAX_INCLUDES);
        return;
    }
    sh->include_count++;
    bool no_mem;
    char *path = find_in_paths(c, name, false, &no_mem);
    if (no_mem) {
        oom(c);
        return;
    }
    if (!path) {
        fail(c, PN_ERROR_IO, n->line, n->column, "<include filename=\"%s\">: file not found (relative to %s%s)",
             name, c->dir && c->dir[0] ? c->dir : "the working directory",
             sh->doc->path_count ? " and the <path> folders" : "");
        return;
    }
    if (!push_string(&sh->doc->files, &sh->doc->file_count, path)) {
        mem_free(path);
        oom(c);
        return;
    }
    struct stat sb;
    if (stat(path, &sb) != 0) {
        fail(c, PN_ERROR_IO, n->line, n->column, "<include filename=\"%s\">: cannot read '%s'", name, path);
        return;
    }
    for (const parse_ctx *p = c; p; p = p->outer)
        if (p->has_identity && p->dev == sb.st_dev && p->ino == sb.st_ino) {
            fail(c, PN_ERROR_SCENE, n->line, n->column, "<include filename=\"%s\">: '%s' includes itself (an include cycle)",
                 name, path);
            return;
        }
    char *text = NULL;
    size_t len = 0;
    pn_status st = file_read_all(path, "included scene file", PN_MAX_SCENE_FILE_BYTES - sh->bytes_read, &text, &len,
                                 c->err);
    if (st != PN_OK) {
        char inner[sizeof c->err->msg];
        memcpy(inner, c->err->msg, sizeof inner);
        fail(c, st, n->line, n->column, "<include>: %s (the scene and its includes may hold %zu bytes in all)", inner,
             PN_MAX_SCENE_FILE_BYTES);
        return;
    }
    sh->bytes_read += len;
    size_t more = len > (SIZE_MAX - sh->expand_cap) / XML_EXPAND_FACTOR ? SIZE_MAX - sh->expand_cap
                                                                          : XML_EXPAND_FACTOR * len;
    sh->expand_cap += more;
    parse_ctx *nc = mem_calloc(1, sizeof *nc);
    char *dir = dir_of(path);
    if (!nc || (strchr(path, '/') && !dir)) {
        mem_free(nc);
        mem_free(dir);
        mem_free(text);
        oom(c);
        return;
    }
    nc->file = path;
    nc->dir = dir;
    nc->err = c->err;
    nc->status = PN_OK;
    nc->stack[0] = n;
    nc->depth = 1;
    nc->depth_base = c->depth_base + c->depth - 1;
    nc->root_level = 1;
    nc->sh = sh;
    nc->outer = c;
    nc->include = n;
    nc->include_depth = c->include_depth + 1;
    nc->has_identity = true;
    nc->dev = sb.st_dev;
    nc->ino = sb.st_ino;
    st = parse_document(nc, text, len);
    mem_free(text);
    mem_free(dir);
    mem_free(nc);
    if (st != PN_OK && c->status == PN_OK) { /* the message is the nested parse's */
        c->status = st;
        XML_StopParser(c->parser, XML_FALSE);
    }
}

static void XMLCALL on_start(void *user, const XML_Char *tag, const XML_Char **attrs)
{
    parse_ctx *c = user;
    if (c->status != PN_OK) return;
    uint32_t line = (uint32_t)XML_GetCurrentLineNumber(c->parser);
    uint32_t col = (uint32_t)XML_GetCurrentColumnNumber(c->parser) + 1u;
    if (c->depth_base + c->depth >= XML_MAX_DEPTH) {
        fail(c, PN_ERROR_PARSE, line, col, "elements nested deeper than %d levels", XML_MAX_DEPTH);
        return;
    }
    if (c->sh->doc && c->depth > 0 && c->stack[c->depth - 1] != c->include &&
        strcmp(c->stack[c->depth - 1]->tag, "include") == 0) {
        fail(c, PN_ERROR_SCENE, line, col, "<%s> cannot be inside <include>", tag);
        return;
    }
    xml_node *n = mem_calloc(1, sizeof *n);
    if (!n) {
        oom(c);
        return;
    }
    n->file = c->file;
    n->line = line;
    n->column = col;
    /* Attach first so that the tree owns n whatever fails below. */
    if (c->depth == 0) {
        c->root = n;
    } else if (!append_child(c->stack[c->depth - 1], n)) {
        mem_free(n);
        oom(c);
        return;
    }
    c->stack[c->depth++] = n;
    n->tag = mem_strdup(tag);
    uint32_t count = 0;
    while (attrs[2 * count]) ++count;
    n->attrs = count ? mem_calloc(count, sizeof *n->attrs) : NULL;
    if (!n->tag || (count && !n->attrs)) {
        oom(c);
        return;
    }
    for (uint32_t i = 0; i < count; ++i) {
        n->attrs[i].name = mem_strdup(attrs[2 * i]);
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
    } else if (c->sh->doc && strcmp(tag, "include") == 0) {
        read_include(c, n);
    } else if (c->sh->doc && strcmp(tag, "path") == 0) {
        read_path(c, n);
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

/* Runs c's expat parser over text; c->status on return. */
static pn_status parse_document(parse_ctx *c, const char *text, size_t len)
{
    /* expat allocates through the library's allocator too; NULL encoding:
     * honour the encoding declaration */
    static const XML_Memory_Handling_Suite mem = {mem_malloc, mem_realloc, mem_free};
    c->parser = XML_ParserCreate_MM(NULL, &mem, NULL);
    if (!c->parser) return c->status = pn_error(c->err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", c->file);
    XML_SetUserData(c->parser, c);
    XML_SetElementHandler(c->parser, on_start, on_end);
    XML_SetCharacterDataHandler(c->parser, on_text);
    /* Feed in chunks: XML_Parse takes an int length. */
    size_t off = 0;
    do {
        size_t chunk = len - off > (1u << 30) ? (1u << 30) : len - off;
        int last = off + chunk == len;
        if (XML_Parse(c->parser, text + off, (int)chunk, last) == XML_STATUS_ERROR) {
            if (c->status == PN_OK && XML_GetErrorCode(c->parser) == XML_ERROR_NO_MEMORY) {
                c->status = pn_error(c->err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", c->file);
            } else if (c->status == PN_OK) {
                char chain[256];
                include_chain(c, chain, sizeof chain);
                c->status = pn_error(c->err, PN_ERROR_PARSE, "%s:%lu:%lu: malformed XML: %s%s", c->file,
                                     (unsigned long)XML_GetCurrentLineNumber(c->parser),
                                     (unsigned long)XML_GetCurrentColumnNumber(c->parser) + 1ul,
                                     XML_ErrorString(XML_GetErrorCode(c->parser)), chain);
            }
            break;
        }
        off += chunk;
    } while (off < len);
    XML_ParserFree(c->parser);
    c->parser = NULL;
    return c->status;
}

static void free_shell(xml_node *n)
{
    for (uint32_t i = 0; i < n->attr_count; ++i) {
        mem_free(n->attrs[i].name);
        mem_free(n->attrs[i].value);
    }
    mem_free(n->attrs);
    mem_free(n->children);
    mem_free(n->tag);
    mem_free(n);
}

/* The elements an <include> stands for: its document's root, or the root's
 * children when it is a <scene>. */
static uint32_t included_count(const xml_node *inc)
{
    const xml_node *r = inc->children[0];
    return strcmp(r->tag, "scene") == 0 ? r->child_count : 1u;
}

/* Replaces every <include> below n by the elements it stands for, innermost
 * first; false when out of memory (the tree stays whole). */
static bool splice_includes(xml_node *n)
{
    uint32_t count = 0;
    bool any = false;
    for (uint32_t i = 0; i < n->child_count; ++i) {
        xml_node *ch = n->children[i];
        if (!splice_includes(ch)) return false;
        bool inc = strcmp(ch->tag, "include") == 0 && ch->child_count == 1;
        any = any || inc;
        count += inc ? included_count(ch) : 1u;
    }
    if (!any) return true;
    xml_node **out = count ? mem_malloc(count * sizeof *out) : NULL;
    if (count && !out) return false;
    uint32_t k = 0;
    for (uint32_t i = 0; i < n->child_count; ++i) {
        xml_node *ch = n->children[i];
        if (!(strcmp(ch->tag, "include") == 0 && ch->child_count == 1)) {
            out[k++] = ch;
            continue;
        }
        xml_node *r = ch->children[0];
        if (strcmp(r->tag, "scene") == 0) {
            for (uint32_t j = 0; j < r->child_count; ++j) out[k++] = r->children[j];
            free_shell(r);
        } else {
            out[k++] = r;
        }
        free_shell(ch);
    }
    mem_free(n->children);
    n->children = out;
    n->child_count = count;
    return true;
}

static void free_defs(parse_shared *sh)
{
    for (size_t i = 0; i < sh->def_count; ++i) {
        mem_free(sh->defs[i].name);
        mem_free(sh->defs[i].value);
    }
    mem_free(sh->defs);
}

/* xml_parse, and with doc (not NULL) xml_parse_scene's includes and paths. */
static pn_status parse_main(const char *text, size_t len, const char *file, const char *dir, const pn_define *defines,
                            size_t define_count, xml_doc *doc, xml_node **root, errbuf *err)
{
    *root = NULL;
    parse_shared sh;
    memset(&sh, 0, sizeof sh);
    sh.doc = doc;
    sh.main_dir = dir;
    sh.bytes_read = len;
    parse_ctx c;
    memset(&c, 0, sizeof c);
    c.file = file;
    c.dir = dir;
    c.err = err;
    c.status = PN_OK;
    c.sh = &sh;
    size_t base = len;
    for (size_t i = 0; i < define_count; ++i)
        if (defines[i].value) base += strlen(defines[i].value);
    sh.expand_cap = base > (SIZE_MAX - XML_EXPAND_SLACK) / XML_EXPAND_FACTOR ? SIZE_MAX
                                                                              : XML_EXPAND_FACTOR * base + XML_EXPAND_SLACK;
    for (size_t i = 0; i < define_count; ++i) {
        if (!defines[i].name || !defines[i].value) {
            free_defs(&sh);
            return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "define %zu has a NULL name or value", i);
        }
        for (size_t j = 0; j < i; ++j)
            if (strcmp(defines[j].name, defines[i].name) == 0) {
                free_defs(&sh);
                return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "%s: parameter '%s' is given twice (-D %s=%s and -D %s=%s)",
                                file, defines[i].name, defines[j].name, defines[j].value, defines[i].name,
                                defines[i].value);
            }
        if (!add_define(&c, defines[i].name, defines[i].value)) {
            free_defs(&sh);
            return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", file);
        }
    }
    struct stat sb; /* the main document's identity, for a file that includes itself ("<string>": none) */
    if (doc && file[0] != '<' && stat(file, &sb) == 0) {
        c.has_identity = true;
        c.dev = sb.st_dev;
        c.ino = sb.st_ino;
    }
    parse_document(&c, text, len);
    if (c.status == PN_OK && !c.root)
        c.status = pn_error(err, PN_ERROR_PARSE, "%s:1:1: malformed XML: no element found", file);
    /* the caller's parameters come first in the definitions: one the scene never names is most likely a typo */
    for (size_t i = 0; c.status == PN_OK && i < define_count; ++i)
        if (!sh.defs[i].used)
            c.status = pn_error(err, PN_ERROR_INVALID_ARGUMENT,
                                "%s: parameter '%s' (-D %s=...) is not used by the scene: it has no <default "
                                "name=\"%s\"> and no $%s",
                                file, sh.defs[i].name, sh.defs[i].name, sh.defs[i].name, sh.defs[i].name);
    if (c.status == PN_OK && doc && !splice_includes(c.root))
        c.status = pn_error(err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory while parsing", file);
    free_defs(&sh);
    if (c.status != PN_OK) {
        xml_free(c.root);
        return c.status;
    }
    *root = c.root;
    return PN_OK;
}

pn_status xml_parse(const char *text, size_t len, const char *file, const pn_define *defines,
                    size_t define_count, xml_node **root, errbuf *err)
{
    return parse_main(text, len, file, NULL, defines, define_count, NULL, root, err);
}

pn_status xml_parse_scene(const char *text, size_t len, const char *file, const char *dir, const pn_define *defines,
                          size_t define_count, xml_doc *doc, errbuf *err)
{
    memset(doc, 0, sizeof *doc);
    return parse_main(text, len, file, dir, defines, define_count, doc, &doc->root, err);
}

void xml_doc_free(xml_doc *doc)
{
    if (!doc) return;
    xml_free(doc->root);
    for (uint32_t i = 0; i < doc->file_count; ++i) mem_free(doc->files[i]);
    for (uint32_t i = 0; i < doc->path_count; ++i) mem_free(doc->paths[i]);
    mem_free(doc->files);
    mem_free(doc->paths);
    memset(doc, 0, sizeof *doc);
}

void xml_free(xml_node *n)
{
    if (!n) return;
    for (uint32_t i = 0; i < n->child_count; ++i) xml_free(n->children[i]);
    for (uint32_t i = 0; i < n->attr_count; ++i) {
        mem_free(n->attrs[i].name);
        mem_free(n->attrs[i].value);
    }
    mem_free(n->children);
    mem_free(n->attrs);
    mem_free(n->tag);
    mem_free(n);
}

const char *xml_attr_get(const xml_node *n, const char *name)
{
    for (uint32_t i = 0; i < n->attr_count; ++i)
        if (strcmp(n->attrs[i].name, name) == 0) return n->attrs[i].value;
    return NULL;
}
