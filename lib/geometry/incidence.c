/* Vertex -> triangle corner incidence by counting sort: deterministic, O(vertices + triangles). */
#include "geometry/incidence.h"

int32_t vebs__vertex_corners(vebs_context *ctx, const uint32_t *triangles, uint32_t triangle_count,
                             uint32_t vertex_count, uint32_t **start, uint32_t **corners)
{
    *start = NULL;
    *corners = NULL;
    if (triangle_count > UINT32_MAX / 3)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "%u triangles have more corners than 32-bit indices hold",
                          triangle_count);
    size_t corner_count = 3 * (size_t)triangle_count;
    uint32_t *s = vebs__calloc(ctx, (size_t)vertex_count + 1, sizeof *s);
    uint32_t *c = vebs__malloc_array(ctx, corner_count, sizeof *c);
    if (!s || !c) {
        vebs__free(ctx, s);
        vebs__free(ctx, c);
        return vebs__out_of_memory("the vertex-triangle incidence");
    }
    for (size_t i = 0; i < corner_count; i++)
        s[triangles[i] + 1]++;
    for (uint32_t v = 0; v < vertex_count; v++)
        s[v + 1] += s[v];
    /* Fill from the front with s[v] as the cursor of v, then shift the starts back by one slot. */
    for (size_t i = 0; i < corner_count; i++)
        c[s[triangles[i]]++] = (uint32_t)i;
    for (uint32_t v = vertex_count; v > 0; v--)
        s[v] = s[v - 1];
    s[0] = 0;
    *start = s;
    *corners = c;
    return VEBS_OK;
}
