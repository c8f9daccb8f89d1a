/* Embree 3 backend. Triangle meshes use Embree's triangle geometry with
 * buffers it owns (copied from the scene, padded as Embree requires);
 * spheres are user geometry intersected by shapes/sphere.c so that their hit
 * distances match the analytic code used elsewhere; curves are Embree's round
 * curves (B-spline or linear), their control points (x, y, z, radius) copied
 * as they are; SDF grids are user geometry of one primitive per voxel
 * (shapes/sdf.h), an empty box where the surface cannot pass, intersected by
 * shapes/sdf.c. */
#include <embree3/rtcore.h>
#include <stdlib.h>
#include <string.h>

#include "accel/accel.h"
#include "core/alloc.h"
#include "shapes/sdf.h"
#include "shapes/shape.h"

struct accel {
    RTCDevice dev;           /* borrowed from the context */
    RTCScene scene;
    const struct scene *src;
    unsigned *geom_to_shape; /* Embree geometry id -> shape index */
    unsigned *shape_to_geom; /* shape index -> Embree geometry id (RTC_INVALID_GEOMETRY_ID: none) */
    unsigned geom_count;
    bool two_level;          /* switched to RTC_BUILD_QUALITY_LOW by the first refit */
};

pn_status accel_device_create(void **device, errbuf *err)
{
    RTCDevice dev = rtcNewDevice("verbose=0");
    if (!dev) return pn_error(err, PN_ERROR_INTERNAL, "cannot create the Embree device (error %d)", (int)rtcGetDeviceError(NULL));
    *device = dev;
    return PN_OK;
}

void accel_device_free(void *device)
{
    if (device) rtcReleaseDevice((RTCDevice)device);
}

typedef struct sphere_data {
    vec3 center;
    float radius;
    unsigned geom_id;
} sphere_data;

static void sphere_bounds(const struct RTCBoundsFunctionArguments *args)
{
    const sphere_data *s = (const sphere_data *)args->geometryUserPtr;
    /* Pad by a relative epsilon so that rounding never clips the surface. */
    float r = s->radius * (1.0f + 1e-5f) + 1e-6f;
    args->bounds_o->lower_x = s->center.x - r;
    args->bounds_o->lower_y = s->center.y - r;
    args->bounds_o->lower_z = s->center.z - r;
    args->bounds_o->upper_x = s->center.x + r;
    args->bounds_o->upper_y = s->center.y + r;
    args->bounds_o->upper_z = s->center.z + r;
}

static void sphere_intersect_cb(const struct RTCIntersectFunctionNArguments *args)
{
    if (!args->valid[0]) return;
    const sphere_data *s = (const sphere_data *)args->geometryUserPtr;
    struct RTCRayHit *rh = (struct RTCRayHit *)args->rayhit;
    vec3 o = v3(rh->ray.org_x, rh->ray.org_y, rh->ray.org_z);
    vec3 d = v3(rh->ray.dir_x, rh->ray.dir_y, rh->ray.dir_z);
    float t;
    if (!sphere_intersect(s->center, s->radius, o, d, rh->ray.tnear, rh->ray.tfar, &t)) return;
    rh->ray.tfar = t;
    vec3 n = v3_sub(v3_fma(o, d, t), s->center);
    rh->hit.Ng_x = n.x;
    rh->hit.Ng_y = n.y;
    rh->hit.Ng_z = n.z;
    rh->hit.u = 0.0f;
    rh->hit.v = 0.0f;
    rh->hit.primID = args->primID;
    rh->hit.geomID = s->geom_id;
    rh->hit.instID[0] = args->context->instID[0];
}

static void sphere_occluded_cb(const struct RTCOccludedFunctionNArguments *args)
{
    if (!args->valid[0]) return;
    const sphere_data *s = (const sphere_data *)args->geometryUserPtr;
    struct RTCRay *r = (struct RTCRay *)args->ray;
    vec3 o = v3(r->org_x, r->org_y, r->org_z);
    vec3 d = v3(r->dir_x, r->dir_y, r->dir_z);
    float t;
    if (sphere_intersect(s->center, s->radius, o, d, r->tnear, r->tfar, &t)) r->tfar = -INFINITY;
}

