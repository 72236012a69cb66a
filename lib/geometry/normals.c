/* Vertex normals from triangles (normals.h). */
#include "geometry/normals.h"

#include "geometry/mesh.h"

#include <string.h>

void vebs__vertex_normals(const double *positions, uint32_t vertex_count, const uint32_t *triangles,
                          uint32_t triangle_count, double *normals)
{
    memset(normals, 0, 3 * (size_t)vertex_count * sizeof *normals);
    for (uint32_t t = 0; t < triangle_count; t++) {
        const uint32_t *tri = triangles + 3 * (size_t)t;
        double n[3];
        vebs__triangle_area2(positions, tri, n);
        for (int k = 0; k < 3; k++)
            for (int c = 0; c < 3; c++)
                normals[3 * (size_t)tri[k] + c] += n[c];
    }
}
