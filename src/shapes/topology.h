/* Mesh topology for the boundary terms: vertices welded by position and the
 * edge adjacency built on them. */
#ifndef PN_SHAPES_TOPOLOGY_H
#define PN_SHAPES_TOPOLOGY_H

#include <stdint.h>

#include "core/error.h"

typedef enum edge_kind {
    EDGE_INTERIOR,      /* exactly two faces */
    EDGE_BOUNDARY,      /* one face (open boundary) */
    EDGE_NONMANIFOLD    /* three or more faces */
} edge_kind;

typedef struct mesh_edge {
    uint32_t v0, v1;    /* welded vertex ids, v0 < v1 */
    uint32_t f0, f1;    /* adjacent faces; f1 = UINT32_MAX for boundary edges */
    edge_kind kind;
} mesh_edge;

typedef struct mesh_topology {
    uint32_t welded_count;   /* number of distinct positions */
    uint32_t *weld;          /* vertex_count entries: original vertex -> welded id */
    uint32_t edge_count;
    mesh_edge *edges;
    uint32_t degenerate_faces; /* faces skipped (repeated welded vertex or zero area) */
    uint32_t boundary_edges, nonmanifold_edges;
} mesh_topology;

/* Builds the topology of a triangle mesh. Vertices with identical positions
 * (bitwise after adding +0) weld together. Returns PN_ERROR_OUT_OF_MEMORY on
 * allocation failure. */
pn_status mesh_topology_build(const float *positions, uint32_t vertex_count, const uint32_t *faces,
                              uint32_t face_count, mesh_topology *out, errbuf *err);
void mesh_topology_free(mesh_topology *t);

/* mesh_topology_build into one allocation: the struct followed by its
 * arrays, so that mem_free(*out) releases all of it (the form a shape keeps,
 * shape.topo). *out is NULL on failure. */
pn_status mesh_topology_create(const float *positions, uint32_t vertex_count, const uint32_t *faces,
                               uint32_t face_count, mesh_topology **out, errbuf *err);

#endif