/* SDF grids: the callbacks read the shape itself (its grid and transforms,
 * which a commit refreshes in place) through this record. */
typedef struct sdf_data {
    const shape *sh;
    unsigned geom_id;
} sdf_data;

static void sdf_bounds(const struct RTCBoundsFunctionArguments *args)
{
    const sdf_data *g = (const sdf_data *)args->geometryUserPtr;
    struct RTCBounds *b = args->bounds_o;
    if (!sdf_voxel_occupied(g->sh, args->primID)) {
        /* an empty box (lower > upper): Embree leaves the primitive out */
        b->lower_x = b->lower_y = b->lower_z = INFINITY;
        b->upper_x = b->upper_y = b->upper_z = -INFINITY;
        return;
    }
    vec3 lo, hi;
    sdf_voxel_bounds(g->sh, args->primID, &lo, &hi);
    b->lower_x = lo.x;
    b->lower_y = lo.y;
    b->lower_z = lo.z;
    b->upper_x = hi.x;
    b->upper_y = hi.y;
    b->upper_z = hi.z;
}

static void sdf_intersect_cb(const struct RTCIntersectFunctionNArguments *args)
{
    if (!args->valid[0]) return;
    const sdf_data *g = (const sdf_data *)args->geometryUserPtr;
    struct RTCRayHit *rh = (struct RTCRayHit *)args->rayhit;
    vec3 o = v3(rh->ray.org_x, rh->ray.org_y, rh->ray.org_z);
    vec3 d = v3(rh->ray.dir_x, rh->ray.dir_y, rh->ray.dir_z);
    float t;
    if (!sdf_intersect(g->sh, args->primID, o, d, rh->ray.tnear, rh->ray.tfar, &t)) return;
    rh->ray.tfar = t;
    rh->hit.Ng_x = 0.0f;
    rh->hit.Ng_y = 0.0f;
    rh->hit.Ng_z = 1.0f;
    rh->hit.u = 0.0f;
    rh->hit.v = 0.0f;
    rh->hit.primID = args->primID;
    rh->hit.geomID = g->geom_id;
    rh->hit.instID[0] = args->context->instID[0];
}

static void sdf_occluded_cb(const struct RTCOccludedFunctionNArguments *args)
{
    if (!args->valid[0]) return;
    const sdf_data *g = (const sdf_data *)args->geometryUserPtr;
    struct RTCRay *r = (struct RTCRay *)args->ray;
    vec3 o = v3(r->org_x, r->org_y, r->org_z);
    vec3 d = v3(r->dir_x, r->dir_y, r->dir_z);
    float t;
    if (sdf_intersect(g->sh, args->primID, o, d, r->tnear, r->tfar, &t)) r->tfar = -INFINITY;
}

/* Curves are seen from outside only: a hit whose geometric normal faces
 * along the ray (the inside of a tube, through an open end) is passed over,
 * and the ray goes on to what lies beyond. Mitsuba 3's Embree is built with
 * curve backface culling (its bsplinecurve: "the backfaces of curves are
 * always culled"); a system Embree may not be, so the filter does it. */
static void curve_cull(const struct RTCFilterFunctionNArguments *args)
{
    /* RTCRayN and RTCHitN are structures of arrays (rtcore_ray.h): a ray's
     * direction at floats 4N..6N, a hit's Ng at 0..2N, lane i */
    const float *ray = (const float *)args->ray, *hit = (const float *)args->hit;
    unsigned n = args->N;
    for (unsigned i = 0; i < n; ++i) {
        if (args->valid[i] != -1) continue;
        float dn = ray[4 * n + i] * hit[i] + ray[5 * n + i] * hit[n + i] + ray[6 * n + i] * hit[2 * n + i];
        if (dn > 0.0f) args->valid[i] = 0;
    }
}

