/* A small XML element tree for the scene loader, built with expat. Only what
 * Mitsuba scene files use is kept: elements, their attributes and their
 * positions. $name references in attribute values are substituted while
 * parsing, from the caller's defines and the file's <default> elements.
 * xml_parse_scene also follows <include> and records <path>, as Mitsuba's
 * parser does while it reads (so a <default> before an <include> applies
 * inside it, and one inside applies after it). */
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
    const char *file;          /* the document it was read from, for messages */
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

/* Includes: at most XML_MAX_INCLUDE_DEPTH nested, XML_MAX_INCLUDES in all,
 * and PN_MAX_SCENE_FILE_BYTES (core/file.h) read over the scene and every
 * file it includes (a file that includes itself twice by two names would
 * otherwise grow as 2^depth). */
#define XML_MAX_INCLUDE_DEPTH 15
#define XML_MAX_INCLUDES 256

/* A scene document with its includes spliced in. */
typedef struct xml_doc {
    xml_node *root;
    char **files;              /* the included files' names (xml_node.file of their elements) */
    uint32_t file_count;
    char **paths;              /* the folders of the <path> elements, in document order */
    uint32_t path_count;
} xml_doc;

/* As xml_parse, and: <include filename="f"/> reads f, found in the
 * including file's folder (dir for the main document: NULL is the working
 * directory), then in the <path> folders declared so far (the latest first);
 * the included file's root element takes the include's place, or its
 * children if it is a <scene>. <path value="d"/>, a child of a document's
 * <scene>, names a folder (relative: to its document's folder), which must
 * exist; the element stays in the tree. An include cycle (by file identity),
 * more than XML_MAX_INCLUDE_DEPTH nested or XML_MAX_INCLUDES in all, or more
 * bytes than allowed are PN_ERROR_SCENE at the <include>; a missing file is
 * PN_ERROR_IO there. Messages about an included file's content name that
 * file and its line, followed by "(included from file:line)". *doc is
 * zeroed first; free with xml_doc_free, also on failure. */
pn_status xml_parse_scene(const char *text, size_t len, const char *file, const char *dir, const pn_define *defines,
                          size_t define_count, xml_doc *doc, errbuf *err);
void xml_doc_free(xml_doc *doc);

/* The value of attribute `name` of n, or NULL. */
const char *xml_attr_get(const xml_node *n, const char *name);

#endif
