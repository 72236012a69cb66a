/* Density thinning of virtual edges (Li, Shen and Liu 2023, "density control"), exactly:
 *
 *   visit the vertices that have candidates in order of their shortest candidate distance (ties by
 *   index); skip a vertex if it is excluded; otherwise keep its edges to its non-excluded candidates,
 *   then exclude every vertex closer than r to it and to each partner it got.
 *
 * Every kept edge records its anchor first. Because an anchor and its partners are never excluded when
 * they are taken, and everything closer than r to them is excluded afterwards, endpoints of edges from
 * different anchors are at least r apart. With r = 0 nothing is excluded and every listed pair is kept
 * once, from whichever end is visited first: that is the unthinned set. Also the public call. */
#include "geometry/spatial_grid.h"
#include "vedges/vedges.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    double d;
    uint32_t v;
} anchor;

static int compare_anchor(const void *a, const void *b)
{
    const anchor *x = a, *y = b;
    if (x->d != y->d)
        return x->d < y->d ? -1 : 1;
    return (x->v > y->v) - (x->v < y->v);
}

static int listed(const uint32_t *list_start, const uint32_t *list, uint32_t v, uint32_t w)
{
    for (uint32_t s = list_start[v]; s < list_start[v + 1]; s++)
        if (list[s] == w)
            return 1;
    return 0;
}

static void exclude_near(const vebs__grid *grid, const double *q, double radius, uint32_t *found,
                         uint8_t *excluded)
{
    uint32_t m = vebs__grid_within(grid, q, radius, found, NULL, grid->count);
    for (uint32_t i = 0; i < m; i++)
        excluded[found[i]] = 1;
}

int32_t vebs__vedges_thin_lists(vebs_context *ctx, const vebs_mesh *mesh, const uint32_t *list_start,
                                const uint32_t *list, const double *list_distance, double radius,
                                uint32_t **pairs_out, double **lengths_out, uint32_t *count_out)
{
    uint32_t n = mesh->topo->vertex_count;
    uint32_t entries = list_start ? list_start[n] : 0, active = 0;
    for (uint32_t v = 0; v < n && entries; v++)
        active += list_start[v + 1] > list_start[v];
    anchor *order = vebs__malloc_array(ctx, active, sizeof *order);
    uint32_t *ids = vebs__malloc_array(ctx, active, sizeof *ids);
    uint8_t *visited = vebs__calloc(ctx, n, 1); /* visited as an anchor */
    uint32_t *pairs = vebs__malloc_array(ctx, entries, 2 * sizeof *pairs);
    double *lengths = vebs__malloc_array(ctx, entries, sizeof *lengths);
    uint8_t *excluded = vebs__calloc(ctx, n, 1);
    vebs__grid grid = {0};
    int32_t status = VEBS_OK;
    if (!order || !ids || !visited || !pairs || !lengths || !excluded) {
        status = vebs__out_of_memory("virtual-edge thinning");
        goto done;
    }
    active = 0;
    for (uint32_t v = 0; v < n && entries; v++)
        if (list_start[v + 1] > list_start[v]) {
            order[active] = (anchor){list_distance[list_start[v]], v};
            ids[active++] = v;
        }
    qsort(order, active, sizeof *order, compare_anchor);
    /* Only vertices with candidates can be anchors or partners, so only they need excluding. */
    if (radius > 0 && (status = vebs__grid_build(ctx, mesh->positions, ids, active, radius, &grid)) != VEBS_OK)
        goto done;
    uint32_t count = 0;
    for (uint32_t a = 0; a < active; a++) {
        uint32_t v = order[a].v;
        if (excluded[v])
            continue;
        uint32_t first = count;
        for (uint32_t s = list_start[v]; s < list_start[v + 1]; s++) {
            uint32_t w = list[s];
            /* With r > 0 an earlier anchor is excluded; with r = 0 skip pairs it already kept. */
            if (excluded[w] || (visited[w] && listed(list_start, list, w, v)))
                continue;
            pairs[2 * (size_t)count] = v, pairs[2 * (size_t)count + 1] = w;
            lengths[count++] = list_distance[s];
        }
        visited[v] = 1;
        if (radius > 0) {
            exclude_near(&grid, mesh->positions + 3 * (size_t)v, radius, ids, excluded);
            for (uint32_t e = first; e < count; e++)
                exclude_near(&grid, mesh->positions + 3 * (size_t)pairs[2 * (size_t)e + 1], radius, ids, excluded);
        }
    }
    *pairs_out = pairs, *lengths_out = lengths, *count_out = count;
    pairs = NULL, lengths = NULL;
done:
    vebs__grid_free(&grid);
    vebs__free(ctx, order);
    vebs__free(ctx, ids);
    vebs__free(ctx, visited);
    vebs__free(ctx, pairs);
    vebs__free(ctx, lengths);
    vebs__free(ctx, excluded);
    return status;
}

VEBS_API int32_t vebs_vedges_thin(vebs_vedges *ve, double radius)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ve);
    if (!isfinite(radius))
        return vebs__fail(VEBS_ERROR_NON_FINITE, "vebs_vedges_thin: the radius is not finite");
    if (radius < 0)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "vebs_vedges_thin: the radius is a spacing in mesh units and must be >= 0, got %g",
                          radius);
    int32_t status = vebs__progress(ve->base.ctx, VEBS_STAGE_THIN, 0);
    if (status != VEBS_OK)
        return status;
    uint32_t *pairs = ve->all_pairs, count = ve->all_count;
    double *lengths = ve->all_lengths;
    if (radius > 0 && (status = vebs__vedges_thin_lists(ve->base.ctx, ve->mesh, ve->list_start, ve->list,
                                                        ve->list_distance, radius, &pairs, &lengths,
                                                        &count)) != VEBS_OK)
        return status;
    /* A cancellation now still leaves the set as it was. */
    status = vebs__progress(ve->base.ctx, VEBS_STAGE_THIN, 1);
    if (status == VEBS_OK)
        status = vebs__vedges_set_current(ve, pairs, lengths, count);
    if (status == VEBS_OK)
        ve->thin_radius = radius;
    if (radius > 0) {
        vebs__free(ve->base.ctx, pairs);
        vebs__free(ve->base.ctx, lengths);
    }
    return status;
}
