/* Vertex -> triangle incidence: for every vertex, the triangle corners at it, in CSR form. A generic
 * helper (per-vertex gathers of per-triangle quantities: right-hand sides, mean gradients, normals). */
#ifndef VEBS_INCIDENCE_H
#define VEBS_INCIDENCE_H

#include "base/core.h"

/* corners[start[v] .. start[v+1]) hold 3 * t + k for every corner k of triangle t at vertex v, in
 * increasing t. `start` gets vertex_count + 1 entries, `corners` 3 * triangle_count, both from the
 * context's allocator (the caller frees them). Triangle indices must be below vertex_count. */
int32_t vebs__vertex_corners(vebs_context *ctx, const uint32_t *triangles, uint32_t triangle_count,
                             uint32_t vertex_count, uint32_t **start, uint32_t **corners);

#endif
