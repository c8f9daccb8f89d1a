/* The XML loader's shared machinery, for the walker (io/loader.c) and the
 * per-family readers (io/read_*.c).
 *
 * Each object element is read in two steps: its children are first collected
 * into a property list (values parsed and checked, transforms composed, refs
 * resolved, nested objects only recorded), then the reader of its plugin
 * type takes the properties it knows, building nested objects as it takes
 * them. Whatever is left untaken is an error, so that nothing in a scene file
 * is silently ignored.
 *
 * Every object element goes through the same steps (ld_read_object in
 * io/object.c): attributes, plugin type looked up in its family's table
 * (whose names also make the list of supported types in messages), collect,
 * the family's build, the check for leftovers, id. Each family
 * (io/read_bsdf.c, ...) gives a table and a build. Where a family's plugin
 * types are its kinds (emitter, integrator), the table is the kinds' name
 * table of scene/scene.h and the build dispatches with a switch over the
 * kind; the others keep a table from type name to reader and, where the
 * family has kinds, the kind it makes (whose defaults, e.g.
 * bsdf_set_defaults, are applied before the reader runs). A new plugin of an
 * existing family is its reader and one line in that table or switch.
 *
 * Every function returning pn_status leaves "file:line:column: message" in
 * ld->err on failure. */
#ifndef PN_IO_LOADER_INTERNAL_H
#define PN_IO_LOADER_INTERNAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "core/error.h"
#include "io/xml.h"
#include "scene/scene.h"
#include "textures/texture.h"

/* Samples per pixel of the sampler and of each derivative term. */
#define LD_MAX_SPP (1ll << 20)

/* ---- object categories (the XML tags that create objects) ----------------- */
#define LD_OBJ_CATEGORIES(X)                                                    \
    X(SHAPE, "shape") X(BSDF, "bsdf") X(EMITTER, "emitter") X(TEXTURE, "texture") \
    X(SENSOR, "sensor") X(FILM, "film") X(SAMPLER, "sampler") X(RFILTER, "rfilter") \
    X(INTEGRATOR, "integrator")
#define LD_CAT_ITEM(e, s) CAT_##e,
typedef enum obj_cat { LD_OBJ_CATEGORIES(LD_CAT_ITEM) CAT_COUNT } obj_cat;
extern const char *const ld_cat_names[CAT_COUNT];

/* ---- property kinds --------------------------------------------------------- */
#define LD_PROP_KINDS(X)                                                        \
    X(INTEGER, "integer") X(FLOAT, "float") X(BOOLEAN, "boolean") X(STRING, "string") \
    X(RGB, "rgb") X(POINT, "point") X(VECTOR, "vector") X(TRANSFORM, "transform")  \
    X(OBJECT, "nested object") X(REF, "ref")
#define LD_PROP_ITEM(e, s) PROP_##e,
typedef enum prop_kind { LD_PROP_KINDS(LD_PROP_ITEM) PROP_KIND_COUNT } prop_kind;

/* One child element of an object, parsed. */
typedef struct prop {
    prop_kind kind;
    const char *name;          /* NULL for a nested object without name attribute */
    const xml_node *node;      /* the element, for positions */
    bool used;
    long long i;
    double f;
    bool b;
    const char *s;
    vec3 v;                    /* rgb, point, vector */
    mat4 m;                    /* transform */
    obj_cat cat;               /* OBJECT and REF */
    int32_t ref;               /* REF: index of the referenced object (PN_NONE: not built, see ld_collect) */
    const char *ref_id;
    const xml_node *ref_node;  /* REF: the element that declares it */
} prop;

/* The children of one object element. */
typedef struct props {
    prop *p;
    uint32_t n;
    const xml_node *owner;     /* the object element */
    char what[96];             /* "diffuse bsdf", for messages */
} props;

/* Every id of the document is indexed before anything is read (ld_index_ids),
 * so that a <ref> may name an object declared later, as in Mitsuba. */
typedef enum id_state { ID_DECLARED, ID_BUILDING, ID_BUILT } id_state;

typedef struct id_entry {
    char *id;
    obj_cat cat;
    int32_t index;             /* PN_NONE until built */
    uint32_t line;
    const xml_node *node;      /* the declaring element (NULL: registered without the index) */
    id_state state;
} id_entry;

