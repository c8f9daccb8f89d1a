/* Integrator readers: one per kind, the plugin type being the kind's name,
 * dispatched by read_kind. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "io/loader.h"
#include "io/loader_internal.h"

/* An <integer> within [lo, hi] into an int-sized field (*out keeps its
 * default when the property is absent). */
static pn_status get_small_int(loader *ld, props *ps, const char *name, long long lo, long long hi, int *out)
{
    long long v = *out;
    pn_status st = ld_get_int(ld, ps, name, lo, hi, &v);
    *out = (int)v;
    return st;
}

static pn_status get_count(loader *ld, props *ps, const char *name, long long lo, long long hi, uint32_t *out)
{
    long long v = *out;
    pn_status st = ld_get_int(ld, ps, name, lo, hi, &v);
    *out = (uint32_t)v;
    return st;
}

static pn_status read_path(loader *ld, props *ps, integrator *it)
{
    pn_status st;
    if ((st = get_small_int(ld, ps, "max_depth", -1, INT32_MAX, &it->max_depth)) != PN_OK ||
        (st = get_small_int(ld, ps, "rr_depth", 0, INT32_MAX, &it->rr_depth)) != PN_OK)
        return st;
    return ld_get_bool(ld, ps, "antithetic", &it->antithetic);
}

/* Sample budgets of the derivative terms and of the projection seeds. */
static pn_status read_budgets(loader *ld, props *ps, integrator *it)
{
    int64_t *spps[3] = {&it->sppc, &it->sppp, &it->sppi};
    static const char *const spp_names[3] = {"sppc", "sppp", "sppi"};
    pn_status st;
    for (int i = 0; i < 3; ++i) {
        long long v = *spps[i];
        if ((st = ld_get_int(ld, ps, spp_names[i], 0, LD_MAX_SPP, &v)) != PN_OK) return st;
        *spps[i] = v;
    }
    long long v = it->proj_seed_spp;
    if ((st = ld_get_int(ld, ps, "proj_seed_spp", 0, LD_MAX_SPP, &v)) != PN_OK) return st;
    it->proj_seed_spp = v;
    return ld_get_bool(ld, ps, "guiding_proj", &it->guiding_proj);
}

/* penumbra's settings of the guiding grid and octree and of the walks. */
static pn_status read_guiding(loader *ld, props *ps, integrator *it)
{
    static const char *const res_names[3] = {"grid_res_x", "grid_res_y", "grid_res_z"};
    pn_status st;
    for (int i = 0; i < 3; ++i) {
        if ((st = get_count(ld, ps, res_names[i], 0, 1 << 20, &it->grid_res[i])) != PN_OK) return st;
    }
    if ((st = get_count(ld, ps, "grid_spc", 1, 1 << 16, &it->grid_spc)) != PN_OK ||
        (st = ld_get_float(ld, ps, "guiding_mix", &it->guiding_mix)) != PN_OK)
        return st;
    if (!(it->guiding_mix > 0.0f && it->guiding_mix <= 1.0f))
        return ld_fail(ld, ld_find_prop(ps, "guiding_mix")->node, PN_ERROR_SCENE,
                       "guiding_mix must be in (0, 1]: a guided density needs a uniform part");
    if ((st = get_small_int(ld, ps, "proj_walk_steps", 1, 10000, &it->proj_walk_steps)) != PN_OK ||
        (st = get_count(ld, ps, "octree_leaf_spp", 1, 4096, &it->octree_leaf_spp)) != PN_OK ||
        (st = get_count(ld, ps, "guiding_reuse", 0, 1 << 20, &it->guiding_reuse)) != PN_OK ||
        (st = ld_get_float(ld, ps, "octree_point_threshold", &it->octree_point_threshold)) != PN_OK)
        return st;
    if (!(it->octree_point_threshold >= 0.0f && isfinite(it->octree_point_threshold)))
        return ld_fail(ld, ld_find_prop(ps, "octree_point_threshold")->node, PN_ERROR_SCENE,
                       "octree_point_threshold must be a finite number >= 0");
    if ((st = ld_get_float(ld, ps, "octree_grid_share", &it->octree_grid_share)) != PN_OK ||
        (st = ld_get_bool(ld, ps, "emitter_outlines", &it->emitter_outlines)) != PN_OK)
        return st;
    if (!(it->octree_grid_share >= 0.0f && it->octree_grid_share < 1.0f))
        return ld_fail(ld, ld_find_prop(ps, "octree_grid_share")->node, PN_ERROR_SCENE,
                       "octree_grid_share must be in [0, 1): the octree needs a share of the samples");
    return PN_OK;
}

