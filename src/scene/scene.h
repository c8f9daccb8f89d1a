/* The committed scene: plain arrays and structs that reference each other by
 * index, never by pointer, so that the whole thing can be copied to another
 * device unchanged. Built by the XML loader (io/loader.c) or by code
 * (scene/builtin.c), finished by scene_commit (derived data), then only read
 * by the render passes. */
#ifndef PN_SCENE_SCENE_H
#define PN_SCENE_SCENE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "math/distrib.h"
#include "math/vec.h"

/* ---- kinds: one X-macro list per family generates the enum and names ---- */
#define PN_SHAPE_KINDS(X) X(MESH, "mesh") X(SPHERE, "sphere") X(CURVE, "curve") X(SDF, "sdfgrid")
#define PN_BSDF_KINDS(X)                                                        \
    X(DIFFUSE, "diffuse") X(CONDUCTOR, "conductor")                             \
    X(ROUGHCONDUCTOR, "roughconductor") X(DIELECTRIC, "dielectric")             \
    X(ROUGHDIELECTRIC, "roughdielectric") X(PLASTIC, "plastic")                 \
    X(ROUGHPLASTIC, "roughplastic") X(THINDIELECTRIC, "thindielectric")       \
    X(BLENDBSDF, "blendbsdf") X(MASK, "mask") X(NORMALMAP, "normalmap")     \
    X(BUMPMAP, "bumpmap")
#define PN_EMITTER_KINDS(X)                                                     \
    X(AREA, "area") X(CONSTANT, "constant") X(ENVMAP, "envmap")                 \
    X(DIRECTIONAL, "directional") X(POINT, "point") X(SPOT, "spot")           \
    X(PROJECTOR, "projector")
#define PN_INTEGRATOR_KINDS(X)                                                  \
    X(PATH, "path") X(DIRECT, "direct") X(PRB_PROJECTIVE, "prb_projective")     \
    X(DIRECT_PROJECTIVE, "direct_projective")
#define PN_RFILTER_KINDS(X) X(BOX, "box") X(TENT, "tent") X(GAUSSIAN, "gaussian")
#define PN_SENSOR_KINDS(X) X(PERSPECTIVE, "perspective") X(THINLENS, "thinlens") X(ORTHOGRAPHIC, "orthographic")
/* The integrator's modes, named as in the scene file. guiding: the structure
 * that guides the indirect boundary term. project_seed: which candidate
 * segments of the primal paths seed projections (NEE, BSDF-sampled or both).
 * proj_mode: how seeds are projected onto mesh silhouettes: walk only, one
 * Jump followed by a walk, or walk / Jump / walk (the paper's default). */
#define PN_GUIDING_MODES(X) X(NONE, "none") X(GRID, "grid") X(OCTREE, "octree")
#define PN_PROJ_SEEDS(X) X(BOTH, "both") X(BSDF, "bsdf") X(EMITTER, "emitter")
#define PN_PROJ_MODES(X) X(WALK, "walk") X(JUMP, "jump") X(HYBRID, "hybrid")

#define PN_ENUM_ITEM_SHAPE(e, s) SHAPE_##e,
#define PN_ENUM_ITEM_BSDF(e, s) BSDF_##e,
#define PN_ENUM_ITEM_EMITTER(e, s) EMITTER_##e,
#define PN_ENUM_ITEM_INTEGRATOR(e, s) INTEGRATOR_##e,
#define PN_ENUM_ITEM_RFILTER(e, s) RFILTER_##e,
#define PN_ENUM_ITEM_SENSOR(e, s) SENSOR_##e,
#define PN_ENUM_ITEM_GUIDING(e, s) GUIDING_##e,
#define PN_ENUM_ITEM_PROJ_SEED(e, s) PROJ_SEED_##e,
#define PN_ENUM_ITEM_PROJ(e, s) PROJ_##e,
typedef enum shape_kind { PN_SHAPE_KINDS(PN_ENUM_ITEM_SHAPE) SHAPE_KIND_COUNT } shape_kind;
typedef enum bsdf_kind { PN_BSDF_KINDS(PN_ENUM_ITEM_BSDF) BSDF_KIND_COUNT } bsdf_kind;
typedef enum emitter_kind { PN_EMITTER_KINDS(PN_ENUM_ITEM_EMITTER) EMITTER_KIND_COUNT } emitter_kind;
typedef enum integrator_kind { PN_INTEGRATOR_KINDS(PN_ENUM_ITEM_INTEGRATOR) INTEGRATOR_KIND_COUNT } integrator_kind;
typedef enum rfilter_kind { PN_RFILTER_KINDS(PN_ENUM_ITEM_RFILTER) RFILTER_KIND_COUNT } rfilter_kind;
typedef enum sensor_kind { PN_SENSOR_KINDS(PN_ENUM_ITEM_SENSOR) SENSOR_KIND_COUNT } sensor_kind;
typedef enum guiding_mode { PN_GUIDING_MODES(PN_ENUM_ITEM_GUIDING) GUIDING_MODE_COUNT } guiding_mode;
typedef enum proj_seed_mode { PN_PROJ_SEEDS(PN_ENUM_ITEM_PROJ_SEED) PROJ_SEED_MODE_COUNT } proj_seed_mode;
typedef enum proj_mode { PN_PROJ_MODES(PN_ENUM_ITEM_PROJ) PROJ_MODE_COUNT } proj_mode;

