/*
 * penumbra: a differentiable physically based renderer.
 *
 * This header is the whole public interface and its manual. The command-line
 * tool uses nothing else.
 *
 * Conventions
 * - Every fallible call returns a pn_status. On failure a human-readable
 *   message (with file:line:column for scene errors) is kept on the context
 *   and returned by pn_context_message() until the next failing call.
 * - Inputs are copied unless a function says it borrows them. Outputs go into
 *   caller-provided buffers. Objects returned through `**out` are owned by the
 *   caller and released with the matching _destroy function.
 * - Thread safety: a pn_context and the scenes loaded through it may be used
 *   from one thread at a time. Distinct contexts are independent (the library
 *   has no global state). A render uses the context's worker threads itself.
 * - Images are linear RGB, float32, row-major with the top row first,
 *   3 floats per pixel (width * height * 3 in all).
 * - Determinism: a render (primal, forward or reverse, every term and
 *   guiding method) with a given seed and sample counts is bit-identical
 *   whatever the thread count.
 */
#ifndef PENUMBRA_H
#define PENUMBRA_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define PN_VERSION_MAJOR 0
#define PN_VERSION_MINOR 1
#define PN_VERSION_PATCH 0

/* Status codes. PN_OK is zero; every other value is an error. */
typedef enum pn_status {
    PN_OK = 0,
    PN_ERROR_INVALID_ARGUMENT, /* a NULL pointer, an out-of-range option */
    PN_ERROR_IO,               /* a file could not be opened, read or written */
    PN_ERROR_PARSE,            /* malformed XML, OBJ, PLY or image file */
    PN_ERROR_SCENE,            /* well-formed but invalid scene (unknown plugin, bad property, NaN vertex, ...) */
    PN_ERROR_OUT_OF_MEMORY,
    PN_ERROR_UNSUPPORTED,      /* valid Mitsuba input outside penumbra's subset */
    PN_ERROR_CANCELLED,        /* the progress callback asked to stop */
    PN_ERROR_INTERNAL
} pn_status;

/* A short constant name for a status ("ok", "parse error", ...). Never NULL. */
const char *pn_status_string(pn_status status);

/* ---- context ------------------------------------------------------------ */

typedef struct pn_context pn_context;

/* Progress callback: called from the rendering thread that completes work, at
 * most a few hundred times per render, with the fraction done in [0, 1] and
 * the name of the phase ("render"). Calls are serialised (never concurrent).
 * Return non-zero to cancel the render (it then fails with PN_ERROR_CANCELLED). */
typedef int (*pn_progress_fn)(void *user, const char *phase, double fraction);

/* Creates a context. `threads` <= 0 uses every available core.
 * Returns PN_ERROR_OUT_OF_MEMORY or PN_OK; *out is NULL on failure. */
pn_status pn_context_create(int threads, pn_context **out);
/* Releases the context. Scenes loaded through it must be destroyed first. NULL is ignored. */
void pn_context_destroy(pn_context *ctx);
/* The message of the last failing call on this context ("" if none). The string
 * is owned by the context and valid until the next call on it. */
const char *pn_context_message(const pn_context *ctx);
/* Number of worker threads the context renders with (>= 1). */
int pn_context_threads(const pn_context *ctx);
/* Sets the number of worker threads of the renders that follow (<= 0:
 * every available core; at most 1024). Results do not depend on it. */
void pn_context_set_threads(pn_context *ctx, int threads);
/* The texel memory a scene loaded through the context may hold, its bitmap
 * textures and environment maps together, counted at 12 bytes a texel (float
 * RGB, whatever the file's format): a texture that would exceed what is left
 * is refused from its file's header, before it is decoded, with
 * PN_ERROR_SCENE naming the file and the scene's line. 0 restores the
 * default, PN_DEFAULT_TEXTURE_BUDGET (1 GiB: an 8192 x 8192 texture and
 * more). Scenes already loaded keep their textures. */
#define PN_DEFAULT_TEXTURE_BUDGET ((uint64_t)1 << 30)
void pn_context_set_texture_budget(pn_context *ctx, uint64_t bytes);
/* The context's texture budget in bytes (0 for a NULL context). */
uint64_t pn_context_texture_budget(const pn_context *ctx);
/* Strict loading (strict != 0): what is otherwise a warning of a scene load
 * (a property the plugin does not use, a top-level area emitter no shape
 * references) fails the load with PN_ERROR_SCENE instead. Off by default. */
