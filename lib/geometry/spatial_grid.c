/* Uniform grid for fixed-radius Euclidean queries: points are bucketed by the cubic cell that holds
 * them (counting sort into CSR order); a query visits the cells overlapping the bounding cube of its
 * ball and tests the points there, so it costs the number of points in about (2r/cell + 1)^3 cells. */
#include "geometry/spatial_grid.h"

#include <math.h>
#include <string.h>

static uint32_t cell_coordinate(double x, double origin, double inverse, uint32_t dim)
{
    double c = floor((x - origin) * inverse);
    if (!(c > 0))
        return 0;
    return c >= dim ? dim - 1 : (uint32_t)c;
}

int32_t vebs__grid_build(vebs_context *ctx, const double *positions, const uint32_t *ids, uint32_t count,
                         double cell, vebs__grid *grid)
{
    memset(grid, 0, sizeof *grid);
    grid->ctx = ctx;
    if (!(cell > 0) || !isfinite(cell))
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "spatial grid: cell size %g is not a positive length", cell);
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (uint32_t i = 0; i < count; i++) {
        const double *p = positions + 3 * (size_t)(ids ? ids[i] : i);
        for (int c = 0; c < 3; c++) {
            lo[c] = p[c] < lo[c] ? p[c] : lo[c];
            hi[c] = p[c] > hi[c] ? p[c] : hi[c];
        }
    }
    if (count == 0)
        lo[0] = lo[1] = lo[2] = hi[0] = hi[1] = hi[2] = 0;
    for (int c = 0; c < 3; c++)
        if (!isfinite(hi[c] - lo[c]))
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                              "spatial grid: the points span more than the largest double along %c", "xyz"[c]);
    /* Enlarge the cell until the cell count stays proportional to the point count. */
    double limit = 2.0 * count + 4096, cells;
    for (;;) {
        cells = 1;
        for (int c = 0; c < 3; c++)
            cells *= floor((hi[c] - lo[c]) / cell) + 1;
        if (cells <= limit || !isfinite(cell * 1.25))
            break;
        cell *= 1.25;
    }
    grid->cell = cell;
    for (int c = 0; c < 3; c++) {
        grid->origin[c] = lo[c];
        grid->dims[c] = (uint32_t)(floor((hi[c] - lo[c]) / cell) + 1);
    }
    size_t total = (size_t)cells;
    grid->count = count;
    grid->cell_start = vebs__calloc(ctx, total + 1, sizeof *grid->cell_start);
    grid->ids = vebs__malloc_array(ctx, count, sizeof *grid->ids);
    grid->xyz = vebs__malloc_array(ctx, 3 * (size_t)count, sizeof *grid->xyz);
    uint32_t *cell_of = vebs__malloc_array(ctx, count, sizeof *cell_of);
    if (!grid->cell_start || !grid->ids || !grid->xyz || !cell_of) {
        vebs__free(ctx, cell_of);
        vebs__grid_free(grid);
        return vebs__out_of_memory("a spatial grid");
    }
    double inverse = 1.0 / cell;
    for (uint32_t i = 0; i < count; i++) {
        const double *p = positions + 3 * (size_t)(ids ? ids[i] : i);
        uint32_t x = cell_coordinate(p[0], lo[0], inverse, grid->dims[0]);
        uint32_t y = cell_coordinate(p[1], lo[1], inverse, grid->dims[1]);
        uint32_t z = cell_coordinate(p[2], lo[2], inverse, grid->dims[2]);
        cell_of[i] = (uint32_t)(((size_t)z * grid->dims[1] + y) * grid->dims[0] + x);
        grid->cell_start[cell_of[i] + 1]++;
    }
    for (size_t c = 0; c < total; c++)
        grid->cell_start[c + 1] += grid->cell_start[c];
    /* Stable placement: points keep their input order within a cell. */
    for (uint32_t i = 0; i < count; i++) {
        uint32_t at = grid->cell_start[cell_of[i]]++;
        uint32_t id = ids ? ids[i] : i;
        grid->ids[at] = id;
        memcpy(grid->xyz + 3 * (size_t)at, positions + 3 * (size_t)id, 3 * sizeof(double));
    }
    for (size_t c = total; c > 0; c--)
        grid->cell_start[c] = grid->cell_start[c - 1];
    grid->cell_start[0] = 0;
    vebs__free(ctx, cell_of);
    return VEBS_OK;
}

void vebs__grid_free(vebs__grid *grid)
{
    vebs__free(grid->ctx, grid->cell_start);
    vebs__free(grid->ctx, grid->ids);
    vebs__free(grid->ctx, grid->xyz);
    grid->cell_start = grid->ids = NULL;
    grid->xyz = NULL;
    grid->count = 0;
}

uint32_t vebs__grid_within(const vebs__grid *grid, const double *q, double radius, uint32_t *out,
                           double *out_distance, uint32_t capacity)
{
    if (grid->count == 0 || !(radius > 0))
        return 0;
    /* The test is on the rounded distance itself (sqrt(d2) < radius), so callers comparing distances
     * computed the same way agree to the last bit; the squared test only skips clear misses. */
    double inverse = 1.0 / grid->cell, r2 = radius * radius * (1 + 1e-9);
    uint32_t lo[3], hi[3];
    for (int c = 0; c < 3; c++) {
        /* Cells wholly outside the ball's bounding cube hold no answer. */
        if (q[c] + radius < grid->origin[c] || q[c] - radius > grid->origin[c] + grid->dims[c] * grid->cell)
            return 0;
        lo[c] = cell_coordinate(q[c] - radius, grid->origin[c], inverse, grid->dims[c]);
        hi[c] = cell_coordinate(q[c] + radius, grid->origin[c], inverse, grid->dims[c]);
    }
    uint32_t found = 0;
    for (uint32_t z = lo[2]; z <= hi[2]; z++)
        for (uint32_t y = lo[1]; y <= hi[1]; y++) {
            size_t row = ((size_t)z * grid->dims[1] + y) * grid->dims[0];
            uint32_t begin = grid->cell_start[row + lo[0]], end = grid->cell_start[row + hi[0] + 1];
            for (uint32_t s = begin; s < end; s++) {
                const double *p = grid->xyz + 3 * (size_t)s;
                double dx = q[0] - p[0], dy = q[1] - p[1], dz = q[2] - p[2];
                double d2 = dx * dx + dy * dy + dz * dz;
                if (d2 >= r2)
                    continue;
                double d = sqrt(d2);
                if (d < radius) {
                    if (found < capacity) {
                        out[found] = grid->ids[s];
                        if (out_distance)
                            out_distance[found] = d;
                    }
                    found++;
                }
            }
        }
    return found;
}
