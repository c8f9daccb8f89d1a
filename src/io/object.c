/* The steps every object element goes through (io/loader_internal.h): its
 * attributes, its plugin type looked up in the family's table, its
 * properties collected, the family's build, the check that nothing is left
 * and its id registered. */
#include <stdio.h>
#include <string.h>

#include "core/alloc.h"
#include "io/loader_internal.h"

/* The error for a type that no entry of f's table names; supported: the
 * table's types. */
static pn_status type_error(loader *ld, const xml_node *n, const ld_family *f, const char *type,
                            const char *supported)
{
    if (!f->unsupported)
        return ld_fail(ld, n, PN_ERROR_UNSUPPORTED, "%s type '%s' is not supported (%s%s)", n->tag, type,
                       f->list_label, supported);
    bool known = false;
    for (const char *const *u = f->unsupported; *u; ++u) known = known || strcmp(type, *u) == 0;
    return ld_fail(ld, n, PN_ERROR_UNSUPPORTED, "%s %s type '%s' (supported: %s)", known ? "unsupported" : "unknown",
                   n->tag, type, supported);
}

pn_status ld_find_plugin(loader *ld, const xml_node *n, const ld_family *f, const xml_node **first, ld_object *o)
{
    memset(o, 0, sizeof *o);
    o->node = n;
    pn_status st = ld_object_type(ld, n, &o->type, &o->id);
    if (st != PN_OK) return st;
    if (first) {
        if (*first)
            return ld_fail(ld, n, f->repeat_status, "more than one %s (the first is at line %u)", n->tag,
                           (*first)->line);
        *first = n;
    }
    char list[256] = "";
    for (size_t i = 0; i < f->count; ++i) {
        const void *entry = (const char *)f->table + i * f->size;
        const char *name = *(const char *const *)entry;
        if (strcmp(o->type, name) == 0) {
            o->entry = entry;
            o->index = i;
        }
        ld_list_add(list, sizeof list, name);
    }
    return o->entry ? PN_OK : type_error(ld, n, f, o->type, list);
}

pn_status ld_build_object(loader *ld, const ld_family *f, const ld_object *o, void *ctx, int32_t *out)
{
    char what[64];
    snprintf(what, sizeof what, "%s %s", o->type, o->node->tag);
    props ps;
    int32_t idx = PN_NONE;
    pn_status st;
    id_entry *e = o->id ? ld_find_id(ld, o->id) : NULL;
    if (e && e->node == o->node) e->state = ID_BUILDING; /* a <ref> to it from inside is a cycle */
    if ((st = ld_collect(ld, o->node, what, &ps)) == PN_OK && (st = f->build(ld, &ps, o, ctx, &idx)) == PN_OK &&
        (st = ld_check_unused(ld, &ps)) == PN_OK && (st = ld_register_id(ld, o->node, o->id, f->cat, idx)) == PN_OK &&
        out)
        *out = idx;
    ld_props_free(&ps);
    return st;
}

pn_status ld_read_object(loader *ld, const xml_node *n, const ld_family *f, const xml_node **first, void *ctx,
                         int32_t *out)
{
    int32_t idx;
    if (ld_already_built(ld, n, &idx)) { /* through a <ref> that came first */
        if (out) *out = idx;
        return PN_OK;
    }
    ld_object o;
    pn_status st = ld_find_plugin(ld, n, f, first, &o);
    return st != PN_OK ? st : ld_build_object(ld, f, &o, ctx, out);
}

pn_status ld_copy_id(loader *ld, const ld_object *o, char **id)
{
    if (o->id && !(*id = mem_strdup(o->id))) return ld_oom(ld, o->node);
    return PN_OK;
}