void pn_context_set_strict(pn_context *ctx, int strict);
/* Whether loads through the context are strict (0 for a NULL context). */
int pn_context_strict(const pn_context *ctx);
/* The warnings of the last scene load through the context (failed or not;
 * loading a file or string clears them first): each "file:line:column:
 * message", at most 101 (the 101st says that more were not kept). Strings
 * are owned by the context and valid until its next load. Index out of
 * range: NULL. */
size_t pn_context_warning_count(const pn_context *ctx);
const char *pn_context_warning(const pn_context *ctx, size_t index);
/* Installs (or, with fn = NULL, removes) the progress callback. `user` is borrowed. */
void pn_context_set_progress(pn_context *ctx, pn_progress_fn fn, void *user);

/* ---- several processes ----------------------------------------------------- */

/* A group of processes that render together (MPI ranks, for instance; the
 * library itself has no MPI dependency: the caller supplies the one
 * collective it needs). Every process of the group loads the same scene and
 * makes the same calls with the same arguments, in the same order; each
 * render then does 1/size of the work and every process receives the whole
 * result (the image, or the gradients), the same on each:
 * - primal images (pn_render, and so fd) and the continuous term of
 *   pn_render_forward: film tiles are dealt to the processes in turn
 *   (tile t to rank t % size); their blocks are gathered and merged in tile
 *   order as one process merges them, so the image is bit-identical to the
 *   single-process image whatever the group's size;
 * - the boundary terms and the continuous term of pn_render_backward:
 *   slices of samples (render/pass.h) are dealt in turn (slice i to rank
 *   i % size); each process sums its slices in slice order in double
 *   precision and the processes' sums are added in rank order. The grouping
 *   of that double-precision sum differs from one process's, so results
 *   equal the single-process ones to within double rounding before the
 *   conversion to float (in practice every float is identical or one unit
 *   in the last place apart), and are bit-identical from run to run for a
 *   given size;
 * - projective guiding: each process projects its slices of the seeds; the
 *   projected points are gathered in slice order and every process builds
 *   the same guide from them.
 * A render that fails on one process only (out of memory, a progress
 * callback that cancels) leaves the others waiting in their next
 * collective: the caller must then end the group (the penumbra command
 * prints the message and calls MPI_Abort). Failures that every process
 * meets alike (bad arguments, disagreeing processes) fail on all of them.
 * Progress callbacks report the calling process's own work.
 * pn_context_render_stats gives the group's totals (samples, rays, dropped
 * samples) and the calling process's times. */
typedef struct pn_comm {
    uint32_t rank;  /* this process, 0 .. size - 1 */
    uint32_t size;  /* processes in the group, >= 1 */
    /* Collective, called by every process of the group in the same order:
     * `send` holds this process's `bytes` bytes; `recv` receives the bytes
     * of every process concatenated in rank order, counts[r] of them from
     * rank r (counts is the same on every process and counts[rank] ==
     * bytes). Returns 0 on success; anything else fails the render with
     * PN_ERROR_IO (the other processes are then stuck in the collective:
     * a caller that can fail should end the group, e.g. with MPI_Abort). */
    int (*allgatherv)(void *user, const void *send, size_t bytes, void *recv, const size_t *counts);
    void *user;     /* passed to allgatherv; borrowed */
} pn_comm;

/* Makes the renders on ctx that follow share their work with the group
 * `comm` (copied; comm->user is borrowed and must outlive its use). NULL,
 * or a size of 1, renders alone (the default). The processes must agree on
 * the scene, its parameters and the options of each render: a render first
 * compares a summary of them across the group and fails with
 * PN_ERROR_INVALID_ARGUMENT on every process when they differ.
 * Errors: PN_ERROR_INVALID_ARGUMENT (size 0, rank >= size, no allgatherv). */
pn_status pn_context_set_comm(pn_context *ctx, const pn_comm *comm);

/* ---- scenes --------------------------------------------------------------- */

typedef struct pn_scene pn_scene;

/* A `-D name=value` definition that overrides a <default> of the scene file. */
typedef struct pn_define {
    const char *name;
    const char *value;
} pn_define;

