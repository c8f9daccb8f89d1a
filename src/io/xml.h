/* A small XML element tree for the scene loader, built with expat. Only what
 * Mitsuba scene files use is kept: elements, their attributes and their
 * positions. $name references in attribute values are substituted while
 * parsing, from the caller's defines and the file's <default> elements. */
#ifndef PN_IO_XML_H
#define PN_IO_XML_H

#include <stddef.h>
#include <stdint.h>

#include "core/error.h"

typedef struct xml_attr {
    char *name;
    char *value;               /* after $name substitution */
} xml_attr;

/* One element. Expat reports positions per element only, so an attribute's
 * position is that of its element (the '<' that opens it). */
typedef struct xml_node {
    char *tag;
    uint32_t line, column;     /* 1-based */
    xml_attr *attrs;
    uint32_t attr_count;
    struct xml_node **children;
    uint32_t child_count;
} xml_node;

/* Parses text (len bytes) into a tree. `file` names the document in messages
 * ("file:line:column: ..."). $name in an attribute value is replaced by the
 * value of the longest defined name that follows the '$' (as Mitsuba, so with
 * only "mesh" defined "$mesh_2" is "<mesh>_2"); a '$' not followed by a name
 * character [A-Za-z0-9_] is kept as is. Definitions come from
 * `defines` first, then from <default name="..." value="..."/> elements in
 * document order; the first definition of a name wins, so a define overrides
 * a default. An undefined $name and text content inside an element are
 * PN_ERROR_SCENE naming the element; malformed XML and documents nested deeper
 * than 256 elements are PN_ERROR_PARSE. */
pn_status xml_parse(const char *text, size_t len, const char *file, const pn_define *defines,
                    size_t define_count, xml_node **root, errbuf *err);
void xml_free(xml_node *n);

/* The value of attribute `name` of n, or NULL. */
const char *xml_attr_get(const xml_node *n, const char *name);

#endif