/* Sphere parameters live in a side array so that Embree's callbacks need no
 * scene lookup; allocated once per build. */
typedef struct accel_full {
    struct accel a;
    sphere_data *spheres;
    sdf_data *sdfs;
} accel_full;

/* A geometry of `type` with a vertex and an index buffer filled from `v`
 * (nv items of vsize bytes) and `idx` (ni items of isize bytes); NULL when
 * Embree could not allocate them. */
static RTCGeometry buffered_geometry(RTCDevice dev, enum RTCGeometryType type, enum RTCFormat vformat, size_t vsize,
                                     const void *v, size_t nv, enum RTCFormat iformat, size_t isize, const void *idx,
                                     size_t ni)
{
    RTCGeometry g = rtcNewGeometry(dev, type);
    void *vb = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, vformat, vsize, nv);
    void *ib = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, iformat, isize, ni);
    if (!vb || !ib) {
        rtcReleaseGeometry(g);
        return NULL;
    }
    memcpy(vb, v, vsize * nv);
    memcpy(ib, idx, isize * ni);
    return g;
}

/* The Embree geometry of shape i (not committed): NULL with *oom set when
 * its buffers could not be allocated. Spheres and SDF grids are user
 * geometry whose callbacks read their slot of af's side arrays. */
static RTCGeometry shape_geometry(accel_full *af, RTCDevice dev, const shape *sh, uint32_t i, bool *oom)
{
    RTCGeometry g = NULL;
    *oom = false;
    switch (sh->kind) {
    case SHAPE_MESH:
        g = buffered_geometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE, RTC_FORMAT_FLOAT3, 3 * sizeof(float), sh->positions,
                              sh->vertex_count, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), sh->faces, sh->face_count);
        *oom = !g;
        break;
    case SHAPE_SPHERE: {
        g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_USER);
        sphere_data *sd = &af->spheres[i];
        sd->center = sh->center;
        sd->radius = sh->radius;
        rtcSetGeometryUserPrimitiveCount(g, 1);
        rtcSetGeometryUserData(g, sd);
        rtcSetGeometryBoundsFunction(g, sphere_bounds, NULL);
        rtcSetGeometryIntersectFunction(g, sphere_intersect_cb);
        rtcSetGeometryOccludedFunction(g, sphere_occluded_cb);
        break;
    }
    case SHAPE_CURVE:
        g = buffered_geometry(dev,
                              sh->curve_linear ? RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE
                                               : RTC_GEOMETRY_TYPE_ROUND_BSPLINE_CURVE,
                              RTC_FORMAT_FLOAT4, 4 * sizeof(float), sh->control_points, sh->cp_count, RTC_FORMAT_UINT,
                              sizeof(unsigned), sh->segments, sh->segment_count);
        *oom = !g;
        if (g) {
            rtcSetGeometryIntersectFilterFunction(g, curve_cull);
            rtcSetGeometryOccludedFilterFunction(g, curve_cull);
        }
        break;
    case SHAPE_SDF: {
        g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_USER);
        sdf_data *sd = &af->sdfs[i];
        sd->sh = sh;
        rtcSetGeometryUserPrimitiveCount(g, sdf_voxel_total(sh));
        rtcSetGeometryUserData(g, sd);
        rtcSetGeometryBoundsFunction(g, sdf_bounds, NULL);
        rtcSetGeometryIntersectFunction(g, sdf_intersect_cb);
        rtcSetGeometryOccludedFunction(g, sdf_occluded_cb);
        break;
    }
    case SHAPE_KIND_COUNT: break;
    }
    return g;
}