/* Loads a Mitsuba 3 XML scene (the subset described in docs/scene-format.md).
 * Relative file names inside it (meshes, textures, <include>s) are looked
 * up as Mitsuba does: in its <path> folders, the latest first, then in the
 * scene file's folder (an include first in the including file's folder).
 * Warnings (pn_context_warning) are kept on the context, or are errors with
 * pn_context_set_strict.
 * `defines` may be NULL when `define_count` is 0.
 * Errors: PN_ERROR_IO (missing file), PN_ERROR_PARSE (malformed XML or mesh),
 * PN_ERROR_SCENE / PN_ERROR_UNSUPPORTED (invalid or unsupported content); the
 * message names the file, line, column and element. The scene is committed
 * (ready to render) on success. */
pn_status pn_scene_load_file(pn_context *ctx, const char *path, const pn_define *defines,
                             size_t define_count, pn_scene **out);
/* As pn_scene_load_file, from an in-memory XML string. Relative file names
 * resolve against `base_dir` (NULL: the working directory). Messages name the
 * file as "<string>". */
pn_status pn_scene_load_string(pn_context *ctx, const char *xml, const char *base_dir,
                               const pn_define *defines, size_t define_count, pn_scene **out);
/* Builds a scene compiled into the library. Names: "demo" (a torus knot in
 * front of a uniform area emitter, seen reflected in a rough conductor plane
 * with GGX alpha = 0.005) and "demo-heavy" (the same with a knot of about
 * one million triangles, for benchmarks). Unknown names give
 * PN_ERROR_INVALID_ARGUMENT. */
pn_status pn_scene_load_builtin(pn_context *ctx, const char *name, pn_scene **out);
/* Brings the scene's derived data up to date after pn_scene_param_set:
 * face and vertex normals, area and emitter distributions, bounds, the
 * boundary sample space of derivative renders, the projector of projective
 * guiding, and the ray-tracing structure.
 * Loading already commits, in full: it also builds each mesh's topology
 * (vertices welded by their positions then, and edge adjacency), which
 * stays as it is, since parameters move vertices but never change faces.
 * A later commit recomputes only what the parameters set since reach:
 * BSDF values nothing; emitter values and texels the emitter distributions;
 * vertex positions or a sphere's centre and radius that shape's data, the
 * bounds, the boundary space and projector, and a refit (not a rebuild) of
 * the ray-tracing structure. The first such commit turns that structure
 * into a two-level one that later commits refit: images can then differ
 * from those of the scene loaded with the same values only where a ray
 * meets two equally near triangles (exactly on a shared edge).
 * Errors: PN_ERROR_SCENE (a sphere radius <= 0), PN_ERROR_OUT_OF_MEMORY;
 * after a failure the scene is not committed (renders refuse it) and the
 * next commit rebuilds everything. */
pn_status pn_scene_commit(pn_context *ctx, pn_scene *scene);
/* Replaces the triangles of mesh `name` (the name in its parameter keys:
 * its id, or shape_N when anonymous), for remeshing: `positions` holds
 * 3 * vertex_count floats (world space), `faces` 3 * face_count vertex
 * indices, `texcoords` 2 * vertex_count floats or NULL (none). The mesh's
 * stored normals are dropped (vertex normals are then computed, unless the
 * mesh uses face normals). Its keys stay the same; their sizes change, so
 * parameter indices and sizes must be looked up again. The scene is then
 * committed in full (its topology rebuilt).
 * Errors: PN_ERROR_INVALID_ARGUMENT (no such mesh, non-finite values, a face
 * index out of range, fewer than 3 vertices or 1 face), PN_ERROR_OUT_OF_MEMORY;
 * on an argument error the scene is unchanged. */
pn_status pn_scene_set_mesh(pn_context *ctx, pn_scene *scene, const char *name, const float *positions,
                            uint32_t vertex_count, const uint32_t *faces, uint32_t face_count,
                            const float *texcoords);
/* The faces of mesh `name` (as pn_scene_set_mesh names it): *face_count
 * receives their number; when `faces` is not NULL and `capacity` (in faces)
 * holds them, 3 * face_count vertex indices are copied into it (indices into
 * the vertices of <name>.vertex_positions, whose order a mesh file's reader
 * may have changed). Errors: PN_ERROR_INVALID_ARGUMENT (no such mesh). */
