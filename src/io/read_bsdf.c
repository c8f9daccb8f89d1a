/* BSDF readers: one per plugin type, registered in bsdf_readers; twosided
 * wraps the single nested bsdf. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bsdfs/bsdf.h"
#include "core/alloc.h"
#include "io/loader_internal.h"

/* ---- shared property readers ---------------------------------------------- */
typedef struct ior_entry {
    const char *name;
    float value;
} ior_entry;

/* Mitsuba's table of indices of refraction (Hecht, Optics; ~589 nm). */
static const ior_entry ior_table[] = {
    {"vacuum", 1.0f}, {"helium", 1.000036f}, {"hydrogen", 1.000132f}, {"air", 1.000277f},
    {"carbon dioxide", 1.00045f}, {"water", 1.3330f}, {"acetone", 1.36f}, {"ethanol", 1.361f},
    {"carbon tetrachloride", 1.461f}, {"glycerol", 1.4729f}, {"benzene", 1.501f},
    {"silicone oil", 1.52045f}, {"bromine", 1.661f}, {"water ice", 1.31f},
    {"fused quartz", 1.458f}, {"pyrex", 1.470f}, {"acrylic glass", 1.49f},
    {"polypropylene", 1.49f}, {"bk7", 1.5046f}, {"sodium chloride", 1.544f}, {"amber", 1.55f},
    {"pet", 1.5750f}, {"diamond", 2.419f},
};

/* RGB fits of measured complex indices of refraction (eta, k). */
typedef struct metal_entry {
    const char *name;
    float eta[3], k[3];
} metal_entry;
static const metal_entry metal_table[] = {
    {"Au", {0.143119f, 0.374957f, 1.44248f}, {3.98316f, 2.38572f, 1.60322f}},
    {"Ag", {0.155265f, 0.116723f, 0.138342f}, {4.82835f, 3.12225f, 2.14696f}},
    {"Al", {1.65746f, 0.880369f, 0.521229f}, {9.22387f, 6.26952f, 4.837f}},
    {"Cu", {0.200438f, 0.924033f, 1.10221f}, {3.91295f, 2.45285f, 2.14219f}},
    {"Cr", {4.36968f, 2.9167f, 1.6547f}, {5.20643f, 4.23136f, 3.75495f}},
};

/* An index of refraction given as a number or a material name. */
static pn_status get_ior(loader *ld, props *ps, const char *name, float *out)
{
    prop *p = ld_find_prop(ps, name);
    if (!p) return PN_OK;
    if (p->kind != PROP_STRING) {
        pn_status st = ld_get_float(ld, ps, name, out);
        if (st != PN_OK) return st;
    } else {
        p->used = true;
        bool found = false;
        for (size_t i = 0; i < sizeof ior_table / sizeof ior_table[0] && !found; ++i)
            if (ld_str_ieq(p->s, ior_table[i].name)) {
                *out = ior_table[i].value;
                found = true;
            }
        if (!found) {
            char list[1024];
            size_t len = 0;
            list[0] = '\0';
            for (size_t i = 0; i < sizeof ior_table / sizeof ior_table[0]; ++i)
                len += (size_t)snprintf(list + len, sizeof list - len, "%s%s", i ? ", " : "",
                                        ior_table[i].name);
            return ld_fail(ld, p->node, PN_ERROR_SCENE, "unknown %s '%s' of the %s; known materials: %s", name,
                           p->s, ps->what, list);
        }
    }
    if (!(*out > 0.0f))
        return ld_fail(ld, p->node, PN_ERROR_SCENE, "%s of the %s must be positive", name, ps->what);
    return PN_OK;
}

/* Conductor IOR: material name, or eta and k (Mitsuba: eta defaults to 0 and
 * k to 1 once either is given; neither with material "none" is the perfect
 * mirror, flagged by eta = k = 0). */