pn_status accel_build(void *device, const scene *s, accel **out, errbuf *err)
{
    *out = NULL;
    accel_full *af = mem_calloc(1, sizeof *af);
    if (!af) return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory building the acceleration structure");
    accel *a = &af->a;
    a->src = s;
    size_t n = s->shape_count ? s->shape_count : 1u;
    a->geom_to_shape = mem_calloc(n, sizeof(unsigned));
    a->shape_to_geom = mem_malloc(n * sizeof(unsigned));
    af->spheres = mem_calloc(n, sizeof(sphere_data));
    af->sdfs = mem_calloc(n, sizeof(sdf_data));
    if (!a->geom_to_shape || !a->shape_to_geom || !af->spheres || !af->sdfs) {
        accel_free(a);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory building the acceleration structure");
    }
    for (uint32_t i = 0; i < s->shape_count; ++i) a->shape_to_geom[i] = RTC_INVALID_GEOMETRY_ID;
    RTCDevice dev = (RTCDevice)device;
    a->dev = dev;
    a->scene = rtcNewScene(dev);
    rtcSetSceneBuildQuality(a->scene, RTC_BUILD_QUALITY_HIGH);
    rtcSetSceneFlags(a->scene, RTC_SCENE_FLAG_ROBUST);
    for (uint32_t i = 0; i < s->shape_count; ++i) {
        const shape *sh = &s->shapes[i];
        bool oom;
        RTCGeometry g = shape_geometry(af, dev, sh, i, &oom);
        if (oom) {
            accel_free(a);
            return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for the geometry of shape %u", i);
        }
        if (!g) continue;
        rtcCommitGeometry(g);
        unsigned id = rtcAttachGeometry(a->scene, g);
        rtcReleaseGeometry(g);
        if (sh->kind == SHAPE_SPHERE) af->spheres[i].geom_id = id;
        if (sh->kind == SHAPE_SDF) af->sdfs[i].geom_id = id;
        if (id >= s->shape_count) {
            accel_free(a);
            return pn_error(err, PN_ERROR_INTERNAL, "unexpected Embree geometry id %u", id);
        }
        a->geom_to_shape[id] = i;
        a->shape_to_geom[i] = id;
        if (id + 1 > a->geom_count) a->geom_count = id + 1;
    }
    rtcCommitScene(a->scene);
    enum RTCError e = rtcGetDeviceError(dev);
    if (e != RTC_ERROR_NONE) {
        accel_free(a);
        return pn_error(err, e == RTC_ERROR_OUT_OF_MEMORY ? PN_ERROR_OUT_OF_MEMORY : PN_ERROR_INTERNAL,
                        "Embree failed to build the scene (error %d)", (int)e);
    }
    *out = a;
    return PN_OK;
}

void accel_free(accel *a)
{
    if (!a) return;
    accel_full *af = (accel_full *)a;
    if (a->scene) rtcReleaseScene(a->scene);
    mem_free(a->geom_to_shape);
    mem_free(a->shape_to_geom);
    mem_free(af->spheres);
    mem_free(af->sdfs);
    mem_free(af);
}

/* Embree refits a geometry's hierarchy (RTC_BUILD_QUALITY_REFIT) only in
 * its two-level mode (scene quality RTC_BUILD_QUALITY_LOW) of a dynamic
 * scene; a one-level build of quality HIGH is rebuilt whole on every
 * commit. The first refit therefore switches the scene to two levels, which
 * builds each geometry's hierarchy once; later commits refit the geometries
 * marked modified. The first build stays one-level (HIGH), the fastest to
 * trace for scenes that never move. */
