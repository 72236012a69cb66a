/* Vertex normals from triangles. */
#ifndef VEBS_NORMALS_H
#define VEBS_NORMALS_H

#include "base/core.h"

/* Unnormalised area-weighted vertex normals: N_v = sum over the triangles (a, b, c) at v of
 * (b - a) x (c - a), whose length is twice the triangle's area, so each triangle counts by its area.
 * `normals` receives 3 doubles per vertex; a vertex in no triangle gets 0. */
void vebs__vertex_normals(const double *positions, uint32_t vertex_count, const uint32_t *triangles,
                          uint32_t triangle_count, double *normals);

#endif