static pn_status get_conductor_ior(loader *ld, props *ps, bsdf *b)
{
    const char *material = NULL;
    pn_status st = ld_get_string(ld, ps, "material", &material);
    if (st != PN_OK) return st;
    bool has_eta = ld_has_prop(ps, "eta"), has_k = ld_has_prop(ps, "k");
    if (has_eta || has_k) {
        if (material && strcmp(material, "none") != 0)
            return ld_fail(ld, ld_find_prop(ps, "material")->node, PN_ERROR_SCENE,
                           "the %s takes either (eta, k) or a material, not both", ps->what);
        b->eta = v3s(0.0f);
        b->k = v3s(1.0f);
        if ((st = ld_get_color(ld, ps, "eta", &b->eta)) != PN_OK || (st = ld_get_color(ld, ps, "k", &b->k)) != PN_OK)
            return st;
        return PN_OK;
    }
    if (!material || strcmp(material, "none") == 0) {
        b->eta = b->k = v3s(0.0f);
        return PN_OK;
    }
    for (size_t i = 0; i < sizeof metal_table / sizeof metal_table[0]; ++i)
        if (strcmp(material, metal_table[i].name) == 0) {
            const metal_entry *m = &metal_table[i];
            b->eta = v3(m->eta[0], m->eta[1], m->eta[2]);
            b->k = v3(m->k[0], m->k[1], m->k[2]);
            return PN_OK;
        }
    char list[256];
    size_t len = (size_t)snprintf(list, sizeof list, "none");
    for (size_t i = 0; i < sizeof metal_table / sizeof metal_table[0]; ++i)
        len += (size_t)snprintf(list + len, sizeof list - len, ", %s", metal_table[i].name);
    return ld_fail(ld, ld_find_prop(ps, "material")->node, PN_ERROR_SCENE,
                   "unknown conductor material '%s' of the %s; known materials: %s (or give eta and k)",
                   material, ps->what, list);
}

/* distribution, alpha (or alpha_u = alpha_v), sample_visible. */
static pn_status get_microfacet(loader *ld, props *ps, bsdf *b)
{
    const char *dist = NULL;
    pn_status st = ld_get_string(ld, ps, "distribution", &dist);
    if (st != PN_OK) return st;
    if (dist) {
        if (strcmp(dist, "beckmann") == 0) b->distribution = MICROFACET_BECKMANN;
        else if (strcmp(dist, "ggx") == 0) b->distribution = MICROFACET_GGX;
        else
            return ld_fail(ld, ld_find_prop(ps, "distribution")->node, PN_ERROR_SCENE,
                           "invalid distribution '%s' of the %s (beckmann or ggx)", dist, ps->what);
    }
    if ((st = ld_get_bool(ld, ps, "sample_visible", &b->sample_visible)) != PN_OK) return st;
    prop *pu = ld_find_prop(ps, "alpha_u"), *pv = ld_find_prop(ps, "alpha_v");
    if (pu || pv) {
        prop *pa = ld_find_prop(ps, "alpha");
        if (pa)
            return ld_fail(ld, pa->node, PN_ERROR_SCENE, "the %s takes either alpha or alpha_u/alpha_v, not both",
                           ps->what);
        if (!pu || !pv)
            return ld_fail(ld, (pu ? pu : pv)->node, PN_ERROR_SCENE,
                           "the %s needs both alpha_u and alpha_v", ps->what);
        tparam u = b->alpha, v = b->alpha;
        if ((st = ld_get_tparam(ld, ps, "alpha_u", &u)) != PN_OK ||
            (st = ld_get_tparam(ld, ps, "alpha_v", &v)) != PN_OK)
            return st;
        if (b->kind == BSDF_ROUGHCONDUCTOR) {
            /* anisotropic (as in Mitsuba, even when the two are equal: the parameters are alpha_u and alpha_v) */
            if (v.tex == PN_NONE && !(v.value.x >= 0.0f))
                return ld_fail(ld, pv->node, PN_ERROR_SCENE, "roughness of the %s must be >= 0", ps->what);
            b->alpha_v = v;
            b->anisotropic = true;
        } else if (u.tex != v.tex || u.value.x != v.value.x) {
            return ld_fail(ld, pv->node, PN_ERROR_UNSUPPORTED,
                           "anisotropic roughness (alpha_u != alpha_v) in the %s is not supported", ps->what);
        }
        b->alpha = u;
    } else if ((st = ld_get_tparam(ld, ps, "alpha", &b->alpha)) != PN_OK) {
        return st;
    }
    if (b->alpha.tex == PN_NONE && !(b->alpha.value.x >= 0.0f))
        return ld_fail(ld, ld_find_prop(ps, pu ? "alpha_u" : "alpha")->node, PN_ERROR_SCENE,
                       "roughness of the %s must be >= 0", ps->what);
    return PN_OK;
}

