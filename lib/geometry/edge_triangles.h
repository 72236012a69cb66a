/* Edge -> triangle incidence: for every edge of a mesh's topology, the triangles that have it, in CSR
 * form. A generic helper for anything that works on edge-adjacent triangle pairs (smoothness terms,
 * neighbour normals, dihedral measures). */
#ifndef VEBS_EDGE_TRIANGLES_H
#define VEBS_EDGE_TRIANGLES_H

#include "geometry/mesh.h"

/* triangles[start[e] .. start[e+1]) hold every triangle with edge e (the edge ids of topo->edges), in
 * increasing order, skipping the triangles whose `skip` byte is nonzero (`skip` may be NULL). A triangle
 * with a repeated vertex lists each distinct edge once. `start` gets edge_count + 1 entries,
 * `triangles` at most 3 * triangle_count, both from the context's allocator (the caller frees them). */
int32_t vebs__edge_triangles(vebs_context *ctx, const vebs__topology *topo, const uint8_t *skip, uint32_t **start,
                             uint32_t **triangles);

#endif