pn_status pn_scene_mesh_faces(const pn_scene *scene, const char *name, uint32_t *faces, uint32_t capacity,
                              uint32_t *face_count);
/* Sets one property of the scene's integrator, as the <integrator> element
 * of a scene file would (docs/scene-format.md: "guiding" = "octree",
 * "sppi" = "64", "guiding_proj" = "false", ...), keeping the others; then
 * commits (rebuilding the projector where the guiding needs one). The value
 * reads as a <boolean> when "true"/"false", an <integer> when a whole
 * number, a <float> when another number and a <string> otherwise.
 * Errors: PN_ERROR_SCENE (a property the integrator does not have, a value
 * out of its range; the message names it), PN_ERROR_INVALID_ARGUMENT (a name
 * outside [A-Za-z0-9_]+, markup characters in the value); the integrator is
 * unchanged on failure. */
pn_status pn_scene_set_integrator_option(pn_context *ctx, pn_scene *scene, const char *name, const char *value);
/* Releases a scene. NULL is ignored. */
void pn_scene_destroy(pn_scene *scene);

/* Summary figures of a scene. */
typedef struct pn_scene_info {
    uint32_t width, height;      /* film resolution (of the sensor rendered) */
    uint32_t spp;                /* the sampler's sample_count */
    uint64_t seed;               /* the sampler's seed */
    uint32_t sensor_count;       /* the scene's <sensor>s (1 when it has none: the default one) */
    uint32_t sensor;             /* the one rendered, 0 .. sensor_count - 1 (pn_scene_set_sensor) */
    uint32_t shape_count, bsdf_count, emitter_count, texture_count;
    uint64_t triangle_count;     /* over all meshes */
    const char *integrator;      /* "path", "direct", "prb_projective", "direct_projective" */
    int max_depth;
} pn_scene_info;

/* Fills *info. Strings point into the scene and live as long as it. */
pn_status pn_scene_get_info(const pn_scene *scene, pn_scene_info *info);

/* Chooses which of the scene's sensors (in file order, 0 the first, which
 * loading chooses) the renders that follow see, with its film and sampler.
 * A kept guide (guiding_reuse) is dropped when the sensor changes.
 * Errors: PN_ERROR_INVALID_ARGUMENT (index >= sensor_count). */
pn_status pn_scene_set_sensor(pn_context *ctx, pn_scene *scene, uint32_t index);

typedef enum pn_object_kind { PN_OBJECT_SHAPE, PN_OBJECT_BSDF, PN_OBJECT_EMITTER, PN_OBJECT_TEXTURE } pn_object_kind;

/* One object of the scene for listings: its id ("" when anonymous), its plugin
 * type ("mesh", "sphere", "roughconductor", ...) and a one-line description.
 * Strings live as long as the scene (the description until the next call of
 * this function on the same scene). */
typedef struct pn_object_desc {
    const char *id;
    const char *type;
    const char *detail;
} pn_object_desc;

/* Describes object `index` (< the count in pn_scene_info) of the given kind. */
pn_status pn_scene_describe(pn_scene *scene, pn_object_kind kind, uint32_t index, pn_object_desc *out);

/* ---- rendering ---------------------------------------------------------- */

/* Options of a render. Zero-initialise, then set what you need. */
typedef struct pn_render_options {
    uint32_t spp;        /* samples per pixel; 0 uses the scene's sampler sample_count */
    uint64_t seed;       /* used when has_seed is non-zero, else the scene's sampler seed */
    int has_seed;
} pn_render_options;

/* Renders the primal image with the scene's integrator into `rgb`, which must
 * hold width * height * 3 floats (pn_scene_info). `options` may be NULL.
 * Non-finite sample values are dropped and counted (pn_render_stats).
 * Errors: PN_ERROR_INVALID_ARGUMENT, PN_ERROR_OUT_OF_MEMORY, PN_ERROR_CANCELLED. */
pn_status pn_render(pn_context *ctx, const pn_scene *scene, const pn_render_options *options,
                    float *rgb);