static pn_status get_dielectric_iors(loader *ld, props *ps, bsdf *b)
{
    pn_status st;
    if ((st = get_ior(ld, ps, "int_ior", &b->int_ior)) != PN_OK ||
        (st = get_ior(ld, ps, "ext_ior", &b->ext_ior)) != PN_OK)
        return st;
    return PN_OK;
}

/* ---- one reader per plugin type -------------------------------------------- */
/* A bsdf reader takes its properties into b, which holds its kind's defaults. */
typedef pn_status (*bsdf_reader)(loader *ld, props *ps, bsdf *b);

static pn_status read_diffuse(loader *ld, props *ps, bsdf *b)
{
    return ld_get_tparam(ld, ps, "reflectance", &b->reflectance);
}

static pn_status read_conductor(loader *ld, props *ps, bsdf *b)
{
    pn_status st = get_conductor_ior(ld, ps, b);
    if (st != PN_OK) return st;
    return ld_get_tparam(ld, ps, "specular_reflectance", &b->specular_reflectance);
}

static pn_status read_dielectric(loader *ld, props *ps, bsdf *b)
{
    pn_status st;
    if ((st = get_dielectric_iors(ld, ps, b)) != PN_OK ||
        (st = ld_get_tparam(ld, ps, "specular_reflectance", &b->specular_reflectance)) != PN_OK)
        return st;
    return ld_get_tparam(ld, ps, "specular_transmittance", &b->specular_transmittance);
}

static pn_status read_plastic(loader *ld, props *ps, bsdf *b)
{
    pn_status st;
    if ((st = get_dielectric_iors(ld, ps, b)) != PN_OK ||
        (st = ld_get_tparam(ld, ps, "diffuse_reflectance", &b->reflectance)) != PN_OK ||
        (st = ld_get_tparam(ld, ps, "specular_reflectance", &b->specular_reflectance)) != PN_OK)
        return st;
    return ld_get_bool(ld, ps, "nonlinear", &b->nonlinear);
}

/* roughplastic: plastic's properties and the microfacet ones (read first);
 * alpha a number (the coating's tables depend on it), the IORs distinct. */
static pn_status read_roughplastic(loader *ld, props *ps, bsdf *b)
{
    pn_status st = read_plastic(ld, ps, b);
    if (st != PN_OK) return st;
    if (b->alpha.tex != PN_NONE)
        return ld_fail(ld, ld_find_prop(ps, "alpha")->node, PN_ERROR_UNSUPPORTED,
                       "a textured alpha of the %s is not supported (Mitsuba takes a number)", ps->what);
    if (b->int_ior == b->ext_ior)
        return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "the interior and exterior indices of refraction of the %s "
                       "must differ", ps->what);
    bsdf_precompute(b);
    return PN_OK;
}

/* Nesting depth of blendbsdfs and masks at bsdf i (0 for any other kind). */
static int blend_depth(const scene *s, int32_t i, int guard)
{
    const bsdf *b = &s->bsdfs[i];
    if ((b->kind != BSDF_BLENDBSDF && b->kind != BSDF_MASK) || guard > PN_MAX_BSDF_NESTING) return 0;
    int d0 = blend_depth(s, b->nested[0], guard + 1);
    int d1 = b->kind == BSDF_BLENDBSDF ? blend_depth(s, b->nested[1], guard + 1) : 0;
    return 1 + (d0 > d1 ? d0 : d1);
}

