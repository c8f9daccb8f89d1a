/* Mitsuba 3 XML scene -> scene (docs/scene-format.md lists the subset): the
 * walker over the document's top-level elements, which hands each object to
 * its family's reader (io/read_*.c; io/loader_internal.h describes how an
 * object is read), and the checks on the finished scene. */
#include "io/loader.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/file.h"
#include "io/loader_internal.h"
#include "io/xml.h"

/* Accepts "3.x.y" and "2.x[.y]" like Mitsuba 3 (older files use other property
 * names and would need Mitsuba's upgrade step). */
static pn_status check_version(loader *ld, const xml_node *root)
{
    const char *v = xml_attr_get(root, "version");
    if (!v)
        return ld_fail(ld, root, PN_ERROR_SCENE, "<scene> needs a version attribute (e.g. version=\"3.0.0\")");
    long parts[3] = {0, 0, 0};
    int count = 0;
    const char *p = v;
    bool ok = true;
    while (ok && count < 3) {
        if (!(*p >= '0' && *p <= '9')) {
            ok = false;
            break;
        }
        long x = 0;
        while (*p >= '0' && *p <= '9' && x < 100000) x = x * 10 + (*p++ - '0');
        parts[count++] = x;
        if (*p == '.') ++p;
        else break;
    }
    if (!ok || *p != '\0')
        return ld_fail(ld, root, PN_ERROR_SCENE, "invalid scene version '%s' (expected e.g. \"3.0.0\")", v);
    if (parts[0] != 2 && parts[0] != 3)
        return ld_fail(ld, root, PN_ERROR_UNSUPPORTED,
                       "scene version '%s' is not supported (Mitsuba 2.x and 3.x scenes are read)", v);
    return PN_OK;
}

/* One object element directly inside <scene>, of category cat. */
static pn_status read_top_level(loader *ld, const xml_node *c, obj_cat cat)
{
    int32_t index;
    switch (cat) {
    case CAT_SHAPE: return ld_read_shape(ld, c);
    case CAT_BSDF: return ld_read_bsdf(ld, c, &index);
    case CAT_EMITTER: return ld_read_emitter(ld, c, PN_NONE);
    case CAT_TEXTURE: return ld_read_texture(ld, c, &index);
    case CAT_SENSOR: return ld_read_sensor(ld, c);
    case CAT_INTEGRATOR: return ld_read_integrator(ld, c);
    case CAT_FILM:
    case CAT_SAMPLER:
    case CAT_RFILTER:
        /* with an id, read by each sensor (film) that references it */
        if (xml_attr_get(c, "id")) return PN_OK;
        return ld_fail(ld, c, PN_ERROR_SCENE, "<%s> must be nested in a %s, or declared with an id that one references",
                       c->tag, cat == CAT_RFILTER ? "<film>" : "<sensor>");
    case CAT_COUNT:
        break;
    }
    return ld_fail(ld, c, PN_ERROR_INTERNAL, "<%s>: no reader", c->tag);
}

static bool is_area(const xml_node *n)
{
    const char *type = xml_attr_get(n, "type");
    return type && strcmp(type, "area") == 0;
}

/* A top-level area emitter that no shape references emits nothing: Mitsuba
 * keeps it out of the scene's emitters; here it is a warning. */
static pn_status check_area_emitters(loader *ld, const xml_node *root)
{
    for (uint32_t i = 0; i < root->child_count; ++i) {
        const xml_node *c = root->children[i];
        if (strcmp(c->tag, "emitter") != 0 || !is_area(c)) continue;
        const char *id = xml_attr_get(c, "id");
        const id_entry *e = id ? ld_find_id(ld, id) : NULL;
        if (e && e->state == ID_BUILT) continue;
        pn_status st = ld_warn(ld, c, "the area emitter%s%s%s is not referenced by any shape, so it emits nothing (an area "
                                      "emitter is nested in a <shape> or named by a <ref> in one)",
                               id ? " '" : "", id ? id : "", id ? "'" : "");
        if (st != PN_OK) return st;
    }
    return PN_OK;
}

/* A top-level film, sampler or rfilter that nothing references is not
 * used: a warning, as for an area emitter. */