/* guiding, project_seed and proj_mode: names of the lists in scene/scene.h. */
static pn_status read_modes(loader *ld, props *ps, integrator *it)
{
    const char *guiding = NULL, *seed = NULL, *pmode = NULL;
    int g = (int)it->guiding, sd = (int)it->project_seed, pm = (int)it->proj_mode;
    pn_status st;
    if ((st = ld_get_string(ld, ps, "guiding", &guiding)) != PN_OK ||
        (st = ld_get_string(ld, ps, "project_seed", &seed)) != PN_OK ||
        (st = ld_get_string(ld, ps, "proj_mode", &pmode)) != PN_OK ||
        (st = ld_enum_value(ld, ps, "guiding", guiding, guiding_mode_names, GUIDING_MODE_COUNT, &g)) != PN_OK ||
        (st = ld_enum_value(ld, ps, "project_seed", seed, proj_seed_mode_names, PROJ_SEED_MODE_COUNT, &sd)) != PN_OK ||
        (st = ld_enum_value(ld, ps, "proj_mode", pmode, proj_mode_names, PROJ_MODE_COUNT, &pm)) != PN_OK)
        return st;
    it->guiding = (guiding_mode)g;
    it->project_seed = (proj_seed_mode)sd;
    it->proj_mode = (proj_mode)pm;
    return PN_OK;
}

static pn_status read_projective(loader *ld, props *ps, integrator *it)
{
    pn_status st;
    if ((st = read_budgets(ld, ps, it)) != PN_OK || (st = read_guiding(ld, ps, it)) != PN_OK ||
        (st = read_modes(ld, ps, it)) != PN_OK)
        return st;
    /* refused here, where the scene names it, rather than at the first derivative render */
    if (it->guiding == GUIDING_OCTREE && !it->guiding_proj) {
        const prop *pr = ld_find_prop(ps, "guiding_proj");
        if (!pr) pr = ld_find_prop(ps, "guiding");
        return ld_fail(ld, pr ? pr->node : ps->owner, PN_ERROR_SCENE,
                       "guiding 'octree' is built from projected samples and needs guiding_proj = true (the uniform "
                       "grid is guiding 'grid' with guiding_proj = false)");
    }
    return PN_OK;
}

static pn_status read_prb_projective(loader *ld, props *ps, integrator *it)
{
    pn_status st = read_path(ld, ps, it);
    if (st != PN_OK) return st;
    return read_projective(ld, ps, it);
}

/* Mitsuba's direct_projective reads the path settings but always renders
 * direct light: max_depth = rr_depth = 2. */
static pn_status read_direct_projective(loader *ld, props *ps, integrator *it)
{
    pn_status st = read_path(ld, ps, it);
    if (st != PN_OK) return st;
    it->max_depth = it->rr_depth = 2;
    return read_projective(ld, ps, it);
}

static pn_status read_direct(loader *ld, props *ps, integrator *it)
{
    long long shading = -1, es = -1, bs = -1;
    pn_status st;
    if ((st = ld_get_int(ld, ps, "shading_samples", 0, LD_MAX_SPP, &shading)) != PN_OK ||
        (st = ld_get_int(ld, ps, "emitter_samples", 0, LD_MAX_SPP, &es)) != PN_OK ||
        (st = ld_get_int(ld, ps, "bsdf_samples", 0, LD_MAX_SPP, &bs)) != PN_OK)
        return st;
    /* shading_samples sets both counts that are not given themselves */
    it->emitter_samples = (uint32_t)(es >= 0 ? es : shading >= 0 ? shading : (long long)it->emitter_samples);
    it->bsdf_samples = (uint32_t)(bs >= 0 ? bs : shading >= 0 ? shading : (long long)it->bsdf_samples);
    it->max_depth = 2;
    return PN_OK;
}

/* The reader of the integrator's kind, which takes its properties into it
 * (holding the kind's defaults, integrator_set_defaults). */
static pn_status read_kind(loader *ld, props *ps, integrator *it)
{
    switch (it->kind) {
    case INTEGRATOR_PATH: return read_path(ld, ps, it);
    case INTEGRATOR_DIRECT: return read_direct(ld, ps, it);
    case INTEGRATOR_PRB_PROJECTIVE: return read_prb_projective(ld, ps, it);
    case INTEGRATOR_DIRECT_PROJECTIVE: return read_direct_projective(ld, ps, it);
    case INTEGRATOR_KIND_COUNT: break;
    }
    return ld_fail(ld, ps->owner, PN_ERROR_INTERNAL, "no reader for the %s", ps->what);
}