/* Takes the nested or referenced bsdf of prop p into *out. */
static pn_status nested_bsdf(loader *ld, props *ps, prop *p, int32_t *out)
{
    if (p->kind != PROP_REF) return ld_read_bsdf(ld, p->node, out);
    *out = p->ref;
    if (*out < 0) return ld_fail(ld, p->node, PN_ERROR_SCENE, "the %s refers to a bsdf that is not built", ps->what);
    return PN_OK;
}

static pn_status check_nesting(loader *ld, props *ps, const bsdf *b)
{
    int depth = 1;
    for (int k = 0; k < 2; ++k) {
        if (b->nested[k] < 0) continue;
        int d = 1 + blend_depth(ld->s, b->nested[k], 0);
        depth = d > depth ? d : depth;
    }
    if (depth > PN_MAX_BSDF_NESTING)
        return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "blendbsdfs and masks nested %d deep (at most %d)", depth,
                       PN_MAX_BSDF_NESTING);
    for (int k = 0; k < 2; ++k) {
        if (b->nested[k] < 0) continue;
        const bsdf *n = &ld->s->bsdfs[b->nested[k]];
        if (bsdf_tree_has(ld->s, n, BSDF_NORMALMAP) || bsdf_tree_has(ld->s, n, BSDF_BUMPMAP))
            return ld_fail(ld, ps->owner, PN_ERROR_UNSUPPORTED,
                           "a normalmap or bumpmap nested in the %s is not supported (it must be the bsdf the "
                           "shape holds, possibly twosided)",
                           ps->what);
    }
    return PN_OK;
}

/* mask: opacity (float or texture, 0.5) and exactly one nested or
 * referenced bsdf. */
static pn_status read_mask(loader *ld, props *ps, bsdf *b)
{
    pn_status st = ld_get_tparam(ld, ps, "opacity", &b->weight);
    if (st != PN_OK) return st;
    prop *a, *c;
    uint32_t count = ld_take_objects(ps, CAT_BSDF, &a, &c);
    if (count != 1)
        return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "the %s needs exactly one nested bsdf (it has %u)", ps->what,
                       count);
    if ((st = nested_bsdf(ld, ps, a, &b->nested[0])) != PN_OK) return st;
    return check_nesting(ld, ps, b);
}

/* The nested bsdf of a normalmap or bumpmap: a perturbed frame is built
 * for the bsdf a shape holds, so the nested one may not perturb again, and
 * its value must not depend on the frame's tangent (anisotropic
 * roughconductors: the perturbed tangent is not differentiated). */
static pn_status perturbed_nested(loader *ld, props *ps, bsdf *b)
{
    prop *a, *c;
    uint32_t count = ld_take_objects(ps, CAT_BSDF, &a, &c);
    if (count != 1)
        return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "the %s needs exactly one nested bsdf (it has %u)", ps->what,
                       count);
    pn_status st = nested_bsdf(ld, ps, a, &b->nested[0]);
    if (st != PN_OK) return st;
    const bsdf *n = &ld->s->bsdfs[b->nested[0]];
    if (bsdf_tree_has(ld->s, n, BSDF_NORMALMAP) || bsdf_tree_has(ld->s, n, BSDF_BUMPMAP))
        return ld_fail(ld, a->node, PN_ERROR_UNSUPPORTED,
                       "a normalmap or bumpmap nested in the %s is not supported (one perturbed frame per surface)",
                       ps->what);
    if (1 + blend_depth(ld->s, b->nested[0], 0) > PN_MAX_BSDF_NESTING)
        return ld_fail(ld, a->node, PN_ERROR_SCENE, "blendbsdfs and masks nested %d deep under the %s (at most %d)",
                       blend_depth(ld->s, b->nested[0], 0), ps->what, PN_MAX_BSDF_NESTING - 1);
    if (n->kind == BSDF_ROUGHCONDUCTOR && n->anisotropic)
        return ld_fail(ld, a->node, PN_ERROR_UNSUPPORTED,
                       "an anisotropic bsdf nested in the %s is not supported (its perturbed tangent frame)",
                       ps->what);
    if ((st = ld_get_bool(ld, ps, "flip_invalid_normals", &b->flip_invalid_normals)) != PN_OK) return st;
    return ld_get_bool(ld, ps, "use_shadowing_function", &b->shadowing);
}

