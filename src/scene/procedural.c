/* Mitsuba 3's built-in shapes as triangle meshes in their local frames
 * (rectangle and disk are analytic in Mitsuba; here they are meshes with the
 * same parameterisation), a torus-knot tube for the demo scene, and the
 * per-mesh fix-ups the loader applies: transform, validation, uv flip. */
#include "scene/procedural.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"

void mesh_free_arrays(shape *sh)
{
    mem_free(sh->positions);
    mem_free(sh->normals);
    mem_free(sh->texcoords);
    mem_free(sh->faces);
    for (uint32_t k = 0; k < sh->attribute_count; ++k) {
        mem_free(sh->attributes[k].name);
        mem_free(sh->attributes[k].data);
    }
    mem_free(sh->attributes);
    sh->attributes = NULL;
    sh->attribute_count = 0;
    sh->positions = sh->normals = sh->texcoords = NULL;
    sh->faces = NULL;
    sh->vertex_count = sh->face_count = 0;
}

/* Allocates all four arrays (normals and texcoords always) or none. */
static pn_status alloc_mesh(shape *out, size_t nv, size_t nf, const char *what, errbuf *err)
{
    if (nv > UINT32_MAX || nf > UINT32_MAX)
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "%s: too many vertices or faces", what);
    float *p = mem_malloc(3 * nv * sizeof(float));
    float *n = mem_malloc(3 * nv * sizeof(float));
    float *t = mem_malloc(2 * nv * sizeof(float));
    uint32_t *f = mem_malloc(3 * nf * sizeof(uint32_t));
    if (!p || !n || !t || !f) {
        mem_free(p);
        mem_free(n);
        mem_free(t);
        mem_free(f);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "%s: out of memory", what);
    }
    out->kind = SHAPE_MESH;
    out->vertex_count = (uint32_t)nv;
    out->face_count = (uint32_t)nf;
    out->positions = p;
    out->normals = n;
    out->texcoords = t;
    out->faces = f;
    return PN_OK;
}

static void set3(float *a, size_t i, float x, float y, float z)
{
    a[3 * i] = x;
    a[3 * i + 1] = y;
    a[3 * i + 2] = z;
}

static void set_face(uint32_t *f, size_t i, size_t a, size_t b, size_t c)
{
    f[3 * i] = (uint32_t)a;
    f[3 * i + 1] = (uint32_t)b;
    f[3 * i + 2] = (uint32_t)c;
}

pn_status mesh_make_rectangle(shape *out, errbuf *err)
{
    pn_status st = alloc_mesh(out, 4, 2, "rectangle", err);
    if (st != PN_OK) return st;
    /* Mitsuba's rectangle: local (x, y) in [-1,1]^2 has uv = ((x+1)/2, (y+1)/2). */
    static const float xy[4][2] = {{-1.0f, -1.0f}, {1.0f, -1.0f}, {1.0f, 1.0f}, {-1.0f, 1.0f}};
    for (size_t i = 0; i < 4; ++i) {
        set3(out->positions, i, xy[i][0], xy[i][1], 0.0f);
        set3(out->normals, i, 0.0f, 0.0f, 1.0f);
        out->texcoords[2 * i] = 0.5f * (xy[i][0] + 1.0f);
        out->texcoords[2 * i + 1] = 0.5f * (xy[i][1] + 1.0f);
    }
    /* counter-clockwise seen from +z, so (p1-p0) x (p2-p0) = +z */
    set_face(out->faces, 0, 0, 1, 2);
    set_face(out->faces, 1, 2, 3, 0);
    return PN_OK;
}

