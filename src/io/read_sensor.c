/* Readers of the sensor and its parts (film, rfilter, sampler), each part
 * registered in its table; all of them write the scene's one sensor. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "io/loader_internal.h"

#define MAX_FILM_DIM 16384
#define MAX_FILM_PIXELS (1ll << 26)

/* A part's reader takes its properties into c; kind: its table entry's
 * kind (the rfilter kind; unused by the others). */
typedef pn_status (*part_reader)(loader *ld, props *ps, sensor *c, int kind);

typedef struct part_entry {
    const char *type;
    int kind;
    part_reader read;
} part_entry;

/* The parts' build (ld_build): each part writes the scene's one sensor, so
 * the index its id names is 0. */
static pn_status build_part(loader *ld, props *ps, const ld_object *o, void *ctx, int32_t *idx)
{
    (void)ctx;
    const part_entry *e = o->entry;
    *idx = 0;
    return e->read(ld, ps, &ld->s->sensor, e->kind);
}

/* The family of the parts in table_, of category cat_; repeat_: the status of
 * a second one where only one may appear. */
#define PART_FAMILY(cat_, table_, repeat_) \
    {.cat = (cat_), .table = LD_TABLE(table_), .list_label = "", .repeat_status = (repeat_), .build = build_part}

/* Reads part n (nested, or declared elsewhere with an id and referenced)
 * into the sensor being read. A part that several sensors reference is
 * read for each of them, so it is not skipped as already built. */
static pn_status read_part(loader *ld, const xml_node *n, const ld_family *f)
{
    ld_object o;
    pn_status st = ld_find_plugin(ld, n, f, NULL, &o);
    return st != PN_OK ? st : ld_build_object(ld, f, &o, NULL, NULL);
}

/* ---- rfilter ------------------------------------------------------------------- */
static pn_status read_rfilter(loader *ld, props *ps, sensor *c, int kind)
{
    c->rfilter = (rfilter_kind)kind;
    c->rfilter_stddev = 0.5f;
    if (kind != RFILTER_GAUSSIAN) return PN_OK;
    pn_status st = ld_get_float(ld, ps, "stddev", &c->rfilter_stddev);
    if (st != PN_OK) return st;
    if (!(c->rfilter_stddev > 0.0f))
        return ld_fail(ld, ld_find_prop(ps, "stddev")->node, PN_ERROR_SCENE, "gaussian stddev must be > 0");
    return PN_OK;
}

static const part_entry rfilter_readers[] = {
    {"box", RFILTER_BOX, read_rfilter},
    {"tent", RFILTER_TENT, read_rfilter},
    {"gaussian", RFILTER_GAUSSIAN, read_rfilter},
};
static const ld_family rfilter_family = PART_FAMILY(CAT_RFILTER, rfilter_readers, PN_OK);

/* ---- film ------------------------------------------------------------------------ */
/* value of the string property `name` must be one of a or b. */
static pn_status check_format(loader *ld, props *ps, const char *name, const char *value, const char *a,
                              const char *b, const char *list)
{
    if (strcmp(value, a) == 0 || strcmp(value, b) == 0) return PN_OK;
    return ld_fail(ld, ld_find_prop(ps, name)->node, PN_ERROR_UNSUPPORTED, "%s '%s' is not supported (%s)", name,
                   value, list);
}