/* normalmap: the texture `normalmap` (RGB, (n + 1) / 2 in the unperturbed
 * shading frame; Mitsuba requires it) and one nested bsdf. */
static pn_status read_normalmap(loader *ld, props *ps, bsdf *b)
{
    if (!ld_has_prop(ps, "normalmap"))
        return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "the %s needs a texture named normalmap", ps->what);
    pn_status st = ld_get_tparam(ld, ps, "normalmap", &b->shading);
    if (st != PN_OK) return st;
    return perturbed_nested(ld, ps, b);
}

/* bumpmap: one nested texture (the height, its luminance; a bitmap or
 * checkerboard), `scale` (1) and one nested bsdf. */
static pn_status read_bumpmap(loader *ld, props *ps, bsdf *b)
{
    prop *a, *c;
    uint32_t count = ld_take_objects(ps, CAT_TEXTURE, &a, &c);
    if (count != 1)
        return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "the %s needs exactly one nested texture (it has %u)",
                       ps->what, count);
    pn_status st;
    if (a->kind == PROP_REF) {
        b->shading.tex = a->ref;
        if (a->ref < 0) return ld_fail(ld, a->node, PN_ERROR_SCENE, "the %s refers to a texture that is not built", ps->what);
    } else if ((st = ld_read_texture(ld, a->node, &b->shading.tex)) != PN_OK) {
        return st;
    }
    if (ld->s->textures[b->shading.tex].source != TEX_SOURCE_TEXELS)
        return ld_fail(ld, a->node, PN_ERROR_UNSUPPORTED, "the %s's height must be a bitmap or checkerboard", ps->what);
    b->shading.value = v3s(1.0f);
    if ((st = ld_get_float(ld, ps, "scale", &b->bump_scale)) != PN_OK) return st;
    return perturbed_nested(ld, ps, b);
}

/* blendbsdf: a weight (float or texture, required as in Mitsuba) and
 * exactly two nested or referenced bsdfs, shared with their other users. */
static pn_status read_blendbsdf(loader *ld, props *ps, bsdf *b)
{
    if (!ld_has_prop(ps, "weight"))
        return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "the %s needs a weight (a float or a texture)", ps->what);
    pn_status st = ld_get_tparam(ld, ps, "weight", &b->weight);
    if (st != PN_OK) return st;
    prop *a, *c;
    uint32_t count = ld_take_objects(ps, CAT_BSDF, &a, &c);
    if (count != 2)
        return ld_fail(ld, ps->owner, PN_ERROR_SCENE,
                       "the %s needs exactly two nested bsdfs (it has %u)", ps->what, count);
    if ((st = nested_bsdf(ld, ps, a, &b->nested[0])) != PN_OK || (st = nested_bsdf(ld, ps, c, &b->nested[1])) != PN_OK)
        return st;
    return check_nesting(ld, ps, b);
}

/* twosided: the single nested (or referenced) bsdf becomes two-sided and
 * takes the wrapper's id (*idx: the inner bsdf). A referenced bsdf is copied
 * so that other users of it stay one-sided. */