static pn_status check_parts(loader *ld, const xml_node *root)
{
    for (uint32_t i = 0; i < root->child_count; ++i) {
        const xml_node *c = root->children[i];
        int cat = ld_category_of(c->tag);
        if (cat != CAT_FILM && cat != CAT_SAMPLER && cat != CAT_RFILTER) continue;
        const char *id = xml_attr_get(c, "id");
        const id_entry *e = id ? ld_find_id(ld, id) : NULL;
        if (e && e->state == ID_BUILT) continue;
        pn_status st = ld_warn(ld, c, "the %s '%s' is not referenced by any %s, so it is not used", c->tag,
                               id ? id : "", cat == CAT_RFILTER ? "film" : "sensor");
        if (st != PN_OK) return st;
    }
    return PN_OK;
}

static pn_status load_root(loader *ld, const xml_node *root)
{
    if (strcmp(root->tag, "scene") != 0)
        return ld_fail(ld, root, PN_ERROR_SCENE, "the root element must be <scene>, not <%s>", root->tag);
    static const char *const allowed[] = {"version", NULL};
    pn_status st;
    if ((st = ld_check_attrs(ld, root, allowed)) != PN_OK || (st = check_version(ld, root)) != PN_OK) return st;
    sensor_set_defaults(&ld->s->sensor);
    integrator_set_defaults(&ld->s->integrator, INTEGRATOR_PATH);
    if ((st = ld_index_ids(ld, root)) != PN_OK) return st;
    for (uint32_t i = 0; i < root->child_count; ++i) {
        const xml_node *c = root->children[i];
        const char *tag = c->tag;
        if (strcmp(tag, "default") == 0 || strcmp(tag, "path") == 0) continue; /* read with the XML */
        if ((st = ld_check_unsupported_tag(ld, c)) != PN_OK) return st;
        int cat = ld_category_of(tag);
        if (cat == CAT_EMITTER && is_area(c)) continue; /* built by the shape that references it */
        if (cat >= 0) st = read_top_level(ld, c, (obj_cat)cat);
        else if (ld_is_value_tag(tag) || strcmp(tag, "transform") == 0 || strcmp(tag, "ref") == 0)
            st = ld_fail(ld, c, PN_ERROR_SCENE, "<%s> cannot appear directly in <scene>", tag);
        else
            st = ld_fail(ld, c, PN_ERROR_SCENE, "unknown element <%s> in <scene>", tag);
        if (st != PN_OK) return st;
    }
    if ((st = check_area_emitters(ld, root)) != PN_OK) return st;
    return check_parts(ld, root);
}

static bool tparam_ok(const scene *s, tparam t)
{
    return t.tex == PN_NONE || (t.tex >= 0 && (uint32_t)t.tex < s->texture_count);
}

/* Cross-reference checks on the finished scene: every index in range. */
static pn_status check_scene(loader *ld)
{
    const scene *s = ld->s;
    for (uint32_t i = 0; i < s->shape_count; ++i) {
        const shape *sh = &s->shapes[i];
        if (sh->bsdf < 0 || (uint32_t)sh->bsdf >= s->bsdf_count)
            return pn_error(ld->err, PN_ERROR_INTERNAL, "%s: shape %u has no bsdf", ld->file, i);
        if (sh->emitter != PN_NONE &&
            (sh->emitter < 0 || (uint32_t)sh->emitter >= s->emitter_count || s->emitters[sh->emitter].shape != (int32_t)i))
            return pn_error(ld->err, PN_ERROR_INTERNAL, "%s: shape %u has an invalid emitter", ld->file, i);
    }
    for (uint32_t i = 0; i < s->bsdf_count; ++i) {
        const bsdf *b = &s->bsdfs[i];
        if (!tparam_ok(s, b->reflectance) || !tparam_ok(s, b->specular_reflectance) ||
            !tparam_ok(s, b->specular_transmittance) || !tparam_ok(s, b->alpha))
            return pn_error(ld->err, PN_ERROR_INTERNAL, "%s: bsdf %u has an invalid texture", ld->file, i);
    }
    for (uint32_t i = 0; i < s->emitter_count; ++i) {
        const emitter *e = &s->emitters[i];
        bool ok = tparam_ok(s, e->radiance) && (e->tex == PN_NONE || (e->tex >= 0 && (uint32_t)e->tex < s->texture_count));
        if (e->kind == EMITTER_AREA)
            ok = ok && e->shape >= 0 && (uint32_t)e->shape < s->shape_count && s->shapes[e->shape].emitter == (int32_t)i;
        if (e->kind == EMITTER_ENVMAP) ok = ok && e->tex != PN_NONE;
        if (!ok) return pn_error(ld->err, PN_ERROR_INTERNAL, "%s: emitter %u has an invalid index", ld->file, i);
    }
    return PN_OK;
}

