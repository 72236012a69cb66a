/* Virtual edges: pairs of vertices that lie close in space but far apart along the surface (two layers
 * of a thin region), found by detection (vedges_detect.c), thinned to a spacing (vedges_thin.c), or given by
 * the host (vebs_vedges_from_pairs). Immutable once built, so solvers and threads may share a set. */
#ifndef VEBS_VEDGES_H
#define VEBS_VEDGES_H

#include "geometry/mesh.h"

struct vebs_vedges {
    vebs__object base; /* the count and the context */
    const vebs_mesh *mesh; /* retained: the mesh the set was made on */
    /* Parameters (see VEBS_VE_*). */
    double tau_d, tau_f;
    int32_t per_vertex, cross_components;
    uint8_t *mask; /* vertex_count bytes, nonzero = may be an endpoint; NULL = every vertex */
    /* Per-vertex partner lists, nearest first (CSR over vertices): after detection the k kept
     * candidates of each vertex; for host pairs every partner. NULL while the set is empty and
     * nothing was detected. Thinning chooses from these. */
    uint32_t *list_start; /* vertex_count + 1 */
    uint32_t *list;
    double *list_distance;
    /* The unthinned set (detection's result or the host's pairs) and the current set: 2 vertex indices
     * per edge, anchor first, and each edge's rest length. */
    uint32_t all_count;
    uint32_t *all_pairs;
    double *all_lengths;
    uint32_t edge_count;
    uint32_t *pairs;
    double *lengths;
    double thin_radius; /* spacing of the current set (0 = unthinned) */
};

/* The mesh the set was made on (so a solver can check it is its target rest mesh). */
const vebs_mesh *vebs__vedges_mesh(const vebs_vedges *ve);

/* Replaces the current set by `count` edges (pairs anchor first, lengths), copying them. */
int32_t vebs__vedges_set_current(vebs_vedges *ve, const uint32_t *pairs, const double *lengths,
                                 uint32_t count);
/* Replaces the partner lists and the unthinned set (taking ownership of the five arrays, which may be
 * NULL only when empty); the current set becomes the unthinned one. Frees the arrays on failure. */
int32_t vebs__vedges_set_detected(vebs_vedges *ve, uint32_t *list_start, uint32_t *list,
                                  double *list_distance, uint32_t *pairs, double *lengths, uint32_t count);

/* Thinning (vedges_thin.c): the edges chosen from partner lists (CSR over the mesh's vertices, nearest
 * first) at spacing `radius`, into newly allocated arrays (2 indices per edge, anchor first, and rest
 * lengths). Radius 0 keeps every listed pair once, anchored at whichever end comes first. */
int32_t vebs__vedges_thin_lists(vebs_context *ctx, const vebs_mesh *mesh, const uint32_t *list_start,
                                const uint32_t *list, const double *list_distance, double radius,
                                uint32_t **pairs, double **lengths, uint32_t *count);

/* The edges file (vedges_file.c) parsed from `size` bytes of `text` (need not end in a NUL) as
 * vebs_vedges_read does (ctx NULL: the default context); `name` stands for the file in messages.
 * The memory entry behind vebs_vedges_read, fuzzed by tests/fuzz/fuzz_edges.c. */
int32_t vebs__vedges_parse(vebs_context *ctx, const vebs_mesh *mesh, const char *text, size_t size,
                           const char *name, vebs_vedges **out);

#endif
