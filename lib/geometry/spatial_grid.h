/* A uniform grid over a point set for Euclidean radius queries ("which points lie within r of q").
 * Generic: any module that needs fixed-radius neighbours (virtual-edge detection, thinning, closest
 * points) may build one. Immutable after building, so many threads may query one grid at once. */
#ifndef VEBS_SPATIAL_GRID_H
#define VEBS_SPATIAL_GRID_H

#include "base/core.h"

typedef struct vebs__grid {
    vebs_context *ctx;
    double origin[3];  /* lower corner of cell (0, 0, 0) */
    double cell;       /* edge length of a cubic cell */
    uint32_t dims[3];  /* cells along x, y, z */
    uint32_t count;    /* points in the grid */
    uint32_t *cell_start; /* dims[0]*dims[1]*dims[2] + 1 offsets into ids/xyz */
    uint32_t *ids;     /* point ids, grouped by cell (x fastest), ascending within a cell */
    double *xyz;       /* their positions in the same order (3 per point) */
} vebs__grid;

/* Builds a grid over `count` points: point ids[i] at positions + 3 * ids[i], or point i when `ids` is
 * NULL. `cell` (> 0) is the wanted cell size, normally the query radius; it is enlarged when the
 * bounds would need more than about 2 * count + 4096 cells. On failure `grid` is left empty. */
int32_t vebs__grid_build(vebs_context *ctx, const double *positions, const uint32_t *ids, uint32_t count,
                         double cell, vebs__grid *grid);
void vebs__grid_free(vebs__grid *grid);

/* The points p with |p - q| < radius (strictly): writes the first `capacity` of them (ids to `out`,
 * distances to `out_distance` when not NULL) and returns how many there are in all, so a caller whose
 * buffer was too small can grow it and ask again. Order: cell by cell, as stored. */
uint32_t vebs__grid_within(const vebs__grid *grid, const double *q, double radius, uint32_t *out,
                           double *out_distance, uint32_t capacity);

#endif