extern const char *const shape_kind_names[SHAPE_KIND_COUNT];
extern const char *const bsdf_kind_names[BSDF_KIND_COUNT];
extern const char *const emitter_kind_names[EMITTER_KIND_COUNT];
extern const char *const integrator_kind_names[INTEGRATOR_KIND_COUNT];
extern const char *const rfilter_kind_names[RFILTER_KIND_COUNT];
extern const char *const sensor_kind_names[SENSOR_KIND_COUNT];
extern const char *const guiding_mode_names[GUIDING_MODE_COUNT];
extern const char *const proj_seed_mode_names[PROJ_SEED_MODE_COUNT];
extern const char *const proj_mode_names[PROJ_MODE_COUNT];

#define PN_NONE (-1)

/* ---- textures --------------------------------------------------------- */
typedef enum tex_filter { TEX_FILTER_BILINEAR, TEX_FILTER_NEAREST } tex_filter;
typedef enum tex_wrap { TEX_WRAP_REPEAT, TEX_WRAP_MIRROR, TEX_WRAP_CLAMP } tex_wrap;
/* What a texture looks up: its own texels (bitmap, checkerboard), or a
 * vertex attribute of the mesh that is hit (mesh_attribute). */
typedef enum tex_source { TEX_SOURCE_TEXELS, TEX_SOURCE_MESH_ATTRIBUTE } tex_source;

/* A bitmap texture: linear RGB floats, row-major, row 0 at the top; uv (0, 0)
 * is the top-left corner (see textures/texture.h). Single-channel images are
 * expanded to RGB at load. */
typedef struct texture {
    char *id;
    uint32_t width, height;
    float *data;               /* 3 * width * height, owned */
    tex_filter filter;
    tex_wrap wrap;
    float uv_scale[2], uv_offset[2]; /* to_uv transform restricted to scale+offset */
    bool raw;                  /* data used as is (no sRGB decoding was done) */
    tex_source source;
    char *attribute;           /* mesh_attribute: the attribute's name (vertex_color, vertex_NAME), owned */
    float attribute_scale;     /* mesh_attribute: its `scale` */
} texture;

/* A BSDF or emitter parameter that may be textured: `value` when tex is PN_NONE,
 * else textures[tex] looked up at the hit's uv. Scalars use value.x. */
typedef struct tparam {
    vec3 value;
    int32_t tex;
} tparam;

/* ---- BSDFs ------------------------------------------------------------ */
typedef enum microfacet_kind { MICROFACET_GGX, MICROFACET_BECKMANN } microfacet_kind;

#define PN_ROUGH_TRANSMITTANCE_RES 64
typedef struct bsdf {
    bsdf_kind kind;
    char *id;                  /* NULL when anonymous */
    bool twosided;             /* wrapped in <bsdf type="twosided"> */
    tparam reflectance;        /* diffuse: reflectance; plastic: diffuse_reflectance */
    tparam specular_reflectance;   /* conductors, dielectrics, plastic */
    tparam specular_transmittance; /* dielectrics */
    tparam alpha;              /* roughness (value.x); alpha_u when anisotropic */
    tparam alpha_v;            /* roughconductor: roughness along the bitangent when anisotropic */
    bool anisotropic;          /* roughconductor given alpha_u and alpha_v */
    tparam weight;             /* blendbsdf: the share of nested[1]; mask: the opacity (value.x, clipped to [0, 1]) */
    int32_t nested[2];         /* blendbsdf: its two bsdfs; mask, normalmap, bumpmap: its bsdf in nested[0]
                                  (indices into scene.bsdfs) */
    tparam shading;            /* normalmap: the normal map (RGB, (n + 1) / 2); bumpmap: the height texture */
    float bump_scale;          /* bumpmap: `scale` of the height's gradient */
    bool flip_invalid_normals; /* normalmap, bumpmap: Mitsuba's flip_invalid_normals (default true) */
    bool shadowing;            /* normalmap, bumpmap: use_shadowing_function (default true) */
    microfacet_kind distribution;
    bool sample_visible;
    vec3 eta, k;               /* conductor complex IOR (per channel); eta = k = 0 means perfect mirror */
    float int_ior, ext_ior;    /* dielectric / plastic: relative eta = int_ior / ext_ior */
    bool nonlinear;            /* plastic, roughplastic */
    /* roughplastic: its coating's directional transmittance at cosines
     * i / (PN_ROUGH_TRANSMITTANCE_RES - 1) and its internal diffuse
     * reflectance, functions of alpha, distribution and eta computed at
     * load (roughplastic_precompute) */
    float rough_transmittance[PN_ROUGH_TRANSMITTANCE_RES];
    float rough_internal_reflectance;
} bsdf;