static pn_status load_text(scene *out, const char *text, size_t len, const char *file, const char *base_dir,
                           const scene_load_opts *opts, errbuf *err)
{
    loader ld;
    memset(&ld, 0, sizeof ld);
    ld.textures.bytes = opts->texture_bytes;
    ld.s = out;
    ld.file = file;
    ld.base_dir = base_dir;
    ld.err = err;
    ld.strict = opts->strict;
    ld.warnings = opts->warnings;
    if (ld.warnings) warnings_clear(ld.warnings);
    xml_doc doc;
    pn_status st = xml_parse_scene(text, len, file, base_dir, opts->defines, opts->define_count, &doc, err);
    ld.doc = &doc;
    if (st == PN_OK) st = load_root(&ld, doc.root);
    if (st == PN_OK) st = check_scene(&ld);
    if (st == PN_OK) {
        out->env_emitter = PN_NONE;
        for (uint32_t i = 0; i < out->emitter_count; ++i)
            if (out->emitters[i].kind == EMITTER_CONSTANT || out->emitters[i].kind == EMITTER_ENVMAP)
                out->env_emitter = (int32_t)i;
    }
    xml_doc_free(&doc);
    for (uint32_t i = 0; i < ld.id_count; ++i) mem_free(ld.ids[i].id);
    mem_free(ld.ids);
    mem_free(ld.id_slots);
    if (st != PN_OK) scene_clear(out);
    return st;
}

pn_status scene_load_xml_string_opts(scene *out, const char *xml, const char *base_dir, const scene_load_opts *opts,
                                     errbuf *err)
{
    errbuf local;
    if (!err) err = &local;
    if (!out || !xml || !opts || (opts->define_count && !opts->defines))
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "scene_load_xml_string: NULL argument");
    return load_text(out, xml, strlen(xml), "<string>", base_dir, opts, err);
}

pn_status scene_load_xml_file_opts(scene *out, const char *path, const scene_load_opts *opts, errbuf *err)
{
    errbuf local;
    if (!err) err = &local;
    if (!out || !path || !opts || (opts->define_count && !opts->defines))
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "scene_load_xml_file: NULL argument");
    char *text = NULL;
    size_t len = 0;
    pn_status st = file_read_all(path, "scene file", PN_MAX_SCENE_FILE_BYTES, &text, &len, err);
    if (st != PN_OK) return st;
    /* Relative names resolve against the scene file's folder. */
    char *dir = NULL;
    const char *slash = strrchr(path, '/');
    if (slash) {
        size_t n = slash == path ? 1 : (size_t)(slash - path);
        dir = mem_malloc(n + 1);
        if (!dir) {
            mem_free(text);
            return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", path);
        }
        memcpy(dir, path, n);
        dir[n] = '\0';
    }
    st = load_text(out, text, len, path, dir, opts, err);
    mem_free(text);
    mem_free(dir);
    if (st == PN_OK && !(out->path = mem_strdup(path))) {
        scene_clear(out);
        st = pn_error(err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", path);
    }
    return st;
}

pn_status scene_load_xml_string(scene *out, const char *xml, const char *base_dir, const pn_define *defines,
                                size_t define_count, uint64_t texture_bytes, errbuf *err)
{
    scene_load_opts o = {defines, define_count, texture_bytes, true, NULL};
    return scene_load_xml_string_opts(out, xml, base_dir, &o, err);
}

pn_status scene_load_xml_file(scene *out, const char *path, const pn_define *defines, size_t define_count,
                              uint64_t texture_bytes, errbuf *err)
{
    scene_load_opts o = {defines, define_count, texture_bytes, true, NULL};
    return scene_load_xml_file_opts(out, path, &o, err);
}