pn_status mesh_make_cube(shape *out, errbuf *err)
{
    pn_status st = alloc_mesh(out, 24, 12, "cube", err);
    if (st != PN_OK) return st;
    /* Mitsuba's cube.cpp layout: six faces of four vertices each, in this
     * order (-y, +y, +x, +z, -x, -z), corner uvs (0,1) (1,1) (1,0) (0,0),
     * triangles (0,1,2) and (3,0,2) per face. */
    static const float corner[6][4][3] = {
        {{1, -1, -1}, {1, -1, 1}, {-1, -1, 1}, {-1, -1, -1}},
        {{1, 1, -1}, {-1, 1, -1}, {-1, 1, 1}, {1, 1, 1}},
        {{1, -1, -1}, {1, 1, -1}, {1, 1, 1}, {1, -1, 1}},
        {{1, -1, 1}, {1, 1, 1}, {-1, 1, 1}, {-1, -1, 1}},
        {{-1, -1, 1}, {-1, 1, 1}, {-1, 1, -1}, {-1, -1, -1}},
        {{1, 1, -1}, {1, -1, -1}, {-1, -1, -1}, {-1, 1, -1}},
    };
    static const float normal[6][3] = {{0, -1, 0}, {0, 1, 0}, {1, 0, 0}, {0, 0, 1}, {-1, 0, 0}, {0, 0, -1}};
    static const float uv[4][2] = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};
    for (size_t f = 0; f < 6; ++f) {
        for (size_t k = 0; k < 4; ++k) {
            size_t i = 4 * f + k;
            set3(out->positions, i, corner[f][k][0], corner[f][k][1], corner[f][k][2]);
            set3(out->normals, i, normal[f][0], normal[f][1], normal[f][2]);
            out->texcoords[2 * i] = uv[k][0];
            out->texcoords[2 * i + 1] = uv[k][1];
        }
        set_face(out->faces, 2 * f, 4 * f, 4 * f + 1, 4 * f + 2);
        set_face(out->faces, 2 * f + 1, 4 * f + 3, 4 * f, 4 * f + 2);
    }
    return PN_OK;
}

pn_status mesh_make_disk(shape *out, uint32_t segments, errbuf *err)
{
    if (segments < 3) return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "disk: needs at least 3 segments, got %u", segments);
    /* Mitsuba's disk has uv = (r, phi / 2pi), phi in [0, 2pi). The rim has
     * segments + 1 vertices so that phi = 2pi (v = 1) closes the seam with
     * its own uv (same position bits as phi = 0, so welding closes it), and
     * each triangle has its own centre vertex with v at the triangle's mid
     * angle, since v is undefined at r = 0 and one shared centre would
     * smear v across the whole fan. */
    size_t s = segments;
    pn_status st = alloc_mesh(out, 2 * s + 1, s, "disk", err);
    if (st != PN_OK) return st;
    for (size_t i = 0; i <= s; ++i) {
        size_t j = i == s ? 0 : i; /* bit-identical seam position */
        double phi = 2.0 * (double)PN_PI * (double)j / (double)s;
        set3(out->positions, i, (float)cos(phi), (float)sin(phi), 0.0f);
        set3(out->normals, i, 0.0f, 0.0f, 1.0f);
        out->texcoords[2 * i] = 1.0f;
        out->texcoords[2 * i + 1] = (float)((double)i / (double)s);
    }
    for (size_t i = 0; i < s; ++i) {
        size_t c = s + 1 + i;
        set3(out->positions, c, 0.0f, 0.0f, 0.0f);
        set3(out->normals, c, 0.0f, 0.0f, 1.0f);
        out->texcoords[2 * c] = 0.0f;
        out->texcoords[2 * c + 1] = (float)(((double)i + 0.5) / (double)s);
        set_face(out->faces, i, c, i, i + 1);
    }
    return PN_OK;
}

pn_status mesh_make_cylinder(shape *out, uint32_t segments, errbuf *err)
{
    if (segments < 3)
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "cylinder: needs at least 3 segments, got %u", segments);
    /* Mitsuba's cylinder: x^2 + y^2 = 1, z in [0, 1], open at both ends,
     * uv = (phi / 2pi, z), normals radial and outward. Two rings of
     * segments + 1 vertices (the seam's closing column, at phi = 2pi with
     * u = 1, has the bits of phi = 0), each with its exact radial normal;
     * quads split into triangles counter-clockwise seen from outside. */
    size_t s = segments;
    pn_status st = alloc_mesh(out, 2 * (s + 1), 2 * s, "cylinder", err);
    if (st != PN_OK) return st;
    for (size_t i = 0; i <= s; ++i) {
        size_t j = i == s ? 0 : i; /* bit-identical seam position */
        double phi = 2.0 * (double)PN_PI * (double)j / (double)s;
        float c = (float)cos(phi), sn = (float)sin(phi);
        for (size_t k = 0; k < 2; ++k) {
            size_t v = k * (s + 1) + i;
            set3(out->positions, v, c, sn, (float)k);
            set3(out->normals, v, c, sn, 0.0f);
            out->texcoords[2 * v] = (float)((double)i / (double)s);
            out->texcoords[2 * v + 1] = (float)k;
        }
    }
    for (size_t i = 0; i < s; ++i) {
        size_t a = i, b = i + 1, c = s + 1 + i, d = s + 2 + i;
        /* (b - a) runs along +phi and (c - a) along +z: their cross product
         * points outward */
        set_face(out->faces, 2 * i, a, b, d);
        set_face(out->faces, 2 * i + 1, a, d, c);
    }
    return PN_OK;
}