/* The state of one load. */
typedef struct loader {
    scene *s;
    const char *file;          /* name used in messages */
    const char *base_dir;      /* relative file names resolve here (NULL: cwd) */
    const xml_doc *doc;        /* the <path> folders (NULL: none) */
    bool strict;               /* warnings are errors */
    warning_list *warnings;    /* where ld_warn puts them (NULL: strict) */
    errbuf *err;
    id_entry *ids;
    uint32_t id_count, id_cap;
    uint32_t *id_slots;        /* open-addressing index of ids by name: id index + 1, 0 empty */
    uint32_t id_slot_count;    /* a power of two, at least twice id_count (0: none yet) */
    const xml_node *sensor_node, *integrator_node, *env_node; /* the first of each, for messages */
    texture_budget textures;   /* texel memory allowed to the scene and used so far */
    const mat4 *instance_to_world; /* while an <instance> builds its shapegroup's shapes: its to_world */
} loader;

/* ---- helpers (io/props.c) ------------------------------------------------- */
/* ASCII case-insensitive equality. */
bool ld_str_ieq(const char *a, const char *b);
/* Appends item to the NUL-terminated list in buf[size], after ", " unless
 * the list is empty; truncates rather than overflows. */
void ld_list_add(char *buf, size_t size, const char *item);

/* Fails with status st and "file:line:column: message" at element n. */
#if defined(__GNUC__)
__attribute__((format(printf, 4, 5)))
#endif
pn_status ld_fail(loader *ld, const xml_node *n, pn_status st, const char *fmt, ...);
/* Puts the element's position and `what` in front of a message that a mesh
 * or image reader left in ld->err. */
pn_status ld_rewrap(loader *ld, const xml_node *n, pn_status st, const char *what);
/* A warning at element n, "file:line:column: message", kept in
 * ld->warnings; with ld->strict (or no list) it is PN_ERROR_SCENE instead. */
#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
pn_status ld_warn(loader *ld, const xml_node *n, const char *fmt, ...);
/* PN_ERROR_OUT_OF_MEMORY at n. */
pn_status ld_oom(loader *ld, const xml_node *n);

/* Checks that every attribute of n is in `allowed` (NULL-terminated). */
pn_status ld_check_attrs(loader *ld, const xml_node *n, const char *const *allowed);
/* *out gets attribute `name` of n, which must be present. */
pn_status ld_need_attr(loader *ld, const xml_node *n, const char *name, const char **out);
/* Fails if n has child elements. */
pn_status ld_no_children(loader *ld, const xml_node *n);

/* Parses up to `max` numbers separated by commas and/or whitespace, each a
 * finite float written with digits, sign, '.' and exponent only (no "nan",
 * "inf", hex). Returns the count, or -1 for a bad token or more than `max`. */
int ld_parse_numbers(const char *s, double *out, int max);
/* The single number in value v of attribute `attr` of n. */
pn_status ld_attr_number(loader *ld, const xml_node *n, const char *attr, const char *v, double *out);
/* Reads a 3-vector from value="x y z" or from x=, y=, z= attributes (each
 * defaulting to def). With allow_scalar, value="s" means (s, s, s). */
pn_status ld_read_xyz(loader *ld, const xml_node *n, float def, bool allow_scalar, vec3 *out);

/* ---- transforms (io/transform.c) ------------------------------------------ */
/* A <transform> element: its operations (translate, rotate, scale, matrix,
 * lookat) apply in document order, each left-multiplied: M = op * M. */
pn_status ld_parse_transform(loader *ld, const xml_node *n, mat4 *out);

/* ---- ids (io/props.c) ----------------------------------------------------- */
/* Indexes the id of every object element below root (a repeated id is an
 * error naming the first). */
pn_status ld_index_ids(loader *ld, const xml_node *root);
/* The entry of a declared id, or NULL. */
id_entry *ld_find_id(const loader *ld, const char *id);
/* Whether object element n was already built (through a reference that
 * came before it); *idx then gets its index. */