pn_status accel_refit(accel *a, const scene *s, const uint8_t *moved, errbuf *err)
{
    accel_full *af = (accel_full *)a;
    for (uint32_t i = 0; i < s->shape_count; ++i) {
        const shape *sh = &s->shapes[i];
        unsigned id = a->shape_to_geom[i];
        if (id == RTC_INVALID_GEOMETRY_ID || (!moved[i] && a->two_level)) continue;
        RTCGeometry g = rtcGetGeometry(a->scene, id);
        switch (sh->kind) {
        case SHAPE_MESH:
            if (moved[i]) {
                float *vb = rtcGetGeometryBufferData(g, RTC_BUFFER_TYPE_VERTEX, 0);
                if (!vb) return pn_error(err, PN_ERROR_INTERNAL, "shape %u has no vertex buffer to refit", i);
                memcpy(vb, sh->positions, sizeof(float) * 3 * sh->vertex_count);
                rtcUpdateGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0);
            }
            if (!a->two_level) rtcSetGeometryBuildQuality(g, RTC_BUILD_QUALITY_REFIT);
            break;
        case SHAPE_SPHERE:
            /* the bounds callback reads the side array again at commit */
            af->spheres[i].center = sh->center;
            af->spheres[i].radius = sh->radius;
            break;
        case SHAPE_CURVE:
            if (moved[i]) {
                float *vb = rtcGetGeometryBufferData(g, RTC_BUFFER_TYPE_VERTEX, 0);
                if (!vb) return pn_error(err, PN_ERROR_INTERNAL, "shape %u has no vertex buffer to refit", i);
                memcpy(vb, sh->control_points, sizeof(float) * 4 * sh->cp_count);
                rtcUpdateGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0);
            }
            if (!a->two_level) rtcSetGeometryBuildQuality(g, RTC_BUILD_QUALITY_REFIT);
            break;
        case SHAPE_SDF:
            /* new grid values change which voxels are empty: the geometry's
             * hierarchy is rebuilt (a refit keeps the primitives of the last
             * build), its bounds callback reading the shape again */
            af->sdfs[i].sh = sh;
            break;
        case SHAPE_KIND_COUNT: break;
        }
        rtcCommitGeometry(g);
    }
    if (!a->two_level) {
        /* without RTC_SCENE_FLAG_DYNAMIC Embree drops each geometry's
         * builder after a commit, and the next one builds from scratch */
        rtcSetSceneFlags(a->scene, RTC_SCENE_FLAG_ROBUST | RTC_SCENE_FLAG_DYNAMIC);
        rtcSetSceneBuildQuality(a->scene, RTC_BUILD_QUALITY_LOW);
        a->two_level = true;
    }
    rtcCommitScene(a->scene);
    enum RTCError e = rtcGetDeviceError(a->dev);
    if (e != RTC_ERROR_NONE)
        return pn_error(err, e == RTC_ERROR_OUT_OF_MEMORY ? PN_ERROR_OUT_OF_MEMORY : PN_ERROR_INTERNAL,
                        "Embree failed to refit the scene (error %d)", (int)e);
    return PN_OK;
}

bool accel_intersect(const accel *a, vec3 o, vec3 d, float tmin, float tmax, ray_hit *out)
{
    struct RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    struct RTCRayHit rh;
    rh.ray.org_x = o.x;
    rh.ray.org_y = o.y;
    rh.ray.org_z = o.z;
    rh.ray.dir_x = d.x;
    rh.ray.dir_y = d.y;
    rh.ray.dir_z = d.z;
    rh.ray.tnear = tmin;
    rh.ray.tfar = tmax;
    rh.ray.time = 0.0f;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(a->scene, &ctx, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
    out->t = rh.ray.tfar;
    out->shape = (int32_t)a->geom_to_shape[rh.hit.geomID];
    out->prim = rh.hit.primID;
    out->bary = v2(rh.hit.u, rh.hit.v);
    return true;
}

bool accel_occluded(const accel *a, vec3 o, vec3 d, float tmin, float tmax)
{
    struct RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    struct RTCRay r;
    r.org_x = o.x;
    r.org_y = o.y;
    r.org_z = o.z;
    r.dir_x = d.x;
    r.dir_y = d.y;
    r.dir_z = d.z;
    r.tnear = tmin;
    r.tfar = tmax;
    r.time = 0.0f;
    r.mask = 0xFFFFFFFFu;
    r.id = 0;
    r.flags = 0;
    rtcOccluded1(a->scene, &ctx, &r);
    return r.tfar < 0.0f;
}
