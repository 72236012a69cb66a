/* Union-find over element indices 0 .. n - 1, as a parent array: each set's root is its smallest
 * element, so the roots (and whatever is numbered by them) do not depend on the order of the unions. */
#ifndef VEBS_UNION_FIND_H
#define VEBS_UNION_FIND_H

#include "base/core.h"

/* A forest of n singletons (parent[v] = v) from the context's allocator, freed with vebs__free; NULL
 * when out of memory. */
uint32_t *vebs__union_find_create(vebs_context *ctx, uint32_t n);
/* The root of v's set, halving the path on the way. */
uint32_t vebs__union_find_root(uint32_t *parent, uint32_t v);
/* Joins the sets of a and b; the smaller root stays the root. */
void vebs__union_find_unite(uint32_t *parent, uint32_t a, uint32_t b);

#endif