bool ld_already_built(const loader *ld, const xml_node *n, int32_t *idx);
/* Records id (NULL: nothing) as naming object `index` of category cat. */
pn_status ld_register_id(loader *ld, const xml_node *n, const char *id, obj_cat cat, int32_t index);
/* An object element's attributes (type, id, name only): *type (required)
 * and *id (NULL when absent; a taken id is an error). */
pn_status ld_object_type(loader *ld, const xml_node *n, const char **type, const char **id);

/* ---- tags (io/props.c) ---------------------------------------------------- */
/* The category whose tag is `tag`, or -1. */
int ld_category_of(const char *tag);
/* Fails on tags of Mitsuba 3 that are outside penumbra's subset. */
pn_status ld_check_unsupported_tag(loader *ld, const xml_node *n);
/* Whether tag is a value property (integer, float, ..., spectrum). */
bool ld_is_value_tag(const char *tag);

/* ---- property lists (io/props.c) ------------------------------------------ */
/* Collects the children of `owner` (an object element described by `what`,
 * e.g. "diffuse bsdf") into ps; free with ld_props_free, also on failure.
 * A <ref> to a bsdf or texture not built yet builds it (a reference back to
 * an object being built is a cycle, an error); a ref to anything else not
 * built yet has ref PN_NONE (an area emitter is built by the shape that
 * takes it). */
pn_status ld_collect(loader *ld, const xml_node *owner, const char *what, props *ps);
void ld_props_free(props *ps);
/* The property called name, or NULL (does not mark it used). */
prop *ld_find_prop(props *ps, const char *name);
bool ld_has_prop(props *ps, const char *name);
/* "property 'x' of the <what> must be <expected>, not ..." at p. */
pn_status ld_kind_error(loader *ld, const props *ps, const prop *p, const char *expected);

/* The getters mark the property used and leave *out unchanged when it is
 * absent, so the caller sets the default first. A property of the wrong
 * kind is an error. */
pn_status ld_get_float(loader *ld, props *ps, const char *name, float *out); /* float or integer */
/* An integer within [lo, hi]. */
pn_status ld_get_int(loader *ld, props *ps, const char *name, long long lo, long long hi, long long *out);
pn_status ld_get_bool(loader *ld, props *ps, const char *name, bool *out);
pn_status ld_get_string(loader *ld, props *ps, const char *name, const char **out);
pn_status ld_get_color(loader *ld, props *ps, const char *name, vec3 *out); /* rgb, float or integer */
/* kind: PROP_POINT or PROP_VECTOR. */
pn_status ld_get_vec(loader *ld, props *ps, const char *name, prop_kind kind, vec3 *out);
pn_status ld_get_transform(loader *ld, props *ps, const char *name, mat4 *out);
/* A field of view as Mitsuba's sensors take it: `fov` (degrees, in (0, 180))
 * along `fov_axis` (x; y, diagonal, smaller, larger), or `focal_length`
 * (50mm, 35 mm film equivalent, diagonal) when fov is absent. *fov_axis
 * receives 'x', 'y', 'd', 's' or 'l'. */
pn_status ld_get_fov(loader *ld, props *ps, float *fov, char *fov_axis);
/* The required <string name="filename">, resolved against ld->base_dir into
 * a malloc'ed path. */
pn_status ld_get_filename(loader *ld, props *ps, char **out);
/* The string value s of property `name` (taken with ld_get_string; NULL:
 * absent, *out kept) as an index into names[count], a mode list of
 * scene/scene.h. An unknown value is an error that lists the valid ones. */
pn_status ld_enum_value(loader *ld, props *ps, const char *name, const char *s, const char *const *names,
                        int count, int *out);

/* Finds the nested objects and refs of a category: returns their count, the
 * first two in *a and *b, and marks them used. */
uint32_t ld_take_objects(props *ps, obj_cat cat, prop **a, prop **b);
/* Takes the single nested object of a category, or the element that
 * declares the object a <ref> names (none: *node = NULL); a second one is
 * an error. */
pn_status ld_take_nested(loader *ld, props *ps, obj_cat cat, const xml_node **node);
/* Fails on the first nested object or <ref> that no reader took; a value
 * property no getter took is a warning (ld_warn), as penumbra reads the
 * properties it renders with and Mitsuba's plugins take others (the
 * perspective sensor's focus_distance, ...). Marks them used, so each is
 * reported once. */