/* Figures of the last render on this context. */
typedef struct pn_render_stats {
    double seconds;          /* wall-clock time of the render (every term and phase) */
    double guiding_seconds;  /* of which building the boundary term's guiding structure */
    int guiding_truncated;   /* non-zero when the octree hit its leaf budget and stayed coarser */
    int guiding_reused;      /* non-zero when the guide was kept from an earlier render (guiding_reuse) */
    uint64_t samples;        /* camera samples traced */
    uint64_t rays;           /* rays cast (closest-hit and shadow) */
    uint64_t nonfinite;      /* samples dropped because they were NaN or infinite */
    /* Discontinuities a derivative render could not account for (bits of
     * PN_GAP_*): its boundary terms miss their contribution. */
    unsigned boundary_gaps;
} pn_render_stats;

/* pn_render_stats.boundary_gaps: shading creases of meshes with face normals
 * (face_normals=true) and of SDF grids with analytic normals; the shadow edges that point, spot, projector and
 * directional lights cast from curves (those cast from meshes and spheres
 * have their term, in the indirect budget sppi); surfaces under a `mask`
 * bsdf, whose silhouettes and shadows the boundary terms take as opaque
 * and whose opacity edges have no boundary term; and the steps of a
 * light's own profile (EMITTER_EDGES): a spot's cone edge when its
 * beam_width is not below its cutoff_angle (with a transition the profile
 * is continuous), a projector's frustum edges. */
#define PN_GAP_FLAT_CREASES 1u
#define PN_GAP_POINT_SHADOWS 2u
#define PN_GAP_MASKS 4u
#define PN_GAP_EMITTER_EDGES 32u
/* Silhouettes of linear curves, which no boundary term covers yet, seen
 * directly (PRIMARY) or after a bounce (INDIRECT: shadows, reflections);
 * B-splines have both terms. A derivative render of a scene with a linear
 * curve fails with PN_ERROR_UNSUPPORTED when the term that would miss them
 * has samples (sppp, sppi): render without those terms. */
#define PN_GAP_CURVE_PRIMARY 8u
#define PN_GAP_CURVE_INDIRECT 16u
/* SDF grids (sdfgrid): the silhouettes of their surfaces seen after a
 * bounce (and their shadows), which the indirect term does not cover yet;
 * the primary term has both of their parts (the contours of each voxel's
 * smooth patch, and the creases where the surface crosses voxel faces). A
 * derivative render of a scene with an sdfgrid fails with
 * PN_ERROR_UNSUPPORTED when sppi has samples and max_depth allows a bounce:
 * set sppi=0. */
#define PN_GAP_SDF_BOUNDARY 64u

/* Copies the statistics of the last successful render on `ctx`. */
void pn_context_render_stats(const pn_context *ctx, pn_render_stats *out);

/* ---- images ------------------------------------------------------------- */

/* Writes an image by file extension: .exr (float32 RGB), .png (sRGB, clamped),
 * .pfm, .npy (float32, shape height x width x channels). `channels` is 1 or 3.
 * Errors: PN_ERROR_IO, PN_ERROR_UNSUPPORTED (unknown extension). */
pn_status pn_image_write(pn_context *ctx, const char *path, uint32_t width, uint32_t height,
                         uint32_t channels, const float *data);
/* Reads an image (.exr, .pfm, .npy, .png, .jpg, .hdr) as linear RGB float32.
 * On success *data is allocated with malloc and owned by the caller
 * (release with pn_free). 8-bit formats are decoded from sRGB. */
pn_status pn_image_read(pn_context *ctx, const char *path, uint32_t *width, uint32_t *height,
                        float **data);
/* Writes a derivative image (3 floats per pixel) as a PNG with a diverging
 * colour map: the mean of each pixel's channels goes from blue at -range
 * through white at 0 to red at +range (interpolated in CIELAB, clamped
 * beyond the range; NaN pixels are black). range <= 0 or non-finite picks the
 * largest finite |mean| of the image (1 for an all-zero image), so the map is
 * symmetric. *range_used (may be NULL) receives the range applied.
 * Errors: PN_ERROR_INVALID_ARGUMENT, PN_ERROR_IO. */
pn_status pn_image_write_diverging_png(pn_context *ctx, const char *path, uint32_t width, uint32_t height,
                                       const float *rgb, float range, float *range_used);
/* Releases memory the library allocated for the caller. NULL is ignored. */
void pn_free(void *ptr);

/* ---- differentiable parameters ------------------------------------------ */

