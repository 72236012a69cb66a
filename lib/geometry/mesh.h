/* Meshes: a shared, immutable topology (triangles, the host's polygons, edges, adjacency, components)
 * and per-mesh positions. Blendshapes of one face share one topology. */
#ifndef VEBS_MESH_H
#define VEBS_MESH_H

#include "base/core.h"

#include <math.h>

typedef struct vebs__topology {
    vebs__object base; /* the count and the context */
    uint32_t vertex_count;
    uint32_t triangle_count;
    uint32_t *triangles;        /* 3 per triangle */
    uint32_t *triangle_polygon; /* polygon each triangle came from */
    uint32_t polygon_count;
    uint64_t polygon_index_count;
    uint32_t *polygon_sizes;
    uint64_t *polygon_offsets;  /* polygon_count + 1 */
    uint32_t *polygon_indices;
    uint32_t edge_count;
    uint32_t *edges;            /* 2 per edge, smaller index first, sorted */
    uint32_t *adjacency_start;  /* vertex_count + 1: CSR over neighbours */
    uint32_t *adjacency;        /* neighbour vertex */
    uint32_t *adjacency_edge;   /* edge id of (v, neighbour) */
    uint32_t component_count;
    uint32_t *components;       /* per vertex, numbered in order of lowest vertex */
    uint32_t duplicate_count, nonmanifold_count, isolated_count, boundary_count;
} vebs__topology;

struct vebs_mesh {
    vebs__object base; /* the count and the context */
    vebs__topology *topo;
    double *positions; /* 3 per vertex */
    double mean_edge_length;
    double bounds_min[3], bounds_max[3];
    uint32_t degenerate_count;
};

/* Builds a mesh from packed double positions (copied) and polygons; face_sizes NULL means every face
 * is a triangle (index_count = 3 * face_count). Validates everything. */
int32_t vebs__mesh_build(vebs_context *ctx, const double *positions, uint32_t vertex_count,
                         const uint32_t *face_sizes, uint32_t face_count, const uint32_t *indices,
                         uint64_t index_count, vebs_mesh **out);
/* A new mesh on `base`'s topology with the given packed positions (copied, checked finite). */
int32_t vebs__mesh_with_positions(const vebs_mesh *base, const double *positions, vebs_mesh **out);
/* Twice the area of triangle t, and its unnormalised normal (cross product) when n is not NULL. */
double vebs__triangle_area2(const double *positions, const uint32_t *tri, double *n);
/* |x_a - x_b|, the Euclidean distance between vertices a and b of packed positions. */
static inline double vebs__vertex_distance(const double *positions, uint32_t a, uint32_t b)
{
    const double *x = positions + 3 * (size_t)a, *y = positions + 3 * (size_t)b;
    double dx = x[0] - y[0], dy = x[1] - y[1], dz = x[2] - y[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}
/* Nonzero when two meshes have the same topology (same object, or equal triangle lists). */
int vebs__same_topology(const vebs_mesh *a, const vebs_mesh *b);

#endif