pn_status ld_check_unused(loader *ld, props *ps);

/* ---- reading one object element (io/object.c) ------------------------------ */
/* An object element whose plugin type has been found in its family's table. */
typedef struct ld_object {
    const xml_node *node;
    const char *type, *id;     /* id: NULL when absent */
    const void *entry;         /* the type's entry in the family's table */
    size_t index;              /* and its index there */
} ld_object;

/* A family's part of reading object o: takes the properties it knows from
 * ps, building nested objects as it takes them, adds the object to the scene
 * and sets *idx, the index its id names. ctx: what the family's reader
 * passed to ld_read_object. */
typedef pn_status (*ld_build)(loader *ld, props *ps, const ld_object *o, void *ctx, int32_t *idx);

/* A family of plugins (the element tag names it: bsdf, shape, ...). */
typedef struct ld_family {
    obj_cat cat;               /* ids are registered in this category */
    /* The plugin types: `count` entries of `size` bytes (LD_TABLE), each
     * beginning with its type name (a const char *): a struct with the name
     * as first member, or the name alone (a kind name table of scene.h). */
    const void *table;
    size_t count, size;
    /* An unknown type is "unknown <tag> type 'x' (supported: ...)", or
     * "unsupported ..." for the Mitsuba 3 types in this NULL-terminated list;
     * with unsupported NULL it is "<tag> type 'x' is not supported
     * (<list_label><supported types>)". */
    const char *const *unsupported;
    const char *list_label;
    /* The status of "more than one <tag>" (see ld_find_plugin's first). */
    pn_status repeat_status;
    ld_build build;
} ld_family;

/* The table, count and entry size of an ld_family from a static array. */
#define LD_TABLE(t) (t), sizeof(t) / sizeof((t)[0]), sizeof((t)[0])

/* Reads n's attributes (ld_object_type) and finds its type in f's table. first: NULL, or where the
 * first element of a category that may appear once is kept (a second one is
 * an error, checked before the type is looked up). */
pn_status ld_find_plugin(loader *ld, const xml_node *n, const ld_family *f, const xml_node **first, ld_object *o);
/* Collects o's properties (described as "<type> <tag>", e.g. "diffuse
 * bsdf"), runs f->build, checks that nothing is left untaken (a build that
 * must report leftovers before its later errors calls ld_check_unused
 * itself) and registers o's id. *out (out may be NULL) gets the object's
 * index on success. */
pn_status ld_build_object(loader *ld, const ld_family *f, const ld_object *o, void *ctx, int32_t *out);
/* ld_find_plugin, then ld_build_object. */
pn_status ld_read_object(loader *ld, const xml_node *n, const ld_family *f, const xml_node **first, void *ctx,
                         int32_t *out);
/* *id gets a malloc'ed copy of o's id, if it has one. */
pn_status ld_copy_id(loader *ld, const ld_object *o, char **id);

/* ---- the families' readers (io/read_*.c) ---------------------------------- */
/* A <texture> element; *out gets its index in ld->s->textures. */
pn_status ld_read_texture(loader *ld, const xml_node *n, int32_t *out);
/* A possibly textured parameter: <float>, <rgb>, a nested <texture> or a
 * <ref> to one (io/read_texture.c). */
pn_status ld_get_tparam(loader *ld, props *ps, const char *name, tparam *out);
/* A <bsdf> element; *out gets its index in ld->s->bsdfs. */
pn_status ld_read_bsdf(loader *ld, const xml_node *n, int32_t *out);
/* An <emitter> element; shape_idx: the shape an area emitter is nested in,
 * or PN_NONE at the top level. */
pn_status ld_read_emitter(loader *ld, const xml_node *n, int32_t shape_idx);
/* A <shape> element with its nested bsdf and emitter. */
pn_status ld_read_shape(loader *ld, const xml_node *n);
/* The <sensor> element with its nested film, rfilter and sampler. */
pn_status ld_read_sensor(loader *ld, const xml_node *n);
/* The <integrator> element. */
pn_status ld_read_integrator(loader *ld, const xml_node *n);

#endif