/* ---- shapes ----------------------------------------------------------- */
/* A per-vertex attribute of a mesh, as Mitsuba names it (vertex_color,
 * vertex_NAME): `channels` (1 or 3) floats per vertex. */
typedef struct shape_attribute {
    char *name;
    uint32_t channels;
    float *data;               /* channels * vertex_count, owned */
    bool integer;              /* read from integer fields, taken as they are (Mitsuba's rule) */
} shape_attribute;

/* Meshes store world-space positions (to_world applied at load), so
 * `<id>.vertex_positions` are world coordinates, as in Mitsuba. Spheres store
 * a world-space centre and radius. */
typedef struct shape {
    shape_kind kind;
    char *id;
    int32_t bsdf;              /* index into scene.bsdfs (every shape has one) */
    int32_t emitter;           /* index of its area emitter, or PN_NONE */
    bool flip_normals;
    /* mesh */
    uint32_t vertex_count, face_count;
    float *positions;          /* 3 * vertex_count */
    float *normals;            /* 3 * vertex_count, or NULL (face normals used) */
    float *texcoords;          /* 2 * vertex_count, or NULL */
    uint32_t *faces;           /* 3 * face_count */
    bool face_normals;         /* ignore stored normals */
    struct shape_attribute *attributes; /* named per-vertex attributes (PLY), attribute_count of them, owned */
    uint32_t attribute_count;
    /* sphere */
    vec3 center;
    float radius;
    /* curves (bsplinecurve, linearcurve: shapes/curve.h) */
    float *control_points;     /* 4 * cp_count: x, y, z (world space) and radius */
    uint32_t *segments;        /* segment_count: the first control point of each segment */
    uint32_t *curve_first;     /* curve_count + 1: the first segment of each curve, then segment_count */
    uint32_t cp_count, segment_count, curve_count;
    bool curve_linear;         /* linearcurve (else bsplinecurve) */
    /* sdfgrid (shapes/sdf.h): the values of a field at the points (i, j, k) / (res - 1) of [0, 1]^3 in
       object space, interpolated trilinearly in each voxel; the surface is its zero set */
    float *grid;               /* grid_res[0] * grid_res[1] * grid_res[2], x fastest ((k * ry + j) * rx + i:
                                  Mitsuba's tensor order z, y, x) */
    uint32_t grid_res[3];      /* points along x, y, z (at least 2 each) */
    mat4 grid_to_world, grid_to_object; /* object space [0, 1]^3 <-> world */
    bool grid_smooth;          /* normals="smooth" (Mitsuba's default), else "analytic" */
    /* derived at commit */
    float area;
    distrib1d area_distrib;    /* over faces (meshes) */
    float *face_normals_cache; /* 3 * face_count unit geometric normals (meshes), before flip_normals */
    float *derived_normals;    /* 3 * vertex_count: computed vertex normals when the mesh stores none and
                                  face_normals is false (Mitsuba's rule), else NULL */
    struct mesh_topology *topo; /* meshes: welded vertices and edge adjacency (shapes/topology.h), built by
                                  the first commit and kept: parameters move vertices but never change faces,
                                  so the welding (by the positions at that commit) holds; one allocation */
    bool has_derived;
} shape;

/* ---- emitters --------------------------------------------------------- */
typedef struct emitter {
    emitter_kind kind;
    char *id;
    tparam radiance;           /* area, constant, envmap (scale folded in): emitted radiance;
                                  spot: its projected texture (1 when none); projector: its irradiance */
    vec3 intensity;            /* point, spot: W/sr (spot: on its axis) */
    vec3 irradiance;           /* directional: W/m^2 */
    int32_t shape;             /* area: the shape it sits on */
    vec3 position;             /* point, spot, projector */
    vec3 direction;            /* directional: direction the light travels */
    mat4 to_world, to_local;   /* envmap orientation; spot and projector frame (shining along local +z) */
    float cutoff_angle, beam_width; /* spot, degrees as in the scene file */
    float cos_cutoff, cos_beam, cutoff_rad, inv_transition; /* spot, derived at load */
    float fov;                 /* projector: degrees along fov_axis ('x', 'y', 'd', 's', 'l') */
    char fov_axis;
    int32_t tex;               /* envmap: its texture (lat-long) */
    float scale;               /* envmap, projector scale */
    /* derived at commit */
    distrib2d env_distrib;     /* envmap importance over texels (sin-theta weighted) */
    float tan_x, tan_y;        /* projector: half-extents of its image at local z = 1 */
    bool has_derived;
} emitter;