/* Torus-knot centre line, t in [0, 2pi):
 *   c(t) = R * ((1 + cos(q t)/2) cos(p t), (1 + cos(q t)/2) sin(p t), sin(q t)/2)
 * i.e. a curve winding p times around the z axis and q times through the
 * hole of a torus with radii R and R/2; d/dt gives its tangent. */
static void knot_point(double t, double p, double q, double R, double c[3], double d[3])
{
    double r = 1.0 + 0.5 * cos(q * t), dr = -0.5 * q * sin(q * t);
    c[0] = R * r * cos(p * t);
    c[1] = R * r * sin(p * t);
    c[2] = R * 0.5 * sin(q * t);
    d[0] = R * (dr * cos(p * t) - r * p * sin(p * t));
    d[1] = R * (dr * sin(p * t) + r * p * cos(p * t));
    d[2] = R * 0.5 * q * cos(q * t);
}

static void normalize3(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (l > 0.0) {
        v[0] /= l;
        v[1] /= l;
        v[2] /= l;
    }
}

static void cross3(const double a[3], const double b[3], double r[3])
{
    r[0] = a[1] * b[2] - a[2] * b[1];
    r[1] = a[2] * b[0] - a[0] * b[2];
    r[2] = a[0] * b[1] - a[1] * b[0];
}

pn_status mesh_make_torus_knot(shape *out, int p, int q, float knot_radius, float tube_radius,
                               uint32_t segments, uint32_t sides, errbuf *err)
{
    if (segments < 3 || sides < 3)
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "torus knot: needs at least 3 segments and 3 sides");
    if (p == 0 || q == 0 || !(knot_radius > 0.0f) || !(tube_radius > 0.0f) || !isfinite(knot_radius) ||
        !isfinite(tube_radius))
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "torus knot: p, q must be non-zero and radii positive");
    if ((size_t)segments * sides > UINT32_MAX / 4)
        return pn_error(err, PN_ERROR_INVALID_ARGUMENT, "torus knot: too many vertices");
    /* A grid of (segments + 1) x (sides + 1) vertices: the last row and
     * column copy the first ones' positions and normals bit for bit, so the
     * tube is closed once welded (mesh_topology_build finds no boundary)
     * while the uv (u along the knot, v around the tube) runs 0..1 without
     * a jump across the seam. */
    size_t ns = segments, nd = sides, row = nd + 1;
    pn_status st = alloc_mesh(out, (ns + 1) * row, 2 * ns * nd, "torus knot", err);
    if (st != PN_OK) return st;
    for (size_t i = 0; i <= ns; ++i) {
        size_t ii = i == ns ? 0 : i;
        double t = 2.0 * (double)PN_PI * (double)ii / (double)ns, c[3], T[3], B[3], N[3];
        knot_point(t, (double)p, (double)q, (double)knot_radius, c, T);
        normalize3(T);
        /* Frame from the tangent and the position vector: periodic in t
         * (unlike parallel transport, which would twist at the seam) and
         * well defined because the curve never runs radially. */
        cross3(T, c, B);
        normalize3(B);
        cross3(B, T, N);
        for (size_t j = 0; j <= nd; ++j) {
            size_t jj = j == nd ? 0 : j;
            double a = 2.0 * (double)PN_PI * (double)jj / (double)nd;
            double ca = cos(a), sa = sin(a), n[3];
            for (int k = 0; k < 3; ++k) n[k] = ca * N[k] + sa * B[k];
            size_t v = i * row + j;
            for (int k = 0; k < 3; ++k) {
                out->positions[3 * v + (size_t)k] = (float)(c[k] + (double)tube_radius * n[k]);
                out->normals[3 * v + (size_t)k] = (float)n[k];
            }
            out->texcoords[2 * v] = (float)((double)i / (double)ns);
            out->texcoords[2 * v + 1] = (float)((double)j / (double)nd);
        }
    }
    /* With B = T x c and N = B x T, (B, T, N) is right-handed, so
     * dP/da x dP/dt ~ (-sin a N + cos a B) x T = sin a B + cos a N = n:
     * the triangles below run around before along, facing outward. */
    size_t f = 0;
    for (size_t i = 0; i < ns; ++i)
        for (size_t j = 0; j < nd; ++j) {
            size_t a = i * row + j, b = (i + 1) * row + j, c = b + 1, d = a + 1;
            set_face(out->faces, f++, a, d, c);
            set_face(out->faces, f++, a, c, b);
        }
    return PN_OK;
}