static pn_status read_twosided(loader *ld, props *ps, const ld_object *o, int32_t *idx)
{
    prop *a, *b;
    uint32_t count = ld_take_objects(ps, CAT_BSDF, &a, &b);
    if (count == 0) return ld_fail(ld, o->node, PN_ERROR_SCENE, "a twosided bsdf needs one nested bsdf");
    if (count > 1)
        return ld_fail(ld, b->node, PN_ERROR_UNSUPPORTED,
                       "twosided with different front and back bsdfs is not supported");
    pn_status st = ld_check_unused(ld, ps);
    if (st != PN_OK) return st;
    int32_t inner;
    if (a->kind == PROP_REF) {
        int32_t copy = scene_add_bsdf(ld->s);
        if (copy < 0) return ld_oom(ld, o->node);
        ld->s->bsdfs[copy] = ld->s->bsdfs[a->ref];
        ld->s->bsdfs[copy].id = NULL;
        inner = copy;
    } else if ((st = ld_read_bsdf(ld, a->node, &inner)) != PN_OK) {
        return st;
    }
    bsdf *bs = &ld->s->bsdfs[inner];
    bs->twosided = true;
    if (o->id) {
        mem_free(bs->id);
        bs->id = NULL;
        if ((st = ld_copy_id(ld, o, &bs->id)) != PN_OK) return st;
    }
    *idx = inner;
    return PN_OK;
}

/* Plugin type -> reader, the kind whose defaults (bsdf_set_defaults) the
 * reader starts from, and whether the microfacet properties come first. */
static const struct bsdf_entry {
    const char *type;
    bsdf_kind kind;
    bool rough;
    bsdf_reader read; /* NULL: twosided, a wrapper (read_twosided) */
} bsdf_readers[] = {
    {"diffuse", BSDF_DIFFUSE, false, read_diffuse},
    {"conductor", BSDF_CONDUCTOR, false, read_conductor},
    {"roughconductor", BSDF_ROUGHCONDUCTOR, true, read_conductor},
    {"dielectric", BSDF_DIELECTRIC, false, read_dielectric},
    {"roughdielectric", BSDF_ROUGHDIELECTRIC, true, read_dielectric},
    {"thindielectric", BSDF_THINDIELECTRIC, false, read_dielectric},
    {"plastic", BSDF_PLASTIC, false, read_plastic},
    {"roughplastic", BSDF_ROUGHPLASTIC, true, read_roughplastic},
    {"blendbsdf", BSDF_BLENDBSDF, false, read_blendbsdf},
    {"mask", BSDF_MASK, false, read_mask},
    {"normalmap", BSDF_NORMALMAP, false, read_normalmap},
    {"bumpmap", BSDF_BUMPMAP, false, read_bumpmap},
    {"twosided", BSDF_DIFFUSE, false, NULL}, /* kind unused: the nested bsdf has its own */
};

/* Mitsuba 3 bsdfs outside the subset. */
static const char *const unsupported_bsdfs[] = {"principled",
                                                "principledthin", "null", "measured", "polarizer",
                                                "retarder", "pplastic", "hair", "circular", NULL};

/* ---- the family ---------------------------------------------------------------- */
static pn_status build_bsdf(loader *ld, props *ps, const ld_object *o, void *ctx, int32_t *idx)
{
    (void)ctx;
    const struct bsdf_entry *e = o->entry;
    if (!e->read) return read_twosided(ld, ps, o, idx);
    bsdf b;
    memset(&b, 0, sizeof b);
    bsdf_set_defaults(&b, e->kind);
    pn_status st;
    if ((e->rough && (st = get_microfacet(ld, ps, &b)) != PN_OK) || (st = e->read(ld, ps, &b)) != PN_OK ||
        (st = ld_check_unused(ld, ps)) != PN_OK || (st = ld_copy_id(ld, o, &b.id)) != PN_OK)
        return st;
    *idx = scene_add_bsdf(ld->s);
    if (*idx < 0) {
        mem_free(b.id);
        return ld_oom(ld, o->node);
    }
    ld->s->bsdfs[*idx] = b;
    return PN_OK;
}

static const ld_family bsdf_family = {
    .cat = CAT_BSDF, .table = LD_TABLE(bsdf_readers), .unsupported = unsupported_bsdfs, .build = build_bsdf,
};

pn_status ld_read_bsdf(loader *ld, const xml_node *n, int32_t *out)
{
    return ld_read_object(ld, n, &bsdf_family, NULL, NULL, out);
}