/* Parameters are named as Mitsuba's traverse() names them:
 *   <shape id>.vertex_positions (3 floats per vertex, world space),
 *   <shape id>.vertex_normals, <shape id>.vertex_texcoords (where stored),
 *   <shape id>.center (3), <shape id>.radius (1) for spheres,
 *   <bsdf id>.reflectance.value, .specular_reflectance.value,
 *   .specular_transmittance.value (3 each), .alpha.value (1), .eta, .k (3),
 *   <bsdf id>.<slot>.data for a textured slot (3 floats per texel),
 *   <emitter id>.radiance.value / .intensity.value / .irradiance.value (3),
 *   <emitter id>.scale (1) and <emitter id>.data (envmap texels),
 *   <shape id>.vertex_color, .vertex_NAME (a PLY's vertex attributes, 1 or
 *   3 floats per vertex, flat), <bsdf id>.normalmap.data (a normalmap's
 *   texels), <bsdf id>.nested_texture.data and .scale (1) of a bumpmap.
 * Objects without an id are named by kind and index: shape_2, bsdf_0, ... */
typedef struct pn_param_info {
    const char *key;    /* lives as long as the scene */
    uint32_t size;      /* number of floats */
    const char *kind;   /* "positions", "normals", "texcoords", "point", "scalar", "rgb", "texels",
                           "attribute" (a mesh's vertex attribute, 1 or 3 floats per vertex),
                           "control_points" (curves), "grid" (an sdfgrid's values) */
} pn_param_info;

/* Number of differentiable parameters of the scene. */
uint32_t pn_scene_param_count(const pn_scene *scene);
/* Describes parameter `index`. */
pn_status pn_scene_param_info(const pn_scene *scene, uint32_t index, pn_param_info *out);
/* Finds a parameter by key. PN_ERROR_INVALID_ARGUMENT (message on the
 * scene's context, listing the keys) when there is none. */
pn_status pn_scene_param_find(const pn_scene *scene, const char *key, uint32_t *index);
/* Copies the parameter's current values (size floats) into `values`. */
pn_status pn_scene_param_get(const pn_scene *scene, uint32_t index, float *values);
/* Sets the parameter's values (size floats, copied). Non-finite values are
 * rejected. Call pn_scene_commit before the next render. */
pn_status pn_scene_param_set(pn_scene *scene, uint32_t index, const float *values);

/* ---- derivatives ---------------------------------------------------------- */

/* Options of derivative renders (zero-initialise). Budgets of 0 take the
 * scene's integrator values (sppc, sppp, sppi), which default to `spp` of
 * the options or of the scene's sampler; PN_SPP_OFF switches a term off. */
#define PN_SPP_OFF 0xFFFFFFFFu
typedef struct pn_derivative_options {
    uint32_t spp;        /* default for every budget the scene does not set */
    uint32_t sppc;       /* continuous term samples per pixel */
    uint32_t sppp;       /* primary boundary term: silhouettes seen by the camera */
    uint32_t sppi;       /* indirect boundary term: shadows, reflections; a scene with point, spot,
                            projector or directional lights draws as many samples again for their
                            shadow edges (docs/derivatives.md) */
    uint64_t seed;
    int has_seed;
} pn_derivative_options;

/* Forward mode: the derivative image dI/dpi . tangent (the continuous term
 * plus the primary and indirect boundary terms, DESIGN.md section 1) for
 * parameter `param` moved along `tangent` (size floats), into d_rgb
 * (width * height * 3). Non-finite derivative samples are dropped and
 * counted (pn_render_stats.nonfinite). */
pn_status pn_render_forward(pn_context *ctx, const pn_scene *scene, uint32_t param, const float *tangent,
                            const pn_derivative_options *options, float *d_rgb);

/* Reverse mode: gradients of the scalar sum(adjoint . I) with respect to
 * every parameter. `grads[i]` receives parameter i's gradient (size floats,
 * caller-allocated, overwritten); NULL entries are skipped. `adjoint` holds
 * width * height * 3 floats. Deterministic for a seed whatever the thread count. */
pn_status pn_render_backward(pn_context *ctx, const pn_scene *scene, const float *adjoint,
                             const pn_derivative_options *options, float **grads);

#ifdef __cplusplus
}
#endif
#endif
