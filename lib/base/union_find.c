/* Union-find by smallest root with path halving (union_find.h). */
#include "base/union_find.h"

uint32_t *vebs__union_find_create(vebs_context *ctx, uint32_t n)
{
    uint32_t *parent = vebs__malloc_array(ctx, n, sizeof *parent);
    if (parent)
        for (uint32_t v = 0; v < n; v++)
            parent[v] = v;
    return parent;
}

uint32_t vebs__union_find_root(uint32_t *parent, uint32_t v)
{
    while (parent[v] != v) {
        parent[v] = parent[parent[v]];
        v = parent[v];
    }
    return v;
}

void vebs__union_find_unite(uint32_t *parent, uint32_t a, uint32_t b)
{
    a = vebs__union_find_root(parent, a), b = vebs__union_find_root(parent, b);
    if (a != b)
        parent[a < b ? b : a] = a < b ? a : b;
}
