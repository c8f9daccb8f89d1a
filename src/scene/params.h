/* The table of differentiable parameters of a scene (built after loading,
 * rebuilt by commit): each entry names the floats it covers in the scene
 * data, so that derivative passes can map parameter tangents and gradients
 * onto shapes, BSDFs, emitters and textures. */
#ifndef PN_SCENE_PARAMS_H
#define PN_SCENE_PARAMS_H

#include "core/error.h"
#include "scene/scene.h"

typedef enum param_kind {
    PARAM_MESH_POSITIONS,      /* object: shape */
    PARAM_MESH_NORMALS,        /* shape (stored normals only) */
    PARAM_MESH_TEXCOORDS,      /* shape */
    PARAM_SPHERE_CENTER,       /* shape */
    PARAM_SPHERE_RADIUS,       /* shape */
    PARAM_CURVE_CONTROL_POINTS, /* shape: 4 per control point (x, y, z, radius) */
    PARAM_SDF_GRID,            /* shape: one per grid point (x fastest) */
    PARAM_BSDF_REFLECTANCE,    /* bsdf, untextured value */
    PARAM_BSDF_SPECULAR_REFLECTANCE,
    PARAM_BSDF_SPECULAR_TRANSMITTANCE,
    PARAM_BSDF_ALPHA,
    PARAM_BSDF_ETA,
    PARAM_BSDF_K,
    PARAM_BSDF_ALPHA_V,        /* roughconductor, anisotropic (PARAM_BSDF_ALPHA is then alpha_u) */
    PARAM_BSDF_WEIGHT,         /* blendbsdf: weight; mask: opacity */
    PARAM_EMITTER_RADIANCE,    /* emitter, untextured value (area, constant) */
    PARAM_EMITTER_INTENSITY,   /* point */
    PARAM_EMITTER_IRRADIANCE,  /* directional */
    PARAM_EMITTER_SCALE,       /* envmap */
    PARAM_TEXTURE_DATA,        /* object: texture (a textured slot, an envmap, a normal map or bump map) */
    PARAM_MESH_ATTRIBUTE,      /* object: shape, item: its attribute (mesh_attribute's values) */
    PARAM_BSDF_SCALE,          /* bsdf: a bumpmap's scale */
    PARAM_KIND_COUNT
} param_kind;

typedef struct param {
    char *key;
    param_kind kind;
    int32_t object;            /* index of the shape, bsdf, emitter or texture */
    uint32_t item;             /* PARAM_MESH_ATTRIBUTE: the attribute's index in the shape (else 0) */
    uint32_t size;             /* floats */
} param;

typedef struct param_table {
    param *items;
    uint32_t count;
} param_table;

/* Builds the table for s (replacing t's contents). */
pn_status param_table_build(param_table *t, const scene *s, errbuf *err);
void param_table_free(param_table *t);
/* The floats parameter p covers in s (size p->size). */
float *param_data(scene *s, const param *p);
/* Index of the parameter with `key`, or -1. */
int32_t param_table_find(const param_table *t, const char *key);
/* Rebuilds t for s; when the new table lists the same entries, the old one
 * (and the key strings handed out from it) is kept. */
pn_status param_table_update(param_table *t, const scene *s, errbuf *err);

#endif
