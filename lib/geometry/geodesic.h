/* Approximate geodesic distance: Dijkstra along mesh edges weighted by their lengths, one source at a
 * time, bounded by a radius and driven step by step so that a caller can stop as soon as it has what
 * it needs. The state is scratch for one thread, reused across searches without clearing (a stamp per
 * vertex says which search wrote it), so a search costs only what it visits. */
#ifndef VEBS_GEODESIC_H
#define VEBS_GEODESIC_H

#include "geometry/mesh.h"

#include <math.h>

typedef struct {
    double key;
    uint32_t v;
} vebs__heap_entry;

/* Per-vertex search state, together so that touching a vertex costs one cache line. */
typedef struct {
    uint32_t stamp;  /* search that last touched the vertex */
    uint32_t slot;   /* heap position, or UINT32_MAX once settled */
    double distance; /* tentative or settled distance */
} vebs__geodesic_vertex;

typedef struct vebs__geodesic {
    vebs_context *ctx;
    const uint32_t *start, *adjacency; /* the mesh's CSR adjacency */
    const double *length;              /* per adjacency entry: length of that edge */
    double bound;                      /* vertices farther than this are never queued */
    uint32_t search;                   /* stamp of the current search */
    vebs__geodesic_vertex *state;      /* per vertex */
    vebs__heap_entry *heap;            /* binary min-heap on distance */
    uint32_t heap_size;
    uint32_t settled_count;            /* vertices settled by the current search */
    uint32_t vertex_count;
} vebs__geodesic;

/* Per adjacency entry of `mesh` (parallel to topo->adjacency), the Euclidean length of that edge.
 * Newly allocated from `ctx`. */
int32_t vebs__edge_lengths(vebs_context *ctx, const vebs_mesh *mesh, double **out);
/* Scratch for searches on `mesh`, whose adjacency entries have lengths `length`. */
int32_t vebs__geodesic_init(vebs_context *ctx, const vebs_mesh *mesh, const double *length,
                            vebs__geodesic *g);
void vebs__geodesic_free(vebs__geodesic *g);
/* Starts a search from `source`; vertices whose distance exceeds `bound` are never queued. */
void vebs__geodesic_start(vebs__geodesic *g, uint32_t source, double bound);
/* The distance the next call to vebs__geodesic_settle would settle; every vertex not settled yet is at
 * least this far. INFINITY once nothing within the bound is left. */
static inline double vebs__geodesic_front(const vebs__geodesic *g)
{
    return g->heap_size ? g->heap[0].key : INFINITY;
}
/* Settles the nearest queued vertex and queues its neighbours; returns it (UINT32_MAX when none). */
uint32_t vebs__geodesic_settle(vebs__geodesic *g);
/* The shortest-path distance of `v` if the current search settled it, else INFINITY. */
static inline double vebs__geodesic_settled(const vebs__geodesic *g, uint32_t v)
{
    const vebs__geodesic_vertex *x = &g->state[v];
    return x->stamp == g->search && x->slot == UINT32_MAX ? x->distance : INFINITY;
}

/* An upper bound on the distance of `v`: the length of a path found so far (exact once settled), or
 * INFINITY when the current search has not reached it. */
static inline double vebs__geodesic_reached(const vebs__geodesic *g, uint32_t v)
{
    const vebs__geodesic_vertex *x = &g->state[v];
    return x->stamp == g->search ? x->distance : INFINITY;
}

#endif