void mesh_transform(shape *sh, mat4 to_world)
{
    for (size_t i = 0; i < sh->vertex_count; ++i) {
        float *p = sh->positions + 3 * i;
        vec3 q = mat4_point(to_world, v3(p[0], p[1], p[2]));
        p[0] = q.x;
        p[1] = q.y;
        p[2] = q.z;
    }
    if (!sh->normals) return;
    mat4 inv;
    if (!mat4_inverse(to_world, &inv)) {
        /* a singular map flattens the mesh: vertex normals mean nothing, use face normals */
        mem_free(sh->normals);
        sh->normals = NULL;
        return;
    }
    for (size_t i = 0; i < sh->vertex_count; ++i) {
        float *n = sh->normals + 3 * i;
        vec3 m = v3_normalize(mat4_normal_inv(inv, v3(n[0], n[1], n[2])));
        n[0] = m.x;
        n[1] = m.y;
        n[2] = m.z;
    }
}

void mesh_flip_texcoords(shape *sh)
{
    if (!sh->texcoords) return;
    for (size_t i = 0; i < sh->vertex_count; ++i) sh->texcoords[2 * i + 1] = 1.0f - sh->texcoords[2 * i + 1];
}

/* Zero area: |e1 x e2| <= 1e-12 |e1| |e2| (in double), i.e. the sine of the
 * corner angle is below 1e-12; float rounding of a real triangle stays far
 * above that, so only exactly collinear corners are caught. */
static bool zero_area(const float *pos, uint32_t a, uint32_t b, uint32_t c)
{
    double e1[3], e2[3], x[3];
    for (int k = 0; k < 3; ++k) {
        e1[k] = (double)pos[3 * (size_t)b + (size_t)k] - (double)pos[3 * (size_t)a + (size_t)k];
        e2[k] = (double)pos[3 * (size_t)c + (size_t)k] - (double)pos[3 * (size_t)a + (size_t)k];
    }
    cross3(e1, e2, x);
    double lx = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    double l1 = sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
    double l2 = sqrt(e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]);
    return lx <= 1e-12 * l1 * l2;
}

pn_status mesh_validate(shape *sh, const char *origin, uint32_t *removed, errbuf *err)
{
    if (removed) *removed = 0;
    if (!origin) origin = "mesh";
    if (sh->vertex_count == 0 || !sh->positions)
        return pn_error(err, PN_ERROR_SCENE, "%s: mesh has no vertices", origin);
    if (sh->face_count == 0 || !sh->faces) return pn_error(err, PN_ERROR_SCENE, "%s: mesh has no faces", origin);
    for (size_t i = 0; i < sh->vertex_count; ++i) {
        const float *p = sh->positions + 3 * i;
        if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2]))
            return pn_error(err, PN_ERROR_SCENE, "%s: vertex %zu has a non-finite position", origin, i);
        if (sh->normals) {
            const float *n = sh->normals + 3 * i;
            if (!isfinite(n[0]) || !isfinite(n[1]) || !isfinite(n[2]))
                return pn_error(err, PN_ERROR_SCENE, "%s: vertex %zu has a non-finite normal", origin, i);
        }
        if (sh->texcoords && (!isfinite(sh->texcoords[2 * i]) || !isfinite(sh->texcoords[2 * i + 1])))
            return pn_error(err, PN_ERROR_SCENE, "%s: vertex %zu has non-finite texture coordinates", origin, i);
    }
    for (size_t f = 0; f < sh->face_count; ++f)
        for (int k = 0; k < 3; ++k)
            if (sh->faces[3 * f + (size_t)k] >= sh->vertex_count)
                return pn_error(err, PN_ERROR_SCENE, "%s: face %zu has vertex index %u out of range (%u vertices)",
                                origin, f, sh->faces[3 * f + (size_t)k], sh->vertex_count);
    /* compact in place, keeping the order of the surviving faces */
    size_t kept = 0;
    for (size_t f = 0; f < sh->face_count; ++f) {
        uint32_t a = sh->faces[3 * f], b = sh->faces[3 * f + 1], c = sh->faces[3 * f + 2];
        if (a == b || b == c || a == c || zero_area(sh->positions, a, b, c)) continue;
        sh->faces[3 * kept] = a;
        sh->faces[3 * kept + 1] = b;
        sh->faces[3 * kept + 2] = c;
        ++kept;
    }
    uint32_t dropped = sh->face_count - (uint32_t)kept;
    if (removed) *removed = dropped;
    if (kept == 0)
        return pn_error(err, PN_ERROR_SCENE, "%s: all %u faces are degenerate (zero area)", origin, sh->face_count);
    sh->face_count = (uint32_t)kept;
    return PN_OK;
}
