/* Bounded, resumable Dijkstra over the edge graph of a mesh (see geodesic.h).
 *
 * g(s, v) = min over edge paths s = v0, v1, ..., vm = v of sum |v_{i+1} - v_i|: the usual upper
 * approximation of the surface geodesic distance; infinite between connected components. Vertices
 * leave the heap in nondecreasing distance, so when the front (smallest queued distance) is R every
 * unsettled vertex is at least R away: that is what lets callers decide pairs early. */
#include "geometry/geodesic.h"

#include <string.h>

#define SETTLED UINT32_MAX

int32_t vebs__edge_lengths(vebs_context *ctx, const vebs_mesh *mesh, double **out)
{
    const vebs__topology *t = mesh->topo;
    size_t entries = t->adjacency_start[t->vertex_count];
    double *length = vebs__malloc_array(ctx, entries, sizeof *length);
    if (length == NULL)
        return vebs__out_of_memory("edge lengths");
    const double *p = mesh->positions;
    for (uint32_t v = 0; v < t->vertex_count; v++)
        for (uint32_t s = t->adjacency_start[v]; s < t->adjacency_start[v + 1]; s++) {
            const double *a = p + 3 * (size_t)v, *b = p + 3 * (size_t)t->adjacency[s];
            double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
            length[s] = sqrt(dx * dx + dy * dy + dz * dz);
        }
    *out = length;
    return VEBS_OK;
}

int32_t vebs__geodesic_init(vebs_context *ctx, const vebs_mesh *mesh, const double *length,
                            vebs__geodesic *g)
{
    memset(g, 0, sizeof *g);
    uint32_t n = mesh->topo->vertex_count;
    g->ctx = ctx;
    g->start = mesh->topo->adjacency_start;
    g->adjacency = mesh->topo->adjacency;
    g->length = length;
    g->vertex_count = n;
    g->state = vebs__calloc(ctx, n, sizeof *g->state);
    g->heap = vebs__malloc_array(ctx, n, sizeof *g->heap);
    if (!g->state || !g->heap) {
        vebs__geodesic_free(g);
        return vebs__out_of_memory("geodesic search scratch");
    }
    return VEBS_OK;
}

void vebs__geodesic_free(vebs__geodesic *g)
{
    vebs__free(g->ctx, g->state);
    vebs__free(g->ctx, g->heap);
    g->state = NULL;
    g->heap = NULL;
}

static void sift_up(vebs__geodesic *g, uint32_t i, vebs__heap_entry e)
{
    while (i > 0) {
        uint32_t parent = (i - 1) / 2;
        if (!(e.key < g->heap[parent].key))
            break;
        g->heap[i] = g->heap[parent];
        g->state[g->heap[i].v].slot = i;
        i = parent;
    }
    g->heap[i] = e;
    g->state[e.v].slot = i;
}

static void sift_down(vebs__geodesic *g, uint32_t i, vebs__heap_entry e)
{
    uint32_t n = g->heap_size;
    for (;;) {
        uint32_t child = 2 * i + 1;
        if (child >= n)
            break;
        if (child + 1 < n && g->heap[child + 1].key < g->heap[child].key)
            child++;
        if (!(g->heap[child].key < e.key))
            break;
        g->heap[i] = g->heap[child];
        g->state[g->heap[i].v].slot = i;
        i = child;
    }
    g->heap[i] = e;
    g->state[e.v].slot = i;
}

void vebs__geodesic_start(vebs__geodesic *g, uint32_t source, double bound)
{
    if (++g->search == 0) { /* the stamp wrapped: forget every earlier search once */
        for (uint32_t v = 0; v < g->vertex_count; v++)
            g->state[v].stamp = 0;
        g->search = 1;
    }
    g->bound = bound;
    g->heap_size = 1;
    g->settled_count = 0;
    g->state[source] = (vebs__geodesic_vertex){g->search, 0, 0};
    g->heap[0] = (vebs__heap_entry){0, source};
}

uint32_t vebs__geodesic_settle(vebs__geodesic *g)
{
    if (g->heap_size == 0)
        return UINT32_MAX;
    vebs__heap_entry top = g->heap[0];
    if (--g->heap_size > 0)
        sift_down(g, 0, g->heap[g->heap_size]);
    uint32_t u = top.v;
    g->state[u].slot = SETTLED;
    g->settled_count++;
    double du = top.key;
    for (uint32_t s = g->start[u]; s < g->start[u + 1]; s++) {
        uint32_t w = g->adjacency[s];
        double dw = du + g->length[s];
        if (dw > g->bound)
            continue;
        vebs__geodesic_vertex *x = &g->state[w];
        if (x->stamp != g->search) {
            x->stamp = g->search;
            x->distance = dw;
            sift_up(g, g->heap_size++, (vebs__heap_entry){dw, w});
        } else if (x->slot != SETTLED && dw < x->distance) {
            x->distance = dw;
            sift_up(g, x->slot, (vebs__heap_entry){dw, w});
        }
    }
    return u;
}