static pn_status read_hdrfilm(loader *ld, props *ps, sensor *c, int kind)
{
    (void)kind;
    long long w = c->width, h = c->height;
    const char *pixel_format = "rgb", *component_format = "float16", *file_format = "openexr";
    const xml_node *rf;
    pn_status st;
    if ((st = ld_get_int(ld, ps, "width", 1, MAX_FILM_DIM, &w)) != PN_OK ||
        (st = ld_get_int(ld, ps, "height", 1, MAX_FILM_DIM, &h)) != PN_OK ||
        (st = ld_get_bool(ld, ps, "sample_border", &c->sample_border)) != PN_OK ||
        (st = ld_get_string(ld, ps, "pixel_format", &pixel_format)) != PN_OK ||
        (st = ld_get_string(ld, ps, "component_format", &component_format)) != PN_OK ||
        (st = ld_get_string(ld, ps, "file_format", &file_format)) != PN_OK ||
        (st = ld_take_nested(ld, ps, CAT_RFILTER, &rf)) != PN_OK)
        return st;
    if (w * h > MAX_FILM_PIXELS)
        return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "film resolution %lld x %lld exceeds %lld pixels", w, h,
                       MAX_FILM_PIXELS);
    if ((st = check_format(ld, ps, "pixel_format", pixel_format, "rgb", "rgba", "rgb, rgba")) != PN_OK ||
        (st = check_format(ld, ps, "component_format", component_format, "float16", "float32",
                           "float16, float32")) != PN_OK ||
        (st = check_format(ld, ps, "file_format", file_format, "openexr", "exr", "openexr")) != PN_OK)
        return st;
    c->width = (uint32_t)w;
    c->height = (uint32_t)h;
    if (!rf) return PN_OK;
    return read_part(ld, rf, &rfilter_family);
}

static const part_entry film_readers[] = {
    {"hdrfilm", 0, read_hdrfilm},
};
static const ld_family film_family = PART_FAMILY(CAT_FILM, film_readers, PN_OK);

/* ---- sampler --------------------------------------------------------------------- */
static pn_status read_independent(loader *ld, props *ps, sensor *c, int kind)
{
    (void)kind;
    long long spp = c->spp, seed = 0;
    pn_status st;
    if ((st = ld_get_int(ld, ps, "sample_count", 1, LD_MAX_SPP, &spp)) != PN_OK ||
        (st = ld_get_int(ld, ps, "seed", 0, INT64_MAX, &seed)) != PN_OK)
        return st;
    c->spp = (uint32_t)spp;
    c->seed = (uint64_t)seed;
    return PN_OK;
}

static const part_entry sampler_readers[] = {
    {"independent", 0, read_independent},
};
static const ld_family sampler_family = PART_FAMILY(CAT_SAMPLER, sampler_readers, PN_OK);

/* ---- sensor ---------------------------------------------------------------------- */
/* fov in degrees along fov_axis (default x). */
static pn_status read_fov(loader *ld, props *ps, sensor *c, const char *axis)
{
    prop *pf = ld_find_prop(ps, "fov");
    pn_status st = ld_get_float(ld, ps, "fov", &c->fov);
    if (st != PN_OK) return st;
    c->fov_axis = 'x';
    if (axis) {
        static const char *const axes[] = {"x", "y", "diagonal", "smaller", "larger"};
        static const char codes[] = {'x', 'y', 'd', 's', 'l'};
        int found = -1;
        for (int i = 0; i < 5; ++i)
            if (ld_str_ieq(axis, axes[i])) found = i;
        if (found < 0)
            return ld_fail(ld, ld_find_prop(ps, "fov_axis")->node, PN_ERROR_SCENE,
                           "invalid fov_axis '%s' (x, y, diagonal, smaller, larger)", axis);
        c->fov_axis = codes[found];
    }
    if (!(c->fov > 0.0f && c->fov < 180.0f))
        return ld_fail(ld, pf->node, PN_ERROR_SCENE, "fov %g is outside (0, 180) degrees", (double)c->fov);
    return PN_OK;
}

/* Mitsuba: focal length (NULL: 50 mm) in 35 mm equivalents (36 x 24 mm film),
 * giving a diagonal field of view 2 atan(sqrt(36^2 + 24^2) / (2 f)). */
static pn_status read_focal_length(loader *ld, props *ps, sensor *c, const char *axis, const char *focal)
{
    if (axis)
        return ld_fail(ld, ld_find_prop(ps, "fov_axis")->node, PN_ERROR_SCENE,
                       "fov_axis needs fov (a focal length always gives a diagonal field of view)");
    double f = 50.0;
    if (focal) {
        char buf[64];
        size_t len = strlen(focal);
        if (len > 2 && strcmp(focal + len - 2, "mm") == 0) len -= 2;
        double v[1];
        bool ok = len < sizeof buf;
        if (ok) {
            memcpy(buf, focal, len);
            buf[len] = '\0';
            ok = ld_parse_numbers(buf, v, 1) == 1 && v[0] > 0.0;
        }
        if (!ok)
            return ld_fail(ld, ld_find_prop(ps, "focal_length")->node, PN_ERROR_SCENE,
                           "invalid focal_length '%s' (a positive number of mm, e.g. \"50mm\")", focal);
        f = v[0];
    }
    c->fov = (float)(2.0 * atan(sqrt(36.0 * 36.0 + 24.0 * 24.0) / (2.0 * f)) * (180.0 / 3.14159265358979323846));
    c->fov_axis = 'd';
    return PN_OK;
}

