/* Edge -> triangle incidence by counting sort over the edge ids found through the vertex adjacency:
 * deterministic, O(triangles x vertex degree). */
#include "geometry/edge_triangles.h"

/* The id of edge (a, b), from a's neighbour list; UINT32_MAX when a == b (a collapsed corner). */
static uint32_t edge_id(const vebs__topology *topo, uint32_t a, uint32_t b)
{
    for (uint32_t i = topo->adjacency_start[a]; i < topo->adjacency_start[a + 1]; i++)
        if (topo->adjacency[i] == b)
            return topo->adjacency_edge[i];
    return UINT32_MAX;
}

/* Edge k of triangle t (corners k, k+1), or UINT32_MAX when it repeats an earlier edge of t or joins a
 * vertex to itself. */
static uint32_t corner_edge(const vebs__topology *topo, uint32_t t, int k)
{
    const uint32_t *tri = topo->triangles + 3 * (size_t)t;
    uint32_t e = edge_id(topo, tri[k], tri[(k + 1) % 3]);
    for (int j = 0; j < k && e != UINT32_MAX; j++)
        if (edge_id(topo, tri[j], tri[(j + 1) % 3]) == e)
            e = UINT32_MAX;
    return e;
}

int32_t vebs__edge_triangles(vebs_context *ctx, const vebs__topology *topo, const uint8_t *skip, uint32_t **start,
                             uint32_t **triangles)
{
    *start = NULL;
    *triangles = NULL;
    uint32_t m = topo->triangle_count, edges = topo->edge_count;
    uint32_t *s = vebs__calloc(ctx, (size_t)edges + 1, sizeof *s);
    uint32_t *list = vebs__malloc_array(ctx, 3 * (size_t)m, sizeof *list);
    uint32_t *ids = vebs__malloc_array(ctx, 3 * (size_t)m, sizeof *ids);
    if (!s || !list || !ids) {
        vebs__free(ctx, s), vebs__free(ctx, list), vebs__free(ctx, ids);
        return vebs__out_of_memory("the edge-triangle incidence");
    }
    for (uint32_t t = 0; t < m; t++)
        for (int k = 0; k < 3; k++) {
            uint32_t e = skip && skip[t] ? UINT32_MAX : corner_edge(topo, t, k);
            ids[3 * (size_t)t + k] = e;
            if (e != UINT32_MAX)
                s[e + 1]++;
        }
    for (uint32_t e = 0; e < edges; e++)
        s[e + 1] += s[e];
    /* Fill with s[e] as the cursor of e, then shift the starts back by one slot. */
    for (uint32_t t = 0; t < m; t++)
        for (int k = 0; k < 3; k++) {
            uint32_t e = ids[3 * (size_t)t + k];
            if (e != UINT32_MAX)
                list[s[e]++] = t;
        }
    for (uint32_t e = edges; e > 0; e--)
        s[e] = s[e - 1];
    s[0] = 0;
    vebs__free(ctx, ids);
    *start = s;
    *triangles = list;
    return VEBS_OK;
}