/* ---- sensor, film, integrator ---------------------------------------- */
typedef struct sensor {
    sensor_kind kind;
    mat4 to_world;             /* camera to world; camera looks along +z, +y up... as Mitsuba (orthographic: its
                                  scale sets the film's extent, [-1, 1] x [-1/aspect, 1/aspect] in camera space) */
    float fov;                 /* degrees (perspective, thinlens) */
    char fov_axis;             /* 'x', 'y', 'd' (diagonal), 's' (smaller), 'l' (larger) */
    float near_clip, far_clip;
    float aperture_radius;     /* thinlens: lens radius (0: a pinhole) */
    float focus_distance;      /* thinlens: camera-space depth of the plane in focus */
    uint32_t width, height;
    rfilter_kind rfilter;
    float rfilter_stddev;      /* gaussian */
    bool sample_border;
    uint32_t spp;              /* sampler sample_count */
    uint64_t seed;             /* sampler seed */
} sensor;

typedef struct integrator {
    integrator_kind kind;
    int max_depth;             /* -1: unlimited; 1: emitters only; 2: direct light */
    int rr_depth;
    bool hide_emitters;
    bool antithetic;           /* derivative passes: antithetic pairs at the first rough dielectric (path_step.h) */
    uint32_t emitter_samples, bsdf_samples; /* direct */
    /* derivative budgets and guiding: parsed now, used by the derivative passes */
    int64_t sppc, sppp, sppi;  /* -1: not set in the scene */
    guiding_mode guiding;
    bool guiding_proj;
    int64_t proj_seed_spp;
    proj_seed_mode project_seed; /* which path segments seed projections */
    uint32_t grid_res[3];      /* guiding grid resolution (0: chosen from the budget) */
    uint32_t grid_spc;         /* samples per grid cell of the uniform initialisation */
    float guiding_mix;         /* probability of a uniform boundary sample under guiding */
    uint32_t octree_leaf_spp;  /* uniform samples estimating each octree leaf's mass */
    float octree_point_threshold; /* projected samples refine the octree where their value exceeds this times the mean */
    float octree_grid_share;   /* share of the octree's guided samples drawn from a projective grid of its samples */
    uint32_t guiding_reuse;    /* derivative renders one guide serves before it is rebuilt (0: one) */
    proj_mode proj_mode;       /* how seeds are projected onto mesh silhouettes */
    int proj_walk_steps;       /* steps of each mesh walk (1..10000) */
    bool emitter_outlines;     /* the continuous pass samples area lights' outlines (render/emitter_outline.h) */
} integrator;

/* ---- the scene -------------------------------------------------------- */
typedef struct scene {
    shape *shapes;     uint32_t shape_count;
    bsdf *bsdfs;       uint32_t bsdf_count;
    emitter *emitters; uint32_t emitter_count;
    texture *textures; uint32_t texture_count;
    sensor sensor;             /* the one rendered: a copy of sensors[sensor_index] (defaults without any) */
    sensor *sensors;           /* every <sensor> of the scene, in file order */
    uint32_t sensor_count, sensor_index;
    integrator integrator;
    char *path;                /* file it was loaded from, or NULL */
    /* derived at commit */
    int32_t env_emitter;       /* the one constant/envmap emitter, or PN_NONE */
    vec3 bbox_min, bbox_max;
    float scene_radius;
    vec3 scene_center;
} scene;

/* Growable-array helpers used by builders: append a zeroed element, return its index
 * or -1 on allocation failure. */
int32_t scene_add_shape(scene *s);
int32_t scene_add_bsdf(scene *s);
int32_t scene_add_emitter(scene *s);
int32_t scene_add_texture(scene *s);

/* Default values (Mitsuba's) for a freshly added element of each kind. */
void bsdf_set_defaults(bsdf *b, bsdf_kind kind);
void emitter_set_defaults(emitter *e, emitter_kind kind);
void sensor_set_defaults(sensor *c);
void integrator_set_defaults(integrator *it, integrator_kind kind);

/* Frees everything the scene owns (not the struct itself). */
void scene_clear(scene *s);

#endif