pn_status ld_get_fov(loader *ld, props *ps, float *fov, char *fov_axis)
{
    const char *axis = NULL, *focal = NULL;
    pn_status st;
    if ((st = ld_get_string(ld, ps, "fov_axis", &axis)) != PN_OK ||
        (st = ld_get_string(ld, ps, "focal_length", &focal)) != PN_OK)
        return st;
    prop *pf = ld_find_prop(ps, "fov");
    if (pf && focal)
        return ld_fail(ld, pf->node, PN_ERROR_SCENE, "the %s takes either fov or focal_length, not both", ps->what);
    sensor c;
    memset(&c, 0, sizeof c);
    if ((st = pf ? read_fov(ld, ps, &c, axis) : read_focal_length(ld, ps, &c, axis, focal)) != PN_OK) return st;
    *fov = c.fov;
    *fov_axis = c.fov_axis;
    return PN_OK;
}

/* A sensor's to_world, clip range, film and sampler (the nested film and
 * sampler are read after the sensor's own properties, which must all have
 * been taken by then). */
static pn_status read_to_world(loader *ld, props *ps, sensor *c, const char *name)
{
    pn_status st = ld_get_transform(ld, ps, "to_world", &c->to_world);
    if (st != PN_OK) return st;
    mat4 inv;
    if (!mat4_inverse(c->to_world, &inv)) { /* a singular camera (a zero scale) rendered black */
        const prop *pt = ld_find_prop(ps, "to_world");
        return ld_fail(ld, pt ? pt->node : ps->owner, PN_ERROR_SCENE,
                       "the %s sensor's to_world is singular (a zero scale?)", name);
    }
    return PN_OK;
}

static pn_status read_clip(loader *ld, props *ps, sensor *c, const char *name)
{
    pn_status st;
    if ((st = ld_get_float(ld, ps, "near_clip", &c->near_clip)) != PN_OK ||
        (st = ld_get_float(ld, ps, "far_clip", &c->far_clip)) != PN_OK)
        return st;
    if (!(c->near_clip > 0.0f && c->far_clip > c->near_clip))
        return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "the %s sensor needs 0 < near_clip < far_clip (got %g, %g)",
                       name, (double)c->near_clip, (double)c->far_clip);
    return PN_OK;
}

static pn_status read_parts(loader *ld, props *ps)
{
    const xml_node *film, *sampler;
    pn_status st;
    if ((st = ld_take_nested(ld, ps, CAT_FILM, &film)) != PN_OK ||
        (st = ld_take_nested(ld, ps, CAT_SAMPLER, &sampler)) != PN_OK)
        return st;
    if ((st = ld_check_unused(ld, ps)) != PN_OK) return st;
    if (film && (st = read_part(ld, film, &film_family)) != PN_OK) return st;
    if (sampler && (st = read_part(ld, sampler, &sampler_family)) != PN_OK) return st;
    return PN_OK;
}

/* Mitsuba: "Scale factors in the camera-to-world transformation are not
 * allowed" for the projective sensors (1e-4 relative tolerance on the
 * columns' lengths). */
static pn_status check_no_scale(loader *ld, props *ps, const sensor *c, const char *name)
{
    for (int j = 0; j < 3; ++j) {
        float l = sqrtf(c->to_world.m[0][j] * c->to_world.m[0][j] + c->to_world.m[1][j] * c->to_world.m[1][j] +
                        c->to_world.m[2][j] * c->to_world.m[2][j]);
        if (!(fabsf(l - 1.0f) <= 1e-4f)) {
            const prop *pt = ld_find_prop(ps, "to_world");
            return ld_fail(ld, pt ? pt->node : ps->owner, PN_ERROR_SCENE,
                           "the %s sensor's to_world must not scale (its axis %d has length %g)", name, j,
                           (double)l);
        }
    }
    return PN_OK;
}