static pn_status build_integrator(loader *ld, props *ps, const ld_object *o, void *ctx, int32_t *idx)
{
    (void)ctx;
    integrator *it = &ld->s->integrator;
    integrator_set_defaults(it, (integrator_kind)o->index);
    *idx = 0;
    pn_status st = ld_get_bool(ld, ps, "hide_emitters", &it->hide_emitters);
    return st != PN_OK ? st : read_kind(ld, ps, it);
}

/* The plugin types are the kinds' names (scene/scene.h). */
static const ld_family integrator_family = {
    .cat = CAT_INTEGRATOR, .table = LD_TABLE(integrator_kind_names), .list_label = "",
    .repeat_status = PN_ERROR_SCENE, .build = build_integrator,
};

pn_status ld_read_integrator(loader *ld, const xml_node *n)
{
    return ld_read_object(ld, n, &integrator_family, &ld->integrator_node, NULL, NULL);
}

/* The value tag a string reads as: "true"/"false" a <boolean>, a whole
 * number an <integer>, any other number a <float>, the rest a <string>. */
static const char *option_tag(const char *v)
{
    if (!strcmp(v, "true") || !strcmp(v, "false")) return "boolean";
    double x;
    if (ld_parse_numbers(v, &x, 1) != 1) return "string";
    const char *c = v[0] == '-' || v[0] == '+' ? v + 1 : v;
    while (*c >= '0' && *c <= '9') ++c;
    return *c == '\0' ? "integer" : "float";
}

/* Whether s can stand in an XML attribute as it is (no markup characters). */
static bool attr_safe(const char *s, bool name)
{
    for (const char *c = s; *c; ++c) {
        bool word = (*c >= 'a' && *c <= 'z') || (*c >= 'A' && *c <= 'Z') || (*c >= '0' && *c <= '9') || *c == '_';
        if (name ? !word : (*c == '<' || *c == '>' || *c == '&' || *c == '"' || *c == '$' || (unsigned char)*c < 32))
            return false;
    }
    return *s != '\0';
}

pn_status scene_set_integrator_option(scene *s, const char *name, const char *value, errbuf *err)
{
    if (!attr_safe(name, true))
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "integrator option name '%s' is not a property name ([A-Za-z0-9_]+)", name);
    if (!attr_safe(value, false))
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "integrator option %s: value '%s' is empty or holds <, >, &, \" or $",
                        name, value);
    char xml[512];
    int n = snprintf(xml, sizeof xml, "<integrator type=\"%s\"><%s name=\"%s\" value=\"%s\"/></integrator>",
                     integrator_kind_names[s->integrator.kind], option_tag(value), name, value);
    if (n < 0 || (size_t)n >= sizeof xml)
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "integrator option %s: value too long", name);
    xml_node *root = NULL;
    pn_status st = xml_parse(xml, (size_t)n, "integrator option", NULL, 0, &root, err);
    if (st != PN_OK) return st;
    loader ld;
    memset(&ld, 0, sizeof ld);
    ld.s = s;
    ld.file = "integrator option";
    ld.err = err;
    ld.strict = true; /* an option the integrator does not have is an error */
    props ps;
    char what[96];
    snprintf(what, sizeof what, "%s integrator", integrator_kind_names[s->integrator.kind]);
    st = ld_collect(&ld, root, what, &ps);
    integrator it; /* byte copies both ways: the caller compares bytes to see a change */
    memcpy(&it, &s->integrator, sizeof it);
    if (st == PN_OK) st = ld_get_bool(&ld, &ps, "hide_emitters", &it.hide_emitters);
    if (st == PN_OK) st = read_kind(&ld, &ps, &it);
    if (st == PN_OK) st = ld_check_unused(&ld, &ps);
    if (st == PN_OK) memcpy(&s->integrator, &it, sizeof it);
    ld_props_free(&ps);
    xml_free(root);
    if (st != PN_OK) {
        /* the position in the made-up element means nothing to the caller */
        const char *m = strstr(err->msg, ": ");
        if (m) memmove(err->msg + strlen("integrator option"), m, strlen(m) + 1);
    }
    return st;
}