/* perspective and thinlens: the field of view, and the lens of a thinlens. */
static pn_status read_projective(loader *ld, props *ps, sensor *c, int kind)
{
    const char *name = sensor_kind_names[kind];
    pn_status st;
    c->kind = (sensor_kind)kind;
    if ((st = read_to_world(ld, ps, c, name)) != PN_OK || (st = read_clip(ld, ps, c, name)) != PN_OK ||
        (st = ld_get_fov(ld, ps, &c->fov, &c->fov_axis)) != PN_OK)
        return st;
    if (kind == SENSOR_THINLENS) {
        /* Mitsuba: aperture_radius is required; focus_distance defaults to far_clip */
        const prop *pa = ld_find_prop(ps, "aperture_radius");
        if (!pa)
            return ld_fail(ld, ps->owner, PN_ERROR_SCENE, "the thinlens sensor needs an aperture_radius");
        c->focus_distance = c->far_clip;
        if ((st = ld_get_float(ld, ps, "aperture_radius", &c->aperture_radius)) != PN_OK ||
            (st = ld_get_float(ld, ps, "focus_distance", &c->focus_distance)) != PN_OK)
            return st;
        if (!(c->aperture_radius >= 0.0f))
            return ld_fail(ld, pa->node, PN_ERROR_SCENE, "aperture_radius %g must be >= 0",
                           (double)c->aperture_radius);
        if (!(c->focus_distance > 0.0f)) {
            const prop *pd = ld_find_prop(ps, "focus_distance");
            return ld_fail(ld, pd ? pd->node : ps->owner, PN_ERROR_SCENE, "focus_distance %g must be > 0",
                           (double)c->focus_distance);
        }
        if ((st = check_no_scale(ld, ps, c, name)) != PN_OK) return st;
    }
    return read_parts(ld, ps);
}

/* orthographic: Mitsuba's film [-1, 1] x [-1/aspect, 1/aspect] of camera
 * space, which to_world (scale included) places; no field of view. */
static pn_status read_orthographic(loader *ld, props *ps, sensor *c, int kind)
{
    const char *name = sensor_kind_names[kind];
    pn_status st;
    c->kind = SENSOR_ORTHOGRAPHIC;
    if ((st = read_to_world(ld, ps, c, name)) != PN_OK || (st = read_clip(ld, ps, c, name)) != PN_OK) return st;
    return read_parts(ld, ps);
}

static const part_entry sensor_readers[] = {
    {"perspective", SENSOR_PERSPECTIVE, read_projective},
    {"thinlens", SENSOR_THINLENS, read_projective},
    {"orthographic", SENSOR_ORTHOGRAPHIC, read_orthographic},
};
static const ld_family sensor_family = PART_FAMILY(CAT_SENSOR, sensor_readers, PN_ERROR_UNSUPPORTED);

/* Each <sensor> is read from the defaults and kept in the scene's list; the
 * scene renders the first (pn_scene_set_sensor chooses another). */
pn_status ld_read_sensor(loader *ld, const xml_node *n)
{
    scene *s = ld->s;
    if (s->sensor_count >= 1024) return ld_fail(ld, n, PN_ERROR_SCENE, "more than 1024 sensors");
    sensor_set_defaults(&s->sensor);
    pn_status st = ld_read_object(ld, n, &sensor_family, NULL, NULL, NULL);
    if (st != PN_OK) return st;
    if (!ld->sensor_node) ld->sensor_node = n;
    sensor *grown = mem_realloc(s->sensors, ((size_t)s->sensor_count + 1) * sizeof *grown);
    if (!grown) return ld_oom(ld, n);
    s->sensors = grown;
    s->sensors[s->sensor_count++] = s->sensor;
    s->sensor = s->sensors[0];
    s->sensor_index = 0;
    return PN_OK;
}
